//! Torque-driven KED simulation: rigid limit against an independent integration of the rigid
//! one-degree-of-freedom equation, energy balance, and consistency with the angle-driven
//! periodic steady state.

use ked_fmu::fem::integrator::IntegratorKind;
use ked_fmu::kinematics::four_bar_closed_form;
use ked_fmu::mechanism::{Damping, Mechanism};
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::TorqueDrivenSimulation;
use ked_fmu::sim::{AngleDrivenSimulation, DriveInputs, ModelLevel, ModelOptions, Start};

/// Generalized-alpha at the FMUs' default spectral radius at infinity.
const GENERALIZED_ALPHA: IntegratorKind = IntegratorKind::GeneralizedAlpha {
    spectral_radius: 0.9,
};
/// The torque FMU's default integrator.
const AUTOMATIC: IntegratorKind = IntegratorKind::Automatic {
    spectral_radius: 0.9,
};

const OMEGA: f64 = 600.0 * 2.0 * std::f64::consts::PI / 60.0;

/// The benchmark with E and G scaled by `factor`, and beta by 1/sqrt(factor) so that the
/// modal damping ratios stay the same.
fn stiff(factor: f64) -> Mechanism {
    let mut m = Mechanism::four_bar_benchmark();
    for material in &mut m.materials {
        material.youngs_modulus *= factor;
        material.shear_modulus *= factor;
    }
    m.damping.beta /= factor.sqrt();
    m
}

/// Rigid generalized inertia I(theta) = 2 E_kin(theta, omega = 1) of the benchmark from the
/// closed-form four-bar: bars of mass rho A L with centroidal inertia m (L^2 + h^2) / 12, and
/// the flywheel on the rocker.
fn rigid_inertia(theta: f64) -> f64 {
    let m = Mechanism::four_bar_benchmark();
    let (a, b, c, d) = (0.3048, 0.9144, 0.762, 0.9144);
    let h = 0.0254;
    let rho_a = m.materials[0].density * h * h;
    let unit = CrankMotion {
        angle: theta,
        speed: 1.0,
        acceleration: 0.0,
    };
    let f = four_bar_closed_form(a, b, c, d, &unit, true).expect("assembles");
    let (phi2, w2) = (f.coupler[0], f.coupler[1]);
    let w3 = f.rocker[1];
    let bar = |length: f64| {
        let mass = rho_a * length;
        (mass, mass * (length * length + h * h) / 12.0)
    };
    let (m1, i1) = bar(a);
    let (m2, i2) = bar(b);
    let (m3, i3) = bar(c);
    // Crank about A; rocker about D; coupler: velocity of its centre.
    let crank = i1 + m1 * (a / 2.0).powi(2);
    let rocker = i3 + m3 * (c / 2.0).powi(2) + m.inertias[0].inertia * 1.0;
    let vb = [-a * theta.sin(), a * theta.cos()];
    let vg = [
        vb[0] - w2 * (b / 2.0) * phi2.sin(),
        vb[1] + w2 * (b / 2.0) * phi2.cos(),
    ];
    crank + m2 * (vg[0] * vg[0] + vg[1] * vg[1]) + i2 * w2 * w2 + rocker * w3 * w3
}

/// theta'' of the rigid equation I theta'' + I'/2 theta'^2 = tau.
fn rigid_acceleration(theta: f64, omega: f64, tau: f64) -> f64 {
    let e = 1e-5;
    let di = (rigid_inertia(theta + e) - rigid_inertia(theta - e)) / (2.0 * e);
    (tau - 0.5 * di * omega * omega) / rigid_inertia(theta)
}

fn rk4(theta0: f64, omega0: f64, tau: f64, duration: f64, steps: usize) -> (f64, f64) {
    let h = duration / steps as f64;
    let (mut th, mut w) = (theta0, omega0);
    for _ in 0..steps {
        let k1 = (w, rigid_acceleration(th, w, tau));
        let k2 = (
            w + 0.5 * h * k1.1,
            rigid_acceleration(th + 0.5 * h * k1.0, w + 0.5 * h * k1.1, tau),
        );
        let k3 = (
            w + 0.5 * h * k2.1,
            rigid_acceleration(th + 0.5 * h * k2.0, w + 0.5 * h * k2.1, tau),
        );
        let k4 = (
            w + h * k3.1,
            rigid_acceleration(th + h * k3.0, w + h * k3.1, tau),
        );
        th += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        w += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
    }
    (th, w)
}

#[test]
fn generalized_inertia_equals_the_rigid_bodies() {
    let sim = TorqueDrivenSimulation::new(stiff(1.0), ModelOptions::default()).unwrap();
    let i = sim.generalized_inertia();
    let reference = rigid_inertia(0.0);
    assert!(
        (i - reference).abs() < 1e-9 * reference,
        "I(0) = {i}, rigid bodies {reference}"
    );
}

#[test]
fn rigid_limit_matches_the_one_dof_equation() {
    // Stiff links, coasting (tau = 0) and driven (tau = 20 N m) from 600 rpm; the gap to the
    // rigid solution falls like 1/E.
    for tau in [0.0, 20.0] {
        let duration = 0.15;
        let (theta_ref, omega_ref) = rk4(0.3, OMEGA, tau, duration, 6000);
        let mut gaps = Vec::new();
        for factor in [100.0, 1000.0] {
            let mut sim =
                TorqueDrivenSimulation::new(stiff(factor), ModelOptions::default()).unwrap();
            sim.start_quasi_static(0.3, OMEGA, tau).unwrap();
            sim.advance(duration, tau, 0.0, 2.5e-5).unwrap();
            let c = sim.crank();
            gaps.push(((c.angle - theta_ref).abs(), (c.speed - omega_ref).abs()));
            eprintln!(
                "tau {tau} N m, E x{factor}: angle {} rad (rigid {theta_ref}), speed {} rad/s (rigid {omega_ref})",
                c.angle, c.speed
            );
        }
        let (angle_gap, speed_gap) = gaps[1];
        assert!(angle_gap < 2e-3, "tau {tau}: angle gap {angle_gap:e} rad");
        assert!(speed_gap < 0.1, "tau {tau}: speed gap {speed_gap:e} rad/s");
        assert!(
            gaps[0].0 > 5.0 * angle_gap,
            "tau {tau}: the angle gap does not fall with E: {gaps:?}"
        );
        // The speed change itself is far larger than the gap: the test can tell.
        assert!((omega_ref - OMEGA).abs() > 100.0 * speed_gap);
    }
}

