//! Sweeps: many simulations of one FMU over a grid (or a random sample) of start values and
//! parameters, each classified as balanced, fell, diverged or refused — where the paper's LQR
//! works and where it fails. One FMU instance per worker thread, through the C ABI (the master's
//! loader); the FMU is unpacked and loaded once.
//!
//! The CSV written here is the contract with the Dask entry point (examples/sweep_dask.py): the
//! axis columns, then `outcome`, `t_end`, `x_end`, `theta_end`, `message`. A Dask worker runs this
//! sweep on a chunk of the plan's points (`sweep --points`) and returns its CSV rows.

pub mod cli;
pub mod map;
pub mod readme;

use crate::master::{simulate_loaded, Connection, Fmu, Options};
use crate::pendulum_system;
use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// One swept variable: its name in the FMU and the values it takes.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub name: String,
    pub values: Vec<f64>,
}

impl Axis {
    /// `n` equally spaced values from `lo` to `hi` (both included).
    pub fn linspace(name: &str, lo: f64, hi: f64, n: usize) -> Axis {
        let values = match n {
            0 => Vec::new(),
            1 => vec![lo],
            // As a weighted mean of the ends, so that a range symmetric about 0 gives values
            // that are exact negatives of each other (the map's symmetry is then testable).
            _ => (0..n)
                .map(|i| (lo * (n - 1 - i) as f64 + hi * i as f64) / (n - 1) as f64)
                .collect(),
        };
        Axis {
            name: name.to_string(),
            values,
        }
    }

    /// `NAME=LO:HI:N`, as the command line takes it.
    pub fn parse(text: &str) -> Result<Axis, String> {
        let bad = || format!("--vary {text}: expected NAME=LO:HI:N (e.g. theta=-3:3:41)");
        let (name, range) = text.split_once('=').ok_or_else(bad)?;
        let parts: Vec<&str> = range.split(':').collect();
        let [lo, hi, n] = parts[..] else {
            return Err(bad());
        };
        let (lo, hi) = (
            lo.parse::<f64>().map_err(|_| bad())?,
            hi.parse::<f64>().map_err(|_| bad())?,
        );
        let n = n.parse::<usize>().map_err(|_| bad())?;
        if name.is_empty() || !lo.is_finite() || !hi.is_finite() || n == 0 {
            return Err(bad());
        }
        Ok(Axis::linspace(name, lo, hi, n))
    }
}

/// What a sweep runs.
#[derive(Clone, Debug)]
pub struct Spec {
    /// The FMU, or for `system` the directory of the exported FMUs.
    pub fmu: PathBuf,
    /// Instead of one FMU: the plant + controller system (sampled control, zero-order hold,
    /// controller stepped first); names are qualified, `plant.theta`, and an axis named `H` is
    /// the communication step.
    pub system: bool,
    /// The grid: every combination of the axes' values (the first axis varies slowest).
    pub axes: Vec<Axis>,
    /// Start values and parameters common to every run.
    pub fixed: Vec<(String, f64)>,
    pub stop_time: f64,
    /// Communication step.
    pub step: f64,
    /// Balanced means |wrap(theta)| < tol_theta and |x - x_ref| < tol_x at the end (upright
    /// after a full turn is balanced).
    pub tol_theta: f64,
    pub tol_x: f64,
    /// Instead of the grid: this many points drawn uniformly within the axes' ranges.
    pub samples: Option<(usize, u64)>,
    /// A point to mark on the map (e.g. figure 8's start), in axis coordinates.
    pub mark: Option<(f64, f64, String)>,
    /// Instead of the grid or a sample: exactly these points (a chunk of a distributed sweep).
    pub given: Option<Vec<Vec<f64>>>,
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Upright and back at the reference at the end, every step fine.
    Balanced,
    /// Finished, but not balanced (fell over, or still far away).
    Fell,
    /// A step failed: the state stopped being finite (fmi2Discard), or another FMU error.
    Diverged,
    /// The FMU refused the point's values before the first step (e.g. `M = 0`): the point is
    /// outside the model's domain, which says nothing about the controller.
    Refused,
    /// Never run to an outcome: the engine lost it (a Dask chunk that failed on every retry).
    Lost,
}

