//! Small hand-made SVG line plots: stacked panels sharing the time axis, one polyline per series.
//!
//! Every series is a `<polyline class="series" data-series="NAME">`, so a test can find it; its
//! points are pixel coordinates (rounded to 0.1 px). Non-finite samples break the line.

use std::fmt::Write as _;

/// One curve.
#[derive(Clone, Debug)]
pub struct Series {
    /// Identifier (`data-series`) and legend text.
    pub name: String,
    pub t: Vec<f64>,
    pub y: Vec<f64>,
    pub color: &'static str,
    pub dashed: bool,
}

/// One panel: a y axis and its curves.
#[derive(Clone, Debug)]
pub struct Panel {
    pub ylabel: String,
    pub series: Vec<Series>,
    /// Plot `log10(|y|)` (values below `1e-12` are drawn at `1e-12`).
    pub log: bool,
}

const WIDTH: f64 = 760.0;
const PANEL_HEIGHT: f64 = 190.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 150.0;
const TOP: f64 = 48.0;
const GAP: f64 = 34.0;
const BOTTOM: f64 = 44.0;
const LOG_FLOOR: f64 = 1e-12;

/// Escapes text for XML content and attributes.
pub fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Four to eight "nice" tick values (1, 2, 5 times a power of ten) within `[lo, hi]`.
pub fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return vec![lo];
    }
    let p = 10f64.powf((span / 4.0).log10().floor());
    // The largest nice step that still gives at least four ticks.
    let within = |step: f64| {
        let (first, last) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
        (first..=last).map(move |k| k as f64 * step)
    };
    let step = [5.0, 2.0, 1.0, 0.5]
        .iter()
        .map(|m| m * p)
        .find(|&s| within(s).count() >= 4)
        .unwrap_or(0.2 * p);
    within(step).collect()
}

/// A tick label: short, without trailing zeros.
pub fn label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.0e}");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn transform(y: f64, log: bool) -> f64 {
    if log {
        y.abs().max(LOG_FLOOR).log10()
    } else {
        y
    }
}

/// A line of text, its font shrunk so that it fits `width` pixels (sans-serif glyphs average
/// at most 0.6 em): titles and notes stay inside the canvas.
///
/// `at`: the anchor point and `anchor` (start, middle, end); `fit`: the font size wanted and the
/// width available.
fn fitted_text(
    out: &mut String,
    class: &str,
    (x, y, anchor): (f64, f64, &str),
    (size, width): (f64, f64),
    text: &str,
) {
    let size = size.min(width / (0.6 * text.chars().count().max(1) as f64));
    let _ = writeln!(
        out,
        r#"<text class="{class}" x="{x:.1}" y="{y:.1}" font-size="{size:.1}" text-anchor="{anchor}">{}</text>"#,
        escape(text)
    );
}

/// The start of an SVG document of `width` x `height` pixels: its `<title>`, a white background
/// and `title` centred at the top, fitted to the canvas (the figures' and the sweep maps').
pub(crate) fn header(title: &str, width: f64, height: f64) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(out, "<title>{}</title>", escape(title));
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
    fitted_text(
        &mut out,
        "title",
        (width / 2.0, 24.0, "middle"),
        (15.0, width - 20.0),
        title,
    );
    out
}

/// Where the panels go: the shared time axis and the pixel width of the plotting area.
struct Layout {
    t0: f64,
    t1: f64,
    plot_w: f64,
}

impl Layout {
    fn px(&self, t: f64) -> f64 {
        LEFT + (t - self.t0) / (self.t1 - self.t0) * self.plot_w
    }
}

