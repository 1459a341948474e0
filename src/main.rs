//! The pendulum-fmu command line: `export` writes the FMUs, `simulate` runs FMUs (ours or any
//! FMI 2.0 Co-Simulation FMU) with the master of `pendulum_fmu::master`, `figures` regenerates
//! the paper's figures and the co-simulation error study (`pendulum_fmu::figures`).

use clap::{Parser, Subcommand};
use pendulum_fmu::figures;
use pendulum_fmu::master::{self, Component, Connection, InputTable, Options, System};
use pendulum_fmu::models::{documentation, REGISTRY};
use pendulum_fmu::package;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    version,
    about = "The cart-pole inverted pendulum with an LQR controller as FMI 2.0 FMUs"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write InvertedPendulum.fmu, LqrController.fmu and InvertedPendulumLqr.fmu (the paper's
    /// values as defaults), and InvertedPendulumLqr.ssp (plant + controller as an SSP 1.0 system).
    /// Beside each FMU: the FMI cross-check files <Model>_ref.opt, <Model>_in.csv and
    /// <Model>_ref.csv (the reference result, run by the master).
    Export {
        /// Where to write the .fmu files.
        #[arg(long, default_value = "target/fmu")]
        out: PathBuf,
        /// An FMI platform to put a binary in each FMU for: linux64 (x86-64 Linux, glibc 2.17
        /// or newer; the default) or win64 (x86-64 Windows 10 or newer; needs the cross
        /// toolchain of scripts/install-win64-toolchain.sh). Repeatable. Each binary is built by
        /// scripts/build-fmu-library.sh.
        #[arg(long = "platform", value_name = "NAME", default_value = "linux64")]
        platforms: Vec<String>,
        /// A linux64 shared library to package instead of building the portable one (export
        /// then says which glibc it needs, loudly when that is newer than 2.17).
        #[arg(long)]
        library: Option<PathBuf>,
    },
    /// Co-simulate an FMI 2.0 Co-Simulation FMU, or a system of connected FMUs, with a fixed
    /// communication step; write the result as CSV (FMI cross-check format: first column "time",
    /// quoted variable names, one row per communication point).
    ///
    /// One FMU: `simulate target/fmu/InvertedPendulumLqr.fmu --set theta=0.5`.
    /// An SSP 1.0 file: `simulate target/fmu/InvertedPendulumLqr.ssp` (its components step in
    /// document order; its parameter bindings apply before --set).
    /// A system: `simulate --system pendulum-lqr` (plant + LQR controller), or several FMUs as
    /// NAME=PATH with `--connect FROM.OUTPUT=TO.INPUT`; variables are then named INSTANCE.VARIABLE.
    /// The FMUs of a system step in the order given (Gauss-Seidel): before an FMU steps, its
    /// connected inputs take the current outputs of their sources.
    Simulate {
        /// The FMU (or, for a system, the FMUs as [NAME=]PATH; NAME defaults to the file stem).
        fmus: Vec<String>,
        /// A start value or parameter, set before initialization: NAME=VALUE (repeatable).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// Start time (default: the FMU's DefaultExperiment, else 0).
        #[arg(long)]
        start_time: Option<f64>,
        /// Stop time (default: the FMU's DefaultExperiment, else 1).
        #[arg(long)]
        stop_time: Option<f64>,
        /// Communication step (default: the FMU's DefaultExperiment stepSize).
        #[arg(long)]
        step: Option<f64>,
        /// Input signals: a CSV file, first column time, the others named after inputs (linear
        /// interpolation; a time given twice is a step, its second value applies from then on).
        #[arg(long)]
        input: Option<PathBuf>,
        /// Where to write the result (default: stdout).
        #[arg(long)]
        output: Option<PathBuf>,
        /// The recorded variables, comma-separated (default: every output).
        #[arg(long, value_delimiter = ',')]
        variables: Option<Vec<String>>,
        /// A built-in system instead of FMU files: `pendulum-lqr` = instances `controller`
        /// (LqrController.fmu, stepped first) and `plant` (InvertedPendulum.fmu), wired
        /// plant.{x,x_dot,theta,theta_dot} -> controller inputs and controller.F -> plant.F.
        #[arg(long, value_name = "NAME")]
        system: Option<String>,
        /// Where `--system` finds its FMUs.
        #[arg(long, default_value = "target/fmu")]
        fmu_dir: PathBuf,
        /// A connection of a system: FROM_INSTANCE.OUTPUT=TO_INSTANCE.INPUT (repeatable).
        #[arg(long = "connect", value_name = "FROM.OUTPUT=TO.INPUT")]
        connect: Vec<String>,
        /// Draw the progress bar (only when stderr is a terminal) once a run has lasted this
        /// many seconds.
        #[arg(long, value_name = "SECONDS", default_value_t = 0.5)]
        progress_after: f64,
    },
    /// Regenerate the paper's figures 4-8 (x, theta, F of examples 1-4 and figure 8) and the
    /// co-simulation error study (plant + controller with communication steps 0.1, 0.01,
    /// 0.001 s against the closed-loop FMU) as SVG files, running the exported FMUs through the
    /// master; write the error table to cosim_error.md and print it.
    Figures {
        /// Where to write the SVG and Markdown files.
        #[arg(long, default_value = "docs")]
        out: PathBuf,
        /// Where the exported FMUs are (run `export` first).
        #[arg(long, default_value = "target/fmu")]
        fmu_dir: PathBuf,
    },
    /// Run many simulations over a grid (or a random sample) of start values and parameters and
    /// classify each run: balanced, fell, diverged. Writes one CSV row per run and an SVG map.
    Sweep {
        /// A built-in sweep: roa (theta0 x theta_dot0, Q = I, R = 1), q_theta, r,
        /// pivot_friction, cart_friction (theta0 x the parameter), sampled (plant + controller
        /// co-simulated: theta0 x the communication step H).
        #[arg(long)]
        preset: Option<String>,
        /// Points per axis of a preset's grid.
        #[arg(long, default_value_t = 41)]
        grid: usize,
        /// The FMU to sweep (default: the preset's, from --fmu-dir).
        #[arg(long)]
        fmu: Option<PathBuf>,
        /// Where the presets find the FMUs.
        #[arg(long, default_value = "target/fmu")]
        fmu_dir: PathBuf,
        /// A swept variable, NAME=LO:HI:N (repeatable; replaces the preset's axes).
        #[arg(long = "vary", value_name = "NAME=LO:HI:N")]
        vary: Vec<String>,
        /// A start value or parameter for every run, NAME=VALUE (repeatable).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// A random sample of this many points within the axes' ranges instead of the grid.
        #[arg(long)]
        samples: Option<usize>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value_t = 10.0)]
        stop_time: f64,
        /// Communication step.
        #[arg(long, default_value_t = 0.01)]
        step: f64,
        /// Balanced: |theta| below this at the end ...
        #[arg(long, default_value_t = 0.05)]
        tol_theta: f64,
        /// ... and |x - x_ref| below this.
        #[arg(long, default_value_t = 0.05)]
        tol_x: f64,
        /// Worker threads (default: every core).
        #[arg(long)]
        threads: Option<usize>,
        #[arg(long, default_value = "target/sweep/sweep.csv")]
        output: PathBuf,
        /// The SVG map (two-axis sweeps).
        #[arg(long)]
        map: Option<PathBuf>,
        /// Do not run: write the sweep's plan (FMU, settings, every point) as JSON here, for
        /// another engine to run (examples/sweep_dask.py).
        #[arg(long)]
        plan: Option<PathBuf>,
        /// Do not run: draw --map from this sweep CSV (from this command or from Dask).
        #[arg(long)]
        from_csv: Option<PathBuf>,
    },
}

