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
