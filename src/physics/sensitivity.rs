//! The LQR gain's sensitivity to the parameters it is designed from: the direction in parameter
//! space, the error for the places where there is no derivative, the tangents both Riccati
//! solvers' derivatives share, and [`gain_schedule_tangent`], which picks the infinite-horizon
//! derivative (`care_sensitivity.rs`) or the finite-horizon one (`riccati_sweep_tangent.rs`).
//!
//! Everything is forward mode: one direction (any combination of parameters, as an FMI seed
//! vector is) costs one Lyapunov solve for a constant gain, one tangent sweep for a table.
//!
//! How `fmi2GetDirectionalDerivative(vUnknown, vKnown, dvKnown)` maps onto it (Initialization
//! Mode, the `InitialUnknowns` of the model description; `crate::models::initial_partials`):
//! 1. Build one [`ParameterDirection`] from [`ParameterDirection::ZERO`] with
//!    [`ParameterDirection::seed`]`(name, dv)` for every known that is a parameter; the
//!    `*_start` knowns (or the state outputs), `x_ref`, `F_disturbance` and the controller's
//!    inputs go into the state, reference and disturbance rates of
//!    [`crate::physics::closed_loop_tangent::ClosedLoopDirection`].
//! 2. If any parameter was seeded, `dK = gain_schedule_tangent(plant, design, t_start, &d)?`
//!    (an `Err` is the `fmi2Error` message, [`SensitivityError`]'s `Display`); `K_*` by the
//!    seeds is `dK.gain_at(t)`.
//! 3. `F`, `der(x_dot)`, `der(theta_dot)`:
//!    [`crate::physics::closed_loop_tangent::closed_loop_tangent`] (for the plant alone,
//!    [`CartPole::derivatives_tangent`]); `E`:
//!    [`CartPole::energy_tangent`]; `der(x)`, `der(theta)` are the rates of `x_dot`,
//!    `theta_dot`.
//!
//! Continuous-time mode (`Derivatives`, by states and inputs) needs no parameter direction:
//! [`CartPole::jacobian`] or [`CartPole::derivatives_tangent`] with [`CartPole::ZERO`].

pub use crate::physics::care_sensitivity::care_tangent;
use crate::physics::care_sensitivity::constant_gain_tangent;
use crate::physics::cartpole::{check_parameter, CartPole, Rule};
use crate::physics::cartpole_tangent::PlantDirection;
use crate::physics::lqr::{Gain, GainSchedule, LqrDesign, LqrError};
use crate::physics::riccati::LqrProblem;
use crate::physics::riccati_sweep_tangent::gain_table_tangent;
use crate::physics::{array4, columns4};
use nalgebra::{Matrix4, Vector4};
use std::fmt;

/// The FMI names of Q's diagonal entries, in order.
const Q_NAMES: [&str; 4] = ["q_x", "q_x_dot", "q_theta", "q_theta_dot"];

/// The FMI names of the parameters the gain has derivatives by (where it has any at all).
pub const SERVED_PARAMETERS: [&str; 13] = [
    "M",
    "m",
    "l",
    "I",
    "g",
    "c",
    "b",
    "q_x",
    "q_x_dot",
    "q_theta",
    "q_theta_dot",
    "r",
    "terminal_weight",
];

/// The FMI names of the parameters that set the finite-horizon table's grid: the gain is
/// piecewise in them (see [`SensitivityError::Piecewise`]).
pub const GRID_PARAMETERS: [&str; 2] = ["horizon", "h_riccati"];

/// A direction in the space of every parameter the gain depends on: the rate of change of each,
/// held in the fields of the parameters themselves (`plant.cart_mass` is `dM`, `design.r` is
/// `dr`, ...). The gain is linear in it, so a seed vector over several parameters is one
/// direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParameterDirection {
    pub plant: PlantDirection,
    pub design: LqrDesign,
}

impl ParameterDirection {
    /// No change of any parameter.
    pub const ZERO: ParameterDirection = ParameterDirection {
        plant: CartPole::ZERO,
        design: LqrDesign {
            q_diag: [0.0; 4],
            r: 0.0,
            horizon: 0.0,
            terminal_weight: 0.0,
            h_riccati: 0.0,
        },
    };

