//! Assembly of a mesh's elastic model: the dof numbering, the constant mass matrix, the
//! configuration-dependent stiffness K(theta) = sum T K0 T^T (+ K_G), the load
//! P - M d2(R0), the reactions at prescribed dofs and the derived outputs at probes.
//!
//! Dofs: every node has translations (u, v) in global coordinates (in a basis turned to the
//! guide at a ground guide) and a rotation psi; the joints' rules (see [`crate::fem::mesh`])
//! say which nodes share them and which are constrained. Free dofs are numbered first (in a
//! reverse Cuthill-McKee order that keeps the matrices banded), the constrained ones after
//! them.
//!
//! An element's matrices in its nodes' bases: K = B^T T K0 T^T B, M = B^T M0 B, with T the
//! rotation by the beam's rigid angle and B = diag(R(gamma_i)) the turn of each node's
//! translation basis (the identity but at guide nodes, so ordinary elements share their
//! beam's matrices). Node by node, B^T T = R(phi - gamma_i): a guide node only changes the
//! angle its node block turns by.
//!
//! Level `stiffened`: K_e = B^T T (K0 + K_G(d_ks)) T^T B with the consistent geometric
//! stiffness of [`crate::fem::element::consistent_geometric_stiffness`] at the kineto-static
//! deflection d_ks (K d_ks = P - M d2(R0) at the configuration), strain energy
//! U = 1/2 x^T (K + K_G) x. Since K_G does not annihilate an element's rigid rotation rho
//! (`ElasticLinkage::rotation_mode`), the pulls of an element force f along the rigid-body
//! mode are -r (J x + rho)^T f (r the body's rate per unit generalized speed; J x alone at
//! the linear level, where rho^T K = 0), and the change of the kineto-static section forces
//! with the crank angle adds 1/2 w^T K_G0(d_ks') w per element ([`stiffening_rate`], from the
//! link jerks): with them the driver's work is the change of kinetic plus strain energy plus
//! the dissipation (at a constant crank speed; K_G's dependence on the speed and the crank
//! acceleration has no generalized force).

mod condensed;
mod coupling;
mod dof_map;
mod exact;
mod objective;
mod reactions;
mod stiffening_rate;

use nalgebra::SMatrix;

use super::element::{self, ElementMatrix, ElementVector, ShearIntegration};
use super::mesh::{Mesh, NodeRef, PrescribedDof, RayleighDamping};
use super::skyline::{SkylineError, SkylineMatrix, SkylinePattern};
use super::sparse::SymmetricSparse;
use crate::motion::LinkMotion;
use crate::shown::Shown;
use dof_map::DofMap;
pub use dof_map::NodeDofs;
pub use exact::ExactTotals;

/// Errors of the finite-element model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FemError {
    #[error(
        "the system matrix is not positive definite (pivot {pivot:e} at dof {dof}): the mesh or parameters make the structure singular or unstable"
    )]
    SingularSystem { dof: usize, pivot: f64 },
    #[error("expected motions of {expected} bodies, got {got}")]
    WrongBodyCount { expected: usize, got: usize },
    #[error("mesh {field} = {} is invalid: {reason}", Shown(*value))]
    InvalidMesh {
        field: String,
        value: f64,
        reason: &'static str,
    },
    #[error("eigenvalue problem failed: {0}")]
    Eigen(String),
    #[error(
        "the geometrically exact {what} did not converge: correction {} m after {iterations} Newton iterations (the deformation is too large for the step, or the structure buckles)",
        Shown(*correction)
    )]
    NotConverged {
        what: &'static str,
        iterations: usize,
        correction: f64,
    },
}

impl From<SkylineError> for FemError {
    fn from(e: SkylineError) -> Self {
        match e {
            SkylineError::NotPositiveDefinite { dof, value } => {
                FemError::SingularSystem { dof, pivot: value }
            }
            SkylineError::OutsideProfile { row, col } => FemError::SingularSystem {
                dof: row.max(col),
                pivot: f64::NAN,
            },
        }
    }
}

/// The model level: how the elastic forces depend on the deformation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum ModelLevel {
    /// The seed's KED equation: K(theta) delta, K = T K0 T^T about the rigid configuration.
    #[default]
    Linear,
    /// The linear model plus the consistent geometric stiffness K_G of the kineto-static
    /// axial and shear forces (the second-order expansion of the exact strain energy).
    Stiffened,
    /// Geometrically exact (Reissner) beams at the total configuration R0 + delta, solved by
    /// Newton's method at every step ([`crate::fem::reissner`]).
    Exact,
}

impl ModelLevel {
    /// Every level, in the order of their numbers (0, 1, 2).
    pub const ALL: [ModelLevel; 3] = [ModelLevel::Linear, ModelLevel::Stiffened, ModelLevel::Exact];

    /// The level's name: `linear`, `stiffened` or `exact`.
    pub fn name(self) -> &'static str {
        match self {
            ModelLevel::Linear => "linear",
            ModelLevel::Stiffened => "stiffened",
            ModelLevel::Exact => "exact",
        }
    }

    /// The level's number (0 linear, 1 stiffened, 2 exact).
    pub fn number(self) -> i32 {
        match self {
            ModelLevel::Linear => 0,
            ModelLevel::Stiffened => 1,
            ModelLevel::Exact => 2,
        }
    }

    /// The level of a number (0 linear, 1 stiffened, 2 exact).
    pub fn from_number(number: i64) -> Option<ModelLevel> {
        ModelLevel::ALL
            .into_iter()
            .find(|l| i64::from(l.number()) == number)
    }

    /// The level of a name (`linear`, `stiffened`, `exact`).
    pub fn from_name(name: &str) -> Option<ModelLevel> {
        ModelLevel::ALL.into_iter().find(|l| l.name() == name)
    }
}

impl std::fmt::Display for ModelLevel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Modelling options.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FemOptions {
    /// Integration of the shear term (reduced: locking-free, the default).
    pub shear_integration: ShearIntegration,
    /// The model level.
    pub level: ModelLevel,
}

impl FemOptions {
    /// Whether the geometric stiffness of the kineto-static axial forces is added (level
    /// `stiffened`).
    pub fn geometric_stiffening(&self) -> bool {
        self.level == ModelLevel::Stiffened
    }

    /// Whether the beams are geometrically exact (level `exact`).
    pub fn exact(&self) -> bool {
        self.level == ModelLevel::Exact
    }
}

/// Where the rigid-body motion of a dof comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum RigidSource {
    /// Component `axis` (0: X, 1: Y) of the point at distance `s` \[m\] along body `body`'s x.
    Translation { body: usize, s: f64, axis: usize },
    /// Component along the global unit vector `direction` of the point `point` \[m\] of body
    /// `body` (body frame).
    Point {
        body: usize,
        point: [f64; 2],
        direction: [f64; 2],
    },
    /// Rotation of body `body`.
    Rotation { body: usize },
}

/// Velocity and acceleration of a body point along a global direction, from the body's
/// motion `m` with (cos, sin) `axis` of its angle [m/s, m/s^2]: r = R p,
/// v = v_O + omega e_z x r, a = a_O + alpha e_z x r - omega^2 r.
fn point_rates(m: &LinkMotion, [c, s]: [f64; 2], point: [f64; 2], d: [f64; 2]) -> (f64, f64) {
    let r = [c * point[0] - s * point[1], s * point[0] + c * point[1]];
    let turned = [-r[1], r[0]];
    let (w, al) = (m.angular_velocity, m.angular_acceleration);
    let v = [
        m.origin_velocity[0] + w * turned[0],
        m.origin_velocity[1] + w * turned[1],
    ];
    let a = [
        m.origin_acceleration[0] + al * turned[0] - w * w * r[0],
        m.origin_acceleration[1] + al * turned[1] - w * w * r[1],
    ];
    (d[0] * v[0] + d[1] * v[1], d[0] * a[0] + d[1] * a[1])
}

#[derive(Debug, Clone)]
struct BeamData {
    name: String,
    body: usize,
    elements: usize,
    element_length: f64,
    first_element: usize,
    /// Start point in the body frame \[m\].
    start: [f64; 2],
    /// (cos, sin) of the beam's direction in the body frame; `None` along the body's x.
    turn: Option<[f64; 2]>,
    youngs_modulus: f64,
    outer_fibre: f64,
    properties: element::BeamProperties,
    local_stiffness: ElementMatrix,
    /// The dofs of the beam's start and end nodes.
    ends: [NodeDofs; 2],
}

#[derive(Debug, Clone)]
struct ElementData {
    beam: usize,
    body: usize,
    /// Index of the element's matrices (mass, gravity load, stiffness): the beam's index for
    /// elements in the global basis, one of their own for elements touching a guide node.
    matrix: usize,
    /// All-dof ids in element order (u1, v1, psi1, u2, v2, psi2, u3, v3, psi3).
    dofs: [usize; 9],
    /// (cos, sin) of each node's translation basis, for elements touching a guide node.
    bases: Option<[[f64; 2]; 3]>,
    /// The entries the element adds to the skyline values: (value slot, index of the
    /// element matrix entry in its column-major storage), for the free-dof pairs on or above
    /// the diagonal.
    slots: Vec<(u32, u32)>,
}

#[derive(Debug, Clone)]
struct LumpedInertia {
    rotation: usize,
    translations: [usize; 2],
    /// Gravity in the node's translation basis [m/s^2].
    gravity: [f64; 2],
    inertia: f64,
    mass: f64,
}

/// A point load's share of the element it acts on.
#[derive(Debug, Clone)]
struct PointLoadData {
    element: usize,
    /// Shape functions N_i at the point [-].
    weights: [f64; 3],
    /// The load's nodal forces in the element's dof order and the nodes' bases [N, N m].
    nodal: ElementVector,
    /// The load: force (global) \[N\] and moment [N m].
    value: ([f64; 2], f64),
}

