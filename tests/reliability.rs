//! Regressions of the reliability issues through the C ABI of the built library: inputs and
//! parameters beyond their physical range are refused with the name and the bound, a
//! periodic start at a very slow crank takes bounded work, a solution that grows without
//! bound fails with a message before any output stops being a number, and a torque-driven
//! step that fails says where it was instead of blaming a valid input.
//!
//! Two of the probes of issue 11 are here at a scale set by `KED_PROBE_SCALE`
//! (`common::ProbeScale`; `scripts/probe-long.sh` runs them at `full`): randomly damaged FMU
//! state blobs (500 per FMU, 10,000 with `full`), and a long run of the angle-driven FMU
//! (2,000 steps of 1 ms, 1,000,000 with `full`) whose outputs stay finite and whose energy
//! account closes within its O(h^2) bound.
#![cfg(not(all(target_vendor = "apple", target_arch = "aarch64")))]
#![allow(unsafe_code)]

mod common;

use std::ffi::CStr;

use common::{
    CO_SIMULATION, ERROR, H, OK, ProbeScale, STOP, Session, WARNING, assert_error, fmi, resources,
};
use ked_fmu::fmi2::slave::{ModelDescription, VariableType};
use ked_fmu::fmu::{Drive, export};
use ked_fmu::mechanism::Mechanism;

fn description(drive: Drive) -> ModelDescription {
    export::description(
        &Mechanism::four_bar_benchmark(),
        drive,
        drive.model_identifier(),
    )
}

fn vr(drive: Drive, name: &str) -> u32 {
    common::vr_in(&description(drive), name, VariableType::Real)
}

fn boolean_vr(drive: Drive, name: &str) -> u32 {
    common::vr_in(&description(drive), name, VariableType::Boolean)
}

/// An instance of `drive` in initialization mode (set up with stop time 1 s).
fn initializing(name: &CStr, drive: Drive) -> Session {
    let (_dir, uri) = resources();
    let (session, messages) =
        Session::try_new(name, CO_SIMULATION, &description(drive).guid, Some(&uri));
    let session = session.unwrap_or_else(|| panic!("instantiation failed: {messages:?}"));
    // The limits probed here are the linear level's (the seed's).
    common::set_seed_level(&session, &description(drive));
    // SAFETY: a live component.
    unsafe {
        assert_eq!(
            (fmi().setup_experiment)(session.c, 1, 1e-6, 0.0, 1, STOP),
            OK
        );
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
    }
    session
}

fn exit_initialization(session: &Session) -> i32 {
    // SAFETY: a live component.
    unsafe { (fmi().exit_initialization_mode)(session.c) }
}

/// Every Real output of the angle-driven FMU.
fn outputs(session: &Session) -> Vec<f64> {
    session.reals(&common::real_outputs(&description(Drive::Angle)))
}

