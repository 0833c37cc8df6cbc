"""The 64-link wall study (committed: wavefamily/orbits/wall_study_N64.json, made by
scripts/wall_bifurcations.py) checked against computations that do not share its path: a fresh
simulation + shooting of its start, and time-stepping across the located end of the out-of-plane
branch (slow: minutes each)."""

import numpy as np
import pytest

from wavefamily.orbits.chain import ChainSystem
from wavefamily.orbits.wall import _flatness, load_study, wall_scene

pytestmark = pytest.mark.slow


def _study():
    s = load_study(64)
    if s is None:
        pytest.fail("wavefamily/orbits/wall_study_N64.json missing or damaged (run scripts/wall_bifurcations.py --commit)")
    return s


def test_flat_start_reproduced_by_a_fresh_simulation_and_shooting():
    from wavefamily.orbits import periodic_orbit

    s = _study()
    p0 = s["branches"]["flat"]["points"][0]
    o = periodic_orbit(wall_scene(64, p0["h"]))
    # the same solver from a fresh transient: P' to the residual's accuracy (1e-9 relative) times the
    # conditioning; 1e-7 leaves room for a different start on the orbit
    assert abs(o.P - p0["P"]) <= 1e-7 * p0["P"]
    # the leading non-trivial multiplier (|mu| ~ 0.013): Arnoldi to ~1e-6 absolute
    assert abs(o.max_nontrivial - p0["max_mu"]) <= 1e-5


def test_out_of_plane_end_bracketed_by_time_stepping():
    """Below the located end the out-of-plane orbit persists (a perturbation of its state stays
    within 1e-3 over 20 periods); 0.003 above it the chain leaves the out-of-plane shape (no orbit
    there: it drifts past the fold's ghost to the nearly flat state, flatness below 0.3, Fig.
    WallPeriodVSh's threshold) within 80 periods."""
    s = _study()
    up = s["branches"]["up"]
    end = up["end"]
    if up["status"] != "ended":  # the committed study was cut before the branch's end (see docs/orbits.md)
        pytest.skip(f"the committed 'up' branch stops at h = {up['points'][-1]['h']} ({up['status']}): no end to check")
    assert end is not None and end["kind"] == "fold"
    last = up["points"][-1]
    x = np.asarray(up["last_vector"])
    sysb = ChainSystem(wall_scene(64, last["h"]), last["steps"])
    y = sysb.flow(x, last["T"])
    for _ in range(19):
        y = sysb.flow(y, last["T"])
    assert np.linalg.norm(y - x) / np.linalg.norm(x) <= 1e-3  # a periodic orbit: back to the start each period
    sysa = ChainSystem(wall_scene(64, end["h"] + 0.003), last["steps"])
    y = x.copy()
    flat = []
    for _ in range(80):
        y = sysa.flow(y, last["T"])
        flat.append(_flatness(sysa.physical(y)))
        if flat[-1] < 0.3:
            break
    assert flat[-1] < 0.3, flat[::10]


def test_compiled_flow_map_reproduces_the_committed_orbits():
    """The committed orbits (each branch's last flow-map state, shot by the study on the compiled step
    where it ran) are orbits of both kernels: one period of each from the stored state returns to it
    to the shooting tolerance, and the two kernels agree to rounding (issue 10: the fast path)."""
    from wavefamily.chain import accel

    if not accel.available()[0]:
        pytest.skip("compiled chain kernel unavailable")
    s = _study()
    for name, b in s["branches"].items():
        if not b.get("last_vector"):
            continue
        last = b["points"][-1]
        x = np.asarray(b["last_vector"])
        ys = {}
        for k in ("numpy", "c"):
            system = ChainSystem(wall_scene(64, last["h"]), last["steps"], kernel=k)
            assert system.kernel == k
            ys[k] = system.flow(x, last["T"])
        nx = np.linalg.norm(x)
        # rounding of ~1000-4000 steps (a few ulp each), amplified by at most the orbit's transient
        # growth over one period; a wrong term would show at 1e-4
        assert np.linalg.norm(ys["c"] - ys["numpy"]) <= 1e-11 * nx, name
        # the stored residual (<= 1e-9, the study's tolerance) on either kernel
        for k in ys:
            assert np.linalg.norm(ys[k] - x) <= 1e-9 * nx + 1e-11 * nx, (name, k)
