//! FMU states (get, set, free, serialize, deserialize) and directional derivatives, through the
//! C ABI of the built library.

mod common;
use common::*;

/// Takes an FMU state of `fmu` (a new handle).
fn get_state(fmu: &Fmu) -> fmi2FMUstate {
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    // SAFETY: `c` is live; `state` is a valid handle slot, NULL asks for a new state.
    assert_eq!(
        unsafe { (fmu.api.fmi2GetFMUstate)(fmu.c, &mut state) },
        fmi2OK
    );
    assert!(!state.is_null());
    state
}

fn set_state(fmu: &Fmu, state: fmi2FMUstate) -> fmi2Status {
    // SAFETY: `c` is live; `state` is a handle this library returned (or a deliberate fake).
    unsafe { (fmu.api.fmi2SetFMUstate)(fmu.c, state) }
}

fn free_state(fmu: &Fmu, mut state: fmi2FMUstate) {
    // SAFETY: `c` is live; `state` is a handle this library returned.
    assert_eq!(
        unsafe { (fmu.api.fmi2FreeFMUstate)(fmu.c, &mut state) },
        fmi2OK
    );
    assert!(state.is_null(), "fmi2FreeFMUstate must clear the handle");
}

fn serialize(fmu: &Fmu, state: fmi2FMUstate) -> Vec<u8> {
    let mut size = 0usize;
    // SAFETY: `c` is live, `state` ours, `size` a valid out-pointer.
    assert_eq!(
        unsafe { (fmu.api.fmi2SerializedFMUstateSize)(fmu.c, state, &mut size) },
        fmi2OK
    );
    let mut bytes = vec![0u8; size];
    // SAFETY: `bytes` holds `size` bytes.
    let status = unsafe {
        (fmu.api.fmi2SerializeFMUstate)(fmu.c, state, bytes.as_mut_ptr() as *mut fmi2Byte, size)
    };
    assert_eq!(status, fmi2OK);
    bytes
}

fn deserialize(fmu: &Fmu, bytes: &[u8]) -> (fmi2Status, fmi2FMUstate) {
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    // SAFETY: `bytes` holds bytes.len() bytes; `state` is a valid handle slot.
    let status = unsafe {
        (fmu.api.fmi2DeSerializeFMUstate)(
            fmu.c,
            bytes.as_ptr() as *const fmi2Byte,
            bytes.len(),
            &mut state,
        )
    };
    (status, state)
}

const OUTPUTS: [&str; 10] = [
    "x",
    "x_dot",
    "theta",
    "theta_dot",
    "F",
    "E",
    "K_x",
    "K_x_dot",
    "K_theta",
    "K_theta_dot",
];

/// Runs `n` steps of `h` from `t0` and returns every output at every step, bit for bit.
fn trajectory(fmu: &Fmu, t0: f64, h: f64, n: usize) -> Vec<Vec<u64>> {
    (0..n)
        .map(|i| {
            assert_eq!(fmu.do_step(t0 + i as f64 * h, h), fmi2OK);
            fmu.get_all(&OUTPUTS).iter().map(|v| v.to_bits()).collect()
        })
        .collect()
}

