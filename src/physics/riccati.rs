//! Riccati equations of the LQR: the algebraic one (Kleinman–Newton, verified) for the
//! infinite horizon, and the backward explicit-midpoint sweep of the differential one (paper
//! eq. 26, sub-stepped against docs/model.md's "hazard") for a finite horizon.
//!
//! This file holds what the solvers share: the problem, its residual and the error type. The
//! algorithms live one to a file (`lyapunov.rs`, `care.rs`, `riccati_sweep.rs`) and are re-exported
//! here, so `physics::riccati::*` stays the one public path.

pub use crate::physics::care::{
    eigenvalues, solve_care, solve_care_verified, spectral_abscissa, CareSolution,
    CLOSED_LOOP_TOLERANCE, MAX_NEWTON_ITERATIONS,
};
pub use crate::physics::lyapunov::solve_lyapunov;
pub use crate::physics::riccati_sweep::{
    flow_rate_bound, hamiltonian_rate_bound, riccati_backward_rk2, riccati_backward_rk2_visit,
    riccati_grid_intervals, SweepCount, MAX_RICCATI_POINTS, MAX_RICCATI_SUBSTEPS,
    MAX_STEP_TIMES_RATE,
};
use nalgebra::{Matrix4, Vector4};
use std::fmt;

/// `min 1/2 ∫ x'Qx + r u^2 dt` subject to `x' = A x + B u` (single input).
#[derive(Clone, Copy, Debug)]
pub struct LqrProblem {
    pub a: Matrix4<f64>,
    pub b: Vector4<f64>,
    pub q: Matrix4<f64>,
    pub r: f64,
}

/// The algebraic solution must have `care_residual` below this.
pub const CARE_RESIDUAL_LIMIT: f64 = 1e-9;

/// Why no (trustworthy) Riccati solution was produced.
#[derive(Clone, Debug, PartialEq)]
pub enum RiccatiError {
    /// A, B, Q, r, the terminal P, the horizon or the step is unusable.
    InvalidInput { reason: &'static str },
    /// Some mode cannot be stabilised by the input; `max_real_part` is the largest real part
    /// left after the best stabilising attempt.
    NotStabilisable { max_real_part: f64 },
    /// Newton's method stopped with `residual` above [`CARE_RESIDUAL_LIMIT`].
    NoConvergence { iterations: usize, residual: f64 },
    /// The solution failed the closed-loop stability check.
    UnstableClosedLoop { max_real_part: f64 },
    /// A NaN or infinity appeared during `stage`.
    NonFinite { stage: &'static str },
    /// The sweep would produce more than `limit` points.
    TableTooLarge { points: u64, limit: usize },
    /// The sweep would need more than `limit` sub-steps to stay accurate.
    TooStiff { substeps: u64, limit: u64 },
    /// The table of `points` matrices could not be allocated.
    OutOfMemory { points: usize },
}

impl fmt::Display for RiccatiError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RiccatiError::InvalidInput { reason } => write!(f, "invalid LQR problem: {reason}"),
            RiccatiError::NotStabilisable { max_real_part } => write!(
                f,
                "the plant cannot be stabilised through its input: a mode with real part \
                 {max_real_part:.3e} is not controllable (on the cart-pole this happens with \
                 g = 0, friction or not, or with parameters so far apart in magnitude that \
                 controllability is lost to rounding); change the plant parameters"
            ),
            RiccatiError::NoConvergence {
                iterations,
                residual,
            } => write!(
                f,
                "the algebraic Riccati equation did not converge: residual {residual:.3e} after \
                 {iterations} Newton iterations (required below {CARE_RESIDUAL_LIMIT:e}); use \
                 less extreme weights (q's and r closer in magnitude)"
            ),
            RiccatiError::UnstableClosedLoop { max_real_part } => write!(
                f,
                "the Riccati solution does not stabilise the linearised plant (closed-loop \
                 eigenvalue with real part {max_real_part:.3e}); the problem is numerically \
                 ill-conditioned: use less extreme weights"
            ),
            RiccatiError::NonFinite { stage } => write!(
                f,
                "a non-finite value appeared in {stage}; use less extreme parameters or weights \
                 (or, with a finite horizon, a smaller h_riccati)"
            ),
            RiccatiError::TableTooLarge { points, limit } => write!(
                f,
                "the finite-horizon gain table would need {points} points, more than the limit \
                 of {limit}: increase h_riccati or shorten the horizon"
            ),
            RiccatiError::TooStiff { substeps, limit } => write!(
                f,
                "the Riccati flow is too fast for an accurate backward sweep: {substeps} RK2 \
                 sub-steps would exceed the limit of {limit}; use a larger r or smaller q's, a \
                 shorter horizon, or horizon = 0 (constant gain)"
            ),
            RiccatiError::OutOfMemory { points } => write!(
                f,
                "could not allocate the table of {points} Riccati points: increase h_riccati or \
                 shorten the horizon"
            ),
        }
    }
}

impl std::error::Error for RiccatiError {}

