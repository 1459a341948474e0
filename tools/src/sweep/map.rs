//! The map of a two-axis sweep as a small SVG: one cell per grid point (or one dot per sampled
//! point), coloured by outcome, with an optional marked point.
//!
//! Ticks, labels and the title are drawn as in the paper's figures ([`crate::figures::svg`]),
//! with the same classes (`xtick`, `ytick`, `xlabel`, `ylabel`, `title`) so that a test reads
//! them alike; each cell is a `<rect class=OUTCOME>`.

use super::{range, Outcome, Run, STEP_AXIS};
use crate::figures::svg::{escape, header, label, ticks};
use std::fmt::Write as _;

const WIDTH: f64 = 640.0;
const HEIGHT: f64 = 480.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 150.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 60.0;

fn colour(outcome: Outcome) -> &'static str {
    match outcome {
        Outcome::Balanced => "#2e8b57",
        Outcome::Fell => "#f0a030",
        Outcome::Diverged => "#c0392b",
        Outcome::Refused => "#7f8c8d",
        Outcome::Lost => "#000000",
    }
}

fn distinct(mut values: Vec<f64>) -> Vec<f64> {
    values.sort_by(f64::total_cmp);
    values.dedup();
    values
}

/// How a reader names a swept variable: a state's start value as `theta0`, with its unit from
/// our model descriptions (`theta0 (rad)`), the communication step as `H (s)`; a system's
/// `plant.theta` as the plant's `theta0`. A name no model of ours has stays as it is.
pub fn axis_label(name: &str) -> String {
    if name == STEP_AXIS {
        return format!("{STEP_AXIS} (s)");
    }
    let local = name.rsplit('.').next().unwrap_or(name);
    let variable = |n: &str| {
        pendulum_fmu::models::REGISTRY
            .iter()
            .find_map(|f| f.info.variable_by_name(n))
    };
    let Some(v) = variable(local) else {
        return name.to_string();
    };
    // A state is swept through its start value (`theta` sets `theta_start`).
    let shown = if variable(&format!("{local}_start")).is_some() {
        format!("{local}0")
    } else {
        local.to_string()
    };
    if v.unit.is_empty() {
        shown
    } else {
        format!("{shown} ({})", v.unit)
    }
}

/// One axis of the plot: the values' pixel range and, for a grid, the cell size.
struct Scale {
    lo: f64,
    hi: f64,
    cell: f64,
}

impl Scale {
    /// Half a cell of margin around a grid, so that the edge cells are whole.
    fn new(values: &[f64], grid: bool) -> Scale {
        let (v0, v1) = range(values);
        let cell = if grid {
            (v1 - v0) / (values.len().max(2) - 1) as f64
        } else {
            0.0
        };
        let (lo, hi) = (v0 - cell / 2.0, v1 + cell / 2.0);
        if hi > lo {
            Scale { lo, hi, cell }
        } else {
            Scale {
                lo: lo - 0.5,
                hi: hi + 0.5,
                cell: 1.0,
            }
        }
    }

    /// The fraction of the axis at which `v` sits.
    fn at(&self, v: f64) -> f64 {
        (v - self.lo) / (self.hi - self.lo)
    }
}

struct Frame {
    x: Scale,
    y: Scale,
    w: f64,
    h: f64,
}

impl Frame {
    fn px(&self, x: f64) -> f64 {
        LEFT + self.x.at(x) * self.w
    }
    fn py(&self, y: f64) -> f64 {
        TOP + self.h - self.y.at(y) * self.h
    }
}

fn point(r: &Run) -> (f64, f64) {
    (r.point[0], r.point.get(1).copied().unwrap_or(0.0))
}

/// One cell (a grid) or one dot (a sample) per run.
fn draw_runs(out: &mut String, frame: &Frame, runs: &[Run], grid: bool) {
    let (w, h) = (
        frame.x.cell / (frame.x.hi - frame.x.lo) * frame.w,
        frame.y.cell / (frame.y.hi - frame.y.lo) * frame.h,
    );
    // Crisp edges: anti-aliased neighbouring cells would leave faint seams between them.
    out.push_str("<g shape-rendering=\"crispEdges\">\n");
    for r in runs {
        let (x, y) = point(r);
        let (c, outcome) = (colour(r.outcome), r.outcome.name());
        let _ = if grid {
            writeln!(
                out,
                r#"<rect class="{outcome}" x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="{c}"/>"#,
                frame.px(x) - w / 2.0,
                frame.py(y) - h / 2.0,
                w.max(1.0),
                h.max(1.0)
            )
        } else {
            writeln!(
                out,
                r#"<circle class="{outcome}" cx="{:.2}" cy="{:.2}" r="3" fill="{c}"/>"#,
                frame.px(x),
                frame.py(y)
            )
        };
    }
    out.push_str("</g>\n");
}

