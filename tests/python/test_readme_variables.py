"""The README's variable tables ("The FMUs") are rendered from the model descriptions'
source, modelDescription/*.xml: one table per model, a row per variable, in the order of the
description. The test renders them afresh and compares them with the README's block
`<!-- tests:variable_tables -->` (`PENDULUM_WRITE_README=1` writes it), so a new model's table
comes with its XML and a changed variable cannot leave a stale row."""

import xml.etree.ElementTree as ET

from fmu_helpers import MODELS, REPO_ROOT
from published import published

HEADER = ["| variable | causality | default | meaning |", "|---|---|---|---|"]


def cell(text):
    """Text that cannot break a Markdown table row."""
    return text.replace("|", "\\|").replace("\n", " ")


def row(variable):
    """One variable's row: its name, causality (an output whose start value may be set says so),
    default (the start value as written, else what gives it) and meaning (description and unit)."""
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
    return f"| `{variable.get('name')}` | {causality} | {cell(default)} | {cell(meaning)} |"


def table(model):
    root = ET.parse(REPO_ROOT / "modelDescription" / f"{model}.xml").getroot()
    heading = f"**`{model}`** — {cell(root.get('description', ''))}"
    rows = [row(v) for v in root.find("ModelVariables").iter("ScalarVariable")]
    return "\n".join([heading, "", *HEADER, *rows])


def variable_tables():
    return "\n\n".join(table(model) for model in MODELS)


def test_the_readme_variable_tables_are_the_model_descriptions():
    published("variable_tables", variable_tables())


def test_a_row_says_what_the_description_says():
    variable = ET.fromstring(
        '<ScalarVariable name="x" causality="output" initial="exact" description="a | b">'
        '<Real unit="m" start="-2"/></ScalarVariable>')
    assert row(variable) == "| `x` | output (start value settable) | -2 | a \\| b (m) |"
    calculated = ET.fromstring('<ScalarVariable name="E" causality="output"><Real/></ScalarVariable>')
    assert row(calculated) == "| `E` | output | calculated |  |"
