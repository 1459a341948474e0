//! The infinite-horizon gain's derivative: the differential of the algebraic Riccati equation.
//!
//! Differentiating `A'P + PA - P G P + Q = 0` (`G = B r^-1 B'`) along a direction gives, with
//! the closed loop `A_cl = A - G P = A - B K`, the Lyapunov equation
//! `A_cl' dP + dP A_cl = -(dA'P + P dA - P dG P + dQ)`, one solve per direction; then
//! `dK = (dB' P + B' dP) / r - K dr / r`. The Lyapunov operator's eigenvalues are the sums
//! `λ_i + λ_j` of the closed loop's, so it is singular exactly when a closed-loop eigenvalue
//! lies on the imaginary axis (the stabilising solution has none in the right half-plane).

use crate::physics::cartpole::CartPole;
use crate::physics::lqr::{Gain, LqrDesign, LqrError};
use crate::physics::riccati::{
    solve_care, solve_lyapunov, spectral_abscissa, LqrProblem, CLOSED_LOOP_TOLERANCE,
};
use crate::physics::sensitivity::{
    gain_tangent, problem_tangent, riccati_operator_tangent, ParameterDirection, SensitivityError,
};
use nalgebra::Matrix4;

/// `dP` of the stabilising solution `p` of the algebraic Riccati equation of `problem`, along
/// the problem's tangent `dproblem` (see [`crate::physics::sensitivity::problem_tangent`]).
/// Refused when the closed loop has an eigenvalue on the imaginary axis (real part within
/// [`CLOSED_LOOP_TOLERANCE`]` * max(1, ||A_cl||_F)` of 0, the test that accepted `p` as
/// stabilising), where the derivative does not exist.
pub fn care_tangent(
    problem: &LqrProblem,
    p: &Matrix4<f64>,
    dproblem: &LqrProblem,
) -> Result<Matrix4<f64>, SensitivityError> {
    let closed_loop = problem.closed_loop(p);
    let max_real_part = spectral_abscissa(&closed_loop).ok_or(SensitivityError::NonFinite {
        stage: "the closed-loop eigenvalues",
    })?;
    // NaN (unreachable: the eigenvalues were finite) would also be refused.
    let margin = CLOSED_LOOP_TOLERANCE * closed_loop.norm().max(1.0);
    if max_real_part.is_nan() || max_real_part >= -margin {
        return Err(SensitivityError::SingularLyapunov { max_real_part });
    }
    let forcing = riccati_operator_tangent(problem, dproblem, p, &Matrix4::zeros());
    let dp = solve_lyapunov(&closed_loop, &-forcing).ok_or(SensitivityError::NonFinite {
        stage: "the Lyapunov solve",
    })?;
    Ok((dp + dp.transpose()) * 0.5)
}