/// Outputs at a point of a beam.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ProbeResult {
    /// Elastic displacement of the point relative to the chord through the beam's deformed
    /// ends, along the beam's local y \[m\].
    pub deflection: f64,
    /// Bending curvature dpsi/dx [1/m].
    pub curvature: f64,
    /// Bending moment EI dpsi/dx [N m].
    pub bending_moment: f64,
    /// Outer-fibre bending stress E c dpsi/dx, > 0 for tension in the fibre on the -y side \[Pa\].
    pub stress: f64,
    /// Axial force EA du/dx, tension positive \[N\].
    pub axial_force: f64,
    /// Transverse shear force kGA gamma, gamma = dv/dx - psi in the beam's local frame \[N\]:
    /// the local-y component of the force that the part of the beam beyond the point (towards
    /// its end) exerts on the part before it; with this sign dM/dx = -V (a cantilever along
    /// +x loaded by +P along local y at its tip has V = P, M = P (L - x)). With reduced shear
    /// integration (the default) gamma is the element's linear field through its values at the
    /// two Gauss points, the one the shear energy sees (the Barlow points, where the quadratic
    /// element's shear strain is accurate); with full integration gamma at the point itself.
    pub shear_force: f64,
    /// Normal stress in the outer fibre on the local -y side, N/A + M c/I = E (du/dx + c dpsi/dx),
    /// tension positive \[Pa\]; with N = 0 it equals `stress`.
    pub stress_minus_y: f64,
    /// Normal stress in the outer fibre on the local +y side, N/A - M c/I = E (du/dx - c dpsi/dx),
    /// tension positive \[Pa\].
    pub stress_plus_y: f64,
    /// The larger magnitude of the two fibre stresses, |N/A| + |M| c/I \[Pa\].
    pub stress_max_abs: f64,
}

/// The element sums of the energy bookkeeping, see [`ElasticLinkage::energy_terms`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyTerms {
    /// Derivative of the strain energy along the rigid-body mode at fixed delta
    /// ([`ElasticLinkage::strain_energy_mode_derivative`]) [J per unit generalized coordinate].
    pub strain_energy_mode_derivative: f64,
    /// Generalized force of the damping along the rigid-body mode
    /// ([`ElasticLinkage::damping_mode_force`]) [N m per unit generalized coordinate].
    pub damping_mode_force: f64,
    /// Power of the external loads \[W\].
    pub gravity_power: f64,
    /// Dissipated power of the damping \[W\].
    pub dissipation: f64,
    /// w^T K delta \[W\].
    pub elastic_power: f64,
}

/// The elastic model of a mesh at its current configuration.
#[derive(Debug, Clone)]
pub struct ElasticLinkage {
    bodies: usize,
    beams: Vec<BeamData>,
    elements: Vec<ElementData>,
    /// Elements with matrices of their own (touching a guide node).
    guided: Vec<usize>,
    inertias: Vec<LumpedInertia>,
    point_loads: Vec<PointLoadData>,
    rigid: Vec<RigidSource>,
    free: usize,
    /// All-dof ids of the prescribed rotations, in the mesh's order.
    prescribed: Vec<usize>,
    /// The dofs of each joint's first node.
    joint_dofs: Vec<NodeDofs>,
    /// What each joint's reaction sums.
    joint_forces: Vec<reactions::JointForces>,
    /// The dofs of every node, by beam and node.
    node_dofs: Vec<Vec<NodeDofs>>,
    gravity: [f64; 2],
    damping: RayleighDamping,
    options: FemOptions,
    /// Element mass matrices by `ElementData::matrix` [kg, kg m, kg m^2].
    masses: Vec<ElementMatrix>,
    /// Consistent gravity loads of one element by `ElementData::matrix` [N, N m].
    gravity_loads: Vec<ElementVector>,
    mass: SkylineMatrix,
    /// The nonzeros of `mass`, for its products.
    mass_entries: SymmetricSparse,
    /// Elements touching each constrained dof (index = all-dof id - free).
    constrained_elements: Vec<Vec<usize>>,
    // Configuration-dependent data.
    body_motion: Vec<LinkMotion>,
    /// (cos, sin) of each body's angle.
    body_axis: Vec<[f64; 2]>,
    /// (cos, sin) of each beam's angle.
    beam_axis: Vec<[f64; 2]>,
    /// Elastic stiffness T K0 T^T by `ElementData::matrix`.
    elastic_stiffness: Vec<ElementMatrix>,
    element_stiffness: Vec<ElementMatrix>,
    /// Whether configurations keep the geometric stiffness (global) of the last one
    /// ([`ElasticLinkage::hold_geometric_stiffness`]).
    geometric_stiffness_held: bool,
    /// Whether `element_stiffness` holds a K_G (a configuration at level stiffened was set).
    geometric_stiffness_known: bool,
    /// The held K_G of each element (global, its dofs' bases).
    held_geometric: Vec<ElementMatrix>,
    rigid_velocity: Vec<f64>,
    rigid_acceleration: Vec<f64>,
    /// P - M d2(R0) on all dofs [N, N m].
    load: Vec<f64>,
    static_matrix: SkylineMatrix,
    static_solution: Vec<f64>,
    /// Whether `static_solution` (K_G's) is without the crank acceleration's share
    /// ([`ElasticLinkage::set_configuration_at_speed`]).
    static_without_acceleration: bool,
    /// Angle rate of the kineto-static solution d(d_ks)/dtheta (free dofs) [m/rad, rad/rad]
    /// ([`ElasticLinkage::set_geometric_stiffness_rate`]).
    static_solution_rate: Vec<f64>,
    /// Angle rate of each element's kineto-static local displacement [m/rad, rad/rad].
    geometric_rate: Vec<ElementVector>,
    /// Section forces of each element's `geometric_rate` (the quadratic forms' coefficients).
    geometric_rate_forces: Vec<element::GeometricForces>,
    /// Whether `geometric_rate` belongs to the current configuration.
    geometric_rate_set: bool,
    /// Whether `geometric_rate` holds a rate (of the last configuration it was set at).
    geometric_rate_known: bool,
    /// Angle rate of the rigid accelerations on all dofs [m/s^2/rad, rad/s^2/rad].
    rigid_acceleration_rate: Vec<f64>,
    /// Right-hand side of the rate's solve (all dofs).
    rate_work: Vec<f64>,
    /// The bodies' motions without the crank acceleration's share (the rate's).
    rate_motions: Vec<LinkMotion>,
    /// The kineto-static solution without the crank acceleration's share (free dofs).
    rate_displacement: Vec<f64>,
    /// The bodies' motions at unit crank speed of the rate's solve.
    rate_motions_unit: Vec<LinkMotion>,
    /// The rigid-body mode q on all dofs of the rate's solve.
    rate_mode: Vec<f64>,
    /// Each beam's body rate d phi / d theta of the rate's solve.
    beam_rates: Vec<f64>,
    /// Each beam's rigid-field coefficients of a condensed solve's interior loads.
    field_coefficients: Vec<[f64; condensed::FIELDS]>,
    /// Each point load's coefficients (force along its beam's x and y, moment) of a
    /// condensed solve's interior loads.
    point_load_coefficients: Vec<[f64; 3]>,
    /// The beams' interiors condensed for the kineto-static solve (`None`: the assembled
    /// solve).
    condensation: Option<condensed::Condensation>,
}

impl ElementData {
    /// The element's row (0..9) of the all-dof id `dof`, which it must touch.
    fn row_of(&self, dof: usize) -> usize {
        self.dofs
            .iter()
            .position(|&d| d == dof)
            .expect("element touches dof")
    }
}

/// Per node (sin, cos) of the angle `axis` turned back by each node's basis `bases`.
fn node_angles([c, s]: [f64; 2], bases: &[[f64; 2]; 3]) -> [(f64, f64); 3] {
    bases.map(|[cg, sg]| (s * cg - c * sg, c * cg + s * sg))
}

/// B^T f: the element vector `f` (global translations) in the nodes' bases.
fn to_node_bases(f: &ElementVector, bases: &[[f64; 2]; 3]) -> ElementVector {
    let mut out = *f;
    for (n, [c, s]) in bases.iter().enumerate() {
        let (x, y) = (f[3 * n], f[3 * n + 1]);
        out[3 * n] = c * x + s * y;
        out[3 * n + 1] = -s * x + c * y;
    }
    out
}

/// B f: the element vector `f` in the nodes' bases in global translations.
fn from_node_bases(f: &ElementVector, bases: &[[f64; 2]; 3]) -> ElementVector {
    let mut out = *f;
    for (n, [c, s]) in bases.iter().enumerate() {
        let (x, y) = (f[3 * n], f[3 * n + 1]);
        out[3 * n] = c * x - s * y;
        out[3 * n + 1] = s * x + c * y;
    }
    out
}

/// The global vector `v` in the frame of a beam at (cos, sin) `axis`.
fn beam_frame([c, s]: [f64; 2], v: [f64; 2]) -> [f64; 2] {
    [c * v[0] + s * v[1], -s * v[0] + c * v[1]]
}

fn positive(field: String, value: f64) -> Result<(), FemError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(FemError::InvalidMesh {
            field,
            value,
            reason: "must be a finite number greater than zero",
        })
    }
}

