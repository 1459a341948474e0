//! The LQR closed loop's derivative at one instant: the control force `F = -K(t) (w - w_ref)`
//! and the accelerations of the plant pushed by `F + F_disturbance`, along a direction in
//! (parameters, state, reference, disturbance). With the gain's tangent from
//! [`crate::physics::sensitivity::gain_schedule_tangent`], these are the initial unknowns
//! `F`, `der(x_dot)`, `der(theta_dot)` of the closed-loop FMU differentiated by every known of
//! their `InitialUnknowns` entry (the state's direction is that of the `*_start` parameters).

use crate::physics::cartpole::{CartPole, State};
use crate::physics::cartpole_tangent::PlantDirection;
use crate::physics::lqr::GainSchedule;

/// Where the closed loop is differentiated.
#[derive(Clone, Copy, Debug)]
pub struct ClosedLoopPoint<'a> {
    pub plant: &'a CartPole,
    pub schedule: &'a GainSchedule,
    pub t: f64,
    pub w: State,
    pub w_ref: State,
    pub disturbance: f64,
}

/// The direction: `gain` is the schedule of `dK` along the parameter direction whose plant part
/// is `plant`; `w`, `w_ref`, `disturbance` are the rates of the state, the reference and the
/// disturbance force.
#[derive(Clone, Copy, Debug)]
pub struct ClosedLoopDirection<'a> {
    pub gain: &'a GainSchedule,
    pub plant: PlantDirection,
    pub w: State,
    pub w_ref: State,
    pub disturbance: f64,
}

/// `dF` and `d der(w)` (the disturbance is not part of `F`, it is added for the plant).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosedLoopTangent {
    pub force: f64,
    pub derivatives: State,
}

