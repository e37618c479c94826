//! The TORQUE-driven variant (`FourBarKED_Torque`) of the built shared library
//! `libked_fmu.so` driven through its C ABI, as an importer would. The harness (C types,
//! symbol table, logger, sessions, resource folders) is the shared one of
//! `tests/common/mod.rs`; see `tests/fmi_abi.rs` for why the logger has six fixed parameters
//! and why the test is compiled out on Apple AArch64.
#![cfg(not(all(target_vendor = "apple", target_arch = "aarch64")))]
#![allow(unsafe_code)]

mod common;
mod rigid;

use std::ffi::CStr;
use std::sync::OnceLock;

use common::{
    CO_SIMULATION, ERROR, H, Message, OK, STOP, Session, assert_error, fmi, resign_state,
    resources, state_slave_range,
};
use ked_fmu::fmi2::slave::{Causality, ModelDescription, VariableType};
use ked_fmu::fmu::{Drive, export};
use ked_fmu::mechanism::Mechanism;

/// Model identifier of the torque-driven variant.
const MODEL_IDENTIFIER: &str = "FourBarKED_Torque";

/// Initial crank speed of the sessions [rad/s] (about 600 rpm).
const SPEED0: f64 = 62.83;
/// Drive (rotor) inertia of the sessions [kg m2].
const INERTIA: f64 = 0.025;
/// Constant input torque [N m].
const TORQUE: f64 = 50.0;

// ---------------------------------------------------------------------------------------------
// Fixtures from the crate's Rust API.

/// The model description of the torque-driven benchmark.
fn description() -> &'static ModelDescription {
    static DESCRIPTION: OnceLock<ModelDescription> = OnceLock::new();
    DESCRIPTION.get_or_init(|| {
        export::description(
            &Mechanism::four_bar_benchmark(),
            Drive::Torque,
            MODEL_IDENTIFIER,
        )
    })
}

/// The model description of the angle-driven benchmark (the other variant).
fn angle_description() -> &'static ModelDescription {
    static DESCRIPTION: OnceLock<ModelDescription> = OnceLock::new();
    DESCRIPTION.get_or_init(|| {
        export::description(
            &Mechanism::four_bar_benchmark(),
            Drive::Angle,
            Drive::Angle.model_identifier(),
        )
    })
}

fn guid() -> &'static str {
    &description().guid
}

/// The value reference of the Real variable `name` in `description`.
fn real_vr_in(description: &ModelDescription, name: &str) -> u32 {
    common::vr_in(description, name, VariableType::Real)
}

fn real_start(name: &str) -> f64 {
    common::real_start_in(description(), name)
}

/// The value references the tests use.
struct Vrs {
    torque: u32,
    angle: u32,
    speed: u32,
    acceleration: u32,
    stress: u32,
    angle0: u32,
    speed0: u32,
    inertia: u32,
}

fn vrs() -> &'static Vrs {
    static VRS: OnceLock<Vrs> = OnceLock::new();
    VRS.get_or_init(|| {
        let d = description();
        Vrs {
            torque: real_vr_in(d, "crank.torque"),
            angle: real_vr_in(d, "crank.angle"),
            speed: real_vr_in(d, "crank.speed"),
            acceleration: real_vr_in(d, "crank.acceleration"),
            stress: real_vr_in(d, "rocker.midspan.stress"),
            angle0: real_vr_in(d, "crank.angle0"),
            speed0: real_vr_in(d, "crank.speed0"),
            inertia: real_vr_in(d, "drive.inertia"),
        }
    })
}

// ---------------------------------------------------------------------------------------------
// Sessions of the torque-driven variant, runs.

impl Session {
    /// A Co-Simulation instance of the GUID `guid` on the benchmark resources folder.
    fn try_with_guid(name: &CStr, guid: &str) -> (Option<Session>, Vec<Message>) {
        let (_dir, location) = resources();
        Session::try_new(name, CO_SIMULATION, guid, Some(&location))
    }

    fn new(name: &CStr) -> Session {
        let (session, messages) = Session::try_with_guid(name, guid());
        session.unwrap_or_else(|| panic!("instantiation failed: {messages:?}"))
    }

