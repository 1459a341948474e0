//! Pure numerics of the cart-pole and its LQR: no FFI, no XML, no allocation on the step path.
// The Riccati solvers are reached through `riccati`, which re-exports them.
mod care;
// The gain's sensitivities are reached through `sensitivity`, which re-exports them.
mod care_sensitivity;
pub mod cartpole;
pub mod cartpole_tangent;
pub mod closed_loop_tangent;
mod dual;
pub mod jacobian;
pub mod lqr;
mod lyapunov;
pub mod math;
pub mod riccati;
mod riccati_sweep;
mod riccati_sweep_tangent;
pub mod rk2;
pub mod sensitivity;
pub mod swing_up;
pub mod swing_up_tangent;

/// `[f(0), f(1), f(2), f(3)]`, always inlined (unlike `std::array::from_fn`, whose internals the
/// optimiser does not always inline: on the Riccati sweep that cost a call per entry).
#[inline(always)]
pub(crate) fn array4(f: impl Fn(usize) -> f64) -> [f64; 4] {
    [f(0), f(1), f(2), f(3)]
}

/// The 4x4 column array with entry `f(i, j)` in row `i`, column `j` (`m[j][i]`), always inlined.
#[inline(always)]
pub(crate) fn columns4(f: impl Fn(usize, usize) -> f64) -> [[f64; 4]; 4] {
    [
        array4(|i| f(i, 0)),
        array4(|i| f(i, 1)),
        array4(|i| f(i, 2)),
        array4(|i| f(i, 3)),
    ]
}

/// `x.ceil()`, without the libm call `f64::ceil` is on baseline x86-64 (no SSE4.1) for the usual
/// `0 < x < 2^52`; any other value (zeros, negative, huge, infinite, NaN) goes to `f64::ceil`.
#[inline(always)]
pub(crate) fn ceil(x: f64) -> f64 {
    if x > 0.0 && x < 4_503_599_627_370_496.0 {
        let truncated = (x as u64) as f64; // exact below 2^52
        if truncated < x {
            truncated + 1.0
        } else {
            truncated
        }
    } else {
        x.ceil()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn ceil_is_f64_ceil() {
        let specials = [
            0.0,
            -0.0,
            0.5,
            1.0,
            1.0 + f64::EPSILON,
            3.999_999_999_999,
            4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            1e300,
            -2.5,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
        ];
        for x in specials
            .into_iter()
            .chain((0..10_000).map(|i| i as f64 * 0.37))
        {
            assert_eq!(super::ceil(x).to_bits(), x.ceil().to_bits(), "{x}");
        }
        assert!(super::ceil(f64::NAN).is_nan());
    }
}
