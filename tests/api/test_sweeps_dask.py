"""The sweep runner on Dask: the same results, cache and resume as the process pool, and a worker killed
mid-sweep costs only its runs."""
import os
import signal
import threading
import time

import numpy as np
import pytest

from locotest import experiments as ex
from locotest.experiments import runner

distributed = pytest.importorskip("distributed")

# short walks on two engines: enough to compare bit for bit, cheap on two cores
JOBS = [ex.walk_config(e, "instant", s, seconds=1.0) for e in ("ode", "ode-quick") for s in ("normal", "happy")]


def _same(a, b):
    """Two walk results equal in everything but the wall time they took."""
    assert a.keys() == b.keys()
    for k in a:
        if k == "wall_seconds":
            continue
        if k == "recording":
            assert a[k].keys() == b[k].keys()
            for f in a[k]:
                assert np.array_equal(a[k][f], b[k][f]), f"recording field {f} differs"
        else:
            assert a[k] == b[k], f"{k}: {a[k]!r} != {b[k]!r}"


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        with distributed.Client(c) as client:
            yield c, client


def test_dask_gives_the_process_pools_results_and_cache(tmp_path, cluster):
    _, client = cluster
    pool = ex.Sweep(cache_dir=None, processes=2, progress=False).run(ex.run_walk, JOBS)
    dask_sweep = ex.Sweep(cache_dir=tmp_path, client=client, progress=False)
    assert dask_sweep.backend == "dask"
    on_dask = dask_sweep.run(ex.run_walk, JOBS, "walks")
    for a, b in zip(pool, on_dask):
        _same(a, b)
    files = sorted((tmp_path / "run_walk").glob("*.pkl"))
    assert len(files) == len(JOBS)
    # the cache the Dask sweep wrote is the one every back end reads: nothing is recomputed
    again = ex.Sweep(cache_dir=tmp_path, processes=1, progress=False).run(ex.run_walk, JOBS)
    assert [r["wall_seconds"] for r in again] == [r["wall_seconds"] for r in on_dask]
    # resume: one result lost, one run again on the cluster
    files[0].unlink()
    resumed = ex.Sweep(cache_dir=tmp_path, client=client, progress=False).run(ex.run_walk, JOBS)
    assert sum(r["wall_seconds"] != f["wall_seconds"] for r, f in zip(resumed, on_dask)) == 1
    for a, b in zip(pool, resumed):
        _same(a, b)
    # the tidy table has one row per run and the configuration as columns
    t = dask_sweep.tidy()
    assert len(t) == len(JOBS) and {"engine", "style", "dt", "seconds", "fell", "gait_steps"} <= set(t.columns)


def test_a_killed_worker_costs_only_its_runs(tmp_path, cluster):
    cl, client = cluster
    jobs = [ex.walk_config("ode", "instant", "normal", seconds=s) for s in (1.5, 1.6, 1.7, 1.8, 1.9, 2.0, 2.1, 2.2)]
    reference = ex.Sweep(cache_dir=None, processes=1, progress=False).run(ex.run_walk, jobs)
    client.wait_for_workers(2, timeout=60)
    pids = client.run(os.getpid)
    out, errors = {}, []

    def sweep():
        try:
            out["results"] = ex.Sweep(cache_dir=tmp_path, client=client, progress=False).run(ex.run_walk, jobs)
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    t = threading.Thread(target=sweep)
    t.start()
    # once a result is in, kill a worker that is running another
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and time.monotonic() < deadline and t.is_alive():
        if list((tmp_path / "run_walk").glob("*.pkl")):
            busy = [w for w, keys in client.processing().items() if keys and w in pids]
            if busy:
                killed = busy[0]
                os.kill(pids[killed], signal.SIGKILL)
                break
        time.sleep(0.02)
    t.join(timeout=300)
    assert not errors, errors
    assert killed is not None, "no worker was busy to kill: the sweep finished too early"
    results = out["results"]
    assert len(results) == len(jobs)
    for a, b in zip(reference, results):
        _same(a, b)
    # the killed worker is gone (its nanny starts another)
    with pytest.raises(ProcessLookupError):
        os.kill(pids[killed], 0)


def test_a_worker_with_another_build_is_refused():
    env = runner.environment()
    with pytest.raises(runner.BuildMismatchError, match="python"):
        runner._run_checked(lambda job: job, {}, dict(env, python="0" * 64))
    assert runner._run_checked(lambda job: job, {"a": 1}, env) == {"a": 1}
    libs = dict(env["libraries"])
    first = sorted(libs)[0]
    with pytest.raises(runner.BuildMismatchError, match="libraries"):
        runner._run_checked(lambda job: job, {}, dict(env, libraries={**libs, first: "another 0.0"}))
    # an engine registered at run time in the client only is no mismatch
    assert runner._run_checked(lambda job: job, {"a": 1}, dict(env, libraries={**libs, "my-engine": "mine 1"})) == {"a": 1}


def test_one_back_end_at_a_time():
    with pytest.raises(ValueError, match="one of client, scheduler and workers"):
        ex.Sweep(scheduler="tcp://127.0.0.1:8786", workers=2)
    with pytest.raises(ValueError, match="workers must be an integer >= 1"):
        ex.Sweep(workers=0)
    assert ex.Sweep(processes=1).backend == "inline" and ex.Sweep(processes=2).backend == "processes"


def test_the_cache_key_covers_a_run_function_outside_the_package(tmp_path, monkeypatch):
    mod = tmp_path / "my_runs.py"
    mod.write_text("def run(job):\n    return job['x']\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib
    import my_runs
    before = runner._outside_sources(my_runs.run)
    assert before
    mod.write_text("def run(job):\n    return job['x'] + 1\n")
    importlib.reload(my_runs)
    assert runner._outside_sources(my_runs.run) != before