    /// The parameter named `name` (its FMI name: `M`, `m`, `l`, `I`, `g`, `c`, `b`, `q_x`,
    /// `q_x_dot`, `q_theta`, `q_theta_dot`, `r`, `horizon`, `terminal_weight`, `h_riccati`),
    /// mutable; `None` for any other name.
    pub fn parameter_mut(&mut self, name: &str) -> Option<&mut f64> {
        if let Some(value) = self.plant.parameter_mut(name) {
            return Some(value);
        }
        if let Some(index) = Q_NAMES.iter().position(|q| *q == name) {
            return self.design.q_diag.get_mut(index);
        }
        Some(match name {
            "r" => &mut self.design.r,
            "horizon" => &mut self.design.horizon,
            "terminal_weight" => &mut self.design.terminal_weight,
            "h_riccati" => &mut self.design.h_riccati,
            _ => return None,
        })
    }

    /// Adds `value` to the rate of the parameter named `name` (an FMI seed `dvKnown` for the
    /// known of that name); `false`, changing nothing, if `name` is not a parameter of the gain.
    pub fn seed(&mut self, name: &str, value: f64) -> bool {
        match self.parameter_mut(name) {
            Some(rate) => {
                *rate += value;
                true
            }
            None => false,
        }
    }

    /// The direction of the parameter named `name` alone, at rate 1.
    pub fn unit(name: &str) -> Option<ParameterDirection> {
        let mut direction = ParameterDirection::ZERO;
        direction.seed(name, 1.0).then_some(direction)
    }

    /// The name of the first parameter whose rate is not finite.
    fn first_non_finite(&self) -> Option<&'static str> {
        let mut copy = *self;
        SERVED_PARAMETERS
            .into_iter()
            .chain(GRID_PARAMETERS)
            .find(|name| {
                copy.parameter_mut(name)
                    .is_some_and(|rate| !rate.is_finite())
            })
    }
}

/// Why a sensitivity was not computed.
#[derive(Clone, Debug, PartialEq)]
pub enum SensitivityError {
    /// The design itself fails (a parameter outside its rule, a Riccati failure).
    Design(LqrError),
    /// The direction's rate for `parameter` is NaN or infinite.
    InvalidDirection { parameter: &'static str },
    /// The closed loop `A - B K` has an eigenvalue on the imaginary axis (real part
    /// `max_real_part`, zero up to rounding), so the Lyapunov equation of the Riccati equation's
    /// differential is singular: the gain has no derivative there (example 3, `q_x = 0`).
    SingularLyapunov { max_real_part: f64 },
    /// `parameter` changes the grid of the finite-horizon table, or switches between the
    /// constant gain and a table: the gain is piecewise in it, with no derivative.
    Piecewise { parameter: &'static str },
    /// A NaN or infinity appeared during `stage`.
    NonFinite { stage: &'static str },
}

impl fmt::Display for SensitivityError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SensitivityError::Design(err) => err.fmt(f),
            SensitivityError::InvalidDirection { parameter } => {
                write!(f, "the seed for {parameter} is not a finite number")
            }
            SensitivityError::SingularLyapunov { max_real_part } => write!(
                f,
                "the LQR gain has no derivative here: the closed loop A - B K has an eigenvalue \
                 on the imaginary axis (largest real part {max_real_part:.3e}), so the Lyapunov \
                 equation of the Riccati equation's differential is singular; this happens when \
                 a state is not weighted, e.g. q_x = 0 leaves the cart position free (an \
                 eigenvalue at 0): give q_x > 0"
            ),
            SensitivityError::Piecewise {
                parameter: "horizon",
            } => write!(
                f,
                "the LQR gain has no derivative with respect to horizon: horizon = 0 is the \
                 constant gain, a positive horizon a gain table whose number of points it sets \
                 (the gain is piecewise in horizon); derivatives are served with respect to M, \
                 m, l, I, g, c, b, q_x, q_x_dot, q_theta, q_theta_dot, r and terminal_weight"
            ),
            SensitivityError::Piecewise { parameter } => write!(
                f,
                "the LQR gain has no derivative with respect to {parameter}: it sets the grid \
                 of the finite-horizon gain table (the gain is piecewise in it); derivatives \
                 are served with respect to M, m, l, I, g, c, b, q_x, q_x_dot, q_theta, \
                 q_theta_dot, r and terminal_weight"
            ),
            SensitivityError::NonFinite { stage } => write!(
                f,
                "a non-finite value appeared in {stage} of the LQR gain's derivative; use less \
                 extreme parameters or weights"
            ),
        }
    }
}

