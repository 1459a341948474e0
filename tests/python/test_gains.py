"""LQR gains of both controller-bearing FMUs against python-control / scipy computed here, from
A and B built with docs/model.md's formulas (pendulum_ref.py)."""

import numpy as np
import pytest

from fmu_helpers import Instance, simulate
from pendulum_ref import (
    GAINS,
    WEIGHTS,
    FiniteHorizonGain,
    gain_error,
    linearization,
    lqr_gain,
    plant_params,
)

P = plant_params()

# docs/model.md's reference gains (u = -K w).
K_EXAMPLE4 = np.array([-1.0, -1.933262, -20.68751, -3.949231])
K_EXAMPLE3 = np.array([0.0, -1.0, -17.86601, -3.403505])
EIG_EXAMPLE3 = np.array([-8.436491, -3.796727, -1.419077, 0.0])

CASES = {
    "Q=I": {},
    "example3 Q=diag(0,1,1,1)": {"q_x": 0.0},
    "friction c,b and r=0.1": {"c": 0.05, "b": 0.2, "r": 0.1},
    "other plant and weights": {"M": 1.0, "m": 0.3, "l": 0.5, "I": 0.01, "g": 9.81, "c": 0.02,
                                "b": 0.1, "q_x": 2.0, "q_x_dot": 0.5, "q_theta": 10.0,
                                "q_theta_dot": 0.1, "r": 0.5},
    "aggressive r=1e-3": {"r": 1e-3},
}


def reference_gain(values):
    p = plant_params(**values)
    q = tuple(values.get(k, 1.0) for k in WEIGHTS)
    return lqr_gain(p, q, values.get("r", 1.0)), p, q


def test_reference_gains_match_model_md():
    """Self-check of the reference code against docs/model.md's numbers."""
    A, B = linearization(P)
    assert A[1, 2] == pytest.approx(-2.727273, abs=1e-6)
    assert A[3, 2] == pytest.approx(31.818182, abs=1e-6)
    np.testing.assert_allclose(B.ravel(), [0, 1.818182, 0, -4.545455], atol=1e-6)
    np.testing.assert_allclose(sorted(np.linalg.eigvals(A).real), [-5.640761, 0, 0, 5.640761], atol=1e-6)
    np.testing.assert_allclose(lqr_gain(P), K_EXAMPLE4, atol=1e-6)
    K3 = lqr_gain(P, (0, 1, 1, 1))
    np.testing.assert_allclose(K3, K_EXAMPLE3, atol=1e-5)
    np.testing.assert_allclose(sorted(np.linalg.eigvals(A - B @ K3[None, :]).real), sorted(EIG_EXAMPLE3),
                               atol=1e-5)


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("model", ["LqrController", "InvertedPendulumLqr"])
def test_infinite_horizon_gain(model, case, all_fmus):
    values = CASES[case]
    K_ref, p, _ = reference_gain(values)
    with Instance(all_fmus[model], logging_on=False) as inst:
        inst.slave.setupExperiment(startTime=0.0, stopTime=10.0)
        inst.set(**values)
        inst.slave.enterInitializationMode()
        K_init = np.array(inst.get(*GAINS))  # calculated outputs are valid in Initialization Mode
        inst.slave.exitInitializationMode()
        K = np.array(inst.get(*GAINS))
        inst.step(0.0, 0.01)
        K_after = np.array(inst.get(*GAINS))
    # Relative to the size of the gain (example 3's exact K_x is 0: elementwise relative errors
    # would demand an exact zero from a floating-point Riccati solver).
    for k in (K_init, K, K_after):
        assert gain_error(k, K_ref) < 1e-6, (k, K_ref)
    A, B = linearization(p)
    ev = np.linalg.eigvals(A - B @ K[None, :])
    if values.get("q_x", 1.0) == 0.0:
        np.testing.assert_allclose(sorted(ev.real), sorted(EIG_EXAMPLE3), atol=1e-5)
    else:
        assert np.all(ev.real < 0), ev


