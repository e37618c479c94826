//! The KED models behind the FMI layer: parameters edit a mechanism description until
//! initialization, which builds the simulation of the FMU's drive: the angle-driven
//! [`Simulation`] (inputs: the crank motion at the start of each communication step) or the
//! [`TorqueDrivenSimulation`] (input: the torque on the crank).

use crate::fem::assembly::ProbeResult;
use crate::fmi2::slave::{ModelDescription, Slave, SlaveError};
use crate::mechanism::{Damping, Mechanism, SectionShape};
use crate::model::{ModelError, ModelOptions, Simulation};
use crate::motion::CrankMotion;
use crate::torque::TorqueDrivenSimulation;
use std::cell::RefCell;

use super::Drive;
use super::variables::{Binding, DEFAULT_MAX_STEP, VariableTable};

/// The running simulation of either drive.
#[derive(Clone)]
enum Engine {
    Angle(Box<Simulation>),
    Torque(Box<TorqueDrivenSimulation>),
}

impl Engine {
    fn crank(&self) -> CrankMotion {
        match self {
            Engine::Angle(s) => s.crank(),
            Engine::Torque(s) => s.crank(),
        }
    }

    fn torque(&self) -> f64 {
        match self {
            Engine::Angle(s) => s.crank_torque(),
            Engine::Torque(s) => s.torque(),
        }
    }

    fn probe(&self, i: usize) -> ProbeResult {
        match self {
            Engine::Angle(s) => s.probe(i),
            Engine::Torque(s) => s.probe(i),
        }
    }

    fn joint_position(&self, j: usize) -> [f64; 2] {
        match self {
            Engine::Angle(s) => s.joint_position(j),
            Engine::Torque(s) => s.joint_position(j),
        }
    }

    fn kinetic_energy(&self) -> f64 {
        match self {
            Engine::Angle(s) => s.kinetic_energy(),
            Engine::Torque(s) => s.kinetic_energy(),
        }
    }

    fn strain_energy(&self) -> f64 {
        match self {
            Engine::Angle(s) => s.strain_energy(),
            Engine::Torque(s) => s.strain_energy(),
        }
    }

    fn driver_work(&self) -> f64 {
        match self {
            Engine::Angle(s) => s.energy().driver_work,
            Engine::Torque(s) => s.energy().input_work,
        }
    }

    fn damping_work(&self) -> f64 {
        match self {
            Engine::Angle(s) => s.energy().damping_work,
            Engine::Torque(s) => s.energy().damping_work,
        }
    }

    fn dof_count(&self) -> usize {
        match self {
            Engine::Angle(s) => s.dof_count(),
            Engine::Torque(s) => s.dof_count(),
        }
    }

    fn set_damping(&mut self, damping: Damping) {
        match self {
            Engine::Angle(s) => s.set_damping(damping),
            Engine::Torque(s) => s.set_damping(damping),
        }
    }

    fn snapshot(&self) -> Vec<u8> {
        match self {
            Engine::Angle(s) => s.snapshot(),
            Engine::Torque(s) => s.snapshot(),
        }
    }

    fn restore(&mut self, bytes: &[u8]) -> Result<(), ModelError> {
        match self {
            Engine::Angle(s) => s.restore(bytes),
            Engine::Torque(s) => s.restore(bytes),
        }
    }
}

/// Values of the parameters that are not part of the mechanism description.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Settings {
    max_step: f64,
    geometric_stiffening: bool,
    steady_state: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            max_step: DEFAULT_MAX_STEP,
            geometric_stiffening: false,
            steady_state: false,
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
    /// Input torque (torque drive) [N m] and its time derivative [N m/s].
    torque: f64,
    torque_rate: f64,
    simulation: Option<Engine>,
    /// Before initialization ends: the model built from the current parameters and inputs to
    /// answer output queries (initial unknowns), with its start messages; dropped on any set.
    preview: RefCell<Option<(Engine, Vec<String>)>>,
}

fn model_error(e: ModelError) -> SlaveError {
    SlaveError::Error(e.to_string())
}

