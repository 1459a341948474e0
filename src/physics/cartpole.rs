//! The nonlinear cart-pole of `docs/model.md`: equations of motion, energy, linearisation, parameters.

use crate::physics::math;
use crate::physics::rk2::VectorField;
use nalgebra::{Matrix4, Vector4};
use std::fmt;

/// `w = [x, x_dot, theta, theta_dot]`; `theta = 0` is upright, `theta > 0` leans toward `+x`.
pub type State = [f64; 4];

/// Physical parameters (SI units). Field comments give the FMI variable names.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartPole {
    /// `M`: cart mass.
    pub cart_mass: f64,
    /// `m`: pendulum mass.
    pub pole_mass: f64,
    /// `l`: distance from the pivot to the pendulum's centre of mass.
    pub pole_length: f64,
    /// `I`: pendulum moment of inertia about its centre of mass.
    pub pole_inertia: f64,
    /// `g`: gravitational acceleration.
    pub gravity: f64,
    /// `c`: viscous friction at the pivot (torque `-c theta_dot`).
    pub pivot_friction: f64,
    /// `b`: viscous friction of the cart (force `-b x_dot`).
    pub cart_friction: f64,
}

impl CartPole {
    /// The paper's values (Table 1), frictionless.
    pub const PAPER: CartPole = CartPole {
        cart_mass: 0.5,
        pole_mass: 0.2,
        pole_length: 0.3,
        pole_inertia: 0.006,
        gravity: 10.0,
        pivot_friction: 0.0,
        cart_friction: 0.0,
    };

    /// Checks `M > 0, m > 0, l > 0, I >= 0, g >= 0, c >= 0, b >= 0`, all finite.
    /// These rules keep the mass matrix determinant `D(theta)` positive for every angle.
    pub fn validate(&self) -> Result<(), ParameterError> {
        check_parameter("M", self.cart_mass, Rule::Positive)?;
        check_parameter("m", self.pole_mass, Rule::Positive)?;
        check_parameter("l", self.pole_length, Rule::Positive)?;
        check_parameter("I", self.pole_inertia, Rule::NonNegative)?;
        check_parameter("g", self.gravity, Rule::NonNegative)?;
        check_parameter("c", self.pivot_friction, Rule::NonNegative)?;
        check_parameter("b", self.cart_friction, Rule::NonNegative)?;
        Ok(())
    }

    /// `J = I + m l^2`: pendulum inertia about the pivot.
    fn pivot_inertia(&self) -> f64 {
        self.pole_inertia + self.pole_mass * self.pole_length * self.pole_length
    }

    /// Right-hand side of the nonlinear plant (docs/model.md, eq. 5 solved for the accelerations),
    /// with the cart pushed by `force`. Writes into `dw`; never allocates.
    #[inline(always)]
    pub fn derivatives(&self, w: &State, force: f64, dw: &mut State) {
        let [_, x_dot, theta, theta_dot] = *w;
        let m = self.pole_mass;
        let l = self.pole_length;
        let j = self.pivot_inertia();
        let s = self.cart_mass + m;
        let (sin, cos) = math::sin_cos(theta);
        let ml = m * l;
        let det = j * s - ml * ml * cos * cos;
        // Generalised forces on the cart and on the pendulum, moved to the right-hand side.
        // The centripetal term is cubic in a small state: near the balanced equilibrium its exact
        // value drops below the normal range long before the state does (see `mul_or_zero`).
        let centripetal = mul_or_zero(mul_or_zero(ml * theta_dot, theta_dot), sin);
        let cart_side = force - self.cart_friction * x_dot + centripetal;
        let pole_side = ml * self.gravity * sin - self.pivot_friction * theta_dot;
        dw[0] = x_dot;
        dw[1] = (j * cart_side - ml * cos * pole_side) / det;
        dw[2] = theta_dot;
        dw[3] = (s * pole_side - ml * cos * cart_side) / det;
    }

