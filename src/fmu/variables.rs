//! The variable table of the angle-driven KED FMU, built from a mechanism description: one
//! row per FMI variable with what it is bound to. It is the single source of the
//! getters/setters ([`super::slave`]) and of `modelDescription.xml`.
//!
//! Naming (structured convention): `<link>.length`, `<ground link>.length`, `material.E`
//! (`material.<name>.E` when there are several materials), `section.width`,
//! `<inertia>.inertia`, `<crank>.angle|speed|acceleration|torque`, `<probe>.deflection|stress|
//! bending_moment|axial_force`, `joint.<name>.x|y`, `energy.*`, `mesh.*`, `damping.*`,
//! `gravity.*`, `solver.*`, `model.*`, `init.*`; then, so that the value references above stay,
//! the outputs for sizing parts: `<probe>.shear_force|stress_minus_y|stress_plus_y|
//! stress_max_abs` (the outer fibres on the link's local -y and +y sides, axial part included)
//! and `joint.<name>.reaction.x|y` (at a ground pivot the bearing force on the ground, at a
//! joint between links the force its pin exerts on the first link, in the description's
//! order, that ends at it; global frame).
//!
//! Every variable comes from the description: any described mechanism gets its probes',
//! joints', links' and inertias' variables.

use crate::fmi2::slave::{
    BaseUnit, Capabilities, Causality, DefaultExperiment, DisplayUnit, Initial, ModelDescription,
    Start, UnitDefinition, Variability, Variable, VariableType,
};
use crate::mechanism::{Mechanism, SectionShape};
use crate::sim::ModelLevel;

use super::Drive;

/// What a variable reads or writes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Binding {
    LinkLength(usize),
    GroundLength,
    YoungsModulus(usize),
    ShearModulus(usize),
    Density(usize),
    SectionWidth(usize),
    SectionHeight(usize),
    Inertia(usize),
    ElementsPerLink,
    DampingAlpha,
    DampingBeta,
    GravityX,
    GravityY,
    MaxStep,
    ModelLevel,
    /// Time integrator (angle drive): 0 Newmark, 1 generalized-alpha.
    Integrator,
    /// Generalized-alpha's spectral radius at infinite frequency \[1\].
    SpectralRadius,
    SteadyStateInit,
    /// Whether a periodic start estimates its Floquet multipliers.
    StabilityCheck,
    CrankAngle,
    CrankSpeed,
    CrankAcceleration,
    CrankTorque,
    /// Run-time part of load `.0`: component `.1` (0: force X \[N\], 1: force Y \[N\], 2: moment
    /// [N m]).
    LoadInput(usize, usize),
    /// Position \[m\], speed [m/s] and acceleration [m/s2] of slider `.0` along its guide.
    SliderPosition(usize),
    SliderSpeed(usize),
    SliderAcceleration(usize),
    /// Coordinate `.2` (0: x, 1: y) of point `.1` of welded body `.0` in the body's frame \[m\].
    BodyPoint(usize, usize, usize),
    CrankAngle0,
    CrankSpeed0,
    ProbeDeflection(usize),
    ProbeStress(usize),
    ProbeBendingMoment(usize),
    ProbeAxialForce(usize),
    JointX(usize),
    JointY(usize),
    ProbeShearForce(usize),
    ProbeStressMinusY(usize),
    ProbeStressPlusY(usize),
    ProbeStressMaxAbs(usize),
    JointReactionX(usize),
    JointReactionY(usize),
    KineticEnergy,
    StrainEnergy,
    /// Work of the driving torque (angle drive) or of the input torque (torque drive).
    DriverWork,
    DampingWork,
    DofCount,
}

/// Default largest integration sub-step \[s\].
pub const DEFAULT_MAX_STEP: f64 = 1e-4;

/// Default model level (`model.level`): stiffened, the level of the defaults that a user can
/// trust (with the default mesh, [`crate::mechanism::DEFAULT_ELEMENTS_PER_LINK`]; the seed's
/// 18-dof model is `model.level = 0`, `mesh.elements_per_link = 1`).
pub const DEFAULT_LEVEL: ModelLevel = ModelLevel::Stiffened;

/// Default spectral radius at infinite frequency of generalized-alpha (`solver.rho_inf`), as
/// the CLI's `--rho-inf` \[1\].
pub const DEFAULT_SPECTRAL_RADIUS: f64 = 0.9;

/// The start value of `solver.integrator` of the FMU of `drive`: 0 (Newmark) for the angle
/// drive, 2 (automatic) for the torque drive, whose crank without a rotor (the default
/// `drive.inertia` = 0) rings at the sub-step's Nyquist frequency under Newmark after every
/// change of the torque and takes generalized-alpha (module docs of `src/sim/torque.rs`),
/// while a crank with a rotor keeps Newmark's second order.
pub fn default_integrator(drive: Drive) -> i32 {
    match drive {
        Drive::Angle => 0,
        Drive::Torque => 2,
    }
}

