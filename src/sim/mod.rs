//! The KED simulation of a mechanism, knowing nothing of FMI: one core and two drives.
//!
//! The [`Core`] holds what every run has: the rigid kinematics, the elastic finite-element
//! model, the elastic state, the probes and the energy ledger. A [`Drive`] is the strategy that
//! says what is prescribed and what is solved for:
//!
//! - [`PrescribedAngle`] ([`AngleDrivenSimulation`]): the crank follows a given motion; the
//!   driving torque is an output (`angle`).
//! - [`TorqueDrive`] ([`TorqueDrivenSimulation`]): the torque on the crank is given; the crank
//!   angle is an unknown solved together with the elastic state (`torque`).
//!
//! [`Simulation<D>`] joins a core and a drive; its outputs, energy ledger, snapshot format and
//! damping changes are written once for both drives, and the FMU slave holds either as a
//! [`DrivenSimulation`] trait object.
//!
//! # Equation of motion
//!
//! `M d2(delta) + C d(delta) + [K(theta) + K_G(theta)] delta = P - M d2(R0)` (the seed's KED
//! equation; `K_G` with geometric stiffening only), with the objective damping of
//! [`crate::fem::assembly`] and the integrators of [`crate::fem::integrator`].
//!
//! # Energy ledger
//!
//! With w = d(R0) + d(delta) the total nodal velocity, the power identity of the equation of
//! motion is `tau omega + P.w = dE_kin/dt + w^T C d(delta) + w^T K delta`, integrated with the
//! trapezoidal rule into driver work, external work, damping work and elastic work
//! (w^T K delta = d(delta)^T K delta without geometric stiffness, since K d(R0) = 0).
//!
//! The elastic work is not the change of the strain energy U = 1/2 delta^T K delta: with
//! K(theta) = T K0 T^T changing along the motion, d(delta)^T K delta = dU/dt -
//! 1/2 delta^T dK/dt delta. The driving torque therefore includes the strain energy's pull
//! dU/dtheta on the crank (and the objective damping's pull), which makes the driver's work
//! equal the change of kinetic plus strain energy plus the damping work; the ledger's elastic
//! work is w^T K delta + omega dU/dtheta.

mod angle;
mod core;
mod ledger;
mod record;
pub mod sensitivity;
mod torque;

pub use angle::{MarchHook, PeriodicReport, PrescribedAngle, RevolutionSample};
pub use core::Core;
pub use ledger::EnergyAccount;
pub use torque::{
    ANGLE_TOLERANCE, DISPLACEMENT_TOLERANCE, MAX_ANGLE_PER_STEP, MAX_ITERATIONS, MAX_STEP_HALVINGS,
    TorqueDrive,
};

pub use crate::fem::assembly::ModelLevel;
use crate::fem::assembly::{EnergyTerms, FemError};
use crate::fem::element::ShearIntegration;
use crate::fem::integrator::IntegratorKind;
use crate::fem::steady::SteadyStateError;
use crate::kinematics::KinematicsError;
use crate::mechanism::{Damping, Mechanism, MechanismError};
use crate::motion::CrankMotion;
use crate::shown::Shown;

/// Errors of the simulation, each naming the value that was wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulationError {
    #[error(transparent)]
    Mechanism(#[from] MechanismError),
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    #[error(transparent)]
    Fem(#[from] FemError),
    #[error(transparent)]
    SteadyState(#[from] SteadyStateError),
    #[error("{name} = {} is invalid: {reason}", Shown(*value))]
    InvalidInput {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("{name} = {value:e} is invalid: its magnitude must be at most {bound:e} {unit}")]
    OutOfRange {
        name: &'static str,
        value: f64,
        bound: f64,
        unit: &'static str,
    },
    #[error(
        "the step at t = {} s (crank angle {} rad, speed {} rad/s, torque {} N m) failed: {reason}",
        Shown(*time),
        Shown(*crank_angle),
        Shown(*crank_speed),
        Shown(*torque)
    )]
    StepFailed {
        time: f64,
        crank_angle: f64,
        crank_speed: f64,
        torque: f64,
        reason: &'static str,
    },
    #[error(
        "the solution diverges at t = {time} s: {quantity} = {value:e} {unit} (bound {bound:e} {unit}); the linear KED model grows without bound here (a resonance, a parametric instability or parameters outside the model's range)"
    )]
    Diverged {
        time: f64,
        quantity: String,
        value: f64,
        bound: f64,
        unit: &'static str,
    },
    #[error("the input of load '{load}': {quantity} = {} is invalid: must be finite", Shown(*value))]
    InvalidLoadInput {
        load: String,
        quantity: &'static str,
        value: f64,
    },
    #[error("no probe named '{0}'")]
    UnknownProbe(String),
    #[error("state data is invalid: {0}")]
    InvalidState(String),
}

