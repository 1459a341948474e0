//! The swing-up law's derivative at one instant along a direction in (plant, balancing gain,
//! law parameters, state, reference), with its discrete part (mode, sign) held: the partials
//! FMI 2.0 asks for, whose equations `v_unknown = h(v_known, v_rest)` hold the non-Real and
//! unchanged variables (`v_rest`: the mode, the sign) fixed. The saturation of the energy term
//! (`a_max`) and the actuator clamp (`F_max`) are continuous with a kink: the derivative is that
//! of the branch the value is computed on (on a bound, the unclamped one), the slope
//! [`SwingUpLaw::force_and_gradient`] uses too. Written on dual numbers: the law's own formulas,
//! evaluated once.

use crate::physics::cartpole::{CartPole, State};
use crate::physics::cartpole_tangent::PlantDirection;
use crate::physics::dual::Dual;
use crate::physics::lqr::Gain;
use crate::physics::swing_up::{wrap, Held, Mode, SwingUpLaw};

/// The rates of everything the law's force depends on. `law` holds the rates of the law's
/// parameters in their own fields (`law.k_energy` is `dk_energy`, ...); `gain` is `dK`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingUpDirection {
    pub plant: PlantDirection,
    pub gain: Gain,
    pub law: SwingUpLaw,
    pub w: State,
    pub x_ref: f64,
}

impl SwingUpLaw {
    /// No change of any parameter of the law.
    pub const ZERO: SwingUpLaw = SwingUpLaw {
        k_energy: 0.0,
        a_max: 0.0,
        k_x: 0.0,
        k_x_dot: 0.0,
        theta_catch: 0.0,
        theta_release: 0.0,
        force_max: 0.0,
    };

    /// The parameter named `name` (its FMI name), mutable; `None` for any other name.
    pub fn parameter_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "k_energy" => &mut self.k_energy,
            "a_max" => &mut self.a_max,
            "k_x" => &mut self.k_x,
            "k_x_dot" => &mut self.k_x_dot,
            "theta_catch" => &mut self.theta_catch,
            "theta_release" => &mut self.theta_release,
            "F_max" => &mut self.force_max,
            _ => return None,
        })
    }

    /// `dF` along `d` at `w` under `held` (the derivative of [`SwingUpLaw::force`]); the rates
    /// of `theta_catch` and `theta_release` play no part (they move only the held mode).
    pub fn force_tangent(
        &self,
        plant: &CartPole,
        (k, held): (&Gain, Held),
        (w, x_ref): (&State, f64),
        d: &SwingUpDirection,
    ) -> f64 {
        let w_ = duals(w, &d.w);
        let x_ref = Dual::new(x_ref, d.x_ref);
        let force = match held.mode {
            Mode::Balancing => {
                let deviation = [w_[0] - x_ref, w_[1], Dual::new(wrap(w[2]), d.w[2]), w_[3]];
                -(0..4).fold(Dual::constant(0.0), |sum, i| {
                    sum + Dual::new(k[i], d.gain[i]) * deviation[i]
                })
            }
            Mode::SwingingUp => self.swing_force_tangent(plant, held.sign, (&w_, x_ref), d),
        };
        clamp(force, Dual::new(self.force_max, d.law.force_max)).d
    }

    /// The dual of the unclamped swing force (`swing_force` in `swing_up.rs`).
    fn swing_force_tangent(
        &self,
        plant: &CartPole,
        sign: f64,
        (w, x_ref): (&[Dual; 4], Dual),
        d: &SwingUpDirection,
    ) -> Dual {
        let [x, x_dot, theta, theta_dot] = *w;
        let p = DualParameters::of(plant, &d.plant);
        let rate = |value: f64, rate: f64| Dual::new(value, rate);
        let (k_energy, a_max) = (
            rate(self.k_energy, d.law.k_energy),
            rate(self.a_max, d.law.a_max),
        );
        let (k_x, k_x_dot) = (rate(self.k_x, d.law.k_x), rate(self.k_x_dot, d.law.k_x_dot));
        let ml = p.m * p.l;
        let (sin, cos) = Dual::sin_cos(theta);
        let energy = swing_energy_dual(&p, theta, theta_dot);
        let pump = clamp(k_energy * energy * sign, a_max);
        let a = pump - k_x * (x - x_ref) - k_x_dot * x_dot;
        let inertia = p.cart_mass + p.m - ml * ml * cos * cos / p.j;
        let pole_side = ml * p.g * sin - p.c * theta_dot;
        let coupling = ml * cos / p.j * pole_side;
        let centripetal = ml * theta_dot * theta_dot * sin;
        inertia * a + coupling + p.b * x_dot - centripetal
    }
}

