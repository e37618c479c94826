//! From a [`Linkage`] description to its constraint equations: validation, the columns of the
//! natural coordinates (2 per moving joint), the constraints of every kind in a fixed row
//! order (driver, distances in body order, rigid points, guides), each body's frame, and the
//! mobility count
//!
//! ```text
//! mobility = 2 (moving joints) - [ (binary links) + sum over rigid bodies (1 + 2 (joints - 2))
//!                                  + (sliders) ]
//! ```
//!
//! which must be 1: with the driver's extra equation the system is then square.

use nalgebra::{DMatrix, DVector};

use super::constraints::{Distance, Driver, End, Guide, Residual, RigidPoint, columns};
use super::{KinematicsError, Linkage};

/// Where a body's frame is relative to its first two joints P_0, P_1 (local r_0, r_1): the
/// frame angle is angle(P_1 - P_0) - offset, with offset the angle of r_1 - r_0 in the body
/// frame, and the frame origin is P_0 - R(frame angle) r_0.
#[derive(Debug, Clone)]
pub(super) struct Frame {
    /// Indices of the body's first two joints.
    pub(super) joints: [usize; 2],
    /// Angle of e = r_1 - r_0 in the body frame \[rad\] (0 for a binary link).
    pub(super) offset: f64,
    /// (cos, sin) of `offset`.
    pub(super) offset_direction: [f64; 2],
    /// r_0: the first joint in the body frame \[m\] ([0, 0] for a binary link).
    pub(super) first: [f64; 2],
}

/// The constraint equations, fixed once the linkage is validated.
#[derive(Debug, Clone)]
pub(super) struct Topology {
    pub(super) driver: Driver,
    /// One per body other than the crank, in body order (links, then rigid bodies).
    pub(super) distances: Vec<Distance>,
    /// Two rows each, after the distances.
    pub(super) rigid_points: Vec<RigidPoint>,
    /// One row each, last.
    pub(super) guides: Vec<Guide>,
    /// One per body: links, then rigid bodies.
    pub(super) frames: Vec<Frame>,
    /// Index of the crank in `frames`.
    pub(super) driver_frame: usize,
    /// Column of each joint's x coordinate; None for ground pivots.
    pub(super) columns: Vec<Option<usize>>,
    /// Number of unknowns (and equations).
    pub(super) unknowns: usize,
    /// Absolute residual floor for rounding in coordinates far from the origin \[m\].
    pub(super) floor: f64,
    /// Largest coordinate of the description plus the longest body \[m\].
    pub(super) size: f64,
}

fn finite2(p: [f64; 2]) -> bool {
    p.iter().all(|v| v.is_finite())
}