#[test]
fn parameters_and_inputs_beyond_their_range_are_refused_with_the_bound() {
    for (name, value, bound) in [
        ("gravity.y", -1e308, "1e4 m/s2"),
        ("gravity.y", 1e200, "1e4 m/s2"),
        ("gravity.x", 1e300, "1e4 m/s2"),
        ("crank.speed", 1e308, "1e4 rad/s"),
        ("material.E", 1e20, "1e16 Pa"),
        ("crank.length", 5e3, "1e3 m"),
    ] {
        let session = initializing(c"ranges", Drive::Angle);
        let status = session.set_reals(&[vr(Drive::Angle, name)], &[value]);
        assert_error(
            &session,
            status,
            &format!("{name} = {value:e} is invalid: its magnitude must be at most {bound}"),
        );
    }
    // At the bound: accepted, and every output of the run stays finite.
    let session = initializing(c"at the bound", Drive::Angle);
    let g = vr(Drive::Angle, "gravity.y");
    assert_eq!(session.set_reals(&[g], &[-1e4]), OK);
    assert_eq!(exit_initialization(&session), OK);
    for k in 0..20 {
        assert_eq!(session.step(k as f64 * 1e-3, 1e-3), OK);
        assert!(outputs(&session).iter().all(|v| v.is_finite()));
    }
    let session = initializing(c"torque ranges", Drive::Torque);
    let status = session.set_reals(&[vr(Drive::Torque, "crank.speed0")], &[2e4]);
    assert_error(
        &session,
        status,
        "crank.speed0 = 2e4 is invalid: its magnitude must be at most 1e4 rad/s",
    );
    // Crank angles beyond 1e7 rad, whose last digits no longer resolve the configuration:
    // the torque drive's start and the angle drive's input (its start value and, after
    // initialization, at a communication point).
    let session = initializing(c"angle0 range", Drive::Torque);
    let status = session.set_reals(&[vr(Drive::Torque, "crank.angle0")], &[-2e9]);
    assert_error(
        &session,
        status,
        "crank.angle0 = -2e9 is invalid: its magnitude must be at most 1e7 rad",
    );
    let session = initializing(c"angle range", Drive::Angle);
    let angle = vr(Drive::Angle, "crank.angle");
    let status = session.set_reals(&[angle], &[6.28e12]);
    assert_error(
        &session,
        status,
        "crank.angle = 6.28e12 is invalid: its magnitude must be at most 1e7 rad",
    );
    // A length within range but so short that the element stiffness overflows: refused at
    // the end of initialization, naming the beam and its length.
    let session = initializing(c"short crank", Drive::Angle);
    assert_eq!(
        session.set_reals(&[vr(Drive::Angle, "crank.length")], &[1e-300]),
        OK
    );
    let status = exit_initialization(&session);
    assert_error(
        &session,
        status,
        "beams[crank].length = 1e-300 is invalid: too short for its section and elements",
    );
    let session = initializing(c"angle range running", Drive::Angle);
    assert_eq!(exit_initialization(&session), OK);
    assert_eq!(session.step(0.0, 1e-3), OK);
    let status = session.set_reals(&[angle], &[2.0 * std::f64::consts::PI * 1e12]);
    assert_error(&session, status, "its magnitude must be at most 1e7 rad");
}

/// At a very slow crank the periodic start's steps per revolution are capped (its work is
/// bounded whatever the period), and its state is the quasi-static one: the crank harmonics
/// lie far below the first natural frequency (42 Hz), so the dynamic part is of relative
/// size (Omega / omega_1)^2 = 1.5e-9; what remains is the time discretization of the
/// harmonics at 4320 steps per revolution, (2 pi k / 4320)^2 / 12 = 4.4e-6 at harmonic 5.
#[test]
fn a_periodic_start_at_a_very_slow_crank_takes_bounded_work_and_is_quasi_static() {
    let speed = 0.0102;
    let start = |steady: bool| {
        let session = initializing(c"slow", Drive::Angle);
        assert_eq!(
            session.set_boolean(boolean_vr(Drive::Angle, "init.steady_state"), steady),
            OK
        );
        assert_eq!(
            session.set_reals(&[vr(Drive::Angle, "crank.speed")], &[speed]),
            OK
        );
        assert_eq!(exit_initialization(&session), OK);
        let messages: Vec<String> = session
            .recorder
            .take()
            .into_iter()
            .map(|m| m.text)
            .collect();
        let stress = session.reals(&[vr(Drive::Angle, "rocker.midspan.stress")])[0];
        (stress, messages)
    };
    let (periodic, messages) = start(true);
    assert!(
        messages
            .iter()
            .any(|m| m
                .contains("periodic steady state at 0.010200 rad/s (4320 steps per revolution")),
        "{messages:?}"
    );
    let (quasi_static, _) = start(false);
    assert!(
        (periodic - quasi_static).abs() <= 2e-5 * quasi_static.abs(),
        "periodic {periodic} Pa, quasi-static {quasi_static} Pa"
    );
}

