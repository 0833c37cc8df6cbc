"""Regenerate tests/data/selection_helix.json: the helical branch of the full finite filament at
the paper's chain lengths, L = 64 / 10^(1/3) = 29.706 and 128 / 10^(1/3) = 59.412 (rho0 =
10^(1/3) links), continued in h at fixed L from the planar spiral
(wavefamily.filament.continuation.helix_branch, Eq. R3, solve_bvp tol 1e-7, steps <= 0.05 in h),
then landed exactly on h = 0.05, 0.10, ..., 0.70.  Stored per (L, h): Omega, P', Rc_mid,
alpha_mid; for the comparison with the reduced helical tether problem (wavefamily.selection.helix).

    PYTHONPATH=$PWD python3 scripts/make_selection_helix_reference.py    (several minutes)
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
from wavefamily.filament.continuation import _land, helix_branch  # noqa: E402
from wavefamily.filament.rotating import SPATIAL, rotating_filament  # noqa: E402

OUT = ROOT / "tests" / "data" / "selection_helix.json"
H = [round(0.05 * k, 2) for k in range(1, 15)]


def main() -> None:
    t0 = time.time()
    opts = RotatingOptions(tol=1e-7)
    rows = []
    for links in (64, 128):
        L = links / 10 ** (1 / 3)
        base = rotating_filament(L, options=opts)
        br = helix_branch(base, 0.72, opts)
        lam = br.lam
        for h in H:
            i = int(np.argmin(np.abs(lam - h)))
            j = i - 1 if i > 0 else 1
            r = _land("h", br.points[j], br.points[i], h, SPATIAL, {"L": L}, opts)
            rows.append([links, L, h, r.omega, r.period, r.Rc_mid, r.alpha_mid])
            print(f"links {links} L {L:.3f} h {h:.2f}: Omega {r.omega:.10f} P' {r.period:.8f} Rc_mid {r.Rc_mid:.8f} "
                  f"alpha_mid {r.alpha_mid:.6f}", flush=True)
    OUT.write_text(json.dumps({
        "provenance": ("scripts/make_selection_helix_reference.py: full finite filament, Eq. R3, helix_branch in h "
                       "at fixed L (tol 1e-7), landed on each h; columns links, L, h, omega, period, Rc_mid, alpha_mid"),
        "columns": ["links", "L", "h", "omega", "period", "Rc_mid", "alpha_mid"], "rows": rows,
        "seconds": time.time() - t0}, indent=1))
    print(f"wrote {OUT} in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
