"""Every verdict (`agrees`) is computed from numbers of the run, and a wrong number flips it.

Table-driven over the Comparison-producing code paths of the figures: each figure keeps the
numbers its verdicts come from in ``meta["verdict_numbers"]`` and computes the verdicts with a
pure ``verdicts(num)``; the test recomputes the verdicts from the numbers (they must equal the
stored ones), then replaces one number by a deliberately wrong value and checks that exactly
that verdict flips.  The analytic figures are run here (seconds); the simulation figures take
minutes, so their numbers are read from the committed records (paper_figures/data), whose
comparisons hold them as ``ours`` / ``uncertainty`` (written before ``verdict_numbers`` existed).
"""

import csv
import json
import math
import re
from pathlib import Path

import pytest

from wavefamily.figures import _framework as fw
from wavefamily.figures import (alpha_vs_e, chain_convergence, helical_branch, obstacles_chaos, onset, period_vs_h,
                                prolate, r_vs_l, rad_curv_vs_h, selection, wall_multipliers, wall_period_vs_h,
                                wave_shapes, work_precision)

DATA = Path(__file__).resolve().parents[1] / "paper_figures" / "data"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    ctx = fw.Context("t", tmp_path_factory.mktemp("v"), stream=None, fingerprint="test")
    a = alpha_vs_e.compute(dict(alpha_vs_e.params("quick"), n_per_branch=40, n_mp_check=3, bvp_level=None), ctx)
    p = prolate.compute(dict(prolate.params("quick"), n_per_period=60), ctx)
    return {"alpha_vs_e": a, "prolate": p}


# figure, verdict, number, wrong value (why it is wrong)
WRONG = [
    ("alpha_vs_e", "tail", "four_e_alpha", 1.0 + 1e-9),                 # alpha(e) off by 1e-9 relative
    ("alpha_vs_e", "two_values", "e_two", [0.959, 0.98]),                 # both on the librating side
    ("alpha_vs_e", "two_values", "round_trip", 1e-8),                     # energy_ratio inverts badly
    ("alpha_vs_e", "separatrix", "sep_scaled", [3.9] * 19 + [6.0]),       # alpha stalling near 0.9
    ("alpha_vs_e", "small_oscillations", "one_plus_alpha", 1e-6),         # slope 1 instead of 1/2
    ("alpha_vs_e", "printed_form", "printed", -0.135222221038420),       # a printed form that were right
    ("prolate", "rotating_loops", "rot_wz", [0.1, 0.9]),                  # w_z of one sign
    ("prolate", "cycloid", "gap", 0.0),                                    # equal to a cycloid
    ("prolate", "cycloid", "gap", 0.8),                                    # far from it
    ("prolate", "librating_no_loops", "lib_wz", [-0.2, 0.3]),             # w_z of both signs
]
VERDICTS = {"alpha_vs_e": alpha_vs_e.verdicts, "prolate": prolate.verdicts}
ORDER = {"alpha_vs_e": ["tail", "two_values", "separatrix", "small_oscillations", "printed_form"],
         "prolate": ["rotating_loops", "cycloid", "librating_no_loops"]}


@pytest.mark.parametrize("fig", sorted(VERDICTS))
def test_stored_verdicts_are_those_of_the_stored_numbers(runs, fig):
    data = runs[fig]
    v = VERDICTS[fig](data.meta["verdict_numbers"])
    assert [c.agrees for c in data.comparisons[: len(ORDER[fig])]] == [v[k] for k in ORDER[fig]]


@pytest.mark.parametrize("fig, verdict, number, wrong", WRONG)
def test_a_wrong_number_flips_its_verdict(runs, fig, verdict, number, wrong):
    num = dict(runs[fig].meta["verdict_numbers"])
    good = VERDICTS[fig](num)
    num[number] = wrong
    bad = VERDICTS[fig](num)
    assert bad[verdict] is (not good[verdict])
    assert {k: x for k, x in bad.items() if k != verdict} == {k: x for k, x in good.items() if k != verdict}


def test_the_bvp_overlay_verdict_flips():
    assert alpha_vs_e.verdict_bvp(3e-7) and not alpha_vs_e.verdict_bvp(2e-4) and not alpha_vs_e.verdict_bvp(math.nan)


