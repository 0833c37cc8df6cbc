"""The compiled obstacle step (wavefamily/chain/_obstacle_kernel.c, CObstacleStep) against the numpy
obstacle step, the reference: one step from the same state, many steps with contacts active (a post,
the square lattice, a random field, a filament pressed on a post, 3-D cylinders and a sphere with
flow and a wall), a step that fails in C and is redone by numpy with its substeps, and the fallback
when the kernel cannot be built or does not know the obstacle set."""

import numpy as np
import pytest

from wavefamily.chain import accel
from wavefamily.chain.obstacles import (ContactCheckedStepper, ImplicitObstacleSBDF2, ObstacleChainSystem,
                                        obstacle_model, obstacle_term)
from wavefamily.chain.simulate import initial_state
from wavefamily.scene import Obstacle, ObstacleField, Repulsion, WallSpec, paper_scene

try:
    accel.load_obstacle()
    ok, why = True, ""
except OSError as exc:
    ok, why = False, str(exc)
needs_kernel = pytest.mark.skipif(not ok, reason=f"compiled obstacle kernel unavailable: {why}")


def _scenes():
    base = paper_scene(32, 0.0, dimension=2).with_(**{"run.dt": 0.05})
    b3 = paper_scene(16, 0.3, dimension=3).with_(**{"run.dt": 0.02})
    return {
        # a post beside the straight start, within the repulsion's range of the beads near z = 10:
        # the filament is pressed on it from the first step
        "pressed_post": base.with_(obstacles=(Obstacle("disc", (1.6, 10.0), 1.0),)),
        # posts at x = 1.8 (gap 0.8 < range 1 from the straight start) and x = -3.2
        "square": base.with_(obstacle_field=ObstacleField(lattice="square", spacing=5.0, radius=1.0,
                                                          offset=(1.8, 2.5))),
        "random": base.with_(obstacle_field=ObstacleField(lattice="random", density=0.05, radius=1.0, seed=3,
                                                          repulsion=Repulsion(strength=2.0, range=1.2))),
        # 3-D: cylinders along y (a field), one along x and a sphere (three groups), flow, wall
        "3d_mixed": b3.with_(obstacle_field=ObstacleField(lattice="square", spacing=4.0, radius=0.8, axis="y",
                                                               offset=(1.5, 2.0)),
                             obstacles=(Obstacle("sphere", (1.3, 0.4, 6.0), 0.7),
                                        Obstacle("cylinder", (0.0, 1.3, 9.0), 0.5, axis="x")),
                             effects=b3.effects.__class__(**{**b3.effects.__dict__, "wall": WallSpec()})),
    }


def _pair(sc, dt):
    T = obstacle_term(sc)
    m = obstacle_model(sc, term=T)
    return m, T, ImplicitObstacleSBDF2(m, dt, T, kernel="numpy"), ImplicitObstacleSBDF2(m, dt, T, kernel="c")


#: numpy steps before the comparisons: the random field keeps its posts clear of the straight start,
#: and the swept filament first comes within their range at step 137
HISTORY = {"pressed_post": 3, "square": 3, "random": 140, "3d_mixed": 3}


def _history(sc, steps):
    """A state past the start (contact-checked steps, compiled where it can be), shared by both kernels."""
    T = obstacle_term(sc)
    m = obstacle_model(sc, term=T)
    st = ContactCheckedStepper("sbdf2", m, sc.run.dt, T, kernel="c" if ok else "numpy")
    s = st.start(initial_state(sc))
    for _ in range(steps):
        s = st.step(s)
    return s


@needs_kernel
@pytest.mark.parametrize("case", ["pressed_post", "square", "random", "3d_mixed"])
def test_one_compiled_step_agrees_with_numpy(case):
    sc = _scenes()[case]
    m, T, ref, fast = _pair(sc, sc.run.dt)
    assert fast.kernel == "c" and ref.kernel == "numpy"
    s = _history(sc, HISTORY[case])
    rows, _ = T.normal_stiffness(s["r"])
    assert rows.size > 0, "the state must have beads within the repulsion's range (the implicit path)"
    a, b = ref.step(dict(s)), fast.step(dict(s))
    assert ref.n_implicit == fast.n_implicit == 1
    for k in ("r", "lam", "d", "g", "r_old", "lam_old"):
        # one step: the same formulas; the order of a few sums differs (OpenBLAS's fused multiply-adds
        # in the band Cholesky, the tridiagonal pivots): ~10 ulp of the quantity's scale
        scale = max(1.0, float(np.max(np.abs(a[k]))))
        assert np.max(np.abs(a[k] - b[k])) <= 1e-13 * scale, k


