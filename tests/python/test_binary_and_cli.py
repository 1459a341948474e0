"""The shipped binary and the fmpy command line, as a user meets them."""

import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from fmu_helpers import MODELS, REPO_ROOT as ROOT

FMU_DIR = ROOT / "target" / "fmu"
# The C runtime and nothing else (README: "needs only glibc's libraries and the dynamic loader").
# libpthread and libdl: separate libraries up to glibc 2.33 (stubs since 2.34), so a binary for
# glibc 2.17 names them.
ALLOWED_NEEDED = {"libc.so.6", "libm.so.6", "libgcc_s.so.1", "libpthread.so.0", "libdl.so.2", "ld-linux-x86-64.so.2"}
# The oldest glibc the README promises (the manylinux2014 baseline).
OLDEST_GLIBC = (2, 17)


def extract_binary(model: str, tmp_path: Path) -> Path:
    fmu = FMU_DIR / f"{model}.fmu"
    assert fmu.is_file(), f"{fmu} is missing: run `cargo run --release -- export` first"
    with zipfile.ZipFile(fmu) as z:
        member = f"binaries/linux64/{model}.so"
        z.extract(member, tmp_path)
    return tmp_path / member


def test_the_export_wrote_exactly_the_models_of_model_description():
    """The Python tests iterate modelDescription/*.xml; the export iterates the registry build.rs
    generates from the same files: they agree, so no model goes untested."""
    assert MODELS, "no modelDescription/*.xml"
    exported = sorted(p.stem for p in FMU_DIR.glob("*.fmu"))
    assert exported == list(MODELS), f"export wrote {exported}, modelDescription/ has {MODELS}"


