//! The algebraic Riccati equation of the infinite-horizon LQR: Kleinman–Newton from Bass's
//! stabilising gain, with the result verified (residual and closed-loop stability).

use crate::physics::lyapunov::solve_lyapunov;
use crate::physics::math;
use crate::physics::riccati::{
    care_residual, is_finite, symmetrised, LqrProblem, RiccatiError, CARE_RESIDUAL_LIMIT,
};
use nalgebra::{Complex, Matrix4, RowVector4, Schur, SymmetricEigen};

/// Newton converges only linearly (rate 1/2) when a closed-loop eigenvalue sits on the
/// imaginary axis (an undetectable mode, docs/model.md example 3), so allow many steps.
pub const MAX_NEWTON_ITERATIONS: usize = 200;
/// A residual this small, reached by a quadratic step (a hundredfold decrease), is at the
/// rounding level of the operator's evaluation: Newton stops there, since further steps only
/// shuffle rounding errors (about four Lyapunov solves). The linearly converging critical cases
/// (an undetectable mode) go on: their residual is the square of the error left in that mode.
const CARE_ROUNDING_FLOOR: f64 = 64.0 * f64::EPSILON;
/// A closed-loop eigenvalue may have real part up to this times `max(1, ||A - B K||_F)`:
/// undetectable modes on the imaginary axis stay there, up to rounding.
pub const CLOSED_LOOP_TOLERANCE: f64 = 1e-6;

/// Eigenvalues sorted by real part, then imaginary part; `None` for non-finite input.
pub fn eigenvalues(m: &Matrix4<f64>) -> Option<[Complex<f64>; 4]> {
    if !is_finite(m) {
        return None;
    }
    // Work on entries of magnitude <= 1, so that nothing inside can overflow.
    let scale = m.amax();
    if scale == 0.0 {
        return Some([Complex::new(0.0, 0.0); 4]);
    }
    let values = Schur::try_new(m / scale, f64::EPSILON, 10_000)?
        .complex_eigenvalues()
        .map(|z| z * scale);
    let mut sorted = [values[0], values[1], values[2], values[3]];
    sorted.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
    Some(sorted)
}

/// Largest real part of the eigenvalues (the spectral abscissa); `None` for non-finite input.
pub fn spectral_abscissa(m: &Matrix4<f64>) -> Option<f64> {
    eigenvalues(m).map(|values| values[3].re)
}

/// A converged, verified solution of the algebraic Riccati equation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CareSolution {
    /// The stabilising (maximal) solution, exactly symmetric.
    pub p: Matrix4<f64>,
    /// Newton steps (Lyapunov solves) that produced `p`.
    pub iterations: usize,
    /// Newton steps taken in all: `iterations` and those after it that did not improve on `p`.
    pub steps: usize,
    /// `care_residual(problem, p)`.
    pub residual: f64,
    /// Largest real part of the eigenvalues of `A - B R^-1 B' P`.
    pub max_closed_loop_real_part: f64,
}

/// The stabilising (maximal) solution of `A'P + PA - P B R^-1 B' P + Q = 0`, verified.
pub fn solve_care(problem: &LqrProblem) -> Result<Matrix4<f64>, RiccatiError> {
    solve_care_verified(problem).map(|solution| solution.p)
}

/// [`solve_care`] with its diagnostics.
///
/// Kleinman–Newton: from a stabilising gain `K_0` (Bass's method), `P_1` solves
/// `(A - B K_0)' P + P (A - B K_0) = -(Q + K_0' r K_0)`; then each step solves
/// `A_k' X + X A_k = -Ric(P_k)` with `A_k = A - G P_k` and sets `P_{k+1} = P_k + X` (the same
/// iteration in correction form, more accurate near convergence). Iterates stay stabilising
/// and decrease monotonically to the maximal solution, also when `Q` is singular; the loop stops
/// when the residual reaches the rounding level or no longer improves, and the best iterate is
/// verified.
pub fn solve_care_verified(problem: &LqrProblem) -> Result<CareSolution, RiccatiError> {
    solve_care_within(problem, MAX_NEWTON_ITERATIONS)
}

