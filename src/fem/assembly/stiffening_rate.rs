//! The angle rate of the stiffened level's geometric stiffness.
//!
//! At level `stiffened` the strain energy is U = 1/2 x^T (K + K_G) x with K_G built from the
//! kineto-static deflection d_ks(theta), K(theta) d_ks = P - M d2(R0). Its derivative along the
//! crank angle at fixed x has, besides the turn of every element with its body (the pulls
//! -r (J x + rho)^T (K + K_G) x of [`ElasticLinkage::strain_energy_mode_derivative`]), the
//! change of the kineto-static section forces themselves:
//!
//! ```text
//! dU/dtheta (forces) = 1/2 sum_e w_e^T K_G0(d'_e) w_e,   w_e = T_e^T x_e,
//! d'_e = d/dtheta (T_e^T d_ks,e) = T_e^T (d_ks,e' - r_e J d_ks,e),
//! K(theta) d_ks' = dP/dtheta - M d(d2R0)/dtheta - (dK/dtheta) d_ks,
//! (dK_e/dtheta) y = r_e (J K_e y - K_e J y),
//! ```
//!
//! (K_G0 is linear in the local displacement it is built from; r_e the element's body rate per
//! radian of crank, J the quarter turn of the nodal translations, which commutes with a
//! node's basis turn). d(d2R0)/dtheta at the crank speed and acceleration held is the rigid
//! nodal accelerations' angle derivative, from the bodies' motion derivatives of
//! [`crate::kinematics::Kinematics::angle_derivatives`] (the link jerks); dP/dtheta that of
//! the load tables. Without this term the driver's work misses the work of K_G's own rate,
//! integral of 1/2 x^T dK_G/dt x dt, and the energy books of the stiffened level do not close.
//!
//! The speed and the crank acceleration are inputs, not coordinates. The simulations build
//! K_G itself without the crank acceleration's share of the kineto-static loads
//! ([`ElasticLinkage::set_configuration_at_speed`]: d_ks of K d_ks = P - M (d2R0 - alpha q),
//! the motions' accelerations less alpha times the tangent), a K_G of the crank angle, the
//! speed and the loads, and the rate here is taken the same way at the speed held: the torque
//! drive's Newton iteration, whose unknown the crank acceleration is, and the step's end then
//! have one K_G, and the torque's derivative with respect to the crank acceleration is the
//! effective inertia at this level too (with the share in K_G and its rate the benchmark's
//! was 1.5e-4 kg m^2 at 12 elements per link, with the share in the rate alone -2.4e-5,
//! against an effective inertia of 2.9e-7). At a constant crank speed nothing is left out;
//! where the speed changes (a torque drive, a speed ramp) the work of
//! 1/2 x^T dK_G/domega x alpha stays outside the books (K_G's dependence on the speed has no
//! generalized force).

use super::{
    ElasticLinkage, FemError, RigidSource, beam_frame, condensed, gather, objective, point_rates,
};
use crate::fem::element::{self, ElementVector};
use crate::motion::LinkMotion;

/// The angle derivative, at the crank speed and acceleration held, of the acceleration along
/// the global unit vector `d` of the body point `point` \[m\] (body frame): with
/// a = a_O + alpha J r - omega^2 r and r = R(phi) p turning with the body (dr/dtheta =
/// phi' J r), da/dtheta = a_O' + (alpha' - omega^2 phi') J r - (alpha phi' + 2 omega omega') r.
fn point_acceleration_rate(
    m: &LinkMotion,
    rate: &LinkMotion,
    [c, s]: [f64; 2],
    point: [f64; 2],
    d: [f64; 2],
) -> f64 {
    let r = [c * point[0] - s * point[1], s * point[0] + c * point[1]];
    let turned = [-r[1], r[0]];
    let (w, al) = (m.angular_velocity, m.angular_acceleration);
    let along_turned = rate.angular_acceleration - w * w * rate.angle;
    let along_r = al * rate.angle + 2.0 * w * rate.angular_velocity;
    (0..2)
        .map(|i| d[i] * (rate.origin_acceleration[i] + along_turned * turned[i] - along_r * r[i]))
        .sum()
}