impl Binding {
    /// The range declared in `modelDescription.xml` (`min`, `max`, inclusive): the
    /// [`Binding::magnitude_bound`] as `max` (and `-max` as `min` for signed quantities), 0 as
    /// `min` for those that may be zero; quantities that must be greater than zero declare no
    /// `min` (the attribute is inclusive) and are refused at 0 with a message.
    pub fn declared_range(self) -> (Option<f64>, Option<f64>) {
        if matches!(self, Binding::ModelLevel | Binding::Integrator) {
            return (Some(0.0), Some(2.0));
        }
        if self == Binding::MaxStep {
            return (Some(crate::sim::MIN_MAX_STEP), Some(1.0));
        }
        if self == Binding::ElementsPerLink {
            return (
                Some(1.0),
                Some(crate::mechanism::MAX_ELEMENTS_PER_LINK as f64),
            );
        }
        let Some((bound, _)) = self.magnitude_bound() else {
            return (None, None);
        };
        let min = match self {
            Binding::GravityX
            | Binding::GravityY
            | Binding::CrankAngle0
            | Binding::CrankSpeed
            | Binding::CrankSpeed0
            | Binding::CrankAcceleration
            | Binding::CrankTorque
            | Binding::LoadInput(..)
            | Binding::BodyPoint(..) => Some(-bound),
            Binding::Inertia(_)
            | Binding::DampingAlpha
            | Binding::DampingBeta
            | Binding::SpectralRadius => Some(0.0),
            _ => None,
        };
        (min, Some(bound))
    }

    /// The bound and unit of [`Binding::magnitude_bound`] if `value` lies beyond it (or is
    /// not a number); `None` within it or for a binding without one.
    pub fn exceeded_bound(self, value: f64) -> Option<(f64, &'static str)> {
        self.magnitude_bound()
            .filter(|&(bound, _)| value.abs() > bound || value.is_nan())
    }

    /// The largest magnitude a settable Real accepts, with its unit: physically meaningful
    /// ranges far beyond any machine (lengths to 1 km; moduli to 1e16 Pa, which leaves room for
    /// a practically rigid link of 10,000 times steel's; densities to 1e5 kg/m3, gravity to
    /// 1e4 m/s2, crank speeds to 1e4 rad/s, the torque drive's start angle to 1e7 rad),
    /// inside which every output of the model stays a finite number.
    pub fn magnitude_bound(self) -> Option<(f64, &'static str)> {
        Some(match self {
            Binding::LinkLength(_) | Binding::GroundLength | Binding::BodyPoint(..) => (1e3, "m"),
            Binding::SectionWidth(_) | Binding::SectionHeight(_) => (10.0, "m"),
            Binding::YoungsModulus(_) | Binding::ShearModulus(_) => (1e16, "Pa"),
            Binding::Density(_) => (1e5, "kg/m3"),
            Binding::Inertia(_) => (1e6, "kg.m2"),
            Binding::DampingAlpha => (1e6, "1/s"),
            Binding::DampingBeta => (1.0, "s"),
            Binding::GravityX | Binding::GravityY => (1e4, "m/s2"),
            Binding::MaxStep => (1.0, "s"),
            Binding::SpectralRadius => (1.0, "(dimensionless)"),
            Binding::CrankAngle0 => (crate::sim::MAX_CRANK_ANGLE, "rad"),
            Binding::CrankSpeed | Binding::CrankSpeed0 => (crate::sim::MAX_CRANK_SPEED, "rad/s"),
            Binding::CrankAcceleration => (crate::sim::MAX_CRANK_ACCELERATION, "rad/s2"),
            Binding::CrankTorque => (1e9, "N.m"),
            Binding::LoadInput(_, 2) => (1e9, "N.m"),
            Binding::LoadInput(..) => (1e9, "N"),
            _ => return None,
        })
    }
}

/// The inputs an output answers at once at a communication point, with the elastic
/// displacement and velocity held ([`crate::sim::sensitivity`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Feedthrough {
    /// The crank angle input (angle drive): the configuration.
    pub angle: bool,
    /// The crank speed input (angle drive): rigid velocities, centripetal loads, co-rotation.
    pub speed: bool,
    /// The crank acceleration input (angle drive): the rigid accelerations.
    pub acceleration: bool,
    /// The input torque (torque drive): the crank's and the elastic accelerations.
    pub torque: bool,
    /// The loads' run-time parts: the load vector, so the accelerations and reactions.
    pub loads: bool,
}

