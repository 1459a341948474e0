"""Our Rust co-simulation master (`pendulum-fmu simulate`) against fmpy, an importer nobody here
wrote: for the same FMU, start values and communication step, the master's CSV must equal fmpy's
result (fmpy.simulate_fmu, or an FMU2Slave loop for the plant + controller system) to 1e-12.
Plus the master's error paths: a clear message and a non-zero exit, never a crash."""

import csv
import re
import subprocess
import zipfile

import numpy as np
import pytest

from fmu_helpers import REPO_ROOT, Instance, simulate

MASTER = REPO_ROOT / "target" / "release" / "pendulum-fmu"
TOL = 1e-12
STATE = ("x", "x_dot", "theta", "theta_dot")


def master(*args, check=True):
    if not MASTER.is_file():
        pytest.fail(f"{MASTER} is missing: build it with `cargo build --release`", pytrace=False)
    run = subprocess.run([str(MASTER), *map(str, args)], capture_output=True, text=True, timeout=120)
    if check:
        assert run.returncode == 0, run.stderr
    return run


def read_csv(path):
    """(header names, {name: column}) of a CSV in the cross-check format."""
    with open(path, newline="") as f:
        header = next(csv.reader(f))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return header, {name: data[:, j] for j, name in enumerate(header)}


def raw_header(path):
    with open(path) as f:
        return f.readline().rstrip("\n")


def max_diff(ours, reference, names):
    assert len(ours["time"]) == len(reference["time"]), (len(ours["time"]), len(reference["time"]))
    return max(float(np.max(np.abs(np.asarray(ours[n]) - np.asarray(reference[n])))) for n in names)


CASES = {
    "InvertedPendulum": {"theta": 0.3, "c": 0.05, "F": 0.2},
    "LqrController": {"x": 0.1, "theta": 0.2, "q_x": 2.0, "r": 0.5},
    "InvertedPendulumLqr": {"x": 0.0, "x_dot": 0.0, "theta": 0.5},
}


@pytest.mark.parametrize("model", list(CASES))
def test_master_matches_fmpy_for_each_fmu(model, all_fmus, tmp_path):
    fmu = all_fmus[model]
    start = CASES[model]
    out = tmp_path / "master.csv"
    sets = [a for name, value in start.items() for a in ("--set", f"{name}={value!r}")]
    master("simulate", fmu.path, *sets, "--stop-time", 3, "--step", 0.01, "--output", out)
    reference = simulate(fmu, start_values=start, stop_time=3.0, output_interval=0.01)
    outputs = [v.name for v in fmu.md.modelVariables if v.causality == "output"]
    # Cross-check format: "time" first, then the outputs, quoted exactly as in the model description.
    assert raw_header(out) == ",".join(f'"{n}"' for n in ["time"] + outputs)
    header, ours = read_csv(out)
    assert header == list(reference.dtype.names)
    assert np.array_equal(ours["time"], reference["time"])
    assert max_diff(ours, reference, outputs) <= TOL


def fmpy_gauss_seidel(plant_fmu, controller_fmu, start, stop, H):
    """The plant + controller with fmpy's FMU2Slave: controller stepped first, then the plant with
    the controller's F held over the step; the time grid t_i = i H as the master computes it."""
    rows = []
    with Instance(plant_fmu, "plant") as plant, Instance(controller_fmu, "controller") as ctrl:
        plant.initialize(0.0, stop, **start)
        ctrl.initialize(0.0, stop, **dict(zip(STATE, plant.get(*STATE))))

        def record(t):
            rows.append([t, *ctrl.get("F", "K_x", "K_x_dot", "K_theta", "K_theta_dot"),
                         *plant.get(*STATE, "E")])

        record(0.0)
        n = round(stop / H)
        for i in range(n):
            t, t_next = i * H, (i + 1) * H
            ctrl.set(**dict(zip(STATE, plant.get(*STATE))))
            ctrl.step(t, t_next - t)
            plant.set(F=ctrl.get1("F"))
            plant.step(t, t_next - t)
            record(t_next)
    names = ["time", "controller.F", "controller.K_x", "controller.K_x_dot", "controller.K_theta",
             "controller.K_theta_dot"] + [f"plant.{n}" for n in (*STATE, "E")]
    return names, {name: np.array(rows)[:, j] for j, name in enumerate(names)}


