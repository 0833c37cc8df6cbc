"""The wheel installs and runs without the source tree (slow: it builds and installs).

``python -m build`` makes a wheel and an sdist from this checkout; the wheel is installed into a
fresh virtual environment (``--system-site-packages`` only so that numpy, scipy, ... are not
downloaded again: the package itself comes from the wheel, which the test checks), and from an
empty temporary folder -- no checkout on ``sys.path`` -- it imports the package, runs quick tests
copied out of ``tests/`` against the installed copy and runs CLI commands through the installed
``wavefamily`` entry point.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tarfile
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
QUICK_TESTS = ["test_units.py", "test_validate.py"]  # seconds, no data files, no figures


def _run(cmd, cwd, timeout, env=None):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    assert proc.returncode == 0, f"{cmd} exited {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    pytest.importorskip("build")
    out = tmp_path_factory.mktemp("dist")
    src = tmp_path_factory.mktemp("src") / "wavefamily"
    # build from a clean copy of the tracked tree (git archive would need git; this ignores caches)
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".git", "__pycache__", "*.egg-info", "build",
                                                           "_build", "_generated", "paper_figures", ".venv"))
    _run([sys.executable, "-m", "build", "--outdir", out, src], cwd=src, timeout=900)
    wheels, sdists = list(out.glob("*.whl")), list(out.glob("*.tar.gz"))
    assert len(wheels) == 1 and len(sdists) == 1
    return wheels[0], sdists[0]


@pytest.mark.slow
def test_wheel_and_sdist_contents(dist):
    import wavefamily

    wheel, sdist = dist
    assert wheel.name == f"wavefamily-{wavefamily.__version__}-py3-none-any.whl"
    names = zipfile.ZipFile(wheel).namelist()
    # the package, its PEP 561 marker and entry point; no tests, docs or data of the checkout
    assert "wavefamily/py.typed" in names
    assert "wavefamily/cli.py" in names and "wavefamily/chain/simulate.py" in names
    # the committed data the figures read at the quick level, so that reproduce runs from a wheel
    for data in ("wavefamily/orbits/wall_study_N64.json", "wavefamily/orbits/wall_study_N128.json",
                 "wavefamily/dynamics/nearly_flat_N64.json", "wavefamily/figures/forest_hydro_alpha.out",
                 "wavefamily/chain/_sbdf2_kernel.c"):
        assert data in names, f"{data} missing from the wheel"
    assert not [n for n in names if n.startswith(("tests/", "docs/", "paper_figures/", "examples/"))]
    entry = [n for n in names if n.endswith("entry_points.txt")][0]
    assert "wavefamily = wavefamily.cli:main" in zipfile.ZipFile(wheel).read(entry).decode()
    with tarfile.open(sdist) as tar:
        members = {m.split("/", 1)[1] for m in tar.getnames() if "/" in m}
    for needed in ("pyproject.toml", "README.md", "CHANGELOG.md", "docs/conf.py", "examples/alpha_curve.py",
                   "tests/test_units.py", "tests/data/alpha_reference.json", "wavefamily/py.typed"):
        assert needed in members, f"{needed} missing from the sdist"


@pytest.mark.slow
def test_wheel_installs_and_runs_without_the_source_tree(dist, tmp_path):
    wheel, _ = dist
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(system_site_packages=True, with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    _run([py, "-m", "pip", "install", "-q", "--no-build-isolation", wheel], cwd=tmp_path, timeout=600)
    work = tmp_path / "empty"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["MPLBACKEND"] = "Agg"
    # imported from the venv, not from this checkout (nor from any editable install)
    where = _run([py, "-c", "import wavefamily, sys; print(wavefamily.__file__); print(wavefamily.__version__)"],
                 cwd=work, timeout=120, env=env).split()
    assert Path(where[0]).resolve().is_relative_to(env_dir.resolve()), where
    import wavefamily

    assert where[1] == wavefamily.__version__
    # the installed entry point
    exe = env_dir / "bin" / "wavefamily"
    assert _run([exe, "--version"], cwd=work, timeout=60, env=env).strip() == wavefamily.__version__
    onset = json.loads(_run([exe, "onset", "--json"], cwd=work, timeout=300, env=env))
    # the README's L_c (Airy determinant and collocation agree to 3e-12)
    assert abs(onset["L_c"] - 3.126862813499139) < 1e-12
    # quick tests, copied out of the checkout, against the installed package
    tests = work / "tests"
    tests.mkdir()
    for name in ["conftest.py"] + QUICK_TESTS:
        shutil.copy(ROOT / "tests" / name, tests / name)
    out = _run([py, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"], cwd=work, timeout=600, env=env)
    assert " passed" in out and "failed" not in out
