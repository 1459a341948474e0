//! The backward explicit-midpoint sweep of the Riccati differential equation (paper eq. 26,
//! sub-stepped against docs/model.md's "hazard") for a finite horizon, with the rate bounds of the
//! Riccati flow that choose its sub-steps.

use crate::physics::riccati::{is_finite, symmetrised, LqrProblem, RiccatiError};
use crate::physics::{array4, ceil, columns4, math};
use nalgebra::{Matrix4, SMatrix};

/// Most points (grid intervals + 1) a backward sweep may produce: 10 million Matrix4 are 1.28 GB.
pub const MAX_RICCATI_POINTS: usize = 10_000_000;
/// Most RK2 sub-steps one backward sweep may take (some 10 s in a release build).
pub const MAX_RICCATI_SUBSTEPS: u64 = 50_000_000;
/// Each sub-step keeps `h_sub * rate` below this, `rate` bounding the fastest eigenvalue of the
/// linearised Riccati flow; explicit midpoint is stable for `|h λ| < 2` on the real axis.
pub const MAX_STEP_TIMES_RATE: f64 = 0.25;
/// `n = ceil(horizon / h)` ignores this relative excess, so 0.07 / 0.01 gives 7 intervals.
const GRID_TOLERANCE: f64 = 1e-9;

/// Number of grid intervals `n = ceil(horizon / h)` (ignoring a relative excess of 1e-9), at
/// least 1 for a positive horizon, 0 for a zero horizon; errors if `n + 1 > MAX_RICCATI_POINTS`.
pub fn riccati_grid_intervals(horizon: f64, h: f64) -> Result<usize, RiccatiError> {
    if !(horizon.is_finite() && horizon >= 0.0) {
        return Err(RiccatiError::InvalidInput {
            reason: "the horizon must be finite and >= 0",
        });
    }
    if !(h.is_finite() && h > 0.0) {
        return Err(RiccatiError::InvalidInput {
            reason: "the Riccati step must be finite and > 0",
        });
    }
    if horizon == 0.0 {
        return Ok(0);
    }
    let n = (horizon / h * (1.0 - GRID_TOLERANCE)).ceil().max(1.0);
    if n.is_nan() || n >= MAX_RICCATI_POINTS as f64 {
        return Err(RiccatiError::TableTooLarge {
            points: (n + 1.0) as u64, // saturating
            limit: MAX_RICCATI_POINTS,
        });
    }
    Ok(n as usize)
}

/// P at grid times `t_i = i * (horizon / n)`, `i = 0..=n`, `n = riccati_grid_intervals(horizon, h)`,
/// element `n` being `p_terminal`; see [`riccati_backward_rk2_visit`].
pub fn riccati_backward_rk2(
    problem: &LqrProblem,
    p_terminal: &Matrix4<f64>,
    horizon: f64,
    h: f64,
) -> Result<Vec<Matrix4<f64>>, RiccatiError> {
    let points = riccati_grid_intervals(horizon, h)? + 1;
    let mut table = Vec::new();
    table
        .try_reserve_exact(points)
        .map_err(|_| RiccatiError::OutOfMemory { points })?;
    table.resize(points, Matrix4::zeros());
    riccati_backward_rk2_visit(problem, p_terminal, horizon, h, |i, p| {
        if let Some(slot) = table.get_mut(i) {
            *slot = *p;
        }
    })?;
    Ok(table)
}

/// Work done by a backward sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SweepCount {
    /// Grid intervals `n` (the table has `n + 1` points).
    pub intervals: usize,
    /// RK2 steps taken, including sub-steps and redone ones (`n` when nothing was split).
    pub substeps: u64,
}

/// The backward sweep without a table: calls `visit(i, P(t_i))` for `i = n, n-1, ..., 0`
/// (`P(t_n)` is `p_terminal` as given) and returns the work done.
///
/// Each grid step is docs/model.md's explicit midpoint, `P_mid = P - h/2 f(P)`,
/// `P_next = P - h f(P_mid)`, `f(P) = -(A'P + PA - PGP + Q)`, symmetrised. It is split into
/// sub-steps whenever `h * rate > MAX_STEP_TIMES_RATE`, where `rate` bounds the eigenvalues of
/// the flow's linearisation `X -> (A - GP)'X + X(A - GP)` (twice the spectral radius of
/// `A - GP`, re-evaluated at every sub-step). A step that is too coarse would otherwise settle
/// on a spurious fixed point of the RK2 map or overflow. At the paper's settings nothing is
/// split. Limitation: the midpoint rule is not stable on the imaginary axis, so a closed loop
/// with a fast, almost undamped oscillation (damping ratio below about 1 %) would need a
/// smaller step than this rule picks; the cart-pole's LQR loops are well damped.
pub fn riccati_backward_rk2_visit<V: FnMut(usize, &Matrix4<f64>)>(
    problem: &LqrProblem,
    p_terminal: &Matrix4<f64>,
    horizon: f64,
    h: f64,
    visit: V,
) -> Result<SweepCount, RiccatiError> {
    riccati_backward_rk2_observe(problem, p_terminal, horizon, h, &mut GridPoints(visit))
}

/// What a backward sweep reports as it goes: every grid point (as
/// [`riccati_backward_rk2_visit`]'s `visit`) and every accepted RK2 sub-step, which is what a
/// tangent sweep must follow to differentiate exactly the scheme that was run.
pub(crate) trait SweepObserver {
    /// `P(t_i)`, for `i = n, n-1, ..., 0`.
    fn point(&mut self, i: usize, p: &Matrix4<f64>);
    /// An accepted explicit-midpoint step of length `step` from `p` toward earlier times
    /// (`p` is the sweep's symmetric state before the step); called before the grid point the
    /// step ends on, if it ends on one.
    fn substep(&mut self, p: &Matrix4<f64>, step: f64);
}

