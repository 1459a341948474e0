//! fmi2GetDirectionalDerivative where the standard allows it beyond the outputs: in
//! Initialization Mode, every initial unknown by every known of its `InitialUnknowns` entry
//! (parameters included: the LQR gain's sensitivity), and in Co-Simulation step mode the state
//! derivatives. Against central differences of the FMU's own values at two operating points, in
//! both interfaces, through the C ABI; and the refusals where there is no derivative.

mod common;
use common::*;

const FRICTION: &[(&str, f64)] = &[("b", 0.3), ("c", 0.05)];
const FINITE_HORIZON: &[(&str, f64)] = &[
    ("horizon", 1.5),
    ("terminal_weight", 2.0),
    ("h_riccati", 0.01),
];
const START: &[(&str, f64)] = &[
    ("x_start", 0.2),
    ("x_dot_start", -0.5),
    ("theta_start", 0.4),
    ("theta_dot_start", -0.3),
];

/// Two operating points per model: the defaults (an infinite horizon), and frictions, a finite
/// horizon with a terminal weight, a state and inputs away from zero.
fn operating_points(model: Model) -> [Vec<(&'static str, f64)>; 2] {
    let all = |extra: &[(&'static str, f64)]| {
        let mut point: Vec<_> = [FRICTION, FINITE_HORIZON, START, extra].concat();
        point.retain(|(name, _)| model.variables().iter().any(|v| v.name == *name));
        point
    };
    let inputs: &[(&str, f64)] = match model.identifier() {
        "InvertedPendulum" => &[("F", 1.5)],
        "LqrController" => &[
            ("x", 0.1),
            ("x_dot", -0.2),
            ("theta", 0.05),
            ("theta_dot", 0.1),
            ("x_ref", 0.3),
        ],
        // Swinging up (the balancing law is the LqrController's).
        "SwingUpController" => &[
            ("x", 0.1),
            ("x_dot", -0.2),
            ("theta", 2.5),
            ("theta_dot", 1.0),
            ("x_ref", 0.3),
        ],
        _ => &[("F_disturbance", 0.5), ("x_ref", 0.3)],
    };
    [Vec::new(), all(inputs)]
}

/// An instance in Initialization Mode at `point`, with `perturbed` set there (time: as the start
/// time).
fn in_initialization(
    model: Model,
    fmu_type: fmi2Type,
    point: &[(&str, f64)],
    perturbed: Option<(&str, f64)>,
) -> Fmu {
    let fmu = Fmu::with_type(model, &Fmu::unique_name(model), false, fmu_type);
    for (name, value) in point {
        assert_eq!(fmu.set(name, *value), fmi2OK, "{name}");
    }
    let start = match perturbed {
        Some(("time", t)) => t,
        _ => 0.0,
    };
    assert_eq!(fmu.setup(start, None), fmi2OK);
    assert_eq!(fmu.enter_init(), fmi2OK);
    if let Some((name, value)) = perturbed.filter(|(name, _)| *name != "time") {
        assert_eq!(fmu.set(name, value), fmi2OK, "{name}");
    }
    fmu
}

/// Whether the gain has no derivative by `known` at `point`: `horizon` always, `h_riccati`
/// under a finite horizon (both set the table's grid).
fn piecewise(model: Model, point: &[(&str, f64)], known: &str) -> bool {
    let finite = point.iter().any(|(n, v)| *n == "horizon" && *v > 0.0);
    model.identifier() != "InvertedPendulum"
        && (known == "horizon" || (known == "h_riccati" && finite))
}

/// The derivative at `value` of `f` (a vector function of one variable) by differences, to
/// O(eps^4): Richardson's extrapolation `(4 D(eps / 2) - D(eps)) / 3` of central differences
/// `D` with `eps` 1e-3 of the value (1e-3 at 0). One-sided where `side` says so (+1: a
/// parameter at 0, whose rule is ">= 0"; -1 or +1: the side where a held discrete part stays
/// as it is), extrapolated from the differences `f(v + 2e) - f(v + e)`, `f(v + e) - f(v)`
/// with `e = side eps`: `(-f(v + 2 e) + 4 f(v + e) - 3 f(v)) / (2 e)`, O(eps^2), `eps` 1e-5.
fn richardson(value: f64, side: Option<f64>, f: impl Fn(f64) -> Vec<f64>) -> Vec<f64> {
    if let Some(side) = side {
        let e = 1e-5 * side;
        let (zero, one, two) = (f(value), f(value + e), f(value + 2.0 * e));
        return (0..zero.len())
            .map(|i| (4.0 * one[i] - two[i] - 3.0 * zero[i]) / (2.0 * e))
            .collect();
    }
    let eps = 1e-3 * if value == 0.0 { 1.0 } else { value.abs() };
    let central = |e: f64| {
        let (plus, minus) = (f(value + e), f(value - e));
        (0..plus.len())
            .map(|i| (plus[i] - minus[i]) / (2.0 * e))
            .collect::<Vec<f64>>()
    };
    let (coarse, fine) = (central(eps), central(eps / 2.0));
    (0..fine.len())
        .map(|i| (4.0 * fine[i] - coarse[i]) / 3.0)
        .collect()
}

fn is_variable(model: Model, name: &str) -> bool {
    model.variables().iter().any(|v| v.name == name)
}

fn is_parameter(model: Model, name: &str) -> bool {
    model
        .variables()
        .iter()
        .any(|v| v.name == name && v.causality == "parameter")
}

/// The side of `value` on which to take differences by `known` (`None`: both). A parameter at
/// 0 (rule ">= 0"): above. The swing-up plant at its start, hanging at rest, swings with the
/// sign `s` of `theta_dot cos(theta)` held at +1 (`theta_dot cos(theta)` = 0 there): the
/// initial unknowns jump with `theta_dot`'s sign, and the derivative served is that of the
/// held branch, the side `theta_dot < 0` (where `theta_dot cos(theta) > 0`).
fn difference_side(model: Model, point: &[(&str, f64)], known: &str, value: f64) -> Option<f64> {
    let hanging_at_rest = model.identifier() == "InvertedPendulumSwingUp" && point.is_empty();
    if hanging_at_rest && (known == "theta_dot" || known == "theta_dot_start") {
        Some(-1.0)
    } else {
        (value == 0.0 && is_parameter(model, known)).then_some(1.0)
    }
}

/// The largest `|partial - difference| / max(1, |partial|)` over every initial unknown and
/// every known of its entry, at both points of `model`, in `fmu_type`; asserts the refusals.
fn initial_agreement(model: Model, fmu_type: fmi2Type) -> f64 {
    // Directional derivatives are of Real variables (the swing-up's mode is an Integer).
    let entries: Vec<_> = initial_unknowns(model)
        .into_iter()
        .filter(|(unknown, _)| model.variable(unknown).var_type == VarType::Real)
        .collect();
    let unknowns: Vec<&str> = entries.iter().map(|(u, _)| u.as_str()).collect();
    let mut knowns: Vec<&str> = entries
        .iter()
        .flat_map(|(_, k)| k.iter().map(String::as_str))
        .collect();
    // Also the knowns no initial unknown depends on: time (the start time) and h.
    knowns.extend(["time", "h"].into_iter().filter(|k| is_variable(model, k)));
    knowns.sort();
    knowns.dedup();
    let mut worst = 0.0_f64;
    for point in operating_points(model) {
        for known in &knowns {
            // A fresh instance per known: a refusal leaves its instance in the Error state.
            let base = in_initialization(model, fmu_type, &point, None);
            let (status, partials) = base.partials(&unknowns, known);
            let where_ = format!("{model:?} at {point:?}: by {known}");
            if piecewise(model, &point, known) {
                assert_eq!(status, fmi2Error, "{where_}");
                let errors = base.assert_error_logged("fmi2GetDirectionalDerivative");
                assert!(
                    errors.iter().any(|r| r.message.contains("piecewise")),
                    "{where_}: {errors:?}"
                );
                continue;
            }
            assert_eq!(status, fmi2OK, "{where_}: {:?}", base.records());
            let value = if *known == "time" {
                0.0
            } else {
                base.get(known)
            };
            let at = |v: f64| {
                let fmu = in_initialization(model, fmu_type, &point, Some((known, v)));
                fmu.get_all(&unknowns)
            };
            let differences = richardson(value, difference_side(model, &point, known, value), at);
            for (i, (unknown, deps)) in entries.iter().enumerate() {
                let difference = differences[i];
                let error = (partials[i] - difference).abs() / partials[i].abs().max(1.0);
                worst = worst.max(error);
                // Measured: 7.1e-10 at most (the gain by b at b = 0, one-sided), 1e-10 and less
                // elsewhere.
                assert!(
                    error < 2e-9,
                    "{where_}: d{unknown}/d{known} = {}, difference {difference}",
                    partials[i]
                );
                assert!(
                    partials[i] == 0.0 || deps.iter().any(|d| d == known),
                    "{where_}: d{unknown}/d{known} = {} but not declared",
                    partials[i]
                );
            }
        }
    }
    worst
}

#[test]
fn initial_unknowns_by_every_known_agree_with_central_differences() {
    for model in MODELS {
        for (fmu_type, interface) in [
            (fmi2CoSimulation, "Co-Simulation"),
            (fmi2ModelExchange, "Model Exchange"),
        ] {
            let worst = initial_agreement(model, fmu_type);
            eprintln!("{model:?}, {interface}: largest relative disagreement {worst:.1e}");
        }
    }
}

/// Where the gain has no derivative, the call is refused with a message that says why; the
/// knowns that do not move the gain are still served there.
#[test]
fn no_derivative_is_refused_saying_why() {
    let refused = |model: Model, point: &[(&str, f64)], unknown: &str, known: &str| {
        let fmu = in_initialization(model, fmi2CoSimulation, point, None);
        assert_eq!(
            fmu.partials(&[unknown], known).0,
            fmi2Error,
            "d{unknown}/d{known}"
        );
        let errors = fmu.assert_error_logged("fmi2GetDirectionalDerivative");
        errors
            .iter()
            .map(|r| r.message.clone())
            .collect::<Vec<_>>()
            .join("\n")
    };
    for model in [Model::LqrController, Model::InvertedPendulumLqr] {
        // Example 3: q_x = 0 leaves the cart position free, an eigenvalue of A - B K at 0.
        let message = refused(model, &[("q_x", 0.0)], "K_x", "r");
        assert!(
            message.contains("singular") && message.contains("q_x = 0"),
            "{message}"
        );
        let fmu = in_initialization(model, fmi2CoSimulation, &[("q_x", 0.0)], None);
        let k = fmu.gain();
        let known = if model == Model::LqrController {
            "x"
        } else {
            "x_start"
        };
        let (status, dk) = fmu.partials(&["F", "K_x"], known);
        assert_eq!(status, fmi2OK, "{:?}", fmu.records());
        assert_eq!(dk, vec![-k[0], 0.0]);
        // The grid parameters, under both horizons for `horizon`.
        for horizon in [0.0, 1.5] {
            let message = refused(model, &[("horizon", horizon)], "K_theta", "horizon");
            assert!(message.contains("piecewise in horizon"), "{message}");
        }
        let message = refused(model, FINITE_HORIZON, "F", "h_riccati");
        assert!(message.contains("piecewise"), "{message}");
        // Under an infinite horizon nothing depends on h_riccati.
        let fmu = in_initialization(model, fmi2CoSimulation, &[], None);
        assert_eq!(
            fmu.partials(&["F", "K_x"], "h_riccati"),
            (fmi2OK, vec![0.0; 2])
        );
    }
    // An unknown that does not depend on the gain is served by horizon too (0).
    let fmu = in_initialization(Model::InvertedPendulumLqr, fmi2CoSimulation, &[], None);
    assert_eq!(
        fmu.partials(&["E", "der(x)"], "horizon"),
        (fmi2OK, vec![0.0; 2])
    );
    // What is no unknown or no known now, and a seed that is no number: refused, saying so.
    let refusal = |unknown: &str, known: &str, seed: f64, initializing: bool| {
        let fmu = in_initialization(Model::InvertedPendulumLqr, fmi2CoSimulation, &[], None);
        if !initializing {
            assert_eq!(fmu.exit_init(), fmi2OK);
        }
        let mut out = [0.0];
        // SAFETY: one unknown, one known, one seed and one result.
        let status = unsafe {
            (fmu.api.fmi2GetDirectionalDerivative)(
                fmu.c,
                [fmu.model.vr(unknown)].as_ptr(),
                1,
                [fmu.model.vr(known)].as_ptr(),
                1,
                [seed].as_ptr(),
                out.as_mut_ptr(),
            )
        };
        assert_eq!(status, fmi2Error, "d{unknown}/d{known}");
        let errors = fmu.assert_error_logged("fmi2GetDirectionalDerivative");
        errors.iter().map(|r| r.message.clone()).collect::<String>()
    };
    let message = refusal("r", "x_start", 1.0, true); // a parameter is a known, never an unknown
    assert!(message.contains("r cannot be an unknown"), "{message}");
    let message = refusal("F", "E", 1.0, false); // an output that is no state is never a known
    assert!(message.contains("E cannot be a known"), "{message}");
    let message = refusal("F", "x_ref", f64::NAN, false);
    assert!(message.contains("dvKnown = NaN"), "{message}");
    // Parameters are knowns of Initialization Mode only.
    for model in MODELS {
        let fmu = Fmu::new(model);
        fmu.initialize();
        let unknown = if model == Model::InvertedPendulum {
            "E"
        } else {
            "F"
        };
        assert_eq!(fmu.partials(&[unknown], "m").0, fmi2Error);
        let errors = fmu.assert_error_logged("fmi2GetDirectionalDerivative");
        assert!(
            errors.iter().any(|r| r.message.contains("m is a parameter")
                && r.message.contains("Initialization Mode only")),
            "{errors:?}"
        );
    }
}

/// Co-Simulation step mode: the state derivatives (`<Derivatives>`) by the inputs, against
/// central differences of `fmi2GetReal` with the input moved, and by the states, equal to Model
/// Exchange's answer at the same state and time.
#[test]
fn state_derivatives_in_co_simulation_step_mode() {
    let derivatives = ["der(x)", "der(x_dot)", "der(theta)", "der(theta_dot)"];
    let mut worst = 0.0_f64;
    for model in [Model::InvertedPendulum, Model::InvertedPendulumLqr] {
        let inputs: &[&str] = if model == Model::InvertedPendulum {
            &["F"]
        } else {
            &["F_disturbance", "x_ref"]
        };
        for point in operating_points(model) {
            let cs = in_initialization(model, fmi2CoSimulation, &point, None);
            assert_eq!(cs.exit_init(), fmi2OK);
            let t = 0.101_234_567_89;
            assert_eq!(cs.do_step(0.0, t), fmi2OK, "{:?}", cs.records());
            for input in inputs {
                let (status, partials) = cs.partials(&derivatives, input);
                assert_eq!(status, fmi2OK, "{input}: {:?}", cs.records());
                let value = cs.get(input);
                let at = |v: f64| {
                    assert_eq!(cs.set(input, v), fmi2OK);
                    cs.get_all(&derivatives)
                };
                let differences = richardson(value, None, at);
                assert_eq!(cs.set(input, value), fmi2OK);
                for ((name, partial), difference) in
                    derivatives.iter().zip(&partials).zip(differences)
                {
                    let error = (partial - difference).abs() / partial.abs().max(1.0);
                    worst = worst.max(error);
                    // Measured: 7.2e-12 at most.
                    assert!(
                        error < 3e-11,
                        "{model:?}: d{name}/d{input} = {partial}, difference {difference}"
                    );
                }
                assert_ne!(partials[1], 0.0, "{model:?}: der(x_dot) depends on {input}");
            }
            // By the states: the same Jacobian as Model Exchange's at the same state and time.
            // (The state set directly, not through the *_start parameters.)
            let mut me_point = point.clone();
            me_point.retain(|(name, _)| !name.ends_with("_start"));
            let me = in_initialization(model, fmi2ModelExchange, &me_point, None);
            assert_eq!(me.set_state(cs.state()), fmi2OK);
            for input in inputs {
                assert_eq!(me.set(input, cs.get(input)), fmi2OK);
            }
            assert_eq!(me.exit_init(), fmi2OK);
            assert_eq!(me_set_time(&me, t), fmi2OK, "{:?}", me.records());
            for state in ["x", "x_dot", "theta", "theta_dot"] {
                let (status, partials) = cs.partials(&derivatives, state);
                assert_eq!(status, fmi2OK, "{state}: {:?}", cs.records());
                assert_eq!(
                    me.partials(&derivatives, state),
                    (fmi2OK, partials.clone()),
                    "{model:?}: by {state}"
                );
                // (The plant's accelerations do not depend on x; everything else is coupled.)
                let uncoupled = model == Model::InvertedPendulum && state == "x";
                assert_eq!(
                    partials.iter().all(|p| *p == 0.0),
                    uncoupled,
                    "{model:?}: by {state}"
                );
            }
        }
    }
    eprintln!("state derivatives by the inputs in Co-Simulation: largest relative disagreement {worst:.1e}");
}

/// `fmi2SetTime` of a Model Exchange instance.
fn me_set_time(fmu: &Fmu, t: f64) -> fmi2Status {
    type SetTime = unsafe extern "C" fn(fmi2Component, f64) -> fmi2Status;
    static LIBRARY: std::sync::OnceLock<libloading::Library> = std::sync::OnceLock::new();
    // SAFETY: our own library; kept loaded for the process (static).
    let library = LIBRARY.get_or_init(|| {
        unsafe { libloading::Library::new(library_path()) }.expect("load the library")
    });
    // SAFETY: fmi2SetTime has this C signature (fmi2FunctionTypes.h); `fmu.c` is a live
    // Model Exchange instance.
    unsafe {
        let set_time = *library
            .get::<SetTime>(b"fmi2SetTime\0")
            .expect("fmi2SetTime");
        set_time(fmu.c, t)
    }
}
