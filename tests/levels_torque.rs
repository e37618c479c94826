//! The torque drive at model level `exact` (the crank angle an unknown, driven by an input
//! torque, on the geometrically exact beams): the coupling's tangent against differences, the
//! small-deformation limit (the linear torque drive), the rigid limit against rigid dynamics,
//! the consistency with the exact angle drive, and the energy books.
//!
//! All on the benchmark four-bar (1 element per link unless said).

mod inverse_dynamics;
use inverse_dynamics::rigid_torque;

use std::f64::consts::TAU;

use ked_fmu::mechanism::{Damping, Mechanism};
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::{
    AngleDrivenSimulation, ModelLevel, ModelOptions, SimulationError, TorqueDrivenSimulation,
};

/// 600 rpm [rad/s].
const OMEGA: f64 = 600.0 * TAU / 60.0;
/// Stiffness-proportional damping of the benchmark [s].
const BETA: f64 = 1.4e-4;

/// The benchmark with `elements` elements per link and stiffness-proportional damping `beta`
/// [s].
fn benchmark(elements: usize, beta: f64) -> Mechanism {
    let mut m = Mechanism::four_bar_benchmark();
    m.damping = Damping { alpha: 0.0, beta };
    m.set_elements_per_link(elements);
    m
}

fn options(level: ModelLevel) -> ModelOptions {
    ModelOptions {
        level,
        ..Default::default()
    }
}

fn torque_driven(m: Mechanism, level: ModelLevel) -> TorqueDrivenSimulation {
    TorqueDrivenSimulation::new(m, options(level)).expect("valid model")
}

fn peak(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0, |m, v| m.max(v.abs()))
}

fn exponents(values: &[f64]) -> String {
    let text: Vec<String> = values.iter().map(|v| format!("{v:.3e}")).collect();
    text.join(" ")
}

fn probe_index(m: &Mechanism, name: &str) -> usize {
    m.probes
        .iter()
        .position(|p| p.name == name)
        .expect("probe exists")
}

/// The coupling of the crank angle to the elastic dofs rests on the exact tangent times the
/// rigid-body mode q = dR0/dtheta on all dofs (the crank row's gradient and the column of
/// the angle): K_T q is the derivative of the internal forces in the crank angle at fixed
/// elastic displacement (the strain energy is a function of R0(theta) + delta), and K_T q_f
/// (q on the free dofs only) their derivative along the free part of the mode at fixed
/// angle. Both against central differences at a deflection of the benchmark's order.
#[test]
fn the_exact_tangent_along_the_mode_is_the_forces_derivative() {
    let m = benchmark(2, BETA);
    let mut sim = torque_driven(m, ModelLevel::Exact);
    let n = sim.dof_count();
    // A deflection of a few millimetres (the benchmark's at 600 rpm), with rotations.
    let x: Vec<f64> = (0..n)
        .map(|i| 4e-3 * (0.7 * i as f64 + 0.3).sin())
        .collect();
    let zero = vec![0.0; n];
    let theta = 0.7;
    let at = |sim: &mut TorqueDrivenSimulation, angle: f64, x: &[f64]| -> Vec<f64> {
        sim.start_from(angle, 1.0, 0.0, x, &zero).expect("start");
        let fem = sim.fem();
        let mut forces = vec![0.0; fem.total_dofs()];
        fem.exact_forces(x, None, &mut forces);
        forces
    };
    at(&mut sim, theta, &x);
    let fem = sim.fem();
    let total = fem.total_dofs();
    // At unit crank speed the rigid nodal velocities are q.
    let mut q = vec![0.0; total];
    fem.rigid_velocities(fem.body_motions(), &mut q);
    let mut q_free = q.clone();
    q_free[n..].iter_mut().for_each(|v| *v = 0.0);
    let (mut kq, mut kq_free) = (vec![0.0; total], vec![0.0; total]);
    fem.exact_tangent_times_all(&x, [&q, &q_free], [&mut kq, &mut kq_free]);
    let e = 1e-6;
    let ahead = at(&mut sim, theta + e, &x);
    let behind = at(&mut sim, theta - e, &x);
    let along: Vec<Vec<f64>> = [e, -e]
        .iter()
        .map(|&s| {
            let y: Vec<f64> = (0..n).map(|i| x[i] + s * q[i]).collect();
            at(&mut sim, theta, &y)
        })
        .collect();
    let scale = peak(kq.iter().copied()).max(peak(kq_free.iter().copied()));
    let (mut gap_angle, mut gap_mode) = (0.0f64, 0.0f64);
    for i in 0..total {
        gap_angle = gap_angle.max((kq[i] - (ahead[i] - behind[i]) / (2.0 * e)).abs());
        gap_mode = gap_mode.max((kq_free[i] - (along[0][i] - along[1][i]) / (2.0 * e)).abs());
    }
    eprintln!(
        "|K_T q| up to {scale:.4e}; central differences: in the angle {:.3e}, along q_f {:.3e} of it",
        gap_angle / scale,
        gap_mode / scale
    );
    assert!(gap_angle < 1e-6 * scale, "{gap_angle:e} of {scale:e}");
    assert!(gap_mode < 1e-6 * scale, "{gap_mode:e} of {scale:e}");
}

