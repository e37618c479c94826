//! Linear algebra and Newton's method on the constraint equations g(q, theta) = 0: in-place
//! LU with partial pivoting on column slices, the 1-norm condition number (an O(n^2) upper
//! bound of ||J^-1||_1 first, the exact value from n solves only where the bound is
//! inconclusive), and a damped Newton iteration with a backtracking line search on the merit
//! sum (g_k / L_k)^2. [`Work`] holds every buffer, so nothing here allocates after
//! [`Work::new`].

use nalgebra::{DMatrix, DVector};

use super::SINGULAR_CONDITION;
use super::topology::Topology;

const MAX_NEWTON_ITERATIONS: usize = 40;
const MAX_LINE_SEARCH_HALVINGS: usize = 12;

/// Reusable storage for the Newton and linear solves.
#[derive(Debug, Clone)]
pub(super) struct Work {
    /// Jacobian, overwritten by its LU factors.
    pub(super) jac: DMatrix<f64>,
    /// Row interchanges of the LU factorization.
    pub(super) pivots: Vec<usize>,
    pub(super) g: DVector<f64>,
    g_trial: DVector<f64>,
    step: DVector<f64>,
    q_trial: DVector<f64>,
    /// Configuration at the start of a sub-step.
    pub(super) q_step: DVector<f64>,
    /// Predicted configuration of a sub-step.
    pub(super) q_predicted: DVector<f64>,
    /// Configuration at the start of a call, restored on failure.
    pub(super) q_call: DVector<f64>,
    /// Configuration before a trial revolution (see `Kinematics::rotation`).
    pub(super) q_turn: DVector<f64>,
    pub(super) column: DVector<f64>,
}

impl Work {
    pub(super) fn new(n: usize) -> Self {
        Work {
            jac: DMatrix::zeros(n, n),
            pivots: vec![0; n],
            g: DVector::zeros(n),
            g_trial: DVector::zeros(n),
            step: DVector::zeros(n),
            q_trial: DVector::zeros(n),
            q_step: DVector::zeros(n),
            q_predicted: DVector::zeros(n),
            q_call: DVector::zeros(n),
            q_turn: DVector::zeros(n),
            column: DVector::zeros(n),
        }
    }

    /// Assembles and factors J at q; returns its 1-norm condition number (infinite when a pivot
    /// vanishes). The factors stay in `jac` for [`lu_solve`].
    pub(super) fn factor_with_condition(&mut self, topo: &Topology, q: &DVector<f64>) -> f64 {
        let norm = topo.jacobian_with_norm(q, &mut self.jac);
        if !lu_factor(&mut self.jac, &mut self.pivots) {
            return f64::INFINITY;
        }
        let mut inverse_norm = 0.0_f64;
        for j in 0..topo.unknowns {
            self.column.fill(0.0);
            self.column[j] = 1.0;
            lu_solve(&self.jac, &self.pivots, &mut self.column);
            let sum: f64 = self.column.as_slice().iter().map(|v| v.abs()).sum();
            inverse_norm = inverse_norm.max(sum);
        }
        let condition = norm * inverse_norm;
        if condition.is_nan() {
            f64::INFINITY
        } else {
            condition
        }
    }

    /// Assembles and factors J at q and checks that its 1-norm condition number is at most
    /// [`SINGULAR_CONDITION`]: first against the O(n^2) bound of [`inverse_norm_bound`], and
    /// only where that bound is inconclusive with [`Work::factor_with_condition`]'s exact
    /// value. On failure returns the condition number. The factors stay in `jac`.
    pub(super) fn factor_nonsingular(
        &mut self,
        topo: &Topology,
        q: &DVector<f64>,
    ) -> Result<(), f64> {
        let norm = topo.jacobian_with_norm(q, &mut self.jac);
        if lu_factor(&mut self.jac, &mut self.pivots)
            && norm * inverse_norm_bound(&self.jac, &mut self.column) <= SINGULAR_CONDITION
        {
            return Ok(());
        }
        let condition = self.factor_with_condition(topo, q);
        if condition > SINGULAR_CONDITION {
            Err(condition)
        } else {
            Ok(())
        }
    }

