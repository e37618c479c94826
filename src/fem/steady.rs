//! Periodic steady state of the linear, periodic KED system at constant crank speed, solved
//! directly by shooting instead of marching until the transients die out.
//!
//! Over one period T the time-discrete system (the integrator's own steps) maps its state
//! affinely: z(T) = Phi z(0) + g, where `Phi` is the monodromy operator (the homogeneous
//! system over one period) and `g` the response from rest. The state is reduced to what the
//! integrator carries from step to step: z = (x, v) for Newmark, whose acceleration follows
//! from the equation of motion, and z = (x, v, a) for generalized-alpha, whose balance
//! F - C v - K x does. The periodic state solves (I - Phi) z = g. This is solved matrix-free
//! with GMRES: each product Phi w is one march of the homogeneous system, so the cost is a few
//! marches when the structure is damped (most Floquet multipliers are small) and at most
//! dim(z) + 1. Inner products are the energy one, x^T K0 x + v^T M v + h^2 a^T M a (K0 the
//! stiffness at the start of the period), in which the map of an undamped frozen structure is
//! orthogonal: the Krylov methods then see a well-conditioned operator.
//!
//! The exact level's period map P is nonlinear. Its fixed point z = P(z) is found by
//! Anderson's method (type II, mixing 1): each iterate is one march, and the differences of
//! the iterates' residuals f = P(z) - z and images, dF and dG, are the map's secant pairs:
//! z_k+1 = P(z_k) - dG gamma with gamma the least-squares solution of dF gamma = f_k (energy
//! norm). On an affine map this is GMRES on (I - Phi) z = g (Walker & Ni 2011) with no march
//! spent on products alone: half the marches of Newton-Krylov shooting (GMRES on the
//! linearized map by directional differences, kept as [`ExactShooting::NewtonKrylov`] and as
//! the fallback).
//!
//! The eigenvalues of Phi are the Floquet multipliers: the system is parametrically stable
//! when all have modulus below 1. [`floquet_multipliers`] finds the largest ones with
//! Arnoldi's method on Phi, grown until their Ritz residuals are small.

use nalgebra::{Complex, DMatrix};

use super::assembly::{ElasticLinkage, FemError, ModelLevel};
use super::integrator::{ElasticState, Integrator};
use super::skyline::SkylineMatrix;
use crate::motion::LinkMotion;

/// Told the number of marches made so far after each march of one period (a shooting
/// solve's or a Floquet estimate's): for progress reports of long runs.
pub type MarchObserver<'a> = &'a dyn Fn(usize);

/// Options of the shooting solver.
#[derive(Clone, Copy)]
pub struct PeriodicOptions<'a> {
    /// Relative residual ||z - Phi z - g|| / ||g|| (energy norm) at which to stop
    /// (round-off limits what can be reached to about 1e-10 on the larger meshes).
    pub tolerance: f64,
    /// Maximum number of monodromy products (marches).
    pub max_marches: usize,
    /// The method for the exact level's nonlinear period map (the other levels' map is
    /// affine and solved by GMRES).
    pub exact_shooting: ExactShooting,
    /// Told of every march (none by default).
    pub observer: Option<MarchObserver<'a>>,
}

impl Default for PeriodicOptions<'_> {
    fn default() -> Self {
        PeriodicOptions {
            tolerance: 1e-8,
            max_marches: 400,
            exact_shooting: ExactShooting::default(),
            observer: None,
        }
    }
}

impl std::fmt::Debug for PeriodicOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PeriodicOptions")
            .field("tolerance", &self.tolerance)
            .field("max_marches", &self.max_marches)
            .field("exact_shooting", &self.exact_shooting)
            .field("observer", &self.observer.is_some())
            .finish()
    }
}

/// How the exact level's periodic state z = P(z) is solved for (both from one march from the
/// exact quasi-static deflection).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExactShooting {
    /// Anderson's method on the fixed point: one march per iterate, the secant pairs of the
    /// iterates standing in for the Jacobian (10 marches on the four-bar at 8 elements per
    /// link); Newton-Krylov from the best iterate should it not converge in
    /// [`ANDERSON_MARCHES`] marches.
    #[default]
    Anderson,
    /// Newton-Krylov: GMRES on the linearized map, each product a march by a directional
    /// difference (20 marches on the four-bar at 8 elements per link).
    NewtonKrylov,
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
        "the periodic state did not converge: residual {residual:e} after {marches} marches (the system may be undamped near a resonance or parametrically unstable; on a fine mesh Newmark's average acceleration leaves the stiff, heavily damped modes with multipliers near 1, which slows the shooting: generalized-alpha, whose spectral radius below 1 damps them, converges in a few marches)"
    )]
    NotConverged { residual: f64, marches: usize },
}

