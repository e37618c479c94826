//! The KED models behind the FMI layer: parameters edit a mechanism description until
//! initialization, which builds the simulation of the FMU's drive, held as a
//! [`DrivenSimulation`]: the [`AngleDrivenSimulation`] (inputs: the crank motion at the start
//! of each communication step) or the [`TorqueDrivenSimulation`] (input: the torque on the
//! crank). The slave knows the drive only to route inputs; outputs, stepping and saved states
//! go through the one trait.

use serde::{Deserialize, Serialize};

use crate::codec;
use crate::fmi2::slave::{ModelDescription, Progress, Slave, SlaveError};
use crate::mechanism::{Mechanism, SectionShape};
use crate::motion::CrankMotion;
use crate::shown::Shown;
use crate::sim::sensitivity::{self, Known};
use crate::sim::{
    AngleDrivenSimulation, DriveInputs, DrivenSimulation, MIN_MAX_STEP, MarchHook, ModelLevel,
    ModelOptions, SimulationError, Start, TorqueDrivenSimulation,
};
use std::cell::RefCell;
use std::sync::Arc;

use super::Drive;
use super::variables::{
    Binding, DEFAULT_LEVEL, DEFAULT_MAX_STEP, DEFAULT_SPECTRAL_RADIUS, VariableTable,
    default_integrator,
};
use crate::fem::IntegratorKind;

/// The running simulation of the slave's drive.
type Engine = Box<dyn DrivenSimulation>;

/// Values of the parameters that are not part of the mechanism description.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Settings {
    max_step: f64,
    level: ModelLevel,
    steady_state: bool,
    /// solver.integrator: 0 Newmark, 1 generalized-alpha, 2 automatic.
    integrator: i32,
    /// solver.rho_inf: generalized-alpha's spectral radius at infinite frequency \[1\].
    spectral_radius: f64,
    /// init.stability_check: a periodic start estimates its Floquet multipliers.
    stability_check: bool,
}

impl Settings {
    /// The time integrator the settings name.
    fn integrator(&self) -> IntegratorKind {
        let spectral_radius = self.spectral_radius;
        match self.integrator {
            1 => IntegratorKind::GeneralizedAlpha { spectral_radius },
            2 => IntegratorKind::Automatic { spectral_radius },
            _ => IntegratorKind::Newmark,
        }
    }

    /// Checks a value of solver.integrator.
    fn integrator_code(value: i32) -> Result<i32, String> {
        if (0..=2).contains(&value) {
            Ok(value)
        } else {
            Err(format!(
                "solver.integrator = {value} is invalid: must be 0 (Newmark), 1 (generalized-alpha) or 2 (automatic: generalized-alpha for the torque drive's crank without a rotor, else Newmark)"
            ))
        }
    }
}

impl Settings {
    /// The start values of the FMU of `drive`.
    fn of(drive: Drive) -> Self {
        Settings {
            max_step: DEFAULT_MAX_STEP,
            level: DEFAULT_LEVEL,
            steady_state: false,
            integrator: default_integrator(drive),
            spectral_radius: DEFAULT_SPECTRAL_RADIUS,
            stability_check: true,
        }
    }
}

/// The slave of either drive.
pub struct KedSlave {
    drive: Drive,
    description: ModelDescription,
    table: VariableTable,
    base: Mechanism,
    mechanism: Mechanism,
    settings: Settings,
    /// Crank inputs at the current communication point (angle drive); the initial crank
    /// angle and speed (torque drive).
    crank: CrankMotion,
    /// Derivatives of the crank angle input set by fmi2SetRealInputDerivatives (order 1, 2).
    angle_derivatives: [Option<f64>; 2],
    /// Run-time parts of the loads: force X \[N\], force Y \[N\], moment [N m] (mechanism order).
    load_inputs: Vec<[f64; 3]>,
    /// Input torque (torque drive) [N m] and its time derivative [N m/s].
    torque: f64,
    torque_rate: f64,
    simulation: Option<Engine>,
    /// Before initialization ends: the model built from the current parameters and inputs to
    /// answer output queries (initial unknowns), with its start messages; dropped on any set.
    preview: RefCell<Option<(Engine, Vec<String>)>>,
    /// A crank input (or its derivative) or the input torque was set since the last step:
    /// the outputs answer it where it differs from the engine's own
    /// ([`crate::sim::sensitivity`]).
    answer_crank: bool,
    /// A load input was set since the last step: the outputs answer it.
    answer_loads: bool,
    /// The engine's state settled at the inputs set since the last step, built on the first
    /// output query; dropped on any set, step or restore.
    answered: RefCell<Option<Engine>>,
    /// Where the call under way tells how a periodic start advances (set by the FMI layer
    /// for the call; not part of the state).
    progress: Option<Progress>,
    /// Warnings of the FMU's own (not the engine's) not yet taken, and whether the next step
    /// is the run's first, whose crank angle input is checked for being set one step ahead
    /// (after it the crank itself would be a step ahead: no later step can tell; not part of
    /// the state).
    warnings: Vec<String>,
    first_step: bool,
}

fn model_error(e: SimulationError) -> SlaveError {
    SlaveError::Error(e.to_string())
}

/// Gives the engine the run-time parts of its loads.
fn apply_load_inputs(
    engine: &mut dyn DrivenSimulation,
    inputs: &[[f64; 3]],
) -> Result<(), SimulationError> {
    for (i, [x, y, moment]) in inputs.iter().enumerate() {
        engine.set_load_input(i, [*x, *y], *moment)?;
    }
    Ok(())
}

/// Record kind of the slave's snapshot ([`crate::codec`]).
const SNAPSHOT_KIND: &codec::Kind = b"KEDSLV";
/// Its format version.
const SNAPSHOT_VERSION: u16 = 7;