impl Outcome {
    pub const ALL: [Outcome; 5] = [
        Outcome::Balanced,
        Outcome::Fell,
        Outcome::Diverged,
        Outcome::Refused,
        Outcome::Lost,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Outcome::Balanced => "balanced",
            Outcome::Fell => "fell",
            Outcome::Diverged => "diverged",
            Outcome::Refused => "refused",
            Outcome::Lost => "lost",
        }
    }

    pub fn parse(text: &str) -> Option<Outcome> {
        Outcome::ALL.into_iter().find(|o| o.name() == text)
    }
}

/// One run: where it started (one value per axis) and how it ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    pub point: Vec<f64>,
    pub outcome: Outcome,
    pub t_end: f64,
    pub x_end: f64,
    pub theta_end: f64,
    /// Why a diverged run stopped or a refused one never started (the FMU's message).
    pub message: String,
}

impl Spec {
    /// Every point of the sweep, in order.
    pub fn points(&self) -> Vec<Vec<f64>> {
        if let Some(given) = &self.given {
            return given.clone();
        }
        if let Some((n, seed)) = self.samples {
            let mut rng = XorShift(seed.max(1));
            return (0..n)
                .map(|_| {
                    self.axes
                        .iter()
                        .map(|a| {
                            let (lo, hi) = range(&a.values);
                            lo + (hi - lo) * rng.unit()
                        })
                        .collect()
                })
                .collect();
        }
        let mut points = vec![Vec::new()];
        for axis in &self.axes {
            points = points
                .into_iter()
                .flat_map(|p| {
                    axis.values
                        .iter()
                        .map(move |v| [p.clone(), vec![*v]].concat())
                })
                .collect();
        }
        points
    }

    fn x_ref(&self) -> f64 {
        let name = if self.system {
            "controller.x_ref"
        } else {
            "x_ref"
        };
        self.fixed
            .iter()
            .find(|(n, _)| n == name)
            .map_or(0.0, |(_, v)| *v)
    }

    /// The recorded position and angle.
    fn outputs(&self) -> Vec<String> {
        let prefix = if self.system { "plant." } else { "" };
        vec![format!("{prefix}x"), format!("{prefix}theta")]
    }
}

/// The smallest and largest of `values`.
pub fn range(values: &[f64]) -> (f64, f64) {
    values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(*v), hi.max(*v))
        })
}

/// A small, reproducible generator for random samples (xorshift64*).
struct XorShift(u64);

