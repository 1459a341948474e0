"""Writes BENCHMARKS.md from one run of benches/run.sh: criterion's medians
(target/criterion/*/*/new/estimates.json), the benches' other results (target/bench-results/*.txt)
and the Python side (target/bench-results/python.json). Standard library only.

Usage: report.py TARGET_DIR OUTPUT_MD [--only-row9 | --only-row2-fmi3]
"""
import json
import platform
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

target = Path(sys.argv[1])
output = Path(sys.argv[2])


def median_ns(group, function):
    path = target / "criterion" / group / function / "new" / "estimates.json"
    if not path.is_file():
        raise SystemExit(f"missing {path}: did every bench run?")
    return json.loads(path.read_text())["median"]["point_estimate"]


def results(name):
    values = {}
    path = target / "bench-results" / f"{name}.txt"
    for line in path.read_text().splitlines():
        key, _, value = line.partition(" ")
        if key in values:
            raise SystemExit(f"{path} holds {key} twice (results of two runs): rerun benches/run.sh")
        values[key] = value
    return values


def t(ns):
    """A duration, in the unit that suits it."""
    if ns < 1e3:
        return f"{ns:.1f} ns"
    if ns < 1e6:
        return f"{ns / 1e3:.1f} µs"
    if ns < 1e9:
        return f"{ns / 1e6:.2f} ms"
    return f"{ns / 1e9:.2f} s"


def yes(ok):
    return "**yes**" if ok else "**no**"


def row9_lines(values):
    """Row 9 (benches/libm.rs): the libm crate against the platform's C library, paired."""
    libc = " ".join(platform.libc_ver()) or "the platform's C library"

    def side(key, suffix):
        return float(values[f"{key}_{suffix}"])
    met_step = side("step", "ratio") <= 1.1
    inits = ("init_infinite", "init_finite_10s")
    met_init = all(side(k, "ratio") <= 1.1 for k in inits)
    calls = ("call_sin_cos", "call_hypot", "call_pow")
    return [
        ("9. the `libm` crate's sin/cos/pow/hypot (the same bits on every platform): fmi2DoStep, "
         "H = h = 1 ms (ns/step)", t(side("step", "ours_ns")),
         f"the platform's ({libc}): {t(side('step', 'peer_ns'))}",
         f"{side('step', 'ratio'):.2f}x (paired); example 4 after 1 s differs by up to "
         f"{values['example4_1s_max_ulp_difference']} ulp", "<= 1.1x", yes(met_step)),
        ("9. the same, instantiate → exit initialization, infinite / 10 s finite horizon",
         " / ".join(t(side(k, "ours_ns")) for k in inits),
         f"{libc}: " + " / ".join(t(side(k, "peer_ns")) for k in inits),
         " / ".join(f"{side(k, 'ratio'):.2f}x" for k in inits), "<= 1.1x", yes(met_init)),
        ("9. the same, per call: sin_cos / hypot / pow",
         " / ".join(t(side(k, "ours_ns")) for k in calls),
         f"{libc}: " + " / ".join(t(side(k, "peer_ns")) for k in calls),
         " / ".join(f"{side(k, 'ratio'):.2f}x" for k in calls), "(no target)", "—"),
    ]


def row2_fmi3_lines(row2):
    """Row 2 for FMI 3.0 (benches/step.rs): the same binary, model and run; time paired,
    instructions by callgrind, each export's own code (with what is inlined into it) apart from
    what it calls."""
    keys = ("fmi2DoStep", "fmi3DoStep", "fmi2GetReal_4", "fmi3GetFloat64_4")
    instructions = {k: float(row2[f"instructions_{k}"]) for k in keys}
    own = {k: float(row2[f"own_instructions_{k}"]) for k in keys}
    called = {k: instructions[k] - own[k] for k in keys}

    def callees(a, b):
        if abs(called[a] - called[b]) < 0.5:
            return f"what they call the same ({called[a]:.0f})"
        return f"what they call {called[b]:.0f} vs {called[a]:.0f}"

    step_ratio = instructions["fmi3DoStep"] / instructions["fmi2DoStep"]
    get_ratio = instructions["fmi3GetFloat64_4"] / instructions["fmi2GetReal_4"]
    return [
        ("2. fmi3DoStep beside fmi2DoStep, H = h = 1 ms (ns/call; instructions/call, callgrind)",
         f"{t(float(row2['fmi3_paired_ns_per_step']))}; {instructions['fmi3DoStep']:.0f} "
         f"instructions, own code {own['fmi3DoStep']:.0f}",
         f"fmi2DoStep: {t(float(row2['fmi2_paired_ns_per_step']))}; "
         f"{instructions['fmi2DoStep']:.0f} instructions, own code {own['fmi2DoStep']:.0f}",
         f"{float(row2['fmi3_over_fmi2_paired_ratio']):.2f}x paired; {step_ratio:.3f}x "
         f"instructions; {callees('fmi2DoStep', 'fmi3DoStep')}",
         "<= 1x fmi2DoStep (instructions)", yes(step_ratio <= 1.0)),
        ("2. fmi3GetFloat64 beside fmi2GetReal, the 4 states in one call (instructions/call)",
         f"{instructions['fmi3GetFloat64_4']:.0f} instructions, own code "
         f"{own['fmi3GetFloat64_4']:.0f}",
         f"fmi2GetReal: {instructions['fmi2GetReal_4']:.0f} instructions, own code "
         f"{own['fmi2GetReal_4']:.0f}",
         f"{get_ratio:.3f}x instructions; {callees('fmi2GetReal_4', 'fmi3GetFloat64_4')}",
         "(no target)", "—"),
    ]


