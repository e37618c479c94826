//! Mechanism description: the links, joints, sections, materials, inertias and probes of a
//! flexible planar linkage, read from JSON (serde) and validated.
//!
//! Conventions: global frame OXY; every link is a straight beam between two revolute joints,
//! its local x runs from its first joint to its second, local y = e_z x local x. The driver
//! link (the crank) turns about its first joint, which must be a ground pivot; the crank
//! angle is the angle of its local x from global X, counter-clockwise positive. Section
//! `height` lies in the plane of motion (bending about e_z), `width` out of it.
//!
//! The built-in [`Mechanism::four_bar_benchmark`] is the Nath & Ghosh four-bar of the seed
//! paper: A at the origin, D on +X, open assembly with the coupler above AD.
//!
//! Beyond revolute joints and binary links:
//! - [`Slider`]: a prismatic joint, a moving joint on a straight guide fixed to the ground
//!   (any point and direction: offset guides allowed) with the block's lumped mass; the links
//!   at the joint are pinned to the block. A guide on a moving link is out of scope.
//! - [`Load`]: a force and a moment at a joint or at a point of a link, as a constant, a
//!   periodic table over the crank angle in degrees (an indicator diagram) and a run-time
//!   input; they enter the elastic model's load P.
//! - [`Body`]: a welded (rigid-jointed) set of straight beams between points of its own frame,
//!   jointed at any of its points that is a joint of the description (a ternary plate, a
//!   bell-crank); beams are numbered links first, then the bodies' beams ([`Mechanism::beam`]),
//!   bodies links first, then the welded bodies (the kinematics' body order).
//! - [`SectionShape`]: rectangle, solid circle and tube with their shear correction factors
//!   (Cowper), or any section by its properties; [`Section::shear_correction`] overrides.
//!
//! [`Mechanism::validate`] refuses a description that cannot be used with an error naming the
//! field and the value (a linkage whose mobility is not one included); it never panics.
//! `examples/*.json` are templates: a slider-crank, the same with a gas force, the benchmark
//! under gravity and a load torque, a Watt six-bar, a six-bar with a welded ternary plate.

use crate::shown::Shown;
use serde::{Deserialize, Serialize};

use crate::kinematics::{
    BodyJoint, BodySpec, JointSpec, Kinematics, KinematicsError, LinkSpec, Linkage, SliderSpec,
};

/// JSON of the built-in benchmark mechanism.
pub const FOUR_BAR_JSON: &str = include_str!("../resources/fourbar.json");

/// Largest number of elements per link accepted (keeps a typo from allocating gigabytes).
pub const MAX_ELEMENTS_PER_LINK: usize = 512;

/// Elements on every link and beam of the default mesh, the one the command line (`ked`
/// without `--elements-per-link`) and the FMUs it exports use: with it the peak stresses of
/// every shipped example (the benchmark and `examples/*.json` at their design speeds, levels
/// linear and stiffened) lie within 1 % of their mesh-converged values
/// (`scripts/mesh_convergence.py` prints the table; README, "Defaults"). The Rust API keeps
/// what a description says: [`Mechanism::four_bar_benchmark`] is the seed's one element per
/// link; [`Mechanism::with_default_mesh`] applies this rule.
pub const DEFAULT_ELEMENTS_PER_LINK: usize = 12;

/// A description that cannot be used, with the field and the value that is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MechanismError {
    #[error("mechanism JSON is invalid: {0}")]
    Json(String),
    #[error("{field} = {} is invalid: {reason}", Shown(*value))]
    InvalidValue {
        field: String,
        value: f64,
        reason: &'static str,
    },
    #[error("{field} names '{name}', which does not exist")]
    UnknownName { field: String, name: String },
    #[error("the name '{name}' is used twice in {field}")]
    DuplicateName { field: String, name: String },
    #[error("{field}: {reason}")]
    Invalid { field: String, reason: String },
}

/// Linear elastic isotropic material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    pub name: String,
    /// Young's modulus E \[Pa\].
    pub youngs_modulus: f64,
    /// Shear modulus G \[Pa\].
    pub shear_modulus: f64,
    /// Density rho [kg/m^3].
    pub density: f64,
}

/// Cross-section of a link (unknown fields are not rejected here: serde's `flatten` does not
/// support it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Section {
    pub name: String,
    #[serde(flatten)]
    pub shape: SectionShape,
    /// Timoshenko shear correction factor k [-]: overrides the shape's own value; required for
    /// a `general` section.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shear_correction: Option<f64>,
}

/// Geometry of a cross-section. Bending is about the out-of-plane axis; the outer fibre is the
/// largest distance from the centroid in the plane of motion.
///
/// Shear correction factors k (unless `shear_correction` overrides them), with Poisson's ratio
/// nu = E / (2 G) - 1 of the link's material, from G. R. Cowper, "The shear coefficient in
/// Timoshenko's beam theory", J. Appl. Mech. 33 (1966) 335-340, Table 1:
///
/// ```text
/// rectangle   k = 5/6 (the classical value, independent of nu; Cowper: 10 (1 + nu) / (12 + 11 nu))
/// circle      k = 6 (1 + nu) / (7 + 6 nu)                      (0.886 at nu = 0.3)
/// tube        k = 6 (1 + nu) (1 + m^2)^2 / ((7 + 6 nu) (1 + m^2)^2 + (20 + 12 nu) m^2),
///             m = inner / outer diameter                         (0.530 at nu = 0.3, m -> 1)
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum SectionShape {
    /// Solid rectangle: A = b h, I = b h^3 / 12, c = h / 2.
    Rectangle {
        /// Out-of-plane width b \[m\].
        width: f64,
        /// In-plane height h \[m\] (the bending depth).
        height: f64,
    },
    /// Solid circle: A = pi d^2 / 4, I = pi d^4 / 64, c = d / 2.
    Circle {
        /// Diameter d \[m\].
        diameter: f64,
    },
    /// Circular tube: A = pi (D^2 - d^2) / 4, I = pi (D^4 - d^4) / 64, c = D / 2.
    Tube {
        /// Outer diameter D \[m\].
        outer_diameter: f64,
        /// Inner diameter d, smaller than D (0: a solid circle) \[m\].
        inner_diameter: f64,
    },
    /// Any section given by its properties (with `shear_correction` on the section).
    General {
        /// Area A [m^2].
        area: f64,
        /// Second moment of area about the out-of-plane axis I [m^4].
        second_moment: f64,
        /// Distance from the centroid to the outer fibre c \[m\].
        outer_fibre: f64,
    },
}

/// Section properties derived from a [`Section`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionProperties {
    /// Area A [m^2].
    pub area: f64,
    /// Second moment of area I [m^4].
    pub second_moment: f64,
    /// Outer-fibre distance c \[m\].
    pub outer_fibre: f64,
    /// Shear correction factor k [-].
    pub shear_correction: f64,
}

/// Cowper's shear correction factor of a circular tube of diameter ratio `m` = inner / outer
/// (0: the solid circle) at Poisson's ratio `poisson` [-].
pub fn tube_shear_correction(m: f64, poisson: f64) -> f64 {
    let q = (1.0 + m * m).powi(2);
    6.0 * (1.0 + poisson) * q / ((7.0 + 6.0 * poisson) * q + (20.0 + 12.0 * poisson) * m * m)
}

impl Section {
    /// Area, second moment, outer-fibre distance and shear correction, with Poisson's ratio
    /// `poisson` [-] for the shapes whose shear correction depends on it.
    pub fn properties(&self, poisson: f64) -> SectionProperties {
        use std::f64::consts::PI;
        let (area, second_moment, outer_fibre, shear_correction) = match self.shape {
            SectionShape::Rectangle { width, height } => (
                width * height,
                width * height.powi(3) / 12.0,
                height / 2.0,
                5.0 / 6.0,
            ),
            SectionShape::Circle { diameter } => (
                PI * diameter * diameter / 4.0,
                PI * diameter.powi(4) / 64.0,
                diameter / 2.0,
                tube_shear_correction(0.0, poisson),
            ),
            SectionShape::Tube {
                outer_diameter,
                inner_diameter,
            } => (
                PI * (outer_diameter * outer_diameter - inner_diameter * inner_diameter) / 4.0,
                PI * (outer_diameter.powi(4) - inner_diameter.powi(4)) / 64.0,
                outer_diameter / 2.0,
                tube_shear_correction(inner_diameter / outer_diameter, poisson),
            ),
            SectionShape::General {
                area,
                second_moment,
                outer_fibre,
            } => (area, second_moment, outer_fibre, f64::NAN),
        };
        SectionProperties {
            area,
            second_moment,
            outer_fibre,
            shear_correction: self.shear_correction.unwrap_or(shear_correction),
        }
    }
}

