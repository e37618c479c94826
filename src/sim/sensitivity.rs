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
//! ([`super::torque`]). Every output is then evaluated on that state ([`Drive::settle`](super::Drive::settle)).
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
//! the order of the input itself (at least 1 in SI units; a million times that for the crank
//! acceleration, [`ACCELERATION_SPACING`]), not a small step, and changing it changes the
//! result only in the last digits (tested). For the crank acceleration this is the
//! mechanism's effective inertia with the elastic dofs free, the static condensation
//! `q^T M q - (M q)_f^T M_ff^-1 (M q)_f` ([`effective_inertia`]), for the torque drive's crank
//! acceleration with respect to the torque its inverse (both tested against the closed
//! form).
//!
//! The crank angle is different: it enters through the kinematics (the link angles, the
//! rigid-body mode q(theta), a0(theta) and their derivatives), K(theta) = T K0 T^T (and at
//! the stiffened level K_G's axial forces, at the exact level the internal forces at
//! R0(theta) + delta) and the load tables, which are not polynomials. Its column is the
//! derivative at fixed elastic displacement and velocity (global coordinates, as for the
//! other columns) of the outputs of the state answering the angle, in two parts:
//!
//! - the loads held at their values at theta (and, for the stiffened level's rate of the
//!   kineto-static forces, their tables' slopes), a Richardson-extrapolated central difference
//!   of the code's own answered outputs: the Lagrange derivative at 0 through the points
//!   0, +-h/4, +-h/2, +-h (the same as extrapolating the central differences of steps h,
//!   h/2 and h/4 twice), exact for polynomials of degree 6, so its truncation error is of
//!   order h^6 f^(7). The step ([`angle_step`]) balances that against the outputs' own
//!   round-off over h: h = [`ANGLE_STEP`] = 0.02 rad at the levels linear and stiffened,
//!   [`EXACT_ANGLE_STEP`] = 0.04 rad at the exact level, whose internal forces are
//!   differences of the total positions R0 + delta and carry about 1e-12 of the reactions'
//!   size. Measured on the benchmark four-bar and the slider-crank with its gas table, each
//!   output against its own size per radian (max(|d/dtheta|, |output|)): linear and
//!   stiffened within 1e-9 of the same at h/2 and 3e-9 of fourth-order central differences
//!   at 1e-3 rad (the differences' own error), exact within 4e-8 of h/2 and 2e-7 of the
//!   differences (their round-off over their step); tested. The positions come from
//!   Newton's method to the loop-closure tolerance
//!   ([`crate::kinematics::RESIDUAL_TOLERANCE`]), so a much smaller step would not be more
//!   accurate. Where a point cannot be assembled (close to a dead point) the step is
//!   halved, at most four times, until every point can, and then quartered (the points
//!   within a quarter of the way to the dead point, where the outputs are singular: measured
//!   within 6e-7 of differences 0.015 rad before the dead point of a slider-crank, where
//!   the full step is 4e-3 off; tested);
//! - the load tables' slope at theta (piecewise linear: the interval's, the right derivative
//!   at a table angle) times the loads' columns, which are exact (above): the tables'
//!   kinks would otherwise spoil the differences.
//!
//! Analytic derivatives (the link jerks for d a0/dtheta, dK/dtheta per element from
//! dT/dtheta, K_G's and the exact level's internal forces along) would need the same chain
//! through every level's formulas; the difference of the code's own formulas follows each of
//! them as it is and is the documented approximation of this column.

use super::{
    DriveInputs, DrivenSimulation, MAX_CRANK_ACCELERATION, MAX_CRANK_SPEED, SimulationError,
};
use crate::fem::assembly::{FemError, ModelLevel};
use crate::motion::CrankMotion;

/// Errors of the sensitivity computations.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensitivityError {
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
    /// Crank angle \[rad\] (prescribed-angle drive).
    CrankAngle,
    /// Crank speed [rad/s] (prescribed-angle drive).
    CrankSpeed,
    /// Crank acceleration [rad/s^2] (prescribed-angle drive).
    CrankAcceleration,
    /// Input torque on the crank [N m] (torque drive).
    Torque,
    /// Run-time part of load `index` (mechanism order): `component` 0 force X \[N\], 1 force Y
    /// \[N\], 2 moment [N m].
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

