//! A real panic crossing the C boundary (issue 13, item 1): the test FMU
//! `examples/panicking_fmu.rs`, whose model panics in `fmi2DoStep` on request, is loaded as a
//! shared library with libloading and driven through its exported functions.
//!
//! Why an example: nothing test-only may be reachable in `libked_fmu.so`, the FMU `ked export`
//! packs. The example is a cdylib of its own (`[[example]] crate-type = ["cdylib"]` in
//! `Cargo.toml`) that links the crate and exports the generic FMI layer around its own
//! panicking slave with `ked_fmu::export_fmi2!(create, prefix = "KedPanic_")`. The prefix
//! (as `FMI2_FUNCTION_PREFIX` for C FMUs) keeps its symbols apart from the crate's own
//! `fmi2*` exports, which the example library contains as well. The exported functions run
//! exactly the code of `libked_fmu.so` (`ked_fmu::fmi2::ffi`, `catch_unwind` included); only
//! the factory differs. This also guards `panic = "unwind"` of the release profile: with
//! `panic = "abort"` the process would die here.
//!
//! `cargo test` does not build cdylib examples, so `scripts/test-all.sh` runs
//! `cargo build --release --example panicking_fmu` first; without that library (in
//! `<target>/<profile>/examples/`) the test fails and says how to build it. About 5 s of build
//! on 2 cores, well under a second to run.
//!
//! The logger is the one of `tests/common/mod.rs` (six fixed parameters, see
//! `tests/fmi_abi.rs`); compiled out on Apple AArch64 for the same reason.
#![cfg(not(all(target_vendor = "apple", target_arch = "aarch64")))]
#![allow(unsafe_code)]

mod common;

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::PathBuf;
use std::ptr::{null, null_mut};
use std::sync::OnceLock;

use common::{CO_SIMULATION, CallbackFunctions, Component, ERROR, FATAL, OK, Recorder, Status};
use libloading::Library;

/// The GUID of `examples/panicking_fmu.rs`.
const GUID: &CStr = c"{ked-fmu-test-panicking-fmu-0001}";
const PREFIX: &str = "KedPanic_";
const COUNTER: u32 = 0;
const PANIC_AT: u32 = 1;
const H: f64 = 0.1;

/// The functions of the test FMU the test calls.
struct PanickingFmu {
    _library: Library,
    instantiate: unsafe extern "C" fn(
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const CallbackFunctions,
        c_int,
        c_int,
    ) -> Component,
    free_instance: unsafe extern "C" fn(Component),
    setup_experiment: unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> Status,
    enter_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    exit_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    do_step: unsafe extern "C" fn(Component, f64, f64, c_int) -> Status,
    get_integer: unsafe extern "C" fn(Component, *const u32, usize, *mut c_int) -> Status,
    set_integer: unsafe extern "C" fn(Component, *const u32, usize, *const c_int) -> Status,
    reset: unsafe extern "C" fn(Component) -> Status,
    get_fmu_state: unsafe extern "C" fn(Component, *mut *mut c_void) -> Status,
}

/// `<target>/<profile>/examples/libpanicking_fmu.so` beside this test's `deps/` folder.
fn library_path() -> PathBuf {
    let file = format!(
        "{}panicking_fmu{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    let exe = std::env::current_exe().expect("test executable path");
    let profile = exe
        .parent()
        .and_then(|deps| deps.parent())
        .expect("<target>/<profile>");
    let path = profile.join("examples").join(&file);
    assert!(
        path.is_file(),
        "{} not found: build the test FMU first with `cargo build --release --example panicking_fmu` (scripts/test-all.sh does)",
        path.display()
    );
    path
}

fn fmu() -> &'static PanickingFmu {
    static FMU: OnceLock<PanickingFmu> = OnceLock::new();
    FMU.get_or_init(|| {
        let path = library_path();
        // SAFETY: the library is the test FMU built from this crate; loading it runs no
        // initialisers beyond Rust's own.
        let library = unsafe { Library::new(&path) }
            .unwrap_or_else(|e| panic!("cannot load {}: {e}", path.display()));
        macro_rules! symbol {
            ($name:literal) => {{
                let name = format!("{PREFIX}{}", $name);
                // SAFETY: the symbol is the FMI 2.0 function of that name (with the prefix),
                // whose C signature is the field's type; the library is kept alongside.
                unsafe {
                    *library
                        .get(name.as_bytes())
                        .unwrap_or_else(|e| panic!("symbol {name} missing: {e}"))
                }
            }};
        }
        PanickingFmu {
            instantiate: symbol!("fmi2Instantiate"),
            free_instance: symbol!("fmi2FreeInstance"),
            setup_experiment: symbol!("fmi2SetupExperiment"),
            enter_initialization_mode: symbol!("fmi2EnterInitializationMode"),
            exit_initialization_mode: symbol!("fmi2ExitInitializationMode"),
            do_step: symbol!("fmi2DoStep"),
            get_integer: symbol!("fmi2GetInteger"),
            set_integer: symbol!("fmi2SetInteger"),
            reset: symbol!("fmi2Reset"),
            get_fmu_state: symbol!("fmi2GetFMUstate"),
            _library: library,
        }
    })
}