/// Options of the simulation beyond the mechanism description.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModelOptions {
    pub integrator: IntegratorKind,
    pub shear_integration: ShearIntegration,
    /// The model level (linear, stiffened, exact).
    pub level: ModelLevel,
}

/// What a drive is given over a communication interval.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveInputs {
    /// Crank motion at the start of the interval (prescribed-angle drive: the crank follows
    /// angle + speed t + acceleration t^2 / 2; torque drive at start: the initial angle and
    /// speed) [rad, rad/s, rad/s^2].
    pub crank: CrankMotion,
    /// Torque on the crank at the start of the interval (torque drive) [N m].
    pub torque: f64,
    /// Its rate of change over the interval (torque drive) [N m/s].
    pub torque_rate: f64,
}

/// How a run starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Start {
    /// The kineto-static deflection of the start motion (see each drive's `start_quasi_static`).
    QuasiStatic,
    /// The periodic steady state of the start speed, with this many steps per revolution;
    /// with `check_stability`, its Floquet multipliers are estimated and a parametrically
    /// unstable state warns (at the FMU's default mesh the estimate costs about 5 times the
    /// periodic state itself: 45 period maps where the shooting takes 9).
    Periodic {
        steps_per_revolution: usize,
        check_stability: bool,
    },
}

/// The strategy of a drive over the shared [`Core`]: what it prescribes, what it solves for.
pub trait Drive: Clone + std::fmt::Debug + Send + Sized + 'static {
    /// Name of the drive in saved states and messages.
    const NAME: &'static str;

    /// The drive's own data for a core of `core`'s size.
    fn new(core: &Core) -> Result<Self, SimulationError>;

    /// Moves the core (kinematics, elastic model, link rates) and the drive's own
    /// configuration data to crank motion `crank`.
    fn configure(&mut self, core: &mut Core, crank: CrankMotion) -> Result<(), SimulationError>;

    /// Torque the driver applies to the crank at the core's state, counter-clockwise
    /// positive [N m].
    fn driving_torque(&self, core: &Core) -> f64;

    /// [`Drive::driving_torque`] from the core's one-pass element sums `terms` at that state
    /// (the same value; the ledger has the sums at hand).
    fn driving_torque_from(&self, core: &Core, terms: &EnergyTerms) -> f64 {
        let _ = terms;
        self.driving_torque(core)
    }

    /// Where the drive's time integrator leaves the stiff modes of an undamped model
    /// undamped: what damps them instead (for the warning of [`Simulation::set_damping`]);
    /// `None` where the integrator damps them itself.
    fn undamped_remedy(&self) -> Option<&'static str>;

    /// Starts a run from `inputs` (resets time and energies); returns a description of the
    /// start for the log.
    fn start(
        sim: &mut Simulation<Self>,
        inputs: &DriveInputs,
        start: Start,
    ) -> Result<String, SimulationError>;

    /// Advances by `duration` \[s\] in equal sub-steps no longer than `max_step` \[s\].
    fn advance(
        sim: &mut Simulation<Self>,
        duration: f64,
        inputs: &DriveInputs,
        max_step: f64,
    ) -> Result<(), SimulationError>;

    /// Makes the elastic (and, for the torque drive, the crank) accelerations consistent
    /// with the equation of motion under `inputs` at the current elastic displacement and
    /// velocity: the state of a communication point answering the inputs set there (see
    /// [`sensitivity`]). Time, ledger and elastic displacement and velocity stay.
    fn settle(sim: &mut Simulation<Self>, inputs: &DriveInputs) -> Result<(), SimulationError>;

    /// Tells `observer` (or nobody, `None`) of every march of one period that the periodic
    /// starts (and the Floquet estimates) of this drive make ([`Simulation::observe_marches`]).
    fn observe_marches(&mut self, observer: Option<MarchHook>);

    /// The drive's own dynamic values for a saved state (e.g. the input torque).
    fn saved_values(&self) -> Vec<f64>;

    /// Takes back [`Drive::saved_values`] (before [`Drive::configure`] runs on the restored
    /// crank motion).
    fn restore_values(&mut self, values: &[f64]) -> Result<(), SimulationError>;
}

/// A running simulation: the shared core and a drive.
#[derive(Debug, Clone)]
pub struct Simulation<D: Drive> {
    core: Core,
    drive: D,
}

/// The simulation with a prescribed crank motion.
pub type AngleDrivenSimulation = Simulation<PrescribedAngle>;
/// The simulation with the torque on the crank as input.
pub type TorqueDrivenSimulation = Simulation<TorqueDrive>;

