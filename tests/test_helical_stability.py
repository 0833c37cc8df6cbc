"""The helices' stability: the helical_branch figure's stability columns and REPORT row, and the
chain's no-wall study (wavefamily.orbits.helical)."""

import numpy as np
import pytest

from wavefamily.figures import _framework as fw
from wavefamily.figures import helical_branch


def test_changes_interpolate_the_zero_of_the_growth_rate():
    # the verdict flips between h = 0.2 (Re -0.01) and 0.3 (Re +0.03): the zero of the linear
    # interpolant is at 0.225 exactly; no flip, no change
    h = np.array([0.1, 0.2, 0.3, 0.4])
    re = np.array([-0.02, -0.01, 0.03, 0.05])
    assert helical_branch._changes(h, re < 0, re) == pytest.approx([0.225], abs=1e-12)
    assert helical_branch._changes(h, np.ones(4, bool), re) == []


@pytest.mark.slow
def test_figure_stability_columns_and_row(tmp_path):
    # (slow: 165 s on the loaded machine)
    # a small branch (16 links: L = 7.43, h <= 0.3): every state gets its 3-D verdict, the row
    # states it from the computed numbers, and the plot draws it
    p = {"links": [16], "h_end": 0.3, "tol": 1e-5, "ds_max": 0.1, "shape_h": [], "stability": True}
    ctx = fw.Context(helical_branch.NAME, tmp_path / "cache", stream=None)
    d = helical_branch.compute(p, ctx)
    t = d.tables["links16"]
    assert {"lead_re", "lead_im", "mu_period", "symmetry_error", "lead_error", "stable"} <= set(t)
    m = d.meta["stability16"]
    # the row's uncertainty is the largest computed error of a leading growth rate (never below
    # the symmetry modes' errors, which lead_error includes), and every verdict stands above it
    assert np.all(t["lead_error"] >= t["symmetry_error"])
    assert m["max_lead_error"] == pytest.approx(float(t["lead_error"].max()), rel=1e-12)
    assert m["verdicts_exceed_error"] == bool(np.all(np.abs(t["lead_re"]) > t["lead_error"]))
    # the symmetry modes to the state's tol 1e-5 amplified (measured <= 3e-4 at n = 40); the
    # verdict is the count of Re lambda > SYMMETRY_TOL among the others, re-derived here
    assert m["max_symmetry_error"] < 1e-2
    assert m["all_stable"] == bool(np.all(t["lead_re"] <= 1e-3))
    assert np.allclose(t["mu_period"], np.abs(np.exp((t["lead_re"] + 1j * t["lead_im"]) * t["period"])))
    row = [c for c in d.comparisons if c.statement.startswith("(added) which helical states are stable")]
    assert len(row) == 1 and row[0].agrees is None and str(m["n_points"]) in row[0].ours
    assert row[0].uncertainty == m["max_lead_error"]
    helical_branch.plot(d, tmp_path / "hb")
    assert (tmp_path / "hb.png").stat().st_size > 10_000


def test_chain_study_validates_before_computing(tmp_path):
    from wavefamily.orbits.helical import helical_chain_study

    with pytest.raises(ValueError, match="h_values"):
        helical_chain_study(16, [0.2, 0.1], folder=tmp_path)
    with pytest.raises(ValueError, match="h_values"):
        helical_chain_study(16, [0.0, 1.2], folder=tmp_path)
    with pytest.raises(ValueError, match="links"):
        helical_chain_study(1, [0.0], folder=tmp_path)


@pytest.mark.slow
def test_chain_study_resumes_and_matches_the_continuum(tmp_path):
    # 16 links, h = 0.3 and 0.4: every orbit converges, is stable, and a second run serves
    # both points from the store (no recomputation: the seconds come back identical).  The
    # continuum at L = 16/rho0 is the finite-N limit: the per-period multipliers agree to 0.1
    # (at 64 links they agree to 0.009; at 16 links the discreteness is 4x larger).
    from wavefamily.filament.stability import helical_stability
    from wavefamily.orbits.helical import helical_chain_study

    a = helical_chain_study(16, [0.3, 0.4], folder=tmp_path, refine=0)
    assert a["status"] == "done" and all(p["stability"] == "stable" for p in a["points"])
    b = helical_chain_study(16, [0.3, 0.4], folder=tmp_path, refine=0)
    assert [p["seconds"] for p in b["points"]] == [p["seconds"] for p in a["points"]]
    cont = helical_stability(16 / 10 ** (1 / 3), [0.3, 0.4])
    for p, c in zip(a["points"], cont):
        assert abs(p["mu_lead_period"] - abs(np.exp(c.leading * c.period))) < 0.1
