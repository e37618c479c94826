//! Rigid-body kinematics of a planar linkage of binary links joined by revolute joints, one link
//! (the crank) driven by a prescribed angle about a ground pivot.
//!
//! The unknowns are the global coordinates q [m] of the moving joints. The crank's second joint B
//! is placed by two equations and every other link keeps its length by one distance equation:
//!
//! ```text
//! crank A-B:        q_B - p_A - L (cos theta, sin theta)  = 0
//! other link 0-1:   (|p_1 - p_0|^2 - L^2) / (2 L)         = 0
//! ```
//!
//! A linkage of mobility one gives a square system g(q, theta) = 0 with Jacobian J = dg/dq.
//! Positions come from Newton's method continued from the last solution (with a tangent
//! predictor and sub-steps of at most 10 degrees, so the assembly branch is kept), velocities
//! from J qdot = -g_theta omega and accelerations from
//! J qddot = -(Jdot qdot + g_theta_theta omega^2 + g_theta alpha).
//! [`Kinematics::solve`] does not allocate.

use std::f64::consts::{PI, TAU};

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use crate::motion::{CrankMotion, LinkMotion};

/// Loop-closure tolerance, relative to each link's length.
pub const RESIDUAL_TOLERANCE: f64 = 1e-12;
/// 1-norm condition number of the Jacobian above which an assembled configuration is singular
/// (a dead or toggle position): its velocities are undefined.
pub const SINGULAR_CONDITION: f64 = 1e12;
/// Largest crank increment of one continuation sub-step [rad] (10 degrees).
const MAX_SUBSTEP: f64 = PI / 18.0;
/// Smallest crank sub-step before continuation gives up [rad].
const MIN_SUBSTEP: f64 = 1e-10;
/// Most continuation sub-steps in one call.
const MAX_SUBSTEPS: usize = 100_000;
/// Condition number of the last reached configuration above which a failed continuation is
/// reported as a dead point ([`KinematicsError::Locked`]) rather than a failed assembly.
const DEAD_POINT_CONDITION: f64 = 1e4;
/// Largest rotation of any link in one accepted sub-step [rad].
const MAX_ROTATION_PER_SUBSTEP: f64 = 1.0;
/// Largest Newton correction in an accepted sub-step, as a fraction of the predictor step.
const MAX_CORRECTION_RATIO: f64 = 0.5;
const MAX_NEWTON_ITERATIONS: usize = 40;
const MAX_LINE_SEARCH_HALVINGS: usize = 12;
/// Tolerance on a saved link angle against its joint positions [rad].
const ANGLE_CONSISTENCY: f64 = 1e-9;

/// A joint of the linkage.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpec {
    pub name: String,
    /// Fixed position of a ground pivot [m]; None for a moving joint.
    pub ground: Option<[f64; 2]>,
    /// Approximate position at the reference crank angle [m] (selects the assembly branch);
    /// ignored for ground joints and for the driven link's second joint.
    pub guess: [f64; 2],
}

/// A rigid binary link between two joints (indices into `joints`); local x from `joints[0]` to
/// `joints[1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkSpec {
    pub name: String,
    pub joints: [usize; 2],
    /// Distance between the two joints [m].
    pub length: f64,
}

/// A planar linkage of binary links and revolute joints, driven by one crank.
#[derive(Debug, Clone, PartialEq)]
pub struct Linkage {
    pub joints: Vec<JointSpec>,
    pub links: Vec<LinkSpec>,
    /// Index of the driven link (the crank); its first joint must be a ground pivot; the crank
    /// angle is the angle of its local x axis from global X [rad].
    pub driver: usize,
    /// Crank angle at which the `guess` positions hold [rad].
    pub reference_crank_angle: f64,
}

/// Why a linkage was rejected or could not be moved.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum KinematicsError {
    /// `Linkage::driver` is not a link index.
    #[error("the driven link index {index} is out of range: the linkage has {links} links")]
    UnknownDriver { index: usize, links: usize },
    /// A link length [m] is zero, negative or not finite.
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
    /// A ground position or guess [m] is not finite.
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
    /// The mobility 2 (moving joints) - (links) is not 1: with one crank driven the loop
    /// equations (2 for the crank, 1 per other link) would not match the 2 unknowns per moving
    /// joint. 0 or less: a structure; 2 or more: under-determined.
    #[error("the linkage has mobility {mobility}; a linkage driven by one crank needs mobility 1")]
    WrongMobility { mobility: i64 },
    /// A reference or restored crank angle [rad] is not finite.
    #[error("crank angle {angle} rad is not finite")]
    InvalidCrankAngle { angle: f64 },
    /// A crank angle, speed or acceleration passed to `solve` is not finite.
    #[error("crank motion {motion:?} is not finite")]
    InvalidCrankMotion { motion: CrankMotion },
    /// No configuration closes the loops at `crank_angle` [rad] (from the guesses in
    /// [`Kinematics::new`], or by continuation in [`Kinematics::solve`]); `residual` is the
    /// smallest largest loop-closure error relative to its link's length that was reached.
    #[error(
        "the linkage cannot be assembled at crank angle {crank_angle} rad \
         (relative loop-closure residual {residual})"
    )]
    CannotAssemble { crank_angle: f64, residual: f64 },
    /// A dead or toggle position: the Jacobian's 1-norm condition number `condition` is too
    /// large (infinite when exactly singular). `crank_angle` [rad] is where the linkage locks:
    /// the dead point that continuation reached (within 1e-10 rad) when the requested angle
    /// lies beyond it, or the requested or reference angle when the configuration there is
    /// singular.
    #[error(
        "the linkage locks at crank angle {crank_angle} rad \
         (Jacobian condition number {condition}): a dead or toggle position"
    )]
    Locked { crank_angle: f64, condition: f64 },
    /// The slice of link motions given to `solve` does not have one entry per link.
    #[error("motions are wanted for {found} links but the linkage has {expected}")]
    MotionCount { expected: usize, found: usize },
    /// A configuration has neither 2 values per joint nor that plus 1 per link.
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
    /// A configuration's positions do not close the loops at its crank angle [rad] to the
    /// tolerance; `residual` is relative to the link lengths.
    #[error(
        "the configuration does not close the loops at crank angle {crank_angle} rad \
         (relative residual {residual})"
    )]
    ConfigurationNotClosed { crank_angle: f64, residual: f64 },
    /// A configuration's link angle [rad] is not the direction of its joints (up to whole
    /// turns; the crank's must equal the crank angle).
    #[error("the configuration's angle {angle} rad of link `{link}` disagrees with its joints")]
    ConfigurationAngle { link: String, angle: f64 },
}

/// One end of a distance constraint.
#[derive(Debug, Clone, Copy)]
enum End {
    /// A ground pivot at a fixed position [m].
    Ground([f64; 2]),
    /// A moving joint whose x coordinate is unknown number `column` (y follows it).
    Moving(usize),
}

impl End {
    fn position(self, q: &DVector<f64>) -> [f64; 2] {
        match self {
            End::Ground(p) => p,
            End::Moving(c) => [q[c], q[c + 1]],
        }
    }

    fn rate(self, v: &DVector<f64>) -> [f64; 2] {
        match self {
            End::Ground(_) => [0.0, 0.0],
            End::Moving(c) => [v[c], v[c + 1]],
        }
    }
}

/// A link other than the crank: keeps the distance between its ends.
#[derive(Debug, Clone)]
struct Distance {
    ends: [End; 2],
    length: f64,
}

/// Norms of a residual vector.
#[derive(Debug, Clone, Copy)]
struct Residual {
    /// Largest |g_k| / L_k.
    relative: f64,
    /// Largest |g_k| / (tolerance of row k); converged when at most 1.
    excess: f64,
    /// Sum of (g_k / L_k)^2.
    merit: f64,
}

/// The constraint equations, fixed once the linkage is validated.
#[derive(Debug, Clone)]
struct Topology {
    /// Position of the crank's ground pivot [m].
    pivot: [f64; 2],
    /// Crank length [m].
    crank_length: f64,
    /// Column of the crank's second joint's x coordinate.
    crank_end: usize,
    /// One equation per link other than the crank, in link order.
    distances: Vec<Distance>,
    /// Column of each joint's x coordinate; None for ground pivots.
    columns: Vec<Option<usize>>,
    /// Number of unknowns (and equations).
    unknowns: usize,
    /// Absolute residual floor for rounding in coordinates far from the origin [m].
    floor: f64,
}

