"""Run a pendulum-fmu sweep on a Dask cluster, into the same CSV and map as `pendulum-fmu sweep`.

The sweep's plan (FMU, settings, every point) comes from the Rust CLI, so presets and the checks of
a user's mistakes are defined once. The plan is cut into chunks of points; each chunk is one Dask
task. Two engines run a chunk on a worker:

  native (default)  our sweep binary runs the chunk (`pendulum-fmu sweep --points CHUNK.csv`):
                    native speed; the worker needs Python and Dask only.
  fmpy              one fmpy.simulate_fmu call per point (for checking, and for FMUs our master
                    cannot run); the worker needs fmpy too.

Nothing is shared but the scheduler: the client ships the FMU (and for `native` the sweep binary)
through Dask, once per worker. A worker that dies mid-chunk costs a retry; a chunk that fails on
every retry is written as `lost`, with the reason, never as a result. It runs against a
LocalCluster it starts itself (--workers N) or an existing scheduler (--scheduler tcp://HOST:8786).

    cargo run --release -- export
    python examples/sweep_dask.py --preset roa --grid 81 --workers 2 --map target/sweep/roa_dask.svg

Every option not listed below is a `pendulum-fmu sweep` option (--preset, --grid, --fmu, --vary,
--set, --samples, --stop-time, --step, --tol-theta, --tol-x).
"""

import argparse
import hashlib
import json
import math
import os
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COLUMNS = ["outcome", "t_end", "x_end", "theta_end", "message"]
# A chunk that raised is run again this many times (Dask retries a chunk whose worker died on its
# own, up to distributed.scheduler.allowed-failures = 3 times).
RETRIES = 2
# A chunk never holds fewer points than this: below it the per-chunk cost (one Dask task, 13 ms;
# the whole of a one-point chunk, starting the binary and unpacking the FMU included, 120 ms, on
# this shared 2-core machine: BENCHMARKS.md row 8) is more than a tenth of the work (a run takes
# about 2.5 ms of a worker there). See chunk_size.
MIN_CHUNK = 512


# ---- On a worker: only the standard library and Dask. ----

def worker_dir(payload):
    """The worker's copy of the shipped files, written once per worker (keyed by their digest)."""
    from distributed import get_worker

    folder = Path(get_worker().local_directory) / f"pendulum-sweep-{payload['digest']}"
    if not folder.is_dir():
        partial = Path(tempfile.mkdtemp(dir=folder.parent, prefix=".partial-"))
        for name, data in payload["files"].items():
            (partial / name).write_bytes(data)
        if "pendulum-fmu" in payload["files"]:
            (partial / "pendulum-fmu").chmod(0o755)
        publish(partial, folder)
    return folder


def publish(partial, folder):
    """Renames a finished folder into place: atomic, so another task of this worker that won the
    race to make it is no harm."""
    try:
        partial.rename(folder)
    except OSError:
        if not folder.is_dir():
            raise


def cell(value):
    """A value as the Rust sweep writes it: shortest round-trip numbers, quoted text."""
    if isinstance(value, str):
        return '"' + value.replace("\n", " ").replace("\r", " ").replace('"', '""') + '"'
    value = float(value)
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return repr(value)


def wrap(theta):
    """The angle from upright in [-pi, pi]: a pendulum upright after a full turn is balanced."""
    return theta - 2 * math.pi * round(theta / (2 * math.pi))


def row_text(point, outcome, t_end, x_end, theta_end, message):
    """A CSV row as the Rust sweep writes it."""
    return ",".join([cell(v) for v in point] + [outcome] + [cell(v) for v in (t_end, x_end, theta_end, message)])


def sweep_options(settings):
    """The plan's settings as `pendulum-fmu sweep` options (`--name=value`: negative numbers too)."""
    options = [f"--{name.replace('_', '-')}={cell(settings[name])}" for name in ("stop_time", "step", "tol_theta", "tol_x")]
    for name, value in settings["fixed"].items():
        options += ["--set", f"{name}={cell(value)}"]
    return options


