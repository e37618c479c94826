//! The built shared library `libked_fmu.so` driven through its C ABI, as an importer would:
//! every FMI 2.0 Co-AngleDrivenSimulation symbol is resolved with libloading and called with C types
//! declared in `tests/common/mod.rs` (independently of the crate's own definitions). The
//! crate's Rust API is used only for fixtures: the GUID, the variable table (value references
//! are looked up by name), the `resources/mechanism.json` text and reference results of the
//! engine.
//!
//! The logger callback is written in Rust. Rust cannot define a C variadic function on stable,
//! so the test logger takes the five fixed parameters plus the single `%s` argument as a sixth
//! `*const c_char` parameter. The FMU always calls the logger with the format `"%s"` and one
//! string argument; with the x86-64 System V and AArch64 (AAPCS64, Linux) calling
//! conventions a pointer passed as the first variadic argument arrives exactly where a sixth
//! fixed pointer parameter is read. This is a test-only shortcut, not something an FMU may
//! rely on; the test is compiled out on Apple AArch64, where variadic arguments go on the
//! stack.
#![cfg(not(all(target_vendor = "apple", target_arch = "aarch64")))]
#![allow(unsafe_code)]

mod common;
mod rigid;

use std::ffi::{CStr, CString, c_int};
use std::ptr::{null, null_mut};
use std::sync::OnceLock;

use common::{
    CO_SIMULATION, DISCARD, DO_STEP_STATUS, ERROR, H, LAST_SUCCESSFUL_TIME, MODEL_EXCHANGE, OK,
    PENDING_STATUS, STOP, SYMBOLS, Session, TERMINATED, assert_error, assert_instantiation_fails,
    file_uri, fmi, resources, resources_with, scratch_folder,
};
use ked_fmu::fmi2::slave::{ModelDescription, VariableType};
use ked_fmu::fmu::{Drive, export};
use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::{AngleDrivenSimulation, ModelOptions};

/// Model identifier the GUID fixture is derived with (the GUID does not depend on it).
const MODEL_IDENTIFIER: &str = "FourBarKED";

/// 600 rpm [rad/s].
const OMEGA: f64 = 600.0 * 2.0 * std::f64::consts::PI / 60.0;

// ---------------------------------------------------------------------------------------------
// Fixtures from the crate's Rust API.

/// The model description of the built-in benchmark mechanism (what the FMU's
/// `modelDescription.xml` says).
fn description() -> &'static ModelDescription {
    static DESCRIPTION: OnceLock<ModelDescription> = OnceLock::new();
    DESCRIPTION.get_or_init(|| {
        export::description(
            &Mechanism::four_bar_benchmark(),
            Drive::Angle,
            MODEL_IDENTIFIER,
        )
    })
}

fn guid() -> &'static str {
    &description().guid
}

/// The value reference of the variable `name` of type `variable_type`.
fn vr_of(name: &str, variable_type: VariableType) -> u32 {
    common::vr_in(description(), name, variable_type)
}

fn real_start(name: &str) -> f64 {
    common::real_start_in(description(), name)
}

/// The value references the tests use.
struct Vrs {
    angle: u32,
    speed: u32,
    acceleration: u32,
    torque: u32,
    stress: u32,
    dofs: u32,
    elements: u32,
    beta: u32,
    steady_state: u32,
    youngs_modulus: u32,
    coupler_length: u32,
    max_step: u32,
}

fn vrs() -> &'static Vrs {
    static VRS: OnceLock<Vrs> = OnceLock::new();
    VRS.get_or_init(|| {
        use VariableType::{Boolean, Integer, Real};
        Vrs {
            angle: vr_of("crank.angle", Real),
            speed: vr_of("crank.speed", Real),
            acceleration: vr_of("crank.acceleration", Real),
            torque: vr_of("crank.torque", Real),
            stress: vr_of("rocker.midspan.stress", Real),
            dofs: vr_of("mesh.dofs", Integer),
            elements: vr_of("mesh.elements_per_link", Integer),
            beta: vr_of("damping.beta", Real),
            steady_state: vr_of("init.steady_state", Boolean),
            youngs_modulus: vr_of("material.E", Real),
            coupler_length: vr_of("coupler.length", Real),
            max_step: vr_of("solver.max_step", Real),
        }
    })
}

// ---------------------------------------------------------------------------------------------
// Sessions of the angle-driven variant, runs.

impl Session {
    fn new(name: &CStr) -> Session {
        let (_dir, uri) = resources();
        let (session, messages) = Session::try_new(name, CO_SIMULATION, guid(), Some(&uri));
        session.unwrap_or_else(|| panic!("instantiation failed: {messages:?}"))
    }

    /// Instantiated, `parameters` applied, set up (stop time 1 s), initialized with the crank
    /// at angle 0 turning at 600 rpm: in StepComplete at t = 0.
    fn initialized_with(name: &CStr, parameters: impl FnOnce(&Session)) -> Session {
        let session = Session::new(name);
        parameters(&session);
        // SAFETY: a live component.
        unsafe {
            assert_eq!(
                (fmi().setup_experiment)(session.c, 1, 1e-6, 0.0, 1, STOP),
                OK
            );
            assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
            session.set_crank(0.0);
            let status = (fmi().exit_initialization_mode)(session.c);
            assert_eq!(status, OK, "{:?}", session.recorder.errors());
        }
        session.recorder.take();
        session
    }

    fn initialized(name: &CStr) -> Session {
        Session::initialized_with(name, |_| {})
    }

    /// The crank inputs at time `t` of a constant 600 rpm from angle 0, in one fmi2SetReal.
    fn set_crank(&self, t: f64) {
        let v = vrs();
        let status = self.set_reals(
            &[v.angle, v.speed, v.acceleration],
            &[OMEGA * t, OMEGA, 0.0],
        );
        assert_eq!(status, OK, "{:?}", self.recorder.errors());
    }
}

