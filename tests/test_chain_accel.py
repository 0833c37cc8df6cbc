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


# ---- the compiled error-controlled step (AdaptiveSBDF2 with kernel="c", accel.CAdaptive) ----------

def _adaptive_run(m, r0, kernel, rtol, steps, t_stop=None):
    from wavefamily.chain.integrators import AdaptiveSBDF2

    a = AdaptiveSBDF2(m, rtol, kernel=kernel)
    s = a.start(r0)
    seq = []
    for _ in range(steps):
        rej = a.n_rejected
        s = a.step(s, t_stop=t_stop)
        seq.append((s["h"], a.n_rejected - rej))  # each accepted step's size and the rejections before it
    return a, s, seq


@needs_kernel
@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_error_controlled_step_takes_the_numpy_sequence_and_agrees_to_rounding(case):
    from wavefamily.chain.simulate import initial_state

    sc = _scene(case)
    m = model_of(sc)
    r0 = initial_state(sc)
    ref, ref_s, ref_seq = _adaptive_run(m, r0, "numpy", 1e-4, 400)
    fast, fast_s, fast_seq = _adaptive_run(m, r0, "c", 1e-4, 400)
    assert ref._cad is None and fast._cad is not None and fast.kernel == "c"
    # the same accepted/rejected sequence: every step size (grid values, compared exactly) and every
    # rejection; the run from the straight start's buckling has rejections to compare
    assert fast_seq == ref_seq
    assert ref.n_rejected > 0 and len({h for h, _ in ref_seq}) > 3  # sizes changed: variable steps ran
    cr, cf = ref.counters(), fast.counters()
    assert (cr["steps"], cr["rejected_steps"], cr["attempts"]) == (cf["steps"], cf["rejected_steps"], cf["attempts"])
    # a convergence test within rounding of its threshold may take one more iteration in either
    assert abs(cr["newton_iterations"] - cf["newton_iterations"]) <= 0.01 * cr["newton_iterations"]
    assert fast_s["t"] == ref_s["t"]
    # 400 steps through the buckling; per step ~1e-15 relative (summation order of the banded and
    # tridiagonal solves, the estimate's dot product) grown by the run's instability: 1e-9 is
    # rounding, a different formula shows at 1e-4 or more
    for k in ("r", "r_old", "r_older", "lam", "u_old"):
        assert np.max(np.abs(ref_s[k] - fast_s[k])) <= 1e-9 * np.max(np.abs(ref_s[k])), k
    assert fast.last_err == pytest.approx(ref.last_err, rel=1e-6)
    assert fast.dt == ref.dt and fast.dt_used == ref.dt_used


@needs_kernel
def test_compiled_error_controlled_simulate_and_its_checkpoint(tmp_path, monkeypatch):
    sc = _scene("3d_flow", t_max=30.0)
    runs = {}
    for k in ("numpy", "c"):
        monkeypatch.setenv(accel.KERNEL_ENV, k)
        runs[k] = simulate(sc, rtol=1e-4, raise_on_failure=False)
    a, b = runs["numpy"], runs["c"]
    assert a.status == b.status and (a.steps, a.rejected_steps) == (b.steps, b.rejected_steps)
    assert a.dt_range == b.dt_range
    # as above: rounding grown over the run (and through the dense output, which is shared code)
    assert np.max(np.abs(a.final_state - b.final_state)) <= 1e-9 * np.max(np.abs(a.final_state))
    assert abs(a.Rc_mid - b.Rc_mid) <= 1e-9 * abs(a.Rc_mid)
    # a checkpointed compiled run resumed is the uninterrupted one (the C loop's step size and
    # counters are the integrator's, saved and restored with it)
    ck = tmp_path / "c.npz"
    first = simulate(sc.with_(**{"run.t_max": 20.0}), rtol=1e-4, checkpoint=ck, raise_on_failure=False)
    resumed = simulate(sc, rtol=1e-4, checkpoint=ck, raise_on_failure=False)
    assert first.steps < resumed.steps == b.steps and resumed.rejected_steps == b.rejected_steps
    np.testing.assert_array_equal(resumed.final_state, b.final_state)


