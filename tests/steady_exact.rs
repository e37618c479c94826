//! The exact level's periodic steady state on the benchmark four-bar at 8 elements per link
//! (600 rpm, 1080 steps per revolution): Anderson's method on the nonlinear period map (the
//! default) gives the state of Newton-Krylov shooting (the method before it) to the
//! shooting's tolerance, in half the marches, and the state it returns is periodic: one march
//! of the exact model from it comes back to it.

use ked_fmu::fem::assembly::FemOptions;
use ked_fmu::fem::steady::{
    ExactShooting, PeriodicOptions, PeriodicSolution, march_period, periodic_steady_state,
};
use ked_fmu::fem::{ElasticLinkage, ElasticState, Integrator, IntegratorKind, Mesh, ModelLevel};
use ked_fmu::kinematics::Kinematics;
use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::{CrankMotion, LinkMotion};

const STEPS: usize = 1080;
const SPEED: f64 = 600.0 * std::f64::consts::TAU / 60.0;

/// The exact model of the benchmark at 8 elements per link, its integrator, the rigid
/// motions of one revolution and the step.
fn benchmark() -> (ElasticLinkage, Integrator, Vec<Vec<LinkMotion>>, f64) {
    let mut mechanism = Mechanism::four_bar_benchmark();
    mechanism.set_elements_per_link(8);
    let mut kinematics = Kinematics::new(mechanism.linkage()).unwrap();
    let mesh = Mesh::from_mechanism(&mechanism);
    let fem = ElasticLinkage::new(
        &mesh,
        FemOptions {
            level: ModelLevel::Exact,
            ..Default::default()
        },
    )
    .unwrap();
    let integrator = Integrator::new(&fem, IntegratorKind::Newmark);
    let mut links = vec![LinkMotion::default(); mechanism.links.len() + mechanism.bodies.len()];
    let motions = (0..STEPS)
        .map(|k| {
            let crank = CrankMotion {
                angle: std::f64::consts::TAU * k as f64 / STEPS as f64,
                speed: SPEED,
                acceleration: 0.0,
            };
            kinematics.solve(&crank, &mut links).unwrap();
            links.clone()
        })
        .collect();
    (
        fem,
        integrator,
        motions,
        std::f64::consts::TAU / SPEED / STEPS as f64,
    )
}

fn solve(shooting: ExactShooting) -> (ElasticLinkage, PeriodicSolution) {
    let (mut fem, mut integrator, motions, h) = benchmark();
    let options = PeriodicOptions {
        exact_shooting: shooting,
        ..Default::default()
    };
    let solution = periodic_steady_state(&mut fem, &mut integrator, &motions, h, options).unwrap();
    (fem, solution)
}

/// The gaps of state `a` from state `b`: max |a - b| over max |b| of the displacements, and
/// the kinetic-energy norm of the velocities' difference over that of b's velocity (the
/// velocity's largest entries are the section rotations' of the stiff, heavily damped dofs,
/// which carry little energy).
fn gaps(fem: &ElasticLinkage, a: &ElasticState, b: &ElasticState) -> [f64; 2] {
    let top = b.displacement.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let displacement = a
        .displacement
        .iter()
        .zip(&b.displacement)
        .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()))
        / top;
    let kinetic = |v: &[f64]| {
        let mut mv = vec![0.0; v.len()];
        fem.mass().mul_vec(v, &mut mv);
        v.iter().zip(&mv).map(|(x, y)| x * y).sum::<f64>().sqrt()
    };
    let difference: Vec<f64> = a
        .velocity
        .iter()
        .zip(&b.velocity)
        .map(|(p, q)| p - q)
        .collect();
    [displacement, kinetic(&difference) / kinetic(&b.velocity)]
}

#[test]
fn anderson_gives_the_newton_krylov_periodic_state_in_half_the_marches() {
    let (fem, anderson) = solve(ExactShooting::Anderson);
    let (_, newton) = solve(ExactShooting::NewtonKrylov);
    let tolerance = PeriodicOptions::default().tolerance;
    assert!(anderson.residual <= tolerance, "{}", anderson.residual);
    assert!(newton.residual <= tolerance, "{}", newton.residual);
    let [x, v] = gaps(&fem, &anderson.state, &newton.state);
    eprintln!(
        "marches: Anderson {} (residual {:.1e}), Newton-Krylov {} (residual {:.1e}); state gap: displacement {x:.2e} of the largest, velocity {v:.2e} (kinetic-energy norm)",
        anderson.marches, anderson.residual, newton.marches, newton.residual
    );
    // 10 and 20 marches (residuals 1.8e-9 and 3.9e-9); gaps 2.1e-9 and 5.1e-9.
    assert!(
        2 * anderson.marches <= newton.marches + 1,
        "{}",
        anderson.marches
    );
    assert!(x < 1e-8 && v < 1e-8, "{x} {v}");
}

#[test]
fn the_exact_periodic_state_comes_back_after_a_march() {
    let (mut fem, mut integrator, motions, h) = benchmark();
    let solution = periodic_steady_state(
        &mut fem,
        &mut integrator,
        &motions,
        h,
        PeriodicOptions::default(),
    )
    .unwrap();
    let mut state = solution.state.clone();
    let zero = vec![0.0; fem.free_dofs()];
    march_period(
        &mut fem,
        &mut integrator,
        &motions,
        h,
        &mut state,
        true,
        &zero,
    )
    .unwrap();
    let [x, v] = gaps(&fem, &state, &solution.state);
    eprintln!(
        "after one march: displacement {x:.2e} of the largest, velocity {v:.2e} (kinetic-energy norm) (residual {:.1e})",
        solution.residual
    );
    // 7.2e-10 and 2.3e-9.
    assert!(x < 1e-8 && v < 1e-8, "{x} {v}");
}
