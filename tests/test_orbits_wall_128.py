"""The 128-link wall study (committed: wavefamily/orbits/wall_study_N128.json, made by
scripts/wall_bifurcations.py --links 128) checked by computations that do not share its path:
time-stepping across each located fold (the flow map iterated, no shooting, no continuation) and
the numpy flow map against the compiled one on the stored orbits (slow: minutes)."""

import numpy as np
import pytest

from wavefamily.orbits.chain import ChainSystem
from wavefamily.orbits.wall import _flatness, load_study, wall_scene

pytestmark = pytest.mark.slow

LINKS = 128


def _study():
    s = load_study(LINKS)
    if s is None:
        pytest.fail(f"wavefamily/orbits/wall_study_N{LINKS}.json missing or damaged (run scripts/wall_bifurcations.py "
                    f"--links {LINKS} --commit)")
    return s


def _fold_branch(name):
    b = _study()["branches"].get(name)
    if not b or b.get("end") is None or b["end"]["kind"] != "fold":
        pytest.skip(f"the committed {name!r} branch at {LINKS} links has no located fold")
    return b


@pytest.mark.parametrize("name,leaves", [("flat", "above"), ("up", "below")])
def test_fold_bracketed_by_time_stepping(name, leaves):
    """At the branch's last stable point (within 0.01 below the fold) the stored state is periodic (back to itself to 1e-3 after
    10 periods: the flow map iterated, nothing solved); 0.002 beyond the located fold there is no
    orbit and the chain leaves the branch's shape within 150 periods: the flat wave goes out of the
    wall plane (flatness above 0.3, Fig. WallPeriodVSh's threshold), the out-of-plane orbit falls to
    the nearly flat state (flatness below 0.3)."""
    b = _fold_branch(name)
    end = b["end"]
    last = b["points"][b["last_stable_index"]]
    assert last["stability"] == "stable" and end["h"] - 0.01 < last["h"] <= end["h"]
    x = np.asarray(b["last_stable_vector"])
    sysb = ChainSystem(wall_scene(LINKS, last["h"]), last["steps"], kernel="auto")
    y = x.copy()
    for _ in range(10):
        y = sysb.flow(y, last["T"])
    # a stable periodic orbit: back to the start each period (to the shooting tolerance, times the
    # transient growth of rounding; the critical multiplier < 1 damps it)
    assert np.linalg.norm(y - x) / np.linalg.norm(x) <= 1e-3
    beyond = end["h"] + 0.002
    sysa = ChainSystem(wall_scene(LINKS, beyond), last["steps"], kernel="auto")
    f0 = _flatness(sysa.physical(x))
    y = x.copy()
    flat = [f0]
    for _ in range(150):
        y = sysa.flow(y, last["T"])
        flat.append(_flatness(sysa.physical(y)))
        if (name == "flat" and flat[-1] > 0.3) or (name == "up" and flat[-1] < 0.3):
            break
    if name == "flat":
        assert f0 < 0.3 and flat[-1] > 0.3, flat[::10]
    else:
        assert f0 > 0.3 and flat[-1] < 0.3, flat[::10]


def test_compiled_flow_map_reproduces_the_committed_orbits():
    """Each branch's last stored orbit is an orbit of both kernels: one period from the stored state
    returns to it to the shooting tolerance, and the two kernels agree to rounding."""
    from wavefamily.chain import accel

    if not accel.available()[0]:
        pytest.skip("compiled chain kernel unavailable")
    s = _study()
    n = 0
    for name, b in s["branches"].items():
        if not b.get("last_vector") or name.endswith("_unstable"):
            continue
        last = b["points"][-1]
        x = np.asarray(b["last_vector"])
        ys = {k: ChainSystem(wall_scene(LINKS, last["h"]), last["steps"], kernel=k).flow(x, last["T"])
              for k in ("numpy", "c")}
        nx = np.linalg.norm(x)
        # rounding of ~1000-4000 steps (a few ulp each), amplified by the orbit's transient growth
        assert np.linalg.norm(ys["c"] - ys["numpy"]) <= 1e-11 * nx, name
        for k in ys:  # the stored residual (<= 1e-9, the study's tolerance) on either kernel
            assert np.linalg.norm(ys[k] - x) <= 1e-9 * nx + 1e-11 * nx, (name, k)
        n += 1
    assert n >= 2