struct SweepArgs {
    preset: Option<String>,
    grid: usize,
    fmu: Option<PathBuf>,
    fmu_dir: PathBuf,
    vary: Vec<String>,
    set: Vec<String>,
    samples: Option<(usize, u64)>,
    stop_time: f64,
    step: f64,
    tol_theta: f64,
    tol_x: f64,
    threads: Option<usize>,
    output: PathBuf,
    map: Option<PathBuf>,
    plan: Option<PathBuf>,
    from_csv: Option<PathBuf>,
}

fn write_file(path: &std::path::Path, text: &str) -> Result<(), String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}

fn sweep(args: SweepArgs) -> Result<(), String> {
    use pendulum_fmu::sweep;
    let mut spec = match &args.preset {
        Some(name) => sweep::preset(name, &args.fmu_dir, args.grid)?,
        None => sweep::Spec {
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
        },
    };
    if let Some(fmu) = args.fmu {
        spec.fmu = fmu;
    }
    if !args.vary.is_empty() {
        spec.axes = args
            .vary
            .iter()
            .map(|v| sweep::Axis::parse(v))
            .collect::<Result<_, _>>()?;
        spec.mark = None;
    }
    for text in &args.set {
        let (name, value) = text
            .split_once('=')
            .ok_or(format!("--set {text}: expected NAME=VALUE"))?;
        let value: f64 = value
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or(format!("--set {text}: {value:?} is not a finite number"))?;
        spec.fixed.retain(|(n, _)| n != name);
        spec.fixed.push((name.to_string(), value));
    }
    (spec.stop_time, spec.step, spec.tol_theta, spec.tol_x) =
        (args.stop_time, args.step, args.tol_theta, args.tol_x);
    spec.samples = args.samples;
    let map_title = |runs: usize| {
        let model = if spec.system {
            "LqrController + InvertedPendulum, sampled (zero-order hold)".to_string()
        } else {
            spec.fmu
                .file_stem()
                .map_or(String::new(), |s| s.to_string_lossy().into_owned())
        };
        format!("{model}: outcome of {runs} runs")
    };
    if let Some(csv) = &args.from_csv {
        let text = std::fs::read_to_string(csv)
            .map_err(|e| format!("cannot read {}: {e}", csv.display()))?;
        let (names, runs) = sweep::from_csv(&text)?;
        let map = args
            .map
            .as_ref()
            .ok_or("--from-csv draws a map: give --map")?;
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
        return write_file(
            map,
            &sweep::map::svg(&map_title(runs.len()), &names, &runs, mark),
        );
    }
    if let Some(plan) = &args.plan {
        return write_file(plan, &sweep::plan_json(&spec));
    }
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
    let runs = sweep::run(&spec, threads, &show)?;
    let count = |o: sweep::Outcome| runs.iter().filter(|r| r.outcome == o).count();
    println!(
        "{} runs: {} balanced, {} fell, {} diverged",
        runs.len(),
        count(sweep::Outcome::Balanced),
        count(sweep::Outcome::Fell),
        count(sweep::Outcome::Diverged)
    );
    write_file(&args.output, &sweep::to_csv(&spec, &runs))?;
    if let Some(map) = args.map {
        if spec.axes.len() != 2 {
            return Err("--map needs a sweep over exactly two axes".into());
        }
        let names: Vec<String> = spec.axes.iter().map(|a| a.name.clone()).collect();
        write_file(
            &map,
            &sweep::map::svg(&map_title(runs.len()), &names, &runs, spec.mark.as_ref()),
        )?;
    }
    Ok(())
}