impl ElasticLinkage {
    /// The elastic model of a mesh; checks the mesh (every beam on a body, positive lengths,
    /// element counts and properties, node references within their beams).
    pub fn new(mesh: &Mesh, options: FemOptions) -> Result<Self, FemError> {
        if mesh.beams.is_empty() {
            return Err(FemError::InvalidMesh {
                field: "beams".into(),
                value: 0.0,
                reason: "a mesh needs at least one beam",
            });
        }
        for b in &mesh.beams {
            let field = |f: &str| format!("beams[{}].{f}", b.name);
            if b.body >= mesh.bodies.len() {
                return Err(FemError::InvalidMesh {
                    field: field("body"),
                    value: b.body as f64,
                    reason: "names no body of the mesh",
                });
            }
            positive(field("length"), b.length)?;
            positive(field("elements"), b.elements as f64)?;
            positive(
                field("direction length"),
                b.direction[0].hypot(b.direction[1]),
            )?;
            let p = &b.properties;
            positive(field("properties.axial_stiffness"), p.axial_stiffness)?;
            positive(field("properties.bending_stiffness"), p.bending_stiffness)?;
            positive(field("properties.shear_stiffness"), p.shear_stiffness)?;
            for (name, value) in [
                ("start[0]", b.start[0]),
                ("start[1]", b.start[1]),
                ("properties.mass_per_length", p.mass_per_length),
                (
                    "properties.rotary_inertia_per_length",
                    p.rotary_inertia_per_length,
                ),
                ("outer_fibre", b.outer_fibre),
                ("youngs_modulus", b.youngs_modulus),
            ] {
                if !value.is_finite() {
                    return Err(FemError::InvalidMesh {
                        field: field(name),
                        value,
                        reason: "must be finite",
                    });
                }
            }
        }
        let map = DofMap::new(mesh)?;
        let free = map.free;
        let mut beams = Vec::with_capacity(mesh.beams.len());
        let mut masses = Vec::with_capacity(mesh.beams.len());
        let mut gravity_loads = Vec::with_capacity(mesh.beams.len());
        // (beam, body, matrix, dofs, bases) of every element.
        let mut element_list = Vec::new();
        let mut guided_matrices = Vec::new();
        for (i, beam) in mesh.beams.iter().enumerate() {
            let properties = beam.properties;
            let ne = beam.elements;
            let le = beam.length / ne as f64;
            let mass = element::mass(&properties, le);
            let q = [
                properties.mass_per_length * mesh.gravity[0],
                properties.mass_per_length * mesh.gravity[1],
                0.0,
            ];
            let gravity_load = element::consistent_load(le, q);
            let first_element = element_list.len();
            for e in 0..ne {
                let nodes = &map.nodes[i][2 * e..2 * e + 3];
                let bases = if nodes.iter().any(|n| n.basis.is_some()) {
                    Some([0, 1, 2].map(|n| nodes[n].basis.unwrap_or([1.0, 0.0])))
                } else {
                    None
                };
                let matrix = match &bases {
                    None => i,
                    Some(b) => {
                        let mut turned = ElementMatrix::zeros();
                        // B^T M B node block by node block: R(-gamma_a) M_ab R(-gamma_b)^T.
                        element::to_global_symmetric_per_node(
                            &mass,
                            b.map(|[c, s]| (-s, c)),
                            &mut turned,
                        );
                        guided_matrices.push((turned, to_node_bases(&gravity_load, b)));
                        mesh.beams.len() + guided_matrices.len() - 1
                    }
                };
                element_list.push((i, beam.body, matrix, map.element_dofs(i, e), bases));
            }
            masses.push(mass);
            gravity_loads.push(gravity_load);
            let length = beam.direction[0].hypot(beam.direction[1]);
            let turn = if beam.direction == [1.0, 0.0] {
                None
            } else {
                Some([beam.direction[0] / length, beam.direction[1] / length])
            };
            let local_stiffness =
                element::local_stiffness(&properties, le, options.shear_integration);
            if local_stiffness.iter().any(|k| !k.is_finite()) {
                // e.g. a link of 1e-300 m: EI / le^3 overflows.
                return Err(FemError::InvalidMesh {
                    field: format!("beams[{}].length", beam.name),
                    value: beam.length,
                    reason: "too short for its section and elements: the element stiffness overflows",
                });
            }
            beams.push(BeamData {
                name: beam.name.clone(),
                body: beam.body,
                elements: ne,
                element_length: le,
                first_element,
                start: beam.start,
                turn,
                youngs_modulus: beam.youngs_modulus,
                outer_fibre: beam.outer_fibre,
                properties,
                local_stiffness,
                ends: [map.nodes[i][0], map.nodes[i][2 * ne]],
            });
        }
        for (m, g) in guided_matrices {
            masses.push(m);
            gravity_loads.push(g);
        }
        let free_groups: Vec<Vec<usize>> = element_list
            .iter()
            .map(|(_, _, _, d, _)| d.iter().copied().filter(|&i| i < free).collect())
            .collect();
        let pattern = SkylinePattern::from_groups(free, free_groups.iter().map(|g| g.as_slice()));
        let template = SkylineMatrix::new(pattern);
        let elements: Vec<ElementData> = element_list
            .into_iter()
            .map(|(beam, body, matrix, dofs, bases)| ElementData {
                beam,
                body,
                matrix,
                slots: slots_of(&template, &dofs, free),
                dofs,
                bases,
            })
            .collect();
        let guided = (0..elements.len())
            .filter(|&e| elements[e].bases.is_some())
            .collect();
        let node = |n: NodeRef| map.nodes[n.beam][n.node];
        let mut inertias = Vec::new();
        for inertia in &mesh.inertias {
            let field = |f: &str| format!("inertias[{}].{f}", inertia.name);
            let n = inertia.node;
            if n.beam >= mesh.beams.len() || n.node >= mesh.beams[n.beam].node_count() {
                return Err(FemError::InvalidMesh {
                    field: field("node.node"),
                    value: n.node as f64,
                    reason: "names no node of the mesh",
                });
            }
            for (name, value) in [("inertia", inertia.inertia), ("mass", inertia.mass)] {
                if !(value.is_finite() && value >= 0.0) {
                    return Err(FemError::InvalidMesh {
                        field: field(name),
                        value,
                        reason: "must be a finite number, zero or greater",
                    });
                }
            }
            let dofs = node(n);
            let gravity = match dofs.basis {
                None => mesh.gravity,
                Some([c, s]) => [
                    c * mesh.gravity[0] + s * mesh.gravity[1],
                    -s * mesh.gravity[0] + c * mesh.gravity[1],
                ],
            };
            inertias.push(LumpedInertia {
                rotation: dofs.rotation,
                translations: dofs.translations,
                gravity,
                inertia: inertia.inertia,
                mass: inertia.mass,
            });
        }
        for p in &mesh.probes {
            if p.beam >= mesh.beams.len() {
                return Err(FemError::InvalidMesh {
                    field: format!("probes[{}].beam", p.name),
                    value: p.beam as f64,
                    reason: "names no beam of the mesh",
                });
            }
        }
        let mut point_loads = Vec::with_capacity(mesh.loads.len());
        for load in &mesh.loads {
            let field = |f: &str| format!("loads[{}].{f}", load.name);
            let Some(beam) = beams.get(load.beam) else {
                return Err(FemError::InvalidMesh {
                    field: field("beam"),
                    value: load.beam as f64,
                    reason: "names no beam of the mesh",
                });
            };
            if !(load.position.is_finite() && (0.0..=1.0).contains(&load.position)) {
                return Err(FemError::InvalidMesh {
                    field: field("position"),
                    value: load.position,
                    reason: "must be a fraction of the beam length between 0 and 1",
                });
            }
            let along = load.position * beam.elements as f64;
            let e = (along.floor() as usize).min(beam.elements - 1);
            let r = 2.0 * (along - e as f64) - 1.0;
            let mut data = PointLoadData {
                element: beam.first_element + e,
                weights: element::shape_functions(r),
                nodal: ElementVector::zeros(),
                value: ([0.0; 2], 0.0),
            };
            data.set(&elements, load.force, load.moment);
            point_loads.push(data);
        }
        let total = map.rigid.len();
        let mut constrained_elements = vec![Vec::new(); total - free];
        for (e, el) in elements.iter().enumerate() {
            for &d in &el.dofs {
                if d >= free && !constrained_elements[d - free].contains(&e) {
                    constrained_elements[d - free].push(e);
                }
            }
        }
        let matrices = masses.len();
        let mut model = ElasticLinkage {
            bodies: mesh.bodies.len(),
            elastic_stiffness: vec![ElementMatrix::zeros(); matrices],
            geometric_stiffness_held: false,
            geometric_stiffness_known: false,
            held_geometric: Vec::new(),
            element_stiffness: if options.geometric_stiffening() {
                vec![ElementMatrix::zeros(); elements.len()]
            } else {
                Vec::new()
            },
            body_motion: vec![LinkMotion::default(); mesh.bodies.len()],
            body_axis: vec![[1.0, 0.0]; mesh.bodies.len()],
            beam_axis: vec![[1.0, 0.0]; beams.len()],
            joint_dofs: mesh.joints.iter().map(|j| node(j.nodes[0])).collect(),
            joint_forces: mesh
                .joints
                .iter()
                .map(|j| {
                    let first = j.nodes[0];
                    let body = mesh.beams[first.beam].body;
                    reactions::JointForces::new(j, node(first), body, &elements, free)
                })
                .collect(),
            node_dofs: map.nodes.clone(),
            beams,
            elements,
            guided,
            inertias,
            point_loads,
            rigid: map.rigid,
            free,
            prescribed: map.prescribed,
            gravity: mesh.gravity,
            damping: mesh.damping,
            options,
            masses,
            gravity_loads,
            mass: template.clone(),
            mass_entries: SymmetricSparse::default(),
            constrained_elements,
            rigid_velocity: vec![0.0; total],
            rigid_acceleration: vec![0.0; total],
            load: vec![0.0; total],
            static_matrix: template,
            static_solution: vec![0.0; free],
            static_without_acceleration: false,
            static_solution_rate: vec![0.0; free],
            geometric_rate: Vec::new(),
            geometric_rate_forces: Vec::new(),
            geometric_rate_set: false,
            geometric_rate_known: false,
            rigid_acceleration_rate: Vec::new(),
            rate_work: Vec::new(),
            rate_motions: Vec::new(),
            rate_displacement: Vec::new(),
            rate_motions_unit: Vec::new(),
            rate_mode: Vec::new(),
            beam_rates: Vec::new(),
            field_coefficients: Vec::new(),
            point_load_coefficients: Vec::new(),
            condensation: None,
        };
        for b in 0..model.beams.len() {
            model.elastic_stiffness[b] = model.beams[b].local_stiffness;
        }
        model.geometric_rate = vec![ElementVector::zeros(); model.elements.len()];
        model.assemble_mass();
        model.condensation = condensed::Condensation::new(&model);
        Ok(model)
    }

