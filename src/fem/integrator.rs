//! Time integration of M a + C v + K(t) x = F(t) on the free dofs.
//!
//! Generalized-alpha (Chung & Hulbert 1993) for a linear time-varying system:
//!
//! ```text
//! M [(1-am) a1 + am a0] + (1-af) [C1 v1 + K1 x1] + af [C0 v0 + K0 x0] = (1-af) F1 + af F0
//! x1 = x0 + h v0 + h^2 [(1/2 - b) a0 + b a1],   v1 = v0 + h [(1-g) a0 + g a1]
//! ```
//!
//! with am = (2 rho - 1)/(rho + 1), af = rho/(rho + 1), g = 1/2 - am + af,
//! b = (1 - am + af)^2 / 4 for the spectral radius at infinity `rho` in [0, 1]. Newmark's
//! average acceleration (b = 1/4, g = 1/2) is the case am = af = 0: unconditionally stable,
//! second order, no numerical damping. C = alpha M + beta K(t) (Rayleigh).
//!
//! The state carries `balance` = F - C v - K x of its own instant so that the af-weighted
//! term needs no matrices of the previous step. A step refactors the effective matrix
//! (K changes with the configuration) on the fixed skyline pattern: no allocation.

use super::assembly::{ElasticLinkage, FemError};
use super::skyline::SkylineMatrix;

/// Bounds of the number of solves per step with the objective-damping co-rotation term on
/// the right-hand side (the first from a Taylor predictor of x1, the others corrections).
const MIN_CORRECTION_SOLVES: usize = 2;
const MAX_CORRECTION_SOLVES: usize = 6;
/// Estimated relative error of x1 at which the corrections stop. What counts is the measured
/// error of x1 against a dense solve of the unsplit step (tests/engine.rs): 8.2e-12 at 1080
/// steps per revolution (three solves), 1.2e-10 at 180 (four), far below Newmark's own
/// truncation error (relative (omega h)^2 / 12 with omega the response's frequency, 3e-6
/// for the crank's first harmonic at 1080 steps).
const CORRECTION_TOLERANCE: f64 = 1e-9;

/// Steps shorter than this \[s\] are taken by [`Integrator::tiny_step`] instead of Newmark's
/// (or generalized-alpha's) update, whose acceleration divides the displacement's round-off
/// by h^2: at 1e-7 s that is about 1e-16 x 4e14 = 0.04 of the displacement per s^2, and it
/// grows a hundredfold per decade below.
pub const TINY_STEP: f64 = 1e-7;

/// Newton iterations of a step of the exact level before it fails.
const EXACT_STEP_ITERATIONS: usize = 30;
/// Relative size of the error of an exact step's iterate (against the largest displacement)
/// at which it is converged: the last Newton correction, or, once the iteration contracts
/// steadily, the error that remains after it (see [`EXACT_STEADY_CONTRACTION`]).
pub(crate) const EXACT_STEP_TOLERANCE: f64 = 1e-10;
/// Contraction (last correction over the one before) below which an exact step's Newton
/// iteration counts as converging steadily: the iterate's remaining error is then estimated
/// by the next correction, theta / (1 - theta) times the last (theta the contraction). The
/// iteration with the predictor's tangent contracts linearly by about 1e-3 per iteration at
/// 1080 steps per revolution (the objective damping's co-rotation term and the predictor's
/// distance from the solution are not in the tangent), which this estimate saves the last
/// iteration of.
const EXACT_STEADY_CONTRACTION: f64 = 0.1;
/// Displacement [in lengths of the longest beam] below which an exact Newton correction is
/// round-off (it stalls at about machine precision times the element lengths).
pub(crate) const ROUND_OFF_LENGTHS: f64 = 1e-4;
/// Contraction of the Newton correction of an exact step below which the tangent of the
/// predictor is kept; a slower one refreshes it at every further iterate.
const EXACT_REFRESH_CONTRACTION: f64 = 0.25;