/// The point loads of every step of a period: `point_loads[k][i]` is point load i's force
/// (global frame) \[N\] and moment [N m] at step k; empty: the model's point loads stay as they
/// are (loads that vary with the crank angle, an indicator diagram, change from step to step).
pub type PeriodPointLoads = [Vec<([f64; 2], f64)>];

/// Moves the model to step `k` of the period: its point loads (if given), then its motions (so
/// the kineto-static axial forces of the geometric stiffness include the loads).
fn configure_step(
    model: &mut ElasticLinkage,
    motions: &[Vec<LinkMotion>],
    point_loads: &PeriodPointLoads,
    k: usize,
) -> Result<(), FemError> {
    if let Some(loads) = point_loads.get(k) {
        for (i, &(force, moment)) in loads.iter().enumerate() {
            model.set_point_load(i, force, moment);
        }
    }
    model.set_configuration(&motions[k])
}

/// Marches one period of `motions` (motions\[k\] at t = k h, k = 0..steps; the period closes
/// on motions\[0\]) from `state`, with the load (`forced`) or without it.
pub fn march_period(
    model: &mut ElasticLinkage,
    integrator: &mut Integrator,
    motions: &[Vec<LinkMotion>],
    h: f64,
    state: &mut ElasticState,
    forced: bool,
    zero_load: &[f64],
) -> Result<(), FemError> {
    march_loaded_period(model, integrator, motions, &[], h, state, forced, zero_load)
}

/// [`march_period`] with the point loads of every step.
#[allow(clippy::too_many_arguments)]
fn march_loaded_period(
    model: &mut ElasticLinkage,
    integrator: &mut Integrator,
    motions: &[Vec<LinkMotion>],
    point_loads: &PeriodPointLoads,
    h: f64,
    state: &mut ElasticState,
    forced: bool,
    zero_load: &[f64],
) -> Result<(), FemError> {
    let steps = motions.len();
    for k in 1..=steps {
        configure_step(model, motions, point_loads, k % steps)?;
        let load = if forced { model.load() } else { zero_load };
        integrator.step(model, load, h, state)?;
    }
    Ok(())
}

/// The period map on the reduced state z = (x, v) (Newmark) or (x, v, a) (generalized-alpha),
/// with the energy inner product <z, z'> = x^T K0 x' + v^T M v' + h^2 a^T M a' (K0 the
/// stiffness at the start of the period without geometric stiffness).
struct PeriodMap<'a> {
    model: &'a mut ElasticLinkage,
    integrator: &'a mut Integrator,
    motions: &'a [Vec<LinkMotion>],
    point_loads: &'a PeriodPointLoads,
    h: f64,
    n: usize,
    blocks: usize,
    stiffness: SkylineMatrix,
    state: ElasticState,
    zero: Vec<f64>,
    marches: usize,
    /// A state z and its image P(z) under the forced period map: the homogeneous map is then
    /// P's linearization at z, by a directional difference (the exact level's Newton-Krylov).
    linearization: Option<(Vec<f64>, Vec<f64>)>,
    /// Told of every march.
    observer: Option<MarchObserver<'a>>,
}

/// Relative size (energy norm, against the state's) of the directional differences of the
/// exact level's linearized period map.
const DIFFERENCE_STEP: f64 = 1e-6;