impl ElasticLinkage {
    /// Sets the angle derivative of the kineto-static section forces at the current
    /// configuration (module doc), without the crank acceleration's share (module doc), from
    /// the bodies' motion derivatives `motion_rates`
    /// ([`crate::kinematics::Kinematics::angle_derivatives`] at the configuration's crank
    /// speed and zero crank acceleration), the configuration's crank acceleration
    /// `crank_acceleration` [rad/s^2] and the point loads' derivatives `load_rates` (force
    /// [N/rad], moment [N m/rad] per point load, or empty for none). Does nothing but at level
    /// stiffened; [`ElasticLinkage::set_configuration`] clears it (the term is then zero).
    pub fn set_geometric_stiffness_rate(
        &mut self,
        motion_rates: &[LinkMotion],
        crank_acceleration: f64,
        load_rates: &[([f64; 2], f64)],
    ) -> Result<(), FemError> {
        if !self.options.geometric_stiffening() || self.options.exact() {
            return Ok(());
        }
        self.check_body_count(motion_rates)?;
        let alpha = crank_acceleration;
        self.set_rate_motions(motion_rates, alpha);
        let result = if alpha != 0.0 && !self.static_without_acceleration {
            self.kineto_static_without_acceleration(motion_rates, alpha)
        } else {
            self.rate_displacement.clone_from(&self.static_solution);
            Ok(())
        };
        if let Err(e) = result {
            self.geometric_rate_set = false;
            self.geometric_rate_known = false;
            return Err(e);
        }
        let mut acceleration_rate = std::mem::take(&mut self.rigid_acceleration_rate);
        acceleration_rate.clear();
        acceleration_rate.extend(self.rigid.iter().map(|source| match *source {
            RigidSource::Translation { body, s, axis } => {
                let mut direction = [0.0; 2];
                direction[axis] = 1.0;
                point_acceleration_rate(
                    &self.rate_motions[body],
                    &motion_rates[body],
                    self.body_axis[body],
                    [s, 0.0],
                    direction,
                )
            }
            RigidSource::Point {
                body,
                point,
                direction,
            } => point_acceleration_rate(
                &self.rate_motions[body],
                &motion_rates[body],
                self.body_axis[body],
                point,
                direction,
            ),
            RigidSource::Rotation { body } => motion_rates[body].angular_acceleration,
        }));
        self.rigid_acceleration_rate = acceleration_rate;
        let result = if self.condensation.is_some() {
            self.condensed_rate(motion_rates, load_rates);
            Ok(())
        } else {
            self.assembled_rate(motion_rates, load_rates)
        };
        if result.is_ok() {
            let mut forces = std::mem::take(&mut self.geometric_rate_forces);
            forces.clear();
            forces.extend(
                self.elements
                    .iter()
                    .zip(&self.geometric_rate)
                    .map(|(el, rate)| {
                        let beam = &self.beams[el.beam];
                        element::geometric_forces(
                            &beam.properties,
                            beam.element_length,
                            self.options.shear_integration,
                            rate,
                        )
                    }),
            );
            self.geometric_rate_forces = forces;
        }
        self.geometric_rate_set = result.is_ok();
        self.geometric_rate_known = result.is_ok();
        result
    }

    /// The bodies' motions without the crank acceleration's share alpha q into
    /// `rate_motions` (q = the tangent, whose body fields are the motion derivatives'
    /// positions and angles `motion_rates`).
    pub(super) fn set_rate_motions(&mut self, motion_rates: &[LinkMotion], alpha: f64) {
        let mut motions = std::mem::take(&mut self.rate_motions);
        motions.clear();
        motions.extend(self.body_motion.iter().zip(motion_rates).map(|(m, rate)| {
            let mut m = *m;
            for axis in 0..2 {
                m.origin_acceleration[axis] -= alpha * rate.origin[axis];
            }
            m.angular_acceleration -= alpha * rate.angle;
            m
        }));
        self.rate_motions = motions;
    }

    /// d f / d theta = dP/dtheta - M d(d2R0)/dtheta into `out` (all dofs), over the elements
    /// `elements` only (all rows of each), the lumped inertias and the point loads' rates.
    fn load_rate(
        &self,
        elements: impl Iterator<Item = usize>,
        load_rates: &[([f64; 2], f64)],
        out: &mut [f64],
    ) {
        let acceleration_rate = &self.rigid_acceleration_rate;
        for e in elements {
            let el = &self.elements[e];
            let acc = ElementVector::from_fn(|i, _| acceleration_rate[el.dofs[i]]);
            let f = self.masses[el.matrix] * acc;
            for (i, &d) in el.dofs.iter().enumerate() {
                out[d] -= f[i];
            }
        }
        for i in &self.inertias {
            out[i.rotation] -= i.inertia * acceleration_rate[i.rotation];
            for &t in &i.translations {
                out[t] -= i.mass * acceleration_rate[t];
            }
        }
        for (p, &(force, moment)) in self.point_loads.iter().zip(load_rates) {
            if force == [0.0, 0.0] && moment == 0.0 {
                continue;
            }
            let mut nodal = p.clone();
            nodal.set(&self.elements, force, moment);
            for (f, &d) in nodal.nodal.iter().zip(&self.elements[p.element].dofs) {
                out[d] += f;
            }
        }
    }

