//! A one-line progress bar on stderr, drawn only when asked (the CLI asks when stderr is a
//! terminal) and only once a run has lasted a while (half a second by default).

use std::io::Write;
use std::time::{Duration, Instant};

const WIDTH: usize = 30;

pub struct Progress {
    enabled: bool,
    after: Duration,
    start: f64,
    stop: f64,
    began: Instant,
    last_draw: Option<Instant>,
}

impl Progress {
    /// A bar for simulated times `start..stop`, drawn if `enabled` once `after` has passed.
    pub fn new(enabled: bool, after: Duration, start: f64, stop: f64) -> Progress {
        Progress {
            enabled,
            after,
            start,
            stop,
            began: Instant::now(),
            last_draw: None,
        }
    }

    /// The bar for simulated time `t`.
    pub fn line(&self, t: f64) -> String {
        let fraction = ((t - self.start) / (self.stop - self.start)).clamp(0.0, 1.0);
        let filled = (fraction * WIDTH as f64).round() as usize;
        format!(
            "\r[{}{}] {:3.0}%  t = {t:.3} s",
            "#".repeat(filled),
            "-".repeat(WIDTH - filled),
            fraction * 100.0
        )
    }

    pub fn update(&mut self, t: f64) {
        if !self.enabled {
            return;
        }
        let now = Instant::now();
        if now.duration_since(self.began) < self.after {
            return;
        }
        if self
            .last_draw
            .is_some_and(|last| now.duration_since(last) < Duration::from_millis(100))
        {
            return;
        }
        self.last_draw = Some(now);
        let mut err = std::io::stderr().lock();
        let _ = err.write_all(self.line(t).as_bytes());
        let _ = err.flush();
    }

    /// Clears the bar if it was drawn.
    pub fn finish(&mut self) {
        if self.last_draw.take().is_some() {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r{}\r", " ".repeat(WIDTH + 30));
            let _ = err.flush();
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
        assert!(p.line(0.0).contains(&format!("[{}]", "-".repeat(WIDTH))));
        assert!(p.line(5.0).contains(" 50%"));
        assert!(p.line(10.0).contains(&format!("[{}]", "#".repeat(WIDTH))));
    }
}