impl Topology {
    fn build(linkage: &Linkage) -> Result<Self, KinematicsError> {
        let nlinks = linkage.links.len();
        let njoints = linkage.joints.len();
        if linkage.driver >= nlinks {
            return Err(KinematicsError::UnknownDriver {
                index: linkage.driver,
                links: nlinks,
            });
        }
        if !linkage.reference_crank_angle.is_finite() {
            return Err(KinematicsError::InvalidCrankAngle {
                angle: linkage.reference_crank_angle,
            });
        }
        for (i, joint) in linkage.joints.iter().enumerate() {
            let finite = joint.guess.iter().all(|v| v.is_finite())
                && joint.ground.is_none_or(|p| p.iter().all(|v| v.is_finite()));
            if !finite {
                return Err(KinematicsError::InvalidPosition {
                    joint: joint.name.clone(),
                });
            }
            if linkage.joints[..i].iter().any(|j| j.name == joint.name) {
                return Err(KinematicsError::DuplicateJoint {
                    name: joint.name.clone(),
                });
            }
        }
        for (i, link) in linkage.links.iter().enumerate() {
            if !(link.length.is_finite() && link.length > 0.0) {
                return Err(KinematicsError::InvalidLength {
                    link: link.name.clone(),
                    length: link.length,
                });
            }
            for &index in &link.joints {
                if index >= njoints {
                    return Err(KinematicsError::UnknownJoint {
                        link: link.name.clone(),
                        index,
                    });
                }
            }
            if link.joints[0] == link.joints[1] {
                return Err(KinematicsError::RepeatedJoint {
                    link: link.name.clone(),
                    joint: link.joints[0],
                });
            }
            let grounded = |k: usize| linkage.joints[link.joints[k]].ground.is_some();
            if grounded(0) && grounded(1) {
                return Err(KinematicsError::GroundedLink {
                    link: link.name.clone(),
                });
            }
            if linkage.links[..i].iter().any(|l| l.name == link.name) {
                return Err(KinematicsError::DuplicateLink {
                    name: link.name.clone(),
                });
            }
        }
        let crank = &linkage.links[linkage.driver];
        let Some(pivot) = linkage.joints[crank.joints[0]].ground else {
            return Err(KinematicsError::DriverNotGrounded {
                link: crank.name.clone(),
            });
        };
        for (j, joint) in linkage.joints.iter().enumerate() {
            if joint.ground.is_none() && !linkage.links.iter().any(|l| l.joints.contains(&j)) {
                return Err(KinematicsError::UnconnectedJoint {
                    joint: joint.name.clone(),
                });
            }
        }
        let moving = linkage.joints.iter().filter(|j| j.ground.is_none()).count();
        let mobility = 2 * moving as i64 - nlinks as i64;
        if mobility != 1 {
            return Err(KinematicsError::WrongMobility { mobility });
        }

        let mut columns = Vec::with_capacity(njoints);
        let mut unknowns = 0;
        for joint in &linkage.joints {
            if joint.ground.is_some() {
                columns.push(None);
            } else {
                columns.push(Some(unknowns));
                unknowns += 2;
            }
        }
        let end = |j: usize| match (columns[j], linkage.joints[j].ground) {
            (Some(c), _) => End::Moving(c),
            (None, Some(p)) => End::Ground(p),
            (None, None) => unreachable!("every moving joint has a column"),
        };
        let crank_end = match end(crank.joints[1]) {
            End::Moving(c) => c,
            End::Ground(_) => unreachable!("a link with two ground pivots was rejected"),
        };
        let distances = linkage
            .links
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != linkage.driver)
            .map(|(_, l)| Distance {
                ends: [end(l.joints[0]), end(l.joints[1])],
                length: l.length,
            })
            .collect();
        let extent = linkage
            .joints
            .iter()
            .flat_map(|j| j.ground.unwrap_or(j.guess))
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        let longest = linkage.links.iter().fold(0.0_f64, |m, l| m.max(l.length));
        Ok(Topology {
            pivot,
            crank_length: crank.length,
            crank_end,
            distances,
            columns,
            unknowns,
            floor: 8.0 * f64::EPSILON * (extent + longest),
        })
    }

    /// Fills `g` with the constraint residuals at (q, theta), given theta's (sin, cos).
    fn residual(&self, q: &DVector<f64>, (s, c): (f64, f64), g: &mut DVector<f64>) -> Residual {
        let mut out = Residual {
            relative: 0.0,
            excess: 0.0,
            merit: 0.0,
        };
        let mut record = |row: usize, value: f64, length: f64, g: &mut DVector<f64>| {
            g[row] = value;
            let relative = value.abs() / length;
            out.relative = out.relative.max(relative);
            out.excess = out
                .excess
                .max(value.abs() / (RESIDUAL_TOLERANCE * length + self.floor));
            out.merit += relative * relative;
            if value.is_nan() {
                out.relative = f64::NAN;
                out.excess = f64::INFINITY;
                out.merit = f64::INFINITY;
            }
        };
        let l = self.crank_length;
        let b = self.crank_end;
        record(0, q[b] - self.pivot[0] - l * c, l, g);
        record(1, q[b + 1] - self.pivot[1] - l * s, l, g);
        for (k, d) in self.distances.iter().enumerate() {
            let p0 = d.ends[0].position(q);
            let p1 = d.ends[1].position(q);
            let (dx, dy) = (p1[0] - p0[0], p1[1] - p0[1]);
            let value = (dx * dx + dy * dy - d.length * d.length) / (2.0 * d.length);
            record(2 + k, value, d.length, g);
        }
        out
    }

    /// Fills `jac` with dg/dq at q.
    fn jacobian(&self, q: &DVector<f64>, jac: &mut DMatrix<f64>) {
        let n = self.unknowns;
        // Column-major: entry (row, column) at column n + row.
        let a = jac.as_mut_slice();
        a.fill(0.0);
        a[self.crank_end * n] = 1.0;
        a[(self.crank_end + 1) * n + 1] = 1.0;
        for (k, d) in self.distances.iter().enumerate() {
            let row = 2 + k;
            let p0 = d.ends[0].position(q);
            let p1 = d.ends[1].position(q);
            let u = [(p1[0] - p0[0]) / d.length, (p1[1] - p0[1]) / d.length];
            if let End::Moving(c) = d.ends[1] {
                a[c * n + row] += u[0];
                a[(c + 1) * n + row] += u[1];
            }
            if let End::Moving(c) = d.ends[0] {
                a[c * n + row] -= u[0];
                a[(c + 1) * n + row] -= u[1];
            }
        }
    }

    /// Fills `jac` with dg/dq at q and returns its 1-norm.
    fn jacobian_with_norm(&self, q: &DVector<f64>, jac: &mut DMatrix<f64>) -> f64 {
        self.jacobian(q, jac);
        jac.as_slice()
            .chunks_exact(self.unknowns)
            .map(|column| column.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    }

    /// Fills `rhs` (indexed by equation) with -g_theta, the right-hand side of J dq/dtheta,
    /// given theta's (sin, cos).
    fn crank_tangent(&self, (s, c): (f64, f64), rhs: &mut DVector<f64>) {
        rhs.fill(0.0);
        rhs[0] = -self.crank_length * s;
        rhs[1] = self.crank_length * c;
    }

    /// Fills `rhs` with -(Jdot q' + g_theta_theta), the right-hand side of J d2q/dtheta2,
    /// from the path tangent `tangent` = dq/dtheta and theta's (sin, cos).
    fn curvature_rhs(&self, tangent: &DVector<f64>, (s, c): (f64, f64), rhs: &mut DVector<f64>) {
        let l = self.crank_length;
        rhs.fill(0.0);
        rhs[0] = -l * c;
        rhs[1] = -l * s;
        for (k, d) in self.distances.iter().enumerate() {
            let v0 = d.ends[0].rate(tangent);
            let v1 = d.ends[1].rate(tangent);
            let (dx, dy) = (v1[0] - v0[0], v1[1] - v0[1]);
            rhs[2 + k] = -(dx * dx + dy * dy) / d.length;
        }
    }
}

/// Reusable storage for the Newton and linear solves.
#[derive(Debug, Clone)]
struct Work {
    /// Jacobian, overwritten by its LU factors.
    jac: DMatrix<f64>,
    /// Row interchanges of the LU factorization.
    pivots: Vec<usize>,
    g: DVector<f64>,
    g_trial: DVector<f64>,
    step: DVector<f64>,
    q_trial: DVector<f64>,
    /// Configuration at the start of a sub-step.
    q_step: DVector<f64>,
    /// Predicted configuration of a sub-step.
    q_predicted: DVector<f64>,
    /// Configuration at the start of a call, restored on failure.
    q_call: DVector<f64>,
    column: DVector<f64>,
}

impl Work {
    fn new(n: usize) -> Self {
        Work {
            jac: DMatrix::zeros(n, n),
            pivots: vec![0; n],
            g: DVector::zeros(n),
            g_trial: DVector::zeros(n),
            step: DVector::zeros(n),
            q_trial: DVector::zeros(n),
            q_step: DVector::zeros(n),
            q_predicted: DVector::zeros(n),
            q_call: DVector::zeros(n),
            column: DVector::zeros(n),
        }
    }

    /// Assembles and factors J at q; returns its 1-norm condition number (infinite when a pivot
    /// vanishes). The factors stay in `jac` for [`lu_solve`].
    fn factor_with_condition(&mut self, topo: &Topology, q: &DVector<f64>) -> f64 {
        let norm = topo.jacobian_with_norm(q, &mut self.jac);
        if !lu_factor(&mut self.jac, &mut self.pivots) {
            return f64::INFINITY;
        }
        let mut inverse_norm = 0.0_f64;
        for j in 0..topo.unknowns {
            self.column.fill(0.0);
            self.column[j] = 1.0;
            lu_solve(&self.jac, &self.pivots, &mut self.column);
            let sum: f64 = self.column.as_slice().iter().map(|v| v.abs()).sum();
            inverse_norm = inverse_norm.max(sum);
        }
        let condition = norm * inverse_norm;
        if condition.is_nan() {
            f64::INFINITY
        } else {
            condition
        }
    }

    /// Assembles and factors J at q and checks that its 1-norm condition number is at most
    /// [`SINGULAR_CONDITION`]: first against the O(n^2) bound of [`inverse_norm_bound`], and
    /// only where that bound is inconclusive with [`Work::factor_with_condition`]'s exact
    /// value. On failure returns the condition number. The factors stay in `jac`.
    fn factor_nonsingular(&mut self, topo: &Topology, q: &DVector<f64>) -> Result<(), f64> {
        let norm = topo.jacobian_with_norm(q, &mut self.jac);
        if lu_factor(&mut self.jac, &mut self.pivots)
            && norm * inverse_norm_bound(&self.jac, &mut self.column) <= SINGULAR_CONDITION
        {
            return Ok(());
        }
        let condition = self.factor_with_condition(topo, q);
        if condition > SINGULAR_CONDITION {
            Err(condition)
        } else {
            Ok(())
        }
    }