/// `dE_swing` along the plant's direction `d` and the state's `dw` (the derivative of
/// [`crate::physics::swing_up::swing_energy`]).
pub fn swing_energy_tangent(plant: &CartPole, w: &State, dw: &State, d: &PlantDirection) -> f64 {
    let w = duals(w, dw);
    swing_energy_dual(&DualParameters::of(plant, d), w[2], w[3]).d
}

/// The plant's parameters as dual numbers along a direction.
struct DualParameters {
    cart_mass: Dual,
    m: Dual,
    l: Dual,
    g: Dual,
    b: Dual,
    c: Dual,
    /// `J = I + m l^2`.
    j: Dual,
}

impl DualParameters {
    fn of(plant: &CartPole, d: &PlantDirection) -> Self {
        let m = Dual::new(plant.pole_mass, d.pole_mass);
        let l = Dual::new(plant.pole_length, d.pole_length);
        DualParameters {
            cart_mass: Dual::new(plant.cart_mass, d.cart_mass),
            m,
            l,
            g: Dual::new(plant.gravity, d.gravity),
            b: Dual::new(plant.cart_friction, d.cart_friction),
            c: Dual::new(plant.pivot_friction, d.pivot_friction),
            j: Dual::new(plant.pole_inertia, d.pole_inertia) + m * l * l,
        }
    }
}

fn swing_energy_dual(p: &DualParameters, theta: Dual, theta_dot: Dual) -> Dual {
    let (_, cos) = Dual::sin_cos(theta);
    p.j * theta_dot * theta_dot * 0.5 + p.m * p.g * p.l * (cos - Dual::constant(1.0))
}

fn duals(w: &State, dw: &State) -> [Dual; 4] {
    std::array::from_fn(|i| Dual::new(w[i], dw[i]))
}

