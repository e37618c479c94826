//! Assembly of a mechanism's elastic model: the mesh, the dof numbering, the constant mass
//! matrix, the configuration-dependent stiffness K(theta) = sum T K0 T^T (+ K_G), the load
//! P - M d2(R0), the reactions at constrained dofs (the crank torque among them) and the
//! derived outputs at probes.
//!
//! Dofs: every node has translations (u, v) in global coordinates; links meeting at a
//! revolute joint share the joint node's translations, while each link keeps its own section
//! rotation psi there. A ground pivot fixes (u, v); the crank's rotation at its pivot is
//! prescribed (elastic psi = 0), so the reaction there is the driving torque. Free dofs are
//! numbered first (in a reverse Cuthill-McKee order that keeps the matrices banded), the
//! constrained ones after them.

mod coupling;
mod objective;

use nalgebra::SMatrix;

use super::element::{self, BeamProperties, ElementMatrix, ElementVector, ShearIntegration};
use super::skyline::{SkylineError, SkylineMatrix, SkylinePattern, reverse_cuthill_mckee};
use super::sparse::SymmetricSparse;
use crate::mechanism::{Damping, Mechanism};
use crate::motion::LinkMotion;

/// Errors of the finite-element model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FemError {
    #[error(
        "the system matrix is not positive definite (pivot {pivot:e} at dof {dof}): the mesh or parameters make the structure singular or unstable"
    )]
    SingularSystem { dof: usize, pivot: f64 },
    #[error("expected motions of {expected} links, got {got}")]
    WrongLinkCount { expected: usize, got: usize },
    #[error("eigenvalue problem failed: {0}")]
    Eigen(String),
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

/// Modelling options.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FemOptions {
    /// Integration of the shear term (reduced: locking-free, the default).
    pub shear_integration: ShearIntegration,
    /// Add the geometric stiffness of the kineto-static axial forces.
    pub geometric_stiffening: bool,
}

/// Where the rigid-body motion of a dof comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum RigidSource {
    /// Component `axis` (0: X, 1: Y) of the point at distance `s` [m] along link `link`.
    Translation { link: usize, s: f64, axis: usize },
    /// Rotation of link `link`.
    Rotation { link: usize },
}

#[derive(Debug, Clone)]
struct LinkData {
    name: String,
    elements: usize,
    element_length: f64,
    first_element: usize,
    youngs_modulus: f64,
    outer_fibre: f64,
    properties: BeamProperties,
    local_stiffness: ElementMatrix,
    mass: ElementMatrix,
    /// Consistent gravity load of one element [N, N m].
    gravity_load: ElementVector,
    /// All-dof ids of the translations of the link's two joints.
    joint_translations: [[usize; 2]; 2],
}

#[derive(Debug, Clone)]
struct ElementData {
    link: usize,
    /// All-dof ids in element order (u1, v1, psi1, u2, v2, psi2, u3, v3, psi3).
    dofs: [usize; 9],
    /// The entries the element adds to the skyline values: (value slot, index of the
    /// element matrix entry in its column-major storage), for the free-dof pairs on or above
    /// the diagonal.
    slots: Vec<(u32, u32)>,
}

#[derive(Debug, Clone)]
struct LumpedInertia {
    rotation: usize,
    translations: [usize; 2],
    inertia: f64,
    mass: f64,
}

/// Outputs at a point of a link.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ProbeResult {
    /// Elastic displacement of the point relative to the chord through the link's deformed
    /// ends, along the link's local y [m].
    pub deflection: f64,
    /// Bending curvature dpsi/dx [1/m].
    pub curvature: f64,
    /// Bending moment EI dpsi/dx [N m].
    pub bending_moment: f64,
    /// Outer-fibre bending stress E c dpsi/dx, > 0 for tension in the fibre on the -y side [Pa].
    pub stress: f64,
    /// Axial force EA du/dx, tension positive [N].
    pub axial_force: f64,
}

/// The element sums of the energy bookkeeping, see [`ElasticLinkage::energy_terms`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyTerms {
    /// dU/dtheta at fixed delta [N m].
    pub strain_energy_angle_derivative: f64,
    /// The damping's pull on the crank [N m].
    pub damping_pull: f64,
    /// Power of the external loads [W].
    pub gravity_power: f64,
    /// Dissipated power of the damping [W].
    pub dissipation: f64,
    /// w^T K delta [W].
    pub elastic_power: f64,
}

