//! The energy ledger: works since the start, integrated from the power terms of the
//! equation of motion with the trapezoidal rule (see the module documentation of
//! [`crate::sim`]).
//!
//! The trapezoidal rule on the power is not the discrete work of Newmark's average
//! acceleration: per step it books the damping with an excess (h/4) dv^T C dv over the
//! scheme's midpoint work (h/4) (v0 + v1)^T C (v0 + v1), and with the rigid-body mode q(theta)
//! and K(theta) changing over a step the scheme conserves the discrete kinetic plus strain
//! energy only to O(h^3) per step. The books therefore close to O(h^2) over a run, not to
//! round-off: halving the step divides the mismatch by 4 (tests/torque.rs,
//! `energy_ledger_mismatch_falls_as_the_step_squared`).

/// Accumulated works since the start \[J\].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyAccount {
    /// Work of the driving torque, integral of tau omega dt \[J\].
    pub driver_work: f64,
    /// Work of the external loads (gravity), integral of P.w dt \[J\].
    pub external_work: f64,
    /// Work dissipated by the damping, integral of the dissipation (objective beta part:
    /// beta on the links' rates of deformation) \[J\].
    pub damping_work: f64,
    /// Work against the elastic forces, integral of dU/dt = w^T K delta + omega dU/dtheta
    /// \[J\]: the change of strain energy U = 1/2 delta^T K delta up to the time
    /// discretization.
    pub elastic_work: f64,
}

/// The works, the power terms of the last booked instant and the start's kinetic energy.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct Ledger {
    pub(super) energy: EnergyAccount,
    /// [driver, external, damping, elastic] power at the last booked instant \[W\].
    pub(super) power: [f64; 4],
    /// Kinetic energy at the start \[J\].
    pub(super) initial_kinetic: f64,
}

impl Ledger {
    /// No work yet, at power `power` \[W\] and kinetic energy `kinetic` \[J\].
    pub(super) fn start(power: [f64; 4], kinetic: f64) -> Self {
        Ledger {
            energy: EnergyAccount::default(),
            power,
            initial_kinetic: kinetic,
        }
    }

    /// A ledger as saved: works \[J\] in [`EnergyAccount`] order, the start's kinetic energy
    /// \[J\] and the last power terms \[W\].
    pub(super) fn saved(energy: [f64; 4], initial_kinetic: f64, power: [f64; 4]) -> Self {
        Ledger {
            energy: EnergyAccount {
                driver_work: energy[0],
                external_work: energy[1],
                damping_work: energy[2],
                elastic_work: energy[3],
            },
            power,
            initial_kinetic,
        }
    }

    /// The works in [`EnergyAccount`] order \[J\].
    pub(super) fn works(&self) -> [f64; 4] {
        let e = self.energy;
        [
            e.driver_work,
            e.external_work,
            e.damping_work,
            e.elastic_work,
        ]
    }

    /// Books a step of `h` \[s\] ending at the power terms `power` \[W\] (trapezoidal rule).
    pub(super) fn book(&mut self, h: f64, power: [f64; 4]) {
        let e = &mut self.energy;
        e.driver_work += 0.5 * h * (self.power[0] + power[0]);
        e.external_work += 0.5 * h * (self.power[1] + power[1]);
        e.damping_work += 0.5 * h * (self.power[2] + power[2]);
        e.elastic_work += 0.5 * h * (self.power[3] + power[3]);
        self.power = power;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoidal_rule_is_exact_for_linear_power() {
        // P(t) = 2 + 3 t on every term: the work over [0, 1] is 3.5 J in any number of steps.
        let power = |t: f64| [2.0 + 3.0 * t; 4];
        let mut ledger = Ledger::start(power(0.0), 1.0);
        let steps = 7;
        for k in 1..=steps {
            ledger.book(1.0 / steps as f64, power(k as f64 / steps as f64));
        }
        for w in ledger.works() {
            assert!((w - 3.5).abs() < 1e-14, "{w}");
        }
        assert_eq!(ledger.initial_kinetic, 1.0);
    }
}
