//! The explicit midpoint rule (paper eq. 20), the integrator of every model.

/// One explicit-midpoint RK2 step (paper eq. 20) of dy/dt = f(t, y), in place. f writes the
/// derivative into its output argument; no allocation.
///
/// `y(t + h) = y + h f(t + h/2, y + h/2 f(t, y))`: two evaluations of `f`, the second at the half
/// stage, so a time-dependent `f` (feedback with a gain schedule) is sampled at `t` and `t + h/2`.
/// A new `y` within 1e-300 of the origin in every component is set to 0 ([`flush_tiny_state`]).
#[inline(always)]
pub fn rk2_midpoint_step<const N: usize, F: VectorField<N>>(
    f: &mut F,
    t: f64,
    y: &mut [f64; N],
    h: f64,
) {
    let mut slope = [0.0; N];
    f.eval(t, y, &mut slope);
    let mut mid = *y;
    for (m, k) in mid.iter_mut().zip(&slope) {
        *m += 0.5 * h * k;
    }
    f.eval(t + 0.5 * h, &mid, &mut slope);
    for (y, k) in y.iter_mut().zip(&slope) {
        *y += h * k;
    }
    flush_tiny_state(y);
}

/// A right-hand side `f(t, y)` of `dy/dt = f(t, y)`, written into its output argument. Closures
/// are vector fields; a type with an `#[inline(always)]` `eval` is inlined into the RK2 step
/// (which a closure with a large body is not), so the stage results stay in registers.
pub trait VectorField<const N: usize> {
    fn eval(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]);
}

impl<const N: usize, F: FnMut(f64, &[f64; N], &mut [f64; N])> VectorField<N> for F {
    #[inline(always)]
    fn eval(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]) {
        self(t, y, dy)
    }
}

/// A state all of whose components are smaller than this in magnitude is set to 0 after an RK2
/// step ([`flush_tiny_state`]).
pub const FLUSH_BELOW: f64 = 1e-300;

