//! The co-simulation master (`pendulum_fmu_tools::master`, the `simulate` command) on our three FMUs,
//! packaged here from the freshly built cdylib, checked against independent references: the
//! reference plant of tests/common (docs/model.md's equations and RK2, not src/physics), the FMU's own
//! documented behaviour, and the CLI's exit status and messages on the error paths.

#[path = "../../tests/common/mod.rs"]
mod common;

use common::{Plant, PAPER};
use pendulum_fmu::models::{documentation, REGISTRY};
use pendulum_fmu_tools::master::{
    self, Component, Connection, Failure, InputTable, Options, System, Table,
};
use pendulum_fmu_tools::package;
use pendulum_fmu_tools::pendulum_system;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// This process's scratch directory, `target/tmp/master-<pid>`; those of finished processes are
/// removed.
fn scratch_root() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
        if let Ok(entries) = std::fs::read_dir(tmp) {
            for entry in entries.flatten() {
                let name = entry.file_name().to_string_lossy().into_owned();
                if let Some(pid) = name.strip_prefix("master-") {
                    if !Path::new("/proc").join(pid).exists() {
                        let _ = std::fs::remove_dir_all(entry.path());
                    }
                }
            }
        }
        let dir = tmp.join(format!("master-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch dir");
        dir
    })
}

/// The three FMUs, packaged once per test process from the cdylib under test.
fn fmu_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = scratch_root().join("fmu");
        let library = common::library_path();
        for factory in REGISTRY {
            let info = factory.info;
            let html = documentation::index_html(info, &package::description_of(info));
            package::write_fmu(info, &library, &dir, &html).expect("package the FMU");
        }
        dir
    })
}

fn fmu(name: &str) -> PathBuf {
    fmu_dir().join(format!("{name}.fmu"))
}

fn options(stop: f64, step: f64, set: &[(&str, f64)]) -> Options {
    Options {
        stop_time: Some(stop),
        step: Some(step),
        start_values: set
            .iter()
            .map(|(n, v)| (n.to_string(), v.to_string()))
            .collect(),
        ..Options::default()
    }
}

fn run(name: &str, options: &Options) -> Table {
    master::simulate_fmu(&fmu(name), options)
        .unwrap_or_else(|f: Failure| panic!("{name}: {}", f.message))
}

fn col(table: &Table, name: &str) -> Vec<f64> {
    table
        .column(name)
        .unwrap_or_else(|| panic!("no column {name} in {:?}", table.names))
}

fn state_at(table: &Table, prefix: &str, i: usize) -> [f64; 4] {
    std::array::from_fn(|j| {
        col(
            table,
            &format!("{prefix}{}", ["x", "x_dot", "theta", "theta_dot"][j]),
        )[i]
    })
}

/// The plant's state after one communication step `h` of the FMU: ceil(h / 0.001) equal RK2
/// substeps (README), the force held.
fn plant_step(plant: &Plant, w: [f64; 4], h: f64, force: f64) -> [f64; 4] {
    let n = (h / 0.001 - 1e-9).ceil() as usize;
    plant.simulate(w, h / n as f64, n, &|_| force)
}

#[test]
fn header_and_grid_follow_the_cross_check_format() {
    let table = run("InvertedPendulumLqr", &options(1.0, 0.01, &[]));
    let csv = table.to_csv();
    let header = csv.lines().next().expect("a header");
    assert_eq!(
        header,
        r#""time","x","x_dot","theta","theta_dot","F","E","K_x","K_x_dot","K_theta","K_theta_dot""#
    );
    assert_eq!(csv.lines().count(), 1 + 101);
    for (i, t) in table.times.iter().enumerate() {
        assert_eq!(*t, i as f64 * 0.01, "communication point {i}");
    }
    // Every number reads back exactly.
    let last: Vec<f64> = csv
        .lines()
        .last()
        .expect("rows")
        .split(',')
        .map(|f| f.parse().expect("a number"))
        .collect();
    assert_eq!(last[0], 1.0);
    assert_eq!(&last[1..], table.rows[100].as_slice());
}