/// The frame, the ticks of both axes (nice values, labelled, 5 px marks outside the frame) and
/// the axis labels.
fn draw_axes(out: &mut String, frame: &Frame, names: &[String]) {
    let (bottom, w, h) = (TOP + frame.h, frame.w, frame.h);
    let _ = writeln!(
        out,
        r#"<rect x="{LEFT}" y="{TOP}" width="{w}" height="{h}" fill="none" stroke="black"/>"#
    );
    for v in ticks(frame.x.lo, frame.x.hi) {
        let x = frame.px(v);
        let _ = writeln!(
            out,
            r#"<line x1="{x:.1}" y1="{bottom}" x2="{x:.1}" y2="{:.1}" stroke="black"/><text class="xtick" x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            bottom + 5.0,
            bottom + 18.0,
            label(v)
        );
    }
    for v in ticks(frame.y.lo, frame.y.hi) {
        let y = frame.py(v);
        let _ = writeln!(
            out,
            r#"<line x1="{:.1}" y1="{y:.1}" x2="{LEFT}" y2="{y:.1}" stroke="black"/><text class="ytick" x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            LEFT - 5.0,
            LEFT - 8.0,
            y + 4.0,
            label(v)
        );
    }
    let x_name = axis_label(names.first().map_or("", String::as_str));
    let y_name = axis_label(names.get(1).map_or("", String::as_str));
    let middle = TOP + h / 2.0;
    let _ = writeln!(
        out,
        r#"<text class="xlabel" x="{:.1}" y="{}" text-anchor="middle">{}</text>"#,
        LEFT + w / 2.0,
        HEIGHT - 16.0,
        escape(&x_name)
    );
    let _ = writeln!(
        out,
        r#"<text class="ylabel" x="18" y="{middle:.1}" text-anchor="middle" transform="rotate(-90 18 {middle:.1})">{}</text>"#,
        escape(&y_name)
    );
}

/// A swatch and a count per outcome, right of the plot.
fn draw_legend(out: &mut String, runs: &[Run]) {
    // Refused and lost runs are a user's mistake or an engine's fault: listed only when there.
    let count = |o: Outcome| runs.iter().filter(|r| r.outcome == o).count();
    let listed = Outcome::ALL
        .into_iter()
        .filter(|&o| count(o) > 0 || !matches!(o, Outcome::Refused | Outcome::Lost));
    for (k, outcome) in listed.enumerate() {
        let y = TOP + 10.0 + 22.0 * k as f64;
        let n = count(outcome);
        let _ = writeln!(
            out,
            r#"<rect x="{}" y="{y}" width="14" height="14" fill="{}"/><text x="{}" y="{}">{} ({n})</text>"#,
            WIDTH - RIGHT + 14.0,
            colour(outcome),
            WIDTH - RIGHT + 34.0,
            y + 12.0,
            outcome.name()
        );
    }
}

/// The SVG of `runs` over axes `names[0]` (horizontal) and `names[1]` (vertical).
pub fn svg(
    title: &str,
    names: &[String],
    runs: &[Run],
    mark: Option<&(f64, f64, String)>,
) -> String {
    let xs = distinct(runs.iter().map(|r| point(r).0).collect());
    let ys = distinct(runs.iter().map(|r| point(r).1).collect());
    let grid = xs.len() * ys.len() == runs.len();
    let frame = Frame {
        x: Scale::new(&xs, grid),
        y: Scale::new(&ys, grid),
        w: WIDTH - LEFT - RIGHT,
        h: HEIGHT - TOP - BOTTOM,
    };
    let mut out = header(title, WIDTH, HEIGHT);
    draw_runs(&mut out, &frame, runs, grid);
    draw_axes(&mut out, &frame, names);
    draw_legend(&mut out, runs);
    if let Some((x, y, text)) = mark {
        let (x, y) = (frame.px(*x), frame.py(*y));
        let _ = writeln!(
            out,
            r#"<g class="mark"><circle cx="{x:.2}" cy="{y:.2}" r="6" fill="none" stroke="black" stroke-width="2"/><text x="{:.2}" y="{:.2}">{}</text></g>"#,
            x + 9.0,
            y - 8.0,
            escape(text)
        );
    }
    out + "</svg>\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_are_named_as_a_reader_knows_them() {
        assert_eq!(axis_label("theta"), "theta0 (rad)");
        assert_eq!(axis_label("plant.theta"), "theta0 (rad)");
        assert_eq!(axis_label("theta_dot"), "theta_dot0 (rad/s)");
        assert_eq!(axis_label("H"), "H (s)");
        assert_eq!(axis_label("c"), "c (N.m.s/rad)");
        assert_eq!(axis_label("q_theta"), "q_theta");
        assert_eq!(axis_label("not_ours"), "not_ours");
    }
}
