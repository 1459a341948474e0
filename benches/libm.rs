//! Row 9 of BENCHMARKS.md: what the `libm` crate (src/physics/math.rs: the same bits on every
//! platform) costs against the platform's C library (glibc here).
//!
//! Ours: the FMU binary as exported (default feature `portable-math`). Peer: the same source
//! built with `--no-default-features` (sin/cos/pow/hypot from glibc, nalgebra's too), which
//! benches/run.sh builds into target/bench-platform-libm and names in
//! `PENDULUM_PLATFORM_LIBM_LIBRARY`. Both are loaded into this process (dlopen) and timed
//! alternately, pair by pair; reported are the medians of each side and of the per-pair ratios:
//! - `fmi2DoStep` of InvertedPendulumLqr, H = h = 1 ms, 1000-step batches from example 4's start
//!   (one sin_cos per RK2 stage);
//! - instantiate → exit initialization: infinite horizon (the CARE: nalgebra's Schur and
//!   eigenvalues, hypot) and 10 s finite horizon (the sweep, its step-size rule's pow);
//! - per call, in this binary: math.rs's sin_cos, hypot and pow against std's.

mod support;

use pendulum_fmu::models::inverted_pendulum_lqr::vr;
use pendulum_fmu::physics::math;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;
use support::{record, CpuInstant, Fmi};

const H: f64 = 1e-3;
const BATCH: usize = 1000;

/// Medians over alternating pairs of timed batches: ours, the peer's, and of ours / peer's.
struct Paired {
    ours: f64,
    peer: f64,
    ratio: f64,
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// `pairs` pairs of one batch each (who goes first alternates), in ns per `per_batch` items.
fn paired(
    pairs: usize,
    per_batch: usize,
    mut ours: impl FnMut() -> Duration,
    mut peer: impl FnMut() -> Duration,
) -> Paired {
    let (mut a, mut b, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..pairs {
        let (x, y) = if i % 2 == 0 {
            let x = ours();
            (x, peer())
        } else {
            let y = peer();
            (ours(), y)
        };
        let (x, y) = (x.as_nanos() as f64, y.as_nanos() as f64);
        a.push(x / per_batch as f64);
        b.push(y / per_batch as f64);
        ratios.push(x / y);
    }
    Paired {
        ours: median(a),
        peer: median(b),
        ratio: median(ratios),
    }
}

fn save(key: &str, p: &Paired) {
    record("row9", &format!("{key}_ours_ns"), format!("{:.1}", p.ours));
    record("row9", &format!("{key}_peer_ns"), format!("{:.1}", p.peer));
    record("row9", &format!("{key}_ratio"), format!("{:.3}", p.ratio));
}

fn peer_library() -> PathBuf {
    let path = std::env::var_os("PENDULUM_PLATFORM_LIBM_LIBRARY").map(PathBuf::from);
    let path = path.expect(
        "PENDULUM_PLATFORM_LIBM_LIBRARY is not set: run ./benches/run.sh, which builds the peer",
    );
    // The two builds must really differ: only the peer imports the C library's sincos.
    let imports_sincos = |p: &PathBuf| {
        let bytes = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        bytes.windows(8).any(|w| w == b"\0sincos\0")
    };
    assert!(
        imports_sincos(&path),
        "{} does not import sincos",
        path.display()
    );
    let ours = support::library_path();
    assert!(!imports_sincos(&ours), "{} imports sincos", ours.display());
    path
}

fn steps(pairs: usize, ours: &Fmi, peer: &Fmi) {
    let (a, b) = (
        ours.instantiate_closed_loop(),
        peer.instantiate_closed_loop(),
    );
    let batch = |fmu: &support::Instance| {
        fmu.restart();
        let start = CpuInstant::now();
        for i in 0..BATCH {
            black_box(fmu.do_step(i as f64 * H, H));
        }
        start.elapsed()
    };
    save("step", &paired(pairs, BATCH, || batch(&a), || batch(&b)));
    // The two libraries' example 4 after 1 s: equal to within a few ulp, not necessarily bits.
    let state =
        |fmu: &support::Instance| [vr::x, vr::x_dot, vr::theta, vr::theta_dot].map(|v| fmu.get(v));
    let (wa, wb) = (state(&a), state(&b));
    let ulps = (0..4)
        .map(|j| (wa[j].to_bits() as i64 - wb[j].to_bits() as i64).unsigned_abs())
        .max()
        .unwrap_or(0);
    record("row9", "example4_1s_max_ulp_difference", ulps);
}

fn initializations(pairs: usize, ours: &Fmi, peer: &Fmi) {
    for (key, horizon) in [("init_infinite", 0.0), ("init_finite_10s", 10.0)] {
        let init = |fmi: &Fmi| {
            let start = CpuInstant::now();
            let fmu = fmi.instantiate_closed_loop();
            if horizon > 0.0 {
                fmu.set(vr::horizon, horizon);
            }
            fmu.initialize();
            let elapsed = start.elapsed();
            drop(black_box(fmu));
            elapsed
        };
        save(key, &paired(pairs, 1, || init(ours), || init(peer)));
    }
}

/// Per call over 1000 arguments: angles of a swinging pendulum and, for pow, the step-size
/// rule's norms.
fn calls(pairs: usize) {
    let angles: Vec<f64> = (0..BATCH)
        .map(|i| -3.0 + 6.0 * i as f64 / BATCH as f64)
        .collect();
    let time = |f: &dyn Fn(f64) -> f64| {
        let start = CpuInstant::now();
        let mut acc = 0.0;
        for &x in black_box(&angles) {
            acc += f(black_box(x));
        }
        black_box(acc);
        start.elapsed()
    };
    type Pair<'a> = (&'a str, &'a dyn Fn(f64) -> f64, &'a dyn Fn(f64) -> f64);
    let functions: [Pair; 3] = [
        (
            "call_sin_cos",
            &|x| {
                let (s, c) = math::sin_cos(x);
                s + c
            },
            &|x: f64| {
                let (s, c) = x.sin_cos();
                s + c
            },
        ),
        ("call_hypot", &|x| math::hypot(x, 0.7), &|x: f64| {
            x.hypot(0.7)
        }),
        (
            "call_pow",
            &|x| math::powf(4.0 + x, 1.0 / 16.0),
            &|x: f64| (4.0 + x).powf(1.0 / 16.0),
        ),
    ];
    for (key, ours, peer) in functions {
        save(
            key,
            &paired(pairs * 10, BATCH, || time(ours), || time(peer)),
        );
    }
}

fn main() {
    let pairs = if support::quick() { 3 } else { 301 };
    let peer_path = peer_library();
    let (ours, peer) = (Fmi::load(), Fmi::load_from(&peer_path));
    steps(pairs, &ours, &peer);
    initializations(pairs, &ours, &peer);
    calls(pairs);
}
