//! Packaging of an FMU archive: `modelDescription.xml`, one binary per platform under
//! `binaries/<platform>/<id>.<so|dll>` (see [`super::platform`]: each binary checked to be one
//! of its platform), `resources/mechanism.json`, `documentation/index.html` (with the
//! benchmark plot) and `terminalsAndIcons/terminalsAndIcons.xml` ([`super::terminals`]), as a
//! deflate zip with forward-slash paths.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::fmi2::slave::{ModelDescription, Start};
use crate::fmi2::xml::{causality_name, escape_attribute as escape, model_description_xml};
use crate::mechanism::Mechanism;

pub use super::platform::{Binary, Platform};
use super::{Drive, MECHANISM_FILE, variables};

/// The benchmark plot shipped in every FMU's documentation.
const BENCHMARK_PLOT: &[u8] = include_bytes!("../../docs/benchmark_stress.png");

/// Errors of the export.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("cannot read the FMU library {path}: {source}")]
    Library {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write {path}: {message}")]
    Write { path: PathBuf, message: String },
    #[error("model identifier '{0}' is not a valid C identifier")]
    Identifier(String),
    #[error("{path} is not a binary for {platform}: it is {found}")]
    WrongPlatform {
        path: PathBuf,
        platform: Platform,
        found: String,
    },
    #[error("two binaries for platform {0}")]
    DuplicatePlatform(Platform),
    #[error("no binary to pack: an FMU needs at least one platform")]
    NoBinary,
}

/// The model description of a variant of `mechanism`.
pub fn description(
    mechanism: &Mechanism,
    drive: Drive,
    model_identifier: &str,
) -> ModelDescription {
    variables::description(
        &super::variant_mechanism(mechanism, drive),
        drive,
        model_identifier,
    )
    .0
}

/// The shared library built beside the running executable (`target/<profile>/`).
pub fn default_library_path() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let dir = exe.parent()?;
    [dir.join("libked_fmu.so"), dir.join("../libked_fmu.so")]
        .into_iter()
        .find(|p| p.is_file())
}

/// `platform`'s library as `cargo build --release --target <triple>` leaves it in the target
/// folder of the running executable (`target/<triple>/release/`).
pub fn default_binary_path(platform: Platform) -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let target = exe.parent()?.parent()?;
    let path = target
        .join(platform.target_triple())
        .join("release")
        .join(platform.library_file_name());
    path.is_file().then_some(path)
}

