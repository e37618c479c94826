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
//! change of kinetic plus strain energy plus the damping work. Both unknowns are integrated with Newmark's
//! average acceleration; within a step the configuration-dependent coefficients (K, q, M q,
//! a0) are re-evaluated at the latest iterate of the crank angle until it changes by less than
//! [`ANGLE_TOLERANCE`], and the linear system at fixed coefficients is solved exactly by block
//! elimination (two solves with the skyline factor of the elastic effective matrix).
//!
//! Neglected, as in the angle-driven model: second-order coupling of the elastic
//! displacements into the rigid kinematics (the configuration is the rigid one), and
//! gyroscopic/centrifugal terms of the elastic motion (absent in the global-coordinate
//! formulation). The input torque is held constant over each step.

// The step kernels index several vectors of the same length in lockstep.
#![allow(clippy::needless_range_loop)]

use super::core::Core;
use super::{
    AngleDrivenSimulation, Drive, DriveInputs, ModelOptions, Simulation, SimulationError, Start,
    check_crank_motion, check_finite, substeps,
};
use crate::fem::assembly::FemError;
use crate::fem::integrator::{ElasticState, newmark_coefficients};
use crate::fem::skyline::SkylineMatrix;
use crate::motion::{CrankMotion, LinkMotion};

/// Largest change of the crank angle between two iterations of a step at convergence [rad].
pub const ANGLE_TOLERANCE: f64 = 1e-12;
/// Largest relative change of the elastic displacement between two iterations of a step at
/// convergence.
pub const DISPLACEMENT_TOLERANCE: f64 = 1e-9;
/// Iterations allowed per step.
pub const MAX_ITERATIONS: usize = 60;
/// An iterate that turns the crank further than this in one step is a failed step [rad].
pub const MAX_ANGLE_PER_STEP: f64 = 1.0;