/// A revolute joint: a ground pivot or a moving joint between link ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Joint {
    pub name: String,
    /// Fixed position of a ground pivot \[m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground: Option<[f64; 2]>,
    /// Approximate position at the reference crank angle \[m\]: selects the assembly branch.
    /// Needed for moving joints other than the crank's second joint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guess: Option<[f64; 2]>,
}

/// The frame between two ground pivots, named so that its length can be a parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundLink {
    pub name: String,
    /// The two ground pivots; changing the length moves the second along the line joining them.
    pub joints: [String; 2],
}

/// A straight flexible link between two joints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    pub name: String,
    /// First and second joint; local x runs from the first to the second.
    pub joints: [String; 2],
    /// Length between the joints \[m\].
    pub length: f64,
    pub section: String,
    pub material: String,
    /// Number of 3-node beam elements along the link.
    #[serde(default = "one")]
    pub elements: usize,
}

fn one() -> usize {
    1
}

/// A rigid-jointed (welded) body of several straight beams: a ternary plate as a triangle of
/// beams, a bent bell-crank, a link with a side arm. Its `points` are given in the body's own
/// frame (any origin and orientation: the kinematics places the body by its joints). A point
/// named like a joint of the description is that joint (pinned there to the other links and
/// bodies, a ground pivot or a slider as for links); any other point is an internal corner.
/// All beams of the body that meet at a point are welded there (they share translation and
/// rotation). Joints sit at beam ends: to joint a body in the middle of a beam, split the
/// beam there. The body needs at least two joints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    pub name: String,
    /// The body's joints and corners in its own frame.
    pub points: Vec<BodyPoint>,
    /// The straight beams between the points.
    pub beams: Vec<BodyBeam>,
}

/// A named point of a [`Body`] in the body's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyPoint {
    /// A joint's name, or the name of an internal corner.
    pub name: String,
    /// Position in the body frame \[m\].
    pub local: [f64; 2],
}

/// A straight beam of a [`Body`] between two of its points; its local x runs from the first
/// point to the second, its length is their distance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyBeam {
    /// Name, unique among the links and all bodies' beams (probes and loads name it as their
    /// `link`).
    pub name: String,
    /// First and second point.
    pub points: [String; 2],
    pub section: String,
    pub material: String,
    /// Number of 3-node beam elements along the beam.
    #[serde(default = "one")]
    pub elements: usize,
}

/// Where a beam of the description lies: a link, or a beam of a welded body.
#[derive(Debug, Clone, PartialEq)]
pub struct BeamGeometry<'a> {
    pub name: &'a str,
    /// The body it belongs to, in body order (links, then the welded bodies) [-].
    pub body: usize,
    /// Names of its first and second end points (joints or body corners).
    pub ends: [&'a str; 2],
    /// Its ends in the body frame (a link's frame: first joint at the origin, second on the
    /// local x axis) \[m\].
    pub start: [f64; 2],
    pub end: [f64; 2],
    /// Length \[m\].
    pub length: f64,
    pub section: &'a str,
    pub material: &'a str,
    /// Number of elements [-].
    pub elements: usize,
}

/// The driven link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Driver {
    /// Name of the crank, a link or a welded body; it turns about its first joint (a body's:
    /// its first point that is a joint), a ground pivot. A body crank's angle is that of its
    /// frame's local x axis.
    pub link: String,
    /// Crank angle at which the joints' `guess` positions hold \[rad\].
    #[serde(default)]
    pub reference_angle: f64,
}

/// A rigid body attached to a link at a joint (a flywheel, a gear, a motor rotor).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Inertia {
    pub name: String,
    pub joint: String,
    /// The link it turns with (or a welded body, or one of its beams).
    pub link: String,
    /// Moment of inertia about the joint axis J [kg m^2].
    pub inertia: f64,
    /// Mass, concentrated at the joint \[kg\].
    #[serde(default)]
    pub mass: f64,
}

/// A prismatic joint: the moving joint `joint` slides on a straight guide fixed to the ground,
/// the line through `point` along `direction` (an offset guide need not pass through the
/// crank pivot; no end stops). The links that meet at the joint are pinned to the slider block
/// (revolute); the block only translates and carries the lumped `mass`. Elastically the joint
/// moves freely along the guide and not across it. A guide on a moving link is not supported.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Slider {
    /// Output name prefix, e.g. `slider`.
    pub name: String,
    /// The moving joint on the guide.
    pub joint: String,
    /// A point of the guide line \[m\].
    pub point: [f64; 2],
    /// Direction of the guide line, any length but zero; positions along the guide are
    /// measured from `point` in this direction [-].
    pub direction: [f64; 2],
    /// Mass of the slider block, lumped at the joint \[kg\].
    #[serde(default)]
    pub mass: f64,
}

/// A force and a moment at a joint or at a point of a link, fixed in the global frame: the sum
/// of a constant, a periodic table over the crank angle (an indicator diagram) and a run-time
/// input (0 at the start; [`crate::sim::Core::set_load_input`], the FMU input named after the
/// load). It enters the load P of the elastic model, so the kineto-static axial forces of the
/// geometric stiffening include it.
///
/// Where: at `joint` (on the end of `link` there; without `link`, on the first link in the
/// description's order that ends at the joint: the moment acts on that link's rotation), or
/// at the point `position` (a fraction of the length from the first joint) of `link`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Load {
    /// Name, also of the run-time input.
    pub name: String,
    /// The joint it acts at.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<String>,
    /// The link it acts on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<String>,
    /// Position along `link` as a fraction of its length, 0 at its first joint (without a
    /// `joint` only) [-].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<f64>,
    /// Constant force (F_x, F_y) in the global frame \[N\].
    #[serde(default)]
    pub force: [f64; 2],
    /// Constant moment about the out-of-plane axis, counter-clockwise positive [N m].
    #[serde(default)]
    pub moment: f64,
    /// Periodic part over the crank angle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<LoadTable>,
}

/// A load's periodic part over the crank angle: values at crank angles in degrees, linearly
/// interpolated and periodic in one revolution (the last point joins the first at its angle
/// plus 360 deg). A column left empty is zero.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadTable {
    /// Crank angles, strictly increasing, spanning less than one revolution \[deg\].
    pub crank_angle_deg: Vec<f64>,
    /// Force along global X at each angle \[N\].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub force_x: Vec<f64>,
    /// Force along global Y at each angle \[N\].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub force_y: Vec<f64>,
    /// Moment at each angle, counter-clockwise positive [N m].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub moment: Vec<f64>,
}

impl LoadTable {
    /// The table interval `crank_angle` \[rad\] (any size) falls in: its phase in the table's
    /// degrees (from the first angle on), the interval's first row k, its last row (0 for
    /// the wrap from the last angle to the first + 360) and that row's angle \[deg\].
    fn interval(&self, crank_angle: f64) -> (f64, usize, usize, f64) {
        let angles = &self.crank_angle_deg;
        let first = angles[0];
        let phase = (crank_angle.rem_euclid(std::f64::consts::TAU).to_degrees() - first)
            .rem_euclid(360.0)
            + first;
        let k = angles.partition_point(|&a| a <= phase).saturating_sub(1);
        if k + 1 < angles.len() {
            (phase, k, k + 1, angles[k + 1])
        } else {
            (phase, k, 0, first + 360.0)
        }
    }

