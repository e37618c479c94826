//! SSP 1.0 packages (System Structure and Parameterization, Modelica Association): one FMU as
//! the single component of a system, with the description's parameter values as a parameter
//! set.
//!
//! The `.ssp` file is a deflate zip holding
//! - `SystemStructure.ssd` (namespace `http://ssp-standard.org/SSP1/SystemStructureDescription`,
//!   `version="1.0"`): a system named after the model identifier whose one `Component`
//!   (`type="application/x-fmu-sharedlibrary"`, `implementation="CoSimulation"`) is the FMU at
//!   `resources/<id>.fmu`. Its `Connectors` are the FMU's variables of causality input, output,
//!   parameter and calculatedParameter (SSP 1.0 has no connector kind for locals; the kind is
//!   the causality, as SSP 1.0 requires for FMI 2.0), each typed `ssc:Real` (with its unit),
//!   `ssc:Integer`, `ssc:Boolean` or `ssc:String`. One `ParameterBinding` references the
//!   parameter set. `Units` repeats the FMU's unit definitions (SI base-unit exponents, factor,
//!   offset) and `DefaultExperiment` its start and stop time.
//! - `resources/<id>.fmu`, the FMU exactly as `ked export` writes it.
//! - `resources/<id>.ssv` (`ssv:ParameterSet`, `version="1.0"`): every variable of causality
//!   parameter (fixed and tunable alike: an SSP importer applies the set before
//!   initialization, where both may be set) with its start value from the description, in the
//!   variable's unit, which the set's `Units` defines. Names are the FMU's variable names
//!   (the binding has no prefix), so editing a value in the `.ssv` changes the simulation
//!   without touching the FMU.
//!
//! Relative URIs (`source`) resolve against the `.ssd`, as SSP 1.0 says.

use std::io::Write;
use std::path::{Path, PathBuf};

use quick_xml::Writer;

use crate::fmi2::slave::{
    BaseUnit, Causality, ModelDescription, Start, UnitDefinition, Variable, VariableType,
};
use crate::fmi2::xml::format_real;
use crate::mechanism::Mechanism;

use super::Drive;
use super::export::{Binary, ExportError, export_fmu_binaries};
use super::terminals::{attribute, declaration};

/// Name of the system structure description at the package's root.
pub const SSD_FILE: &str = "SystemStructure.ssd";

const SSD_NAMESPACE: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const SSC_NAMESPACE: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const SSV_NAMESPACE: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";

/// Errors of the SSP export.
#[derive(Debug, thiserror::Error)]
pub enum SspError {
    #[error(transparent)]
    Fmu(#[from] ExportError),
    #[error("cannot write the SSP package {path}: {message}")]
    Write { path: PathBuf, message: String },
}

/// Path of the FMU inside the package.
pub fn fmu_path(md: &ModelDescription) -> String {
    format!("resources/{}.fmu", md.model_identifier)
}

/// Path of the parameter set inside the package.
pub fn parameter_set_path(md: &ModelDescription) -> String {
    format!("resources/{}.ssv", md.model_identifier)
}

/// SSP connector kind of a causality; `None` for the causalities SSP 1.0 has no kind for
/// (local, independent).
fn connector_kind(causality: Causality) -> Option<&'static str> {
    match causality {
        Causality::Input => Some("input"),
        Causality::Output => Some("output"),
        Causality::Parameter => Some("parameter"),
        Causality::CalculatedParameter => Some("calculatedParameter"),
        Causality::Local | Causality::Independent => None,
    }
}

fn type_element(variable_type: VariableType) -> &'static str {
    match variable_type {
        VariableType::Real => "Real",
        VariableType::Integer => "Integer",
        VariableType::Boolean => "Boolean",
        VariableType::String => "String",
    }
}

