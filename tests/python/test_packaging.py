"""The FMU files themselves: the model descriptions (the contract), the zip layout (fmpy's validation
and fmutool on the multi-platform files and the SSP's: test_fmutool.py)."""

import math
import struct
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from fmu_helpers import MODELS, REPO_ROOT

PLANT_PARAMS = {"M": 0.5, "m": 0.2, "l": 0.3, "I": 0.006, "g": 10.0, "c": 0.0, "b": 0.0}
LQR_PARAMS = {"q_x": 1.0, "q_x_dot": 1.0, "q_theta": 1.0, "q_theta_dot": 1.0, "r": 1.0,
              "horizon": 0.0, "terminal_weight": 0.0, "h_riccati": 0.001}
GAINS = ("K_x", "K_x_dot", "K_theta", "K_theta_dot")
# The state derivatives, appended for Model Exchange (issue 6).
DERIVATIVES = {f"der({s})": ("local", "continuous", "calculated", None) for s in ("x", "x_dot", "theta", "theta_dot")}

# The independent variable, appended last (after the start parameters): the simulation time, no
# start value, never set by fmi2SetReal.
TIME = {"time": ("independent", "continuous", None, None)}

# The start parameters (appended after the other variables): setting theta_start sets theta.
def start_parameters(state_starts):
    return {f"{k}_start": ("parameter", "fixed", "exact", v) for k, v in state_starts.items()}


# name -> (causality, variability, initial, start); start None = no start (calculated output).
EXPECTED = {
    "InvertedPendulum": {
        **{k: ("parameter", "fixed", "exact", v) for k, v in PLANT_PARAMS.items()},
        "h": ("parameter", "fixed", "exact", 0.001),
        "F": ("input", "continuous", None, 0.0),
        "x": ("output", "continuous", "exact", 0.0),
        "x_dot": ("output", "continuous", "exact", 0.0),
        "theta": ("output", "continuous", "exact", 0.1),
        "theta_dot": ("output", "continuous", "exact", 0.0),
        "E": ("output", "continuous", "calculated", None),
        **DERIVATIVES,
        **start_parameters({"x": 0.0, "x_dot": 0.0, "theta": 0.1, "theta_dot": 0.0}),
        **TIME,
    },
    "LqrController": {
        **{k: ("parameter", "fixed", "exact", v) for k, v in PLANT_PARAMS.items()},
        **{k: ("parameter", "fixed", "exact", v) for k, v in LQR_PARAMS.items()},
        **{k: ("input", "continuous", None, 0.0) for k in ("x", "x_dot", "theta", "theta_dot", "x_ref")},
        "F": ("output", "continuous", "calculated", None),
        **{k: ("output", "continuous", "calculated", None) for k in GAINS},
        **TIME,
    },
    "InvertedPendulumLqr": {
        **{k: ("parameter", "fixed", "exact", v) for k, v in PLANT_PARAMS.items()},
        "h": ("parameter", "fixed", "exact", 0.001),
        **{k: ("parameter", "fixed", "exact", v) for k, v in LQR_PARAMS.items()},
        "F_disturbance": ("input", "continuous", None, 0.0),
        "x_ref": ("input", "continuous", None, 0.0),
        "x": ("output", "continuous", "exact", -2.0),
        "x_dot": ("output", "continuous", "exact", 2.0),
        "theta": ("output", "continuous", "exact", 1.0),
        "theta_dot": ("output", "continuous", "exact", 0.0),
        "F": ("output", "continuous", "calculated", None),
        "E": ("output", "continuous", "calculated", None),
        **{k: ("output", "continuous", "calculated", None) for k in GAINS},
        **DERIVATIVES,
        **start_parameters({"x": -2.0, "x_dot": 2.0, "theta": 1.0, "theta_dot": 0.0}),
        **TIME,
    },
}
# Issue 14's swing-up: the infinite-horizon LQR's weights, the law's parameters, the mode, the
# energy relative to upright and the three event indicators.
SWING_UP_PARAMS = {**{k: v for k, v in LQR_PARAMS.items() if k.startswith(("q_", "r"))},
                   "k_energy": 5.0, "a_max": 8.0, "k_x": 0.5, "k_x_dot": 1.0, "theta_catch": 0.3,
                   "theta_release": 0.6, "F_max": 10.0}
