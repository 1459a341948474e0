//! The finite-horizon gain table's derivative: the tangent (forward-mode derivative) of the
//! backward explicit-midpoint sweep, step for step the scheme that produced the table.
//!
//! The sweep is run again with an observer that sees every accepted sub-step `P -> P'` of
//! length `s` (`riccati_sweep.rs`) and carries `dP` along it:
//! `P_mid = P + s/2 Ric(P)`, `dP_mid = dP + s/2 dRic(P; dP)`, `dP' = dP + s dRic(P_mid; dP_mid)`,
//! from `dP(T) = dw Q + w dQ` (`w` the terminal weight). The grid (the number of table points)
//! and the sub-step lengths are decided from rate bounds: piecewise constant in the parameters,
//! so held fixed here, which is exactly the derivative of the table wherever it has one. The
//! grid moves with `horizon` and `h_riccati` themselves, which therefore have no derivative.

use crate::physics::cartpole::CartPole;
use crate::physics::lqr::{table_intervals, GainTable, LqrDesign, LqrError};
use crate::physics::riccati::{LqrProblem, RiccatiError, SweepCount};
use crate::physics::riccati_sweep::{riccati_backward_rk2_observe, SweepObserver};
use crate::physics::sensitivity::{
    gain_tangent, problem_tangent, riccati_operator_tangent, ParameterDirection, SensitivityError,
};
use nalgebra::Matrix4;

/// The observer that carries `dP` along the sweep and hands `(i, P_i, dP_i)` to `visit`.
struct TangentSweep<'a, V> {
    problem: &'a LqrProblem,
    dproblem: &'a LqrProblem,
    dp: Matrix4<f64>,
    visit: V,
}

impl<V: FnMut(usize, &Matrix4<f64>, &Matrix4<f64>)> SweepObserver for TangentSweep<'_, V> {
    fn point(&mut self, i: usize, p: &Matrix4<f64>) {
        (self.visit)(i, p, &self.dp)
    }

    fn substep(&mut self, p: &Matrix4<f64>, step: f64) {
        self.dp = midpoint_step_tangent(self.problem, self.dproblem, p, &self.dp, step);
    }
}

/// [`crate::physics::riccati::riccati_backward_rk2_visit`] with its tangent: runs the same
/// sweep (same grid, same sub-steps) and calls `visit(i, P(t_i), dP(t_i))` for
/// `i = n, ..., 0`, `dP` being the derivative along the problem's tangent `dproblem` and
/// `dp_terminal`.
pub fn riccati_backward_rk2_tangent<V: FnMut(usize, &Matrix4<f64>, &Matrix4<f64>)>(
    (problem, p_terminal): (&LqrProblem, &Matrix4<f64>),
    (dproblem, dp_terminal): (&LqrProblem, &Matrix4<f64>),
    horizon: f64,
    h: f64,
    visit: V,
) -> Result<SweepCount, RiccatiError> {
    let mut observer = TangentSweep {
        problem,
        dproblem,
        dp: (dp_terminal + dp_terminal.transpose()) * 0.5,
        visit,
    };
    riccati_backward_rk2_observe(problem, p_terminal, horizon, h, &mut observer)
}

/// The derivative of one backward explicit-midpoint step `P + s Ric(P + s/2 Ric(P))` at `p`
/// along `(dproblem, dp)`, symmetrised like the step.
fn midpoint_step_tangent(
    problem: &LqrProblem,
    dproblem: &LqrProblem,
    p: &Matrix4<f64>,
    dp: &Matrix4<f64>,
    step: f64,
) -> Matrix4<f64> {
    let half = 0.5 * step;
    let mid = p + problem.riccati_operator(p) * half;
    let dmid = dp + riccati_operator_tangent(problem, dproblem, p, dp) * half;
    let next = dp + riccati_operator_tangent(problem, dproblem, &mid, &dmid) * step;
    (next + next.transpose()) * 0.5
}