#[test]
fn energy_balance_over_several_revolutions() {
    let mut m = Mechanism::four_bar_benchmark();
    m.damping = Damping {
        alpha: 2.0,
        beta: 1.4e-4,
    };
    let mut sim = TorqueDrivenSimulation::new(m, ModelOptions::default()).unwrap();
    sim.start_quasi_static(0.0, OMEGA, 0.0).unwrap();
    let e0 = sim.kinetic_energy();
    let u0 = sim.strain_energy();
    let tau = 150.0;
    sim.advance(0.3, tau, 0.0, 5e-5).unwrap();
    let e = sim.energy();
    let du = sim.strain_energy() - u0;
    let lhs = e.driver_work + e.external_work;
    let rhs = (sim.kinetic_energy() - e0) + du + e.damping_work;
    assert!(e.driver_work > 10.0, "input work {}", e.driver_work);
    assert!(e.damping_work > 0.0);
    assert!(
        (lhs - rhs).abs() < 2e-3 * e.driver_work.abs(),
        "input {lhs} J, kinetic + damping + elastic {rhs} J"
    );
    // The integrated elastic power is the change of strain energy.
    assert!(
        (e.elastic_work - du).abs() < 2e-3 * e.driver_work.abs(),
        "elastic work {} J, change of strain energy {du} J",
        e.elastic_work
    );
    eprintln!(
        "input {:.4} J, dE_kin {:.4} J, damping {:.4} J, elastic {:.4} J, dU {:.4} J",
        e.driver_work,
        sim.kinetic_energy() - e0,
        e.damping_work,
        e.elastic_work,
        du
    );
}

#[test]
fn angle_driven_torque_history_keeps_the_crank_at_speed() {
    let steps = 1080;
    let h = 2.0 * std::f64::consts::PI / OMEGA / steps as f64;
    let mechanism = Mechanism::four_bar_benchmark();
    let mut driven =
        AngleDrivenSimulation::new(mechanism.clone(), ModelOptions::default()).unwrap();
    driven.start_periodic(0.0, OMEGA, steps).unwrap();
    let start = driven.state().clone();
    let torque0 = driven.crank_torque();
    let mut torques = Vec::with_capacity(steps);
    let mut stresses = Vec::with_capacity(steps);
    for k in 1..=steps {
        let crank = CrankMotion {
            angle: OMEGA * h * k as f64,
            speed: OMEGA,
            acceleration: 0.0,
        };
        driven.step(h, crank).unwrap();
        torques.push(driven.crank_torque());
        stresses.push(driven.probe(0).stress);
    }
    let mut sim = TorqueDrivenSimulation::new(mechanism, ModelOptions::default()).unwrap();
    sim.start_from(0.0, OMEGA, torque0, &start.displacement, &start.velocity)
        .unwrap();
    assert!(sim.crank().acceleration.abs() < 1e-6 * OMEGA * OMEGA);
    let peak = stresses.iter().fold(0.0f64, |m, s| m.max(s.abs()));
    let (mut speed_gap, mut stress_gap) = (0.0f64, 0.0f64);
    for (k, tau) in torques.iter().enumerate() {
        sim.step(h, *tau).unwrap();
        speed_gap = speed_gap.max((sim.crank().speed - OMEGA).abs());
        stress_gap = stress_gap.max((sim.probe(0).stress - stresses[k]).abs());
    }
    let angle_gap = (sim.crank().angle - 2.0 * std::f64::consts::PI).abs();
    eprintln!(
        "over one revolution: speed gap {speed_gap:e} rad/s, angle gap {angle_gap:e} rad, stress gap {:e} of peak",
        stress_gap / peak
    );
    assert!(speed_gap < 1e-6 * OMEGA, "speed gap {speed_gap:e} rad/s");
    assert!(angle_gap < 1e-6, "angle gap {angle_gap:e} rad");
    assert!(stress_gap < 1e-6 * peak, "stress gap {stress_gap:e} Pa");
}

/// Under Newmark and generalized-alpha (whose state carries the share of the step's start in
/// the next step's equations), on the benchmark and on the torque FMU's crank without a rotor
/// (automatic: generalized-alpha).
#[test]
fn snapshot_restore_is_bit_exact() {
    for (integrator, bare) in [
        (IntegratorKind::Newmark, false),
        (GENERALIZED_ALPHA, false),
        (AUTOMATIC, true),
    ] {
        let mechanism = if bare {
            with_drive_inertia(0.0)
        } else {
            Mechanism::four_bar_benchmark()
        };
        let options = ModelOptions {
            integrator,
            ..Default::default()
        };
        let mut sim = TorqueDrivenSimulation::new(mechanism.clone(), options).unwrap();
        sim.start_quasi_static(0.0, OMEGA, 0.0).unwrap();
        assert_eq!(
            sim.generalized_alpha(),
            integrator != IntegratorKind::Newmark
        );
        sim.advance(0.01, 50.0, 0.0, 1e-4).unwrap();
        let saved = sim.snapshot();
        // Into a fresh simulation too (another instance), started elsewhere.
        let mut fresh = TorqueDrivenSimulation::new(mechanism, options).unwrap();
        fresh.start_quasi_static(1.0, 0.0, 0.0).unwrap();
        fresh.restore(&saved).unwrap();
        fresh.advance(0.01, 80.0, 0.0, 1e-4).unwrap();
        sim.advance(0.01, 80.0, 0.0, 1e-4).unwrap();
        let first = (sim.crank(), sim.probe(0).stress);
        sim.restore(&saved).unwrap();
        sim.advance(0.01, 80.0, 0.0, 1e-4).unwrap();
        let second = (sim.crank(), sim.probe(0).stress);
        let third = (fresh.crank(), fresh.probe(0).stress);
        assert_eq!(first.0.angle.to_bits(), third.0.angle.to_bits());
        assert_eq!(
            first.0.acceleration.to_bits(),
            third.0.acceleration.to_bits()
        );
        assert_eq!(first.1.to_bits(), third.1.to_bits());
        assert_eq!(first.0.angle.to_bits(), second.0.angle.to_bits());
        assert_eq!(first.0.speed.to_bits(), second.0.speed.to_bits());
        assert_eq!(
            first.0.acceleration.to_bits(),
            second.0.acceleration.to_bits()
        );
        assert_eq!(first.1.to_bits(), second.1.to_bits());
        assert!(sim.restore(&saved[..saved.len() - 3]).is_err());
        assert!(sim.restore(b"garbage").is_err());
    }
}

