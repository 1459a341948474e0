//! The start parameters `x_start`, `x_dot_start`, `theta_start`, `theta_dot_start` of the models
//! with a state, through the C ABI: setting one sets the state variable too, the last value set
//! wins, and like every fixed parameter they are refused once initialization is over.

mod common;
use common::*;

const STATE: [&str; 4] = ["x", "x_dot", "theta", "theta_dot"];
const WITH_STATE: [Model; 2] = [Model::InvertedPendulum, Model::InvertedPendulumLqr];

fn start_name(state: &str) -> String {
    format!("{state}_start")
}

fn starts(fmu: &Fmu) -> Vec<f64> {
    let names: Vec<String> = STATE.iter().map(|s| start_name(s)).collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    fmu.get_all(&names)
}

#[test]
fn the_start_parameters_default_to_the_state_start_values_and_reset_restores_them() {
    for model in WITH_STATE {
        let fmu = Fmu::new(model);
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(starts(&fmu), fmu.state().to_vec(), "{model:?}");
        let defaults: Vec<f64> = STATE.iter().map(|s| model.start(s)).collect();
        assert_eq!(starts(&fmu), defaults, "{model:?}");
        // After a run from another start, fmi2Reset brings back both.
        assert_eq!(fmu.set("theta_start", 0.9), fmi2OK);
        assert_eq!(fmu.exit_init(), fmi2OK);
        fmu.run(0.0, 0.01, 5);
        assert_eq!(fmu.reset(), fmi2OK);
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(starts(&fmu), defaults, "{model:?}");
        assert_eq!(fmu.state().to_vec(), defaults, "{model:?}");
    }
}

#[test]
fn setting_a_start_parameter_sets_the_state_before_and_during_initialization() {
    let values = [-0.5, 0.25, 0.3, -0.125];
    for model in WITH_STATE {
        // In Instantiated (before fmi2EnterInitializationMode) ...
        let fmu = Fmu::new(model);
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        for (state, value) in STATE.iter().zip(values) {
            assert_eq!(
                fmu.set(&start_name(state), value),
                fmi2OK,
                "{model:?} {state}"
            );
        }
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(fmu.state(), values, "{model:?}");
        assert_eq!(starts(&fmu), values.to_vec(), "{model:?}");
        // ... and in Initialization Mode.
        assert_eq!(fmu.set("theta_start", 0.2), fmi2OK);
        assert_eq!(fmu.get("theta"), 0.2, "{model:?}");
        assert_eq!(fmu.exit_init(), fmi2OK);
        assert_eq!(fmu.get("theta"), 0.2, "{model:?}");

        // The run from the start parameters is the run from the state set directly, bit for bit.
        let direct = Fmu::new(model);
        assert_eq!(direct.setup(0.0, None), fmi2OK);
        for (state, value) in STATE.iter().zip(values) {
            assert_eq!(direct.set(state, value), fmi2OK);
        }
        assert_eq!(direct.set("theta", 0.2), fmi2OK);
        assert_eq!(direct.enter_init(), fmi2OK);
        assert_eq!(direct.exit_init(), fmi2OK);
        fmu.run(0.0, 0.01, 50);
        direct.run(0.0, 0.01, 50);
        assert_eq!(
            fmu.state().map(f64::to_bits),
            direct.state().map(f64::to_bits),
            "{model:?}"
        );
        assert_ne!(fmu.get("theta"), 0.2, "{model:?}: the state moved");
        // The start parameter keeps the value it was given; the state moved on.
        assert_eq!(fmu.get("theta_start"), 0.2, "{model:?}");
        // The directly set instance's start parameter was never touched.
        assert_eq!(
            direct.get("theta_start"),
            model.start("theta_start"),
            "{model:?}"
        );
    }
}

