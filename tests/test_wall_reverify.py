"""The committed wall studies' re-verification (issue 10 (b), (c); scripts/wall_reverify.py): the summary the
REPORT row states is the one recomputed from the stored per-point records, every point called reproduced
meets the script's stated criteria, and no stored point claims the status ``converged`` with a trivial
multiplier off by more than the 1e-6 contract.  Reads the committed files only (no orbit computed)."""

import importlib.util
import math
from pathlib import Path

import pytest

from wavefamily.orbits import wall

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("wall_reverify", ROOT / "scripts" / "wall_reverify.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("links", [64, 128])
def test_reverification_summary_is_recomputed_from_its_points(links):
    s = wall.load_study(links)
    assert s is not None
    rv = s.get("reverification")
    assert rv is not None, "run scripts/wall_reverify.py --commit"
    w = _script()
    summ = w.summarise({b: {"points": pts} for b, pts in rv["points"].items()})
    for k in ("points", "reproduced", "max_dP_rel", "max_dmu", "max_dx_rel", "states_compared", "moved", "moved_P", "moved_mu",
              "other_orbit", "refined"):
        assert summ[k] == rv["summary"][k], k  # exact: the same numbers, recomputed
    for b, pts in rv["points"].items():
        for r in pts:
            if r["reproduced"]:
                # the script's criteria (its docstring): P' within tol_P, the leading multipliers within tol_mu,
                # the same stability, a converged residual
                assert r["dP_rel"] <= r["tol_P"] and r["dmu"] <= r["tol_mu"] and r["residual"] <= 1e-8
                assert r["stability"] == r["stored_stability"]
    from wavefamily.figures.wall_multipliers import reverification_note
    note = reverification_note(rv, s["provenance"])
    assert f"{summ['reproduced']} of {summ['points']}" in note and rv["fingerprint"] in note


@pytest.mark.parametrize("links", [64, 128])
def test_no_stored_point_is_converged_off_the_trivial_contract(links):
    """Issue 10 (c): a point whose trivial multiplier is off by more than 1e-6 must not be stored as
    converged (refined to 2 M, or its status says trivial_multiplier_off)."""
    s = wall.load_study(links)
    bad = [(b, i, q["h"], q["trivial_error"]) for b, v in s["branches"].items() for i, q in enumerate(v["points"])
           if q["status"] == "converged" and not (q["trivial_error"] <= 1e-6)]
    assert not bad
    down = s["branches"].get("down", {}).get("points", [])
    if links == 128:  # the four points of issue 10 (c), refined: <= 1e-6 now, with the previous values kept
        four = [q for q in down if "previous" in q and 1e-6 < q["previous"]["trivial_error"] < 2e-6]
        assert len(four) >= 4 and all(q["trivial_error"] <= 1e-6 and q["status"] == "converged" for q in four)
        assert all(not math.isnan(q["P"]) for q in four)
