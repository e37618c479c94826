//! 3-node quadratic isoparametric Timoshenko beam element for planar linkages.
//!
//! # Geometry and interpolation
//!
//! A straight element of length `L` \[m\] is mapped on the natural coordinate `r` in [-1, 1]:
//! node 1 at `r = -1` (local `x = 0`), node 2 at the midpoint (`r = 0`, `x = L/2`) and node 3 at
//! `r = +1` (`x = L`), with
//!
//! ```text
//! N1(r) = r (r - 1) / 2,     N2(r) = 1 - r^2,     N3(r) = r (r + 1) / 2,
//! x(r)  = (1 + r) L / 2,     det J = dx/dr = L / 2  (constant),     dN_i/dx = (2 / L) dN_i/dr.
//! ```
//!
//! The same shape functions interpolate the three nodal dofs (`u`, `v`: centre-line
//! displacement \[m\]; `psi`: rotation of the section normal \[rad\], counter-clockwise positive).
//! Element vectors and matrices use the dof order
//!
//! ```text
//! (u1, v1, psi1, u2, v2, psi2, u3, v3, psi3).
//! ```
//!
//! # Section strains (local frame, `x` along the element)
//!
//! ```text
//! axial strain   eps   = du/dx          = sum_i dN_i/dx u_i                      [-]
//! curvature      kappa = dpsi/dx        = sum_i dN_i/dx psi_i                    [1/m]
//! shear strain   gamma = dv/dx - psi    = sum_i (dN_i/dx v_i - N_i psi_i)        [-]
//! ```
//!
//! # Element matrices
//!
//! With `EA` \[N\], `EI` [N m^2], `kGA` \[N\], `rho A` [kg/m] and `rho I` [kg m] (see
//! [`BeamProperties`]) and `B_a`, `B_b`, `B_s` the rows giving `eps`, `kappa`, `gamma` from the
//! element dofs:
//!
//! ```text
//! K0  = integral_0^L [ EA B_a^T B_a + EI B_b^T B_b + kGA B_s^T B_s ] dx          (local frame)
//! M   = integral_0^L N^T diag(rho A, rho A, rho I) N dx                            (any frame)
//! K_G = integral_0^L N(x) G^T G dx,   G = [0, dN_i/dx, 0]_i picks the local dv/dx  (local frame)
//! ```
//!
//! where `N(x)` \[N\] is the axial force, tension positive, linear along the element. Every
//! integral is evaluated by Gauss quadrature on `r` with weight `det J = L/2`. The axial and
//! bending integrands are quadratic in `r` and the 2-point rule integrates them exactly; the
//! mass integrand is quartic (exact with 3 points); the geometric-stiffness integrand is cubic
//! (exact with 2 points). The shear integrand is quartic: the full 3-point rule integrates it
//! exactly but over-constrains thin beams (shear locking), while the reduced 2-point rule
//! ([`ShearIntegration::Reduced`], the default) removes the locking without spurious
//! zero-energy modes.
//!
//! # Second-order expansion (level `stiffened`)
//!
//! The exact (Reissner) strains of [`crate::fem::reissner`] in the element's rigid frame,
//! expanded in the local dofs d about the rigid configuration, are eps = eps1 + eps2 + ...,
//! gamma = gamma1 + gamma2 + ..., kappa = psi' with
//!
//! ```text
//! eps1 = u',   eps2 = psi v' - psi^2 / 2 = (v'^2 - (v' - psi)^2) / 2,
//! gamma1 = v' - psi,   gamma2 = -psi u',
//! ```
//!
//! so the strain energy is U = U2 + U3 + O(d^4) with U2 = 1/2 d^T K0 d and the cubic term
//! U3 = integral EA eps1 eps2 + kGA gamma1 gamma2 dx ([`cubic_energy`]: U3, its gradient and
//! Hessian). Its Hessian holds the geometric stiffness of the section forces N = EA eps1,
//! Q = kGA gamma1 of d,
//!
//! ```text
//! K_G = integral N d2(eps2) + Q d2(gamma2) dx
//!     = integral N (G_v G_psi^T + G_psi G_v^T - G_psi G_psi^T) - Q (G_u G_psi^T + G_psi G_u^T) dx
//! ```
//!
//! ([`consistent_geometric_stiffness`]; G_u, G_v, G_psi the rows of u', v', psi), i.e. the
//! energy N (v'^2 - (v' - psi)^2) / 2 - Q psi u': the textbook K_G above (N v'^2 / 2) less
//! N (v' - psi)^2 / 2 and the shear force's term, which is the exact tangent at the stressed
//! rigid configuration. The stiffened level takes N and Q of the kineto-static deflection
//! (linear statics at the configuration, loads included), so its equations stay linear.
//! Neither K_G annihilates a rigid rotation rho of the element: rho^T K_G d = integral
//! N v' - Q u' dx, the moment of the section forces turning with the element, which the
//! stiffened level carries in the crank torque ([`crate::fem::assembly`]).
//!
//! # Frames
//!
//! The element's rigid angle `t` \[rad\] is measured from the global X axis to the local `x`
//! axis. The transformation `T_m` is block-diagonal with, per node,
//!
//! ```text
//! R(t) = [[cos t, -sin t, 0],
//!         [sin t,  cos t, 0],
//!         [0,      0,     1]],      d_global = T_m d_local,      K = T_m K0 T_m^T.
//! ```
//!
//! Because the shape functions are the same in every frame, `T_m M T_m^T = M`: the mass matrix
//! is constant while the stiffness rotates with the link.
//!
//! All kernels work on fixed-size `nalgebra` types and do not allocate.

use nalgebra::{SMatrix, SVector};

/// 9x9 element matrix, dof order (u1, v1, psi1, u2, v2, psi2, u3, v3, psi3); node 1 at r = -1
/// (x = 0), node 2 the midpoint (r = 0), node 3 at r = +1 (x = L). Units follow the dofs:
/// stiffness entries in N/m, N and N m; mass entries in kg, kg m and kg m^2.
pub type ElementMatrix = SMatrix<f64, 9, 9>;

/// 9-component element vector in the dof order of [`ElementMatrix`]: displacements
/// (m, m, rad per node) or generalized forces (N, N, N m per node).
pub type ElementVector = SVector<f64, 9>;

/// Number of nodes of the element [-].
pub const NODE_COUNT: usize = 3;

/// Number of dofs per node (u \[m\], v \[m\], psi \[rad\]) [-].
pub const DOFS_PER_NODE: usize = 3;

/// Number of dofs of the element [-].
pub const ELEMENT_DOFS: usize = NODE_COUNT * DOFS_PER_NODE;

/// Natural coordinates of the nodes 1, 2, 3 [-].
pub const NODE_NATURAL_COORDINATES: [f64; NODE_COUNT] = [-1.0, 0.0, 1.0];

/// Abscissa 1/sqrt(3) of the 2-point Gauss rule, where the reduced shear integration samples
/// the shear strain [-].
pub const REDUCED_SHEAR_POINT: f64 = GAUSS_2[1].0;

/// 2-point Gauss-Legendre rule on [-1, 1]: (abscissa [-], weight [-]); exact for cubics.
pub(crate) const GAUSS_2: [(f64, f64); 2] = [
    (-0.577_350_269_189_625_8, 1.0),
    (0.577_350_269_189_625_8, 1.0),
];

/// 3-point Gauss-Legendre rule on [-1, 1]: (abscissa [-], weight [-]); exact for quintics.
pub(crate) const GAUSS_3: [(f64, f64); 3] = [
    (-0.774_596_669_241_483_4, 5.0 / 9.0),
    (0.0, 8.0 / 9.0),
    (0.774_596_669_241_483_4, 5.0 / 9.0),
];

/// Section and material properties of a beam, per unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamProperties {
    /// Axial stiffness E A \[N\].
    pub axial_stiffness: f64,
    /// Bending stiffness E I [N m^2].
    pub bending_stiffness: f64,
    /// Shear stiffness k G A \[N\] (k: shear correction factor, 5/6 for a rectangle).
    pub shear_stiffness: f64,
    /// Mass per unit length rho A [kg/m].
    pub mass_per_length: f64,
    /// Rotary inertia per unit length rho I [kg m].
    pub rotary_inertia_per_length: f64,
}

/// Quadrature rule for the transverse shear term of the stiffness.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ShearIntegration {
    /// 2-point Gauss rule: locking-free, no spurious zero-energy modes (the default).
    #[default]
    Reduced,
    /// 3-point Gauss rule: integrates the shear energy exactly but locks for thin beams.
    Full,
}

/// Section strains at one point of the element, in the element's local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionStrains {
    /// Axial strain du/dx [-].
    pub axial_strain: f64,
    /// Bending curvature dpsi/dx [1/m].
    pub curvature: f64,
    /// Transverse shear strain dv/dx - psi [-].
    pub shear_strain: f64,
}

/// Quadratic shape functions `[N1, N2, N3]` [-] at the natural coordinate `r` [-]:
/// N1 = r (r - 1)/2, N2 = 1 - r^2, N3 = r (r + 1)/2.
#[inline]
pub fn shape_functions(r: f64) -> [f64; 3] {
    [0.5 * r * (r - 1.0), 1.0 - r * r, 0.5 * r * (r + 1.0)]
}

/// Derivatives `[dN1/dr, dN2/dr, dN3/dr]` [-] of the shape functions with respect to the
/// natural coordinate `r` [-]: r - 1/2, -2 r, r + 1/2.
#[inline]
pub fn shape_derivatives(r: f64) -> [f64; 3] {
    [r - 0.5, -2.0 * r, r + 0.5]
}