@needs_kernel
def test_compiled_error_controlled_step_reports_the_wall_and_the_step_floor():
    from wavefamily.chain.integrators import AdaptiveSBDF2, StepSizeTooSmall
    from wavefamily.chain.model import WallContact

    m = model_of(_scene("2d_flow_wall"))
    a = AdaptiveSBDF2(m, 1e-4, kernel="c")
    r_old = np.cumsum(np.tile([0.0, 1.0], (16, 1)), axis=0)
    r = r_old.copy()
    r[-1, 0] = -1.5  # past the singular plane x = -1
    d_old = m.links(r_old)
    s = {"r": r, "r_old": r_old, "r_older": None, "lam": np.zeros(16), "lam_old": np.zeros(16),
         "u_old": m.motor_wall_force(r_old, d_old), "d": m.links(r), "d_old": d_old, "t": 1.0, "h": 0.01,
         "h_old": None}
    with pytest.raises(WallContact, match="bead 16"):  # numpy's message, naming the bead
        a.step(s)
    from wavefamily.chain.simulate import initial_state

    b = AdaptiveSBDF2(model_of(_scene("3d")), 1e-9, kernel="c", dt_min=0.05, dt_initial=0.05, dt_max=0.1)
    st = b.start(initial_state(_scene("3d")))
    with pytest.raises(StepSizeTooSmall, match="dt_min"):
        b.advance(st, 50.0)


@needs_kernel
def test_compiled_sampling_loops_are_the_per_step_loops_to_the_bit(monkeypatch):
    # simulate's per-sample loop compiled (SBDF2.run_samples, AdaptiveSBDF2.sample) against the same
    # loop in Python over the same compiled steps: the same arithmetic, so equal to the bit, with
    # the step counters; the planar 64-link start at dt = 0.1 has rescued steps (failed compiled
    # steps redone by numpy's substeps mid-chunk: 2 measured), the last case an error-controlled run
    from wavefamily.chain.integrators import AdaptiveSBDF2
    from wavefamily.scene import paper_scene

    monkeypatch.setenv(accel.KERNEL_ENV, "c")
    rescue = paper_scene(links=64, dimension=2).with_(run=Run(dt=0.1, t_max=10.0, sample_dt=0.1, window=5.0,
                                                              steady=None))
    cases = [(rescue, None), (_scene("2d_flow_wall"), None), (_scene("3d_flow"), 1e-4)]
    for sc, rtol in cases:
        fast = simulate(sc, rtol=rtol, raise_on_failure=False)
        with monkeypatch.context() as mp:
            mp.setattr(SBDF2, "can_run", lambda self, st: False)
            mp.setattr(AdaptiveSBDF2, "can_sample", lambda self, st: False)
            slow = simulate(sc, rtol=rtol, raise_on_failure=False)
        assert fast.status == slow.status
        assert (fast.steps, fast.newton_iterations, fast.rescued_steps, fast.rejected_steps) == \
            (slow.steps, slow.newton_iterations, slow.rescued_steps, slow.rejected_steps)
        np.testing.assert_array_equal(fast.final_state, slow.final_state)
        assert fast.windows == slow.windows
    assert simulate(cases[0][0], raise_on_failure=False).rescued_steps > 0  # the failure path ran
    # the step budget stops the compiled loop where it stops the Python one (to a sample)
    res = simulate(_scene("3d"), max_steps=250, raise_on_failure=False)
    with monkeypatch.context() as mp:
        mp.setattr(SBDF2, "can_run", lambda self, st: False)
        ref = simulate(_scene("3d"), max_steps=250, raise_on_failure=False)
    assert res.status.code == ref.status.code == "budget"
    assert (res.t_end, res.steps) == (ref.t_end, ref.steps)


# ---- the compiled RK4 (RK4 with kernel="c", accel.CRK4): the work-precision figure's reference ----

