//! The simulation core shared by both drives: rigid kinematics, the elastic model, the
//! elastic state, the probes and the energy ledger. The drives (sibling modules) move it.

use super::ledger::{EnergyAccount, Ledger};
use super::record::Saved;
use super::{ModelOptions, SimulationError};
use crate::fem::assembly::{ElasticLinkage, EnergyTerms, FemOptions, ProbeResult};
use crate::fem::integrator::ElasticState;
use crate::fem::mesh::NodeRef;
use crate::kinematics::Kinematics;
use crate::mechanism::{Damping, LoadTable, Mechanism};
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
    /// d/dtheta of every link's motion at the current configuration's crank speed and no
    /// crank acceleration (level stiffened only; [`Core::set_stiffening_rate`]).
    motion_rates: Vec<LinkMotion>,
    /// The load tables' slopes the stiffening rate takes instead of those at the crank angle
    /// ([`Core::hold_load_slopes`]).
    held_load_slopes: Option<Vec<([f64; 2], f64)>>,
    /// (crank angle, crank speed, loads' version) the elastic model's stiffening rate was last
    /// set at ([`Core::set_stiffening_rate`]).
    stiffening_rate_at: Option<(u64, u64, u64)>,
    /// (crank angle, crank speed) of `motion_rates`.
    motion_rates_at: Option<(u64, u64)>,
    /// Whether configurations keep the stiffening rate last set, whatever their angle
    /// ([`Core::hold_stiffening_rate`]).
    stiffening_rate_held: bool,
    /// Counts the changes of the loads given to the elastic model and of the held slopes.
    loads_version: u64,
    /// The load slopes of the last stiffening rate (a buffer).
    rate_slopes: Vec<([f64; 2], f64)>,
    pub(super) crank: CrankMotion,
    pub(super) time: f64,
    ledger: Ledger,
    /// (link, position as a fraction of its length) of every probe.
    probes: Vec<(usize, f64)>,
    /// Every slider's joint, the link and distance along its local x \[m\] of that joint, the
    /// guide's point \[m\] and unit direction [-].
    sliders: Vec<SliderPlace>,
    /// Every load's parts (mechanism order = the fem's point-load order).
    loads: Vec<LoadParts>,
    /// Length of the longest link \[m\].
    pub(super) longest_link: f64,
    /// Whether this run has warned of a large deflection.
    large_deflection_warned: bool,
    /// The undamped model's warning was given in this run ([`super::Simulation::set_damping`]).
    pub(super) undamped_warned: bool,
    /// Warnings not yet taken by the caller.
    pub(super) warnings: Vec<String>,
    /// The free dofs that are nodal translations (the rest are section rotations).
    translations: Vec<usize>,
}

/// The parts of a load whose sum is applied: constant + table(crank angle) + run-time input.
#[derive(Debug, Clone)]
struct LoadParts {
    /// Constant force \[N\] and moment [N m].
    constant: ([f64; 2], f64),
    table: Option<LoadTable>,
    /// Run-time input force \[N\] and moment [N m] (0 at the start).
    input: ([f64; 2], f64),
    /// The value last given to the fem.
    applied: ([f64; 2], f64),
}

impl LoadParts {
    /// Its table's slope at crank angle `angle` \[rad\] (force [N/rad], moment [N m/rad]; zero
    /// without a table).
    fn slope(&self, angle: f64) -> ([f64; 2], f64) {
        self.table
            .as_ref()
            .map_or(([0.0; 2], 0.0), |t| t.slope(angle))
    }

    /// The total force \[N\] and moment [N m] at crank angle `angle` \[rad\].
    fn value(&self, angle: f64) -> ([f64; 2], f64) {
        let (mut force, mut moment) = self.constant;
        if let Some(table) = &self.table {
            let (f, m) = table.value(angle);
            force = [force[0] + f[0], force[1] + f[1]];
            moment += m;
        }
        let (f, m) = self.input;
        ([force[0] + f[0], force[1] + f[1]], moment + m)
    }
}

