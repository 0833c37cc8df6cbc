"""The bead chain against references that share no code with it.

* The 64-link chain's steady state (h = 0) against the continuum rotating state of the same length
  (wavefamily.filament.rotating_filament: a different model, Eq. microtubule as a co-rotating BVP,
  and a different code path), with the discrepancy bounded by the chain's own O(b^2) error
  estimate from two link counts.
* A real wall run (the paper's wall scene, 64 links, h = 0.3, below the first transition at
  h ~ 0.38): no bead reaches the singular plane, and P' matches a reference made by a different
  integrator (the paper's explicit RK4; the test runs the package's SBDF2).

References are quoted with their provenance (scripts/make_chain_references.py); the slow tests
recompute them here.
"""

import numpy as np
import pytest

import wavefamily as wf
from wavefamily.chain import simulate
from wavefamily.chain.studies import RHO0, StudySettings, chain_scene, refinement_dt
from wavefamily.scene import Observe, Run

L64 = 64 * 1.0 / RHO0  # L' = 29.706168535121783

# Continuum rotating state at L' = L64, h = 0: wavefamily.rotating_filament(L64) (solve_bvp on the
# co-rotating BVP of Eq. R2, default tol 1e-8: Omega and Rc_mid to ~1e-8 relative), printed by
# `scripts/make_chain_references.py continuum` on 2026-12-16.
CONTINUUM = {"Rc_mid": 2.72715482426842, "period": 17.11056431807214}


def _chain(N, rtol=1e-4):
    b = 64.0 / N  # fixed length L' = N b / rho0 = L64
    st = StudySettings(dt=refinement_dt(b), rtol=rtol, dimension=3)
    return simulate(chain_scene(links=N, b=b, settings=st))


def _check_against_continuum(coarse, fine, cont):
    for q in ("Rc_mid", "period"):
        x2, x1, xc = getattr(coarse, q), getattr(fine, q), cont[q]
        # Richardson: a chain error c b^2 makes X_cont - X(b) ~ (X(b) - X(2b)) / 3 at b = 1
        est = (x1 - x2) / 3.0
        ratio = (xc - x1) / est
        # the discrepancy to the continuum is the estimated O(b^2) error within a factor 2 either
        # way (measured 1.13 for Rc', 1.53 for P' with b = 2, 1: b = 2 (32 links at L' = 29.7) is
        # not yet fully asymptotic; the step error (~2e-5) and the stopping rule (rtol 1e-4) are
        # 10-100x smaller than est, 1.6e-2 (Rc') and 2.8e-2 (P')).  A chain converging to anything
        # else, or at first order, gives a ratio outside [0.5, 2].
        assert 0.5 <= ratio <= 2.0, (q, x2, x1, xc, ratio)
        assert abs(xc - x1) <= 2.0 * abs(est)


def test_64_link_chain_matches_the_continuum_rotating_state_within_its_b2_error():
    coarse, fine = _chain(32), _chain(64)
    assert coarse.status.code == fine.status.code == "steady"
    _check_against_continuum(coarse, fine, CONTINUUM)


@pytest.mark.slow
def test_continuum_reference_recomputed_and_the_chain_against_it():
    r = wf.rotating_filament(L64)
    # the quoted reference is what the continuum solver gives now (its tol is 1e-8)
    assert r.Rc_mid == pytest.approx(CONTINUUM["Rc_mid"], rel=1e-7)
    assert r.period == pytest.approx(CONTINUUM["period"], rel=1e-7)
    _check_against_continuum(_chain(32), _chain(64), {"Rc_mid": r.Rc_mid, "period": r.period})


@pytest.mark.slow
def test_64_and_128_links_converge_to_the_continuum_at_second_order():
    # the asymptotic pair b = 1, 0.5: measured ratios 1.02 (Rc') and 1.07 (P'); the Richardson limit
    # (4 X_128 - X_64) / 3 meets the continuum to 3.7e-5 (Rc') and 4.5e-5 (P') relative
    fine, finer = _chain(64), _chain(128)
    for q in ("Rc_mid", "period"):
        x1, x2, xc = getattr(fine, q), getattr(finer, q), CONTINUUM[q]
        assert 0.8 <= (xc - x2) / ((x2 - x1) / 3.0) <= 1.25
        assert (4 * x2 - x1) / 3 == pytest.approx(xc, rel=2e-4)  # step + stopping errors ~ 2e-5 each


# The paper's wall scene at 64 links and h = 0.3 (Eq. wallforce, strength 1, width 1; 3-D,
# straight start, seed 0; the first transition is at h ~ 0.38), integrated by the paper's RK4 at
# dt = 0.004 to the steady state (rtol 1e-4, windows of 100): `scripts/make_chain_references.py wall`,
# 2026-12-16.  RK4 shares the model but not the integrator (explicit, Baumgarte-stabilised tensions
# instead of SBDF2's implicit bending and exact projection).
WALL_RK4 = {"period": 19.281779485650397, "Rc_mid": 3.7293607753650457}  # steady at t = 300, flatness 0.0152
# (SBDF2 at dt = 0.02 gives P' = 19.2808044, 5.1e-5 below; Rc' = 3.7292573, 2.8e-5 below)


def _wall_scene(**run):
    sc = wf.paper_scene(links=64, h=0.3, wall=True)
    return sc.with_(run=Run(**run), observe=Observe(quantities=("Rc_mid", "period", "alpha", "extent", "snapshots"),
                                                    snapshot_dt=1.0))


def _check_wall(res, ref):
    assert res.status.code == "steady"  # in particular not wall_contact: the wall force raises
    # WallContact at any force evaluation with a bead at x <= -width, i.e. at every step
    x_min = float(res.snapshots[:, :, 0].min())  # every bead, every time unit of the run
    assert -1.0 < x_min < 0.0  # the chain presses into the wall's range but never reaches x = -1
    assert res.extent[0] / res.extent[1] < 0.3  # flat against the wall, below the first transition
    # SBDF2 dt = 0.02 against RK4: the time error of P' at dt = 0.02 is 4.6e-5 (docs/chain.md) and
    # the stopping rule (rtol 1e-4 between windows) adds up to 1e-4 on each side
    assert res.period == pytest.approx(ref["period"], rel=3e-4)
    assert res.Rc_mid == pytest.approx(ref["Rc_mid"], rel=1e-3)  # Rc' of a flat wave varies along the period


def test_wall_run_keeps_every_bead_off_the_singular_plane_and_matches_rk4():
    _check_wall(wf.simulate(_wall_scene()), WALL_RK4)


@pytest.mark.slow
def test_wall_rk4_reference_recomputed():
    ref = wf.simulate(_wall_scene(integrator="rk4", dt=0.004))
    assert ref.period == pytest.approx(WALL_RK4["period"], rel=1e-9)
    _check_wall(wf.simulate(_wall_scene()), {"period": ref.period, "Rc_mid": ref.Rc_mid})
