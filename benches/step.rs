//! Rows 1 and 2 of BENCHMARKS.md.
//!
//! Row 1: one RK2 step of the closed loop (nonlinear plant + LQR law at both stages), ns per step:
//! src/physics (`rk2_midpoint_step` + `CartPole::derivatives` + `GainSchedule::control`) against
//! the same arithmetic in plain C (benches/c/closed_loop.c, compiled here with `cc -O2`).
//!
//! Row 2: `fmi2DoStep(t, H)` with H = h = 1 ms through the C ABI of the FMU binary (dlopen, from
//! this Rust master) against the same model step called directly in Rust (`Model::do_step` of
//! `InvertedPendulumLqr`, no FMI layer); and the number of heap allocations on the step path,
//! counted by this binary's global allocator while the rlib's `fmi2DoStep` runs (the same code as
//! the shared library, linked in so that its allocations are visible).
//!
//! Row 2 for FMI 3.0: `fmi3DoStep` beside `fmi2DoStep`, the same model from the same binary in
//! the same run: alternating 1000-step batches (median of the per-pair ratios), and the number of
//! instructions per call counted by callgrind (deterministic, so not moved by the machine's load),
//! for the step and for `fmi3GetFloat64` / `fmi2GetReal` of the 4 states.
//!
//! Every timed batch starts from example 4's initial state and runs 1 s of simulated time, so
//! that the state never decays into the subnormal range here (that is row 6's subject).

mod support;

use criterion::{criterion_group, Criterion};
use pendulum_fmu::fmi2::{Clock, Model};
use pendulum_fmu::models::inverted_pendulum_lqr::InvertedPendulumLqr;
use pendulum_fmu::physics::cartpole::{CartPole, DrivenCartPole, State};
use pendulum_fmu::physics::lqr::{design_gain_schedule, LqrDesign, LqrFeedback};
use pendulum_fmu::physics::rk2::rk2_midpoint_step;
use std::hint::black_box;
use std::time::Duration;
use support::{record, CPlant, CountingAlloc, CpuInstant, CpuTime, Fmi, Fmi3};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc::new();

/// Example 4's initial state.
const W0: State = [-2.0, 2.0, 1.0, 0.0];
/// Steps per timed batch: 1 s at h = 1 ms.
const BATCH: usize = 1000;
const H: f64 = 1e-3;
/// The FMI layer's clock at the start of the experiment (t = 0), and at `t`.
const START: Clock = Clock {
    start: 0.0,
    now: 0.0,
};
fn at(t: f64) -> Clock {
    Clock { now: t, ..START }
}

fn paper_gain() -> [f64; 4] {
    match design_gain_schedule(&CartPole::PAPER, &LqrDesign::PAPER_DEFAULT, 0.0) {
        Ok(schedule) => schedule.gain_at(0.0),
        Err(e) => panic!("design: {e}"),
    }
}

/// `iters` steps in batches of [`BATCH`] from `W0`, timing only the stepping.
fn batched(iters: u64, mut batch: impl FnMut(usize)) -> Duration {
    let mut total = Duration::ZERO;
    let mut left = iters as usize;
    while left > 0 {
        let n = left.min(BATCH);
        let start = CpuInstant::now();
        batch(n);
        total += start.elapsed();
        left -= n;
    }
    total
}