/// The slave's snapshot: the parameters (the mechanism as JSON and the settings), the inputs
/// and, once initialized, the simulation's own state record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct SlaveRecord {
    /// The mechanism description with the parameters' values (JSON).
    mechanism: String,
    /// solver.max_step \[s\].
    max_step: f64,
    /// model.level (0 linear, 1 stiffened, 2 exact).
    level: i32,
    steady_state: bool,
    /// Crank angle \[rad\], speed [rad/s], acceleration [rad/s^2] inputs (angle drive); the
    /// initial angle and speed (torque drive).
    crank: [f64; 3],
    /// Input torque [N m] and its rate [N m/s] (torque drive).
    torque: f64,
    torque_rate: f64,
    /// Angle input derivatives of order 1 and 2 set by fmi2SetRealInputDerivatives.
    angle_derivatives: [Option<f64>; 2],
    /// Run-time parts of the loads [N, N, N m].
    load_inputs: Vec<[f64; 3]>,
    /// Crank (or torque) and load inputs set since the last step ([`KedSlave`]).
    answer_crank: bool,
    answer_loads: bool,
    /// solver.integrator (0 Newmark, 1 generalized-alpha) and solver.rho_inf \[1\].
    integrator: i32,
    spectral_radius: f64,
    /// init.stability_check.
    stability_check: bool,
    /// The simulation's state record, once initialized (last: the engine's vectors end the
    /// record).
    simulation: Option<Vec<u8>>,
}

impl KedSlave {
    /// A slave of `drive` for `mechanism` with its description and table.
    pub fn new(
        drive: Drive,
        mechanism: Mechanism,
        description: ModelDescription,
        table: VariableTable,
    ) -> Self {
        let crank = CrankMotion {
            angle: mechanism.driver.reference_angle,
            ..Default::default()
        };
        let loads = mechanism.loads.len();
        KedSlave {
            drive,
            description,
            table,
            base: mechanism.clone(),
            mechanism,
            settings: Settings::of(drive),
            crank,
            angle_derivatives: [None, None],
            load_inputs: vec![[0.0; 3]; loads],
            torque: 0.0,
            torque_rate: 0.0,
            simulation: None,
            preview: RefCell::new(None),
            answer_crank: false,
            answer_loads: false,
            answered: RefCell::new(None),
            progress: None,
            warnings: Vec::new(),
            first_step: false,
        }
    }

    fn binding(&self, vr: u32) -> Result<Binding, SlaveError> {
        self.table
            .binding(vr)
            .ok_or_else(|| SlaveError::error(format!("unknown value reference {vr}")))
    }

    fn name(&self, vr: u32) -> &str {
        self.table
            .variables
            .get(vr as usize)
            .map(|v| v.name.as_str())
            .unwrap_or("?")
    }

    fn positive(&self, vr: u32, value: f64) -> Result<f64, SlaveError> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(SlaveError::error(format!(
                "{} = {} is invalid: must be a finite number greater than zero",
                self.name(vr),
                Shown(value)
            )))
        }
    }

    fn finite(&self, vr: u32, value: f64) -> Result<f64, SlaveError> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(SlaveError::error(format!(
                "{} = {} is invalid: must be finite",
                self.name(vr),
                Shown(value)
            )))
        }
    }

    fn non_negative(&self, vr: u32, value: f64) -> Result<f64, SlaveError> {
        if value.is_finite() && value >= 0.0 {
            Ok(value)
        } else {
            Err(SlaveError::error(format!(
                "{} = {} is invalid: must be a finite number, zero or greater",
                self.name(vr),
                Shown(value)
            )))
        }
    }

    /// Whether the outputs must answer inputs set since the last step: a load input, or crank
    /// inputs (torque) other than those the engine's state was computed with.
    fn needs_answer(&self, engine: &Engine) -> bool {
        if self.answer_loads {
            return true;
        }
        if !self.answer_crank {
            return false;
        }
        match self.drive {
            Drive::Angle => {
                let (a, b) = (self.inputs().crank, engine.core().crank());
                a.angle.to_bits() != b.angle.to_bits()
                    || a.speed.to_bits() != b.speed.to_bits()
                    || a.acceleration.to_bits() != b.acceleration.to_bits()
            }
            Drive::Torque => self.torque.to_bits() != engine.crank_torque().to_bits(),
        }
    }

    /// Marks a set input for the outputs to answer (after initialization) and drops the
    /// answered state and the preview.
    fn inputs_changed(&mut self, binding: Binding) {
        self.answered.get_mut().take();
        if self.simulation.is_some() {
            match binding {
                Binding::LoadInput(..) => self.answer_loads = true,
                Binding::CrankAngle
                | Binding::CrankSpeed
                | Binding::CrankAcceleration
                | Binding::CrankTorque => self.answer_crank = true,
                _ => {}
            }
        }
    }

    /// `f` of the running engine (settled at the inputs set since the last step, see
    /// [`KedSlave::needs_answer`]), or before initialization ends of the preview built from
    /// the current parameters and inputs.
    fn output<T: Default>(&self, f: impl Fn(&Engine) -> T) -> Result<T, SlaveError> {
        let f_default = T::default;
        if let Some(engine) = &self.simulation {
            if self.needs_answer(engine) {
                let mut answered = self.answered.borrow_mut();
                if answered.is_none() {
                    *answered = Some(engine.settled(&self.inputs()).map_err(|e| {
                        SlaveError::error(format!(
                            "the outputs cannot answer the inputs set at this communication point: {e}"
                        ))
                    })?);
                }
                return Ok(f(answered.as_ref().expect("built")));
            }
            return Ok(f(engine));
        }
        let mut preview = self.preview.borrow_mut();
        if preview.is_none() {
            match self.make_engine() {
                Ok(built) => *preview = Some(built),
                // Parameters that give no model (reported by fmi2ExitInitializationMode,
                // which fails with the reason) leave the outputs at their default 0.
                Err(_) => return Ok(f_default()),
            }
        }
        Ok(f(&preview.as_ref().expect("built").0))
    }

    fn rectangle(&mut self, section: usize) -> (&mut f64, &mut f64) {
        match &mut self.mechanism.sections[section].shape {
            SectionShape::Rectangle { width, height } => (width, height),
            _ => unreachable!("only rectangles are bound"),
        }
    }

    /// Builds the engine of the current parameters and inputs (from a preview if one is
    /// there) and starts the run with it.
    fn build(&mut self) -> Result<Vec<String>, SlaveError> {
        let (engine, messages) = match self.preview.get_mut().take() {
            Some(built) => built,
            None => self.make_engine()?,
        };
        self.simulation = Some(engine);
        Ok(messages)
    }

    /// The drive's inputs at the current communication point.
    fn inputs(&self) -> DriveInputs {
        let mut crank = self.crank;
        if self.drive == Drive::Angle {
            if let Some(d1) = self.angle_derivatives[0] {
                crank.speed = d1;
            }
            if let Some(d2) = self.angle_derivatives[1] {
                crank.acceleration = d2;
            }
        }
        DriveInputs {
            crank,
            torque: self.torque,
            torque_rate: self.torque_rate,
        }
    }

    /// The engine of the current parameters and load inputs, not yet started: restoring an
    /// FMU state into it sets its whole state, so the start (which the saved inputs need not
    /// allow, and which may be a periodic one) is not computed.
    fn build_engine(&self) -> Result<Engine, SlaveError> {
        self.mechanism
            .validate()
            .map_err(|e| SlaveError::error(e.to_string()))?;
        // A crank that cannot turn a whole revolution is refused here rather than at the
        // step that reaches its dead point.
        crate::kinematics::Kinematics::new(self.mechanism.linkage())
            .and_then(|mut k| k.check_full_revolution())
            .map_err(|e| {
                SlaveError::error(format!(
                    "{e}; the crank must be able to turn a whole revolution"
                ))
            })?;
        let options = ModelOptions {
            level: self.settings.level,
            integrator: self.settings.integrator(),
            ..Default::default()
        };
        let mut engine: Engine = match self.drive {
            Drive::Angle => Box::new(
                AngleDrivenSimulation::new(self.mechanism.clone(), options).map_err(model_error)?,
            ),
            Drive::Torque => Box::new(
                TorqueDrivenSimulation::new(self.mechanism.clone(), options)
                    .map_err(model_error)?,
            ),
        };
        apply_load_inputs(engine.as_mut(), &self.load_inputs).map_err(model_error)?;
        Ok(engine)
    }

    /// The engine of [`KedSlave::build_engine`], started; a periodic start tells the call's
    /// progress reporter (if any) how it advances ([`start_progress`]).
    fn make_engine(&self) -> Result<(Engine, Vec<String>), SlaveError> {
        let mut engine = self.build_engine()?;
        let crank = self.crank;
        let steady = self.settings.steady_state && crank.speed != 0.0;
        let steps = if steady {
            crate::sim::periodic_steps(crank.speed, self.settings.max_step)
        } else {
            0
        };
        let start = if steady {
            Start::Periodic {
                steps_per_revolution: steps,
                check_stability: self.settings.stability_check,
            }
        } else {
            Start::QuasiStatic
        };
        if let (true, Some(progress)) = (steady, &self.progress) {
            engine.observe_marches(Some(start_progress(Arc::clone(progress))));
        }
        let start = engine.start(&self.inputs(), start);
        engine.observe_marches(None);
        let start = start.map_err(model_error)?;
        let messages = vec![
            format!(
                "model built: {} links, {} elastic dofs",
                self.mechanism.links.len(),
                engine.core().dof_count()
            ),
            start,
        ];
        Ok((engine, messages))
    }
}

