"""The LQR gain's exact derivatives (src/physics/sensitivity.rs, printed by the Rust example
`lqr_sensitivity`) against central differences of python-control / scipy gains computed here
from the linearisation of docs/model.md (pendulum_ref.py): nothing on the reference side runs our code.

Infinite horizon: dK by r, the four q's and the seven plant parameters at two operating points.
Finite horizon: dK(t_start) by r and q_theta against differences of scipy's DOP853 Riccati
integration (our table is the derivative of the RK2 scheme, so they agree to its O(h^2) error).
"""

import json
import subprocess

import numpy as np
import pytest

from fmu_helpers import REPO_ROOT, Instance
from pendulum_ref import PAPER, WEIGHTS, FiniteHorizonGain, lqr_gain, plant_params

PLANT_NAMES = tuple(PAPER)

POINTS = {
    "paper Q=I r=1": {},
    "other plant and weights": {"M": 1.3, "m": 0.35, "l": 0.55, "I": 0.012, "g": 9.81, "c": 0.04,
                                "b": 0.2, "q_x": 2.0, "q_x_dot": 0.5, "q_theta": 10.0,
                                "q_theta_dot": 0.1, "r": 0.5},
}


def ours(values, by):
    """K and dK from the Rust example, or the CompletedProcess if it refused."""
    args = [f"{k}={v!r}" for k, v in values.items()]
    for name in by:
        args += ["--by", name]
    run = subprocess.run(["cargo", "run", "--release", "--quiet", "--example", "lqr_sensitivity",
                          "--", *args], cwd=REPO_ROOT, capture_output=True, text=True, timeout=600)
    if run.returncode != 0:
        return run
    out = json.loads(run.stdout)
    return np.array(out["K"]), {k: np.array(v) for k, v in out["dK"].items()}


def reference_gain(values):
    p = plant_params(**values)
    q = tuple(values.get(k, 1.0) for k in WEIGHTS)
    return lqr_gain(p, q, values.get("r", 1.0))


def central_difference(gain, values, name, rel=1e-5):
    """(gain(name + e) - gain(name - e)) / 2e, e = rel * |value| (rel absolute at 0)."""
    default = PAPER.get(name, 1.0)
    value = float(values.get(name, default))
    e = rel * abs(value) if value != 0.0 else rel
    plus, minus = dict(values), dict(values)
    plus[name], minus[name] = value + e, value - e
    return (gain(plus) - gain(minus)) / (2.0 * e)


@pytest.mark.parametrize("point", list(POINTS))
def test_infinite_horizon_dk_matches_python_control_differences(point):
    values = POINTS[point]
    names = ("r",) + WEIGHTS + PLANT_NAMES
    result = ours(values, names)
    assert not isinstance(result, subprocess.CompletedProcess), result.stderr
    k, dk = result
    np.testing.assert_allclose(k, reference_gain(values), rtol=1e-9, atol=1e-12)
    worst = 0.0
    for name in names:
        fd = central_difference(reference_gain, values, name)
        scale = max(np.max(np.abs(fd)), 1e-6)
        error = np.max(np.abs(dk[name] - fd)) / scale
        worst = max(worst, error)
        print(f"{point} dK/d{name}: {error:.1e}")
        # Measured: 1e-10 to 1e-8 typically, worst 1.2e-7 (dK/dq_theta at the paper's point,
        # whose entries are small, ~0.05): the reference CARE's own rounding over the step.
        assert error < 1e-6, f"dK/d{name}: ours {dk[name]}, differences {fd} ({error:.1e})"
    print(f"{point}: worst relative difference {worst:.1e}")


def test_example_3_is_refused_with_the_reason():
    run = ours({"q_x": 0.0}, ["r"])
    assert isinstance(run, subprocess.CompletedProcess) and run.returncode == 1
    assert run.stderr.startswith("error: d K / d r: the LQR gain has no derivative here")
    assert "imaginary axis" in run.stderr and "q_x = 0" in run.stderr


@pytest.mark.parametrize("name", ["h_riccati", "horizon"])
def test_the_grid_parameters_are_refused(name):
    run = ours({"horizon": 2.0, "terminal_weight": 1.0}, [name])
    assert isinstance(run, subprocess.CompletedProcess) and run.returncode == 1
    assert f"no derivative with respect to {name}" in run.stderr, run.stderr


def test_finite_horizon_dk_matches_scipy_riccati_differences():
    values = {"horizon": 2.0, "terminal_weight": 1.0, "h_riccati": 0.001}

    def gain(v):
        p = plant_params(**v)
        q = tuple(v.get(k, 1.0) for k in WEIGHTS)
        return FiniteHorizonGain(p, q, v.get("r", 1.0), v["horizon"], v["terminal_weight"])(0.0)

    names = ("r", "q_theta", "M", "terminal_weight")
    result = ours(values, names)
    assert not isinstance(result, subprocess.CompletedProcess), result.stderr
    _, dk = result
    for name in names:
        fd = central_difference(gain, values, name, rel=1e-4)
        error = np.max(np.abs(dk[name] - fd)) / np.max(np.abs(fd))
        # RK2 at h = 1e-3 against the continuous equation: O(h^2) = 1e-6 (measured 3.6e-7
        # worst, for terminal_weight).
        assert error < 1e-5, f"dK(0)/d{name}: ours {dk[name]}, differences {fd} ({error:.1e})"
        print(f"finite horizon dK(0)/d{name}: relative difference {error:.1e}")


@pytest.mark.parametrize("model", ["LqrController", "InvertedPendulumLqr"])
@pytest.mark.parametrize("point", list(POINTS))
def test_the_fmus_serve_dk_through_fmi2_get_directional_derivative(all_fmus, model, point):
    """The same derivatives from the FMUs, through fmpy's fmi2GetDirectionalDerivative in
    Initialization Mode (the gains are initial unknowns, the parameters their knowns), in both
    interfaces, against the python-control differences."""
    values = POINTS[point]
    names = ("r",) + WEIGHTS + PLANT_NAMES
    gains = ["K_x", "K_x_dot", "K_theta", "K_theta_dot"]
    differences = {name: central_difference(reference_gain, values, name) for name in names}
    worst = 0.0
    for model_exchange in (False, True):
        with Instance(all_fmus[model], instance_name="dK", model_exchange=model_exchange) as fmu:
            fmu.set(**values)
            fmu.slave.setupExperiment(startTime=0.0)
            fmu.slave.enterInitializationMode()
            unknowns = [fmu.vr[k] for k in gains]
            for name in names:
                dk = np.array(fmu.slave.getDirectionalDerivative(unknowns, [fmu.vr[name]], [1.0]))
                fd = differences[name]
                error = np.max(np.abs(dk - fd)) / max(np.max(np.abs(fd)), 1e-6)
                worst = max(worst, error)
                # As above: the reference's own rounding over the difference step.
                assert error < 1e-6, f"{model} dK/d{name}: FMU {dk}, differences {fd} ({error:.1e})"
    print(f"{model}, {point}: worst relative difference {worst:.1e}")
