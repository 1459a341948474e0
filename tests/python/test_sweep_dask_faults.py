"""Faults in a Dask sweep (examples/sweep_dask.py): a worker killed in the middle of a chunk costs a
retry, never a result (every point is classified as in the Rust sweep); a chunk that fails on
every retry is written as `lost` with the reason, never as a classification."""

import os
import signal
import subprocess
import sys
import time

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
    module = load_dask_script()
    import json
    plan_path = tmp_path / "plan.json"
    subprocess.run([str(CLI), "sweep", "--fmu", str(FMU), "--vary", "theta=0:1:4", "--plan", str(plan_path)],
                   check=True, cwd=ROOT, capture_output=True)
    plan = json.loads(plan_path.read_text())
    binary = tmp_path / "pendulum-fmu"
    binary.write_text(FAULTY[fault])
    binary.chmod(0o755)
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None)
    try:
        with Client(cluster) as client:
            rows = module.run_sweep(client, plan, "native", str(binary), chunk=4 if fault == "kills its worker" else 2)
            # The nanny restarts a killed worker; closing the cluster in the middle of that restart
            # was seen to hang distributed's close for good, so let the new worker come up first.
            client.wait_for_workers(1, timeout=120)
    finally:
        cluster.close(timeout=120)
    assert len(rows) == 4
    outcomes = [r.split(",")[1] for r in rows]
    assert outcomes == ["lost"] * 4, rows
    reason = "exit status 3): error: out of luck" if fault == "fails" else "KilledWorker"
    assert all(reason in r for r in rows), rows
    assert [float(r.split(",")[0]) for r in rows] == [p[0] for p in plan["points"]]