/// The observer of [`riccati_backward_rk2_visit`]: grid points only.
struct GridPoints<V>(V);

impl<V: FnMut(usize, &Matrix4<f64>)> SweepObserver for GridPoints<V> {
    #[inline(always)]
    fn point(&mut self, i: usize, p: &Matrix4<f64>) {
        (self.0)(i, p)
    }
    #[inline(always)]
    fn substep(&mut self, _p: &Matrix4<f64>, _step: f64) {}
}

/// [`riccati_backward_rk2_visit`] with a [`SweepObserver`] (which also sees the sub-steps).
pub(crate) fn riccati_backward_rk2_observe<O: SweepObserver>(
    problem: &LqrProblem,
    p_terminal: &Matrix4<f64>,
    horizon: f64,
    h: f64,
    observer: &mut O,
) -> Result<SweepCount, RiccatiError> {
    problem.check()?;
    if !is_finite(p_terminal) {
        return Err(RiccatiError::InvalidInput {
            reason: "the terminal P must be finite",
        });
    }
    let n = riccati_grid_intervals(horizon, h)?;
    observer.point(n, p_terminal);
    if n == 0 {
        return Ok(SweepCount {
            intervals: 0,
            substeps: 0,
        });
    }
    let grid_step = horizon / n as f64;
    let p = symmetrised(p_terminal);
    let mut state = (p, rate_bound_settling::<false>(problem, &p, f64::NAN));
    let mut substeps: u64 = 0;
    if is_second_order(problem) {
        for i in (0..n).rev() {
            state = advance_one_interval::<true, O>(
                problem,
                state,
                grid_step,
                &mut substeps,
                observer,
            )?;
            observer.point(i, &state.0);
        }
    } else {
        for i in (0..n).rev() {
            state = advance_one_interval::<false, O>(
                problem,
                state,
                grid_step,
                &mut substeps,
                observer,
            )?;
            observer.point(i, &state.0);
        }
    }
    Ok(SweepCount {
        intervals: n,
        substeps,
    })
}

/// [`flow_rate_bound`] at some P, or a cheaper upper bound of it where that bound already
/// settles the decision it is needed for (see [`rate_bound_settling`]): the sweep's sub-step
/// choices, hence its results, are exactly those made with `flow_rate_bound` everywhere, at a
/// fraction of the cost (the bound's 4 matrix squarings and the 16th root were half of the
/// sweep's time).
#[derive(Clone, Copy, Debug)]
struct Rate {
    value: f64,
    exact: bool,
}

/// Relative margin on the cheap bounds of [`rate_bound_settling`]: covers the rounding of the
/// squarings that the exact bound does on top of them.
const RATE_BOUND_MARGIN: f64 = 1.0 + 1e-3;

/// An upper bound of [`flow_rate_bound`] at `p` that is at most `limit` if a cheap one is, else
/// the exact value. The cheap ones are `2 ||A_cl||_F` and `2 ||A_cl^2||_F^(1/2)` (times
/// [`RATE_BOUND_MARGIN`]): Gelfand's sequence `||M^(2^k)||^(1/2^k)` never increases, and the
/// exact bound is its k = 4 term. They are compared with `limit` squared (no square roots), and
/// a settled answer is `limit` itself, so a decision "rate <= limit" made with it is the one the
/// exact value gives. A `limit` that is not positive (or NaN) always gives the exact value.
#[inline(always)]
fn rate_bound_settling<const KINEMATIC: bool>(
    problem: &LqrProblem,
    p: &Matrix4<f64>,
    limit: f64,
) -> Rate {
    let closed_loop = closed_loop_columns::<KINEMATIC>(problem, p);
    if limit > 0.0 {
        let settled = Rate {
            value: limit,
            exact: false,
        };
        let (limit2, margin2) = (limit * limit, RATE_BOUND_MARGIN * RATE_BOUND_MARGIN);
        // Unnormalised squares may overflow: an infinite bound settles nothing.
        let first = 4.0 * sum_of_squares(&closed_loop) * margin2; // (2 ||M|| margin)^2
        if first.is_finite() && first <= limit2 {
            return settled;
        }
        let second = 16.0 * sum_of_squares(&square_columns(&closed_loop)) * margin2 * margin2;
        if second.is_finite() && second <= limit2 * limit2 {
            return settled;
        }
    }
    let scale = sum_of_squares(&closed_loop).sqrt();
    if !(scale > 0.0 && scale.is_finite()) {
        // 0 (no dynamics) or not finite (refused by the caller).
        return Rate {
            value: 2.0 * scale,
            exact: true,
        };
    }
    // Norm 1: the squarings cannot overflow.
    let mut power: [[f64; 4]; 4] = columns4(|i, j| closed_loop[j][i] / scale);
    for _ in 0..4 {
        power = square_columns(&power);
    }
    Rate {
        value: 2.0 * scale * math::powf(sum_of_squares(&power).sqrt(), 1.0 / 16.0),
        exact: true,
    }
}

/// The largest rate for which an interval of `length` is one sub-step (`length * rate /
/// MAX_STEP_TIMES_RATE <= 1`), lowered by 1e-9 relative so that the rounding of that test
/// cannot turn it around.
fn one_piece_limit(length: f64) -> f64 {
    MAX_STEP_TIMES_RATE / length * (1.0 - 1e-9)
}

