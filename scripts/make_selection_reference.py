"""Regenerate tests/data/selection_branch.json: the primary planar branch of the finite filament
(h = 0) on a uniform grid L = 15, 15.25, ..., 60, computed by the full finite-filament BVP
(wavefamily.filament.rotating_filament, Eq. R2, tol 1e-8, each L one solve from its neighbour
at L - 0.25), for the checks of the reduced (half-line) model of wavefamily.selection.

Stored per L: Omega, P' = 2 pi/|Omega|, Rc_mid (1/|kappa(L/2)|), n_nodes.  Accuracy (docs/filament.md,
work-precision table): tol 1e-8 gives Omega and Rc_mid to ~1e-11 relative.  A spot check at
tol 1e-9 (one solve from the tol-1e-8 state; stored as `check`) bounds the actual error at
L = 20, 40, 60 (a check that fails is stored with its status).  (tol 1e-10 at L = 40 needed more
than 100 000 nodes; 1e-9 is 10x tighter than the data, enough to bound their error.)

    PYTHONPATH=$PWD python3 scripts/make_selection_reference.py               (sweep + checks, ~15 min)
    PYTHONPATH=$PWD python3 scripts/make_selection_reference.py --checks-only (redo the checks only)
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from wavefamily.filament import RotatingOptions  # noqa: E402
from wavefamily.filament.rotating import rotating_filament  # noqa: E402

OUT = ROOT / "tests" / "data" / "selection_branch.json"


def _write(rows, check, t0):
    OUT.write_text(json.dumps({
        "provenance": ("scripts/make_selection_reference.py: wavefamily.filament.rotating_filament (full "
                       "finite-filament BVP, Eq. R2, solve_bvp tol 1e-8), h = 0, primary branch, each L "
                       "one solve from L - 0.25; columns L, omega, period, Rc_mid, n_nodes; check: at L = 20, "
                       "40, 60 the tol-1e-8 state recomputed from onset (must reproduce the row) and one "
                       "tol-1e-9 solve from it"),
        "columns": ["L", "omega", "period", "Rc_mid", "n_nodes"],
        "rows": rows, "check": check, "seconds": time.time() - t0,
    }, indent=1))


def _checks(rows):
    opts = RotatingOptions(tol=1e-8)
    fine = RotatingOptions(tol=1e-9)
    by_L = {r[0]: r for r in rows}
    check = []
    for L in (20.0, 40.0, 60.0):
        base = rotating_filament(L, options=opts)
        s_ref = rotating_filament(L, options=fine, guess=base, raise_on_failure=False)
        c = {"L": L, "status": s_ref.status.name, "reproduced_rel_omega": abs(base.omega / by_L[L][1] - 1)}
        if s_ref.ok:
            c.update({"omega_tol1e-9": s_ref.omega, "Rc_mid_tol1e-9": s_ref.Rc_mid,
                      "rel_err_omega": abs(by_L[L][1] / s_ref.omega - 1),
                      "rel_err_Rc_mid": abs(by_L[L][3] / s_ref.Rc_mid - 1)})
        check.append(c)
        print(c, flush=True)
    return check


def main() -> None:
    t0 = time.time()
    if "--checks-only" in sys.argv:
        rows = json.loads(OUT.read_text())["rows"]
        _write(rows, _checks(rows), t0)
        print(f"rewrote {OUT} (checks) in {time.time() - t0:.0f} s")
        return
    opts = RotatingOptions(tol=1e-8)
    grid = np.round(np.arange(15.0, 60.0 + 1e-9, 0.25), 10)
    s = rotating_filament(float(grid[0]), options=opts)
    rows = []
    for L in grid:
        s = rotating_filament(float(L), options=opts, guess=s)
        rows.append([float(L), s.omega, s.period, s.Rc_mid, s.n_nodes])
        print(f"L = {L:6.2f}  Omega = {s.omega:.15f}  Rc_mid = {s.Rc_mid:.12f}  nodes {s.n_nodes}", flush=True)
    _write(rows, [], t0)  # the sweep is kept even if a check fails
    _write(rows, _checks(rows), t0)
    print(f"wrote {OUT} in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
