//! The torque drive: the crank angle is an unknown, driven by an input torque.
//!
//! # Formulation
//!
//! The rigid nodal accelerations depend on the crank's: d2R0 = a0(theta, omega) + q(theta)
//! theta'', where q = dR0/dtheta is the rigid-body mode of the mechanism (nodal rigid
//! velocities per unit crank speed) and a0 the accelerations at theta'' = 0. The elastic rows
//! of eq. (22) and their projection on q (the crank's equation of motion: q vanishes at the
//! ground pivots and is 1 at the crank rotation, so q^T R = tau) form an augmented system in
//! (delta, theta):
//!
//! ```text
//! M_ff delta'' + (M q)_f theta'' + C delta' + K delta = (P - M a0)_f
//! (M q)_f . delta'' + (q^T M q) theta'' + alpha (M q)_f . delta' + (K q)_f . (delta + beta delta')
//!     + dU/dtheta = tau + q^T (P - M a0)
//! ```
//!
//! q^T M q is the rigid generalized inertia I(theta) (flywheel, motor rotor `drive.inertia`
//! and links included) and q^T M a0 = I'(theta) omega^2 / 2; (K q) vanishes without geometric
//! stiffening (q is a rigid motion of every link). dU/dtheta, the derivative of the strain
//! energy U = 1/2 delta^T K(theta) delta at fixed delta, is the generalized force of the
//! elastic energy on the crank (K turns with the links): with it the crank equation is the
//! Lagrange equation of the model's kinetic and strain energy, and the input work equals the
//! change of kinetic plus strain energy plus the damping work. Both unknowns are integrated
//! with Newmark's average acceleration or generalized-alpha ([`ModelOptions::integrator`];
//! below).
//!
//! # The step: Newton's method on (u, phi)
//!
//! The unknowns of a step are the increments u of the elastic displacement and phi of the
//! crank angle; the configuration-dependent coefficients (K, q, M q, a0, the pulls) are
//! evaluated at the iterate. The Jacobian: the elastic block (c0 + c1 alpha) M +
//! (1 + c1 beta) K (the co-rotation part -beta G, unsymmetric, is left to the iteration); the
//! crank row exactly ((c0 + c1 alpha) (M q)_f + (1 + c1 beta) (K q)_f, the pulls' gradients in
//! x and v); the column of phi by a forward difference of the residual in the crank angle
//! (one more configuration), with its dominant part c0 (M q)_f exact. With a small rotor
//! inertia (`drive.inertia` = 0: only the crank's root section turns with theta) the crank's
//! effective inertia with the elastic dofs free, the Schur complement
//! q^T M q - (M q)_f^T M_ff^-1 (M q)_f, is a small remainder of the mechanism's: a fixed
//! point or secant iteration on theta amplifies every error of the other terms by their
//! ratio. Newton's column is therefore taken along the rigid-body mode (du = dy - q_f dphi):
//! the elastic dofs' rigid share of the root's rotation cancels in the vector
//! J_x,phi - J_xx q_f before any solve, and the block elimination with the skyline factor of
//! the elastic block (two solves per Jacobian, one per further iteration) no longer
//! amplifies the approximations. The Jacobian is kept while the corrections contract by 10
//! per iteration. At convergence the step ends at the last iterate's crank angle, whose
//! configuration is current (the last correction of the angle, below [`ANGLE_TOLERANCE`], is
//! left out of the angle but not of the crank speed and acceleration nor the elastic state):
//! only the crank rates of the configuration are updated, not the kinematics. A step whose
//! iteration does not converge (an iterate turning the crank by
//! more than [`MAX_ANGLE_PER_STEP`], [`MAX_ITERATIONS`] spent) is retried as two half steps,
//! down to 2^-[`MAX_STEP_HALVINGS`] of the step.
//!
//! The iteration starts from the predictor theta0 + h omega0 + h^2/2 theta''0 and, with a rotor
//! on the crank (its effective inertia with the elastic dofs free at least
//! [`SMOOTH_CRANK_SHARE`] of its rigid inertia), x0 + h v0 without the Taylor term h^2/2 a0:
//! average acceleration, not L-stable, keeps an acceleration that alternates from step to step
//! on the stiff, heavily damped dofs, which that term would carry into the predictor (the
//! exact angle drive's step does the same). Without a rotor the crank's own acceleration
//! alternates with the root section's (below), the elastic dofs compensating it, and the
//! predictor keeps both Taylor terms: dropping them, or the elastic one alone, from the states
//! of a sudden release of the torque found the wrong solutions (energy from nowhere) or took
//! three times the iterations. Measured on the benchmark at 12 elements per link (600 rpm, 1080
//! steps per revolution, a torque step of 50 N m) with a 1 kg m^2 rotor, iterations per step
//! 4.0 / 4.0 / 4.5 at the levels linear / stiffened / exact (6.4 / 6.4 / 15.1 with the Taylor
//! term).
//!
//! With no rotor inertia the root section's mode is very stiff (the crank's bending over the
//! root section's inertia) and strongly damped by the beta damping; average acceleration is
//! not L-stable, so after a sudden change of torque that mode rings at the step's Nyquist
//! frequency, decaying over hundreds of steps: the crank acceleration output alternates
//! in sign from step to step while the speed and angle stay smooth.
//!
//! # Generalized-alpha
//!
//! With [`IntegratorKind::GeneralizedAlpha`] both unknowns take the Chung-Hulbert relations of
//! [`crate::fem::integrator`] (Newmark's with beta = (1 - am + af)^2 / 4,
//! gamma = 1/2 - am + af), and the step's equations weigh the end and the start: with I the
//! inertia (M_ff delta'' + theta'' (M q)_f on the elastic rows, (M q)_f . delta'' + q^T M q
//! theta'' on the crank's) and B every other term (damping, stiffness, the pulls, the loads
//! and the input torque, as in the residual above),
//!
//! ```text
//! (1 - am) I1 + (1 - af) B1 + [am I0 + af B0] = 0,
//! ```
//!
//! the bracket the start's share, computed once at the end of each step (and at a start) and
//! kept in the state (the snapshot carries it); the Jacobian's blocks take the weights. The
//! share is the state's as its last step left it: a torque, load or damping changed at a
//! communication point enters the next sub-step with the weight 1 - alpha_f (the angle
//! drive's generalized-alpha weighs its loads alike). It
//! damps the highest frequencies by the spectral radius rho_inf per step: the crank without a
//! rotor no longer rings (`tests/torque.rs`, seed mesh: the alternation of the crank
//! acceleration after a torque step falls from +-8,155 to +-0.2 rad/s^2 at rho_inf = 0.9, in
//! fewer Newton iterations). Its error is of the first order in the step where damping rather than inertia
//! balances the stiffness (the overdamped element modes: the weights' shift
//! af - am = 0.053 at rho_inf = 0.9), and small: with a 1 kg m^2 rotor the crank speed within
//! 1.5e-5 and the rocker stress within 9e-4 of the converged ones at 1e-4 s (tested). With it
//! the predictor keeps both Taylor terms.
//!
//! # The automatic integrator
//!
//! [`IntegratorKind::Automatic`] (the torque FMU's default) takes generalized-alpha for a crank
//! without a rotor (its effective inertia below [`SMOOTH_CRANK_SHARE`] of the rigid one at the
//! start) and Newmark's average acceleration for a crank with one, whose root mode the step
//! resolves and whose books Newmark closes at second order. Under a torque that a master
//! samples every 1 ms (a sine of 700 N m at 10 Hz about 50 N m, from rest, 50 ms), the crank
//! without a rotor (default mesh and level) at sub-steps of 1e-4 s follows the crank speed and
//! the rocker stress within 0.5 % and 1.3 % of their largest magnitudes under generalized-alpha
//! (0.9), against 6.7 % and 2.1 % under Newmark, whose ringing pumps energy into the run
//! through the configuration's changes; the crank acceleration at the communication points
//! still carries the ringing's remainder there (65 %; rho_inf^10 = 0.35 of it is left after
//! the ten sub-steps of a communication step), within 1.2 % at sub-steps of 2.5e-5 s (Newmark:
//! 263 times; `tests/torque.rs`).
//!
//! Neglected, as in the angle-driven model: second-order coupling of the elastic
//! displacements into the rigid kinematics (the configuration is the rigid one), and
//! gyroscopic/centrifugal terms of the elastic motion (absent in the global-coordinate
//! formulation). The input torque is held constant over each step.
//!
//! # The exact level
//!
//! At level `exact` the internal forces are those of the geometrically exact beams at the
//! total configuration R0(theta) + delta ([`crate::fem::assembly`]'s `exact`): f(x) + f_d(x, v)
//! on all dofs, the objective damping acting on the strain rates. The strain energy is a
//! function of the total configuration, so its derivative in theta at fixed delta is
//! q . f over all dofs (no separate dU/dtheta), and the crank's equation is the projection
//! of the balance of all dofs on q, which is the angle drive's crank torque (the reaction at
//! the prescribed rotation) once the elastic rows hold:
//!
//! ```text
//! M_ff delta'' + (M q)_f theta'' + alpha M_ff delta' + (f + f_d)_f = (P - M a0)_f
//! (M q)_f . delta'' + (q^T M q) theta'' + alpha (M q)_f . delta' + q . (f + f_d) = tau + q^T (P - M a0)
//! ```
//!
//! The step is the same Newton iteration on (u, phi) with the exact residual; the elastic
//! block of the Jacobian is the angle drive's exact iteration matrix
//! (c0 + c1 alpha) M + (1 + c1 beta) K_T(x) (the damping's tangent taken as beta K_T; K_T(0) =
//! K(theta) where K_T(x) is not positive definite), the crank row
//! (c0 + c1 alpha) (M q)_f + (1 + c1 beta) (K_T q)_f (K_T symmetric: the gradient of q . f in
//! delta), the column shift along the mode c0 (M q)_f - A q_f with the same A, and the rest of
//! the angle's column by the forward difference as above. The elastic correction converges
//! by the angle drive's exact rule (1e-10 of the largest displacement, floored at 1e-4 of
//! the longest beam for the exact kernel's round-off), the angle by [`ANGLE_TOLERANCE`]; the
//! limits, the halvings and the errors are the other levels'. The quasi-static start takes
//! the exact static response. Driver work = kinetic + strain energy change + damping work
//! holds for these equations in continuous time (q theta' + delta' is the total nodal
//! velocity); the discrete books close at second order in the step.

