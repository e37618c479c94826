//! Thread isolation through the C ABI of the built `libked_fmu.so` (issue 11): 8 threads at
//! once, each with an angle-driven and a torque-driven instance of the benchmark FMU of its
//! own parameters (crank speed, damping, input torque), stepping them in turn and saving,
//! serializing, restoring and deserializing their FMU states, give bit for bit the outputs,
//! serialized states and log counts of the same runs done one after another in one thread;
//! each instance logs under its own name only, and each rollback repeats its first pass.
//!
//! 300 steps of 1 ms per instance; 30,000 with `KED_PROBE_SCALE=full`
//! (`scripts/probe-long.sh`, which also runs this binary under valgrind's memcheck and
//! helgrind). Everything shared by the threads (the loaded library, the resources folder, the
//! value references) is made before they start, so that the threads share no mutable memory
//! of the test and helgrind sees the library's behaviour only.
//!
//! The logger takes six fixed parameters; see `tests/fmi_abi.rs` for why, and why the file is
//! compiled out on Apple AArch64.
#![cfg(not(all(target_vendor = "apple", target_arch = "aarch64")))]
#![allow(unsafe_code)]

mod common;

use std::ffi::{CString, c_void};

use common::{CO_SIMULATION, H, OK, ProbeScale, Session, fmi, resources};
use ked_fmu::fmi2::slave::{ModelDescription, VariableType};
use ked_fmu::fmu::{Drive, export};
use ked_fmu::mechanism::Mechanism;

/// Number of threads, and of instances of each FMU.
const THREADS: usize = 8;

/// What every thread reads: GUIDs, value references and the resources URI, made before the
/// threads start.
struct Fixture {
    location: CString,
    angle: Variant,
    torque: Variant,
}

/// One FMU variant's GUID and value references.
struct Variant {
    drive: Drive,
    guid: String,
    /// Every Real output.
    outputs: Vec<u32>,
    /// Angle drive: crank.angle, crank.speed, crank.acceleration; torque drive: crank.torque.
    inputs: Vec<u32>,
    beta: u32,
    /// Torque drive: crank.speed0, drive.inertia.
    start: Vec<u32>,
}

impl Variant {
    fn new(drive: Drive) -> Variant {
        let md: ModelDescription = export::description(
            &Mechanism::four_bar_benchmark(),
            drive,
            drive.model_identifier(),
        );
        let vr = |name: &str| common::vr_in(&md, name, VariableType::Real);
        let (inputs, start) = match drive {
            Drive::Angle => (
                vec![
                    vr("crank.angle"),
                    vr("crank.speed"),
                    vr("crank.acceleration"),
                ],
                vec![],
            ),
            Drive::Torque => (
                vec![vr("crank.torque")],
                vec![vr("crank.speed0"), vr("drive.inertia")],
            ),
        };
        Variant {
            drive,
            guid: md.guid.clone(),
            outputs: common::real_outputs(&md),
            inputs,
            beta: vr("damping.beta"),
            start,
        }
    }
}

/// The crank speed of run `k` [rad/s] (290 to 690 rpm).
fn speed(k: usize) -> f64 {
    30.0 + 6.0 * k as f64
}

/// The input torque of the torque-driven run `k` [N m].
fn torque(k: usize) -> f64 {
    0.5 * k as f64
}

/// The stiffness-proportional damping of run `k` [s].
fn beta(k: usize) -> f64 {
    1.4e-4 * (1.0 + 0.1 * k as f64)
}

/// What a run leaves to compare: the bits of every output after every step of its first
/// pass, its serialized states, and how many messages it logged.
#[derive(Debug, PartialEq)]
struct Trace {
    outputs: Vec<u64>,
    states: Vec<Vec<u8>>,
    messages: usize,
}

/// One instance of run `k` and what it has recorded.
struct Run<'a> {
    variant: &'a Variant,
    k: usize,
    name: String,
    session: Session,
    trace: Trace,
    saved: *mut c_void,
}

