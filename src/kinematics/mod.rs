//! Rigid-body kinematics of a planar linkage of rigid bodies (binary links, and rigid bodies
//! with several joints at local coordinates) joined by revolute joints and sliding on ground
//! guides, one body (the crank) driven by a prescribed angle about a ground pivot.
//!
//! The unknowns are the natural coordinates q \[m\]: the global positions of the moving joints.
//! The equations are constraint kinds ([`constraints`]): the driver places the crank's second
//! joint, every other body keeps the distance between its first two joints, each further
//! joint of a rigid body is fixed in their frame, and each slider stays on its guide. For
//! binary links alone:
//!
//! ```text
//! crank A-B:        q_B - p_A - L (cos theta, sin theta)  = 0
//! other link 0-1:   (|p_1 - p_0|^2 - L^2) / (2 L)         = 0
//! ```
//!
//! A linkage of mobility one ([`topology`]) gives a square system g(q, theta) = 0 with
//! Jacobian J = dg/dq. Positions come from Newton's method ([`solver`]) continued from the
//! last solution (with a tangent predictor and sub-steps of at most 10 degrees, so the
//! assembly branch is kept), velocities from J qdot = -g_theta omega and accelerations from
//! J qddot = -(Jdot qdot + g_theta_theta omega^2 + g_theta alpha).
//!
//! Crank angles of any size: positions depend on the crank angle only through its sine and
//! cosine, so a crank that turns fully has the same configuration modulo whole revolutions. A
//! change of the crank angle by more than half a revolution is continued over its phase
//! difference ([`phase`], at most half a revolution) once the crank is known to turn fully (a
//! trial revolution from the current configuration that returns to it; it also gives every
//! body's whole turns per crank revolution, which the body angles gain with each skipped
//! revolution). A crank that cannot turn fully is continued the whole way, as before, and
//! locks at its dead point. [`Kinematics::solve`] does not allocate.
//!
//! A slider-crank with an offset guide and a triangular plate riding on the rod's pin, as a
//! description builder would state it:
//!
//! ```
//! use ked_fmu::kinematics::{BodyJoint, BodySpec, JointSpec, Kinematics, LinkSpec, Linkage, SliderSpec};
//! use ked_fmu::motion::{CrankMotion, LinkMotion};
//!
//! let joint = |name: &str, ground: Option<[f64; 2]>, guess: [f64; 2]| JointSpec {
//!     name: name.into(),
//!     ground,
//!     guess,
//! };
//! let linkage = Linkage {
//!     joints: vec![
//!         joint("A", Some([0.0, 0.0]), [0.0, 0.0]), // crank pivot
//!         joint("B", None, [0.3, 0.0]),             // crank pin
//!         joint("C", None, [1.3, 0.1]),             // slider pin (guess: right of B)
//!     ],
//!     links: vec![
//!         LinkSpec { name: "crank".into(), joints: [0, 1], length: 0.3 },
//!     ],
//!     // The rod as a rigid body: B and C on its local x axis, the frame at B.
//!     bodies: vec![BodySpec {
//!         name: "rod".into(),
//!         joints: vec![
//!             BodyJoint { joint: 1, local: [0.0, 0.0] },
//!             BodyJoint { joint: 2, local: [1.0, 0.0] },
//!         ],
//!     }],
//!     // C slides on the horizontal line 0.1 m above the pivot.
//!     sliders: vec![SliderSpec {
//!         name: "slider".into(),
//!         joint: 2,
//!         point: [0.0, 0.1],
//!         direction: [1.0, 0.0],
//!     }],
//!     driver: 0,
//!     reference_crank_angle: 0.0,
//! };
//! let mut kinematics = Kinematics::new(linkage).unwrap();
//! let mut motions = vec![LinkMotion::default(); kinematics.body_count()];
//! let crank = CrankMotion { angle: 1e5, speed: 62.8, acceleration: 0.0 };
//! kinematics.solve(&crank, &mut motions).unwrap();
//! let c = kinematics.joint_positions()[2];
//! assert!((c[1] - 0.1).abs() < 1e-12);
//! // The rod's frame carries C at its local (1, 0).
//! let via_rod = motions[1].local_point_position([1.0, 0.0]);
//! assert!((via_rod[0] - c[0]).abs() < 1e-12 && (via_rod[1] - c[1]).abs() < 1e-12);
//! ```

use std::f64::consts::{PI, TAU};

use nalgebra::DVector;
use thiserror::Error;

use crate::motion::{CrankMotion, LinkMotion};
use crate::shown::Shown;

mod closed_form;
mod constraints;
mod phase;
mod solver;
#[cfg(test)]
mod tests;
mod topology;

pub use closed_form::{
    FourBarAngles, SliderCrankMotion, four_bar_closed_form, slider_crank_closed_form,
};
use solver::{Work, lu_factor, lu_solve};
use topology::Topology;

/// Loop-closure tolerance, relative to each link's length.
pub const RESIDUAL_TOLERANCE: f64 = 1e-12;
/// 1-norm condition number of the Jacobian above which an assembled configuration is singular
/// (a dead or toggle position): its velocities are undefined.
pub const SINGULAR_CONDITION: f64 = 1e12;
/// Largest crank increment of one continuation sub-step \[rad\] (10 degrees).
const MAX_SUBSTEP: f64 = PI / 18.0;
/// Smallest crank sub-step before continuation gives up \[rad\].
const MIN_SUBSTEP: f64 = 1e-10;
/// Most continuation sub-steps in one call.
const MAX_SUBSTEPS: usize = 100_000;
/// Condition number of the last reached configuration above which a failed continuation is
/// reported as a dead point ([`KinematicsError::Locked`]) rather than a failed assembly.
const DEAD_POINT_CONDITION: f64 = 1e4;
/// Largest rotation of any link in one accepted sub-step \[rad\].
const MAX_ROTATION_PER_SUBSTEP: f64 = 1.0;
/// Largest Newton correction in an accepted sub-step, as a fraction of the predictor step.
const MAX_CORRECTION_RATIO: f64 = 0.5;
/// Tolerance on a saved link angle against its joint positions \[rad\].
const ANGLE_CONSISTENCY: f64 = 1e-9;
/// Largest distance between the configurations before and after a trial revolution for the
/// crank to count as turning fully, relative to the linkage's size.
const REVOLUTION_CLOSURE: f64 = 1e-8;

