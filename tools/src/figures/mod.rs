//! Results computed by running our FMUs through our co-simulation master ([`crate::master`]):
//!
//! - the paper's figures 4–8 (examples 1–4 and figure 8: x(t), theta(t), F(t)) as SVG plots, and
//!   a comparison the paper does not have: plant + controller co-simulated (zero-order hold,
//!   controller stepped first) against the closed-loop FMU for communication steps 0.1, 0.01 and
//!   0.001 s (an error table and a plot) — the `figures` command of the CLI;
//! - the FMI cross-check artefacts ([`cross_check`]) — written by `export`.
//!
//! Only the CLI and the tests use this module (it loads the exported `.fmu` files).

pub mod cross_check;
pub mod readme;
pub mod svg;

use crate::master::{self, Options, Table};
use crate::pendulum_system;
use std::path::{Path, PathBuf};
use svg::{Panel, Series};

/// Stop time and communication step of the paper's figures.
pub const STOP_TIME: f64 = 10.0;
pub const STEP: f64 = 0.01;

/// One of the paper's figures: which FMU, which start values and parameters.
pub struct PaperFigure {
    /// `figure4` … `figure8` (the SVG file stem).
    pub name: &'static str,
    pub title: &'static str,
    pub model: &'static str,
    pub set: &'static [(&'static str, f64)],
    /// The communication step of the run, which is the spacing of the plotted points.
    pub step: f64,
}

/// Figures 4–8 with the captions' values (docs/model.md notes which values each printed figure
/// really matches).
pub fn paper_figures() -> Vec<PaperFigure> {
    const REST: [(&str, f64); 3] = [("x", 0.0), ("x_dot", 0.0), ("theta_dot", 0.0)];
    vec![
        PaperFigure {
            name: "figure4",
            title: "Figure 4 (example 1): c = 0, F = 0, theta(0) = 0.1",
            model: "InvertedPendulum",
            set: &[
                REST[0],
                REST[1],
                REST[2],
                ("theta", 0.1),
                ("c", 0.0),
                ("h", 0.001),
            ],
            step: STEP,
        },
        PaperFigure {
            name: "figure5",
            title: "Figure 5 (example 2): c = 0.1, F = 0, theta(0) = 0.1",
            model: "InvertedPendulum",
            set: &[
                REST[0],
                REST[1],
                REST[2],
                ("theta", 0.1),
                ("c", 0.1),
                ("h", 0.001),
            ],
            step: STEP,
        },
        PaperFigure {
            name: "figure6",
            title: "Figure 6 (example 3): LQR, Q = diag(0,1,1,1), R = 1, theta(0) = 0.5",
            model: "InvertedPendulumLqr",
            set: &[
                REST[0],
                REST[1],
                REST[2],
                ("theta", 0.5),
                ("q_x", 0.0),
                ("r", 1.0),
            ],
            step: STEP,
        },
        PaperFigure {
            name: "figure7",
            title: "Figure 7 (example 4): LQR, Q = I, R = 1, w(0) = (-2, 2, 1, 0)",
            model: "InvertedPendulumLqr",
            set: &[
                ("x", -2.0),
                ("x_dot", 2.0),
                ("theta", 1.0),
                ("theta_dot", 0.0),
                ("q_x", 1.0),
                ("r", 1.0),
            ],
            step: STEP,
        },
        PaperFigure {
            name: "figure8",
            // Drawn from every RK2 step (0.001 s): at 0.01 s the 4 Hz spin is visibly jagged.
            title: "Figure 8: LQR, Q = I, R = 1, theta(0) = 1.5: the linear controller fails",
            model: "InvertedPendulumLqr",
            set: &[
                REST[0],
                REST[1],
                REST[2],
                ("theta", 1.5),
                ("q_x", 1.0),
                ("r", 1.0),
            ],
            step: 0.001,
        },
    ]
}

/// A run of one figure: the table (up to the FMU's last successful time) and, when the FMU
/// stopped early, why.
pub struct FigureRun {
    pub table: Table,
    pub failure: Option<String>,
    /// For a figure drawn from a finer step than the default experiment's ([`STEP`]) that ends
    /// early: where the run at [`STEP`] ends (a diverging state amplifies the rounding of the
    /// two grids, so the two end at different times).
    pub end_at_default_step: Option<f64>,
}

