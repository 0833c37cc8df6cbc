"""The figure framework: memos resume, data round-trips, a failing figure loses no other."""

import json
import sys
import numpy as np
import pytest

from wavefamily.figures import _framework as fw
from wavefamily.figures import reproduce


def test_memo_computes_once(tmp_path):
    ctx = fw.Context("t", tmp_path, stream=None)
    calls = []

    def fn():
        calls.append(1)
        return {"x": np.arange(3), "y": 2.5}

    a = ctx.memo({"p": 1}, fn)
    b = fw.Context("t", tmp_path, stream=None).memo({"p": 1}, fn)  # a fresh run: resumes from disk
    assert calls == [1] and a == b == {"x": [0, 1, 2], "y": 2.5}


def test_memo_recovers_from_a_truncated_file(tmp_path):
    ctx = fw.Context("t", tmp_path, stream=None)
    path = ctx._memo.path({"p": 2})
    path.write_text('{"key": {"p": 2}, "val')  # what an interrupt mid-write would leave
    with pytest.warns(UserWarning, match=path.name):  # a StoreWarning naming the file
        assert ctx.memo({"p": 2}, lambda: {"v": 1}) == {"v": 1}


def test_data_round_trip(tmp_path):
    data = fw.FigureData(tables={"a": {"x": np.linspace(0, 1, 5), "y": np.arange(5.0)}}, meta={"m": 1},
                         comparisons=(fw.Comparison("s", "1", 1.0, 0.1, "exact", True),))
    fw.write_data(data, tmp_path, "fig", {"key": "k"})
    back, record = fw.read_data(tmp_path, "fig")
    np.testing.assert_array_equal(back.tables["a"]["x"], data.tables["a"]["x"])  # repr() keeps all 17 digits
    assert back.comparisons == data.comparisons and record["key"] == "k"


def test_ragged_table_rejected():
    with pytest.raises(ValueError, match="equal length"):
        fw.FigureData(tables={"a": {"x": np.zeros(3), "y": np.zeros(4)}})


FAKE = """
import numpy as np
from wavefamily.figures import _framework as fw
NAME, PAPER_LABEL, TITLE = {name!r}, None, {name!r}
def params(level):
    return {{"level": level}}
def compute(params, ctx):
    if {fail!r}:
        raise RuntimeError("boom")
    return fw.FigureData(tables={{"t": {{"x": np.arange(3.0)}}}})
def plot(data, stem):
    for suffix in (".png", ".pdf"):
        stem.with_suffix(suffix).write_bytes(b"x")
"""


def _fake_figure(name, fail, folder=None):
    """A figure module written as a real file (its source is what the store fingerprints)."""
    import importlib
    import tempfile
    from pathlib import Path

    folder = Path(folder or tempfile.mkdtemp())
    mod_name = f"wavefamily_testfig_{name}"
    (folder / f"{mod_name}.py").write_text(FAKE.format(name=name, fail=fail))
    if str(folder) not in sys.path:
        sys.path.insert(0, str(folder))
    sys.modules.pop(mod_name, None)
    importlib.invalidate_caches()
    importlib.import_module(mod_name)
    return mod_name


def test_one_failure_keeps_the_others(tmp_path, monkeypatch):
    good, bad = _fake_figure("good", False), _fake_figure("bad", True)
    monkeypatch.setattr(reproduce, "short_name", lambda m: m.rsplit("_", 1)[1])
    res = reproduce.run_figures([bad, good], "quick", tmp_path, stream=None)
    assert [r["status"] for r in res] == ["failed", "computed"]
    assert "boom" in (tmp_path / "logs" / "bad.err").read_text()
    assert (tmp_path / "good.png").exists() and json.loads((tmp_path / "data" / "good.json").read_text())["level"] == "quick"
    # the CPU seconds are recorded beside the wall seconds (a process cannot use more CPU than
    # wall time with one thread; 0.5 s of slack for the resolution of the two clocks)
    rec = json.loads((tmp_path / "data" / "good.json").read_text())
    assert 0.0 <= rec["compute_cpu_seconds"] <= rec["compute_seconds"] + 0.5
    assert 0.0 <= res[1]["cpu_seconds"] <= res[1]["seconds"] + 0.5
    # a second run reuses the cached data rather than recomputing it
    res2 = reproduce.run_figures([good], "quick", tmp_path, stream=None)
    assert res2[0]["status"] == "reused"
    # a failure log left by an earlier run of a figure that now succeeds is removed (it would
    # describe a state the folder is no longer in); the failing figure's log stays
    (tmp_path / "logs" / "good.err").write_text("stale")
    reproduce.run_figures([bad, good], "quick", tmp_path, stream=None)
    assert not (tmp_path / "logs" / "good.err").exists() and (tmp_path / "logs" / "bad.err").exists()


