//! Direct feedthrough at a communication point: the state that answers the inputs set there,
//! and the exact partial derivatives of the outputs with respect to those inputs.
//!
//! # The answered state
//!
//! At a communication point the elastic displacement x and velocity v are the state; what
//! the inputs change at once is the configuration and the accelerations. The prescribed-angle
//! drive takes the crank motion (theta, omega, alpha) of the inputs and the elastic
//! acceleration from the equation of motion there,
//!
//! ```text
//! M a = P - M d2R0(theta, omega, alpha) - C v - K(theta) x + beta G(theta, omega) x,
//! d2R0 = a0(theta) omega^2 + q(theta) alpha,
//! ```
//!
//! (q = dR0/dtheta the rigid-body mode, a0 the rigid accelerations at unit speed and no crank
//! acceleration); the torque drive takes the input torque and solves the augmented mass
//! system for the crank and elastic accelerations at the current crank angle and speed
//! ([`super::torque`]). Every output is then evaluated on that state ([`Drive::settle`]).
//! The step itself is not changed: it still starts from the state the last step ended in.
//!
//! # The partial derivatives
//!
//! At fixed theta, x and v every output is a polynomial of low degree in the other inputs:
//!
//! - affine in the crank acceleration alpha, in the input torque tau and in the loads' run-time
//!   forces and moments: they enter P - M d2R0 linearly, a is linear in that load, the
//!   reactions are linear in a and the load, and the geometric stiffness (if on) is linear in
//!   the kineto-static load, so K_G x and its objective-damping part are affine too;
//! - a polynomial of degree at most 3 in the crank speed omega: omega^2 in the centripetal
//!   part a0 omega^2 (and so in K_G), omega in the rigid velocities q omega and in the
//!   co-rotation G (omega K J per element), omega^3 where both meet (beta K_G(omega^2) G).
//!
//! The derivative of a polynomial of degree d is exactly a combination of its values at d + 1
//! distinct points, whatever their spacing (Lagrange interpolation is exact): two points for
//! the affine inputs, five (exact to degree 4) for the speed. The derivatives are therefore
//! the exact linearization of the code's own formulas, with round-off only; the spacing is of
//! the order of the input itself (at least 1 in SI units), not a small step, and changing it
//! changes the result only in the last digits (tested). For the crank acceleration this is the
//! mechanism's effective inertia with the elastic dofs free, the static condensation
//! `q^T M q - (M q)_f^T M_ff^-1 (M q)_f` ([`effective_inertia`]), for the torque drive's crank
//! acceleration with respect to the torque its inverse (both tested against the closed
//! form).
//!
//! The crank angle is different: it enters through the kinematics (the link angles, the
//! rigid-body mode q(theta), a0(theta) and their derivatives), K(theta) = T K0 T^T and the
//! load tables, which are not polynomials. Its exact derivative needs the kinematics' third
//! derivatives (the link jerks at unit speed, for d a0/dtheta) and element-level dK/dtheta,
//! neither of which the kinematics and the elastic model provide yet; it is refused with
//! [`SensitivityError::AngleNotProvided`] rather than approximated by differences.

use super::{
    DriveInputs, DrivenSimulation, MAX_CRANK_ACCELERATION, MAX_CRANK_SPEED, SimulationError,
};
use crate::fem::assembly::FemError;
use crate::motion::CrankMotion;

/// Errors of the sensitivity computations.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensitivityError {
    #[error(
        "partial derivatives with respect to the crank angle are not provided: the outputs depend on it through the kinematics and K(theta), whose exact derivatives (the link jerks, dK/dtheta per element) the model does not compute yet"
    )]
    AngleNotProvided,
    #[error("the {drive} drive has no input {known}")]
    WrongDrive { known: String, drive: &'static str },
    #[error(transparent)]
    Simulation(#[from] SimulationError),
}

impl From<FemError> for SensitivityError {
    fn from(e: FemError) -> Self {
        SensitivityError::Simulation(e.into())
    }
}

/// An input an output may depend on at a communication point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Known {
    /// Crank angle [rad] (prescribed-angle drive).
    CrankAngle,
    /// Crank speed [rad/s] (prescribed-angle drive).
    CrankSpeed,
    /// Crank acceleration [rad/s^2] (prescribed-angle drive).
    CrankAcceleration,
    /// Input torque on the crank [N m] (torque drive).
    Torque,
    /// Run-time part of load `index` (mechanism order): `component` 0 force X [N], 1 force Y
    /// [N], 2 moment [N m].
    Load { index: usize, component: usize },
}

