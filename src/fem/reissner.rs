//! Geometrically exact planar beam (Reissner 1972, Simo & Vu-Quoc 1986) on the 3-node
//! isoparametric element of [`crate::fem::element`]: the kernel of the `exact` model level.
//!
//! In the element's rigid frame (x along the undeformed element, node 1 at x = 0) the element
//! dofs are the local displacements (u_i, v_i) of the nodes from their rigid positions (s_i, 0)
//! and the section rotations psi_i relative to the rigid frame. With the same quadratic shape
//! functions N_i as the linear element, at a point of the element
//!
//! ```text
//! g     = x'  = e1 + sum_i N_i' (u_i, v_i)            (tangent of the centre line)
//! theta = sum_i N_i psi_i,   a = (cos theta, sin theta),   t = (-sin theta, cos theta)
//! eps   = a . g - 1          (axial strain)
//! gamma = t . g              (shear strain)
//! kappa = theta'             (curvature)
//! ```
//!
//! exact for any rigid motion (the strains vanish for every rigid translation and rotation of
//! the element, however large) and equal to the linear element's strains
//! (u', v' - psi, psi') to first order. With N = EA eps, Q = kGA gamma, M = EI kappa and
//! the strain energy U = 1/2 integral (EA eps^2 + kGA gamma^2 + EI kappa^2) dx, the internal
//! force and its tangent are
//!
//! ```text
//! f   = integral (N B_eps + Q B_gamma + M B_kappa) dx
//! B_eps   = (a N_i', gamma N_i)_i,   B_gamma = (t N_i', -(1 + eps) N_i)_i,   B_kappa = (0, N_i')_i
//! K_T = integral (EA B_eps B_eps^T + kGA B_gamma B_gamma^T + EI B_kappa B_kappa^T) dx + K_sigma
//! ```
//!
//! (per node the (u, v) pair, then psi), where the geometric part K_sigma = integral
//! (N d2 eps + Q d2 gamma) dx holds the second variations
//! d2 eps = (t . dg) Dtheta + (t . Dg) dtheta - (1 + eps) dtheta Dtheta and
//! d2 gamma = -(a . dg) Dtheta - (a . Dg) dtheta - gamma dtheta Dtheta.
//!
//! The axial and bending terms use the 2-point Gauss rule, the shear term the rule chosen by
//! [`ShearIntegration`], as the linear element does: at small displacements f = K0 d and
//! K_T = K0 exactly.
//!
//! Objective stiffness-proportional damping acts on the strain rates: with the local rate of
//! the dofs `nu` (the rate seen in the rigid frame, see [`crate::fem::assembly`]'s `objective`),
//! e' = (B_eps . nu, B_gamma . nu, B_kappa . nu) and the damping force is
//! beta integral B^T D e' dx, D = diag(EA, kGA, EI), dissipating beta integral e'^T D e' dx.

use super::element::{
    BeamProperties, ElementMatrix, ElementVector, GAUSS_2, GAUSS_3, NODE_COUNT, ShearIntegration,
    shape_derivatives_x, shape_functions,
};

/// Exact section strains at a point of the element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExactStrains {
    /// Axial strain a . g - 1 [-].
    pub axial_strain: f64,
    /// Shear strain t . g [-].
    pub shear_strain: f64,
    /// Curvature theta' [1/m].
    pub curvature: f64,
}

/// Kinematics of a section: the strains and the rows of their first variation.
struct Section {
    strains: ExactStrains,
    /// (cos theta, sin theta).
    a: [f64; 2],
    n: [f64; 3],
    dn: [f64; 3],
    b_axial: ElementVector,
    b_shear: ElementVector,
    b_bending: ElementVector,
}

fn section(length: f64, local: &ElementVector, r: f64) -> Section {
    let n = shape_functions(r);
    let dn = shape_derivatives_x(r, length);
    let mut g = [1.0, 0.0];
    let (mut theta, mut kappa) = (0.0, 0.0);
    for i in 0..NODE_COUNT {
        g[0] += dn[i] * local[3 * i];
        g[1] += dn[i] * local[3 * i + 1];
        theta += n[i] * local[3 * i + 2];
        kappa += dn[i] * local[3 * i + 2];
    }
    let (s, c) = theta.sin_cos();
    let eps = c * g[0] + s * g[1] - 1.0;
    let gamma = -s * g[0] + c * g[1];
    let mut b_axial = ElementVector::zeros();
    let mut b_shear = ElementVector::zeros();
    let mut b_bending = ElementVector::zeros();
    for i in 0..NODE_COUNT {
        b_axial[3 * i] = c * dn[i];
        b_axial[3 * i + 1] = s * dn[i];
        b_axial[3 * i + 2] = gamma * n[i];
        b_shear[3 * i] = -s * dn[i];
        b_shear[3 * i + 1] = c * dn[i];
        b_shear[3 * i + 2] = -(1.0 + eps) * n[i];
        b_bending[3 * i + 2] = dn[i];
    }
    Section {
        strains: ExactStrains {
            axial_strain: eps,
            shear_strain: gamma,
            curvature: kappa,
        },
        a: [c, s],
        n,
        dn,
        b_axial,
        b_shear,
        b_bending,
    }
}