/// `A - B K`, `K = r^-1 B' P`, as column arrays (`m[j][i]` is entry (i, j)).
#[inline(always)]
fn closed_loop_columns<const KINEMATIC: bool>(
    problem: &LqrProblem,
    p: &Matrix4<f64>,
) -> [[f64; 4]; 4] {
    let (ac, pc, b) = (&problem.a.data.0, &p.data.0, &problem.b);
    let inverse_r = 1.0 / problem.r;
    let k = array4(|j| {
        if KINEMATIC {
            (b[1] * pc[j][1] + b[3] * pc[j][3]) * inverse_r // B_0 = B_2 = 0
        } else {
            (b[0] * pc[j][0] + b[1] * pc[j][1] + b[2] * pc[j][2] + b[3] * pc[j][3]) * inverse_r
        }
    });
    // With B_0 = B_2 = 0, rows 0 and 2 are those of A.
    columns4(|i, j| {
        if KINEMATIC && (i == 0 || i == 2) {
            ac[j][i]
        } else {
            ac[j][i] - b[i] * k[j]
        }
    })
}

/// The sum of the squared entries of a 4x4 column array (the squared Frobenius norm), in four
/// independent partial sums (one per row).
#[inline(always)]
fn sum_of_squares(m: &[[f64; 4]; 4]) -> f64 {
    let mut partial = [0.0; 4];
    for column in m {
        for i in 0..4 {
            partial[i] += column[i] * column[i];
        }
    }
    (partial[0] + partial[1]) + (partial[2] + partial[3])
}

/// `M M` of a 4x4 column array.
#[inline(always)]
fn square_columns(m: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    // (M M)_ij = sum_k M_ik M_kj = sum_k m[k][i] m[j][k]
    columns4(|i, j| m[0][i] * m[j][0] + m[1][i] * m[j][1] + m[2][i] * m[j][2] + m[3][i] * m[j][3])
}

/// Moves `p` back by `interval` in sub-steps `s` with `s * rate <= MAX_STEP_TIMES_RATE` at the
/// start of each; a sub-step is redone at half the size if the rate at its end exceeds twice
/// that (P can grow fast, e.g. `P ~ Q (T - t)` right after `P(T) = 0` with large Q).
/// `substeps` counts every attempt against [`MAX_RICCATI_SUBSTEPS`]; `observer` sees each
/// accepted one.
/// `rate` is `flow_rate_bound` at `p` (or an upper bound that decides alike), passed in and out
/// so that each state's is computed once.
///
/// Both decisions depend on the rate monotonically, so an upper bound that already gives "one
/// piece" or "accept" gives the answer `flow_rate_bound` would; only otherwise is the exact
/// bound computed, and then used.
#[inline(always)]
fn advance_one_interval<const KINEMATIC: bool, O: SweepObserver>(
    problem: &LqrProblem,
    (mut p, mut rate): (Matrix4<f64>, Rate),
    interval: f64,
    substeps: &mut u64,
    observer: &mut O,
) -> Result<(Matrix4<f64>, Rate), RiccatiError> {
    // "A whole interval in one piece" is the strictest test a rate has to pass, so a bound that
    // passes it also passes the acceptance test of any sub-step (none is longer than an interval).
    let next_limit = one_piece_limit(interval);
    let mut remaining = interval;
    loop {
        let pieces_for = |rate: f64| ceil(remaining * rate / MAX_STEP_TIMES_RATE).max(1.0);
        let mut pieces = pieces_for(rate.value);
        if !(pieces <= 1.0 || rate.exact) {
            rate = rate_bound_settling::<KINEMATIC>(problem, &p, one_piece_limit(remaining));
            pieces = pieces_for(rate.value);
        }
        let (next, next_rate, last, step) = loop {
            let needed = *substeps as f64 + pieces; // infinite for an overflowing rate
            if needed.is_nan() || needed > MAX_RICCATI_SUBSTEPS as f64 {
                return Err(RiccatiError::TooStiff {
                    substeps: needed as u64, // saturating
                    limit: MAX_RICCATI_SUBSTEPS,
                });
            }
            let last = pieces <= 1.0;
            let step = if last { remaining } else { remaining / pieces };
            let next = backward_midpoint_step::<KINEMATIC>(problem, &p, step);
            let next_rate = rate_bound_settling::<KINEMATIC>(problem, &next, next_limit);
            *substeps += 1;
            // NaN rates (non-finite `next`) fail this test too.
            if step * next_rate.value <= 2.0 * MAX_STEP_TIMES_RATE {
                break (next, next_rate, last, step);
            }
            pieces *= 2.0;
        };
        observer.substep(&p, step);
        (p, rate) = (next, next_rate);
        remaining -= step;
        if last {
            return Ok((p, rate));
        }
    }
}

/// Whether the problem is a second-order system in (position, velocity) pairs, as the
/// cart-pole's linearisation is: row 0 of `A` is `e_1'`, row 2 is `e_3'` (the kinematic 1's) and
/// the input acts on the velocities only (`B_0 = B_2 = 0`).
fn is_second_order(problem: &LqrProblem) -> bool {
    let ac = &problem.a.data.0; // ac[column][row]
    (0..4)
        .all(|j| ac[j][0] == f64::from(u8::from(j == 1)) && ac[j][2] == f64::from(u8::from(j == 3)))
        && problem.b[0] == 0.0
        && problem.b[2] == 0.0
}

