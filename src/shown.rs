//! Numbers in messages: [`Shown`] prints an `f64` as Rust's `Display` does where that is short
//! (zero, and magnitudes from 1e-4 to below 1e15: `0.3`, `-1`, `100000`), and in scientific
//! notation beyond (`1e-130`, `4.000000000000001e-134`, `1e300`), where `Display` would write
//! hundreds of digits. Both are exact: the shortest digits that read back as the same number.
//! Depends on nothing else in the crate.

use std::fmt;

/// An `f64` for a message (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shown(pub f64);

impl fmt::Display for Shown {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        let magnitude = x.abs();
        if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&magnitude) {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers_as_display_long_ones_in_scientific_notation() {
        for (x, text) in [
            (0.0, "0"),
            (-0.3, "-0.3"),
            (2.34, "2.34"),
            (1e5, "100000"),
            (6.3e10, "63000000000"),
            (1e-4, "0.0001"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
            (1e-130, "1e-130"),
            (-4.000000000000001e-134, "-4.000000000000001e-134"),
            (1e300, "1e300"),
            (2.5e15, "2.5e15"),
        ] {
            assert_eq!(Shown(x).to_string(), text);
        }
        // Exact either way: the text reads back as the number.
        for x in [1e-130, 0.1 + 0.2, 123456.789, -7.0e-300] {
            assert_eq!(Shown(x).to_string().parse::<f64>().unwrap(), x);
        }
    }
}
