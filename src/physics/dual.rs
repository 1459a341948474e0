//! Dual numbers `v + d ε` (`ε² = 0`): forward-mode differentiation of a formula by evaluating it
//! once. The tangent formulas of the cart-pole are its own formulas written on these.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A value and its derivative along one direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual {
    /// The value.
    pub v: f64,
    /// Its derivative (tangent).
    pub d: f64,
}

impl Dual {
    pub const fn new(v: f64, d: f64) -> Dual {
        Dual { v, d }
    }

    /// A quantity that does not vary along the direction.
    pub const fn constant(v: f64) -> Dual {
        Dual { v, d: 0.0 }
    }

    /// `(sin, cos)` of `self`.
    pub fn sin_cos(self) -> (Dual, Dual) {
        let (sin, cos) = super::math::sin_cos(self.v);
        (Dual::new(sin, cos * self.d), Dual::new(cos, -sin * self.d))
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual::new(self.v + o.v, self.d + o.d)
    }
}

impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual::new(self.v - o.v, self.d - o.d)
    }
}

impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual::new(-self.v, -self.d)
    }
}

impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual::new(self.v * o.v, self.d * o.v + self.v * o.d)
    }
}

impl Mul<f64> for Dual {
    type Output = Dual;
    fn mul(self, c: f64) -> Dual {
        Dual::new(self.v * c, self.d * c)
    }
}

impl Div for Dual {
    type Output = Dual;
    /// `(a/b)' = (a' - (a/b) b') / b`.
    fn div(self, o: Dual) -> Dual {
        let q = self.v / o.v;
        Dual::new(q, (self.d - q * o.d) / o.v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rules_match_central_differences() {
        // f(x) = sin(x) * (x + 2) / (x * x - 3) - cos(x) * 0.5, at two points.
        let f = |x: Dual| {
            let (sin, cos) = x.sin_cos();
            sin * (x + Dual::constant(2.0)) / (x * x - Dual::constant(3.0)) - cos * 0.5
                + -x * Dual::constant(0.25)
        };
        for x in [0.4, -2.3] {
            let exact = f(Dual::new(x, 1.0));
            let e = 1e-6;
            let fd = (f(Dual::constant(x + e)).v - f(Dual::constant(x - e)).v) / (2.0 * e);
            assert!(
                (exact.d - fd).abs() < 1e-8 * fd.abs().max(1.0),
                "{exact:?} vs {fd}"
            );
            assert_eq!(f(Dual::constant(x)).d, 0.0);
        }
    }
}
