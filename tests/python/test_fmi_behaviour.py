"""FMI behaviour seen through fmpy: invalid parameters, GUID and interface checks, several instances,
start time, variable communication steps, time bookkeeping, calls out of order."""

import math
import re
from ctypes import byref

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error, fmi2LastSuccessfulTime, fmi2Terminated, fmi2Warning

from fmu_helpers import UNROUTED, Instance, LogCollector, make_callbacks, simulate
from pendulum_ref import (
    GAINS,
    STATE,
    FiniteHorizonGain,
    closed_loop_reference,
    energy,
    gain_error,
    lqr_gain,
    plant_params,
    rk2_open_loop,
)

P = plant_params()

INVALID = [
    ("InvertedPendulum", {"M": -1.0}, "M"),
    ("InvertedPendulum", {"h": 0.0}, "h"),
    ("InvertedPendulum", {"c": -0.1}, "c"),
    ("InvertedPendulum", {"l": float("nan")}, "l"),
    ("LqrController", {"r": 0.0}, "r"),
    ("LqrController", {"q_theta": -1.0}, "q_theta"),
    ("LqrController", {"h_riccati": 0.0}, "h_riccati"),
    ("LqrController", {"g": float("inf")}, "g"),
    ("InvertedPendulumLqr", {"m": 0.0}, "m"),
    ("InvertedPendulumLqr", {"I": -0.001}, "I"),
    ("InvertedPendulumLqr", {"horizon": -1.0}, "horizon"),
    ("InvertedPendulumLqr", {"terminal_weight": float("nan")}, "terminal_weight"),
    ("InvertedPendulumLqr", {"b": -1.0}, "b"),
]


def names_parameter(message, name):
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])", message) is not None


@pytest.mark.parametrize("model,values,name", INVALID, ids=[f"{m}-{n}" for m, _, n in INVALID])
def test_invalid_parameter_fails_initialization_and_is_named(model, values, name, all_fmus):
    with Instance(all_fmus[model], logging_on=True) as inst:
        with pytest.raises(FMICallException) as info:
            inst.initialize(0.0, 10.0, **values)
        assert info.value.status >= fmi2Error
        errors = inst.log.messages(fmi2Error)
        assert any(names_parameter(m, name) for m in errors), \
            f"no error message names {name!r}:\n{inst.log.dump()}"


def test_invalid_parameter_through_simulate_fmu(plant_fmu):
    log = LogCollector()
    with pytest.raises(FMICallException):
        simulate(plant_fmu, start_values={"M": -1.0}, logger=log, debug_logging=True)
    assert any(names_parameter(m, "M") for m in log.messages(fmi2Error)), log.dump()


def test_both_start_setters_warn_through_simulate_fmu(plant_fmu):
    """theta and theta_start both given, differently: fmpy goes on (fmi2Warning is not an error),
    the warning names both values and the one used, and the run starts from that one."""
    log = LogCollector()
    result = simulate(plant_fmu, start_values={"theta": 0.1, "theta_start": 0.2}, output=["theta"],
                      stop_time=0.01, logger=log)
    warnings = [m for m in log.messages(fmi2Warning) if "fmi2ExitInitializationMode" in m]
    assert len(warnings) == 1, log.dump()
    used = float(re.search(r"theta = (\S+) is used", warnings[0]).group(1))
    assert "theta = 0.1" in warnings[0] and "theta_start = 0.2" in warnings[0], warnings
    assert result["theta"][0] == used, (result["theta"][0], warnings)


def test_one_start_setter_initializes_without_a_warning(plant_fmu):
    log = LogCollector()
    simulate(plant_fmu, start_values={"theta": 0.1, "theta_start": 0.1}, stop_time=0.01, logger=log)
    assert log.messages(fmi2Warning) == [], log.dump()


def test_valid_after_invalid_in_another_instance(plant_fmu):
    """A refused instance does not poison the next one."""
    with Instance(plant_fmu, logging_on=True) as bad:
        with pytest.raises(FMICallException):
            bad.initialize(0.0, 1.0, M=-1.0)
    r = simulate(plant_fmu, stop_time=0.1)
    assert r["time"][-1] == pytest.approx(0.1)


def test_wrong_guid_is_refused(plant_fmu):
    """fmpy's FMU2Slave.instantiate raises when fmi2Instantiate returns NULL."""
    real = plant_fmu.md.guid
    altered = real[:-2] + ("0" if real[-2] != "0" else "1") + real[-1]
    for guid in ("{00000000-0000-0000-0000-000000000000}", altered, ""):
        with pytest.raises(Exception, match="instantiate"):
            Instance(plant_fmu, guid=guid, logging_on=True).free()