/// `dK` of the constant gain of `design` on `plant` (`horizon = 0`) along `direction`;
/// `terminal_weight` and `h_riccati` do not enter a constant gain, so their rates are ignored.
/// The parameters are checked by the caller.
pub(crate) fn constant_gain_tangent(
    plant: &CartPole,
    design: &LqrDesign,
    direction: &ParameterDirection,
) -> Result<Gain, SensitivityError> {
    let problem = design.problem(plant);
    let p = solve_care(&problem).map_err(LqrError::from)?;
    let dproblem = problem_tangent(plant, direction);
    let dp = care_tangent(&problem, &p, &dproblem)?;
    let mut dk = gain_tangent(&problem, &dproblem, &p, &dp);
    // The cart position enters no equation of the plant (A's first column is 0), so the (1, 1)
    // entry of the Riccati equation reads q_x = (P B)_1^2 / r: K_x = (P B)_1 / r = +-sqrt(q_x / r)
    // whatever the plant and the other weights, and its derivative along them is exactly 0 (the
    // Lyapunov solve's is 0 only up to rounding, which an InitialUnknowns entry of K_x that lists
    // no other weight would contradict). q_x > 0 here: q_x = 0 is refused by care_tangent.
    let k_x = (p * problem.b)[0] / problem.r;
    dk[0] =
        0.5 * k_x * (direction.design.q_diag[0] / design.q_diag[0] - direction.design.r / design.r);
    Ok(dk)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::physics::cartpole_tangent::tests::{moved, relative, step_for, PLANTS};
    use crate::physics::lqr::{design_gain_schedule, gain_from_riccati, GainSchedule};
    use crate::physics::sensitivity::{gain_schedule_tangent, SERVED_PARAMETERS};

    /// Two operating points: the paper's example 4, and another plant with other weights.
    pub(crate) fn designs() -> [(CartPole, LqrDesign); 2] {
        [
            (PLANTS[0], LqrDesign::PAPER_DEFAULT),
            (
                PLANTS[1],
                LqrDesign {
                    q_diag: [2.0, 0.5, 10.0, 0.1],
                    r: 0.5,
                    ..LqrDesign::PAPER_DEFAULT
                },
            ),
        ]
    }

    /// Every parameter a constant gain is differentiated by.
    pub(crate) fn served_parameters() -> Vec<&'static str> {
        let constant_gain = |name: &&str| *name != "terminal_weight"; // no effect on it
        SERVED_PARAMETERS
            .into_iter()
            .filter(constant_gain)
            .collect()
    }

    /// `(plant, design)` with the parameter `name` moved by `delta`.
    pub(crate) fn moved_design(
        (plant, design): &(CartPole, LqrDesign),
        name: &str,
        delta: f64,
    ) -> (CartPole, LqrDesign) {
        if CartPole::unit_direction(name).is_some() {
            return (moved(plant, name, delta), *design);
        }
        let mut d = ParameterDirection {
            plant: *plant,
            design: *design,
        };
        *d.parameter_mut(name).expect("a design parameter") += delta;
        (*plant, d.design)
    }

    /// The value of the parameter `name` at the operating point.
    pub(crate) fn value_of((plant, design): &(CartPole, LqrDesign), name: &str) -> f64 {
        let mut d = ParameterDirection {
            plant: *plant,
            design: *design,
        };
        *d.parameter_mut(name).expect("a parameter")
    }

    /// The constant gain as `design_gain_schedule` computes it, without its validation: the
    /// central differences at `c = 0` or `b = 0` step to a (harmless) negative friction.
    fn constant_gain(plant: &CartPole, design: &LqrDesign) -> Gain {
        let problem = design.problem(plant);
        gain_from_riccati(&problem, &solve_care(&problem).expect("solvable"))
    }

    #[test]
    fn the_unvalidated_gain_is_the_designed_one() {
        for (plant, design) in designs() {
            let designed = design_gain_schedule(&plant, &design, 0.0).expect("design");
            assert_eq!(
                designed,
                GainSchedule::Constant(constant_gain(&plant, &design))
            );
        }
    }

    #[test]
    fn the_constant_gain_tangent_matches_central_differences() {
        // Measured: worst error 2.0e-8 relative to max |dK_j| (tolerance 1e-7), over the 12
        // served parameters at both operating points.
        let mut worst: f64 = 0.0;
        for point in designs() {
            for name in served_parameters() {
                let e = step_for(value_of(&point, name));
                let (pp, dp) = moved_design(&point, name, e);
                let (pm, dm) = moved_design(&point, name, -e);
                let (kp, km) = (constant_gain(&pp, &dp), constant_gain(&pm, &dm));
                let direction = ParameterDirection::unit(name).unwrap();
                let exact = match gain_schedule_tangent(&point.0, &point.1, 0.0, &direction) {
                    Ok(GainSchedule::Constant(dk)) => dk,
                    other => panic!("{name}: {other:?}"),
                };
                let fd: [f64; 4] = std::array::from_fn(|j| (kp[j] - km[j]) / (2.0 * e));
                let scale = fd.iter().fold(0.0f64, |s, v| s.max(v.abs()));
                for j in 0..4 {
                    let error = relative(exact[j], fd[j], scale.max(1e-6));
                    assert!(error < 1e-7, "dK_{j}/d{name}: {exact:?} vs {fd:?}");
                    worst = worst.max(error);
                }
            }
        }
        eprintln!("constant gain tangent: worst relative error {worst:e}");
    }

    #[test]
    fn a_seed_vector_is_one_direction() {
        // The derivative along a combination is the combination of the derivatives.
        let (plant, design) = designs()[1];
        let dk = |d: &ParameterDirection| match gain_schedule_tangent(&plant, &design, 0.0, d) {
            Ok(GainSchedule::Constant(dk)) => dk,
            other => panic!("{other:?}"),
        };
        let mut combined = ParameterDirection::ZERO;
        let seeds = [("r", 2.0), ("M", -0.5), ("q_theta", 0.25), ("c", 3.0)];
        let mut sum = [0.0; 4];
        for (name, seed) in seeds {
            combined.seed(name, seed);
            let single = dk(&ParameterDirection::unit(name).unwrap());
            for j in 0..4 {
                sum[j] += seed * single[j];
            }
        }
        let together = dk(&combined);
        for j in 0..4 {
            assert!((together[j] - sum[j]).abs() < 1e-12 * sum[j].abs().max(1.0));
        }
        // terminal_weight and h_riccati do not enter a constant gain.
        for name in ["terminal_weight", "h_riccati"] {
            assert_eq!(dk(&ParameterDirection::unit(name).unwrap()), [0.0; 4]);
        }
        assert_eq!(dk(&ParameterDirection::ZERO), [0.0; 4]);
    }

    #[test]
    fn where_there_is_no_derivative_the_error_says_why() {
        // Example 3: q_x = 0 leaves an eigenvalue at 0; every direction is refused.
        let design = LqrDesign {
            q_diag: [0.0, 1.0, 1.0, 1.0],
            ..LqrDesign::PAPER_DEFAULT
        };
        for name in ["q_x", "r", "M"] {
            let direction = ParameterDirection::unit(name).unwrap();
            let err = gain_schedule_tangent(&CartPole::PAPER, &design, 0.0, &direction)
                .expect_err("singular");
            match err {
                SensitivityError::SingularLyapunov { max_real_part } => {
                    assert!(max_real_part.abs() < 1e-6, "{max_real_part}")
                }
                ref other => panic!("{other:?}"),
            }
            let text = err.to_string();
            assert!(
                text.contains("imaginary axis") && text.contains("q_x = 0"),
                "{text}"
            );
        }
        // A small positive q_x is served (the derivative is large but exists).
        let small = LqrDesign {
            q_diag: [1e-4, 1.0, 1.0, 1.0],
            ..design
        };
        let direction = ParameterDirection::unit("q_x").unwrap();
        assert!(gain_schedule_tangent(&CartPole::PAPER, &small, 0.0, &direction).is_ok());
        // horizon switches between a constant gain and a table.
        let direction = ParameterDirection::unit("horizon").unwrap();
        let err =
            gain_schedule_tangent(&CartPole::PAPER, &LqrDesign::PAPER_DEFAULT, 0.0, &direction)
                .unwrap_err();
        assert_eq!(
            err,
            SensitivityError::Piecewise {
                parameter: "horizon"
            }
        );
        assert!(err.to_string().contains("served with respect to M, m"));
        // A bad design is the design's own error; a non-finite seed is named.
        let bad = LqrDesign {
            r: -1.0,
            ..LqrDesign::PAPER_DEFAULT
        };
        let direction = ParameterDirection::unit("r").unwrap();
        let err = gain_schedule_tangent(&CartPole::PAPER, &bad, 0.0, &direction).unwrap_err();
        assert!(
            err.to_string().starts_with("invalid parameter r = -1"),
            "{err}"
        );
        let mut nan = direction;
        nan.seed("g", f64::INFINITY);
        let err = gain_schedule_tangent(&CartPole::PAPER, &LqrDesign::PAPER_DEFAULT, 0.0, &nan)
            .unwrap_err();
        assert_eq!(err, SensitivityError::InvalidDirection { parameter: "g" });
        // Uncontrollable (g = 0): the design's NotStabilisable.
        let flat = CartPole {
            gravity: 0.0,
            ..CartPole::PAPER
        };
        let err =
            gain_schedule_tangent(&flat, &LqrDesign::PAPER_DEFAULT, 0.0, &direction).unwrap_err();
        assert!(
            matches!(err, SensitivityError::Design(LqrError::Riccati(_))),
            "{err}"
        );
    }
}
