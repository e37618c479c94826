//! Random FMI 2.0 call sequences through the C ABI of the built `libked_fmu.so` (issue 11),
//! over the whole Co-Simulation API of both FMUs: instantiation (also with bad arguments),
//! debug logging, experiment setup, initialization, the getters and setters of every type
//! with valid and unknown value references and valid, extreme, NaN, infinite and out-of-range
//! values, steps with good and bad communication points and sizes, FMU states (get, set,
//! free, size, serialize, deserialize, also with damaged blobs, stale and foreign pointers),
//! input and output derivatives, reset, terminate, cancel step, the status queries and NULL
//! arguments. Each sequence ends with fmi2FreeInstance (sometimes with FMU states not freed).
//!
//! The test follows each instance through the FMI 2.0 Co-Simulation state machine (FMI 2.0.4,
//! section 4.2.4, written out here from the standard: [`allowed`]), and checks every answer:
//! - a call not allowed in the current state is fmi2Error, and the instance is then in the
//!   error state, where only the getters, the FMU-state functions (the standard: "it can be
//!   tried to restart the simulation from a formerly stored FMU state"), fmi2Reset and
//!   fmi2FreeInstance are allowed; fmi2Fatal never occurs;
//! - an allowed call with an invalid argument (an unknown value reference, a variable not
//!   settable in the state, NaN, infinity, a value beyond its declared range, a step size
//!   that is not > 0, a communication point that is not the current time, a step past the
//!   stop time, a pointer the instance did not hand out, a damaged state) is fmi2Error; one
//!   with valid arguments is fmi2OK (fmi2Discard for the status kinds that have no value),
//!   except where the outcome is the model's (a step or a start with extreme but legal
//!   values may fail, fmi2Error, or warn, fmi2Warning); with values near the defaults
//!   (`nominal`) initialization and steps must succeed;
//! - every fmi2Error is logged (`logStatusError`), nothing else logs at that level, every
//!   message names the instance, and every output read with fmi2OK is finite, as are all
//!   outputs after every successful start, step and restore.
//!
//! 2,000 sequences per FMU by default, 44,000 with `KED_PROBE_SCALE=full`
//! (`scripts/probe-long.sh`). Sequence `i` is generated from the seed `SEED ^ i` alone (no
//! draw depends on the addresses the allocator hands out), so it replays call for call; a
//! failing one prints its seed and its calls, and `KED_PROBE_SEED=<seed>` runs that one alone.
//!
//! The logger takes six fixed parameters; see `tests/fmi_abi.rs` for why, and why the file is
//! compiled out on Apple AArch64.
#![cfg(not(all(target_vendor = "apple", target_arch = "aarch64")))]
#![allow(unsafe_code)]

mod common;

use std::collections::HashMap;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::ptr::{null, null_mut};

use common::{
    CO_SIMULATION, DISCARD, ERROR, FATAL, MODEL_EXCHANGE, OK, ProbeScale, Rng, Session, Status,
    WARNING, fmi, resources,
};
use ked_fmu::fmi2::slave::{Causality, ModelDescription, Variability, Variable, VariableType};
use ked_fmu::fmi2::{FmuState, ModelState};
use ked_fmu::fmu::{Drive, export};
use ked_fmu::mechanism::Mechanism;

/// The seed sequence `i` is generated from is `SEED ^ i`.
const SEED: u64 = 0x6b65_645f_7365_7173;

// ---------------------------------------------------------------------------------------------
// The state machine, from the standard.

/// The states of an instance (FMI 2.0.4, section 4.2.4) the test follows. `StartAndEnd` has
/// no instance, `StepInProgress` is never entered by a synchronous fmi2DoStep, and `Fatal`
/// must never be reached; `StepFailed` and `StepCanceled` are only reached by restoring a
/// (damaged) FMU state that names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum St {
    Instantiated,
    Initialization,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
}

impl St {
    fn bit(self) -> u8 {
        1 << self as u8
    }

    fn from_saved(state: ModelState) -> St {
        match state {
            ModelState::Instantiated => St::Instantiated,
            ModelState::InitializationMode => St::Initialization,
            ModelState::StepComplete => St::StepComplete,
            ModelState::StepFailed => St::StepFailed,
            ModelState::StepCanceled => St::StepCanceled,
            ModelState::Terminated => St::Terminated,
            ModelState::Error => St::Error,
            other => panic!("an FMU state in {other}, where fmi2GetFMUstate is not allowed"),
        }
    }
}

const I: u8 = 1 << St::Instantiated as u8;
const N: u8 = 1 << St::Initialization as u8;
const C: u8 = 1 << St::StepComplete as u8;
const F: u8 = 1 << St::StepFailed as u8;
const X: u8 = 1 << St::StepCanceled as u8;
const T: u8 = 1 << St::Terminated as u8;
const E: u8 = 1 << St::Error as u8;
const LIVE: u8 = I | N | C | F | X | T | E;

/// The functions the sequences call (fmi2Instantiate and fmi2FreeInstance begin and end
/// them; fmi2GetTypesPlatform and fmi2GetVersion take no instance).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Call {
    SetDebugLogging,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializedFmuStateSize,
    SerializeFmuState,
    DeserializeFmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

/// The states each function may be called in: the table of FMI 2.0.4, section 4.2.4, for
/// Co-Simulation, and the FMU's one documented addition (README, `src/fmi2/state_machine.rs`):
/// the FMU-state functions also in the error state, as the standard's text on fmi2Error asks.
fn allowed(function: Call) -> u8 {
    use Call::*;
    match function {
        SetDebugLogging | Reset => LIVE,
        SetupExperiment | EnterInitializationMode => I,
        ExitInitializationMode => N,
        Terminate => C | F,
        GetReal | GetInteger | GetBoolean | GetString | GetDirectionalDerivative => {
            N | C | F | X | T | E
        }
        SetReal | SetInteger | SetBoolean | SetString | SetRealInputDerivatives => I | N | C,
        GetFmuState
        | SetFmuState
        | FreeFmuState
        | SerializedFmuStateSize
        | SerializeFmuState
        | DeserializeFmuState => LIVE,
        GetRealOutputDerivatives => C | F | X | T | E,
        DoStep => C,
        CancelStep => 0,
        GetStatus | GetRealStatus | GetIntegerStatus | GetBooleanStatus | GetStringStatus => {
            C | F | T
        }
    }
}

/// How often each function is drawn.
const WEIGHTS: [(Call, usize); 30] = [
    (Call::SetDebugLogging, 2),
    (Call::SetupExperiment, 4),
    (Call::EnterInitializationMode, 6),
    (Call::ExitInitializationMode, 6),
    (Call::Terminate, 2),
    (Call::Reset, 2),
    (Call::GetReal, 5),
    (Call::GetInteger, 2),
    (Call::GetBoolean, 2),
    (Call::GetString, 1),
    (Call::SetReal, 10),
    (Call::SetInteger, 2),
    (Call::SetBoolean, 2),
    (Call::SetString, 1),
    (Call::GetFmuState, 4),
    (Call::SetFmuState, 4),
    (Call::FreeFmuState, 2),
    (Call::SerializedFmuStateSize, 1),
    (Call::SerializeFmuState, 3),
    (Call::DeserializeFmuState, 4),
    (Call::GetDirectionalDerivative, 1),
    (Call::SetRealInputDerivatives, 2),
    (Call::GetRealOutputDerivatives, 1),
    (Call::DoStep, 20),
    (Call::CancelStep, 1),
    (Call::GetStatus, 1),
    (Call::GetRealStatus, 1),
    (Call::GetIntegerStatus, 1),
    (Call::GetBooleanStatus, 1),
    (Call::GetStringStatus, 1),
];

/// The answers a call may give.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Expect {
    Is(Status),
    /// A start or step of the model with values near the defaults: it must succeed.
    OkOrWarning,
    /// A value the model may refuse.
    OkOrError,
    /// A start or step whose outcome is the model's.
    Any,
}

impl Expect {
    fn admits(self, status: Status) -> bool {
        match self {
            Expect::Is(s) => status == s,
            Expect::OkOrWarning => status == OK || status == WARNING,
            Expect::OkOrError => status == OK || status == ERROR,
            Expect::Any => [OK, WARNING, ERROR].contains(&status),
        }
    }

