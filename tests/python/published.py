"""Results the README states about other tools' runs (libcosim's, fmpy's), written by the tests
that compute them.

The README holds a block per result: a line `<!-- tests:NAME -->`, the text, a line
`<!-- /tests:NAME -->` (or, within a sentence, `<!-- tests:NAME -->text<!-- /tests:NAME -->`). A test that computes a result calls `published(NAME, text)`: the block
must hold exactly that text, or the test fails. With `PENDULUM_WRITE_README=1` in the environment
the test writes the text into the README instead (then review and commit the diff). Our own runs'
results are written the same way by `pendulum-fmu figures` (blocks `<!-- figures:NAME -->`)."""

import os
import re

from fmu_helpers import REPO_ROOT

README = REPO_ROOT / "README.md"


def sci(value, digits=1):
    """1.4e-4 (not Python's 1.4e-04), with a real minus sign as the README writes it."""
    mantissa, exponent = f"{value:.{digits}e}".split("e")
    return f"{mantissa.replace('-', '−')}e{int(exponent)}"


def published(name, text):
    readme = README.read_text()
    pattern = re.compile(
        rf"<!-- tests:{re.escape(name)} -->(\n?)(.*?)([ \t]*<!-- /tests:{re.escape(name)} -->)", re.S)
    match = pattern.search(readme)
    assert match, f"README.md has no block <!-- tests:{name} --> ... <!-- /tests:{name} -->"
    # A marker at the end of its line opens a block of lines; else the text is inline.
    expected = text + match.group(1)
    if os.environ.get("PENDULUM_WRITE_README") == "1":
        README.write_text(readme[:match.start(2)] + expected + readme[match.end(2):])
        return
    assert match.group(2) == expected, (
        f"README.md's block {name} says\n{match.group(2)!r}\nbut the run computes\n{expected!r}\n"
        "(PENDULUM_WRITE_README=1 writes it)")
