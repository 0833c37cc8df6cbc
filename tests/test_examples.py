"""Every script in examples/ runs as a user would run it: a fresh Python process in an empty
folder, under a time limit, and says what its task is about.

The time limits are generous (the machine is shared: wall time can be 4x the CPU time); they
exist so that an example that hangs fails instead of stalling CI.  Each test also checks the
one quantity its example is about against a reference that does not come from the example.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def run_example(name: str, tmp_path: Path, timeout: float) -> str:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""), MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, str(EXAMPLES / name)], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=timeout)
    assert proc.returncode == 0, f"{name} exited {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def test_every_example_is_tested_and_shown_in_the_docs():
    # a new example must get a test here and a place in the gallery page
    names = sorted(p.name for p in EXAMPLES.glob("*.py"))
    assert len(names) >= 7
    source = Path(__file__).read_text()
    gallery = (ROOT / "docs" / "examples.md").read_text()
    for name in names:
        assert f'"{name}"' in source, f"{name} has no test in tests/test_examples.py"
        assert f"{{example}} {name}" in gallery, f"{name} is not in docs/examples.md"
        doc = (EXAMPLES / name).read_text().split('"""')[1]
        assert len(doc.split()) > 30, f"{name}: the docstring should say what task it does and how"


def test_alpha_curve(tmp_path):
    import mpmath

    out = run_example("alpha_curve.py", tmp_path, timeout=120)
    assert (tmp_path / "alpha_curve.png").stat().st_size > 5000
    rows = re.findall(r"E/g = +(\S+) +alpha = (\S+)", out)
    assert len(rows) == 6
    mpmath.mp.dps = 30
    for e_text, a_text in rows:
        # reference: the paper's closed forms (corrected, docs/errata.md) evaluated directly in
        # mpmath at 30 digits with its ellipk/ellipe (not the package's AGM sums); 1e-15 relative
        # is double precision at these moderate E/g (the README measures 1.5e-15 worst case)
        e = mpmath.mpf(e_text)
        m = (1 + e) / 2 if e < 1 else 2 / (1 + e)
        ref = 1 - 2 * mpmath.ellipe(m) / mpmath.ellipk(m) if e < 1 else e - (1 + e) * mpmath.ellipe(m) / mpmath.ellipk(m)
        assert abs(float(a_text) / float(ref) - 1) < 2e-15 + 5e-16 / abs(float(ref))  # 15 printed decimals


def _last_number(pattern: str, out: str) -> float:
    found = re.findall(pattern, out, flags=re.M)
    assert found, f"{pattern!r} not in the output:\n{out}"
    return float(found[-1])


def _first_number(pattern: str, out: str) -> float:
    found = re.findall(pattern, out, flags=re.M)
    assert found, f"{pattern!r} not in the output:\n{out}"
    return float(found[0])


@pytest.mark.slow
def test_onset_and_rotating(tmp_path):
    out = run_example("onset_and_rotating.py", tmp_path, timeout=600)
    assert (tmp_path / "onset_and_rotating.png").exists()
    # reference L_c = 3.126862813499139: the README's value, confirmed by the power-series shooting
    # of tests/test_onset.py (a different method); printed to 15 digits, certified to 5e-15
    assert abs(_last_number(r"L_c = (\S+) \(Airy", out) - 3.126862813499139) < 1e-13
    # the straight state's leading eigenvalue changes sign between L = 3.0 and L = 3.3 (L_c = 3.127)
    lead = re.findall(r"L = (\S+): leading eigenvalues of the straight state \['(\S+)'", out)
    assert float(lead[0][1]) <= 0 < float(lead[1][1])
    assert out.count("status CONVERGED") == 2


@pytest.mark.slow
def test_branch_with_fold(tmp_path):
    out = run_example("branch_with_fold.py", tmp_path, timeout=900)
    assert (tmp_path / "branch_with_fold.png").exists()
    # reference: E/g = 1.069111 at the fold, found by maximising E/g over shooting orbits
    # (tests/test_continuation_waves.py::test_fold_in_pq_5_6_family_in_energy_ratio, docs/bvp.md);
    # 2e-6 is that test's allowance for tol 1e-6
    assert abs(_last_number(r"fold at E/g = (\S+),", out) - 1.069111) < 2e-6


@pytest.mark.slow
def test_scene_animation(tmp_path):
    from PIL import Image

    out = run_example("scene_animation.py", tmp_path, timeout=900)
    with Image.open(tmp_path / "scene_animation.gif") as gif:
        assert gif.n_frames == 40
    # a 24-link helix in flow h = 0.3: the period is P' ~ 17.5 (the chain at L = 11 rho0 is near
    # its long-filament value 17.1, docs/chain.md); 3% covers the finite length
    assert abs(_last_number(r"P' = (\S+) \+-", out) / 17.1 - 1) < 0.03
    assert "FIXED_TIME" in out


@pytest.mark.slow
def test_sweep_resume(tmp_path):
    out = run_example("sweep_resume.py", tmp_path, timeout=900)
    # the point of the example: the points finished before the kill are read back, not recomputed
    killed_with = int(_last_number(r"with (\d+) of 4 points on disk", out))
    assert killed_with >= 2
    assert f"{killed_with} points read back, {4 - killed_with} computed" in out
    assert len(list((tmp_path / "sweep_points").glob("point-*.json"))) == 4


@pytest.mark.slow
def test_work_precision(tmp_path):
    out = run_example("work_precision.py", tmp_path, timeout=600)
    rows = re.findall(r"^\s+(\de-0\d)\s+(\S+)\s+(\d+)\s+(\S+)$", out, flags=re.M)
    assert len(rows) == 6
    errors = [float(r[1]) for r in rows]
    # the error against 30-digit mpmath falls with tol: below tol itself at every setting
    # (solve_bvp's tol bounds the collocation residual; alpha's error is smaller, docs/bvp.md)
    assert all(err < float(r[0]) for err, r in zip(errors, rows))
    assert errors[-1] < 1e-9


@pytest.mark.slow  # ~3 s of CPU (a subprocess with a BVP solve): kept out of the default run's budget
def test_units_microtubule(tmp_path):
    out = run_example("units_microtubule.py", tmp_path, timeout=300)
    # rho0 = (C / f_k)^(1/3) = 22^(1/3) um by hand; printed to 3 decimals
    assert abs(_first_number(r"^rho0 = (\S+) um", out) - 22 ** (1 / 3)) < 6e-4
    # L_c in um = L_c rho0 (the README's L_c), printed to 3 decimals
    assert abs(_last_number(r"L_c = \S+ rho0 = (\S+) um", out) - 3.126862813499139 * 22 ** (1 / 3)) < 6e-4
    # times scale with the viscosity: 10x eta gives exactly 10x the period (to the 4 printed digits)
    periods = [float(p) for p in re.findall(r"period P = (\S+) s", out)]
    assert math.isclose(periods[1], 10 * periods[0], rel_tol=1e-3)
