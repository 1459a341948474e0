//! Swing-up by energy control (Åström and Furuta, "Swinging up a pendulum by energy control",
//! Automatica 2000) with a switch to the LQR near upright: docs/model.md, "Swing-up".
//!
//! The law has a discrete part, held between updates: the mode (swinging up or balancing, with
//! hysteresis) and the sign `s` of `theta_dot cos(theta)`, whose flips make the force jump.
//! Everything else (energy, saturation, force, clamp) is a continuous function of the state.

use crate::physics::cartpole::{check_parameter, CartPole, ForceLaw, ParameterError, Rule, State};
use crate::physics::lqr::{Gain, LqrDesign};
use crate::physics::math;
use std::f64::consts::{PI, TAU};

/// The swing-up's design parameters (FMI names in the field comments).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingUpLaw {
    /// `k_energy`: gain of the energy term, (m/s^2)/J.
    pub k_energy: f64,
    /// `a_max`: bound of the energy term's cart acceleration.
    pub a_max: f64,
    /// `k_x`: centring gain on `x - x_ref` while swinging, 1/s^2.
    pub k_x: f64,
    /// `k_x_dot`: centring gain on `x_dot` while swinging, 1/s.
    pub k_x_dot: f64,
    /// `theta_catch`: swinging turns to balancing when `|wrap(theta)|` drops below it.
    pub theta_catch: f64,
    /// `theta_release`: balancing turns back to swinging when `|wrap(theta)|` exceeds it.
    pub theta_release: f64,
    /// `F_max`: the actuator's limit, in both modes.
    pub force_max: f64,
}

/// The controller's mode: the value of the FMI Integer `mode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    SwingingUp = 0,
    Balancing = 1,
}

impl Mode {
    /// The mode of an FMI `mode` value (an FMU state's), `None` for any other number.
    pub fn of_integer(value: i32) -> Option<Mode> {
        match value {
            0 => Some(Mode::SwingingUp),
            1 => Some(Mode::Balancing),
            _ => None,
        }
    }
}

/// The discrete part of the law, held between updates (events in Model Exchange, the start of
/// each RK2 substep in Co-Simulation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Held {
    pub mode: Mode,
    /// The sign `s` of `theta_dot cos(theta)`, -1 or +1 ([`pump_sign`]).
    pub sign: f64,
}

impl Held {
    /// The discrete part of a model as numbers for its FMU state, beside its `mode` variable:
    /// `[1, s]` once initialized, `[0, 1]` before (when the start rule applies).
    pub fn to_numbers(held: Option<Held>) -> [f64; 2] {
        match held {
            Some(held) => [1.0, held.sign],
            None => [0.0, 1.0],
        }
    }

    /// The inverse of [`Held::to_numbers`] with the model's `mode` value. A number no discrete
    /// part gives comes back as a different one, which the FMI layer refuses.
    pub fn from_numbers(numbers: &[f64], mode: i32) -> Option<Held> {
        let (&initialized, &sign) = (numbers.first()?, numbers.get(1)?);
        (initialized != 0.0).then_some(Held {
            mode: Mode::of_integer(mode).unwrap_or(Mode::SwingingUp),
            sign: if sign < 0.0 { -1.0 } else { 1.0 },
        })
    }
}

/// The balancing LQR: the infinite-horizon design of these weights.
pub fn infinite_horizon_lqr(q_diag: [f64; 4], r: f64) -> LqrDesign {
    LqrDesign {
        q_diag,
        r,
        ..LqrDesign::PAPER_DEFAULT
    }
}

/// `theta - 2 pi round(theta / (2 pi))`: the angle from upright in `[-pi, pi]`. The state itself
/// is never wrapped; the law and the classification look at this.
#[inline(always)]
pub fn wrap(theta: f64) -> f64 {
    theta - TAU * (theta / TAU).round()
}