impl PeriodMap<'_> {
    fn dim(&self) -> usize {
        self.blocks * self.n
    }

    /// Puts the reduced state `z` into the integrator state at the start of the period and
    /// completes it (Newmark: the acceleration; generalized-alpha: the balance) from the
    /// equation of motion with the load (`forced`) or without it.
    fn load_state(&mut self, z: &[f64], forced: bool) -> Result<(), FemError> {
        let n = self.n;
        self.state.displacement.copy_from_slice(&z[..n]);
        self.state.velocity.copy_from_slice(&z[n..2 * n]);
        configure_step(self.model, self.motions, self.point_loads, 0)?;
        let load = if forced {
            self.model.load()
        } else {
            &self.zero[..]
        };
        if self.blocks == 2 {
            self.integrator
                .initialize(self.model, load, &mut self.state)?;
        } else {
            self.state.acceleration.copy_from_slice(&z[2 * n..3 * n]);
            self.integrator
                .update_balance(self.model, load, &mut self.state);
        }
        Ok(())
    }

    /// out = Phi w (forced = false) or Phi w + g (forced = true).
    fn apply(&mut self, w: &[f64], out: &mut [f64], forced: bool) -> Result<(), FemError> {
        if !forced && let Some((z, pz)) = self.linearization.take() {
            // P'(z) w = (P(z + e w) - P(z)) / e.
            let mut scratch = vec![0.0; w.len()];
            let size = self.norm(&z, &mut scratch).max(f64::MIN_POSITIVE);
            let length = self.norm(w, &mut scratch);
            let result = if length == 0.0 {
                out.iter_mut().for_each(|o| *o = 0.0);
                Ok(())
            } else {
                let e = DIFFERENCE_STEP * size / length;
                let shifted: Vec<f64> = z.iter().zip(w).map(|(a, b)| a + e * b).collect();
                self.apply(&shifted, out, true).map(|()| {
                    for (o, p) in out.iter_mut().zip(&pz) {
                        *o = (*o - p) / e;
                    }
                })
            };
            self.linearization = Some((z, pz));
            return result;
        }
        self.load_state(w, forced)?;
        march_loaded_period(
            self.model,
            self.integrator,
            self.motions,
            self.point_loads,
            self.h,
            &mut self.state,
            forced,
            &self.zero,
        )?;
        self.marches += 1;
        if let Some(observer) = self.observer {
            observer(self.marches);
        }
        let n = self.n;
        out[..n].copy_from_slice(&self.state.displacement);
        out[n..2 * n].copy_from_slice(&self.state.velocity);
        if self.blocks == 3 {
            out[2 * n..3 * n].copy_from_slice(&self.state.acceleration);
        }
        Ok(())
    }

    /// out = W z, the matrix of the energy inner product.
    fn weight(&self, z: &[f64], out: &mut [f64]) {
        let n = self.n;
        self.stiffness.mul_vec(&z[..n], &mut out[..n]);
        let mass = self.model.mass();
        mass.mul_vec(&z[n..2 * n], &mut out[n..2 * n]);
        if self.blocks == 3 {
            mass.mul_vec(&z[2 * n..3 * n], &mut out[2 * n..3 * n]);
            let h2 = self.h * self.h;
            out[2 * n..3 * n].iter_mut().for_each(|v| *v *= h2);
        }
    }

    /// The energy norm of `z`, with `scratch` of the state's length.
    fn norm(&self, z: &[f64], scratch: &mut [f64]) -> f64 {
        self.weight(z, scratch);
        dot(z, scratch).max(0.0).sqrt()
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Orthogonalizes `w` against the W-orthonormal `basis` (with `weighted[j]` = W basis\[j\]) by
/// modified Gram-Schmidt done twice, adding the coefficients to `column`.
fn orthogonalize(w: &mut [f64], basis: &[Vec<f64>], weighted: &[Vec<f64>], column: &mut [f64]) {
    for _ in 0..2 {
        for (j, (b, wb)) in basis.iter().zip(weighted).enumerate() {
            let d = dot(w, wb);
            column[j] += d;
            for (wi, bi) in w.iter_mut().zip(b) {
                *wi -= d * bi;
            }
        }
    }
}

/// Decay of generalized-alpha's spurious root over a period above which the periodic state's
/// acceleration is taken consistent with the equation of motion at the period's start (the
/// state reduced to (x, v), as for Newmark). The spurious root's modulus per step is the
/// spectral radius at infinity rho; over the N steps of a period the period map keeps a
/// cluster of eigenvalues near rho^N in the acceleration, a numerical component that GMRES
/// resolves slowly as rho^N nears 1 (rho = 0.9999 at 1080 steps: 0.90, not converged after
/// 400 marches) and that is undetermined at rho = 1 (the scheme, with alpha_m = alpha_f =
/// 1/2, then marches the displacements of Newmark's average acceleration: the reduced periodic
/// state equals Newmark's to 4e-10 of the peak stress, tested).
const WEAK_SPURIOUS_DECAY: f64 = 0.5;

/// `full_state`: the map on (x, v, a) whatever the scheme (the Floquet multipliers of the
/// march itself; see [`floquet_estimate`]).
fn period_map<'a>(
    model: &'a mut ElasticLinkage,
    integrator: &'a mut Integrator,
    motions: &'a [Vec<LinkMotion>],
    point_loads: &'a PeriodPointLoads,
    h: f64,
    full_state: bool,
    observer: Option<MarchObserver<'a>>,
) -> Result<PeriodMap<'a>, FemError> {
    let n = model.free_dofs();
    configure_step(model, motions, point_loads, 0)?;
    let mut stiffness = model.mass().clone();
    model.assemble_elastic_stiffness(&mut stiffness);
    let blocks = if !full_state
        && (integrator.acceleration_is_consistent()
            || integrator.spurious_decay(motions.len()) > WEAK_SPURIOUS_DECAY)
    {
        2
    } else {
        3
    };
    Ok(PeriodMap {
        model,
        integrator,
        motions,
        point_loads,
        h,
        n,
        blocks,
        stiffness,
        state: ElasticState::zeros(n),
        zero: vec![0.0; n],
        marches: 0,
        linearization: None,
        observer,
    })
}