def write_alone(prefix, new_lines, after, label, command, results_file):
    """Rows run alone (`./benches/run.sh --row9`, `--fmi3`): their lines (those starting with
    `prefix`) replace the old ones, placed after the last line starting with `after`; the notes
    are brought up to date; every other row stays as the last full run wrote it."""
    old = output.read_text().splitlines()
    old = [line for line in old if not line.startswith(prefix)]
    at = max(i for i, line in enumerate(old) if line.startswith(after))
    notes_at = old.index("## What each row measures")
    new = ["| " + " | ".join(r) + " |" for r in new_lines]
    notes = Path(__file__).with_name("NOTES.md").read_text().rstrip().splitlines()
    # The notes of rows run alone before (hand-written for row 8) are kept, except this one's.
    alone, keep = [], False
    for line in old[notes_at:]:
        keep = keep or (line.startswith("  (Row ") and not line.startswith(f"  ({label}"))
        if keep:
            alone.append(line)
            keep = not line.rstrip().endswith(")")
    day = datetime.fromtimestamp((target / "bench-results" / results_file).stat().st_mtime,
                                 timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    alone.append(f"  ({label} run alone, {day}, by `{command}`, and written into the table of "
                 "the full run above; the next `./benches/run.sh` writes every row.)")
    output.write_text("\n".join(old[:at + 1] + new + old[at + 1:notes_at] + notes + alone + [""]))
    print(f"wrote the rows `{prefix.strip()}` into {output}")


if "--only-row9" in sys.argv:
    write_alone("| 9. ", row9_lines(results("row9")), "| ", "Row 9 was", "./benches/run.sh --row9",
                "row9.txt")
    sys.exit(0)
if "--only-row2-fmi3" in sys.argv:
    write_alone("| 2. fmi3", row2_fmi3_lines(results("row2")), "| 2. ", "Row 2's FMI 3.0 lines were",
                "./benches/run.sh --fmi3", "row2.txt")
    sys.exit(0)

python = json.loads((target / "bench-results" / "python.json").read_text())
row2 = results("row2")
row4 = results("row4") if (target / "bench-results" / "row4.txt").is_file() else {}
row6 = results("row6")

rows = []

# Row 1.
ours, c = median_ns("row1_rk2_step", "rust_physics"), median_ns("row1_rk2_step", "c_O2")
rows.append(("1. RK2 closed-loop step (ns/step)", t(ours), f"C -O2: {t(c)}",
             f"{ours / c:.2f}x C", "<= 1.2x C", yes(ours / c <= 1.2)))

# Row 2.
ours, direct = median_ns("row2", "fmi2DoStep_c_abi"), median_ns("row2", "model_do_step_direct")
allocations = float(row2["allocations_per_step"]) + float(row2["allocations_per_step_finite_horizon"])
paired = float(row2["paired_overhead_ns_per_step"])
rows.append(("2. fmi2DoStep via C ABI, H = h = 1 ms (ns/call)", t(ours),
             f"direct Rust Model::do_step: {t(direct)}",
             f"+{paired:.1f} ns paired (+{ours - direct:.1f} ns from the medians); "
             f"{allocations:g} allocations/step",
             "< +20 ns, 0 allocations", yes(paired < 20 and allocations == 0)))
rows += row2_fmi3_lines(row2)

# Row 3.
for dt in ("0.01", "0.001"):
    ours = median_ns("row3", f"ours_finite_dt{dt}")
    peer = python[f"row3_paper_python_dt{dt}"]
    rows.append((f"3. example 4, 10 s, dt = {dt}, finite-horizon sweep included", t(ours),
                 f"paper's method, numpy: {t(peer)}", f"{peer / ours:.0f}x faster",
                 ">= 200x", yes(peer / ours >= 200)))
for dt in ("0.01", "0.001"):
    key = f"row3_paper_python_split_dt{dt}"
    if key in python:
        ours = median_ns("row3", f"ours_finite_dt{dt}")
        split = python[f"{key}_split"]
        rows.append((f"3. the same, peer's sweep as fine as ours (dt / {split})", t(ours),
                     f"paper's method, numpy, sweep step dt / {split}: {t(python[key])}",
                     f"{python[key] / ours:.0f}x faster", "(equal work)", "—"))
for dt in ("0.01", "0.001"):
    key = f"row3_scipy_dt{dt}"
    if key in python:
        ours = median_ns("row3", f"ours_infinite_dt{dt}")
        peer = python[key]
        rows.append((f"3. example 4, 10 s, outputs every {dt} s, infinite horizon (h = 1 ms)",
                     t(ours), f"scipy solve_ivp RK45 + CARE: {t(peer)}",
                     f"{peer / ours:.0f}x faster", "(no target)", "—"))

# Row 4.
ours_native = median_ns("row4", "ours_native_master")
pythonfmu_path = target / "criterion" / "row4" / "pythonfmu_native_master"
if pythonfmu_path.is_dir():
    peer = median_ns("row4", "pythonfmu_native_master")
    rows.append(("4a. 10 s at 1 ms, native master (Rust libloading loop)", t(ours_native),
                 f"pythonfmu FMU: {t(peer)}", f"{peer / ours_native:.0f}x faster", ">= 100x",
                 yes(peer / ours_native >= 100)))
fmpy_ours, fmpy_py = python["row4_fmpy_ours"], python["row4_fmpy_pythonfmu"]
share = ours_native / fmpy_ours
floor_per_step = (fmpy_ours - ours_native) / 10_000
rows.append(("4b. 10 s at 1 ms under fmpy simulate_fmu", t(fmpy_ours),
             f"pythonfmu FMU under fmpy: {t(fmpy_py)}",
             f"{fmpy_py / fmpy_ours:.1f}x faster; our FMU's share {100 * share:.1f} %",
             "share < 5 %", yes(share < 0.05)))

# Row 5.
for name, label in (("infinite", "infinite horizon (CARE)"), ("finite_10s", "10 s finite-horizon sweep")):
    ns = median_ns("row5", name)
    rows.append((f"5. instantiate → exit initialization, {label}", t(ns), "—", "—", "< 1 ms",
                 yes(ns < 1e6)))

# Row 6.
for mode in ("infinite", "finite"):
    per_second = {}
    for length in ("10", "100", "1000"):
        per_second[length] = median_ns("row6", f"{mode}_{length}s") / float(length)
    ratio = per_second["1000"] / per_second["10"]
    rows.append((f"6. cost per simulated second, {mode} horizon, H = h = 1 ms",
                 " / ".join(t(per_second[k]) for k in ("10", "100", "1000")) + " (10/100/1000 s)",
                 "ours at 10 s", f"{ratio:.2f}x at 1000 s", "<= 1.2x", yes(ratio <= 1.2)))
peaks = {(m, k): int(row6[f"peak_heap_bytes_{m}_{k}s"]) for m in ("infinite", "finite")
         for k in ("10", "100", "1000")}
inf = [peaks[("infinite", k)] for k in ("10", "100", "1000")]
per_point = [(peaks[("finite", k)] - peaks[("infinite", k)]) / (float(k) / 1e-3 + 1)
             for k in ("10", "100", "1000")]
constant = max(inf) - min(inf) <= 64
proportional = max(per_point) - min(per_point) <= 1.0 and max(per_point) <= 40
rows.append(("6. peak heap, infinite horizon (10/100/1000 s)", " / ".join(f"{b} B" for b in inf),
             "—", "constant" if constant else "grows", "constant", yes(constant)))
rows.append(("6. peak heap, finite horizon = run length, h_riccati = 1 ms",
             " / ".join(f"{peaks[('finite', k)] / 1e6:.2f} MB" for k in ("10", "100", "1000")),
             "—", " / ".join(f"{p:.1f}" for p in per_point) + " B per table point",
             "∝ horizon/h_riccati", yes(proportional)))

# Row 7.
if "row7_cli_ns" in python:
    steps = python["row7_steps"]
    ours, peer = python["row7_cli_ns"] / steps, python["row7_fmpy_ns"] / steps
    # The master's own cost: without the FMU's step (row 2's fmi2DoStep, the same FMU and step).
    own = ours - median_ns("row2", "fmi2DoStep_c_abi")
    rows.append((f"7. `simulate`, 100 s at 1 ms, every output ({python['row7_columns'] - 1}) "
                 "written as CSV (per step; process start and unzipping included)",
                 f"{t(ours)}; own cost {t(own)} (without row 2's fmi2DoStep)",
                 f"fmpy simulate_fmu + write_csv: {t(peer)}", f"{peer / ours:.0f}x faster",
                 "own cost < 1 µs/step", yes(own < 1e3)))

# Row 8 (benches/python/sweep_dask.py).
dask = json.loads((target / "bench-results" / "sweep_dask.json").read_text())
met = dask["ratio"] <= 2.0 and dask["identical"]
rows.append((f"8. {dask['grid']} x {dask['grid']} ROA sweep on Dask, {dask['workers']} worker processes, "
             "cluster start included (wall)",
             f"{dask['dask_s']:.2f} s; native engine {dask['native_per_worker']:.0f} runs/s/worker, "
             f"fmpy engine {dask['fmpy_per_worker']:.1f} runs/s/worker; Dask task {dask['task_s'] * 1e3:.1f} ms, "
             f"one-point chunk {dask['one_point_chunk_s'] * 1e3:.0f} ms",
             f"`pendulum-fmu sweep`: {dask['native_s']:.2f} s, {dask['native_rust_per_thread']:.0f} runs/s/thread",
             f"{dask['ratio']:.2f}x; CSVs {'identical' if dask['identical'] else 'DIFFER'}",
             "<= 2x, identical", yes(met)))

# Row 9 (benches/libm.rs).
rows += row9_lines(results("row9"))

cpu = "unknown"
cores = "?"
try:
    lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    for line in lscpu.splitlines():
        if line.startswith("Model name:"):
            cpu = line.split(":", 1)[1].strip()
        if line.startswith("CPU(s):"):
            cores = line.split(":", 1)[1].strip()
except (OSError, subprocess.CalledProcessError):
    pass
finished = datetime.fromtimestamp(
    (target / "bench-results" / "python.json").stat().st_mtime, timezone.utc
).strftime("%Y-%m-%d %H:%M UTC")
rustc = subprocess.run(["rustc", "--version"], capture_output=True, text=True).stdout.strip()
gcc = subprocess.run(["cc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]

lines = [
    "# Benchmarks",
    "",
    "Regenerate (about 5 minutes; writes this file):",
    "",
    "```sh",
    "./benches/run.sh",
    "```",
    "",
    f"Machine: {cpu}, {cores} cores (`lscpu`), {platform.system()} {platform.release()}; "
    f"{rustc}; C floor: {gcc}; Python {platform.python_version()}. "
    f"Results of the run that finished {finished}.",
    "",
    "All times are medians of the **CPU time of the measuring thread** (criterion with a "
    "thread-CPU-time measurement; `time.thread_time_ns` in Python): the machine is shared, and "
    "CPU time is not inflated by other processes being scheduled. Both sides of every row are "
    "measured in the same run.",
    "",
    "| row | us | peer | ratio | target | met? |",
    "|---|---|---|---|---|---|",
]
lines += ["| " + " | ".join(r) + " |" for r in rows]
lines += [
    "",
    "Per 100 s segment of one 1000 s run of example 4 (ns per 1 ms step; the state decays "
    "through the whole floating-point range):",
    "",
    f"- ours (fmi2DoStep via dlopen): {row6['segment_ns_per_step_ours']}",
    f"- plain C loop at -O2 (no underflow handling): {row6['segment_ns_per_step_c']}",
    f"- our final state at 1000 s: {row6['final_state']}; the C loop's: {row6['c_final_state']}",
    "",
]
notes = Path(__file__).with_name("NOTES.md")
if notes.is_file():
    lines.append(notes.read_text().rstrip())
    lines.append("")
output.write_text("\n".join(lines))
print(f"wrote {output}")
