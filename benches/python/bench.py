"""Python side of BENCHMARKS.md (rows 3, 4(b) and 7); writes target/bench-results/python.json.

Times are the CPU time of this thread (time.thread_time_ns), the same clock as the Rust benches
(the machine is shared; CPU time is not inflated by other processes), median of the repeats.

Row 3: the paper author's method (paper_method.py) and scipy's solve_ivp on example 4.
Row 4(b): fmpy's simulate_fmu, 10 s at a 1 ms communication step (output every step), of our
InvertedPendulumLqr.fmu and of the pythonfmu-exported InvertedPendulumLqrPy.fmu.
Row 7: `pendulum-fmu simulate` against fmpy's simulate_fmu + write_csv, 100 s at 1 ms, every
output written (the CLI is target/release/pendulum-fmu, which benches/run.sh builds).

Usage: bench.py OUR_FMU PYTHONFMU_FMU OUT_JSON [--quick]
"""
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).parent))
import paper_method  # noqa: E402


def cpu_median(function, repeats):
    times = []
    result = None
    for _ in range(repeats):
        start = time.thread_time_ns()
        result = function()
        times.append(time.thread_time_ns() - start)
    return statistics.median(times), result


def scipy_example_4(dt):
    """solve_ivp (RK45, rtol 1e-8, atol 1e-10) on the closed loop with the infinite-horizon gain
    from scipy's CARE solver (included), outputs on the dt grid over 10 s."""
    plant = paper_method.PAPER
    A, B = paper_method.linearise(**plant)
    P = scipy.linalg.solve_continuous_are(A, B, np.eye(4), np.array([[1.0]]))
    K = (B.T @ P).ravel()

    def f(_t, w):
        return paper_method.rhs(w, -K @ w, **plant)

    t_eval = np.linspace(0.0, 10.0, int(round(10.0 / dt)) + 1)
    sol = solve_ivp(f, (0.0, 10.0), [-2.0, 2.0, 1.0, 0.0], method="RK45",
                    t_eval=t_eval, rtol=1e-8, atol=1e-10)
    assert sol.success, sol.message
    return sol.y[:, -1]


def child_cpu_ns():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return int((usage.ru_utime + usage.ru_stime) * 1e9)


def row7(our_fmu, scratch, repeats, stop=100.0):
    """`pendulum-fmu simulate` (a child process: its CPU time, start-up and unzipping included)
    and fmpy's simulate_fmu + write_csv (this thread's CPU time), 100 s of InvertedPendulumLqr at
    1 ms, every output written as CSV, example 4 from its defaults."""
    from fmpy import simulate_fmu
    from fmpy.util import write_csv

    cli = Path(__file__).resolve().parents[2] / "target" / "release" / "pendulum-fmu"
    ours_csv, fmpy_csv = scratch / "row7_ours.csv", scratch / "row7_fmpy.csv"
    steps = round(stop / 1e-3)
    ours = []
    for _ in range(repeats):
        before = child_cpu_ns()
        subprocess.run([str(cli), "simulate", our_fmu, "--stop-time", str(stop), "--step", "0.001",
                        "--output", str(ours_csv)], check=True)
        ours.append(child_cpu_ns() - before)

    def fmpy_run():
        result = simulate_fmu(our_fmu, stop_time=stop, step_size=1e-3, output_interval=1e-3)
        write_csv(str(fmpy_csv), result)
        return result

    ns, result = cpu_median(fmpy_run, repeats)
    ours_rows = sum(1 for _ in ours_csv.open()) - 1
    assert ours_rows == len(result) == steps + 1, (ours_rows, len(result))
    columns = len(result.dtype.names)
    print(f"row 7 simulate: {statistics.median(ours) / steps:.0f} ns/step; "
          f"fmpy: {ns / steps:.0f} ns/step ({columns} columns)")
    return {"row7_cli_ns": statistics.median(ours), "row7_fmpy_ns": ns, "row7_steps": steps,
            "row7_columns": columns}


def main():
    our_fmu, py_fmu, out = sys.argv[1], sys.argv[2], sys.argv[3]
    quick = "--quick" in sys.argv
    from fmpy import simulate_fmu

    results = {}
    repeats = 1 if quick else 5
    horizon = 0.1 if quick else 10.0

    # Row 3: the paper's example 4, Riccati sweep included.
    for dt in (0.01, 0.001):
        ns, trajectory = cpu_median(lambda: paper_method.example_4(dt, horizon), repeats)
        results[f"row3_paper_python_dt{dt}"] = ns
        results[f"row3_paper_python_dt{dt}_final"] = trajectory[-1].tolist()
        print(f"row 3 paper method dt = {dt}: {ns / 1e6:.1f} ms, final {trajectory[-1]}")
    # The same with the sweep as fine as ours (our FMU refines a coarse h_riccati: its bench
    # recorded by how much in row3.txt).
    row3_rust = Path(out).parent / "row3.txt"
    splits = dict(line.split(" ", 1) for line in row3_rust.read_text().splitlines()
                  if line.startswith("sweep_split_dt"))
    for dt in (0.01, 0.001):
        split = int(splits[f"sweep_split_dt{dt}"])
        if split > 1:
            ns, trajectory = cpu_median(
                lambda: paper_method.example_4(dt, horizon, sweep_split=split), repeats)
            results[f"row3_paper_python_split_dt{dt}"] = ns
            results[f"row3_paper_python_split_dt{dt}_split"] = split
            print(f"row 3 paper method dt = {dt}, sweep step dt/{split}: {ns / 1e6:.1f} ms")
    if not quick:
        for dt in (0.01, 0.001):
            ns, final = cpu_median(lambda: scipy_example_4(dt), repeats)
            results[f"row3_scipy_dt{dt}"] = ns
            results[f"row3_scipy_dt{dt}_final"] = list(final)
            print(f"row 3 scipy solve_ivp (t_eval dt = {dt}): {ns / 1e6:.1f} ms, final {final}")

    # Row 4(b): fmpy's simulate_fmu.
    stop = 0.1 if quick else 10.0
    for name, fmu in (("ours", our_fmu), ("pythonfmu", py_fmu)):
        def run():
            return simulate_fmu(fmu, stop_time=stop, step_size=1e-3, output_interval=1e-3,
                                output=["x", "x_dot", "theta", "theta_dot"])
        run()  # unpack/compile caches warm
        ns, result = cpu_median(run, repeats)
        results[f"row4_fmpy_{name}"] = ns
        results[f"row4_fmpy_{name}_final"] = [float(result[-1][k]) for k in ("x", "theta")]
        print(f"row 4 fmpy simulate_fmu {name}: {ns / 1e6:.1f} ms, final {result[-1]}")

    # Row 7: the simulate command against fmpy, both writing every output as CSV.
    if not quick:
        results.update(row7(our_fmu, Path(out).parent, repeats))

    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
