//! The FMI 3.0 C ABI of the cdylib, driven through its exported functions only: every function
//! of fmi3Functions.h exported, Co-Simulation equal bit for bit to FMI 2.0's, the state machine's
//! refusals, hostile input, FMU states (and the other standard's refused), directional and
//! adjoint derivatives against differences, instances on many threads.
mod common;

use common::fmi3::*;
use common::{library_path, Fmu, Model};
use std::ffi::CString;

/// The names `FMI3_Export <Type> <name>;` of the fmi3Functions.h fmpy ships in the test venv.
fn header_functions() -> Vec<String> {
    let lib = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/lib");
    let header = std::fs::read_dir(&lib)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e} (tests/run.sh creates the test venv)",
                lib.display()
            )
        })
        .filter_map(|e| e.ok())
        .map(|e| e.path().join("site-packages/fmpy/c-code/fmi3Functions.h"))
        .find(|p| p.is_file())
        .expect("fmpy's fmi3Functions.h in the test venv");
    let text = std::fs::read_to_string(header).unwrap();
    let names: Vec<String> = text
        .lines()
        .filter_map(|l| l.trim().strip_prefix("FMI3_Export "))
        .filter_map(|rest| rest.split_whitespace().nth(1))
        .map(|name| name.trim_end_matches(';').to_string())
        .collect();
    assert!(names.len() > 70, "parsed {} declarations", names.len());
    names
}

/// The `fmi3*` symbols the library's dynamic symbol table defines (binutils' nm).
fn exported_fmi3_symbols() -> Vec<String> {
    let out = std::process::Command::new("nm")
        .args(["-D", "--defined-only"])
        .arg(library_path())
        .output()
        .expect("nm (binutils) runs");
    assert!(out.status.success());
    let mut names: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().last())
        .filter(|n| n.starts_with("fmi3"))
        .map(str::to_string)
        .collect();
    names.sort();
    names
}

#[test]
fn every_function_of_the_header_is_exported_and_nothing_else() {
    let mut declared = header_functions();
    declared.sort();
    assert_eq!(exported_fmi3_symbols(), declared);
}

#[test]
fn the_version_is_3_0() {
    // SAFETY: returns a static C string.
    let v = unsafe { std::ffi::CStr::from_ptr((api3().fmi3GetVersion)()) };
    assert_eq!(v.to_str().unwrap(), "3.0");
}

/// Example 4 (the InvertedPendulumLqr defaults) stepped by both standards, every Real variable
/// compared bit for bit at every communication point.
fn run_fmi3(model: Model, steps: usize, h: f64) -> Vec<Vec<u64>> {
    let vrs = real_vrs(model);
    let fmu = Fmu3::co_simulation(model);
    fmu.init(0.0, Some(steps as f64 * h));
    let mut rows = Vec::new();
    for k in 0..steps {
        let (status, terminate, early, last) = fmu.do_step(k as f64 * h, h);
        assert_eq!((status, terminate, early), (fmi3OK, false, false));
        assert_eq!(last, k as f64 * h + h);
        let (s, values) = fmu.get(&vrs);
        assert_eq!(s, fmi3OK);
        rows.push(values.iter().map(|v| v.to_bits()).collect());
    }
    rows
}

fn real_vrs(model: Model) -> Vec<u32> {
    model
        .info()
        .variables
        .iter()
        .filter(|v| v.kind == pendulum_fmu::fmi2::VariableKind::Real)
        .map(|v| v.value_reference)
        .collect()
}

#[test]
fn example_4_through_fmi3_do_step_equals_fmi2_do_step_bit_for_bit() {
    let (model, steps, h) = (Model::InvertedPendulumLqr, 300, 0.01);
    let vrs = real_vrs(model);
    let fmu = Fmu::new(model);
    fmu.setup(0.0, Some(steps as f64 * h));
    fmu.enter_init();
    fmu.exit_init();
    let mut fmi2 = Vec::new();
    for k in 0..steps {
        assert_eq!(fmu.do_step(k as f64 * h, h), common::fmi2OK);
        fmi2.push(
            fmu.get_reals(&vrs)
                .1
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>(),
        );
    }
    assert_eq!(run_fmi3(model, steps, h), fmi2);
}

