"""The wall-orbit figures (Fig. WallPeriodVSh redone, wall_multipliers) from a synthetic study:
the verdicts follow the located numbers, the tables carry every multiplier, the plots render."""

import math

import numpy as np
import pytest

from wavefamily.figures import wall_multipliers as wm
from wavefamily.figures._framework import Context


def _summary(h_low, h_high, err=1e-5):
    def pts(hs, stable, mus):
        return [{"h": h, "P": 20.0 + h, "T": 21.0, "steps": 1000, "stability": "stable" if s else "unstable",
                 "max_mu": max(abs(complex(*m)) for m in mu), "mu": mu, "trivial_error": 1e-8, "residual": 1e-12,
                 "status": "converged", "flatness": 0.02} for h, s, mu in zip(hs, stable, mus)]

    def fold(h, branch):
        return {"kind": "fold", "h": h, "error": err, "bracket": [h - 1e-4, h], "multiplier": [0.9, 0.0],
                "P": 21.0, "located": True, "method": "sqrt law", "branch": branch, "evaluations": 0}
    return {"links": 64, "end_drag": "half", "dt": 0.02, "dh": 0.01, "branches": {
        "flat": {"status": "ended", "message": "no orbit", "points": pts([0.35, 0.36, 0.37], [1, 1, 1],
                                                                         [[[0.1, 0.0]], [[0.5, 0.0]], [[0.9, 0.0]]]),
                 "transitions": [fold(h_low, "flat")], "end": fold(h_low, "flat")},
        "up": {"status": "ended", "message": "no orbit", "points": pts([0.40, 0.405], [1, 1],
                                                                       [[[0.1, 0.2], [0.1, -0.2]], [[0.8, 0.0]]]),
               "transitions": [fold(h_high, "up")], "end": fold(h_high, "up")},
        "down": {"status": "ended", "message": "no orbit", "points": pts([0.40, 0.36], [1, 1],
                                                                         [[[0.1, 0.0]], [[0.7, 0.0]]]),
                 "transitions": [], "end": None}}}


@pytest.mark.parametrize("h_low,h_high,agree", [(0.38, 0.41, (True, False)), (0.36, 0.4301, (False, True))])
def test_wall_multipliers_verdicts_from_located_numbers(monkeypatch, tmp_path, h_low, h_high, agree):
    from wavefamily.orbits import wall

    monkeypatch.setattr(wall, "load_study", lambda N, folder=None: _summary(h_low, h_high) if N == 64 else None)
    data = wm.compute(wm.params("quick"), Context("t", tmp_path, stream=None, fingerprint="t"))
    low, high = [c for c in data.comparisons if c.statement.startswith("h ~ ")]
    assert (low.agrees, high.agrees) == agree  # |h - paper| <= 1e-5 + H_TOL (0.01)
    assert low.ours == h_low and low.uncertainty == 1e-5
    # the 64-link sweep brackets (0.30, 0.38) and (0.38, 0.42) contain 0.38 and 0.41, 0.36 and 0.4101
    sweep = [c for c in data.comparisons if c.statement.startswith("the same transition")]
    assert [c.agrees for c in sweep] == [0.30 - 1e-5 <= h_low <= 0.38 + 1e-5, 0.38 - 1e-5 <= h_high <= 0.42 + 1e-5]
    assert wm.verdicts(data.meta["verdict_numbers"])[f"flat_to_helix_64"] == agree[0]
    # every multiplier of every point is in the table (3 + 3 + 2)
    assert data.tables["multipliers"]["h"].size == 8
    # stable flat 0.35-0.37, out of plane 0.36-0.405: from 0.36 (no located lower end of the out-of-plane
    # branch: its lowest stable point) to the flat branch's located end h_low
    assert data.meta["hysteresis"]["64"] == (0.36, h_low)


def test_wall_multipliers_without_a_study(monkeypatch, tmp_path):
    from wavefamily.orbits import wall

    monkeypatch.setattr(wall, "load_study", lambda N, folder=None: None)
    data = wm.compute(wm.params("quick"), Context("t", tmp_path, stream=None, fingerprint="t"))
    assert data.comparisons == () and data.tables["multipliers"]["h"].size == 0


@pytest.mark.slow
def test_wall_figures_render(monkeypatch, tmp_path):
    """Both figures' plots from the synthetic study (slow: matplotlib)."""
    from wavefamily.figures import wall_period_vs_h as wp
    from wavefamily.orbits import wall

    monkeypatch.setattr(wall, "load_study", lambda N, folder=None: _summary(0.38, 0.41) if N == 64 else None)
    data = wm.compute(wm.params("quick"), Context("t", tmp_path, stream=None, fingerprint="t"))
    wm.plot(data, tmp_path / "wm")
    assert (tmp_path / "wm.png").stat().st_size > 0
    orbits = wp._orbit_tables(wp.params("quick"), Context("t", tmp_path, stream=None, fingerprint="t"))
    assert orbits["branches"]["h"].size == 7 and orbits["bifurcations"]["h"].size == 2