    /// Total mechanical energy `E = 1/2 S x_d^2 + m l x_d th_d cos th + 1/2 J th_d^2 + m g l cos th`.
    pub fn energy(&self, w: &State) -> f64 {
        let [_, x_dot, theta, theta_dot] = *w;
        let m = self.pole_mass;
        let l = self.pole_length;
        let s = self.cart_mass + m;
        // Same operations in the same order as the plain formula; see `mul_or_zero`.
        mul_or_zero(0.5 * s * x_dot, x_dot)
            + mul_or_zero(m * l * x_dot, theta_dot) * math::cos(theta)
            + mul_or_zero(0.5 * self.pivot_inertia() * theta_dot, theta_dot)
            + m * self.gravity * l * math::cos(theta)
    }

    /// Whether [`CartPole::energy`] of `w` is finite, decided without the cosine where possible:
    /// each term of the energy is at most the term of `|1/2 S x_d^2| + |m l x_d th_d| +
    /// |1/2 J th_d^2| + |m g l|` (computed alike, `|cos| <= 1`, rounding is monotone), so when that
    /// sum is below `f64::MAX / 2` the energy cannot overflow. (Called after every RK2 substep.)
    #[inline]
    pub fn energy_is_finite(&self, w: &State) -> bool {
        let [_, x_dot, _, theta_dot] = *w;
        let m = self.pole_mass;
        let l = self.pole_length;
        let s = self.cart_mass + m;
        let bound = mul_or_zero(0.5 * s * x_dot, x_dot).abs()
            + mul_or_zero(m * l * x_dot, theta_dot).abs()
            + mul_or_zero(0.5 * self.pivot_inertia() * theta_dot, theta_dot).abs()
            + (m * self.gravity * l).abs();
        bound < f64::MAX / 2.0 || self.energy(w).is_finite()
    }

    /// Horizontal momentum `S x_d + m l cos(th) th_d`, conserved when `F = b = 0`.
    pub fn horizontal_momentum(&self, w: &State) -> f64 {
        let m = self.pole_mass;
        (self.cart_mass + m) * w[1] + m * self.pole_length * math::cos(w[2]) * w[3]
    }

    /// Analytic Jacobians `(A, B)` of [`CartPole::derivatives`] at `w = 0, F = 0` (docs/model.md,
    /// with both frictions; note the kinematic 1's are not divided by `p`, erratum 3).
    pub fn linearise(&self) -> (Matrix4<f64>, Vector4<f64>) {
        let m = self.pole_mass;
        let l = self.pole_length;
        let g = self.gravity;
        let b = self.cart_friction;
        let c = self.pivot_friction;
        let j = self.pivot_inertia();
        let s = self.cart_mass + m;
        let ml = m * l;
        let p = s * j - ml * ml;
        #[rustfmt::skip]
        let a = Matrix4::new(
            0.0, 1.0,         0.0,              0.0,
            0.0, -j * b / p,  -ml * ml * g / p, ml * c / p,
            0.0, 0.0,         0.0,              1.0,
            0.0, ml * b / p,  s * ml * g / p,   -s * c / p,
        );
        let input = Vector4::new(0.0, j / p, 0.0, -ml / p);
        (a, input)
    }
}

/// `a * b`, or 0 when the exact product is certainly below `f64::MIN_POSITIVE` (2.2e-308) in
/// magnitude, decided from the exponents alone, without performing the multiplication.
///
/// Why: a balanced state decays exponentially toward 0, and a product of several small state
/// components (the cubic centripetal term, the quadratic energy terms) underflows hundreds of
/// seconds before the state itself does. A multiplication whose result underflows costs the CPU a
/// slow path (measured here: the closed-loop step nearly 2x slower for as long as the cubic term
/// underflows, see BENCHMARKS.md, row 6). Flush-to-zero modes (MXCSR FTZ/DAZ) would fix it too,
/// but they change the importer's floating-point environment; this does not touch it.
///
/// Exactness: with `E(v)` the biased exponent field of `v`, `|v| < 2^(E(v) - 1022)` for every
/// finite `v` (subnormals and zero included, `E = 0`). So `E(a) + E(b) <= 1022` implies
/// `|a b| < 2^-1022 = f64::MIN_POSITIVE`, and then 0 differs from the rounded product by at most
/// `f64::MIN_POSITIVE`. Otherwise the result *is* `a * b`, bit for bit (infinities and NaN have
/// `E = 2047` and always take this branch, so they propagate as before).
#[inline(always)]
pub fn mul_or_zero(a: f64, b: f64) -> f64 {
    let exponent = |v: f64| ((v.to_bits() >> 52) & 0x7ff) as u32;
    if exponent(a) + exponent(b) <= 1022 {
        0.0
    } else {
        a * b
    }
}