    /// Damped Newton iteration on g(q, theta) = 0 from q, at least `min_iterations` of them.
    /// On failure returns the relative residual reached.
    pub(super) fn newton(
        &mut self,
        topo: &Topology,
        q: &mut DVector<f64>,
        theta: f64,
        min_iterations: usize,
    ) -> Result<(), f64> {
        let direction = theta.sin_cos();
        let mut current = topo.residual(q, direction, &mut self.g);
        for iteration in 0..MAX_NEWTON_ITERATIONS {
            if current.excess <= 1.0 && iteration >= min_iterations {
                return Ok(());
            }
            if !current.merit.is_finite() {
                return Err(current.relative);
            }
            topo.jacobian(q, &mut self.jac);
            if !lu_factor(&mut self.jac, &mut self.pivots) {
                return Err(current.relative);
            }
            self.step.copy_from(&self.g);
            lu_solve(&self.jac, &self.pivots, &mut self.step);
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..MAX_LINE_SEARCH_HALVINGS {
                for i in 0..topo.unknowns {
                    self.q_trial[i] = q[i] - alpha * self.step[i];
                }
                let trial = topo.residual(&self.q_trial, direction, &mut self.g_trial);
                if trial.merit <= (1.0 - 2e-4 * alpha) * current.merit {
                    q.copy_from(&self.q_trial);
                    std::mem::swap(&mut self.g, &mut self.g_trial);
                    current = trial;
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted {
                // An extra iteration from a converged point may not decrease the merit.
                return if current.excess <= 1.0 {
                    Ok(())
                } else {
                    Err(current.relative)
                };
            }
        }
        if current.excess <= 1.0 {
            Ok(())
        } else {
            Err(current.relative)
        }
    }
}

/// In-place LU factorization with partial pivoting; false when a pivot is zero or not finite.
pub(super) fn lu_factor(a: &mut DMatrix<f64>, pivots: &mut [usize]) -> bool {
    let n = a.nrows();
    // Column k of the (column-major) matrix is a[k n..(k + 1) n].
    let a = a.as_mut_slice();
    for k in 0..n {
        let column = &a[k * n..(k + 1) * n];
        let mut p = k;
        let mut best = column[k].abs();
        for (r, v) in column.iter().enumerate().skip(k + 1) {
            if v.abs() > best {
                best = v.abs();
                p = r;
            }
        }
        pivots[k] = p;
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        if p != k {
            for c in a.chunks_exact_mut(n) {
                c.swap(k, p);
            }
        }
        let (left, right) = a.split_at_mut((k + 1) * n);
        let column = &mut left[k * n..];
        let pivot = column[k];
        let multipliers = &mut column[k + 1..];
        for l in multipliers.iter_mut() {
            *l /= pivot;
        }
        for c in right.chunks_exact_mut(n) {
            let akc = c[k];
            if akc != 0.0 {
                for (x, l) in c[k + 1..].iter_mut().zip(multipliers.iter()) {
                    *x -= l * akc;
                }
            }
        }
    }
    true
}

/// Solves A x = b in place with the factors of [`lu_factor`].
pub(super) fn lu_solve(lu: &DMatrix<f64>, pivots: &[usize], b: &mut DVector<f64>) {
    let n = lu.nrows();
    let b = &mut b.as_mut_slice()[..n];
    for (k, &p) in pivots.iter().enumerate() {
        if p != k {
            b.swap(k, p);
        }
    }
    // Column k of the (column-major) factors is lu[k n..(k + 1) n].
    let columns = lu.as_slice();
    for (k, column) in columns.chunks_exact(n).enumerate() {
        let bk = b[k];
        for (br, l) in b[k + 1..].iter_mut().zip(&column[k + 1..]) {
            *br -= l * bk;
        }
    }
    for (k, column) in columns.chunks_exact(n).enumerate().rev() {
        b[k] /= column[k];
        let bk = b[k];
        for (br, u) in b[..k].iter_mut().zip(&column[..k]) {
            *br -= u * bk;
        }
    }
}

/// An upper bound of ||A^-1||_1 from the factors PA = LU of [`lu_factor`], in O(n^2) and
/// without solves with A: |A^-1| <= |U^-1| |L^-1| P elementwise, and each triangular
/// factor's |T^-1| is bounded by the inverse of its comparison matrix M(T) (|t_ii| on the
/// diagonal, -|t_ij| off it), whose inverse is nonnegative. The largest column sum of
/// M(U)^-1 M(L)^-1 is the largest entry of y = M(L)^-T M(U)^-T e. `work` has length n.
pub(super) fn inverse_norm_bound(lu: &DMatrix<f64>, work: &mut DVector<f64>) -> f64 {
    let n = lu.nrows();
    let columns = lu.as_slice();
    let y = &mut work.as_mut_slice()[..n];
    // M(U)^T z = e, forward: z_i = (1 + sum_{k<i} |u_ki| z_k) / |u_ii|.
    for (i, column) in columns.chunks_exact(n).enumerate() {
        let (solved, rest) = y.split_at_mut(i);
        let s: f64 = column[..i]
            .iter()
            .zip(solved.iter())
            .map(|(u, z)| u.abs() * z)
            .sum();
        rest[0] = (1.0 + s) / column[i].abs();
    }
    // M(L)^T y = z, backward (unit diagonal): y_i = z_i + sum_{k>i} |l_ki| y_k.
    let mut largest = 0.0_f64;
    for (i, column) in columns.chunks_exact(n).enumerate().rev() {
        let (head, solved) = y.split_at_mut(i + 1);
        let s: f64 = column[i + 1..]
            .iter()
            .zip(solved.iter())
            .map(|(l, v)| l.abs() * v)
            .sum();
        head[i] += s;
        largest = largest.max(head[i]);
    }
    largest
}
