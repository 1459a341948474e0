//! `documentation/index.html` of each FMU: the model's own page (`modelDescription/<Model>.html`:
//! what it computes, its equations, which interface to pick), framed by what every FMU's page has
//! (its identity, default experiment and the variable table generated from the model description).

use crate::fmi2::ModelInfo;

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Enough style to read comfortably in any browser, with nothing to fetch.
const STYLE: &str = "<style>\nbody { font-family: sans-serif; max-width: 60em; margin: 1em auto; padding: 0 1em; line-height: 1.4; }\ncode, pre { font-family: monospace; }\npre { background: #f4f4f4; padding: 0.5em; overflow-x: auto; }\ntable { border-collapse: collapse; }\nth, td { border: 1px solid #999; padding: 0.2em 0.5em; text-align: left; vertical-align: top; }\nth { background: #eee; }\n</style>\n";

/// Every parameter's rule, from the bounds the model description declares (the rules the FMU
/// enforces: tests/fmi_parameter_rules.rs).
fn parameter_rules(info: &ModelInfo) -> String {
    let rules: Vec<String> = info
        .variables
        .iter()
        .filter_map(|v| v.bounds_rule())
        .map(|rule| format!("<li><code>{}</code></li>\n", escape(&rule)))
        .collect();
    format!(
        "<h2>Parameter rules</h2>\n<p>The FMU refuses, in <code>fmi2ExitInitializationMode</code>, a parameter that breaks its rule, with <code>fmi2Error</code> and a message naming it; every value it is given must be finite.</p>\n<ul>\n{}</ul>\n<p>The model description declares these bounds as <code>min</code> and <code>max</code>. FMI's bounds are inclusive, so <code>min=\"0\"</code> admits 0: where the rule is strict (<code>&gt;</code>), the model description names the parameter in its vendor annotation <code>ExclusiveMin</code>, and the FMU refuses the bound itself too.</p>\n",
        rules.concat()
    )
}

pub fn index_html(info: &ModelInfo, description: &str) -> String {
    let mut rows = String::new();
    for v in info.variables {
        let start = v
            .start
            .map(|s| s.to_string())
            .unwrap_or_else(|| "calculated".into());
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{:?}</td><td>{:?}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            v.name, v.value_reference, v.causality, v.variability, start, escape(v.unit), escape(v.description)
        ));
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{id}</title>\n{style}</head><body>\n<h1>{id}</h1>\n<p>{desc}</p>\n<p>FMI 2.0, Co-Simulation and Model Exchange from one binary, GUID <code>{guid}</code>. Default experiment: {t0} s to {t1} s, step {dt} s{tol}.</p>\n{page}\n{rules}<h2>Variables</h2>\n<table border=\"1\" cellspacing=\"0\" cellpadding=\"3\">\n<tr><th>name</th><th>value reference</th><th>causality</th><th>variability</th><th>start</th><th>unit</th><th>description</th></tr>\n{rows}</table>\n</body></html>\n",
        id = info.model_identifier,
        desc = escape(description),
        guid = info.guid,
        t0 = info.default_start_time,
        t1 = info.default_stop_time,
        dt = info.default_step_size,
        page = info.documentation_html,
        style = STYLE,
        rules = parameter_rules(info),
        tol = info
            .default_tolerance
            .map(|t| format!(", tolerance {} (for Model Exchange)", crate::text::Number(t)))
            .unwrap_or_default(),
    )
}
