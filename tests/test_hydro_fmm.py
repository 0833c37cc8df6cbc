"""The multipole path (wavefamily.hydro.fmm, optional fmm3dpy) and the matrix-free step (HydroKrylov).

References: the dense matrix-free RPY sum (wavefamily.hydro.rpy.mobility_times, direct O(n^2)
pairs, no multipole expansion) for the FMM product; a brute-force double loop for the near pairs;
the dense-LU step HydroEuler (same scheme, direct linear algebra) for HydroKrylov."""
import numpy as np
import pytest

import wavefamily as wf
from wavefamily._validate import ValidationError
from wavefamily.chain.simulate import initial_state, model_of
from wavefamily.hydro import mobility_times
from wavefamily.hydro.filament import HydroEuler
from wavefamily.hydro.fmm import near_pairs
from wavefamily.hydro.implicit import HydroKrylov

ETA, A = 0.7, 0.5


def _cloud(n, seed=0):
    # the density of tests/test_hydro.py's configurations (24 beads in a 3^3 box): many overlapping pairs
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 3.0 * (n / 24) ** (1 / 3), (n, 3))
    x[5] = x[3]  # one coincident pair
    return x, rng.standard_normal((n, 3))


def test_near_pairs_are_brute_force_pairs():
    x, _ = _cloud(300)
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)
    i, j = np.nonzero(np.triu(d < 2 * A, 1))
    got = {tuple(p) for p in near_pairs(x, A)}
    assert got == set(zip(i.tolist(), j.tolist())) and len(got) > 100


def test_fmm_small_cloud_is_exact():
    # 40 beads: FMM3D evaluates this directly; the decomposition (Stokeslet + a^2/3 Laplace dipole gradient +
    # near-pair overlap correction + self term, coincident beads included) must equal the RPY sum to rounding
    fmm = pytest.importorskip("fmm3dpy")  # noqa: F841
    from wavefamily.hydro.fmm import mobility_times_fmm

    x, F = _cloud(40)
    U = mobility_times(x, F, A, ETA)
    V = mobility_times_fmm(x, F, A, ETA, eps=1e-12)
    assert np.abs(U - V).max() <= 1e-12 * np.abs(U).max()


@pytest.mark.parametrize("eps", [1e-3, 1e-6])
def test_fmm_product_to_its_stated_precision(eps):
    # n = 1000: the tree has far-field boxes; FMM3D's eps is a relative l2 precision. Measured 1.3e-4 at
    # eps = 1e-3 and ~1e-13 at 1e-6 (the expansions are then exact to rounding at this n); bound: eps
    pytest.importorskip("fmm3dpy")
    from wavefamily.hydro.fmm import mobility_times_fmm

    x, F = _cloud(1000, seed=2)
    U = mobility_times(x, F, A, ETA)
    V = mobility_times_fmm(x, F, A, ETA, eps=eps)
    assert np.linalg.norm(U - V) <= eps * np.linalg.norm(U)


@pytest.mark.slow
def test_fmm_product_large_cloud():
    # n = 8000 (a few seconds per direct sum): measured relative l2 errors 2.6e-4, 3.6e-7, 2.9e-10 at eps
    # 1e-3, 1e-6, 1e-9; bound: eps
    pytest.importorskip("fmm3dpy")
    from wavefamily.hydro.fmm import mobility_times_fmm

    x, F = _cloud(8000, seed=3)
    U = mobility_times(x, F, A, ETA)
    for eps in (1e-3, 1e-6, 1e-9):
        assert np.linalg.norm(U - mobility_times_fmm(x, F, A, ETA, eps=eps)) <= eps * np.linalg.norm(U)


def test_fmm_refuses_wall_and_bad_eps():
    pytest.importorskip("fmm3dpy")
    from wavefamily.hydro.fmm import mobility_times_fmm

    x, F = _cloud(10)
    with pytest.raises(ValidationError, match="wall"):
        mobility_times_fmm(x + 1.0, F, A, ETA, wall=0.0)
    with pytest.raises(ValidationError, match="eps"):
        mobility_times_fmm(x, F, A, ETA, eps=0.0)


def _pair(dim, wall):
    sc = wf.paper_scene(links=12, dimension=dim, wall=wall, h=0.3 if wall else 0.0)
    m = model_of(sc)
    r0 = initial_state(sc)
    anchors = np.zeros((2, dim))
    anchors[1, -1 if dim == 2 else 1] = 0.0
    anchors[1, 1 if dim == 3 else 0] = 5.0  # second tether 5 b away along the wall / the plane
    return m, anchors, np.vstack([r0, r0])


@pytest.mark.parametrize("dim,wall", [(2, False), (3, True)])
def test_krylov_step_is_the_dense_step(dim, wall):
    # two interacting filaments, 4 steps of dt = 0.02: GMRES (rtol 1e-12, projection tol 1e-12) against the
    # dense LU step of the same scheme; measured ~1e-11 of the extent; bound 1e-9 (tolerances x steps)
    m, anchors, R0 = _pair(dim, wall)
    H = HydroEuler([m, m], 0.02, anchors=anchors)
    K = HydroKrylov([m, m], 0.02, anchors=anchors, product="direct", rtol=1e-12, tol=1e-12)
    s, k = H.start(R0), K.start(R0)
    for _ in range(4):
        s, k = H.step(s), K.step(k)
    assert np.abs(s["r"] - k["r"]).max() <= 1e-9 * np.abs(s["r"]).max()
    assert K.n_gmres > 0 and m.link_error(k["r"][:12]) <= 1e-10


@pytest.mark.slow
def test_krylov_fmm_step_is_the_dense_step():
    # the same with every product by FMM (eps 1e-12): 2 steps (~15 s: FMM3D's fixed cost per call at this n)
    pytest.importorskip("fmm3dpy")
    m, anchors, R0 = _pair(3, False)
    H = HydroEuler([m, m], 0.02, anchors=anchors)
    K = HydroKrylov([m, m], 0.02, anchors=anchors, product="fmm", eps=1e-12, rtol=1e-12, tol=1e-12)
    s, k = H.start(R0), K.start(R0)
    for _ in range(2):
        s, k = H.step(s), K.step(k)
    assert np.abs(s["r"] - k["r"]).max() <= 1e-9 * np.abs(s["r"]).max()


def test_krylov_refuses_what_it_cannot_do():
    m, anchors, _ = _pair(3, True)
    with pytest.raises(ValidationError, match="product"):
        HydroKrylov([m, m], 0.02, anchors=anchors, product="fmm")  # a wall: the FMM path is free space only
    with pytest.raises(ValidationError, match="drag"):
        HydroKrylov(m, 0.02, drag="local")
    m2, a2, R0 = _pair(2, False)
    K = HydroKrylov([m2, m2], 0.02, anchors=a2, product="direct", maxiter=1, rtol=1e-15)
    from wavefamily.hydro.implicit import KrylovFailed
    with pytest.raises(KrylovFailed, match="GMRES"):
        K.step(K.start(R0))