#[test]
fn strain_energy_angle_derivative_matches_finite_differences() {
    use ked_fmu::fem::Mesh;
    use ked_fmu::fem::assembly::{ElasticLinkage, FemOptions};
    use ked_fmu::kinematics::Kinematics;
    use ked_fmu::motion::LinkMotion;
    let mechanism = Mechanism::four_bar_benchmark();
    let mut kinematics = Kinematics::new(mechanism.linkage()).unwrap();
    let mut fem =
        ElasticLinkage::new(&Mesh::from_mechanism(&mechanism), FemOptions::default()).unwrap();
    let mut motions = vec![LinkMotion::default(); 3];
    let at = |kinematics: &mut Kinematics,
              fem: &mut ElasticLinkage,
              motions: &mut Vec<LinkMotion>,
              angle: f64| {
        let unit = CrankMotion {
            angle,
            speed: 1.0,
            acceleration: 0.0,
        };
        kinematics.solve(&unit, motions).unwrap();
        fem.set_configuration(motions).unwrap();
    };
    let theta = 0.7;
    // Some elastic displacement: the kineto-static deflection at 600 rpm.
    let crank = CrankMotion {
        angle: theta,
        speed: OMEGA,
        acceleration: 0.0,
    };
    kinematics.solve(&crank, &mut motions).unwrap();
    fem.set_configuration(&motions).unwrap();
    let mut x = vec![0.0; fem.free_dofs()];
    fem.kineto_static(&mut x).unwrap();
    at(&mut kinematics, &mut fem, &mut motions, theta);
    let rates: Vec<f64> = motions.iter().map(|m| m.angular_velocity).collect();
    let analytic = fem.strain_energy_mode_derivative(&x, &rates);
    let e = 1e-6;
    at(&mut kinematics, &mut fem, &mut motions, theta + e);
    let up = fem.strain_energy(&x);
    at(&mut kinematics, &mut fem, &mut motions, theta - e);
    let down = fem.strain_energy(&x);
    let numeric = (up - down) / (2.0 * e);
    assert!(analytic.abs() > 1.0, "dU/dtheta = {analytic} N m");
    assert!(
        (analytic - numeric).abs() < 1e-6 * analytic.abs(),
        "dU/dtheta: analytic {analytic}, finite difference {numeric}"
    );
}

/// The torque FMU's mechanism with the motor rotor's inertia `inertia` [kg m^2] on the crank.
fn with_drive_inertia(inertia: f64) -> Mechanism {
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
    m
}

/// With no rotor inertia (`drive.inertia` = 0) only the crank's root section turns with the
/// crank angle. Released from the 600 rpm periodic state (which needs -725 N m at 0 rad) with
/// the torque 0, from crank angle 0 and 1e4 rad, the steps run (they failed after one step and
/// after 428 steps), and the coasting linkage loses energy: with no driver work its kinetic
/// plus strain energy falls by what the damping takes (to 40 % of the start's over 0.2 s from
/// 0 rad) and the speed over the last tenth of the run is below 600 rpm on average. In the
/// first steps the released root section's stiff transient raises the energy of the
/// time-discrete solution above the start's (measured +10.3 % from 0 rad): the average
/// acceleration scheme conserves the discrete energy of a linear system, not of the
/// configuration-dependent coefficients over a step that turns the root by a large
/// elastic angle; bounded here by 15 %. A torque of +-1e4 N m on the bare crank (3.7 GPa of
/// bending stress at its root) runs too, in up to 16 sub-steps per step; it takes the linear
/// model far beyond its range (measured: +1e4 N m, largest deflection 0.076 m, energy gained
/// 2422 J of 5747 J driver work; -1e4 N m, 1.5 m, where the run warns that the linear model
/// is no longer meaningful and its energies are not), so only its numbers' finiteness is
/// asserted.
#[test]
fn a_crank_with_no_rotor_inertia_runs_under_any_torque() {
    for angle in [0.0, 1e4] {
        let mut sim =
            TorqueDrivenSimulation::new(with_drive_inertia(0.0), ModelOptions::default()).unwrap();
        sim.start_periodic(angle, OMEGA, 0.0, 1000).unwrap();
        let e0 = sim.kinetic_energy() + sim.strain_energy();
        let steps = 2000;
        let mut largest = 0.0f64;
        let mut late_speed = 0.0;
        for k in 0..steps {
            sim.step(1e-4, 0.0)
                .unwrap_or_else(|e| panic!("from {angle} rad, step {k}: {e}"));
            largest = largest.max(sim.kinetic_energy() + sim.strain_energy());
            if k >= steps - steps / 10 {
                late_speed += sim.crank().speed / (steps / 10) as f64;
            }
        }
        let e = sim.kinetic_energy() + sim.strain_energy();
        eprintln!(
            "from {angle} rad: energy {e0:.3} J -> {e:.3} J (largest {largest:.3} J), mean speed of the last 20 ms {late_speed:.3} rad/s"
        );
        assert!(largest <= 1.15 * e0, "{largest} J > {e0} J");
        assert!(e < 0.9 * e0, "{e} J from {e0} J");
        assert!(
            late_speed < OMEGA && late_speed > 0.5 * OMEGA,
            "{late_speed}"
        );
    }
    for tau in [1e4, -1e4] {
        let mut sim =
            TorqueDrivenSimulation::new(with_drive_inertia(0.0), ModelOptions::default()).unwrap();
        sim.start_periodic(0.0, OMEGA, tau, 1000).unwrap();
        let e0 = sim.kinetic_energy() + sim.strain_energy();
        let mut substeps = 0;
        for k in 0..30 {
            sim.step(1e-4, tau)
                .unwrap_or_else(|e| panic!("tau {tau} N m, step {k}: {e}"));
            substeps = substeps.max(sim.last_substeps());
        }
        let work = tau * sim.crank().angle;
        let gained = sim.kinetic_energy() + sim.strain_energy() - e0;
        let deflection = sim.core().largest_deflection();
        eprintln!(
            "tau {tau} N m: driver work {work:.3} J, energy gained {gained:.3} J, up to {substeps} sub-steps, largest deflection {deflection:.3} m"
        );
        assert!(work > 100.0, "{work} J");
        assert!(gained.is_finite() && deflection.is_finite());
    }
}

