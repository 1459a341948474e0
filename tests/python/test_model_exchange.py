"""Model Exchange through fmpy: the importer integrates our equations with its own solver (CVode).

The references are independent: scipy's DOP853 on docs/model.md's equations written in the test
(pendulum_ref.py), with the LQR gain from python-control."""

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from pendulum_ref import closed_loop_reference, lqr_gain, plant_params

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
    finite = me(closed_loop_fmu, start_values={"horizon": 10.0}, stop_time=10.0, extra=["K_theta", "F"])
    K_inf = lqr_gain(plant_params())
    assert finite["K_theta"][0] == pytest.approx(K_inf[2], rel=1e-6)
    assert abs(finite["K_theta"][-1]) < 1e-6
    assert np.all(np.isfinite(finite["F"]))
