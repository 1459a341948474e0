//! Row 4(a) of BENCHMARKS.md: 10 s of example 4 at a 1 ms communication step, driven by a native
//! master (this Rust libloading loop: instantiate, initialize, 10 000 x fmi2DoStep + fmi2GetReal
//! of the four states, free), for our InvertedPendulumLqr and for the same closed loop written in
//! Python and exported with pythonfmu (benches/python/InvertedPendulumLqrPy.py).
//!
//! The pythonfmu FMU is built and unpacked by benches/run.sh; its directory is passed in
//! `PENDULUM_PYFMU_DIR`. Without it only our side runs.

mod support;

use criterion::{criterion_group, criterion_main, Criterion};
use libloading::Library;
use pendulum_fmu::models::inverted_pendulum_lqr::vr;
use std::ffi::{c_char, c_int, c_void, CString};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;
use support::{record, CpuTime, Fmi};

const STEP: f64 = 1e-3;

fn steps() -> usize {
    if support::quick() {
        100
    } else {
        10_000
    }
}

/// The importer's logger, declared with its fixed arguments only (the FMU passes "%s"-style
/// formats; nothing is printed). On x86-64 System V a variadic call passes the fixed arguments
/// exactly as a non-variadic one, so this function may be called as `fmi2CallbackLogger`.
unsafe extern "C" fn quiet_logger(
    _env: *mut c_void,
    _instance: *const c_char,
    _status: c_int,
    _category: *const c_char,
    _message: *const c_char,
) {
}

extern "C" {
    fn calloc(n: usize, size: usize) -> *mut c_void;
    fn free(p: *mut c_void);
}

unsafe extern "C" fn allocate(n: usize, size: usize) -> *mut c_void {
    // SAFETY: libc's calloc, as FMI 2.0 specifies allocateMemory.
    unsafe { calloc(n, size) }
}

unsafe extern "C" fn release(p: *mut c_void) {
    // SAFETY: `p` came from `allocate` (or is NULL).
    unsafe { free(p) }
}

#[repr(C)]
struct Callbacks {
    logger: unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char),
    allocate: unsafe extern "C" fn(usize, usize) -> *mut c_void,
    free: unsafe extern "C" fn(*mut c_void),
    step_finished: *const c_void,
    environment: *mut c_void,
}

type Instantiate = unsafe extern "C" fn(
    *const c_char,
    c_int,
    *const c_char,
    *const c_char,
    *const Callbacks,
    c_int,
    c_int,
) -> *mut c_void;
type Setup = unsafe extern "C" fn(*mut c_void, c_int, f64, f64, c_int, f64) -> c_int;
type Unary = unsafe extern "C" fn(*mut c_void) -> c_int;
type Free = unsafe extern "C" fn(*mut c_void);
type GetReal = unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut f64) -> c_int;
type DoStep = unsafe extern "C" fn(*mut c_void, f64, f64, c_int) -> c_int;

/// An unpacked FMU (any FMI 2.0 CS binary), with the value references of x, x_dot, theta,
/// theta_dot read from its modelDescription.xml.
struct Unpacked {
    _library: Library,
    guid: CString,
    resources: CString,
    states: [u32; 4],
    instantiate: Instantiate,
    setup: Setup,
    enter: Unary,
    exit: Unary,
    terminate: Unary,
    free: Free,
    get_real: GetReal,
    do_step: DoStep,
}

macro_rules! symbol {
    ($library:expr, $name:literal) => {{
        // SAFETY: an FMI 2.0 function of the FMU's binary, typed as in fmi2FunctionTypes.h; the
        // library is kept alive in `Unpacked`.
        unsafe { *$library.get(concat!($name, "\0").as_bytes()).expect($name) }
    }};
}