/// One explicit-midpoint step of `dP/dt = f(P)` from `t` to `t - step`, for a symmetric `p`;
/// `KINEMATIC` when [`is_second_order`] holds (then `P A` and `P B` skip the products with the
/// zeros and ones of those rows and entries, which changes no bit of the result).
#[inline(always)]
fn backward_midpoint_step<const KINEMATIC: bool>(
    problem: &LqrProblem,
    p: &Matrix4<f64>,
    step: f64,
) -> Matrix4<f64> {
    // f(P) = -Ric(P), so P - s f(P) = P + s Ric(P): the same operations as
    // `symmetrised(&(p + Ric(p + Ric(p) * (0.5 * step)) * step))`. Every matrix here is
    // symmetric (Ric maps symmetric to exactly symmetric), so only the upper triangle is computed
    // and mirrored, which makes the final symmetrisation an identity.
    let pc = &p.data.0;
    let ric = symmetric_riccati_operator::<KINEMATIC>(problem, pc);
    let half = 0.5 * step;
    let mid = upper_triangle(|i, j| pc[j][i] + ric[j][i] * half);
    let ric = symmetric_riccati_operator::<KINEMATIC>(problem, &mid);
    Matrix4::from_data(nalgebra::ArrayStorage(upper_triangle(|i, j| {
        pc[j][i] + ric[j][i] * step
    })))
}

/// The symmetric 4x4 column array with entries `entry(i, j)` for `i <= j`.
#[inline(always)]
fn upper_triangle(entry: impl Fn(usize, usize) -> f64) -> [[f64; 4]; 4] {
    // Entry (i, j) of the result is entry(min, max) of its indices.
    columns4(|i, j| entry(i.min(j), i.max(j)))
}

/// [`LqrProblem::riccati_operator`] for a symmetric `p` (every P of the sweep is: the operator
/// maps symmetric to exactly symmetric here, and each step is symmetric by construction), written
/// out on the column arrays: `A'P = (PA)'`, so one 4x4 product instead of two, and nothing left to
/// a non-inlined generic product. Same terms, summed in the same order as the general operator;
/// the result is exactly symmetric.
#[inline(always)]
fn symmetric_riccati_operator<const KINEMATIC: bool>(
    problem: &LqrProblem,
    pc: &[[f64; 4]; 4], // pc[column][row]
) -> [[f64; 4]; 4] {
    let ac = &problem.a.data.0;
    let qc = &problem.q.data.0;
    let b = &problem.b;
    // x = P A, by columns: x[j][i] = sum_k P_ik A_kj, summed in the order k = 0, 1, 2, 3.
    let mut x = [[0.0; 4]; 4];
    for (j, column) in x.iter_mut().enumerate() {
        for (i, entry) in column.iter_mut().enumerate() {
            *entry = if KINEMATIC {
                // A_0j = [j == 1], A_2j = [j == 3]: a product with 0 adds nothing (up to the sign
                // of a zero) and one with 1 is exact, so this is the general sum, term by term.
                let sum = pc[1][i] * ac[j][1];
                let sum = if j == 1 { pc[0][i] + sum } else { sum };
                let sum = if j == 3 { sum + pc[2][i] } else { sum };
                sum + pc[3][i] * ac[j][3]
            } else {
                pc[0][i] * ac[j][0]
                    + pc[1][i] * ac[j][1]
                    + pc[2][i] * ac[j][2]
                    + pc[3][i] * ac[j][3]
            };
        }
    }
    let pb = array4(|i| {
        if KINEMATIC {
            pc[1][i] * b[1] + pc[3][i] * b[3] // B_0 = B_2 = 0
        } else {
            pc[0][i] * b[0] + pc[1][i] * b[1] + pc[2][i] * b[2] + pc[3][i] * b[3]
        }
    });
    // One division instead of 16: `(PB)_i (PB)_j (1/r)`, symmetric in i and j exactly (it differs
    // from `/ r` by an ulp at most).
    let inverse_r = 1.0 / problem.r;
    // (A'P)_ij + (PA)_ij + Q_ij - (PB)_i (PB)_j / r, with (A'P)_ij = (PA)_ji = x[i][j]. Q is
    // symmetric only to 1e-12 relative (`LqrProblem::check`), so its upper triangle is used.
    upper_triangle(|i, j| x[i][j] + x[j][i] + qc[j][i] - pb[i] * pb[j] * inverse_r)
}

/// `2 ||A_cl^16||_F^(1/16)` with `A_cl = A - G P`: an upper bound of twice the spectral radius,
/// hence of every `|λ_i + λ_j|` of the linearised flow. The power (Gelfand's formula) makes it
/// tight for the very non-normal closed loops of aggressive weights, where `||A_cl||` itself can
/// exceed the spectral radius a thousandfold.
pub fn flow_rate_bound(problem: &LqrProblem, p: &Matrix4<f64>) -> f64 {
    rate_bound_settling::<false>(problem, p, f64::NAN).value
}

