//! The prescribed-angle drive: the crank follows a given motion, the driving torque is an
//! output.
//!
//! Over a step of length `h` from a crank state (angle, speed, acceleration) the crank follows
//! angle + speed t + acceleration t^2 / 2; the step is cut into equal sub-steps no longer than
//! the maximum step so that any communication step is reached exactly. The elastic state is
//! marched by the configured integrator ([`crate::fem::integrator`]); the driving torque is
//! the reaction of the prescribed crank rotation plus the strain energy's pull dU/dtheta on
//! the crank (K turns with the links) and the objective damping's pull, which makes the
//! driver's work equal the change of kinetic plus strain energy plus the damping work.

use std::sync::Arc;

use nalgebra::Complex;

use super::core::Core;
use super::{
    Drive, DriveInputs, Simulation, SimulationError, Start, check_crank_motion, check_step,
    substeps,
};
use crate::fem::assembly::{EnergyTerms, ProbeResult};
use crate::fem::integrator::{ElasticState, Integrator};
use crate::fem::mesh::DRIVEN_ROTATION;
use crate::fem::modes::{Mode, generalized_modes, natural_modes};
use crate::fem::steady::{
    FloquetRequest, MarchObserver, PeriodicOptions, floquet_estimate, periodic_loaded_steady_state,
};
use crate::motion::{CrankMotion, LinkMotion};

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
    /// Crank angle \[rad\].
    pub crank_angle: f64,
    /// Driving torque [N m].
    pub crank_torque: f64,
    /// Probe outputs in the mechanism's probe order.
    pub probes: Vec<ProbeResult>,
}

/// One revolution's rigid motions and loads per step (see `revolution_motions`).
type RevolutionConfigurations = (Vec<Vec<LinkMotion>>, Vec<Vec<([f64; 2], f64)>>);

/// The prescribed-angle drive: the time integrator of the elastic state.
#[derive(Debug, Clone)]
pub struct PrescribedAngle {
    integrator: Integrator,
    /// Told of the marches of periodic starts and Floquet estimates
    /// ([`Simulation::observe_marches`]).
    observer: Option<MarchHook>,
}

/// A shared observer of marches ([`Simulation::observe_marches`]): told the number of
/// marches of one period made so far by the solve under way.
#[derive(Clone)]
pub struct MarchHook(pub Arc<dyn Fn(usize) + Send + Sync>);

impl MarchHook {
    /// An observer that counts the marches it is told of, over every solve it watches, and
    /// calls `report(count, seconds)` after every `every`-th (`seconds` since its creation
    /// \[s\]): a progress line of a long solve.
    pub fn every(every: usize, report: impl Fn(usize, f64) + Send + Sync + 'static) -> Self {
        let started = std::time::Instant::now();
        let marched = std::sync::atomic::AtomicUsize::new(0);
        MarchHook(Arc::new(move |_| {
            let n = marched.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if n.is_multiple_of(every.max(1)) {
                report(n, started.elapsed().as_secs_f64());
            }
        }))
    }
}

impl std::fmt::Debug for MarchHook {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("MarchHook")
    }
}

fn check_crank(crank: &CrankMotion) -> Result<(), SimulationError> {
    check_crank_motion(["crank.angle", "crank.speed", "crank.acceleration"], crank)
}

fn check_revolution(speed: f64, steps: usize) -> Result<(), SimulationError> {
    if !(speed.is_finite() && speed != 0.0) {
        return Err(SimulationError::InvalidInput {
            name: "crank.speed",
            value: speed,
            reason: "a periodic steady state needs a finite, nonzero crank speed",
        });
    }
    if steps < 8 {
        return Err(SimulationError::InvalidInput {
            name: "steps_per_revolution",
            value: steps as f64,
            reason: "must be at least 8",
        });
    }
    Ok(())
}

/// The stability verdict of a periodic start for its message: the largest Floquet multiplier's
/// modulus `largest` (None: the estimate was skipped, `init.stability_check = false`).
pub(super) fn stability_note(largest: Option<f64>) -> String {
    match largest {
        None => "stability not estimated (skipped)".to_string(),
        Some(m) if m > 1.0 + 1e-6 => {
            format!("largest Floquet multiplier |mu| = {m:.4}: parametrically unstable")
        }
        Some(m) => format!("largest Floquet multiplier |mu| = {m:.4}: stable"),
    }
}

impl Drive for PrescribedAngle {
    const NAME: &'static str = "angle";

    fn new(core: &Core) -> Result<Self, SimulationError> {
        Ok(PrescribedAngle {
            integrator: Integrator::new(&core.fem, core.options.integrator),
            observer: None,
        })
    }

    fn observe_marches(&mut self, observer: Option<MarchHook>) {
        self.observer = observer;
    }