// The step kernels index several vectors of the same length in lockstep.
#![allow(clippy::needless_range_loop)]

use super::core::Core;
use super::{
    AngleDrivenSimulation, Drive, DriveInputs, MarchHook, ModelOptions, Simulation,
    SimulationError, Start, check_crank_motion, check_finite, substeps,
};
use crate::fem::assembly::FemError;
use crate::fem::integrator::{
    EXACT_STEP_TOLERANCE, ElasticState, Integrator, IntegratorKind, ROUND_OFF_LENGTHS, TINY_STEP,
    newmark_coefficients,
};
use crate::fem::skyline::SkylineMatrix;
use crate::motion::{CrankMotion, LinkMotion};

/// Largest Newton correction of the crank angle at convergence, relative to the angle's
/// magnitude where that exceeds 1 rad \[rad\].
pub const ANGLE_TOLERANCE: f64 = 1e-12;
/// Largest Newton correction of the elastic displacement at convergence, relative to the
/// largest elastic displacement.
pub const DISPLACEMENT_TOLERANCE: f64 = 1e-9;
/// A Newton correction of the elastic displacement below this fraction of the longest link is
/// converged whatever its relative size (1e-15 m on a 1 m link): at rest or at a crank speed
/// of 1e-30 rad/s the displacements are so small that the round-off of the rigid-body terms
/// keeps their relative corrections above [`DISPLACEMENT_TOLERANCE`] (and a torque of
/// 2.2e-308 N m makes them subnormal).
pub const DISPLACEMENT_FLOOR: f64 = 1e-15;
/// Newton iterations allowed per (sub-)step.
pub const MAX_ITERATIONS: usize = 40;
/// An iterate that turns the crank further than this in one (sub-)step is a failed attempt
/// \[rad\].
pub const MAX_ANGLE_PER_STEP: f64 = 1.0;
/// Halvings of a step whose Newton iteration does not converge: a step is cut into at most
/// 2^12 = 4096 sub-steps before it fails.
pub const MAX_STEP_HALVINGS: u32 = 12;
/// Perturbation of the crank angle for the finite-difference column of the Jacobian \[rad\].
const ANGLE_PERTURBATION: f64 = 1e-8;
/// The Jacobian is kept from one Newton iteration to the next while each correction is
/// below this fraction of the previous one.
const REFRESH_CONTRACTION: f64 = 0.1;

/// Share of the crank's rigid inertia q^T M q above which its effective inertia with the
/// elastic dofs free marks a rotor on the crank (module docs, the predictor): 0.5 to 1 with
/// a rotor of 1 kg m^2 on the benchmark, 1e-8 without.
pub const SMOOTH_CRANK_SHARE: f64 = 1e-2;

/// The torque drive: the input torque and the data of the augmented system.
#[derive(Debug, Clone)]
pub struct TorqueDrive {
    /// The input torque of the current step [N m].
    torque: f64,
    /// Told of the marches of the angle-driven model's periodic start
    /// ([`Simulation::observe_marches`]).
    observer: Option<MarchHook>,
    /// Newton iterations the last step needed (all its sub-steps and attempts).
    iterations: usize,
    /// Whether the crank's effective inertia with the elastic dofs free is at least
    /// [`SMOOTH_CRANK_SHARE`] of its rigid inertia q^T M q (a rotor on the crank), as of the
    /// last consistent accelerations: the step's predictor (module docs).
    smooth_crank: bool,
    /// Sub-steps the last step was completed in.
    substeps: usize,
    /// The time integrator asked for ([`ModelOptions::integrator`]).
    kind: IntegratorKind,
    /// The time integrator's weights and Newmark parameters (module docs): `kind`'s, where
    /// that is [`IntegratorKind::Automatic`] chosen at the start.
    scheme: Scheme,
    /// Generalized-alpha's share of the step's start in its equations, alpha_m I0 + alpha_f B0
    /// (inertia and other forces of the start; module docs): elastic rows [N, N m] (zeros
    /// under Newmark).
    start_share: Vec<f64>,
    /// The same of the crank row [N m].
    start_share_crank: f64,
    matrix: SkylineMatrix,
    mass_factor: SkylineMatrix,
    /// Link motions at unit crank speed and zero crank acceleration.
    unit: Vec<LinkMotion>,
    /// Rigid-body mode q = dR0/dtheta on all dofs, M q and K q.
    q: Vec<f64>,
    mq: Vec<f64>,
    kq: Vec<f64>,
    rhs: Vec<f64>,
    border: Vec<f64>,
    /// Buffer for the state at the start of a step.
    start_buffer: ElasticState,
    /// The Newton iterate's increment of the elastic displacement over the step [m, rad].
    increment: Vec<f64>,
    /// Elastic rows of the step's residual [N, N m], and at the perturbed angle.
    residual: Vec<f64>,
    /// The Jacobian's column of the crank angle (elastic rows), then A^-1 times it.
    column: Vec<f64>,
    /// The Jacobian's crank row (gradient in the elastic increment) [N m per m or rad].
    row: Vec<f64>,
    /// K x at the iterate and at the perturbed angle [N, N m].
    kx: Vec<f64>,
    kx_perturbed: Vec<f64>,
    /// The rigid-body mode on the free dofs at the Jacobian's iterate, and the column shift
    /// of the change of unknowns along it.
    mode: Vec<f64>,
    shift: Vec<f64>,
    /// Gradient of the damping's pull with respect to the elastic velocity.
    gradient: Vec<f64>,
    work: Vec<f64>,
    work2: Vec<f64>,
    /// The exact level's buffers on all dofs: the internal (elastic plus damping) forces
    /// [N, N m], the rigid-body mode's free part (zero on the constrained dofs), and the
    /// tangent stiffness times q and times that free part [N, N m per rad].
    exact: ExactBuffers,
}

/// The exact level's buffers on all dofs (empty at the other levels).
#[derive(Debug, Clone, Default)]
struct ExactBuffers {
    forces: Vec<f64>,
    mode: Vec<f64>,
    tangent_q: Vec<f64>,
    tangent_mode: Vec<f64>,
}

/// The time integrator of the torque drive (module docs): generalized-alpha's weights of the
/// step's start in its equations and its Newmark parameters; Newmark's average acceleration
/// is alpha_m = alpha_f = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Scheme {
    alpha_m: f64,
    alpha_f: f64,
    beta: f64,
    gamma: f64,
    /// Whether the highest frequencies are damped (a spectral radius at infinity below 1).
    damps: bool,
}

impl Scheme {
    fn new(kind: IntegratorKind) -> Self {
        let [alpha_m, alpha_f, beta, gamma] = kind.parameters();
        Scheme {
            alpha_m,
            alpha_f,
            beta,
            gamma,
            damps: kind.damps_infinite_frequency(),
        }
    }

    /// [`IntegratorKind::Automatic`]'s choice: generalized-alpha with `spectral_radius` for a
    /// crank without a rotor (`smooth_crank` false), Newmark for one with a rotor.
    fn automatic(spectral_radius: f64, smooth_crank: bool) -> Self {
        Scheme::new(if smooth_crank {
            IntegratorKind::Newmark
        } else {
            IntegratorKind::GeneralizedAlpha { spectral_radius }
        })
    }