/// `units` as the `Units` element `element` (`ssd:Units`, `ssv:Units`).
fn write_units<W: Write>(
    w: &mut Writer<W>,
    element: &str,
    units: &[&UnitDefinition],
) -> std::io::Result<()> {
    w.create_element(element).write_inner_content(|w| {
        for unit in units {
            let BaseUnit {
                kg,
                m,
                s,
                a,
                k,
                mol,
                cd,
                rad,
                factor,
                offset,
            } = unit.base_unit;
            let mut base: Vec<(&str, String)> = [
                ("kg", kg),
                ("m", m),
                ("s", s),
                ("A", a),
                ("K", k),
                ("mol", mol),
                ("cd", cd),
                ("rad", rad),
            ]
            .into_iter()
            .filter(|&(_, exponent)| exponent != 0)
            .map(|(name, exponent)| (name, exponent.to_string()))
            .collect();
            if factor != 1.0 {
                base.push(("factor", format_real(factor)));
            }
            if offset != 0.0 {
                base.push(("offset", format_real(offset)));
            }
            w.create_element("ssc:Unit")
                .with_attribute(attribute("name", &unit.name))
                .write_inner_content(|w| {
                    w.create_element("ssc:BaseUnit")
                        .with_attributes(base.iter().map(|(name, value)| attribute(name, value)))
                        .write_empty()
                        .map(|_| ())
                })?;
        }
        Ok(())
    })?;
    Ok(())
}

/// The unit definitions of `md` that the variables selected by `used` refer to, in the
/// description's order.
fn units_of(md: &ModelDescription, used: impl Fn(&Variable) -> bool) -> Vec<&UnitDefinition> {
    md.unit_definitions
        .iter()
        .filter(|u| {
            md.variables
                .iter()
                .any(|v| used(v) && v.unit.as_deref() == Some(u.name.as_str()))
        })
        .collect()
}

fn finish(writer: Writer<Vec<u8>>) -> std::io::Result<String> {
    let mut bytes = writer.into_inner();
    bytes.push(b'\n');
    String::from_utf8(bytes).map_err(std::io::Error::other)
}

/// The inside of the FMU's `ssd:Component`: its connectors and its parameter binding.
fn write_component<W: Write>(w: &mut Writer<W>, md: &ModelDescription) -> std::io::Result<()> {
    w.create_element("ssd:Connectors")
        .write_inner_content(|w| {
            for v in &md.variables {
                let Some(kind) = connector_kind(v.causality) else {
                    continue;
                };
                w.create_element("ssd:Connector")
                    .with_attribute(attribute("name", &v.name))
                    .with_attribute(attribute("kind", kind))
                    .with_attribute(attribute("description", &v.description))
                    .write_inner_content(|w| {
                        let mut ty =
                            w.create_element(format!("ssc:{}", type_element(v.variable_type)));
                        if let Some(unit) = &v.unit {
                            ty = ty.with_attribute(attribute("unit", unit));
                        }
                        ty.write_empty().map(|_| ())
                    })?;
            }
            Ok(())
        })?;
    w.create_element("ssd:ParameterBindings")
        .write_inner_content(|w| {
            w.create_element("ssd:ParameterBinding")
                .with_attribute(attribute("type", "application/x-ssp-parameter-set"))
                .with_attribute(attribute("source", &parameter_set_path(md)))
                .write_empty()
                .map(|_| ())
        })
        .map(|_| ())
}