impl<D: Drive> Simulation<D> {
    /// Builds the model of a validated mechanism, at rest at the reference crank angle (zero
    /// input torque for the torque drive).
    pub fn new(mechanism: Mechanism, options: ModelOptions) -> Result<Self, SimulationError> {
        let core = Core::new(mechanism, options)?;
        let drive = D::new(&core)?;
        let mut sim = Simulation { core, drive };
        let inputs = DriveInputs {
            crank: CrankMotion {
                angle: sim.core.mechanism().driver.reference_angle,
                ..Default::default()
            },
            ..Default::default()
        };
        D::start(&mut sim, &inputs, Start::QuasiStatic)?;
        Ok(sim)
    }

    /// The shared core: state, outputs and ledger.
    pub fn core(&self) -> &Core {
        &self.core
    }

    /// The drive.
    pub fn drive(&self) -> &D {
        &self.drive
    }

    /// The mechanism description.
    pub fn mechanism(&self) -> &Mechanism {
        self.core.mechanism()
    }

    /// The options.
    pub fn options(&self) -> ModelOptions {
        self.core.options()
    }

    /// The elastic model.
    pub fn fem(&self) -> &crate::fem::ElasticLinkage {
        self.core.fem()
    }

    /// Number of free elastic dofs (the torque drive's crank angle comes on top).
    pub fn dof_count(&self) -> usize {
        self.core.fem().free_dofs()
    }

    /// Simulated time since the start \[s\].
    pub fn time(&self) -> f64 {
        self.core.time()
    }

    /// Crank motion at the current time.
    pub fn crank(&self) -> CrankMotion {
        self.core.crank()
    }

    /// The elastic state.
    pub fn state(&self) -> &crate::fem::ElasticState {
        self.core.state()
    }

    /// Works since the start.
    pub fn energy(&self) -> EnergyAccount {
        self.core.energy()
    }

    /// Kinetic energy at the start (of the current run) \[J\].
    pub fn initial_kinetic_energy(&self) -> f64 {
        self.core.initial_kinetic_energy()
    }

    /// Torque the driver applies to the crank, counter-clockwise positive [N m]: for the
    /// prescribed angle the reaction of the prescribed rotation plus the strain energy's and
    /// the damping's pulls; for the torque drive the input torque.
    pub fn crank_torque(&self) -> f64 {
        self.drive.driving_torque(&self.core)
    }

    /// Outputs of probe `index` (mechanism order).
    pub fn probe(&self, index: usize) -> crate::fem::ProbeResult {
        self.core.probe(index)
    }

    /// Outputs of the named probe.
    pub fn probe_by_name(&self, name: &str) -> Result<crate::fem::ProbeResult, SimulationError> {
        self.core.probe_by_name(name)
    }

    /// Rigid plus elastic position of joint `joint` \[m\].
    pub fn joint_position(&self, joint: usize) -> [f64; 2] {
        self.core.joint_position(joint)
    }

    /// Kinetic energy of the whole motion \[J\].
    pub fn kinetic_energy(&self) -> f64 {
        self.core.kinetic_energy()
    }

    /// Strain energy 1/2 delta^T K delta \[J\].
    pub fn strain_energy(&self) -> f64 {
        self.core.strain_energy()
    }

    /// Sets the run-time input of load `index` (mechanism order): force \[N\], moment [N m];
    /// see [`Core::set_load_input`].
    pub fn set_load_input(
        &mut self,
        index: usize,
        force: [f64; 2],
        moment: f64,
    ) -> Result<(), SimulationError> {
        self.core.set_load_input(index, force, moment)
    }

    /// Changes the Rayleigh damping during the run (warns once if that leaves the model
    /// undamped under a scheme that does not damp its stiff modes, [`Drive::undamped_remedy`]).
    pub fn set_damping(&mut self, damping: Damping) {
        self.core.set_damping(damping);
        self.warn_if_undamped();
    }

    /// Adds a warning (once per run) where the model has no damping (alpha = beta = 0) and
    /// the drive's time integrator does not damp the highest frequencies either: the stiff
    /// modes, which no step resolves, then stay undamped, and with the stiffness turning with
    /// the links they can grow (a numerical parametric resonance of modes near the step's
    /// Nyquist frequency: `ked steady --floquet --beta 0` on the slider-crank example at its
    /// 150 rad/s, 1080 steps per revolution, gives the largest multiplier 10.8 at 4 elements
    /// per link and 21.6 at 8 under Newmark, none above 1 under generalized-alpha with a
    /// spectral radius of 0.9; the four-bar's lie on the unit circle under Newmark, within
    /// 1e-4 inside it under generalized-alpha).
    fn warn_if_undamped(&mut self) {
        let damping = self.core.mechanism.damping;
        if damping.alpha != 0.0 || damping.beta != 0.0 || self.core.undamped_warned {
            return;
        }
        if let Some(remedy) = self.drive.undamped_remedy() {
            self.core.undamped_warned = true;
            self.core.warnings.push(format!(
                "the model is undamped (damping alpha = beta = 0) and Newmark's average acceleration does not damp the stiff modes that no step resolves: with the stiffness turning with the links they can grow from one revolution to the next (a numerical parametric resonance: the undamped slider-crank example at 8 elements per link grows 21.6-fold per revolution at 1080 steps); {remedy}"
            ));
        }
    }