/// Runs communication steps `start..start + steps` of 1 ms with the crank inputs of 600 rpm
/// set before each; returns the bits of the crank torque and the rocker midspan stress after
/// each step.
fn run(session: &Session, start: usize, steps: usize) -> Vec<[u64; 2]> {
    let v = vrs();
    (start..start + steps)
        .map(|i| {
            let t = i as f64 * H;
            session.set_crank(t);
            assert_eq!(session.step(t, H), OK, "{:?}", session.recorder.errors());
            let values = session.reals(&[v.torque, v.stress]);
            [values[0].to_bits(), values[1].to_bits()]
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Tests.

#[test]
fn all_symbols_resolve() {
    let fmi = fmi();
    assert_eq!(SYMBOLS.len(), 34);
    let mut unique = SYMBOLS.to_vec();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), 34);
    // SAFETY: both return static strings.
    unsafe {
        assert_eq!(CStr::from_ptr((fmi.get_types_platform)()), c"default");
        assert_eq!(CStr::from_ptr((fmi.get_version)()), c"2.0");
    }
}

#[test]
fn full_session() {
    let fmi = fmi();
    let v = vrs();
    let session = Session::new(c"ked1");
    let c = session.c;
    let beta = 2.0 * real_start("damping.beta") + 1e-5;
    // SAFETY: `c` is live for the whole test; every array has the length passed with it.
    unsafe {
        assert_eq!((fmi.set_debug_logging)(c, 1, 0, null()), OK);
        // Parameters in Instantiated: a tunable Real, the fixed Integer and Boolean.
        assert_eq!(session.set_reals(&[v.beta], &[beta]), OK);
        assert_eq!(session.set_integer(v.elements, 2), OK);
        assert_eq!(session.set_boolean(v.steady_state, false), OK);
        assert_eq!((fmi.setup_experiment)(c, 1, 1e-6, 0.0, 1, STOP), OK);
        assert_eq!((fmi.enter_initialization_mode)(c), OK);
        session.set_crank(0.0);
        // The parameters read back in InitializationMode.
        assert_eq!(session.reals(&[v.beta]), [beta]);
        assert_eq!(session.integer(v.elements), 2);
        assert!(!session.boolean(v.steady_state));
        assert_eq!(session.reals(&[v.speed]), [OMEGA]);
        assert_eq!((fmi.exit_initialization_mode)(c), OK);

        // The model was built with 2 elements per link.
        let mut two = Mechanism::four_bar_benchmark();
        two.set_elements_per_link(2);
        let dofs = AngleDrivenSimulation::new(two, ModelOptions::default())
            .unwrap()
            .dof_count();
        assert_eq!(dofs, 36);
        assert_eq!(session.integer(v.dofs), dofs as i32);

        let messages = session.recorder.take();
        assert!(messages.iter().all(|m| m.instance == "ked1"));
        assert!(messages.iter().all(|m| m.status < ERROR), "{messages:?}");
        assert!(messages.iter().any(|m| m.category == "logEvents"
            && m.status == OK
            && m.text == format!("model built: 3 links, {dofs} elastic dofs")));
        assert!(messages.iter().any(|m| {
            m.category == "logEvents"
                && m.text
                    .starts_with("initial state: kineto-static deflection")
        }));
        assert!(messages.iter().any(|m| {
            m.category == "logAll"
                && m.text
                    == "fmi2SetupExperiment(tolerance = 1e-6, startTime = 0.0, stopTime = 1.0)"
        }));

        // 50 steps, an FMU state, 50 more: 100 steps of 1 ms at 600 rpm.
        let first = run(&session, 0, 50);
        assert_ne!(first[0], first[49]);
        let state = session.get_state();
        let reference = run(&session, 50, 50);
        assert!((session.time() - 0.1).abs() < 1e-12);
        let [torque, stress] = reference[49].map(f64::from_bits);
        assert!(torque.is_finite() && torque != 0.0, "torque {torque}");
        assert!(stress.is_finite() && stress != 0.0, "stress {stress}");

        // Status queries.
        let mut last = 0.0;
        assert_eq!(
            (fmi.get_real_status)(c, LAST_SUCCESSFUL_TIME, &mut last),
            OK
        );
        assert_eq!(last.to_bits(), session.time().to_bits());
        let mut terminated = 1;
        assert_eq!((fmi.get_boolean_status)(c, TERMINATED, &mut terminated), OK);
        assert_eq!(terminated, 0);
        let mut integer_status = 0;
        assert_eq!(
            (fmi.get_integer_status)(c, DO_STEP_STATUS, &mut integer_status),
            DISCARD
        );
        let mut string_status = null();
        assert_eq!(
            (fmi.get_string_status)(c, PENDING_STATUS, &mut string_status),
            DISCARD
        );
        assert!(session.recorder.take().iter().any(|m| {
            m.status == DISCARD
                && m.category == "logStatusWarning"
                && m.text
                    .starts_with("fmi2GetStringStatus: fmi2PendingStatus has no value")
        }));
        let mut do_step_status = OK;
        assert_eq!(
            (fmi.get_status)(c, DO_STEP_STATUS, &mut do_step_status),
            DISCARD
        );

        // FMU state: restore and run again: bit for bit the same.
        assert_eq!(session.set_state(state), OK);
        assert!((session.time() - 0.05).abs() < 1e-12);
        assert_eq!(run(&session, 50, 50), reference);

        // Serialized: the same through bytes, into a new state and into the existing one.
        let bytes = session.serialize(state);
        assert_eq!(&bytes[..6], b"KEDFMU");
        let (status, restored) = session.deserialize(&bytes);
        assert_eq!(status, OK);
        assert_eq!(session.serialize(restored), bytes);
        let mut reused = state;
        assert_eq!(
            (fmi.deserialize_fmu_state)(c, bytes.as_ptr().cast(), bytes.len(), &mut reused),
            OK
        );
        assert_eq!(reused, state);
        assert_eq!(session.set_state(restored), OK);
        assert_eq!(run(&session, 50, 50), reference);
        // A state taken after the restore is the one saved, bit for bit.
        assert_eq!(session.set_state(restored), OK);
        let again = session.get_state();
        assert_eq!(session.serialize(again), bytes);
        session.free_state(again);
        // Overwriting an existing state keeps its pointer.
        let mut overwritten = state;
        assert_eq!((fmi.get_fmu_state)(c, &mut overwritten), OK);
        assert_eq!(overwritten, state);
        session.free_state(state);
        session.free_state(restored);
        session.free_state(null_mut());
        assert_eq!((fmi.free_fmu_state)(c, null_mut()), OK);
        assert_eq!(run(&session, 50, 50), reference);

        // A tunable parameter between steps.
        assert_eq!(session.set_reals(&[v.beta], &[2.0 * beta]), OK);
        assert_eq!(session.reals(&[v.beta]), [2.0 * beta]);

        // Step to the stop time, terminate, read the final values, reset and start again.
        for i in 100..1000 {
            session.set_crank(i as f64 * H);
            assert_eq!(session.step(session.time(), H), OK);
        }
        assert!((session.time() - STOP).abs() < 1e-9);
        assert_eq!((fmi.terminate)(c), OK);
        let mut terminated = 0;
        assert_eq!((fmi.get_boolean_status)(c, TERMINATED, &mut terminated), OK);
        assert!(session.reals(&[v.torque])[0].is_finite());
        assert_eq!(session.integer(v.dofs), dofs as i32);
        assert_eq!((fmi.reset)(c), OK);

        // After the reset: the start values again, and the run of a fresh instance.
        assert_eq!((fmi.setup_experiment)(c, 1, 1e-6, 0.0, 1, STOP), OK);
        assert_eq!((fmi.enter_initialization_mode)(c), OK);
        assert_eq!(session.reals(&[v.beta]), [real_start("damping.beta")]);
        assert_eq!(session.integer(v.elements), 1);
        session.set_crank(0.0);
        assert_eq!((fmi.exit_initialization_mode)(c), OK);
        assert_eq!(session.integer(v.dofs), 18);
        let after_reset = run(&session, 0, 100);
        assert_eq!((fmi.terminate)(c), OK);
        assert!(session.recorder.errors().is_empty());
        let fresh = Session::initialized(c"fresh");
        assert_eq!(run(&fresh, 0, 100), after_reset);
    }
}

/// The FMU's outputs are the engine's, bit for bit: `Simulation::advance` over each
/// communication step from the crank inputs, in sub-steps of `solver.max_step`.
#[test]
fn outputs_are_the_engines() {
    let session = Session::initialized(c"engine");
    let through_abi = run(&session, 0, 100);

    let mechanism = Mechanism::four_bar_benchmark();
    // The FMU's default level.
    let options = ModelOptions {
        level: ked_fmu::fmu::variables::DEFAULT_LEVEL,
        ..Default::default()
    };
    let mut sim = AngleDrivenSimulation::new(mechanism, options).unwrap();
    let crank = |t: f64| CrankMotion {
        angle: OMEGA * t,
        speed: OMEGA,
        acceleration: 0.0,
    };
    sim.start_quasi_static(crank(0.0)).unwrap();
    let max_step = real_start("solver.max_step");
    let direct: Vec<[u64; 2]> = (0..100)
        .map(|i| {
            sim.advance(H, crank(i as f64 * H), max_step).unwrap();
            let stress = sim.probe_by_name("rocker.midspan").unwrap().stress;
            [sim.crank_torque().to_bits(), stress.to_bits()]
        })
        .collect();
    assert_eq!(through_abi, direct);
}

/// fmi2SetRealInputDerivatives on the crank angle (orders 1 and 2) drives the step exactly as
/// the speed and acceleration inputs do.
#[test]
fn input_derivatives_drive_the_crank() {
    let v = vrs();
    let reference = run(&Session::initialized(c"inputs"), 0, 10);
    let session = Session::initialized(c"derivatives");
    let derived: Vec<[u64; 2]> = (0..10)
        .map(|i| {
            let t = i as f64 * H;
            assert_eq!(
                session.set_reals(&[v.angle, v.speed, v.acceleration], &[OMEGA * t, 0.0, 0.0]),
                OK
            );
            // SAFETY: arrays of length 2.
            let status = unsafe {
                (fmi().set_real_input_derivatives)(
                    session.c,
                    [v.angle, v.angle].as_ptr(),
                    2,
                    [1, 2].as_ptr(),
                    [OMEGA, 0.0].as_ptr(),
                )
            };
            assert_eq!(status, OK, "{:?}", session.recorder.errors());
            assert_eq!(session.step(t, H), OK, "{:?}", session.recorder.errors());
            let values = session.reals(&[v.torque, v.stress]);
            [values[0].to_bits(), values[1].to_bits()]
        })
        .collect();
    assert_eq!(derived, reference);
}

/// The crank angle's input derivatives are a speed and an acceleration, the speed's an
/// acceleration: beyond those inputs' bounds they are refused when set (a crank angle rate of
/// 1e300 was taken, and every output read after a restore of that state failed).
#[test]
fn input_derivatives_beyond_the_inputs_bounds_are_refused() {
    let v = vrs();
    for (vr, order, value, fragment) in [
        (
            v.angle,
            1,
            1e300,
            "crank speed, whose magnitude must be at most 1e4 rad/s",
        ),
        (
            v.angle,
            2,
            -2e8,
            "crank acceleration, whose magnitude must be at most 1e8 rad/s2",
        ),
        (
            v.speed,
            1,
            2e8,
            "crank acceleration, whose magnitude must be at most 1e8 rad/s2",
        ),
    ] {
        let session = Session::initialized(c"bounds");
        assert_eq!(session.step(0.0, H), OK);
        // SAFETY: arrays of length 1.
        let status =
            unsafe { (fmi().set_real_input_derivatives)(session.c, &vr, 1, &order, &value) };
        assert_error(&session, status, fragment);
        let session = Session::initialized(c"bounds ok");
        let within = value.signum()
            * if order == 1 && vr == v.angle {
                1e4
            } else {
                1e8
            };
        // SAFETY: arrays of length 1.
        let status =
            unsafe { (fmi().set_real_input_derivatives)(session.c, &vr, 1, &order, &within) };
        assert_eq!(status, OK, "{:?}", session.recorder.errors());
        assert!(session.reals(&[v.torque])[0].is_finite());
    }
}

/// A state whose crank inputs or their derivatives lie beyond the setters' bounds (a blob
/// edited and re-signed) is refused by fmi2SetFMUstate: restored, every output read failed
/// ("crank.speed = 1e300 is invalid").
#[test]
fn a_state_with_inputs_beyond_their_bounds_is_refused() {
    let v = vrs();
    let marker = 1234.56789;
    for case in 0..5 {
        let session = Session::initialized(c"restore bounds");
        assert_eq!(session.step(0.0, H), OK);
        session.set_crank(H);
        let derivative = |vr: u32, order: c_int| {
            // SAFETY: a live component; arrays of length 1.
            unsafe { (fmi().set_real_input_derivatives)(session.c, &vr, 1, &order, &marker) }
        };
        let status = match case {
            0 => derivative(v.angle, 1),
            1 => derivative(v.angle, 2),
            2 => derivative(v.speed, 1),
            3 => session.set_reals(&[v.acceleration], &[marker]),
            _ => session.set_reals(&[v.speed], &[marker]),
        };
        assert_eq!(status, OK, "{:?}", session.recorder.errors());
        let state = session.get_state();
        let mut bytes = session.serialize(state);
        let pattern = marker.to_le_bytes();
        let positions: Vec<usize> = (0..bytes.len() - 8)
            .filter(|&i| bytes[i..i + 8] == pattern)
            .collect();
        assert_eq!(positions.len(), 1, "case {case}");
        bytes[positions[0]..positions[0] + 8].copy_from_slice(&1e300f64.to_le_bytes());
        common::resign_state(&mut bytes);
        let (status, restored) = session.deserialize(&bytes);
        assert_eq!(status, OK, "case {case}: {:?}", session.recorder.errors());
        let status = session.set_state(restored);
        assert_error(&session, status, "inputs beyond their bounds");
        // The state as saved restores, and its outputs answer.
        assert_eq!(unsafe { (fmi().reset)(session.c) }, OK);
        assert_eq!(
            session.set_state(state),
            OK,
            "{:?}",
            session.recorder.errors()
        );
        assert!(session.reals(&[v.torque])[0].is_finite());
    }
}

#[test]
fn output_derivatives_are_not_provided() {
    let v = vrs();
    let session = Session::initialized(c"outder");
    assert_eq!(session.step(0.0, H), OK);
    let mut value = 0.0;
    // SAFETY: arrays of length 1.
    let status = unsafe {
        (fmi().get_real_output_derivatives)(session.c, &v.torque, 1, [1].as_ptr(), &mut value)
    };
    assert_error(
        &session,
        status,
        "fmi2GetRealOutputDerivatives: this model provides no output derivatives (maxOutputDerivativeOrder=\"0\").",
    );
}

#[test]
fn wrong_call_order() {
    let session = Session::new(c"order");
    // SAFETY: a live component.
    unsafe {
        let status = (fmi().do_step)(session.c, 0.0, H, 0);
        assert_error(&session, status, "fmi2DoStep: Illegal call sequence.");
        // Only fmi2FreeInstance, fmi2Reset, getters and FMU states are allowed now.
        let status = (fmi().enter_initialization_mode)(session.c);
        assert_error(
            &session,
            status,
            "fmi2EnterInitializationMode: Illegal call sequence.",
        );
        assert_eq!((fmi().reset)(session.c), OK);
        // Getters are not allowed in Instantiated.
        let mut value = 0.0;
        let status = (fmi().get_real)(session.c, &vrs().torque, 1, &mut value);
        assert_error(&session, status, "fmi2GetReal: Illegal call sequence.");
    }
    let session = Session::initialized(c"order2");
    // SAFETY: a live component.
    unsafe {
        let status = (fmi().exit_initialization_mode)(session.c);
        assert_error(
            &session,
            status,
            "fmi2ExitInitializationMode: Illegal call sequence.",
        );
    }
    let session = Session::initialized(c"order3");
    // SAFETY: a live component.
    unsafe {
        let status = (fmi().cancel_step)(session.c);
        assert_error(&session, status, "fmi2CancelStep: Illegal call sequence.");
    }
    let session = Session::initialized(c"order4");
    // SAFETY: a live component; the arrays are never read (the call is refused first).
    unsafe {
        let status =
            (fmi().get_directional_derivative)(session.c, null(), 0, null(), 0, null(), null_mut());
        assert_error(&session, status, "nUnknown = 0");
    }
    let session = Session::initialized(c"order5");
    // SAFETY: a live component.
    unsafe {
        assert_eq!((fmi().terminate)(session.c), OK);
        let status = session.step(0.0, H);
        assert_error(&session, status, "fmi2DoStep: Illegal call sequence.");
    }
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
    // An Integer's value reference is no Real's.
    let session = Session::initialized(c"vr2");
    let dofs = vrs().dofs;
    // SAFETY: arrays of length 1.
    let status = unsafe { (fmi().get_real)(session.c, &dofs, 1, &mut value) };
    assert_error(
        &session,
        status,
        &format!("unknown value reference {dofs}: no Real variable has it."),
    );
    // No String variables at all.
    let session = Session::initialized(c"vr3");
    let mut text = null();
    // SAFETY: arrays of length 1.
    let status = unsafe { (fmi().get_string)(session.c, [0].as_ptr(), 1, &mut text) };
    assert_error(
        &session,
        status,
        "fmi2GetString: unknown value reference 0: no String variable has it.",
    );
    let session = Session::new(c"vr4");
    let label = c"label";
    // SAFETY: arrays of length 1.
    let status =
        unsafe { (fmi().set_string)(session.c, [0].as_ptr(), 1, [label.as_ptr()].as_ptr()) };
    assert_error(
        &session,
        status,
        "fmi2SetString: unknown value reference 0: no String variable has it.",
    );
}

#[test]
fn fixed_parameter_after_initialization() {
    let v = vrs();
    let session = Session::initialized(c"fixed");
    let status = session.set_reals(&[v.youngs_modulus], &[2.0 * real_start("material.E")]);
    assert_error(
        &session,
        status,
        &format!(
            "fmi2SetReal: variable material.E (vr {}) with causality parameter and variability fixed cannot be set in state StepComplete.",
            v.youngs_modulus
        ),
    );
    let session = Session::initialized(c"fixed2");
    let status = session.set_integer(v.elements, 8);
    assert_error(&session, status, "variable mesh.elements_per_link");
    // Outputs are never settable.
    let session = Session::new(c"fixed3");
    let status = session.set_reals(&[v.torque], &[1.0]);
    assert_error(&session, status, "variable crank.torque");
}

#[test]
fn non_finite_crank_inputs() {
    let v = vrs();
    for (vr, name, value) in [
        (v.angle, "crank.angle", f64::NAN),
        (v.speed, "crank.speed", f64::INFINITY),
        (v.acceleration, "crank.acceleration", f64::NEG_INFINITY),
        (v.angle, "crank.angle", f64::INFINITY),
    ] {
        let session = Session::initialized(c"nan");
        let status = session.set_reals(&[vr], &[value]);
        assert_error(
            &session,
            status,
            &format!(
                "fmi2SetReal: value {value:?} for variable {name} (vr {vr}) is not a finite number."
            ),
        );
    }
    // Out-of-range parameter values are refused by the model with the variable's name.
    let session = Session::new(c"range");
    let status = session.set_integer(v.elements, 0);
    assert_error(&session, status, "mesh.elements_per_link = 0 is invalid");
    let session = Session::new(c"range2");
    let status = session.set_reals(&[v.max_step], &[-1e-4]);
    assert_error(&session, status, "solver.max_step = -0.0001 is invalid");
    // Sub-steps shorter than 1e-7 s would be tiny steps, which keep the state rather than
    // integrate it: a limit below that is refused (a restored one of 3.6e-308 s made a step
    // of 1e-300 s take 2.7e7 of them, 279 s).
    let session = Session::new(c"range3");
    let status = session.set_reals(&[v.max_step], &[5e-8]);
    assert_error(
        &session,
        status,
        "solver.max_step = 5e-8 is invalid: must be at least 1e-7 s",
    );
    let session = Session::new(c"range4");
    assert_eq!(session.set_reals(&[v.max_step], &[1e-7]), OK);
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
    }
}