/// Where a slider sits: its joint on a body and its guide.
#[derive(Debug, Clone, Copy)]
struct SliderPlace {
    joint: usize,
    /// The body (body order) of the first beam at the joint.
    body: usize,
    /// The joint in that body's frame \[m\].
    local: [f64; 2],
    point: [f64; 2],
    direction: [f64; 2],
}

/// Elastic deflection, as a fraction of the longest link, beyond which a run warns once that
/// the linear model is no longer meaningful.
pub const LARGE_DEFLECTION: f64 = 0.1;
/// Elastic deflection, as a multiple of the longest link, at which a run fails as diverged
/// (long before the numbers overflow).
pub const DIVERGED_DEFLECTION: f64 = 10.0;
/// Largest magnitude of an elastic velocity [m/s, rad/s] or acceleration [m/s^2, rad/s^2]
/// a run accepts: a guard that keeps every output (energies are squares) finite.
pub const OVERFLOW_GUARD: f64 = 1e100;

impl Core {
    /// The core of a validated mechanism (configuration and state still to be set by a drive).
    pub(super) fn new(
        mechanism: Mechanism,
        options: ModelOptions,
    ) -> Result<Self, SimulationError> {
        mechanism.validate()?;
        let mut kinematics = Kinematics::new(mechanism.linkage())?;
        // The stiffened level's rate of the kineto-static forces needs the link jerks.
        kinematics.compute_jerks(options.level == crate::fem::assembly::ModelLevel::Stiffened);
        let mesh = crate::fem::Mesh::from_mechanism(&mechanism);
        let fem = ElasticLinkage::new(
            &mesh,
            FemOptions {
                shear_integration: options.shear_integration,
                level: options.level,
            },
        )?;
        let n = fem.free_dofs();
        let mut translations: Vec<usize> = mesh
            .beams
            .iter()
            .enumerate()
            .flat_map(|(beam, b)| (0..b.node_count()).map(move |node| NodeRef { beam, node }))
            .flat_map(|node| fem.node_dofs(node).translations)
            .filter(|&id| id < n)
            .collect();
        translations.sort_unstable();
        translations.dedup();
        let bodies = mechanism.links.len() + mechanism.bodies.len();
        let longest_link = (0..mechanism.beam_count())
            .map(|i| mechanism.beam(i).length)
            .fold(0.0, f64::max);
        let probes = mechanism
            .probes
            .iter()
            .map(|p| {
                (
                    mechanism.beam_index(&p.link).expect("validated"),
                    p.position,
                )
            })
            .collect();
        let sliders = (0..mechanism.sliders.len())
            .map(|k| {
                let joint = mechanism
                    .joint_index(&mechanism.sliders[k].joint)
                    .expect("validated");
                let (beam, end) = mechanism
                    .beam_ends_at(&mechanism.sliders[k].joint)
                    .next()
                    .expect("validated: a slider's joint is on a beam");
                let beam = mechanism.beam(beam);
                SliderPlace {
                    joint,
                    body: beam.body,
                    local: if end == 0 { beam.start } else { beam.end },
                    point: mechanism.sliders[k].point,
                    direction: mechanism.slider_direction(k),
                }
            })
            .collect();
        let loads = mechanism
            .loads
            .iter()
            .map(|l| LoadParts {
                constant: (l.force, l.moment),
                table: l.table.clone(),
                input: ([0.0, 0.0], 0.0),
                applied: (l.force, l.moment),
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
            motions: vec![LinkMotion::default(); bodies],
            rates: vec![0.0; bodies],
            motion_rates: vec![LinkMotion::default(); bodies],
            held_load_slopes: None,
            stiffening_rate_at: None,
            motion_rates_at: None,
            stiffening_rate_held: false,
            loads_version: 0,
            rate_slopes: Vec::new(),
            time: 0.0,
            ledger: Ledger::default(),
            probes,
            sliders,
            loads,
            longest_link,
            large_deflection_warned: false,
            undamped_warned: false,
            warnings: Vec::new(),
            translations,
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

    /// Simulated time since the start \[s\].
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

    /// Kinetic energy at the start (of the current run) \[J\].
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

    /// Number of loads (mechanism order).
    pub fn load_count(&self) -> usize {
        self.loads.len()
    }

    /// Sets the run-time input of load `index` (mechanism order): force (F_x, F_y) in the
    /// global frame \[N\] and moment, counter-clockwise positive [N m], added to the load's
    /// constant and table values (0 at the start). The load vector P follows at once; the
    /// geometric stiffness (if on) at the next configuration (the next step). Refuses an index
    /// out of range or a value that is not finite.
    pub fn set_load_input(
        &mut self,
        index: usize,
        force: [f64; 2],
        moment: f64,
    ) -> Result<(), SimulationError> {
        let Some(name) = self.mechanism.loads.get(index).map(|l| l.name.clone()) else {
            return Err(SimulationError::InvalidInput {
                name: "load index",
                value: index as f64,
                reason: "there is no load with this index",
            });
        };
        for (quantity, value) in [
            ("force[0]", force[0]),
            ("force[1]", force[1]),
            ("moment", moment),
        ] {
            if !value.is_finite() {
                return Err(SimulationError::InvalidLoadInput {
                    load: name,
                    quantity,
                    value,
                });
            }
        }
        self.loads[index].input = (force, moment);
        self.apply_loads(self.crank.angle);
        Ok(())
    }

    /// The run-time input of load `index`: force \[N\] and moment [N m].
    pub fn load_input(&self, index: usize) -> ([f64; 2], f64) {
        self.loads[index].input
    }

    /// The applied value of load `index` at the current configuration (constant + table +
    /// input): force in the global frame \[N\] and moment [N m].
    pub fn load_value(&self, index: usize) -> ([f64; 2], f64) {
        self.loads[index].applied
    }

    /// Gives every load's value at crank angle `angle` \[rad\] to the elastic model (before its
    /// configuration is set, so the geometric stiffness sees them). Does nothing without loads.
    pub fn apply_loads(&mut self, angle: f64) {
        for (i, load) in self.loads.iter_mut().enumerate() {
            let value = load.value(angle);
            if value != load.applied {
                load.applied = value;
                self.fem.set_point_load(i, value.0, value.1);
                self.loads_version += 1;
            }
        }
    }

    /// Every load's value at crank angle `angle` \[rad\] (force \[N\], moment [N m]); empty without
    /// loads.
    pub(super) fn loads_at(&self, angle: f64) -> Vec<([f64; 2], f64)> {
        self.loads.iter().map(|l| l.value(angle)).collect()
    }

    /// Configures the elastic model at the link motions `self.motions` of `crank` (the
    /// kinematics solved at its angle) and, at level stiffened, gives it the angle rate of its
    /// kineto-static section forces ([`Core::set_stiffening_rate`]); its K_G is that of the
    /// kineto-static loads without the crank acceleration's share
    /// ([`ElasticLinkage::set_configuration_at_speed`]), as the rate's.
    pub(super) fn configure_elastic(&mut self, crank: &CrankMotion) -> Result<(), SimulationError> {
        let options = self.fem.options();
        if !options.geometric_stiffening() || options.exact() || crank.acceleration == 0.0 {
            self.fem.set_configuration(&self.motions)?;
        } else {
            self.update_motion_rates(crank)?;
            self.fem.set_configuration_at_speed(
                &self.motions,
                &self.motion_rates,
                crank.acceleration,
            )?;
        }
        self.set_stiffening_rate(crank)
    }

    /// The bodies' motion derivatives at `crank`'s angle and speed (no crank acceleration)
    /// into `motion_rates`, unless they are those already.
    fn update_motion_rates(&mut self, crank: &CrankMotion) -> Result<(), SimulationError> {
        let key = (crank.angle.to_bits(), crank.speed.to_bits());
        if self.motion_rates_at == Some(key) {
            return Ok(());
        }
        self.motion_rates_at = None;
        let at_speed = CrankMotion {
            acceleration: 0.0,
            ..*crank
        };
        self.kinematics
            .angle_derivatives(&at_speed, &mut self.motion_rates)?;
        self.motion_rates_at = Some(key);
        Ok(())
    }

    /// At level stiffened, after the elastic model's configuration at `crank` (the kinematics
    /// solved at its angle): gives it the angle rate of its kineto-static section forces, from
    /// the bodies' motion derivatives (the link jerks) and the load tables' slopes
    /// ([`ElasticLinkage::set_geometric_stiffness_rate`]). Nothing at the other levels.
    pub(super) fn set_stiffening_rate(
        &mut self,
        crank: &CrankMotion,
    ) -> Result<(), SimulationError> {
        let options = self.fem.options();
        if !options.geometric_stiffening() || options.exact() {
            return Ok(());
        }
        // A configuration at the angle, speed and loads of the last rate (a new crank
        // acceleration alone) keeps it: the rate has no crank acceleration's share.
        let key = (
            crank.angle.to_bits(),
            crank.speed.to_bits(),
            self.loads_version,
        );
        let held = self.stiffening_rate_held && self.stiffening_rate_at.is_some();
        if (held || self.stiffening_rate_at == Some(key))
            && self.fem.keep_geometric_stiffness_rate()
        {
            return Ok(());
        }
        self.stiffening_rate_at = None;
        self.update_motion_rates(crank)?;
        let mut slopes = std::mem::take(&mut self.rate_slopes);
        slopes.clear();
        match &self.held_load_slopes {
            Some(held) => slopes.extend_from_slice(held),
            None => slopes.extend(self.loads.iter().map(|l| l.slope(crank.angle))),
        }
        let result =
            self.fem
                .set_geometric_stiffness_rate(&self.motion_rates, crank.acceleration, &slopes);
        self.rate_slopes = slopes;
        result?;
        self.stiffening_rate_at = Some(key);
        Ok(())
    }

    /// Makes the configurations that follow keep the stiffening rate last set (`true`),
    /// whatever their crank angle, speed and loads, or gives each its own again (`false`):
    /// for the torque drive's approximate Jacobian (a difference in the crank angle that
    /// leaves out the rate's own change, a second derivative of the strain energy).
    pub(super) fn hold_stiffening_rate(&mut self, held: bool) {
        self.stiffening_rate_held = held;
    }

    /// Holds the load tables' slopes that the stiffening rate takes at every configuration
    /// (`Some`), or gives it back those at each crank angle (`None`): the crank angle's
    /// partial derivative with the loads held at the communication point's values holds their
    /// slopes too ([`super::sensitivity`]).
    pub(super) fn hold_load_slopes(&mut self, slopes: Option<Vec<([f64; 2], f64)>>) {
        self.held_load_slopes = slopes;
        self.loads_version += 1;
    }

    /// Every load's derivative with respect to the crank angle at crank angle `angle` \[rad\]
    /// (its table's slope, [`crate::mechanism::LoadTable::slope`]): force [N/rad], moment
    /// [N m/rad]; zero for a load without a table.
    pub(super) fn load_slopes_at(&self, angle: f64) -> Vec<([f64; 2], f64)> {
        self.loads.iter().map(|l| l.slope(angle)).collect()
    }

    /// Number of sliders (mechanism order).
    pub fn slider_count(&self) -> usize {
        self.sliders.len()
    }

    /// Position of slider `index` (mechanism order) along its guide, rigid plus elastic,
    /// measured from the guide's `point` in its `direction` \[m\].
    pub fn slider_position(&self, index: usize) -> f64 {
        let s = self.sliders[index];
        let rigid = self.motions[s.body].local_point_position(s.local);
        let elastic = self
            .fem
            .joint_displacement(s.joint, &self.state.displacement);
        let d = s.direction;
        (rigid[0] + elastic[0] - s.point[0]) * d[0] + (rigid[1] + elastic[1] - s.point[1]) * d[1]
    }

    /// Velocity of slider `index` along its guide, rigid plus elastic [m/s].
    pub fn slider_speed(&self, index: usize) -> f64 {
        let s = self.sliders[index];
        let rigid = self.motions[s.body].local_point_velocity(s.local);
        let elastic = self.fem.joint_displacement(s.joint, &self.state.velocity);
        let d = s.direction;
        (rigid[0] + elastic[0]) * d[0] + (rigid[1] + elastic[1]) * d[1]
    }

    /// Acceleration of slider `index` along its guide, rigid plus elastic [m/s^2].
    pub fn slider_acceleration(&self, index: usize) -> f64 {
        let s = self.sliders[index];
        let rigid = self.motions[s.body].local_point_acceleration(s.local);
        let elastic = self
            .fem
            .joint_displacement(s.joint, &self.state.acceleration);
        let d = s.direction;
        (rigid[0] + elastic[0]) * d[0] + (rigid[1] + elastic[1]) * d[1]
    }

    /// Rigid plus elastic position of joint `joint` \[m\].
    pub fn joint_position(&self, joint: usize) -> [f64; 2] {
        let rigid = self.kinematics.joint_positions()[joint];
        let elastic = self.fem.joint_displacement(joint, &self.state.displacement);
        [rigid[0] + elastic[0], rigid[1] + elastic[1]]
    }

    /// Kinetic energy of the whole motion \[J\].
    pub fn kinetic_energy(&self) -> f64 {
        self.fem.kinetic_energy(&self.state.velocity)
    }

    /// Strain energy 1/2 delta^T K delta \[J\].
    pub fn strain_energy(&self) -> f64 {
        self.fem.strain_energy(&self.state.displacement)
    }

    /// The element sums of the ledger at the current state (one pass over the elements).
    pub(super) fn energy_terms(&self) -> EnergyTerms {
        let s = &self.state;
        self.fem
            .energy_terms(&s.displacement, &s.velocity, &self.rates)
    }

    /// Power terms [driver, external, damping, elastic] \[W\] for the driving torque `torque`
    /// [N m] and the element sums `terms` of the current state.
    pub(super) fn power_terms(&self, torque: f64, terms: &EnergyTerms) -> [f64; 4] {
        [
            torque * self.crank.speed,
            terms.gravity_power,
            terms.dissipation,
            terms.elastic_power + self.crank.speed * terms.strain_energy_mode_derivative,
        ]
    }

    /// Starts the ledger: time 0, no work, the current power and kinetic energy.
    pub(super) fn reset_ledger(&mut self, power: [f64; 4], kinetic: f64) {
        self.time = 0.0;
        self.ledger = Ledger::start(power, kinetic);
        self.large_deflection_warned = false;
    }

    /// Books the works of a step of `h` \[s\] that ended with the power terms `power` \[W\].
    pub(super) fn book_power(&mut self, h: f64, power: [f64; 4]) {
        self.ledger.book(h, power);
    }

    /// Warnings of the run not yet taken (each once).
    pub fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }

    /// Largest elastic translation of a joint and largest probe deflection \[m\].
    pub fn largest_deflection(&self) -> f64 {
        let x = &self.state.displacement;
        let joints = (0..self.kinematics.joint_positions().len()).map(|j| {
            let d = self.fem.joint_displacement(j, x);
            d[0].hypot(d[1])
        });
        let probes = (0..self.probes.len()).map(|i| self.probe(i).deflection.abs());
        joints.chain(probes).fold(0.0, f64::max)
    }

    /// Checks the state after a step or a restore: every number finite and below
    /// [`OVERFLOW_GUARD`], the deflection below [`DIVERGED_DEFLECTION`] times the longest link
    /// (else [`SimulationError::Diverged`] naming the quantity); warns once per run past
    /// [`LARGE_DEFLECTION`] of it. Costs one pass over the state while the nodal
    /// translations are small against the longest link.
    pub(super) fn check_state(&mut self) -> Result<(), SimulationError> {
        let diverged = |quantity: String, value: f64, bound: f64, unit| SimulationError::Diverged {
            time: self.time,
            quantity,
            value,
            bound,
            unit,
        };
        let crank = self.crank;
        for (name, value) in [
            ("crank.angle", crank.angle),
            ("crank.speed", crank.speed),
            ("crank.acceleration", crank.acceleration),
        ] {
            if !value.is_finite() {
                return Err(diverged(name.into(), value, f64::MAX, ""));
            }
        }
        let s = &self.state;
        // Every number must be finite, and a deflection (a joint's translation, a probe's
        // deflection from the chord, which quadratic shape functions bound by 1.25 times the
        // nodes' plus the chord's: at most 3 times the largest nodal translation) is only
        // evaluated once the largest nodal translation could make it large.
        let mut largest = 0.0f64;
        for &i in &self.translations {
            largest = largest.max(s.displacement[i].abs());
        }
        // Sums carry a NaN or an infinity along (max would drop a NaN).
        let mut total = 0.0f64;
        let mut rate = 0.0f64;
        for ((&x, &v), &a) in s.displacement.iter().zip(&s.velocity).zip(&s.acceleration) {
            total += x.abs() + v.abs() + a.abs();
            rate = rate.max(v.abs()).max(a.abs());
        }
        let finite = total.is_finite() && rate <= OVERFLOW_GUARD;
        if finite && 3.0 * largest <= LARGE_DEFLECTION * self.longest_link {
            return Ok(());
        }
        for (what, vector, bound, unit) in [
            (
                "elastic displacement",
                &s.displacement,
                f64::MAX,
                "m or rad",
            ),
            (
                "elastic velocity",
                &s.velocity,
                OVERFLOW_GUARD,
                "m/s or rad/s",
            ),
            (
                "elastic acceleration",
                &s.acceleration,
                OVERFLOW_GUARD,
                "m/s^2 or rad/s^2",
            ),
        ] {
            if let Some((dof, &value)) = vector
                .iter()
                .enumerate()
                .find(|(_, v)| v.is_nan() || v.abs() > bound)
            {
                return Err(diverged(format!("{what} of dof {dof}"), value, bound, unit));
            }
        }
        let deflection = self.largest_deflection();
        let bound = DIVERGED_DEFLECTION * self.longest_link;
        if deflection.is_nan() || deflection > bound {
            return Err(diverged(
                "the largest elastic deflection".into(),
                deflection,
                bound,
                "m",
            ));
        }
        if deflection > LARGE_DEFLECTION * self.longest_link && !self.large_deflection_warned {
            self.large_deflection_warned = true;
            self.warnings.push(format!(
                "the elastic deflection reaches {deflection:.3e} m at t = {} s, {:.0} % of the longest link ({} m): the linear KED model is no longer meaningful (the solution grows: a resonance or a parametric instability?)",
                self.time,
                100.0 * deflection / self.longest_link,
                self.longest_link
            ));
        }
        Ok(())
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
        // The saved branch: the next configuration's rate is its own.
        self.stiffening_rate_at = None;
        self.motion_rates_at = None;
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

    /// The force joint `joint` (mechanism order) transmits, in the global frame \[N\]: at a
    /// ground pivot the bearing force the mechanism exerts on the ground; at a joint between
    /// links the force the joint's pin exerts on the first link (in the description's order)
    /// that ends at it, see [`crate::fem::assembly`]'s `reactions`. Computed on demand from the
    /// current state.
    pub fn joint_reaction(&self, joint: usize) -> [f64; 2] {
        let s = &self.state;
        self.fem
            .joint_reaction(joint, &s.displacement, &s.velocity, &s.acceleration)
    }
}