    fn assemble_mass(&mut self) {
        let values = self.mass.values_mut();
        values.iter_mut().for_each(|v| *v = 0.0);
        for el in &self.elements {
            scatter(values, &el.slots, &self.masses[el.matrix], 1.0);
        }
        for i in &self.inertias {
            if i.rotation < self.free {
                self.mass
                    .add(i.rotation, i.rotation, i.inertia)
                    .expect("diagonal");
            }
            for &t in &i.translations {
                if t < self.free {
                    self.mass.add(t, t, i.mass).expect("diagonal");
                }
            }
        }
        self.mass_entries = SymmetricSparse::from_skyline(&self.mass);
    }

    /// Number of free (unknown) dofs.
    pub fn free_dofs(&self) -> usize {
        self.free
    }

    /// Number of all dofs, free and constrained.
    pub fn total_dofs(&self) -> usize {
        self.rigid.len()
    }

    /// Rayleigh damping coefficients.
    pub fn damping(&self) -> RayleighDamping {
        self.damping
    }

    /// Sets the Rayleigh damping coefficients (alpha [1/s], beta \[s\]).
    pub fn set_damping(&mut self, damping: impl Into<RayleighDamping>) {
        self.damping = damping.into();
    }

    /// The modelling options.
    pub fn options(&self) -> FemOptions {
        self.options
    }

    /// Changes the model level; the geometric stiffness of level `stiffened` follows at the
    /// next [`ElasticLinkage::set_configuration`].
    pub fn set_level(&mut self, level: ModelLevel) {
        self.options.level = level;
        self.geometric_stiffness_known = false;
        if level == ModelLevel::Stiffened && self.element_stiffness.len() != self.elements.len() {
            self.element_stiffness = vec![ElementMatrix::zeros(); self.elements.len()];
        }
    }

    /// The constant mass matrix on the free dofs (with the lumped inertias).
    pub fn mass(&self) -> &SkylineMatrix {
        &self.mass
    }

    /// `y = M x` on the free dofs, over the nonzeros of M only.
    pub fn mass_times(&self, x: &[f64], y: &mut [f64]) {
        self.mass_entries.mul_vec(x, y);
    }

    /// The bodies' rigid motions of the current configuration.
    pub fn body_motions(&self) -> &[LinkMotion] {
        &self.body_motion
    }

    /// Moves the model to a configuration given by one rigid motion per body: K(theta) from
    /// the beams' angles, the rigid nodal velocities and accelerations, the load
    /// P - M d2(R0), and (with geometric stiffening) the kineto-static axial forces and their
    /// geometric stiffness.
    pub fn set_configuration(&mut self, motions: &[LinkMotion]) -> Result<(), FemError> {
        self.set_configuration_at_speed(motions, &[], 0.0)
    }

    /// [`ElasticLinkage::set_configuration`] with the geometric stiffness's kineto-static
    /// loads taken without the crank acceleration's share alpha q (the stiffened level's
    /// K_G of the crank angle, the speed and the loads; [`stiffening_rate`]'s module doc):
    /// `motion_rates` the bodies' motion derivatives with respect to the crank angle
    /// ([`crate::kinematics::Kinematics::angle_derivatives`]: their positions' and angles'
    /// derivatives are q's body fields), `crank_acceleration` alpha [rad/s^2] of `motions`.
    /// With alpha = 0 (or no geometric stiffness) the rates are not read.
    pub fn set_configuration_at_speed(
        &mut self,
        motions: &[LinkMotion],
        motion_rates: &[LinkMotion],
        crank_acceleration: f64,
    ) -> Result<(), FemError> {
        self.check_body_count(motions)?;
        let without_acceleration = self.options.geometric_stiffening()
            && !self.options.exact()
            && crank_acceleration != 0.0;
        if without_acceleration {
            self.check_body_count(motion_rates)?;
        }
        let hold = self.geometric_stiffness_held
            && self.geometric_stiffness_known
            && self.options.geometric_stiffening()
            && !self.options.exact();
        if hold {
            // K_G of the last configuration, in the global basis (the element's dofs' bases).
            let mut held = std::mem::take(&mut self.held_geometric);
            held.clear();
            held.extend(
                self.elements
                    .iter()
                    .zip(&self.element_stiffness)
                    .map(|(el, k)| k - self.elastic_stiffness[el.matrix]),
            );
            self.held_geometric = held;
        }
        self.body_motion.copy_from_slice(motions);
        self.clear_geometric_stiffness_rate();
        for (axis, m) in self.body_axis.iter_mut().zip(motions) {
            let (s, c) = m.angle.sin_cos();
            *axis = [c, s];
        }
        for (i, beam) in self.beams.iter().enumerate() {
            let [c, s] = self.body_axis[beam.body];
            let [c, s] = match beam.turn {
                None => [c, s],
                Some([ct, st]) => [c * ct - s * st, s * ct + c * st],
            };
            element::to_global_symmetric(
                &beam.local_stiffness,
                (s, c),
                &mut self.elastic_stiffness[i],
            );
            self.beam_axis[i] = [c, s];
        }
        for &e in &self.guided {
            let el = &self.elements[e];
            let bases = el.bases.as_ref().expect("guided");
            element::to_global_symmetric_per_node(
                &self.beams[el.beam].local_stiffness,
                node_angles(self.beam_axis[el.beam], bases),
                &mut self.elastic_stiffness[el.matrix],
            );
        }
        for (id, source) in self.rigid.iter().enumerate() {
            let (v, a) = match *source {
                RigidSource::Translation { body, s, axis } => {
                    // LinkMotion::point_velocity / point_acceleration with the cached axis.
                    let m = &motions[body];
                    let [c, sn] = self.body_axis[body];
                    let (e, n) = ([c, sn], [-sn, c]);
                    let (w, al) = (m.angular_velocity, m.angular_acceleration);
                    (
                        m.origin_velocity[axis] + w * s * n[axis],
                        m.origin_acceleration[axis] + s * (al * n[axis] - w * w * e[axis]),
                    )
                }
                RigidSource::Point {
                    body,
                    point,
                    direction,
                } => point_rates(&motions[body], self.body_axis[body], point, direction),
                RigidSource::Rotation { body } => (
                    motions[body].angular_velocity,
                    motions[body].angular_acceleration,
                ),
            };
            self.rigid_velocity[id] = v;
            self.rigid_acceleration[id] = a;
        }
        self.load.iter_mut().for_each(|f| *f = 0.0);
        for el in &self.elements {
            let acc = ElementVector::from_fn(|i, _| self.rigid_acceleration[el.dofs[i]]);
            let f = self.gravity_loads[el.matrix] - self.masses[el.matrix] * acc;
            for (i, &d) in el.dofs.iter().enumerate() {
                self.load[d] += f[i];
            }
        }
        for i in &self.inertias {
            self.load[i.rotation] -= i.inertia * self.rigid_acceleration[i.rotation];
            for axis in 0..2 {
                let t = i.translations[axis];
                self.load[t] += i.mass * (i.gravity[axis] - self.rigid_acceleration[t]);
            }
        }
        for p in &self.point_loads {
            for (f, &d) in p.nodal.iter().zip(&self.elements[p.element].dofs) {
                self.load[d] += f;
            }
        }
        if hold {
            for ((out, el), kg) in self
                .element_stiffness
                .iter_mut()
                .zip(&self.elements)
                .zip(&self.held_geometric)
            {
                *out = self.elastic_stiffness[el.matrix] + kg;
            }
            return Ok(());
        }
        self.static_without_acceleration = false;
        self.geometric_stiffness_known = false;
        if self.options.geometric_stiffening() {
            if without_acceleration {
                self.set_rate_motions(motion_rates, crank_acceleration);
                self.kineto_static_without_acceleration(motion_rates, crank_acceleration)?;
                self.static_solution.clone_from(&self.rate_displacement);
                self.static_without_acceleration = true;
            }
            self.update_geometric_stiffness()?;
            self.geometric_stiffness_known = true;
        }
        Ok(())
    }

    /// One motion (or motion derivative) per body in `motions`, or the error naming the count.
    fn check_body_count(&self, motions: &[LinkMotion]) -> Result<(), FemError> {
        if motions.len() == self.bodies {
            Ok(())
        } else {
            Err(FemError::WrongBodyCount {
                expected: self.bodies,
                got: motions.len(),
            })
        }
    }

    /// Makes the configurations that follow keep the geometric stiffness of the last one
    /// (`true`: K_G as it was in the global basis, the kineto-static solution as it was), or
    /// build each its own again (`false`): for the torque drive's approximate Jacobian, a
    /// difference in the crank angle that leaves out K_G's own change. Nothing before a
    /// configuration at level stiffened.
    pub fn hold_geometric_stiffness(&mut self, held: bool) {
        self.geometric_stiffness_held = held;
    }

    /// Kineto-static solution K d = P - M d2(R0) at the current configuration (without
    /// geometric stiffness) into `out` (free dofs) [m, rad].
    pub fn kineto_static(&mut self, out: &mut [f64]) -> Result<(), FemError> {
        if self.condensation.is_some() {
            self.interior_load_coefficients(false);
        }
        if let Some(condensation) = &mut self.condensation {
            return Ok(condensation.solve(
                &self.beam_axis,
                &self.load,
                &self.field_coefficients,
                &self.point_load_coefficients,
                out,
            )?);
        }
        out.copy_from_slice(&self.load[..self.free]);
        self.stiffness_solve(out)
    }