#[test]
fn wrong_communication_point() {
    let session = Session::initialized(c"t");
    session.set_crank(0.0);
    assert_eq!(session.step(0.0, H), OK);
    let status = session.step(0.0005, H);
    assert_error(
        &session,
        status,
        "currentCommunicationPoint = 0.0005 is not the time of the instance, 0.001",
    );
}

#[test]
fn step_beyond_stop_time() {
    let session = Session::initialized(c"stop");
    let status = session.step(0.0, STOP + 0.5);
    assert_error(&session, status, "after the stop time 1.0");
}

#[test]
fn guid_mismatch() {
    let (dir, uri) = resources();
    let result = Session::try_new(c"guid", CO_SIMULATION, "{not-this-model}", Some(&uri));
    assert_instantiation_fails(result, "guid", &["{not-this-model}", guid()]);
    // The benchmark's GUID with another mechanism in resources/: a stale FMU.
    let mut other = Mechanism::four_bar_benchmark();
    other.links[1].length *= 1.01;
    let other_guid = export::description(&other, Drive::Angle, MODEL_IDENTIFIER).guid;
    assert_ne!(other_guid, guid());
    let (_other_dir, other_uri) = resources_with("other mechanism", &other.to_json());
    let result = Session::try_new(c"stale", CO_SIMULATION, guid(), Some(&other_uri));
    assert_instantiation_fails(result, "stale", &["GUID mismatch", guid(), &other_guid]);
    // Sanity: the right GUID with each folder works.
    let (session, messages) = Session::try_new(c"ok", CO_SIMULATION, &other_guid, Some(&other_uri));
    assert!(session.is_some(), "{messages:?}");
    let _ = dir;
}

