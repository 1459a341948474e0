"""docs/model.md's example table, simulated with fmpy.simulate_fmu and checked as behaviour.

Reference numbers come from docs/model.md (energy drift of RK2, gains) or from scipy integrating the
equations written in pendulum_ref.py; physical properties (energy, momentum) are computed here from
the FMU's outputs with docs/model.md's formulas.
"""

import math

import numpy as np
import pytest

from fmu_helpers import LogCollector, simulate
from pendulum_ref import (
    GAINS,
    STATE,
    closed_loop_reference,
    energy,
    horizontal_momentum,
    lqr_gain,
    plant_params,
    wrap_angle,
)

P = plant_params()
MGL = P["m"] * P["g"] * P["l"]  # 0.6 J: the scale of |E| (potential energy upright)
PLANT_OUT = list(STATE) + ["E"]
CLOSED_OUT = list(STATE) + ["F", "E"] + list(GAINS)


def states(r):
    return np.column_stack([r[n] for n in STATE])


def pi_crossings(t, theta, upward=True):
    """Times at which theta crosses pi (linear interpolation between samples)."""
    out = []
    for i in range(len(t) - 1):
        a, b = theta[i] - math.pi, theta[i + 1] - math.pi
        if (upward and a < 0 <= b) or (not upward and a > 0 >= b):
            out.append(t[i] + (t[i + 1] - t[i]) * (-a) / (b - a))
    return np.array(out)


def check_time_grid(r, t0=0.0, t1=10.0, dt=0.01):
    t = r["time"]
    assert t[0] == pytest.approx(t0, abs=1e-12)
    assert t[-1] == pytest.approx(t1, abs=1e-9), f"simulation stopped early at t = {t[-1]}"
    assert len(t) == round((t1 - t0) / dt) + 1
    for n in r.dtype.names:
        assert np.all(np.isfinite(r[n])), f"non-finite values in {n}"


# ---------------------------------------------------------------- example 1 (F = 0, c = 0)

@pytest.fixture(scope="module")
def example1(plant_fmu):
    return simulate(plant_fmu, output=PLANT_OUT)


def test_example1_falls_and_swings_through_the_bottom(example1):
    r = example1
    check_time_grid(r)
    assert r["theta"][0] == pytest.approx(0.1, abs=1e-15)
    assert r["x"][0] == 0.0 and r["x_dot"][0] == 0.0 and r["theta_dot"][0] == 0.0
    # It falls toward +theta, swings through the bottom (theta = pi) and up the other side: with E
    # just below m g l it nearly reaches upright again (theta -> 2 pi - 0.1) before coming back.
    assert r["theta"].max() > math.pi + 2.5
    assert r["theta"].min() > 0.1 - 1e-3
    assert len(pi_crossings(r["time"], r["theta"], upward=True)) >= 3
    assert len(pi_crossings(r["time"], r["theta"], upward=False)) >= 3
    # The cart recoils opposite to the pendulum (horizontal momentum is conserved).
    assert r["x"].min() < -0.01


def test_example1_is_periodic_with_the_reference_period(example1):
    r = example1
    up = pi_crossings(r["time"], r["theta"], upward=True)
    periods = np.diff(up)
    assert len(periods) >= 2
    assert np.ptp(periods) < 0.01, f"not periodic: periods {periods}"
    ref = closed_loop_reference([0.0, 0.0, 0.1, 0.0], P, K=None)
    tt = np.linspace(0.0, 10.0, 10001)
    ref_up = pi_crossings(tt, ref.sol(tt)[2], upward=True)
    assert len(ref_up) == len(up)
    assert np.max(np.abs(up - ref_up)) < 0.01, (up, ref_up)


def test_example1_trajectory_matches_scipy(example1):
    r = example1
    ref = closed_loop_reference([0.0, 0.0, 0.1, 0.0], P, K=None)
    err = np.abs(states(r) - ref.sol(r["time"]).T).max(axis=0)
    # RK2 at h = 1e-3 over 10 s open loop, measured [9.8e-5, 8.0e-4, 1.2e-3, 3.3e-3]: 3x that.
    assert np.all(err < [3e-4, 2.4e-3, 3.5e-3, 1e-2]), err