/// Closest relative match of a crank angle input to the crank's own angle plus one step's
/// turn that counts as set one step ahead (a master's angle at the step's start differs from
/// the crank's by far less: the error of its motion over the last step).
const AHEAD_MATCH: f64 = 1e-2;

/// The warning when the crank angle input `set` of the run's first step, from `time` \[s\]
/// over `step` \[s\], is the crank's own angle `own` plus that step's turn (the angle at the
/// step's end, as a master that sends the values at the end of the step sets it), else `None`.
fn angle_set_ahead(time: f64, step: f64, own: &CrankMotion, set: &CrankMotion) -> Option<String> {
    let turn = own.speed * step + 0.5 * own.acceleration * step * step;
    let ahead = set.angle - own.angle;
    (turn != 0.0 && (ahead - turn).abs() <= AHEAD_MATCH * turn.abs()).then(|| {
        format!(
            "crank.angle = {} rad set for the first step, from t = {} s, is about the crank's \
             angle at the step's end ({} rad, {} rad ahead of its {} rad at t: the step's \
             turn): the inputs are the values at the step's start (the communication point), \
             so the crank now runs a step ahead of the master; set crank.angle, crank.speed \
             and crank.acceleration to their values at t before fmi2DoStep",
            Shown(set.angle),
            Shown(time),
            Shown(own.angle + turn),
            Shown(ahead),
            Shown(own.angle)
        )
    })
}

/// Revolutions marched between two progress messages of a periodic start.
const PROGRESS_REVOLUTIONS: usize = 10;

/// The march observer of a periodic start: tells `progress` every [`PROGRESS_REVOLUTIONS`]
/// revolutions marched (the periodic solve's and the stability estimate's together) with the
/// time since the start began, e.g. `periodic start: 20 revolutions marched (1.234 s)`.
fn start_progress(progress: Progress) -> MarchHook {
    MarchHook::every(PROGRESS_REVOLUTIONS, move |n, seconds| {
        progress(&format!(
            "periodic start: {n} revolutions marched ({seconds:.3} s)"
        ))
    })
}

impl Slave for KedSlave {
    fn description(&self) -> &ModelDescription {
        &self.description
    }

