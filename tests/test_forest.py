"""Many filaments (wavefamily.chain.forest) and the dense-mobility step (wavefamily.hydro.filament).

References: the package's IMEXEuler (a different implementation of the same first-order scheme,
banded and per filament) for the local-drag paths; a fine-step run of the same scheme for the
convergence order; eigenvalues of the implicit operator for the stability claim."""
import numpy as np
import pytest

import wavefamily as wf
from wavefamily._validate import ValidationError
from wavefamily.chain.forest import ForestLocalEuler, lattice_anchors, simulate_forest, straight_state
from wavefamily.chain.integrators import IMEXEuler
from wavefamily.chain.simulate import initial_state, model_of
from wavefamily.chain.steric import Steric
from wavefamily.errors import SolverError
from wavefamily.hydro.filament import HydroEuler, simulate_hydro
from wavefamily.hydro.rpy import mobility


def _run(integ, r0, n):
    s = integ.start(r0)
    for _ in range(n):
        s = integ.step(s)
    return s


@pytest.mark.parametrize("dim,wall,h", [(2, False, 0.0), (3, True, 0.3)])
def test_local_paths_reproduce_imex_euler(dim, wall, h):
    # one filament: the forest's banded path takes IMEXEuler's very steps (identical to rounding), and
    # the dense path with M = W^-1 is the same scheme by other linear algebra (rounding ~1e-13 after
    # 100 steps of a chain of extent ~10)
    sc = wf.paper_scene(links=12, dimension=dim, wall=wall, h=h)
    m = model_of(sc)
    r0 = initial_state(sc)
    ref = _run(IMEXEuler(m, 0.01), r0, 100)["r"]
    assert np.abs(_run(ForestLocalEuler([m], 0.01), r0, 100)["r"] - ref).max() <= 1e-14 * np.abs(ref).max()
    assert np.abs(_run(HydroEuler(m, 0.01, drag="local"), r0, 100)["r"] - ref).max() <= 1e-11 * np.abs(ref).max()


def test_rpy_chain_mobility_is_the_hydro_mobility():
    # the chain's planar RPY mobility is the (x, z) part of wavefamily.hydro.mobility of the beads at y = 0,
    # with eta = nu b / (6 pi a) (an isolated bead has the local drag nu b)
    sc = wf.paper_scene(links=10, dimension=2, wall=True)
    m = model_of(sc)
    H = HydroEuler(m, 0.01, drag="rpy")
    r = initial_state(sc) + [[0.3, 0.0]]
    x3 = np.column_stack([r[:, 0], np.zeros(10), r[:, 1]])
    M3 = mobility(x3, 0.5, 1.0 / (3 * np.pi), wall=-1.0)
    keep = np.ravel([[3 * j, 3 * j + 2] for j in range(10)])
    assert np.abs(H.mobility(r) - M3[np.ix_(keep, keep)]).max() <= 1e-15 * np.abs(M3).max()


def test_rpy_step_unconditionally_stable_in_bending():
    # the implicit operator (I + dt M K)^-1 has spectral radius <= 1 for every configuration and dt (M SPD,
    # K PSD): checked on random chains at dt 1000x the explicit RK4 limit (0.0087)
    sc = wf.paper_scene(links=16, dimension=3, wall=True)
    m = model_of(sc)
    H = HydroEuler(m, 10.0, drag="rpy")
    rng = np.random.default_rng(0)
    for _ in range(3):
        t = rng.standard_normal((16, 3))
        t[:, 0] = np.abs(t[:, 0])
        r = np.cumsum(t / np.linalg.norm(t, axis=1, keepdims=True), axis=0)
        A = np.eye(48) + H.dt * H.mobility(r) @ H._K
        assert np.abs(np.linalg.eigvals(np.linalg.inv(A))).max() <= 1 + 1e-9


