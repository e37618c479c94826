//! A test FMU whose model panics on request, for `tests/fmi_panic.rs`: it proves that a real
//! panic inside a slave is caught at the C boundary (`catch_unwind` in `ked_fmu::fmi2::ffi`)
//! and becomes `fmi2Fatal` instead of unwinding into the host.
//!
//! Built as its own cdylib (`cargo build --release --example panicking_fmu`, see
//! `[[example]]` in `Cargo.toml`), never part of `libked_fmu.so`, the FMU that `ked export`
//! packs. It exports the FMI functions with the prefix `KedPanic_` (`KedPanic_fmi2DoStep`,
//! ...), as `FMI2_FUNCTION_PREFIX` does for C FMUs: it links `ked_fmu`, whose own unprefixed
//! `fmi2*` symbols are therefore in this library too, and the same names twice would not
//! link.
//!
//! The model: `counter` (Integer output) counts the steps; `panic_at` (Integer tunable
//! parameter, start 0 = never) makes the step that would make `counter` reach it panic.
//! No physics, no units.

use std::path::Path;

use ked_fmu::fmi2::slave::{
    Capabilities, Causality, DefaultExperiment, Initial, ModelDescription, Slave, SlaveError,
    Start, Variability, Variable, VariableType,
};

/// GUID of the test FMU.
pub const GUID: &str = "{ked-fmu-test-panicking-fmu-0001}";

const COUNTER: u32 = 0;
const PANIC_AT: u32 = 1;

fn integer(
    name: &str,
    value_reference: u32,
    causality: Causality,
    variability: Variability,
    initial: Option<Initial>,
    start: Option<i32>,
    description: &str,
) -> Variable {
    Variable {
        name: name.to_owned(),
        value_reference,
        variable_type: VariableType::Integer,
        causality,
        variability,
        initial,
        start: start.map(Start::Integer),
        unit: None,
        display_unit: None,
        description: description.to_owned(),
        min: None,
        max: None,
    }
}

fn description() -> ModelDescription {
    ModelDescription {
        model_name: "Panicking test FMU".to_owned(),
        model_identifier: "KedPanic".to_owned(),
        guid: GUID.to_owned(),
        description: "Counts steps and panics on request (tests of the FMI layer only)".to_owned(),
        generation_tool: "ked-fmu tests".to_owned(),
        version: "1.0".to_owned(),
        unit_definitions: Vec::new(),
        variables: vec![
            integer(
                "counter",
                COUNTER,
                Causality::Output,
                Variability::Discrete,
                None,
                None,
                "Number of steps taken",
            ),
            integer(
                "panic_at",
                PANIC_AT,
                Causality::Parameter,
                Variability::Tunable,
                Some(Initial::Exact),
                Some(0),
                "The step that would make counter reach this value panics (0: never)",
            ),
        ],
        default_experiment: DefaultExperiment {
            start_time: 0.0,
            stop_time: 1.0,
            tolerance: 1e-6,
            step_size: 0.1,
        },
        capabilities: Capabilities {
            can_handle_variable_communication_step_size: true,
            can_interpolate_inputs: false,
            max_output_derivative_order: 0,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: false,
        },
        output_dependencies: Default::default(),
    }
}

struct PanickingSlave {
    description: ModelDescription,
    counter: i32,
    panic_at: i32,
}

fn unknown(value_reference: u32) -> SlaveError {
    SlaveError::error(format!("no variable has value reference {value_reference}"))
}

fn unsupported(what: &str) -> SlaveError {
    SlaveError::error(format!("{what} is not provided by this test FMU"))
}

impl Slave for PanickingSlave {
    fn description(&self) -> &ModelDescription {
        &self.description
    }

    fn get_real(&self, value_reference: u32) -> Result<f64, SlaveError> {
        Err(unknown(value_reference))
    }

    fn set_real(&mut self, value_reference: u32, _: f64) -> Result<(), SlaveError> {
        Err(unknown(value_reference))
    }

    fn get_integer(&self, value_reference: u32) -> Result<i32, SlaveError> {
        match value_reference {
            COUNTER => Ok(self.counter),
            PANIC_AT => Ok(self.panic_at),
            other => Err(unknown(other)),
        }
    }

    fn set_integer(&mut self, value_reference: u32, value: i32) -> Result<(), SlaveError> {
        match value_reference {
            PANIC_AT => {
                self.panic_at = value;
                Ok(())
            }
            other => Err(unknown(other)),
        }
    }

    fn get_boolean(&self, value_reference: u32) -> Result<bool, SlaveError> {
        Err(unknown(value_reference))
    }

    fn set_boolean(&mut self, value_reference: u32, _: bool) -> Result<(), SlaveError> {
        Err(unknown(value_reference))
    }

    fn get_string(&self, value_reference: u32) -> Result<String, SlaveError> {
        Err(unknown(value_reference))
    }

    fn set_string(&mut self, value_reference: u32, _: &str) -> Result<(), SlaveError> {
        Err(unknown(value_reference))
    }

    fn set_real_input_derivative(&mut self, _: u32, _: i32, _: f64) -> Result<(), SlaveError> {
        Err(unsupported("input derivatives"))
    }

    fn get_real_output_derivative(&self, _: u32, _: i32) -> Result<f64, SlaveError> {
        Err(unsupported("output derivatives"))
    }

    fn setup_experiment(&mut self, _: f64, _: Option<f64>) -> Result<(), SlaveError> {
        Ok(())
    }

    fn exit_initialization(&mut self) -> Result<Vec<String>, SlaveError> {
        Ok(vec![format!("panic_at = {}", self.panic_at)])
    }

    fn do_step(&mut self, current_time: f64, _: f64) -> Result<(), SlaveError> {
        if self.panic_at != 0 && self.counter + 1 == self.panic_at {
            panic!(
                "deliberate panic of the test FMU at step {} (t = {current_time} s)",
                self.panic_at
            );
        }
        self.counter += 1;
        Ok(())
    }

    fn reset(&mut self) -> Result<(), SlaveError> {
        self.counter = 0;
        self.panic_at = 0;
        Ok(())
    }

    fn snapshot(&self) -> Vec<u8> {
        [self.counter.to_le_bytes(), self.panic_at.to_le_bytes()].concat()
    }

    fn restore(&mut self, bytes: &[u8]) -> Result<(), SlaveError> {
        let field = |i: usize| {
            bytes
                .get(4 * i..4 * i + 4)
                .and_then(|b| b.try_into().ok())
                .map(i32::from_le_bytes)
        };
        match (bytes.len(), field(0), field(1)) {
            (8, Some(counter), Some(panic_at)) => {
                self.counter = counter;
                self.panic_at = panic_at;
                Ok(())
            }
            _ => Err(SlaveError::error("not a state of the test FMU")),
        }
    }
}

/// The factory of the test FMU (no resources needed).
fn create(guid: &str, _: Option<&Path>) -> Result<Box<dyn Slave>, SlaveError> {
    if guid != GUID {
        return Err(SlaveError::error(format!(
            "GUID mismatch: the importer passed {guid}, this test FMU is {GUID}"
        )));
    }
    Ok(Box::new(PanickingSlave {
        description: description(),
        counter: 0,
        panic_at: 0,
    }))
}

ked_fmu::export_fmi2!(create, prefix = "KedPanic_");
