//! The `exact` model level on the assembled mesh: internal forces, tangent stiffness, strain
//! energy and dissipation of the geometrically exact beams ([`crate::fem::reissner`]) at the
//! total configuration R0 + delta.
//!
//! An element's local dofs are its elastic displacements turned into the beam's rigid frame,
//! d = T^T delta_e (T the rotation by the beam's rigid angle, per node), and their local rate
//! is the objective one, T^T (d(delta_e)/dt - omega J delta_e) (see `objective`). The element
//! force f(d) and tangent K_T(d) of the kernel turn back with T: T f and T K_T T^T (per node
//! with a guide node's basis). The rigid configuration is stress-free, so at small delta
//! this is the linear model K(theta) delta exactly; at large delta the strains stay exact.

use super::{ElasticLinkage, ElementData, FemError, node_angles, scatter, to_node_bases};
use crate::fem::element::{self, ElementMatrix, ElementVector};
use crate::fem::reissner;
use crate::fem::skyline::SkylineMatrix;

/// What one pass over the elements sums at a state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExactTotals {
    /// Strain energy \[J\].
    pub strain_energy: f64,
    /// Dissipated power of the stiffness-proportional damping \[W\].
    pub dissipation: f64,
}

impl ElasticLinkage {
    /// The exact tangent stiffness (material and geometric) of element `el` at displacement `x`
    /// (free dofs), turned to global dofs, into `k` [N/m, N, N m].
    fn exact_element_tangent(&self, el: &ElementData, x: &[f64], k: &mut ElementMatrix) {
        let beam = &self.beams[el.beam];
        let (local, _) = self.exact_local(el, x, None);
        let kt = reissner::tangent(
            &beam.properties,
            beam.element_length,
            self.options.shear_integration,
            &local,
        );
        let [c, s] = self.beam_axis[el.beam];
        match &el.bases {
            None => element::to_global_symmetric(&kt, (s, c), k),
            Some(bases) => {
                element::to_global_symmetric_per_node(&kt, node_angles([c, s], bases), k)
            }
        }
    }

    /// Local dofs of element `el` (displacements from the rigid positions in the beam's rigid
    /// frame \[m\], rotations \[rad\]) and, with `v`, their objective local rates.
    fn exact_local(
        &self,
        el: &ElementData,
        x: &[f64],
        v: Option<&[f64]>,
    ) -> (ElementVector, Option<ElementVector>) {
        let [c, s] = self.beam_axis[el.beam];
        let xe = self.global_element(x, el);
        let local = element::to_local_dofs_rotated(&xe, (s, c));
        let rate = v.map(|v| {
            let omega = self.body_motion[el.body].angular_velocity;
            let ve = self.global_element(v, el) - super::objective::turned(&xe) * omega;
            element::to_local_dofs_rotated(&ve, (s, c))
        });
        (local, rate)
    }

    /// Local element vector `f` turned to the element's dofs (global translations, or a guide
    /// node's basis).
    fn exact_to_dofs(&self, el: &ElementData, f: &ElementVector) -> ElementVector {
        let [c, s] = self.beam_axis[el.beam];
        let global = element::to_local_dofs_rotated(f, (-s, c));
        match &el.bases {
            None => global,
            Some(bases) => to_node_bases(&global, bases),
        }
    }

    /// Elastic force and stiffness-proportional damping force (zero without `v` or damping)
    /// of element `e` at displacement `x` and velocity `v` (free dofs), each in the element's
    /// dofs [N, N m], from one evaluation of the kernel; the totals are added to `totals`.
    pub(super) fn exact_element_forces(
        &self,
        e: usize,
        x: &[f64],
        v: Option<&[f64]>,
        totals: &mut ExactTotals,
    ) -> (ElementVector, ElementVector) {
        let el = &self.elements[e];
        let beam = &self.beams[el.beam];
        let beta = self.damping.beta;
        let (local, rate) = self.exact_local(el, x, v.filter(|_| beta != 0.0));
        let response = reissner::evaluate(
            &beam.properties,
            beam.element_length,
            self.options.shear_integration,
            &local,
            rate.as_ref().map(|r| (r, beta)),
        );
        totals.strain_energy += response.strain_energy;
        totals.dissipation += response.dissipation;
        let damping = if rate.is_some() {
            self.exact_to_dofs(el, &response.damping_force)
        } else {
            ElementVector::zeros()
        };
        (self.exact_to_dofs(el, &response.force), damping)
    }

