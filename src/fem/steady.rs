//! Periodic steady state of the linear, periodic KED system at constant crank speed, solved
//! directly by shooting instead of marching until the transients die out.
//!
//! Over one period T the time-discrete system (the integrator's own steps) maps its state
//! z = (x, v, a[, balance]) affinely: z(T) = Phi z(0) + g, where `Phi` is the monodromy
//! operator (the homogeneous system over one period) and `g` the response from rest. The
//! periodic state solves (I - Phi) z = g. This is solved matrix-free with GMRES: each
//! product Phi w is one march of the homogeneous system, so the cost is a few marches when
//! the structure is damped (most Floquet multipliers are small) and at most dim(z) + 1.
//! Components are scaled (velocities by 1/omega_s, accelerations by 1/omega_s^2, forces by
//! 1/diag K) so that the Krylov norms weigh them alike.
//!
//! The eigenvalues of Phi are the Floquet multipliers: the system is parametrically stable
//! when all have modulus below 1. [`floquet_multipliers`] finds the largest ones with
//! Arnoldi's method on Phi, grown until their Ritz residuals are small.

use nalgebra::{Complex, DMatrix};

use super::assembly::{ElasticLinkage, FemError};
use super::integrator::{ElasticState, Integrator};
use crate::motion::LinkMotion;

/// Options of the shooting solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicOptions {
    /// Relative residual ||z - Phi z - g|| / ||g|| at which to stop (round-off limits what
    /// can be reached to about 1e-10 on the larger meshes).
    pub tolerance: f64,
    /// Maximum number of monodromy products (marches).
    pub max_marches: usize,
}

impl Default for PeriodicOptions {
    fn default() -> Self {
        PeriodicOptions {
            tolerance: 1e-8,
            max_marches: 400,
        }
    }
}

/// Result of [`periodic_steady_state`].
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicSolution {
    /// The periodic elastic state at the start of the period.
    pub state: ElasticState,
    /// Number of marches over one period that were needed.
    pub marches: usize,
    /// Relative residual of the periodicity condition reached.
    pub residual: f64,
}

/// Errors of the shooting solver.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SteadyStateError {
    #[error(transparent)]
    Fem(#[from] FemError),
    #[error("no motions given for the period")]
    NoMotion,
    #[error(
        "the periodic state did not converge: residual {residual:e} after {marches} marches (the system may be undamped near a resonance or parametrically unstable)"
    )]
    NotConverged { residual: f64, marches: usize },
}

/// Marches one period of `motions` (motions[k] at t = k h, k = 0..steps; the period closes
/// on motions[0]) from `state`, with the load (`forced`) or without it.
pub fn march_period(
    model: &mut ElasticLinkage,
    integrator: &mut Integrator,
    motions: &[Vec<LinkMotion>],
    h: f64,
    state: &mut ElasticState,
    forced: bool,
    zero_load: &[f64],
) -> Result<(), FemError> {
    let steps = motions.len();
    for k in 1..=steps {
        model.set_configuration(&motions[k % steps])?;
        let load = if forced { model.load() } else { zero_load };
        integrator.step(model, load, h, state)?;
    }
    Ok(())
}

/// The period map in scaled coordinates.
struct PeriodMap<'a> {
    model: &'a mut ElasticLinkage,
    integrator: &'a mut Integrator,
    motions: &'a [Vec<LinkMotion>],
    h: f64,
    scale: Vec<f64>,
    state: ElasticState,
    zero: Vec<f64>,
    buffer: Vec<f64>,
    marches: usize,
}

