//! The cart-pole's formulas differentiated along a direction in parameter (and state, force)
//! space: the upright linearisation `A(p), B(p)`, the right-hand side and the energy. Each is
//! the formula of `cartpole.rs` evaluated on dual numbers (`dual.rs`) (forward mode, exact up to
//! rounding); the underflow guard `mul_or_zero` is left out, it changes values by 1e-300 at most.

use crate::physics::cartpole::{CartPole, State};
use crate::physics::dual::Dual;
use nalgebra::{Matrix4, Vector4};

/// A direction in the plant's parameter space: the rate of change of each parameter, held in
/// the fields of [`CartPole`] (`cart_mass` is `dM`, `pole_mass` is `dm`, ...).
pub type PlantDirection = CartPole;

/// The plant's quantities as dual numbers along a direction.
struct DualPlant {
    m: Dual,
    l: Dual,
    g: Dual,
    b: Dual,
    c: Dual,
    /// `J = I + m l^2`.
    j: Dual,
    /// `S = M + m`.
    s: Dual,
    /// `m l`.
    ml: Dual,
}

impl CartPole {
    /// Every parameter 0: no plant, but the zero direction of parameter space.
    pub const ZERO: CartPole = CartPole {
        cart_mass: 0.0,
        pole_mass: 0.0,
        pole_length: 0.0,
        pole_inertia: 0.0,
        gravity: 0.0,
        pivot_friction: 0.0,
        cart_friction: 0.0,
    };

    /// The direction that changes the parameter named `name` (its FMI name: `M`, `m`, `l`, `I`,
    /// `g`, `c`, `b`) at rate 1; `None` for any other name.
    pub fn unit_direction(name: &str) -> Option<PlantDirection> {
        let mut d = CartPole::ZERO;
        *d.parameter_mut(name)? = 1.0;
        Some(d)
    }

