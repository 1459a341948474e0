"""Fixtures for the fmpy test suite: the exported FMUs (target/fmu/*.fmu).

The FMUs are written by `cargo run --release -- export` (tests/run.sh does it before pytest).
A missing FMU makes the tests that need it fail loudly (an error at setup).
"""

import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import fmpy
import pytest
from fmpy import read_model_description

from fmu_helpers import MODELS, REPO_ROOT, restore_logger_proxy

FMU_DIR = Path(os.environ.get("PENDULUM_FMU_DIR", REPO_ROOT / "target" / "fmu"))


@dataclass
class Fmu:
    name: str
    path: str        # the .fmu file
    unzipdir: str    # extracted once per session, for FMU2Slave
    md: object       # fmpy ModelDescription


def _fmu_path(name):
    path = FMU_DIR / f"{name}.fmu"
    if not path.is_file():
        pytest.fail(
            f"FMU not found: {path}\n"
            f"Build and export the FMUs first: `cargo run --release -- export` "
            f"(or run the whole suite with ./tests/run.sh).",
            pytrace=False,
        )
    return path


@pytest.fixture(scope="session")
def repo_root():
    return REPO_ROOT


@pytest.fixture(scope="session")
def _unzip_root():
    d = tempfile.mkdtemp(prefix="pendulum-fmu-tests-")
    yield Path(d)
    shutil.rmtree(d, ignore_errors=True)


def _load(name, unzip_root):
    path = _fmu_path(name)
    unzipdir = unzip_root / name
    if not unzipdir.exists():
        fmpy.extract(str(path), unzipdir=str(unzipdir))
    md = read_model_description(str(path), validate=True)
    return Fmu(name=name, path=str(path), unzipdir=str(unzipdir), md=md)


@pytest.fixture(scope="session")
def plant_fmu(_unzip_root):
    """InvertedPendulum.fmu"""
    return _load("InvertedPendulum", _unzip_root)


@pytest.fixture(scope="session")
def controller_fmu(_unzip_root):
    """LqrController.fmu"""
    return _load("LqrController", _unzip_root)


@pytest.fixture(scope="session")
def closed_loop_fmu(_unzip_root):
    """InvertedPendulumLqr.fmu"""
    return _load("InvertedPendulumLqr", _unzip_root)


@pytest.fixture(scope="session")
def swing_up_fmu(_unzip_root):
    """InvertedPendulumSwingUp.fmu"""
    return _load("InvertedPendulumSwingUp", _unzip_root)


@pytest.fixture(scope="session")
def swing_up_controller_fmu(_unzip_root):
    """SwingUpController.fmu"""
    return _load("SwingUpController", _unzip_root)


@pytest.fixture(scope="session")
def all_fmus(_unzip_root):
    """Every model of modelDescription/, by name."""
    return {name: _load(name, _unzip_root) for name in MODELS}


@pytest.fixture(params=MODELS)
def any_fmu(request, all_fmus):
    """Each FMU in turn."""
    return all_fmus[request.param]


@pytest.fixture(autouse=True)
def _persistent_fmpy_logger():
    """Keep fmpy's process-wide logger proxy pointed at a callback that never dies (fmu_helpers)."""
    restore_logger_proxy()
    yield
    restore_logger_proxy()
