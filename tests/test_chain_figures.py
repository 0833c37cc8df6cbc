"""The chain figures' logic on synthetic points (no simulation): Eq. PvsRc, transitions,
hysteresis, verdicts; and one slow end-to-end check of the default integrator vs the paper's."""

import math

import numpy as np
import pytest

from wavefamily.figures import period_vs_h, rad_curv_vs_h, wall_period_vs_h
from wavefamily.figures._framework import Context


def _pt(N, h, Rc, P, alpha, status="steady", extent=None):
    return {"links": N, "h": h, "Rc_mid": Rc, "Rc_mid_err": 1e-4, "period": P, "period_err": 1e-3,
            "alpha": alpha, "alpha_err": 1e-4, "t_end": 300.0, "wall_time": 1.0, "status": status,
            "extent": extent, "final_state": [[0.0, 0.0, 1.0]]}


def test_period_vs_h_applies_eq_PvsRc_and_judges_it(monkeypatch, tmp_path):
    hs = [0.0, 0.2, 0.4, 0.6, 0.8]
    # points that obey Eq. PvsRc exactly except the two highest h (finite size, as in the paper)
    pts = [_pt(N, h, 2.7, 2 * math.pi * 2.7 * math.sqrt(1 - h**2) * (1.2 if h >= 0.6 else 1.0), h)
           for N in (64, 128) for h in hs]
    monkeypatch.setattr(rad_curv_vs_h, "sweep_points", lambda p, ctx: pts)
    p = dict(rad_curv_vs_h.params("quick"), links=[64, 128], h=hs)
    data = period_vs_h.compute(p, Context("t", tmp_path, stream=None))
    t = data.tables["points"]
    np.testing.assert_allclose(t["P_pred"][:3], t["period"][:3], rtol=1e-14)  # Eq. PvsRc reproduced
    eq = next(c for c in data.comparisons if "PvsRc" in c.statement)
    assert eq.ours == pytest.approx(0.0, abs=1e-14) and eq.agrees  # the highest two h are omitted


def test_period_vs_h_gives_eq_PvsRc_with_alpha_equal_h_as_well(monkeypatch, tmp_path):
    # points whose measured alpha is h + 0.1 and whose P' obeys Eq. PvsRc with alpha = h exactly:
    # the alpha = h prediction matches to rounding, the measured-alpha one does not
    hs = [0.0, 0.2, 0.4, 0.6]
    pts = [_pt(64, h, 2.7, 2 * math.pi * 2.7 * math.sqrt(1 - h**2), h + 0.1) for h in hs]
    monkeypatch.setattr(rad_curv_vs_h, "sweep_points", lambda p, ctx: pts)
    data = period_vs_h.compute(dict(rad_curv_vs_h.params("quick"), links=[64], h=hs), Context("t", tmp_path, stream=None))
    t = data.tables["points"]
    np.testing.assert_allclose(t["P_pred_h"], t["period"], rtol=1e-14)
    assert np.all(np.abs(t["P_pred"] / t["period"] - 1) > 1e-3)
    eq_h = next(c for c in data.comparisons if "alpha = h" in c.statement)
    assert eq_h.ours == pytest.approx(0.0, abs=1e-14) and eq_h.agrees


def test_rad_curv_vs_h_beta_and_alpha_verdicts(monkeypatch, tmp_path):
    Rc = 0.05 ** (-1 / 3)  # beta = 0.05 exactly
    pts = [_pt(N, h, Rc, 17.0, h + (0.05 if N == 64 else 0.0)) for N in (64, 128) for h in (0.0, 0.3)]
    monkeypatch.setattr(rad_curv_vs_h, "sweep_points", lambda p, ctx: pts)
    data = rad_curv_vs_h.compute(dict(rad_curv_vs_h.params("quick"), h=[0.0, 0.3]), Context("t", tmp_path, stream=None))
    betas = [c for c in data.comparisons if c.statement.startswith("Eq. R")]
    assert len(betas) == 2 and all(c.agrees and c.ours == pytest.approx(0.05, rel=1e-12) for c in betas)
    alpha = {c.statement.split(", ")[1].split(" ")[0]: c for c in data.comparisons if c.statement.startswith("alpha")}
    assert not alpha["64"].agrees and alpha["128"].agrees  # |alpha - h| = 0.05 > 0.02 at 64 links


def test_wall_figure_finds_transitions_and_hysteresis(monkeypatch, tmp_path):
    # flat (x/y = 0.1) at 0.3, helix (0.6) at 0.35-0.4, flat at 0.45; down-sweep stays helical at 0.45
    flat_up = {0.3: 0.1, 0.35: 0.6, 0.4: 0.6, 0.45: 0.1, 0.5: 0.1}
    flat_down = {0.45: 0.6, 0.4: 0.6, 0.35: 0.6, 0.3: 0.1}

    def fake(hs, links, wall, continuation, settings, memo, progress):
        assert wall and continuation and hs == [0.3, 0.35, 0.4, 0.45, 0.5, 0.45, 0.4, 0.35, 0.3]
        out = [_pt(links, h, 3.0, 19.0, h, extent=[flat_up[h], 1.0, 5.0]) for h in hs[:5]]
        out += [_pt(links, h, 3.0, 19.0 + (0.5 if h == 0.45 else 0.0), h, extent=[flat_down[h], 1.0, 5.0])
                for h in hs[5:]]
        return out

    monkeypatch.setattr(wall_period_vs_h, "h_sweep", fake)
    p = dict(wall_period_vs_h.params("quick"), h_up=[0.3, 0.35, 0.4, 0.45, 0.5])
    data = wall_period_vs_h.compute(p, Context("t", tmp_path, stream=None))
    low, high, hyst = data.comparisons
    assert low.ours == pytest.approx(0.325) and low.uncertainty == pytest.approx(0.025) and not low.agrees
    assert high.ours == pytest.approx(0.425) and high.agrees
    assert hyst.ours == "0.45"


@pytest.mark.slow
def test_default_integrator_matches_the_papers_rk4_on_the_64_link_chain():
    # the benchmark's claim, as a test: SBDF2 dt = 0.02 vs RK4 dt = 0.001 (the paper's), 3-D, h = 0
    import wavefamily as wf
    from wavefamily.scene import Run

    fast = wf.simulate(wf.paper_scene(links=64))
    ref = wf.simulate(wf.paper_scene(links=64).with_(run=Run(integrator="rk4", dt=0.001)))
    assert fast.Rc_mid == pytest.approx(ref.Rc_mid, rel=1e-4)  # measured 1.6e-5
    assert fast.period == pytest.approx(ref.period, rel=2e-4)  # measured 4.7e-5
    # cost in force evaluations (not time): RK4 4 per step at dt = 0.001, SBDF2 1 per step at 0.02
    assert ref.rhs_evaluations >= 60 * fast.rhs_evaluations
