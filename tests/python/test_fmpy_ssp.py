"""fmpy.ssp (fmpy 0.3.32) and our SSP: `fmpy.ssp.simulation.simulate_ssp` loads and runs
target/fmu/InvertedPendulumLqr.ssp to the end, but it cannot reproduce the run our master and
libcosim make of it. This test pins the reasons the README gives, so that an fmpy that lifts them
shows up here (and the README is then updated):

1. simulate_ssp ignores the SSD's ParameterBindings; it applies only its `parameter_set` argument
   (names prefixed with the component, `plant.theta_start`). The plant starts at its default
   state (theta = 0.1), not at example 4.
2. fmpy.ssp.ssd.get_connections wires an input without a connection to the source of the
   previously matched connection (a variable left over from its loop): our controller's
   unconnected `x_ref` is fed the plant's `theta_dot`.
3. Every connector starts at 0.0 instead of the FMUs' initial outputs, so the first steps run
   with the controller seeing w = 0 and the plant getting F = 0.
4. A row is labelled with the start time of its step but holds the values at the step's end, and
   the time is accumulated (`time += step_size`): 1001 rows for 0 to 10 s at 0.01 s.
"""

import numpy as np
import pytest

from conftest import FMU_DIR
from published import published

SSP = FMU_DIR / "InvertedPendulumLqr.ssp"
STATE = ("x", "x_dot", "theta", "theta_dot")


@pytest.fixture(scope="module")
def fmpy_ssp_run():
    from fmpy.ssp.simulation import simulate_ssp
    assert SSP.is_file(), f"{SSP} is missing: run `cargo run --release -- export`"
    return simulate_ssp(str(SSP), stop_time=10.0, step_size=0.01)


def test_fmpy_ssp_runs_our_ssp_to_the_end(fmpy_ssp_run):
    r = fmpy_ssp_run
    assert "plant.theta" in r.dtype.names and "controller.F" in r.dtype.names
    assert np.all(np.isfinite(r["plant.theta"]))
    # Reason 4: 1001 rows, the last one labelled just below 10 s.
    assert len(r) == 1001 and 9.99 < r["time"][-1] < 10.0
    published("fmpy_ssp_rows", f"   {len(r)} rows from 0 to 10 s at 0.01 s, the last labelled "
                               f"{float(r['time'][-1])!r}.")


def test_fmpy_ssp_ignores_the_ssd_parameter_bindings(fmpy_ssp_run):
    from fmpy.ssp.ssd import read_ssd
    plant = {e.name: e for e in read_ssd(str(SSP)).system.elements}["plant"]
    bound = {p.name: float(p.value) for p in plant.parameterBindings[0].parameterValues[0].parameters}
    assert bound["theta_start"] == 1.0 and bound["x_start"] == -2.0  # example 4 in the SSP ...
    # ... but fmpy's first row (after one 0.01 s step) is near the plant's default state.
    assert fmpy_ssp_run["plant.theta"][0] == pytest.approx(0.1, abs=1e-3)
    assert fmpy_ssp_run["plant.x"][0] == pytest.approx(0.0, abs=1e-3)


def test_fmpy_ssp_wires_the_unconnected_x_ref_to_theta_dot(fmpy_ssp_run):
    from fmpy.ssp.ssd import get_connections, read_ssd
    wired = {(a.parent.name, a.name, b.parent.name, b.name) for a, b in get_connections(read_ssd(str(SSP)).system)}
    assert ("plant", "theta_dot", "controller", "x_ref") in wired  # no such connection in the SSD
    np.testing.assert_array_equal(fmpy_ssp_run["controller.x_ref"], fmpy_ssp_run["plant.theta_dot"])


def test_fmpy_ssp_starts_every_connector_at_zero(fmpy_ssp_run):
    # The controller's first step sees w = 0 (its force after it is 0); the plant's first step
    # gets F = 0, whatever the state.
    assert fmpy_ssp_run["controller.F"][0] == 0.0 and fmpy_ssp_run["plant.F"][0] == 0.0
    assert fmpy_ssp_run["controller.F"][1] != 0.0


def test_fmpy_ssp_given_example_4_lets_the_pendulum_fall(tmp_path, monkeypatch):
    """Reason 1 worked around (the SSP's own bindings passed as `parameter_set`): fmpy starts at
    example 4, but with x_ref following theta_dot (reason 2) the controller does not balance the
    pendulum, which our master, libcosim and an fmpy FMU2Slave loop all do: the plant's state
    overflows and its step ends in fmi2Discard (fmpy raises)."""
    import tempfile
    from fmpy.fmi1 import FMICallException
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd
    plant = {e.name: e for e in read_ssd(str(SSP)).system.elements}["plant"]
    parameters = [Parameter(name=f"plant.{p.name}", type=p.type, value=p.value)
                  for p in plant.parameterBindings[0].parameterValues[0].parameters]
    # fmpy does not clean up after a failed run: its unpacked SSP and FMUs go to tmp_path.
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    with pytest.raises(FMICallException, match="discard"):
        simulate_ssp(str(SSP), stop_time=10.0, step_size=0.01, parameter_set=ParameterSet(parameters=parameters))
