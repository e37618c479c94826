//! `ked`: command-line front end of the KED engine (modes, periodic steady state,
//! convergence study, FMU export).

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};

use ked_fmu::fem::integrator::IntegratorKind;
use ked_fmu::fmu::platform::{Platform, UnknownPlatform};
use ked_fmu::fmu::variables::DEFAULT_LEVEL;
use ked_fmu::fmu::{Drive, export};
use ked_fmu::mechanism::{Damping, Mechanism};
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::{AngleDrivenSimulation, MarchHook, ModelLevel, ModelOptions};

#[derive(Parser)]
#[command(
    name = "ked",
    version,
    about = "Kineto-elastodynamics of flexible planar linkages (isoparametric Timoshenko beams)",
    long_about = "Kineto-elastodynamic (KED) analysis of flexible planar linkages: the links are \
                  meshed with 3-node isoparametric Timoshenko beam elements whose elastic dofs \
                  (u, v, psi) are measured in global coordinates; the crank is driven at a \
                  prescribed angle. Without --mechanism, the built-in Nath & Ghosh four-bar \
                  (600 rpm, flywheel on the rocker) is used; `ked mechanism` prints it as a \
                  template.\n\nConventions: A at the origin, D on +X, crank angle from AD \
                  counter-clockwise; each link's local x from its first to its second joint \
                  (crank A->B, coupler B->C, rocker D->C), local y = e_z x local x; stress > 0 \
                  is tension in the fibre on the -y side; torque is what the driver applies to \
                  the crank, counter-clockwise positive. SI units."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args, Clone)]
struct ModelArgs {
    /// Mechanism description (JSON); default: the built-in Nath & Ghosh four-bar.
    #[arg(long, value_name = "FILE")]
    mechanism: Option<PathBuf>,
    #[command(flatten)]
    mesh: MeshArgs,
    /// Model level (default: stiffened; the seed's model: --level linear --elements-per-link 1).
    #[arg(long, value_enum)]
    level: Option<LevelArg>,
    /// Same as --level stiffened.
    #[arg(long, conflicts_with = "level")]
    geometric_stiffening: bool,
}

/// The mesh: the default rule, a uniform count, or the description's own counts.
#[derive(clap::Args, Clone, Default)]
struct MeshArgs {
    #[arg(long, value_name = "N", help = format!(
        "Number of 3-node elements on every link and beam [default: {}, the default mesh: peak \
         stresses within 1 % of the mesh-converged ones; 1 with --level linear: the seed's \
         18-dof model of the four-bar]",
        ked_fmu::mechanism::DEFAULT_ELEMENTS_PER_LINK
    ))]
    elements_per_link: Option<usize>,
    /// Keep the element counts the description gives each link and beam.
    #[arg(long, conflicts_with = "elements_per_link")]
    described_mesh: bool,
}

impl MeshArgs {
    /// `mechanism` meshed as asked.
    fn apply(&self, mechanism: &mut Mechanism) {
        if !self.described_mesh {
            mechanism.set_elements_per_link(
                self.elements_per_link
                    .unwrap_or(ked_fmu::mechanism::DEFAULT_ELEMENTS_PER_LINK),
            );
        }
    }
}

impl ModelArgs {
    fn level(&self) -> ModelLevel {
        level_of(self.level, self.geometric_stiffening)
    }
}

/// The model level of `--level` and `--geometric-stiffening`.
fn level_of(level: Option<LevelArg>, geometric_stiffening: bool) -> ModelLevel {
    match (level, geometric_stiffening) {
        (Some(LevelArg::Linear), _) => ModelLevel::Linear,
        (Some(LevelArg::Stiffened), _) | (None, true) => ModelLevel::Stiffened,
        (Some(LevelArg::Exact), _) => ModelLevel::Exact,
        (None, false) => DEFAULT_LEVEL,
    }
}

/// The model levels.
#[derive(Copy, Clone, ValueEnum)]
enum LevelArg {
    /// The seed's KED equation.
    Linear,
    /// With the geometric stiffness of the kineto-static axial forces.
    Stiffened,
    /// Geometrically exact beams (angle-driven models).
    Exact,
}

#[derive(Copy, Clone, ValueEnum)]
enum IntegratorArg {
    Newmark,
    GeneralizedAlpha,
}