/// The force on the cart as a function of time and state. A trait with `#[inline(always)]`
/// implementations rather than a closure, so that the whole right-hand side is inlined into the
/// RK2 step (twice per step) and the stage results stay in registers.
pub trait ForceLaw {
    fn force(&mut self, t: f64, w: &State) -> f64;
}

/// A constant force.
impl ForceLaw for f64 {
    #[inline(always)]
    fn force(&mut self, _t: f64, _w: &State) -> f64 {
        *self
    }
}

/// The cart-pole pushed by a [`ForceLaw`], as the vector field of an RK2 step.
pub struct DrivenCartPole<'a, L> {
    pub plant: &'a CartPole,
    pub force: L,
}

impl<L: ForceLaw> VectorField<4> for DrivenCartPole<'_, L> {
    #[inline(always)]
    fn eval(&mut self, t: f64, w: &State, dw: &mut State) {
        let force = self.force.force(t, w);
        self.plant.derivatives(w, force, dw);
    }
}

/// A rule a scalar parameter must satisfy; every rule also demands a finite value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// `value > 0` and finite.
    Positive,
    /// `value >= 0` and finite.
    NonNegative,
    /// Any finite value.
    Finite,
}

impl Rule {
    fn holds(self, value: f64) -> bool {
        value.is_finite()
            && match self {
                Rule::Positive => value > 0.0,
                Rule::NonNegative => value >= 0.0,
                Rule::Finite => true,
            }
    }

    /// The rule as printed after the parameter's name; "and finite" is added when that part failed.
    fn text(self, value: f64) -> &'static str {
        match (self, value.is_finite()) {
            (Rule::Positive, true) => "> 0",
            (Rule::Positive, false) => "> 0 and finite",
            (Rule::NonNegative, true) => ">= 0",
            (Rule::NonNegative, false) => ">= 0 and finite",
            (Rule::Finite, _) => "finite",
        }
    }
}

/// Checks one parameter; the error carries its (FMI variable) name, the rule and the value.
pub fn check_parameter(name: &'static str, value: f64, rule: Rule) -> Result<(), ParameterError> {
    if rule.holds(value) {
        Ok(())
    } else {
        Err(ParameterError {
            parameter: name,
            rule: rule.text(value),
            value,
        })
    }
}

/// A parameter outside its valid range. `rule` is written without the name, e.g. `"> 0"`.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterError {
    pub parameter: &'static str,
    pub rule: &'static str,
    pub value: f64,
}

impl fmt::Display for ParameterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.rule == "finite" {
            write!(
                f,
                "invalid parameter {} = {}: the rule is that {} is finite",
                self.parameter,
                crate::text::Number(self.value),
                self.parameter
            )
        } else {
            write!(
                f,
                "invalid parameter {} = {}: the rule is {} {}",
                self.parameter,
                crate::text::Number(self.value),
                self.parameter,
                self.rule
            )
        }
    }
}

impl std::error::Error for ParameterError {}

#[cfg(test)]
mod tests {
    use super::*;

    const FRICTION: CartPole = CartPole {
        pivot_friction: 0.1,
        cart_friction: 0.1,
        ..CartPole::PAPER
    };

