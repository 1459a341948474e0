//! What the README says about each figure's run, written by the run that computes it.
//!
//! The README holds marked blocks, a line `<!-- figures:NAME -->`, the text, a line
//! `<!-- /figures:NAME -->`; `figures` computes each text from its runs ([`blocks`]) and
//! [`rewrite`]s the blocks, and a test runs `figures` on a copy of the README and compares it
//! with the committed one, so no number there can go stale.

use super::{FigureRun, PaperFigure};

/// `(name, text)`: the README's sentences with the numbers of the runs (one per paper figure)
/// and the co-simulation error table.
pub fn blocks(runs: &[(PaperFigure, FigureRun)], cosim_table: &str) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = runs
        .iter()
        .filter_map(|(figure, run)| Some((figure.name.to_string(), observed(figure, run)?)))
        .collect();
    out.push(("cosim_error".into(), cosim_table.trim_end().to_string()));
    out
}

/// The columns of a run as (t, x, theta, F).
struct Series<'a> {
    t: &'a [f64],
    x: Vec<f64>,
    theta: Vec<f64>,
    f: Vec<f64>,
}

/// The first time from which `holds` stays true to the end of the run.
fn settled_from(t: &[f64], values: &[f64], holds: impl Fn(f64) -> bool) -> Option<f64> {
    let last_bad = values.iter().rposition(|&v| !holds(v));
    match last_bad {
        None => t.first().copied(),
        Some(k) => t.get(k + 1).copied(),
    }
}

/// The index of the largest of `values`.
fn argmax(values: &[f64]) -> usize {
    (0..values.len())
        .max_by(|&a, &b| values[a].total_cmp(&values[b]))
        .unwrap_or(0)
}

/// The times of the local maxima of `values` above `level`.
fn peaks(t: &[f64], values: &[f64], level: f64) -> Vec<f64> {
    (1..values.len().saturating_sub(1))
        .filter(|&k| values[k] > level && values[k] >= values[k - 1] && values[k] > values[k + 1])
        .map(|k| t[k])
        .collect()
}

/// A time as the FMU gives it: its shortest form when that has at most 3 decimals.
pub(crate) fn time(t: f64) -> String {
    let plain = format!("{t}");
    if plain.split('.').nth(1).is_none_or(|d| d.len() <= 3) {
        plain
    } else {
        format!("{t:.3}")
    }
}

/// Where a run that ended early stopped: "2.609 s" or, for a figure drawn from a finer step,
/// "2.609 s at the default step 0.01 s (2.654 s at 0.001 s)".
pub(crate) fn stop_times(run: &FigureRun) -> String {
    let last = run.table.times.last().copied().unwrap_or(0.0);
    let step = run.table.times.get(1).copied().unwrap_or(0.0);
    match run.end_at_default_step {
        Some(coarse) => format!(
            "{} s at the default step {} s ({} s at {} s)",
            time(coarse),
            super::STEP,
            time(last),
            time(step)
        ),
        None => format!("{} s", time(last)),
    }
}