/// `SystemStructure.ssd` of the package of the FMU described by `md`.
pub fn system_structure_xml(md: &ModelDescription) -> std::io::Result<String> {
    let mut writer = Writer::new_with_indent(Vec::new(), b' ', 2);
    declaration(&mut writer)?;
    let connected = |v: &Variable| connector_kind(v.causality).is_some();
    let units = units_of(md, connected);
    writer
        .create_element("ssd:SystemStructureDescription")
        .with_attribute(attribute("xmlns:ssd", SSD_NAMESPACE))
        .with_attribute(attribute("xmlns:ssc", SSC_NAMESPACE))
        .with_attribute(attribute("version", "1.0"))
        .with_attribute(attribute("name", &md.model_name))
        .with_attribute(attribute("description", &md.description))
        .with_attribute(attribute("generationTool", &md.generation_tool))
        .write_inner_content(|w| {
            w.create_element("ssd:System")
                .with_attribute(attribute("name", &md.model_identifier))
                .with_attribute(attribute("description", &md.description))
                .write_inner_content(|w| {
                    w.create_element("ssd:Elements").write_inner_content(|w| {
                        w.create_element("ssd:Component")
                            .with_attribute(attribute("name", &md.model_identifier))
                            .with_attribute(attribute("type", "application/x-fmu-sharedlibrary"))
                            .with_attribute(attribute("source", &fmu_path(md)))
                            .with_attribute(attribute("implementation", "CoSimulation"))
                            .write_inner_content(|w| write_component(w, md))?;
                        Ok(())
                    })?;
                    Ok(())
                })?;
            if !units.is_empty() {
                write_units(w, "ssd:Units", &units)?;
            }
            let experiment = &md.default_experiment;
            w.create_element("ssd:DefaultExperiment")
                .with_attribute(attribute("startTime", &format_real(experiment.start_time)))
                .with_attribute(attribute("stopTime", &format_real(experiment.stop_time)))
                .write_empty()?;
            Ok(())
        })?;
    finish(writer)
}

/// The `.ssv` parameter set: every parameter of `md` at its start value.
pub fn parameter_set_xml(md: &ModelDescription) -> std::io::Result<String> {
    let mut writer = Writer::new_with_indent(Vec::new(), b' ', 2);
    declaration(&mut writer)?;
    let parameter = |v: &Variable| v.causality == Causality::Parameter;
    let units = units_of(md, parameter);
    writer
        .create_element("ssv:ParameterSet")
        .with_attribute(attribute("xmlns:ssv", SSV_NAMESPACE))
        .with_attribute(attribute("xmlns:ssc", SSC_NAMESPACE))
        .with_attribute(attribute("version", "1.0"))
        .with_attribute(attribute("name", &md.model_identifier))
        .with_attribute(attribute(
            "description",
            &format!("Parameter values of the description of {}", md.model_name),
        ))
        .with_attribute(attribute("generationTool", &md.generation_tool))
        .write_inner_content(|w| {
            w.create_element("ssv:Parameters")
                .write_inner_content(|w| {
                    for v in md.variables.iter().filter(|v| parameter(v)) {
                        let Some(start) = &v.start else { continue };
                        let (element, value) = match start {
                            Start::Real(x) => ("ssv:Real", format_real(*x)),
                            Start::Integer(x) => ("ssv:Integer", x.to_string()),
                            Start::Boolean(x) => ("ssv:Boolean", x.to_string()),
                            Start::String(x) => ("ssv:String", x.clone()),
                        };
                        w.create_element("ssv:Parameter")
                            .with_attribute(attribute("name", &v.name))
                            .with_attribute(attribute("description", &v.description))
                            .write_inner_content(|w| {
                                let mut e = w
                                    .create_element(element)
                                    .with_attribute(attribute("value", &value));
                                if let (Start::Real(_), Some(unit)) = (start, &v.unit) {
                                    e = e.with_attribute(attribute("unit", unit));
                                }
                                e.write_empty().map(|_| ())
                            })?;
                    }
                    Ok(())
                })?;
            if !units.is_empty() {
                write_units(w, "ssv:Units", &units)?;
            }
            Ok(())
        })?;
    finish(writer)
}

/// Writes the SSP package of the FMU `fmu` (the bytes of the `.fmu` described by `md`) to
/// `output`.
pub fn write_ssp(md: &ModelDescription, fmu: &[u8], output: &Path) -> Result<(), SspError> {
    let write_error = |e: &dyn std::fmt::Display| SspError::Write {
        path: output.to_path_buf(),
        message: e.to_string(),
    };
    let entries: [(String, Vec<u8>); 3] = [
        (
            SSD_FILE.into(),
            system_structure_xml(md)
                .map_err(|e| write_error(&e))?
                .into_bytes(),
        ),
        (fmu_path(md), fmu.to_vec()),
        (
            parameter_set_path(md),
            parameter_set_xml(md)
                .map_err(|e| write_error(&e))?
                .into_bytes(),
        ),
    ];
    let file = std::fs::File::create(output).map_err(|e| write_error(&e))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    for (name, bytes) in entries {
        zip.start_file(name, options).map_err(|e| write_error(&e))?;
        zip.write_all(&bytes).map_err(|e| write_error(&e))?;
    }
    zip.finish().map_err(|e| write_error(&e))?;
    Ok(())
}