def test_example_gains_from_simulate_fmu_first_row(closed_loop_fmu):
    for values, K_md in (({}, K_EXAMPLE4), ({"q_x": 0.0}, K_EXAMPLE3)):
        r = simulate(closed_loop_fmu, start_values=values, output=GAINS, stop_time=0.1)
        K0 = np.array([r[n][0] for n in GAINS])
        np.testing.assert_allclose(K0, K_md, atol=2e-6)


# ------------------------------------------------------------------ controller output F

def test_controller_output_is_minus_K_times_error(controller_fmu):
    K = lqr_gain(P)
    w1 = np.array([0.3, -0.2, 0.1, 0.05])
    x_ref1 = 0.7
    w2 = np.array([-1.5, 0.4, -0.3, 1.2])
    x_ref2 = -0.25
    with Instance(controller_fmu) as c:
        c.initialize(start_time=0.0, stop_time=10.0, **dict(zip(("x", "x_dot", "theta", "theta_dot"), w1)),
                     x_ref=x_ref1)
        F1 = c.get1("F")
        assert F1 == pytest.approx(-K @ (w1 - [x_ref1, 0, 0, 0]), rel=1e-9)
        c.set(**dict(zip(("x", "x_dot", "theta", "theta_dot"), w2)), x_ref=x_ref2)
        c.step(0.0, 0.01)
        F2 = c.get1("F")
        assert F2 == pytest.approx(-K @ (w2 - [x_ref2, 0, 0, 0]), rel=1e-9)
        # Held inputs: F stays the same over further steps with the infinite-horizon gain.
        c.step(0.01, 0.02)
        assert c.get1("F") == pytest.approx(F2, rel=1e-12)


# ------------------------------------------------------------------ finite horizon

def test_finite_horizon_closed_loop_gain_history(closed_loop_fmu):
    horizon = 10.0
    r = simulate(closed_loop_fmu, start_values={"horizon": horizon, "terminal_weight": 0.0},
                 output=list(GAINS) + ["F", "x", "x_dot", "theta", "theta_dot"], stop_time=horizon)
    t = r["time"]
    assert t[-1] == pytest.approx(horizon)
    K = np.column_stack([r[n] for n in GAINS])
    K_inf = lqr_gain(P)
    ref = FiniteHorizonGain(P, horizon=horizon, terminal_weight=0.0)
    # K(0) = infinite-horizon gain (docs/model.md: to about 1e-9 for T = 10).
    assert np.linalg.norm(K[0] - K_inf) / np.linalg.norm(K_inf) < 1e-6, (K[0], K_inf)
    # The whole history follows the Riccati differential equation.
    K_ref = np.array([ref(ti) for ti in t])
    np.testing.assert_allclose(K, K_ref, rtol=1e-4, atol=1e-4)
    # Near the end it differs from the infinite-horizon gain and goes to K(T) = 0.
    i99 = t.searchsorted(9.9 - 1e-9)
    assert np.linalg.norm(K[i99] - K_inf) > 0.5 * np.linalg.norm(K_inf)
    assert np.max(np.abs(K[-1])) < 1e-9, K[-1]
    # F is -K(t) w(t) row by row.
    W = np.column_stack([r[n] for n in ("x", "x_dot", "theta", "theta_dot")])
    np.testing.assert_allclose(r["F"], -np.sum(K * W, axis=1), rtol=1e-9, atol=1e-9)


def test_finite_horizon_controller_steps(controller_fmu):
    """LqrController: after doStep(t, H) the gain and F are those at t + H for the held inputs."""
    horizon, H = 10.0, 0.05
    ref = FiniteHorizonGain(P, horizon=horizon, terminal_weight=0.0)
    w = np.array([0.2, -0.1, 0.05, 0.3])
    with Instance(controller_fmu) as c:
        c.initialize(0.0, horizon, horizon=horizon, x=w[0], x_dot=w[1], theta=w[2], theta_dot=w[3])
        np.testing.assert_allclose(c.get(*GAINS), ref(0.0), rtol=1e-6, atol=1e-9)
        n = round(horizon / H)
        for i in range(n):
            t = i * H
            c.step(t, H)
            K = np.array(c.get(*GAINS))
            np.testing.assert_allclose(K, ref(t + H), rtol=1e-4, atol=1e-4, err_msg=f"t = {t + H}")
            assert c.get1("F") == pytest.approx(-K @ w, rel=1e-9, abs=1e-12)
        assert np.max(np.abs(c.get(*GAINS))) < 1e-9