    /// Deterministic pseudo-random numbers in [lo, hi) (xorshift64*), so tests need no crate.
    struct Random(u64);
    impl Random {
        fn next(&mut self, lo: f64, hi: f64) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
            lo + (hi - lo) * (bits as f64 / (1u64 << 53) as f64)
        }
        fn state(&mut self) -> State {
            [
                self.next(-2.0, 2.0),
                self.next(-3.0, 3.0),
                self.next(-3.2, 3.2),
                self.next(-5.0, 5.0),
            ]
        }
    }

    fn rhs(plant: &CartPole, w: &State, force: f64) -> State {
        let mut dw = [0.0; 4];
        plant.derivatives(w, force, &mut dw);
        dw
    }

    fn assert_close(actual: f64, expected: f64, rel: f64, what: &str) {
        let tol = rel * expected.abs().max(1e-12);
        assert!(
            (actual - expected).abs() <= tol,
            "{what}: {actual} vs {expected} (tolerance {tol})"
        );
    }

    /// Central finite differences of `derivatives` at w = 0, F = 0.
    fn jacobian_fd(plant: &CartPole) -> (Matrix4<f64>, Vector4<f64>) {
        let eps = 1e-6;
        let mut a = Matrix4::zeros();
        for col in 0..4 {
            let mut plus = [0.0; 4];
            let mut minus = [0.0; 4];
            plus[col] = eps;
            minus[col] = -eps;
            let (fp, fm) = (rhs(plant, &plus, 0.0), rhs(plant, &minus, 0.0));
            for row in 0..4 {
                a[(row, col)] = (fp[row] - fm[row]) / (2.0 * eps);
            }
        }
        let (fp, fm) = (rhs(plant, &[0.0; 4], eps), rhs(plant, &[0.0; 4], -eps));
        let b = Vector4::from_fn(|row, _| (fp[row] - fm[row]) / (2.0 * eps));
        (a, b)
    }

    #[test]
    fn linearisation_equals_finite_difference_jacobian() {
        for plant in [CartPole::PAPER, FRICTION] {
            let (a, b) = plant.linearise();
            let (a_fd, b_fd) = jacobian_fd(&plant);
            for row in 0..4 {
                for col in 0..4 {
                    let (x, y) = (a[(row, col)], a_fd[(row, col)]);
                    assert!(
                        (x - y).abs() <= 1e-6 * x.abs().max(1.0),
                        "A[{row}][{col}] = {x}, finite differences {y} ({plant:?})"
                    );
                }
                assert!((b[row] - b_fd[row]).abs() <= 1e-6 * b[row].abs().max(1.0));
            }
        }
        // The friction entries are really there (erratum 3: -J b / p was missing in the paper).
        let (a, _) = FRICTION.linearise();
        assert!(a[(1, 1)] < 0.0 && a[(3, 1)] > 0.0 && a[(1, 3)] > 0.0 && a[(3, 3)] < 0.0);
        assert_eq!((a[(0, 1)], a[(2, 3)]), (1.0, 1.0));
    }

    #[test]
    fn accelerations_satisfy_the_lagrange_equations() {
        // docs/model.md's first two lines, evaluated with the accelerations from `derivatives`,
        // at states far from upright; a missing cos(theta) on the force (erratum 1) fails here.
        let mut random = Random(0x1234_5678_9abc_def1);
        for plant in [CartPole::PAPER, FRICTION] {
            let (big_m, m, l, i) = (
                plant.cart_mass,
                plant.pole_mass,
                plant.pole_length,
                plant.pole_inertia,
            );
            let (g, c, b) = (plant.gravity, plant.pivot_friction, plant.cart_friction);
            for _ in 0..200 {
                let w = random.state();
                let force = random.next(-20.0, 20.0);
                let [_, x_d, th, th_d] = w;
                let [_, x_dd, _, th_dd] = rhs(&plant, &w, force);
                let cart = (big_m + m) * x_dd + m * l * th.cos() * th_dd
                    - m * l * th_d * th_d * th.sin()
                    - (force - b * x_d);
                let pole = (i + m * l * l) * th_dd + m * l * th.cos() * x_dd + c * th_d
                    - m * g * l * th.sin();
                assert!(
                    cart.abs() < 1e-11 && pole.abs() < 1e-11,
                    "{cart} {pole} at {w:?}"
                );
            }
        }
        // With the force alone at theta = 1 rad: th_dd must scale with cos(theta).
        let plant = CartPole {
            gravity: 0.0,
            ..CartPole::PAPER
        };
        let w = [0.0, 0.0, 1.0, 0.0];
        let (with_force, without) = (rhs(&plant, &w, 1.0), rhs(&plant, &w, 0.0));
        let (m, l, j, s) = (0.2, 0.3, 0.006 + 0.2 * 0.09, 0.7);
        let det = j * s - (m * l * 1f64.cos()).powi(2);
        assert_close(
            with_force[3] - without[3],
            -m * l * 1f64.cos() / det,
            1e-12,
            "dth_dd/dF",
        );
    }

    #[test]
    fn paper_linearisation_values() {
        let (a, b) = CartPole::PAPER.linearise();
        assert_close(a[(1, 2)], -2.727273, 1e-6, "A[1][2]");
        assert_close(a[(3, 2)], 31.818182, 1e-6, "A[3][2]");
        assert_close(b[1], 1.818182, 1e-6, "B[1]");
        assert_close(b[3], -4.545455, 1e-6, "B[3]");
        assert_eq!((b[0], b[2]), (0.0, 0.0));
        let mut eig: Vec<f64> = a
            .complex_eigenvalues()
            .iter()
            .map(|z| {
                assert!(z.im.abs() < 1e-9);
                z.re
            })
            .collect();
        eig.sort_by(f64::total_cmp);
        assert_close(eig[0], -5.640761, 1e-6, "eigenvalue");
        assert!(eig[1].abs() < 1e-9 && eig[2].abs() < 1e-9);
        assert_close(eig[3], 5.640761, 1e-6, "eigenvalue");
    }

    #[test]
    fn energy_balance_along_the_vector_field() {
        // dE/dt = grad E . dw must equal F x_d - b x_d^2 - c th_d^2 at arbitrary states.
        let mut random = Random(42);
        for _ in 0..300 {
            let plant = CartPole {
                pivot_friction: random.next(0.0, 0.5),
                cart_friction: random.next(0.0, 0.5),
                ..CartPole::PAPER
            };
            let (m, l, g) = (plant.pole_mass, plant.pole_length, plant.gravity);
            let (s, j) = (plant.cart_mass + m, plant.pole_inertia + m * l * l);
            let w = random.state();
            let force = random.next(-10.0, 10.0);
            let [_, x_d, th, th_d] = w;
            let dw = rhs(&plant, &w, force);
            let grad = [
                0.0,
                s * x_d + m * l * th_d * th.cos(),
                -m * l * x_d * th_d * th.sin() - m * g * l * th.sin(),
                m * l * x_d * th.cos() + j * th_d,
            ];
            let de_dt: f64 = (0..4).map(|k| grad[k] * dw[k]).sum();
            let power =
                force * x_d - plant.cart_friction * x_d * x_d - plant.pivot_friction * th_d * th_d;
            assert!(
                (de_dt - power).abs() < 1e-11 * (1.0 + power.abs()),
                "{de_dt} vs {power}"
            );
            // The gradient above is that of `energy` (checked by central differences).
            for k in 0..4 {
                let (mut wp, mut wm) = (w, w);
                wp[k] += 1e-6;
                wm[k] -= 1e-6;
                let fd = (plant.energy(&wp) - plant.energy(&wm)) / 2e-6;
                assert!((fd - grad[k]).abs() < 1e-7 * (1.0 + grad[k].abs()));
            }
        }
    }

    #[test]
    fn horizontal_momentum_is_conserved_without_force_and_cart_friction() {
        let mut random = Random(7);
        let plant = CartPole {
            pivot_friction: 0.3,
            ..CartPole::PAPER
        };
        for _ in 0..300 {
            let w = random.state();
            let [_, _, th, th_d] = w;
            let [_, x_dd, _, th_dd] = rhs(&plant, &w, 0.0);
            let (m, l, s) = (
                plant.pole_mass,
                plant.pole_length,
                plant.cart_mass + plant.pole_mass,
            );
            let dp_dt = s * x_dd + m * l * th.cos() * th_dd - m * l * th.sin() * th_d * th_d;
            assert!(dp_dt.abs() < 1e-11, "{dp_dt}");
        }
        // ... and it is not with cart friction (so the check above can fail).
        let sticky = CartPole {
            cart_friction: 0.3,
            ..plant
        };
        let w = [0.0, 1.0, 0.2, 0.0];
        let [_, x_dd, _, th_dd] = rhs(&sticky, &w, 0.0);
        let dp_dt = 0.7 * x_dd + 0.06 * 0.2f64.cos() * th_dd;
        assert!((dp_dt + 0.3).abs() < 1e-12);
        assert_eq!(
            plant.horizontal_momentum(&[0.0, 2.0, 0.0, 1.0]),
            0.7 * 2.0 + 0.06
        );
        let tilted = plant.horizontal_momentum(&[0.0, 2.0, 0.5, 3.0]);
        assert!((tilted - (0.7 * 2.0 + 0.06 * 0.5f64.cos() * 3.0)).abs() < 1e-15);
    }

    #[test]
    fn validate_names_every_bad_parameter() {
        assert_eq!(CartPole::PAPER.validate(), Ok(()));
        assert_eq!(
            CartPole {
                pole_inertia: 0.0,
                gravity: 0.0,
                ..FRICTION
            }
            .validate(),
            Ok(())
        );
        type Setter = fn(&mut CartPole, f64);
        let cases: [(&str, Setter, f64); 7] = [
            ("M", |p, v| p.cart_mass = v, 0.0),
            ("m", |p, v| p.pole_mass = v, 0.0),
            ("l", |p, v| p.pole_length = v, 0.0),
            ("I", |p, v| p.pole_inertia = v, -1e-9),
            ("g", |p, v| p.gravity = v, -9.81),
            ("c", |p, v| p.pivot_friction = v, -0.1),
            ("b", |p, v| p.cart_friction = v, -0.1),
        ];
        for (name, set, bad) in cases {
            for value in [bad, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut plant = CartPole::PAPER;
                set(&mut plant, value);
                let err = plant.validate().expect_err(name);
                assert_eq!(err.parameter, name);
                let text = err.to_string();
                assert!(
                    text.starts_with(&format!("invalid parameter {name} = ")),
                    "{text}"
                );
                assert!(text.contains(&format!("the rule is {name} ")), "{text}");
            }
        }
        let err = CartPole {
            cart_mass: -1.0,
            ..CartPole::PAPER
        }
        .validate()
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "invalid parameter M = -1: the rule is M > 0"
        );
        let err = check_parameter("q_x", f64::NAN, Rule::NonNegative).unwrap_err();
        assert_eq!(
            err.to_string(),
            "invalid parameter q_x = NaN: the rule is q_x >= 0 and finite"
        );
        let err = check_parameter("h", 0.0, Rule::Positive).unwrap_err();
        assert_eq!(
            err.to_string(),
            "invalid parameter h = 0: the rule is h > 0"
        );
        let err = check_parameter("x0", f64::INFINITY, Rule::Finite).unwrap_err();
        assert_eq!(
            err.to_string(),
            "invalid parameter x0 = inf: the rule is that x0 is finite"
        );
        assert_eq!(check_parameter("x0", -3.0, Rule::Finite), Ok(()));
    }

    #[test]
    fn mul_or_zero_is_the_product_unless_that_is_below_the_normal_range() {
        let mut random = Random(0x5eed_f00d);
        let mut flushed = 0;
        for _ in 0..200_000 {
            // Magnitudes from 1e-330 (subnormal) to 1e10, both signs.
            let pick = |r: &mut Random| {
                let v = 10f64.powf(r.next(-330.0, 10.0));
                if r.next(0.0, 1.0) < 0.5 {
                    -v
                } else {
                    v
                }
            };
            let (a, b) = (pick(&mut random), pick(&mut random));
            let (guarded, plain) = (mul_or_zero(a, b), a * b);
            if plain.abs() > f64::MIN_POSITIVE {
                assert_eq!(guarded.to_bits(), plain.to_bits(), "{a:e} * {b:e}");
            } else {
                assert!(
                    (guarded - plain).abs() <= f64::MIN_POSITIVE,
                    "{a:e} * {b:e}"
                );
                flushed += usize::from(guarded == 0.0 && plain != 0.0);
            }
        }
        assert!(flushed > 1000, "the underflow range was not exercised");
        // The cases that matter for the cart-pole: a cubic of a state near 1e-110 underflows.
        assert_eq!(mul_or_zero(mul_or_zero(0.06 * 1e-110, 1e-110), 1e-110), 0.0);
        assert_eq!(mul_or_zero(1e-200, 1e-100), 1e-200 * 1e-100);
        for special in [0.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 1e-320] {
            for other in [0.0, 1.0, 1e-300, f64::INFINITY, f64::NAN] {
                let (guarded, plain) = (mul_or_zero(special, other), special * other);
                assert!(
                    guarded.to_bits() == plain.to_bits()
                        || (guarded == 0.0 && plain.abs() < f64::MIN_POSITIVE),
                    "{special} * {other}: {guarded} vs {plain}"
                );
            }
        }
    }

    /// The right-hand side and the energy exactly as docs/model.md writes them, without the underflow
    /// guard.
    fn plain_rhs_and_energy(plant: &CartPole, w: &State, force: f64) -> (State, f64) {
        let [_, x_dot, theta, theta_dot] = *w;
        let m = plant.pole_mass;
        let l = plant.pole_length;
        let j = plant.pole_inertia + m * l * l;
        let s = plant.cart_mass + m;
        let (sin, cos) = math::sin_cos(theta);
        let ml = m * l;
        let det = j * s - ml * ml * cos * cos;
        let cart_side = force - plant.cart_friction * x_dot + ml * theta_dot * theta_dot * sin;
        let pole_side = ml * plant.gravity * sin - plant.pivot_friction * theta_dot;
        let dw = [
            x_dot,
            (j * cart_side - ml * cos * pole_side) / det,
            theta_dot,
            (s * pole_side - ml * cos * cart_side) / det,
        ];
        let energy = 0.5 * s * x_dot * x_dot
            + m * l * x_dot * theta_dot * math::cos(theta)
            + 0.5 * j * theta_dot * theta_dot
            + m * plant.gravity * l * math::cos(theta);
        (dw, energy)
    }

    #[test]
    fn the_underflow_guard_changes_nothing_above_1e_300() {
        let mut random = Random(99);
        for plant in [CartPole::PAPER, FRICTION] {
            // Ordinary states: bit for bit the plain formulas.
            for _ in 0..2000 {
                let w = random.state();
                let force = random.next(-20.0, 20.0);
                let (dw, energy) = plain_rhs_and_energy(&plant, &w, force);
                assert_eq!(rhs(&plant, &w, force), dw, "{w:?}");
                assert_eq!(plant.energy(&w).to_bits(), energy.to_bits(), "{w:?}");
            }
            // States decaying toward rest, scaled from 1 down to 1e-320: at most 1e-300 apart.
            for exponent in 0..=320 {
                let scale = 10f64.powi(-exponent);
                let w = random.state().map(|v| v * scale);
                let force = -w.iter().sum::<f64>();
                let (dw, energy) = plain_rhs_and_energy(&plant, &w, force);
                let guarded = rhs(&plant, &w, force);
                for i in 0..4 {
                    assert!(
                        (guarded[i] - dw[i]).abs() <= 1e-300 * (1.0 + dw[i].abs()),
                        "{w:?}: {guarded:?} vs {dw:?}"
                    );
                }
                assert!((plant.energy(&w) - energy).abs() <= 1e-300 * energy.abs());
            }
        }
    }

    /// `energy_is_finite` equals the energy's finiteness for each case, and the cases have more
    /// than 10 000 of each answer.
    fn assert_energy_is_finite_agrees(cases: impl Iterator<Item = (CartPole, State)>) {
        let (mut finite, mut overflowing) = (0, 0);
        for (plant, w) in cases {
            let exact = plant.energy(&w).is_finite();
            assert_eq!(plant.energy_is_finite(&w), exact, "{plant:?} {w:?}");
            if exact {
                finite += 1;
            } else {
                overflowing += 1;
            }
        }
        assert!(
            finite > 10_000 && overflowing > 10_000,
            "{finite} / {overflowing}"
        );
    }

    /// `energy_is_finite` against the energy near the overflow threshold, where the bound
    /// decides: each term of the energy (the kinetic ones and `m g l`, up to 0.99 f64::MAX each)
    /// finite and their sum either side of f64::MAX, any sign of the cross term, upright, hanging
    /// or any angle.
    #[test]
    fn energy_is_finite_agrees_with_the_energy_where_the_terms_near_overflow() {
        let mut random = Random(0x0b0a_4d11);
        assert_energy_is_finite_agrees((0..100_000).map(|_| {
            let fraction = |r: &mut Random| {
                if r.next(0.0, 1.0) < 0.2 {
                    0.0
                } else {
                    r.next(0.01, 0.99)
                }
            };
            let (a, c, d) = (
                fraction(&mut random),
                fraction(&mut random),
                fraction(&mut random),
            );
            let pole_length = 10f64.powf(random.next(-2.0, 1.0));
            let mut plant = CartPole {
                cart_mass: 10f64.powf(random.next(-3.0, 3.0)),
                pole_mass: 10f64.powf(random.next(-3.0, 3.0)),
                pole_length,
                pole_inertia: 0.0,
                ..CartPole::PAPER
            };
            if d > 0.0 {
                plant.pole_mass = d * f64::MAX / (plant.gravity * pole_length);
            }
            let s = plant.cart_mass + plant.pole_mass;
            let j = plant.pivot_inertia();
            let sign = |r: &mut Random| if r.next(0.0, 1.0) < 0.5 { -1.0 } else { 1.0 };
            let x_dot = sign(&mut random) * (a * f64::MAX).sqrt() * (2.0 / s).sqrt();
            let theta_dot = sign(&mut random) * (c * f64::MAX).sqrt() * (2.0 / j).sqrt();
            let theta = match random.next(0.0, 3.0) as u32 {
                0 => 0.0,
                1 => std::f64::consts::PI,
                _ => random.next(-10.0, 10.0),
            };
            let w = [0.0, x_dot, theta, theta_dot];
            (plant, w)
        }));
    }

    #[test]
    fn energy_is_finite_agrees_with_the_energy() {
        let mut random = Random(0x0e4e_4691);
        assert_energy_is_finite_agrees((0..100_000).map(|_| {
            // Velocities from 1e-10 to 1e200 (the energy overflows beyond about 1e154), masses
            // up to 1e120, any angle.
            let magnitude = |r: &mut Random, hi: f64| {
                let v = 10f64.powf(r.next(-10.0, hi));
                if r.next(0.0, 1.0) < 0.5 {
                    -v
                } else {
                    v
                }
            };
            let plant = CartPole {
                cart_mass: magnitude(&mut random, 120.0).abs(),
                pole_mass: magnitude(&mut random, 120.0).abs(),
                ..CartPole::PAPER
            };
            let w = [
                0.0,
                magnitude(&mut random, 200.0),
                random.next(-10.0, 10.0),
                magnitude(&mut random, 200.0),
            ];
            (plant, w)
        }));
    }
}