    /// Damped Newton iteration on g(q, theta) = 0 from q, at least `min_iterations` of them.
    /// On failure returns the relative residual reached.
    fn newton(
        &mut self,
        topo: &Topology,
        q: &mut DVector<f64>,
        theta: f64,
        min_iterations: usize,
    ) -> Result<(), f64> {
        let direction = theta.sin_cos();
        let mut current = topo.residual(q, direction, &mut self.g);
        for iteration in 0..MAX_NEWTON_ITERATIONS {
            if current.excess <= 1.0 && iteration >= min_iterations {
                return Ok(());
            }
            if !current.merit.is_finite() {
                return Err(current.relative);
            }
            topo.jacobian(q, &mut self.jac);
            if !lu_factor(&mut self.jac, &mut self.pivots) {
                return Err(current.relative);
            }
            self.step.copy_from(&self.g);
            lu_solve(&self.jac, &self.pivots, &mut self.step);
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..MAX_LINE_SEARCH_HALVINGS {
                for i in 0..topo.unknowns {
                    self.q_trial[i] = q[i] - alpha * self.step[i];
                }
                let trial = topo.residual(&self.q_trial, direction, &mut self.g_trial);
                if trial.merit <= (1.0 - 2e-4 * alpha) * current.merit {
                    q.copy_from(&self.q_trial);
                    std::mem::swap(&mut self.g, &mut self.g_trial);
                    current = trial;
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted {
                // An extra iteration from a converged point may not decrease the merit.
                return if current.excess <= 1.0 {
                    Ok(())
                } else {
                    Err(current.relative)
                };
            }
        }
        if current.excess <= 1.0 {
            Ok(())
        } else {
            Err(current.relative)
        }
    }
}

/// In-place LU factorization with partial pivoting; false when a pivot is zero or not finite.
fn lu_factor(a: &mut DMatrix<f64>, pivots: &mut [usize]) -> bool {
    let n = a.nrows();
    // Column k of the (column-major) matrix is a[k n..(k + 1) n].
    let a = a.as_mut_slice();
    for k in 0..n {
        let column = &a[k * n..(k + 1) * n];
        let mut p = k;
        let mut best = column[k].abs();
        for (r, v) in column.iter().enumerate().skip(k + 1) {
            if v.abs() > best {
                best = v.abs();
                p = r;
            }
        }
        pivots[k] = p;
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        if p != k {
            for c in a.chunks_exact_mut(n) {
                c.swap(k, p);
            }
        }
        let (left, right) = a.split_at_mut((k + 1) * n);
        let column = &mut left[k * n..];
        let pivot = column[k];
        let multipliers = &mut column[k + 1..];
        for l in multipliers.iter_mut() {
            *l /= pivot;
        }
        for c in right.chunks_exact_mut(n) {
            let akc = c[k];
            if akc != 0.0 {
                for (x, l) in c[k + 1..].iter_mut().zip(multipliers.iter()) {
                    *x -= l * akc;
                }
            }
        }
    }
    true
}

/// Solves A x = b in place with the factors of [`lu_factor`].
fn lu_solve(lu: &DMatrix<f64>, pivots: &[usize], b: &mut DVector<f64>) {
    let n = lu.nrows();
    let b = &mut b.as_mut_slice()[..n];
    for (k, &p) in pivots.iter().enumerate() {
        if p != k {
            b.swap(k, p);
        }
    }
    // Column k of the (column-major) factors is lu[k n..(k + 1) n].
    let columns = lu.as_slice();
    for (k, column) in columns.chunks_exact(n).enumerate() {
        let bk = b[k];
        for (br, l) in b[k + 1..].iter_mut().zip(&column[k + 1..]) {
            *br -= l * bk;
        }
    }
    for (k, column) in columns.chunks_exact(n).enumerate().rev() {
        b[k] /= column[k];
        let bk = b[k];
        for (br, u) in b[..k].iter_mut().zip(&column[..k]) {
            *br -= u * bk;
        }
    }
}

/// An upper bound of ||A^-1||_1 from the factors PA = LU of [`lu_factor`], in O(n^2) and
/// without solves with A: |A^-1| <= |U^-1| |L^-1| P elementwise, and each triangular
/// factor's |T^-1| is bounded by the inverse of its comparison matrix M(T) (|t_ii| on the
/// diagonal, -|t_ij| off it), whose inverse is nonnegative. The largest column sum of
/// M(U)^-1 M(L)^-1 is the largest entry of y = M(L)^-T M(U)^-T e. `work` has length n.
fn inverse_norm_bound(lu: &DMatrix<f64>, work: &mut DVector<f64>) -> f64 {
    let n = lu.nrows();
    let columns = lu.as_slice();
    let y = &mut work.as_mut_slice()[..n];
    // M(U)^T z = e, forward: z_i = (1 + sum_{k<i} |u_ki| z_k) / |u_ii|.
    for (i, column) in columns.chunks_exact(n).enumerate() {
        let (solved, rest) = y.split_at_mut(i);
        let s: f64 = column[..i]
            .iter()
            .zip(solved.iter())
            .map(|(u, z)| u.abs() * z)
            .sum();
        rest[0] = (1.0 + s) / column[i].abs();
    }
    // M(L)^T y = z, backward (unit diagonal): y_i = z_i + sum_{k>i} |l_ki| y_k.
    let mut largest = 0.0_f64;
    for (i, column) in columns.chunks_exact(n).enumerate().rev() {
        let (head, solved) = y.split_at_mut(i + 1);
        let s: f64 = column[i + 1..]
            .iter()
            .zip(solved.iter())
            .map(|(l, v)| l.abs() * v)
            .sum();
        head[i] += s;
        largest = largest.max(head[i]);
    }
    largest
}

/// `raw` shifted by a multiple of 2 pi to lie within pi of `previous` [rad].
fn unwrap_angle(raw: f64, previous: f64) -> f64 {
    raw + TAU * ((previous - raw) / TAU).round()
}

fn max_abs_difference(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    a.iter()
        .zip(b.iter())
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
}

/// Rigid-body kinematics of a validated linkage, holding the current assembly branch.
#[derive(Debug, Clone)]
pub struct Kinematics {
    linkage: Linkage,
    topo: Topology,
    work: Work,
    /// Crank angle of the current configuration [rad].
    theta: f64,
    /// Moving joint coordinates [m].
    q: DVector<f64>,
    /// Moving joint velocities [m/s].
    qd: DVector<f64>,
    /// Moving joint accelerations [m/s^2].
    qdd: DVector<f64>,
    /// dq/dtheta at q [m/rad] (valid when `path_valid`).
    tangent: DVector<f64>,
    /// d2q/dtheta2 at q [m/rad^2] (valid when `path_valid`).
    curvature: DVector<f64>,
    /// Whether `tangent` and `curvature` belong to the current q: the next sub-step is then
    /// predicted to second order without a factorization.
    path_valid: bool,
    /// Continuous link angles [rad].
    angles: Vec<f64>,
    /// Link angles of a sub-step being tried [rad].
    angles_trial: Vec<f64>,
    /// Link angles at the start of a call, restored on failure [rad].
    angles_call: Vec<f64>,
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
        let nlinks = linkage.links.len();
        let njoints = linkage.joints.len();
        let theta = linkage.reference_crank_angle;
        let mut q = DVector::zeros(n);
        for (joint, column) in linkage.joints.iter().zip(&topo.columns) {
            if let Some(c) = *column {
                q[c] = joint.guess[0];
                q[c + 1] = joint.guess[1];
            }
        }
        let (s, c) = theta.sin_cos();
        q[topo.crank_end] = topo.pivot[0] + topo.crank_length * c;
        q[topo.crank_end + 1] = topo.pivot[1] + topo.crank_length * s;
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
            path_valid: false,
            angles: vec![0.0; nlinks],
            angles_trial: vec![0.0; nlinks],
            angles_call: vec![0.0; nlinks],
            positions: vec![[0.0; 2]; njoints],
            velocities: vec![[0.0; 2]; njoints],
            accelerations: vec![[0.0; 2]; njoints],
        };
        for i in 0..nlinks {
            kinematics.angles[i] = if i == kinematics.linkage.driver {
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

    /// Crank angle of the current configuration [rad].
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

    /// Positions, velocities and accelerations of every link for the crank motion.
    ///
    /// Newton on the loop-closure equations starts from the last solution, predicted along the
    /// path's tangent; a crank change of more than 10 degrees is covered in equal sub-steps
    /// (halved where Newton fails or the correction is large), so the assembly branch is kept.
    /// Velocities and accelerations then follow from J qdot = -g_t and
    /// J qddot = -(Jdot qdot + g_tt). Link angles are continuous across calls.
    ///
    /// `links[i]` receives link i's motion: origin at its first joint; angle the direction of
    /// its second joint from the first, continued without 2 pi jumps; angular velocity
    /// (d x d') / |d|^2 and acceleration (d x d'') / |d|^2 - 2 (d . d') (d x d') / |d|^4 with
    /// d the joint difference. The crank's carries the crank motion's angle, speed and
    /// acceleration exactly. On error, the state is left as before the call.
    /// Errors: [`KinematicsError::Locked`] at a dead point (the crank angle there) or where the
    /// target configuration is singular, [`KinematicsError::CannotAssemble`] where no
    /// configuration was found.
    pub fn solve(
        &mut self,
        crank: &CrankMotion,
        links: &mut [LinkMotion],
    ) -> Result<(), KinematicsError> {
        if links.len() != self.linkage.links.len() {
            return Err(KinematicsError::MotionCount {
                expected: self.linkage.links.len(),
                found: links.len(),
            });
        }
        if !(crank.angle.is_finite() && crank.speed.is_finite() && crank.acceleration.is_finite()) {
            return Err(KinematicsError::InvalidCrankMotion { motion: *crank });
        }
        let theta_call = self.theta;
        self.work.q_call.copy_from(&self.q);
        self.angles_call.copy_from_slice(&self.angles);
        let result = self.march(crank.angle).and_then(|()| self.rates(crank));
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

    /// Current joint positions [m] from the last solve (index = joint index).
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

    /// The current configuration, to save and restore the assembly branch bit-exactly: the
    /// crank angle [rad] and the joint positions flattened (x0, y0, x1, y1, ... [m], ground
    /// pivots included), followed by the continuous link angles [rad], one per link.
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
    /// `positions` holds the flattened joint positions [m], optionally followed by the link
    /// angles [rad]; without them, each angle is made continuous with the current one. The
    /// positions must close the loops at `crank_angle` and keep the ground pivots in place.
    /// Velocities and accelerations are zero until the next [`Kinematics::solve`].
    pub fn set_configuration(
        &mut self,
        crank_angle: f64,
        positions: &[f64],
    ) -> Result<(), KinematicsError> {
        let njoints = self.linkage.joints.len();
        let nlinks = self.linkage.links.len();
        if !crank_angle.is_finite() {
            return Err(KinematicsError::InvalidCrankAngle { angle: crank_angle });
        }
        let expected = 2 * njoints;
        if positions.len() != expected && positions.len() != expected + nlinks {
            return Err(KinematicsError::ConfigurationLength {
                expected,
                with_angles: expected + nlinks,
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
        let mut angles = vec![0.0; nlinks];
        for (i, angle) in angles.iter_mut().enumerate() {
            let driver = i == self.linkage.driver;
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
                            link: self.linkage.links[i].name.clone(),
                            angle: saved,
                        });
                    }
                    if driver { crank_angle } else { saved }
                }
                None if driver => crank_angle,
                None => unwrap_angle(raw, self.angles[i]),
            };
        }
        // The path derivatives stay valid when the same configuration is put back.
        self.path_valid &= crank_angle == self.theta && q == self.q;
        self.theta = crank_angle;
        self.q = q;
        self.angles = angles;
        self.qd.fill(0.0);
        self.qdd.fill(0.0);
        self.update_joints();
        Ok(())
    }

    /// atan2 of link i's joint difference at q, in (-pi, pi] [rad].
    fn raw_angle(&self, q: &DVector<f64>, i: usize) -> f64 {
        let [j0, j1] = self.linkage.links[i].joints;
        let p0 = self.joint_position(q, j0);
        let p1 = self.joint_position(q, j1);
        (p1[1] - p0[1]).atan2(p1[0] - p0[0])
    }

    fn joint_position(&self, q: &DVector<f64>, j: usize) -> [f64; 2] {
        match (self.topo.columns[j], self.linkage.joints[j].ground) {
            (Some(c), _) => [q[c], q[c + 1]],
            (None, Some(p)) => p,
            (None, None) => unreachable!("every moving joint has a column"),
        }
    }

    /// Moves the configuration to crank angle `target` by continuation.
    fn march(&mut self, target: f64) -> Result<(), KinematicsError> {
        let total = target - self.theta;
        if total == 0.0 {
            return Ok(());
        }
        let full = total / (total.abs() / MAX_SUBSTEP).ceil();
        let mut h = full;
        let mut residual = f64::NAN;
        for _ in 0..MAX_SUBSTEPS {
            if self.theta == target {
                return Ok(());
            }
            let remaining = target - self.theta;
            let next = if remaining.abs() <= h.abs() * (1.0 + 1e-9) {
                target
            } else {
                self.theta + h
            };
            if next == self.theta {
                return Err(self.failure(next, residual));
            }
            match self.try_step(next) {
                Ok(()) => {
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
                    h = 0.5 * (next - self.theta);
                    if h.abs() < MIN_SUBSTEP {
                        return Err(self.failure(next, residual));
                    }
                }
            }
        }
        Err(self.failure(target, residual))
    }

    /// The error for a continuation that cannot get past crank angle `attempted`; `residual` is
    /// Newton's last failing relative residual, or NaN when every try converged but was
    /// rejected (then the residual of the last configuration reached, at `attempted`).
    fn failure(&mut self, attempted: f64, residual: f64) -> KinematicsError {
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
                crank_angle: self.theta,
                condition,
            }
        } else {
            KinematicsError::CannotAssemble {
                crank_angle: attempted,
                residual,
            }
        }
    }

