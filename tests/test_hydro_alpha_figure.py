"""The hydro_alpha figure (alpha(h), Rc', P' above the wall with local drag, RFT and RPY): its table and
REPORT rows are the stored points' numbers, re-derived here from the JSON lines of
wavefamily/figures/forest_hydro_alpha.out by a separate parse."""
import json
import math

import numpy as np
import pytest

from wavefamily.figures import hydro_alpha as ha


class _Ctx:
    """A context whose memo recomputes nothing: the quick check point is served from a fixed dict."""

    def __init__(self, value):
        self.value = value

    def memo(self, key, fn):
        return self.value

    def progress(self, *a, **k):
        pass


def _lines():
    out = {}
    for line in ha.STORED.read_text().splitlines():
        if line.startswith("{"):
            d = json.loads(line)
            out[(d["case"], d["drag"])] = d  # the last line of a point wins, as in the figure
    return out


def test_table_and_rows_are_the_stored_numbers(tmp_path):
    if not ha.STORED.exists():
        pytest.skip("the stored table wavefamily/figures/forest_hydro_alpha.out is missing")
    ref = _lines()
    check = ref[("wall_N32_h0.3", "local_sbdf2")]
    d = ha.compute(ha.params("quick"), _Ctx(dict(check)))
    T = d.tables["points"]
    assert T["h"].size == len(ref) == 18
    for j in range(T["h"].size):
        v = ref[(f"wall_N32_h{T['h'][j]:g}", ha.DRAGS[int(T["drag"][j])])]
        # the figure's derived columns against the closed forms applied to the JSON values: rounding only
        assert T["alpha_over_h"][j] == pytest.approx(v["alpha"] / T["h"][j], rel=1e-12)
        assert T["beta_fit"][j] == pytest.approx(v["Rc_mid"] ** -3, rel=1e-12)
        assert T["pvsrc"][j] == pytest.approx(v["period"] / (2 * math.pi * v["Rc_mid"] * math.sqrt(1 - v["alpha"] ** 2)),
                                              rel=1e-12)
        assert T["steady"][j] == (v["status"] == "steady")
    # the check point served unchanged: the three comparisons agree (same numbers)
    assert len(d.comparisons) == 3 and all(c.agrees for c in d.comparisons)
    # the RPY row of the REPORT: its steady mean of alpha / h, recomputed here
    rpy = [v["alpha"] / float(k[0].rsplit("_h", 1)[1]) for k, v in ref.items() if k[1] == "rpy" and v["status"] == "steady"]
    assert f"| RPY, wall | {len(rpy)} of 6 | {np.mean(rpy):.3f} |" in d.meta["report_markdown"]


def test_a_disagreeing_check_point_is_flagged():
    # the verdict is computed: a recomputed point 1 % off the stored one fails the 2e-3 tolerance
    if not ha.STORED.exists():
        pytest.skip("the stored table wavefamily/figures/forest_hydro_alpha.out is missing")
    v = dict(_lines()[("wall_N32_h0.3", "local_sbdf2")])
    v["Rc_mid"] *= 1.01
    d = ha.compute(ha.params("quick"), _Ctx(v))
    verdicts = {c.statement.split("'s stored ")[1].split(" (")[0]: c.agrees for c in d.comparisons}
    assert verdicts == {"Rc'": False, "P'": True, "alpha": True}


@pytest.mark.slow
def test_quick_level_recomputes_its_check_point(tmp_path):
    from wavefamily.figures._framework import Context

    d = ha.compute(ha.params("quick"), Context("hydro_alpha", tmp_path, stream=None))
    assert all(c.agrees for c in d.comparisons)
    ha.plot(d, tmp_path / "hydro_alpha")
    assert (tmp_path / "hydro_alpha.png").stat().st_size > 10_000


def test_full_level_asks_for_every_point_once():
    # the full level computes each (h, drag) through one memo keyed by the script's case dict; served here
    # from the stored lines, its table is the same as the quick level's
    if not ha.STORED.exists():
        pytest.skip("the stored table wavefamily/figures/forest_hydro_alpha.out is missing")
    ref = _lines()
    asked = []

    class Full(_Ctx):
        def probe(self, key):
            c = key["case"]
            asked.append((c["h"], c["drag"]))
            assert c == ha.case(c["h"], c["drag"])
            return dict(ref[(c["name"], c["drag"])])

        def memo(self, key, fn):
            raise AssertionError("every point is stored: nothing is computed")

    full = ha.compute(ha.params("full"), Full(None))
    quick = ha.compute(ha.params("quick"), _Ctx(dict(ref[("wall_N32_h0.3", "local_sbdf2")])))
    assert sorted(asked) == sorted((h, d) for h in ha.HS for d in ha.DRAGS)
    for k in ("h", "drag", "Rc", "P", "alpha", "steady"):
        assert np.array_equal(full.tables["points"][k], quick.tables["points"][k])
    assert full.comparisons == ()


def test_full_level_computes_the_missing_points_longest_first_and_stores_each(monkeypatch):
    # the points the memo lacks go through map_points (here a thread pool, one worker: the submission order
    # is the run order), the RPY ones first, and each is stored through ctx.memo; ha.point is replaced by the
    # stored lines (no simulation), so the table must equal the quick level's
    from concurrent.futures import ThreadPoolExecutor

    if not ha.STORED.exists():
        pytest.skip("the stored table wavefamily/figures/forest_hydro_alpha.out is missing")
    ref = _lines()
    missing = {(0.1, "local_sbdf2"), (0.4, "rpy"), (0.2, "rft")}
    ran, stored = [], {}
    monkeypatch.setattr(ha, "point", lambda c: ran.append((c["h"], c["drag"])) or dict(ref[(c["name"], c["drag"])]))

    class Part(_Ctx):
        def probe(self, key):
            c = key["case"]
            return None if (c["h"], c["drag"]) in missing else dict(ref[(c["name"], c["drag"])])

        def memo(self, key, fn):
            c = key["case"]
            stored[(c["h"], c["drag"])] = v = fn()
            return v

    cases = [ha.case(h, d) for h in ha.HS for d in ha.DRAGS]
    with ThreadPoolExecutor(max_workers=1) as ex:
        pts = ha._full_points(cases, Part(None), executor=ex)
    assert ran == [(0.4, "rpy"), (0.2, "rft"), (0.1, "local_sbdf2")]
    assert set(stored) == missing and len(pts) == 18
    quick = ha.compute(ha.params("quick"), _Ctx(dict(ref[("wall_N32_h0.3", "local_sbdf2")])))
    for (h, d), v in pts.items():
        j = np.flatnonzero((quick.tables["points"]["h"] == h) & (quick.tables["points"]["drag"] == ha.DRAGS.index(d)))
        assert quick.tables["points"]["Rc"][j[0]] == v["Rc_mid"]