fn export(out: PathBuf, platforms: Vec<String>, library: Option<PathBuf>) -> Result<(), String> {
    let binaries = platform_binaries(&platforms, library)?;
    let carried: Vec<package::Platform> = binaries.iter().map(|b| b.platform).collect();
    for factory in REGISTRY {
        let info = factory.info;
        let html = documentation::index_html(info, &package::description_of(info));
        let path =
            package::write_fmu_for(info, &binaries, &out, &html).map_err(|e| e.to_string())?;
        println!(
            "wrote {} ({} {}; {})",
            path.display(),
            info.model_identifier,
            info.guid,
            names(&carried)
        );
    }
    let ssp = master::ssp::write_pendulum_lqr(&out)?;
    println!(
        "wrote {} (LqrController + InvertedPendulum, SSP 1.0)",
        ssp.display()
    );
    match package::Platform::current() {
        // The cross-check results are computed by running the FMUs just written.
        Some(here) if carried.contains(&here) => {
            for path in figures::cross_check::write_all(&out)? {
                println!("wrote {} (FMI cross-check)", path.display());
            }
        }
        _ => eprintln!(
            "note: no FMI cross-check files written: the FMUs carry no binary for this machine ({})",
            package::Platform::current_name()
        ),
    }
    Ok(())
}

fn names(platforms: &[package::Platform]) -> String {
    let names: Vec<&str> = platforms.iter().map(|p| p.name()).collect();
    names.join(" + ")
}

