"""Issue 10's open ends of the wall study, on the committed studies' new summary fields (no orbit computed):

* the 128-link flat branch below its start (``flat_down`` at 128 links, scripts/wall_flat_down.py --links 128
  --from-straight 0.30): its start is the committed flat branch's start orbit, and the REPORT row's hysteresis
  lower end at 128 links is its lowest stable point before it leaves its family;
* ``trivial_off_points`` (scripts/wall_trivial_off.py): the numbers of each stated reason recomputed from the
  stored per-point records, a point called refined is converged to the 1e-6 contract, the others keep their status;
* ``down_low_family`` (scripts/wall_down_low_family.py): the verdict recomputed from the stored distances.
"""

import functools
import math

import pytest

from wavefamily.orbits import wall


@functools.lru_cache(maxsize=None)
def _study(links):  # read-only in these tests: one sealed read per study
    s = wall.load_study(links)
    assert s is not None
    return s


def _rows():
    """Fig. wall_multipliers' data at the quick level (the committed studies; no orbit computed)."""
    from wavefamily.figures import wall_multipliers as wm

    class Ctx:
        progress = None

    return wm.compute(wm.params("quick"), Ctx())


def test_flat_down_128_starts_on_the_flat_branch_and_bounds_the_hysteresis():
    s = _study(128)
    fd = s["branches"].get("flat_down")
    if fd is None:
        pytest.skip("run scripts/wall_flat_down.py --links 128 --from-straight 0.30 --commit")
    assert fd["part_of"] == "flat" and "--from-straight 0.3" in fd["made_by"]
    flat0 = s["branches"]["flat"]["points"][0]
    p0 = fd["points"][0]
    # the start: the same straight start at h = 0.30 shot again (periodic_orbit, refined): the same orbit.  Both are
    # fixed points to residual <= 1e-9, and P' moves by ~ residual / |1 - mu_c| (mu_c ~ 0.06 here): 1e-8 relative
    assert p0["h"] == pytest.approx(0.30, abs=1e-12) and flat0["h"] == pytest.approx(0.30, abs=1e-12)
    assert abs(p0["P"] - flat0["P"]) / flat0["P"] <= 1e-8
    hs = [q["h"] for q in fd["points"]]
    assert all(b < a for a, b in zip(hs, hs[1:])), "traced downwards without a turn (a fold would split the branch)"
    assert all(q["status"] in ("converged", "trivial_multiplier_off") and q["residual"] <= 1e-8 for q in fd["points"])
    # the REPORT row: the lower end of the 128-link hysteresis is max(lowest stable flat, lowest stable out of plane),
    # each before its part leaves the family (the first jump or removed point), recomputed here from the records
    def lowest_stable(names):
        lo = math.inf
        for n in names:
            b = s["branches"].get(n)
            if not b:
                continue
            cuts = [t["h"] for t in b["transitions"] if t["kind"] == "jump"]
            cuts += [q["point"]["h"] for q in b.get("removed_points", [])]
            pts = b["points"]
            d = 1.0 if pts[-1]["h"] >= pts[0]["h"] else -1.0
            if cuts:
                c = min(cuts, key=lambda c: d * c)
                pts = [q for q in pts if d * (q["h"] - c) < 0]
            lo = min([lo] + [q["h"] for q in pts if q["stability"] == "stable"])
        return lo
    lo = max(lowest_stable(("flat", "flat_down")), lowest_stable(("up", "down", "down_low")))
    data = _rows()
    hy = data.meta["hysteresis"]["128"]
    assert hy is not None and hy[0] == pytest.approx(lo, abs=1e-12)
    assert lo < 0.30  # the trace went below the flat branch's start: the 'at least' is now a computed end
    row = next(c for c in data.comparisons if c.statement.startswith("hysteresis") and "128 links" in c.statement)
    assert f"{lo:.6g}" in row.ours


def test_trivial_off_points_reasons_are_the_stored_numbers():
    n_off = 0
    for links in (64, 128):
        s = _study(links)
        tof = s.get("trivial_off_points")
        if tof is None:
            pytest.skip("run scripts/wall_trivial_off.py --commit")
        for r in tof["points"]:
            q = s["branches"][r["branch"]]["points"][r["index"]]
            assert q["h"] == r["h"]
            if r["plan"] == "done_2M":
                assert r["trivial_error_2M"] <= 1e-6 and r["status_2M"] == "converged"
                continue
            n_off += 1
            if r.get("order") is not None:  # the observed order, recomputed from the two stored errors
                assert r["order"] == pytest.approx(math.log2(r["trivial_error_M"] / r["trivial_error_2M"]), rel=1e-12)
            if r["plan"] == "refine":  # attempted only where one halving is predicted to suffice
                assert r["predicted_4M"] <= 1e-6
            res = r.get("result")
            if res is not None and res["status"] == "converged":
                # refined: the contract met, the stored point carries the 4 M values and its earlier ones
                assert res["trivial_error"] <= 1e-6 and res["residual"] <= 1e-9 and res["steps"] == 4 * r["steps"]
                if "refined_4M" in q:  # the point carries its branch's stored M state: M values kept, 4 M beside
                    assert q["refined_4M"]["status"] == "converged" and q["status"] == "trivial_multiplier_off"
                else:
                    assert q["status"] == "converged" and q["steps"] == res["steps"]
                    assert q["previous_refine"]["status"] == "trivial_multiplier_off"
            else:  # not refined: the honest status is kept, with a reason
                assert q["status"] == "trivial_multiplier_off" and r["reason"]
    assert n_off == 11  # the 11 points the re-verification left off after 2 M (issue 10's last note)


