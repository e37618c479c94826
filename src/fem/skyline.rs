//! Symmetric positive-definite matrices in variable-band (skyline, profile) storage.
//!
//! # Storage layout
//!
//! Only the upper triangle of the symmetric `n x n` matrix `A` is stored, column by column.
//! Column `j` holds the rows `f_j ..= j`, where `f_j` (the *first row* of the column) is the
//! smallest row index with a structural nonzero in that column of the upper triangle. The
//! columns lie one after another in a single contiguous `Vec<f64>`:
//!
//! ```text
//! values = [ A[f_0..=0, 0] | A[f_1..=1, 1] | ... | A[f_{n-1}..=n-1, n-1] ]
//!            ^col_start[0]   ^col_start[1]         ^col_start[n-1]         ^col_start[n]
//! ```
//!
//! so the entry `(i, j)` with `f_j <= i <= j` sits at `col_start[j] + (i - f_j)` and the
//! diagonal entry is the last one of its column. The set of stored positions is the
//! *envelope* (profile) of the matrix; its size is [`SkylinePattern::stored_entries`].
//! The layout depends only on the [`SkylinePattern`], so all matrices built on the same
//! pattern share it and can be combined entry-wise through [`SkylineMatrix::values`].
//!
//! # Factorization
//!
//! [`SkylineMatrix::factor`] computes the Cholesky factorization `A = L L^T` in place (not
//! `L D L^T`). The stored upper triangle is overwritten by `U = L^T`; column `j` of the
//! storage then holds row `j` of `L`. The entries obey the column-oriented recurrence
//!
//! ```text
//! U[i, j] = (A[i, j] - sum_{k = max(f_i, f_j)}^{i-1} U[k, i] U[k, j]) / U[i, i]   for f_j <= i < j
//! U[j, j] = sqrt(A[j, j] - sum_{k = f_j}^{j-1} U[k, j]^2)
//! ```
//!
//! and are evaluated in the order of the pivots: once every entry above the diagonal of
//! column `j` is final, the pivot `U[j, j]` is formed, and then row `j` of all later
//! columns `i` whose profile reaches it (`f_i <= j < i`) is computed. Those few dot
//! products are independent of each other, which keeps the processor's pipelines busy
//! instead of waiting on a chain of dependent divisions. Every sum is a dot product of two
//! contiguous pieces of the storage (parts of columns `i` and `j`); the solves are likewise
//! dot products (forward substitution with `L`) and axpy updates (back substitution with
//! `L^T`) on contiguous column slices. With a half-bandwidth `b` the factorization costs
//! about `n b^2 / 2` multiply-adds and `n` square roots, a solve about `2 n b`
//! multiply-adds (twice the number of stored entries).
//!
//! # Why the profile is preserved
//!
//! Fill-in of the Cholesky factor happens only inside the envelope. In the recurrence
//! above, if `i < f_j` then every term of the sum involves `U[k, j]` with `k < i < f_j`,
//! which is zero by induction, and `A[i, j]` is zero too, so `U[i, j] = 0`: the leading
//! zeros of each column stay zeros. The factor therefore has exactly the same profile as
//! `A`, needs no storage beyond it, and the symbolic analysis (the pattern) is done once
//! and reused for every numeric factorization on it. Zeros *inside* the envelope may fill
//! in, which is why the profile, not the nonzero count, is what an ordering such as
//! [`reverse_cuthill_mckee`] tries to make small.
//!
//! # Allocation
//!
//! All buffers are allocated by [`SkylineMatrix::new`]. Filling ([`SkylineMatrix::add`],
//! [`SkylineMatrix::add_element`], [`SkylineMatrix::set_linear_combination`], ...),
//! [`SkylineMatrix::mul_vec`], [`SkylineMatrix::factor`] and the solves never allocate.

/// Errors of skyline assembly and factorization.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkylineError {
    /// A pivot of the Cholesky factorization was not safely positive.
    #[error("matrix is not positive definite: pivot {value:e} at dof {dof}")]
    NotPositiveDefinite {
        /// Dof (row and column) at which the factorization broke down.
        dof: usize,
        /// The pivot `A[j, j] - sum_k U[k, j]^2` that was found there.
        value: f64,
    },
    /// An entry lies outside the profile (or outside the matrix).
    #[error("entry ({row}, {col}) is outside the skyline profile")]
    OutsideProfile {
        /// Row as given by the caller.
        row: usize,
        /// Column as given by the caller.
        col: usize,
    },
}

/// Default relative pivot tolerance of [`SkylineMatrix::factor`].
///
/// A pivot `d_j = A[j, j] - sum_k U[k, j]^2` is accepted only if
/// `d_j > DEFAULT_PIVOT_TOLERANCE * A[j, j]`. For an SPD matrix `d_j / A[j, j] >= 1 / cond(A)`
/// (spectral condition number), so this can reject only matrices with `cond(A) > 1e13`.
/// It catches singular matrices whose zero pivot came out as a tiny positive number
/// through rounding (the rigid-body modes of an unsupported structure give pivots of
/// `1e-16` to `1e-14` times their diagonal), while the pivots of a supported structure are
/// many orders of magnitude above it. Use [`SkylineMatrix::factor_with_tolerance`] to
/// choose another value.
pub const DEFAULT_PIVOT_TOLERANCE: f64 = 1e-13;

/// Sparsity profile of a symmetric n x n matrix: for each column j, the first row with a
/// structural nonzero (upper triangle stored column by column, rows `first_row[j]..=j`).
#[derive(Debug, Clone, PartialEq)]
pub struct SkylinePattern {
    first_row: Vec<usize>,
    /// `n + 1` offsets; column `j` is stored at `col_start[j]..col_start[j + 1]`.
    col_start: Vec<usize>,
    /// The factorization's off-diagonal updates in order, column after column (see
    /// [`Update`]); column `j`'s are `updates[update_start[j]..update_start[j + 1]]`.
    updates: Vec<Update>,
    update_start: Vec<usize>,
}

/// One off-diagonal entry of the Cholesky factor, precomputed from the profile:
/// `U[i, j] = (A[i, j] - U[k0..i, i] . U[k0..i, j]) / U[i, i]` with `k0 = max(f_i, f_j)`,
/// as storage positions, so that the factorization does no index arithmetic.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Update {
    /// Storage position of `U[i, j]`.
    target: u32,
    /// The row `i`.
    row: u32,
    /// Storage position of `U[k0, i]`.
    row_segment: u32,
    /// Storage position of `U[k0, j]`.
    column_segment: u32,
    /// `i - k0`.
    length: u32,
}