    /// Whether the step's equations weigh its start (generalized-alpha).
    fn weighs_start(&self) -> bool {
        self.alpha_m != 0.0 || self.alpha_f != 0.0
    }

    /// The step's equations at the end's crank acceleration `theta2` [rad/s^2] (configured
    /// without it): the end's inertia weighted 1 - alpha_m, its other forces 1 - alpha_f, plus
    /// the start's share.
    fn step(&self, theta2: f64) -> Equations {
        let inertia = 1.0 - self.alpha_m;
        Equations {
            inertia,
            force: 1.0 - self.alpha_f,
            mode: inertia * theta2,
            start: self.weighs_start(),
        }
    }

    /// The start's share alpha_m I + alpha_f B of the state, configured with its crank
    /// acceleration `theta2` [rad/s^2] (whose share of the loads P - M d2R0, -theta2 M q,
    /// belongs to the inertia: the mode's coefficient takes it back from the forces).
    fn share(&self, theta2: f64) -> Equations {
        Equations {
            inertia: self.alpha_m,
            force: self.alpha_f,
            mode: (self.alpha_m - self.alpha_f) * theta2,
            start: false,
        }
    }
}

/// Weights of one evaluation of the torque drive's equations: of the inertia of the elastic
/// accelerations, of every other force (damping, stiffness, loads, the input torque), the
/// coefficient of the rigid-body mode's inertia M q [rad/s^2], and whether the start's share
/// is added.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Equations {
    inertia: f64,
    force: f64,
    mode: f64,
    start: bool,
}

fn scaled(unit: &[LinkMotion], speed: f64, acceleration: f64, out: &mut [LinkMotion]) {
    for (o, u) in out.iter_mut().zip(unit) {
        *o = LinkMotion {
            origin: u.origin,
            origin_velocity: [speed * u.origin_velocity[0], speed * u.origin_velocity[1]],
            origin_acceleration: [
                speed * speed * u.origin_acceleration[0] + acceleration * u.origin_velocity[0],
                speed * speed * u.origin_acceleration[1] + acceleration * u.origin_velocity[1],
            ],
            angle: u.angle,
            angular_velocity: speed * u.angular_velocity,
            angular_acceleration: speed * speed * u.angular_acceleration
                + acceleration * u.angular_velocity,
        };
    }
}

fn copy_state(from: &ElasticState, to: &mut ElasticState) {
    for (t, f) in [
        (&mut to.displacement, &from.displacement),
        (&mut to.velocity, &from.velocity),
        (&mut to.acceleration, &from.acceleration),
        (&mut to.balance, &from.balance),
    ] {
        t.clear();
        t.extend_from_slice(f);
    }
}

/// The start inputs must be finite.
fn check_start(angle: f64, speed: f64, torque: f64) -> Result<(), SimulationError> {
    check_crank_motion(
        ["crank.angle0", "crank.speed0", "crank.acceleration"],
        &CrankMotion {
            angle,
            speed,
            acceleration: 0.0,
        },
    )?;
    check_finite([("crank.torque", torque)])
}

/// The elastic rows `out` [N, N m] and the crank row `crank` [N m] of an evaluation with the
/// start's share (`share`, `share_crank`) added where `eq` asks for it; returns the crank row.
fn with_start_share(
    eq: Equations,
    out: &mut [f64],
    crank: f64,
    share: &[f64],
    share_crank: f64,
) -> f64 {
    if !eq.start {
        return crank;
    }
    for (o, s) in out.iter_mut().zip(share) {
        *o += s;
    }
    crank + share_crank
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl TorqueDrive {
    /// The step's predictor (module docs): the crank angle increment \[rad\] returned, the
    /// elastic increment into `increment`, from the step's start `start`, `start_state`.
    fn predict(&mut self, h: f64, start: CrankMotion, start_state: &ElasticState) -> f64 {
        let taylor = if self.smooth_crank && !self.scheme.damps {
            0.0
        } else {
            0.5 * h * h
        };
        for ((u, v), a) in self
            .increment
            .iter_mut()
            .zip(&start_state.velocity)
            .zip(&start_state.acceleration)
        {
            *u = h * v + taylor * a;
        }
        h * start.speed + 0.5 * h * h * start.acceleration
    }

    /// The crank's speed and acceleration changed at the configured angle: the link motions
    /// and the fem's configuration (its loads P - M d2R0) follow; the kinematics at unit
    /// speed, q, M q, K q and the loads of the angle stay as they are.
    fn set_crank_rates(
        &mut self,
        core: &mut Core,
        crank: CrankMotion,
    ) -> Result<(), SimulationError> {
        debug_assert_eq!(crank.angle.to_bits(), core.crank.angle.to_bits());
        scaled(
            &self.unit,
            crank.speed,
            crank.acceleration,
            &mut core.motions,
        );
        core.configure_elastic(&crank)?;
        core.crank = crank;
        Ok(())
    }
}

impl Drive for TorqueDrive {
    const NAME: &'static str = "torque";

    fn observe_marches(&mut self, observer: Option<MarchHook>) {
        self.observer = observer;
    }

    fn undamped_remedy(&self) -> Option<&'static str> {
        (!self.scheme.damps).then_some(
            "generalized-alpha with a spectral radius at infinity below 1 damps them (as does any damping)",
        )
    }

    fn new(core: &Core) -> Result<Self, SimulationError> {
        let fem = &core.fem;
        let n = fem.free_dofs();
        let total = fem.total_dofs();
        let links = core.motions.len();
        let mut mass_factor = fem.mass().clone();
        mass_factor.factor().map_err(FemError::from)?;
        Ok(TorqueDrive {
            torque: 0.0,
            observer: None,
            iterations: 0,
            smooth_crank: false,
            substeps: 0,
            kind: core.options.integrator,
            scheme: Scheme::new(core.options.integrator),
            start_share: vec![0.0; n],
            start_share_crank: 0.0,
            matrix: fem.mass().clone(),
            mass_factor,
            unit: vec![LinkMotion::default(); links],
            q: vec![0.0; total],
            mq: vec![0.0; total],
            kq: vec![0.0; total],
            rhs: vec![0.0; n],
            border: vec![0.0; n],
            start_buffer: ElasticState::zeros(n),
            increment: vec![0.0; n],
            residual: vec![0.0; n],
            column: vec![0.0; n],
            row: vec![0.0; n],
            kx: vec![0.0; n],
            kx_perturbed: vec![0.0; n],
            mode: vec![0.0; n],
            shift: vec![0.0; n],
            gradient: vec![0.0; n],
            work: vec![0.0; n],
            work2: vec![0.0; n],
            exact: if fem.options().exact() {
                ExactBuffers {
                    forces: vec![0.0; total],
                    mode: vec![0.0; total],
                    tangent_q: vec![0.0; total],
                    tangent_mode: vec![0.0; total],
                }
            } else {
                ExactBuffers::default()
            },
        })
    }

    /// Kinematics at (angle, speed, acceleration): fem configured, q, M q, K q updated.
    fn configure(&mut self, core: &mut Core, crank: CrankMotion) -> Result<(), SimulationError> {
        let unit = CrankMotion {
            angle: crank.angle,
            speed: 1.0,
            acceleration: 0.0,
        };
        core.kinematics.solve(&unit, &mut self.unit)?;
        scaled(
            &self.unit,
            crank.speed,
            crank.acceleration,
            &mut core.motions,
        );
        core.apply_loads(crank.angle);
        core.configure_elastic(&crank)?;
        core.fem.rigid_velocities(&self.unit, &mut self.q);
        for (r, u) in core.rates.iter_mut().zip(&self.unit) {
            *r = u.angular_velocity;
        }
        core.fem.mass_times_all(&self.q, &mut self.mq);
        core.fem.stiffness_times_all(&self.q, &mut self.kq);
        core.crank = crank;
        Ok(())
    }

    fn driving_torque(&self, _core: &Core) -> f64 {
        self.torque
    }

    fn start(
        sim: &mut Simulation<Self>,
        inputs: &DriveInputs,
        start: Start,
    ) -> Result<String, SimulationError> {
        let crank = inputs.crank;
        let torque = inputs.torque;
        match start {
            Start::QuasiStatic => {
                sim.start_quasi_static(crank.angle, crank.speed, torque)?;
                Ok(format!(
                    "initial state: crank angle {:.6} rad, speed {:.6} rad/s, input torque {:.6} N m, kineto-static deflection, no elastic velocity; {}",
                    crank.angle,
                    crank.speed,
                    torque,
                    sim.integration_note()
                ))
            }
            Start::Periodic {
                steps_per_revolution: steps,
                check_stability,
            } => {
                let stability = sim.start_periodic_checked(
                    crank.angle,
                    crank.speed,
                    torque,
                    steps,
                    check_stability,
                )?;
                Ok(format!(
                    "initial state: periodic steady state of the angle-driven model at {:.6} rad/s ({steps} steps per revolution), input torque {:.6} N m; {}; {stability}",
                    crank.speed,
                    torque,
                    sim.integration_note()
                ))
            }
        }
    }

    fn advance(
        sim: &mut Simulation<Self>,
        duration: f64,
        inputs: &DriveInputs,
        max_step: f64,
    ) -> Result<(), SimulationError> {
        sim.advance(duration, inputs.torque, inputs.torque_rate, max_step)
    }

    /// The input torque of `inputs` at the current crank angle and speed, the elastic
    /// displacement and velocity held: the crank and elastic accelerations from the
    /// augmented mass system.
    fn settle(sim: &mut Simulation<Self>, inputs: &DriveInputs) -> Result<(), SimulationError> {
        // On an answered copy, never stepped nor saved: generalized-alpha's start share stays.
        check_finite([("crank.torque", inputs.torque)])?;
        sim.drive.torque = inputs.torque;
        let crank = CrankMotion {
            acceleration: 0.0,
            ..sim.core.crank
        };
        sim.configure(crank)?;
        let theta2 = sim.consistent_accelerations()?;
        sim.configure(CrankMotion {
            acceleration: theta2,
            ..crank
        })
    }

    /// The input torque, and under generalized-alpha the start's share of the next step
    /// (crank row, then the elastic rows).
    fn saved_values(&self) -> Vec<f64> {
        let mut values = vec![self.torque];
        if self.scheme.weighs_start() {
            values.push(self.start_share_crank);
            values.extend_from_slice(&self.start_share);
        }
        values
    }

    /// The automatic integrator's choice is the saved state's (made at its run's start, from
    /// the crank's effective inertia at the start angle: a rotor near the threshold can choose
    /// differently at another angle), told by the values' number.
    fn restore_values(&mut self, values: &[f64]) -> Result<(), SimulationError> {
        let generalized = 2 + self.start_share.len();
        let expected = match self.kind {
            IntegratorKind::Automatic { .. }
                if values.len() == 1 || values.len() == generalized =>
            {
                values.len()
            }
            _ if self.scheme.weighs_start() => generalized,
            _ => 1,
        };
        if values.len() != expected {
            return Err(SimulationError::InvalidState(format!(
                "the torque drive saves {expected} value{} (the input torque{}), the state has {}",
                if expected > 1 { "s" } else { "" },
                if expected > 1 {
                    " and generalized-alpha's share of the step's start"
                } else {
                    ""
                },
                values.len()
            )));
        }
        if let IntegratorKind::Automatic { spectral_radius } = self.kind {
            // And the rotor verdict the choice was made on (the predictor's).
            self.smooth_crank = expected == 1;
            self.scheme = Scheme::automatic(spectral_radius, self.smooth_crank);
        }
        self.torque = values[0];
        if expected > 1 {
            self.start_share_crank = values[1];
            self.start_share.copy_from_slice(&values[2..]);
        }
        Ok(())
    }
}