    fn get_real(&self, vr: u32) -> Result<f64, SlaveError> {
        let m = &self.mechanism;
        let out = |f: &dyn Fn(&Engine) -> f64| self.output(f);
        let torque_drive = self.drive == Drive::Torque;
        Ok(match self.binding(vr)? {
            Binding::LinkLength(i) => m.links[i].length,
            Binding::BodyPoint(i, k, axis) => m.bodies[i].points[k].local[axis],
            Binding::GroundLength => m.ground_length().unwrap_or(0.0),
            Binding::YoungsModulus(i) => m.materials[i].youngs_modulus,
            Binding::ShearModulus(i) => m.materials[i].shear_modulus,
            Binding::Density(i) => m.materials[i].density,
            Binding::SectionWidth(i) | Binding::SectionHeight(i) => match m.sections[i].shape {
                SectionShape::Rectangle { width, height } => {
                    if matches!(self.binding(vr)?, Binding::SectionWidth(_)) {
                        width
                    } else {
                        height
                    }
                }
                _ => 0.0,
            },
            Binding::Inertia(i) => m.inertias[i].inertia,
            Binding::DampingAlpha => m.damping.alpha,
            Binding::DampingBeta => m.damping.beta,
            Binding::GravityX => m.gravity[0],
            Binding::GravityY => m.gravity[1],
            Binding::MaxStep => self.settings.max_step,
            Binding::SpectralRadius => self.settings.spectral_radius,
            Binding::CrankAngle0 => self.crank.angle,
            Binding::CrankSpeed0 => self.crank.speed,
            Binding::CrankTorque if torque_drive => self.torque,
            Binding::CrankAngle if !torque_drive => self.crank.angle,
            Binding::CrankSpeed if !torque_drive => self.crank.speed,
            Binding::CrankAcceleration if !torque_drive => self.crank.acceleration,
            Binding::LoadInput(i, k) => self.load_inputs[i][k],
            b if b != Binding::DofCount && b.feedthrough(self.drive).is_some() => {
                let drive = self.drive;
                out(&|s| engine_output(drive, b, s.as_ref()).unwrap_or(0.0))?
            }
            _ => {
                return Err(SlaveError::error(format!(
                    "{} is not a Real",
                    self.name(vr)
                )));
            }
        })
    }

    fn set_real(&mut self, vr: u32, value: f64) -> Result<(), SlaveError> {
        self.preview.get_mut().take();
        let binding = self.binding(vr)?;
        self.inputs_changed(binding);
        if let Some((bound, unit)) = binding.exceeded_bound(value)
            && value.is_finite()
        {
            return Err(SlaveError::error(format!(
                "{} = {value:e} is invalid: its magnitude must be at most {bound:e} {unit}",
                self.name(vr)
            )));
        }
        // The angle drive's crank angle input (the torque drive's crank angle is an output,
        // free to grow, and declares no range).
        if binding == Binding::CrankAngle
            && self.drive == Drive::Angle
            && value.abs() > crate::sim::MAX_CRANK_ANGLE
        {
            return Err(SlaveError::error(format!(
                "{} = {value:e} is invalid: its magnitude must be at most {:e} rad (beyond, the \
                 angle's last digits no longer resolve the configuration)",
                self.name(vr),
                crate::sim::MAX_CRANK_ANGLE
            )));
        }
        match binding {
            Binding::CrankTorque if self.drive == Drive::Torque => {
                if !value.is_finite() {
                    return Err(SlaveError::error(format!(
                        "{} = {value} is invalid: inputs must be finite",
                        self.name(vr)
                    )));
                }
                self.torque = value;
                self.torque_rate = 0.0;
            }
            Binding::CrankAngle0 | Binding::CrankSpeed0 => {
                if !value.is_finite() {
                    return Err(SlaveError::error(format!(
                        "{} = {value} is invalid: must be finite",
                        self.name(vr)
                    )));
                }
                if binding == Binding::CrankAngle0 {
                    self.crank.angle = value;
                } else {
                    self.crank.speed = value;
                }
            }
            Binding::CrankAngle | Binding::CrankSpeed | Binding::CrankAcceleration
                if self.drive == Drive::Angle =>
            {
                if !value.is_finite() {
                    return Err(SlaveError::error(format!(
                        "{} = {value} is invalid: inputs must be finite",
                        self.name(vr)
                    )));
                }
                match binding {
                    Binding::CrankAngle => {
                        self.crank.angle = value;
                        self.angle_derivatives = [None, None];
                    }
                    Binding::CrankSpeed => self.crank.speed = value,
                    _ => self.crank.acceleration = value,
                }
            }
            Binding::LinkLength(i) => self.mechanism.links[i].length = self.positive(vr, value)?,
            Binding::BodyPoint(i, k, axis) => {
                self.mechanism.bodies[i].points[k].local[axis] = self.finite(vr, value)?
            }
            Binding::GroundLength => {
                let v = self.positive(vr, value)?;
                self.mechanism
                    .set_ground_length(v)
                    .map_err(|e| SlaveError::error(e.to_string()))?;
            }
            Binding::YoungsModulus(i) => {
                self.mechanism.materials[i].youngs_modulus = self.positive(vr, value)?
            }
            Binding::ShearModulus(i) => {
                self.mechanism.materials[i].shear_modulus = self.positive(vr, value)?
            }
            Binding::Density(i) => {
                self.mechanism.materials[i].density = self.positive(vr, value)?
            }
            Binding::SectionWidth(i) => {
                let v = self.positive(vr, value)?;
                *self.rectangle(i).0 = v;
            }
            Binding::SectionHeight(i) => {
                let v = self.positive(vr, value)?;
                *self.rectangle(i).1 = v;
            }
            Binding::Inertia(i) => {
                self.mechanism.inertias[i].inertia = self.non_negative(vr, value)?
            }
            Binding::DampingAlpha | Binding::DampingBeta => {
                let v = self.non_negative(vr, value)?;
                if binding == Binding::DampingAlpha {
                    self.mechanism.damping.alpha = v;
                } else {
                    self.mechanism.damping.beta = v;
                }
                if let Some(sim) = self.simulation.as_mut() {
                    sim.set_damping(self.mechanism.damping);
                }
            }
            Binding::GravityX | Binding::GravityY => {
                if !value.is_finite() {
                    return Err(SlaveError::error(format!(
                        "{} = {value} is invalid: must be finite",
                        self.name(vr)
                    )));
                }
                let axis = usize::from(binding == Binding::GravityY);
                self.mechanism.gravity[axis] = value;
            }
            Binding::MaxStep => {
                let value = self.positive(vr, value)?;
                if value < MIN_MAX_STEP {
                    return Err(SlaveError::error(format!(
                        "{} = {value:e} is invalid: must be at least {MIN_MAX_STEP:e} s (a \
                         shorter sub-step is a tiny step, which keeps the state rather than \
                         integrating it)",
                        self.name(vr)
                    )));
                }
                self.settings.max_step = value;
            }
            Binding::SpectralRadius => {
                // Within the declared [0, 1] (the magnitude bound above); not NaN.
                self.settings.spectral_radius = self.non_negative(vr, value)?
            }
            Binding::LoadInput(i, k) => {
                if !value.is_finite() {
                    return Err(SlaveError::error(format!(
                        "{} = {value} is invalid: inputs must be finite",
                        self.name(vr)
                    )));
                }
                let mut inputs = self.load_inputs[i];
                inputs[k] = value;
                if let Some(sim) = self.simulation.as_mut() {
                    sim.set_load_input(i, [inputs[0], inputs[1]], inputs[2])
                        .map_err(model_error)?;
                }
                self.load_inputs[i] = inputs;
            }
            _ => {
                return Err(SlaveError::error(format!(
                    "{} (vr {vr}) cannot be set",
                    self.name(vr)
                )));
            }
        }
        Ok(())
    }