/// `s`: -1 if `theta_dot cos(theta) < 0`, else +1 (so 0 and -0.0 give +1, and the pendulum
/// hanging at rest starts to swing; `f64::signum` would give -1 for -0.0).
#[inline(always)]
pub fn pump_sign(w: &State) -> f64 {
    if w[3] * math::cos(w[2]) < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// `E_swing = 1/2 J theta_dot^2 + m g l (cos(theta) - 1)`: the pendulum's energy relative to
/// upright rest in the cart's frame (0 upright at rest, `-2 m g l` hanging at rest).
#[inline(always)]
pub fn swing_energy(plant: &CartPole, w: &State) -> f64 {
    let (m, l) = (plant.pole_mass, plant.pole_length);
    let j = plant.pole_inertia + m * l * l;
    0.5 * j * w[3] * w[3] + m * plant.gravity * l * (math::cos(w[2]) - 1.0)
}

/// [`swing_energy`] and its gradient in `w`.
pub fn swing_energy_gradient(plant: &CartPole, w: &State) -> (f64, [f64; 4]) {
    let (m, l) = (plant.pole_mass, plant.pole_length);
    let j = plant.pole_inertia + m * l * l;
    let gradient = [0.0, 0.0, -m * plant.gravity * l * math::sin(w[2]), j * w[3]];
    (swing_energy(plant, w), gradient)
}

/// `clamp(value, -bound, bound)` and its derivative factor (1 inside, 0 where it clamps).
#[inline(always)]
fn clamp_with_slope(value: f64, bound: f64) -> (f64, f64) {
    if value > bound {
        (bound, 0.0)
    } else if value < -bound {
        (-bound, 0.0)
    } else {
        (value, 1.0)
    }
}

impl SwingUpLaw {
    /// The set of docs/model.md, "Swing-up".
    pub const DEFAULT: SwingUpLaw = SwingUpLaw {
        k_energy: 5.0,
        a_max: 8.0,
        k_x: 0.5,
        k_x_dot: 1.0,
        theta_catch: 0.3,
        theta_release: 0.6,
        force_max: 10.0,
    };

    /// `k_energy, a_max, k_x, k_x_dot >= 0`, `0 < theta_catch < theta_release < pi`,
    /// `F_max > 0`, all finite. (A release angle of pi or more would never release, and the
    /// balancing force would jump where the wrapped angle does.)
    pub fn validate(&self) -> Result<(), ParameterError> {
        check_parameter("k_energy", self.k_energy, Rule::NonNegative)?;
        check_parameter("a_max", self.a_max, Rule::NonNegative)?;
        check_parameter("k_x", self.k_x, Rule::NonNegative)?;
        check_parameter("k_x_dot", self.k_x_dot, Rule::NonNegative)?;
        check_parameter("theta_catch", self.theta_catch, Rule::Positive)?;
        check_parameter("theta_release", self.theta_release, Rule::Positive)?;
        check_parameter("F_max", self.force_max, Rule::Positive)?;
        let above = |parameter, rule, value, ok: bool| {
            ok.then_some(()).ok_or(ParameterError {
                parameter,
                rule,
                value,
            })
        };
        above(
            "theta_release",
            "> theta_catch",
            self.theta_release,
            self.theta_release > self.theta_catch,
        )?;
        above(
            "theta_release",
            "< pi",
            self.theta_release,
            self.theta_release < PI,
        )
    }

    /// The mode at the start: balancing iff `|wrap(theta0)| < theta_catch`.
    pub fn start_mode(&self, theta: f64) -> Mode {
        if wrap(theta).abs() < self.theta_catch {
            Mode::Balancing
        } else {
            Mode::SwingingUp
        }
    }

    /// The mode after `mode` at angle `theta`: caught below `theta_catch`, released above
    /// `theta_release`, otherwise kept (hysteresis).
    pub fn next_mode(&self, mode: Mode, theta: f64) -> Mode {
        let angle = wrap(theta).abs();
        match mode {
            Mode::SwingingUp if angle < self.theta_catch => Mode::Balancing,
            Mode::Balancing if angle > self.theta_release => Mode::SwingingUp,
            kept => kept,
        }
    }

    /// The discrete part at the start of a run from `w`.
    pub fn start(&self, w: &State) -> Held {
        Held {
            mode: self.start_mode(w[2]),
            sign: pump_sign(w),
        }
    }

    /// The discrete part updated at `w` (an event, or the start of a substep).
    pub fn update(&self, held: Held, w: &State) -> Held {
        Held {
            mode: self.next_mode(held.mode, w[2]),
            sign: pump_sign(w),
        }
    }

    /// The event indicators at `w` under `held`: `|wrap(theta)| - theta_catch`,
    /// `|wrap(theta)| - theta_release` and, while swinging, `theta_dot cos(theta)` (1 while
    /// balancing, where the sign plays no part: no events from a pendulum at rest upright).
    pub fn indicators(&self, held: Held, w: &State) -> [f64; 3] {
        let angle = wrap(w[2]).abs();
        let pump = match held.mode {
            Mode::SwingingUp => w[3] * math::cos(w[2]),
            Mode::Balancing => 1.0,
        };
        [angle - self.theta_catch, angle - self.theta_release, pump]
    }

    /// The control force at `w` under `held`, with the balancing gain `k` (`F = -K (w~ -
    /// w_ref)`) and the cart reference `x_ref`, clamped to `[-F_max, F_max]`.
    #[inline(always)]
    pub fn force(&self, plant: &CartPole, k: &Gain, held: Held, w: &State, x_ref: f64) -> f64 {
        self.force_and_gradient(plant, k, held, w, x_ref).0
    }

    /// [`SwingUpLaw::force`] and its partial derivatives with respect to `(x, x_dot, theta,
    /// theta_dot, x_ref)` for the held discrete part (0 where a bound is active).
    #[inline(always)]
    pub fn force_and_gradient(
        &self,
        plant: &CartPole,
        k: &Gain,
        held: Held,
        w: &State,
        x_ref: f64,
    ) -> (f64, [f64; 5]) {
        let (force, gradient) = match held.mode {
            Mode::Balancing => {
                let deviation = [w[0] - x_ref, w[1], wrap(w[2]), w[3]];
                let force = -(k[0] * deviation[0]
                    + k[1] * deviation[1]
                    + k[2] * deviation[2]
                    + k[3] * deviation[3]);
                (force, [-k[0], -k[1], -k[2], -k[3], k[0]])
            }
            Mode::SwingingUp => self.swing_force(plant, held.sign, w, x_ref),
        };
        let (clamped, slope) = clamp_with_slope(force, self.force_max);
        (clamped, gradient.map(|d| d * slope))
    }

    /// The unclamped force that gives the cart exactly the acceleration
    /// `a = sat_{a_max}(k_energy E_swing s) - k_x (x - x_ref) - k_x_dot x_dot`, and its gradient.
    ///
    /// Eliminating `theta_dd` from the plant's two equations: `F = (S - (m l cos)^2 / J) a +
    /// (m l cos / J)(m g l sin - c theta_dot) + b x_dot - m l theta_dot^2 sin`.
    #[inline(always)]
    fn swing_force(&self, plant: &CartPole, sign: f64, w: &State, x_ref: f64) -> (f64, [f64; 5]) {
        let [x, x_dot, theta, theta_dot] = *w;
        let (m, l, g) = (plant.pole_mass, plant.pole_length, plant.gravity);
        let (b, c) = (plant.cart_friction, plant.pivot_friction);
        let j = plant.pole_inertia + m * l * l;
        let ml = m * l;
        let (sin, cos) = math::sin_cos(theta);
        // The energy term, saturated, and its partials in theta and theta_dot.
        let energy = 0.5 * j * theta_dot * theta_dot + m * g * l * (cos - 1.0);
        let (pump, pump_slope) = clamp_with_slope(self.k_energy * energy * sign, self.a_max);
        let pump_gain = self.k_energy * sign * pump_slope;
        let d_pump = [-pump_gain * m * g * l * sin, pump_gain * j * theta_dot];
        let a = pump - self.k_x * (x - x_ref) - self.k_x_dot * x_dot;
        // F = inertia(theta) a + coupling(theta, theta_dot) + b x_dot - centripetal.
        let inertia = plant.cart_mass + m - ml * ml * cos * cos / j;
        let d_inertia = 2.0 * ml * ml * cos * sin / j;
        let pole_side = ml * g * sin - c * theta_dot;
        let coupling = ml * cos / j * pole_side;
        let d_coupling_theta = ml / j * (-sin * pole_side + cos * ml * g * cos);
        let d_coupling_theta_dot = -ml * cos / j * c;
        let centripetal = ml * theta_dot * theta_dot * sin;
        let force = inertia * a + coupling + b * x_dot - centripetal;
        let gradient = [
            -inertia * self.k_x,
            -inertia * self.k_x_dot + b,
            inertia * d_pump[0] + d_inertia * a + d_coupling_theta
                - ml * theta_dot * theta_dot * cos,
            inertia * d_pump[1] + d_coupling_theta_dot - 2.0 * ml * theta_dot * sin,
            inertia * self.k_x,
        ];
        (force, gradient)
    }
}

/// The closed loop's force inside one RK2 substep: the law with its discrete part held, plus a
/// disturbance force.
pub struct SwingUpFeedback<'a> {
    pub plant: &'a CartPole,
    pub law: &'a SwingUpLaw,
    pub gain: Gain,
    pub held: Held,
    pub x_ref: f64,
    pub disturbance: f64,
}

