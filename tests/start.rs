//! The quasi-static start: the kineto-static deflection, moving along with the crank.

use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::{AngleDrivenSimulation, ModelOptions};

const OMEGA: f64 = 600.0 * 2.0 * std::f64::consts::PI / 60.0;

fn start(mechanism: &Mechanism, angle: f64, speed: f64) -> AngleDrivenSimulation {
    let mut sim = AngleDrivenSimulation::new(mechanism.clone(), ModelOptions::default()).unwrap();
    sim.start_quasi_static(CrankMotion {
        angle,
        speed,
        acceleration: 0.0,
    })
    .unwrap();
    sim
}

#[test]
fn start_velocity_is_the_rate_of_the_kineto_static_deflection() {
    let mechanism = Mechanism::four_bar_benchmark();
    let (angle, e) = (0.7, 1e-3);
    let sim = start(&mechanism, angle, OMEGA);
    let ahead = start(&mechanism, angle + e, OMEGA)
        .state()
        .displacement
        .clone();
    let behind = start(&mechanism, angle - e, OMEGA)
        .state()
        .displacement
        .clone();
    let v = &sim.state().velocity;
    let peak = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(peak > 1e-2, "elastic velocity {peak}");
    for i in 0..v.len() {
        let reference = OMEGA * (ahead[i] - behind[i]) / (2.0 * e);
        // Central differences with a 1e-3 rad step: O(e^2) apart from the 1e-5 rad ones.
        assert!(
            (v[i] - reference).abs() < 1e-4 * peak,
            "dof {i}: {} against {reference}",
            v[i]
        );
    }
    // At rest nothing moves.
    let rest = start(&mechanism, angle, 0.0);
    assert!(rest.state().velocity.iter().all(|&x| x == 0.0));
}