/// Number of solves of a step: each contracts the error by about
/// rho = (1-af) beta max|omega| / stiffness coefficient (G against the stiff part of the
/// effective matrix) from the predictor's error, taken as max|omega| h relative. On the
/// smooth response the Taylor predictor is off by far less, (max|omega| h)^3; but Newmark's
/// average acceleration keeps an acceleration that alternates from step to step on the stiff,
/// heavily damped dofs, which the predictor's h^2/2 a0 carries: there it is off by the order of
/// their own displacement, and a residual left there made the march unstable in a stiff mode
/// (the slider-crank at 8 elements per link and 1080 steps per revolution with the former
/// estimate (max|omega| h)^2, two solves: a disturbance grew by 2.3 % per revolution, seen
/// only after 80 revolutions; with three 0.9966 per revolution, as with six). The count
/// depends on the step, the damping and the configuration but not on the state, so the step
/// map stays exactly linear (affine) in the state.
fn correction_solves(rho: f64, omega_h: f64) -> usize {
    let mut error = omega_h;
    for k in 1..=MAX_CORRECTION_SOLVES {
        error *= rho;
        if k >= MIN_CORRECTION_SOLVES && error <= CORRECTION_TOLERANCE {
            return k;
        }
    }
    MAX_CORRECTION_SOLVES
}

/// The coefficients [c0, c1, c2, c3, c4, c5] of the Newmark relations of a step of `h` \[s\]
/// with parameters beta and gamma, solved for the end values:
/// a1 = c0 (x1 - x0) - c2 v0 - c3 a0 and v1 = c1 (x1 - x0) - c4 v0 - c5 a0.
pub(crate) fn newmark_coefficients(beta: f64, gamma: f64, h: f64) -> [f64; 6] {
    [
        1.0 / (beta * h * h),
        gamma / (beta * h),
        1.0 / (beta * h),
        1.0 / (2.0 * beta) - 1.0,
        gamma / beta - 1.0,
        h * (gamma / (2.0 * beta) - 1.0),
    ]
}

/// Which integrator.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum IntegratorKind {
    /// Newmark average acceleration (beta = 1/4, gamma = 1/2).
    #[default]
    Newmark,
    /// Generalized-alpha with the given spectral radius at infinite frequency, in [0, 1].
    GeneralizedAlpha { spectral_radius: f64 },
    /// Generalized-alpha with the given spectral radius where the drive's model needs
    /// numerical damping, Newmark's average acceleration elsewhere: the torque drive's crank
    /// without a rotor takes generalized-alpha (module docs of `src/sim/torque.rs`), every
    /// other model Newmark (as [`Integrator`] does).
    Automatic { spectral_radius: f64 },
}

/// Elastic state on the free dofs at one instant.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ElasticState {
    /// Elastic displacements delta [m, rad].
    pub displacement: Vec<f64>,
    /// d(delta)/dt [m/s, rad/s].
    pub velocity: Vec<f64>,
    /// d2(delta)/dt2 [m/s^2, rad/s^2].
    pub acceleration: Vec<f64>,
    /// F - C v - K x at this instant [N, N m] (used by generalized-alpha).
    pub balance: Vec<f64>,
}

impl ElasticState {
    /// All zeros for `n` dofs.
    pub fn zeros(n: usize) -> Self {
        ElasticState {
            displacement: vec![0.0; n],
            velocity: vec![0.0; n],
            acceleration: vec![0.0; n],
            balance: vec![0.0; n],
        }
    }

    /// Number of dofs.
    pub fn len(&self) -> usize {
        self.displacement.len()
    }

    /// Whether the state has no dofs.
    pub fn is_empty(&self) -> bool {
        self.displacement.is_empty()
    }

    /// The four vectors one after the other (length 4 n).
    pub fn to_vector(&self, out: &mut [f64]) {
        let n = self.len();
        out[..n].copy_from_slice(&self.displacement);
        out[n..2 * n].copy_from_slice(&self.velocity);
        out[2 * n..3 * n].copy_from_slice(&self.acceleration);
        out[3 * n..4 * n].copy_from_slice(&self.balance);
    }

