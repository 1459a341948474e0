//! LQR design for the cart-pole: constant (infinite horizon) or scheduled (finite horizon) gains.

use crate::physics::array4;
use crate::physics::cartpole::{check_parameter, CartPole, ForceLaw, ParameterError, Rule, State};
use crate::physics::riccati::{
    flow_rate_bound, hamiltonian_rate_bound, riccati_backward_rk2_visit, riccati_grid_intervals,
    solve_care, LqrProblem, RiccatiError, MAX_RICCATI_POINTS,
};
use nalgebra::{Matrix4, Vector4};
use std::fmt;

/// `u = F = -K (w - w_ref)`, python-control's sign.
pub type Gain = [f64; 4];

/// The design parameters (FMI names: q_x, q_x_dot, q_theta, q_theta_dot, r, horizon,
/// terminal_weight, h_riccati).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqrDesign {
    /// Diagonal of Q: `q_x, q_x_dot, q_theta, q_theta_dot`.
    pub q_diag: [f64; 4],
    pub r: f64,
    /// Length of the finite horizon; 0 means infinite (constant gain).
    pub horizon: f64,
    /// `P(T) = terminal_weight * Q` (docs/model.md erratum 5: 0 is the paper's text, 1 its code).
    pub terminal_weight: f64,
    /// Step of the backward Riccati sweep (sub-stepped where needed).
    pub h_riccati: f64,
}

impl LqrDesign {
    /// Q = I, r = 1, infinite horizon.
    pub const PAPER_DEFAULT: LqrDesign = LqrDesign {
        q_diag: [1.0; 4],
        r: 1.0,
        horizon: 0.0,
        terminal_weight: 0.0,
        h_riccati: 0.001,
    };

    /// `q_* >= 0, r > 0, horizon >= 0, terminal_weight >= 0, h_riccati > 0`, all finite.
    pub fn validate(&self) -> Result<(), ParameterError> {
        const Q_NAMES: [&str; 4] = ["q_x", "q_x_dot", "q_theta", "q_theta_dot"];
        for (name, value) in Q_NAMES.iter().zip(self.q_diag) {
            check_parameter(name, value, Rule::NonNegative)?;
        }
        check_parameter("r", self.r, Rule::Positive)?;
        check_parameter("horizon", self.horizon, Rule::NonNegative)?;
        check_parameter("terminal_weight", self.terminal_weight, Rule::NonNegative)?;
        check_parameter("h_riccati", self.h_riccati, Rule::Positive)?;
        Ok(())
    }

    /// `Q = diag(q_diag)`.
    pub fn q_matrix(&self) -> Matrix4<f64> {
        Matrix4::from_diagonal(&Vector4::from(self.q_diag))
    }

    /// The LQR problem of this design on the plant linearised upright.
    pub fn problem(&self, plant: &CartPole) -> LqrProblem {
        let (a, b) = plant.linearise();
        LqrProblem {
            a,
            b,
            q: self.q_matrix(),
            r: self.r,
        }
    }
}

/// The feedback gain as a function of time.
#[derive(Clone, Debug, PartialEq)]
pub enum GainSchedule {
    Constant(Gain),
    Table(GainTable),
}

/// Gains on a uniform grid: `gains[i]` is K at `t_start + i * dt`, `i = 0..=n`.
#[derive(Clone, Debug, PartialEq)]
pub struct GainTable {
    pub t_start: f64,
    pub dt: f64,
    pub gains: Vec<Gain>,
    /// `1 / dt`: a multiplication per lookup instead of a division (lookups happen at every RK2
    /// stage).
    inverse_dt: f64,
    /// The largest `|K_j|` of the table (interpolated gains stay within it).
    max_abs_gain: f64,
}

impl GainTable {
    /// The table of `gains` at `t_start + i * dt`.
    pub fn new(t_start: f64, dt: f64, gains: Vec<Gain>) -> GainTable {
        GainTable {
            t_start,
            dt,
            inverse_dt: 1.0 / dt,
            max_abs_gain: max_abs(gains.iter().flatten()),
            gains,
        }
    }