def native_chunk(payload, settings, points):
    """One chunk on a worker: our sweep binary on exactly these points; its CSV rows, as text."""
    from distributed import get_worker

    folder = worker_dir(payload)
    with tempfile.TemporaryDirectory(dir=folder.parent, prefix="chunk-") as tmp:
        chunk, out = Path(tmp) / "points.csv", Path(tmp) / "runs.csv"
        chunk.write_text("\n".join([",".join(cell(a) for a in settings["axes"])]
                                   + [",".join(cell(v) for v in p) for p in points]) + "\n")
        command = [str(folder / "pendulum-fmu"), "sweep", "--fmu", str(folder / payload["fmu_name"]),
                   "--points", str(chunk), "--output", str(out),
                   "--threads", str(get_worker().state.nthreads), *sweep_options(settings)]
        run = subprocess.run(command, capture_output=True, text=True)
        if run.returncode != 0:
            raise RuntimeError(f"the sweep binary failed (exit status {run.returncode}): {run.stderr.strip()}")
        lines = out.read_text().splitlines()[1:]
    if len(lines) != len(points):
        raise RuntimeError(f"the sweep binary wrote {len(lines)} runs for {len(points)} points")
    return lines


def fmpy_run(fmu, settings, point, model_description=None):
    """One run with fmpy.simulate_fmu, classified as `pendulum-fmu sweep` does; the CSV row's values."""
    from fmpy import simulate_fmu
    from fmpy.fmi1 import FMICallException

    messages = []

    def logger(component, instance, status, category, message):
        if status >= 2:  # discard, error, fatal: the FMU's reason
            messages.append(message.decode(errors="replace"))

    start_values = dict(settings["fixed"])
    start_values.update(zip(settings["axes"], point))
    stop = settings["stop_time"]
    nan = float("nan")
    try:
        result = simulate_fmu(fmu, start_time=0.0, stop_time=stop, step_size=settings["step"],
                              output_interval=settings["step"], start_values=start_values, output=["x", "theta"],
                              logger=logger, model_description=model_description)
    except FMICallException as e:  # refused before the first step, or a step that failed
        refused = e.function != "fmi2DoStep"
        return list(point) + ["refused" if refused else "diverged", nan, nan, nan, "; ".join(messages) or str(e)]
    t_end, x_end, theta_end = (float(result[-1][k]) for k in ("time", "x", "theta"))
    # fmpy ends a run early when a step is discarded with terminated = true (diverged).
    if not math.isclose(t_end, stop, rel_tol=0, abs_tol=1e-9 * max(1.0, stop)):
        outcome = "diverged"
    elif abs(wrap(theta_end)) < settings["tol_theta"] and abs(x_end - settings["x_ref"]) < settings["tol_x"]:
        outcome = "balanced"
    else:
        outcome = "fell"
    return list(point) + [outcome, t_end, x_end, theta_end, "; ".join(messages)]


def fmpy_chunk(payload, settings, points):
    """One chunk on a worker, one fmpy simulation per point (the FMU unpacked once per worker)."""
    from fmpy import extract, read_model_description

    fmu = worker_dir(payload) / payload["fmu_name"]
    unzipped = fmu.with_suffix("")
    if not unzipped.is_dir():
        partial = Path(tempfile.mkdtemp(dir=unzipped.parent, prefix=".partial-"))
        extract(str(fmu), unzipdir=str(partial))
        publish(partial, unzipped)
    description = read_model_description(str(unzipped))
    n = len(settings["axes"])
    rows = [fmpy_run(str(unzipped), settings, p, description) for p in points]
    return [row_text(r[:n], *r[n:]) for r in rows]


ENGINES = {"native": native_chunk, "fmpy": fmpy_chunk}


# ---- On the client. ----

def chunk_size(n_points, n_workers):
    """Points per chunk: four chunks per worker thread, so that the last chunks of the sweep balance
    the load (the slowest worker finishes about a quarter of its share after the others), but
    never fewer than MIN_CHUNK points, so that the per-chunk cost stays under a tenth."""
    return max(MIN_CHUNK, math.ceil(n_points / (4 * max(1, n_workers))))