impl SkylinePattern {
    /// From groups of dofs that are mutually coupled (e.g. each finite element's dof list);
    /// indices < n.
    ///
    /// Every dof is coupled to itself, so dofs that appear in no group get a diagonal entry.
    /// Empty groups and repeated dofs are allowed.
    ///
    /// # Panics
    /// If a dof index is `>= n`.
    pub fn from_groups<'a>(n: usize, groups: impl IntoIterator<Item = &'a [usize]>) -> Self {
        let mut first_row: Vec<usize> = (0..n).collect();
        for group in groups {
            Self::merge_group(&mut first_row, group.iter().copied());
        }
        Self::from_first_rows(first_row)
    }

    /// Like [`SkylinePattern::from_groups`], with every dof `d` renumbered to `perm[d]`
    /// (e.g. the result of [`reverse_cuthill_mckee`]). `perm.len()` is the dimension.
    ///
    /// # Panics
    /// If a dof index is `>= perm.len()` or a renumbered index is `>= perm.len()`.
    pub fn from_groups_permuted<'a>(
        perm: &[usize],
        groups: impl IntoIterator<Item = &'a [usize]>,
    ) -> Self {
        let mut first_row: Vec<usize> = (0..perm.len()).collect();
        for group in groups {
            Self::merge_group(&mut first_row, group.iter().map(|&d| perm[d]));
        }
        Self::from_first_rows(first_row)
    }

    /// From the first row of every column directly.
    ///
    /// # Panics
    /// If `first_row[j] > j` for some `j`.
    pub fn from_first_rows(first_row: Vec<usize>) -> Self {
        let n = first_row.len();
        let mut col_start = Vec::with_capacity(n + 1);
        let mut offset = 0;
        col_start.push(0);
        for (j, &f) in first_row.iter().enumerate() {
            assert!(
                f <= j,
                "first row {f} of column {j} lies below the diagonal"
            );
            offset += j - f + 1;
            col_start.push(offset);
        }
        let position = |p: usize| u32::try_from(p).expect("profile larger than 2^32 entries");
        let mut updates = Vec::with_capacity(offset - n);
        let mut update_start = Vec::with_capacity(n + 1);
        update_start.push(0);
        for (j, &fj) in first_row.iter().enumerate() {
            for i in fj..j {
                let k0 = first_row[i].max(fj);
                updates.push(Update {
                    target: position(col_start[j] + (i - fj)),
                    row: position(i),
                    row_segment: position(col_start[i] + (k0 - first_row[i])),
                    column_segment: position(col_start[j] + (k0 - fj)),
                    length: position(i - k0),
                });
            }
            update_start.push(updates.len());
        }
        Self {
            first_row,
            col_start,
            updates,
            update_start,
        }
    }

    fn merge_group(first_row: &mut [usize], group: impl Iterator<Item = usize> + Clone) {
        let n = first_row.len();
        let Some(min) = group.clone().min() else {
            return;
        };
        for d in group {
            assert!(d < n, "dof {d} out of range for dimension {n}");
            if min < first_row[d] {
                first_row[d] = min;
            }
        }
    }

    /// Number of rows and columns.
    pub fn dimension(&self) -> usize {
        self.first_row.len()
    }

    /// Number of stored entries (size of the envelope including the diagonal).
    pub fn stored_entries(&self) -> usize {
        self.col_start.last().copied().unwrap_or(0)
    }

    /// First stored row of every column.
    pub fn first_rows(&self) -> &[usize] {
        &self.first_row
    }

    /// First stored row of column `col`.
    pub fn first_row(&self, col: usize) -> usize {
        self.first_row[col]
    }

    /// Position of column `col` in the value storage; its last element is the diagonal.
    pub fn column_range(&self, col: usize) -> std::ops::Range<usize> {
        self.col_start[col]..self.col_start[col + 1]
    }

    /// Storage index of the entry `(row, col)` (either triangle) in
    /// [`SkylineMatrix::values`], or `None` if it lies outside the profile or the matrix.
    /// Lets an assembly precompute where each element entry goes once and scatter into
    /// [`SkylineMatrix::values_mut`] at every step without searching.
    pub fn slot(&self, row: usize, col: usize) -> Option<usize> {
        let (r, c) = if row <= col { (row, col) } else { (col, row) };
        self.index(r, c)
    }

    /// Half-bandwidth: the largest `j - first_row[j]` (0 for a diagonal or empty matrix).
    pub fn bandwidth(&self) -> usize {
        self.first_row
            .iter()
            .enumerate()
            .map(|(j, &f)| j - f)
            .max()
            .unwrap_or(0)
    }

    /// Storage index of the entry `(row, col)` of the upper triangle (`row <= col`).
    #[inline]
    fn index(&self, row: usize, col: usize) -> Option<usize> {
        debug_assert!(row <= col);
        let f = *self.first_row.get(col)?;
        (row >= f).then(|| self.col_start[col] + (row - f))
    }
}

/// Symmetric matrix on a profile.
///
/// The matrix is either *assembled* (its values are the upper triangle of `A`) or
/// *factorized* (after a successful [`SkylineMatrix::factor`] its values are `U = L^T`).
/// Every method that writes values returns it to the assembled state.
#[derive(Debug, Clone)]
pub struct SkylineMatrix {
    pattern: SkylinePattern,
    values: Vec<f64>,
    /// `1 / U[j, j]` after factorization.
    inv_diag: Vec<f64>,
    factored: bool,
}

impl SkylineMatrix {
    /// A zero matrix on `pattern`. Allocates every buffer the matrix will need; apart from
    /// `clone`, no other method allocates.
    pub fn new(pattern: SkylinePattern) -> Self {
        let values = vec![0.0; pattern.stored_entries()];
        let inv_diag = vec![0.0; pattern.dimension()];
        Self {
            pattern,
            values,
            inv_diag,
            factored: false,
        }
    }

    /// The sparsity profile.
    pub fn pattern(&self) -> &SkylinePattern {
        &self.pattern
    }

    /// Number of rows and columns.
    pub fn dimension(&self) -> usize {
        self.pattern.dimension()
    }

    /// Whether the values currently hold a Cholesky factor.
    pub fn is_factored(&self) -> bool {
        self.factored
    }

    /// Sets every stored entry to zero.
    pub fn set_zero(&mut self) {
        self.values.fill(0.0);
        self.factored = false;
    }

    /// Raw storage (see the module documentation for the layout); identical layout for all
    /// matrices on the same pattern. Holds `U = L^T` after a factorization.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Mutable raw storage. The matrix is considered assembled (not factorized) afterwards.
    pub fn values_mut(&mut self) -> &mut [f64] {
        self.factored = false;
        &mut self.values
    }

    /// Copies the values (and the factorized state) of `other`, a matrix on the same pattern.
    ///
    /// # Panics
    /// If the patterns differ.
    pub fn copy_from(&mut self, other: &SkylineMatrix) {
        assert!(
            self.pattern.first_row == other.pattern.first_row,
            "copy_from needs matrices on the same pattern"
        );
        self.values.copy_from_slice(&other.values);
        self.inv_diag.copy_from_slice(&other.inv_diag);
        self.factored = other.factored;
    }

    /// self = a * x + b * y for matrices on the same pattern (used as A = cM*M + cK*K).
    ///
    /// # Panics
    /// If the patterns differ or `x` or `y` is factorized.
    pub fn set_linear_combination(&mut self, a: f64, x: &SkylineMatrix, b: f64, y: &SkylineMatrix) {
        assert!(
            self.pattern.first_row == x.pattern.first_row
                && self.pattern.first_row == y.pattern.first_row,
            "set_linear_combination needs matrices on the same pattern"
        );
        assert!(
            !x.factored && !y.factored,
            "set_linear_combination needs assembled, not factorized, operands"
        );
        for ((s, &xv), &yv) in self.values.iter_mut().zip(&x.values).zip(&y.values) {
            *s = a * xv + b * yv;
        }
        self.factored = false;
    }

    /// Add `value` at (row, col); either triangle may be named, symmetric storage.
    ///
    /// A value added at `(i, j)` with `i != j` stands for both `A[i, j]` and `A[j, i]`.
    /// Returns [`SkylineError::OutsideProfile`] (and changes nothing) if the entry is not
    /// stored or an index is `>= n`.
    pub fn add(&mut self, row: usize, col: usize, value: f64) -> Result<(), SkylineError> {
        let (r, c) = if row <= col { (row, col) } else { (col, row) };
        let k = self
            .pattern
            .index(r, c)
            .ok_or(SkylineError::OutsideProfile { row, col })?;
        self.values[k] += value;
        self.factored = false;
        Ok(())
    }

    /// Scatter-add a dense element matrix `k` (dofs.len() x dofs.len(), given as a closure
    /// k(i,j)) at `dofs`; entries whose dof is `None` are skipped (constrained dofs).
    ///
    /// Only the upper triangle of the global matrix is touched: for local `i, j` with
    /// global dofs `r <= c`, `k(i, j)` is added to `A[r, c]`. For a symmetric `k` this is the
    /// full symmetric scatter `A += P^T k P`; repeated dofs are summed correctly.
    ///
    /// # Panics
    /// If a coupling of the element lies outside the profile or a dof is `>= n`; see
    /// [`SkylineMatrix::try_add_element`] for the fallible version.
    pub fn add_element(&mut self, dofs: &[Option<usize>], k: impl Fn(usize, usize) -> f64) {
        if let Err(e) = self.try_add_element(dofs, k) {
            panic!("add_element: {e}");
        }
    }

    /// [`SkylineMatrix::add_element`] with a dense column-major element matrix:
    /// `k[i + j * dofs.len()]` is entry `(i, j)`.
    ///
    /// # Panics
    /// If `k.len() != dofs.len()^2`, or as [`SkylineMatrix::add_element`].
    pub fn add_element_matrix(&mut self, dofs: &[Option<usize>], k: &[f64]) {
        let m = dofs.len();
        assert_eq!(k.len(), m * m, "element matrix must be {m} x {m}");
        self.add_element(dofs, |i, j| k[i + j * m]);
    }