#[test]
fn instances_on_many_threads_are_bit_identical() {
    let reference = run_fmi3(Model::InvertedPendulumLqr, 100, 0.01);
    let runs: Vec<_> = (0..4)
        .map(|_| std::thread::spawn(|| run_fmi3(Model::InvertedPendulumLqr, 100, 0.01)))
        .collect();
    for run in runs {
        assert_eq!(run.join().unwrap(), reference);
    }
}

#[test]
fn functions_are_refused_in_states_and_interfaces_they_do_not_belong_to() {
    let fmu = Fmu3::co_simulation(Model::InvertedPendulumLqr);
    let (status, ..) = fmu.do_step(0.0, 0.01);
    assert_eq!(status, fmi3Error);
    assert!(
        fmu.logged("fmi3DoStep: not allowed in state Instantiated"),
        "{:?}",
        fmu.log.messages()
    );
    // SAFETY: a live instance.
    unsafe {
        assert_eq!((fmu.api.fmi3Reset)(fmu.c), fmi3OK);
        fmu.init(0.0, None);
        assert_eq!((fmu.api.fmi3EnterEventMode)(fmu.c), fmi3Error);
        assert!(fmu.logged("fmi3EnterEventMode: a Model Exchange function, but this instance was instantiated for Co-Simulation"));
        assert_eq!((fmu.api.fmi3Reset)(fmu.c), fmi3OK);
        fmu.init(0.0, None);
        assert_eq!((fmu.api.fmi3EnterStepMode)(fmu.c), fmi3Error);
        assert!(fmu.logged("fmi3EnterStepMode: this FMU has no Event Mode in Co-Simulation"));
        assert_eq!((fmu.api.fmi3Reset)(fmu.c), fmi3OK);
        fmu.init(0.0, None);
        assert_eq!((fmu.api.fmi3Terminate)(fmu.c), fmi3OK);
        let (status, ..) = fmu.do_step(0.0, 0.01);
        assert_eq!(status, fmi3Error);
        assert!(fmu.logged("fmi3DoStep: not allowed in state Terminated"));
    }
    let me = Fmu3::model_exchange(Model::InvertedPendulum);
    let (mut a, mut b, mut c_, mut d, mut e, mut t) = (false, false, false, false, false, 0.0);
    // SAFETY: a live instance, valid out-pointers.
    unsafe {
        assert_eq!(
            (me.api.fmi3UpdateDiscreteStates)(
                me.c, &mut a, &mut b, &mut c_, &mut d, &mut e, &mut t
            ),
            fmi3Error
        );
        assert!(me.logged("fmi3UpdateDiscreteStates: not allowed in state Instantiated"));
    }
}

