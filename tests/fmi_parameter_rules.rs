//! The parameter rules come from one place, the model description: every declared `min`/`max` is
//! enforced by the FMU (FMI's bounds are inclusive: the bound itself is accepted), a `min` named
//! in the vendor annotation `ExclusiveMin` is refused itself too (`M > 0`), and no parameter
//! without a declared bound is refused for being negative (so every rule the FMU enforces is
//! declared). Through the C ABI, in both interfaces, each parameter alone off its default.

mod common;
use common::*;

/// The status of `fmi2ExitInitializationMode` with `name = value` and every other value at its
/// start, and the log.
fn exit_with(model: Model, fmu_type: fmi2Type, name: &str, value: f64) -> (fmi2Status, String) {
    let fmu = Fmu::with_type(model, &Fmu::unique_name(model), false, fmu_type);
    assert_eq!(
        fmu.set(name, value),
        fmi2OK,
        "{model:?}: set {name} = {value}"
    );
    assert_eq!(fmu.setup(0.0, None), fmi2OK);
    assert_eq!(fmu.enter_init(), fmi2OK);
    let status = fmu.exit_init();
    let log = fmu
        .records()
        .into_iter()
        .map(|r| r.message)
        .collect::<Vec<_>>();
    (status, log.join("\n"))
}

fn parameters(model: Model) -> Vec<ScalarVariable> {
    model
        .variables()
        .into_iter()
        .filter(|v| v.causality == Causality::Parameter)
        .collect()
}

#[test]
fn the_generated_tables_carry_the_declared_bounds() {
    for model in MODELS {
        let exclusive = model.exclusive_min();
        for (v, info) in model.variables().iter().zip(model.info().variables) {
            assert_eq!(info.name, v.name);
            assert_eq!(
                (info.min, info.max),
                (v.attributes.min, v.attributes.max),
                "{model:?}: {}",
                v.name
            );
            assert_eq!(
                info.exclusive_min,
                exclusive.contains(&v.name),
                "{}",
                v.name
            );
        }
        for name in &exclusive {
            let v = model.variables().into_iter().find(|v| &v.name == name);
            assert!(
                v.and_then(|v| v.attributes.min).is_some(),
                "{model:?}: {name} has no min"
            );
        }
    }
}

#[test]
fn every_declared_bound_is_enforced_and_every_enforced_rule_declared() {
    let mut probed = 0;
    for model in MODELS {
        let exclusive = model.exclusive_min();
        for v in parameters(model) {
            for fmu_type in [fmi2CoSimulation, fmi2ModelExchange] {
                let what = format!("{model:?} (type {fmu_type}): {}", v.name);
                match v.attributes.min {
                    Some(min) => {
                        let (status, log) =
                            exit_with(model, fmu_type, &v.name, min - min.abs().max(1.0));
                        assert_eq!(status, fmi2Error, "{what} below its min: {log}");
                        assert!(
                            log.contains(&format!("invalid parameter {} =", v.name)),
                            "{what}: {log}"
                        );
                        let (status, log) = exit_with(model, fmu_type, &v.name, min);
                        if exclusive.contains(&v.name) {
                            assert_eq!(status, fmi2Error, "{what} = its exclusive min: {log}");
                            // "the rule is M > 0", or the LQR design's "... with g = 0 ...".
                            assert!(
                                log.contains(&format!("{} = {min}", v.name)),
                                "{what}: {log}"
                            );
                        } else {
                            assert_eq!(status, fmi2OK, "{what} = its (inclusive) min: {log}");
                        }
                    }
                    // No bound declared: a negative value is not refused.
                    None => {
                        let (status, log) = exit_with(model, fmu_type, &v.name, -1.0);
                        assert_eq!(status, fmi2OK, "{what} = -1 with no min declared: {log}");
                    }
                }
                if let Some(max) = v.attributes.max {
                    let (status, log) =
                        exit_with(model, fmu_type, &v.name, max + max.abs().max(1.0));
                    assert_eq!(status, fmi2Error, "{what} above its max: {log}");
                    assert_eq!(
                        exit_with(model, fmu_type, &v.name, max).0,
                        fmi2OK,
                        "{what} = its max"
                    );
                }
                probed += 1;
            }
        }
    }
    assert!(
        probed >= 2 * (8 + 16 + 14),
        "{probed} probes: fewer parameters than the FMUs have"
    );
}