impl<'a> Run<'a> {
    /// Instantiated (with logging on), parameters of run `k` set, initialized at t = 0.
    fn start(fixture: &'a Fixture, variant: &'a Variant, k: usize) -> Run<'a> {
        let name = format!("{:?} {k}", variant.drive);
        let c_name = CString::new(name.clone()).unwrap();
        let (session, messages) = Session::try_new(
            &c_name,
            CO_SIMULATION,
            &variant.guid,
            Some(&fixture.location),
        );
        let session = session.unwrap_or_else(|| panic!("{name}: {messages:?}"));
        let mut run = Run {
            variant,
            k,
            name,
            session,
            trace: Trace {
                outputs: Vec::new(),
                states: Vec::new(),
                messages: messages.len(),
            },
            saved: std::ptr::null_mut(),
        };
        let s = &run.session;
        assert_eq!(s.set_reals(&[variant.beta], &[beta(k)]), OK);
        if variant.drive == Drive::Torque {
            assert_eq!(s.set_reals(&variant.start, &[speed(k), 0.025]), OK);
        }
        // SAFETY: a live component.
        unsafe {
            assert_eq!((fmi().setup_experiment)(s.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!((fmi().enter_initialization_mode)(s.c), OK);
        }
        run.set_inputs(0.0);
        // SAFETY: a live component.
        let status = unsafe { (fmi().exit_initialization_mode)(run.session.c) };
        assert_eq!(
            status,
            OK,
            "{}: {:?}",
            run.name,
            run.session.recorder.errors()
        );
        run.check_messages();
        run
    }

    fn set_inputs(&self, t: f64) {
        let w = speed(self.k);
        let values = match self.variant.drive {
            Drive::Angle => vec![w * t, w, 0.0],
            Drive::Torque => vec![torque(self.k)],
        };
        assert_eq!(self.session.set_reals(&self.variant.inputs, &values), OK);
    }

    /// Every message so far came from this instance; counts them.
    fn check_messages(&mut self) {
        let messages = self.session.recorder.take();
        if let Some(m) = messages.iter().find(|m| m.instance != self.name) {
            panic!("{}: a message of another instance: {m:?}", self.name);
        }
        if let Some(m) = messages.iter().find(|m| m.status > OK) {
            panic!("{}: {m:?}", self.name);
        }
        self.trace.messages += messages.len();
    }

    /// Step `i` (from t = i h): the bits of every output after it.
    fn step(&mut self, i: usize) -> Vec<u64> {
        let t = i as f64 * H;
        self.set_inputs(t);
        let status = self.session.step(t, H);
        assert_eq!(
            status,
            OK,
            "{} step {i}: {:?}",
            self.name,
            self.session.recorder.errors()
        );
        let values = self.session.reals(&self.variant.outputs);
        assert!(
            values.iter().all(|v| v.is_finite()),
            "{} step {i}",
            self.name
        );
        self.check_messages();
        values.iter().map(|v| v.to_bits()).collect()
    }

    fn act(&mut self, action: &Action) {
        match *action {
            Action::Record(i) => {
                let bits = self.step(i);
                self.trace.outputs.extend(bits);
            }
            Action::Repeat(i, first) => {
                // The same step again after a rollback: the bits of the first pass.
                let bits = self.step(i);
                let n = bits.len();
                let recorded = &self.trace.outputs[first * n..(first + 1) * n];
                assert_eq!(bits, recorded, "{}: step {i} after a rollback", self.name);
            }
            Action::Save => {
                // A new state the first time, then the same one overwritten.
                let s = &self.session;
                // SAFETY: a live component; `saved` is NULL or a state of it.
                assert_eq!(unsafe { (fmi().get_fmu_state)(s.c, &mut self.saved) }, OK);
                let bytes = s.serialize(self.saved);
                self.trace.states.push(bytes);
                self.check_messages();
            }
            Action::Restore => {
                assert_eq!(self.session.set_state(self.saved), OK);
                self.check_messages();
            }
            Action::RestoreSerialized => {
                let bytes = self.trace.states.last().unwrap().clone();
                let (status, state) = self.session.deserialize(&bytes);
                assert_eq!(status, OK);
                assert_eq!(self.session.set_state(state), OK);
                assert_eq!(self.session.serialize(state), bytes);
                self.session.free_state(state);
                self.check_messages();
            }
        }
    }

    fn finish(mut self) -> Trace {
        self.session.free_state(self.saved);
        self.check_messages();
        self.trace
    }
}

/// The steps of a run of `steps` steps: the first third, a save, the second third three
/// times (after restoring the state, then its serialized copy), a save over the first state,
/// the last third.
#[derive(Debug)]
enum Action {
    /// Step `i`, its outputs recorded.
    Record(usize),
    /// Step `i` again, whose outputs were recorded as the `.1`-th.
    Repeat(usize, usize),
    Save,
    Restore,
    RestoreSerialized,
}

fn script(steps: usize) -> Vec<Action> {
    let (a, b) = (steps / 3, 2 * steps / 3);
    let mut actions: Vec<Action> = (0..a).map(Action::Record).collect();
    actions.push(Action::Save);
    actions.extend((a..b).map(Action::Record));
    for rollback in [Action::Restore, Action::RestoreSerialized] {
        actions.push(rollback);
        actions.extend((a..b).map(|i| Action::Repeat(i, i)));
    }
    actions.push(Action::Save);
    actions.extend((b..steps).map(Action::Record));
    actions
}

/// Run `k` of both FMUs in the calling thread, the two instances in turn action by action.
fn run_pair(fixture: &Fixture, actions: &[Action], k: usize) -> [Trace; 2] {
    let mut runs = [&fixture.angle, &fixture.torque].map(|v| Run::start(fixture, v, k));
    for action in actions {
        for run in &mut runs {
            run.act(action);
        }
    }
    runs.map(Run::finish)
}

#[test]
fn eight_threads_give_the_outputs_of_one_thread_bit_for_bit() {
    let steps = ProbeScale::from_env().pick(300, 30_000);
    // Everything the threads share is made here.
    fmi();
    let fixture = Fixture {
        location: resources().1,
        angle: Variant::new(Drive::Angle),
        torque: Variant::new(Drive::Torque),
    };
    let actions = script(steps);

    let clock = std::time::Instant::now();
    let sequential: Vec<[Trace; 2]> = (0..THREADS)
        .map(|k| run_pair(&fixture, &actions, k))
        .collect();
    let one_thread = clock.elapsed().as_secs_f64();

    let clock = std::time::Instant::now();
    let parallel: Vec<[Trace; 2]> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..THREADS)
            .map(|k| {
                let (fixture, actions) = (&fixture, &actions);
                scope.spawn(move || run_pair(fixture, actions, k))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let threads = clock.elapsed().as_secs_f64();

    for (k, (one, many)) in sequential.iter().zip(&parallel).enumerate() {
        for (variant, (a, b)) in [&fixture.angle, &fixture.torque]
            .into_iter()
            .zip(one.iter().zip(many))
        {
            let drive = variant.drive;
            assert_eq!(a.outputs.len(), steps * variant.outputs.len());
            assert_eq!(a.states.len(), 2);
            assert!(
                a.messages > 4 * steps,
                "{drive:?} {k}: {} messages",
                a.messages
            );
            assert!(a == b, "{drive:?} {k}: the run in its own thread differs");
        }
    }
    // The runs differ from each other: each thread had its own parameters.
    for k in 1..THREADS {
        for (run, first) in sequential[k].iter().zip(&sequential[0]) {
            assert_ne!(run.outputs, first.outputs);
        }
    }
    println!(
        "{THREADS} threads x 2 FMUs x {steps} steps (+ {} repeated after rollbacks): one thread \
         {one_thread:.2} s, {THREADS} threads {threads:.2} s; outputs, states and log counts \
         identical",
        2 * (2 * steps / 3 - steps / 3)
    );
}