    /// Inverse of [`ElasticState::to_vector`].
    pub fn from_vector(&mut self, v: &[f64]) {
        let n = self.len();
        self.displacement.copy_from_slice(&v[..n]);
        self.velocity.copy_from_slice(&v[n..2 * n]);
        self.acceleration.copy_from_slice(&v[2 * n..3 * n]);
        self.balance.copy_from_slice(&v[3 * n..4 * n]);
    }
}

/// The integrator with its workspace.
#[derive(Debug, Clone)]
pub struct Integrator {
    kind: IntegratorKind,
    alpha_m: f64,
    alpha_f: f64,
    beta: f64,
    gamma: f64,
    matrix: SkylineMatrix,
    rhs: Vec<f64>,
    work: Vec<f64>,
    work2: Vec<f64>,
    previous: Vec<f64>,
    /// Forces on all dofs (the exact level's internal forces).
    forces: Vec<f64>,
}

impl IntegratorKind {
    /// The scheme's weights and Newmark parameters [am, af, beta, gamma] (module doc):
    /// [0, 0, 1/4, 1/2] for Newmark's average acceleration (and [`IntegratorKind::Automatic`]).
    pub fn parameters(self) -> [f64; 4] {
        let (alpha_m, alpha_f) = match self {
            IntegratorKind::Newmark | IntegratorKind::Automatic { .. } => (0.0, 0.0),
            IntegratorKind::GeneralizedAlpha { spectral_radius } => {
                let rho = spectral_radius.clamp(0.0, 1.0);
                ((2.0 * rho - 1.0) / (rho + 1.0), rho / (rho + 1.0))
            }
        };
        let gamma = 0.5 - alpha_m + alpha_f;
        let beta = 0.25 * (1.0 - alpha_m + alpha_f).powi(2);
        [alpha_m, alpha_f, beta, gamma]
    }

    /// Whether the scheme damps the highest frequencies (generalized-alpha with a spectral
    /// radius at infinity below 1; Newmark's average acceleration does not, nor
    /// [`IntegratorKind::Automatic`] before a drive has chosen).
    pub fn damps_infinite_frequency(self) -> bool {
        matches!(self, IntegratorKind::GeneralizedAlpha { spectral_radius } if spectral_radius < 1.0)
    }
}

impl Integrator {
    /// Workspace for `model`.
    pub fn new(model: &ElasticLinkage, kind: IntegratorKind) -> Self {
        let [alpha_m, alpha_f, beta, gamma] = kind.parameters();
        let n = model.free_dofs();
        Integrator {
            kind,
            alpha_m,
            alpha_f,
            beta,
            gamma,
            matrix: model.mass().clone(),
            rhs: vec![0.0; n],
            work: vec![0.0; n],
            work2: vec![0.0; n],
            previous: vec![0.0; n],
            forces: vec![0.0; model.total_dofs()],
        }
    }

    /// The integrator kind.
    pub fn kind(&self) -> IntegratorKind {
        self.kind
    }

    /// Whether a step reads [`ElasticState::balance`] (generalized-alpha); Newmark's state is
    /// (x, v, a) alone.
    pub fn uses_balance(&self) -> bool {
        self.alpha_f != 0.0
    }

    /// Whether the scheme damps the highest frequencies (generalized-alpha with a spectral
    /// radius at infinity below 1; Newmark's average acceleration does not).
    pub fn damps_infinite_frequency(&self) -> bool {
        self.kind.damps_infinite_frequency()
    }

    /// Modulus of the scheme's spurious root over `steps` steps: rho^steps for
    /// generalized-alpha with the spectral radius at infinity rho, 0 for Newmark (no spurious
    /// root: its acceleration is consistent).
    pub fn spurious_decay(&self, steps: usize) -> f64 {
        match self.kind {
            IntegratorKind::GeneralizedAlpha { spectral_radius } => spectral_radius
                .clamp(0.0, 1.0)
                .powi(i32::try_from(steps).unwrap_or(i32::MAX)),
            _ => 0.0,
        }
    }