impl Binding {
    /// What the output bound to `self` depends on directly in the `drive` variant; `None`
    /// for a binding that is not an output there. The driving torque and the torque drive's
    /// crank acceleration answer every input; the reactions and the slider's acceleration
    /// every input but the crank acceleration, the strain energy every input but the crank
    /// acceleration and the torque (comments below); quantities of positions only the
    /// configuration; the energies' integrals (works) and the dof count none.
    pub fn feedthrough(self, drive: Drive) -> Option<Feedthrough> {
        let none = Feedthrough::default();
        let configuration = Feedthrough {
            angle: true,
            ..none
        };
        let motion = Feedthrough {
            speed: true,
            ..configuration
        };
        let all = match drive {
            Drive::Angle => Feedthrough {
                acceleration: true,
                loads: true,
                ..motion
            },
            Drive::Torque => Feedthrough {
                torque: true,
                loads: true,
                ..none
            },
        };
        let angle = drive == Drive::Angle;
        Some(match self {
            Binding::CrankTorque if angle => all,
            Binding::CrankAcceleration if !angle => all,
            Binding::CrankAngle | Binding::CrankSpeed if !angle => none,
            // The mass matrix couples no translation to a rotation (the beams' consistent
            // mass is diag(rho A, rho A, rho I) N^T N, lumped masses and inertias are
            // separate), and the crank acceleration enters M (q alpha + a) only through the
            // driven rotation: at fixed x and v the elastic accelerations cancel its rigid
            // translational accelerations (M_ff a_f = -(M q)_f alpha), so a sudden crank
            // acceleration turns the crank's root section only and moves no translation's
            // acceleration, hence no reaction and no slider acceleration. The torque drive's
            // do depend on the torque as computed: its crank acceleration, tau / I_eff (3e5 to
            // 3e6 rad/s^2 per N m), leaves about 1e-10 N per N m of the cancellation's
            // round-off in them, which the derivative reports.
            Binding::JointReactionX(_)
            | Binding::JointReactionY(_)
            | Binding::SliderAcceleration(_) => Feedthrough {
                acceleration: false,
                ..all
            },
            // 1/2 x^T (K + K_G) x: at level `stiffened` K_G carries the kineto-static section
            // forces of the crank's speed and of the loads, not those of the crank
            // acceleration ([`crate::fem::assembly::ElasticLinkage::set_configuration_at_speed`]),
            // so neither the crank acceleration nor the torque enters it.
            Binding::StrainEnergy => Feedthrough {
                acceleration: false,
                torque: false,
                ..all
            },
            Binding::ProbeDeflection(_)
            | Binding::ProbeStress(_)
            | Binding::ProbeBendingMoment(_)
            | Binding::ProbeAxialForce(_)
            | Binding::ProbeShearForce(_)
            | Binding::ProbeStressMinusY(_)
            | Binding::ProbeStressPlusY(_)
            | Binding::ProbeStressMaxAbs(_)
            | Binding::JointX(_)
            | Binding::JointY(_)
            | Binding::SliderPosition(_) => {
                if angle {
                    configuration
                } else {
                    none
                }
            }
            Binding::SliderSpeed(_) | Binding::KineticEnergy => {
                if angle {
                    motion
                } else {
                    none
                }
            }
            Binding::DriverWork | Binding::DampingWork | Binding::DofCount => none,
            _ => return None,
        })
    }

    /// Whether the input bound to `self` is one of those `feedthrough` names.
    pub fn is_named_by(self, feedthrough: Feedthrough, drive: Drive) -> bool {
        match (self, drive) {
            (Binding::CrankAngle, Drive::Angle) => feedthrough.angle,
            (Binding::CrankSpeed, Drive::Angle) => feedthrough.speed,
            (Binding::CrankAcceleration, Drive::Angle) => feedthrough.acceleration,
            (Binding::CrankTorque, Drive::Torque) => feedthrough.torque,
            (Binding::LoadInput(..), _) => feedthrough.loads,
            _ => false,
        }
    }
}

/// `ModelStructure/Outputs` dependencies of the `drive` variant's table: for every output's
/// name, the value references of the inputs it depends on directly
/// ([`Binding::feedthrough`]).
pub fn output_dependencies(
    table: &VariableTable,
    drive: Drive,
) -> std::collections::BTreeMap<String, Vec<u32>> {
    let inputs: Vec<(u32, Binding)> = table
        .variables
        .iter()
        .zip(&table.bindings)
        .filter(|(v, _)| v.causality == Causality::Input && v.variable_type == VariableType::Real)
        .map(|(v, b)| (v.value_reference, *b))
        .collect();
    table
        .variables
        .iter()
        .zip(&table.bindings)
        .filter(|(v, _)| v.causality == Causality::Output)
        .filter_map(|(v, b)| {
            let feedthrough = b.feedthrough(drive)?;
            let list = inputs
                .iter()
                .filter(|(_, input)| input.is_named_by(feedthrough, drive))
                .map(|(vr, _)| *vr)
                .collect();
            Some((v.name.clone(), list))
        })
        .collect()
}

/// The table: variables with their bindings, in value-reference order.
#[derive(Debug, Clone)]
pub struct VariableTable {
    pub variables: Vec<Variable>,
    pub bindings: Vec<Binding>,
}

impl VariableTable {
    /// Binding of a value reference.
    pub fn binding(&self, value_reference: u32) -> Option<Binding> {
        self.bindings.get(value_reference as usize).copied()
    }