@needs_kernel
@pytest.mark.parametrize("case", ["3d_flow", "2d_flow_wall"])  # every term, both dimensions
def test_compiled_rk4_is_the_numpy_rk4(case, monkeypatch):
    """simulate() with RK4 at dt 0.002 over t = 0.6 (300 steps, 1200 velocities from the straight
    start, sampled every 0.01): compiled and numpy."""
    sc = Scene(name=f"accel_rk4_{case}", filament=Filament(links=16), effects=Effects(**CASES[case]),
               run=Run(integrator="rk4", dt=0.002, t_max=0.6, sample_dt=0.01, window=0.3, steady=None),
               observe=Observe(quantities=("Rc_mid", "period", "alpha")))
    runs = {}
    for k in ("numpy", "c"):
        monkeypatch.setenv(accel.KERNEL_ENV, k)
        runs[k] = simulate(sc, raise_on_failure=False)
    a, b = runs["numpy"], runs["c"]
    assert a.status == b.status and a.steps == b.steps == 300
    assert a.rhs_evaluations == b.rhs_evaluations == 1200
    # rk4_velocity performs ChainModel.velocity's operations in its order (no FMA: -std=c99
    # contracts nothing), so the trajectories are expected equal to the bit; the bound allows the
    # last-digit differences a different libm or BLAS (dptsv from another LAPACK) could make,
    # grown over 300 steps: 1e-11 relative is rounding, a wrong term, sign or stage weight shows
    # at 1e-6 or more over this run (dt^4 = 1.6e-11 per step is the stage weights' scale)
    scale = np.max(np.abs(a.final_state))
    assert np.max(np.abs(a.final_state - b.final_state)) <= 1e-11 * scale
    assert abs(a.Rc_mid - b.Rc_mid) <= 1e-11 * abs(a.Rc_mid)


@needs_kernel
def test_compiled_rk4_per_sample_loop_and_its_failures():
    from wavefamily.chain.integrators import RK4
    from wavefamily.chain.model import WallContact
    from wavefamily.chain.simulate import initial_state

    sc = _scene("2d_flow_wall")
    m = model_of(sc)
    ref, fast = RK4(m, 0.002, kernel="numpy"), RK4(m, 0.002, kernel="c")
    assert fast.kernel == "c" and fast.can_run({}) and not ref.can_run({})
    r0 = initial_state(sc)
    s = ref.start(r0)
    rows = np.array([3, 15])
    out = np.empty((3, 2, 2))
    new, done, partial = fast.run_samples(fast.start(r0), 3, 7, rows, out)
    for j in range(3):  # samples after 7, 14, 21 numpy steps: the same rows (rounding, as above)
        for _ in range(7):
            s = ref.step(s)
        assert np.max(np.abs(out[j] - s["r"][rows])) <= 1e-13 * np.max(np.abs(s["r"]))
    assert (done, partial, fast.n_steps, fast.n_rhs) == (3, 0, 21, 84)
    # a bead past the wall's singular plane: the C loop stops at that step and hands back the
    # last good state (here the start), where the numpy step raises the package's error
    bad = r0.copy()
    bad[-1, 0] = -1.5
    new, done, partial = fast.run_samples({"r": bad}, 2, 5, rows, out)
    assert (done, partial) == (0, 0) and new["r"] is bad
    with pytest.raises(WallContact, match="bead 16"):
        fast.step(new)
    # unknown terms: the numpy step (no compiled run)
    from dataclasses import replace

    class Extra:
        def add_force(self, r, out):
            pass

    k = RK4(replace(m, terms=m.terms + (Extra(),)), 0.002, kernel="c")
    assert k.kernel == "numpy" and "terms" in k.kernel_note and not k.can_run({})


@needs_kernel
@pytest.mark.parametrize("N", [2, 3])
def test_compiled_rk4_on_the_shortest_chains(N):
    # the bending bands of 2 and 3 beads are short or empty (the stencil's edge cases); 300 steps
    # in flow, compiled against numpy: rounding only (as in test_compiled_rk4_is_the_numpy_rk4)
    from wavefamily.chain.integrators import RK4
    from wavefamily.chain.model import build_model

    m = build_model(links=N, b=1.0, C=20.0, f_k=2.0, nu=1.0, dimension=2, v_s=0.2, wall=None)
    r0 = np.cumsum(np.tile([0.1, 1.0], (N, 1)) / np.hypot(0.1, 1.0), axis=0)
    ref, fast = RK4(m, 0.001, kernel="numpy"), RK4(m, 0.001, kernel="c")
    s = ref.start(r0)
    for _ in range(300):
        s = ref.step(s)
    out = np.empty((3, N, 2))
    new, done, _ = fast.run_samples(fast.start(r0), 3, 100, np.arange(N), out)
    assert done == 3 and np.max(np.abs(new["r"] - s["r"])) <= 1e-12 * np.max(np.abs(s["r"]))


def test_the_kernel_source_hash_is_recorded_in_python():
    # the figures' cache keys hash Python sources only: accel.SOURCE_SHA256 must be the C file's
    # hash, so that a change of the kernel changes accel.py and with it every key it feeds
    import hashlib

    assert hashlib.sha256(accel._SRC.read_bytes()).hexdigest() == accel.SOURCE_SHA256