SWING_UP_OUTPUTS = {"F": ("output", "continuous", "calculated", None),
                    "E_swing": ("output", "continuous", "calculated", None),
                    **{k: ("output", "continuous", "calculated", None) for k in GAINS},
                    "mode": ("output", "discrete", "calculated", None)}
INDICATORS = {f"indicator_{k}": ("local", "continuous", "calculated", None) for k in ("catch", "release", "pump")}
EXPECTED["SwingUpController"] = {
    **{k: ("parameter", "fixed", "exact", v) for k, v in {**PLANT_PARAMS, **SWING_UP_PARAMS}.items()},
    **{k: ("input", "continuous", None, 0.0) for k in ("x", "x_dot", "theta", "theta_dot", "x_ref")},
    **SWING_UP_OUTPUTS, **INDICATORS, **TIME,
}
EXPECTED["InvertedPendulumSwingUp"] = {
    **{k: ("parameter", "fixed", "exact", v) for k, v in {**PLANT_PARAMS, **SWING_UP_PARAMS}.items()},
    "h": ("parameter", "fixed", "exact", 0.001),
    "F_disturbance": ("input", "continuous", None, 0.0),
    "x_ref": ("input", "continuous", None, 0.0),
    **{k: ("output", "continuous", "exact", v) for k, v in {"x": 0.0, "x_dot": 0.0, "theta": math.pi, "theta_dot": 0.0}.items()},
    "E": ("output", "continuous", "calculated", None),
    **SWING_UP_OUTPUTS, **DERIVATIVES, **INDICATORS,
    **start_parameters({"x": 0.0, "x_dot": 0.0, "theta": math.pi, "theta_dot": 0.0}),
    **TIME,
}

def test_model_description_follows_the_standard_and_our_interfaces(any_fmu):
    """Every FMU, from its own description: both interfaces, unique value references, a start
    value exactly where FMI 2.0 requires one, the independent variable without initial."""
    md = any_fmu.md
    assert md.fmiVersion == "2.0"
    assert md.modelName == any_fmu.name
    assert md.coSimulation is not None and md.coSimulation.modelIdentifier == any_fmu.name
    assert md.modelExchange is not None and md.modelExchange.modelIdentifier == any_fmu.name
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert not md.coSimulation.canBeInstantiatedOnlyOncePerProcess
    vrs = [v.valueReference for v in md.modelVariables]
    assert len(set(vrs)) == len(vrs), "value references must be unique"
    for v in md.modelVariables:
        needs_start = v.causality in ("input", "parameter") or v.initial in ("exact", "approx")
        assert (v.start is not None) == needs_start, f"{v.name}: start {v.start!r}"
        if v.causality == "independent":
            assert v.initial is None, f"{v.name}: the independent variable has no initial attribute"


@pytest.mark.parametrize("model", sorted(EXPECTED))
def test_model_description_variables(model, all_fmus):
    """The cart-pole FMUs' variables, the contract users script against."""
    md = all_fmus[model].md
    expected = EXPECTED[model]
    got = {v.name: v for v in md.modelVariables}
    assert sorted(got) == sorted(expected), f"{model}: variable set differs"
    for name, (causality, variability, initial, start) in expected.items():
        v = got[name]
        assert v.type == ("Integer" if name == "mode" else "Real"), name
        assert v.causality == causality, name
        assert v.variability == variability, name
        if initial is not None:
            assert v.initial == initial, name
        if causality == "independent":
            assert v.initial is None, f"{name}: the independent variable has no initial attribute"
            assert (v.unit, v.description) == ("s", "Simulation time (the independent variable)"), name
        if start is None:
            assert v.start is None, f"{name} is calculated and must not have a start value"
        else:
            assert v.start is not None, f"{name} must have a start value"
            assert math.isclose(float(v.start), start, rel_tol=0, abs_tol=1e-15), (name, v.start, start)


