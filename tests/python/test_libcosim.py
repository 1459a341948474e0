"""libcosim (libcosimpy from PyPI: the Open Simulation Platform's C++ co-simulation engine, an
importer nobody here wrote) co-simulates InvertedPendulum + LqrController on the paper's example 4
and balances it, and runs the SSP that `export` writes.

libcosim aborts the whole process on some FMU errors, so every run happens in a subprocess
(tests/python/libcosim_run.py), which prints its result as JSON.

libcosim's fixed-step algorithm steps all FMUs over [t, t + H] and then exchanges the outputs
(Jacobi): the plant gets the controller's force one communication step late. The test checks that
libcosim's numbers, from the FMUs and from the SSP, are exactly those of a Jacobi loop written
here with fmpy's FMU2Slave."""

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import FMU_DIR
from fmu_helpers import REPO_ROOT, Instance, simulate
from published import published, sci
from pendulum_ref import plant_params, rhs
from scipy.integrate import solve_ivp

HELPER = REPO_ROOT / "tests" / "python" / "libcosim_run.py"
EXAMPLE4 = {"x": -2.0, "x_dot": 2.0, "theta": 1.0, "theta_dot": 0.0}
# docs/model.md, example 4 (Q = I, R = 1): K = [-1, -1.933262, -20.68751, -3.949231], F = -K w.
K4 = np.array([-1.0, -1.933262, -20.68751, -3.949231])
H = 0.01


def libcosim(*args, expect_ok=True):
    run = subprocess.run([sys.executable, str(HELPER), *map(str, args)], capture_output=True,
                         text=True, timeout=300, cwd=REPO_ROOT)
    lines = run.stdout.strip().splitlines()
    assert lines, f"libcosim printed nothing (exit {run.returncode}): {run.stderr[-2000:]}"
    result = json.loads(lines[-1])
    if expect_ok:
        assert run.returncode == 0, run.stderr[-2000:]
        assert "error" not in result
    result = {k: np.array(v) if isinstance(v, list) else v for k, v in result.items()}
    result["log"] = "\n".join(lines[:-1])  # libcosim's own log lines (warnings and errors)
    return run.returncode, result


@pytest.fixture(scope="module")
def fmus_run():
    return libcosim("fmus", FMU_DIR, H, 10.0)[1]


def test_libcosim_balances_example_4(fmus_run):
    r = fmus_run
    assert len(r["time"]) == 1000 and r["time"][-1] == pytest.approx(10.0)
    # The first force is the LQR law at the initial state.
    assert r["F"][0] == pytest.approx(-K4 @ np.array(list(EXAMPLE4.values())), rel=1e-6)
    # Balanced and back at x = 0 (the paper's figure 7).
    assert abs(r["x"][-1]) < 1e-2 and abs(r["theta"][-1]) < 1e-2
    late = r["time"] >= 6.0
    assert np.max(np.abs(r["theta"][late])) < 0.02
    assert np.max(np.abs(r["x"][late])) < 0.05
    published("libcosim_example_4",
              f"x = {sci(r['x'][-1])} m, theta = {sci(r['theta'][-1])} rad at t = {r['time'][-1]:g} s")


@pytest.fixture(scope="module")
def jacobi_loop(plant_fmu, controller_fmu):
    """The same system stepped here by fmpy's FMU2Slave in libcosim's order: both FMUs step over
    [t, t + H] with the inputs of t, then the outputs are exchanged. {name: values after each step}"""
    with Instance(plant_fmu, "plant") as plant, Instance(controller_fmu, "controller") as ctrl:
        plant.initialize(0.0, None, **EXAMPLE4)
        ctrl.slave.setupExperiment(startTime=0.0)
        ctrl.set(q_x=1.0, q_x_dot=1.0, q_theta=1.0, q_theta_dot=1.0, r=1.0)
        ctrl.slave.enterInitializationMode()
        ctrl.set(**EXAMPLE4)
        ctrl.slave.exitInitializationMode()
        force = ctrl.get1("F")
        out = {"x": [], "theta": [], "F": []}
        for i in range(1000):
            t = i * H
            ctrl.set(**dict(zip(EXAMPLE4, plant.get(*EXAMPLE4))))
            plant.set(F=force)
            ctrl.step(t, H)
            plant.step(t, H)
            force = ctrl.get1("F")
            x, theta = plant.get("x", "theta")
            out["x"].append(x)
            out["theta"].append(theta)
            out["F"].append(force)
    return {k: np.array(v) for k, v in out.items()}


