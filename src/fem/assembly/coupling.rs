//! Terms that couple the elastic dofs to the crank angle when the crank angle is itself an
//! unknown (torque-driven mechanism): the rigid-body mode q = dR0/dtheta of the nodal
//! positions, and the products M q, K q over all dofs.
//!
//! With d2R0 = a0 + q theta'' (a0: the rigid accelerations at theta'' = 0), the projection of
//! the full equations on q is the crank's equation of motion, since q vanishes at the ground
//! pivots and is 1 at the crank's rotation:
//! q^T M q theta'' + (M q)_f . delta'' + q^T C d(delta) + (K q)_f . delta = tau + q^T (P - M a0).

use super::{ElasticLinkage, RigidSource, gather};
use crate::fem::element::{self, ElementVector};
use crate::motion::LinkMotion;

impl ElasticLinkage {
    /// Nodal rigid velocities of all dofs for the links' motions `motions` (only their
    /// velocity fields are read): with the motions of a unit crank speed this is the rigid
    /// mode q = dR0/dtheta [m/rad, rad/rad].
    pub fn rigid_velocities(&self, motions: &[LinkMotion], out: &mut [f64]) {
        for (o, source) in out.iter_mut().zip(&self.rigid) {
            *o = match *source {
                RigidSource::Translation { link, s, axis } => motions[link].point_velocity(s)[axis],
                RigidSource::Rotation { link } => motions[link].angular_velocity,
            };
        }
    }

    /// `y = M x` over all dofs (free and constrained), lumped inertias included.
    pub fn mass_times_all(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for el in &self.elements {
            let m = &self.links[el.link].mass;
            let xe = ElementVector::from_fn(|i, _| x[el.dofs[i]]);
            let ye = m * xe;
            for (i, &d) in el.dofs.iter().enumerate() {
                y[d] += ye[i];
            }
        }
        for i in &self.inertias {
            y[i.rotation] += i.inertia * x[i.rotation];
            for &t in &i.translations {
                y[t] += i.mass * x[t];
            }
        }
    }

    /// `y = K x` over all dofs (with the geometric stiffness if enabled).
    pub fn stiffness_times_all(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for (e, el) in self.elements.iter().enumerate() {
            let k = self.stiffness_of(e);
            let xe = ElementVector::from_fn(|i, _| x[el.dofs[i]]);
            let ye = k * xe;
            for (i, &d) in el.dofs.iter().enumerate() {
                y[d] += ye[i];
            }
        }
    }

    /// Derivative of the strain energy U = 1/2 delta^T K(theta) delta with respect to the
    /// crank angle at fixed delta [N m]: sum over elements of (d phi_link / d theta) times
    /// 1/2 delta^T (dK/d phi) delta, with `link_rates[i]` = d phi_i / d theta of link i
    /// (its angular velocity per unit crank speed). K = T K0 T^T depends on the links' rigid
    /// angles; with T' = dT/dphi, 1/2 x^T K' x = (T'^T x)^T K0 (T^T x), and per node
    /// T'^T x = (v_local, -u_local, 0). This is the generalized force that the strain energy
    /// exerts on the crank (the geometric stiffness is left out, like in the strain energy).
    pub fn strain_energy_angle_derivative(&self, x: &[f64], link_rates: &[f64]) -> f64 {
        let mut total = 0.0;
        for el in &self.elements {
            let rate = link_rates[el.link];
            if rate == 0.0 {
                continue;
            }
            let link = &self.links[el.link];
            let xe = gather(x, &el.dofs);
            let local = element::to_local_dofs(&xe, self.link_motion[el.link].angle);
            let turned = ElementVector::from_fn(|i, _| match i % 3 {
                0 => local[i + 1],
                1 => -local[i - 1],
                _ => 0.0,
            });
            total += rate * turned.dot(&(link.local_stiffness * local));
        }
        total
    }

    /// Positions of the nodes of link `link` along its length, rigid plus `scale` times the
    /// elastic displacement `x` (free dofs) [m]: 2 n + 1 points for n elements, from the
    /// first joint to the second.
    pub fn link_shape(&self, link: usize, x: &[f64], scale: f64) -> Vec<[f64; 2]> {
        let data = &self.links[link];
        let motion = &self.link_motion[link];
        let half = data.element_length / 2.0;
        let mut points = Vec::with_capacity(2 * data.elements + 1);
        for e in 0..data.elements {
            let el = &self.elements[data.first_element + e];
            for n in 0..3 {
                if e > 0 && n == 0 {
                    continue;
                }
                let rigid = motion.point_position((2 * e + n) as f64 * half);
                let elastic = |axis: usize| {
                    let d = el.dofs[3 * n + axis];
                    if d < self.free { x[d] } else { 0.0 }
                };
                points.push([rigid[0] + scale * elastic(0), rigid[1] + scale * elastic(1)]);
            }
        }
        points
    }

    /// The load P - M d2(R0) over all dofs [N, N m].
    pub fn load_all(&self) -> &[f64] {
        &self.load
    }

    /// All-dof id of the crank's prescribed rotation.
    pub fn crank_rotation_dof(&self) -> usize {
        self.crank_rotation
    }
}