def test_down_low_family_verdict_is_its_distances():
    s = _study(128)
    dlf = s.get("down_low_family")
    if dlf is None:
        pytest.skip("run scripts/wall_down_low_family.py --commit")
    assert dlf["comparison"]
    for r in dlf["comparison"]:
        # two points of one orbit give ~0 (the method's check at 64 links: 0 to rounding); the same_ratio criterion
        assert r["d_A_B"] is not None and r["d_A_B"] > 0
        on = ("A" if r["d_down_low_A"] < dlf["same_ratio"] * r["d_A_B"] else
              "B" if r["d_down_low_B"] < dlf["same_ratio"] * r["d_A_B"] else "neither")
        assert on == r["on_family"]
        # the trace's own state re-shot at its h is the committed point (P' to 1e-9 relative: residual 1e-9 amplified
        # by 1 / |1 - mu_c| <= 1 / 0.005 at these h gives 2e-7 at worst; measured far smaller)
        assert abs(r["P_down_low"] - r["P_committed"]) / r["P_committed"] <= 2e-7
    dl = s["branches"]["down_low"]
    off = {round(r["h"], 12) for r in dlf["comparison"] if r["on_family"] != "A"}
    assert not off & {round(q["h"], 12) for q in dl["points"]}  # points of another orbit left the branch
    assert off == {round(q["point"]["h"], 12) for q in dl.get("removed_points", [])
                   if "wall_down_low_family" in q["why"]}
    if all(r["on_family"] == "A" for r in dlf["comparison"]):
        assert dlf["verdict"].startswith("A:")


@pytest.mark.slow
def test_flat_down_128_lowest_stable_orbit_by_time_stepping():
    """The 128-link flat branch's lowest stable point (its stored state): the flow map iterated for 10 periods,
    nothing solved, returns to the state to 1e-3 (the shooting tolerance times the transient growth of rounding,
    damped by the leading multiplier < 1), and the orbit stays flat (flatness below 0.3, Fig. WallPeriodVSh's
    threshold; stored flatness ~1e-3 .. 1e-2 on this branch)."""
    import numpy as np

    from wavefamily.orbits.chain import ChainSystem

    s = _study(128)
    fd = s["branches"].get("flat_down")
    if fd is None or fd.get("last_stable_index") is None:
        pytest.skip("no 128-link flat_down branch")
    q = fd["points"][fd["last_stable_index"]]
    x = np.asarray(fd["last_stable_vector"])
    sysq = ChainSystem(wall.wall_scene(128, q["h"]), q["steps"], kernel="auto")
    y = x.copy()
    for _ in range(10):
        y = sysq.flow(y, q["T"])
    assert np.linalg.norm(y - x) / np.linalg.norm(x) <= 1e-3
    assert wall._flatness(sysq.physical(y)) < 0.3


def test_low_h_scaled_families_stay_off_the_wall_plane():
    """scripts/wall_low_h_scaled.py: the 64-link families A and B below h = 0.00625.  Each point called off-plane
    has x_rms within a factor 2 of the h^2 law fitted at the start (the planar orbit's x_rms at these h is
    4e-8 .. 1e-6 in scripts/wall_low_h_families.py, 30x or more below the law: the factor 2 separates the two), a converged residual (<= 1e-10: the
    script's tol 1e-11 with margin), the trivial multiplier at 1 to the 1e-6 contract; lowest_off_plane recomputed."""
    s = _study(64)
    lhs = s.get("low_h_scaled")
    if lhs is None:
        pytest.skip("run scripts/wall_low_h_scaled.py --commit")
    for f, pts in lhs["families"].items():
        c = pts[0]["x_rms"] / lhs["h_start"] ** 2
        for q in pts[1:]:
            law = c * q["h"] ** 2
            assert q["x_rms_law"] == pytest.approx(law, rel=1e-12)
            assert q["off_plane"] == (q["status"] in ("converged", "trivial_multiplier_off") and q["residual"] <= 1e-8
                                      and 0.5 * law <= q["x_rms"] <= 2 * law)
            if q["off_plane"]:
                assert q["residual"] <= 1e-10 and q["trivial_error"] <= 1e-6
        assert lhs["lowest_off_plane"][f] == min(q["h"] for q in pts if q["off_plane"])
        assert lhs["lowest_off_plane"][f] < lhs["h_start"]
