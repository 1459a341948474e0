//! Numbers in messages as a person writes them: `5.01`, `0.001`, `1e-300`, `2.5e20`; never
//! `5.010000e0` nor three hundred zeros. Every digit string is the shortest that reads back as
//! the same `f64` (Rust's own float formatting), so nothing is lost or rounded away.

use std::fmt;

/// A number for a message: `format!("t = {}", Number(t))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Number(pub f64);

impl fmt::Display for Number {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        // Plain digits where a person would write them (0.0001 to 10^15), else scientific.
        if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&x.abs()) {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

/// Numbers joined by ", " (a list in a message).
pub fn numbers(values: &[f64]) -> String {
    values
        .iter()
        .map(|x| Number(*x).to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_as_written_and_round_trip() {
        for (x, text) in [
            (5.01, "5.01"),
            (0.001, "0.001"),
            (10.0, "10"),
            (-0.5, "-0.5"),
            (0.0, "0"),
            (1e-5, "1e-5"),
            (1e-300, "1e-300"),
            (2.5e20, "2.5e20"),
            (0.1 + 0.2, "0.30000000000000004"),
            (f64::INFINITY, "inf"),
            (f64::NAN, "NaN"),
        ] {
            assert_eq!(Number(x).to_string(), text);
            if x.is_finite() {
                assert_eq!(
                    text.parse::<f64>().unwrap().to_bits(),
                    x.to_bits(),
                    "{text}"
                );
            }
        }
        assert_eq!(numbers(&[1.0, 0.25]), "1, 0.25");
    }
}
