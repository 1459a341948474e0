//! `BouncingBall`: a model of the library's own tests, never shipped. It takes the FMI layer's
//! generic paths the pendulum FMUs do not: an event indicator (the height), a discrete-state
//! update at the bounce, Integer and Boolean variables, a nominal other than 1, and Co-Simulation
//! of a model with discrete modes (flying, resting).

use super::{vr, Values, INFO};
use crate::fmi2::{Clock, EventUpdate, Model, ModelError, StepOutcome};
use crate::models::{integrate_step, substep_count, value_hooks};

#[derive(Default)]
pub struct BouncingBall {
    values: Values,
}

impl BouncingBall {
    fn moving(&self) -> bool {
        !(self.values.frozen || self.values.resting)
    }

    /// Whether the ball has reached the floor falling: the state event.
    fn hits_the_floor(&self) -> bool {
        self.values.h <= 0.0 && self.values.v < 0.0 && !self.values.resting
    }

    /// The bounce: the velocity reversed and damped, one more counted; after the last, rest.
    fn bounce(&mut self) {
        let v = &mut self.values;
        v.h = 0.0;
        v.v *= -v.e;
        v.bounces += 1;
        if v.bounces >= v.max_bounces {
            v.resting = true;
            v.v = 0.0;
        }
    }
}

impl Model for BouncingBall {
    value_hooks!();

    fn calculate(&mut self, r: u32, _clock: &Clock) -> Result<(), ModelError> {
        let moving = self.moving();
        let v = &mut self.values;
        if r == vr::der_h || r == vr::der_v {
            (v.der_h, v.der_v) = if moving { (v.v, -v.g) } else { (0.0, 0.0) };
        }
        Ok(())
    }

    fn exit_initialization(&mut self, _clock: &Clock) -> Result<(), ModelError> {
        if self.values.step > 0.0 {
            Ok(())
        } else {
            Err(format!("step = {} must be > 0", self.values.step).into())
        }
    }

    fn do_step(&mut self, clock: &Clock, step: f64) -> Result<StepOutcome, ModelError> {
        let n = substep_count(step, self.values.step)?;
        let dt = step / n as f64;
        let g = self.values.g;
        for i in 0..n {
            if !self.moving() {
                break;
            }
            let mut w = [self.values.h, self.values.v];
            let t = clock.now + i as f64 * dt;
            let falling = &mut |_t: f64, w: &[f64; 2], dw: &mut [f64; 2]| *dw = [w[1], -g];
            if let Err(t) = integrate_step(&mut w, t, dt, dt, falling, |_t, _w| true)? {
                return Ok(StepOutcome::Diverged {
                    last_successful_time: t,
                    reason: "the ball's state stopped being finite".into(),
                });
            }
            [self.values.h, self.values.v] = w;
            if self.hits_the_floor() {
                self.bounce();
            }
        }
        Ok(StepOutcome::Completed)
    }

    fn partial_derivative(
        &mut self,
        unknown: u32,
        known: u32,
        _clock: &Clock,
    ) -> Result<f64, ModelError> {
        let moving = self.moving();
        Ok(match (unknown, known) {
            (u, k) if u == k => 1.0,
            (vr::der_h, vr::v) if moving => 1.0,
            _ => 0.0,
        })
    }

    fn event_indicators(&mut self, _clock: &Clock, out: &mut [f64]) -> Result<(), ModelError> {
        out[0] = if self.values.resting {
            1.0
        } else {
            self.values.h
        };
        Ok(())
    }

    fn update_discrete_states(&mut self, _clock: &Clock) -> Result<EventUpdate, ModelError> {
        let bounced = self.hits_the_floor();
        if bounced {
            self.bounce();
        }
        Ok(EventUpdate {
            values_of_continuous_states_changed: bounced,
            ..EventUpdate::default()
        })
    }
}