    /// The rate by the beams' condensation ([`condensed::Condensation::solve_rate`]): the
    /// boundary rows of d f / d theta, and per beam the coefficients of G = f' - r J f in its
    /// frame's rigid fields and of its point loads.
    fn condensed_rate(&mut self, motion_rates: &[LinkMotion], load_rates: &[([f64; 2], f64)]) {
        let mut rhs = std::mem::take(&mut self.rate_work);
        rhs.clear();
        rhs.resize(self.load.len(), 0.0);
        let condensation = self.condensation.take().expect("condensed");
        self.load_rate(condensation.boundary_elements(), load_rates, &mut rhs);
        let g = self.gravity;
        self.field_coefficients.clear();
        for (b, beam) in self.beams.iter().enumerate() {
            let (m, rate) = (&self.rate_motions[beam.body], &motion_rates[beam.body]);
            let axis = self.body_axis[beam.body];
            let along = |i: usize| {
                let mut d = [0.0; 2];
                d[i] = 1.0;
                (
                    point_rates(m, axis, beam.start, d).1,
                    point_acceleration_rate(m, rate, axis, beam.start, d),
                )
            };
            let ([ax, ay], [rx, ry]) = {
                let (x, y) = (along(0), along(1));
                ([x.0, y.0], [x.1, y.1])
            };
            let r = rate.angle;
            // -(a_S' - r J a_S) - r J g, then in the beam's frame.
            let v = [-(rx + r * ay) + r * g[1], -(ry - r * ax) - r * g[0]];
            let [u, w] = beam_frame(self.beam_axis[b], v);
            let alpha_rate = rate.angular_acceleration;
            let speed_rate = 2.0 * m.angular_velocity * rate.angular_velocity;
            self.field_coefficients
                .push([u, w, speed_rate, -alpha_rate, -alpha_rate]);
        }
        self.point_load_coefficients.clear();
        for (index, p) in self.point_loads.iter().enumerate() {
            let el = &self.elements[p.element];
            let r = motion_rates[el.body].angle;
            let ((fx, fy), moment_rate) = match load_rates.get(index) {
                Some(&([fx, fy], m)) => ((fx, fy), m),
                None => ((0.0, 0.0), 0.0),
            };
            let ([px, py], _) = p.value;
            let [u, w] = beam_frame(self.beam_axis[el.beam], [fx + r * py, fy - r * px]);
            self.point_load_coefficients.push([u, w, moment_rate]);
        }
        let mut beam_rates = std::mem::take(&mut self.beam_rates);
        beam_rates.clear();
        beam_rates.extend(self.beams.iter().map(|beam| motion_rates[beam.body].angle));
        let mut condensation = condensation;
        condensation.solve_rate(
            &condensed::RateLoads {
                beam_rates: &beam_rates,
                fields: &self.field_coefficients,
                point_loads: &self.point_load_coefficients,
                boundary_rate: &rhs,
                displacement: &self.rate_displacement,
            },
            &mut self.geometric_rate,
        );
        self.condensation = Some(condensation);
        self.rate_work = rhs;
        self.beam_rates = beam_rates;
    }