fn row1_rk2_step(c: &mut Criterion<CpuTime>) {
    let plant = CartPole::PAPER;
    let schedule =
        design_gain_schedule(&plant, &LqrDesign::PAPER_DEFAULT, 0.0).expect("paper design");
    let k = paper_gain();
    let w_ref = [0.0; 4];
    let (_library, c_run) = support::c_floor();
    let c_plant = CPlant {
        M: plant.cart_mass,
        m: plant.pole_mass,
        l: plant.pole_length,
        I: plant.pole_inertia,
        g: plant.gravity,
        c: plant.pivot_friction,
        b: plant.cart_friction,
    };

    // Both sides compute the same numbers, up to the last bits of sin/cos (ours are the libm
    // crate's, src/physics/math.rs; the C side's are glibc's).
    let mut w_rust = W0;
    // The closed loop's vector field exactly as the FMU builds it (src/models/closed_loop.rs).
    let closed_loop = || DrivenCartPole {
        plant: &plant,
        force: LqrFeedback {
            schedule: &schedule,
            w_ref,
            disturbance: 0.0,
        },
    };
    let mut f = closed_loop();
    for i in 0..BATCH {
        rk2_midpoint_step(&mut f, i as f64 * H, &mut w_rust, H);
    }
    let mut w_c = W0;
    // SAFETY: pointers to a plant_t, 4 gains, 4 reference values and a 4-element state.
    unsafe {
        c_run(
            &c_plant,
            k.as_ptr(),
            w_ref.as_ptr(),
            H,
            BATCH as i64,
            w_c.as_mut_ptr(),
        )
    };
    for j in 0..4 {
        assert!(
            (w_rust[j] - w_c[j]).abs() <= 1e-12 * (1.0 + w_c[j].abs()),
            "Rust {w_rust:?} and C {w_c:?} disagree"
        );
    }

    let mut group = c.benchmark_group("row1_rk2_step");
    group.bench_function("rust_physics", |b| {
        b.iter_custom(|iters| {
            batched(iters, |n| {
                let mut w = black_box(W0);
                let mut f = closed_loop();
                for i in 0..n {
                    rk2_midpoint_step(&mut f, i as f64 * H, &mut w, H);
                }
                black_box(w);
            })
        })
    });
    group.bench_function("c_O2", |b| {
        b.iter_custom(|iters| {
            batched(iters, |n| {
                let mut w = black_box(W0);
                // SAFETY: as above.
                unsafe {
                    c_run(
                        &c_plant,
                        k.as_ptr(),
                        w_ref.as_ptr(),
                        H,
                        n as i64,
                        w.as_mut_ptr(),
                    )
                };
                black_box(w);
            })
        })
    });
    group.finish();
}

fn row2_allocations(_c: &mut Criterion<CpuTime>) {
    // Allocation check on the whole step path of the C ABI (the rlib's fmi2DoStep, linked in):
    // 10 s of H = h = 1 ms, after a first step (the gain is designed at initialization).
    let linked = Fmi::linked();
    {
        let fmu = linked.instantiate_closed_loop();
        fmu.initialize();
        assert_eq!(fmu.do_step(0.0, H), 0);
        let steps = if support::quick() { 100 } else { 10_000 };
        ALLOC.arm();
        for i in 1..=steps {
            assert_eq!(fmu.do_step(i as f64 * H, H), 0);
        }
        let (allocations, _) = ALLOC.disarm();
        record(
            "row2",
            "allocations_per_step",
            allocations as f64 / steps as f64,
        );
        assert_eq!(allocations, 0, "the step path allocated");
        // The same with the finite horizon (gain table interpolated on every stage).
        let fmu = linked.instantiate_closed_loop();
        fmu.set(inverted_pendulum_lqr_vr::horizon, 10.0);
        fmu.initialize();
        ALLOC.arm();
        for i in 0..steps {
            assert_eq!(fmu.do_step(i as f64 * H, H), 0);
        }
        let (allocations, _) = ALLOC.disarm();
        record(
            "row2",
            "allocations_per_step_finite_horizon",
            allocations as f64 / steps as f64,
        );
        assert_eq!(allocations, 0, "the finite-horizon step path allocated");
    }
}

/// Row 2 again, robust to a busy machine: alternating 1000-step batches of `fmi2DoStep` (dlopen)
/// and of the direct `Model::do_step`, each from the start values; the median over the pairs of
/// the per-step difference.
fn row2_paired(_c: &mut Criterion<CpuTime>) {
    let pairs = if support::quick() { 3 } else { 301 };
    let fmi = Fmi::load();
    let fmu = fmi.instantiate_closed_loop();
    fmu.initialize();
    let mut differences = Vec::with_capacity(pairs);
    for _ in 0..pairs {
        fmu.restart();
        let start = CpuInstant::now();
        for i in 0..BATCH {
            black_box(fmu.do_step(i as f64 * H, H));
        }
        let through_abi = start.elapsed();
        let mut model = InvertedPendulumLqr::default();
        model
            .exit_initialization(&START)
            .expect("exit initialization");
        let model = black_box(&mut model);
        let start = CpuInstant::now();
        for i in 0..BATCH {
            let _ = black_box(model.do_step(&at(i as f64 * H), H));
        }
        let direct = start.elapsed();
        differences.push((through_abi.as_nanos() as f64 - direct.as_nanos() as f64) / BATCH as f64);
    }
    differences.sort_by(f64::total_cmp);
    record(
        "row2",
        "paired_overhead_ns_per_step",
        format!("{:.1}", differences[differences.len() / 2]),
    );
}

