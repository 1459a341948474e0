"""The closed-loop FMU against an independent integration of the same ODE (scipy DOP853, tight
tolerances; docs/model.md's equations in pendulum_ref.py; the gain from python-control)."""

import math

import numpy as np

from fmu_helpers import simulate
from pendulum_ref import STATE, closed_loop_reference, lqr_gain, plant_params

P = plant_params()
W0 = [-2.0, 2.0, 1.0, 0.0]  # example 4


def fmu_states(r):
    return np.column_stack([r[n] for n in STATE])


def test_example4_trajectory_matches_scipy_at_h_1e_3(closed_loop_fmu):
    r = simulate(closed_loop_fmu, output=STATE, stop_time=10.0, output_interval=0.01)
    assert r["time"][-1] == 10.0 or math.isclose(r["time"][-1], 10.0)
    ref = closed_loop_reference(W0, P, K=lqr_gain(P), t_span=(0.0, 10.0))
    err = np.abs(fmu_states(r) - ref.sol(r["time"]).T).max()
    # Global RK2 error at h = 1e-3 on this run is a few 1e-5 (C h^2 with C ~ 30 over 10 s).
    assert err < 1e-4, err


def test_rk2_global_order_is_two(closed_loop_fmu):
    """h = 4e-3, 2e-3, 1e-3 on T = 2 s (closed loop, docs/model.md): the error falls by ~4 per halving."""
    T = 2.0
    ref = closed_loop_reference(W0, P, K=lqr_gain(P), t_span=(0.0, T))
    errors = []
    for h in (4e-3, 2e-3, 1e-3):
        r = simulate(closed_loop_fmu, start_values={"h": h}, output=STATE, stop_time=T,
                     output_interval=0.04)
        assert math.isclose(r["time"][-1], T)
        errors.append(np.abs(fmu_states(r) - ref.sol(r["time"]).T).max())
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(1.8 < q < 2.2 for q in orders), (errors, orders)
    assert errors[-1] < 1e-4, errors


def test_open_loop_order_is_two(plant_fmu):
    """The plant alone on a short horizon (before the chaos of the full swing blurs the order)."""
    T = 1.0
    ref = closed_loop_reference([0.0, 0.0, 0.1, 0.0], P, K=None, t_span=(0.0, T))
    errors = []
    for h in (4e-3, 2e-3, 1e-3):
        r = simulate(plant_fmu, start_values={"h": h}, output=STATE, stop_time=T, output_interval=0.04)
        errors.append(np.abs(fmu_states(r) - ref.sol(r["time"]).T).max())
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(1.8 < q < 2.2 for q in orders), (errors, orders)