    /// The rate by the assembled solve K d_ks' = f' - K' d_ks (a model without a
    /// condensation).
    fn assembled_rate(
        &mut self,
        motion_rates: &[LinkMotion],
        load_rates: &[([f64; 2], f64)],
    ) -> Result<(), FemError> {
        let mut rhs = std::mem::take(&mut self.rate_work);
        rhs.clear();
        rhs.resize(self.load.len(), 0.0);
        self.load_rate(0..self.elements.len(), load_rates, &mut rhs);
        for el in &self.elements {
            let rate = motion_rates[el.body].angle;
            if rate != 0.0 {
                let k = &self.elastic_stiffness[el.matrix];
                let xe = gather(&self.rate_displacement, &el.dofs);
                let f = (objective::turned(&(k * xe)) - k * objective::turned(&xe)) * rate;
                for (i, &d) in el.dofs.iter().enumerate() {
                    rhs[d] -= f[i];
                }
            }
        }
        let mut solution = std::mem::take(&mut self.static_solution_rate);
        solution.clear();
        solution.extend_from_slice(&rhs[..self.free]);
        let result = self.stiffness_solve(&mut solution);
        self.rate_work = rhs;
        if result.is_ok() {
            // The local rate of each element's kineto-static displacement.
            for (e, el) in self.elements.iter().enumerate() {
                let rate = motion_rates[el.body].angle;
                let moving = self.global_element(&solution, el)
                    - objective::turned(&self.global_element(&self.rate_displacement, el)) * rate;
                let [c, s] = self.beam_axis[el.beam];
                self.geometric_rate[e] = element::to_local_dofs_rotated(&moving, (s, c));
            }
        }
        self.static_solution_rate = solution;
        result
    }

    /// The kineto-static solution without the crank acceleration's share into
    /// `rate_displacement`: K d = f + alpha M q (q the rigid-body mode, from the motion
    /// derivatives' positions and angles), by the condensation with the interior loads of the
    /// motions without it (`rate_motions`), or by the assembled solve.
    pub(super) fn kineto_static_without_acceleration(
        &mut self,
        motion_rates: &[LinkMotion],
        alpha: f64,
    ) -> Result<(), FemError> {
        // The rigid-body mode from the motions at unit speed (scratch: the rate's buffers).
        let mut unit = std::mem::take(&mut self.rate_motions_unit);
        unit.clear();
        unit.extend(
            self.body_motion
                .iter()
                .zip(motion_rates)
                .map(|(m, rate)| LinkMotion {
                    origin_velocity: rate.origin,
                    angular_velocity: rate.angle,
                    ..*m
                }),
        );
        let total = self.load.len();
        let (mut q, mut f) = (
            std::mem::take(&mut self.rate_mode),
            std::mem::take(&mut self.rate_work),
        );
        q.resize(total, 0.0);
        f.resize(total, 0.0);
        match &self.condensation {
            // The condensed solve reads the loads on the joints' dofs only: M q from the
            // elements touching them and the lumped inertias.
            Some(condensation) => {
                f.iter_mut().for_each(|v| *v = 0.0);
                for e in condensation.boundary_elements() {
                    let el = &self.elements[e];
                    let qe =
                        ElementVector::from_fn(|i, _| self.rigid_velocity_of(el.dofs[i], &unit));
                    let ye = self.masses[el.matrix] * qe;
                    for (i, &d) in el.dofs.iter().enumerate() {
                        f[d] += ye[i];
                    }
                }
                for i in &self.inertias {
                    f[i.rotation] += i.inertia * self.rigid_velocity_of(i.rotation, &unit);
                    for &t in &i.translations {
                        f[t] += i.mass * self.rigid_velocity_of(t, &unit);
                    }
                }
            }
            None => {
                self.rigid_velocities(&unit, &mut q);
                self.mass_times_all(&q, &mut f);
            }
        }
        for (f, load) in f.iter_mut().zip(&self.load) {
            *f = load + alpha * *f;
        }
        self.rate_motions_unit = unit;
        self.rate_mode = q;
        let mut out = std::mem::take(&mut self.rate_displacement);
        out.resize(self.free, 0.0);
        let result = if self.condensation.is_some() {
            self.interior_load_coefficients(true);
            let condensation = self.condensation.as_mut().expect("condensed");
            condensation
                .solve(
                    &self.beam_axis,
                    &f,
                    &self.field_coefficients,
                    &self.point_load_coefficients,
                    &mut out,
                )
                .map_err(FemError::from)
        } else {
            out.copy_from_slice(&f[..self.free]);
            self.stiffness_solve(&mut out)
        };
        self.rate_displacement = out;
        self.rate_work = f;
        result
    }

    /// Marks the angle rate of the geometric stiffness as not the configuration's (a new
    /// configuration; its values stay for [`ElasticLinkage::keep_geometric_stiffness_rate`]).
    pub(super) fn clear_geometric_stiffness_rate(&mut self) {
        self.geometric_rate_set = false;
    }