impl Simulation<TorqueDrive> {
    /// The input torque of the current step [N m].
    pub fn torque(&self) -> f64 {
        self.drive.torque
    }

    /// Newton iterations the last step needed (over all its sub-steps and attempts).
    pub fn last_iterations(&self) -> usize {
        self.drive.iterations
    }

    /// Sub-steps the last step was completed in (1 unless its Newton iteration needed
    /// shorter steps).
    pub fn last_substeps(&self) -> usize {
        self.drive.substeps
    }

    /// Rigid generalized inertia I(theta) = q^T M q at the current angle [kg m^2].
    pub fn generalized_inertia(&self) -> f64 {
        dot(&self.drive.q, &self.drive.mq)
    }

    /// Solves the augmented mass system for (delta'', theta'') at the current configuration
    /// (configured with theta'' = 0) and elastic displacement/velocity; returns theta''.
    fn consistent_accelerations(&mut self) -> Result<f64, SimulationError> {
        if self.core.fem.options().exact() {
            return Ok(self.exact_consistent_accelerations());
        }
        let n = self.core.fem.free_dofs();
        let d = self.core.fem.damping();
        // Elastic rows: F0 - C v - K x.
        for ((w, x), v) in self
            .drive
            .work
            .iter_mut()
            .zip(&self.core.state.displacement)
            .zip(&self.core.state.velocity)
        {
            *w = x + d.beta * v;
        }
        self.core
            .fem
            .stiffness_times(&self.drive.work, &mut self.drive.work2);
        self.core
            .fem
            .mass()
            .mul_vec(&self.core.state.velocity, &mut self.drive.work);
        let load = self.core.fem.load();
        for i in 0..n {
            self.drive.rhs[i] = load[i] - self.drive.work2[i] - d.alpha * self.drive.work[i];
        }
        if d.beta != 0.0 {
            self.core
                .fem
                .corotation_times(&self.core.state.displacement, &mut self.drive.work);
            for i in 0..n {
                self.drive.rhs[i] += d.beta * self.drive.work[i];
            }
        }
        // Crank row right-hand side.
        let mq_f = &self.drive.mq[..n];
        let kq_f = &self.drive.kq[..n];
        let x = &self.core.state.displacement;
        let v = &self.core.state.velocity;
        let [strain, damping, corotation] = self.core.fem.mode_forces(x, v, &self.core.rates);
        let s = self.drive.torque + dot(&self.drive.q, self.core.fem.load_all()) - strain - damping
            + d.beta * corotation
            - d.alpha * dot(mq_f, v)
            - dot(kq_f, x)
            - d.beta * dot(kq_f, v);
        let m_qq = dot(&self.drive.q, &self.drive.mq);
        self.drive.border.copy_from_slice(mq_f);
        self.drive.mass_factor.solve_in_place(&mut self.drive.rhs);
        self.drive
            .mass_factor
            .solve_in_place(&mut self.drive.border);
        let schur = m_qq - dot(mq_f, &self.drive.border);
        self.drive.smooth_crank = schur >= SMOOTH_CRANK_SHARE * m_qq;
        let theta2 = (s - dot(mq_f, &self.drive.rhs)) / schur;
        for i in 0..n {
            self.core.state.acceleration[i] = self.drive.rhs[i] - theta2 * self.drive.border[i];
        }
        Ok(theta2)
    }

    fn start_with(&mut self, angle: f64, speed: f64, torque: f64) -> Result<(), SimulationError> {
        check_start(angle, speed, torque)?;
        self.drive.torque = torque;
        self.configure(CrankMotion {
            angle,
            speed,
            acceleration: 0.0,
        })?;
        let theta2 = self.consistent_accelerations()?;
        self.configure(CrankMotion {
            angle,
            speed,
            acceleration: theta2,
        })?;
        // The automatic integrator: generalized-alpha for a crank without a rotor.
        if let IntegratorKind::Automatic { spectral_radius } = self.drive.kind {
            self.drive.scheme = Scheme::automatic(spectral_radius, self.drive.smooth_crank);
        }
        self.update_start_share();
        self.reset_ledger();
        Ok(())
    }

    /// The time integration of the run, for the start's message.
    fn integration_note(&self) -> String {
        let scheme = match self.drive.kind {
            IntegratorKind::Newmark => "Newmark's average acceleration".to_string(),
            IntegratorKind::GeneralizedAlpha { spectral_radius } => {
                format!("generalized-alpha (rho_inf {spectral_radius})")
            }
            IntegratorKind::Automatic { spectral_radius } => {
                if self.generalized_alpha() {
                    format!(
                        "generalized-alpha (rho_inf {spectral_radius}, automatic: the crank has no rotor)"
                    )
                } else {
                    "Newmark's average acceleration (automatic: the crank has a rotor)".to_string()
                }
            }
        };
        format!("time integration: {scheme}")
    }

    /// Whether the steps integrate with generalized-alpha (asked for, or chosen at the start
    /// by [`IntegratorKind::Automatic`] for a crank without a rotor).
    pub fn generalized_alpha(&self) -> bool {
        self.drive.scheme.weighs_start()
    }

    /// Generalized-alpha's share of the next step's start, alpha_m I + alpha_f B, from the
    /// current state (configured with its crank acceleration; [`Scheme::share`]); nothing
    /// under Newmark.
    fn update_start_share(&mut self) {
        let scheme = self.drive.scheme;
        if !scheme.weighs_start() {
            return;
        }
        let equations = scheme.share(self.core.crank.acceleration);
        let torque = self.drive.torque;
        let crank = if self.core.fem.options().exact() {
            self.exact_residual(equations, torque, false)
        } else {
            self.residual(equations, torque, false)
        };
        let drive = &mut self.drive;
        drive.start_share.copy_from_slice(&drive.residual);
        drive.start_share_crank = crank;
    }