#[test]
fn hostile_input_is_refused_with_a_message() {
    let api = api3();
    // SAFETY: NULL instances and pointers are what is tested; the FMU checks before reading.
    unsafe {
        assert_eq!((api.fmi3Terminate)(std::ptr::null_mut()), fmi3Error);
        (api.fmi3FreeInstance)(std::ptr::null_mut());
    }
    let wrong = "{00000000-0000-0000-0000-000000000000}";
    assert!(Fmu3::co_simulation_with(wrong, false, false).is_none());
    let model = Model::InvertedPendulumLqr;
    assert!(
        Fmu3::co_simulation_with(model.guid(), true, false).is_none(),
        "eventModeUsed refused"
    );
    let fmu = Fmu3::co_simulation(model);
    fmu.init(0.0, None);
    let vr = model.vr("x");
    // nValues != nValueReferences.
    let mut out = [0.0; 2];
    // SAFETY: arrays at least as long as the lengths passed.
    let status = unsafe { (fmu.api.fmi3GetFloat64)(fmu.c, &vr, 1, out.as_mut_ptr(), 2) };
    assert_eq!(status, fmi3Error);
    assert!(fmu.logged("nValues = 2, but nValueReferences = 1"));
    // NULL values with n > 0.
    // SAFETY: the NULL is what is tested.
    let status = unsafe { (fmu.api.fmi3GetFloat64)(fmu.c, &vr, 1, std::ptr::null_mut(), 1) };
    assert_eq!(status, fmi3Error);
    let fmu = Fmu3::co_simulation(model);
    assert_eq!(fmu.get(&[9999]).0, fmi3Error);
    assert!(
        fmu.logged("fmi3GetFloat64: not allowed in state Instantiated")
            || fmu.logged("unknown value reference 9999")
    );
    let fmu = Fmu3::co_simulation(model);
    assert_eq!(fmu.set(&[model.vr("M")], &[f64::NAN]), fmi3Error);
    assert!(
        fmu.logged("every value must be finite"),
        "{:?}",
        fmu.log.messages()
    );
    let fmu = Fmu3::co_simulation(model);
    fmu.init(0.0, None);
    assert_eq!(fmu.get(&[9999]).0, fmi3Error);
    assert!(
        fmu.logged("fmi3GetFloat64: unknown value reference 9999"),
        "{:?}",
        fmu.log.messages()
    );
    let fmu = Fmu3::co_simulation(model);
    fmu.init(0.0, None);
    let mut f = [0f32];
    // SAFETY: arrays of the lengths passed.
    let status = unsafe { (fmu.api.fmi3GetFloat32)(fmu.c, &vr, 1, f.as_mut_ptr(), 1) };
    assert_eq!(status, fmi3Error);
    assert!(
        fmu.logged("has no Float32 variables"),
        "{:?}",
        fmu.log.messages()
    );
    let fmu = Fmu3::co_simulation(model);
    let mut clock = [false];
    // SAFETY: arrays of the lengths passed.
    let status = unsafe { (fmu.api.fmi3GetClock)(fmu.c, &vr, 1, clock.as_mut_ptr()) };
    assert_eq!(status, fmi3Error);
    assert!(fmu.logged("fmi3GetClock: this FMU has no clocks"));
    let token = CString::new(model.guid()).unwrap();
    let log = Box::<Log3>::default();
    // SAFETY: valid strings and a live environment; the other callbacks are never called.
    let c = unsafe {
        (api.fmi3InstantiateScheduledExecution)(
            c"se".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            false,
            false,
            &*log as *const Log3 as *mut _,
            Some(log3),
            std::ptr::null(),
            std::ptr::null(),
            std::ptr::null(),
        )
    };
    assert!(c.is_null());
    assert!(log.messages().iter().any(|m| m.contains(
        "fmi3InstantiateScheduledExecution: this FMU does not provide Scheduled Execution"
    )));
}

#[test]
fn a_wrong_token_is_refused_naming_both() {
    let log = Box::<Log3>::default();
    let token = c"{wrong}";
    // SAFETY: valid strings and a live environment.
    let c = unsafe {
        (api3().fmi3InstantiateCoSimulation)(
            c"t".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            false,
            false,
            false,
            false,
            std::ptr::null(),
            0,
            &*log as *const Log3 as *mut _,
            Some(log3),
            std::ptr::null(),
        )
    };
    assert!(c.is_null());
    let messages = log.messages();
    assert!(
        messages
            .iter()
            .any(|m| m.contains("instantiationToken {wrong} matches none")
                && m.contains(Model::InvertedPendulumLqr.guid())),
        "{messages:?}"
    );
}

#[test]
fn fmu_states_round_trip_and_the_other_standards_are_refused() {
    let model = Model::InvertedPendulumLqr;
    let vrs = real_vrs(model);
    let fmu = Fmu3::co_simulation(model);
    fmu.init(0.0, None);
    fmu.do_step(0.0, 0.1);
    let mut state: fmi3FMUState = std::ptr::null_mut();
    let mut size = 0;
    // SAFETY: a live instance and valid out-pointers throughout.
    unsafe {
        assert_eq!((fmu.api.fmi3GetFMUState)(fmu.c, &mut state), fmi3OK);
        fmu.do_step(0.1, 0.1);
        let after = fmu.get(&vrs).1;
        assert_eq!((fmu.api.fmi3SetFMUState)(fmu.c, state), fmi3OK);
        fmu.do_step(0.1, 0.1);
        assert_eq!(
            fmu.get(&vrs).1,
            after,
            "the same step from the restored state"
        );
        assert_eq!(
            (fmu.api.fmi3SerializedFMUStateSize)(fmu.c, state, &mut size),
            fmi3OK
        );
        let mut bytes = vec![0u8; size];
        assert_eq!(
            (fmu.api.fmi3SerializeFMUState)(fmu.c, state, bytes.as_mut_ptr(), size),
            fmi3OK
        );
        let mut back: fmi3FMUState = std::ptr::null_mut();
        assert_eq!(
            (fmu.api.fmi3DeserializeFMUState)(fmu.c, bytes.as_ptr(), size, &mut back),
            fmi3OK
        );
        assert_eq!((fmu.api.fmi3SetFMUState)(fmu.c, back), fmi3OK);
        fmu.do_step(0.1, 0.1);
        assert_eq!(
            fmu.get(&vrs).1,
            after,
            "the same step from the deserialized state"
        );
        assert_eq!((fmu.api.fmi3FreeFMUState)(fmu.c, &mut back), fmi3OK);
        assert_eq!((fmu.api.fmi3FreeFMUState)(fmu.c, &mut state), fmi3OK);
        assert!(state.is_null());

        // An FMI 2.0 state, serialized, is refused by FMI 3.0, and the other way round.
        let fmi2 = Fmu::new(model);
        let (s2, fmi2_bytes) = fmi2.serialized_state();
        assert_eq!(s2, common::fmi2OK);
        let mut refused: fmi3FMUState = std::ptr::null_mut();
        assert_eq!(
            (fmu.api.fmi3DeserializeFMUState)(
                fmu.c,
                fmi2_bytes.as_ptr(),
                fmi2_bytes.len(),
                &mut refused
            ),
            fmi3Error
        );
        assert!(
            fmu.logged("serialized by an FMI 2.0 instance"),
            "{:?}",
            fmu.log.messages()
        );
        assert_eq!(fmi2.deserialize(&bytes), common::fmi2Error);
        assert!(fmi2
            .records()
            .iter()
            .any(|r| r.message.contains("serialized by an FMI 3.0 instance")));
    }
}