/// `dK_i` of the table `design_gain_schedule(plant, design, t_start)` builds (`horizon > 0`),
/// along `direction`, as a table on the same grid. `h_riccati` has no derivative (it sets the
/// grid); `horizon`'s rate and the parameters are checked by the caller.
pub(crate) fn gain_table_tangent(
    plant: &CartPole,
    design: &LqrDesign,
    t_start: f64,
    direction: &ParameterDirection,
) -> Result<GainTable, SensitivityError> {
    if direction.design.h_riccati != 0.0 {
        return Err(SensitivityError::Piecewise {
            parameter: "h_riccati",
        });
    }
    // As in `design_gain_schedule`: the same problem, terminal P, grid and step.
    let problem = design.problem(plant);
    let p_terminal = problem.q * design.terminal_weight;
    let n = table_intervals(&problem, &p_terminal, design).map_err(LqrError::from)?;
    let dproblem = problem_tangent(plant, direction);
    let dp_terminal =
        problem.q * direction.design.terminal_weight + dproblem.q * design.terminal_weight;
    let mut dgains = Vec::new();
    dgains
        .try_reserve_exact(n + 1)
        .map_err(|_| LqrError::from(RiccatiError::OutOfMemory { points: n + 1 }))?;
    dgains.resize(n + 1, [0.0; 4]);
    let dt = design.horizon / n as f64;
    riccati_backward_rk2_tangent(
        (&problem, &p_terminal),
        (&dproblem, &dp_terminal),
        design.horizon,
        dt,
        |i, p, dp| {
            if let Some(slot) = dgains.get_mut(i) {
                *slot = gain_tangent(&problem, &dproblem, p, dp);
            }
        },
    )
    .map_err(LqrError::from)?;
    if !dgains.iter().flatten().all(|v| v.is_finite()) {
        return Err(SensitivityError::NonFinite {
            stage: "the tangent of the Riccati sweep",
        });
    }
    Ok(GainTable::new(t_start, dt, dgains))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::care_sensitivity::tests::{designs, moved_design, value_of};
    use crate::physics::cartpole_tangent::tests::{relative, step_for};
    use crate::physics::lqr::{design_gain_schedule, gain_from_riccati, Gain, GainSchedule};
    use crate::physics::riccati::riccati_backward_rk2_visit;
    use crate::physics::sensitivity::{gain_schedule_tangent, SERVED_PARAMETERS};

    /// The table as `design_gain_schedule` computes it, without its validation (the central
    /// differences at `c = 0` step to a negative friction).
    fn table(plant: &CartPole, design: &LqrDesign) -> Vec<Gain> {
        let problem = design.problem(plant);
        let p_terminal = problem.q * design.terminal_weight;
        let n = table_intervals(&problem, &p_terminal, design).expect("grid");
        let mut gains = vec![[0.0; 4]; n + 1];
        riccati_backward_rk2_visit(
            &problem,
            &p_terminal,
            design.horizon,
            design.horizon / n as f64,
            |i, p| gains[i] = gain_from_riccati(&problem, p),
        )
        .expect("sweep");
        gains
    }

    /// Finite-horizon operating points: both of `designs()` with a horizon and a terminal
    /// weight, one at the coarse `h_riccati = 0.01` (the table refines it by an integer factor,
    /// 5 here, decided from rate bounds: constant under the differences' steps), and example
    /// 3's weights.
    fn finite_designs() -> Vec<(CartPole, LqrDesign)> {
        let [(p0, d0), (p1, d1)] = designs();
        vec![
            (
                p0,
                LqrDesign {
                    horizon: 2.0,
                    terminal_weight: 1.0,
                    h_riccati: 0.01,
                    ..d0
                },
            ),
            (
                p1,
                LqrDesign {
                    horizon: 1.0,
                    terminal_weight: 0.5,
                    ..d1
                },
            ),
            // Example 3's weights: no Lyapunov equation here, so q_x = 0 is served.
            (
                p0,
                LqrDesign {
                    q_diag: [0.0, 1.0, 1.0, 1.0],
                    horizon: 1.0,
                    terminal_weight: 1.0,
                    ..d0
                },
            ),
        ]
    }

    #[test]
    fn the_unvalidated_table_is_the_designed_one() {
        for (plant, design) in finite_designs() {
            let GainSchedule::Table(designed) =
                design_gain_schedule(&plant, &design, 0.0).expect("design")
            else {
                panic!("expected a table")
            };
            assert_eq!(designed.gains, table(&plant, &design));
        }
    }

    #[test]
    fn the_table_tangent_matches_central_differences_of_the_table() {
        // Every entry of the table, every served parameter and terminal_weight.
        // Measured: worst error 5.1e-9 relative to the largest |dK| of the table (tolerance 1e-6).
        let mut worst: f64 = 0.0;
        for point in finite_designs() {
            for name in SERVED_PARAMETERS {
                let e = step_for(value_of(&point, name));
                let (pp, dp) = moved_design(&point, name, e);
                let (pm, dm) = moved_design(&point, name, -e);
                let (kp, km) = (table(&pp, &dp), table(&pm, &dm));
                let direction = ParameterDirection::unit(name).unwrap();
                let Ok(GainSchedule::Table(exact)) =
                    gain_schedule_tangent(&point.0, &point.1, 3.0, &direction)
                else {
                    panic!("{name}: expected a table");
                };
                assert_eq!((kp.len(), km.len()), (exact.gains.len(), exact.gains.len()));
                let fd: Vec<Gain> = kp
                    .iter()
                    .zip(&km)
                    .map(|(a, b)| std::array::from_fn(|j| (a[j] - b[j]) / (2.0 * e)))
                    .collect();
                let scale = fd.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
                for (i, (x, y)) in exact.gains.iter().zip(&fd).enumerate() {
                    for j in 0..4 {
                        let error = relative(x[j], y[j], scale.max(1e-6));
                        assert!(error < 1e-6, "dK_{j}(t_{i})/d{name}: {x:?} vs {y:?}");
                        worst = worst.max(error);
                    }
                }
            }
        }
        eprintln!("gain table tangent: worst relative error {worst:e}");
    }

    /// Records the sweep's grid points and the lengths of its accepted sub-steps.
    struct Recorder {
        table: Vec<Matrix4<f64>>,
        steps: Vec<f64>,
    }

    impl SweepObserver for Recorder {
        fn point(&mut self, i: usize, p: &Matrix4<f64>) {
            self.table[i] = *p;
        }
        fn substep(&mut self, _p: &Matrix4<f64>, step: f64) {
            self.steps.push(step);
        }
    }

    #[test]
    fn the_sweep_tangent_follows_the_sub_steps() {
        // Strong weights at h = 0.05: every grid step is split in about 25 (the sweep alone,
        // without the table's refinement). Directions along r, M and q_theta, dP against
        // central differences of the whole P table. Measured: worst 1.4e-8 relative to max |dP|
        // (tolerance 1e-6).
        let plant = CartPole::PAPER;
        let design = LqrDesign {
            q_diag: [100.0, 1.0, 100.0, 1.0],
            r: 0.01,
            ..LqrDesign::PAPER_DEFAULT
        };
        let (horizon, h, weight) = (0.5, 0.05, 0.3);
        let mut worst: f64 = 0.0;
        for name in ["r", "M", "q_theta"] {
            let point = (plant, design);
            // 1e-6 relative: the sub-step lengths are decided from rate bounds, piecewise
            // constant in the parameters with pieces only ~1e-5 wide here (at 1e-5 the two
            // sides of the difference take other sub-steps for M).
            let e = 0.1 * step_for(value_of(&point, name));
            let sweep = |(plant, design): (CartPole, LqrDesign)| {
                let problem = design.problem(&plant);
                let mut recorder = Recorder {
                    table: vec![Matrix4::zeros(); 11],
                    steps: Vec::new(),
                };
                riccati_backward_rk2_observe(
                    &problem,
                    &(problem.q * weight),
                    horizon,
                    h,
                    &mut recorder,
                )
                .expect("sweep");
                recorder
            };
            let plus = sweep(moved_design(&point, name, e));
            let minus = sweep(moved_design(&point, name, -e));
            assert!(plus.steps == minus.steps, "{name}: other sub-steps");
            let (plus, minus) = (plus.table, minus.table);
            let problem = design.problem(&plant);
            let direction = ParameterDirection::unit(name).unwrap();
            let dproblem = problem_tangent(&plant, &direction);
            let mut exact = vec![Matrix4::zeros(); 11];
            let count = riccati_backward_rk2_tangent(
                (&problem, &(problem.q * weight)),
                (&dproblem, &(dproblem.q * weight)),
                horizon,
                h,
                |i, _, dp| exact[i] = *dp,
            )
            .expect("tangent sweep");
            assert!(count.substeps > 5 * count.intervals as u64, "{count:?}");
            let fd: Vec<Matrix4<f64>> = plus
                .iter()
                .zip(&minus)
                .map(|(a, b)| (a - b) / (2.0 * e))
                .collect();
            let scale = fd.iter().fold(0.0f64, |s, m| s.max(m.amax()));
            let mut w: f64 = 0.0;
            for (x, y) in exact.iter().zip(&fd) {
                w = w.max((x - y).amax() / scale);
            }
            worst = worst.max(w);
        }
        assert!(worst < 1e-6, "worst relative error {worst:e}");
        eprintln!("sub-stepped sweep tangent: worst relative error {worst:e}");
    }

    #[test]
    fn the_table_tangent_is_on_the_tables_grid_and_refuses_the_grid_parameters() {
        let (plant, design) = finite_designs()[0];
        let GainSchedule::Table(gains) = design_gain_schedule(&plant, &design, 3.0).unwrap() else {
            panic!("expected a table")
        };
        let direction = ParameterDirection::unit("r").unwrap();
        let Ok(GainSchedule::Table(dgains)) =
            gain_schedule_tangent(&plant, &design, 3.0, &direction)
        else {
            panic!("expected a table")
        };
        assert_eq!(
            (dgains.t_start, dgains.dt, dgains.gains.len()),
            (gains.t_start, gains.dt, gains.gains.len())
        );
        // P(T) = w Q does not depend on r, so along r, dK(T) = -K(T) / r (and r = 1).
        let last = gains.gains.len() - 1;
        for j in 0..4 {
            assert!((dgains.gains[last][j] + gains.gains[last][j]).abs() < 1e-15);
        }
        for name in ["h_riccati", "horizon"] {
            let direction = ParameterDirection::unit(name).unwrap();
            let err = gain_schedule_tangent(&plant, &design, 3.0, &direction).unwrap_err();
            assert_eq!(err, SensitivityError::Piecewise { parameter: name });
            assert!(err.to_string().contains("piecewise"), "{err}");
        }
        // Without a terminal weight, P(T) = 0: K(T) = 0 whatever the parameters.
        let zero_terminal = LqrDesign {
            terminal_weight: 0.0,
            ..design
        };
        let direction = ParameterDirection::unit("M").unwrap();
        let Ok(GainSchedule::Table(dgains)) =
            gain_schedule_tangent(&plant, &zero_terminal, 0.0, &direction)
        else {
            panic!("expected a table")
        };
        assert_eq!(dgains.gains.last(), Some(&[0.0; 4]));
        assert!(dgains.gains[0].iter().any(|v| v.abs() > 1e-3));
    }

    #[test]
    fn a_long_horizon_tangent_tends_to_the_constant_gains() {
        // K(0) of a long horizon is the algebraic gain; so is its derivative (example 4, the
        // table has converged to rounding by t = 0). Measured: 1.1e-14 relative to max |dK|
        // (tolerance 1e-10).
        let plant = CartPole::PAPER;
        let finite = LqrDesign {
            horizon: 20.0,
            h_riccati: 0.01,
            ..LqrDesign::PAPER_DEFAULT
        };
        for name in ["r", "q_theta", "l"] {
            let direction = ParameterDirection::unit(name).unwrap();
            let Ok(GainSchedule::Table(table)) =
                gain_schedule_tangent(&plant, &finite, 0.0, &direction)
            else {
                panic!("expected a table")
            };
            let Ok(GainSchedule::Constant(dk)) =
                gain_schedule_tangent(&plant, &LqrDesign::PAPER_DEFAULT, 0.0, &direction)
            else {
                panic!("expected a constant")
            };
            let scale = dk.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            for j in 0..4 {
                let error = relative(table.gains[0][j], dk[j], scale);
                assert!(error < 1e-10, "{name}: {:?} vs {dk:?}", table.gains[0]);
            }
        }
    }
}
