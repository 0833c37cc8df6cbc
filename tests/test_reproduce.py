"""`wavefamily reproduce --quick` end to end: every figure, data file and the report are written.

This is the README's main job, run in a subprocess exactly as a user runs it (into a temporary
folder so that the committed paper_figures/ is left alone).  The full run is slow-marked; the
default run covers the same files and report sections with two cheap figures (a paper figure
and an addition), run the same way in parallel, and a rerun that reuses both.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from wavefamily.figures import FIGURES, short_name

ROOT = Path(__file__).resolve().parents[1]


CHEAP = ["prolate", "onset"]  # a paper figure and an addition, under 1 s of computing each


@pytest.fixture(scope="module")
def cheap_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cheap")
    cmd = [sys.executable, "-m", "wavefamily", "reproduce", "--quick", "--jobs", "2", "--out", str(out), "--only"]
    first = subprocess.run(cmd + CHEAP, cwd=ROOT, capture_output=True, text=True, timeout=600)
    # the rerun in process (the same CLI entry point, without a second interpreter start-up)
    from wavefamily.cli import main

    second = subprocess.CompletedProcess(cmd, main(["reproduce", "--quick", "--jobs", "1", "--out", str(out),
                                                    "--only"] + CHEAP), "", "")
    return out, first, second


def test_cheap_reproduce_writes_files_and_report(cheap_run):
    out, first, second = cheap_run
    assert first.returncode == 0 and second.returncode == 0, first.stderr[-3000:] + second.stderr[-3000:]
    for name in CHEAP:
        _check_figure_files(out, name)
    text = (out / "REPORT.md").read_text()
    for heading in ("## The paper's statements against ours", "## The paper's figures", "## What wavefamily adds",
                    "## Errata found in the paper"):
        assert heading in text, heading
    for name in CHEAP:
        assert f"]({name}.png)" in text


def test_cheap_rerun_reuses_and_says_so(cheap_run):
    out, _, second = cheap_run
    runs = json.loads((out / "logs" / "last_run.json").read_text())["figures"]
    assert [r["status"] for r in runs] == ["reused", "reused"]
    text = (out / "REPORT.md").read_text()
    # the header and each figure say that nothing was recomputed, and when/where it was
    assert "**No number here was computed in this run.**" in text and "--force" in text
    assert text.count("**Reused, not recomputed in this run**") == 2
    assert "this run |" not in text and "| reused (" in text
    assert "Every number here was recomputed" not in text


def _check_figure_files(out, name):
    for suffix in (".png", ".pdf"):
        path = out / f"{name}{suffix}"
        assert path.exists() and path.stat().st_size > 1000, path  # a real plot is > 1 kB
    record = json.loads((out / "data" / f"{name}.json").read_text())
    assert record["level"] == "quick" and record["tables"] and record["fingerprint"] and record["environment"]
    for table, info in record["tables"].items():
        csv = out / "data" / f"{name}__{table}.csv"
        lines = csv.read_text().splitlines()
        assert lines[0].split(",") == info["columns"] and len(lines) == info["rows"] + 1, csv  # header plus data


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper_figures")
    proc = subprocess.run([sys.executable, "-m", "wavefamily", "reproduce", "--quick", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=1800)
    return out, proc


@pytest.mark.slow
def test_reproduce_exits_zero(quick_run):
    out, proc = quick_run
    assert proc.returncode == 0, proc.stderr[-4000:]


@pytest.mark.slow
@pytest.mark.parametrize("module", FIGURES)
def test_every_figure_written(quick_run, module):
    out, _ = quick_run
    _check_figure_files(out, short_name(module))


@pytest.mark.slow
def test_report_written(quick_run):
    out, _ = quick_run
    text = (out / "REPORT.md").read_text()
    for heading in ("## The paper's statements against ours", "## The paper's figures", "## What wavefamily adds",
                    "## What accuracy costs", "## Errata found in the paper"):
        assert heading in text, heading
    # one work-precision table per method, measured in the same run
    for method in ("closed form alpha(e)", "travelling-wave BVP", "continuation", "rotating-state BVP", "bead chain"):
        assert f"**{method}**" in text, method
    for module in FIGURES:
        assert f"]({short_name(module)}.png)" in text


@pytest.mark.slow
def test_second_run_reuses_everything(quick_run):
    out, _ = quick_run
    proc = subprocess.run([sys.executable, "-m", "wavefamily", "reproduce", "--quick", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    runs = json.loads((out / "logs" / "last_run.json").read_text())["figures"]
    assert {r["status"] for r in runs} == {"reused"}


def test_order_prefers_the_last_runs_measured_seconds(tmp_path):
    """Longest first: from logs/last_run.json of the same level when there is one, else COST_HINT."""
    from wavefamily import store
    from wavefamily.figures.reproduce import COST_HINT, _order, measured_costs

    tasks = [["wavefamily.figures.prolate"], ["wavefamily.figures.alpha_vs_e"]]
    assert COST_HINT["alpha_vs_e"] > COST_HINT["prolate"]
    assert _order(tasks, "quick", measured_costs(tmp_path, "quick")) == tasks[::-1]  # no record: the hint
    store.write_json(tmp_path / "logs" / "last_run.json", {"kind": "run", "level": "quick", "figures": [
        {"name": "prolate", "status": "computed", "seconds": 500.0},
        {"name": "alpha_vs_e", "status": "computed", "seconds": 5.0}]})
    measured = measured_costs(tmp_path, "quick")
    assert measured == {"prolate": 500.0, "alpha_vs_e": 5.0}
    assert _order(tasks, "quick", measured) == tasks  # the measured costs win
    # CPU seconds where the record has them (wall seconds follow the neighbours' load)
    store.write_json(tmp_path / "logs" / "last_run.json", {"kind": "run", "level": "quick", "figures": [
        {"name": "prolate", "status": "computed", "seconds": 500.0, "cpu_seconds": 2.0},
        {"name": "alpha_vs_e", "status": "computed", "seconds": 50.0, "cpu_seconds": 20.0}]})
    assert measured_costs(tmp_path, "quick") == {"prolate": 2.0, "alpha_vs_e": 20.0}
    assert measured_costs(tmp_path, "full") == {}  # another level's record is not used
    (tmp_path / "logs" / "last_run.json").write_text("{not json")
    assert measured_costs(tmp_path, "quick") == {}  # unreadable: ignored, never an error


def test_figure_workers_leave_room_for_the_figures_waiting_on_their_points():
    # two figure workers per core (the longest figures wait on point processes of their own),
    # never more than there are tasks, at least one
    from wavefamily.figures.reproduce import figure_workers

    assert figure_workers(2, 16) == 4 and figure_workers(2, 3) == 3 and figure_workers(1, 0) == 1


def _rows_of(text: str) -> dict:
    """The comparison rows of a REPORT.md: statement -> (the row without its last column, that column)."""
    out = {}
    for line in text.splitlines():
        if line.startswith("| ") and not line.startswith("| statement") and line.count(" | ") >= 5:
            cells = line.strip("|").split(" | ")
            out[cells[0].strip()] = (" | ".join(cells[:-1]), cells[-1].strip())
    return out


def test_only_keeps_the_other_figures_rows(tmp_path, monkeypatch):
    """issue 14's bug: `reproduce --only NAME` rewrote REPORT.md with that figure alone.  After a run of two
    cheap figures and a rerun of one of them, REPORT.md still holds the other figure's rows, the
    same values and verdicts, marked as kept from the earlier run (when, by which fingerprint), and says so
    when the kept figure's source has changed since (its stored key no longer matches)."""
    from wavefamily.cli import main
    from wavefamily.figures import alpha_vs_e, prolate, reproduce

    def no_plot(data, stem):  # the report is under test, not the plots (matplotlib's text layout is ~80% of the cost)
        for suffix in (".png", ".pdf"):
            stem.with_suffix(suffix).write_bytes(b"")

    for mod in (prolate, alpha_vs_e):
        monkeypatch.setattr(mod, "plot", no_plot)
    base = ["reproduce", "--quick", "--jobs", "1", "--out", str(tmp_path), "--only"]
    assert main(base + ["prolate", "alpha_vs_e"]) == 0
    first = (tmp_path / "REPORT.md").read_text()
    rows1 = _rows_of(first)
    assert main(base + ["prolate"]) == 0
    second = (tmp_path / "REPORT.md").read_text()
    rows2 = _rows_of(second)
    # every row of the first report is still there, with the same statement, values and verdict
    assert set(rows1) <= set(rows2) and len(rows1) >= 2
    for k, (body, origin) in rows1.items():
        assert rows2[k][0] == body, k
    origins = {rows2[k][1] for k in rows1}
    assert any(o.startswith("reused (") for o in origins), origins  # prolate's rows, replayed
    assert any(o.startswith("kept from an earlier run (") for o in origins), origins
    assert "](alpha_vs_e.png)" in second and "](prolate.png)" in second
    assert second.count("**Kept from an earlier run, not part of this run**") == 1
    assert "its key (inputs and source fingerprint) matches the current checkout" in second
    assert "restricted to 1 figure(s) (`--only`)" in second
    # the kept figure's source "changes": its stored key no longer matches the current one
    monkeypatch.setattr(reproduce, "figure_key", lambda name, params, fp: "changed")
    assert main(base + ["prolate"]) == 0
    third = (tmp_path / "REPORT.md").read_text()
    assert "**its key does not match the current checkout**" in third
    assert "the source of alpha_vs_e has changed since (stale)" in third