    /// Elastic plus stiffness-proportional damping force of element `e` at displacement `x`
    /// and velocity `v` (free dofs) in the element's dofs [N, N m]; the totals are added to
    /// `totals`.
    pub(super) fn exact_element_force(
        &self,
        e: usize,
        x: &[f64],
        v: Option<&[f64]>,
        totals: &mut ExactTotals,
    ) -> ElementVector {
        let (elastic, damping) = self.exact_element_forces(e, x, v, totals);
        elastic + damping
    }

    /// Elastic force of element `e` alone (no damping) at displacement `x` (free dofs) in the
    /// element's dofs [N, N m].
    pub(super) fn exact_elastic_element_force(&self, e: usize, x: &[f64]) -> ElementVector {
        self.exact_element_forces(e, x, None, &mut ExactTotals::default())
            .0
    }

    /// `out` (all dofs, free then constrained) = f(x) + f_d(x, v): the exact elastic force and
    /// the objective stiffness-proportional damping force at displacement `x` and velocity `v`
    /// (free dofs; no damping force without `v`); returns the strain energy and dissipation.
    pub fn exact_forces(&self, x: &[f64], v: Option<&[f64]>, out: &mut [f64]) -> ExactTotals {
        out.iter_mut().for_each(|f| *f = 0.0);
        let mut totals = ExactTotals::default();
        for (e, el) in self.elements.iter().enumerate() {
            let f = self.exact_element_force(e, x, v, &mut totals);
            for (i, &d) in el.dofs.iter().enumerate() {
                out[d] += f[i];
            }
        }
        totals
    }

    /// The length of the longest beam \[m\]: the scale of the exact level's round-off.
    pub fn length_scale(&self) -> f64 {
        self.beams
            .iter()
            .map(|b| b.element_length * b.elements as f64)
            .fold(0.0, f64::max)
    }

    /// Exact strain energy at displacement `x` (free dofs) \[J\].
    pub fn exact_strain_energy(&self, x: &[f64]) -> f64 {
        let mut energy = 0.0;
        for el in &self.elements {
            let beam = &self.beams[el.beam];
            let (local, _) = self.exact_local(el, x, None);
            energy += reissner::evaluate(
                &beam.properties,
                beam.element_length,
                self.options.shear_integration,
                &local,
                None,
            )
            .strain_energy;
        }
        energy
    }

    /// `out = mass_coefficient * M + stiffness_coefficient * K_T(x)` on the free dofs, K_T the
    /// exact tangent stiffness (material and geometric) at displacement `x` (free dofs).
    pub fn assemble_exact_tangent(
        &self,
        mass_coefficient: f64,
        stiffness_coefficient: f64,
        x: &[f64],
        out: &mut SkylineMatrix,
    ) {
        let values = out.values_mut();
        for (o, m) in values.iter_mut().zip(self.mass.values()) {
            *o = mass_coefficient * m;
        }
        let mut k = ElementMatrix::zeros();
        for el in &self.elements {
            self.exact_element_tangent(el, x, &mut k);
            scatter(values, &el.slots, &k, stiffness_coefficient);
        }
    }

    /// Dense (M, K_T(x)) on the free dofs: the exact tangent stiffness (material and geometric)
    /// at displacement `x` (free dofs), for the natural modes about a deformed state.
    pub fn dense_exact_matrices(
        &self,
        x: &[f64],
    ) -> (nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>) {
        self.dense_matrices_with(|_, el| {
            let mut k = ElementMatrix::zeros();
            self.exact_element_tangent(el, x, &mut k);
            k
        })
    }