/// One run of the torque drive from the quasi-static start at crank angle 0 and speed `speed`
/// [rad/s] under zero torque over one revolution's time at that speed in `steps` steps: the
/// rocker midspan stress [Pa] and the crank angle [rad] after each step.
fn coasting(m: &Mechanism, level: ModelLevel, speed: f64, steps: usize) -> Vec<(f64, f64)> {
    let rocker = probe_index(m, "rocker.midspan");
    let mut sim = torque_driven(m.clone(), level);
    sim.start_quasi_static(0.0, speed, 0.0).expect("start");
    let h = TAU / speed / steps as f64;
    (0..steps)
        .map(|_| {
            sim.step(h, 0.0).expect("step");
            (sim.probe(rocker).stress, sim.crank().angle)
        })
        .collect()
}

/// 600 rpm / 8, / 16, / 32 (360 steps over one revolution's time at every speed), the rotor
/// of 1 kg m^2, from the quasi-static start at crank angle 0 under no torque: the deformation
/// is kineto-static, the peak stress falls like the speed squared, and the exact level's
/// relative difference from the linear torque drive falls with it.
#[test]
fn at_low_speed_the_exact_torque_drive_tends_to_the_linear_one_at_second_order() {
    let steps = 360;
    let m = with_drive_inertia(1.0, BETA);
    let mut gaps = Vec::new();
    for speed in [OMEGA / 8.0, OMEGA / 16.0, OMEGA / 32.0] {
        let linear = coasting(&m, ModelLevel::Linear, speed, steps);
        let exact = coasting(&m, ModelLevel::Exact, speed, steps);
        let top = peak(linear.iter().map(|s| s.0));
        let stress = peak(exact.iter().zip(&linear).map(|(e, l)| e.0 - l.0)) / top;
        let angle = peak(exact.iter().zip(&linear).map(|(e, l)| e.1 - l.1));
        eprintln!(
            "{speed:.2} rad/s: peak stress {:.4} MPa, |exact - linear| {stress:.3e} of it; crank angle gap {angle:.3e} rad",
            top / 1e6
        );
        gaps.push([stress, angle]);
    }
    // Stress: 1.095e-3, 2.659e-4, 6.506e-5 of the peak (1.585, 0.388, 0.096 MPa), ratios
    // 4.12 and 4.09; the crank angle: 4.15e-7, 2.93e-8, 2.22e-9 rad (the deformation's
    // effect on the crank's motion is itself second order in the speed's ratio to the first
    // mode's frequency).
    for w in gaps.windows(2) {
        let ratio = w[0][0] / w[1][0];
        assert!((ratio - 4.0).abs() < 0.3, "{gaps:?}");
        assert!(w[0][1] / w[1][1] > 4.0, "{gaps:?}");
    }
    assert!(gaps[2][0] < 1e-4, "{gaps:?}");
}

/// The rigid crank acceleration [rad/s^2] under the torque `torque` [N m] at crank angle
/// `angle` and speed `speed`: the rigid torque is affine in the crank acceleration,
/// tau = I(theta) theta'' + b(theta, omega).
fn rigid_acceleration(m: &Mechanism, angle: f64, speed: f64, torque: f64) -> f64 {
    let at = |acceleration| {
        rigid_torque(
            m,
            CrankMotion {
                angle,
                speed,
                acceleration,
            },
        )
    };
    let b = at(0.0);
    (torque - b) / (at(1.0) - b)
}