/// `clamp(value, -bound, bound)` on the branch `clamp_with_slope` takes (inside on a bound).
fn clamp(value: Dual, bound: Dual) -> Dual {
    if value.v > bound.v {
        bound
    } else if value.v < -bound.v {
        -bound
    } else {
        value
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::swing_up::swing_energy;

    const FRICTION: CartPole = CartPole {
        pivot_friction: 0.05,
        cart_friction: 0.3,
        ..CartPole::PAPER
    };
    const GAIN: Gain = [-1.0, -1.933262, -20.68751, -3.949231];
    const PLANT_NAMES: [&str; 7] = ["M", "m", "l", "I", "g", "c", "b"];
    const LAW_NAMES: [&str; 7] = [
        "k_energy",
        "a_max",
        "k_x",
        "k_x_dot",
        "theta_catch",
        "theta_release",
        "F_max",
    ];

    /// The tangent's clamp takes the branch `clamp_with_slope` takes: the bound (and its
    /// derivative) strictly outside, the value (and its derivative) inside and on either bound.
    #[test]
    fn the_clamp_follows_the_value_inside_and_on_the_bounds() {
        let bound = Dual::new(2.0, 5.0);
        let cases = [
            (Dual::new(3.0, 1.0), Dual::new(2.0, 5.0)),
            (Dual::new(-3.0, 1.0), Dual::new(-2.0, -5.0)),
            (Dual::new(2.0, 1.0), Dual::new(2.0, 1.0)),
            (Dual::new(-2.0, 1.0), Dual::new(-2.0, 1.0)),
            (Dual::new(0.5, 1.0), Dual::new(0.5, 1.0)),
        ];
        for (value, expected) in cases {
            let clamped = clamp(value, bound);
            assert_eq!(
                (clamped.v, clamped.d),
                (expected.v, expected.d),
                "{value:?}"
            );
        }
    }

    /// Every rate at once (a direction over every parameter, state, gain and reference), against
    /// a central difference of the law's force and energy along it, in both modes and with the
    /// saturation and the clamp active. Measured: 1.7e-9 relative at most (tolerance 1e-7).
    #[test]
    fn the_tangent_matches_central_differences_along_every_direction() {
        let swinging = |sign| Held {
            mode: Mode::SwingingUp,
            sign,
        };
        let balancing = Held {
            mode: Mode::Balancing,
            sign: 1.0,
        };
        let saturated = SwingUpLaw {
            a_max: 0.5,
            ..SwingUpLaw::DEFAULT
        };
        let clamped = SwingUpLaw {
            force_max: 0.05,
            ..SwingUpLaw::DEFAULT
        };
        let cases = [
            (SwingUpLaw::DEFAULT, swinging(1.0), [0.3, -0.4, 2.5, 1.7]),
            (SwingUpLaw::DEFAULT, swinging(-1.0), [-0.2, 0.5, -2.0, 0.4]),
            (saturated, swinging(1.0), [0.3, -0.4, 2.5, 1.7]),
            (clamped, swinging(1.0), [0.3, -0.4, 2.5, 1.7]),
            (SwingUpLaw::DEFAULT, balancing, [0.1, -0.2, 0.05, 0.3]),
        ];
        let mut worst: f64 = 0.0;
        for (law, held, w) in cases {
            for unit in 0..(PLANT_NAMES.len() + LAW_NAMES.len() + 4 + 4 + 1) {
                let mut d = SwingUpDirection {
                    plant: CartPole::ZERO,
                    gain: [0.0; 4],
                    law: SwingUpLaw::ZERO,
                    w: [0.0; 4],
                    x_ref: 0.0,
                };
                let n = PLANT_NAMES.len();
                match unit {
                    i if i < n => *d.plant.parameter_mut(PLANT_NAMES[i]).unwrap() = 1.0,
                    i if i < 2 * n => *d.law.parameter_mut(LAW_NAMES[i - n]).unwrap() = 1.0,
                    i if i < 2 * n + 4 => d.gain[i - 2 * n] = 1.0,
                    i if i < 2 * n + 8 => d.w[i - 2 * n - 4] = 1.0,
                    _ => d.x_ref = 1.0,
                }
                let x_ref = 0.15;
                let at = |e: f64| {
                    let mut plant = FRICTION;
                    let mut moved = law;
                    let (mut dp, mut dl) = (d.plant, d.law);
                    for name in PLANT_NAMES {
                        *plant.parameter_mut(name).unwrap() += e * *dp.parameter_mut(name).unwrap();
                    }
                    for name in LAW_NAMES {
                        *moved.parameter_mut(name).unwrap() += e * *dl.parameter_mut(name).unwrap();
                    }
                    let k: Gain = std::array::from_fn(|i| GAIN[i] + e * d.gain[i]);
                    let w: State = std::array::from_fn(|i| w[i] + e * d.w[i]);
                    let force = moved.force(&plant, &k, held, &w, x_ref + e * d.x_ref);
                    (force, swing_energy(&plant, &w))
                };
                let e = 1e-6;
                let ((fp, ep), (fm, em)) = (at(e), at(-e));
                let exact = law.force_tangent(&FRICTION, (&GAIN, held), (&w, x_ref), &d);
                let fd = (fp - fm) / (2.0 * e);
                let error = (exact - fd).abs() / fd.abs().max(1.0);
                let energy = swing_energy_tangent(&FRICTION, &w, &d.w, &d.plant);
                let energy_fd = (ep - em) / (2.0 * e);
                worst = worst.max(error);
                assert!(error < 1e-7, "{unit} {held:?}: {exact} vs {fd}");
                assert!((energy - energy_fd).abs() < 1e-7 * energy_fd.abs().max(1.0));
            }
        }
        eprintln!("swing-up tangent: worst relative error {worst:e}");
    }
}