impl LqrProblem {
    /// Every entry finite, `r > 0`, `Q` symmetric.
    pub fn check(&self) -> Result<(), RiccatiError> {
        let invalid = |reason| Err(RiccatiError::InvalidInput { reason });
        if !is_finite(&self.a) || !self.b.iter().all(|v| v.is_finite()) {
            return invalid("A and B must be finite");
        }
        if !is_finite(&self.q) {
            return invalid("Q must be finite");
        }
        if (self.q - self.q.transpose()).norm() > 1e-12 * self.q.norm() {
            return invalid("Q must be symmetric");
        }
        if !(self.r.is_finite() && self.r > 0.0) {
            return invalid("r must be finite and > 0");
        }
        Ok(())
    }

    /// `G = B r^-1 B'`, the quadratic coefficient of the Riccati equations.
    pub fn input_weight(&self) -> Matrix4<f64> {
        self.b * self.b.transpose() / self.r
    }

    /// The Riccati operator `A'P + PA - P G P + Q` (zero at an algebraic solution; `-dP/dt`).
    /// `P G P` is formed as the outer product `(P B)(P B)' / r`: no cancelling sums of large terms.
    pub fn riccati_operator(&self, p: &Matrix4<f64>) -> Matrix4<f64> {
        let pb = p * self.b;
        self.a.transpose() * p + p * self.a + self.q - pb * pb.transpose() / self.r
    }

    /// `A - G P = A - B K` with `K = r^-1 B' P` (the closed loop of the gain of `P`).
    pub fn closed_loop(&self, p: &Matrix4<f64>) -> Matrix4<f64> {
        self.a - self.b * ((self.b.transpose() * p) / self.r)
    }
}

pub(super) fn is_finite(m: &Matrix4<f64>) -> bool {
    m.iter().all(|v| v.is_finite())
}

pub(super) fn symmetrised(m: &Matrix4<f64>) -> Matrix4<f64> {
    (m + m.transpose()) * 0.5
}

/// `||A'P + PA - P B R^-1 B' P + Q||_F / max(1, ||P||_F)`.
pub fn care_residual(problem: &LqrProblem, p: &Matrix4<f64>) -> f64 {
    problem.riccati_operator(p).norm() / p.norm().max(1.0)
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::physics::cartpole::CartPole;

    /// The cart-pole's linearisation with diagonal weights (the solvers' tests share it).
    pub(in crate::physics) fn cart_pole_problem(
        plant: &CartPole,
        q_diag: [f64; 4],
        r: f64,
    ) -> LqrProblem {
        let (a, b) = plant.linearise();
        LqrProblem {
            a,
            b,
            q: Matrix4::from_diagonal(&Vector4::from(q_diag)),
            r,
        }
    }

    #[test]
    fn invalid_problems_are_errors_not_panics() {
        let good = cart_pole_problem(&CartPole::PAPER, [1.0; 4], 1.0);
        let mut bad = good;
        bad.a[(1, 2)] = f64::NAN;
        assert!(matches!(
            solve_care(&bad),
            Err(RiccatiError::InvalidInput { .. })
        ));
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let bad = LqrProblem { r, ..good };
            assert!(matches!(
                solve_care(&bad),
                Err(RiccatiError::InvalidInput { .. })
            ));
        }
        let mut bad = good;
        bad.q[(0, 1)] = 0.5;
        assert!(matches!(
            solve_care(&bad),
            Err(RiccatiError::InvalidInput { .. })
        ));
        let p0 = Matrix4::zeros();
        for (horizon, h) in [(f64::NAN, 0.1), (-1.0, 0.1), (1.0, 0.0), (1.0, f64::NAN)] {
            let result = riccati_backward_rk2(&good, &p0, horizon, h);
            assert!(
                matches!(result, Err(RiccatiError::InvalidInput { .. })),
                "{horizon} {h}"
            );
        }
        let mut p_nan = p0;
        p_nan[(2, 2)] = f64::INFINITY;
        assert!(riccati_backward_rk2(&good, &p_nan, 1.0, 0.1).is_err());
        assert!(eigenvalues(&bad.a.map(|_| f64::NAN)).is_none());
        assert!(RiccatiError::InvalidInput {
            reason: "r must be finite and > 0"
        }
        .to_string()
        .contains("r must be"));
    }

    /// Q's symmetry is judged relative to its size: a large Q whose off-diagonal pair differs
    /// in the last bits (as a Q formed by products would) is accepted, one that differs by more
    /// than rounding is not, whatever its size.
    #[test]
    fn q_symmetric_to_rounding_is_accepted_at_any_scale() {
        let good = cart_pole_problem(&CartPole::PAPER, [1.0; 4], 1.0);
        for scale in [1e-6, 1.0, 1e6] {
            let mut q = Matrix4::identity() * scale;
            q[(0, 1)] = 0.5 * scale;
            q[(1, 0)] = 0.5 * scale * (1.0 + 4.0 * f64::EPSILON);
            assert_eq!(LqrProblem { q, ..good }.check(), Ok(()), "scale {scale}");
            q[(1, 0)] = 0.5 * scale * (1.0 + 1e-9);
            assert_eq!(
                LqrProblem { q, ..good }.check(),
                Err(RiccatiError::InvalidInput {
                    reason: "Q must be symmetric"
                }),
                "scale {scale}"
            );
        }
    }
}