def test_model_structure_lists_outputs_and_controller_dependencies(any_fmu):
    md = any_fmu.md
    outputs = {u.variable.name: u for u in md.outputs}
    expected_outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    assert set(outputs) == expected_outputs
    if any_fmu.name == "LqrController":
        deps = {d.name for d in outputs["F"].dependencies}
        assert deps == {"x", "x_dot", "theta", "theta_dot", "x_ref", "time"}, deps


# The value references users rely on: the variables that existed before the start parameters keep
# theirs, and the start parameters come after the highest of them.
FIRST_START_VR = {"InvertedPendulum": 18, "InvertedPendulumLqr": 32}


@pytest.mark.parametrize("model", sorted(FIRST_START_VR))
def test_start_parameters_are_appended_and_described_like_their_state(model, all_fmus):
    md = all_fmus[model].md
    variables = {v.name: v for v in md.modelVariables}
    first = FIRST_START_VR[model]
    older = [v for v in md.modelVariables if not v.name.endswith("_start") and v.name != "time"]
    assert max(v.valueReference for v in older) == first - 1
    for k, state in enumerate(("x", "x_dot", "theta", "theta_dot")):
        p, s = variables[f"{state}_start"], variables[state]
        assert p.valueReference == first + k and md.modelVariables[-5 + k] is p
        assert (p.unit, p.start) == (s.unit, s.start), state
        assert f"setting it sets {state}" in p.description and "last value set wins" in p.description
    # An initial unknown that depends on a state depends on its start parameter as well (both are
    # knowns with initial="exact" in Initialization Mode).
    for unknown in md.initialUnknowns:
        deps = {d.name for d in unknown.dependencies or []}
        for state in ("x", "x_dot", "theta", "theta_dot"):
            assert (state in deps) == (f"{state}_start" in deps), (unknown.variable.name, state)


# The value reference of the independent variable: after every other variable (appended last,
# nothing renumbered).
TIME_VR = {"InvertedPendulum": 22, "LqrController": 25, "InvertedPendulumLqr": 36,
           "SwingUpController": 34, "InvertedPendulumSwingUp": 45}


def test_time_is_appended_last_as_the_one_independent_variable(any_fmu):
    md = any_fmu.md
    independent = [v for v in md.modelVariables if v.causality == "independent"]
    assert [v.name for v in independent] == ["time"]
    assert md.modelVariables[-1] is independent[0]
    assert independent[0].valueReference == max(v.valueReference for v in md.modelVariables[:-1]) + 1


@pytest.mark.parametrize("model", sorted(TIME_VR))
def test_time_keeps_its_value_reference(model, all_fmus):
    (time,) = [v for v in all_fmus[model].md.modelVariables if v.causality == "independent"]
    assert time.valueReference == TIME_VR[model]


def test_default_experiment(any_fmu):
    de = any_fmu.md.defaultExperiment
    assert de is not None
    assert float(de.startTime) < float(de.stopTime)
    assert 0 < float(de.stepSize) <= float(de.stopTime) - float(de.startTime)


@pytest.mark.parametrize("model", sorted(EXPECTED))
def test_the_cart_pole_fmus_default_experiment_is_the_papers(model, all_fmus):
    de = all_fmus[model].md.defaultExperiment
    assert float(de.startTime) == 0.0
    # The paper's 10 s; 20 s for a swing-up from hanging (issue 14).
    assert float(de.stopTime) == (20.0 if "SwingUp" in model else 10.0)
    assert float(de.stepSize) == 0.01


def test_each_fmu_has_its_own_guid(all_fmus):
    guids = {name: f.md.guid for name, f in all_fmus.items()}
    for name, guid in guids.items():
        assert guid and "@GUID@" not in guid, (name, guid)
    assert len(set(guids.values())) == len(MODELS) >= 3, guids