impl std::fmt::Display for Known {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Known::CrankAngle => write!(f, "crank angle"),
            Known::CrankSpeed => write!(f, "crank speed"),
            Known::CrankAcceleration => write!(f, "crank acceleration"),
            Known::Torque => write!(f, "input torque"),
            Known::Load { index, component } => {
                write!(f, "component {component} of load {index}")
            }
        }
    }
}

/// Evaluation points (offsets from the input's value) and the weights of the exact
/// derivative at offset 0 of a polynomial through them.
struct Stencil {
    offsets: Vec<f64>,
    weights: Vec<f64>,
}

/// The points for an input of value `value`, its degree `degree` (1 or at most 4) and the
/// largest magnitude `bound` the simulation accepts: spacing max(1, |value|) (a quarter of it
/// for degree 4), centred where the points stay within the bound, else on the side towards
/// zero.
fn stencil(value: f64, degree: usize, bound: f64) -> Stencil {
    let toward_zero = if value > 0.0 { -1.0 } else { 1.0 };
    if degree <= 1 {
        let s = value.abs().max(1.0);
        let d = if value.abs() + s <= bound {
            1.0
        } else {
            toward_zero
        };
        // Exact in the offsets: value + d s is the point evaluated.
        let h = (value + d * s) - value;
        return Stencil {
            offsets: vec![0.0, h],
            weights: vec![-1.0 / h, 1.0 / h],
        };
    }
    let s = 0.25 * value.abs().max(1.0);
    let offsets = if value.abs() + 2.0 * s <= bound {
        [-2.0, -1.0, 0.0, 1.0, 2.0].map(|k| k * s)
    } else {
        [0.0, 1.0, 2.0, 3.0, 4.0].map(|k| k * toward_zero * s)
    };
    // The points as represented, and the exact Lagrange weights at offset 0 for them.
    let offsets: Vec<f64> = offsets.iter().map(|o| (value + o) - value).collect();
    let weights = lagrange_derivative_weights(&offsets);
    Stencil { offsets, weights }
}

/// Weights w_j with p'(0) = sum w_j p(t_j) for every polynomial p of degree below the number
/// of the distinct points `t` (one of them 0).
fn lagrange_derivative_weights(t: &[f64]) -> Vec<f64> {
    (0..t.len())
        .map(|j| {
            // L_j'(0) = sum_{k != j} 1/(t_j - t_k) prod_{m != j, k} (0 - t_m)/(t_j - t_m).
            let mut sum = 0.0;
            for k in 0..t.len() {
                if k == j {
                    continue;
                }
                let mut product = 1.0 / (t[j] - t[k]);
                for m in 0..t.len() {
                    if m != j && m != k {
                        product *= -t[m] / (t[j] - t[m]);
                    }
                }
                sum += product;
            }
            sum
        })
        .collect()
}

/// The answered state of `sim` at `inputs` with `known` moved by `offset`.
fn answered_at(
    sim: &dyn DrivenSimulation,
    inputs: &DriveInputs,
    known: Known,
    offset: f64,
) -> Result<Box<dyn DrivenSimulation>, SensitivityError> {
    let mut inputs = *inputs;
    match known {
        Known::CrankAngle => return Err(SensitivityError::AngleNotProvided),
        Known::CrankSpeed => inputs.crank.speed += offset,
        Known::CrankAcceleration => inputs.crank.acceleration += offset,
        Known::Torque => inputs.torque += offset,
        Known::Load { index, component } => {
            let mut copy = sim.clone_box();
            let (force, moment) = copy.core().load_input(index);
            let mut value = [force[0], force[1], moment];
            value[component] += offset;
            copy.set_load_input(index, [value[0], value[1]], value[2])?;
            return Ok(copy.settled(&inputs)?);
        }
    }
    Ok(sim.settled(&inputs)?)
}

