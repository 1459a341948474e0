"""The README's fmpy examples are run, so that they can never rot, and what they print is checked
against an independent computation.

Convention: README.md contains a line `<!-- readme-example -->` (the simulation) and a line
`<!-- readme-example: gain-sensitivity -->` (dK/dr), each followed (blank lines allowed) by one
fenced ```python block. A block is run with this interpreter (the test venv's python), in a
subprocess whose working directory is the repository root.
"""

import os
import re
import subprocess
import sys

import pytest

from fmu_helpers import REPO_ROOT

MARKER = "<!-- readme-example -->"
SENSITIVITY_MARKER = "<!-- readme-example: gain-sensitivity -->"


def extract_example(text, marker=MARKER):
    lines = text.splitlines()
    marks = [i for i, line in enumerate(lines) if line.strip() == marker]
    if not marks:
        pytest.fail(f"README.md has no line {marker!r} marking the Python example", pytrace=False)
    if len(marks) > 1:
        pytest.fail(f"README.md has {len(marks)} lines {marker!r}; expected exactly one", pytrace=False)
    i = marks[0] + 1
    while i < len(lines) and not lines[i].strip():
        i += 1
    if i >= len(lines) or not re.fullmatch(r"```\s*python\s*", lines[i].strip()):
        pytest.fail(f"the line after {marker!r} must open a ```python block", pytrace=False)
    body = []
    for line in lines[i + 1:]:
        if line.strip().startswith("```"):
            return "\n".join(body) + "\n"
        body.append(line)
    pytest.fail("the README's ```python block after the marker is never closed", pytrace=False)


def run_example(tmp_path, marker=MARKER):
    """The README's example after `marker` run in a subprocess: (its code, the CompletedProcess)."""
    readme = REPO_ROOT / "README.md"
    if not readme.is_file():
        pytest.fail(f"{readme} is missing (it must hold the fmpy example after {marker!r})", pytrace=False)
    code = extract_example(readme.read_text(encoding="utf-8"), marker)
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


# What the sensitivity example prints: dK/dr from the FMU, then by python-control differences.
SENSITIVITY_PRINTED = re.compile(r"dK/dr, fmi2GetDirectionalDerivative: (.+)\ndK/dr, python-control differences: +(.+)")


def test_readme_gain_sensitivity_example_prints_the_independent_answer(tmp_path):
    """The dK/dr the example reads from the FMU is the derivative of python-control's gain
    (pendulum_ref.py, cross-checked with scipy's CARE) by Richardson-extrapolated central
    differences (O(e^4), e = 1e-3: 1e-12 truncation, 1e-13 rounding), to the printed digits; the
    example's own plain differences (e = 1e-5) are within their truncation error, 1e-8."""
    from pendulum_ref import lqr_gain, plant_params

    code, proc = run_example(tmp_path, SENSITIVITY_MARKER)
    assert proc.returncode == 0, f"--- code ---\n{code}--- stdout ---\n{proc.stdout}--- stderr ---\n{proc.stderr}"
    found = SENSITIVITY_PRINTED.search(proc.stdout)
    assert found, f"the example printed no dK/dr lines: {proc.stdout!r}"
    p = plant_params()

    def central(e):
        return (lqr_gain(p, r=1.0 + e) - lqr_gain(p, r=1.0 - e)) / (2 * e)

    reference = (4 * central(5e-4) - central(1e-3)) / 3
    ours, differences = (found.group(i).split() for i in (1, 2))
    assert len(ours) == len(differences) == 4, found.group(0)
    for name, printed, difference, value in zip(("K_x", "K_x_dot", "K_theta", "K_theta_dot"), ours, differences, reference):
        assert abs(float(printed) - value) <= half_unit_in_last_place(printed) + 1e-10, (name, printed, value)
        assert abs(float(difference) - value) <= 1e-8, (name, difference, value)