    fn get_integer(&self, vr: u32) -> Result<i32, SlaveError> {
        match self.binding(vr)? {
            Binding::ElementsPerLink => Ok(self.mechanism.links[0].elements as i32),
            Binding::ModelLevel => Ok(self.settings.level.number()),
            Binding::Integrator => Ok(self.settings.integrator),
            Binding::DofCount => self.output(|s| s.core().dof_count() as i32),
            _ => Err(SlaveError::error(format!(
                "{} is not an Integer",
                self.name(vr)
            ))),
        }
    }

    fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), SlaveError> {
        self.preview.get_mut().take();
        self.answered.get_mut().take();
        match self.binding(vr)? {
            Binding::ElementsPerLink => {
                if !(1..=crate::mechanism::MAX_ELEMENTS_PER_LINK as i32).contains(&value) {
                    return Err(SlaveError::error(format!(
                        "mesh.elements_per_link = {value} is invalid: must be between 1 and {}",
                        crate::mechanism::MAX_ELEMENTS_PER_LINK
                    )));
                }
                self.mechanism.set_elements_per_link(value as usize);
                Ok(())
            }
            Binding::ModelLevel => {
                self.settings.level = ModelLevel::from_number(value.into()).ok_or_else(|| {
                    SlaveError::error(format!(
                        "model.level = {value} is invalid: must be 0 (linear), 1 (stiffened) or 2 (exact)"
                    ))
                })?;
                Ok(())
            }
            Binding::Integrator => {
                self.settings.integrator =
                    Settings::integrator_code(value).map_err(SlaveError::error)?;
                Ok(())
            }
            _ => Err(SlaveError::error(format!(
                "{} (vr {vr}) is not a settable Integer",
                self.name(vr)
            ))),
        }
    }

    fn get_boolean(&self, vr: u32) -> Result<bool, SlaveError> {
        match self.binding(vr)? {
            Binding::SteadyStateInit => Ok(self.settings.steady_state),
            Binding::StabilityCheck => Ok(self.settings.stability_check),
            _ => Err(SlaveError::error(format!(
                "{} is not a Boolean",
                self.name(vr)
            ))),
        }
    }

    fn set_boolean(&mut self, vr: u32, value: bool) -> Result<(), SlaveError> {
        self.preview.get_mut().take();
        self.answered.get_mut().take();
        match self.binding(vr)? {
            Binding::SteadyStateInit => self.settings.steady_state = value,
            Binding::StabilityCheck => self.settings.stability_check = value,
            _ => {
                return Err(SlaveError::error(format!(
                    "{} (vr {vr}) is not a settable Boolean",
                    self.name(vr)
                )));
            }
        }
        Ok(())
    }

    fn get_string(&self, vr: u32) -> Result<String, SlaveError> {
        Err(SlaveError::error(format!(
            "{} is not a String",
            self.name(vr)
        )))
    }

    fn set_string(&mut self, vr: u32, _value: &str) -> Result<(), SlaveError> {
        Err(SlaveError::error(format!(
            "{} is not a String",
            self.name(vr)
        )))
    }

    fn set_real_input_derivative(
        &mut self,
        vr: u32,
        order: i32,
        value: f64,
    ) -> Result<(), SlaveError> {
        self.preview.get_mut().take();
        if let Some(binding) = self.table.binding(vr) {
            self.inputs_changed(binding);
        }
        if !value.is_finite() {
            return Err(SlaveError::error(format!(
                "derivative of order {order} of {} = {value} is invalid: must be finite",
                self.name(vr)
            )));
        }
        if self.drive == Drive::Torque {
            return match (self.binding(vr)?, order) {
                (Binding::CrankTorque, 1) => {
                    self.torque_rate = value;
                    Ok(())
                }
                _ => Err(SlaveError::error(format!(
                    "derivatives of order {order} of {} are not supported (crank.torque: order 1)",
                    self.name(vr)
                ))),
            };
        }
        // The derivatives are a crank speed and accelerations: within their inputs' bounds.
        let within = |binding: Binding, what: &str| -> Result<(), SlaveError> {
            match binding.exceeded_bound(value) {
                Some((bound, unit)) => Err(SlaveError::error(format!(
                    "derivative of order {order} of {} = {value:e} is invalid: it is the {what}, \
                     whose magnitude must be at most {bound:e} {unit}",
                    self.name(vr)
                ))),
                None => Ok(()),
            }
        };
        match (self.binding(vr)?, order) {
            (Binding::CrankAngle, 1 | 2) => {
                if order == 1 {
                    within(Binding::CrankSpeed, "crank speed")?;
                } else {
                    within(Binding::CrankAcceleration, "crank acceleration")?;
                }
                self.angle_derivatives[order as usize - 1] = Some(value);
                Ok(())
            }
            (Binding::CrankSpeed, 1) => {
                within(Binding::CrankAcceleration, "crank acceleration")?;
                self.crank.acceleration = value;
                Ok(())
            }
            (Binding::CrankSpeed | Binding::CrankAcceleration, _) | (Binding::CrankAngle, _) => {
                Err(SlaveError::error(format!(
                    "derivatives of order {order} of {} are not supported (angle: 1 and 2, speed: 1)",
                    self.name(vr)
                )))
            }
            _ => Err(SlaveError::error(format!(
                "{} is not a Real input",
                self.name(vr)
            ))),
        }
    }

    /// The partial derivatives of [`crate::sim::sensitivity`] at the inputs set at this
    /// communication point, outputs by inputs, only where [`Binding::feedthrough`] declares a
    /// dependency (elsewhere they are 0 exactly).
    fn directional_derivative(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<(), SlaveError> {
        let Some(engine) = &self.simulation else {
            return Err(SlaveError::error(
                "directional derivatives are provided once the model is initialized (after fmi2ExitInitializationMode): in initialization mode the initial unknowns depend on every known through the start solve",
            ));
        };
        let drive = self.drive;
        let mut outputs = Vec::with_capacity(unknowns.len());
        for &vr in unknowns {
            let binding = self.binding(vr)?;
            match binding.feedthrough(drive) {
                Some(feedthrough) if binding != Binding::DofCount => {
                    outputs.push((binding, feedthrough))
                }
                _ => {
                    return Err(SlaveError::error(format!(
                        "{} (vr {vr}) is not a Real output",
                        self.name(vr)
                    )));
                }
            }
        }
        let mut inputs = Vec::with_capacity(knowns.len());
        for &vr in knowns {
            let binding = self.binding(vr)?;
            let known = match (binding, drive) {
                (Binding::CrankAngle, Drive::Angle) => Known::CrankAngle,
                (Binding::CrankSpeed, Drive::Angle) => Known::CrankSpeed,
                (Binding::CrankAcceleration, Drive::Angle) => Known::CrankAcceleration,
                (Binding::CrankTorque, Drive::Torque) => Known::Torque,
                (Binding::LoadInput(index, component), _) => Known::Load { index, component },
                _ => {
                    return Err(SlaveError::error(format!(
                        "{} (vr {vr}) is not a Real input",
                        self.name(vr)
                    )));
                }
            };
            inputs.push((vr, binding, known));
        }
        // Written to `out` only on success: a refused call leaves the caller's array alone.
        let mut result = vec![0.0; out.len()];
        let state = self.inputs();
        // |stress| of the larger fibre is not smooth where the fibres' magnitudes cross or a
        // stress crosses zero: its derivative is the one of the fibre larger at the answered
        // state, with that fibre's sign (ties: the -y fibre, a positive sign).
        let mut fibres = vec![None; outputs.len()];
        if outputs
            .iter()
            .any(|(b, _)| matches!(b, Binding::ProbeStressMaxAbs(_)))
        {
            let answered = engine.settled(&state).map_err(|e| {
                SlaveError::error(format!("directional derivative at the answered state: {e}"))
            })?;
            for ((binding, _), fibre) in outputs.iter().zip(fibres.iter_mut()) {
                if let Binding::ProbeStressMaxAbs(i) = *binding {
                    let p = answered.core().probe(i);
                    let (minus, value) = if p.stress_minus_y.abs() >= p.stress_plus_y.abs() {
                        (true, p.stress_minus_y)
                    } else {
                        (false, p.stress_plus_y)
                    };
                    *fibre = Some((i, minus, if value >= 0.0 { 1.0 } else { -1.0 }));
                }
            }
        }
        for (&(vr, binding, known), &dv) in inputs.iter().zip(seed) {
            if dv == 0.0 {
                continue;
            }
            // The unknowns that depend on this known.
            let dependent: Vec<usize> = (0..outputs.len())
                .filter(|&i| binding.is_named_by(outputs[i].1, drive))
                .collect();
            if dependent.is_empty() {
                continue;
            }
            let evaluate = |s: &dyn DrivenSimulation| -> Vec<f64> {
                dependent
                    .iter()
                    .map(|&i| match fibres[i] {
                        Some((probe, minus, sign)) => {
                            let p = s.core().probe(probe);
                            sign * if minus {
                                p.stress_minus_y
                            } else {
                                p.stress_plus_y
                            }
                        }
                        None => engine_output(drive, outputs[i].0, s).unwrap_or(0.0),
                    })
                    .collect()
            };
            let derivatives =
                sensitivity::partial_derivatives(engine.as_ref(), &state, known, &evaluate)
                    .map_err(|e| {
                        SlaveError::error(format!(
                            "derivative of {} with respect to {} (vr {vr}): {e}",
                            self.name(unknowns[dependent[0]]),
                            self.name(vr)
                        ))
                    })?;
            for (&i, d) in dependent.iter().zip(derivatives) {
                result[i] += d * dv;
            }
        }
        // A seed so large that J dv overflows (every partial derivative is finite).
        if let Some(i) = result.iter().position(|v| !v.is_finite()) {
            return Err(SlaveError::error(format!(
                "the directional derivative of {} overflows ({}) for the seed given: a smaller \
                 seed gives J dv, which is linear in it",
                self.name(unknowns[i]),
                result[i]
            )));
        }
        out.copy_from_slice(&result);
        Ok(())
    }

    fn get_real_output_derivative(&self, vr: u32, order: i32) -> Result<f64, SlaveError> {
        Err(SlaveError::error(format!(
            "output derivatives are not provided (maxOutputDerivativeOrder = 0): {} order {order}",
            self.name(vr)
        )))
    }

    fn setup_experiment(
        &mut self,
        _start_time: f64,
        _stop_time: Option<f64>,
    ) -> Result<(), SlaveError> {
        Ok(())
    }

    fn exit_initialization(&mut self) -> Result<Vec<String>, SlaveError> {
        self.answer_crank = false;
        self.answer_loads = false;
        self.answered.get_mut().take();
        let messages = self.build()?;
        self.first_step = true;
        Ok(messages)
    }

    fn observe_progress(&mut self, progress: Option<Progress>) {
        self.progress = progress;
    }

    fn do_step(&mut self, current_time: f64, step: f64) -> Result<(), SlaveError> {
        let max_step = self.settings.max_step;
        let inputs = self.inputs();
        // The torque's rate carries it through the step (torque drive): its end stays within
        // the input's bound.
        let torque_at_end = self.torque + self.torque_rate * step;
        if self.drive == Drive::Torque
            && let Some((bound, unit)) = Binding::CrankTorque.exceeded_bound(torque_at_end)
        {
            return Err(SlaveError::error(format!(
                "crank.torque = {:e} with its derivative {:e} N.m/s would reach \
                 {torque_at_end:e} {unit} at the end of this step of {step:e} s: its magnitude \
                 must stay at most {bound:e} {unit}",
                self.torque, self.torque_rate
            )));
        }
        let engine = self
            .simulation
            .as_mut()
            .ok_or_else(|| SlaveError::error("the model is not initialized"))?;
        self.answered.get_mut().take();
        let ahead = (self.drive == Drive::Angle && self.first_step)
            .then(|| angle_set_ahead(current_time, step, &engine.core().crank(), &inputs.crank))
            .flatten();
        engine
            .advance(step, &inputs, max_step)
            .map_err(model_error)?;
        self.first_step = false;
        self.warnings.extend(ahead);
        self.answer_crank = false;
        self.answer_loads = false;
        // The inputs now describe the end of the step until the importer sets new ones.
        match self.drive {
            Drive::Angle => {
                self.crank = engine.core().crank();
                self.angle_derivatives = [None, None];
            }
            Drive::Torque => {
                self.torque = torque_at_end;
                self.torque_rate = 0.0;
            }
        }
        Ok(())
    }

    fn reset(&mut self) -> Result<(), SlaveError> {
        self.mechanism = self.base.clone();
        self.settings = Settings::of(self.drive);
        self.crank = CrankMotion {
            angle: self.base.driver.reference_angle,
            ..Default::default()
        };
        self.angle_derivatives = [None, None];
        self.load_inputs = vec![[0.0; 3]; self.base.loads.len()];
        self.torque = 0.0;
        self.torque_rate = 0.0;
        self.simulation = None;
        self.preview.get_mut().take();
        self.answer_crank = false;
        self.answer_loads = false;
        self.answered.get_mut().take();
        self.warnings.clear();
        self.first_step = false;
        Ok(())
    }

    /// A [`SlaveRecord`] in the project's record format ([`crate::codec`]).
    fn snapshot(&self) -> Vec<u8> {
        let record = SlaveRecord {
            mechanism: self.mechanism.to_json(),
            max_step: self.settings.max_step,
            level: self.settings.level.number(),
            steady_state: self.settings.steady_state,
            crank: [self.crank.angle, self.crank.speed, self.crank.acceleration],
            torque: self.torque,
            torque_rate: self.torque_rate,
            angle_derivatives: self.angle_derivatives,
            load_inputs: self.load_inputs.clone(),
            answer_crank: self.answer_crank,
            answer_loads: self.answer_loads,
            integrator: self.settings.integrator,
            spectral_radius: self.settings.spectral_radius,
            stability_check: self.settings.stability_check,
            simulation: self.simulation.as_ref().map(|sim| sim.snapshot()),
        };
        codec::encode(SNAPSHOT_KIND, SNAPSHOT_VERSION, &record)
    }

    fn take_warnings(&mut self) -> Vec<String> {
        let mut warnings = std::mem::take(&mut self.warnings);
        warnings.extend(
            self.simulation
                .as_mut()
                .map(|sim| sim.take_warnings())
                .unwrap_or_default(),
        );
        warnings
    }

    fn restore(&mut self, bytes: &[u8]) -> Result<(), SlaveError> {
        let bad = |what: &str| SlaveError::error(format!("FMU state rejected: {what}"));
        let record: SlaveRecord =
            codec::decode(SNAPSHOT_KIND, SNAPSHOT_VERSION, bytes).map_err(|e| match e {
                codec::CodecError::WrongKind { .. } => bad("not a state of this model"),
                codec::CodecError::Truncated { .. } => bad("truncated"),
                other => bad(&other.to_string()),
            })?;
        let mechanism = Mechanism::from_json(&record.mechanism)
            .map_err(|e| bad(&format!("its parameters: {e}")))?;
        if mechanism.links.len() != self.base.links.len()
            || !same_bodies(&mechanism, &self.base)
            || mechanism.joints.len() != self.base.joints.len()
            || mechanism.probes.len() != self.base.probes.len()
            || mechanism.inertias.len() != self.base.inertias.len()
        {
            return Err(bad("it belongs to another mechanism"));
        }
        let settings = Settings {
            max_step: record.max_step,
            level: ModelLevel::from_number(record.level.into())
                .ok_or_else(|| bad("corrupted model.level"))?,
            steady_state: record.steady_state,
            integrator: Settings::integrator_code(record.integrator)
                .map_err(|_| bad("corrupted solver.integrator"))?,
            spectral_radius: record.spectral_radius,
            stability_check: record.stability_check,
        };
        if !(settings.max_step.is_finite() && settings.max_step >= MIN_MAX_STEP) {
            return Err(bad("corrupted solver.max_step"));
        }
        if !(0.0..=1.0).contains(&settings.spectral_radius) {
            return Err(bad("corrupted solver.rho_inf"));
        }
        let inputs = [
            record.crank[0],
            record.crank[1],
            record.crank[2],
            record.torque,
            record.torque_rate,
        ];
        if inputs.iter().any(|v| !v.is_finite()) {
            return Err(bad("non-finite inputs"));
        }
        if record
            .angle_derivatives
            .iter()
            .flatten()
            .any(|v| !v.is_finite())
        {
            return Err(bad("non-finite input derivative"));
        }
        if record.load_inputs.len() != self.base.loads.len()
            || record.load_inputs.iter().flatten().any(|v| !v.is_finite())
        {
            return Err(bad("corrupted load inputs"));
        }
        // The bounds the setters hold the inputs to (the angle's derivatives are a crank speed
        // and acceleration): a state beyond them would leave outputs that cannot be read.
        let within = |binding: Binding, value: f64| binding.exceeded_bound(value).is_none();
        let [derivative1, derivative2] = record.angle_derivatives;
        if !(record.crank[0].abs() <= crate::sim::MAX_CRANK_ANGLE
            && within(Binding::CrankSpeed, record.crank[1])
            && within(Binding::CrankAcceleration, record.crank[2])
            && within(Binding::CrankTorque, record.torque)
            && derivative1.is_none_or(|v| within(Binding::CrankSpeed, v))
            && derivative2.is_none_or(|v| within(Binding::CrankAcceleration, v)))
        {
            return Err(bad("inputs beyond their bounds"));
        }
        if record
            .load_inputs
            .iter()
            .any(|l| !(0..3).all(|c| within(Binding::LoadInput(0, c), l[c])))
        {
            return Err(bad("load inputs beyond their bounds"));
        }
        let same_parameters = mechanism == self.mechanism && settings == self.settings;
        let mut candidate = if same_parameters {
            self.simulation.clone()
        } else {
            None
        };
        // Only the tunable damping differs: keep the engine, switch its damping.
        let mut without_damping = mechanism.clone();
        without_damping.damping = self.mechanism.damping;
        if !same_parameters && without_damping == self.mechanism && settings == self.settings {
            candidate = self.simulation.clone();
            if let Some(engine) = candidate.as_mut() {
                engine.set_damping(mechanism.damping);
            }
        }
        let previous = (self.mechanism.clone(), self.settings, self.crank);
        self.mechanism = mechanism;
        self.settings = settings;
        self.crank = CrankMotion {
            angle: inputs[0],
            speed: inputs[1],
            acceleration: inputs[2],
        };
        let engine = match &record.simulation {
            Some(saved) => {
                let mut engine = match candidate {
                    Some(engine) => engine,
                    None => match self.build_engine() {
                        Ok(engine) => engine,
                        Err(e) => {
                            (self.mechanism, self.settings, self.crank) = previous;
                            return Err(bad(&e.to_string()));
                        }
                    },
                };
                // The loads' run-time parts first, so that the restore's configuration
                // includes them as a step's does.
                let restored = apply_load_inputs(engine.as_mut(), &record.load_inputs)
                    .and_then(|()| engine.restore(saved));
                if let Err(e) = restored {
                    (self.mechanism, self.settings, self.crank) = previous;
                    return Err(bad(&e.to_string()));
                }
                Some(engine)
            }
            None => None,
        };
        self.simulation = engine;
        self.preview.get_mut().take();
        self.torque = inputs[3];
        self.torque_rate = inputs[4];
        self.angle_derivatives = record.angle_derivatives;
        self.load_inputs = record.load_inputs;
        self.answered.get_mut().take();
        let initialized = self.simulation.is_some();
        self.answer_crank = record.answer_crank && initialized;
        self.answer_loads = record.answer_loads && initialized;
        // The FMU's own warnings belong to the steps since the state was saved.
        self.warnings.clear();
        self.first_step = false;
        Ok(())
    }
}

