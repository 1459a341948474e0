"""The model descriptions and documentation pages as a Modelica tool and its user read them:
DefaultExperiment's tolerance, parameter bounds, display units, nominals, the generation date,
no build-system comments, an honest description of each interface, and a page that names the
paper and every parameter rule (issue 15, items 4, 12 and 13)."""

import ctypes
import html
import os
import re
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from datetime import datetime, timezone

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_helpers import REPO_ROOT, Instance

DEG_PER_RAD = 57.29577951308232


def packaged_xml(fmu):
    with zipfile.ZipFile(fmu.path) as zf:
        return zf.read("modelDescription.xml").decode("utf-8")


def index_html(fmu):
    with zipfile.ZipFile(fmu.path) as zf:
        return zf.read("documentation/index.html").decode("utf-8")


def exclusive_min(root):
    names = []
    for tool in root.findall("VendorAnnotations/Tool"):
        if tool.get("name") == "pendulum-fmu":
            for e in tool.findall("ExclusiveMin"):
                names += e.get("variables").split()
    return names


def max_theta_difference(fmu, **me_options):
    cs = simulate_fmu(fmu.path, fmi_type="CoSimulation", output=["theta"])
    me = simulate_fmu(fmu.path, fmi_type="ModelExchange", output=["theta"], **me_options)
    return np.max(np.abs(np.interp(cs["time"], me["time"], me["theta"]) - cs["theta"])), cs, me


@pytest.mark.parametrize("name", ["InvertedPendulum", "InvertedPendulumLqr"])
def test_the_default_tolerance_makes_model_exchange_agree_with_co_simulation(all_fmus, name):
    """fmpy simulates Model Exchange at DefaultExperiment's tolerance when given none. Without one
    it took 1e-5 and ended the plant's open-loop swing at theta(10) = 0.400 against
    Co-Simulation's 0.275 (0.54 rad apart on the way). Co-Simulation is RK2 at h = 1 ms, whose own
    error on that swing is about 1.3e-3 rad: the declared tolerance is the loosest power of ten
    that keeps Model Exchange within 0.01 rad of it, all the way."""
    fmu = all_fmus[name]
    tolerance = fmu.md.defaultExperiment.tolerance
    assert tolerance is not None, f"{name}: DefaultExperiment has no tolerance"
    tolerance = float(tolerance)
    gap, cs, me = max_theta_difference(fmu)
    assert gap < 0.01, f"{name}: Model Exchange at the default tolerance is {gap:.3g} rad from Co-Simulation"
    if name == "InvertedPendulum":
        # The swing is what needs the tolerance: ten times looser does not agree.
        looser, _, _ = max_theta_difference(fmu, relative_tolerance=10 * tolerance)
        assert looser > 0.01, f"{10 * tolerance:g} would do too ({looser:.3g} rad): loosen the default"
        assert abs(me["theta"][-1] - cs["theta"][-1]) < 0.005


def test_the_cross_check_options_use_the_default_tolerance(any_fmu):
    opt = (os.path.dirname(any_fmu.path) + f"/{any_fmu.name}_ref.opt")
    options = dict(line.split(", ") for line in open(opt).read().splitlines())
    assert float(options["RelTol"]) == float(any_fmu.md.defaultExperiment.tolerance)


def test_angles_display_in_degrees(any_fmu):
    root = ET.fromstring(packaged_xml(any_fmu))
    units = {u.get("name"): u for u in root.findall("UnitDefinitions/Unit")}
    for unit, display in (("rad", "deg"), ("rad/s", "deg/s")):
        shown = {d.get("name"): float(d.get("factor")) for d in units[unit].findall("DisplayUnit")}
        assert shown == {display: DEG_PER_RAD}, (unit, shown)
    for v in any_fmu.md.modelVariables:
        if v.name in ("theta", "theta_dot", "theta_start", "theta_dot_start"):
            assert v.displayUnit == {"rad": "deg", "rad/s": "deg/s"}[v.unit], v.name
        if v.displayUnit:
            assert v.displayUnit in {d.get("name") for d in units[v.unit].findall("DisplayUnit")}


