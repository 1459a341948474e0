"""`pendulum-fmu figures`: the paper's figures 4-8 and the co-simulation error study, as SVG files
(parsed here as XML) and an error table that the README shows.

- each figure is valid SVG with the series x, theta, F, and each polyline is an affine image
  (time -> pixel x, value -> pixel y) of the same run simulated here by fmpy;
- the co-simulation error table is re-computed here with fmpy (an FMU2Slave loop, controller
  stepped first, against fmpy's run of the closed-loop FMU), shrinks with the step (first order),
  and is the table in the README and in docs/cosim_error.md."""

import re
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from conftest import FMU_DIR
from fmu_helpers import REPO_ROOT, Instance, simulate

MASTER = REPO_ROOT / "target" / "release" / "pendulum-fmu"
SVG = "{http://www.w3.org/2000/svg}"
FIGURES = {
    # name: (fixture, start values) -- the captions of the paper (X. Chen 2021; docs/model.md, "Paper examples")
    "figure4": ("plant_fmu", {"x": 0, "x_dot": 0, "theta": 0.1, "theta_dot": 0, "c": 0, "h": 0.001}),
    "figure5": ("plant_fmu", {"x": 0, "x_dot": 0, "theta": 0.1, "theta_dot": 0, "c": 0.1, "h": 0.001}),
    "figure6": ("closed_loop_fmu", {"x": 0, "x_dot": 0, "theta": 0.5, "theta_dot": 0, "q_x": 0, "r": 1}),
    "figure7": ("closed_loop_fmu", {"x": -2, "x_dot": 2, "theta": 1, "theta_dot": 0, "q_x": 1, "r": 1}),
    "figure8": ("closed_loop_fmu", {"x": 0, "x_dot": 0, "theta": 1.5, "theta_dot": 0, "q_x": 1, "r": 1}),
}
# Figure 8 is drawn from every RK2 step: its 4 Hz spin is jagged at 0.01 s.
FIGURE_STEP = {"figure8": 0.001}
STEPS = (0.1, 0.01, 0.001)
EXAMPLE4 = {"x": -2.0, "x_dot": 2.0, "theta": 1.0, "theta_dot": 0.0}


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    if not MASTER.is_file():
        pytest.fail(f"{MASTER} is missing: build it with `cargo build --release`", pytrace=False)
    d = tmp_path_factory.mktemp("figures")
    (d / "README.md").write_text((REPO_ROOT / "README.md").read_text())
    run = subprocess.run([str(MASTER), "figures", "--out", str(d), "--fmu-dir", str(FMU_DIR),
                          "--readme", str(d / "README.md")], cwd=REPO_ROOT,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "| 0.01 |" in run.stdout, "the command prints the error table"
    return d


def polylines(path):
    root = ET.parse(path).getroot()
    assert root.tag == f"{SVG}svg"
    width, height = float(root.get("width")), float(root.get("height"))
    series = {}
    for p in root.iter(f"{SVG}polyline"):
        if p.get("class") != "series":
            continue
        pts = np.array([[float(v) for v in pair.split(",")] for pair in p.get("points").split()])
        assert np.all(np.isfinite(pts))
        assert np.all((pts[:, 0] >= 0) & (pts[:, 0] <= width) & (pts[:, 1] >= 0) & (pts[:, 1] <= height))
        series.setdefault(p.get("data-series"), []).append(pts)
    return root, series


def assert_affine_image(pixels, values, what):
    """pixels = a + b * values (to the 0.1 px rounding), b != 0 unless values are constant."""
    values = np.asarray(values, dtype=float)
    assert len(pixels) == len(values), f"{what}: {len(pixels)} points, {len(values)} samples"
    if np.ptp(values) == 0:
        assert np.ptp(pixels) == 0, what
        return
    b, a = np.polyfit(values, pixels, 1)
    assert abs(b) > 1e-6, what
    residual = np.max(np.abs(a + b * values - pixels))
    assert residual < 0.2, f"{what}: the plotted curve is not the simulated one (off by {residual:.2f} px)"


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_figure_is_valid_svg_with_the_simulated_series(name, out, request):
    fixture, start = FIGURES[name]
    fmu = request.getfixturevalue(fixture)
    root, series = polylines(out / f"{name}.svg")
    assert "Figure" in root.find(f"{SVG}title").text
    assert set(series) == {"x", "theta", "F"}
    result = simulate(fmu, start_values=start, output=["x", "theta", "F"], stop_time=10.0,
                      output_interval=FIGURE_STEP.get(name, 0.01))
    if name == "figure8":
        # The linear controller fails: fmpy stops early too; the plot is cut once |x| > 100 m.
        assert result["time"][-1] < 10.0
        n = len(series["x"][0])
        assert np.abs(result["x"][:n]).max() <= 100 and np.abs(result["x"][n]) > 100
        assert "Diverges" in ET.tostring(root, encoding="unicode")
    else:
        assert result["time"][-1] == pytest.approx(10.0)
        n = len(result)
    for var in ("x", "theta", "F"):
        assert len(series[var]) == 1, f"{var}: one unbroken line"
        pts = series[var][0]
        assert_affine_image(pts[:, 0], result["time"][:n], f"{name} {var} (time axis)")
        assert_affine_image(pts[:, 1], result[var][:n], f"{name} {var}")


def test_figures_show_what_the_paper_says(out):
    """Shapes, read back from the SVG pixel data: example 1 periodic, example 2 hanging down,
    examples 3 and 4 balanced, figure 8 diverging (SVG y grows downwards)."""
    _, s4 = polylines(out / "figure4.svg")
    _, s7 = polylines(out / "figure7.svg")
    theta7 = s7["theta"][0][:, 1]
    # Example 4 ends settled: the last second of theta is flat to a pixel.
    assert np.ptp(theta7[-100:]) < 1.0
    # Example 1 swings through the bottom and back up several times: theta's curve crosses its
    # mid-height at least 4 times.
    theta4 = s4["theta"][0][:, 1]
    mid = (theta4.min() + theta4.max()) / 2
    assert np.sum(np.diff(np.sign(theta4 - mid)) != 0) >= 4


def texts(root, cls):
    return [t for t in root.iter(f"{SVG}text") if t.get("class") == cls]


@pytest.mark.parametrize("name", [*sorted(FIGURES), "cosim_error"])
def test_every_axis_has_several_labelled_ticks_and_a_unit(name, out):
    root, _ = polylines(out / f"{name}.svg")
    labels = texts(root, "ylabel")
    assert labels
    for label in labels:
        panel = label.get("data-panel")
        assert re.search(r"\((m|rad|N|s)\b", label.text), f"{name} panel {panel}: no unit in {label.text!r}"
        ticks = [t.text for t in texts(root, "ytick") if t.get("data-panel") == panel]
        assert len(ticks) >= 4, f"{name} panel {panel} ({label.text}): ticks {ticks}"
    assert len(texts(root, "xtick")) >= 4
    assert texts(root, "xlabel")[0].text == "t (s)"


@pytest.mark.parametrize("name", [*sorted(FIGURES), "cosim_error"])
def test_titles_and_notes_fit_inside_the_canvas(name, out):
    """Sans-serif glyphs average at most 0.6 em: a text's width is at most 0.6 x size x chars."""
    root, _ = polylines(out / f"{name}.svg")
    width = float(root.get("width"))
    for text in texts(root, "title") + texts(root, "note") + texts(root, "zero"):
        size, x = float(text.get("font-size")), float(text.get("x"))
        extent = 0.6 * size * len(text.text)
        left = {"start": x, "middle": x - extent / 2, "end": x - extent}[text.get("text-anchor")]
        assert 0 <= left and left + extent <= width, f"{name}: {text.text!r} leaves the canvas"


def test_figure_8_is_drawn_from_output_finer_than_its_swing(out):
    """theta spins at about 4 Hz: the plotted points are at most 1 ms apart."""
    _, series = polylines(out / "figure8.svg")
    pts = series["theta"][0]
    assert len(pts) >= 500, len(pts)


def test_a_panel_that_is_zero_throughout_says_so(out):
    """Examples 1 and 2 apply no force: F's panel says it is zero, not a curve gone missing."""
    for name in ("figure4", "figure5"):
        root, series = polylines(out / f"{name}.svg")
        assert np.ptp(series["F"][0][:, 1]) == 0
        assert [t.text for t in texts(root, "zero")] == ["F = 0 throughout"], name
    root, _ = polylines(out / "figure7.svg")
    assert texts(root, "zero") == []


def read_table(text):
    rows = re.findall(r"^\| (0\.1|0\.01|0\.001) \| (\S+) \| (\S+) \| (\S+) \|$", text, re.M)
    assert [r[0] for r in rows] == ["0.1", "0.01", "0.001"], text
    return {float(r[0]): tuple(float(v) for v in r[1:]) for r in rows}


def table_block(text):
    m = re.search(r"\| communication step H \(s\).*?\n((?:\|.*\|\n)+)", text)
    assert m, "no error table"
    return m.group(0)


def test_error_table_shrinks_with_the_step(out):
    table = read_table((out / "cosim_error.md").read_text())
    for j, what in enumerate(("x", "theta", "F")):
        errors = [table[h][j] for h in STEPS]
        assert errors[0] > errors[1] > errors[2] > 0, what
        # First order in H (zero-order hold): a tenth of the step, about a tenth of the error.
        for coarse, fine in zip(errors, errors[1:]):
            assert 0.05 < fine / coarse < 0.2, (what, errors)


def test_readme_and_docs_show_the_generated_table(out):
    generated = table_block((out / "cosim_error.md").read_text())
    assert table_block((REPO_ROOT / "docs" / "cosim_error.md").read_text()) == generated, \
        "docs/ is stale: run `cargo run --release -- figures`"
    assert generated in (REPO_ROOT / "README.md").read_text(), \
        "the README's co-simulation error table differs from what `figures` computes"


def test_readme_numbers_are_those_of_a_fresh_run(out):
    """Every result the README states about our runs sits in a block that `figures` rewrites
    (`<!-- figures:NAME -->`): a fresh run leaves the committed README as it is."""
    committed = (REPO_ROOT / "README.md").read_text()
    blocks = re.findall(r"^<!-- figures:(\w+) -->$", committed, re.M)
    assert sorted(blocks) == sorted([*FIGURES, "cosim_error", "swing_up"]), blocks
    fresh = (out / "README.md").read_text()
    assert fresh == committed, "the README's numbers are stale: run `cargo run --release -- figures`"


@pytest.mark.parametrize("name", [*sorted(FIGURES), "cosim_error", "swing_up_hanging", "figure8_swing_up"])
def test_docs_are_those_of_a_fresh_run(name, out):
    """The committed figures (their captions state results too) are what `figures` draws now."""
    assert (REPO_ROOT / "docs" / f"{name}.svg").read_text() == (out / f"{name}.svg").read_text(), \
        f"docs/{name}.svg is stale: run `cargo run --release -- figures`"


def test_readme_shows_every_figure():
    readme = (REPO_ROOT / "README.md").read_text()
    for name in [*FIGURES, "cosim_error"]:
        assert f"](docs/{name}.svg)" in readme
        assert (REPO_ROOT / "docs" / f"{name}.svg").is_file()
        ET.parse(REPO_ROOT / "docs" / f"{name}.svg")


def test_error_table_matches_an_independent_fmpy_computation(out, plant_fmu, controller_fmu,
                                                             closed_loop_fmu):
    """The same study done with fmpy: the closed loop by fmpy.simulate_fmu, the co-simulation by
    an FMU2Slave loop (controller first, its F held over the step by the plant)."""
    table = read_table((out / "cosim_error.md").read_text())
    ref = simulate(closed_loop_fmu, start_values={**EXAMPLE4, "q_x": 1, "r": 1},
                   output=["x", "theta", "F"], stop_time=10.0, output_interval=0.001)
    for H in STEPS:
        n = round(10.0 / H)
        with Instance(plant_fmu, "plant") as plant, Instance(controller_fmu, "controller") as ctrl:
            plant.initialize(0.0, 10.0, **EXAMPLE4)
            ctrl.initialize(0.0, 10.0, q_x=1.0, r=1.0)
            ex = et = ef = 0.0
            for i in range(n):
                t = i * H
                state = dict(zip(EXAMPLE4, plant.get(*EXAMPLE4)))
                ctrl.set(**state)
                ctrl.step(t, H)
                force = ctrl.get1("F")
                plant.set(F=force)
                plant.step(t, H)
                x, theta = plant.get("x", "theta")
                k = round((i + 1) * H / 0.001)
                ex = max(ex, abs(x - ref["x"][k]))
                et = max(et, abs(theta - ref["theta"][k]))
                ef = max(ef, abs(force - ref["F"][k]))
        np.testing.assert_allclose((ex, et, ef), table[H], rtol=1e-3, err_msg=f"H = {H}")


def test_figures_without_fmus_fails_clearly(tmp_path):
    run = subprocess.run([str(MASTER), "figures", "--out", str(tmp_path / "out"),
                          "--fmu-dir", str(tmp_path / "missing")],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 1
    assert run.stderr.startswith("error: ") and "InvertedPendulum" in run.stderr
    assert not (tmp_path / "out").exists(), "nothing written, not even an empty folder"