/// The crank row's gradient of the pulls (strain energy and damping) in the elastic
/// displacement, which Newton's Jacobian uses, against central differences: linear, and
/// stiffened with the kineto-static forces' angle rate.
#[test]
fn pull_gradient_matches_finite_differences() {
    use ked_fmu::fem::Mesh;
    use ked_fmu::fem::assembly::{ElasticLinkage, FemOptions, ModelLevel};
    use ked_fmu::kinematics::Kinematics;
    use ked_fmu::motion::LinkMotion;
    let mechanism = Mechanism::four_bar_benchmark();
    for level in [ModelLevel::Linear, ModelLevel::Stiffened] {
        let mut kinematics = Kinematics::new(mechanism.linkage()).unwrap();
        kinematics.compute_jerks(true);
        let options = FemOptions {
            level,
            ..FemOptions::default()
        };
        let mut fem = ElasticLinkage::new(&Mesh::from_mechanism(&mechanism), options).unwrap();
        let mut motions = vec![LinkMotion::default(); 3];
        let crank = CrankMotion {
            angle: 0.7,
            speed: OMEGA,
            acceleration: 300.0,
        };
        kinematics.solve(&crank, &mut motions).unwrap();
        fem.set_configuration(&motions).unwrap();
        let mut motion_rates = vec![LinkMotion::default(); 3];
        let at_speed = CrankMotion {
            acceleration: 0.0,
            ..crank
        };
        kinematics
            .angle_derivatives(&at_speed, &mut motion_rates)
            .unwrap();
        fem.set_geometric_stiffness_rate(&motion_rates, crank.acceleration, &[])
            .unwrap();
        let rates: Vec<f64> = motion_rates.iter().map(|m| m.angle).collect();
        let n = fem.free_dofs();
        let mut x = vec![0.0; n];
        fem.kineto_static(&mut x).unwrap();
        let v: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 * 0.9).cos()).collect();
        let pull = |x: &[f64]| {
            fem.strain_energy_mode_derivative(x, &rates) + fem.damping_mode_force(x, &v, &rates)
        };
        let rate_part = fem.geometric_rate_derivative(&x);
        if level == ModelLevel::Stiffened {
            assert!(rate_part.abs() > 1e-3 * pull(&x).abs(), "{rate_part}");
        } else {
            assert_eq!(rate_part, 0.0);
        }
        let mut gradient = vec![0.0; n];
        fem.mode_force_displacement_gradient(&x, &v, &rates, &mut gradient);
        let scale = gradient.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        assert!(scale > 1e3, "gradient {scale}");
        for i in 0..n {
            let e = 1e-7;
            let mut up = x.clone();
            up[i] += e;
            let mut down = x.clone();
            down[i] -= e;
            let numeric = (pull(&up) - pull(&down)) / (2.0 * e);
            assert!(
                (gradient[i] - numeric).abs() < 1e-6 * scale,
                "{level}, dof {i}: analytic {}, finite difference {numeric}",
                gradient[i]
            );
        }
    }
}

/// The energy ledger's mismatch, driver work - damping work - change of kinetic and strain
/// energy, is the time discretization's and falls as h^2: halving the step divides it by
/// about 4 (coasting with a 1 kg m^2 rotor from the 600 rpm quasi-static start, 0.1 s;
/// measured -8.366 J, -2.099 J and -0.525 J at h = 2e-4, 1e-4 and 5e-5 s: ratios 3.985 and
/// 3.998).
/// The ledger integrates the power terms with the trapezoidal rule, which is not the discrete
/// work of the average-acceleration scheme: per step it books the damping with an excess
/// (h/4) dv^T C dv over the scheme's (h/4) (v0 + v1)^T C (v0 + v1), and with q(theta) and
/// K(theta) changing over a step the scheme itself conserves the discrete energy only to
/// O(h^3) per step, so no ledger of the works alone closes to round-off.
#[test]
fn energy_ledger_mismatch_falls_as_the_step_squared() {
    let mismatch = |h: f64| {
        let mut sim =
            TorqueDrivenSimulation::new(with_drive_inertia(1.0), ModelOptions::default()).unwrap();
        sim.start_quasi_static(0.0, OMEGA, 0.0).unwrap();
        let e0 = sim.kinetic_energy() + sim.strain_energy();
        sim.advance(0.1, 0.0, 0.0, h).unwrap();
        let e = sim.energy();
        e.driver_work - e.damping_work - (sim.kinetic_energy() + sim.strain_energy() - e0)
    };
    let m: Vec<f64> = [2e-4, 1e-4, 5e-5].iter().map(|&h| mismatch(h)).collect();
    eprintln!("mismatch at h = 2e-4, 1e-4, 5e-5 s: {m:?} J");
    for pair in m.windows(2) {
        let ratio = pair[0] / pair[1];
        assert!((3.9..4.1).contains(&ratio), "ratio {ratio}: {m:?}");
    }
}

#[test]
fn tiny_start_speeds_step_like_rest() {
    // At 1e-130 to 1e-30 rad/s the elastic displacements are so small that the round-off of the
    // rigid-body terms kept the Newton corrections above their relative tolerance and every
    // step failed; below 1e-15 of the longest link a correction is converged. The run then
    // stays where the one from rest goes: the crank speed stays that small, the outputs finite.
    let mechanism = ked_fmu::fmu::variant_mechanism(
        &Mechanism::four_bar_benchmark(),
        ked_fmu::fmu::Drive::Torque,
    );
    let at_rest = {
        let mut sim =
            TorqueDrivenSimulation::new(mechanism.clone(), ModelOptions::default()).unwrap();
        sim.start_quasi_static(0.0, 0.0, 0.0).unwrap();
        for _ in 0..20 {
            sim.step(1e-4, 0.0).unwrap();
        }
        sim.crank().angle
    };
    for speed in [-1e-300, -1e-130, -1e-60, -1e-30, 1e-30, -1e-20] {
        let mut sim =
            TorqueDrivenSimulation::new(mechanism.clone(), ModelOptions::default()).unwrap();
        sim.start_quasi_static(0.0, speed, 0.0).unwrap();
        for k in 0..20 {
            sim.step(1e-4, 0.0)
                .unwrap_or_else(|e| panic!("{speed:e} rad/s, step {k}: {e}"));
        }
        let crank = sim.crank();
        assert!(crank.speed.is_finite() && crank.acceleration.is_finite());
        assert!(
            (crank.angle - at_rest).abs() < 1e-12 + 1e-2 * at_rest.abs(),
            "{speed:e}: {} vs {at_rest}",
            crank.angle
        );
        assert!(sim.crank_torque().is_finite() && sim.probe(0).stress.is_finite());
    }
}