/// [`solve_care_verified`] with at most `max_iterations` Newton steps (Lyapunov solves).
fn solve_care_within(
    problem: &LqrProblem,
    max_iterations: usize,
) -> Result<CareSolution, RiccatiError> {
    problem.check()?;
    let k0 = bass_stabilising_gain(problem)?;
    let a0 = problem.a - problem.b * k0;
    let weight0 = problem.q + k0.transpose() * k0 * problem.r;
    let mut p = solve_lyapunov(&a0, &-weight0)
        .map(|p| symmetrised(&p))
        .ok_or(RiccatiError::NonFinite {
            stage: "the first Newton step",
        })?;
    let mut iterations = 1;
    let mut best = (p, care_residual(problem, &p), iterations);
    let mut steps_without_progress = 0;
    // Far from the solution the normalised residual need not decrease (P shrinks from a large
    // first iterate), so stagnation only ends the loop once the residual is acceptable.
    while iterations < max_iterations
        && best.1 > 0.0
        && !(best.1 <= CARE_RESIDUAL_LIMIT && steps_without_progress >= 3)
    {
        let closed_loop = problem.closed_loop(&p);
        let Some(correction) = solve_lyapunov(&closed_loop, &-problem.riccati_operator(&p)) else {
            break;
        };
        p = symmetrised(&(p + correction));
        iterations += 1;
        let residual = care_residual(problem, &p);
        // Progress: the residual falls by a quarter at least (the critical cases shrink it by
        // 1/4 or 1/2 per step, the quadratic phase far faster).
        if residual < 0.75 * best.1 {
            steps_without_progress = 0;
        } else {
            steps_without_progress += 1;
        }
        let quadratic = residual <= 0.01 * best.1;
        if residual < best.1 {
            best = (p, residual, iterations);
        }
        if quadratic && residual <= CARE_ROUNDING_FLOOR {
            break;
        }
    }
    let steps = iterations;
    let (p, residual, iterations) = best;
    if residual.is_nan() || residual > CARE_RESIDUAL_LIMIT {
        return Err(RiccatiError::NoConvergence {
            iterations,
            residual,
        });
    }
    let max_real_part = closed_loop_stability(problem, &p)?;
    Ok(CareSolution {
        p,
        iterations,
        steps,
        residual,
        max_closed_loop_real_part: max_real_part,
    })
}

/// The largest real part of the eigenvalues of `A - G P`, if it is at most
/// [`CLOSED_LOOP_TOLERANCE`] times `max(1, ||A - G P||_F)`: a converged `P` may still be a
/// solution of the equation that does not stabilise (on a numerically ill-conditioned problem).
fn closed_loop_stability(problem: &LqrProblem, p: &Matrix4<f64>) -> Result<f64, RiccatiError> {
    let closed_loop = problem.closed_loop(p);
    let max_real_part = spectral_abscissa(&closed_loop).ok_or(RiccatiError::NonFinite {
        stage: "the closed-loop eigenvalues",
    })?;
    if max_real_part > CLOSED_LOOP_TOLERANCE * closed_loop.norm().max(1.0) {
        return Err(RiccatiError::UnstableClosedLoop { max_real_part });
    }
    Ok(max_real_part)
}

