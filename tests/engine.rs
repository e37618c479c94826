//! Physics checks of the KED engine on the Nath & Ghosh four-bar: dof count, rigid limit,
//! statics, energy balance, periodic steady state, Floquet multipliers, time integrators, mesh
//! and time-step convergence, geometric stiffening and bit-exact snapshots.
//!
//! Reference values are computed inside each test from something other than the code under
//! test: closed-form kinematics, statics by hand, the analytic recurrences of the integrators,
//! dense eigen-analysis of matrices built column by column.

use ked_fmu::sim::ModelLevel;
use std::f64::consts::TAU;

use ked_fmu::fem::Mesh;
use ked_fmu::fem::assembly::{ElasticLinkage, FemOptions};
use ked_fmu::fem::integrator::{ElasticState, Integrator, IntegratorKind};
use ked_fmu::fem::modes::{Mode, natural_modes};
use ked_fmu::fem::steady::march_period;
use ked_fmu::kinematics::{Kinematics, four_bar_closed_form};
use ked_fmu::mechanism::{Damping, Mechanism};
use ked_fmu::motion::{CrankMotion, LinkMotion};
use ked_fmu::sim::{AngleDrivenSimulation, ModelOptions, RevolutionSample};
use nalgebra::{Complex, DMatrix, DVector, Matrix3};

/// 600 rpm [rad/s].
const OMEGA: f64 = 600.0 * TAU / 60.0;
/// Stiffness-proportional damping of the damped runs [s] (1.8 % of critical in the first mode).
const BETA: f64 = 1.4e-4;
/// Standard gravity [m/s^2].
const GRAVITY: f64 = 9.81;

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// The benchmark with the given damping and `elements` elements per link.
fn benchmark(damping: Damping, elements: usize) -> Mechanism {
    let mut m = Mechanism::four_bar_benchmark();
    m.damping = damping;
    m.set_elements_per_link(elements);
    m
}

fn beta(beta: f64) -> Damping {
    Damping { alpha: 0.0, beta }
}

fn undamped() -> Damping {
    Damping::default()
}

/// Scales every material's E and G by `factor`.
fn stiffen(m: &mut Mechanism, factor: f64) {
    for material in &mut m.materials {
        material.youngs_modulus *= factor;
        material.shear_modulus *= factor;
    }
}

fn simulation(m: Mechanism, integrator: IntegratorKind) -> AngleDrivenSimulation {
    AngleDrivenSimulation::new(
        m,
        ModelOptions {
            integrator,
            ..Default::default()
        },
    )
    .expect("valid model")
}

fn probe_index(m: &Mechanism, name: &str) -> usize {
    m.probes
        .iter()
        .position(|p| p.name == name)
        .expect("probe exists")
}

fn steady(speed: f64) -> impl Fn(f64) -> CrankMotion {
    move |angle| CrankMotion {
        angle,
        speed,
        acceleration: 0.0,
    }
}

/// One revolution of the periodic steady state at 600 rpm from crank angle 0, sampled at
/// every step.
fn periodic_revolution(sim: &mut AngleDrivenSimulation, steps: usize) -> Vec<RevolutionSample> {
    let report = sim
        .start_periodic(0.0, OMEGA, steps)
        .expect("periodic state");
    assert!(report.residual <= 1e-8, "{report:?}");
    sim.revolution(OMEGA, steps, 1).expect("revolution")
}

/// Rocker midspan stresses [Pa] over a periodic revolution of `steps` steps.
fn periodic_rocker_stress(m: &Mechanism, integrator: IntegratorKind, steps: usize) -> Vec<f64> {
    let rocker = probe_index(m, "rocker.midspan");
    let mut sim = simulation(m.clone(), integrator);
    periodic_revolution(&mut sim, steps)
        .iter()
        .map(|s| s.probes[rocker].stress)
        .collect()
}

fn peak(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0, |m, v| m.max(v.abs()))
}

/// Largest difference of two revolutions sampled at `coarse` and `fine` = k `coarse` steps,
/// over the coarse samples.
fn revolution_difference(coarse: &[f64], fine: &[f64]) -> f64 {
    let k = fine.len() / coarse.len();
    assert_eq!(k * coarse.len(), fine.len());
    peak(coarse.iter().enumerate().map(|(i, c)| c - fine[k * i]))
}

/// Rigid motions of every link over one revolution at constant speed `OMEGA`, `steps`
/// samples from crank angle 0.
fn revolution_motions(m: &Mechanism, steps: usize) -> Vec<Vec<LinkMotion>> {
    let mut kinematics = Kinematics::new(m.linkage()).expect("assembles");
    let mut motions = vec![LinkMotion::default(); m.links.len()];
    (0..steps)
        .map(|k| {
            kinematics
                .solve(&steady(OMEGA)(TAU * k as f64 / steps as f64), &mut motions)
                .expect("moves");
            motions.clone()
        })
        .collect()
}

/// Rigid motions at one crank state.
fn motions_at(m: &Mechanism, crank: CrankMotion) -> Vec<LinkMotion> {
    let mut kinematics = Kinematics::new(m.linkage()).expect("assembles");
    let mut motions = vec![LinkMotion::default(); m.links.len()];
    kinematics.solve(&crank, &mut motions).expect("moves");
    motions
}

/// Link lengths [crank, coupler, rocker, ground] of the benchmark [m].
fn lengths(m: &Mechanism) -> [f64; 4] {
    [
        m.links[0].length,
        m.links[1].length,
        m.links[2].length,
        m.ground_length().expect("ground link"),
    ]
}

/// Rigid-body state of one link: centre-of-mass position, velocity and acceleration, angular
/// velocity and acceleration, mass and centroidal inertia.
struct Bar {
    position: [f64; 2],
    velocity: [f64; 2],
    acceleration: [f64; 2],
    omega: f64,
    alpha: f64,
    mass: f64,
    inertia: f64,
}

/// The three links of the four-bar as uniform bars, from the closed-form kinematics (each
/// bar's centroidal inertia m (L^2 + h^2)/12: the Timoshenko rotary inertia rho I per length
/// adds m h^2/12), and the rocker's angular velocity and acceleration.
fn rigid_bars(m: &Mechanism, crank: CrankMotion) -> ([Bar; 3], [f64; 2]) {
    let [a2, a3, a4, a1] = lengths(m);
    let angles = four_bar_closed_form(a2, a3, a4, a1, &crank, true).expect("assembles");
    let [t3, w3, e3] = angles.coupler;
    let [t4, w4, e4] = angles.rocker;
    let (t2, w2, e2) = (crank.angle, crank.speed, crank.acceleration);
    let e = |t: f64| [t.cos(), t.sin()];
    let n = |t: f64| [-t.sin(), t.cos()];
    // Point at distance l along angle t from a point (p, v, a) of the same bar.
    let along = |p: [f64; 2], v: [f64; 2], a: [f64; 2], t: f64, w: f64, al: f64, l: f64| {
        let (et, nt) = (e(t), n(t));
        (
            [p[0] + l * et[0], p[1] + l * et[1]],
            [v[0] + l * w * nt[0], v[1] + l * w * nt[1]],
            [
                a[0] + l * (al * nt[0] - w * w * et[0]),
                a[1] + l * (al * nt[1] - w * w * et[1]),
            ],
        )
    };
    let zero = [0.0; 2];
    let (b, b_v, b_a) = along(zero, zero, zero, t2, w2, e2, a2);
    let d = [a1, 0.0];
    let states = [
        (along(zero, zero, zero, t2, w2, e2, 0.5 * a2), w2, e2),
        (along(b, b_v, b_a, t3, w3, e3, 0.5 * a3), w3, e3),
        (along(d, zero, zero, t4, w4, e4, 0.5 * a4), w4, e4),
    ];
    let bars = states.map(|((position, velocity, acceleration), omega, alpha)| Bar {
        position,
        velocity,
        acceleration,
        omega,
        alpha,
        mass: 0.0,
        inertia: 0.0,
    });
    let mut bars = bars;
    for (link, bar) in bars.iter_mut().enumerate() {
        let section = m.link_section(link);
        let l = m.links[link].length;
        bar.mass = m.link_material(link).density * section.area * l;
        let h = 2.0 * section.outer_fibre;
        bar.inertia = bar.mass * (l * l + h * h) / 12.0;
    }
    (bars, [w4, e4])
}

