//! The mesh of an elastic mechanism as plain data: rigid bodies, the beams on them, the
//! dof-sharing rules of the joints, prescribed rotations, lumped inertias and probes.
//!
//! # Bodies and beams
//!
//! A body is a rigid frame whose motion (origin, angle and their rates, a
//! [`crate::motion::LinkMotion`] per body) the rigid kinematics gives. A beam lies on one
//! body, straight from its `start` point along its unit `direction`, both in the body frame;
//! it is meshed with `elements` 3-node elements, so it has nodes 0 (start) to 2 `elements`
//! (end), the odd ones at element midpoints. The rigid motion of a node is that of its body
//! point; its elastic dofs (u, v, psi) are global.
//!
//! # Joints: dof-sharing rules
//!
//! Every joint makes the beam nodes it lists share their translations (u, v). Its kind adds:
//!
//! - [`JointKind::Revolute`]: nothing more; each beam keeps its own rotation psi.
//! - [`JointKind::Weld`]: the nodes share the rotation psi too.
//! - [`JointKind::GroundPivot`]: the shared translations are fixed (u = v = 0).
//! - [`JointKind::GroundGuide`]: the translation across the guide's fixed direction is fixed,
//!   along it free. The node's translations are numbered in a basis turned to the guide
//!   (first along, second across), so a guide may point anywhere.
//!
//! Rules that name a common node merge (a welded corner where a third beam is pinned is a
//! weld of the two corner nodes plus a revolute joint of one of them and the pinned beam's
//! node). A node class with a pivot, or guides in two directions, has both translations fixed.
//! A [`PrescribedRotation`] fixes the elastic rotation psi = 0 of a node (a driven crank's
//! pivot; with a ground pivot it clamps the node); its reaction, the generalized force the
//! drive applies, is [`crate::fem::ElasticLinkage::reaction`].
//!
//! # Loads
//!
//! Gravity loads every beam (consistently) and lumped mass; a [`PointLoad`] adds a force and
//! a moment at a beam point, N_i(r) (F, M) at the three nodes of its element.
//!
//! The dofs are numbered from the mesh alone: translations first in the order the joints name
//! their nodes, then beam by beam and node by node each node's translations (if new) and
//! rotation (if new); free dofs are then renumbered by reverse Cuthill-McKee and the
//! constrained ones follow in that order. A shared translation moves rigidly with the first
//! node that gave it its number.
//!
//! [`Mesh::from_mechanism`] (module `from_mechanism`) turns a mechanism description into a
//! mesh; it is the only place of the finite-element layer that reads the description.

pub(crate) mod from_mechanism;
#[cfg(test)]
mod tests;

pub use from_mechanism::DRIVEN_ROTATION;

use super::element::BeamProperties;

/// A rigid frame whose motion comes from the kinematics.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    pub name: String,
}

/// A straight beam on a body.
#[derive(Debug, Clone, PartialEq)]
pub struct Beam {
    pub name: String,
    /// Index of the body it lies on.
    pub body: usize,
    /// Start point (node 0) in the body frame \[m\].
    pub start: [f64; 2],
    /// Direction from the start to the end in the body frame, unit length [-].
    pub direction: [f64; 2],
    /// Length \[m\].
    pub length: f64,
    /// Number of 3-node elements [-].
    pub elements: usize,
    /// Section and material properties per unit length.
    pub properties: BeamProperties,
    /// Distance from the centroid to the outer fibre c, for stresses \[m\].
    pub outer_fibre: f64,
    /// Young's modulus E, for stresses \[Pa\].
    pub youngs_modulus: f64,
}

impl Beam {
    /// Number of nodes, 2 `elements` + 1 [-].
    pub fn node_count(&self) -> usize {
        2 * self.elements + 1
    }
}

/// A node of a beam: `node` counts from 0 at the beam's start to 2 `elements` at its end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct NodeRef {
    pub beam: usize,
    pub node: usize,
}

/// What a joint adds to the sharing of the translations of its nodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// A pin: each beam keeps its rotation.
    Revolute,
    /// A rigid connection: the rotation is shared too.
    Weld,
    /// A pin to the ground: the translations are fixed.
    GroundPivot,
    /// A slider on a straight guide fixed to the ground: free along `direction` (global
    /// frame, any length but zero [-]), fixed across it.
    GroundGuide { direction: [f64; 2] },
}

