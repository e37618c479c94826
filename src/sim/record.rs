//! The saved state of a simulation, one format for both drives ([`crate::codec`] record of
//! kind `KEDSIM`): the drive's name and values, time, crank motion, the kinematic branch, the
//! ledger and the elastic state, all bit-exact.

use serde::{Deserialize, Serialize};

use super::SimulationError;
use super::core::Core;
use crate::codec;

/// Record kind of a simulation state.
pub const KIND: &codec::Kind = b"KEDSIM";
/// Its format version.
pub const VERSION: u16 = 2;

/// A simulation state as saved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct Saved {
    /// [`super::Drive::NAME`] of the drive that saved it.
    pub drive: String,
    /// The drive's own values ([`super::Drive::saved_values`]).
    pub drive_values: Vec<f64>,
    /// Time since the start \[s\].
    pub time: f64,
    /// Crank angle \[rad\], speed [rad/s], acceleration [rad/s^2].
    pub crank: [f64; 3],
    /// Crank angle of the kinematic branch \[rad\] and the joint coordinates there \[m\].
    pub branch_angle: f64,
    pub positions: Vec<f64>,
    /// Driver, external, damping and elastic work \[J\].
    pub energy: [f64; 4],
    /// Kinetic energy at the start \[J\].
    pub initial_kinetic: f64,
    /// Driver, external, damping and elastic power at the saved instant \[W\].
    pub power: [f64; 4],
    /// Elastic displacement [m, rad], velocity, acceleration, balance (free dofs).
    pub displacement: Vec<f64>,
    pub velocity: Vec<f64>,
    pub acceleration: Vec<f64>,
    pub balance: Vec<f64>,
}

/// The record of `core` saved by drive `drive` with its values `drive_values`.
pub(super) fn encode(drive: &str, core: &Core, drive_values: &[f64]) -> Vec<u8> {
    let (branch_angle, positions, ledger) = core.saved();
    let crank = core.crank();
    let state = core.state();
    let saved = Saved {
        drive: drive.to_string(),
        drive_values: drive_values.to_vec(),
        time: core.time(),
        crank: [crank.angle, crank.speed, crank.acceleration],
        branch_angle,
        positions,
        energy: ledger.works(),
        initial_kinetic: ledger.initial_kinetic,
        power: ledger.power,
        displacement: state.displacement.clone(),
        velocity: state.velocity.clone(),
        acceleration: state.acceleration.clone(),
        balance: state.balance.clone(),
    };
    codec::encode(KIND, VERSION, &saved)
}

/// The saved state in `bytes`, which must come from drive `drive`, with every number finite.
pub(super) fn decode(drive: &str, bytes: &[u8]) -> Result<Saved, SimulationError> {
    let bad = |what: String| SimulationError::InvalidState(what);
    let saved: Saved = codec::decode(KIND, VERSION, bytes).map_err(|e| bad(e.to_string()))?;
    if saved.drive != drive {
        return Err(bad(format!(
            "it was saved by the {} drive, not the {drive} drive",
            saved.drive
        )));
    }
    let scalars = [saved.time, saved.branch_angle, saved.initial_kinetic];
    if scalars
        .iter()
        .chain(&saved.crank)
        .chain(&saved.energy)
        .chain(&saved.power)
        .chain(&saved.drive_values)
        .chain(&saved.positions)
        .chain(&saved.displacement)
        .chain(&saved.velocity)
        .chain(&saved.acceleration)
        .chain(&saved.balance)
        .any(|v| !v.is_finite())
    {
        return Err(bad("non-finite values".into()));
    }
    Ok(saved)
}
