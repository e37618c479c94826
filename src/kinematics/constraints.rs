//! The constraint kinds on the natural coordinates q of a planar linkage: the global (x, y) \[m\]
//! of every moving joint. Each kind owns its residual rows g, its Jacobian entries dg/dq, the
//! right-hand side -g_theta of the path tangent and the curvature right-hand side
//! -(Jdot q' + g_theta_theta) (q' = dq/dtheta for a unit crank speed):
//!
//! ```text
//! driver     P_1 - P_0 - R(theta) e                         = 0   2 rows, e = r_1 - r_0 local
//! distance   (|P_1 - P_0|^2 - L^2) / (2 L)                  = 0   1 row
//! rigid      P_k - P_0 - a d - b J d,  d = P_1 - P_0        = 0   2 rows, linear
//! guide      (P - O) . n                                    = 0   1 row, linear
//! ```
//!
//! A revolute joint is a point shared by the bodies it joins (one pair of coordinates), so it
//! needs no equation. The driver places the crank's second joint P_1 about its ground pivot
//! P_0 at the crank angle theta (it is the crank body's distance and driver together); every
//! other body keeps the distance between its first two joints, and each further joint k of a
//! rigid body is fixed in the frame of those two by (a, b) = ((e . d_k), (e x d_k)) / |e|^2
//! with d_k = r_k - r_0 (J turns by +90 degrees). A slider's joint stays on its ground guide
//! through O with unit normal n.
//!
//! Curvature terms: the driver's -g_theta_theta = -R(theta) e, the distance's
//! -|d'|^2 / L; the linear kinds have none. Third-derivative (jerk) terms: the driver's
//! -J R(theta) e, the distance's -3 (d' . d'') / L.

use nalgebra::{DMatrix, DVector};

use super::RESIDUAL_TOLERANCE;

/// A point of a constraint.
#[derive(Debug, Clone, Copy)]
pub(super) enum End {
    /// A ground pivot at a fixed position \[m\].
    Ground([f64; 2]),
    /// A moving joint whose x coordinate is unknown number `column` (y follows it).
    Moving(usize),
}

impl End {
    pub(super) fn position(self, q: &DVector<f64>) -> [f64; 2] {
        match self {
            End::Ground(p) => p,
            End::Moving(c) => [q[c], q[c + 1]],
        }
    }

    pub(super) fn rate(self, v: &DVector<f64>) -> [f64; 2] {
        match self {
            End::Ground(_) => [0.0, 0.0],
            End::Moving(c) => [v[c], v[c + 1]],
        }
    }
}

/// Norms of a residual vector.
#[derive(Debug, Clone, Copy)]
pub(super) struct Residual {
    /// Largest |g_k| / L_k.
    pub(super) relative: f64,
    /// Largest |g_k| / (tolerance of row k); converged when at most 1.
    pub(super) excess: f64,
    /// Sum of (g_k / L_k)^2.
    pub(super) merit: f64,
}

impl Residual {
    pub(super) fn new() -> Self {
        Residual {
            relative: 0.0,
            excess: 0.0,
            merit: 0.0,
        }
    }

    /// Stores `value` as row `row` of `g` and accounts for it relative to `length` \[m\], with
    /// the absolute floor `floor` \[m\] on the row's tolerance.
    #[inline]
    pub(super) fn record(
        &mut self,
        g: &mut DVector<f64>,
        row: usize,
        value: f64,
        length: f64,
        floor: f64,
    ) {
        g[row] = value;
        let relative = value.abs() / length;
        self.relative = self.relative.max(relative);
        self.excess = self
            .excess
            .max(value.abs() / (RESIDUAL_TOLERANCE * length + floor));
        self.merit += relative * relative;
        if value.is_nan() {
            self.relative = f64::NAN;
            self.excess = f64::INFINITY;
            self.merit = f64::INFINITY;
        }
    }
}

/// The crank: its second joint at `pivot + R(theta) local` (rows 0 and 1).
#[derive(Debug, Clone)]
pub(super) struct Driver {
    /// Position of the crank's ground pivot P_0 \[m\].
    pub(super) pivot: [f64; 2],
    /// Column of the crank's second joint's x coordinate.
    pub(super) end: usize,
    /// e = r_1 - r_0, the second joint in the crank frame relative to the first \[m\]
    /// ((L, 0) for a binary crank).
    pub(super) local: [f64; 2],
    /// |e| \[m\].
    pub(super) length: f64,
}

impl Driver {
    /// R(theta) e from theta's (sin, cos).
    #[inline]
    fn rotated(&self, (s, c): (f64, f64)) -> [f64; 2] {
        let e = self.local;
        [e[0] * c - e[1] * s, e[0] * s + e[1] * c]
    }