@pytest.mark.parametrize("H", [0.05, 0.01])
def test_master_system_matches_an_fmpy_gauss_seidel_loop(plant_fmu, controller_fmu, tmp_path, H):
    out = tmp_path / "system.csv"
    master("simulate", "--system", "pendulum-lqr", "--fmu-dir", REPO_ROOT / "target" / "fmu",
           "--set", "plant.x=-2", "--set", "plant.x_dot=2", "--set", "plant.theta=1",
           "--stop-time", 10, "--step", H, "--output", out)
    names, reference = fmpy_gauss_seidel(plant_fmu, controller_fmu,
                                         {"x": -2.0, "x_dot": 2.0, "theta": 1.0}, 10.0, H)
    header, ours = read_csv(out)
    assert header == names
    assert max_diff(ours, reference, names) <= TOL
    # And it balances example 4 (docs/model.md).
    assert abs(ours["plant.theta"][-1]) < 1e-2 and abs(ours["plant.x"][-1]) < 5e-2


def test_master_input_file_matches_fmpy_input_signal(closed_loop_fmu, tmp_path):
    # A step of the disturbance force at t = 1 s (a time given twice), then a ramp of x_ref.
    signal = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 0.5, 0.0), (2.0, 0.5, 0.0), (4.0, 0.5, 1.0)]
    path = tmp_path / "in.csv"
    path.write_text('"time","F_disturbance","x_ref"\n' + "".join(f"{t},{d},{r}\n" for t, d, r in signal))
    out = tmp_path / "out.csv"
    start = {"x": 0.0, "x_dot": 0.0, "theta": 0.1}
    sets = [a for name, value in start.items() for a in ("--set", f"{name}={value}")]
    master("simulate", closed_loop_fmu.path, *sets, "--input", path, "--stop-time", 5,
           "--step", 0.01, "--output", out)
    signals = np.array(signal, dtype=[("time", float), ("F_disturbance", float), ("x_ref", float)])
    reference = simulate(closed_loop_fmu, start_values=start, stop_time=5.0, output_interval=0.01,
                         input=signals)
    _, ours = read_csv(out)
    names = list(reference.dtype.names)
    assert max_diff(ours, reference, names) <= TOL
    # The input acted from t = 1 s on, not before.
    free = tmp_path / "free.csv"
    master("simulate", closed_loop_fmu.path, *sets, "--stop-time", 5, "--step", 0.01, "--output", free)
    _, without = read_csv(free)
    assert np.array_equal(ours["x"][:101], without["x"][:101])
    assert np.all(ours["x"][102:] != without["x"][102:])


FIGURE_8 = ("--set", "x=0", "--set", "x_dot=0", "--set", "theta=1.5")


def test_master_figure_8_stops_like_fmpy_with_an_error(closed_loop_fmu, tmp_path):
    out = tmp_path / "figure8.csv"
    run = master("simulate", closed_loop_fmu.path, *FIGURE_8, "--output", out, check=False)
    assert run.returncode != 0
    assert run.stderr.startswith("error: ") and "fmi2Discard" in run.stderr
    assert "terminated the simulation" in run.stderr and "diverged" in run.stderr
    reference = simulate(closed_loop_fmu, start_values={"x": 0.0, "x_dot": 0.0, "theta": 1.5})
    _, ours = read_csv(out)
    assert reference["time"][-1] < 10.0
    assert ours["time"][-1] == reference["time"][-1]
    assert max_diff(ours, reference, list(reference.dtype.names)) <= TOL