impl XorShift {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The name of the axis that sets the communication step of a system sweep.
pub const STEP_AXIS: &str = "H";

/// The master's options for one run: the fixed values, then the point's (none for a probe).
fn options_for(spec: &Spec, point: &[f64]) -> Options {
    let mut start_values: Vec<(String, String)> = spec
        .fixed
        .iter()
        .map(|(n, v)| (n.clone(), format!("{v:?}")))
        .collect();
    let mut step = spec.step;
    for (axis, value) in spec.axes.iter().zip(point) {
        if spec.system && axis.name == STEP_AXIS {
            step = *value;
            continue;
        }
        start_values.retain(|(n, _)| *n != axis.name);
        start_values.push((axis.name.clone(), format!("{value:?}")));
    }
    Options {
        start_time: Some(0.0),
        stop_time: Some(spec.stop_time),
        step: Some(step),
        start_values,
        outputs: Some(spec.outputs()),
        ..Options::default()
    }
}

/// Runs one point on loaded FMUs.
fn run_point(
    spec: &Spec,
    fmus: &[(String, &Fmu)],
    connections: &[Connection],
    point: &[f64],
) -> Run {
    let options = options_for(spec, point);
    // A failure with no partial result came before the first step: the values were refused.
    let (table, message, refused) = match simulate_loaded(fmus, connections, &options) {
        Ok(table) => (Some(table), String::new(), false),
        Err(failure) => (
            failure.partial.clone(),
            failure.message,
            failure.partial.is_none(),
        ),
    };
    let last = table
        .as_ref()
        .and_then(|t| Some((*t.times.last()?, t.rows.last()?.clone())));
    let (t_end, x_end, theta_end) = match &last {
        Some((t, row)) if row.len() == 2 => (*t, row[0], row[1]),
        _ => (f64::NAN, f64::NAN, f64::NAN),
    };
    let outcome = if refused {
        Outcome::Refused
    } else if !message.is_empty() {
        Outcome::Diverged
    } else if wrap(theta_end).abs() < spec.tol_theta && (x_end - spec.x_ref()).abs() < spec.tol_x {
        Outcome::Balanced
    } else {
        Outcome::Fell
    };
    Run {
        point: point.to_vec(),
        outcome,
        t_end,
        x_end,
        theta_end,
        message,
    }
}

/// `theta - 2 pi round(theta / (2 pi))`: the angle from upright in `[-pi, pi]`, which the
/// classification looks at (docs/model.md, "Swing-up").
fn wrap(theta: f64) -> f64 {
    theta - TAU * (theta / TAU).round()
}

/// The FMUs of a sweep, unpacked and loaded once.
pub struct Loaded {
    fmus: Vec<(String, Fmu)>,
    connections: Vec<Connection>,
}

/// Loads the sweep's FMUs and refuses, before anything runs, what the user got wrong: no axis,
/// an unknown variable, settings the master refuses (a step or stop time `simulate` refuses, with
/// its message) and fixed values the FMU refuses, found by probing one run with the fixed values
/// alone. A point whose own values the FMU refuses is not an error: that run is `refused`.
pub fn load(spec: &Spec) -> Result<Loaded, String> {
    if spec.axes.is_empty() {
        return Err("a sweep needs at least one axis (--vary NAME=LO:HI:N or --preset)".into());
    }
    let (fmus, connections) = if spec.system {
        let system = pendulum_system::pendulum_lqr(&spec.fmu);
        let loaded = system
            .components
            .iter()
            .map(|c| Ok((c.name.clone(), Fmu::load(&c.path)?)))
            .collect::<Result<Vec<_>, String>>()?;
        (loaded, system.connections)
    } else {
        let fmu = Fmu::load(&spec.fmu)?;
        (
            vec![(fmu.description.model_identifier.clone(), fmu)],
            Vec::new(),
        )
    };
    let loaded = Loaded { fmus, connections };
    let fmus = loaded.borrowed();
    // The probe: the fixed values alone (their names and values as `simulate` checks them).
    if let Err(failure) = simulate_loaded(&fmus, &loaded.connections, &options_for(spec, &[])) {
        if failure.partial.is_none() {
            return Err(failure.message);
        }
    }
    for name in spec
        .axes
        .iter()
        .map(|a| &a.name)
        .chain(spec.fixed.iter().map(|(n, _)| n))
    {
        if spec.system && name == STEP_AXIS {
            continue;
        }
        let (fmu, variable) = match name.split_once('.') {
            Some((instance, variable)) if spec.system => {
                let fmu = fmus
                    .iter()
                    .find(|(n, _)| n == instance)
                    .ok_or(format!("no FMU instance \"{instance}\" in {name}"))?;
                (fmu.1, variable)
            }
            _ if spec.system => {
                return Err(format!(
                    "{name}: a system sweep names variables as INSTANCE.VARIABLE (plant.theta)"
                ))
            }
            _ => (fmus[0].1, name.as_str()),
        };
        fmu.variable(variable)?;
    }
    Ok(loaded)
}

impl Loaded {
    fn borrowed(&self) -> Vec<(String, &Fmu)> {
        self.fmus.iter().map(|(n, f)| (n.clone(), f)).collect()
    }
}

/// Runs every point of `spec` on `threads` worker threads (one FMU instance each at a time),
/// calling `progress(done, total)` as runs finish. A failing run is recorded and the sweep goes on.
pub fn run(
    spec: &Spec,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Run>, String> {
    let loaded = load(spec)?;
    let (fmus, connections) = (loaded.borrowed(), &loaded.connections);
    let points = spec.points();
    let results: Mutex<Vec<Option<Run>>> = Mutex::new(vec![None; points.len()]);
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, points.len().max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(point) = points.get(i) else { break };
                // A panic here would be a bug in a run, not in the sweep: record it and go on.
                let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    run_point(spec, &fmus, connections, point)
                }))
                .unwrap_or_else(|_| Run {
                    point: point.clone(),
                    outcome: Outcome::Diverged,
                    t_end: f64::NAN,
                    x_end: f64::NAN,
                    theta_end: f64::NAN,
                    message: "the run panicked".into(),
                });
                if let Ok(mut r) = results.lock() {
                    r[i] = Some(result);
                }
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, points.len());
            });
        }
    });
    let results = results
        .into_inner()
        .map_err(|_| "a sweep worker panicked".to_string())?;
    results
        .into_iter()
        .enumerate()
        .map(|(i, r)| r.ok_or(format!("run {i} was lost")))
        .collect()
}