#[test]
fn resources_and_fmu_type() {
    // No resources folder.
    let result = Session::try_new(c"res", CO_SIMULATION, guid(), None);
    assert_instantiation_fails(result, "res", &["no resource location was given"]);
    let result = Session::try_new(c"res", CO_SIMULATION, guid(), Some(c""));
    assert_instantiation_fails(result, "res", &["no resource location was given"]);
    // A folder that does not exist.
    let result = Session::try_new(
        c"res2",
        CO_SIMULATION,
        guid(),
        Some(c"file:///no/such/resources"),
    );
    assert_instantiation_fails(result, "res2", &["/no/such/resources is not a folder"]);
    // A folder without mechanism.json.
    let empty = scratch_folder("empty");
    let result = Session::try_new(c"res3", CO_SIMULATION, guid(), Some(&file_uri(&empty)));
    assert_instantiation_fails(
        result,
        "res3",
        &["cannot read the mechanism description", "mechanism.json"],
    );
    // mechanism.json that is not JSON.
    let (_, uri) = resources_with("bad json", "{ \"name\": \"four-bar\", links: [");
    let result = Session::try_new(c"res4", CO_SIMULATION, guid(), Some(&uri));
    assert_instantiation_fails(
        result,
        "res4",
        &["mechanism.json", "mechanism JSON is invalid"],
    );
    // JSON that is not a valid mechanism: the error names the field.
    let mut json: serde_json::Value =
        serde_json::from_str(&Mechanism::four_bar_benchmark().to_json()).unwrap();
    json["links"][1]["length"] = (-0.5).into();
    let (_, uri) = resources_with("bad mechanism", &json.to_string());
    let result = Session::try_new(c"res5", CO_SIMULATION, guid(), Some(&uri));
    assert_instantiation_fails(result, "res5", &["links[coupler].length = -0.5 is invalid"]);
    // Model Exchange is not implemented.
    let (path, uri) = resources();
    let result = Session::try_new(c"me", MODEL_EXCHANGE, guid(), Some(&uri));
    assert_instantiation_fails(result, "me", &["fmi2ModelExchange is not supported"]);
    // Other accepted URI forms.
    for uri in [
        format!("file:{}", path.display()),
        format!("file://localhost{}", path.display()),
        format!("{}", path.display()),
    ] {
        let uri = CString::new(uri).unwrap();
        let (session, messages) = Session::try_new(c"uri", CO_SIMULATION, guid(), Some(&uri));
        assert!(session.is_some(), "{uri:?}: {messages:?}");
    }
}