    /// The parameter named `name` (FMI name), mutable; `None` for any other name.
    pub fn parameter_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "M" => &mut self.cart_mass,
            "m" => &mut self.pole_mass,
            "l" => &mut self.pole_length,
            "I" => &mut self.pole_inertia,
            "g" => &mut self.gravity,
            "c" => &mut self.pivot_friction,
            "b" => &mut self.cart_friction,
            _ => return None,
        })
    }

    fn dual(&self, d: &PlantDirection) -> DualPlant {
        let m = Dual::new(self.pole_mass, d.pole_mass);
        let l = Dual::new(self.pole_length, d.pole_length);
        let inertia = Dual::new(self.pole_inertia, d.pole_inertia);
        DualPlant {
            m,
            l,
            g: Dual::new(self.gravity, d.gravity),
            b: Dual::new(self.cart_friction, d.cart_friction),
            c: Dual::new(self.pivot_friction, d.pivot_friction),
            j: inertia + m * l * l,
            s: Dual::new(self.cart_mass, d.cart_mass) + m,
            ml: m * l,
        }
    }

    /// `(dA, dB)`: the derivative of [`CartPole::linearise`] along the parameter direction `d`.
    pub fn linearise_tangent(&self, d: &PlantDirection) -> (Matrix4<f64>, Vector4<f64>) {
        let DualPlant {
            g, b, c, j, s, ml, ..
        } = self.dual(d);
        let p = s * j - ml * ml;
        let zero = Dual::constant(0.0);
        #[rustfmt::skip]
        let a = [
            [zero, zero,          zero,               zero],
            [zero, -j * b / p,    -ml * ml * g / p,   ml * c / p],
            [zero, zero,          zero,               zero], // the kinematic 1's are constant
            [zero, ml * b / p,    s * ml * g / p,     -s * c / p],
        ];
        let input = [zero, j / p, zero, -ml / p];
        (
            Matrix4::from_fn(|row, col| a[row][col].d),
            Vector4::from_fn(|row, _| input[row].d),
        )
    }

    /// The derivative of [`CartPole::derivatives`] at `(w, force)` along the state direction
    /// `dw`, the force direction `dforce` and the parameter direction `d`.
    pub fn derivatives_tangent(
        &self,
        (w, force): (&State, f64),
        (dw, dforce): (&State, f64),
        d: &PlantDirection,
    ) -> State {
        let DualPlant {
            g, b, c, j, s, ml, ..
        } = self.dual(d);
        let x_dot = Dual::new(w[1], dw[1]);
        let theta = Dual::new(w[2], dw[2]);
        let theta_dot = Dual::new(w[3], dw[3]);
        let (sin, cos) = Dual::sin_cos(theta);
        let det = j * s - ml * ml * cos * cos;
        let cart_side = Dual::new(force, dforce) - b * x_dot + ml * theta_dot * theta_dot * sin;
        let pole_side = ml * g * sin - c * theta_dot;
        [
            dw[1],
            ((j * cart_side - ml * cos * pole_side) / det).d,
            dw[3],
            ((s * pole_side - ml * cos * cart_side) / det).d,
        ]
    }

    /// The derivative of [`CartPole::energy`] at `w` along the state direction `dw` and the
    /// parameter direction `d` (the state part is [`CartPole::energy_gradient`] `· dw`).
    pub fn energy_tangent(&self, w: &State, dw: &State, d: &PlantDirection) -> f64 {
        let DualPlant { m, l, g, j, s, .. } = self.dual(d);
        let x_dot = Dual::new(w[1], dw[1]);
        let theta = Dual::new(w[2], dw[2]);
        let theta_dot = Dual::new(w[3], dw[3]);
        let (_, cos) = Dual::sin_cos(theta);
        let energy = s * x_dot * x_dot * 0.5
            + m * l * x_dot * theta_dot * cos
            + j * theta_dot * theta_dot * 0.5
            + m * g * l * cos;
        energy.d
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The FMI names of the plant's parameters, in the order of [`CartPole`]'s fields.
    pub(crate) const PLANT_NAMES: [&str; 7] = ["M", "m", "l", "I", "g", "c", "b"];

    /// Two operating points: the paper's plant, and another with both frictions.
    pub(crate) const PLANTS: [CartPole; 2] = [
        CartPole::PAPER,
        CartPole {
            cart_mass: 1.3,
            pole_mass: 0.35,
            pole_length: 0.55,
            pole_inertia: 0.012,
            gravity: 9.81,
            pivot_friction: 0.04,
            cart_friction: 0.2,
        },
    ];

    /// `plant` with the named parameter moved by `delta`.
    pub(crate) fn moved(plant: &CartPole, name: &str, delta: f64) -> CartPole {
        let mut moved = *plant;
        *moved.parameter_mut(name).expect("a plant parameter") += delta;
        moved
    }

    /// Central-difference step for a parameter of value `v`: 1e-5 relative (truncation error
    /// about 1e-10, rounding error about 1e-11 relative), 1e-5 absolute at 0 (the frictions'
    /// default).
    pub(crate) fn step_for(v: f64) -> f64 {
        if v == 0.0 {
            1e-5
        } else {
            1e-5 * v.abs()
        }
    }

    /// `|a - b| / max(|b|, floor)`, the measure every test here reports.
    pub(crate) fn relative(a: f64, b: f64, floor: f64) -> f64 {
        (a - b).abs() / b.abs().max(floor)
    }

    #[test]
    fn unit_directions_name_the_fields() {
        for name in PLANT_NAMES {
            let d = CartPole::unit_direction(name).expect(name);
            let fields = [
                d.cart_mass,
                d.pole_mass,
                d.pole_length,
                d.pole_inertia,
                d.gravity,
                d.pivot_friction,
                d.cart_friction,
            ];
            assert_eq!(fields.iter().sum::<f64>(), 1.0, "{name}");
            let index = PLANT_NAMES.iter().position(|n| *n == name).unwrap();
            assert_eq!(fields[index], 1.0, "{name}");
        }
        assert_eq!(CartPole::unit_direction("q_x"), None);
        assert_eq!(CartPole::unit_direction("h"), None);
    }

    #[test]
    fn linearisation_tangent_matches_central_differences() {
        // Measured: worst relative error 1.7e-10 (tolerance 1e-7).
        let mut worst: f64 = 0.0;
        for plant in PLANTS {
            let (a0, b0) = plant.linearise();
            let scale = a0.amax().max(b0.amax());
            for name in PLANT_NAMES {
                let e = step_for(*moved(&plant, name, 0.0).parameter_mut(name).unwrap());
                let (da, db) = plant.linearise_tangent(&CartPole::unit_direction(name).unwrap());
                let (ap, bp) = moved(&plant, name, e).linearise();
                let (am, bm) = moved(&plant, name, -e).linearise();
                let (fa, fb) = ((ap - am) / (2.0 * e), (bp - bm) / (2.0 * e));
                // Relative to the largest derivative along this direction (so that entries
                // that do not depend on the parameter are judged by the same scale).
                let floor = fa.amax().max(fb.amax()).max(1e-9 * scale);
                for k in 0..16 {
                    worst = worst.max(relative(da[k], fa[k], floor));
                }
                for k in 0..4 {
                    worst = worst.max(relative(db[k], fb[k], floor));
                }
            }
        }
        assert!(worst < 1e-7, "worst relative error {worst:e}");
        eprintln!("linearisation tangent: worst relative error {worst:e}");
        // With no friction, dA/dc and dA/db are not zero (the friction columns appear).
        let (da, _) = CartPole::PAPER.linearise_tangent(&CartPole::unit_direction("c").unwrap());
        assert!(da[(1, 3)] > 0.0 && da[(3, 3)] < 0.0);
    }

    #[test]
    fn rhs_and_energy_tangents_match_central_differences() {
        // Measured: worst relative error 2.8e-10 (tolerance 1e-7), over every parameter, state
        // component and the force, at two states of each plant.
        let states: [(State, f64); 2] =
            [([0.3, -1.2, 0.8, 2.5], 1.7), ([-2.0, 2.0, 1.0, 0.0], 0.0)];
        let rhs = |p: &CartPole, w: &State, f: f64| {
            let mut dw = [0.0; 4];
            p.derivatives(w, f, &mut dw);
            dw
        };
        let mut worst: f64 = 0.0;
        for plant in PLANTS {
            for (w, force) in states {
                for name in PLANT_NAMES {
                    let e = step_for(*moved(&plant, name, 0.0).parameter_mut(name).unwrap());
                    let d = CartPole::unit_direction(name).unwrap();
                    let (pp, pm) = (moved(&plant, name, e), moved(&plant, name, -e));
                    let exact = plant.derivatives_tangent((&w, force), (&[0.0; 4], 0.0), &d);
                    let (fp, fm) = (rhs(&pp, &w, force), rhs(&pm, &w, force));
                    for i in 0..4 {
                        let fd = (fp[i] - fm[i]) / (2.0 * e);
                        worst = worst.max(relative(exact[i], fd, 1e-3));
                    }
                    let de = plant.energy_tangent(&w, &[0.0; 4], &d);
                    let fd = (pp.energy(&w) - pm.energy(&w)) / (2.0 * e);
                    worst = worst.max(relative(de, fd, 1e-3));
                }
                // State and force directions: against the analytic Jacobian and energy gradient.
                let (a, bf) = plant.jacobian(&w, force);
                let grad = plant.energy_gradient(&w);
                for k in 0..5 {
                    let mut dw = [0.0; 4];
                    let df = if k < 4 { 0.0 } else { 1.0 };
                    if k < 4 {
                        dw[k] = 1.0;
                    }
                    let exact = plant.derivatives_tangent((&w, force), (&dw, df), &CartPole::ZERO);
                    for i in 0..4 {
                        let jac = if k < 4 { a[(i, k)] } else { bf[i] };
                        worst = worst.max(relative(exact[i], jac, 1.0));
                    }
                    if k < 4 {
                        let de = plant.energy_tangent(&w, &dw, &CartPole::ZERO);
                        worst = worst.max(relative(de, grad[k], 1.0));
                    }
                }
            }
        }
        assert!(worst < 1e-7, "worst relative error {worst:e}");
        eprintln!("right-hand side and energy tangents: worst relative error {worst:e}");
    }
}