    /// Instantiated, `drive.inertia` = `inertia`, `crank.speed0` = 62.83 rad/s, set up (stop
    /// time 1 s), initialized with the input torque 50 N m: in StepComplete at t = 0.
    fn initialized_with_inertia(name: &CStr, inertia: f64) -> Session {
        let v = vrs();
        let session = Session::new(name);
        assert_eq!(
            session.set_reals(&[v.inertia, v.speed0], &[inertia, SPEED0]),
            OK
        );
        // SAFETY: a live component.
        unsafe {
            assert_eq!(
                (fmi().setup_experiment)(session.c, 1, 1e-6, 0.0, 1, STOP),
                OK
            );
            assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
            assert_eq!(session.set_reals(&[v.torque], &[TORQUE]), OK);
            let status = (fmi().exit_initialization_mode)(session.c);
            assert_eq!(status, OK, "{:?}", session.recorder.errors());
        }
        session.recorder.take();
        session
    }

    fn initialized(name: &CStr) -> Session {
        Session::initialized_with_inertia(name, INERTIA)
    }
}

/// Runs communication steps `start..start + steps` of 1 ms with the input torque set to
/// 50 N m before each; returns the bits of crank angle, crank speed, crank acceleration and
/// rocker midspan stress after each step.
fn run(session: &Session, start: usize, steps: usize) -> Vec<[u64; 4]> {
    let v = vrs();
    (start..start + steps)
        .map(|i| {
            let t = i as f64 * H;
            assert_eq!(session.set_reals(&[v.torque], &[TORQUE]), OK);
            assert_eq!(session.step(t, H), OK, "{:?}", session.recorder.errors());
            let values = session.reals(&[v.angle, v.speed, v.acceleration, v.stress]);
            [0, 1, 2, 3].map(|k| values[k].to_bits())
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Tests.

/// Instantiate, drive.inertia 0.025 kg m2, crank.speed0 62.83 rad/s, initialize, 100 steps of
/// 1 ms under a constant 50 N m: the crank speeds up, its angle advances, outputs are finite,
/// the work goes into the energies, and the kinetic energy is the rigid linkage's.
#[test]
fn full_session() {
    let v = vrs();
    assert_eq!(real_start("drive.inertia"), 0.0);
    assert_eq!(real_start("crank.speed0"), 0.0);
    let angle0 = real_start("crank.angle0");
    let session = Session::new(c"torque1");
    // The energy account below closes for the linear level (README, "Model levels").
    common::set_seed_level(&session, description());
    assert_eq!(
        session.set_reals(&[v.inertia, v.speed0], &[INERTIA, SPEED0]),
        OK
    );
    // SAFETY: a live component.
    unsafe {
        assert_eq!(
            (fmi().setup_experiment)(session.c, 1, 1e-6, 0.0, 1, STOP),
            OK
        );
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
        assert_eq!(session.set_reals(&[v.torque], &[TORQUE]), OK);
        assert_eq!(
            session.reals(&[v.inertia, v.speed0, v.angle0, v.torque]),
            [INERTIA, SPEED0, angle0, TORQUE]
        );
        let status = (fmi().exit_initialization_mode)(session.c);
        assert_eq!(status, OK, "{:?}", session.recorder.errors());
    }
    let [angle_init, speed_init, acc_init] = session
        .reals(&[v.angle, v.speed, v.acceleration])
        .try_into()
        .unwrap();
    assert_eq!(angle_init, angle0);
    assert_eq!(speed_init, SPEED0);
    assert!(acc_init.is_finite());

    let energy: Vec<u32> = ["kinetic", "strain", "driver_work", "damping_work"]
        .map(|e| real_vr_in(description(), &format!("energy.{e}")))
        .to_vec();
    let [kinetic0, strain0, work0, damping0] = session.reals(&energy).try_into().unwrap();
    assert_eq!([work0, damping0], [0.0, 0.0]);

    let result = run(&session, 0, 100);
    assert!((session.time() - 0.1).abs() < 1e-12);
    let [kinetic, strain, work, damping] = session.reals(&energy).try_into().unwrap();
    let [angle, speed, acceleration, stress] = result[99].map(f64::from_bits);
    println!(
        "torque drive, 50 N m, 100 ms: angle {angle_init} -> {angle} rad, speed {speed_init} -> \
         {speed} rad/s, acceleration {acc_init} -> {acceleration} rad/s2, midspan stress {stress} Pa"
    );
    for x in [angle, speed, acceleration, stress] {
        assert!(x.is_finite());
    }
    for step in &result {
        assert!(step.iter().all(|b| f64::from_bits(*b).is_finite()));
    }
    assert!(speed > speed_init, "speed {speed_init} -> {speed}");
    // The angle advances about speed0 * 0.1 s = 6.3 rad (more: the crank speeds up).
    let advance = angle - angle_init;
    assert!(
        advance > 0.95 * SPEED0 * 0.1 && advance < 2.0 * SPEED0 * 0.1,
        "advance {advance} rad"
    );
    // Monotone advance of the angle step by step.
    let angles: Vec<f64> = result.iter().map(|r| f64::from_bits(r[0])).collect();
    assert!(angles.windows(2).all(|w| w[1] > w[0]));
    // The stress is of the size the rigid-body dynamics sets: the closed-form kineto-static
    // peak at the final speed (`tests/rigid`, about 156 MPa at 76 rad/s), amplified by the
    // start transient: the largest |stress| of the 100 steps lies within 0.5 to 3 times it
    // (measured: 358 MPa, 2.3 times).
    let max_stress = result
        .iter()
        .map(|r| f64::from_bits(r[3]).abs())
        .fold(0.0, f64::max);
    let kineto_static = rigid::peak_rocker_midspan_stress(speed);
    println!("max |stress| {max_stress} Pa, kineto-static peak {kineto_static} Pa");
    assert!(
        stress != 0.0 && max_stress > 0.5 * kineto_static && max_stress < 3.0 * kineto_static,
        "max |stress| {max_stress} Pa, kineto-static peak at {speed} rad/s {kineto_static} Pa"
    );
    // Energy: the work of the constant torque goes into kinetic and strain energy and damping
    // (the automatic integrator keeps Newmark for this crank with a rotor, whose books close
    // at second order; generalized-alpha's at first, 6.2e-3 of the work here:
    // `tests/torque.rs`).
    let balance = kinetic - kinetic0 + strain - strain0 + damping;
    // The rigid-body reference (`tests/rigid`, from the benchmark's data): the kinetic energy of
    // the rigid linkage and the drive, (J(theta) + drive.inertia) omega^2 / 2 at the FMU's crank
    // angle and speed. The elastic velocities add little to it (measured: 0.03 % at the start,
    // 0.13 % after 100 ms); leaving out the drive's 0.025 kg m2 (of J + Jd = 0.27 kg m2 at
    // the start) would be 9 %.
    let inertia = |theta: f64| rigid::generalized_inertia(theta) + INERTIA;
    let rigid_kinetic0 = 0.5 * inertia(angle_init) * SPEED0 * SPEED0;
    let rigid_kinetic = 0.5 * inertia(angle) * speed * speed;
    println!(
        "energy: driver work {work} J (50 N m x {advance} rad = {} J), kinetic {kinetic0} -> \
         {kinetic} J (rigid {rigid_kinetic0} -> {rigid_kinetic} J), strain {strain0} -> \
         {strain} J, damping {damping} J, balance {balance} J",
        TORQUE * advance
    );
    assert!(
        (balance - work).abs() < 1e-3 * work,
        "balance {balance} J, work {work} J"
    );
    assert!(
        (kinetic0 - rigid_kinetic0).abs() < 0.01 * rigid_kinetic0,
        "kinetic energy at the start {kinetic0} J, rigid {rigid_kinetic0} J"
    );
    assert!(
        (kinetic - rigid_kinetic).abs() < 0.01 * rigid_kinetic,
        "kinetic energy at the end {kinetic} J, rigid {rigid_kinetic} J"
    );
    // SAFETY: a live component.
    unsafe { assert_eq!((fmi().terminate)(session.c), OK) };
    assert!(session.recorder.errors().is_empty());
}

/// fmi2GetFMUstate / fmi2SetFMUstate, and the same through serialized bytes: the run after
/// the restore repeats bit for bit.
#[test]
fn state_rollback_is_bit_exact() {
    let session = Session::initialized(c"rollback");
    run(&session, 0, 50);
    let state = session.get_state();
    let reference = run(&session, 50, 50);
    assert_eq!(session.set_state(state), OK);
    assert!((session.time() - 0.05).abs() < 1e-12);
    assert_eq!(run(&session, 50, 50), reference);

    let bytes = session.serialize(state);
    assert_eq!(&bytes[..6], b"KEDFMU");
    let (status, restored) = session.deserialize(&bytes);
    assert_eq!(status, OK, "{:?}", session.recorder.errors());
    assert_eq!(session.serialize(restored), bytes);
    assert_eq!(session.set_state(restored), OK);
    assert_eq!(run(&session, 50, 50), reference);
    // Into a fresh instance with another drive inertia (0.05 kg m2): the state carries
    // them, and the run is the same.
    let fresh = Session::initialized_with_inertia(c"fresh", 0.05);
    let (status, other) = fresh.deserialize(&bytes);
    assert_eq!(status, OK);
    assert_eq!(fresh.set_state(other), OK);
    assert_eq!(fresh.reals(&[vrs().inertia]), [INERTIA]);
    assert_eq!(run(&fresh, 50, 50), reference);
    println!(
        "state of {} bytes; speed after the rollback run {} rad/s",
        bytes.len(),
        f64::from_bits(reference[49][1])
    );
    fresh.free_state(other);
    session.free_state(restored);
    session.free_state(state);
    assert!(session.recorder.errors().is_empty());
    assert!(fresh.recorder.errors().is_empty());
}

#[test]
fn wrong_call_order() {
    let session = Session::new(c"order");
    let status = session.step(0.0, H);
    assert_error(&session, status, "fmi2DoStep: Illegal call sequence.");
    let session = Session::initialized(c"order2");
    // SAFETY: a live component.
    unsafe {
        assert_eq!((fmi().terminate)(session.c), OK);
    }
    let status = session.step(0.0, H);
    assert_error(&session, status, "fmi2DoStep: Illegal call sequence.");
}

#[test]
fn unknown_value_reference() {
    let session = Session::initialized(c"vr");
    let unknown = description()
        .variables
        .iter()
        .map(|v| v.value_reference)
        .max()
        .unwrap()
        + 1;
    let mut value = 0.0;
    // SAFETY: arrays of length 1.
    let status = unsafe { (fmi().get_real)(session.c, &unknown, 1, &mut value) };
    assert_error(
        &session,
        status,
        &format!("fmi2GetReal: unknown value reference {unknown}: no Real variable has it."),
    );
    // An error puts the instance into Error: a fresh one for fmi2SetReal.
    let session = Session::new(c"vr2");
    let status = session.set_reals(&[unknown], &[1.0]);
    assert_error(
        &session,
        status,
        &format!("fmi2SetReal: unknown value reference {unknown}: no Real variable has it."),
    );
}

/// The crank speed is an output of the torque drive: fmi2SetReal refuses it, in Instantiated
/// and after initialization, and the value is unchanged.
#[test]
fn output_crank_speed_is_not_settable() {
    let v = vrs();
    let session = Session::new(c"output");
    let status = session.set_reals(&[v.speed], &[1.0]);
    assert_error(
        &session,
        status,
        &format!(
            "fmi2SetReal: variable crank.speed (vr {}) with causality output and variability continuous cannot be set in state Instantiated.",
            v.speed
        ),
    );
    let session = Session::initialized(c"output2");
    let status = session.set_reals(&[v.speed], &[1.0]);
    assert_error(
        &session,
        status,
        &format!(
            "fmi2SetReal: variable crank.speed (vr {}) with causality output and variability continuous cannot be set in state StepComplete.",
            v.speed
        ),
    );
    assert_eq!(session.reals(&[v.speed]), [SPEED0]);
}

#[test]
fn fixed_drive_inertia_after_initialization() {
    let v = vrs();
    let session = Session::initialized(c"fixed");
    let status = session.set_reals(&[v.inertia], &[0.05]);
    assert_error(
        &session,
        status,
        &format!(
            "fmi2SetReal: variable drive.inertia (vr {}) with causality parameter and variability fixed cannot be set in state StepComplete.",
            v.inertia
        ),
    );
    // Getters stay allowed in Error: the value is unchanged.
    assert_eq!(session.reals(&[v.inertia]), [INERTIA]);
    // In Instantiated and Initialization Mode it is settable.
    let session = Session::new(c"fixed2");
    assert_eq!(session.set_reals(&[v.inertia], &[0.05]), OK);
    // SAFETY: a live component.
    unsafe {
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
        assert_eq!(session.set_reals(&[v.inertia], &[INERTIA]), OK);
        assert_eq!((fmi().exit_initialization_mode)(session.c), OK);
    }
    assert_eq!(session.reals(&[v.inertia]), [INERTIA]);
    assert!(session.recorder.errors().is_empty());
}

#[test]
fn nan_torque_is_refused() {
    let v = vrs();
    for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let session = Session::initialized(c"nan");
        let status = session.set_reals(&[v.torque], &[value]);
        assert_error(
            &session,
            status,
            &format!(
                "fmi2SetReal: value {value:?} for variable crank.torque (vr {}) is not a finite number.",
                v.torque
            ),
        );
        assert_eq!(session.reals(&[v.torque]), [TORQUE]);
    }
}

#[test]
fn non_positive_step() {
    for h in [0.0, -H, f64::NAN] {
        let session = Session::initialized(c"h");
        let status = session.step(0.0, h);
        assert_error(
            &session,
            status,
            "communication step size must be finite and > 0",
        );
        // Getters stay allowed in Error: the crank has not moved.
        assert_eq!(session.reals(&[vrs().angle]), [real_start("crank.angle0")]);
    }
}

/// The GUID selects the variant: with the angle variant's GUID the same resources give the
/// angle-driven model, where crank.torque is an output (setting it fails) and crank.speed an
/// input; an unknown GUID names both variants' GUIDs.
#[test]
fn guid_of_the_other_variant() {
    let angle = angle_description();
    assert_ne!(angle.guid, guid());
    let torque_in_angle = real_vr_in(angle, "crank.torque");
    let speed_in_angle = real_vr_in(angle, "crank.speed");
    let causality = |d: &ModelDescription, name: &str| {
        d.variables
            .iter()
            .find(|v| v.name == name)
            .unwrap()
            .causality
    };
    assert_eq!(causality(description(), "crank.torque"), Causality::Input);
    assert_eq!(causality(angle, "crank.torque"), Causality::Output);

    let (session, messages) = Session::try_with_guid(c"angle", &angle.guid);
    let session = session.unwrap_or_else(|| panic!("{messages:?}"));
    let status = session.set_reals(&[torque_in_angle], &[TORQUE]);
    assert_error(
        &session,
        status,
        &format!(
            "fmi2SetReal: variable crank.torque (vr {torque_in_angle}) with causality output and variability continuous cannot be set in state Instantiated."
        ),
    );
    // The angle variant's inputs are settable (a fresh instance: the error above put the
    // first into Error); the torque variant's parameters are absent.
    let (session, messages) = Session::try_with_guid(c"angle2", &angle.guid);
    let session = session.unwrap_or_else(|| panic!("{messages:?}"));
    assert_eq!(session.set_reals(&[speed_in_angle], &[SPEED0]), OK);
    assert!(!angle.variables.iter().any(|v| v.name == "drive.inertia"));

    // The torque GUID gives the torque variant from the same folder.
    let torque = Session::new(c"torque");
    assert_eq!(torque.set_reals(&[vrs().torque], &[TORQUE]), OK);

    let (none, messages) = Session::try_with_guid(c"bogus", "{not-this-model}");
    assert!(none.is_none());
    let error = messages
        .iter()
        .find(|m| m.status == ERROR)
        .expect("an error message");
    assert!(error.text.starts_with("fmi2Instantiate: "), "{error:?}");
    for fragment in ["GUID mismatch", "{not-this-model}", guid(), &angle.guid] {
        assert!(
            error.text.contains(fragment),
            "{fragment:?} not in {error:?}"
        );
    }
}

#[test]
fn corrupted_state_is_refused() {
    let session = Session::initialized(c"state");
    run(&session, 0, 5);
    let state = session.get_state();
    let reference = run(&session, 5, 3);
    let mut bytes = session.serialize(state);
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0x10;
    let (status, target) = session.deserialize(&bytes);
    assert!(target.is_null());
    assert_error(&session, status, "the serialized FMU state is corrupted");
    let (status, target) = session.deserialize(&bytes[..bytes.len() - 1]);
    assert!(target.is_null());
    assert_error(&session, status, "is truncated");
    let (status, target) = session.deserialize(b"not a state at all");
    assert!(target.is_null());
    assert_error(&session, status, "do not start with \"KEDFMU\"");
    // The instance is unharmed: the good state still restores the run.
    assert_eq!(session.set_state(state), OK);
    assert_eq!(run(&session, 5, 3), reference);
    session.free_state(state);
}

/// Two torque instances with different drive inertias, stepped in turn, give what each gives
/// alone; the larger inertia speeds up less.
#[test]
fn two_instances_interleaved() {
    let light = Session::initialized_with_inertia(c"light", INERTIA);
    let heavy = Session::initialized_with_inertia(c"heavy", 4.0 * INERTIA);
    let mut steps_light = Vec::new();
    let mut steps_heavy = Vec::new();
    for i in 0..100 {
        steps_light.extend(run(&light, i, 1));
        steps_heavy.extend(run(&heavy, i, 1));
    }
    assert_ne!(steps_light, steps_heavy);
    let alone = Session::initialized_with_inertia(c"light alone", INERTIA);
    assert_eq!(run(&alone, 0, 100), steps_light);
    let alone = Session::initialized_with_inertia(c"heavy alone", 4.0 * INERTIA);
    assert_eq!(run(&alone, 0, 100), steps_heavy);
    let speed_light = f64::from_bits(steps_light[99][1]);
    let speed_heavy = f64::from_bits(steps_heavy[99][1]);
    println!(
        "after 100 ms at 50 N m: speed {speed_light} rad/s (J = {INERTIA}), {speed_heavy} rad/s (J = {})",
        4.0 * INERTIA
    );
    assert!(speed_light > speed_heavy && speed_heavy > SPEED0);
    assert!(light.recorder.errors().is_empty());
    assert!(heavy.recorder.errors().is_empty());
}

/// A torque-driven state whose model part is damaged but whose checksum is right (as a buggy
/// or hostile importer could hand one over) is refused with fmi2Error naming what is wrong,
/// or accepted and then stepped with finite outputs — never fmi2Fatal, never a crash — and a
/// good state afterwards restores the run bit for bit.
#[test]
fn damaged_torque_state_with_a_valid_checksum() {
    let session = Session::initialized(c"damaged torque");
    run(&session, 0, 5);
    let state = session.get_state();
    let good = session.serialize(state);
    let reference = run(&session, 5, 3);
    let range = state_slave_range(&good);

    // Targeted damage: the simulation record (KEDSIM) inside the slave's: a NaN in its last
    // number (the saved balance vector), then a finite number so large that the restored
    // state is beyond the model.
    let sim = good[range.clone()]
        .windows(6)
        .position(|w| w == b"KEDSIM")
        .map(|i| range.start + i)
        .expect("the simulation record inside the slave's");
    assert!(sim > range.start);
    let last = range.end - 8;
    let mut cases: Vec<(Vec<u8>, &str)> = Vec::new();
    let mut nan = good.clone();
    nan[last..range.end].copy_from_slice(&f64::NAN.to_le_bytes());
    cases.push((
        nan,
        "FMU state rejected: state data is invalid: non-finite values",
    ));
    let mut magic = good.clone();
    magic[sim] ^= 0xff;
    cases.push((
        magic,
        "FMU state rejected: state data is invalid: the bytes are not a KEDSIM record",
    ));
    for (mut bytes, fragment) in cases {
        resign_state(&mut bytes);
        let (status, damaged) = session.deserialize(&bytes);
        assert_eq!(status, OK, "{:?}", session.recorder.errors());
        let status = session.set_state(damaged);
        assert_error(&session, status, fragment);
        session.free_state(damaged);
        assert_eq!(session.set_state(state), OK);
        assert_eq!(run(&session, 5, 3), reference);
    }

    // Every single byte of the model part flipped.
    let accepted = common::fuzz_model_part(&session, description(), &good, state, &|_| {});
    assert!(accepted > 0);
    assert_eq!(run(&session, 5, 3), reference);
    session.free_state(state);
}

/// A state saved by an instance with another mesh (2 elements per link) restores into one
/// with the default mesh: the state carries its parameters, so the instance takes the saved
/// model and continues exactly as the saving instance does.
#[test]
fn torque_state_restores_into_an_instance_with_another_mesh() {
    let elements = common::vr_in(
        description(),
        "mesh.elements_per_link",
        VariableType::Integer,
    );
    let dofs = common::vr_in(description(), "mesh.dofs", VariableType::Integer);
    let fine = Session::new(c"fine");
    assert_eq!(fine.set_integer(elements, 2), OK);
    let v = vrs();
    assert_eq!(
        fine.set_reals(&[v.inertia, v.speed0], &[INERTIA, SPEED0]),
        OK
    );
    // SAFETY: a live component.
    unsafe {
        assert_eq!((fmi().setup_experiment)(fine.c, 1, 1e-6, 0.0, 1, STOP), OK);
        assert_eq!((fmi().enter_initialization_mode)(fine.c), OK);
        assert_eq!(fine.set_reals(&[v.torque], &[TORQUE]), OK);
        assert_eq!((fmi().exit_initialization_mode)(fine.c), OK);
    }
    run(&fine, 0, 4);
    let state = fine.get_state();
    let bytes = fine.serialize(state);
    fine.free_state(state);
    let reference = run(&fine, 4, 3);
    let coarse = Session::initialized(c"coarse");
    assert_eq!(coarse.integer(dofs), 18);
    let (status, restored) = coarse.deserialize(&bytes);
    assert_eq!(status, OK);
    assert_eq!(
        coarse.set_state(restored),
        OK,
        "{:?}",
        coarse.recorder.errors()
    );
    coarse.free_state(restored);
    assert_eq!(coarse.integer(dofs), 36);
    assert_eq!(run(&coarse, 4, 3), reference);
}

/// The torque's derivative carries it through the step: a step at whose end the torque would
/// pass its declared bound of 1e9 N m is refused before it runs (it ran, and the torque then
/// read 1e10 N m, a value fmi2SetReal refuses); within the bound it steps.
#[test]
fn a_torque_rate_beyond_the_torques_bound_is_refused() {
    let v = vrs();
    for (rate, ok) in [(1e13, false), (-1e13, false), (1e11, true)] {
        let session = Session::initialized_with_inertia(c"rate", 1e6);
        let order = 1;
        // SAFETY: a live component; arrays of length 1.
        let status =
            unsafe { (fmi().set_real_input_derivatives)(session.c, &v.torque, 1, &order, &rate) };
        assert_eq!(status, OK);
        let status = session.step(0.0, 1e-3);
        if ok {
            assert_eq!(status, OK, "{rate}: {:?}", session.recorder.errors());
            let torque = session.reals(&[v.torque])[0];
            assert!(
                (torque - (TORQUE + rate * 1e-3)).abs() <= 1e-6 * torque,
                "{torque}"
            );
        } else {
            assert_error(&session, status, "its magnitude must stay at most 1e9 N.m");
        }
    }
}