    /// Starts at crank angle `angle` \[rad\] and speed `speed` [rad/s] under input torque
    /// `torque` [N m], with the kineto-static deflection of the rigid motion that torque
    /// produces and no elastic velocity.
    pub fn start_quasi_static(
        &mut self,
        angle: f64,
        speed: f64,
        torque: f64,
    ) -> Result<(), SimulationError> {
        let n = self.core.fem.free_dofs();
        self.core.state = ElasticState::zeros(n);
        check_start(angle, speed, torque)?;
        // The rigid crank acceleration I theta'' = tau + q^T (P - M a0), then the kineto-static
        // deflection under the rigid motion with that acceleration.
        self.configure(CrankMotion {
            angle,
            speed,
            acceleration: 0.0,
        })?;
        let theta2 = (torque + dot(&self.drive.q, self.core.fem.load_all()))
            / dot(&self.drive.q, &self.drive.mq);
        self.configure(CrankMotion {
            angle,
            speed,
            acceleration: theta2,
        })?;
        if self.core.fem.options().exact() {
            // The exact level's static response to those loads.
            self.core
                .fem
                .static_response(&mut self.core.state.displacement)?;
        } else {
            self.core
                .fem
                .kineto_static(&mut self.core.state.displacement)?;
        }
        self.start_with(angle, speed, torque)
    }

    /// Starts from a given elastic displacement and velocity (e.g. an angle-driven periodic
    /// state) at crank angle and speed, under input torque `torque` [N m]; the accelerations
    /// are made consistent.
    pub fn start_from(
        &mut self,
        angle: f64,
        speed: f64,
        torque: f64,
        displacement: &[f64],
        velocity: &[f64],
    ) -> Result<(), SimulationError> {
        let n = self.core.fem.free_dofs();
        if displacement.len() != n || velocity.len() != n {
            return Err(SimulationError::InvalidState(format!(
                "expected {n} elastic dofs, got {} and {}",
                displacement.len(),
                velocity.len()
            )));
        }
        self.core.state = ElasticState::zeros(n);
        self.core.state.displacement.copy_from_slice(displacement);
        self.core.state.velocity.copy_from_slice(velocity);
        self.start_with(angle, speed, torque)
    }

    /// Starts in the periodic steady state of the angle-driven model at constant speed
    /// `speed` [rad/s] (`steps` per revolution), under the input torque `torque` [N m]; warns
    /// if that state is parametrically unstable.
    pub fn start_periodic(
        &mut self,
        angle: f64,
        speed: f64,
        torque: f64,
        steps: usize,
    ) -> Result<(), SimulationError> {
        self.start_periodic_checked(angle, speed, torque, steps, true)
            .map(|_| ())
    }

    /// [`Simulation::start_periodic`], with the stability estimate only if `check_stability`;
    /// returns the stability verdict for the start's message.
    fn start_periodic_checked(
        &mut self,
        angle: f64,
        speed: f64,
        torque: f64,
        steps: usize,
        check_stability: bool,
    ) -> Result<String, SimulationError> {
        let mut driven = AngleDrivenSimulation::new(
            self.core.mechanism.clone(),
            ModelOptions {
                level: self.core.fem.options().level,
                shear_integration: self.core.fem.options().shear_integration,
                ..Default::default()
            },
        )?;
        driven.observe_marches(self.drive.observer.clone());
        driven.start_periodic(angle, speed, steps)?;
        let stability = if check_stability {
            driven.warn_if_unstable(speed, steps)
        } else {
            super::angle::stability_note(None)
        };
        let s = driven.state().clone();
        self.start_from(angle, speed, torque, &s.displacement, &s.velocity)?;
        let warnings = driven.core.take_warnings();
        self.core.warnings.extend(warnings);
        Ok(stability)
    }

