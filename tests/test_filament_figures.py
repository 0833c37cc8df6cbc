"""The filament figures: onset, r_vs_l, helical_branch (compute -> data -> plot)."""


import numpy as np
import pytest

from wavefamily.figures import _framework as fw
from wavefamily.figures import helical_branch, onset, r_vs_l


def _run(mod, params, tmp_path):
    ctx = fw.Context(mod.NAME, tmp_path / "cache", stream=None)
    data = mod.compute(params, ctx)
    stem = tmp_path / mod.NAME
    mod.plot(data, stem)
    assert stem.with_suffix(".png").stat().st_size > 10_000 and stem.with_suffix(".pdf").exists()
    fw.write_data(data, tmp_path / "data", mod.NAME, {"key": "test"})
    back, _ = fw.read_data(tmp_path / "data", mod.NAME)
    assert back.comparisons == data.comparisons
    assert "level_note" in data.meta
    return data


def test_onset_figure(tmp_path):
    d = _run(onset, onset.params("quick"), tmp_path)
    m = d.meta
    assert abs(m["L_c_airy"] - 3.126862813499139) < 1e-14 and m["methods_differ_by"] < 1e-10
    # zeros of D(L) in [1, 8]: L_c and three more (each a further eigenvalue crossing zero)
    np.testing.assert_allclose(m["zero_crossings"][:2], [3.1268628135, 4.7632748275], atol=1e-9)
    assert m["period_slope"] == pytest.approx(-0.5, abs=2e-3)
    # the count of unstable eigenvalues grows by one at each zero of D
    s = d.tables["spectrum"]
    assert s["n_unstable"][s["L"] < 3.1].max() == 0 and s["n_unstable"][(s["L"] > 3.2) & (s["L"] < 4.7)].min() == 1


@pytest.mark.slow  # ~10 s: the figure's compute path; its verdicts are re-derived from the committed record by tests/test_verdicts.py in the default run, and `reproduce --quick` runs it whole
def test_r_vs_l_figure_and_chain_overlay(tmp_path):
    # two chain lengths bracket L_c (one straight, one moving): the chain comparison is still
    # computed; the quick level's five lengths only add simulation time (chain tests cover them)
    p = dict(r_vs_l.params("quick"), ds_max=2.0, shapes=[8.0, 60.0], chain_L=[2.32, 4.18])
    d = _run(r_vs_l, p, tmp_path)
    m = d.meta
    # beta = R_inf^-3 with R_inf = P'_inf / 2 pi: 0.049515 (docs/filament.md), error estimate < 1e-5
    assert m["beta"] == pytest.approx(0.049515, abs=2e-6) and m["beta_error"] < 1e-5
    assert m["P_inf"] == pytest.approx(17.11073, rel=1e-5)
    comps = {c.statement[:20]: c for c in d.comparisons}
    assert all(c.agrees in (True, None) for c in d.comparisons), [c for c in d.comparisons if c.agrees is False]
    assert len(comps) >= 8
    # the chain overlay is part of the data that _run plotted: one straight (inf) and one moving length
    chain = d.tables["chain"]
    assert np.isinf(chain["period"][0]) and np.isfinite(chain["period"][1])


@pytest.mark.slow  # ~8 s: the figure's compute path; its verdicts are re-derived from the committed record by tests/test_verdicts.py, its driver by the stand-in test below, the 3-D stability by tests/test_stability_3d.py, in the default run
def test_helical_branch_figure_small(tmp_path):
    # a CI-sized run: one length, h up to 0.5 (the quick level, both lengths to h = 0.9, is slow-marked)
    p = {"links": [64], "h_end": 0.5, "tol": 1e-5, "ds_max": 0.1, "shape_h": [0.3]}
    d = _run(helical_branch, p, tmp_path)
    t = d.tables["links64"]
    assert t["h"][-1] == pytest.approx(0.5, abs=1e-12) and np.all(np.diff(t["h"]) > 0)
    # Eq. PvsRc with measured alpha: within 2.5% at L = 29.7 for h <= 0.5 (finite size, docs)
    assert np.max(np.abs(t["period"] / t["P_PvsRc_alpha"] - 1)) < 0.025
    assert np.max(np.abs(t["alpha_mid"] - t["h"])) < 0.02
    assert "shape64_h0.3" in d.tables


@pytest.mark.slow
def test_helical_branch_figure_quick_level(tmp_path):
    d = _run(helical_branch, helical_branch.params("quick"), tmp_path)
    assert d.meta["links128"]["status"] == "CONVERGED"
    assert d.meta["rel_diff_64_128_P_h_le_0.7"] < 1e-3


def test_helical_branch_runs_each_length_once_longest_first_and_resumes(tmp_path, monkeypatch):
    # the figure's driver with a stand-in branch (synthetic numbers: the driver, not the BVP, is
    # under test): the missing lengths run most links first, each is stored as it finishes, and
    # a second compute serves both from the store and gives the same tables
    calls = []

    def fake(links, h_end, tol, ds_max, shape_h, stability=False):
        calls.append(links)
        h = np.linspace(0.0, h_end, 10)
        Rc = 2.0 + 0.01 * h * links / 64
        return {"L": links / helical_branch.RHO0, "h": h.tolist(), "omega": (1 / Rc).tolist(),
                "period": (2 * np.pi * Rc * np.sqrt(1 - h**2)).tolist(), "Rc_mid": Rc.tolist(),
                "alpha_mid": h.tolist(), "n_nodes": [100] * 10, "status": "CONVERGED", "folds": [],
                "max_nodes_used": 100, "h_last": float(h[-1]), "shapes": {}}

    monkeypatch.setattr(helical_branch, "_helix", fake)
    p = {"links": [64, 128], "h_end": 0.9, "tol": 1e-6, "ds_max": 0.06, "shape_h": [], "stability": False}
    a = helical_branch.compute(p, fw.Context(helical_branch.NAME, tmp_path / "cache", stream=None, fingerprint="t"))
    assert calls == [128, 64]
    ctx = fw.Context(helical_branch.NAME, tmp_path / "cache", stream=None, fingerprint="t")
    b = helical_branch.compute(p, ctx)
    assert calls == [128, 64] and ctx.memo_hits == 2
    for name in a.tables:
        for col in a.tables[name]:
            np.testing.assert_array_equal(a.tables[name][col], b.tables[name][col])