/// The elastic model of a mechanism at its current configuration.
#[derive(Debug, Clone)]
pub struct ElasticLinkage {
    links: Vec<LinkData>,
    elements: Vec<ElementData>,
    inertias: Vec<LumpedInertia>,
    rigid: Vec<RigidSource>,
    free: usize,
    /// All-dof id of the prescribed crank rotation.
    crank_rotation: usize,
    /// All-dof ids of the translations of each joint.
    joint_dofs: Vec<[usize; 2]>,
    gravity: [f64; 2],
    damping: Damping,
    options: FemOptions,
    mass: SkylineMatrix,
    /// The nonzeros of `mass`, for its products.
    mass_entries: SymmetricSparse,
    /// Elements touching each constrained dof (index = all-dof id - free).
    constrained_elements: Vec<Vec<usize>>,
    // Configuration-dependent data.
    link_motion: Vec<LinkMotion>,
    /// (cos, sin) of each link's angle.
    link_axis: Vec<[f64; 2]>,
    link_stiffness: Vec<ElementMatrix>,
    element_stiffness: Vec<ElementMatrix>,
    rigid_velocity: Vec<f64>,
    rigid_acceleration: Vec<f64>,
    /// P - M d2(R0) on all dofs [N, N m].
    load: Vec<f64>,
    static_matrix: SkylineMatrix,
    static_solution: Vec<f64>,
}

