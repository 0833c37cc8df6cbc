"""Type hints: the public API as a user's type checker sees it, and the package's own modules.

Skipped where mypy is not installed (``pip install -e '.[typecheck]'``); run by ``.ci/run``.
Both are slow-marked (a cold mypy run is ~30 s of CPU here).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# What a user writes: every public entry point with the types its docstring promises.  mypy must
# accept it with no error (the package's bodies are not checked here: --follow-imports=silent).
USAGE = '''
import numpy as np
import wavefamily as wf
from wavefamily.filament import OnsetResult

a: float = wf.alpha(0.3)                        # a float for a float
arr: np.ndarray = wf.alpha(np.array([0.3, 2.0]))  # an array for an array
e: float = wf.energy_ratio(0.385, "rotating")
P: float = wf.helix_period(2.0, 0.3)
L_c: float = wf.critical_length()
full: OnsetResult = wf.critical_length(full_result=True)
bracket: float = full.error_bound
r = wf.rotating_filament(20.0, h=0.3, progress="stderr", max_seconds=60.0)
omega: float = r.omega
s = wf.solve_wave("librating", energy_ratio=0.3, progress=print)
br = wf.trace_alpha_branch("rotating", 1.001, 100.0, progress=lambda line: None)
scene = wf.paper_scene(links=16, h=0.3)
res = wf.simulate(scene, max_seconds=10.0, progress="stderr")
orbit = wf.periodic_orbit(scene, start=res.final_state)
try:
    wf.solve_wave("librating", alpha=0.95)
except wf.SolverError as exc:
    failed = exc.result
'''

# Errors mypy reports today in each module of the package (default settings, pyproject's
# [tool.mypy]).  They are in function bodies (untyped empty containers, numpy unions); a module
# may only get better: the test fails if any count grows, and asks for the number to be lowered
# when it falls.  (Measured with mypy on 2026-12-16 on the merged 0.3.0 tree, by the loop of
# test_package_type_errors_do_not_grow over `mypy -p wavefamily`; re-measured on the merged 0.4.0
# tree: 186 errors in 43 files, 5 fewer than 0.3.0's 191; chain/cli.py, chain/collective.py and
# chain/forest.py joined with 3, 1 and 4 Optional-field errors of the forest merge; on the merged
# 0.5.0 tree: 183 errors in 43 files, wall_multipliers.py down from 4 to 1.  Re-measured on the merged 0.6.0
# tree: 180 errors in 42 files, figures/reproduce.py down from 3 to 0; on the merged 0.7.0 tree: 179 in 42,
# figures/helical_branch.py down from 3 to 2; on the merged 0.8.0 tree: 178 in 42, chain/obstacles.py down
# from 22 to 21.)
BASELINE = {
    "wavefamily/_validate.py": 5,
    "wavefamily/bvp/guesses.py": 6,
    "wavefamily/chain/accel.py": 1,
    "wavefamily/chain/cli.py": 3,
    "wavefamily/chain/collective.py": 1,
    "wavefamily/chain/forest.py": 4,
    "wavefamily/chain/model.py": 6,
    "wavefamily/chain/observables.py": 10,
    "wavefamily/chain/obstacles.py": 21,
    "wavefamily/chain/simulate.py": 14,
    "wavefamily/chain/studies.py": 1,
    "wavefamily/chain/sweep.py": 6,
    "wavefamily/cli.py": 3,
    "wavefamily/continuation/core.py": 1,
    "wavefamily/continuation/driver.py": 1,
    "wavefamily/continuation/orbits.py": 1,
    "wavefamily/dynamics/diagnostics.py": 8,
    "wavefamily/dynamics/obstacle_study.py": 3,
    "wavefamily/figures/alpha_vs_e.py": 3,
    "wavefamily/figures/forest_flow.py": 3,
    "wavefamily/figures/helical_branch.py": 2,
    "wavefamily/figures/obstacles_chaos.py": 4,
    "wavefamily/figures/onset.py": 4,
    "wavefamily/figures/r_vs_l.py": 7,
    "wavefamily/figures/rad_curv_vs_h.py": 5,
    "wavefamily/figures/report.py": 3,
    "wavefamily/figures/wall_multipliers.py": 1,
    "wavefamily/figures/wall_period_vs_h.py": 3,
    "wavefamily/figures/wave_shapes.py": 1,
    "wavefamily/figures/work_precision.py": 3,
    "wavefamily/filament/continuation.py": 3,
    "wavefamily/filament/onset.py": 1,
    "wavefamily/filament/rotating.py": 3,
    "wavefamily/filament/stability.py": 1,
    "wavefamily/hydro/filament.py": 4,
    "wavefamily/orbits/chain.py": 5,
    "wavefamily/orbits/core.py": 10,
    "wavefamily/orbits/helical.py": 4,
    "wavefamily/pendulum.py": 1,
    "wavefamily/scene.py": 8,
    "wavefamily/selection/estimate.py": 2,
    "wavefamily/store.py": 2,
}


def _mypy(*args: str, cwd: Path) -> str:
    pytest.importorskip("mypy")
    proc = subprocess.run([sys.executable, "-m", "mypy", "--no-incremental", "--config-file",
                           str(ROOT / "pyproject.toml"), *args], cwd=cwd, capture_output=True, text=True, timeout=900)
    assert proc.returncode in (0, 1), proc.stdout + proc.stderr  # 2: mypy itself failed
    return proc.stdout


@pytest.mark.slow
def test_public_api_type_checks_as_a_user_writes_it(tmp_path):
    (tmp_path / "usage.py").write_text(USAGE)
    examples = sorted(str(p) for p in (ROOT / "examples").glob("*.py"))
    out = _mypy("--follow-imports=silent", str(tmp_path / "usage.py"), *examples, cwd=ROOT)
    assert "Success: no issues found" in out, out


@pytest.mark.slow
def test_package_type_errors_do_not_grow():
    assert (ROOT / "wavefamily" / "py.typed").exists()  # PEP 561: the hints are for users
    out = _mypy("-p", "wavefamily", cwd=ROOT)
    counts: dict[str, int] = {}
    for line in out.splitlines():
        m = re.match(r"(wavefamily/[^:]+\.py):\d+: error:", line)
        if m:
            counts[m.group(1)] = counts.get(m.group(1), 0) + 1
    grown = {f: (n, BASELINE.get(f, 0)) for f, n in counts.items() if n > BASELINE.get(f, 0)}
    assert not grown, f"new mypy errors (now, baseline): {grown}\n{out}"
    fallen = {f: (counts.get(f, 0), n) for f, n in BASELINE.items() if counts.get(f, 0) < n}
    assert not fallen, f"fewer mypy errors than the baseline: lower BASELINE to {fallen}"
