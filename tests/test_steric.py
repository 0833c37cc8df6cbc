"""Steric repulsion (wavefamily.chain.steric): KD-tree pairs and forces against an O(n^2) brute force
written here, and the force as the gradient of the energy (central differences)."""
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