impl ForceLaw for SwingUpFeedback<'_> {
    #[inline(always)]
    fn force(&mut self, _t: f64, w: &State) -> f64 {
        self.law
            .force(self.plant, &self.gain, self.held, w, self.x_ref)
            + self.disturbance
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAIN: Gain = [-1.0, -1.933262, -20.68751, -3.949231];
    const FRICTION: CartPole = CartPole {
        pivot_friction: 0.05,
        cart_friction: 0.3,
        ..CartPole::PAPER
    };

    fn swinging(sign: f64) -> Held {
        Held {
            mode: Mode::SwingingUp,
            sign,
        }
    }

    #[test]
    fn wrap_and_sign_follow_the_conventions() {
        assert_eq!(wrap(0.25), 0.25);
        assert!((wrap(TAU + 0.25) - 0.25).abs() < 1e-15);
        assert!((wrap(-TAU - 0.25) + 0.25).abs() < 1e-15);
        assert!((wrap(PI).abs() - PI).abs() < 1e-15);
        // Hanging at rest (theta_dot = -0.0 too) pumps with s = +1.
        assert_eq!(pump_sign(&[0.0, 0.0, PI, 0.0]), 1.0);
        assert_eq!(pump_sign(&[0.0, 0.0, PI, -0.0]), 1.0);
        assert_eq!(pump_sign(&[0.0, 0.0, PI, 0.5]), -1.0);
        assert_eq!(pump_sign(&[0.0, 0.0, 0.1, 0.5]), 1.0);
    }

    /// The FMI `mode` numbers and the held part's FMU-state numbers, both ways: every held part
    /// comes back as itself, "not initialized" as `None`, and numbers no held part gives as a
    /// valid held part (a sign of +-1, a mode that exists).
    #[test]
    fn the_mode_and_the_held_part_round_trip_through_their_numbers() {
        assert_eq!(Mode::of_integer(0), Some(Mode::SwingingUp));
        assert_eq!(Mode::of_integer(1), Some(Mode::Balancing));
        for other in [-1, 2, i32::MIN, i32::MAX] {
            assert_eq!(Mode::of_integer(other), None, "{other}");
        }
        for mode in [Mode::SwingingUp, Mode::Balancing] {
            for sign in [-1.0, 1.0] {
                let held = Held { mode, sign };
                let numbers = Held::to_numbers(Some(held));
                assert_eq!(numbers, [1.0, sign]);
                assert_eq!(Held::from_numbers(&numbers, mode as i32), Some(held));
            }
        }
        assert_eq!(Held::to_numbers(None), [0.0, 1.0]);
        assert_eq!(Held::from_numbers(&[0.0, 1.0], 1), None);
        assert_eq!(Held::from_numbers(&[1.0], 1), None);
        assert_eq!(Held::from_numbers(&[], 1), None);
        for (sign, held_sign) in [(-0.5, -1.0), (0.0, 1.0), (-0.0, 1.0), (3.0, 1.0)] {
            let held = Held::from_numbers(&[2.0, sign], 7).expect("initialized");
            assert_eq!(
                (held.mode, held.sign),
                (Mode::SwingingUp, held_sign),
                "{sign}"
            );
        }
    }

    #[test]
    fn the_energy_is_zero_upright_and_minus_two_mgl_hanging() {
        let plant = CartPole::PAPER;
        assert_eq!(swing_energy(&plant, &[1.0, 2.0, 0.0, 0.0]), 0.0);
        assert!((swing_energy(&plant, &[0.0, 0.0, PI, 0.0]) + 1.2).abs() < 1e-15);
    }

    #[test]
    fn the_swing_energy_gradient_matches_central_differences() {
        let plant = FRICTION;
        for w in [
            [0.2, -0.7, 1.1, 1.9],
            [0.0, 0.0, PI, 0.0],
            [-1.0, 0.3, -2.5, -0.8],
        ] {
            let (energy, gradient) = swing_energy_gradient(&plant, &w);
            assert_eq!(energy, swing_energy(&plant, &w));
            for k in 0..4 {
                let (mut wp, mut wm) = (w, w);
                wp[k] += 1e-6;
                wm[k] -= 1e-6;
                let fd = (swing_energy(&plant, &wp) - swing_energy(&plant, &wm)) / 2e-6;
                // Central differences of these smooth terms are good to about 1e-10 here.
                assert!(
                    (fd - gradient[k]).abs() < 1e-8,
                    "dE/dw{k} at {w:?}: {fd} vs {}",
                    gradient[k]
                );
            }
        }
    }

    /// The held sign is that of the third event indicator while swinging, so an event fires
    /// exactly where the sign the law uses changes: down to products that underflow to +-0.
    #[test]
    fn the_pump_sign_is_the_sign_of_its_event_indicator() {
        let law = SwingUpLaw::DEFAULT;
        let swinging = swinging(1.0);
        for theta in [0.0, 0.4, 1.2, PI / 2.0, 2.0, PI, -1.0, 4.0] {
            for theta_dot in [-3.0, -1e-300, -5e-324, -0.0, 0.0, 5e-324, 1e-300, 2.0] {
                let w = [0.0, 0.0, theta, theta_dot];
                let indicator = law.indicators(swinging, &w)[2];
                let expected = if indicator < 0.0 { -1.0 } else { 1.0 };
                assert_eq!(pump_sign(&w), expected, "{w:?}: indicator {indicator:e}");
            }
        }
    }

    /// The clamp and its slope: the value and 1 inside and on the bounds, the bound and 0
    /// beyond them.
    #[test]
    fn the_clamp_keeps_the_value_on_its_bounds() {
        assert_eq!(clamp_with_slope(0.5, 2.0), (0.5, 1.0));
        assert_eq!(clamp_with_slope(2.0, 2.0), (2.0, 1.0));
        assert_eq!(clamp_with_slope(-2.0, 2.0), (-2.0, 1.0));
        assert_eq!(clamp_with_slope(2.5, 2.0), (2.0, 0.0));
        assert_eq!(clamp_with_slope(-2.5, 2.0), (-2.0, 0.0));
    }

    /// The closed loop's force inside a substep is the law's, with its discrete part held, plus
    /// the disturbance.
    #[test]
    fn the_feedback_is_the_law_plus_the_disturbance() {
        let law = SwingUpLaw::DEFAULT;
        let w = [0.3, -0.4, 2.5, 1.7];
        for held in [swinging(1.0), swinging(-1.0)] {
            let mut feedback = SwingUpFeedback {
                plant: &FRICTION,
                law: &law,
                gain: GAIN,
                held,
                x_ref: 0.2,
                disturbance: 2.5,
            };
            let law_force = law.force(&FRICTION, &GAIN, held, &w, 0.2);
            assert!(law_force.abs() > 0.1);
            assert_eq!(feedback.force(7.0, &w), law_force + 2.5);
        }
    }

    /// The balancing design is the infinite-horizon LQR of the weights given.
    #[test]
    fn the_balancing_design_has_the_weights_given_and_no_horizon() {
        let design = infinite_horizon_lqr([2.0, 3.0, 4.0, 5.0], 0.7);
        assert_eq!((design.q_diag, design.r), ([2.0, 3.0, 4.0, 5.0], 0.7));
        assert_eq!(design.horizon, 0.0);
    }

    #[test]
    fn modes_switch_with_hysteresis() {
        let law = SwingUpLaw::DEFAULT;
        assert_eq!(law.start_mode(0.29), Mode::Balancing);
        assert_eq!(law.start_mode(TAU + 0.29), Mode::Balancing);
        assert_eq!(law.start_mode(0.31), Mode::SwingingUp);
        assert_eq!(law.next_mode(Mode::SwingingUp, 0.4), Mode::SwingingUp);
        assert_eq!(law.next_mode(Mode::Balancing, 0.4), Mode::Balancing);
        assert_eq!(law.next_mode(Mode::Balancing, -0.61), Mode::SwingingUp);
        assert_eq!(law.next_mode(Mode::SwingingUp, -TAU + 0.2), Mode::Balancing);
        // On the angles themselves nothing changes: caught below theta_catch, released above
        // theta_release.
        for catch in [law.theta_catch, -law.theta_catch] {
            assert_eq!(law.start_mode(catch), Mode::SwingingUp);
            assert_eq!(law.next_mode(Mode::SwingingUp, catch), Mode::SwingingUp);
        }
        for release in [law.theta_release, -law.theta_release] {
            assert_eq!(law.next_mode(Mode::Balancing, release), Mode::Balancing);
        }
    }

    #[test]
    fn invalid_laws_are_refused_by_name() {
        let bad = |law: SwingUpLaw| law.validate().map_err(|e| e.to_string());
        assert_eq!(bad(SwingUpLaw::DEFAULT), Ok(()));
        let err = bad(SwingUpLaw {
            theta_release: 0.2,
            ..SwingUpLaw::DEFAULT
        });
        assert!(
            err.as_ref()
                .is_err_and(|e| e.contains("theta_release > theta_catch")),
            "{err:?}"
        );
        assert!(bad(SwingUpLaw {
            theta_release: 3.5,
            ..SwingUpLaw::DEFAULT
        })
        .is_err_and(|e| e.contains("< pi")));
        // The bounds themselves are refused: 0 < theta_catch < theta_release < pi.
        assert!(bad(SwingUpLaw {
            theta_release: SwingUpLaw::DEFAULT.theta_catch,
            ..SwingUpLaw::DEFAULT
        })
        .is_err_and(|e| e.contains("theta_release > theta_catch")));
        assert!(bad(SwingUpLaw {
            theta_release: PI,
            ..SwingUpLaw::DEFAULT
        })
        .is_err_and(|e| e.contains("< pi")));
        assert!(bad(SwingUpLaw {
            force_max: 0.0,
            ..SwingUpLaw::DEFAULT
        })
        .is_err_and(|e| e.contains("F_max")));
        assert!(bad(SwingUpLaw {
            k_energy: f64::NAN,
            ..SwingUpLaw::DEFAULT
        })
        .is_err());
    }

    /// The swing force gives the cart exactly the wanted acceleration (before the clamp).
    #[test]
    fn the_swing_force_realises_the_wanted_acceleration() {
        let law = SwingUpLaw {
            force_max: 1e9,
            a_max: 1e9,
            ..SwingUpLaw::DEFAULT
        };
        for plant in [CartPole::PAPER, FRICTION] {
            for w in [[0.3, -0.4, 2.5, 1.7], [-1.0, 0.2, -0.7, -3.0]] {
                let held = law.start(&w);
                let force = law.force(&plant, &GAIN, held, &w, 0.2);
                let mut dw = [0.0; 4];
                plant.derivatives(&w, force, &mut dw);
                let wanted = law.k_energy * swing_energy(&plant, &w) * held.sign
                    - law.k_x * (w[0] - 0.2)
                    - law.k_x_dot * w[1];
                assert!((dw[1] - wanted).abs() < 1e-12, "{} vs {wanted}", dw[1]);
            }
        }
    }

    /// The gradient against central differences, in both modes and with active bounds.
    #[test]
    fn the_gradient_matches_central_differences() {
        let cases = [
            (SwingUpLaw::DEFAULT, swinging(1.0), [0.3, -0.4, 2.5, 1.7]),
            (SwingUpLaw::DEFAULT, swinging(-1.0), [-0.2, 0.5, -2.0, 0.4]),
            (
                SwingUpLaw {
                    a_max: 0.5,
                    ..SwingUpLaw::DEFAULT
                },
                swinging(1.0),
                [0.3, -0.4, 2.5, 1.7],
            ),
            (
                SwingUpLaw::DEFAULT,
                Held {
                    mode: Mode::Balancing,
                    sign: 1.0,
                },
                [0.1, -0.2, TAU + 0.05, 0.3],
            ),
            // No gain of 1 (the default k_x_dot is), so that no factor drops out.
            (
                SwingUpLaw {
                    k_energy: 3.0,
                    k_x: 0.7,
                    k_x_dot: 1.3,
                    ..SwingUpLaw::DEFAULT
                },
                swinging(-1.0),
                [0.4, 0.9, 1.9, -1.1],
            ),
        ];
        for (law, held, w) in cases {
            let x_ref = 0.15;
            let (_, gradient) = law.force_and_gradient(&FRICTION, &GAIN, held, &w, x_ref);
            for (i, exact) in gradient.iter().enumerate() {
                let e = 1e-6;
                let at = |d: f64| {
                    let (mut w, mut r) = (w, x_ref);
                    if i < 4 {
                        w[i] += d;
                    } else {
                        r += d;
                    }
                    law.force(&FRICTION, &GAIN, held, &w, r)
                };
                let fd = (at(e) - at(-e)) / (2.0 * e);
                assert!(
                    (exact - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                    "{i}: {exact} vs {fd}"
                );
            }
        }
        // Clamped: no slope.
        let law = SwingUpLaw {
            force_max: 0.01,
            ..SwingUpLaw::DEFAULT
        };
        let (force, gradient) =
            law.force_and_gradient(&FRICTION, &GAIN, swinging(1.0), &[0.3, -0.4, 2.5, 1.7], 0.0);
        assert_eq!(force.abs(), 0.01);
        assert_eq!(gradient, [0.0; 5]);
    }

    #[test]
    fn indicators_cross_zero_where_the_discrete_part_changes() {
        let law = SwingUpLaw::DEFAULT;
        let w = [0.0, 0.0, 0.3, 2.0];
        let z = law.indicators(swinging(1.0), &w);
        assert!(z[0].abs() < 1e-15 && (z[1] + 0.3).abs() < 1e-15);
        assert!((z[2] - 2.0 * 0.3f64.cos()).abs() < 1e-15);
        let balancing = Held {
            mode: Mode::Balancing,
            sign: 1.0,
        };
        assert_eq!(law.indicators(balancing, &w)[2], 1.0);
    }
}
