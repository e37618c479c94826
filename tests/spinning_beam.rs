//! A uniform cantilever spinning in its plane: the lone crank of a mechanism, clamped at its
//! driven pivot, turning at a constant speed Omega. Its first in-plane bending frequency, seen
//! in the rotating frame, against rotating-beam theory.
//!
//! With the nondimensional speed lambda = Omega / sqrt(EI / (m L^4)) and frequency
//! w = omega / sqrt(EI / (m L^4)), the out-of-plane (flapwise) first mode of a uniform
//! cantilever without hub follows Southwell's law w_f^2 = w_0^2 + K lambda^2, w_0 = 3.5160,
//! K = 1.1933 for small lambda (1.192 at lambda = 1: w_f = 3.6816; J. S. Wright et al.,
//! "Vibration modes of centrifugally stiffened beams", J. Appl. Mech. 49 (1982)); in the plane
//! of rotation (chordwise) the centrifugal force of the displaced points softens the beam by
//! Omega^2 as well: w_c^2 = w_f^2 - lambda^2 (inextensible beam; the axial stretch and Coriolis
//! coupling shift it by less than 1e-4 here). Without the geometric stiffness of the
//! centrifugal axial force only the softening remains: w^2 = w_0^2 - lambda^2.
//!
//! In the KED model both effects come out of the method itself: the elastic dofs are global,
//! so M d2(delta) is the true inertial acceleration and the turning stiffness T K0 T^T brings
//! the softening; the stiffened model's K_G of the kineto-static axial force
//! m Omega^2 (L^2 - x^2) / 2 brings Southwell's stiffening, and the exact model's tangent about
//! its own stretched state (the geometric part of the axial force the centrifugal load
//! stretches it with) the same.
//!
//! The beam starts in the steady rotating state under a tip moment (a moment is the same in
//! the rotating frame), the moment is released, and the tip's transverse deflection in the
//! link frame rings at the first mode: its period from the zero crossings over 24 cycles.

use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::ModelLevel;
use ked_fmu::sim::{AngleDrivenSimulation, DriveInputs, ModelOptions, Start};

const L: f64 = 1.0;
const H: f64 = 0.01;
const E: f64 = 2.1e11;
const RHO: f64 = 7850.0;

/// sqrt(EI / (m L^4)) [rad/s].
fn frequency_scale() -> f64 {
    let ei = E * H.powi(4) / 12.0;
    let m = RHO * H * H;
    (ei / (m * L.powi(4))).sqrt()
}

fn spinning_beam() -> Mechanism {
    let json = serde_json::json!({
        "name": "spinning beam",
        "materials": [{"name": "steel", "youngs_modulus": E, "shear_modulus": E / 2.6,
                       "density": RHO}],
        "sections": [{"name": "bar", "shape": "rectangle", "width": H, "height": H}],
        "joints": [{"name": "A", "ground": [0.0, 0.0]}, {"name": "B"}],
        "links": [{"name": "beam", "joints": ["A", "B"], "length": L, "section": "bar",
                   "material": "steel", "elements": 8}],
        "driver": {"link": "beam"},
        "loads": [{"name": "tip", "joint": "B", "moment": 1.0}]
    });
    Mechanism::from_json(&json.to_string()).unwrap()
}

/// The first in-plane bending frequency in the rotating frame at nondimensional speed
/// `lambda`, nondimensional.
fn rotating_frequency(lambda: f64, geometric_stiffening: bool) -> f64 {
    let level = if geometric_stiffening {
        ModelLevel::Stiffened
    } else {
        ModelLevel::Linear
    };
    frequency_at_level(lambda, level)
}

/// [`rotating_frequency`] of the model at `level`.
fn frequency_at_level(lambda: f64, level: ModelLevel) -> f64 {
    let scale = frequency_scale();
    let speed = lambda * scale;
    let m = spinning_beam();
    let tip = m.joint_index("B").unwrap();
    let mut sim = AngleDrivenSimulation::new(
        m,
        ModelOptions {
            level,
            ..Default::default()
        },
    )
    .unwrap();
    let crank = CrankMotion {
        angle: 0.0,
        speed,
        acceleration: 0.0,
    };
    sim.start(
        &DriveInputs {
            crank,
            ..Default::default()
        },
        Start::QuasiStatic,
    )
    .unwrap();
    // Release the moment: the run-time part cancels the constant one.
    sim.set_load_input(0, [0.0, 0.0], -1.0).unwrap();
    let period0 = std::f64::consts::TAU / (3.516 * scale);
    let h = period0 / 400.0;
    let mut previous = 0.0;
    let mut crossings = Vec::new();
    for k in 0..(400 * 30) {
        let t = h * (k + 1) as f64;
        sim.step(
            h,
            CrankMotion {
                angle: speed * t,
                ..crank
            },
        )
        .unwrap();
        let angle = speed * t;
        let [u, v] = sim.fem().joint_displacement(tip, &sim.state().displacement);
        let transverse = -angle.sin() * u + angle.cos() * v;
        if k > 0 && previous * transverse < 0.0 {
            crossings.push(t - h * transverse / (transverse - previous));
        }
        previous = transverse;
        if crossings.len() == 49 {
            break;
        }
    }
    assert_eq!(crossings.len(), 49, "fewer zero crossings than expected");
    let period = (crossings[48] - crossings[0]) / 24.0;
    std::f64::consts::TAU / period / scale
}

#[test]
fn at_rest_the_cantilever_has_its_first_frequency() {
    let w = rotating_frequency(1e-6, true);
    assert!((w - 3.5160).abs() < 2e-3 * 3.5160, "{w}");
}

#[test]
fn the_stiffened_model_has_southwells_stiffening_less_the_in_plane_softening() {
    // lambda = 1: w_c^2 = 3.6816^2 - 1 (= 12.554, w_c = 3.5432).
    let w = rotating_frequency(1.0, true);
    let expected = (3.6816f64.powi(2) - 1.0).sqrt();
    assert!((w - expected).abs() < 2e-3 * expected, "{w} vs {expected}");
}

#[test]
fn the_linear_model_has_the_in_plane_softening_alone() {
    // lambda = 1: w^2 = 3.5160^2 - 1 (w = 3.3708), 5 % below the stiffened value.
    let w = rotating_frequency(1.0, false);
    let expected = (3.5160f64.powi(2) - 1.0).sqrt();
    assert!((w - expected).abs() < 2e-3 * expected, "{w} vs {expected}");
}

#[test]
fn the_exact_model_has_southwells_stiffening_less_the_in_plane_softening() {
    // The exact beam carries the centrifugal axial force as its own stretch (the quasi-static
    // start is the exact static solution under the centrifugal load) and its tangent holds
    // that force's geometric stiffness: about the steady rotating state it rings at the
    // stiffened model's frequency, lambda = 1: w_c = 3.5432.
    let w = frequency_at_level(1.0, ModelLevel::Exact);
    let expected = (3.6816f64.powi(2) - 1.0).sqrt();
    assert!((w - expected).abs() < 2e-3 * expected, "{w} vs {expected}");
    let stiffened = rotating_frequency(1.0, true);
    assert!(
        (w - stiffened).abs() < 1e-3 * stiffened,
        "{w} vs {stiffened} (stiffened)"
    );
}
