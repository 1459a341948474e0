"""Model Exchange through fmpy: the importer integrates our equations with its own solver (CVode).

The references are independent: scipy's DOP853 on docs/model.md's equations written in the test
(pendulum_ref.py), with the LQR gain from python-control."""

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from pendulum_ref import GAINS, FiniteHorizonGain, closed_loop_reference, lqr_gain, plant_params, rhs
from scipy.integrate import solve_ivp

STATES = ["x", "x_dot", "theta", "theta_dot"]


def me(fmu, **kwargs):
    """fmpy's Model Exchange simulation with CVode at a tight tolerance."""
    return simulate_fmu(fmu.path, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-12,
                        output=STATES + kwargs.pop("extra", []), output_interval=0.01, **kwargs)


def state_error(result, reference):
    w = np.column_stack([result[n] for n in STATES])
    ref = reference.sol(result["time"]).T
    return np.max(np.abs(w - ref))


def test_every_fmu_declares_both_interfaces_and_validates(plant_fmu, controller_fmu, closed_loop_fmu):
    for fmu in (plant_fmu, controller_fmu, closed_loop_fmu):
        assert fmu.md.modelExchange is not None and fmu.md.coSimulation is not None, fmu.name
        assert fmu.md.modelExchange.modelIdentifier == fmu.md.coSimulation.modelIdentifier
        assert validate_fmu(fmu.path) == [], fmu.name
    for fmu in (plant_fmu, closed_loop_fmu):
        derivatives = [d.variable.name for d in fmu.md.derivatives]
        assert derivatives == [f"der({s})" for s in STATES]
        assert [d.variable.derivative.name for d in fmu.md.derivatives] == STATES
    assert controller_fmu.md.derivatives == []


# Example 1 starts 0.1 rad from the unstable equilibrium and swings without loss for 10 s: the fall
# amplifies every error of the solver (about e^(5.6 t) at first), so CVode at rtol 1e-12 agrees
# with DOP853 to ~5e-6 there; the damped example 2 and the balanced loops agree to 1e-6.
@pytest.mark.parametrize("case, start, params, tolerance", [
    ("example 1", {"x": 0, "x_dot": 0, "theta": 0.1, "theta_dot": 0}, {}, 2e-5),
    ("example 2", {"x": 0, "x_dot": 0, "theta": 0.1, "theta_dot": 0}, {"c": 0.1}, 1e-6),
])
def test_the_plant_in_model_exchange_matches_scipy(plant_fmu, case, start, params, tolerance):
    result = me(plant_fmu, start_values={**start, **params}, stop_time=10.0)
    reference = closed_loop_reference([start[s] for s in STATES], plant_params(**params), K=None, t_span=(0, 10.0))
    error = state_error(result, reference)
    assert error < tolerance, f"{case}: max state error {error:.2e}"


@pytest.mark.parametrize("case, start, weights", [
    ("example 3", {"x": 0, "x_dot": 0, "theta": 0.5, "theta_dot": 0}, (0, 1, 1, 1)),
    ("example 4", {"x": -2, "x_dot": 2, "theta": 1, "theta_dot": 0}, (1, 1, 1, 1)),
])
def test_the_closed_loop_in_model_exchange_matches_scipy_and_balances(closed_loop_fmu, case, start, weights):
    q = dict(zip(["q_x", "q_x_dot", "q_theta", "q_theta_dot"], weights))
    result = me(closed_loop_fmu, start_values={**start, **q}, stop_time=10.0, extra=["F"])
    p = plant_params()
    reference = closed_loop_reference([start[s] for s in STATES], p, K=lqr_gain(p, q_diag=weights))
    error = state_error(result, reference)
    assert error < 1e-6, f"{case}: max state error {error:.2e}"
    assert abs(result["theta"][-1]) < 1e-2 and abs(result["x_dot"][-1]) < 1e-2, case


def test_the_co_simulation_rk2_converges_to_the_model_exchange_solution_at_order_2(closed_loop_fmu):
    """Both interfaces share one model: the fixed-step RK2 of Co-Simulation converges to what
    CVode computes from the same equations, with order 2 in h (T = 2 s, example 4)."""
    reference = me(closed_loop_fmu, stop_time=2.0)
    errors = []
    for h in (5e-3, 2.5e-3, 1.25e-3):  # each divides the 0.01 s communication step
        cs = simulate_fmu(closed_loop_fmu.path, fmi_type="CoSimulation", start_values={"h": h},
                          output=STATES, output_interval=0.01, stop_time=2.0)
        errors.append(max(np.max(np.abs(cs[s] - reference[s])) for s in STATES))
    orders = [np.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(1.8 < q < 2.2 for q in orders), (errors, orders)


def test_the_finite_horizon_gain_works_in_model_exchange(closed_loop_fmu):
    """K(t) is a function of time, evaluated wherever CVode asks: with horizon 10 and K(T) = 0 the
    control fades out toward T, unlike the constant gain."""
    finite = me(closed_loop_fmu, start_values={"horizon": 10.0}, stop_time=10.0, extra=list(GAINS) + ["F"])
    p = plant_params()
    K_inf = lqr_gain(p)
    assert finite["K_theta"][0] == pytest.approx(K_inf[2], rel=1e-6)
    assert abs(finite["K_theta"][-1]) < 1e-6
    # Against scipy: K(t) from the Riccati differential equation integrated backward (DOP853) at
    # every output time, the closed loop under that K(t), and F = -K(t) w(t) along it.
    gain = FiniteHorizonGain(p, horizon=10.0)
    t = finite["time"]
    K = np.column_stack([finite[n] for n in GAINS])
    K_ref = np.array([gain(ti) for ti in t])
    # The FMU's table (backward RK2, h_riccati = 1e-3, interpolated linearly), measured
    # [8.6e-7, 4.9e-6, 9.5e-5, 1.5e-5] off: 3x that.
    assert np.all(np.abs(K - K_ref).max(axis=0) < [2.6e-6, 1.5e-5, 2.9e-4, 4.4e-5]), np.abs(K - K_ref).max(axis=0)
    reference = solve_ivp(lambda ti, w: rhs(w, -float(gain(ti) @ w), p), (0.0, 10.0), [-2.0, 2.0, 1.0, 0.0],
                          method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    w_ref = reference.sol(t).T
    error = np.abs(np.column_stack([finite[n] for n in STATES]) - w_ref).max(axis=0)
    # CVode at rtol 1e-12 against DOP853, measured [1.4e-10, 3.5e-10, 8.6e-11, 7.4e-10]: 3x that.
    assert np.all(error < [4e-10, 1.1e-9, 2.6e-10, 2.2e-9]), error
    F_ref = -np.sum(K_ref * w_ref, axis=1)
    # Measured 1.8e-9 (|F| up to 22.6 N): 3x that.
    assert np.max(np.abs(finite["F"] - F_ref)) < 5.5e-9, np.max(np.abs(finite["F"] - F_ref))