/// The y range of a panel (transformed for a log panel), padded by 5 %.
fn y_range(panel: &Panel) -> (f64, f64) {
    let values = panel
        .series
        .iter()
        .flat_map(|s| s.y.iter().map(|&y| transform(y, panel.log)))
        .filter(|y| y.is_finite());
    let (mut lo, mut hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    if lo > hi {
        (lo, hi) = (-1.0, 1.0);
    }
    if hi - lo < 1e-12 * (1.0 + lo.abs()) {
        let pad = if lo == 0.0 { 1.0 } else { 0.5 * lo.abs() };
        (lo, hi) = (lo - pad, hi + pad);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// The y ticks of a panel as (value, label).
fn y_ticks(panel: &Panel, lo: f64, hi: f64) -> Vec<(f64, String)> {
    if panel.log {
        let step = ((hi - lo) / 6.0).ceil().max(1.0) as i64;
        (lo.ceil() as i64..=hi.floor() as i64)
            .filter(|k| k % step == 0)
            .map(|k| (k as f64, format!("1e{k}")))
            .collect()
    } else {
        ticks(lo, hi).into_iter().map(|v| (v, label(v))).collect()
    }
}

/// Where panel `i` is drawn: its pixel rows and its y range (transformed for a log panel).
struct PanelFrame {
    i: usize,
    top: f64,
    bottom: f64,
    lo: f64,
    hi: f64,
}

impl PanelFrame {
    fn new(panel: &Panel, i: usize) -> PanelFrame {
        let top = TOP + i as f64 * (PANEL_HEIGHT + GAP);
        let (lo, hi) = y_range(panel);
        PanelFrame {
            i,
            top,
            bottom: top + PANEL_HEIGHT,
            lo,
            hi,
        }
    }

    /// The pixel row of a (transformed) value.
    fn py(&self, y: f64) -> f64 {
        self.bottom - (y - self.lo) / (self.hi - self.lo) * PANEL_HEIGHT
    }
}

/// Panel `i`: its frame, grid and ticks, its curves, its legend, and a word when it is zero
/// throughout (a flat line at 0 would look like a missing curve).
fn draw_panel(out: &mut String, layout: &Layout, panel: &Panel, i: usize, last: bool) {
    let frame = PanelFrame::new(panel, i);
    draw_y_axis(out, layout, panel, &frame);
    draw_time_grid(out, layout, &frame, last);
    draw_y_label(out, panel, &frame);
    for (k, s) in panel.series.iter().enumerate() {
        draw_series(
            out,
            s,
            |t| layout.px(t),
            |y| frame.py(transform(y, panel.log)),
        );
        draw_legend(
            out,
            s,
            LEFT + layout.plot_w + 10.0,
            frame.top + 14.0 + 18.0 * k as f64,
        );
    }
    draw_zero_note(out, layout, panel, &frame);
}

/// The panel's box and its horizontal grid lines with their tick labels.
fn draw_y_axis(out: &mut String, layout: &Layout, panel: &Panel, frame: &PanelFrame) {
    let (top, i, plot_w) = (frame.top, frame.i, layout.plot_w);
    let _ = writeln!(
        out,
        r##"<rect x="{LEFT}" y="{top}" width="{plot_w}" height="{PANEL_HEIGHT}" fill="none" stroke="#444"/>"##
    );
    for (v, text) in y_ticks(panel, frame.lo, frame.hi) {
        let y = frame.py(v);
        let _ = writeln!(
            out,
            r##"<line x1="{LEFT}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ddd"/><text class="ytick" data-panel="{i}" x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
            LEFT + plot_w,
            LEFT - 6.0,
            y + 4.0,
            escape(&text)
        );
    }
}

/// The vertical grid lines at the time ticks, labelled under the `last` panel only.
fn draw_time_grid(out: &mut String, layout: &Layout, frame: &PanelFrame, last: bool) {
    let (top, bottom) = (frame.top, frame.bottom);
    for v in ticks(layout.t0, layout.t1) {
        let x = layout.px(v);
        let _ = writeln!(
            out,
            r##"<line x1="{x:.1}" y1="{top}" x2="{x:.1}" y2="{bottom}" stroke="#eee"/>"##
        );
        if last {
            let _ = writeln!(
                out,
                r#"<text class="xtick" x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
                bottom + 16.0,
                label(v)
            );
        }
    }
}

/// The panel's y label, turned upright along its left side.
fn draw_y_label(out: &mut String, panel: &Panel, frame: &PanelFrame) {
    let (i, middle) = (frame.i, frame.top + PANEL_HEIGHT / 2.0);
    let _ = writeln!(
        out,
        r#"<text class="ylabel" data-panel="{i}" x="18" y="{middle:.1}" text-anchor="middle" transform="rotate(-90 18 {middle:.1})">{}</text>"#,
        escape(&panel.ylabel)
    );
}

/// "NAME = 0 throughout" over a linear panel whose every series is zero.
fn draw_zero_note(out: &mut String, layout: &Layout, panel: &Panel, frame: &PanelFrame) {
    let zero = |s: &Series| s.y.iter().all(|&y| y == 0.0);
    if panel.log || !panel.series.iter().all(zero) {
        return;
    }
    let names: Vec<&str> = panel.series.iter().map(|s| s.name.as_str()).collect();
    fitted_text(
        out,
        "zero",
        (LEFT + layout.plot_w / 2.0, frame.py(0.0) - 8.0, "middle"),
        (12.0, layout.plot_w - 20.0),
        &format!("{} = 0 throughout", names.join(", ")),
    );
}

/// A series as polylines (broken where a sample is not finite; at most about 2000 points).
fn draw_series(out: &mut String, s: &Series, px: impl Fn(f64) -> f64, py: impl Fn(f64) -> f64) {
    let mut segments: Vec<String> = vec![String::new()];
    let stride = (s.t.len() / 2000).max(1);
    for (j, (&t, &y)) in s.t.iter().zip(&s.y).enumerate() {
        if j % stride != 0 && j + 1 != s.t.len() {
            continue;
        }
        let v = py(y);
        if !(t.is_finite() && v.is_finite()) {
            segments.push(String::new());
            continue;
        }
        let seg = segments.last_mut().expect("at least one segment");
        let _ = write!(seg, "{:.1},{v:.1} ", px(t));
    }
    for seg in segments.iter().filter(|s| !s.is_empty()) {
        let _ = writeln!(
            out,
            r#"<polyline class="series" data-series="{}" fill="none" stroke="{}" stroke-width="1.5"{} points="{}"/>"#,
            escape(&s.name),
            s.color,
            dash(s),
            seg.trim_end()
        );
    }
}

fn dash(s: &Series) -> &'static str {
    if s.dashed {
        r#" stroke-dasharray="6 4""#
    } else {
        ""
    }
}

/// The legend entry of a series at (`x`, `y`): a stroke of its line and its name.
fn draw_legend(out: &mut String, s: &Series, x: f64, y: f64) {
    let _ = writeln!(
        out,
        r#"<line x1="{x}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{}" stroke-width="2"{}/><text x="{:.1}" y="{y:.1}">{}</text>"#,
        y - 4.0,
        x + 22.0,
        y - 4.0,
        s.color,
        dash(s),
        x + 27.0,
        escape(&s.name)
    );
}

const NOTE_SIZE: f64 = 11.0;
const NOTE_LINE: f64 = 15.0;

/// The note broken into lines that fit the canvas at its font size.
fn note_lines(note: Option<&str>) -> Vec<String> {
    let chars = ((WIDTH - 20.0) / (0.6 * NOTE_SIZE)) as usize;
    note.map_or(Vec::new(), |n| {
        super::readme::wrap(n, chars)
            .lines()
            .map(String::from)
            .collect()
    })
}

/// The whole SVG document: a title, the panels stacked, an optional note under them.
///
/// Hand-written rather than drawn with a plotting library (issue 12 suggested `plotters` with
/// its SVG backend): the tests read the plots back, each curve a `<polyline class="series"
/// data-series=NAME>` and each tick a classed `<text>`, which a library's output does not mark;
/// and what is drawn here (stacked panels, ticks, a legend, a log panel) is this file's 350
/// lines of code.
pub fn plot(title: &str, panels: &[Panel], note: Option<&str>) -> String {
    let n = panels.len().max(1) as f64;
    let note = note_lines(note);
    let panels_bottom = TOP + n * PANEL_HEIGHT + (n - 1.0) * GAP;
    let height = panels_bottom + BOTTOM + NOTE_LINE * note.len() as f64 + 6.0;
    let (t0, t1) = time_range(panels);
    let layout = Layout {
        t0,
        t1,
        plot_w: WIDTH - LEFT - RIGHT,
    };
    let mut out = header(title, WIDTH, height);
    for (i, panel) in panels.iter().enumerate() {
        draw_panel(&mut out, &layout, panel, i, i + 1 == panels.len());
    }
    draw_footer(&mut out, &layout, panels_bottom, &note);
    out.push_str("</svg>\n");
    out
}

/// The time axis shared by the panels: the finite times of all series (0..1 if none).
fn time_range(panels: &[Panel]) -> (f64, f64) {
    let (t0, t1) = panels
        .iter()
        .flat_map(|p| p.series.iter())
        .flat_map(|s| s.t.iter().copied())
        .filter(|t| t.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| {
            (a.min(t), b.max(t))
        });
    if t0 < t1 {
        (t0, t1)
    } else {
        (0.0, 1.0)
    }
}

/// Under the last panel: the time axis label, then the note's lines.
fn draw_footer(out: &mut String, layout: &Layout, panels_bottom: f64, note: &[String]) {
    let _ = writeln!(
        out,
        r#"<text class="xlabel" x="{:.1}" y="{:.1}" text-anchor="middle">t (s)</text>"#,
        LEFT + layout.plot_w / 2.0,
        panels_bottom + 34.0
    );
    for (k, line) in note.iter().enumerate() {
        fitted_text(
            out,
            "note",
            (10.0, panels_bottom + 54.0 + NOTE_LINE * k as f64, "start"),
            (NOTE_SIZE, WIDTH - 20.0),
            line,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_nice_and_cover_the_range() {
        assert_eq!(ticks(0.0, 10.0), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        // figure 5's x panel: from about -0.06 to 0.01 m
        let t = ticks(-0.062, 0.012);
        assert!(t.len() >= 4, "{t:?}");
        let t = ticks(-0.13, 0.47);
        assert!(t.len() >= 4 && t.len() <= 8, "{t:?}");
        assert!(t.iter().all(|v| (-0.13..=0.47).contains(v)));
    }

    #[test]
    fn labels_and_escapes() {
        assert_eq!(label(0.5), "0.5");
        assert_eq!(label(-2.0), "-2");
        assert_eq!(label(1e-6), "1e-6");
        assert_eq!(escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
    }

    #[test]
    fn non_finite_samples_break_the_line() {
        let s = Series {
            name: "y".into(),
            t: vec![0.0, 1.0, 2.0, 3.0, 4.0],
            y: vec![0.0, 1.0, f64::NAN, 1.0, 0.0],
            color: "black",
            dashed: false,
        };
        let svg = plot(
            "t",
            &[Panel {
                ylabel: "y".into(),
                series: vec![s],
                log: false,
            }],
            None,
        );
        assert_eq!(svg.matches("data-series=\"y\"").count(), 2);
        assert!(!svg.contains("NaN"));
    }
}