/// The sweep's CSV: the axis columns, `outcome`, `t_end`, `x_end`, `theta_end`, `message` (why a
/// run diverged or was refused, in the FMU's words; empty otherwise).
pub fn to_csv(spec: &Spec, runs: &[Run]) -> String {
    let mut out: Vec<String> = spec.axes.iter().map(|a| quote(&a.name)).collect();
    out.extend(["outcome", "t_end", "x_end", "theta_end", "message"].map(quote));
    let mut text = out.join(",") + "\n";
    for r in runs {
        let mut row: Vec<String> = r.point.iter().map(|v| format!("{v:?}")).collect();
        row.push(r.outcome.name().to_string());
        row.extend([r.t_end, r.x_end, r.theta_end].map(|v| format!("{v:?}")));
        row.push(quote(&r.message.replace(['\n', '\r'], " ")));
        text += &(row.join(",") + "\n");
    }
    text
}

/// A CSV cell in double quotes (a quote inside doubled).
fn quote(text: &str) -> String {
    format!("\"{}\"", text.replace('"', "\"\""))
}

/// A data line of a CSV text: its row number (the first line after the header is row 1) and
/// its cells.
type CsvRow = (usize, Vec<String>);

/// The header and the data lines of a CSV text.
fn csv_rows(text: &str) -> Result<(Vec<String>, Vec<CsvRow>), String> {
    let mut records = crate::master::csv::records(text)?.into_iter();
    let (_, header) = records.next().ok_or("empty CSV")?;
    let rows = records.map(|(line, cells)| (line - 1, cells)).collect();
    Ok((header, rows))
}

fn number(row: usize, cell: &str) -> Result<f64, String> {
    cell.trim()
        .parse::<f64>()
        .map_err(|_| format!("row {row}: {cell:?} is not a number"))
}

/// Reads a sweep CSV back (from this command or from the Dask entry point; the `message`
/// column is optional, as in CSVs written before it existed).
pub fn from_csv(text: &str) -> Result<(Vec<String>, Vec<Run>), String> {
    let (header, rows) = csv_rows(text)?;
    let n_axes = header
        .iter()
        .position(|h| h == "outcome")
        .ok_or("the sweep CSV has no outcome column")?;
    let mut runs = Vec::new();
    for (k, cells) in rows {
        if cells.len() != n_axes + 4 && cells.len() != n_axes + 5 {
            return Err(format!(
                "row {k}: {} cells, expected {}",
                cells.len(),
                n_axes + 5
            ));
        }
        let point = cells[..n_axes]
            .iter()
            .map(|c| number(k, c))
            .collect::<Result<Vec<_>, _>>()?;
        let outcome = Outcome::parse(cells[n_axes].trim())
            .ok_or(format!("row {k}: unknown outcome {:?}", cells[n_axes]))?;
        runs.push(Run {
            point,
            outcome,
            t_end: number(k, &cells[n_axes + 1])?,
            x_end: number(k, &cells[n_axes + 2])?,
            theta_end: number(k, &cells[n_axes + 3])?,
            message: cells.get(n_axes + 4).cloned().unwrap_or_default(),
        });
    }
    Ok((header[..n_axes].to_vec(), runs))
}

/// Reads the points of `sweep --points`: a header naming the axes, one point per row. The axes
/// take the values that occur in their column (their range is the map's).
pub fn points_from_csv(text: &str) -> Result<(Vec<Axis>, Vec<Vec<f64>>), String> {
    let (names, rows) = csv_rows(text)?;
    if names.iter().any(|n| n.trim().is_empty()) {
        return Err("the header must name every axis".into());
    }
    let mut points = Vec::new();
    for (k, cells) in rows {
        if cells.len() != names.len() {
            return Err(format!(
                "row {k}: {} values for {} axes",
                cells.len(),
                names.len()
            ));
        }
        let point = cells
            .iter()
            .map(|c| number(k, c))
            .collect::<Result<Vec<_>, _>>()?;
        if let Some(v) = point.iter().find(|v| !v.is_finite()) {
            return Err(format!("row {k}: {v} is not a finite number"));
        }
        points.push(point);
    }
    let axes = names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let mut values: Vec<f64> = points.iter().map(|p| p[i]).collect();
            values.sort_by(f64::total_cmp);
            values.dedup();
            Axis {
                name: name.clone(),
                values,
            }
        })
        .collect();
    Ok((axes, points))
}