impl ElasticLinkage {
    /// Meshes a validated mechanism.
    pub fn new(mechanism: &Mechanism, options: FemOptions) -> Result<Self, FemError> {
        let driver = mechanism.driver_index();
        let joint_count = mechanism.joints.len();
        // Provisional ids: every dof gets an id; `fixed` marks the constrained ones.
        let mut rigid = Vec::new();
        let mut fixed = Vec::new();
        let mut joint_dofs = vec![[usize::MAX; 2]; joint_count];
        // Joint translations, from the first link that uses the joint.
        for (j, joint) in mechanism.joints.iter().enumerate() {
            let (link, end) = mechanism
                .links
                .iter()
                .enumerate()
                .find_map(|(i, l)| {
                    l.joints
                        .iter()
                        .position(|n| n == &joint.name)
                        .map(|e| (i, e))
                })
                .expect("validated: every joint is on a link");
            let s = if end == 0 {
                0.0
            } else {
                mechanism.links[link].length
            };
            for (axis, dof) in joint_dofs[j].iter_mut().enumerate() {
                *dof = rigid.len();
                rigid.push(RigidSource::Translation { link, s, axis });
                fixed.push(joint.ground.is_some());
            }
        }
        let mut links = Vec::with_capacity(mechanism.links.len());
        let mut element_dofs: Vec<[usize; 9]> = Vec::new();
        let mut element_link = Vec::new();
        let mut crank_rotation = usize::MAX;
        for (i, link) in mechanism.links.iter().enumerate() {
            let material = mechanism.link_material(i);
            let section = mechanism.link_section(i);
            let properties = BeamProperties {
                axial_stiffness: material.youngs_modulus * section.area,
                bending_stiffness: material.youngs_modulus * section.second_moment,
                shear_stiffness: section.shear_correction * material.shear_modulus * section.area,
                mass_per_length: material.density * section.area,
                rotary_inertia_per_length: material.density * section.second_moment,
            };
            let ne = link.elements;
            let nodes = 2 * ne + 1;
            let h = link.length / (2 * ne) as f64;
            let ends = mechanism.link_joints(i);
            let mut translation = Vec::with_capacity(nodes);
            let mut rotation = Vec::with_capacity(nodes);
            for k in 0..nodes {
                let s = k as f64 * h;
                let t = if k == 0 {
                    joint_dofs[ends[0]]
                } else if k == nodes - 1 {
                    joint_dofs[ends[1]]
                } else {
                    let ids = [rigid.len(), rigid.len() + 1];
                    for axis in 0..2 {
                        rigid.push(RigidSource::Translation { link: i, s, axis });
                        fixed.push(false);
                    }
                    ids
                };
                translation.push(t);
                let r = rigid.len();
                rigid.push(RigidSource::Rotation { link: i });
                let prescribed = i == driver && k == 0;
                fixed.push(prescribed);
                if prescribed {
                    crank_rotation = r;
                }
                rotation.push(r);
            }
            let first_element = element_dofs.len();
            for e in 0..ne {
                let mut dofs = [0; 9];
                for n in 0..3 {
                    let k = 2 * e + n;
                    dofs[3 * n] = translation[k][0];
                    dofs[3 * n + 1] = translation[k][1];
                    dofs[3 * n + 2] = rotation[k];
                }
                element_dofs.push(dofs);
                element_link.push(i);
            }
            let le = link.length / ne as f64;
            let mass = element::mass(&properties, le);
            let q = [
                properties.mass_per_length * mechanism.gravity[0],
                properties.mass_per_length * mechanism.gravity[1],
                0.0,
            ];
            links.push(LinkData {
                name: link.name.clone(),
                elements: ne,
                element_length: le,
                first_element,
                youngs_modulus: material.youngs_modulus,
                outer_fibre: section.outer_fibre,
                properties,
                local_stiffness: element::local_stiffness(
                    &properties,
                    le,
                    options.shear_integration,
                ),
                mass,
                gravity_load: element::consistent_load(le, q),
                joint_translations: [joint_dofs[ends[0]], joint_dofs[ends[1]]],
            });
        }
        // Number the free dofs (bandwidth-reducing) first, the constrained after them.
        let provisional_free: Vec<usize> = {
            let mut next = 0;
            fixed
                .iter()
                .map(|&f| {
                    if f {
                        usize::MAX
                    } else {
                        next += 1;
                        next - 1
                    }
                })
                .collect()
        };
        let free = provisional_free
            .iter()
            .filter(|&&i| i != usize::MAX)
            .count();
        let groups: Vec<Vec<usize>> = element_dofs
            .iter()
            .map(|d| {
                d.iter()
                    .map(|&id| provisional_free[id])
                    .filter(|&i| i != usize::MAX)
                    .collect()
            })
            .collect();
        let order = reverse_cuthill_mckee(free, groups.iter().map(|g| g.as_slice()));
        let mut new_id = vec![0usize; rigid.len()];
        let mut next_fixed = free;
        for (id, &f) in fixed.iter().enumerate() {
            new_id[id] = if f {
                next_fixed += 1;
                next_fixed - 1
            } else {
                order[provisional_free[id]]
            };
        }
        let mut renumbered = vec![RigidSource::Rotation { link: 0 }; rigid.len()];
        for (id, r) in rigid.iter().enumerate() {
            renumbered[new_id[id]] = *r;
        }
        for d in &mut element_dofs {
            for id in d.iter_mut() {
                *id = new_id[*id];
            }
        }
        for j in &mut joint_dofs {
            for id in j.iter_mut() {
                *id = new_id[*id];
            }
        }
        for l in &mut links {
            for j in &mut l.joint_translations {
                for id in j.iter_mut() {
                    *id = new_id[*id];
                }
            }
        }
        let crank_rotation = new_id[crank_rotation];
        let free_groups: Vec<Vec<usize>> = element_dofs
            .iter()
            .map(|d| d.iter().copied().filter(|&i| i < free).collect())
            .collect();
        let pattern = SkylinePattern::from_groups(free, free_groups.iter().map(|g| g.as_slice()));
        let template = SkylineMatrix::new(pattern);
        let elements: Vec<ElementData> = element_dofs
            .iter()
            .zip(&element_link)
            .map(|(dofs, &link)| ElementData {
                link,
                dofs: *dofs,
                slots: slots_of(&template, dofs, free),
            })
            .collect();
        // Lumped inertias.
        let mut inertias = Vec::new();
        for inertia in &mechanism.inertias {
            let link = mechanism.link_index(&inertia.link).expect("validated");
            let joint = mechanism.joint_index(&inertia.joint).expect("validated");
            let end = mechanism.links[link]
                .joints
                .iter()
                .position(|n| n == &inertia.joint)
                .expect("validated");
            let data = &links[link];
            let element =
                &elements[data.first_element + if end == 0 { 0 } else { data.elements - 1 }];
            let rotation = element.dofs[if end == 0 { 2 } else { 8 }];
            inertias.push(LumpedInertia {
                rotation,
                translations: joint_dofs[joint],
                inertia: inertia.inertia,
                mass: inertia.mass,
            });
        }
        let total = renumbered.len();
        let mut constrained_elements = vec![Vec::new(); total - free];
        for (e, el) in elements.iter().enumerate() {
            for &d in &el.dofs {
                if d >= free && !constrained_elements[d - free].contains(&e) {
                    constrained_elements[d - free].push(e);
                }
            }
        }
        let mut model = ElasticLinkage {
            link_stiffness: links.iter().map(|l| l.local_stiffness).collect(),
            element_stiffness: if options.geometric_stiffening {
                vec![ElementMatrix::zeros(); elements.len()]
            } else {
                Vec::new()
            },
            link_motion: vec![LinkMotion::default(); links.len()],
            link_axis: vec![[1.0, 0.0]; links.len()],
            links,
            elements,
            inertias,
            rigid: renumbered,
            free,
            crank_rotation,
            joint_dofs,
            gravity: mechanism.gravity,
            damping: mechanism.damping,
            options,
            mass: template.clone(),
            mass_entries: SymmetricSparse::default(),
            constrained_elements,
            rigid_velocity: vec![0.0; total],
            rigid_acceleration: vec![0.0; total],
            load: vec![0.0; total],
            static_matrix: template,
            static_solution: vec![0.0; free],
        };
        model.assemble_mass();
        Ok(model)
    }