    /// Value reference of a variable by name.
    pub fn value_reference(&self, name: &str) -> Option<u32> {
        self.variables
            .iter()
            .find(|v| v.name == name)
            .map(|v| v.value_reference)
    }
}

struct Builder {
    variables: Vec<Variable>,
    bindings: Vec<Binding>,
}

impl Builder {
    #[allow(clippy::too_many_arguments)]
    fn add(
        &mut self,
        name: String,
        variable_type: VariableType,
        causality: Causality,
        variability: Variability,
        start: Option<Start>,
        unit: Option<&str>,
        display_unit: Option<&str>,
        description: String,
        binding: Binding,
    ) {
        let initial = match causality {
            Causality::Parameter => Some(Initial::Exact),
            Causality::Output => Some(Initial::Calculated),
            _ => None,
        };
        self.variables.push(Variable {
            name,
            value_reference: self.variables.len() as u32,
            variable_type,
            causality,
            variability,
            initial,
            start,
            unit: unit.map(str::to_string),
            display_unit: display_unit.map(str::to_string),
            description,
            // Declared from the binding's range once the table is complete.
            min: None,
            max: None,
            // Inputs have no `initial` and carry their start value.
        });
        self.bindings.push(binding);
    }

    fn parameter(
        &mut self,
        name: String,
        value: f64,
        unit: &str,
        display: Option<&str>,
        description: String,
        binding: Binding,
    ) {
        self.add(
            name,
            VariableType::Real,
            Causality::Parameter,
            Variability::Fixed,
            Some(Start::Real(value)),
            Some(unit),
            display,
            description,
            binding,
        );
    }

    fn output(
        &mut self,
        name: String,
        unit: &str,
        display: Option<&str>,
        description: String,
        binding: Binding,
    ) {
        self.add(
            name,
            VariableType::Real,
            Causality::Output,
            Variability::Continuous,
            None,
            Some(unit),
            display,
            description,
            binding,
        );
    }
}