/// Parameters of a linkage that cannot close its loop: fmi2ExitInitializationMode fails with
/// fmi2Error and says why; the instance can be reset and used, and the host goes on.
#[test]
fn linkage_that_cannot_be_assembled() {
    let v = vrs();
    let session = Session::new(c"broken");
    assert_eq!(session.set_reals(&[v.coupler_length], &[0.1]), OK);
    // SAFETY: a live component.
    unsafe {
        assert_eq!(
            (fmi().setup_experiment)(session.c, 1, 1e-6, 0.0, 1, STOP),
            OK
        );
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
        session.set_crank(0.0);
        let status = (fmi().exit_initialization_mode)(session.c);
        let errors = session.recorder.errors();
        assert_eq!(status, ERROR, "{errors:?}");
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(
            errors[0].starts_with("fmi2ExitInitializationMode: ")
                && errors[0].contains("cannot be assembled"),
            "{errors:?}"
        );
        // In Error: no stepping, but getters, reset and a new start.
        let status = session.step(0.0, H);
        assert_error(&session, status, "fmi2DoStep: Illegal call sequence.");
        assert_eq!(session.reals(&[v.coupler_length]), [0.1]);
        assert_eq!((fmi().reset)(session.c), OK);
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
        session.set_crank(0.0);
        assert_eq!((fmi().exit_initialization_mode)(session.c), OK);
    }
    let recovered = run(&session, 0, 20);
    assert_eq!(run(&Session::initialized(c"healthy"), 0, 20), recovered);
}

/// Rewrites the checksum of a serialized FMU state (FNV-1a 64 of every byte before it).
fn resign(bytes: &mut [u8]) {
    let body = bytes.len() - 8;
    let hash = bytes[..body]
        .iter()
        .fold(0xcbf2_9ce4_8422_2325u64, |hash, &byte| {
            (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3)
        });
    bytes[body..].copy_from_slice(&hash.to_le_bytes());
}

/// The byte range of the slave's part of a serialized FMU state.
fn slave_range(bytes: &[u8]) -> std::ops::Range<usize> {
    common::state_slave_range(bytes)
}

#[test]
fn corrupted_and_truncated_state() {
    let session = Session::initialized(c"state");
    run(&session, 0, 5);
    let state = session.get_state();
    let mut bytes = session.serialize(state);
    session.free_state(state);
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0x10;
    let (status, target) = session.deserialize(&bytes);
    assert!(target.is_null());
    assert_error(&session, status, "the serialized FMU state is corrupted");

    let session = Session::initialized(c"truncated");
    let state = session.get_state();
    let bytes = session.serialize(state);
    for length in [bytes.len() - 1, bytes.len() / 2, 7, 0] {
        let (status, target) = session.deserialize(&bytes[..length]);
        assert!(target.is_null());
        assert_eq!(status, ERROR);
    }
    let (status, _) = session.deserialize(&bytes[..bytes.len() - 1]);
    assert_error(&session, status, "is truncated");
    let (status, _) = session.deserialize(b"not a state at all");
    assert_error(&session, status, "do not start with \"KEDFMU\"");
    session.free_state(state);
}

