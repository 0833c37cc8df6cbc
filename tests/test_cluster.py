"""Collective sweeps on a real dask.distributed cluster (optional extra `[cluster]`: dask[distributed]):
a LocalCluster of two worker processes runs the sweep; one worker process is killed (SIGKILL) while it
computes a point; the sweep stops with dask's KilledWorker, the finished points are on disk, and the
next call reuses them, recomputes the rest, and gives the numbers of an uninterrupted serial sweep.
Reference: the same points run serially in this process (map_points' serial path)."""
import os
import signal

import pytest

distributed = pytest.importorskip("distributed")


def _specs():
    from wavefamily.chain.collective import point_spec

    # four small forests (8 links; 1, 4, 4, 9 filaments), each a few seconds on a loaded machine
    return [point_spec(n_side=1, spacing=1.0, t_max=30.0, links=8),
            point_spec(n_side=2, spacing=2.0, t_max=30.0, links=8),
            point_spec(n_side=2, spacing=6.0, t_max=30.0, links=8, seed=1),
            point_spec(n_side=3, spacing=2.5, t_max=30.0, links=8)]


_KEYS = ("status", "steps", "F", "omega", "coherence", "polar", "swirl", "contacts", "series", "rate_ratio", "patterns")


@pytest.mark.slow
def test_sweep_on_local_cluster_resumes_after_a_worker_is_killed(tmp_path):
    import dask
    from distributed import Client, LocalCluster

    from wavefamily.chain.collective import collective_sweep

    specs = _specs()
    ref = collective_sweep(specs, tmp_path / "serial", max_workers=1)
    assert all(g["computed"] for g in ref)
    out = tmp_path / "cluster"
    killed = []
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):  # a lost task fails the sweep at once
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                          silence_logs=50) as cluster, Client(cluster) as client:
            pids = client.run(os.getpid)  # worker address -> its process id

            def kill_a_busy_worker(line):
                if killed:
                    return
                busy = [w for w, keys in client.processing().items() if keys]
                if busy:
                    os.kill(pids[busy[0]], signal.SIGKILL)
                    killed.append(busy[0])

            with pytest.raises(distributed.KilledWorker):
                collective_sweep(specs, out, executor=client.get_executor(pure=False), progress=kill_a_busy_worker)
            assert killed, "no worker was busy after the first point: nothing was killed"
            stored = len(list(out.glob("collective-*.json")))
            assert 1 <= stored < len(specs)  # the first point (and any finished before the kill) is on disk
            client.wait_for_workers(2, timeout=60)  # the nanny restarts the killed worker
            again = collective_sweep(specs, out, executor=client.get_executor(pure=False))
    assert sum(not g["computed"] for g in again) == stored  # finished points reused, the rest recomputed
    for a, b in zip(again, ref):  # deterministic runs: the same numbers exactly
        assert {k: a.get(k) for k in _KEYS} == {k: b.get(k) for k in _KEYS}