#[test]
fn the_closed_loop_fmu_balances_example_4_from_its_defaults() {
    let table = run("InvertedPendulumLqr", &Options::default());
    // DefaultExperiment: 0 to 10 s, step 0.01.
    assert_eq!(table.times.len(), 1001);
    assert_eq!(*table.times.last().expect("rows"), 10.0);
    let w0 = state_at(&table, "", 0);
    assert_eq!(w0, [-2.0, 2.0, 1.0, 0.0]);
    let w = state_at(&table, "", 1000);
    assert!(
        w.iter().all(|v| v.abs() < 1e-2),
        "not balanced at 10 s: {w:?}"
    );
    let k = [col(&table, "K_x")[0], col(&table, "K_theta")[0]];
    common::assert_rel(k[0], common::K_EXAMPLE_4[0], 1e-6, "K_x");
    common::assert_rel(k[1], common::K_EXAMPLE_4[2], 1e-6, "K_theta");
}

#[test]
fn the_plant_alone_follows_the_reference_rk2() {
    let table = run("InvertedPendulum", &options(2.0, 0.01, &[("theta", 0.3)]));
    let mut w = [0.0, 0.0, 0.3, 0.0];
    for i in 0..table.times.len() {
        let got = state_at(&table, "", i);
        for j in 0..4 {
            common::assert_close(got[j], w[j], 1e-11, &format!("row {i} state {j}"));
        }
        common::assert_close(col(&table, "E")[i], PAPER.energy(&got), 1e-12, "energy");
        if i + 1 < table.times.len() {
            w = plant_step(&PAPER, w, table.times[i + 1] - table.times[i], 0.0);
        }
    }
}

#[test]
fn the_system_gives_the_plant_the_controllers_force_held_over_each_step() {
    // Gauss-Seidel, controller first: over [t_i, t_i + H] the plant feels F = -K w(t_i), which
    // the controller reports at t_i + H.
    let system = pendulum_system::pendulum_lqr(fmu_dir());
    let h = 0.02;
    let table = master::simulate_system(
        &system,
        &options(3.0, h, &[("plant.theta", 0.4), ("plant.x", 0.5)]),
    )
    .unwrap_or_else(|f| panic!("{}", f.message));
    assert_eq!(table.times.len(), 151);
    let k: [f64; 4] = std::array::from_fn(|j| {
        col(
            &table,
            &format!(
                "controller.{}",
                ["K_x", "K_x_dot", "K_theta", "K_theta_dot"][j]
            ),
        )[0]
    });
    let force = col(&table, "controller.F");
    let mut w = [0.5, 0.0, 0.4, 0.0];
    for i in 0..table.times.len() {
        let got = state_at(&table, "plant.", i);
        for j in 0..4 {
            common::assert_close(got[j], w[j], 1e-10, &format!("row {i} state {j}"));
        }
        if i + 1 < table.times.len() {
            let f = common::lqr_force(&k, &w);
            common::assert_close(
                force[i + 1],
                f,
                1e-10,
                &format!("F reported at row {}", i + 1),
            );
            w = plant_step(&PAPER, w, table.times[i + 1] - table.times[i], f);
        }
    }
    let end = state_at(&table, "plant.", 150);
    assert!(end[2].abs() < 0.05, "balanced: {end:?}");
}

#[test]
fn the_sampled_system_approaches_the_closed_loop_fmu_as_the_step_shrinks() {
    let set_closed = [("x", 0.0), ("x_dot", 0.0), ("theta", 0.5)];
    let closed = run("InvertedPendulumLqr", &options(2.0, 0.1, &set_closed));
    let theta_closed = col(&closed, "theta");
    let mut errors = Vec::new();
    for h in [0.1, 0.01, 0.001] {
        let sys = master::simulate_system(
            &pendulum_system::pendulum_lqr(fmu_dir()),
            &options(2.0, h, &[("plant.theta", 0.5)]),
        )
        .unwrap_or_else(|f| panic!("{}", f.message));
        let theta = col(&sys, "plant.theta");
        let every = (0.1 / h).round() as usize;
        let err = (0..theta_closed.len())
            .map(|i| (theta[i * every] - theta_closed[i]).abs())
            .fold(0.0, f64::max);
        errors.push(err);
    }
    assert!(
        errors[0] > 5.0 * errors[1] && errors[1] > 5.0 * errors[2],
        "no convergence: {errors:?}"
    );
    assert!(errors[2] < 1e-3, "{errors:?}");
}