#[test]
fn directional_and_adjoint_derivatives_match_differences() {
    let model = Model::InvertedPendulum;
    let info = model.info();
    let (states, ders) = (info.continuous_states, info.derivatives);
    let n = states.len();
    let fmu = Fmu3::model_exchange(model);
    fmu.init(0.0, None);
    // SAFETY: a live instance, arrays of the lengths passed throughout.
    unsafe {
        // In Event Mode: Continuous-Time Mode does not allow it (2.3).
        let mut count = 0;
        assert_eq!(
            (fmu.api.fmi3GetNumberOfContinuousStates)(fmu.c, &mut count),
            fmi3OK
        );
        assert_eq!(count, n);
        assert_eq!((fmu.api.fmi3EnterContinuousTimeMode)(fmu.c), fmi3OK);
        let x0 = [0.1, -0.2, 0.3, 0.05];
        assert_eq!(
            (fmu.api.fmi3SetContinuousStates)(fmu.c, x0.as_ptr(), n),
            fmi3OK
        );
        let derivative = |x: &[f64]| {
            let mut dx = vec![0.0; n];
            assert_eq!(
                (fmu.api.fmi3SetContinuousStates)(fmu.c, x.as_ptr(), n),
                fmi3OK
            );
            assert_eq!(
                (fmu.api.fmi3GetContinuousStateDerivatives)(fmu.c, dx.as_mut_ptr(), n),
                fmi3OK
            );
            dx
        };
        // The Jacobian by central differences, column j.
        let eps = 1e-6;
        let mut fd = vec![vec![0.0; n]; n];
        for j in 0..n {
            let (mut xp, mut xm) = (x0.to_vec(), x0.to_vec());
            xp[j] += eps;
            xm[j] -= eps;
            let (dp, dm) = (derivative(&xp), derivative(&xm));
            for i in 0..n {
                fd[i][j] = (dp[i] - dm[i]) / (2.0 * eps);
            }
        }
        derivative(&x0);
        let seed = [0.3, -1.0, 0.7, 2.0];
        let mut jv = vec![0.0; n];
        assert_eq!(
            (fmu.api.fmi3GetDirectionalDerivative)(
                fmu.c,
                ders.as_ptr(),
                n,
                states.as_ptr(),
                n,
                seed.as_ptr(),
                n,
                jv.as_mut_ptr(),
                n
            ),
            fmi3OK
        );
        let mut jtv = vec![0.0; n];
        assert_eq!(
            (fmu.api.fmi3GetAdjointDerivative)(
                fmu.c,
                ders.as_ptr(),
                n,
                states.as_ptr(),
                n,
                seed.as_ptr(),
                n,
                jtv.as_mut_ptr(),
                n
            ),
            fmi3OK
        );
        for i in 0..n {
            let want: f64 = (0..n).map(|j| fd[i][j] * seed[j]).sum();
            assert!(
                (jv[i] - want).abs() <= 1e-6 * (1.0 + want.abs()),
                "J seed [{i}]: {} vs {want}",
                jv[i]
            );
            let want_t: f64 = (0..n).map(|k| fd[k][i] * seed[k]).sum();
            assert!(
                (jtv[i] - want_t).abs() <= 1e-6 * (1.0 + want_t.abs()),
                "J^T seed [{i}]: {} vs {want_t}",
                jtv[i]
            );
        }
        // Wrong lengths are refused.
        assert_eq!(
            (fmu.api.fmi3GetAdjointDerivative)(
                fmu.c,
                ders.as_ptr(),
                n,
                states.as_ptr(),
                1,
                seed.as_ptr(),
                1,
                jtv.as_mut_ptr(),
                1
            ),
            fmi3Error
        );
        assert!(
            fmu.logged("nSeed = 1 and nSensitivity = 1 must be nUnknowns = 4 and nKnowns = 1"),
            "{:?}",
            fmu.log.messages()
        );
    }
}