/// At 2900 rpm the benchmark's periodic state is parametrically unstable (`ked steady
/// --floquet`: |mu| = 1.11) and its kineto-static deflection already a third of a metre: the
/// first step warns that the linear model is no longer meaningful, and the growth ends in an
/// fmi2Error that names the deflection and its bound, while every output read before it is
/// finite.
#[test]
fn a_growing_solution_warns_and_fails_before_its_outputs_overflow() {
    let session = initializing(c"growing", Drive::Angle);
    let speed = 2900.0 * std::f64::consts::PI / 30.0;
    let [angle, speed_vr] = [
        vr(Drive::Angle, "crank.angle"),
        vr(Drive::Angle, "crank.speed"),
    ];
    assert_eq!(session.set_reals(&[speed_vr], &[speed]), OK);
    // The start warns: its deflection is past 10 % of the longest link.
    assert_eq!(exit_initialization(&session), WARNING);
    let messages = session.recorder.take();
    assert!(
        messages.iter().any(|m| m.status == WARNING
            && m.category == "logStatusWarning"
            && m.text
                .starts_with("fmi2ExitInitializationMode: the elastic deflection reaches ")
            && m.text
                .contains("the linear KED model is no longer meaningful")),
        "{messages:?}"
    );
    let h = 1e-4;
    let mut failed = None;
    for k in 0..200_000 {
        let t = k as f64 * h;
        assert_eq!(
            session.set_reals(&[angle, speed_vr], &[speed * t, speed]),
            OK
        );
        let status = session.step(t, h);
        if status != OK {
            failed = Some((k, status));
            break;
        }
        assert!(
            outputs(&session).iter().all(|v| v.is_finite()),
            "step {k}: a non-finite output after fmi2OK"
        );
    }
    let (k, status) = failed.expect("the run at 2900 rpm diverges");
    assert_eq!(status, ERROR, "step {k}");
    // The run warned once (at the start), not at every step.
    assert!(k > 100, "failed at step {k}");

    let errors = session.recorder.errors();
    assert!(
        errors
            .iter()
            .any(|e| e.contains("the solution diverges at t = ")
                && e.contains("the largest elastic deflection")),
        "{errors:?}"
    );

    // Far above (5000 rad/s) the start itself is beyond the model: refused at initialization.
    let session = initializing(c"far too fast", Drive::Angle);
    assert_eq!(session.set_reals(&[speed_vr], &[5000.0]), OK);
    let status = exit_initialization(&session);
    assert_error(
        &session,
        status,
        "the solution diverges at t = 0 s: the largest elastic deflection = ",
    );
}

/// A torque-driven start far above the stable speeds (crank.speed0 = 5000 rad/s, torque 0:
/// a kineto-static deflection of about 90 m) fails with a message that names the state,
/// never one that blames the valid input torque.
#[test]
fn a_failing_torque_driven_start_names_its_state_not_a_valid_input() {
    let session = initializing(c"fast torque", Drive::Torque);
    assert_eq!(
        session.set_reals(&[vr(Drive::Torque, "crank.speed0")], &[5000.0]),
        OK
    );
    let status = exit_initialization(&session);
    let errors = session.recorder.errors();
    assert_eq!(status, ERROR);
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert!(!errors[0].contains("is invalid"), "{errors:?}");
    assert!(
        errors[0].starts_with("fmi2ExitInitializationMode: the solution diverges at t = 0 s"),
        "{errors:?}"
    );
}

/// The message of fmi2ExitInitializationMode that names the initial state (`logEvents`), and
/// the texts of the warnings, from the messages `messages`.
fn initial_state_and_warnings(messages: Vec<common::Message>) -> (String, Vec<String>) {
    let initial = messages
        .iter()
        .find(|m| m.category == "logEvents" && m.text.starts_with("initial state:"))
        .map(|m| m.text.clone())
        .unwrap_or_else(|| panic!("no initial state in {messages:?}"));
    let warnings = messages
        .into_iter()
        .filter(|m| m.status == WARNING)
        .map(|m| m.text)
        .collect();
    (initial, warnings)
}

/// A periodic start on a parametrically unstable periodic state (2900 rpm: `ked steady
/// --floquet` gives |mu| = 1.1111 at 1080 steps per revolution, 1.1127 at the FMU's 207 steps of
/// solver.max_step) warns with the multiplier; the stable one at 600 rpm starts with
/// fmi2OK and no warning. The start's message names the verdict and the multiplier either way.
#[test]
fn a_periodic_start_warns_of_a_parametric_instability() {
    let start = |rpm: f64| {
        let session = initializing(c"floquet", Drive::Angle);
        assert_eq!(
            session.set_boolean(boolean_vr(Drive::Angle, "init.steady_state"), true),
            OK
        );
        let speed = rpm * std::f64::consts::PI / 30.0;
        assert_eq!(
            session.set_reals(&[vr(Drive::Angle, "crank.speed")], &[speed]),
            OK
        );
        let status = exit_initialization(&session);
        let (initial, warnings) = initial_state_and_warnings(session.recorder.take());
        (status, initial, warnings)
    };
    let (status, initial, warnings) = start(600.0);
    assert_eq!((status, warnings.len()), (OK, 0), "{warnings:?}");
    let modulus: f64 = initial
        .split_once("largest Floquet multiplier |mu| = ")
        .and_then(|(_, rest)| rest.strip_suffix(": stable"))
        .unwrap_or_else(|| panic!("{initial}"))
        .parse()
        .unwrap();
    assert!(modulus > 0.0 && modulus < 1.0, "{initial}");
    let (status, initial, warnings) = start(2900.0);
    assert!(
        initial.ends_with(": parametrically unstable") && initial.contains("|mu| = 1.11"),
        "{initial}"
    );
    assert_eq!(status, WARNING);
    assert!(
        warnings.iter().any(|w| w
            .starts_with("fmi2ExitInitializationMode: the periodic steady state at 303.687")
            && w.contains(
                "rad/s is parametrically unstable: its largest Floquet multiplier has |mu| = 1.11"
            )),
        "{warnings:?}"
    );
}