    /// K(t) by linear interpolation; clamped to the first gain before `t_start` and to the
    /// terminal gain after the end. O(1), no allocation. NaN `t` or an empty table give NaN gains.
    #[inline(always)]
    pub fn gain_at(&self, t: f64) -> Gain {
        let (Some(first), Some(last)) = (self.gains.first(), self.gains.last()) else {
            return [f64::NAN; 4];
        };
        if t.is_nan() {
            return [f64::NAN; 4];
        }
        let s = (t - self.t_start) * self.inverse_dt; // position in grid intervals
        if s.is_nan() || s <= 0.0 {
            return *first;
        }
        let last_index = self.gains.len() - 1;
        if s >= last_index as f64 {
            return *last;
        }
        // 0 < s < last_index: truncation is the floor (and, unlike `floor` on baseline x86-64,
        // one instruction rather than a libm call), and i + 1 <= last_index.
        let i = s as usize;
        let (Some(k0), Some(k1)) = (self.gains.get(i), self.gains.get(i + 1)) else {
            return *last;
        };
        let fraction = s - i as f64;
        array4(|j| k0[j] + fraction * (k1[j] - k0[j]))
    }

    /// Time of the last entry, `t_start + n dt`.
    pub fn t_end(&self) -> f64 {
        self.t_start + self.dt * self.gains.len().saturating_sub(1) as f64
    }
}

impl GainSchedule {
    /// K(t): the constant gain, or the table interpolated linearly in t (see [`GainTable::gain_at`]).
    #[inline(always)]
    pub fn gain_at(&self, t: f64) -> Gain {
        match self {
            GainSchedule::Constant(gain) => *gain,
            GainSchedule::Table(table) => table.gain_at(t),
        }
    }

    /// End of the finite horizon; `None` for a constant gain.
    pub fn horizon_end(&self) -> Option<f64> {
        match self {
            GainSchedule::Constant(_) => None,
            GainSchedule::Table(table) => Some(table.t_end()),
        }
    }

    /// Whether [`GainSchedule::control`] at `t` is finite, decided without the gain lookup where
    /// possible: `|F| <= max |K_j| * sum |w_j - w_ref_j|` (interpolated gains stay within the
    /// table's range), so a bound below `f64::MAX / 2` settles it. (Called after every RK2
    /// substep.)
    #[inline(always)]
    pub fn control_is_finite(&self, t: f64, w: &State, w_ref: &State) -> bool {
        let max_abs_gain = match self {
            // Four products: cheaper than any bound.
            GainSchedule::Constant(_) => return self.control(t, w, w_ref).is_finite(),
            GainSchedule::Table(table) => table.max_abs_gain,
        };
        let deviation: f64 = (0..4).map(|j| (w[j] - w_ref[j]).abs()).sum();
        let bound = max_abs_gain * deviation;
        bound < f64::MAX / 2.0 || self.control(t, w, w_ref).is_finite()
    }

    /// `dK/dt` at `t`: 0 for a constant gain, and for a table the slope of the linear
    /// interpolation [`GainSchedule::gain_at`] does, 0 where it clamps (before the start, from the
    /// end of the horizon on). On a grid point, where the interpolant has a kink, the slope of the
    /// interval that starts there (the one time runs into).
    pub fn gain_slope(&self, t: f64) -> Gain {
        let GainSchedule::Table(table) = self else {
            return [0.0; 4];
        };
        let s = (t - table.t_start) * table.inverse_dt; // as in `GainTable::gain_at`
        let last_index = table.gains.len().saturating_sub(1);
        if !(s >= 0.0 && s < last_index as f64) {
            return [0.0; 4];
        }
        let i = s as usize; // 0 <= s < last_index: the floor, and i + 1 <= last_index
        match (table.gains.get(i), table.gains.get(i + 1)) {
            (Some(k0), Some(k1)) => array4(|j| (k1[j] - k0[j]) * table.inverse_dt),
            _ => [0.0; 4],
        }
    }