/// `fmi2DoStep` through dlopen, with the per-batch reset kept out of the timing.
fn row2_timed(c: &mut Criterion<CpuTime>) {
    let fmi = Fmi::load();
    let fmu = fmi.instantiate_closed_loop();
    fmu.initialize();
    let mut group = c.benchmark_group("row2");
    group.bench_function("fmi2DoStep_c_abi", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut left = iters as usize;
            while left > 0 {
                let n = left.min(BATCH);
                fmu.restart();
                let start = CpuInstant::now();
                for i in 0..n {
                    black_box(fmu.do_step(i as f64 * H, H));
                }
                total += start.elapsed();
                left -= n;
            }
            total
        })
    });
    group.bench_function("model_do_step_direct", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut left = iters as usize;
            while left > 0 {
                let n = left.min(BATCH);
                let mut model = InvertedPendulumLqr::default();
                model
                    .exit_initialization(&START)
                    .expect("exit initialization");
                let model = black_box(&mut model);
                let start = CpuInstant::now();
                for i in 0..n {
                    let _ = black_box(model.do_step(&at(i as f64 * H), H));
                }
                total += start.elapsed();
                left -= n;
            }
            total
        })
    });
    group.finish();
}

use pendulum_fmu::models::inverted_pendulum_lqr::vr as inverted_pendulum_lqr_vr;

/// The 4 states, read after every step by the instruction count's run.
const STATES: [u32; 4] = [
    inverted_pendulum_lqr_vr::x,
    inverted_pendulum_lqr_vr::x_dot,
    inverted_pendulum_lqr_vr::theta,
    inverted_pendulum_lqr_vr::theta_dot,
];

/// One 1000-step batch from the start values through `fmi2DoStep`, its CPU time.
fn fmi2_batch(fmu: &support::Instance) -> Duration {
    fmu.restart();
    let start = CpuInstant::now();
    for i in 0..BATCH {
        black_box(fmu.do_step(i as f64 * H, H));
    }
    start.elapsed()
}

/// The same batch through `fmi3DoStep`.
fn fmi3_batch(fmu: &support::Instance3) -> Duration {
    fmu.restart();
    let start = CpuInstant::now();
    for i in 0..BATCH {
        black_box(fmu.do_step(i as f64 * H, H));
    }
    start.elapsed()
}

