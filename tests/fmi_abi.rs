//! The C ABI as an importer sees it: exported symbols, platform strings, instantiation (GUID,
//! interface type, arguments), the model description against the code and the start values,
//! and the functions of capabilities the FMUs do not declare.

mod common;
use common::*;
use std::collections::HashSet;
use std::ffi::{c_void, CString};

#[test]
fn all_34_functions_resolve_and_platform_strings() {
    let api = api();
    assert_eq!(FMI2_CS_FUNCTIONS.len(), 34);
    assert_eq!(
        FMI2_CS_FUNCTIONS.iter().collect::<HashSet<_>>().len(),
        34,
        "names are distinct"
    );
    let mut addresses = HashSet::new();
    for name in FMI2_CS_FUNCTIONS {
        let symbol = CString::new(name).expect("name");
        // SAFETY: only the address is taken, nothing is called through this untyped symbol.
        let address = unsafe { api.library.get::<*const c_void>(symbol.as_bytes_with_nul()) }
            .unwrap_or_else(|e| panic!("{name} is not exported by {}: {e}", api.path.display()));
        // A `Symbol<*const c_void>` dereferences to the symbol's address.
        let address: *const c_void = *address;
        assert!(!address.is_null(), "{name} resolves to NULL");
        addresses.insert(address as usize);
    }
    assert_eq!(addresses.len(), 34, "every function has its own address");
    assert_eq!(api.version(), "2.0");
    assert_eq!(api.types_platform(), "default");
}

#[test]
fn model_description_agrees_with_the_generated_code() {
    let mut guids = HashSet::new();
    for model in MODELS {
        let xml = model.xml();
        let md = model.description();
        assert_eq!(
            md.guid,
            model.guid(),
            "{model:?}: GUID constant vs packaged XML"
        );
        assert!(
            guids.insert(model.guid()),
            "{model:?}: GUID {} is not unique",
            model.guid()
        );
        assert!(
            !xml.contains("@GUID@"),
            "{model:?}: GUID placeholder left in the packaged XML"
        );
        let guid = model.guid();
        assert!(
            guid.len() >= 32 && guid.chars().filter(|c| c.is_ascii_hexdigit()).count() >= 32,
            "{guid}"
        );
        let cosim = md
            .co_simulation
            .as_ref()
            .map(|c| c.interface.model_identifier.as_str());
        assert_eq!(cosim, Some(model.identifier()), "{model:?}: CoSimulation");
        assert_eq!(
            xml.matches("<CoSimulation").count(),
            1,
            "{model:?}: one CoSimulation element"
        );
        let me = md
            .model_exchange
            .as_ref()
            .map(|m| m.interface.model_identifier.as_str());
        assert_eq!(
            me,
            Some(model.identifier()),
            "{model:?}: one modelIdentifier for both interfaces"
        );
        assert_eq!(
            xml.matches("<ModelExchange").count(),
            1,
            "{model:?}: one ModelExchange element beside CoSimulation"
        );
        assert_eq!(md.fmi_version, "2.0");

        let xml_vars = &md.variables;
        let code_vars = model.info().variables;
        assert_eq!(
            xml_vars.len(),
            code_vars.len(),
            "{model:?}: number of variables"
        );
        let mut names = HashSet::new();
        let mut vrs = HashSet::new();
        for (x, c) in xml_vars.iter().zip(code_vars) {
            assert_eq!(x.name, c.name, "{model:?}");
            assert_eq!(x.value_reference, c.value_reference, "{model:?} {}", x.name);
            assert_eq!(x.var_type.name(), c.kind.name(), "{model:?} {}", x.name);
            assert_eq!(x.start_number(), c.start, "{model:?} {}: start", x.name);
            assert!(
                names.insert(x.name.clone()),
                "{model:?}: duplicate name {}",
                x.name
            );
            assert!(
                vrs.insert(x.value_reference),
                "{model:?}: duplicate value reference {}",
                x.value_reference
            );
            // The standard's rule: inputs, parameters and initial exact/approx have a start value;
            // calculated variables have none.
            let needs_start = matches!(x.causality, Causality::Input | Causality::Parameter)
                || matches!(x.initial, Some(Initial::Exact | Initial::Approx));
            assert_eq!(
                needs_start,
                x.start.is_some(),
                "{model:?} {}: start attribute",
                x.name
            );
        }
        let cats = model.log_categories();
        for expected in [
            "logStatusWarning",
            "logStatusDiscard",
            "logStatusError",
            "logStatusFatal",
            "logCalls",
        ] {
            assert!(
                cats.iter().any(|c| c == expected),
                "{model:?}: LogCategories lack {expected}"
            );
        }
        let default = md.default_experiment;
        let info = model.info();
        assert_eq!(
            (default.start_time, default.stop_time, default.step_size),
            (
                Some(info.default_start_time),
                Some(info.default_stop_time),
                Some(info.default_step_size)
            ),
            "{model:?}: DefaultExperiment vs the generated constants"
        );
    }
    // The pendulum FMUs' experiment: the paper's 10 s at 0.01 s.
    for model in PENDULUM_MODELS {
        let default = model.description().default_experiment;
        assert_eq!(
            (default.start_time, default.stop_time, default.step_size),
            (Some(0.0), Some(10.0), Some(0.01)),
            "{model:?}"
        );
    }
    // The named constants agree with the XML.
    let p = Model::InvertedPendulum;
    assert_eq!(inverted_pendulum::vr::theta, p.vr("theta"));
    assert_eq!(inverted_pendulum::vr::E, p.vr("E"));
    assert_eq!(inverted_pendulum::vr::F, p.vr("F"));
    let c = Model::LqrController;
    assert_eq!(lqr_controller::vr::F, c.vr("F"));
    assert_eq!(lqr_controller::vr::x_ref, c.vr("x_ref"));
    assert_eq!(lqr_controller::vr::K_theta_dot, c.vr("K_theta_dot"));
    let cl = Model::InvertedPendulumLqr;
    assert_eq!(
        inverted_pendulum_lqr::vr::F_disturbance,
        cl.vr("F_disturbance")
    );
    assert_eq!(inverted_pendulum_lqr::vr::h_riccati, cl.vr("h_riccati"));
    assert_eq!(inverted_pendulum_lqr::vr::K_x, cl.vr("K_x"));
}