def test_rpy_run_stable_at_large_step_and_first_order():
    # a run at dt = 0.05 (6x the RK4 limit) from the straight start stays on the constraints; and the
    # error at t = 1 against a dt/8 run of the same scheme halves with dt (order 1: ratio 2 +- 0.3)
    sc = wf.paper_scene(links=8, dimension=2)
    m = model_of(sc)
    r0 = initial_state(sc)
    s = _run(HydroEuler(m, 0.05, drag="rpy"), r0, 40)
    assert np.all(np.isfinite(s["r"])) and m.link_error(s["r"]) <= 1e-10
    ref = _run(HydroEuler(m, 0.05 / 8, drag="rpy"), r0, 160)["r"]
    errs = [np.abs(_run(HydroEuler(m, dt, drag="rpy"), r0, int(round(1 / dt)))["r"] - ref).max() for dt in (0.05, 0.025)]
    # with the reference's own error e/8 the ratio is (7/8)/(3/8) = 2.33 for an exact order 1
    assert 1.9 <= errs[0] / errs[1] <= 2.7


def test_simulate_hydro_budget_and_bad_drag():
    sc = wf.paper_scene(links=8, dimension=2)
    with pytest.raises(SolverError) as exc:
        simulate_hydro(sc, drag="rpy", dt=0.05, t_max=1e6, window=4e5, max_seconds=0.2)  # window: never steady before the budget
    assert exc.value.result.status == "budget"
    with pytest.raises(ValidationError, match="drag"):
        simulate_hydro(sc, drag="stokes")


@pytest.mark.slow
def test_two_filament_forest_steric_keeps_beads_apart():
    # two planar filaments 3 b apart leaning together: without steric beads pass through each other
    # (min distance 0.005 b measured); with the soft repulsion (sigma = b, k = 50) they keep >= 0.3 b
    # (measured 0.38 b: the repulsion is soft, the compressive tensions of the buckling are ~10-30)
    m = model_of(wf.paper_scene(links=16, dimension=2))
    anc = lattice_anchors(2, 1, 3.0, dimension=2)
    dirs = [[0.3, 1.0], [-0.3, 1.0]]  # leaning towards each other
    def min_gap(res):
        X = res.snapshots
        return min(np.linalg.norm(x[:16, None] - x[None, 16:], axis=-1).min() for x in X)
    free = simulate_forest([m, m], anc, dirs, t_max=12.0, snapshot_every=1)
    st = Steric(np.repeat([0, 1], 16), np.tile(np.arange(16), 2), 1.0, 50.0)
    rep = simulate_forest([m, m], anc, dirs, steric=st, t_max=12.0, snapshot_every=1, dt=0.01)
    assert min_gap(free) < 0.05 and min_gap(rep) >= 0.3


# ---- forest scenes -------------------------------------------------------------------------------

def _scene_dict():
    sc = wf.paper_scene(links=12, dimension=3, h=0.2).with_(**{
        "run.window": 2.0, "run.t_max": 2.0, "run.steady": None, "run.dt": 0.01, "observe.quantities": ("alpha",)})
    return sc, sc.to_dict()


def test_one_filament_forest_scene_is_simulate():
    # a forest scene with no [[filaments]] (or one at the origin) is simulate()'s run with the scene's own
    # integrator (sbdf2): the same final state to rounding (measured: identical)
    from wavefamily.chain.forest import ForestScene, simulate_forest_scene
    from wavefamily.chain.simulate import simulate

    sc, d = _scene_dict()
    ref = simulate(sc)
    assert ref.rescued_steps == 0  # (a rescued step would be redone as substeps by simulate only)
    for extra in ({}, {"filaments": [{"anchor": [0.0, 0.0, 0.0], "direction": [0, 0, 2.0]}]}):
        res = simulate_forest_scene(ForestScene.from_dict({**d, **extra}))
        assert np.abs(res.final["r"] - ref.final_state).max() <= 1e-13 * np.abs(ref.final_state).max()


@pytest.mark.parametrize("bad,key", [
    ({"filaments": [{"anchor": [0.0, 0.0]}]}, "filaments[0].anchor"),
    ({"filaments": [{"anchor": [0, 0, 0], "tether": "clamp"}]}, "filaments[0].tether"),
    ({"forest": {"drag": "stokes"}}, "forest.drag"),
    ({"forest": {"lattice": {"nx": 0, "spacing": 2.0}}}, "forest.lattice.nx"),
    ({"forest": {"lattice": {"nx": 2, "spacing": 2.0}}, "filaments": [{"anchor": [0, 0, 0]}]}, "forest"),
    ({"forest": {"random": {"count": 5, "extent": 1.0, "min_distance": 1.0}}}, None),
])
def test_forest_scene_refuses_bad_values(bad, key):
    from wavefamily.chain.forest import ForestScene
    from wavefamily.scene import SceneError

    _, d = _scene_dict()
    if key is None:  # an impossible random field is refused when the tethers are placed
        with pytest.raises(ValidationError, match="forest.random"):
            ForestScene.from_dict({**d, **bad}).layout()
        return
    with pytest.raises(SceneError) as exc:
        ForestScene.from_dict({**d, **bad})
    assert exc.value.name == key


