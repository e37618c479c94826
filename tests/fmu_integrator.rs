//! The FMUs' time integrator parameters (`solver.integrator`,
//! `solver.rho_inf`), through the C ABI of the built library, on the undamped slider-crank
//! (`examples/slider_crank.json` with damping.beta = 0, 8 elements per link, level linear,
//! 150 rad/s, 1080 steps per revolution): under Newmark's average acceleration its stiff
//! modes grow (`ked steady --floquet --beta 0`: largest Floquet multiplier 21.6 per
//! revolution) and the FMU warns at initialization; under generalized-alpha the run stays
//! bounded, equal bit for bit to the engine's with that integrator, and a saved state carries
//! the integrator.
#![cfg(not(all(target_vendor = "apple", target_arch = "aarch64")))]
#![allow(unsafe_code)]

mod common;

use common::{CO_SIMULATION, ERROR, OK, STOP, Session, Status, WARNING, fmi, resources_with};
use ked_fmu::fem::IntegratorKind;
use ked_fmu::fmi2::slave::{ModelDescription, VariableType};
use ked_fmu::fmu::{Drive, export};
use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::{ModelLevel, ModelOptions};

const SPEED: f64 = 150.0;
const STEPS_PER_REVOLUTION: usize = 1080;
const ELEMENTS: i32 = 8;
const RHO_INF: f64 = 0.8;
/// Revolutions of the undamped runs.
const REVOLUTIONS: usize = 14;

fn text() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/slider_crank.json");
    std::fs::read_to_string(path).expect("the example")
}

/// The angle FMU's description (built once: the steps look their variables up in it).
fn description() -> &'static ModelDescription {
    static DESCRIPTION: std::sync::OnceLock<ModelDescription> = std::sync::OnceLock::new();
    DESCRIPTION.get_or_init(|| {
        export::description(
            &Mechanism::from_json(&text()).expect("valid"),
            Drive::Angle,
            "SliderCrank",
        )
    })
}

fn vr(name: &str, variable_type: VariableType) -> u32 {
    common::vr_in(description(), name, variable_type)
}

fn real(name: &str) -> u32 {
    vr(name, VariableType::Real)
}

fn step_size() -> f64 {
    std::f64::consts::TAU / SPEED / STEPS_PER_REVOLUTION as f64
}

/// An instance of the undamped slider-crank, initialized at crank angle 0 and 150 rad/s
/// with `integrator` (solver.integrator) and solver.rho_inf = 0.8; with the status of
/// fmi2ExitInitializationMode and the warnings it logged.
fn session(integrator: i32) -> (Session, Status, Vec<String>) {
    let md = description();
    let (_dir, uri) = resources_with("fmu integrator", &text());
    let (session, messages) =
        Session::try_new(c"fmu integrator", CO_SIMULATION, &md.guid, Some(&uri));
    let session = session.unwrap_or_else(|| panic!("{messages:?}"));
    // SAFETY: a live component.
    let status = unsafe {
        assert_eq!(
            (fmi().setup_experiment)(session.c, 1, 1e-6, 0.0, 1, STOP),
            OK
        );
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
        for (name, value) in [
            ("mesh.elements_per_link", ELEMENTS),
            ("model.level", 0),
            ("solver.integrator", integrator),
        ] {
            assert_eq!(
                session.set_integer(vr(name, VariableType::Integer), value),
                OK
            );
        }
        assert_eq!(
            session.set_reals(
                &[
                    real("damping.beta"),
                    real("solver.rho_inf"),
                    real("crank.speed")
                ],
                &[0.0, RHO_INF, SPEED]
            ),
            OK
        );
        (fmi().exit_initialization_mode)(session.c)
    };
    let warnings = session.recorder.warnings();
    (session, status, warnings)
}

/// Step `k` of the run; the status and the rod's midspan deflection after it [m].
fn step(session: &Session, k: usize) -> (Status, f64) {
    let h = step_size();
    let t = k as f64 * h;
    let crank = [real("crank.angle"), real("crank.speed")];
    assert_eq!(session.set_reals(&crank, &[SPEED * t, SPEED]), OK);
    let status = session.step(t, h);
    (status, session.reals(&[real("rod.midspan.deflection")])[0])
}

/// Largest |deflection| of each revolution [m] until `revolutions` or an error.
fn revolution_peaks(session: &Session, revolutions: usize) -> (Vec<f64>, Option<String>) {
    let mut peaks = Vec::new();
    for r in 0..revolutions {
        let mut peak = 0.0f64;
        for k in r * STEPS_PER_REVOLUTION..(r + 1) * STEPS_PER_REVOLUTION {
            let (status, deflection) = step(session, k);
            if status == ERROR {
                return (peaks, session.recorder.errors().pop());
            }
            // fmi2Warning: the deflection grew beyond the linear model's range.
            assert!(
                status == OK || status == WARNING,
                "{:?}",
                session.recorder.errors()
            );
            peak = peak.max(deflection.abs());
        }
        peaks.push(peak);
    }
    (peaks, None)
}

/// Both FMUs declare them; the angle FMU starts with Newmark (0), the torque FMU with the
/// automatic integrator (2: generalized-alpha for its crank without a rotor).
#[test]
fn the_integrator_parameters_are_declared_for_both_drives() {
    let mechanism = Mechanism::from_json(&text()).expect("valid");
    for (drive, identifier, start) in [
        (Drive::Angle, "SliderCrank", 0),
        (Drive::Torque, "SliderCrankTorque", 2),
    ] {
        let md = export::description(&mechanism, drive, identifier);
        let integrator = md
            .variables
            .iter()
            .find(|v| v.name == "solver.integrator")
            .expect("declared");
        assert_eq!(integrator.variable_type, VariableType::Integer);
        assert_eq!(
            integrator.start,
            Some(ked_fmu::fmi2::slave::Start::Integer(start)),
            "{drive:?}"
        );
        let rho = md
            .variables
            .iter()
            .find(|v| v.name == "solver.rho_inf")
            .expect("declared");
        assert_eq!((rho.min, rho.max), (Some(0.0), Some(1.0)));
    }
}

