"""The swing-up FMUs against an independent implementation of the law (swing_up_ref.py, numpy and
scipy only): Co-Simulation under the same scheme, Model Exchange with CVode against an
event-located solution, and the targets of issue 14."""

from ctypes import c_double

import numpy as np
import pytest
from fmpy import simulate_fmu

import swing_up_ref as ref
from fmu_helpers import Instance

STATE = ("x", "x_dot", "theta", "theta_dot")
HANGING = [0.0, 0.0, np.pi, 0.0]
FIGURE_8 = [0.0, 0.0, 1.5, 0.0]
# The catch time of a run with substeps of 1 ms is a substep's end: the FMU and the reference
# agree on it exactly (the trajectories agree to 1e-13); a looser comparison would hide a scheme
# that updates the discrete part elsewhere (holding F over a step moves the catch by ~1.2 s).
CATCH_TOLERANCE = 1e-9


def run_cs(fmu, w0, stop=20.0, dt=0.001, **start):
    starts = {f"{n}_start": v for n, v in zip(STATE, w0)}
    return simulate_fmu(fmu.path, stop_time=stop, output_interval=dt, start_values={**starts, **start},
                        output=[*STATE, "F", "mode", "E_swing"])


@pytest.fixture(scope="module", params=["hanging", "figure 8"])
def case(request, swing_up_fmu):
    w0 = HANGING if request.param == "hanging" else FIGURE_8
    t, w, mode, force = ref.cosim(w0, 20.0)
    return request.param, run_cs(swing_up_fmu, w0), (t, w, mode, force)


def catch_time(t, mode):
    return float(t[np.argmax(np.asarray(mode) == 1)])


def test_co_simulation_follows_the_reference(case):
    name, r, (t, w, mode, force) = case
    assert np.allclose(r["time"], t, atol=1e-12)
    for k, state in enumerate(STATE):
        assert np.max(np.abs(r[state] - w[:, k])) < 1e-9, f"{name}: {state}"
    assert np.max(np.abs(r["F"] - force)) < 1e-9, name
    assert np.array_equal(r["mode"], mode), name
    assert abs(catch_time(r["time"], r["mode"]) - catch_time(t, mode)) < CATCH_TOLERANCE


def test_one_switch_and_none_back_within_the_force_limit(case):
    name, r, _ = case
    switches = np.flatnonzero(np.diff(r["mode"]))
    assert len(switches) == 1 and r["mode"][-1] == 1, f"{name}: mode switches at {r['time'][switches + 1]}"
    assert r["mode"][0] == 0
    assert np.max(np.abs(r["F"])) <= 10.0


def test_the_energy_rises_to_the_upright_value_before_the_catch(case):
    name, r, _ = case
    i = int(np.argmax(r["mode"] == 1))
    energy = r["E_swing"][:i + 1]
    independent = ref.swing_energy(r["theta"][:i + 1], r["theta_dot"][:i + 1])
    assert np.max(np.abs(energy - independent)) < 1e-12
    # Hanging at rest it is -2 m g l = -1.2 J; at the catch within 3 % of that from upright, and on
    # the way it never falls by more than 1e-5 J (the centring terms take a little back).
    assert abs(energy[-1]) < 0.03 * 1.2, f"{name}: E_swing = {energy[-1]} at the catch"
    assert np.max(np.maximum.accumulate(energy) - energy) < 1e-5, name


def test_the_targets_hold(case):
    """Balanced (wrapped |theta| and |x - x_ref| below 0.01 from some time on) by 15 s from
    hanging; balanced from figure 8's start."""
    name, r, _ = case
    settled = ref.balanced_from(r["time"], r["x"], r["theta"])
    assert settled is not None and settled < 15.0, f"{name}: settled from {settled}"