/// Builds the variable table of the `drive` variant for `mechanism` (for the torque drive,
/// `mechanism` already carries its `drive` inertia, see [`super::variant_mechanism`]).
pub fn table(mechanism: &Mechanism, drive: Drive) -> VariableTable {
    let mut b = Builder {
        variables: Vec::new(),
        bindings: Vec::new(),
    };
    let crank = mechanism.driver.link.clone();
    let angle_description =
        "Crank angle from the ground line (A to D), counter-clockwise positive".to_string();
    match drive {
        Drive::Angle => {
            b.add(
                format!("{crank}.angle"),
                VariableType::Real,
                Causality::Input,
                Variability::Continuous,
                Some(Start::Real(mechanism.driver.reference_angle)),
                Some("rad"),
                Some("deg"),
                format!("{angle_description}, at the start of the step"),
                Binding::CrankAngle,
            );
            b.add(
                format!("{crank}.speed"),
                VariableType::Real,
                Causality::Input,
                Variability::Continuous,
                Some(Start::Real(0.0)),
                Some("rad/s"),
                Some("rpm"),
                "Crank angular speed at the start of the step".into(),
                Binding::CrankSpeed,
            );
            b.add(
                format!("{crank}.acceleration"),
                VariableType::Real,
                Causality::Input,
                Variability::Continuous,
                Some(Start::Real(0.0)),
                Some("rad/s2"),
                None,
                "Crank angular acceleration, constant over the step".into(),
                Binding::CrankAcceleration,
            );
            b.output(
                format!("{crank}.torque"),
                "N.m",
                None,
                "Driving torque the driver applies to the crank (reaction of the prescribed crank rotation, elastic forces included), counter-clockwise positive".into(),
                Binding::CrankTorque,
            );
        }
        Drive::Torque => {
            b.add(
                format!("{crank}.torque"),
                VariableType::Real,
                Causality::Input,
                Variability::Continuous,
                Some(Start::Real(0.0)),
                Some("N.m"),
                None,
                "Torque the drive applies to the crank, counter-clockwise positive (held over the step; with fmi2SetRealInputDerivatives it changes linearly)".into(),
                Binding::CrankTorque,
            );
            b.output(
                format!("{crank}.angle"),
                "rad",
                Some("deg"),
                angle_description.clone(),
                Binding::CrankAngle,
            );
            b.output(
                format!("{crank}.speed"),
                "rad/s",
                Some("rpm"),
                "Crank angular speed".into(),
                Binding::CrankSpeed,
            );
            b.output(
                format!("{crank}.acceleration"),
                "rad/s2",
                None,
                "Crank angular acceleration".into(),
                Binding::CrankAcceleration,
            );
        }
    }
    for (i, p) in mechanism.probes.iter().enumerate() {
        let n = &p.name;
        b.output(
            format!("{n}.deflection"),
            "m",
            Some("mm"),
            format!("Transverse deflection of {n} relative to the chord through the deformed ends of link {}, along its local y", p.link),
            Binding::ProbeDeflection(i),
        );
        b.output(
            format!("{n}.stress"),
            "Pa",
            Some("MPa"),
            format!("Outer-fibre bending stress at {n} (E c dpsi/dx), > 0 for tension in the fibre on the local -y side"),
            Binding::ProbeStress(i),
        );
        b.output(
            format!("{n}.bending_moment"),
            "N.m",
            None,
            format!("Bending moment EI dpsi/dx at {n}"),
            Binding::ProbeBendingMoment(i),
        );
        b.output(
            format!("{n}.axial_force"),
            "N",
            None,
            format!("Axial force EA du/dx at {n}, tension positive"),
            Binding::ProbeAxialForce(i),
        );
    }
    for (j, joint) in mechanism.joints.iter().enumerate() {
        let n = &joint.name;
        b.output(
            format!("joint.{n}.x"),
            "m",
            None,
            format!("Global X of joint {n}, rigid plus elastic (for animation)"),
            Binding::JointX(j),
        );
        b.output(
            format!("joint.{n}.y"),
            "m",
            None,
            format!("Global Y of joint {n}, rigid plus elastic (for animation)"),
            Binding::JointY(j),
        );
    }
    b.output(
        "energy.kinetic".into(),
        "J",
        None,
        "Kinetic energy of the whole motion, rigid plus elastic".into(),
        Binding::KineticEnergy,
    );
    b.output(
        "energy.strain".into(),
        "J",
        None,
        "Elastic strain energy".into(),
        Binding::StrainEnergy,
    );
    b.output(
        "energy.driver_work".into(),
        "J",
        None,
        match drive {
            Drive::Angle => "Work done by the driving torque since the start".into(),
            Drive::Torque => "Work done by the input torque since the start".into(),
        },
        Binding::DriverWork,
    );
    b.output(
        "energy.damping_work".into(),
        "J",
        None,
        "Work done against structural damping since the start".into(),
        Binding::DampingWork,
    );
    // Parameters.
    if drive == Drive::Torque {
        b.parameter(
            format!("{crank}.angle0"),
            mechanism.driver.reference_angle,
            "rad",
            Some("deg"),
            "Initial crank angle".into(),
            Binding::CrankAngle0,
        );
        b.parameter(
            format!("{crank}.speed0"),
            0.0,
            "rad/s",
            Some("rpm"),
            "Initial crank speed".into(),
            Binding::CrankSpeed0,
        );
    }
    for (i, l) in mechanism.links.iter().enumerate() {
        b.parameter(
            format!("{}.length", l.name),
            l.length,
            "m",
            Some("mm"),
            format!("Length of link {} between its joints", l.name),
            Binding::LinkLength(i),
        );
    }
    if let (Some(g), Some(length)) = (&mechanism.ground_link, mechanism.ground_length()) {
        b.parameter(
            format!("{}.length", g.name),
            length,
            "m",
            Some("mm"),
            format!(
                "Distance between the ground pivots {} and {}",
                g.joints[0], g.joints[1]
            ),
            Binding::GroundLength,
        );
    }
    let single = mechanism.materials.len() == 1;
    for (i, m) in mechanism.materials.iter().enumerate() {
        let prefix = if single {
            "material".to_string()
        } else {
            format!("material.{}", m.name)
        };
        b.parameter(
            format!("{prefix}.E"),
            m.youngs_modulus,
            "Pa",
            Some("MPa"),
            format!("Young's modulus of {}", m.name),
            Binding::YoungsModulus(i),
        );
        b.parameter(
            format!("{prefix}.G"),
            m.shear_modulus,
            "Pa",
            Some("MPa"),
            format!("Shear modulus of {}", m.name),
            Binding::ShearModulus(i),
        );
        b.parameter(
            format!("{prefix}.rho"),
            m.density,
            "kg/m3",
            None,
            format!("Density of {}", m.name),
            Binding::Density(i),
        );
    }
    let single = mechanism.sections.len() == 1;
    for (i, s) in mechanism.sections.iter().enumerate() {
        if let SectionShape::Rectangle { width, height } = s.shape {
            let prefix = if single {
                "section".to_string()
            } else {
                format!("section.{}", s.name)
            };
            b.parameter(
                format!("{prefix}.width"),
                width,
                "m",
                Some("mm"),
                format!("Out-of-plane width of the rectangular section {}", s.name),
                Binding::SectionWidth(i),
            );
            b.parameter(
                format!("{prefix}.height"),
                height,
                "m",
                Some("mm"),
                format!(
                    "In-plane height (bending depth) of the rectangular section {}",
                    s.name
                ),
                Binding::SectionHeight(i),
            );
        }
    }
    for (i, inertia) in mechanism.inertias.iter().enumerate() {
        b.parameter(
            format!("{}.inertia", inertia.name),
            inertia.inertia,
            "kg.m2",
            None,
            format!(
                "Moment of inertia of {} turning with link {} at joint {}",
                inertia.name, inertia.link, inertia.joint
            ),
            Binding::Inertia(i),
        );
    }
    b.add(
        "mesh.elements_per_link".into(),
        VariableType::Integer,
        Causality::Parameter,
        Variability::Fixed,
        Some(Start::Integer(mechanism.links[0].elements as i32)),
        None,
        None,
        format!("Number of 3-node isoparametric Timoshenko elements on every link and beam ({} in the FMUs `ked export` builds: peak stresses within 1 % of the mesh-converged ones; 1 with model.level = 0: the seed's 18-dof model of the four-bar)", crate::mechanism::DEFAULT_ELEMENTS_PER_LINK),
        Binding::ElementsPerLink,
    );
    b.add(
        "damping.alpha".into(),
        VariableType::Real,
        Causality::Parameter,
        Variability::Tunable,
        Some(Start::Real(mechanism.damping.alpha)),
        Some("1/s"),
        None,
        "Rayleigh mass-proportional damping coefficient: C = alpha M + beta K".into(),
        Binding::DampingAlpha,
    );
    b.add(
        "damping.beta".into(),
        VariableType::Real,
        Causality::Parameter,
        Variability::Tunable,
        Some(Start::Real(mechanism.damping.beta)),
        Some("s"),
        None,
        "Rayleigh stiffness-proportional damping coefficient: C = alpha M + beta K".into(),
        Binding::DampingBeta,
    );
    b.parameter(
        "gravity.x".into(),
        mechanism.gravity[0],
        "m/s2",
        None,
        "Gravitational acceleration, global X component".into(),
        Binding::GravityX,
    );
    b.parameter(
        "gravity.y".into(),
        mechanism.gravity[1],
        "m/s2",
        None,
        "Gravitational acceleration, global Y component".into(),
        Binding::GravityY,
    );
    b.parameter("solver.max_step".into(), DEFAULT_MAX_STEP, "s", None, "Largest integration sub-step; every communication step is cut into equal sub-steps no longer than this".into(), Binding::MaxStep);
    b.add(
        "model.level".into(),
        VariableType::Integer,
        Causality::Parameter,
        Variability::Fixed,
        Some(Start::Integer(DEFAULT_LEVEL.number())),
        None,
        None,
        "Model level: 0 linear (the seed's KED equation), 1 stiffened (plus the geometric stiffness of the kineto-static axial forces), 2 exact (geometrically exact beams)".into(),
        Binding::ModelLevel,
    );
    b.add(
        "init.steady_state".into(),
        VariableType::Boolean,
        Causality::Parameter,
        Variability::Fixed,
        Some(Start::Boolean(false)),
        None,
        None,
        match drive {
            Drive::Angle => "Start in the periodic steady state of the initial crank speed (true) or quasi-statically: the kineto-static deflection, moving along with the crank (false)".into(),
            Drive::Torque => "Start in the periodic steady state of the angle-driven model at crank.speed0 (true) or quasi-statically: kineto-static deflection of the rigid motion, no elastic velocity (false)".into(),
        },
        Binding::SteadyStateInit,
    );
    b.add(
        "mesh.dofs".into(),
        VariableType::Integer,
        Causality::Output,
        Variability::Discrete,
        None,
        None,
        None,
        "Number of elastic degrees of freedom (generalized coordinates) of the model".into(),
        Binding::DofCount,
    );
    // Outputs for sizing parts, after the older variables so that their value references
    // stay.
    for (i, p) in mechanism.probes.iter().enumerate() {
        let n = &p.name;
        b.output(
            format!("{n}.shear_force"),
            "N",
            None,
            format!("Transverse shear force kGA (dv/dx - psi) at {n}: the local-y force of the part of link {} beyond the point on the part before it (dM/dx = -V)", p.link),
            Binding::ProbeShearForce(i),
        );
        b.output(
            format!("{n}.stress_minus_y"),
            "Pa",
            Some("MPa"),
            format!("Normal stress N/A + M c/I in the outer fibre on the local -y side at {n}, tension positive (with N = 0 it equals {n}.stress)"),
            Binding::ProbeStressMinusY(i),
        );
        b.output(
            format!("{n}.stress_plus_y"),
            "Pa",
            Some("MPa"),
            format!("Normal stress N/A - M c/I in the outer fibre on the local +y side at {n}, tension positive"),
            Binding::ProbeStressPlusY(i),
        );
        b.output(
            format!("{n}.stress_max_abs"),
            "Pa",
            Some("MPa"),
            format!("Largest magnitude of the two outer-fibre stresses at {n}, |N/A| + |M| c/I"),
            Binding::ProbeStressMaxAbs(i),
        );
    }
    for (j, joint) in mechanism.joints.iter().enumerate() {
        let n = &joint.name;
        let what = if joint.ground.is_some() {
            format!("bearing force the mechanism exerts on the ground at pivot {n}")
        } else {
            let first = mechanism
                .beam_ends_at(n)
                .next()
                .map_or("?", |(beam, _)| mechanism.beam(beam).name);
            format!(
                "force the pin of joint {n} exerts on link {first} (the other link takes the negative)"
            )
        };
        for (axis, binding) in [
            ("x", Binding::JointReactionX(j)),
            ("y", Binding::JointReactionY(j)),
        ] {
            b.output(
                format!("joint.{n}.reaction.{axis}"),
                "N",
                None,
                format!("Global {} component of the {what}", axis.to_uppercase()),
                binding,
            );
        }
    }
    // The loads' run-time parts and the sliders' motion, after every older variable.
    for (i, load) in mechanism.loads.iter().enumerate() {
        let n = &load.name;
        for (k, (suffix, unit, what)) in [
            ("force.x", "N", "Global X force"),
            ("force.y", "N", "Global Y force"),
            ("moment", "N.m", "Moment, counter-clockwise positive,"),
        ]
        .into_iter()
        .enumerate()
        {
            b.add(
                format!("{n}.{suffix}"),
                VariableType::Real,
                Causality::Input,
                Variability::Continuous,
                Some(Start::Real(0.0)),
                Some(unit),
                None,
                format!("{what} added to the constant and table values of load {n} (its run-time part, held over the step)"),
                Binding::LoadInput(i, k),
            );
        }
    }
    for (i, slider) in mechanism.sliders.iter().enumerate() {
        let n = &slider.name;
        for (suffix, unit, what, binding) in [
            ("position", "m", "Position", Binding::SliderPosition(i)),
            ("speed", "m/s", "Speed", Binding::SliderSpeed(i)),
            (
                "acceleration",
                "m/s2",
                "Acceleration",
                Binding::SliderAcceleration(i),
            ),
        ] {
            b.output(
                format!("{n}.{suffix}"),
                unit,
                None,
                format!("{what} of slider {n} along its guide, from the guide's point (rigid plus elastic)"),
                binding,
            );
        }
    }
    for (i, body) in mechanism.bodies.iter().enumerate() {
        for (k, point) in body.points.iter().enumerate() {
            for (axis, name) in ["x", "y"].into_iter().enumerate() {
                b.parameter(
                    format!("{}.{}.{name}", body.name, point.name),
                    point.local[axis],
                    "m",
                    Some("mm"),
                    format!(
                        "Local {name} of point {} in the frame of welded body {} (its beams' lengths follow)",
                        point.name, body.name
                    ),
                    Binding::BodyPoint(i, k, axis),
                );
            }
        }
    }
    b.add(
        "init.stability_check".into(),
        VariableType::Boolean,
        Causality::Parameter,
        Variability::Fixed,
        Some(Start::Boolean(true)),
        None,
        None,
        "With init.steady_state: estimate the periodic state's largest Floquet multipliers and warn if it is parametrically unstable (true), or skip the estimate (false: for design studies whose cases are known to be stable; at the default mesh a case of the tolerance study then costs 0.3 to 0.5 s instead of 1.6 to 2.4 s)".into(),
        Binding::StabilityCheck,
    );
    let automatic = match drive {
        Drive::Angle => "as 0 here",
        Drive::Torque => {
            "the default here: generalized-alpha for a crank without a rotor (drive.inertia = 0, or a rotor below 1 % of the mechanism's inertia, as the start finds it), whose root section rings at the Nyquist frequency under Newmark after every change of the torque, and Newmark for a crank with a rotor"
        }
    };
    b.add(
        "solver.integrator".into(),
        VariableType::Integer,
        Causality::Parameter,
        Variability::Fixed,
        Some(Start::Integer(default_integrator(drive))),
        None,
        None,
        format!("Time integrator: 0 Newmark's average acceleration (no numerical damping, second order), 1 generalized-alpha (damps the modes near the sub-step's Nyquist frequency by solver.rho_inf, e.g. those of an undamped model, which Newmark leaves undamped; of the first order where damping dominates), 2 automatic ({automatic})"),
        Binding::Integrator,
    );
    b.add(
        "solver.rho_inf".into(),
        VariableType::Real,
        Causality::Parameter,
        Variability::Fixed,
        Some(Start::Real(DEFAULT_SPECTRAL_RADIUS)),
        Some("1"),
        None,
        "Spectral radius at infinite frequency of generalized-alpha (solver.integrator = 1, or 2 where it takes generalized-alpha), between 0 and 1: 1 is Newmark's average acceleration, lower values damp the unresolved modes more".into(),
        Binding::SpectralRadius,
    );
    let mut table = VariableTable {
        variables: b.variables,
        bindings: b.bindings,
    };
    for (variable, binding) in table.variables.iter_mut().zip(&table.bindings) {
        if matches!(variable.causality, Causality::Parameter | Causality::Input) {
            (variable.min, variable.max) = binding.declared_range();
        }
    }
    table
}