    /// `y[k] = K_T(x) z[k]` over all dofs (free then constrained) for the two vectors `z[k]`
    /// (all dofs) [N, N m per m or rad], K_T the exact tangent stiffness (material and
    /// geometric) at displacement `x` (free dofs), from one evaluation of each element's
    /// tangent: the torque drive's coupling of the crank angle to the elastic dofs.
    pub fn exact_tangent_times_all(&self, x: &[f64], z: [&[f64]; 2], y: [&mut [f64]; 2]) {
        let [y0, y1] = y;
        y0.iter_mut().for_each(|v| *v = 0.0);
        y1.iter_mut().for_each(|v| *v = 0.0);
        let mut k = ElementMatrix::zeros();
        for el in &self.elements {
            self.exact_element_tangent(el, x, &mut k);
            for (zk, yk) in [(z[0], &mut *y0), (z[1], &mut *y1)] {
                let ze = ElementVector::from_fn(|i, _| zk[el.dofs[i]]);
                let ye = k * ze;
                for (i, &d) in el.dofs.iter().enumerate() {
                    yk[d] += ye[i];
                }
            }
        }
    }

    /// Axial strain, shear strain and curvature of the exact model at natural coordinate `r`
    /// of element `element` for displacement `x` (free dofs).
    pub fn exact_strains(&self, element: usize, x: &[f64], r: f64) -> reissner::ExactStrains {
        let el = &self.elements[element];
        let (local, _) = self.exact_local(el, x, None);
        reissner::strains(self.beams[el.beam].element_length, &local, r)
    }
}

/// Relative size of the last Newton correction of a static solution at which it is
/// converged.
const STATIC_TOLERANCE: f64 = 1e-10;
/// Newton iterations of one load increment of a static solution.
const STATIC_ITERATIONS: usize = 40;
/// Smallest load increment of a static solution (a fraction of the load).
const SMALLEST_INCREMENT: f64 = 1.0 / 4096.0;

impl ElasticLinkage {
    /// Static response f(delta) = P - M d2(R0) of the exact model into `out` (free dofs)
    /// [m, rad]: Newton's method with the exact tangent, the load applied at once or, where
    /// that fails, in increments that halve down to [`SMALLEST_INCREMENT`].
    pub(super) fn exact_static_response(&mut self, out: &mut [f64]) -> Result<(), FemError> {
        let load = self.load[..self.free].to_vec();
        self.exact_static_solution(&load, out)
    }

    /// The displacement `out` (free dofs) [m, rad] at which the exact elastic force equals
    /// `load` (free dofs) [N, N m], by Newton's method with load increments as
    /// [`ElasticLinkage::static_response`].
    pub fn exact_static_solution(&self, load: &[f64], out: &mut [f64]) -> Result<(), FemError> {
        let n = self.free;
        let mut matrix = self.mass.clone();
        let mut forces = vec![0.0; self.total_dofs()];
        let mut x = vec![0.0; n];
        let mut trial = vec![0.0; n];
        let (mut done, mut increment) = (0.0f64, 1.0f64);
        while done < 1.0 {
            let target = (done + increment).min(1.0);
            trial.copy_from_slice(&x);
            match self.exact_static_newton(&mut trial, target, load, &mut matrix, &mut forces) {
                Ok(()) => {
                    x.copy_from_slice(&trial);
                    done = target;
                    increment = (2.0 * increment).min(1.0);
                }
                Err(e) => {
                    increment *= 0.5;
                    if increment < SMALLEST_INCREMENT {
                        return Err(e);
                    }
                }
            }
        }
        out.copy_from_slice(&x);
        Ok(())
    }

