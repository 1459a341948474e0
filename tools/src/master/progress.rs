//! A one-line progress bar on stderr, drawn only when asked (the CLI asks when stderr is a
//! terminal) and only once a run has lasted a while (half a second by default).
//!
//! `indicatif` draws the bar (terminal width, clearing, Windows consoles); what stays here is
//! when to draw it: the master calls [`Progress::update`] after every step, so a disabled bar
//! must cost a branch and an enabled one a clock read, with indicatif told at most every 100 ms.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::time::{Duration, Instant};

const WIDTH: usize = 30;
/// The bar's resolution: positions 0..=STEPS stand for simulated times start..=stop.
const STEPS: u64 = 10_000;
const REDRAW: Duration = Duration::from_millis(100);

pub struct Progress {
    enabled: bool,
    after: Duration,
    start: f64,
    stop: f64,
    began: Instant,
    last_update: Option<Instant>,
    /// Hidden until the first update after `after`.
    bar: ProgressBar,
}

impl Progress {
    /// A bar for simulated times `start..stop`, drawn if `enabled` once `after` has passed.
    pub fn new(enabled: bool, after: Duration, start: f64, stop: f64) -> Progress {
        let style = ProgressStyle::with_template(&format!(
            "[{{bar:{WIDTH}}}] {{percent:>3}}%  t = {{msg}} s"
        ))
        .expect("a valid template")
        .progress_chars("#-");
        let bar = ProgressBar::with_draw_target(Some(STEPS), ProgressDrawTarget::hidden())
            .with_style(style);
        Progress {
            enabled,
            after,
            start,
            stop,
            began: Instant::now(),
            last_update: None,
            bar,
        }
    }

    /// The bar's position and message for simulated time `t`.
    fn position(&self, t: f64) -> (u64, String) {
        let fraction = ((t - self.start) / (self.stop - self.start)).clamp(0.0, 1.0);
        ((fraction * STEPS as f64).round() as u64, format!("{t:.3}"))
    }

    pub fn update(&mut self, t: f64) {
        if !self.enabled {
            return;
        }
        let now = Instant::now();
        if now.duration_since(self.began) < self.after
            || self
                .last_update
                .is_some_and(|last| now.duration_since(last) < REDRAW)
        {
            return;
        }
        if self.last_update.is_none() {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        self.last_update = Some(now);
        let (position, message) = self.position(t);
        self.bar.set_message(message);
        self.bar.set_position(position);
    }

    /// Clears the bar if it was drawn.
    pub fn finish(&mut self) {
        if self.last_update.take().is_some() {
            self.bar.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bar_fills_with_time() {
        let p = Progress::new(false, Duration::ZERO, 0.0, 10.0);
        assert_eq!(p.position(0.0), (0, "0.000".to_string()));
        assert_eq!(p.position(5.0), (STEPS / 2, "5.000".to_string()));
        assert_eq!(p.position(10.0).0, STEPS);
        assert_eq!(p.position(12.0).0, STEPS, "clamped");
    }
}