impl std::error::Error for SensitivityError {}

impl From<LqrError> for SensitivityError {
    fn from(err: LqrError) -> Self {
        SensitivityError::Design(err)
    }
}

/// `(dA, dB, dQ, dr)` along `direction`, as an [`LqrProblem`] of derivatives (not a problem:
/// `dr` may be 0 or negative).
pub fn problem_tangent(plant: &CartPole, direction: &ParameterDirection) -> LqrProblem {
    let (a, b) = plant.linearise_tangent(&direction.plant);
    LqrProblem {
        a,
        b,
        q: Matrix4::from_diagonal(&Vector4::from(direction.design.q_diag)),
        r: direction.design.r,
    }
}

/// The derivative of [`LqrProblem::riccati_operator`] `A'P + PA - P B r^-1 B' P + Q` at `p`
/// along the problem's tangent `dproblem` and `dp`:
/// `dA'P + A'dP + dP A + P dA + dQ - (u v' + v u') / r + v v' dr / r^2`,
/// `v = P B`, `u = dP B + P dB`.
pub(crate) fn riccati_operator_tangent(
    problem: &LqrProblem,
    dproblem: &LqrProblem,
    p: &Matrix4<f64>,
    dp: &Matrix4<f64>,
) -> Matrix4<f64> {
    let v = p * problem.b;
    let u = dp * problem.b + p * dproblem.b;
    let linear = p * dproblem.a + dp * problem.a;
    let inverse_r = 1.0 / problem.r;
    let dr_term = dproblem.r * inverse_r * inverse_r;
    Matrix4::from_data(nalgebra::ArrayStorage(columns4(|i, j| {
        linear[(i, j)] + linear[(j, i)] + dproblem.q[(i, j)]
            - (u[i] * v[j] + v[i] * u[j]) * inverse_r
            + v[i] * v[j] * dr_term
    })))
}

/// `dK` of `K = r^-1 B' P`: `(dB' P + B' dP) / r - K dr / r`.
pub(crate) fn gain_tangent(
    problem: &LqrProblem,
    dproblem: &LqrProblem,
    p: &Matrix4<f64>,
    dp: &Matrix4<f64>,
) -> Gain {
    let k = p * problem.b / problem.r; // K' (P is symmetric)
    let dk = (p * dproblem.b + dp * problem.b) / problem.r - k * (dproblem.r / problem.r);
    array4(|j| dk[j])
}