    /// Tells `observer` (or nobody, `None`) of every march of one period that the periodic
    /// starts and the Floquet estimates that follow make, with the number made so far by the
    /// solve under way: for progress reports of long runs. Not part of the saved state.
    pub fn observe_marches(&mut self, observer: Option<MarchHook>) {
        self.drive.observe_marches(observer);
    }

    /// Starts a run (resets time and energies) and checks its state
    /// ([`Core::check_state`]: a start whose deflection is already beyond the model fails,
    /// one past [`core::LARGE_DEFLECTION`] warns); returns a description of the start.
    pub fn start(&mut self, inputs: &DriveInputs, start: Start) -> Result<String, SimulationError> {
        let description = D::start(self, inputs, start)?;
        self.core.check_state()?;
        self.core.undamped_warned = false;
        self.warn_if_undamped();
        Ok(description)
    }

    /// Advances by `duration` \[s\] under `inputs`, in sub-steps no longer than `max_step` \[s\].
    pub fn advance_with(
        &mut self,
        duration: f64,
        inputs: &DriveInputs,
        max_step: f64,
    ) -> Result<(), SimulationError> {
        D::advance(self, duration, inputs, max_step)
    }

    /// Moves core and drive to `crank`.
    fn configure(&mut self, crank: CrankMotion) -> Result<(), SimulationError> {
        self.drive.configure(&mut self.core, crank)
    }

    /// Starts the ledger at the current state (time 0, no work done).
    fn reset_ledger(&mut self) {
        let power = self.power_terms();
        let kinetic = self.core.kinetic_energy();
        self.core.reset_ledger(power, kinetic);
    }

    /// Checks the state a step of `h` \[s\] ended at ([`Core::check_state`]) and adds the step
    /// to the ledger.
    fn book_step(&mut self, h: f64) -> Result<(), SimulationError> {
        self.core.time += h;
        self.core.check_state()?;
        let power = self.power_terms();
        self.core.book_power(h, power);
        Ok(())
    }

    /// Every output of the current state is finite (a restored state is checked with it):
    /// else [`SimulationError::InvalidState`] naming the output.
    fn check_outputs(&self) -> Result<(), SimulationError> {
        let core = &self.core;
        let mut outputs = vec![
            ("crank.torque".to_string(), self.crank_torque()),
            ("energy.kinetic".to_string(), core.kinetic_energy()),
            ("energy.strain".to_string(), core.strain_energy()),
        ];
        let e = core.energy();
        outputs.push(("energy.driver_work".into(), e.driver_work));
        outputs.push(("energy.damping_work".into(), e.damping_work));
        for (i, probe) in core.mechanism.probes.iter().enumerate() {
            let r = core.probe(i);
            for (what, v) in [
                ("deflection", r.deflection),
                ("stress", r.stress),
                ("bending_moment", r.bending_moment),
                ("axial_force", r.axial_force),
                ("shear_force", r.shear_force),
                ("stress_minus_y", r.stress_minus_y),
                ("stress_plus_y", r.stress_plus_y),
                ("stress_max_abs", r.stress_max_abs),
            ] {
                outputs.push((format!("{}.{what}", probe.name), v));
            }
        }
        for (j, joint) in core.mechanism.joints.iter().enumerate() {
            let p = core.joint_position(j);
            outputs.push((format!("joint.{}.x", joint.name), p[0]));
            outputs.push((format!("joint.{}.y", joint.name), p[1]));
            let f = core.joint_reaction(j);
            outputs.push((format!("joint.{}.reaction.x", joint.name), f[0]));
            outputs.push((format!("joint.{}.reaction.y", joint.name), f[1]));
        }
        match outputs.into_iter().find(|(_, v)| !v.is_finite()) {
            Some((name, value)) => Err(SimulationError::InvalidState(format!(
                "it gives {name} = {value}"
            ))),
            None => Ok(()),
        }
    }

    /// Power terms [driver, external, damping, elastic] at the current state \[W\].
    fn power_terms(&self) -> [f64; 4] {
        let terms = self.core.energy_terms();
        let torque = self.drive.driving_torque_from(&self.core, &terms);
        self.core.power_terms(torque, &terms)
    }

