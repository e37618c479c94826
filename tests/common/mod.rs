//! The C-ABI harness shared by `tests/fmi_abi.rs`, `tests/fmi_abi_torque.rs` and
//! `benches/fmi.rs`: the built shared library `libked_fmu.so` is loaded with libloading and
//! every FMI 2.0 Co-Simulation symbol is called with the C types declared here (independently
//! of the crate's own definitions). Also here: locating the library, scratch and resources
//! folders, the recording logger, the `Session` helper and small assertions. What depends on
//! the model variant (model description, value references, runs, how a session is
//! initialized) stays in each test file, which adds its own `impl Session` block.
//!
//! See `tests/fmi_abi.rs` for why the logger takes six fixed parameters.
#![allow(dead_code)] // Each including crate uses a different part of the harness.

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::{Path, PathBuf};
use std::ptr::{null, null_mut};
use std::sync::{Mutex, OnceLock};

use ked_fmu::fmi2::slave::{ModelDescription, Start, VariableType};
use ked_fmu::mechanism::Mechanism;
use libloading::Library;

/// The library built by this crate (`lib<name>.so` / `<name>.dll` / `lib<name>.dylib`).
pub const LIBRARY_NAME: &str = "ked_fmu";

/// Communication step [s].
pub const H: f64 = 1e-3;
/// Stop time given to fmi2SetupExperiment [s].
pub const STOP: f64 = 1.0;

pub type Component = *mut c_void;
pub type Status = c_int;
pub type Logger = unsafe extern "C" fn(
    environment: *mut c_void,
    instance_name: *const c_char,
    status: Status,
    category: *const c_char,
    format: *const c_char,
    message: *const c_char,
);

pub const OK: Status = 0;
pub const WARNING: Status = 1;
pub const DISCARD: Status = 2;
pub const ERROR: Status = 3;
pub const FATAL: Status = 4;
pub const MODEL_EXCHANGE: c_int = 0;
pub const CO_SIMULATION: c_int = 1;
pub const LAST_SUCCESSFUL_TIME: c_int = 2;
pub const TERMINATED: c_int = 3;
pub const DO_STEP_STATUS: c_int = 0;
pub const PENDING_STATUS: c_int = 1;

#[repr(C)]
pub struct CallbackFunctions {
    pub logger: Option<Logger>,
    pub allocate_memory: *const c_void,
    pub free_memory: *const c_void,
    pub step_finished: *const c_void,
    pub component_environment: *mut c_void,
}

macro_rules! fmi_functions {
    ($($field:ident: $name:literal => $type:ty,)*) => {
        /// The 34 FMI 2.0 common and Co-Simulation functions of the library.
        pub struct Fmi {
            _library: Library,
            $(pub $field: $type,)*
        }

        pub const SYMBOLS: &[&str] = &[$($name),*];

        impl Fmi {
            pub fn load(path: &Path) -> Fmi {
                // SAFETY: the library is this crate's cdylib; loading runs no initialisers
                // beyond Rust's own.
                let library = unsafe { Library::new(path) }
                    .unwrap_or_else(|e| panic!("cannot load {}: {e}", path.display()));
                $(
                    // SAFETY: the symbol is an FMI 2.0 function with the C signature `$type`
                    // (FMI 2.0 fmi2FunctionTypes.h); the library outlives the pointer (it is
                    // kept in the same struct).
                    let $field: $type = unsafe {
                        *library
                            .get::<$type>($name)
                            .unwrap_or_else(|e| panic!("symbol {} missing: {e}", $name))
                    };
                )*
                Fmi { _library: library, $($field,)* }
            }
        }
    };
}