    /// `dF/dt` of `F = -K(t) (w - w_ref)` for fixed `w`, `w_ref`: `-dK/dt (w - w_ref)`.
    pub fn control_slope(&self, t: f64, w: &State, w_ref: &State) -> f64 {
        let dk = self.gain_slope(t);
        -(0..4).map(|j| dk[j] * (w[j] - w_ref[j])).sum::<f64>()
    }

    /// The control force `-K(t) (w - w_ref)`.
    #[inline(always)]
    pub fn control(&self, t: f64, w: &State, w_ref: &State) -> f64 {
        let k = self.gain_at(t);
        -(k[0] * (w[0] - w_ref[0])
            + k[1] * (w[1] - w_ref[1])
            + k[2] * (w[2] - w_ref[2])
            + k[3] * (w[3] - w_ref[3]))
    }
}

/// The closed loop's force: the LQR law about `w_ref` plus a disturbance force.
pub struct LqrFeedback<'a> {
    pub schedule: &'a GainSchedule,
    pub w_ref: State,
    pub disturbance: f64,
}

impl ForceLaw for LqrFeedback<'_> {
    #[inline(always)]
    fn force(&mut self, t: f64, w: &State) -> f64 {
        self.schedule.control(t, w, &self.w_ref) + self.disturbance
    }
}

/// The largest magnitude, NaN if any value is NaN (0 for none).
fn max_abs<'a>(values: impl IntoIterator<Item = &'a f64>) -> f64 {
    // Branch-free (a table has a point per Riccati step): `>` is false for NaN, which is
    // remembered apart.
    let (mut max, mut nan) = (0.0f64, false);
    for v in values {
        let magnitude = v.abs();
        max = if magnitude > max { magnitude } else { max };
        nan |= v.is_nan();
    }
    if nan {
        f64::NAN
    } else {
        max
    }
}

/// A design that could not be carried out.
#[derive(Clone, Debug, PartialEq)]
pub enum LqrError {
    Parameter(ParameterError),
    Riccati(RiccatiError),
}

impl fmt::Display for LqrError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LqrError::Parameter(err) => err.fmt(f),
            LqrError::Riccati(err) => write!(f, "LQR design failed: {err}"),
        }
    }
}

impl std::error::Error for LqrError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            LqrError::Parameter(err) => Some(err),
            LqrError::Riccati(err) => Some(err),
        }
    }
}

impl From<ParameterError> for LqrError {
    fn from(err: ParameterError) -> Self {
        LqrError::Parameter(err)
    }
}

impl From<RiccatiError> for LqrError {
    fn from(err: RiccatiError) -> Self {
        LqrError::Riccati(err)
    }
}

/// `K = R^-1 B' P`.
#[inline]
pub fn gain_from_riccati(problem: &LqrProblem, p: &Matrix4<f64>) -> Gain {
    // Written out on P's columns (called for every point of a finite-horizon table).
    // `* (1 / r)`: one division instead of four (within an ulp of `/ r`).
    let (b, pc) = (&problem.b, &p.data.0);
    let inverse_r = 1.0 / problem.r;
    array4(|j| (b[0] * pc[j][0] + b[1] * pc[j][1] + b[2] * pc[j][2] + b[3] * pc[j][3]) * inverse_r)
}

