//! A welded body's point coordinates as FMU parameters, through the C ABI of the built library,
//! on the six-bar with a ternary rocker plate (`examples/six_bar_ternary.json`): with the
//! plate's corner G moved by `rocker.G.y` the FMU's outputs equal the engine's on the edited
//! description bit for bit, a saved state carries the moved corner into another instance, and
//! a corner moved onto another point of the plate fails initialization naming it.
#![cfg(not(all(target_vendor = "apple", target_arch = "aarch64")))]
#![allow(unsafe_code)]

mod common;

use common::{OK, Session};
use ked_fmu::fmi2::slave::{ModelDescription, VariableType};
use ked_fmu::fmu::{Drive, export};
use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::ModelOptions;

const SPEED: f64 = 10.0 * std::f64::consts::PI;
const H: f64 = 5e-4;
const G_Y: f64 = -0.34;

fn mechanism() -> (Mechanism, String) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/six_bar_ternary.json");
    let text = std::fs::read_to_string(path).expect("the example");
    (Mechanism::from_json(&text).expect("valid"), text)
}

fn description() -> ModelDescription {
    let (m, _) = mechanism();
    export::description(&m, Drive::Angle, "TernarySixBarKED")
}

fn vr(name: &str) -> u32 {
    common::vr_in(&description(), name, VariableType::Real)
}

/// An instance of the example with the Reals `reals` set at initialization; the status of
/// fmi2ExitInitializationMode.
fn initialized(reals: &[(&str, f64)]) -> (Session, i32) {
    let (_, text) = mechanism();
    let reals: Vec<(u32, f64)> = reals
        .iter()
        .map(|&(name, value)| (vr(name), value))
        .collect();
    Session::of_description(c"fmu bodies", &text, &description(), &reals)
}

/// Initialized at crank angle 0 and 300 rpm with the corner G at local y = `g_y`.
fn session(g_y: f64) -> (Session, i32) {
    initialized(&[("crank.speed", SPEED), ("rocker.G.y", g_y)])
}

fn outputs(session: &Session) -> Vec<u64> {
    let vrs = [
        vr("crank.torque"),
        vr("connector.midspan.stress"),
        vr("joint.G.x"),
        vr("joint.G.y"),
    ];
    session.reals(&vrs).iter().map(|v| v.to_bits()).collect()
}

fn step(session: &Session, k: usize) -> Vec<u64> {
    let crank = [vr("crank.angle"), vr("crank.speed")];
    session.angle_step(crank, SPEED, k as f64 * H, H);
    outputs(session)
}

#[test]
fn a_moved_body_point_gives_the_engines_outputs() {
    let md = description();
    let g_y = md
        .variables
        .iter()
        .find(|v| v.name == "rocker.G.y")
        .unwrap();
    assert_eq!(g_y.causality, ked_fmu::fmi2::slave::Causality::Parameter);
    let (session, status) = session(G_Y);
    assert_eq!(status, OK, "{:?}", session.recorder.errors());
    assert_eq!(session.reals(&[vr("rocker.G.y")]), [G_Y]);
    let fmu: Vec<Vec<u64>> = (0..20).map(|k| step(&session, k)).collect();

    // The engine on the edited description, the way the slave drives it.
    let (mut m, _) = mechanism();
    let g = m.bodies[0]
        .points
        .iter_mut()
        .find(|p| p.name == "G")
        .unwrap();
    g.local[1] = G_Y;
    let g_joint = m.joint_index("G").unwrap();
    let options = ModelOptions {
        // The FMU's default level.
        level: ked_fmu::fmu::variables::DEFAULT_LEVEL,
        ..Default::default()
    };
    let (mut sim, crank) = common::engine_started_at_speed(m, options, SPEED);
    let connector = sim.core().probe_by_name("connector.midspan").is_ok();
    assert!(connector);
    let engine: Vec<Vec<u64>> = (0..20)
        .map(|k| {
            let t = k as f64 * H;
            let start = CrankMotion {
                angle: SPEED * t,
                ..crank
            };
            sim.advance(H, start, 1e-4).unwrap();
            let g = sim.joint_position(g_joint);
            [
                sim.crank_torque(),
                sim.core()
                    .probe_by_name("connector.midspan")
                    .unwrap()
                    .stress,
                g[0],
                g[1],
            ]
            .iter()
            .map(|v| v.to_bits())
            .collect()
        })
        .collect();
    assert_eq!(fmu, engine);
    // Unmoved, the outputs differ.
    let (unmoved, _) = self::session(-0.3);
    assert_ne!(step(&unmoved, 0), fmu[0]);
}

#[test]
fn a_saved_state_carries_the_moved_point() {
    let (session, _) = session(G_Y);
    for k in 0..5 {
        step(&session, k);
    }
    let state = session.get_state();
    let bytes = session.serialize(state);
    session.free_state(state);
    let reference: Vec<Vec<u64>> = (5..10).map(|k| step(&session, k)).collect();
    let (other, status) = self::session(-0.3);
    assert_eq!(status, OK);
    other.restore_serialized(&bytes);
    assert_eq!(other.reals(&[vr("rocker.G.y")]), [G_Y]);
    let replay: Vec<Vec<u64>> = (5..10).map(|k| step(&other, k)).collect();
    assert_eq!(replay, reference);
}

#[test]
fn a_point_moved_onto_another_fails_initialization_naming_it() {
    // G onto D's position (0, 0): the plate's beam G-D would have no length.
    let (session, status) = initialized(&[("rocker.G.x", 0.0), ("rocker.G.y", 0.0)]);
    common::assert_error(&session, status, "bodies[rocker].points[G].local");
}
