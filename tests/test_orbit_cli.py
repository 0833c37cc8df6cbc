"""``wavefamily orbit``: the CLI of :func:`wavefamily.periodic_orbit` (its numerics are tested in
tests/test_orbits*.py; here: the files it writes, the start it reads, its exit codes)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from wavefamily.cli import main

SCENE = """name = "{name}"
[filament]
links = {links}
b = 1.0
C = 20.0
f_k = 2.0
nu = 1.0
[effects]
dimension = {dimension}
{effects}[initial]
kind = "straight"
amplitude = 0.01
seed = 0
[run]
integrator = "sbdf2"
dt = 0.02
t_max = {t_max}
sample_dt = 0.1
window = 25.0
steady = {{ rtol = 0.0001 }}
"""


def _scene(tmp_path, name, links, t_max=200.0, dimension=2, effects=""):
    p = tmp_path / f"{name}.toml"
    p.write_text(SCENE.format(name=name, links=links, t_max=t_max, dimension=dimension, effects=effects))
    return p


def test_orbit_from_transient_then_from_its_own_state(tmp_path, capsys):
    # 16 links (L = 7.4 rho0 > L_c): the planar rotating spiral, a relative equilibrium of the
    # planar chain (rotation about k), found from the scene's transient
    scene = _scene(tmp_path, "spiral", 16)
    assert main(["orbit", str(scene), "-q"]) == 0
    summary = json.loads((tmp_path / "spiral.orbit.json").read_text())
    assert summary["kind"] == "relative_equilibrium" and summary["status"] == "converged"
    assert summary["residual"] <= 1e-9 and summary["trivial_error"] <= 1e-6  # the defaults' contract
    # the transient's own P' agrees with the orbit's to the transient's stationarity error (its
    # period error, and at least the 1e-4 steady rtol of the scene)
    sim = summary["simulation"]
    assert abs(sim["P"] - summary["P"]) <= max(3 * (sim["P_err"] or 0.0), 1e-4 * summary["P"])
    with np.load(tmp_path / "spiral.orbit.npz") as z:
        assert z["state"].shape == (16, 2)  # (N, d): the beads after the fixed tether
        assert z["multipliers"].dtype == complex
    capsys.readouterr()
    # --start from the written result: the same orbit (P' to 1e-8 relative: both converged to a
    # residual of 1e-9 on the same flow map), as JSON on stdout, into another stem
    assert main(["orbit", str(scene), "--start", str(tmp_path / "spiral.orbit.npz"), "--json", "-q",
                 "--out", str(tmp_path / "again")]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again == json.loads((tmp_path / "again.json").read_text())
    assert abs(again["P"] - summary["P"]) <= 1e-8 * summary["P"]
    assert again["newton_iterations"] <= summary["newton_iterations"]


def test_orbit_equilibrium_and_usage_errors(tmp_path, capsys):
    # 6 links (L = 2.8 rho0 < L_c): the straight state is the attractor, reported as an equilibrium
    scene = _scene(tmp_path, "short", 6)
    straight = np.stack([np.arange(1.0, 7.0), np.zeros(6)], axis=1)  # beads 1..6 along x, shape (6, 2)
    np.savez(tmp_path / "straight.npz", final_state=straight)
    assert main(["orbit", str(scene), "--start", str(tmp_path / "straight.npz"), "-q"]) == 0
    assert json.loads((tmp_path / "short.orbit.json").read_text())["kind"] == "equilibrium"
    capsys.readouterr()
    bad = tmp_path / "bad.npz"
    bad.write_text("not an npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    np.savez(tmp_path / "shape.npz", final_state=np.zeros((4, 2)))
    for argv, what in [(["--start", str(tmp_path / "missing.npz")], "not a readable"),
                       (["--start", str(bad)], "not a readable"),
                       (["--start", str(tmp_path / "other.npz")], "neither final_state nor state"),
                       (["--start", str(tmp_path / "shape.npz")], "start"),
                       (["--tol", "-1"], "argument --tol: must be a finite real number in (0, 0.01]"),
                       (["--multipliers", "-2"], "argument --multipliers: must be an integer in [0, 200]"),
                       (["--max-seconds", "0"], "argument --max-seconds: must be a finite real number > 0"),
                       (["--out", "/proc/no/such/stem"], "--out")]:
        assert main(["orbit", str(scene), *argv]) == 2, argv
        assert what in capsys.readouterr().err, argv
    assert main(["orbit", str(tmp_path / "nope.toml")]) == 2
    forest = tmp_path / "forest.toml"
    forest.write_text(SCENE.format(name="f", links=8, t_max=1.0, dimension=2, effects="") + "[forest]\nkind = \"lattice\"\n")
    assert main(["orbit", str(forest)]) == 2
    assert "forest" in capsys.readouterr().err


def test_orbit_budget_covers_the_transient(tmp_path, capsys):
    # a budget far below the transient's cost: the call returns (exit 1, the transient's budget
    # status named) instead of running the scene to t_max first.  The transient cannot end early:
    # t_max = 1e5 is 5e6 steps (seconds on any machine) and a steady rtol of 1e-12 is never met
    scene = _scene(tmp_path, "spiral", 16, t_max=1e5)
    scene.write_text(scene.read_text().replace("rtol = 0.0001", "rtol = 1e-12"))
    assert main(["orbit", str(scene), "--max-seconds", "0.2"]) == 1
    # the transient itself stopped on the budget (before, it ran to t_max and only the shooting
    # after it was budgeted)
    assert "the transient run failed: budget" in capsys.readouterr().err


@pytest.mark.slow
def test_orbit_refine_meets_the_trivial_multiplier_contract(tmp_path, capsys):
    # ~15 CPU s.  A 16-link wall scene: no symmetry pins the time-translation multiplier, which the
    # discrete SBDF2 map has at 1 only to O(dt^2) (1.6e-6 at the scene's dt = 0.02, measured).
    # --refine halves the step until it is 1 to the default 1e-6.
    scene = _scene(tmp_path, "wall16", 16, t_max=300.0, dimension=3,
                   effects="flow = { h = 0.4 }\nwall = { strength = 1.0, width = 1.0 }\n")
    assert main(["orbit", str(scene), "--refine", "3", "-q"]) == 0
    s = json.loads((tmp_path / "wall16.orbit.json").read_text())
    shots = s["refinements"]
    assert s["status"] == "converged" and s["trivial_error"] <= 1e-6
    assert shots[0]["status"] == "trivial_multiplier_off" and shots[0]["trivial_error"] > 1e-6
    assert [b["steps"] for b in shots] == [shots[0]["steps"] * 2 ** i for i in range(len(shots))]
    # the period converges with the step (SBDF2, second order: each halving shrinks the change;
    # the shots' P' differ by ~1e-5 relative at dt = 0.02 -> 0.01)
    if len(shots) >= 3:
        assert abs(shots[2]["P"] - shots[1]["P"]) < abs(shots[1]["P"] - shots[0]["P"])
    assert s["P"] == shots[-1]["P"]