def test_full_level_order_uses_the_full_levels_costs(tmp_path):
    """At the full level with no record of a previous full run, the order is COST_HINT_FULL's (the measured
    full-level CPU), not the quick level's times 10: the quick level ranks obstacles_chaos (29 s) above
    hydro_alpha (0.5 s); at the full level hydro_alpha (18 RPY/RFT/local points to t = 600, 341 s) comes
    before obstacles_chaos (35 s with the compiled obstacle step)."""
    from wavefamily.figures.reproduce import COST_HINT, COST_HINT_FULL, _order, measured_costs

    names = ["prolate", "hydro_alpha", "obstacles_chaos", "forest_flow"]
    tasks = [[f"wavefamily.figures.{n}"] for n in names]
    quick = [t[0].rsplit(".", 1)[1] for t in _order(tasks, "quick", measured_costs(tmp_path, "quick"))]
    full = [t[0].rsplit(".", 1)[1] for t in _order(tasks, "full", measured_costs(tmp_path, "full"))]
    assert quick == sorted(names, key=lambda n: -COST_HINT[n])
    assert full == sorted(names, key=lambda n: -COST_HINT_FULL[n])
    assert quick.index("obstacles_chaos") < quick.index("hydro_alpha")
    assert full.index("hydro_alpha") < full.index("obstacles_chaos") and full[-1] == "prolate"