    fn assemble_mass(&mut self) {
        let values = self.mass.values_mut();
        values.iter_mut().for_each(|v| *v = 0.0);
        for el in &self.elements {
            scatter(values, &el.slots, &self.links[el.link].mass, 1.0);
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
    pub fn damping(&self) -> Damping {
        self.damping
    }

    /// Sets the Rayleigh damping coefficients (alpha [1/s], beta [s]).
    pub fn set_damping(&mut self, damping: Damping) {
        self.damping = damping;
    }

    /// The modelling options.
    pub fn options(&self) -> FemOptions {
        self.options
    }

    /// The constant mass matrix on the free dofs (with the lumped inertias).
    pub fn mass(&self) -> &SkylineMatrix {
        &self.mass
    }

    /// `y = M x` on the free dofs, over the nonzeros of M only.
    pub fn mass_times(&self, x: &[f64], y: &mut [f64]) {
        self.mass_entries.mul_vec(x, y);
    }

    /// The links' rigid motions of the current configuration.
    pub fn link_motions(&self) -> &[LinkMotion] {
        &self.link_motion
    }

    /// Moves the model to a configuration: K(theta) from the links' angles, the rigid nodal
    /// velocities and accelerations, the load P - M d2(R0), and (with geometric stiffening)
    /// the kineto-static axial forces and their geometric stiffness.
    pub fn set_configuration(&mut self, motions: &[LinkMotion]) -> Result<(), FemError> {
        if motions.len() != self.links.len() {
            return Err(FemError::WrongLinkCount {
                expected: self.links.len(),
                got: motions.len(),
            });
        }
        self.link_motion.copy_from_slice(motions);
        for (i, link) in self.links.iter().enumerate() {
            let (s, c) = motions[i].angle.sin_cos();
            element::to_global_symmetric(
                &link.local_stiffness,
                (s, c),
                &mut self.link_stiffness[i],
            );
            self.link_axis[i] = [c, s];
        }
        for (id, source) in self.rigid.iter().enumerate() {
            let (v, a) = match *source {
                RigidSource::Translation { link, s, axis } => {
                    // LinkMotion::point_velocity / point_acceleration with the cached axis.
                    let m = &motions[link];
                    let [c, sn] = self.link_axis[link];
                    let (e, n) = ([c, sn], [-sn, c]);
                    let (w, al) = (m.angular_velocity, m.angular_acceleration);
                    (
                        m.origin_velocity[axis] + w * s * n[axis],
                        m.origin_acceleration[axis] + s * (al * n[axis] - w * w * e[axis]),
                    )
                }
                RigidSource::Rotation { link } => (
                    motions[link].angular_velocity,
                    motions[link].angular_acceleration,
                ),
            };
            self.rigid_velocity[id] = v;
            self.rigid_acceleration[id] = a;
        }
        self.load.iter_mut().for_each(|f| *f = 0.0);
        for el in &self.elements {
            let link = &self.links[el.link];
            let acc = ElementVector::from_fn(|i, _| self.rigid_acceleration[el.dofs[i]]);
            let f = link.gravity_load - link.mass * acc;
            for (i, &d) in el.dofs.iter().enumerate() {
                self.load[d] += f[i];
            }
        }
        for i in &self.inertias {
            self.load[i.rotation] -= i.inertia * self.rigid_acceleration[i.rotation];
            for axis in 0..2 {
                let t = i.translations[axis];
                self.load[t] += i.mass * (self.gravity[axis] - self.rigid_acceleration[t]);
            }
        }
        if self.options.geometric_stiffening {
            self.update_geometric_stiffness()?;
        }
        Ok(())
    }

    /// Kineto-static solution K d = P - M d2(R0) at the current configuration (without
    /// geometric stiffness) into `out` (free dofs) [m, rad].
    pub fn kineto_static(&mut self, out: &mut [f64]) -> Result<(), FemError> {
        out.copy_from_slice(&self.load[..self.free]);
        self.stiffness_solve(out)
    }

    /// Static response [K(theta) + K_G] d = P - M d2(R0) of the system the integrators march
    /// (the kineto-static solution when geometric stiffening is off) into `out` (free dofs)
    /// [m, rad].
    pub fn static_response(&mut self, out: &mut [f64]) -> Result<(), FemError> {
        if !self.options.geometric_stiffening {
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
            scatter(values, &el.slots, &self.link_stiffness[el.link], 1.0);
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

    fn update_geometric_stiffness(&mut self) -> Result<(), FemError> {
        let mut d = std::mem::take(&mut self.static_solution);
        let result = self.kineto_static(&mut d);
        self.static_solution = d;
        result?;
        for (e, el) in self.elements.iter().enumerate() {
            let link = &self.links[el.link];
            let angle = self.link_motion[el.link].angle;
            let local = element::to_local_dofs(&gather(&self.static_solution, &el.dofs), angle);
            let ea = link.properties.axial_stiffness;
            let n0 = ea * element::strains(link.element_length, &local, -1.0).axial_strain;
            let n1 = ea * element::strains(link.element_length, &local, 1.0).axial_strain;
            let kg = element::geometric_stiffness_local(link.element_length, [n0, n1]);
            let [c, s] = self.link_axis[el.link];
            element::to_global_symmetric(
                &(link.local_stiffness + kg),
                (s, c),
                &mut self.element_stiffness[e],
            );
        }
        Ok(())
    }

    fn stiffness_of(&self, element: usize) -> &ElementMatrix {
        if self.options.geometric_stiffening {
            &self.element_stiffness[element]
        } else {
            &self.link_stiffness[self.elements[element].link]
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
            scatter(values, &el.slots, &self.link_stiffness[el.link], 1.0);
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

    /// Driving torque the driver applies to the crank, counter-clockwise positive [N m].
    pub fn crank_torque(&self, x: &[f64], v: &[f64], a: &[f64]) -> f64 {
        self.reaction(self.crank_rotation, x, v, a)
    }

    /// Generalized force R at the constrained dof `dof` that holds the equation
    /// M (d2R0 + a) + C v + K x = P + R for the elastic state (x, v, a) on the free dofs.
    fn reaction(&self, dof: usize, x: &[f64], v: &[f64], a: &[f64]) -> f64 {
        let (alpha, beta) = (self.damping.alpha, self.damping.beta);
        // The rigid inertia of this row (and of lumped inertias on it) is inside the load.
        let mut r = -self.load[dof];
        for &e in &self.constrained_elements[dof - self.free] {
            let el = &self.elements[e];
            let k = self.stiffness_of(e);
            let m = &self.links[el.link].mass;
            let row = el
                .dofs
                .iter()
                .position(|&d| d == dof)
                .expect("element touches dof");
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

    /// Outputs at the point at fraction `position` (0..1) of link `link`'s length, for the
    /// elastic displacements `x` on the free dofs.
    pub fn probe(&self, link: usize, position: f64, x: &[f64]) -> ProbeResult {
        let data = &self.links[link];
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
        let angle = self.link_motion[link].angle;
        let normal = self.link_motion[link].normal();
        let mut result = ProbeResult::default();
        let weight = 1.0 / candidates.len() as f64;
        let mut translation = [0.0; 2];
        for &(e, r) in candidates {
            let el = &self.elements[data.first_element + e];
            let global = gather(x, &el.dofs);
            let local = element::to_local_dofs(&global, angle);
            let strains = element::strains(data.element_length, &local, r);
            result.curvature += weight * strains.curvature;
            result.axial_force += weight * data.properties.axial_stiffness * strains.axial_strain;
            let n = element::shape_functions(r);
            for axis in 0..2 {
                translation[axis] +=
                    weight * (0..3).map(|i| n[i] * global[3 * i + axis]).sum::<f64>();
            }
        }
        let end = |j: usize, axis: usize| {
            let d = data.joint_translations[j][axis];
            if d < self.free { x[d] } else { 0.0 }
        };
        let s = position.clamp(0.0, 1.0);
        let chord = [
            (1.0 - s) * end(0, 0) + s * end(1, 0),
            (1.0 - s) * end(0, 1) + s * end(1, 1),
        ];
        result.deflection =
            normal[0] * (translation[0] - chord[0]) + normal[1] * (translation[1] - chord[1]);
        result.bending_moment = data.properties.bending_stiffness * result.curvature;
        result.stress = data.youngs_modulus * data.outer_fibre * result.curvature;
        result
    }

    /// Index of the named link.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Elastic displacement of joint `joint` [m] (zero at ground pivots).
    pub fn joint_displacement(&self, joint: usize, x: &[f64]) -> [f64; 2] {
        let d = self.joint_dofs[joint];
        let get = |id: usize| if id < self.free { x[id] } else { 0.0 };
        [get(d[0]), get(d[1])]
    }

    /// Kinetic energy of the whole motion, rigid plus elastic, 1/2 w^T M w with
    /// w = d(R0) + d(delta) [J].
    pub fn kinetic_energy(&self, v: &[f64]) -> f64 {
        let w = |d: usize| self.rigid_velocity[d] + if d < self.free { v[d] } else { 0.0 };
        let mut energy = 0.0;
        for el in &self.elements {
            let we = ElementVector::from_fn(|i, _| w(el.dofs[i]));
            energy += 0.5 * we.dot(&(self.links[el.link].mass * we));
        }
        for i in &self.inertias {
            energy += 0.5 * i.inertia * w(i.rotation).powi(2);
            energy += 0.5 * i.mass * (w(i.translations[0]).powi(2) + w(i.translations[1]).powi(2));
        }
        energy
    }

    /// Power of the elastic forces on the total motion, w^T K delta [W] (equal to
    /// d(delta)^T K delta without geometric stiffness, since K d(R0) = 0).
    pub fn elastic_power(&self, x: &[f64], v: &[f64]) -> f64 {
        let w = |d: usize| self.rigid_velocity[d] + if d < self.free { v[d] } else { 0.0 };
        let mut power = 0.0;
        for (e, el) in self.elements.iter().enumerate() {
            let we = ElementVector::from_fn(|i, _| w(el.dofs[i]));
            power += we.dot(&(self.stiffness_of(e) * gather(x, &el.dofs)));
        }
        power
    }

    /// Strain energy 1/2 x^T K x (without the geometric stiffness) [J].
    pub fn strain_energy(&self, x: &[f64]) -> f64 {
        let mut energy = 0.0;
        for el in &self.elements {
            let xe = gather(x, &el.dofs);
            energy += 0.5 * xe.dot(&(self.link_stiffness[el.link] * xe));
        }
        energy
    }

    /// Power of the external loads (gravity) P on the total nodal velocity, P . w with
    /// w = d(R0) + d(delta) on all dofs [W].
    pub fn gravity_power(&self, v: &[f64]) -> f64 {
        let mut power = 0.0;
        if self.gravity == [0.0, 0.0] {
            return 0.0;
        }
        let w = |d: usize| self.rigid_velocity[d] + if d < self.free { v[d] } else { 0.0 };
        for el in &self.elements {
            let link = &self.links[el.link];
            for (i, &d) in el.dofs.iter().enumerate() {
                power += link.gravity_load[i] * w(d);
            }
        }
        for i in &self.inertias {
            for axis in 0..2 {
                power += i.mass * self.gravity[axis] * w(i.translations[axis]);
            }
        }
        power
    }

    /// The element sums of the energy bookkeeping in one pass, each equal to its own method:
    /// [`ElasticLinkage::strain_energy_angle_derivative`], [`ElasticLinkage::damping_pull`],
    /// [`ElasticLinkage::gravity_power`], [`ElasticLinkage::dissipation`] and
    /// [`ElasticLinkage::elastic_power`] at displacement `x` and velocity `v` (free dofs).
    pub fn energy_terms(&self, x: &[f64], v: &[f64], link_rates: &[f64]) -> EnergyTerms {
        let (alpha, beta) = (self.damping.alpha, self.damping.beta);
        let gravity = self.gravity != [0.0, 0.0];
        let w = |d: usize| self.rigid_velocity[d] + if d < self.free { v[d] } else { 0.0 };
        let elastic = |d: usize| if d < self.free { v[d] } else { 0.0 };
        let (mut angle_derivative, mut pull, mut gravity_power, mut dissipation, mut power) =
            (0.0, 0.0, 0.0, 0.0, 0.0);
        for (e, el) in self.elements.iter().enumerate() {
            let link = &self.links[el.link];
            let k = self.stiffness_of(e);
            let xe = gather(x, &el.dofs);
            let ve = gather(v, &el.dofs);
            let we = ElementVector::from_fn(|i, _| w(el.dofs[i]));
            let rate = link_rates[el.link];
            let kx = k * xe;
            let jx = objective::turned(&xe);
            if rate != 0.0 {
                // d/dphi of 1/2 w^T K0 w with w = T^T x: (dT^T/dphi x)^T K0 T^T x
                // = -(J x)^T K_elastic x (T commutes with the quarter turn J).
                let elastic_kx = if self.options.geometric_stiffening {
                    self.link_stiffness[el.link] * xe
                } else {
                    kx
                };
                angle_derivative -= rate * jx.dot(&elastic_kx);
            }
            if gravity {
                for (i, &d) in el.dofs.iter().enumerate() {
                    gravity_power += link.gravity_load[i] * w(d);
                }
            }
            if alpha != 0.0 {
                dissipation += alpha * we.dot(&(link.mass * ve));
            }
            if beta != 0.0 {
                let omega = self.link_motion[el.link].angular_velocity;
                let strain_rate = ve - jx * omega;
                let k_strain_rate = k * strain_rate;
                dissipation += beta * strain_rate.dot(&k_strain_rate);
                if rate != 0.0 {
                    pull -= rate * jx.dot(&k_strain_rate);
                }
            }
            power += we.dot(&kx);
        }
        for i in &self.inertias {
            if gravity {
                for axis in 0..2 {
                    gravity_power += i.mass * self.gravity[axis] * w(i.translations[axis]);
                }
            }
            dissipation += alpha * i.inertia * w(i.rotation) * elastic(i.rotation);
            for &t in &i.translations {
                dissipation += alpha * i.mass * w(t) * elastic(t);
            }
        }
        EnergyTerms {
            strain_energy_angle_derivative: angle_derivative,
            damping_pull: if beta == 0.0 { 0.0 } else { beta * pull },
            gravity_power,
            dissipation,
            elastic_power: power,
        }
    }

    /// Dense matrices (M, K) on the free dofs, for eigen-analysis and tests.
    pub fn dense_matrices(&self) -> (nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>) {
        let n = self.free;
        let mut m = nalgebra::DMatrix::zeros(n, n);
        let mut k = nalgebra::DMatrix::zeros(n, n);
        for (e, el) in self.elements.iter().enumerate() {
            let ke = self.stiffness_of(e);
            let me = &self.links[el.link].mass;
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
    use crate::mechanism::{Damping, Mechanism};
    use crate::motion::LinkMotion;

    /// The one-pass bookkeeping equals the separate methods (which compute dU/dtheta in
    /// local coordinates), with and without geometric stiffness.
    #[test]
    fn energy_terms_equal_the_separate_methods() {
        let mut mechanism = Mechanism::four_bar_benchmark();
        mechanism.set_elements_per_link(2);
        mechanism.damping = Damping {
            alpha: 0.3,
            beta: 1e-4,
        };
        mechanism.gravity = [0.0, -9.81];
        for geometric_stiffening in [false, true] {
            let options = FemOptions {
                geometric_stiffening,
                ..Default::default()
            };
            let mut fem = ElasticLinkage::new(&mechanism, options).unwrap();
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
                    t.strain_energy_angle_derivative,
                    fem.strain_energy_angle_derivative(&x, &rates),
                ),
                (t.damping_pull, fem.damping_pull(&x, &v, &rates)),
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
        }
    }
}
