"""The layout shows the architecture (README, "Architecture"): the FMU runtime (the root package)
depends on its maths and nothing else, the tools (tools/) depend on it and never the other way
round, the model-description schema (schema/) is a tool of the build and the tests, never linked
into the FMU binary, and the co-simulation master (tools/src/master/) runs any FMU: it names none of ours."""

import json
import re
import subprocess
import xml.etree.ElementTree as ET

from fmu_helpers import REPO_ROOT


def workspace_packages():
    """{package name: package} of `cargo metadata` for the workspace (read from the manifests)."""
    run = subprocess.run(["cargo", "metadata", "--format-version", "1", "--no-deps", "--offline"],
                         cwd=REPO_ROOT, capture_output=True, text=True, check=True)
    return {p["name"]: p for p in json.loads(run.stdout)["packages"]}


def dependencies(package, kind=None):
    """The names of `package`'s dependencies of this kind (None: the normal ones)."""
    return {d["name"] for d in package["dependencies"] if d["kind"] == kind}


def test_the_workspace_is_the_fmu_runtime_the_schema_and_the_tools():
    packages = workspace_packages()
    assert sorted(packages) == ["pendulum-fmu", "pendulum-fmu-schema", "pendulum-fmu-tools"]
    assert packages["pendulum-fmu"]["manifest_path"] == str(REPO_ROOT / "Cargo.toml")
    assert packages["pendulum-fmu-schema"]["manifest_path"] == str(REPO_ROOT / "schema" / "Cargo.toml")
    assert packages["pendulum-fmu-tools"]["manifest_path"] == str(REPO_ROOT / "tools" / "Cargo.toml")


def test_the_fmu_runtime_depends_on_its_maths_only():
    runtime = workspace_packages()["pendulum-fmu"]
    assert dependencies(runtime) == {"nalgebra", "libm"}
    kinds = {target["name"]: target["crate_types"] for target in runtime["targets"]
             if "lib" in target["kind"] or "cdylib" in target["kind"]}
    assert kinds == {"pendulum_fmu": ["cdylib", "rlib"]}
    # No binary in the runtime: the CLI is a tool.
    assert not [t for t in runtime["targets"] if "bin" in t["kind"]]


def test_the_schema_serves_the_build_the_tests_and_the_tools_only():
    packages = workspace_packages()
    runtime = packages["pendulum-fmu"]
    assert "pendulum-fmu-schema" in dependencies(runtime, "build")
    assert "pendulum-fmu-schema" in dependencies(runtime, "dev")
    assert "pendulum-fmu-schema" not in dependencies(runtime)
    assert "pendulum-fmu-schema" in dependencies(packages["pendulum-fmu-tools"])
    # The schema stands alone: it knows neither the runtime nor the tools.
    assert not {"pendulum-fmu", "pendulum-fmu-tools"} & dependencies(packages["pendulum-fmu-schema"])


def test_the_tools_depend_on_the_runtime_and_build_the_cli():
    tools = workspace_packages()["pendulum-fmu-tools"]
    assert "pendulum-fmu" in dependencies(tools)
    bins = {t["name"]: t["src_path"] for t in tools["targets"] if "bin" in t["kind"]}
    assert bins == {"pendulum-fmu": str(REPO_ROOT / "tools" / "src" / "main.rs")}


def pendulum_words():
    """What only our models are called: their identifiers and their variables' names, except
    one-letter and generic ones (x, F, time, ...), and the words pendulum, LQR and Riccati."""
    words = {"lqr", "riccati"}
    for description in (REPO_ROOT / "modelDescription").glob("*.xml"):
        words.add(description.stem.lower())
        for variable in ET.parse(description).iter("ScalarVariable"):
            name = variable.get("name")  # der(x) is its state's derivative: x is listed
            if "(" not in name and ("_" in name or len(name) >= 4 and name != "time"):
                words.add(name.lower())
    return words


def test_the_word_list_knows_our_models():
    words = pendulum_words()
    assert {"invertedpendulum", "lqrcontroller", "theta", "x_ref", "theta_dot"} <= words


def test_the_master_names_no_model_of_ours():
    """Word by word, comments included; `pendulum-fmu` (the tool's name) is no model."""
    words = pendulum_words()
    found = []
    sources = sorted((REPO_ROOT / "tools" / "src" / "master").glob("*.rs"))
    assert len(sources) >= 5, "tools/src/master/ moved?"
    for source in sources:
        for number, line in enumerate(source.read_text().splitlines(), 1):
            line = re.sub(r"pendulum[-_]fmu", "", line, flags=re.I)
            for word in re.findall(r"[A-Za-z_][A-Za-z0-9_]*", line):
                word = word.lower()
                if word in words or "pendulum" in word or "lqr" in word:
                    found.append(f"{source.relative_to(REPO_ROOT)}:{number}: {word}")
    assert not found, "the master names our models:\n" + "\n".join(found)