/// With `init.stability_check = false` the periodic start skips the Floquet estimate: at the
/// unstable 2900 rpm no instability warning (the other warnings stay; the start's message says
/// it was skipped), and the same state as the checked start (the estimate only reads it), in
/// both drives.
#[test]
fn a_periodic_start_without_the_stability_check_starts_the_same_state_silently() {
    let speed = 2900.0 * std::f64::consts::PI / 30.0;
    for drive in Drive::ALL {
        let start = |check: bool| {
            let session = initializing(c"no check", drive);
            for (name, value) in [("init.steady_state", true), ("init.stability_check", check)] {
                assert_eq!(session.set_boolean(boolean_vr(drive, name), value), OK);
            }
            let speed_name = match drive {
                Drive::Angle => "crank.speed",
                Drive::Torque => "crank.speed0",
            };
            assert_eq!(session.set_reals(&[vr(drive, speed_name)], &[speed]), OK);
            let status = exit_initialization(&session);
            let (initial, warnings) = initial_state_and_warnings(session.recorder.take());
            let vrs = common::real_outputs(&description(drive));
            let values: Vec<u64> = session.reals(&vrs).iter().map(|v| v.to_bits()).collect();
            (status, warnings, values, initial)
        };
        let (status, checked_warnings, checked, initial) = start(true);
        assert_eq!(status, WARNING, "{drive:?}");
        assert!(
            initial.ends_with(": parametrically unstable"),
            "{drive:?}: {initial}"
        );
        let floquet = |w: &String| w.contains("parametrically unstable");
        assert!(
            checked_warnings.iter().any(floquet),
            "{drive:?}: {checked_warnings:?}"
        );
        // The others (the deflection of this state passes 10 % of the longest link) stay.
        let (_, warnings, unchecked, initial) = start(false);
        assert!(
            initial.ends_with("; stability not estimated (skipped)"),
            "{drive:?}: {initial}"
        );
        let others: Vec<String> = checked_warnings
            .into_iter()
            .filter(|w| !floquet(w))
            .collect();
        assert_eq!(warnings, others, "{drive:?}");
        assert_eq!(unchecked, checked, "{drive:?}");
    }
}