/// The current value of `known` in `sim` under `inputs`.
fn value_of(sim: &dyn DrivenSimulation, inputs: &DriveInputs, known: Known) -> f64 {
    match known {
        Known::CrankAngle => inputs.crank.angle,
        Known::CrankSpeed => inputs.crank.speed,
        Known::CrankAcceleration => inputs.crank.acceleration,
        Known::Torque => inputs.torque,
        Known::Load { index, component } => {
            let (force, moment) = sim.core().load_input(index);
            [force[0], force[1], moment][component]
        }
    }
}

/// Checks that `known` is an input of `sim`'s drive.
fn check_known(sim: &dyn DrivenSimulation, known: Known) -> Result<(), SensitivityError> {
    let drive = sim.drive_name();
    let fits = match known {
        Known::CrankAngle | Known::CrankSpeed | Known::CrankAcceleration => drive == "angle",
        Known::Torque => drive == "torque",
        Known::Load { index, component } => index < sim.core().load_count() && component < 3,
    };
    if fits {
        Ok(())
    } else {
        Err(SensitivityError::WrongDrive {
            known: known.to_string(),
            drive,
        })
    }
}

/// The partial derivatives of `outputs` (evaluated on an answered state) with respect to
/// `known` at the communication point of `sim` under `inputs` (the state answering them):
/// exact (module doc) [output unit per input unit].
pub fn partial_derivatives(
    sim: &dyn DrivenSimulation,
    inputs: &DriveInputs,
    known: Known,
    outputs: &dyn Fn(&dyn DrivenSimulation) -> Vec<f64>,
) -> Result<Vec<f64>, SensitivityError> {
    check_known(sim, known)?;
    let value = value_of(sim, inputs, known);
    let stencil = match known {
        Known::CrankAngle => return Err(SensitivityError::AngleNotProvided),
        Known::CrankSpeed => stencil(value, 4, MAX_CRANK_SPEED),
        Known::CrankAcceleration => stencil(value, 1, MAX_CRANK_ACCELERATION),
        Known::Torque | Known::Load { .. } => stencil(value, 1, f64::MAX),
    };
    let mut result: Vec<f64> = Vec::new();
    for (&offset, &weight) in stencil.offsets.iter().zip(&stencil.weights) {
        if weight == 0.0 {
            continue;
        }
        let values = outputs(answered_at(sim, inputs, known, offset)?.as_ref());
        if result.is_empty() {
            result = vec![0.0; values.len()];
        }
        for (r, v) in result.iter_mut().zip(&values) {
            *r += weight * v;
        }
    }
    Ok(result)
}

