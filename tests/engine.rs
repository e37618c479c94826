//! Physics checks of the KED engine on the Nath & Ghosh four-bar: dof count, rigid limit,
//! energy balance, periodic steady state, Floquet multipliers, time integrators, mesh and
//! time-step convergence, geometric stiffening and bit-exact snapshots.
//!
//! Every reference value is computed inside the test from something other than the code under
//! test (closed-form kinematics, statics by hand, analytic integrator recurrences, dense
//! eigen-analysis).

use std::f64::consts::{PI, TAU};

use ked_fmu::fem::assembly::{ElasticLinkage, FemOptions};
use ked_fmu::fem::integrator::{ElasticState, Integrator, IntegratorKind};
use ked_fmu::fem::modes::natural_modes;
use ked_fmu::fem::steady::march_period;
use ked_fmu::kinematics::{Kinematics, four_bar_closed_form};
use ked_fmu::mechanism::{Damping, Mechanism};
use ked_fmu::model::{ModelOptions, RevolutionSample, Simulation};
use ked_fmu::motion::{CrankMotion, LinkMotion};
use nalgebra::{Complex, DMatrix, DVector};

/// 600 rpm [rad/s].
const OMEGA: f64 = 600.0 * TAU / 60.0;
/// Stiffness-proportional damping used where a damped benchmark is wanted [s].
const BETA: f64 = 1.4e-4;

/// The benchmark with explicit damping and `elements` elements per link.
fn benchmark(damping: Damping, elements: usize) -> Mechanism {
    let mut m = Mechanism::four_bar_benchmark();
    m.damping = damping;
    m.set_elements_per_link(elements);
    m
}

fn beta(beta: f64) -> Damping {
    Damping { alpha: 0.0, beta }
}

/// Scales every material's E and G by `factor`.
fn stiffen(m: &mut Mechanism, factor: f64) {
    for material in &mut m.materials {
        material.youngs_modulus *= factor;
        material.shear_modulus *= factor;
    }
}

fn simulation(m: Mechanism, integrator: IntegratorKind) -> Simulation {
    Simulation::new(
        m,
        ModelOptions {
            integrator,
            ..Default::default()
        },
    )
    .expect("valid model")
}

fn probe_index(sim: &Simulation, name: &str) -> usize {
    sim.mechanism()
        .probes
        .iter()
        .position(|p| p.name == name)
        .expect("probe exists")
}

/// One revolution of the periodic steady state at 600 rpm from crank angle 0, sampled at
/// every step.
fn periodic_revolution(sim: &mut Simulation, steps: usize) -> Vec<RevolutionSample> {
    let report = sim
        .start_periodic(0.0, OMEGA, steps)
        .expect("periodic state");
    assert!(report.residual <= 1e-8, "{report:?}");
    sim.revolution(OMEGA, steps, 1).expect("revolution")
}

fn peak(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0, |m, v| m.max(v.abs()))
}