/// A periodic start tells its progress while it runs: a `logEvents` message every 10
/// revolutions marched (the periodic solve's and the Floquet estimate's together), logged
/// during the call, before the messages of the finished start (which the instance logs once
/// the slave returns); during the `fmi2GetReal` that builds the start when outputs are read in
/// initialization mode (and then not again at fmi2ExitInitializationMode, which takes that
/// start); none with `logEvents` switched off. Both drives (the torque drive's start is the
/// angle-driven model's periodic state).
#[test]
fn a_periodic_start_reports_its_progress_while_it_runs() {
    /// The progress messages among `texts`: (index, revolutions, seconds).
    fn progress_of(texts: &[&str]) -> Vec<(usize, usize, f64)> {
        texts
            .iter()
            .enumerate()
            .filter_map(|(i, t)| {
                let (count, rest) = t
                    .strip_prefix("periodic start: ")?
                    .split_once(" revolutions marched (")?;
                let seconds = rest.strip_suffix(" s)")?.parse().ok()?;
                Some((i, count.parse().ok()?, seconds))
            })
            .collect()
    }
    fn events(messages: &[common::Message]) -> Vec<&str> {
        messages
            .iter()
            .filter(|m| m.category == "logEvents")
            .map(|m| m.text.as_str())
            .collect()
    }
    for drive in Drive::ALL {
        let initializing_steady = |events: bool| {
            let session = initializing(c"progress", drive);
            assert_eq!(
                session.set_boolean(boolean_vr(drive, "init.steady_state"), true),
                OK
            );
            let speed_name = match drive {
                Drive::Angle => "crank.speed",
                Drive::Torque => "crank.speed0",
            };
            assert_eq!(session.set_reals(&[vr(drive, speed_name)], &[OMEGA]), OK);
            if !events {
                let categories = [c"logEvents".as_ptr()];
                // SAFETY: a live component and one valid category name.
                let status =
                    unsafe { (fmi().set_debug_logging)(session.c, 0, 1, categories.as_ptr()) };
                assert_eq!(status, OK);
            }
            session.recorder.take();
            session
        };
        let session = initializing_steady(true);
        assert_eq!(exit_initialization(&session), OK, "{drive:?}");
        let messages = session.recorder.take();
        let texts = events(&messages);
        let progress = progress_of(&texts);
        assert!(!progress.is_empty(), "{drive:?}: {texts:?}");
        for (k, &(_, count, seconds)) in progress.iter().enumerate() {
            assert_eq!(count, 10 * (k + 1), "{drive:?}: {texts:?}");
            assert!(seconds.is_finite() && seconds >= 0.0, "{texts:?}");
        }
        assert!(
            progress.windows(2).all(|w| w[0].2 <= w[1].2),
            "{drive:?}: {texts:?}"
        );
        let built = texts
            .iter()
            .position(|t| t.starts_with("model built: "))
            .unwrap_or_else(|| panic!("{drive:?}: {texts:?}"));
        assert!(
            progress.iter().all(|&(i, _, _)| i < built),
            "{drive:?}: progress after the start's messages: {texts:?}"
        );
        // Outputs read in initialization mode: the start is built, and told, there.
        let session = initializing_steady(true);
        let stress = vr(drive, "rocker.midspan.stress");
        assert!(session.reals(&[stress])[0] != 0.0, "{drive:?}");
        let read = session.recorder.take();
        assert_eq!(
            progress_of(&events(&read)).len(),
            progress.len(),
            "{read:?}"
        );
        assert_eq!(exit_initialization(&session), OK, "{drive:?}");
        let exit = session.recorder.take();
        assert!(progress_of(&events(&exit)).is_empty(), "{exit:?}");
        let session = initializing_steady(false);
        assert_eq!(exit_initialization(&session), OK, "{drive:?}");
        let quiet = session.recorder.take();
        assert!(
            quiet
                .iter()
                .all(|m| !m.text.contains("revolutions marched")),
            "{drive:?}: {quiet:?}"
        );
    }
}

