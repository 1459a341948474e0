"""Sweeps: the Rust `sweep` command, fmpy run serially and Dask on a LocalCluster (both engines)
classify the same grid identically; the classifications agree with the paper's examples and with
the symmetry of the physics; a point the FMU refuses is `refused` and the sweep goes on; a user's
mistake is refused before anything runs, with `simulate`'s message."""

import csv
import importlib.util
import json
import math
import re
import runpy
import subprocess
import sys
import types
import xml.etree.ElementTree as ET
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
    """The script's functions, as a module that workers cannot import: Dask ships them by value."""
    return types.SimpleNamespace(**runpy.run_path(str(DASK_SCRIPT), run_name="sweep_dask_under_test"))


def dask_sweep(tmp_path, *options, name="dask.csv"):
    """examples/sweep_dask.py with these options; its CSV's text."""
    out = tmp_path / name
    run = subprocess.run([sys.executable, str(DASK_SCRIPT), "--cli", str(CLI), *options, "--output", str(out)],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    return out


def plan_of(tmp_path, *options):
    plan_path = tmp_path / "plan.json"
    subprocess.run([str(CLI), "sweep", *options, "--plan", str(plan_path)], check=True, cwd=ROOT, capture_output=True)
    plan = json.loads(plan_path.read_text())
    plan["fmu"] = str(ROOT / plan["fmu"])
    return plan


def test_rust_fmpy_and_dask_classify_a_grid_identically(tmp_path):
    axes, rust = sweep(tmp_path, "--preset", "roa", "--grid", "5")
    assert axes == ["theta", "theta_dot"] and len(rust) == 25
    outcomes = {o for _, o in rust}
    assert outcomes >= {"balanced", "diverged"}, outcomes  # the grid crosses the boundary

    # fmpy, serially, from the same plan.
    module = load_dask_script()
    plan = plan_of(tmp_path, "--preset", "roa", "--grid", "5")
    settings = {k: plan[k] for k in ("axes", "fixed", "stop_time", "step", "tol_theta", "tol_x", "x_ref")}
    serial = [(tuple(row[:2]), row[2]) for row in (module.fmpy_run(plan["fmu"], settings, p) for p in plan["points"])]
    assert serial == rust

    # Dask: a LocalCluster with 2 worker processes started by the script itself, the native
    # engine (our sweep binary on chunks: the very CSV of the Rust sweep) ...
    out = dask_sweep(tmp_path, "--preset", "roa", "--grid", "5", "--workers", "2", "--chunk", "7",
                     "--map", str(tmp_path / "dask.svg"))
    assert out.read_text() == (tmp_path / "sweep.csv").read_text()
    assert (tmp_path / "dask.svg").read_text().count('class="balanced"') == sum(o == "balanced" for _, o in rust)
    # ... the fmpy engine ...
    out = dask_sweep(tmp_path, "--preset", "roa", "--grid", "5", "--engine", "fmpy", name="dask_fmpy.csv")
    assert read(out) == (axes, rust)

    # ... and, unchanged, against a scheduler address.
    from dask.distributed import LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        out = dask_sweep(tmp_path, "--preset", "roa", "--grid", "5", "--scheduler", cluster.scheduler_address,
                         name="dask_address.csv")
    assert read(out) == (axes, rust)


def newest_glibc_by_objdump(binary):
    dump = subprocess.run(["objdump", "-p", str(binary)], check=True, capture_output=True, text=True).stdout
    references = dump.split("Version References:", 1)[1]
    return max(tuple(int(p) for p in v.split(".")[:2]) for v in re.findall(r"GLIBC_([0-9.]+)", references))


def test_dask_workers_can_get_a_cli_for_glibc_2_17_and_a_newer_one_is_named(tmp_path):
    build = subprocess.run(["bash", str(ROOT / "scripts" / "build-fmu-library.sh"), "linux64-cli"],
                           capture_output=True, text=True, timeout=1800)
    assert build.returncode == 0, build.stderr
    portable = Path(build.stdout.strip().splitlines()[-1])
    assert newest_glibc_by_objdump(portable) <= (2, 17)
    module = load_dask_script()
    for binary in (portable, CLI):
        assert module.glibc_needed(binary) == newest_glibc_by_objdump(binary), binary
    axes, rust = sweep(tmp_path, "--preset", "roa", "--grid", "3")
    for binary, name in ((portable, "portable.csv"), (CLI, "native.csv")):
        out = tmp_path / name
        run = subprocess.run([sys.executable, str(DASK_SCRIPT), "--cli", str(binary), "--preset", "roa", "--grid", "3",
                              "--workers", "1", "--output", str(out)], capture_output=True, text=True, cwd=ROOT,
                             timeout=300)
        assert run.returncode == 0, run.stdout + run.stderr
        assert out.read_text() == (tmp_path / "sweep.csv").read_text()
        needed = newest_glibc_by_objdump(binary)
        warned = f"warning: {binary} needs glibc {needed[0]}.{needed[1]} or newer on every worker" in run.stderr
        assert warned == (needed > (2, 17)), run.stderr
        assert ("linux64-cli" in run.stderr) == warned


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


def test_the_fmpy_engine_classifies_a_random_sample_of_the_region_as_the_rust_sweep(tmp_path):
    options = ["--preset", "roa", "--samples", "30", "--seed", "7"]
    axes, rust = sweep(tmp_path, *options)
    assert {o for _, o in rust} >= {"balanced", "diverged"}
    fmpy = dask_sweep(tmp_path, *options, "--workers", "2", "--engine", "fmpy", name="sample_fmpy.csv")
    assert read(fmpy) == (axes, rust)


def messages(path):
    with open(path, newline="") as f:
        return [row["message"] for row in csv.DictReader(f)]


def test_a_point_the_fmu_refuses_is_refused_with_its_message_in_every_engine(tmp_path):
    # M = -0.5 and M = 0 are invalid (M > 0): the FMU refuses them at initialization; M = 0.5 runs.
    options = ["--fmu", str(FMU), "--vary", "M=-0.5:0.5:3"]
    expected = [((-0.5,), "refused"), ((0.0,), "refused"), ((0.5,), "balanced")]
    assert sweep(tmp_path, *options, name="failing.csv")[1] == expected
    rust = messages(tmp_path / "failing.csv")
    assert all("M > 0" in m for m in rust[:2]) and rust[2] == "", rust
    native = dask_sweep(tmp_path, *options, "--workers", "1", name="failing_native.csv")
    assert native.read_text() == (tmp_path / "failing.csv").read_text()
    fmpy = dask_sweep(tmp_path, *options, "--workers", "1", "--engine", "fmpy", name="failing_fmpy.csv")
    assert read(fmpy)[1] == expected
    assert all("M > 0" in m for m in messages(fmpy)[:2]), messages(fmpy)


# A user's mistake, and the command `simulate` refuses it with (None: simulate has no such option).
MISTAKES = [
    (["--vary", "M=0:1:3", "--set", "r=-5"], ["--set", "r=-5"]),
    (["--vary", "M=0:1:3", "--step", "0"], ["--step", "0"]),
    (["--vary", "M=0:1:3", "--stop-time=-1"], ["--stop-time=-1"]),
    (["--vary", "M=0:1:3", "--stop-time", "-1"], ["--stop-time=-1"]),
    (["--vary", "M=0:1:3", "--set", "nothing=1"], ["--set", "nothing=1"]),
    (["--vary", "M=1:2:3", "--map", "map.svg"], None),
    (["--preset", "roa", "--grid", "0"], None),
]


@pytest.mark.parametrize("mistake,as_simulate", MISTAKES, ids=lambda m: " ".join(m or []))
def test_a_users_mistake_is_refused_before_running_in_both_engines(tmp_path, mistake, as_simulate):
    fmu = [] if "--preset" in mistake else ["--fmu", str(FMU)]
    out = tmp_path / "never.csv"
    run = subprocess.run([str(CLI), "sweep", *fmu, *mistake, "--output", str(out)], capture_output=True, text=True,
                         cwd=tmp_path, timeout=60)
    assert run.returncode == 1 and run.stderr.startswith("error: ") and run.stdout == "", run
    assert not out.exists()
    if as_simulate is not None:
        simulate = subprocess.run([str(CLI), "simulate", str(FMU), *as_simulate], capture_output=True, text=True,
                                  timeout=60)
        assert (simulate.returncode, simulate.stderr) == (1, run.stderr)
    dask = subprocess.run([sys.executable, str(DASK_SCRIPT), "--cli", str(CLI), *fmu, *mistake, "--output", str(out)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert (dask.returncode, dask.stderr) == (1, run.stderr)
    assert not out.exists()


def test_the_dask_script_without_options_says_how_to_use_it():
    run = subprocess.run([sys.executable, str(DASK_SCRIPT)], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert run.returncode == 1, run
    assert run.stderr.startswith("usage: ") and "error: say what to sweep: --preset NAME" in run.stderr
    assert "Traceback" not in run.stderr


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


# The maps of the README and what it says of them: its `sweep ... --readme README.md` commands, run
# again on a copy of the README into a temporary folder, must reproduce both.
SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def fresh_maps(tmp_path_factory):
    d = tmp_path_factory.mktemp("maps")
    readme = (ROOT / "README.md").read_text()
    (d / "README.md").write_text(readme)
    commands = re.findall(r"^cargo run --release -- (sweep .*--readme README\.md)", readme, re.M)
    assert len(commands) == 4, commands
    for command in commands:
        args = command.split("#")[0].replace("docs/", f"{d}/").replace("README.md", str(d / "README.md")).split()
        run = subprocess.run([str(CLI), *args, "--fmu-dir", str(ROOT / "target" / "fmu"), "--output", str(d / "sweep.csv")],
                             capture_output=True, text=True, cwd=ROOT, timeout=300)
        assert run.returncode == 0, run.stdout + run.stderr
    return d


def test_readme_sweep_numbers_are_those_of_a_fresh_run(fresh_maps):
    committed = (ROOT / "README.md").read_text()
    assert sorted(re.findall(r"^<!-- sweep:(\w+) -->$", committed, re.M)) == ["roa", "roa_wide", "sampled", "swing_up"]
    assert (fresh_maps / "README.md").read_text() == committed, \
        "the README's sweep numbers are stale: run its `sweep ... --readme README.md` commands"


def test_the_swing_up_balances_at_least_99_percent_of_every_start():
    """Issue 14: the README's swing_up block (checked against a fresh run above) over theta0 in
    [-pi, pi] x theta_dot0 in [-10, 10], 20 s."""
    block = re.search(r"<!-- sweep:swing_up -->\n(.*?)<!-- /sweep:swing_up -->", (ROOT / "README.md").read_text(), re.S)
    balanced, total = re.search(r"(\d+) \([\d.]+ %\) are balanced", block[1])[1], 41 * 41
    assert int(balanced) >= 0.99 * total, block[1]


def test_upright_after_a_full_turn_is_balanced(tmp_path):
    """The classification wraps the angle: the swing-up balances at theta = 2 pi from a start one
    turn on (it wraps the angle too; the LQR alone does not, and unwinds or diverges), both from
    inside the catch angle and from far out."""
    swing_up = ROOT / "target" / "fmu" / "InvertedPendulumSwingUp.fmu"
    for theta in (2 * math.pi + 0.2, 2 * math.pi + 2):
        _, runs = sweep(tmp_path, "--fmu", str(swing_up), "--vary", f"theta={theta}:{theta}:1", "--stop-time", "20",
                        name="turn.csv")
        assert [o for _, o in runs] == ["balanced"], (theta, runs)
        with open(tmp_path / "turn.csv") as f:
            theta_end = float(next(csv.DictReader(f))["theta_end"])
        # Upright a whole number of turns on (2 pi, or 4 pi after swinging over): the state itself
        # is not wrapped.
        turns = round(theta_end / (2 * math.pi))
        assert turns >= 1 and abs(theta_end - 2 * math.pi * turns) < 0.05, theta_end


@pytest.mark.parametrize("name", ["roa", "sampled", "swing_up", "roa_wide"])
def test_docs_maps_are_those_of_a_fresh_run(fresh_maps, name):
    assert (ROOT / "docs" / f"{name}.svg").read_text() == (fresh_maps / f"{name}.svg").read_text(), \
        f"docs/{name}.svg is stale: run the README's `sweep --preset {name}` command"


@pytest.mark.parametrize("name", ["roa", "sampled"])
def test_maps_have_labelled_ticks_named_axes_and_their_title_inside(fresh_maps, name):
    root = ET.parse(fresh_maps / f"{name}.svg").getroot()
    texts = lambda cls: [t for t in root.iter(f"{SVG}text") if t.get("class") == cls]
    assert len(texts("xtick")) >= 4 and len(texts("ytick")) >= 4, name
    labels = [t.text for t in texts("xlabel") + texts("ylabel")]
    assert labels == {"roa": ["theta0 (rad)", "theta_dot0 (rad/s)"], "sampled": ["theta0 (rad)", "H (s)"]}[name]
    width = float(root.get("width"))
    [title] = texts("title")
    extent = 0.6 * float(title.get("font-size")) * len(title.text)
    assert title.get("text-anchor") == "middle"
    assert 0 <= float(title.get("x")) - extent / 2 and float(title.get("x")) + extent / 2 <= width, title.text


@pytest.mark.parametrize("preset", ["q_theta", "cart_friction"])
def test_balance_away_from_the_equilibrium_matches_scipy(tmp_path, preset):
    """Every point of a 5 x 5 grid, theta0 up to 3 rad: balanced exactly where scipy's continuous
    closed loop (DOP853 on docs/model.md's equations, python-control's gain for the point's weights and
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