def test_wall_multipliers_rows_at_two_chain_sizes(monkeypatch, tmp_path):
    """With studies at 64 and 128 links the REPORT rows carry both, the 128-link fold's uncertainty
    adds 4/3 of its step check's shift (SBDF2 second order: dt -> 0), and a row gives the chain
    length's effect h_f(128) - h_f(64) from the numbers."""
    from wavefamily.orbits import wall

    def study(N):
        s = _summary(0.3832 if N == 64 else 0.3833, 0.41)
        s["links"] = N
        if N == 128:
            s["branches"]["flat"]["transitions"][0]["step_check"] = {"shift": -1.5e-6, "M": 1000, "M2": 2000}
        return s
    monkeypatch.setattr(wall, "load_study", lambda N, folder=None: study(N))
    assert wm.total_error({"error": 1e-8, "step_check": {"shift": -1.5e-6}}) == pytest.approx(1e-8 + 2e-6, rel=1e-12)
    assert wm.total_error({"error": 1e-8}) == 1e-8
    data = wm.compute(wm.params("quick"), Context("t", tmp_path, stream=None, fingerprint="t"))
    low128 = [c for c in data.comparisons if c.statement.startswith("h ~ 0.385") and "128 links" in c.statement
              and "against" not in c.statement][0]
    assert low128.ours == 0.3833 and low128.uncertainty == pytest.approx(1e-5 + 2e-6, rel=1e-12)
    rows = [c for c in data.comparisons if c.statement.endswith("128 links against 64 links")]
    assert len(rows) == 2 and rows[0].ours == pytest.approx(1e-4, abs=1e-15)
    assert rows[0].uncertainty == pytest.approx(2e-5 + 2e-6, rel=1e-12)


def test_wall_multipliers_hysteresis_uses_the_whole_flat_branch(monkeypatch, tmp_path):
    """Issue 10 (a): the hysteresis row reads the flat branch with its part traced below the start
    (``flat_down``), each branch only up to where it leaves its family (a "jump" transition, a removed
    point): synthetic numbers, so the expected interval follows by hand from the rule."""
    from wavefamily.orbits import wall

    def study(N):
        s = _summary(0.3832, 0.41)
        mk = s["branches"]["flat"]["points"][0]
        pt = lambda h, st: {**mk, "h": h, "stability": "stable" if st else "unstable"}  # noqa: E731
        # flat_down from 0.37 down: stable to 0.20, a jump at 0.15 onto another orbit, then an unstable
        # point and a stable one (0.12) that must not count as the flat family's
        s["branches"]["flat_down"] = {"status": "done", "message": "", "points": [pt(h, st) for h, st in (
            (0.37, 1), (0.30, 1), (0.20, 1), (0.14, 0), (0.12, 1))], "end": None,
            "transitions": [{"kind": "jump", "h": 0.15, "error": 1e-3, "bracket": [0.14, 0.16], "multiplier": [1, 0],
                             "P": 20.0, "located": False, "method": "jump", "branch": "flat_down"}]}
        # the out-of-plane branch down to 0.25, a point removed at 0.23 (another orbit), a stable 0.22 after it
        s["branches"]["down"]["points"] = [pt(h, 1) for h in (0.40, 0.36, 0.25, 0.22)]
        s["branches"]["down"]["removed_points"] = [{"index": 3, "point": pt(0.23, 0), "why": "another orbit"}]
        return s
    monkeypatch.setattr(wall, "load_study", lambda N, folder=None: study(N) if N == 64 else None)
    s = study(64)
    fam = wm.family_points(s, "flat")
    # flat's 0.35, 0.36, 0.37 and flat_down's 0.37 (traced twice: kept once), 0.30, 0.20; not 0.14, 0.12
    assert [q["h"] for q in fam] == [0.20, 0.30, 0.35, 0.36, 0.37]
    assert [q["h"] for q in wm.family_points(s, "down")] == [0.25, 0.36, 0.40]
    data = wm.compute(wm.params("quick"), Context("t", tmp_path, stream=None, fingerprint="t"))
    # both stable from the out-of-plane branch's lowest stable point of its family (0.25; the flat one
    # reaches 0.20) to the flat branch's located fold
    assert data.meta["hysteresis"]["64"] == (0.25, 0.3832)
    assert data.meta["stable_ranges"]["64"] == {"flat": (0.20, 0.37), "out_of_plane": (0.25, 0.405)}
    row = [c for c in data.comparisons if c.statement.startswith("hysteresis")][0]
    assert row.ours.startswith("[0.25, 0.3832]") and "out-of-plane branch" in row.ours
