"""The README's fmpy example is run, so that it can never rot.

Convention: README.md contains a line `<!-- readme-example -->` followed (blank lines allowed) by
one fenced ```python block. That block is run with this interpreter (the test venv's python), in a
subprocess whose working directory is the repository root.
"""

import os
import re
import subprocess
import sys

import pytest

from fmu_helpers import REPO_ROOT

MARKER = "<!-- readme-example -->"


def extract_example(text):
    lines = text.splitlines()
    marks = [i for i, line in enumerate(lines) if line.strip() == MARKER]
    if not marks:
        pytest.fail(f"README.md has no line {MARKER!r} marking the Python example", pytrace=False)
    if len(marks) > 1:
        pytest.fail(f"README.md has {len(marks)} lines {MARKER!r}; expected exactly one", pytrace=False)
    i = marks[0] + 1
    while i < len(lines) and not lines[i].strip():
        i += 1
    if i >= len(lines) or not re.fullmatch(r"```\s*python\s*", lines[i].strip()):
        pytest.fail(f"the line after {MARKER!r} must open a ```python block", pytrace=False)
    body = []
    for line in lines[i + 1:]:
        if line.strip().startswith("```"):
            return "\n".join(body) + "\n"
        body.append(line)
    pytest.fail("the README's ```python block after the marker is never closed", pytrace=False)


def run_example(tmp_path):
    """The README's example run in a subprocess: (its code, the CompletedProcess)."""
    readme = REPO_ROOT / "README.md"
    if not readme.is_file():
        pytest.fail(f"{readme} is missing (it must hold the fmpy example after {MARKER!r})", pytrace=False)
    code = extract_example(readme.read_text(encoding="utf-8"))
    assert code.strip(), "the README's Python example is empty"
    script = tmp_path / "readme_example.py"
    script.write_text(code, encoding="utf-8")
    env = dict(os.environ)
    env["MPLBACKEND"] = "Agg"  # should the example plot, never open a window
    proc = subprocess.run([sys.executable, str(script)], cwd=str(REPO_ROOT), env=env,
                          stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=300)
    return code, proc


def test_readme_python_example_runs(tmp_path):
    code, proc = run_example(tmp_path)
    assert proc.returncode == 0, (
        f"the README example exited with {proc.returncode}\n--- code ---\n{code}"
        f"--- stdout ---\n{proc.stdout[-4000:]}\n--- stderr ---\n{proc.stderr[-4000:]}"
    )


def test_readme_first_paragraph_names_every_interface_the_fmus_implement(all_fmus):
    """A reader decides from the first paragraph whether the FMUs fit their tool: it must name
    each FMI interface the model descriptions declare (read by fmpy, not by our code)."""
    text = (REPO_ROOT / "README.md").read_text()
    first = re.split(r"\n\s*\n", text.split("\n", 1)[1].strip(), maxsplit=1)[0]
    interfaces = {name for fmu in all_fmus.values()
                  for name, present in (("Co-Simulation", fmu.md.coSimulation),
                                        ("Model Exchange", fmu.md.modelExchange)) if present}
    assert interfaces == {"Co-Simulation", "Model Exchange"}, interfaces
    flat = " ".join(first.split())
    for name in interfaces:
        assert name in flat, f"the README's first paragraph does not say {name}:\n{first}"


# What the README's example prints: the final time, x, theta and K_theta.
PRINTED = re.compile(r"t = (\S+) s: x = (\S+) m, theta = (\S+) rad, K_theta = (\S+)")


def half_unit_in_last_place(printed):
    """Half a unit in the last printed digit of a number like `-1.18e-04` or `-20.6875`."""
    mantissa, _, exponent = printed.partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (int(exponent or 0) - decimals)


def test_readme_python_example_prints_the_independent_answer(tmp_path):
    """The numbers the example prints are example 4's at t = 10 by scipy (DOP853 on docs/model.md's
    equations, python-control's gain), to the printed digits plus 3x RK2's error there (measured
    2e-9 in x, 1e-12 in theta)."""
    from pendulum_ref import closed_loop_reference, lqr_gain, plant_params

    _, proc = run_example(tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    found = PRINTED.search(proc.stdout)
    assert found, f"the example printed no final line: {proc.stdout!r}"
    p = plant_params()
    K = lqr_gain(p)
    w = closed_loop_reference([-2.0, 2.0, 1.0, 0.0], p, K=K).sol(10.0)
    expected = {"t": (10.0, 0.0), "x": (w[0], 6e-9), "theta": (w[2], 3e-12), "K_theta": (K[2], 0.0)}
    for (name, (value, rk2_error)), printed in zip(expected.items(), found.groups()):
        error = abs(float(printed) - value)
        assert error <= half_unit_in_last_place(printed) + rk2_error, (name, printed, value)