def test_packaged_description_matches_source_of_truth(any_fmu, tmp_path):
    """The XML in the FMU is modelDescription/<Model>.xml with the GUID filled in."""
    src = (REPO_ROOT / "modelDescription" / f"{any_fmu.name}.xml").read_text(encoding="utf-8")
    assert 'guid="@GUID@"' in src
    d = tmp_path / "md"
    d.mkdir()
    (d / "modelDescription.xml").write_text(src.replace("@GUID@", any_fmu.md.guid), encoding="utf-8")
    ref = read_model_description(str(d), validate=False)

    def summary(md):
        return [(v.name, v.valueReference, v.causality, v.variability, v.initial, v.start, v.unit)
                for v in md.modelVariables]

    assert summary(any_fmu.md) == summary(ref)
    assert [(u.variable.name, [d.name for d in (u.dependencies or [])]) for u in any_fmu.md.outputs] == \
           [(u.variable.name, [d.name for d in (u.dependencies or [])]) for u in ref.outputs]


def _zip_entries(path):
    with zipfile.ZipFile(path) as zf:
        return zf.infolist()


def test_zip_layout(any_fmu):
    infos = _zip_entries(any_fmu.path)
    names = [i.orig_filename for i in infos]
    for n in names:
        assert "\\" not in n, f"backslash in zip entry {n!r}"
        assert not n.startswith("/"), f"absolute zip entry {n!r}"
    files = {i.filename for i in infos if not i.is_dir()}
    for required in ("modelDescription.xml",
                     f"binaries/linux64/{any_fmu.md.coSimulation.modelIdentifier}.so",
                     "documentation/index.html"):
        assert required in files, f"{any_fmu.name}: {required} missing from the FMU (has {sorted(files)})"
    assert len(names) == len(set(names)), "duplicate zip entries"
    for i in infos:
        assert i.compress_type in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED), (i.filename, i.compress_type)


def test_zip_has_no_zip64(any_fmu):
    data = Path(any_fmu.path).read_bytes()
    eocd = data.rfind(b"PK\x05\x06")
    assert eocd >= 0, "no end-of-central-directory record"
    assert data[max(0, eocd - 20):eocd - 16] != b"PK\x06\x07", "ZIP64 end-of-central-directory locator present"
    assert b"PK\x06\x06" not in data[max(0, eocd - 200):eocd], "ZIP64 end-of-central-directory record present"
    for i in _zip_entries(any_fmu.path):
        assert i.file_size < 0xFFFFFFFF and i.compress_size < 0xFFFFFFFF and i.header_offset < 0xFFFFFFFF
        extra = i.extra
        pos = 0
        while pos + 4 <= len(extra):
            tag, size = struct.unpack("<HH", extra[pos:pos + 4])
            assert tag != 0x0001, f"ZIP64 extra field in {i.filename}"
            pos += 4 + size
    with zipfile.ZipFile(any_fmu.path) as zf:
        assert zf.testzip() is None, "corrupt zip member"


def test_documentation_mentions_every_variable(any_fmu):
    with zipfile.ZipFile(any_fmu.path) as zf:
        html = zf.read("documentation/index.html").decode("utf-8")
    assert "<html" in html.lower()
    missing = [v.name for v in any_fmu.md.modelVariables if v.name not in html]
    assert not missing, f"documentation/index.html does not mention {missing}"


@pytest.mark.parametrize("name", MODELS)
def test_fmu_exports_all_fmi2_cosimulation_functions(name, all_fmus):
    """fmpy binds every FMI 2.0 function at load time; a missing one would already fail there."""
    from fmpy.fmi2 import FMU2Slave
    f = all_fmus[name]
    slave = FMU2Slave(guid=f.md.guid, unzipDirectory=f.unzipdir, modelIdentifier=name)
    try:
        assert slave.getVersion() == "2.0"
        assert slave.getTypesPlatform() == "default"
    finally:
        slave.freeLibrary()