def test_example1_energy_output_is_mechanical_energy(example1):
    r = example1
    E_here = energy(r["x_dot"], r["theta"], r["theta_dot"], P)
    assert np.max(np.abs(r["E"] - E_here)) < 1e-12 * MGL * 100
    assert r["E"][0] == pytest.approx(MGL * math.cos(0.1), rel=1e-14)


def test_example1_energy_drift_bounded_at_h_1e_3(example1):
    E = example1["E"]
    drift = np.max(np.abs(E - E[0]))
    # docs/model.md: about 1e-5 at h = 1e-3 over 10 s.
    assert drift < 1e-4 * MGL, drift


def test_example1_momentum_conserved(example1):
    r = example1
    mom = horizontal_momentum(r["x_dot"], r["theta"], r["theta_dot"], P)
    # RK2's error, measured 3.6e-6.
    assert np.max(np.abs(mom)) < 1.1e-5, np.max(np.abs(mom))


def test_example1_energy_drift_at_h_1e_2(plant_fmu):
    r = simulate(plant_fmu, start_values={"h": 0.01}, output=PLANT_OUT)
    check_time_grid(r)
    drift = np.max(np.abs(r["E"] - r["E"][0]))
    # docs/model.md: about 1e-3 at h = 1e-2 (second order: 100 x the drift at h = 1e-3). The lower
    # bound also shows that h was taken into account.
    assert 2e-4 < drift < 5e-3, drift


# ---------------------------------------------------------------- example 2 (c = 0.1)

def test_example2_decays_to_hanging(plant_fmu):
    p = plant_params(c=0.1)
    r = simulate(plant_fmu, start_values={"c": 0.1}, output=PLANT_OUT)
    check_time_grid(r)
    assert abs(wrap_angle(r["theta"][-1] - math.pi)) < 1e-3, r["theta"][-1]
    assert abs(r["theta_dot"][-1]) < 1e-3
    assert abs(r["x_dot"][-1]) < 1e-3
    # Hanging at rest: E = -m g l.
    assert r["E"][-1] == pytest.approx(-MGL, abs=1e-3)
    # dE/dt = -c th_d^2 <= 0: energy never increases.
    assert np.max(np.diff(r["E"])) < 1e-9
    assert r["E"][0] - r["E"][-1] > 1.1
    assert np.max(np.abs(r["E"] - energy(r["x_dot"], r["theta"], r["theta_dot"], p))) < 1e-10
    # Pivot friction is internal: horizontal momentum is still conserved (RK2: measured 5.0e-7).
    assert np.max(np.abs(horizontal_momentum(r["x_dot"], r["theta"], r["theta_dot"], p))) < 1.5e-6
    ref = closed_loop_reference([0.0, 0.0, 0.1, 0.0], p, K=None)
    err = np.abs(states(r) - ref.sol(r["time"]).T).max()
    assert err < 5e-5, err  # RK2 at h = 1e-3, measured 1.7e-5


# ---------------------------------------------------------------- example 3 (q_x = 0)

def test_example3_balanced_cart_drifts_to_a_stop(closed_loop_fmu):
    start = {"q_x": 0.0, "x": 0.0, "x_dot": 0.0, "theta": 0.5, "theta_dot": 0.0}
    r = simulate(closed_loop_fmu, start_values=start, output=CLOSED_OUT)
    check_time_grid(r)
    assert r["theta"][0] == 0.5
    assert np.max(np.abs(r["theta"])) <= 0.5 + 1e-9
    t = r["time"]
    late = t >= 8.0
    assert np.max(np.abs(r["theta"][late])) < 1e-3
    assert np.max(np.abs(r["x_dot"][late])) < 1e-3
    assert abs(r["x"][-1] - r["x"][t.searchsorted(8.0)]) < 1e-3, "the cart should have stopped"
    assert r["x"][-1] > 0.5, "the cart drifts (x is not weighted)"
    K = lqr_gain(P, q_diag=(0, 1, 1, 1))
    ref = closed_loop_reference([0.0, 0.0, 0.5, 0.0], P, K=K)
    err = np.abs(states(r) - ref.sol(t).T).max(axis=0)
    # RK2 at h = 1e-3, measured [1.4e-6, 5.6e-6, 1.5e-6, 1.2e-5]: 3x that.
    assert np.all(err < [4.5e-6, 1.7e-5, 4.5e-6, 3.7e-5]), err


# ---------------------------------------------------------------- example 4 (Q = I)