/// A master that sets crank.angle to the angle at the END of each step (one step ahead; the FMU
/// takes the inputs as the values at the step's start) gets one fmi2Warning naming the mistake
/// and the fix at the run's first step (after it the crank itself runs a step ahead: no later
/// step can tell); replayed after restoring the initial state, that step is not warned again.
/// Masters that set the values at the communication point step with fmi2OK throughout: at a
/// constant speed, and an oscillating crank that leaves crank.acceleration at 0 (its angle
/// then lags the true one by about alpha h^2 / 2, which near a speed reversal compares with
/// speed x step: checked at the first step only, no false warning).
#[test]
fn a_crank_angle_set_one_step_ahead_is_warned_at_the_first_step() {
    let h = 1e-3;
    let crank = [
        vr(Drive::Angle, "crank.angle"),
        vr(Drive::Angle, "crank.speed"),
    ];
    let started = |steady: bool| {
        let session = initializing(c"ahead", Drive::Angle);
        if steady {
            assert_eq!(
                session.set_boolean(boolean_vr(Drive::Angle, "init.steady_state"), true),
                OK
            );
            assert_eq!(session.set_reals(&crank[1..], &[OMEGA]), OK);
        }
        assert_eq!(exit_initialization(&session), OK);
        session.recorder.take();
        session
    };
    let run = |session: &Session, motion: &dyn Fn(f64) -> [f64; 2], steps: usize| -> Vec<i32> {
        (0..steps)
            .map(|k| {
                let t = k as f64 * h;
                assert_eq!(session.set_reals(&crank, &motion(t)), OK);
                session.step(t, h)
            })
            .collect()
    };
    // One step ahead at a constant speed.
    let session = started(true);
    let initial = session.get_state();
    let statuses = run(&session, &|t| [OMEGA * (t + h), OMEGA], 5);
    let warnings = session.recorder.warnings();
    assert_eq!(statuses, [WARNING, OK, OK, OK, OK], "{warnings:?}");
    assert!(
        warnings.len() == 1
            && warnings[0].contains("is about the crank's angle at the step's end")
            && warnings[0].contains(
                "set crank.angle, crank.speed and crank.acceleration to their values at t"
            ),
        "{warnings:?}"
    );
    assert_eq!(session.set_state(initial), OK);
    session.free_state(initial);
    assert_eq!(session.set_reals(&crank, &[OMEGA * h, OMEGA]), OK);
    assert_eq!(
        session.step(0.0, h),
        OK,
        "{:?}",
        session.recorder.warnings()
    );
    // The values at the communication point.
    let session = started(true);
    assert_eq!(run(&session, &|t| [OMEGA * t, OMEGA], 5), [OK; 5]);
    // An oscillating crank (1 rad, 5 Hz) without its acceleration, phased so that at step 101
    // the master's angle is the crank's plus exactly twice its turn, ahead = turn: the
    // signature of a master one step ahead, which only the first step is checked for.
    let session = started(false);
    let w = 10.0 * std::f64::consts::PI;
    let residual = |p: f64| (p + w * h).sin() - p.sin() - 2.0 * w * h * p.cos();
    let mut phase = std::f64::consts::FRAC_PI_2;
    for _ in 0..50 {
        let slope = (residual(phase + 1e-7) - residual(phase - 1e-7)) / 2e-7;
        phase -= residual(phase) / slope;
    }
    assert!(residual(phase).abs() < 1e-12);
    let shift = phase - w * 100.0 * h;
    let motion = |t: f64| [(w * t + shift).sin(), w * (w * t + shift).cos()];
    let statuses = run(&session, &motion, 150);
    assert!(
        statuses.iter().all(|&s| s == OK),
        "{:?}",
        session.recorder.warnings()
    );
}

/// Every declared `max` (and `min`) of a Real parameter or input in the model description is
/// the bound the FMU enforces: the bound itself is accepted, 0.1 % beyond it refused with the
/// variable named, for both FMUs.
#[test]
fn declared_ranges_are_the_enforced_ones() {
    for drive in Drive::ALL {
        let md = description(drive);
        let mut checked = 0;
        for variable in md.variables.iter().filter(|v| {
            v.variable_type == VariableType::Real && (v.min.is_some() || v.max.is_some())
        }) {
            let sides = [(variable.min, -1.0), (variable.max, 1.0)];
            for (bound, outward) in sides.into_iter().filter_map(|(b, o)| Some((b?, o))) {
                if bound == 0.0 {
                    continue;
                }
                let beyond = bound + outward * 1e-3 * bound.abs();
                for (value, accepted) in [(bound, true), (beyond, false)] {
                    let session = initializing(c"range", drive);
                    let status = session.set_reals(&[variable.value_reference], &[value]);
                    if accepted {
                        assert_eq!(status, OK, "{} = {value}", variable.name);
                    } else {
                        assert_error(
                            &session,
                            status,
                            &format!("{} = {value:e} is invalid", variable.name),
                        );
                    }
                }
                checked += 1;
            }
        }
        assert!(checked >= 15, "{drive:?}: {checked} bounds");
    }
}

/// With no rotor inertia (`drive.inertia` = 0, the default) the torque-driven FMU released
/// from the periodic steady state at 600 rpm under crank.torque = 0 steps on (its first step
/// failed with "did not converge"), and the crank keeps turning forward.
#[test]
fn a_torque_driven_crank_with_no_rotor_inertia_steps_on() {
    let session = initializing(c"no rotor", Drive::Torque);
    let speed = vr(Drive::Torque, "crank.speed0");
    assert_eq!(session.set_reals(&[speed], &[62.83]), OK);
    assert_eq!(
        session.set_boolean(boolean_vr(Drive::Torque, "init.steady_state"), true),
        OK
    );
    assert_eq!(exit_initialization(&session), OK);
    let angle = vr(Drive::Torque, "crank.angle");
    for k in 0..50 {
        assert_eq!(session.step(k as f64 * 1e-3, 1e-3), OK, "step {k}");
    }
    assert!(session.recorder.errors().is_empty());
    let theta = session.reals(&[angle])[0];
    assert!(theta.is_finite() && theta > 1.0, "crank angle {theta} rad");
}

