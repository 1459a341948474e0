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
        /// The FMU shared library to package (default: libpendulum_fmu.so beside this executable,
        /// which `cargo run --release` builds).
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
        #[arg(long, allow_negative_numbers = true)]
        start_time: Option<f64>,
        /// Stop time (default: the FMU's DefaultExperiment, else 1).
        #[arg(long, allow_negative_numbers = true)]
        stop_time: Option<f64>,
        /// Communication step (default: the FMU's DefaultExperiment stepSize).
        #[arg(long, allow_negative_numbers = true)]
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
        #[arg(
            long,
            value_name = "SECONDS",
            default_value_t = 0.5,
            allow_negative_numbers = true
        )]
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
        /// The README whose generated blocks (`<!-- figures:NAME -->` ... `<!-- /figures:NAME -->`)
        /// take the numbers of these runs; `none` to leave every README alone.
        #[arg(long, default_value = "README.md")]
        readme: PathBuf,
    },
    /// Run many simulations over a grid (or a random sample) of start values and parameters and
    /// classify each run: balanced, fell, diverged, refused. Writes one CSV row per run and an SVG
    /// map.
    Sweep(pendulum_fmu::sweep::cli::SweepArgs),
}

fn default_library() -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot locate this executable: {e}"))?;
    let dir = exe.parent().ok_or("this executable has no directory")?;
    Ok(dir.join("libpendulum_fmu.so"))
}

fn export(out: PathBuf, library: Option<PathBuf>) -> Result<(), String> {
    let library = match library {
        Some(l) => l,
        None => default_library()?,
    };
    if !library.is_file() {
        return Err(format!(
            "the FMU library {} does not exist: build it with `cargo build --release` (or pass --library)",
            library.display()
        ));
    }
    for factory in REGISTRY {
        let info = factory.info;
        let html = documentation::index_html(info, &package::description_of(info));
        let path = package::write_fmu(info, &library, &out, &html).map_err(|e| e.to_string())?;
        println!(
            "wrote {} ({} {})",
            path.display(),
            info.model_identifier,
            info.guid
        );
    }
    let ssp = master::ssp::write_pendulum_lqr(&out)?;
    println!(
        "wrote {} (LqrController + InvertedPendulum, SSP 1.0)",
        ssp.display()
    );
    for path in figures::cross_check::write_all(&out)? {
        println!("wrote {} (FMI cross-check)", path.display());
    }
    Ok(())
}

fn run_figures(out: PathBuf, fmu_dir: PathBuf, readme: PathBuf) -> Result<(), String> {
    let readme = (readme.as_os_str() != "none").then_some(readme.as_path());
    let (written, table) = figures::write_all(&fmu_dir, &out, readme)?;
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

/// Runs what the arguments name, streaming its rows into `sink`.
fn run_simulation(
    args: &SimulateArgs,
    options: &Options,
    sink: &mut dyn master::RowSink,
) -> Result<(), String> {
    match (&args.system, args.fmus.as_slice()) {
        (Some(name), []) => {
            if name != "pendulum-lqr" {
                return Err(format!(
                    "unknown system \"{name}\" (the built-in one is pendulum-lqr)"
                ));
            }
            if !args.connect.is_empty() {
                return Err("--system takes no --connect (its connections are built in)".into());
            }
            master::simulate_system_to(&System::pendulum_lqr(&args.fmu_dir), options, sink)
        }
        (Some(_), _) => Err("--system takes no FMU files".into()),
        (None, []) => Err("give an FMU file (or --system pendulum-lqr)".into()),
        (None, [one]) if args.connect.is_empty() && one.ends_with(".ssp") => {
            master::ssp::simulate_ssp_to(Path::new(one), options, sink)
        }
        (None, [one]) if args.connect.is_empty() && !one.contains('=') => {
            master::simulate_fmu_to(Path::new(one), options, sink)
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
            master::simulate_system_to(&system, options, sink)
        }
    }
}

/// The CSV writer of `simulate`: to the file `output` (opened at the first row) or stdout.
fn csv_writer(output: Option<&Path>) -> master::CsvWriter<Box<dyn std::io::Write>> {
    use std::io::BufWriter;
    const BUFFER: usize = 1 << 16;
    match output {
        Some(path) => {
            let (path, what) = (path.to_path_buf(), path.display().to_string());
            master::CsvWriter::new(
                move || {
                    let file = std::fs::File::create(&path)?;
                    Ok(Box::new(BufWriter::with_capacity(BUFFER, file)) as Box<dyn std::io::Write>)
                },
                &what,
            )
        }
        None => master::CsvWriter::new(
            || {
                let out = std::io::stdout().lock();
                Ok(Box::new(BufWriter::with_capacity(BUFFER, out)) as Box<dyn std::io::Write>)
            },
            "stdout",
        ),
    }
}

fn simulate(args: SimulateArgs) -> Result<(), String> {
    let mut options = args.options.clone();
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
    let mut csv = csv_writer(args.output.as_deref());
    let result = run_simulation(&args, &options, &mut csv).and(csv.flush());
    match result {
        // `simulate ... | head`: the reader has what it wanted; that ends the run, quietly.
        Err(_) if csv.reader_gone() => Ok(()),
        Err(message) if csv.rows() > 0 => {
            let _ = csv.flush();
            match &args.output {
                Some(path) => Err(format!(
                    "{message} (the result up to there is in {})",
                    path.display()
                )),
                None => Err(message),
            }
        }
        other => other,
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // A usage error is a bad input like any other: `error: ...` and exit 1 (clap's default
        // is 2); --help and --version print and succeed.
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::FAILURE
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    if !matches!(cli.command, Command::Export { .. }) {
        // The commands that run simulations end them cleanly on SIGINT/SIGTERM (their loops
        // check the flag); `export` keeps the default action, so Ctrl-C stops it at once.
        master::interrupt::install();
    }
    let result = match cli.command {
        Command::Export { out, library } => export(out, library),
        Command::Figures {
            out,
            fmu_dir,
            readme,
        } => run_figures(out, fmu_dir, readme),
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
        Command::Sweep(args) => pendulum_fmu::sweep::cli::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            match master::interrupt::received() {
                // As a shell reports a process ended by a signal: 128 + its number.
                Some((signal, _)) => ExitCode::from(128 + signal as u8),
                None => ExitCode::FAILURE,
            }
        }
    }
}