/// The periodic steady state for one period of rigid motions `motions` (motions\[k\] at
/// t = k h, k = 0..steps, periodic: the step after the last closes on motions\[0\]).
///
/// The returned state is consistent with the equation of motion at motions\[0\] (Newmark's
/// acceleration, generalized-alpha's balance). The model is left at motions\[0\].
pub fn periodic_steady_state(
    model: &mut ElasticLinkage,
    integrator: &mut Integrator,
    motions: &[Vec<LinkMotion>],
    h: f64,
    options: PeriodicOptions,
) -> Result<PeriodicSolution, SteadyStateError> {
    periodic_loaded_steady_state(model, integrator, motions, &[], h, options)
}

/// [`periodic_steady_state`] with the point loads of every step (`point_loads[k]` at motions\[k\]
/// or, empty, the model's point loads as they are).
pub fn periodic_loaded_steady_state(
    model: &mut ElasticLinkage,
    integrator: &mut Integrator,
    motions: &[Vec<LinkMotion>],
    point_loads: &PeriodPointLoads,
    h: f64,
    options: PeriodicOptions,
) -> Result<PeriodicSolution, SteadyStateError> {
    if motions.is_empty() {
        return Err(SteadyStateError::NoMotion);
    }
    let mut map = period_map(
        model,
        integrator,
        motions,
        point_loads,
        h,
        false,
        options.observer,
    )?;
    if map.model.options().exact() {
        let (z, residual) = exact_periodic_state(&mut map, options);
        map.model.set_level(ModelLevel::Exact);
        let (z, residual) = (z?, residual);
        map.load_state(&z, true)?;
        return Ok(PeriodicSolution {
            state: map.state.clone(),
            marches: map.marches,
            residual,
        });
    }
    let dim = map.dim();
    // g: the forced response from rest (z = 0).
    let zero = vec![0.0; dim];
    let mut g = vec![0.0; dim];
    map.apply(&zero, &mut g, true)?;
    let mut scratch = vec![0.0; dim];
    let g_norm = map.norm(&g, &mut scratch);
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
    map.load_state(&z, true)?;
    Ok(PeriodicSolution {
        state: map.state.clone(),
        marches: map.marches,
        residual,
    })
}

/// Outer iterations of the exact level's Newton-Krylov shooting before it fails.
const EXACT_SHOOTING_ITERATIONS: usize = 40;

/// Relative residual of the inner (linearized) solves of the exact level's Newton-Krylov
/// shooting.
const EXACT_INNER_TOLERANCE: f64 = 1e-2;

/// The periodic state of the exact level by `options.exact_shooting` from the exact
/// quasi-static deflection at the period's start (moving along with the motion). Returns the
/// reduced state and the relative residual ||P(z) - z|| / ||P(z)|| (energy norm).
fn exact_periodic_state(
    map: &mut PeriodMap<'_>,
    options: PeriodicOptions,
) -> (Result<Vec<f64>, SteadyStateError>, f64) {
    let dim = map.dim();
    let mut z = vec![0.0; dim];
    let mut residual = f64::INFINITY;
    let result = (|| {
        exact_start(map, &mut z)?;
        if options.exact_shooting == ExactShooting::NewtonKrylov {
            // One plain march first: a state on a trajectory of the exact model.
            map.apply(&z.clone(), &mut z, true)?;
            return newton_krylov(map, &mut z, options, &mut residual);
        }
        let mut best = anderson(map, &mut z, options, &mut residual)?;
        if residual <= options.tolerance {
            return Ok(());
        }
        std::mem::swap(&mut z, &mut best);
        newton_krylov(map, &mut z, options, &mut residual)
    })();
    (result.map(|()| z), residual)
}