/// `dF = -dK(t) (w - w_ref) - K(t) (dw - dw_ref)` and the plant's tangent at `F + F_dist`.
pub fn closed_loop_tangent(
    point: &ClosedLoopPoint,
    direction: &ClosedLoopDirection,
) -> ClosedLoopTangent {
    let force = point.schedule.control(point.t, &point.w, &point.w_ref);
    let dforce = direction.gain.control(point.t, &point.w, &point.w_ref)
        + point
            .schedule
            .control(point.t, &direction.w, &direction.w_ref);
    let derivatives = point.plant.derivatives_tangent(
        (&point.w, force + point.disturbance),
        (&direction.w, dforce + direction.disturbance),
        &direction.plant,
    );
    ClosedLoopTangent {
        force: dforce,
        derivatives,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::cartpole_tangent::tests::{relative, step_for, PLANTS};
    use crate::physics::lqr::{design_gain_schedule, LqrDesign};
    use crate::physics::sensitivity::{
        gain_schedule_tangent, ParameterDirection, SERVED_PARAMETERS,
    };

    /// The closed loop's knowns, addressed by FMI name (the plant and design parameters are
    /// held as a direction-shaped value for that).
    #[derive(Clone, Copy)]
    struct Knowns {
        parameters: ParameterDirection,
        w: State,
        w_ref: State,
        disturbance: f64,
    }

    const STATE_NAMES: [&str; 4] = ["x_start", "x_dot_start", "theta_start", "theta_dot_start"];

    impl Knowns {
        fn value_mut(&mut self, name: &str) -> &mut f64 {
            if let Some(k) = STATE_NAMES.iter().position(|n| *n == name) {
                return &mut self.w[k];
            }
            match name {
                "x_ref" => &mut self.w_ref[0],
                "F_disturbance" => &mut self.disturbance,
                _ => self.parameters.parameter_mut(name).expect("a known"),
            }
        }

        /// `(F, der(w))` at `t`, computed as the FMU does: design, control law, plant.
        fn evaluate(&self, t: f64) -> (f64, State) {
            let ParameterDirection { plant, design } = self.parameters;
            let schedule = design_gain_schedule(&plant, &design, 0.0).expect("design");
            let force = schedule.control(t, &self.w, &self.w_ref);
            let mut dw = [0.0; 4];
            plant.derivatives(&self.w, force + self.disturbance, &mut dw);
            (force, dw)
        }
    }

    #[test]
    fn the_closed_loop_tangent_matches_central_differences() {
        // Two plants with friction (so every parameter can be stepped both ways), a constant gain
        // and a gain table read between its grid points. Measured: worst error 3.5e-9 relative
        // to max(|d|, 1) (tolerance 1e-6).
        let knowns = [
            Knowns {
                parameters: ParameterDirection {
                    plant: CartPole {
                        pivot_friction: 0.01,
                        cart_friction: 0.05,
                        ..PLANTS[0]
                    },
                    design: LqrDesign::PAPER_DEFAULT,
                },
                w: [-2.0, 2.0, 1.0, 0.0],
                w_ref: [0.0; 4],
                disturbance: 0.0,
            },
            Knowns {
                parameters: ParameterDirection {
                    plant: PLANTS[1],
                    design: LqrDesign {
                        q_diag: [2.0, 0.5, 10.0, 0.1],
                        r: 0.5,
                        horizon: 1.5,
                        terminal_weight: 0.7,
                        h_riccati: 0.01,
                    },
                },
                w: [0.3, -0.4, 0.2, 0.9],
                w_ref: [0.5, 0.0, 0.0, 0.0],
                disturbance: 0.8,
            },
        ];
        let mut names = SERVED_PARAMETERS.to_vec();
        names.extend(STATE_NAMES);
        names.extend(["x_ref", "F_disturbance"]);
        let t = 0.377; // between grid points of the table
        let mut worst: f64 = 0.0;
        for point in knowns {
            let schedule =
                design_gain_schedule(&point.parameters.plant, &point.parameters.design, 0.0)
                    .unwrap();
            for &name in &names {
                if name == "terminal_weight" && point.parameters.design.horizon == 0.0 {
                    continue; // no effect on a constant gain (and 0, its default, is its bound)
                }
                let mut direction = ParameterDirection::ZERO;
                let mut closed = ClosedLoopDirection {
                    gain: &GainSchedule::Constant([0.0; 4]),
                    plant: CartPole::ZERO,
                    w: [0.0; 4],
                    w_ref: [0.0; 4],
                    disturbance: 0.0,
                };
                let gain;
                if direction.seed(name, 1.0) {
                    gain = gain_schedule_tangent(
                        &point.parameters.plant,
                        &point.parameters.design,
                        0.0,
                        &direction,
                    )
                    .expect("differentiable");
                    closed.gain = &gain;
                    closed.plant = direction.plant;
                } else {
                    let mut unit = Knowns {
                        parameters: ParameterDirection::ZERO,
                        w: [0.0; 4],
                        w_ref: [0.0; 4],
                        disturbance: 0.0,
                    };
                    *unit.value_mut(name) = 1.0;
                    (closed.w, closed.w_ref, closed.disturbance) =
                        (unit.w, unit.w_ref, unit.disturbance);
                }
                let exact = closed_loop_tangent(
                    &ClosedLoopPoint {
                        plant: &point.parameters.plant,
                        schedule: &schedule,
                        t,
                        w: point.w,
                        w_ref: point.w_ref,
                        disturbance: point.disturbance,
                    },
                    &closed,
                );
                let mut plus = point;
                let e = step_for(*plus.value_mut(name));
                *plus.value_mut(name) += e;
                let mut minus = point;
                *minus.value_mut(name) -= e;
                let ((fp, dp), (fm, dm)) = (plus.evaluate(t), minus.evaluate(t));
                let fd_force = (fp - fm) / (2.0 * e);
                worst = worst.max(relative(exact.force, fd_force, 1.0));
                for i in 0..4 {
                    let fd = (dp[i] - dm[i]) / (2.0 * e);
                    worst = worst.max(relative(exact.derivatives[i], fd, 1.0));
                }
                assert!(worst < 1e-6, "{name}: {exact:?} vs F {fd_force}");
            }
        }
        eprintln!("closed loop tangent: worst relative error {worst:e}");
    }
}