fmi_functions! {
    get_types_platform: "fmi2GetTypesPlatform" => unsafe extern "C" fn() -> *const c_char,
    get_version: "fmi2GetVersion" => unsafe extern "C" fn() -> *const c_char,
    set_debug_logging: "fmi2SetDebugLogging"
        => unsafe extern "C" fn(Component, c_int, usize, *const *const c_char) -> Status,
    instantiate: "fmi2Instantiate" => unsafe extern "C" fn(
        *const c_char, c_int, *const c_char, *const c_char, *const CallbackFunctions, c_int, c_int,
    ) -> Component,
    free_instance: "fmi2FreeInstance" => unsafe extern "C" fn(Component),
    setup_experiment: "fmi2SetupExperiment"
        => unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> Status,
    enter_initialization_mode: "fmi2EnterInitializationMode"
        => unsafe extern "C" fn(Component) -> Status,
    exit_initialization_mode: "fmi2ExitInitializationMode"
        => unsafe extern "C" fn(Component) -> Status,
    terminate: "fmi2Terminate" => unsafe extern "C" fn(Component) -> Status,
    reset: "fmi2Reset" => unsafe extern "C" fn(Component) -> Status,
    get_real: "fmi2GetReal" => unsafe extern "C" fn(Component, *const u32, usize, *mut f64) -> Status,
    get_integer: "fmi2GetInteger"
        => unsafe extern "C" fn(Component, *const u32, usize, *mut c_int) -> Status,
    get_boolean: "fmi2GetBoolean"
        => unsafe extern "C" fn(Component, *const u32, usize, *mut c_int) -> Status,
    get_string: "fmi2GetString"
        => unsafe extern "C" fn(Component, *const u32, usize, *mut *const c_char) -> Status,
    set_real: "fmi2SetReal" => unsafe extern "C" fn(Component, *const u32, usize, *const f64) -> Status,
    set_integer: "fmi2SetInteger"
        => unsafe extern "C" fn(Component, *const u32, usize, *const c_int) -> Status,
    set_boolean: "fmi2SetBoolean"
        => unsafe extern "C" fn(Component, *const u32, usize, *const c_int) -> Status,
    set_string: "fmi2SetString"
        => unsafe extern "C" fn(Component, *const u32, usize, *const *const c_char) -> Status,
    get_fmu_state: "fmi2GetFMUstate" => unsafe extern "C" fn(Component, *mut *mut c_void) -> Status,
    set_fmu_state: "fmi2SetFMUstate" => unsafe extern "C" fn(Component, *mut c_void) -> Status,
    free_fmu_state: "fmi2FreeFMUstate" => unsafe extern "C" fn(Component, *mut *mut c_void) -> Status,
    serialized_fmu_state_size: "fmi2SerializedFMUstateSize"
        => unsafe extern "C" fn(Component, *mut c_void, *mut usize) -> Status,
    serialize_fmu_state: "fmi2SerializeFMUstate"
        => unsafe extern "C" fn(Component, *mut c_void, *mut c_char, usize) -> Status,
    deserialize_fmu_state: "fmi2DeSerializeFMUstate"
        => unsafe extern "C" fn(Component, *const c_char, usize, *mut *mut c_void) -> Status,
    get_directional_derivative: "fmi2GetDirectionalDerivative" => unsafe extern "C" fn(
        Component, *const u32, usize, *const u32, usize, *const f64, *mut f64,
    ) -> Status,
    set_real_input_derivatives: "fmi2SetRealInputDerivatives"
        => unsafe extern "C" fn(Component, *const u32, usize, *const c_int, *const f64) -> Status,
    get_real_output_derivatives: "fmi2GetRealOutputDerivatives"
        => unsafe extern "C" fn(Component, *const u32, usize, *const c_int, *mut f64) -> Status,
    do_step: "fmi2DoStep" => unsafe extern "C" fn(Component, f64, f64, c_int) -> Status,
    cancel_step: "fmi2CancelStep" => unsafe extern "C" fn(Component) -> Status,
    get_status: "fmi2GetStatus" => unsafe extern "C" fn(Component, c_int, *mut c_int) -> Status,
    get_real_status: "fmi2GetRealStatus" => unsafe extern "C" fn(Component, c_int, *mut f64) -> Status,
    get_integer_status: "fmi2GetIntegerStatus"
        => unsafe extern "C" fn(Component, c_int, *mut c_int) -> Status,
    get_boolean_status: "fmi2GetBooleanStatus"
        => unsafe extern "C" fn(Component, c_int, *mut c_int) -> Status,
    get_string_status: "fmi2GetStringStatus"
        => unsafe extern "C" fn(Component, c_int, *mut *const c_char) -> Status,
}

/// The cdylib built with this test executable (`<target>/<profile>/deps/fmi_abi-<hash>`):
/// `cargo test` leaves it in `deps/` beside the executable (the copy in `<target>/<profile>/`
/// is only refreshed by `cargo build` and may be stale, so it comes second); `Err` with the
/// message to panic with when it is in neither. There is no fallback to another target
/// directory: a stale library must not pass the tests.
pub fn find_library() -> Result<PathBuf, String> {
    let file = format!(
        "{}{LIBRARY_NAME}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    let exe = std::env::current_exe().expect("test executable path");
    let deps = exe.parent().expect("the executable's folder");
    [Some(deps), deps.parent()]
        .into_iter()
        .flatten()
        .map(|dir| dir.join(&file))
        .find(|path| path.is_file())
        .ok_or_else(|| format!("{file} not found beside {}", exe.display()))
}

/// [`find_library`], panicking when the library is not found.
pub fn library_path() -> PathBuf {
    find_library().unwrap_or_else(|e| panic!("{e}"))
}

/// The library of [`library_path`], loaded once per process.
pub fn fmi() -> &'static Fmi {
    static FMI: OnceLock<Fmi> = OnceLock::new();
    FMI.get_or_init(|| Fmi::load(&library_path()))
}

// ---------------------------------------------------------------------------------------------
// Fixtures from the crate's Rust API.

/// The value reference of the variable `name` of type `variable_type` in `description`.
pub fn vr_in(description: &ModelDescription, name: &str, variable_type: VariableType) -> u32 {
    let variable = description
        .variables
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name} in the model description"));
    assert_eq!(variable.variable_type, variable_type, "type of {name}");
    variable.value_reference
}