/// The issue's variable lists, with their defaults (start = example 1 / example 4).
#[test]
fn variables_and_defaults_are_the_issues() {
    let plant = [
        ("M", 0.5),
        ("m", 0.2),
        ("l", 0.3),
        ("I", 0.006),
        ("g", 10.0),
        ("c", 0.0),
        ("b", 0.0),
    ];
    let weights = [
        ("q_x", 1.0),
        ("q_x_dot", 1.0),
        ("q_theta", 1.0),
        ("q_theta_dot", 1.0),
        ("r", 1.0),
        ("horizon", 0.0),
        ("terminal_weight", 0.0),
        ("h_riccati", 0.001),
    ];
    let find = |model: Model, name: &str| model.variable(name);
    let check = |model: Model, name: &str, causality: &str, start: Option<f64>| {
        let v = find(model, name);
        assert_eq!(v.causality, causality, "{model:?} {name}");
        assert_eq!(v.start_number(), start, "{model:?} {name}");
    };
    for (name, value) in plant {
        for model in PENDULUM_MODELS {
            check(model, name, "parameter", Some(value));
            assert_eq!(find(model, name).variability, "fixed");
        }
    }
    for (name, value) in weights {
        check(Model::LqrController, name, "parameter", Some(value));
        check(Model::InvertedPendulumLqr, name, "parameter", Some(value));
    }
    check(Model::InvertedPendulum, "h", "parameter", Some(0.001));
    check(Model::InvertedPendulumLqr, "h", "parameter", Some(0.001));
    let p = Model::InvertedPendulum;
    check(p, "F", "input", Some(0.0));
    for (name, start) in [
        ("x", 0.0),
        ("x_dot", 0.0),
        ("theta", 0.1),
        ("theta_dot", 0.0),
    ] {
        check(p, name, "output", Some(start));
        assert_eq!(find(p, name).initial, Some(Initial::Exact));
    }
    check(p, "E", "output", None);
    let c = Model::LqrController;
    for name in ["x", "x_dot", "theta", "theta_dot", "x_ref"] {
        check(c, name, "input", Some(0.0));
    }
    for name in ["F", "K_x", "K_x_dot", "K_theta", "K_theta_dot"] {
        check(c, name, "output", None);
    }
    let cl = Model::InvertedPendulumLqr;
    check(cl, "F_disturbance", "input", Some(0.0));
    check(cl, "x_ref", "input", Some(0.0));
    for (name, start) in [
        ("x", -2.0),
        ("x_dot", 2.0),
        ("theta", 1.0),
        ("theta_dot", 0.0),
    ] {
        check(cl, name, "output", Some(start));
    }
    for name in ["F", "E", "K_x", "K_x_dot", "K_theta", "K_theta_dot"] {
        check(cl, name, "output", None);
    }
}