/// The value of the output bound to `binding` in the `drive` variant on `s` (`None` for a
/// binding that is no such output).
fn engine_output(drive: Drive, binding: Binding, s: &dyn DrivenSimulation) -> Option<f64> {
    let c = s.core();
    Some(match binding {
        Binding::CrankTorque if drive == Drive::Angle => s.crank_torque(),
        Binding::CrankAngle if drive == Drive::Torque => c.crank().angle,
        Binding::CrankSpeed if drive == Drive::Torque => c.crank().speed,
        Binding::CrankAcceleration if drive == Drive::Torque => c.crank().acceleration,
        Binding::ProbeDeflection(i) => c.probe(i).deflection,
        Binding::ProbeStress(i) => c.probe(i).stress,
        Binding::ProbeBendingMoment(i) => c.probe(i).bending_moment,
        Binding::ProbeAxialForce(i) => c.probe(i).axial_force,
        Binding::ProbeShearForce(i) => c.probe(i).shear_force,
        Binding::ProbeStressMinusY(i) => c.probe(i).stress_minus_y,
        Binding::ProbeStressPlusY(i) => c.probe(i).stress_plus_y,
        Binding::ProbeStressMaxAbs(i) => c.probe(i).stress_max_abs,
        Binding::JointX(j) => c.joint_position(j)[0],
        Binding::JointY(j) => c.joint_position(j)[1],
        Binding::JointReactionX(j) => c.joint_reaction(j)[0],
        Binding::JointReactionY(j) => c.joint_reaction(j)[1],
        Binding::SliderPosition(i) => c.slider_position(i),
        Binding::SliderSpeed(i) => c.slider_speed(i),
        Binding::SliderAcceleration(i) => c.slider_acceleration(i),
        Binding::KineticEnergy => c.kinetic_energy(),
        Binding::StrainEnergy => c.strain_energy(),
        Binding::DriverWork => c.energy().driver_work,
        Binding::DampingWork => c.energy().damping_work,
        _ => return None,
    })
}

/// Whether two descriptions have the same welded bodies up to their points' coordinates (FMU
/// parameters): the same names, points and beams.
fn same_bodies(a: &Mechanism, b: &Mechanism) -> bool {
    a.bodies.len() == b.bodies.len()
        && a.bodies.iter().zip(&b.bodies).all(|(x, y)| {
            x.name == y.name
                && x.beams == y.beams
                && x.points.len() == y.points.len()
                && x.points
                    .iter()
                    .zip(&y.points)
                    .all(|(p, q)| p.name == q.name)
        })
}