def test_model_exchange_matches_the_event_located_solution(swing_up_fmu):
    """CVode with fmpy's event handling against solve_ivp with the same three event indicators:
    the catch time and the states before it (the swing amplifies differences: compared with the
    measured 3e-4 rad at rtol = 1e-8 and a margin of 10)."""
    r = simulate_fmu(swing_up_fmu.path, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8,
                     stop_time=20.0, output_interval=0.01, output=[*STATE, "mode", "F"])
    at, events = ref.event_located(HANGING, 20.0)
    catches = [t for t, mode in events if mode == 1]
    assert len(catches) == 1
    assert abs(catch_time(r["time"], r["mode"]) - catches[0]) < 1e-4
    before = r["time"] < 5.0
    w = at(r["time"][before])
    for k, state in enumerate(STATE[:3]):
        assert np.max(np.abs(r[state][before] - w[:, k])) < 3e-3, state
    assert len(np.flatnonzero(np.diff(r["mode"]))) == 1
    assert ref.balanced_from(r["time"], r["x"], r["theta"]) < 15.0
    assert np.max(np.abs(r["F"])) <= 10.0


@pytest.mark.parametrize("model", ["InvertedPendulumSwingUp", "SwingUpController"])
def test_event_indicators_are_the_declared_variables(all_fmus, model):
    """fmi2GetEventIndicators gives the local indicator_* variables, which are the reference's
    |wrap(theta)| - theta_catch, |wrap(theta)| - theta_release and theta_dot cos(theta)."""
    fmu = all_fmus[model]
    names = ("indicator_catch", "indicator_release", "indicator_pump")
    w = [0.2, -0.1, 2 * np.pi + 0.45, 1.3]
    values = dict(zip(STATE, w)) if model == "SwingUpController" else {f"{n}_start": v for n, v in zip(STATE, w)}
    with Instance(fmu, model_exchange=True) as p:
        p.initialize(**values)
        p.slave.newDiscreteStates()
        p.slave.enterContinuousTimeMode()
        z = (c_double * 3)()
        p.slave.getEventIndicators(z, 3)
        z = list(z)
        assert z == p.get(*names)
        expected = [abs(ref.wrap(w[2])) - 0.3, abs(ref.wrap(w[2])) - 0.6, w[3] * np.cos(w[2])]
        assert np.allclose(z, expected, rtol=0, atol=1e-14)
        assert p.slave.getInteger([p.vr["mode"]])[0] == 0


def test_the_controller_co_simulated_through_fmpy_comes_up(swing_up_controller_fmu, plant_fmu):
    """SwingUpController + InvertedPendulum stepped Gauss-Seidel at H = 1 ms (controller first:
    a zero-order hold without delay) from hanging: caught once, balanced by 15 s."""
    H, n = 0.001, 20000
    with Instance(plant_fmu, instance_name="plant") as plant, \
            Instance(swing_up_controller_fmu, instance_name="controller") as controller:
        plant.initialize(stop_time=H * n, theta_start=np.pi)
        controller.initialize(stop_time=H * n)
        t, xs, thetas, modes = [], [], [], []
        for i in range(n):
            w = plant.get(*STATE)
            controller.set(**dict(zip(STATE, w)))
            controller.step(i * H, H)
            plant.set(F=controller.get1("F"))
            plant.step(i * H, H)
            t.append((i + 1) * H)
            w = plant.get(*STATE)
            xs.append(w[0])
            thetas.append(w[2])
            modes.append(controller.slave.getInteger([controller.vr["mode"]])[0])
    assert len(np.flatnonzero(np.diff(modes))) == 1
    assert ref.balanced_from(np.array(t), xs, thetas) < 15.0