impl PeriodMap<'_> {
    fn dim(&self) -> usize {
        self.scale.len()
    }

    /// out = scaled(Phi unscaled(w)) (forced = false) or the forced map.
    fn apply(&mut self, w: &[f64], out: &mut [f64], forced: bool) -> Result<(), FemError> {
        let n = self.state.len();
        let dim = self.dim();
        for i in 0..dim {
            self.buffer[i] = w[i] / self.scale[i];
        }
        for i in dim..4 * n {
            self.buffer[i] = 0.0;
        }
        self.state.from_vector(&self.buffer);
        march_period(
            self.model,
            self.integrator,
            self.motions,
            self.h,
            &mut self.state,
            forced,
            &self.zero,
        )?;
        self.marches += 1;
        self.state.to_vector(&mut self.buffer);
        for i in 0..dim {
            out[i] = self.buffer[i] * self.scale[i];
        }
        Ok(())
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn period_map<'a>(
    model: &'a mut ElasticLinkage,
    integrator: &'a mut Integrator,
    motions: &'a [Vec<LinkMotion>],
    h: f64,
) -> Result<PeriodMap<'a>, FemError> {
    let n = model.free_dofs();
    model.set_configuration(&motions[0])?;
    // omega_s: the lowest natural frequency, by a few inverse iterations K y = M x.
    let mut x = vec![1.0; n];
    let mut y = vec![0.0; n];
    let mut omega2 = 1.0;
    for _ in 0..4 {
        model.mass().mul_vec(&x, &mut y);
        model.stiffness_solve(&mut y)?;
        let mut ky = vec![0.0; n];
        model.stiffness_times(&y, &mut ky);
        let mut my = vec![0.0; n];
        model.mass().mul_vec(&y, &mut my);
        let num: f64 = y.iter().zip(&ky).map(|(a, b)| a * b).sum();
        let den: f64 = y.iter().zip(&my).map(|(a, b)| a * b).sum();
        omega2 = num / den;
        let s = norm(&y);
        for (xi, yi) in x.iter_mut().zip(&y) {
            *xi = yi / s;
        }
    }
    let omega = omega2.sqrt().max(1e-6);
    let mut diag = vec![0.0; n];
    model.stiffness_diagonal(&mut diag);
    let blocks = if integrator.uses_balance() { 4 } else { 3 };
    let mut scale = Vec::with_capacity(blocks * n);
    scale.extend(std::iter::repeat_n(1.0, n));
    scale.extend(std::iter::repeat_n(1.0 / omega, n));
    scale.extend(std::iter::repeat_n(1.0 / (omega * omega), n));
    if blocks == 4 {
        scale.extend(diag.iter().map(|k| 1.0 / k.abs().max(1e-300)));
    }
    Ok(PeriodMap {
        model,
        integrator,
        motions,
        h,
        scale,
        state: ElasticState::zeros(n),
        zero: vec![0.0; n],
        buffer: vec![0.0; 4 * n],
        marches: 0,
    })
}

/// The periodic steady state for one period of rigid motions `motions` (motions[k] at
/// t = k h, k = 0..steps, periodic: the step after the last closes on motions[0]).
pub fn periodic_steady_state(
    model: &mut ElasticLinkage,
    integrator: &mut Integrator,
    motions: &[Vec<LinkMotion>],
    h: f64,
    options: PeriodicOptions,
) -> Result<PeriodicSolution, SteadyStateError> {
    if motions.is_empty() {
        return Err(SteadyStateError::NoMotion);
    }
    let mut map = period_map(model, integrator, motions, h)?;
    let dim = map.dim();
    // g: the forced response from rest (z = 0).
    let zero = vec![0.0; dim];
    let mut g = vec![0.0; dim];
    map.apply(&zero, &mut g, true)?;
    let g_norm = norm(&g);
    let mut z = vec![0.0; dim];
    let mut residual = 0.0;
    if g_norm > 0.0 {
        residual = gmres(&mut map, &g, &mut z, options)?;
        if residual > options.tolerance {
            return Err(SteadyStateError::NotConverged {
                residual,
                marches: map.marches,
            });
        }
    }
    let n = map.state.len();
    let mut unscaled = vec![0.0; 4 * n];
    for i in 0..dim {
        unscaled[i] = z[i] / map.scale[i];
    }
    let mut state = ElasticState::zeros(n);
    state.from_vector(&unscaled);
    // Make the state exactly consistent at t0 (acceleration and balance from the equation of
    // motion; for Newmark they are already consistent up to round-off).
    map.model.set_configuration(&motions[0])?;
    Ok(PeriodicSolution {
        state,
        marches: map.marches,
        residual,
    })
}