/// Exact strains at natural coordinate `r` [-] of an element of length `length` \[m\] with the
/// local dofs `local` (displacements from the rigid positions in the element's rigid frame
/// \[m\], rotations \[rad\]).
pub fn strains(length: f64, local: &ElementVector, r: f64) -> ExactStrains {
    section(length, local, r).strains
}

/// What [`evaluate`] computes of an element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementResponse {
    /// Internal elastic force f [N, N m] (local frame, element dof order).
    pub force: ElementVector,
    /// Damping force beta integral B^T D e' dx [N, N m] (zero without a rate).
    pub damping_force: ElementVector,
    /// Strain energy \[J\].
    pub strain_energy: f64,
    /// Dissipated power of the damping \[W\].
    pub dissipation: f64,
}

/// Internal force, damping force, strain energy and dissipation of an element of length
/// `length` \[m\] with properties `p` at the local dofs `local`; `rate`: the local dof rates
/// [m/s, rad/s] and the stiffness-proportional damping coefficient beta \[s\] (None: no damping).
pub fn evaluate(
    p: &BeamProperties,
    length: f64,
    shear: ShearIntegration,
    local: &ElementVector,
    rate: Option<(&ElementVector, f64)>,
) -> ElementResponse {
    let jacobian = 0.5 * length;
    let mut out = ElementResponse {
        force: ElementVector::zeros(),
        damping_force: ElementVector::zeros(),
        strain_energy: 0.0,
        dissipation: 0.0,
    };
    let mut add = |rule: &[(f64, f64)], shear_term: bool, axial_bending: bool| {
        for &(r, weight) in rule {
            let sec = section(length, local, r);
            let w = weight * jacobian;
            let e = sec.strains;
            let mut terms: [(f64, f64, &ElementVector); 3] = [
                (0.0, 0.0, &sec.b_axial),
                (0.0, 0.0, &sec.b_bending),
                (0.0, 0.0, &sec.b_shear),
            ];
            if axial_bending {
                terms[0].0 = p.axial_stiffness;
                terms[0].1 = e.axial_strain;
                terms[1].0 = p.bending_stiffness;
                terms[1].1 = e.curvature;
            }
            if shear_term {
                terms[2].0 = p.shear_stiffness;
                terms[2].1 = e.shear_strain;
            }
            for (stiffness, strain, b) in terms {
                if stiffness == 0.0 {
                    continue;
                }
                out.force += *b * (w * stiffness * strain);
                out.strain_energy += 0.5 * w * stiffness * strain * strain;
                if let Some((nu, beta)) = rate {
                    let strain_rate = b.dot(nu);
                    out.damping_force += *b * (w * beta * stiffness * strain_rate);
                    out.dissipation += w * beta * stiffness * strain_rate * strain_rate;
                }
            }
        }
    };
    match shear {
        ShearIntegration::Reduced => add(&GAUSS_2, true, true),
        ShearIntegration::Full => {
            add(&GAUSS_2, false, true);
            add(&GAUSS_3, true, false);
        }
    }
    out
}