/// A joint of the linkage.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpec {
    pub name: String,
    /// Fixed position of a ground pivot \[m\]; None for a moving joint.
    pub ground: Option<[f64; 2]>,
    /// Approximate position at the reference crank angle \[m\] (selects the assembly branch);
    /// ignored for ground joints and for the driven link's second joint.
    pub guess: [f64; 2],
}

/// A rigid binary link between two joints (indices into `joints`); local x from `joints[0]` to
/// `joints[1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkSpec {
    pub name: String,
    pub joints: [usize; 2],
    /// Distance between the two joints \[m\].
    pub length: f64,
}

/// A joint of a rigid body and where it sits on the body.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyJoint {
    /// Index into [`Linkage::joints`].
    pub joint: usize,
    /// Position of the joint in the body frame \[m\].
    pub local: [f64; 2],
}

/// A rigid body carrying two or more joints at fixed positions in its own frame (a ternary
/// plate, a bell-crank, a straight link with a joint between its ends). Its motion is that of
/// the frame the `local` coordinates are given in. At most one of its joints may be a ground
/// pivot; its first two joints must be distinct points.
#[derive(Debug, Clone, PartialEq)]
pub struct BodySpec {
    pub name: String,
    pub joints: Vec<BodyJoint>,
}

/// A prismatic joint: the moving joint `joint` slides on a straight guide fixed to the ground,
/// the line through `point` along `direction` (anywhere on the line, no end stops). A body
/// pinned at that joint (a connecting rod) turns about it; the slider block itself only
/// translates.
#[derive(Debug, Clone, PartialEq)]
pub struct SliderSpec {
    pub name: String,
    /// Index into [`Linkage::joints`] of a moving joint.
    pub joint: usize,
    /// A point of the guide line \[m\].
    pub point: [f64; 2],
    /// Direction of the guide line (any length but zero) [-].
    pub direction: [f64; 2],
}

/// A planar linkage of rigid bodies, revolute joints and sliders, driven by one crank.
///
/// The bodies are the binary `links` followed by the rigid `bodies`: body i < links.len() is
/// `links[i]`, body links.len() + b is `bodies[b]`. [`Kinematics::solve`] writes one motion per
/// body in that order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Linkage {
    pub joints: Vec<JointSpec>,
    pub links: Vec<LinkSpec>,
    /// Rigid bodies with any number of joints (after the links in body order).
    pub bodies: Vec<BodySpec>,
    /// Prismatic joints on ground guides.
    pub sliders: Vec<SliderSpec>,
    /// Index of the driven body (the crank) in body order; its first joint must be a ground
    /// pivot; the crank angle is the angle of its local x axis from global X \[rad\] (for a
    /// link, the direction from its first joint to its second).
    pub driver: usize,
    /// Crank angle at which the `guess` positions hold \[rad\].
    pub reference_crank_angle: f64,
}

/// `mobility` explained for [`KinematicsError::WrongMobility`].
fn mobility_hint(mobility: i64) -> &'static str {
    if mobility > 1 {
        "it moves with more freedom than one crank drives (add a link or a slider)"
    } else {
        "it is a structure or over-constrained (remove a link or a slider)"
    }
}

