"""u(sigma) of the travelling waves (Eq. travelling), the wave_shapes figure and the CLI."""

import csv
import json
import math

import numpy as np
import pytest

from wavefamily.bvp import WaveOptions, solve_wave
from wavefamily.bvp.shapes import filament_shape, tangent


@pytest.fixture(scope="module")
def waves():
    o = WaveOptions(tol=1e-8)
    return {"lib": solve_wave("librating", energy_ratio=0.2, options=o),
            "rot": solve_wave("rotating", energy_ratio=1.5, options=o),
            "hel": solve_wave("helix", alpha=-0.3, options=o)}


@pytest.mark.parametrize("key", ["lib", "rot", "hel"])
def test_shape_is_travelling_wave(waves, key):
    s = waves[key]
    S = 2.5
    sig = np.linspace(-3.0, 7.0, 4001)
    u = filament_shape(s, sig, wavelength=S)
    # du/dsigma = w and |w| = 1 (inextensible): central differences, error O(h^2) ~ 1e-6
    h = 1e-5
    du = (filament_shape(s, sig + h, wavelength=S) - filament_shape(s, sig - h, wavelength=S)) / (2 * h)
    assert np.max(np.abs(du - tangent(s, sig, wavelength=S))) < 1e-5
    assert np.max(np.abs(np.linalg.norm(du, axis=0) - 1)) < 1e-5
    # Eq. travelling: u(sigma, tau) = u_d(sigma - tau) + alpha sigma k with v = 1:
    # du/dtau = alpha k - w
    tau = 0.37
    dt = (filament_shape(s, sig, tau + h, S) - filament_shape(s, sig, tau - h, S)) / (2 * h)
    expect = -tangent(s, sig, tau, S)
    expect[2] += s.alpha
    assert np.max(np.abs(dt - expect)) < 1e-5
    # u_d periodic: u(sigma + S) - u(sigma) = S <w> = S alpha k (Eq. alpha_constraint)
    d = filament_shape(s, sig + S, wavelength=S) - u
    assert np.max(np.abs(d[:2])) < 1e-8 * S
    assert np.max(np.abs(d[2] - S * s.alpha)) < 1e-8 * S
    # the shape solves Eq. reduced_steadystate: w'' - T w = -g k (Eq. sphericalmotion),
    # with w'' the derivative of the C^1 cubic interpolant of w' (solve_bvp's collocation
    # residual, relative to 1 + |f|, is what tol bounds; 1e-5 leaves room between nodes)
    xi = np.linspace(0, 1, 997)
    Y = s.sol(xi)
    T = s.tension(xi)
    resid = s.sol(xi, 1)[3:6] - (T * Y[0:3] - s.g * np.array([0, 0, 1.0])[:, None])
    assert np.max(np.abs(resid)) < 1e-5 * (1.0 + abs(s.g))


def test_helix_radius_and_pitch(waves):
    # Sec. Circular Orbits: one turn has arclength S = 2 pi R / sqrt(1 - alpha^2) (Eq. SRalpha)
    # and rises by S alpha
    s = waves["hel"]
    S = 1.7
    sig = np.linspace(0, S, 2000, endpoint=False)  # one full turn, uniform: the mean is the axis
    u = filament_shape(s, sig, wavelength=S)
    c = u[:2].mean(axis=1, keepdims=True)
    R = np.hypot(*(u[:2] - c))
    assert np.ptp(R) < 1e-6
    assert abs(2 * math.pi * R.mean() / math.sqrt(1 - s.alpha**2) - S) < 1e-6
    rise = filament_shape(s, [S], wavelength=S)[2, 0] - u[2, 0]
    assert abs(rise - S * s.alpha) < 1e-9


def test_bad_wavelength(waves):
    with pytest.raises(ValueError, match="wavelength"):
        filament_shape(waves["lib"], [0.0], wavelength=0.0)