fn unit(name: &str, base: BaseUnit, display: &[(&str, f64)]) -> UnitDefinition {
    UnitDefinition {
        name: name.into(),
        base_unit: BaseUnit {
            factor: if base.factor == 0.0 { 1.0 } else { base.factor },
            ..base
        },
        display_units: display
            .iter()
            .map(|&(n, factor)| DisplayUnit {
                name: n.into(),
                factor,
                offset: 0.0,
            })
            .collect(),
    }
}

/// The unit definitions used by the table.
pub fn unit_definitions() -> Vec<UnitDefinition> {
    let b = BaseUnit::default;
    vec![
        unit("m", BaseUnit { m: 1, ..b() }, &[("mm", 1000.0)]),
        unit(
            "rad",
            BaseUnit { rad: 1, ..b() },
            &[("deg", 180.0 / std::f64::consts::PI)],
        ),
        unit(
            "rad/s",
            BaseUnit {
                rad: 1,
                s: -1,
                ..b()
            },
            &[("rpm", 30.0 / std::f64::consts::PI)],
        ),
        unit(
            "rad/s2",
            BaseUnit {
                rad: 1,
                s: -2,
                ..b()
            },
            &[],
        ),
        unit(
            "N.m",
            BaseUnit {
                kg: 1,
                m: 2,
                s: -2,
                ..b()
            },
            &[],
        ),
        unit(
            "N",
            BaseUnit {
                kg: 1,
                m: 1,
                s: -2,
                ..b()
            },
            &[],
        ),
        unit(
            "Pa",
            BaseUnit {
                kg: 1,
                m: -1,
                s: -2,
                ..b()
            },
            &[("MPa", 1e-6)],
        ),
        unit(
            "kg/m3",
            BaseUnit {
                kg: 1,
                m: -3,
                ..b()
            },
            &[],
        ),
        unit("kg.m2", BaseUnit { kg: 1, m: 2, ..b() }, &[]),
        unit("1/s", BaseUnit { s: -1, ..b() }, &[]),
        unit("s", BaseUnit { s: 1, ..b() }, &[]),
        unit("m/s2", BaseUnit { m: 1, s: -2, ..b() }, &[]),
        unit("m/s", BaseUnit { m: 1, s: -1, ..b() }, &[]),
        unit(
            "J",
            BaseUnit {
                kg: 1,
                m: 2,
                s: -2,
                ..b()
            },
            &[],
        ),
        // Dimensionless (solver.rho_inf).
        unit("1", b(), &[]),
    ]
}