/// The torque drive: the input torque and the data of the augmented system.
#[derive(Debug, Clone)]
pub struct TorqueDrive {
    /// The input torque of the current step [N m].
    torque: f64,
    /// Iterations the last step needed.
    iterations: usize,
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
    /// The part of a step's elastic right-hand side that is fixed during its iterations.
    fixed: Vec<f64>,
    /// Gradient of the damping's pull with respect to the elastic velocity.
    gradient: Vec<f64>,
    work: Vec<f64>,
    work2: Vec<f64>,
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

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Drive for TorqueDrive {
    const NAME: &'static str = "torque";

    fn new(core: &Core) -> Result<Self, SimulationError> {
        let fem = &core.fem;
        let n = fem.free_dofs();
        let total = fem.total_dofs();
        let links = core.motions.len();
        let mut mass_factor = fem.mass().clone();
        mass_factor.factor().map_err(FemError::from)?;
        Ok(TorqueDrive {
            torque: 0.0,
            iterations: 0,
            matrix: fem.mass().clone(),
            mass_factor,
            unit: vec![LinkMotion::default(); links],
            q: vec![0.0; total],
            mq: vec![0.0; total],
            kq: vec![0.0; total],
            rhs: vec![0.0; n],
            border: vec![0.0; n],
            start_buffer: ElasticState::zeros(n),
            fixed: vec![0.0; n],
            gradient: vec![0.0; n],
            work: vec![0.0; n],
            work2: vec![0.0; n],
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
        core.fem.set_configuration(&core.motions)?;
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
                    "initial state: crank angle {:.6} rad, speed {:.6} rad/s, input torque {:.6} N m, kineto-static deflection, no elastic velocity",
                    crank.angle, crank.speed, torque
                ))
            }
            Start::Periodic {
                steps_per_revolution: steps,
            } => {
                sim.start_periodic(crank.angle, crank.speed, torque, steps)?;
                Ok(format!(
                    "initial state: periodic steady state of the angle-driven model at {:.6} rad/s ({steps} steps per revolution), input torque {:.6} N m",
                    crank.speed, torque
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

    fn saved_values(&self) -> Vec<f64> {
        vec![self.torque]
    }

    fn restore_values(&mut self, values: &[f64]) -> Result<(), SimulationError> {
        match values {
            [torque] => {
                self.torque = *torque;
                Ok(())
            }
            _ => Err(SimulationError::InvalidState(format!(
                "the torque drive saves 1 value (the input torque), the state has {}",
                values.len()
            ))),
        }
    }
}

impl Simulation<TorqueDrive> {
    /// The input torque of the current step [N m].
    pub fn torque(&self) -> f64 {
        self.drive.torque
    }

    /// Iterations the last step needed.
    pub fn last_iterations(&self) -> usize {
        self.drive.iterations
    }

    /// Rigid generalized inertia I(theta) = q^T M q at the current angle [kg m^2].
    pub fn generalized_inertia(&self) -> f64 {
        dot(&self.drive.q, &self.drive.mq)
    }

    /// Solves the augmented mass system for (delta'', theta'') at the current configuration
    /// (configured with theta'' = 0) and elastic displacement/velocity; returns theta''.
    fn consistent_accelerations(&mut self) -> Result<f64, SimulationError> {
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
        let s = self.drive.torque + dot(&self.drive.q, self.core.fem.load_all())
            - self
                .core
                .fem
                .strain_energy_mode_derivative(x, &self.core.rates)
            - self.core.fem.damping_mode_force(x, v, &self.core.rates)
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
        self.reset_ledger();
        Ok(())
    }

    /// Starts at crank angle `angle` [rad] and speed `speed` [rad/s] under input torque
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
        self.core
            .fem
            .kineto_static(&mut self.core.state.displacement)?;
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
    /// `speed` [rad/s] (`steps` per revolution), under the input torque `torque` [N m].
    pub fn start_periodic(
        &mut self,
        angle: f64,
        speed: f64,
        torque: f64,
        steps: usize,
    ) -> Result<(), SimulationError> {
        let mut driven = AngleDrivenSimulation::new(
            self.core.mechanism.clone(),
            ModelOptions {
                geometric_stiffening: self.core.fem.options().geometric_stiffening,
                shear_integration: self.core.fem.options().shear_integration,
                ..Default::default()
            },
        )?;
        driven.start_periodic(angle, speed, steps)?;
        driven.warn_if_unstable(speed, steps);
        let s = driven.state().clone();
        self.start_from(angle, speed, torque, &s.displacement, &s.velocity)?;
        let warnings = driven.core.take_warnings();
        self.core.warnings.extend(warnings);
        Ok(())
    }

    /// One step of `h` [s] under the input torque `torque` [N m] (held over the step).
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
        let n = self.core.fem.free_dofs();
        // Average acceleration (beta = 1/4, gamma = 1/2).
        let [c0, c1, c2, c3, c4, c5] = newmark_coefficients(0.25, 0.5, h);
        let start = self.core.crank;
        // The state at the start of the step, in a buffer kept between steps (no allocation).
        let mut start_state = std::mem::take(&mut self.drive.start_buffer);
        copy_state(&self.core.state, &mut start_state);
        let theta_a = c0 * start.angle + c2 * start.speed + c3 * start.acceleration;
        let theta_v = c1 * start.angle + c4 * start.speed + c5 * start.acceleration;
        // Predictor: constant acceleration.
        let mut theta = start.angle + h * start.speed + 0.5 * h * h * start.acceleration;
        self.drive.torque = torque;
        // theta -> G(theta): the angle the linear system gives with the coefficients at theta;
        // its fixed point is found with secant steps (plain substitution is slow or unstable
        // when the crank's own inertia is small against the load's).
        let mut converged = false;
        let mut iterations = 0;
        let mut previous: Option<(f64, f64)> = None;
        while iterations < MAX_ITERATIONS {
            iterations += 1;
            let crank = CrankMotion {
                angle: theta,
                speed: c1 * theta - theta_v,
                acceleration: 0.0,
            };
            if self.configure(crank).is_err() {
                break;
            }
            let d = self.core.fem.damping();
            let x0 = &start_state.displacement;
            let v0 = &start_state.velocity;
            let a0 = &start_state.acceleration;
            // Elastic effective matrix and right-hand side (as in the angle-driven Newmark step).
            self.core
                .fem
                .assemble(c0 + c1 * d.alpha, 1.0 + c1 * d.beta, &mut self.drive.matrix);
            self.drive.matrix.factor().map_err(FemError::from)?;
            // The part of the elastic right-hand side that does not depend on the iterate.
            for i in 0..n {
                let dv = c1 * x0[i] + c4 * v0[i] + c5 * a0[i];
                self.drive.work[i] = c0 * x0[i] + c2 * v0[i] + c3 * a0[i] + d.alpha * dv;
                self.drive.work2[i] = d.beta * dv;
            }
            self.core
                .fem
                .mass_times(&self.drive.work, &mut self.drive.fixed);
            self.core
                .fem
                .stiffness_times(&self.drive.work2, &mut self.drive.border);
            let load = self.core.fem.load();
            for i in 0..n {
                self.drive.fixed[i] += self.drive.border[i] + load[i] + self.drive.mq[i] * theta_a;
            }
            // Crank row: g . delta + c0 m_qq theta = s.
            let m_qq = dot(&self.drive.q, &self.drive.mq);
            let mut s_fixed =
                torque + dot(&self.drive.q, self.core.fem.load_all()) + m_qq * theta_a;
            for i in 0..n {
                let da = c0 * x0[i] + c2 * v0[i] + c3 * a0[i];
                let dv = c1 * x0[i] + c4 * v0[i] + c5 * a0[i];
                s_fixed += self.drive.mq[i] * (da + d.alpha * dv) + d.beta * self.drive.kq[i] * dv;
            }
            let gain_m = c0 + c1 * d.alpha;
            let gain_k = 1.0 + c1 * d.beta;
            for i in 0..n {
                self.drive.border[i] = c0 * self.drive.mq[i];
            }
            self.drive.matrix.solve_in_place(&mut self.drive.border);
            let g_dot = |mq: &[f64], kq: &[f64], v: &[f64]| -> f64 {
                (0..n)
                    .map(|i| (gain_m * mq[i] + gain_k * kq[i]) * v[i])
                    .sum()
            };
            // At these coefficients, converge the terms that depend on the elastic iterate:
            // the co-rotation part of the objective damping (beta G delta) and the strain
            // energy's and damping's pulls on the crank.
            let mut new_theta = theta;
            let mut inner_converged = false;
            let mut last_change = f64::INFINITY;
            for _ in 0..MAX_ITERATIONS {
                for i in 0..n {
                    let dx = self.core.state.displacement[i] - x0[i];
                    self.core.state.velocity[i] = c1 * dx - c4 * v0[i] - c5 * a0[i];
                }
                self.drive.rhs.copy_from_slice(&self.drive.fixed);
                if d.beta != 0.0 {
                    self.core
                        .fem
                        .corotation_times(&self.core.state.displacement, &mut self.drive.work);
                    for i in 0..n {
                        self.drive.rhs[i] += d.beta * self.drive.work[i];
                    }
                }
                // The damping's pull is linear in the elastic velocity v = c1 delta + ...:
                // that part is implicit (its gradient joins the crank row), the rest lags.
                let pull = self
                    .core
                    .fem
                    .strain_energy_mode_derivative(&self.core.state.displacement, &self.core.rates)
                    + self.core.fem.damping_mode_force(
                        &self.core.state.displacement,
                        &self.core.state.velocity,
                        &self.core.rates,
                    );
                self.core.fem.damping_mode_force_gradient(
                    &self.core.state.displacement,
                    &self.core.rates,
                    &mut self.drive.gradient,
                );
                let implicit = c1 * dot(&self.drive.gradient, &self.core.state.displacement);
                self.drive.matrix.solve_in_place(&mut self.drive.rhs);
                let row = |v: &[f64]| {
                    g_dot(&self.drive.mq, &self.drive.kq, v) + c1 * dot(&self.drive.gradient, v)
                };
                new_theta = (s_fixed - pull + implicit - row(&self.drive.rhs))
                    / (c0 * m_qq - row(&self.drive.border));
                let mut change = 0.0f64;
                let mut size = 0.0f64;
                for i in 0..n {
                    let x = self.drive.rhs[i] - new_theta * self.drive.border[i];
                    change = change.max((x - self.core.state.displacement[i]).abs());
                    size = size.max(x.abs());
                    self.core.state.displacement[i] = x;
                }
                if !new_theta.is_finite() {
                    break;
                }
                // Converged, or stalled at round-off.
                if change <= DISPLACEMENT_TOLERANCE * size
                    || (change <= 1e3 * DISPLACEMENT_TOLERANCE * size && change >= last_change)
                {
                    inner_converged = true;
                    break;
                }
                last_change = change;
            }
            if !inner_converged {
                break;
            }
            let residual = new_theta - theta;

            if !new_theta.is_finite() || (new_theta - start.angle).abs() > MAX_ANGLE_PER_STEP {
                break;
            }
            if residual.abs() <= ANGLE_TOLERANCE * new_theta.abs().max(1.0) {
                theta = new_theta;
                converged = true;
                break;
            }
            let next = match previous {
                Some((theta_p, residual_p)) if residual != residual_p => {
                    theta - residual * (theta - theta_p) / (residual - residual_p)
                }
                _ => new_theta,
            };
            previous = Some((theta, residual));
            theta = next;
        }
        if !converged {
            copy_state(&start_state, &mut self.core.state);
            self.drive.start_buffer = start_state;
            self.configure(start)?;
            return Err(SimulationError::StepFailed {
                time: self.core.time,
                crank_angle: start.angle,
                crank_speed: start.speed,
                torque,
                reason: "the crank angle iteration of the step did not converge: the torque changed too much for the crank's own inertia (give drive.inertia, the rotor inertia of the drive, or reduce solver.max_step)",
            });
        }
        self.drive.iterations = iterations;
        let x0 = &start_state.displacement;
        let v0 = &start_state.velocity;
        let a0 = &start_state.acceleration;
        for i in 0..n {
            let dx = self.core.state.displacement[i] - x0[i];
            self.core.state.acceleration[i] = c0 * dx - c2 * v0[i] - c3 * a0[i];
            self.core.state.velocity[i] = c1 * dx - c4 * v0[i] - c5 * a0[i];
        }
        let crank = CrankMotion {
            angle: theta,
            speed: c1 * theta - theta_v,
            acceleration: c0 * theta - theta_a,
        };
        self.configure(crank)?;
        self.book_step(h)?;
        self.drive.start_buffer = start_state;
        Ok(())
    }

    /// Advances by `duration` [s] in equal sub-steps no longer than `max_step` [s], under the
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