/// Derivatives `[dN1/dx, dN2/dx, dN3/dx]` [1/m] with respect to the local coordinate `x` \[m\]
/// at natural coordinate `r` [-], for an element of length `length` \[m\] (dr/dx = 2/L).
#[inline]
pub fn shape_derivatives_x(r: f64, length: f64) -> [f64; 3] {
    let inverse_jacobian = 2.0 / length;
    shape_derivatives(r).map(|d| d * inverse_jacobian)
}

/// Local coordinate x \[m\] (0 at node 1, `length` at node 3) of the natural coordinate `r` [-]
/// for an element of length `length` \[m\].
#[inline]
pub fn local_coordinate(r: f64, length: f64) -> f64 {
    0.5 * (1.0 + r) * length
}

/// Adds `factor * b b^T` to `matrix`.
#[inline]
fn add_outer_product(matrix: &mut ElementMatrix, factor: f64, b: &ElementVector) {
    matrix.ger(factor, b, b, 1.0);
}

/// Element stiffness K0 in the element's local frame (x along the element) [N/m, N, N m by dof
/// pair], from the strain energy density EA (du/dx)^2 + EI (dpsi/dx)^2 + kGA (dv/dx - psi)^2
/// (times 1/2) of `p`, for an element of length `length` \[m\].
///
/// The axial and bending terms are integrated exactly (2-point Gauss); the shear term with the
/// rule chosen by `shear`.
pub fn local_stiffness(p: &BeamProperties, length: f64, shear: ShearIntegration) -> ElementMatrix {
    debug_assert!(
        length > 0.0,
        "element length must be positive, got {length} m"
    );
    let jacobian = 0.5 * length;
    let mut stiffness = ElementMatrix::zeros();

    for &(r, weight) in &GAUSS_2 {
        let dn_dx = shape_derivatives_x(r, length);
        let factor = weight * jacobian;
        for i in 0..NODE_COUNT {
            for j in 0..NODE_COUNT {
                let b = factor * dn_dx[i] * dn_dx[j];
                stiffness[(3 * i, 3 * j)] += p.axial_stiffness * b;
                stiffness[(3 * i + 2, 3 * j + 2)] += p.bending_stiffness * b;
            }
        }
    }

    let rule = shear_rule(shear);
    for &(r, weight) in rule {
        let n = shape_functions(r);
        let dn_dx = shape_derivatives_x(r, length);
        let mut b_shear = ElementVector::zeros();
        for i in 0..NODE_COUNT {
            b_shear[3 * i + 1] = dn_dx[i];
            b_shear[3 * i + 2] = -n[i];
        }
        add_outer_product(
            &mut stiffness,
            weight * jacobian * p.shear_stiffness,
            &b_shear,
        );
    }
    stiffness
}

/// Consistent mass matrix [kg, kg m, kg m^2 by dof pair] of an element of length `length` \[m\]:
/// integral of N^T diag(rho A, rho A, rho I) N dx, integrated exactly (3-point Gauss).
///
/// The same in every frame: T_m M T_m^T = M for any rigid angle.
pub fn mass(p: &BeamProperties, length: f64) -> ElementMatrix {
    debug_assert!(
        length > 0.0,
        "element length must be positive, got {length} m"
    );
    let jacobian = 0.5 * length;
    let mut mass = ElementMatrix::zeros();
    for &(r, weight) in &GAUSS_3 {
        let n = shape_functions(r);
        let factor = weight * jacobian;
        for i in 0..NODE_COUNT {
            for j in 0..NODE_COUNT {
                let nn = factor * n[i] * n[j];
                mass[(3 * i, 3 * j)] += p.mass_per_length * nn;
                mass[(3 * i + 1, 3 * j + 1)] += p.mass_per_length * nn;
                mass[(3 * i + 2, 3 * j + 2)] += p.rotary_inertia_per_length * nn;
            }
        }
    }
    mass
}

/// The Gauss rule of the shear terms [(point, weight)].
fn shear_rule(shear: ShearIntegration) -> &'static [(f64, f64)] {
    match shear {
        ShearIntegration::Reduced => &GAUSS_2,
        ShearIntegration::Full => &GAUSS_3,
    }
}

/// Geometric stiffness [N/m] in the element's local frame of an element of length `length` \[m\]:
/// integral over the element of N(x) G^T G dx with G = [0, dN_i/dx, 0] per node (it picks the
/// local transverse slope dv/dx).
///
/// The axial force N(x) \[N\], tension positive, varies linearly from `axial_force[0]` at node 1
/// (x = 0) to `axial_force[1]` at node 3 (x = L). The cubic integrand is integrated exactly
/// (2-point Gauss). Only the v-v entries are non-zero.
pub fn geometric_stiffness_local(length: f64, axial_force: [f64; 2]) -> ElementMatrix {
    debug_assert!(
        length > 0.0,
        "element length must be positive, got {length} m"
    );
    let jacobian = 0.5 * length;
    let mut stiffness = ElementMatrix::zeros();
    for &(r, weight) in &GAUSS_2 {
        let dn_dx = shape_derivatives_x(r, length);
        let force = 0.5 * (1.0 - r) * axial_force[0] + 0.5 * (1.0 + r) * axial_force[1];
        let factor = weight * jacobian * force;
        for i in 0..NODE_COUNT {
            for j in 0..NODE_COUNT {
                stiffness[(3 * i + 1, 3 * j + 1)] += factor * dn_dx[i] * dn_dx[j];
            }
        }
    }
    stiffness
}

/// The cubic part of the Reissner strain energy of an element expanded about its rigid
/// configuration, at the local dofs `d` [m, rad] (see the module docs, "Second-order
/// expansion"): its value U3(d) \[J\], its gradient g(d) [N, N m] and its Hessian H(d) [N/m, N,
/// N m by dof pair], with the axial term on the 2-point Gauss rule and the shear term on the
/// rule `shear`, as the linear and the exact elements integrate them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubicEnergy {
    /// U3(d) \[J\].
    pub energy: f64,
    /// Gradient dU3/dd [N, N, N m per node].
    pub gradient: ElementVector,
    /// Hessian d2U3/dd2 [N/m, N, N m by dof pair]: the consistent geometric stiffness of the
    /// section forces of `d` plus the coupling of the axial and shear strains to the slopes.
    pub hessian: ElementMatrix,
    /// The geometric part of the Hessian, integral of N1 d2 eps2 + Q1 d2 gamma2 [N/m, N, N m].
    pub geometric: ElementMatrix,
}

/// [`CubicEnergy`] of an element of properties `p` and length `length` \[m\] at the local dofs
/// `d` [m, rad].
pub fn cubic_energy(
    p: &BeamProperties,
    length: f64,
    shear: ShearIntegration,
    d: &ElementVector,
) -> CubicEnergy {
    let jacobian = 0.5 * length;
    let mut out = CubicEnergy {
        energy: 0.0,
        gradient: ElementVector::zeros(),
        hessian: ElementMatrix::zeros(),
        geometric: ElementMatrix::zeros(),
    };
    // Rows of u', v', psi at a point and their values for d.
    let rows = |r: f64| {
        let n = shape_functions(r);
        let dn = shape_derivatives_x(r, length);
        let (mut bu, mut bv, mut bp) = (
            ElementVector::zeros(),
            ElementVector::zeros(),
            ElementVector::zeros(),
        );
        for i in 0..NODE_COUNT {
            bu[3 * i] = dn[i];
            bv[3 * i + 1] = dn[i];
            bp[3 * i + 2] = n[i];
        }
        let values = [bu.dot(d), bv.dot(d), bp.dot(d)];
        (bu, bv, bp, values)
    };
    for &(r, weight) in &GAUSS_2 {
        // eps1 = u', eps2 = psi v' - psi^2 / 2.
        let (bu, bv, bp, [du, dv, psi]) = rows(r);
        let w = weight * jacobian * p.axial_stiffness;
        let eps2 = psi * dv - 0.5 * psi * psi;
        let grad2 = bv * psi + bp * (dv - psi);
        out.energy += w * du * eps2;
        out.gradient += (bu * eps2 + grad2 * du) * w;
        out.hessian.ger(w, &bu, &grad2, 1.0);
        out.hessian.ger(w, &grad2, &bu, 1.0);
        out.hessian.ger(w * du, &bv, &bp, 1.0);
        out.hessian.ger(w * du, &bp, &bv, 1.0);
        out.hessian.ger(-w * du, &bp, &bp, 1.0);
        out.geometric.ger(w * du, &bv, &bp, 1.0);
        out.geometric.ger(w * du, &bp, &bv, 1.0);
        out.geometric.ger(-w * du, &bp, &bp, 1.0);
    }
    let rule = shear_rule(shear);
    for &(r, weight) in rule {
        // gamma1 = v' - psi, gamma2 = -psi u'.
        let (bu, bv, bp, [du, dv, psi]) = rows(r);
        let w = weight * jacobian * p.shear_stiffness;
        let gamma1 = dv - psi;
        let gamma2 = -psi * du;
        let b1 = bv - bp;
        let grad2 = -(bp * du + bu * psi);
        out.energy += w * gamma1 * gamma2;
        out.gradient += (b1 * gamma2 + grad2 * gamma1) * w;
        out.hessian.ger(w, &b1, &grad2, 1.0);
        out.hessian.ger(w, &grad2, &b1, 1.0);
        out.hessian.ger(-w * gamma1, &bu, &bp, 1.0);
        out.hessian.ger(-w * gamma1, &bp, &bu, 1.0);
        out.geometric.ger(-w * gamma1, &bu, &bp, 1.0);
        out.geometric.ger(-w * gamma1, &bp, &bu, 1.0);
    }
    out
}