#[test]
fn an_input_table_drives_the_disturbance_input() {
    // A constant table equals the same value as a start value of the input...
    let constant = InputTable::parse("time,F_disturbance\n0,0.5\n").expect("table");
    let mut with_table = options(1.0, 0.01, &[]);
    with_table.input = Some(constant);
    let a = run("InvertedPendulumLqr", &with_table);
    let b = run(
        "InvertedPendulumLqr",
        &options(1.0, 0.01, &[("F_disturbance", 0.5)]),
    );
    assert_eq!(a.rows, b.rows);
    // ... and a step at 0.5 s changes nothing before it and everything after.
    let step = InputTable::parse("time,F_disturbance\n0,0\n0.5,0\n0.5,1\n1,1\n").expect("table");
    let mut with_step = options(1.0, 0.01, &[]);
    with_step.input = Some(step);
    let s = run("InvertedPendulumLqr", &with_step);
    let free = run("InvertedPendulumLqr", &options(1.0, 0.01, &[]));
    assert_eq!(s.rows[..=50], free.rows[..=50]);
    assert!(s.rows[51..]
        .iter()
        .zip(&free.rows[51..])
        .all(|(p, q)| p[0] != q[0]));
}

#[test]
fn a_user_system_with_explicit_connections_matches_the_built_in_one() {
    let mut connections: Vec<Connection> = ["x", "x_dot", "theta", "theta_dot"]
        .iter()
        .map(|v| Connection::parse(&format!("p.{v}=c.{v}")).expect("connection"))
        .collect();
    connections.push(Connection::parse("c.F=p.F").expect("connection"));
    let system = System {
        components: vec![
            Component {
                name: "c".into(),
                path: fmu("LqrController"),
            },
            Component {
                name: "p".into(),
                path: fmu("InvertedPendulum"),
            },
        ],
        connections,
    };
    let o = |prefix: &str| options(1.0, 0.05, &[(&format!("{prefix}.theta") as &str, 0.2)]);
    let mine =
        master::simulate_system(&system, &o("p")).unwrap_or_else(|f| panic!("{}", f.message));
    let built_in = master::simulate_system(&pendulum_system::pendulum_lqr(fmu_dir()), &o("plant"))
        .unwrap_or_else(|f| panic!("{}", f.message));
    assert_eq!(mine.rows, built_in.rows);
    assert_eq!(mine.names[0], "c.F");
}

#[test]
fn bad_systems_are_refused_with_a_reason() {
    let mut system = pendulum_system::pendulum_lqr(fmu_dir());
    system
        .connections
        .push(Connection::parse("plant.E=controller.x_ref").expect("connection"));
    system
        .connections
        .push(Connection::parse("plant.x=controller.x_ref").expect("connection"));
    let err = master::simulate_system(&system, &Options::default()).expect_err("twice");
    assert!(
        err.message.contains("controller.x_ref is connected twice"),
        "{}",
        err.message
    );
    let mut system = pendulum_system::pendulum_lqr(fmu_dir());
    system
        .connections
        .push(Connection::parse("controller.F=plant.x").expect("connection"));
    let err = master::simulate_system(&system, &Options::default()).expect_err("not an input");
    assert!(err.message.contains("not an input"), "{}", err.message);
    let err = master::simulate_fmu(&fmu("InvertedPendulum"), &options(1.0, 0.0, &[]))
        .expect_err("zero step");
    assert!(err.message.contains("step"), "{}", err.message);
}

#[test]
fn a_connection_from_anything_but_an_output_is_refused() {
    // controller.x is an input, controller.q_x a parameter: neither carries a value to feed on.
    for (source, causality) in [("controller.x", "input"), ("controller.q_x", "parameter")] {
        let mut system = pendulum_system::pendulum_lqr(fmu_dir());
        system.connections.retain(|c| c.to.1 != "F");
        system
            .connections
            .push(Connection::parse(&format!("{source}=plant.F")).expect("connection"));
        let err = master::simulate_system(&system, &Options::default()).expect_err(source);
        assert!(
            err.message.contains("the source is not an output")
                && err.message.contains(&format!("causality {causality}")),
            "{source}: {}",
            err.message
        );
    }
    let dir = fmu_dir();
    let controller = format!("controller={}", dir.join("LqrController.fmu").display());
    let plant = format!("plant={}", dir.join("InvertedPendulum.fmu").display());
    assert_fails_with(
        &[
            "simulate",
            &controller,
            &plant,
            "--connect",
            "controller.x=plant.F",
        ],
        "the source is not an output",
    );
}

// ---------------------------------------------------------------------------------------------
// The command line: exit status, messages, the CSV written.