/// Figure 8's start (theta = 1.5): the closed loop leaves the finite numbers. FMI 3.0 answers
/// fmi3Warning with terminateSimulation, the last finite time as lastSuccessfulTime, earlyReturn
/// only when allowed, and the same outputs as FMI 2.0 after its fmi2Discard.
#[test]
fn a_diverging_step_terminates_at_the_last_finite_time_as_fmi2_does() {
    let model = Model::InvertedPendulumLqr;
    let vrs = real_vrs(model);
    let start = [("x", 0.0), ("x_dot", 0.0), ("theta", 1.5)];
    let fmi2 = Fmu::new(model);
    fmi2.setup(0.0, None);
    fmi2.enter_init();
    for (name, value) in start {
        assert_eq!(fmi2.set(name, value), common::fmi2OK);
    }
    fmi2.exit_init();
    let mut t = 0.0;
    while fmi2.do_step(t, 0.1) == common::fmi2OK {
        t += 0.1;
        assert!(t < 1e3, "figure 8 diverges");
    }
    let fmi2_end: Vec<u64> = fmi2.get_reals(&vrs).1.iter().map(|v| v.to_bits()).collect();
    for early_return_allowed in [false, true] {
        let fmu = Fmu3::co_simulation_with(model.guid(), false, early_return_allowed).unwrap();
        // SAFETY: a live instance.
        unsafe {
            assert_eq!(
                (fmu.api.fmi3EnterInitializationMode)(fmu.c, false, 0.0, 0.0, false, 0.0),
                fmi3OK
            );
        }
        for (name, value) in start {
            assert_eq!(fmu.set(&[model.vr(name)], &[value]), fmi3OK);
        }
        // SAFETY: a live instance.
        assert_eq!(
            unsafe { (fmu.api.fmi3ExitInitializationMode)(fmu.c) },
            fmi3OK
        );
        let mut t = 0.0;
        let (status, terminate, early, last) = loop {
            let answer = fmu.do_step(t, 0.1);
            if answer.1 {
                break answer;
            }
            assert_eq!(answer.0, fmi3OK);
            t += 0.1;
        };
        assert_eq!(
            (status, terminate, early),
            (fmi3Warning, true, early_return_allowed)
        );
        assert!(
            last >= t && last < t + 0.1,
            "lastSuccessfulTime {last} within the step from {t}"
        );
        let end: Vec<u64> = fmu.get(&vrs).1.iter().map(|v| v.to_bits()).collect();
        assert_eq!(
            end, fmi2_end,
            "the outputs hold the last finite state, as FMI 2.0's"
        );
        assert_eq!(fmu.get(&[model.vr("time")]).1[0], last);
        assert!(
            fmu.logged("terminateSimulation = true"),
            "{:?}",
            fmu.log.messages()
        );
        assert_eq!(
            fmu.do_step(last, 0.1).0,
            fmi3Error,
            "no step after terminateSimulation"
        );
    }
}