/// The derivative of [`crate::physics::lqr::design_gain_schedule`]`(plant, design, t_start)`
/// along `direction`, as a schedule of `dK`: `Constant(dK)` for the infinite horizon
/// (differential of the algebraic Riccati equation), `Table` of `dK_i` on the same grid as the
/// gain table for a finite one (tangent of the backward sweep). The table's interpolation
/// weights do not depend on the parameters, so `gain_at(t)` of the result is `dK(t)`.
///
/// Refused (see [`SensitivityError`]): a design that fails; a closed loop with an eigenvalue on
/// the imaginary axis (infinite horizon); a rate for `horizon`, or for `h_riccati` with a
/// finite horizon (`terminal_weight` and `h_riccati` have no effect on a constant gain: rate 0).
pub fn gain_schedule_tangent(
    plant: &CartPole,
    design: &LqrDesign,
    t_start: f64,
    direction: &ParameterDirection,
) -> Result<GainSchedule, SensitivityError> {
    if let Some(parameter) = direction.first_non_finite() {
        return Err(SensitivityError::InvalidDirection { parameter });
    }
    if direction.design.horizon != 0.0 {
        return Err(SensitivityError::Piecewise {
            parameter: "horizon",
        });
    }
    // What `design_gain_schedule` checks, in the same order (so the same first error).
    plant.validate().map_err(LqrError::from)?;
    design.validate().map_err(LqrError::from)?;
    check_parameter("t_start", t_start, Rule::Finite).map_err(LqrError::from)?;
    if design.horizon == 0.0 {
        constant_gain_tangent(plant, design, direction).map(GainSchedule::Constant)
    } else {
        gain_table_tangent(plant, design, t_start, direction).map(GainSchedule::Table)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_name_every_parameter_once() {
        let mut all = ParameterDirection::ZERO;
        let names = SERVED_PARAMETERS.into_iter().chain(GRID_PARAMETERS);
        for (k, name) in names.enumerate() {
            assert!(all.seed(name, k as f64 + 1.0), "{name}");
        }
        let d = all.design;
        let p = all.plant;
        let fields = [
            p.cart_mass,
            p.pole_mass,
            p.pole_length,
            p.pole_inertia,
            p.gravity,
            p.pivot_friction,
            p.cart_friction,
            d.q_diag[0],
            d.q_diag[1],
            d.q_diag[2],
            d.q_diag[3],
            d.r,
            d.terminal_weight,
            d.horizon,
            d.h_riccati,
        ];
        assert_eq!(fields, std::array::from_fn(|k| k as f64 + 1.0));
        assert!(!all.seed("x_start", 1.0) && !all.seed("h", 1.0) && !all.seed("F", 1.0));
        assert_eq!(ParameterDirection::unit("K_x"), None);
        let mut nan = ParameterDirection::unit("q_theta").unwrap();
        nan.seed("b", f64::NAN);
        assert_eq!(nan.first_non_finite(), Some("b"));
    }

    #[test]
    fn the_riccati_operator_tangent_matches_central_differences() {
        // A general (non-structured) problem and symmetric P, dP: measured error 4.5e-11 relative
        // (tolerance 1e-7).
        let problem = LqrProblem {
            a: Matrix4::from_fn(|i, j| ((i * 4 + j) as f64 * 0.37).sin()),
            b: Vector4::new(0.3, -1.0, 0.5, 2.0),
            q: Matrix4::from_diagonal(&Vector4::new(1.0, 2.0, 0.5, 3.0)),
            r: 0.7,
        };
        let dproblem = LqrProblem {
            a: Matrix4::from_fn(|i, j| ((i + 2 * j) as f64 * 0.91).cos()),
            b: Vector4::new(-0.2, 0.1, 0.4, -0.6),
            q: Matrix4::from_diagonal(&Vector4::new(0.5, -1.0, 0.0, 2.0)),
            r: -0.3,
        };
        let sym = |m: Matrix4<f64>| (m + m.transpose()) * 0.5;
        let p = sym(Matrix4::from_fn(|i, j| 1.0 / (1.0 + i as f64 + j as f64)));
        let dp = sym(Matrix4::from_fn(|i, j| (i as f64 - j as f64 * 0.5).sin()));
        let at = |e: f64| {
            let moved = LqrProblem {
                a: problem.a + dproblem.a * e,
                b: problem.b + dproblem.b * e,
                q: problem.q + dproblem.q * e,
                r: problem.r + dproblem.r * e,
            };
            (moved.riccati_operator(&(p + dp * e)), moved)
        };
        let e = 1e-6;
        let ((plus, moved_plus), (minus, moved_minus)) = (at(e), at(-e));
        let fd = (plus - minus) / (2.0 * e);
        let exact = riccati_operator_tangent(&problem, &dproblem, &p, &dp);
        assert!((exact - fd).norm() < 1e-7 * fd.norm(), "{exact} vs {fd}");
        eprintln!(
            "Riccati operator tangent: {:e}",
            (exact - fd).norm() / fd.norm()
        );
        // And the gain's tangent.
        let k = |m: &LqrProblem, e: f64| (p + dp * e) * m.b / m.r;
        let fd = (k(&moved_plus, e) - k(&moved_minus, -e)) / (2.0 * e);
        let exact = gain_tangent(&problem, &dproblem, &p, &dp);
        for j in 0..4 {
            assert!(
                (exact[j] - fd[j]).abs() < 1e-7 * fd.norm(),
                "{exact:?} vs {fd}"
            );
        }
    }
}