fn cli_output(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pendulum-fmu"))
        .args(args)
        .output()
        .expect("run pendulum-fmu")
}

fn cli(args: &[&str]) -> (bool, String, String) {
    let out = cli_output(args);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn scratch(name: &str) -> PathBuf {
    scratch_root().join(name)
}

fn assert_fails_with(args: &[&str], needle: &str) {
    let (ok, _, stderr) = cli(args);
    assert!(!ok, "{args:?} succeeded");
    assert!(stderr.starts_with("error: "), "{args:?}: {stderr}");
    assert!(
        stderr.contains(needle),
        "{args:?}: expected {needle:?} in {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn cli_writes_the_csv_to_stdout_or_a_file() {
    let path = fmu("InvertedPendulumLqr");
    let p = path.to_str().expect("utf-8 path");
    let (ok, stdout, stderr) = cli(&[
        "simulate",
        p,
        "--set",
        "theta=0.5",
        "--stop-time",
        "0.1",
        "--step",
        "0.01",
    ]);
    assert!(ok, "{stderr}");
    assert!(
        stderr.is_empty(),
        "no progress bar (or anything) on a pipe: {stderr}"
    );
    let out = scratch("cli.csv");
    let o = out.to_str().expect("utf-8 path");
    let (ok, file_stdout, stderr) = cli(&[
        "simulate",
        p,
        "--set",
        "theta=0.5",
        "--stop-time",
        "0.1",
        "--step",
        "0.01",
        "--output",
        o,
    ]);
    assert!(ok, "{stderr}");
    assert!(file_stdout.is_empty());
    assert_eq!(std::fs::read_to_string(&out).expect("written"), stdout);
    let table = run(
        "InvertedPendulumLqr",
        &options(0.1, 0.01, &[("theta", 0.5)]),
    );
    assert_eq!(stdout, table.to_csv());
    let (ok, stdout, stderr) = cli(&[
        "simulate",
        p,
        "--stop-time",
        "0.02",
        "--step",
        "0.01",
        "--variables",
        "theta,F",
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.starts_with("\"time\",\"theta\",\"F\"\n"), "{stdout}");
    assert_eq!(stdout.lines().count(), 4);
}

#[test]
fn cli_runs_the_built_in_system() {
    let dir = fmu_dir().to_str().expect("utf-8 path");
    let (ok, stdout, stderr) = cli(&[
        "simulate",
        "--system",
        "pendulum-lqr",
        "--fmu-dir",
        dir,
        "--stop-time",
        "1",
        "--step",
        "0.05",
        "--set",
        "plant.theta=0.2",
    ]);
    assert!(ok, "{stderr}");
    let table = master::simulate_system(
        &pendulum_system::pendulum_lqr(fmu_dir()),
        &options(1.0, 0.05, &[("plant.theta", 0.2)]),
    )
    .unwrap_or_else(|f| panic!("{}", f.message));
    assert_eq!(stdout, table.to_csv());
}

#[test]
fn cli_reports_a_missing_file() {
    assert_fails_with(
        &["simulate", "/nonexistent/Nothing.fmu"],
        "/nonexistent/Nothing.fmu does not exist",
    );
}

#[test]
fn cli_reports_a_broken_zip() {
    let bytes = std::fs::read(fmu("LqrController")).expect("fmu");
    let broken = scratch("broken.fmu");
    std::fs::write(&broken, &bytes[..bytes.len() / 2]).expect("write");
    assert_fails_with(
        &["simulate", broken.to_str().expect("utf-8")],
        "cannot be read as a ZIP archive",
    );
}

/// A fresh, empty directory for the temporary folders of the runs given `TMPDIR=` it.
fn empty_tmpdir(name: &str) -> PathBuf {
    let dir = scratch(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("tmpdir");
    dir
}

fn entries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .expect("read tmpdir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn cli_refuses_a_truncated_binary_before_loading_it() {
    // The FMU's .so cut to half its size: the loader would map past the end (SIGBUS).
    let original = fmu("InvertedPendulum");
    let mut source =
        zip::ZipArchive::new(std::fs::File::open(&original).expect("fmu")).expect("zip");
    let path = scratch("truncated-binary.fmu");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).expect("create"));
    for i in 0..source.len() {
        let mut entry = source.by_index(i).expect("entry");
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut entry, &mut bytes).expect("read");
        if entry.name().ends_with(".so") {
            bytes.truncate(bytes.len() / 2);
        }
        zip.start_file(entry.name(), zip::write::SimpleFileOptions::default())
            .expect("entry");
        std::io::Write::write_all(&mut zip, &bytes).expect("write");
    }
    zip.finish().expect("finish");
    let tmp = empty_tmpdir("tmp-truncated");
    let out = Command::new(env!("CARGO_BIN_EXE_pendulum-fmu"))
        .args(["simulate", path.to_str().expect("utf-8")])
        .env("TMPDIR", &tmp)
        .output()
        .expect("run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.starts_with("error: cannot load binaries/linux64/InvertedPendulum.so of ")
            && stderr.contains("the file is truncated"),
        "{stderr}"
    );
    assert_eq!(
        entries(&tmp),
        Vec::<String>::new(),
        "the unpacked FMU is removed"
    );
}

#[test]
fn sigterm_ends_a_run_cleanly_with_the_rows_so_far() {
    let path = fmu("InvertedPendulumLqr");
    let tmp = empty_tmpdir("tmp-sigterm");
    let csv = scratch("sigterm.csv");
    let child = Command::new(env!("CARGO_BIN_EXE_pendulum-fmu"))
        .args([
            "simulate",
            path.to_str().expect("utf-8"),
            "--stop-time",
            "1e7",
        ])
        .args(["--step", "0.001", "--output", csv.to_str().expect("utf-8")])
        .env("TMPDIR", &tmp)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    // The rows are streamed: they appear in the file while the run goes on (which would take
    // hours); once there are some, SIGTERM.
    let rows_so_far =
        || std::fs::read(&csv).map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count());
    for _ in 0..3000 {
        if rows_so_far() > 10_000 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(rows_so_far() > 10_000, "no rows written while running");
    assert!(!entries(&tmp).is_empty(), "the run is still going");
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(killed.success());
    let out = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(128 + 15), "{stderr}");
    assert!(
        stderr.starts_with("error: interrupted by SIGTERM at t = "),
        "{stderr}"
    );
    assert_eq!(
        entries(&tmp),
        Vec::<String>::new(),
        "the unpacked FMU is removed"
    );
    let text = std::fs::read_to_string(&csv).expect("the rows so far");
    let rows: Vec<&str> = text.lines().collect();
    assert!(rows.len() > 10_000, "{} rows", rows.len());
    let last = rows[rows.len() - 1];
    assert_eq!(
        last.split(',').count(),
        rows[0].split(',').count(),
        "the last row is whole: {last}"
    );
}

