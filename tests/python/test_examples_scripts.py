"""Every script in examples/ runs as a user would run it (from the repository root, in a fresh
Python process) and prints what it promises; the numbers are checked against docs/model.md or against
properties that hold independently of the FMUs (LQR theory, statics)."""

import math
import re
import subprocess
import sys

import pytest

from fmu_helpers import REPO_ROOT

EXAMPLES = REPO_ROOT / "examples"
SCRIPTS = ["simulate_start_values.py", "step_disturbance.py", "cosim_plant_controller.py",
           "lqr_weight_sweep.py"]
# Scripts tested elsewhere: the Dask sweep by test_sweep.py (LocalCluster and scheduler address),
# the sampled swing-up by test_swing_up.py (its sweep against the README's block).
TESTED_ELSEWHERE = ["sweep_dask.py", "swing_up_sampled.py"]
NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def run_example(name):
    script = EXAMPLES / name
    assert script.is_file(), f"{script} is missing"
    run = subprocess.run([sys.executable, str(script)], cwd=REPO_ROOT, capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, f"{name} failed:\n{run.stdout}\n{run.stderr}"
    return run.stdout


def value(text, label):
    """The number after `label` (e.g. 'theta=') in the printed text."""
    match = re.search(re.escape(label) + r"\s*(" + NUMBER + ")", text)
    assert match, f"{label!r} not found in:\n{text}"
    return float(match.group(1))


def final_line(text):
    lines = [l for l in text.splitlines() if l.startswith("final:")]
    assert len(lines) == 1, text
    return lines[0]


def test_every_example_script_is_tested():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(SCRIPTS + TESTED_ELSEWHERE)


def test_simulate_start_values_balances_example_3():
    out = run_example("simulate_start_values.py")
    # docs/model.md, example 3 (Q = diag(0, 1, 1, 1), R = 1): K_theta = -17.86601.
    assert value(out, "K_theta =") == pytest.approx(-17.86601, abs=2e-5)
    final = final_line(out)
    assert value(final, "t=") == pytest.approx(10.0)
    assert abs(value(final, "theta=")) < 1e-3
    assert abs(value(final, "x_dot=")) < 1e-3  # the cart drifts to a stop ...
    assert abs(value(final, " x=")) > 0.1      # ... away from the origin (x is not weighted)


def test_step_disturbance_is_rejected_by_a_counter_force():
    out = run_example("step_disturbance.py")
    assert value(out, "before the step: max |theta| =") == 0.0  # upright and unforced: at rest
    assert value(out, "after the step:  max |theta| =") > 1e-3  # the push tilts it
    final = final_line(out)
    # Statics of the balanced cart under a constant push d = 1 N: the controller pushes back, F = -d.
    assert value(final, "F=") == pytest.approx(-1.0, abs=1e-3)
    assert abs(value(final, "theta=")) < 1e-4


def test_cosim_plant_controller_agrees_with_the_closed_loop_fmu():
    out = run_example("cosim_plant_controller.py")
    # Zero-order hold at H = 0.01 s against continuous feedback: close, not equal.
    difference = value(out, "max state difference")
    assert 0.0 < difference < 1e-3
    final = final_line(out)
    for s in ("x=", "x_dot=", "theta=", "theta_dot="):
        assert abs(value(final, " " + s if s == "x=" else s)) < 1e-2, final


def test_lqr_weight_sweep_reports_one_row_per_weight_pair():
    out = run_example("lqr_weight_sweep.py")
    rows = [l.split() for l in out.splitlines() if re.match(r"^\s*" + NUMBER + r"\s+" + NUMBER + r"\s", l)]
    assert len(rows) == 6, out
    settle = {}
    for row in rows:
        q_x, r, k_x = float(row[0]), float(row[1]), float(row[2])
        # The (1,1) entry of the algebraic Riccati equation: A's first column is zero, so
        # 2 (P A)_11 = 0 and q_x = (P B)_1^2 / r, i.e. |K_x| = sqrt(q_x / r) (docs/model.md's sign: -).
        assert k_x == pytest.approx(-math.sqrt(q_x / r), abs=1e-4), row
        line = " ".join(row)
        if "settles" in line:
            settle[(q_x, r)] = float(re.search(r"at (" + NUMBER + ") s", line).group(1))
        else:
            assert "diverges at" in line, line
    # Example 4's weights settle; with q_x = 1, a dearer force (larger r) settles later.
    assert (1.0, 1.0) in settle
    assert settle[(1.0, 0.1)] < settle[(1.0, 1.0)] < settle[(1.0, 10.0)]
