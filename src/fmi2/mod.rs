//! FMI 2.0 Co-Simulation: the C ABI of the FMU and everything it needs that is not physics.
//!
//! Call chain of every FMI function:
//!
//! ```text
//!  importer (fmpy, OMSimulator, Simulink, ...)
//!     |  extern "C" fmi2DoStep(c, t, h, ..)          ffi.rs: null checks, slices, C strings,
//!     v                                                       catch_unwind (panic -> fmi2Fatal)
//!  Instance::do_step(t, h, ..)                       instance.rs: call-sequence table, argument
//!     |                                                       checks, logging, error -> status
//!     v
//!  Slave::do_step(t, h)                              the model (safe Rust, knows nothing of FMI)
//! ```
//!
//! - [`slave`]: the [`Slave`] trait a model implements and the variable table
//!   ([`ModelDescription`]) that is the single source of the getters/setters and of
//!   `modelDescription.xml`.
//! - [`types`]: the FMI 2.0 C types, written by hand with `#[repr(C)]`.
//! - [`instance`]: one FMU instance in safe Rust: the state machine, value-reference and
//!   causality/variability checks, FMU states and their serialized form.
//! - [`xml`]: `modelDescription.xml` from a [`ModelDescription`] and the standard's rules on
//!   the table ([`check_description`]).
//! - `ffi`: the 34 exported `fmi2*` functions, the only unsafe code of the crate. They create
//!   slaves with `crate::fmu::create_slave` (a [`SlaveFactory`]).

pub mod instance;
pub mod slave;
pub mod types;
pub mod xml;

mod ffi;

pub use instance::{
    FmuState, Function, Instance, InstanceError, LogCategory, LogSink, ModelState, StateDecodeError,
};
pub use slave::{
    BaseUnit, Capabilities, Causality, DefaultExperiment, DisplayUnit, Initial, ModelDescription,
    Slave, SlaveError, SlaveFactory, Start, UnitDefinition, Variability, Variable, VariableType,
};
pub use xml::{check_description, model_description_xml};
