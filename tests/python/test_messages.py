"""The FMUs' messages as fmpy's logger hands them to a user (issue 15, item 11): the valid value
references stated right, numbers as a person writes them, a call trace that names variables."""

import pytest

from fmu_helpers import Instance


def test_the_messages_read_as_a_person_writes_them(closed_loop_fmu):
    md = closed_loop_fmu.md
    n = len(md.modelVariables)
    with Instance(closed_loop_fmu, logging_on=True) as fmu:
        fmu.slave.setReal([fmu.vr["M"], fmu.vr["h"]], [0.75, 1e-5])
        fmu.slave.setupExperiment(startTime=0.0)
        fmu.slave.enterInitializationMode()
        with pytest.raises(Exception, match="fmi2GetReal failed"):
            fmu.slave.getReal([n])  # fmpy raises on the fmi2Error
        log = fmu.log.messages()
    trace = f"fmi2SetReal: M (vr {fmu.vr['M']}) = 0.75, h (vr {fmu.vr['h']}) = 1e-5"
    assert trace in log, fmu.log.dump()
    unknown = (f"unknown value reference {n} (model InvertedPendulumLqr has Real references "
               f"0 to {n - 1})")
    assert any(unknown in m for m in log), fmu.log.dump()