@needs_kernel
@pytest.mark.parametrize("case,steps", [("pressed_post", 200), ("square", 200), ("random", 150), ("3d_mixed", 150)])
def test_compiled_steps_track_numpy_with_contacts_active(case, steps):
    # many steps through ContactCheckedStepper.run (the flow map's loop) from the same state, both
    # kernels: the same steps (counters equal), the states equal to 1e-9 relative.  The motion is
    # regular over these few periods, so a one-step difference of ~1e-14 grows by at most a
    # modest factor; a wrong term or sign shows at 1e-3 or more after one step.
    sc = _scenes()[case]
    T = obstacle_term(sc)
    m = obstacle_model(sc, term=T)
    s0 = _history(sc, HISTORY[case])
    out = {}
    for k in ("numpy", "c"):
        st = ContactCheckedStepper("sbdf2", m, sc.run.dt, T, kernel=k)
        assert st.kernel == k
        out[k] = (st.run(dict(s0), steps), st.counters())
    (a, ca), (b, cb) = out["numpy"], out["c"]
    assert ca["implicit_obstacle_steps"] >= steps // 4, "contacts must be active in a good part of the run"
    for key in ("steps", "implicit_obstacle_steps", "reduced_steps"):
        assert ca[key] == cb[key], key
    # a convergence test within rounding of its threshold may take one more iteration in either
    assert abs(ca["newton_iterations"] - cb["newton_iterations"]) <= 0.01 * ca["newton_iterations"]
    scale = float(np.max(np.abs(a["r"])))
    assert np.max(np.abs(a["r"] - b["r"])) <= 1e-9 * scale
    assert np.max(np.abs(a["lam"] - b["lam"])) <= 1e-9 * max(1.0, float(np.max(np.abs(a["lam"]))))


@needs_kernel
def test_a_step_that_fails_in_c_is_redone_by_numpy_with_its_substeps():
    # The weak post on the swept circle (strength 1e-3, range 0.05): steps that would enter the
    # core are refused (in C: the code; then numpy's step, contact check and substeps), and the
    # run ends in ObstacleContact in both kernels at the same step, with the same reduced steps.
    from wavefamily.chain.obstacles import ObstacleContact

    sc = paper_scene(8, 0.0, dimension=2).with_(**{"run.dt": 0.05}).with_(
        obstacles=(Obstacle("disc", (4.0, 4.0), 1.5),),
        obstacle_field=ObstacleField(repulsion=Repulsion(strength=1e-3, range=0.05)))
    T = obstacle_term(sc)
    m = obstacle_model(sc, term=T)
    ends = {}
    for k in ("numpy", "c"):
        st = ContactCheckedStepper("sbdf2", m, 0.05, T, kernel=k)
        s = st.step(st.start(initial_state(sc)))
        n = 0
        with pytest.raises(ObstacleContact, match=r"bead \d+ reached the core of obstacle 0"):
            while n < 4000:
                s = st.run(s, 10)
                n += 10
                assert T.min_gap(s["r"])[0] > 0.0
        ends[k] = (n, st.n_reduced_total, st.n_steps)
    assert ends["numpy"] == ends["c"] and ends["c"][1] >= 1


def test_fallback_to_numpy(monkeypatch):
    # no kernel (no compiler, a failed build): the numpy step runs and says why; an obstacle set
    # the kernel does not know (search="tree"): numpy too; the flow maps are the same either way
    from dataclasses import replace

    sc = _scenes()["pressed_post"]
    T = obstacle_term(sc)
    m = obstacle_model(sc, term=T)
    monkeypatch.setitem(accel._state, "oerror", "compiled obstacle step unavailable (test)")
    monkeypatch.delitem(accel._state, "ofn", raising=False)
    st = ImplicitObstacleSBDF2(m, 0.05, T, kernel="c")
    assert st.kernel == "numpy" and "unavailable (test)" in st.kernel_note
    s = ObstacleChainSystem(sc, 5, kernel="c")
    assert s.kernel == "numpy"
    monkeypatch.undo()
    # a kernel name that is not one is a ValidationError (a ValueError naming the parameter)
    with pytest.raises(ValueError, match="kernel"):
        ImplicitObstacleSBDF2(m, 0.05, T, kernel="fast")
    with pytest.raises(ValueError, match="kernel"):
        ObstacleChainSystem(sc, 5, kernel="fast")
    tree = replace(T, search="tree")
    st = ImplicitObstacleSBDF2(obstacle_model(sc, term=tree), 0.05, tree, kernel="c")
    assert st.kernel == "numpy" and "cell lists" in st.kernel_note


@needs_kernel
def test_obstacle_flow_map_compiled_and_numpy_agree():
    # the packed flow map of ObstacleChainSystem (the Lyapunov exponents' and the tip series'):
    # one flow map of 20 steps from the same packed state, to 1e-11 relative (20 steps of ~1e-14)
    sc = _scenes()["pressed_post"]
    sn, scc = ObstacleChainSystem(sc, 20, kernel="numpy"), ObstacleChainSystem(sc, 20, kernel="c")
    assert sn.kernel == "numpy" and scc.kernel == "c"
    s = _history(sc, HISTORY["pressed_post"])
    x = sn.pack(s)
    a, b = sn.flow(x, 1.0), scc.flow(x, 1.0)
    assert np.max(np.abs(a - b)) <= 1e-11 * np.max(np.abs(a))


def test_recorded_source_hash_is_the_kernels():
    # accel.OBSTACLE_SOURCE_SHA256 keys the cached results (the figures' fingerprints hash Python
    # sources, not the C file): it must be the file's hash, or the kernel is not loaded
    import hashlib

    assert hashlib.sha256(accel._OBST_SRC.read_bytes()).hexdigest() == accel.OBSTACLE_SOURCE_SHA256