    /// Both: the stricter when either is `Is(ERROR)`.
    fn and(self, other: Expect) -> Expect {
        use Expect::*;
        match (self, other) {
            (Is(ERROR), _) | (_, Is(ERROR)) => Is(ERROR),
            (Is(OK), e) | (e, Is(OK)) => e,
            (Any, _) | (_, Any) => Any,
            (OkOrError, OkOrWarning) | (OkOrWarning, OkOrError) => Any,
            (e, _) => e,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// What the test knows of an instance, and of the FMU states it handed out.

/// The tracked part of an instance, or of a saved FMU state.
#[derive(Debug, Clone, Copy)]
struct Tracked {
    st: St,
    /// The instance's time [s] (when `known`).
    time: f64,
    /// The stop time [s] (when `known`).
    stop: Option<f64>,
    /// Time and stop time are known exactly (not after restoring a damaged state).
    known: bool,
    /// Every value set since the instance was made or reset is near its default (or was
    /// refused), so that starts and steps with good arguments must succeed.
    nominal: bool,
    /// A state the FMU made itself (not decoded from a damaged blob).
    intact: bool,
}

impl Tracked {
    fn fresh() -> Tracked {
        Tracked {
            st: St::Instantiated,
            time: 0.0,
            stop: None,
            known: true,
            nominal: true,
            intact: true,
        }
    }
}

/// What fmi2DoStep accepts as the current time: the FMU's documented tolerance.
fn time_tolerance(time: f64) -> f64 {
    1e-9 * time.abs().max(1.0) + 1e-12
}

// ---------------------------------------------------------------------------------------------
// Fixture: the variable table of one FMU, a second instance and a foreign state blob.

/// A variable of the table and where it may be set.
struct Var {
    vr: u32,
    name: String,
    /// States in which it may be set (0: never).
    settable: u8,
    min: Option<f64>,
    max: Option<f64>,
    start: f64,
}

impl Var {
    fn new(v: &Variable) -> Var {
        // FMI 2.0.4, section 2.2.7: fixed parameters before initialization ends, tunable
        // parameters and inputs also in StepComplete, nothing else ever.
        let settable = match (v.causality, v.variability) {
            (Causality::Parameter, Variability::Fixed) => I | N,
            (Causality::Parameter, Variability::Tunable) | (Causality::Input, _) => I | N | C,
            _ => 0,
        };
        let start = match v.start {
            Some(ked_fmu::fmi2::slave::Start::Real(x)) => x,
            Some(ked_fmu::fmi2::slave::Start::Integer(x)) => f64::from(x),
            _ => 0.0,
        };
        Var {
            vr: v.value_reference,
            name: v.name.clone(),
            settable,
            min: v.min,
            max: v.max,
            start,
        }
    }

    /// A value near the default that every start and step must take, if the variable has one.
    fn nominal(&self, drive: Drive, rng: &mut Rng) -> Option<f64> {
        let value = match (drive, self.name.as_str()) {
            (Drive::Angle, "crank.speed") | (Drive::Torque, "crank.speed0") => {
                rng.uniform(-70.0, 70.0)
            }
            (Drive::Angle, "crank.angle") => return None,
            (Drive::Angle, "crank.acceleration") => 0.0,
            (Drive::Torque, "crank.torque") => rng.uniform(-2.0, 2.0),
            (Drive::Torque, "crank.angle0") => rng.uniform(-3.2, 3.2),
            (Drive::Torque, "drive.inertia") => *rng.pick(&[0.0, 0.025]),
            (_, "damping.alpha") => rng.uniform(0.0, 1.0),
            (_, "gravity.x" | "gravity.y") => rng.uniform(-9.81, 9.81),
            (_, "solver.max_step") => *rng.pick(&[1e-4, 2e-4, 5e-5]),
            _ if self.start != 0.0 => self.start * rng.uniform(0.99, 1.01),
            _ => 0.0,
        };
        Some(value)
    }

    /// A legal value far from the default (extreme, tiny, zero, the bounds), finite. Sub-step
    /// limits are drawn among a few lengths, the declared minimum (1e-7 s) and values below
    /// it, which the FMU refuses (a restored limit of 3.6e-308 s once made a step of 1e-300 s
    /// take 2.7e7 sub-steps).
    fn wild(&self, rng: &mut Rng) -> f64 {
        if self.name == "solver.max_step" {
            return *rng.pick(&[1.0, 0.5, 0.01, 1e-3, 1e-7, 1e-300, 5e-324]);
        }
        let mut candidates = vec![
            0.0,
            -0.0,
            5e-324,
            -5e-324,
            1e-300,
            1e-12,
            1e300,
            -1e300,
            1e30,
            -1e30,
            f64::MAX,
            f64::MIN_POSITIVE,
            self.start * 1e3,
            self.start * 1e-3,
            -self.start,
        ];
        candidates.extend(self.min);
        candidates.extend(self.max);
        candidates.extend(self.max.map(|m| -m));
        let value = *rng.pick(&candidates);
        if rng.chance(0.1) {
            let random = f64::from_bits(rng.next_u64());
            if random.is_finite() {
                return random;
            }
        }
        value
    }

    /// A value the FMU must refuse: not a number, infinite, or beyond a declared bound.
    fn invalid(&self, rng: &mut Rng) -> f64 {
        let mut candidates = vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -f64::NAN];
        candidates.extend(self.max.map(|m| m * 1.5 + 1.0));
        candidates.extend(self.min.map(|m| m - 1.0 - m.abs()));
        *rng.pick(&candidates)
    }

    /// Whether the FMU must refuse `value` (non-finite or beyond a declared bound).
    fn refuses(&self, value: f64) -> bool {
        !value.is_finite()
            || self.min.is_some_and(|m| value < m)
            || self.max.is_some_and(|m| value > m)
    }
}

/// One FMU: its table, a second instance whose FMU state is a pointer the sequences' instances
/// did not hand out, and the serialized state of the other FMU.
struct Fixture {
    drive: Drive,
    md: ModelDescription,
    guid: CString,
    location: CString,
    outputs: Vec<u32>,
    reals: Vec<Var>,
    integers: Vec<Var>,
    booleans: Vec<Var>,
    /// Value references of no variable of each type.
    unknown: [Vec<u32>; 4],
    /// A valid serialized state of the other FMU.
    foreign_blob: Vec<u8>,
    neighbour: Session,
    neighbour_state: *mut c_void,
    /// An address the FMU never handed out.
    stray: Box<u64>,
}

fn description(drive: Drive) -> ModelDescription {
    export::description(
        &Mechanism::four_bar_benchmark(),
        drive,
        drive.model_identifier(),
    )
}

impl Fixture {
    fn new(drive: Drive) -> Fixture {
        let md = description(drive);
        let of = |t: VariableType| -> Vec<Var> {
            md.variables
                .iter()
                .filter(|v| v.variable_type == t)
                .map(Var::new)
                .collect()
        };
        let (reals, integers, booleans) = (
            of(VariableType::Real),
            of(VariableType::Integer),
            of(VariableType::Boolean),
        );
        let unknown = [
            VariableType::Real,
            VariableType::Integer,
            VariableType::Boolean,
            VariableType::String,
        ]
        .map(|t| {
            let known: Vec<u32> = md
                .variables
                .iter()
                .filter(|v| v.variable_type == t)
                .map(|v| v.value_reference)
                .collect();
            [0, 1, 3, 34, 42, 77, 1000, 65536, u32::MAX - 1, u32::MAX]
                .into_iter()
                .filter(|vr| !known.contains(vr))
                .collect()
        });
        let location = resources().1;
        let other = match drive {
            Drive::Angle => Drive::Torque,
            Drive::Torque => Drive::Angle,
        };
        let start = |d: Drive, name: &CStr| {
            let (session, messages) =
                Session::try_new(name, CO_SIMULATION, &description(d).guid, Some(&location));
            session.unwrap_or_else(|| panic!("{messages:?}"))
        };
        let foreign = start(other, c"other FMU");
        let state = foreign.get_state();
        let foreign_blob = foreign.serialize(state);
        foreign.free_state(state);
        let neighbour = start(drive, c"neighbour");
        let neighbour_state = neighbour.get_state();
        Fixture {
            drive,
            guid: CString::new(md.guid.clone()).unwrap(),
            outputs: common::real_outputs(&md),
            md,
            location,
            reals,
            integers,
            booleans,
            unknown,
            foreign_blob,
            neighbour,
            neighbour_state,
            stray: Box::new(0),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// A sequence.

/// Counts over all sequences of an FMU.
#[derive(Default)]
struct Tally {
    calls: usize,
    /// Per function: how many answered fmi2OK, fmi2Warning, fmi2Discard, fmi2Error.
    statuses: HashMap<Call, [usize; 4]>,
    steps_ok: usize,
    /// Steps that had to succeed (good arguments, values near the defaults) and did.
    steps_nominal: usize,
    blobs_damaged: usize,
    slowest: (f64, u64),
}

struct Sequence<'a> {
    fx: &'a Fixture,
    rng: Rng,
    session: Session,
    name: String,
    now: Tracked,
    /// The live FMU states this instance handed out, by address.
    states: HashMap<usize, Tracked>,
    /// Their addresses in the order handed out: a pick among them follows the sequence's
    /// draws, not where the allocator put them (which differs between runs).
    handed: Vec<usize>,
    /// Addresses of states freed (until the FMU hands the address out again).
    stale: Vec<usize>,
    /// Intact serialized states of this instance and what they hold.
    blobs: Vec<(Vec<u8>, Tracked)>,
    /// Draw values far from the defaults.
    wild: bool,
    /// How often a call is drawn regardless of the state, and its arguments regardless of
    /// their validity.
    p_bad: f64,
    /// The calls so far and their answers (printed when the sequence fails).
    log: Vec<String>,
    tally: &'a mut Tally,
}

impl<'a> Sequence<'a> {
    fn is_allowed(&self, function: Call) -> bool {
        allowed(function) & self.now.st.bit() != 0
    }

    /// `expect` if `function` is allowed in the current state, else fmi2Error.
    fn expect(&self, function: Call, expect: Expect) -> Expect {
        if self.is_allowed(function) {
            expect
        } else {
            Expect::Is(ERROR)
        }
    }

    /// Checks the answer `status` of the call `what` of `function`, and what it logged; an
    /// fmi2Error moves the instance to the error state. Returns `status`.
    fn check(&mut self, function: Call, what: String, status: Status, expect: Expect) -> Status {
        let st = self.now.st;
        self.log.push(format!("{what} in {st:?} -> {status}"));
        let messages = self.session.recorder.take();
        assert_ne!(status, FATAL, "{what}: fmi2Fatal: {messages:?}");
        assert!(
            expect.admits(status),
            "{what} in {st:?}: status {status}, expected {expect:?}: {messages:?}"
        );
        if let Some(m) = messages.iter().find(|m| m.instance != self.name) {
            panic!("{what}: a message under another name: {m:?}");
        }
        if status == ERROR {
            assert!(
                messages
                    .iter()
                    .any(|m| m.status == ERROR && m.category == "logStatusError"),
                "{what}: fmi2Error without a logged error: {messages:?}"
            );
            self.now.st = St::Error;
        } else if let Some(m) = messages.iter().find(|m| m.status >= ERROR) {
            panic!("{what}: status {status} with an error logged: {m:?}");
        }
        if status == WARNING {
            assert!(
                messages
                    .iter()
                    .any(|m| m.status == WARNING && m.category == "logStatusWarning"),
                "{what}: fmi2Warning without a logged warning: {messages:?}"
            );
        }
        self.tally.calls += 1;
        let slot = [OK, WARNING, DISCARD, ERROR]
            .iter()
            .position(|&s| s == status)
            .unwrap();
        self.tally.statuses.entry(function).or_default()[slot] += 1;
        status
    }

    /// After a successful start, step or restore: every output finite.
    fn observe(&mut self, what: &str) {
        if !self.is_allowed(Call::GetReal) {
            return;
        }
        let outputs = &self.fx.outputs;
        let mut values = vec![f64::NAN; outputs.len()];
        let c = self.session.c;
        // SAFETY: a live component; arrays of the length passed.
        let status =
            unsafe { (fmi().get_real)(c, outputs.as_ptr(), outputs.len(), values.as_mut_ptr()) };
        self.check(
            Call::GetReal,
            format!("fmi2GetReal(every output) after {what}"),
            status,
            Expect::Is(OK),
        );
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            panic!("after {what}: output vr {} = {}", outputs[i], values[i]);
        }
    }

    /// Value references of `n` variables among `vars`, some unknown ones among them with
    /// probability `p_unknown`.
    fn references(&mut self, vars: &[usize], slot: usize, n: usize, p_unknown: f64) -> Vec<u32> {
        (0..n)
            .map(|_| {
                if vars.is_empty() || self.rng.chance(p_unknown) {
                    *self.rng.pick(&self.fx.unknown[slot])
                } else {
                    vars[self.rng.below(vars.len())] as u32
                }
            })
            .collect()
    }

    // -----------------------------------------------------------------------------------------
    // The calls.

    fn set_debug_logging(&mut self, valid: bool) {
        let on = self.rng.chance(0.5);
        let names = [
            c"logAll",
            c"logEvents",
            c"logStatusError",
            c"logStatusWarning",
        ];
        let mut list: Vec<*const c_char> = (0..self.rng.below(3))
            .map(|_| self.rng.pick(&names).as_ptr())
            .collect();
        let mut good = true;
        let mut array = list.as_ptr();
        if !valid {
            match self.rng.below(3) {
                0 => list.push(c"logNothing".as_ptr()),
                1 => list.push(null()),
                _ => array = null(),
            }
            array = if array.is_null() {
                null()
            } else {
                list.as_ptr()
            };
            good = false;
        }
        let n = if !valid && array.is_null() {
            2
        } else {
            list.len()
        };
        if valid && list.is_empty() && self.rng.chance(0.5) {
            array = null();
        }
        let expect = self.expect(
            Call::SetDebugLogging,
            Expect::Is(if good { OK } else { ERROR }),
        );
        // SAFETY: a live component; `n` entries of `array` (or NULL, refused for n > 0).
        let status =
            unsafe { (fmi().set_debug_logging)(self.session.c, c_int::from(on), n, array) };
        self.check(
            Call::SetDebugLogging,
            format!("fmi2SetDebugLogging({on}, {n} categories, valid {good})"),
            status,
            expect,
        );
    }

    fn setup_experiment(&mut self, valid: bool) {
        let rng = &mut self.rng;
        let tolerance_defined = rng.chance(0.5);
        let stop_defined = rng.chance(0.5);
        let mut tolerance = *rng.pick(&[1e-6, 1e-3]);
        let mut start = *rng.pick(&[0.0, 0.0, 0.5, -3.0, 1e3, 1e9]);
        let mut stop = start + *rng.pick(&[1.0, 1.0, 0.01, 0.0, 1e6]);
        let mut good = true;
        if !valid {
            match rng.below(3) {
                0 if tolerance_defined => {
                    tolerance = *rng.pick(&[0.0, -1e-3, f64::NAN, f64::INFINITY])
                }
                1 if stop_defined => stop = *rng.pick(&[start - 1.0, f64::NAN, f64::INFINITY]),
                _ => start = *rng.pick(&[f64::NAN, f64::INFINITY, f64::NEG_INFINITY]),
            }
            good = (!tolerance_defined || (tolerance.is_finite() && tolerance > 0.0))
                && start.is_finite()
                && (!stop_defined || (stop.is_finite() && stop >= start));
        }
        let expect = self.expect(
            Call::SetupExperiment,
            Expect::Is(if good { OK } else { ERROR }),
        );
        // SAFETY: a live component.
        let status = unsafe {
            (fmi().setup_experiment)(
                self.session.c,
                c_int::from(tolerance_defined),
                tolerance,
                start,
                c_int::from(stop_defined),
                stop,
            )
        };
        let what = format!(
            "fmi2SetupExperiment(tolerance {tolerance_defined} {tolerance:e}, start {start:e}, stop {stop_defined} {stop:e})"
        );
        if self.check(Call::SetupExperiment, what, status, expect) == OK {
            self.now.time = start;
            self.now.stop = stop_defined.then_some(stop);
            self.now.known = true;
        }
    }

    fn enter_initialization_mode(&mut self) {
        let expect = self.expect(Call::EnterInitializationMode, Expect::Is(OK));
        // SAFETY: a live component.
        let status = unsafe { (fmi().enter_initialization_mode)(self.session.c) };
        let what = "fmi2EnterInitializationMode".to_owned();
        if self.check(Call::EnterInitializationMode, what, status, expect) == OK {
            self.now.st = St::Initialization;
        }
    }

    fn exit_initialization_mode(&mut self) {
        let outcome = if self.now.nominal && self.now.known {
            Expect::OkOrWarning
        } else {
            Expect::Any
        };
        let expect = self.expect(Call::ExitInitializationMode, outcome);
        // SAFETY: a live component.
        let status = unsafe { (fmi().exit_initialization_mode)(self.session.c) };
        let what = format!("fmi2ExitInitializationMode (nominal {})", self.now.nominal);
        let status = self.check(Call::ExitInitializationMode, what, status, expect);
        if status == OK || status == WARNING {
            self.now.st = St::StepComplete;
            self.observe("fmi2ExitInitializationMode");
        }
    }

    fn terminate(&mut self) {
        let expect = self.expect(Call::Terminate, Expect::Is(OK));
        // SAFETY: a live component.
        let status = unsafe { (fmi().terminate)(self.session.c) };
        if self.check(Call::Terminate, "fmi2Terminate".into(), status, expect) == OK {
            self.now.st = St::Terminated;
        }
    }

    fn reset(&mut self) {
        let expect = self.expect(Call::Reset, Expect::Is(OK));
        // SAFETY: a live component.
        let status = unsafe { (fmi().reset)(self.session.c) };
        if self.check(Call::Reset, "fmi2Reset".into(), status, expect) == OK {
            self.now = Tracked::fresh();
        }
    }

    /// fmi2GetReal / fmi2GetInteger / fmi2GetBoolean / fmi2GetString of a few known and
    /// unknown value references, sometimes with a NULL array.
    fn get(&mut self, function: Call, valid: bool) {
        let (slot, known): (usize, Vec<usize>) = match function {
            Call::GetReal => (0, self.fx.reals.iter().map(|v| v.vr as usize).collect()),
            Call::GetInteger => (1, self.fx.integers.iter().map(|v| v.vr as usize).collect()),
            Call::GetBoolean => (2, self.fx.booleans.iter().map(|v| v.vr as usize).collect()),
            _ => (3, Vec::new()),
        };
        let n = self.rng.below(5);
        let vrs = self.references(&known, slot, n, if valid { 0.0 } else { 0.3 });
        let null_array = !valid && n > 0 && self.rng.chance(0.3);
        let good = !null_array && vrs.iter().all(|vr| known.contains(&(*vr as usize)));
        let expect = self.expect(function, Expect::Is(if good { OK } else { ERROR }));
        let c = self.session.c;
        let mut reals = vec![f64::NAN; n];
        let mut integers: Vec<c_int> = vec![-7; n];
        let mut strings: Vec<*const c_char> = vec![null(); n];
        let vr_ptr = if n == 0 && self.rng.chance(0.5) {
            null()
        } else {
            vrs.as_ptr()
        };
        // SAFETY: a live component; arrays of length n (or NULL: refused for n > 0).
        let status = unsafe {
            match function {
                Call::GetReal => {
                    let p = if null_array {
                        null_mut()
                    } else {
                        reals.as_mut_ptr()
                    };
                    (fmi().get_real)(c, vr_ptr, n, p)
                }
                Call::GetInteger => {
                    let p = if null_array {
                        null_mut()
                    } else {
                        integers.as_mut_ptr()
                    };
                    (fmi().get_integer)(c, vr_ptr, n, p)
                }
                Call::GetBoolean => {
                    let p = if null_array {
                        null_mut()
                    } else {
                        integers.as_mut_ptr()
                    };
                    (fmi().get_boolean)(c, vr_ptr, n, p)
                }
                _ => {
                    let p = if null_array {
                        null_mut()
                    } else {
                        strings.as_mut_ptr()
                    };
                    (fmi().get_string)(c, vr_ptr, n, p)
                }
            }
        };
        let what = format!("{function:?}(vr {vrs:?}, NULL values {null_array})");
        if self.check(function, what.clone(), status, expect) == OK {
            match function {
                Call::GetReal => assert!(
                    reals.iter().all(|v| v.is_finite()),
                    "{what}: fmi2OK with {reals:?}"
                ),
                Call::GetBoolean => assert!(
                    integers.iter().all(|&v| v == 0 || v == 1),
                    "{what}: fmi2OK with {integers:?}"
                ),
                Call::GetInteger => assert!(
                    integers.iter().all(|&v| v != -7),
                    "{what}: fmi2OK with {integers:?} unwritten"
                ),
                _ => {}
            }
        }
    }

    fn set_real(&mut self, valid: bool) {
        let drive = self.fx.drive;
        let n = 1 + self.rng.below(3);
        let st = self.now.st;
        let mut vrs = Vec::with_capacity(n);
        let mut values = Vec::with_capacity(n);
        let mut expect = Expect::Is(OK);
        let mut nominal = true;
        for _ in 0..n {
            let settable: Vec<&Var> = self
                .fx
                .reals
                .iter()
                .filter(|v| v.settable & st.bit() != 0)
                .collect();
            let var = if valid && !settable.is_empty() {
                settable[self.rng.below(settable.len())]
            } else if self.rng.chance(0.15) {
                vrs.push(*self.rng.pick(&self.fx.unknown[0]));
                values.push(1.0);
                expect = Expect::Is(ERROR);
                continue;
            } else {
                &self.fx.reals[self.rng.below(self.fx.reals.len())]
            };
            let draw = self.rng.below(10);
            let value = match (valid, self.wild) {
                _ if !valid && draw < 4 => var.invalid(&mut self.rng),
                (_, true) if draw < 5 => var.wild(&mut self.rng),
                _ => match var.nominal(drive, &mut self.rng) {
                    Some(v) => v,
                    None if self.wild => var.wild(&mut self.rng),
                    None => var.invalid(&mut self.rng),
                },
            };
            let this = if var.settable & st.bit() == 0 || var.refuses(value) {
                Expect::Is(ERROR)
            } else if var.nominal(drive, &mut Rng::new(0)).is_some()
                && self.is_nominal_value(var, value)
            {
                Expect::Is(OK)
            } else {
                nominal = false;
                Expect::OkOrError
            };
            expect = expect.and(this);
            vrs.push(var.vr);
            values.push(value);
        }
        let expect = self.expect(Call::SetReal, expect);
        let status = self.session.set_reals(&vrs, &values);
        let what = format!("fmi2SetReal(vr {vrs:?}, {values:?})");
        if self.check(Call::SetReal, what, status, expect) == OK && !nominal {
            self.now.nominal = false;
        }
    }

    /// Whether `value` is one [`Var::nominal`] draws for `var`. Numbers below 1e-15 in
    /// magnitude (other than 0) are not: there the outcome is the model's (the torque-driven
    /// FMU started at crank.speed0 = -1e-130, -1e-60 or -1e-30 rad/s fails its steps, at
    /// -1e-300 and -1e-20 it does not: its Newton test is relative to displacements of that
    /// size; see the README).
    fn is_nominal_value(&self, var: &Var, value: f64) -> bool {
        let drive = self.fx.drive;
        if value != 0.0 && value.abs() < 1e-15 {
            return false;
        }
        match (drive, var.name.as_str()) {
            (Drive::Angle, "crank.speed") | (Drive::Torque, "crank.speed0") => {
                (-70.0..70.0).contains(&value)
            }
            (Drive::Angle, "crank.angle") => false,
            (Drive::Angle, "crank.acceleration") => value == 0.0,
            (Drive::Torque, "crank.torque") => (-2.0..2.0).contains(&value),
            (Drive::Torque, "crank.angle0") => (-3.2..3.2).contains(&value),
            (Drive::Torque, "drive.inertia") => value == 0.0 || value == 0.025,
            (_, "damping.alpha") => (0.0..1.0).contains(&value),
            (_, "gravity.x" | "gravity.y") => (-9.81..9.81).contains(&value),
            (_, "solver.max_step") => [1e-4, 2e-4, 5e-5].contains(&value),
            _ if var.start != 0.0 => {
                let ratio = value / var.start;
                (0.99..1.01).contains(&ratio)
            }
            _ => value == 0.0,
        }
    }

    fn set_integer(&mut self, valid: bool) {
        let st = self.now.st;
        let var = &self.fx.integers[self.rng.below(self.fx.integers.len())];
        let (vr, settable) = if !valid && self.rng.chance(0.2) {
            (*self.rng.pick(&self.fx.unknown[1]), false)
        } else {
            (var.vr, var.settable & st.bit() != 0)
        };
        // mesh.elements_per_link takes 1..=512, model.level 0 (linear), 1 (stiffened) and 2
        // (exact) in both drives, solver.integrator 0 (Newmark), 1 (generalized-alpha) and 2
        // (automatic).
        let (range, good, bad): (std::ops::RangeInclusive<i32>, &[i32], &[i32]) =
            match var.name.as_str() {
                "model.level" => (0..=2, &[0, 0, 1, 2], &[-1, 3, i32::MAX, i32::MIN, 0, 1]),
                "solver.integrator" => (0..=2, &[0, 1, 2], &[-1, 3, i32::MAX, i32::MIN, 0, 2]),
                _ => (
                    1..=512,
                    &[1, 1, 1, 2],
                    &[0, -1, 513, i32::MAX, i32::MIN, 1, 2],
                ),
            };
        let value = *self.rng.pick(if valid { good } else { bad });
        let expect = if !settable || !range.contains(&value) {
            Expect::Is(ERROR)
        } else {
            Expect::Is(OK)
        };
        let expect = self.expect(Call::SetInteger, expect);
        let status = self.session.set_integer(vr, value);
        self.check(
            Call::SetInteger,
            format!("fmi2SetInteger(vr {vr}, {value})"),
            status,
            expect,
        );
    }

    fn set_boolean(&mut self, valid: bool) {
        let st = self.now.st;
        let var = &self.fx.booleans[self.rng.below(self.fx.booleans.len())];
        let (vr, settable) = if !valid && self.rng.chance(0.2) {
            (*self.rng.pick(&self.fx.unknown[2]), false)
        } else {
            (var.vr, var.settable & st.bit() != 0)
        };
        // init.steady_state = true computes a periodic start: rare (its work is bounded, but
        // large at a slow crank).
        let truth = if var.name == "init.steady_state" {
            self.rng.chance(0.05)
        } else {
            self.rng.chance(0.5)
        };
        let value: c_int = if truth {
            *self.rng.pick(&[1, 2, -1])
        } else {
            0
        };
        let expect = self.expect(
            Call::SetBoolean,
            Expect::Is(if settable { OK } else { ERROR }),
        );
        // SAFETY: a live component; arrays of length 1.
        let status = unsafe { (fmi().set_boolean)(self.session.c, &vr, 1, &value) };
        if self.check(
            Call::SetBoolean,
            format!("fmi2SetBoolean(vr {vr}, {value})"),
            status,
            expect,
        ) == OK
            && truth
        {
            self.now.nominal = false;
        }
    }

    fn set_string(&mut self) {
        let n = self.rng.below(3);
        let vrs: Vec<u32> = (0..n)
            .map(|_| *self.rng.pick(&self.fx.unknown[3]))
            .collect();
        let values: Vec<*const c_char> = (0..n)
            .map(|_| {
                if self.rng.chance(0.5) {
                    c"text".as_ptr()
                } else {
                    null()
                }
            })
            .collect();
        // No String variable: any value reference is unknown.
        let expect = self.expect(Call::SetString, Expect::Is(if n == 0 { OK } else { ERROR }));
        // SAFETY: a live component; arrays of length n.
        let status =
            unsafe { (fmi().set_string)(self.session.c, vrs.as_ptr(), n, values.as_ptr()) };
        self.check(
            Call::SetString,
            format!("fmi2SetString(vr {vrs:?})"),
            status,
            expect,
        );
    }

    // -----------------------------------------------------------------------------------------
    // FMU states.

    /// A state pointer to pass: one of this instance's (if `own` and there is one), else a
    /// freed one, the neighbour's, a stray address or NULL. Whether it is one of ours.
    fn state_pointer(&mut self, own: bool) -> (*mut c_void, bool) {
        if own && !self.states.is_empty() {
            return (*self.rng.pick(&self.handed) as *mut c_void, true);
        }
        let stray = &*self.fx.stray as *const u64 as usize;
        // The draws do not depend on how many freed addresses the allocator has handed out
        // again (that differs between runs): a freed one is drawn as one choice, a stray
        // address standing in where none is left.
        let which = self.rng.below(5);
        let among = self.rng.next_u64() as usize;
        let pointer = match which {
            0 => self.fx.neighbour_state as usize,
            1 => stray,
            2 => 0,
            3 => 0x1000,
            _ if self.stale.is_empty() => stray,
            _ => self.stale[among % self.stale.len()],
        };
        (pointer as *mut c_void, false)
    }

    /// A handle the FMU has just handed out: no longer stale.
    fn handed_out(&mut self, handle: *mut c_void, tracked: Tracked) {
        let address = handle as usize;
        assert!(!handle.is_null(), "a NULL state handed out with fmi2OK");
        self.stale.retain(|&a| a != address);
        self.handed.retain(|&a| a != address);
        self.handed.push(address);
        self.states.insert(address, tracked);
    }

    fn get_fmu_state(&mut self, valid: bool) {
        let overwrite = self.rng.chance(0.3);
        let (mut target, ours) = if overwrite || !valid {
            self.state_pointer(valid)
        } else {
            (null_mut(), false)
        };
        let before = target;
        let null_variable = !valid && self.rng.chance(0.2);
        let good = !null_variable && (target.is_null() || ours);
        let expect = self.expect(Call::GetFmuState, Expect::Is(if good { OK } else { ERROR }));
        let variable: *mut *mut c_void = if null_variable {
            null_mut()
        } else {
            &mut target
        };
        // SAFETY: a live component and a state variable (or NULL, refused).
        let status = unsafe { (fmi().get_fmu_state)(self.session.c, variable) };
        let what = format!("fmi2GetFMUstate({before:p}, NULL variable {null_variable})");
        if self.check(Call::GetFmuState, what.clone(), status, expect) == OK {
            if ours {
                assert_eq!(target, before, "{what}: overwritten in place");
            }
            let tracked = Tracked {
                intact: true,
                ..self.now
            };
            self.handed_out(target, tracked);
        } else {
            assert_eq!(target, before, "{what}: the variable is left alone");
        }
    }

    fn set_fmu_state(&mut self, valid: bool) {
        let own = valid || self.rng.chance(0.5);
        let (handle, ours) = self.state_pointer(own);
        let saved = ours.then(|| self.states[&(handle as usize)]);
        let outcome = match saved {
            None => Expect::Is(ERROR),
            // A damaged state, or one taken in the error state (after a failed step its
            // model state may be the one that failed): the model decides.
            Some(s) if !s.intact || s.st == St::Error => Expect::OkOrError,
            Some(_) => Expect::Is(OK),
        };
        let expect = self.expect(Call::SetFmuState, outcome);
        let status = self.session.set_state(handle);
        let what = format!("fmi2SetFMUstate({handle:p}, {saved:?})");
        if self.check(Call::SetFmuState, what, status, expect) == OK {
            let saved = saved.unwrap();
            self.now = Tracked {
                intact: true,
                ..saved
            };
            if !saved.intact {
                self.now.known = false;
                self.now.nominal = false;
            }
            self.observe("fmi2SetFMUstate");
        }
    }

    fn free_fmu_state(&mut self, valid: bool) {
        let (mut handle, ours) = self.state_pointer(valid);
        let before = handle;
        let null_variable = !valid && self.rng.chance(0.2);
        // FMI 2.0.4, fmi2FreeFMUstate: "If a null pointer is provided, the call is ignored".
        let good = null_variable || ours || handle.is_null();
        let expect = self.expect(
            Call::FreeFmuState,
            Expect::Is(if good { OK } else { ERROR }),
        );
        let variable: *mut *mut c_void = if null_variable {
            null_mut()
        } else {
            &mut handle
        };
        // SAFETY: a live component and a state variable (or NULL, refused).
        let status = unsafe { (fmi().free_fmu_state)(self.session.c, variable) };
        let what = format!("fmi2FreeFMUstate({before:p}, NULL variable {null_variable})");
        if self.check(Call::FreeFmuState, what.clone(), status, expect) == OK && !null_variable {
            assert!(handle.is_null(), "{what}: the variable is set to NULL");
            if ours {
                self.states.remove(&(before as usize));
                self.handed.retain(|&a| a != before as usize);
                self.stale.push(before as usize);
            }
        }
        if status != OK || null_variable {
            assert_eq!(handle, before, "{what}: the variable is left alone");
        }
    }

    fn serialized_size(&mut self, handle: *mut c_void) -> Option<usize> {
        let mut size = 0usize;
        // SAFETY: a live component and a state of it.
        let status =
            unsafe { (fmi().serialized_fmu_state_size)(self.session.c, handle, &mut size) };
        (status == OK).then_some(size)
    }

    fn serialized_fmu_state_size(&mut self, valid: bool) {
        let (handle, ours) = self.state_pointer(valid);
        let null_size = !valid && self.rng.chance(0.2);
        let expect = self.expect(
            Call::SerializedFmuStateSize,
            Expect::Is(if ours && !null_size { OK } else { ERROR }),
        );
        let mut size = 0usize;
        let size_ptr: *mut usize = if null_size { null_mut() } else { &mut size };
        // SAFETY: a live component; `size_ptr` NULL (refused) or a variable.
        let status = unsafe { (fmi().serialized_fmu_state_size)(self.session.c, handle, size_ptr) };
        let what = format!("fmi2SerializedFMUstateSize({handle:p}, NULL size {null_size})");
        if self.check(Call::SerializedFmuStateSize, what.clone(), status, expect) == OK {
            assert!(size > 16, "{what}: {size} bytes");
        }
    }

    fn serialize_fmu_state(&mut self, valid: bool) {
        let (handle, ours) = self.state_pointer(valid);
        // The size from the FMU when the state is ours and allowed (a call of its own).
        let exact = if ours && self.is_allowed(Call::SerializedFmuStateSize) {
            let size = self.serialized_size(handle).expect("size of an own state");
            self.check(
                Call::SerializedFmuStateSize,
                format!("fmi2SerializedFMUstateSize({handle:p})"),
                OK,
                Expect::Is(OK),
            );
            Some(size)
        } else {
            None
        };
        let size = match exact {
            Some(size) if valid => size,
            Some(size) => *self.rng.pick(&[size - 1, size + 1, 0, size]),
            None => 3000,
        };
        let null_buffer = !valid && size > 0 && self.rng.chance(0.2);
        let good = exact == Some(size) && !null_buffer;
        let expect = self.expect(
            Call::SerializeFmuState,
            Expect::Is(if good { OK } else { ERROR }),
        );
        let mut buffer = vec![0u8; size];
        let pointer: *mut c_char = if null_buffer {
            null_mut()
        } else {
            buffer.as_mut_ptr().cast()
        };
        // SAFETY: a live component; `size` writable bytes (or NULL, refused).
        let status = unsafe { (fmi().serialize_fmu_state)(self.session.c, handle, pointer, size) };
        let what = format!("fmi2SerializeFMUstate({handle:p}, {size} bytes, NULL {null_buffer})");
        if self.check(Call::SerializeFmuState, what, status, expect) == OK {
            let tracked = self.states[&(handle as usize)];
            if tracked.intact {
                if self.blobs.len() >= 4 {
                    self.blobs.remove(0);
                }
                self.blobs.push((buffer, tracked));
            }
        }
    }

    fn deserialize_fmu_state(&mut self, valid: bool) {
        // The bytes: an intact blob of this instance, a damaged copy, the other FMU's, or
        // garbage.
        let (bytes, tracked): (Vec<u8>, Option<Tracked>) =
            if !self.blobs.is_empty() && (valid || self.rng.chance(0.5)) {
                let (blob, tracked) = self.blobs[self.rng.below(self.blobs.len())].clone();
                if valid && self.rng.chance(0.6) {
                    (blob, Some(tracked))
                } else {
                    self.tally.blobs_damaged += 1;
                    let (damaged, _) = common::mutate_blob(&mut self.rng, &blob);
                    let decoded = FmuState::decode(&damaged).ok().filter(|s| {
                        s.guid() == self.fx.md.guid
                            && s.model_identifier() == self.fx.md.model_identifier
                    });
                    let tracked = decoded.map(|s| Tracked {
                        st: St::from_saved(s.state()),
                        time: s.time(),
                        known: false,
                        nominal: false,
                        intact: false,
                        ..tracked
                    });
                    (damaged, tracked)
                }
            } else if self.rng.chance(0.5) {
                (self.fx.foreign_blob.clone(), None)
            } else {
                let n = self.rng.below(64);
                ((0..n).map(|_| self.rng.next_u64() as u8).collect(), None)
            };
        let overwrite = self.rng.chance(0.3);
        let own = valid || self.rng.chance(0.5);
        let (mut target, ours) = if overwrite {
            self.state_pointer(own)
        } else {
            (null_mut(), false)
        };
        let before = target;
        let null_variable = !valid && self.rng.chance(0.1);
        let null_bytes = !valid && !bytes.is_empty() && self.rng.chance(0.1);
        let good = tracked.is_some() && !null_variable && !null_bytes && (target.is_null() || ours);
        let expect = self.expect(
            Call::DeserializeFmuState,
            Expect::Is(if good { OK } else { ERROR }),
        );
        let variable: *mut *mut c_void = if null_variable {
            null_mut()
        } else {
            &mut target
        };
        let pointer: *const c_char = if null_bytes {
            null()
        } else {
            bytes.as_ptr().cast()
        };
        // SAFETY: a live component; `bytes.len()` readable bytes (or NULL, refused); a state
        // variable (or NULL, refused).
        let status = unsafe {
            (fmi().deserialize_fmu_state)(self.session.c, pointer, bytes.len(), variable)
        };
        let what = format!(
            "fmi2DeSerializeFMUstate({} bytes, decodes {}, into {before:p}, NULL {null_bytes} {null_variable})",
            bytes.len(),
            tracked.is_some()
        );
        if self.check(Call::DeserializeFmuState, what.clone(), status, expect) == OK {
            if ours {
                assert_eq!(target, before, "{what}: overwritten in place");
            }
            self.handed_out(target, tracked.unwrap());
        } else if !null_variable {
            assert_eq!(target, before, "{what}: the variable is left alone");
        }
    }

    // -----------------------------------------------------------------------------------------
    // Derivatives, steps, status.

    fn get_directional_derivative(&mut self, valid: bool) {
        // A valid call: any Real output against any Real input (the derivatives themselves:
        // tests/fmi_derivatives.rs), answered once the model is initialized; else a fixed
        // parameter as the known, which is no known of a co-simulation directional
        // derivative: fmi2Error wherever the call is allowed.
        let inputs: Vec<u32> = self
            .fx
            .md
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Input && v.variable_type == VariableType::Real)
            .map(|v| v.value_reference)
            .collect();
        let (unknown, known) = if valid {
            (*self.rng.pick(&self.fx.outputs), *self.rng.pick(&inputs))
        } else {
            let parameter = self.fx.reals.iter().find(|v| v.settable == I | N).unwrap();
            (self.fx.outputs[0], parameter.vr)
        };
        let seed = [self.rng.uniform(-2.0, 2.0)];
        let now = self.now;
        let expect = match now.st {
            _ if !valid => Expect::Is(ERROR),
            St::StepComplete | St::Terminated if now.nominal && now.known && now.intact => {
                Expect::Is(OK)
            }
            // Far from the defaults a point of the crank angle's differences may not
            // assemble (a dead point), and the error state may have been entered before the
            // model was initialized.
            St::StepComplete | St::Terminated | St::Error => Expect::OkOrError,
            // Initialization Mode: the initial unknowns depend on every parameter through the
            // start, so the FMU provides derivatives only after it (README); before it, no model.
            _ => Expect::Is(ERROR),
        };
        let expect = self.expect(Call::GetDirectionalDerivative, expect);
        let mut result = [f64::NAN];
        // SAFETY: a live component; arrays of length 1.
        let status = unsafe {
            (fmi().get_directional_derivative)(
                self.session.c,
                &unknown,
                1,
                &known,
                1,
                seed.as_ptr(),
                result.as_mut_ptr(),
            )
        };
        let what = format!("fmi2GetDirectionalDerivative(vr {unknown} / vr {known})");
        if self.check(Call::GetDirectionalDerivative, what.clone(), status, expect) == OK {
            assert!(result[0].is_finite(), "{what}: fmi2OK with {}", result[0]);
        } else {
            assert!(
                result[0].is_nan(),
                "{what}: refused but wrote {}",
                result[0]
            );
        }
    }

    fn set_real_input_derivatives(&mut self, valid: bool) {
        let drive = self.fx.drive;
        let inputs: Vec<&Var> = self
            .fx
            .reals
            .iter()
            .filter(|v| v.settable == I | N | C && v.name.starts_with("crank."))
            .collect();
        let var = inputs[self.rng.below(inputs.len())];
        // The orders the FMU interpolates (README: canInterpolateInputs): angle 1 and 2,
        // speed 1; torque 1.
        let supported = |name: &str, order: c_int| match (drive, name) {
            (Drive::Angle, "crank.angle") => order == 1 || order == 2,
            (Drive::Angle, "crank.speed") | (Drive::Torque, "crank.torque") => order == 1,
            _ => false,
        };
        let (vr, is_input) = if !valid && self.rng.chance(0.2) {
            let other = &self.fx.reals[self.rng.below(self.fx.reals.len())];
            (other.vr, inputs.iter().any(|v| v.vr == other.vr))
        } else {
            (var.vr, true)
        };
        let name = &self.fx.reals.iter().find(|v| v.vr == vr).unwrap().name;
        let order: c_int = if valid {
            *self.rng.pick(&[1, 1, 2])
        } else {
            *self.rng.pick(&[0, -1, 3, 1, 2, c_int::MAX])
        };
        let value = if valid {
            self.rng.uniform(-10.0, 10.0)
        } else {
            *self.rng.pick(&[f64::NAN, f64::INFINITY, 1e300, 0.0])
        };
        // The angle's derivatives are a crank speed (at most 1e4 rad/s) and acceleration, the
        // speed's an acceleration (at most 1e8 rad/s^2); the torque's rate is free.
        let bound = match (name.as_str(), order) {
            ("crank.angle", 1) => 1e4,
            ("crank.angle" | "crank.speed", _) => 1e8,
            _ => f64::INFINITY,
        };
        let good = is_input && supported(name, order) && value.is_finite() && value.abs() <= bound;
        let expect = self.expect(
            Call::SetRealInputDerivatives,
            Expect::Is(if good { OK } else { ERROR }),
        );
        // SAFETY: a live component; arrays of length 1.
        let status =
            unsafe { (fmi().set_real_input_derivatives)(self.session.c, &vr, 1, &order, &value) };
        let what = format!("fmi2SetRealInputDerivatives({name}, order {order}, {value:e})");
        if self.check(Call::SetRealInputDerivatives, what, status, expect) == OK {
            self.now.nominal = false;
        }
    }

    fn get_real_output_derivatives(&mut self) {
        let vr = self.fx.outputs[self.rng.below(self.fx.outputs.len())];
        let order: c_int = 1;
        let mut value = f64::NAN;
        // maxOutputDerivativeOrder="0": fmi2Error where allowed.
        // SAFETY: a live component; arrays of length 1.
        let status = unsafe {
            (fmi().get_real_output_derivatives)(self.session.c, &vr, 1, &order, &mut value)
        };
        self.check(
            Call::GetRealOutputDerivatives,
            format!("fmi2GetRealOutputDerivatives(vr {vr})"),
            status,
            Expect::Is(ERROR),
        );
    }

    fn do_step(&mut self, valid: bool) {
        let rng = &mut self.rng;
        let now = self.now;
        let tolerance = time_tolerance(now.time);
        // The communication point: the current time (or within its tolerance), else off.
        let (current, good_point) = if valid || rng.chance(0.6) {
            let jitter = *rng.pick(&[0.0, 0.0, 0.0, 0.1, -0.1]) * tolerance;
            (now.time + jitter, true)
        } else {
            let off = *rng.pick(&[10.0, -10.0, 1e6, -1e9]) * tolerance + 0.5;
            (
                *rng.pick(&[now.time + off, f64::NAN, f64::INFINITY, -f64::INFINITY]),
                false,
            )
        };
        // The step size: an ordinary one, a tiny or large legal one, or an invalid one.
        let (h, ordinary, good_size) = if valid || rng.chance(0.6) {
            if rng.chance(0.9) {
                (10f64.powf(rng.uniform(-5.0, -2.3)), true, true)
            } else {
                (*rng.pick(&[5e-324, 1e-300, 1e-12, 0.02]), false, true)
            }
        } else {
            let h = *rng.pick(&[0.0, -0.0, -1e-3, f64::NAN, f64::INFINITY, -f64::INFINITY]);
            (h, false, false)
        };
        let huge = !valid && rng.chance(0.1);
        let h = if huge { 1e300 } else { h };
        let no_prior = c_int::from(rng.chance(0.5));
        let end = current + h;
        let past_stop = now.stop.map(|stop| {
            let margin = time_tolerance(stop);
            if end > stop + 4.0 * margin {
                Some(true)
            } else if end <= stop + 0.5 * margin {
                Some(false)
            } else {
                None
            }
        });
        let outcome = if !now.known {
            Expect::Any
        } else if !good_point || !good_size || huge || past_stop == Some(Some(true)) {
            // A step of 1e300 s is past any stop time, or needs more than 1e9 sub-steps.
            Expect::Is(ERROR)
        } else if past_stop == Some(None) {
            Expect::Any
        } else if ordinary && now.nominal {
            Expect::OkOrWarning
        } else {
            Expect::Any
        };
        let expect = self.expect(Call::DoStep, outcome);
        let status = self.session.step(current, h);
        let _ = no_prior;
        let what = format!(
            "fmi2DoStep({current:e}, {h:e}) at t = {:e} (stop {:?}, known {}, nominal {})",
            now.time, now.stop, now.known, now.nominal
        );
        let status = self.check(Call::DoStep, what, status, expect);
        if status == OK || status == WARNING {
            self.tally.steps_ok += 1;
            self.tally.steps_nominal += usize::from(expect == Expect::OkOrWarning);
            self.now.time = end;
            if h < 1e-9 {
                // Newmark's acceleration update divides by h^2: after a step this short the
                // round-off of the state is amplified (a 1e-12 s step of the angle-driven
                // FMU at 60 rad/s makes the next 1 ms step warn of a deflection past 10 % of a
                // link), so what follows is the model's.
                self.now.nominal = false;
            }
            self.observe("fmi2DoStep");
        }
    }

    fn cancel_step(&mut self) {
        // SAFETY: a live component.
        let status = unsafe { (fmi().cancel_step)(self.session.c) };
        self.check(
            Call::CancelStep,
            "fmi2CancelStep".into(),
            status,
            Expect::Is(ERROR),
        );
    }

    /// The five status queries with a valid or invalid kind, sometimes a NULL value.
    fn status_query(&mut self, function: Call, valid: bool) {
        let kind: c_int = if valid {
            self.rng.below(4) as c_int
        } else {
            *self.rng.pick(&[-1, 4, 99, 0, 2, 3])
        };
        let null_value = !valid && self.rng.chance(0.2);
        let known_kind = (0..4).contains(&kind);
        // Which kind has a value: fmi2LastSuccessfulTime (Real), fmi2Terminated (Boolean);
        // the others are fmi2Discard (the FMU is synchronous).
        let answer = match (function, kind) {
            _ if null_value || !known_kind => ERROR,
            (Call::GetRealStatus, 2) | (Call::GetBooleanStatus, 3) => OK,
            _ => DISCARD,
        };
        let expect = self.expect(function, Expect::Is(answer));
        let c = self.session.c;
        let mut real = f64::NAN;
        let mut integer: c_int = -7;
        let mut string: *const c_char = null();
        // SAFETY: a live component; value variables (or NULL, refused).
        let status = unsafe {
            match function {
                Call::GetStatus => {
                    let p = if null_value {
                        null_mut()
                    } else {
                        &mut integer as *mut c_int
                    };
                    (fmi().get_status)(c, kind, p)
                }
                Call::GetRealStatus => {
                    let p = if null_value {
                        null_mut()
                    } else {
                        &mut real as *mut f64
                    };
                    (fmi().get_real_status)(c, kind, p)
                }
                Call::GetIntegerStatus => {
                    let p = if null_value {
                        null_mut()
                    } else {
                        &mut integer as *mut c_int
                    };
                    (fmi().get_integer_status)(c, kind, p)
                }
                Call::GetBooleanStatus => {
                    let p = if null_value {
                        null_mut()
                    } else {
                        &mut integer as *mut c_int
                    };
                    (fmi().get_boolean_status)(c, kind, p)
                }
                _ => {
                    let p = if null_value {
                        null_mut()
                    } else {
                        &mut string as *mut *const c_char
                    };
                    (fmi().get_string_status)(c, kind, p)
                }
            }
        };
        let what = format!("{function:?}(kind {kind}, NULL value {null_value})");
        if self.check(function, what.clone(), status, expect) == OK {
            match function {
                Call::GetRealStatus if self.now.known => assert_eq!(
                    real.to_bits(),
                    self.now.time.to_bits(),
                    "{what}: the last successful time"
                ),
                Call::GetRealStatus => assert!(real.is_finite(), "{what}: {real}"),
                _ => assert_eq!(integer, 0, "{what}: fmi2Terminated is false"),
            }
        }
    }

    /// One call, drawn: with probability 1 - `p_bad` among the functions allowed in the
    /// current state (then with valid arguments with probability 1 - `p_bad`), the one that
    /// moves the run on (set up and initialize, start: three times as often as its weight;
    /// step: five times), and out of the error state a way back (reset, restore) half the time; else any
    /// function with any arguments.
    fn one_call(&mut self) {
        let guided = !self.rng.chance(self.p_bad);
        let st = self.now.st;
        let onward = |f: Call| match st {
            St::Instantiated => f == Call::SetupExperiment || f == Call::EnterInitializationMode,
            St::Initialization => f == Call::ExitInitializationMode,
            St::StepComplete => f == Call::DoStep,
            _ => false,
        };
        let back = st == St::Error && guided && self.rng.chance(0.5);
        let candidates: Vec<(Call, usize)> = WEIGHTS
            .iter()
            .filter(|&&(f, _)| !guided || allowed(f) & st.bit() != 0)
            .filter(|&&(f, _)| !back || f == Call::Reset || f == Call::SetFmuState)
            .map(|&(f, w)| match (guided && onward(f), f) {
                (true, Call::DoStep) => (f, 5 * w),
                (true, _) => (f, 3 * w),
                _ => (f, w),
            })
            .collect();
        let total: usize = candidates.iter().map(|c| c.1).sum();
        let mut draw = self.rng.below(total);
        let function = candidates
            .iter()
            .find(|&&(_, w)| {
                let hit = draw < w;
                draw = draw.saturating_sub(w);
                hit
            })
            .unwrap()
            .0;
        let valid = guided && !self.rng.chance(self.p_bad);
        match function {
            Call::SetDebugLogging => self.set_debug_logging(valid),
            Call::SetupExperiment => self.setup_experiment(valid),
            Call::EnterInitializationMode => self.enter_initialization_mode(),
            Call::ExitInitializationMode => self.exit_initialization_mode(),
            Call::Terminate => self.terminate(),
            Call::Reset => self.reset(),
            Call::GetReal | Call::GetInteger | Call::GetBoolean | Call::GetString => {
                self.get(function, valid)
            }
            Call::SetReal => self.set_real(valid),
            Call::SetInteger => self.set_integer(valid),
            Call::SetBoolean => self.set_boolean(valid),
            Call::SetString => self.set_string(),
            Call::GetFmuState => self.get_fmu_state(valid),
            Call::SetFmuState => self.set_fmu_state(valid),
            Call::FreeFmuState => self.free_fmu_state(valid),
            Call::SerializedFmuStateSize => self.serialized_fmu_state_size(valid),
            Call::SerializeFmuState => self.serialize_fmu_state(valid),
            Call::DeserializeFmuState => self.deserialize_fmu_state(valid),
            Call::GetDirectionalDerivative => self.get_directional_derivative(valid),
            Call::SetRealInputDerivatives => self.set_real_input_derivatives(valid),
            Call::GetRealOutputDerivatives => self.get_real_output_derivatives(),
            Call::DoStep => self.do_step(valid),
            Call::CancelStep => self.cancel_step(),
            Call::GetStatus
            | Call::GetRealStatus
            | Call::GetIntegerStatus
            | Call::GetBooleanStatus
            | Call::GetStringStatus => self.status_query(function, valid),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Instantiation and the whole sequence.

/// fmi2Instantiate with one bad argument: NULL is returned, with an error logged where there
/// is a logger.
fn failed_instantiation(fx: &Fixture, rng: &mut Rng) -> String {
    let wrong_guid = c"{00000000-0000-0000-0000-000000000000}";
    let not_a_folder = c"file:///no%20such%20folder/resources";
    let (name, fmu_type, guid, location): (Option<&CStr>, c_int, Option<&CStr>, Option<&CStr>) =
        match rng.below(8) {
            0 => (
                Some(c"bad"),
                CO_SIMULATION,
                Some(wrong_guid),
                Some(&fx.location),
            ),
            1 => (
                Some(c"bad"),
                MODEL_EXCHANGE,
                Some(&fx.guid),
                Some(&fx.location),
            ),
            2 => (Some(c"bad"), 7, Some(&fx.guid), Some(&fx.location)),
            3 => (None, CO_SIMULATION, Some(&fx.guid), Some(&fx.location)),
            4 => (
                Some(c"  "),
                CO_SIMULATION,
                Some(&fx.guid),
                Some(&fx.location),
            ),
            5 => (Some(c"bad"), CO_SIMULATION, None, Some(&fx.location)),
            6 => (Some(c"bad"), CO_SIMULATION, Some(&fx.guid), None),
            _ => (
                Some(c"bad"),
                CO_SIMULATION,
                Some(&fx.guid),
                Some(not_a_folder),
            ),
        };
    let what = format!("fmi2Instantiate({name:?}, type {fmu_type}, {guid:?}, {location:?})");
    let (session, messages) =
        Session::try_new_with(name, fmu_type, guid, location, false, rng.chance(0.5));
    assert!(session.is_none(), "{what}: instantiated");
    assert!(
        messages
            .iter()
            .any(|m| m.status == ERROR && m.text.starts_with("fmi2Instantiate: ")),
        "{what}: {messages:?}"
    );
    if rng.chance(0.2) {
        // No callbacks at all: NULL, and nobody to tell.
        // SAFETY: valid strings; NULL callbacks.
        let c = unsafe {
            (fmi().instantiate)(
                c"bad".as_ptr(),
                CO_SIMULATION,
                fx.guid.as_ptr(),
                fx.location.as_ptr(),
                null(),
                0,
                0,
            )
        };
        assert!(c.is_null(), "instantiated without callbacks");
    }
    what
}

/// Calls with a NULL component: fmi2Error, and fmi2FreeInstance(NULL) does nothing.
fn null_component_calls() {
    let c = null_mut();
    let mut value = 0.0;
    let mut state = null_mut();
    // SAFETY: NULL components are refused before anything is read.
    unsafe {
        assert_eq!((fmi().do_step)(c, 0.0, 1e-3, 0), ERROR);
        assert_eq!((fmi().get_real)(c, &0, 1, &mut value), ERROR);
        assert_eq!((fmi().setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0), ERROR);
        assert_eq!((fmi().get_fmu_state)(c, &mut state), ERROR);
        assert_eq!((fmi().reset)(c), ERROR);
        (fmi().free_instance)(c);
        assert_eq!(CStr::from_ptr((fmi().get_version)()), c"2.0");
        assert_eq!(CStr::from_ptr((fmi().get_types_platform)()), c"default");
    }
}

/// Sequence `seed` of the FMU of `fx`.
fn sequence(fx: &Fixture, seed: u64, tally: &mut Tally) {
    let mut rng = Rng::new(seed);
    let mut log = Vec::new();
    if rng.chance(0.15) {
        log.push(failed_instantiation(fx, &mut rng));
    }
    if rng.chance(0.05) {
        null_component_calls();
    }
    let name = format!("seq {seed:x}");
    let c_name = CString::new(name.clone()).unwrap();
    let visible = rng.chance(0.5);
    let logging_on = rng.chance(0.5);
    let (session, messages) = Session::try_new_with(
        Some(&c_name),
        CO_SIMULATION,
        Some(&fx.guid),
        Some(&fx.location),
        visible,
        logging_on,
    );
    let session = session.unwrap_or_else(|| panic!("fmi2Instantiate failed: {messages:?}"));
    assert!(messages.iter().all(|m| m.status < ERROR), "{messages:?}");
    let length = 10 + rng.below(70);
    let wild = rng.chance(0.4);
    let p_bad = *rng.pick(&[0.01, 0.03, 0.1, 0.3]);
    log.push(format!(
        "fmi2Instantiate(logging {logging_on}), {length} calls, wild {wild}, p_bad {p_bad}"
    ));
    let mut run = Sequence {
        fx,
        rng,
        session,
        name,
        now: Tracked::fresh(),
        states: HashMap::new(),
        handed: Vec::new(),
        stale: Vec::new(),
        blobs: Vec::new(),
        wild,
        p_bad,
        log,
        tally,
    };
    let result = catch_unwind(AssertUnwindSafe(|| {
        for _ in 0..length {
            run.one_call();
        }
        // Sometimes free the states, sometimes leave them to fmi2FreeInstance.
        if run.rng.chance(0.5) {
            let handles = run.handed.clone();
            for handle in handles {
                run.session.free_state(handle as *mut c_void);
            }
        }
    }));
    if let Err(panic) = result {
        eprintln!(
            "{:?} sequence with seed {seed:#x} failed (rerun it alone with KED_PROBE_SEED={seed:#x}); its calls:",
            fx.drive
        );
        for line in &run.log {
            eprintln!("  {line}");
        }
        resume_unwind(panic);
    }
}

fn run_sequences(drive: Drive) {
    let fx = Fixture::new(drive);
    let mut tally = Tally::default();
    let seeds: Vec<u64> = match std::env::var("KED_PROBE_SEED") {
        Ok(text) => {
            let text = text.trim();
            let seed = text
                .strip_prefix("0x")
                .map(|hex| u64::from_str_radix(hex, 16))
                .unwrap_or_else(|| text.parse())
                .unwrap_or_else(|e| panic!("KED_PROBE_SEED = {text:?}: {e}"));
            vec![seed]
        }
        Err(_) => {
            let count = ProbeScale::from_env().pick(2_000, 44_000);
            (0..count).map(|i| SEED ^ i).collect()
        }
    };
    let clock = std::time::Instant::now();
    for &seed in &seeds {
        let started = std::time::Instant::now();
        sequence(&fx, seed, &mut tally);
        let seconds = started.elapsed().as_secs_f64();
        if seconds > tally.slowest.0 {
            tally.slowest = (seconds, seed);
        }
    }
    let mut lines: Vec<String> = WEIGHTS
        .iter()
        .map(|(f, _)| {
            let [ok, warning, discard, error] = tally.statuses.get(f).copied().unwrap_or_default();
            format!("  {f:?}: {ok} ok, {warning} warning, {discard} discard, {error} error")
        })
        .collect();
    lines.sort();
    println!(
        "{drive:?}: {} sequences, {} calls ({} successful steps, {} of them nominal ones, {} damaged blobs) in {:.1} s; slowest sequence {:.2} s (seed {:#x})\n{}",
        seeds.len(),
        tally.calls,
        tally.steps_ok,
        tally.steps_nominal,
        tally.blobs_damaged,
        clock.elapsed().as_secs_f64(),
        tally.slowest.0,
        tally.slowest.1,
        lines.join("\n")
    );
    if seeds.len() > 100 {
        // Every function was reached in a state that allows it and answered there.
        for (f, _) in WEIGHTS {
            let [ok, warning, discard, _] = tally.statuses.get(&f).copied().unwrap_or_default();
            let answered = ok + warning + discard;
            let never_succeeds = matches!(f, Call::CancelStep | Call::GetRealOutputDerivatives);
            assert!(
                never_succeeds || answered > 0,
                "{drive:?}: {f:?} never answered other than fmi2Error"
            );
        }
        assert!(
            tally.steps_ok > seeds.len(),
            "{drive:?}: {} steps",
            tally.steps_ok
        );
    }
    // Keep the neighbour's state alive to the end (its pointer is a foreign one above).
    fx.neighbour.free_state(fx.neighbour_state);
}

#[test]
fn random_call_sequences_of_the_angle_driven_fmu() {
    run_sequences(Drive::Angle);
}

#[test]
fn random_call_sequences_of_the_torque_driven_fmu() {
    run_sequences(Drive::Torque);
}

// ---------------------------------------------------------------------------------------------
// Regressions of what the sequences found.

/// An instance of `drive` initialized at t = 0 (no stop time) after `parameters`, with the
/// crank turning at 60 rad/s.
fn started(drive: Drive, parameters: impl FnOnce(&Session, &ModelDescription)) -> Session {
    let md = description(drive);
    let (_, location) = resources();
    let (session, messages) =
        Session::try_new(c"regression", CO_SIMULATION, &md.guid, Some(&location));
    let session = session.unwrap_or_else(|| panic!("{messages:?}"));
    parameters(&session, &md);
    let speed = match drive {
        Drive::Angle => "crank.speed",
        Drive::Torque => "crank.speed0",
    };
    // SAFETY: a live component.
    unsafe {
        assert_eq!((fmi().setup_experiment)(session.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
        let vr = common::vr_in(&md, speed, VariableType::Real);
        assert_eq!(session.set_reals(&[vr], &[60.0]), OK);
        assert_eq!((fmi().exit_initialization_mode)(session.c), OK);
    }
    session
}

/// The bits of every output after each of `steps` steps of 1 ms from the current time.
fn bits(session: &Session, md: &ModelDescription, steps: usize) -> Vec<u64> {
    let outputs = common::real_outputs(md);
    let mut all = Vec::new();
    for _ in 0..steps {
        assert_eq!(session.step(session.time(), 1e-3), OK);
        all.extend(session.reals(&outputs).iter().map(|v| v.to_bits()));
    }
    all
}

/// A state restores bit for bit also when a parameter is a number that serde_json's default
/// (not correctly rounded) parsing reads one unit in the last place off: damping.beta =
/// 1.4e-4 * 1.3 = 0.00018199999999999998 (the FMU state carries the parameters as JSON; it
/// went on with beta one ulp off, and the rollback of the 8-thread probe differed).
#[test]
fn a_state_restores_its_parameters_bit_for_bit() {
    let beta = 1.4e-4 * 1.3;
    for drive in Drive::ALL {
        let md = description(drive);
        let beta_vr = common::vr_in(&md, "damping.beta", VariableType::Real);
        let session = started(drive, |s, _| {
            assert_eq!(s.set_reals(&[beta_vr], &[beta]), OK)
        });
        bits(&session, &md, 3);
        let state = session.get_state();
        let bytes = session.serialize(state);
        let first = bits(&session, &md, 3);
        assert_eq!(session.set_state(state), OK);
        assert_eq!(bits(&session, &md, 3), first, "{drive:?}: restored");
        let (status, copy) = session.deserialize(&bytes);
        assert_eq!(status, OK);
        assert_eq!(session.set_state(copy), OK);
        assert_eq!(session.reals(&[beta_vr])[0].to_bits(), beta.to_bits());
        assert_eq!(bits(&session, &md, 3), first, "{drive:?}: deserialized");
        session.free_state(copy);
        session.free_state(state);
    }
}

/// A state taken with inputs set that the model cannot start from (crank angle 1e7 rad,
/// acceleration -1e8 rad/s2, both at their bounds: accepted by fmi2SetReal) restores
/// after fmi2Reset too, as it does before: the restore rebuilt the model and computed a start
/// from the saved inputs, which failed ("the solution diverges at t = 0 s"), before setting
/// the saved state that replaces that start.
#[test]
fn a_state_with_inputs_the_model_cannot_start_from_restores_after_a_reset() {
    let md = description(Drive::Angle);
    let session = started(Drive::Angle, |_, _| {});
    let vr = |name: &str| common::vr_in(&md, name, VariableType::Real);
    bits(&session, &md, 2);
    let inputs = [vr("crank.angle"), vr("crank.acceleration")];
    assert_eq!(session.set_reals(&inputs, &[1e7, -1e8]), OK);
    let state = session.get_state();
    // SAFETY: a live component.
    assert_eq!(unsafe { (fmi().reset)(session.c) }, OK);
    let status = session.set_state(state);
    assert_eq!(status, OK, "{:?}", session.recorder.errors());
    assert_eq!(session.reals(&inputs), [1e7, -1e8]);
    assert!((session.time() - 2e-3).abs() < 1e-15);
    session.free_state(state);
}

/// The torque-driven FMU at rest under an input torque of the smallest normal number
/// (2.2250738585072014e-308 N m, legal) steps on: its Newton iteration converged to a relative
/// tolerance that subnormal increments cannot meet, and every step failed "even in sub-steps
/// of 1/4096 of the step" (1e-300 N m and 0 N m were fine).
#[test]
fn a_torque_of_the_smallest_normal_number_steps_on() {
    let md = description(Drive::Torque);
    let (_, location) = resources();
    let (session, messages) =
        Session::try_new(c"tiny torque", CO_SIMULATION, &md.guid, Some(&location));
    let session = session.unwrap_or_else(|| panic!("{messages:?}"));
    // SAFETY: a live component.
    unsafe {
        assert_eq!((fmi().setup_experiment)(session.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
        assert_eq!((fmi().exit_initialization_mode)(session.c), OK);
    }
    let torque = common::vr_in(&md, "crank.torque", VariableType::Real);
    assert_eq!(session.set_reals(&[torque], &[f64::MIN_POSITIVE]), OK);
    for _ in 0..3 {
        let status = session.step(session.time(), 1.87e-3);
        assert_eq!(status, OK, "{:?}", session.recorder.errors());
    }
    let outputs = session.reals(&common::real_outputs(&md));
    assert!(outputs.iter().all(|v| v.is_finite()));
}
