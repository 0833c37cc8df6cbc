"""Sweeps: any Executor, atomic per-point files, resume after a kill, continuation order."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from wavefamily import store
from wavefamily.chain.sweep import SOURCES, continuation_sweep, point_path, sweep
from wavefamily.scene import Effects, Filament, Observe, Run, Scene, Steady

ROOT = Path(__file__).resolve().parents[1]


def _scenes(n=4, t_max=200.0):
    return [Scene(name=f"p{i}", filament=Filament(links=12), effects=Effects(dimension=2, h=0.1 * i or None),
                  run=Run(t_max=t_max, window=t_max / 2, steady=None), observe=Observe(quantities=("Rc_mid",)))
            for i in range(n)]


def test_sweep_with_a_thread_pool_and_with_the_default_process_pool(tmp_path):
    scenes = _scenes(2, t_max=60.0)
    a = sweep(scenes, tmp_path / "a", executor=ThreadPoolExecutor(2))
    b = sweep(scenes, tmp_path / "b", max_workers=2)  # default: a local process pool
    for pa, pb in zip(a, b):
        assert pa.computed and pb.computed and pa.summary["Rc_mid"] == pb.summary["Rc_mid"]
    again = sweep(scenes, tmp_path / "a", executor=ThreadPoolExecutor(2))
    assert not any(p.computed for p in again)  # read back, not recomputed
    rec = __import__("json").loads(point_path(tmp_path / "a", scenes[0]).read_text())
    assert rec["version"] == __import__("wavefamily").__version__ and rec["scene"] == scenes[0].to_dict()
    assert rec["fingerprint"] == store.fingerprint(*SOURCES) and store.verify(rec) is None


def test_a_damaged_point_is_recomputed_and_force_recomputes_all(tmp_path):
    scenes = _scenes(2, t_max=8.0)
    first = sweep(scenes, tmp_path, executor=ThreadPoolExecutor(1))
    path = point_path(tmp_path, scenes[0])
    path.write_bytes(b"\x00garbage")  # what blocked its figure on every rerun before the store
    with pytest.warns(store.StoreWarning, match=path.name):
        again = sweep(scenes, tmp_path, executor=ThreadPoolExecutor(1))
    assert [p.computed for p in again] == [True, False]
    np.testing.assert_array_equal(again[0].final_state, first[0].final_state)  # deterministic: same numbers
    forced = sweep(scenes, tmp_path, executor=ThreadPoolExecutor(1), force=True)
    assert all(p.computed for p in forced)


def test_a_killed_sweep_resumes_without_recomputing_finished_points(tmp_path):
    out = tmp_path / "sweep"
    script = textwrap.dedent(f"""
        import sys; sys.path.insert(0, {str(ROOT)!r}); sys.path.insert(0, {str(Path(__file__).parent)!r})
        from concurrent.futures import ThreadPoolExecutor
        from test_chain_sweep import _scenes
        from wavefamily.chain.sweep import sweep
        sweep(_scenes(t_max=80.0), {str(out)!r}, executor=ThreadPoolExecutor(1))
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    try:
        deadline = time.time() + 60
        while time.time() < deadline and len(list(out.glob("point-*.json"))) < 1:
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    done_before = {p.name: p.stat().st_mtime_ns for p in out.glob("point-*.json")}
    assert 1 <= len(done_before) < 4, "kill the sweep after its first point and before its last"
    points = sweep(_scenes(t_max=80.0), out, executor=ThreadPoolExecutor(1))
    assert sum(p.computed for p in points) == 4 - len(done_before)
    for name, mtime in done_before.items():
        assert (out / name).stat().st_mtime_ns == mtime  # finished points untouched
    assert all(p.summary["status"] == "fixed_time" for p in points)
    assert not list(out.glob("*.tmp"))  # no half-written point left visible


def test_continuation_sweep_starts_each_point_from_the_previous_state(tmp_path):
    scenes = _scenes(3, t_max=60.0)
    pts = continuation_sweep(scenes, tmp_path)
    from wavefamily.chain.simulate import simulate

    second = simulate(scenes[1], initial=pts[0].final_state, raise_on_failure=False)
    np.testing.assert_array_equal(second.final_state, pts[1].final_state)
    assert not any(p.computed for p in continuation_sweep(scenes, tmp_path))
    assert not point_path(tmp_path, scenes[1]).exists()  # continuation points are keyed by their past
