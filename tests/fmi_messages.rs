//! What the FMUs say, read as an importer's logger receives it: numbers as a person writes them,
//! the valid value references stated right, and a call trace that names the variables.

mod common;
use common::*;

fn messages(fmu: &Fmu) -> Vec<String> {
    fmu.records().into_iter().map(|r| r.message).collect()
}

#[test]
fn an_unknown_value_reference_names_the_valid_range() {
    for model in MODELS {
        let fmu = Fmu::new(model);
        let n = model.variables().len() as u32;
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        let (status, _) = fmu.get_reals(&[n]);
        assert_eq!(status, fmi2Error, "{model:?}");
        let expected = format!(
            "unknown value reference {n} (model {} has",
            model.identifier()
        );
        let range = format!("references 0 to {})", n - 1);
        let log = messages(&fmu);
        assert!(
            log.iter()
                .any(|m| m.contains(&expected) && m.contains(&range)),
            "{model:?}: no message naming 0 to {}: {log:?}",
            n - 1
        );
    }
}

#[test]
fn the_horizon_warning_writes_times_as_a_person_does() {
    let fmu = Fmu::new(Model::LqrController);
    assert_eq!(fmu.set("horizon", 0.5), fmi2OK);
    assert_eq!(fmu.setup(0.0, None), fmi2OK);
    assert_eq!(fmu.enter_init(), fmi2OK);
    assert_eq!(fmu.exit_init(), fmi2OK);
    assert_eq!(fmu.do_step(0.0, 0.51), fmi2Warning);
    let log = messages(&fmu);
    assert!(
        log.iter()
            .any(|m| m.contains("t = 0.51 is beyond the end of the finite LQR horizon (t = 0.5)")),
        "{log:?}"
    );
}

#[test]
fn a_refused_parameter_shows_its_value_as_written() {
    let fmu = Fmu::new(Model::InvertedPendulum);
    assert_eq!(fmu.set("M", -1e-300), fmi2OK);
    assert_eq!(fmu.setup(0.0, None), fmi2OK);
    assert_eq!(fmu.enter_init(), fmi2OK);
    assert_eq!(fmu.exit_init(), fmi2Error);
    let log = messages(&fmu);
    assert!(
        log.iter()
            .any(|m| m.contains("invalid parameter M = -1e-300: the rule is M > 0")),
        "{log:?}"
    );
}

#[test]
fn the_call_trace_names_variables_beside_their_value_references() {
    let model = Model::InvertedPendulum;
    let fmu = Fmu::with(model, &Fmu::unique_name(model), true);
    assert_eq!(
        fmu.set_reals(&[(model.vr("M"), 0.75), (model.vr("h"), 1e-5)]),
        fmi2OK
    );
    assert_eq!(fmu.setup(0.0, None), fmi2OK);
    assert_eq!(fmu.enter_init(), fmi2OK);
    let (status, _) = fmu.get_reals(&[model.vr("theta")]);
    assert_eq!(status, fmi2OK);
    let calls: Vec<String> = fmu
        .records()
        .into_iter()
        .filter(|r| r.category == "logCalls")
        .map(|r| r.message)
        .collect();
    let expect = |line: String| {
        assert!(calls.contains(&line), "no {line:?} in {calls:?}");
    };
    expect(format!(
        "fmi2SetReal: M (vr {}) = 0.75, h (vr {}) = 1e-5",
        model.vr("M"),
        model.vr("h")
    ));
    expect(format!(
        "fmi2GetReal: theta (vr {}) = 0.1",
        model.vr("theta")
    ));
    expect("fmi2SetupExperiment(startTime = 0, stopTimeDefined = 0, stopTime = 0)".into());
}

/// Each status a message is logged with has its own category, one the model description's
/// LogCategories declares (FMI 2.0, 2.2.4: the categories an importer can switch with
/// fmi2SetDebugLogging); the call trace (status OK) is `logCalls`. No call logs fmi2Fatal
/// today, so this asks the logger's mapping itself.
#[test]
fn each_status_is_logged_under_its_own_declared_category() {
    use pendulum_fmu::fmi::logger::category_of;
    let expected = [
        (fmi2OK, "logCalls"),
        (fmi2Warning, "logStatusWarning"),
        (fmi2Discard, "logStatusDiscard"),
        (fmi2Error, "logStatusError"),
        (fmi2Fatal, "logStatusFatal"),
    ];
    for (status, category) in expected {
        assert_eq!(
            category_of(status),
            category,
            "the category of status {status}"
        );
        for model in MODELS {
            let declared = model.log_categories();
            assert!(
                declared.iter().any(|c| c == category),
                "{model:?} does not declare {category}: {declared:?}"
            );
        }
    }
}

/// The valid range says "Real references" for a model with no Integer or Boolean variable (its
/// only numbers are Reals) and "references" alone for one that has them (the range is of every
/// type): the swing-up models have the Integer `mode`, the others only Reals.
#[test]
fn the_valid_range_says_real_only_for_a_model_without_integers_or_booleans() {
    let mut seen = (false, false);
    for model in MODELS {
        let variables = model.variables();
        let discrete = variables
            .iter()
            .any(|v| matches!(v.var_type, VarType::Integer | VarType::Boolean));
        let n = variables.len() as u32;
        let fmu = Fmu::new(model);
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(fmu.get_reals(&[n]).0, fmi2Error, "{model:?}");
        let log = messages(&fmu);
        let says = |what: &str| log.iter().any(|m| m.contains(what));
        let range = format!("references 0 to {})", n - 1);
        assert!(says(&range), "{model:?}: {log:?}");
        assert_eq!(
            says(&format!("has Real {range}")),
            !discrete,
            "{model:?} (Integer or Boolean variables: {discrete}): {log:?}"
        );
        if discrete {
            seen.0 = true;
        } else {
            seen.1 = true;
        }
    }
    assert_eq!(
        seen,
        (true, true),
        "models with and without discrete variables"
    );
}