def test_finite_horizon_terminal_weight(closed_loop_fmu):
    """P(T) = terminal_weight * Q, so K(T) = R^-1 B' (tw Q); K(t) converges to the solution of the
    Riccati differential equation with the order of the backward RK2 sweep (2) as h_riccati shrinks.
    (With P(T) = 2Q, r = 0.5 the end of the sweep is fast (rate ~200/s): an h_riccati above ~2.5e-4
    is refined by the FMU itself, so the order is observed below that.)"""
    tw, r_w, horizon = 2.0, 0.5, 3.0
    A, B = linearization(P)
    ref = FiniteHorizonGain(P, r=r_w, horizon=horizon, terminal_weight=tw)
    # A coarse h_riccati is refined so that the gain stays accurate (the naive sweep is off ~1e-2).
    r = simulate(closed_loop_fmu, output=GAINS, stop_time=horizon,
                 start_values={"horizon": horizon, "terminal_weight": tw, "r": r_w, "h_riccati": 1e-3})
    K = np.column_stack([r[n] for n in GAINS])
    assert np.max(np.abs(K - np.array([ref(ti) for ti in r["time"]]))) < 2e-3
    errors = []
    for h_riccati in (1e-4, 5e-5, 2.5e-5):
        r = simulate(closed_loop_fmu, output=GAINS, stop_time=horizon,
                     start_values={"horizon": horizon, "terminal_weight": tw, "r": r_w,
                                   "h_riccati": h_riccati})
        K = np.column_stack([r[n] for n in GAINS])
        np.testing.assert_allclose(K[-1], (B.T @ (tw * np.eye(4))).ravel() / r_w, rtol=1e-9, atol=1e-12)
        errors.append(np.max(np.abs(K - np.array([ref(ti) for ti in r["time"]]))))
    orders = [np.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(1.7 < q < 2.3 for q in orders), (errors, orders)
    assert errors[0] < 0.05 and errors[-1] < 2e-3, errors


def test_beyond_the_horizon_the_terminal_gain_is_held(closed_loop_fmu):
    r = simulate(closed_loop_fmu, start_values={"horizon": 1.0}, output=GAINS, stop_time=2.0)
    assert r["time"][-1] == pytest.approx(2.0)
    K = np.column_stack([r[n] for n in GAINS])
    after = r["time"] >= 1.0 - 1e-9
    assert np.max(np.abs(K[after])) < 1e-9


def test_coarse_riccati_step_is_split(closed_loop_fmu):
    """docs/model.md's hazard: h_riccati = 0.05 with r = 1e-3 (fastest closed-loop rate ~155/s). A naive
    backward RK2 sweep overflows; the README promises that each coarse step is split, so the FMU
    initializes and gives the right gain."""
    values = {"horizon": 5.0, "r": 1e-3, "h_riccati": 0.05}
    K_inf = lqr_gain(P, r=1e-3)
    with Instance(closed_loop_fmu, logging_on=True) as inst:
        inst.initialize(0.0, 5.0, **values)
        assert not inst.log.messages(3), inst.log.dump()
        K0 = np.array(inst.get(*GAINS))
        assert np.all(np.isfinite(K0))
        assert np.linalg.norm(K0 - K_inf) / np.linalg.norm(K_inf) < 1e-4, (K0, K_inf)
        ref = FiniteHorizonGain(P, r=1e-3, horizon=5.0)
        for i in range(50):
            inst.step(i * 0.1, 0.1)
            K = np.array(inst.get(*GAINS))
            assert np.all(np.isfinite(K))
            np.testing.assert_allclose(K, ref((i + 1) * 0.1), rtol=1e-3, atol=1e-3 * np.max(np.abs(K_inf)))