/// With a rotor on the crank the step's predictor leaves out the elastic dofs' Taylor term
/// (`src/sim/torque.rs`, module docs): the benchmark at 4 elements per link with a 1 kg m^2
/// rotor, 600 rpm, 1080 steps per revolution and a torque step of 50 N m takes about 4
/// Newton iterations per step at every level (measured 3.96 / 3.91 / 4.34 at the levels
/// linear / stiffened / exact; 5.21 / 5.20 / 7.17 with the Taylor term).
#[test]
fn with_a_rotor_a_step_takes_about_four_newton_iterations() {
    for (level, bound) in [
        (ModelLevel::Linear, 4.5),
        (ModelLevel::Stiffened, 4.5),
        (ModelLevel::Exact, 5.0),
    ] {
        let mut m = with_drive_inertia(1.0);
        m.set_elements_per_link(4);
        let mut sim = TorqueDrivenSimulation::new(
            m,
            ModelOptions {
                level,
                ..Default::default()
            },
        )
        .unwrap();
        sim.start_quasi_static(0.0, OMEGA, 0.0).unwrap();
        let h = std::f64::consts::TAU / OMEGA / 1080.0;
        let steps = 200;
        let mut iterations = 0;
        for k in 0..steps {
            sim.step(h, if k > 20 { 50.0 } else { 0.0 }).unwrap();
            iterations += sim.last_iterations();
        }
        let mean = iterations as f64 / steps as f64;
        eprintln!("{level}: {mean:.2} Newton iterations per step");
        assert!(mean <= bound, "{level}: {mean} iterations per step");
    }
}

/// A step far shorter than the sub-steps leaves the torque-driven run where it was: the crank
/// angle moves by h times its speed and the following steps go on as a run whose step there
/// was longer by h (the Newton iteration's tolerance divided by h^2 in the Newmark relations
/// moved the crank speed by 1 % after a 1e-9 s step). With and without a rotor, at every
/// level, under Newmark and generalized-alpha (whose accelerations, the scheme's rather than
/// the equation of motion's, the tiny step keeps: a restart of the scheme there moved the
/// crank speed without a rotor by 8e-2 rad/s whatever h; now 1.8e4 h rad/s at most, 2.2 h
/// with a rotor).
#[test]
fn a_tiny_step_leaves_the_torque_driven_run_where_it_was() {
    for (inertia, level, integrator) in [0.0, 1.0].into_iter().flat_map(|i| {
        [ModelLevel::Linear, ModelLevel::Stiffened, ModelLevel::Exact]
            .into_iter()
            .flat_map(move |l| [IntegratorKind::Newmark, GENERALIZED_ALPHA].map(|g| (i, l, g)))
    }) {
        let m = with_drive_inertia(inertia);
        let run = |tiny: f64, split: bool| {
            let options = ModelOptions {
                level,
                integrator,
                ..Default::default()
            };
            let mut sim = TorqueDrivenSimulation::new(m.clone(), options).expect("valid");
            sim.start_quasi_static(0.3, OMEGA, 20.0).expect("start");
            let h = 1e-4;
            let mut speeds = Vec::new();
            for k in 0..100 {
                let mut step = h;
                if k == 50 {
                    if split {
                        let before = sim.crank();
                        sim.step(tiny, 20.0).expect("tiny step");
                        let after = sim.crank();
                        let moved = after.angle - before.angle;
                        assert!(
                            (moved - tiny * before.speed).abs()
                                <= 1e-3 * tiny * before.speed.abs() + 1e-15,
                            "{inertia} {level}: {moved:e} against {:e}",
                            tiny * before.speed
                        );
                    } else {
                        step += tiny;
                    }
                }
                sim.step(step, 20.0).expect("step");
                speeds.push(sim.crank().speed);
            }
            speeds
        };
        for tiny in [1e-9, 1e-12, 1e-17] {
            let (split, longer) = (run(tiny, true), run(tiny, false));
            let gap = split
                .iter()
                .zip(&longer)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            eprintln!(
                "rotor {inertia}, {level}, {integrator:?}, h {tiny:e}: speed gap {gap:.1e} rad/s"
            );
            // Without a rotor under Newmark the crank's root rings at the step's Nyquist
            // frequency with accelerations of the order of 1e7 rad/s^2 (module docs of the
            // torque drive): the two runs, shifted by h against each other, differ by that
            // times h (measured 1.9e7 h rad/s at most); with a rotor by 2.5e-9 rad/s at most.
            let bound = 1e-7 * OMEGA + if inertia == 0.0 { 5e7 * tiny } else { 0.0 };
            assert!(
                gap <= bound,
                "rotor {inertia}, {level}, h {tiny:e}: {gap:e}"
            );
        }
    }
}

/// A run whose crank has turned many revolutions before goes on as one started at the same
/// configuration near angle 0, apart from the angle's own round-off: the crank rates come from
/// the step's angle increment itself, not from its rounding to the angle's last place (which
/// the Newmark rates divide by h and h^2: the crank acceleration was 3.2e-5 of its range off
/// after 1e5 revolutions, 2.6e-4 after 1e6). Gaps relative to each quantity's range over the
/// run, against eps |angle0| (measured: angle 2.9, speed 0.3 to 0.7, acceleration 8 to 21
/// times it after 1e3, 1e5 and 1e6 revolutions).
#[test]
fn a_crank_far_into_its_run_steps_as_near_angle_zero() {
    for level in [ModelLevel::Linear, ModelLevel::Stiffened, ModelLevel::Exact] {
        far_into_the_run(level);
    }
}