    /// One step of `h` \[s\] under the input torque `torque` [N m] (held over the step). A step
    /// whose Newton iteration does not converge is retried as two steps of half the length,
    /// down to 2^-[`MAX_STEP_HALVINGS`] of `h`; beyond that it fails with
    /// [`SimulationError::StepFailed`] and the state of the last completed sub-step.
    pub fn step(&mut self, h: f64, torque: f64) -> Result<(), SimulationError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(SimulationError::InvalidInput {
                name: "step",
                value: h,
                reason: "must be finite and greater than zero",
            });
        }
        if !torque.is_finite() {
            return Err(SimulationError::InvalidInput {
                name: "crank.torque",
                value: torque,
                reason: "must be finite",
            });
        }
        self.drive.iterations = 0;
        self.drive.substeps = 0;
        if h < TINY_STEP {
            return self.tiny_step(h, torque);
        }
        self.step_or_halve(h, torque, 0)
    }

    /// A step shorter than [`TINY_STEP`]: the crank moves by its Taylor polynomial
    /// (theta0 + h omega0 + h^2/2 theta0'', omega0 + h theta0''), the elastic state by the
    /// integrator's semi-implicit Euler step at that motion
    /// ([`crate::fem::integrator::Integrator::tiny_step`]), and the crank and elastic
    /// accelerations then solve the augmented mass system there under `torque` (under
    /// generalized-alpha they are kept instead: the scheme's, not the equation's, and the
    /// start's share follows the moved state). The Newton
    /// iteration's increments are converged to 1e-9 of the largest displacement and 1e-12
    /// rad, which the Newmark relations divide by h^2: a 1e-9 s step moved the crank speed by
    /// 1 %, a 1e-12 s step left the state far off. The crank's update is explicit, the elastic
    /// stiffness and damping implicit: without a rotor too the run goes on as one whose step
    /// was longer by h, apart from a shift of the root's ringing linear in h (measured 1.9e7 h
    /// rad/s under Newmark, 1.8e4 h under generalized-alpha, `tests/torque.rs`).
    fn tiny_step(&mut self, h: f64, torque: f64) -> Result<(), SimulationError> {
        let start = self.core.crank;
        let kept = self
            .drive
            .scheme
            .weighs_start()
            .then(|| self.core.state.acceleration.clone());
        self.drive.torque = torque;
        let crank = CrankMotion {
            angle: start.angle + h * start.speed + 0.5 * h * h * start.acceleration,
            speed: start.speed + h * start.acceleration,
            acceleration: start.acceleration,
        };
        self.configure(crank)?;
        let core = &mut self.core;
        let mut integrator = Integrator::new(&core.fem, IntegratorKind::Newmark);
        integrator.tiny_step(&core.fem, core.fem.load(), h, &mut core.state)?;
        let crank = CrankMotion {
            acceleration: 0.0,
            ..crank
        };
        self.configure(crank)?;
        let mut theta2 = self.consistent_accelerations()?;
        if let Some(kept) = kept {
            // Generalized-alpha's accelerations are its scheme's, not the equation of motion's:
            // kept, so that the tiny step does not restart the scheme (a restart moved the
            // crank speed of a crank without a rotor by 8e-2 rad/s, whatever h).
            self.core.state.acceleration.copy_from_slice(&kept);
            theta2 = start.acceleration;
        }
        self.configure(CrankMotion {
            acceleration: theta2,
            ..crank
        })?;
        self.update_start_share();
        self.drive.substeps = 1;
        self.book_step(h)
    }

    /// A step of `h` \[s\], or two of `h / 2` if it does not converge (`depth` halvings so far).
    fn step_or_halve(&mut self, h: f64, torque: f64, depth: u32) -> Result<(), SimulationError> {
        if self.newton_step(h, torque)? {
            self.drive.substeps += 1;
            return Ok(());
        }
        if depth >= MAX_STEP_HALVINGS {
            let start = self.core.crank;
            return Err(SimulationError::StepFailed {
                time: self.core.time,
                crank_angle: start.angle,
                crank_speed: start.speed,
                torque,
                reason: "the Newton iteration on the crank angle and the elastic state did not converge, even in sub-steps of 1/4096 of the step (is the mechanism at a dead point, or the torque beyond what the model can represent?)",
            });
        }
        self.step_or_halve(0.5 * h, torque, depth + 1)?;
        self.step_or_halve(0.5 * h, torque, depth + 1)
    }

    /// Sets the elastic iterate x = x0 + u with its Newmark velocity and acceleration
    /// (`coefficients` of [`newmark_coefficients`]) from the start state `start` and the
    /// increment u in the drive's buffer.
    fn set_iterate(&mut self, start: &ElasticState, coefficients: &[f64; 6]) {
        let [c0, c1, c2, c3, c4, c5] = *coefficients;
        let s = &mut self.core.state;
        let u = &self.drive.increment;
        for i in 0..u.len() {
            s.displacement[i] = start.displacement[i] + u[i];
            s.velocity[i] = c1 * u[i] - c4 * start.velocity[i] - c5 * start.acceleration[i];
            s.acceleration[i] = c0 * u[i] - c2 * start.velocity[i] - c3 * start.acceleration[i];
        }
    }

    /// Attempts one step of `h` \[s\]: Newton's method on (u, phi), the increments of the
    /// elastic displacement and of the crank angle over the step. Returns whether it
    /// converged; if not, the state is back at the step's start.
    fn newton_step(&mut self, h: f64, torque: f64) -> Result<bool, SimulationError> {
        if self.core.fem.options().exact() {
            return self.exact_newton_step(h, torque);
        }
        let n = self.core.fem.free_dofs();
        let scheme = self.drive.scheme;
        let coefficients = newmark_coefficients(scheme.beta, scheme.gamma, h);
        let [c0, c1, c2, c3, c4, c5] = coefficients;
        // The weights of the end's inertia and other forces (1 and 1 under Newmark).
        let (w_i, w_f) = (1.0 - scheme.alpha_m, 1.0 - scheme.alpha_f);
        let start = self.core.crank;
        // The state at the start of the step, in a buffer kept between steps (no allocation).
        let mut start_state = std::mem::take(&mut self.drive.start_buffer);
        copy_state(&self.core.state, &mut start_state);
        self.drive.torque = torque;
        // theta'' = c0 phi - theta_a and theta' = c1 phi - theta_v.
        let theta_a = c2 * start.speed + c3 * start.acceleration;
        let theta_v = c4 * start.speed + c5 * start.acceleration;
        // Predictor (module docs).
        let mut phi = self.drive.predict(h, start, &start_state);
        let mut converged = false;
        let mut refresh = true;
        let mut schur = 0.0;
        let mut last_change = f64::INFINITY;
        let mut iterations = 0;
        // The last iterate's crank angle while the configuration is the iterate's (not the
        // perturbed one of a fresh Jacobian).
        let mut configured: Option<f64> = None;
        while iterations < MAX_ITERATIONS {
            iterations += 1;
            // The configuration at the representable angle; the crank rates of the increment
            // itself (its rounding to the angle's last place, divided by h and h^2 in the
            // Newmark rates, moved the crank acceleration by 3.2e-5 of its range after 1e5
            // revolutions, `tests/torque.rs`).
            let theta = start.angle + phi;
            let crank = CrankMotion {
                angle: theta,
                speed: c1 * phi - theta_v,
                acceleration: 0.0,
            };
            configured = None;
            if self.configure(crank).is_err() {
                break;
            }
            configured = Some(theta);
            self.set_iterate(&start_state, &coefficients);
            let equations = scheme.step(c0 * phi - theta_a);
            let r = self.residual(equations, torque, false);
            if refresh {
                let d = self.core.fem.damping();
                let mass_coefficient = w_i * c0 + w_f * c1 * d.alpha;
                let stiffness_coefficient = w_f * (1.0 + c1 * d.beta);
                self.core.fem.assemble(
                    mass_coefficient,
                    stiffness_coefficient,
                    &mut self.drive.matrix,
                );
                if self.drive.matrix.factor().is_err() {
                    break;
                }
                let x = &self.core.state.displacement;
                let rates = &self.core.rates;
                let fem = &self.core.fem;
                let drive = &mut self.drive;
                // The crank row's gradient in u (through x, v = c1 u + .. and a = c0 u + ..).
                fem.damping_mode_force_gradient(x, rates, &mut drive.gradient);
                fem.mode_force_displacement_gradient(
                    x,
                    &self.core.state.velocity,
                    rates,
                    &mut drive.row,
                );
                for i in 0..n {
                    drive.row[i] = w_f * drive.row[i]
                        + (mass_coefficient * drive.mq[i]
                            + stiffness_coefficient * drive.kq[i]
                            + w_f * c1 * drive.gradient[i]);
                }
                // The unknown angle is taken along the rigid-body mode: du = dy - q_f d_phi,
                // so that the elastic dofs' rigid share of the root's rotation cancels in the
                // column before any solve (the crank's own inertia with the elastic dofs
                // free can be a small remainder of the mechanism's). The column's shift:
                // w_i c0 (M q)_f (the phi-derivative of w_i theta'' (M q)_f) - J_xx q_f, with
                // J_xx = (w_i c0 + w_f c1 alpha) M + w_f (1 + c1 beta) K - w_f beta G.
                drive.mode.copy_from_slice(&drive.q[..n]);
                for i in 0..n {
                    drive.work[i] = mass_coefficient * drive.mode[i];
                }
                fem.mass_times(&drive.work, &mut drive.shift);
                for i in 0..n {
                    drive.work[i] = stiffness_coefficient * drive.mode[i];
                }
                fem.stiffness_corotation_times(
                    &drive.work,
                    -w_f * d.beta,
                    &drive.mode,
                    &mut drive.work2,
                );
                for i in 0..n {
                    drive.shift[i] = w_i * c0 * drive.mq[i] - drive.shift[i] - drive.work2[i];
                }
                let shift_tt = w_i * c0 * dot(&drive.q, &drive.mq) - dot(&drive.row, &drive.mode);
                configured = None;
                let rates = [c1, theta_v];
                let Some(s) =
                    self.angle_column(theta, phi, rates, equations, torque, r, shift_tt, false)
                else {
                    break;
                };
                schur = s;
            }
            // Block elimination: z = A^-1 r_x, d_phi = -(r - row . z) / S, du = -z - w d_phi.
            self.drive.rhs.copy_from_slice(&self.drive.residual);
            self.drive.matrix.solve_in_place(&mut self.drive.rhs);
            let d_phi = -(r - dot(&self.drive.row, &self.drive.rhs)) / schur;
            // A non-finite entry anywhere fails the attempt (f64::max would drop a NaN).
            let mut finite = d_phi.is_finite();
            let mut change = 0.0f64;
            let mut size = 0.0f64;
            for i in 0..n {
                let du = -self.drive.rhs[i] - self.drive.column[i] * d_phi;
                finite &= du.is_finite();
                self.drive.increment[i] += du;
                change = change.max(du.abs());
                size = size.max((start_state.displacement[i] + self.drive.increment[i]).abs());
            }
            phi += d_phi;
            if !(finite && phi.is_finite()) || phi.abs() > MAX_ANGLE_PER_STEP {
                break;
            }
            // A change below DISPLACEMENT_FLOOR of the longest link is converged too.
            let floor = DISPLACEMENT_FLOOR * self.core.longest_link;
            if d_phi.abs() <= ANGLE_TOLERANCE * (start.angle + phi).abs().max(1.0)
                && change <= (DISPLACEMENT_TOLERANCE * size).max(floor)
            {
                converged = true;
                break;
            }
            // A slow contraction: a fresh Jacobian at the next iterate.
            let measure = (d_phi.abs() / (start.angle + phi).abs().max(1.0) / ANGLE_TOLERANCE)
                .max(change / (DISPLACEMENT_TOLERANCE * size).max(floor));
            refresh = measure > REFRESH_CONTRACTION * last_change;
            last_change = measure;
        }
        self.drive.iterations += iterations;
        self.end_step(
            h,
            start,
            start_state,
            phi,
            &coefficients,
            converged.then_some(configured),
        )
    }

    /// Ends a step of either level's Newton iteration: without convergence (`outcome` None)
    /// back to the step's start (`start`, `start_state`) and Ok(false); converged, with the
    /// crank angle increment `phi` \[rad\] and the last iterate's configured angle (if the
    /// configuration is still the iterate's), the step's state, crank rates and books, Ok(true).
    fn end_step(
        &mut self,
        h: f64,
        start: CrankMotion,
        start_state: ElasticState,
        phi: f64,
        coefficients: &[f64; 6],
        outcome: Option<Option<f64>>,
    ) -> Result<bool, SimulationError> {
        let Some(configured) = outcome else {
            copy_state(&start_state, &mut self.core.state);
            self.drive.start_buffer = start_state;
            self.configure(start)?;
            return Ok(false);
        };
        let [c0, c1, c2, c3, c4, c5] = *coefficients;
        let theta_a = c2 * start.speed + c3 * start.acceleration;
        let theta_v = c4 * start.speed + c5 * start.acceleration;
        let theta = start.angle + phi;
        self.set_iterate(&start_state, coefficients);
        let mut crank = CrankMotion {
            angle: theta,
            speed: c1 * phi - theta_v,
            acceleration: c0 * phi - theta_a,
        };
        match configured {
            // The last correction of the angle was below its tolerance: the step ends at the
            // last iterate's angle, whose configuration is current, with the corrected
            // elastic state, crank speed and acceleration (so that the correction left out
            // is not amplified by the Newmark rates, c1 and c0 times it).
            Some(configured) => {
                crank.angle = configured;
                self.drive.set_crank_rates(&mut self.core, crank)?;
            }
            None => self.configure(crank)?,
        }
        self.update_start_share();
        self.book_step(h)?;
        self.drive.start_buffer = start_state;
        Ok(true)
    }

    /// The rest of the Jacobian's phi column, by a forward difference in the crank angle at the
    /// same theta'' (configuration and speed move together; `rates` = [c1, theta_v] of the
    /// step, `equations` the iterate's, `phi` its angle increment \[rad\]), eliminated against the
    /// factored elastic block: leaves the column of d_phi, A^-1 (shifted column) + q_f, in the
    /// drive's `column` and returns the Schur complement S [N m/rad] (`r` the crank row at the
    /// iterate [N m], `shift_tt` the analytic part of its phi-derivative); None if the
    /// perturbed configuration cannot be assembled or S is not positive.
    #[allow(clippy::too_many_arguments)]
    fn angle_column(
        &mut self,
        theta: f64,
        phi: f64,
        rates: [f64; 2],
        equations: Equations,
        torque: f64,
        r: f64,
        shift_tt: f64,
        exact: bool,
    ) -> Option<f64> {
        let [c1, theta_v] = rates;
        let n = self.core.fem.free_dofs();
        let perturbed = theta + ANGLE_PERTURBATION;
        let e = perturbed - theta;
        let crank_e = CrankMotion {
            angle: perturbed,
            speed: c1 * (phi + e) - theta_v,
            acceleration: 0.0,
        };
        // K_G and the stiffening rate of the iterate's angle: their own changes over the
        // difference (K_G's a few percent of K's turn, the rate's a second derivative of the
        // strain energy) are left out of the Jacobian, which only steers the iteration.
        self.core.hold_stiffening_rate(true);
        self.core.fem.hold_geometric_stiffness(true);
        let configured = self.configure(crank_e);
        self.core.fem.hold_geometric_stiffness(false);
        self.core.hold_stiffening_rate(false);
        configured.ok()?;
        let r_e = if exact {
            self.exact_residual(equations, torque, true)
        } else {
            self.residual(equations, torque, true)
        };
        let drive = &mut self.drive;
        for i in 0..n {
            drive.column[i] = (drive.column[i] - drive.residual[i]) / e + drive.shift[i];
        }
        let j_tt = (r_e - r) / e + shift_tt;
        drive.matrix.solve_in_place(&mut drive.column);
        let schur = j_tt - dot(&drive.row, &drive.column);
        if !(schur.is_finite() && schur > 0.0) {
            return None;
        }
        // Back to du: the column of d_phi is A^-1 (shifted column) + q_f.
        for i in 0..n {
            drive.column[i] += drive.mode[i];
        }
        Some(schur)
    }

    /// The step's equations (`eq`: [`Scheme::step`] or [`Scheme::share`]) at the configured
    /// crank motion for the elastic iterate in the core's state and the input torque `torque`
    /// [N m]: the elastic rows
    /// M (w_i a + w_f alpha v) + c (M q)_f + w_f [K (x + beta v) - beta G x - (P - M a0)_f]
    /// (+ the start's share) [N, N m] into the drive's `residual` (or `column` if `perturbed`)
    /// and K x into `kx` (or `kx_perturbed`); returns the crank row
    /// (M q)_f . (w_i a + w_f alpha v) + q^T M q c + w_f [(K q)_f . (x + beta v) +
    /// dU/dtheta + dD/dtheta' - tau - q^T (P - M a0)] (+ the start's share) [N m]; w_i, w_f the
    /// weights of the inertia and the other forces, c the mode's coefficient. Under Newmark
    /// (w_i = w_f = 1, c = theta'') these are the equations at the step's end.
    fn residual(&mut self, eq: Equations, torque: f64, perturbed: bool) -> f64 {
        let n = self.core.fem.free_dofs();
        let fem = &self.core.fem;
        let drive = &mut self.drive;
        let d = fem.damping();
        let s = &self.core.state;
        let (x, v, a) = (&s.displacement, &s.velocity, &s.acceleration);
        let (w_i, w_f) = (eq.inertia, eq.force);
        let (out, kx) = if perturbed {
            (&mut drive.column, &mut drive.kx_perturbed)
        } else {
            (&mut drive.residual, &mut drive.kx)
        };
        for i in 0..n {
            drive.work[i] = w_i * a[i] + w_f * d.alpha * v[i];
        }
        let inertia = dot(&drive.mq[..n], &drive.work);
        fem.mass_times(&drive.work, out);
        fem.stiffness_times(x, kx);
        if d.beta != 0.0 {
            for i in 0..n {
                drive.work[i] = w_f * d.beta * v[i];
            }
            fem.stiffness_corotation_times(&drive.work, -w_f * d.beta, x, &mut drive.work2);
            for i in 0..n {
                out[i] += drive.work2[i];
            }
        }
        let load = fem.load();
        for i in 0..n {
            out[i] += w_f * kx[i] + eq.mode * drive.mq[i] - w_f * load[i];
        }
        let kq = &drive.kq[..n];
        let [strain, damping, corotation] = fem.mode_forces(x, v, &self.core.rates);
        // The terms in the order of the Newmark equations (bit for bit the same there).
        let crank = inertia
            + dot(&drive.q, &drive.mq) * eq.mode
            + w_f * dot(kq, x)
            + w_f * d.beta * dot(kq, v)
            + w_f * strain
            + w_f * damping
            - w_f * d.beta * corotation
            - w_f * torque
            - w_f * dot(&drive.q, fem.load_all());
        with_start_share(eq, out, crank, &drive.start_share, drive.start_share_crank)
    }

    /// Advances by `duration` \[s\] in equal sub-steps no longer than `max_step` \[s\], under the
    /// input torque `torque` [N m] changing at `torque_rate` [N m/s] over the interval (each
    /// sub-step holds the value at its end).
    pub fn advance(
        &mut self,
        duration: f64,
        torque: f64,
        torque_rate: f64,
        max_step: f64,
    ) -> Result<(), SimulationError> {
        if !torque_rate.is_finite() {
            return Err(SimulationError::InvalidInput {
                name: "crank.torque derivative",
                value: torque_rate,
                reason: "must be finite",
            });
        }
        let (count, h) = substeps(duration, max_step)?;
        for k in 1..=count {
            self.step(h, torque + torque_rate * h * k as f64)?;
        }
        Ok(())
    }
}

