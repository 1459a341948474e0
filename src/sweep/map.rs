//! The map of a two-axis sweep as a small SVG: one cell per grid point (or one dot per sampled
//! point), coloured by outcome, with an optional marked point.

use super::{range, Outcome, Run};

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

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The SVG of `runs` over axes `names[0]` (horizontal) and `names[1]` (vertical).
pub fn svg(
    title: &str,
    names: &[String],
    runs: &[Run],
    mark: Option<&(f64, f64, String)>,
) -> String {
    let (plot_w, plot_h) = (WIDTH - LEFT - RIGHT, HEIGHT - TOP - BOTTOM);
    let xs = distinct(runs.iter().map(|r| r.point[0]).collect());
    let ys = distinct(
        runs.iter()
            .map(|r| r.point.get(1).copied().unwrap_or(0.0))
            .collect(),
    );
    let grid = xs.len() * ys.len() == runs.len();
    let ((x0, x1), (y0, y1)) = (range(&xs), range(&ys));
    // Half a cell of margin around a grid, so that the edge cells are whole.
    let (dx, dy) = if grid {
        (
            (x1 - x0) / (xs.len().max(2) - 1) as f64,
            (y1 - y0) / (ys.len().max(2) - 1) as f64,
        )
    } else {
        (0.0, 0.0)
    };
    let (lo_x, hi_x) = (x0 - dx / 2.0, x1 + dx / 2.0);
    let (lo_y, hi_y) = (y0 - dy / 2.0, y1 + dy / 2.0);
    let span = |lo: f64, hi: f64| if hi > lo { hi - lo } else { 1.0 };
    let px = |x: f64| LEFT + (x - lo_x) / span(lo_x, hi_x) * plot_w;
    let py = |y: f64| TOP + plot_h - (y - lo_y) / span(lo_y, hi_y) * plot_h;
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{WIDTH}\" height=\"{HEIGHT}\" viewBox=\"0 0 {WIDTH} {HEIGHT}\" font-family=\"sans-serif\" font-size=\"12\">\n<title>{}</title>\n<rect width=\"{WIDTH}\" height=\"{HEIGHT}\" fill=\"white\"/>\n<text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
        escape(title),
        LEFT + plot_w / 2.0,
        escape(title)
    );
    for r in runs {
        let (x, y) = (r.point[0], r.point.get(1).copied().unwrap_or(0.0));
        let c = colour(r.outcome);
        let outcome = r.outcome.name();
        if grid {
            let (w, h) = (
                dx / span(lo_x, hi_x) * plot_w,
                dy / span(lo_y, hi_y) * plot_h,
            );
            out += &format!(
                "<rect class=\"{outcome}\" x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{c}\"/>\n",
                px(x) - w / 2.0,
                py(y) - h / 2.0,
                w.max(1.0),
                h.max(1.0)
            );
        } else {
            out += &format!(
                "<circle class=\"{outcome}\" cx=\"{:.2}\" cy=\"{:.2}\" r=\"3\" fill=\"{c}\"/>\n",
                px(x),
                py(y)
            );
        }
    }
    out += &format!(
        "<rect x=\"{LEFT}\" y=\"{TOP}\" width=\"{plot_w}\" height=\"{plot_h}\" fill=\"none\" stroke=\"black\"/>\n"
    );
    for (v, anchor) in [(x0, "middle"), (x1, "middle")] {
        out += &format!(
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"{anchor}\">{v}</text>\n",
            px(v),
            TOP + plot_h + 16.0
        );
    }
    for v in [y0, y1] {
        out += &format!(
            "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{v}</text>\n",
            LEFT - 6.0,
            py(v) + 4.0
        );
    }
    let x_name = names.first().map_or("", String::as_str);
    let y_name = names.get(1).map_or("", String::as_str);
    out += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n<text transform=\"translate(18 {}) rotate(-90)\" text-anchor=\"middle\">{}</text>\n",
        LEFT + plot_w / 2.0,
        HEIGHT - 16.0,
        escape(x_name),
        TOP + plot_h / 2.0,
        escape(y_name)
    );
    // Refused and lost runs are a user's mistake or an engine's fault: listed only when there.
    let count = |o: Outcome| runs.iter().filter(|r| r.outcome == o).count();
    let listed = Outcome::ALL
        .into_iter()
        .filter(|&o| count(o) > 0 || !matches!(o, Outcome::Refused | Outcome::Lost));
    for (k, outcome) in listed.enumerate() {
        let y = TOP + 10.0 + 22.0 * k as f64;
        let n = count(outcome);
        out += &format!(
            "<rect x=\"{}\" y=\"{y}\" width=\"14\" height=\"14\" fill=\"{}\"/><text x=\"{}\" y=\"{}\">{} ({n})</text>\n",
            WIDTH - RIGHT + 14.0,
            colour(outcome),
            WIDTH - RIGHT + 34.0,
            y + 12.0,
            outcome.name()
        );
    }
    if let Some((x, y, label)) = mark {
        out += &format!(
            "<g class=\"mark\"><circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"6\" fill=\"none\" stroke=\"black\" stroke-width=\"2\"/><text x=\"{:.2}\" y=\"{:.2}\">{}</text></g>\n",
            px(*x),
            py(*y),
            px(*x) + 9.0,
            py(*y) - 8.0,
            escape(label)
        );
    }
    out + "</svg>\n"
}