/// The start of the exact level's shooting into `z`: the exact quasi-static deflection at
/// the period's start, moving along with the motion (a linear level's periodic state carries
/// no foreshortening, the axial shortening of a bent beam: started from it, the exact model
/// rings axially and its first Newton steps may fail).
fn exact_start(map: &mut PeriodMap<'_>, z: &mut [f64]) -> Result<(), SteadyStateError> {
    let n = map.n;
    let steps = map.motions.len();
    map.model.set_level(ModelLevel::Exact);
    z.iter_mut().for_each(|x| *x = 0.0);
    let mut ahead = vec![0.0; n];
    let mut behind = vec![0.0; n];
    for (k, out) in [(1 % steps, &mut ahead), (steps - 1, &mut behind)] {
        configure_step(map.model, map.motions, map.point_loads, k)?;
        map.model.static_response(out)?;
    }
    configure_step(map.model, map.motions, map.point_loads, 0)?;
    map.model.static_response(&mut z[..n])?;
    // The velocity with which the quasi-static deflection moves along with the motion.
    let span = if steps > 1 {
        2.0 * map.h
    } else {
        f64::INFINITY
    };
    for ((v, a), b) in z[n..2 * n].iter_mut().zip(&ahead).zip(&behind) {
        *v = (a - b) / span;
    }
    Ok(())
}

/// Most secant pairs Anderson's method keeps.
const ANDERSON_MEMORY: usize = 12;

/// Marches of Anderson's method before the shooting turns to Newton-Krylov.
pub const ANDERSON_MARCHES: usize = 40;

/// Anderson's method (Walker & Ni 2011, mixing 1) on the fixed point z = P(z) of the exact
/// period map, from `z`: each iterate is one march, z_k+1 = P(z_k) - dG gamma with gamma
/// minimizing ||f_k - dF gamma|| (energy norm; f = P(z) - z, dF and dG the differences of
/// the last [`ANDERSON_MEMORY`] residuals and images). On an affine map this is GMRES on
/// (I - Phi) z = g with the marches of the residuals as its products: the secant pairs are
/// the Jacobian's action on the steps taken, at no march of their own. Leaves in `z` the
/// last iterate and returns the one with the smallest residual (`residual`).
fn anderson(
    map: &mut PeriodMap<'_>,
    z: &mut [f64],
    options: PeriodicOptions,
    residual: &mut f64,
) -> Result<Vec<f64>, SteadyStateError> {
    let dim = map.dim();
    let mut scratch = vec![0.0; dim];
    let mut g = vec![0.0; dim];
    let mut f = vec![0.0; dim];
    let mut previous: Option<(Vec<f64>, Vec<f64>)> = None;
    // Secant pairs (dF, dG), oldest first.
    let mut pairs: std::collections::VecDeque<(Vec<f64>, Vec<f64>)> = Default::default();
    let mut best = z.to_vec();
    let budget = options.max_marches.min(map.marches + ANDERSON_MARCHES);
    loop {
        map.model.set_level(ModelLevel::Exact);
        if let Err(e) = map.apply(z, &mut g, true) {
            // A mixed state the exact model cannot march from (axial strains it rings with):
            // the last image instead, a state on a trajectory, with the memory cleared.
            match previous.take() {
                Some((_, last_g)) if map.marches < budget => {
                    z.copy_from_slice(&last_g);
                    pairs.clear();
                    continue;
                }
                _ => return Err(e.into()),
            }
        }
        for i in 0..dim {
            f[i] = g[i] - z[i];
        }
        let scale = map.norm(&g, &mut scratch);
        let r = if scale > 0.0 {
            map.norm(&f, &mut scratch) / scale
        } else {
            0.0
        };
        if !r.is_finite() {
            break;
        }
        if r < *residual {
            *residual = r;
            best.copy_from_slice(z);
        }
        if r <= options.tolerance || map.marches >= budget {
            break;
        }
        if let Some((last_f, last_g)) = previous.take() {
            let df: Vec<f64> = f.iter().zip(&last_f).map(|(a, b)| a - b).collect();
            let dg: Vec<f64> = g.iter().zip(&last_g).map(|(a, b)| a - b).collect();
            if pairs.len() == ANDERSON_MEMORY {
                pairs.pop_front();
            }
            pairs.push_back((df, dg));
        }
        let gamma = secant_coefficients(map, &pairs, &f);
        previous = Some((f.clone(), g.clone()));
        z.copy_from_slice(&g);
        for (c, (_, dg)) in gamma.iter().zip(&pairs) {
            for (zi, d) in z.iter_mut().zip(dg) {
                *zi -= c * d;
            }
        }
    }
    Ok(best)
}

