"""The optional compiled SBDF2 step (wavefamily.chain.accel) against the numpy step, the reference."""

import numpy as np
import pytest

from wavefamily.chain import accel
from wavefamily.chain.integrators import SBDF2
from wavefamily.chain.simulate import model_of, simulate
from wavefamily.scene import Effects, Filament, Observe, Run, Scene, Steady, WallSpec

ok, why = accel.available()
needs_kernel = pytest.mark.skipif(not ok, reason=f"compiled chain kernel unavailable: {why}")

CASES = {  # every term the kernel knows: motor (always), flow, wall; 2-D and 3-D
    "3d": dict(dimension=3),
    "3d_flow": dict(dimension=3, h=0.4),
    "2d_flow_wall": dict(dimension=2, h=0.3, wall=WallSpec()),
}


def _scene(case, t_max=12.0):
    return Scene(name=f"accel_{case}", filament=Filament(links=16), effects=Effects(**CASES[case]),
                 run=Run(dt=0.02, t_max=t_max, window=t_max / 2, steady=None),
                 observe=Observe(quantities=("Rc_mid", "period", "alpha")))


@needs_kernel
@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_step_agrees_with_numpy_to_rounding(case, monkeypatch):
    sc = _scene(case)
    runs = {}
    for k in ("numpy", "c"):
        monkeypatch.setenv(accel.KERNEL_ENV, k)
        runs[k] = simulate(sc, raise_on_failure=False)
    a, b = runs["numpy"], runs["c"]
    assert a.status == b.status and a.steps == b.steps == 600
    # 600 steps from the straight start through its buckling: a one-step difference of
    # ~1e-14 relative (summation order of the banded and tridiagonal solves) grows by at most
    # the run's instability; 1e-9 relative is rounding, not a different scheme (a wrong term
    # or sign shows at 1e-3 or more)
    scale = np.max(np.abs(a.final_state))
    assert np.max(np.abs(a.final_state - b.final_state)) <= 1e-9 * scale
    assert abs(a.Rc_mid - b.Rc_mid) <= 1e-9 * abs(a.Rc_mid)
    # a convergence test within rounding of its threshold may take one more iteration in either
    assert abs(a.newton_iterations - b.newton_iterations) <= 0.01 * a.newton_iterations


@needs_kernel
def test_one_step_from_the_same_state_agrees_to_1e_13():
    sc = _scene("3d_flow")
    m = model_of(sc)
    r0 = simulate(sc, raise_on_failure=False).final_state
    ref, fast = SBDF2(m, 0.05, kernel="numpy"), SBDF2(m, 0.05, kernel="c")
    assert fast.kernel == "c" and ref.kernel == "numpy"
    s = ref.start(r0)
    for _ in range(5):
        s = ref.step(s)
    na, nb = ref.step(s), fast.step(dict(s))
    for k in ("r", "lam", "u_old", "d"):
        # one step: the same operations up to the order of a few sums (~10 ulp)
        assert np.max(np.abs(na[k] - nb[k])) <= 1e-13 * np.max(np.abs(na[k])), k
    assert nb["r_old"] is s["r"] and nb["lam_old"] is s["lam"]  # the history, as the numpy step keeps it


def test_kernel_choice_is_validated_and_falls_back_for_unknown_terms(monkeypatch):
    from wavefamily._validate import ValidationError

    m = model_of(_scene("3d"))
    with pytest.raises(ValidationError, match="kernel"):
        SBDF2(m, 0.02, kernel="fortran")
    monkeypatch.setenv(accel.KERNEL_ENV, "gpu")
    with pytest.raises(ValidationError, match=accel.KERNEL_ENV):
        SBDF2(m, 0.02)
    monkeypatch.delenv(accel.KERNEL_ENV)
    assert SBDF2(m, 0.02).kernel == "numpy"  # the default is the reference path

    class Extra:  # a term of another module: the compiled step does not know it
        def add_force(self, r, out):
            pass

    from dataclasses import replace

    m2 = replace(m, terms=m.terms + (Extra(),))
    s = SBDF2(m2, 0.02, kernel="c")
    assert s.kernel == "numpy" and "terms" in s.kernel_note


@needs_kernel
def test_a_failed_compiled_step_is_redone_by_numpy_which_raises_its_own_error():
    from wavefamily.chain.model import WallContact

    m = model_of(_scene("2d_flow_wall"))
    fast = SBDF2(m, 0.02, kernel="c")
    r_old = np.cumsum(np.tile([0.0, 1.0], (16, 1)), axis=0)  # straight along z, on the free side
    r = r_old.copy()
    r[-1, 0] = -1.5  # the free end past the singular plane x = -1 of Eq. wallforce
    s = SBDF2.from_history(m, r, r_old, np.zeros(16), np.zeros(16))
    with pytest.raises(WallContact, match="bead 16"):  # numpy's message, naming the bead
        fast.step(s)