fn far_into_the_run(level: ModelLevel) {
    let revolutions = [0.0, 1e3, 1e5, 1e6];
    let runs: Vec<Vec<[f64; 3]>> = revolutions
        .iter()
        .map(|&turns| {
            let options = ModelOptions {
                level,
                ..Default::default()
            };
            let mut sim = TorqueDrivenSimulation::new(with_drive_inertia(1.0), options).unwrap();
            let angle0 = std::f64::consts::TAU * turns;
            sim.start_quasi_static(angle0, OMEGA, 0.0).unwrap();
            let h = std::f64::consts::TAU / OMEGA / 1080.0;
            (0..200)
                .map(|k| {
                    sim.step(h, if k > 20 { 50.0 } else { 0.0 }).unwrap();
                    let c = sim.crank();
                    [c.angle - angle0, c.speed, c.acceleration]
                })
                .collect()
        })
        .collect();
    let mut range = [0.0f64; 3];
    for sample in &runs[0] {
        for i in 0..3 {
            range[i] = range[i].max(sample[i].abs());
        }
    }
    for (turns, run) in revolutions.iter().zip(&runs).skip(1) {
        let mut worst = [0.0f64; 3];
        for (a, b) in run.iter().zip(&runs[0]) {
            for i in 0..3 {
                worst[i] = worst[i].max((a[i] - b[i]).abs() / range[i]);
            }
        }
        let round_off = f64::EPSILON * std::f64::consts::TAU * turns;
        eprintln!(
            "{level}, from {turns:e} revolutions: largest gaps (angle, speed, acceleration) {:.2e} {:.2e} {:.2e}, eps angle0 {round_off:.2e}",
            worst[0], worst[1], worst[2]
        );
        for (gap, bound) in worst.iter().zip([10.0, 5.0, 100.0]) {
            assert!(*gap < bound * round_off, "{level}, {turns:e}: {worst:?}");
        }
    }
}

/// The crank without a rotor (`drive.inertia` = 0; the seed's mesh, 1 element per link) from
/// rest under a torque of 50 N m, steps of 1e-4 s: Newmark's crank acceleration alternates from step to step about its mean
/// (measured: by +-8,155 rad/s^2 about 268 rad/s^2 over steps 150 to 200, at every level:
/// average acceleration is not L-stable and the root section's stiff, heavily damped mode keeps
/// the step's start acceleration, which no torque change leaves consistent with the stiff
/// root); generalized-alpha at rho_inf = 0.9 damps that spurious alternation by 0.9 per step
/// (measured +-0.2 rad/s^2), with the same mean within 1 % and fewer Newton iterations per step
/// (2.3 to 3.0 against 4.5 to 4.6).
#[test]
fn generalized_alpha_damps_the_ringing_of_a_crank_without_rotor() {
    for level in [ModelLevel::Linear, ModelLevel::Stiffened, ModelLevel::Exact] {
        let run = |integrator: IntegratorKind| {
            let options = ModelOptions {
                integrator,
                level,
                ..Default::default()
            };
            let mut sim = TorqueDrivenSimulation::new(with_drive_inertia(0.0), options).unwrap();
            sim.start_quasi_static(0.0, 0.0, 0.0).unwrap();
            let mut accelerations = vec![];
            let mut iterations = 0;
            for _ in 0..200 {
                sim.step(1e-4, 50.0).unwrap();
                iterations += sim.last_iterations();
                accelerations.push(sim.crank().acceleration);
            }
            let late = &accelerations[150..];
            let pairs = (late.len() - 1) as f64;
            let mean: f64 = late.windows(2).map(|w| 0.5 * (w[0] + w[1])).sum::<f64>() / pairs;
            let alternation: f64 = late
                .windows(2)
                .map(|w| 0.5 * (w[0] - w[1]).abs())
                .sum::<f64>()
                / pairs;
            (mean, alternation, iterations as f64 / 200.0)
        };
        let newmark = run(IntegratorKind::Newmark);
        let alpha = run(GENERALIZED_ALPHA);
        eprintln!(
            "{level}: Newmark (mean, alternation, iterations) {newmark:?}, generalized-alpha {alpha:?}"
        );
        assert!(newmark.1 > 1e3, "{newmark:?}");
        assert!(alpha.1 < 1.0, "{alpha:?}");
        assert!(
            (alpha.0 - newmark.0).abs() < 1e-2 * newmark.0,
            "{alpha:?} {newmark:?}"
        );
        assert!(alpha.2 < newmark.2, "{alpha:?} {newmark:?}");
    }
}