    /// The loads P - M d2(R0) of the configuration on the beams' interiors as coefficients
    /// of the condensation's responses: each beam's rigid field M (g - a) with
    /// a(xi) = a_S + xi (alpha J e - omega^2 e) in its frame, each point load's force in its
    /// beam's frame and its moment.
    /// With `without_acceleration`, of the motions without the crank acceleration's share
    /// (`rate_motions`, [`ElasticLinkage::set_geometric_stiffness_rate`]).
    fn interior_load_coefficients(&mut self, without_acceleration: bool) {
        self.field_coefficients.clear();
        for (b, beam) in self.beams.iter().enumerate() {
            let m = if without_acceleration {
                &self.rate_motions[beam.body]
            } else {
                &self.body_motion[beam.body]
            };
            let axis = self.body_axis[beam.body];
            let along = |i: usize| {
                let mut d = [0.0; 2];
                d[i] = 1.0;
                self.gravity[i] - point_rates(m, axis, beam.start, d).1
            };
            let [u, w] = beam_frame(self.beam_axis[b], [along(0), along(1)]);
            let (omega, alpha) = (m.angular_velocity, m.angular_acceleration);
            self.field_coefficients
                .push([u, w, omega * omega, -alpha, -alpha]);
        }
        self.point_load_coefficients.clear();
        for p in &self.point_loads {
            let (force, moment) = p.value;
            let [u, w] = beam_frame(self.beam_axis[self.elements[p.element].beam], force);
            self.point_load_coefficients.push([u, w, moment]);
        }
    }

    /// Static response [K(theta) + K_G] d = P - M d2(R0) of the system the integrators march
    /// (the kineto-static solution when geometric stiffening is off) into `out` (free dofs)
    /// [m, rad].
    pub fn static_response(&mut self, out: &mut [f64]) -> Result<(), FemError> {
        if self.options.exact() {
            return self.exact_static_response(out);
        }
        if !self.options.geometric_stiffening() {
            return self.kineto_static(out);
        }
        out.copy_from_slice(&self.load[..self.free]);
        let values = self.static_matrix.values_mut();
        values.iter_mut().for_each(|v| *v = 0.0);
        for (el, k) in self.elements.iter().zip(&self.element_stiffness) {
            scatter(values, &el.slots, k, 1.0);
        }
        self.static_matrix.factor()?;
        self.static_matrix.solve_in_place(out);
        Ok(())
    }

    /// Solves K(theta) y = b in place (free dofs; without geometric stiffness).
    pub fn stiffness_solve(&mut self, b: &mut [f64]) -> Result<(), FemError> {
        let values = self.static_matrix.values_mut();
        values.iter_mut().for_each(|v| *v = 0.0);
        for el in &self.elements {
            scatter(values, &el.slots, &self.elastic_stiffness[el.matrix], 1.0);
        }
        self.static_matrix.factor()?;
        self.static_matrix.solve_in_place(b);
        Ok(())
    }

    /// Diagonal of K(theta) on the free dofs (with geometric stiffness if enabled).
    pub fn stiffness_diagonal(&self, out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        for (e, el) in self.elements.iter().enumerate() {
            let k = self.stiffness_of(e);
            for (i, &d) in el.dofs.iter().enumerate() {
                if d < self.free {
                    out[d] += k[(i, i)];
                }
            }
        }
    }

    /// K + K_G of every element from the kineto-static solution (solved here, unless the
    /// configuration's solution without the crank acceleration's share is in place).
    fn update_geometric_stiffness(&mut self) -> Result<(), FemError> {
        if !self.static_without_acceleration {
            let mut d = std::mem::take(&mut self.static_solution);
            let result = self.kineto_static(&mut d);
            self.static_solution = d;
            result?;
        }
        for (e, el) in self.elements.iter().enumerate() {
            let beam = &self.beams[el.beam];
            let axis = self.beam_axis[el.beam];
            let [c, s] = axis;
            let local = element::to_local_dofs_rotated(
                &self.global_element(&self.static_solution, el),
                (s, c),
            );
            match &el.bases {
                None => {
                    // The beam's turned K plus K_G turned (no full rotation per element).
                    let out = &mut self.element_stiffness[e];
                    *out = self.elastic_stiffness[el.matrix];
                    element::add_consistent_geometric_stiffness_global(
                        &beam.properties,
                        beam.element_length,
                        self.options.shear_integration,
                        &local,
                        (s, c),
                        out,
                    );
                }
                Some(bases) => {
                    let kg = element::consistent_geometric_stiffness(
                        &beam.properties,
                        beam.element_length,
                        self.options.shear_integration,
                        &local,
                    );
                    element::to_global_symmetric_per_node(
                        &(beam.local_stiffness + kg),
                        node_angles(axis, bases),
                        &mut self.element_stiffness[e],
                    );
                }
            }
        }
        Ok(())
    }

    /// The element's rigid rotation mode rho (in its dofs' bases): a unit rotation of the
    /// beam about its first node, (-sin phi x_i, cos phi x_i, 1) at node i, x_i its distance
    /// along the beam [m, m, rad per rad]. The stiffened level's K + K_G does not annihilate it
    /// (the kineto-static section forces turn with the element): its pulls along the
    /// rigid-body mode are -r (J x + rho)^T f for an element force f.
    fn rotation_mode(&self, el: &ElementData) -> ElementVector {
        let [c, s] = self.beam_axis[el.beam];
        let half = 0.5 * self.beams[el.beam].element_length;
        let mode = ElementVector::from_fn(|i, _| {
            let x = half * (i / 3) as f64;
            match i % 3 {
                0 => -s * x,
                1 => c * x,
                _ => 1.0,
            }
        });
        match &el.bases {
            None => mode,
            Some(bases) => to_node_bases(&mode, bases),
        }
    }

    fn stiffness_of(&self, element: usize) -> &ElementMatrix {
        if self.options.geometric_stiffening() {
            &self.element_stiffness[element]
        } else {
            &self.elastic_stiffness[self.elements[element].matrix]
        }
    }

    /// The element's displacements `x` (free dofs; constrained ones zero) with the
    /// translations in the global basis [m, rad].
    fn global_element(&self, x: &[f64], el: &ElementData) -> ElementVector {
        let xe = gather(x, &el.dofs);
        match &el.bases {
            None => xe,
            Some(bases) => from_node_bases(&xe, bases),
        }
    }

    /// `out = mass_coefficient * M + stiffness_coefficient * K(theta)` on the free dofs
    /// (`out` must be on this model's pattern, e.g. a clone of [`ElasticLinkage::mass`]).
    pub fn assemble(
        &self,
        mass_coefficient: f64,
        stiffness_coefficient: f64,
        out: &mut SkylineMatrix,
    ) {
        let values = out.values_mut();
        for (o, m) in values.iter_mut().zip(self.mass.values()) {
            *o = mass_coefficient * m;
        }
        for (e, el) in self.elements.iter().enumerate() {
            scatter(
                values,
                &el.slots,
                self.stiffness_of(e),
                stiffness_coefficient,
            );
        }
    }

    /// `out = K(theta)` on the free dofs without the geometric stiffness (`out` on this
    /// model's pattern, e.g. a clone of [`ElasticLinkage::mass`]).
    pub fn assemble_elastic_stiffness(&self, out: &mut SkylineMatrix) {
        let values = out.values_mut();
        values.iter_mut().for_each(|v| *v = 0.0);
        for el in &self.elements {
            scatter(values, &el.slots, &self.elastic_stiffness[el.matrix], 1.0);
        }
    }

    /// `y = K(theta) x` on the free dofs.
    pub fn stiffness_times(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for (e, el) in self.elements.iter().enumerate() {
            let k = self.stiffness_of(e);
            let xe = ElementVector::from_fn(|i, _| {
                let d = el.dofs[i];
                if d < self.free { x[d] } else { 0.0 }
            });
            let ye = k * xe;
            for (i, &d) in el.dofs.iter().enumerate() {
                if d < self.free {
                    y[d] += ye[i];
                }
            }
        }
    }

    /// The load P - M d2(R0) on the free dofs [N, N m].
    pub fn load(&self) -> &[f64] {
        &self.load[..self.free]
    }

    /// The generalized force the prescribed dof `dof` takes, the reaction R there of the
    /// equation M (d2R0 + a) + C v + K x = P + R for the elastic state (x, v, a) on the free
    /// dofs [N m for a rotation]: what the drive that holds it applies, counter-clockwise
    /// positive.
    pub fn reaction(&self, dof: PrescribedDof, x: &[f64], v: &[f64], a: &[f64]) -> f64 {
        self.constrained_reaction(self.prescribed[dof.0], x, v, a)
    }

    /// All-dof id of the prescribed dof `dof`.
    pub fn prescribed_dof(&self, dof: PrescribedDof) -> usize {
        self.prescribed[dof.0]
    }

    /// Generalized force R at the constrained dof `dof` (all-dof id) that holds the equation
    /// M (d2R0 + a) + C v + K x = P + R for the elastic state (x, v, a) on the free dofs.
    pub fn constrained_reaction(&self, dof: usize, x: &[f64], v: &[f64], a: &[f64]) -> f64 {
        let (alpha, beta) = (self.damping.alpha, self.damping.beta);
        // The rigid inertia of this row (and of lumped inertias on it) is inside the load.
        let mut r = -self.load[dof];
        if self.options.exact() {
            let mut totals = ExactTotals::default();
            for &e in &self.constrained_elements[dof - self.free] {
                let el = &self.elements[e];
                let m = &self.masses[el.matrix];
                let row = el.row_of(dof);
                for (j, &d) in el.dofs.iter().enumerate() {
                    if d < self.free {
                        r += m[(row, j)] * (a[d] + alpha * v[d]);
                    }
                }
                r += self.exact_element_force(e, x, Some(v), &mut totals)[row];
            }
            return r;
        }
        for &e in &self.constrained_elements[dof - self.free] {
            let el = &self.elements[e];
            let k = self.stiffness_of(e);
            let m = &self.masses[el.matrix];
            let row = el.row_of(dof);
            for (j, &d) in el.dofs.iter().enumerate() {
                if d < self.free {
                    r += m[(row, j)] * (a[d] + alpha * v[d]) + k[(row, j)] * (x[d] + beta * v[d]);
                }
            }
            // Objective damping: beta K (v - Omega x).
            if beta != 0.0 {
                r -= beta * self.corotation_at(e, row, x);
            }
        }
        r
    }