def test_the_state_nominals_agree_with_fmi2GetNominalsOfContinuousStates(any_fmu):
    states = [d.variable.derivative for d in any_fmu.md.derivatives]
    if not states:
        # The controller has no continuous state: nothing declares a nominal for one.
        assert not [v.name for v in any_fmu.md.modelVariables if v.nominal is not None]
        return
    declared = [float(s.nominal) if s.nominal is not None else 1.0 for s in states]
    assert any(s.nominal is not None for s in states), "no state declares its nominal"
    with Instance(any_fmu, model_exchange=True) as fmu:
        nominals = (ctypes.c_double * len(states))()
        fmu.slave.getNominalsOfContinuousStates(nominals, len(states))
        assert list(nominals) == declared


def expected_date():
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch is None:
        epoch = subprocess.run(["git", "-C", str(REPO_ROOT), "log", "-1", "--format=%ct"],
                               capture_output=True, text=True, check=True).stdout.strip()
    return datetime.fromtimestamp(int(epoch), tz=timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def test_the_generation_date_is_utc_and_reproducible(any_fmu):
    """The date is the commit's (or SOURCE_DATE_EPOCH's), so two builds of the same sources give
    the same bytes; never the clock's."""
    date = any_fmu.md.generationDateAndTime
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", date or ""), date
    assert date == expected_date()


def test_the_shipped_description_has_no_comments_and_no_placeholder(any_fmu):
    xml = packaged_xml(any_fmu)
    assert "<!--" not in xml and "-->" not in xml
    assert "@" not in xml
    source = (REPO_ROOT / "modelDescription" / f"{any_fmu.name}.xml").read_text(encoding="utf-8")
    assert "<!--" in source  # the source keeps its notes


def test_only_co_simulation_is_said_to_integrate_by_rk2(any_fmu):
    text = any_fmu.md.description
    if "RK2" in text:
        assert "Co-Simulation integrates it with fixed-step explicit midpoint RK2" in text, text
        assert "in Model Exchange the importer's solver does" in text, text


def rule_of(v, exclusive):
    if v.min is None:
        return None
    return f"{v.name} {'>' if v.name in exclusive else '>='} {float(v.min):g}"


def test_every_parameter_with_a_rule_declares_its_bounds(any_fmu):
    """The rules tests/fmi_parameter_rules.rs proves the FMU enforces: the physical parameters,
    the weights and the steps are bounded, the start values are free."""
    exclusive = exclusive_min(ET.fromstring(packaged_xml(any_fmu)))
    params = {v.name: v for v in any_fmu.md.modelVariables if v.causality == "parameter"}
    bounded = {n for n, v in params.items() if v.min is not None}
    ruled = {"M", "m", "l", "I", "g", "c", "b", "h", "q_x", "q_x_dot", "q_theta", "q_theta_dot",
             "r", "horizon", "terminal_weight", "h_riccati"}
    assert ruled & set(params) <= bounded, ruled & set(params) - bounded
    assert not {n for n in bounded if n.endswith("_start")}  # start values are free
    assert {"M", "m", "l"} <= set(exclusive) <= bounded
    for name in ("I", "c", "b"):
        assert name not in exclusive  # 0 is allowed: D > 0 still holds


def test_the_documentation_names_the_paper_and_every_parameter_rule(any_fmu):
    page = index_html(any_fmu)
    text = html.unescape(re.sub(r"<[^>]+>", "", page))
    text = " ".join(text.split())
    for part in ("Xingzhou Chen", "Modeling and Controlling of an Inverted Pendulum System with Simulation",
                 "The Hong Kong University of Science and Technology", "2021"):
        assert part in text, part
    assert "/work" not in page and "seed" not in page and ".md" not in page
    exclusive = exclusive_min(ET.fromstring(packaged_xml(any_fmu)))
    rules = [rule_of(v, exclusive) for v in any_fmu.md.modelVariables]
    rules = [r for r in rules if r]
    assert rules
    for rule in rules:
        assert rule in text, f"the page does not list {rule}"
    assert "inclusive" in text and "ExclusiveMin" in text


def test_the_documentation_is_styled_inline(any_fmu):
    page = index_html(any_fmu)
    assert re.search(r"<head>.*<style>.+</style>.*</head>", page, re.S), "no inline <style>"
    assert "<link" not in page and "stylesheet" not in page
