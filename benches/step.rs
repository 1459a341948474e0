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
//! Every timed batch starts from example 4's initial state and runs 1 s of simulated time, so
//! that the state never decays into the subnormal range here (that is row 6's subject).

mod support;

use criterion::{criterion_group, criterion_main, Criterion};
use pendulum_fmu::fmi2::{Clock, Model};
use pendulum_fmu::models::inverted_pendulum_lqr::InvertedPendulumLqr;
use pendulum_fmu::physics::cartpole::{CartPole, DrivenCartPole, State};
use pendulum_fmu::physics::lqr::{design_gain_schedule, LqrDesign, LqrFeedback};
use pendulum_fmu::physics::rk2::rk2_midpoint_step;
use std::hint::black_box;
use std::time::Duration;
use support::{record, CPlant, CountingAlloc, CpuInstant, CpuTime, Fmi};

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

fn config() -> Criterion<CpuTime> {
    Criterion::default()
        .with_measurement(CpuTime)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! {
    name = benches;
    config = config();
    targets = row1_rk2_step, row2_allocations, row2_paired, row2_timed
}
criterion_main!(benches);