/// The crank's effective inertia at the current configuration with the elastic dofs free to
/// move: the static condensation `q^T M q - (M q)_f^T M_ff^-1 (M q)_f` of the mass matrix
/// on the rigid-body mode q (motor rotor, flywheel and links included) [kg m^2]. It is
/// d(torque)/d(crank acceleration) of the prescribed-angle drive at fixed elastic state, and
/// 1 / d(crank acceleration)/d(torque) of the torque drive.
pub fn effective_inertia(sim: &dyn DrivenSimulation) -> Result<f64, SensitivityError> {
    let core = sim.core();
    let mut kinematics = core.kinematics.clone();
    let mut unit = core.motions.clone();
    kinematics
        .solve(
            &CrankMotion {
                angle: core.crank.angle,
                speed: 1.0,
                acceleration: 0.0,
            },
            &mut unit,
        )
        .map_err(SimulationError::from)?;
    let fem = &core.fem;
    let (n, total) = (fem.free_dofs(), fem.total_dofs());
    let mut q = vec![0.0; total];
    let mut mq = vec![0.0; total];
    fem.rigid_velocities(&unit, &mut q);
    fem.mass_times_all(&q, &mut mq);
    let mut mass = fem.mass().clone();
    mass.factor().map_err(FemError::from)?;
    let mut border = mq[..n].to_vec();
    mass.solve_in_place(&mut border);
    let rigid: f64 = q.iter().zip(&mq).map(|(a, b)| a * b).sum();
    let coupling: f64 = mq[..n].iter().zip(&border).map(|(a, b)| a * b).sum();
    Ok(rigid - coupling)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanism::Mechanism;
    use crate::sim::{
        AngleDrivenSimulation, ModelLevel, ModelOptions, Start, TorqueDrivenSimulation,
    };

    const SPEED: f64 = 600.0 * 2.0 * std::f64::consts::PI / 60.0;

    #[test]
    fn lagrange_weights_are_the_classical_stencils() {
        let w = lagrange_derivative_weights(&[-2.0, -1.0, 0.0, 1.0, 2.0]);
        for (a, b) in w
            .iter()
            .zip([1.0 / 12.0, -8.0 / 12.0, 0.0, 8.0 / 12.0, -1.0 / 12.0])
        {
            assert!((a - b).abs() < 1e-15, "{w:?}");
        }
        let w = lagrange_derivative_weights(&[0.0, 1.0, 2.0, 3.0, 4.0]);
        for (a, b) in w.iter().zip([-25.0, 48.0, -36.0, 16.0, -3.0]) {
            assert!((a - b / 12.0).abs() < 1e-14, "{w:?}");
        }
        // Exact for a quartic at any spacing.
        let p = |t: f64| 3.0 - 2.0 * t + 0.5 * t * t - 0.1 * t.powi(3) + 0.01 * t.powi(4);
        for value in [7.0, 9.9e3] {
            let st = stencil(value, 4, 1e4);
            let d: f64 = st
                .offsets
                .iter()
                .zip(&st.weights)
                .map(|(o, w)| w * p(value + o))
                .sum();
            let exact = -2.0 + value - 0.3 * value * value + 0.04 * value.powi(3);
            assert!(
                (d - exact).abs() < 1e-12 * exact.abs().max(1.0),
                "{d} {exact}"
            );
        }
        // Near the bound the points go towards zero.
        let st = stencil(9e3, 4, 1e4);
        assert!(st.offsets.iter().all(|o| *o <= 0.0));
        let st = stencil(-1e8, 1, 1e8);
        assert!(st.offsets[1] > 0.0);
    }

    fn angle_run(beta: f64, level: ModelLevel) -> (AngleDrivenSimulation, DriveInputs) {
        let mut mechanism = Mechanism::four_bar_benchmark();
        mechanism.damping.beta = beta;
        let options = ModelOptions {
            level,
            ..Default::default()
        };
        let mut sim = AngleDrivenSimulation::new(mechanism, options).unwrap();
        let inputs = DriveInputs {
            crank: CrankMotion {
                angle: 0.4,
                speed: SPEED,
                acceleration: 30.0,
            },
            ..Default::default()
        };
        sim.start(&inputs, Start::QuasiStatic).unwrap();
        sim.advance_with(3e-3, &inputs, 1e-4).unwrap();
        let inputs = DriveInputs {
            crank: CrankMotion {
                acceleration: -50.0,
                ..sim.crank()
            },
            ..inputs
        };
        (sim, inputs)
    }

    fn torque_and_reactions(s: &dyn DrivenSimulation) -> Vec<f64> {
        let c = s.core();
        let mut out = vec![s.crank_torque(), c.crank().acceleration, c.kinetic_energy()];
        for j in 0..c.mechanism().joints.len() {
            out.extend(c.joint_reaction(j));
        }
        out
    }

    /// d torque / d alpha is the static condensation of the mass matrix on the rigid-body
    /// mode, with and without damping.
    #[test]
    fn torque_over_crank_acceleration_is_the_effective_inertia() {
        for beta in [0.0, 2e-4] {
            let (sim, inputs) = angle_run(beta, ModelLevel::Linear);
            let d = partial_derivatives(
                &sim,
                &inputs,
                Known::CrankAcceleration,
                &torque_and_reactions,
            )
            .unwrap();
            let inertia = effective_inertia(&sim).unwrap();
            assert!(inertia > 0.0);
            // Without a rotor the effective inertia (3.3e-6 kg m^2: the crank's root section)
            // is a small remainder of the rigid q^T M q, and both sides carry its round-off.
            assert!(
                (d[0] - inertia).abs() <= 1e-7 * inertia,
                "beta {beta}: {} against {inertia}",
                d[0]
            );
        }
    }

    /// The torque drive's crank acceleration answers the torque through 1 / effective inertia.
    #[test]
    fn crank_acceleration_over_torque_is_the_inverse_effective_inertia() {
        let mut mechanism = crate::fmu::variant_mechanism(
            &Mechanism::four_bar_benchmark(),
            crate::fmu::Drive::Torque,
        );
        mechanism.damping.beta = 1e-4;
        let mut sim = TorqueDrivenSimulation::new(mechanism, ModelOptions::default()).unwrap();
        let inputs = DriveInputs {
            crank: CrankMotion {
                angle: 0.3,
                speed: SPEED,
                acceleration: 0.0,
            },
            torque: 20.0,
            torque_rate: 0.0,
        };
        sim.start(&inputs, Start::QuasiStatic).unwrap();
        sim.advance_with(2e-3, &inputs, 1e-4).unwrap();
        let inputs = DriveInputs {
            torque: 35.0,
            ..inputs
        };
        let d = partial_derivatives(&sim, &inputs, Known::Torque, &torque_and_reactions).unwrap();
        let inertia = effective_inertia(&sim).unwrap();
        assert!((d[1] * inertia - 1.0).abs() < 1e-11, "{} {inertia}", d[1]);
        // The answered state's crank acceleration at the old torque is the step's.
        let same = sim
            .settled(&DriveInputs {
                torque: 20.0,
                ..inputs
            })
            .unwrap();
        let a = sim.crank().acceleration;
        assert!(
            (same.core().crank().acceleration - a).abs() < 1e-6 * a.abs().max(1.0),
            "{} {a}",
            same.core().crank().acceleration
        );
        assert!(matches!(
            partial_derivatives(&sim, &inputs, Known::CrankSpeed, &torque_and_reactions),
            Err(SensitivityError::WrongDrive { .. })
        ));
    }

    /// The derivatives do not depend on the spacing of the points (the outputs are
    /// polynomials of the inputs at fixed state), with damping at levels stiffened and exact
    /// (whose damping force is linear in the objective strain rate, affine in the crank
    /// speed), where differences of a non-polynomial function would change with it; and they
    /// agree with central differences of small steps to the differences' own error.
    #[test]
    fn derivatives_are_exact_for_any_spacing_and_match_differences() {
        for level in [ModelLevel::Stiffened, ModelLevel::Exact] {
            spacing_independence(level);
        }
    }

    fn spacing_independence(level: ModelLevel) {
        let (sim, inputs) = angle_run(2e-4, level);
        for known in [Known::CrankSpeed, Known::CrankAcceleration] {
            let exact = partial_derivatives(&sim, &inputs, known, &torque_and_reactions).unwrap();
            let value = value_of(&sim, &inputs, known);
            for spacing in [1e-2, 3.0] {
                let at = |offset: f64| {
                    torque_and_reactions(
                        answered_at(&sim, &inputs, known, offset).unwrap().as_ref(),
                    )
                };
                let h = spacing * value.abs().max(1.0);
                let (p1, m1, p2, m2) = (at(h), at(-h), at(2.0 * h), at(-2.0 * h));
                // The reactions are sums of terms of the size of the largest one.
                let scale = p1.iter().chain(&m1).fold(0.0f64, |m, v| m.max(v.abs())) / h;
                for i in 0..exact.len() {
                    let five = (m2[i] - 8.0 * m1[i] + 8.0 * p1[i] - p2[i]) / (12.0 * h);
                    // Round-off of the differences: the outputs' terms cancel, about 1e-13 of
                    // |f| / h.
                    assert!(
                        (five - exact[i]).abs() <= 1e-10 * exact[i].abs() + 1e-11 * scale,
                        "{level} {known} output {i} spacing {spacing}: {five} against {}",
                        exact[i]
                    );
                }
            }
        }
        assert_eq!(
            partial_derivatives(&sim, &inputs, Known::CrankAngle, &torque_and_reactions),
            Err(SensitivityError::AngleNotProvided)
        );
    }
}
