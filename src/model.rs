//! The KED simulation of a mechanism: rigid kinematics + elastic finite-element model + time
//! integration, driven by a prescribed crank motion. Knows nothing of FMI.
//!
//! Over a step of length `h` from a crank state (angle, speed, acceleration) the crank follows
//! angle + speed t + acceleration t^2 / 2; the step is cut into equal sub-steps no longer than
//! the maximum step so that any communication step is reached exactly.
//!
//! Energy bookkeeping (all dofs, w = d(R0) + d(delta) the total nodal velocity): the power
//! identity of the equation of motion is
//! `tau omega + P.w = dE_kin/dt + w^T C d(delta) + w^T K delta`, integrated with the
//! trapezoidal rule into driver work, external work, damping work and elastic work
//! (w^T K delta = d(delta)^T K delta without geometric stiffness, since K d(R0) = 0).
//!
//! The elastic work is not the change of the strain energy U = 1/2 delta^T K delta: with
//! K(theta) = T K0 T^T changing along the motion, d(delta)^T K delta = dU/dt -
//! 1/2 delta^T dK/dt delta. The second term is of second order in delta, as are U and the
//! damping work, and it is not small: over a revolution of the benchmark's periodic state at
//! 600 rpm (beta = 1.4e-4 s) it feeds 783 J into the elastic motion while the damping
//! dissipates 778 J and the driver's work is -6 J. The linear model's driving torque (the
//! reaction at the crank) omits the matching second-order term, so its mean over a revolution
//! does not pay for the dissipation. Most of that damping work (all but about 75 J) is the
//! Rayleigh term beta K(theta) acting on the part of d(delta) that only turns a deformed link
//! with its rigid rotation (no strain rate in the link's frame).

use crate::fem::assembly::{ElasticLinkage, FemError, FemOptions, ProbeResult};
use crate::fem::element::ShearIntegration;
use crate::fem::integrator::{ElasticState, Integrator, IntegratorKind};
use crate::fem::mesh::DRIVEN_ROTATION;
use crate::fem::modes::{Mode, natural_modes};
use crate::fem::steady::{
    PeriodicOptions, SteadyStateError, floquet_multipliers, periodic_steady_state,
};
use crate::kinematics::{Kinematics, KinematicsError};
use crate::mechanism::{Mechanism, MechanismError};
use crate::motion::{CrankMotion, LinkMotion};
use nalgebra::Complex;

/// Errors of the simulation, each naming the value that was wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Mechanism(#[from] MechanismError),
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    #[error(transparent)]
    Fem(#[from] FemError),
    #[error(transparent)]
    SteadyState(#[from] SteadyStateError),
    #[error("{name} = {value} is invalid: {reason}")]
    InvalidInput {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("no probe named '{0}'")]
    UnknownProbe(String),
    #[error("state data is invalid: {0}")]
    InvalidState(String),
}

/// Options of the simulation beyond the mechanism description.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModelOptions {
    pub integrator: IntegratorKind,
    pub shear_integration: ShearIntegration,
    /// Add the geometric stiffness of the kineto-static axial forces.
    pub geometric_stiffening: bool,
}

/// Accumulated works since the start [J].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyAccount {
    /// Work of the driving torque, integral of tau omega dt [J].
    pub driver_work: f64,
    /// Work of the external loads (gravity), integral of P.w dt [J].
    pub external_work: f64,
    /// Work dissipated by the damping, integral of the dissipation (objective beta part:
    /// beta on the links' rates of deformation) [J].
    pub damping_work: f64,
    /// Work against the elastic forces, integral of dU/dt = w^T K delta + omega dU/dtheta
    /// [J]: the change of strain energy U = 1/2 delta^T K delta up to the time
    /// discretization (see the module documentation).
    pub elastic_work: f64,
}

/// Summary of a periodic steady-state solve.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicReport {
    /// Marches over one period used by the shooting solver.
    pub marches: usize,
    /// Relative periodicity residual reached.
    pub residual: f64,
}