@pytest.mark.parametrize("model", MODELS)
def test_binary_needs_only_the_c_runtime(model, tmp_path):
    so = extract_binary(model, tmp_path)
    dynamic = subprocess.run(["readelf", "-d", str(so)], check=True, capture_output=True, text=True).stdout
    needed = set(re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", dynamic))
    assert needed, "readelf found no NEEDED entries: is this a dynamic library?"
    assert needed <= ALLOWED_NEEDED, f"unexpected run-time dependencies: {needed - ALLOWED_NEEDED}"


@pytest.mark.parametrize("model", MODELS)
def test_binary_runs_on_the_oldest_glibc_the_readme_names(model, tmp_path):
    so = extract_binary(model, tmp_path)
    symbols = subprocess.run(["objdump", "-T", str(so)], check=True, capture_output=True, text=True).stdout
    versions = {tuple(int(p) for p in v.split(".")) for v in re.findall(r"GLIBC_([0-9.]+)", symbols)}
    assert versions, "no versioned glibc symbols found"
    assert max(versions) <= OLDEST_GLIBC, f"needs glibc {max(versions)}, the README says {OLDEST_GLIBC}"
    # The version needs of the ELF itself (.gnu.version_r: what the dynamic loader checks).
    private = subprocess.run(["objdump", "-p", str(so)], check=True, capture_output=True, text=True).stdout
    references = private.split("Version References:", 1)
    assert len(references) == 2, "objdump -p lists no version references"
    needs = {tuple(int(p) for p in v.split(".")[:2]) for v in re.findall(r"GLIBC_([0-9.]+)", references[1])}
    assert needs and max(needs) <= OLDEST_GLIBC, f"version needs {sorted(needs)} exceed {OLDEST_GLIBC}"
    readme = (ROOT / "README.md").read_text()
    assert f"glibc {OLDEST_GLIBC[0]}.{OLDEST_GLIBC[1]}" in readme


@pytest.mark.parametrize("model", MODELS)
def test_binary_exports_the_44_fmi2_functions(model, tmp_path):
    so = extract_binary(model, tmp_path)
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(so)], check=True, capture_output=True, text=True).stdout
    exported = set(re.findall(r"\bT (fmi2\w+)", symbols))
    assert len(exported) == 44, sorted(exported)  # 25 common + 9 Co-Simulation + 10 Model Exchange


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_command_line_simulates_each_fmu_as_it_is(model, tmp_path):
    fmpy = Path(sys.executable).with_name("fmpy")
    out = tmp_path / "result.csv"
    run = subprocess.run(
        [str(fmpy), "simulate", str(FMU_DIR / f"{model}.fmu"), "--output-file", str(out)],
        capture_output=True, text=True, timeout=120,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    lines = out.read_text().strip().splitlines()
    assert lines[0].startswith('"time"')
    from fmpy import read_model_description

    stop_time = float(read_model_description(str(FMU_DIR / f"{model}.fmu")).defaultExperiment.stopTime)
    last_time = float(lines[-1].split(",")[0])
    assert abs(last_time - stop_time) < 1e-9  # the DefaultExperiment's stop time
    assert "nan" not in out.read_text().lower()


def test_readme_lists_every_variable_of_every_fmu():
    from fmpy import read_model_description

    readme = (ROOT / "README.md").read_text()
    for model in MODELS:
        assert f"`{model}`" in readme
        description = read_model_description(str(FMU_DIR / f"{model}.fmu"))
        for variable in description.modelVariables:
            assert f"`{variable.name}`" in readme, f"README does not mention {model}.{variable.name}"


def readme_variable_table(readme, model):
    """The rows of the variable table under the README's heading **`model`**: (names, causality,
    default) per row, a `A` … `B` range expanded in model-description order by the caller."""
    heading = readme.index(f"**`{model}`**")
    rows = []
    for line in readme[heading:].splitlines()[1:]:
        if rows and not line.startswith("|"):
            break
        if line.startswith("|") and not line.startswith("|---") and not line.startswith("| variable"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            rows.append((cells[0], cells[1].split()[0], cells[2]))
    assert rows, f"README has no variable table under **`{model}`**"
    return rows


@pytest.mark.parametrize("model", MODELS)
def test_readme_variable_table_lists_every_variable_with_its_causality_and_default(model):
    """Each FMU's own table, not just the README anywhere: every variable in one row, under its
    causality, and its default in the row's defaults (the start parameters included)."""
    from fmpy import read_model_description

    readme = (ROOT / "README.md").read_text()
    variables = read_model_description(str(FMU_DIR / f"{model}.fmu")).modelVariables
    order = [v.name for v in variables]
    listed = {}
    for names_cell, causality, default in readme_variable_table(readme, model):
        names = re.findall(r"`([^`]+)`", names_cell)
        if "…" in names_cell:  # `A` … `B`: every variable from A to B
            first, last = order.index(names[0]), order.index(names[1])
            names = order[first:last + 1] + names[2:]
        for position, name in enumerate(names):
            listed[name] = (causality, default, position)
    missing = [n for n in order if n not in listed]
    assert not missing, f"README's {model} table does not list {missing}"
    for v in variables:
        causality, default, position = listed[v.name]
        assert causality == v.causality, (model, v.name, causality)
    # Every default, both ways: a start value in the model description is the README's number, and
    # a variable without one (calculated outputs, time) has none in the README.
    for v in variables:
        documented = readme_default(readme, model, v.name, order)
        if v.start is None:
            assert documented is None, f"{model}.{v.name}: the README gives {documented}, the FMU no start"
        else:
            assert documented is not None, f"{model}.{v.name}: start {v.start}, the README says calculated"
            assert documented == float(v.start), (model, v.name, documented, v.start)


# The README's defaults that are not numbers: no start value in the model description.
NO_START = ("calculated", "the simulation time")


def readme_default(readme, model, name, order):
    """The README's default for `model`.`name`: a float, None (no start value), an "as above" or
    "as `Other`" row resolved in the table it refers to. `order` is the model's variable order."""
    for names_cell, _causality, default in readme_variable_table(readme, model):
        names = re.findall(r"`([^`]+)`", names_cell)
        if "…" in names_cell:
            names = order[order.index(names[0]):order.index(names[1]) + 1] + names[2:]
        if name not in names:
            continue
        if default.startswith("as "):
            other = re.findall(r"`([^`]+)`", default)
            other = other[0] if other else previous_table(readme, model)
            from fmpy import read_model_description
            other_order = [v.name for v in read_model_description(str(FMU_DIR / f"{other}.fmu")).modelVariables]
            return readme_default(readme, other, name, other_order)
        if default in NO_START:
            return None
        values = [float(d) for d in default.split(",")]
        assert len(values) in (1, len(names)), (model, names_cell, default)
        return values[0] if len(values) == 1 else values[names.index(name)]
    raise AssertionError(f"README's {model} table does not list {name}")


def previous_table(readme, model):
    """The model whose table comes just before `model`'s in the README ("as above")."""
    here = readme.index(f"**`{model}`**")
    before = [(readme.index(f"**`{m}`**"), m) for m in MODELS if readme.index(f"**`{m}`**") < here]
    assert before, f"{model}: 'as above' with no table above"
    return max(before)[1]