    /// (F_x, F_y) \[N\] and moment [N m] at crank angle `crank_angle` \[rad\] (any size).
    pub fn value(&self, crank_angle: f64) -> ([f64; 2], f64) {
        let (phase, k, next, next_angle) = self.interval(crank_angle);
        let angles = &self.crank_angle_deg;
        let span = next_angle - angles[k];
        let t = if span > 0.0 {
            ((phase - angles[k]) / span).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let at = |column: &[f64]| {
            if column.is_empty() {
                0.0
            } else {
                column[k] + t * (column[next] - column[k])
            }
        };
        ([at(&self.force_x), at(&self.force_y)], at(&self.moment))
    }

    /// d/d(crank angle) of [`LoadTable::value`] at `crank_angle` \[rad\]: the slope of the
    /// interval [`LoadTable::value`] interpolates in (at a table angle the interval that
    /// starts there, the right derivative), (dF_x, dF_y) [N/rad] and d moment [N m/rad].
    pub fn slope(&self, crank_angle: f64) -> ([f64; 2], f64) {
        let (_, k, next, next_angle) = self.interval(crank_angle);
        let span = (next_angle - self.crank_angle_deg[k]).to_radians();
        let at = |column: &[f64]| {
            if column.is_empty() || span <= 0.0 {
                0.0
            } else {
                (column[next] - column[k]) / span
            }
        };
        ([at(&self.force_x), at(&self.force_y)], at(&self.moment))
    }
}

/// A point on a link whose deflection and stresses are output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Probe {
    /// Output name prefix, e.g. `rocker.midspan`.
    pub name: String,
    pub link: String,
    /// Position along the link as a fraction of its length, 0 at the first joint [-].
    pub position: f64,
}

/// Rayleigh structural damping C = alpha M + beta K.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Damping {
    /// Mass-proportional coefficient alpha [1/s].
    pub alpha: f64,
    /// Stiffness-proportional coefficient beta \[s\].
    pub beta: f64,
}

/// A complete mechanism description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mechanism {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// FMU model identifier (the angle-driven FMU's; the torque-driven one appends `_Torque`);
    /// default: the `name` sanitized, see [`crate::fmu::model_identifier`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_identifier: Option<String>,
    pub materials: Vec<Material>,
    pub sections: Vec<Section>,
    pub joints: Vec<Joint>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground_link: Option<GroundLink>,
    pub links: Vec<Link>,
    /// Welded multi-beam bodies (after the links in body order).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub bodies: Vec<Body>,
    pub driver: Driver,
    #[serde(default)]
    pub inertias: Vec<Inertia>,
    /// Prismatic joints on ground guides.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sliders: Vec<Slider>,
    /// Gravitational acceleration [m/s^2].
    #[serde(default)]
    pub gravity: [f64; 2],
    #[serde(default)]
    pub probes: Vec<Probe>,
    #[serde(default)]
    pub damping: Damping,
    /// External forces and moments.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub loads: Vec<Load>,
}

fn positive(field: impl Into<String>, value: f64) -> Result<(), MechanismError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(MechanismError::InvalidValue {
            field: field.into(),
            value,
            reason: "must be a finite number greater than zero",
        })
    }
}

fn non_negative(field: impl Into<String>, value: f64) -> Result<(), MechanismError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(MechanismError::InvalidValue {
            field: field.into(),
            value,
            reason: "must be a finite number, zero or greater",
        })
    }
}

fn finite(field: impl Into<String>, value: f64) -> Result<(), MechanismError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(MechanismError::InvalidValue {
            field: field.into(),
            value,
            reason: "must be finite",
        })
    }
}

fn unique<'a>(field: &str, names: impl Iterator<Item = &'a str>) -> Result<(), MechanismError> {
    let mut seen = std::collections::HashSet::new();
    for name in names {
        if !seen.insert(name) {
            return Err(MechanismError::DuplicateName {
                field: field.to_string(),
                name: name.to_string(),
            });
        }
    }
    Ok(())
}

impl Mechanism {
    /// Parses and validates a JSON description.
    pub fn from_json(text: &str) -> Result<Self, MechanismError> {
        let mechanism: Mechanism =
            serde_json::from_str(text).map_err(|e| MechanismError::Json(e.to_string()))?;
        mechanism.validate()?;
        Ok(mechanism)
    }