    fn undamped_remedy(&self) -> Option<&'static str> {
        (!self.integrator.damps_infinite_frequency()).then_some(
            "generalized-alpha with a spectral radius at infinity below 1 damps them (as does any damping)",
        )
    }

    fn configure(&mut self, core: &mut Core, crank: CrankMotion) -> Result<(), SimulationError> {
        core.kinematics.solve(&crank, &mut core.motions)?;
        core.apply_loads(crank.angle);
        core.configure_elastic(&crank)?;
        core.crank = crank;
        update_rates(core)
    }

    fn driving_torque(&self, core: &Core) -> f64 {
        let s = &core.state;
        let f = &core.fem;
        f.reaction(
            DRIVEN_ROTATION,
            &s.displacement,
            &s.velocity,
            &s.acceleration,
        ) + f.strain_energy_mode_derivative(&s.displacement, &core.rates)
            + f.damping_mode_force(&s.displacement, &s.velocity, &core.rates)
    }

    fn driving_torque_from(&self, core: &Core, terms: &EnergyTerms) -> f64 {
        let s = &core.state;
        core.fem.reaction(
            DRIVEN_ROTATION,
            &s.displacement,
            &s.velocity,
            &s.acceleration,
        ) + terms.strain_energy_mode_derivative
            + terms.damping_mode_force
    }

    fn start(
        sim: &mut Simulation<Self>,
        inputs: &DriveInputs,
        start: Start,
    ) -> Result<String, SimulationError> {
        let crank = inputs.crank;
        match start {
            Start::QuasiStatic => {
                sim.start_quasi_static(crank)?;
                Ok(format!(
                    "initial state: kineto-static deflection at crank angle {:.6} rad, speed {:.6} rad/s, moving along with the crank",
                    crank.angle, crank.speed
                ))
            }
            Start::Periodic {
                steps_per_revolution: steps,
                check_stability,
            } => {
                let report = sim.start_periodic(crank.angle, crank.speed, steps)?;
                let stability = if check_stability {
                    sim.warn_if_unstable(crank.speed, steps)
                } else {
                    stability_note(None)
                };
                Ok(format!(
                    "initial state: periodic steady state at {:.6} rad/s ({steps} steps per revolution, {} marches, residual {:.1e}); {stability}",
                    crank.speed, report.marches, report.residual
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
        sim.advance(duration, inputs.crank, max_step)
    }

    /// The crank motion of `inputs`, the elastic displacement and velocity held: a from
    /// M a = P - M d2R0 - C v - K x (+ beta G x) at that motion.
    fn settle(sim: &mut Simulation<Self>, inputs: &DriveInputs) -> Result<(), SimulationError> {
        check_crank(&inputs.crank)?;
        sim.configure(inputs.crank)?;
        let core = &mut sim.core;
        sim.drive
            .integrator
            .initialize(&core.fem, core.fem.load(), &mut core.state)?;
        Ok(())
    }

    fn saved_values(&self) -> Vec<f64> {
        Vec::new()
    }

    fn restore_values(&mut self, values: &[f64]) -> Result<(), SimulationError> {
        if values.is_empty() {
            Ok(())
        } else {
            Err(SimulationError::InvalidState(format!(
                "the angle drive saves no values, the state has {}",
                values.len()
            )))
        }
    }
}

/// d phi / d theta of every link: the angular velocities per unit crank speed (the velocity
/// problem is linear in the crank speed; at rest it is solved at unit speed).
fn update_rates(core: &mut Core) -> Result<(), SimulationError> {
    let speed = core.crank.speed;
    core.rates.resize(core.motions.len(), 0.0);
    if speed != 0.0 {
        for (r, m) in core.rates.iter_mut().zip(&core.motions) {
            *r = m.angular_velocity / speed;
        }
    } else {
        let mut unit = core.motions.clone();
        let mut kinematics = core.kinematics.clone();
        kinematics.solve(
            &CrankMotion {
                speed: 1.0,
                acceleration: 0.0,
                ..core.crank
            },
            &mut unit,
        )?;
        for (r, m) in core.rates.iter_mut().zip(&unit) {
            *r = m.angular_velocity;
        }
    }
    Ok(())
}

impl Simulation<PrescribedAngle> {
    /// Starts at crank motion `crank` with the quasi-static deflection
    /// [K + K_G] delta = P - M d2(R0) (K_G with geometric stiffening only) and the elastic
    /// velocity with which that deflection moves along with the crank,
    /// omega d(delta)/d(theta) (central differences of the quasi-static deflection): the
    /// state the links would follow if they had no inertia of their own. At rest (speed 0)
    /// this is the exact equilibrium. Resets time and energies.
    pub fn start_quasi_static(&mut self, crank: CrankMotion) -> Result<(), SimulationError> {
        check_crank(&crank)?;
        self.configure(crank)?;
        let core = &mut self.core;
        let n = core.fem.free_dofs();
        core.state = ElasticState::zeros(n);
        core.fem.static_response(&mut core.state.displacement)?;
        if crank.speed != 0.0 {
            let step = 1e-5;
            let mut kinematics = core.kinematics.clone();
            let mut motions = core.motions.clone();
            let mut rates = vec![LinkMotion::default(); motions.len()];
            let mut ahead = vec![0.0; n];
            let mut behind = vec![0.0; n];
            // The angles as represented: at a large crank angle the +-step is rounded, and
            // the difference of the two representable angles is exact.
            let angles = [crank.angle + step, crank.angle - step];
            let options = core.fem.options();
            let stiffened = options.geometric_stiffening() && !options.exact();
            for (angle, out) in [(angles[0], &mut ahead), (angles[1], &mut behind)] {
                let there = CrankMotion { angle, ..crank };
                kinematics.solve(&there, &mut motions)?;
                core.apply_loads(angle);
                if stiffened && crank.acceleration != 0.0 {
                    // K_G without the crank acceleration's share, as `configure_elastic`'s.
                    let at_speed = CrankMotion {
                        acceleration: 0.0,
                        ..there
                    };
                    kinematics.angle_derivatives(&at_speed, &mut rates)?;
                    core.fem
                        .set_configuration_at_speed(&motions, &rates, crank.acceleration)?;
                } else {
                    core.fem.set_configuration(&motions)?;
                }
                core.fem.static_response(out)?;
            }
            core.apply_loads(crank.angle);
            core.configure_elastic(&crank)?;
            let span = angles[0] - angles[1];
            for ((v, a), b) in core.state.velocity.iter_mut().zip(&ahead).zip(&behind) {
                *v = crank.speed * (a - b) / span;
            }
        }
        self.drive
            .integrator
            .initialize(&core.fem, core.fem.load(), &mut core.state)?;
        self.reset_ledger();
        Ok(())
    }

    /// Rigid motions over one revolution at constant `speed` from `angle`, `steps` samples,
    /// and the loads at each (empty without loads).
    fn revolution_motions(
        &self,
        angle: f64,
        speed: f64,
        steps: usize,
    ) -> Result<RevolutionConfigurations, SimulationError> {
        let direction = if speed < 0.0 { -1.0 } else { 1.0 };
        let mut out = Vec::with_capacity(steps);
        let mut loads = Vec::new();
        let mut motions = self.core.motions.clone();
        // On a copy: the simulation's own kinematic state (and so its continuation) is kept.
        let mut kinematics = self.core.kinematics.clone();
        for k in 0..steps {
            let crank = CrankMotion {
                angle: angle + direction * 2.0 * std::f64::consts::PI * k as f64 / steps as f64,
                speed,
                acceleration: 0.0,
            };
            kinematics.solve(&crank, &mut motions)?;
            out.push(motions.clone());
            if self.core.load_count() > 0 {
                loads.push(self.core.loads_at(crank.angle));
            }
        }
        Ok((out, loads))
    }

    /// Starts in the periodic steady state of constant crank speed `speed` [rad/s] (nonzero),
    /// at crank angle `angle` \[rad\], computed with `steps` integration steps per revolution.
    /// Resets time and energies.
    pub fn start_periodic(
        &mut self,
        angle: f64,
        speed: f64,
        steps: usize,
    ) -> Result<PeriodicReport, SimulationError> {
        let crank = CrankMotion {
            angle,
            speed,
            acceleration: 0.0,
        };
        check_crank(&crank)?;
        check_revolution(speed, steps)?;
        let (motions, loads) = self.revolution_motions(angle, speed, steps)?;
        let h = 2.0 * std::f64::consts::PI / speed.abs() / steps as f64;
        let hook = self.drive.observer.clone();
        let solution = periodic_loaded_steady_state(
            &mut self.core.fem,
            &mut self.drive.integrator,
            &motions,
            &loads,
            h,
            PeriodicOptions {
                observer: hook.as_ref().map(|h| &*h.0 as MarchObserver<'_>),
                ..PeriodicOptions::default()
            },
        )?;
        self.configure(crank)?;
        self.core.state = solution.state;
        self.reset_ledger();
        Ok(PeriodicReport {
            marches: solution.marches,
            residual: solution.residual,
        })
    }

    /// Adds a warning to the run when the periodic state of constant crank speed `speed`
    /// [rad/s] (`steps` per revolution) is parametrically unstable: its largest Floquet
    /// multiplier exceeds 1 (by more than the estimate's 1e-6), so a disturbance grows from
    /// one revolution to the next and the run will not stay on it. An estimate that cannot be
    /// made is reported too. Returns the verdict for the start's message.
    pub fn warn_if_unstable(&mut self, speed: f64, steps: usize) -> String {
        let (warning, note) = match self.floquet_stability_multipliers(speed, steps, 2) {
            Ok(multipliers) => {
                let largest = multipliers.iter().map(|m| m.norm()).fold(0.0, f64::max);
                let warning = (largest > 1.0 + 1e-6).then(|| {
                    format!(
                        "the periodic steady state at {speed} rad/s is parametrically unstable: its largest Floquet multiplier has |mu| = {largest:.6} > 1, so a disturbance grows by that factor every revolution (a speed near a parametric resonance; more damping or another speed)"
                    )
                });
                (warning, stability_note(Some(largest)))
            }
            Err(e) => (
                Some(format!(
                    "the stability of the periodic steady state at {speed} rad/s could not be estimated: {e} (on a fine mesh Newmark's average acceleration leaves the stiff, heavily damped modes with multipliers near the unit circle, which the estimate cannot separate: generalized-alpha with a spectral radius below 1 damps them, or the estimate can be skipped)"
                )),
                "stability not estimated (see the warning)".to_string(),
            ),
        };
        if let Some(warning) = warning {
            self.core.warnings.push(warning);
        }
        note
    }

    /// The `count` largest Floquet multipliers of the period map at constant `speed`.
    pub fn floquet_multipliers(
        &mut self,
        speed: f64,
        steps: usize,
        count: usize,
    ) -> Result<Vec<Complex<f64>>, SimulationError> {
        self.floquet_estimate(speed, steps, count, false)
    }

    /// [`Simulation::floquet_multipliers`] for a stability decision: estimates clearly inside
    /// the unit circle are taken before they converge ([`FloquetRequest::decision`]);
    /// what [`Simulation::warn_if_unstable`] uses.
    pub fn floquet_stability_multipliers(
        &mut self,
        speed: f64,
        steps: usize,
        count: usize,
    ) -> Result<Vec<Complex<f64>>, SimulationError> {
        self.floquet_estimate(speed, steps, count, true)
    }

    fn floquet_estimate(
        &mut self,
        speed: f64,
        steps: usize,
        count: usize,
        decision: bool,
    ) -> Result<Vec<Complex<f64>>, SimulationError> {
        check_revolution(speed, steps)?;
        let angle = self.core.crank.angle;
        let (motions, loads) = self.revolution_motions(angle, speed, steps)?;
        let h = 2.0 * std::f64::consts::PI / speed.abs() / steps as f64;
        let mut integrator = self.drive.integrator.clone();
        let mut fem = self.core.fem.clone();
        let hook = self.drive.observer.clone();
        Ok(floquet_estimate(
            &mut fem,
            &mut integrator,
            &motions,
            &loads,
            h,
            FloquetRequest { count, decision },
            hook.as_ref().map(|h| &*h.0 as MarchObserver<'_>),
        )?)
    }

    /// One integrator step of `h` \[s\] ending at crank motion `crank_end`.
    pub fn step(&mut self, h: f64, crank_end: CrankMotion) -> Result<(), SimulationError> {
        check_step(h)?;
        check_crank(&crank_end)?;
        self.configure(crank_end)?;
        let core = &mut self.core;
        self.drive
            .integrator
            .step(&core.fem, core.fem.load(), h, &mut core.state)?;
        self.book_step(h)?;
        Ok(())
    }

    /// Advances by `duration` \[s\] with the crank following angle + speed t + acceleration t^2/2
    /// from `start`, in equal sub-steps no longer than `max_step` \[s\].
    pub fn advance(
        &mut self,
        duration: f64,
        start: CrankMotion,
        max_step: f64,
    ) -> Result<(), SimulationError> {
        let (count, h) = substeps(duration, max_step)?;
        check_crank(&start)?;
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

    /// Natural modes at the current configuration, crank held; at level exact about the
    /// current elastic state (the exact beams' tangent stiffness there: after a quasi-static
    /// start, about the exact deflection under that speed's kineto-static loads).
    pub fn modes(&self) -> Result<Vec<Mode>, SimulationError> {
        let fem = &self.core.fem;
        if fem.options().exact() {
            let (m, k) = fem.dense_exact_matrices(&self.core.state.displacement);
            return Ok(generalized_modes(&m, &k)?);
        }
        Ok(natural_modes(fem)?)
    }

    /// Moves to crank angle `angle` at rest (for frozen-configuration analyses).
    pub fn freeze_at(&mut self, angle: f64) -> Result<(), SimulationError> {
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
    ) -> Result<Vec<RevolutionSample>, SimulationError> {
        check_revolution(speed, steps)?;
        let h = 2.0 * std::f64::consts::PI / speed.abs() / steps as f64;
        let start = self.core.crank;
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
            crank_angle: self.core.crank.angle,
            crank_torque: self.crank_torque(),
            probes: (0..self.core.probe_count())
                .map(|i| self.core.probe(i))
                .collect(),
        }
    }
}