    /// The dynamic state as bytes (bit-exact), one format for both drives: see
    /// [`record`].
    pub fn snapshot(&self) -> Vec<u8> {
        record::encode(D::NAME, &self.core, &self.drive.saved_values())
    }

    /// Restores a [`Simulation::snapshot`] of a simulation of the same model and drive; on an
    /// error the simulation is unchanged.
    pub fn restore(&mut self, bytes: &[u8]) -> Result<(), SimulationError> {
        let saved = record::decode(D::NAME, bytes)?;
        let mut candidate = self.clone();
        candidate.drive.restore_values(&saved.drive_values)?;
        let crank = candidate.core.restore_configuration(&saved)?;
        candidate.drive.configure(&mut candidate.core, crank)?;
        candidate.core.restore_dynamics(&saved)?;
        candidate
            .core
            .check_state()
            .map_err(|e| SimulationError::InvalidState(e.to_string()))?;
        candidate.check_outputs()?;
        // A restored run warns anew.
        candidate.core.take_warnings();
        *self = candidate;
        Ok(())
    }
}

/// A running simulation of either drive, as the FMU slave holds it.
pub trait DrivenSimulation: Send {
    /// The shared core: state, outputs and ledger.
    fn core(&self) -> &Core;
    /// Torque the driver applies to the crank [N m].
    fn crank_torque(&self) -> f64;
    /// Starts a run (resets time and energies); returns a description of the start.
    fn start(&mut self, inputs: &DriveInputs, start: Start) -> Result<String, SimulationError>;
    /// Advances by `duration` \[s\] under `inputs`, in sub-steps no longer than `max_step` \[s\].
    fn advance(
        &mut self,
        duration: f64,
        inputs: &DriveInputs,
        max_step: f64,
    ) -> Result<(), SimulationError>;
    /// Changes the Rayleigh damping during the run.
    fn set_damping(&mut self, damping: Damping);
    /// [`Simulation::observe_marches`].
    fn observe_marches(&mut self, observer: Option<MarchHook>);
    /// The dynamic state as bytes.
    fn snapshot(&self) -> Vec<u8>;
    /// Restores a snapshot; on an error the simulation is unchanged.
    fn restore(&mut self, bytes: &[u8]) -> Result<(), SimulationError>;
    /// Warnings of the run not yet taken (each once).
    fn take_warnings(&mut self) -> Vec<String>;
    /// Sets the run-time part of load `index`: force \[N\], moment [N m].
    fn set_load_input(
        &mut self,
        index: usize,
        force: [f64; 2],
        moment: f64,
    ) -> Result<(), SimulationError>;
    /// Holds the load tables' slopes of the stiffening rate ([`Core::hold_load_slopes`]).
    fn hold_load_slopes(&mut self, slopes: Option<Vec<([f64; 2], f64)>>);
    /// A boxed copy.
    fn clone_box(&self) -> Box<dyn DrivenSimulation>;
    /// A copy whose accelerations answer `inputs` at the current elastic displacement and
    /// velocity ([`Drive::settle`]).
    fn settled(&self, inputs: &DriveInputs) -> Result<Box<dyn DrivenSimulation>, SimulationError>;
    /// The drive's name ([`Drive::NAME`]).
    fn drive_name(&self) -> &'static str;
}

impl<D: Drive> DrivenSimulation for Simulation<D> {
    fn core(&self) -> &Core {
        &self.core
    }

    fn crank_torque(&self) -> f64 {
        Simulation::crank_torque(self)
    }

    fn start(&mut self, inputs: &DriveInputs, start: Start) -> Result<String, SimulationError> {
        Simulation::start(self, inputs, start)
    }

    fn advance(
        &mut self,
        duration: f64,
        inputs: &DriveInputs,
        max_step: f64,
    ) -> Result<(), SimulationError> {
        self.advance_with(duration, inputs, max_step)
    }

    fn set_damping(&mut self, damping: Damping) {
        Simulation::set_damping(self, damping);
    }

    fn observe_marches(&mut self, observer: Option<MarchHook>) {
        Simulation::observe_marches(self, observer);
    }

    fn snapshot(&self) -> Vec<u8> {
        Simulation::snapshot(self)
    }

    fn restore(&mut self, bytes: &[u8]) -> Result<(), SimulationError> {
        Simulation::restore(self, bytes)
    }

    fn take_warnings(&mut self) -> Vec<String> {
        self.core.take_warnings()
    }

    fn set_load_input(
        &mut self,
        index: usize,
        force: [f64; 2],
        moment: f64,
    ) -> Result<(), SimulationError> {
        Simulation::set_load_input(self, index, force, moment)
    }