def linked_crates():
    """The crates.io crates linked into the FMU binary on any platform (proc-macros run at
    compile time and are not linked)."""
    run = subprocess.run(["cargo", "tree", "--offline", "-p", "pendulum-fmu", "-e", "normal",
                          "--target", "all", "--prefix", "none"],
                         cwd=REPO_ROOT, capture_output=True, text=True, check=True)
    return {line.split()[0] for line in run.stdout.splitlines()
            if line.strip() and "(proc-macro)" not in line and "(/" not in line}


def test_the_fmus_licence_list_names_exactly_the_linked_crates():
    """documentation/licenses/README.txt of every FMU lists what its binary links; the tools'
    crates (zip, quick-xml, libloading, ...) are not in it."""
    readme = (REPO_ROOT / "licenses" / "README.txt").read_text()
    section = readme[readme.index("Crates from crates.io"):].split("\n\n")[0]
    listed = set(re.findall(r"\b([a-z][a-z0-9_-]*[a-z0-9])(?: \d+\.\d+)?(?=[,\s])",
                            "\n".join(line for line in section.splitlines()[2:])))
    crates = linked_crates()
    assert "nalgebra" in crates and "zip" not in crates
    assert listed == crates


def code_lines(folder):
    """(path, number, line) of the Rust code under src/<folder>, comments left out."""
    sources = sorted((REPO_ROOT / "src" / folder).glob("*.rs"))
    assert sources, f"src/{folder}/ moved?"
    for source in sources:
        for number, line in enumerate(source.read_text().splitlines(), 1):
            code = line.split("//")[0]
            if code.strip():
                yield source.relative_to(REPO_ROOT), number, code


def test_the_two_abi_layers_stand_side_by_side_over_the_core():
    """src/fmi2 and src/fmi3 are thin C ABI layers over src/fmi: neither names the other, and
    they alone export C functions (the core, the models and the physics export none)."""
    for folder, other in (("fmi2", "fmi3"), ("fmi3", "fmi2")):
        named = [f"{p}:{n}" for p, n, code in code_lines(folder) if re.search(rf"\b{other}::", code)]
        assert not named, f"src/{folder} names src/{other}: {named}"
    exporters = {p.parent.name for folder in ("fmi", "fmi2", "fmi3", "models", "physics")
                 for p, _, code in code_lines(folder) if "no_mangle" in code}
    assert exporters == {"fmi2", "fmi3"}


# A comment, a string literal (b"", c"", r"" and r#""# too) or a char literal: text, not code.
TEXT = re.compile(r'//[^\n]*|/\*.*?\*/|[bc]?r(#*)".*?"\1|[bc]?"(?:\\.|[^"\\])*"|\'(?:\\.|[^\'\\])\'',
                  re.S)
# What names a C type, constant or function of a standard's headers (fmi2Status, fmi3Float64,
# fmi2True, fmi3LogMessageCallback, ...) or one of its layers' modules (fmi2::, $crate::fmi3::).
STANDARD_NAME = re.compile(r"\bfmi[23](?:[A-Z]\w*|\s*::)")


def standard_names(source):
    """`line: name` of every standard's C name or layer path in Rust `source`, comments and
    string literals left out (their line breaks kept, so the numbers are the file's)."""
    code = TEXT.sub(lambda m: "\n" * m.group().count("\n"), source)
    return [f"{code.count(chr(10), 0, m.start()) + 1}: {m.group()}"
            for m in STANDARD_NAME.finditer(code)]


def test_the_standard_name_rule_sees_code_and_skips_text():
    source = '''use crate::fmi2::types::fmi2Status; // fmi3Float64 in a comment
        let f = "fmi2DoStep"; let s = c"fmi3Status // no comment"; /* fmi2Real */
        fn do_step_fmi3(fmi2: u8) -> Status { fmi3OK }
        let b = '"'; let t = fmi2True;'''
    assert standard_names(source) == ["1: fmi2::", "1: fmi2Status", "3: fmi3OK", "4: fmi2True"]


def test_the_core_names_no_type_of_either_standard():
    """src/fmi is standard-neutral: its code names no C type, constant or function of the FMI 2.0
    or 3.0 headers and neither layer's module; the layers name the core's types by their headers'
    names (fmi3Status = Status, fmi2CallbackLogger = PrintfLogger). Comments, docs and the
    function names in strings ("fmi2DoStep", for messages) are words, not code."""
    sources = sorted((REPO_ROOT / "src" / "fmi").glob("*.rs"))
    assert len(sources) >= 8, "src/fmi/ moved?"
    named = [f"{s.relative_to(REPO_ROOT)}:{hit}" for s in sources
             for hit in standard_names(s.read_text())]
    assert not named, "the core names a standard's C names:\n" + "\n".join(named)