/// Largest step of the crank angle's extrapolated differences \[rad\] (module doc), levels
/// linear and stiffened.
pub const ANGLE_STEP: f64 = 0.02;
/// The same at the exact level \[rad\], whose outputs carry more round-off (module doc).
pub const EXACT_ANGLE_STEP: f64 = 0.04;

/// The crank angle's step at `level` \[rad\].
pub fn angle_step(level: ModelLevel) -> f64 {
    if level == ModelLevel::Exact {
        EXACT_ANGLE_STEP
    } else {
        ANGLE_STEP
    }
}
/// Most halvings of [`ANGLE_STEP`] where a point cannot be assembled.
const ANGLE_STEP_HALVINGS: usize = 4;

/// Evaluation points (offsets from the input's value) and the weights of the exact
/// derivative at offset 0 of a polynomial through them.
struct Stencil {
    offsets: Vec<f64>,
    weights: Vec<f64>,
}

/// Spacing of the crank acceleration's two points, relative to max(1, |alpha|): wide,
/// because the outputs are affine in it and a wide spacing divides their round-off. Its
/// column is the effective inertia with the elastic dofs free, 2.9e-7 kg m^2 at the default
/// mesh, against torques of 1e3 N m whose round-off (about 2e-10 N m) a unit spacing carried
/// into the fourth digit.
const ACCELERATION_SPACING: f64 = 1e6;

