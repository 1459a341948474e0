//! What the README says about the `roa` and `sampled` maps, written by the sweep that computes
//! it (`sweep --preset NAME --readme README.md`) into the block `<!-- sweep:NAME -->`, as
//! `figures` writes its blocks ([`crate::figures::readme`]); a test reruns the sweeps on a copy
//! of the README and compares it with the committed one.

use super::{Outcome, Run, Spec};
use crate::figures::readme::{rewrite_blocks, wrap};
use crate::figures::svg::label;

/// The presets the README states results of.
pub const PRESETS: &[&str] = &["roa", "sampled"];

/// The runs of one value of the vertical axis, ordered by the horizontal one, as
/// (horizontal value, outcome).
fn row(runs: &[Run], y: f64) -> Vec<(f64, Outcome)> {
    let mut row: Vec<(f64, Outcome)> = runs
        .iter()
        .filter(|r| r.point[1] == y)
        .map(|r| (r.point[0], r.outcome))
        .collect();
    row.sort_by(|a, b| a.0.total_cmp(&b.0));
    row
}

/// The distinct values of axis `k`, ascending.
fn values(runs: &[Run], k: usize) -> Vec<f64> {
    let mut v: Vec<f64> = runs.iter().map(|r| r.point[k]).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The value of `values` nearest `target`.
fn nearest(values: &[f64], target: f64) -> Option<f64> {
    values
        .iter()
        .copied()
        .min_by(|a, b| (a - target).abs().total_cmp(&(b - target).abs()))
}

/// The range of the balanced runs of `row` that are contiguous with its point nearest `from`.
fn balanced_around(row: &[(f64, Outcome)], from: f64) -> Option<(f64, f64)> {
    let xs: Vec<f64> = row.iter().map(|p| p.0).collect();
    let k = xs.iter().position(|&x| Some(x) == nearest(&xs, from))?;
    let good = |j: usize| row[j].1 == Outcome::Balanced;
    if !good(k) {
        return None;
    }
    let lo = (0..=k).rev().take_while(|&j| good(j)).last()?;
    let hi = (k..row.len()).take_while(|&j| good(j)).last()?;
    Some((row[lo].0, row[hi].0))
}

fn count(runs: &[Run], outcome: Outcome) -> usize {
    runs.iter().filter(|r| r.outcome == outcome).count()
}

/// The `roa` map: the counts, the region from rest, its farthest start and figure 8's outcome.
fn roa(spec: &Spec, runs: &[Run]) -> Option<String> {
    let (xs, ys) = (values(runs, 0), values(runs, 1));
    let rest = nearest(&ys, 0.0)?;
    let (lo, hi) = balanced_around(&row(runs, rest), 0.0)?;
    let far = runs
        .iter()
        .filter(|r| r.outcome == Outcome::Balanced)
        .fold(None::<&Run>, |best, r| match best {
            Some(b) if b.point[0] >= r.point[0] => Some(b),
            _ => Some(r),
        })?;
    let (theta, theta_dot) = (far.point[0], far.point[1]);
    let motion = if theta * theta_dot < 0.0 {
        "falling back toward upright"
    } else {
        "falling away from upright"
    };
    let mut text = format!(
        "Of its {} × {} starts, {} are balanced, {} fell and {} diverged. From rest \
         (theta_dot0 = {}) the region spans theta0 from {} to {} rad; its farthest start on \
         the map, theta0 = {} rad, has theta_dot0 = {} rad/s, {motion}.",
        xs.len(),
        ys.len(),
        count(runs, Outcome::Balanced),
        count(runs, Outcome::Fell),
        count(runs, Outcome::Diverged),
        label(rest),
        label(lo),
        label(hi),
        label(theta),
        label(theta_dot)
    );
    if let Some((mx, my, name)) = &spec.mark {
        let at = |r: &&Run| (r.point[0] - mx).hypot(r.point[1] - my);
        let marked = runs.iter().min_by(|a, b| at(a).total_cmp(&at(b)))?;
        text += &format!(
            " The run from {name}'s start (theta0 = {} rad, theta_dot0 = {} rad/s, ringed) {}.",
            label(marked.point[0]),
            label(marked.point[1]),
            marked.outcome.name()
        );
    }
    Some(text)
}

/// The `sampled` map: the largest communication step up to which the region from rest is that of
/// the finest step, and what is left of it at the coarsest.
fn sampled(runs: &[Run]) -> Option<String> {
    let (thetas, steps) = (values(runs, 0), values(runs, 1));
    let boundary = |h: f64| balanced_around(&row(runs, h), thetas[0]).map(|r| r.1);
    let finest = boundary(steps[0]);
    let same = steps.iter().take_while(|&&h| boundary(h) == finest).count();
    let (first, last) = (steps[0], *steps.last()?);
    let kept = row(runs, last)
        .iter()
        .filter(|p| p.1 == Outcome::Balanced)
        .count();
    let start = format!(
        "Of its {} × {} runs, from H = {} s up to H = {:.2} s the region is that of the finest \
         step: theta0 from {} to {} rad (from rest; the continuous closed loop's boundary within \
         a grid cell, which the tests check)",
        thetas.len(),
        steps.len(),
        label(first),
        steps[same - 1],
        label(thetas[0]),
        finest.map_or("none".into(), label)
    );
    Some(match steps.get(same) {
        Some(next) => format!(
            "{start}; from H = {next:.2} s the held force comes too late and the region \
             collapses: at H = {} s, {kept} of the {} starts {}.",
            label(last),
            thetas.len(),
            if kept == 1 {
                "stays balanced"
            } else {
                "stay balanced"
            }
        ),
        None => format!("{start}, over the whole range of H."),
    })
}

/// The README block of `preset` from its runs (`None` for a preset the README does not state
/// results of, or runs from which they cannot be told).
pub fn block(preset: &str, spec: &Spec, runs: &[Run]) -> Option<String> {
    if runs.iter().any(|r| r.point.len() != 2) {
        return None;
    }
    let text = match preset {
        "roa" => roa(spec, runs)?,
        "sampled" => sampled(runs)?,
        _ => return None,
    };
    Some(wrap(&text, 100))
}

/// Rewrites the block `<!-- sweep:PRESET -->` of the README at `path` with these runs' results.
pub fn write(
    path: &std::path::Path,
    preset: &str,
    spec: &Spec,
    runs: &[Run],
) -> Result<(), String> {
    let text = block(preset, spec, runs)
        .ok_or_else(|| format!("--readme: the README states no results of the sweep {preset}"))?;
    let readme = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let new = rewrite_blocks(&readme, "sweep", &[(preset.to_string(), text)])
        .map_err(|e| format!("{}: {e}", path.display()))?;
    std::fs::write(path, new).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_region_is_the_balanced_run_around_the_start() {
        use Outcome::{Balanced as B, Diverged as D};
        let row = [(-2.0, D), (-1.0, B), (0.0, B), (1.0, B), (2.0, D), (3.0, B)];
        assert_eq!(balanced_around(&row, 0.0), Some((-1.0, 1.0)));
        assert_eq!(balanced_around(&row, 2.2), None);
        assert_eq!(balanced_around(&row, 2.9), Some((3.0, 3.0)));
    }
}
