//! `documentation/index.html` of each FMU: the model's own page (`modelDescription/<Model>.html`:
//! what it computes, its equations, which interface to pick), framed by what every FMU's page has
//! (its identity, default experiment and the variable table generated from the model description).

use crate::fmi2::ModelInfo;

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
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
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{id}</title></head><body>\n<h1>{id}</h1>\n<p>{desc}</p>\n<p>FMI 2.0, Co-Simulation and Model Exchange from one binary, GUID <code>{guid}</code>. Default experiment: {t0} s to {t1} s, step {dt} s.</p>\n{page}\n<h2>Variables</h2>\n<table border=\"1\" cellspacing=\"0\" cellpadding=\"3\">\n<tr><th>name</th><th>value reference</th><th>causality</th><th>variability</th><th>start</th><th>unit</th><th>description</th></tr>\n{rows}</table>\n</body></html>\n",
        id = info.model_identifier,
        desc = escape(description),
        guid = info.guid,
        t0 = info.default_start_time,
        t1 = info.default_stop_time,
        dt = info.default_step_size,
        page = info.documentation_html,
    )
}