def _broken_zip(tmp_path):
    data = (REPO_ROOT / "target" / "fmu" / "LqrController.fmu").read_bytes()
    path = tmp_path / "broken.fmu"
    path.write_bytes(data[: len(data) // 3])
    return path


def _not_an_fmu(tmp_path):
    path = tmp_path / "plain.fmu"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("notes.txt", "not an FMU")
    return path


@pytest.mark.parametrize("case, make, needle", [
    ("missing file", lambda p: p / "absent.fmu", "does not exist"),
    ("broken zip", _broken_zip, "cannot be read as a ZIP archive"),
    ("non-FMI zip", _not_an_fmu, "no modelDescription.xml"),
])
def test_master_error_paths_give_a_message_and_a_non_zero_exit(case, make, needle, tmp_path):
    path = make(tmp_path)
    run = master("simulate", path, check=False)
    assert run.returncode == 1, (case, run.returncode, run.stderr)
    assert run.stderr.startswith("error: ") and needle in run.stderr, run.stderr
    assert str(path) in run.stderr
    assert "panicked" not in run.stderr and run.stdout == ""


SSP = REPO_ROOT / "target" / "fmu" / "InvertedPendulumLqr.ssp"


def test_exported_ssp_validates_against_the_ssp_schema_and_holds_the_paper_defaults(plant_fmu, controller_fmu,
                                                                                     closed_loop_fmu):
    from fmpy.ssp.ssd import read_ssd
    assert SSP.is_file(), f"{SSP} is missing: run `cargo run --release -- export`"
    ssd = read_ssd(str(SSP), validate=True)  # fmpy validates against the SSP 1.0 XML schema
    elements = {e.name: e for e in ssd.system.elements}
    assert list(elements) == ["controller", "plant"]
    assert {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections} == (
        {("plant", s, "controller", s) for s in STATE} | {("controller", "F", "plant", "F")})
    with zipfile.ZipFile(SSP) as z:
        for element, fmu in (("controller", controller_fmu), ("plant", plant_fmu)):
            assert elements[element].source == f"resources/{fmu.name}.fmu"
            assert z.read(elements[element].source) == open(fmu.path, "rb").read()
    # Every parameter at the FMU's default (the paper's values), except the plant's start
    # parameters: the plant starts at example 4, the closed-loop FMU's default state, bound through
    # x_start, ... (parameters, which every importer applies), not through the outputs x, ...
    starts = {f"{s}_start" for s in STATE}
    for element, fmu in (("controller", controller_fmu), ("plant", plant_fmu)):
        bound = {p.name: float(p.value) for p in elements[element].parameterBindings[0].parameterValues[0].parameters}
        defaults = {v.name: float(v.start) for v in fmu.md.modelVariables if v.causality == "parameter"}
        assert set(bound) == set(defaults)
        assert {k: bound[k] for k in defaults if k not in starts} == {k: v for k, v in defaults.items() if k not in starts}
        if element == "plant":
            closed = {v.name: float(v.start) for v in closed_loop_fmu.md.modelVariables if v.name in STATE}
            assert {s: bound[f"{s}_start"] for s in STATE} == closed == {"x": -2.0, "x_dot": 2.0, "theta": 1.0, "theta_dot": 0.0}


def test_master_runs_the_ssp_like_an_fmpy_gauss_seidel_loop(plant_fmu, controller_fmu, tmp_path):
    out = tmp_path / "ssp.csv"
    master("simulate", SSP, "--output", out)  # the SSP's DefaultExperiment, the FMUs' step 0.01
    names, reference = fmpy_gauss_seidel(plant_fmu, controller_fmu,
                                         {"x": -2.0, "x_dot": 2.0, "theta": 1.0}, 10.0, 0.01)
    header, ours = read_csv(out)
    assert header == names
    assert max_diff(ours, reference, names) <= TOL


def test_master_draws_a_progress_bar_only_on_a_terminal(closed_loop_fmu, tmp_path):
    import os
    import pty
    # A run of 100 000 steps, the bar due at once: with stderr on a pseudo-terminal it is drawn...
    # h = the step: an h larger than the step would warn on stderr (issue 15.6).
    args = [str(MASTER), "simulate", closed_loop_fmu.path, "--step", "1e-4", "--set", "h=1e-4",
            "--variables", "theta", "--progress-after", "0", "--output", str(tmp_path / "long.csv")]
    master_fd, slave_fd = pty.openpty()
    try:
        run = subprocess.run(args, stdout=subprocess.DEVNULL, stderr=slave_fd, timeout=120)
        os.close(slave_fd)
        slave_fd = None
        seen = b""
        while True:
            try:
                chunk = os.read(master_fd, 65536)
            except OSError:  # EIO: the terminal's other side is closed and drained
                break
            if not chunk:
                break
            seen += chunk
    finally:
        if slave_fd is not None:
            os.close(slave_fd)
        os.close(master_fd)
    assert run.returncode == 0
    assert re.search(rb"\[[#-]{30}\] +\d+%  t = \d+\.\d{3} s", seen), seen[:200]
    # indicatif clears the line (carriage return, ANSI erase-line) before each redraw and at the end.
    assert seen.endswith(b"\r\x1b[2K"), "the bar is cleared at the end"
    # ... and with stderr on a pipe, nothing is written there.
    piped = subprocess.run(args, capture_output=True, timeout=120)
    assert piped.returncode == 0 and piped.stderr == b""