/// Writes the SSP package of the `drive` FMU of `mechanism` to `output`: the FMU as
/// [`export_fmu`](super::export::export_fmu) writes it (through a temporary file in the system's temporary folder, named
/// after the process and `output`, removed again), its system structure and its parameter set.
pub fn export_ssp(
    mechanism: &Mechanism,
    drive: Drive,
    model_identifier: &str,
    binaries: &[Binary],
    output: &Path,
) -> Result<ModelDescription, SspError> {
    let output_name = output
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let temporary = std::env::temp_dir().join(format!(
        "ked-ssp-{}-{output_name}-{model_identifier}.fmu",
        std::process::id()
    ));
    let exported = export_fmu_binaries(mechanism, drive, model_identifier, binaries, &temporary);
    let fmu = exported.and_then(|md| {
        std::fs::read(&temporary)
            .map(|bytes| (md, bytes))
            .map_err(|e| ExportError::Write {
                path: temporary.clone(),
                message: e.to_string(),
            })
    });
    let _ = std::fs::remove_file(&temporary);
    let (md, fmu) = fmu?;
    write_ssp(&md, &fmu, output)?;
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmu::{model_identifier, variables, variant_mechanism};

    fn benchmark(drive: Drive) -> ModelDescription {
        let m = Mechanism::four_bar_benchmark();
        let variant = variant_mechanism(&m, drive);
        variables::description(&variant, drive, &model_identifier(&m, drive)).0
    }

    #[test]
    fn system_structure_has_a_connector_per_interface_variable() {
        for drive in Drive::ALL {
            let md = benchmark(drive);
            let ssd = system_structure_xml(&md).unwrap();
            let interface: Vec<_> = md
                .variables
                .iter()
                .filter(|v| connector_kind(v.causality).is_some())
                .collect();
            assert_eq!(ssd.matches("<ssd:Connector ").count(), interface.len());
            for v in interface {
                let kind = connector_kind(v.causality).unwrap();
                assert!(
                    ssd.contains(&format!(
                        "<ssd:Connector name=\"{}\" kind=\"{kind}\"",
                        v.name
                    )),
                    "{}",
                    v.name
                );
                if let Some(unit) = &v.unit {
                    assert!(
                        ssd.contains(&format!("<ssc:Unit name=\"{unit}\">")),
                        "{unit}"
                    );
                }
            }
            assert!(ssd.contains(&format!("source=\"resources/{}.fmu\"", md.model_identifier)));
            assert!(ssd.contains(&format!(
                "<ssd:ParameterBinding type=\"application/x-ssp-parameter-set\" source=\"resources/{}.ssv\"/>",
                md.model_identifier
            )));
        }
    }

    #[test]
    fn parameter_set_holds_every_parameter_at_its_start_value() {
        let md = benchmark(Drive::Torque);
        let ssv = parameter_set_xml(&md).unwrap();
        let parameters: Vec<_> = md
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Parameter)
            .collect();
        assert!(parameters.len() > 10);
        assert_eq!(ssv.matches("<ssv:Parameter ").count(), parameters.len());
        let at = |name: &str| {
            let start = ssv
                .find(&format!("<ssv:Parameter name=\"{name}\""))
                .unwrap();
            &ssv[start..start + ssv[start..].find("</ssv:Parameter>").unwrap()]
        };
        assert!(at("crank.length").contains("<ssv:Real value=\"0.3048\" unit=\"m\"/>"));
        assert!(at("material.E").contains("<ssv:Real value=\"70300000000.0\" unit=\"Pa\"/>"));
        assert!(at("mesh.elements_per_link").contains("<ssv:Integer value=\"1\"/>"));
        assert!(at("crank.speed0").contains("unit=\"rad/s\""));
        assert!(ssv.contains("<ssc:Unit name=\"Pa\">"));
    }
}