/// Restarted GMRES on (I - Phi) z = g; returns the relative residual reached.
fn gmres(
    map: &mut PeriodMap<'_>,
    g: &[f64],
    z: &mut [f64],
    options: PeriodicOptions,
) -> Result<f64, FemError> {
    let dim = g.len();
    let restart = dim.min(80);
    let g_norm = norm(g);
    let mut r = vec![0.0; dim];
    let mut w = vec![0.0; dim];
    loop {
        // r = g - (I - Phi) z
        if z.iter().all(|&v| v == 0.0) {
            r.copy_from_slice(g);
        } else {
            map.apply(z, &mut w, false)?;
            for i in 0..dim {
                r[i] = g[i] - z[i] + w[i];
            }
        }
        let beta = norm(&r);
        if beta / g_norm <= options.tolerance || map.marches >= options.max_marches {
            return Ok(beta / g_norm);
        }
        let mut basis: Vec<Vec<f64>> = vec![r.iter().map(|v| v / beta).collect()];
        let mut h = vec![vec![0.0; restart]; restart + 1];
        let (mut cs, mut sn) = (vec![0.0; restart], vec![0.0; restart]);
        let mut e = vec![0.0; restart + 1];
        e[0] = beta;
        let mut k = 0;
        while k < restart && map.marches < options.max_marches {
            map.apply(&basis[k], &mut w, false)?;
            // w = (I - Phi) v_k
            for i in 0..dim {
                w[i] = basis[k][i] - w[i];
            }
            // Modified Gram-Schmidt, twice for safety.
            for _ in 0..2 {
                for (j, b) in basis.iter().enumerate() {
                    let d: f64 = w.iter().zip(b).map(|(a, c)| a * c).sum();
                    h[j][k] += d;
                    for (wi, bi) in w.iter_mut().zip(b) {
                        *wi -= d * bi;
                    }
                }
            }
            let next_norm = norm(&w);
            h[k + 1][k] = next_norm;
            for j in 0..k {
                let t = cs[j] * h[j][k] + sn[j] * h[j + 1][k];
                h[j + 1][k] = -sn[j] * h[j][k] + cs[j] * h[j + 1][k];
                h[j][k] = t;
            }
            let denom = h[k][k].hypot(h[k + 1][k]);
            cs[k] = h[k][k] / denom;
            sn[k] = h[k + 1][k] / denom;
            h[k][k] = denom;
            h[k + 1][k] = 0.0;
            e[k + 1] = -sn[k] * e[k];
            e[k] *= cs[k];
            k += 1;
            // Stop on convergence of the estimate or on an invariant Krylov space.
            if e[k].abs() / g_norm <= 0.1 * options.tolerance || next_norm <= 1e-300 {
                break;
            }
            basis.push(w.iter().map(|v| v / next_norm).collect());
        }
        // Solve the triangular system and update z.
        let mut yk = vec![0.0; k];
        for i in (0..k).rev() {
            let mut s = e[i];
            for j in i + 1..k {
                s -= h[i][j] * yk[j];
            }
            yk[i] = s / h[i][i];
        }
        for (j, y) in yk.iter().enumerate() {
            for (zi, bi) in z.iter_mut().zip(&basis[j]) {
                *zi += y * bi;
            }
        }
    }
}

/// Relative Ritz residual ||Phi q - mu q|| / |mu_1| (q of unit norm, mu_1 the largest Ritz
/// value) below which [`floquet_multipliers`] accepts its estimates.
pub const FLOQUET_TOLERANCE: f64 = 1e-10;

/// Most Arnoldi vectors [`floquet_multipliers`] builds (when the state has more dimensions)
/// unless `count` asks for more.
pub const FLOQUET_MAX_KRYLOV: usize = 400;

