//! Exact reduction of a crank angle to its phase: the angle minus the nearest whole number of
//! revolutions of the real 2 pi (not of the f64 `TAU`, which is 2.4e-16 rad short of it: a
//! remainder by `TAU` is exact as a floating-point operation but drifts from the true phase by
//! that much per revolution, 4e-8 rad at 1e9 rad, while `sin` and `cos` of the unreduced angle
//! reduce by the real 2 pi).
//!
//! Cody and Waite's two-part split 2 pi = TAU + TAU_LOW:
//!
//! ```text
//! k = round(x / TAU),   r = fma(-k, TAU, x)  (exact),   phase = r - k TAU_LOW
//! ```
//!
//! The fma is exact: for |x| >= 4, x and k TAU are both multiples of 2^-50 (TAU lies in [4, 8),
//! its last bit is 2^-50, and ulp(x) >= 2^-50), so r is a multiple of 2^-50 below 8 in
//! magnitude, which has at most 53 significant bits; for |x| < 4, k is 0 or +-1 and x - TAU is
//! exact by Sterbenz's lemma. What rounds is only k TAU_LOW (at most 0.28 rad for |x| < 2^52,
//! so 3e-17 rad of rounding) and the last subtraction: the phase is within half an ulp plus
//! 4e-17 rad of the true x - 2 pi k. Past 2^52 rad the spacing of the f64 angles themselves
//! exceeds 1 rad; there the phase is taken from `sin` and `cos` (whose own argument reduction
//! is exact) by `atan2`, to about an ulp.

use std::f64::consts::{PI, TAU};

/// 2 pi - TAU, rounded to f64 \[rad\].
const TAU_LOW: f64 = 2.449_293_598_294_706_4e-16;
/// Largest magnitude reduced by the two-part split \[rad\].
const SPLIT_LIMIT: f64 = 4_503_599_627_370_496.0; // 2^52

/// `angle` \[rad\] minus the nearest multiple of 2 pi: a value in [-pi, pi] up to rounding
/// (angles already there are returned unchanged).
pub(super) fn reduce(angle: f64) -> f64 {
    if angle.abs() <= PI || !angle.is_finite() {
        return angle;
    }
    if angle.abs() >= SPLIT_LIMIT {
        return angle.sin().atan2(angle.cos());
    }
    let mut k = (angle / TAU).round();
    let mut phase = (-k).mul_add(TAU, angle) - k * TAU_LOW;
    // The quotient's rounding and the missing k TAU_LOW can pick the neighbouring integer
    // near a half revolution.
    if phase.abs() > PI {
        k += phase.signum();
        phase = (-k).mul_add(TAU, angle) - k * TAU_LOW;
    }
    phase
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reduced_angle_has_the_sine_and_cosine_of_the_angle_to_round_off() {
        // libm's sin and cos reduce exactly: the phase must agree with them to round-off at
        // every magnitude, where a remainder by the f64 TAU is off by 4e-8 rad at 1e9 rad.
        let mut worst = 0.0_f64;
        for &x in &[
            3.2, -3.2, 4.0, 7.9, -100.0, 1e5, -1e5, 1e9, 6.3e10, 1e12, 4e15, 1e16, 1e300,
        ] {
            for i in 0..50 {
                let x = x * (1.0 + i as f64 * 1e-3);
                let p = reduce(x);
                assert!(p.abs() <= PI + 1e-15, "{x}: {p}");
                worst = worst.max((p.sin() - x.sin()).abs().max((p.cos() - x.cos()).abs()));
            }
        }
        assert!(worst < 5e-16, "{worst:e}");
        let x: f64 = 1e9;
        assert!((x.rem_euclid(TAU).sin() - x.sin()).abs() > 1e-8);
        // Angles in [-pi, pi] are kept bit for bit; whole revolutions of TAU reduce to
        // -k TAU_LOW (the rest of k real revolutions).
        for x in [0.0, 1.0, -PI, PI, -3.0] {
            assert_eq!(reduce(x).to_bits(), x.to_bits());
        }
        assert_eq!(reduce(4.0 * TAU), -4.0 * TAU_LOW);
        // The constant: TAU + TAU_LOW is 2 pi to 106 bits (pi from its decimal digits).
        let pi_digits_hi = PI;
        let pi_digits_lo = 1.224_646_799_147_353_2e-16;
        assert_eq!(TAU_LOW, 2.0 * pi_digits_lo);
        assert_eq!(TAU, 2.0 * pi_digits_hi);
    }
}