/// Row 2 for FMI 3.0, timed: 301 pairs of batches, the order alternating from pair to pair; the
/// medians of each side's time per step and of the per-pair ratio fmi3 / fmi2.
fn row2_fmi3_paired(_c: &mut Criterion<CpuTime>) {
    let pairs = if support::quick() { 3 } else { 301 };
    let (fmi2, fmi3) = (Fmi::load(), Fmi3::load());
    let (fmu2, fmu3) = (
        fmi2.instantiate_closed_loop(),
        fmi3.instantiate_closed_loop(),
    );
    fmu2.initialize();
    fmu3.initialize();
    let (mut ns2, mut ns3, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for pair in 0..pairs {
        let (t2, t3) = if pair % 2 == 0 {
            let t2 = fmi2_batch(&fmu2);
            (t2, fmi3_batch(&fmu3))
        } else {
            let t3 = fmi3_batch(&fmu3);
            (fmi2_batch(&fmu2), t3)
        };
        ns2.push(t2.as_nanos() as f64 / BATCH as f64);
        ns3.push(t3.as_nanos() as f64 / BATCH as f64);
        ratios.push(t3.as_nanos() as f64 / t2.as_nanos() as f64);
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    record(
        "row2",
        "fmi2_paired_ns_per_step",
        format!("{:.1}", median(ns2)),
    );
    record(
        "row2",
        "fmi3_paired_ns_per_step",
        format!("{:.1}", median(ns3)),
    );
    record(
        "row2",
        "fmi3_over_fmi2_paired_ratio",
        format!("{:.3}", median(ratios)),
    );
}

/// Set in the environment of this binary's run under callgrind (see [`callgrind_child`]).
const CALLGRIND_CHILD: &str = "PENDULUM_BENCH_CALLGRIND_CHILD";

/// The program callgrind counts: one instance per standard, each initialized, then [`BATCH`]
/// steps from example 4's start, the 4 states read after each; both must end in the same state.
fn callgrind_child() {
    let (fmi2, fmi3) = (Fmi::load(), Fmi3::load());
    let (fmu2, fmu3) = (
        fmi2.instantiate_closed_loop(),
        fmi3.instantiate_closed_loop(),
    );
    fmu2.initialize();
    fmu3.initialize();
    let (mut w2, mut w3) = ([0.0; 4], [0.0; 4]);
    for i in 0..BATCH {
        assert_eq!(fmu2.do_step(i as f64 * H, H), 0, "fmi2DoStep {i}");
        fmu2.get_many(&STATES, &mut w2);
    }
    for i in 0..BATCH {
        assert_eq!(fmu3.do_step(i as f64 * H, H), 0, "fmi3DoStep {i}");
        fmu3.get(&STATES, &mut w3);
    }
    assert_eq!(
        w2, w3,
        "fmi2DoStep and fmi3DoStep ended in different states"
    );
}

/// Instructions per call executed inside `function`, from one run of [`callgrind_child`] under
/// `valgrind --tool=callgrind --toggle-collect=function` (collection is on only while `function`
/// runs, so the file's total is its inclusive count): everything it calls, and its own code
/// alone (the export with what is inlined into it, from `callgrind_annotate`).
fn instructions_per_call(function: &str) -> (f64, f64) {
    let out = support::target_dir()
        .join("bench-results")
        .join(format!("callgrind.{function}.out"));
    let exe = std::env::current_exe().expect("current_exe");
    let run = std::process::Command::new("valgrind")
        .args(["--tool=callgrind", "--collect-atstart=no", "-q"])
        .arg(format!("--toggle-collect={function}"))
        .arg(format!("--callgrind-out-file={}", out.display()))
        .arg(&exe)
        .env(CALLGRIND_CHILD, "1")
        .status()
        .unwrap_or_else(|e| panic!("running valgrind (apt-get install valgrind): {e}"));
    assert!(
        run.success(),
        "valgrind --tool=callgrind of {function} failed"
    );
    let text = std::fs::read_to_string(&out).expect("callgrind output");
    let total: u64 = text
        .lines()
        .find_map(|l| {
            l.strip_prefix("totals:")
                .or_else(|| l.strip_prefix("summary:"))
        })
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no totals in {}", out.display()));
    let own = own_instructions(&out, function);
    (total as f64 / BATCH as f64, own as f64 / BATCH as f64)
}

/// The instructions of `function`'s own code in a callgrind file: its line of
/// `callgrind_annotate --inclusive=no` (`  12,000 (1.30%)  ???:fmi2DoStep [.../lib...so]`).
fn own_instructions(file: &std::path::Path, function: &str) -> u64 {
    let annotate = std::process::Command::new("callgrind_annotate")
        .args(["--inclusive=no", "--threshold=100"])
        .arg(file)
        .output()
        .unwrap_or_else(|e| panic!("running callgrind_annotate (valgrind's): {e}"));
    assert!(annotate.status.success(), "callgrind_annotate failed");
    let listing = String::from_utf8_lossy(&annotate.stdout);
    let marker = format!(":{function} [");
    listing
        .lines()
        .find(|l| l.contains(&marker))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.replace(',', "").parse().ok())
        .unwrap_or_else(|| {
            panic!(
                "no line for {function} in callgrind_annotate of {}",
                file.display()
            )
        })
}

/// Row 2 for FMI 3.0, counted: instructions per `fmi2DoStep` / `fmi3DoStep` and per read of the
/// 4 states (`fmi2GetReal` / `fmi3GetFloat64`), inclusive and of the export's own code.
fn row2_fmi3_instructions(_c: &mut Criterion<CpuTime>) {
    for (key, function) in [
        ("fmi2DoStep", "fmi2DoStep"),
        ("fmi3DoStep", "fmi3DoStep"),
        ("fmi2GetReal_4", "fmi2GetReal"),
        ("fmi3GetFloat64_4", "fmi3GetFloat64"),
    ] {
        let (inclusive, own) = instructions_per_call(function);
        record(
            "row2",
            &format!("instructions_{key}"),
            format!("{inclusive:.1}"),
        );
        record(
            "row2",
            &format!("own_instructions_{key}"),
            format!("{own:.1}"),
        );
    }
}

fn config() -> Criterion<CpuTime> {
    Criterion::default()
        .with_measurement(CpuTime)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! {
    name = benches;
    config = config();
    targets = row1_rk2_step, row2_allocations, row2_paired, row2_timed, row2_fmi3_paired,
        row2_fmi3_instructions
}

/// criterion's `criterion_main!`, except in the run under callgrind, which only steps.
fn main() {
    if std::env::var_os(CALLGRIND_CHILD).is_some() {
        callgrind_child();
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