fn options(set: &[(&str, f64)], step: f64, outputs: &[&str]) -> Options {
    Options {
        start_time: Some(0.0),
        stop_time: Some(STOP_TIME),
        step: Some(step),
        start_values: set
            .iter()
            .map(|(n, v)| (n.to_string(), format!("{v:?}")))
            .collect(),
        outputs: Some(outputs.iter().map(|s| s.to_string()).collect()),
        ..Options::default()
    }
}

/// `figure`'s run with communication step `step`: the table, and the FMU's message if it
/// stopped early.
fn run_with_step(
    figure: &PaperFigure,
    fmu_dir: &Path,
    step: f64,
) -> Result<(Table, Option<String>), String> {
    let fmu = fmu_dir.join(format!("{}.fmu", figure.model));
    match master::simulate_fmu(&fmu, &options(figure.set, step, &["x", "theta", "F"])) {
        Ok(table) => Ok((table, None)),
        Err(f) => match f.partial {
            Some(table) if table.times.len() > 1 => Ok((table, Some(f.message))),
            _ => Err(format!("{}: {}", figure.name, f.message)),
        },
    }
}

/// Runs `figure` with the FMU in `fmu_dir`, recording x, theta and F.
pub fn run_figure(figure: &PaperFigure, fmu_dir: &Path) -> Result<FigureRun, String> {
    let (table, failure) = run_with_step(figure, fmu_dir, figure.step)?;
    let end_at_default_step = if failure.is_some() && figure.step != STEP {
        let (coarse, _) = run_with_step(figure, fmu_dir, STEP)?;
        coarse.times.last().copied()
    } else {
        None
    };
    Ok(FigureRun {
        table,
        failure,
        end_at_default_step,
    })
}

fn col(table: &Table, name: &str) -> Vec<f64> {
    table.column(name).unwrap_or_default()
}

/// Beyond these magnitudes a diverging run is cut in the plot (the FMU itself runs on until the
/// state overflows).
const CUT_X: f64 = 100.0;
const CUT_THETA: f64 = 20.0;

/// The SVG of a figure run.
pub fn figure_svg(figure: &PaperFigure, run: &FigureRun) -> String {
    let t = run.table.times.clone();
    let (x, theta, f) = (
        col(&run.table, "x"),
        col(&run.table, "theta"),
        col(&run.table, "F"),
    );
    let mut n = t.len();
    let mut note = None;
    if let Some(message) = &run.failure {
        let last = t.last().copied().unwrap_or(0.0);
        if let Some(k) = (0..n).find(|&k| x[k].abs() > CUT_X || theta[k].abs() > CUT_THETA) {
            n = k;
        }
        note = Some(if n < t.len() {
            let shown = t[n.saturating_sub(1)];
            format!(
                "Diverges: plotted up to t = {shown:.2} s (|x| > {CUT_X} m or |theta| > {CUT_THETA} rad after it); the FMU stops at t = {}.",
                readme::stop_times(run)
            )
        } else {
            format!(
                "The FMU stops at t = {} s: {}",
                readme::time(last),
                message.lines().next().unwrap_or("")
            )
        });
    }
    let series = |name: &str, y: &[f64], color: &'static str| Series {
        name: name.into(),
        t: t[..n].to_vec(),
        y: y[..n].to_vec(),
        color,
        dashed: false,
    };
    let panels = [
        Panel {
            ylabel: "x (m)".into(),
            series: vec![series("x", &x, "#1f77b4")],
            log: false,
        },
        Panel {
            ylabel: "theta (rad)".into(),
            series: vec![series("theta", &theta, "#d62728")],
            log: false,
        },
        Panel {
            ylabel: "F (N)".into(),
            series: vec![series("F", &f, "#2ca02c")],
            log: false,
        },
    ];
    svg::plot(figure.title, &panels, note.as_deref())
}

