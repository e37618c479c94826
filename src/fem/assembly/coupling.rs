//! Terms that couple the elastic dofs to a generalized coordinate theta of the rigid motion
//! when it is itself an unknown (a mechanism driven by a force): the rigid-body mode
//! q = dR0/dtheta of the nodal positions, the products M q, K q over all dofs, and the
//! derivative of the strain energy along the mode.
//!
//! With d2R0 = a0 + q theta'' (a0: the rigid accelerations at theta'' = 0), the projection of
//! the full equations on q is theta's equation of motion, since q vanishes at the ground
//! pivots and is 1 at a prescribed rotation of unit rate:
//! q^T M q theta'' + (M q)_f . delta'' + q^T C d(delta) + (K q)_f . delta = tau + q^T (P - M a0).

use super::{ElasticLinkage, RigidSource, objective, point_rates};
use crate::fem::element::{self, ElementVector};
use crate::motion::LinkMotion;

impl ElasticLinkage {
    /// Nodal rigid velocities of all dofs for the bodies' motions `motions` (only their
    /// angles and velocity fields are read): with the motions of a unit generalized speed
    /// this is the rigid mode q = dR0/dtheta [m/rad, rad/rad].
    pub fn rigid_velocities(&self, motions: &[LinkMotion], out: &mut [f64]) {
        for (o, source) in out.iter_mut().zip(&self.rigid) {
            *o = self.rigid_velocity(source, motions);
        }
    }

    /// Dof `id`'s rigid velocity for the bodies' motions `motions` ([`Self::rigid_velocities`]).
    pub(super) fn rigid_velocity_of(&self, id: usize, motions: &[LinkMotion]) -> f64 {
        self.rigid_velocity(&self.rigid[id], motions)
    }

    /// The rigid velocity of a dof of rigid source `source` for the bodies' motions `motions`.
    #[inline(always)]
    fn rigid_velocity(&self, source: &RigidSource, motions: &[LinkMotion]) -> f64 {
        // A body at its configured angle (the usual case) has its axis cached.
        let axis = |body: usize| {
            let angle = motions[body].angle;
            if angle.to_bits() == self.body_motion[body].angle.to_bits() {
                self.body_axis[body]
            } else {
                let (s, c) = angle.sin_cos();
                [c, s]
            }
        };
        match *source {
            RigidSource::Translation { body, s, axis: a } => {
                let m = &motions[body];
                let [c, sn] = axis(body);
                let n = [-sn, c];
                m.origin_velocity[a] + m.angular_velocity * s * n[a]
            }
            RigidSource::Point {
                body,
                point,
                direction,
            } => point_rates(&motions[body], axis(body), point, direction).0,
            RigidSource::Rotation { body } => motions[body].angular_velocity,
        }
    }

