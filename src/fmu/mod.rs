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
    /// The torque on the crank is the input; crank angle, speed and acceleration are outputs.
    Torque,
}

impl Drive {
    /// Both variants.
    pub const ALL: [Drive; 2] = [Drive::Angle, Drive::Torque];

    /// Default model identifier of the variant.
    pub fn model_identifier(self) -> &'static str {
        match self {
            Drive::Angle => "FourBarKED",
            Drive::Torque => "FourBarKED_Torque",
        }
    }
}

/// Name of the rigid inertia that stands for a motor rotor on the crank (torque drive).
pub const DRIVE_INERTIA: &str = "drive";

/// The mechanism the `drive` variant simulates: for the torque drive, `mechanism` with a rigid
/// inertia named `drive` (default 0) turning with the crank at its pivot, unless it has one.
pub fn variant_mechanism(mechanism: &Mechanism, drive: Drive) -> Mechanism {
    let mut m = mechanism.clone();
    if drive == Drive::Torque && !m.inertias.iter().any(|i| i.name == DRIVE_INERTIA) {
        let crank = m.driver_index();
        m.inertias.push(crate::mechanism::Inertia {
            name: DRIVE_INERTIA.into(),
            joint: m.links[crank].joints[0].clone(),
            link: m.links[crank].name.clone(),
            inertia: 0.0,
            mass: 0.0,
        });
    }
    m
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
    for drive in Drive::ALL {
        let variant = variant_mechanism(&mechanism, drive);
        let (description, table) =
            variables::description(&variant, drive, drive.model_identifier());
        if description.guid == guid {
            return Ok(Box::new(slave::KedSlave::new(
                drive,
                variant,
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
