"""Every verdict (`agrees`) is computed from numbers of the run, and a wrong number flips it.

Table-driven over the Comparison-producing code paths of the analytic-core figures: each figure
keeps the numbers its verdicts come from in ``meta["verdict_numbers"]``; the test recomputes the
verdicts from them (they must equal the stored ones), then replaces one number by a deliberately
wrong value and checks that exactly that verdict flips.
"""

import math

import pytest

from wavefamily.figures import _framework as fw
from wavefamily.figures import alpha_vs_e, prolate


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


# a literal False is allowed only where the run produced no number to compare (a failed chain run,
# a transition not found on the grid): a verdict "does not agree" that the run's outcome earns
NO_NUMBER_BRANCHES = [("chain_convergence.py", False), ("wall_period_vs_h.py", False)]


def test_no_figure_hard_codes_a_verdict():
    # every Comparison-producing code path of every figure: `agrees` is computed (or None), never True/False
    found = _literal_verdicts()
    assert not [f for f in found if f[1] is True]  # a literal True is never earned
    assert sorted(f for f in found if f not in NO_NUMBER_BRANCHES) == []
