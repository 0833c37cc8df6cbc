"""The result store: fingerprints follow the source, damaged records are never served, writes are atomic.

Each damage test writes a good record through the real code path (a cheap figure run by
``reproduce.run_figures``, or a memo), damages it one way, and checks that the rerun recomputes
(status "computed", the memo function called again) with a StoreWarning naming the damaged file.
"""

import importlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from wavefamily import store
from wavefamily.figures import _framework as fw
from wavefamily.figures import reproduce

ROOT = Path(__file__).resolve().parents[1]

# --------------------------------------------------------------------------------------------
# fingerprints


def _package(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("import math\n\ndef f():\n    from pkg.sub import b  # a lazy import counts\n    return b.g()\n")
    (pkg / "sub" / "b.py").write_text("from . import c\n\ndef g():\n    return c.h() + 1\n")
    (pkg / "sub" / "c.py").write_text("def h():\n    return 1\n")
    (pkg / "other.py").write_text("X = 1\n")
    return pkg


def test_closure_follows_lazy_and_relative_imports(tmp_path):
    pkg = _package(tmp_path)
    assert store.module_closure("pkg.a", root=pkg) == ["pkg", "pkg.a", "pkg.sub", "pkg.sub.b", "pkg.sub.c"]


def test_fingerprint_changes_exactly_with_the_source_that_computes(tmp_path):
    pkg = _package(tmp_path)
    fp0 = store.fingerprint("pkg.a", root=pkg)
    (pkg / "other.py").write_text("X = 2\n")  # not imported by pkg.a: same key
    assert store.fingerprint("pkg.a", root=pkg) == fp0
    (pkg / "sub" / "c.py").write_text("def h():\n    return 2\n")  # two imports deep: a new key
    fp1 = store.fingerprint("pkg.a", root=pkg)
    assert fp1 != fp0
    (pkg / "sub" / "c.py").write_text("def h():\n    return 1\n")  # back: the old key again
    assert store.fingerprint("pkg.a", root=pkg) == fp0


def test_figure_fingerprints_cover_their_solvers():
    closure = store.module_closure("wavefamily.figures.alpha_vs_e")
    # the closed form and the BVP continuation it overlays (imported inside compute())
    assert {"wavefamily.pendulum", "wavefamily.continuation.waves", "wavefamily.bvp.solve"} <= set(closure)
    assert "wavefamily.cli" not in closure and "wavefamily.figures.report" not in closure
    assert "wavefamily.chain.simulate" in store.module_closure("wavefamily.figures.rad_curv_vs_h")


# --------------------------------------------------------------------------------------------
# memos


def _memo(tmp_path, **kw):
    return store.Memo(tmp_path, "fp-test", **kw)


def _damage_garbage(path):
    path.write_bytes(b"\x00\xff\xfe garbage \x80")


def _damage_wrong_type(path):
    path.write_text("[1, 2, 3]")


def _damage_edited_value(path):
    rec = json.loads(path.read_text())
    rec["value"]["y"] = 2.6  # an edit that keeps the JSON valid and the old checksum
    path.write_text(json.dumps(rec))


def _damage_truncated(path):
    text = path.read_bytes()
    path.write_bytes(text[: len(text) // 2])


@pytest.mark.parametrize("damage", [_damage_garbage, _damage_wrong_type, _damage_edited_value, _damage_truncated])
def test_a_damaged_memo_is_recomputed_with_a_warning_naming_it(tmp_path, damage):
    calls = []

    def fn():
        calls.append(1)
        return {"y": 2.5}

    memo = _memo(tmp_path)
    assert memo({"p": 1}, fn) == {"y": 2.5}
    path = memo.path({"p": 1})
    damage(path)
    with pytest.warns(store.StoreWarning, match=str(path.name)):
        assert _memo(tmp_path)({"p": 1}, fn) == {"y": 2.5}
    assert calls == [1, 1]
    assert store.read_json(path)["value"] == {"y": 2.5}  # healed: the next run is a hit
    assert _memo(tmp_path)({"p": 1}, fn) == {"y": 2.5} and calls == [1, 1]


def test_force_recomputes_a_good_memo_once_per_run(tmp_path):
    calls = []
    fn = lambda: calls.append(1) or {"y": len(calls)}  # noqa: E731
    _memo(tmp_path)({"p": 1}, fn)
    forced = _memo(tmp_path, force=True, run_id="run-2")
    assert forced({"p": 1}, fn) == {"y": 2}  # recomputed although the record was good
    assert _memo(tmp_path, force=True, run_id="run-2")({"p": 1}, fn) == {"y": 2}  # same run: reused
    assert calls == [1, 1]


def test_force_recomputes_a_garbage_memo(tmp_path):
    memo = _memo(tmp_path, force=True)
    _damage_garbage(memo.path({"p": 1}))
    with pytest.warns(store.StoreWarning):
        assert memo({"p": 1}, lambda: {"y": 1.0}) == {"y": 1.0}


def test_a_memo_of_another_fingerprint_is_not_served(tmp_path):
    store.Memo(tmp_path, "old-source")({"p": 1}, lambda: {"y": 1.0})
    assert store.Memo(tmp_path, "new-source")({"p": 1}, lambda: {"y": 2.0}) == {"y": 2.0}


# --------------------------------------------------------------------------------------------
# figure data through reproduce

FIG = """
import numpy as np
from wavefamily.figures import _framework as fw
NAME, PAPER_LABEL, TITLE = "storefig", None, "store test figure"
CALLS = []
def params(level):
    return {"level": level, "n": 5}
def compute(params, ctx):
    v = ctx.memo({"point": 1}, lambda: (CALLS.append(1), {"v": 0.25})[1])
    x = np.linspace(0.0, 1.0, params["n"])
    return fw.FigureData(tables={"t": {"x": x, "y": x * v["v"]}, "u": {"k": np.arange(3.0)}},
                         meta={"v": v["v"]},
                         comparisons=(fw.Comparison("v is 1/4", "0.25", v["v"], None, "exact",
                                                    fw.within(v["v"], 0.25, 1e-15)),))
def plot(data, stem):
    for suffix in (".png", ".pdf"):
        stem.with_suffix(suffix).write_bytes(b"x")
"""


@pytest.fixture
def fig(tmp_path, monkeypatch):
    src = tmp_path / "src"
    src.mkdir()
    (src / "wavefamily_storefig.py").write_text(FIG)
    monkeypatch.syspath_prepend(str(src))
    sys.modules.pop("wavefamily_storefig", None)
    importlib.invalidate_caches()
    mod = importlib.import_module("wavefamily_storefig")
    monkeypatch.setattr(reproduce, "short_name", lambda m: "storefig")
    out = tmp_path / "out"
    res = reproduce.run_figures([mod.__name__], "quick", out, stream=None)
    assert res[0]["status"] == "computed" and mod.CALLS == [1]
    return mod, out


def _rerun(mod, out, **kw):
    return reproduce.run_figures([mod.__name__], "quick", out, stream=None, **kw)[0]["status"]


def _csv(out, table="t"):
    return out / "data" / f"storefig__{table}.csv"


def _json(out):
    return out / "data" / "storefig.json"


def _edit_csv_value(out):
    p = _csv(out)
    p.write_text(p.read_text().replace("0.25", "0.26", 1))


def _cut_csv_row(out):
    p = _csv(out)
    lines = p.read_text().splitlines(keepends=True)
    p.write_text("".join(lines[:-1]))  # cut at a row boundary: still a valid CSV


def _edit_json_value(out):
    rec = json.loads(_json(out).read_text())
    rec["meta"]["v"] = 0.3
    _json(out).write_text(json.dumps(rec))


def _garbage_json(out):
    _damage_garbage(_json(out))


def _wrong_type_json(out):
    _json(out).write_text('"a string"')


def _garbage_csv(out):
    _damage_garbage(_csv(out, "u"))


def _delete_csv(out):
    _csv(out, "u").unlink()


@pytest.mark.parametrize("damage, damaged", [
    (_edit_csv_value, "storefig__t.csv"), (_cut_csv_row, "storefig__t.csv"), (_garbage_csv, "storefig__u.csv"),
    (_delete_csv, "storefig__u.csv"), (_edit_json_value, "storefig.json"), (_garbage_json, "storefig.json"),
    (_wrong_type_json, "storefig.json")])
def test_damaged_figure_data_is_recomputed_never_served(fig, damage, damaged):
    mod, out = fig
    assert _rerun(mod, out) == "reused"  # the good record is served
    damage(out)
    with pytest.warns(store.StoreWarning, match=damaged):
        assert _rerun(mod, out) == "computed"
    data, _ = fw.read_data(out / "data", "storefig")
    np.testing.assert_array_equal(data.tables["t"]["y"], np.linspace(0, 1, 5) * 0.25)
    assert data.meta["v"] == 0.25
    assert _rerun(mod, out) == "reused"  # healed


def test_an_edited_point_memo_of_a_figure_is_recomputed(fig):
    mod, out = fig
    memo = next((out / "cache" / "storefig").glob("memo-*.json"))
    _damage_edited_value_memo(memo)
    with pytest.warns(store.StoreWarning, match=memo.name):
        assert _rerun(mod, out, force=True) == "computed"
    assert mod.CALLS == [1, 1]


def _damage_edited_value_memo(path):
    rec = json.loads(path.read_text())
    rec["value"]["v"] = 0.5
    path.write_text(json.dumps(rec))


def test_force_recomputes_the_figure_and_its_memos(fig):
    mod, out = fig
    assert _rerun(mod, out, force=True) == "computed"
    assert mod.CALLS == [1, 1]  # the point memo too, not only the figure


def test_a_changed_source_is_not_served_old_numbers(fig, tmp_path):
    mod, out = fig
    path = Path(mod.__file__)
    path.write_text(path.read_text().replace('"n": 5', '"n": 5, "changed": 1'))
    store._PARSED.clear()
    assert _rerun(mod, out) == "computed"  # the fingerprint of the module changed


CRASH = """
import os, sys
sys.path[:0] = [{root!r}, {src!r}]
import numpy as np
from wavefamily import store
from wavefamily.figures import _framework as fw
real, n = store._write_bytes, [0]
def crashing(path, data):
    real(path, data)
    n[0] += 1
    if n[0] == {after}:
        os._exit(9)  # a kill between files: no cleanup, no finally
store._write_bytes = crashing
data = fw.FigureData(tables={{"t": {{"x": np.linspace(0, 1, 5), "y": np.full(5, 7.0)}}, "u": {{"k": np.ones(3)}}}})
fw.write_data(data, {data!r}, "storefig", {{"key": "other"}})
"""


@pytest.mark.parametrize("after", [1, 2])
def test_a_kill_between_the_files_of_a_figure_leaves_nothing_served(fig, after):
    mod, out = fig
    code = CRASH.format(root=str(ROOT), src=str(Path(mod.__file__).parent), after=after, data=str(out / "data"))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 9, proc.stderr
    with pytest.warns(store.StoreWarning, match="storefig__"):  # old record, new table: detected
        assert fw.read_data(out / "data", "storefig") is None
    with pytest.warns(store.StoreWarning):
        assert _rerun(mod, out) == "computed"


WRITER = """
import sys
sys.path.insert(0, {root!r})
import numpy as np
from wavefamily import store
big = np.arange(20000.0)
i = 0
while True:
    i += 1
    store.write_json({path!r}, {{"kind": "test", "i": i, "value": (big + i).tolist()}})
    if i == 1:
        print("first", flush=True)
"""


def test_sigkill_mid_write_leaves_a_whole_record(tmp_path):
    # a writer rewriting a 0.4 MB record in a loop, killed with SIGKILL at an arbitrary moment
    path = tmp_path / "rec.json"
    proc = subprocess.Popen([sys.executable, "-c", WRITER.format(root=str(ROOT), path=str(path))],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "first"
        time.sleep(0.7)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    rec = store.read_json(path)  # a StoreWarning here would fail the test (filterwarnings error below)
    assert rec is not None and rec["value"][0] == rec["i"]  # the old whole or the new whole


pytestmark = pytest.mark.filterwarnings("error::wavefamily.store.StoreWarning")


def test_a_result_that_cannot_be_written_goes_to_a_fallback_folder(fig, monkeypatch):
    mod, out = fig
    real, calls = reproduce.write_data, []

    def failing_once(data, data_dir, name, record):
        calls.append(data_dir)
        if len(calls) == 1:
            raise PermissionError(13, "Permission denied", str(data_dir))
        return real(data, data_dir, name, record)

    monkeypatch.setattr(reproduce, "write_data", failing_once)
    res = reproduce.run_figures([mod.__name__], "quick", out, force=True, stream=None)[0]
    assert res["status"] == "computed" and "fallback" in res
    back, record = fw.read_data(Path(res["fallback"]), "storefig")  # the computed data, whole
    assert back.meta["v"] == 0.25 and record["run"] == res["run"]