def test_wrong_guid_is_logged(plant_fmu):
    from fmpy.fmi2 import FMU2Slave
    import pathlib
    log = LogCollector()
    callbacks = make_callbacks(log)
    slave = FMU2Slave(guid=plant_fmu.md.guid, unzipDirectory=plant_fmu.unzipdir,
                      modelIdentifier="InvertedPendulum")
    try:
        loc = pathlib.Path(plant_fmu.unzipdir, "resources").as_uri().encode()
        c = slave.fmi2Instantiate(b"wrong-guid", 1, b"{not-the-guid}", loc, byref(callbacks), 0, 1)
        assert not c, "fmi2Instantiate accepted a wrong GUID"
        assert any("guid" in m.lower() for m in log.messages()), log.dump()
        # Model Exchange is offered too (the interface type 0), by the same binary.
        c = slave.fmi2Instantiate(b"me", 0, plant_fmu.md.guid.encode(), loc, byref(callbacks), 0, 1)
        assert c, "fmi2Instantiate refused fmi2ModelExchange:\n" + log.dump()
        slave.fmi2FreeInstance(c)
        # An interface type that does not exist is refused.
        c = slave.fmi2Instantiate(b"type-7", 7, plant_fmu.md.guid.encode(), loc, byref(callbacks), 0, 1)
        assert not c, "fmi2Instantiate accepted fmuType 7"
        # A NULL fmuResourceLocation is fine.
        c = slave.fmi2Instantiate(b"null-resources", 1, plant_fmu.md.guid.encode(), None, byref(callbacks), 0, 0)
        assert c, "fmi2Instantiate refused a NULL fmuResourceLocation:\n" + log.dump()
        slave.fmi2FreeInstance(c)
    finally:
        slave.freeLibrary()


def test_several_instances_coexist(closed_loop_fmu):
    """Three instances of one FMU (one loaded library), stepped interleaved: no shared state."""
    H, n = 0.01, 300
    with Instance(closed_loop_fmu, "a") as a, Instance(closed_loop_fmu, "b") as b, \
            Instance(closed_loop_fmu, "c") as c:
        a.initialize(0.0, 10.0)
        b.initialize(0.0, 10.0)
        c.initialize(0.0, 10.0, theta=0.5, q_x=0.0)
        for i in range(n):
            for inst in (a, c, b):
                inst.step(i * H, H)
        wa, wb, wc = a.get(*STATE), b.get(*STATE), c.get(*STATE)
        Ka, Kc = a.get(*GAINS), c.get(*GAINS)
    assert wa == wb, "two identical instances gave different results"
    assert wa != wc
    assert gain_error(Ka, lqr_gain(P)) < 1e-6
    assert gain_error(Kc, lqr_gain(P, (0, 1, 1, 1))) < 1e-6
    # And the same as one instance alone.
    with Instance(closed_loop_fmu, "alone") as d:
        d.initialize(0.0, 10.0)
        for i in range(n):
            d.step(i * H, H)
        assert d.get(*STATE) == wa


def test_two_fmus_in_one_process(plant_fmu, controller_fmu, closed_loop_fmu):
    with Instance(plant_fmu) as p, Instance(controller_fmu) as c, Instance(closed_loop_fmu) as cl:
        for inst in (p, c, cl):
            inst.initialize(0.0, 1.0)
        for i in range(10):
            for inst in (p, c, cl):
                inst.step(i * 0.1, 0.1)
        assert np.all(np.isfinite(p.get(*STATE))) and np.all(np.isfinite(cl.get(*STATE)))


def test_nonzero_start_time(closed_loop_fmu):
    r = simulate(closed_loop_fmu, start_time=3.0, stop_time=5.0, output=STATE)
    t = r["time"]
    assert t[0] == pytest.approx(3.0) and t[-1] == pytest.approx(5.0)
    assert len(t) == 201
    ref = closed_loop_reference([-2.0, 2.0, 1.0, 0.0], P, K=lqr_gain(P), t_span=(0.0, 2.0))
    W = np.column_stack([r[n] for n in STATE])
    err = np.max(np.abs(W - ref.sol(t - 3.0).T))
    assert err < 1e-4, err


def test_finite_horizon_starts_at_the_start_time(closed_loop_fmu):
    t0, horizon = 3.0, 2.0
    r = simulate(closed_loop_fmu, start_time=t0, stop_time=t0 + horizon,
                 start_values={"horizon": horizon}, output=GAINS)
    K = np.column_stack([r[n] for n in GAINS])
    ref = FiniteHorizonGain(P, horizon=horizon, t0=t0)
    np.testing.assert_allclose(K, np.array([ref(ti) for ti in r["time"]]), rtol=1e-4, atol=1e-4)
    assert np.max(np.abs(K[-1])) < 1e-9