impl Unpacked {
    fn open(dir: &Path) -> Unpacked {
        let xml = std::fs::read_to_string(dir.join("modelDescription.xml"))
            .expect("modelDescription.xml");
        let description =
            pendulum_fmu_schema::ModelDescription::parse(&xml).expect("modelDescription.xml");
        let identifier = (description.co_simulation.as_ref())
            .map(|cs| cs.interface.model_identifier.clone())
            .expect("CoSimulation modelIdentifier");
        let states = ["x", "x_dot", "theta", "theta_dot"].map(|name| {
            (description.variable(name))
                .unwrap_or_else(|| panic!("state variable {name}"))
                .value_reference
        });
        let guid = description.guid;
        // A pythonfmu binary embeds CPython but does not link it: an importer that is not a
        // Python process must load libpython globally first (benches/run.sh passes its path).
        if let Some(libpython) = std::env::var_os("PENDULUM_LIBPYTHON") {
            // SAFETY: loading libpython runs no code until Py_Initialize; it stays loaded for
            // the process's life (leaked on purpose), as the FMU's symbols refer to it.
            let python = unsafe {
                libloading::os::unix::Library::open(
                    Some(&libpython),
                    libloading::os::unix::RTLD_NOW | libloading::os::unix::RTLD_GLOBAL,
                )
            }
            .expect("load libpython");
            std::mem::forget(python);
        }
        let binary = dir.join(format!("binaries/linux64/{identifier}.so"));
        // SAFETY: loading the FMU's binary runs its initialisers, as any importer does.
        let library = unsafe { Library::new(&binary) }
            .unwrap_or_else(|e| panic!("{}: {e}", binary.display()));
        let resources = format!("file://{}", dir.join("resources").display());
        Unpacked {
            instantiate: symbol!(library, "fmi2Instantiate"),
            setup: symbol!(library, "fmi2SetupExperiment"),
            enter: symbol!(library, "fmi2EnterInitializationMode"),
            exit: symbol!(library, "fmi2ExitInitializationMode"),
            terminate: symbol!(library, "fmi2Terminate"),
            free: symbol!(library, "fmi2FreeInstance"),
            get_real: symbol!(library, "fmi2GetReal"),
            do_step: symbol!(library, "fmi2DoStep"),
            _library: library,
            guid: CString::new(guid).expect("guid"),
            resources: CString::new(resources).expect("resources"),
            states,
        }
    }

    /// One whole run: instantiate ... free; returns the final state.
    fn run(&self, n: usize) -> [f64; 4] {
        let callbacks = Callbacks {
            logger: quiet_logger,
            allocate,
            free: release,
            step_finished: std::ptr::null(),
            environment: std::ptr::null_mut(),
        };
        let mut w = [0.0; 4];
        // SAFETY: the FMI 2.0 calling sequence with valid strings, callbacks alive for the
        // instance's life, and arrays of the lengths passed.
        unsafe {
            let c = (self.instantiate)(
                c"bench".as_ptr(),
                1,
                self.guid.as_ptr(),
                self.resources.as_ptr(),
                &callbacks,
                0,
                0,
            );
            assert!(!c.is_null(), "fmi2Instantiate");
            assert_eq!((self.setup)(c, 0, 0.0, 0.0, 0, 0.0), 0);
            assert_eq!((self.enter)(c), 0);
            assert_eq!((self.exit)(c), 0);
            for i in 0..n {
                assert_eq!((self.do_step)(c, i as f64 * STEP, STEP, 1), 0, "step {i}");
                assert_eq!(
                    (self.get_real)(c, self.states.as_ptr(), 4, w.as_mut_ptr()),
                    0
                );
            }
            (self.terminate)(c);
            (self.free)(c);
        }
        w
    }
}

fn row4_native_master(c: &mut Criterion<CpuTime>) {
    let n = steps();
    let fmi = Fmi::load();
    let ours = |n: usize| {
        let fmu = fmi.instantiate_closed_loop();
        fmu.initialize();
        let states = [vr::x, vr::x_dot, vr::theta, vr::theta_dot];
        let mut w = [0.0; 4];
        for i in 0..n {
            assert_eq!(fmu.do_step(i as f64 * STEP, STEP), 0);
            // SAFETY: 4 value references and 4 writable values.
            let status = unsafe { (fmi.get_real)(fmu.c, states.as_ptr(), 4, w.as_mut_ptr()) };
            assert_eq!(status, 0);
        }
        w
    };
    let python = std::env::var_os("PENDULUM_PYFMU_DIR").map(|d| Unpacked::open(Path::new(&d)));
    if let Some(python) = &python {
        let (a, b) = (ours(n), python.run(n));
        record("row4", "final_state_ours", format!("{a:?}"));
        record("row4", "final_state_pythonfmu", format!("{b:?}"));
        for j in 0..4 {
            assert!((a[j] - b[j]).abs() < 1e-6, "ours {a:?} vs pythonfmu {b:?}");
        }
    }
    let mut group = c.benchmark_group("row4");
    group.sample_size(10);
    group.bench_function("ours_native_master", |b| b.iter(|| black_box(ours(n))));
    if let Some(python) = &python {
        group.bench_function("pythonfmu_native_master", |b| {
            b.iter(|| black_box(python.run(n)))
        });
    }
    group.finish();
}

fn config() -> Criterion<CpuTime> {
    Criterion::default()
        .with_measurement(CpuTime)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! {
    name = benches;
    config = config();
    targets = row4_native_master
}
criterion_main!(benches);
