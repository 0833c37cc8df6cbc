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
    """The start of the rotating branch next to the separatrix (E/g 1.001 .. 1.02, tol 1e-8):
    before settle_rounds every corrector there refined its residual-adapted mesh 3x (solve_bvp
    inserting 2 nodes per interval after an unconverged first Newton round: 3247 nodes at the
    start point, 8236-8477 at the next ones).  Asserted: no point needs more than 1.5x the
    start's nodes (the states there need fewer nodes the farther from the separatrix; measured
    with the settling: at most 2874 against 3247), and alpha = <w_z> against the closed form
    (pendulum.alpha: AGM sums, a path that shares nothing with solve_bvp) to 1e-8 relative
    (the tolerance; measured 1.6e-9 on the whole branch at tol 1e-8 with and without the
    settling)."""
    br = trace_alpha_branch("rotating", 1.001, 1.02, tol=1e-8, method="bvp")
    assert br.status.ok
    assert br.nodes.max() <= 1.5 * br.nodes[0], list(br.nodes)
    err = np.abs(np.asarray(br.alpha) / alpha(np.asarray(br.energy_ratio)) - 1)
    assert err.max() < 1e-8


@pytest.mark.slow
def test_rotating_branch_at_tol_1e9_settled_and_unsettled_agree():
    """The full rotating branch (E/g 1.001 .. 100) at tol 1e-9 with settle_rounds = 3 (default)
    and 0 (solve_bvp refining after its first round, the behaviour before): both alpha within
    1e-9 relative of the closed form (tol; measured 2.4e-10 before the change), and the settled
    one uses fewer solve_bvp nodes at its largest point."""
    opts = planar_branch_options(1e-9, "bvp")
    new = trace_alpha_branch("rotating", 1.001, 100.0, options=opts, method="bvp")
    old = trace_alpha_branch("rotating", 1.001, 100.0, options=dataclasses.replace(opts, settle_rounds=0), method="bvp")
    for br in (new, old):
        err = np.abs(np.asarray(br.alpha) / alpha(np.asarray(br.energy_ratio)) - 1)
        assert err.max() < 1e-9
    assert new.nodes.max() < old.nodes.max()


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