    /// One continuation sub-step to crank angle `next`. On rejection the configuration is
    /// unchanged and the error holds Newton's residual if Newton failed.
    fn try_step(&mut self, next: f64) -> Result<(), Option<f64>> {
        let h = next - self.theta;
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
                self.topo
                    .crank_tangent(self.theta.sin_cos(), &mut work.column);
                lu_solve(&work.jac, &work.pivots, &mut work.column);
                self.q.axpy(h, &work.column, 1.0);
            } else {
                let (s, c) = next.sin_cos();
                let b = self.topo.crank_end;
                self.q[b] = self.topo.pivot[0] + self.topo.crank_length * c;
                self.q[b + 1] = self.topo.pivot[1] + self.topo.crank_length * s;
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
            let angle = if i == self.linkage.driver {
                next
            } else {
                unwrap_angle(self.raw_angle(&self.q, i), self.angles[i])
            };
            accepted &= (angle - self.angles[i]).abs() <= MAX_ROTATION_PER_SUBSTEP;
            self.angles_trial[i] = angle;
        }
        if accepted {
            self.path_valid = false;
            self.theta = next;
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
        // Path derivatives dq/dtheta and d2q/dtheta2 (unit crank speed), then
        // qdot = omega q' and qddot = omega^2 q'' + alpha q'.
        let direction = crank.angle.sin_cos();
        self.topo.crank_tangent(direction, &mut self.tangent);
        lu_solve(&self.work.jac, &self.work.pivots, &mut self.tangent);
        self.topo
            .curvature_rhs(&self.tangent, direction, &mut self.curvature);
        lu_solve(&self.work.jac, &self.work.pivots, &mut self.curvature);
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
        for (i, (spec, out)) in self.linkage.links.iter().zip(links.iter_mut()).enumerate() {
            let [j0, j1] = spec.joints;
            out.origin = self.positions[j0];
            out.origin_velocity = self.velocities[j0];
            out.origin_acceleration = self.accelerations[j0];
            out.angle = self.angles[i];
            if i == self.linkage.driver {
                out.angular_velocity = crank.speed;
                out.angular_acceleration = crank.acceleration;
                continue;
            }
            let difference = |a: &[[f64; 2]]| [a[j1][0] - a[j0][0], a[j1][1] - a[j0][1]];
            let d = difference(&self.positions);
            let dd = difference(&self.velocities);
            let ddd = difference(&self.accelerations);
            let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
            let d2 = d[0] * d[0] + d[1] * d[1];
            let omega = cross(d, dd) / d2;
            let along = d[0] * dd[0] + d[1] * dd[1];
            out.angular_velocity = omega;
            out.angular_acceleration = cross(d, ddd) / d2 - 2.0 * along * omega / d2;
        }
    }
}

/// Coupler and rocker angles of a four-bar and their first and second time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FourBarAngles {
    /// Coupler angle (local x from B to C) [rad], angular velocity [rad/s], angular
    /// acceleration [rad/s^2].
    pub coupler: [f64; 3],
    /// Rocker angle (local x from D to C) [rad], angular velocity [rad/s], angular
    /// acceleration [rad/s^2].
    pub rocker: [f64; 3],
}