/// 600 rpm [rad/s].
const OMEGA: f64 = 600.0 * std::f64::consts::PI / 30.0;

/// The value references of the crank inputs of the angle-driven FMU.
fn crank_inputs() -> [u32; 3] {
    static VRS: std::sync::OnceLock<[u32; 3]> = std::sync::OnceLock::new();
    *VRS.get_or_init(|| {
        ["crank.angle", "crank.speed", "crank.acceleration"].map(|n| vr(Drive::Angle, n))
    })
}

/// The crank inputs of a constant 600 rpm from angle 0 at time `t` (angle-driven FMU).
fn crank_at(session: &Session, t: f64) {
    assert_eq!(
        session.set_reals(&crank_inputs(), &[OMEGA * t, OMEGA, 0.0]),
        OK
    );
}

/// Damaged FMU states (issue 11: 20,000 mutated blobs with `KED_PROBE_SCALE=full`, 10,000 per
/// FMU): random flips, random and extreme-number bytes, swapped words, cuts and extensions,
/// with and without a rewritten checksum, of a state saved after 20 steps of each FMU
/// (`common::fuzz_random_blobs` says what each answer must be). Every kind of answer occurs.
#[test]
fn randomly_damaged_state_blobs_are_refused_or_restored_with_finite_outputs() {
    let count = ProbeScale::from_env().pick(500, 10_000);
    for drive in Drive::ALL {
        let session = initializing(c"blobs", drive);
        let before_step = |s: &Session| {
            if drive == Drive::Angle {
                crank_at(s, s.time());
            }
        };
        if drive == Drive::Torque {
            let [torque, speed0] = ["crank.torque", "crank.speed0"].map(|n| vr(drive, n));
            assert_eq!(session.set_reals(&[torque, speed0], &[5.0, OMEGA]), OK);
        } else {
            crank_at(&session, 0.0);
        }
        assert_eq!(exit_initialization(&session), OK);
        for k in 0..20 {
            before_step(&session);
            assert_eq!(session.step(k as f64 * H, H), OK);
        }
        let state = session.get_state();
        let good = session.serialize(state);
        let description = description(drive);
        let seed = 0x6b65_645f_626c_6f62 ^ drive as u64;
        let tally = common::fuzz_random_blobs(
            &session,
            &description,
            &good,
            state,
            &before_step,
            seed,
            count,
        );
        println!(
            "{drive:?}: {count} damaged blobs of {} bytes: {tally:?}",
            good.len()
        );
        assert_eq!(
            tally.refused_bytes + tally.refused_state + tally.restored,
            count
        );
        assert!(
            tally.refused_bytes > 0
                && tally.refused_state > 0
                && tally.restored > 0
                && tally.stepped > 0,
            "{drive:?}: {tally:?}"
        );
        session.free_state(state);
    }
}

/// The energy figures of a run of `steps` steps of 1 ms of the angle-driven benchmark FMU at
/// 600 rpm from its periodic steady state with `solver.max_step` = `max_step` [s], the crank
/// inputs set before each step: every step must be fmi2OK and every output finite after it.
struct LongRun {
    /// Work of the driving torque at the end [J].
    driver_work: f64,
    /// Work done against the damping at the end [J].
    damping_work: f64,
    /// Driver work less the change of kinetic and strain energy and the damping work, at the
    /// end [J].
    miss: f64,
    /// The largest |miss| over the run [J].
    largest_miss: f64,
    /// Wall-clock time of the steps [s].
    seconds: f64,
}

