//! What the FMI 2.0 layer needs from a model: the [`Slave`] trait, the variable table and the
//! model-description data. A model implements [`Slave`] in safe Rust and knows nothing of the
//! C ABI; the FMI layer knows nothing of the model's physics.

use std::path::Path;

/// Errors a slave reports to the FMI layer. The message names the offending value; the FMI
/// layer logs it and maps it to a status with [`InstanceError::status`](super::instance::InstanceError::status).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SlaveError {
    /// Bad input from the importer (a value, a reference, a call that is not supported):
    /// reported as `fmi2Error`.
    #[error("{0}")]
    Error(String),
    /// The model cannot go on (state corrupted): reported as `fmi2Fatal`.
    #[error("{0}")]
    Fatal(String),
}

impl SlaveError {
    /// Shorthand for an [`SlaveError::Error`] with a message.
    pub fn error(message: impl Into<String>) -> Self {
        SlaveError::Error(message.into())
    }
}

/// Type of a model variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VariableType {
    Real,
    Integer,
    Boolean,
    String,
}

/// FMI 2.0 causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
}

/// FMI 2.0 variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// FMI 2.0 `initial` attribute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

/// Start value of a variable.
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

/// One row of the variable table: the single source of the getters/setters and of
/// `modelDescription.xml`.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Structured name, e.g. `rocker.midspan.stress`.
    pub name: String,
    /// Value reference, unique within its type.
    pub value_reference: u32,
    pub variable_type: VariableType,
    pub causality: Causality,
    pub variability: Variability,
    /// `None` where the standard forbids the attribute or its default applies.
    pub initial: Option<Initial>,
    /// Start value; required for inputs, parameters and exact/approx variables.
    pub start: Option<Start>,
    /// Unit name (one of the [`UnitDefinition`]s), Real variables only.
    pub unit: Option<String>,
    /// Display unit name (one of the unit's display units), Real variables only.
    pub display_unit: Option<String>,
    /// Human-readable description, with the unit in words where it helps.
    pub description: String,
    /// Declared range (`min`, `max` attributes; inclusive, in the variable's unit), Real and
    /// Integer variables only; `None` where the variable has no fixed bound.
    pub min: Option<f64>,
    pub max: Option<f64>,
}

/// SI base-unit exponents of a unit plus its factor to SI, as in `<BaseUnit>`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BaseUnit {
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub a: i32,
    pub k: i32,
    pub mol: i32,
    pub cd: i32,
    pub rad: i32,
    pub factor: f64,
    pub offset: f64,
}

/// A display unit: value_display = factor * value + offset.
#[derive(Debug, Clone, PartialEq)]
pub struct DisplayUnit {
    pub name: String,
    pub factor: f64,
    pub offset: f64,
}

/// One `<Unit>` of `<UnitDefinitions>`.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitDefinition {
    pub name: String,
    pub base_unit: BaseUnit,
    pub display_units: Vec<DisplayUnit>,
}

/// `<DefaultExperiment>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefaultExperiment {
    /// \[s\]
    pub start_time: f64,
    /// \[s\]
    pub stop_time: f64,
    /// Relative tolerance.
    pub tolerance: f64,
    /// Suggested communication step \[s\].
    pub step_size: f64,
}

/// Co-simulation capability flags of `<CoSimulation>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capabilities {
    pub can_handle_variable_communication_step_size: bool,
    pub can_interpolate_inputs: bool,
    pub max_output_derivative_order: u32,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    /// `providesDirectionalDerivative`: [`Slave::directional_derivative`] answers.
    pub provides_directional_derivative: bool,
}

/// Everything `modelDescription.xml` says about a model.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    pub model_name: String,
    /// Also the name of the shared library in `binaries/<platform>/`.
    pub model_identifier: String,
    pub guid: String,
    pub description: String,
    pub generation_tool: String,
    pub version: String,
    pub unit_definitions: Vec<UnitDefinition>,
    pub variables: Vec<Variable>,
    pub default_experiment: DefaultExperiment,
    pub capabilities: Capabilities,
    /// `ModelStructure/Outputs` dependencies: for an output's name, the value references of
    /// the Real inputs it depends on directly at a communication point (empty: on none, only
    /// on the state). An output not in the map depends on every input (no `dependencies`
    /// attribute).
    pub output_dependencies: std::collections::BTreeMap<String, Vec<u32>>,
}

/// Where a slave tells the progress of a long call while it runs (`logEvents`, through the
/// instance's logger): one message per call of the function.
pub type Progress = std::sync::Arc<dyn Fn(&str) + Send + Sync>;

