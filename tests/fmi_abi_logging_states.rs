//! Two details of the standard through the C ABI of the built `libked_fmu.so` (issue 11,
//! item 8), with the harness of `tests/common/mod.rs`:
//!
//! - `fmi2SetDebugLogging(fmi2True, [logEvents, logStatusError])` after
//!   `fmi2Instantiate(loggingOn = fmi2True)` enables exactly those categories, so the `logAll`
//!   trace stops (FMI 2.0.4, section 2.1.5: "If loggingOn = fmi2True and nCategories > 0,
//!   then only debug messages according to the categories argument shall be output").
//! - FMU states belong to the instance that handed them out: it releases those the importer
//!   did not free in `fmi2FreeInstance`, and refuses, without dereferencing, a pointer it did
//!   not hand out (another instance's, a freed one, a stray address).
//!
//! The logger takes six fixed parameters; see `tests/fmi_abi.rs` for why, and why the file is
//! compiled out on Apple AArch64.
#![cfg(not(all(target_vendor = "apple", target_arch = "aarch64")))]
#![allow(unsafe_code)]

mod common;

use std::ffi::{CStr, c_void};
use std::ptr::null_mut;

use common::{CO_SIMULATION, ERROR, OK, Session, assert_error, fmi, resources};
use ked_fmu::fmu::{Drive, export};
use ked_fmu::mechanism::Mechanism;

/// An instance of the angle-driven benchmark FMU, instantiated with `loggingOn = fmi2True`.
fn session(name: &CStr) -> Session {
    let guid =
        export::description(&Mechanism::four_bar_benchmark(), Drive::Angle, "FourBarKED").guid;
    let (_, uri) = resources();
    let (session, messages) = Session::try_new(name, CO_SIMULATION, &guid, Some(&uri));
    session.unwrap_or_else(|| panic!("instantiation failed: {messages:?}"))
}

fn categories(session: &Session) -> Vec<String> {
    session
        .recorder
        .take()
        .into_iter()
        .map(|m| m.category)
        .collect()
}

#[test]
fn a_category_list_enables_exactly_those_categories() {
    let session = session(c"logging");
    // SAFETY: a live component; category arrays of the length passed.
    unsafe {
        // Everything is on after loggingOn = fmi2True: the call is traced.
        assert_eq!((fmi().setup_experiment)(session.c, 0, 0.0, 0.0, 1, 1.0), OK);
        assert_eq!(categories(&session), ["logAll"]);

        let list = [c"logEvents".as_ptr(), c"logStatusError".as_ptr()];
        assert_eq!(
            (fmi().set_debug_logging)(session.c, 1, 2, list.as_ptr()),
            OK
        );
        session.recorder.take();
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
        assert_eq!(categories(&session), ["logEvents"]);
        // fmi2Error messages still come (logStatusError), with the event of the refused
        // transition; the trace does not.
        assert_eq!((fmi().do_step)(session.c, 0.0, 1e-3, 0), ERROR);
        assert_eq!(categories(&session), ["logStatusError", "logEvents"]);

        // loggingOn = fmi2True without a list: every category again.
        // (Each call is traced with the settings it finds.)
        assert_eq!(
            (fmi().set_debug_logging)(session.c, 1, 0, std::ptr::null()),
            OK
        );
        assert!(categories(&session).is_empty());
        assert_eq!((fmi().reset)(session.c), OK);
        assert_eq!(categories(&session), ["logAll", "logEvents"]);
        // loggingOn = fmi2False with a list: those off, the others unchanged.
        let all = [c"logAll".as_ptr()];
        assert_eq!((fmi().set_debug_logging)(session.c, 0, 1, all.as_ptr()), OK);
        assert_eq!(categories(&session), ["logAll"]);
        assert_eq!((fmi().reset)(session.c), OK);
        assert_eq!(categories(&session), ["logEvents"]);
        // loggingOn = fmi2False without a list: nothing but status messages.
        assert_eq!(
            (fmi().set_debug_logging)(session.c, 0, 0, std::ptr::null()),
            OK
        );
        assert_eq!((fmi().reset)(session.c), OK);
        assert!(categories(&session).is_empty());
    }
}

/// Frees the instance of `session` and returns the messages logged while doing so.
fn free_and_collect(mut session: Session) -> Vec<String> {
    // SAFETY: the component is live and freed exactly once: the session's drop then frees
    // NULL, which does nothing.
    unsafe { (fmi().free_instance)(session.c) };
    session.c = null_mut();
    session
        .recorder
        .take()
        .into_iter()
        .map(|m| m.text)
        .collect()
}

#[test]
fn states_the_importer_did_not_free_are_released_with_the_instance() {
    for name in [c"keeps states a", c"keeps states b"] {
        let session = session(name);
        let first = session.get_state();
        let second = session.get_state();
        assert_ne!(first, second);
        // One freed and taken again: still two live states.
        session.free_state(first);
        let _third = session.get_state();
        let messages = free_and_collect(session);
        assert!(
            messages
                .iter()
                .any(|m| m == "fmi2FreeInstance: releasing 2 FMU states the importer did not free"),
            "{messages:?}"
        );
    }
}

#[test]
fn state_pointers_of_others_are_refused_never_dereferenced() {
    let a = session(c"owner");
    let b = session(c"stranger");
    let of_a = a.get_state();
    let bytes = a.serialize(of_a);
    let mut freed = b.get_state();
    let stale = freed;
    // SAFETY: a live component and a state variable of it.
    assert_eq!(unsafe { (fmi().free_fmu_state)(b.c, &mut freed) }, OK);
    assert!(freed.is_null());
    let mut local = 0u64;
    let stray: *mut c_void = (&mut local as *mut u64).cast();
    for pointer in [of_a, stale, stray] {
        let fragment = format!("FMUstate = {pointer:p} is not an FMU state of this instance");
        let status = b.set_state(pointer);
        assert_error(&b, status, &fragment);
        let mut size = 0;
        let mut slot = pointer;
        // SAFETY: a live component; `pointer` is only passed, the FMU must not dereference it;
        // `bytes` has `bytes.len()` readable bytes.
        unsafe {
            let status = (fmi().serialized_fmu_state_size)(b.c, pointer, &mut size);
            assert_error(&b, status, &fragment);
            let status = (fmi().get_fmu_state)(b.c, &mut slot);
            assert_error(&b, status, &fragment);
            let status =
                (fmi().deserialize_fmu_state)(b.c, bytes.as_ptr().cast(), bytes.len(), &mut slot);
            assert_error(&b, status, &fragment);
            let status = (fmi().free_fmu_state)(b.c, &mut slot);
            assert_error(&b, status, &fragment);
        }
        assert_eq!(slot, pointer, "the importer's variable is left alone");
    }
    assert_eq!(local, 0);
    // The owner still has its state; a NULL state variable is fine to free.
    assert_eq!(a.set_state(of_a), OK);
    a.free_state(of_a);
    let mut none = null_mut();
    // SAFETY: a live component and a NULL state variable.
    assert_eq!(unsafe { (fmi().free_fmu_state)(a.c, &mut none) }, OK);
    assert!(a.recorder.errors().is_empty());
}