def assert_is_the_jacobi_loop(run, loop):
    np.testing.assert_allclose(run["x"], loop["x"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(run["theta"], loop["theta"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(run["F"], loop["F"], rtol=0, atol=1e-8)


def test_libcosim_is_a_jacobi_loop(fmus_run, jacobi_loop):
    assert_is_the_jacobi_loop(fmus_run, jacobi_loop)


def jacobi_loop_reference(n):
    """The Jacobi loop's continuous-time meaning, by scipy (DOP853) on docs/model.md's equations: over
    [t_i, t_i + H] the plant feels F = -K4 w(t_(i-1)) (w(t_0) for the first step), held.
    [x, theta] after each step."""
    p = plant_params()
    w, previous, out = np.array(list(EXAMPLE4.values())), None, []
    for _ in range(n):
        force = -float(K4 @ (w if previous is None else previous))
        step = solve_ivp(lambda _t, y: rhs(y, force, p), (0.0, H), w, method="DOP853", rtol=1e-12, atol=1e-12)
        previous, w = w, step.y[:, -1]
        out.append((w[0], w[2]))
    return np.array(out)


def test_libcosim_follows_the_closed_loop_fmu(fmus_run, closed_loop_fmu):
    """libcosim's run is the Jacobi loop of the equations (scipy, the force held one step late),
    up to RK2's error; against the closed loop (control at every RK2 stage) the one-step delay
    costs O(H), a few hundredths of a radian at H = 0.01 s."""
    reference = jacobi_loop_reference(len(fmus_run["time"]))
    err_x = np.max(np.abs(fmus_run["x"] - reference[:, 0]))
    err_theta = np.max(np.abs(fmus_run["theta"] - reference[:, 1]))
    # RK2 at h = 1e-3 against DOP853, measured 5.4e-5 (x) and 1.7e-5 (theta): 3x that.
    assert err_x < 1.6e-4 and err_theta < 5e-5, (err_x, err_theta)
    ref = simulate(closed_loop_fmu, start_values=EXAMPLE4, output=["x", "theta"], stop_time=10.0,
                   output_interval=H)
    assert np.allclose(ref["time"][1:], fmus_run["time"])
    # ... and the delay is a real difference (not the closed loop's algorithm): measured 0.088.
    err_theta = np.max(np.abs(fmus_run["theta"] - ref["theta"][1:]))
    assert err_theta > 0.03
    published("libcosim_delay", f"{err_theta:.3f}")


def test_libcosim_runs_the_exported_ssp_from_example_4(fmus_run, jacobi_loop):
    """target/fmu/InvertedPendulumLqr.ssp (SSP 1.0: both FMUs, the connections, the paper's
    parameters, the plant at example 4). libcosim applies SSP parameter bindings only to variables
    of causality parameter or input (libcosim's ssp_loader.cpp, with a warning for the others), so
    the SSP binds the plant's initial state through its start parameters x_start, ...,
    theta_dot_start (setting theta_start sets theta). libcosim applies every binding, starts at
    example 4, and its run of the SSP is its run of the two FMUs set up by hand, and so the fmpy
    Jacobi loop."""
    ssp = FMU_DIR / "InvertedPendulumLqr.ssp"
    assert ssp.is_file()
    _, r = libcosim("ssp", ssp, H, 10.0)
    # libcosimpy 0.0.6 bundles an FMI Library that wrongly wants a start value for the independent
    # variable `time` (FMI 2.0, 2.2.7 forbids one; modelon-community/fmi-library#21, fixed there
    # by #129): it logs this line per model description it reads and goes on. Any other line
    # naming a causality is a skipped binding.
    fmil_bug = "[FMI Library: FMI2XML] Start attribute is required for this causality, variability and initial combination"
    log = [line for line in r["log"].splitlines() if not line.endswith(fmil_bug)]
    assert not [line for line in log if "causality" in line], f"libcosim skipped a binding:\n{r['log']}"
    assert len(r["time"]) == 1000
    # The first force is the LQR law at example 4 (22.6 N), not at the plant's default state.
    assert r["F"][0] == pytest.approx(-K4 @ np.array(list(EXAMPLE4.values())), rel=1e-6)
    for name in ("x", "theta", "F"):
        np.testing.assert_allclose(r[name], fmus_run[name], rtol=0, atol=1e-12, err_msg=name)
    assert_is_the_jacobi_loop(r, jacobi_loop)
    assert abs(r["x"][-1]) < 1e-2 and abs(r["theta"][-1]) < 1e-2


def test_libcosim_reports_the_failing_step_of_figure_8():
    """theta(0) = 1.5: the linear controller fails and the plant's state stops being finite; our
    FMU answers fmi2Discard, libcosim's step fails with a message naming the plant, and the run
    stops in the helper process (not in this one)."""
    code, r = libcosim("fmus", FMU_DIR, H, 10.0, 1.5, expect_ok=False)
    assert code == 1
    assert "plant" in r["error"] and "failed" in r["error"]
    assert 1.0 < r["time"][-1] < 10.0
    assert np.all(np.isfinite(r["x"])) and np.max(np.abs(r["x"])) > 100