/// One initialized instance of the test FMU (in StepComplete at t = 0), freed on drop.
struct Instance {
    c: Component,
    recorder: Box<Recorder>,
    _callbacks: Box<CallbackFunctions>,
}

impl Instance {
    fn new(name: &str) -> Instance {
        let recorder = Box::<Recorder>::default();
        let callbacks = Box::new(CallbackFunctions {
            logger: Some(common::record),
            allocate_memory: null(),
            free_memory: null(),
            step_finished: null(),
            component_environment: (&*recorder as *const Recorder).cast_mut().cast(),
        });
        let name = CString::new(name).unwrap();
        let f = fmu();
        // SAFETY: valid strings and callbacks that outlive the instance (kept beside it).
        let c = unsafe {
            (f.instantiate)(
                name.as_ptr(),
                CO_SIMULATION,
                GUID.as_ptr(),
                null(),
                &*callbacks,
                0,
                0,
            )
        };
        assert!(!c.is_null(), "{:?}", recorder.take());
        // SAFETY: a live component.
        unsafe {
            assert_eq!((f.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!((f.enter_initialization_mode)(c), OK);
            assert_eq!((f.exit_initialization_mode)(c), OK);
        }
        Instance {
            c,
            recorder,
            _callbacks: callbacks,
        }
    }

    fn step(&self, t: f64) -> Status {
        // SAFETY: a live component.
        unsafe { (fmu().do_step)(self.c, t, H, 0) }
    }

    fn counter(&self) -> (Status, c_int) {
        let mut value = -1;
        // SAFETY: arrays of length 1.
        let status = unsafe { (fmu().get_integer)(self.c, &COUNTER, 1, &mut value) };
        (status, value)
    }

    fn set_panic_at(&self, step: c_int) -> Status {
        // SAFETY: arrays of length 1.
        unsafe { (fmu().set_integer)(self.c, &PANIC_AT, 1, &step) }
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: the component is live and freed exactly once.
        unsafe { (fmu().free_instance)(self.c) };
    }
}

#[test]
fn a_panic_in_the_model_is_fatal_for_its_instance_only() {
    let doomed = Instance::new("doomed");
    let healthy = Instance::new("healthy");
    assert_eq!(doomed.set_panic_at(3), OK);
    for k in 0..2 {
        let t = f64::from(k) * H;
        assert_eq!(doomed.step(t), OK);
        assert_eq!(healthy.step(t), OK);
    }
    // The third step panics inside the slave: fmi2Fatal, and the process goes on.
    assert_eq!(doomed.step(2.0 * H), FATAL);
    let messages = doomed.recorder.take();
    let fatal: Vec<_> = messages.iter().filter(|m| m.status == FATAL).collect();
    assert_eq!(fatal.len(), 1, "{messages:?}");
    assert_eq!(fatal[0].instance, "doomed");
    assert_eq!(fatal[0].category, "logStatusError");
    assert_eq!(
        fatal[0].text,
        "fmi2DoStep: internal error (panic): deliberate panic of the test FMU at step 3 (t = 0.2 s)"
    );

    // Every later call on that instance is refused (Fatal: only fmi2FreeInstance) ...
    assert_eq!(doomed.step(2.0 * H), ERROR);
    assert_eq!(doomed.counter().0, ERROR);
    // SAFETY: a live component; a state variable.
    unsafe {
        assert_eq!((fmu().reset)(doomed.c), ERROR);
        let mut state = null_mut();
        assert_eq!((fmu().get_fmu_state)(doomed.c, &mut state), ERROR);
        assert!(state.is_null());
    }
    let refusals = doomed.recorder.errors();
    assert_eq!(refusals.len(), 4, "{refusals:?}");
    assert!(
        refusals
            .iter()
            .all(|m| m.ends_with(": Illegal call sequence.")),
        "{refusals:?}"
    );

    // ... while the other instance steps on, and a new one works as well.
    for k in 2..10 {
        assert_eq!(healthy.step(f64::from(k) * H), OK);
    }
    assert_eq!(healthy.counter(), (OK, 10));
    assert!(healthy.recorder.errors().is_empty());
    let late = Instance::new("late");
    assert_eq!(late.step(0.0), OK);
    assert_eq!(late.counter(), (OK, 1));
    // The fatal instance is freed on drop (allowed in Fatal).
    drop(doomed);
}