    /// Takes the angle rate last set as the current configuration's again: for a
    /// configuration at the same crank angle and speed, loads and load slopes as the one it
    /// was set at (the rate has no crank acceleration's share, so a configuration that only
    /// changes the crank acceleration keeps it). Returns false (and keeps none) if no rate
    /// has been set.
    pub fn keep_geometric_stiffness_rate(&mut self) -> bool {
        self.geometric_rate_set = self.geometric_rate_known;
        self.geometric_rate_known
    }

    /// Element `e`'s local displacement w = T^T x_e of `x` (free dofs) [m, rad], `None` where
    /// the rate is not set.
    fn rate_local_displacement(&self, e: usize, x: &[f64]) -> Option<ElementVector> {
        if !self.geometric_rate_set {
            return None;
        }
        let el = &self.elements[e];
        let [c, s] = self.beam_axis[el.beam];
        Some(element::to_local_dofs_rotated(
            &self.global_element(x, el),
            (s, c),
        ))
    }

    /// Element `e`'s share of the strain energy's angle derivative through its section
    /// forces, 1/2 w^T K_G0(d') w with w the element's local displacement of `x` (free
    /// dofs) [J per rad]; `None` where the rate is not set.
    pub(super) fn geometric_rate_energy(&self, e: usize, x: &[f64]) -> Option<f64> {
        let w = self.rate_local_displacement(e, x)?;
        Some(self.geometric_rate_energy_local(e, &w))
    }

    /// [`ElasticLinkage::geometric_rate_energy`] of element `e` at its displacement `xe`
    /// (gathered: its dofs' bases); `None` where the rate is not set.
    pub(super) fn geometric_rate_energy_of(&self, e: usize, xe: &ElementVector) -> Option<f64> {
        if !self.geometric_rate_set {
            return None;
        }
        let el = &self.elements[e];
        let global = match &el.bases {
            None => *xe,
            Some(bases) => super::from_node_bases(xe, bases),
        };
        let [c, s] = self.beam_axis[el.beam];
        let w = element::to_local_dofs_rotated(&global, (s, c));
        Some(self.geometric_rate_energy_local(e, &w))
    }

    /// Element `e`'s rate energy at its local displacement `w`.
    fn geometric_rate_energy_local(&self, e: usize, w: &ElementVector) -> f64 {
        let beam = &self.beams[self.elements[e].beam];
        element::geometric_energy_of(
            &self.geometric_rate_forces[e],
            beam.element_length,
            self.options.shear_integration,
            w,
            None,
        )
    }

    /// The gradient of [`ElasticLinkage::geometric_rate_energy`] in `x`, K_G(d') x_e in the
    /// element's dof bases [N or N m per rad]; `None` where the rate is not set.
    pub(super) fn geometric_rate_gradient(&self, e: usize, x: &[f64]) -> Option<ElementVector> {
        let w = self.rate_local_displacement(e, x)?;
        let el = &self.elements[e];
        let beam = &self.beams[el.beam];
        let [c, s] = self.beam_axis[el.beam];
        let mut force = ElementVector::zeros();
        element::geometric_energy_of(
            &self.geometric_rate_forces[e],
            beam.element_length,
            self.options.shear_integration,
            &w,
            Some(&mut force),
        );
        // Back to the global basis (T K_G0 w), then to the element's node bases.
        let global = element::to_local_dofs_rotated(&force, (-s, c));
        Some(match &el.bases {
            None => global,
            Some(bases) => super::to_node_bases(&global, bases),
        })
    }