    /// Fallible [`SkylineMatrix::add_element`]: if any coupling of the element lies outside
    /// the profile nothing is added and [`SkylineError::OutsideProfile`] names one such
    /// entry (global indices).
    pub fn try_add_element(
        &mut self,
        dofs: &[Option<usize>],
        k: impl Fn(usize, usize) -> f64,
    ) -> Result<(), SkylineError> {
        let n = self.dimension();
        let Some(min) = dofs.iter().flatten().copied().min() else {
            return Ok(());
        };
        for &c in dofs.iter().flatten() {
            if c >= n || self.pattern.first_row[c] > min {
                return Err(SkylineError::OutsideProfile { row: min, col: c });
            }
        }
        let first_row = &self.pattern.first_row;
        let col_start = &self.pattern.col_start;
        for (j, c) in dofs.iter().enumerate() {
            let Some(c) = *c else { continue };
            let base = col_start[c] - first_row[c];
            for (i, r) in dofs.iter().enumerate() {
                match *r {
                    Some(r) if r <= c => self.values[base + r] += k(i, j),
                    _ => {}
                }
            }
        }
        self.factored = false;
        Ok(())
    }

    /// Entry `(row, col)` (either triangle); 0 outside the profile. On a factorized matrix
    /// this is the entry of `U = L^T` (upper triangle) or `L` (lower triangle).
    ///
    /// # Panics
    /// If `row >= n` or `col >= n`.
    pub fn get(&self, row: usize, col: usize) -> f64 {
        let n = self.dimension();
        assert!(
            row < n && col < n,
            "entry ({row}, {col}) out of range for dimension {n}"
        );
        let (r, c) = if row <= col { (row, col) } else { (col, row) };
        self.pattern.index(r, c).map_or(0.0, |k| self.values[k])
    }

    /// y = self * x
    ///
    /// # Panics
    /// If the matrix is factorized or the slice lengths differ from `n`.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        let n = self.dimension();
        assert!(!self.factored, "mul_vec on a factorized matrix");
        assert_eq!(x.len(), n, "x has the wrong length");
        assert_eq!(y.len(), n, "y has the wrong length");
        y.fill(0.0);
        let first_row = &self.pattern.first_row;
        let col_start = &self.pattern.col_start;
        for j in 0..n {
            let f = first_row[j];
            let col = &self.values[col_start[j]..col_start[j + 1]];
            let (upper, diag) = col.split_at(j - f);
            let xj = x[j];
            axpy(&mut y[f..j], xj, upper);
            y[j] += dot(upper, &x[f..j]) + diag[0] * xj;
        }
    }

    /// In-place Cholesky factorization `A = L L^T`, overwriting the values with `U = L^T`.
    /// After this only the solve methods are meaningful.
    ///
    /// Uses the relative pivot tolerance [`DEFAULT_PIVOT_TOLERANCE`]. On error the values are
    /// partly overwritten and must be refilled before the next factorization.
    pub fn factor(&mut self) -> Result<(), SkylineError> {
        self.factor_with_tolerance(DEFAULT_PIVOT_TOLERANCE)
    }

    /// [`SkylineMatrix::factor`] with a chosen relative pivot tolerance: the pivot of dof `j`
    /// must be positive and exceed `rel_tol * A[j, j]` (with `rel_tol = 0` any positive pivot
    /// is accepted).
    pub fn factor_with_tolerance(&mut self, rel_tol: f64) -> Result<(), SkylineError> {
        self.factored = false;
        let pattern = &self.pattern;
        let values = &mut self.values;
        let inv_diag = &mut self.inv_diag;
        // Left-looking (active column): column j of U from the finished columns i < j along
        // the precomputed updates, then its diagonal.
        for (j, updates) in pattern.update_start.windows(2).enumerate() {
            for u in &pattern.updates[updates[0]..updates[1]] {
                let (a, b, len) = (
                    u.row_segment as usize,
                    u.column_segment as usize,
                    u.length as usize,
                );
                let s = dot(&values[a..a + len], &values[b..b + len]);
                let t = u.target as usize;
                values[t] = (values[t] - s) * inv_diag[u.row as usize];
            }
            let diagonal = pattern.col_start[j + 1] - 1;
            let upper = &values[pattern.col_start[j]..diagonal];
            let ajj = values[diagonal];
            let d = ajj - dot(upper, upper);
            if !(d > rel_tol * ajj && d > 0.0) {
                return Err(SkylineError::NotPositiveDefinite { dof: j, value: d });
            }
            let l = d.sqrt();
            values[diagonal] = l;
            inv_diag[j] = 1.0 / l;
        }
        self.factored = true;
        Ok(())
    }

    /// Solve A x = b in place (b becomes x) with the factorized matrix.
    ///
    /// # Panics
    /// If the matrix is not factorized or `b.len() != n`.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        assert!(self.factored, "solve on a matrix that is not factorized");
        assert_eq!(
            b.len(),
            self.dimension(),
            "right-hand side has the wrong length"
        );
        self.forward(b);
        self.backward(b);
    }

    /// Solve for several right-hand sides stored column after column in `b` (length
    /// n * count).
    ///
    /// # Panics
    /// If the matrix is not factorized or `b.len() != n * count`.
    pub fn solve_many_in_place(&self, b: &mut [f64], count: usize) {
        let n = self.dimension();
        assert!(self.factored, "solve on a matrix that is not factorized");
        assert_eq!(b.len(), n * count, "right-hand sides have the wrong length");
        if n == 0 {
            return;
        }
        for rhs in b.chunks_exact_mut(n) {
            self.forward(rhs);
            self.backward(rhs);
        }
    }

    /// `b <- L^{-1} b` (row `j` of `L` is column `j` of the storage).
    ///
    /// The term coupling `x_j` to `x_{j-1}` is split off the dot product so that
    /// consecutive unknowns depend on each other through a single multiply-subtract.
    fn forward(&self, b: &mut [f64]) {
        let first_row = &self.pattern.first_row;
        let col_start = &self.pattern.col_start;
        for (j, &inv) in self.inv_diag.iter().enumerate() {
            let f = first_row[j];
            let upper = &self.values[col_start[j]..col_start[j + 1] - 1];
            let (solved, rest) = b.split_at_mut(j);
            rest[0] = match (upper.split_last(), solved[f..].split_last()) {
                (Some((&u_last, u_rest)), Some((&x_last, x_rest))) => {
                    (rest[0] - dot(u_rest, x_rest)) * inv - (u_last * inv) * x_last
                }
                _ => rest[0] * inv,
            };
        }
    }

    /// `b <- U^{-1} b` with `U = L^T`, column-oriented.
    ///
    /// The update of row `j - 1` by column `j` is deferred to the moment `x_{j-1}` is
    /// formed, for the same reason as in [`SkylineMatrix::forward`].
    fn backward(&self, b: &mut [f64]) {
        let first_row = &self.pattern.first_row;
        let col_start = &self.pattern.col_start;
        let mut u_next = 0.0;
        let mut x_next = 0.0;
        for (j, &inv) in self.inv_diag.iter().enumerate().rev() {
            let f = first_row[j];
            let upper = &self.values[col_start[j]..col_start[j + 1] - 1];
            let (head, rest) = b.split_at_mut(j);
            let xj = rest[0] * inv - (u_next * inv) * x_next;
            rest[0] = xj;
            match (upper.split_last(), head[f..].split_last_mut()) {
                (Some((&u_last, u_rest)), Some((_, b_rest))) => {
                    axpy(b_rest, -xj, u_rest);
                    u_next = u_last;
                }
                _ => u_next = 0.0,
            }
            x_next = xj;
        }
    }
}

