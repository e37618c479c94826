//! Objective stiffness-proportional damping: the beta part of the Rayleigh damping acts on the
//! rate of deformation seen by each beam, not on the global elastic velocity.
//!
//! An element's local displacements are w = T^T delta, so dw/dt = T^T (d(delta)/dt -
//! omega J delta) with omega the angular velocity of the beam's body and J the rotation of the
//! nodal translations by +90 degrees (u, v, psi) -> (-v, u, 0) (J commutes with the turn of a
//! guide node's basis, so it acts the same on dofs in that basis). A deformation that only
//! turns with the body (d(delta)/dt = omega J delta) is not dissipated. The damping force on the elastic
//! dofs is f = alpha M d(delta)/dt + beta K (d(delta)/dt - Omega delta), where
//! Omega delta = omega_e J delta_e element by element; with the dissipation function
//! D = 1/2 beta (dw/dt)^T K0 dw/dt a generalized coordinate theta of the rigid motion also
//! feels dD/d(theta'), the damping's generalized force along the rigid-body mode, and the
//! power balance closes with the dissipation
//! alpha w^T M d(delta)/dt + beta (d(delta)/dt - Omega delta)^T K (d(delta)/dt - Omega delta).

use super::{ElasticLinkage, gather};
use crate::fem::element::ElementVector;

/// J x: translations turned by +90 degrees, rotations dropped.
pub(super) fn turned(x: &ElementVector) -> ElementVector {
    ElementVector::from_fn(|i, _| match i % 3 {
        0 => -x[i + 1],
        1 => x[i - 1],
        _ => 0.0,
    })
}

impl ElasticLinkage {
    /// `y = G x` on the free dofs with G x = sum over elements of omega_e K_e J x_e: the
    /// co-rotation part of the objective damping force is -beta G x [N, N m per unit beta].
    pub fn corotation_times(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for (e, el) in self.elements.iter().enumerate() {
            let omega = self.body_motion[el.body].angular_velocity;
            if omega == 0.0 {
                continue;
            }
            let ye = self.stiffness_of(e) * turned(&gather(x, &el.dofs)) * omega;
            for (i, &d) in el.dofs.iter().enumerate() {
                if d < self.free {
                    y[d] += ye[i];
                }
            }
        }
    }

    /// `y = K x + c G z` on the free dofs in one pass over the elements:
    /// sum over elements of K_e (x_e + c omega_e J z_e).
    pub fn stiffness_corotation_times(&self, x: &[f64], c: f64, z: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for (e, el) in self.elements.iter().enumerate() {
            let scale = c * self.body_motion[el.body].angular_velocity;
            let mut xe = gather(x, &el.dofs);
            if scale != 0.0 {
                xe += turned(&gather(z, &el.dofs)) * scale;
            }
            let ye = self.stiffness_of(e) * xe;
            for (i, &d) in el.dofs.iter().enumerate() {
                if d < self.free {
                    y[d] += ye[i];
                }
            }
        }
    }

    /// `v = omega J x` on the free dofs: the velocity of the displacements `x` turning
    /// rigidly at `omega` [rad/s] about the out-of-plane axis.
    pub fn corotation_velocity(&self, omega: f64, x: &[f64], v: &mut [f64]) {
        v.iter_mut().for_each(|e| *e = 0.0);
        for el in &self.elements {
            let jx = turned(&gather(x, &el.dofs));
            for (i, &d) in el.dofs.iter().enumerate() {
                if d < self.free {
                    v[d] = omega * jx[i];
                }
            }
        }
    }

    /// Row `row` of element `element`'s part of G x.
    pub(super) fn corotation_at(&self, element: usize, row: usize, x: &[f64]) -> f64 {
        let el = &self.elements[element];
        let omega = self.body_motion[el.body].angular_velocity;
        if omega == 0.0 {
            return 0.0;
        }
        let jx = turned(&gather(x, &el.dofs));
        omega * self.stiffness_of(element).row(row).transpose().dot(&jx)
    }

    /// The damping's generalized force along the rigid-body mode [N m per unit generalized
    /// coordinate]: dD/d(theta') = -beta sum over elements of (d phi_e/d theta)
    /// (J x_e)^T K_e (v_e - omega_e J x_e), with `body_rates[i]` = d phi_i / d theta, body
    /// i's angular rate per unit generalized speed.
    pub fn damping_mode_force(&self, x: &[f64], v: &[f64], body_rates: &[f64]) -> f64 {
        let beta = self.damping.beta;
        if beta == 0.0 || self.options.exact() {
            return 0.0;
        }
        let mut total = 0.0;
        for (e, el) in self.elements.iter().enumerate() {
            let rate = body_rates[el.body];
            if rate == 0.0 {
                continue;
            }
            let omega = self.body_motion[el.body].angular_velocity;
            let jx = turned(&gather(x, &el.dofs));
            let strain_rate = gather(v, &el.dofs) - jx * omega;
            // Level stiffened: along J x + rho (see `ElasticLinkage::rotation_mode`).
            let pull = if self.options.geometric_stiffening() {
                jx + self.rotation_mode(el)
            } else {
                jx
            };
            total -= rate * pull.dot(&(self.stiffness_of(e) * strain_rate));
        }
        beta * total
    }

