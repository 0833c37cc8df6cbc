"""The 64-link nearly flat study (slow): a run from the straight start at h = 0.42, the orbit shot
from its final state, the approach rate against the orbit's multiplier, and the sweep's window test
started on the orbit.  Plus (default, cheap) the committed study's verdicts recomputed from its numbers.

The references are not the code under test: the approach rate comes from the Poincare returns of a
long simulation (time-stepping), the multiplier from the Arnoldi eigenvalues of the shooting
monodromy (Newton-Krylov); the two are independent computations of the same Floquet exponent.
"""

import math

import numpy as np
import pytest

from wavefamily.dynamics import nearly_flat as nf
from wavefamily.figures import wall_nearly_flat as fig


@pytest.fixture(scope="module")
def committed():
    st = fig.load_committed(64)
    if st is None:
        pytest.skip("no committed study (scripts/wall_nearly_flat.py --commit)")
    return st


def test_committed_verdicts_are_those_of_their_numbers(committed):
    """The figure's verdicts, recomputed from the committed numbers by verdicts(), equal the study's
    verdict per h; a wrong multiplier (|mu_max| = 0.99999: t_settle far beyond t = 6000) flips a periodic
    h to slowly attracting."""
    from wavefamily.figures._framework import Context

    data = fig.compute(fig.params("quick"), Context("t", "/tmp/unused", stream=None, fingerprint="t"))
    num = data.meta["verdict_numbers"]
    v = fig.verdicts(num)
    for q in committed["points"]:
        assert v[f"verdict_{q['h']:g}"] == fig.VERDICT_CODE[q["verdict"]["verdict"]]
    per = [i for i, h in enumerate(num["h"]) if v[f"verdict_{h:g}"] == fig.VERDICT_CODE["periodic"]]
    if per:
        i = per[0]
        bad = {k: list(c) for k, c in num.items()}
        bad["mu_max"][i] = 0.99999
        assert fig.verdicts(bad)[f"verdict_{num['h'][i]:g}"] == fig.VERDICT_CODE["slowly attracting periodic"]


def test_figure_quick_level_reads_the_committed_study_and_plots(committed, tmp_path):
    """Quick level: one row per committed h (nothing simulated), and the provenance names the solvers'
    fingerprint of the committed study."""
    from wavefamily.figures._framework import Context

    data = fig.compute(fig.params("quick"), Context("t", tmp_path, stream=None, fingerprint="t"))
    assert data.tables["points"]["h"].size == len(committed["points"])
    assert data.meta["provenance"]["solver_fingerprint"] == committed["solver_fingerprint"]


@pytest.mark.slow
def test_figure_plots_from_its_data(committed, tmp_path):
    """The plot writes its PNG and PDF from the data alone (slow: ~5 s of CPU in matplotlib)."""
    from wavefamily.figures._framework import Context

    data = fig.compute(fig.params("quick"), Context("t", tmp_path, stream=None, fingerprint="t"))
    fig.plot(data, tmp_path / "wall_nearly_flat")
    assert (tmp_path / "wall_nearly_flat.png").stat().st_size > 0
    assert (tmp_path / "wall_nearly_flat.pdf").stat().st_size > 0


@pytest.mark.slow
def test_64_links_h042_orbit_approach_and_window_test(tmp_path):
    """h = 0.42, 64 links (the sweeps' nearly flat state): from a t = 1500 run, shooting converges
    (residual <= 1e-9, trivial multiplier 1 to 1e-6) to a stable orbit that the run's final state lies
    on (distance <= 1e-3); the run's Poincare returns approach it exponentially at the rate
    log|mu_max| / T (within 10%: the sub-leading multipliers in the early returns, 3 sigma of the
    fit); and the window test emulated on the exact orbit reproduces what simulate started on the
    orbit reports (its Rc_mid window mean)."""
    memo = nf.study_memo(tmp_path)
    pt = nf.run_point(64, 0.42, memo=memo, t_long=1500.0, stages=("series", "orbit", "on_orbit"))
    s = nf.summary_of(pt)
    o = s["orbit"]
    assert o["ok"] and o["residual"] <= 1e-9 and o["trivial_error"] <= 1e-6
    assert o["mu_max"] < 1.0 and o["distance"] <= 1e-3
    ap = s["approach"]
    if ap["law"] == "exponential":
        chk = nf.rate_check(ap["rate"], ap["rate_err"], o["mu_max"], o["P"], rtol=0.1)
        assert chk["agrees"], chk
    else:  # converged to the floor within the first returns: |mu_max| must then be small
        assert o["mu_max"] ** (1500.0 * pt["series"]["omega0"] / o["P"] / 10) < 1e-3
    # the window test on the exact orbit (emulated: no dynamics) against simulate started on the orbit:
    # the period is stationary to 1e-5 in both; the emulated windows' Rc_mid means bracket simulate's
    # last one (within their own spread plus rtol): the emulation models what the test sees
    em = s["window_emulation"]
    assert em["max_period_change"] <= 1e-5
    rc = np.asarray(em["Rc_mid_prime"])
    sim_rc = s["on_orbit"]["Rc_mid"]
    assert abs(sim_rc - rc.mean()) <= np.ptp(rc) + 1e-4 * rc.mean(), (sim_rc, rc)