/// The "We see ..." sentence of one figure, from its run.
fn observed(figure: &PaperFigure, run: &FigureRun) -> Option<String> {
    let table = &run.table;
    let s = Series {
        t: &table.times,
        x: table.column("x")?,
        theta: table.column("theta")?,
        f: table.column("F")?,
    };
    let (t, last) = (s.t, s.t.len().checked_sub(1)?);
    let pi = std::f64::consts::PI;
    let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let text = match figure.name {
        "figure4" => {
            let top = s.theta[argmax(&s.theta)];
            let times = peaks(t, &s.theta, pi);
            let period = times.windows(2).map(|w| w[1] - w[0]).sum::<f64>()
                / (times.len().max(2) - 1) as f64;
            format!(
                "We see the pendulum fall, swing through the bottom up to theta = {top:.2} = 2π − {:.2} \
                 (upright again, on the other side) and back, periodically, every {period:.1} s \
                 ({} swings in 10 s), while the cart oscillates within ±{:.2} m.",
                2.0 * pi - top,
                times.len(),
                max_abs(&s.x)
            )
        }
        "figure5" => format!(
            "We see, with c = 0.1, one overshoot to {:.2} rad and the pendulum hanging at theta = π \
             (|theta − π| < 0.01 rad from t = {:.2} s); the cart stops at x = {:.4} m.",
            s.theta[argmax(&s.theta)],
            settled_from(t, &s.theta, |v| (v - pi).abs() < 0.01)?,
            s.x[last]
        ),
        "figure6" => format!(
            "We see the pendulum balanced (|theta| < 0.01 rad from t = {:.2} s, F from {:.1} N at \
             t = 0) and the unweighted cart drift to x = {:.2} m and stop.",
            settled_from(t, &s.theta, |v| v.abs() < 0.01)?,
            s.f[0],
            s.x[last]
        ),
        "figure7" => {
            let k = argmax(&s.x);
            let dip = s.theta.iter().copied().fold(f64::INFINITY, f64::min);
            format!(
                "We see F start at {:.1} N, the cart overshoot to x = {:.2} m at t = {:.2} s and \
                 theta dip to {dip:.2} rad, then both settle (|theta| < 0.01 rad from t = {:.2} s, \
                 |x| < 0.01 m from t = {:.2} s).",
                s.f[0],
                s.x[k],
                t[k],
                settled_from(t, &s.theta, |v| v.abs() < 0.01)?,
                settled_from(t, &s.x, |v| v.abs() < 0.01)?
            )
        }
        "figure8" => {
            let away = (0..=last).find(|&k| s.x[k].abs() > super::CUT_X)?;
            format!(
                "We see it fail for real on the correct nonlinear plant: the pendulum spins, the \
                 cart runs away (|x| > {} m from t = {:.2} s, where the plot stops), and the state \
                 overflows: the FMU ends the run with `fmi2Discard` at t = {}; the spinning \
                 state amplifies the different rounding of the two time grids.",
                super::CUT_X,
                t[away],
                stop_times(run)
            )
        }
        _ => return None,
    };
    Some(wrap(&text, 100))
}

/// `text` broken into lines of at most `width` characters (at spaces), never before a word that
/// Markdown would read as the start of a block at the start of a line (`>`, `-`, `+`, `#`, `|`).
pub(crate) fn wrap(text: &str, width: usize) -> String {
    let mut out = String::new();
    let mut line = 0;
    for word in text.split_whitespace() {
        let n = word.chars().count();
        let may_start_a_line = !word.starts_with(['>', '-', '+', '#', '|', '*']);
        if line > 0 && line + 1 + n > width && may_start_a_line {
            out.push('\n');
            line = 0;
        } else if line > 0 {
            out.push(' ');
            line += 1;
        }
        out.push_str(word);
        line += n;
    }
    out
}

/// `text` with the content of each marked block replaced; every block must be there.
pub fn rewrite(text: &str, blocks: &[(String, String)]) -> Result<String, String> {
    rewrite_blocks(text, "figures", blocks)
}

/// `text` with the content of each block `<!-- KIND:NAME -->` replaced (`kind`: the command that
/// writes it, `figures` or `sweep`); every block must be there.
pub(crate) fn rewrite_blocks(
    text: &str,
    kind: &str,
    blocks: &[(String, String)],
) -> Result<String, String> {
    let mut out = text.to_string();
    for (name, content) in blocks {
        let open = format!("<!-- {kind}:{name} -->\n");
        let close = format!("<!-- /{kind}:{name} -->");
        let start = out
            .find(&open)
            .ok_or_else(|| format!("no line `{}`", open.trim_end()))?
            + open.len();
        let end = start
            + out[start..]
                .find(&close)
                .ok_or_else(|| format!("`{}` is not closed by `{close}`", open.trim_end()))?;
        out.replace_range(start..end, &format!("{content}\n"));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rewrites_only_the_marked_blocks() {
        let text = "a\n<!-- figures:one -->\nold\ntext\n<!-- /figures:one -->\nb\n";
        let new = rewrite(text, &[("one".into(), "new".into())]).expect("rewritten");
        assert_eq!(
            new,
            "a\n<!-- figures:one -->\nnew\n<!-- /figures:one -->\nb\n"
        );
        assert!(rewrite(text, &[("two".into(), "x".into())]).is_err());
        assert!(rewrite("<!-- figures:one -->\nx", &[("one".into(), "y".into())]).is_err());
    }

    #[test]
    fn settled_from_is_the_first_time_of_the_last_run_of_good_values() {
        let t = [0.0, 1.0, 2.0, 3.0];
        assert_eq!(
            settled_from(&t, &[5.0, 0.0, 5.0, 0.0], |v| v < 1.0),
            Some(3.0)
        );
        assert_eq!(settled_from(&t, &[0.0; 4], |v| v < 1.0), Some(0.0));
        assert_eq!(settled_from(&t, &[0.0, 0.0, 0.0, 5.0], |v| v < 1.0), None);
    }
}
