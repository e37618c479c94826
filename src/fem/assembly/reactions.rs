//! Joint reaction forces (bearing loads) from the element forces of one side of a joint.
//!
//! The full equation on all dofs, `M (d2R0 + a) + C v + K x = P + R`, holds element by
//! element with the forces the element's nodes receive from what it is joined to: for element
//! e, `f_e = M_e (d2R0 + a)_e + alpha M_e v_e + beta K_e (v_e - omega_e J x_e) + K_e x_e - P_e`
//! (inertial, damping and elastic forces minus the element's own external loads: gravity and
//! point loads on it) is the force its nodes exert on it. Summed over the elements of one body
//! that touch a joint's shared translations, the forces between the body's own elements cancel
//! and what is left is the force that the joint exerts on that body.
//!
//! - A joint between bodies ([`JointKind::Revolute`], [`JointKind::Weld`]): the force the joint
//!   (the pin) exerts on the body of the joint's first node, in the global frame \[N\]. A mass
//!   lumped at the joint ([`crate::fem::mesh::NodeInertia`]) is the pin's own: the force on the
//!   other body of a two-body joint is the negative of this one plus `m (g - a)` of the pin's
//!   mass m at its acceleration a (with no lumped mass, simply the negative).
//! - A joint to the ground ([`JointKind::GroundPivot`], [`JointKind::GroundGuide`]): the bearing
//!   force, what the mechanism exerts on the ground there, `-sum_d R_d e_d` over the
//!   constrained translations d of the node (both at a pivot, the one across a guide) with
//!   their global directions e_d and the reactions R_d of
//!   [`ElasticLinkage::constrained_reaction`] (lumped masses at the node included: a pivot
//!   carries the weight of a mass lumped on it).
//!
//! These are outputs, computed on demand (nothing here runs in a time step).

use super::{ElasticLinkage, ElementData, NodeDofs, from_node_bases, gather, objective};
use crate::fem::element::ElementVector;
use crate::fem::mesh::{Joint, JointKind};

/// What a joint's reaction sums.
#[derive(Debug, Clone)]
pub(super) enum JointForces {
    /// To the ground: the constrained translations (all-dof id, global unit direction).
    Ground(Vec<(usize, [f64; 2])>),
    /// Between bodies: (element, node 0..3 of the element) of the first node's body's
    /// elements at the joint's shared translations.
    Pin(Vec<(usize, usize)>),
}

impl JointForces {
    /// The sums of `joint`, whose first node has the dofs `first` and lies on body `body`.
    pub(super) fn new(
        joint: &Joint,
        first: NodeDofs,
        body: usize,
        elements: &[ElementData],
        free: usize,
    ) -> Self {
        match joint.kind {
            JointKind::GroundPivot | JointKind::GroundGuide { .. } => {
                let [c, s] = first.basis.unwrap_or([1.0, 0.0]);
                let directions = [[c, s], [-s, c]];
                JointForces::Ground(
                    first
                        .translations
                        .iter()
                        .zip(directions)
                        .filter(|(d, _)| **d >= free)
                        .map(|(d, e)| (*d, e))
                        .collect(),
                )
            }
            JointKind::Revolute | JointKind::Weld => JointForces::Pin(
                elements
                    .iter()
                    .enumerate()
                    .filter(|(_, el)| el.body == body)
                    .flat_map(|(e, el)| {
                        (0..3)
                            .filter(move |&n| el.dofs[3 * n] == first.translations[0])
                            .map(move |n| (e, n))
                    })
                    .collect(),
            ),
        }
    }
}

impl ElasticLinkage {
    /// Number of elements of the mesh.
    pub fn element_count(&self) -> usize {
        self.elements.len()
    }

    /// The nodal forces that element `element`'s nodes exert on it at the elastic state
    /// (x, v, a) on the free dofs: `M_e (d2R0 + a)_e + alpha M_e v_e + beta K_e (v_e - omega_e
    /// J x_e) + K_e x_e - P_e` (see the module doc), translations in the global frame, in
    /// element dof order (u1, v1, psi1, .., psi3) [N, N m].
    pub fn element_force(&self, element: usize, x: &[f64], v: &[f64], a: &[f64]) -> ElementVector {
        let el = &self.elements[element];
        let (alpha, beta) = (self.damping.alpha, self.damping.beta);
        let xe = gather(x, &el.dofs);
        let ve = gather(v, &el.dofs);
        let acceleration = ElementVector::from_fn(|i, _| {
            let d = el.dofs[i];
            self.rigid_acceleration[d] + if d < self.free { a[d] } else { 0.0 }
        });
        let k = self.stiffness_of(element);
        let exact = self.options.exact();
        let mut f = if exact {
            // The exact elastic and damping forces, in the element's dofs as the rest.
            let mut totals = super::ExactTotals::default();
            let internal = self.exact_element_force(element, x, Some(v), &mut totals);
            self.masses[el.matrix] * (acceleration + ve * alpha) + internal
                - self.gravity_loads[el.matrix]
        } else {
            self.masses[el.matrix] * (acceleration + ve * alpha) + k * (xe + ve * beta)
                - self.gravity_loads[el.matrix]
        };
        if beta != 0.0 && !exact {
            let omega = self.body_motion[el.body].angular_velocity;
            if omega != 0.0 {
                f -= k * objective::turned(&xe) * (beta * omega);
            }
        }
        for p in self.point_loads.iter().filter(|p| p.element == element) {
            f -= p.nodal;
        }
        match &el.bases {
            None => f,
            Some(bases) => from_node_bases(&f, bases),
        }
    }

    /// The force the mesh's joint `joint` transmits at the elastic state (x, v, a) on the free
    /// dofs, in the global frame \[N\]: at a joint to the ground the bearing force on the ground,
    /// at a joint between bodies the force on the body of its first node (module doc).
    pub fn joint_reaction(&self, joint: usize, x: &[f64], v: &[f64], a: &[f64]) -> [f64; 2] {
        let mut force = [0.0; 2];
        match &self.joint_forces[joint] {
            JointForces::Ground(dofs) => {
                for &(d, e) in dofs {
                    let r = self.constrained_reaction(d, x, v, a);
                    force[0] -= r * e[0];
                    force[1] -= r * e[1];
                }
            }
            JointForces::Pin(rows) => {
                for &(e, n) in rows {
                    let f = self.element_force(e, x, v, a);
                    force[0] += f[3 * n];
                    force[1] += f[3 * n + 1];
                }
            }
        }
        force
    }

    /// Rigid-body accelerations d2R0 of all dofs at the current configuration (translations
    /// in each node's basis) [m/s^2, rad/s^2].
    pub fn rigid_accelerations(&self) -> &[f64] {
        &self.rigid_acceleration
    }
}