/// Consistent geometric stiffness [N/m, N, N m by dof pair] in the element's local frame: the
/// second variation of the exact strains at the rigid configuration under the section forces
/// of the local dofs `d` [m, rad] (N = EA u', Q = kGA (v' - psi)),
///
/// ```text
/// K_G = integral N (G_v G_psi^T + G_psi G_v^T - G_psi G_psi^T) - Q (G_u G_psi^T + G_psi G_u^T) dx
/// ```
///
/// (G_u, G_v, G_psi the rows of u', v' and psi): the geometric part of the Hessian of
/// [`cubic_energy`], with the axial term on the 2-point rule and the shear term on `shear`'s.
/// Its energy 1/2 d^T K_G d = integral N (v'^2 - (v' - psi)^2) / 2 - Q psi u' dx.
pub fn consistent_geometric_stiffness(
    p: &BeamProperties,
    length: f64,
    shear: ShearIntegration,
    d: &ElementVector,
) -> ElementMatrix {
    let (a, b, c) = geometric_integrals(p, length, shear, d);
    let mut k = ElementMatrix::zeros();
    for i in 0..NODE_COUNT {
        for j in 0..NODE_COUNT {
            k[(3 * i + 1, 3 * j + 2)] = a[i][j];
            k[(3 * j + 2, 3 * i + 1)] = a[i][j];
            k[(3 * i, 3 * j + 2)] = -c[i][j];
            k[(3 * j + 2, 3 * i)] = -c[i][j];
            k[(3 * i + 2, 3 * j + 2)] = -b[i][j];
        }
    }
    k
}

/// Adds [`consistent_geometric_stiffness`] turned to the global frame, T_m K_G T_m^T, to `out`
/// for an element at the rigid angle of `(sin, cos)`: K_G couples only the translations to
/// the rotations and the rotations among themselves, so per node pair the turn is two rows.
pub fn add_consistent_geometric_stiffness_global(
    p: &BeamProperties,
    length: f64,
    shear: ShearIntegration,
    d: &ElementVector,
    (s, c): (f64, f64),
    out: &mut ElementMatrix,
) {
    let (a, b, q) = geometric_integrals(p, length, shear, d);
    for i in 0..NODE_COUNT {
        for j in 0..NODE_COUNT {
            // Local (u_i, psi_j) = -q_ij, (v_i, psi_j) = a_ij; global rows X = c u - s v,
            // Y = s u + c v.
            let x = -c * q[i][j] - s * a[i][j];
            let y = -s * q[i][j] + c * a[i][j];
            out[(3 * i, 3 * j + 2)] += x;
            out[(3 * j + 2, 3 * i)] += x;
            out[(3 * i + 1, 3 * j + 2)] += y;
            out[(3 * j + 2, 3 * i + 1)] += y;
            out[(3 * i + 2, 3 * j + 2)] -= b[i][j];
        }
    }
}

/// The integrals a_ij = integral N N_i' N_j, b_ij = integral N N_i N_j and
/// c_ij = integral Q N_i' N_j [N, N m, N] of the consistent geometric stiffness.
#[allow(clippy::type_complexity)]
fn geometric_integrals(
    p: &BeamProperties,
    length: f64,
    shear: ShearIntegration,
    d: &ElementVector,
) -> ([[f64; 3]; 3], [[f64; 3]; 3], [[f64; 3]; 3]) {
    let jacobian = 0.5 * length;
    // a_ij = integral N N_i' N_j, b_ij = integral N N_i N_j, c_ij = integral Q N_i' N_j.
    let (mut a, mut b, mut c) = ([[0.0; 3]; 3], [[0.0; 3]; 3], [[0.0; 3]; 3]);
    for &(r, weight) in &GAUSS_2 {
        let n = shape_functions(r);
        let dn = shape_derivatives_x(r, length);
        let du = dn[0] * d[0] + dn[1] * d[3] + dn[2] * d[6];
        let force = weight * jacobian * p.axial_stiffness * du;
        for i in 0..NODE_COUNT {
            let (fd, fn_) = (force * dn[i], force * n[i]);
            for j in 0..NODE_COUNT {
                a[i][j] += fd * n[j];
                b[i][j] += fn_ * n[j];
            }
        }
    }
    let rule = shear_rule(shear);
    for &(r, weight) in rule {
        let n = shape_functions(r);
        let dn = shape_derivatives_x(r, length);
        let gamma =
            dn[0] * d[1] + dn[1] * d[4] + dn[2] * d[7] - (n[0] * d[2] + n[1] * d[5] + n[2] * d[8]);
        let force = weight * jacobian * p.shear_stiffness * gamma;
        for i in 0..NODE_COUNT {
            let fd = force * dn[i];
            for j in 0..NODE_COUNT {
                c[i][j] += fd * n[j];
            }
        }
    }
    (a, b, c)
}

/// The quadratic form of [`consistent_geometric_stiffness`] of the local dofs `d` at the local
/// dofs `w`, without the matrix: 1/2 w^T K_G(d) w = integral N (v' psi - psi^2 / 2) -
/// integral Q u' psi \[J\] (N, Q the section forces of `d`; u', v', psi of `w`) and its gradient
/// K_G(d) w [N, N, N m per node].
pub fn geometric_energy(
    p: &BeamProperties,
    length: f64,
    shear: ShearIntegration,
    d: &ElementVector,
    w: &ElementVector,
) -> (f64, ElementVector) {
    let mut gradient = ElementVector::zeros();
    let forces = geometric_forces(p, length, shear, d);
    let energy = geometric_energy_of(&forces, length, shear, w, Some(&mut gradient));
    (energy, gradient)
}

/// The section forces of the local dofs `d` at the quadrature points of the geometric
/// stiffness's quadratic form, each times its point's weight and the Jacobian: the axial
/// force N at the two Gauss points [N m], the shear force Q at the shear rule's points
/// [N m] (unused entries 0). [`geometric_energy_of`] evaluates the form with them: a
/// displacement's section forces that serve many quadratic forms are computed once.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GeometricForces {
    axial: [f64; 2],
    shear: [f64; 3],
}

/// [`GeometricForces`] of the local dofs `d` [m, m, rad per node].
pub fn geometric_forces(
    p: &BeamProperties,
    length: f64,
    shear: ShearIntegration,
    d: &ElementVector,
) -> GeometricForces {
    let jacobian = 0.5 * length;
    let mut forces = GeometricForces::default();
    for (f, &(r, weight)) in forces.axial.iter_mut().zip(&GAUSS_2) {
        let dn = shape_derivatives_x(r, length);
        *f = weight * jacobian * p.axial_stiffness * (dn[0] * d[0] + dn[1] * d[3] + dn[2] * d[6]);
    }
    for (f, &(r, weight)) in forces.shear.iter_mut().zip(shear_rule(shear)) {
        let n = shape_functions(r);
        let dn = shape_derivatives_x(r, length);
        let gamma =
            dn[0] * d[1] + dn[1] * d[4] + dn[2] * d[7] - (n[0] * d[2] + n[1] * d[5] + n[2] * d[8]);
        *f = weight * jacobian * p.shear_stiffness * gamma;
    }
    forces
}

/// [`geometric_energy`] of the section forces `forces` (of the same `length` \[m\] and
/// `shear` rule) at the local dofs `w`: the energy \[J\], and the gradient [N, N, N m per node]
/// added into `gradient` if given.
pub fn geometric_energy_of(
    forces: &GeometricForces,
    length: f64,
    shear: ShearIntegration,
    w: &ElementVector,
    mut gradient: Option<&mut ElementVector>,
) -> f64 {
    let mut energy = 0.0;
    let field = |values: &[f64; 3], x: &ElementVector, offset: usize| {
        values[0] * x[offset] + values[1] * x[3 + offset] + values[2] * x[6 + offset]
    };
    for (&force, &(r, _)) in forces.axial.iter().zip(&GAUSS_2) {
        let n = shape_functions(r);
        let dn = shape_derivatives_x(r, length);
        let (slope, psi) = (field(&dn, w, 1), field(&n, w, 2));
        energy += force * (slope * psi - 0.5 * psi * psi);
        if let Some(gradient) = gradient.as_deref_mut() {
            for i in 0..NODE_COUNT {
                gradient[3 * i + 1] += force * dn[i] * psi;
                gradient[3 * i + 2] += force * (slope - psi) * n[i];
            }
        }
    }
    for (&force, &(r, _)) in forces.shear.iter().zip(shear_rule(shear)) {
        let n = shape_functions(r);
        let dn = shape_derivatives_x(r, length);
        let (stretch, psi) = (field(&dn, w, 0), field(&n, w, 2));
        energy -= force * stretch * psi;
        if let Some(gradient) = gradient.as_deref_mut() {
            for i in 0..NODE_COUNT {
                gradient[3 * i] -= force * dn[i] * psi;
                gradient[3 * i + 2] -= force * stretch * n[i];
            }
        }
    }
    energy
}

/// Transformation T_m [-] from local to global dofs of an element whose local x axis makes the
/// angle `angle` \[rad\] with the global X axis: block-diagonal with [[c, -s, 0], [s, c, 0],
/// [0, 0, 1]] per node (c = cos, s = sin), so that d_global = T_m d_local.
pub fn rotation(angle: f64) -> ElementMatrix {
    let (s, c) = angle.sin_cos();
    let mut t = ElementMatrix::zeros();
    for node in 0..NODE_COUNT {
        let a = 3 * node;
        t[(a, a)] = c;
        t[(a, a + 1)] = -s;
        t[(a + 1, a)] = s;
        t[(a + 1, a + 1)] = c;
        t[(a + 2, a + 2)] = 1.0;
    }
    t
}

/// Rotates a symmetric element matrix (stiffness, geometric stiffness, mass) from the local
/// frame to the global frame, T_m A T_m^T, for an element at the rigid angle `angle` \[rad\]
/// (units of `local` are kept). See [`to_global_symmetric`], which writes into given storage.
pub fn to_global(local: &ElementMatrix, angle: f64) -> ElementMatrix {
    let mut global = ElementMatrix::zeros();
    to_global_symmetric(local, angle.sin_cos(), &mut global);
    global
}