/// The exact level ([`ModelOptions::level`] `exact`): the same unknowns, Newmark relations,
/// block elimination along the rigid-body mode, step halving and limits as the other levels
/// (module doc), on the geometrically exact balance of the total configuration R0 + delta.
impl Simulation<TorqueDrive> {
    /// The exact level's equations (`eq` as in [`Simulation::residual`]) at the configured
    /// crank motion for the elastic iterate in the core's state and the input torque `torque`
    /// [N m]: the elastic rows
    /// M (w_i a + w_f alpha v) + c (M q)_f + w_f [f(x) + f_d(x, v) - (P - M a0)_f] (+ the
    /// start's share) [N, N m] into the drive's `residual` (or `column` if `perturbed`), f + f_d
    /// the exact elastic and objective damping forces on all dofs into the exact buffers;
    /// returns the crank row, the projection of the balance of all dofs on the rigid-body mode
    /// q, (M q)_f . (w_i a + w_f alpha v) + q^T M q c + w_f [q . (f + f_d) - tau -
    /// q . (P - M a0)] (+ the start's share) [N m].
    fn exact_residual(&mut self, eq: Equations, torque: f64, perturbed: bool) -> f64 {
        let n = self.core.fem.free_dofs();
        let fem = &self.core.fem;
        let drive = &mut self.drive;
        let d = fem.damping();
        let s = &self.core.state;
        let (x, v, a) = (&s.displacement, &s.velocity, &s.acceleration);
        let (w_i, w_f) = (eq.inertia, eq.force);
        let out = if perturbed {
            &mut drive.column
        } else {
            &mut drive.residual
        };
        for i in 0..n {
            drive.work[i] = w_i * a[i] + w_f * d.alpha * v[i];
        }
        let inertia = dot(&drive.mq[..n], &drive.work);
        fem.mass_times(&drive.work, out);
        fem.exact_forces(x, Some(v), &mut drive.exact.forces);
        let load = fem.load();
        for i in 0..n {
            out[i] += w_f * drive.exact.forces[i] + eq.mode * drive.mq[i] - w_f * load[i];
        }
        let crank =
            inertia + dot(&drive.q, &drive.mq) * eq.mode + w_f * dot(&drive.q, &drive.exact.forces)
                - w_f * torque
                - w_f * dot(&drive.q, fem.load_all());
        with_start_share(eq, out, crank, &drive.start_share, drive.start_share_crank)
    }