#[derive(Subcommand)]
enum Command {
    /// Natural frequencies at frozen crank angles (crank held), as CSV.
    Modes {
        #[command(flatten)]
        model: ModelArgs,
        /// Crank angles [deg], comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "0,90,180,270")]
        crank_angles: Vec<f64>,
        /// Crank speed [rpm] whose kineto-static loads enter the modes: at level stiffened
        /// through the geometric stiffness of their axial forces, at level exact through the
        /// tangent stiffness about the exact deflection under them; not at level linear (the
        /// crank is held while the modes are computed).
        #[arg(long, default_value_t = 0.0)]
        speed_rpm: f64,
        /// Number of frequencies per angle.
        #[arg(long, default_value_t = 6)]
        count: usize,
        /// Output file (default: standard output).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Periodic steady state at constant crank speed, sampled at 1-degree steps, as CSV.
    Steady {
        #[command(flatten)]
        model: ModelArgs,
        /// Crank speed [rpm].
        #[arg(long, default_value_t = 600.0)]
        speed_rpm: f64,
        /// Rayleigh mass-proportional damping alpha [1/s] (default: as in the description).
        #[arg(long)]
        alpha: Option<f64>,
        /// Rayleigh stiffness-proportional damping beta [s] (default: as in the description).
        #[arg(long)]
        beta: Option<f64>,
        /// Integration steps per crank revolution (a multiple of 360).
        #[arg(long, default_value_t = 1080)]
        steps_per_rev: usize,
        /// Time integrator.
        #[arg(long, value_enum, default_value = "newmark")]
        integrator: IntegratorArg,
        /// Spectral radius at infinity of generalized-alpha, in [0, 1].
        #[arg(long, default_value_t = 0.9, value_parser = spectral_radius)]
        rho_inf: f64,
        /// Also report the largest Floquet multipliers (parametric stability).
        #[arg(long)]
        floquet: bool,
        /// Output file (default: standard output).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Mesh and time-step convergence of the peak rocker-midspan stress, as a Markdown table.
    Convergence {
        /// Crank speed [rpm].
        #[arg(long, default_value_t = 600.0)]
        speed_rpm: f64,
        /// Element counts per link, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "1,2,4,8,16")]
        elements: Vec<usize>,
        /// Steps per revolution, comma-separated (multiples of 360).
        #[arg(long, value_delimiter = ',', default_value = "360,720,1440,2880")]
        steps: Vec<usize>,
        /// Model level (default: stiffened).
        #[arg(long, value_enum)]
        level: Option<LevelArg>,
        /// Same as --level stiffened.
        #[arg(long, conflicts_with = "level")]
        geometric_stiffening: bool,
    },
    /// Deflected shapes of the links in the periodic steady state at crank angles, as CSV
    /// (node positions, rigid and with the elastic displacement magnified).
    Shapes {
        #[command(flatten)]
        model: ModelArgs,
        /// Crank speed [rpm].
        #[arg(long, default_value_t = 600.0)]
        speed_rpm: f64,
        /// Crank angles [deg], comma-separated (whole degrees).
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "0,45,90,135,180,225,270,315"
        )]
        crank_angles: Vec<f64>,
        /// Magnification of the elastic displacements in the deformed positions.
        #[arg(long, default_value_t = 20.0)]
        scale: f64,
        /// Output file (default: standard output).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Print the built-in mechanism description (a template for --mechanism).
    Mechanism,
    /// Package an FMI 2.0 Co-Simulation FMU of the mechanism (any description, either drive).
    Export {
        /// Mechanism description (JSON); default: the built-in Nath & Ghosh four-bar.
        #[arg(long, value_name = "FILE")]
        mechanism: Option<PathBuf>,
        // The mesh the FMU starts with (its parameter mesh.elements_per_link).
        #[command(flatten)]
        mesh: MeshArgs,
        /// Which FMU: driven by the crank angle or by a torque on the crank.
        #[arg(long, value_enum, default_value = "angle")]
        drive: DriveArg,
        /// Model identifier (also the binary's name); default: the description's
        /// `model_identifier`, else its `name` made a C identifier, with `_Torque` appended
        /// for the torque drive (the built-in four-bar: FourBarKED, FourBarKED_Torque).
        #[arg(long)]
        model_identifier: Option<String>,
        /// The FMU's linux64 shared library; default: libked_fmu.so beside this executable.
        #[arg(long, value_name = "FILE")]
        library: Option<PathBuf>,
        /// A binary to pack for a platform (linux64, win64, aarch64-linux), e.g.
        /// `win64=ked_fmu.dll`; repeatable. Renamed <model identifier>.so/.dll in the FMU.
        #[arg(long, value_name = "PLATFORM=FILE", value_parser = platform_binary)]
        binary: Vec<export::Binary>,
        /// Platforms to pack, comma-separated; default: linux64 and those given with --binary.
        /// A platform without --binary is taken from the target folder of this executable
        /// (`target/<triple>/release/`, as `cargo build --target <triple>` leaves it).
        #[arg(long, value_delimiter = ',', value_name = "PLATFORMS")]
        platform: Option<Vec<Platform>>,
        /// Output .fmu file (optional with --ssp).
        #[arg(short, long, required_unless_present = "ssp")]
        output: Option<PathBuf>,
        /// Also (or only) write an SSP 1.0 package: SystemStructure.ssd with the FMU as its
        /// component, the FMU under resources/ and the description's parameter values as a
        /// parameter set resources/<id>.ssv.
        #[arg(long, value_name = "FILE")]
        ssp: Option<PathBuf>,
    },
}

#[derive(Copy, Clone, ValueEnum)]
enum DriveArg {
    /// Crank angle, speed and acceleration in; driving torque out (FourBarKED).
    Angle,
    /// Crank torque in; crank angle, speed and acceleration out (FourBarKED_Torque).
    Torque,
}

/// `--binary PLATFORM=FILE`.
fn platform_binary(arg: &str) -> Result<export::Binary, String> {
    let (platform, path) = arg
        .split_once('=')
        .ok_or_else(|| format!("'{arg}' is not PLATFORM=FILE"))?;
    Ok(export::Binary {
        platform: platform
            .parse()
            .map_err(|e: UnknownPlatform| e.to_string())?,
        path: PathBuf::from(path),
    })
}

/// The binaries `ked export` packs: one per platform of `--platform` (default: linux64 and the
/// platforms of `--binary`), each from `--binary`, else (linux64) `--library`, else the
/// default location.
fn export_binaries(
    library: Option<PathBuf>,
    given: Vec<export::Binary>,
    platforms: Option<Vec<Platform>>,
) -> Result<Vec<export::Binary>, String> {
    if library.is_some() && given.iter().any(|b| b.platform == Platform::Linux64) {
        return Err("--library and --binary linux64=FILE both give the linux64 binary".into());
    }
    for (i, b) in given.iter().enumerate() {
        if given[..i].iter().any(|a| a.platform == b.platform) {
            return Err(format!("--binary {} is given twice", b.platform));
        }
    }
    let platforms = platforms.unwrap_or_else(|| {
        let mut p = vec![Platform::Linux64];
        p.extend(given.iter().map(|b| b.platform));
        p
    });
    let mut binaries: Vec<export::Binary> = Vec::new();
    for platform in platforms {
        if binaries.iter().any(|b| b.platform == platform) {
            continue;
        }
        if let Some(b) = given.iter().find(|b| b.platform == platform) {
            binaries.push(b.clone());
            continue;
        }
        let path = match platform {
            Platform::Linux64 => library.clone().or_else(export::default_library_path),
            _ => export::default_binary_path(platform),
        }
        .ok_or_else(|| match platform {
            Platform::Linux64 => "cannot find libked_fmu.so beside ked: build with `cargo build --release` or pass --library".to_string(),
            _ => format!(
                "no {platform} binary: pass --binary {platform}=FILE (built by `cargo build --release --lib --target {}`; scripts/export-all-platforms.sh builds every platform)",
                platform.target_triple()
            ),
        })?;
        binaries.push(export::Binary { platform, path });
    }
    if let Some(b) = given.iter().find(|b| !binaries.contains(b)) {
        return Err(format!(
            "--binary {}={} is for a platform not in --platform",
            b.platform,
            b.path.display()
        ));
    }
    Ok(binaries)
}

fn load(args: &ModelArgs) -> Result<Mechanism, String> {
    let mut mechanism = match &args.mechanism {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            Mechanism::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))?
        }
        None => Mechanism::four_bar_benchmark(),
    };
    args.mesh.apply(&mut mechanism);
    mechanism.validate().map_err(|e| e.to_string())?;
    Ok(mechanism)
}