/// The communication steps of the co-simulation comparison.
pub const COSIM_STEPS: [f64; 3] = [0.1, 0.01, 0.001];
/// The closed-loop reference is recorded on this grid (its internal RK2 step is 0.001 s).
pub const REFERENCE_STEP: f64 = 0.001;
/// Example 4's initial state.
pub const EXAMPLE4: [(&str, f64); 4] = [
    ("x", -2.0),
    ("x_dot", 2.0),
    ("theta", 1.0),
    ("theta_dot", 0.0),
];

/// One row of the co-simulation error table.
#[derive(Clone, Debug)]
pub struct CosimRow {
    pub step: f64,
    /// Max over the co-simulation's communication points of |co-simulation - closed loop|.
    pub err_x: f64,
    pub err_theta: f64,
    pub err_f: f64,
    /// The co-simulation's trajectory (time, x, theta).
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub theta: Vec<f64>,
    /// |theta error| at each point of `t`.
    pub theta_error: Vec<f64>,
}

/// The comparison: the closed-loop reference and one row per communication step.
pub struct CosimComparison {
    pub reference: Table,
    pub rows: Vec<CosimRow>,
}

/// Example 4 (Q = I, R = 1, 0 to 10 s): `InvertedPendulumLqr` (control law at every RK2 stage,
/// h = 0.001) against `controller` + `plant` (`pendulum_system::pendulum_lqr`: controller stepped first,
/// the force held over each communication step) at each step of [`COSIM_STEPS`]. The errors are
/// taken at the co-simulation's communication points, where the closed loop's value is its
/// sample on the 0.001 s grid. `F` is the force applied over the step ending at the point.
pub fn cosim_comparison(fmu_dir: &Path) -> Result<CosimComparison, String> {
    let mut set: Vec<(&str, f64)> = EXAMPLE4.to_vec();
    set.extend([("q_x", 1.0), ("r", 1.0)]);
    let reference = master::simulate_fmu(
        &fmu_dir.join("InvertedPendulumLqr.fmu"),
        &options(&set, REFERENCE_STEP, &["x", "theta", "F"]),
    )
    .map_err(|f| format!("closed-loop reference: {}", f.message))?;
    let (rx, rtheta, rf) = (
        col(&reference, "x"),
        col(&reference, "theta"),
        col(&reference, "F"),
    );
    let system = pendulum_system::pendulum_lqr(fmu_dir);
    let mut rows = Vec::new();
    for &step in &COSIM_STEPS {
        let qualified: Vec<(String, f64)> = EXAMPLE4
            .iter()
            .map(|(n, v)| (format!("plant.{n}"), *v))
            .chain([
                ("controller.q_x".to_string(), 1.0),
                ("controller.r".to_string(), 1.0),
            ])
            .collect();
        let opts = Options {
            start_time: Some(0.0),
            stop_time: Some(STOP_TIME),
            step: Some(step),
            start_values: qualified
                .iter()
                .map(|(n, v)| (n.clone(), format!("{v:?}")))
                .collect(),
            outputs: Some(vec![
                "plant.x".into(),
                "plant.theta".into(),
                "controller.F".into(),
            ]),
            ..Options::default()
        };
        let table = master::simulate_system(&system, &opts)
            .map_err(|f| format!("co-simulation with step {step}: {}", f.message))?;
        let (x, theta, f) = (
            col(&table, "plant.x"),
            col(&table, "plant.theta"),
            col(&table, "controller.F"),
        );
        let mut row = CosimRow {
            step,
            err_x: 0.0,
            err_theta: 0.0,
            err_f: 0.0,
            t: table.times.clone(),
            x: x.clone(),
            theta: theta.clone(),
            theta_error: Vec::new(),
        };
        for (k, &t) in table.times.iter().enumerate() {
            let i = (t / REFERENCE_STEP).round() as usize;
            if i >= reference.times.len() || (reference.times[i] - t).abs() > 1e-9 {
                return Err(format!(
                    "co-simulation point t = {t} is not on the reference grid"
                ));
            }
            let et = (theta[k] - rtheta[i]).abs();
            row.err_x = row.err_x.max((x[k] - rx[i]).abs());
            row.err_theta = row.err_theta.max(et);
            // At t = 0 the co-simulated controller has not stepped yet (F = its start value).
            if k > 0 {
                row.err_f = row.err_f.max((f[k] - rf[i]).abs());
            }
            row.theta_error.push(et);
        }
        rows.push(row);
    }
    Ok(CosimComparison { reference, rows })
}