def test_within_refuses_non_finite_and_scales_relative():
    assert fw.within(1.0 + 1e-10, 1.0, 1e-9) and not fw.within(math.inf, 1.0, 1e300)
    assert fw.within(101.0, 100.0, 0.011, rel=True) and not fw.within(102.0, 100.0, 0.011, rel=True)


def _literal_verdicts():
    """(file, line) of every Comparison(...) in the figure modules whose verdict is a literal."""
    import ast
    from pathlib import Path

    import wavefamily.figures as figs

    found = []
    for path in sorted(Path(figs.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", "")) == "Comparison":
                args = node.args[5:6] + [k.value for k in node.keywords if k.arg == "agrees"]
                for a in args:
                    if isinstance(a, ast.Constant) and isinstance(a.value, bool):
                        found.append((path.name, a.value))
    return found


def test_no_figure_hard_codes_a_verdict():
    # every Comparison-producing code path of every figure: `agrees` is computed (or None), never
    # True/False; the no-number branches (a failed chain run, a transition not found on the grid)
    # get their "does not agree" from verdicts(num) too
    assert _literal_verdicts() == []


# ---------------------------------------------------------------------------------------------
# the simulation figures: numbers from the committed records, verdicts(num) only (no compute)


def _record(name):
    return json.loads((DATA / f"{name}.json").read_text())


def _table(name):
    with open(DATA / f"{name}.csv") as f:
        return [{k: float(x) for k, x in row.items()} for row in csv.DictReader(f)]


def _links(statement):
    return int(re.search(r"(\d+) links", statement).group(1))


def _from_rad_curv_vs_h(rec):
    """(num, verdict key of each comparison with a verdict, in order) from a committed record."""
    num, keys = {"links": rec["params"]["links"]}, []
    for c in rec["comparisons"]:
        st, N = c["statement"], None
        if st.startswith("Eq. R at h = 0"):
            N = _links(st)
            num[f"beta_{N}"], num[f"beta_err_{N}"] = c["ours"], c["uncertainty"]
            keys.append(f"beta_{N}")
        elif st.startswith("alpha = h"):
            N = _links(st)
            num[f"alpha_minus_h_{N}"] = c["ours"]
            keys.append(f"alpha_eq_h_{N}")
        elif st.startswith("Rc is nearly constant"):
            N = _links(st)
            num[f"Rc_spread_{N}"] = c["ours"]
            keys.append(f"Rc_constant_{N}")
        elif st.startswith("Rc' of"):
            num["Rc_links_rel"] = c["ours"]
            keys.append("links_close")
    return num, keys


def _from_period_vs_h(rec):
    num, keys = {}, []
    for c in rec["comparisons"]:
        st = c["statement"]
        if st.startswith("Eq. PvsRc with the paper's alpha = h"):
            num["PvsRc_h_dev"] = c["ours"]
            keys.append("PvsRc_alpha_h")
        elif st.startswith("Eq. PvsRc"):
            num["PvsRc_dev"] = c["ours"]
            keys.append("PvsRc")
        elif st.startswith("P' agrees for both"):
            num["P_links_rel"] = c["ours"]
            keys.append("P_links")
    if "PvsRc_h_dev" not in num:
        # the committed record predates this comparison: its number from the committed points
        # (64 links, the h kept by compute: all but the two highest when more than three)
        rows = [r for r in _table("period_vs_h__points") if r["links"] == 64 and r["ok"] == 1]
        hs = sorted({r["h"] for r in rows})
        keep = hs[:-2] if len(hs) > 3 else hs
        num["PvsRc_h_dev"] = max(abs(2 * math.pi * r["Rc_mid"] * math.sqrt(1 - r["h"] ** 2) / r["period"] - 1)
                                 for r in rows if r["h"] in keep)
    return num, keys


def _from_wall_period_vs_h(rec):
    num, keys = {}, []
    for c in rec["comparisons"]:
        for key, target, _, _ in wall_period_vs_h.TRANSITIONS:
            if c["statement"].startswith(f"non-analytic point at h ~ {target}"):
                num[key] = None if isinstance(c["ours"], str) else [c["ours"], c["uncertainty"]]
                keys.append(key)
    return num, keys


R_VS_L_KEYS = {  # statement prefix -> (verdict, number from ``ours``, number from ``uncertainty``)
    "Fig. RvsL(a)": ("Rc_levels_off", "Rc_level_L", None), "Fig. RvsL(b)": ("P_levels_off", "P_level_L", None),
    "L = 14: Rc_mid": ("Rc_14", "dev14_R", None), "L = 14: P'": ("P_14", "dev14_P", None),
    "asymptotic R_c'": ("R_inf", "R_inf", "R_inf_error"), "Eq. R: beta": ("beta", "beta", "beta_error"),
    "period diverges": ("L_c", "L_c", None), "Rc_mid(L) non-monotonic": ("Rc_non_monotonic", "n_extrema_R", None),
    "P'(L) slightly": ("P_non_monotonic", "n_extrema_P", None),
}


def _from_r_vs_l(rec):
    num, keys = {}, []
    for c in rec["comparisons"]:
        st = c["statement"]
        for prefix, (key, x, dx) in R_VS_L_KEYS.items():
            if st.startswith(prefix):
                num[x] = c["ours"]
                if dx:
                    num[dx] = c["uncertainty"]
                keys.append(key)
        if st.startswith("chain simulation"):
            b = re.fullmatch(r"straight at L <= ([\d.]+), moving at L >= ([\d.]+)", c["ours"])
            # the bracket as printed (3 digits): enough for L_c = 3.127 against 2.32 .. 4.18
            num["chain_straight_max"], num["chain_moving_min"] = (float(b[1]), float(b[2])) if b else (None, None)
            keys.append("chain_onset")
    return num, keys


def _from_helical_branch(rec):
    num, keys = {"links": []}, []
    for c in rec["comparisons"]:
        st = c["statement"]
        if st.startswith("Eq. PvsRc, P' = 2 pi Rc sqrt(1 - alpha^2), alpha measured"):
            n = _links(st)
            num["links"].append(n)
            num[f"PvsRc_dev_{n}"] = c["ours"]
            keys.append(f"PvsRc_{n}")
        elif st.startswith("R_c nearly constant"):
            n = _links(st)
            num[f"Rc_spread_{n}"] = c["ours"]
            keys.append(f"Rc_constant_{n}")
        elif st.startswith("Fig. RadCurvVSh: Rc for 64"):
            num["Rc_links_rel"] = c["ours"]
            keys.append("Rc_links")
        elif st.startswith("Fig. PeriodVSh(a)"):
            num["P_links_rel"] = c["ours"]
            keys.append("P_links")
    return num, keys


def _from_chain_convergence(rec):
    m = rec["meta"]  # the record's meta holds every number of the verdicts
    num = {"failed_links": m["failed_links"], **{f"{q}_{x}": m[f"{q}_{x}"] for q in chain_convergence.QUANTITIES
                                                 for x in ("order", "finest_change", "error_finest")}}
    keys = []
    for c in rec["comparisons"]:
        st = c["statement"]
        q = next(q for q in chain_convergence.QUANTITIES if f" {q} " in st) if "every chain" not in st else None
        keys.append("all_ran" if q is None else f"{q}_order" if "observed order" in st else
                    f"{q}_converges" if "converges as N grows" in st else f"{q}_continuum")
    return num, keys


def _from_onset(rec):
    (c,) = [c for c in rec["comparisons"] if c["agrees"] is not None]
    return {"L_c": c["ours"]}, ["L_c"]


def _from_wave_shapes(rec):
    num, keys = {"tol": rec["meta"]["tol"]}, []
    for c in rec["comparisons"]:
        st = c["statement"]
        if st.startswith("Eq. SRalpha"):
            num["S_pred"] = c["ours"]
            keys.append("SRalpha")
        elif st.startswith("Eqs. avecosthetaElliptic"):
            e = float(re.search(r"E/g = ([-\d.e]+)", st).group(1))
            label = {-0.5: "librating_small", 5.0: "rotating_fast"}[e]
            # the paper's alpha as printed in the record (10 decimals: 1e-10, far below 10 tol = 1e-5)
            num[f"printed_{label}"] = [float(c["paper"].split()[0]), c["ours"]]
            keys.append(f"printed_{label}")
    return num, keys


def _from_work_precision(rec):
    # ours as recorded: the ratio rounded to 0.01, the speedup to 0.1 (far from the bounds 3x, 30x)
    (a, b) = rec["comparisons"]
    return {"alpha_cost_ratio": a["ours"], "chain_speedup": b["ours"]}, ["alpha_cost", "chain_speedup"]


def _from_wall_multipliers(rec):
    # the figure's comparisons in its order: per chain size and transition the paper row, then the
    # sweep-bracket row where the transition was located and a bracket exists (wall_multipliers.compute)
    from wavefamily.figures import wall_multipliers as wm

    num, keys = rec["meta"]["verdict_numbers"], []
    for N in num["links"]:
        for key, _, _, _ in wm.TRANSITIONS:
            keys.append(f"{key}_{N}")
            if num[f"{key}_{N}"] is not None and wm.SWEEP_BRACKETS.get(int(N), {}).get(key) is not None:
                keys.append(f"{key}_{N}_in_sweep")
    return num, keys


SIM = {"rad_curv_vs_h": (rad_curv_vs_h, _from_rad_curv_vs_h), "period_vs_h": (period_vs_h, _from_period_vs_h),
       "wall_period_vs_h": (wall_period_vs_h, _from_wall_period_vs_h), "r_vs_l": (r_vs_l, _from_r_vs_l),
       "helical_branch": (helical_branch, _from_helical_branch),
       "chain_convergence": (chain_convergence, _from_chain_convergence), "onset": (onset, _from_onset),
       "wave_shapes": (wave_shapes, _from_wave_shapes), "work_precision": (work_precision, _from_work_precision),
       "wall_multipliers": (wall_multipliers, _from_wall_multipliers)}


def _sim_numbers(fig):
    return SIM[fig][1](_record(fig))


@pytest.mark.parametrize("fig", sorted(SIM))
def test_committed_verdicts_are_those_of_their_numbers(fig):
    rec = _record(fig)
    num, keys = _sim_numbers(fig)
    stored = [c["agrees"] for c in rec["comparisons"] if c["agrees"] is not None]
    v = SIM[fig][0].verdicts(num)
    assert len(keys) == len(stored) > 0  # every stored verdict was matched to its number
    assert [v[k] for k in keys] == stored
    if "verdict_numbers" in rec["meta"]:  # a record written since the numbers are kept
        assert SIM[fig][0].verdicts(rec["meta"]["verdict_numbers"]) == v


# the selected scale: no committed record; R_1 = 2.72325798451 from the tether half-line problem
# (docs/selection.md, tether_problem(30.0))
SELECTION_NUM = {"R_inf": 2.72325798451}

# figure, verdict, number, wrong value (why it is wrong); good values: the committed records
WRONG_SIM = [
    ("rad_curv_vs_h", "beta_64", "beta_64", 0.0510),            # 0.001 off: twice the paper's +- 0.0005
    ("rad_curv_vs_h", "beta_128", "beta_128", 0.0490),          # 0.001 below
    ("rad_curv_vs_h", "alpha_eq_h_64", "alpha_minus_h_64", 0.005),  # the stored "no" (0.026): 0.005 is within 0.02
    ("rad_curv_vs_h", "alpha_eq_h_128", "alpha_minus_h_128", 0.05),  # alpha 0.05 off h
    ("rad_curv_vs_h", "Rc_constant_64", "Rc_spread_64", 0.15),  # Rc varying by 15%
    ("rad_curv_vs_h", "Rc_constant_128", "Rc_spread_128", 0.2),  # by 20%
    ("rad_curv_vs_h", "links_close", "Rc_links_rel", 0.05),     # the chain sizes 5% apart
    ("period_vs_h", "PvsRc", "PvsRc_dev", 0.04),                # Eq. PvsRc 4% off the measured P'
    ("period_vs_h", "PvsRc_alpha_h", "PvsRc_h_dev", 0.1),       # alpha = h 10% off
    ("period_vs_h", "P_links", "P_links_rel", 0.03),            # periods of the two sizes 3% apart
    ("wall_period_vs_h", "flat_to_helix", "flat_to_helix", [0.30, 0.02]),  # a jump at 0.28 .. 0.32: 0.065 too low
    ("wall_period_vs_h", "flat_to_helix", "flat_to_helix", None),          # no jump found on the grid
    ("wall_period_vs_h", "helix_to_flat", "helix_to_flat", [0.46, 0.02]),  # 0.035 above 0.425 +- 0.03
    ("r_vs_l", "Rc_levels_off", "Rc_level_L", 30.0),            # levelling off at 30, not about 20
    ("r_vs_l", "P_levels_off", "P_level_L", 8.0),               # P' constant already at 8, not about 15
    ("r_vs_l", "Rc_14", "dev14_R", 0.035),                      # 3.5% off at L = 14
    ("r_vs_l", "P_14", "dev14_P", 0.05),                        # 5% off
    ("r_vs_l", "R_inf", "R_inf", 2.74),                         # 0.026 above 2.7144 +- 0.009
    ("r_vs_l", "beta", "beta", 0.0485),                         # 0.0015 below 0.05 +- 0.0005
    ("r_vs_l", "L_c", "L_c", 3.6),                              # onset at 3.6 (still in the chain's 2.32 .. 4.18)
    ("r_vs_l", "Rc_non_monotonic", "n_extrema_R", 0),           # monotonic
    ("r_vs_l", "P_non_monotonic", "n_extrema_P", 0),            # monotonic
    ("r_vs_l", "chain_onset", "chain_moving_min", 3.0),         # the chain moving below L_c = 3.127
    ("r_vs_l", "chain_onset", "chain_straight_max", None),      # no straight chain run: no bracket
    ("helical_branch", "PvsRc_64", "PvsRc_dev_64", 0.06),       # Eq. PvsRc 6% off
    ("helical_branch", "PvsRc_128", "PvsRc_dev_128", 0.1),      # 10% off
    ("helical_branch", "Rc_constant_64", "Rc_spread_64", 0.12),  # Rc varying by 12%
    ("helical_branch", "Rc_constant_128", "Rc_spread_128", 0.11),  # by 11%
    ("helical_branch", "Rc_links", "Rc_links_rel", 0.06),       # Rc of the two sizes 6% apart
    ("helical_branch", "P_links", "P_links_rel", 0.07),         # periods 7% apart
    ("chain_convergence", "all_ran", "failed_links", [32]),     # the finest chain failed
    ("chain_convergence", "Rc_mid_order", "Rc_mid_order", 1.0),  # first order, not second
    ("chain_convergence", "period_converges", "period_finest_change", 2e-3),  # finest pair 0.2% apart
    ("chain_convergence", "Rc_mid_continuum", "Rc_mid_error_finest", 0.02),  # 2% off the BVP
    ("chain_convergence", "period_continuum", "period_error_finest", 0.011),  # 1.1% off
    ("onset", "L_c", "L_c", 3.55),                              # onset at 3.55, beyond "about 3" (+- 0.5)
    ("wave_shapes", "SRalpha", "S_pred", 1.0 + 2e-6),           # a turn 2e-6 longer than S = 1
    ("wave_shapes", "printed_librating_small", "printed_librating_small", [-0.7410, -0.7410196059]),  # 2e-5 off
    ("wave_shapes", "printed_rotating_fast", "printed_rotating_fast", [0.0506, 0.0505750213]),  # 2.5e-5 off
    ("work_precision", "alpha_cost", "alpha_cost_ratio", 3.2),  # stable form 3.2x the naive one
    ("work_precision", "chain_speedup", "chain_speedup", 25.0),  # only 25x faster
    # the committed 64-link study locates both folds: the flat orbit's at 0.383206 (within 0.01 of
    # the paper's 0.385: yes; outside the quick sweep's (0.30, 0.38): no) and the out-of-plane
    # orbit's at 0.409973 (0.015 below 0.425: no; inside (0.38, 0.42): yes). Each wrong value flips
    # one verdict and keeps the other one of its pair:
    ("wall_multipliers", "flat_to_helix_64", "flat_to_helix_64", [0.40, 1e-5]),     # 0.015 off 0.385, still outside (0.30, 0.38)
    ("wall_multipliers", "helix_to_flat_64", "helix_to_flat_64", [0.419, 1e-5]),    # within 0.01 of 0.425, still inside (0.38, 0.42)
    ("wall_multipliers", "flat_to_helix_64_in_sweep", "flat_to_helix_64", [0.378, 1e-5]),  # inside (0.30, 0.38), still within 0.01
    ("wall_multipliers", "helix_to_flat_64_in_sweep", "helix_to_flat_64", [0.44, 1e-5]),   # outside (0.38, 0.42), still 0.015 off
    # the committed 128-link study: the flat fold at 0.383210 (within 0.01 of 0.385 and inside the
    # sweep's (0.380, 0.385): both yes), the out-of-plane fold at 0.409972 (0.015 below 0.425: no;
    # inside (0.405, 0.410): yes). Inside (0.380, 0.385) implies within 0.01 of 0.385, and inside
    # (0.405, 0.410) implies more than 0.01 from 0.425, so no value flips either paper verdict alone:
    # those rows flip the pair, named as a tuple.
    ("wall_multipliers", ("flat_to_helix_128", "flat_to_helix_128_in_sweep"), "flat_to_helix_128",
     [0.40, 1e-5]),                                                                 # 0.015 off and outside
    ("wall_multipliers", "flat_to_helix_128_in_sweep", "flat_to_helix_128", [0.379, 1e-5]),  # outside, still within 0.01
    ("wall_multipliers", ("helix_to_flat_128", "helix_to_flat_128_in_sweep"), "helix_to_flat_128",
     [0.418, 1e-5]),                                                                 # within 0.01 of 0.425 and outside
    ("wall_multipliers", "helix_to_flat_128_in_sweep", "helix_to_flat_128", [0.411, 1e-5]),  # outside (0.405, 0.410), still 0.014 off
    ("selection", "R_inf", "R_inf", 2.73),                      # 0.016 above 2.7144 +- 0.009
    ("selection", "R_inf", "R_inf", 2.70),                      # 0.014 below
]


def _numbers(fig):
    return dict(SELECTION_NUM) if fig == "selection" else dict(_sim_numbers(fig)[0])


@pytest.mark.parametrize("fig, verdict, number, wrong", WRONG_SIM)
def test_a_wrong_number_flips_its_verdict_simulation_figures(fig, verdict, number, wrong):
    f = selection.verdicts if fig == "selection" else SIM[fig][0].verdicts
    num = _numbers(fig)
    assert number in num  # the wrong value replaces a number the verdicts use
    good = f(num)
    num[number] = wrong
    bad = f(num)
    flips = set(verdict) if isinstance(verdict, tuple) else {verdict}  # a tuple: verdicts one implies
    assert all(bad[v] is (not good[v]) for v in flips)
    assert {k: x for k, x in bad.items() if k not in flips} == {k: x for k, x in good.items() if k not in flips}


def test_every_verdict_of_the_simulation_figures_has_a_wrong_number():
    for fig in [*SIM, "selection"]:
        f = selection.verdicts if fig == "selection" else SIM[fig][0].verdicts
        named = set()
        for g, v, _, _ in WRONG_SIM:
            if g == fig:
                named |= set(v) if isinstance(v, tuple) else {v}
        assert set(f(_numbers(fig))) == named, fig


def test_selection_verdict_of_the_tether_scale():
    assert selection.verdicts(SELECTION_NUM) == {"R_inf": True}


def test_every_verdict_producing_figure_computes_through_verdicts():
    # every figure module that makes Comparisons computes their verdicts by its verdicts(num)
    # from the numbers it keeps in meta["verdict_numbers"]
    import importlib
    import inspect

    import wavefamily.figures as figs

    names = [p.stem for p in sorted(Path(figs.__file__).parent.glob("*.py"))
             if not p.stem.startswith("_") and "Comparison(" in p.read_text()]
    assert {"rad_curv_vs_h", "period_vs_h", "wall_period_vs_h", "r_vs_l", "helical_branch", "chain_convergence",
            "selection", "alpha_vs_e", "prolate"} <= set(names)
    for name in names:
        mod = importlib.import_module(f"wavefamily.figures.{name}")
        src = inspect.getsource(mod)
        assert callable(getattr(mod, "verdicts", None)), name
        assert "verdicts(" in inspect.getsource(mod.compute) or "verdicts(num)" in src, name
        assert "verdict_numbers" in src, name


def test_obstacle_chaos_verdict_follows_its_numbers():
    # the committed quick run: no point has lambda_max above max(4 sigma, 0.005 omega0); one point with
    # lambda_max = 0.05 +- 0.002 (25 sigma) must turn the answer to "chaos"
    rec = _record("obstacles_chaos")
    num = rec["meta"]["verdict_numbers"]
    assert obstacles_chaos.verdicts(num) == {"chaos": False}
    assert rec["comparisons"][0]["ours"].startswith("no chaos")
    wrong = {"lambda_max": list(num["lambda_max"]) + [0.05], "lambda_err": list(num["lambda_err"]) + [0.002]}
    assert obstacles_chaos.verdicts(wrong) == {"chaos": True}
    # a failed point (NaN) never counts as chaos
    assert obstacles_chaos.verdicts({"lambda_max": [float("nan")], "lambda_err": [float("nan")]}) == {"chaos": False}