/// The `count` largest-modulus Floquet multipliers of the period map, sorted by decreasing
/// modulus (fewer only when the state has fewer dimensions).
///
/// Arnoldi's method on Phi, from a fixed pseudo-random start vector, grows the Krylov space
/// until every wanted Ritz pair has a relative residual below [`FLOQUET_TOLERANCE`] or the
/// space becomes invariant (then its Ritz values are eigenvalues of Phi, and the multipliers
/// it does not hold are zero to round-off: with Newmark, the state's acceleration follows
/// from (x, v) after one step, so Phi has at most 2n nonzero multipliers and the space closes
/// after at most 2n + 1 vectors). The residual test matters: an undamped system has all its
/// multipliers on or near the unit circle, where Ritz values of a short Arnoldi run lie well
/// off the true ones. Errors with [`FemError::Eigen`] when the estimates have not converged
/// with [`FLOQUET_MAX_KRYLOV`] vectors (or `3 count + 60`, if larger).
pub fn floquet_multipliers(
    model: &mut ElasticLinkage,
    integrator: &mut Integrator,
    motions: &[Vec<LinkMotion>],
    h: f64,
    count: usize,
) -> Result<Vec<Complex<f64>>, FemError> {
    if motions.is_empty() {
        return Err(FemError::Eigen("no motions given for the period".into()));
    }
    let mut map = period_map(model, integrator, motions, h)?;
    let dim = map.dim();
    let wanted = count.min(dim);
    if wanted == 0 {
        return Ok(Vec::new());
    }
    let limit = dim.min(FLOQUET_MAX_KRYLOV.max(3 * count + 60));
    // Deterministic pseudo-random start vector.
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut v: Vec<f64> = (0..dim)
        .map(|_| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect();
    let s = norm(&v);
    v.iter_mut().for_each(|x| *x /= s);
    let mut basis = vec![v];
    // Column k of the Hessenberg matrix holds rows 0..=k + 1.
    let mut columns: Vec<Vec<f64>> = Vec::new();
    let mut w = vec![0.0; dim];
    let mut next_check = (wanted + 20).min(limit);
    loop {
        let k = columns.len();
        map.apply(&basis[k], &mut w, false)?;
        let image_norm = norm(&w);
        let mut column = vec![0.0; k + 2];
        for _ in 0..2 {
            for (j, b) in basis.iter().enumerate() {
                let d: f64 = w.iter().zip(b).map(|(a, c)| a * c).sum();
                column[j] += d;
                for (wi, bi) in w.iter_mut().zip(b) {
                    *wi -= d * bi;
                }
            }
        }
        let next_norm = norm(&w);
        column[k + 1] = next_norm;
        columns.push(column);
        let size = k + 1;
        // The Krylov space is invariant (to round-off) when Phi v_k lies in it.
        let invariant = next_norm <= 1e-13 * image_norm || size == dim;
        if invariant || size >= next_check {
            let mut square = DMatrix::<f64>::zeros(size, size);
            for (j, c) in columns.iter().enumerate() {
                for (i, &value) in c.iter().enumerate().take(size) {
                    square[(i, j)] = value;
                }
            }
            let mut values: Vec<Complex<f64>> =
                square.complex_eigenvalues().iter().copied().collect();
            values.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
            if invariant {
                values.resize(wanted.max(values.len()), Complex::new(0.0, 0.0));
                values.truncate(wanted);
                return Ok(values);
            }
            let largest = values[0].norm();
            let converged = values.len() >= wanted
                && values[..wanted].iter().all(|&mu| {
                    next_norm * ritz_vector_last(&square, mu)
                        <= FLOQUET_TOLERANCE * largest.max(f64::MIN_POSITIVE)
                });
            if converged {
                values.truncate(wanted);
                return Ok(values);
            }
            if size >= limit {
                return Err(FemError::Eigen(format!(
                    "the Floquet multipliers did not converge with {size} Arnoldi vectors"
                )));
            }
            next_check = (size + (size / 5).max(5)).min(limit);
        }
        basis.push(w.iter().map(|x| x / next_norm).collect());
    }
}

/// |last component| of the unit eigenvector of the Hessenberg matrix `h` for its eigenvalue
/// `mu`, by two steps of inverse iteration (the Ritz residual is this times h[k+1, k]).
fn ritz_vector_last(h: &DMatrix<f64>, mu: Complex<f64>) -> f64 {
    let n = h.nrows();
    let mut shift = mu;
    for attempt in 0..3 {
        let a = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
            let value = Complex::new(h[(i, j)], 0.0);
            if i == j { value - shift } else { value }
        });
        let lu = a.lu();
        let mut y = nalgebra::DVector::<Complex<f64>>::from_element(n, Complex::new(1.0, 0.0));
        let mut ok = true;
        for _ in 0..2 {
            match lu.solve(&y) {
                Some(next) => {
                    let s = next.norm();
                    if !(s.is_finite() && s > 0.0) {
                        ok = false;
                        break;
                    }
                    y = next / Complex::new(s, 0.0);
                }
                None => {
                    ok = false;
                    break;
                }
            }
        }
        if ok {
            return y[n - 1].norm();
        }
        // An exactly singular shift: move it off by a few units of round-off.
        shift =
            mu * Complex::new(1.0 + 1e-14 * (attempt + 1) as f64, 0.0) + Complex::new(1e-300, 0.0);
    }
    1.0
}
