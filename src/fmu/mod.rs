//! The KED models as FMUs: the variable tables, the slaves behind the FMI layer, and the
//! packaging of `.fmu` archives.
//!
//! An FMU carries its mechanism description in `resources/mechanism.json`; the shared
//! library builds the model from it at `fmi2Instantiate` and checks the GUID against the
//! description it derives from it.

pub mod export;
pub mod slave;
pub mod variables;

use std::path::Path;

use crate::fmi2::slave::{Slave, SlaveError};
use crate::mechanism::Mechanism;

/// File name of the mechanism description inside `resources/`.
pub const MECHANISM_FILE: &str = "mechanism.json";

/// The FMU variants a library can be instantiated as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drive {
    /// Crank angle, speed and acceleration are inputs; the driving torque is an output.
    Angle,
}

impl Drive {
    /// Default model identifier of the variant.
    pub fn model_identifier(self) -> &'static str {
        match self {
            Drive::Angle => variables::ANGLE_DRIVEN_IDENTIFIER,
        }
    }
}

/// Reads the mechanism of an unpacked FMU's `resources/` folder.
pub fn read_resources(resources: &Path) -> Result<Mechanism, SlaveError> {
    let path = resources.join(MECHANISM_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        SlaveError::error(format!(
            "cannot read the mechanism description {}: {e}",
            path.display()
        ))
    })?;
    Mechanism::from_json(&text).map_err(|e| SlaveError::error(format!("{}: {e}", path.display())))
}

/// The [`crate::fmi2::slave::SlaveFactory`] of this library: builds the variant whose GUID
/// matches from the mechanism in `resources`.
pub fn create_slave(guid: &str, resources: Option<&Path>) -> Result<Box<dyn Slave>, SlaveError> {
    let resources = resources.ok_or_else(|| {
        SlaveError::error(
            "no resource location was given: the FMU's resources/ folder holds the mechanism description",
        )
    })?;
    if !resources.is_dir() {
        return Err(SlaveError::error(format!(
            "the resource location {} is not a folder",
            resources.display()
        )));
    }
    let mechanism = read_resources(resources)?;
    let mut known = Vec::new();
    for identifier in [Drive::Angle.model_identifier()] {
        let (description, table) = variables::angle_driven_description(&mechanism, identifier);
        if description.guid == guid {
            return Ok(Box::new(slave::AngleDrivenSlave::new(
                mechanism,
                description,
                table,
            )));
        }
        known.push(description.guid);
    }
    Err(SlaveError::error(format!(
        "GUID mismatch: the importer passed {guid}, but the mechanism in {} gives {}",
        resources.display(),
        known.join(" or ")
    )))
}