#[test]
fn a_restored_state_continues_bit_identically_infinite_and_finite_horizon() {
    for horizon in [0.0, 10.0] {
        let fmu = Fmu::new(Model::InvertedPendulumLqr);
        assert_eq!(fmu.setup(0.0, Some(10.0)), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(fmu.set("horizon", horizon), fmi2OK);
        assert_eq!(fmu.exit_init(), fmi2OK);
        trajectory(&fmu, 0.0, 0.01, 100);
        let state = get_state(&fmu);
        let first = trajectory(&fmu, 1.0, 0.01, 200);
        assert_eq!(set_state(&fmu, state), fmi2OK);
        let again = trajectory(&fmu, 1.0, 0.01, 200);
        assert_eq!(
            first, again,
            "horizon = {horizon}: the run after fmi2SetFMUstate differs"
        );

        // Serialized, deserialized into another instance of the same model: the same future.
        let bytes = serialize(&fmu, state);
        let other = Fmu::new(Model::InvertedPendulumLqr);
        let (status, copy) = deserialize(&other, &bytes);
        assert_eq!(status, fmi2OK, "{:?}", other.records());
        assert_eq!(set_state(&other, copy), fmi2OK);
        assert_eq!(
            trajectory(&other, 1.0, 0.01, 200),
            first,
            "horizon = {horizon}: cross-instance restore differs"
        );
        free_state(&other, copy);
        free_state(&fmu, state);
    }
}

#[test]
fn a_state_taken_before_initialization_restores_the_state_machine_too() {
    let fmu = Fmu::new(Model::InvertedPendulum);
    let state = get_state(&fmu); // Instantiated
    fmu.initialize();
    assert_eq!(fmu.do_step(0.0, 0.5), fmi2OK);
    assert_eq!(set_state(&fmu, state), fmi2OK);
    // Back in Instantiated: stepping is refused, initialization works again.
    assert_eq!(fmu.do_step(0.5, 0.5), fmi2Error);
    assert_eq!(set_state(&fmu, state), fmi2OK); // and out of the Error state again
    fmu.initialize();
    assert_eq!(fmu.get("theta"), 0.1);
    free_state(&fmu, state);
}

#[test]
fn the_error_state_is_left_through_fmi2_set_fmu_state() {
    let fmu = Fmu::new(Model::InvertedPendulumLqr);
    fmu.initialize();
    assert_eq!(fmu.do_step(0.0, 0.1), fmi2OK);
    let state = get_state(&fmu);
    let expected = trajectory(&fmu, 0.1, 0.1, 5);
    assert_eq!(set_state(&fmu, state), fmi2OK);
    assert_eq!(fmu.do_step(123.0, 0.1), fmi2Error); // a wrong communication point: Error state
    assert_eq!(fmu.do_step(0.1, 0.1), fmi2Error); // stays there
    assert_eq!(set_state(&fmu, state), fmi2OK);
    assert_eq!(trajectory(&fmu, 0.1, 0.1, 5), expected);
    free_state(&fmu, state);
}

#[test]
fn get_fmu_state_reuses_the_handle_it_is_given() {
    let fmu = Fmu::new(Model::InvertedPendulum);
    fmu.initialize();
    let mut state = get_state(&fmu);
    let first = state;
    assert_eq!(fmu.do_step(0.0, 1.0), fmi2OK);
    let after_step = fmu.state();
    // SAFETY: `state` is a live handle of ours: the FMU may overwrite it in place.
    assert_eq!(
        unsafe { (fmu.api.fmi2GetFMUstate)(fmu.c, &mut state) },
        fmi2OK
    );
    assert_eq!(state, first);
    assert_eq!(fmu.do_step(1.0, 1.0), fmi2OK);
    assert_eq!(set_state(&fmu, state), fmi2OK);
    assert_eq!(fmu.state(), after_step);
    free_state(&fmu, state);
}

#[test]
fn foreign_corrupted_and_stale_states_are_refused_and_change_nothing() {
    let plant = Fmu::new(Model::InvertedPendulum);
    plant.initialize();
    let closed = Fmu::new(Model::InvertedPendulumLqr);
    closed.initialize();
    let plant_state = get_state(&plant);

    // A state of another model.
    assert_eq!(set_state(&closed, plant_state), fmi2Error);
    assert!(closed
        .records_with(fmi2Error)
        .iter()
        .any(|r| r.message.contains("fmi2SetFMUstate")));

    // A made-up handle and NULL.
    let fake = 0x1000usize as fmi2FMUstate;
    assert_eq!(set_state(&plant, fake), fmi2Error);
    assert_eq!(set_state(&plant, std::ptr::null_mut()), fmi2Error);

    // Blobs: another model's, each byte flipped, truncated, extended, another version.
    let bytes = serialize(&plant, plant_state);
    assert_eq!(deserialize(&closed, &bytes).0, fmi2Error);
    // The flips below cover the four state values at least (8 bytes each), not an empty blob.
    assert!(bytes.len() > 4 * 8, "{} bytes", bytes.len());
    for i in 0..bytes.len() {
        let mut corrupted = bytes.clone();
        corrupted[i] ^= 0x5a;
        let fresh = Fmu::new(Model::InvertedPendulum);
        let (status, state) = deserialize(&fresh, &corrupted);
        assert_eq!(status, fmi2Error, "byte {i} corrupted, yet accepted");
        assert!(state.is_null());
    }
    for cut in [0, 1, 8, bytes.len() / 2, bytes.len() - 1] {
        let fresh = Fmu::new(Model::InvertedPendulum);
        assert_eq!(
            deserialize(&fresh, &bytes[..cut]).0,
            fmi2Error,
            "truncated to {cut}"
        );
    }
    let mut longer = bytes.clone();
    longer.push(0);
    let fresh = Fmu::new(Model::InvertedPendulum);
    assert_eq!(deserialize(&fresh, &longer).0, fmi2Error);

    // The intact blob is still accepted, and the instances are unharmed by what went before.
    let fresh = Fmu::new(Model::InvertedPendulum);
    let (status, copy) = deserialize(&fresh, &bytes);
    assert_eq!(status, fmi2OK);
    free_state(&fresh, copy);

    // A freed state is stale: refused, not read.
    free_state(&plant, plant_state);
    assert_eq!(set_state(&plant, plant_state), fmi2Error);
    let mut stale = plant_state;
    // SAFETY: `c` is live; the handle is deliberately stale: the FMU must refuse it.
    assert_eq!(
        unsafe { (plant.api.fmi2FreeFMUstate)(plant.c, &mut stale) },
        fmi2Error
    );
}

/// FNV-1a 64, the checksum of the serialized format (written here again, to forge blobs).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[test]
fn a_forged_state_with_a_valid_checksum_but_invalid_values_is_refused() {
    // A state taken while a parameter is invalid is legitimate before initialization (values are
    // checked at fmi2ExitInitializationMode) ...
    let fmu = Fmu::new(Model::InvertedPendulum);
    assert_eq!(fmu.set("M", -1.0), fmi2OK);
    let state = get_state(&fmu);
    let bytes = serialize(&fmu, state);
    let fresh = Fmu::new(Model::InvertedPendulum);
    let (status, copy) = deserialize(&fresh, &bytes);
    assert_eq!(status, fmi2OK);
    free_state(&fresh, copy);
    // ... but the same values claimed to be an initialized instance (state code forged to Step
    // Complete, checksum recomputed) are refused: a blob is never trusted.
    let guid_len = u32::from_le_bytes(bytes[12..16].try_into().expect("4 bytes")) as usize;
    let state_code_at = 16 + guid_len + 1; // after the interface byte
    let mut forged = bytes.clone();
    forged[state_code_at] = 2; // Step Complete
    let body = forged.len() - 8;
    let checksum = fnv1a(&forged[..body]);
    forged[body..].copy_from_slice(&checksum.to_le_bytes());
    let fresh = Fmu::new(Model::InvertedPendulum);
    let (status, copy) = deserialize(&fresh, &forged);
    assert_eq!(status, fmi2Error);
    assert!(copy.is_null());
    let errors = fresh.records_with(fmi2Error);
    assert!(
        errors.iter().any(|r| r.message.contains("M = -1")),
        "{errors:?}"
    );
    // The forgery with valid values is accepted: it is the checking of values that refused it.
    assert_eq!(fmu.set("M", 0.5), fmi2OK);
    let valid = get_state(&fmu);
    let mut forged = serialize(&fmu, valid);
    forged[state_code_at] = 2;
    let checksum = fnv1a(&forged[..body]);
    forged[body..].copy_from_slice(&checksum.to_le_bytes());
    let fresh = Fmu::new(Model::InvertedPendulum);
    let (status, copy) = deserialize(&fresh, &forged);
    assert_eq!(status, fmi2OK, "{:?}", fresh.records());
    free_state(&fresh, copy);
    free_state(&fmu, valid);
    free_state(&fmu, state);
}

#[test]
fn directional_derivatives_are_the_gain() {
    let controller = Fmu::new(Model::LqrController);
    controller.initialize();
    let k = controller.gain();
    let vr = |name: &str| controller.model.vr(name);
    let unknown = [vr("F")];
    let knowns = [
        vr("x"),
        vr("x_dot"),
        vr("theta"),
        vr("theta_dot"),
        vr("x_ref"),
    ];
    let partial = |known: usize| -> f64 {
        let mut dv_known = [0.0; 5];
        dv_known[known] = 1.0;
        let mut dv_unknown = [f64::NAN];
        // SAFETY: the arrays hold 1 and 5 elements as passed.
        let status = unsafe {
            (controller.api.fmi2GetDirectionalDerivative)(
                controller.c,
                unknown.as_ptr(),
                1,
                knowns.as_ptr(),
                5,
                dv_known.as_ptr(),
                dv_unknown.as_mut_ptr(),
            )
        };
        assert_eq!(status, fmi2OK, "{:?}", controller.records());
        dv_unknown[0]
    };
    let expected = [-k[0], -k[1], -k[2], -k[3], k[0]];
    for (j, e) in expected.iter().enumerate() {
        assert_eq!(
            partial(j),
            *e,
            "dF/d{}",
            ["x", "x_dot", "theta", "theta_dot", "x_ref"][j]
        );
    }
    // Against a finite difference of F through fmi2SetReal / fmi2GetReal.
    let base = [0.1, -0.2, 0.05, 0.3, 0.5];
    for j in 0..5 {
        let f_at = |delta: f64| {
            let mut inputs = base;
            inputs[j] += delta;
            let pairs: Vec<(u32, f64)> = knowns.iter().copied().zip(inputs).collect();
            assert_eq!(controller.set_reals(&pairs), fmi2OK);
            controller.get("F")
        };
        let fd = (f_at(1e-6) - f_at(-1e-6)) / 2e-6;
        assert!(
            (fd - expected[j]).abs() < 1e-6 * expected[j].abs().max(1.0),
            "input {j}: {fd} vs {}",
            expected[j]
        );
    }

    // In the closed loop F depends directly only on x_ref; the plant has no direct feedthrough.
    let closed = Fmu::new(Model::InvertedPendulumLqr);
    closed.initialize();
    let k = closed.gain();
    let (f, x_ref, dist) = (
        closed.model.vr("F"),
        closed.model.vr("x_ref"),
        closed.model.vr("F_disturbance"),
    );
    let mut out = [0.0; 1];
    // SAFETY: one unknown, two knowns, arrays of those lengths.
    let status = unsafe {
        (closed.api.fmi2GetDirectionalDerivative)(
            closed.c,
            [f].as_ptr(),
            1,
            [x_ref, dist].as_ptr(),
            2,
            [2.0, 7.0].as_ptr(),
            out.as_mut_ptr(),
        )
    };
    assert_eq!(status, fmi2OK);
    assert_eq!(out[0], 2.0 * k[0]);

    // Knowns that are not inputs, unknowns that are not outputs: refused.
    let plant = Fmu::new(Model::InvertedPendulum);
    plant.initialize();
    let (theta, force) = (plant.model.vr("theta"), plant.model.vr("F"));
    // SAFETY: one unknown and one known, arrays of length one.
    let status = unsafe {
        (plant.api.fmi2GetDirectionalDerivative)(
            plant.c,
            [force].as_ptr(),
            1,
            [theta].as_ptr(),
            1,
            [1.0].as_ptr(),
            out.as_mut_ptr(),
        )
    };
    assert_eq!(status, fmi2Error);
    assert!(plant
        .records_with(fmi2Error)
        .iter()
        .any(|r| r.message.contains("fmi2GetDirectionalDerivative")));
}

#[test]
fn the_start_parameters_are_part_of_the_fmu_state() {
    for model in [Model::InvertedPendulum, Model::InvertedPendulumLqr] {
        let fmu = Fmu::new(model);
        assert_eq!(fmu.setup(0.0, Some(10.0)), fmi2OK);
        assert_eq!(fmu.set("theta_start", 0.3), fmi2OK);
        assert_eq!(fmu.set("x_start", -0.5), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(fmu.exit_init(), fmi2OK);
        fmu.run(0.0, 0.01, 10);
        let state = get_state(&fmu);
        let bytes = serialize(&fmu, state);
        let first = fmu.state();

        // Restored into an instance with the default start parameters: they come back too, and
        // the run goes on bit for bit.
        let other = Fmu::new(model);
        other.initialize();
        assert_eq!(other.get("theta_start"), model.start("theta_start"));
        let (status, copy) = deserialize(&other, &bytes);
        assert_eq!(status, fmi2OK, "{:?}", other.records());
        assert_eq!(set_state(&other, copy), fmi2OK);
        assert_eq!(other.get_all(&["theta_start", "x_start"]), [0.3, -0.5]);
        assert_eq!(other.state(), first, "{model:?}");
        for i in 0..20 {
            let t = 0.1 + i as f64 * 0.01;
            assert_eq!(
                (fmu.do_step(t, 0.01), other.do_step(t, 0.01)),
                (fmi2OK, fmi2OK)
            );
            let bits = |f: &Fmu| f.state().map(f64::to_bits);
            assert_eq!(bits(&other), bits(&fmu), "{model:?} step {i}");
        }
        // ... and still fixed: refused after initialization in the restored instance as well.
        assert_eq!(other.set("theta_start", 0.1), fmi2Error);
        free_state(&other, copy);
        free_state(&fmu, state);
    }
}

/// The fuzz corpus (fuzz/corpus) is keyed by model identifier: an input starts with the model's
/// identifier, a NUL and a mode byte (`harness::open` in fuzz/fuzz_targets/harness.rs) whose
/// bit 7 asks for Model Exchange and bit 6 for FMI 3.0, so a seed means the same model whatever
/// models are added.
fn fuzz_input_head(model: Model, model_exchange: bool) -> Vec<u8> {
    fuzz_input_head_with(model, if model_exchange { 0x80 } else { 0 })
}

const FUZZ_MODE_FMI3: u8 = 0x40;
/// deserialize_state's own mode bit: the checksum is recomputed after the fuzzer's changes.
const FUZZ_MODE_FIX_CHECKSUM: u8 = 0x01;

fn fuzz_input_head_with(model: Model, mode: u8) -> Vec<u8> {
    let mut head = model.identifier().as_bytes().to_vec();
    head.extend([0, mode]);
    head
}

fn fuzz_corpus(target: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target)
}

/// The folder the derived seeds of fuzz target `target` are written to by test `test`: under
/// `PENDULUM_FUZZ_SEEDS_DIR` when it is set (tests/fuzz.sh empties that folder, has these tests
/// write it, and hands it to cargo fuzz beside fuzz/corpus), else a folder of the test's own in
/// the build's scratch space, emptied first. The derived seeds are never committed: a new model
/// gets its seeds from the derived model list without a file in the tree.
fn derived_seeds(test: &str, target: &str) -> std::path::PathBuf {
    let dir = match std::env::var_os("PENDULUM_FUZZ_SEEDS_DIR") {
        Some(root) => std::path::PathBuf::from(root).join(target),
        None => {
            let scratch = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
            let dir = scratch.join("fuzz-seeds").join(test).join(target);
            if dir.exists() {
                std::fs::remove_dir_all(&dir).expect("empty the seed folder");
            }
            dir
        }
    };
    std::fs::create_dir_all(&dir).expect("the seed folder");
    dir
}

/// Writes a derived seed and returns what is on disk, which the caller then checks (the file the
/// fuzzer will read, not only the bytes in memory).
fn written_seed(path: &std::path::Path, seed: &[u8]) -> Vec<u8> {
    std::fs::write(path, seed).expect("write the seed");
    let written = std::fs::read(path).expect("read the seed back");
    assert_eq!(written, seed, "{}", path.display());
    written
}

/// The value references of `model`'s Real outputs (whatever its shape: a new model's too).
fn real_outputs(model: Model) -> Vec<u32> {
    let variables = model.variables().into_iter();
    let outputs = variables.filter(|v| v.causality == Causality::Output);
    let reals = outputs.filter(|v| v.var_type == VarType::Real);
    reals.map(|v| v.value_reference).collect()
}

/// The derived `valid_<Model>` seeds of deserialize_state are serialized states of the current
/// build, one per model of the derived list: the input head, then the serialized state of an
/// initialized instance. Generated by the build they fuzz, they cannot go stale (a changed model
/// description changes the GUID); this test checks that each is accepted by a fresh instance,
/// which would otherwise leave the fuzzer only invalid inputs to start from.
#[test]
fn fuzz_seeds_hold_current_valid_states() {
    let dir = derived_seeds("valid", "deserialize_state");
    for model in MODELS {
        let fmu = Fmu::new(model);
        fmu.initialize();
        let state = get_state(&fmu);
        let mut seed = fuzz_input_head(model, false);
        let head = seed.len();
        seed.extend(serialize(&fmu, state));
        free_state(&fmu, state);
        // The seed really is accepted.
        let (status, restored) = deserialize(&fmu, &seed[head..]);
        assert_eq!(status, fmi2OK);
        free_state(&fmu, restored);
        let path = dir.join(format!("valid_{}", model.identifier()));
        // What is on disk restores, in a fresh instance, the state it was taken from.
        let committed = written_seed(&path, &seed);
        let fresh = Fmu::new(model);
        let (status, restored) = deserialize(&fresh, &committed[head..]);
        assert_eq!(status, fmi2OK, "{}", path.display());
        assert_eq!(set_state(&fresh, restored), fmi2OK);
        free_state(&fresh, restored);
        // Initialized (a fresh instance would refuse the step), with the same state.
        assert_eq!(fresh.do_step(0.0, 0.01), fmi2OK, "{}", path.display());
        assert_eq!(fmu.do_step(0.0, 0.01), fmi2OK);
        let outputs = real_outputs(model);
        assert_eq!(
            fresh.get_reals(&outputs),
            fmu.get_reals(&outputs),
            "{}",
            path.display()
        );
    }
}

/// The serialized FMI 3.0 state of `fmu` (a new state, freed).
fn serialize3(fmu: &fmi3::Fmu3) -> Vec<u8> {
    let mut state: fmi3::fmi3FMUState = std::ptr::null_mut();
    let mut size = 0usize;
    // SAFETY: `c` is live; the out-pointers are valid; the buffer holds `size` bytes.
    unsafe {
        assert_eq!((fmu.api.fmi3GetFMUState)(fmu.c, &mut state), fmi3::fmi3OK);
        let status = (fmu.api.fmi3SerializedFMUStateSize)(fmu.c, state, &mut size);
        assert_eq!(status, fmi3::fmi3OK);
        let mut bytes = vec![0u8; size];
        let status = (fmu.api.fmi3SerializeFMUState)(fmu.c, state, bytes.as_mut_ptr(), size);
        assert_eq!(status, fmi3::fmi3OK);
        assert_eq!((fmu.api.fmi3FreeFMUState)(fmu.c, &mut state), fmi3::fmi3OK);
        bytes
    }
}

/// Deserializes `bytes` into `fmu` and sets the state: the two statuses.
fn restore3(fmu: &fmi3::Fmu3, bytes: &[u8]) -> (i32, i32) {
    let mut state: fmi3::fmi3FMUState = std::ptr::null_mut();
    // SAFETY: `c` is live; `bytes` holds bytes.len() bytes; `state` is a valid slot.
    unsafe {
        let api = fmu.api;
        let status = (api.fmi3DeserializeFMUState)(fmu.c, bytes.as_ptr(), bytes.len(), &mut state);
        if status != fmi3::fmi3OK {
            return (status, fmi3::fmi3Error);
        }
        let set = (api.fmi3SetFMUState)(fmu.c, state);
        assert_eq!((api.fmi3FreeFMUState)(fmu.c, &mut state), fmi3::fmi3OK);
        (status, set)
    }
}

/// An initialized FMI 3.0 instance of `model`: Co-Simulation, or Model Exchange in Continuous
/// Time Mode.
fn initialized3(model: Model, model_exchange: bool) -> fmi3::Fmu3 {
    if !model_exchange {
        let fmu = fmi3::Fmu3::co_simulation(model);
        fmu.init(0.0, None);
        return fmu;
    }
    let fmu = fmi3::Fmu3::model_exchange(model);
    fmu.init(0.0, None);
    // SAFETY: a live instance in Event Mode after initialization.
    assert_eq!(
        unsafe { (fmu.api.fmi3EnterContinuousTimeMode)(fmu.c) },
        fmi3::fmi3OK
    );
    fmu
}

/// The derived `valid3_<Model>` (Co-Simulation) and `valid3_me_<Model>` (Model Exchange) seeds of
/// deserialize_state: as `valid_<Model>`, serialized states of initialized FMI 3.0
/// instances (the FMI 3.0 magic), with the checksum fix-up bit set so that the fuzzer's changes
/// reach the checks behind the checksum. Each is accepted by a fresh instance, which then gives
/// the outputs of the instance it was taken from.
#[test]
fn fuzz_seeds_hold_current_valid_fmi3_states() {
    let dir = derived_seeds("valid3", "deserialize_state");
    for model in MODELS {
        for model_exchange in [false, true] {
            let name = match model_exchange {
                false => format!("valid3_{}", model.identifier()),
                true => format!("valid3_me_{}", model.identifier()),
            };
            let path = dir.join(name);
            if model_exchange && !model.info().model_exchange {
                assert!(!path.exists(), "{}: no Model Exchange", path.display());
                continue;
            }
            let fmu = initialized3(model, model_exchange);
            let me = if model_exchange { 0x80 } else { 0 };
            let mut seed =
                fuzz_input_head_with(model, me | FUZZ_MODE_FMI3 | FUZZ_MODE_FIX_CHECKSUM);
            let head = seed.len();
            seed.extend(serialize3(&fmu));
            let committed = written_seed(&path, &seed);
            let fresh = match model_exchange {
                false => fmi3::Fmu3::co_simulation(model),
                true => fmi3::Fmu3::model_exchange(model),
            };
            let status = restore3(&fresh, &committed[head..]);
            assert_eq!(status, (fmi3::fmi3OK, fmi3::fmi3OK), "{}", path.display());
            let outputs = real_outputs(model);
            assert_eq!(fresh.get(&outputs), fmu.get(&outputs), "{}", path.display());
            // The FMI 3.0 magic: an FMI 2.0 instance refuses it.
            let fmi2 = Fmu::new(model);
            assert_eq!(deserialize(&fmi2, &committed[head..]).0, fmi2Error);
        }
    }
}

/// One operation of fuzz/fuzz_targets/call_sequence.rs: 10 bytes, the code (`code % calls` picks
/// the call, `code >> 5` a count), a value reference and an argument (small numbers as i16 / 64).
/// `calls` is 20 for FMI 2.0 and [`FUZZ_FMI3_CALLS`] for FMI 3.0.
fn fuzz_op(calls: u8, call: u8, count: usize, vr: u8, x: f64) -> [u8; 10] {
    let code = (32 * count as u8..)
        .find(|c| c % calls == call)
        .expect("a code");
    let [lo, hi] = ((x * 64.0) as i16).to_le_bytes();
    [code, vr, lo, hi, 0, 0, 0, 0, 0, 0]
}

/// The operations of an ordinary run of `model`: initialize, step, save, restore and serialize
/// the state, terminate (Co-Simulation); or initialize, set time and states, read derivatives, go
/// through an event, terminate (Model Exchange).
fn fuzz_run(model: Model, model_exchange: bool) -> Vec<u8> {
    let n = model.info().continuous_states.len();
    let (setup, enter, exit, get, step) = (0, 1, 2, 4, 5);
    let (terminate, save, restore, serialize) = (9, 10, 11, 12);
    let (time, states, derivatives, event, discrete, completed) = (14, 15, 16, 17, 18, 19);
    let mut ops = vec![(setup, 0), (enter, 0), (exit, 0), (get, 0)];
    if model_exchange {
        ops.extend([(discrete, 0), (time, 0), (states, n), (derivatives, n)]);
        ops.extend([(completed, 0), (event, 0), (discrete, 0), (derivatives, n)]);
    } else {
        ops.extend([(step, 0); 10]);
        ops.extend([
            (save, 0),
            (step, 0),
            (step, 0),
            (restore, 0),
            (serialize, 0),
        ]);
    }
    ops.extend([(get, 0), (terminate, 0)]);
    let mut seed = fuzz_input_head(model, model_exchange);
    for (call, count) in ops {
        let x = if call == time { 1.0 } else { 0.0 };
        seed.extend(fuzz_op(20, call, count, 0, x));
    }
    seed
}

/// `CALLS` of fuzz/fuzz_targets/fmi3_sequence.rs: the FMI 3.0 calls are `code % 28`.
const FUZZ_FMI3_CALLS: u8 = 28;

/// The FMI 3.0 operations of an ordinary run (fuzz/fuzz_targets/fmi3_sequence.rs, `call`):
/// initialize, read, step, save, restore and serialize the state, take a directional and an
/// adjoint derivative, terminate (Co-Simulation); or initialize, leave Event Mode, set time and
/// states, read derivatives and event indicators, go through an event, terminate (Model
/// Exchange).
fn fuzz_run3(model: Model, model_exchange: bool) -> Vec<u8> {
    let info = model.info();
    let (n, indicators) = (info.continuous_states.len(), info.event_indicators);
    let (enter, exit, get, step, terminate) = (0, 1, 3, 4, 8);
    let (save, restore, serialize) = (9, 10, 11);
    let (time, states, derivatives, event, discrete, continuous) = (13, 14, 15, 16, 17, 18);
    let (completed, directional, adjoint, event_indicators) = (19, 20, 21, 25);
    let mut ops = vec![(enter, 0), (exit, 0), (get, 1)];
    if model_exchange {
        ops.extend([(discrete, 0), (continuous, 0), (time, 0), (states, n)]);
        ops.extend([
            (derivatives, n),
            (event_indicators, indicators),
            (completed, 0),
        ]);
        ops.extend([(event, 0), (discrete, 0), (continuous, 0), (derivatives, n)]);
    } else {
        ops.extend([(step, 0); 10]);
        ops.extend([
            (save, 0),
            (step, 0),
            (step, 0),
            (restore, 0),
            (serialize, 0),
        ]);
        ops.extend([(directional, 1), (adjoint, 1)]);
    }
    ops.extend([(get, 1), (terminate, 0)]);
    let me = if model_exchange { 0x80 } else { 0 };
    let mut seed = fuzz_input_head_with(model, me | FUZZ_MODE_FMI3);
    for (call, count) in ops {
        let x = if call == time { 1.0 } else { 0.0 };
        // vr 0x10 and no flag bits: knowns from vr ^ 1, 1 of them (flags >> 4 = 1).
        let vr = if call == directional || call == adjoint {
            0x10
        } else {
            0
        };
        seed.extend(fuzz_op(FUZZ_FMI3_CALLS, call, count, vr, x));
    }
    seed
}

/// The derived seeds of call_sequence: an ordinary run of every model of the derived list, in
/// Co-Simulation (`run_<Model>`, FMI 3.0 `run3_<Model>`) and, when the model has it, Model
/// Exchange (`run_me_<Model>`, `run3_me_<Model>`).
#[test]
fn fuzz_seeds_hold_a_run_of_every_model() {
    let dir = derived_seeds("run", "call_sequence");
    for model in MODELS {
        let id = model.identifier();
        written_seed(&dir.join(format!("run_{id}")), &fuzz_run(model, false));
        written_seed(&dir.join(format!("run3_{id}")), &fuzz_run3(model, false));
        for (path, run) in [
            (dir.join(format!("run_me_{id}")), fuzz_run(model, true)),
            (dir.join(format!("run3_me_{id}")), fuzz_run3(model, true)),
        ] {
            if model.info().model_exchange {
                written_seed(&path, &run);
            } else {
                assert!(!path.exists(), "{}: no Model Exchange", path.display());
            }
        }
    }
}

/// The names of the derived seeds (`valid_<Model>`, `valid3_<Model>`, `valid3_me_<Model>`,
/// `run_<Model>`, `run_me_<Model>`, `run3_<Model>`, `run3_me_<Model>`), longest first.
const DERIVED_SEED_PREFIXES: [&str; 7] = [
    "valid3_me_",
    "valid3_",
    "valid_",
    "run3_me_",
    "run3_",
    "run_me_",
    "run_",
];

/// Every committed seed of the fuzz corpus (the hand-made regression inputs) names a model of
/// the derived list (a seed of a removed or renamed model would fuzz nothing), and none has a
/// derived seed's name: those are generated (tests/fuzz.sh), so a new model adds no seed file.
/// A target may have no committed seed (git keeps no empty folder), but every folder of
/// fuzz/corpus is a target's.
#[test]
fn every_committed_fuzz_seed_names_a_current_model() {
    let corpus = fuzz_corpus("");
    for folder in std::fs::read_dir(&corpus).expect("the corpus") {
        let target = folder.expect("a folder").file_name();
        let target = target.to_string_lossy();
        let targets = ["deserialize_state", "call_sequence"];
        assert!(
            targets.contains(&&*target),
            "fuzz/corpus/{target} is no fuzz target's"
        );
        for entry in std::fs::read_dir(fuzz_corpus(&target)).expect("the target's corpus") {
            let path = entry.expect("a seed").path();
            let seed = std::fs::read(&path).expect("read the seed");
            // The identifier and its NUL, then at least the mode byte.
            let named = MODELS.into_iter().find(|m| {
                let name = format!("{}\0", m.identifier());
                seed.len() > name.len() && seed.starts_with(name.as_bytes())
            });
            assert!(
                named.is_some(),
                "{} names no model of {MODELS:?}",
                path.display()
            );
            let file = path.file_name().unwrap().to_string_lossy().into_owned();
            let derived = DERIVED_SEED_PREFIXES.iter().find(|p| file.starts_with(*p));
            assert!(
                derived.is_none(),
                "{}: a derived seed, generated by tests/fuzz.sh, not committed",
                path.display()
            );
        }
    }
}

/// The plant (InvertedPendulum) has no state beyond its variables: its step is a function of
/// them, so its FMU state is its values, in value-reference order, and nothing more (a hidden
/// number would make every saved plant state longer, and a state saved by one build refused by
/// the other). The controllers add their one-warning flag, the swing-up models the held part of
/// the law; those are checked by the restores above.
#[test]
fn the_plants_fmu_state_is_its_values_and_nothing_more() {
    let factory = pendulum_fmu::models::find("InvertedPendulum").expect("the plant");
    let plant = (factory.create)();
    let values = plant.values().to_vec();
    assert_eq!(plant.save_state(), values);
    assert_eq!(plant.state_len(), values.len());
}