/// Rigid-body inverse-dynamics torque [N m] from the power balance tau omega = dE_kin/dt +
/// (power of gravity against the motion).
fn rigid_torque(m: &Mechanism, crank: CrankMotion) -> f64 {
    let (bars, [w4, e4]) = rigid_bars(m, crank);
    let mut power = m.inertias[0].inertia * w4 * e4;
    for bar in &bars {
        power += bar.mass
            * (bar.velocity[0] * (bar.acceleration[0] - m.gravity[0])
                + bar.velocity[1] * (bar.acceleration[1] - m.gravity[1]))
            + bar.inertia * bar.omega * bar.alpha;
    }
    power / crank.speed
}

/// Rigid-body kinetic energy [J] and potential of gravity [J] of the linkage.
fn rigid_energies(m: &Mechanism, crank: CrankMotion) -> (f64, f64) {
    let (bars, [w4, _]) = rigid_bars(m, crank);
    let mut kinetic = 0.5 * m.inertias[0].inertia * w4 * w4;
    let mut potential = 0.0;
    for bar in &bars {
        kinetic += 0.5 * bar.mass * (bar.velocity[0].powi(2) + bar.velocity[1].powi(2))
            + 0.5 * bar.inertia * bar.omega.powi(2);
        potential -= bar.mass * (m.gravity[0] * bar.position[0] + m.gravity[1] * bar.position[1]);
    }
    (kinetic, potential)
}

/// 3-point Gauss rule on [a, b] (exact for quintics).
fn gauss3(a: f64, b: f64, f: impl Fn(f64) -> f64) -> f64 {
    let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
    let x = (0.6f64).sqrt();
    h * (5.0 / 9.0 * f(c - h * x) + 8.0 / 9.0 * f(c) + 5.0 / 9.0 * f(c + h * x))
}

/// The rocker's kineto-static midspan outputs by hand: (outer-fibre stress [Pa], transverse
/// deflection relative to the chord [m]).
///
/// The rocker turns about the fixed pivot D with angular acceleration alpha4; s runs from D.
/// Its loads: the transverse inertia -rho A alpha4 s per length, the inertia moment
/// -rho I alpha4 per length, the flywheel's moment -J alpha4 at D; the pin at C carries no
/// moment, so moment equilibrium about D gives the pin's transverse force and the bending
/// moment M(s) = alpha4 [rho A s (L^2 - s^2)/6 + J (1 - s/L)] (the rotary inertia cancels).
/// Timoshenko beam: psi' = M/EI, v' - psi = V/kGA with V = -(M' + m): the deflection relative
/// to the chord is the Euler-Bernoulli part -integral of g(L/2, s) M/EI ds (g the Green's
/// function of w'' with w(0) = w(L) = 0) plus the shear part -[M(L/2) - (M(0) + M(L))/2]/kGA.
fn rocker_kineto_static(m: &Mechanism, crank: CrankMotion) -> (f64, f64) {
    let [a2, a3, l, a1] = lengths(m);
    let alpha4 = four_bar_closed_form(a2, a3, l, a1, &crank, true)
        .expect("assembles")
        .rocker[2];
    let rocker = m.link_index("rocker").unwrap();
    let section = m.link_section(rocker);
    let material = m.link_material(rocker);
    let rho_a = material.density * section.area;
    let j = m.inertias[0].inertia;
    let moment = |s: f64| alpha4 * (rho_a * s * (l * l - s * s) / 6.0 + j * (1.0 - s / l));
    let ei = material.youngs_modulus * section.second_moment;
    let kga = section.shear_correction * material.shear_modulus * section.area;
    let stress = moment(0.5 * l) * section.outer_fibre / section.second_moment;
    let bending = -gauss3(0.0, 0.5 * l, |s| 0.5 * s * moment(s) / ei)
        - gauss3(0.5 * l, l, |s| 0.5 * (l - s) * moment(s) / ei);
    let shear = -(moment(0.5 * l) - 0.5 * (moment(0.0) + moment(l))) / kga;
    (stress, bending + shear)
}

/// The modes of `fem` at its configuration, with the angular frequency [rad/s].
fn modes_with_omega(fem: &ElasticLinkage) -> Vec<(Mode, f64)> {
    natural_modes(fem)
        .unwrap()
        .into_iter()
        .map(|mode| {
            let w = TAU * mode.frequency;
            (mode, w)
        })
        .collect()
}

fn exponents(values: &[f64]) -> String {
    let text: Vec<String> = values.iter().map(|v| format!("{v:.2e}")).collect();
    text.join(" ")
}

fn nearest(target: Complex<f64>, values: &[Complex<f64>]) -> f64 {
    values
        .iter()
        .map(|v| (v - target).norm())
        .fold(f64::INFINITY, f64::min)
}

// ---------------------------------------------------------------------------------------------
// 1. Generalized coordinates
// ---------------------------------------------------------------------------------------------