def test_forest_scene_lattice_with_steric_runs():
    # a 2 x 2 lattice with steric: every filament moves (its phase changes) and the run ends "done"
    from wavefamily.chain.forest import ForestScene, simulate_forest_scene

    _, d = _scene_dict()
    fs = ForestScene.from_dict({**d, "forest": {"lattice": {"nx": 2, "ny": 2, "spacing": 6.0}, "steric": {"sigma": 1.0}}})
    res = simulate_forest_scene(fs, t_max=0.5)
    assert res.ok and res.phases.shape[1] == 4 and len(fs.layout()[1]) == 4


def test_rft_mobility_anisotropy():
    # resistive-force theory with zeta_par = zeta_perp / 2: on a straight chain along z an interior bead moves
    # twice as fast along the chain as across it per unit force (1 / w_j = 1 / (nu b) across, 2 / w_j along)
    sc = wf.paper_scene(links=6, dimension=3)
    m = model_of(sc)
    r = np.column_stack([np.zeros(6), np.zeros(6), np.arange(1, 7.0)])
    M = HydroEuler(m, 0.01, drag="rft").mobility(r)
    blk = M[6:9, 6:9]  # bead 3 (interior)
    assert np.allclose(blk, np.diag([1.0, 1.0, 2.0]) / (m.nu * m.b), rtol=1e-15, atol=1e-15)
    assert np.allclose(M[-3:, -3:], np.diag([1.0, 1.0, 2.0]) / (0.5 * m.nu * m.b))  # the half-drag free end


# ---- the stacked (vectorised over filaments) local-drag step -------------------------------------

def _per_filament_reference(models, dt, anchors, steric, r0, n):
    """Today's (before the stacking) per-filament path written out here: each filament's IMEXEuler step
    (its banded solve and Newton projection, wavefamily.chain.model) plus the explicit steric force."""
    from wavefamily.chain.integrators import _LinearSolve

    sizes = [m.N for m in models]
    starts = np.concatenate(([0], np.cumsum(sizes)[:-1]))
    rows = np.repeat(anchors, sizes, axis=0)
    solves = [_LinearSolve(m, 1.0, dt) for m in models]
    r = r0.copy()
    lam = np.concatenate([m.multipliers(r[s:s + m.N]) for m, s in zip(models, starts)])
    pairs = 0
    for _ in range(n):
        ext = steric(r + rows)
        pairs += steric.n_pairs
        out_r, out_l = [], []
        for f, m in enumerate(models):
            s = slice(starts[f], starts[f] + m.N)
            x, l = r[s], lam[s]
            e = m.links(x)
            g = m.nonstiff_velocity(x) + m._apply_tension(l, e) / m.w[:, None] + ext[s] / m.w[:, None]
            x_new, mu, _ = m.project(solves[f](x + dt * g), e, dt)
            out_r.append(x_new)
            out_l.append(l + mu)
        r, lam = np.concatenate(out_r), np.concatenate(out_l)
    return r, lam, pairs