/// Why a linkage was rejected or could not be moved.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum KinematicsError {
    /// The path derivatives were asked for before a configuration was solved (with the jerks
    /// asked for).
    #[error(
        "the path derivatives are not known: no configuration has been solved with the jerks yet"
    )]
    NoPath,
    /// `Linkage::driver` is not a link index.
    #[error("the driven link index {index} is out of range: the linkage has {links} links")]
    UnknownDriver { index: usize, links: usize },
    /// A link length \[m\] is zero, negative or not finite.
    #[error("link `{link}` has length {length} m; a length must be finite and positive")]
    InvalidLength { link: String, length: f64 },
    /// A link names a joint index past the end of `joints`.
    #[error("link `{link}` refers to joint {index}, which does not exist")]
    UnknownJoint { link: String, index: usize },
    /// Both ends of a link are the same joint.
    #[error("link `{link}` joins joint {joint} to itself")]
    RepeatedJoint { link: String, joint: usize },
    /// Both ends of a link are ground pivots: it belongs to the frame, not the linkage.
    #[error("link `{link}` joins two ground pivots")]
    GroundedLink { link: String },
    /// The driven link's first joint is not a ground pivot.
    #[error("the driven link `{link}` does not start at a ground pivot")]
    DriverNotGrounded { link: String },
    /// A ground position or guess \[m\] is not finite.
    #[error("joint `{joint}` has a non-finite ground position or guess")]
    InvalidPosition { joint: String },
    /// A moving joint is not an end of any link.
    #[error("moving joint `{joint}` belongs to no link")]
    UnconnectedJoint { joint: String },
    /// Two joints share a name.
    #[error("more than one joint is named `{name}`")]
    DuplicateJoint { name: String },
    /// Two links share a name.
    #[error("more than one link is named `{name}`")]
    DuplicateLink { name: String },
    /// The mobility 2 (moving joints) - (constraints) is not 1, counting 1 constraint per
    /// link, 1 + 2 (joints - 2) per rigid body and 1 per slider: with one crank driven the
    /// equations would not match the 2 unknowns per moving joint. 0 or less: a structure; 2 or
    /// more: under-determined.
    #[error(
        "the linkage has mobility {mobility}; a linkage driven by one crank needs mobility 1 \
         (2 coordinates per moving joint minus 1 per link, 1 + 2 per joint beyond the second \
         of a rigid body, 1 per slider): {}",
        mobility_hint(*mobility)
    )]
    WrongMobility { mobility: i64 },
    /// A rigid body lists fewer than two joints.
    #[error("rigid body `{body}` has {count} joints; a body needs at least two")]
    TooFewBodyJoints { body: String, count: usize },
    /// A joint's local position \[m\] on a rigid body is not finite.
    #[error("rigid body `{body}` places joint `{joint}` at a non-finite local position")]
    InvalidLocalPosition { body: String, joint: String },
    /// A slider names a joint index past the end of `joints`.
    #[error("slider `{slider}` refers to joint {index}, which does not exist")]
    UnknownSliderJoint { slider: String, index: usize },
    /// A slider's joint is a ground pivot: it cannot slide.
    #[error("slider `{slider}` is on ground pivot `{joint}`; a slider's joint must move")]
    SliderOnGroundPivot { slider: String, joint: String },
    /// A slider's guide point \[m\] or direction is not finite, or the direction is zero.
    #[error("slider `{slider}` has a non-finite guide point or a zero or non-finite direction")]
    InvalidGuide { slider: String },
    /// Two sliders share a name.
    #[error("more than one slider is named `{name}`")]
    DuplicateSlider { name: String },
    /// A reference or restored crank angle \[rad\] is not finite.
    #[error("crank angle {angle} rad is not finite")]
    InvalidCrankAngle { angle: f64 },
    /// A crank angle, speed or acceleration passed to `solve` is not finite.
    #[error("crank motion {motion:?} is not finite")]
    InvalidCrankMotion { motion: CrankMotion },
    /// No configuration closes the loops at `crank_angle` \[rad\] (from the guesses in
    /// [`Kinematics::new`], or by continuation in [`Kinematics::solve`]); `residual` is the
    /// smallest largest loop-closure error relative to its link's length that was reached.
    #[error(
        "the linkage cannot be assembled at crank angle {} rad \
         (relative loop-closure residual {residual})",
        Shown(*crank_angle)
    )]
    CannotAssemble { crank_angle: f64, residual: f64 },
    /// A dead or toggle position: the Jacobian's 1-norm condition number `condition` is too
    /// large (infinite when exactly singular). `crank_angle` \[rad\] is where the linkage locks:
    /// the dead point that continuation reached (within 1e-10 rad) when the requested angle
    /// lies beyond it, or the requested or reference angle when the configuration there is
    /// singular.
    #[error(
        "the linkage locks at crank angle {} rad \
         (Jacobian condition number {condition}): a dead or toggle position",
        Shown(*crank_angle)
    )]
    Locked { crank_angle: f64, condition: f64 },
    /// The slice of link motions given to `solve` does not have one entry per body (links,
    /// then rigid bodies).
    #[error("motions are wanted for {found} links but the linkage has {expected}")]
    MotionCount { expected: usize, found: usize },
    /// A configuration has neither 2 values per joint nor that plus 1 per body.
    #[error(
        "a configuration holds {expected} positions or {with_angles} positions and angles, \
         not {found} values"
    )]
    ConfigurationLength {
        expected: usize,
        with_angles: usize,
        found: usize,
    },
    /// A configuration value is not finite.
    #[error("configuration value {index} is not finite")]
    NonFiniteConfiguration { index: usize },
    /// A configuration places a ground pivot elsewhere than the linkage does.
    #[error("the configuration moves ground pivot `{joint}`")]
    GroundPivotMoved { joint: String },
    /// A configuration's positions do not close the loops at its crank angle \[rad\] to the
    /// tolerance; `residual` is relative to the link lengths.
    #[error(
        "the configuration does not close the loops at crank angle {} rad \
         (relative residual {residual})",
        Shown(*crank_angle)
    )]
    ConfigurationNotClosed { crank_angle: f64, residual: f64 },
    /// A configuration's link angle \[rad\] is not the direction of its joints (up to whole
    /// turns; the crank's must equal the crank angle).
    #[error("the configuration's angle {angle} rad of link `{link}` disagrees with its joints")]
    ConfigurationAngle { link: String, angle: f64 },
}

/// rho = R(angle) r_0 of a rigid body's frame (its origin is P_0 - rho) from the difference `d`
/// of its first two joints: R(angle) = R(angle(d)) R(-offset) \[m\].
fn frame_offset(frame: &topology::Frame, d: [f64; 2]) -> [f64; 2] {
    let r0 = frame.first;
    let norm = d[0].hypot(d[1]);
    let u = [d[0] / norm, d[1] / norm];
    let [co, so] = frame.offset_direction;
    let (c, s) = (u[0] * co + u[1] * so, u[1] * co - u[0] * so);
    [c * r0[0] - s * r0[1], s * r0[0] + c * r0[1]]
}

/// `raw` shifted by a multiple of 2 pi to lie within pi of `previous` \[rad\].
fn unwrap_angle(raw: f64, previous: f64) -> f64 {
    raw + TAU * ((previous - raw) / TAU).round()
}

fn max_abs_difference(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    a.iter()
        .zip(b.iter())
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
}

/// What a trial revolution found about the crank on the current assembly branch.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Rotation {
    /// Not tried since the branch was last set.
    Unknown,
    /// The crank turns fully and every configuration returns after one revolution; the whole
    /// turns of each body per crank revolution are in `Kinematics::windings`.
    Full,
    /// The crank cannot turn fully (or the branch does not close after one revolution).
    Partial,
}