    /// Whether the acceleration after a step satisfies the equation of motion at the step's
    /// end (Newmark: am = af = 0), so that (x, v) alone determine the state.
    pub fn acceleration_is_consistent(&self) -> bool {
        self.alpha_m == 0.0 && self.alpha_f == 0.0
    }

    /// Makes `state.acceleration` and `state.balance` consistent with the equation of
    /// motion at the model's current configuration under `load` (free dofs), keeping the
    /// displacement and velocity.
    pub fn initialize(
        &mut self,
        model: &ElasticLinkage,
        load: &[f64],
        state: &mut ElasticState,
    ) -> Result<(), FemError> {
        self.balance(model, load, &state.displacement, &state.velocity);
        state.balance.copy_from_slice(&self.rhs);
        self.matrix
            .values_mut()
            .copy_from_slice(model.mass().values());
        self.matrix.factor()?;
        state.acceleration.copy_from_slice(&self.rhs);
        self.matrix.solve_in_place(&mut state.acceleration);
        Ok(())
    }

    /// Sets `state.balance` = F - C v - K x from the state's displacement and velocity at the
    /// model's current configuration under `load` (free dofs).
    pub fn update_balance(
        &mut self,
        model: &ElasticLinkage,
        load: &[f64],
        state: &mut ElasticState,
    ) {
        self.balance(model, load, &state.displacement, &state.velocity);
        state.balance.copy_from_slice(&self.rhs);
    }

    /// rhs = F - C v - K x = F - alpha M v - K (x + beta v) (the exact level:
    /// F - alpha M v - f(x) - f_d(x, v)).
    fn balance(&mut self, model: &ElasticLinkage, load: &[f64], x: &[f64], v: &[f64]) {
        let d = model.damping();
        if model.options().exact() {
            model.exact_forces(x, Some(v), &mut self.forces);
            model.mass_times(v, &mut self.work);
            for (((r, f), k), m) in self
                .rhs
                .iter_mut()
                .zip(load)
                .zip(&self.forces)
                .zip(&self.work)
            {
                *r = f - k - d.alpha * m;
            }
            return;
        }
        for ((w, xi), vi) in self.work.iter_mut().zip(x).zip(v) {
            *w = xi + d.beta * vi;
        }
        model.stiffness_times(&self.work, &mut self.work2);
        model.mass_times(v, &mut self.work);
        for (((r, f), k), m) in self
            .rhs
            .iter_mut()
            .zip(load)
            .zip(&self.work2)
            .zip(&self.work)
        {
            *r = f - k - d.alpha * m;
        }
        if d.beta != 0.0 {
            // Objective damping: beta K (v - Omega x) = beta K v - beta G x.
            model.corotation_times(x, &mut self.work);
            for (r, g) in self.rhs.iter_mut().zip(&self.work) {
                *r += d.beta * g;
            }
        }
    }