/// The torque FMU's mechanism (the benchmark with the motor rotor `drive.inertia` on the
/// crank) with the rotor's inertia `inertia` [kg m^2] and stiffness-proportional damping
/// `beta` [s]. Without a rotor the crank's root section alone turns with the crank angle and
/// its stiff mode rings after every change of the crank's acceleration (module doc of
/// `sim::torque`); the rotor of the instruction count's torque drive, 1 kg m^2, keeps the
/// crank acceleration smooth.
fn with_drive_inertia(inertia: f64, beta: f64) -> Mechanism {
    let mut m = ked_fmu::fmu::variant_mechanism(
        &Mechanism::four_bar_benchmark(),
        ked_fmu::fmu::Drive::Torque,
    );
    let rotor = m
        .inertias
        .iter_mut()
        .find(|i| i.name == ked_fmu::fmu::DRIVE_INERTIA)
        .expect("the torque variant has a drive inertia");
    rotor.inertia = inertia;
    m.damping = Damping { alpha: 0.0, beta };
    m
}

/// E and G x 100 and x 1000 (beta / factor keeps every mode's decay per revolution as in the
/// benchmark), the rotor of 1 kg m^2: the torque drive starts from the exact angle drive's
/// quasi-static state at 600 rpm and 0.3 rad (the deflection and its rate along with the
/// crank) under that drive's torque there, so that it starts with no crank acceleration, and
/// runs half a revolution under the torque ramp tau0 + tau' t whose rigid motion starts with
/// no jerk either (tau' = omega db/dtheta, b the rigid torque at no crank acceleration): the
/// elastic state is then the quasi-static one to O(1/E), and the crank acceleration at the
/// end of every step is the rigid dynamics' at that step's angle, speed and torque, to
/// O(1/E). (Under the torque tau0 held the rigid motion starts with a jerk that the
/// quasi-static start does not follow; it rings the stiff modes, and the gap falls like
/// 1/sqrt(E) only: 3.5e-3, 1.1e-3.)
#[test]
fn in_the_rigid_limit_the_exact_crank_acceleration_is_the_rigid_one() {
    let (angle, steps) = (0.3, 360);
    let h = TAU / OMEGA / steps as f64;
    let mut gaps = Vec::new();
    for factor in [1e2, 1e3] {
        let mut m = with_drive_inertia(1.0, BETA / factor);
        for material in &mut m.materials {
            material.youngs_modulus *= factor;
            material.shear_modulus *= factor;
        }
        let mut driven =
            AngleDrivenSimulation::new(m.clone(), options(ModelLevel::Exact)).expect("valid model");
        driven
            .start_quasi_static(CrankMotion {
                angle,
                speed: OMEGA,
                acceleration: 0.0,
            })
            .expect("start");
        let torque = driven.crank_torque();
        let start = driven.state().clone();
        let rigid_at_speed = |angle| {
            rigid_torque(
                &m,
                CrankMotion {
                    angle,
                    speed: OMEGA,
                    acceleration: 0.0,
                },
            )
        };
        let e = 1e-6;
        let rate = OMEGA * (rigid_at_speed(angle + e) - rigid_at_speed(angle - e)) / (2.0 * e);
        let mut sim = torque_driven(m.clone(), ModelLevel::Exact);
        sim.start_from(angle, OMEGA, torque, &start.displacement, &start.velocity)
            .expect("start");
        let initial = sim.crank().acceleration;
        let (mut gap, mut range) = (0.0f64, 0.0f64);
        for k in 1..=steps / 2 {
            let tau = torque + rate * h * k as f64;
            sim.step(h, tau).expect("step");
            let c = sim.crank();
            let rigid = rigid_acceleration(&m, c.angle, c.speed, tau);
            gap = gap.max((c.acceleration - rigid).abs());
            range = range.max(rigid.abs());
        }
        let c = sim.crank();
        eprintln!(
            "E x {factor}: torque {torque:.3} N m + {rate:.1} N m/s, start acceleration {initial:.3e} rad/s^2; over half a revolution the crank turned {:.4} rad to {:.4} rad/s; |theta'' - rigid| up to {:.3e} of the rigid {range:.1} rad/s^2",
            c.angle - angle,
            c.speed,
            gap / range
        );
        gaps.push(gap / range);
    }
    // 3.38e-3, 3.35e-4: the elastic inertia and damping forces, O(1/E).
    let ratio = gaps[0] / gaps[1];
    assert!((ratio - 10.0).abs() < 1.0, "{}", exponents(&gaps));
    assert!(gaps[1] < 5e-4, "{}", exponents(&gaps));
}

