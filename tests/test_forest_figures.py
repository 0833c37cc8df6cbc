"""The forest_flow figure at its quick level: computes, and its numbers are what they claim."""
import numpy as np
import pytest


@pytest.mark.slow
def test_forest_flow_quick(tmp_path):
    from wavefamily.figures import forest_flow as f
    from wavefamily.figures._framework import Context

    d = f.compute(f.params("quick"), Context("forest_flow", tmp_path))
    for tag in ("one", "forest"):
        g = d.tables[f"flow_{tag}"]
        assert np.all(np.isfinite(g["ux"])) and np.all(np.isfinite(g["uz"]))
        # the mean flow is driven by forces of order f_k = 2 per bead: speeds O(0.1-10), not 0, not huge
        assert 1e-2 < d.meta[f"max_mean_speed_{tag}"] < 1e2
        m = d.tables[f"msd_{tag}"]
        assert m["msd"][0] == 0.0 and np.all(m["msd"] >= 0)
    # mixing: one row per density, the regime named by its exponent, D_eff with a positive block error
    from wavefamily.hydro.mixing import regime

    M = d.tables["mixing"]
    assert M["density"].size == len(f.mixing_specs("quick"))
    assert np.all(M["D_err"] > 0) and np.all(M["D_eff"] > 0)
    assert [g["regime"] for g in d.meta["mixing"]] == [regime(x) for x in M["nu"]]
    assert d.meta["report_markdown"].count("\n| ") == M["density"].size + 1  # header + one row per point
    f.plot(d, tmp_path / "forest_flow")
    assert (tmp_path / "forest_flow.png").stat().st_size > 10_000