@pytest.mark.slow  # ~8 s: the figure's compute path; its verdicts are re-derived from the committed record by
# tests/test_verdicts.py and the shapes by test_shape_is_travelling_wave in the default run
def test_wave_shapes_figure_quick(tmp_path):
    from wavefamily.figures import wave_shapes as fig
    from wavefamily.figures._framework import Context

    p = fig.params("quick")
    data = fig.compute(p, Context("wave_shapes", tmp_path / "cache", stream=None))
    assert set(data.meta["labels"]) <= set(data.tables)
    assert "level_note" in data.meta
    summ = data.tables["summary"]
    # every wave: unfolding ~0, |w| = 1, <w> along k
    assert np.all(np.abs(summ["beta"]) < 1e-6)
    assert np.all(summ["norm_w_error"] < 1e-5)
    assert np.all(np.abs(summ["mean_wx"]) < 1e-6) and np.all(np.abs(summ["mean_wy"]) < 1e-6)
    # the comparisons with the paper's statements all agree (or have no verdict)
    for c in data.comparisons:
        assert c.agrees in (True, None), c
    fig.plot(data, tmp_path / "wave_shapes")
    assert (tmp_path / "wave_shapes.png").stat().st_size > 10000
    assert (tmp_path / "wave_shapes.pdf").exists()
    with pytest.raises(ValueError, match="level"):
        fig.params("medium")


def test_cli_branch_helix(tmp_path):
    from wavefamily.cli import main

    rc = main(["branch", "helix", "--min", "-0.6", "--max", "-0.4", "--tol", "1e-5", "--out", str(tmp_path)])
    assert rc == 0
    meta = json.loads((tmp_path / "branch_helix.json").read_text())
    assert meta["status"] == "COMPLETED" and meta["points"] >= 2 and meta["parameter"] == "alpha"
    with (tmp_path / "branch_helix.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == meta["points"]
    assert float(rows[0]["lam"]) == -0.6 and float(rows[-1]["lam"]) == -0.4
    assert (tmp_path / "branch_helix.png").exists()


def test_cli_branch_rotating_short(tmp_path):
    from wavefamily.cli import main

    rc = main(["branch", "rotating", "--min", "2", "--max", "4", "--tol", "1e-5", "--out", str(tmp_path), "--no-plot"])
    assert rc == 0
    meta = json.loads((tmp_path / "branch_rotating.json").read_text())
    assert meta["parameter"] == "energy_ratio" and meta["special_points"] == []
    assert not (tmp_path / "branch_rotating.png").exists()


@pytest.mark.parametrize("argv,match", [
    (["branch", "wobbly"], "invalid family"),
    (["branch", "1/3"], "invalid family"),
    (["branch", "helix", "--tol", "0"], "argument --tol: must be a finite real number in (0, 1), got 0.0"),
    (["branch", "helix", "--tol", "abc"], "argument --tol: must be a number, got 'abc'"),
    (["branch", "helix", "--min", "nan"], "argument --min: must be a finite real number, got nan"),
    (["branch", "helix", "--max-steps", "1"], "argument --max-steps: must be an integer >= 2, got 1"),
    (["branch", "helix", "--max-seconds", "-1"], "argument --max-seconds: must be a finite real number > 0, got -1.0"),
])
def test_cli_branch_bad_arguments(argv, match, capsys):
    # bad arguments are argparse usage errors (exit 2, one line on stderr), never a traceback
    from wavefamily.cli import main

    assert main(argv) == 2  # main returns argparse's exit code (in process too)
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_cli_branch_bad_range_and_out(tmp_path, capsys):
    # values argparse cannot judge (a range, an unwritable folder) raise ValidationError before
    # any computing; the CLI boundary (wavefamily/cli.py) turns it into one line and exit 2
    from wavefamily.cli import main

    assert main(["branch", "librating", "--min", "0.5", "--max", "0.2", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "e_min < e_max" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["branch", "helix", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "Traceback" not in err