/// Relative size (against its own norm) below which a secant column's component new to
/// the others is dropped from Anderson's least-squares problem (its coefficient 0).
const SECANT_INDEPENDENCE: f64 = 1e-8;

/// The coefficients gamma minimizing ||f - sum gamma_j dF_j|| (energy norm), by modified
/// Gram-Schmidt (twice) on the columns, newest first; a column nearly dependent on the
/// newer ones gets a zero coefficient.
fn secant_coefficients(
    map: &PeriodMap<'_>,
    pairs: &std::collections::VecDeque<(Vec<f64>, Vec<f64>)>,
    f: &[f64],
) -> Vec<f64> {
    let m = pairs.len();
    let dim = f.len();
    let mut gamma = vec![0.0; m];
    // Q (W-orthonormal) with W Q, R (column j of R in r[j]) over the kept columns.
    let mut q: Vec<Vec<f64>> = Vec::new();
    let mut wq: Vec<Vec<f64>> = Vec::new();
    let mut kept: Vec<usize> = Vec::new();
    let mut r: Vec<Vec<f64>> = Vec::new();
    let mut scratch = vec![0.0; dim];
    for j in (0..m).rev() {
        let mut w = pairs[j].0.clone();
        let size = map.norm(&w, &mut scratch);
        if size.is_nan() || size <= 0.0 {
            continue;
        }
        let mut column = vec![0.0; q.len() + 1];
        orthogonalize(&mut w, &q, &wq, &mut column);
        let rest = map.norm(&w, &mut scratch);
        if rest <= SECANT_INDEPENDENCE * size {
            continue;
        }
        column[q.len()] = rest;
        w.iter_mut().for_each(|x| *x /= rest);
        let mut weighted = vec![0.0; dim];
        map.weight(&w, &mut weighted);
        q.push(w);
        wq.push(weighted);
        kept.push(j);
        r.push(column);
    }
    // R y = Q^T W f, back substitution (R upper triangular, column k in r[k]).
    let k = q.len();
    let mut y: Vec<f64> = wq.iter().map(|wqi| dot(f, wqi)).collect();
    for i in (0..k).rev() {
        y[i] /= r[i][i];
        for row in 0..i {
            let d = r[i][row] * y[i];
            y[row] -= d;
        }
    }
    for (i, &j) in kept.iter().enumerate() {
        gamma[j] = y[i];
    }
    gamma
}

