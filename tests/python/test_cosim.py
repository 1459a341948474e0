"""InvertedPendulum + LqrController co-simulated step by step with fmpy's FMU2Slave (Gauss-Seidel:
the controller is stepped first with the plant's state at t_i, then the plant with the controller's
F held over [t_i, t_i + H]; docs/model.md, co-simulation semantics), compared with InvertedPendulumLqr."""

import numpy as np
import pytest

from fmu_helpers import Instance, simulate
from pendulum_ref import STATE, lqr_gain, plant_params

T = 10.0
EXAMPLE4 = {"x": -2.0, "x_dot": 2.0, "theta": 1.0, "theta_dot": 0.0}
SAMPLE = 0.1  # compare on a 0.1 s grid common to every H


def gauss_seidel(plant_fmu, controller_fmu, H, check_force=False):
    n = round(T / H)
    every = round(SAMPLE / H)
    K = lqr_gain(plant_params())
    out = []
    with Instance(plant_fmu, "plant") as plant, Instance(controller_fmu, "controller") as ctrl:
        plant.initialize(0.0, T, **EXAMPLE4)
        ctrl.initialize(0.0, T, **EXAMPLE4)
        for i in range(n):
            t = i * H
            w = plant.get(*STATE)
            if i % every == 0:
                out.append(w)
            ctrl.set(**dict(zip(STATE, w)))
            ctrl.step(t, H)
            F = ctrl.get1("F")
            if check_force:
                assert F == pytest.approx(-float(K @ np.array(w)), rel=1e-9, abs=1e-12)
            plant.set(F=F)
            plant.step(t, H)
        out.append(plant.get(*STATE))
    return np.array(out)


@pytest.fixture(scope="module")
def closed_loop_on_grid(closed_loop_fmu):
    r = simulate(closed_loop_fmu, output=STATE, stop_time=T, output_interval=SAMPLE)
    assert r["time"][-1] == pytest.approx(T)
    return np.column_stack([r[n] for n in STATE])


def test_gauss_seidel_balances_example4(plant_fmu, controller_fmu):
    w = gauss_seidel(plant_fmu, controller_fmu, 0.01, check_force=True)
    assert np.all(np.isfinite(w))
    assert np.max(np.abs(w[:, 2])) < np.pi / 2, "the pendulum fell"
    assert np.max(np.abs(w[-1])) < 1e-2, w[-1]


def test_gauss_seidel_converges_to_the_closed_loop_fmu(plant_fmu, controller_fmu, closed_loop_on_grid):
    errors = {}
    for H in (0.1, 0.01, 0.001):
        w = gauss_seidel(plant_fmu, controller_fmu, H)
        assert w.shape == closed_loop_on_grid.shape
        errors[H] = np.max(np.abs(w - closed_loop_on_grid))
    # Zero-order hold of the control over H: a first-order error in H, 10 per decade. Measured
    # 12.1 (H = 0.1 is not yet asymptotic) and 10.03 (|10 - ratio| = 0.026: 0.1 is about 3x).
    r1 = errors[0.1] / errors[0.01]
    r2 = errors[0.01] / errors[0.001]
    assert 10.0 < r1 < 14.0 and abs(r2 - 10.0) < 0.1, errors
    assert errors[0.001] < 0.05, errors