    /// Advances `state` by `h` \[s\] to the model's current configuration (already set to the
    /// end of the step) under `load` (free dofs, at the end of the step).
    pub fn step(
        &mut self,
        model: &ElasticLinkage,
        load: &[f64],
        h: f64,
        state: &mut ElasticState,
    ) -> Result<(), FemError> {
        if h < TINY_STEP {
            return self.tiny_step(model, load, h, state);
        }
        if model.options().exact() {
            return self.exact_step(model, load, h, state);
        }
        let (am, af, b, g) = (self.alpha_m, self.alpha_f, self.beta, self.gamma);
        let d = model.damping();
        let [c0, c1, c2, c3, c4, c5] = newmark_coefficients(b, g, h);
        // Effective matrix: (1-am) c0 M + (1-af) [c1 (alpha M + beta K) + K].
        let mass_coefficient = (1.0 - am) * c0 + (1.0 - af) * c1 * d.alpha;
        let stiffness_coefficient = (1.0 - af) * (1.0 + c1 * d.beta);
        model.assemble(mass_coefficient, stiffness_coefficient, &mut self.matrix);
        self.matrix.factor()?;
        let (x, v, a) = (&state.displacement, &state.velocity, &state.acceleration);
        // Mass part: M [(1-am)(c0 x + c2 v + c3 a) - am a + (1-af) alpha (c1 x + c4 v + c5 a)].
        for i in 0..x.len() {
            let damped = c1 * x[i] + c4 * v[i] + c5 * a[i];
            self.work[i] = (1.0 - am) * (c0 * x[i] + c2 * v[i] + c3 * a[i]) - am * a[i]
                + (1.0 - af) * d.alpha * damped;
            self.work2[i] = damped;
        }
        model.mass_times(&self.work, &mut self.rhs);
        // Stiffness part: (1-af) K [beta (c1 x + c4 v + c5 a)].
        for w in self.work2.iter_mut() {
            *w *= d.beta;
        }
        if d.beta == 0.0 {
            model.stiffness_times(&self.work2, &mut self.work);
        } else {
            // The co-rotation part of the objective damping, (1-af) beta G x1, is not
            // symmetric: it goes to the right-hand side, first at the predictor
            // p = x0 + h v0 + h^2/2 a0 (linear in the state) in the same element pass as the
            // stiffness part, then corrected a fixed number of times.
            for (((p, x), v), a) in self
                .previous
                .iter_mut()
                .zip(&state.displacement)
                .zip(&state.velocity)
                .zip(&state.acceleration)
            {
                *p = x + h * v + 0.5 * h * h * a;
            }
            model.stiffness_corotation_times(&self.work2, d.beta, &self.previous, &mut self.work);
        }
        for (((r, k), f), b) in self
            .rhs
            .iter_mut()
            .zip(&self.work)
            .zip(load)
            .zip(&state.balance)
        {
            *r += (1.0 - af) * (k + f) + af * b;
        }
        self.matrix.solve_in_place(&mut self.rhs);
        if d.beta != 0.0 {
            // Corrections x += A^-1 (1-af) beta G (x - p), p the last iterate.
            let scale = (1.0 - af) * d.beta;
            let omega = model
                .body_motions()
                .iter()
                .fold(0.0f64, |m, l| m.max(l.angular_velocity.abs()));
            let solves = correction_solves(scale * omega / stiffness_coefficient, omega * h);
            for _ in 1..solves {
                for (p, r) in self.previous.iter_mut().zip(&self.rhs) {
                    *p = r - *p;
                }
                model.corotation_times(&self.previous, &mut self.work);
                for w in self.work.iter_mut() {
                    *w *= scale;
                }
                self.matrix.solve_in_place(&mut self.work);
                for ((p, r), w) in self
                    .previous
                    .iter_mut()
                    .zip(self.rhs.iter_mut())
                    .zip(&self.work)
                {
                    *p = *r;
                    *r += w;
                }
            }
        }
        // rhs holds x1.
        self.finish_step(model, load, [c0, c1, c2, c3, c4, c5], state);
        Ok(())
    }

    /// A step shorter than [`TINY_STEP`]: semi-implicit Euler on the balance at the step's
    /// end configuration linearized about the start, v1 = v0 + h a, x1 = x0 + h v1 with
    ///
    /// ```text
    /// [(1 + h alpha) M + (h beta + h^2) K] a = B(x0, v0) - h K v0,  B = F - C v - K x,
    /// ```
    ///
    /// then the acceleration from the equation of motion at (x1, v1) ([`Integrator::initialize`];
    /// the exact level's forces in B and there, its linear K in the matrix, which only keeps
    /// the stiff modes stable). Newmark's relations divide the displacement's round-off by
    /// h^2 (a1 = 4 (x1 - x0) / h^2 - ...): a step of 1e-12 s left the rocker stress at 13
    /// times its size. Here every term is of the size of the forces; the step is first
    /// order, its error of the order of h^2 times the accelerations' rate, far below the
    /// round-off Newmark's update would leave at these steps.
    pub(crate) fn tiny_step(
        &mut self,
        model: &ElasticLinkage,
        load: &[f64],
        h: f64,
        state: &mut ElasticState,
    ) -> Result<(), FemError> {
        let d = model.damping();
        self.balance(model, load, &state.displacement, &state.velocity);
        model.stiffness_times(&state.velocity, &mut self.work);
        for (r, w) in self.rhs.iter_mut().zip(&self.work) {
            *r -= h * w;
        }
        model.assemble(1.0 + h * d.alpha, h * d.beta + h * h, &mut self.matrix);
        self.matrix.factor()?;
        self.matrix.solve_in_place(&mut self.rhs);
        for ((x, v), a) in state
            .displacement
            .iter_mut()
            .zip(state.velocity.iter_mut())
            .zip(&self.rhs)
        {
            *v += h * a;
            *x += h * *v;
        }
        self.initialize(model, load, state)
    }