const SNAPSHOT_MAGIC: &[u8; 8] = b"KEDSLV02";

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
        KedSlave {
            drive,
            description,
            table,
            base: mechanism.clone(),
            mechanism,
            settings: Settings::default(),
            crank,
            angle_derivatives: [None, None],
            torque: 0.0,
            torque_rate: 0.0,
            simulation: None,
            preview: RefCell::new(None),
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
                "{} = {value} is invalid: must be a finite number greater than zero",
                self.name(vr)
            )))
        }
    }

    fn non_negative(&self, vr: u32, value: f64) -> Result<f64, SlaveError> {
        if value.is_finite() && value >= 0.0 {
            Ok(value)
        } else {
            Err(SlaveError::error(format!(
                "{} = {value} is invalid: must be a finite number, zero or greater",
                self.name(vr)
            )))
        }
    }

    /// `f` of the running engine, or before initialization ends of the preview built from
    /// the current parameters and inputs.
    fn output<T: Default>(&self, f: impl Fn(&Engine) -> T) -> Result<T, SlaveError> {
        let f_default = T::default;
        if let Some(engine) = &self.simulation {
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
            SectionShape::General { .. } => unreachable!("only rectangles are bound"),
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

    fn make_engine(&self) -> Result<(Engine, Vec<String>), SlaveError> {
        self.mechanism
            .validate()
            .map_err(|e| SlaveError::error(e.to_string()))?;
        let options = ModelOptions {
            geometric_stiffening: self.settings.geometric_stiffening,
            ..Default::default()
        };
        let crank = self.crank;
        let steady = self.settings.steady_state && crank.speed != 0.0;
        let steps = if steady {
            let period = 2.0 * std::f64::consts::PI / crank.speed.abs();
            (period / self.settings.max_step).ceil().max(8.0) as usize
        } else {
            0
        };
        let (engine, start) = match self.drive {
            Drive::Angle => {
                let mut sim =
                    Simulation::new(self.mechanism.clone(), options).map_err(model_error)?;
                let start = if steady {
                    let report = sim
                        .start_periodic(crank.angle, crank.speed, steps)
                        .map_err(model_error)?;
                    format!(
                        "initial state: periodic steady state at {:.6} rad/s ({steps} steps per revolution, {} marches, residual {:.1e})",
                        crank.speed, report.marches, report.residual
                    )
                } else {
                    sim.start_quasi_static(crank).map_err(model_error)?;
                    format!(
                        "initial state: kineto-static deflection at crank angle {:.6} rad, speed {:.6} rad/s, moving along with the crank",
                        crank.angle, crank.speed
                    )
                };
                (Engine::Angle(Box::new(sim)), start)
            }
            Drive::Torque => {
                let mut sim = TorqueDrivenSimulation::new(self.mechanism.clone(), options)
                    .map_err(model_error)?;
                let start = if steady {
                    sim.start_periodic(crank.angle, crank.speed, self.torque, steps)
                        .map_err(model_error)?;
                    format!(
                        "initial state: periodic steady state of the angle-driven model at {:.6} rad/s ({steps} steps per revolution), input torque {:.6} N m",
                        crank.speed, self.torque
                    )
                } else {
                    sim.start_quasi_static(crank.angle, crank.speed, self.torque)
                        .map_err(model_error)?;
                    format!(
                        "initial state: crank angle {:.6} rad, speed {:.6} rad/s, input torque {:.6} N m, kineto-static deflection, no elastic velocity",
                        crank.angle, crank.speed, self.torque
                    )
                };
                (Engine::Torque(Box::new(sim)), start)
            }
        };
        let messages = vec![
            format!(
                "model built: {} links, {} elastic dofs",
                self.mechanism.links.len(),
                engine.dof_count()
            ),
            start,
        ];
        Ok((engine, messages))
    }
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
                SectionShape::General { .. } => 0.0,
            },
            Binding::Inertia(i) => m.inertias[i].inertia,
            Binding::DampingAlpha => m.damping.alpha,
            Binding::DampingBeta => m.damping.beta,
            Binding::GravityX => m.gravity[0],
            Binding::GravityY => m.gravity[1],
            Binding::MaxStep => self.settings.max_step,
            Binding::CrankAngle0 => self.crank.angle,
            Binding::CrankSpeed0 => self.crank.speed,
            Binding::CrankAngle if torque_drive => out(&|s| s.crank().angle)?,
            Binding::CrankSpeed if torque_drive => out(&|s| s.crank().speed)?,
            Binding::CrankAcceleration if torque_drive => out(&|s| s.crank().acceleration)?,
            Binding::CrankTorque if torque_drive => self.torque,
            Binding::CrankAngle => self.crank.angle,
            Binding::CrankSpeed => self.crank.speed,
            Binding::CrankAcceleration => self.crank.acceleration,
            Binding::CrankTorque => out(&|s| s.torque())?,
            Binding::ProbeDeflection(i) => out(&|s| s.probe(i).deflection)?,
            Binding::ProbeStress(i) => out(&|s| s.probe(i).stress)?,
            Binding::ProbeBendingMoment(i) => out(&|s| s.probe(i).bending_moment)?,
            Binding::ProbeAxialForce(i) => out(&|s| s.probe(i).axial_force)?,
            Binding::JointX(j) => out(&|s| s.joint_position(j)[0])?,
            Binding::JointY(j) => out(&|s| s.joint_position(j)[1])?,
            Binding::KineticEnergy => out(&|s| s.kinetic_energy())?,
            Binding::StrainEnergy => out(&|s| s.strain_energy())?,
            Binding::DriverWork => out(&|s| s.driver_work())?,
            Binding::DampingWork => out(&|s| s.damping_work())?,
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
            Binding::MaxStep => self.settings.max_step = self.positive(vr, value)?,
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
            Binding::DofCount => self.output(|s| s.dof_count() as i32),
            _ => Err(SlaveError::error(format!(
                "{} is not an Integer",
                self.name(vr)
            ))),
        }
    }

    fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), SlaveError> {
        self.preview.get_mut().take();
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
            _ => Err(SlaveError::error(format!(
                "{} (vr {vr}) is not a settable Integer",
                self.name(vr)
            ))),
        }
    }

    fn get_boolean(&self, vr: u32) -> Result<bool, SlaveError> {
        match self.binding(vr)? {
            Binding::GeometricStiffening => Ok(self.settings.geometric_stiffening),
            Binding::SteadyStateInit => Ok(self.settings.steady_state),
            _ => Err(SlaveError::error(format!(
                "{} is not a Boolean",
                self.name(vr)
            ))),
        }
    }

    fn set_boolean(&mut self, vr: u32, value: bool) -> Result<(), SlaveError> {
        self.preview.get_mut().take();
        match self.binding(vr)? {
            Binding::GeometricStiffening => self.settings.geometric_stiffening = value,
            Binding::SteadyStateInit => self.settings.steady_state = value,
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
        match (self.binding(vr)?, order) {
            (Binding::CrankAngle, 1 | 2) => {
                self.angle_derivatives[order as usize - 1] = Some(value);
                Ok(())
            }
            (Binding::CrankSpeed, 1) => {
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
        self.build()
    }

    fn do_step(&mut self, _current_time: f64, step: f64) -> Result<(), SlaveError> {
        let max_step = self.settings.max_step;
        let engine = self
            .simulation
            .as_mut()
            .ok_or_else(|| SlaveError::error("the model is not initialized"))?;
        match engine {
            Engine::Angle(sim) => {
                let mut start = self.crank;
                if let Some(d1) = self.angle_derivatives[0] {
                    start.speed = d1;
                }
                if let Some(d2) = self.angle_derivatives[1] {
                    start.acceleration = d2;
                }
                sim.advance(step, start, max_step).map_err(model_error)?;
                // The inputs now describe the end of the step until the importer sets new ones.
                self.crank = sim.crank();
                self.angle_derivatives = [None, None];
            }
            Engine::Torque(sim) => {
                sim.advance(step, self.torque, self.torque_rate, max_step)
                    .map_err(model_error)?;
                self.torque += self.torque_rate * step;
                self.torque_rate = 0.0;
            }
        }
        Ok(())
    }

    fn reset(&mut self) -> Result<(), SlaveError> {
        self.mechanism = self.base.clone();
        self.settings = Settings::default();
        self.crank = CrankMotion {
            angle: self.base.driver.reference_angle,
            ..Default::default()
        };
        self.angle_derivatives = [None, None];
        self.torque = 0.0;
        self.torque_rate = 0.0;
        self.simulation = None;
        self.preview.get_mut().take();
        Ok(())
    }

    /// Layout: magic, the parameters (mechanism JSON with its length, max step, the two
    /// Boolean settings), the inputs (crank angle, speed, acceleration, torque, torque rate,
    /// two optional angle derivatives), then a flag and the engine's own state.
    fn snapshot(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(SNAPSHOT_MAGIC);
        let json = self.mechanism.to_json();
        out.extend_from_slice(&(json.len() as u64).to_le_bytes());
        out.extend_from_slice(json.as_bytes());
        out.extend_from_slice(&self.settings.max_step.to_le_bytes());
        out.push(u8::from(self.settings.geometric_stiffening));
        out.push(u8::from(self.settings.steady_state));
        for v in [
            self.crank.angle,
            self.crank.speed,
            self.crank.acceleration,
            self.torque,
            self.torque_rate,
        ] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for d in self.angle_derivatives {
            out.push(u8::from(d.is_some()));
            out.extend_from_slice(&d.unwrap_or(0.0).to_le_bytes());
        }
        match &self.simulation {
            Some(sim) => {
                out.push(1);
                out.extend_from_slice(&sim.snapshot());
            }
            None => out.push(0),
        }
        out
    }

    fn restore(&mut self, bytes: &[u8]) -> Result<(), SlaveError> {
        let bad = |what: &str| SlaveError::error(format!("FMU state rejected: {what}"));
        let mut reader = Reader { bytes };
        if reader.take(8) != Some(&SNAPSHOT_MAGIC[..]) {
            return Err(bad("not a state of this model"));
        }
        let length = reader.u64().ok_or_else(|| bad("truncated"))?;
        if length > bytes.len() as u64 {
            return Err(bad("truncated"));
        }
        let json = reader
            .take(length as usize)
            .and_then(|b| std::str::from_utf8(b).ok())
            .ok_or_else(|| bad("truncated or corrupted parameters"))?;
        let mechanism =
            Mechanism::from_json(json).map_err(|e| bad(&format!("its parameters: {e}")))?;
        if mechanism.links.len() != self.base.links.len()
            || mechanism.joints.len() != self.base.joints.len()
            || mechanism.probes.len() != self.base.probes.len()
            || mechanism.inertias.len() != self.base.inertias.len()
        {
            return Err(bad("it belongs to another mechanism"));
        }
        let flag = |b: Option<u8>| match b {
            Some(0) => Ok(false),
            Some(1) => Ok(true),
            _ => Err(bad("corrupted flag")),
        };
        let settings = Settings {
            max_step: reader.f64().ok_or_else(|| bad("truncated"))?,
            geometric_stiffening: flag(reader.u8())?,
            steady_state: flag(reader.u8())?,
        };
        if !(settings.max_step.is_finite() && settings.max_step > 0.0) {
            return Err(bad("corrupted solver.max_step"));
        }
        let mut inputs = [0.0; 5];
        for v in &mut inputs {
            *v = reader.f64().ok_or_else(|| bad("truncated"))?;
        }
        if inputs.iter().any(|v| !v.is_finite()) {
            return Err(bad("non-finite inputs"));
        }
        let mut derivatives = [None, None];
        for d in &mut derivatives {
            let present = flag(reader.u8())?;
            let value = reader.f64().ok_or_else(|| bad("truncated"))?;
            if !value.is_finite() {
                return Err(bad("non-finite input derivative"));
            }
            *d = present.then_some(value);
        }
        let running = flag(reader.u8())?;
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
        let engine = if running {
            let mut engine = match candidate {
                Some(engine) => engine,
                None => match self.make_engine() {
                    Ok((engine, _)) => engine,
                    Err(e) => {
                        (self.mechanism, self.settings, self.crank) = previous;
                        return Err(bad(&e.to_string()));
                    }
                },
            };
            if let Err(e) = engine.restore(reader.bytes) {
                (self.mechanism, self.settings, self.crank) = previous;
                return Err(bad(&e.to_string()));
            }
            Some(engine)
        } else {
            if !reader.bytes.is_empty() {
                (self.mechanism, self.settings, self.crank) = previous;
                return Err(bad("wrong length"));
            }
            None
        };
        self.simulation = engine;
        self.preview.get_mut().take();
        self.torque = inputs[3];
        self.torque_rate = inputs[4];
        self.angle_derivatives = derivatives;
        Ok(())
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if self.bytes.len() < n {
            return None;
        }
        let (head, tail) = self.bytes.split_at(n);
        self.bytes = tail;
        Some(head)
    }

    fn u8(&mut self) -> Option<u8> {
        self.take(1).map(|b| b[0])
    }

    fn u64(&mut self) -> Option<u64> {
        self.take(8)
            .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }

    fn f64(&mut self) -> Option<f64> {
        self.take(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
    }
}