/// The torque FMU's crank without a rotor at its default mesh and level (12 elements per link,
/// stiffened) under a torque that a master samples every 1 ms (50 N m + 700 N m
/// sin(2 pi 10 Hz t), from rest, 50 communication steps) against generalized-alpha at
/// sub-steps of 2.5e-6 s, the largest errors of the crank speed, acceleration and rocker
/// stress at the communication points as fractions of their largest magnitudes: at the torque
/// FMU's defaults (the automatic integrator: generalized-alpha 0.9; sub-steps of 1e-4 s) the
/// speed and the stress within 1 % and 2 % (measured 0.47 % and 1.3 %), the acceleration with
/// the ringing's remainder (65 %); at sub-steps of 2.5e-5 s all three within 0.5 %, 5 % and
/// 1 % (measured 0.11 %, 1.2 %, 0.29 %). Newmark: 6.7 %, 2,449 times and 2.1 % at 1e-4 s,
/// 0.14 %, 263 times and 0.32 % at 2.5e-5 s (asserted: the speed by more than 3 % and the
/// acceleration by more than 100 times at 1e-4 s, 10 times at 2.5e-5 s): its root rings
/// after every jump of the torque, and the ringing pumps energy into the run through the
/// configuration's changes.
#[test]
fn a_sampled_torque_on_a_crank_without_rotor_is_followed() {
    let run = |integrator: IntegratorKind, max_step: f64| {
        let options = ModelOptions {
            integrator,
            level: ModelLevel::Stiffened,
            ..Default::default()
        };
        let mechanism = with_drive_inertia(0.0).with_default_mesh();
        let mut sim = TorqueDrivenSimulation::new(mechanism, options).unwrap();
        sim.start_quasi_static(0.0, 0.0, 0.0).unwrap();
        let mut out = vec![];
        for k in 0..50 {
            let t = k as f64 * 1e-3;
            let torque = 50.0 + 700.0 * (2.0 * std::f64::consts::PI * 10.0 * t).sin();
            sim.advance(1e-3, torque, 0.0, max_step).unwrap();
            let c = sim.crank();
            out.push([c.speed, c.acceleration, sim.probe(0).stress]);
        }
        (out, sim.generalized_alpha())
    };
    let (reference, _) = run(GENERALIZED_ALPHA, 2.5e-6);
    let errors = |out: &[[f64; 3]]| -> [f64; 3] {
        std::array::from_fn(|i| {
            let range = reference.iter().map(|r| r[i].abs()).fold(0.0, f64::max);
            let error = out
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a[i] - b[i]).abs())
                .fold(0.0, f64::max);
            error / range
        })
    };
    let (defaults, alpha) = run(AUTOMATIC, 1e-4);
    assert!(
        alpha,
        "the automatic integrator takes generalized-alpha without a rotor"
    );
    let defaults = errors(&defaults);
    let fine = errors(&run(AUTOMATIC, 2.5e-5).0);
    let newmark = errors(&run(IntegratorKind::Newmark, 1e-4).0);
    let newmark_fine = errors(&run(IntegratorKind::Newmark, 2.5e-5).0);
    eprintln!(
        "speed, acceleration, stress off by (of their largest magnitudes): defaults {defaults:?}, at 2.5e-5 s {fine:?}; Newmark {newmark:?}, at 2.5e-5 s {newmark_fine:?}"
    );
    assert!(defaults[0] < 1e-2 && defaults[2] < 2e-2, "{defaults:?}");
    assert!(
        fine[0] < 5e-3 && fine[1] < 5e-2 && fine[2] < 1e-2,
        "{fine:?}"
    );
    assert!(newmark[0] > 3e-2 && newmark[1] > 100.0, "{newmark:?}");
    assert!(newmark_fine[1] > 10.0, "{newmark_fine:?}");
}

/// With a rotor (1 kg m^2) the automatic integrator keeps Newmark, and generalized-alpha's error
/// (50 N m for 0.05 s from the quasi-static state at 600 rpm) is of the first order in the
/// step: the differences of the crank speed between the steps 1e-4, 5e-5 and 2.5e-5 s fall by
/// 2.35 per halving (measured; Newmark's by 3.8, second order). Generalized-alpha's weighted
/// balance is second order where inertia balances the stiffness; the stiff, overdamped
/// element modes (stiffness-proportional damping) are balanced by damping instead, and there
/// the weights' shift gamma - 1/2 = alpha_f - alpha_m (0.053 at rho_inf = 0.9) is a
/// first-order error. Its size at 1e-4 s is small: the speed within 3e-5 and the rocker
/// stress within 2e-3 of Newmark's at 2.5e-5 s (measured 1.5e-5 and 9.1e-4).
#[test]
fn generalized_alpha_with_a_rotor_is_first_order_and_close() {
    let run = |integrator: IntegratorKind, h: f64| {
        let options = ModelOptions {
            integrator,
            ..Default::default()
        };
        let mut sim = TorqueDrivenSimulation::new(with_drive_inertia(1.0), options).unwrap();
        sim.start_quasi_static(0.0, OMEGA, 50.0).unwrap();
        sim.advance(0.05, 50.0, 0.0, h).unwrap();
        (sim.crank().speed, sim.probe(0).stress)
    };
    let steps = [1e-4, 5e-5, 2.5e-5];
    let alpha: Vec<_> = steps.iter().map(|&h| run(GENERALIZED_ALPHA, h)).collect();
    let newmark: Vec<_> = steps
        .iter()
        .map(|&h| run(IntegratorKind::Newmark, h))
        .collect();
    let ratio = |r: &[(f64, f64)]| (r[0].0 - r[1].0) / (r[1].0 - r[2].0);
    eprintln!(
        "speed differences fall by {} (generalized-alpha), {} (Newmark)",
        ratio(&alpha),
        ratio(&newmark)
    );
    assert!((1.8..2.8).contains(&ratio(&alpha)), "{alpha:?}");
    assert!((3.5..4.5).contains(&ratio(&newmark)), "{newmark:?}");
    let fine = newmark[2];
    assert!(
        (alpha[0].0 - fine.0).abs() < 3e-5 * fine.0,
        "{alpha:?} {fine:?}"
    );
    let options = ModelOptions {
        integrator: AUTOMATIC,
        ..Default::default()
    };
    let mut sim = TorqueDrivenSimulation::new(with_drive_inertia(1.0), options).unwrap();
    sim.start_quasi_static(0.0, OMEGA, 50.0).unwrap();
    assert!(
        !sim.generalized_alpha(),
        "the automatic integrator keeps Newmark with a rotor"
    );
    assert!(
        (alpha[0].1 - fine.1).abs() < 2e-3 * fine.1.abs(),
        "{alpha:?} {fine:?}"
    );
}

/// The energy books (driver work = change of kinetic + strain energy + damping work) with a
/// rotor of 0.025 kg m^2 (the ABI test's), 50 N m for 0.1 s from the quasi-static state at 600
/// rpm: Newmark closes them at second order (-8.4e-4, -2.0e-4, -5.0e-5 of the driver work at
/// h = 2e-4, 1e-4, 5e-5 s: ratios 4.16, 4.04), generalized-alpha at rho_inf = 0.9 at first
/// order (-1.26e-2, -6.2e-3, -3.0e-3: ratios 2.05, 2.03): the damping work of the
/// overdamped element modes, whose velocities it gets to the first order (above).
#[test]
fn generalized_alpha_closes_the_energy_books_at_first_order() {
    for (integrator, order) in [(IntegratorKind::Newmark, 2), (GENERALIZED_ALPHA, 1)] {
        let mismatch: Vec<f64> = [2e-4, 1e-4, 5e-5]
            .iter()
            .map(|&h| {
                let options = ModelOptions {
                    integrator,
                    ..Default::default()
                };
                let mut sim =
                    TorqueDrivenSimulation::new(with_drive_inertia(0.025), options).unwrap();
                sim.start_quasi_static(0.0, OMEGA, 50.0).unwrap();
                let e0 = sim.kinetic_energy() + sim.strain_energy();
                sim.advance(0.1, 50.0, 0.0, h).unwrap();
                let e = sim.energy();
                let change = sim.kinetic_energy() + sim.strain_energy() - e0;
                (e.driver_work - e.damping_work - change) / e.driver_work
            })
            .collect();
        eprintln!("{integrator:?}: books off by {mismatch:?} of the driver work");
        let expected = f64::from(1u32 << order);
        for pair in mismatch.windows(2) {
            let ratio = pair[0] / pair[1];
            assert!(
                (ratio - expected).abs() < 0.25,
                "{integrator:?}: ratio {ratio}, {mismatch:?}"
            );
        }
    }
}