    /// `y = M x` over all dofs (free and constrained), lumped inertias included.
    pub fn mass_times_all(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for el in &self.elements {
            let m = &self.masses[el.matrix];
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

    /// Derivative of the strain energy U = 1/2 delta^T K(theta) delta along the rigid-body
    /// mode at fixed delta [J per unit generalized coordinate]: sum over elements of
    /// (d phi_body / d theta) times 1/2 delta^T (dK/d phi) delta, with `body_rates[i]` =
    /// d phi_i / d theta of body i (its angular velocity per unit generalized speed).
    /// K = T K0 T^T depends on the beams' rigid angles; with T' = dT/dphi,
    /// 1/2 x^T K' x = (T'^T x)^T K0 (T^T x), and per node T'^T x = (v_local, -u_local, 0).
    /// This is the generalized force that the strain energy exerts along the mode. At level
    /// stiffened it is -r (J x + rho)^T (K + K_G) x per element, rho the element's rigid
    /// rotation (K_G does not annihilate rho), plus the change of the kineto-static section
    /// forces with the angle, [`ElasticLinkage::geometric_rate_derivative`] (once
    /// [`ElasticLinkage::set_geometric_stiffness_rate`] has set it): with them the driver's
    /// work is the change of 1/2 x^T (K + K_G) x plus the kinetic energy and the dissipation.
    pub fn strain_energy_mode_derivative(&self, x: &[f64], body_rates: &[f64]) -> f64 {
        if self.options.exact() {
            // The exact strain energy depends on the total configuration only.
            return 0.0;
        }
        let mut total = 0.0;
        if self.options.geometric_stiffening() {
            // -r (J x + rho)^T (K + K_G) x: the kineto-static section forces of K_G turn
            // with the element (see `rotation_mode`).
            for (e, el) in self.elements.iter().enumerate() {
                let rate = body_rates[el.body];
                if rate == 0.0 {
                    continue;
                }
                let xe = super::gather(x, &el.dofs);
                let pull = objective::turned(&xe) + self.rotation_mode(el);
                total -= rate * pull.dot(&(self.stiffness_of(e) * xe));
            }
            // The change of the kineto-static section forces (`stiffening_rate`).
            return total + self.geometric_rate_derivative(x);
        }
        for el in &self.elements {
            let rate = body_rates[el.body];
            if rate == 0.0 {
                continue;
            }
            let link = &self.beams[el.beam];
            let [c, s] = self.beam_axis[el.beam];
            let local = element::to_local_dofs_rotated(&self.global_element(x, el), (s, c));
            let turned = ElementVector::from_fn(|i, _| match i % 3 {
                0 => local[i + 1],
                1 => -local[i - 1],
                _ => 0.0,
            });
            total += rate * turned.dot(&(link.local_stiffness * local));
        }
        total
    }

    /// The three pulls along the rigid-body mode of the crank equation at `x`, `v`:
    /// [[`ElasticLinkage::strain_energy_mode_derivative`],
    /// [`ElasticLinkage::damping_mode_force`], [`ElasticLinkage::corotation_mode_force`]],
    /// the same values; at level stiffened in one pass over the elements (each element's
    /// displacement, pull direction and stiffness read once).
    pub fn mode_forces(&self, x: &[f64], v: &[f64], body_rates: &[f64]) -> [f64; 3] {
        if !self.options.geometric_stiffening() || self.options.exact() {
            return [
                self.strain_energy_mode_derivative(x, body_rates),
                self.damping_mode_force(x, v, body_rates),
                self.corotation_mode_force(x, body_rates),
            ];
        }
        let beta = self.damping.beta;
        let (mut strain, mut damping, mut corotation) = (0.0, 0.0, 0.0);
        // The kineto-static forces' rate (`stiffening_rate`), element after element.
        let mut forces_rate = 0.0;
        for (e, el) in self.elements.iter().enumerate() {
            let rate = body_rates[el.body];
            let xe = super::gather(x, &el.dofs);
            if let Some(energy) = self.geometric_rate_energy_of(e, &xe) {
                forces_rate += energy;
            }
            if rate == 0.0 {
                continue;
            }
            let k = self.stiffness_of(e);
            let jx = objective::turned(&xe);
            let rho = self.rotation_mode(el);
            let pull = jx + rho;
            strain -= rate * pull.dot(&(k * xe));
            if beta != 0.0 {
                let omega = self.body_motion[el.body].angular_velocity;
                let strain_rate = super::gather(v, &el.dofs) - jx * omega;
                damping -= rate * pull.dot(&(k * strain_rate));
                if omega != 0.0 {
                    corotation += rate * omega * rho.dot(&(k * jx));
                }
            }
        }
        [
            strain + forces_rate,
            if beta == 0.0 { 0.0 } else { beta * damping },
            corotation,
        ]
    }

    /// Gradient with respect to the elastic displacement `x` (at fixed velocity `v`) of the
    /// pulls along the rigid-body mode, [`ElasticLinkage::strain_energy_mode_derivative`] +
    /// [`ElasticLinkage::damping_mode_force`], into `out` (free dofs) [N m per m or rad].
    /// Per element, with J the quarter turn of the nodal translations (J^T = -J) and
    /// r = d phi / d theta: dU/dtheta = -r (J x)^T K x has the gradient r (J K x - K J x)
    /// (K without the geometric stiffness), and dD/dtheta' = -beta r (J x)^T K (v - omega J x)
    /// the gradient beta r J K (v - 2 omega J x); at level stiffened the forces' rate
    /// 1/2 w^T K_G0(d_ks') w adds K_G(d_ks') x.
    pub fn mode_force_displacement_gradient(
        &self,
        x: &[f64],
        v: &[f64],
        body_rates: &[f64],
        out: &mut [f64],
    ) {
        out.iter_mut().for_each(|g| *g = 0.0);
        let beta = self.damping.beta;
        for (e, el) in self.elements.iter().enumerate() {
            let rate = body_rates[el.body];
            if let Some(gradient) = self.geometric_rate_gradient(e, x) {
                for (i, &d) in el.dofs.iter().enumerate() {
                    if d < self.free {
                        out[d] += gradient[i];
                    }
                }
            }
            if rate == 0.0 {
                continue;
            }
            let xe = super::gather(x, &el.dofs);
            let jx = objective::turned(&xe);
            let stiffened = self.options.geometric_stiffening();
            let k = if stiffened {
                self.stiffness_of(e)
            } else {
                &self.elastic_stiffness[el.matrix]
            };
            let mut ge = (objective::turned(&(k * xe)) - k * jx) * rate;
            // Level stiffened: -r (J x + rho)^T K x has the gradient r (J K x - K J x - K rho),
            // the damping's -beta r (J x + rho)^T K s the gradient
            // beta r J K (v - 2 omega J x - omega rho).
            let rho = if stiffened {
                let rho = self.rotation_mode(el);
                ge -= k * rho * rate;
                rho
            } else {
                ElementVector::zeros()
            };
            if beta != 0.0 {
                let omega = self.body_motion[el.body].angular_velocity;
                let rate_of_strain = super::gather(v, &el.dofs) - jx * (2.0 * omega) - rho * omega;
                ge += objective::turned(&(self.stiffness_of(e) * rate_of_strain)) * (beta * rate);
            }
            for (i, &d) in el.dofs.iter().enumerate() {
                if d < self.free {
                    out[d] += ge[i];
                }
            }
        }
    }

    /// Positions of the nodes of beam `beam` along its length, rigid plus `scale` times the
    /// elastic displacement `x` (free dofs) \[m\]: 2 n + 1 points for n elements, from its
    /// start to its end.
    pub fn beam_shape(&self, beam: usize, x: &[f64], scale: f64) -> Vec<[f64; 2]> {
        let data = &self.beams[beam];
        let motion = &self.body_motion[data.body];
        let [bc, bs] = self.body_axis[data.body];
        let half = data.element_length / 2.0;
        let mut points = Vec::with_capacity(2 * data.elements + 1);
        for e in 0..data.elements {
            let el = &self.elements[data.first_element + e];
            for n in 0..3 {
                if e > 0 && n == 0 {
                    continue;
                }
                let along = (2 * e + n) as f64 * half;
                let rigid = match data.turn {
                    None if data.start[1] == 0.0 => motion.point_position(data.start[0] + along),
                    turn => {
                        let [ct, st] = turn.unwrap_or([1.0, 0.0]);
                        let p = [data.start[0] + along * ct, data.start[1] + along * st];
                        [
                            motion.origin[0] + bc * p[0] - bs * p[1],
                            motion.origin[1] + bs * p[0] + bc * p[1],
                        ]
                    }
                };
                let get = |d: usize| if d < self.free { x[d] } else { 0.0 };
                let (a, b) = (get(el.dofs[3 * n]), get(el.dofs[3 * n + 1]));
                let elastic = match &el.bases {
                    None => [a, b],
                    Some(bases) => {
                        let [c, s] = bases[n];
                        [c * a - s * b, s * a + c * b]
                    }
                };
                points.push([rigid[0] + scale * elastic[0], rigid[1] + scale * elastic[1]]);
            }
        }
        points
    }

    /// The load P - M d2(R0) over all dofs [N, N m].
    pub fn load_all(&self) -> &[f64] {
        &self.load
    }
}