/// [`to_global`] into `out`, from the angle's `(sin, cos)`: rotates the upper node blocks
/// R A_ab R^T (R the 3x3 node rotation, turning u and v) and mirrors them; exact, with no
/// dense 9x9 product and no copy of the matrix. Only the upper node blocks of `local` are
/// read: it must be symmetric.
pub fn to_global_symmetric(local: &ElementMatrix, (s, c): (f64, f64), out: &mut ElementMatrix) {
    for a in 0..NODE_COUNT {
        for b in a..NODE_COUNT {
            let (r, q) = (3 * a, 3 * b);
            // P = R A_ab: rows 0 and 1 of the block turn, row 2 stays.
            let mut p = [[0.0; 3]; 3];
            for j in 0..3 {
                let (x, y) = (local[(r, q + j)], local[(r + 1, q + j)]);
                p[0][j] = c * x - s * y;
                p[1][j] = s * x + c * y;
                p[2][j] = local[(r + 2, q + j)];
            }
            // G = P R^T: columns 0 and 1 turn, column 2 stays.
            for (i, row) in p.iter().enumerate() {
                let g = [c * row[0] - s * row[1], s * row[0] + c * row[1], row[2]];
                for (j, &value) in g.iter().enumerate() {
                    out[(r + i, q + j)] = value;
                    out[(q + j, r + i)] = value;
                }
            }
        }
    }
}

/// [`to_global_symmetric`] with a rotation of its own for each node: block (a, b) of `out` is
/// R(t_a) A_ab R(t_b)^T with `angles[a]` = (sin t_a, cos t_a). With t_a = t - gamma_a it
/// gives B^T T A T^T B, the global matrix in node bases turned by gamma_a.
pub fn to_global_symmetric_per_node(
    local: &ElementMatrix,
    angles: [(f64, f64); NODE_COUNT],
    out: &mut ElementMatrix,
) {
    for a in 0..NODE_COUNT {
        let (sa, ca) = angles[a];
        for (b, &(sb, cb)) in angles.iter().enumerate().skip(a) {
            let (r, q) = (3 * a, 3 * b);
            let mut p = [[0.0; 3]; 3];
            for j in 0..3 {
                let (x, y) = (local[(r, q + j)], local[(r + 1, q + j)]);
                p[0][j] = ca * x - sa * y;
                p[1][j] = sa * x + ca * y;
                p[2][j] = local[(r + 2, q + j)];
            }
            for (i, row) in p.iter().enumerate() {
                let g = [cb * row[0] - sb * row[1], sb * row[0] + cb * row[1], row[2]];
                for (j, &value) in g.iter().enumerate() {
                    out[(r + i, q + j)] = value;
                    out[(q + j, r + i)] = value;
                }
            }
        }
    }
}

/// Element dofs in the local frame, T_m^T d, from the dofs `global` in the global frame
/// (m, m, rad per node) of an element at the rigid angle `angle` \[rad\].
pub fn to_local_dofs(global: &ElementVector, angle: f64) -> ElementVector {
    to_local_dofs_rotated(global, angle.sin_cos())
}

/// [`to_local_dofs`] from the angle's `(sin, cos)`.
#[inline]
pub fn to_local_dofs_rotated(global: &ElementVector, (s, c): (f64, f64)) -> ElementVector {
    let mut local = *global;
    for node in 0..NODE_COUNT {
        let a = 3 * node;
        let (x, y) = (global[a], global[a + 1]);
        local[a] = c * x + s * y;
        local[a + 1] = -s * x + c * y;
    }
    local
}

/// Element dofs in the global frame, T_m d, from the dofs `local` in the local frame
/// (m, m, rad per node) of an element at the rigid angle `angle` \[rad\]; also rotates element
/// force vectors (N, N, N m per node).
pub fn to_global_dofs(local: &ElementVector, angle: f64) -> ElementVector {
    to_local_dofs(local, -angle)
}

/// Consistent nodal load [N, N, N m per node] of a uniform distributed load
/// `load_per_length` = (q_x [N/m], q_y [N/m], m [N m/m]) on an element of length `length` \[m\]:
/// integral of N^T q dx, i.e. L/6, 2L/3, L/6 of each component at nodes 1, 2, 3. The load
/// components are taken in the frame the result is wanted in (the integral is frame-invariant).
pub fn consistent_load(length: f64, load_per_length: [f64; 3]) -> ElementVector {
    let node_weights = [length / 6.0, 2.0 * length / 3.0, length / 6.0];
    let mut load = ElementVector::zeros();
    for (node, weight) in node_weights.iter().enumerate() {
        for (component, q) in load_per_length.iter().enumerate() {
            load[3 * node + component] = weight * q;
        }
    }
    load
}