    /// Newton's method on f(x) = `fraction` * `load` from `x`.
    fn exact_static_newton(
        &self,
        x: &mut [f64],
        fraction: f64,
        load: &[f64],
        matrix: &mut SkylineMatrix,
        forces: &mut [f64],
    ) -> Result<(), FemError> {
        let n = self.free;
        let mut correction = f64::INFINITY;
        for _ in 0..STATIC_ITERATIONS {
            self.exact_forces(x, None, forces);
            let mut r: Vec<f64> = (0..n).map(|i| fraction * load[i] - forces[i]).collect();
            self.assemble_exact_tangent(0.0, 1.0, x, matrix);
            matrix.factor()?;
            matrix.solve_in_place(&mut r);
            // max drops a NaN: a non-finite entry makes the correction NaN explicitly.
            correction = if r.iter().all(|d| d.is_finite()) {
                r.iter().fold(0.0f64, |m, d| m.max(d.abs()))
            } else {
                f64::NAN
            };
            for (xi, d) in x.iter_mut().zip(&r) {
                *xi += d;
            }
            let size = x.iter().fold(0.0f64, |m, d| m.max(d.abs()));
            if !correction.is_finite() {
                break;
            }
            let floor = crate::fem::integrator::ROUND_OFF_LENGTHS * self.length_scale();
            if correction <= STATIC_TOLERANCE * size.max(floor) {
                return Ok(());
            }
        }
        Err(FemError::NotConverged {
            what: "static solution",
            iterations: STATIC_ITERATIONS,
            correction,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::assembly::{FemOptions, ModelLevel};
    use crate::fem::mesh::from_mechanism::benchmark_mesh;
    use crate::motion::LinkMotion;

    fn configured(elements: usize, level: ModelLevel) -> ElasticLinkage {
        let mut mesh = benchmark_mesh(elements);
        mesh.damping.beta = 1e-4;
        let mut fem = ElasticLinkage::new(
            &mesh,
            FemOptions {
                level,
                ..Default::default()
            },
        )
        .unwrap();
        let motions: Vec<LinkMotion> = [(0.3, 62.8, 0.0), (1.1, -20.0, 900.0), (2.0, 35.0, -400.0)]
            .iter()
            .map(
                |&(angle, angular_velocity, angular_acceleration)| LinkMotion {
                    angle,
                    angular_velocity,
                    angular_acceleration,
                    ..Default::default()
                },
            )
            .collect();
        fem.set_configuration(&motions).unwrap();
        fem
    }

    /// At small displacements the exact forces are the linear model's K x + beta K (v - Omega
    /// x) and the tangent at zero is K.
    #[test]
    fn small_displacements_give_the_linear_model() {
        for elements in [1, 4] {
            let fem = configured(elements, ModelLevel::Exact);
            let linear = configured(elements, ModelLevel::Linear);
            let n = fem.free_dofs();
            let x: Vec<f64> = (0..n).map(|i| 1e-9 * (0.7 * i as f64).sin()).collect();
            let v: Vec<f64> = (0..n).map(|i| 1e-7 * (1.3 * i as f64).cos()).collect();
            let mut forces = vec![0.0; fem.total_dofs()];
            fem.exact_forces(&x, Some(&v), &mut forces);
            let mut kx = vec![0.0; n];
            let mut z = vec![0.0; n];
            for i in 0..n {
                z[i] = x[i] + 1e-4 * v[i];
            }
            linear.stiffness_corotation_times(&z, -1e-4, &x, &mut kx);
            let scale = kx.iter().fold(0.0f64, |m, f| m.max(f.abs()));
            for i in 0..n {
                assert!(
                    (forces[i] - kx[i]).abs() <= 1e-6 * scale,
                    "{elements} el. dof {i}: {} vs {}",
                    forces[i],
                    kx[i]
                );
            }
            let mut tangent = fem.mass().clone();
            fem.assemble_exact_tangent(0.0, 1.0, &vec![0.0; n], &mut tangent);
            let mut k = fem.mass().clone();
            linear.assemble_elastic_stiffness(&mut k);
            let (t, k) = (tangent.values(), k.values());
            let top = k.iter().fold(0.0f64, |m, f| m.max(f.abs()));
            for (a, b) in t.iter().zip(k) {
                assert!((a - b).abs() <= 1e-9 * top, "{a} vs {b}");
            }
        }
    }
}