    /// The strain energy's angle derivative through the kineto-static section forces at `x`
    /// (free dofs; module doc) [J per rad]; 0 where the rate is not set.
    pub fn geometric_rate_derivative(&self, x: &[f64]) -> f64 {
        (0..self.elements.len())
            .filter_map(|e| self.geometric_rate_energy(e, x))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::super::condensed::tests::{EXAMPLES, stiffened_model};
    use crate::fem::assembly::ElasticLinkage;
    use crate::fem::element::{self, ElementVector};
    use crate::kinematics::Kinematics;
    use crate::motion::{CrankMotion, LinkMotion};

    /// Each element's local kineto-static displacement T^T d_ks at the model's configuration.
    fn local_kineto_static(fem: &ElasticLinkage) -> Vec<ElementVector> {
        fem.elements
            .iter()
            .map(|el| {
                let [c, s] = fem.beam_axis[el.beam];
                element::to_local_dofs_rotated(
                    &fem.global_element(&fem.static_solution, el),
                    (s, c),
                )
            })
            .collect()
    }

    /// The angle rate of every element's local kineto-static displacement equals its
    /// fourth-order central differences (h = 1e-3 rad, the crank speed held, no crank
    /// acceleration; the model configured with one)
    /// on every example (pins, welded plates, sliders on guides, point loads with a table
    /// slope, flywheels), at 1 and 3 elements per link and crank angles all round: measured
    /// within 1.2e-10 of the largest rate; the assembled solve's rate (the fallback without a
    /// condensation) equal to the condensed one.
    #[test]
    fn the_kineto_static_forces_rate_is_their_angle_derivative() {
        let h = 1e-3;
        for (name, text) in EXAMPLES {
            for elements in [1, 3] {
                let (mesh, mut fem, mut kinematics) = stiffened_model(text, elements);
                let bodies = mesh.bodies.len();
                let mut motions = vec![LinkMotion::default(); bodies];
                let mut rates = vec![LinkMotion::default(); bodies];
                // A load force that changes with the angle: 1e3 N/rad along x.
                let loads = mesh.loads.len();
                let load_at = |angle: f64| ([1.0e3 + 1.0e3 * angle, -2.0e3], 50.0);
                let load_rates = vec![([1.0e3, 0.0], 0.0); loads];
                let mut worst: f64 = 0.0;
                for k in 0..8 {
                    let crank = CrankMotion {
                        angle: 0.3 + k as f64 * std::f64::consts::TAU / 8.0,
                        speed: 60.0,
                        acceleration: 400.0,
                    };
                    // The differences at the speed held and no crank acceleration: the rate
                    // leaves out the crank acceleration's share.
                    let at = |kinematics: &Kinematics, fem: &ElasticLinkage, angle: f64| {
                        let (mut kin, mut model) = (kinematics.clone(), fem.clone());
                        let mut motions = vec![LinkMotion::default(); bodies];
                        let moved = CrankMotion {
                            angle,
                            acceleration: 0.0,
                            ..crank
                        };
                        kin.solve(&moved, &mut motions).expect("assembles");
                        for l in 0..loads {
                            let (force, moment) = load_at(angle);
                            model.set_point_load(l, force, moment);
                        }
                        model.set_configuration(&motions).expect("configuration");
                        local_kineto_static(&model)
                    };
                    kinematics.solve(&crank, &mut motions).expect("assembles");
                    let shifted: Vec<Vec<ElementVector>> = [-2.0, -1.0, 1.0, 2.0]
                        .iter()
                        .map(|s| at(&kinematics, &fem, crank.angle + s * h))
                        .collect();
                    for l in 0..loads {
                        let (force, moment) = load_at(crank.angle);
                        fem.set_point_load(l, force, moment);
                    }
                    fem.set_configuration(&motions).expect("configuration");
                    let at_speed = CrankMotion {
                        acceleration: 0.0,
                        ..crank
                    };
                    kinematics
                        .angle_derivatives(&at_speed, &mut rates)
                        .expect("path");
                    fem.set_geometric_stiffness_rate(&rates, crank.acceleration, &load_rates)
                        .expect("rate");
                    // The assembled solve's rate (a model without a condensation) is the same.
                    let mut assembled = fem.clone();
                    assembled.condensation = None;
                    assembled
                        .set_configuration(&motions)
                        .expect("configuration");
                    assembled
                        .set_geometric_stiffness_rate(&rates, crank.acceleration, &load_rates)
                        .expect("rate");
                    let size = fem
                        .geometric_rate
                        .iter()
                        .fold(0.0_f64, |a, d| a.max(d.amax()));
                    assert!(size > 0.0, "{name}");
                    for (e, analytic) in fem.geometric_rate.iter().enumerate() {
                        let difference = (shifted[0][e] - shifted[1][e] * 8.0
                            + shifted[2][e] * 8.0
                            - shifted[3][e])
                            / (12.0 * h);
                        let gap = (analytic - difference).amax() / size;
                        let solves = (analytic - assembled.geometric_rate[e]).amax() / size;
                        assert!(solves < 1e-9, "{name}, element {e}: assembled {solves:e}");
                        worst = worst.max(gap);
                        assert!(
                            gap < 1e-9,
                            "{name}, {elements} el., angle {:.3}, element {e}: {gap:e}",
                            crank.angle
                        );
                    }
                }
                eprintln!("{name}, {elements} el./link: largest gap {worst:.1e}");
            }
        }
    }
}