/// `2 ||H^16||_F^(1/16)` for the Hamiltonian `H = [[A, -G], [-Q, -A']]`: an upper bound of
/// twice the spectral radius of `H`, whose eigenvalues are those of the stabilising closed loop
/// `A - G P_inf` and their negatives. So it bounds the rate of the Riccati flow near its
/// stationary solution (what [`flow_rate_bound`] at `P_inf` bounds) without solving for `P_inf`:
/// a few 8x8 products instead of a Newton iteration. (On the paper's problems it is also the
/// tighter of the two: 17.3 against 20.1 on example 4, whose `2 rho` is 16.9.)
pub fn hamiltonian_rate_bound(problem: &LqrProblem) -> f64 {
    let g = problem.input_weight();
    let mut h = SMatrix::<f64, 8, 8>::zeros();
    h.fixed_view_mut::<4, 4>(0, 0).copy_from(&problem.a);
    h.fixed_view_mut::<4, 4>(0, 4).copy_from(&-g);
    h.fixed_view_mut::<4, 4>(4, 0).copy_from(&-problem.q);
    h.fixed_view_mut::<4, 4>(4, 4)
        .copy_from(&-problem.a.transpose());
    let scale = h.norm();
    if !(scale > 0.0 && scale.is_finite()) {
        return 2.0 * scale; // 0 (no dynamics) or not finite
    }
    let mut power = h / scale; // norm 1: the squarings cannot overflow
    for _ in 0..4 {
        power = power * power;
    }
    2.0 * scale * math::powf(power.norm(), 1.0 / 16.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::care::tests::spectral_radius;
    use crate::physics::care::{solve_care, solve_care_verified};
    use crate::physics::cartpole::CartPole;
    use crate::physics::lqr::gain_from_riccati;
    use crate::physics::riccati::tests::cart_pole_problem;
    use nalgebra::Vector4;

    fn relative_error(a: [f64; 4], b: [f64; 4]) -> f64 {
        let diff: f64 = (0..4).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt();
        diff / b.iter().map(|v| v * v).sum::<f64>().sqrt()
    }

    #[test]
    fn grid_and_table_layout() {
        assert_eq!(riccati_grid_intervals(0.07, 0.01), Ok(7));
        assert_eq!(riccati_grid_intervals(0.075, 0.01), Ok(8));
        assert_eq!(riccati_grid_intervals(1e-300, 0.01), Ok(1));
        assert_eq!(riccati_grid_intervals(0.0, 0.01), Ok(0));
        assert!(matches!(
            riccati_grid_intervals(1000.0, 1e-5),
            Err(RiccatiError::TableTooLarge {
                limit: MAX_RICCATI_POINTS,
                ..
            })
        ));
        // The points such a grid would have, n + 1 (here n = 1e8 intervals).
        assert_eq!(
            riccati_grid_intervals(1000.0, 1e-5),
            Err(RiccatiError::TableTooLarge {
                points: 100_000_001,
                limit: MAX_RICCATI_POINTS,
            })
        );
        assert!(riccati_grid_intervals(1e300, 1e-300).is_err());
        let problem = cart_pole_problem(&CartPole::PAPER, [1.0; 4], 1.0);
        let terminal = problem.q * 2.0;
        let table = riccati_backward_rk2(&problem, &terminal, 0.07, 0.01).expect("short sweep");
        assert_eq!(table.len(), 8);
        assert_eq!(table[7], terminal);
        // One grid step by hand: the paper's explicit midpoint (h = 0.001 needs no sub-steps).
        let table = riccati_backward_rk2(&problem, &terminal, 0.002, 0.001).expect("short sweep");
        let f = |p: &Matrix4<f64>| -problem.riccati_operator(p);
        let mid = terminal - f(&terminal) * 0.0005;
        let expected = symmetrised(&(terminal - f(&mid) * 0.001));
        assert!((table[1] - expected).norm() < 1e-14 * expected.norm());
        assert_ne!(table[1], table[2]);
    }

    #[test]
    fn long_finite_horizon_converges_to_the_algebraic_solution() {
        for q_diag in [[1.0; 4], [0.0, 1.0, 1.0, 1.0]] {
            let problem = cart_pole_problem(&CartPole::PAPER, q_diag, 1.0);
            let k_inf = gain_from_riccati(&problem, &solve_care(&problem).expect("solvable"));
            let table =
                riccati_backward_rk2(&problem, &Matrix4::zeros(), 10.0, 0.001).expect("sweep");
            assert_eq!(table.len(), 10_001);
            let k0 = gain_from_riccati(&problem, &table[0]);
            let error = relative_error(k0, k_inf);
            assert!(
                error < 1e-8,
                "K(0) vs K_inf: relative error {error:e} for Q = {q_diag:?}"
            );
            // Near the end the gain is far from it (P(T) = 0 means K(T) = 0).
            assert_eq!(gain_from_riccati(&problem, &table[10_000]), [0.0; 4]);
        }
    }

    /// The paper's sweep without sub-steps, run until it is stationary (for the hazard test).
    fn plain_sweep(problem: &LqrProblem, h: f64, steps: usize) -> Matrix4<f64> {
        let mut p = Matrix4::zeros();
        for _ in 0..steps {
            p = backward_midpoint_step::<false>(problem, &p, h);
        }
        p
    }

    #[test]
    fn the_paper_step_is_not_split() {
        // Example 4 at h_riccati = 0.001: the sweep is exactly the paper's scheme.
        let problem = cart_pole_problem(&CartPole::PAPER, [1.0; 4], 1.0);
        let table = riccati_backward_rk2(&problem, &Matrix4::zeros(), 1.0, 0.001).expect("sweep");
        assert_eq!(table[0], plain_sweep(&problem, 0.001, 1000));
        let count = riccati_backward_rk2_visit(&problem, &Matrix4::zeros(), 1.0, 0.001, |_, _| {});
        assert_eq!(
            count,
            Ok(SweepCount {
                intervals: 1000,
                substeps: 1000
            })
        );
    }

    #[test]
    fn aggressive_weights_are_sub_stepped() {
        // Closed-loop eigenvalues -552 +- 430i (h = 0.01 times that is far outside RK2's stability
        // region) and -2.52 +- 1.71i, so P(t) converges like exp(-5 (T - t)): T = 8 is enough.
        // (With q_x = 1 instead of 1e6 the slow pair is -0.071 +- 0.071i and T = 200 is needed;
        // that also works but takes minutes in a debug build.)
        let problem = cart_pole_problem(&CartPole::PAPER, [1e6, 1.0, 1e6, 1.0], 1e-4);
        let solution = solve_care_verified(&problem).expect("solvable");
        assert!(solution.residual < 1e-9);
        let k_inf = gain_from_riccati(&problem, &solution.p);
        let table = riccati_backward_rk2(&problem, &Matrix4::zeros(), 8.0, 0.01).expect("sweep");
        assert!(table.iter().all(is_finite));
        let k0 = gain_from_riccati(&problem, &table[0]);
        let error = relative_error(k0, k_inf);
        assert!(
            error < 1e-8,
            "K(0) = {k0:?} vs K_inf = {k_inf:?}: {error:e}"
        );
        // The same step without sub-steps goes wrong (this is what the sub-steps are for).
        let plain = plain_sweep(&problem, 0.01, 300);
        let plain_ok =
            is_finite(&plain) && relative_error(gain_from_riccati(&problem, &plain), k_inf) < 1e-3;
        assert!(!plain_ok, "the unsplit sweep unexpectedly worked");
    }

    /// `A = a I` and `Q = q I`, with the cart-pole's input and r = 1: every mode at rate `a`.
    fn scalar_dynamics(a: f64, q: f64) -> LqrProblem {
        LqrProblem {
            a: Matrix4::identity() * a,
            q: Matrix4::identity() * q,
            ..cart_pole_problem(&CartPole::PAPER, [1.0; 4], 1.0)
        }
    }

    /// The cap on sub-steps counts every sub-step of the sweep: a sweep that needs some ten
    /// thousand per interval runs, and one that would need 10^12 is refused before its first
    /// step, with the number it would need.
    #[test]
    fn the_sub_step_cap_counts_the_whole_sweep() {
        let fast = |a: f64| scalar_dynamics(a, 1.0);
        // 2 ||A^16||^(1/16) = 5218: 10 436 pieces in each of the 2 intervals of 0.5 s.
        let count =
            riccati_backward_rk2_visit(&fast(-2500.0), &Matrix4::zeros(), 1.0, 0.5, |_, _| {})
                .expect("a stiff sweep within the cap");
        assert!((20_000..22_000).contains(&count.substeps), "{count:?}");
        match riccati_backward_rk2_visit(&fast(-1e12), &Matrix4::zeros(), 1.0, 0.5, |_, _| {}) {
            Err(RiccatiError::TooStiff { substeps, limit }) => {
                assert_eq!(limit, MAX_RICCATI_SUBSTEPS);
                // ceil(0.5 * 2.09e12 / 0.25) pieces for the first interval.
                assert!((4.1e12..4.3e12).contains(&(substeps as f64)), "{substeps}");
            }
            other => panic!("{other:?}"),
        }
    }

    /// The sweep as it was before the lazy rate: `flow_rate_bound` at every state.
    fn sweep_with_exact_rates(
        problem: &LqrProblem,
        p_terminal: &Matrix4<f64>,
        horizon: f64,
        h: f64,
    ) -> (Vec<Matrix4<f64>>, u64) {
        // As the sweep does: a non-finite A would never end the loop below.
        problem.check().expect("a valid problem");
        let n = riccati_grid_intervals(horizon, h).expect("grid");
        let grid_step = horizon / n as f64;
        let mut p = symmetrised(p_terminal);
        let mut rate = flow_rate_bound(problem, &p);
        let mut table = vec![*p_terminal];
        let mut substeps = 0u64;
        for _ in 0..n {
            let mut remaining = grid_step;
            loop {
                let mut pieces = (remaining * rate / MAX_STEP_TIMES_RATE).ceil().max(1.0);
                let (next, next_rate, last, step) = loop {
                    let last = pieces <= 1.0;
                    let step = if last { remaining } else { remaining / pieces };
                    let next = backward_midpoint_step::<false>(problem, &p, step);
                    let next_rate = flow_rate_bound(problem, &next);
                    substeps += 1;
                    if step * next_rate <= 2.0 * MAX_STEP_TIMES_RATE {
                        break (next, next_rate, last, step);
                    }
                    pieces *= 2.0;
                };
                (p, rate) = (next, next_rate);
                remaining -= step;
                if last {
                    break;
                }
            }
            table.push(p);
        }
        table.reverse();
        (table, substeps)
    }

    #[test]
    fn the_lazy_rate_bound_changes_no_bit_of_the_sweep() {
        let paper = cart_pole_problem(&CartPole::PAPER, [1.0; 4], 1.0);
        let aggressive = cart_pole_problem(&CartPole::PAPER, [1e6, 1.0, 1e6, 1.0], 1e-4);
        let slow = |a: f64| scalar_dynamics(a, 1e-3);
        let cases = [
            (paper, Matrix4::zeros(), 2.0, 1e-3),
            (paper, Matrix4::identity() * 100.0, 1.0, 0.05),
            (aggressive, Matrix4::zeros(), 1.0, 0.01),
            (aggressive, Matrix4::identity(), 0.5, 0.02),
            // Slow dynamics on intervals longer than 1 s (rates from 0.02 at the start), each one
            // piece or a few: a one-piece limit that is too large for such an interval (as
            // `MAX_STEP_TIMES_RATE * length` or `% length` would be) settles wrongly.
            (slow(-0.01), Matrix4::zeros(), 20.0, 2.0),
            (slow(-0.05), Matrix4::zeros(), 20.0, 2.0),
            (slow(-0.15), Matrix4::identity(), 10.0, 2.5),
        ];
        for (problem, p_terminal, horizon, h) in cases {
            let (expected, expected_substeps) =
                sweep_with_exact_rates(&problem, &p_terminal, horizon, h);
            let mut table = vec![Matrix4::zeros(); expected.len()];
            let count =
                riccati_backward_rk2_visit(&problem, &p_terminal, horizon, h, |i, p| table[i] = *p)
                    .expect("sweep");
            assert_eq!(count.substeps, expected_substeps, "h = {h}");
            for (i, (a, b)) in table.iter().zip(&expected).enumerate() {
                assert!(
                    a.iter()
                        .zip(b.iter())
                        .all(|(x, y)| x.to_bits() == y.to_bits()),
                    "h = {h}, point {i}: {a} vs {b}"
                );
            }
        }
        // The aggressive cases really split steps (so both branches were exercised).
        let (_, substeps) = sweep_with_exact_rates(&aggressive, &Matrix4::zeros(), 1.0, 0.01);
        assert!(substeps > 100, "{substeps}");
    }

    #[test]
    fn a_settled_rate_bound_is_never_below_the_exact_one() {
        // Along sweeps of a mild and an aggressive problem, and for limits from well below to well
        // above the exact bound: whenever a cheap bound settles, the exact bound passes too.
        let paper = cart_pole_problem(&CartPole::PAPER, [1.0; 4], 1.0);
        let aggressive = cart_pole_problem(&CartPole::PAPER, [1e6, 1.0, 1e6, 1.0], 1e-4);
        let (mut settled, mut unsettled) = (0, 0);
        for (problem, horizon, h) in [(paper, 3.0, 0.01), (aggressive, 0.2, 0.002)] {
            let table =
                riccati_backward_rk2(&problem, &Matrix4::zeros(), horizon, h).expect("sweep");
            assert!(is_second_order(&problem));
            for p in &table {
                let exact = flow_rate_bound(&problem, p);
                assert!(exact > 0.0 && exact.is_finite());
                for factor in [0.5, 0.99, 1.0001, 1.01, 1.1, 1.5, 2.0, 4.0, 100.0] {
                    let limit = exact * factor;
                    let rate = rate_bound_settling::<true>(&problem, p, limit);
                    // The structured closed loop decides exactly as the general one.
                    let general = rate_bound_settling::<false>(&problem, p, limit);
                    assert_eq!(
                        (rate.value.to_bits(), rate.exact),
                        (general.value.to_bits(), general.exact)
                    );
                    if rate.exact {
                        assert_eq!(rate.value.to_bits(), exact.to_bits());
                        unsettled += 1;
                    } else {
                        assert!(exact <= limit && rate.value == limit, "{exact} vs {limit}");
                        settled += 1;
                    }
                }
            }
        }
        assert!(settled > 500 && unsettled > 500, "{settled} / {unsettled}");
        // A problem without the kinematic rows takes the general product.
        let mut general = paper;
        general.a[(0, 0)] = -0.5;
        assert!(!is_second_order(&general));
    }

    /// The cheap bounds' margin where they are tight: a closed loop with one nonzero entry, on
    /// the diagonal, has `||M^k||_F = ||M||_F^k`, so both cheap bounds equal the exact one but for
    /// the margin. A limit just below the exact bound (within the margin) is not settled.
    #[test]
    fn a_tight_cheap_bound_is_not_settled_below_the_exact_one() {
        let mut problem = cart_pole_problem(&CartPole::PAPER, [1.0; 4], 1.0);
        problem.a = Matrix4::zeros();
        problem.a[(0, 0)] = -3.0;
        let p = Matrix4::zeros(); // K = 0: the closed loop is A
        let exact = flow_rate_bound(&problem, &p);
        assert_eq!(exact, 6.0);
        for factor in [1.0 - 5e-4, 1.0 - 1e-6] {
            let rate = rate_bound_settling::<false>(&problem, &p, exact * factor);
            assert!(rate.exact && rate.value == exact, "{factor}: {rate:?}");
        }
        // Far enough above, the first cheap bound settles.
        let rate = rate_bound_settling::<false>(&problem, &p, exact * 1.01);
        assert!(!rate.exact && rate.value == exact * 1.01, "{rate:?}");
        // A limit that is not positive (or NaN) always gives the exact value.
        for limit in [0.0, -1.0, f64::NAN] {
            let rate = rate_bound_settling::<false>(&problem, &p, limit);
            assert!(rate.exact && rate.value == exact, "{limit}: {rate:?}");
        }
        // No dynamics (A = 0, K = 0): the rate is 0, exactly, whatever the limit.
        problem.a = Matrix4::zeros();
        assert_eq!(flow_rate_bound(&problem, &p), 0.0);
        for limit in [0.0, 1.0, f64::NAN] {
            let rate = rate_bound_settling::<false>(&problem, &p, limit);
            assert!(
                rate.value == 0.0 || rate.value == limit,
                "{limit}: {rate:?}"
            );
            let positive = limit > 0.0;
            assert_eq!(rate.exact, !positive, "{limit}: {rate:?}");
        }
    }

    /// The cart-pole's structure (`B_0 = B_2 = 0`, the kinematic rows of A) with `r != 1` and
    /// unequal weights.
    fn kinematic_problem() -> LqrProblem {
        cart_pole_problem(&CartPole::PAPER, [1.0, 2.0, 3.0, 0.5], 0.37)
    }

    /// A problem with every entry of A and B nonzero and `r != 1`, so that no term of the
    /// closed loop is zero or unscaled.
    fn general_problem() -> LqrProblem {
        let mut problem = kinematic_problem();
        problem.a += Matrix4::from_fn(|i, j| 0.1 * (1 + i + 2 * j) as f64);
        problem.b = Vector4::new(0.3, -1.1, 0.7, 2.2);
        problem
    }

    /// The closed loop the rate bounds are taken of is `A - B B' P / r`, as nalgebra forms it
    /// (`LqrProblem::closed_loop`), for a general problem and for the cart-pole's structure.
    #[test]
    fn the_rate_bound_is_of_the_closed_loop() {
        let general = general_problem();
        let kinematic = kinematic_problem();
        assert!(!is_second_order(&general) && is_second_order(&kinematic));
        let p = dense_symmetric();
        for (problem, columns) in [
            (general, closed_loop_columns::<false>(&general, &p)),
            (kinematic, closed_loop_columns::<true>(&kinematic, &p)),
            (kinematic, closed_loop_columns::<false>(&kinematic, &p)),
        ] {
            assert_columns_agree(&columns, &problem.closed_loop(&p));
        }
    }

    /// A symmetric P with no zero entry.
    fn dense_symmetric() -> Matrix4<f64> {
        Matrix4::from_fn(|i, j| 1.0 / (1 + i + j) as f64) * 3.0
    }

    /// A column array (`m[j][i]` is entry (i, j)) against nalgebra's matrix, to rounding.
    fn assert_columns_agree(columns: &[[f64; 4]; 4], expected: &Matrix4<f64>) {
        for (i, j) in (0..4).flat_map(|i| (0..4).map(move |j| (i, j))) {
            let error = (columns[j][i] - expected[(i, j)]).abs();
            assert!(error <= 1e-14 * expected.norm(), "({i}, {j}): {error:e}");
        }
    }

    /// The sweep's operator is `LqrProblem::riccati_operator` (nalgebra's products) for a
    /// symmetric P, on a problem with every entry of A and B nonzero and on the cart-pole's
    /// structure.
    #[test]
    fn the_sweep_operator_is_the_riccati_operator() {
        let general = general_problem();
        let kinematic = kinematic_problem();
        let p = dense_symmetric();
        let operator = symmetric_riccati_operator::<false>(&general, &p.data.0);
        assert_columns_agree(&operator, &general.riccati_operator(&p));
        let operator = symmetric_riccati_operator::<true>(&kinematic, &p.data.0);
        assert_columns_agree(&operator, &kinematic.riccati_operator(&p));
    }

    /// The exact bound against the closed loop's eigenvalues (nalgebra): at least `2 rho`
    /// (Gelfand's sequence decreases to the spectral radius), at most `2 ||A_cl||_F`, and at most
    /// twice `2 rho` at the stabilising solutions (measured: 1.12 to 1.61 times; `2 ||A_cl||_F`
    /// is up to 800 times the bound on the aggressive weights).
    #[test]
    fn the_exact_rate_bound_is_twice_the_spectral_radius_or_a_little_more() {
        let paper = |q_diag, r| cart_pole_problem(&CartPole::PAPER, q_diag, r);
        for problem in [
            paper([1.0; 4], 1.0),
            paper([0.0, 1.0, 1.0, 1.0], 0.5),
            paper([1e6, 1.0, 1e6, 1.0], 1e-4),
            general_problem(),
        ] {
            let p = solve_care(&problem).expect("solvable");
            let closed_loop = problem.closed_loop(&p);
            let radius = spectral_radius(&closed_loop);
            let bound = flow_rate_bound(&problem, &p);
            assert!(
                2.0 * radius <= bound
                    && bound <= 2.0 * 2.0 * radius
                    && bound <= 2.0 * closed_loop.norm(),
                "2 rho = {}, bound {bound}, 2 ||A_cl|| = {}",
                2.0 * radius,
                2.0 * closed_loop.norm()
            );
        }
    }

    /// The Hamiltonian bound is `2 ||H^16||_F^(1/16)` of `H = [[A, -B B'/r], [-Q, -A']]`, with H
    /// built here entry by entry from A, B, Q and r; and 0 for a problem with no dynamics and no
    /// weights.
    #[test]
    fn the_hamiltonian_bound_is_of_the_hamiltonian() {
        for problem in [
            general_problem(),
            cart_pole_problem(&CartPole::PAPER, [1e6, 1.0, 1e6, 1.0], 1e-4),
        ] {
            let (a, b, q, r) = (problem.a, problem.b, problem.q, problem.r);
            let h = SMatrix::<f64, 8, 8>::from_fn(|i, j| match (i < 4, j < 4) {
                (true, true) => a[(i, j)],
                (true, false) => -b[i] * b[j - 4] / r,
                (false, true) => -q[(i - 4, j)],
                (false, false) => -a[(j - 4, i - 4)],
            });
            let scale = h.norm();
            let mut power = h / scale;
            for _ in 0..4 {
                power = power * power;
            }
            let expected = 2.0 * scale * power.norm().powf(1.0 / 16.0);
            let bound = hamiltonian_rate_bound(&problem);
            assert!(
                (bound - expected).abs() <= 1e-12 * expected,
                "{bound} vs {expected}"
            );
        }
        let nothing = LqrProblem {
            a: Matrix4::zeros(),
            b: Vector4::zeros(),
            q: Matrix4::zeros(),
            r: 1.0,
        };
        assert_eq!(hamiltonian_rate_bound(&nothing), 0.0);
    }

    #[test]
    fn the_hamiltonian_bounds_the_rate_at_the_stabilising_solution() {
        for (q_diag, r) in [
            ([1.0; 4], 1.0),
            ([0.0, 1.0, 1.0, 1.0], 1.0),
            ([1.0; 4], 0.5),
            ([1e6, 1.0, 1e6, 1.0], 1e-4),
        ] {
            let problem = cart_pole_problem(&CartPole::PAPER, q_diag, r);
            let p = solve_care(&problem).expect("solvable");
            let radius = spectral_radius(&problem.closed_loop(&p));
            let bound = hamiltonian_rate_bound(&problem);
            // An upper bound of 2 rho, and not a loose one (Gelfand's 16th power).
            assert!(
                2.0 * radius <= bound && bound <= 2.5 * radius,
                "{q_diag:?}, r = {r}: 2 rho = {}, bound {bound}",
                2.0 * radius
            );
        }
    }
}
