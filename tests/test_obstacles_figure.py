"""The obstacles_chaos figure at its quick level (slow: two 64-link obstacle points, ~20 s CPU)."""

import numpy as np
import pytest

from wavefamily.figures import FIGURES, obstacles_chaos
from wavefamily.figures._framework import Context


def test_registered():
    assert "wavefamily.figures.obstacles_chaos" in FIGURES


@pytest.mark.slow
def test_quick_level_runs_and_reports(tmp_path):
    # Every point is computed (status done, finite exponent and error bar), the REPORT row states
    # yes/no from the run's own verdicts, and plot writes both files from the data alone.
    p = obstacles_chaos.params("quick")
    data = obstacles_chaos.compute(p, Context("t", tmp_path, stream=None))
    t = data.tables["points"]
    assert t["lambda1"].size == len(p["points"])
    assert np.all(np.isfinite(t["lambda1"])) and np.all(np.isfinite(t["lambda1_err"]))
    row = data.comparisons[0]
    chaotic = np.any(t["verdict"] == obstacles_chaos.VERDICT_CODE["chaotic"])
    assert row.ours.startswith("yes" if chaotic else "no")
    obstacles_chaos.plot(data, tmp_path / "fig")
    assert (tmp_path / "fig.png").stat().st_size > 0 and (tmp_path / "fig.pdf").stat().st_size > 0


def _rec(geo, value, lam, err, seed=0):
    return {"geometry": geo, "value": value, "seed": seed, "lambda": [lam, -0.2], "lambda_err": [err, 0.01],
            "verdict": "x", "section_distinct": 1}


def test_regime_rows_follow_the_numbers():
    # One REPORT row per regime, each yes/no from its own points: a post at 4.5 with lambda_max =
    # 0.03 +- 0.002 (15 sigma > 4 sigma and > 0.005) is chaos there; a lattice point at 0.004 +- 0.0001
    # stays below the 0.005 floor; a 2-sigma point is not chaos; a failed point (NaN) is counted as failed.
    recs = [_rec("post", 4.0, 0.001, 0.002), _rec("post", 4.5, 0.03, 0.002), _rec("square", 6.0, 0.004, 0.0001),
            _rec("hexagonal", 7.0, 0.02, 0.01), _rec("random", 0.04, float("nan"), float("nan"), seed=1)]
    rows = {r["geometry"]: r for r in obstacles_chaos.regime_rows(recs)}
    assert rows["post"]["chaos"] and rows["post"]["where"] == "4.5" and rows["post"]["best"][0] == 4.5
    assert not rows["square"]["chaos"] and not rows["hexagonal"]["chaos"]
    assert not rows["random"]["chaos"] and rows["random"]["n_failed"] == 1 and rows["random"]["best"] is None