/// The binary of each requested platform (each built once, in `Platform::ALL` order).
fn platform_binaries(
    requested: &[String],
    library: Option<PathBuf>,
) -> Result<Vec<package::Binary>, String> {
    let mut platforms = requested
        .iter()
        .map(|name| package::Platform::parse(name))
        .collect::<Result<Vec<_>, _>>()?;
    platforms.sort();
    platforms.dedup();
    if library.is_some() && !platforms.contains(&package::Platform::Linux64) {
        return Err("--library is the linux64 library: add --platform linux64".into());
    }
    platforms
        .into_iter()
        .map(|platform| {
            let given = library
                .clone()
                .filter(|_| platform == package::Platform::Linux64);
            let binary = package::Binary {
                platform,
                library: match &given {
                    Some(path) => path.clone(),
                    None => build_library(platform)?,
                },
            };
            check_binary(&binary, given.is_some())?;
            Ok(binary)
        })
        .collect()
}

/// Runs scripts/build-fmu-library.sh of the source tree this executable was built from; its
/// progress goes to stderr, the library's path is the last line of its stdout.
fn build_library(platform: package::Platform) -> Result<PathBuf, String> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/build-fmu-library.sh");
    if !script.is_file() {
        return Err(format!(
            "cannot build the {} library: {} is missing (export builds from the source tree it was compiled in; pass --library PATH for linux64)",
            platform.name(),
            script.display()
        ));
    }
    let output = std::process::Command::new("bash")
        .arg(&script)
        .arg(platform.name())
        .stderr(std::process::Stdio::inherit())
        .output()
        .map_err(|e| format!("cannot run {}: {e}", script.display()))?;
    if !output.status.success() {
        return Err(format!(
            "building the {} library failed ({} {}: {})",
            platform.name(),
            script.display(),
            platform.name(),
            output.status
        ));
    }
    let stdout = String::from_utf8_lossy(&output.stdout);
    let path = stdout.lines().last().unwrap_or_default().trim();
    match Path::new(path) {
        p if p.is_file() => Ok(p.to_path_buf()),
        _ => Err(format!(
            "{} {} did not produce a library (it printed {path:?})",
            script.display(),
            platform.name()
        )),
    }
}

/// Refuses a binary of the wrong format, and a built linux64 one needing glibc above 2.17; a
/// `--library` given by the user above 2.17 is packaged with a warning that says so.
fn check_binary(binary: &package::Binary, given: bool) -> Result<(), String> {
    let shown = binary.library.display();
    let bytes = std::fs::read(&binary.library)
        .map_err(|e| format!("cannot read the FMU library {shown}: {e}"))?;
    match binary.platform {
        package::Platform::Win64 if !bytes.starts_with(b"MZ") => {
            Err(format!("{shown} is not a Windows DLL"))
        }
        package::Platform::Win64 => Ok(()),
        package::Platform::Linux64 => {
            let needs = package::elf::version_needs(&bytes)
                .map_err(|e| format!("{shown} is not a linux64 shared library: {e}"))?;
            let floor = package::elf::GLIBC_FLOOR;
            match package::elf::newest_glibc(&needs) {
                Some(needed) if needed > floor && !given => Err(format!(
                    "{shown} needs glibc {needed}, newer than the {floor} the FMUs promise: not packaged"
                )),
                Some(needed) if needed > floor => {
                    eprintln!(
                        "warning: {shown} needs glibc {needed} or newer (portable FMUs need at most {floor}): these FMUs load only on Linux with glibc {needed}+; `export` without --library builds a portable binary"
                    );
                    Ok(())
                }
                needed => {
                    let needed = needed.map_or("no versioned glibc".into(), |v| format!("glibc {v}+"));
                    println!("linux64 binary {shown}: needs {needed}");
                    Ok(())
                }
            }
        }
    }
}

fn run_figures(out: PathBuf, fmu_dir: PathBuf) -> Result<(), String> {
    let (written, table) = figures::write_all(&fmu_dir, &out)?;
    for path in written {
        println!("wrote {}", path.display());
    }
    print!("{table}");
    Ok(())
}

/// `NAME=PATH` or `PATH` (the name is then the file stem).
fn component(arg: &str) -> Component {
    if let Some((name, path)) = arg.split_once('=') {
        if !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Component {
                name: name.to_string(),
                path: PathBuf::from(path),
            };
        }
    }
    let path = PathBuf::from(arg);
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| arg.to_string());
    Component { name, path }
}