/// The points for an input of value `value`, its degree `degree` (1 or at most 4) and the
/// largest magnitude `bound` the simulation accepts: spacing `spacing` max(1, |value|) for
/// degree 1 (at most half the bound), a quarter of max(1, |value|) for degree 4, centred
/// where the points stay within the bound, else on the side towards zero.
fn stencil(value: f64, degree: usize, bound: f64, spacing: f64) -> Stencil {
    let toward_zero = if value > 0.0 { -1.0 } else { 1.0 };
    if degree <= 1 {
        let s = (spacing * value.abs().max(1.0)).min(0.5 * bound);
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
        Known::CrankAngle => {
            // The loads held at their values at the communication point's angle: the
            // run-time parts take up the change of the tables.
            let core = sim.core();
            let here = core.loads_at(inputs.crank.angle);
            let slopes = core.load_slopes_at(inputs.crank.angle);
            inputs.crank.angle += offset;
            let there = core.loads_at(inputs.crank.angle);
            let mut copy = sim.clone_box();
            // Their slopes too (level stiffened's rate of the kineto-static forces).
            if !slopes.is_empty() {
                copy.hold_load_slopes(Some(slopes));
            }
            for (index, (a, b)) in here.iter().zip(&there).enumerate() {
                if a != b {
                    let (force, moment) = core.load_input(index);
                    copy.set_load_input(
                        index,
                        [force[0] + (a.0[0] - b.0[0]), force[1] + (a.0[1] - b.0[1])],
                        moment + (a.1 - b.1),
                    )?;
                }
            }
            return Ok(copy.settled(&inputs)?);
        }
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
    if known == Known::CrankAngle {
        return angle_derivatives(sim, inputs, outputs);
    }
    let stencil = match known {
        Known::CrankAngle => unreachable!("the crank angle is differentiated above"),
        Known::CrankSpeed => stencil(value, 4, MAX_CRANK_SPEED, 1.0),
        Known::CrankAcceleration => stencil(value, 1, MAX_CRANK_ACCELERATION, ACCELERATION_SPACING),
        // The torque's and the loads' columns are large against the outputs' round-off (the
        // torque's is the inverse effective inertia); a wide spacing of a load would also
        // build the stiffened level's K_G from a load far beyond the mechanism's.
        Known::Torque | Known::Load { .. } => stencil(value, 1, f64::MAX, 1.0),
    };
    combine(sim, inputs, known, &stencil, outputs)
}

/// `partial_derivatives` of `stencil`'s points: sum of weight * outputs at each offset.
fn combine(
    sim: &dyn DrivenSimulation,
    inputs: &DriveInputs,
    known: Known,
    stencil: &Stencil,
    outputs: &dyn Fn(&dyn DrivenSimulation) -> Vec<f64>,
) -> Result<Vec<f64>, SensitivityError> {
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

/// The crank angle's points for step `h` \[rad\] at angle `angle`: 0, +-h/4, +-h/2, +-h as
/// represented, and the Lagrange derivative weights at 0 (exact to degree 6); the weight at 0
/// is 0 exactly where the represented points are symmetric.
fn angle_stencil(angle: f64, h: f64) -> Stencil {
    let offsets: Vec<f64> = [-1.0, -0.5, -0.25, 0.0, 0.25, 0.5, 1.0]
        .iter()
        .map(|k| (angle + k * h) - angle)
        .collect();
    let mut weights = lagrange_derivative_weights(&offsets);
    let n = offsets.len();
    if (0..n).all(|i| offsets[i] == -offsets[n - 1 - i]) {
        // Antisymmetric: the centre's weight is a sum that cancels, and its round-off would
        // cost one evaluation.
        weights[n / 2] = 0.0;
        for i in 0..n / 2 {
            let w = 0.5 * (weights[n - 1 - i] - weights[i]);
            weights[i] = -w;
            weights[n - 1 - i] = w;
        }
    }
    Stencil { offsets, weights }
}

/// The crank angle's column (module doc): the extrapolated difference with the loads held,
/// the step halved where a point cannot be assembled, plus the load tables' slopes times the
/// loads' exact columns.
fn angle_derivatives(
    sim: &dyn DrivenSimulation,
    inputs: &DriveInputs,
    outputs: &dyn Fn(&dyn DrivenSimulation) -> Vec<f64>,
) -> Result<Vec<f64>, SensitivityError> {
    let angle = inputs.crank.angle;
    let largest = angle_step(sim.core().options().level);
    let mut h = largest;
    let mut result = loop {
        match combine(
            sim,
            inputs,
            Known::CrankAngle,
            &angle_stencil(angle, h),
            outputs,
        ) {
            Ok(result) if h == largest => break result,
            // A point at most 2 h away could not be assembled: the outputs are singular there
            // (a dead point), and the extrapolation's error grows with (h / distance)^6, so
            // the points keep within a quarter of the way to it.
            Ok(_) => {
                break combine(
                    sim,
                    inputs,
                    Known::CrankAngle,
                    &angle_stencil(angle, 0.25 * h),
                    outputs,
                )?;
            }
            Err(SensitivityError::Simulation(SimulationError::Kinematics(_)))
                if h > largest / (1u32 << ANGLE_STEP_HALVINGS) as f64 =>
            {
                h *= 0.5
            }
            Err(e) => return Err(e),
        }
    };
    for (index, (force, moment)) in sim.core().load_slopes_at(angle).into_iter().enumerate() {
        for (component, slope) in [force[0], force[1], moment].into_iter().enumerate() {
            if slope == 0.0 {
                continue;
            }
            let column =
                partial_derivatives(sim, inputs, Known::Load { index, component }, outputs)?;
            if result.is_empty() {
                result = vec![0.0; column.len()];
            }
            for (r, c) in result.iter_mut().zip(&column) {
                *r += slope * c;
            }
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
            let st = stencil(value, 4, 1e4, 1.0);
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
        let st = stencil(9e3, 4, 1e4, 1.0);
        assert!(st.offsets.iter().all(|o| *o <= 0.0));
        let st = stencil(-1e8, 1, 1e8, 1.0);
        assert!(st.offsets[1] > 0.0);
        // A wide spacing stays within the bound: at most half of it, towards zero near it.
        for value in [0.0, 30.0, -7e7, 9.9e7] {
            let st = stencil(value, 1, 1e8, 1e6);
            let point = value + st.offsets[1];
            assert!(
                point.abs() <= 1e8 && st.offsets[1].abs() >= 1e6,
                "{value}: {point}"
            );
        }
        // The crank angle's points: exact to degree 6, at a small and a large angle (whose
        // points are rounded: the centre then weighs in).
        let p =
            |t: f64| 1.0 + t - 0.5 * t * t + t.powi(3) / 6.0 - 2.0 * t.powi(5) + 3.0 * t.powi(6);
        for angle in [0.3, 1e5] {
            let st = angle_stencil(angle, ANGLE_STEP);
            assert_eq!(st.offsets.len(), 7);
            let d: f64 = st
                .offsets
                .iter()
                .zip(&st.weights)
                .map(|(o, w)| w * p(*o))
                .sum();
            assert!((d - 1.0).abs() < 1e-12, "{angle}: {d}");
        }
        assert_eq!(angle_stencil(0.0, ANGLE_STEP).weights[3], 0.0);
    }

    fn angle_run(beta: f64, level: ModelLevel) -> (AngleDrivenSimulation, DriveInputs) {
        angle_run_on(beta, level, 1)
    }

    /// The same with `elements` elements per link.
    fn angle_run_on(
        beta: f64,
        level: ModelLevel,
        elements: usize,
    ) -> (AngleDrivenSimulation, DriveInputs) {
        let mut mechanism = Mechanism::four_bar_benchmark();
        mechanism.set_elements_per_link(elements);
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
    /// mode, with and without damping, at every level (the stiffened level's K_G has no crank
    /// acceleration's share).
    #[test]
    fn torque_over_crank_acceleration_is_the_effective_inertia() {
        let levels = [ModelLevel::Linear, ModelLevel::Stiffened, ModelLevel::Exact];
        let cases = [(0.0, 1), (2e-4, 1), (2e-4, 12)];
        for ((beta, elements), level) in cases.into_iter().flat_map(|c| levels.map(|l| (c, l))) {
            let (sim, inputs) = angle_run_on(beta, level, elements);
            let d = partial_derivatives(
                &sim,
                &inputs,
                Known::CrankAcceleration,
                &torque_and_reactions,
            )
            .unwrap();
            let inertia = effective_inertia(&sim).unwrap();
            assert!(inertia > 0.0);
            // Without a rotor the effective inertia (3.3e-6 kg m^2 on the seed mesh, 2.9e-7 at
            // 12 elements per link: the crank's root section) is a small remainder of the
            // rigid q^T M q, and both sides carry its round-off: 1.3e-12 and 7e-12 of it
            // (with a unit spacing of the crank acceleration the torque's round-off reached
            // 8e-4 of it after a run at the FMU's defaults).
            assert!(
                (d[0] - inertia).abs() <= 1e-10 * inertia,
                "{level}, beta {beta}, {elements} el.: {} against {inertia}",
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
    }

    /// Torque, crank acceleration, kinetic energy, reactions, strain energy, every probe's
    /// deflection, stress, axial and shear force, every slider's position, speed and
    /// acceleration.
    fn many_outputs(s: &dyn DrivenSimulation) -> Vec<f64> {
        let c = s.core();
        let mut out = torque_and_reactions(s);
        out.push(c.strain_energy());
        for p in 0..c.probe_count() {
            let r = c.probe(p);
            out.extend([r.deflection, r.stress, r.axial_force, r.shear_force]);
        }
        for k in 0..c.slider_count() {
            out.extend([
                c.slider_position(k),
                c.slider_speed(k),
                c.slider_acceleration(k),
            ]);
        }
        out
    }

    fn slider_gas_run(level: ModelLevel, angle: f64) -> (AngleDrivenSimulation, DriveInputs) {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/examples/slider_crank_gas.json"
        ))
        .unwrap();
        let mechanism = Mechanism::from_json(&text).unwrap();
        let options = ModelOptions {
            level,
            ..Default::default()
        };
        let mut sim = AngleDrivenSimulation::new(mechanism, options).unwrap();
        let inputs = DriveInputs {
            crank: CrankMotion {
                angle,
                speed: SPEED,
                acceleration: 0.0,
            },
            ..Default::default()
        };
        sim.start(&inputs, Start::QuasiStatic).unwrap();
        sim.advance_with(2e-3, &inputs, 1e-4).unwrap();
        let inputs = DriveInputs {
            crank: CrankMotion {
                acceleration: 40.0,
                ..sim.crank()
            },
            ..inputs
        };
        (sim, inputs)
    }

    /// Central difference of fourth order at step `h` of the answered outputs in the angle,
    /// the tables moving with it (no table angle within 2 h).
    fn angle_differences(sim: &dyn DrivenSimulation, inputs: &DriveInputs, h: f64) -> Vec<f64> {
        let at = |offset: f64| {
            let mut moved = *inputs;
            moved.crank.angle += offset;
            many_outputs(sim.settled(&moved).unwrap().as_ref())
        };
        let (p1, m1, p2, m2) = (at(h), at(-h), at(2.0 * h), at(-2.0 * h));
        (0..p1.len())
            .map(|i| (m2[i] - 8.0 * m1[i] + 8.0 * p1[i] - p2[i]) / (12.0 * h))
            .collect()
    }

    /// The largest of |a_i - b_i| / size_i, size_i = max(|a_i|, |output_i|) (the output's own
    /// size per radian: some outputs hardly move with the angle), and its index.
    fn worst(a: &[f64], b: &[f64], outputs: &[f64]) -> (f64, usize) {
        (0..a.len()).fold((0.0, 0), |(w, k), i| {
            let size = a[i].abs().max(outputs[i].abs()).max(1e-300);
            let e = (a[i] - b[i]).abs() / size;
            if e > w { (e, i) } else { (w, k) }
        })
    }

    fn extrapolated(sim: &dyn DrivenSimulation, inputs: &DriveInputs, h: f64) -> Vec<f64> {
        let st = angle_stencil(inputs.crank.angle, h);
        combine(sim, inputs, Known::CrankAngle, &st, &many_outputs).unwrap()
    }

    /// The crank angle's column at the three levels, on the benchmark four-bar (damped) and
    /// the slider-crank with its gas-force table (no table angle within the differences'
    /// reach): the loads' held part the same at half the step to 1e-8 of each output's size
    /// (measured at most 3.4e-9, the strain energy's; the exact level 1e-7, measured 3.8e-8
    /// on a slider-crank reaction), and the column equal to fourth-order central differences
    /// at 1e-3 rad of the answered outputs, the tables moving with the angle, to 1e-8
    /// (measured at most 3.3e-9: the differences' own error; the exact level 1e-6, measured
    /// 1.9e-7, its round-off over the step).
    #[test]
    fn angle_column_converges_and_matches_differences() {
        for level in [ModelLevel::Linear, ModelLevel::Stiffened, ModelLevel::Exact] {
            let (sim, inputs) = angle_run(2e-4, level);
            check_angle_column(&sim, &inputs, &format!("benchmark {level}"));
            let (sim, inputs) = slider_gas_run(level, 0.625);
            let phase = inputs.crank.angle.to_degrees().rem_euclid(2.0);
            assert!(phase > 0.5 && phase < 1.5, "{phase}");
            check_angle_column(&sim, &inputs, &format!("slider-crank {level}"));
        }
    }

    fn check_angle_column(sim: &dyn DrivenSimulation, inputs: &DriveInputs, what: &str) {
        let d = partial_derivatives(sim, inputs, Known::CrankAngle, &many_outputs).unwrap();
        let values = many_outputs(sim.settled(inputs).unwrap().as_ref());
        // The loads held: without tables the column itself.
        let h = angle_step(sim.core().options().level);
        let held = extrapolated(sim, inputs, h);
        if sim
            .core()
            .mechanism()
            .loads
            .iter()
            .all(|l| l.table.is_none())
        {
            assert_eq!(d, held);
        }
        let (step, i) = worst(&held, &extrapolated(sim, inputs, 0.5 * h), &values);
        let (differences, j) = worst(&d, &angle_differences(sim, inputs, 1e-3), &values);
        eprintln!(
            "{what}: half step {step:.1e} (output {i}), differences {differences:.1e} (output {j})"
        );
        // The exact level's outputs carry a round-off of about 1e-12 of the reactions'
        // size (its internal forces are differences of the positions R0 + delta), which
        // the differences divide by their step.
        let exact = sim.core().options().level == ModelLevel::Exact;
        let (step_bound, differences_bound) = if exact { (1e-7, 1e-6) } else { (1e-8, 1e-8) };
        assert!(step < step_bound, "{what}: {step:e} at output {i}");
        assert!(
            differences < differences_bound,
            "{what}: {differences:e} at output {j}"
        );
        // The torque's column is not small: the configuration matters.
        assert!(
            d[0].abs() > 1e-3 * values[0].abs(),
            "{what}: {} {}",
            d[0],
            values[0]
        );
    }

    /// At a table angle the column is the right derivative: continuous from the right, and
    /// from the left it differs by the jump of the tables' slope times the loads' columns.
    #[test]
    fn angle_column_takes_the_tables_right_slope() {
        let (sim, inputs) = slider_gas_run(ModelLevel::Linear, 0.625);
        let at = |angle: f64| {
            let mut moved = inputs;
            moved.crank.angle = angle;
            partial_derivatives(&sim, &moved, Known::CrankAngle, &many_outputs).unwrap()
        };
        let kink = 36f64.to_radians();
        let (right, left, here) = (at(kink + 1e-9), at(kink - 1e-9), at(kink));
        let table = sim.core().mechanism().loads[0].table.clone().unwrap();
        let (jump_force, jump_moment) = {
            let (r, m_r) = table.slope(kink + 1e-9);
            let (l, m_l) = table.slope(kink - 1e-9);
            ([l[0] - r[0], l[1] - r[1]], m_l - m_r)
        };
        assert_eq!(table.slope(kink), table.slope(kink + 1e-9));
        assert!(jump_force[0] != 0.0 || jump_force[1] != 0.0);
        let mut expected = right.clone();
        for (component, jump) in [jump_force[0], jump_force[1], jump_moment]
            .into_iter()
            .enumerate()
        {
            if jump == 0.0 {
                continue;
            }
            let mut moved = inputs;
            moved.crank.angle = kink;
            let column = partial_derivatives(
                &sim,
                &moved,
                Known::Load {
                    index: 0,
                    component,
                },
                &many_outputs,
            )
            .unwrap();
            for (e, c) in expected.iter_mut().zip(&column) {
                *e += jump * c;
            }
        }
        let values = many_outputs(sim.settled(&inputs).unwrap().as_ref());
        let (e, i) = worst(&here, &right, &values);
        assert!(e < 1e-7, "right: {e:e} at {i}");
        let (e, i) = worst(&left, &expected, &values);
        assert!(e < 1e-7, "left: {e:e} at {i}");
    }

    /// Close to a dead point the points beyond it cannot be assembled: the step is halved and
    /// the column still follows the differences (a slider-crank whose rod cannot reach its
    /// offset guide below sin(theta) = -2/3, 0.015 rad before that angle).
    #[test]
    fn angle_column_halves_its_step_before_a_dead_point() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/examples/slider_crank.json"
        ))
        .unwrap();
        let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
        // Crank 0.15 m, rod 0.3 m, guide 0.2 m above the pivot.
        value["sliders"][0]["point"] = serde_json::json!([0.0, 0.2]);
        value["joints"][2]["guess"] = serde_json::json!([0.37, 0.2]);
        let mechanism = Mechanism::from_json(&value.to_string()).unwrap();
        let limit = std::f64::consts::PI + (2.0f64 / 3.0).asin();
        let mut sim = AngleDrivenSimulation::new(mechanism, ModelOptions::default()).unwrap();
        let inputs = DriveInputs {
            crank: CrankMotion {
                angle: limit - 0.015,
                speed: 10.0,
                acceleration: 0.0,
            },
            ..Default::default()
        };
        sim.start(&inputs, Start::QuasiStatic).unwrap();
        // The full step reaches past the dead point.
        let full = angle_stencil(inputs.crank.angle, ANGLE_STEP);
        assert!(combine(&sim, &inputs, Known::CrankAngle, &full, &many_outputs).is_err());
        let d = partial_derivatives(&sim, &inputs, Known::CrankAngle, &many_outputs).unwrap();
        let values = many_outputs(sim.settled(&inputs).unwrap().as_ref());
        let fd = angle_differences(&sim, &inputs, 1e-4);
        let (e, i) = worst(&d, &fd, &values);
        eprintln!("before the dead point: {e:.1e} (output {i})");
        assert!(e < 1e-5, "{e:e} at output {i}");
    }

    /// The tables' slope is the interval's, per radian, and periodic.
    #[test]
    fn load_table_slope_is_the_intervals() {
        let table = crate::mechanism::LoadTable {
            crank_angle_deg: vec![10.0, 100.0, 250.0],
            force_x: vec![1.0, 4.0, -2.0],
            force_y: vec![],
            moment: vec![0.0, 0.0, 6.0],
        };
        let deg = 1f64.to_radians();
        for (angle, fx, m) in [
            (50.0, 3.0 / 90.0, 0.0),
            (100.0, -6.0 / 150.0, 6.0 / 150.0),
            (300.0, 3.0 / 120.0, -6.0 / 120.0),
            (5.0, 3.0 / 120.0, -6.0 / 120.0),
            (50.0 + 720.0, 3.0 / 90.0, 0.0),
            (50.0 - 360.0, 3.0 / 90.0, 0.0),
        ] {
            let (f, moment) = table.slope(angle * deg);
            assert!((f[0] * deg - fx).abs() < 1e-14, "{angle}: {f:?}");
            assert_eq!(f[1], 0.0);
            assert!((moment * deg - m).abs() < 1e-14, "{angle}: {moment}");
            // Within the interval: the values' difference quotient.
            let (a, _) = table.value(angle * deg + 1e-3);
            let (b, _) = table.value(angle * deg + 2e-3);
            assert!(((b[0] - a[0]) / 1e-3 - f[0]).abs() < 1e-9 * f[0].abs().max(1.0));
        }
    }
}