/// A model behind an FMU instance, in safe Rust.
///
/// The FMI layer has already checked the call sequence, null pointers, that each value
/// reference exists in [`Slave::description`] and that the variable may be set in the
/// current state (causality and variability); the slave checks the values themselves
/// (finite, in range).
pub trait Slave: Send {
    /// The model description (variables, units, capabilities). Constant for the instance.
    fn description(&self) -> &ModelDescription;

    fn get_real(&self, value_reference: u32) -> Result<f64, SlaveError>;
    fn set_real(&mut self, value_reference: u32, value: f64) -> Result<(), SlaveError>;
    fn get_integer(&self, value_reference: u32) -> Result<i32, SlaveError>;
    fn set_integer(&mut self, value_reference: u32, value: i32) -> Result<(), SlaveError>;
    fn get_boolean(&self, value_reference: u32) -> Result<bool, SlaveError>;
    fn set_boolean(&mut self, value_reference: u32, value: bool) -> Result<(), SlaveError>;
    fn get_string(&self, value_reference: u32) -> Result<String, SlaveError>;
    fn set_string(&mut self, value_reference: u32, value: &str) -> Result<(), SlaveError>;

    /// `fmi2SetRealInputDerivatives`: the `order`-th time derivative (1 or 2) of an input at
    /// the current communication point.
    fn set_real_input_derivative(
        &mut self,
        value_reference: u32,
        order: i32,
        value: f64,
    ) -> Result<(), SlaveError>;

    /// `fmi2GetRealOutputDerivatives`.
    fn get_real_output_derivative(
        &self,
        value_reference: u32,
        order: i32,
    ) -> Result<f64, SlaveError>;

    /// `fmi2EnterInitializationMode` / `fmi2SetupExperiment` data: the start time \[s\] and the
    /// stop time if defined \[s\].
    fn setup_experiment(
        &mut self,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<(), SlaveError>;

    /// `fmi2ExitInitializationMode`: the parameters are now fixed; build the model and its
    /// initial state. Messages worth logging (e.g. what the initial state is) are returned.
    fn exit_initialization(&mut self) -> Result<Vec<String>, SlaveError>;

    /// Where to tell the progress of the call that follows (`Some`, set by the FMI layer
    /// before `fmi2ExitInitializationMode` and before `fmi2GetReal` in initialization mode,
    /// which may build the initial state) until `None` after it; each message is logged at
    /// once. The default: no progress told.
    fn observe_progress(&mut self, progress: Option<Progress>) {
        let _ = progress;
    }

    /// `fmi2DoStep` from `current_time` \[s\] over `step` \[s\] (> 0, already checked).
    fn do_step(&mut self, current_time: f64, step: f64) -> Result<(), SlaveError>;

    /// `fmi2Reset`: back to the state after instantiation (start values).
    fn reset(&mut self) -> Result<(), SlaveError>;

    /// The complete state as bytes (used by get/set and serialize FMU state). Must round-trip
    /// bit for bit through [`Slave::restore`].
    fn snapshot(&self) -> Vec<u8>;

    /// Restore a state produced by [`Slave::snapshot`] of an instance of the same model
    /// (same description); anything else is rejected with an error, never a panic.
    fn restore(&mut self, bytes: &[u8]) -> Result<(), SlaveError>;

    /// `fmi2GetDirectionalDerivative` at the current communication point: `out[i]` =
    /// sum over j of d(unknowns\[i\]) / d(knowns\[j\]) `seed[j]`, the unknowns Real outputs and
    /// the knowns Real inputs (checked by the FMI layer, as the equal lengths). The default:
    /// not provided.
    fn directional_derivative(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<(), SlaveError> {
        let _ = (unknowns, knowns, seed, out);
        Err(SlaveError::error(
            "directional derivatives are not provided (providesDirectionalDerivative=\"false\").",
        ))
    }

    /// Warnings raised by the last `fmi2ExitInitializationMode` or `fmi2DoStep` (each once):
    /// the call then returns `fmi2Warning` and logs them under `logStatusWarning`. The
    /// default has none.
    fn take_warnings(&mut self) -> Vec<String> {
        Vec::new()
    }
}

/// Creates a slave for `fmi2Instantiate`: a model kind's entry point. It checks `guid`
/// against the model it builds from `resources` (the FMU's unpacked `resources/` folder) and
/// returns an error naming both GUIDs on mismatch.
pub type SlaveFactory =
    fn(guid: &str, resources: Option<&Path>) -> Result<Box<dyn Slave>, SlaveError>;
