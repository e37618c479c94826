//! Plain data describing rigid-body motion, shared by [`crate::kinematics`] (which computes it)
//! and [`crate::fem`] (which loads the elastic model with it).

/// Prescribed motion of the driven crank at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CrankMotion {
    /// Crank angle, measured from the global X axis, counter-clockwise positive \[rad\].
    pub angle: f64,
    /// Crank angular speed [rad/s].
    pub speed: f64,
    /// Crank angular acceleration [rad/s^2].
    pub acceleration: f64,
}

/// Rigid-body motion of one link's frame at one instant.
///
/// The link frame has its origin at the link's first joint and its local x axis pointing to
/// the second joint; local y = e_z x local x.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkMotion {
    /// Global position of the link's first joint \[m\].
    pub origin: [f64; 2],
    /// Global velocity of the link's first joint [m/s].
    pub origin_velocity: [f64; 2],
    /// Global acceleration of the link's first joint [m/s^2].
    pub origin_acceleration: [f64; 2],
    /// Angle of the local x axis from the global X axis, counter-clockwise positive \[rad\].
    pub angle: f64,
    /// Angular velocity [rad/s].
    pub angular_velocity: f64,
    /// Angular acceleration [rad/s^2].
    pub angular_acceleration: f64,
}

impl LinkMotion {
    /// Unit vector of the local x axis.
    pub fn axis(&self) -> [f64; 2] {
        [self.angle.cos(), self.angle.sin()]
    }

    /// Unit vector of the local y axis (e_z x local x).
    pub fn normal(&self) -> [f64; 2] {
        [-self.angle.sin(), self.angle.cos()]
    }

    /// Global position of the point at distance `s` \[m\] from the origin along local x \[m\].
    pub fn point_position(&self, s: f64) -> [f64; 2] {
        let e = self.axis();
        [self.origin[0] + s * e[0], self.origin[1] + s * e[1]]
    }

    /// Global velocity of the point at distance `s` \[m\] along local x [m/s].
    pub fn point_velocity(&self, s: f64) -> [f64; 2] {
        let n = self.normal();
        let w = self.angular_velocity;
        [
            self.origin_velocity[0] + w * s * n[0],
            self.origin_velocity[1] + w * s * n[1],
        ]
    }

    /// Global acceleration of the point at distance `s` \[m\] along local x [m/s^2]:
    /// a_O + alpha e_z x r - omega^2 r.
    pub fn point_acceleration(&self, s: f64) -> [f64; 2] {
        let e = self.axis();
        let n = self.normal();
        let w = self.angular_velocity;
        let a = self.angular_acceleration;
        [
            self.origin_acceleration[0] + s * (a * n[0] - w * w * e[0]),
            self.origin_acceleration[1] + s * (a * n[1] - w * w * e[1]),
        ]
    }

    /// Global offset R(angle) r of the body point at local coordinates `r` \[m\] from the
    /// origin \[m\].
    fn rotated(&self, r: [f64; 2]) -> [f64; 2] {
        let e = self.axis();
        let n = self.normal();
        [r[0] * e[0] + r[1] * n[0], r[0] * e[1] + r[1] * n[1]]
    }

    /// Global position of the body point at local coordinates `local` \[m\] (x along the
    /// local x axis, y along local y) \[m\].
    pub fn local_point_position(&self, local: [f64; 2]) -> [f64; 2] {
        let r = self.rotated(local);
        [self.origin[0] + r[0], self.origin[1] + r[1]]
    }

    /// Global velocity of the body point at local coordinates `local` \[m\]:
    /// v_O + omega e_z x r [m/s].
    pub fn local_point_velocity(&self, local: [f64; 2]) -> [f64; 2] {
        let r = self.rotated(local);
        let w = self.angular_velocity;
        [
            self.origin_velocity[0] - w * r[1],
            self.origin_velocity[1] + w * r[0],
        ]
    }

    /// Global acceleration of the body point at local coordinates `local` \[m\]:
    /// a_O + alpha e_z x r - omega^2 r [m/s^2].
    pub fn local_point_acceleration(&self, local: [f64; 2]) -> [f64; 2] {
        let r = self.rotated(local);
        let w = self.angular_velocity;
        let a = self.angular_acceleration;
        [
            self.origin_acceleration[0] - a * r[1] - w * w * r[0],
            self.origin_acceleration[1] + a * r[0] - w * w * r[1],
        ]
    }

    /// The motion of a frame fixed in this body: origin at local coordinates `local` \[m\],
    /// x axis at `angle` \[rad\] from the local x axis (a beam of a welded body, for example).
    pub fn frame_at(&self, local: [f64; 2], angle: f64) -> LinkMotion {
        LinkMotion {
            origin: self.local_point_position(local),
            origin_velocity: self.local_point_velocity(local),
            origin_acceleration: self.local_point_acceleration(local),
            angle: self.angle + angle,
            angular_velocity: self.angular_velocity,
            angular_acceleration: self.angular_acceleration,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_kinematics_match_finite_differences_of_a_rotating_frame() {
        // Frame with origin moving on a parabola and angle phi(t) = 0.3 + 2 t + 1.5 t^2.
        let at = |t: f64| LinkMotion {
            origin: [0.1 + t, 0.2 * t * t],
            origin_velocity: [1.0, 0.4 * t],
            origin_acceleration: [0.0, 0.4],
            angle: 0.3 + 2.0 * t + 1.5 * t * t,
            angular_velocity: 2.0 + 3.0 * t,
            angular_acceleration: 3.0,
        };
        let (t, h, s) = (0.7, 1e-4, 0.45);
        for k in 0..2 {
            let p = |t: f64| at(t).point_position(s)[k];
            let v = |t: f64| at(t).point_velocity(s)[k];
            let fd_v = (p(t + h) - p(t - h)) / (2.0 * h);
            let fd_a = (v(t + h) - v(t - h)) / (2.0 * h);
            assert!((fd_v - at(t).point_velocity(s)[k]).abs() < 1e-6);
            assert!((fd_a - at(t).point_acceleration(s)[k]).abs() < 1e-6);
        }
        // A point off the local x axis, and a frame fixed in the body there.
        let r = [0.45, -0.3];
        for k in 0..2 {
            let p = |t: f64| at(t).local_point_position(r)[k];
            let v = |t: f64| at(t).local_point_velocity(r)[k];
            let fd_v = (p(t + h) - p(t - h)) / (2.0 * h);
            let fd_a = (v(t + h) - v(t - h)) / (2.0 * h);
            assert!((fd_v - at(t).local_point_velocity(r)[k]).abs() < 1e-6);
            assert!((fd_a - at(t).local_point_acceleration(r)[k]).abs() < 1e-6);
        }
        let m = at(t);
        assert_eq!(m.local_point_position([s, 0.0]), m.point_position(s));
        let f = m.frame_at(r, 0.7);
        let far = m.local_point_position([r[0] + 0.2 * 0.7_f64.cos(), r[1] + 0.2 * 0.7_f64.sin()]);
        let via = f.point_position(0.2);
        assert!((far[0] - via[0]).abs() < 1e-15 && (far[1] - via[1]).abs() < 1e-15);
        let (va, vb) = (
            f.point_velocity(0.2),
            m.local_point_velocity([r[0] + 0.2 * 0.7_f64.cos(), r[1] + 0.2 * 0.7_f64.sin()]),
        );
        assert!((va[0] - vb[0]).abs() < 1e-14 && (va[1] - vb[1]).abs() < 1e-14);
    }
}