impl Topology {
    pub(super) fn build(linkage: &Linkage) -> Result<Self, KinematicsError> {
        let nlinks = linkage.links.len();
        let nbodies = nlinks + linkage.bodies.len();
        let njoints = linkage.joints.len();
        if linkage.driver >= nbodies {
            return Err(KinematicsError::UnknownDriver {
                index: linkage.driver,
                links: nbodies,
            });
        }
        if !linkage.reference_crank_angle.is_finite() {
            return Err(KinematicsError::InvalidCrankAngle {
                angle: linkage.reference_crank_angle,
            });
        }
        for (i, joint) in linkage.joints.iter().enumerate() {
            let finite = finite2(joint.guess) && joint.ground.is_none_or(finite2);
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
        let grounded = |j: usize| linkage.joints[j].ground.is_some();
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
            if grounded(link.joints[0]) && grounded(link.joints[1]) {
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
        for (i, body) in linkage.bodies.iter().enumerate() {
            let name = || body.name.clone();
            if body.joints.len() < 2 {
                return Err(KinematicsError::TooFewBodyJoints {
                    body: name(),
                    count: body.joints.len(),
                });
            }
            for (k, bj) in body.joints.iter().enumerate() {
                if bj.joint >= njoints {
                    return Err(KinematicsError::UnknownJoint {
                        link: name(),
                        index: bj.joint,
                    });
                }
                if !finite2(bj.local) {
                    return Err(KinematicsError::InvalidLocalPosition {
                        body: name(),
                        joint: linkage.joints[bj.joint].name.clone(),
                    });
                }
                if body.joints[..k].iter().any(|other| other.joint == bj.joint) {
                    return Err(KinematicsError::RepeatedJoint {
                        link: name(),
                        joint: bj.joint,
                    });
                }
            }
            let (r0, r1) = (body.joints[0].local, body.joints[1].local);
            let base = (r1[0] - r0[0]).hypot(r1[1] - r0[1]);
            if !(base.is_finite() && base > 0.0) {
                return Err(KinematicsError::InvalidLength {
                    link: name(),
                    length: base,
                });
            }
            if body.joints.iter().filter(|bj| grounded(bj.joint)).count() > 1 {
                return Err(KinematicsError::GroundedLink { link: name() });
            }
            let taken = linkage.links.iter().map(|l| &l.name);
            if taken
                .chain(linkage.bodies[..i].iter().map(|b| &b.name))
                .any(|n| *n == body.name)
            {
                return Err(KinematicsError::DuplicateLink { name: name() });
            }
        }
        for (i, slider) in linkage.sliders.iter().enumerate() {
            let name = || slider.name.clone();
            if slider.joint >= njoints {
                return Err(KinematicsError::UnknownSliderJoint {
                    slider: name(),
                    index: slider.joint,
                });
            }
            if grounded(slider.joint) {
                return Err(KinematicsError::SliderOnGroundPivot {
                    slider: name(),
                    joint: linkage.joints[slider.joint].name.clone(),
                });
            }
            let length = slider.direction[0].hypot(slider.direction[1]);
            if !(finite2(slider.point) && length.is_finite() && length > 0.0) {
                return Err(KinematicsError::InvalidGuide { slider: name() });
            }
            if linkage.sliders[..i].iter().any(|s| s.name == slider.name) {
                return Err(KinematicsError::DuplicateSlider { name: name() });
            }
        }

        // Every body as (name, joints with local coordinates): links have theirs on local x.
        let body_joints = |i: usize| -> Vec<(usize, [f64; 2])> {
            if i < nlinks {
                let l = &linkage.links[i];
                vec![(l.joints[0], [0.0, 0.0]), (l.joints[1], [l.length, 0.0])]
            } else {
                linkage.bodies[i - nlinks]
                    .joints
                    .iter()
                    .map(|bj| (bj.joint, bj.local))
                    .collect()
            }
        };
        let body_name = |i: usize| {
            if i < nlinks {
                linkage.links[i].name.clone()
            } else {
                linkage.bodies[i - nlinks].name.clone()
            }
        };
        let crank = body_joints(linkage.driver);
        let Some(pivot) = linkage.joints[crank[0].0].ground else {
            return Err(KinematicsError::DriverNotGrounded {
                link: body_name(linkage.driver),
            });
        };
        for (j, joint) in linkage.joints.iter().enumerate() {
            let in_link = linkage.links.iter().any(|l| l.joints.contains(&j));
            let in_body = linkage
                .bodies
                .iter()
                .any(|b| b.joints.iter().any(|bj| bj.joint == j));
            if joint.ground.is_none() && !in_link && !in_body {
                return Err(KinematicsError::UnconnectedJoint {
                    joint: joint.name.clone(),
                });
            }
        }
        let moving = linkage.joints.iter().filter(|j| j.ground.is_none()).count();
        let body_constraints: usize = linkage
            .bodies
            .iter()
            .map(|b| 1 + 2 * (b.joints.len() - 2))
            .sum();
        let constraints = nlinks + body_constraints + linkage.sliders.len();
        let mobility = 2 * moving as i64 - constraints as i64;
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
        let crank_end = match end(crank[1].0) {
            End::Moving(c) => c,
            End::Ground(_) => unreachable!("a body with two ground pivots was rejected"),
        };
        let local = [crank[1].1[0] - crank[0].1[0], crank[1].1[1] - crank[0].1[1]];
        let driver = Driver {
            pivot,
            end: crank_end,
            local,
            length: local[0].hypot(local[1]),
        };
        let mut distances = Vec::new();
        let mut rigid_points = Vec::new();
        let mut frames = Vec::with_capacity(nbodies);
        let mut longest = 0.0_f64;
        for i in 0..nbodies {
            let joints = body_joints(i);
            let (r0, r1) = (joints[0].1, joints[1].1);
            let e = [r1[0] - r0[0], r1[1] - r0[1]];
            let base = if i < nlinks {
                linkage.links[i].length
            } else {
                e[0].hypot(e[1])
            };
            let size = joints
                .iter()
                .fold(base, |m, (_, r)| m.max((r[0] - r0[0]).hypot(r[1] - r0[1])));
            longest = longest.max(size);
            let ends = [end(joints[0].0), end(joints[1].0)];
            if i != linkage.driver {
                distances.push(Distance { ends, length: base });
            }
            let e2 = e[0] * e[0] + e[1] * e[1];
            for &(joint, r) in &joints[2..] {
                let d = [r[0] - r0[0], r[1] - r0[1]];
                rigid_points.push(RigidPoint {
                    base: ends,
                    point: end(joint),
                    coefficients: [
                        (e[0] * d[0] + e[1] * d[1]) / e2,
                        (e[0] * d[1] - e[1] * d[0]) / e2,
                    ],
                    scale: size,
                });
            }
            let offset = if i < nlinks { 0.0 } else { e[1].atan2(e[0]) };
            frames.push(Frame {
                joints: [joints[0].0, joints[1].0],
                offset,
                offset_direction: [offset.cos(), offset.sin()],
                first: r0,
            });
        }
        let guides = linkage
            .sliders
            .iter()
            .map(|s| {
                let length = s.direction[0].hypot(s.direction[1]);
                Guide {
                    point: columns[s.joint].expect("sliders on ground pivots were rejected"),
                    origin: s.point,
                    normal: [-s.direction[1] / length, s.direction[0] / length],
                    scale: longest,
                }
            })
            .collect();
        let extent = linkage
            .joints
            .iter()
            .flat_map(|j| j.ground.unwrap_or(j.guess))
            .chain(linkage.sliders.iter().flat_map(|s| s.point))
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        Ok(Topology {
            driver,
            distances,
            rigid_points,
            guides,
            frames,
            driver_frame: linkage.driver,
            columns,
            unknowns,
            floor: 8.0 * f64::EPSILON * (extent + longest),
            size: extent + longest,
        })
    }

    /// Places the crank's second joint in `q` at the crank angle with (sin, cos) `direction`.
    pub(super) fn place_crank(&self, q: &mut DVector<f64>, (s, c): (f64, f64)) {
        let d = &self.driver;
        let e = d.local;
        q[d.end] = d.pivot[0] + (e[0] * c - e[1] * s);
        q[d.end + 1] = d.pivot[1] + (e[0] * s + e[1] * c);
    }

    /// Fills `g` with the constraint residuals at (q, theta), given theta's (sin, cos).
    pub(super) fn residual(
        &self,
        q: &DVector<f64>,
        direction: (f64, f64),
        g: &mut DVector<f64>,
    ) -> Residual {
        let mut out = Residual::new();
        let floor = self.floor;
        self.driver.residual(q, direction, floor, g, &mut out);
        let mut row = 2;
        for d in &self.distances {
            out.record(g, row, d.value(q), d.length, floor);
            row += 1;
        }
        for r in &self.rigid_points {
            let v = r.values(q);
            out.record(g, row, v[0], r.scale, floor);
            out.record(g, row + 1, v[1], r.scale, floor);
            row += 2;
        }
        for s in &self.guides {
            out.record(g, row, s.value(q), s.scale, floor);
            row += 1;
        }
        out
    }

    /// Fills `jac` with dg/dq at q.
    pub(super) fn jacobian(&self, q: &DVector<f64>, jac: &mut DMatrix<f64>) {
        let n = self.unknowns;
        // Column-major: entry (row, column) at column n + row.
        let a = columns(jac);
        a.fill(0.0);
        self.driver.jacobian(n, a);
        let mut row = 2;
        for d in &self.distances {
            d.jacobian(q, row, n, a);
            row += 1;
        }
        for r in &self.rigid_points {
            r.jacobian(row, n, a);
            row += 2;
        }
        for s in &self.guides {
            s.jacobian(row, n, a);
            row += 1;
        }
    }

    /// Fills `jac` with dg/dq at q and returns its 1-norm.
    pub(super) fn jacobian_with_norm(&self, q: &DVector<f64>, jac: &mut DMatrix<f64>) -> f64 {
        self.jacobian(q, jac);
        jac.as_slice()
            .chunks_exact(self.unknowns)
            .map(|column| column.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    }

    /// Fills `rhs` (indexed by equation) with -g_theta, the right-hand side of J dq/dtheta,
    /// given theta's (sin, cos).
    pub(super) fn crank_tangent(&self, direction: (f64, f64), rhs: &mut DVector<f64>) {
        rhs.fill(0.0);
        self.driver.tangent_rhs(direction, rhs);
    }

    /// Fills `rhs` with -(Jdot q' + g_theta_theta), the right-hand side of J d2q/dtheta2,
    /// from the path tangent `tangent` = dq/dtheta and theta's (sin, cos).
    pub(super) fn curvature_rhs(
        &self,
        tangent: &DVector<f64>,
        direction: (f64, f64),
        rhs: &mut DVector<f64>,
    ) {
        rhs.fill(0.0);
        self.driver.curvature_rhs(direction, rhs);
        for (k, d) in self.distances.iter().enumerate() {
            rhs[2 + k] = d.curvature(tangent);
        }
    }

    /// Fills `rhs` with the right-hand side of J d3q/dtheta3 from the path tangent q',
    /// curvature q'' and theta's (sin, cos).
    pub(super) fn jerk_rhs(
        &self,
        tangent: &DVector<f64>,
        curvature: &DVector<f64>,
        direction: (f64, f64),
        rhs: &mut DVector<f64>,
    ) {
        rhs.fill(0.0);
        self.driver.jerk_rhs(direction, rhs);
        for (k, d) in self.distances.iter().enumerate() {
            rhs[2 + k] = d.jerk(tangent, curvature);
        }
    }
}