def test_variable_communication_steps_land_exactly(plant_fmu):
    """h = 0.01: doStep(0, 0.07) is 7 substeps, doStep(0.07, 0.03) 3, doStep(0.1, 0.025) 3 of H/3."""
    w0 = np.array([0.0, 0.0, 0.1, 0.0])
    p = plant_params()
    with Instance(plant_fmu) as a, Instance(plant_fmu) as b:
        a.initialize(0.0, 10.0, h=0.01, F=0.3)
        b.initialize(0.0, 10.0, h=0.01, F=0.3)
        a.step(0.0, 0.07)
        w = rk2_open_loop(w0, 0.3, p, 0.07, 0.01)
        np.testing.assert_allclose(a.get(*STATE), w, rtol=1e-12, atol=1e-14)
        a.step(0.07, 0.03)
        w = rk2_open_loop(w, 0.3, p, 0.03, 0.01)
        np.testing.assert_allclose(a.get(*STATE), w, rtol=1e-12, atol=1e-14)
        b.step(0.0, 0.1)
        np.testing.assert_allclose(b.get(*STATE), w, rtol=1e-12, atol=1e-14)
        a.step(0.1, 0.025)
        w = rk2_open_loop(w, 0.3, p, 0.025, 0.01)
        np.testing.assert_allclose(a.get(*STATE), w, rtol=1e-12, atol=1e-14)
        E = a.get1("E")
        assert E == pytest.approx(energy(w[1], w[2], w[3], p), rel=1e-12)


def test_accumulated_communication_points_are_accepted(plant_fmu):
    """Masters accumulate rounding: 0.1 + 0.1 + 0.1 != 0.3."""
    with Instance(plant_fmu) as a:
        a.initialize(0.0, 1.0)
        t = 0.0
        for _ in range(10):
            a.step(t, 0.1)
            t += 0.1
        assert t != 1.0
        assert np.all(np.isfinite(a.get(*STATE)))


def test_wrong_communication_point_is_refused(plant_fmu):
    with Instance(plant_fmu, logging_on=True) as a:
        a.initialize(0.0, 10.0)
        a.step(0.0, 0.1)
        with pytest.raises(FMICallException) as info:
            a.step(0.5, 0.1)
        assert info.value.status >= fmi2Error
        assert a.log.messages(fmi2Error), "no log line for a refused doStep"


def test_step_past_stop_time_is_refused(plant_fmu):
    with Instance(plant_fmu, logging_on=True) as a:
        a.initialize(0.0, 1.0)
        a.step(0.0, 0.5)
        a.step(0.5, 0.5)
        with pytest.raises(FMICallException):
            a.step(1.0, 0.5)


def test_calls_out_of_order_are_errors(plant_fmu):
    unrouted = len(UNROUTED.records)
    with Instance(plant_fmu, logging_on=True) as a:
        with pytest.raises(FMICallException):
            a.step(0.0, 0.1)  # before initialization
        # The message reached this instance's logger: the FMU passed our componentEnvironment back.
        assert a.log.messages(fmi2Error), "no log line for a call out of order:\n" + a.log.dump()
        assert len(UNROUTED.records) == unrouted, "messages came back with a wrong componentEnvironment"


def test_status_queries_after_normal_steps(plant_fmu):
    with Instance(plant_fmu) as a:
        a.initialize(0.0, 10.0)
        a.step(0.0, 0.25)
        assert a.slave.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.25)
        assert a.slave.getBooleanStatus(fmi2Terminated) is False


def test_discard_status_after_divergence(closed_loop_fmu):
    """Figure 8 through FMU2Slave: fmi2Discard, terminated, last finite state, last successful time."""
    with Instance(closed_loop_fmu, logging_on=True) as a:
        a.initialize(0.0, 10.0, x=0.0, x_dot=0.0, theta=1.5, theta_dot=0.0)
        t, H = 0.0, 0.01
        discarded = None
        for i in range(1000):
            t = i * H
            try:
                a.step(t, H)
            except FMICallException as e:
                discarded = e
                break
        assert discarded is not None, "figure 8 did not diverge within 10 s"
        assert discarded.status == 2, discarded
        assert a.slave.getBooleanStatus(fmi2Terminated) is True
        t_last = a.slave.getRealStatus(fmi2LastSuccessfulTime)
        assert t - 1e-12 <= t_last <= t + H + 1e-12
        w = a.get(*STATE, "E", "F", *GAINS)
        assert all(math.isfinite(v) for v in w), w
        a.slave.terminate()


def test_debug_logging_categories(plant_fmu):
    """fmi2SetDebugLogging switches the categories declared in the XML."""
    declared = {c.name for c in plant_fmu.md.logCategories}
    assert {"logCalls", "logStatusError", "logStatusWarning"} <= declared, declared
    with Instance(plant_fmu, logging_on=False) as a:
        a.initialize(0.0, 10.0)
        a.step(0.0, 0.1)
        assert not [r for r in a.log.records if r[1] == "logCalls"], a.log.dump()
        a.slave.setDebugLogging(True, ["logCalls"])
        a.step(0.1, 0.1)
        calls = [r for r in a.log.records if r[1] == "logCalls"]
        assert calls, "no logCalls message after fmi2SetDebugLogging(true, [logCalls])"
        a.slave.setDebugLogging(False, [])
        n = len(a.log.records)
        a.step(0.2, 0.1)
        assert len(a.log.records) == n, a.log.dump()
