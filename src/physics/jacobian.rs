//! The analytic Jacobian of the nonlinear cart-pole, `∂der(w)/∂(w, F)` at any state, and the
//! gradient of its energy: what implicit solvers and directional derivatives need.

use crate::physics::cartpole::{CartPole, State};
use crate::physics::math;
use nalgebra::{Matrix4, Vector4};

impl CartPole {
    /// `(∂f/∂w, ∂f/∂F)` of `der(w) = f(w, F)` (see [`CartPole::derivatives`]).
    pub fn jacobian(&self, w: &State, force: f64) -> (Matrix4<f64>, Vector4<f64>) {
        let (m, l, g) = (self.pole_mass, self.pole_length, self.gravity);
        let (b, c) = (self.cart_friction, self.pivot_friction);
        let j = self.pole_inertia + m * l * l;
        let s_mass = self.cart_mass + m;
        let ml = m * l;
        let [_, x_dot, theta, theta_dot] = *w;
        let (sin, cos) = math::sin_cos(theta);
        // The generalised forces of docs/model.md, their partials in (x_dot, theta, theta_dot, F).
        let cart = force - b * x_dot + ml * theta_dot * theta_dot * sin;
        let pole = ml * g * sin - c * theta_dot;
        let d_cart = [
            -b,
            ml * theta_dot * theta_dot * cos,
            2.0 * ml * theta_dot * sin,
            1.0,
        ];
        let d_pole = [0.0, ml * g * cos, -c, 0.0];
        let d_cos = [0.0, -sin, 0.0, 0.0];
        let det = j * s_mass - ml * ml * cos * cos;
        let d_det = [0.0, 2.0 * ml * ml * cos * sin, 0.0, 0.0];
        let n_x = j * cart - ml * cos * pole;
        let n_th = s_mass * pole - ml * cos * cart;
        let mut a = Matrix4::zeros();
        let mut bf = Vector4::zeros();
        a[(0, 1)] = 1.0;
        a[(2, 3)] = 1.0;
        for k in 0..4 {
            let dn_x = j * d_cart[k] - ml * (d_cos[k] * pole + cos * d_pole[k]);
            let dn_th = s_mass * d_pole[k] - ml * (d_cos[k] * cart + cos * d_cart[k]);
            let dx_dd = (dn_x * det - n_x * d_det[k]) / (det * det);
            let dth_dd = (dn_th * det - n_th * d_det[k]) / (det * det);
            // k = 0, 1, 2 are the state components x_dot, theta, theta_dot; k = 3 is F.
            if k < 3 {
                a[(1, k + 1)] = dx_dd;
                a[(3, k + 1)] = dth_dd;
            } else {
                bf[1] = dx_dd;
                bf[3] = dth_dd;
            }
        }
        (a, bf)
    }

    /// `∂E/∂w` of [`CartPole::energy`].
    pub fn energy_gradient(&self, w: &State) -> [f64; 4] {
        let (m, l, g) = (self.pole_mass, self.pole_length, self.gravity);
        let j = self.pole_inertia + m * l * l;
        let [_, x_dot, theta, theta_dot] = *w;
        let (sin, cos) = math::sin_cos(theta);
        [
            0.0,
            (self.cart_mass + m) * x_dot + m * l * theta_dot * cos,
            -m * l * x_dot * theta_dot * sin - m * g * l * sin,
            m * l * x_dot * cos + j * theta_dot,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant() -> CartPole {
        CartPole {
            pivot_friction: 0.07,
            cart_friction: 0.3,
            ..CartPole::PAPER
        }
    }

    #[test]
    fn jacobian_matches_central_differences_away_from_upright() {
        let p = plant();
        for (w, force) in [
            ([0.3, -1.2, 0.8, 2.5], 1.7),
            ([0.0, 0.4, -2.9, -0.6], -3.0),
            ([1.0, 0.0, 0.0, 0.0], 0.0),
        ] {
            let (a, b) = p.jacobian(&w, force);
            let f = |w: &State, force: f64| {
                let mut dw = [0.0; 4];
                p.derivatives(w, force, &mut dw);
                dw
            };
            for k in 0..5 {
                let e = 1e-6;
                let (mut wp, mut wm, mut fp, mut fm) = (w, w, force, force);
                if k < 4 {
                    wp[k] += e;
                    wm[k] -= e;
                } else {
                    fp += e;
                    fm -= e;
                }
                let (dp, dm) = (f(&wp, fp), f(&wm, fm));
                for i in 0..4 {
                    let fd = (dp[i] - dm[i]) / (2.0 * e);
                    let analytic = if k < 4 { a[(i, k)] } else { b[i] };
                    assert!(
                        (fd - analytic).abs() < 1e-6 * analytic.abs().max(1.0),
                        "d f{i} / d{k} at {w:?}: {fd} vs {analytic}"
                    );
                }
            }
        }
    }

    #[test]
    fn jacobian_at_upright_is_the_linearisation() {
        let p = plant();
        let (a, b) = p.jacobian(&[0.0; 4], 0.0);
        let (a0, b0) = p.linearise();
        assert!((a - a0).norm() < 1e-12 && (b - b0).norm() < 1e-12);
    }

    #[test]
    fn energy_gradient_matches_central_differences() {
        let p = plant();
        let w = [0.2, -0.7, 1.1, 1.9];
        let grad = p.energy_gradient(&w);
        for k in 0..4 {
            let (mut wp, mut wm) = (w, w);
            wp[k] += 1e-6;
            wm[k] -= 1e-6;
            let fd = (p.energy(&wp) - p.energy(&wm)) / 2e-6;
            assert!((fd - grad[k]).abs() < 1e-6, "dE/dw{k}: {fd} vs {}", grad[k]);
        }
    }
}
