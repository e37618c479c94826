//! Torque-driven KED simulation: the crank angle is an unknown, driven by an input torque.
//! Knows nothing of FMI.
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

use crate::fem::assembly::{ElasticLinkage, FemError, FemOptions, ProbeResult};
use crate::fem::integrator::{ElasticState, newmark_coefficients};
use crate::fem::skyline::SkylineMatrix;
use crate::kinematics::Kinematics;
use crate::mechanism::{Damping, Mechanism};
use crate::model::{ModelError, ModelOptions, Simulation, check_finite, substeps};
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

/// Works since the start of a torque-driven run [J].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TorqueEnergy {
    /// Work of the input torque, integral of tau omega dt [J].
    pub input_work: f64,
    /// Work of the external loads (gravity) [J].
    pub external_work: f64,
    /// Work of the damping forces [J].
    pub damping_work: f64,
    /// Work against the elastic forces, integral of dU/dt = d(delta)^T K delta +
    /// omega dU/dtheta: the change of strain energy up to the time discretization [J].
    pub elastic_work: f64,
}

/// A torque-driven simulation.
#[derive(Debug, Clone)]
pub struct TorqueDrivenSimulation {
    mechanism: Mechanism,
    kinematics: Kinematics,
    fem: ElasticLinkage,
    matrix: SkylineMatrix,
    mass_factor: SkylineMatrix,
    state: ElasticState,
    crank: CrankMotion,
    torque: f64,
    time: f64,
    energy: TorqueEnergy,
    power: [f64; 4],
    iterations: usize,
    unit: Vec<LinkMotion>,
    motions: Vec<LinkMotion>,
    /// d phi / d theta of every link (angular velocities at unit crank speed).
    rates: Vec<f64>,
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
    probes: Vec<(usize, f64)>,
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
fn check_start(angle: f64, speed: f64, torque: f64) -> Result<(), ModelError> {
    check_finite([
        ("crank.angle0", angle),
        ("crank.speed0", speed),
        ("crank.torque", torque),
    ])
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl TorqueDrivenSimulation {
    /// Builds the model of a validated mechanism, at rest at the reference crank angle with
    /// zero input torque.
    pub fn new(mechanism: Mechanism, options: ModelOptions) -> Result<Self, ModelError> {
        mechanism.validate()?;
        let kinematics = Kinematics::new(mechanism.linkage())?;
        let fem = ElasticLinkage::new(
            &crate::fem::Mesh::from_mechanism(&mechanism),
            FemOptions {
                shear_integration: options.shear_integration,
                geometric_stiffening: options.geometric_stiffening,
            },
        )?;
        let n = fem.free_dofs();
        let total = fem.total_dofs();
        let links = mechanism.links.len();
        let probes = mechanism
            .probes
            .iter()
            .map(|p| {
                (
                    mechanism.link_index(&p.link).expect("validated"),
                    p.position,
                )
            })
            .collect();
        let mut sim = TorqueDrivenSimulation {
            matrix: fem.mass().clone(),
            mass_factor: fem.mass().clone(),
            kinematics,
            fem,
            state: ElasticState::zeros(n),
            crank: CrankMotion {
                angle: mechanism.driver.reference_angle,
                ..Default::default()
            },
            mechanism,
            torque: 0.0,
            time: 0.0,
            energy: TorqueEnergy::default(),
            power: [0.0; 4],
            iterations: 0,
            unit: vec![LinkMotion::default(); links],
            motions: vec![LinkMotion::default(); links],
            rates: vec![0.0; links],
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
            probes,
        };
        sim.mass_factor.factor().map_err(FemError::from)?;
        let angle = sim.crank.angle;
        sim.start_quasi_static(angle, 0.0, 0.0)?;
        Ok(sim)
    }

    /// The mechanism description.
    pub fn mechanism(&self) -> &Mechanism {
        &self.mechanism
    }

    /// Number of elastic dofs (the crank angle comes on top).
    pub fn dof_count(&self) -> usize {
        self.fem.free_dofs()
    }

    /// Crank angle [rad], speed [rad/s] and acceleration [rad/s^2].
    pub fn crank(&self) -> CrankMotion {
        self.crank
    }

    /// The input torque of the current step [N m].
    pub fn torque(&self) -> f64 {
        self.torque
    }

    /// Time since the start [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Works since the start.
    pub fn energy(&self) -> TorqueEnergy {
        self.energy
    }

    /// Iterations the last step needed.
    pub fn last_iterations(&self) -> usize {
        self.iterations
    }

    /// The elastic state.
    pub fn state(&self) -> &ElasticState {
        &self.state
    }

    /// Changes the Rayleigh damping during the run.
    pub fn set_damping(&mut self, damping: Damping) {
        self.mechanism.damping = damping;
        self.fem.set_damping(damping);
    }

    /// Kinematics at (angle, speed, acceleration): fem configured, q, M q, K q updated.
    fn configure(&mut self, crank: CrankMotion) -> Result<(), ModelError> {
        let unit = CrankMotion {
            angle: crank.angle,
            speed: 1.0,
            acceleration: 0.0,
        };
        self.kinematics.solve(&unit, &mut self.unit)?;
        scaled(
            &self.unit,
            crank.speed,
            crank.acceleration,
            &mut self.motions,
        );
        self.fem.set_configuration(&self.motions)?;
        self.fem.rigid_velocities(&self.unit, &mut self.q);
        for (r, u) in self.rates.iter_mut().zip(&self.unit) {
            *r = u.angular_velocity;
        }
        self.fem.mass_times_all(&self.q, &mut self.mq);
        self.fem.stiffness_times_all(&self.q, &mut self.kq);
        self.crank = crank;
        Ok(())
    }

    /// Solves the augmented mass system for (delta'', theta'') at the current configuration
    /// (configured with theta'' = 0) and elastic displacement/velocity; returns theta''.
    fn consistent_accelerations(&mut self) -> Result<f64, ModelError> {
        let n = self.fem.free_dofs();
        let d = self.fem.damping();
        // Elastic rows: F0 - C v - K x.
        for ((w, x), v) in self
            .work
            .iter_mut()
            .zip(&self.state.displacement)
            .zip(&self.state.velocity)
        {
            *w = x + d.beta * v;
        }
        self.fem.stiffness_times(&self.work, &mut self.work2);
        self.fem
            .mass()
            .mul_vec(&self.state.velocity, &mut self.work);
        let load = self.fem.load();
        for i in 0..n {
            self.rhs[i] = load[i] - self.work2[i] - d.alpha * self.work[i];
        }
        if d.beta != 0.0 {
            self.fem
                .corotation_times(&self.state.displacement, &mut self.work);
            for i in 0..n {
                self.rhs[i] += d.beta * self.work[i];
            }
        }
        // Crank row right-hand side.
        let mq_f = &self.mq[..n];
        let kq_f = &self.kq[..n];
        let x = &self.state.displacement;
        let v = &self.state.velocity;
        let s = self.torque + dot(&self.q, self.fem.load_all())
            - self.fem.strain_energy_mode_derivative(x, &self.rates)
            - self.fem.damping_mode_force(x, v, &self.rates)
            - d.alpha * dot(mq_f, v)
            - dot(kq_f, x)
            - d.beta * dot(kq_f, v);
        let m_qq = dot(&self.q, &self.mq);
        self.border.copy_from_slice(mq_f);
        self.mass_factor.solve_in_place(&mut self.rhs);
        self.mass_factor.solve_in_place(&mut self.border);
        let schur = m_qq - dot(mq_f, &self.border);
        let theta2 = (s - dot(mq_f, &self.rhs)) / schur;
        for i in 0..n {
            self.state.acceleration[i] = self.rhs[i] - theta2 * self.border[i];
        }
        Ok(theta2)
    }

    fn start_with(&mut self, angle: f64, speed: f64, torque: f64) -> Result<(), ModelError> {
        check_start(angle, speed, torque)?;
        self.torque = torque;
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
        self.time = 0.0;
        self.energy = TorqueEnergy::default();
        self.power = self.power_terms();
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
    ) -> Result<(), ModelError> {
        let n = self.fem.free_dofs();
        self.state = ElasticState::zeros(n);
        check_start(angle, speed, torque)?;
        // The rigid crank acceleration I theta'' = tau + q^T (P - M a0), then the kineto-static
        // deflection under the rigid motion with that acceleration.
        self.configure(CrankMotion {
            angle,
            speed,
            acceleration: 0.0,
        })?;
        let theta2 = (torque + dot(&self.q, self.fem.load_all())) / dot(&self.q, &self.mq);
        self.configure(CrankMotion {
            angle,
            speed,
            acceleration: theta2,
        })?;
        self.fem.kineto_static(&mut self.state.displacement)?;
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
    ) -> Result<(), ModelError> {
        let n = self.fem.free_dofs();
        if displacement.len() != n || velocity.len() != n {
            return Err(ModelError::InvalidState(format!(
                "expected {n} elastic dofs, got {} and {}",
                displacement.len(),
                velocity.len()
            )));
        }
        self.state = ElasticState::zeros(n);
        self.state.displacement.copy_from_slice(displacement);
        self.state.velocity.copy_from_slice(velocity);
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
    ) -> Result<(), ModelError> {
        let mut driven = Simulation::new(
            self.mechanism.clone(),
            ModelOptions {
                geometric_stiffening: self.fem.options().geometric_stiffening,
                shear_integration: self.fem.options().shear_integration,
                ..Default::default()
            },
        )?;
        driven.start_periodic(angle, speed, steps)?;
        let s = driven.state().clone();
        self.start_from(angle, speed, torque, &s.displacement, &s.velocity)
    }

    /// One step of `h` [s] under the input torque `torque` [N m] (held over the step).
    pub fn step(&mut self, h: f64, torque: f64) -> Result<(), ModelError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(ModelError::InvalidInput {
                name: "step",
                value: h,
                reason: "must be finite and greater than zero",
            });
        }
        if !torque.is_finite() {
            return Err(ModelError::InvalidInput {
                name: "crank.torque",
                value: torque,
                reason: "must be finite",
            });
        }
        let n = self.fem.free_dofs();
        // Average acceleration (beta = 1/4, gamma = 1/2).
        let [c0, c1, c2, c3, c4, c5] = newmark_coefficients(0.25, 0.5, h);
        let start = self.crank;
        // The state at the start of the step, in a buffer kept between steps (no allocation).
        let mut start_state = std::mem::take(&mut self.start_buffer);
        copy_state(&self.state, &mut start_state);
        let theta_a = c0 * start.angle + c2 * start.speed + c3 * start.acceleration;
        let theta_v = c1 * start.angle + c4 * start.speed + c5 * start.acceleration;
        // Predictor: constant acceleration.
        let mut theta = start.angle + h * start.speed + 0.5 * h * h * start.acceleration;
        self.torque = torque;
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
            let d = self.fem.damping();
            let x0 = &start_state.displacement;
            let v0 = &start_state.velocity;
            let a0 = &start_state.acceleration;
            // Elastic effective matrix and right-hand side (as in the angle-driven Newmark step).
            self.fem
                .assemble(c0 + c1 * d.alpha, 1.0 + c1 * d.beta, &mut self.matrix);
            self.matrix.factor().map_err(FemError::from)?;
            // The part of the elastic right-hand side that does not depend on the iterate.
            for i in 0..n {
                let dv = c1 * x0[i] + c4 * v0[i] + c5 * a0[i];
                self.work[i] = c0 * x0[i] + c2 * v0[i] + c3 * a0[i] + d.alpha * dv;
                self.work2[i] = d.beta * dv;
            }
            self.fem.mass_times(&self.work, &mut self.fixed);
            self.fem.stiffness_times(&self.work2, &mut self.border);
            let load = self.fem.load();
            for i in 0..n {
                self.fixed[i] += self.border[i] + load[i] + self.mq[i] * theta_a;
            }
            // Crank row: g . delta + c0 m_qq theta = s.
            let m_qq = dot(&self.q, &self.mq);
            let mut s_fixed = torque + dot(&self.q, self.fem.load_all()) + m_qq * theta_a;
            for i in 0..n {
                let da = c0 * x0[i] + c2 * v0[i] + c3 * a0[i];
                let dv = c1 * x0[i] + c4 * v0[i] + c5 * a0[i];
                s_fixed += self.mq[i] * (da + d.alpha * dv) + d.beta * self.kq[i] * dv;
            }
            let gain_m = c0 + c1 * d.alpha;
            let gain_k = 1.0 + c1 * d.beta;
            for i in 0..n {
                self.border[i] = c0 * self.mq[i];
            }
            self.matrix.solve_in_place(&mut self.border);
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
                    let dx = self.state.displacement[i] - x0[i];
                    self.state.velocity[i] = c1 * dx - c4 * v0[i] - c5 * a0[i];
                }
                self.rhs.copy_from_slice(&self.fixed);
                if d.beta != 0.0 {
                    self.fem
                        .corotation_times(&self.state.displacement, &mut self.work);
                    for i in 0..n {
                        self.rhs[i] += d.beta * self.work[i];
                    }
                }
                // The damping's pull is linear in the elastic velocity v = c1 delta + ...:
                // that part is implicit (its gradient joins the crank row), the rest lags.
                let pull = self
                    .fem
                    .strain_energy_mode_derivative(&self.state.displacement, &self.rates)
                    + self.fem.damping_mode_force(
                        &self.state.displacement,
                        &self.state.velocity,
                        &self.rates,
                    );
                self.fem.damping_mode_force_gradient(
                    &self.state.displacement,
                    &self.rates,
                    &mut self.gradient,
                );
                let implicit = c1 * dot(&self.gradient, &self.state.displacement);
                self.matrix.solve_in_place(&mut self.rhs);
                let row = |v: &[f64]| g_dot(&self.mq, &self.kq, v) + c1 * dot(&self.gradient, v);
                new_theta =
                    (s_fixed - pull + implicit - row(&self.rhs)) / (c0 * m_qq - row(&self.border));
                let mut change = 0.0f64;
                let mut size = 0.0f64;
                for i in 0..n {
                    let x = self.rhs[i] - new_theta * self.border[i];
                    change = change.max((x - self.state.displacement[i]).abs());
                    size = size.max(x.abs());
                    self.state.displacement[i] = x;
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
            copy_state(&start_state, &mut self.state);
            self.start_buffer = start_state;
            self.configure(start)?;
            return Err(ModelError::InvalidInput {
                name: "crank.torque",
                value: torque,
                reason: "the crank angle iteration of the step did not converge: the torque changed too much for the crank's own inertia (give drive.inertia, the rotor inertia of the drive, or reduce solver.max_step)",
            });
        }
        self.iterations = iterations;
        let x0 = &start_state.displacement;
        let v0 = &start_state.velocity;
        let a0 = &start_state.acceleration;
        for i in 0..n {
            let dx = self.state.displacement[i] - x0[i];
            self.state.acceleration[i] = c0 * dx - c2 * v0[i] - c3 * a0[i];
            self.state.velocity[i] = c1 * dx - c4 * v0[i] - c5 * a0[i];
        }
        let crank = CrankMotion {
            angle: theta,
            speed: c1 * theta - theta_v,
            acceleration: c0 * theta - theta_a,
        };
        self.configure(crank)?;
        self.time += h;
        let p = self.power_terms();
        let e = &mut self.energy;
        e.input_work += 0.5 * h * (self.power[0] + p[0]);
        e.external_work += 0.5 * h * (self.power[1] + p[1]);
        e.damping_work += 0.5 * h * (self.power[2] + p[2]);
        e.elastic_work += 0.5 * h * (self.power[3] + p[3]);
        self.power = p;
        self.start_buffer = start_state;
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
    ) -> Result<(), ModelError> {
        if !torque_rate.is_finite() {
            return Err(ModelError::InvalidInput {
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

    /// Power terms [input, external, damping, elastic] at the current state [W].
    fn power_terms(&self) -> [f64; 4] {
        let s = &self.state;
        [
            self.torque * self.crank.speed,
            self.fem.gravity_power(&s.velocity),
            self.fem.dissipation(&s.displacement, &s.velocity),
            self.fem.elastic_power(&s.displacement, &s.velocity)
                + self.crank.speed
                    * self
                        .fem
                        .strain_energy_mode_derivative(&s.displacement, &self.rates),
        ]
    }

    /// Outputs of probe `index` (mechanism order).
    pub fn probe(&self, index: usize) -> ProbeResult {
        let (link, position) = self.probes[index];
        self.fem.probe(link, position, &self.state.displacement)
    }

    /// Rigid plus elastic position of joint `joint` [m].
    pub fn joint_position(&self, joint: usize) -> [f64; 2] {
        let rigid = self.kinematics.joint_positions()[joint];
        let elastic = self.fem.joint_displacement(joint, &self.state.displacement);
        [rigid[0] + elastic[0], rigid[1] + elastic[1]]
    }

    /// Kinetic energy of the whole motion [J].
    pub fn kinetic_energy(&self) -> f64 {
        self.fem.kinetic_energy(&self.state.velocity)
    }

    /// Strain energy [J].
    pub fn strain_energy(&self) -> f64 {
        self.fem.strain_energy(&self.state.displacement)
    }

    /// Rigid generalized inertia I(theta) = q^T M q at the current angle [kg m^2].
    pub fn generalized_inertia(&self) -> f64 {
        dot(&self.q, &self.mq)
    }

    /// The dynamic state as bytes (bit-exact).
    pub fn snapshot(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(b"KEDTRQ01");
        let (angle, positions) = self.kinematics.configuration();
        let mut put = |v: f64| out.extend_from_slice(&v.to_le_bytes());
        for v in [
            self.time,
            self.crank.angle,
            self.crank.speed,
            self.crank.acceleration,
            self.torque,
            angle,
            self.energy.input_work,
            self.energy.external_work,
            self.energy.damping_work,
            self.energy.elastic_work,
        ] {
            put(v);
        }
        for v in self.power {
            put(v);
        }
        out.extend_from_slice(&(positions.len() as u64).to_le_bytes());
        out.extend_from_slice(&(self.state.len() as u64).to_le_bytes());
        for v in positions
            .iter()
            .chain(&self.state.displacement)
            .chain(&self.state.velocity)
            .chain(&self.state.acceleration)
        {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out
    }

    /// Restores a [`TorqueDrivenSimulation::snapshot`] of the same model.
    pub fn restore(&mut self, bytes: &[u8]) -> Result<(), ModelError> {
        let bad = |what: &str| ModelError::InvalidState(what.to_string());
        if bytes.len() < 8 || &bytes[..8] != b"KEDTRQ01" {
            return Err(bad("not a torque-driven simulation state"));
        }
        let words: Vec<[u8; 8]> = bytes[8..]
            .chunks(8)
            .map(|c| <[u8; 8]>::try_from(c).map_err(|_| bad("truncated")))
            .collect::<Result<_, _>>()?;
        if words.len() < 16 {
            return Err(bad("truncated"));
        }
        let f = |i: usize| f64::from_le_bytes(words[i]);
        let positions_len = u64::from_le_bytes(words[14]) as usize;
        let n = u64::from_le_bytes(words[15]) as usize;
        let (_, expected) = self.kinematics.configuration();
        if positions_len != expected.len() || n != self.state.len() {
            return Err(bad("the state belongs to a model of another size"));
        }
        if words.len() != 16 + positions_len + 3 * n {
            return Err(bad("wrong length"));
        }
        let values: Vec<f64> = (0..words.len()).map(f).collect();
        if values[..14]
            .iter()
            .chain(&values[16..])
            .any(|v| !v.is_finite())
        {
            return Err(bad("non-finite values"));
        }
        let positions = &values[16..16 + positions_len];
        let mut candidate = self.clone();
        candidate
            .kinematics
            .set_configuration(values[5], positions)?;
        let base = 16 + positions_len;
        candidate
            .state
            .displacement
            .copy_from_slice(&values[base..base + n]);
        candidate
            .state
            .velocity
            .copy_from_slice(&values[base + n..base + 2 * n]);
        candidate
            .state
            .acceleration
            .copy_from_slice(&values[base + 2 * n..base + 3 * n]);
        candidate.torque = values[4];
        candidate.configure(CrankMotion {
            angle: values[1],
            speed: values[2],
            acceleration: values[3],
        })?;
        candidate
            .kinematics
            .set_configuration(values[5], positions)?;
        candidate.time = values[0];
        candidate.energy = TorqueEnergy {
            input_work: values[6],
            external_work: values[7],
            damping_work: values[8],
            elastic_work: values[9],
        };
        candidate.power = [values[10], values[11], values[12], values[13]];
        *self = candidate;
        Ok(())
    }
}