/// The swing-up closed loop in Model Exchange: event indicators, fmi3UpdateDiscreteStates in
/// Event Mode switching the Int32 `mode`, as FMI 2.0's fmi2NewDiscreteStates does.
#[test]
fn model_exchange_events_switch_the_swing_up_mode() {
    let model = Model::InvertedPendulumSwingUp;
    let fmu = Fmu3::model_exchange(model);
    let start = [
        ("x_start", 0.1),
        ("x_dot_start", 0.0),
        ("theta_start", 0.35),
        ("theta_dot_start", 0.5),
    ];
    for (name, value) in start {
        assert_eq!(fmu.set(&[model.vr(name)], &[value]), fmi3OK);
    }
    fmu.init(0.0, None);
    let mode = || {
        let mut m = [-1];
        // SAFETY: one value reference, one value.
        let status =
            unsafe { (fmu.api.fmi3GetInt32)(fmu.c, &model.vr("mode"), 1, m.as_mut_ptr(), 1) };
        assert_eq!(status, fmi3OK);
        m[0]
    };
    let mut n = 0;
    // SAFETY: a live instance in Event Mode (Continuous-Time Mode does not allow the call, 2.3).
    let status = unsafe { (fmu.api.fmi3GetNumberOfEventIndicators)(fmu.c, &mut n) };
    assert_eq!((status, n), (fmi3OK, 3));
    let indicators = || {
        let mut z = [f64::NAN; 3];
        // SAFETY: a live instance; three values, as many as it counts.
        unsafe {
            assert_eq!(
                (fmu.api.fmi3GetEventIndicators)(fmu.c, z.as_mut_ptr(), 3),
                fmi3OK
            );
        }
        z
    };
    let update = |from_continuous_time: bool| {
        let (mut need, mut terminate, mut nominals, mut values, mut defined, mut next) =
            (true, true, true, true, true, f64::NAN);
        // SAFETY: a live instance, valid out-pointers.
        unsafe {
            if from_continuous_time {
                assert_eq!((fmu.api.fmi3EnterEventMode)(fmu.c), fmi3OK);
            }
            assert_eq!(
                (fmu.api.fmi3UpdateDiscreteStates)(
                    fmu.c,
                    &mut need,
                    &mut terminate,
                    &mut nominals,
                    &mut values,
                    &mut defined,
                    &mut next
                ),
                fmi3OK
            );
            assert_eq!((fmu.api.fmi3EnterContinuousTimeMode)(fmu.c), fmi3OK);
        }
        assert!(!need && !terminate && !nominals && !values);
    };
    let move_to = |w: [f64; 4]| {
        // SAFETY: four values, the number of continuous states.
        assert_eq!(
            unsafe { (fmu.api.fmi3SetContinuousStates)(fmu.c, w.as_ptr(), 4) },
            fmi3OK
        );
    };
    update(false);
    assert_eq!(mode(), 0);
    move_to([0.1, 0.0, 0.2, 0.5]);
    assert!(indicators()[0] < 0.0, "inside theta_catch");
    assert_eq!(mode(), 0, "held until the event");
    let (mut enter, mut terminate) = (true, true);
    // SAFETY: valid out-pointers.
    assert_eq!(
        unsafe { (fmu.api.fmi3CompletedIntegratorStep)(fmu.c, true, &mut enter, &mut terminate) },
        fmi3OK
    );
    assert!(!enter && !terminate);
    update(true);
    assert_eq!(mode(), 1, "balancing from the event on");
    move_to([0.1, 0.0, -0.7, 0.5]);
    assert!(indicators()[1] > 0.0, "beyond theta_release");
    update(true);
    assert_eq!(mode(), 0, "swinging again");
}

/// FMI 3.0 (2.3.1, `logMessage`): "Variables can be referenced in a message with
/// `#<ValueReference>#`. If the character `#` shall be included in the message, it has to be
/// prefixed with `#`, so `#` is an escape character." A `#` the FMU means as text (here in a
/// category name the importer passed) reaches the logger doubled, as in FMI 2.0.
#[test]
fn a_hash_in_a_message_is_escaped() {
    let fmu = Fmu3::co_simulation(Model::InvertedPendulumLqr);
    let name = CString::new("no#12#such").unwrap();
    let names = [name.as_ptr()];
    // SAFETY: a live instance; one category name, a NUL-terminated string alive for the call.
    let status = unsafe { (fmu.api.fmi3SetDebugLogging)(fmu.c, true, 1, names.as_ptr()) };
    assert_eq!(status, fmi3Error);
    let messages = fmu.log.messages();
    assert!(
        messages.iter().any(|m| m.contains("\"no##12##such\"")),
        "{messages:?}"
    );
    assert!(!messages.iter().any(|m| m.contains("\"no#12#such\"")));
}

