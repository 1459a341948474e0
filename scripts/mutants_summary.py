#!/usr/bin/env python3
"""Adds up cargo-mutants reports into README.md's mutation-testing figures (issue 16).

    scripts/mutants_summary.py mutants.out [more report dirs or outcomes.json files ...]

A report directory contributes its outcomes.json and, after `tests/mutants.sh --screen`, the
screen's screen-outcomes.json (tier 1) beside it. Later files override earlier ones for a mutant
tested in both (tier 2 re-tests the screen's survivors; a later run re-tests a mutant after a new
test), so a mutant counts once, with its last outcome. Prints, per file and in total: mutants,
caught, missed, unviable, timed out, and the build and test seconds per mutant (every tier's
phases of that mutant); then the names of the missed and timed-out mutants.
"""

import json
import sys
from collections import defaultdict
from pathlib import Path

OUTCOMES = {
    "CaughtMutant": "caught",
    "MissedMutant": "missed",
    "Unviable": "unviable",
    "Timeout": "timeout",
}


def report_files(arg):
    path = Path(arg)
    if path.is_dir():
        return [f for f in (path / "screen-outcomes.json", path / "outcomes.json") if f.exists()]
    return [path]


def main(args):
    if not args:
        sys.exit("usage: scripts/mutants_summary.py REPORT_DIR_OR_OUTCOMES_JSON...")
    last = {}
    seconds = defaultdict(float)
    for arg in args:
        for f in report_files(arg):
            for outcome in json.loads(f.read_text())["outcomes"]:
                scenario = outcome["scenario"]
                if not isinstance(scenario, dict):
                    continue  # the baseline
                mutant = scenario["Mutant"]
                name = mutant["name"]
                last[name] = (mutant["file"], OUTCOMES[outcome["summary"]])
                seconds[name] += sum(p["duration"] for p in outcome["phase_results"])
    per_file = defaultdict(lambda: defaultdict(int))
    for name, (file, kind) in last.items():
        per_file[file][kind] += 1
        per_file[file]["seconds"] += seconds[name]
    columns = ["caught", "missed", "unviable", "timeout"]
    print(f"{'file':40} mutants " + " ".join(f"{c:>8}" for c in columns) + "  s/mutant")
    total = defaultdict(float)
    for file in sorted(per_file):
        row = per_file[file]
        count = sum(row[c] for c in columns)
        for c in columns + ["seconds"]:
            total[c] += row[c]
        total["mutants"] += count
        print(f"{file:40} {count:7} " + " ".join(f"{row[c]:8}" for c in columns)
              + f"  {row['seconds'] / count:8.1f}")
    print(f"{'total':40} {int(total['mutants']):7} "
          + " ".join(f"{int(total[c]):8}" for c in columns)
          + f"  {total['seconds'] / max(total['mutants'], 1):8.1f}")
    for name, (_, kind) in sorted(last.items()):
        if kind in ("missed", "timeout"):
            print(f"{kind}: {name}")


if __name__ == "__main__":
    main(sys.argv[1:])
