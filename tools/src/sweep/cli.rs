//! The `sweep` subcommand: its options (declared once, for clap) and what it does with them.

use super::{Axis, Outcome, Spec};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// Run many simulations over a grid (or a random sample) of start values and parameters and
/// classify each run: balanced, fell, diverged, refused. Writes one CSV row per run and an SVG map.
#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// A built-in sweep: roa (theta0 x theta_dot0, Q = I, R = 1), q_theta, r,
    /// pivot_friction, cart_friction (theta0 x the parameter), sampled (plant + controller
    /// co-simulated: theta0 x the communication step H).
    #[arg(long)]
    pub preset: Option<String>,
    /// Points per axis of a preset's grid.
    #[arg(long, default_value_t = 41, allow_negative_numbers = true)]
    pub grid: usize,
    /// The FMU to sweep (default: the preset's, from --fmu-dir).
    #[arg(long)]
    pub fmu: Option<PathBuf>,
    /// Where the presets find the FMUs.
    #[arg(long, default_value = "target/fmu")]
    pub fmu_dir: PathBuf,
    /// A swept variable, NAME=LO:HI:N (repeatable; replaces the preset's axes).
    #[arg(long = "vary", value_name = "NAME=LO:HI:N")]
    pub vary: Vec<String>,
    /// A start value or parameter for every run, NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// A random sample of this many points within the axes' ranges instead of the grid.
    #[arg(long, allow_negative_numbers = true)]
    pub samples: Option<usize>,
    /// The seed of --samples.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// Exactly the points of this CSV instead of a grid or a sample: a header naming the axes,
    /// one point per row (how a Dask worker runs its chunk of a plan).
    #[arg(long, value_name = "CSV")]
    pub points: Option<PathBuf>,
    /// Stop time of every run (start time 0).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub stop_time: f64,
    /// Communication step.
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    pub step: f64,
    /// Balanced: |theta| below this at the end ...
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true)]
    pub tol_theta: f64,
    /// ... and |x - x_ref| below this.
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true)]
    pub tol_x: f64,
    /// Worker threads (default: every core).
    #[arg(long, allow_negative_numbers = true)]
    pub threads: Option<usize>,
    /// The CSV of the runs.
    #[arg(long, default_value = "target/sweep/sweep.csv")]
    pub output: PathBuf,
    /// The SVG map (two-axis sweeps).
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Do not run: write the sweep's plan (FMU, settings, every point) as JSON here, for
    /// another engine to run (examples/sweep_dask.py). The settings are checked as for a run.
    #[arg(long)]
    pub plan: Option<PathBuf>,
    /// Do not run: draw --map from this sweep CSV (from this command or from Dask).
    #[arg(long)]
    pub from_csv: Option<PathBuf>,
    /// Write this run's results into the README block `<!-- sweep:PRESET -->` of this file
    /// (presets roa and sampled).
    #[arg(long)]
    pub readme: Option<PathBuf>,
}

fn write_file(path: &Path, text: &str) -> Result<(), String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}