/// The sweep as JSON for another engine (examples/sweep_dask.py): the FMU, the settings, the
/// axes and every point.
#[derive(serde::Serialize)]
struct Plan<'a> {
    fmu: String,
    system: bool,
    stop_time: f64,
    step: f64,
    tol_theta: f64,
    tol_x: f64,
    x_ref: f64,
    /// An object whose keys keep the spec's order (the order the start values are set in).
    #[serde(serialize_with = "ordered_map")]
    fixed: &'a [(String, f64)],
    axes: Vec<&'a str>,
    points: Vec<Vec<f64>>,
}

fn ordered_map<S: serde::Serializer>(pairs: &&[(String, f64)], s: S) -> Result<S::Ok, S::Error> {
    s.collect_map(pairs.iter().map(|(name, value)| (name, value)))
}

/// `Plan` as pretty-printed JSON.
pub fn plan_json(spec: &Spec) -> String {
    let plan = Plan {
        fmu: spec.fmu.to_string_lossy().into_owned(),
        system: spec.system,
        stop_time: spec.stop_time,
        step: spec.step,
        tol_theta: spec.tol_theta,
        tol_x: spec.tol_x,
        x_ref: spec.x_ref(),
        fixed: &spec.fixed,
        axes: spec.axes.iter().map(|a| a.name.as_str()).collect(),
        points: spec.points(),
    };
    // Serializing plain numbers, strings and vectors into a String cannot fail.
    let mut json = serde_json::to_string_pretty(&plan).expect("a plan is always serializable");
    json.push('\n');
    json
}