/// Rigid-body kinematics of a validated linkage, holding the current assembly branch.
#[derive(Debug, Clone)]
pub struct Kinematics {
    linkage: Linkage,
    topo: Topology,
    work: Work,
    /// Crank angle of the current configuration \[rad\].
    theta: f64,
    /// Moving joint coordinates \[m\].
    q: DVector<f64>,
    /// Moving joint velocities [m/s].
    qd: DVector<f64>,
    /// Moving joint accelerations [m/s^2].
    qdd: DVector<f64>,
    /// dq/dtheta at q [m/rad] (valid when `path_valid`).
    tangent: DVector<f64>,
    /// d2q/dtheta2 at q [m/rad^2] (valid when `path_valid`).
    curvature: DVector<f64>,
    /// d3q/dtheta3 at q [m/rad^3] (valid when `path_valid` and `jerks`).
    jerk: DVector<f64>,
    /// Whether every solve also computes the third path derivatives
    /// ([`Kinematics::compute_jerks`]).
    jerks: bool,
    /// Whether `tangent` and `curvature` belong to the current q: the next sub-step is then
    /// predicted to second order without a factorization.
    path_valid: bool,
    /// Continuous body angles \[rad\] (links, then rigid bodies).
    angles: Vec<f64>,
    /// Body angles of a sub-step being tried \[rad\].
    angles_trial: Vec<f64>,
    /// Body angles at the start of a call, restored on failure \[rad\].
    angles_call: Vec<f64>,
    /// Body angles before a trial revolution \[rad\].
    angles_turn: Vec<f64>,
    /// Whether the crank turns fully on the current branch.
    rotation: Rotation,
    /// Whole turns of each body per crank revolution (valid when `rotation` is Full).
    windings: Vec<f64>,
    positions: Vec<[f64; 2]>,
    velocities: Vec<[f64; 2]>,
    accelerations: Vec<[f64; 2]>,
}

impl Kinematics {
    /// Validates and assembles at the reference crank angle (Newton from the guesses).
    ///
    /// Velocities and accelerations are zero until the first [`Kinematics::solve`].
    pub fn new(linkage: Linkage) -> Result<Self, KinematicsError> {
        let topo = Topology::build(&linkage)?;
        let n = topo.unknowns;
        let nbodies = topo.frames.len();
        let njoints = linkage.joints.len();
        let theta = linkage.reference_crank_angle;
        let mut q = DVector::zeros(n);
        for (joint, column) in linkage.joints.iter().zip(&topo.columns) {
            if let Some(c) = *column {
                q[c] = joint.guess[0];
                q[c + 1] = joint.guess[1];
            }
        }
        topo.place_crank(&mut q, theta.sin_cos());
        let mut work = Work::new(n);
        work.newton(&topo, &mut q, theta, 0).map_err(|residual| {
            KinematicsError::CannotAssemble {
                crank_angle: theta,
                residual,
            }
        })?;
        let condition = work.factor_with_condition(&topo, &q);
        if condition > SINGULAR_CONDITION {
            return Err(KinematicsError::Locked {
                crank_angle: theta,
                condition,
            });
        }
        let mut kinematics = Kinematics {
            linkage,
            topo,
            work,
            theta,
            q,
            qd: DVector::zeros(n),
            qdd: DVector::zeros(n),
            tangent: DVector::zeros(n),
            curvature: DVector::zeros(n),
            jerk: DVector::zeros(n),
            jerks: false,
            path_valid: false,
            angles: vec![0.0; nbodies],
            angles_trial: vec![0.0; nbodies],
            angles_call: vec![0.0; nbodies],
            angles_turn: vec![0.0; nbodies],
            rotation: Rotation::Unknown,
            windings: vec![0.0; nbodies],
            positions: vec![[0.0; 2]; njoints],
            velocities: vec![[0.0; 2]; njoints],
            accelerations: vec![[0.0; 2]; njoints],
        };
        for i in 0..nbodies {
            kinematics.angles[i] = if i == kinematics.topo.driver_frame {
                theta
            } else {
                kinematics.raw_angle(&kinematics.q, i)
            };
        }
        kinematics.update_joints();
        Ok(kinematics)
    }

    /// The linkage as given to [`Kinematics::new`].
    pub fn linkage(&self) -> &Linkage {
        &self.linkage
    }

    /// Crank angle of the current configuration \[rad\].
    pub fn crank_angle(&self) -> f64 {
        self.theta
    }