/// Closed-form four-bar position, velocity and acceleration analysis.
///
/// Ground pivots A = (0, 0) and D = (`ground`, 0) [m]; crank AB of length `crank` at the angle,
/// speed and acceleration of `motion`; coupler BC of length `coupler`; rocker DC of length
/// `rocker` [m]. `open` selects the assembly with C to the left of the directed line from B to
/// D (for a crank angle of zero with B between A and D: C above AD); otherwise C is mirrored to
/// the right. Angles are in (-pi, pi]. None where the linkage cannot be assembled, at a toggle
/// position (coupler and rocker collinear), or for non-positive lengths or non-finite input.
pub fn four_bar_closed_form(
    crank: f64,
    coupler: f64,
    rocker: f64,
    ground: f64,
    motion: &CrankMotion,
    open: bool,
) -> Option<FourBarAngles> {
    let lengths_valid = [crank, coupler, rocker, ground]
        .iter()
        .all(|l| l.is_finite() && *l > 0.0);
    let motion_valid =
        motion.angle.is_finite() && motion.speed.is_finite() && motion.acceleration.is_finite();
    if !(lengths_valid && motion_valid) {
        return None;
    }
    let (a1, a2, a3, a4) = (ground, crank, coupler, rocker);
    let (t2, w2, e2) = (motion.angle, motion.speed, motion.acceleration);
    let b = [a2 * t2.cos(), a2 * t2.sin()];
    let bd = [a1 - b[0], -b[1]];
    let s = bd[0].hypot(bd[1]);
    if s == 0.0 || !s.is_finite() {
        return None;
    }
    let along = (a3 * a3 - a4 * a4 + s * s) / (2.0 * s);
    let h2 = a3 * a3 - along * along;
    if h2.is_nan() || h2 <= 0.0 {
        return None;
    }
    let h = if open { h2.sqrt() } else { -h2.sqrt() };
    let u = [bd[0] / s, bd[1] / s];
    let c = [
        b[0] + along * u[0] - h * u[1],
        b[1] + along * u[1] + h * u[0],
    ];
    let t3 = (c[1] - b[1]).atan2(c[0] - b[0]);
    let t4 = c[1].atan2(c[0] - a1);
    let s34 = (t3 - t4).sin();
    if s34 == 0.0 {
        return None;
    }
    let w3 = a2 * w2 * (t4 - t2).sin() / (a3 * s34);
    let w4 = a2 * w2 * (t3 - t2).sin() / (a4 * s34);
    let e3 = -(a2 * e2 * (t2 - t4).sin()
        + a2 * w2 * w2 * (t2 - t4).cos()
        + a3 * w3 * w3 * (t3 - t4).cos()
        - a4 * w4 * w4)
        / (a3 * s34);
    let e4 = (a2 * e2 * (t2 - t3).sin() + a2 * w2 * w2 * (t2 - t3).cos() + a3 * w3 * w3
        - a4 * w4 * w4 * (t4 - t3).cos())
        / (a4 * (t4 - t3).sin());
    Some(FourBarAngles {
        coupler: [t3, w3, e3],
        rocker: [t4, w4, e4],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ||A^-1||_1 from the inverse computed by nalgebra (independent of the LU here).
    fn exact_inverse_norm(a: &DMatrix<f64>) -> f64 {
        let inverse = a.clone().try_inverse().expect("invertible");
        inverse
            .column_iter()
            .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    }

    #[test]
    fn inverse_norm_bound_bounds_the_exact_norm_and_grows_with_near_singularity() {
        // Pseudo-random matrices (fixed LCG), n = 1..8: the bound is never below the exact
        // ||A^-1||_1 and, for these well-conditioned ones, within a factor 2^n of it.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for n in 1..=8 {
            for _ in 0..50 {
                let mut a = DMatrix::from_fn(n, n, |_, _| uniform());
                for i in 0..n {
                    a[(i, i)] += 2.0 * n as f64 * uniform().signum();
                }
                let exact = exact_inverse_norm(&a);
                let mut lu = a.clone();
                let mut pivots = vec![0; n];
                assert!(lu_factor(&mut lu, &mut pivots));
                let bound = inverse_norm_bound(&lu, &mut DVector::zeros(n));
                assert!(bound >= exact * (1.0 - 1e-12), "n {n}: {bound} < {exact}");
                assert!(
                    bound <= exact * 2f64.powi(n as i32),
                    "n {n}: {bound} vs {exact}"
                );
            }
        }
        // A matrix 1e-9 from singular: the bound follows the exact norm's growth (~1e9).
        let eps = 1e-9;
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0 + eps]);
        let exact = exact_inverse_norm(&a);
        let mut lu = a.clone();
        let mut pivots = vec![0; 3];
        assert!(lu_factor(&mut lu, &mut pivots));
        let bound = inverse_norm_bound(&lu, &mut DVector::zeros(3));
        assert!(exact > 1e9 && bound >= exact * (1.0 - 1e-6) && bound < 100.0 * exact);
    }

    /// Nath & Ghosh four-bar [m]: crank AB, coupler BC, rocker DC, ground AD.
    const NG: [f64; 4] = [0.3048, 0.9144, 0.762, 0.9144];
    /// 600 rpm [rad/s].
    const OMEGA: f64 = 600.0 * TAU / 60.0;
    const DEG: f64 = PI / 180.0;

    fn joint(name: &str, ground: Option<[f64; 2]>, guess: [f64; 2]) -> JointSpec {
        JointSpec {
            name: name.to_string(),
            ground,
            guess,
        }
    }

    fn link(name: &str, joints: [usize; 2], length: f64) -> LinkSpec {
        LinkSpec {
            name: name.to_string(),
            joints,
            length,
        }
    }

    /// Joints A (ground, origin), B, C, D (ground on X); links crank (A, B), coupler (B, C),
    /// rocker (D, C). `lengths` = [crank, coupler, rocker, ground].
    fn four_bar(lengths: [f64; 4], c_guess: [f64; 2], reference: f64) -> Linkage {
        let [a2, a3, a4, a1] = lengths;
        Linkage {
            joints: vec![
                joint("A", Some([0.0, 0.0]), [0.0, 0.0]),
                joint("B", None, [a2 * reference.cos(), a2 * reference.sin()]),
                joint("C", None, c_guess),
                joint("D", Some([a1, 0.0]), [a1, 0.0]),
            ],
            links: vec![
                link("crank", [0, 1], a2),
                link("coupler", [1, 2], a3),
                link("rocker", [3, 2], a4),
            ],
            driver: 0,
            reference_crank_angle: reference,
        }
    }

    fn nath_ghosh_open() -> Linkage {
        four_bar(NG, [0.82, 0.75], 0.0)
    }

    fn nath_ghosh_crossed() -> Linkage {
        four_bar(NG, [0.82, -0.75], 0.0)
    }

    fn closed_form(lengths: [f64; 4], m: &CrankMotion, open: bool) -> FourBarAngles {
        let [a2, a3, a4, a1] = lengths;
        four_bar_closed_form(a2, a3, a4, a1, m, open).expect("four-bar assembles")
    }

    fn motion(angle: f64, speed: f64, acceleration: f64) -> CrankMotion {
        CrankMotion {
            angle,
            speed,
            acceleration,
        }
    }

    fn solve(k: &mut Kinematics, m: CrankMotion) -> Vec<LinkMotion> {
        let mut out = vec![LinkMotion::default(); k.linkage().links.len()];
        k.solve(&m, &mut out).expect("solves");
        out
    }

    /// a - b reduced to (-pi, pi] [rad].
    fn angle_difference(a: f64, b: f64) -> f64 {
        (a - b).sin().atan2((a - b).cos())
    }

    /// Largest loop-closure error relative to the link lengths, from joint positions alone.
    fn closure_error(linkage: &Linkage, p: &[[f64; 2]], crank_angle: f64) -> f64 {
        let mut worst = 0.0_f64;
        for (i, l) in linkage.links.iter().enumerate() {
            let [j0, j1] = l.joints;
            let d = [p[j1][0] - p[j0][0], p[j1][1] - p[j0][1]];
            worst = worst.max((d[0].hypot(d[1]) - l.length).abs() / l.length);
            if i == linkage.driver {
                let e = [
                    d[0] - l.length * crank_angle.cos(),
                    d[1] - l.length * crank_angle.sin(),
                ];
                worst = worst.max(e[0].hypot(e[1]) / l.length);
            }
        }
        for (j, spec) in linkage.joints.iter().enumerate() {
            if let Some(g) = spec.ground {
                assert_eq!(p[j], g, "ground pivot {} moved", spec.name);
            }
        }
        worst
    }

    /// The point at distance `rp` from `p` and `rq` from `q`, to the left of p -> q when
    /// `left`, else to the right.
    fn circle_intersection(p: [f64; 2], q: [f64; 2], rp: f64, rq: f64, left: bool) -> [f64; 2] {
        let e = [q[0] - p[0], q[1] - p[1]];
        let s = e[0].hypot(e[1]);
        let along = (rp * rp - rq * rq + s * s) / (2.0 * s);
        let h2 = rp * rp - along * along;
        assert!(h2 > 0.0, "circles do not intersect");
        let h = if left { h2.sqrt() } else { -h2.sqrt() };
        let u = [e[0] / s, e[1] / s];
        [
            p[0] + along * u[0] - h * u[1],
            p[1] + along * u[1] + h * u[0],
        ]
    }

    fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
        (a[0] - b[0]).hypot(a[1] - b[1])
    }

    fn max_norm(v: &[[f64; 2]]) -> f64 {
        v.iter().fold(0.0_f64, |m, p| m.max(p[0].hypot(p[1])))
    }

    /// Joint positions and velocities and link motions at one instant.
    struct Sample {
        positions: Vec<[f64; 2]>,
        velocities: Vec<[f64; 2]>,
        accelerations: Vec<[f64; 2]>,
        links: Vec<LinkMotion>,
    }

    fn sample(k: &mut Kinematics, m: CrankMotion) -> Sample {
        let links = solve(k, m);
        Sample {
            positions: k.joint_positions().to_vec(),
            velocities: k.joint_velocities().to_vec(),
            accelerations: k.joint_accelerations().to_vec(),
            links,
        }
    }

    /// Fourth-order central difference from samples at t - 2h, t - h, t + h, t + 2h.
    fn central(f: [f64; 4], h: f64) -> f64 {
        (f[0] - 8.0 * f[1] + 8.0 * f[2] - f[3]) / (12.0 * h)
    }

    /// Largest error of the joint velocities and accelerations and the link angular rates
    /// against central differences of positions, velocities and link angles along
    /// theta(t) = theta0 + omega0 t + alpha t^2 / 2 at time t [s], each relative to the largest
    /// magnitude of its kind at that instant.
    fn finite_difference_error(
        k: &mut Kinematics,
        theta0: f64,
        omega0: f64,
        alpha: f64,
        t: f64,
        h: f64,
    ) -> f64 {
        let at = |t: f64| {
            motion(
                theta0 + omega0 * t + 0.5 * alpha * t * t,
                omega0 + alpha * t,
                alpha,
            )
        };
        let s = [-2.0, -1.0, 1.0, 2.0].map(|n| sample(k, at(t + n * h)));
        let mid = sample(k, at(t));
        let vscale = max_norm(&mid.velocities);
        let ascale = max_norm(&mid.accelerations);
        let mut worst = 0.0_f64;
        for j in 0..mid.positions.len() {
            for c in 0..2 {
                let fd_v = central(s.each_ref().map(|x| x.positions[j][c]), h);
                let fd_a = central(s.each_ref().map(|x| x.velocities[j][c]), h);
                worst = worst.max((fd_v - mid.velocities[j][c]).abs() / vscale);
                worst = worst.max((fd_a - mid.accelerations[j][c]).abs() / ascale);
            }
        }
        let wscale = mid
            .links
            .iter()
            .fold(0.0_f64, |m, l| m.max(l.angular_velocity.abs()));
        let escale = mid
            .links
            .iter()
            .fold(0.0_f64, |m, l| m.max(l.angular_acceleration.abs()));
        for i in 0..mid.links.len() {
            let fd_w = central(s.each_ref().map(|x| x.links[i].angle), h);
            let fd_e = central(s.each_ref().map(|x| x.links[i].angular_velocity), h);
            worst = worst.max((fd_w - mid.links[i].angular_velocity).abs() / wscale);
            worst = worst.max((fd_e - mid.links[i].angular_acceleration).abs() / escale);
        }
        worst
    }

    #[test]
    fn loop_closure_holds_to_1e_12_over_a_revolution_in_1_degree_steps() {
        let linkage = nath_ghosh_open();
        let mut k = Kinematics::new(linkage.clone()).unwrap();
        let mut worst = 0.0_f64;
        for step in 0..=360 {
            let theta = step as f64 * DEG;
            let links = solve(&mut k, motion(theta, OMEGA, 0.0));
            let p = k.joint_positions();
            worst = worst.max(closure_error(&linkage, p, theta));
            for (l, m) in linkage.links.iter().zip(&links) {
                let end = m.point_position(l.length);
                assert!(distance(end, p[l.joints[1]]) < 1e-12 * l.length);
            }
        }
        assert!(worst < 1e-12, "relative closure error {worst:e}");
    }

    #[test]
    fn link_lengths_are_kept_and_the_crank_follows_the_prescribed_angle() {
        let linkage = nath_ghosh_open();
        let mut k = Kinematics::new(linkage.clone()).unwrap();
        for step in 0..=72 {
            let theta = step as f64 * 5.0 * DEG;
            let links = solve(&mut k, motion(theta, OMEGA, 0.0));
            let p = k.joint_positions();
            for l in &linkage.links {
                let length = distance(p[l.joints[0]], p[l.joints[1]]);
                assert!((length - l.length).abs() < 1e-12 * l.length, "{}", l.name);
            }
            assert_eq!(links[0].angle, theta);
            assert_eq!(links[0].angular_velocity, OMEGA);
            assert_eq!(links[0].origin, [0.0, 0.0]);
            assert_eq!(links[2].origin, [NG[3], 0.0]);
            assert_eq!(links[2].origin_velocity, [0.0, 0.0]);
            assert_eq!(links[1].origin, p[1]);
        }
    }

    fn compare_with_closed_form(speed: impl Fn(f64) -> (f64, f64)) -> [f64; 3] {
        let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
        let mut worst = [0.0_f64; 3];
        for step in 0..=360 {
            let theta = step as f64 * DEG;
            let (w, a) = speed(theta);
            let m = motion(theta, w, a);
            let links = solve(&mut k, m);
            let exact = closed_form(NG, &m, true);
            for (l, e) in [(&links[1], exact.coupler), (&links[2], exact.rocker)] {
                worst[0] = worst[0].max(angle_difference(l.angle, e[0]).abs());
                worst[1] = worst[1].max((l.angular_velocity - e[1]).abs() / OMEGA);
                worst[2] = worst[2].max((l.angular_acceleration - e[2]).abs() / (OMEGA * OMEGA));
            }
        }
        worst
    }

    #[test]
    fn coupler_and_rocker_match_the_closed_form_at_constant_speed() {
        let worst = compare_with_closed_form(|_| (OMEGA, 0.0));
        assert!(worst[0] < 1e-12, "angle {:e} rad", worst[0]);
        assert!(
            worst[1] < 1e-12,
            "angular velocity {:e} of crank speed",
            worst[1]
        );
        assert!(
            worst[2] < 1e-12,
            "angular acceleration {:e} of omega^2",
            worst[2]
        );
    }

    #[test]
    fn coupler_and_rocker_match_the_closed_form_with_crank_acceleration() {
        // Speed and acceleration vary along the revolution; alpha up to 2000 rad/s^2.
        let worst = compare_with_closed_form(|t| (OMEGA * (1.0 + 0.3 * t.sin()), 2000.0 * t.cos()));
        assert!(worst[0] < 1e-12, "angle {:e} rad", worst[0]);
        assert!(
            worst[1] < 1e-12,
            "angular velocity {:e} of crank speed",
            worst[1]
        );
        assert!(
            worst[2] < 1e-12,
            "angular acceleration {:e} of omega^2",
            worst[2]
        );
        // The acceleration term matters: without it the coupler's acceleration differs.
        let m = motion(1.0, OMEGA, 2000.0);
        let with = closed_form(NG, &m, true);
        let without = closed_form(NG, &motion(1.0, OMEGA, 0.0), true);
        assert!((with.coupler[2] - without.coupler[2]).abs() > 100.0);
    }

    #[test]
    fn closed_form_oracle_closes_the_loop_and_matches_its_own_differences() {
        let [a2, a3, a4, a1] = NG;
        let (theta0, alpha, h) = (0.4, 200.0, 1e-5);
        let at = |t: f64| {
            motion(
                theta0 + OMEGA * t + 0.5 * alpha * t * t,
                OMEGA + alpha * t,
                alpha,
            )
        };
        for i in 0..36 {
            let t = i as f64 * 0.1 / 36.0;
            let m = at(t);
            let f = closed_form(NG, &m, true);
            let b = [a2 * m.angle.cos(), a2 * m.angle.sin()];
            let c_from_b = [
                b[0] + a3 * f.coupler[0].cos(),
                b[1] + a3 * f.coupler[0].sin(),
            ];
            let c_from_d = [a1 + a4 * f.rocker[0].cos(), a4 * f.rocker[0].sin()];
            assert!(distance(c_from_b, c_from_d) < 1e-14);
            assert!(c_from_b[1] > 0.0);
            let (fm, fp) = (
                closed_form(NG, &at(t - h), true),
                closed_form(NG, &at(t + h), true),
            );
            for (lo, hi, mid) in [
                (fm.coupler, fp.coupler, f.coupler),
                (fm.rocker, fp.rocker, f.rocker),
            ] {
                let fd_w = angle_difference(hi[0], lo[0]) / (2.0 * h);
                let fd_e = (hi[1] - lo[1]) / (2.0 * h);
                assert!((fd_w - mid[1]).abs() < 1e-6 * OMEGA);
                assert!((fd_e - mid[2]).abs() < 1e-6 * OMEGA * OMEGA);
            }
        }
        // Past the reach of coupler + rocker there is no assembly.
        assert!(four_bar_closed_form(0.7, 0.6, 0.65, 1.0, &motion(PI, 0.0, 0.0), true).is_none());
        assert!(four_bar_closed_form(0.0, 0.6, 0.65, 1.0, &motion(0.0, 0.0, 0.0), true).is_none());
    }

    #[test]
    fn rates_match_central_differences_at_600_rpm() {
        let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
        let period = 60.0 / 600.0;
        let mut worst = 0.0_f64;
        for alpha in [0.0, 200.0] {
            for i in 0..72 {
                let t = i as f64 * period / 72.0;
                worst = worst.max(finite_difference_error(&mut k, 0.2, OMEGA, alpha, t, 1e-5));
            }
        }
        assert!(worst < 1e-8, "relative error {worst:e}");
    }

    /// Drives the Nath & Ghosh four-bar through `angles` and checks after every call that C
    /// stays above AD on the closed-form open branch and that the coupler and rocker angles
    /// are continuous: each equals the closed-form angle unwrapped along the way.
    fn check_open_branch(k: &mut Kinematics, angles: impl Iterator<Item = f64>) -> usize {
        let mut previous = solve(k, motion(k.crank_angle(), OMEGA, 0.0));
        let mut calls = 0;
        for theta in angles {
            let links = solve(k, motion(theta, OMEGA, 0.0));
            let c = k.joint_positions()[2];
            assert!(c[1] > 0.0, "C below AD at {theta} rad");
            let exact = closed_form(NG, &motion(theta, OMEGA, 0.0), true);
            let a2 = NG[0];
            let c_exact = [
                a2 * theta.cos() + NG[1] * exact.coupler[0].cos(),
                a2 * theta.sin() + NG[1] * exact.coupler[0].sin(),
            ];
            assert!(
                distance(c, c_exact) < 1e-12,
                "off the open branch at {theta} rad"
            );
            assert_eq!(links[0].angle, theta);
            for (i, e) in [(1, exact.coupler[0]), (2, exact.rocker[0])] {
                let expected = unwrap_angle(e, previous[i].angle);
                assert!(
                    (links[i].angle - expected).abs() < 1e-12,
                    "link {i} at {theta} rad"
                );
                // Coupler and rocker of a crank-rocker oscillate: no revolution is ever added.
                assert!(
                    links[i].angle.abs() < PI,
                    "link {i} wound up to {}",
                    links[i].angle
                );
            }
            previous = links;
            calls += 1;
        }
        calls
    }

    #[test]
    fn stays_on_the_open_branch_for_several_revolutions_in_1_degree_steps_both_ways() {
        let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
        let forward = check_open_branch(&mut k, (1..=3 * 360).map(|i| i as f64 * DEG));
        let backward = check_open_branch(&mut k, (0..3 * 360).rev().map(|i| i as f64 * DEG - TAU));
        assert_eq!((forward, backward), (1080, 1080));
        assert_eq!(k.crank_angle(), -TAU);
    }

    #[test]
    fn stays_on_the_open_branch_with_60_degree_jumps_and_a_two_revolution_jump() {
        let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
        let calls = check_open_branch(&mut k, (1..=30).map(|i| i as f64 * 60.0 * DEG));
        assert_eq!(calls, 30);
        check_open_branch(&mut k, [10.0 * PI + 5.0 * DEG, -2.0].into_iter());
        let mut fresh = Kinematics::new(nath_ghosh_open()).unwrap();
        check_open_branch(&mut fresh, [725.0 * DEG].into_iter());
        // After whole revolutions the configuration returns to where it started.
        let start = Kinematics::new(nath_ghosh_open())
            .unwrap()
            .joint_positions()[2];
        let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
        solve(&mut k, motion(4.0 * TAU, OMEGA, 0.0));
        assert!(distance(k.joint_positions()[2], start) < 1e-12);
    }

    #[test]
    fn a_crossed_guess_gives_the_crossed_assembly() {
        let mut k = Kinematics::new(nath_ghosh_crossed()).unwrap();
        assert!(k.joint_positions()[2][1] < 0.0);
        for step in (0..=720).step_by(5) {
            let theta = step as f64 * DEG;
            let m = motion(theta, OMEGA, 150.0);
            let links = solve(&mut k, m);
            let crossed = closed_form(NG, &m, false);
            let open = closed_form(NG, &m, true);
            for (i, e, o) in [
                (1, crossed.coupler, open.coupler),
                (2, crossed.rocker, open.rocker),
            ] {
                assert!(angle_difference(links[i].angle, e[0]).abs() < 1e-12);
                assert!((links[i].angular_velocity - e[1]).abs() < 1e-12 * OMEGA);
                assert!((links[i].angular_acceleration - e[2]).abs() < 1e-12 * OMEGA * OMEGA);
                assert!(angle_difference(links[i].angle, o[0]).abs() > 0.1);
            }
        }
    }

    #[test]
    fn a_drag_link_keeps_counting_revolutions_of_every_link() {
        // Grashof double crank: ground shortest; all links turn fully.
        let lengths = [0.8, 0.9, 0.7, 0.3];
        let guess = {
            let f = closed_form(lengths, &motion(0.0, 0.0, 0.0), true);
            [0.8 + 0.9 * f.coupler[0].cos(), 0.9 * f.coupler[0].sin()]
        };
        let mut k = Kinematics::new(four_bar(lengths, guess, 0.0)).unwrap();
        let start = solve(&mut k, motion(0.0, 10.0, 0.0));
        for revolution in 1..=3 {
            // 60-degree jumps: the output turns by up to about 100 degrees in one call.
            let mut links = start.clone();
            for j in 1..=6 {
                links = solve(
                    &mut k,
                    motion(
                        (revolution - 1) as f64 * TAU + j as f64 * 60.0 * DEG,
                        10.0,
                        0.0,
                    ),
                );
            }
            let turns = revolution as f64 * TAU;
            for i in 0..3 {
                assert!(
                    (links[i].angle - start[i].angle - turns).abs() < 1e-12,
                    "link {i}"
                );
            }
        }
    }

    #[test]
    fn a_single_call_over_whole_revolutions_adds_whole_turns_to_every_drag_link_angle() {
        let lengths = [0.8, 0.9, 0.7, 0.3];
        let f = closed_form(lengths, &motion(0.0, 0.0, 0.0), true);
        let guess = [0.8 + 0.9 * f.coupler[0].cos(), 0.9 * f.coupler[0].sin()];
        let mut k = Kinematics::new(four_bar(lengths, guess, 0.0)).unwrap();
        let start = solve(&mut k, motion(0.0, 10.0, 0.0));
        let one = solve(&mut k, motion(TAU, 10.0, 0.0));
        let four = solve(&mut k, motion(4.0 * TAU, 10.0, 0.0));
        let back = solve(&mut k, motion(-TAU, 10.0, 0.0));
        for i in 0..3 {
            assert!(
                (one[i].angle - start[i].angle - TAU).abs() < 1e-12,
                "link {i}"
            );
            assert!(
                (four[i].angle - start[i].angle - 4.0 * TAU).abs() < 1e-12,
                "link {i}"
            );
            assert!(
                (back[i].angle - start[i].angle + TAU).abs() < 1e-12,
                "link {i}"
            );
        }
    }

    fn expect_error(linkage: Linkage) -> KinematicsError {
        Kinematics::new(linkage).expect_err("the linkage is invalid")
    }

    #[test]
    fn non_positive_or_non_finite_lengths_are_rejected() {
        for length in [0.0, -0.25] {
            let mut linkage = nath_ghosh_open();
            linkage.links[1].length = length;
            assert_eq!(
                expect_error(linkage),
                KinematicsError::InvalidLength {
                    link: "coupler".into(),
                    length
                }
            );
        }
        let mut linkage = nath_ghosh_open();
        linkage.links[0].length = f64::NAN;
        match expect_error(linkage) {
            KinematicsError::InvalidLength { link, length } => {
                assert_eq!(link, "crank");
                assert!(length.is_nan());
            }
            other => panic!("unexpected {other:?}"),
        }
        let mut linkage = nath_ghosh_open();
        linkage.links[2].length = f64::INFINITY;
        assert!(matches!(
            expect_error(linkage),
            KinematicsError::InvalidLength { link, length } if link == "rocker" && length == f64::INFINITY
        ));
    }

    #[test]
    fn a_driver_not_starting_at_a_ground_pivot_is_rejected() {
        let mut linkage = nath_ghosh_open();
        linkage.driver = 1;
        assert_eq!(
            expect_error(linkage),
            KinematicsError::DriverNotGrounded {
                link: "coupler".into()
            }
        );
        // The rocker runs from D (ground) to C: it may drive.
        let mut linkage = nath_ghosh_open();
        linkage.driver = 2;
        linkage.reference_crank_angle = 1.7;
        let c = [NG[3] + NG[2] * 1.7_f64.cos(), NG[2] * 1.7_f64.sin()];
        let b = circle_intersection([0.0, 0.0], c, NG[0], NG[1], false);
        linkage.joints[1].guess = [b[0] + 0.01, b[1] - 0.01];
        let mut k = Kinematics::new(linkage).unwrap();
        assert!(distance(k.joint_positions()[1], b) < 1e-12);
        let links = solve(&mut k, motion(1.75, 1.0, 0.0));
        assert_eq!(links[2].angle, 1.75);
        assert!(closure_error(k.linkage(), k.joint_positions(), 1.75) < 1e-12);
        for i in 0..10 {
            let e = finite_difference_error(&mut k, 1.65, 3.0, 40.0, i as f64 * 0.01, 1e-5);
            assert!(e < 1e-8, "relative error {e:e}");
        }
        let mut linkage = nath_ghosh_open();
        linkage.driver = 3;
        assert_eq!(
            expect_error(linkage),
            KinematicsError::UnknownDriver { index: 3, links: 3 }
        );
    }

    #[test]
    fn wrong_mobility_is_rejected_with_its_value() {
        // Five-bar: two degrees of freedom.
        let five_bar = Linkage {
            joints: vec![
                joint("A", Some([0.0, 0.0]), [0.0, 0.0]),
                joint("B", None, [0.3, 0.0]),
                joint("C", None, [0.5, 0.6]),
                joint("D", None, [1.0, 0.5]),
                joint("E", Some([1.2, 0.0]), [1.2, 0.0]),
            ],
            links: vec![
                link("crank", [0, 1], 0.3),
                link("BC", [1, 2], 0.63),
                link("CD", [2, 3], 0.51),
                link("ED", [4, 3], 0.54),
            ],
            driver: 0,
            reference_crank_angle: 0.0,
        };
        assert_eq!(
            expect_error(five_bar),
            KinematicsError::WrongMobility { mobility: 2 }
        );
        // A four-bar braced by the diagonal AC is a structure.
        let mut braced = nath_ghosh_open();
        braced.links.push(link("brace", [0, 2], 1.1));
        assert_eq!(
            expect_error(braced),
            KinematicsError::WrongMobility { mobility: 0 }
        );
        // A crank with one dyad to ground: a triangle, no mobility.
        let triangle = Linkage {
            joints: vec![
                joint("A", Some([0.0, 0.0]), [0.0, 0.0]),
                joint("B", None, [0.3, 0.3]),
                joint("D", Some([1.0, 0.0]), [1.0, 0.0]),
            ],
            links: vec![link("crank", [0, 1], 0.4), link("BD", [2, 1], 0.8)],
            driver: 0,
            reference_crank_angle: 0.5,
        };
        assert_eq!(
            expect_error(triangle),
            KinematicsError::WrongMobility { mobility: 0 }
        );
    }

    #[test]
    fn malformed_topologies_are_rejected_by_name() {
        let mut linkage = nath_ghosh_open();
        linkage.links[1].joints = [1, 7];
        assert_eq!(
            expect_error(linkage),
            KinematicsError::UnknownJoint {
                link: "coupler".into(),
                index: 7
            }
        );
        let mut linkage = nath_ghosh_open();
        linkage.links[1].joints = [2, 2];
        assert_eq!(
            expect_error(linkage),
            KinematicsError::RepeatedJoint {
                link: "coupler".into(),
                joint: 2
            }
        );
        let mut linkage = nath_ghosh_open();
        linkage.links.push(link("frame", [0, 3], NG[3]));
        assert_eq!(
            expect_error(linkage),
            KinematicsError::GroundedLink {
                link: "frame".into()
            }
        );
        let mut linkage = nath_ghosh_open();
        linkage.joints.push(joint("loose", None, [0.0, 1.0]));
        assert_eq!(
            expect_error(linkage),
            KinematicsError::UnconnectedJoint {
                joint: "loose".into()
            }
        );
        let mut linkage = nath_ghosh_open();
        linkage.joints[2].name = "B".into();
        assert_eq!(
            expect_error(linkage),
            KinematicsError::DuplicateJoint { name: "B".into() }
        );
        let mut linkage = nath_ghosh_open();
        linkage.links[2].name = "crank".into();
        assert_eq!(
            expect_error(linkage),
            KinematicsError::DuplicateLink {
                name: "crank".into()
            }
        );
        let mut linkage = nath_ghosh_open();
        linkage.joints[2].guess = [f64::NAN, 0.5];
        assert_eq!(
            expect_error(linkage),
            KinematicsError::InvalidPosition { joint: "C".into() }
        );
        let mut linkage = nath_ghosh_open();
        linkage.reference_crank_angle = f64::INFINITY;
        assert_eq!(
            expect_error(linkage),
            KinematicsError::InvalidCrankAngle {
                angle: f64::INFINITY
            }
        );
    }

    #[test]
    fn a_coupler_too_short_to_close_cannot_assemble_at_the_reference_angle() {
        // |BD| >= 0.61 m at every crank angle but coupler + rocker reach only 0.1 + 0.2 m.
        let mut linkage = four_bar([0.3048, 0.1, 0.2, 0.9144], [0.5, 0.1], 0.25);
        linkage.joints[2].guess = [0.45, 0.1];
        match expect_error(linkage) {
            KinematicsError::CannotAssemble {
                crank_angle,
                residual,
            } => {
                assert_eq!(crank_angle, 0.25);
                // At least the gap (|BD| - 0.3 m) spread over the two lengths.
                let bd = distance(
                    [0.3048 * 0.25_f64.cos(), 0.3048 * 0.25_f64.sin()],
                    [0.9144, 0.0],
                );
                assert!(
                    residual > 0.2 * (bd - 0.3) && residual.is_finite(),
                    "{residual}"
                );
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    /// Non-Grashof four-bar (shortest + longest > sum of the others): the driven input rocks
    /// between +-theta_lim, where coupler and rocker stretch into a line.
    fn triple_rocker() -> (Kinematics, f64) {
        let lengths = [0.7, 0.6, 0.65, 1.0];
        let f = closed_form(lengths, &motion(0.0, 0.0, 0.0), true);
        let guess = [0.7 + 0.6 * f.coupler[0].cos(), 0.6 * f.coupler[0].sin()];
        let limit = ((1.0_f64 + 0.49 - 1.25 * 1.25) / (2.0 * 0.7)).acos();
        let below =
            four_bar_closed_form(0.7, 0.6, 0.65, 1.0, &motion(limit - 1e-9, 0.0, 0.0), true);
        let above =
            four_bar_closed_form(0.7, 0.6, 0.65, 1.0, &motion(limit + 1e-9, 0.0, 0.0), true);
        assert!(below.is_some() && above.is_none());
        (
            Kinematics::new(four_bar(lengths, guess, 0.0)).unwrap(),
            limit,
        )
    }

    #[test]
    fn a_triple_rocker_driven_past_its_dead_point_locks_there() {
        let (mut k, limit) = triple_rocker();
        let mut out = vec![LinkMotion::default(); 3];
        let mut failed_at = None;
        for step in 1..=120 {
            let theta = step as f64 * DEG;
            if let Err(e) = k.solve(&motion(theta, OMEGA, 0.0), &mut out) {
                failed_at = Some((theta, e));
                break;
            }
        }
        let (theta, error) = failed_at.expect("the input cannot pass its dead point");
        assert_eq!(theta, 93.0 * DEG);
        assert!((92.0 * DEG) < limit && limit < theta);
        match error {
            KinematicsError::Locked {
                crank_angle,
                condition,
            } => {
                assert!(
                    (crank_angle - limit).abs() < 1e-8,
                    "{crank_angle} vs {limit}"
                );
                assert!(condition > DEAD_POINT_CONDITION);
            }
            other => panic!("unexpected {other:?}"),
        }
        // The failed call left the state at 92 degrees, and the linkage still moves back.
        assert_eq!(k.crank_angle(), 92.0 * DEG);
        let before = k.configuration();
        assert!(k.solve(&motion(PI, OMEGA, 0.0), &mut out).is_err());
        assert_eq!(k.configuration(), before);
        solve(&mut k, motion(-80.0 * DEG, OMEGA, 0.0));
        // One jump past the lower dead point.
        match k.solve(&motion(-2.0, OMEGA, 0.0), &mut out) {
            Err(KinematicsError::Locked { crank_angle, .. }) => {
                assert!(
                    (crank_angle + limit).abs() < 1e-8,
                    "{crank_angle} vs {}",
                    -limit
                );
            }
            other => panic!("unexpected {other:?}"),
        }
        assert_eq!(k.crank_angle(), -80.0 * DEG);
    }

    #[test]
    fn bad_calls_are_rejected_without_changing_the_state() {
        let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
        solve(&mut k, motion(0.3, OMEGA, 0.0));
        let before = k.configuration();
        let mut two = vec![LinkMotion::default(); 2];
        assert_eq!(
            k.solve(&motion(0.4, OMEGA, 0.0), &mut two),
            Err(KinematicsError::MotionCount {
                expected: 3,
                found: 2
            })
        );
        let mut three = vec![LinkMotion::default(); 3];
        let bad = motion(0.4, f64::NAN, 0.0);
        assert!(matches!(
            k.solve(&bad, &mut three),
            Err(KinematicsError::InvalidCrankMotion { motion }) if motion.speed.is_nan() && motion.angle == 0.4
        ));
        assert_eq!(k.configuration(), before);
    }

    #[test]
    fn an_assembly_exactly_at_a_toggle_position_is_locked() {
        // Coupler and rocker stretched along AD: C = (1.25, 0) closes both loops exactly.
        let linkage = four_bar([0.5, 0.75, 0.75, 2.0], [1.25, 0.0], 0.0);
        assert_eq!(
            expect_error(linkage),
            KinematicsError::Locked {
                crank_angle: 0.0,
                condition: f64::INFINITY
            }
        );
    }

    /// Drives `k` through `steps` calls of a varying crank motion starting at `from`, and
    /// returns every call's link motions and joint arrays.
    fn record(
        k: &mut Kinematics,
        from: usize,
        steps: usize,
    ) -> Vec<(Vec<LinkMotion>, Vec<[f64; 2]>)> {
        (from..from + steps)
            .map(|i| {
                let t = i as f64 * 1.3e-3;
                let m = motion(0.1 + OMEGA * t + 900.0 * t * t, OMEGA + 1800.0 * t, 1800.0);
                let links = solve(k, m);
                let mut joints = k.joint_positions().to_vec();
                joints.extend_from_slice(k.joint_velocities());
                joints.extend_from_slice(k.joint_accelerations());
                (links, joints)
            })
            .collect()
    }

    fn bits(run: &[(Vec<LinkMotion>, Vec<[f64; 2]>)]) -> Vec<u64> {
        let mut out = Vec::new();
        for (links, joints) in run {
            for l in links {
                let values = [
                    l.origin[0],
                    l.origin[1],
                    l.origin_velocity[0],
                    l.origin_velocity[1],
                    l.origin_acceleration[0],
                    l.origin_acceleration[1],
                    l.angle,
                    l.angular_velocity,
                    l.angular_acceleration,
                ];
                out.extend(values.iter().map(|v| v.to_bits()));
            }
            out.extend(joints.iter().flatten().map(|v| v.to_bits()));
        }
        out
    }

    #[test]
    fn a_restored_configuration_continues_bit_identically() {
        let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
        // Over 25 revolutions in, with steps growing from 5 to 90 degrees.
        record(&mut k, 0, 300);
        let (theta, saved) = k.configuration();
        assert_eq!(saved.len(), 2 * 4 + 3);
        assert!(theta > 25.0 * TAU);
        let continued = bits(&record(&mut k.clone(), 300, 200));
        // The same object, after it went on elsewhere.
        record(&mut k, 300, 77);
        k.set_configuration(theta, &saved).unwrap();
        assert_eq!(k.configuration(), (theta, saved.clone()));
        assert_eq!(bits(&record(&mut k, 300, 200)), continued);
        // A fresh object.
        let mut fresh = Kinematics::new(nath_ghosh_open()).unwrap();
        fresh.set_configuration(theta, &saved).unwrap();
        assert_eq!(bits(&record(&mut fresh, 300, 200)), continued);
        // Positions alone: the oscillating coupler and rocker angles are recovered too.
        let mut fresh = Kinematics::new(nath_ghosh_open()).unwrap();
        fresh.set_configuration(theta, &saved[..8]).unwrap();
        assert_eq!(fresh.configuration(), (theta, saved.clone()));
        assert_eq!(bits(&record(&mut fresh, 300, 200)), continued);
        // Velocities wait for the next solve.
        assert!(k.set_configuration(theta, &saved).is_ok());
        assert!(k.joint_velocities().iter().all(|v| *v == [0.0, 0.0]));
    }

    #[test]
    fn invalid_configurations_are_rejected_and_leave_the_state() {
        let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
        solve(&mut k, motion(1.0, OMEGA, 0.0));
        let (theta, saved) = k.configuration();
        let before = k.configuration();
        assert_eq!(
            k.set_configuration(theta, &saved[..7]),
            Err(KinematicsError::ConfigurationLength {
                expected: 8,
                with_angles: 11,
                found: 7
            })
        );
        let mut bad = saved.clone();
        bad[5] = f64::NAN;
        assert_eq!(
            k.set_configuration(theta, &bad),
            Err(KinematicsError::NonFiniteConfiguration { index: 5 })
        );
        let mut bad = saved.clone();
        bad[6] += 1e-3;
        assert_eq!(
            k.set_configuration(theta, &bad),
            Err(KinematicsError::GroundPivotMoved { joint: "D".into() })
        );
        // Move C by 1 um along the rocker: the rocker's length is off by 1e-6 m.
        let mut bad = saved.clone();
        let rocker = k.joint_positions()[2];
        let dir = [(rocker[0] - NG[3]) / NG[2], rocker[1] / NG[2]];
        bad[4] += 1e-6 * dir[0];
        bad[5] += 1e-6 * dir[1];
        match k.set_configuration(theta, &bad) {
            Err(KinematicsError::ConfigurationNotClosed {
                crank_angle,
                residual,
            }) => {
                assert_eq!(crank_angle, theta);
                assert!((residual - 1e-6 / NG[2]).abs() < 1e-8, "{residual:e}");
            }
            other => panic!("unexpected {other:?}"),
        }
        // The same positions at another crank angle do not close the crank's loop.
        assert!(matches!(
            k.set_configuration(theta + 1e-3, &saved),
            Err(KinematicsError::ConfigurationNotClosed { .. })
        ));
        let mut bad = saved.clone();
        bad[9] += 0.1;
        assert_eq!(
            k.set_configuration(theta, &bad),
            Err(KinematicsError::ConfigurationAngle {
                link: "coupler".into(),
                angle: saved[9] + 0.1
            })
        );
        let mut bad = saved.clone();
        bad[8] += TAU;
        assert_eq!(
            k.set_configuration(theta, &bad),
            Err(KinematicsError::ConfigurationAngle {
                link: "crank".into(),
                angle: saved[8] + TAU
            })
        );
        assert!(matches!(
            k.set_configuration(f64::NAN, &saved),
            Err(KinematicsError::InvalidCrankAngle { angle }) if angle.is_nan()
        ));
        assert_eq!(k.configuration(), before);
        // A whole extra turn of the coupler's angle is consistent and kept.
        let mut turned = saved.clone();
        turned[9] += TAU;
        k.set_configuration(theta, &turned).unwrap();
        let links = solve(&mut k, motion(theta + 0.2, OMEGA, 0.0));
        let exact = closed_form(NG, &motion(theta + 0.2, OMEGA, 0.0), true);
        assert!((links[1].angle - TAU - exact.coupler[0]).abs() < 1e-12);
    }

    /// A six-bar with independently computed joint positions at a crank angle.
    struct SixBar {
        linkage: Linkage,
        /// Joint positions [m] at a crank angle [rad], from the closed-form four-bar and
        /// circle intersections.
        reference: fn(f64) -> Vec<[f64; 2]>,
    }

    /// B and C of the Nath & Ghosh four-bar (open) at crank angle `theta`.
    fn nath_ghosh_b_c(theta: f64) -> ([f64; 2], [f64; 2]) {
        let f = closed_form(NG, &motion(theta, 0.0, 0.0), true);
        let b = [NG[0] * theta.cos(), NG[0] * theta.sin()];
        let c = [NG[3] + NG[2] * f.rocker[0].cos(), NG[2] * f.rocker[0].sin()];
        (b, c)
    }

    /// Stephenson III: the Nath & Ghosh four-bar with a ternary coupler B-C-E (triangle of
    /// binary links) driving a dyad E-F-G to the ground pivot G. Joints and links are listed
    /// in a scrambled order and the crank is not the first link. Guesses read off a drawing
    /// at a crank angle of 0 (to about 1 cm).
    fn stephenson() -> SixBar {
        SixBar {
            linkage: Linkage {
                joints: vec![
                    joint("E", None, [0.28, 0.50]),
                    joint("A", Some([0.0, 0.0]), [0.0, 0.0]),
                    joint("C", None, [0.82, 0.76]),
                    joint("G", Some([1.4, 0.9]), [1.4, 0.9]),
                    joint("B", None, [0.0, 0.0]),
                    joint("F", None, [0.67, 1.42]),
                    joint("D", Some([NG[3], 0.0]), [NG[3], 0.0]),
                ],
                links: vec![
                    link("BE", [4, 0], 0.5),
                    link("coupler", [4, 2], NG[1]),
                    link("CE", [2, 0], 0.6),
                    link("crank", [1, 4], NG[0]),
                    link("rocker", [6, 2], NG[2]),
                    link("EF", [0, 5], 1.0),
                    link("GF", [3, 5], 0.9),
                ],
                driver: 3,
                reference_crank_angle: 0.0,
            },
            reference: |theta| {
                let (b, c) = nath_ghosh_b_c(theta);
                let e = circle_intersection(b, c, 0.5, 0.6, true);
                let g = [1.4, 0.9];
                let f = circle_intersection(e, g, 1.0, 0.9, true);
                vec![e, [0.0, 0.0], c, g, b, f, [NG[3], 0.0]]
            },
        }
    }

    /// Watt II: the Nath & Ghosh four-bar with a ternary rocker D-C-E driving a second
    /// four-bar D-E-F-G. Guesses read off a drawing at a crank angle of 30 degrees.
    fn watt() -> SixBar {
        SixBar {
            linkage: Linkage {
                joints: vec![
                    joint("A", Some([0.0, 0.0]), [0.0, 0.0]),
                    joint("B", None, [0.0, 0.0]),
                    joint("C", None, [0.95, 0.77]),
                    joint("D", Some([NG[3], 0.0]), [NG[3], 0.0]),
                    joint("E", None, [1.21, 0.41]),
                    joint("F", None, [1.90, 0.23]),
                    joint("G", Some([1.6, -0.3]), [1.6, -0.3]),
                ],
                links: vec![
                    link("crank", [0, 1], NG[0]),
                    link("coupler", [1, 2], NG[1]),
                    link("rocker", [3, 2], NG[2]),
                    link("DE", [3, 4], 0.5),
                    link("CE", [2, 4], 0.45),
                    link("EF", [4, 5], 0.7),
                    link("GF", [6, 5], 0.6),
                ],
                driver: 0,
                reference_crank_angle: 30.0 * DEG,
            },
            reference: |theta| {
                let (b, c) = nath_ghosh_b_c(theta);
                let d = [NG[3], 0.0];
                let e = circle_intersection(d, c, 0.5, 0.45, false);
                let g = [1.6, -0.3];
                let f = circle_intersection(e, g, 0.7, 0.6, true);
                vec![[0.0, 0.0], b, c, d, e, f, g]
            },
        }
    }

    fn check_six_bar(six: SixBar) {
        let linkage = six.linkage.clone();
        let mut k = Kinematics::new(six.linkage).unwrap();
        let theta0 = linkage.reference_crank_angle;
        for (p, g) in k.joint_positions().iter().zip(&linkage.joints) {
            if g.ground.is_none() && g.name != "B" {
                assert!(
                    distance(*p, g.guess) < 0.03,
                    "{} far from its guess",
                    g.name
                );
            }
        }
        let compare = |k: &Kinematics, theta: f64| {
            let exact = (six.reference)(theta);
            for (j, (p, e)) in k.joint_positions().iter().zip(&exact).enumerate() {
                assert!(distance(*p, *e) < 1e-11, "joint {j} at {theta} rad");
            }
            assert!(closure_error(&linkage, k.joint_positions(), theta) < 1e-12);
        };
        compare(&k, theta0);
        for step in 1..=180 {
            let theta = theta0 + step as f64 * 2.0 * DEG;
            solve(&mut k, motion(theta, OMEGA, 0.0));
            compare(&k, theta);
        }
        for step in 1..=24 {
            let theta = theta0 + TAU + step as f64 * 30.0 * DEG;
            solve(&mut k, motion(theta, OMEGA, 0.0));
            compare(&k, theta);
        }
        let mut worst = 0.0_f64;
        for i in 0..24 {
            let t = i as f64 * 0.1 / 24.0;
            worst = worst.max(finite_difference_error(
                &mut k, theta0, OMEGA, 200.0, t, 1e-5,
            ));
        }
        assert!(worst < 1e-8, "relative error {worst:e}");
        // Each link frame carries its second joint: the frame rates are consistent.
        let links = solve(&mut k, motion(2.0, OMEGA, 500.0));
        let (p, v, a) = (
            k.joint_positions(),
            k.joint_velocities(),
            k.joint_accelerations(),
        );
        let (vscale, ascale) = (max_norm(v), max_norm(a));
        for (l, m) in linkage.links.iter().zip(&links) {
            let j = l.joints[1];
            assert!(distance(m.point_position(l.length), p[j]) < 1e-12);
            assert!(distance(m.point_velocity(l.length), v[j]) < 1e-12 * vscale);
            assert!(distance(m.point_acceleration(l.length), a[j]) < 1e-12 * ascale);
        }
    }

    #[test]
    fn a_stephenson_six_bar_follows_its_independent_solution_and_differences() {
        check_six_bar(stephenson());
    }

    #[test]
    fn a_watt_six_bar_follows_its_independent_solution_and_differences() {
        check_six_bar(watt());
    }
}