fn valid_identifier(id: &str) -> bool {
    let mut chars = id.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Writes the FMU of `mechanism` to `output`, with the linux64 shared library at `library`.
pub fn export_fmu(
    mechanism: &Mechanism,
    drive: Drive,
    model_identifier: &str,
    library: &Path,
    output: &Path,
) -> Result<ModelDescription, ExportError> {
    let binary = Binary {
        platform: Platform::Linux64,
        path: library.to_path_buf(),
    };
    export_fmu_binaries(mechanism, drive, model_identifier, &[binary], output)
}

/// Writes the FMU of `mechanism` to `output` with one binary per platform of `binaries`, each
/// renamed `<model_identifier>.<so|dll>`; refused, before `output` is created, if a binary
/// cannot be read or is not one of its platform, if a platform comes twice or if there is
/// none.
pub fn export_fmu_binaries(
    mechanism: &Mechanism,
    drive: Drive,
    model_identifier: &str,
    binaries: &[Binary],
    output: &Path,
) -> Result<ModelDescription, ExportError> {
    if !valid_identifier(model_identifier) {
        return Err(ExportError::Identifier(model_identifier.to_string()));
    }
    if binaries.is_empty() {
        return Err(ExportError::NoBinary);
    }
    let mut packed: Vec<(String, Vec<u8>)> = Vec::new();
    for (i, binary) in binaries.iter().enumerate() {
        if binaries[..i].iter().any(|b| b.platform == binary.platform) {
            return Err(ExportError::DuplicatePlatform(binary.platform));
        }
        let bytes = std::fs::read(&binary.path).map_err(|source| ExportError::Library {
            path: binary.path.clone(),
            source,
        })?;
        match Platform::of_binary(&bytes) {
            Ok(p) if p == binary.platform => {}
            Ok(p) => {
                return Err(ExportError::WrongPlatform {
                    path: binary.path.clone(),
                    platform: binary.platform,
                    found: format!("a binary for {p}"),
                });
            }
            Err(found) => {
                return Err(ExportError::WrongPlatform {
                    path: binary.path.clone(),
                    platform: binary.platform,
                    found,
                });
            }
        }
        packed.push((binary.platform.archive_path(model_identifier), bytes));
    }
    let md = description(mechanism, drive, model_identifier);
    let write_error = |e: &dyn std::fmt::Display| ExportError::Write {
        path: output.to_path_buf(),
        message: e.to_string(),
    };
    let file = std::fs::File::create(output).map_err(|e| write_error(&e))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    let benchmark = mechanism.same_but_mesh(&Mechanism::four_bar_benchmark());
    let mut entries: Vec<(String, Vec<u8>)> = vec![
        (
            "modelDescription.xml".into(),
            model_description_xml(&md).into_bytes(),
        ),
        (
            format!("resources/{MECHANISM_FILE}"),
            mechanism.to_json().into_bytes(),
        ),
        (
            "documentation/index.html".into(),
            documentation(mechanism, &md, benchmark).into_bytes(),
        ),
        (
            super::terminals::TERMINALS_FILE.into(),
            super::terminals::terminals_and_icons_xml(&super::terminals::terminals(mechanism))
                .map_err(|e| write_error(&e))?
                .into_bytes(),
        ),
    ];
    let binary_names: Vec<String> = packed.iter().map(|(name, _)| name.clone()).collect();
    entries.splice(1..1, packed);
    if benchmark {
        entries.push((
            "documentation/benchmark_stress.png".into(),
            BENCHMARK_PLOT.to_vec(),
        ));
    }
    for (name, bytes) in entries {
        let opts = if binary_names.contains(&name) {
            options.unix_permissions(0o755)
        } else {
            options
        };
        zip.start_file(name, opts).map_err(|e| write_error(&e))?;
        zip.write_all(&bytes).map_err(|e| write_error(&e))?;
    }
    zip.finish().map_err(|e| write_error(&e))?;
    Ok(md)
}

fn documentation(mechanism: &Mechanism, md: &ModelDescription, benchmark: bool) -> String {
    let mut rows = String::new();
    for v in &md.variables {
        let causality = causality_name(v.causality);
        let start = match &v.start {
            Some(Start::Real(x)) => format!("{x}"),
            Some(Start::Integer(x)) => format!("{x}"),
            Some(Start::Boolean(x)) => format!("{x}"),
            Some(Start::String(x)) => escape(x),
            None => String::new(),
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{causality}</td><td>{}</td><td>{start}</td><td>{}</td></tr>\n",
            escape(&v.name),
            escape(v.unit.as_deref().unwrap_or("")),
            escape(&v.description)
        ));
    }
    let links: Vec<String> = (0..mechanism.beam_count())
        .map(|i| {
            let b = mechanism.beam(i);
            let body = mechanism
                .bodies
                .get(b.body.wrapping_sub(mechanism.links.len()));
            format!(
                "{}{} ({} to {}, {} m)",
                body.map_or(String::new(), |body| format!("{}: ", body.name)),
                b.name,
                b.ends[0],
                b.ends[1],
                b.length
            )
        })
        .collect();
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{name}</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px;vertical-align:top}}</style>
</head><body>
<h1>{name}</h1>
<p>{description}</p>
<h2>Model</h2>
<p>Kineto-elastodynamic (KED) model after the generalized equation of motion with isoparametric
finite elements: every link is a chain of 3-node quadratic isoparametric Timoshenko beam
elements whose elastic dofs (u, v, psi) are measured in global coordinates. The mass matrix is
constant; the stiffness is K = T K0 T<sup>T</sup> with the links' rigid angles; the load is
P &minus; M d<sup>2</sup>R<sub>0</sub> from the rigid-body kinematics;
C = alpha M + beta K (Rayleigh). Three model levels (<code>model.level</code>, start value in
the table below): 0 linear (the equation above), 1 stiffened (plus the geometric stiffness of
the kineto-static section forces), 2 exact (geometrically exact beams, Newton at every step).
Elements per link: <code>mesh.elements_per_link</code> (1 at level 0 is the paper's 18-dof model).
Time integration (<code>solver.integrator</code>): 0 Newmark average acceleration (the angle-driven FMU's default), 1 generalized-alpha with <code>solver.rho_inf</code>, 2 automatic (the torque-driven FMU's default: generalized-alpha for a crank without a rotor, whose stiff root section rings under Newmark after every change of the torque, Newmark for a crank with one), in sub-steps no longer than <code>solver.max_step</code>; an undamped model under Newmark warns (its stiff modes can grow).</p>
<p>Links: {links}.</p>
<h2>Conventions</h2>
<ul>
<li>SI units. Ground pivot A at the origin, D on +X; crank angle measured from AD, counter-clockwise positive.</li>
<li>Each link's local x runs from its first to its second joint; local y = e<sub>z</sub> &times; local x.</li>
<li>Stress &gt; 0 is tension in the fibre on the local &minus;y side; torque is what the driver applies to the crank, counter-clockwise positive.</li>
<li><code>stress_minus_y</code> / <code>stress_plus_y</code>: N/A + M c/I / N/A &minus; M c/I in the outer fibres on the local &minus;y / +y sides; <code>shear_force</code> kGA (dv/dx &minus; psi), the local-y force of the part of the link beyond the probe on the part before it.</li>
<li><code>joint.&lt;name&gt;.reaction.x|y</code> [N, global]: at a ground pivot the bearing force on the ground; at a joint between links the force its pin exerts on the first link of the description that ends there (the other link takes the negative).</li>
<li>Over a communication step the crank follows angle + speed t + acceleration t<sup>2</sup>/2 from the inputs at the step's start; a crank.angle set for the first step to the crank's own angle plus the step's turn (the value at the step's end) is warned (fmi2Warning).</li>
<li>Inputs left at their start values: the mechanism at rest. <code>init.steady_state</code> starts in the periodic steady state of the initial crank speed, and warns if it is parametrically unstable (its Floquet multipliers, most of the start's cost; <code>init.stability_check</code> = false skips them); the start's <code>logEvents</code> message names the largest multiplier and the verdict, and while the start runs (in fmi2ExitInitializationMode, or in an fmi2GetReal of initialization mode that builds it) a <code>logEvents</code> message every 10 revolutions marched tells its progress.</li>
</ul>
{plot}<h2>Variables</h2>
<table><tr><th>name</th><th>causality</th><th>unit</th><th>start</th><th>description</th></tr>
{rows}</table>
<p>GUID {guid}. Generated by {tool}.</p>
</body></html>
"#,
        name = escape(&md.model_name),
        description = escape(&md.description),
        links = escape(&links.join(", ")),
        guid = escape(&md.guid),
        tool = escape(&md.generation_tool),
        plot = if benchmark {
            "<h2>Benchmark</h2>\n<p>Outer-fibre bending stress at the rocker midpoint and driving torque over one crank revolution, Nath &amp; Ghosh four-bar at 600 rpm (periodic steady state):</p>\n<img src=\"benchmark_stress.png\" alt=\"rocker midspan stress and crank torque over crank angle\" style=\"max-width:100%\">\n"
        } else {
            ""
        },
    )
}
