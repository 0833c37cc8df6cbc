"""Steric repulsion between beads: of different filaments, and optionally within one (self-avoidance).

Two beads closer than ``sigma`` repel with the soft harmonic force

    F_ij = k (sigma - r_ij) rhat_ij     (r_ij < sigma; zero beyond),

the force of the energy U = (k/2) sum_pairs (sigma - r_ij)^2.  Pairs of one filament count only
with ``self_avoid`` and only if their bead indices differ by more than ``exclude`` (the chain's
own links hold neighbours at distance b; default 2: a bead ignores its two neighbours on each side).

Neighbour search: ``scipy.spatial.cKDTree.query_pairs(sigma)``, O(n log n) to build and O(n) pairs
for a bounded density; checked against the O(n^2) brute force in tests/test_steric.py.
The force is explicit in the integrators (it is short-ranged and its stiffness k limits dt:
dt k / (nu b) <~ 1).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from wavefamily._validate import ValidationError, array_real, boolean, integer, real

__all__ = ["Steric"]


class Steric:
    """Soft bead-bead repulsion, a callable ``steric(X) -> F`` on all beads' positions.

    Parameters
    ----------
    filament : array of int, shape (n,)
        Which filament each bead belongs to.
    index : array of int, shape (n,)
        Each bead's index along its filament.
    sigma : float
        Contact distance (e.g. the bead diameter, b).
    strength : float
        k (force per length).
    self_avoid : bool
        Also repel non-adjacent beads of one filament (|i - j| > exclude).
    exclude : int
        Index distance below or at which beads of one filament ignore each other.
    """

    def __init__(self, filament, index, sigma: float, strength: float, *, self_avoid: bool = False,
                 exclude: int = 2):
        self.filament = np.asarray(array_real("filament", filament, shape=(-1,)), dtype=int)
        self.index = np.asarray(array_real("index", index, shape=(self.filament.size,)), dtype=int)
        self.sigma = real("sigma", sigma, 0.0, lo_open=True)
        self.strength = real("strength", strength, 0.0)
        self.self_avoid = boolean("self_avoid", self_avoid)
        self.exclude = integer("exclude", exclude, 0)
        self.n_pairs = 0
        # the contact-free skip of __call__ (see there): the positions at the last clear check, and counters
        self.skin = float(sigma)
        self._clear_ref: np.ndarray | None = None
        self._wait = 0
        self.n_skipped = self.n_searched = 0

    def pairs(self, X: np.ndarray) -> np.ndarray:
        """Interacting pairs (i < j), shape (p, 2): within sigma and allowed by the filament rule."""
        X = np.asarray(X, dtype=float)
        if X.shape[0] != self.filament.size:
            raise ValidationError("X", f"<array of shape {X.shape}>", f"positions of the {self.filament.size} beads")
        return self._pairs_in(cKDTree(X), self.sigma)

    def _pairs_in(self, tree, radius: float) -> np.ndarray:
        P = tree.query_pairs(radius, output_type="ndarray")
        if P.size == 0:
            return np.zeros((0, 2), dtype=int)
        return P[self._allowed(P)]

    def _still_clear(self, X: np.ndarray) -> bool:
        """True if no allowed pair can be within sigma of X: at the reference positions no allowed pair was
        within sigma + skin, and no bead has moved skin / 2 since (so every such pair is still farther than
        sigma apart: |r_ij| >= |r_ij(ref)| - |dx_i| - |dx_j| > sigma).  A margin of 1e-9 covers rounding."""
        ref = self._clear_ref
        if ref is None or ref.shape != X.shape:
            return False
        dX = X - ref
        if np.einsum("ij,ij->i", dX, dX).max() < (0.5 * self.skin) ** 2 * (1.0 - 1e-9):
            return True
        self._clear_ref = None
        return False

    def _allowed(self, P):
        same = self.filament[P[:, 0]] == self.filament[P[:, 1]]
        if not self.self_avoid:
            return ~same
        far = np.abs(self.index[P[:, 0]] - self.index[P[:, 1]]) > self.exclude
        return ~same | far

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """The forces (n, d) on the beads X (n, d).

        Contact-free skip (the same forces bit for bit, tests/test_steric.py): when a search finds no
        interacting pair, the same tree is asked once more for pairs within sigma + skin (skin = sigma); if
        there are none either, the next calls return zero forces without a search until some bead has
        moved skin / 2 from those positions (:meth:`_still_clear`).  A failed attempt waits 20 calls
        before the next.  Calls with contacts search exactly as :meth:`pairs` does."""
        X = np.asarray(X, dtype=float)
        F = np.zeros_like(X)
        if self._still_clear(X):
            self.n_pairs = 0
            self.n_skipped += 1
            return F
        if X.shape[0] != self.filament.size:
            raise ValidationError("X", f"<array of shape {X.shape}>", f"positions of the {self.filament.size} beads")
        tree = cKDTree(X)
        P = self._pairs_in(tree, self.sigma)
        self.n_searched += 1
        self.n_pairs = len(P)
        if len(P) == 0:
            if self._wait > 0:
                self._wait -= 1
            elif len(self._pairs_in(tree, self.sigma + self.skin)) == 0:
                self._clear_ref = X.copy()
            else:
                self._wait = 20
            return F
        dx = X[P[:, 0]] - X[P[:, 1]]
        r = np.linalg.norm(dx, axis=1)
        keep = (r < self.sigma) & (r > 0)
        dx, r, P = dx[keep], r[keep], P[keep]
        f = (self.strength * (self.sigma - r) / r)[:, None] * dx
        np.add.at(F, P[:, 0], f)
        np.add.at(F, P[:, 1], -f)
        return F

    def energy(self, X: np.ndarray) -> float:
        P = self.pairs(X)
        r = np.linalg.norm(X[P[:, 0]] - X[P[:, 1]], axis=1)
        r = r[r < self.sigma]
        return float(0.5 * self.strength * np.sum((self.sigma - r) ** 2))