/// Section strains at the natural coordinate `r` [-] of an element of length `length` \[m\],
/// from the element dofs `local_dofs` in the element's LOCAL frame (m, m, rad per node).
pub fn strains(length: f64, local_dofs: &ElementVector, r: f64) -> SectionStrains {
    let n = shape_functions(r);
    let dn_dx = shape_derivatives_x(r, length);
    let mut axial_strain = 0.0;
    let mut curvature = 0.0;
    let mut shear_strain = 0.0;
    for i in 0..NODE_COUNT {
        let (u, v, psi) = (
            local_dofs[3 * i],
            local_dofs[3 * i + 1],
            local_dofs[3 * i + 2],
        );
        axial_strain += dn_dx[i] * u;
        curvature += dn_dx[i] * psi;
        shear_strain += dn_dx[i] * v - n[i] * psi;
    }
    SectionStrains {
        axial_strain,
        curvature,
        shear_strain,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector, SymmetricEigen};
    use std::f64::consts::PI;

    /// Steel: Young's modulus [Pa], Poisson's ratio [-], density [kg/m^3].
    const YOUNG: f64 = 2.1e11;
    const POISSON: f64 = 0.3;
    const DENSITY: f64 = 7850.0;
    /// Shear correction factor of a rectangle [-].
    const SHEAR_CORRECTION: f64 = 5.0 / 6.0;

    /// Properties of a solid rectangular steel section, width `b` [m], depth `h` [m].
    fn rectangle(b: f64, h: f64) -> BeamProperties {
        let area = b * h;
        let second_moment = b * h.powi(3) / 12.0;
        let shear_modulus = YOUNG / (2.0 * (1.0 + POISSON));
        BeamProperties {
            axial_stiffness: YOUNG * area,
            bending_stiffness: YOUNG * second_moment,
            shear_stiffness: SHEAR_CORRECTION * shear_modulus * area,
            mass_per_length: DENSITY * area,
            rotary_inertia_per_length: DENSITY * second_moment,
        }
    }

    fn relative_error(value: f64, reference: f64) -> f64 {
        ((value - reference) / reference).abs()
    }

    fn max_abs(m: &ElementMatrix) -> f64 {
        m.iter().fold(0.0, |acc, x| acc.max(x.abs()))
    }

    /// Global matrices of a straight beam of `elements` equal elements along the direction
    /// `angle` from the origin; node k at distance k * length / (2 elements).
    struct Assembly {
        stiffness: DMatrix<f64>,
        mass: DMatrix<f64>,
        geometric_stiffness: DMatrix<f64>,
    }

    fn assemble(
        p: &BeamProperties,
        length: f64,
        elements: usize,
        angle: f64,
        shear: ShearIntegration,
        axial_force: f64,
    ) -> Assembly {
        let dofs = 3 * (2 * elements + 1);
        let element_length = length / elements as f64;
        let k = to_global(&local_stiffness(p, element_length, shear), angle);
        let m = mass(p, element_length);
        let kg = to_global(
            &geometric_stiffness_local(element_length, [axial_force, axial_force]),
            angle,
        );
        let mut assembly = Assembly {
            stiffness: DMatrix::zeros(dofs, dofs),
            mass: DMatrix::zeros(dofs, dofs),
            geometric_stiffness: DMatrix::zeros(dofs, dofs),
        };
        for e in 0..elements {
            let offset = 6 * e;
            for i in 0..ELEMENT_DOFS {
                for j in 0..ELEMENT_DOFS {
                    assembly.stiffness[(offset + i, offset + j)] += k[(i, j)];
                    assembly.mass[(offset + i, offset + j)] += m[(i, j)];
                    assembly.geometric_stiffness[(offset + i, offset + j)] += kg[(i, j)];
                }
            }
        }
        assembly
    }

    /// Submatrix on the free dofs.
    fn restrict(matrix: &DMatrix<f64>, free: &[usize]) -> DMatrix<f64> {
        DMatrix::from_fn(free.len(), free.len(), |i, j| matrix[(free[i], free[j])])
    }

    fn free_dofs(total: usize, fixed: &[usize]) -> Vec<usize> {
        (0..total).filter(|d| !fixed.contains(d)).collect()
    }

    /// Generalized eigenpairs of K phi = omega^2 M phi (M symmetric positive definite) by
    /// Cholesky of M and a symmetric eigensolution of L^-1 K L^-T; ascending eigenvalues with
    /// their eigenvectors phi.
    fn generalized_eigen(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Vec<(f64, DVector<f64>)> {
        let l = m
            .clone()
            .cholesky()
            .expect("mass matrix is positive definite")
            .l();
        let l_inverse = l
            .clone()
            .try_inverse()
            .expect("Cholesky factor is invertible");
        let a = &l_inverse * k * l_inverse.transpose();
        let a = 0.5 * (&a + a.transpose());
        let eigen = SymmetricEigen::new(a);
        let mut pairs: Vec<(f64, DVector<f64>)> = (0..eigen.eigenvalues.len())
            .map(|i| {
                let y = eigen.eigenvectors.column(i).into_owned();
                (eigen.eigenvalues[i], l_inverse.transpose() * y)
            })
            .collect();
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        pairs
    }

    // ---------------------------------------------------------------- shape functions

    #[test]
    fn gauss_abscissae_are_the_legendre_roots() {
        assert!((GAUSS_2[1].0 - (1.0f64 / 3.0).sqrt()).abs() <= f64::EPSILON);
        assert!((GAUSS_3[2].0 - (3.0f64 / 5.0).sqrt()).abs() <= f64::EPSILON);
        assert_eq!(GAUSS_2[0].0, -GAUSS_2[1].0);
        assert_eq!(GAUSS_3[0].0, -GAUSS_3[2].0);
        let w3: f64 = GAUSS_3.iter().map(|g| g.1).sum();
        assert!((w3 - 2.0).abs() < 1e-15);
    }

    #[test]
    fn shape_functions_partition_unity_and_interpolate_nodes() {
        for &r in &[-1.0, -0.73, -0.2, 0.0, 0.31, 0.9, 1.0] {
            let n = shape_functions(r);
            let dn = shape_derivatives(r);
            assert!(
                (n.iter().sum::<f64>() - 1.0).abs() < 1e-15,
                "sum N at r = {r}"
            );
            assert!(dn.iter().sum::<f64>().abs() < 1e-15, "sum dN/dr at r = {r}");
            // Linear completeness: sum N_i r_i = r, sum dN_i/dr r_i = 1.
            let x: f64 = (0..3).map(|i| n[i] * NODE_NATURAL_COORDINATES[i]).sum();
            let dx: f64 = (0..3).map(|i| dn[i] * NODE_NATURAL_COORDINATES[i]).sum();
            assert!((x - r).abs() < 1e-15);
            assert!((dx - 1.0).abs() < 1e-15);
        }
        for (j, &rj) in NODE_NATURAL_COORDINATES.iter().enumerate() {
            let n = shape_functions(rj);
            for (i, &ni) in n.iter().enumerate() {
                let delta = if i == j { 1.0 } else { 0.0 };
                assert_eq!(ni, delta, "N{}({rj})", i + 1);
            }
        }
    }

    #[test]
    fn shape_derivatives_match_finite_differences() {
        let h = 1e-6;
        for &r in &[-0.8, -0.1, 0.45, 0.99] {
            let (plus, minus) = (shape_functions(r + h), shape_functions(r - h));
            let dn = shape_derivatives(r);
            for i in 0..3 {
                let fd = (plus[i] - minus[i]) / (2.0 * h);
                assert!((fd - dn[i]).abs() < 1e-9, "dN{}/dr at r = {r}", i + 1);
            }
        }
        let length = 0.37;
        let dx = shape_derivatives_x(0.3, length);
        let dr = shape_derivatives(0.3);
        for i in 0..3 {
            assert!((dx[i] - dr[i] * 2.0 / length).abs() < 1e-14);
        }
        assert_eq!(local_coordinate(-1.0, length), 0.0);
        assert_eq!(local_coordinate(1.0, length), length);
    }

    // ---------------------------------------------------------------- stiffness

    #[test]
    fn local_stiffness_axial_and_bending_blocks_are_exact() {
        // integral of dN_i/dx dN_j/dx dx = 1/(3L) [[7, -8, 1], [-8, 16, -8], [1, -8, 7]].
        let p = rectangle(0.02, 0.03);
        let length = 0.45;
        let reference = [[7.0, -8.0, 1.0], [-8.0, 16.0, -8.0], [1.0, -8.0, 7.0]];
        for shear in [ShearIntegration::Reduced, ShearIntegration::Full] {
            let k = local_stiffness(&p, length, shear);
            for i in 0..3 {
                for j in 0..3 {
                    let h = reference[i][j] / (3.0 * length);
                    let axial = p.axial_stiffness * h;
                    assert!((k[(3 * i, 3 * j)] - axial).abs() < 1e-12 * p.axial_stiffness);
                    // Axial decoupled from the transverse dofs.
                    assert_eq!(k[(3 * i, 3 * j + 1)], 0.0);
                    assert_eq!(k[(3 * i, 3 * j + 2)], 0.0);
                    // v-v block is pure shear: kGA integral dN_i dN_j, same matrix.
                    let shear_vv = p.shear_stiffness * h;
                    assert!(
                        (k[(3 * i + 1, 3 * j + 1)] - shear_vv).abs() < 1e-12 * p.shear_stiffness
                    );
                }
            }
        }
        // psi-psi with the shear part removed (kGA = 0).
        let bending_only = BeamProperties {
            shear_stiffness: 0.0,
            ..p
        };
        let k = local_stiffness(&bending_only, length, ShearIntegration::Reduced);
        for i in 0..3 {
            for j in 0..3 {
                let bending = p.bending_stiffness * reference[i][j] / (3.0 * length);
                assert!((k[(3 * i + 2, 3 * j + 2)] - bending).abs() < 1e-12 * p.bending_stiffness);
            }
        }
    }

    #[test]
    fn full_shear_integration_is_exact_and_reduced_is_not() {
        // psi-psi shear part: kGA integral N_i N_j dx = kGA L/30 [[4, 2, -1], [2, 16, 2], [-1, 2, 4]].
        let p = BeamProperties {
            axial_stiffness: 0.0,
            bending_stiffness: 0.0,
            shear_stiffness: 3.0e6,
            mass_per_length: 0.0,
            rotary_inertia_per_length: 0.0,
        };
        let length = 0.6;
        let exact = [[4.0, 2.0, -1.0], [2.0, 16.0, 2.0], [-1.0, 2.0, 4.0]];
        let full = local_stiffness(&p, length, ShearIntegration::Full);
        let reduced = local_stiffness(&p, length, ShearIntegration::Reduced);
        for i in 0..3 {
            for j in 0..3 {
                let reference = p.shear_stiffness * length / 30.0 * exact[i][j];
                assert!((full[(3 * i + 2, 3 * j + 2)] - reference).abs() < 1e-9);
            }
        }
        // 2-point rule on N1^2 = r^2 (r-1)^2 / 4: sum over r = +-1/sqrt3 of (r^4 - 2r^3 + r^2)/4
        // = 2 (1/9 + 1/3)/4 = 2/9, times L/2, versus the exact 4 L / 30.
        let reduced_11 = p.shear_stiffness * length / 2.0 * (2.0 / 9.0);
        assert!((reduced[(2, 2)] - reduced_11).abs() < 1e-9);
        assert!((reduced[(2, 2)] - full[(2, 2)]).abs() > 1e-3 * full[(2, 2)]);
    }

    #[test]
    fn stiffness_has_exactly_three_rigid_modes_in_any_orientation() {
        let p = rectangle(0.02, 0.05);
        let length = 0.5;
        for shear in [ShearIntegration::Reduced, ShearIntegration::Full] {
            let k0 = local_stiffness(&p, length, shear);
            assert!((k0 - k0.transpose()).amax() < 1e-12 * max_abs(&k0));
            for &angle in &[0.0, 0.4, 1.3, PI / 2.0, 2.9, -2.2] {
                let k = to_global(&k0, angle);
                assert!((k - k.transpose()).amax() < 1e-12 * max_abs(&k));
                let eigen = SymmetricEigen::new(k);
                let mut values: Vec<f64> = eigen.eigenvalues.iter().copied().collect();
                values.sort_by(f64::total_cmp);
                let largest = values[8];
                for (index, &value) in values.iter().enumerate() {
                    if index < 3 {
                        assert!(
                            value.abs() < 1e-10 * largest,
                            "angle {angle}: eigenvalue {index} = {value} is not zero"
                        );
                    } else {
                        assert!(
                            value > 1e-7 * largest,
                            "angle {angle}: eigenvalue {index} = {value} is not positive"
                        );
                    }
                }

                // Rigid modes in global coordinates: node positions along the element.
                let (s, c) = angle.sin_cos();
                let theta = 1e-3;
                let mut translation_x = ElementVector::zeros();
                let mut translation_y = ElementVector::zeros();
                let mut rigid_rotation = ElementVector::zeros();
                for node in 0..3 {
                    let distance = 0.5 * length * node as f64;
                    let (x, y) = (distance * c, distance * s);
                    translation_x[3 * node] = 1e-3;
                    translation_y[3 * node + 1] = 1e-3;
                    rigid_rotation[3 * node] = -y * theta;
                    rigid_rotation[3 * node + 1] = x * theta;
                    rigid_rotation[3 * node + 2] = theta;
                }
                for q in [translation_x, translation_y, rigid_rotation] {
                    let force = k * q;
                    // Reference scale: a unit-norm deformation mode loads K up to the largest
                    // eigenvalue.
                    assert!(
                        force.amax() < 1e-12 * largest * q.amax(),
                        "angle {angle}: rigid mode loads the element, {}",
                        force.amax()
                    );
                }
            }
        }
    }

    #[test]
    fn to_global_equals_the_dense_product() {
        let p = rectangle(0.03, 0.02);
        let k0 = local_stiffness(&p, 0.7, ShearIntegration::Reduced);
        // A symmetric matrix with arbitrary entries as well (no zeros in any block).
        let arbitrary = ElementMatrix::from_fn(|i, j| (i as f64 + 1.0) * 0.37 - (j as f64) * 1.1);
        let general = arbitrary + arbitrary.transpose();
        for &angle in &[0.0, 0.25, 1.0, -1.7, 3.1] {
            let t = rotation(angle);
            for a in [k0, general] {
                let dense = t * a * t.transpose();
                let fast = to_global(&a, angle);
                assert!((dense - fast).amax() < 1e-13 * max_abs(&a));
            }
            let mut symmetric = ElementMatrix::zeros();
            to_global_symmetric(&k0, angle.sin_cos(), &mut symmetric);
            assert!((t * k0 * t.transpose() - symmetric).amax() < 1e-13 * max_abs(&k0));
            assert_eq!(symmetric, symmetric.transpose());
            // T is orthogonal and to_local_dofs is T^T d.
            assert!((t.transpose() * t - ElementMatrix::identity()).amax() < 1e-15);
            let d = ElementVector::from_fn(|i, _| (i as f64 * 0.7).sin());
            assert!((to_local_dofs(&d, angle) - t.transpose() * d).amax() < 1e-15);
            assert!((to_global_dofs(&d, angle) - t * d).amax() < 1e-15);
        }
        // The first local axis maps to the element direction.
        let angle = 0.6;
        let mut axial = ElementVector::zeros();
        axial[0] = 1.0;
        let global = to_global_dofs(&axial, angle);
        assert!((global[0] - angle.cos()).abs() < 1e-15);
        assert!((global[1] - angle.sin()).abs() < 1e-15);
    }

    #[test]
    fn strain_energy_from_strains_matches_full_stiffness() {
        // 1/2 d^T K0 d = 1/2 integral EA eps^2 + EI kappa^2 + kGA gamma^2 dx (exact, 3-point).
        let p = rectangle(0.02, 0.04);
        let length = 0.8;
        let d = ElementVector::from_fn(|i, _| 1e-3 * ((i as f64) * 1.3 + 0.2).cos());
        let k = local_stiffness(&p, length, ShearIntegration::Full);
        let matrix_energy = 0.5 * d.dot(&(k * d));
        let mut quadrature_energy = 0.0;
        for &(r, w) in &GAUSS_3 {
            let e = strains(length, &d, r);
            quadrature_energy += 0.5
                * w
                * 0.5
                * length
                * (p.axial_stiffness * e.axial_strain.powi(2)
                    + p.bending_stiffness * e.curvature.powi(2)
                    + p.shear_stiffness * e.shear_strain.powi(2));
        }
        assert!(relative_error(matrix_energy, quadrature_energy) < 1e-12);
    }

    // ---------------------------------------------------------------- mass

    #[test]
    fn mass_is_frame_invariant_positive_definite_and_conserves_mass() {
        let p = rectangle(0.025, 0.04);
        let length = 0.9;
        let m = mass(&p, length);
        assert!((m - m.transpose()).amax() == 0.0);
        assert!(
            m.cholesky().is_some(),
            "mass matrix is not positive definite"
        );
        let eigen = SymmetricEigen::new(m);
        assert!(eigen.eigenvalues.min() > 0.0);

        for &angle in &[0.3, 1.1, PI / 2.0, 2.5, -0.8] {
            let rotated = to_global(&m, angle);
            assert!((rotated - m).amax() < 1e-15 * max_abs(&m), "angle {angle}");
            let t = rotation(angle);
            assert!((t * m * t.transpose() - m).amax() < 1e-15 * max_abs(&m));
        }

        let block_sum = |first: usize, second: usize| -> f64 {
            let mut sum = 0.0;
            for i in 0..3 {
                for j in 0..3 {
                    sum += m[(3 * i + first, 3 * j + second)];
                }
            }
            sum
        };
        let translational_mass = p.mass_per_length * length;
        let rotary_inertia = p.rotary_inertia_per_length * length;
        assert!(relative_error(block_sum(0, 0), translational_mass) < 1e-14);
        assert!(relative_error(block_sum(1, 1), translational_mass) < 1e-14);
        assert!(relative_error(block_sum(2, 2), rotary_inertia) < 1e-14);
        assert_eq!(block_sum(0, 1), 0.0);
        assert_eq!(block_sum(0, 2), 0.0);
        assert_eq!(block_sum(1, 2), 0.0);

        // Consistent quadratic mass: rho A L/30 [[4, 2, -1], [2, 16, 2], [-1, 2, 4]].
        let pattern = [[4.0, 2.0, -1.0], [2.0, 16.0, 2.0], [-1.0, 2.0, 4.0]];
        for i in 0..3 {
            for j in 0..3 {
                let reference = translational_mass / 30.0 * pattern[i][j];
                assert!((m[(3 * i, 3 * j)] - reference).abs() < 1e-14 * translational_mass);
                assert!((m[(3 * i + 1, 3 * j + 1)] - reference).abs() < 1e-14 * translational_mass);
            }
        }

        // Kinetic energy of a rigid translation with speed V: 1/2 rho A L V^2.
        let speed = 3.0;
        let mut velocity = ElementVector::zeros();
        for node in 0..3 {
            velocity[3 * node] = speed * 0.6;
            velocity[3 * node + 1] = speed * 0.8;
        }
        let kinetic = 0.5 * velocity.dot(&(m * velocity));
        assert!(relative_error(kinetic, 0.5 * translational_mass * speed * speed) < 1e-14);
    }

    // ---------------------------------------------------------------- geometric stiffness

    #[test]
    fn geometric_stiffness_matches_closed_forms() {
        let length = 0.8;
        // Constant force: N/(3L) [[7, -8, 1], [-8, 16, -8], [1, -8, 7]] on the v dofs.
        let force = -1250.0;
        let kg = geometric_stiffness_local(length, [force, force]);
        let pattern = [[7.0, -8.0, 1.0], [-8.0, 16.0, -8.0], [1.0, -8.0, 7.0]];
        for i in 0..9 {
            for j in 0..9 {
                let reference = if i % 3 == 1 && j % 3 == 1 {
                    force / (3.0 * length) * pattern[i / 3][j / 3]
                } else {
                    0.0
                };
                assert!((kg[(i, j)] - reference).abs() < 1e-12 * force.abs());
            }
        }
        // Linear force N(x) = N1 (1 - x/L) + N3 x/L, integrated in closed form on x:
        // dN1/dx = (4x - 3L)/L^2, dN2/dx = (4L - 8x)/L^2, dN3/dx = (4x - L)/L^2.
        let (n1, n3) = (400.0, -900.0);
        let kg = geometric_stiffness_local(length, [n1, n3]);
        let l = length;
        let derivative = |i: usize, x: f64| match i {
            0 => (4.0 * x - 3.0 * l) / (l * l),
            1 => (4.0 * l - 8.0 * x) / (l * l),
            _ => (4.0 * x - l) / (l * l),
        };
        // Simpson's rule on [0, L] with 2 panels is exact for the cubic integrand.
        for i in 0..3 {
            for j in 0..3 {
                let integrand = |x: f64| {
                    let force = n1 * (1.0 - x / l) + n3 * x / l;
                    force * derivative(i, x) * derivative(j, x)
                };
                let simpson = l / 6.0 * (integrand(0.0) + 4.0 * integrand(0.5 * l) + integrand(l));
                assert!((kg[(3 * i + 1, 3 * j + 1)] - simpson).abs() < 1e-11 * 900.0 / l);
            }
        }
        // A transverse translation does no work against it; a small rigid rotation v = b x
        // stores 1/2 b^2 integral N dx = 1/2 b^2 L (N1 + N3)/2.
        let mut translation = ElementVector::zeros();
        let mut rigid_rotation = ElementVector::zeros();
        let slope = 0.7;
        for node in 0..3 {
            translation[3 * node + 1] = 0.2;
            rigid_rotation[3 * node + 1] = slope * (0.5 * l * node as f64);
        }
        assert!((kg * translation).amax() < 1e-12 * 900.0 / l);
        let energy = 0.5 * rigid_rotation.dot(&(kg * rigid_rotation));
        let reference = 0.5 * slope * slope * l * 0.5 * (n1 + n3);
        assert!(relative_error(energy, reference) < 1e-13);
    }

    // ---------------------------------------------------------------- loads and strains

    #[test]
    fn consistent_load_sums_to_the_resultant() {
        let length = 1.3;
        let q = [120.0, -45.0, 7.5];
        let load = consistent_load(length, q);
        for component in 0..3 {
            let sum: f64 = (0..3).map(|node| load[3 * node + component]).sum();
            assert!(relative_error(sum, q[component] * length) < 1e-14);
        }
        // Equivalent to the Gauss integral of N^T q (exact with 2 points for quadratics).
        let mut reference = ElementVector::zeros();
        for &(r, w) in &GAUSS_2 {
            let n = shape_functions(r);
            for node in 0..3 {
                for component in 0..3 {
                    reference[3 * node + component] += w * 0.5 * length * n[node] * q[component];
                }
            }
        }
        assert!((load - reference).amax() < 1e-13);
        // Moment resultant of q_y about node 1: q_y L^2 / 2 = sum of nodal forces times x.
        let moment: f64 = (0..3)
            .map(|node| load[3 * node + 1] * 0.5 * length * node as f64)
            .sum();
        assert!(relative_error(moment, q[1] * length * length / 2.0) < 1e-14);
    }

    #[test]
    fn rigid_motion_is_strain_free_and_fields_are_reproduced() {
        let length = 0.6;
        // Local rigid motion: u = a - y th (y = 0 on the axis), v = b + x th, psi = th.
        let (a, b, theta) = (2e-3, -1e-3, 4e-3);
        let mut rigid = ElementVector::zeros();
        for node in 0..3 {
            let x = 0.5 * length * node as f64;
            rigid[3 * node] = a;
            rigid[3 * node + 1] = b + x * theta;
            rigid[3 * node + 2] = theta;
        }
        // The same motion expressed in a rotated element from global dofs.
        let angle = 0.9;
        let global = to_global_dofs(&rigid, angle);
        let back = to_local_dofs(&global, angle);
        for &r in &[-1.0, -0.577, 0.0, 0.3, 1.0] {
            for dofs in [rigid, back] {
                let e = strains(length, &dofs, r);
                assert!(e.axial_strain.abs() < 1e-15);
                assert!(e.curvature.abs() < 1e-15);
                assert!(e.shear_strain.abs() < 1e-15);
            }
        }

        // psi = kappa x, v = kappa x^2 / 2 (shear-free pure bending), u = eps x.
        let (kappa, eps) = (0.05, 3e-4);
        let mut field = ElementVector::zeros();
        for node in 0..3 {
            let x = 0.5 * length * node as f64;
            field[3 * node] = eps * x;
            field[3 * node + 1] = 0.5 * kappa * x * x;
            field[3 * node + 2] = kappa * x;
        }
        for &r in &[-1.0, -0.4, 0.0, 0.8, 1.0] {
            let e = strains(length, &field, r);
            assert!(relative_error(e.curvature, kappa) < 1e-13, "r = {r}");
            assert!(relative_error(e.axial_strain, eps) < 1e-13, "r = {r}");
            assert!(e.shear_strain.abs() < 1e-15);
        }
        // A constant shear strain gamma0: v = gamma0 x, psi = 0.
        let gamma = 2e-4;
        let mut sheared = ElementVector::zeros();
        for node in 0..3 {
            sheared[3 * node + 1] = gamma * 0.5 * length * node as f64;
        }
        let e = strains(length, &sheared, 0.37);
        assert!(relative_error(e.shear_strain, gamma) < 1e-13);
        assert_eq!(e.curvature, 0.0);
    }

    // ---------------------------------------------------------------- cantilever

    /// Tip deflection [m] and tip rotation [rad] of a cantilever clamped at the origin, loaded
    /// at the free end by a force `force` [N] normal to its axis; also the midspan deflection.
    fn cantilever_tip(
        p: &BeamProperties,
        length: f64,
        elements: usize,
        angle: f64,
        shear: ShearIntegration,
        force: f64,
    ) -> (f64, f64, f64) {
        let assembly = assemble(p, length, elements, angle, shear, 0.0);
        let dofs = assembly.stiffness.nrows();
        let free = free_dofs(dofs, &[0, 1, 2]);
        let k = restrict(&assembly.stiffness, &free);
        let (s, c) = angle.sin_cos();
        let mut load = DVector::zeros(dofs);
        let tip = dofs - 3;
        load[tip] = -s * force;
        load[tip + 1] = c * force;
        let load = DVector::from_fn(free.len(), |i, _| load[free[i]]);
        let reduced = k
            .cholesky()
            .expect("clamped stiffness is positive definite");
        let solution = reduced.solve(&load);
        let mut d = DVector::zeros(dofs);
        for (i, &dof) in free.iter().enumerate() {
            d[dof] = solution[i];
        }
        let transverse = |node: usize| -s * d[3 * node] + c * d[3 * node + 1];
        (transverse(2 * elements), d[tip + 2], transverse(elements))
    }

    #[test]
    fn one_reduced_element_is_nodally_exact_for_a_tip_loaded_cantilever() {
        let force = 250.0;
        let length: f64 = 1.2;
        for &depth in &[0.012, 0.24] {
            // L/h = 100 (bending dominated) and L/h = 5 (shear visible).
            let p = rectangle(0.02, depth);
            let (ei, kga) = (p.bending_stiffness, p.shear_stiffness);
            let exact_tip = force * length.powi(3) / (3.0 * ei) + force * length / kga;
            let exact_rotation = force * length * length / (2.0 * ei);
            let half = 0.5 * length;
            let exact_mid =
                force / ei * (length * half * half / 2.0 - half.powi(3) / 6.0) + force * half / kga;
            for &angle in &[0.0, 0.8, -2.3] {
                let (tip, tip_rotation, mid) =
                    cantilever_tip(&p, length, 1, angle, ShearIntegration::Reduced, force);
                assert!(
                    relative_error(tip, exact_tip) < 1e-10,
                    "h {depth}: tip {tip}"
                );
                assert!(relative_error(tip_rotation, exact_rotation) < 1e-10);
                // The midside node is exact too.
                assert!(
                    relative_error(mid, exact_mid) < 1e-10,
                    "h {depth}: mid {mid}"
                );
            }
            // Refinement keeps it exact.
            for elements in [2, 3, 5] {
                let (tip, tip_rotation, mid) =
                    cantilever_tip(&p, length, elements, 0.0, ShearIntegration::Reduced, force);
                assert!(relative_error(tip, exact_tip) < 1e-10);
                assert!(relative_error(tip_rotation, exact_rotation) < 1e-10);
                assert!(relative_error(mid, exact_mid) < 1e-10);
            }
        }
    }

    #[test]
    fn full_shear_integration_locks_a_slender_cantilever() {
        let force = 10.0;
        let length: f64 = 1.0;
        let depth = 0.01; // L/h = 100
        let p = rectangle(0.01, depth);
        let exact = force * length.powi(3) / (3.0 * p.bending_stiffness)
            + force * length / p.shear_stiffness;
        let ratio = |elements: usize, shear: ShearIntegration| {
            cantilever_tip(&p, length, elements, 0.0, shear, force).0 / exact
        };

        // One Full element, in closed form with phi = EI / (kGA L^2):
        // v_tip / v_exact = 3 (240 phi^2 + 84 phi + 1) / (4 (3 phi + 1)(60 phi + 1)),
        // which tends to 3/4 as phi -> 0: without shear flexibility the element can only
        // bend with constant curvature (v' = psi forces psi linear).
        let phi = p.bending_stiffness / (p.shear_stiffness * length * length);
        let closed_form = 3.0 * (240.0 * phi * phi + 84.0 * phi + 1.0)
            / (4.0 * (3.0 * phi + 1.0) * (60.0 * phi + 1.0));
        let one = ratio(1, ShearIntegration::Full);
        assert!(
            relative_error(one, closed_form) < 1e-9,
            "one Full element: {one}"
        );
        assert!(
            one < 0.76,
            "one Full element: {one} of the exact deflection"
        );
        assert!((ratio(1, ShearIntegration::Reduced) - 1.0).abs() < 1e-10);

        // Thin limit of n Full elements: psi is the piecewise-linear nodal interpolant of the
        // exact quadratic rotation, and v_tip = integral psi dx misses the trapezoidal-rule
        // error, v_tip / v_exact = 1 - 1/(4 n^2): second-order convergence from a poor start,
        // while Reduced elements are exact on every mesh.
        let mut previous_error = 1.0 - one;
        for elements in [2, 4, 8] {
            let full = ratio(elements, ShearIntegration::Full);
            let thin_limit = 1.0 - 0.25 / (elements * elements) as f64;
            assert!(
                (full - thin_limit).abs() < 1e-3,
                "{elements} Full elements: {full} vs {thin_limit}"
            );
            let error = 1.0 - full;
            assert!(error > 0.8 * 0.25 / (elements * elements) as f64);
            assert!(error < 0.3 * previous_error);
            previous_error = error;
            let reduced = ratio(elements, ShearIntegration::Reduced);
            assert!(
                (reduced - 1.0).abs() < 1e-9,
                "{elements} Reduced: {reduced}"
            );
        }
        // Four Full elements are still more than 1 % too stiff.
        assert!(1.0 - ratio(4, ShearIntegration::Full) > 0.01);
    }

    // ---------------------------------------------------------------- vibration and buckling

    /// Pinned-pinned beam along x: v = 0 at both ends, u = 0 at x = 0.
    fn pinned_pinned_dofs(elements: usize) -> (usize, Vec<usize>) {
        let dofs = 3 * (2 * elements + 1);
        let last = 3 * 2 * elements;
        (dofs, free_dofs(dofs, &[0, 1, last + 1]))
    }

    /// Ascending bending circular frequencies [rad/s] of a pinned-pinned beam along x with a
    /// constant axial force `axial_force` [N] (tension positive), from the generalized
    /// eigenproblem; axial modes (eigenvectors with u components only) are left out.
    fn bending_frequencies(
        p: &BeamProperties,
        length: f64,
        elements: usize,
        axial_force: f64,
    ) -> Vec<f64> {
        let assembly = assemble(
            p,
            length,
            elements,
            0.0,
            ShearIntegration::Reduced,
            axial_force,
        );
        let (_, free) = pinned_pinned_dofs(elements);
        let k = restrict(
            &(&assembly.stiffness + &assembly.geometric_stiffness),
            &free,
        );
        let m = restrict(&assembly.mass, &free);
        generalized_eigen(&k, &m)
            .into_iter()
            .filter(|(_, phi)| {
                let axial: f64 = (0..free.len())
                    .filter(|&i| free[i] % 3 == 0)
                    .map(|i| phi[i] * phi[i])
                    .sum();
                axial < 1e-12 * phi.norm_squared()
            })
            .map(|(omega_squared, _)| omega_squared.sqrt())
            .collect()
    }

    /// Lower root omega [rad/s] of the Timoshenko frequency equation of a simply supported
    /// beam, mode n: rho I (rho A / kGA) w^4 - [rho A + (rho I + EI rho A / kGA) k^2] w^2
    /// + EI k^4 = 0, k = n pi / L.
    fn timoshenko_frequency(p: &BeamProperties, length: f64, mode: usize) -> f64 {
        let k = mode as f64 * PI / length;
        let a = p.rotary_inertia_per_length * p.mass_per_length / p.shear_stiffness;
        let b = -(p.mass_per_length
            + (p.rotary_inertia_per_length
                + p.bending_stiffness * p.mass_per_length / p.shear_stiffness)
                * k
                * k);
        let c = p.bending_stiffness * k.powi(4);
        // Lower root in the cancellation-free form 2c / (-b + sqrt(b^2 - 4ac)).
        let omega_squared = 2.0 * c / (-b + (b * b - 4.0 * a * c).sqrt());
        omega_squared.sqrt()
    }

    fn euler_bernoulli_frequency(p: &BeamProperties, length: f64, mode: usize) -> f64 {
        (mode as f64 * PI / length).powi(2) * (p.bending_stiffness / p.mass_per_length).sqrt()
    }

    #[test]
    fn slender_simply_supported_beam_matches_euler_bernoulli() {
        let length = 1.0;
        let p = rectangle(0.01, 0.005); // L/h = 200
        let omega = bending_frequencies(&p, length, 16, 0.0);
        for mode in 1..=3 {
            let reference = euler_bernoulli_frequency(&p, length, mode);
            let error = relative_error(omega[mode - 1], reference);
            assert!(
                error < 1e-3,
                "mode {mode}: {} vs {reference}",
                omega[mode - 1]
            );
        }
    }

    #[test]
    fn stocky_simply_supported_beam_matches_timoshenko() {
        let length = 1.0;
        let p = rectangle(0.01, 0.2); // L/h = 5
        let omega = bending_frequencies(&p, length, 16, 0.0);
        for mode in 1..=3 {
            let reference = timoshenko_frequency(&p, length, mode);
            let error = relative_error(omega[mode - 1], reference);
            assert!(
                error < 1e-3,
                "mode {mode}: {} vs {reference}",
                omega[mode - 1]
            );
            // Shear and rotary inertia lower the frequencies: 6 %, 19 %, 31 % here.
            let euler_bernoulli = euler_bernoulli_frequency(&p, length, mode);
            assert!(omega[mode - 1] < 0.95 * euler_bernoulli, "mode {mode}");
        }
    }

    #[test]
    fn timoshenko_frequency_equation_is_solved() {
        // The lower root satisfies the quartic and, for a very stiff shear section with no
        // rotary inertia, reduces to Euler-Bernoulli.
        let p = rectangle(0.01, 0.2);
        let length = 0.8;
        for mode in 1..=3 {
            let w = timoshenko_frequency(&p, length, mode);
            let k = mode as f64 * PI / length;
            let a = p.rotary_inertia_per_length * p.mass_per_length / p.shear_stiffness;
            let b = p.mass_per_length
                + (p.rotary_inertia_per_length
                    + p.bending_stiffness * p.mass_per_length / p.shear_stiffness)
                    * k
                    * k;
            let c = p.bending_stiffness * k.powi(4);
            let residual = a * w.powi(4) - b * w * w + c;
            assert!(residual.abs() < 1e-10 * c);
        }
        let rigid_shear = BeamProperties {
            shear_stiffness: 1e20 * p.shear_stiffness,
            rotary_inertia_per_length: 0.0,
            ..p
        };
        let w = timoshenko_frequency(&rigid_shear, length, 2);
        assert!(relative_error(w, euler_bernoulli_frequency(&p, length, 2)) < 1e-12);
    }

    #[test]
    fn axial_force_shifts_the_first_frequency() {
        let length = 1.0;
        let p = rectangle(0.01, 0.005); // L/h = 200
        let euler_load = PI * PI * p.bending_stiffness / (length * length);
        let unloaded = bending_frequencies(&p, length, 16, 0.0)[0];
        for factor in [-0.5, 1.0] {
            let loaded = bending_frequencies(&p, length, 16, factor * euler_load)[0];
            let reference = unloaded * (1.0 + factor).sqrt();
            assert!(
                relative_error(loaded, reference) < 1e-4,
                "N = {factor} P_E: {loaded} vs {reference}"
            );
        }
    }

    #[test]
    fn buckling_load_of_a_pinned_column_is_the_euler_load() {
        let length = 1.0;
        let elements = 16;
        let p = rectangle(0.01, 0.005); // L/h = 200
        let euler_load = PI * PI * p.bending_stiffness / (length * length);
        let assembly = assemble(&p, length, elements, 0.0, ShearIntegration::Reduced, -1.0);
        let (_, free) = pinned_pinned_dofs(elements);
        let k = restrict(&assembly.stiffness, &free);
        let compression = -restrict(&assembly.geometric_stiffness, &free);
        // K phi = lambda (-K_G) phi with -K_G only semi-definite: with K = L L^T the
        // eigenvalues of L^-1 (-K_G) L^-T are 1 / lambda.
        let l = k
            .cholesky()
            .expect("pinned stiffness is positive definite")
            .l();
        let l_inverse = l.try_inverse().expect("Cholesky factor is invertible");
        let a = &l_inverse * compression * l_inverse.transpose();
        let a = 0.5 * (&a + a.transpose());
        let largest = SymmetricEigen::new(a).eigenvalues.max();
        let critical = 1.0 / largest;
        assert!(
            relative_error(critical, euler_load) < 1e-3,
            "{critical} vs {euler_load}"
        );
        // With shear flexibility the column buckles at P_E / (1 + P_E / kGA) (Engesser).
        let engesser = euler_load / (1.0 + euler_load / p.shear_stiffness);
        assert!(critical < euler_load);
        assert!(
            relative_error(critical, engesser) < 2e-5,
            "{critical} vs {engesser}"
        );
    }

    /// The cubic energy is the third-order term of the exact (Reissner) strain energy about
    /// the rigid configuration, U(t d) = t^2 U2 + t^3 U3 + O(t^4), with its gradient and
    /// Hessian those of U3 (central differences; U3 is a cubic, so they are exact but for
    /// round-off).
    #[test]
    fn the_cubic_energy_is_the_third_order_term_of_the_exact_strain_energy() {
        let p = BeamProperties {
            axial_stiffness: 2.1e8,
            bending_stiffness: 1.2e3,
            shear_stiffness: 7.0e7,
            mass_per_length: 8.0,
            rotary_inertia_per_length: 1e-4,
        };
        let length = 0.4;
        let d = ElementVector::from_column_slice(&[
            1.0e-3, -2.0e-3, 3.0e-3, -0.5e-3, 4.0e-3, -1.0e-3, 2.0e-3, 1.0e-3, 2.5e-3,
        ]);
        for shear in [ShearIntegration::Reduced, ShearIntegration::Full] {
            let k0 = local_stiffness(&p, length, shear);
            let cubic = cubic_energy(&p, length, shear, &d);
            let exact = |t: f64| {
                crate::fem::reissner::evaluate(&p, length, shear, &(d * t), None).strain_energy
            };
            let u2 = 0.5 * d.dot(&(k0 * d));
            // U(t) - t^2 U2 = t^3 U3 + t^4 U4: Richardson on t and t/2.
            let (t, th) = (1e-2, 5e-3);
            let c = |t: f64| (exact(t) - t * t * u2) / (t * t * t);
            let u3 = 2.0 * c(th) - c(t);
            assert!(
                (u3 - cubic.energy).abs() < 1e-5 * cubic.energy.abs(),
                "{shear:?}: {u3} vs {}",
                cubic.energy
            );
            let step = 1e-6;
            for i in 0..ELEMENT_DOFS {
                let mut e = ElementVector::zeros();
                e[i] = step;
                let plus = cubic_energy(&p, length, shear, &(d + e));
                let minus = cubic_energy(&p, length, shear, &(d - e));
                let g = (plus.energy - minus.energy) / (2.0 * step);
                let scale = cubic.gradient.amax();
                assert!(
                    (g - cubic.gradient[i]).abs() < 1e-6 * scale,
                    "{shear:?} gradient {i}: {g} vs {}",
                    cubic.gradient[i]
                );
                let h = (plus.gradient - minus.gradient) / (2.0 * step);
                let hscale = cubic.hessian.amax();
                for j in 0..ELEMENT_DOFS {
                    assert!(
                        (h[j] - cubic.hessian[(j, i)]).abs() < 1e-6 * hscale,
                        "{shear:?} hessian ({j}, {i}): {} vs {}",
                        h[j],
                        cubic.hessian[(j, i)]
                    );
                }
            }
        }
    }

    /// The consistent geometric stiffness is the geometric part (N1 d2 eps2 + Q1 d2 gamma2) of
    /// the cubic energy's Hessian, term by term; its global form and its quadratic form
    /// ([`geometric_energy`]) are its own.
    #[test]
    fn the_consistent_geometric_stiffness_is_the_geometric_part_of_the_cubic_hessian() {
        let p = BeamProperties {
            axial_stiffness: 2.1e8,
            bending_stiffness: 1.2e3,
            shear_stiffness: 7.0e7,
            mass_per_length: 8.0,
            rotary_inertia_per_length: 1e-4,
        };
        let length = 0.4;
        let d = ElementVector::from_column_slice(&[
            1.0e-3, -2.0e-3, 3.0e-3, -0.5e-3, 4.0e-3, -1.0e-3, 2.0e-3, 1.0e-3, 2.5e-3,
        ]);
        for shear in [ShearIntegration::Reduced, ShearIntegration::Full] {
            let kg = consistent_geometric_stiffness(&p, length, shear, &d);
            // Its global form added in place equals the full rotation T K_G T^T.
            for angle in [0.3, -2.2] {
                let mut added = ElementMatrix::from_element(1.0);
                add_consistent_geometric_stiffness_global(
                    &p,
                    length,
                    shear,
                    &d,
                    f64::sin_cos(angle),
                    &mut added,
                );
                let turned = to_global(&kg, angle).add_scalar(1.0);
                assert!(
                    (added - turned).amax() < 1e-12 * kg.amax(),
                    "{shear:?} at {angle}"
                );
            }
            // Its quadratic form and gradient without the matrix.
            let w = ElementVector::from_fn(|i, _| (0.7 * i as f64).sin() * 1e-3);
            let (energy, gradient) = geometric_energy(&p, length, shear, &d, &w);
            let kw = kg * w;
            assert!((energy - 0.5 * w.dot(&kw)).abs() < 1e-12 * kw.amax() * w.amax());
            assert!((gradient - kw).amax() < 1e-12 * kw.amax(), "{shear:?}");
            let cubic = cubic_energy(&p, length, shear, &d);
            let scale = cubic.geometric.amax();
            assert!(scale > 0.0);
            assert!(
                (kg - cubic.geometric).amax() < 1e-12 * scale,
                "{shear:?}: {}",
                (kg - cubic.geometric).amax()
            );
        }
    }
}