    /// Outputs at the point at fraction `position` (0..1) of beam `beam`'s length, for the
    /// elastic displacements `x` on the free dofs.
    pub fn probe(&self, beam: usize, position: f64, x: &[f64]) -> ProbeResult {
        let data = &self.beams[beam];
        let along = position.clamp(0.0, 1.0) * data.elements as f64;
        // Element(s) containing the point, with its natural coordinate in each: at an inner
        // element boundary, both sides are averaged.
        let mut candidates = [(0usize, 0.0f64); 2];
        let count = if (along - along.round()).abs() < 1e-9 {
            let b = along.round() as usize;
            let mut c = 0;
            if b > 0 {
                candidates[c] = (b - 1, 1.0);
                c += 1;
            }
            if b < data.elements {
                candidates[c] = (b, -1.0);
                c += 1;
            }
            c
        } else {
            let k = (along.floor() as usize).min(data.elements - 1);
            candidates[0] = (k, 2.0 * (along - k as f64) - 1.0);
            1
        };
        let candidates = &candidates[..count];
        let [c, s] = self.beam_axis[beam];
        let normal = [-s, c];
        let mut result = ProbeResult::default();
        let weight = 1.0 / candidates.len() as f64;
        let mut translation = [0.0; 2];
        let mut axial_strain = 0.0;
        for &(e, r) in candidates {
            let el = &self.elements[data.first_element + e];
            let global = self.global_element(x, el);
            let local = element::to_local_dofs_rotated(&global, (s, c));
            let mut strains = element::strains(data.element_length, &local, r);
            if self.options.exact() {
                let exact = self.exact_strains(data.first_element + e, x, r);
                strains.axial_strain = exact.axial_strain;
                strains.shear_strain = exact.shear_strain;
            }
            result.curvature += weight * strains.curvature;
            result.axial_force += weight * data.properties.axial_stiffness * strains.axial_strain;
            axial_strain += weight * strains.axial_strain;
            let gamma = match self.options.shear_integration {
                _ if self.options.exact() => strains.shear_strain,
                ShearIntegration::Full => strains.shear_strain,
                ShearIntegration::Reduced => {
                    // Linear through the values at the Gauss points r = -+1/sqrt(3).
                    let g = element::REDUCED_SHEAR_POINT;
                    let lower = element::strains(data.element_length, &local, -g).shear_strain;
                    let upper = element::strains(data.element_length, &local, g).shear_strain;
                    0.5 * (lower + upper) + 0.5 * (upper - lower) * r / g
                }
            };
            result.shear_force += weight * data.properties.shear_stiffness * gamma;
            let n = element::shape_functions(r);
            for axis in 0..2 {
                translation[axis] +=
                    weight * (0..3).map(|i| n[i] * global[3 * i + axis]).sum::<f64>();
            }
        }
        let ends = data.ends.map(|n| n.global_translation(x));
        let s = position.clamp(0.0, 1.0);
        let chord = [
            (1.0 - s) * ends[0][0] + s * ends[1][0],
            (1.0 - s) * ends[0][1] + s * ends[1][1],
        ];
        result.deflection =
            normal[0] * (translation[0] - chord[0]) + normal[1] * (translation[1] - chord[1]);
        result.bending_moment = data.properties.bending_stiffness * result.curvature;
        result.stress = data.youngs_modulus * data.outer_fibre * result.curvature;
        let axial_stress = data.youngs_modulus * axial_strain;
        result.stress_minus_y = axial_stress + result.stress;
        result.stress_plus_y = axial_stress - result.stress;
        result.stress_max_abs = result.stress_minus_y.abs().max(result.stress_plus_y.abs());
        result
    }

    /// The dofs of a node (all-dof ids; ids from [`ElasticLinkage::free_dofs`] on are
    /// constrained).
    pub fn node_dofs(&self, node: NodeRef) -> NodeDofs {
        self.node_dofs[node.beam][node.node]
    }

    /// Index of the named beam.
    pub fn beam_index(&self, name: &str) -> Option<usize> {
        self.beams.iter().position(|l| l.name == name)
    }

    /// Elastic displacement of the first node of the mesh's joint `joint` in the global
    /// frame \[m\] (zero at ground pivots).
    pub fn joint_displacement(&self, joint: usize, x: &[f64]) -> [f64; 2] {
        self.joint_dofs[joint].global_translation(&x[..self.free])
    }

    /// Kinetic energy of the whole motion, rigid plus elastic, 1/2 w^T M w with
    /// w = d(R0) + d(delta) \[J\].
    pub fn kinetic_energy(&self, v: &[f64]) -> f64 {
        let w = |d: usize| self.rigid_velocity[d] + if d < self.free { v[d] } else { 0.0 };
        let mut energy = 0.0;
        for el in &self.elements {
            let we = ElementVector::from_fn(|i, _| w(el.dofs[i]));
            energy += 0.5 * we.dot(&(self.masses[el.matrix] * we));
        }
        for i in &self.inertias {
            energy += 0.5 * i.inertia * w(i.rotation).powi(2);
            energy += 0.5 * i.mass * (w(i.translations[0]).powi(2) + w(i.translations[1]).powi(2));
        }
        energy
    }

    /// Power of the elastic forces on the total motion, w^T K delta \[W\] (equal to
    /// d(delta)^T K delta without geometric stiffness, since K d(R0) = 0).
    pub fn elastic_power(&self, x: &[f64], v: &[f64]) -> f64 {
        let w = |d: usize| self.rigid_velocity[d] + if d < self.free { v[d] } else { 0.0 };
        let mut power = 0.0;
        if self.options.exact() {
            for (e, el) in self.elements.iter().enumerate() {
                let f = self.exact_elastic_element_force(e, x);
                power += el
                    .dofs
                    .iter()
                    .enumerate()
                    .map(|(i, &d)| f[i] * w(d))
                    .sum::<f64>();
            }
            return power;
        }
        for (e, el) in self.elements.iter().enumerate() {
            let we = ElementVector::from_fn(|i, _| w(el.dofs[i]));
            power += we.dot(&(self.stiffness_of(e) * gather(x, &el.dofs)));
        }
        power
    }

    /// Strain energy 1/2 x^T K x \[J\] (level stiffened: 1/2 x^T (K + K_G) x, the second-order
    /// expansion of the exact strain energy about the rigid configuration under the
    /// kineto-static section forces).
    pub fn strain_energy(&self, x: &[f64]) -> f64 {
        if self.options.exact() {
            return self.exact_strain_energy(x);
        }
        let mut energy = 0.0;
        for (e, el) in self.elements.iter().enumerate() {
            let xe = gather(x, &el.dofs);
            energy += 0.5 * xe.dot(&(self.stiffness_of(e) * xe));
        }
        energy
    }

    /// Changes the force (global frame) \[N\] and moment [N m] of point load `index` (the mesh's
    /// order); the load P of the current configuration follows at once.
    pub fn set_point_load(&mut self, index: usize, force: [f64; 2], moment: f64) {
        let p = &mut self.point_loads[index];
        let old = p.nodal;
        p.set(&self.elements, force, moment);
        for ((n, o), &d) in p.nodal.iter().zip(&old).zip(&self.elements[p.element].dofs) {
            self.load[d] += n - o;
        }
    }

    /// Power of the external loads (gravity and point loads) P on the total nodal velocity,
    /// P . w with w = d(R0) + d(delta) on all dofs \[W\].
    pub fn gravity_power(&self, v: &[f64]) -> f64 {
        let w = |d: usize| self.rigid_velocity[d] + if d < self.free { v[d] } else { 0.0 };
        let points = self.point_load_power(&w);
        let mut power = 0.0;
        if self.gravity == [0.0, 0.0] {
            return points;
        }
        for el in &self.elements {
            let load = &self.gravity_loads[el.matrix];
            for (i, &d) in el.dofs.iter().enumerate() {
                power += load[i] * w(d);
            }
        }
        for i in &self.inertias {
            for axis in 0..2 {
                power += i.mass * i.gravity[axis] * w(i.translations[axis]);
            }
        }
        power + points
    }

    /// Power of the point loads on the total nodal velocity `w` (by all-dof id) \[W\].
    fn point_load_power(&self, w: &dyn Fn(usize) -> f64) -> f64 {
        let mut power = 0.0;
        for p in &self.point_loads {
            for (f, &d) in p.nodal.iter().zip(&self.elements[p.element].dofs) {
                power += f * w(d);
            }
        }
        power
    }