fn writer(output: &Option<PathBuf>) -> Result<Box<dyn Write>, String> {
    Ok(match output {
        Some(path) => Box::new(std::io::BufWriter::new(
            std::fs::File::create(path)
                .map_err(|e| format!("cannot create {}: {e}", path.display()))?,
        )),
        None => Box::new(std::io::BufWriter::new(std::io::stdout())),
    })
}

fn column_name(probe: &str) -> String {
    probe.replace(['.', ' ', '-'], "_")
}

/// Marches of one period between two progress lines of a long solve.
const PROGRESS_MARCHES: usize = 10;

/// Progress of a long solve on standard error: a line every [`PROGRESS_MARCHES`] marches of
/// one period, with the time since the solve began (a default solve, 9 to 12 marches, prints
/// at most one).
fn march_progress(what: &'static str) -> MarchHook {
    MarchHook::every(PROGRESS_MARCHES, move |marches, seconds| {
        eprintln!("  {what}: {marches} marches ({seconds:.3} s)")
    })
}

fn rpm_to_rad_s(rpm: f64) -> f64 {
    rpm * 2.0 * std::f64::consts::PI / 60.0
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Export {
            mechanism,
            mesh,
            drive,
            model_identifier,
            library,
            binary,
            platform,
            output,
            ssp,
        } => {
            let mechanism = load(&ModelArgs {
                mechanism,
                mesh,
                level: None,
                geometric_stiffening: false,
            })?;
            let drive = match drive {
                DriveArg::Angle => Drive::Angle,
                DriveArg::Torque => Drive::Torque,
            };
            let binaries = export_binaries(library, binary, platform)?;
            let identifier = model_identifier
                .unwrap_or_else(|| ked_fmu::fmu::model_identifier(&mechanism, drive));
            if let Some(output) = output {
                let md =
                    export::export_fmu_binaries(&mechanism, drive, &identifier, &binaries, &output)
                        .map_err(|e| e.to_string())?;
                eprintln!(
                    "wrote {} (model identifier {}, GUID {}, {} variables)",
                    output.display(),
                    md.model_identifier,
                    md.guid,
                    md.variables.len()
                );
            }
            if let Some(ssp) = ssp {
                let md =
                    ked_fmu::fmu::ssp::export_ssp(&mechanism, drive, &identifier, &binaries, &ssp)
                        .map_err(|e| e.to_string())?;
                eprintln!(
                    "wrote {} (SSP 1.0: {}, {}, {})",
                    ssp.display(),
                    ked_fmu::fmu::ssp::SSD_FILE,
                    ked_fmu::fmu::ssp::fmu_path(&md),
                    ked_fmu::fmu::ssp::parameter_set_path(&md)
                );
            }
        }
        Command::Shapes {
            model,
            speed_rpm,
            crank_angles,
            scale,
            output,
        } => {
            let mechanism = load(&model)?;
            let names: Vec<String> = (0..mechanism.beam_count())
                .map(|i| mechanism.beam(i).name.to_string())
                .collect();
            let mut sim = AngleDrivenSimulation::new(
                mechanism,
                ModelOptions {
                    level: model.level(),
                    ..Default::default()
                },
            )
            .map_err(|e| e.to_string())?;
            let speed = rpm_to_rad_s(speed_rpm);
            let steps = 1080;
            sim.observe_marches(Some(march_progress("periodic steady state")));
            sim.start_periodic(0.0, speed, steps)
                .map_err(|e| e.to_string())?;
            let wanted: Vec<i64> = crank_angles
                .iter()
                .map(|a| (a.rem_euclid(360.0) * 3.0).round() as i64)
                .collect();
            let h = 2.0 * std::f64::consts::PI / speed.abs() / steps as f64;
            let mut out = writer(&output)?;
            writeln!(
                out,
                "crank_angle_deg,link,node,x_m,y_m,rigid_x_m,rigid_y_m,scale"
            )
            .map_err(|e| e.to_string())?;
            for k in 0..steps {
                if wanted.contains(&(k as i64)) {
                    let x = &sim.state().displacement;
                    for (link, name) in names.iter().enumerate() {
                        let rigid = sim.fem().beam_shape(link, x, 0.0);
                        let deformed = sim.fem().beam_shape(link, x, scale);
                        for (node, (r, d)) in rigid.iter().zip(&deformed).enumerate() {
                            writeln!(
                                out,
                                "{},{name},{node},{:.9e},{:.9e},{:.9e},{:.9e},{scale}",
                                k as f64 / 3.0,
                                d[0],
                                d[1],
                                r[0],
                                r[1]
                            )
                            .map_err(|e| e.to_string())?;
                        }
                    }
                }
                let crank = CrankMotion {
                    angle: speed * h * (k + 1) as f64,
                    speed,
                    acceleration: 0.0,
                };
                sim.step(h, crank).map_err(|e| e.to_string())?;
            }
            out.flush().map_err(|e| e.to_string())?;
        }
        Command::Mechanism => {
            println!("{}", Mechanism::four_bar_benchmark().to_json());
        }
        Command::Modes {
            model,
            crank_angles,
            speed_rpm,
            count,
            output,
        } => {
            let mechanism = load(&model)?;
            let mut sim = AngleDrivenSimulation::new(
                mechanism,
                ModelOptions {
                    level: model.level(),
                    ..Default::default()
                },
            )
            .map_err(|e| e.to_string())?;
            let mut out = writer(&output)?;
            let count = count.min(sim.dof_count());
            let header: Vec<String> = (1..=count).map(|i| format!("f{i}_Hz")).collect();
            writeln!(out, "crank_angle_deg,{}", header.join(",")).map_err(|e| e.to_string())?;
            for deg in crank_angles {
                sim.start_quasi_static(CrankMotion {
                    angle: deg.to_radians(),
                    speed: rpm_to_rad_s(speed_rpm),
                    acceleration: 0.0,
                })
                .map_err(|e| e.to_string())?;
                let modes = sim.modes().map_err(|e| e.to_string())?;
                let f: Vec<String> = modes
                    .iter()
                    .take(count)
                    .map(|m| format!("{:.6}", m.frequency))
                    .collect();
                writeln!(out, "{deg},{}", f.join(",")).map_err(|e| e.to_string())?;
            }
        }
        Command::Steady {
            model,
            speed_rpm,
            alpha,
            beta,
            steps_per_rev,
            integrator,
            rho_inf,
            floquet,
            output,
        } => {
            if steps_per_rev == 0 || steps_per_rev % 360 != 0 {
                return Err(format!(
                    "--steps-per-rev {steps_per_rev} must be a positive multiple of 360 (output is sampled every degree)"
                ));
            }
            let mut mechanism = load(&model)?;
            mechanism.damping = Damping {
                alpha: alpha.unwrap_or(mechanism.damping.alpha),
                beta: beta.unwrap_or(mechanism.damping.beta),
            };
            mechanism.validate().map_err(|e| e.to_string())?;
            let options = ModelOptions {
                level: model.level(),
                integrator: match integrator {
                    IntegratorArg::Newmark => IntegratorKind::Newmark,
                    IntegratorArg::GeneralizedAlpha => IntegratorKind::GeneralizedAlpha {
                        spectral_radius: rho_inf,
                    },
                },
                ..Default::default()
            };
            let probes: Vec<String> = mechanism.probes.iter().map(|p| p.name.clone()).collect();
            let mut sim =
                AngleDrivenSimulation::new(mechanism, options).map_err(|e| e.to_string())?;
            let speed = rpm_to_rad_s(speed_rpm);
            let started = Instant::now();
            sim.observe_marches(Some(march_progress("periodic steady state")));
            let report = sim
                .start_periodic(0.0, speed, steps_per_rev)
                .map_err(|e| e.to_string())?;
            eprintln!(
                "periodic steady state: {} dofs, {} marches of {} steps, residual {:.1e}, {:.3} s",
                sim.dof_count(),
                report.marches,
                steps_per_rev,
                report.residual,
                started.elapsed().as_secs_f64()
            );
            if floquet {
                sim.observe_marches(Some(march_progress("Floquet multipliers")));
                let multipliers = sim
                    .floquet_multipliers(speed, steps_per_rev, 6)
                    .map_err(|e| e.to_string())?;
                let text: Vec<String> = multipliers
                    .iter()
                    .map(|m| format!("{:.4}{:+.4}i (|mu| {:.4})", m.re, m.im, m.norm()))
                    .collect();
                eprintln!("largest Floquet multipliers: {}", text.join(", "));
                let largest = multipliers.first().map_or(0.0, |m| m.norm());
                eprintln!(
                    "parametric stability: {}",
                    if largest < 1.0 - 1e-6 {
                        "asymptotically stable (all |mu| < 1)"
                    } else if largest <= 1.0 + 1e-6 {
                        "marginal (|mu| = 1: an undamped, neutrally stable system)"
                    } else {
                        "UNSTABLE (|mu| > 1: parametric resonance)"
                    }
                );
            }
            let samples = sim
                .revolution(speed, steps_per_rev, steps_per_rev / 360)
                .map_err(|e| e.to_string())?;
            let mut out = writer(&output)?;
            let mut header = vec!["crank_angle_deg".to_string(), "crank_torque_Nm".to_string()];
            for p in &probes {
                let c = column_name(p);
                header.push(format!("{c}_deflection_m"));
                header.push(format!("{c}_stress_Pa"));
            }
            writeln!(out, "{}", header.join(",")).map_err(|e| e.to_string())?;
            for (k, s) in samples.iter().enumerate() {
                let mut row = vec![format!("{k}"), format!("{:.9e}", s.crank_torque)];
                for p in &s.probes {
                    row.push(format!("{:.9e}", p.deflection));
                    row.push(format!("{:.9e}", p.stress));
                }
                writeln!(out, "{}", row.join(",")).map_err(|e| e.to_string())?;
            }
            out.flush().map_err(|e| e.to_string())?;
        }
        Command::Convergence {
            speed_rpm,
            elements,
            steps,
            level,
            geometric_stiffening,
        } => {
            let speed = rpm_to_rad_s(speed_rpm);
            let level = level_of(level, geometric_stiffening);
            println!(
                "Peak |rocker midspan stress| [MPa] of the periodic steady state at {speed_rpm} rpm, model level {level}"
            );
            println!();
            let head: Vec<String> = steps.iter().map(|s| format!("{s} steps/rev")).collect();
            println!("| elements per link | dofs | {} |", head.join(" | "));
            println!("|---|---|{}", "---|".repeat(steps.len()));
            for &n in &elements {
                let mut mechanism = Mechanism::four_bar_benchmark();
                mechanism.set_elements_per_link(n);
                let mut cells = Vec::new();
                let mut dofs = 0;
                for &s in &steps {
                    let started = Instant::now();
                    let mut sim = AngleDrivenSimulation::new(
                        mechanism.clone(),
                        ModelOptions {
                            level,
                            ..Default::default()
                        },
                    )
                    .map_err(|e| e.to_string())?;
                    dofs = sim.dof_count();
                    sim.observe_marches(Some(march_progress("periodic steady state")));
                    sim.start_periodic(0.0, speed, s)
                        .map_err(|e| e.to_string())?;
                    let samples = sim.revolution(speed, s, 1).map_err(|e| e.to_string())?;
                    let index = mechanism
                        .probes
                        .iter()
                        .position(|p| p.name == "rocker.midspan")
                        .ok_or("the benchmark has no rocker.midspan probe")?;
                    let peak = samples
                        .iter()
                        .map(|x| x.probes[index].stress.abs())
                        .fold(0.0, f64::max);
                    cells.push(format!("{:.4}", peak / 1e6));
                    eprintln!(
                        "  {n} elements/link, {s} steps/rev: {:.4} MPa ({:.2} s)",
                        peak / 1e6,
                        started.elapsed().as_secs_f64()
                    );
                }
                println!("| {n} | {dofs} | {} |", cells.join(" | "));
            }
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("ked: error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// A spectral radius at infinity: a number in [0, 1].
fn spectral_radius(text: &str) -> Result<f64, String> {
    let value: f64 = text
        .parse()
        .map_err(|e| format!("{text} is not a number: {e}"))?;
    if (0.0..=1.0).contains(&value) {
        Ok(value)
    } else {
        Err(format!("{text} is outside [0, 1]"))
    }
}