@pytest.fixture(scope="module")
def example4(closed_loop_fmu):
    return simulate(closed_loop_fmu, output=CLOSED_OUT)


def test_example4_balanced_and_back_to_origin(example4):
    r = example4
    check_time_grid(r)
    np.testing.assert_array_equal(states(r)[0], [-2.0, 2.0, 1.0, 0.0])
    assert np.max(np.abs(r["theta"])) < math.pi / 2, "the pendulum fell"
    t = r["time"]
    assert np.max(np.abs(r["theta"][t >= 5.0])) < 0.01
    assert np.max(np.abs(states(r)[-1])) < 1e-3, states(r)[-1]
    assert abs(r["x"][-1]) < 1e-3


def test_example4_force_is_state_feedback(example4):
    r = example4
    K = np.column_stack([r[n] for n in GAINS])
    F_here = -np.sum(K * states(r), axis=1)
    assert np.max(np.abs(r["F"] - F_here)) < 1e-9 * max(1.0, np.max(np.abs(F_here)))
    K_ref = lqr_gain(P)
    np.testing.assert_allclose(K, np.tile(K_ref, (len(K), 1)), rtol=1e-6, atol=1e-9)
    assert r["F"][0] == pytest.approx(-K_ref @ np.array([-2.0, 2.0, 1.0, 0.0]), rel=1e-6)


def test_example4_energy_output(example4):
    r = example4
    assert np.max(np.abs(r["E"] - energy(r["x_dot"], r["theta"], r["theta_dot"], P))) < 1e-10


def test_closed_loop_tracks_x_ref(closed_loop_fmu):
    r = simulate(closed_loop_fmu, start_values={"x_ref": 1.0}, output=CLOSED_OUT)
    check_time_grid(r)
    ref = closed_loop_reference([-2.0, 2.0, 1.0, 0.0], P, K=lqr_gain(P), x_ref=1.0)
    err = np.abs(states(r) - ref.sol(r["time"]).T).max(axis=0)
    # RK2 at h = 1e-3, measured [1.4e-5, 2.8e-5, 4.9e-6, 2.1e-5]: 3x that.
    assert np.all(err < [4.2e-5, 8.4e-5, 1.5e-5, 6.3e-5]), err
    assert r["x"][-1] == pytest.approx(1.0, abs=1e-3)


def test_closed_loop_feels_the_disturbance(closed_loop_fmu):
    r = simulate(closed_loop_fmu, start_values={"F_disturbance": 0.5}, output=CLOSED_OUT)
    check_time_grid(r)
    ref = closed_loop_reference([-2.0, 2.0, 1.0, 0.0], P, K=lqr_gain(P), F_dist=0.5)
    err = np.abs(states(r) - ref.sol(r["time"]).T).max(axis=0)
    # RK2 at h = 1e-3, measured [1.5e-5, 3.9e-5, 5.2e-6, 2.3e-5]: 3x that.
    assert np.all(err < [4.5e-5, 1.2e-4, 1.6e-5, 7e-5]), err
    # F is the control force alone (without the disturbance): it balances the disturbance at rest.
    assert r["F"][-1] == pytest.approx(-0.5, abs=1e-2)


# ---------------------------------------------------------------- figure 8 (diverges)

def test_figure8_reported_as_diverged(closed_loop_fmu):
    log = LogCollector()
    start = {"x": 0.0, "x_dot": 0.0, "theta": 1.5, "theta_dot": 0.0}
    r = simulate(closed_loop_fmu, start_values=start, output=CLOSED_OUT, logger=log, debug_logging=True)
    t = r["time"]
    # simulate_fmu stops early on fmi2Discard + fmi2Terminated, at fmi2LastSuccessfulTime.
    assert t[-1] < 10.0 - 1e-9, "figure 8 must diverge, the simulation ran to the end"
    assert 1.0 < t[-1] < 6.0, t[-1]
    for n in r.dtype.names:
        assert np.all(np.isfinite(r[n])), f"non-finite {n} reported: {r[n][-5:]}"
    # The cart ran away before the state stopped being finite.
    assert np.max(np.abs(r["x"])) > 100.0
    discards = [m for s, _, m in log.records if s == 2]
    assert discards or any(("finite" in m.lower() or "nan" in m.lower() or "diverg" in m.lower())
                           for m in log.messages(1)), \
        "the log must say why the step was discarded:\n" + log.dump()[-3000:]