struct SimulateArgs {
    fmus: Vec<String>,
    set: Vec<String>,
    options: Options,
    input: Option<PathBuf>,
    output: Option<PathBuf>,
    system: Option<String>,
    fmu_dir: PathBuf,
    connect: Vec<String>,
}

fn write_result(table: &master::Table, output: Option<&Path>) -> Result<(), String> {
    let csv = table.to_csv();
    match output {
        Some(path) => {
            std::fs::write(path, csv).map_err(|e| format!("cannot write {}: {e}", path.display()))
        }
        None => {
            use std::io::Write;
            std::io::stdout()
                .lock()
                .write_all(csv.as_bytes())
                .map_err(|e| format!("cannot write to stdout: {e}"))
        }
    }
}

fn simulate(args: SimulateArgs) -> Result<(), String> {
    let mut options = args.options;
    for s in &args.set {
        let (name, value) = s
            .split_once('=')
            .ok_or_else(|| format!("--set {s}: expected NAME=VALUE"))?;
        options
            .start_values
            .push((name.trim().to_string(), value.to_string()));
    }
    if let Some(path) = &args.input {
        options.input = Some(InputTable::read(path)?);
    }
    options.progress = std::io::stderr().is_terminal();
    let result = match (&args.system, args.fmus.as_slice()) {
        (Some(name), []) => {
            if name != "pendulum-lqr" {
                return Err(format!(
                    "unknown system \"{name}\" (the built-in one is pendulum-lqr)"
                ));
            }
            if !args.connect.is_empty() {
                return Err("--system takes no --connect (its connections are built in)".into());
            }
            master::simulate_system(&System::pendulum_lqr(&args.fmu_dir), &options)
        }
        (Some(_), _) => return Err("--system takes no FMU files".into()),
        (None, []) => return Err("give an FMU file (or --system pendulum-lqr)".into()),
        (None, [one]) if args.connect.is_empty() && one.ends_with(".ssp") => {
            master::ssp::simulate_ssp(Path::new(one), &options)
        }
        (None, [one]) if args.connect.is_empty() && !one.contains('=') => {
            master::simulate_fmu(Path::new(one), &options)
        }
        (None, many) => {
            let connections = args
                .connect
                .iter()
                .map(|c| Connection::parse(c))
                .collect::<Result<Vec<_>, _>>()?;
            let system = System {
                components: many.iter().map(|a| component(a)).collect(),
                connections,
            };
            master::simulate_system(&system, &options)
        }
    };
    match result {
        Ok(table) => write_result(&table, args.output.as_deref()),
        Err(failure) => {
            if let Some(partial) = &failure.partial {
                if let Some(path) = &args.output {
                    write_result(partial, Some(path))?;
                    return Err(format!(
                        "{} (the result up to there is in {})",
                        failure.message,
                        path.display()
                    ));
                }
                write_result(partial, None)?;
            }
            Err(failure.message)
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Export {
            out,
            platforms,
            library,
        } => export(out, platforms, library),
        Command::Figures { out, fmu_dir } => run_figures(out, fmu_dir),
        Command::Simulate {
            fmus,
            set,
            start_time,
            stop_time,
            step,
            input,
            output,
            variables,
            system,
            fmu_dir,
            connect,
            progress_after,
        } => simulate(SimulateArgs {
            fmus,
            set,
            options: Options {
                start_time,
                stop_time,
                step,
                outputs: variables,
                progress_after: std::time::Duration::try_from_secs_f64(progress_after).ok(),
                ..Options::default()
            },
            input,
            output,
            system,
            fmu_dir,
            connect,
        }),
        Command::Sweep {
            preset,
            grid,
            fmu,
            fmu_dir,
            vary,
            set,
            samples,
            seed,
            stop_time,
            step,
            tol_theta,
            tol_x,
            threads,
            output,
            map,
            plan,
            from_csv,
        } => sweep(SweepArgs {
            preset,
            grid,
            fmu,
            fmu_dir,
            vary,
            set,
            samples: samples.map(|n| (n, seed)),
            stop_time,
            step,
            tol_theta,
            tol_x,
            threads,
            output,
            map,
            plan,
            from_csv,
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