#[test]
fn bad_integrator_values_are_refused_with_the_value_named() {
    let md = description();
    let (_dir, uri) = resources_with("bad integrator", &text());
    // An fmi2Error leaves the instance in the error state: a fresh one for every value.
    let fresh = || {
        let (fresh, messages) =
            Session::try_new(c"bad integrator", CO_SIMULATION, &md.guid, Some(&uri));
        fresh.unwrap_or_else(|| panic!("{messages:?}"))
    };
    let integrator = vr("solver.integrator", VariableType::Integer);
    for value in [-1, 3, i32::MAX] {
        let session = fresh();
        let status = session.set_integer(integrator, value);
        common::assert_error(
            &session,
            status,
            &format!(
                "solver.integrator = {value} is invalid: must be 0 (Newmark), 1 (generalized-alpha) or 2"
            ),
        );
    }
    let rho = real("solver.rho_inf");
    for value in [-1e-3, 1.001, f64::NAN] {
        let session = fresh();
        assert_eq!(session.set_reals(&[rho], &[value]), ERROR, "{value}");
        let errors = session.recorder.errors();
        assert!(
            errors.iter().any(|e| e.contains("solver.rho_inf")),
            "{value}: {errors:?}"
        );
    }
    // The bounds themselves are accepted.
    let session = fresh();
    assert_eq!(session.set_reals(&[rho], &[0.0]), OK);
    assert_eq!(session.set_reals(&[rho], &[1.0]), OK);
    assert_eq!(session.set_integer(integrator, 1), OK);
}

#[test]
fn an_undamped_model_warns_under_newmark_and_stays_bounded_under_generalized_alpha() {
    let (newmark, status, warnings) = session(0);
    assert_eq!(status, WARNING, "{warnings:?}");
    assert!(
        warnings.iter().any(
            |w| w.contains("the model is undamped (damping alpha = beta = 0)")
                && w.contains("generalized-alpha")
        ),
        "{warnings:?}"
    );
    let (peaks, error) = revolution_peaks(&newmark, REVOLUTIONS);
    eprintln!("Newmark: revolution peaks {peaks:.3?}, ended by {error:?}");
    // The unstable modes start from the quasi-static start's round-off and grow about
    // 21.6-fold per revolution: they show after 10 revolutions (measured: the peaks 4.36 mm
    // for 9 revolutions, then 4.45, 7.9 and 126 mm), and the run diverges (the FMU refuses
    // the step) or has grown by orders of magnitude.
    let grew = peaks.last().expect("a revolution") / peaks[0];
    assert!(
        error.as_deref().is_some_and(|e| e.contains("diverges")) || grew > 1e3,
        "{peaks:?} {error:?}"
    );

    let (alpha, status, warnings) = session(1);
    assert_eq!((status, warnings.len()), (OK, 0), "{warnings:?}");
    let (peaks, error) = revolution_peaks(&alpha, REVOLUTIONS);
    eprintln!("generalized-alpha: revolution peaks {peaks:.3?}");
    assert_eq!(error, None);
    // The start's free vibration, undamped in the resolved modes, beats but does not grow.
    let largest = peaks.iter().copied().fold(0.0, f64::max);
    assert!(largest < 3.0 * peaks[0], "{peaks:?}");
}

#[test]
fn generalized_alpha_in_the_fmu_is_the_engines_and_a_saved_state_carries_it() {
    let (session, status, _) = session(1);
    assert_eq!(status, OK);
    let fmu: Vec<u64> = (0..50).map(|k| step(&session, k).1.to_bits()).collect();

    let mut mechanism = Mechanism::from_json(&text()).expect("valid");
    mechanism.set_elements_per_link(ELEMENTS as usize);
    mechanism.damping.beta = 0.0;
    let options = ModelOptions {
        level: ModelLevel::Linear,
        integrator: IntegratorKind::GeneralizedAlpha {
            spectral_radius: RHO_INF,
        },
        ..Default::default()
    };
    let (mut sim, crank) = common::engine_started_at_speed(mechanism, options, SPEED);
    let h = step_size();
    let engine: Vec<u64> = (0..50)
        .map(|k| {
            let start = CrankMotion {
                angle: SPEED * (k as f64 * h),
                ..crank
            };
            sim.advance(h, start, 1e-4).unwrap();
            sim.core()
                .probe_by_name("rod.midspan")
                .unwrap()
                .deflection
                .to_bits()
        })
        .collect();
    assert_eq!(fmu, engine);

    // A state saved under generalized-alpha, restored into a Newmark instance (after its
    // reset), continues as the generalized-alpha run.
    let state = session.get_state();
    let bytes = session.serialize(state);
    session.free_state(state);
    let reference: Vec<u64> = (50..60).map(|k| step(&session, k).1.to_bits()).collect();
    let (other, _, _) = self::session(0);
    other.restore_serialized(&bytes);
    assert_eq!(
        other.integer(vr("solver.integrator", VariableType::Integer)),
        1
    );
    assert_eq!(other.reals(&[real("solver.rho_inf")]), [RHO_INF]);
    let continued: Vec<u64> = (50..60).map(|k| step(&other, k).1.to_bits()).collect();
    assert_eq!(continued, reference);
}