fn long_run(steps: usize, max_step: f64) -> LongRun {
    let md = description(Drive::Angle);
    let session = initializing(c"long run", Drive::Angle);
    // No stop time: the run may be as long as it likes.
    // SAFETY: a live component in InitializationMode; fmi2Reset takes it back to Instantiated.
    unsafe {
        assert_eq!((fmi().reset)(session.c), OK);
        assert_eq!((fmi().setup_experiment)(session.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
    }
    // fmi2Reset brought the start values back: the seed's level again.
    common::set_seed_level(&session, &md);
    assert_eq!(
        session.set_boolean(boolean_vr(Drive::Angle, "init.steady_state"), true),
        OK
    );
    assert_eq!(
        session.set_reals(&[vr(Drive::Angle, "solver.max_step")], &[max_step]),
        OK
    );
    crank_at(&session, 0.0);
    assert_eq!(exit_initialization(&session), OK);
    let outputs = common::real_outputs(&md);
    let energy = [
        "energy.kinetic",
        "energy.strain",
        "energy.driver_work",
        "energy.damping_work",
    ]
    .map(|n| {
        let value_reference = vr(Drive::Angle, n);
        outputs.iter().position(|&o| o == value_reference).unwrap()
    });
    let start = session.reals(&outputs);
    let miss = |values: &[f64]| {
        let [kinetic, strain, driver, damping] = energy.map(|i| values[i]);
        driver - (kinetic - start[energy[0]] + strain - start[energy[1]] + damping)
    };
    let mut largest_miss = 0.0f64;
    let mut values = start.clone();
    let clock = std::time::Instant::now();
    for k in 0..steps {
        let t = k as f64 * H;
        crank_at(&session, t);
        let status = session.step(t, H);
        assert_eq!(status, OK, "step {k}: {:?}", session.recorder.errors());
        values = session.reals(&outputs);
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            panic!("step {k}: output vr {} = {}", outputs[i], values[i]);
        }
        largest_miss = largest_miss.max(miss(&values).abs());
    }
    LongRun {
        driver_work: values[energy[2]],
        damping_work: values[energy[3]],
        miss: miss(&values),
        largest_miss,
        seconds: clock.elapsed().as_secs_f64(),
    }
}

/// A long run of the angle-driven benchmark FMU (issue 11: 1,000,000 steps of 1 ms, 10,000
/// revolutions, with `KED_PROBE_SCALE=full`; 2,000 otherwise) keeps every output finite, and
/// its energy account (driver work = change of kinetic and strain energy + damping work;
/// gravity is off) closes within its O(h^2) bound (src/sim/ledger.rs): in the periodic steady
/// state the books drift by a fixed part of the damping work per revolution (measured 5.9e-4
/// at solver.max_step 1e-4 s: -0.044 J of 75.36 J; the trapezoidal booking of the damping
/// against the scheme's midpoint work), held below 1e-3 of the damping work plus 0.15 J (the
/// miss within a revolution, tests/python/test_energy.py). At half the sub-step the drift
/// falls fourfold (O(h^2)).
#[test]
fn a_long_run_keeps_finite_outputs_and_closes_its_energy_account() {
    let steps: usize = ProbeScale::from_env().pick(2_000, 1_000_000);
    let run = long_run(steps, 1e-4);
    let revolutions = steps as f64 * H * OMEGA / std::f64::consts::TAU;
    let bound = 0.15 + 1e-3 * run.damping_work;
    println!(
        "{steps} steps of 1 ms ({revolutions:.0} revolutions) in {:.1} s: driver work {:.6e} J, \
         damping work {:.6e} J, energy miss at the end {:.4e} J ({:.2e} of the driver \
         work), largest {:.4e} J (bound {bound:.4e} J)",
        run.seconds,
        run.driver_work,
        run.damping_work,
        run.miss,
        run.miss / run.driver_work,
        run.largest_miss,
    );
    assert!(
        run.driver_work > 0.0,
        "the driver works against the damping: {} J",
        run.driver_work
    );
    assert!(
        run.largest_miss <= bound,
        "energy miss {} J > {bound} J",
        run.largest_miss
    );
    // O(h^2): 10 revolutions at max_step 1e-4 s and 5e-5 s.
    let [coarse, fine] = [1e-4, 5e-5].map(|max_step| long_run(1_000, max_step).miss);
    let ratio = coarse / fine;
    println!(
        "energy miss over 10 revolutions: {coarse:.4e} J at max_step 1e-4 s, {fine:.4e} J at 5e-5 s (ratio {ratio:.2})"
    );
    assert!(
        (3.5..4.5).contains(&ratio),
        "ratio {ratio}: {coarse} J, {fine} J"
    );
}