    /// Index of the joint named `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.linkage.joints.iter().position(|j| j.name == name)
    }

    /// Index of the link named `name`.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.linkage.links.iter().position(|l| l.name == name)
    }

    /// Index in body order (the index of its motion in [`Kinematics::solve`]) of the link or
    /// rigid body named `name`.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.link_index(name).or_else(|| {
            self.linkage
                .bodies
                .iter()
                .position(|b| b.name == name)
                .map(|b| self.linkage.links.len() + b)
        })
    }

    /// Number of bodies (links, then rigid bodies): the length of the motion slice of
    /// [`Kinematics::solve`].
    pub fn body_count(&self) -> usize {
        self.topo.frames.len()
    }

    /// Positions, velocities and accelerations of every body for the crank motion.
    ///
    /// Newton on the loop-closure equations starts from the last solution, predicted along the
    /// path's tangent; a crank change of more than 10 degrees is covered in equal sub-steps
    /// (halved where Newton fails or the correction is large), so the assembly branch is kept.
    /// A change of more than half a revolution of a crank that turns fully is covered over
    /// its phase difference (at most half a revolution) and the bodies' angles gain their
    /// whole turns; the configuration at the requested angle is solved with that angle's sine
    /// and cosine, so whole revolutions cost nothing and angles of any size work. Velocities
    /// and accelerations then follow from J qdot = -g_t and J qddot = -(Jdot qdot + g_tt).
    /// Body angles are continuous across calls.
    ///
    /// `links[i]` receives body i's motion (links, then rigid bodies). A link's frame has its
    /// origin at its first joint; its angle is the direction of its second joint from the
    /// first, continued without 2 pi jumps; angular velocity (d x d') / |d|^2 and
    /// acceleration (d x d'') / |d|^2 - 2 (d . d') (d x d') / |d|^4 with d the joint
    /// difference. A rigid body's frame is the one its local joint coordinates are given in
    /// (angle: the direction of its second joint from its first less that direction in the
    /// body frame, continued; origin: where its local origin is). The crank's carries the
    /// crank motion's angle, speed and acceleration exactly, and every angle stays as large
    /// as the crank's (unreduced: whole turns are counted). On error, the state is left as
    /// before the call. Errors: [`KinematicsError::Locked`] at a dead point (the crank angle
    /// there) or where the target configuration is singular,
    /// [`KinematicsError::CannotAssemble`] where no configuration was found.
    pub fn solve(
        &mut self,
        crank: &CrankMotion,
        links: &mut [LinkMotion],
    ) -> Result<(), KinematicsError> {
        if links.len() != self.topo.frames.len() {
            return Err(KinematicsError::MotionCount {
                expected: self.topo.frames.len(),
                found: links.len(),
            });
        }
        if !(crank.angle.is_finite() && crank.speed.is_finite() && crank.acceleration.is_finite()) {
            return Err(KinematicsError::InvalidCrankMotion { motion: *crank });
        }
        let theta_call = self.theta;
        self.work.q_call.copy_from(&self.q);
        self.angles_call.copy_from_slice(&self.angles);
        let result = self.move_to(crank.angle).and_then(|()| self.rates(crank));
        if let Err(error) = result {
            self.path_valid = false;
            self.theta = theta_call;
            self.q.copy_from(&self.work.q_call);
            self.angles.copy_from_slice(&self.angles_call);
            return Err(error);
        }
        self.update_joints();
        self.write_links(crank, links);
        Ok(())
    }

    /// Current joint positions \[m\] from the last solve (index = joint index).
    pub fn joint_positions(&self) -> &[[f64; 2]] {
        &self.positions
    }

    /// Current joint velocities [m/s] from the last solve (index = joint index).
    pub fn joint_velocities(&self) -> &[[f64; 2]] {
        &self.velocities
    }

    /// Current joint accelerations [m/s^2] from the last solve (index = joint index).
    pub fn joint_accelerations(&self) -> &[[f64; 2]] {
        &self.accelerations
    }

    /// Whether the solves from now on also compute the third path derivatives (the link jerks
    /// of [`Kinematics::angle_derivatives`]; one more solve with the factored Jacobian).
    pub fn compute_jerks(&mut self, on: bool) {
        if on != self.jerks {
            self.jerks = on;
            self.path_valid = false;
        }
    }

    /// The derivatives with respect to the crank angle of every body's motion of the last
    /// [`Kinematics::solve`], at the crank speed and acceleration of `crank` held fixed:
    /// `out[i]` receives, field by field, d/dtheta of body i's [`LinkMotion`] [m/rad, m/s/rad,
    /// m/s^2/rad, rad/rad, rad/s/rad, rad/s^2/rad]. With the path derivatives p', p'', p''' of a
    /// joint (d^k p / d theta^k, unit crank speed), its velocity omega p' and acceleration
    /// omega^2 p'' + alpha p' have the angle derivatives omega p'' and omega^2 p''' + alpha p'';
    /// the same for a body's angle phi, with phi' = (d x d') / D, phi'' = (d x d'') / D -
    /// (d x d') D' / D^2 and phi''' = (d x d''' + d' x d'') / D - 2 (d x d'') D' / D^2 -
    /// (d x d') D'' / D^2 + 2 (d x d') D'^2 / D^3 (d the joint difference, D = |d|^2), and
    /// for a rigid body's frame origin O = P_0 - rho, rho = R(phi) r_0. The third derivatives
    /// solve J q''' = -(3 g_qq(q', q'') + g_theta_theta_theta) ([`constraints`]): the link
    /// jerks, which the solves compute once [`Kinematics::compute_jerks`] asked for them.
    /// Errors: [`KinematicsError::NoPath`] before the first solve or without the jerks,
    /// [`KinematicsError::MotionCount`] for a wrong length of `out`.
    pub fn angle_derivatives(
        &self,
        crank: &CrankMotion,
        out: &mut [LinkMotion],
    ) -> Result<(), KinematicsError> {
        if out.len() != self.topo.frames.len() {
            return Err(KinematicsError::MotionCount {
                expected: self.topo.frames.len(),
                found: out.len(),
            });
        }
        if !(self.path_valid && self.jerks) {
            return Err(KinematicsError::NoPath);
        }
        let (w, a) = (crank.speed, crank.acceleration);
        let joint = |v: &DVector<f64>, j: usize| match self.topo.columns[j] {
            Some(c) => [v[c], v[c + 1]],
            None => [0.0, 0.0],
        };
        let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
        let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
        let paths = [&self.tangent, &self.curvature, &self.jerk];
        for (i, (frame, out)) in self.topo.frames.iter().zip(out.iter_mut()).enumerate() {
            let [j0, j1] = frame.joints;
            // Path derivatives of the first joint and of the joint difference d.
            let mut origin = paths.map(|v| joint(v, j0));
            let (p0, p1) = (self.positions[j0], self.positions[j1]);
            let d = [p1[0] - p0[0], p1[1] - p0[1]];
            let [d1, d2, d3] = paths.map(|v| {
                let (a, b) = (joint(v, j0), joint(v, j1));
                [b[0] - a[0], b[1] - a[1]]
            });
            let phi = if i == self.topo.driver_frame {
                [1.0, 0.0, 0.0]
            } else {
                let dd = dot(d, d);
                let (e1, e2) = (2.0 * dot(d, d1), 2.0 * (dot(d1, d1) + dot(d, d2)));
                let (c1, c2) = (cross(d, d1), cross(d, d2));
                [
                    c1 / dd,
                    c2 / dd - c1 * e1 / (dd * dd),
                    (cross(d, d3) + cross(d1, d2)) / dd - (2.0 * c2 * e1 + c1 * e2) / (dd * dd)
                        + 2.0 * c1 * e1 * e1 / (dd * dd * dd),
                ]
            };
            let r0 = frame.first;
            if r0 != [0.0, 0.0] {
                // rho = R(phi) r_0 turns with the body: rho' = phi' J rho, rho'' = phi'' J rho
                // - phi'^2 rho, rho''' = (phi''' - phi'^3) J rho - 3 phi' phi'' rho.
                let rho = frame_offset(frame, d);
                let j_rho = [-rho[1], rho[0]];
                let [f1, f2, f3] = phi;
                let turn = [f1, f2, f3 - f1 * f1 * f1];
                let along = [0.0, -f1 * f1, -3.0 * f1 * f2];
                for k in 0..3 {
                    for axis in 0..2 {
                        origin[k][axis] -= turn[k] * j_rho[axis] + along[k] * rho[axis];
                    }
                }
            }
            let [o1, o2, o3] = origin;
            *out = LinkMotion {
                origin: o1,
                origin_velocity: [w * o2[0], w * o2[1]],
                origin_acceleration: [w * w * o3[0] + a * o2[0], w * w * o3[1] + a * o2[1]],
                angle: phi[0],
                angular_velocity: w * phi[1],
                angular_acceleration: w * w * phi[2] + a * phi[1],
            };
        }
        Ok(())
    }

    /// The current configuration, to save and restore the assembly branch bit-exactly: the
    /// crank angle \[rad\] and the joint positions flattened (x0, y0, x1, y1, ... \[m\], ground
    /// pivots included), followed by the continuous body angles \[rad\], one per body.
    pub fn configuration(&self) -> (f64, Vec<f64>) {
        let mut values = Vec::with_capacity(2 * self.positions.len() + self.angles.len());
        for p in &self.positions {
            values.extend_from_slice(p);
        }
        values.extend_from_slice(&self.angles);
        (self.theta, values)
    }

    /// Restores a configuration saved by [`Kinematics::configuration`]; continuing from it
    /// gives bit-identical results to continuing from where it was saved.
    ///
    /// `positions` holds the flattened joint positions \[m\], optionally followed by the body
    /// angles \[rad\]; without them, each angle is made continuous with the current one. The
    /// positions must close the loops at `crank_angle` and keep the ground pivots in place.
    /// Velocities and accelerations are zero until the next [`Kinematics::solve`].
    pub fn set_configuration(
        &mut self,
        crank_angle: f64,
        positions: &[f64],
    ) -> Result<(), KinematicsError> {
        let njoints = self.linkage.joints.len();
        let nbodies = self.topo.frames.len();
        if !crank_angle.is_finite() {
            return Err(KinematicsError::InvalidCrankAngle { angle: crank_angle });
        }
        let expected = 2 * njoints;
        if positions.len() != expected && positions.len() != expected + nbodies {
            return Err(KinematicsError::ConfigurationLength {
                expected,
                with_angles: expected + nbodies,
                found: positions.len(),
            });
        }
        if let Some(index) = positions.iter().position(|v| !v.is_finite()) {
            return Err(KinematicsError::NonFiniteConfiguration { index });
        }
        let mut q = DVector::zeros(self.topo.unknowns);
        for (j, joint) in self.linkage.joints.iter().enumerate() {
            let p = [positions[2 * j], positions[2 * j + 1]];
            match (self.topo.columns[j], joint.ground) {
                (Some(c), _) => {
                    q[c] = p[0];
                    q[c + 1] = p[1];
                }
                (None, Some(g)) => {
                    if p != g {
                        return Err(KinematicsError::GroundPivotMoved {
                            joint: joint.name.clone(),
                        });
                    }
                }
                (None, None) => unreachable!("every moving joint has a column"),
            }
        }
        let residual = self
            .topo
            .residual(&q, crank_angle.sin_cos(), &mut self.work.g);
        if residual.excess > 1.0 {
            return Err(KinematicsError::ConfigurationNotClosed {
                crank_angle,
                residual: residual.relative,
            });
        }
        let mut angles = vec![0.0; nbodies];
        for (i, angle) in angles.iter_mut().enumerate() {
            let driver = i == self.topo.driver_frame;
            let raw = if driver {
                crank_angle
            } else {
                self.raw_angle(&q, i)
            };
            *angle = match positions.get(expected + i) {
                Some(&saved) => {
                    let offset = if driver {
                        saved - crank_angle
                    } else {
                        unwrap_angle(raw, saved) - saved
                    };
                    if offset.abs() > ANGLE_CONSISTENCY {
                        return Err(KinematicsError::ConfigurationAngle {
                            link: self.body_name(i).to_string(),
                            angle: saved,
                        });
                    }
                    if driver { crank_angle } else { saved }
                }
                None if driver => crank_angle,
                None => unwrap_angle(raw, self.angles[i]),
            };
        }
        // The path derivatives (and what a trial revolution found) stay valid when the same
        // configuration is put back.
        let same = crank_angle == self.theta && q == self.q;
        self.path_valid &= same;
        if !same {
            self.rotation = Rotation::Unknown;
        }
        self.theta = crank_angle;
        self.q = q;
        self.angles = angles;
        self.qd.fill(0.0);
        self.qdd.fill(0.0);
        self.update_joints();
        Ok(())
    }

    fn body_name(&self, i: usize) -> &str {
        let nlinks = self.linkage.links.len();
        if i < nlinks {
            &self.linkage.links[i].name
        } else {
            &self.linkage.bodies[i - nlinks].name
        }
    }

    /// Angle of body i's frame at q from atan2 of its first two joints' difference \[rad\]
    /// (in (-pi, pi] for a link).
    fn raw_angle(&self, q: &DVector<f64>, i: usize) -> f64 {
        let frame = &self.topo.frames[i];
        let [j0, j1] = frame.joints;
        let p0 = self.joint_position(q, j0);
        let p1 = self.joint_position(q, j1);
        (p1[1] - p0[1]).atan2(p1[0] - p0[0]) - frame.offset
    }

    fn joint_position(&self, q: &DVector<f64>, j: usize) -> [f64; 2] {
        match (self.topo.columns[j], self.linkage.joints[j].ground) {
            (Some(c), _) => [q[c], q[c + 1]],
            (None, Some(p)) => p,
            (None, None) => unreachable!("every moving joint has a column"),
        }
    }

    /// Moves the configuration to crank angle `target` (continuation, over the phase
    /// difference when the crank turns fully and the change exceeds half a revolution).
    fn move_to(&mut self, target: f64) -> Result<(), KinematicsError> {
        let total = target - self.theta;
        if total.abs() > PI && self.rotation() == Rotation::Full {
            let from = phase::reduce(self.theta);
            let mut span = phase::reduce(target) - from;
            if span > PI {
                span -= TAU;
            } else if span < -PI {
                span += TAU;
            }
            let turns = ((total - span) / TAU).round();
            for (i, angle) in self.angles.iter_mut().enumerate() {
                if i != self.topo.driver_frame {
                    *angle += turns * self.windings[i] * TAU;
                }
            }
            self.march(from, from + span, target, self.theta - from)?;
        } else {
            self.march(self.theta, target, target, 0.0)?;
        }
        self.theta = target;
        self.angles[self.topo.driver_frame] = target;
        Ok(())
    }

    /// Checks that the crank can turn a whole revolution from the current configuration on
    /// its assembly branch (a trial revolution in sub-steps; the configuration is put back
    /// exactly afterwards): the continuation's error where it cannot, e.g.
    /// [`KinematicsError::Locked`] with the crank angle of the dead point.
    pub fn check_full_revolution(&mut self) -> Result<(), KinematicsError> {
        let path_valid = self.path_valid;
        self.work.q_turn.copy_from(&self.q);
        self.angles_turn.copy_from_slice(&self.angles);
        let from = phase::reduce(self.theta);
        let marched = self.march(from, from + TAU, from + TAU, self.theta - from);
        self.q.copy_from(&self.work.q_turn);
        self.angles.copy_from_slice(&self.angles_turn);
        self.path_valid = path_valid;
        marched
    }

    /// Whether the crank turns fully on the current branch, found once per branch by a trial
    /// revolution from the current configuration (which is put back exactly afterwards); on
    /// Full, `windings` holds each body's whole turns per crank revolution.
    fn rotation(&mut self) -> Rotation {
        if self.rotation != Rotation::Unknown {
            return self.rotation;
        }
        let path_valid = self.path_valid;
        self.work.q_turn.copy_from(&self.q);
        self.angles_turn.copy_from_slice(&self.angles);
        let from = phase::reduce(self.theta);
        let turned = self
            .march(from, from + TAU, from + TAU, self.theta - from)
            .is_ok();
        let closed =
            max_abs_difference(&self.q, &self.work.q_turn) <= REVOLUTION_CLOSURE * self.topo.size;
        self.rotation = if turned && closed {
            for (i, w) in self.windings.iter_mut().enumerate() {
                *w = if i == self.topo.driver_frame {
                    1.0
                } else {
                    ((self.angles[i] - self.angles_turn[i]) / TAU).round()
                };
            }
            Rotation::Full
        } else {
            Rotation::Partial
        };
        self.q.copy_from(&self.work.q_turn);
        self.angles.copy_from_slice(&self.angles_turn);
        self.path_valid = path_valid;
        self.rotation
    }

    /// Moves the configuration by continuation over a crank rotation from `at`, the angle of
    /// the current configuration, to `end` \[rad\], in sub-steps at angles between them; the
    /// last is solved at `last` instead (an angle equal to `end` up to whole revolutions, or
    /// `end` itself). `offset` is added to an angle of this march to report it as a crank
    /// angle of the caller. Leaves the driver's angle and `theta` to the caller.
    fn march(
        &mut self,
        mut at: f64,
        end: f64,
        last: f64,
        offset: f64,
    ) -> Result<(), KinematicsError> {
        let total = end - at;
        if total == 0.0 {
            return Ok(());
        }
        let full = total / (total.abs() / MAX_SUBSTEP).ceil();
        let mut h = full;
        let mut residual = f64::NAN;
        for _ in 0..MAX_SUBSTEPS {
            if at == end {
                return Ok(());
            }
            let remaining = end - at;
            let next = if remaining.abs() <= h.abs() * (1.0 + 1e-9) {
                end
            } else {
                at + h
            };
            if next == at {
                return Err(self.failure(at, next, offset, residual));
            }
            let solve_at = if next == end { last } else { next };
            match self.try_step(at, next - at, solve_at) {
                Ok(()) => {
                    at = next;
                    h = if (2.0 * h).abs() < full.abs() {
                        2.0 * h
                    } else {
                        full
                    };
                }
                Err(r) => {
                    if let Some(r) = r {
                        residual = r;
                    }
                    h = 0.5 * (next - at);
                    if h.abs() < MIN_SUBSTEP {
                        return Err(self.failure(at, next, offset, residual));
                    }
                }
            }
        }
        Err(self.failure(at, end, offset, residual))
    }

    /// The error for a continuation that reached crank angle `at` and cannot get past
    /// `attempted` (angles of the march; `offset` makes them the caller's); `residual` is
    /// Newton's last failing relative residual, or NaN when every try converged but was
    /// rejected (then the residual of the last configuration reached, at `attempted`).
    fn failure(&mut self, at: f64, attempted: f64, offset: f64, residual: f64) -> KinematicsError {
        let residual = if residual.is_nan() {
            self.topo
                .residual(&self.q, attempted.sin_cos(), &mut self.work.g)
                .relative
        } else {
            residual
        };
        let condition = self.work.factor_with_condition(&self.topo, &self.q);
        if condition >= DEAD_POINT_CONDITION {
            KinematicsError::Locked {
                crank_angle: at + offset,
                condition,
            }
        } else {
            KinematicsError::CannotAssemble {
                crank_angle: attempted + offset,
                residual,
            }
        }
    }

    /// One continuation sub-step of `h` \[rad\] from the current configuration at crank angle
    /// `at` to the configuration at crank angle `next`. On rejection the configuration is
    /// unchanged and the error holds Newton's residual if Newton failed. The driver's angle is
    /// not updated.
    fn try_step(&mut self, at: f64, h: f64, next: f64) -> Result<(), Option<f64>> {
        let work = &mut self.work;
        work.q_step.copy_from(&self.q);
        let second_order = self.path_valid;
        if second_order {
            // Second-order predictor from the path derivatives of the last rates.
            for i in 0..self.topo.unknowns {
                self.q[i] += h * self.tangent[i] + 0.5 * h * h * self.curvature[i];
            }
        } else {
            self.topo.jacobian(&self.q, &mut work.jac);
            if lu_factor(&mut work.jac, &mut work.pivots) {
                self.topo.crank_tangent(at.sin_cos(), &mut work.column);
                lu_solve(&work.jac, &work.pivots, &mut work.column);
                self.q.axpy(h, &work.column, 1.0);
            } else {
                self.topo.place_crank(&mut self.q, next.sin_cos());
            }
        }
        work.q_predicted.copy_from(&self.q);
        // After the second-order predictor, one Newton iteration takes the configuration to
        // round-off even where the prediction already meets the tolerance.
        let min_iterations = usize::from(second_order);
        if let Err(residual) = work.newton(&self.topo, &mut self.q, next, min_iterations) {
            self.q.copy_from(&self.work.q_step);
            return Err(Some(residual));
        }
        let predicted = max_abs_difference(&work.q_predicted, &work.q_step);
        let correction = max_abs_difference(&self.q, &work.q_predicted);
        let mut accepted = correction <= MAX_CORRECTION_RATIO * predicted + self.topo.floor;
        for i in 0..self.angles.len() {
            let angle = if i == self.topo.driver_frame {
                self.angles[i]
            } else {
                unwrap_angle(self.raw_angle(&self.q, i), self.angles[i])
            };
            accepted &= (angle - self.angles[i]).abs() <= MAX_ROTATION_PER_SUBSTEP;
            self.angles_trial[i] = angle;
        }
        if accepted {
            self.path_valid = false;
            self.angles.copy_from_slice(&self.angles_trial);
            Ok(())
        } else {
            self.q.copy_from(&self.work.q_step);
            Err(None)
        }
    }

    /// Velocities and accelerations of the moving joints at the current configuration.
    fn rates(&mut self, crank: &CrankMotion) -> Result<(), KinematicsError> {
        if let Err(condition) = self.work.factor_nonsingular(&self.topo, &self.q) {
            return Err(KinematicsError::Locked {
                crank_angle: crank.angle,
                condition,
            });
        }
        // Path derivatives dq/dtheta, d2q/dtheta2 and d3q/dtheta3 (unit crank speed), then
        // qdot = omega q' and qddot = omega^2 q'' + alpha q'.
        let direction = crank.angle.sin_cos();
        self.topo.crank_tangent(direction, &mut self.tangent);
        lu_solve(&self.work.jac, &self.work.pivots, &mut self.tangent);
        self.topo
            .curvature_rhs(&self.tangent, direction, &mut self.curvature);
        lu_solve(&self.work.jac, &self.work.pivots, &mut self.curvature);
        if self.jerks {
            self.topo
                .jerk_rhs(&self.tangent, &self.curvature, direction, &mut self.jerk);
            lu_solve(&self.work.jac, &self.work.pivots, &mut self.jerk);
        }
        let (w, a) = (crank.speed, crank.acceleration);
        for i in 0..self.topo.unknowns {
            self.qd[i] = w * self.tangent[i];
            self.qdd[i] = w * w * self.curvature[i] + a * self.tangent[i];
        }
        self.path_valid = true;
        Ok(())
    }

    /// Copies q, qdot and qddot into the per-joint arrays.
    fn update_joints(&mut self) {
        for (j, column) in self.topo.columns.iter().enumerate() {
            match *column {
                Some(c) => {
                    self.positions[j] = [self.q[c], self.q[c + 1]];
                    self.velocities[j] = [self.qd[c], self.qd[c + 1]];
                    self.accelerations[j] = [self.qdd[c], self.qdd[c + 1]];
                }
                None => {
                    self.positions[j] = self.linkage.joints[j].ground.unwrap_or([0.0; 2]);
                    self.velocities[j] = [0.0; 2];
                    self.accelerations[j] = [0.0; 2];
                }
            }
        }
    }

    fn write_links(&self, crank: &CrankMotion, links: &mut [LinkMotion]) {
        for (i, (frame, out)) in self.topo.frames.iter().zip(links.iter_mut()).enumerate() {
            let [j0, j1] = frame.joints;
            out.origin = self.positions[j0];
            out.origin_velocity = self.velocities[j0];
            out.origin_acceleration = self.accelerations[j0];
            out.angle = self.angles[i];
            let difference = |a: &[[f64; 2]]| [a[j1][0] - a[j0][0], a[j1][1] - a[j0][1]];
            let d = difference(&self.positions);
            if i == self.topo.driver_frame {
                out.angular_velocity = crank.speed;
                out.angular_acceleration = crank.acceleration;
            } else {
                let dd = difference(&self.velocities);
                let ddd = difference(&self.accelerations);
                let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
                let d2 = d[0] * d[0] + d[1] * d[1];
                let omega = cross(d, dd) / d2;
                let along = d[0] * dd[0] + d[1] * dd[1];
                out.angular_velocity = omega;
                out.angular_acceleration = cross(d, ddd) / d2 - 2.0 * along * omega / d2;
            }
            let r0 = frame.first;
            if r0 != [0.0, 0.0] {
                // The frame origin O = P_0 - rho, rho = R(angle) r_0: its direction from the
                // joints, R(angle) = R(angle(d)) R(-offset).
                let rho = frame_offset(frame, d);
                let (w, a) = (out.angular_velocity, out.angular_acceleration);
                out.origin[0] -= rho[0];
                out.origin[1] -= rho[1];
                // d(rho)/dt = w J rho, d2(rho)/dt2 = a J rho - w^2 rho.
                out.origin_velocity[0] += w * rho[1];
                out.origin_velocity[1] -= w * rho[0];
                out.origin_acceleration[0] -= -a * rho[1] - w * w * rho[0];
                out.origin_acceleration[1] -= a * rho[0] - w * w * rho[1];
            }
        }
    }
}
