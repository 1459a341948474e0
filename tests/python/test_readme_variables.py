"""The README's variable tables ("The FMUs") are rendered from the model descriptions'
source, modelDescription/*.xml: one table per model, a row per variable, in the order of the
description. The test renders them afresh and compares them with the README's block
`<!-- tests:variable_tables -->` (`PENDULUM_WRITE_README=1` writes it), so a new model's table
comes with its XML and a changed variable cannot leave a stale row."""

import xml.etree.ElementTree as ET

from fmu_helpers import MODELS, REPO_ROOT
from published import published

HEADER = ["| variable | causality | default | allowed | meaning |", "|---|---|---|---|---|"]


def cell(text):
    """Text that cannot break a Markdown table row."""
    return text.replace("|", "\\|").replace("\n", " ")


def number(text):
    """A bound as a person writes it: `0`, not `0.0`."""
    value = float(text)
    return str(int(value)) if value.is_integer() else text


def allowed(name, typed, exclusive_min):
    """The rule the declared `min`/`max` make (FMI's bounds are inclusive; a name in the vendor
    annotation `ExclusiveMin` refuses its `min` too): `> 0`, `>= 0`, `0 <= . <= 1`, or empty."""
    low, high = typed.get("min"), typed.get("max")
    if low is not None and high is not None:
        op = "<" if name in exclusive_min else "<="
        return f"{number(low)} {op} `{name}` <= {number(high)}"
    if low is not None:
        return (">" if name in exclusive_min else ">=") + f" {number(low)}"
    if high is not None:
        return f"<= {number(high)}"
    return ""


def exclusive_minimums(root):
    """The variables the vendor annotation `<Tool name="pendulum-fmu"><ExclusiveMin>` names."""
    tools = root.iterfind("VendorAnnotations/Tool[@name='pendulum-fmu']/ExclusiveMin")
    return {name for e in tools for name in e.get("variables", "").split()}


def row(variable, exclusive_min=frozenset()):
    """One variable's row: its name, causality (an output whose start value may be set says so),
    default (the start value as written, else what gives it), the values its bounds allow and
    meaning (description and unit)."""
    typed = next(iter(variable))  # the type element: Real, Integer, Boolean, String
    causality = variable.get("causality", "local")
    start = typed.get("start")
    if start is not None:
        default = start
    elif causality == "independent":
        default = "the simulation time"
    else:
        default = "calculated"
    if causality == "output" and variable.get("initial") == "exact":
        causality += " (start value settable)"
    meaning = variable.get("description", "")
    if typed.get("unit"):
        meaning += f" ({typed.get('unit')})"
    name = variable.get("name")
    rule = allowed(name, typed, exclusive_min)
    return f"| `{name}` | {causality} | {cell(default)} | {cell(rule)} | {cell(meaning)} |"


def table(model):
    root = ET.parse(REPO_ROOT / "modelDescription" / f"{model}.xml").getroot()
    heading = f"**`{model}`** — {cell(root.get('description', ''))}"
    exclusive_min = exclusive_minimums(root)
    rows = [row(v, exclusive_min) for v in root.find("ModelVariables").iter("ScalarVariable")]
    return "\n".join([heading, "", *HEADER, *rows])


def variable_tables():
    return "\n\n".join(table(model) for model in MODELS)


def test_the_readme_variable_tables_are_the_model_descriptions():
    published("variable_tables", variable_tables())


def test_a_row_says_what_the_description_says():
    variable = ET.fromstring(
        '<ScalarVariable name="x" causality="output" initial="exact" description="a | b">'
        '<Real unit="m" start="-2"/></ScalarVariable>')
    assert row(variable) == "| `x` | output (start value settable) | -2 |  | a \\| b (m) |"
    calculated = ET.fromstring('<ScalarVariable name="E" causality="output"><Real/></ScalarVariable>')
    assert row(calculated) == "| `E` | output | calculated |  |  |"
    bounded = ET.fromstring(
        '<ScalarVariable name="s" causality="parameter"><Real min="0" max="1.5" start="1"/>'
        '</ScalarVariable>')
    assert row(bounded, {"s"}) == "| `s` | parameter | 1 | 0 < `s` <= 1.5 |  |"
    assert row(bounded) == "| `s` | parameter | 1 | 0 <= `s` <= 1.5 |  |"
    positive = ET.fromstring(
        '<ScalarVariable name="M" causality="parameter"><Real min="0.0" start="1"/></ScalarVariable>')
    assert row(positive, {"M"}) == "| `M` | parameter | 1 | > 0 |  |"
    assert row(positive) == "| `M` | parameter | 1 | >= 0 |  |"
    root = ET.fromstring(
        '<fmiModelDescription><VendorAnnotations><Tool name="other"><ExclusiveMin variables="a"/>'
        '</Tool><Tool name="pendulum-fmu"><ExclusiveMin variables="M m"/></Tool>'
        '</VendorAnnotations></fmiModelDescription>')
    assert exclusive_minimums(root) == {"M", "m"}