    /// Completes a step whose end displacement x1 is in `rhs`: the Newmark relations for v1
    /// and a1 with the step's `coefficients`, and (generalized-alpha) the end's balance.
    fn finish_step(
        &mut self,
        model: &ElasticLinkage,
        load: &[f64],
        [c0, c1, c2, c3, c4, c5]: [f64; 6],
        state: &mut ElasticState,
    ) {
        let state_x = &mut state.displacement;
        let state_v = &mut state.velocity;
        let state_a = &mut state.acceleration;
        for i in 0..state_x.len() {
            let dx = self.rhs[i] - state_x[i];
            let a1 = c0 * dx - c2 * state_v[i] - c3 * state_a[i];
            let v1 = c1 * dx - c4 * state_v[i] - c5 * state_a[i];
            state_x[i] = self.rhs[i];
            state_v[i] = v1;
            state_a[i] = a1;
        }
        if self.alpha_f != 0.0 {
            self.balance(model, load, &state.displacement, &state.velocity);
            state.balance.copy_from_slice(&self.rhs);
        }
    }

    /// A step of the exact level: Newton's method on the nonlinear balance
    /// M [(1-am) a1 + am a0] + (1-af) [alpha M v1 + f(x1) + f_d(x1, v1) - F1] - af B0 = 0
    /// (B0 the balance of the step's start, a1 and v1 from x1 by the Newmark relations), with
    /// the tangent (1-am) c0 M + (1-af) [c1 alpha M + (1 + c1 beta) K_T] at the predictor
    /// x0 + h v0 (see below) factored once (the damping's tangent taken as beta K_T).
    ///
    /// Without numerical dissipation (Newmark's average acceleration, spectral radius 1 at
    /// infinity) the predictor leaves out the Taylor term h^2/2 a0: such a scheme keeps an
    /// acceleration that alternates from step to step on the stiff, heavily damped dofs (its
    /// amplification of a stiff damped mode tends to -1), which that term would carry into
    /// the predictor (on the four-bar at 8 elements per link, a section rotation's
    /// acceleration of +-1.8e5 rad/s^2 put the predictor 2 % of the largest displacement off,
    /// against 0.03 % without it). Generalized-alpha with a spectral radius below 1 damps
    /// that alternation, and its predictor is x0 + h v0 + h^2/2 a0.
    fn exact_step(
        &mut self,
        model: &ElasticLinkage,
        load: &[f64],
        h: f64,
        state: &mut ElasticState,
    ) -> Result<(), FemError> {
        let (am, af, b, g) = (self.alpha_m, self.alpha_f, self.beta, self.gamma);
        let d = model.damping();
        let [c0, c1, c2, c3, c4, c5] = newmark_coefficients(b, g, h);
        let mass_coefficient = (1.0 - am) * c0 + (1.0 - af) * c1 * d.alpha;
        let stiffness_coefficient = (1.0 - af) * (1.0 + c1 * d.beta);
        let n = state.len();
        // previous: the iterate x1; work2: v1; work: the mass part; rhs: the residual.
        let taylor = if self.damps_infinite_frequency() {
            1.0
        } else {
            0.0
        };
        for i in 0..n {
            self.previous[i] = state.displacement[i]
                + h * state.velocity[i]
                + taylor * 0.5 * h * h * state.acceleration[i];
        }
        self.factor_exact_tangent(model, mass_coefficient, stiffness_coefficient, true)?;
        let scale = state
            .displacement
            .iter()
            .chain(&self.previous)
            .fold(0.0f64, |m, x| m.max(x.abs()));
        let mut correction = f64::INFINITY;
        let mut converged = false;
        let mut refresh = false;
        for _ in 0..EXACT_STEP_ITERATIONS {
            if refresh {
                // Slow contraction: the tangent at the predictor is too far from the iterate's
                // (a state far from the step's solution); Newton's full tangent from here on.
                self.factor_exact_tangent(model, mass_coefficient, stiffness_coefficient, true)?;
            }
            for i in 0..n {
                let (x0, v0, a0) = (
                    state.displacement[i],
                    state.velocity[i],
                    state.acceleration[i],
                );
                let dx = self.previous[i] - x0;
                let a1 = c0 * dx - c2 * v0 - c3 * a0;
                let v1 = c1 * dx - c4 * v0 - c5 * a0;
                self.work2[i] = v1;
                self.work[i] = (1.0 - am) * a1 + am * a0 + (1.0 - af) * d.alpha * v1;
            }
            model.mass_times(&self.work, &mut self.rhs);
            model.exact_forces(&self.previous, Some(&self.work2), &mut self.forces);
            for (((r, f), l), b) in self
                .rhs
                .iter_mut()
                .zip(&self.forces)
                .zip(load)
                .zip(&state.balance)
            {
                *r += (1.0 - af) * (f - l) - af * b;
            }
            self.matrix.solve_in_place(&mut self.rhs);
            let last = correction;
            // max drops a NaN: a non-finite entry makes the correction NaN explicitly.
            correction = if self.rhs.iter().all(|x| x.is_finite()) {
                self.rhs.iter().fold(0.0f64, |m, x| m.max(x.abs()))
            } else {
                f64::NAN
            };
            refresh = refresh || correction > EXACT_REFRESH_CONTRACTION * last;
            for (x, r) in self.previous.iter_mut().zip(&self.rhs) {
                *x -= r;
            }
            if !correction.is_finite() {
                break;
            }
            let size = self
                .previous
                .iter()
                .fold(scale, |m, x| m.max(x.abs()))
                .max(ROUND_OFF_LENGTHS * model.length_scale());
            // (No contraction is known after the first correction: last is infinite.)
            let contraction = correction / last;
            let remaining = if last.is_finite() && contraction <= EXACT_STEADY_CONTRACTION {
                correction * contraction / (1.0 - contraction)
            } else {
                correction
            };
            if remaining <= EXACT_STEP_TOLERANCE * size {
                converged = true;
                break;
            }
        }
        if !converged {
            return Err(FemError::NotConverged {
                what: "step",
                iterations: EXACT_STEP_ITERATIONS,
                correction,
            });
        }
        self.rhs.copy_from_slice(&self.previous);
        self.finish_step(model, load, [c0, c1, c2, c3, c4, c5], state);
        Ok(())
    }

    /// Factors the exact step's iteration matrix mass_coefficient M + stiffness_coefficient K_T
    /// at the iterate `previous`, or, where that tangent is not positive definite (an iterate
    /// far from the solution, with large spurious axial forces), at zero displacement: the
    /// elastic stiffness K(theta), always positive definite on a valid mesh, with which
    /// Newton's method still converges, more slowly.
    fn factor_exact_tangent(
        &mut self,
        model: &ElasticLinkage,
        mass_coefficient: f64,
        stiffness_coefficient: f64,
        at_iterate: bool,
    ) -> Result<(), FemError> {
        if at_iterate {
            model.assemble_exact_tangent(
                mass_coefficient,
                stiffness_coefficient,
                &self.previous,
                &mut self.matrix,
            );
            if self.matrix.factor().is_ok() {
                return Ok(());
            }
        }
        self.work.iter_mut().for_each(|x| *x = 0.0);
        model.assemble_exact_tangent(
            mass_coefficient,
            stiffness_coefficient,
            &self.work,
            &mut self.matrix,
        );
        self.matrix.factor()?;
        Ok(())
    }
}
