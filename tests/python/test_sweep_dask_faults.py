"""Faults in a Dask sweep (examples/sweep_dask.py): a worker killed in the middle of a chunk costs a
retry, never a result (every point is classified as in the Rust sweep); a chunk that fails on
every retry is written as `lost` with the reason, never as a classification."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from dask.distributed import Client, LocalCluster

from test_sweep import CLI, DASK_SCRIPT, FMU, ROOT, load_dask_script, read, sweep


def chunks_running(client):
    """{worker address: the chunk tasks the scheduler has given it}."""
    return {w: [k for k in keys if "native_chunk" in str(k)] for w, keys in client.processing().items()}


def test_a_worker_killed_mid_chunk_costs_a_retry_and_every_point_is_classified_as_in_rust(tmp_path):
    axes, rust = sweep(tmp_path, "--preset", "roa", "--grid", "41")
    out = tmp_path / "dask.csv"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        pids = client.run(os.getpid)
        sweep_run = subprocess.Popen([sys.executable, str(DASK_SCRIPT), "--cli", str(CLI), "--scheduler",
                                      cluster.scheduler_address, "--preset", "roa", "--grid", "41", "--chunk", "300",
                                      "--output", str(out)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True)
        killed = None
        while killed is None and sweep_run.poll() is None:
            busy = [w for w, chunks in chunks_running(client).items() if chunks]
            if busy:
                killed = busy[0]
                os.kill(pids[killed], signal.SIGKILL)
            else:
                time.sleep(0.01)
        stdout, stderr = sweep_run.communicate(timeout=600)
        assert killed is not None, "the sweep ended before a chunk was seen running"
        # The nanny started a new worker process in place of the killed one.
        assert pids[killed] not in client.run(os.getpid).values()
    assert sweep_run.returncode == 0, stdout + stderr
    assert "0 lost" in stdout
    assert read(out) == (axes, rust)
    assert out.read_text() == (tmp_path / "sweep.csv").read_text()


# Stand-ins for the sweep binary: one fails, one takes its worker down with it, every time.
FAULTY = {
    "fails": "#!/bin/sh\necho 'error: out of luck' >&2\nexit 3\n",
    "kills its worker": "#!/bin/sh\nkill -9 $PPID\nsleep 5\n",
}


@pytest.mark.parametrize("fault", sorted(FAULTY))
def test_a_chunk_that_fails_on_every_retry_is_lost_with_the_reason(tmp_path, fault):
    import json
    plan_path = tmp_path / "plan.json"
    subprocess.run([str(CLI), "sweep", "--fmu", str(FMU), "--vary", "theta=0:1:4", "--plan", str(plan_path)],
                   check=True, cwd=ROOT, capture_output=True)
    plan = json.loads(plan_path.read_text())
    binary = tmp_path / "pendulum-fmu"
    binary.write_text(FAULTY[fault])
    binary.chmod(0o755)
    # The cluster lives in a process of its own that ends with os._exit: after its worker was
    # killed again and again, distributed's LocalCluster.close was seen to hang for good (twice in
    # 2026-12-16's runs, also after waiting for the replacement worker). Its worker processes end
    # with their parent (distributed watches it).
    chunk = 4 if fault == "kills its worker" else 2
    program = f"""
import json, os, sys
sys.path.insert(0, {str(Path(__file__).parent)!r})
from dask.distributed import Client, LocalCluster
from test_sweep import load_dask_script
cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None)
rows = load_dask_script().run_sweep(Client(cluster), json.loads(open({str(plan_path)!r}).read()),
                                    "native", {str(binary)!r}, chunk={chunk})
print(json.dumps(rows), flush=True)
os._exit(0)
"""
    run = subprocess.run([sys.executable, "-c", program], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    rows = json.loads(run.stdout.strip().splitlines()[-1])
    assert len(rows) == 4
    outcomes = [r.split(",")[1] for r in rows]
    assert outcomes == ["lost"] * 4, rows
    reason = "exit status 3): error: out of luck" if fault == "fails" else "KilledWorker"
    assert all(reason in r for r in rows), rows
    assert [float(r.split(",")[0]) for r in rows] == [p[0] for p in plan["points"]]