/// Tangent stiffness K_T = d f / d local [N/m, N, N m] (material and geometric parts) of an
/// element of length `length` \[m\] with properties `p` at the local dofs `local`.
pub fn tangent(
    p: &BeamProperties,
    length: f64,
    shear: ShearIntegration,
    local: &ElementVector,
) -> ElementMatrix {
    let jacobian = 0.5 * length;
    let mut k = ElementMatrix::zeros();
    let mut add = |rule: &[(f64, f64)], shear_term: bool, axial_bending: bool| {
        for &(r, weight) in rule {
            let sec = section(length, local, r);
            let w = weight * jacobian;
            let e = sec.strains;
            let (normal, shear_force) = (
                if axial_bending {
                    p.axial_stiffness * e.axial_strain
                } else {
                    0.0
                },
                if shear_term {
                    p.shear_stiffness * e.shear_strain
                } else {
                    0.0
                },
            );
            if axial_bending {
                k.ger(w * p.axial_stiffness, &sec.b_axial, &sec.b_axial, 1.0);
                k.ger(w * p.bending_stiffness, &sec.b_bending, &sec.b_bending, 1.0);
            }
            if shear_term {
                k.ger(w * p.shear_stiffness, &sec.b_shear, &sec.b_shear, 1.0);
            }
            // Geometric part: N d2(eps) + Q d2(gamma).
            let [c, s] = sec.a;
            let t = [-s, c];
            let a = [c, s];
            // Translation (i, axis) x rotation j: N_i' N_j (N t[axis] - Q a[axis]).
            let coupling = [
                normal * t[0] - shear_force * a[0],
                normal * t[1] - shear_force * a[1],
            ];
            let rotation = -normal * (1.0 + e.axial_strain) - shear_force * e.shear_strain;
            for i in 0..NODE_COUNT {
                for j in 0..NODE_COUNT {
                    for axis in 0..2 {
                        let value = w * sec.dn[i] * sec.n[j] * coupling[axis];
                        k[(3 * i + axis, 3 * j + 2)] += value;
                        k[(3 * j + 2, 3 * i + axis)] += value;
                    }
                    k[(3 * i + 2, 3 * j + 2)] += w * sec.n[i] * sec.n[j] * rotation;
                }
            }
        }
    };
    match shear {
        ShearIntegration::Reduced => add(&GAUSS_2, true, true),
        ShearIntegration::Full => {
            add(&GAUSS_2, false, true);
            add(&GAUSS_3, true, false);
        }
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::element::local_stiffness;

    fn section_properties() -> BeamProperties {
        // A 25 x 10 mm steel bar.
        let (b, h, e, g) = (0.025, 0.010, 2.1e11, 2.1e11 / 2.6);
        BeamProperties {
            axial_stiffness: e * b * h,
            bending_stiffness: e * b * h.powi(3) / 12.0,
            shear_stiffness: 5.0 / 6.0 * g * b * h,
            mass_per_length: 7850.0 * b * h,
            rotary_inertia_per_length: 7850.0 * b * h.powi(3) / 12.0,
        }
    }

    fn some_dofs(scale: f64) -> ElementVector {
        ElementVector::from_column_slice(&[0.3, -0.2, 0.1, -0.4, 0.7, 0.5, 0.2, 0.9, -0.3]) * scale
    }

    /// At small displacements the force is K0 d and the tangent K0 (the linear element).
    #[test]
    fn small_displacements_give_the_linear_element() {
        let p = section_properties();
        let length = 0.1;
        for shear in [ShearIntegration::Reduced, ShearIntegration::Full] {
            let k0 = local_stiffness(&p, length, shear);
            let d = some_dofs(1e-9);
            let f = evaluate(&p, length, shear, &d, None).force;
            let linear = k0 * d;
            assert!((f - linear).norm() <= 1e-8 * linear.norm(), "{shear:?}");
            let kt = tangent(&p, length, shear, &ElementVector::zeros());
            assert!((kt - k0).norm() <= 1e-12 * k0.norm(), "{shear:?}");
        }
    }

    /// A large rigid rotation about node 1 and a translation strain nothing.
    #[test]
    fn rigid_motions_are_strain_free() {
        let p = section_properties();
        let length = 0.2;
        let angle: f64 = 1.1;
        let (s, c) = angle.sin_cos();
        let mut d = ElementVector::zeros();
        for (i, x) in [0.0, 0.5 * length, length].into_iter().enumerate() {
            d[3 * i] = (c - 1.0) * x + 0.03;
            d[3 * i + 1] = s * x - 0.02;
            d[3 * i + 2] = angle;
        }
        let response = evaluate(&p, length, ShearIntegration::Reduced, &d, None);
        assert!(response.force.norm() <= 1e-6, "{}", response.force.norm());
        assert!(response.strain_energy <= 1e-14);
    }

    /// The tangent is the derivative of the force (central differences) at a large
    /// deformation, and the force the derivative of the strain energy.
    #[test]
    fn tangent_and_force_are_derivatives() {
        let p = section_properties();
        let length = 0.1;
        for shear in [ShearIntegration::Reduced, ShearIntegration::Full] {
            let d = some_dofs(0.02);
            let kt = tangent(&p, length, shear, &d);
            let f = evaluate(&p, length, shear, &d, None).force;
            let step = 1e-7;
            for j in 0..9 {
                let mut plus = d;
                let mut minus = d;
                plus[j] += step;
                minus[j] -= step;
                let fp = evaluate(&p, length, shear, &plus, None);
                let fm = evaluate(&p, length, shear, &minus, None);
                let column = (fp.force - fm.force) / (2.0 * step);
                let error = (column - kt.column(j)).norm();
                assert!(error <= 1e-6 * kt.norm(), "{shear:?} column {j}: {error:e}");
                let energy = (fp.strain_energy - fm.strain_energy) / (2.0 * step);
                assert!(
                    (energy - f[j]).abs() <= 1e-6 * f.norm(),
                    "{shear:?} dof {j}: {energy} vs {}",
                    f[j]
                );
            }
            assert!((kt - kt.transpose()).norm() <= 1e-9 * kt.norm());
        }
    }

    /// The damping force is beta times the tangent's material part on the rate, and its
    /// power the dissipation.
    #[test]
    fn damping_acts_on_strain_rates() {
        let p = section_properties();
        let length = 0.1;
        let d = some_dofs(0.01);
        let nu = some_dofs(0.3).map(|x| x.sin());
        let beta = 1.5e-4;
        let r = evaluate(&p, length, ShearIntegration::Reduced, &d, Some((&nu, beta)));
        assert!((r.damping_force.dot(&nu) - r.dissipation).abs() <= 1e-12 * r.dissipation);
        assert!(r.dissipation > 0.0);
        // Small displacements: beta K0 nu.
        let small = some_dofs(1e-10);
        let r0 = evaluate(
            &p,
            length,
            ShearIntegration::Reduced,
            &small,
            Some((&nu, beta)),
        );
        let linear = local_stiffness(&p, length, ShearIntegration::Reduced) * nu * beta;
        assert!((r0.damping_force - linear).norm() <= 1e-8 * linear.norm());
    }
}