/// The built-in sweeps (the README's map is the first).
pub fn preset(name: &str, fmu_dir: &Path, grid: usize) -> Result<Spec, String> {
    let closed_loop = fmu_dir.join("InvertedPendulumLqr.fmu");
    let start = |theta_dot: bool| {
        let mut fixed = vec![
            ("x".to_string(), 0.0),
            ("x_dot".to_string(), 0.0),
            ("theta_dot".to_string(), 0.0),
        ];
        if theta_dot {
            fixed.pop();
        }
        fixed
    };
    let base = |axes: Vec<Axis>, fixed: Vec<(String, f64)>| Spec {
        fmu: closed_loop.clone(),
        system: false,
        axes,
        fixed,
        stop_time: 10.0,
        step: 0.01,
        tol_theta: 0.05,
        tol_x: 0.05,
        samples: None,
        mark: None,
        given: None,
    };
    let theta = Axis::linspace("theta", 0.0, 3.0, grid);
    Ok(match name {
        // The region of attraction of the paper's controller (Q = I, R = 1), figure 8 marked.
        "roa" => Spec {
            mark: Some((1.5, 0.0, "figure 8".into())),
            ..base(vec![Axis::linspace("theta", -3.0, 3.0, grid), Axis::linspace("theta_dot", -10.0, 10.0, grid)], start(true))
        },
        // The boundary in theta0 as the weights change (theta_dot0 = 0).
        "q_theta" => base(vec![theta, Axis::linspace("q_theta", 0.1, 100.0, grid)], start(false)),
        "r" => base(vec![theta, Axis::linspace("r", 0.01, 10.0, grid)], start(false)),
        // ... and with friction, which the controller's linearisation includes.
        "pivot_friction" => base(vec![theta, Axis::linspace("c", 0.0, 0.5, grid)], start(false)),
        "cart_friction" => base(vec![theta, Axis::linspace("b", 0.0, 2.0, grid)], start(false)),
        // Sampled control: the plant + controller co-simulated with a zero-order hold, as the
        // communication step grows (H -> 0 is the closed loop's continuous control).
        "sampled" => Spec {
            fmu: fmu_dir.to_path_buf(),
            system: true,
            ..base(
                vec![Axis::linspace("plant.theta", 0.0, 3.0, grid), Axis::linspace(STEP_AXIS, 0.005, 0.2, grid)],
                ["plant.x", "plant.x_dot", "plant.theta_dot"].iter().map(|n| (n.to_string(), 0.0)).collect(),
            )
        },
        // The swing-up from every angle and rate of issue 14 (20 s), and the paper's LQR alone on
        // the same axes and time.
        "swing_up" | "roa_wide" => {
            let fmu = if name == "swing_up" { "InvertedPendulumSwingUp.fmu" } else { "InvertedPendulumLqr.fmu" };
            Spec {
                fmu: fmu_dir.join(fmu),
                stop_time: 20.0,
                ..base(
                    vec![Axis::linspace("theta", -PI, PI, grid), Axis::linspace("theta_dot", -10.0, 10.0, grid)],
                    start(true),
                )
            }
        }
        other => {
            return Err(format!(
                "unknown preset \"{other}\": the presets are roa, q_theta, r, pivot_friction, cart_friction, sampled, swing_up, roa_wide"
            ))
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_and_span_their_range() {
        let a = Axis::parse("theta=-3:3:7").expect("axis");
        assert_eq!(a.name, "theta");
        assert_eq!(a.values, vec![-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0]);
        for bad in [
            "theta",
            "theta=1:2",
            "=1:2:3",
            "theta=a:2:3",
            "theta=1:2:0",
            "theta=1:inf:3",
        ] {
            assert!(Axis::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_grid_is_every_combination_and_samples_stay_in_range() {
        let spec = Spec {
            axes: vec![
                Axis::linspace("a", 0.0, 1.0, 2),
                Axis::linspace("b", 5.0, 7.0, 3),
            ],
            ..preset("roa", Path::new("."), 3).expect("preset")
        };
        let points = spec.points();
        assert_eq!(points.len(), 6);
        assert_eq!(points[0], vec![0.0, 5.0]);
        assert_eq!(points[5], vec![1.0, 7.0]);
        let sampled = Spec {
            samples: Some((100, 42)),
            ..spec.clone()
        };
        let points = sampled.points();
        assert_eq!(points.len(), 100);
        assert!(points
            .iter()
            .all(|p| (0.0..=1.0).contains(&p[0]) && (5.0..=7.0).contains(&p[1])));
        assert_eq!(points, sampled.points(), "a seed gives the same sample");
    }

    #[test]
    fn the_csv_round_trips() {
        let spec = preset("roa", Path::new("."), 2).expect("preset");
        let runs = vec![
            Run {
                point: vec![0.5, -1.0],
                outcome: Outcome::Balanced,
                t_end: 10.0,
                x_end: 1e-3,
                theta_end: -2e-4,
                message: String::new(),
            },
            Run {
                point: vec![3.0, 10.0],
                outcome: Outcome::Diverged,
                t_end: 2.5,
                x_end: 1e20,
                theta_end: 3.0,
                message: "x".into(),
            },
        ];
        let (names, back) = from_csv(&to_csv(&spec, &runs)).expect("parse");
        assert_eq!(names, vec!["theta", "theta_dot"]);
        assert_eq!(back.len(), 2);
        assert_eq!(
            (back[0].outcome, back[1].outcome),
            (Outcome::Balanced, Outcome::Diverged)
        );
        assert_eq!(back[1].x_end, 1e20);
        assert_eq!(
            (back[0].message.as_str(), back[1].message.as_str()),
            ("", "x")
        );
    }

    #[test]
    fn a_message_with_commas_and_quotes_survives_the_csv() {
        let spec = Spec {
            axes: vec![Axis::linspace("M", 0.0, 0.0, 1)],
            ..preset("roa", Path::new("."), 2).expect("preset")
        };
        let message = "fmi2ExitInitializationMode: invalid \"M\" = 0, the rule is M > 0";
        let runs = vec![Run {
            point: vec![0.0],
            outcome: Outcome::Refused,
            t_end: f64::NAN,
            x_end: f64::NAN,
            theta_end: f64::NAN,
            message: message.into(),
        }];
        let (_, back) = from_csv(&to_csv(&spec, &runs)).expect("parse");
        assert_eq!(
            (back[0].outcome, back[0].message.as_str()),
            (Outcome::Refused, message)
        );
    }

    #[test]
    fn given_points_name_their_axes_and_replace_the_grid() {
        let (axes, points) =
            points_from_csv("\"theta\",\"theta_dot\"\n0.5,-1.0\n-0.5,2\n").expect("points");
        assert_eq!(axes[0].name, "theta");
        assert_eq!(axes[1].values, vec![-1.0, 2.0]);
        assert_eq!(points, vec![vec![0.5, -1.0], vec![-0.5, 2.0]]);
        for bad in ["\"a\"\n1,2\n", "\"a\"\nx\n", "\"a\"\nNaN\n", "\"\"\n1\n"] {
            assert!(points_from_csv(bad).is_err(), "{bad}");
        }
    }
}