#[test]
fn benchmark_has_18_free_dofs_per_element_per_link() {
    for n in [1, 2, 3, 5, 8] {
        let m = benchmark(undamped(), n);
        // By hand: the two moving joints (B, C) have 2 translations each; every link has
        // 2 n - 1 inner nodes with 2 translations; every node of every link has its own
        // rotation, except the crank's at the driven pivot.
        let moving_joints = m.joints.iter().filter(|j| j.ground.is_none()).count();
        let nodes_per_link = 2 * n + 1;
        let links = m.links.len();
        let by_hand =
            2 * moving_joints + links * 2 * (nodes_per_link - 2) + links * nodes_per_link - 1;
        assert_eq!(by_hand, 18 * n);
        assert_eq!(
            simulation(m.clone(), IntegratorKind::Newmark).dof_count(),
            18 * n
        );
        let fem = ElasticLinkage::new(&Mesh::from_mechanism(&m), FemOptions::default()).unwrap();
        assert_eq!(fem.free_dofs(), 18 * n);
        // Constrained: both ground pivots' translations and the crank's driven rotation.
        assert_eq!(fem.total_dofs() - fem.free_dofs(), 5);
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Statics and the rigid limit
// ---------------------------------------------------------------------------------------------

#[test]
fn kineto_static_rocker_midspan_matches_statics_by_hand() {
    let angles = 36;
    let mut table = Vec::new();
    for n in [1, 4, 8, 16] {
        let m = benchmark(undamped(), n);
        let rocker = probe_index(&m, "rocker.midspan");
        let mut sim = simulation(m.clone(), IntegratorKind::Newmark);
        let (mut stress_error, mut deflection_error) = (0.0f64, 0.0f64);
        let (mut stress_peak, mut deflection_peak) = (0.0f64, 0.0f64);
        for k in 0..angles {
            let crank = steady(OMEGA)(TAU * k as f64 / angles as f64);
            sim.start_quasi_static(crank).unwrap();
            let probe = sim.probe(rocker);
            let (stress, deflection) = rocker_kineto_static(&m, crank);
            stress_error = stress_error.max((probe.stress - stress).abs());
            deflection_error = deflection_error.max((probe.deflection - deflection).abs());
            stress_peak = stress_peak.max(stress.abs());
            deflection_peak = deflection_peak.max(deflection.abs());
        }
        eprintln!(
            "{n:>2} elements/link: kineto-static midspan stress error {:.4e} of {:.2} MPa, \
             deflection error {:.4e} of {:.4} mm",
            stress_error / stress_peak,
            stress_peak / 1e6,
            deflection_error / deflection_peak,
            deflection_peak * 1e3
        );
        table.push((
            stress_error / stress_peak,
            deflection_error / deflection_peak,
        ));
    }
    // One quadratic element per link misses the cubic moment by 18.4 % at midspan.
    assert!((table[0].0 - 0.184).abs() < 0.002, "{table:?}");
    // ... and its midspan (its middle node) deflection by 10.1 %.
    assert!((table[0].1 - 0.101).abs() < 0.002, "{table:?}");
    // The stress converges at second order in the element length: errors 2.30e-2, 5.76e-3,
    // 1.44e-3.
    for w in table[1..].windows(2) {
        let ratio = w[0].0 / w[1].0;
        assert!((ratio - 4.0).abs() < 0.02, "{table:?}");
    }
    // With an even number of elements the midspan is an element-end node, where these
    // Timoshenko elements give the exact deflection of the statically determinate rocker.
    for row in &table[1..] {
        assert!(row.1 < 1e-10, "{table:?}");
    }
}

#[test]
fn stiff_links_approach_the_rigid_torque_and_the_kineto_static_stress() {
    let steps = 360;
    let base = benchmark(undamped(), 1);
    let rocker = probe_index(&base, "rocker.midspan");
    let angle = |k: usize| TAU * k as f64 / steps as f64;
    let rigid: Vec<f64> = (0..steps)
        .map(|k| rigid_torque(&base, steady(OMEGA)(angle(k))))
        .collect();
    let rigid_peak = peak(rigid.iter().copied());
    // Kineto-static stress of the same mesh (does not depend on E). Without elastic velocity
    // the kinetic energy is the rigid one: the consistent mass matrix reproduces the links'
    // linear velocity fields, their rotary inertia and the flywheel exactly.
    let mut sim = simulation(base.clone(), IntegratorKind::Newmark);
    let kineto_static: Vec<f64> = (0..steps)
        .map(|k| {
            let crank = steady(OMEGA)(angle(k));
            sim.start_quasi_static(crank).unwrap();
            let (kinetic, _) = rigid_energies(&base, crank);
            let still = vec![0.0; sim.dof_count()];
            assert!((sim.fem().kinetic_energy(&still) - kinetic).abs() < 1e-12 * kinetic);
            sim.probe(rocker).stress
        })
        .collect();
    let static_peak = peak(kineto_static.iter().copied());
    let mut torque_errors = Vec::new();
    let mut stress_gaps = Vec::new();
    for factor in [100.0, 1000.0, 10000.0] {
        let mut m = base.clone();
        stiffen(&mut m, factor);
        // beta / factor keeps every mode's decay per revolution as in the benchmark (beta
        // omega_i^2 does not change), and makes the damping term scale like the inertia term.
        m.damping = beta(BETA / factor);
        let mut sim = simulation(m, IntegratorKind::Newmark);
        let samples = periodic_revolution(&mut sim, steps);
        let torque_error =
            peak(samples.iter().zip(&rigid).map(|(s, r)| s.crank_torque - r)) / rigid_peak;
        let stress_gap = peak(
            samples
                .iter()
                .zip(&kineto_static)
                .map(|(s, k)| s.probes[rocker].stress - k),
        ) / static_peak;
        eprintln!(
            "E, G x {factor:>5}: |torque - rigid| {torque_error:.3e} of {rigid_peak:.1} N m, \
             |stress - kineto-static| {stress_gap:.3e} of {:.2} MPa",
            static_peak / 1e6
        );
        torque_errors.push(torque_error);
        stress_gaps.push(stress_gap);
    }
    // Both gaps are the elastic inertia and damping forces, O(1/E): 7.70e-3, 7.55e-4,
    // 7.54e-5 (torque) and 5.34e-3, 5.23e-4, 5.22e-5 (stress).
    for gaps in [&torque_errors, &stress_gaps] {
        let (r1, r2) = (gaps[0] / gaps[1], gaps[1] / gaps[2]);
        assert!((r1 - 10.0).abs() < 0.4, "{gaps:?}");
        assert!((r2 - 10.0).abs() < 0.1, "{gaps:?}");
    }
    assert!(torque_errors[2] < 1e-4, "{torque_errors:?}");
    assert!(stress_gaps[2] < 1e-4, "{stress_gaps:?}");
}

// ---------------------------------------------------------------------------------------------
// 3. Energy
// ---------------------------------------------------------------------------------------------

/// Figures of a run: works of the account, the change of strain energy and the integral of
/// 1/2 delta^T dK/dt delta (midpoint rule per step, from the configurations the run passed).
struct EnergyRun {
    driver: f64,
    external: f64,
    damping: f64,
    elastic: f64,
    kinetic_change: f64,
    strain_change: f64,
    stiffness_rate: f64,
}

impl EnergyRun {
    /// driver + external - (Delta E_kin + damping + elastic) [J].
    fn residual(&self) -> f64 {
        self.driver + self.external - (self.kinetic_change + self.damping + self.elastic)
    }

    /// elastic work - Delta U [J]: the elastic work integrates dU/dt = w^T K delta +
    /// 1/2 delta^T dK/dt delta (the second term is the power of the strain energy's pull on
    /// the crank, part of the driving torque).
    fn strain_residual(&self) -> f64 {
        self.elastic - self.strain_change
    }
}

fn energy_run(
    sim: &mut AngleDrivenSimulation,
    h: f64,
    steps: usize,
    crank: impl Fn(f64) -> CrankMotion,
) -> EnergyRun {
    let mut fem = sim.fem().clone();
    let kinetic = sim.kinetic_energy();
    let strain = sim.strain_energy();
    let mut previous = (
        sim.fem().body_motions().to_vec(),
        sim.state().displacement.clone(),
    );
    let mut stiffness_rate = 0.0;
    let mut mid = vec![0.0; sim.dof_count()];
    for k in 1..=steps {
        sim.step(h, crank(k as f64 * h)).unwrap();
        let x = &sim.state().displacement;
        for ((m, a), b) in mid.iter_mut().zip(&previous.1).zip(x) {
            *m = 0.5 * (a + b);
        }
        fem.set_configuration(sim.fem().body_motions()).unwrap();
        stiffness_rate += fem.strain_energy(&mid);
        fem.set_configuration(&previous.0).unwrap();
        stiffness_rate -= fem.strain_energy(&mid);
        previous = (sim.fem().body_motions().to_vec(), x.clone());
    }
    let e = sim.energy();
    EnergyRun {
        driver: e.driver_work,
        external: e.external_work,
        damping: e.damping_work,
        elastic: e.elastic_work,
        kinetic_change: sim.kinetic_energy() - kinetic,
        strain_change: sim.strain_energy() - strain,
        stiffness_rate,
    }
}

fn report(label: &str, r: &EnergyRun) {
    eprintln!(
        "{label}: driver {:.4} J, external {:.4} J, dE_kin {:.4} J, damping {:.4} J, elastic \
         {:.4} J, residual {:.3e} J; dU {:.4} J, int 1/2 d^T K' d {:.4} J, elastic - dU \
         {:.4} J",
        r.driver,
        r.external,
        r.kinetic_change,
        r.damping,
        r.elastic,
        r.residual(),
        r.strain_change,
        r.stiffness_rate,
        r.elastic - r.strain_change
    );
}

#[test]
fn energy_balance_over_a_periodic_revolution() {
    let mut runs = Vec::new();
    for steps in [360, 720] {
        let mut sim = simulation(benchmark(beta(BETA), 1), IntegratorKind::Newmark);
        sim.start_periodic(0.0, OMEGA, steps).unwrap();
        let h = TAU / OMEGA / steps as f64;
        let run = energy_run(&mut sim, h, steps, |t| steady(OMEGA)(OMEGA * t));
        report(&format!("periodic revolution, {steps} steps"), &run);
        runs.push(run);
    }
    let (coarse, fine) = (&runs[0], &runs[1]);
    for r in &runs {
        // Periodic: kinetic and strain energy return to their start values.
        assert!(r.kinetic_change.abs() < 1e-6 && r.strain_change.abs() < 1e-6);
        // The power identity holds to the trapezoidal rule's accuracy: residual 2.56e-3 J
        // (360 steps), 6.29e-4 J (720), of a damping work of 75.4 J.
        assert!(r.residual().abs() < 5e-5 * r.damping, "{}", r.residual());
        // Elastic work = Delta U = 0 over the period, to discretisation accuracy (-2.33 J at
        // 360 steps, -0.58 J at 720, of a damping work of 783 J).
        assert!(
            r.strain_residual().abs() < 5e-3 * r.damping,
            "{}",
            r.strain_residual()
        );
    }
    let order = coarse.residual() / fine.residual();
    assert!((order - 4.0).abs() < 0.2, "residual ratio {order}");
    let order = coarse.strain_residual() / fine.strain_residual();
    assert!((order - 4.0).abs() < 0.3, "strain residual ratio {order}");
    // Over a revolution of the steady state, 1/2 d^T dK/dt d carries 83 J, more than the
    // damping dissipates: the strain energy's pull on the crank is not small, and with it
    // (and the damping's pull) in the driving torque the driver supplies what the damping
    // dissipates.
    assert!(fine.stiffness_rate > fine.damping);
    assert!(
        (fine.driver - fine.damping).abs() < 2e-3 * fine.damping,
        "driver {} J, damping {} J",
        fine.driver,
        fine.damping
    );
}

/// Crank start from rest to OMEGA in `t_ramp` [s] with the acceleration
/// OMEGA/t_ramp (1 - cos(2 pi t/t_ramp)), then constant speed.
fn ramp(t: f64, t_ramp: f64) -> CrankMotion {
    let c = OMEGA / t_ramp;
    let k = TAU / t_ramp;
    if t <= t_ramp {
        CrankMotion {
            angle: c * (0.5 * t * t + ((k * t).cos() - 1.0) / (k * k)),
            speed: c * (t - (k * t).sin() / k),
            acceleration: c * (1.0 - (k * t).cos()),
        }
    } else {
        CrankMotion {
            angle: 0.5 * c * t_ramp * t_ramp + OMEGA * (t - t_ramp),
            speed: OMEGA,
            acceleration: 0.0,
        }
    }
}

#[test]
fn energy_balance_of_a_start_from_rest_under_gravity() {
    let t_ramp = 0.1;
    let mut runs = Vec::new();
    for steps in [360, 720] {
        let mut m = benchmark(beta(BETA), 1);
        m.gravity = [0.0, -GRAVITY];
        // At rest under gravity: the quasi-static start is the equilibrium.
        let mut sim = simulation(m.clone(), IntegratorKind::Newmark);
        let start = sim.state().displacement.clone();
        let h = t_ramp / steps as f64;
        let run = energy_run(&mut sim, h, 2 * steps, |t| ramp(t, t_ramp));
        report(&format!("start from rest, {steps} steps per 0.1 s"), &run);
        // Independent: gravity is a constant load P (the load at rest), so its work is the
        // rigid potential drop plus P . (delta_end - delta_start).
        let (_, potential) = rigid_energies(&m, ramp(2.0 * t_ramp, t_ramp));
        let (_, potential0) = rigid_energies(&m, ramp(0.0, t_ramp));
        let mut rest = simulation(m.clone(), IntegratorKind::Newmark);
        rest.freeze_at(0.0).unwrap();
        let load = rest.fem().load().to_vec();
        let elastic_gravity: f64 = load
            .iter()
            .zip(sim.state().displacement.iter().zip(&start))
            .map(|(p, (x1, x0))| p * (x1 - x0))
            .sum();
        let expected = potential0 - potential + elastic_gravity;
        eprintln!(
            "  gravity work by hand {expected:.6} J (rigid {:.6} J, elastic {elastic_gravity:.6} J)",
            potential0 - potential
        );
        assert!((run.external - expected).abs() < 1e-4 * expected.abs());
        runs.push(run);
    }
    for r in &runs {
        assert!(r.residual().abs() < 1e-3 * r.driver, "{}", r.residual());
        assert!(
            r.strain_residual().abs() < 1e-2 * r.stiffness_rate.abs(),
            "elastic work {} J, change of strain energy {} J",
            r.elastic,
            r.strain_change
        );
    }
    let order = runs[0].residual() / runs[1].residual();
    assert!((order - 4.0).abs() < 0.3, "residual ratio {order}");
}

// ---------------------------------------------------------------------------------------------
// 4. Periodic steady state
// ---------------------------------------------------------------------------------------------

#[test]
fn marching_from_the_quasi_static_start_converges_to_the_periodic_state() {
    let steps = 360;
    let m = benchmark(beta(BETA), 1);
    let rocker = probe_index(&m, "rocker.midspan");
    let periodic = periodic_rocker_stress(&m, IntegratorKind::Newmark, steps);
    let stress_peak = peak(periodic.iter().copied());
    let mut sim = simulation(m, IntegratorKind::Newmark);
    sim.start_quasi_static(steady(OMEGA)(0.0)).unwrap();
    let mut differences = Vec::new();
    for _ in 0..24 {
        let samples = sim.revolution(OMEGA, steps, 1).unwrap();
        let d = peak(
            samples
                .iter()
                .zip(&periodic)
                .map(|(s, p)| s.probes[rocker].stress - p),
        );
        differences.push(d / stress_peak);
    }
    eprintln!(
        "marched revolution vs periodic state (relative to the peak): {}",
        exponents(&differences)
    );
    // The transient decays like the first mode's Floquet multiplier (|mu| = 0.41 per
    // revolution): 0.46 after one revolution, 4.8e-10 after 24.
    assert!(differences[0] > 0.1);
    assert!(differences[23] < 2e-9, "{differences:?}");
    for w in differences.windows(4) {
        assert!(w[3] < 0.25 * w[0], "{differences:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// 5. Floquet multipliers
// ---------------------------------------------------------------------------------------------

/// Eigenvalues of the Newmark monodromy matrix over one revolution, built column by column
/// in modal coordinates of the start configuration: over (q_i, dq_i/dt / omega_i) with the
/// acceleration from the equation of motion at the start (undamped: the march keeps it so),
/// or (`full_state`) over the march's whole state (q_i, dq_i/dt / omega_i, d2q_i/dt2 /
/// omega_i^2): with stiffness-proportional damping the step's co-rotation term is corrected a
/// fixed number of times, so the march's acceleration is its own state, not the equation of
/// motion's.
fn dense_multipliers(m: &Mechanism, steps: usize, full_state: bool) -> Vec<Complex<f64>> {
    let motions = revolution_motions(m, steps);
    let h = TAU / OMEGA / steps as f64;
    let mut fem = ElasticLinkage::new(&Mesh::from_mechanism(m), FemOptions::default()).unwrap();
    fem.set_configuration(&motions[0]).unwrap();
    let modes = modes_with_omega(&fem);
    let (mass, _) = fem.dense_matrices();
    let mut integrator = Integrator::new(&fem, IntegratorKind::Newmark);
    let n = fem.free_dofs();
    let blocks = if full_state { 3 } else { 2 };
    let zero = vec![0.0; n];
    let mut monodromy = DMatrix::<f64>::zeros(blocks * n, blocks * n);
    for j in 0..blocks * n {
        let mut state = ElasticState::zeros(n);
        let (mode, w) = &modes[j % n];
        let target = match j / n {
            0 => &mut state.displacement,
            1 => &mut state.velocity,
            _ => &mut state.acceleration,
        };
        let scale = w.powi((j / n) as i32);
        for (t, phi) in target.iter_mut().zip(mode.shape.iter()) {
            *t = scale * phi;
        }
        fem.set_configuration(&motions[0]).unwrap();
        if full_state {
            integrator.update_balance(&fem, &zero, &mut state);
        } else {
            integrator.initialize(&fem, &zero, &mut state).unwrap();
        }
        march_period(
            &mut fem,
            &mut integrator,
            &motions,
            h,
            &mut state,
            false,
            &zero,
        )
        .unwrap();
        let parts = [&state.displacement, &state.velocity, &state.acceleration];
        for (block, part) in parts.iter().enumerate().take(blocks) {
            let m_part = &mass * DVector::from_column_slice(part);
            for (i, (mode, w)) in modes.iter().enumerate() {
                monodromy[(block * n + i, j)] = mode.shape.dot(&m_part) / w.powi(block as i32);
            }
        }
    }
    let mut values: Vec<Complex<f64>> = monodromy.complex_eigenvalues().iter().copied().collect();
    values.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    values
}

#[test]
fn floquet_multipliers_match_the_dense_monodromy() {
    let steps = 180;
    let m = benchmark(beta(BETA), 1);
    let dense = dense_multipliers(&m, steps, true);
    let mut sim = simulation(m, IntegratorKind::Newmark);
    let arnoldi = sim.floquet_multipliers(OMEGA, steps, 6).unwrap();
    eprintln!(
        "damped: dense |mu| {:.10?}, Simulation::floquet_multipliers |mu| {:.10?}",
        dense.iter().take(6).map(|v| v.norm()).collect::<Vec<_>>(),
        arnoldi.iter().map(|v| v.norm()).collect::<Vec<_>>()
    );
    assert_eq!(arnoldi.len(), 6);
    for (a, d) in arnoldi.iter().zip(&dense) {
        assert!((a.norm() - d.norm()).abs() < 1e-9, "{a} vs {d}");
        assert!(nearest(*a, &dense) < 1e-9, "{a}");
    }
    // Stable, but barely damped at this step: the largest multipliers (0.940) belong to the
    // stiff high modes, for which beta omega^2 h >> 1 and the trapezoidal rule's
    // amplification tends to -1 (0.78 at 360 steps, 0.41 at 1080, where the first mode
    // dominates).
    assert!(dense[0].norm() < 0.95);
}

/// The stability decision's estimate ([`ked_fmu::fem::steady::FloquetRequest::decision`])
/// takes multipliers clearly inside the unit circle at a Ritz residual of 1e-3: within that of
/// the dense monodromy's (4 elements per link, 360 steps: |mu| 0.861, 0.816); on the unit
/// circle (undamped) it converges as the full estimate.
#[test]
fn the_stability_estimate_is_the_dense_monodromys_to_its_tolerance() {
    let steps = 360;
    let m = benchmark(beta(BETA), 4);
    let dense = dense_multipliers(&m, steps, true);
    let mut sim = simulation(m, IntegratorKind::Newmark);
    let estimate = sim.floquet_stability_multipliers(OMEGA, steps, 2).unwrap();
    let full = sim.floquet_multipliers(OMEGA, steps, 2).unwrap();
    eprintln!(
        "stability estimate |mu| {:.10?}, dense {:.10?}",
        estimate.iter().map(|v| v.norm()).collect::<Vec<_>>(),
        dense.iter().take(2).map(|v| v.norm()).collect::<Vec<_>>()
    );
    assert_eq!(estimate.len(), 2);
    // Taken before the full estimate's convergence (measured: the second 2.8e-6 off).
    assert_ne!(estimate, full);
    assert!((estimate[0].norm() - dense[0].norm()).abs() < 1e-3);
    for a in &estimate {
        assert!(nearest(*a, &dense) < 1e-3, "{a}");
    }
    let m = benchmark(undamped(), 1);
    let mut sim = simulation(m, IntegratorKind::Newmark);
    let decision = sim.floquet_stability_multipliers(OMEGA, steps, 2).unwrap();
    let full = sim.floquet_multipliers(OMEGA, steps, 2).unwrap();
    assert_eq!(decision, full);
}

#[test]
fn undamped_multipliers_lie_on_the_unit_circle_in_reciprocal_pairs() {
    let steps = 180;
    let m = benchmark(undamped(), 1);
    let dense = dense_multipliers(&m, steps, false);
    let moduli: Vec<f64> = dense.iter().map(|v| v.norm()).collect();
    eprintln!(
        "undamped: dense |mu| - 1 from {:.2e} to {:.2e}",
        moduli[0] - 1.0,
        moduli[moduli.len() - 1] - 1.0
    );
    // Hamiltonian system: the trapezoidal monodromy is similar to a product of the Cayley
    // transforms (I + h A_k/2)(I - h A_k/2)^-1 of Hamiltonian matrices, so it is symplectic up
    // to similarity and its multipliers come in pairs mu, 1/conj(mu); with all of them on the
    // unit circle the undamped system is stable at 600 rpm.
    assert_eq!(moduli.len(), 36);
    for (small, large) in moduli.iter().rev().zip(&moduli) {
        assert!((small * large - 1.0).abs() < 1e-10, "{moduli:?}");
        assert!((large - 1.0).abs() < 1e-10, "{moduli:?}");
    }
    let product: f64 = moduli.iter().product();
    assert!((product - 1.0).abs() < 1e-10);
    let mut sim = simulation(m, IntegratorKind::Newmark);
    let arnoldi = sim.floquet_multipliers(OMEGA, steps, 8).unwrap();
    eprintln!(
        "undamped: Simulation::floquet_multipliers {:.12?}",
        arnoldi.iter().map(|v| v.norm()).collect::<Vec<_>>()
    );
    for a in &arnoldi {
        assert!((a.norm() - 1.0).abs() < 1e-9, "{a}");
        assert!(nearest(*a, &dense) < 1e-9, "{a}");
    }
}

// ---------------------------------------------------------------------------------------------
// 6. Time integrators
// ---------------------------------------------------------------------------------------------

/// Analytic one-step amplification matrix of generalized-alpha (Newmark for am = af = 0) on
/// q'' + omega^2 q = 0, for the state (q, q', q''), from the defining relations
/// (1-am) a1 + am a0 + omega^2 [(1-af) q1 + af q0] = 0, q1 = q0 + h v0 + h^2 [(1/2-b) a0 +
/// b a1], v1 = v0 + h [(1-g) a0 + g a1].
fn amplification(omega: f64, h: f64, spectral_radius: Option<f64>) -> Matrix3<f64> {
    let (am, af) = match spectral_radius {
        None => (0.0, 0.0),
        Some(rho) => ((2.0 * rho - 1.0) / (rho + 1.0), rho / (rho + 1.0)),
    };
    let g = 0.5 - am + af;
    let b = 0.25 * (1.0 - am + af).powi(2);
    let w2 = omega * omega;
    let denominator = (1.0 - am) + (1.0 - af) * w2 * h * h * b;
    let mut a = Matrix3::zeros();
    for column in 0..3 {
        let mut z = [0.0; 3];
        z[column] = 1.0;
        let [q0, v0, a0] = z;
        let a1 = -(am * a0 + w2 * q0 + (1.0 - af) * w2 * (h * v0 + h * h * (0.5 - b) * a0))
            / denominator;
        let q1 = q0 + h * v0 + h * h * ((0.5 - b) * a0 + b * a1);
        let v1 = v0 + h * ((1.0 - g) * a0 + g * a1);
        a[(0, column)] = q1;
        a[(1, column)] = v1;
        a[(2, column)] = a1;
    }
    a
}

/// The integrator's one-step map on mode `mode` of `fem` (frozen, undamped, unloaded), in
/// the modal coordinates (q, q', q'').
fn modal_step(
    fem: &ElasticLinkage,
    integrator: &mut Integrator,
    mode: &Mode,
    h: f64,
) -> Matrix3<f64> {
    let n = fem.free_dofs();
    let zero = vec![0.0; n];
    let (mass, _) = fem.dense_matrices();
    let mut a = Matrix3::zeros();
    for column in 0..3 {
        let mut state = ElasticState::zeros(n);
        let target = match column {
            0 => &mut state.displacement,
            1 => &mut state.velocity,
            _ => &mut state.acceleration,
        };
        target.copy_from_slice(mode.shape.as_slice());
        integrator.update_balance(fem, &zero, &mut state);
        integrator.step(fem, &zero, h, &mut state).unwrap();
        for (row, v) in [&state.displacement, &state.velocity, &state.acceleration]
            .iter()
            .enumerate()
        {
            a[(row, column)] = mode.shape.dot(&(&mass * DVector::from_column_slice(v)));
        }
    }
    a
}

/// Spectral radius of an amplification matrix of (q, q', q''), computed on the similar matrix
/// of (q, h q', h^2 q'') for conditioning.
fn spectral_radius(a: &Matrix3<f64>, h: f64) -> f64 {
    let scale = Matrix3::from_fn(|r, c| h.powi(r as i32 - c as i32));
    a.component_mul(&scale)
        .complex_eigenvalues()
        .iter()
        .fold(0.0, |m: f64, v| m.max(v.norm()))
}

#[test]
fn integrators_match_their_analytic_amplification_on_every_mode() {
    let m = benchmark(undamped(), 1);
    let mut fem = ElasticLinkage::new(&Mesh::from_mechanism(&m), FemOptions::default()).unwrap();
    fem.set_configuration(&motions_at(&m, CrankMotion::default()))
        .unwrap();
    let modes = modes_with_omega(&fem);
    let (w_low, w_high) = (modes[0].1, modes[modes.len() - 1].1);
    // omega_1 h = 0.3; the highest mode then has omega h in the thousands.
    let h = 0.3 / w_low;
    eprintln!(
        "frozen at 0 deg: f1 {:.3} Hz, f18 {:.1} Hz, h {h:.3e} s",
        modes[0].0.frequency,
        modes[modes.len() - 1].0.frequency
    );
    for kind in [None, Some(1.0), Some(0.8), Some(0.5), Some(0.0)] {
        let integrator_kind = match kind {
            None => IntegratorKind::Newmark,
            Some(rho) => IntegratorKind::GeneralizedAlpha {
                spectral_radius: rho,
            },
        };
        let mut integrator = Integrator::new(&fem, integrator_kind);
        for (mode, w) in &modes {
            let code = modal_step(&fem, &mut integrator, mode, h);
            let exact = amplification(*w, h, kind);
            // Entries scaled to the state's units: q, q' h, q'' h^2.
            let scale = Matrix3::from_fn(|r, c| h.powi(r as i32 - c as i32));
            let error = (code - exact).component_mul(&scale).abs().max();
            assert!(error < 1e-9, "{kind:?}, {} Hz: {error:e}", mode.frequency);
        }
        let radius_low = spectral_radius(&amplification(w_low, h, kind), h);
        let radius_high = spectral_radius(
            &modal_step(&fem, &mut integrator, &modes[modes.len() - 1].0, h),
            h,
        );
        let radius_infinity = spectral_radius(&amplification(1e9, 1.0, kind), 1.0);
        eprintln!(
            "{kind:?}: spectral radius {radius_low:.9} at omega h = 0.3, {radius_high:.6} at \
             omega h = {:.0}, {radius_infinity:.6} at omega h = 1e9",
            w_high * h
        );
        let rho = kind.unwrap_or(1.0);
        // High frequencies are damped to rho_inf; the first mode is barely touched.
        assert!((radius_infinity - rho).abs() < 1e-4, "{radius_infinity}");
        assert!((radius_high - rho).abs() < 0.02, "{radius_high}");
        assert!(radius_high <= 1.0 + 1e-4, "{radius_high}");
        assert!(
            1.0 - radius_low < 0.02 && radius_low <= 1.0 + 1e-6,
            "{radius_low}"
        );
    }
}

#[test]
fn newmark_free_vibration_of_the_frozen_linkage_is_the_first_mode() {
    let m = benchmark(undamped(), 1);
    let crank = CrankMotion {
        angle: 0.7,
        ..Default::default()
    };
    let mut fem = ElasticLinkage::new(&Mesh::from_mechanism(&m), FemOptions::default()).unwrap();
    fem.set_configuration(&motions_at(&m, crank)).unwrap();
    let modes = modes_with_omega(&fem);
    let (mode, w) = &modes[0];
    let (mass, _) = fem.dense_matrices();
    let n = fem.free_dofs();
    let zero = vec![0.0; n];
    let mut integrator = Integrator::new(&fem, IntegratorKind::Newmark);
    let mut state = ElasticState::zeros(n);
    let amplitude = 1e-3;
    for (x, phi) in state.displacement.iter_mut().zip(mode.shape.iter()) {
        *x = amplitude * phi;
    }
    integrator.initialize(&fem, &zero, &mut state).unwrap();
    // Released from the mode shape, the trapezoidal rule gives q_k = cos(k theta) with
    // tan(theta/2) = omega h / 2 exactly.
    let h = 0.05 / w;
    let theta = 2.0 * (0.5 * w * h).atan();
    let mut worst = 0.0f64;
    for k in 1..=400 {
        integrator.step(&fem, &zero, h, &mut state).unwrap();
        let x = DVector::from_column_slice(&state.displacement);
        let q = mode.shape.dot(&(&mass * &x)) / amplitude;
        worst = worst.max((q - (k as f64 * theta).cos()).abs());
        let rest = (&x - &mode.shape * (q * amplitude)).norm() / amplitude;
        assert!(rest < 1e-9, "step {k}: {rest:e}");
    }
    eprintln!(
        "free vibration at {:.4} Hz: largest |q_k - cos(k theta)| {worst:.2e} over 400 steps",
        mode.frequency
    );
    // The phase error after k steps is k theta (dw / w) = 20 dw / w at k = 400: the bound
    // allows the eigen-solver's frequency a relative round-off of 5e-10 (the stiff axial
    // terms cancel in the bending mode; measured 0.7e-9 to 2.4e-9 between roundings of K).
    assert!(worst < 1e-8);
}

/// With objective damping the non-symmetric co-rotation term beta G x1 (G x = sum of
/// omega_e K_e J x_e) is solved for on the right-hand side with a fixed number of
/// corrections. Along a run at 600 rpm, at 1080 and at a coarse 180 steps per revolution,
/// every step's x1 matches the dense solve of the unsplit Newmark equation (average
/// acceleration):
///
/// ```text
/// [4/h^2 M + 2/h (alpha M + beta K) + K - beta G] x1
///     = F1 + M (4/h^2 x0 + 4/h v0 + a0) + (alpha M + beta K)(2/h x0 + v0)
/// ```
#[test]
fn steps_with_objective_damping_solve_the_unsplit_newmark_equation() {
    let damping = Damping {
        alpha: 0.5,
        beta: BETA,
    };
    let mut m = benchmark(damping, 2);
    m.gravity = [0.0, -GRAVITY];
    for steps_per_rev in [1080usize, 180] {
        let mut sim = simulation(m.clone(), IntegratorKind::Newmark);
        let start = CrankMotion {
            angle: 0.3,
            speed: OMEGA,
            acceleration: 0.0,
        };
        sim.start_quasi_static(start).expect("start");
        let h = TAU / OMEGA / steps_per_rev as f64;
        let (c0, c1, c2) = (4.0 / (h * h), 2.0 / h, 4.0 / h);
        let mut worst = 0.0f64;
        for k in 1..=steps_per_rev / 4 {
            let before = sim.state().clone();
            let t = h * k as f64;
            sim.step(
                h,
                CrankMotion {
                    angle: start.angle + OMEGA * t,
                    ..start
                },
            )
            .expect("step");
            let fem = sim.fem();
            let n = fem.free_dofs();
            let (mass, stiffness) = fem.dense_matrices();
            let mut g = DMatrix::zeros(n, n);
            let (mut unit, mut column) = (vec![0.0; n], vec![0.0; n]);
            for j in 0..n {
                unit.fill(0.0);
                unit[j] = 1.0;
                fem.corotation_times(&unit, &mut column);
                g.set_column(j, &DVector::from_column_slice(&column));
            }
            let damping_matrix = &mass * damping.alpha + &stiffness * damping.beta;
            let a = &mass * c0 + &damping_matrix * c1 + &stiffness - &g * damping.beta;
            let x0 = DVector::from_column_slice(&before.displacement);
            let v0 = DVector::from_column_slice(&before.velocity);
            let a0 = DVector::from_column_slice(&before.acceleration);
            let rhs = DVector::from_column_slice(fem.load())
                + &mass * (&x0 * c0 + &v0 * c2 + &a0)
                + &damping_matrix * (&x0 * c1 + &v0);
            let exact = a.lu().solve(&rhs).expect("regular");
            let x1 = DVector::from_column_slice(&sim.state().displacement);
            worst = worst.max((&x1 - &exact).amax() / exact.amax());
        }
        eprintln!("{steps_per_rev} steps/rev: largest |x1 - x1_unsplit| / max |x1| = {worst:.2e}");
        // Three solves at 1080 steps (8.2e-12), four at 180 (1.2e-10): far below the
        // truncation error, (omega h)^2 / 12 = 3e-6 for the crank's first harmonic at 1080
        // steps.
        let bound = if steps_per_rev >= 1080 { 3e-11 } else { 4e-10 };
        assert!(worst < bound, "{steps_per_rev} steps/rev: {worst:e}");
    }
}

#[test]
fn generalized_alpha_is_newmark_at_rho_one_and_second_order_close_below() {
    let m = benchmark(beta(BETA), 1);
    let alpha = |rho: f64| IntegratorKind::GeneralizedAlpha {
        spectral_radius: rho,
    };
    let mut differences = Vec::new();
    for steps in [360, 720] {
        let newmark = periodic_rocker_stress(&m, IntegratorKind::Newmark, steps);
        let stress_peak = peak(newmark.iter().copied());
        let difference = |rho: f64| {
            let other = periodic_rocker_stress(&m, alpha(rho), steps);
            peak(newmark.iter().zip(&other).map(|(a, b)| a - b)) / stress_peak
        };
        let identical = if steps == 360 { difference(1.0) } else { 0.0 };
        differences.push([identical, difference(0.8)]);
    }
    eprintln!(
        "|Newmark - generalized-alpha| / peak stress: rho_inf 1 at 360 steps {:.2e}, \
         rho_inf 0.8 at 360, 720 steps {:.3e} {:.3e}",
        differences[0][0], differences[0][1], differences[1][1]
    );
    // With am = af = 1/2 the sum of the equations of motion at both ends of a step is the
    // generalized-alpha equation: from a consistent state both produce the same steps, up to
    // the co-rotation corrections' tolerance (their counts differ between the two schemes;
    // measured 4e-10).
    assert!(differences[0][0] < 2e-9, "{differences:?}");
    // rho_inf < 1: both second order, so their difference falls by 4 per halving.
    let ratio = differences[0][1] / differences[1][1];
    assert!((ratio - 4.0).abs() < 0.3, "{differences:?}");
}

/// Generalized-alpha without (or with hardly any) numerical dissipation on a refined mesh:
/// its spurious root decays by rho_inf per step, so the period map keeps a cluster of
/// eigenvalues near rho_inf^N in the acceleration (undetermined at rho_inf = 1); the periodic
/// state is then found on (x, v) with the acceleration consistent at the period's start
/// (it did not converge in 400 marches before), and at rho_inf = 1 it is Newmark's.
#[test]
fn generalized_alpha_near_rho_one_reaches_the_periodic_state_on_a_refined_mesh() {
    let m = benchmark(beta(BETA), 4);
    let steps = 360;
    let newmark = periodic_rocker_stress(&m, IntegratorKind::Newmark, steps);
    let stress_peak = peak(newmark.iter().copied());
    for rho in [1.0, 0.9999] {
        let other = periodic_rocker_stress(
            &m,
            IntegratorKind::GeneralizedAlpha {
                spectral_radius: rho,
            },
            steps,
        );
        let gap = peak(newmark.iter().zip(&other).map(|(a, b)| a - b)) / stress_peak;
        eprintln!("rho_inf {rho}: |Newmark - generalized-alpha| / peak stress {gap:.2e}");
        // Measured: 4.5e-10 (rho 1), 4.2e-10 (rho 0.9999).
        assert!(gap < 2e-9, "rho_inf {rho}: {gap:e}");
    }
}

// ---------------------------------------------------------------------------------------------
// 7. Convergence
// ---------------------------------------------------------------------------------------------

#[test]
fn peak_rocker_stress_converges_with_the_mesh() {
    let steps = 360;
    let mut peaks = Vec::new();
    for n in [1, 2, 4, 8, 16] {
        let stress =
            periodic_rocker_stress(&benchmark(beta(BETA), n), IntegratorKind::Newmark, steps);
        peaks.push((n, peak(stress.iter().copied())));
    }
    eprintln!("| elements/link | peak |rocker midspan stress| [MPa], {steps} steps/rev |");
    for (n, p) in &peaks {
        eprintln!("| {n} | {:.4} |", p / 1e6);
    }
    // Halving the elements: the differences of the peaks shrink towards 4 (second order: the
    // stress is the curvature of quadratic elements) from below, pre-asymptotic on the
    // coarse meshes.
    let d: Vec<f64> = peaks.windows(2).skip(1).map(|w| w[0].1 - w[1].1).collect();
    let ratios = [d[0] / d[1], d[1] / d[2]];
    eprintln!("ratios of the successive differences: {ratios:?}");
    assert!(d.iter().all(|d| *d > 0.0), "{peaks:?}");
    assert!((2.6..3.3).contains(&ratios[0]), "{ratios:?}");
    assert!(
        (3.3..4.3).contains(&ratios[1]) && ratios[1] > ratios[0],
        "{ratios:?}"
    );
    // One element per link (the paper's mesh) is 30 % below the refined meshes.
    assert!(peaks[0].1 < 0.72 * peaks[3].1, "{peaks:?}");
}

#[test]
fn periodic_response_converges_at_second_order_in_the_time_step() {
    let m = benchmark(beta(BETA), 1);
    let runs: Vec<Vec<f64>> = [360, 720, 1440]
        .iter()
        .map(|&steps| periodic_rocker_stress(&m, IntegratorKind::Newmark, steps))
        .collect();
    let stress_peak = peak(runs[2].iter().copied());
    let d1 = revolution_difference(&runs[0], &runs[1]) / stress_peak;
    let d2 = revolution_difference(&runs[1], &runs[2]) / stress_peak;
    eprintln!(
        "| steps/rev | peak stress [MPa] |\n| 360 | {:.4} |\n| 720 | {:.4} |\n| 1440 | {:.4} |\n\
         largest change over the revolution: {d1:.3e} (360 -> 720), {d2:.3e} (720 -> 1440)",
        peak(runs[0].iter().copied()) / 1e6,
        peak(runs[1].iter().copied()) / 1e6,
        stress_peak / 1e6
    );
    assert!((d1 / d2 - 4.0).abs() < 0.3, "{d1} {d2}");
}

// ---------------------------------------------------------------------------------------------
// 8. Geometric stiffening
// ---------------------------------------------------------------------------------------------

/// integral over link `link` (one element) of N(x) (dv/dx)^2 dx for the displacement `x`,
/// from the axial forces `n` at its ends and the transverse displacements of its ends and
/// midspan (local y), with the quadratic interpolation v = chord + deflection (1 - r^2).
fn geometric_form(fem: &ElasticLinkage, m: &Mechanism, link: usize, n: [f64; 2], x: &[f64]) -> f64 {
    let l = m.links[link].length;
    let normal = fem.body_motions()[link].normal();
    let joints = m.link_joints(link);
    let end = |j: usize| {
        let d = fem.joint_displacement(joints[j], x);
        normal[0] * d[0] + normal[1] * d[1]
    };
    let deflection = fem.probe(link, 0.5, x).deflection;
    let chord_slope = (end(1) - end(0)) / l;
    gauss3(0.0, l, |s| {
        let r = 2.0 * s / l - 1.0;
        let slope = chord_slope - 4.0 * r / l * deflection;
        let force = n[0] + (n[1] - n[0]) * s / l;
        force * slope * slope
    })
}

#[test]
fn geometric_stiffness_follows_the_axial_forces() {
    let m = benchmark(undamped(), 1);
    let geometric = FemOptions {
        level: ModelLevel::Stiffened,
        ..Default::default()
    };
    // 20 deg: the rocker is compressed (about -2.9 kN), the coupler and crank in tension;
    // 320 deg: the coupler is compressed (-1.8 kN), the rocker in tension.
    let mut shifts = Vec::new();
    for degrees in [20.0f64, 320.0] {
        let motions = motions_at(&m, steady(OMEGA)(degrees.to_radians()));
        let mut plain =
            ElasticLinkage::new(&Mesh::from_mechanism(&m), FemOptions::default()).unwrap();
        let mut stiffened = ElasticLinkage::new(&Mesh::from_mechanism(&m), geometric).unwrap();
        plain.set_configuration(&motions).unwrap();
        stiffened.set_configuration(&motions).unwrap();
        let mut kineto_static = vec![0.0; plain.free_dofs()];
        plain.kineto_static(&mut kineto_static).unwrap();
        let axial: Vec<[f64; 2]> = (0..3)
            .map(|link| {
                [
                    plain.probe(link, 0.0, &kineto_static).axial_force,
                    plain.probe(link, 1.0, &kineto_static).axial_force,
                ]
            })
            .collect();
        let (_, k_plain) = plain.dense_matrices();
        let (_, k_stiffened) = stiffened.dense_matrices();
        let k_geometric = &k_stiffened - &k_plain;
        let modes = modes_with_omega(&plain);
        let stiffened_modes = natural_modes(&stiffened).unwrap();
        for (i, (mode, w)) in modes.iter().take(3).enumerate() {
            let phi = mode.shape.as_slice();
            let parts: Vec<f64> = (0..3)
                .map(|link| geometric_form(&plain, &m, link, axial[link], phi))
                .collect();
            let by_hand: f64 = parts.iter().sum();
            let assembled = mode.shape.dot(&(&k_geometric * &mode.shape));
            // The by-hand form is the textbook N v'^2; the stiffened level's consistent K_G
            // adds -N (v' - psi)^2 - 2 Q psi u' (the exact strains' second variation), of the
            // order of the shear strain over the slope squared: 1.6e-5 (mode 1) to 1.3e-3
            // (mode 3, one element per link) of it here.
            assert!(
                (assembled - by_hand).abs() < 3e-3 * parts.iter().map(|p| p.abs()).sum::<f64>(),
                "{degrees} deg mode {i}: {assembled} vs {by_hand}"
            );
            // First-order perturbation of omega^2 by phi^T K_G phi (phi mass-normalized).
            let predicted = mode.frequency * (1.0 + by_hand / (w * w)).sqrt();
            let actual = stiffened_modes[i].frequency;
            eprintln!(
                "{degrees:>3} deg, mode {}: {:.4} Hz -> {actual:.4} Hz (first order {predicted:.4}); \
                 parts crank {:.1}, coupler {:.1}, rocker {:.1} N/m",
                i + 1,
                mode.frequency,
                parts[0],
                parts[1],
                parts[2]
            );
            assert!(
                (actual - predicted).abs() < 0.25 * (actual - mode.frequency).abs() + 1e-3,
                "{degrees} deg mode {i}"
            );
            if i == 0 {
                shifts.push((actual - mode.frequency, parts.clone(), axial.clone()));
            }
        }
    }
    // Compression softens: at 20 deg the compressed rocker's part is negative and the first
    // frequency drops (48.36 -> 47.48 Hz); at 320 deg the compressed coupler's part is
    // negative, the stretched rocker's positive, and the first frequency rises.
    let (shift_20, parts_20, axial_20) = &shifts[0];
    assert!(axial_20[2][0] < -1000.0 && axial_20[2][1] < -1000.0);
    assert!(parts_20[2] < 0.0 && *shift_20 < -0.5);
    let (shift_320, parts_320, axial_320) = &shifts[1];
    assert!(axial_320[1][0] < -1000.0 && axial_320[1][1] < -1000.0);
    assert!(parts_320[1] < 0.0 && parts_320[2] > 0.0 && *shift_320 > 0.0);
}

#[test]
fn quasi_static_start_at_rest_is_an_equilibrium_with_geometric_stiffening() {
    let mut m = benchmark(beta(BETA), 2);
    m.gravity = [0.0, -GRAVITY];
    for geometric_stiffening in [false, true] {
        let mut sim = AngleDrivenSimulation::new(
            m.clone(),
            ModelOptions {
                level: if geometric_stiffening {
                    ModelLevel::Stiffened
                } else {
                    ModelLevel::Linear
                },
                ..Default::default()
            },
        )
        .unwrap();
        let start = sim.state().displacement.clone();
        let crank = sim.crank();
        for _ in 0..20 {
            sim.step(1e-4, crank).unwrap();
        }
        let drift = peak(
            sim.state()
                .displacement
                .iter()
                .zip(&start)
                .map(|(a, b)| a - b),
        ) / peak(start.iter().copied());
        assert!(drift < 1e-12, "geometric {geometric_stiffening}: {drift:e}");
        assert!(peak(sim.state().velocity.iter().copied()) < 1e-12);
    }
}

// ---------------------------------------------------------------------------------------------
// 9. Snapshots
// ---------------------------------------------------------------------------------------------

fn bits(sim: &AngleDrivenSimulation) -> Vec<u64> {
    let s = sim.state();
    let e = sim.energy();
    let mut out: Vec<u64> = [
        sim.time(),
        sim.crank_torque(),
        sim.kinetic_energy(),
        sim.strain_energy(),
        e.driver_work,
        e.damping_work,
        e.elastic_work,
    ]
    .iter()
    .map(|v| v.to_bits())
    .collect();
    for p in 0..sim.mechanism().probes.len() {
        let r = sim.probe(p);
        out.extend([r.stress, r.deflection, r.axial_force].map(f64::to_bits));
    }
    for j in 0..sim.mechanism().joints.len() {
        out.extend(sim.joint_position(j).map(f64::to_bits));
    }
    for v in [&s.displacement, &s.velocity, &s.acceleration, &s.balance] {
        out.extend(v.iter().map(|x| x.to_bits()));
    }
    out
}

#[test]
fn snapshot_and_restore_are_bit_exact() {
    for integrator in [
        IntegratorKind::Newmark,
        IntegratorKind::GeneralizedAlpha {
            spectral_radius: 0.8,
        },
    ] {
        let mut m = benchmark(beta(BETA), 2);
        m.gravity = [0.0, -GRAVITY];
        let mut sim = simulation(m.clone(), integrator);
        let h = 1e-4;
        let crank = |t: f64| CrankMotion {
            angle: 0.3 + 20.0 * t + 150.0 * t * t,
            speed: 20.0 + 300.0 * t,
            acceleration: 300.0,
        };
        sim.start_quasi_static(crank(0.0)).unwrap();
        for k in 1..=50 {
            sim.step(h, crank(k as f64 * h)).unwrap();
        }
        let saved = sim.snapshot();
        let run = |sim: &mut AngleDrivenSimulation| -> Vec<Vec<u64>> {
            (51..=120)
                .map(|k| {
                    sim.step(h, crank(k as f64 * h)).unwrap();
                    bits(sim)
                })
                .collect()
        };
        let first = run(&mut sim);
        sim.restore(&saved).unwrap();
        let second = run(&mut sim);
        assert_eq!(
            first, second,
            "{integrator:?}: restore into the same simulation"
        );
        // Into a fresh simulation of the same model, elsewhere on its cycle.
        let mut other = simulation(m, integrator);
        other.start_periodic(2.0, OMEGA, 72).unwrap();
        other.restore(&saved).unwrap();
        let third = run(&mut other);
        assert_eq!(
            first, third,
            "{integrator:?}: restore into another simulation"
        );
        // A damaged snapshot is refused and leaves the simulation usable.
        assert!(other.restore(&saved[..saved.len() - 3]).is_err());
        let mut bad = saved.clone();
        bad[0] ^= 1;
        assert!(other.restore(&bad).is_err());
        other.restore(&saved).unwrap();
        assert_eq!(
            first,
            run(&mut other),
            "{integrator:?}: after refused snapshots"
        );
    }
}

#[test]
fn floquet_analysis_leaves_the_running_simulation_untouched() {
    let mut sim = simulation(benchmark(beta(BETA), 1), IntegratorKind::Newmark);
    let h = TAU / OMEGA / 360.0;
    sim.start_quasi_static(steady(OMEGA)(0.5)).unwrap();
    let step = |sim: &mut AngleDrivenSimulation, k: usize| {
        sim.step(h, steady(OMEGA)(0.5 + OMEGA * h * k as f64))
            .unwrap()
    };
    for k in 1..=10 {
        step(&mut sim, k);
    }
    let mut twin = sim.clone();
    let multipliers = twin.floquet_multipliers(OMEGA, 72, 4).unwrap();
    assert_eq!(multipliers.len(), 4);
    for k in 11..=40 {
        step(&mut sim, k);
        step(&mut twin, k);
        assert_eq!(bits(&sim), bits(&twin), "step {k}");
    }
}

/// A step far shorter than the sub-steps (a master's tiny communication step) leaves the run
/// where it was: the state moves by h times its velocity, and the following steps go on as a
/// run whose step there was longer by h (Newmark's update would divide the displacement's
/// round-off by h^2: after a 1e-12 s step the rocker's stress grew to 13 times its size).
/// At every level, with Newmark and generalized-alpha (whose balance the state carries).
#[test]
fn a_tiny_step_leaves_the_run_where_it_was() {
    let levels = [ModelLevel::Linear, ModelLevel::Stiffened, ModelLevel::Exact];
    for (level, integrator) in levels.into_iter().flat_map(|l| {
        [
            IntegratorKind::Newmark,
            IntegratorKind::GeneralizedAlpha {
                spectral_radius: 0.9,
            },
        ]
        .map(|i| (l, i))
    }) {
        let m = benchmark(beta(BETA), 4);
        let rocker = probe_index(&m, "rocker.midspan");
        // 200 steps of 1e-4 s from the periodic state; at the 100th a tiny step first (split)
        // or the step longer by it.
        let run = |tiny: f64, split: bool| {
            let options = ModelOptions {
                level,
                integrator,
                ..Default::default()
            };
            let mut sim = AngleDrivenSimulation::new(m.clone(), options).expect("valid model");
            sim.start_periodic(0.0, OMEGA, 1000).expect("periodic");
            let h = 1e-4;
            let mut t = 0.0;
            let mut stresses = Vec::new();
            for k in 0..200 {
                let mut step = h;
                if k == 100 {
                    if split {
                        let before = sim.state().clone();
                        t += tiny;
                        sim.step(tiny, steady(OMEGA)(OMEGA * t)).expect("tiny step");
                        let after = sim.state();
                        let scale = before
                            .displacement
                            .iter()
                            .fold(0.0f64, |m, x| m.max(x.abs()));
                        for i in 0..after.displacement.len() {
                            let moved = after.displacement[i] - before.displacement[i];
                            let expected = tiny * before.velocity[i];
                            assert!(
                                (moved - expected).abs() <= 1e-9 * scale + 1e-3 * expected.abs(),
                                "{level} {integrator:?} h {tiny:e}, dof {i}: {moved:e} against {expected:e}"
                            );
                        }
                    } else {
                        step += tiny;
                    }
                }
                t += step;
                sim.step(step, steady(OMEGA)(OMEGA * t)).expect("step");
                stresses.push(sim.probe(rocker).stress);
            }
            stresses
        };
        for tiny in [1e-8, 1e-12, 1e-17] {
            let (split, longer) = (run(tiny, true), run(tiny, false));
            let peak = peak(longer.iter().copied());
            let gap = split
                .iter()
                .zip(&longer)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            // Generalized-alpha's acceleration is its scheme's, not the equation of
            // motion's, to the scheme's error: the tiny step restarts it from the equation of
            // motion, as a start does (measured 1.8e-6 of the peak at most; Newmark 5.2e-9).
            let bound = match integrator {
                IntegratorKind::Newmark | IntegratorKind::Automatic { .. } => 3e-8,
                IntegratorKind::GeneralizedAlpha { .. } => 1e-5,
            };
            eprintln!(
                "{level} {integrator:?} h {tiny:e}: gap {:.1e} of the peak",
                gap / peak
            );
            assert!(
                gap <= bound * peak,
                "{level} {integrator:?} h {tiny:e}: gap {gap:e} of a peak {peak:e}"
            );
        }
    }
}
