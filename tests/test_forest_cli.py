"""`wavefamily simulate` on forest scenes ([[filaments]] / [forest]): dispatch, output files, --json,
budget, and clean refusals of bad files (exit 2, the bad key named, no traceback)."""
import json

import numpy as np
import pytest

from wavefamily.cli import main

SCENE = """name = "forest_cli"
[filament]
links = 8
[effects]
dimension = 3
flow = { h = 0.3 }
[run]
dt = 0.02
t_max = 2.0
window = 2.0
steady = false
sample_dt = 0.1
"""


def _write(tmp_path, extra):
    p = tmp_path / "f.toml"
    p.write_text(SCENE + extra)
    return p


def test_forest_scene_runs_and_writes_its_files(tmp_path, capsys):
    # a 2 x 2 lattice with steric: exit 0, OUT.json (status done, 4 filaments, 100 steps = t_max / dt), OUT.csv
    # (one row per sample: 21 rows for t = 0..2 by 0.1, 5 + 4 columns), OUT.npz (final state (32, 3))
    p = _write(tmp_path, "[forest]\nlattice = { nx = 2, ny = 2, spacing = 3.0 }\nsteric = { sigma = 1.0, strength = 20.0 }\n")
    assert main(["simulate", str(p), "-q", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["kind"] == "forest" and s["status"] == "done" and s["filaments"] == 4 and s["steps"] == 100
    assert json.loads((tmp_path / "f.json").read_text()) == s
    rows = (tmp_path / "f.csv").read_text().splitlines()
    assert len(rows) == 22 and len(rows[0].split(",")) == 9
    z = np.load(tmp_path / "f.npz")
    assert z["final_state"].shape == (32, 3) and z["phases"].shape == (21, 4) and z["anchors"].shape == (4, 3)
    assert 0 <= s["order_parameters"]["coherence"] <= 1 and s["patterns"]


def test_forest_scene_budget_is_exit_1_with_the_partial_result(tmp_path, capsys):
    p = _write(tmp_path, "[[filaments]]\nanchor = [0.0, 0.0, 0.0]\n[[filaments]]\nanchor = [4.0, 0.0, 0.0]\n")
    p.write_text(p.read_text().replace("t_max = 2.0\nwindow = 2.0", "t_max = 1e5\nwindow = 1e5"))
    assert main(["simulate", str(p), "-q", "--json", "--max-seconds", "0.3"]) == 1
    s = json.loads(capsys.readouterr().out)
    assert s["status"] == "budget" and 0 < s["steps"] < 5e6


@pytest.mark.parametrize("extra,needle", [
    ("[[filaments]]\nanchor = [0.0, 0.0]\n", "filaments[0].anchor"),
    ("[[filaments]]\nanchor = [0.0, 0.0, 0.0]\ntether = 'clamp'\n", "filaments[0].tether"),
    ("[forest]\ndrag = 'stokes'\n", "forest.drag"),
    ("[forest]\nlattice = { nx = 0, spacing = 2.0 }\n", "forest.lattice.nx"),
    ("[forest]\nrandom = { count = 50, extent = 2.0, min_distance = 1.0 }\n", "forest.random"),
    ("[forest]\nsteric = 3\n", "forest.steric"),
    ("[forest]\nlattice = { nx = 2, ny = 2, spacing = 3.0 }\n[flux]\n", "flux"),
    # the error-controlled step is the single filament's: a forest scene must refuse it, not ignore it
    ("rtol = 1e-4\n[forest]\nlattice = { nx = 2, ny = 2, spacing = 3.0 }\n", "run.rtol"),
])
def test_bad_forest_files_are_refused_cleanly(tmp_path, capsys, extra, needle):
    p = _write(tmp_path, extra)
    assert main(["simulate", str(p)]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err and not (tmp_path / "f.json").exists()


def test_checkpoint_and_bad_budget_refused(tmp_path, capsys):
    p = _write(tmp_path, "[forest]\nlattice = { nx = 2, ny = 1, spacing = 3.0 }\n")
    assert main(["simulate", str(p), "--checkpoint"]) == 2
    assert "--checkpoint" in capsys.readouterr().err
    assert main(["simulate", str(p), "--max-seconds", "-1"]) == 2
    assert "--max-seconds" in capsys.readouterr().err
