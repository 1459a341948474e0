"""Sweeps: the Rust `sweep` command, fmpy run serially and Dask on a LocalCluster classify the same
grid identically; the classifications agree with the paper's examples and with the symmetry of
the physics; a failing run is recorded and the sweep goes on."""

import csv
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "pendulum-fmu"
FMU = ROOT / "target" / "fmu" / "InvertedPendulumLqr.fmu"
DASK_SCRIPT = ROOT / "examples" / "sweep_dask.py"


def sweep(tmp_path, *options, name="sweep.csv"):
    assert CLI.is_file(), f"{CLI} is missing: run `cargo build --release`"
    out = tmp_path / name
    run = subprocess.run([str(CLI), "sweep", *options, "--fmu-dir", str(ROOT / "target" / "fmu"), "--output", str(out)],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    return read(out)


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    k = header.index("outcome")
    return header[:k], [(tuple(float(v) for v in r[:k]), r[k]) for r in rows[1:]]


def load_dask_script():
    spec = importlib.util.spec_from_file_location("sweep_dask", DASK_SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_rust_fmpy_and_dask_classify_a_grid_identically(tmp_path):
    axes, rust = sweep(tmp_path, "--preset", "roa", "--grid", "5")
    assert axes == ["theta", "theta_dot"] and len(rust) == 25
    outcomes = {o for _, o in rust}
    assert outcomes >= {"balanced", "diverged"}, outcomes  # the grid crosses the boundary

    # fmpy, serially, from the same plan.
    plan_path = tmp_path / "plan.json"
    subprocess.run([str(CLI), "sweep", "--preset", "roa", "--grid", "5", "--plan", str(plan_path)], check=True, cwd=ROOT,
                   capture_output=True)
    module = load_dask_script()
    import json
    plan = json.loads(plan_path.read_text())
    plan["fmu"] = str(ROOT / plan["fmu"])
    serial = [(tuple(row[:2]), row[2]) for row in (module.simulate_point(plan, p) for p in plan["points"])]
    assert serial == rust

    # Dask: a LocalCluster with 2 worker processes started by the script itself ...
    out = tmp_path / "dask.csv"
    run = subprocess.run([sys.executable, str(DASK_SCRIPT), "--cli", str(CLI), "--preset", "roa", "--grid", "5",
                          "--workers", "2", "--output", str(out), "--map", str(tmp_path / "dask.svg")],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    assert read(out) == (axes, rust)
    assert (tmp_path / "dask.svg").read_text().count('class="balanced"') == sum(o == "balanced" for _, o in rust)

    # ... and, unchanged, against a scheduler address.
    from dask.distributed import LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        out = tmp_path / "dask_address.csv"
        run = subprocess.run([sys.executable, str(DASK_SCRIPT), "--cli", str(CLI), "--preset", "roa", "--grid", "5",
                              "--scheduler", cluster.scheduler_address, "--output", str(out)],
                             capture_output=True, text=True, cwd=ROOT, timeout=300)
        assert run.returncode == 0, run.stdout + run.stderr
    assert read(out) == (axes, rust)


def test_example_4_is_balanced_and_figure_8_diverges(tmp_path):
    _, example4 = sweep(tmp_path, "--fmu", str(FMU), "--vary", "theta=1:1:1", "--set", "x=-2", "--set", "x_dot=2",
                        "--set", "theta_dot=0", name="example4.csv")
    assert example4 == [((1.0,), "balanced")]
    _, figure8 = sweep(tmp_path, "--fmu", str(FMU), "--vary", "theta=1.5:1.5:1", "--set", "x=0", "--set", "x_dot=0",
                       "--set", "theta_dot=0", name="figure8.csv")
    assert figure8 == [((1.5,), "diverged")]


def test_the_region_of_attraction_is_symmetric_under_w_to_minus_w(tmp_path):
    # With x_ref = 0 and x0 = x_dot0 = 0 the closed loop is odd: the run from -w0 is the mirror
    # image of the run from w0, so its outcome is the same.
    _, runs = sweep(tmp_path, "--preset", "roa", "--grid", "21", "--map", str(tmp_path / "roa.svg"))
    outcome = dict(runs)
    assert len(outcome) == 21 * 21
    for (theta, theta_dot), o in outcome.items():
        assert outcome[(-theta, -theta_dot)] == o, (theta, theta_dot)
    assert outcome[(0.0, 0.0)] == "balanced"
    svg = (tmp_path / "roa.svg").read_text()
    assert "figure 8" in svg and svg.count("<rect class=") == 21 * 21


def test_a_failing_run_is_recorded_and_the_sweep_goes_on(tmp_path):
    # M = -0.5 and M = 0 are invalid (M > 0): those runs fail at initialization; M = 0.5 runs.
    _, runs = sweep(tmp_path, "--fmu", str(FMU), "--vary", "M=-0.5:0.5:3", name="failing.csv")
    assert runs == [((-0.5,), "diverged"), ((0.0,), "diverged"), ((0.5,), "balanced")]


@pytest.mark.parametrize("preset", ["q_theta", "r", "pivot_friction", "cart_friction"])
def test_every_preset_runs(tmp_path, preset):
    axes, runs = sweep(tmp_path, "--preset", preset, "--grid", "3", name=f"{preset}.csv")
    assert axes[0] == "theta" and len(runs) == 9
    # theta0 = 0 is the equilibrium: balanced whatever the weights or frictions.
    assert all(o == "balanced" for (theta, _), o in runs if theta == 0.0)


def test_sampled_control_shrinks_the_region_as_the_communication_step_grows(tmp_path):
    axes, runs = sweep(tmp_path, "--preset", "sampled", "--grid", "13", name="sampled.csv")
    assert axes == ["plant.theta", "H"] and len(runs) == 13 * 13
    steps = sorted({h for (_, h), _ in runs})

    def largest_balanced(h):
        balanced = [theta for (theta, step), o in runs if step == h and o == "balanced"]
        return max(balanced, default=-1.0)

    # The coarsest step keeps less of the region than the finest ...
    assert largest_balanced(steps[-1]) < largest_balanced(steps[0])
    # ... and the finest sampled control has the boundary of the continuous closed loop, within
    # one grid cell (theta_dot0 = 0, x0 = x_dot0 = 0).
    _, continuous = sweep(tmp_path, "--fmu", str(FMU), "--vary", "theta=0:3:13", "--set", "theta_dot=0",
                          "--set", "x=0", "--set", "x_dot=0", name="continuous.csv")
    boundary = max(theta for (theta,), o in continuous if o == "balanced")
    assert abs(largest_balanced(steps[0]) - boundary) <= 3.0 / 12 + 1e-12, (largest_balanced(steps[0]), boundary)


@pytest.mark.parametrize("preset", ["q_theta", "cart_friction"])
def test_balance_away_from_the_equilibrium_matches_scipy(tmp_path, preset):
    """Every point of a 5 x 5 grid, theta0 up to 3 rad: balanced exactly where scipy's continuous
    closed loop (DOP853 on MODEL.md's equations, python-control's gain for the point's weights and
    frictions) ends within the sweep's tolerances (|theta|, |x| < 0.05 at t = 10). The grids have
    no point near that boundary: the closest balanced end is at |x| = 0.029 (cart_friction). The
    reference stops a run once |x|, |x_dot|, |theta| or |theta_dot| passes 1e3 (not balanced)."""
    import numpy as np
    from scipy.integrate import solve_ivp

    from pendulum_ref import lqr_gain, plant_params, rhs

    axes, runs = sweep(tmp_path, "--preset", preset, "--grid", "5", name=f"{preset}.csv")
    assert axes[0] == "theta"
    for (theta, value), outcome in runs:
        setting = {axes[1]: value}
        p = plant_params(**{k: v for k, v in setting.items() if k in ("c", "b")})
        K = lqr_gain(p, q_diag=(1.0, 1.0, setting.get("q_theta", 1.0), 1.0))

        def runaway(_t, w):
            return 1e3 - np.max(np.abs(w))
        runaway.terminal = True
        end = solve_ivp(lambda _t, w: rhs(w, -float(K @ w), p), (0.0, 10.0), [0.0, 0.0, theta, 0.0],
                        method="DOP853", rtol=1e-9, atol=1e-9, events=runaway)
        w = end.y[:, -1]
        balanced = end.t[-1] == 10.0 and abs(w[0]) < 0.05 and abs(w[2]) < 0.05
        assert (outcome == "balanced") == balanced, (preset, theta, value, outcome, end.t[-1], w)
    balanced_away = [theta for (theta, _), o in runs if o == "balanced" and theta > 0.0]
    assert balanced_away and any(o != "balanced" for _, o in runs), runs