/// Validates plant and design (and `t_start`, which must be finite), then: horizon 0 gives the
/// constant gain of the verified algebraic Riccati solution; a positive horizon gives the table
/// of the backward sweep over `[t_start, t_start + horizon]` from `P(T) = terminal_weight * Q`.
pub fn design_gain_schedule(
    plant: &CartPole,
    design: &LqrDesign,
    t_start: f64,
) -> Result<GainSchedule, LqrError> {
    plant.validate()?;
    design.validate()?;
    check_parameter("t_start", t_start, Rule::Finite)?;
    let problem = design.problem(plant);
    if design.horizon == 0.0 {
        let p = solve_care(&problem)?;
        return Ok(GainSchedule::Constant(gain_from_riccati(&problem, &p)));
    }
    let p_terminal = problem.q * design.terminal_weight;
    let n = table_intervals(&problem, &p_terminal, design)?;
    let mut gains = Vec::new();
    gains
        .try_reserve_exact(n + 1)
        .map_err(|_| RiccatiError::OutOfMemory { points: n + 1 })?;
    gains.resize(n + 1, [0.0; 4]);
    riccati_backward_rk2_visit(
        &problem,
        &p_terminal,
        design.horizon,
        design.horizon / n as f64,
        |i, p| {
            if let Some(slot) = gains.get_mut(i) {
                *slot = gain_from_riccati(&problem, p);
            }
        },
    )?;
    Ok(GainSchedule::Table(GainTable::new(
        t_start,
        design.horizon / n as f64,
        gains,
    )))
}

/// Largest `table step x rate of the Riccati flow` for which linear interpolation between table
/// entries (and the sweep at that step) stays accurate: the interpolation error of K is about
/// `(step rate)^2 / 8` relative, i.e. 2e-4 here.
pub const MAX_TABLE_STEP_TIMES_RATE: f64 = 0.04;

