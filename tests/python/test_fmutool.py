"""An independent checker: fmu-manipulation-toolbox's `fmutool -check` (conformity against the
FMI 2.0 schema and its semantic checks) reports no error for any of our FMUs."""

import subprocess
import sys
from pathlib import Path

import pytest

from fmu_helpers import MODELS

FMU_DIR = Path(__file__).resolve().parents[2] / "target" / "fmu"


@pytest.mark.parametrize("model", MODELS)
def test_fmutool_check_finds_no_error(model):
    fmutool = Path(sys.executable).with_name("fmutool")
    run = subprocess.run([str(fmutool), "-input", str(FMU_DIR / f"{model}.fmu"), "-check"],
                         capture_output=True, text=True, timeout=120)
    output = run.stdout + run.stderr
    assert run.returncode == 0, output
    assert "seems to be compliant with FMI-2.0" in output, output
    assert "No semantic error" in output, output
    assert "ERROR" not in output.upper().replace("NO SEMANTIC ERROR", ""), output
