"""The Lyapunov stage's flow map in one C call (wavefamily.dynamics.lyapunov.chain_flow, issue 14).

chain_flow runs ChainSystem's M steps through the compiled sampling loop (SBDF2.run_samples) instead
of calling the compiled step once per step from Python.  References, none sharing the path under
test: ChainSystem.flow with the compiled step called per step (the same C step, so equality to the
bit), and ChainSystem.flow with the numpy step (the package's reference step, a different code path:
agreement to rounding); the exponents of lyapunov(kernel="c") against lyapunov(kernel="numpy").
"""

import numpy as np
import pytest

from wavefamily.chain import accel
from wavefamily.dynamics import nearly_flat as nf
from wavefamily.dynamics.lyapunov import chain_flow, chain_system, lyapunov, start_vector
from wavefamily.orbits.core import FlowFailed

pytestmark = pytest.mark.skipif(not accel.available()[0], reason="the compiled chain step cannot be built here")

LINKS, H, M = 64, 0.42, 54  # the study's scene (64 links, wall, h = 0.42); M = tau / dt of lyapunov


@pytest.fixture(scope="module")
def setup():
    sc = nf._scene(LINKS, H)
    fs = nf.flat_start(LINKS)  # the committed flat orbit (wall_study_N64.json): a state on a wall wave
    assert fs is not None
    sys_c, sys_n = chain_system(sc, M, kernel="c"), chain_system(sc, M, kernel="numpy")
    assert (sys_c.kernel, sys_n.kernel) == ("c", "numpy")
    return sc, fs, sys_c, sys_n, start_vector(sys_c, sc, fs), M * sc.run.dt


def test_chain_flow_equals_per_step_flow_to_the_bit(setup):
    # the same C step (sbdf2_step) on the same state in the same order: identical floats
    sc, fs, sys_c, sys_n, x, tau = setup
    y = x
    for _ in range(3):  # three intervals: the state handed back by the loop is a valid input again
        a, y = sys_c.flow(y, tau), chain_flow(sys_c, y, tau)
        np.testing.assert_array_equal(y, a)


def test_chain_flow_agrees_with_numpy_step(setup):
    # numpy's banded solve / projection against the C arithmetic: measured 8e-14 relative after one
    # interval of 54 steps; 1e-10 allows rounding growth over the steps with a 1000x margin
    sc, fs, sys_c, sys_n, x, tau = setup
    y, ref = chain_flow(sys_c, x, tau), sys_n.flow(x, tau)
    assert np.max(np.abs(y - ref)) <= 1e-10 * np.max(np.abs(ref))
    assert chain_flow(sys_n, x, tau) is not None  # numpy system: chain_flow is system.flow
    np.testing.assert_array_equal(chain_flow(sys_n, x, tau), ref)


def test_chain_flow_finishes_a_failed_step_per_step(setup, monkeypatch):
    # a step that fails in C (here: the loop reports a failure after 17 of the 54 steps) is redone with
    # the steps after it by the per-step path: the result is still system.flow's, to the bit
    sc, fs, sys_c, sys_n, x, tau = setup
    integ = sys_c._stepper(tau / M)
    real = type(integ).run_samples

    def failing(self, state, n, per_sample, rows, out):
        new, done, partial = real(self, state, 1, 17, rows, np.empty((1, 0, sys_c.d)))
        return new, 0, 17

    monkeypatch.setattr(type(integ), "run_samples", failing)
    np.testing.assert_array_equal(chain_flow(sys_c, x, tau), sys_c.flow(x, tau))
    with pytest.raises(FlowFailed):
        chain_flow(sys_c, x, -1.0)


def test_lyapunov_compiled_loop_agrees_with_numpy(setup):
    # k = 3 exponents over 6 intervals (tau = 1.08) from the flat orbit, the numpy step against the compiled
    # loop.  The states differ by rounding (~1e-13); the tangent map is a forward difference with
    # h = 1e-7 |x|, so the difference of the tangent vectors is ~1e-13 / 1e-7 = 1e-6 relative at most
    # (measured: 5e-9 in the exponents over 10 intervals); 1e-6 omega0 is far below the full-level
    # study's error bars (3e-5 - 2e-3 omega0 for lambda_2, lambda_3)
    sc, fs, *_ = setup
    kw = dict(t_transient=1.08, t_max=6.48, start=fs, n_blocks=2)
    a, b = lyapunov(sc, 3, kernel="numpy", **kw), lyapunov(sc, 3, kernel="c", **kw)
    assert (a.info["kernel"], b.info["kernel"]) == ("numpy", "c")
    assert a.flow_maps == b.flow_maps == (1 + 6) * 4  # the transient interval carries the tangents (aligning) + 6
    np.testing.assert_allclose(b.exponents, a.exponents, rtol=0, atol=1e-6)
    assert np.max(np.abs(b.vector - a.vector)) <= 1e-9 * np.max(np.abs(a.vector))