    pub(super) fn residual(
        &self,
        q: &DVector<f64>,
        direction: (f64, f64),
        floor: f64,
        g: &mut DVector<f64>,
        out: &mut Residual,
    ) {
        let r = self.rotated(direction);
        let b = self.end;
        out.record(g, 0, q[b] - self.pivot[0] - r[0], self.length, floor);
        out.record(g, 1, q[b + 1] - self.pivot[1] - r[1], self.length, floor);
    }

    /// Column-major `a` with `n` rows.
    pub(super) fn jacobian(&self, n: usize, a: &mut [f64]) {
        a[self.end * n] = 1.0;
        a[(self.end + 1) * n + 1] = 1.0;
    }

    /// -g_theta = d(R(theta) e)/dtheta.
    pub(super) fn tangent_rhs(&self, (s, c): (f64, f64), rhs: &mut DVector<f64>) {
        let e = self.local;
        rhs[0] = -(e[0] * s + e[1] * c);
        rhs[1] = e[0] * c - e[1] * s;
    }

    /// -g_theta_theta = -R(theta) e.
    pub(super) fn curvature_rhs(&self, direction: (f64, f64), rhs: &mut DVector<f64>) {
        let r = self.rotated(direction);
        rhs[0] = -r[0];
        rhs[1] = -r[1];
    }

    /// -g_theta_theta_theta = -d3(R(theta) e)/dtheta3 = -J R(theta) e.
    pub(super) fn jerk_rhs(&self, direction: (f64, f64), rhs: &mut DVector<f64>) {
        let r = self.rotated(direction);
        rhs[0] = r[1];
        rhs[1] = -r[0];
    }
}

/// Keeps the distance between two points of one body (a binary link, or the first two joints
/// of a rigid body).
#[derive(Debug, Clone)]
pub(super) struct Distance {
    pub(super) ends: [End; 2],
    /// \[m\]
    pub(super) length: f64,
}

impl Distance {
    #[inline]
    pub(super) fn value(&self, q: &DVector<f64>) -> f64 {
        let p0 = self.ends[0].position(q);
        let p1 = self.ends[1].position(q);
        let (dx, dy) = (p1[0] - p0[0], p1[1] - p0[1]);
        (dx * dx + dy * dy - self.length * self.length) / (2.0 * self.length)
    }

    /// Fills row `row` of column-major `a` (n rows).
    #[inline]
    pub(super) fn jacobian(&self, q: &DVector<f64>, row: usize, n: usize, a: &mut [f64]) {
        let p0 = self.ends[0].position(q);
        let p1 = self.ends[1].position(q);
        let u = [(p1[0] - p0[0]) / self.length, (p1[1] - p0[1]) / self.length];
        if let End::Moving(c) = self.ends[1] {
            a[c * n + row] += u[0];
            a[(c + 1) * n + row] += u[1];
        }
        if let End::Moving(c) = self.ends[0] {
            a[c * n + row] -= u[0];
            a[(c + 1) * n + row] -= u[1];
        }
    }

    /// -(Jdot q')_row = -|d'|^2 / L.
    #[inline]
    pub(super) fn curvature(&self, tangent: &DVector<f64>) -> f64 {
        let v0 = self.ends[0].rate(tangent);
        let v1 = self.ends[1].rate(tangent);
        let (dx, dy) = (v1[0] - v0[0], v1[1] - v0[1]);
        -(dx * dx + dy * dy) / self.length
    }

    /// The third derivative's right-hand side -3 (d' . d'') / L, from the path tangent q' and
    /// curvature q'' (g''' = (3 d' . d'' + d . d''') / L).
    #[inline]
    pub(super) fn jerk(&self, tangent: &DVector<f64>, curvature: &DVector<f64>) -> f64 {
        let difference = |v: &DVector<f64>| {
            let (a, b) = (self.ends[0].rate(v), self.ends[1].rate(v));
            [b[0] - a[0], b[1] - a[1]]
        };
        let (d1, d2) = (difference(tangent), difference(curvature));
        -3.0 * (d1[0] * d2[0] + d1[1] * d2[1]) / self.length
    }
}

/// A further joint of a rigid body, fixed in the frame of the body's first two joints
/// (2 rows, linear in q).
#[derive(Debug, Clone)]
pub(super) struct RigidPoint {
    /// The body's first two joints P_0, P_1.
    pub(super) base: [End; 2],
    /// The joint P_k.
    pub(super) point: End,
    /// Coordinates of P_k - P_0 along d = P_1 - P_0 and along J d [-].
    pub(super) coefficients: [f64; 2],
    /// Size of the body (the largest distance of a joint from its first) \[m\]: the rows'
    /// tolerance scale.
    pub(super) scale: f64,
}