/// The exact angle drive at 600 rpm from its periodic steady state (360 steps per revolution):
/// its crank torque after each step, fed to the exact torque drive from the same state as
/// the torque held over that step, keeps the crank on the prescribed angle and speed and the
/// stresses on the angle drive's. The torque drive's step ends on the same Newmark equations
/// with the reaction as its input, so the two agree to the Newton tolerances (each step
/// converged to about 1e-10 of the largest displacement; the angle drive stops on the
/// estimated remaining error, the torque drive on the last correction: 6.4e-9 rad and
/// 4.5e-7 rad/s over the revolution), far below the step's own error.
#[test]
fn the_exact_angle_drives_torque_history_keeps_the_exact_torque_drive_on_its_angle() {
    let steps = 360;
    let h = TAU / OMEGA / steps as f64;
    let m = benchmark(1, BETA);
    let rocker = probe_index(&m, "rocker.midspan");
    let mut driven =
        AngleDrivenSimulation::new(m.clone(), options(ModelLevel::Exact)).expect("valid model");
    driven.start_periodic(0.0, OMEGA, steps).expect("periodic");
    let start = driven.state().clone();
    let torque0 = driven.crank_torque();
    let (mut torques, mut stresses) = (Vec::new(), Vec::new());
    for k in 1..=steps {
        let crank = CrankMotion {
            angle: OMEGA * h * k as f64,
            speed: OMEGA,
            acceleration: 0.0,
        };
        driven.step(h, crank).expect("step");
        torques.push(driven.crank_torque());
        stresses.push(driven.probe(rocker).stress);
    }
    let mut sim = torque_driven(m, ModelLevel::Exact);
    sim.start_from(0.0, OMEGA, torque0, &start.displacement, &start.velocity)
        .expect("start");
    let initial = sim.crank().acceleration;
    let peak_stress = peak(stresses.iter().copied());
    let (mut angle_gap, mut speed_gap, mut stress_gap) = (0.0f64, 0.0f64, 0.0f64);
    let mut iterations = 0;
    for (k, tau) in torques.iter().enumerate() {
        sim.step(h, *tau).expect("step");
        iterations += sim.last_iterations();
        let c = sim.crank();
        angle_gap = angle_gap.max((c.angle - OMEGA * h * (k + 1) as f64).abs());
        speed_gap = speed_gap.max((c.speed - OMEGA).abs());
        stress_gap = stress_gap.max((sim.probe(rocker).stress - stresses[k]).abs());
    }
    eprintln!(
        "torque {:.1} to {:.1} N m; start acceleration {initial:.3e} rad/s^2; over one revolution: angle gap {angle_gap:.3e} rad, speed gap {speed_gap:.3e} rad/s, stress gap {:.3e} of the peak {:.1} MPa; {:.2} Newton iterations per step",
        torques.iter().copied().fold(f64::MAX, f64::min),
        torques.iter().copied().fold(f64::MIN, f64::max),
        stress_gap / peak_stress,
        peak_stress / 1e6,
        iterations as f64 / steps as f64
    );
    assert!(initial.abs() < 1e-6 * OMEGA * OMEGA, "{initial}");
    assert!(angle_gap < 1e-7, "{angle_gap:e} rad");
    assert!(speed_gap < 1e-7 * OMEGA, "{speed_gap:e} rad/s");
    assert!(stress_gap < 1e-7 * peak_stress, "{stress_gap:e} Pa");
}

/// Works of a torque-driven run from the ledger and the changes of kinetic and strain energy
/// [J].
#[derive(Debug)]
struct EnergyRun {
    driver: f64,
    external: f64,
    damping: f64,
    elastic: f64,
    kinetic_change: f64,
    strain_change: f64,
}

impl EnergyRun {
    /// driver + external - (Delta E_kin + Delta U + damping) [J].
    fn residual(&self) -> f64 {
        self.driver + self.external - (self.kinetic_change + self.strain_change + self.damping)
    }
}

