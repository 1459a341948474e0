"""Row 7 of BENCHMARKS.md: the 81 x 81 region-of-attraction sweep (6561 runs) natively and on a Dask
LocalCluster with 2 worker processes (examples/sweep_dask.py, native engine: our sweep binary on
chunks; fmpy engine: one fmpy.simulate_fmu per point, on a sample), and what a chunk costs.

Wall times (the target is about wall time, cluster start included), each side run REPEATS times,
alternating, medians; on a shared machine both sides slow down together.

Usage: sweep_dask.py CLI OUTPUT_JSON [--quick]
"""
import json
import runpy
import statistics
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "examples" / "sweep_dask.py"
cli, output = sys.argv[1], Path(sys.argv[2])
QUICK = "--quick" in sys.argv
GRID = 9 if QUICK else 81
REPEATS = 1 if QUICK else 3
WORKERS = 2
FMPY_SAMPLE = 20 if QUICK else 300


def wall(command):
    start = time.perf_counter()
    subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def end_to_end(tmp):
    """(native s, Dask s, identical CSVs) per repeat, alternating."""
    sweep = ["--preset", "roa", "--grid", str(GRID)]
    results = []
    for _ in range(REPEATS):
        native = wall([cli, "sweep", *sweep, "--output", f"{tmp}/native.csv"])
        dask = wall([sys.executable, str(SCRIPT), "--cli", cli, *sweep, "--workers", str(WORKERS),
                     "--output", f"{tmp}/dask.csv"])
        same = Path(f"{tmp}/native.csv").read_text() == Path(f"{tmp}/dask.csv").read_text()
        results.append((native, dask, same))
    return results


def load_script():
    """The script's functions, as a module that workers cannot import: Dask ships them by value."""
    return types.SimpleNamespace(**runpy.run_path(str(SCRIPT), run_name="sweep_dask_bench"))


def plan_of(tmp, *options):
    path = f"{tmp}/plan.json"
    subprocess.run([cli, "sweep", *options, "--plan", path], check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    plan = json.loads(Path(path).read_text())
    plan["fmu"] = str((ROOT / plan["fmu"]).resolve())
    return plan


def timed(f):
    start = time.perf_counter()
    f()
    return time.perf_counter() - start


def on_a_running_cluster(tmp):
    """Runs per second per worker of both engines, and the costs a chunk size is chosen from."""
    from dask.distributed import Client, LocalCluster

    module = load_script()
    plan = plan_of(tmp, "--preset", "roa", "--grid", str(GRID))
    sample = plan_of(tmp, "--preset", "roa", "--samples", str(FMPY_SAMPLE))
    one = dict(plan, points=plan["points"][:1])
    with LocalCluster(n_workers=WORKERS, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        module.run_sweep(client, one, "native", cli)  # ships the files
        module.run_sweep(client, one, "fmpy", cli)
        noop = statistics.median(timed(lambda: client.gather(client.map(float, range(200), pure=False)))
                                 for _ in range(3)) / 200 * WORKERS
        chunk = statistics.median(timed(lambda: module.run_sweep(client, one, "native", cli, chunk=1))
                                  for _ in range(5))
        native = statistics.median(timed(lambda: module.run_sweep(client, plan, "native", cli))
                                   for _ in range(REPEATS))
        fmpy = timed(lambda: module.run_sweep(client, sample, "fmpy", cli, chunk=max(1, FMPY_SAMPLE // 8)))
    return {
        "task_s": noop,
        "one_point_chunk_s": chunk,
        "native_per_worker": len(plan["points"]) / native / WORKERS,
        "fmpy_per_worker": FMPY_SAMPLE / fmpy / WORKERS,
    }


def main():
    with tempfile.TemporaryDirectory() as tmp:
        runs = end_to_end(tmp)
        cluster = on_a_running_cluster(tmp)
    native_s = statistics.median(r[0] for r in runs)
    dask_s = statistics.median(r[1] for r in runs)
    result = {
        "grid": GRID,
        "workers": WORKERS,
        "runs": GRID * GRID,
        "native_s": native_s,
        "dask_s": dask_s,
        "ratio": statistics.median(r[1] / r[0] for r in runs),
        "identical": all(r[2] for r in runs),
        "native_rust_per_thread": GRID * GRID / native_s / WORKERS,
        **cluster,
    }
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":  # the LocalCluster's spawned workers import this file again
    main()
