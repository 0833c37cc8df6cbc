"""Steric repulsion (wavefamily.chain.steric): KD-tree pairs and forces against an O(n^2) brute force
written here, and the force as the gradient of the energy (central differences)."""
import math

import numpy as np
import pytest

from wavefamily._validate import ValidationError
from wavefamily.chain.steric import Steric


def _brute(X, fil, idx, sigma, k, self_avoid, exclude):
    """Double loop over all pairs: the reference pair set and forces."""
    n = len(X)
    F = np.zeros_like(X)
    pairs = set()
    for i in range(n):
        for j in range(i + 1, n):
            if fil[i] == fil[j] and not (self_avoid and abs(idx[i] - idx[j]) > exclude):
                continue
            dx = X[i] - X[j]
            r = float(np.sqrt(dx @ dx))
            if 0 < r < sigma:
                pairs.add((i, j))
                F[i] += k * (sigma - r) * dx / r
                F[j] -= k * (sigma - r) * dx / r
    return pairs, F


@pytest.mark.parametrize("self_avoid,d", [(False, 3), (True, 3), (True, 2)])
def test_pairs_and_forces_match_brute_force(self_avoid, d):
    rng = np.random.default_rng(5)
    n = 120
    fil = np.repeat(np.arange(6), 20)
    idx = np.tile(np.arange(20), 6)
    X = rng.uniform(0, 6 if d == 3 else 12, (n, d))
    st = Steric(fil, idx, 1.0, 7.0, self_avoid=self_avoid, exclude=2)
    pairs, Fref = _brute(X, fil, idx, 1.0, 7.0, self_avoid, 2)
    got = {tuple(p) for p in st.pairs(X).tolist()}
    assert got == pairs and len(pairs) > 20  # the same pairs exactly (and the test has some)
    assert np.abs(st(X) - Fref).max() <= 1e-12 * max(1.0, np.abs(Fref).max())


def test_force_is_minus_energy_gradient():
    rng = np.random.default_rng(2)
    X = rng.uniform(0, 3, (40, 3))
    st = Steric(np.repeat([0, 1], 20), np.tile(np.arange(20), 2), 1.0, 5.0, self_avoid=True)
    F = st(X)
    h = 1e-6
    G = np.zeros_like(X)
    for i in range(len(X)):
        for k in range(3):
            Xp, Xm = X.copy(), X.copy()
            Xp[i, k] += h
            Xm[i, k] -= h
            G[i, k] = -(st.energy(Xp) - st.energy(Xm)) / (2 * h)
    # central differences: O(h^2) truncation, ~1e-10 rounding of energies O(1) divided by 2h
    assert np.abs(F - G).max() <= 1e-6 * np.abs(F).max()


def test_bad_inputs():
    with pytest.raises(ValidationError, match="sigma"):
        Steric([0, 1], [0, 0], 0.0, 1.0)
    st = Steric([0, 1], [0, 0], 1.0, 1.0)
    with pytest.raises(ValidationError):
        st(np.zeros((3, 3)))


class _NoSkip(Steric):
    """The search on every call (the path before the contact-free skip): the reference of the tests below."""

    def _still_clear(self, X):
        return False


def _no_skip_force(st, X):
    """Steric's force with a fresh search, the formula of __call__ written through pairs()."""
    F = np.zeros_like(X)
    P = st.pairs(X)
    if len(P) == 0:
        return F
    dx = X[P[:, 0]] - X[P[:, 1]]
    r = np.linalg.norm(dx, axis=1)
    keep = (r < st.sigma) & (r > 0)
    dx, r, P = dx[keep], r[keep], P[keep]
    f = (st.strength * (st.sigma - r) / r)[:, None] * dx
    np.add.at(F, P[:, 0], f)
    np.add.at(F, P[:, 1], -f)
    return F


@pytest.mark.parametrize("self_avoid", [False, True])
def test_contact_free_skip_gives_the_same_forces(self_avoid):
    # two straight 20-bead chains that drift into contact and apart again (small random steps): every call's force
    # equals the fresh search's bit for bit (array_equal: the skip returns zeros only where no pair can be
    # within sigma), the skip is used (n_skipped > 0) and the run has contacts (some non-zero forces)
    rng = np.random.default_rng(3)
    fil = np.repeat([0, 1], 20)
    idx = np.tile(np.arange(20), 2)
    chain = np.column_stack([np.zeros(20), np.arange(20.0), np.zeros(20)])  # beads 1 b apart along y
    base = np.concatenate([chain, chain + [6.0, 0.3, 0.2]])
    st = Steric(fil, idx, 1.0, 7.0, self_avoid=self_avoid)
    contacts = 0
    for k in range(400):
        shift = 6.0 * (1.0 - abs(math.sin(math.pi * k / 200)))  # 6 -> 0 -> 6 -> 0 b apart
        X = base.copy()
        X[20:, 0] += shift - 6.0
        X += rng.normal(scale=0.01, size=X.shape)
        got = st(X)
        ref = _no_skip_force(st, X)
        assert np.array_equal(got, ref), k
        contacts += bool(np.any(ref != 0))
    assert st.n_skipped > 50 and contacts > 20


def test_forest_run_with_the_skip_is_the_run_without():
    # a sparse 3 x 3 forest (spacing 6 b, 16 links: filaments touch now and then) stepped with the skip and
    # with the search on every step: the same trajectory bit for bit (positions, multipliers, contacts)
    from wavefamily.chain.collective import _build, point_spec
    from wavefamily.chain.forest import simulate_forest

    spec = point_spec(n_side=3, spacing=6.0, t_max=6.0)
    m, anchors, dirs, st = _build(spec)
    ref_st = _NoSkip(st.filament, st.index, st.sigma, st.strength)
    kw = dict(drag="local", dt=spec["dt"], t_max=spec["t_max"], sample_dt=0.5, amplitude=spec["amplitude"], seed=0)
    a = simulate_forest([m] * len(anchors), anchors, dirs, steric=st, **kw)
    b = simulate_forest([m] * len(anchors), anchors, dirs, steric=ref_st, **kw)
    assert np.array_equal(a.final["r"], b.final["r"]) and np.array_equal(a.final["lam"], b.final["lam"])
    assert np.array_equal(a.contacts, b.contacts) and np.array_equal(a.phases, b.phases)
    assert st.n_skipped > 0 and st.n_searched > 0