    /// The co-rotation part of the objective damping force along the rigid-body mode at level
    /// stiffened, sum over elements of (d phi_e/d theta) omega_e rho_e^T K_e J x_e [N m per
    /// unit beta and generalized coordinate] (zero at the other levels, where rho^T K = 0):
    /// q^T of the damping force beta K (v - Omega x) is beta ((K q)_f . v minus this), which
    /// the torque drive's crank equation needs whole.
    pub fn corotation_mode_force(&self, x: &[f64], body_rates: &[f64]) -> f64 {
        if !self.options.geometric_stiffening() {
            return 0.0;
        }
        let mut total = 0.0;
        for (e, el) in self.elements.iter().enumerate() {
            let rate = body_rates[el.body];
            let omega = self.body_motion[el.body].angular_velocity;
            if rate == 0.0 || omega == 0.0 {
                continue;
            }
            let kjx = self.stiffness_of(e) * turned(&gather(x, &el.dofs));
            total += rate * omega * self.rotation_mode(el).dot(&kjx);
        }
        total
    }

    /// Gradient of [`ElasticLinkage::damping_mode_force`] with respect to the elastic
    /// velocity `v` at displacement `x`, into `out` (free dofs) [N m s per m or rad]:
    /// -beta sum over elements of (d phi_e/d theta) K_e J x_e.
    pub fn damping_mode_force_gradient(&self, x: &[f64], body_rates: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        let beta = self.damping.beta;
        if beta == 0.0 {
            return;
        }
        for (e, el) in self.elements.iter().enumerate() {
            let rate = body_rates[el.body];
            if rate == 0.0 {
                continue;
            }
            let mut pull = turned(&gather(x, &el.dofs));
            if self.options.geometric_stiffening() {
                pull += self.rotation_mode(el);
            }
            let ge = self.stiffness_of(e) * pull * (-beta * rate);
            for (i, &d) in el.dofs.iter().enumerate() {
                if d < self.free {
                    out[d] += ge[i];
                }
            }
        }
    }

    /// Dissipated power of the damping \[W\]: alpha w^T M d(delta)/dt (w the total nodal
    /// velocity) plus beta (d(delta)/dt - Omega delta)^T K (d(delta)/dt - Omega delta).
    pub fn dissipation(&self, x: &[f64], v: &[f64]) -> f64 {
        let (alpha, beta) = (self.damping.alpha, self.damping.beta);
        let w = |d: usize| self.rigid_velocity[d] + if d < self.free { v[d] } else { 0.0 };
        let elastic = |d: usize| if d < self.free { v[d] } else { 0.0 };
        let mut power = 0.0;
        for (e, el) in self.elements.iter().enumerate() {
            let ve = gather(v, &el.dofs);
            if alpha != 0.0 {
                let we = ElementVector::from_fn(|i, _| w(el.dofs[i]));
                power += alpha * we.dot(&(self.masses[el.matrix] * ve));
            }
            if beta != 0.0 && self.options.exact() {
                let mut totals = super::ExactTotals::default();
                self.exact_element_force(e, x, Some(v), &mut totals);
                power += totals.dissipation;
            } else if beta != 0.0 {
                let omega = self.body_motion[el.body].angular_velocity;
                let strain_rate = ve - turned(&gather(x, &el.dofs)) * omega;
                power += beta * strain_rate.dot(&(self.stiffness_of(e) * strain_rate));
            }
        }
        for i in &self.inertias {
            power += alpha * i.inertia * w(i.rotation) * elastic(i.rotation);
            for &t in &i.translations {
                power += alpha * i.mass * w(t) * elastic(t);
            }
        }
        power
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::assembly::FemOptions;
    use crate::fem::mesh::RayleighDamping;
    use crate::fem::mesh::from_mechanism::benchmark_mesh;
    use crate::motion::LinkMotion;

    /// A deformation that turns rigidly with the bodies (all bodies turning at the same rate)
    /// is not dissipated, while beta v^T K v of the global elastic velocity would be.
    #[test]
    fn co_rotating_deformation_is_not_dissipated() {
        let mut mesh = benchmark_mesh(2);
        mesh.damping = RayleighDamping {
            alpha: 0.0,
            beta: 1e-4,
        };
        let mut fem = ElasticLinkage::new(&mesh, FemOptions::default()).unwrap();
        let omega = 7.0;
        let motions: Vec<LinkMotion> = [0.3, 1.1, 2.0]
            .iter()
            .map(|&angle| LinkMotion {
                angle,
                angular_velocity: omega,
                ..Default::default()
            })
            .collect();
        fem.set_configuration(&motions).unwrap();
        let n = fem.free_dofs();
        let x: Vec<f64> = (0..n).map(|i| 1e-4 * ((i as f64) * 0.7).sin()).collect();
        // v = omega J x on every node.
        let mut v = vec![0.0; n];
        fem.corotation_velocity(omega, &x, &mut v);
        let mut kv = vec![0.0; n];
        fem.stiffness_times(&v, &mut kv);
        let global: f64 = 1e-4 * v.iter().zip(&kv).map(|(a, b)| a * b).sum::<f64>();
        let objective = fem.dissipation(&x, &v);
        assert!(global > 0.1, "beta v^T K v = {global} W");
        assert!(
            objective.abs() < 1e-9 * global,
            "objective dissipation {objective} W against {global} W"
        );
        // A genuine rate of deformation is dissipated: v = x / (1 s).
        assert!(fem.dissipation(&x, &x) > 0.0);
    }
}