/// The exact torque drive from the quasi-static start at 600 rpm and crank angle 0 under the
/// torque `torque` [N m] held, over `duration` [s] in steps of `h` [s].
fn energy_run(m: &Mechanism, torque: f64, duration: f64, h: f64) -> EnergyRun {
    let mut sim = torque_driven(m.clone(), ModelLevel::Exact);
    sim.start_quasi_static(0.0, OMEGA, torque).expect("start");
    let (kinetic, strain) = (sim.kinetic_energy(), sim.strain_energy());
    let steps = (duration / h).round() as usize;
    for _ in 0..steps {
        sim.step(h, torque).expect("step");
    }
    let e = sim.energy();
    EnergyRun {
        driver: e.driver_work,
        external: e.external_work,
        damping: e.damping_work,
        elastic: e.elastic_work,
        kinetic_change: sim.kinetic_energy() - kinetic,
        strain_change: sim.strain_energy() - strain,
    }
}

/// From the quasi-static start at 600 rpm under 150 N m held for 0.1 s (the rotor of
/// 1 kg m^2, Rayleigh damping alpha = 2 1/s, beta = 1.4e-4 s), steps of 1e-4 s and 5e-5 s:
/// the driver's work is the change of kinetic plus strain energy plus the damping's work to
/// second order in the step, and the ledger's elastic work is the change of strain energy
/// to the same order. (Without a rotor the crank's stiff root mode, rung by the start, takes
/// most of the damping work and its discrete energy error is not yet in the asymptotic range
/// at these steps: ratio 2.3.)
#[test]
fn the_exact_torque_drives_energy_books_close_at_second_order_in_the_step() {
    let mut m = with_drive_inertia(1.0, BETA);
    m.damping = Damping {
        alpha: 2.0,
        beta: BETA,
    };
    let (torque, duration) = (150.0, 0.1);
    let steps = [1e-4, 5e-5];
    let runs: Vec<EnergyRun> = steps
        .iter()
        .map(|&h| energy_run(&m, torque, duration, h))
        .collect();
    for (r, h) in runs.iter().zip(steps) {
        eprintln!(
            "h {h:e} s: driver {:.4} J, damping {:.4} J, dE_kin {:.4} J, dU {:.4} J, elastic work {:.4} J; residual {:.4e} J, elastic work - dU {:.4e} J",
            r.driver,
            r.damping,
            r.kinetic_change,
            r.strain_change,
            r.elastic,
            r.residual(),
            r.elastic - r.strain_change
        );
        assert_eq!(r.external, 0.0);
        assert!(r.driver > 1000.0 && r.damping > 50.0, "{r:?}");
    }
    // Residual -1.729, -0.432 J (ratio 4.00) of 1068 J of driver work; elastic work - dU
    // -0.132, -0.033 J.
    let ratio = runs[0].residual() / runs[1].residual();
    assert!((ratio - 4.0).abs() < 0.3, "ratio {ratio}: {runs:?}");
    assert!(runs[1].residual().abs() < 1e-3 * runs[1].driver, "{runs:?}");
    let elastic = |r: &EnergyRun| r.elastic - r.strain_change;
    let ratio = elastic(&runs[0]) / elastic(&runs[1]);
    assert!((ratio - 4.0).abs() < 0.5, "ratio {ratio}: {runs:?}");
}

/// A torque far beyond what the model can represent fails the step with a typed error that
/// names the torque, after bounded work (every attempt down to 1/4096 of the step is cut off
/// by the iteration limit or the crank-angle bound, a non-finite iterate included), and the
/// simulation keeps a finite state; the run continues under a sane torque.
#[test]
fn a_torque_beyond_the_model_fails_the_exact_step_with_a_typed_error() {
    for tau in [1e8, 1e300, f64::MAX] {
        let mut sim = torque_driven(with_drive_inertia(0.0, BETA), ModelLevel::Exact);
        sim.start_periodic(0.0, OMEGA, 0.0, 360).expect("periodic");
        let result = (0..5).try_for_each(|_| sim.step(1e-4, tau));
        let Err(error) = result else {
            panic!("a torque of {tau:e} N m ran")
        };
        eprintln!("tau {tau:e} N m: {error}");
        assert!(
            matches!(error, SimulationError::StepFailed { torque, .. } if torque == tau),
            "{error:?}"
        );
        let c = sim.crank();
        assert!(c.angle.is_finite() && c.speed.is_finite() && c.acceleration.is_finite());
        assert!(sim.state().displacement.iter().all(|x| x.is_finite()));
    }
}