    /// The JSON text of this description (pretty-printed).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a mechanism always serializes")
    }

    /// The Nath & Ghosh four-bar of the seed paper, as the paper meshes it: one element per
    /// link, 18 dofs (the paper's reproduction; its peak rocker stress, 206 MPa at 600 rpm, is
    /// not mesh-converged: [`Mechanism::with_default_mesh`] gives the mesh of the command
    /// line's and the exported FMU's defaults).
    pub fn four_bar_benchmark() -> Self {
        Self::from_json(FOUR_BAR_JSON).expect("the built-in mechanism is valid")
    }

    /// This description with the default mesh: [`DEFAULT_ELEMENTS_PER_LINK`] elements on
    /// every link and beam.
    pub fn with_default_mesh(mut self) -> Self {
        self.set_elements_per_link(DEFAULT_ELEMENTS_PER_LINK);
        self
    }

    /// The same mechanism whatever its mesh: equal descriptions but for the element counts.
    pub fn same_but_mesh(&self, other: &Mechanism) -> bool {
        let (mut a, mut b) = (self.clone(), other.clone());
        a.set_elements_per_link(1);
        b.set_elements_per_link(1);
        a == b
    }

    /// Index of the named link.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Index of the named joint.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The material of link `link`.
    pub fn link_material(&self, link: usize) -> &Material {
        self.beam_material(link)
    }

    /// The section properties of link `link` (the shear correction with the Poisson's ratio
    /// E / (2 G) - 1 of its material).
    pub fn link_section(&self, link: usize) -> SectionProperties {
        self.beam_section(link)
    }

    /// Number of beams: the links, then every welded body's beams in order.
    pub fn beam_count(&self) -> usize {
        self.links.len() + self.bodies.iter().map(|b| b.beams.len()).sum::<usize>()
    }

    /// Beam `beam` (beam i < links.len() is link i, the bodies' beams follow in order).
    pub fn beam(&self, beam: usize) -> BeamGeometry<'_> {
        if let Some(link) = self.links.get(beam) {
            return BeamGeometry {
                name: &link.name,
                body: beam,
                ends: [&link.joints[0], &link.joints[1]],
                start: [0.0, 0.0],
                end: [link.length, 0.0],
                length: link.length,
                section: &link.section,
                material: &link.material,
                elements: link.elements,
            };
        }
        let mut k = beam - self.links.len();
        for (b, body) in self.bodies.iter().enumerate() {
            if k < body.beams.len() {
                let bb = &body.beams[k];
                let at = |name: &str| {
                    body.points
                        .iter()
                        .find(|p| p.name == name)
                        .map_or([f64::NAN; 2], |p| p.local)
                };
                let (start, end) = (at(&bb.points[0]), at(&bb.points[1]));
                return BeamGeometry {
                    name: &bb.name,
                    body: self.links.len() + b,
                    ends: [&bb.points[0], &bb.points[1]],
                    start,
                    end,
                    length: (end[0] - start[0]).hypot(end[1] - start[1]),
                    section: &bb.section,
                    material: &bb.material,
                    elements: bb.elements,
                };
            }
            k -= body.beams.len();
        }
        panic!(
            "beam index {beam} out of range ({} beams)",
            self.beam_count()
        )
    }

    /// Index of the link or body beam named `name`.
    pub fn beam_index(&self, name: &str) -> Option<usize> {
        (0..self.beam_count()).find(|&i| self.beam(i).name == name)
    }

    /// Index in body order (links, then welded bodies) of the link or body named `name`.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.link_index(name).or_else(|| {
            self.bodies
                .iter()
                .position(|b| b.name == name)
                .map(|b| self.links.len() + b)
        })
    }

    /// The beams with an end at joint (or body point) `joint`, in beam order, with the end
    /// (0: first, 1: second).
    pub fn beam_ends_at<'a>(&'a self, joint: &'a str) -> impl Iterator<Item = (usize, usize)> + 'a {
        (0..self.beam_count()).filter_map(move |i| {
            self.beam(i)
                .ends
                .iter()
                .position(|e| *e == joint)
                .map(|end| (i, end))
        })
    }

    /// The material of beam `beam`.
    pub fn beam_material(&self, beam: usize) -> &Material {
        let name = self.beam(beam).material;
        self.materials
            .iter()
            .find(|m| m.name == name)
            .expect("validated")
    }

    /// The section properties of beam `beam` (the shear correction with the Poisson's ratio
    /// E / (2 G) - 1 of its material).
    pub fn beam_section(&self, beam: usize) -> SectionProperties {
        let name = self.beam(beam).section;
        let material = self.beam_material(beam);
        let poisson = material.youngs_modulus / (2.0 * material.shear_modulus) - 1.0;
        self.sections
            .iter()
            .find(|s| s.name == name)
            .expect("validated")
            .properties(poisson)
    }

    /// Where inertia `inertia` sits: (beam, end 0 or 1) of the first beam of its link or body
    /// that ends at its joint.
    pub fn inertia_place(&self, inertia: usize) -> (usize, usize) {
        let i = &self.inertias[inertia];
        self.beam_ends_at(&i.joint)
            .find(|&(beam, _)| {
                let b = self.beam(beam);
                b.name == i.link || Some(b.body) == self.body_index(&i.link)
            })
            .expect("validated")
    }

    /// Index of the driven link or body in body order (links, then welded bodies).
    pub fn driver_index(&self) -> usize {
        self.body_index(&self.driver.link).expect("validated")
    }

    /// The joint the crank turns about: a link's first joint, a body's first point that is a
    /// joint (None for an unknown driver).
    pub fn driver_pivot(&self) -> Option<&str> {
        match self.link_index(&self.driver.link) {
            Some(link) => Some(&self.links[link].joints[0]),
            None => self
                .bodies
                .iter()
                .find(|b| b.name == self.driver.link)?
                .points
                .iter()
                .map(|p| p.name.as_str())
                .find(|p| self.joint_index(p).is_some()),
        }
    }

    /// The beam (and its end) of the crank at its pivot, whose rotation the drive prescribes.
    pub fn driver_pivot_place(&self) -> (usize, usize) {
        let driver = self.driver_index();
        let pivot = self.driver_pivot().expect("validated");
        self.beam_ends_at(pivot)
            .find(|&(beam, _)| self.beam(beam).body == driver)
            .expect("validated")
    }

    /// Joint indices of link `link` (first, second).
    pub fn link_joints(&self, link: usize) -> [usize; 2] {
        let j = &self.links[link].joints;
        [
            self.joint_index(&j[0]).expect("validated"),
            self.joint_index(&j[1]).expect("validated"),
        ]
    }

    /// Sets every link's and every body beam's number of elements.
    pub fn set_elements_per_link(&mut self, elements: usize) {
        for link in &mut self.links {
            link.elements = elements;
        }
        for beam in self.bodies.iter_mut().flat_map(|b| b.beams.iter_mut()) {
            beam.elements = elements;
        }
    }

    /// Distance between the ground link's pivots \[m\], if a ground link is named.
    pub fn ground_length(&self) -> Option<f64> {
        let g = self.ground_link.as_ref()?;
        let a = self.joints[self.joint_index(&g.joints[0])?].ground?;
        let b = self.joints[self.joint_index(&g.joints[1])?].ground?;
        Some(((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt())
    }

    /// Moves the ground link's second pivot along the line of the pivots so that their
    /// distance is `length` \[m\]; moving-joint guesses are scaled about the first pivot by the
    /// same ratio so the assembly branch stays the same.
    pub fn set_ground_length(&mut self, length: f64) -> Result<(), MechanismError> {
        positive("ground_link.length", length)?;
        let Some(g) = self.ground_link.clone() else {
            return Err(MechanismError::Invalid {
                field: "ground_link".into(),
                reason: "the mechanism names no ground link".into(),
            });
        };
        let ia = self.joint_index(&g.joints[0]).expect("validated");
        let ib = self.joint_index(&g.joints[1]).expect("validated");
        let a = self.joints[ia].ground.expect("validated");
        let b = self.joints[ib].ground.expect("validated");
        let old = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let ratio = length / old;
        let moved = [a[0] + (b[0] - a[0]) * ratio, a[1] + (b[1] - a[1]) * ratio];
        // The distance as `ground_length` (and `validate`) computes it: below about 1e-154 m
        // its square underflows to zero, and the mechanism could not be read back.
        let placed = ((moved[0] - a[0]).powi(2) + (moved[1] - a[1]).powi(2)).sqrt();
        if !(placed.is_finite() && placed > 0.0) {
            return Err(MechanismError::InvalidValue {
                field: "ground_link.length".into(),
                value: length,
                reason: "is too small: the ground pivots' distance underflows to zero",
            });
        }
        self.joints[ib].ground = Some(moved);
        for joint in &mut self.joints {
            if let Some(guess) = joint.guess.as_mut() {
                guess[0] = a[0] + (guess[0] - a[0]) * ratio;
                guess[1] = a[1] + (guess[1] - a[1]) * ratio;
            }
        }
        Ok(())
    }

    /// Checks every field; the error names the field and the value.
    pub fn validate(&self) -> Result<(), MechanismError> {
        unique("materials", self.materials.iter().map(|m| m.name.as_str()))?;
        unique("sections", self.sections.iter().map(|s| s.name.as_str()))?;
        unique("joints", self.joints.iter().map(|j| j.name.as_str()))?;
        unique("links", self.links.iter().map(|l| l.name.as_str()))?;
        unique("inertias", self.inertias.iter().map(|l| l.name.as_str()))?;
        unique("probes", self.probes.iter().map(|l| l.name.as_str()))?;
        unique("sliders", self.sliders.iter().map(|s| s.name.as_str()))?;
        unique("loads", self.loads.iter().map(|s| s.name.as_str()))?;
        unique(
            "links and bodies",
            self.links
                .iter()
                .map(|l| l.name.as_str())
                .chain(self.bodies.iter().map(|b| b.name.as_str())),
        )?;
        unique(
            "links and body beams",
            self.links.iter().map(|l| l.name.as_str()).chain(
                self.bodies
                    .iter()
                    .flat_map(|b| b.beams.iter().map(|bb| bb.name.as_str())),
            ),
        )?;
        for m in &self.materials {
            positive(
                format!("materials[{}].youngs_modulus", m.name),
                m.youngs_modulus,
            )?;
            positive(
                format!("materials[{}].shear_modulus", m.name),
                m.shear_modulus,
            )?;
            positive(format!("materials[{}].density", m.name), m.density)?;
        }
        for s in &self.sections {
            let field = |f: &str| format!("sections[{}].{f}", s.name);
            match s.shape {
                SectionShape::Rectangle { width, height } => {
                    positive(field("width"), width)?;
                    positive(field("height"), height)?;
                }
                SectionShape::Circle { diameter } => positive(field("diameter"), diameter)?,
                SectionShape::Tube {
                    outer_diameter,
                    inner_diameter,
                } => {
                    positive(field("outer_diameter"), outer_diameter)?;
                    non_negative(field("inner_diameter"), inner_diameter)?;
                    if inner_diameter >= outer_diameter {
                        return Err(MechanismError::InvalidValue {
                            field: field("inner_diameter"),
                            value: inner_diameter,
                            reason: "must be smaller than the outer diameter",
                        });
                    }
                }
                SectionShape::General {
                    area,
                    second_moment,
                    outer_fibre,
                } => {
                    positive(field("area"), area)?;
                    positive(field("second_moment"), second_moment)?;
                    non_negative(field("outer_fibre"), outer_fibre)?;
                    if s.shear_correction.is_none() {
                        return Err(MechanismError::Invalid {
                            field: field("shear_correction"),
                            reason: "a general section needs its shear correction factor".into(),
                        });
                    }
                }
            }
            if let Some(k) = s.shear_correction {
                positive(field("shear_correction"), k)?;
            }
        }
        for j in &self.joints {
            for (what, p) in [("ground", j.ground), ("guess", j.guess)] {
                if let Some(p) = p {
                    finite(format!("joints[{}].{what}[0]", j.name), p[0])?;
                    finite(format!("joints[{}].{what}[1]", j.name), p[1])?;
                }
            }
        }
        if self.links.is_empty() {
            return Err(MechanismError::Invalid {
                field: "links".into(),
                reason: "a mechanism needs at least one link".into(),
            });
        }
        let joint_known = |field: String, name: &str| -> Result<(), MechanismError> {
            if self.joint_index(name).is_some() {
                Ok(())
            } else {
                Err(MechanismError::UnknownName {
                    field,
                    name: name.to_string(),
                })
            }
        };
        for l in &self.links {
            positive(format!("links[{}].length", l.name), l.length)?;
            for (k, j) in l.joints.iter().enumerate() {
                joint_known(format!("links[{}].joints[{k}]", l.name), j)?;
            }
            if l.joints[0] == l.joints[1] {
                return Err(MechanismError::Invalid {
                    field: format!("links[{}].joints", l.name),
                    reason: format!("both ends are joint '{}'", l.joints[0]),
                });
            }
            if !self.sections.iter().any(|s| s.name == l.section) {
                return Err(MechanismError::UnknownName {
                    field: format!("links[{}].section", l.name),
                    name: l.section.clone(),
                });
            }
            if !self.materials.iter().any(|m| m.name == l.material) {
                return Err(MechanismError::UnknownName {
                    field: format!("links[{}].material", l.name),
                    name: l.material.clone(),
                });
            }
            if l.elements == 0 || l.elements > MAX_ELEMENTS_PER_LINK {
                return Err(MechanismError::InvalidValue {
                    field: format!("links[{}].elements", l.name),
                    value: l.elements as f64,
                    reason: "must be between 1 and 512",
                });
            }
        }
        self.validate_bodies()?;
        for j in &self.joints {
            if self.beam_ends_at(&j.name).next().is_none() {
                return Err(MechanismError::Invalid {
                    field: format!("joints[{}]", j.name),
                    reason: "the joint is not connected to any link or body beam".into(),
                });
            }
        }
        let (Some(_), Some(pivot)) = (self.body_index(&self.driver.link), self.driver_pivot())
        else {
            return Err(MechanismError::UnknownName {
                field: "driver.link".into(),
                name: self.driver.link.clone(),
            });
        };
        finite("driver.reference_angle", self.driver.reference_angle)?;
        // The crank angle inputs' bound: the angle FMU starts at it, and its states must restore.
        if self.driver.reference_angle.abs() > crate::sim::MAX_CRANK_ANGLE {
            return Err(MechanismError::InvalidValue {
                field: "driver.reference_angle".into(),
                value: self.driver.reference_angle,
                reason: "its magnitude must be at most 1e7 rad, the crank angle's bound",
            });
        }
        if self.joints[self.joint_index(pivot).expect("checked")]
            .ground
            .is_none()
        {
            return Err(MechanismError::Invalid {
                field: "driver.link".into(),
                reason: format!(
                    "the crank '{}' must turn about a ground pivot, but its first joint '{pivot}' is not grounded",
                    self.driver.link
                ),
            });
        }
        // A link crank places its second joint; every other moving joint needs its guess.
        let driven_end = self
            .link_index(&self.driver.link)
            .map(|l| self.links[l].joints[1].as_str());
        for j in &self.joints {
            if j.ground.is_none() && j.guess.is_none() && Some(j.name.as_str()) != driven_end {
                return Err(MechanismError::Invalid {
                    field: format!("joints[{}]", j.name),
                    reason: "a moving joint needs a 'guess' position to select the assembly branch"
                        .into(),
                });
            }
        }
        if let Some(g) = &self.ground_link {
            for (k, name) in g.joints.iter().enumerate() {
                joint_known(format!("ground_link.joints[{k}]"), name)?;
                let j = &self.joints[self.joint_index(name).expect("checked")];
                if j.ground.is_none() {
                    return Err(MechanismError::Invalid {
                        field: format!("ground_link.joints[{k}]"),
                        reason: format!("joint '{name}' is not a ground pivot"),
                    });
                }
            }
            let length = self.ground_length().expect("checked");
            positive("ground_link.length", length)?;
        }
        for i in &self.inertias {
            joint_known(format!("inertias[{}].joint", i.name), &i.joint)?;
            let body = self.body_index(&i.link);
            if body.is_none() && self.beam_index(&i.link).is_none() {
                return Err(MechanismError::UnknownName {
                    field: format!("inertias[{}].link", i.name),
                    name: i.link.clone(),
                });
            }
            let on = |beam: usize| {
                let b = self.beam(beam);
                b.name == i.link || Some(b.body) == body
            };
            if !self.beam_ends_at(&i.joint).any(|(beam, _)| on(beam)) {
                return Err(MechanismError::Invalid {
                    field: format!("inertias[{}]", i.name),
                    reason: format!("link '{}' has no joint '{}'", i.link, i.joint),
                });
            }
            non_negative(format!("inertias[{}].inertia", i.name), i.inertia)?;
            non_negative(format!("inertias[{}].mass", i.name), i.mass)?;
        }
        self.validate_sliders()?;
        self.validate_loads()?;
        finite("gravity[0]", self.gravity[0])?;
        finite("gravity[1]", self.gravity[1])?;
        for p in &self.probes {
            if self.beam_index(&p.link).is_none() {
                return Err(MechanismError::UnknownName {
                    field: format!("probes[{}].link", p.name),
                    name: p.link.clone(),
                });
            }
            if !(p.position.is_finite() && (0.0..=1.0).contains(&p.position)) {
                return Err(MechanismError::InvalidValue {
                    field: format!("probes[{}].position", p.name),
                    value: p.position,
                    reason: "must be a fraction of the link length between 0 and 1",
                });
            }
        }
        non_negative("damping.alpha", self.damping.alpha)?;
        non_negative("damping.beta", self.damping.beta)?;
        // The mobility, as the kinematics counts it (other kinematic failures, an assembly
        // that does not close, are reported where the kinematics is built).
        if let Err(e @ KinematicsError::WrongMobility { .. }) = Kinematics::new(self.linkage()) {
            return Err(MechanismError::Invalid {
                field: "links".into(),
                reason: e.to_string(),
            });
        }
        Ok(())
    }

    /// Checks the welded bodies: at least one beam and two joints each, finite and distinct
    /// points each on a beam, beams between two known points of nonzero length with a known
    /// section and material and 1 to 512 elements, all beams of a body connected.
    fn validate_bodies(&self) -> Result<(), MechanismError> {
        for body in &self.bodies {
            let field = |f: &str| format!("bodies[{}].{f}", body.name);
            unique(
                &field("points"),
                body.points.iter().map(|p| p.name.as_str()),
            )?;
            unique(&field("beams"), body.beams.iter().map(|b| b.name.as_str()))?;
            if body.beams.is_empty() {
                return Err(MechanismError::Invalid {
                    field: field("beams"),
                    reason: "a body needs at least one beam".into(),
                });
            }
            for p in &body.points {
                finite(
                    format!("bodies[{}].points[{}].local[0]", body.name, p.name),
                    p.local[0],
                )?;
                finite(
                    format!("bodies[{}].points[{}].local[1]", body.name, p.name),
                    p.local[1],
                )?;
            }
            for (k, p) in body.points.iter().enumerate() {
                if let Some(q) = body.points[..k]
                    .iter()
                    .find(|q| q.local[0] == p.local[0] && q.local[1] == p.local[1])
                {
                    return Err(MechanismError::Invalid {
                        field: format!("bodies[{}].points[{}].local", body.name, p.name),
                        reason: format!("it is the position of point '{}' too", q.name),
                    });
                }
            }
            let joints = body
                .points
                .iter()
                .filter(|p| self.joint_index(&p.name).is_some())
                .count();
            if joints < 2 {
                return Err(MechanismError::InvalidValue {
                    field: field("points"),
                    value: joints as f64,
                    reason: "a body needs at least two points that are joints of the mechanism",
                });
            }
            for b in &body.beams {
                let beam_field = |f: &str| format!("bodies[{}].beams[{}].{f}", body.name, b.name);
                for (k, point) in b.points.iter().enumerate() {
                    if !body.points.iter().any(|p| &p.name == point) {
                        return Err(MechanismError::UnknownName {
                            field: beam_field(&format!("points[{k}]")),
                            name: point.clone(),
                        });
                    }
                }
                if b.points[0] == b.points[1] {
                    return Err(MechanismError::Invalid {
                        field: beam_field("points"),
                        reason: format!("both ends are point '{}'", b.points[0]),
                    });
                }
                if !self.sections.iter().any(|s| s.name == b.section) {
                    return Err(MechanismError::UnknownName {
                        field: beam_field("section"),
                        name: b.section.clone(),
                    });
                }
                if !self.materials.iter().any(|m| m.name == b.material) {
                    return Err(MechanismError::UnknownName {
                        field: beam_field("material"),
                        name: b.material.clone(),
                    });
                }
                if b.elements == 0 || b.elements > MAX_ELEMENTS_PER_LINK {
                    return Err(MechanismError::InvalidValue {
                        field: beam_field("elements"),
                        value: b.elements as f64,
                        reason: "must be between 1 and 512",
                    });
                }
            }
            for p in &body.points {
                if !body.beams.iter().any(|b| b.points.contains(&p.name)) {
                    return Err(MechanismError::Invalid {
                        field: format!("bodies[{}].points[{}]", body.name, p.name),
                        reason: "the point is the end of none of the body's beams".into(),
                    });
                }
            }
            // Connected: grow the set of points reached from the first beam's.
            let mut reached = vec![body.beams[0].points[0].as_str()];
            loop {
                let before = reached.len();
                for b in &body.beams {
                    let [p, q] = [b.points[0].as_str(), b.points[1].as_str()];
                    if reached.contains(&p) != reached.contains(&q) {
                        reached.push(if reached.contains(&p) { q } else { p });
                    }
                }
                if reached.len() == before {
                    break;
                }
            }
            if let Some(p) = body
                .points
                .iter()
                .find(|p| !reached.contains(&p.name.as_str()))
            {
                return Err(MechanismError::Invalid {
                    field: format!("bodies[{}].points[{}]", body.name, p.name),
                    reason: "no chain of the body's beams reaches it from the first beam: describe separate bodies".into(),
                });
            }
        }
        Ok(())
    }

    /// Checks the sliders: a moving joint each, at most one slider per joint, a finite point,
    /// a guide direction of nonzero length, a mass zero or greater.
    fn validate_sliders(&self) -> Result<(), MechanismError> {
        for (k, s) in self.sliders.iter().enumerate() {
            let field = |f: &str| format!("sliders[{}].{f}", s.name);
            let Some(joint) = self.joint_index(&s.joint) else {
                return Err(MechanismError::UnknownName {
                    field: field("joint"),
                    name: s.joint.clone(),
                });
            };
            if self.joints[joint].ground.is_some() {
                return Err(MechanismError::Invalid {
                    field: field("joint"),
                    reason: format!(
                        "joint '{}' is a ground pivot; a slider needs a moving joint",
                        s.joint
                    ),
                });
            }
            if self.sliders[..k].iter().any(|o| o.joint == s.joint) {
                return Err(MechanismError::Invalid {
                    field: field("joint"),
                    reason: format!("joint '{}' already slides on another guide", s.joint),
                });
            }
            finite(field("point[0]"), s.point[0])?;
            finite(field("point[1]"), s.point[1])?;
            finite(field("direction[0]"), s.direction[0])?;
            finite(field("direction[1]"), s.direction[1])?;
            let length = s.direction[0].hypot(s.direction[1]);
            if length == 0.0 {
                return Err(MechanismError::InvalidValue {
                    field: field("direction"),
                    value: length,
                    reason: "the guide direction must have a length greater than zero",
                });
            }
            non_negative(field("mass"), s.mass)?;
        }
        Ok(())
    }

    /// Checks the loads: a known joint or link, the link at the joint, a position on the
    /// link, finite values, a table of increasing angles within one revolution and columns of
    /// its length.
    fn validate_loads(&self) -> Result<(), MechanismError> {
        for load in &self.loads {
            let field = |f: &str| format!("loads[{}].{f}", load.name);
            let link = match &load.link {
                Some(name) => {
                    Some(
                        self.beam_index(name)
                            .ok_or_else(|| MechanismError::UnknownName {
                                field: field("link"),
                                name: name.clone(),
                            })?,
                    )
                }
                None => None,
            };
            match (&load.joint, link, load.position) {
                (Some(joint), _, None) => {
                    if self.joint_index(joint).is_none() {
                        return Err(MechanismError::UnknownName {
                            field: field("joint"),
                            name: joint.clone(),
                        });
                    }
                    if let Some(l) = link
                        && !self.beam(l).ends.contains(&joint.as_str())
                    {
                        return Err(MechanismError::Invalid {
                            field: field("link"),
                            reason: format!("link '{}' has no joint '{joint}'", self.beam(l).name),
                        });
                    }
                }
                (None, Some(_), Some(position)) => {
                    if !(position.is_finite() && (0.0..=1.0).contains(&position)) {
                        return Err(MechanismError::InvalidValue {
                            field: field("position"),
                            value: position,
                            reason: "must be a fraction of the link length between 0 and 1",
                        });
                    }
                }
                _ => {
                    return Err(MechanismError::Invalid {
                        field: format!("loads[{}]", load.name),
                        reason: "a load acts at a 'joint' (optionally on a 'link' there) or at a 'position' on a 'link'".into(),
                    });
                }
            }
            finite(field("force[0]"), load.force[0])?;
            finite(field("force[1]"), load.force[1])?;
            finite(field("moment"), load.moment)?;
            if let Some(table) = &load.table {
                let angles = &table.crank_angle_deg;
                if angles.is_empty() {
                    return Err(MechanismError::Invalid {
                        field: field("table.crank_angle_deg"),
                        reason: "the table needs at least one crank angle".into(),
                    });
                }
                for (k, &a) in angles.iter().enumerate() {
                    finite(
                        format!("loads[{}].table.crank_angle_deg[{k}]", load.name),
                        a,
                    )?;
                    if k > 0 && a <= angles[k - 1] {
                        return Err(MechanismError::InvalidValue {
                            field: format!("loads[{}].table.crank_angle_deg[{k}]", load.name),
                            value: a,
                            reason: "the crank angles must increase strictly",
                        });
                    }
                }
                let span = angles[angles.len() - 1] - angles[0];
                if span >= 360.0 {
                    return Err(MechanismError::InvalidValue {
                        field: field("table.crank_angle_deg"),
                        value: span,
                        reason: "the table's angles must span less than one revolution (360 deg)",
                    });
                }
                for (name, column) in [
                    ("force_x", &table.force_x),
                    ("force_y", &table.force_y),
                    ("moment", &table.moment),
                ] {
                    if !column.is_empty() && column.len() != angles.len() {
                        return Err(MechanismError::InvalidValue {
                            field: field(&format!("table.{name}")),
                            value: column.len() as f64,
                            reason: "a column needs one value per crank angle (or none)",
                        });
                    }
                    for (k, &v) in column.iter().enumerate() {
                        finite(format!("loads[{}].table.{name}[{k}]", load.name), v)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Where load `load` acts: (beam index, position as a fraction of its length [-]).
    pub fn load_place(&self, load: usize) -> (usize, f64) {
        let load = &self.loads[load];
        match &load.joint {
            Some(joint) => {
                let beam = match &load.link {
                    Some(name) => self.beam_index(name).expect("validated"),
                    None => {
                        self.beam_ends_at(joint)
                            .next()
                            .expect("validated: every joint is on a beam")
                            .0
                    }
                };
                let end = self
                    .beam(beam)
                    .ends
                    .iter()
                    .position(|j| *j == joint)
                    .expect("validated");
                (beam, end as f64)
            }
            None => (
                self.beam_index(load.link.as_ref().expect("validated"))
                    .expect("validated"),
                load.position.expect("validated"),
            ),
        }
    }

    /// The unit guide direction of slider `slider` [-].
    pub fn slider_direction(&self, slider: usize) -> [f64; 2] {
        let d = self.sliders[slider].direction;
        let length = d[0].hypot(d[1]);
        [d[0] / length, d[1] / length]
    }

    /// The rigid linkage for [`crate::kinematics`].
    pub fn linkage(&self) -> Linkage {
        let driver = self.driver_index();
        Linkage {
            joints: self
                .joints
                .iter()
                .map(|j| JointSpec {
                    name: j.name.clone(),
                    ground: j.ground,
                    guess: j.guess.or(j.ground).unwrap_or([0.0, 0.0]),
                })
                .collect(),
            links: (0..self.links.len())
                .map(|i| LinkSpec {
                    name: self.links[i].name.clone(),
                    joints: self.link_joints(i),
                    length: self.links[i].length,
                })
                .collect(),
            bodies: self
                .bodies
                .iter()
                .map(|b| BodySpec {
                    name: b.name.clone(),
                    joints: b
                        .points
                        .iter()
                        .filter_map(|p| {
                            self.joint_index(&p.name).map(|joint| BodyJoint {
                                joint,
                                local: p.local,
                            })
                        })
                        .collect(),
                })
                .collect(),
            sliders: self
                .sliders
                .iter()
                .map(|s| SliderSpec {
                    name: s.name.clone(),
                    joint: self.joint_index(&s.joint).expect("validated"),
                    point: s.point,
                    direction: s.direction,
                })
                .collect(),
            driver,
            reference_crank_angle: self.driver.reference_angle,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn benchmark_json() -> serde_json::Value {
        serde_json::from_str(FOUR_BAR_JSON).unwrap()
    }

    fn with(edit: impl FnOnce(&mut serde_json::Value)) -> Result<Mechanism, MechanismError> {
        let mut v = benchmark_json();
        edit(&mut v);
        Mechanism::from_json(&v.to_string())
    }

    #[test]
    fn benchmark_has_the_seed_data() {
        let m = Mechanism::four_bar_benchmark();
        let lengths: Vec<f64> = m.links.iter().map(|l| l.length).collect();
        assert_eq!(lengths, vec![0.3048, 0.9144, 0.762]);
        assert_eq!(m.ground_length(), Some(0.9144));
        let s = m.link_section(0);
        assert!((s.area - 0.0254 * 0.0254).abs() < 1e-15);
        assert!((s.second_moment - 0.0254f64.powi(4) / 12.0).abs() < 1e-20);
        assert_eq!(m.link_material(2).youngs_modulus, 7.03e10);
        assert_eq!(m.inertias[0].inertia, 8.065e-2);
        assert_eq!(m.driver_index(), 0);
        assert_eq!(m.link_joints(2), [3, 2]);
    }

    #[test]
    fn the_benchmark_is_the_seed_mesh_and_the_default_mesh_refines_every_beam() {
        let seed = Mechanism::four_bar_benchmark();
        assert!(seed.links.iter().all(|l| l.elements == 1));
        let fine = seed.clone().with_default_mesh();
        assert!(
            fine.links
                .iter()
                .all(|l| l.elements == DEFAULT_ELEMENTS_PER_LINK)
        );
        assert!(fine.same_but_mesh(&seed) && fine != seed);
        let mut longer = fine.clone();
        longer.links[1].length *= 2.0;
        assert!(!longer.same_but_mesh(&seed));
        let body = with_body(|_| {}).unwrap().with_default_mesh();
        assert!(
            body.bodies[0]
                .beams
                .iter()
                .all(|b| b.elements == DEFAULT_ELEMENTS_PER_LINK)
        );
    }

    #[test]
    fn round_trips_through_json() {
        let m = Mechanism::four_bar_benchmark();
        assert_eq!(Mechanism::from_json(&m.to_json()).unwrap(), m);
    }

    #[test]
    fn rejects_bad_values_naming_field_and_value() {
        let e = with(|v| v["links"][1]["length"] = (-0.5).into()).unwrap_err();
        assert_eq!(
            e,
            MechanismError::InvalidValue {
                field: "links[coupler].length".into(),
                value: -0.5,
                reason: "must be a finite number greater than zero"
            }
        );
        let e = with(|v| v["sections"][0]["width"] = 0.0.into()).unwrap_err();
        assert!(e.to_string().contains("sections[square].width = 0"), "{e}");
        let e = with(|v| v["materials"][0]["density"] = (-1.0).into()).unwrap_err();
        assert!(e.to_string().contains("density = -1"), "{e}");
        let e = with(|v| v["links"][0]["elements"] = 0.into()).unwrap_err();
        assert!(e.to_string().contains("links[crank].elements = 0"), "{e}");
        let e = with(|v| v["probes"][0]["position"] = 1.5.into()).unwrap_err();
        assert!(e.to_string().contains("position = 1.5"), "{e}");
        let e = with(|v| v["damping"]["beta"] = (-1e-4).into()).unwrap_err();
        assert!(e.to_string().contains("damping.beta"), "{e}");
        // Beyond the crank angle's bound the angle FMU's own states would not restore.
        let e = with(|v| v["driver"]["reference_angle"] = 2e7.into()).unwrap_err();
        assert!(e.to_string().contains("driver.reference_angle = 2"), "{e}");
        assert!(with(|v| v["driver"]["reference_angle"] = 1e7.into()).is_ok());
    }

    #[test]
    fn rejects_broken_topology() {
        let e = with(|v| v["links"][2]["joints"][1] = "X".into()).unwrap_err();
        assert_eq!(
            e,
            MechanismError::UnknownName {
                field: "links[rocker].joints[1]".into(),
                name: "X".into()
            }
        );
        // A joint no link uses.
        let e = with(|v| {
            v["joints"]
                .as_array_mut()
                .unwrap()
                .push(serde_json::json!({"name": "E", "guess": [0.0, 1.0]}))
        })
        .unwrap_err();
        assert!(e.to_string().contains("joints[E]"), "{e}");
        // Crank about a moving joint.
        let e = with(|v| v["links"][0]["joints"] = serde_json::json!(["B", "A"])).unwrap_err();
        assert!(e.to_string().contains("ground pivot"), "{e}");
        let e = with(|v| v["driver"]["link"] = "nope".into()).unwrap_err();
        assert!(e.to_string().contains("driver.link"), "{e}");
        let e = with(|v| v["inertias"][0]["link"] = "coupler".into()).unwrap_err();
        assert!(e.to_string().contains("has no joint 'D'"), "{e}");
        let e = with(|v| v["links"][1]["joints"] = serde_json::json!(["B", "B"])).unwrap_err();
        assert!(e.to_string().contains("both ends"), "{e}");
        let e = with(|v| v["links"][1]["name"] = "crank".into()).unwrap_err();
        assert!(matches!(e, MechanismError::DuplicateName { .. }), "{e}");
        let e = with(|v| v["links"][1]["colour"] = "red".into()).unwrap_err();
        assert!(matches!(e, MechanismError::Json(_)), "{e}");
    }

    #[test]
    fn circle_and_tube_sections_with_cowper_shear_factors() {
        let circle = Section {
            name: "c".into(),
            shape: SectionShape::Circle { diameter: 0.006 },
            shear_correction: None,
        };
        let p = circle.properties(0.3);
        assert!((p.area - std::f64::consts::PI * 9e-6).abs() < 1e-20);
        assert!((p.second_moment - std::f64::consts::PI * 0.006f64.powi(4) / 64.0).abs() < 1e-25);
        assert_eq!(p.outer_fibre, 0.003);
        // Cowper: 6 (1.3) / 8.8 for the solid circle at nu = 0.3.
        assert!((p.shear_correction - 7.8 / 8.8).abs() < 1e-15);
        let overridden = Section {
            shear_correction: Some(0.9),
            ..circle
        };
        assert_eq!(overridden.properties(0.3).shear_correction, 0.9);
        let tube = |inner: f64| Section {
            name: "t".into(),
            shape: SectionShape::Tube {
                outer_diameter: 0.04,
                inner_diameter: inner,
            },
            shear_correction: None,
        };
        // m = 0: the circle; a thin wall (m -> 1): 2 (1 + nu) / (4 + 3 nu), Cowper's thin tube.
        assert!((tube(0.0).properties(0.3).shear_correction - 7.8 / 8.8).abs() < 1e-15);
        let thin = tube(0.04 * (1.0 - 1e-6)).properties(0.3).shear_correction;
        assert!((thin - 2.6 / 4.9).abs() < 1e-6, "{thin}");
        let p = tube(0.03).properties(0.3);
        assert!(
            (p.area - std::f64::consts::PI * (0.04f64.powi(2) - 0.03f64.powi(2)) / 4.0).abs()
                < 1e-18
        );
        // The description: a tube whose inner diameter is not smaller is refused, naming it.
        let e = with(|v| {
            v["sections"][0] = serde_json::json!({"name": "square", "shape": "tube",
                "outer_diameter": 0.03, "inner_diameter": 0.03});
        })
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("sections[square].inner_diameter = 0.03"),
            "{e}"
        );
        let e = with(|v| {
            v["sections"][0] = serde_json::json!({"name": "square", "shape": "general",
                "area": 1e-4, "second_moment": 1e-9, "outer_fibre": 0.01});
        })
        .unwrap_err();
        assert!(
            e.to_string().contains("sections[square].shear_correction"),
            "{e}"
        );
        let e = with(|v| v["sections"][0]["shear_correction"] = (-1.0).into()).unwrap_err();
        assert!(
            e.to_string()
                .contains("sections[square].shear_correction = -1"),
            "{e}"
        );
        // The rectangle keeps 5/6 unless overridden.
        let m = with(|v| v["sections"][0]["shear_correction"] = 0.85.into()).unwrap();
        assert_eq!(m.link_section(0).shear_correction, 0.85);
        assert_eq!(
            Mechanism::four_bar_benchmark()
                .link_section(0)
                .shear_correction,
            5.0 / 6.0
        );
    }

    #[test]
    fn rejects_bad_sliders_naming_field_and_value() {
        let slider = |joint: &'static str, direction: [f64; 2], mass: f64| {
            move |v: &mut serde_json::Value| {
                v["sliders"] = serde_json::json!([{
                    "name": "block", "joint": joint, "point": [0.0, 0.0],
                    "direction": direction, "mass": mass
                }]);
            }
        };
        let e = with(slider("C", [0.0, 0.0], 1.0)).unwrap_err();
        assert_eq!(
            e,
            MechanismError::InvalidValue {
                field: "sliders[block].direction".into(),
                value: 0.0,
                reason: "the guide direction must have a length greater than zero"
            }
        );
        let e = with(slider("D", [1.0, 0.0], 1.0)).unwrap_err();
        assert!(e.to_string().contains("sliders[block].joint"), "{e}");
        assert!(e.to_string().contains("ground pivot"), "{e}");
        let e = with(slider("X", [1.0, 0.0], 1.0)).unwrap_err();
        assert!(e.to_string().contains("sliders[block].joint"), "{e}");
        let e = with(slider("C", [1.0, 0.0], -1.0)).unwrap_err();
        assert!(e.to_string().contains("sliders[block].mass = -1"), "{e}");
    }

    #[test]
    fn rejects_a_mobility_other_than_one() {
        // A brace B-D locks the four-bar (mobility 0).
        let e = with(|v| {
            v["links"].as_array_mut().unwrap().push(serde_json::json!({
                "name": "brace", "joints": ["B", "D"], "length": 0.6096,
                "section": "square", "material": "aluminium"
            }))
        })
        .unwrap_err();
        assert!(e.to_string().contains("links:"), "{e}");
        assert!(e.to_string().contains("mobility 0"), "{e}");
        // A slider on C over-constrains it too.
        let e = with(|v| {
            v["sliders"] = serde_json::json!([{
                "name": "block", "joint": "C", "point": [0.0, 0.7], "direction": [1.0, 0.0]
            }]);
        })
        .unwrap_err();
        assert!(e.to_string().contains("mobility 0"), "{e}");
    }

    /// The benchmark with its rocker D -> C as a welded body edited by `edit`.
    fn with_body(edit: impl FnOnce(&mut serde_json::Value)) -> Result<Mechanism, MechanismError> {
        with(|v| {
            v["links"].as_array_mut().unwrap().remove(2);
            v["bodies"] = serde_json::json!([{
                "name": "rocker",
                "points": [
                    {"name": "D", "local": [0.0, 0.0]},
                    {"name": "mid", "local": [0.381, 0.0]},
                    {"name": "C", "local": [0.762, 0.0]}
                ],
                "beams": [
                    {"name": "lower", "points": ["D", "mid"], "section": "square",
                     "material": "aluminium"},
                    {"name": "upper", "points": ["mid", "C"], "section": "square",
                     "material": "aluminium", "elements": 2}
                ]
            }]);
            v["probes"][0]["link"] = "upper".into();
            edit(v);
        })
    }

    #[test]
    fn welded_bodies_are_read_and_numbered_after_the_links() {
        let m = with_body(|_| {}).unwrap();
        assert_eq!(m.beam_count(), 4);
        let upper = m.beam(3);
        assert_eq!(
            (upper.name, upper.body, upper.ends),
            ("upper", 2, ["mid", "C"])
        );
        assert!((upper.length - 0.381).abs() < 1e-15);
        assert_eq!(upper.elements, 2);
        assert_eq!(m.beam_index("lower"), Some(2));
        assert_eq!(m.body_index("rocker"), Some(2));
        // The flywheel names the body: it sits on the first of its beams at D.
        assert_eq!(m.inertia_place(0), (2, 0));
        let linkage = m.linkage();
        assert_eq!(linkage.bodies.len(), 1);
        assert_eq!(linkage.bodies[0].joints.len(), 2);
        assert_eq!(Mechanism::from_json(&m.to_json()).unwrap(), m);
        let mut m = m;
        m.set_elements_per_link(3);
        assert_eq!(m.bodies[0].beams[1].elements, 3);
    }

    #[test]
    fn rejects_bad_bodies_naming_field_and_value() {
        let e = with_body(|v| v["bodies"][0]["beams"][1]["points"][1] = "X".into()).unwrap_err();
        assert_eq!(
            e,
            MechanismError::UnknownName {
                field: "bodies[rocker].beams[upper].points[1]".into(),
                name: "X".into()
            }
        );
        let e = with_body(|v| v["bodies"][0]["points"][1]["local"] = serde_json::json!([0.0, 0.0]))
            .unwrap_err();
        assert!(
            e.to_string().contains("bodies[rocker].points[mid].local"),
            "{e}"
        );
        // A body with one joint.
        let e = with_body(|v| {
            v["bodies"][0]["points"][2]["name"] = "tip".into();
            v["bodies"][0]["beams"][1]["points"][1] = "tip".into();
        })
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("at least two points that are joints"),
            "{e}"
        );
        // Two separate pieces.
        let e = with_body(|v| {
            v["bodies"][0]["points"]
                .as_array_mut()
                .unwrap()
                .push(serde_json::json!({"name": "far", "local": [1.0, 1.0]}));
            v["bodies"][0]["beams"][1]["points"][0] = "far".into();
        })
        .unwrap_err();
        assert!(
            e.to_string().contains("no chain of the body's beams"),
            "{e}"
        );
        let e = with_body(|v| {
            v["bodies"][0]["points"]
                .as_array_mut()
                .unwrap()
                .push(serde_json::json!({"name": "lonely", "local": [1.0, 1.0]}));
        })
        .unwrap_err();
        assert!(e.to_string().contains("points[lonely]"), "{e}");
        let e = with_body(|v| v["bodies"][0]["beams"][0]["name"] = "crank".into()).unwrap_err();
        assert!(matches!(e, MechanismError::DuplicateName { .. }), "{e}");
        let e = with_body(|v| v["bodies"][0]["beams"][0]["elements"] = 0.into()).unwrap_err();
        assert!(
            e.to_string()
                .contains("bodies[rocker].beams[lower].elements = 0"),
            "{e}"
        );
        let e = with_body(|v| v["bodies"][0]["beams"][0]["section"] = "round".into()).unwrap_err();
        assert!(e.to_string().contains("beams[lower].section"), "{e}");
        // The body crank must turn about a ground pivot: the rocker body's first joint is D.
        let m = with_body(|v| {
            v["bodies"][0]["points"].as_array_mut().unwrap().swap(0, 2);
            v["driver"]["link"] = "rocker".into();
        });
        assert!(m.is_err_and(|e| e.to_string().contains("ground pivot")));
        // Driven so, the crank's second joint B is no longer placed by the driver.
        let e = with_body(|v| v["driver"]["link"] = "rocker".into()).unwrap_err();
        assert!(e.to_string().contains("joints[B]"), "{e}");
        let m = with_body(|v| {
            v["driver"]["link"] = "rocker".into();
            v["joints"][1]["guess"] = serde_json::json!([0.3048, 0.0]);
        })
        .unwrap();
        assert_eq!((m.driver_index(), m.driver_pivot()), (2, Some("D")));
        assert_eq!(m.driver_pivot_place(), (2, 0));
        let e = with_body(|v| v["inertias"][0]["link"] = "upper".into()).unwrap_err();
        assert!(e.to_string().contains("has no joint 'D'"), "{e}");
        assert!(with_body(|v| v["inertias"][0]["link"] = "lower".into()).is_ok());
    }

    #[test]
    fn ground_length_moves_the_second_pivot_and_scales_guesses() {
        let mut m = Mechanism::four_bar_benchmark();
        m.set_ground_length(1.2).unwrap();
        assert_eq!(m.joints[3].ground, Some([1.2, 0.0]));
        assert!((m.ground_length().unwrap() - 1.2).abs() < 1e-15);
        let g = m.joints[2].guess.unwrap();
        assert!((g[0] - 0.70 * 1.2 / 0.9144).abs() < 1e-12);
        assert!(m.set_ground_length(0.0).is_err());
        // A length whose square underflows is refused (the mechanism would not validate: an
        // FMU state with it could not be restored), and the pivots stay where they were.
        let before = m.ground_length();
        for tiny in [1e-200, 5e-324] {
            let error = m.set_ground_length(tiny).unwrap_err().to_string();
            assert!(error.starts_with(&format!("ground_link.length = {tiny:e} is invalid")));
            assert_eq!(m.ground_length(), before);
        }
        m.set_ground_length(1e-150).unwrap();
        m.validate().unwrap();
    }

    #[test]
    fn linkage_matches_description() {
        let m = Mechanism::four_bar_benchmark();
        let l = m.linkage();
        assert_eq!(l.links.len(), 3);
        assert_eq!(l.links[2].joints, [3, 2]);
        assert_eq!(l.joints[0].ground, Some([0.0, 0.0]));
        assert_eq!(l.driver, 0);
    }
}