def test_the_readme_numbers_are_the_reference_s(case, repo_root):
    """The README's swing-up block (written by `figures`, whose fresh run test_figures.py
    compares with it) states the catch time, the cart's largest excursion, the largest force and
    the settle time that the independent reference computes, to the printed digits."""
    import re
    name, _, (t, w, mode, force) = case
    readme = (repo_root / "README.md").read_text()
    block = re.search(r"<!-- figures:swing_up -->\n(.*?)<!-- /figures:swing_up -->", readme, re.S)[1]
    start = "hanging at rest" if name == "hanging" else "figure 8's start"
    sentence = " ".join(block.split()).split("From ")[1 if name == "hanging" else 2]
    assert sentence.startswith(start), sentence
    caught, x_max, f_max, settled = (float(v) for v in re.search(
        r"caught at t = ([\d.]+) s .*\|x\| = ([\d.]+) m, \|F\| <= ([\d.]+) N .* from t = ([\d.]+) s on", sentence).groups())
    assert caught == round(catch_time(t, mode), 3)
    assert x_max == round(np.max(np.abs(w[:, 0])), 3)
    assert f_max == round(np.max(np.abs(force)), 2)
    assert settled == round(ref.balanced_from(t, w[:, 0], w[:, 2]), 3)


def test_our_master_co_simulates_the_controller_and_the_plant_at_1_ms(tmp_path, repo_root):
    """`simulate` with the two FMUs connected (Gauss-Seidel in the order given: controller first)
    at H = 1 ms from hanging: one switch, balanced by 15 s."""
    import csv
    import subprocess
    fmus = repo_root / "target" / "fmu"
    out = tmp_path / "master.csv"
    connect = [a for s in STATE for a in ("--connect", f"plant.{s}=controller.{s}")]
    run = subprocess.run([str(repo_root / "target" / "release" / "pendulum-fmu"), "simulate",
                          f"controller={fmus / 'SwingUpController.fmu'}", f"plant={fmus / 'InvertedPendulum.fmu'}",
                          *connect, "--connect", "controller.F=plant.F", "--set", f"plant.theta={np.pi!r}",
                          "--set", f"controller.theta={np.pi!r}", "--step", "0.001", "--stop-time", "20",
                          "--output", str(out)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    with open(out) as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time"]) for r in rows])
    mode = np.array([float(r["controller.mode"]) for r in rows])
    x, theta = (np.array([float(r[f"plant.{n}"]) for r in rows]) for n in ("x", "theta"))
    assert len(np.flatnonzero(np.diff(mode))) == 1
    assert ref.balanced_from(t, x, theta) < 15.0


def test_libcosim_co_simulates_the_controller_and_the_plant_at_1_ms(repo_root):
    """libcosim (Jacobi: the force one step late) at H = 1 ms from hanging: balanced at 20 s and
    from before 15 s."""
    import json
    import subprocess
    import sys
    helper = repo_root / "tests" / "python" / "libcosim_run.py"
    run = subprocess.run([sys.executable, str(helper), "swing", str(repo_root / "target" / "fmu"), "0.001", "20"],
                         capture_output=True, text=True, timeout=300, cwd=repo_root)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    r = json.loads(run.stdout.strip().splitlines()[-1])
    assert len(r["time"]) == 20000
    assert ref.balanced_from(np.array(r["time"]), r["x"], r["theta"]) < 15.0


def test_the_readme_states_the_largest_communication_step_of_each_order(repo_root):
    """examples/swing_up_sampled.py's sweep over H, run again: the README's block is its text."""
    import importlib.util
    import re
    spec = importlib.util.spec_from_file_location("swing_up_sampled", repo_root / "examples" / "swing_up_sampled.py")
    sampled = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sampled)
    results = sampled.sweep(repo_root / "target" / "fmu")
    readme = (repo_root / "README.md").read_text()
    assert sampled.rewrite(readme, sampled.block(results)) == readme, \
        "stale: run `.venv/bin/python examples/swing_up_sampled.py --readme README.md`"
    # A zero-order hold without delay tolerates a longer step than one with a step's delay.
    largest = {order: max(h for h, ok, _, _ in rows if ok) for order, rows in results.items()}
    assert largest["Gauss-Seidel"] > largest["Jacobi"] >= 1
    assert re.search(r"<!-- swing_up_sampled -->", readme)