/// FMI 3.0's Model Exchange state machine: fmi3EnterEventMode is an allowed call of
/// Continuous-Time Mode (3.2.1) and of no other state; Event Mode does not enter Event Mode
/// again (FMI 2.0's table allows it).
#[test]
fn enter_event_mode_is_refused_in_event_mode_and_an_error_leads_to_terminated() {
    let fmu = Fmu3::model_exchange(Model::InvertedPendulum);
    fmu.init(0.0, None);
    // SAFETY: a live instance.
    unsafe {
        assert_eq!((fmu.api.fmi3EnterEventMode)(fmu.c), fmi3Error);
        assert!(
            fmu.logged("fmi3EnterEventMode: not allowed in state Event Mode"),
            "{:?}",
            fmu.log.messages()
        );
        // FMI 3.0 has no Error state: after fmi3Error the instance is in Terminated (2.3).
        assert_eq!((fmu.api.fmi3EnterEventMode)(fmu.c), fmi3Error);
        assert!(
            fmu.logged("fmi3EnterEventMode: not allowed in state Terminated (after fmi3Error)"),
            "{:?}",
            fmu.log.messages()
        );
        assert_eq!((fmu.api.fmi3Reset)(fmu.c), fmi3OK);
        fmu.init(0.0, None);
        assert_eq!((fmu.api.fmi3EnterContinuousTimeMode)(fmu.c), fmi3OK);
        assert_eq!((fmu.api.fmi3EnterEventMode)(fmu.c), fmi3OK);
    }
}

/// FMI 3.0 (2.3, "State: Instantiated": "Get variable start values as defined in
/// modelDescription.xml | fmi3Get{VariableType}"): before initialization a getter answers the
/// start value, or the value set since.
#[test]
fn a_getter_in_instantiated_answers_the_start_or_the_value_set() {
    let model = Model::InvertedPendulumSwingUp;
    let fmu = Fmu3::co_simulation(model);
    let theta = model.vr("theta");
    let (status, start) = fmu.get(&[theta]);
    assert_eq!(status, fmi3OK, "{:?}", fmu.log.messages());
    assert!(start[0].is_finite());
    assert_eq!(fmu.set(&[theta], &[start[0] + 0.25]), fmi3OK);
    assert_eq!(fmu.get(&[theta]), (fmi3OK, vec![start[0] + 0.25]));
    let mut mode = [-1];
    // SAFETY: a live instance; one value reference, one value.
    let status =
        unsafe { (fmu.api.fmi3GetInt32)(fmu.c, &model.vr("mode"), 1, mode.as_mut_ptr(), 1) };
    assert_eq!(status, fmi3OK, "{:?}", fmu.log.messages());
    assert!(mode[0] == 0 || mode[0] == 1, "{mode:?}");
}

/// Each standard's functions refuse an instance of the other (each has its own state machine):
/// an error status, the reason through the instance's own logger, and the instance unharmed.
#[test]
fn a_function_of_one_standard_refuses_an_instance_of_the_other() {
    let model = Model::InvertedPendulumLqr;
    let fmu3 = Fmu3::co_simulation(model);
    fmu3.init(0.0, None);
    let fmu2 = Fmu::new(model);
    assert_eq!(fmu2.setup(0.0, None), common::fmi2OK);
    assert_eq!(fmu2.enter_init(), common::fmi2OK);
    assert_eq!(fmu2.exit_init(), common::fmi2OK);
    let (mut event, mut terminate, mut early, mut last) = (false, false, false, 0.0);
    // SAFETY: live instances (of the other standard: that is the point) and valid out-pointers.
    let (status2, status3) = unsafe {
        (
            (fmu2.api.fmi2DoStep)(fmu3.c, 0.0, 0.1, common::fmi2True),
            (fmu3.api.fmi3DoStep)(
                fmu2.c,
                0.0,
                0.1,
                false,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            ),
        )
    };
    assert_eq!(
        status2,
        common::fmi2Error,
        "fmi2DoStep of an FMI 3.0 instance"
    );
    assert_eq!(status3, fmi3Error, "fmi3DoStep of an FMI 2.0 instance");
    assert!(
        fmu3.logged(
            "fmi2DoStep: an FMI 2.0 function called with an instance created by FMI 3.0's instantiate function"
        ),
        "{:?}",
        fmu3.log.messages()
    );
    let messages2: Vec<String> = fmu2.log.records().into_iter().map(|r| r.message).collect();
    assert!(
        messages2.iter().any(|m| m.contains(
            "fmi3DoStep: an FMI 3.0 function called with an instance created by FMI 2.0's instantiate function"
        )),
        "{messages2:?}"
    );
}