#[test]
fn cli_ends_quietly_when_its_reader_goes_away() {
    // `simulate ... | head -1`: the reader takes the header and closes the pipe.
    let path = fmu("InvertedPendulumLqr");
    let mut child = Command::new(env!("CARGO_BIN_EXE_pendulum-fmu"))
        .args([
            "simulate",
            path.to_str().expect("utf-8"),
            "--stop-time",
            "100",
        ])
        .args(["--step", "0.001"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut stdout = std::io::BufReader::new(child.stdout.take().expect("stdout"));
    let mut header = String::new();
    std::io::BufRead::read_line(&mut stdout, &mut header).expect("read");
    assert!(header.starts_with("\"time\","), "{header}");
    drop(stdout);
    let out = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert_eq!(stderr, "", "nothing to say");
}

#[test]
fn cli_reports_a_zip_that_is_not_an_fmu() {
    let path = scratch("not-an-fmu.fmu");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).expect("create"));
    zip.start_file("readme.txt", zip::write::SimpleFileOptions::default())
        .expect("entry");
    std::io::Write::write_all(&mut zip, b"hello").expect("write");
    zip.finish().expect("finish");
    assert_fails_with(
        &["simulate", path.to_str().expect("utf-8")],
        "no modelDescription.xml",
    );
}

#[test]
fn cli_reports_an_fmu_without_a_linux_binary() {
    let path = scratch("no-binary.fmu");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).expect("create"));
    zip.start_file(
        "modelDescription.xml",
        zip::write::SimpleFileOptions::default(),
    )
    .expect("entry");
    let xml = pendulum_fmu::models::lqr_controller::MODEL_DESCRIPTION_XML;
    std::io::Write::write_all(&mut zip, xml.as_bytes()).expect("write");
    zip.finish().expect("finish");
    assert_fails_with(
        &["simulate", path.to_str().expect("utf-8")],
        "binaries/linux64/LqrController.so is missing",
    );
}