/// Sets `model.level` to 0 (linear), the seed's level (the FMUs' default is stiffened: README,
/// "Defaults"), for the tests whose figures are the linear model's (its energy account closes,
/// its stability limits).
pub fn set_seed_level(session: &Session, description: &ModelDescription) {
    let vr = vr_in(description, "model.level", VariableType::Integer);
    assert_eq!(session.set_integer(vr, 0), OK, "model.level = 0");
}

/// The Real start value of the variable `name` in `description`.
pub fn real_start_in(description: &ModelDescription, name: &str) -> f64 {
    let variable = description
        .variables
        .iter()
        .find(|v| v.name == name)
        .unwrap();
    match variable.start {
        Some(Start::Real(x)) => x,
        ref other => panic!("{name} has start {other:?}"),
    }
}

/// A folder under cargo's temporary directory for integration tests, unique to this test
/// process (the space exercises percent-decoding of the URI): `ked <crate name> <pid>/<name>`
/// with the underscores of the crate name as spaces (`ked fmi abi 1234`, `ked fmi abi torque
/// 1234`). The folders of earlier test processes that have ended are removed first (on Linux,
/// where `/proc` tells): only names that are this prefix followed by digits alone, so that the
/// live folder of another test binary whose crate name extends this one (`ked fmi abi torque
/// 1234` begins with `ked fmi abi `) is never taken for an ended process of this one.
pub fn scratch_folder(name: &str) -> PathBuf {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    let root = ROOT.get_or_init(|| {
        let prefix = format!("ked {} ", env!("CARGO_CRATE_NAME").replace('_', " "));
        let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
        if cfg!(target_os = "linux") {
            for entry in std::fs::read_dir(tmp).into_iter().flatten().flatten() {
                let file_name = entry.file_name();
                let pid = file_name
                    .to_str()
                    .and_then(|n| n.strip_prefix(&prefix))
                    .filter(|pid| is_pid(pid));
                if pid.is_some_and(|pid| !Path::new("/proc").join(pid).exists()) {
                    let _ = std::fs::remove_dir_all(entry.path());
                }
            }
        }
        tmp.join(format!("{prefix}{}", std::process::id()))
    });
    let path = root.join(name);
    std::fs::create_dir_all(&path).unwrap();
    path
}

/// Whether `text` is a process id as `scratch_folder` writes it: decimal digits only.
fn is_pid(text: &str) -> bool {
    !text.is_empty() && text.bytes().all(|b| b.is_ascii_digit())
}

#[test]
fn scratch_prefix_match_takes_process_ids_only() {
    // The remainder after `ked fmi abi ` of the torque binary's folder `ked fmi abi torque
    // 1234` is not a process id; before the fix it was one ("/proc/torque 1234" does not
    // exist, so the live folder was deleted).
    assert!(is_pid("1234"));
    assert!(!is_pid("torque 1234"));
    assert!(!is_pid(""));
    assert!(!is_pid("12 34"));
}

/// The `file:///...` URI of a folder, percent-encoded.
pub fn file_uri(path: &Path) -> CString {
    let encoded = path
        .to_str()
        .unwrap()
        .replace('%', "%25")
        .replace(' ', "%20");
    CString::new(format!("file://{encoded}")).unwrap()
}

/// A resources folder holding `mechanism.json` with `text`, and its URI: a folder of its own
/// per call (`<name> <call number>`), so that tests running in parallel never read a file
/// another is writing.
pub fn resources_with(name: &str, text: &str) -> (PathBuf, CString) {
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = scratch_folder(&format!("{name} {call}"));
    std::fs::write(path.join("mechanism.json"), text).unwrap();
    let uri = file_uri(&path);
    (path, uri)
}

/// The resources folder of the benchmark FMU (`mechanism.json` of the built-in mechanism,
/// the same for both drive variants).
pub fn resources() -> (PathBuf, CString) {
    static RESOURCES: OnceLock<(PathBuf, CString)> = OnceLock::new();
    RESOURCES
        .get_or_init(|| resources_with("resources", &Mechanism::four_bar_benchmark().to_json()))
        .clone()
}

// ---------------------------------------------------------------------------------------------
// The importer side: logger, sessions.

#[derive(Debug, Clone)]
pub struct Message {
    pub instance: String,
    pub status: Status,
    pub category: String,
    pub text: String,
}

/// The component environment: collects what the FMU logs.
#[derive(Default)]
pub struct Recorder {
    messages: Mutex<Vec<Message>>,
}

impl Recorder {
    pub fn take(&self) -> Vec<Message> {
        std::mem::take(&mut *self.messages.lock().unwrap())
    }

    pub fn errors(&self) -> Vec<String> {
        self.take()
            .into_iter()
            .filter(|m| m.status >= ERROR)
            .map(|m| m.text)
            .collect()
    }

    /// The texts of the fmi2Warning messages logged since the last take.
    pub fn warnings(&self) -> Vec<String> {
        self.take()
            .into_iter()
            .filter(|m| m.status == WARNING)
            .map(|m| m.text)
            .collect()
    }
}