    /// The element sums of the energy bookkeeping in one pass, each equal to its own method:
    /// [`ElasticLinkage::strain_energy_mode_derivative`],
    /// [`ElasticLinkage::damping_mode_force`], [`ElasticLinkage::gravity_power`],
    /// [`ElasticLinkage::dissipation`] and [`ElasticLinkage::elastic_power`] at displacement
    /// `x` and velocity `v` (free dofs), with the rigid-body mode given by `body_rates` (each
    /// body's angular rate per unit generalized speed).
    pub fn energy_terms(&self, x: &[f64], v: &[f64], body_rates: &[f64]) -> EnergyTerms {
        let (alpha, beta) = (self.damping.alpha, self.damping.beta);
        let gravity = self.gravity != [0.0, 0.0];
        let w = |d: usize| self.rigid_velocity[d] + if d < self.free { v[d] } else { 0.0 };
        let elastic = |d: usize| if d < self.free { v[d] } else { 0.0 };
        let (mut mode_derivative, mut mode_force, mut gravity_power, mut dissipation, mut power) =
            (0.0, 0.0, 0.0, 0.0, 0.0);
        let exact = self.options.exact();
        for (e, el) in self.elements.iter().enumerate() {
            if exact {
                // The exact strain energy is a function of the total configuration: no
                // derivative along the mode at fixed delta, no damping force along it.
                let mut totals = ExactTotals::default();
                let (f, _) = self.exact_element_forces(e, x, Some(v), &mut totals);
                let ve = gather(v, &el.dofs);
                let we = ElementVector::from_fn(|i, _| w(el.dofs[i]));
                if gravity {
                    for (i, &d) in el.dofs.iter().enumerate() {
                        gravity_power += self.gravity_loads[el.matrix][i] * w(d);
                    }
                }
                if alpha != 0.0 {
                    dissipation += alpha * we.dot(&(self.masses[el.matrix] * ve));
                }
                dissipation += totals.dissipation;
                power += we.dot(&f);
                continue;
            }
            let k = self.stiffness_of(e);
            let xe = gather(x, &el.dofs);
            let ve = gather(v, &el.dofs);
            let we = ElementVector::from_fn(|i, _| w(el.dofs[i]));
            let rate = body_rates[el.body];
            let kx = k * xe;
            let jx = objective::turned(&xe);
            // The pull direction J x (+ rho at level stiffened, whose K_G does not annihilate
            // the rigid rotation): d/dphi of 1/2 w^T K0 w with w = T^T x is
            // (dT^T/dphi x)^T K0 T^T x = -(J x)^T K x (T commutes with the quarter turn J).
            let stiffened = self.options.geometric_stiffening();
            let pull = if stiffened && rate != 0.0 {
                jx + self.rotation_mode(el)
            } else {
                jx
            };
            if rate != 0.0 {
                mode_derivative -= rate * pull.dot(&kx);
            }
            if let Some(energy) = self.geometric_rate_energy_of(e, &xe) {
                mode_derivative += energy;
            }
            if gravity {
                for (i, &d) in el.dofs.iter().enumerate() {
                    gravity_power += self.gravity_loads[el.matrix][i] * w(d);
                }
            }
            if alpha != 0.0 {
                dissipation += alpha * we.dot(&(self.masses[el.matrix] * ve));
            }
            if beta != 0.0 {
                let omega = self.body_motion[el.body].angular_velocity;
                let strain_rate = ve - jx * omega;
                let k_strain_rate = k * strain_rate;
                dissipation += beta * strain_rate.dot(&k_strain_rate);
                if rate != 0.0 {
                    mode_force -= rate * pull.dot(&k_strain_rate);
                }
            }
            power += we.dot(&kx);
        }
        for i in &self.inertias {
            if gravity {
                for axis in 0..2 {
                    gravity_power += i.mass * i.gravity[axis] * w(i.translations[axis]);
                }
            }
            dissipation += alpha * i.inertia * w(i.rotation) * elastic(i.rotation);
            for &t in &i.translations {
                dissipation += alpha * i.mass * w(t) * elastic(t);
            }
        }
        if !self.point_loads.is_empty() {
            gravity_power += self.point_load_power(&w);
        }
        EnergyTerms {
            strain_energy_mode_derivative: mode_derivative,
            damping_mode_force: if beta == 0.0 { 0.0 } else { beta * mode_force },
            gravity_power,
            dissipation,
            elastic_power: power,
        }
    }

    /// Dense matrices (M, K) on the free dofs, for eigen-analysis and tests.
    pub fn dense_matrices(&self) -> (nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>) {
        self.dense_matrices_with(|e, _| *self.stiffness_of(e))
    }

    /// Dense (M, K) on the free dofs with each element's stiffness (its dofs' bases) from
    /// `stiffness(element index, element)`.
    fn dense_matrices_with(
        &self,
        stiffness: impl Fn(usize, &ElementData) -> ElementMatrix,
    ) -> (nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>) {
        let n = self.free;
        let mut m = nalgebra::DMatrix::zeros(n, n);
        let mut k = nalgebra::DMatrix::zeros(n, n);
        for (e, el) in self.elements.iter().enumerate() {
            let ke = stiffness(e, el);
            let me = &self.masses[el.matrix];
            for i in 0..9 {
                for j in 0..9 {
                    let (a, b) = (el.dofs[i], el.dofs[j]);
                    if a < n && b < n {
                        m[(a, b)] += me[(i, j)];
                        k[(a, b)] += ke[(i, j)];
                    }
                }
            }
        }
        for i in &self.inertias {
            if i.rotation < n {
                m[(i.rotation, i.rotation)] += i.inertia;
            }
            for &t in &i.translations {
                if t < n {
                    m[(t, t)] += i.mass;
                }
            }
        }
        (m, k)
    }
}

impl PointLoadData {
    /// Sets the nodal forces of the force (global) \[N\] and moment [N m].
    fn set(&mut self, elements: &[ElementData], force: [f64; 2], moment: f64) {
        self.value = (force, moment);
        let bases = &elements[self.element].bases;
        for (n, &weight) in self.weights.iter().enumerate() {
            let [c, s] = bases.map_or([1.0, 0.0], |b| b[n]);
            self.nodal[3 * n] = weight * (c * force[0] + s * force[1]);
            self.nodal[3 * n + 1] = weight * (-s * force[0] + c * force[1]);
            self.nodal[3 * n + 2] = weight * moment;
        }
    }
}

fn gather(x: &[f64], dofs: &[usize; 9]) -> ElementVector {
    let n = x.len();
    ElementVector::from_fn(|i, _| if dofs[i] < n { x[dofs[i]] } else { 0.0 })
}

fn slots_of(matrix: &SkylineMatrix, dofs: &[usize; 9], free: usize) -> Vec<(u32, u32)> {
    let mut slots = Vec::with_capacity(45);
    for i in 0..9 {
        for j in 0..9 {
            let (r, c) = (dofs[i], dofs[j]);
            if r < free
                && c < free
                && r <= c
                && let Some(s) = matrix.pattern().slot(r, c)
            {
                let slot = u32::try_from(s).expect("profile larger than 2^32 entries");
                slots.push((slot, (i + 9 * j) as u32));
            }
        }
    }
    slots
}