/// After instantiate + setup + enter initialization, every variable with a start value reads
/// back as that start value, and every other variable is readable (libcosim reads them all).
#[test]
fn start_values_read_back_in_initialization_mode() {
    for model in MODELS {
        let fmu = Fmu::new(model);
        assert_eq!(fmu.setup(0.0, Some(10.0)), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        let vars = model.variables();
        let reals: Vec<u32> = (vars.iter())
            .filter(|v| v.var_type == VarType::Real)
            .map(|v| v.value_reference)
            .collect();
        let (status, _) = fmu.get_reals(&reals);
        assert_eq!(
            status,
            fmi2OK,
            "{model:?}: all Reals at once: {:?}",
            fmu.records()
        );
        for v in vars.iter().filter(|v| v.var_type != VarType::String) {
            let (status, value) = fmu.get_number(v);
            assert_eq!(status, fmi2OK, "{model:?} {}: {:?}", v.name, fmu.records());
            assert!(
                value.is_finite(),
                "{model:?} {} = {value} in Initialization Mode",
                v.name
            );
            if let Some(start) = v.start_number() {
                assert_eq!(value, start, "{model:?} {}: start value", v.name);
            }
        }
        assert_eq!(fmu.exit_init(), fmi2OK, "{model:?}: {:?}", fmu.records());
        assert!(
            fmu.records_with(fmi2Error).is_empty(),
            "{:?}",
            fmu.records()
        );
    }
}

/// The calculated outputs in Initialization Mode, against docs/model.md's formulas and gains.
#[test]
fn calculated_outputs_in_initialization_mode() {
    // Example 1: E = m g l cos(0.1), the cart and pendulum at rest.
    let fmu = Fmu::new(Model::InvertedPendulum);
    fmu.setup(0.0, None);
    fmu.enter_init();
    assert_rel(
        fmu.get("E"),
        0.2 * 10.0 * 0.3 * 0.1f64.cos(),
        1e-12,
        "E of example 1",
    );
    // Start values and parameters set before Initialization Mode are taken into account.
    assert_eq!(
        fmu.set_reals(&[(fmu.model.vr("m"), 0.4), (fmu.model.vr("theta_dot"), 2.0)]),
        fmi2OK
    );
    let plant = Plant { m: 0.4, ..PAPER };
    assert_rel(
        fmu.get("E"),
        plant.energy(&[0.0, 0.0, 0.1, 2.0]),
        1e-12,
        "E after setting m, theta_dot",
    );

    // Example 4: E and F = -K w at w = [-2, 2, 1, 0].
    let cl = Fmu::new(Model::InvertedPendulumLqr);
    cl.setup(0.0, None);
    cl.enter_init();
    let w = [-2.0, 2.0, 1.0, 0.0];
    assert_rel(cl.get("E"), PAPER.energy(&w), 1e-12, "E of example 4");
    assert_rel(
        cl.get("F"),
        lqr_force(&K_EXAMPLE_4, &w),
        1e-5,
        "F of example 4 at t = 0",
    );
    // x_ref shifts the cart reference: F = -K (w - [x_ref, 0, 0, 0]).
    assert_eq!(cl.set("x_ref", 0.5), fmi2OK);
    assert_rel(
        cl.get("F"),
        lqr_force(&K_EXAMPLE_4, &[-2.5, 2.0, 1.0, 0.0]),
        1e-5,
        "F with x_ref = 0.5",
    );
    let k = cl.gain();
    for i in 0..4 {
        assert_rel(
            k[i],
            K_EXAMPLE_4[i],
            1e-5,
            &format!("K[{i}] in Initialization Mode"),
        );
    }
}

#[test]
fn instantiate_refuses_bad_arguments() {
    let ok_guid = Model::InvertedPendulum.guid();
    // Sanity: the good call works, also with a NULL fmuResourceLocation and with a location.
    let good = instantiate_raw(
        Some("good"),
        fmi2CoSimulation,
        Some(ok_guid),
        None,
        true,
        false,
    );
    assert!(!good.c.is_null(), "{:?}", good.log.records());
    let good2 = instantiate_raw(
        Some("good2"),
        fmi2CoSimulation,
        Some(ok_guid),
        Some("file:///nonexistent/resources"),
        true,
        false,
    );
    assert!(!good2.c.is_null(), "{:?}", good2.log.records());

    let cases: [(&str, Option<&str>, fmi2Type, Option<&str>); 5] = [
        (
            "wrong GUID",
            Some("wrong_guid"),
            fmi2CoSimulation,
            Some("{00000000-0000-0000-0000-000000000000}"),
        ),
        ("NULL GUID", Some("null_guid"), fmi2CoSimulation, None),
        (
            "empty instance name",
            Some(""),
            fmi2CoSimulation,
            Some(ok_guid),
        ),
        ("NULL instance name", None, fmi2CoSimulation, Some(ok_guid)),
        ("unknown fmuType", Some("type_7"), 7, Some(ok_guid)),
    ];
    for (what, name, fmu_type, guid) in cases {
        let probe = instantiate_raw(name, fmu_type, guid, None, true, false);
        assert!(
            probe.c.is_null(),
            "{what}: fmi2Instantiate must return NULL"
        );
        let records = probe.log.records();
        assert!(
            records.iter().any(|r| r.status == fmi2Error
                && r.category == "logStatusError"
                && r.message.contains("fmi2Instantiate")),
            "{what}: an error naming fmi2Instantiate must be logged, got {records:?}"
        );
        assert!(records.iter().all(|r| r.format == "%s"), "{records:?}");
    }
    // Each GUID picks its own model of the shared library: the number of variables tells them apart.
    for model in MODELS {
        let fmu = Fmu::new(model);
        fmu.setup(0.0, None);
        fmu.enter_init();
        let (status, _) = fmu.get_reals(&[model.variables().len() as u32 - 1]);
        assert_eq!(status, fmi2OK);
        let (status, _) = fmu.get_reals(&[model.variables().len() as u32]);
        assert_eq!(
            status, fmi2Error,
            "{model:?}: the reference past the last variable is unknown"
        );
    }
    // NULL callbacks: refused (nothing can be logged), and no crash.
    let probe = instantiate_raw(
        Some("null_callbacks"),
        fmi2CoSimulation,
        Some(ok_guid),
        None,
        false,
        true,
    );
    assert!(probe.c.is_null(), "NULL functions must be refused");
    assert!(
        stray_records().is_empty(),
        "messages with a foreign componentEnvironment: {:?}",
        stray_records()
    );
}

/// The FMU keeps copies of what it is given: the instance name and the callback struct may be
/// gone after fmi2Instantiate returns (FMI 2.0.4, 2.1.5: the importer need not keep them).
#[test]
fn instantiate_copies_the_name_and_the_callbacks() {
    let sink = RegisteredSink::new();
    let name = CString::new("temporary_name").expect("name");
    let guid = CString::new(Model::InvertedPendulum.guid()).expect("guid");
    let mut functions = Box::new(callbacks(sink.env));
    // SAFETY: valid NUL-terminated strings and callback struct for the call.
    let c = unsafe {
        (api().fmi2Instantiate)(
            name.as_ptr(),
            fmi2CoSimulation,
            guid.as_ptr(),
            std::ptr::null(),
            &*functions,
            fmi2False,
            fmi2False,
        )
    };
    assert!(!c.is_null(), "{:?}", sink.log.records());
    // Clobber the caller's copies: a NULL logger, a NULL environment, and a freed name.
    functions.logger = None;
    functions.componentEnvironment = std::ptr::null_mut();
    drop(functions);
    drop(name);
    drop(guid);
    // An out-of-order call must still be logged through the original logger, with the original
    // environment and name.
    // SAFETY: `c` is live.
    let status = unsafe { (api().fmi2DoStep)(c, 0.0, 0.01, fmi2True) };
    assert_eq!(status, fmi2Error);
    let records = sink.log.records();
    let rec = records
        .iter()
        .find(|r| r.message.contains("fmi2DoStep"))
        .unwrap_or_else(|| panic!("{records:?}"));
    assert_eq!(rec.instance, "temporary_name");
    // SAFETY: `c` is live, freed once.
    unsafe { (api().fmi2FreeInstance)(c) };
    drop(sink);
    assert!(stray_records().is_empty(), "{:?}", stray_records());
}

/// fmi2Instantiate with loggingOn traces the call under logCalls.
#[test]
fn instantiate_with_logging_on_traces_itself() {
    let fmu = Fmu::with(Model::LqrController, "traced", true);
    let records = fmu.records();
    assert!(
        records.iter().any(|r| r.category == "logCalls"
            && r.message.contains("fmi2Instantiate")
            && r.instance == "traced"),
        "{records:?}"
    );
    let quiet = Fmu::with(Model::LqrController, "quiet", false);
    assert!(
        quiet.records().is_empty(),
        "loggingOn = false: no trace, got {:?}",
        quiet.records()
    );
}

/// Capabilities that are not declared: fmi2Error with a message naming the function; the
/// fmi2Get*Status family answers fmi2Discard for a kind it cannot give.
#[test]
fn undeclared_capabilities() {
    let api = api();
    let fmu = Fmu::new(Model::InvertedPendulum);
    let c = fmu.c;
    // E: an output that is no state, so never a known.
    let vr = [fmu.model.vr("E")];
    let vr_p = vr.as_ptr();
    let order = [1 as fmi2Integer];
    let order_p = order.as_ptr();
    let mut real = [0.0f64];
    let real_p = real.as_mut_ptr();
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    let state_p: *mut fmi2FMUstate = &mut state;
    let mut size = 0usize;
    let size_p: *mut usize = &mut size;
    let mut bytes = [0 as fmi2Byte; 8];
    let bytes_p = bytes.as_mut_ptr();
    let mut int_value = [0 as fmi2Integer];
    let int_p = int_value.as_mut_ptr();
    let mut bool_value = [0 as fmi2Boolean];
    let bool_p = bool_value.as_mut_ptr();
    let mut str_value = [std::ptr::null() as fmi2String];
    let str_p = str_value.as_mut_ptr();
    let fake_state = 8usize as fmi2FMUstate;
    type Call = (&'static str, Box<dyn Fn() -> fmi2Status>);
    // FMU states and directional derivatives are declared (tests/fmi_fmu_state.rs); here they
    // are only handed things that are not ours: a made-up state handle, a blob that is no
    // state, an output that is no state as a known.
    let calls: Vec<Call> = vec![
        (
            "fmi2SetFMUstate",
            // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
            Box::new(move || unsafe { (api.fmi2SetFMUstate)(c, fake_state) }),
        ),
        (
            "fmi2SerializedFMUstateSize",
            // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
            Box::new(move || unsafe { (api.fmi2SerializedFMUstateSize)(c, fake_state, size_p) }),
        ),
        (
            "fmi2SerializeFMUstate",
            // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
            Box::new(move || unsafe { (api.fmi2SerializeFMUstate)(c, fake_state, bytes_p, 8) }),
        ),
        (
            "fmi2DeSerializeFMUstate",
            // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
            Box::new(move || unsafe { (api.fmi2DeSerializeFMUstate)(c, bytes_p, 8, state_p) }),
        ),
        (
            "fmi2GetDirectionalDerivative",
            // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
            Box::new(move || unsafe {
                (api.fmi2GetDirectionalDerivative)(c, vr_p, 1, vr_p, 1, real_p, real_p)
            }),
        ),
        (
            "fmi2SetRealInputDerivatives",
            // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
            Box::new(move || unsafe {
                (api.fmi2SetRealInputDerivatives)(c, vr_p, 1, order_p, real_p)
            }),
        ),
        (
            "fmi2GetRealOutputDerivatives",
            // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
            Box::new(move || unsafe {
                (api.fmi2GetRealOutputDerivatives)(c, vr_p, 1, order_p, real_p)
            }),
        ),
        // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
        (
            "fmi2CancelStep",
            Box::new(move || unsafe { (api.fmi2CancelStep)(c) }),
        ),
        // Integer, Boolean and String variables do not exist: any reference is unknown.
        (
            "fmi2GetInteger",
            // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
            Box::new(move || unsafe { (api.fmi2GetInteger)(c, vr_p, 1, int_p) }),
        ),
        (
            "fmi2GetBoolean",
            // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
            Box::new(move || unsafe { (api.fmi2GetBoolean)(c, vr_p, 1, bool_p) }),
        ),
        (
            "fmi2GetString",
            // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
            Box::new(move || unsafe { (api.fmi2GetString)(c, vr_p, 1, str_p) }),
        ),
        (
            "fmi2SetInteger",
            // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
            Box::new(move || unsafe { (api.fmi2SetInteger)(c, vr_p, 1, int_p) }),
        ),
        (
            "fmi2SetBoolean",
            // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
            Box::new(move || unsafe { (api.fmi2SetBoolean)(c, vr_p, 1, bool_p) }),
        ),
        (
            "fmi2SetString",
            // SAFETY: `c` is live; every pointer points to live local storage of the right type (one element).
            Box::new(move || unsafe { (api.fmi2SetString)(c, vr_p, 1, str_p) }),
        ),
    ];
    for (name, call) in &calls {
        // Each refusal puts the instance into the Error state: start again from a fresh run.
        assert_eq!(fmu.reset(), fmi2OK);
        fmu.initialize();
        fmu.clear_log();
        assert_eq!(call(), fmi2Error, "{name}");
        fmu.assert_error_logged(name);
    }

    assert_eq!(fmu.reset(), fmi2OK);
    fmu.initialize();
    fmu.clear_log();
    // SAFETY: `c` is live; with nvr = 0 no array is touched, so NULL is fine; the status
    // pointers point to one value each.
    unsafe {
        assert_eq!(
            (api.fmi2GetInteger)(c, std::ptr::null(), 0, std::ptr::null_mut()),
            fmi2OK
        );
        assert_eq!(
            (api.fmi2GetBoolean)(c, std::ptr::null(), 0, std::ptr::null_mut()),
            fmi2OK
        );
        assert_eq!(
            (api.fmi2GetString)(c, std::ptr::null(), 0, std::ptr::null_mut()),
            fmi2OK
        );
        assert_eq!(
            (api.fmi2SetInteger)(c, std::ptr::null(), 0, std::ptr::null()),
            fmi2OK
        );
        assert_eq!(
            (api.fmi2SetBoolean)(c, std::ptr::null(), 0, std::ptr::null()),
            fmi2OK
        );
        assert_eq!(
            (api.fmi2SetString)(c, std::ptr::null(), 0, std::ptr::null()),
            fmi2OK
        );
        // Freeing a NULL state is ignored.
        let mut null_state: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!((api.fmi2FreeFMUstate)(c, &mut null_state), fmi2OK);
        // The status family answers fmi2Discard for a kind it cannot give.
        let mut status_value: fmi2Status = -1;
        assert_eq!(
            (api.fmi2GetStatus)(c, fmi2DoStepStatus, &mut status_value),
            fmi2Discard
        );
        let mut integer: fmi2Integer = 0;
        assert_eq!(
            (api.fmi2GetIntegerStatus)(c, fmi2DoStepStatus, &mut integer),
            fmi2Discard
        );
        let mut string: fmi2String = std::ptr::null();
        assert_eq!(
            (api.fmi2GetStringStatus)(c, fmi2PendingStatus, &mut string),
            fmi2Discard
        );
    }
    assert_eq!(fmu.real_status(fmi2DoStepStatus).0, fmi2Discard);
    assert_eq!(fmu.boolean_status(fmi2DoStepStatus).0, fmi2Discard);
    // fmi2Discard here is an answer, not a failure: the instance goes on.
    assert_eq!(fmu.real_status(fmi2LastSuccessfulTime), (fmi2OK, 0.0));
    assert_eq!(fmu.boolean_status(fmi2Terminated), (fmi2OK, fmi2False));
    assert_eq!(fmu.do_step(0.0, 0.25), fmi2OK);
    assert_eq!(fmu.real_status(fmi2LastSuccessfulTime), (fmi2OK, 0.25));
    assert!(
        fmu.records_with(fmi2Error).is_empty(),
        "{:?}",
        fmu.records()
    );
    drop(calls);
    let _ = (real, state, size, bytes, int_value, bool_value, str_value);
}