/// Dot product of two slices of equal length (four partial sums from eight entries on; the
/// profiles of linkage models are mostly shorter).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    if n < 8 {
        let mut s = 0.0;
        for k in 0..n {
            s += a[k] * b[k];
        }
        return s;
    }
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    let mut acc = [0.0f64; 4];
    for (x, y) in ca.zip(cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// `y += alpha * x` for slices of equal length (a plain loop for the short columns of
/// linkage models, where the vectorized loop's set-up costs more than it saves).
#[inline]
fn axpy(y: &mut [f64], alpha: f64, x: &[f64]) {
    debug_assert_eq!(x.len(), y.len());
    let n = x.len().min(y.len());
    let (y, x) = (&mut y[..n], &x[..n]);
    if n < 8 {
        for k in 0..n {
            y[k] += alpha * x[k];
        }
        return;
    }
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Adjacency of the dof graph in compressed rows (sorted, no duplicates, no self loops).
struct Graph {
    offsets: Vec<usize>,
    neighbors: Vec<usize>,
}

impl Graph {
    fn from_groups<'a>(n: usize, groups: impl IntoIterator<Item = &'a [usize]> + Clone) -> Self {
        let mut counts = vec![0usize; n + 1];
        for group in groups.clone() {
            for &d in group {
                assert!(d < n, "dof {d} out of range for dimension {n}");
                counts[d + 1] += group.len() - 1;
            }
        }
        for v in 0..n {
            counts[v + 1] += counts[v];
        }
        let mut fill = counts.clone();
        let mut neighbors = vec![0usize; counts[n]];
        for group in groups {
            for &d in group {
                for &e in group {
                    if e != d {
                        neighbors[fill[d]] = e;
                        fill[d] += 1;
                    }
                }
            }
        }
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0);
        let mut write = 0;
        for v in 0..n {
            let row = &mut neighbors[counts[v]..fill[v]];
            row.sort_unstable();
            let mut last = usize::MAX;
            for k in counts[v]..fill[v] {
                let w = neighbors[k];
                if w != last {
                    neighbors[write] = w;
                    write += 1;
                    last = w;
                }
            }
            offsets.push(write);
        }
        neighbors.truncate(write);
        Self { offsets, neighbors }
    }

    fn neighbors(&self, v: usize) -> &[usize] {
        &self.neighbors[self.offsets[v]..self.offsets[v + 1]]
    }

    fn degree(&self, v: usize) -> usize {
        self.offsets[v + 1] - self.offsets[v]
    }

    /// Breadth-first level structure from `root`, written to `queue` (cleared first).
    /// Marks reached vertices with `stamp`. Returns the eccentricity of `root` (number of
    /// levels minus one) and the start of the last level in `queue`.
    fn levels(
        &self,
        root: usize,
        mark: &mut [usize],
        stamp: usize,
        queue: &mut Vec<usize>,
    ) -> (usize, usize) {
        queue.clear();
        queue.push(root);
        mark[root] = stamp;
        let mut level_start = 0;
        let mut depth = 0;
        loop {
            let level_end = queue.len();
            for k in level_start..level_end {
                let v = queue[k];
                for &w in self.neighbors(v) {
                    if mark[w] != stamp {
                        mark[w] = stamp;
                        queue.push(w);
                    }
                }
            }
            if queue.len() == level_end {
                return (depth, level_start);
            }
            level_start = level_end;
            depth += 1;
        }
    }
}

