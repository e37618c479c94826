//! FMI 2.0 Co-Simulation: the C ABI of an FMU and everything it needs that is not physics.
//! Generic: nothing here knows a concrete model (the only crate import outside this module is
//! the leaf [`crate::codec`]).
//!
//! Call chain of every FMI function:
//!
//! ```text
//!  importer (fmpy, OMSimulator, Simulink, ...)
//!     |  extern "C" fmi2DoStep(c, t, h, ..)          export_fmi2! (ffi.rs): the exported symbol,
//!     v                                                       one line into ffi.rs
//!  ffi::fmi2_do_step(c, t, h, ..)                    ffi.rs: null checks, slices, C strings,
//!     |                                                       catch_unwind (panic -> fmi2Fatal)
//!     v
//!  Instance::do_step(t, h, ..)                       instance.rs: call-sequence table
//!     |                                                       (state_machine.rs), argument checks,
//!     |                                                       logging (logging.rs), error -> status
//!     v
//!  Slave::do_step(t, h)                              the model (safe Rust, knows nothing of FMI)
//! ```
//!
//! `fmi2Instantiate` passes the model's [`SlaveFactory`] down the same chain; the factory is
//! the only thing the concrete model gives this layer.
//!
//! # Exporting the functions: the `export_fmi2!` macro
//!
//! A library that is an FMU invokes [`export_fmi2!`](crate::export_fmi2) once with its
//! factory, e.g. `ked_fmu::export_fmi2!(my_model::create_slave);`; it defines the 34
//! exported `extern "C"` functions (`#[unsafe(export_name = "fmi2DoStep")]`, ...), each one
//! call of its counterpart in `ffi` (`fmi2Instantiate` with the factory). This crate does so
//! once, at its root (`src/lib.rs`), with `crate::fmu::create_slave`. Why a macro and not,
//! say, a factory registered at load time: there is no global state, the factory is a
//! compile-time constant of the exporting library, and the generic layer names no model.
//! The variant `export_fmi2!(factory, prefix = "Name_")` exports the names with a prefix
//! (`Name_fmi2DoStep`), as `FMI2_FUNCTION_PREFIX` does for C FMUs; another cdylib that links
//! this crate (whose own `fmi2*` symbols it then contains) can export a second model that way
//! without colliding. The test FMU `examples/panicking_fmu.rs` is one.
//!
//! # Modules
//!
//! - [`slave`]: the [`Slave`] trait a model implements and the variable table
//!   ([`ModelDescription`]) that is the single source of the getters/setters and of
//!   `modelDescription.xml`.
//! - [`types`]: the FMI 2.0 C types, written by hand with `#[repr(C)]`.
//! - [`state_machine`]: the call-sequence states, the functions and the table of the states
//!   each function is allowed in.
//! - [`logging`]: log categories, the debug-logging settings (`fmi2SetDebugLogging`) and the
//!   sink an instance logs through.
//! - [`fmu_state`]: saved FMU states, their serialized form (a [`crate::codec`] record with a
//!   checksum) and the states an instance has handed out.
//! - [`uri`]: the resource location URI as a path.
//! - [`instance`]: one FMU instance in safe Rust: argument, value-reference and
//!   causality/variability checks, errors and their status.
//! - [`xml`]: `modelDescription.xml` from a [`ModelDescription`] and the standard's rules on
//!   the table ([`check_description`]).
//! - [`ffi`]: the C side of the 34 functions and the export macro, the only unsafe code of
//!   the crate.

pub mod ffi;
pub mod fmu_state;
pub mod instance;
pub mod logging;
pub mod slave;
pub mod state_machine;
pub mod types;
pub mod uri;
pub mod xml;

#[cfg(test)]
pub(crate) mod test_slave;

pub use fmu_state::{FmuState, FmuStates, StateDecodeError};
pub use instance::{Instance, InstanceError};
pub use logging::{DebugLogging, LogCategory, LogSink};
pub use slave::{
    BaseUnit, Capabilities, Causality, DefaultExperiment, DisplayUnit, Initial, ModelDescription,
    Slave, SlaveError, SlaveFactory, Start, UnitDefinition, Variability, Variable, VariableType,
};
pub use state_machine::{Function, ModelState};
pub use xml::{check_description, model_description_xml};