/// One row of a revolution table.
#[derive(Debug, Clone, PartialEq)]
pub struct RevolutionSample {
    /// Crank angle [rad].
    pub crank_angle: f64,
    /// Driving torque [N m].
    pub crank_torque: f64,
    /// Probe outputs in the mechanism's probe order.
    pub probes: Vec<ProbeResult>,
}

/// A running simulation.
#[derive(Debug, Clone)]
pub struct Simulation {
    mechanism: Mechanism,
    options: ModelOptions,
    kinematics: Kinematics,
    fem: ElasticLinkage,
    integrator: Integrator,
    state: ElasticState,
    motions: Vec<LinkMotion>,
    crank: CrankMotion,
    time: f64,
    energy: EnergyAccount,
    power: [f64; 4],
    initial_kinetic: f64,
    probes: Vec<(usize, f64)>,
    /// d phi / d theta of every link at the current configuration.
    rates: Vec<f64>,
}

const STATE_MAGIC: &[u8; 8] = b"KEDSIM01";

impl Simulation {
    /// Builds the model of a validated mechanism, at rest at the reference crank angle.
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
        let integrator = Integrator::new(&fem, options.integrator);
        let n = fem.free_dofs();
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
        let mut sim = Simulation {
            motions: vec![LinkMotion::default(); mechanism.links.len()],
            crank: CrankMotion {
                angle: mechanism.driver.reference_angle,
                ..Default::default()
            },
            mechanism,
            options,
            kinematics,
            fem,
            integrator,
            state: ElasticState::zeros(n),
            time: 0.0,
            energy: EnergyAccount::default(),
            power: [0.0; 4],
            initial_kinetic: 0.0,
            probes,
            rates: Vec::new(),
        };
        let crank = sim.crank;
        sim.start_quasi_static(crank)?;
        Ok(sim)
    }

    /// The mechanism description.
    pub fn mechanism(&self) -> &Mechanism {
        &self.mechanism
    }

    /// The options.
    pub fn options(&self) -> ModelOptions {
        self.options
    }

    /// The elastic model.
    pub fn fem(&self) -> &ElasticLinkage {
        &self.fem
    }

    /// Number of free elastic dofs (generalized coordinates).
    pub fn dof_count(&self) -> usize {
        self.fem.free_dofs()
    }

    /// Simulated time since the start [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Crank motion at the current time.
    pub fn crank(&self) -> CrankMotion {
        self.crank
    }

    /// The elastic state.
    pub fn state(&self) -> &ElasticState {
        &self.state
    }

    /// Works since the start.
    pub fn energy(&self) -> EnergyAccount {
        self.energy
    }

    /// Changes the Rayleigh damping during the run.
    pub fn set_damping(&mut self, damping: crate::mechanism::Damping) {
        self.mechanism.damping = damping;
        self.fem.set_damping(damping);
    }

    /// Kinetic energy at the start (of the current run) [J].
    pub fn initial_kinetic_energy(&self) -> f64 {
        self.initial_kinetic
    }

    fn check_crank(crank: &CrankMotion) -> Result<(), ModelError> {
        check_finite([
            ("crank.angle", crank.angle),
            ("crank.speed", crank.speed),
            ("crank.acceleration", crank.acceleration),
        ])
    }

    fn configure(&mut self, crank: CrankMotion) -> Result<(), ModelError> {
        self.kinematics.solve(&crank, &mut self.motions)?;
        self.fem.set_configuration(&self.motions)?;
        self.crank = crank;
        self.update_rates()
    }

    /// d phi / d theta of every link: the angular velocities per unit crank speed (the
    /// velocity problem is linear in the crank speed; at rest it is solved at unit speed).
    fn update_rates(&mut self) -> Result<(), ModelError> {
        let speed = self.crank.speed;
        self.rates.resize(self.motions.len(), 0.0);
        if speed != 0.0 {
            for (r, m) in self.rates.iter_mut().zip(&self.motions) {
                *r = m.angular_velocity / speed;
            }
        } else {
            let mut unit = self.motions.clone();
            let mut kinematics = self.kinematics.clone();
            kinematics.solve(
                &CrankMotion {
                    speed: 1.0,
                    acceleration: 0.0,
                    ..self.crank
                },
                &mut unit,
            )?;
            for (r, m) in self.rates.iter_mut().zip(&unit) {
                *r = m.angular_velocity;
            }
        }
        Ok(())
    }

    fn reset_account(&mut self) {
        self.time = 0.0;
        self.energy = EnergyAccount::default();
        self.power = self.power_terms();
        self.initial_kinetic = self.kinetic_energy();
    }

    /// Starts at crank motion `crank` with the quasi-static deflection
    /// [K + K_G] delta = P - M d2(R0) (K_G with geometric stiffening only) and the elastic
    /// velocity with which that deflection moves along with the crank,
    /// omega d(delta)/d(theta) (central differences of the quasi-static deflection): the
    /// state the links would follow if they had no inertia of their own. At rest (speed 0)
    /// this is the exact equilibrium. Resets time and energies.
    pub fn start_quasi_static(&mut self, crank: CrankMotion) -> Result<(), ModelError> {
        Self::check_crank(&crank)?;
        self.configure(crank)?;
        let n = self.fem.free_dofs();
        self.state = ElasticState::zeros(n);
        self.fem.static_response(&mut self.state.displacement)?;
        if crank.speed != 0.0 {
            let step = 1e-5;
            let mut kinematics = self.kinematics.clone();
            let mut motions = self.motions.clone();
            let mut ahead = vec![0.0; n];
            let mut behind = vec![0.0; n];
            for (sign, out) in [(1.0, &mut ahead), (-1.0, &mut behind)] {
                kinematics.solve(
                    &CrankMotion {
                        angle: crank.angle + sign * step,
                        ..crank
                    },
                    &mut motions,
                )?;
                self.fem.set_configuration(&motions)?;
                self.fem.static_response(out)?;
            }
            self.fem.set_configuration(&self.motions)?;
            for ((v, a), b) in self.state.velocity.iter_mut().zip(&ahead).zip(&behind) {
                *v = crank.speed * (a - b) / (2.0 * step);
            }
        }
        self.integrator
            .initialize(&self.fem, self.fem.load(), &mut self.state)?;
        self.reset_account();
        Ok(())
    }

    /// Rigid motions over one revolution at constant `speed` from `angle`, `steps` samples.
    fn revolution_motions(
        &self,
        angle: f64,
        speed: f64,
        steps: usize,
    ) -> Result<Vec<Vec<LinkMotion>>, ModelError> {
        let direction = if speed < 0.0 { -1.0 } else { 1.0 };
        let mut out = Vec::with_capacity(steps);
        let mut motions = self.motions.clone();
        // On a copy: the simulation's own kinematic state (and so its continuation) is kept.
        let mut kinematics = self.kinematics.clone();
        for k in 0..steps {
            let crank = CrankMotion {
                angle: angle + direction * 2.0 * std::f64::consts::PI * k as f64 / steps as f64,
                speed,
                acceleration: 0.0,
            };
            kinematics.solve(&crank, &mut motions)?;
            out.push(motions.clone());
        }
        Ok(out)
    }

    fn check_revolution(speed: f64, steps: usize) -> Result<(), ModelError> {
        if !(speed.is_finite() && speed != 0.0) {
            return Err(ModelError::InvalidInput {
                name: "crank.speed",
                value: speed,
                reason: "a periodic steady state needs a finite, nonzero crank speed",
            });
        }
        if steps < 8 {
            return Err(ModelError::InvalidInput {
                name: "steps_per_revolution",
                value: steps as f64,
                reason: "must be at least 8",
            });
        }
        Ok(())
    }

    /// Starts in the periodic steady state of constant crank speed `speed` [rad/s] (nonzero),
    /// at crank angle `angle` [rad], computed with `steps` integration steps per revolution.
    /// Resets time and energies.
    pub fn start_periodic(
        &mut self,
        angle: f64,
        speed: f64,
        steps: usize,
    ) -> Result<PeriodicReport, ModelError> {
        let crank = CrankMotion {
            angle,
            speed,
            acceleration: 0.0,
        };
        Self::check_crank(&crank)?;
        Self::check_revolution(speed, steps)?;
        let motions = self.revolution_motions(angle, speed, steps)?;
        let h = 2.0 * std::f64::consts::PI / speed.abs() / steps as f64;
        let solution = periodic_steady_state(
            &mut self.fem,
            &mut self.integrator,
            &motions,
            h,
            PeriodicOptions::default(),
        )?;
        self.configure(crank)?;
        self.state = solution.state;
        self.reset_account();
        Ok(PeriodicReport {
            marches: solution.marches,
            residual: solution.residual,
        })
    }

    /// The `count` largest Floquet multipliers of the period map at constant `speed`.
    pub fn floquet_multipliers(
        &mut self,
        speed: f64,
        steps: usize,
        count: usize,
    ) -> Result<Vec<Complex<f64>>, ModelError> {
        Self::check_revolution(speed, steps)?;
        let angle = self.crank.angle;
        let motions = self.revolution_motions(angle, speed, steps)?;
        let h = 2.0 * std::f64::consts::PI / speed.abs() / steps as f64;
        let mut integrator = self.integrator.clone();
        let mut fem = self.fem.clone();
        Ok(floquet_multipliers(
            &mut fem,
            &mut integrator,
            &motions,
            h,
            count,
        )?)
    }

    /// One integrator step of `h` [s] ending at crank motion `crank_end`.
    pub fn step(&mut self, h: f64, crank_end: CrankMotion) -> Result<(), ModelError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(ModelError::InvalidInput {
                name: "step",
                value: h,
                reason: "must be finite and greater than zero",
            });
        }
        Self::check_crank(&crank_end)?;
        self.configure(crank_end)?;
        self.integrator
            .step(&self.fem, self.fem.load(), h, &mut self.state)?;
        self.time += h;
        let p = self.power_terms();
        let e = &mut self.energy;
        e.driver_work += 0.5 * h * (self.power[0] + p[0]);
        e.external_work += 0.5 * h * (self.power[1] + p[1]);
        e.damping_work += 0.5 * h * (self.power[2] + p[2]);
        e.elastic_work += 0.5 * h * (self.power[3] + p[3]);
        self.power = p;
        Ok(())
    }

    /// Advances by `duration` [s] with the crank following angle + speed t + acceleration t^2/2
    /// from `start`, in equal sub-steps no longer than `max_step` [s].
    pub fn advance(
        &mut self,
        duration: f64,
        start: CrankMotion,
        max_step: f64,
    ) -> Result<(), ModelError> {
        let (count, h) = substeps(duration, max_step)?;
        Self::check_crank(&start)?;
        for k in 1..=count {
            let t = h * k as f64;
            let crank = CrankMotion {
                angle: start.angle + start.speed * t + 0.5 * start.acceleration * t * t,
                speed: start.speed + start.acceleration * t,
                acceleration: start.acceleration,
            };
            self.step(h, crank)?;
        }
        Ok(())
    }

    /// Power terms [driver, external, damping, elastic] at the current state [W].
    fn power_terms(&self) -> [f64; 4] {
        let s = &self.state;
        let f = &self.fem;
        // One pass over the elements for all the sums (the same as the separate methods).
        let t = f.energy_terms(&s.displacement, &s.velocity, &self.rates);
        let torque = f.reaction(
            DRIVEN_ROTATION,
            &s.displacement,
            &s.velocity,
            &s.acceleration,
        ) + t.strain_energy_mode_derivative
            + t.damping_mode_force;
        [
            torque * self.crank.speed,
            t.gravity_power,
            t.dissipation,
            t.elastic_power + self.crank.speed * t.strain_energy_mode_derivative,
        ]
    }

    /// Driving torque the driver applies to the crank, counter-clockwise positive [N m]: the
    /// reaction of the prescribed crank rotation plus the strain energy's pull dU/dtheta on
    /// the crank (K turns with the links), which makes the driver's work equal the change of
    /// kinetic plus strain energy plus the damping work.
    pub fn crank_torque(&self) -> f64 {
        let s = &self.state;
        self.fem.reaction(
            DRIVEN_ROTATION,
            &s.displacement,
            &s.velocity,
            &s.acceleration,
        ) + self
            .fem
            .strain_energy_mode_derivative(&s.displacement, &self.rates)
            + self
                .fem
                .damping_mode_force(&s.displacement, &s.velocity, &self.rates)
    }

    /// Outputs of probe `index` (mechanism order).
    pub fn probe(&self, index: usize) -> ProbeResult {
        let (link, position) = self.probes[index];
        self.fem.probe(link, position, &self.state.displacement)
    }

    /// Outputs of the named probe.
    pub fn probe_by_name(&self, name: &str) -> Result<ProbeResult, ModelError> {
        let index = self
            .mechanism
            .probes
            .iter()
            .position(|p| p.name == name)
            .ok_or_else(|| ModelError::UnknownProbe(name.to_string()))?;
        Ok(self.probe(index))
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

    /// Strain energy 1/2 delta^T K delta [J].
    pub fn strain_energy(&self) -> f64 {
        self.fem.strain_energy(&self.state.displacement)
    }

    /// Natural modes at the current configuration, crank held.
    pub fn modes(&self) -> Result<Vec<Mode>, ModelError> {
        Ok(natural_modes(&self.fem)?)
    }

    /// Moves to crank angle `angle` at rest (for frozen-configuration analyses).
    pub fn freeze_at(&mut self, angle: f64) -> Result<(), ModelError> {
        self.start_quasi_static(CrankMotion {
            angle,
            speed: 0.0,
            acceleration: 0.0,
        })
    }

    /// One revolution at constant `speed` from the current state, sampled every `every`
    /// steps of `steps` per revolution (the first sample is the current state).
    pub fn revolution(
        &mut self,
        speed: f64,
        steps: usize,
        every: usize,
    ) -> Result<Vec<RevolutionSample>, ModelError> {
        Self::check_revolution(speed, steps)?;
        let h = 2.0 * std::f64::consts::PI / speed.abs() / steps as f64;
        let start = self.crank;
        let mut samples = Vec::with_capacity(steps / every.max(1) + 1);
        for k in 0..steps {
            if k % every.max(1) == 0 {
                samples.push(self.sample());
            }
            let t = h * (k + 1) as f64;
            let crank = CrankMotion {
                angle: start.angle + speed * t,
                speed,
                acceleration: 0.0,
            };
            self.step(h, crank)?;
        }
        Ok(samples)
    }

    fn sample(&self) -> RevolutionSample {
        RevolutionSample {
            crank_angle: self.crank.angle,
            crank_torque: self.crank_torque(),
            probes: (0..self.probes.len()).map(|i| self.probe(i)).collect(),
        }
    }

    /// The dynamic state as bytes (bit-exact): time, crank, kinematic branch, elastic state,
    /// energies.
    pub fn snapshot(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(STATE_MAGIC);
        let (angle, positions) = self.kinematics.configuration();
        let n = self.state.len();
        let mut put = |v: f64| out.extend_from_slice(&v.to_le_bytes());
        put(self.time);
        put(self.crank.angle);
        put(self.crank.speed);
        put(self.crank.acceleration);
        put(angle);
        let e = self.energy;
        for v in [
            e.driver_work,
            e.external_work,
            e.damping_work,
            e.elastic_work,
            self.initial_kinetic,
        ] {
            put(v);
        }
        for v in self.power {
            put(v);
        }
        out.extend_from_slice(&(positions.len() as u64).to_le_bytes());
        out.extend_from_slice(&(n as u64).to_le_bytes());
        for v in &positions {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for vector in [
            &self.state.displacement,
            &self.state.velocity,
            &self.state.acceleration,
            &self.state.balance,
        ] {
            for v in vector.iter() {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        out
    }

    /// Restores a [`Simulation::snapshot`] of a simulation of the same model.
    pub fn restore(&mut self, bytes: &[u8]) -> Result<(), ModelError> {
        let bad = |what: &str| ModelError::InvalidState(what.to_string());
        if bytes.len() < 8 || &bytes[..8] != STATE_MAGIC {
            return Err(bad("not a simulation state"));
        }
        let mut reader = Reader { bytes: &bytes[8..] };
        let scalars: Vec<f64> = (0..14)
            .map(|_| reader.f64())
            .collect::<Option<_>>()
            .ok_or_else(|| bad("truncated"))?;
        let positions_len = reader.u64().ok_or_else(|| bad("truncated"))? as usize;
        let n = reader.u64().ok_or_else(|| bad("truncated"))? as usize;
        let (expected_angle, expected_positions) = self.kinematics.configuration();
        let _ = expected_angle;
        if positions_len != expected_positions.len() || n != self.state.len() {
            return Err(bad("the state belongs to a model of another size"));
        }
        if reader.bytes.len() != 8 * (positions_len + 4 * n) {
            return Err(bad("wrong length"));
        }
        let positions: Vec<f64> = (0..positions_len)
            .map(|_| reader.f64().expect("length checked"))
            .collect();
        let mut vectors: Vec<Vec<f64>> = (0..4)
            .map(|_| {
                (0..n)
                    .map(|_| reader.f64().expect("length checked"))
                    .collect()
            })
            .collect();
        if scalars.iter().chain(&positions).any(|v| !v.is_finite())
            || vectors.iter().flatten().any(|v| !v.is_finite())
        {
            return Err(bad("non-finite values"));
        }
        let crank = CrankMotion {
            angle: scalars[1],
            speed: scalars[2],
            acceleration: scalars[3],
        };
        self.kinematics.set_configuration(scalars[4], &positions)?;
        self.kinematics.solve(&crank, &mut self.motions)?;
        self.fem.set_configuration(&self.motions)?;
        self.crank = crank;
        self.update_rates()?;
        self.time = scalars[0];
        self.energy = EnergyAccount {
            driver_work: scalars[5],
            external_work: scalars[6],
            damping_work: scalars[7],
            elastic_work: scalars[8],
        };
        self.initial_kinetic = scalars[9];
        self.power = [scalars[10], scalars[11], scalars[12], scalars[13]];
        self.state.balance = vectors.pop().expect("four");
        self.state.acceleration = vectors.pop().expect("four");
        self.state.velocity = vectors.pop().expect("four");
        self.state.displacement = vectors.pop().expect("four");
        // Put the kinematic branch back exactly as saved (solve may have refined it).
        self.kinematics.set_configuration(scalars[4], &positions)?;
        Ok(())
    }
}

/// [`ModelError::InvalidInput`] for the first named input that is not finite.
pub(crate) fn check_finite<const N: usize>(
    inputs: [(&'static str, f64); N],
) -> Result<(), ModelError> {
    for (name, value) in inputs {
        if !value.is_finite() {
            return Err(ModelError::InvalidInput {
                name,
                value,
                reason: "must be finite",
            });
        }
    }
    Ok(())
}

/// The equal sub-steps, no longer than `max_step` [s], that cover `duration` [s]: their
/// number and length.
pub fn substeps(duration: f64, max_step: f64) -> Result<(usize, f64), ModelError> {
    if !(duration.is_finite() && duration > 0.0) {
        return Err(ModelError::InvalidInput {
            name: "step",
            value: duration,
            reason: "must be finite and greater than zero",
        });
    }
    if !(max_step.is_finite() && max_step > 0.0) {
        return Err(ModelError::InvalidInput {
            name: "solver.max_step",
            value: max_step,
            reason: "must be finite and greater than zero",
        });
    }
    let count = (duration / max_step).ceil().max(1.0);
    if count > 1e9 {
        return Err(ModelError::InvalidInput {
            name: "step",
            value: duration,
            reason: "needs more than 1e9 sub-steps of solver.max_step",
        });
    }
    let count = count as usize;
    Ok((count, duration / count as f64))
}

struct Reader<'a> {
    bytes: &'a [u8],
}

impl Reader<'_> {
    fn f64(&mut self) -> Option<f64> {
        let (head, tail) = self.bytes.split_first_chunk::<8>()?;
        self.bytes = tail;
        Some(f64::from_le_bytes(*head))
    }

    fn u64(&mut self) -> Option<u64> {
        let (head, tail) = self.bytes.split_first_chunk::<8>()?;
        self.bytes = tail;
        Some(u64::from_le_bytes(*head))
    }
}