/// Newton-Krylov shooting on the exact period map from `z`:
/// z <- z + (I - P'(z))^-1 (P(z) - z), each correction solved by GMRES (to
/// [`EXACT_INNER_TOLERANCE`]) with the products P'(z) w by directional differences, one march
/// of the exact model each; a corrected state the exact model cannot march from is replaced
/// by the last march's end (one plain march). Sets `residual` to ||P(z) - z|| / ||P(z)||
/// (energy norm) of the last iterate.
fn newton_krylov(
    map: &mut PeriodMap<'_>,
    z: &mut [f64],
    options: PeriodicOptions,
    residual: &mut f64,
) -> Result<(), SteadyStateError> {
    let dim = map.dim();
    let mut scratch = vec![0.0; dim];
    let mut pz = vec![0.0; dim];
    let mut r = vec![0.0; dim];
    // The inner solves share the marches' budget (all marches, exact and linearized).
    let inner = PeriodicOptions {
        tolerance: EXACT_INNER_TOLERANCE,
        ..options
    };
    // The end of the last march, a state on a trajectory of the exact model.
    let mut reached: Option<Vec<f64>> = None;
    for _ in 0..EXACT_SHOOTING_ITERATIONS {
        map.model.set_level(ModelLevel::Exact);
        if let Err(e) = map.apply(z, &mut pz, true) {
            // A corrected state the exact model cannot march from (the linear correction
            // put in axial strains the exact model rings with): one plain march instead,
            // from the last march's end.
            match reached.take() {
                Some(end) => {
                    z.copy_from_slice(&end);
                    continue;
                }
                None => return Err(e.into()),
            }
        }
        reached = Some(pz.clone());
        for i in 0..dim {
            r[i] = pz[i] - z[i];
        }
        let scale = map.norm(&pz, &mut scratch);
        *residual = if scale > 0.0 {
            map.norm(&r, &mut scratch) / scale
        } else {
            0.0
        };
        if !residual.is_finite() || map.marches >= options.max_marches {
            break;
        }
        if *residual <= options.tolerance {
            return Ok(());
        }
        // Newton: (I - P'(z)) delta = P(z) - z, P' by directional differences.
        map.linearization = Some((z.to_vec(), pz.clone()));
        let mut delta = vec![0.0; dim];
        let solved = gmres(map, &r, &mut delta, inner);
        map.linearization = None;
        solved?;
        for (zi, d) in z.iter_mut().zip(&delta) {
            *zi += d;
        }
    }
    Err(SteadyStateError::NotConverged {
        residual: *residual,
        marches: map.marches,
    })
}

/// Restarted GMRES on (I - Phi) z = g in the energy norm; returns the relative residual
/// reached.
fn gmres(
    map: &mut PeriodMap<'_>,
    g: &[f64],
    z: &mut [f64],
    options: PeriodicOptions,
) -> Result<f64, FemError> {
    let dim = g.len();
    let restart = dim.min(80);
    let mut scratch = vec![0.0; dim];
    let g_norm = map.norm(g, &mut scratch);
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
        let beta = map.norm(&r, &mut scratch);
        if beta / g_norm <= options.tolerance || map.marches >= options.max_marches {
            return Ok(beta / g_norm);
        }
        let first: Vec<f64> = r.iter().map(|v| v / beta).collect();
        let mut first_weighted = vec![0.0; dim];
        map.weight(&first, &mut first_weighted);
        let mut basis: Vec<Vec<f64>> = vec![first];
        let mut weighted: Vec<Vec<f64>> = vec![first_weighted];
        let mut h = vec![vec![0.0; restart]; restart + 1];
        let (mut cs, mut sn) = (vec![0.0; restart], vec![0.0; restart]);
        let mut e = vec![0.0; restart + 1];
        e[0] = beta;
        let mut column = vec![0.0; restart + 1];
        let mut k = 0;
        while k < restart && map.marches < options.max_marches {
            map.apply(&basis[k], &mut w, false)?;
            // w = (I - Phi) v_k
            for i in 0..dim {
                w[i] = basis[k][i] - w[i];
            }
            let image_norm = map.norm(&w, &mut scratch);
            column.iter_mut().for_each(|c| *c = 0.0);
            orthogonalize(&mut w, &basis, &weighted, &mut column);
            let next_norm = map.norm(&w, &mut scratch);
            for (j, c) in column.iter().enumerate().take(k + 1) {
                h[j][k] = *c;
            }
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
            if e[k].abs() / g_norm <= 0.1 * options.tolerance || next_norm <= 1e-14 * image_norm {
                break;
            }
            let next: Vec<f64> = w.iter().map(|v| v / next_norm).collect();
            let mut next_weighted = vec![0.0; dim];
            map.weight(&next, &mut next_weighted);
            basis.push(next);
            weighted.push(next_weighted);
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

/// The Ritz residual (relative, as [`FLOQUET_TOLERANCE`]) below which a stability decision
/// ([`FloquetRequest::decision`]) accepts estimates that lie clearly inside the unit circle,
/// within [`CLEARLY_STABLE`] of it.
pub const STABILITY_TOLERANCE: f64 = 1e-3;

/// Largest multiplier modulus that a stability decision takes as clearly stable at
/// [`STABILITY_TOLERANCE`]: a margin of 0.05 to the unit circle, 50 times the residual.
pub const CLEARLY_STABLE: f64 = 0.95;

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
    floquet_estimate(
        model,
        integrator,
        motions,
        &[],
        h,
        FloquetRequest {
            count,
            decision: false,
        },
        None,
    )
}

/// What a Floquet estimate is asked for ([`floquet_estimate`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FloquetRequest {
    /// How many of the largest-modulus multipliers.
    pub count: usize,
    /// For a stability decision: estimates whose residuals are below
    /// [`STABILITY_TOLERANCE`] and which all lie within [`CLEARLY_STABLE`] are accepted (an
    /// error of the order of the residual cannot bring them to the unit circle); the others
    /// converge to [`FLOQUET_TOLERANCE`] as without it. At the FMU's defaults (the benchmark
    /// at 600 rpm, 216 dofs, |mu| 0.88) 45 Arnoldi vectors instead of 64.
    pub decision: bool,
}

