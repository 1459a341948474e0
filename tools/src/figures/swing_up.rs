//! The swing-up of issue 14 drawn and measured: `InvertedPendulumSwingUp` from hanging at rest,
//! and from figure 8's start (where the paper's LQR fails), with x, the wrapped angle, F and the
//! mode; the README's numbers (catch time, the cart's largest excursion, settle time) come from
//! the same runs.

use super::svg::{self, Panel, Series};
use crate::master::{self, Options, Table};
use std::f64::consts::{PI, TAU};
use std::path::Path;

/// Both runs last 20 s; recorded at every RK2 substep (1 ms), so that the catch time is the
/// substep's end at which the mode changed.
pub const STOP_TIME: f64 = 20.0;
pub const STEP: f64 = 0.001;
/// Balanced: wrapped |theta| and |x - x_ref| below this from some time on (issue 14).
pub const SETTLED_BELOW: f64 = 0.01;
/// Every how many recorded points one is plotted (the 20 000 points would make a large SVG).
const PLOT_EVERY: usize = 10;

/// One swing-up run.
pub struct SwingUpRun {
    /// `swing_up_hanging` or `figure8_swing_up` (the SVG file stem).
    pub name: &'static str,
    pub title: &'static str,
    pub theta0: f64,
    pub table: Table,
}

/// What the README states about a run.
#[derive(Debug, PartialEq)]
pub struct SwingUpNumbers {
    /// The first time the mode is balancing.
    pub catch: Option<f64>,
    /// Mode changes over the run.
    pub switches: usize,
    pub max_abs_x: f64,
    pub max_abs_f: f64,
    /// From when on wrapped |theta| and |x| stay below [`SETTLED_BELOW`].
    pub settled: Option<f64>,
}

fn wrap(theta: f64) -> f64 {
    theta - TAU * (theta / TAU).round()
}

fn run(
    name: &'static str,
    title: &'static str,
    theta0: f64,
    fmu_dir: &Path,
) -> Result<SwingUpRun, String> {
    let options = Options {
        start_time: Some(0.0),
        stop_time: Some(STOP_TIME),
        step: Some(STEP),
        start_values: vec![("theta".into(), format!("{theta0:?}"))],
        outputs: Some(["x", "theta", "F", "mode"].map(String::from).to_vec()),
        ..Options::default()
    };
    let fmu = fmu_dir.join("InvertedPendulumSwingUp.fmu");
    let table =
        master::simulate_fmu(&fmu, &options).map_err(|f| format!("{name}: {}", f.message))?;
    Ok(SwingUpRun {
        name,
        title,
        theta0,
        table,
    })
}

/// The two runs: from hanging at rest, and from figure 8's start.
pub fn swing_up_runs(fmu_dir: &Path) -> Result<Vec<SwingUpRun>, String> {
    Ok(vec![
        run(
            "swing_up_hanging",
            "Swing-up from hanging at rest (theta(0) = pi), then the LQR",
            PI,
            fmu_dir,
        )?,
        run(
            "figure8_swing_up",
            "Figure 8's start (theta(0) = 1.5) under the swing-up controller",
            1.5,
            fmu_dir,
        )?,
    ])
}

fn col(table: &Table, name: &str) -> Vec<f64> {
    table.column(name).unwrap_or_default()
}

fn max_abs(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// The README's numbers of a run.
pub fn numbers(run: &SwingUpRun) -> SwingUpNumbers {
    let t = &run.table.times;
    let (x, theta, f, mode) = (
        col(&run.table, "x"),
        col(&run.table, "theta"),
        col(&run.table, "F"),
        col(&run.table, "mode"),
    );
    let last_bad = (0..t.len())
        .rposition(|k| !(wrap(theta[k]).abs() < SETTLED_BELOW && x[k].abs() < SETTLED_BELOW));
    SwingUpNumbers {
        catch: mode.iter().position(|&m| m == 1.0).map(|k| t[k]),
        switches: mode.windows(2).filter(|p| p[0] != p[1]).count(),
        max_abs_x: max_abs(&x),
        max_abs_f: max_abs(&f),
        settled: match last_bad {
            None => t.first().copied(),
            Some(k) => t.get(k + 1).copied(),
        },
    }
}

/// The SVG of a run: x, wrapped theta, F and the mode.
pub fn svg(run: &SwingUpRun) -> String {
    let every = |v: Vec<f64>| v.into_iter().step_by(PLOT_EVERY).collect::<Vec<f64>>();
    let t = every(run.table.times.clone());
    let theta: Vec<f64> = col(&run.table, "theta").into_iter().map(wrap).collect();
    let panel = |ylabel: &str, name: &str, y: Vec<f64>, color: &'static str| Panel {
        ylabel: ylabel.into(),
        series: vec![Series {
            name: name.into(),
            t: t.clone(),
            y: every(y),
            color,
            dashed: false,
        }],
        log: false,
    };
    let panels = [
        panel("x (m)", "x", col(&run.table, "x"), "#1f77b4"),
        panel("wrap(theta) (rad)", "theta", theta, "#d62728"),
        panel("F (N)", "F", col(&run.table, "F"), "#2ca02c"),
        panel(
            "mode (1: balancing)",
            "mode",
            col(&run.table, "mode"),
            "#9467bd",
        ),
    ];
    svg::plot(run.title, &panels, None)
}

fn seconds(t: Option<f64>) -> String {
    t.map_or("never".into(), |t| format!("t = {t:.3} s"))
}

/// The README block `figures:swing_up`.
pub fn block(runs: &[SwingUpRun]) -> String {
    let mut text = String::new();
    for run in runs {
        let n = numbers(run);
        let start = if run.theta0 == PI {
            "From hanging at rest (theta(0) = pi)".to_string()
        } else {
            format!("From figure 8's start (theta(0) = {})", run.theta0)
        };
        text += &format!(
            "{start} it is caught at {} ({}), the cart's largest excursion is |x| = {:.3} m, |F| <= {:.2} N (F_max = 10 N), and wrapped |theta| and |x| stay below {SETTLED_BELOW} from {} on. ",
            seconds(n.catch),
            if n.switches == 1 { "one switch, none back".to_string() } else { format!("{} mode switches", n.switches) },
            n.max_abs_x,
            n.max_abs_f,
            seconds(n.settled),
        );
    }
    super::readme::wrap(text.trim_end(), 100)
}