/// FNV-1a 64-bit hash.
pub fn fnv1a(bytes: &[u8], seed: u64) -> u64 {
    let mut hash = 0xcbf2_9ce4_8422_2325u64 ^ seed;
    for &b in bytes {
        hash ^= b as u64;
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

/// The full model description of the `drive` variant of `mechanism` (for the torque drive,
/// with its `drive` inertia). The GUID is a hash of the variant, the mechanism and the
/// variable table, so it changes whenever either does; the model identifier does not enter,
/// so one library serves an FMU under any name.
pub fn description(
    mechanism: &Mechanism,
    drive: Drive,
    model_identifier: &str,
) -> (ModelDescription, VariableTable) {
    let table = table(mechanism, drive);
    let mut key = String::from(match drive {
        Drive::Angle => "angle-driven",
        Drive::Torque => "torque-driven",
    });
    // The description's own model identifier does not enter either.
    let mut keyed = mechanism.clone();
    keyed.model_identifier = None;
    key.push_str(&keyed.to_json());
    for v in &table.variables {
        key.push_str(&format!("{v:?}"));
    }
    let dependencies = output_dependencies(&table, drive);
    key.push_str(&format!("{dependencies:?}"));
    let (a, b) = (fnv1a(key.as_bytes(), 0), fnv1a(key.as_bytes(), 0x5bd1_e995));
    let guid = format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    );
    let how = match drive {
        Drive::Angle => {
            "driven by a prescribed crank angle (inputs angle, speed, acceleration; output: driving torque)"
        }
        Drive::Torque => {
            "driven by an input torque on the crank (outputs: crank angle, speed, acceleration)"
        }
    };
    let description = ModelDescription {
        model_name: mechanism.name.clone(),
        model_identifier: model_identifier.to_string(),
        guid,
        description: format!(
            "Kineto-elastodynamic model (isoparametric Timoshenko beams, global elastic dofs) of {}, {how}. {}",
            mechanism.name, mechanism.description
        ),
        generation_tool: format!("ked-fmu {}", env!("CARGO_PKG_VERSION")),
        version: env!("CARGO_PKG_VERSION").to_string(),
        unit_definitions: unit_definitions(),
        variables: table.variables.clone(),
        default_experiment: DefaultExperiment {
            start_time: 0.0,
            stop_time: 1.0,
            tolerance: 1e-6,
            step_size: 1e-3,
        },
        capabilities: Capabilities {
            can_handle_variable_communication_step_size: true,
            can_interpolate_inputs: true,
            max_output_derivative_order: 0,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: true,
        },
        output_dependencies: dependencies,
    };
    (description, table)
}