def glibc_needed(path):
    """The newest `GLIBC_x.y` an x86-64 ELF binary needs (from its version needs,
    .gnu.version_r), as (x, y); None for a file that is not a 64-bit ELF or needs no glibc."""
    data = Path(path).read_bytes()
    if data[:5] != b"\x7fELF\x02":
        return None
    section_offset, = struct.unpack_from("<Q", data, 0x28)
    entry_size, count = struct.unpack_from("<HH", data, 0x3A)
    # (type, offset, link, info) of every section header.
    sections = [struct.unpack_from("<4xI16xQ8xII", data, section_offset + i * entry_size) for i in range(count)]
    newest = None
    for kind, offset, link, needs in sections:
        if kind != 0x6FFFFFFE:  # SHT_GNU_verneed
            continue
        strings = sections[link][1]
        for _ in range(needs):
            versions, aux, following = struct.unpack_from("<2xH4xII", data, offset)
            at = offset + aux
            for _ in range(versions):
                name_at, next_aux = struct.unpack_from("<8xII", data, at)
                start = strings + name_at
                name = data[start:data.index(b"\0", start)].decode()
                numbers = name.removeprefix("GLIBC_").split(".")
                if name.startswith("GLIBC_") and all(n.isdigit() for n in numbers):
                    newest = max(newest or (0, 0), (int(numbers[0]), int(numbers[1]) if len(numbers) > 1 else 0))
                at += next_aux
            offset += following
    return newest


def warn_unless_portable(cli):
    """Workers on an older Linux than the client cannot run a CLI built for the client's glibc."""
    needed = glibc_needed(cli)
    if needed and needed > (2, 17):
        print(f"warning: {cli} needs glibc {needed[0]}.{needed[1]} or newer on every worker; for workers "
              "with an older Linux, build the CLI for glibc 2.17 with `scripts/build-fmu-library.sh "
              "linux64-cli` and pass the path it prints as --cli", file=sys.stderr)


def payload_of(plan, engine, cli):
    """What a worker needs, as bytes: the FMU, and for the native engine our sweep binary."""
    fmu = Path(plan["fmu"])
    files = {fmu.name: fmu.read_bytes()}
    if engine == "native":
        files["pendulum-fmu"] = Path(cli).read_bytes()
    digest = hashlib.sha256(b"".join(hashlib.sha256(files[n]).digest() for n in sorted(files))).hexdigest()[:16]
    return {"digest": digest, "fmu_name": fmu.name, "files": files}


def shipped(files):
    return files


def lost_rows(plan, points, reason):
    nan = float("nan")
    return [row_text(p, "lost", nan, nan, nan, reason) for p in points]


def run_sweep(client, plan, engine="native", cli=None, chunk=None, expected_workers=1):
    """The sweep's CSV rows (text, in plan order) run on the client's cluster."""
    workers = max(sum(client.nthreads().values()), expected_workers)
    size = chunk or chunk_size(len(plan["points"]), workers)
    settings = {k: plan[k] for k in ("axes", "fixed", "stop_time", "step", "tol_theta", "tol_x", "x_ref")}
    # The files go into the graph as a task's result, not scattered: the scheduler keeps the task,
    # so they are made again if every worker holding them dies. A worker fetches them once, from
    # a peer, with its first chunk.
    files = payload_of(plan, engine, cli)
    payload = client.submit(shipped, files, key=f"pendulum-sweep-files-{files['digest']}-{engine}", pure=False)
    chunks = [plan["points"][i:i + size] for i in range(0, len(plan["points"]), size)]
    futures = [client.submit(ENGINES[engine], payload, settings, c, pure=False, retries=RETRIES) for c in chunks]
    rows = []
    for points, future in zip(chunks, futures):
        try:
            rows += future.result()
        except Exception as e:  # failed on every retry (or every worker that ran it died): lost
            rows += lost_rows(plan, points, f"{type(e).__name__}: {e}")
    return rows


def write_csv(plan, rows, path):
    path.parent.mkdir(parents=True, exist_ok=True)
    header = ",".join(cell(n) for n in plan["axes"] + COLUMNS)
    path.write_text("\n".join([header] + rows) + "\n")


def outcome_of(row, n_axes):
    return row.split(",")[n_axes]