/// Sets `y` to exactly 0 when every component satisfies `|y_i| < FLUSH_BELOW = 1e-300`.
///
/// Why: a state that decays to rest (the balanced pendulum) would otherwise enter the subnormal
/// range (below 2.2e-308) after several hundred seconds and never leave it: the rounded RK2 map
/// has fixed points there (the increment `h f(y)` rounds to nothing), so every later step works
/// on subnormal operands, which take the CPU's slow path for the rest of the run. Changing the
/// importer's floating-point environment (MXCSR flush-to-zero) is not an option for an FMU.
///
/// What it changes: the flush moves each component by less than 1e-300 (absolute), and only
/// when the whole state is within 1e-300 of the origin; a state with any component of at least
/// 1e-300 in magnitude (or a non-finite one) is not touched. For an `f` with `f(0) = 0` (the cart-pole
/// with zero force) the origin is then an exact equilibrium, which the exact solution approaches
/// anyway; the unflushed floating-point trajectory stalls at about 1e-320 instead. Results
/// therefore differ from the unflushed arithmetic by less than about 1e-300.
#[inline(always)]
pub fn flush_tiny_state<const N: usize>(y: &mut [f64; N]) {
    if y.iter().all(|v| v.abs() < FLUSH_BELOW) {
        *y = [0.0; N];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::cartpole::{CartPole, State};

    /// Integrates from `t = 0` to `t_end` with `steps` equal steps.
    fn integrate<const N: usize, F: FnMut(f64, &[f64; N], &mut [f64; N])>(
        mut f: F,
        y0: [f64; N],
        t_end: f64,
        steps: usize,
    ) -> [f64; N] {
        let h = t_end / steps as f64;
        let mut y = y0;
        for i in 0..steps {
            rk2_midpoint_step(&mut f, i as f64 * h, &mut y, h);
        }
        y
    }

    fn distance<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            .sqrt()
    }

    #[test]
    fn one_step_matches_the_formula() {
        // y' = t + y from y = 1, h = 0.1: k1 = 1, mid = 1.05 at t = 0.05, k2 = 1.1, y = 1.11.
        let mut y = [1.0];
        rk2_midpoint_step(
            &mut |t, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = t + y[0],
            0.0,
            &mut y,
            0.1,
        );
        assert!((y[0] - 1.11).abs() < 1e-15, "{}", y[0]);
    }

    #[test]
    fn second_order_on_a_time_dependent_ode_with_known_solution() {
        // y'' = -y + cos(2t), y(0) = 1, y'(0) = 0: y = (4/3) cos t - (1/3) cos 2t.
        let f = |t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
            dy[0] = y[1];
            dy[1] = -y[0] + (2.0 * t).cos();
        };
        let t_end: f64 = 3.0;
        let exact = [
            4.0 / 3.0 * t_end.cos() - (2.0 * t_end).cos() / 3.0,
            -4.0 / 3.0 * t_end.sin() + 2.0 / 3.0 * (2.0 * t_end).sin(),
        ];
        let errors: Vec<f64> = [100, 200, 400]
            .iter()
            .map(|&n| distance(&integrate(f, [1.0, 0.0], t_end, n), &exact))
            .collect();
        for pair in errors.windows(2) {
            let ratio = pair[0] / pair[1];
            assert!(
                (3.7..4.3).contains(&ratio),
                "error ratio {ratio}, errors {errors:?}"
            );
        }
    }

    #[test]
    fn second_order_on_the_closed_loop_cart_pole() {
        // Example 4: u = -K w with docs/model.md's gain, control evaluated at every stage, T = 2 s.
        let plant = CartPole::PAPER;
        let k = [-1.0, -1.933262, -20.68751, -3.949231];
        let closed_loop = |_t: f64, w: &State, dw: &mut State| {
            let force = -(k[0] * w[0] + k[1] * w[1] + k[2] * w[2] + k[3] * w[3]);
            plant.derivatives(w, force, dw);
        };
        let w0 = [-2.0, 2.0, 1.0, 0.0];
        let reference = integrate(closed_loop, w0, 2.0, 64_000);
        let errors: Vec<f64> = [1000, 2000, 4000]
            .iter()
            .map(|&n| distance(&integrate(closed_loop, w0, 2.0, n), &reference))
            .collect();
        for pair in errors.windows(2) {
            let ratio = pair[0] / pair[1];
            assert!(
                (3.6..4.4).contains(&ratio),
                "error ratio {ratio}, errors {errors:?}"
            );
        }
    }

    /// Largest |E(t) - E(0)| over example 1 (free fall from 0.1 rad, F = 0, 10 s).
    fn example1_energy_drift(h: f64) -> f64 {
        let plant = CartPole::PAPER;
        let mut f = |_t: f64, w: &State, dw: &mut State| plant.derivatives(w, 0.0, dw);
        let mut w = [0.0, 0.0, 0.1, 0.0];
        let e0 = plant.energy(&w);
        let steps = (10.0 / h).round() as usize;
        let mut drift: f64 = 0.0;
        for i in 0..steps {
            rk2_midpoint_step(&mut f, i as f64 * h, &mut w, h);
            drift = drift.max((plant.energy(&w) - e0).abs());
        }
        drift
    }

    #[test]
    fn energy_drift_on_example_1() {
        let fine = example1_energy_drift(1e-3);
        let coarse = example1_energy_drift(1e-2);
        assert!(fine < 5e-5 && fine > 1e-7, "drift at h = 1e-3: {fine}");
        assert!(
            coarse < 5e-3 && coarse > 1e-5,
            "drift at h = 1e-2: {coarse}"
        );
        let ratio = coarse / fine;
        assert!(
            (50.0..200.0).contains(&ratio),
            "drift ratio {ratio} (h^2 would give 100)"
        );
    }

    #[test]
    fn only_a_state_within_1e_300_of_the_origin_is_flushed() {
        let mut y = [1e-301, -5e-301, 0.0, 2e-320];
        flush_tiny_state(&mut y);
        assert_eq!(y, [0.0; 4]);
        for kept in [
            [1e-300, 0.0, 0.0, 0.0],
            [1e-301, 1e-301, 1e-301, -2e-300],
            [f64::NAN, 0.0, 0.0, 0.0],
            [1e-320, 1e-320, f64::INFINITY, 1e-320],
        ] {
            let mut y = kept;
            flush_tiny_state(&mut y);
            assert_eq!(
                y.map(f64::to_bits),
                kept.map(f64::to_bits),
                "{kept:?} must be kept"
            );
        }
    }

    #[test]
    fn a_balanced_state_comes_to_exact_rest_within_1e_300_of_the_plain_arithmetic() {
        // Example 4 over 1000 s at h = 1 ms: the state decays through the whole floating-point
        // range. Reference: the same step without the flush and with the plain (unguarded)
        // centripetal term, i.e. IEEE gradual underflow everywhere.
        let plant = CartPole::PAPER;
        let k = [-1.0, -1.933262, -20.68751, -3.949231];
        let force = |w: &State| -(k[0] * w[0] + k[1] * w[1] + k[2] * w[2] + k[3] * w[3]);
        let plain = |w: &State| -> State {
            let (m, l) = (plant.pole_mass, plant.pole_length);
            let (j, s, ml) = (plant.pole_inertia + m * l * l, plant.cart_mass + m, m * l);
            let (sin, cos) = crate::physics::math::sin_cos(w[2]);
            let det = j * s - ml * ml * cos * cos;
            let cart = force(w) + ml * w[3] * w[3] * sin;
            let pole = ml * plant.gravity * sin;
            [
                w[1],
                (j * cart - ml * cos * pole) / det,
                w[3],
                (s * pole - ml * cos * cart) / det,
            ]
        };
        let h = 1e-3;
        let mut ours = [-2.0, 2.0, 1.0, 0.0];
        let mut reference = ours;
        let mut f = |_t: f64, w: &State, dw: &mut State| plant.derivatives(w, force(w), dw);
        let mut max_tiny_difference: f64 = 0.0;
        let mut rest_from = None;
        for i in 0..1_000_000 {
            rk2_midpoint_step(&mut f, i as f64 * h, &mut ours, h);
            let k1 = plain(&reference);
            let mid: State = std::array::from_fn(|j| reference[j] + 0.5 * h * k1[j]);
            let k2 = plain(&mid);
            for j in 0..4 {
                reference[j] += h * k2[j];
            }
            let scale = reference.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if scale > 1e-250 {
                // Far from rest: identical, bit for bit.
                assert_eq!(ours, reference, "step {i}");
            } else {
                let difference = (0..4).fold(0.0f64, |a, j| a.max((ours[j] - reference[j]).abs()));
                max_tiny_difference = max_tiny_difference.max(difference);
            }
            if rest_from.is_none() && ours == [0.0; 4] {
                rest_from = Some(i);
            }
            if rest_from.is_some() {
                assert_eq!(ours, [0.0; 4], "rest is exact and final (step {i})");
            }
        }
        assert!(max_tiny_difference < 1e-300, "{max_tiny_difference:e}");
        assert!(
            rest_from.is_some(),
            "the state never came to rest: {ours:?}"
        );
        // The plain arithmetic stalls in the subnormal range instead of reaching 0.
        assert!(reference.iter().any(|v| v.is_subnormal()), "{reference:?}");
    }
}