/// `values[slot] += scale * k` for the element's upper-triangle slots.
fn scatter(values: &mut [f64], slots: &[(u32, u32)], k: &SMatrix<f64, 9, 9>, scale: f64) {
    let k = k.as_slice();
    for &(slot, entry) in slots {
        values[slot as usize] += scale * k[entry as usize];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::mesh::from_mechanism::benchmark_mesh;
    use crate::fem::mesh::{Beam, JointKind, PointLoad};
    use crate::motion::LinkMotion;

    /// A steel cantilever of 1 m, 20 mm x 50 mm (stocky enough for shear to matter), along its
    /// body's x at angle `angle`, clamped at its start, with `elements` elements and a point
    /// load `force` (global) at its tip; returns the model at rest and its static deflection.
    fn cantilever(angle: f64, elements: usize, force: [f64; 2]) -> (ElasticLinkage, Vec<f64>) {
        let (b, h, e, g) = (0.02, 0.05, 2.1e11, 8.1e10);
        let (area, second_moment) = (b * h, b * h * h * h / 12.0);
        let mut mesh = Mesh::default();
        let body = mesh.add_body("bar");
        let beam = mesh.add_beam(Beam {
            name: "bar".into(),
            body,
            start: [0.0, 0.0],
            direction: [1.0, 0.0],
            length: 1.0,
            elements,
            properties: element::BeamProperties {
                axial_stiffness: e * area,
                bending_stiffness: e * second_moment,
                shear_stiffness: 5.0 / 6.0 * g * area,
                mass_per_length: 7850.0 * area,
                rotary_inertia_per_length: 7850.0 * second_moment,
            },
            outer_fibre: h / 2.0,
            youngs_modulus: e,
        });
        let root = mesh.start(beam);
        mesh.add_joint("clamp", JointKind::GroundPivot, &[root]);
        mesh.prescribe_rotation("clamp", root);
        mesh.loads.push(PointLoad {
            name: "tip".into(),
            beam,
            position: 1.0,
            force,
            moment: 0.0,
        });
        let mut fem = ElasticLinkage::new(&mesh, FemOptions::default()).unwrap();
        fem.set_configuration(&[LinkMotion {
            angle,
            ..Default::default()
        }])
        .unwrap();
        let mut x = vec![0.0; fem.free_dofs()];
        fem.kineto_static(&mut x).unwrap();
        (fem, x)
    }

    /// Beam theory of a cantilever with tip loads: N = P_axial, V = P_transverse,
    /// M = P_transverse (L - x) (local frame, V the force of the outer part on the inner one);
    /// fibre stresses N/A -+ M c / I on the -y / +y sides. The elements with reduced shear
    /// integration are exact for these linear moment and constant force fields, at element
    /// midpoints, Gauss points and element boundaries alike, in any orientation.
    #[test]
    fn probes_of_a_cantilever_under_tip_loads_follow_beam_theory() {
        let (b, h) = (0.02, 0.05);
        let (area, second_moment, c) = (b * h, b * h * h * h / 12.0, h / 2.0);
        for (angle, elements) in [(0.0, 1), (0.7, 2), (-2.4, 3)] {
            let (axial, transverse) = (3.0e4, -1.2e3);
            let (s, co) = f64::sin_cos(angle);
            let force = [axial * co - transverse * s, axial * s + transverse * co];
            let (fem, x) = cantilever(angle, elements, force);
            for position in [0.0, 0.2, 0.5, 2.0 / 3.0, 0.9, 1.0] {
                let p = fem.probe(0, position, &x);
                let moment = transverse * (1.0 - position);
                let sigma_m = moment * c / second_moment;
                let expected = [
                    ("axial force", p.axial_force, axial),
                    ("shear force", p.shear_force, transverse),
                    ("bending moment", p.bending_moment, moment),
                    ("stress -y", p.stress_minus_y, axial / area + sigma_m),
                    ("stress +y", p.stress_plus_y, axial / area - sigma_m),
                    (
                        "largest |stress|",
                        p.stress_max_abs,
                        (axial / area).abs() + sigma_m.abs(),
                    ),
                ];
                for (what, value, reference) in expected {
                    let scale = match what {
                        "axial force" | "shear force" | "bending moment" => axial.abs(),
                        _ => axial.abs() / area,
                    };
                    assert!(
                        (value - reference).abs() <= 1e-8 * scale,
                        "{what} at {position} (angle {angle}, {elements} elements): {value} vs {reference}"
                    );
                }
            }
        }
    }

    /// Without axial force the fibre stresses are today's bending stress and its negative,
    /// bit for bit.
    #[test]
    fn fibre_stresses_without_axial_force_are_the_bending_stress() {
        let (fem, x) = cantilever(0.0, 2, [0.0, -800.0]);
        for position in [0.1, 0.5, 0.75] {
            let p = fem.probe(0, position, &x);
            assert_eq!(p.axial_force, 0.0);
            assert!(p.stress.abs() > 1e6, "{p:?}");
            assert_eq!(p.stress_minus_y.to_bits(), p.stress.to_bits());
            assert_eq!(p.stress_plus_y.to_bits(), (-p.stress).to_bits());
            assert_eq!(p.stress_max_abs, p.stress.abs());
        }
    }

    /// The clamp's bearing force is the negative of the tip load (statics), in global x/y.
    #[test]
    fn the_bearing_force_of_a_statically_loaded_cantilever_is_the_tip_load() {
        let force = [1.5e3, -2.5e3];
        let (fem, x) = cantilever(0.9, 3, force);
        let zero = vec![0.0; x.len()];
        let r = fem.joint_reaction(0, &x, &zero, &zero);
        // The bearing force on the ground equals the load on the beam.
        for axis in 0..2 {
            assert!((r[axis] - force[axis]).abs() < 1e-8 * 2.5e3, "{r:?}");
        }
    }

    /// The one-pass bookkeeping equals the separate methods (which compute dU/dtheta in
    /// local coordinates), with and without geometric stiffness.
    #[test]
    fn energy_terms_equal_the_separate_methods() {
        let mut mesh = benchmark_mesh(2);
        mesh.damping = RayleighDamping {
            alpha: 0.3,
            beta: 1e-4,
        };
        mesh.gravity = [0.0, -9.81];
        mesh.loads.push(crate::fem::mesh::PointLoad {
            name: "push".into(),
            beam: 1,
            position: 0.3,
            force: [20.0, -50.0],
            moment: 3.0,
        });
        for geometric_stiffening in [false, true] {
            let options = FemOptions {
                level: if geometric_stiffening {
                    ModelLevel::Stiffened
                } else {
                    ModelLevel::Linear
                },
                ..Default::default()
            };
            let mut fem = ElasticLinkage::new(&mesh, options).unwrap();
            let motions: Vec<LinkMotion> =
                [(0.3, 62.8, 0.0), (1.1, -20.0, 900.0), (2.0, 35.0, -400.0)]
                    .iter()
                    .map(
                        |&(angle, angular_velocity, angular_acceleration)| LinkMotion {
                            angle,
                            angular_velocity,
                            angular_acceleration,
                            origin_velocity: [0.5 * angle, -1.0],
                            origin_acceleration: [30.0, 10.0 * angle],
                            ..Default::default()
                        },
                    )
                    .collect();
            fem.set_configuration(&motions).unwrap();
            let n = fem.free_dofs();
            let x: Vec<f64> = (0..n).map(|i| 1e-4 * (0.7 * i as f64).sin()).collect();
            let v: Vec<f64> = (0..n).map(|i| 1e-2 * (1.3 * i as f64).cos()).collect();
            let rates = [1.0, -0.32, 0.56];
            let t = fem.energy_terms(&x, &v, &rates);
            let pairs = [
                (
                    t.strain_energy_mode_derivative,
                    fem.strain_energy_mode_derivative(&x, &rates),
                ),
                (t.damping_mode_force, fem.damping_mode_force(&x, &v, &rates)),
                (t.gravity_power, fem.gravity_power(&v)),
                (t.dissipation, fem.dissipation(&x, &v)),
                (t.elastic_power, fem.elastic_power(&x, &v)),
            ];
            for (k, (one_pass, separate)) in pairs.iter().enumerate() {
                assert!(separate.abs() > 1e-6, "term {k} vanishes: {separate}");
                assert!(
                    (one_pass - separate).abs() <= 1e-12 * separate.abs(),
                    "term {k} (geometric stiffening {geometric_stiffening}): {one_pass} vs {separate}"
                );
            }
            // The crank equation's pulls in one pass are the three functions' values, with
            // and (stiffened) without the forces' angle rate.
            let mut cases = vec![false];
            if geometric_stiffening {
                cases.push(true);
            }
            for with_rate in cases {
                if with_rate {
                    let rate = LinkMotion {
                        origin: [0.2, -0.1],
                        angle: 0.4,
                        origin_velocity: [3.0, 1.0],
                        angular_velocity: -2.0,
                        origin_acceleration: [50.0, -20.0],
                        angular_acceleration: 70.0,
                    };
                    let motion_rates = vec![rate; motions.len()];
                    fem.set_geometric_stiffness_rate(&motion_rates, 0.0, &[])
                        .unwrap();
                    assert!(fem.geometric_rate_derivative(&x).abs() > 0.0);
                }
                let [strain, damping, corotation] = fem.mode_forces(&x, &v, &rates);
                let separate = [
                    fem.strain_energy_mode_derivative(&x, &rates),
                    fem.damping_mode_force(&x, &v, &rates),
                    fem.corotation_mode_force(&x, &rates),
                ];
                assert_eq!(
                    [strain, damping, corotation],
                    separate,
                    "geometric stiffening {geometric_stiffening}, rate {with_rate}"
                );
            }
        }
    }

    /// Motions of the benchmark mesh's three bodies at angle offset `turn` [rad] and crank
    /// acceleration share `alpha` [rad/s^2] (arbitrary, consistent enough for the tests).
    fn test_motions(turn: f64, alpha: f64) -> Vec<LinkMotion> {
        [(0.3, 62.8), (1.1, -20.0), (2.0, 35.0)]
            .iter()
            .map(|&(angle, angular_velocity)| LinkMotion {
                angle: angle + turn,
                angular_velocity,
                angular_acceleration: 100.0 + alpha,
                origin_velocity: [0.5 * angle, -1.0],
                origin_acceleration: [30.0 + alpha, 10.0 * angle],
                ..Default::default()
            })
            .collect()
    }

    /// A configuration at the beams' axes of the last one (new accelerations only) solves
    /// with the factorization kept, to the bits of a model configured there afresh; a held
    /// K_G is the last configuration's in the global basis, and a configuration after the
    /// hold builds its own again.
    #[test]
    fn same_axes_reuse_the_factorization_and_a_held_geometric_stiffness_is_the_last() {
        let options = FemOptions {
            level: ModelLevel::Stiffened,
            ..Default::default()
        };
        let mut fem = ElasticLinkage::new(&benchmark_mesh(3), options).unwrap();
        assert!(fem.condensation.is_some());
        let fresh = fem.clone();
        let n = fem.free_dofs();
        let mut direct = vec![0.0; n];
        let mut again = fresh.clone();
        again.set_configuration(&test_motions(0.0, 500.0)).unwrap();
        again.kineto_static(&mut direct).unwrap();
        assert!(direct.iter().any(|&d| d != 0.0));
        // Before: the same axes (kept), other axes (factored again).
        for before in [0.0, 0.3] {
            let mut model = fresh.clone();
            model.set_configuration(&test_motions(0.0, 0.0)).unwrap();
            model.set_configuration(&test_motions(before, 0.0)).unwrap();
            model.set_configuration(&test_motions(0.0, 500.0)).unwrap();
            let mut solved = vec![0.0; n];
            model.kineto_static(&mut solved).unwrap();
            assert_eq!(solved, direct, "configured at {before} rad before");
        }
        fem.set_configuration(&test_motions(0.0, 500.0)).unwrap();
        // The hold: K_G of the last configuration turned with nothing, at a new angle.
        let last: Vec<ElementMatrix> = fem
            .elements
            .iter()
            .zip(&fem.element_stiffness)
            .map(|(el, k)| k - fem.elastic_stiffness[el.matrix])
            .collect();
        assert!(last.iter().any(|kg| kg.amax() > 0.0));
        fem.hold_geometric_stiffness(true);
        fem.set_configuration(&test_motions(0.05, 0.0)).unwrap();
        fem.hold_geometric_stiffness(false);
        for ((el, k), kg) in fem.elements.iter().zip(&fem.element_stiffness).zip(&last) {
            assert_eq!(*k, fem.elastic_stiffness[el.matrix] + kg);
        }
        fem.set_configuration(&test_motions(0.05, 0.0)).unwrap();
        let mut own = fresh.clone();
        own.set_configuration(&test_motions(0.05, 0.0)).unwrap();
        assert_eq!(fem.element_stiffness, own.element_stiffness);
        assert_ne!(
            fem.element_stiffness[0] - fem.elastic_stiffness[fem.elements[0].matrix],
            last[0]
        );
    }
}