/// Rigid motions of every link over one revolution at constant speed `OMEGA`, `steps`
/// samples from crank angle 0.
fn revolution_motions(m: &Mechanism, steps: usize) -> Vec<Vec<LinkMotion>> {
    let mut kinematics = Kinematics::new(m.linkage()).expect("assembles");
    let mut motions = vec![LinkMotion::default(); m.links.len()];
    (0..steps)
        .map(|k| {
            let crank = CrankMotion {
                angle: TAU * k as f64 / steps as f64,
                speed: OMEGA,
                acceleration: 0.0,
            };
            kinematics.solve(&crank, &mut motions).expect("moves");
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

/// Rigid-body inverse-dynamics torque [N m] at crank angle `theta` and constant speed
/// `OMEGA`, from the power balance tau omega = dE_kin/dt with the closed-form four-bar:
/// every link a uniform bar of mass m and centroidal inertia m (L^2 + h^2)/12 (the
/// Timoshenko rotary inertia rho I per length adds m h^2/12), plus the flywheel on the rocker.
fn rigid_torque(m: &Mechanism, theta: f64) -> f64 {
    let [a2, a3, a4, a1] = lengths(m);
    let motion = CrankMotion {
        angle: theta,
        speed: OMEGA,
        acceleration: 0.0,
    };
    let angles = four_bar_closed_form(a2, a3, a4, a1, &motion, true).expect("assembles");
    let [t3, w3, e3] = angles.coupler;
    let [t4, w4, e4] = angles.rocker;
    let e = |t: f64| [t.cos(), t.sin()];
    let n = |t: f64| [-t.sin(), t.cos()];
    // Centre of mass velocity and acceleration of a bar from a point (p_v, p_a) along angle t
    // with angular velocity w and acceleration al, at distance l/2.
    let centre = |pv: [f64; 2], pa: [f64; 2], t: f64, w: f64, al: f64, l: f64| {
        let (et, nt) = (e(t), n(t));
        let v = [pv[0] + 0.5 * l * w * nt[0], pv[1] + 0.5 * l * w * nt[1]];
        let a = [
            pa[0] + 0.5 * l * (al * nt[0] - w * w * et[0]),
            pa[1] + 0.5 * l * (al * nt[1] - w * w * et[1]),
        ];
        (v, a)
    };
    let b_v = [a2 * OMEGA * n(theta)[0], a2 * OMEGA * n(theta)[1]];
    let b_a = [
        -a2 * OMEGA * OMEGA * e(theta)[0],
        -a2 * OMEGA * OMEGA * e(theta)[1],
    ];
    let bars = [
        (
            0,
            centre([0.0; 2], [0.0; 2], theta, OMEGA, 0.0, a2),
            OMEGA,
            0.0,
        ),
        (1, centre(b_v, b_a, t3, w3, e3, a3), w3, e3),
        (2, centre([0.0; 2], [0.0; 2], t4, w4, e4, a4), w4, e4),
    ];
    let mut power = 0.0;
    for (link, (v, a), w, al) in bars {
        let material = m.link_material(link);
        let section = m.link_section(link);
        let l = m.links[link].length;
        let mass = material.density * section.area * l;
        let h = section.outer_fibre * 2.0;
        let inertia = mass * (l * l + h * h) / 12.0;
        power += mass * (v[0] * a[0] + v[1] * a[1]) + inertia * w * al;
    }
    let flywheel = m.inertias[0].inertia;
    power += flywheel * w4 * e4;
    power / OMEGA
}

/// Outer-fibre stress [Pa] at the rocker's midspan in the kineto-static state, by hand: the
/// rocker turns about the fixed pivot D, so its transverse inertia load is -rho A alpha4 s
/// (s from D), its distributed inertia moment -rho I alpha4 and the flywheel's moment at D
/// -J alpha4; the pin at C carries no moment, so moment equilibrium about D fixes the pin's
/// transverse force and the bending moment at L/2 is alpha4 (rho A L^3 / 16 + J / 2) (the rotary
/// inertia cancels). Stress = M c / I, > 0 for tension on the rocker's -y side.
fn rocker_kineto_static_stress(m: &Mechanism, theta: f64) -> f64 {
    let [a2, a3, a4, a1] = lengths(m);
    let motion = CrankMotion {
        angle: theta,
        speed: OMEGA,
        acceleration: 0.0,
    };
    let alpha4 = four_bar_closed_form(a2, a3, a4, a1, &motion, true)
        .expect("assembles")
        .rocker[2];
    let rocker = m.link_index("rocker").unwrap();
    let section = m.link_section(rocker);
    let rho_a = m.link_material(rocker).density * section.area;
    let moment = alpha4 * (rho_a * a4.powi(3) / 16.0 + 0.5 * m.inertias[0].inertia);
    moment * section.outer_fibre / section.second_moment
}

#[test]
fn benchmark_has_18_free_dofs_per_element_per_link() {
    for n in [1, 2, 3, 5, 8] {
        let m = benchmark(Damping::default(), n);
        // Independent count: the two moving joints (B, C) have 2 translations each; every link
        // has 2 n - 1 inner nodes with 2 translations; every node of every link has its own
        // rotation, except the crank's at the driven pivot.
        let moving_joints = m.joints.iter().filter(|j| j.ground.is_none()).count();
        let nodes_per_link = 2 * n + 1;
        let expected = 2 * moving_joints
            + m.links.len() * (2 * (nodes_per_link - 2))
            + m.links.len() * nodes_per_link
            - 1;
        assert_eq!(expected, 18 * n);
        let sim = simulation(m.clone(), IntegratorKind::Newmark);
        assert_eq!(sim.dof_count(), 18 * n);
        let fem = ElasticLinkage::new(&m, FemOptions::default()).unwrap();
        assert_eq!(fem.free_dofs(), 18 * n);
        // 4 joints x 2 translations, inner nodes, all rotations.
        assert_eq!(
            fem.total_dofs(),
            8 + 3 * 2 * (nodes_per_link - 2) + 3 * nodes_per_link
        );
    }
}

#[test]
fn rigid_limit_torque_and_stress() {
    let steps = 360;
    let base = benchmark(Damping::default(), 1);
    let rigid: Vec<f64> = (0..steps)
        .map(|k| rigid_torque(&base, TAU * k as f64 / steps as f64))
        .collect();
    let rigid_peak = peak(rigid.iter().copied());
    // Kineto-static midspan stress of the same mesh (independent of E).
    let mut sim = simulation(base.clone(), IntegratorKind::Newmark);
    let rocker = probe_index(&sim, "rocker.midspan");
    let kineto_static: Vec<f64> = (0..steps)
        .map(|k| {
            sim.start_quasi_static(CrankMotion {
                angle: TAU * k as f64 / steps as f64,
                speed: OMEGA,
                acceleration: 0.0,
            })
            .unwrap();
            sim.probe(rocker).stress
        })
        .collect();
    let static_peak = peak(kineto_static.iter().copied());
    let mut torque_errors = Vec::new();
    let mut stress_gaps = Vec::new();
    for factor in [100.0, 1000.0, 10000.0] {
        let mut m = base.clone();
        stiffen(&mut m, factor);
        // beta / factor keeps the first mode's decay per revolution as in the benchmark.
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
            "E x {factor:>5}: torque error {torque_error:.3e} of peak {rigid_peak:.1} N m, \
             stress gap {stress_gap:.3e} of peak {:.2} MPa",
            static_peak / 1e6
        );
        torque_errors.push(torque_error);
        stress_gaps.push(stress_gap);
    }
    let hand_error = peak((0..steps).map(|k| {
        kineto_static[k] - rocker_kineto_static_stress(&base, TAU * k as f64 / steps as f64)
    })) / static_peak;
    eprintln!("kineto-static 1 element vs hand: {hand_error:.3e}");
}

#[test]
fn explore_kinetostatic_mesh() {
    for n in [1usize, 2, 3, 4, 8, 16, 32] {
        let base = benchmark(Damping::default(), n);
        let mut sim = simulation(base.clone(), IntegratorKind::Newmark);
        let rocker = probe_index(&sim, "rocker.midspan");
        let steps = 72;
        let mut err: f64 = 0.0;
        let mut pk: f64 = 0.0;
        for k in 0..steps {
            let th = TAU * k as f64 / steps as f64;
            sim.start_quasi_static(CrankMotion {
                angle: th,
                speed: OMEGA,
                acceleration: 0.0,
            })
            .unwrap();
            let s = sim.probe(rocker).stress;
            let h = rocker_kineto_static_stress(&base, th);
            err = err.max((s - h).abs());
            pk = pk.max(h.abs());
        }
        eprintln!("n {n}: max err {:.4e} rel {:.4e}", err, err / pk);
    }
}

/// Energy residual and the strain-energy gap of a run of `steps` steps of `h` from `sim`'s
/// current state, the crank following `crank(t)`.
fn energy_run(
    sim: &mut Simulation,
    h: f64,
    steps: usize,
    crank: impl Fn(f64) -> CrankMotion,
) -> [f64; 6] {
    let mut fem = sim.fem().clone();
    let e0 = sim.kinetic_energy();
    let u0 = sim.strain_energy();
    let mut records = vec![(
        sim.fem().link_motions().to_vec(),
        sim.state().displacement.clone(),
    )];
    let mut peak_u: f64 = 0.0;
    for k in 1..=steps {
        sim.step(h, crank(k as f64 * h)).unwrap();
        records.push((
            sim.fem().link_motions().to_vec(),
            sim.state().displacement.clone(),
        ));
        peak_u = peak_u.max(sim.strain_energy());
    }
    let e = sim.energy();
    let d_kin = sim.kinetic_energy() - e0;
    let d_u = sim.strain_energy() - u0;
    let residual = e.driver_work + e.external_work - (d_kin + e.damping_work + e.elastic_work);
    // integral of 1/2 x^T dK/dt x dt, midpoint rule per step.
    let mut kdot = 0.0;
    for w in records.windows(2) {
        let mid: Vec<f64> = w[0]
            .1
            .iter()
            .zip(&w[1].1)
            .map(|(a, b)| 0.5 * (a + b))
            .collect();
        fem.set_configuration(&w[1].0).unwrap();
        let u1 = fem.strain_energy(&mid);
        fem.set_configuration(&w[0].0).unwrap();
        let u0 = fem.strain_energy(&mid);
        kdot += u1 - u0;
    }
    eprintln!(
        "driver {:.6e} ext {:.3e} dkin {:.6e} damping {:.6e} elastic {:.6e} residual {:.3e} dU {:.6e} gap {:.6e} kdot {:.6e} peakU {:.4e}",
        e.driver_work,
        e.external_work,
        d_kin,
        e.damping_work,
        e.elastic_work,
        residual,
        d_u,
        e.elastic_work - d_u,
        kdot,
        peak_u
    );
    [
        e.driver_work,
        residual,
        e.damping_work,
        e.elastic_work - d_u,
        kdot,
        peak_u,
    ]
}

#[test]
fn explore_energy() {
    for steps in [360usize, 720, 1440] {
        let mut sim = simulation(benchmark(beta(BETA), 1), IntegratorKind::Newmark);
        sim.start_periodic(0.0, OMEGA, steps).unwrap();
        let h = TAU / OMEGA / steps as f64;
        eprint!("periodic {steps}: ");
        energy_run(&mut sim, h, steps, |t| CrankMotion {
            angle: OMEGA * t,
            speed: OMEGA,
            acceleration: 0.0,
        });
    }
    for steps in [360usize, 720, 1440] {
        let mut sim = simulation(benchmark(beta(BETA), 1), IntegratorKind::Newmark);
        let t_ramp = 0.1;
        let eps = OMEGA / t_ramp;
        let h = t_ramp / steps as f64;
        eprint!("transient {steps}: ");
        energy_run(&mut sim, h, 2 * steps, |t| {
            if t <= t_ramp {
                CrankMotion {
                    angle: 0.5 * eps * t * t,
                    speed: eps * t,
                    acceleration: eps,
                }
            } else {
                CrankMotion {
                    angle: 0.5 * eps * t_ramp * t_ramp + OMEGA * (t - t_ramp),
                    speed: OMEGA,
                    acceleration: 0.0,
                }
            }
        });
    }
}