/// The exit code and stderr of a run.
fn cli_status(args: &[&str]) -> (Option<i32>, String) {
    let out = cli_output(args);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cli_takes_negative_numbers_as_values() {
    let path = fmu("InvertedPendulumLqr");
    let p = path.to_str().expect("utf-8 path");
    let (ok, stdout, stderr) = cli(&[
        "simulate",
        p,
        "--start-time",
        "-1",
        "--stop-time",
        "-0.5",
        "--step",
        "0.25",
    ]);
    assert!(ok, "{stderr}");
    let times: Vec<&str> = stdout
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap_or(""))
        .collect();
    assert_eq!(times, ["-1", "-0.75", "-0.5"], "{stdout}");
    // A negative value the command refuses is refused for what it is, with exit 1.
    for (args, needle) in [
        (vec!["--stop-time", "-1"], "the stop time (-1) must be"),
        (
            vec!["--step", "-0.01"],
            "the communication step (-0.01) must be positive",
        ),
        (
            vec!["--start-time", "-1", "--stop-time", "-2"],
            "the stop time (-2) must be",
        ),
    ] {
        let (code, stderr) = cli_status(&[&["simulate", p][..], &args].concat());
        assert_eq!(code, Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.starts_with("error: ") && stderr.contains(needle),
            "{args:?}: {stderr}"
        );
    }
    for option in ["--grid", "--threads", "--samples", "--seed"] {
        let (code, stderr) = cli_status(&["sweep", option, "-1"]);
        assert_eq!(code, Some(1), "{option}: {stderr}");
        assert!(
            stderr.starts_with("error: invalid value '-1' for '") && !stderr.contains("-- -1"),
            "{option}: {stderr}"
        );
    }
}

#[test]
fn cli_reports_a_refused_parameter_with_the_fmus_message() {
    let p = fmu("InvertedPendulum");
    assert_fails_with(
        &["simulate", p.to_str().expect("utf-8"), "--set", "M=-1"],
        "fmi2ExitInitializationMode returned fmi2Error",
    );
    assert_fails_with(
        &["simulate", p.to_str().expect("utf-8"), "--set", "M=-1"],
        "M > 0",
    );
    assert_fails_with(
        &["simulate", p.to_str().expect("utf-8"), "--set", "nope=1"],
        "no variable called \"nope\"",
    );
}

#[test]
fn cli_refuses_to_set_or_record_the_independent_variable() {
    for model in ["InvertedPendulum", "LqrController", "InvertedPendulumLqr"] {
        let p = fmu(model);
        let p = p.to_str().expect("utf-8");
        assert_fails_with(
            &["simulate", p, "--set", "time=1"],
            "--set time: time is the independent variable (causality independent), the simulation time: it cannot be set; use --start-time",
        );
        assert_fails_with(
            &["simulate", p, "--variables", "time"],
            "the independent variable (the time) is not recorded",
        );
    }
    // The default columns stay "time" and the outputs: the independent variable is not an output.
    let table = run("InvertedPendulumLqr", &options(0.1, 0.01, &[]));
    assert_eq!(table.names.iter().filter(|n| *n == "time").count(), 0);
}

#[test]
fn cli_figure_8_ends_at_the_last_successful_time_with_an_error() {
    let p = fmu("InvertedPendulumLqr");
    let out = scratch("figure8.csv");
    let args = [
        "simulate",
        p.to_str().expect("utf-8"),
        "--set",
        "x=0",
        "--set",
        "x_dot=0",
        "--set",
        "theta=1.5",
        "--output",
        out.to_str().expect("utf-8"),
    ];
    assert_fails_with(&args, "fmi2Discard");
    let (_, _, stderr) = cli(&args);
    assert!(stderr.contains("terminated the simulation"), "{stderr}");
    assert!(
        stderr.contains("diverged"),
        "the FMU's logged message: {stderr}"
    );
    let text = std::fs::read_to_string(&out).expect("the partial CSV");
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|f| f.parse().expect("number")).collect())
        .collect();
    let t_end = rows.last().expect("rows")[0];
    assert!(t_end > 1.0 && t_end < 10.0, "ends at {t_end}");
    assert!(rows.iter().flatten().all(|v| v.is_finite()));
    // The message names the same last successful time as the CSV's last row.
    assert!(
        stderr.contains(&format!("at t = {t_end} (last successful time)")),
        "{stderr}"
    );
}