@pytest.mark.parametrize("dim,wall,h,mixed", [(3, False, 0.2, False), (2, False, 0.0, False), (3, True, 0.3, True)])
def test_stacked_forest_step_is_the_per_filament_step(dim, wall, h, mixed):
    # 9 filaments close enough to touch (steric active), stepped as one (G, N, d) array: the same numbers
    # as the per-filament loop to rounding (1e-12 relative after 30 steps; the arithmetic is the same
    # element for element -- measured: identical, 0.0 -- only a BLAS's einsum or a LAPACK's multi-column
    # dpbtrs could round differently in the last bit elsewhere); `mixed`: two models
    # (N = 10 and N = 12) interleaved, so the groups gather rows
    F = 9
    sc = wf.paper_scene(links=10, dimension=dim, wall=wall, h=h)
    m1 = model_of(sc)
    models = [m1] * F
    if mixed:
        m2 = model_of(sc.with_(**{"filament.links": 12}))
        models = [m1 if f % 2 else m2 for f in range(F)]
    if dim == 3 and not wall:
        anchors = lattice_anchors(3, 3, 1.5)
        dirs = np.array([[0.6 * (-1) ** f, 0.0, 1.0] for f in range(F)])  # neighbours lean together
    elif dim == 3:
        anchors = np.column_stack([np.zeros(F), 1.5 * np.arange(F), np.zeros(F)])  # a row on x = 0
        dirs = np.array([[0.4, 0.25 * (-1) ** f, 1.0] for f in range(F)])
    else:
        anchors = lattice_anchors(F, 1, 1.5, dimension=2)
        dirs = np.array([[0.6 * (-1) ** f, 1.0] for f in range(F)])
    n = sum(m.N for m in models)
    st = Steric(np.repeat(np.arange(F), [m.N for m in models]), np.concatenate([np.arange(m.N) for m in models]),
                1.0, 20.0)  # dt k / (nu b / 2) = 0.4 at the free ends: the explicit steric step is stable
    r0 = straight_state(models, dirs, amplitude=0.05, seed=3)
    ref_r, ref_l, pairs = _per_filament_reference(models, 0.01, anchors, st, r0, 30)
    assert pairs > 0  # the filaments do touch
    integ = ForestLocalEuler(models, 0.01, anchors=anchors, extra_force=st)
    assert len(integ._single) == 0 and len(integ._groups) == (2 if mixed else 1)
    s = _run(integ, r0, 30)
    assert s["r"].shape == (n, dim)
    assert np.abs(s["r"] - ref_r).max() <= 1e-12 * np.abs(ref_r).max()
    assert np.abs(s["lam"] - ref_l).max() <= 1e-9 * np.abs(ref_l).max()  # multipliers: ~1e3 cond. of dgtsv
    if not mixed:
        return
    slow = _run(ForestLocalEuler(models, 0.01, anchors=anchors, extra_force=st, stacked=False), r0, 30)
    assert np.abs(slow["r"] - ref_r).max() <= 1e-14 * np.abs(ref_r).max()  # the reference path is unchanged


@pytest.mark.parametrize("drag", ["local", "rpy"])
def test_continued_run_is_the_uncut_run(drag):
    # simulate_forest(initial=<a previous result's final state>) continues that run exactly (beads and tension
    # multipliers): two segments of 0.2 reproduce one run of 0.4 -- the same steps on the same state, so equal
    # to rounding (1e-12 of the extent; measured: 0.0).  Restarting from the beads alone re-seeds the multipliers:
    # measured, the final multipliers then differ by 6e-5 (local) and 4e-4 (rpy) of ~10, so the check can fail.
    # scripts/forest_collective_rpy.py chains stored segments this way
    m = model_of(wf.paper_scene(links=6, dimension=3, wall=True, h=0.3))
    anc = lattice_anchors(2, 1, 3.0)
    st = Steric(np.repeat(np.arange(2), m.N), np.tile(np.arange(m.N), 2), 1.0, 20.0)
    kw = dict(drag=drag, steric=st, dt=0.02, sample_dt=0.1, snapshot_every=10 ** 9, seed=3)
    whole = simulate_forest([m] * 2, anc, [[0, 0, 1.0]] * 2, t_max=0.4, **kw)
    a = simulate_forest([m] * 2, anc, [[0, 0, 1.0]] * 2, t_max=0.2, **kw)
    b = simulate_forest([m] * 2, anc, [[0, 0, 1.0]] * 2, t_max=0.2,
                        initial={"r": a.final["r"].tolist(), "lam": a.final["lam"].tolist()}, **kw)
    ext = np.abs(whole.final["r"]).max()
    assert np.abs(b.final["r"] - whole.final["r"]).max() <= 1e-12 * ext
    assert np.allclose(b.phases[-1] - b.phases[0], whole.phases[-1] - whole.phases[len(a.times) - 1], atol=1e-12)
    c = simulate_forest([m] * 2, anc, [[0, 0, 1.0]] * 2, t_max=0.2, initial=a.final["r"], **kw)
    assert np.abs(c.final["lam"] - whole.final["lam"]).max() > 1e-6  # the multipliers matter
    with pytest.raises(ValidationError):
        simulate_forest([m] * 2, anc, [[0, 0, 1.0]] * 2, t_max=0.2, initial={"lam": a.final["lam"]}, **kw)