/// Intervals of the gain table: those of `h_riccati`, each split into `k` equal parts when
/// `h_riccati` is too coarse for the closed-loop rates (at the terminal P, and at the stabilising
/// P as bounded through the Hamiltonian, without solving for it), so that the table is accurate
/// between grid points too; the `h_riccati` grid points stay table entries. The split stops at
/// the table size limit.
pub(crate) fn table_intervals(
    problem: &LqrProblem,
    p_terminal: &Matrix4<f64>,
    design: &LqrDesign,
) -> Result<usize, RiccatiError> {
    let n = riccati_grid_intervals(design.horizon, design.h_riccati)?;
    let rate = flow_rate_bound(problem, p_terminal).max(hamiltonian_rate_bound(problem));
    let grid_step = design.horizon / n as f64;
    let wanted = (grid_step * rate / MAX_TABLE_STEP_TIMES_RATE).ceil();
    let affordable = ((MAX_RICCATI_POINTS - 1) / n.max(1)) as f64;
    let k = if wanted.is_finite() {
        wanted.clamp(1.0, affordable.max(1.0))
    } else {
        1.0
    };
    Ok(n * k as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn linear_table() -> GainTable {
        // K_j(t) = j + 1 + (j - 1.5) (t - 2), on t = 2, 2.5, ..., 4.
        let gains = (0..5)
            .map(|i| std::array::from_fn(|j| j as f64 + 1.0 + (j as f64 - 1.5) * 0.5 * i as f64))
            .collect();
        GainTable::new(2.0, 0.5, gains)
    }

    fn linear_gain(t: f64) -> Gain {
        std::array::from_fn(|j| j as f64 + 1.0 + (j as f64 - 1.5) * (t - 2.0))
    }

    fn assert_gain_close(a: Gain, b: Gain) {
        for j in 0..4 {
            assert!((a[j] - b[j]).abs() < 1e-12, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn interpolation_is_exact_for_linear_data() {
        let schedule = GainSchedule::Table(linear_table());
        for t in [2.0, 2.1, 2.25, 2.5, 2.9999, 3.0, 3.3, 3.75, 3.999_999, 4.0] {
            assert_gain_close(schedule.gain_at(t), linear_gain(t));
        }
        let GainSchedule::Table(table) = &schedule else {
            unreachable!()
        };
        for (i, gain) in table.gains.iter().enumerate() {
            assert_eq!(
                schedule.gain_at(2.0 + 0.5 * i as f64),
                *gain,
                "grid point {i}"
            );
        }
        assert_eq!(schedule.gain_at(1.0), table.gains[0]);
        assert_eq!(schedule.gain_at(f64::NEG_INFINITY), table.gains[0]);
        assert_eq!(schedule.gain_at(4.5), table.gains[4]);
        assert_eq!(schedule.gain_at(1e300), table.gains[4]);
        assert!(schedule.gain_at(f64::NAN).iter().all(|k| k.is_nan()));
        assert_eq!(schedule.horizon_end(), Some(4.0));
        let empty = GainTable::new(0.0, 1.0, vec![]);
        assert!(empty.gain_at(0.0)[0].is_nan());
        let single = GainTable::new(0.0, 0.0, vec![[1.0, 2.0, 3.0, 4.0]]);
        assert_eq!(single.gain_at(0.0), [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(single.gain_at(5.0), [1.0, 2.0, 3.0, 4.0]);
    }

    /// `K = r^-1 B' P` for an input that acts on every state (the cart-pole's B has two zero
    /// entries), against nalgebra's product; and an LQR error's source is the error inside.
    #[test]
    fn the_gain_is_b_transpose_p_over_r_for_any_input() {
        let problem = LqrProblem {
            a: Matrix4::identity(),
            b: Vector4::new(1.0, -2.0, 3.0, -4.0),
            q: Matrix4::identity(),
            r: 4.0,
        };
        let p = Matrix4::from_fn(|i, j| 1.0 + (i * 4 + j) as f64 + (j * 4 + i) as f64);
        let expected = (problem.b.transpose() * p) / problem.r;
        let gain = gain_from_riccati(&problem, &p);
        for j in 0..4 {
            assert!(
                (gain[j] - expected[j]).abs() <= 1e-15 * expected[j].abs(),
                "{gain:?}"
            );
        }
        let inner = RiccatiError::InvalidInput { reason: "test" };
        let err = LqrError::from(inner.clone());
        let source = std::error::Error::source(&err).map(|e| e.to_string());
        assert_eq!(source, Some(inner.to_string()));
        let inner = ParameterError {
            parameter: "M",
            rule: "> 0",
            value: -1.0,
        };
        let source =
            std::error::Error::source(&LqrError::from(inner.clone())).map(|e| e.to_string());
        assert_eq!(source, Some(inner.to_string()));
    }

    #[test]
    fn constant_schedule_and_control_sign() {
        let schedule = GainSchedule::Constant([1.0, 2.0, 3.0, 4.0]);
        assert_eq!(schedule.gain_at(123.0), [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(schedule.horizon_end(), None);
        let force = schedule.control(0.0, &[1.0, 1.0, 1.0, 1.0], &[0.0, 1.0, 0.5, 0.0]);
        assert_eq!(force, -(1.0 + 0.0 + 1.5 + 4.0));
        // A reference in every component, each deviation of its own sign.
        let w_ref = [0.25, 3.0, 0.5, -2.0];
        let force = schedule.control(0.0, &[1.0, 1.0, 1.0, 1.0], &w_ref);
        assert_eq!(force, -(0.75 - 4.0 + 1.5 + 12.0));
        // The closed loop's force adds the disturbance to the law's.
        let mut feedback = LqrFeedback {
            schedule: &schedule,
            w_ref,
            disturbance: 0.125,
        };
        assert_eq!(
            feedback.force(0.0, &[1.0, 1.0, 1.0, 1.0]),
            -(0.75 - 4.0 + 1.5 + 12.0) + 0.125
        );
    }

    #[test]
    fn paper_design_gives_the_example_4_gain() {
        let schedule = design_gain_schedule(&CartPole::PAPER, &LqrDesign::PAPER_DEFAULT, 0.0)
            .expect("paper design");
        let GainSchedule::Constant(k) = schedule else {
            panic!("expected a constant gain")
        };
        let expected = [-1.0, -1.933262, -20.68751, -3.949231];
        for j in 0..4 {
            assert!(
                (k[j] - expected[j]).abs() < 1e-6 * expected[j].abs(),
                "{k:?}"
            );
        }
    }

    #[test]
    fn finite_horizon_design_is_a_table_on_the_horizon() {
        let design = LqrDesign {
            horizon: 2.0,
            terminal_weight: 1.0,
            h_riccati: 0.01,
            ..LqrDesign::PAPER_DEFAULT
        };
        let schedule = design_gain_schedule(&CartPole::PAPER, &design, 5.0).expect("design");
        let GainSchedule::Table(table) = &schedule else {
            panic!("expected a table")
        };
        // 200 intervals of h_riccati, each split into k (the closed loop is fast for 0.01: see
        // `table_intervals`), so the h_riccati grid points are entries of the table.
        let intervals = table.gains.len() - 1;
        assert_eq!((table.t_start, intervals % 200), (5.0, 0));
        let k = intervals / 200;
        assert!(k > 1, "expected the coarse grid to be refined, got k = {k}");
        assert!((table.dt * k as f64 - 0.01).abs() < 1e-15);
        // k is the fewest parts that bring step x rate to MAX_TABLE_STEP_TIMES_RATE.
        let problem = design.problem(&CartPole::PAPER);
        let rate = flow_rate_bound(&problem, &(problem.q * design.terminal_weight))
            .max(hamiltonian_rate_bound(&problem));
        assert!(
            table.dt * rate <= MAX_TABLE_STEP_TIMES_RATE,
            "{k} parts, rate {rate}"
        );
        assert!(
            0.01 / (k - 1) as f64 * rate > MAX_TABLE_STEP_TIMES_RATE,
            "{k} parts"
        );
        assert!((schedule.horizon_end().unwrap_or(f64::NAN) - 7.0).abs() < 1e-12);
        // P(T) = Q gives K(T) = R^-1 B' Q.
        let b = CartPole::PAPER.linearise().1;
        assert_eq!(table.gains[intervals], [b[0], b[1], b[2], b[3]]);
        assert_eq!(schedule.gain_at(8.0), table.gains[intervals]);
    }

    /// The split stops at the table size limit: 5 intervals of h_riccati = 1 s for a closed
    /// loop far too fast for them (q = 1e12, r = 1e-6) get floor((MAX_RICCATI_POINTS - 1) / 5)
    /// parts each, the most that fit (n = 5 is where the limit's `- 1` matters: 10^7 / 5 is a
    /// whole number).
    #[test]
    fn the_table_split_stops_at_the_size_limit() {
        let design = LqrDesign {
            q_diag: [1e12; 4],
            r: 1e-6,
            horizon: 5.0,
            terminal_weight: 1.0,
            h_riccati: 1.0,
        };
        let problem = design.problem(&CartPole::PAPER);
        let p_terminal = problem.q * design.terminal_weight;
        let intervals = table_intervals(&problem, &p_terminal, &design).expect("intervals");
        assert_eq!(intervals, 5 * ((MAX_RICCATI_POINTS - 1) / 5));
        assert!(intervals < MAX_RICCATI_POINTS);
    }

    #[test]
    fn design_errors_name_the_parameter() {
        let plant = CartPole::PAPER;
        let base = LqrDesign::PAPER_DEFAULT;
        type Setter = fn(&mut LqrDesign, f64);
        let cases: [(&str, Setter, f64); 8] = [
            ("q_x", |d, v| d.q_diag[0] = v, -1.0),
            ("q_x_dot", |d, v| d.q_diag[1] = v, -1.0),
            ("q_theta", |d, v| d.q_diag[2] = v, -1.0),
            ("q_theta_dot", |d, v| d.q_diag[3] = v, -1.0),
            ("r", |d, v| d.r = v, 0.0),
            ("horizon", |d, v| d.horizon = v, -1.0),
            ("terminal_weight", |d, v| d.terminal_weight = v, -1.0),
            ("h_riccati", |d, v| d.h_riccati = v, 0.0),
        ];
        for (name, set, bad) in cases {
            for value in [bad, f64::NAN, f64::INFINITY] {
                let mut design = base;
                set(&mut design, value);
                match design_gain_schedule(&plant, &design, 0.0) {
                    Err(LqrError::Parameter(err)) => {
                        assert_eq!(err.parameter, name);
                        assert!(err.to_string().contains(&format!("the rule is {name} ")));
                    }
                    other => panic!("{name} = {value}: expected a parameter error, got {other:?}"),
                }
            }
        }
        let heavy = CartPole {
            cart_mass: f64::NAN,
            ..plant
        };
        let err = design_gain_schedule(&heavy, &base, 0.0).unwrap_err();
        assert!(
            err.to_string().starts_with("invalid parameter M = NaN"),
            "{err}"
        );
        let err = design_gain_schedule(&plant, &base, f64::NAN).unwrap_err();
        assert!(matches!(
            err,
            LqrError::Parameter(ParameterError {
                parameter: "t_start",
                ..
            })
        ));
        // An uncontrollable plant is a Riccati error, with an actionable message.
        let flat = CartPole {
            gravity: 0.0,
            ..plant
        };
        let err = design_gain_schedule(&flat, &base, 0.0).unwrap_err();
        assert!(
            matches!(err, LqrError::Riccati(RiccatiError::NotStabilisable { .. })),
            "{err}"
        );
        assert!(err.to_string().contains("g = 0"));
        // A grid beyond the table limit is refused before anything is allocated.
        let long = LqrDesign {
            horizon: 1e6,
            h_riccati: 1e-3,
            ..base
        };
        let err = design_gain_schedule(&plant, &long, 0.0).unwrap_err();
        assert!(
            matches!(err, LqrError::Riccati(RiccatiError::TableTooLarge { .. })),
            "{err}"
        );
        assert!(err.to_string().contains("h_riccati"));
    }

    #[test]
    fn a_coarse_h_riccati_still_gives_accurate_gains_between_its_grid_points() {
        let plant = CartPole::PAPER;
        let coarse = LqrDesign {
            horizon: 2.0,
            h_riccati: 0.25,
            ..LqrDesign::PAPER_DEFAULT
        };
        let fine = LqrDesign {
            h_riccati: 1e-4,
            ..coarse
        };
        let coarse = design_gain_schedule(&plant, &coarse, 0.0).expect("coarse design");
        let fine = design_gain_schedule(&plant, &fine, 0.0).expect("fine design");
        for t in [0.1, 0.8, 1.6, 1.9, 1.99] {
            let (kc, kf) = (coarse.gain_at(t), fine.gain_at(t));
            let scale = kf.iter().map(|k| k * k).sum::<f64>().sqrt().max(1e-3);
            let error = (0..4).map(|j| (kc[j] - kf[j]).powi(2)).sum::<f64>().sqrt() / scale;
            assert!(
                error < 2e-3,
                "t = {t}: coarse {kc:?} vs fine {kf:?} (relative error {error:e})"
            );
        }
    }

    #[test]
    fn control_is_finite_agrees_with_the_control() {
        let table = GainSchedule::Table(GainTable::new(
            0.0,
            0.5,
            vec![[1e150, -2.0, 3.0, -4.0], [1.0, -1e200, 0.5, 2.0], [0.0; 4]],
        ));
        let constant = GainSchedule::Constant([-1.0, -1.9, -20.7, -3.9]);
        let nan = GainSchedule::Constant([f64::NAN, 0.0, 0.0, 0.0]);
        // A NaN anywhere in a table makes its bound NaN: never the fast path.
        let nan_table = GainSchedule::Table(GainTable::new(
            0.0,
            0.5,
            vec![
                [1.0, 2.0, 3.0, 4.0],
                [1.0, f64::NAN, 3.0, 4.0],
                [1.0, 2.0, 3.0, 4.0],
            ],
        ));
        let mut seed = 0x1234_5678_9abc_def1_u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let cases = (0..20_000).flat_map(|_| {
            let mut magnitude = || {
                let v = 10f64.powf(-5.0 + 315.0 * next());
                if next() < 0.5 {
                    -v
                } else {
                    v
                }
            };
            let w = [magnitude(), magnitude(), magnitude(), magnitude()];
            let w_ref = [magnitude(), 0.0, 0.0, 0.0];
            let t = 1.2 * next();
            [&table, &constant, &nan, &nan_table].map(|schedule| (schedule, t, w, w_ref))
        });
        assert_control_is_finite_agrees(cases, 5_000);
    }

    /// The same where the bound decides, near overflow: a deviation `w - w_ref` of up to 2e308
    /// made of a state and a reference of equal or opposite signs (the deviation is then far
    /// from either one) in one component, the others small and nonzero, gains up to 30.
    #[test]
    fn control_is_finite_agrees_with_the_control_for_large_states_and_references() {
        let table = GainSchedule::Table(GainTable::new(
            0.0,
            0.5,
            vec![[1.0, -2.0, 30.0, -4.0], [0.5, -1.0, 0.5, 2.0]],
        ));
        let mut cases = Vec::new();
        for i in 0..4 {
            for exponent in 300..=308 {
                for mantissa in [1.0, 1.5, 3.0, 7.0, 9.9] {
                    let v = mantissa * 10f64.powi(exponent);
                    if !v.is_finite() {
                        continue;
                    }
                    for (w_i, ref_i) in [(v, -v), (-v, v), (v, v), (v, -0.01 * v), (v, 1.0)] {
                        let (mut w, mut w_ref) = ([1.0; 4], [2.0; 4]);
                        (w[i], w_ref[i]) = (w_i, ref_i);
                        for t in [0.0, 0.25, 0.5] {
                            cases.push((&table, t, w, w_ref));
                        }
                    }
                }
            }
        }
        assert_control_is_finite_agrees(cases.into_iter(), 100);
    }

    /// `control_is_finite` against whether the control it bounds is finite, for each case; and
    /// more than `at_least` cases of each answer, so that both are checked.
    fn assert_control_is_finite_agrees<'a>(
        cases: impl Iterator<Item = (&'a GainSchedule, f64, State, State)>,
        at_least: usize,
    ) {
        let (mut finite, mut infinite) = (0, 0);
        for (schedule, t, w, w_ref) in cases {
            let exact = schedule.control(t, &w, &w_ref).is_finite();
            assert_eq!(
                schedule.control_is_finite(t, &w, &w_ref),
                exact,
                "{w:?} {w_ref:?} at {t}"
            );
            if exact {
                finite += 1;
            } else {
                infinite += 1;
            }
        }
        assert!(
            finite > at_least && infinite > at_least,
            "{finite} / {infinite}"
        );
    }

    #[test]
    fn the_gain_slope_is_that_of_the_interpolation() {
        let table = GainSchedule::Table(GainTable::new(
            1.0,
            0.5,
            vec![
                [0.0, 1.0, 2.0, 3.0],
                [1.0, 1.0, 0.0, 3.0],
                [2.0, 0.0, 0.0, 3.0],
            ],
        ));
        assert_eq!(table.gain_slope(1.2), [2.0, 0.0, -4.0, 0.0]);
        assert_eq!(table.gain_slope(1.0), [2.0, 0.0, -4.0, 0.0]); // the interval starting here
        assert_eq!(table.gain_slope(1.5), [2.0, -2.0, 0.0, 0.0]);
        for t in [0.5, 2.0, 7.0, f64::NAN] {
            assert_eq!(table.gain_slope(t), [0.0; 4], "t = {t}"); // clamped
        }
        // The slope against a difference of gain_at inside an interval.
        let (t, dt) = (1.7, 1e-6);
        let (a, b) = (table.gain_at(t - dt), table.gain_at(t + dt));
        for j in 0..4 {
            assert!(((b[j] - a[j]) / (2.0 * dt) - table.gain_slope(t)[j]).abs() < 1e-6);
        }
        let w = [1.0, 2.0, 3.0, 4.0];
        let w_ref = [0.5, 0.0, 0.0, 0.0];
        // -(2 * 0.5 + 0 * 2 - 4 * 3 + 0 * 4) = 11
        assert_eq!(table.control_slope(1.2, &w, &w_ref), 11.0);
        assert_eq!(GainSchedule::Constant([1.0; 4]).gain_slope(3.0), [0.0; 4]);
    }
}
