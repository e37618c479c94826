//! The loads' run-time parts as FMU inputs and the sliders' motion as FMU outputs, through
//! the C ABI of the built library, on the slider-crank with its gas force
//! (`examples/slider_crank_gas.json`): the FMU's outputs equal the engine's, bit for bit,
//! with a load input set, and a saved state carries the load inputs.
#![cfg(not(all(target_vendor = "apple", target_arch = "aarch64")))]
#![allow(unsafe_code)]

mod common;

use common::{OK, Session};
use ked_fmu::fmi2::slave::{ModelDescription, VariableType};
use ked_fmu::fmu::{Drive, export};
use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::{AngleDrivenSimulation, DriveInputs, ModelOptions, Start};

const SPEED: f64 = 150.0;
const H: f64 = 2e-4;
const GAS_X: f64 = -40.0;

fn mechanism() -> (Mechanism, String) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/slider_crank_gas.json"
    );
    let text = std::fs::read_to_string(path).expect("the example");
    (Mechanism::from_json(&text).expect("valid"), text)
}

fn description() -> ModelDescription {
    let (m, _) = mechanism();
    export::description(&m, Drive::Angle, "SliderCrankGas")
}

fn vr(name: &str) -> u32 {
    common::vr_in(&description(), name, VariableType::Real)
}

/// Initialized at crank angle 0 and 150 rad/s with `gas.force.x` = -40 N.
fn session() -> Session {
    let (_, text) = mechanism();
    let reals = [(vr("crank.speed"), SPEED), (vr("gas.force.x"), GAS_X)];
    let (session, status) = Session::of_description(c"fmu loads", &text, &description(), &reals);
    assert_eq!(status, OK, "{:?}", session.recorder.errors());
    session
}

/// Bits of the crank torque and the slider's position, speed and acceleration.
fn outputs(session: &Session) -> Vec<u64> {
    let vrs = [
        vr("crank.torque"),
        vr("slider.position"),
        vr("slider.speed"),
        vr("slider.acceleration"),
    ];
    session.reals(&vrs).iter().map(|v| v.to_bits()).collect()
}

fn step(session: &Session, k: usize) -> Vec<u64> {
    let crank = [vr("crank.angle"), vr("crank.speed")];
    session.angle_step(crank, SPEED, k as f64 * H, H);
    outputs(session)
}

#[test]
fn load_inputs_and_slider_outputs_are_the_engines() {
    let md = description();
    for name in ["gas.force.x", "gas.force.y", "gas.moment"] {
        let v = md.variables.iter().find(|v| v.name == name).expect(name);
        assert_eq!(v.causality, ked_fmu::fmi2::slave::Causality::Input);
    }
    let session = session();
    assert_eq!(session.reals(&[vr("gas.force.x")]), [GAS_X]);
    let fmu: Vec<Vec<u64>> = (0..20).map(|k| step(&session, k)).collect();

    // The engine, the way the slave drives it.
    let (m, _) = mechanism();
    let mut sim = AngleDrivenSimulation::new(
        m,
        ModelOptions {
            // The FMU's default level.
            level: ked_fmu::fmu::variables::DEFAULT_LEVEL,
            ..Default::default()
        },
    )
    .unwrap();
    sim.set_load_input(0, [GAS_X, 0.0], 0.0).unwrap();
    let crank = CrankMotion {
        angle: 0.0,
        speed: SPEED,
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
    let engine: Vec<Vec<u64>> = (0..20)
        .map(|k| {
            let t = k as f64 * H;
            let start = CrankMotion {
                angle: SPEED * t,
                ..crank
            };
            sim.advance(H, start, 1e-4).unwrap();
            let c = sim.core();
            [
                sim.crank_torque(),
                c.slider_position(0),
                c.slider_speed(0),
                c.slider_acceleration(0),
            ]
            .iter()
            .map(|v| v.to_bits())
            .collect()
        })
        .collect();
    assert_eq!(fmu, engine);
    // The slider is on the crank's side of B's guide: x_B between l - r and l + r.
    let x = session.reals(&[vr("slider.position")])[0];
    assert!((0.15..=0.45).contains(&x), "{x}");
}

#[test]
fn a_saved_state_carries_the_load_inputs() {
    let session = session();
    for k in 0..5 {
        step(&session, k);
    }
    let state = session.get_state();
    let bytes = session.serialize(state);
    session.free_state(state);
    let reference: Vec<Vec<u64>> = (5..10).map(|k| step(&session, k)).collect();
    // Another instance whose load input differs takes the saved one with the state.
    let other = self::session();
    assert_eq!(other.set_reals(&[vr("gas.force.x")], &[0.0]), OK);
    other.restore_serialized(&bytes);
    assert_eq!(other.reals(&[vr("gas.force.x")]), [GAS_X]);
    let replay: Vec<Vec<u64>> = (5..10).map(|k| step(&other, k)).collect();
    assert_eq!(replay, reference);
}