/// Bandwidth/profile-reducing ordering (reverse Cuthill-McKee from a pseudo-peripheral
/// node) of a graph given as element dof groups. Returns `perm` with `perm[old] = new`.
///
/// Each connected component is ordered from a pseudo-peripheral start node (found with the
/// George-Liu iteration of level structures), visiting the neighbours of every node in
/// increasing degree; the whole sequence is then reversed. Components stay contiguous.
/// Build the renumbered pattern with [`SkylinePattern::from_groups_permuted`].
///
/// # Panics
/// If a dof index is `>= n`.
pub fn reverse_cuthill_mckee<'a>(
    n: usize,
    groups: impl IntoIterator<Item = &'a [usize]> + Clone,
) -> Vec<usize> {
    let graph = Graph::from_groups(n, groups);
    let mut visited = vec![false; n];
    let mut mark = vec![usize::MAX; n];
    let mut stamp = 0usize;
    let mut queue = Vec::with_capacity(n);
    let mut order = Vec::with_capacity(n);

    for seed in 0..n {
        if visited[seed] {
            continue;
        }
        stamp += 1;
        graph.levels(seed, &mut mark, stamp, &mut queue);
        let min_degree_node = |nodes: &[usize]| {
            nodes
                .iter()
                .copied()
                .min_by_key(|&v| (graph.degree(v), v))
                .expect("a level is never empty")
        };
        let mut root = min_degree_node(&queue);
        stamp += 1;
        let (mut ecc, mut last) = graph.levels(root, &mut mark, stamp, &mut queue);
        loop {
            let candidate = min_degree_node(&queue[last..]);
            stamp += 1;
            let (cand_ecc, cand_last) = graph.levels(candidate, &mut mark, stamp, &mut queue);
            if cand_ecc > ecc {
                root = candidate;
                ecc = cand_ecc;
                last = cand_last;
            } else {
                break;
            }
        }

        let start = order.len();
        order.push(root);
        visited[root] = true;
        let mut head = start;
        while head < order.len() {
            let v = order[head];
            head += 1;
            let tail = order.len();
            for &w in graph.neighbors(v) {
                if !visited[w] {
                    visited[w] = true;
                    order.push(w);
                }
            }
            order[tail..].sort_unstable_by_key(|&w| (graph.degree(w), w));
        }
    }

    let mut perm = vec![0usize; n];
    for (new, &old) in order.iter().rev().enumerate() {
        perm[old] = new;
    }
    perm
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    /// SplitMix64: deterministic pseudo-random numbers for the tests.
    struct Rng(u64);

    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [-1, 1).
        fn uniform(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next_u64() % n as u64) as usize
        }
        fn shuffle<T>(&mut self, v: &mut [T]) {
            for i in (1..v.len()).rev() {
                let j = self.below(i + 1);
                v.swap(i, j);
            }
        }
    }

    /// Random element dof groups with variable spread plus random SPD element matrices.
    struct Problem {
        n: usize,
        groups: Vec<Vec<usize>>,
        /// Column-major element matrices, one per group.
        elements: Vec<Vec<f64>>,
        shift: f64,
    }

    fn random_problem(rng: &mut Rng, n: usize, elements: usize, group: usize) -> Problem {
        let mut groups = Vec::new();
        let mut mats = Vec::new();
        for _ in 0..elements {
            let m = group.min(n);
            let window = (m + rng.below(3 * m + 1)).min(n);
            let base = rng.below(n - window + 1);
            let mut candidates: Vec<usize> = (base..base + window).collect();
            rng.shuffle(&mut candidates);
            let dofs: Vec<usize> = candidates[..m].to_vec();
            let r: Vec<f64> = (0..m * m).map(|_| rng.uniform()).collect();
            let mut k = vec![0.0; m * m];
            for i in 0..m {
                for j in 0..m {
                    k[i + j * m] = (0..m).map(|l| r[i + l * m] * r[j + l * m]).sum();
                }
            }
            groups.push(dofs);
            mats.push(k);
        }
        Problem {
            n,
            groups,
            elements: mats,
            shift: 0.5 + rng.uniform().abs(),
        }
    }

    impl Problem {
        fn pattern(&self) -> SkylinePattern {
            SkylinePattern::from_groups(self.n, self.groups.iter().map(Vec::as_slice))
        }

        fn assemble(&self, pattern: &SkylinePattern) -> SkylineMatrix {
            let mut a = SkylineMatrix::new(pattern.clone());
            for (dofs, k) in self.groups.iter().zip(&self.elements) {
                let dofs: Vec<Option<usize>> = dofs.iter().map(|&d| Some(d)).collect();
                a.add_element_matrix(&dofs, k);
            }
            for i in 0..self.n {
                a.add(i, i, self.shift).unwrap();
            }
            a
        }

        fn dense(&self) -> DMatrix<f64> {
            let mut a = DMatrix::zeros(self.n, self.n);
            for (dofs, k) in self.groups.iter().zip(&self.elements) {
                let m = dofs.len();
                for j in 0..m {
                    for i in 0..m {
                        a[(dofs[i], dofs[j])] += k[i + j * m];
                    }
                }
            }
            for i in 0..self.n {
                a[(i, i)] += self.shift;
            }
            a
        }
    }

    fn rel_err(x: &[f64], reference: &[f64]) -> f64 {
        let diff: f64 = x
            .iter()
            .zip(reference)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        let norm: f64 = reference.iter().map(|v| v * v).sum::<f64>().sqrt();
        diff / norm.max(f64::MIN_POSITIVE)
    }

    fn dense_profile(a: &DMatrix<f64>) -> usize {
        (0..a.ncols())
            .map(|j| {
                let f = (0..=j).find(|&i| a[(i, j)] != 0.0).unwrap_or(j);
                j - f + 1
            })
            .sum()
    }

    #[test]
    fn pattern_from_hand_made_groups() {
        let groups: [&[usize]; 5] = [&[0, 2], &[5, 3, 2], &[4, 1], &[6], &[]];
        let p = SkylinePattern::from_groups(7, groups);
        assert_eq!(p.dimension(), 7);
        assert_eq!(p.first_rows(), &[0, 1, 0, 2, 1, 2, 6]);
        assert_eq!(p.stored_entries(), 1 + 1 + 3 + 2 + 4 + 4 + 1);
        assert_eq!(p.bandwidth(), 3);
        assert_eq!(p.column_range(0), 0..1);
        assert_eq!(p.column_range(2), 2..5);
        assert_eq!(p.column_range(6), 15..16);
        assert_eq!(p.slot(0, 2), Some(2));
        assert_eq!(p.slot(2, 0), Some(2));
        assert_eq!(p.slot(2, 2), Some(4));
        assert_eq!(p.slot(1, 4), Some(7));
        assert_eq!(p.slot(4, 4), Some(10));
        assert_eq!(p.slot(0, 4), None);
        assert_eq!(p.slot(6, 5), None);
        assert_eq!(p.slot(7, 7), None);
        let mut m = SkylineMatrix::new(p.clone());
        for j in 0..7 {
            for i in 0..7 {
                if let Some(k) = p.slot(i, j) {
                    m.values_mut()[k] = (10 * i.min(j) + i.max(j)) as f64;
                }
            }
        }
        for j in 0..7 {
            for i in 0..=j {
                let expected = if i >= p.first_row(j) {
                    (10 * i + j) as f64
                } else {
                    0.0
                };
                assert_eq!(m.get(i, j), expected, "({i}, {j})");
            }
        }

        let repeated: [&[usize]; 2] = [&[3, 3, 1], &[2]];
        let q = SkylinePattern::from_groups(4, repeated);
        assert_eq!(q.first_rows(), &[0, 1, 2, 1]);
        assert_eq!(q.stored_entries(), 6);

        let empty = SkylinePattern::from_groups(0, std::iter::empty());
        assert_eq!(empty.dimension(), 0);
        assert_eq!(empty.stored_entries(), 0);
        assert_eq!(empty.bandwidth(), 0);
    }

    #[test]
    fn pattern_matches_dense_envelope_of_random_groups() {
        let mut rng = Rng(11);
        for n in [1, 3, 10, 40] {
            let prob = random_problem(&mut rng, n, n / 2 + 1, 3);
            let p = prob.pattern();
            let mut structure = vec![vec![false; n]; n];
            for g in &prob.groups {
                for &r in g {
                    for &c in g {
                        structure[r][c] = true;
                    }
                }
            }
            for (j, &f) in p.first_rows().iter().enumerate() {
                let expected = (0..j).find(|&i| structure[i][j]).unwrap_or(j);
                assert_eq!(f, expected, "column {j}");
            }
            let count: usize = (0..n).map(|j| j - p.first_row(j) + 1).sum();
            assert_eq!(p.stored_entries(), count);
        }
    }

    #[test]
    #[should_panic(expected = "out of range")]
    fn pattern_rejects_dof_out_of_range() {
        let groups: [&[usize]; 1] = [&[0, 3]];
        let _ = SkylinePattern::from_groups(3, groups);
    }

    #[test]
    fn factor_and_solve_match_dense_cholesky() {
        let mut rng = Rng(2024);
        for &(n, elements, group) in &[
            (1, 1, 1),
            (2, 1, 2),
            (5, 3, 4),
            (18, 10, 4),
            (60, 40, 4),
            (200, 150, 4),
            (90, 30, 9),
        ] {
            let prob = random_problem(&mut rng, n, elements, group);
            let pattern = prob.pattern();
            let mut a = prob.assemble(&pattern);
            let dense = prob.dense();
            for i in 0..n {
                for j in 0..n {
                    let d = dense[(i, j)];
                    assert!((a.get(i, j) - d).abs() <= 1e-15 * d.abs(), "({i}, {j})");
                }
            }

            let b: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
            a.factor().unwrap();
            assert!(a.is_factored());

            let chol = dense.clone().cholesky().expect("reference is SPD");
            let l = chol.l();
            let lmax = l.amax();
            for j in 0..n {
                for i in j..n {
                    if pattern.first_row(i) > j {
                        assert!(l[(i, j)].abs() <= 1e-14 * lmax, "fill outside profile");
                    } else {
                        let err = (a.get(i, j) - l[(i, j)]).abs();
                        assert!(err <= 1e-12 * lmax, "L({i}, {j}) off by {err}");
                    }
                }
            }

            let mut x = b.clone();
            a.solve_in_place(&mut x);
            let reference = chol.solve(&DVector::from_vec(b.clone()));
            let err = rel_err(&x, reference.as_slice());
            assert!(err <= 1e-12, "n = {n}: relative error {err:e}");

            let residual = &dense * DVector::from_vec(x.clone()) - DVector::from_vec(b.clone());
            let scale = dense.norm() * DVector::from_vec(x.clone()).norm();
            assert!(residual.norm() <= 1e-14 * scale, "n = {n}: residual");

            let count = 3;
            let rhs: Vec<f64> = (0..n * count).map(|_| rng.uniform()).collect();
            let mut many = rhs.clone();
            a.solve_many_in_place(&mut many, count);
            for c in 0..count {
                let mut single = rhs[c * n..(c + 1) * n].to_vec();
                a.solve_in_place(&mut single);
                assert_eq!(&many[c * n..(c + 1) * n], single.as_slice());
            }
            let dense_many = chol.solve(&DMatrix::from_column_slice(n, count, &rhs));
            let err = rel_err(&many, dense_many.as_slice());
            assert!(err <= 1e-12, "n = {n}: multiple right-hand sides {err:e}");
        }
    }

    #[test]
    fn full_and_diagonal_profiles() {
        let mut rng = Rng(5);
        let n = 12;
        let all: Vec<usize> = (0..n).collect();
        let mut prob = random_problem(&mut rng, n, 0, 1);
        prob.groups.push(all);
        prob.elements.push({
            let r: Vec<f64> = (0..n * n).map(|_| rng.uniform()).collect();
            let mut k = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    k[i + j * n] = (0..n).map(|l| r[i + l * n] * r[j + l * n]).sum();
                }
            }
            k
        });
        let pattern = prob.pattern();
        assert_eq!(pattern.stored_entries(), n * (n + 1) / 2);
        let mut a = prob.assemble(&pattern);
        a.factor().unwrap();
        let b: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        let mut x = b.clone();
        a.solve_in_place(&mut x);
        let reference = prob.dense().lu().solve(&DVector::from_vec(b)).unwrap();
        assert!(rel_err(&x, reference.as_slice()) <= 1e-12);

        let diag = SkylinePattern::from_groups(4, std::iter::empty());
        assert_eq!(diag.stored_entries(), 4);
        let mut d = SkylineMatrix::new(diag);
        for (i, v) in [4.0, 0.25, 9.0, 2.0].into_iter().enumerate() {
            d.add(i, i, v).unwrap();
        }
        d.factor().unwrap();
        let mut x = vec![8.0, 1.0, 3.0, -4.0];
        d.solve_in_place(&mut x);
        let exact = [2.0, 4.0, 1.0 / 3.0, -2.0];
        for (v, e) in x.iter().zip(exact) {
            assert!((v - e).abs() <= 4.0 * f64::EPSILON * e.abs());
        }
    }

    #[test]
    fn empty_matrix() {
        let mut a = SkylineMatrix::new(SkylinePattern::from_groups(0, std::iter::empty()));
        a.factor().unwrap();
        let mut b: Vec<f64> = Vec::new();
        a.solve_in_place(&mut b);
        a.solve_many_in_place(&mut b, 4);
        assert!(b.is_empty());
    }

    #[test]
    fn mul_vec_matches_dense_product() {
        let mut rng = Rng(77);
        for &(n, elements, group) in &[(1, 1, 1), (7, 4, 3), (50, 30, 4), (120, 40, 9)] {
            let prob = random_problem(&mut rng, n, elements, group);
            let a = prob.assemble(&prob.pattern());
            let x: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
            let mut y = vec![f64::NAN; n];
            a.mul_vec(&x, &mut y);
            let reference = prob.dense() * DVector::from_vec(x);
            let err = rel_err(&y, reference.as_slice());
            assert!(err <= 1e-14, "n = {n}: relative error {err:e}");
        }
    }

    #[test]
    fn add_either_triangle_and_outside_profile() {
        let groups: [&[usize]; 2] = [&[0, 1, 2], &[2, 3]];
        let mut a = SkylineMatrix::new(SkylinePattern::from_groups(4, groups));
        a.add(0, 2, 1.5).unwrap();
        a.add(2, 0, 0.25).unwrap();
        a.add(3, 2, -2.0).unwrap();
        a.add(1, 1, 3.0).unwrap();
        assert_eq!(a.get(0, 2), 1.75);
        assert_eq!(a.get(2, 0), 1.75);
        assert_eq!(a.get(2, 3), -2.0);
        assert_eq!(a.get(3, 2), -2.0);
        assert_eq!(a.get(1, 1), 3.0);
        assert_eq!(a.get(0, 3), 0.0);
        assert_eq!(a.get(3, 1), 0.0);

        let before = a.values().to_vec();
        assert_eq!(
            a.add(0, 3, 1.0),
            Err(SkylineError::OutsideProfile { row: 0, col: 3 })
        );
        assert_eq!(
            a.add(3, 1, 1.0),
            Err(SkylineError::OutsideProfile { row: 3, col: 1 })
        );
        assert_eq!(
            a.add(4, 4, 1.0),
            Err(SkylineError::OutsideProfile { row: 4, col: 4 })
        );
        assert_eq!(a.values(), before.as_slice());
        assert_eq!(
            SkylineError::OutsideProfile { row: 0, col: 3 }.to_string(),
            "entry (0, 3) is outside the skyline profile"
        );

        let x = [1.0, -2.0, 0.5, 4.0];
        let mut y = [0.0; 4];
        a.mul_vec(&x, &mut y);
        let dense = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0, 0.0, 1.75, 0.0, //
                0.0, 3.0, 0.0, 0.0, //
                1.75, 0.0, 0.0, -2.0, //
                0.0, 0.0, -2.0, 0.0,
            ],
        );
        let reference = dense * DVector::from_row_slice(&x);
        assert_eq!(y.as_slice(), reference.as_slice());
    }

    #[test]
    fn add_element_skips_constrained_dofs() {
        let groups: [&[usize]; 2] = [&[0, 1, 2], &[2, 3, 4]];
        let pattern = SkylinePattern::from_groups(5, groups);
        let k = DMatrix::from_row_slice(
            3,
            3,
            &[
                4.0, 1.0, -2.0, //
                1.0, 5.0, 0.5, //
                -2.0, 0.5, 6.0,
            ],
        );
        let dofs = [Some(4), None, Some(2)];

        let mut a = SkylineMatrix::new(pattern.clone());
        a.add_element(&dofs, |i, j| k[(i, j)]);
        let mut b = SkylineMatrix::new(pattern.clone());
        b.add_element_matrix(&dofs, k.as_slice());
        assert_eq!(a.values(), b.values());

        let mut dense = DMatrix::<f64>::zeros(5, 5);
        for (i, di) in dofs.iter().enumerate() {
            for (j, dj) in dofs.iter().enumerate() {
                if let (Some(r), Some(c)) = (di, dj) {
                    dense[(*r, *c)] += k[(i, j)];
                }
            }
        }
        for i in 0..5 {
            for j in 0..5 {
                assert_eq!(a.get(i, j), dense[(i, j)], "({i}, {j})");
            }
        }
        assert_eq!(a.get(4, 2), -2.0);
        assert_eq!(a.get(4, 4), 4.0);
        assert_eq!(a.get(2, 2), 6.0);

        let mut c = SkylineMatrix::new(pattern.clone());
        c.add_element(&[None, None], |_, _| 1.0);
        c.add_element(&[], |_, _| 1.0);
        assert!(c.values().iter().all(|&v| v == 0.0));

        let repeated = [Some(3), Some(3)];
        c.add_element(&repeated, |i, j| (1 + i + 2 * j) as f64);
        assert_eq!(c.get(3, 3), 1.0 + 2.0 + 3.0 + 4.0);

        let before = c.values().to_vec();
        assert_eq!(
            c.try_add_element(&[Some(1), None, Some(3)], |_, _| 1.0),
            Err(SkylineError::OutsideProfile { row: 1, col: 3 })
        );
        assert_eq!(c.values(), before.as_slice());
    }

    #[test]
    #[should_panic(expected = "outside the skyline profile")]
    fn add_element_panics_outside_profile() {
        let groups: [&[usize]; 2] = [&[0, 1], &[1, 2]];
        let mut a = SkylineMatrix::new(SkylinePattern::from_groups(3, groups));
        a.add_element(&[Some(0), Some(2)], |_, _| 1.0);
    }

    /// Dense Schur complement `a_kk - a_k^T A_k^{-1} a_k`: the pivot at dof `k`.
    fn dense_pivot(a: &DMatrix<f64>, k: usize) -> f64 {
        if k == 0 {
            return a[(0, 0)];
        }
        let lead = a.view((0, 0), (k, k)).into_owned();
        let col = a.view((0, k), (k, 1)).into_owned();
        let solved = lead.lu().solve(&col).unwrap();
        a[(k, k)] - (col.transpose() * solved)[(0, 0)]
    }

    fn tridiagonal(diag: &[f64], off: f64) -> (SkylineMatrix, DMatrix<f64>) {
        let n = diag.len();
        let pairs: Vec<[usize; 2]> = (1..n).map(|i| [i - 1, i]).collect();
        let mut a = SkylineMatrix::new(SkylinePattern::from_groups(
            n,
            pairs.iter().map(|p| p.as_slice()),
        ));
        let mut dense = DMatrix::zeros(n, n);
        for (i, &d) in diag.iter().enumerate() {
            a.add(i, i, d).unwrap();
            dense[(i, i)] = d;
            if i > 0 {
                a.add(i, i - 1, off).unwrap();
                dense[(i, i - 1)] = off;
                dense[(i - 1, i)] = off;
            }
        }
        (a, dense)
    }

    #[test]
    fn negative_pivot_is_reported_at_its_dof() {
        let (mut a, dense) = tridiagonal(&[4.0, 5.0, 3.0, -1.0, 6.0, 2.0], 1.0);
        let expected = dense_pivot(&dense, 3);
        match a.factor() {
            Err(SkylineError::NotPositiveDefinite { dof, value }) => {
                assert_eq!(dof, 3);
                assert!((value - expected).abs() <= 1e-12 * expected.abs());
            }
            other => panic!("expected NotPositiveDefinite, got {other:?}"),
        }
        assert!(!a.is_factored());

        let (mut b, dense) = tridiagonal(&[2.0, 3.0, 1.0, 1.0], 1.9);
        let pivots: Vec<f64> = (0..4).map(|k| dense_pivot(&dense, k)).collect();
        let first_bad = pivots.iter().position(|&p| p <= 0.0).unwrap();
        match b.factor() {
            Err(SkylineError::NotPositiveDefinite { dof, value }) => {
                assert_eq!(dof, first_bad);
                let e = pivots[first_bad];
                assert!((value - e).abs() <= 1e-12 * e.abs());
            }
            other => panic!("expected NotPositiveDefinite, got {other:?}"),
        }

        let groups: [&[usize]; 1] = [&[0, 1]];
        let mut c = SkylineMatrix::new(SkylinePattern::from_groups(2, groups));
        c.add_element(&[Some(0), Some(1)], |i, j| if i == j { 1.0 } else { 2.0 });
        assert_eq!(
            c.factor(),
            Err(SkylineError::NotPositiveDefinite {
                dof: 1,
                value: -3.0
            })
        );

        let mut z = SkylineMatrix::new(SkylinePattern::from_groups(3, groups));
        assert_eq!(
            z.factor(),
            Err(SkylineError::NotPositiveDefinite { dof: 0, value: 0.0 })
        );
        let mut nan = SkylineMatrix::new(SkylinePattern::from_groups(3, groups));
        for i in 0..3 {
            nan.add(i, i, 1.0).unwrap();
        }
        nan.add(2, 2, f64::NAN).unwrap();
        assert!(matches!(
            nan.factor(),
            Err(SkylineError::NotPositiveDefinite { dof: 2, .. })
        ));
        assert_eq!(
            SkylineError::NotPositiveDefinite {
                dof: 2,
                value: -0.5
            }
            .to_string(),
            "matrix is not positive definite: pivot -5e-1 at dof 2"
        );
    }

    #[test]
    fn singular_matrix_is_rejected() {
        let mut rng = Rng(3);
        for n in [2, 10, 100, 400] {
            let springs: Vec<[usize; 2]> = (1..n).map(|i| [i - 1, i]).collect();
            let pattern = SkylinePattern::from_groups(n, springs.iter().map(|s| s.as_slice()));
            let mut a = SkylineMatrix::new(pattern);
            let mut dense = DMatrix::<f64>::zeros(n, n);
            for s in &springs {
                let k = 1.0 + rng.uniform().abs() * 1e3;
                let dofs = [Some(s[0]), Some(s[1])];
                a.add_element(&dofs, |i, j| if i == j { k } else { -k });
                for (i, &r) in s.iter().enumerate() {
                    for (j, &c) in s.iter().enumerate() {
                        dense[(r, c)] += if i == j { k } else { -k };
                    }
                }
            }
            let rigid = DVector::from_element(n, 1.0);
            assert!((&dense * &rigid).amax() <= 1e-12 * dense.amax());
            match a.factor() {
                Err(SkylineError::NotPositiveDefinite { dof, value }) => {
                    assert_eq!(dof, n - 1, "n = {n}");
                    assert!(value.abs() <= DEFAULT_PIVOT_TOLERANCE * dense[(n - 1, n - 1)]);
                }
                other => panic!("n = {n}: expected NotPositiveDefinite, got {other:?}"),
            }

            a.set_zero();
            for s in &springs {
                let dofs = [Some(s[0]), Some(s[1])];
                a.add_element(&dofs, |i, j| if i == j { 1.0 } else { -1.0 });
            }
            a.add(0, 0, 1.0).unwrap();
            a.factor().unwrap();
            let mut x = vec![0.0; n];
            x[n - 1] = 1.0;
            a.solve_in_place(&mut x);
            let exact: Vec<f64> = (1..=n).map(|i| i as f64).collect();
            assert!(rel_err(&x, &exact) <= 1e-12, "n = {n}");
        }
    }

    /// Stiffness of a planar Euler-Bernoulli frame element (dofs u, v, theta at both ends)
    /// of length `l` at angle `phi`, in global coordinates, column-major.
    fn frame_element(ea: f64, ei: f64, l: f64, phi: f64) -> DMatrix<f64> {
        let (a, b, c, d, e) = (
            ea / l,
            12.0 * ei / l.powi(3),
            6.0 * ei / l.powi(2),
            4.0 * ei / l,
            2.0 * ei / l,
        );
        let local = DMatrix::from_row_slice(
            6,
            6,
            &[
                a, 0.0, 0.0, -a, 0.0, 0.0, //
                0.0, b, c, 0.0, -b, c, //
                0.0, c, d, 0.0, -c, e, //
                -a, 0.0, 0.0, a, 0.0, 0.0, //
                0.0, -b, -c, 0.0, b, -c, //
                0.0, c, e, 0.0, -c, d,
            ],
        );
        let mut t = DMatrix::zeros(6, 6);
        for o in [0, 3] {
            t[(o, o)] = phi.cos();
            t[(o, o + 1)] = phi.sin();
            t[(o + 1, o)] = -phi.sin();
            t[(o + 1, o + 1)] = phi.cos();
            t[(o + 2, o + 2)] = 1.0;
        }
        t.transpose() * local * t
    }

    #[test]
    fn free_frame_is_rejected_at_first_singular_minor() {
        for (elements, slenderness) in [(10, 10.0), (200, 100.0)] {
            let n = 3 * (elements + 1);
            let l = 1.0 / elements as f64;
            let r = l / slenderness;
            let groups: Vec<Vec<usize>> = (0..elements)
                .map(|e| (3 * e..3 * e + 6).collect())
                .collect();
            let mut a = SkylineMatrix::new(SkylinePattern::from_groups(
                n,
                groups.iter().map(Vec::as_slice),
            ));
            let mut dense = DMatrix::<f64>::zeros(n, n);
            for (e, g) in groups.iter().enumerate() {
                let k = frame_element(1.0, r * r, l, 0.3 * (0.37 * e as f64).sin());
                let dofs: Vec<Option<usize>> = g.iter().map(|&d| Some(d)).collect();
                a.add_element(&dofs, |i, j| k[(i, j)]);
                for (i, &gi) in g.iter().enumerate() {
                    for (j, &gj) in g.iter().enumerate() {
                        dense[(gi, gj)] += k[(i, j)];
                    }
                }
            }
            // The leading block without the last node is the clamped frame (SPD); adding
            // the axial dof of the last node admits the rigid translation along x.
            let m = n - 3;
            assert!(dense.view((0, 0), (m, m)).into_owned().cholesky().is_some());
            let mut translation = DVector::zeros(m + 1);
            for node in 0..=elements {
                translation[3 * node] = 1.0;
            }
            let lead = dense.view((0, 0), (m + 1, m + 1)).into_owned();
            assert!((&lead * &translation).amax() <= 1e-12 * lead.amax());

            match a.factor() {
                Err(SkylineError::NotPositiveDefinite { dof, value }) => {
                    assert_eq!(dof, m, "{elements} elements");
                    assert!(value.abs() <= DEFAULT_PIVOT_TOLERANCE * dense[(m, m)]);
                }
                other => panic!("expected NotPositiveDefinite, got {other:?}"),
            }
        }
    }

    #[test]
    fn linear_combination_matches_dense() {
        let mut rng = Rng(99);
        let n = 80;
        let mass = random_problem(&mut rng, n, 50, 4);
        let mut stiff = random_problem(&mut rng, n, 50, 4);
        stiff.groups = mass.groups.clone();
        let pattern = mass.pattern();
        let m = mass.assemble(&pattern);
        let k = stiff.assemble(&pattern);
        let (cm, ck) = (3.7e2, 0.85);
        let mut a = SkylineMatrix::new(pattern.clone());
        a.add(0, 0, 123.0).unwrap();
        a.set_linear_combination(cm, &m, ck, &k);
        let dense = mass.dense() * cm + stiff.dense() * ck;
        for i in 0..n {
            for j in 0..n {
                let d = dense[(i, j)];
                assert!(
                    (a.get(i, j) - d).abs() <= 1e-14 * dense.amax(),
                    "({i}, {j})"
                );
            }
        }
        a.factor().unwrap();
        let b: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        let mut x = b.clone();
        a.solve_in_place(&mut x);
        let reference = dense.cholesky().unwrap().solve(&DVector::from_vec(b));
        assert!(rel_err(&x, reference.as_slice()) <= 1e-12);

        let mut again = SkylineMatrix::new(pattern);
        again.set_linear_combination(cm, &m, ck, &k);
        let mut copy = SkylineMatrix::new(again.pattern().clone());
        copy.copy_from(&again);
        assert_eq!(copy.values(), again.values());
    }

    #[test]
    #[should_panic(expected = "same pattern")]
    fn linear_combination_rejects_other_pattern() {
        let g1: [&[usize]; 1] = [&[0, 1]];
        let g2: [&[usize]; 1] = [&[1, 2]];
        let x = SkylineMatrix::new(SkylinePattern::from_groups(3, g1));
        let y = SkylineMatrix::new(SkylinePattern::from_groups(3, g2));
        let mut a = SkylineMatrix::new(SkylinePattern::from_groups(3, g1));
        a.set_linear_combination(1.0, &x, 1.0, &y);
    }

    #[test]
    #[should_panic(expected = "not factorized")]
    fn solve_requires_factorization() {
        let mut a = SkylineMatrix::new(SkylinePattern::from_groups(2, std::iter::empty()));
        a.add(0, 0, 1.0).unwrap();
        a.add(1, 1, 1.0).unwrap();
        a.factor().unwrap();
        a.add(0, 0, 1.0).unwrap();
        let mut b = [1.0, 1.0];
        a.solve_in_place(&mut b);
    }

    #[test]
    fn refactor_with_new_values_on_same_pattern() {
        let mut rng = Rng(4242);
        let n = 150;
        let first = random_problem(&mut rng, n, 120, 4);
        let mut second = random_problem(&mut rng, n, 120, 4);
        second.groups = first.groups.clone();
        let pattern = first.pattern();
        let mut a = first.assemble(&pattern);
        let b: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();

        a.factor().unwrap();
        let mut x1 = b.clone();
        a.solve_in_place(&mut x1);
        let ref1 = first
            .dense()
            .cholesky()
            .unwrap()
            .solve(&DVector::from_vec(b.clone()));
        assert!(rel_err(&x1, ref1.as_slice()) <= 1e-12);

        a.set_zero();
        for (dofs, k) in second.groups.iter().zip(&second.elements) {
            let dofs: Vec<Option<usize>> = dofs.iter().map(|&d| Some(d)).collect();
            a.add_element_matrix(&dofs, k);
        }
        for i in 0..n {
            a.add(i, i, second.shift).unwrap();
        }
        a.factor().unwrap();
        let mut x2 = b.clone();
        a.solve_in_place(&mut x2);
        let ref2 = second
            .dense()
            .cholesky()
            .unwrap()
            .solve(&DVector::from_vec(b.clone()));
        assert!(rel_err(&x2, ref2.as_slice()) <= 1e-12);
        assert!(rel_err(&x1, &x2) > 1e-3);

        let fresh = first.assemble(&pattern);
        a.values_mut().copy_from_slice(fresh.values());
        assert!(!a.is_factored());
        a.factor().unwrap();
        let mut x3 = b.clone();
        a.solve_in_place(&mut x3);
        assert_eq!(x3, x1);
    }

    fn is_permutation(perm: &[usize]) -> bool {
        let mut seen = vec![false; perm.len()];
        perm.iter()
            .all(|&p| p < perm.len() && !std::mem::replace(&mut seen[p], true))
    }

    fn permute_groups(groups: &[Vec<usize>], perm: &[usize]) -> Vec<Vec<usize>> {
        groups
            .iter()
            .map(|g| g.iter().map(|&d| perm[d]).collect())
            .collect()
    }

    /// Dense structure of the graph (identity included) after renumbering.
    fn dense_structure(n: usize, groups: &[Vec<usize>], perm: &[usize]) -> DMatrix<f64> {
        let mut s = DMatrix::identity(n, n);
        for g in groups {
            for &r in g {
                for &c in g {
                    s[(perm[r], perm[c])] = 1.0;
                }
            }
        }
        s
    }

    fn dense_bandwidth(s: &DMatrix<f64>) -> usize {
        let n = s.nrows();
        (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .filter(|&(i, j)| s[(i, j)] != 0.0)
            .map(|(i, j)| i.abs_diff(j))
            .max()
            .unwrap_or(0)
    }

    /// Chain (or ring) of 3-node elements with `dofs_per_node` dofs per node.
    fn three_node_chain(elements: usize, dofs_per_node: usize, closed: bool) -> Vec<Vec<usize>> {
        let nodes = if closed {
            2 * elements
        } else {
            2 * elements + 1
        };
        (0..elements)
            .map(|e| {
                [2 * e, 2 * e + 1, (2 * e + 2) % nodes]
                    .iter()
                    .flat_map(|&node| (0..dofs_per_node).map(move |k| node * dofs_per_node + k))
                    .collect()
            })
            .collect()
    }

    #[test]
    fn rcm_returns_a_permutation() {
        let mut rng = Rng(8);
        for n in [0, 1, 2, 17, 120] {
            let mut groups: Vec<Vec<usize>> = Vec::new();
            if n > 0 {
                for _ in 0..n / 3 {
                    let m = 1 + rng.below(4);
                    groups.push((0..m).map(|_| rng.below(n)).collect());
                }
            }
            let perm = reverse_cuthill_mckee(n, groups.iter().map(Vec::as_slice));
            assert_eq!(perm.len(), n);
            assert!(is_permutation(&perm), "n = {n}");
            let permuted = permute_groups(&groups, &perm);
            let a = SkylinePattern::from_groups(n, permuted.iter().map(Vec::as_slice));
            let b = SkylinePattern::from_groups_permuted(&perm, groups.iter().map(Vec::as_slice));
            assert_eq!(a, b);
            assert_eq!(
                b.stored_entries(),
                dense_profile(&dense_structure(n, &groups, &perm))
            );
        }
    }

    #[test]
    fn rcm_recovers_chain_profile_from_shuffled_numbering() {
        let mut rng = Rng(31);
        for (elements, dofs_per_node) in [(1, 1), (2, 1), (25, 1), (60, 1), (40, 3)] {
            let natural = three_node_chain(elements, dofs_per_node, false);
            let n = (2 * elements + 1) * dofs_per_node;
            let identity: Vec<usize> = (0..n).collect();
            let natural_profile = dense_profile(&dense_structure(n, &natural, &identity));
            let natural_band = dense_bandwidth(&dense_structure(n, &natural, &identity));
            assert_eq!(
                SkylinePattern::from_groups(n, natural.iter().map(Vec::as_slice)).stored_entries(),
                natural_profile
            );

            let mut shuffle: Vec<usize> = (0..n).collect();
            rng.shuffle(&mut shuffle);
            let shuffled = permute_groups(&natural, &shuffle);
            let shuffled_profile = dense_profile(&dense_structure(n, &shuffled, &identity));

            let perm = reverse_cuthill_mckee(n, shuffled.iter().map(Vec::as_slice));
            assert!(is_permutation(&perm));
            let structure = dense_structure(n, &shuffled, &perm);
            let rcm_profile = dense_profile(&structure);
            let pattern =
                SkylinePattern::from_groups_permuted(&perm, shuffled.iter().map(Vec::as_slice));
            assert_eq!(pattern.stored_entries(), rcm_profile);
            assert_eq!(
                rcm_profile, natural_profile,
                "{elements} elements x {dofs_per_node}"
            );
            assert!(dense_bandwidth(&structure) <= natural_band);
            if elements >= 25 {
                assert!(shuffled_profile > 3 * natural_profile);
            }
        }
    }

    #[test]
    fn rcm_on_ring_gives_twice_element_bandwidth() {
        for (elements, dofs_per_node) in [(30, 1), (100, 1), (40, 3)] {
            let ring = three_node_chain(elements, dofs_per_node, true);
            let n = 2 * elements * dofs_per_node;
            let element_dofs = 3 * dofs_per_node;
            let identity: Vec<usize> = (0..n).collect();
            let natural = dense_structure(n, &ring, &identity);
            assert!(dense_bandwidth(&natural) >= n - element_dofs);

            let perm = reverse_cuthill_mckee(n, ring.iter().map(Vec::as_slice));
            assert!(is_permutation(&perm));
            let structure = dense_structure(n, &ring, &perm);
            let band = dense_bandwidth(&structure);
            let pattern =
                SkylinePattern::from_groups_permuted(&perm, ring.iter().map(Vec::as_slice));
            assert_eq!(pattern.bandwidth(), band);
            assert!(
                band <= 2 * (element_dofs - 1),
                "{elements} elements x {dofs_per_node}: bandwidth {band}"
            );
            assert!(pattern.stored_entries() < dense_profile(&natural));
        }
    }

    #[test]
    fn rcm_ordering_solves_the_same_system() {
        let mut rng = Rng(1234);
        let elements = 30;
        let dofs_per_node = 3;
        let chain = three_node_chain(elements, dofs_per_node, false);
        let n = (2 * elements + 1) * dofs_per_node;
        let mut shuffle: Vec<usize> = (0..n).collect();
        rng.shuffle(&mut shuffle);
        let mut prob = random_problem(&mut rng, n, 0, 1);
        for g in permute_groups(&chain, &shuffle) {
            let m = g.len();
            let r: Vec<f64> = (0..m * m).map(|_| rng.uniform()).collect();
            let mut k = vec![0.0; m * m];
            for i in 0..m {
                for j in 0..m {
                    k[i + j * m] = (0..m).map(|l| r[i + l * m] * r[j + l * m]).sum();
                }
            }
            prob.groups.push(g);
            prob.elements.push(k);
        }
        let perm = reverse_cuthill_mckee(n, prob.groups.iter().map(Vec::as_slice));
        let renumbered = Problem {
            n,
            groups: permute_groups(&prob.groups, &perm),
            elements: prob.elements.clone(),
            shift: prob.shift,
        };
        let pattern = renumbered.pattern();
        assert!(pattern.stored_entries() * 4 < prob.pattern().stored_entries());
        let mut a = renumbered.assemble(&pattern);
        a.factor().unwrap();

        let b: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        let mut pb = vec![0.0; n];
        for (old, &new) in perm.iter().enumerate() {
            pb[new] = b[old];
        }
        a.solve_in_place(&mut pb);
        let x: Vec<f64> = (0..n).map(|old| pb[perm[old]]).collect();
        let reference = prob
            .dense()
            .cholesky()
            .unwrap()
            .solve(&DVector::from_vec(b));
        assert!(rel_err(&x, reference.as_slice()) <= 1e-12);
    }
}
