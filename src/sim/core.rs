//! The simulation core shared by both drives: rigid kinematics, the elastic model, the
//! elastic state, the probes and the energy ledger. The drives (sibling modules) move it.

use super::ledger::{EnergyAccount, Ledger};
use super::record::Saved;
use super::{ModelOptions, SimulationError};
use crate::fem::assembly::{ElasticLinkage, EnergyTerms, FemOptions, ProbeResult};
use crate::fem::integrator::ElasticState;
use crate::kinematics::Kinematics;
use crate::mechanism::{Damping, Mechanism};
use crate::motion::{CrankMotion, LinkMotion};

/// Kinematics, elastic model, state, probes and energy ledger of a run.
#[derive(Debug, Clone)]
pub struct Core {
    pub(super) mechanism: Mechanism,
    pub(super) options: ModelOptions,
    pub(super) kinematics: Kinematics,
    pub(super) fem: ElasticLinkage,
    pub(super) state: ElasticState,
    /// Rigid motion of every link at the current configuration.
    pub(super) motions: Vec<LinkMotion>,
    /// d phi / d theta of every link at the current configuration (angular velocity per unit
    /// crank speed) [-].
    pub(super) rates: Vec<f64>,
    pub(super) crank: CrankMotion,
    pub(super) time: f64,
    ledger: Ledger,
    /// (link, position as a fraction of its length) of every probe.
    probes: Vec<(usize, f64)>,
}

impl Core {
    /// The core of a validated mechanism (configuration and state still to be set by a drive).
    pub(super) fn new(
        mechanism: Mechanism,
        options: ModelOptions,
    ) -> Result<Self, SimulationError> {
        mechanism.validate()?;
        let kinematics = Kinematics::new(mechanism.linkage())?;
        let fem = ElasticLinkage::new(
            &mechanism,
            FemOptions {
                shear_integration: options.shear_integration,
                geometric_stiffening: options.geometric_stiffening,
            },
        )?;
        let n = fem.free_dofs();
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
        Ok(Core {
            crank: CrankMotion {
                angle: mechanism.driver.reference_angle,
                ..Default::default()
            },
            mechanism,
            options,
            kinematics,
            fem,
            state: ElasticState::zeros(n),
            motions: vec![LinkMotion::default(); links],
            rates: vec![0.0; links],
            time: 0.0,
            ledger: Ledger::default(),
            probes,
        })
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

    /// The rigid kinematics.
    pub fn kinematics(&self) -> &Kinematics {
        &self.kinematics
    }

    /// Number of free elastic dofs.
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
        self.ledger.energy
    }

    /// Kinetic energy at the start (of the current run) [J].
    pub fn initial_kinetic_energy(&self) -> f64 {
        self.ledger.initial_kinetic
    }

    /// Changes the Rayleigh damping during the run.
    pub(super) fn set_damping(&mut self, damping: Damping) {
        self.mechanism.damping = damping;
        self.fem.set_damping(damping);
    }

    /// Outputs of probe `index` (mechanism order).
    pub fn probe(&self, index: usize) -> ProbeResult {
        let (link, position) = self.probes[index];
        self.fem.probe(link, position, &self.state.displacement)
    }

    /// Number of probes.
    pub fn probe_count(&self) -> usize {
        self.probes.len()
    }

    /// Outputs of the named probe.
    pub fn probe_by_name(&self, name: &str) -> Result<ProbeResult, SimulationError> {
        let index = self
            .mechanism
            .probes
            .iter()
            .position(|p| p.name == name)
            .ok_or_else(|| SimulationError::UnknownProbe(name.to_string()))?;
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

    /// The element sums of the ledger at the current state (one pass over the elements).
    pub(super) fn energy_terms(&self) -> EnergyTerms {
        let s = &self.state;
        self.fem
            .energy_terms(&s.displacement, &s.velocity, &self.rates)
    }

    /// Power terms [driver, external, damping, elastic] [W] for the driving torque `torque`
    /// [N m] and the element sums `terms` of the current state.
    pub(super) fn power_terms(&self, torque: f64, terms: &EnergyTerms) -> [f64; 4] {
        [
            torque * self.crank.speed,
            terms.gravity_power,
            terms.dissipation,
            terms.elastic_power + self.crank.speed * terms.strain_energy_angle_derivative,
        ]
    }

    /// Starts the ledger: time 0, no work, the current power and kinetic energy.
    pub(super) fn reset_ledger(&mut self, power: [f64; 4], kinetic: f64) {
        self.time = 0.0;
        self.ledger = Ledger::start(power, kinetic);
    }

    /// Books a step of `h` [s] that ended with the power terms `power` [W].
    pub(super) fn book_step(&mut self, h: f64, power: [f64; 4]) {
        self.time += h;
        self.ledger.book(h, power);
    }

    /// The saved part of the core (see [`super::record`]).
    pub(super) fn saved(&self) -> (f64, Vec<f64>, &Ledger) {
        let (angle, positions) = self.kinematics.configuration();
        (angle, positions, &self.ledger)
    }

    /// Checks a saved state against this model and puts its kinematic branch in place;
    /// returns the saved crank motion for the drive to configure.
    pub(super) fn restore_configuration(
        &mut self,
        saved: &Saved,
    ) -> Result<CrankMotion, SimulationError> {
        let bad = |what: &str| SimulationError::InvalidState(what.to_string());
        let (_, positions) = self.kinematics.configuration();
        let n = self.state.len();
        if saved.positions.len() != positions.len()
            || [
                &saved.displacement,
                &saved.velocity,
                &saved.acceleration,
                &saved.balance,
            ]
            .iter()
            .any(|v| v.len() != n)
        {
            return Err(bad("the state belongs to a model of another size"));
        }
        self.kinematics
            .set_configuration(saved.branch_angle, &saved.positions)?;
        Ok(CrankMotion {
            angle: saved.crank[0],
            speed: saved.crank[1],
            acceleration: saved.crank[2],
        })
    }

    /// Takes the saved time, ledger and elastic state (after the drive configured the saved
    /// crank motion) and puts the saved kinematic branch back exactly (the configuration's
    /// solve may have refined it).
    pub(super) fn restore_dynamics(&mut self, saved: &Saved) -> Result<(), SimulationError> {
        self.time = saved.time;
        self.ledger = Ledger::saved(saved.energy, saved.initial_kinetic, saved.power);
        self.state.displacement.copy_from_slice(&saved.displacement);
        self.state.velocity.copy_from_slice(&saved.velocity);
        self.state.acceleration.copy_from_slice(&saved.acceleration);
        self.state.balance.copy_from_slice(&saved.balance);
        self.kinematics
            .set_configuration(saved.branch_angle, &saved.positions)?;
        Ok(())
    }
}