/// A dof-sharing rule at a set of beam nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// The nodes that share their translations (at least one).
    pub nodes: Vec<NodeRef>,
}

/// A node whose elastic rotation is held at zero; its reaction is asked for by the handle
/// [`PrescribedDof`].
#[derive(Debug, Clone, PartialEq)]
pub struct PrescribedRotation {
    pub name: String,
    pub node: NodeRef,
}

/// Handle of a prescribed dof: the index of its [`PrescribedRotation`] in [`Mesh::prescribed`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PrescribedDof(pub usize);

/// A rigid inertia lumped at a node: it turns with the node's rotation and moves with its
/// translations.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeInertia {
    pub name: String,
    pub node: NodeRef,
    /// Moment of inertia about the out-of-plane axis J [kg m^2].
    pub inertia: f64,
    /// Mass \[kg\].
    pub mass: f64,
}

/// A force and a moment applied at a point of a beam (at a joint: a beam's end node), fixed
/// in the global frame; distributed to the nodes of the element containing the point with
/// the element's shape functions (the consistent load N^T f).
#[derive(Debug, Clone, PartialEq)]
pub struct PointLoad {
    pub name: String,
    pub beam: usize,
    /// Position along the beam as a fraction of its length, 0 at its start [-].
    pub position: f64,
    /// Force (F_x, F_y) in the global frame \[N\].
    pub force: [f64; 2],
    /// Moment about the out-of-plane axis, counter-clockwise positive [N m].
    pub moment: f64,
}

/// A point on a beam whose outputs are wanted.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    pub name: String,
    pub beam: usize,
    /// Position along the beam as a fraction of its length, 0 at its start [-].
    pub position: f64,
}

/// Rayleigh structural damping C = alpha M + beta K (the beta part objective, see
/// [`crate::fem::assembly`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RayleighDamping {
    /// Mass-proportional coefficient alpha [1/s].
    pub alpha: f64,
    /// Stiffness-proportional coefficient beta \[s\].
    pub beta: f64,
}

/// The mesh of an elastic mechanism.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    pub bodies: Vec<Body>,
    pub beams: Vec<Beam>,
    pub joints: Vec<Joint>,
    pub prescribed: Vec<PrescribedRotation>,
    pub inertias: Vec<NodeInertia>,
    /// External point loads, part of P (their values can change: `set_point_load`).
    pub loads: Vec<PointLoad>,
    pub probes: Vec<Probe>,
    /// Gravitational acceleration, loading every beam and lumped mass [m/s^2].
    pub gravity: [f64; 2],
    pub damping: RayleighDamping,
}

impl Mesh {
    /// Adds a body, returning its index.
    pub fn add_body(&mut self, name: impl Into<String>) -> usize {
        self.bodies.push(Body { name: name.into() });
        self.bodies.len() - 1
    }

    /// Adds a beam, returning its index.
    pub fn add_beam(&mut self, beam: Beam) -> usize {
        self.beams.push(beam);
        self.beams.len() - 1
    }

    /// Adds a joint of kind `kind` at `nodes`.
    pub fn add_joint(&mut self, name: impl Into<String>, kind: JointKind, nodes: &[NodeRef]) {
        self.joints.push(Joint {
            name: name.into(),
            kind,
            nodes: nodes.to_vec(),
        });
    }

    /// Prescribes the elastic rotation of `node` (psi = 0), returning the handle of its
    /// reaction.
    pub fn prescribe_rotation(&mut self, name: impl Into<String>, node: NodeRef) -> PrescribedDof {
        self.prescribed.push(PrescribedRotation {
            name: name.into(),
            node,
        });
        PrescribedDof(self.prescribed.len() - 1)
    }

    /// The start node of beam `beam`.
    pub fn start(&self, beam: usize) -> NodeRef {
        NodeRef { beam, node: 0 }
    }

    /// The end node of beam `beam` (node 2 `elements`).
    pub fn end(&self, beam: usize) -> NodeRef {
        NodeRef {
            beam,
            node: 2 * self.beams[beam].elements,
        }
    }

    /// Index of the named beam.
    pub fn beam_index(&self, name: &str) -> Option<usize> {
        self.beams.iter().position(|b| b.name == name)
    }

    /// Index of the named body.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// The handle of the named prescribed rotation.
    pub fn prescribed_index(&self, name: &str) -> Option<PrescribedDof> {
        self.prescribed
            .iter()
            .position(|p| p.name == name)
            .map(PrescribedDof)
    }
}