/// See the module documentation of `tests/fmi_abi.rs` for why this has six fixed parameters.
pub unsafe extern "C" fn record(
    environment: *mut c_void,
    instance_name: *const c_char,
    status: Status,
    category: *const c_char,
    format: *const c_char,
    message: *const c_char,
) {
    // SAFETY: the environment is the `Recorder` given to fmi2Instantiate, alive for the whole
    // session; all strings are NUL-terminated (FMI 2.0 logger contract).
    unsafe {
        let recorder = &*environment.cast::<Recorder>();
        let format = CStr::from_ptr(format).to_str().unwrap();
        assert_eq!(format, "%s", "the message must never be the format");
        let text = |p: *const c_char| CStr::from_ptr(p).to_string_lossy().into_owned();
        recorder.messages.lock().unwrap().push(Message {
            instance: text(instance_name),
            status,
            category: text(category),
            text: text(message),
        });
    }
}

/// One instance with its recorder; freed on drop. The constructors that depend on the model
/// variant are in the test files.
pub struct Session {
    pub c: Component,
    pub recorder: Box<Recorder>,
    _callbacks: Box<CallbackFunctions>,
}

impl Session {
    pub fn try_new(
        name: &CStr,
        fmu_type: c_int,
        guid: &str,
        location: Option<&CStr>,
    ) -> (Option<Session>, Vec<Message>) {
        let recorder = Box::<Recorder>::default();
        let callbacks = Box::new(CallbackFunctions {
            logger: Some(record),
            allocate_memory: null(),
            free_memory: null(),
            step_finished: null(),
            component_environment: (&*recorder as *const Recorder).cast_mut().cast(),
        });
        let guid = CString::new(guid).unwrap();
        // SAFETY: valid strings and callbacks that outlive the instance (kept in the session).
        let c = unsafe {
            (fmi().instantiate)(
                name.as_ptr(),
                fmu_type,
                guid.as_ptr(),
                location.map_or(null(), CStr::as_ptr),
                &*callbacks,
                0,
                1,
            )
        };
        let messages = recorder.take();
        if c.is_null() {
            (None, messages)
        } else {
            (
                Some(Session {
                    c,
                    recorder,
                    _callbacks: callbacks,
                }),
                messages,
            )
        }
    }

    /// A co-simulation instance of the description `text` (in a resources folder of its
    /// own) whose model description is `md`, set up and in initialization mode with the Reals
    /// `reals` (value reference, value) set; the status of fmi2ExitInitializationMode.
    pub fn of_description(
        name: &CStr,
        text: &str,
        md: &ModelDescription,
        reals: &[(u32, f64)],
    ) -> (Session, Status) {
        let (_dir, uri) = resources_with(&name.to_string_lossy(), text);
        let (session, messages) = Session::try_new(name, CO_SIMULATION, &md.guid, Some(&uri));
        let session = session.unwrap_or_else(|| panic!("{messages:?}"));
        let (vrs, values): (Vec<u32>, Vec<f64>) = reals.iter().copied().unzip();
        // SAFETY: a live component.
        let status = unsafe {
            assert_eq!(
                (fmi().setup_experiment)(session.c, 1, 1e-6, 0.0, 1, STOP),
                OK
            );
            assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
            assert_eq!(session.set_reals(&vrs, &values), OK);
            (fmi().exit_initialization_mode)(session.c)
        };
        (session, status)
    }

    /// One communication step [t, t + h] of the angle-driven FMU at constant crank speed
    /// `speed` [rad/s]: the inputs `crank` = (crank.angle, crank.speed) value references set
    /// to (speed t, speed), then fmi2DoStep, which must return fmi2OK.
    pub fn angle_step(&self, crank: [u32; 2], speed: f64, t: f64, h: f64) {
        assert_eq!(self.set_reals(&crank, &[speed * t, speed]), OK);
        assert_eq!(self.step(t, h), OK, "{:?}", self.recorder.errors());
    }

    pub fn reals(&self, vrs: &[u32]) -> Vec<f64> {
        let mut values = vec![f64::NAN; vrs.len()];
        // SAFETY: arrays of length vrs.len().
        let status =
            unsafe { (fmi().get_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr()) };
        assert_eq!(status, OK, "{:?}", self.recorder.errors());
        values
    }