    fn hold_load_slopes(&mut self, slopes: Option<Vec<([f64; 2], f64)>>) {
        self.core.hold_load_slopes(slopes);
    }

    fn clone_box(&self) -> Box<dyn DrivenSimulation> {
        Box::new(self.clone())
    }

    fn settled(&self, inputs: &DriveInputs) -> Result<Box<dyn DrivenSimulation>, SimulationError> {
        let mut copy = self.clone();
        D::settle(&mut copy, inputs)?;
        Ok(Box::new(copy))
    }

    fn drive_name(&self) -> &'static str {
        D::NAME
    }
}

impl Clone for Box<dyn DrivenSimulation> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// [`SimulationError::InvalidInput`] for the first named input that is not finite.
pub(crate) fn check_finite<const N: usize>(
    inputs: [(&'static str, f64); N],
) -> Result<(), SimulationError> {
    for (name, value) in inputs {
        if !value.is_finite() {
            return Err(SimulationError::InvalidInput {
                name,
                value,
                reason: "must be finite",
            });
        }
    }
    Ok(())
}

/// Largest crank speed the simulation accepts [rad/s] (about 95,000 rpm, far above the
/// machines it is made for; beyond it the time steps a user chooses no longer resolve a
/// revolution).
pub const MAX_CRANK_SPEED: f64 = 1e4;
/// Largest crank acceleration the simulation accepts [rad/s^2].
pub const MAX_CRANK_ACCELERATION: f64 = 1e8;

/// Largest magnitude of a crank angle input \[rad\] (1.6 million revolutions, 44 hours at 600
/// rpm): its unit in the last place there is 1.9e-9 rad. Larger angles lose digits of the
/// configuration (at 6e12 rad the angle drive's torque was 0.25 % off) and the torque drive's
/// Newton iteration, whose angle tolerance is relative to the angle, stops earlier: from
/// angle0 = 2 pi 1e5 its crank acceleration was 3e-5 (relative) off the run from 0 (2.7e-7
/// from 2 pi 1e3), and from 5e8 rad its steps failed.
pub const MAX_CRANK_ANGLE: f64 = 1e7;

/// The crank angle, speed and acceleration named `names` must be finite and within
/// [`MAX_CRANK_ANGLE`], [`MAX_CRANK_SPEED`] and [`MAX_CRANK_ACCELERATION`].
pub(crate) fn check_crank_motion(
    names: [&'static str; 3],
    crank: &CrankMotion,
) -> Result<(), SimulationError> {
    check_finite([
        (names[0], crank.angle),
        (names[1], crank.speed),
        (names[2], crank.acceleration),
    ])?;
    for (name, value, bound, unit) in [
        (names[0], crank.angle, MAX_CRANK_ANGLE, "rad"),
        (names[1], crank.speed, MAX_CRANK_SPEED, "rad/s"),
        (
            names[2],
            crank.acceleration,
            MAX_CRANK_ACCELERATION,
            "rad/s^2",
        ),
    ] {
        if value.abs() > bound {
            return Err(SimulationError::OutOfRange {
                name,
                value,
                bound,
                unit,
            });
        }
    }
    Ok(())
}

/// Most steps per revolution the periodic steady state is computed with.
pub const MAX_PERIODIC_STEPS: usize = 4320;

/// Steps per revolution of the periodic steady state at crank speed `speed` [rad/s] with the
/// sub-step limit `max_step` \[s\]: the period's sub-steps, at least 8 and at most
/// [`MAX_PERIODIC_STEPS`] (12 per degree). The cap bounds the work of a periodic start at any
/// speed (at most the shooting solver's 400 marches of 4320 steps); where it applies (crank
/// periods longer than 4320 max_step, below 14.5 rad/s at the default 1e-4 s) the crank's
/// harmonics are still integrated with at least 4320 / k steps per period of harmonic k,
/// second-order accurate, and the run then continues with `max_step`.
pub fn periodic_steps(speed: f64, max_step: f64) -> usize {
    let period = 2.0 * std::f64::consts::PI / speed.abs();
    steps_covering(period / max_step).clamp(8.0, MAX_PERIODIC_STEPS as f64) as usize
}

/// The number of steps of at most one unit that cover `ratio` units: its ceiling, except that
/// a ratio within 1e-9 relative of a whole number is that number (a `max_step` of period / N
/// gives N steps, not N + 1 from the quotient's rounding; the steps are then at most 1e-9
/// relative longer than `max_step`).
fn steps_covering(ratio: f64) -> f64 {
    let whole = ratio.round();
    if whole >= 1.0 && (ratio - whole).abs() <= 1e-9 * whole {
        whole
    } else {
        ratio.ceil()
    }
}

/// A time step must be finite and positive.
fn check_step(h: f64) -> Result<(), SimulationError> {
    if h.is_finite() && h > 0.0 {
        Ok(())
    } else {
        Err(SimulationError::InvalidInput {
            name: "step",
            value: h,
            reason: "must be finite and greater than zero",
        })
    }
}

/// The shortest sub-step limit `max_step` \[s\]: a sub-step shorter than
/// [`crate::fem::integrator::TINY_STEP`] is a tiny step, which keeps the state consistent
/// rather than integrating it, so a shorter limit would only multiply the sub-steps (up to
/// 1e9 of them in one communication step) for nothing.
pub const MIN_MAX_STEP: f64 = crate::fem::integrator::TINY_STEP;

/// The equal sub-steps, no longer than `max_step` \[s\] (to 1e-9 relative: [`steps_covering`]),
/// that cover `duration` \[s\]: their number and length. `max_step` must be at least
/// [`MIN_MAX_STEP`]; a `duration` below it is one sub-step.
pub fn substeps(duration: f64, max_step: f64) -> Result<(usize, f64), SimulationError> {
    check_step(duration)?;
    if !(max_step.is_finite() && max_step >= MIN_MAX_STEP) {
        return Err(SimulationError::InvalidInput {
            name: "solver.max_step",
            value: max_step,
            reason: "must be finite and at least 1e-7 s (a shorter sub-step is a tiny step, \
                     which keeps the state rather than integrating it)",
        });
    }
    let count = steps_covering(duration / max_step).max(1.0);
    if count > 1e9 {
        return Err(SimulationError::InvalidInput {
            name: "step",
            value: duration,
            reason: "needs more than 1e9 sub-steps of solver.max_step",
        });
    }
    let count = count as usize;
    Ok((count, duration / count as f64))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEED: f64 = 600.0 * 2.0 * std::f64::consts::PI / 60.0;

    #[test]
    fn a_max_step_of_a_whole_fraction_gives_that_many_steps() {
        // period / max_step rounds to a hair above 1080 for some speeds: still 1080 steps.
        for speed in [SPEED, 150.0, 10.0 * std::f64::consts::PI, 1.0] {
            let period = std::f64::consts::TAU / speed;
            for n in [8, 360, 1080, 4320] {
                assert_eq!(periodic_steps(speed, period / n as f64), n, "{speed} {n}");
            }
            assert_eq!(periodic_steps(speed, period / 1080.5), 1081);
        }
        assert_eq!(substeps(1.0, 1.0 / 3.0).unwrap().0, 3);
        assert_eq!(substeps(0.1, 0.1 / 7.0).unwrap().0, 7);
        assert_eq!(substeps(1.0, 0.3).unwrap().0, 4);
        assert_eq!(substeps(1.0, 2.0).unwrap().0, 1);
        // A limit below the tiny step is refused; a duration below the limit is one step.
        assert!(substeps(1e-300, 3.6e-308).is_err());
        assert_eq!(substeps(1e-300, MIN_MAX_STEP).unwrap(), (1, 1e-300));
    }

    fn bits(sim: &dyn DrivenSimulation) -> Vec<u64> {
        let core = sim.core();
        let s = core.state();
        let c = core.crank();
        [
            c.angle,
            c.speed,
            c.acceleration,
            sim.crank_torque(),
            core.time(),
        ]
        .iter()
        .chain(&s.displacement)
        .chain(&s.velocity)
        .chain(&s.acceleration)
        .map(|v| v.to_bits())
        .collect()
    }

    fn started<D: Drive>(torque: f64) -> Simulation<D> {
        let mut mechanism = crate::fmu::variant_mechanism(
            &Mechanism::four_bar_benchmark(),
            crate::fmu::Drive::Torque,
        );
        // A rotor on the crank so that the torque drive takes a torque step easily.
        if let Some(rotor) = mechanism.inertias.iter_mut().find(|i| i.name == "drive") {
            rotor.inertia = 1.0;
        }
        let mut sim = Simulation::<D>::new(mechanism, ModelOptions::default()).unwrap();
        let inputs = DriveInputs {
            crank: CrankMotion {
                angle: 0.3,
                speed: SPEED,
                acceleration: 0.0,
            },
            torque,
            torque_rate: 0.0,
        };
        sim.start(&inputs, Start::QuasiStatic).unwrap();
        sim
    }

    /// Saving, running on and restoring gives the same run, bit for bit, in both drives.
    fn replay<D: Drive>(torque: f64) {
        let mut sim = started::<D>(torque);
        let inputs = DriveInputs {
            crank: sim.crank(),
            torque,
            torque_rate: 0.0,
        };
        sim.advance_with(2e-3, &inputs, 1e-4).unwrap();
        let saved = sim.snapshot();
        let inputs = DriveInputs {
            crank: sim.crank(),
            ..inputs
        };
        sim.advance_with(3e-3, &inputs, 1e-4).unwrap();
        let reference = bits(&sim);
        let energy = sim.energy();
        sim.restore(&saved).unwrap();
        sim.advance_with(3e-3, &inputs, 1e-4).unwrap();
        assert_eq!(bits(&sim), reference, "{} drive", D::NAME);
        assert_eq!(sim.energy(), energy);
        // A fresh simulation of the same model takes the state too.
        let mut other = started::<D>(torque);
        other.restore(&saved).unwrap();
        other.advance_with(3e-3, &inputs, 1e-4).unwrap();
        assert_eq!(bits(&other), reference, "{} drive, fresh", D::NAME);
    }

    #[test]
    fn snapshots_replay_bit_for_bit_in_both_drives() {
        replay::<PrescribedAngle>(0.0);
        replay::<TorqueDrive>(250.0);
    }

    #[test]
    fn a_state_of_the_other_drive_or_another_mesh_is_refused_and_changes_nothing() {
        let angle = started::<PrescribedAngle>(0.0);
        let mut torque = started::<TorqueDrive>(10.0);
        let before = bits(&torque);
        let error = torque.restore(&angle.snapshot()).unwrap_err();
        assert_eq!(
            error.to_string(),
            "state data is invalid: it was saved by the angle drive, not the torque drive"
        );
        assert_eq!(bits(&torque), before);
        let mut mechanism = Mechanism::four_bar_benchmark();
        mechanism.set_elements_per_link(2);
        let finer = AngleDrivenSimulation::new(mechanism, ModelOptions::default()).unwrap();
        let mut coarse = started::<PrescribedAngle>(0.0);
        let error = coarse.restore(&finer.snapshot()).unwrap_err();
        assert!(
            error.to_string().contains("model of another size"),
            "{error}"
        );
        let error = coarse.restore(&finer.snapshot()[..40]).unwrap_err();
        assert!(error.to_string().contains("truncated"), "{error}");
    }

    #[test]
    fn a_state_with_a_non_finite_number_is_refused() {
        let mut sim = started::<TorqueDrive>(10.0);
        let mut bytes = sim.snapshot();
        // The last 8 bytes are the last f64 of the saved balance vector.
        let end = bytes.len();
        bytes[end - 8..].copy_from_slice(&f64::INFINITY.to_le_bytes());
        let error = sim.restore(&bytes).unwrap_err();
        assert_eq!(
            error.to_string(),
            "state data is invalid: non-finite values"
        );
    }

    /// Finite but absurd numbers (an elastic velocity of 1e300 m/s, whose kinetic energy
    /// would overflow; elastic displacements of 100 m) are refused at the restore, naming the
    /// quantity; the simulation is unchanged.
    #[test]
    fn a_state_whose_numbers_overflow_the_outputs_is_refused() {
        let mut sim = started::<PrescribedAngle>(0.0);
        let good = sim.snapshot();
        let before = bits(&sim);
        let mut saved = record::decode("angle", &good).unwrap();
        saved.velocity[3] = 1e300;
        let bytes = crate::codec::encode(record::KIND, record::VERSION, &saved);
        let error = sim.restore(&bytes).unwrap_err().to_string();
        assert!(
            error.starts_with("state data is invalid: the solution diverges")
                && error.contains("elastic velocity of dof 3"),
            "{error}"
        );
        // Displacements of 100 m on links of about a metre.
        saved.velocity[3] = 0.0;
        saved.displacement.iter_mut().for_each(|x| *x = 100.0);
        let bytes = crate::codec::encode(record::KIND, record::VERSION, &saved);
        let error = sim.restore(&bytes).unwrap_err().to_string();
        assert!(error.contains("the largest elastic deflection"), "{error}");
        assert_eq!(bits(&sim), before);
        sim.restore(&good).unwrap();
    }

    /// A NaN or an infinity anywhere in the state fails the check, naming the quantity and
    /// the dof (also where every nodal translation is small).
    #[test]
    fn the_state_check_finds_a_nan_or_an_infinity_anywhere() {
        let sim = started::<PrescribedAngle>(0.0);
        assert!(sim.core.clone().check_state().is_ok());
        for (vector, value, what) in [
            (0, f64::NAN, "elastic displacement of dof 4"),
            (1, f64::NAN, "elastic velocity of dof 4"),
            (2, f64::INFINITY, "elastic acceleration of dof 4"),
        ] {
            let mut core = sim.core.clone();
            let s = &mut core.state;
            [&mut s.displacement, &mut s.velocity, &mut s.acceleration][vector][4] = value;
            let error = core.check_state().unwrap_err().to_string();
            assert!(error.contains(what), "{error}");
        }
    }
}
