"""The solve_bvp corrector settles its Newton before it refines (ContinuationOptions.settle_rounds,
wavefamily.continuation.driver._solve), and the 3-D stability transports the normal frame once
for both of its degrees (wavefamily.filament.stability._frame_transport)."""

import dataclasses

import numpy as np
import pytest

from wavefamily._validate import ValidationError
from wavefamily.continuation import ContinuationOptions, trace_alpha_branch
from wavefamily.continuation.waves import planar_branch_options
from wavefamily.pendulum import alpha


@pytest.mark.parametrize("bad", [-1, 1.5, True, 101])
def test_settle_rounds_is_validated(bad):
    with pytest.raises((ValidationError, ValueError)) as exc:
        ContinuationOptions(settle_rounds=bad)
    assert "settle_rounds" in str(exc.value)


def test_rotating_start_keeps_its_mesh():
    """The second point of the rotating branch next to the separatrix (tol 1e-8): the state at
    E/g = 1.001 (from the closed-form guess, 3247 nodes), then the fixed-E/g solve at
    E/g = 1.00145 from its residual-adapted mesh (2746 nodes), as trace_alpha_branch's first step
    makes it.  Without the settling (settle_rounds = 0) solve_bvp refines after its first,
    unconverged Newton round and inserts 2 nodes in nearly every interval (measured: 8236 nodes,
    3.0x); with it, the Newton converges on the given mesh first and a few intervals are refined
    (measured: 2828 nodes, 1.03x).  Asserted: the settled mesh within 1.3x of the given one and
    the unsettled one above 2x (the mechanism the option removes); both states' g = the closed
    form's to 1e-7 relative (pendulum.alpha's AGM path shares nothing with solve_bvp;
    g ~ log^2(E/g - 1) is steep here, so g is the sensitive parameter; measured 5.3e-9 settled,
    1.5e-11 unsettled on its 3x mesh; the start point 4.0e-9)."""
    from wavefamily.bvp.guesses import planar_closed_form_guess
    from wavefamily.bvp.problem import PLANE_STATES
    from wavefamily.bvp.solve import plane_continuation_problem
    from wavefamily.continuation.driver import solve_fixed
    from wavefamily.continuation.waves import _E_WEIGHT

    prob = plane_continuation_problem("rotating", "energy_ratio", _E_WEIGHT["rotating"])
    opts = planar_branch_options(1e-8, "bvp")
    g = planar_closed_form_guess("rotating", 1.001, nodes=400)
    first = solve_fixed(prob, g.x, g.y[list(PLANE_STATES)], np.array([g.g, 0.0, 1.001]), opts)
    assert first is not None
    x = first.guess_x
    p = first.p.copy()
    p[2] = 1.00145
    got = {}
    for rounds in (3, 0):
        pt = solve_fixed(prob, x, first.sol(x), p, dataclasses.replace(opts, settle_rounds=rounds))
        assert pt is not None
        ref = planar_closed_form_guess("rotating", 1.00145, nodes=50).g
        assert abs(pt.p[0] / ref - 1) < 1e-7
        got[rounds] = pt.x.size / x.size
    assert got[3] <= 1.3, got
    assert got[0] > 2.0, got


@pytest.mark.slow
def test_rotating_branch_at_tol_1e9():
    """The work_precision row: the full rotating branch (E/g 1.001 .. 100) at tol 1e-9 with the
    solve_bvp corrector.  Asserted: alpha within 1e-9 relative of the closed form along the whole
    branch (pendulum.alpha, AGM sums; tol; measured 2.2e-10 settled, 2.4e-10 in the committed
    record before the change), and no point above 8000 nodes (measured: 6835 at the start point,
    the largest; before the settling the second point had 17743 and every early corrector tried
    17485: the defect this guards against).  ~25 CPU s (391 before)."""
    br = trace_alpha_branch("rotating", 1.001, 100.0, tol=1e-9, method="bvp")
    err = np.abs(np.asarray(br.alpha) / alpha(np.asarray(br.energy_ratio)) - 1)
    assert err.max() < 1e-9
    assert br.nodes.max() <= 8000, list(br.nodes)


def test_one_frame_transport_for_both_degrees():
    """rotating_stability solves the frame transport once and samples it at n and n_check: the
    frame, tension and spectrum at a degree are the same numbers as from a transport solved for
    that degree alone (the integration does not depend on n), to 0 (bit-equal; rounding-free
    sampling of one dense output)."""
    from wavefamily.filament import rotating_filament
    from wavefamily.filament.stability import _base_3d, _frame_transport, operator_3d, _leading_reduced

    r = rotating_filament(10.0)
    tr = _frame_transport(r)
    for n in (40, 48):
        a = _base_3d(r, n)
        b = _base_3d(r, n, tr)
        for u, v in zip(a, b):
            assert np.array_equal(u, v)
    A, B = operator_3d(r.L, *_base_3d(r, 40, tr), r.omega, 40)
    A2, B2 = operator_3d(r.L, *_base_3d(r, 40), r.omega, 40)
    assert np.array_equal(_leading_reduced(A, B, 6), _leading_reduced(A2, B2, 6))
