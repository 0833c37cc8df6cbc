"""Independent study points in parallel (issue 14): same numbers as serial, memo reused, stored
as each point finishes."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from wavefamily import store
from wavefamily.chain import studies
from wavefamily.chain.studies import StudySettings, h_sweep, refinement, run_points
from wavefamily.chain.sweep import JOBS_ENV, point_jobs

# tiny runs: 8-12 links, a few hundred steps (fixed time, no steady-state test), ~1 s in total
FAST = StudySettings(dt=0.05, t_max=10.0, window=5.0, rtol=1e-4, dimension=2)


def _memo(tmp_path, name="m"):
    return store.Memo(tmp_path / name, "test-fingerprint")


def test_refinement_in_a_process_pool_equals_serial_and_is_stored_point_by_point(tmp_path):
    serial = refinement(3.0, [6, 8], settings=FAST, max_workers=1)
    memo = _memo(tmp_path)
    pooled = refinement(3.0, [6, 8], settings=FAST, memo=memo, max_workers=2)
    # every point is its own deterministic run from the seeded start: bit-identical, whatever the workers
    for k in ("Rc_mid", "period", "alpha"):
        np.testing.assert_array_equal(serial[k], pooled[k])
    assert memo.misses == 2 and len(list((tmp_path / "m").glob("memo-*.json"))) == 2
    again_memo = _memo(tmp_path)
    calls = []
    lines = []
    again = refinement(3.0, [6, 8], settings=FAST, memo=again_memo, executor=_Recording(calls),
                       progress=lambda msg, i, n: lines.append((i, n)))
    assert calls == [] and again_memo.hits == 2  # read back, nothing submitted
    assert sorted(lines) == [(1, 2), (2, 2)]
    np.testing.assert_array_equal(again["Rc_mid"], serial["Rc_mid"])


class _Recording(ThreadPoolExecutor):
    def __init__(self, calls):
        super().__init__(1)
        self.calls = calls

    def submit(self, fn, *args, **kwargs):
        self.calls.append(args)
        return super().submit(fn, *args, **kwargs)


def test_h_sweep_uses_the_given_executor_longest_first_and_keeps_the_order_of_h(tmp_path):
    calls = []
    hs = [0.0, 0.2]
    pts = h_sweep(hs, links=8, settings=FAST, memo=_memo(tmp_path), executor=_Recording(calls))
    assert [p["h"] for p in pts] == hs and all(p["links"] == 8 for p in pts)
    assert len(calls) == 2
    # the same points serially (the memo-less path), one by one
    for h, p in zip(hs, pts):
        ref = studies.run_point(studies.chain_scene(links=8, h=h, settings=FAST))
        assert ref["Rc_mid"] == p["Rc_mid"] and ref["period"] == p["period"]
    # longest first: 12 links before 8 at the same step
    calls.clear()
    run_points([studies.chain_scene(links=n, settings=FAST) for n in (8, 12)], executor=_Recording(calls))
    assert [c[0]["filament"]["links"] for c in calls] == [12, 8]


def test_point_jobs_reads_the_environment_and_refuses_nothing_silently(monkeypatch):
    monkeypatch.delenv(JOBS_ENV, raising=False)
    assert point_jobs() == 1  # a library call is serial unless asked
    monkeypatch.setenv(JOBS_ENV, "3")
    assert point_jobs() == 3 and point_jobs(2) == 2
    monkeypatch.setenv(JOBS_ENV, "many")
    assert point_jobs() == 1  # unreadable: serial, never an error in a worker


def test_a_failing_point_propagates_from_the_pool(tmp_path, monkeypatch):
    def boom(scene_dict):
        raise RuntimeError("point failed")

    monkeypatch.setattr(studies, "_simulate_point", boom)
    with pytest.raises(RuntimeError, match="point failed"):
        run_points([studies.chain_scene(links=n, settings=FAST) for n in (6, 8)], _memo(tmp_path),
                   executor=ThreadPoolExecutor(2))
    assert not list((tmp_path / "m").glob("memo-*.json"))  # nothing half-stored
