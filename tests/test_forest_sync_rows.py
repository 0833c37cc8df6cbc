"""The close synchronisation rows (scripts/forest_sync_many.py --set close, docs/forest.md) rest on two claims
that these tests check against a second code path:

* "in" rows are run as planar (2-D, coordinates (x, z)) filaments, which is the 3-D problem restricted to its
  symmetry plane: a 3-D run of the same filaments lying in the plane (x, y), tethered along x, must give the
  same trajectory and phases (the 3-D path builds the full (3n, 3n) RPY mobility and 3-D bending/tension
  arrays; the 2-D path only the in-plane blocks);
* "out" rows start every filament from the planar warm state embedded as (x, z) -> (x, y, 0) in the plane
  z = z_f: one such filament alone in 3-D must be the planar filament (same phases), i.e. it starts on the
  free planar limit cycle.

and the scripts' command line (scripts/_args.py) refuses bad values before computing.
"""
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wavefamily as wf
from wavefamily.chain.forest import simulate_forest
from wavefamily.chain.simulate import model_of

ROOT = Path(__file__).resolve().parents[1]
N = 10  # short filaments: the claim is structural (a symmetry), not about the paper's N = 32


def _planar_state(seed=4):
    """A bent planar (x, z) chain of N unit links (a smooth curl, not straight, so that every force acts)."""
    s = np.arange(1, N + 1)
    ang = 0.35 * np.sin(0.7 * s + seed) + 0.12 * s
    t = np.column_stack([np.sin(ang), np.cos(ang)])
    return np.cumsum(t, axis=0)


def _to_xy(r2):
    return np.column_stack([r2[:, 0], r2[:, 1], np.zeros(len(r2))])


@pytest.mark.parametrize("drag", ["rpy", "local"])
def test_in_plane_row_is_the_3d_row_in_its_plane(drag):
    """Three filaments tethered 6 b apart along x, planar: 2-D run vs 3-D run in the plane (x, y), 40 steps."""
    r2 = _planar_state()
    psi = [0.0, 2.0, 4.0]
    rot = lambda r, p: r @ np.array([[math.cos(p), math.sin(p)], [-math.sin(p), math.cos(p)]])  # noqa: E731
    init2 = np.concatenate([rot(r2, p) for p in psi])
    anc2 = np.array([[6.0 * k, 0.0] for k in range(3)])
    m2 = model_of(wf.paper_scene(links=N, dimension=2))
    m3 = model_of(wf.paper_scene(links=N, dimension=3))
    res2 = simulate_forest([m2] * 3, anc2, [[0.0, 1.0]] * 3, drag=drag, dt=0.02, t_max=0.8, sample_dt=0.2,
                           initial=init2, snapshot_every=10 ** 9)
    res3 = simulate_forest([m3] * 3, np.column_stack([anc2, np.zeros(3)]), [[0.0, 1.0, 0.0]] * 3, drag=drag, dt=0.02,
                           t_max=0.8, sample_dt=0.2, initial=_to_xy(init2), snapshot_every=10 ** 9)
    x2, x3 = res2.final["r"], res3.final["r"]
    moved = np.abs(x2 - init2).max()
    assert moved > 0.05  # the filaments do move (the comparison is not of two resting states)
    # same equations, other array layout: agreement to rounding (1e-10 of the chain's extent ~ N b = 10)
    assert np.abs(x3[:, :2] - x2).max() < 1e-9
    assert np.abs(x3[:, 2]).max() < 1e-12  # the symmetry plane is kept (no force leaves it)
    assert np.abs(res3.phases - res2.phases).max() < 1e-9  # tangent_phase: atan2(z, x) in 2-D = atan2(y, x) in 3-D


def test_embedded_planar_filament_is_the_planar_filament_rpy():
    """One filament, RPY: the 2-D state embedded in the plane (x, y) of a 3-D filament tethered at z = 7 follows
    the 2-D trajectory (the 'out' rows' start is on the free planar cycle), 40 steps."""
    r2 = _planar_state(seed=1)
    m2 = model_of(wf.paper_scene(links=N, dimension=2))
    m3 = model_of(wf.paper_scene(links=N, dimension=3))
    res2 = simulate_forest([m2], np.zeros((1, 2)), [[0.0, 1.0]], drag="rpy", dt=0.02, t_max=0.8, sample_dt=0.2,
                           initial=r2, snapshot_every=10 ** 9)
    res3 = simulate_forest([m3], np.array([[0.0, 0.0, 7.0]]), [[0.0, 1.0, 0.0]], drag="rpy", dt=0.02, t_max=0.8,
                           sample_dt=0.2, initial=_to_xy(r2), snapshot_every=10 ** 9)
    assert np.abs(res2.final["r"] - r2).max() > 0.05
    assert np.abs(res3.final["r"][:, :2] - res2.final["r"]).max() < 1e-9  # rounding only (see above)
    assert np.abs(res3.phases - res2.phases).max() < 1e-9


def _args_module():
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import _args
    finally:
        sys.path.pop(0)
    return _args


@pytest.mark.parametrize("argv, message", [
    (["--only", ""], "expected a comma-separated list"),
    (["--jobs", "0"], "argument --jobs: must be an integer >= 1, got 0"),
    (["--spacings", "8,x"], "comma-separated list of float"),
    (["--t-max", "ten"], "invalid float value"),
])
def test_args_refuses_bad_values(argv, message, capsys):
    """scripts/_args.parse: a bad value is an argparse error (exit status 2) naming the problem."""
    _args = _args_module()
    with pytest.raises(SystemExit) as e:
        _args.parse("doc", "out", jobs=True, subsets={"--only": (str, ""), "--spacings": (float, "")},
                    options={"--t-max": (float, 40.0, "")}, argv=argv)
    assert e.value.code == 2
    assert message in capsys.readouterr().err


def test_args_values():
    """The parsed values: OUT, the lists, the defaults, the flags."""
    a = _args_module().parse("doc", "forest_out/x", jobs=True, subsets={"--spacings": (float, "")},
                             options={"--t-max": (float, 40.0, "")}, flags={"--quick": ""},
                             argv=["/tmp/o", "--spacings", "8,16", "--quick"])
    assert (a.out, a.jobs, a.spacings, a.t_max, a.quick) == ("/tmp/o", 1, [8.0, 16.0], 40.0, True)


@pytest.mark.slow  # ~2-6 s: a fresh interpreter imports the package
def test_script_refuses_before_computing(tmp_path):
    """A script with a bad option exits 2 before it makes its store folder."""
    p = subprocess.run([sys.executable, str(ROOT / "scripts" / "forest_sync.py"), str(tmp_path / "out"), "--spacings", "8,x"],
                       capture_output=True, text=True, timeout=120, cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": ""})
    assert p.returncode == 2, p.stderr
    assert "comma-separated list of float" in p.stderr
    assert not (tmp_path / "out").exists()


def test_median_step_is_shared():
    """median_step has one definition (scripts/_args.py), imported by the cost scripts."""
    defs = [f.name for f in (ROOT / "scripts").glob("*.py") if "def median_step" in f.read_text()]
    assert defs == ["_args.py"]