#[test]
fn the_last_value_set_wins_in_co_simulation_and_model_exchange() {
    for (model, fmu) in WITH_STATE
        .into_iter()
        .flat_map(|m| [(m, Fmu::new(m)), (m, Fmu::model_exchange(m))])
    {
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        // The start parameter, then the output: the output's value.
        assert_eq!(fmu.set("theta_start", 0.3), fmi2OK);
        assert_eq!(fmu.set("theta", 0.4), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(
            fmu.get_all(&["theta", "theta_start"]),
            [0.4, 0.3],
            "{model:?}"
        );
        // The output, then the start parameter: the start parameter's value.
        assert_eq!(fmu.set("x", 1.0), fmi2OK);
        assert_eq!(fmu.set("x_start", -1.0), fmi2OK);
        assert_eq!(fmu.get_all(&["x", "x_start"]), [-1.0, -1.0], "{model:?}");
        // Within one fmi2SetReal call, the order of the array.
        let (theta, theta_start) = (model.vr("theta"), model.vr("theta_start"));
        assert_eq!(fmu.set_reals(&[(theta_start, 0.5), (theta, 0.6)]), fmi2OK);
        assert_eq!(
            fmu.get_all(&["theta", "theta_start"]),
            [0.6, 0.5],
            "{model:?}"
        );
        assert_eq!(fmu.set_reals(&[(theta, 0.7), (theta_start, 0.8)]), fmi2OK);
        assert_eq!(
            fmu.get_all(&["theta", "theta_start"]),
            [0.8, 0.8],
            "{model:?}"
        );
        // Both sides of two pairs were given different values: a warning for each.
        assert_eq!(fmu.exit_init(), fmi2Warning, "{model:?}");
        assert_eq!(fmu.records_with(fmi2Warning).len(), 2, "{model:?}");
        assert_eq!(fmu.get("theta"), 0.8, "{model:?}");
    }
}

/// A Co-Simulation and a Model Exchange instance of a model.
const INTERFACES: [fn(Model) -> Fmu; 2] = [Fmu::new, Fmu::model_exchange];

#[test]
fn both_sides_of_a_pair_set_to_different_values_warn_at_the_end_of_initialization() {
    for (model, instance) in WITH_STATE
        .into_iter()
        .flat_map(|m| INTERFACES.map(|i| (m, i)))
    {
        let fmu = instance(model);
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        assert_eq!(fmu.set("theta", 0.1), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(fmu.set("theta_start", 0.2), fmi2OK);
        assert_eq!(fmu.exit_init(), fmi2Warning, "{model:?}");
        let warnings = fmu.records_with(fmi2Warning);
        assert_eq!(warnings.len(), 1, "{model:?}: {warnings:?}");
        let w = &warnings[0];
        assert_eq!(w.category, "logStatusWarning", "{model:?}");
        for part in [
            "fmi2ExitInitializationMode",
            "theta = 0.1",
            "theta_start = 0.2",
            "theta = 0.2 is used",
        ] {
            assert!(w.message.contains(part), "{model:?}: {part:?} in {w:?}");
        }
        assert_eq!(fmu.get("theta"), 0.2, "{model:?}: the last one set wins");

        // The other order: the state set directly, last, is used.
        let fmu = instance(model);
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        assert_eq!(fmu.set("x_dot_start", -0.5), fmi2OK);
        assert_eq!(fmu.set("x_dot", 0.25), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(fmu.exit_init(), fmi2Warning, "{model:?}");
        let warnings = fmu.records_with(fmi2Warning);
        assert_eq!(warnings.len(), 1, "{model:?}: {warnings:?}");
        for part in ["x_dot = 0.25", "x_dot_start = -0.5", "x_dot = 0.25 is used"] {
            assert!(
                warnings[0].message.contains(part),
                "{model:?}: {part:?} in {warnings:?}"
            );
        }
        assert_eq!(fmu.get("x_dot"), 0.25, "{model:?}");
    }
}

#[test]
fn one_side_of_a_pair_or_both_alike_initialize_quietly() {
    for (model, instance) in WITH_STATE
        .into_iter()
        .flat_map(|m| INTERFACES.map(|i| (m, i)))
    {
        let fmu = instance(model);
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        assert_eq!(fmu.set("theta", 0.1), fmi2OK); // one side only
        assert_eq!(fmu.set("x_start", 0.3), fmi2OK); // the other side only
        assert_eq!(fmu.set("theta_dot", -0.2), fmi2OK); // both, to the same value
        assert_eq!(fmu.set("theta_dot_start", -0.2), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(fmu.exit_init(), fmi2OK, "{model:?}");
        assert_eq!(fmu.records_with(fmi2Warning), [], "{model:?}");
        // A pair set differently before an fmi2Reset does not warn after it.
        assert_eq!(fmu.reset(), fmi2OK);
        assert_eq!(fmu.set("theta", 0.5), fmi2OK);
        assert_eq!(fmu.set("theta_start", 0.6), fmi2OK);
        assert_eq!(fmu.reset(), fmi2OK);
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(fmu.exit_init(), fmi2OK, "{model:?}");
    }
}

#[test]
fn a_start_parameter_cannot_be_set_after_initialization() {
    for model in WITH_STATE {
        for state in STATE {
            let fmu = Fmu::new(model);
            fmu.initialize();
            fmu.run(0.0, 0.01, 3);
            let before = fmu.state();
            let parameter = start_name(state);
            let start = fmu.get(&parameter);
            fmu.clear_log();
            assert_eq!(fmu.set(&parameter, 0.7), fmi2Error, "{model:?} {parameter}");
            let errors = fmu.records_with(fmi2Error);
            assert!(
                errors
                    .iter()
                    .any(|r| r.message.contains(&parameter) && r.message.contains("cannot be set")),
                "{model:?}: {errors:?}"
            );
            // Nothing changed, and the instance is in the Error state.
            assert_eq!(fmu.state(), before, "{model:?} {parameter}");
            assert_eq!(fmu.get(&parameter), start, "{model:?} {parameter}");
            assert_eq!(fmu.do_step(0.03, 0.01), fmi2Error, "{model:?}: Error state");
            // fmi2Reset brings back the start values, the start parameters' included.
            assert_eq!(fmu.reset(), fmi2OK);
            assert_eq!(fmu.set(&parameter, 0.7), fmi2OK);
            assert_eq!(fmu.setup(0.0, None), fmi2OK);
            assert_eq!(fmu.enter_init(), fmi2OK);
            assert_eq!(fmu.get(state), 0.7, "{model:?} {state}");
        }
    }
}

#[test]
fn the_controller_alone_has_no_start_parameters() {
    let names: Vec<String> = Model::LqrController
        .variables()
        .into_iter()
        .map(|v| v.name)
        .collect();
    assert!(
        !names.iter().any(|n| n.ends_with("_start")),
        "{names:?}: the controller has no state"
    );
}