/// Bass's method: with `β > ρ(A)`, `A + βI` is anti-stable and `(A + βI) Z + Z (A + βI)' = 2 B B'`
/// has `Z >= 0`; then `A - B B' Z^+` has every controllable eigenvalue left of `-β`. The
/// pseudo-inverse leaves uncontrollable modes where they are (no feedback moves them), so the
/// gain stabilises exactly when `(A, B)` is stabilisable, which is then checked.
fn bass_stabilising_gain(problem: &LqrProblem) -> Result<RowVector4<f64>, RiccatiError> {
    let (a, b) = (&problem.a, &problem.b);
    let scale = a.norm().max(1.0);
    // β just above the spectral radius keeps K_0, hence the first Newton iterate, moderate.
    let radius = eigenvalues(a)
        .map(|values| {
            values
                .iter()
                .map(|z| math::hypot(z.re, z.im))
                .fold(0.0, f64::max)
        })
        .ok_or(RiccatiError::NonFinite {
            stage: "the eigenvalues of A",
        })?;
    let beta = if radius > 0.0 { 1.5 * radius } else { 1.0 } + 0.01 * a.norm();
    let shifted = a + Matrix4::identity() * beta;
    let z = solve_lyapunov(&shifted.transpose(), &(b * b.transpose() * 2.0)).ok_or(
        RiccatiError::NonFinite {
            stage: "the initial stabilising gain",
        },
    )?;
    let mut z_pinv = Matrix4::zeros();
    let z_scale = z.amax(); // decompose Z / z_scale (entries <= 1: no overflow inside)
    if z_scale > 0.0 {
        let eigen = SymmetricEigen::try_new(symmetrised(&z) / z_scale, f64::EPSILON, 10_000)
            .ok_or(RiccatiError::NonFinite {
                stage: "the initial stabilising gain",
            })?;
        let cutoff = 1e-12 * eigen.eigenvalues.amax();
        for (value, vector) in eigen
            .eigenvalues
            .iter()
            .zip(eigen.eigenvectors.column_iter())
        {
            if *value > cutoff {
                z_pinv += vector * vector.transpose() / (*value * z_scale);
            }
        }
    }
    let gain = b.transpose() * z_pinv;
    let max_real_part = spectral_abscissa(&(a - b * gain)).ok_or(RiccatiError::NonFinite {
        stage: "the initial stabilising gain",
    })?;
    // Marginal modes (rounding can move a double zero by ~1e-8) count as not stabilisable.
    if max_real_part.is_nan() || max_real_part >= -CLOSED_LOOP_TOLERANCE * scale {
        return Err(RiccatiError::NotStabilisable { max_real_part });
    }
    Ok(gain)
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::physics::cartpole::CartPole;
    use crate::physics::lqr::gain_from_riccati;
    use crate::physics::riccati::tests::cart_pole_problem;
    use nalgebra::Vector4;

    /// The largest eigenvalue modulus of `m` (finite), the tests' reference for rate bounds.
    pub(in crate::physics) fn spectral_radius(m: &Matrix4<f64>) -> f64 {
        eigenvalues(m)
            .expect("finite")
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max)
    }

    fn assert_gain(actual: [f64; 4], expected: [f64; 4], rel: f64) {
        for k in 0..4 {
            let tol = rel * expected[k].abs().max(1.0);
            assert!(
                (actual[k] - expected[k]).abs() <= tol,
                "K[{k}] = {} vs {} (all: {actual:?})",
                actual[k],
                expected[k]
            );
        }
    }

    fn closed_loop(problem: &LqrProblem, p: &Matrix4<f64>) -> Matrix4<f64> {
        problem.closed_loop(p)
    }

    #[test]
    fn example_3_undetectable_cart_position() {
        let problem = cart_pole_problem(&CartPole::PAPER, [0.0, 1.0, 1.0, 1.0], 1.0);
        let solution = solve_care_verified(&problem).expect("example 3 has a solution");
        let p = solution.p;
        assert!(solution.residual < 1e-9 && care_residual(&problem, &p) == solution.residual);
        assert_eq!(p, p.transpose());
        let k = gain_from_riccati(&problem, &p);
        assert_gain(k, [0.0, -1.0, -17.86601, -3.403505], 1e-6);
        let eig = eigenvalues(&closed_loop(&problem, &p)).expect("finite");
        let expected = [-8.436491, -3.796727, -1.419077, 0.0];
        for (z, e) in eig.iter().zip(expected) {
            assert!(
                z.im.abs() < 1e-6 && (z.re - e).abs() < 1e-6 * e.abs().max(1.0),
                "{eig:?}"
            );
        }
        assert!(solution.max_closed_loop_real_part <= 1e-6);
        assert!(solution.iterations > 5 && solution.iterations < MAX_NEWTON_ITERATIONS);
    }

    /// The Newton loop takes exactly the steps it is allowed: on example 4 every step from the
    /// third on lowers the residual (measured: 8.15 at step 3, 0.70 at step 8), so the best
    /// iterate is the last and a run capped at `n` steps reports iterate `n`, not converged.
    #[test]
    fn newton_takes_at_most_the_steps_it_is_allowed() {
        let problem = cart_pole_problem(&CartPole::PAPER, [1.0; 4], 1.0);
        let mut last = f64::INFINITY;
        for n in 3..=8 {
            match solve_care_within(&problem, n) {
                Err(RiccatiError::NoConvergence {
                    iterations,
                    residual,
                }) => {
                    assert_eq!(iterations, n);
                    assert!(
                        residual < last && residual > CARE_RESIDUAL_LIMIT,
                        "{residual}"
                    );
                    last = residual;
                }
                other => panic!("{n} steps: {other:?}"),
            }
        }
    }

    /// How Newton stops, measured on the paper's plant: example 4 converges quadratically and
    /// stops at the step that reaches the rounding level (step 14: 3.6e-8 -> 4.0e-15), which is
    /// its best; example 3's undetectable mode makes it converge linearly (the residual falls by
    /// about 1/4 a step down to 3.4e-16 at step 35), never by a quadratic step to the rounding
    /// level, so it stops after three steps without a quarter's progress (36 to 38 repeat that
    /// residual), keeping the first of the equal iterates.
    #[test]
    fn newton_stops_at_the_rounding_level_or_three_steps_after_its_last_progress() {
        let quadratic = cart_pole_problem(&CartPole::PAPER, [1.0; 4], 1.0);
        let solution = solve_care_verified(&quadratic).expect("example 4 has a solution");
        assert!(solution.residual <= CARE_ROUNDING_FLOOR, "{solution:?}");
        assert_eq!(solution.steps, solution.iterations, "{solution:?}");
        assert!(
            solve_care_within(&quadratic, solution.steps - 1).is_err(),
            "one step fewer must not have converged"
        );
        let linear = cart_pole_problem(&CartPole::PAPER, [0.0, 1.0, 1.0, 1.0], 1.0);
        let solution = solve_care_verified(&linear).expect("example 3 has a solution");
        assert!(solution.residual <= CARE_RESIDUAL_LIMIT, "{solution:?}");
        assert_eq!(solution.steps, solution.iterations + 3, "{solution:?}");
        let fewer = solve_care_within(&linear, solution.iterations).expect("converged");
        assert_eq!((fewer.p, fewer.steps), (solution.p, solution.iterations));
    }

    /// The closed-loop check is relative to the closed loop's size: without input the closed
    /// loop is A = s diag(e, -1, -2, -3) (norm 3.74 s at s = 100, so the tolerance is 3.74e-4),
    /// whatever P; a mode at +1e-4 passes as marginal, one at +1e-3 is refused, and so is the
    /// equation's unstabilising solution P = 0 of Q = 0 on the cart-pole (+5.64).
    #[test]
    fn the_closed_loop_is_judged_stable_relative_to_its_size() {
        let s = 100.0;
        for (e, stable) in [(1e-6, true), (1e-5, false)] {
            let problem = LqrProblem {
                a: Matrix4::from_diagonal(&Vector4::new(e, -1.0, -2.0, -3.0)) * s,
                b: Vector4::zeros(),
                q: Matrix4::identity(),
                r: 1.0,
            };
            let result = closed_loop_stability(&problem, &Matrix4::identity());
            if stable {
                assert_eq!(result, Ok(e * s));
            } else {
                assert_eq!(
                    result,
                    Err(RiccatiError::UnstableClosedLoop {
                        max_real_part: e * s
                    })
                );
            }
        }
        let problem = cart_pole_problem(&CartPole::PAPER, [0.0; 4], 1.0);
        assert_eq!(care_residual(&problem, &Matrix4::zeros()), 0.0);
        match closed_loop_stability(&problem, &Matrix4::zeros()) {
            Err(RiccatiError::UnstableClosedLoop { max_real_part }) => {
                assert!((max_real_part - 5.640761).abs() < 1e-5, "{max_real_part}")
            }
            other => panic!("P = 0 does not stabilise: {other:?}"),
        }
    }

    /// Bass's gain for a controllable pair puts every closed-loop eigenvalue on `Re = -β`: with
    /// `M = A + βI`, `MZ + ZM' = 2BB'` gives `A - BB'Z^-1 = X/2 - βI` with
    /// `X = (MZ - ZM')Z^-1`, similar to the skew-symmetric `Z^-1/2 (MZ - ZM') Z^-1/2`, whose
    /// eigenvalues are imaginary. `β = 1.5 ρ(A) + 0.01 ||A||_F` (8.78 for the paper's plant).
    #[test]
    fn bass_gain_places_the_closed_loop_on_minus_beta() {
        for plant in [
            CartPole::PAPER,
            CartPole {
                pivot_friction: 0.3,
                cart_mass: 2.5,
                ..CartPole::PAPER
            },
        ] {
            let problem = cart_pole_problem(&plant, [1.0; 4], 1.0);
            let radius = spectral_radius(&problem.a);
            let beta = 1.5 * radius + 0.01 * problem.a.norm();
            let k = bass_stabilising_gain(&problem).expect("controllable");
            for z in eigenvalues(&(problem.a - problem.b * k)).expect("finite") {
                // Measured: 2e-12 (paper) and 2.2e-9 (the heavier cart with friction) relative.
                assert!((z.re + beta).abs() < 1e-8 * beta, "{z} vs -{beta}");
            }
        }
    }

    /// A mode out of the input's reach that decays slower than rounding can resolve (real part
    /// above `-1e-6 ||A||_F`, here -5e-6 against a threshold of -1.06e-5) counts as marginal: not
    /// stabilisable. A faster one (-1e-4) is stabilisable, and the problem is solved.
    #[test]
    fn an_uncontrollable_mode_within_rounding_of_the_axis_is_not_stabilisable() {
        for (rate, stabilisable) in [(-5e-6, false), (-1e-4, true)] {
            let problem = LqrProblem {
                a: Matrix4::from_diagonal(&Vector4::new(10.0, rate, -2.0, -3.0)),
                b: Vector4::new(1.0, 0.0, 1.0, 1.0),
                q: Matrix4::identity(),
                r: 1.0,
            };
            match solve_care(&problem) {
                Err(RiccatiError::NotStabilisable { max_real_part }) if !stabilisable => {
                    assert!((max_real_part - rate).abs() < 1e-12, "{max_real_part}")
                }
                Ok(p) if stabilisable => assert!(care_residual(&problem, &p) < 1e-9),
                other => panic!("rate {rate}: {other:?}"),
            }
        }
    }

    /// A = 0 with one input: three modes stay at 0 whatever the gain (not stabilisable, reported
    /// with real part 0), found by Bass's shift of 1 (the spectral radius and the norm are 0).
    #[test]
    fn a_zero_plant_is_not_stabilisable() {
        let problem = LqrProblem {
            a: Matrix4::zeros(),
            b: Vector4::x(),
            q: Matrix4::identity(),
            r: 1.0,
        };
        assert_eq!(
            solve_care(&problem),
            Err(RiccatiError::NotStabilisable { max_real_part: 0.0 })
        );
    }

    #[test]
    fn example_4_full_weight() {
        let problem = cart_pole_problem(&CartPole::PAPER, [1.0; 4], 1.0);
        let solution = solve_care_verified(&problem).expect("example 4 has a solution");
        assert!(solution.residual < 1e-9);
        assert_eq!(solution.p, solution.p.transpose());
        let k = gain_from_riccati(&problem, &solution.p);
        assert_gain(k, [-1.0, -1.933262, -20.68751, -3.949231], 1e-6);
        // Strictly stable here, and P is positive definite (Q > 0).
        assert!(solution.max_closed_loop_real_part < -0.1);
        let eigen_p = SymmetricEigen::new(solution.p).eigenvalues;
        assert!(eigen_p.min() > 0.0);
    }

    #[test]
    fn zero_weight_gives_the_minimum_energy_stabilising_solution() {
        // Q = 0: P = 0 solves the equation but leaves +5.64 unstable; the stabilising solution
        // mirrors it to -5.64 and leaves the double zero (undetectable) in place.
        let problem = cart_pole_problem(&CartPole::PAPER, [0.0; 4], 1.0);
        let solution = solve_care_verified(&problem).expect("Q = 0 is solvable");
        assert!(solution.residual < 1e-9 && solution.p.norm() > 1.0);
        let eig = eigenvalues(&closed_loop(&problem, &solution.p)).expect("finite");
        assert!(
            (eig[0].re + 5.640761).abs() < 1e-5 && (eig[1].re + 5.640761).abs() < 1e-5,
            "{eig:?}"
        );
        assert!(eig[2].norm() < 1e-4 && eig[3].norm() < 1e-4, "{eig:?}");
    }

    #[test]
    fn uncontrollable_plant_is_rejected() {
        let plant = CartPole {
            gravity: 0.0,
            ..CartPole::PAPER
        };
        let problem = cart_pole_problem(&plant, [1.0; 4], 1.0);
        match solve_care(&problem) {
            Err(RiccatiError::NotStabilisable { max_real_part }) => {
                assert!(max_real_part.abs() < 1e-6, "{max_real_part}")
            }
            other => panic!("expected NotStabilisable, got {other:?}"),
        }
        // With g = 0 both x and theta are free integrators (eigenvalue 0 twice, one input):
        // friction cannot help. A little gravity makes it controllable again.
        let plant = CartPole {
            gravity: 0.0,
            pivot_friction: 0.1,
            cart_friction: 0.1,
            ..CartPole::PAPER
        };
        let result = solve_care(&cart_pole_problem(&plant, [1.0; 4], 1.0));
        assert!(
            matches!(result, Err(RiccatiError::NotStabilisable { .. })),
            "{result:?}"
        );
        let plant = CartPole {
            gravity: 0.01,
            ..CartPole::PAPER
        };
        assert!(solve_care(&cart_pole_problem(&plant, [1.0; 4], 1.0)).is_ok());
    }

    #[test]
    fn uncontrollable_but_stabilisable_and_input_free_problems() {
        // Diagonal A, B = e1, Q = I: P is diagonal, 1 + sqrt 2 for the unstable controllable
        // mode (2p - p^2 + 1 = 0) and 1 / (2 |a_ii|) for the stable uncontrollable ones.
        let a = Matrix4::from_diagonal(&Vector4::new(1.0, -1.0, -2.0, -3.0));
        let problem = LqrProblem {
            a,
            b: Vector4::x(),
            q: Matrix4::identity(),
            r: 1.0,
        };
        let p = solve_care(&problem).expect("stabilisable");
        let expected =
            Matrix4::from_diagonal(&Vector4::new(1.0 + 2f64.sqrt(), 0.5, 0.25, 1.0 / 6.0));
        assert!((p - expected).norm() < 1e-12, "{p}");
        // The unstable mode out of reach of the input: refused, with its growth rate.
        let problem = LqrProblem {
            b: Vector4::y(),
            ..problem
        };
        match solve_care(&problem) {
            Err(RiccatiError::NotStabilisable { max_real_part }) => {
                assert!((max_real_part - 1.0).abs() < 1e-9, "{max_real_part}")
            }
            other => panic!("expected NotStabilisable, got {other:?}"),
        }
        // No input at all: a stable A still has its (Lyapunov) solution, A = -I gives P = I / 2.
        let problem = LqrProblem {
            a: -Matrix4::identity(),
            b: Vector4::zeros(),
            ..problem
        };
        let p = solve_care(&problem).expect("stable without input");
        assert!((p - Matrix4::identity() * 0.5).norm() < 1e-14, "{p}");
    }
}