fn read_file(path: &Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

/// `NAME=VALUE` with a finite number.
fn fixed_value(text: &str) -> Result<(String, f64), String> {
    let (name, value) = text
        .split_once('=')
        .ok_or(format!("--set {text}: expected NAME=VALUE"))?;
    let value: f64 = value
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .ok_or(format!("--set {text}: {value:?} is not a finite number"))?;
    Ok((name.to_string(), value))
}

/// The options' own mistakes, found before anything is loaded.
fn check_options(args: &SweepArgs) -> Result<(), String> {
    if args.grid == 0 {
        return Err("--grid 0: a grid needs at least 1 point per axis".into());
    }
    if args.samples == Some(0) {
        return Err("--samples 0: a sample needs at least 1 point".into());
    }
    for (name, tol) in [("--tol-theta", args.tol_theta), ("--tol-x", args.tol_x)] {
        if !(tol.is_finite() && tol > 0.0) {
            return Err(format!(
                "{name} {tol}: a tolerance must be a positive number"
            ));
        }
    }
    if args.threads == Some(0) {
        return Err("--threads 0: a sweep needs at least 1 thread".into());
    }
    Ok(())
}

/// The sweep the options describe (not yet checked against the FMU).
fn spec_of(args: &SweepArgs) -> Result<Spec, String> {
    check_options(args)?;
    let mut spec = match &args.preset {
        Some(name) => super::preset(name, &args.fmu_dir, args.grid)?,
        None => Spec {
            fmu: args.fmu.clone().ok_or("give --preset or --fmu")?,
            system: false,
            axes: Vec::new(),
            fixed: Vec::new(),
            stop_time: args.stop_time,
            step: args.step,
            tol_theta: args.tol_theta,
            tol_x: args.tol_x,
            samples: None,
            mark: None,
            given: None,
        },
    };
    if let Some(fmu) = &args.fmu {
        spec.fmu = fmu.clone();
    }
    if !args.vary.is_empty() {
        spec.axes = args
            .vary
            .iter()
            .map(|v| Axis::parse(v))
            .collect::<Result<_, _>>()?;
        spec.mark = None;
    }
    if let Some(path) = &args.points {
        if !args.vary.is_empty() || args.samples.is_some() {
            return Err("--points replaces the grid: give no --vary or --samples with it".into());
        }
        let (axes, points) = super::points_from_csv(&read_file(path)?)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        spec.axes = axes;
        spec.given = Some(points);
    }
    for text in &args.set {
        let (name, value) = fixed_value(text)?;
        spec.fixed.retain(|(n, _)| *n != name);
        spec.fixed.push((name, value));
    }
    (spec.stop_time, spec.step, spec.tol_theta, spec.tol_x) =
        (args.stop_time, args.step, args.tol_theta, args.tol_x);
    spec.samples = args.samples.map(|n| (n, args.seed));
    if args.map.is_some() && args.from_csv.is_none() && spec.axes.len() != 2 {
        return Err(format!(
            "--map needs a sweep over exactly two axes, this one has {}",
            spec.axes.len()
        ));
    }
    Ok(spec)
}

fn map_title(spec: &Spec, runs: usize) -> String {
    let model = if spec.system {
        "LqrController + InvertedPendulum, sampled (zero-order hold)".to_string()
    } else {
        spec.fmu
            .file_stem()
            .map_or(String::new(), |s| s.to_string_lossy().into_owned())
    };
    format!("{model}: outcome of {runs} runs")
}

/// `--from-csv`: the map of runs made elsewhere.
fn map_from_csv(spec: &Spec, csv: &Path, map: Option<&Path>) -> Result<(), String> {
    let map = map.ok_or("--from-csv draws a map: give --map")?;
    let (names, runs) = super::from_csv(&read_file(csv)?)?;
    if names.len() != 2 {
        return Err(format!(
            "{}: a map needs exactly two axes, the CSV has {}",
            csv.display(),
            names.len()
        ));
    }
    let mark = spec
        .mark
        .as_ref()
        .filter(|_| spec.axes.iter().map(|a| &a.name).eq(names.iter()));
    write_file(
        map,
        &super::map::svg(&map_title(spec, runs.len()), &names, &runs, mark),
    )
}

/// The sweep subcommand.
pub fn run(args: SweepArgs) -> Result<(), String> {
    let spec = spec_of(&args)?;
    if let Some(csv) = &args.from_csv {
        return map_from_csv(&spec, csv, args.map.as_deref());
    }
    if let Some(plan) = &args.plan {
        super::load(&spec)?;
        return write_file(plan, &super::plan_json(&spec));
    }
    let readme_block = match (&args.readme, &args.preset) {
        (None, _) => None,
        (Some(path), Some(p))
            if super::readme::PRESETS.contains(&p.as_str()) && args.vary.is_empty() =>
        {
            Some((path, p))
        }
        _ => {
            return Err(format!(
                "--readme needs an unchanged preset ({})",
                super::readme::PRESETS.join(", ")
            ))
        }
    };
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let terminal = std::io::stderr().is_terminal();
    let show = |done: usize, total: usize| {
        if terminal && (done == total || done % 25 == 0) {
            eprint!("\rsweep: {done}/{total} runs");
            if done == total {
                eprintln!();
            }
        }
    };
    let runs = super::run(&spec, threads, &show)?;
    if let Some((_, signal)) = crate::master::interrupt::received() {
        return Err(format!("interrupted by {signal}: no result written"));
    }
    let counts: Vec<String> = Outcome::ALL[..4]
        .iter()
        .map(|&o| {
            let n = runs.iter().filter(|r| r.outcome == o).count();
            format!("{n} {}", o.name())
        })
        .collect();
    println!("{} runs: {}", runs.len(), counts.join(", "));
    write_file(&args.output, &super::to_csv(&spec, &runs))?;
    if let Some(map) = &args.map {
        let names: Vec<String> = spec.axes.iter().map(|a| a.name.clone()).collect();
        write_file(
            map,
            &super::map::svg(
                &map_title(&spec, runs.len()),
                &names,
                &runs,
                spec.mark.as_ref(),
            ),
        )?;
    }
    if let Some((path, preset)) = readme_block {
        super::readme::write(path, preset, &spec, &runs)?;
        println!("wrote the block sweep:{preset} of {}", path.display());
    }
    Ok(())
}