def make_plan(cli, sweep_args, plan_path):
    """The plan, from a file or written by the CLI (which refuses a user's mistake, exit 1)."""
    if plan_path is None:
        plan_path = str(Path(tempfile.mkdtemp(prefix="sweep-plan-")) / "plan.json")
        run = subprocess.run([cli, "sweep", *sweep_args, "--plan", plan_path], stdout=subprocess.DEVNULL)
        if run.returncode != 0:
            sys.exit(run.returncode)  # the CLI has said why (error: ...)
    plan = json.loads(Path(plan_path).read_text())
    plan["fmu"] = str(Path(plan["fmu"]).resolve())
    return plan


def start_client(args):
    import dask
    from dask.distributed import Client, LocalCluster

    if args.scheduler:
        client = Client(args.scheduler)
        client.wait_for_workers(1)
        return client, None
    # The workers start in the background: the sweep begins on the first one up (the others take
    # the shipped files from it, through Dask). They are forked from this process, which has
    # imported Dask already: a spawned worker spends about a second of CPU importing it again.
    dask.config.set({"distributed.worker.multiprocessing-method": "fork"})
    cluster = LocalCluster(n_workers=0, threads_per_worker=1, processes=True, dashboard_address=None)
    cluster.scale(args.workers)
    client = Client(cluster)
    client.wait_for_workers(1)
    return client, cluster


def parser_of():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cli", default=str(ROOT / "target" / "release" / "pendulum-fmu"), help="the pendulum-fmu binary")
    parser.add_argument("--engine", choices=sorted(ENGINES), default="native",
                        help="native: our sweep binary per chunk (default); fmpy: fmpy.simulate_fmu per point")
    parser.add_argument("--plan", help="a plan written by `pendulum-fmu sweep --plan` (else made from the sweep options)")
    parser.add_argument("--scheduler", help="address of a running Dask scheduler, tcp://HOST:8786 (default: start a LocalCluster)")
    parser.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    parser.add_argument("--chunk", type=int, help="points per chunk (default: see chunk_size)")
    parser.add_argument("--output", default="target/sweep/sweep_dask.csv")
    parser.add_argument("--map", help="also draw the SVG map here")
    return parser


def main(argv=None):
    started = time.perf_counter()
    parser = parser_of()
    args, sweep_args = parser.parse_known_args(argv)
    if args.plan is None and not any(a.split("=")[0] in ("--preset", "--fmu") for a in sweep_args):
        parser.exit(1, parser.format_usage() + "error: say what to sweep: --preset NAME (roa, q_theta, r, "
                    "pivot_friction, cart_friction), --fmu FMU --vary NAME=LO:HI:N, or --plan PLAN.json\n")
    if not Path(args.cli).is_file():
        parser.exit(1, f"error: the pendulum-fmu binary {args.cli} does not exist: build it with "
                       "`cargo build --release` (or give --cli)\n")
    if args.chunk is not None and args.chunk < 1:
        parser.exit(1, f"error: --chunk {args.chunk}: a chunk needs at least 1 point\n")
    # The CLI checks --map too (two axes), before anything runs.
    plan = make_plan(args.cli, sweep_args + (["--map", args.map] if args.map else []), args.plan)
    if plan.get("system"):
        parser.exit(1, "error: this entry point runs sweeps of one FMU; the plant + controller system sweep "
                       "(preset sampled) runs with `pendulum-fmu sweep`\n")
    if args.engine == "native":
        warn_unless_portable(args.cli)
    client, cluster = start_client(args)
    try:
        rows = run_sweep(client, plan, args.engine, args.cli, args.chunk, 0 if args.scheduler else args.workers)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    output = Path(args.output)
    write_csv(plan, rows, output)
    n_axes = len(plan["axes"])
    counts = ", ".join(f"{sum(outcome_of(r, n_axes) == o for r in rows)} {o}"
                       for o in ("balanced", "fell", "diverged", "refused", "lost"))
    print(f"wrote {output} ({len(rows)} runs: {counts}; {time.perf_counter() - started:.2f} s)")
    if args.map:
        run = subprocess.run([args.cli, "sweep", *sweep_args, "--from-csv", str(output), "--map", args.map])
        if run.returncode != 0:
            return run.returncode
    lost = sum(outcome_of(r, n_axes) == "lost" for r in rows)
    return 1 if lost else 0


if __name__ == "__main__":
    sys.exit(main())