    pub fn set_reals(&self, vrs: &[u32], values: &[f64]) -> Status {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: arrays of length vrs.len().
        unsafe { (fmi().set_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    pub fn integer(&self, vr: u32) -> i32 {
        let mut value = -1;
        // SAFETY: arrays of length 1.
        let status = unsafe { (fmi().get_integer)(self.c, &vr, 1, &mut value) };
        assert_eq!(status, OK, "{:?}", self.recorder.errors());
        value
    }

    pub fn set_integer(&self, vr: u32, value: i32) -> Status {
        // SAFETY: arrays of length 1.
        unsafe { (fmi().set_integer)(self.c, &vr, 1, &value) }
    }

    pub fn boolean(&self, vr: u32) -> bool {
        let mut value = -1;
        // SAFETY: arrays of length 1.
        let status = unsafe { (fmi().get_boolean)(self.c, &vr, 1, &mut value) };
        assert_eq!(status, OK, "{:?}", self.recorder.errors());
        assert!(value == 0 || value == 1, "fmi2Boolean {value}");
        value == 1
    }

    pub fn set_boolean(&self, vr: u32, value: bool) -> Status {
        let value = c_int::from(value);
        // SAFETY: arrays of length 1.
        unsafe { (fmi().set_boolean)(self.c, &vr, 1, &value) }
    }

    pub fn step(&self, t: f64, h: f64) -> Status {
        // SAFETY: a live component.
        unsafe { (fmi().do_step)(self.c, t, h, 0) }
    }

    pub fn time(&self) -> f64 {
        let mut time = f64::NAN;
        // SAFETY: a live component and a value variable.
        let status = unsafe { (fmi().get_real_status)(self.c, LAST_SUCCESSFUL_TIME, &mut time) };
        assert_eq!(status, OK, "{:?}", self.recorder.errors());
        time
    }

    pub fn get_state(&self) -> *mut c_void {
        let mut state = null_mut();
        // SAFETY: a live component and a state variable.
        assert_eq!(unsafe { (fmi().get_fmu_state)(self.c, &mut state) }, OK);
        assert!(!state.is_null());
        state
    }

    pub fn serialize(&self, state: *mut c_void) -> Vec<u8> {
        let mut size = 0;
        // SAFETY: a live component and a state of it.
        unsafe {
            assert_eq!(
                (fmi().serialized_fmu_state_size)(self.c, state, &mut size),
                OK
            );
            let mut bytes = vec![0u8; size];
            assert_eq!(
                (fmi().serialize_fmu_state)(self.c, state, bytes.as_mut_ptr().cast(), size),
                OK
            );
            bytes
        }
    }

    /// fmi2DeSerializeFMUstate into a new state: (status, state or NULL).
    pub fn deserialize(&self, bytes: &[u8]) -> (Status, *mut c_void) {
        let mut state = null_mut();
        // SAFETY: a live component, `bytes.len()` readable bytes, a state variable.
        let status = unsafe {
            (fmi().deserialize_fmu_state)(self.c, bytes.as_ptr().cast(), bytes.len(), &mut state)
        };
        (status, state)
    }

    /// Deserializes `bytes` into a new FMU state, sets it and frees it, each step asserted
    /// fmi2OK (the errors logged named on failure).
    pub fn restore_serialized(&self, bytes: &[u8]) {
        let (status, restored) = self.deserialize(bytes);
        assert_eq!(status, OK, "{:?}", self.recorder.errors());
        assert_eq!(self.set_state(restored), OK, "{:?}", self.recorder.errors());
        self.free_state(restored);
    }

    pub fn set_state(&self, state: *mut c_void) -> Status {
        // SAFETY: a live component and a state made by this library.
        unsafe { (fmi().set_fmu_state)(self.c, state) }
    }

    pub fn free_state(&self, mut state: *mut c_void) {
        // SAFETY: a live component and a state of it (or NULL).
        assert_eq!(unsafe { (fmi().free_fmu_state)(self.c, &mut state) }, OK);
        assert!(state.is_null());
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        // SAFETY: the component is live and freed exactly once.
        unsafe { (fmi().free_instance)(self.c) };
    }
}

/// Rewrites the checksum of a serialized FMU state (FNV-1a 64 of every byte before it), as a
/// buggy or hostile importer could after changing bytes.
pub fn resign_state(bytes: &mut [u8]) {
    let body = bytes.len() - ked_fmu::fmi2::fmu_state::CHECKSUM_LENGTH;
    let hash = ked_fmu::codec::fnv1a64(&bytes[..body]);
    bytes[body..].copy_from_slice(&hash.to_le_bytes());
}

/// The byte range of the slave's part (`Slave::snapshot`) of a serialized FMU state, found
/// from the end: the slave bytes are the last field, followed only by the 8-byte checksum
/// (see `src/fmi2/fmu_state.rs`); their length comes from decoding the blob with the crate.
pub fn state_slave_range(bytes: &[u8]) -> std::ops::Range<usize> {
    let state = ked_fmu::fmi2::FmuState::decode(bytes).expect("a serialized FMU state");
    let end = bytes.len() - ked_fmu::fmi2::fmu_state::CHECKSUM_LENGTH;
    let range = end - state.slave_bytes().len()..end;
    assert_eq!(
        &bytes[range.clone()],
        state.slave_bytes(),
        "layout of the serialized state"
    );
    range
}

/// Asserts that `status` is fmi2Error and that an error message containing `fragment` was
/// logged (under logStatusError, by this instance).
pub fn assert_error(session: &Session, status: Status, fragment: &str) {
    let messages = session.recorder.take();
    let errors: Vec<&Message> = messages.iter().filter(|m| m.status >= ERROR).collect();
    assert_eq!(status, ERROR, "{errors:?}");
    assert!(
        errors
            .iter()
            .any(|e| e.text.contains(fragment) && e.category == "logStatusError"),
        "no error containing {fragment:?} in {errors:?}"
    );
}

/// Asserts that instantiation failed with an fmi2Error message containing every fragment.
pub fn assert_instantiation_fails(
    (session, messages): (Option<Session>, Vec<Message>),
    name: &str,
    fragments: &[&str],
) {
    assert!(session.is_none(), "instantiation succeeded: {messages:?}");
    let error = messages
        .iter()
        .find(|m| m.status == ERROR)
        .unwrap_or_else(|| panic!("no error message in {messages:?}"));
    assert_eq!(error.instance, name);
    assert_eq!(error.category, "logStatusError");
    assert!(error.text.starts_with("fmi2Instantiate: "), "{error:?}");
    for fragment in fragments {
        assert!(
            error.text.contains(fragment),
            "{fragment:?} not in {error:?}"
        );
    }
}

/// The angle-driven engine of `mechanism` at `options`, started as the FMU starts it by
/// default: quasi-statically at crank angle 0 and constant speed `speed` [rad/s]; with that
/// start motion, which the runs' steps follow.
pub fn engine_started_at_speed(
    mechanism: ked_fmu::mechanism::Mechanism,
    options: ked_fmu::sim::ModelOptions,
    speed: f64,
) -> (
    ked_fmu::sim::AngleDrivenSimulation,
    ked_fmu::motion::CrankMotion,
) {
    let mut sim = ked_fmu::sim::AngleDrivenSimulation::new(mechanism, options).unwrap();
    let crank = ked_fmu::motion::CrankMotion {
        angle: 0.0,
        speed,
        acceleration: 0.0,
    };
    sim.start(
        &ked_fmu::sim::DriveInputs {
            crank,
            ..Default::default()
        },
        ked_fmu::sim::Start::QuasiStatic,
    )
    .unwrap();
    (sim, crank)
}

/// Every Real output of the model description `description`.
pub fn real_outputs(description: &ModelDescription) -> Vec<u32> {
    description
        .variables
        .iter()
        .filter(|v| {
            v.variable_type == VariableType::Real
                && v.causality == ked_fmu::fmi2::slave::Causality::Output
        })
        .map(|v| v.value_reference)
        .collect()
}

/// After a damaged state was restored (`what` names it): its outputs are finite, and one step
/// from it (after `before_step` sets the inputs) is fmi2OK, fmi2Warning (a deflection past 10 %
/// of a link) or fmi2Error, with finite outputs unless an error. Returns the step's status.
fn step_from_restored(
    session: &Session,
    outputs: &[u32],
    before_step: &dyn Fn(&Session),
    what: &str,
) -> Status {
    let values = session.reals(outputs);
    assert!(
        values.iter().all(|v| v.is_finite()),
        "{what}: a non-finite output after the restore"
    );
    before_step(session);
    let status = session.step(session.time(), H);
    assert!(
        [OK, WARNING, ERROR].contains(&status),
        "{what}: step status {status}, {:?}",
        session.recorder.errors()
    );
    if status != ERROR {
        let values = session.reals(outputs);
        assert!(
            values.iter().all(|v| v.is_finite()),
            "{what}: a non-finite output after status {status}"
        );
    }
    status
}

/// Flips every byte of the model part of the serialized state `good` (two masks each),
/// re-signs it and hands it to `session`: the restore is fmi2OK or fmi2Error, never
/// fmi2Fatal; an accepted state has finite outputs, and one step from it (after
/// `before_step` sets the inputs) is fmi2OK, fmi2Warning (a deflection past 10 % of a link) or
/// fmi2Error, with finite outputs unless an error. `state` (the good one) is restored after
/// each. Returns how many damaged states were accepted.
pub fn fuzz_model_part(
    session: &Session,
    description: &ModelDescription,
    good: &[u8],
    state: *mut c_void,
    before_step: &dyn Fn(&Session),
) -> usize {
    let range = state_slave_range(good);
    let outputs = real_outputs(description);
    let mut accepted = 0;
    for position in range.clone() {
        let byte = position - range.start;
        for mask in [0x80u8, 0x7f] {
            let mut bytes = good.to_vec();
            bytes[position] ^= mask;
            resign_state(&mut bytes);
            let (status, damaged) = session.deserialize(&bytes);
            assert_eq!(status, OK);
            let status = session.set_state(damaged);
            session.free_state(damaged);
            assert!(
                status == OK || status == ERROR,
                "byte {byte} ^ {mask:#x}: status {status}, {:?}",
                session.recorder.errors()
            );
            if status == OK {
                accepted += 1;
                step_from_restored(
                    session,
                    &outputs,
                    before_step,
                    &format!("byte {byte} ^ {mask:#x}"),
                );
            }
            session.recorder.take();
            assert_eq!(session.set_state(state), OK);
        }
    }
    accepted
}

// ---------------------------------------------------------------------------------------------
// Reliability probes: their scale, a seeded random generator, mutated FMU-state blobs.

/// How large the reliability probes run: `Short` in the normal test command, `Full` (the
/// figures of issue 11: 20,000 mutated state blobs, 44,000 call sequences per FMU, 1,000,000
/// steps) with `KED_PROBE_SCALE=full` (`scripts/probe-long.sh`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProbeScale {
    Short,
    Full,
}

impl ProbeScale {
    /// `short` or `full` from `KED_PROBE_SCALE` (unset: short); any other value panics, so
    /// that a misspelt long run does not pass as a short one.
    pub fn from_env() -> ProbeScale {
        match std::env::var("KED_PROBE_SCALE").as_deref() {
            Err(_) | Ok("") | Ok("short") => ProbeScale::Short,
            Ok("full") => ProbeScale::Full,
            Ok(other) => panic!("KED_PROBE_SCALE = {other:?}: must be \"short\" or \"full\""),
        }
    }

    /// `short` or `full`, whichever this scale is.
    pub fn pick<T>(self, short: T, full: T) -> T {
        match self {
            ProbeScale::Short => short,
            ProbeScale::Full => full,
        }
    }
}

/// SplitMix64 (Steele, Lea and Flood 2014): a small seeded generator, so that a probe that
/// fails reproduces from the seed it prints.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (n > 0; the modulo bias is below 2^-40 for the n used here).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [low, high).
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.unit()
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    /// One element of `items` (not empty).
    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// How a serialized FMU state was damaged by [`mutate_blob`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Damage {
    /// Bytes changed anywhere and the checksum left as it was: must be refused by
    /// fmi2DeSerializeFMUstate.
    Unsigned,
    /// Cut short or lengthened (checksum not rewritten): must be refused.
    Length,
    /// Bytes of the model part (`state_slave_range`) changed and the checksum rewritten: the
    /// blob decodes; whether the model accepts it is the model's call.
    SignedModelPart,
    /// Bytes anywhere changed and the checksum rewritten: the header may or may not decode.
    SignedAnywhere,
}

/// A damaged copy of the serialized FMU state `good` and how it was damaged: one to eight
/// bytes flipped, set to random or to extreme-number bytes (NaN, infinity, 1e308), a cut, an
/// extension or a swapped pair of 8-byte words.
pub fn mutate_blob(rng: &mut Rng, good: &[u8]) -> (Vec<u8>, Damage) {
    let mut bytes = good.to_vec();
    let model = state_slave_range(good);
    let damage = *rng.pick(&[
        Damage::Unsigned,
        Damage::Length,
        Damage::SignedModelPart,
        Damage::SignedModelPart,
        Damage::SignedModelPart,
        Damage::SignedAnywhere,
    ]);
    let body = good.len() - ked_fmu::fmi2::fmu_state::CHECKSUM_LENGTH;
    let range = match damage {
        Damage::SignedModelPart => model,
        Damage::Unsigned => 0..good.len(),
        _ => 0..body,
    };
    if damage == Damage::Length {
        if rng.chance(0.5) {
            bytes.truncate(rng.below(good.len()));
        } else {
            let extra = 1 + rng.below(16);
            bytes.extend((0..extra).map(|_| rng.next_u64() as u8));
        }
        return (bytes, damage);
    }
    let at = |rng: &mut Rng| range.start + rng.below(range.len());
    match rng.below(4) {
        0 => {
            for _ in 0..1 + rng.below(8) {
                let i = at(rng);
                bytes[i] ^= 1 << rng.below(8);
            }
        }
        1 => {
            for _ in 0..1 + rng.below(8) {
                let i = at(rng);
                bytes[i] = rng.next_u64() as u8;
            }
        }
        2 if range.len() >= 8 => {
            let word = *rng.pick(&[f64::NAN, f64::INFINITY, -f64::INFINITY, 1e308, -1e308, 0.0]);
            let i = range.start + rng.below(range.len() - 7);
            bytes[i..i + 8].copy_from_slice(&word.to_le_bytes());
        }
        _ if range.len() >= 16 => {
            let i = range.start + rng.below(range.len() - 15);
            let (a, b) = bytes[i..i + 16].split_at_mut(8);
            a.swap_with_slice(b);
        }
        _ => {
            let i = at(rng);
            bytes[i] ^= 0xff;
        }
    }
    if bytes == good {
        // A swap of equal words, or a byte set to its own value: damage one for certain.
        let i = at(rng);
        bytes[i] ^= 0x01;
    }
    if damage != Damage::Unsigned {
        resign_state(&mut bytes);
    }
    (bytes, damage)
}

/// What [`fuzz_random_blobs`] saw.
#[derive(Debug, Default, Clone, Copy)]
pub struct BlobTally {
    /// Refused by fmi2DeSerializeFMUstate.
    pub refused_bytes: usize,
    /// Decoded, refused by fmi2SetFMUstate.
    pub refused_state: usize,
    /// Restored (fmi2SetFMUstate fmi2OK).
    pub restored: usize,
    /// Restored in StepComplete and stepped with fmi2OK or fmi2Warning.
    pub stepped: usize,
}

/// `count` damaged copies of the serialized state `good` ([`mutate_blob`], the generator of
/// blob `i` seeded with `seed ^ i`) handed to `session` (in StepComplete, `state` its good
/// state). fmi2DeSerializeFMUstate refuses with fmi2Error exactly the blobs that are no FMU
/// state of this model: a checksum that does not match, a changed length, a header that does
/// not decode or names another model (decided with the crate's own decoder); fmi2SetFMUstate
/// answers fmi2OK or fmi2Error, never anything else; a restored state has finite outputs and
/// one step from it (after `before_step`) is fmi2OK or fmi2Warning with finite outputs, or
/// fmi2Error; a restored state in another call-sequence state refuses fmi2DoStep. Every
/// fmi2Error is logged. `state` is restored after each blob.
pub fn fuzz_random_blobs(
    session: &Session,
    description: &ModelDescription,
    good: &[u8],
    state: *mut c_void,
    before_step: &dyn Fn(&Session),
    seed: u64,
    count: usize,
) -> BlobTally {
    use ked_fmu::fmi2::{FmuState, ModelState};
    let outputs = real_outputs(description);
    let mut tally = BlobTally::default();
    let logged_error = |session: &Session, what: &str| {
        let messages = session.recorder.take();
        assert!(
            messages.iter().any(|m| m.status == ERROR),
            "{what}: fmi2Error without a logged error: {messages:?}"
        );
    };
    for i in 0..count {
        let blob_seed = seed ^ i as u64;
        let mut rng = Rng::new(blob_seed);
        let (bytes, damage) = mutate_blob(&mut rng, good);
        let what = format!("blob {i} (seed {blob_seed:#x}, {damage:?})");
        let decoded = FmuState::decode(&bytes).ok().filter(|s| {
            s.guid() == description.guid && s.model_identifier() == description.model_identifier
        });
        match damage {
            Damage::Unsigned | Damage::Length => assert!(decoded.is_none(), "{what} decodes"),
            Damage::SignedModelPart => assert!(decoded.is_some(), "{what} does not decode"),
            Damage::SignedAnywhere => {}
        }
        let (status, damaged) = session.deserialize(&bytes);
        let Some(decoded) = decoded else {
            assert_eq!(status, ERROR, "{what}: fmi2DeSerializeFMUstate");
            assert!(
                damaged.is_null(),
                "{what}: a state handed out with fmi2Error"
            );
            logged_error(session, &what);
            tally.refused_bytes += 1;
            assert_eq!(session.set_state(state), OK, "{what}: the good state");
            continue;
        };
        assert_eq!(status, OK, "{what}: {:?}", session.recorder.errors());
        let status = session.set_state(damaged);
        session.free_state(damaged);
        assert!(
            status == OK || status == ERROR,
            "{what}: fmi2SetFMUstate status {status}, {:?}",
            session.recorder.errors()
        );
        if status == ERROR {
            logged_error(session, &what);
            tally.refused_state += 1;
        } else {
            tally.restored += 1;
            if decoded.state() == ModelState::StepComplete {
                if step_from_restored(session, &outputs, before_step, &what) == ERROR {
                    logged_error(session, &what);
                } else {
                    tally.stepped += 1;
                }
            } else {
                let status = session.step(0.0, H);
                assert_eq!(status, ERROR, "{what}: fmi2DoStep in {}", decoded.state());
                logged_error(session, &what);
            }
        }
        session.recorder.take();
        assert_eq!(session.set_state(state), OK, "{what}: the good state");
    }
    tally
}

impl Session {
    /// fmi2Instantiate with every argument the importer chooses: the name, GUID and resource
    /// location may be NULL, `visible` and `logging_on` are passed as given. The session (if
    /// one was made) and what was logged while instantiating.
    pub fn try_new_with(
        name: Option<&CStr>,
        fmu_type: c_int,
        guid: Option<&CStr>,
        location: Option<&CStr>,
        visible: bool,
        logging_on: bool,
    ) -> (Option<Session>, Vec<Message>) {
        let recorder = Box::<Recorder>::default();
        let callbacks = Box::new(CallbackFunctions {
            logger: Some(record),
            allocate_memory: null(),
            free_memory: null(),
            step_finished: null(),
            component_environment: (&*recorder as *const Recorder).cast_mut().cast(),
        });
        // SAFETY: NULL or valid strings, and callbacks that outlive the instance (kept in the
        // session).
        let c = unsafe {
            (fmi().instantiate)(
                name.map_or(null(), CStr::as_ptr),
                fmu_type,
                guid.map_or(null(), CStr::as_ptr),
                location.map_or(null(), CStr::as_ptr),
                &*callbacks,
                c_int::from(visible),
                c_int::from(logging_on),
            )
        };
        let messages = recorder.take();
        let session = (!c.is_null()).then(|| Session {
            c,
            recorder,
            _callbacks: callbacks,
        });
        (session, messages)
    }
}