/// The error table in Markdown (what the README shows).
pub fn cosim_table(rows: &[CosimRow]) -> String {
    let mut out = String::from(
        "| communication step H (s) | max \\|Δx\\| (m) | max \\|Δtheta\\| (rad) | max \\|ΔF\\| (N) |\n|---|---|---|---|\n",
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {:.3e} | {:.3e} | {:.3e} |\n",
            r.step, r.err_x, r.err_theta, r.err_f
        ));
    }
    out
}

const COLORS: [&str; 3] = ["#d62728", "#ff7f0e", "#1f77b4"];

/// The comparison plot: theta(t) of every run, and |Δtheta|(t) on a log scale.
pub fn cosim_svg(c: &CosimComparison) -> String {
    let mut theta = vec![Series {
        name: "closed-loop FMU".into(),
        t: c.reference.times.clone(),
        y: col(&c.reference, "theta"),
        color: "black",
        dashed: false,
    }];
    let mut errors = Vec::new();
    for (r, color) in c.rows.iter().zip(COLORS) {
        theta.push(Series {
            name: format!("co-sim H = {}", r.step),
            t: r.t.clone(),
            y: r.theta.clone(),
            color,
            dashed: true,
        });
        errors.push(Series {
            name: format!("H = {}", r.step),
            t: r.t.clone(),
            y: r.theta_error.clone(),
            color,
            dashed: false,
        });
    }
    svg::plot(
        "Example 4: plant + controller co-simulated (zero-order hold) vs the closed-loop FMU",
        &[
            Panel {
                ylabel: "theta (rad)".into(),
                series: theta,
                log: false,
            },
            Panel {
                ylabel: "|Δtheta| (rad, log)".into(),
                series: errors,
                log: true,
            },
        ],
        None,
    )
}

/// Runs everything and writes `figure4.svg` … `figure8.svg`, `cosim_error.svg` and
/// `cosim_error.md` into `out`, and rewrites the generated blocks of `readme` (see [`readme`])
/// when given; returns the paths and the error table. Everything is computed before anything is
/// written: a run that fails (no FMUs in `fmu_dir`) leaves `out` as it was, and does not create
/// it.
pub fn write_all(
    fmu_dir: &Path,
    out: &Path,
    readme: Option<&Path>,
) -> Result<(Vec<PathBuf>, String), String> {
    let mut files: Vec<(PathBuf, String)> = Vec::new();
    let mut runs = Vec::new();
    for figure in paper_figures() {
        let run = run_figure(&figure, fmu_dir)?;
        files.push((
            out.join(format!("{}.svg", figure.name)),
            figure_svg(&figure, &run),
        ));
        runs.push((figure, run));
    }
    let comparison = cosim_comparison(fmu_dir)?;
    files.push((out.join("cosim_error.svg"), cosim_svg(&comparison)));
    let table = cosim_table(&comparison.rows);
    let md = format!(
        "# Co-simulation error (generated by `pendulum-fmu figures`)\n\n\
         Example 4 (Q = I, R = 1, 0 to 10 s): `LqrController` + `InvertedPendulum` co-simulated by \
         the master (controller stepped first: zero-order hold, no delay) against the closed-loop \
         `InvertedPendulumLqr` (control law at every RK2 stage). Maximum absolute differences at \
         the co-simulation's communication points; both integrate with h = 0.001 s.\n\n{table}"
    );
    files.push((out.join("cosim_error.md"), md));
    if let Some(path) = readme {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let text = readme::rewrite(&text, &readme::blocks(&runs, &table))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        files.push((path.to_path_buf(), text));
    }
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut written = Vec::new();
    for (path, text) in files {
        std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        written.push(path);
    }
    Ok((written, table))
}
