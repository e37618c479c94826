//! The KED models as FMUs: the variable tables, the slaves behind the FMI layer, the
//! packaging of `.fmu` archives (with their terminals) and of `.ssp` packages.
//!
//! An FMU carries its mechanism description in `resources/mechanism.json`; the shared
//! library builds the model from it at `fmi2Instantiate` and checks the GUID against the
//! description it derives from it.

pub mod export;
pub mod platform;
pub mod slave;
pub mod ssp;
pub mod terminals;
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

    /// Model identifier of the variant of the built-in benchmark,
    /// `model_identifier(&Mechanism::four_bar_benchmark(), self)`.
    pub fn model_identifier(self) -> &'static str {
        match self {
            Drive::Angle => "FourBarKED",
            Drive::Torque => "FourBarKED_Torque",
        }
    }

    /// What the variant appends to a description's model identifier.
    pub fn identifier_suffix(self) -> &'static str {
        match self {
            Drive::Angle => "",
            Drive::Torque => "_Torque",
        }
    }
}

/// The `name` of a description as a C identifier: every run of characters other than ASCII
/// letters, digits and `_` becomes one `_`, leading and trailing ones dropped; `KED_` goes
/// before a leading digit; an empty result is `KED`. "Nath & Ghosh four-bar" gives
/// `Nath_Ghosh_four_bar`.
pub fn sanitized_identifier(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c);
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    let trimmed = out.trim_matches('_');
    match trimmed.chars().next() {
        None => "KED".into(),
        Some(c) if c.is_ascii_digit() => format!("KED_{trimmed}"),
        Some(_) => trimmed.into(),
    }
}

/// The model identifier of the `drive` variant of `mechanism`: its `model_identifier` field,
/// else its sanitized `name` ([`sanitized_identifier`]), with `_Torque` appended for the
/// torque drive (the benchmark's: `FourBarKED`, `FourBarKED_Torque`).
pub fn model_identifier(mechanism: &Mechanism, drive: Drive) -> String {
    let base = match &mechanism.model_identifier {
        Some(id) => id.clone(),
        None => sanitized_identifier(&mechanism.name),
    };
    format!("{base}{}", drive.identifier_suffix())
}

/// Name of the rigid inertia that stands for a motor rotor on the crank (torque drive).
pub const DRIVE_INERTIA: &str = "drive";

/// The mechanism the `drive` variant simulates: for the torque drive, `mechanism` with a rigid
/// inertia named `drive` (default 0) turning with the crank at its pivot, unless it has one.
pub fn variant_mechanism(mechanism: &Mechanism, drive: Drive) -> Mechanism {
    let mut m = mechanism.clone();
    if drive == Drive::Torque && !m.inertias.iter().any(|i| i.name == DRIVE_INERTIA) {
        m.inertias.push(crate::mechanism::Inertia {
            name: DRIVE_INERTIA.into(),
            joint: m.driver_pivot().expect("validated").to_string(),
            link: m.driver.link.clone(),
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
            variables::description(&variant, drive, &model_identifier(&mechanism, drive));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_come_from_the_description() {
        let benchmark = Mechanism::four_bar_benchmark();
        for drive in Drive::ALL {
            assert_eq!(
                model_identifier(&benchmark, drive),
                drive.model_identifier()
            );
        }
        let mut m = benchmark.clone();
        m.model_identifier = None;
        m.name = "Watt six-bar (2nd try)".into();
        assert_eq!(model_identifier(&m, Drive::Angle), "Watt_six_bar_2nd_try");
        assert_eq!(
            model_identifier(&m, Drive::Torque),
            "Watt_six_bar_2nd_try_Torque"
        );
        for (name, identifier) in [
            ("6-bar", "KED_6_bar"),
            ("  ", "KED"),
            ("__x__", "x"),
            ("Presse Ä1", "Presse_1"),
        ] {
            assert_eq!(sanitized_identifier(name), identifier, "{name}");
        }
        // The GUID does not depend on the identifier, given or derived.
        let (a, _) = variables::description(&benchmark, Drive::Angle, "A");
        let mut renamed = benchmark.clone();
        renamed.model_identifier = Some("Other".into());
        let (b, _) = variables::description(&renamed, Drive::Angle, "B");
        assert_eq!(a.guid, b.guid);
    }
}