    /// The exact level's Jacobian blocks at the iterate in the core's state (Newmark
    /// coefficients `c0`, `c1`, the weights `w_i` and `w_f` of the end's inertia and other
    /// forces): the elastic block A = (w_i c0 + w_f c1 alpha) M + w_f (1 + c1 beta) K_T(x)
    /// factored into the drive's `matrix` (the damping's tangent taken as beta K_T, as in the
    /// angle drive's exact step; where K_T(x) is not positive definite, K_T(0) = K(theta)),
    /// the crank row's gradient in u, (w_i c0 + w_f c1 alpha) (M q)_f + w_f (1 + c1 beta)
    /// (K_T q)_f, into `row`, and the column shift of the change of unknowns along the
    /// rigid-body mode, w_i c0 (M q)_f - A q_f, into `shift`; returns its crank entry
    /// w_i c0 q^T M q - row . q_f, or `None` if no tangent factors.
    fn exact_jacobian(&mut self, [c0, c1]: [f64; 2], [w_i, w_f]: [f64; 2]) -> Option<f64> {
        let n = self.core.fem.free_dofs();
        let fem = &self.core.fem;
        let drive = &mut self.drive;
        let d = fem.damping();
        let (mass, stiffness) = (w_i * c0 + w_f * c1 * d.alpha, w_f * (1.0 + c1 * d.beta));
        drive.work.copy_from_slice(&self.core.state.displacement);
        fem.assemble_exact_tangent(mass, stiffness, &drive.work, &mut drive.matrix);
        if drive.matrix.factor().is_err() {
            drive.work.iter_mut().for_each(|x| *x = 0.0);
            fem.assemble_exact_tangent(mass, stiffness, &drive.work, &mut drive.matrix);
            drive.matrix.factor().ok()?;
        }
        let e = &mut drive.exact;
        e.mode[..n].copy_from_slice(&drive.q[..n]);
        e.mode[n..].iter_mut().for_each(|m| *m = 0.0);
        fem.exact_tangent_times_all(
            &drive.work,
            [&drive.q, &e.mode],
            [&mut e.tangent_q, &mut e.tangent_mode],
        );
        drive.mode.copy_from_slice(&drive.q[..n]);
        for i in 0..n {
            drive.row[i] = mass * drive.mq[i] + stiffness * e.tangent_q[i];
            drive.work2[i] = mass * drive.mode[i];
        }
        fem.mass_times(&drive.work2, &mut drive.shift);
        for i in 0..n {
            drive.shift[i] =
                w_i * c0 * drive.mq[i] - drive.shift[i] - stiffness * e.tangent_mode[i];
        }
        Some(w_i * c0 * dot(&drive.q, &drive.mq) - dot(&drive.row, &drive.mode))
    }

    /// Attempts one step of `h` \[s\] at the exact level: Newton's method on (u, phi) as
    /// [`Simulation::newton_step`], with the exact residual and tangent and the exact step's
    /// convergence rule for the elastic correction (relative 1e-10 of the largest
    /// displacement, or of the round-off floor of the exact kernel). Returns whether it
    /// converged; if not (no convergence in [`MAX_ITERATIONS`], an iterate turning the crank
    /// by more than [`MAX_ANGLE_PER_STEP`], a non-finite correction, no tangent), the state is
    /// back at the step's start.
    fn exact_newton_step(&mut self, h: f64, torque: f64) -> Result<bool, SimulationError> {
        let n = self.core.fem.free_dofs();
        let scheme = self.drive.scheme;
        let coefficients = newmark_coefficients(scheme.beta, scheme.gamma, h);
        let [c0, c1, c2, c3, c4, c5] = coefficients;
        let weights = [1.0 - scheme.alpha_m, 1.0 - scheme.alpha_f];
        let start = self.core.crank;
        let mut start_state = std::mem::take(&mut self.drive.start_buffer);
        copy_state(&self.core.state, &mut start_state);
        self.drive.torque = torque;
        let theta_a = c2 * start.speed + c3 * start.acceleration;
        let theta_v = c4 * start.speed + c5 * start.acceleration;
        // Predictor (module docs).
        let mut phi = self.drive.predict(h, start, &start_state);
        // The elastic correction's floor: the exact kernel's round-off.
        let floor = ROUND_OFF_LENGTHS * self.core.fem.length_scale();
        let start_size = start_state
            .displacement
            .iter()
            .fold(floor, |m, x| m.max(x.abs()));
        let mut converged = false;
        let mut refresh = true;
        let mut schur = 0.0;
        let mut last_change = f64::INFINITY;
        let mut iterations = 0;
        let mut configured: Option<f64> = None;
        while iterations < MAX_ITERATIONS {
            iterations += 1;
            let theta = start.angle + phi;
            let crank = CrankMotion {
                angle: theta,
                speed: c1 * phi - theta_v,
                acceleration: 0.0,
            };
            configured = None;
            if self.configure(crank).is_err() {
                break;
            }
            configured = Some(theta);
            self.set_iterate(&start_state, &coefficients);
            let equations = scheme.step(c0 * phi - theta_a);
            let r = self.exact_residual(equations, torque, false);
            if refresh {
                let Some(shift_tt) = self.exact_jacobian([c0, c1], weights) else {
                    break;
                };
                configured = None;
                let Some(s) = self.angle_column(
                    theta,
                    phi,
                    [c1, theta_v],
                    equations,
                    torque,
                    r,
                    shift_tt,
                    true,
                ) else {
                    break;
                };
                schur = s;
            }
            self.drive.rhs.copy_from_slice(&self.drive.residual);
            self.drive.matrix.solve_in_place(&mut self.drive.rhs);
            let d_phi = -(r - dot(&self.drive.row, &self.drive.rhs)) / schur;
            // A non-finite entry anywhere fails the attempt (f64::max would drop a NaN).
            let mut finite = d_phi.is_finite();
            let mut change = 0.0f64;
            let mut size = start_size;
            for i in 0..n {
                let du = -self.drive.rhs[i] - self.drive.column[i] * d_phi;
                finite &= du.is_finite();
                self.drive.increment[i] += du;
                change = change.max(du.abs());
                size = size.max((start_state.displacement[i] + self.drive.increment[i]).abs());
            }
            phi += d_phi;
            if !(finite && phi.is_finite()) || phi.abs() > MAX_ANGLE_PER_STEP {
                break;
            }
            let angle_scale = (start.angle + phi).abs().max(1.0);
            let tolerance = EXACT_STEP_TOLERANCE * size;
            if d_phi.abs() <= ANGLE_TOLERANCE * angle_scale && change <= tolerance {
                converged = true;
                break;
            }
            let measure = (d_phi.abs() / angle_scale / ANGLE_TOLERANCE).max(change / tolerance);
            refresh = measure > REFRESH_CONTRACTION * last_change;
            last_change = measure;
        }
        self.drive.iterations += iterations;
        self.end_step(
            h,
            start,
            start_state,
            phi,
            &coefficients,
            converged.then_some(configured),
        )
    }

    /// The exact level's augmented mass system for (delta'', theta'') at the current
    /// configuration (configured with theta'' = 0) and elastic displacement/velocity:
    /// M_ff delta'' + (M q)_f theta'' = (P - M a0)_f - alpha M v - (f + f_d)_f and
    /// (M q)_f . delta'' + q^T M q theta'' = tau + q . (P - M a0) - alpha (M q)_f . v
    /// - q . (f + f_d); sets delta'' and returns theta'' [rad/s^2].
    fn exact_consistent_accelerations(&mut self) -> f64 {
        let n = self.core.fem.free_dofs();
        let fem = &self.core.fem;
        let drive = &mut self.drive;
        let d = fem.damping();
        let (x, v) = (&self.core.state.displacement, &self.core.state.velocity);
        fem.exact_forces(x, Some(v), &mut drive.exact.forces);
        fem.mass_times(v, &mut drive.work);
        let load = fem.load();
        for i in 0..n {
            drive.rhs[i] = load[i] - drive.exact.forces[i] - d.alpha * drive.work[i];
        }
        let mq_f = &drive.mq[..n];
        let s = drive.torque + dot(&drive.q, fem.load_all())
            - dot(&drive.q, &drive.exact.forces)
            - d.alpha * dot(mq_f, v);
        let m_qq = dot(&drive.q, &drive.mq);
        drive.border.copy_from_slice(mq_f);
        drive.mass_factor.solve_in_place(&mut drive.rhs);
        drive.mass_factor.solve_in_place(&mut drive.border);
        let schur = m_qq - dot(mq_f, &drive.border);
        drive.smooth_crank = schur >= SMOOTH_CRANK_SHARE * m_qq;
        let theta2 = (s - dot(mq_f, &drive.rhs)) / schur;
        for i in 0..n {
            self.core.state.acceleration[i] = drive.rhs[i] - theta2 * drive.border[i];
        }
        theta2
    }
}