// ---------------------------------------------------------------------------------------------
// The SSP.

fn ssp() -> &'static Path {
    static SSP: OnceLock<PathBuf> = OnceLock::new();
    SSP.get_or_init(|| pendulum_system::write_ssp(fmu_dir()).expect("write the SSP"))
}

const EXAMPLE_4: [(&str, f64); 3] = [
    ("plant.x", -2.0),
    ("plant.x_dot", 2.0),
    ("plant.theta", 1.0),
];

#[test]
fn the_ssp_runs_as_the_built_in_system_from_example_4() {
    let from_ssp = master::ssp::simulate_ssp(ssp(), &options(3.0, 0.01, &[]))
        .unwrap_or_else(|f| panic!("{}", f.message));
    let built_in = master::simulate_system(
        &pendulum_system::pendulum_lqr(fmu_dir()),
        &options(3.0, 0.01, &EXAMPLE_4),
    )
    .unwrap_or_else(|f| panic!("{}", f.message));
    assert_eq!(from_ssp.names, built_in.names);
    assert_eq!(from_ssp.times, built_in.times);
    assert_eq!(from_ssp.rows, built_in.rows);
    // Its DefaultExperiment (0 to 10 s) and the controller's step (0.01 s) by default; balanced.
    let default = master::ssp::simulate_ssp(ssp(), &Options::default())
        .unwrap_or_else(|f| panic!("{}", f.message));
    assert_eq!(default.times.len(), 1001);
    let end = state_at(&default, "plant.", 1000);
    assert!(end.iter().all(|v| v.abs() < 1e-2), "{end:?}");
}

#[test]
fn the_ssp_holds_both_fmus_and_start_values_on_the_command_line_win() {
    let mut archive = zip::ZipArchive::new(std::fs::File::open(ssp()).expect("open")).expect("zip");
    for name in ["LqrController", "InvertedPendulum"] {
        let mut entry = archive
            .by_name(&format!("resources/{name}.fmu"))
            .expect("the FMU is inside");
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut entry, &mut bytes).expect("read");
        assert_eq!(bytes, std::fs::read(fmu(name)).expect("fmu"), "{name}");
    }
    // The plant's initial state is bound through its start parameters (libcosim applies
    // bindings to parameters and inputs only), never through the outputs themselves.
    let bound = master::ssp::Ssp::read(ssp()).expect("read").start_values;
    for (state, value) in [
        ("x", "-2"),
        ("x_dot", "2"),
        ("theta", "1"),
        ("theta_dot", "0"),
    ] {
        let parameter = format!("plant.{state}_start");
        assert!(
            bound.iter().any(|(n, v)| *n == parameter && v == value),
            "{parameter} = {value} not in {bound:?}"
        );
        assert!(!bound.iter().any(|(n, _)| *n == format!("plant.{state}")));
    }
    let overridden = master::ssp::simulate_ssp(ssp(), &options(0.5, 0.05, &[("plant.theta", 0.2)]))
        .unwrap_or_else(|f| panic!("{}", f.message));
    let reference = master::simulate_system(
        &pendulum_system::pendulum_lqr(fmu_dir()),
        &options(
            0.5,
            0.05,
            &[
                ("plant.x", -2.0),
                ("plant.x_dot", 2.0),
                ("plant.theta", 0.2),
            ],
        ),
    )
    .unwrap_or_else(|f| panic!("{}", f.message));
    assert_eq!(overridden.rows, reference.rows);
}

#[test]
fn cli_runs_the_ssp_and_reports_a_bad_one() {
    let (ok, stdout, stderr) = cli(&[
        "simulate",
        ssp().to_str().expect("utf-8"),
        "--stop-time",
        "0.1",
        "--step",
        "0.05",
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.starts_with("\"time\",\"controller.F\","), "{stdout}");
    assert_eq!(stdout.lines().count(), 4);
    let fake = scratch("fake.ssp");
    std::fs::copy(fmu("InvertedPendulum"), &fake).expect("copy");
    assert_fails_with(
        &["simulate", fake.to_str().expect("utf-8")],
        "no SystemStructure.ssd",
    );
    let garbage = scratch("garbage.ssp");
    std::fs::write(&garbage, b"not a zip").expect("write");
    assert_fails_with(
        &["simulate", garbage.to_str().expect("utf-8")],
        "cannot be read as a ZIP archive",
    );
}