def test_report_lists_comparisons_failures_and_errata(tmp_path, monkeypatch):
    from wavefamily.figures import report

    good = _fake_figure("good", False)
    monkeypatch.setattr(reproduce, "short_name", lambda m: m.rsplit("_", 1)[1])
    res = reproduce.run_figures([good], "quick", tmp_path, stream=None)
    data, record = fw.read_data(tmp_path / "data", "good")
    # give the record a comparison, as a real figure would
    data = fw.FigureData(tables=data.tables, meta={"level_note": "cut N", "report_section": "costs",
                                                   "report_markdown": "**bead chain** | 1 s |"},
                         comparisons=(fw.Comparison("beta (Eq. R)", "0.05 +- 0.0005", 0.0501, 1e-4, "BVP", True),))
    fw.write_data(data, tmp_path / "data", "good", record)
    res.append({"name": "gone", "status": "failed", "error": "RuntimeError: boom"})
    text = report.write_report(tmp_path, "quick", res).read_text()
    assert "| beta (Eq. R) | 0.05 +- 0.0005 | 0.0501 ± 0.0001 | BVP | yes | this run |" in text
    assert "**Computed in this run**" in text and "No number here" not in text
    assert "`gone`: failed: RuntimeError: boom" in text
    assert "*This level:* cut N" in text
    assert "## Errata found in the paper" in text
    assert "## What accuracy costs" in text and "**bead chain** | 1 s |" in text


def test_parallel_run_isolates_a_failure_and_keeps_the_order(tmp_path, monkeypatch):
    good, bad, other = _fake_figure("good", False), _fake_figure("bad", True), _fake_figure("other", False)
    monkeypatch.setattr(reproduce, "short_name", lambda m: m.rsplit("_", 1)[1])
    res = reproduce.run_figures([bad, good, other], "quick", tmp_path, stream=None, jobs=2)  # a process pool
    assert [(r["name"], r["status"]) for r in res] == [("bad", "failed"), ("good", "computed"), ("other", "computed")]
    assert "boom" in (tmp_path / "logs" / "bad.err").read_text()


def test_figures_sharing_points_run_in_one_task_and_timers_run_alone():
    from wavefamily.figures import FIGURES, short_name

    tasks = [[short_name(m) for m in t] for t in reproduce._tasks(FIGURES)]
    assert ["rad_curv_vs_h", "period_vs_h"] in tasks  # period_vs_h reuses rad_curv_vs_h's points
    assert sorted(n for t in tasks for n in t) == sorted(short_name(m) for m in FIGURES)
    # work_precision times methods in CPU time, so it may share the machine: it is pooled
    assert "work_precision" not in reproduce.EXCLUSIVE


def test_work_precision_times_cpu_not_wall():
    # its timer counts this process's CPU: a 0.3 s sleep costs (almost) none of it, a wall-time
    # clock would report >= 0.3 s (the bound 0.1 s leaves room for a loaded machine's overhead)
    import time

    from wavefamily.figures import work_precision

    out, secs = work_precision._timed(lambda: time.sleep(0.3) or 7)
    assert out == 7 and 0.0 <= secs < 0.1


def test_work_precision_chain_rows_compare_each_run_with_the_rk4_of_its_own_step():
    # a compiled RK4 reference (2 s) whose numpy cost is 200 s: each chain row's speedup is
    # against the numpy RK4 (the verdict's comparison) and against the RK4 of its own step;
    # IMEX Euler has no compiled step, so its own RK4 is the numpy one; the continuum BVP row is
    # not a chain run.  Exact arithmetic on the given seconds (ratios of binary fractions).
    from wavefamily.figures import work_precision as wp

    p = {"chain_links": 16, "chain_dim": 2}
    ref = {"Rc_mid": 2.0, "period": 16.0, "seconds": 2.0, "kernel": "c", "numpy_seconds": 200.0,
           "numpy_note": "x"}
    raw = [{"setting": "sbdf2 dt 0.1", "Rc_mid": 2.0 * (1 + 2**-10), "period": 16.0, "seconds": 0.125, "unit": "s",
            "kernel": "c"},
           {"setting": "imex_euler dt 0.05", "Rc_mid": 2.0, "period": 16.0 * (1 - 2**-7), "seconds": 0.5, "unit": "s",
            "kernel": "numpy"},
           {"setting": "continuum BVP", "Rc_mid": 2.0, "period": 16.0, "seconds": 0.25, "unit": "s"}]
    rows = wp._chain_rows(p, ref, raw)
    assert [r["seconds"] for r in rows[:2]] == [2.0, 200.0] and rows[0]["speedup"] == 100.0
    sb, im, bvp = rows[2:]
    assert (sb["error"], sb["speedup"], sb["speedup_same"]) == (2**-10, 1600.0, 16.0)
    assert (im["error"], im["speedup"], im["speedup_same"]) == (2**-7, 400.0, 400.0)
    assert bvp["speedup"] == 800.0 and "speedup_same" not in bvp
    # with the numpy kernel there is one reference row and both ratios are the same
    ref_np = dict(ref, seconds=200.0, kernel="numpy")
    rows = wp._chain_rows(p, ref_np, raw[:1])
    assert len(rows) == 2 and rows[1]["speedup"] == rows[1]["speedup_same"] == 1600.0


def test_context_probe_reads_without_computing(tmp_path):
    # probe: None where nothing is stored (and nothing is written), the memo's value once stored;
    # under force, a record of an earlier run is not served (it would be recomputed)
    ctx = fw.Context("p", tmp_path / "cache", stream=None, fingerprint="f1")
    key = {"point": 1}
    assert ctx.probe(key) is None and not (tmp_path / "cache").exists()
    assert ctx.memo(key, lambda: {"v": [1.5]}) == {"v": [1.5]}
    assert ctx.probe(key) == {"v": [1.5]}
    later = fw.Context("p", tmp_path / "cache", stream=None, fingerprint="f1", force=True)
    assert later.probe(key) is None
