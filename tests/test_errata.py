"""Errata of the paper that no other test file checks (docs/errata.md)."""

import numpy as np
import pytest

import wavefamily as wf


@pytest.mark.parametrize("alpha", [0.3])
def test_helix_w_perp_is_sqrt_one_minus_alpha_squared(alpha):
    # Erratum 16: the constant of Sec. Circular Orbits is |w_perp| = sqrt(1 - alpha^2), not an
    # undefined r_c.  The helix here comes from the travelling-wave BVP (Eq. sphericalmotion with
    # Eq. alpha_constraint), not from the closed form it is compared with.
    s = wf.solve_wave("helix", alpha=alpha)
    w = s.w  # shape (3, n)
    w_perp = np.hypot(w[0], w[1])
    # the BVP holds |w| = 1 and <w_z> = alpha to ~1e-8 (its tol); 1e-6 leaves room for the mesh
    assert np.ptp(w_perp) < 1e-6
    assert abs(w_perp.mean() - np.sqrt(1.0 - alpha**2)) < 1e-6
    # and it is not the radius of curvature R_c = 1/|w'| of the centreline (Eq. Ralpha_v: R = w_perp^2 R_c)
    wp = np.gradient(w, s.x, axis=1)  # |w'| = curvature; endpoints dropped (one-sided differences)
    Rc = 1.0 / np.linalg.norm(wp, axis=0)[5:-5].mean()
    assert abs(Rc - w_perp.mean()) > 1e-2
