//! `LqrController`: the LQR state feedback alone, for co-simulation with any plant.
//!
//! `F = -K(t) (w - w_ref)` is computed from the inputs when it is read: after `fmi2DoStep(t, H)`
//! that is the value at t + H for the inputs held over the step (MODEL.md, co-simulation semantics).

use super::{vr, Values, INFO};
use crate::fmi2::{Model, ModelInfo, StepOutcome};
use crate::models::{cart_pole_of, controller_state_hooks, lqr_design_of, state_of, GainCache};

#[derive(Default)]
pub struct LqrController {
    values: Values,
    start_time: f64,
    time: f64,
    gain: GainCache,
}

impl Model for LqrController {
    fn info(&self) -> &'static ModelInfo {
        &INFO
    }

    fn get_real(&mut self, r: u32) -> Result<f64, String> {
        if matches!(
            r,
            vr::F | vr::K_x | vr::K_x_dot | vr::K_theta | vr::K_theta_dot
        ) {
            let v = &mut self.values;
            let schedule =
                self.gain
                    .schedule(&cart_pole_of!(v), &lqr_design_of!(v), self.start_time)?;
            [v.K_x, v.K_x_dot, v.K_theta, v.K_theta_dot] = schedule.gain_at(self.time);
            v.F = schedule.control(self.time, &state_of!(v), &[v.x_ref, 0.0, 0.0, 0.0]);
        }
        self.values
            .get(r)
            .ok_or_else(|| format!("unknown value reference {r}"))
    }

    fn set_real(&mut self, r: u32, value: f64) {
        self.gain.values_changed();
        self.values.set(r, value);
    }

    fn set_start_time(&mut self, start_time: f64) {
        self.gain.values_changed();
        self.start_time = start_time;
        self.time = start_time; // a finite horizon starts here
    }

    fn set_time(&mut self, time: f64) {
        self.time = time;
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        let v = &self.values;
        self.gain
            .schedule(&cart_pole_of!(v), &lqr_design_of!(v), self.start_time)
            .map(|_| ())
    }

    fn do_step(&mut self, time: f64, step: f64) -> Result<StepOutcome, String> {
        self.time = time + step;
        Ok(match self.gain.beyond_horizon_warning(self.time) {
            Some(warning) => StepOutcome::CompletedWithWarning(warning),
            None => StepOutcome::Completed,
        })
    }

    controller_state_hooks!();

    fn partial_derivative(&mut self, unknown: u32, known: u32) -> Result<f64, String> {
        let v = &self.values;
        let schedule =
            self.gain
                .schedule(&cart_pole_of!(v), &lqr_design_of!(v), self.start_time)?;
        if known == vr::time {
            let dk = schedule.gain_slope(self.time);
            return Ok(match unknown {
                vr::F => {
                    schedule.control_slope(self.time, &state_of!(v), &[v.x_ref, 0.0, 0.0, 0.0])
                }
                vr::K_x => dk[0],
                vr::K_x_dot => dk[1],
                vr::K_theta => dk[2],
                vr::K_theta_dot => dk[3],
                _ => 0.0,
            });
        }
        if unknown != vr::F {
            return Ok(0.0); // the gains depend on time and parameters only
        }
        let k = schedule.gain_at(self.time);
        // F = -K (w - w_ref), w_ref = [x_ref, 0, 0, 0]
        Ok(match known {
            vr::x => -k[0],
            vr::x_dot => -k[1],
            vr::theta => -k[2],
            vr::theta_dot => -k[3],
            vr::x_ref => k[0],
            _ => 0.0,
        })
    }
}