/// A sudden release of the whole working torque of a crank without a rotor (seed mesh; from the 600 rpm
/// periodic state, which needs -725 N m at 0 rad, to 0 N m) is not resolved at sub-steps of
/// 1e-4 s: the crank speed 50 ms later (the coasting linkage's, 97.3 rad/s) is off by 55 %
/// under generalized-alpha (0.9; 43.7 rad/s) and 14 % under Newmark (84.0 rad/s) against
/// sub-steps of 6.25e-6 s, by 2.6 % at 2.5e-5 s (generalized-alpha; asserted below 4 %) and
/// 0.5 % at 1.25e-5 s (measured): the released root's transient, which the damping's time
/// scale (beta = 1.4e-4 s) sets, needs sub-steps of a fraction of it.
#[test]
fn a_released_crank_without_rotor_needs_short_sub_steps() {
    let started = |integrator: IntegratorKind| {
        let options = ModelOptions {
            integrator,
            ..Default::default()
        };
        let mut sim = TorqueDrivenSimulation::new(with_drive_inertia(0.0), options).unwrap();
        sim.start_periodic(0.0, OMEGA, 0.0, 1000).unwrap();
        sim
    };
    let alpha = started(AUTOMATIC);
    assert!(alpha.generalized_alpha());
    let speed = |mut sim: TorqueDrivenSimulation, max_step: f64| {
        sim.advance(0.05, 0.0, 0.0, max_step).unwrap();
        sim.crank().speed
    };
    let reference = speed(alpha.clone(), 6.25e-6);
    let off = |s: f64| (s - reference).abs() / reference;
    let coarse = off(speed(alpha.clone(), 1e-4));
    let fine = off(speed(alpha, 2.5e-5));
    let newmark = off(speed(started(IntegratorKind::Newmark), 1e-4));
    eprintln!(
        "crank speed 50 ms after the release {reference:.3} rad/s; off by {coarse:.3} (1e-4 s), {fine:.4} (2.5e-5 s), Newmark {newmark:.3} (1e-4 s)"
    );
    assert!(coarse > 0.2 && newmark > 0.05, "{coarse} {newmark}");
    assert!(fine < 0.04, "{fine}");
}

/// The automatic integrator decides at the start, from the crank's effective inertia there: a
/// rotor near the threshold (1e-3 kg m^2 on the seed mesh) takes generalized-alpha at some
/// start angles and Newmark at others. A state saved under either choice restores into a run
/// that chose the other (as a fresh FMU instance's engine, started at the reference angle,
/// may have), and goes on bit for bit as the saved run does.
#[test]
fn a_state_restores_into_a_run_whose_automatic_choice_differs() {
    let started = |angle: f64| {
        let options = ModelOptions {
            integrator: AUTOMATIC,
            ..Default::default()
        };
        let mut sim = TorqueDrivenSimulation::new(with_drive_inertia(1e-3), options).unwrap();
        sim.start_quasi_static(angle, OMEGA, 50.0).unwrap();
        sim
    };
    let angles: Vec<f64> = (0..24).map(|k| f64::from(k) * 15f64.to_radians()).collect();
    let choices: Vec<bool> = angles
        .iter()
        .map(|&a| started(a).generalized_alpha())
        .collect();
    let alpha = choices
        .iter()
        .position(|&c| c)
        .expect("an angle choosing generalized-alpha");
    let newmark = choices
        .iter()
        .position(|&c| !c)
        .expect("an angle choosing Newmark");
    for (from, into) in [(alpha, newmark), (newmark, alpha)] {
        let mut saved = started(angles[from]);
        saved.advance(5e-3, 50.0, 0.0, 1e-4).unwrap();
        let bytes = saved.snapshot();
        let mut restored = started(angles[into]);
        assert_ne!(restored.generalized_alpha(), saved.generalized_alpha());
        restored.restore(&bytes).unwrap();
        assert_eq!(restored.generalized_alpha(), saved.generalized_alpha());
        saved.advance(5e-3, 80.0, 0.0, 1e-4).unwrap();
        restored.advance(5e-3, 80.0, 0.0, 1e-4).unwrap();
        let bits = |s: &TorqueDrivenSimulation| {
            let c = s.crank();
            [c.angle, c.speed, c.acceleration, s.probe(0).stress].map(f64::to_bits)
        };
        assert_eq!(bits(&saved), bits(&restored), "from {from} into {into}");
    }
}

/// The start's message names the integration (`logEvents` in the FMU): the automatic choice
/// and its reason.
#[test]
fn the_start_names_the_automatic_choice() {
    for (inertia, expected) in [
        (
            0.0,
            "time integration: generalized-alpha (rho_inf 0.9, automatic: the crank has no rotor)",
        ),
        (
            1.0,
            "time integration: Newmark's average acceleration (automatic: the crank has a rotor)",
        ),
    ] {
        let options = ModelOptions {
            integrator: AUTOMATIC,
            ..Default::default()
        };
        let mut sim = TorqueDrivenSimulation::new(with_drive_inertia(inertia), options).unwrap();
        let inputs = DriveInputs {
            crank: CrankMotion {
                angle: 0.0,
                speed: OMEGA,
                acceleration: 0.0,
            },
            torque: 10.0,
            torque_rate: 0.0,
        };
        let message = sim.start(&inputs, Start::QuasiStatic).unwrap();
        assert!(message.ends_with(expected), "{message}");
    }
}