impl RigidPoint {
    pub(super) fn values(&self, q: &DVector<f64>) -> [f64; 2] {
        let p0 = self.base[0].position(q);
        let p1 = self.base[1].position(q);
        let pk = self.point.position(q);
        let d = [p1[0] - p0[0], p1[1] - p0[1]];
        let [a, b] = self.coefficients;
        [
            pk[0] - p0[0] - a * d[0] + b * d[1],
            pk[1] - p0[1] - a * d[1] - b * d[0],
        ]
    }

    /// Fills rows `row`, `row + 1` of column-major `a` (n rows); the entries are constant.
    pub(super) fn jacobian(&self, row: usize, n: usize, m: &mut [f64]) {
        let [a, b] = self.coefficients;
        let mut add = |end: End, block: [[f64; 2]; 2]| {
            if let End::Moving(c) = end {
                m[c * n + row] += block[0][0];
                m[(c + 1) * n + row] += block[0][1];
                m[c * n + row + 1] += block[1][0];
                m[(c + 1) * n + row + 1] += block[1][1];
            }
        };
        add(self.point, [[1.0, 0.0], [0.0, 1.0]]);
        add(self.base[1], [[-a, b], [-b, -a]]);
        add(self.base[0], [[a - 1.0, -b], [b, a - 1.0]]);
    }
}

/// A slider: a moving joint on a straight guide fixed to the ground (1 row, linear in q).
#[derive(Debug, Clone)]
pub(super) struct Guide {
    /// Column of the slider joint's x coordinate.
    pub(super) point: usize,
    /// A point O of the guide line \[m\].
    pub(super) origin: [f64; 2],
    /// Unit normal n of the guide line.
    pub(super) normal: [f64; 2],
    /// Tolerance scale of the row \[m\] (the linkage's longest body).
    pub(super) scale: f64,
}

impl Guide {
    pub(super) fn value(&self, q: &DVector<f64>) -> f64 {
        let c = self.point;
        (q[c] - self.origin[0]) * self.normal[0] + (q[c + 1] - self.origin[1]) * self.normal[1]
    }

    pub(super) fn jacobian(&self, row: usize, n: usize, a: &mut [f64]) {
        a[self.point * n + row] += self.normal[0];
        a[(self.point + 1) * n + row] += self.normal[1];
    }
}

/// Column-major storage of `jac` as a slice.
pub(super) fn columns(jac: &mut DMatrix<f64>) -> &mut [f64] {
    jac.as_mut_slice()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of each kind's residual against its Jacobian, at a random-ish q.
    #[test]
    fn jacobians_match_differences_of_the_residuals() {
        let q = DVector::from_vec(vec![0.31, -0.22, 1.07, 0.48, -0.6, 0.9]);
        let n = q.len();
        let distance = Distance {
            ends: [End::Moving(0), End::Moving(2)],
            length: 0.9,
        };
        let rigid = RigidPoint {
            base: [End::Ground([0.1, 0.2]), End::Moving(2)],
            point: End::Moving(4),
            coefficients: [0.4, -1.3],
            scale: 1.0,
        };
        let guide = Guide {
            point: 4,
            origin: [0.3, -0.1],
            normal: [0.6, 0.8],
            scale: 1.0,
        };
        let eval = |q: &DVector<f64>| {
            let r = rigid.values(q);
            [distance.value(q), r[0], r[1], guide.value(q)]
        };
        let mut jac = DMatrix::zeros(4, n);
        {
            let a = columns(&mut jac);
            distance.jacobian(&q, 0, 4, a);
            rigid.jacobian(1, 4, a);
            guide.jacobian(3, 4, a);
        }
        let h = 1e-6;
        for c in 0..n {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[c] += h;
            qm[c] -= h;
            let (gp, gm) = (eval(&qp), eval(&qm));
            for r in 0..4 {
                let fd = (gp[r] - gm[r]) / (2.0 * h);
                assert!((fd - jac[(r, c)]).abs() < 1e-8, "row {r} column {c}");
            }
        }
        // The rigid point of a body is where its coefficients put it: zero residual.
        let p0 = [0.1, 0.2];
        let p1 = [q[2], q[3]];
        let d = [p1[0] - p0[0], p1[1] - p0[1]];
        let mut on = q.clone();
        on[4] = p0[0] + 0.4 * d[0] + 1.3 * d[1];
        on[5] = p0[1] + 0.4 * d[1] - 1.3 * d[0];
        let r = rigid.values(&on);
        assert!(r[0].abs() < 1e-15 && r[1].abs() < 1e-15);
    }
}
