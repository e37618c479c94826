//! Closed-form position, velocity and acceleration analyses of the four-bar and of the
//! slider-crank, independent of the constraint solver: the references its tests compare with.

use crate::motion::CrankMotion;

/// Coupler and rocker angles of a four-bar and their first and second time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FourBarAngles {
    /// Coupler angle (local x from B to C) \[rad\], angular velocity [rad/s], angular
    /// acceleration [rad/s^2].
    pub coupler: [f64; 3],
    /// Rocker angle (local x from D to C) \[rad\], angular velocity [rad/s], angular
    /// acceleration [rad/s^2].
    pub rocker: [f64; 3],
}

/// Closed-form four-bar position, velocity and acceleration analysis.
///
/// Ground pivots A = (0, 0) and D = (`ground`, 0) \[m\]; crank AB of length `crank` at the angle,
/// speed and acceleration of `motion`; coupler BC of length `coupler`; rocker DC of length
/// `rocker` \[m\]. `open` selects the assembly with C to the left of the directed line from B to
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

/// Slider position along the guide and connecting-rod angle of a slider-crank, with their
/// first and second time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliderCrankMotion {
    /// Slider x \[m\], velocity [m/s], acceleration [m/s^2].
    pub slider: [f64; 3],
    /// Rod angle (local x from the crank pin B to the slider C) \[rad\], angular velocity
    /// [rad/s], angular acceleration [rad/s^2].
    pub rod: [f64; 3],
}

/// Closed-form slider-crank position, velocity and acceleration analysis.
///
/// Crank pivot A = (0, 0); crank AB of length `crank` \[m\] at the angle, speed and acceleration
/// of `motion`; rod BC of length `rod` \[m\]; the slider C on the guide y = `offset` \[m\] parallel
/// to X. With phi the rod angle, r sin(theta) + l sin(phi) = e and x = r cos(theta) +
/// l cos(phi), so
///
/// ```text
/// phi'  = -r cos(theta) omega / (l cos phi)
/// phi'' = (r sin(theta) omega^2 - r cos(theta) alpha + l sin(phi) phi'^2) / (l cos phi)
/// x'    = -r sin(theta) omega - l sin(phi) phi'
/// x''   = -r cos(theta) omega^2 - r sin(theta) alpha - l cos(phi) phi'^2 - l sin(phi) phi''
/// ```
///
/// `right` selects the assembly with the slider to the right of the crank pin (x_C > x_B,
/// cos phi > 0); otherwise to its left. None where the rod cannot reach the guide or stands
/// perpendicular to it (a dead point), for non-positive lengths or non-finite input.
pub fn slider_crank_closed_form(
    crank: f64,
    rod: f64,
    offset: f64,
    motion: &CrankMotion,
    right: bool,
) -> Option<SliderCrankMotion> {
    let lengths_valid = [crank, rod].iter().all(|l| l.is_finite() && *l > 0.0);
    let motion_valid =
        motion.angle.is_finite() && motion.speed.is_finite() && motion.acceleration.is_finite();
    if !(lengths_valid && motion_valid && offset.is_finite()) {
        return None;
    }
    let (r, l, e) = (crank, rod, offset);
    let (t, w, a) = (motion.angle, motion.speed, motion.acceleration);
    let (st, ct) = t.sin_cos();
    let sp = (e - r * st) / l;
    let cp2 = 1.0 - sp * sp;
    if cp2.is_nan() || cp2 <= 0.0 {
        return None;
    }
    let cp = if right { cp2.sqrt() } else { -cp2.sqrt() };
    let phi = sp.atan2(cp);
    let wp = -r * ct * w / (l * cp);
    let ap = (r * st * w * w - r * ct * a + l * sp * wp * wp) / (l * cp);
    let x = r * ct + l * cp;
    let v = -r * st * w - l * sp * wp;
    let acc = -r * ct * w * w - r * st * a - l * cp * wp * wp - l * sp * ap;
    Some(SliderCrankMotion {
        slider: [x, v, acc],
        rod: [phi, wp, ap],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn motion(angle: f64, speed: f64, acceleration: f64) -> CrankMotion {
        CrankMotion {
            angle,
            speed,
            acceleration,
        }
    }

    #[test]
    fn slider_crank_oracle_closes_its_loop_and_matches_its_own_differences() {
        let (r, l, e) = (0.3, 1.1, 0.12);
        let (theta0, omega, alpha, h) = (0.4, 60.0, 300.0, 1e-6);
        let at = |t: f64| {
            motion(
                theta0 + omega * t + 0.5 * alpha * t * t,
                omega + alpha * t,
                alpha,
            )
        };
        for right in [true, false] {
            for i in 0..40 {
                let t = i as f64 * 0.105 / 40.0;
                let m = at(t);
                let f = slider_crank_closed_form(r, l, e, &m, right).unwrap();
                let b = [r * m.angle.cos(), r * m.angle.sin()];
                let c = [b[0] + l * f.rod[0].cos(), b[1] + l * f.rod[0].sin()];
                assert!((c[0] - f.slider[0]).abs() < 1e-14 && (c[1] - e).abs() < 1e-14);
                assert_eq!(c[0] > b[0], right);
                let lo = slider_crank_closed_form(r, l, e, &at(t - h), right).unwrap();
                let hi = slider_crank_closed_form(r, l, e, &at(t + h), right).unwrap();
                let fd = |k: usize, d: usize, s: &SliderCrankMotion, u: &SliderCrankMotion| {
                    let (a, b) = if k == 0 {
                        (s.slider, u.slider)
                    } else {
                        (s.rod, u.rod)
                    };
                    (b[d] - a[d]) / (2.0 * h)
                };
                let scale = [r * omega, r * omega * omega];
                let rates = [omega, omega * omega];
                for d in 0..2 {
                    assert!((fd(0, d, &lo, &hi) - f.slider[d + 1]).abs() < 1e-6 * scale[d]);
                    assert!((fd(1, d, &lo, &hi) - f.rod[d + 1]).abs() < 1e-6 * rates[d]);
                }
            }
        }
        // A rod shorter than crank + offset cannot reach the guide with the crank pin at the
        // bottom.
        let down = motion(-std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        assert!(slider_crank_closed_form(0.3, 0.4, 0.12, &down, true).is_none());
        assert!(slider_crank_closed_form(0.0, 0.4, 0.12, &down, true).is_none());
    }
}