/// [`floquet_multipliers`] with the point loads of every step (they change the monodromy only
/// through the geometric stiffness), as `request` asks, each march told to `observer`; at the
/// model's level (the exact level's multipliers are the stiffened level's).
pub fn floquet_estimate(
    model: &mut ElasticLinkage,
    integrator: &mut Integrator,
    motions: &[Vec<LinkMotion>],
    point_loads: &PeriodPointLoads,
    h: f64,
    request: FloquetRequest,
    observer: Option<MarchObserver<'_>>,
) -> Result<Vec<Complex<f64>>, FemError> {
    if motions.is_empty() {
        return Err(FemError::Eigen("no motions given for the period".into()));
    }
    let exact = model.options().exact();
    if exact {
        // The exact level's multipliers about the rigid configuration are the stiffened
        // level's (its linearization there).
        model.set_level(ModelLevel::Stiffened);
    }
    let result = floquet_of_level(
        model,
        integrator,
        motions,
        point_loads,
        h,
        request,
        observer,
    );
    if exact {
        model.set_level(ModelLevel::Exact);
    }
    result
}

fn floquet_of_level(
    model: &mut ElasticLinkage,
    integrator: &mut Integrator,
    motions: &[Vec<LinkMotion>],
    point_loads: &PeriodPointLoads,
    h: f64,
    FloquetRequest { count, decision }: FloquetRequest,
    observer: Option<MarchObserver<'_>>,
) -> Result<Vec<Complex<f64>>, FemError> {
    // With stiffness-proportional damping the step's objective co-rotation term is corrected a
    // fixed number of times, so its end acceleration satisfies the equation of motion only to
    // that residual, which is largest on the stiff dofs: a map that restarts every period from
    // the consistent acceleration is not the march's (on the slider-crank at 8 and 12
    // elements per link its largest multipliers were 1.0003 and 1.0077, 47 and 109 with one
    // correction less, where a march of 240 revolutions from a random state decayed by 0.9966
    // per revolution at 8). The full state (x, v, a) is the march's own.
    let full_state = model.damping().beta != 0.0;
    let mut map = period_map(
        model,
        integrator,
        motions,
        point_loads,
        h,
        full_state,
        observer,
    )?;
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
    let mut scratch = vec![0.0; dim];
    let s = map.norm(&v, &mut scratch);
    v.iter_mut().for_each(|x| *x /= s);
    map.weight(&v, &mut scratch);
    let mut basis = vec![v];
    let mut weighted = vec![scratch.clone()];
    // Column k of the Hessenberg matrix holds rows 0..=k + 1.
    let mut columns: Vec<Vec<f64>> = Vec::new();
    let mut w = vec![0.0; dim];
    let mut next_check = (wanted + 20).min(limit);
    loop {
        let k = columns.len();
        map.apply(&basis[k], &mut w, false)?;
        let image_norm = map.norm(&w, &mut scratch);
        let mut column = vec![0.0; k + 2];
        orthogonalize(&mut w, &basis, &weighted, &mut column);
        let next_norm = map.norm(&w, &mut scratch);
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
            let residuals: Vec<f64> = values[..wanted.min(values.len())]
                .iter()
                .map(|&mu| next_norm * ritz_vector_last(&square, mu))
                .collect();
            let scale = largest.max(f64::MIN_POSITIVE);
            let below = |tolerance: f64| {
                values.len() >= wanted && residuals.iter().all(|&r| r <= tolerance * scale)
            };
            let converged = below(FLOQUET_TOLERANCE)
                || (decision && largest <= CLEARLY_STABLE && below(STABILITY_TOLERANCE));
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
        let next: Vec<f64> = w.iter().map(|x| x / next_norm).collect();
        map.weight(&next, &mut scratch);
        basis.push(next);
        weighted.push(scratch.clone());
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