/// A state whose model part is damaged but whose checksum is right (as a buggy or hostile
/// importer could hand one over) is refused by the model with fmi2Error, never a crash or
/// fmi2Fatal, and a good state afterwards restores the instance.
#[test]
fn damaged_state_with_a_valid_checksum() {
    let session = Session::initialized(c"damaged");
    run(&session, 0, 5);
    let state = session.get_state();
    let good = session.serialize(state);
    let reference = run(&session, 5, 3);
    let range = slave_range(&good);

    // Whole-structure damage: refused. The model part (`Slave::snapshot` of
    // src/fmu/slave.rs) is a record of the project's format (src/codec.rs): "KEDSLV", the
    // version (u16), then postcard fields: the parameters' mechanism JSON (varint length and
    // text), the max step (f64), two flags (one byte each) and the crank inputs (f64); the
    // engine's record and its vectors end it.
    let mut at = range.start + 8;
    let mut json_length = 0usize;
    let mut shift = 0;
    let length_at = at;
    loop {
        let byte = good[at];
        json_length |= usize::from(byte & 0x7f) << shift;
        shift += 7;
        at += 1;
        if byte & 0x80 == 0 {
            break;
        }
    }
    assert!(
        at - length_at >= 2,
        "a JSON of {json_length} bytes has a 2-byte length"
    );
    let json_start = at;
    let inputs = json_start + json_length + 8 + 2;
    let mut cases: Vec<(Vec<u8>, &str)> = Vec::new();
    let mut magic = good.clone();
    magic[range.start] ^= 0xff;
    cases.push((magic, "FMU state rejected: not a state of this model"));
    let mut length = good.clone();
    // The last byte of the varint: a length far beyond the record's end.
    length[json_start - 1] = 0x7f;
    cases.push((length, "FMU state rejected: truncated"));
    let mut json = good.clone();
    json[json_start] = b'[';
    cases.push((json, "FMU state rejected: its parameters"));
    let mut nan_input = good.clone();
    nan_input[inputs..inputs + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    cases.push((nan_input, "FMU state rejected: non-finite inputs"));
    let mut nan_state = good.clone();
    let last = range.end - 8;
    nan_state[last..range.end].copy_from_slice(&f64::NAN.to_le_bytes());
    cases.push((nan_state, "non-finite values"));
    for (mut bytes, fragment) in cases {
        resign(&mut bytes);
        let (status, damaged) = session.deserialize(&bytes);
        assert_eq!(status, OK, "{:?}", session.recorder.errors());
        let status = session.set_state(damaged);
        assert_error(&session, status, fragment);
        session.free_state(damaged);
        assert_eq!(session.set_state(state), OK);
        assert_eq!(run(&session, 5, 3), reference);
    }

    // Every single byte of the model part flipped: fmi2OK or fmi2Error, never fmi2Fatal; a
    // good state then restores the run.
    let accepted = common::fuzz_model_part(&session, description(), &good, state, &|s| {
        s.set_crank(s.time())
    });
    assert!(accepted > 0);
    assert_eq!(run(&session, 5, 3), reference);
    session.free_state(state);
}

#[test]
fn null_arguments_and_percent_signs() {
    let v = vrs();
    let session = Session::initialized(c"null");
    // SAFETY: NULL arrays with nvr = 0 are allowed; with nvr > 0 they are rejected before
    // they are read.
    unsafe {
        assert_eq!((fmi().get_real)(session.c, null(), 0, null_mut()), OK);
        assert_eq!((fmi().set_real)(session.c, null(), 0, null()), OK);
        let status = (fmi().get_real)(session.c, &v.torque, 1, null_mut());
        assert_error(
            &session,
            status,
            "fmi2GetReal: Invalid argument value[] = NULL.",
        );
    }
    let session = Session::initialized(c"null2");
    // SAFETY: as above.
    unsafe {
        let status = (fmi().set_real)(session.c, null(), 3, [0.0; 3].as_ptr());
        assert_error(
            &session,
            status,
            "fmi2SetReal: Invalid argument vr[] = NULL.",
        );
    }
    let session = Session::initialized(c"null3");
    // SAFETY: as above.
    unsafe {
        let status = (fmi().get_integer)(session.c, &v.dofs, 1, null_mut());
        assert_error(
            &session,
            status,
            "fmi2GetInteger: Invalid argument value[] = NULL.",
        );
    }
    let session = Session::initialized(c"null4");
    // SAFETY: as above.
    unsafe {
        let status =
            (fmi().set_real_input_derivatives)(session.c, &v.angle, 1, null(), [1.0].as_ptr());
        assert_eq!(status, ERROR);
        assert!(!session.recorder.errors().is_empty());
    }
    let session = Session::initialized(c"null5");
    // SAFETY: a NULL state pointer variable.
    unsafe {
        let status = (fmi().get_fmu_state)(session.c, null_mut());
        assert_eq!(status, ERROR);
        assert!(!session.recorder.errors().is_empty());
    }
    // SAFETY: a NULL component is refused by every function that takes one.
    unsafe {
        assert_eq!((fmi().do_step)(null_mut(), 0.0, H, 0), ERROR);
        assert_eq!((fmi().get_real)(null_mut(), &v.torque, 1, &mut 0.0), ERROR);
        assert_eq!((fmi().set_real)(null_mut(), &v.angle, 1, &0.0), ERROR);
        assert_eq!((fmi().enter_initialization_mode)(null_mut()), ERROR);
        assert_eq!((fmi().terminate)(null_mut()), ERROR);
        assert_eq!((fmi().reset)(null_mut()), ERROR);
        (fmi().free_instance)(null_mut());
    }
    let session = Session::new(c"percent %s%n%d");
    let category = c"%s%n%s%d";
    // SAFETY: one category string.
    let status =
        unsafe { (fmi().set_debug_logging)(session.c, 1, 1, [category.as_ptr()].as_ptr()) };
    let messages = session.recorder.take();
    assert_eq!(status, ERROR);
    assert!(
        messages.iter().any(|m| m.instance == "percent %s%n%d"
            && m.text.contains("unknown log category \"%s%n%s%d\""))
    );
}

#[test]
fn two_instances_at_once() {
    let v = vrs();
    let stiff = 2.0 * real_start("material.E");
    let a = Session::initialized(c"a");
    let b = Session::initialized_with(c"b", |b| {
        assert_eq!(b.set_reals(&[v.youngs_modulus], &[stiff]), OK);
    });
    let mut steps_a = Vec::new();
    let mut steps_b = Vec::new();
    for i in 0..100 {
        steps_a.extend(run(&a, i, 1));
        steps_b.extend(run(&b, i, 1));
    }
    assert_ne!(steps_a, steps_b);
    // Each matches a run of its own.
    let alone = Session::initialized(c"alone");
    assert_eq!(run(&alone, 0, 100), steps_a);
    let alone_b = Session::initialized_with(c"alone b", |b| {
        assert_eq!(b.set_reals(&[v.youngs_modulus], &[stiff]), OK);
    });
    assert_eq!(run(&alone_b, 0, 100), steps_b);
    // A state of one instance, serialized, restores another instance with the same
    // parameters ...
    let state = a.get_state();
    let bytes = a.serialize(state);
    let fresh = Session::initialized(c"fresh");
    let (status, copy) = fresh.deserialize(&bytes);
    assert_eq!(status, OK);
    assert_eq!(fresh.set_state(copy), OK);
    let continued = run(&fresh, 100, 5);
    // ... and one with other parameters too: the state carries them.
    let (status, copy) = b.deserialize(&bytes);
    assert_eq!(status, OK);
    assert_eq!(b.set_state(copy), OK);
    assert_eq!(run(&b, 100, 5), continued);
    assert_eq!(run(&a, 100, 5), continued);
    // The pointer itself belongs to `a`: another instance refuses it.
    let status = b.set_state(state);
    assert_error(&b, status, "is not an FMU state of this instance");
    a.free_state(state);
    assert!(a.recorder.errors().is_empty());
    assert!(b.recorder.errors().is_empty());
}

#[test]
fn instances_on_several_threads() {
    let reference = run(&Session::initialized(c"reference"), 0, 100);
    let results: Vec<Vec<[u64; 2]>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..4)
            .map(|k| {
                scope.spawn(move || {
                    let name = CString::new(format!("thread{k}")).unwrap();
                    let session = Session::initialized(&name);
                    let result = run(&session, 0, 100);
                    let messages = session.recorder.take();
                    assert!(messages.iter().all(|m| m.instance == format!("thread{k}")));
                    result
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for result in results {
        assert_eq!(result, reference);
    }
}

/// From the mechanism at rest (inputs left at their start values, no gravity in the
/// benchmark: no torque) and from the kineto-static state at 600 rpm, 100 steps of 1 ms at
/// 600 rpm (one revolution) give a driving torque and a rocker midspan stress of the size the
/// rigid-body dynamics of the aluminium four-bar sets (`tests/rigid`, from the benchmark's
/// data in METHOD.md): the rigid torque peaks at 909 N m over the revolution, the closed-form
/// kineto-static midspan stress at 106.5 MPa. The elastic linkage's response is a dynamic
/// amplification of these (the steady state at 600 rpm: torque swing 2465 N m, peak stress
/// 206 MPa, a factor 1.9 over the kineto-static one): over the revolution the largest |torque|
/// and |stress| lie within a factor 0.5 to 2.5 of the rigid ones (measured: from rest 1104 N m
/// and 191 MPa, from the kineto-static state 996 N m and 138 MPa).
#[test]
fn torque_after_100_steps_from_rest() {
    let v = vrs();
    assert_eq!(real_start("gravity.x"), 0.0);
    assert_eq!(real_start("gravity.y"), 0.0);
    let session = Session::new(c"rest");
    // SAFETY: a live component.
    unsafe {
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
        assert_eq!((fmi().exit_initialization_mode)(session.c), OK);
    }
    let [torque, stress] = session.reals(&[v.torque, v.stress]).try_into().unwrap();
    assert!(
        torque.abs() < 1e-9 && stress.abs() < 1e-3,
        "at rest: {torque} N m, {stress} Pa"
    );
    let from_rest = run(&session, 0, 100);
    let from_kineto_static = run(&Session::initialized(c"kineto-static"), 0, 100);
    let peak_torque = rigid::peak_torque(OMEGA);
    let peak_stress = rigid::peak_rocker_midspan_stress(OMEGA);
    for (label, result) in [("rest", from_rest), ("kineto-static", from_kineto_static)] {
        let torques: Vec<f64> = result.iter().map(|r| f64::from_bits(r[0])).collect();
        let stresses: Vec<f64> = result.iter().map(|r| f64::from_bits(r[1])).collect();
        let max_torque = torques.iter().fold(0.0, |m: f64, x| m.max(x.abs()));
        let max_stress = stresses.iter().fold(0.0, |m: f64, x| m.max(x.abs()));
        println!(
            "from {label}: max |torque| {max_torque} N m (rigid peak {peak_torque}), \
             max |stress| {max_stress} Pa (kineto-static peak {peak_stress})"
        );
        assert!(
            torques.iter().chain(&stresses).all(|x| x.is_finite()),
            "from {label}"
        );
        assert!(
            max_torque > 0.5 * peak_torque && max_torque < 2.5 * peak_torque,
            "from {label}: max |torque| {max_torque} N m, rigid peak {peak_torque} N m"
        );
        assert!(
            max_stress > 0.5 * peak_stress && max_stress < 2.5 * peak_stress,
            "from {label}: max |stress| {max_stress} Pa, kineto-static peak {peak_stress} Pa"
        );
    }
}

/// `init.steady_state = true` starts in the periodic steady state: after one crank revolution
/// (100 steps of 1 ms at 600 rpm) torque and stress are back at their initial values.
#[test]
fn steady_state_start_is_periodic() {
    let v = vrs();
    let session = Session::initialized_with(c"steady", |s| {
        assert_eq!(s.set_boolean(v.steady_state, true), OK);
    });
    assert!(session.boolean(v.steady_state));
    let start = session.reals(&[v.torque, v.stress]);
    let revolution = run(&session, 0, 100);
    let end = revolution[99].map(f64::from_bits);
    for (a, b) in start.iter().zip(end) {
        assert!(
            (a - b).abs() <= 1e-8 * a.abs(),
            "start {start:?}, after a revolution {end:?}"
        );
    }
    // Not the quasi-static start.
    let quasi_static = Session::initialized(c"quasi");
    assert_ne!(quasi_static.reals(&[v.torque])[0], start[0]);
}

/// The initial crank torque of a start at angle 0, 600 rpm and `acceleration`, read after
/// fmi2ExitInitializationMode.
fn initial_torque(acceleration: f64) -> f64 {
    let v = vrs();
    let session = Session::new(c"reference");
    // SAFETY: a live component.
    unsafe {
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
        let inputs = [v.angle, v.speed, v.acceleration];
        assert_eq!(session.set_reals(&inputs, &[0.0, OMEGA, acceleration]), OK);
        assert_eq!((fmi().exit_initialization_mode)(session.c), OK);
    }
    session.reals(&[v.torque])[0]
}

/// In Initialization Mode the outputs are those of the current parameters and inputs (FMI 2.0
/// allows fmi2GetReal there; master algorithms read initial outputs to start the exchange),
/// and they follow fmi2SetReal of inputs and parameters.
#[test]
fn outputs_in_initialization_mode() {
    let v = vrs();
    let fmi = fmi();
    let steady = initial_torque(0.0);
    let accelerating = initial_torque(500.0);
    assert_ne!(steady, accelerating);
    let session = Session::new(c"init outputs");
    // SAFETY: a live component; arrays of the lengths passed.
    unsafe {
        assert_eq!((fmi.enter_initialization_mode)(session.c), OK);
        session.set_crank(0.0);
        assert_eq!(session.reals(&[v.torque]), [steady]);
        assert_eq!(session.integer(v.dofs), 18);
        assert_eq!(session.set_reals(&[v.acceleration], &[500.0]), OK);
        assert_eq!(session.reals(&[v.torque]), [accelerating]);
        assert_eq!(session.set_integer(v.elements, 2), OK);
        assert_eq!(session.integer(v.dofs), 36);
        assert_eq!(session.set_integer(v.elements, 1), OK);
        assert_eq!(session.set_reals(&[v.acceleration], &[0.0]), OK);
        let during = (session.reals(&[v.torque])[0], session.integer(v.dofs));
        assert_eq!((fmi.exit_initialization_mode)(session.c), OK);
        let after = (session.reals(&[v.torque])[0], session.integer(v.dofs));
        assert_eq!(during, (steady, 18));
        assert_eq!(after, during);
    }
    assert!(session.recorder.errors().is_empty());
}

// ---------------------------------------------------------------------------------------------
// What FMI 2.0 leads an importer to expect beyond the call sequence: FMU states that carry
// the parameters, outputs in Initialization Mode that follow what was set there.

/// An FMU state is the whole state, parameters included: a state taken in Instantiated
/// restores the start value of `material.E` (the XML's) after it was doubled, and the model
/// runs with it. (FMI 2.0 allows no fmi2GetReal in Instantiated: E is read in
/// Initialization Mode.)
#[test]
fn state_restores_parameters() {
    let v = vrs();
    let session = Session::new(c"params");
    let e0 = real_start("material.E");
    let start = session.get_state();
    assert_eq!(session.set_reals(&[v.youngs_modulus], &[2.0 * e0]), OK);
    let status = session.set_state(start);
    assert_eq!(status, OK, "{:?}", session.recorder.errors());
    session.free_state(start);
    // The restored E is the one the model runs with: the same run after initialization as an
    // instance that never saw the change (and not that of the doubled E).
    let initialized = |session: &Session| {
        // SAFETY: a live component.
        unsafe {
            assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
            let e = session.reals(&[v.youngs_modulus])[0];
            session.set_crank(0.0);
            assert_eq!((fmi().exit_initialization_mode)(session.c), OK);
            (e, run(session, 0, 20))
        }
    };
    let fresh = Session::new(c"params fresh");
    let stiff = Session::new(c"params stiff");
    assert_eq!(stiff.set_reals(&[v.youngs_modulus], &[2.0 * e0]), OK);
    let restored = initialized(&session);
    assert_eq!(restored.0, e0);
    assert_eq!(restored, initialized(&fresh));
    let doubled = initialized(&stiff);
    assert_eq!(doubled.0, 2.0 * e0);
    assert_ne!(restored.1, doubled.1);
}

/// A tunable parameter changed after a state was taken is back at its saved value after the
/// state is restored, and the run repeats bit for bit.
#[test]
fn state_restores_tunable_damping() {
    let v = vrs();
    let beta = real_start("damping.beta");
    let session = Session::initialized(c"tunable");
    run(&session, 0, 50);
    let state = session.get_state();
    let reference = run(&session, 50, 20);
    assert_eq!(session.set_state(state), OK);
    assert_eq!(session.set_reals(&[v.beta], &[10.0 * beta]), OK);
    run(&session, 50, 20);
    assert_eq!(session.set_state(state), OK);
    assert_eq!(session.reals(&[v.beta]), [beta]);
    assert_eq!(run(&session, 50, 20), reference);
}

/// fmi2SetRealInputDerivatives of the crank speed in Initialization Mode sets the crank
/// acceleration the initial state is computed with, also after outputs were read.
#[test]
fn initialization_outputs_after_an_input_derivative() {
    let v = vrs();
    let fmi = fmi();
    let accelerating = initial_torque(500.0);
    let session = Session::new(c"init derivative");
    // SAFETY: a live component; arrays of the lengths passed.
    unsafe {
        assert_eq!((fmi.enter_initialization_mode)(session.c), OK);
        session.set_crank(0.0);
        session.reals(&[v.torque]);
        let status = (fmi.set_real_input_derivatives)(session.c, &v.speed, 1, [1].as_ptr(), &500.0);
        assert_eq!(status, OK);
        assert_eq!(session.reals(&[v.acceleration]), [500.0]);
        let during = session.reals(&[v.torque])[0];
        assert_eq!((fmi.exit_initialization_mode)(session.c), OK);
        let after = session.reals(&[v.torque])[0];
        assert_eq!([during, after], [accelerating; 2]);
    }
}

/// An FMU state taken in Initialization Mode and restored there brings back its inputs, and
/// the initial state is computed from them, also after outputs were read.
#[test]
fn initialization_outputs_after_an_fmu_state() {
    let v = vrs();
    let fmi = fmi();
    let steady = initial_torque(0.0);
    let session = Session::new(c"init state");
    // SAFETY: a live component; arrays of the lengths passed.
    unsafe {
        assert_eq!((fmi.enter_initialization_mode)(session.c), OK);
        session.set_crank(0.0);
        let state = session.get_state();
        assert_eq!(session.set_reals(&[v.acceleration], &[500.0]), OK);
        session.reals(&[v.torque]);
        assert_eq!(session.set_state(state), OK);
        session.free_state(state);
        assert_eq!(session.reals(&[v.acceleration]), [0.0]);
        let during = session.reals(&[v.torque])[0];
        assert_eq!((fmi.exit_initialization_mode)(session.c), OK);
        let after = session.reals(&[v.torque])[0];
        assert_eq!([during, after], [steady; 2]);
    }
}
