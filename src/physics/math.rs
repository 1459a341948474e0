//! The transcendental functions of src/physics and src/models, in one place.
//!
//! They come from the `libm` crate (pure Rust, a port of musl's), not from the platform's C
//! library: glibc, Microsoft's C runtime and wine's differ in the last bit of `sin`, `cos`, `pow`
//! and `hypot` for some arguments, and a trajectory carries such a bit along. From one source the
//! FMU's results are then the same bits on linux64 and win64 (tests/python/test_win64.py), and
//! the `.so` imports none of libm's symbols (tests/python/test_export_platforms.py). The cost, per
//! step and per initialization, is row 9 of BENCHMARKS.md.
//!
//! Only this file may call `f64::sin`-style methods in src/physics and src/models outside their
//! tests (`tests/math_in_one_place.rs` fails on any other); `sqrt`, `abs`, `powi` and the rounding
//! functions are exact or pure Rust on every platform and need no wrapper.
//!
//! Without the default feature `portable-math` (only the peer that benches/run.sh builds for row
//! 9), the same functions are std's, i.e. the platform's C library's.

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    #[cfg(feature = "portable-math")]
    return libm::sincos(x);
    #[cfg(not(feature = "portable-math"))]
    x.sin_cos()
}

/// `sin x`.
#[inline]
pub fn sin(x: f64) -> f64 {
    #[cfg(feature = "portable-math")]
    return libm::sin(x);
    #[cfg(not(feature = "portable-math"))]
    x.sin()
}

/// `cos x`.
#[inline]
pub fn cos(x: f64) -> f64 {
    #[cfg(feature = "portable-math")]
    return libm::cos(x);
    #[cfg(not(feature = "portable-math"))]
    x.cos()
}

/// `x^y`.
#[inline]
pub fn powf(x: f64, y: f64) -> f64 {
    #[cfg(feature = "portable-math")]
    return libm::pow(x, y);
    #[cfg(not(feature = "portable-math"))]
    x.powf(y)
}

/// `sqrt(x^2 + y^2)` without overflow or underflow in the squares.
#[inline]
pub fn hypot(x: f64, y: f64) -> f64 {
    #[cfg(feature = "portable-math")]
    return libm::hypot(x, y);
    #[cfg(not(feature = "portable-math"))]
    x.hypot(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against the platform's functions (glibc's here, an independent implementation): within
    /// one ulp over the angles a pendulum takes and beyond, and the identities exact where the
    /// results are exact.
    #[test]
    fn agrees_with_the_platforms_functions_to_one_ulp() {
        let ulps = |a: f64, b: f64| {
            if a == b {
                0.0
            } else {
                (a - b).abs() / f64::EPSILON / a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
            }
        };
        for i in -20_000..=20_000 {
            let x = i as f64 * 1.37e-3 + (i as f64).powi(3) * 1e-9;
            let (s, c) = sin_cos(x);
            assert_eq!((s, c), (sin(x), cos(x)), "sin_cos({x})");
            assert!(
                ulps(s, x.sin()) <= 1.0,
                "sin({x}) = {s}, platform {}",
                x.sin()
            );
            assert!(
                ulps(c, x.cos()) <= 1.0,
                "cos({x}) = {c}, platform {}",
                x.cos()
            );
            let y = 1.0 + i as f64 * 1e-4;
            assert!(ulps(powf(y.abs(), 1.0 / 16.0), y.abs().powf(1.0 / 16.0)) <= 1.0);
            assert!(ulps(hypot(x, y), x.hypot(y)) <= 1.0, "hypot({x}, {y})");
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert_eq!(powf(2.0, 10.0), 1024.0);
        assert_eq!(hypot(3.0, 4.0), 5.0);
        assert_eq!(hypot(3e300, 4e300), 5e300);
        assert!(sin(f64::NAN).is_nan() && cos(f64::INFINITY).is_nan());
    }
}
