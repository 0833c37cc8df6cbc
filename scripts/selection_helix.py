"""The reduced helical model against the full finite filament (docs/selection.md, Sec. 5).

The helical tether half-line problem (wavefamily.selection.helix, Eq. R3 with the projected
helical far-field conditions) continued in h = 0.05 ... 0.70 from the planar tether solution, on
S = 20 and S = 30 (convergence in the truncation), against the finite filament's helical branch
at 64 and 128 links (tests/data/selection_helix.json, scripts/make_selection_helix_reference.py).

    PYTHONPATH=$PWD python3 scripts/selection_helix.py     (several minutes)
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from wavefamily.selection import helix_tether_branch, tether_problem  # noqa: E402

H = [round(0.05 * k, 2) for k in range(1, 15)]


def main() -> None:
    t0 = time.time()
    ref = json.loads((ROOT / "tests" / "data" / "selection_helix.json").read_text())
    fil = {(int(r[0]), round(r[2], 2)): r for r in ref["rows"]}
    out = {}
    for S in (20.0, 30.0):
        br = helix_tether_branch(H, S, start=tether_problem(S))
        out[S] = {round(r.h, 2): r for r in br if r.ok}
        print(f"S = {S}: {len(out[S])} states, {time.time() - t0:.0f} s", flush=True)
    print("| h | P' reduced (S = 30) | P'(S=30)/P'(S=20) - 1 | P' 64 links | P' 128 links | rel. dev. 128 "
          "| Rc reduced | Rc_mid 64 | Rc_mid 128 | alpha_mid - h (64, 128) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for h in H:
        r30, r20 = out[30.0].get(h), out[20.0].get(h)
        f64, f128 = fil.get((64, h)), fil.get((128, h))
        if r30 is None or f64 is None or f128 is None:
            continue
        rows.append([h, r30.period, r30.Rc, f64[4], f128[4], f64[5], f128[5]])
        print(f"| {h:.2f} | {r30.period:.7f} | {r30.period / r20.period - 1:.1e} | {f64[4]:.7f} | {f128[4]:.7f} | "
              f"{f128[4] / r30.period - 1:.1e} | {r30.Rc:.5f} | {f64[5]:.5f} | {f128[5]:.5f} | "
              f"{f64[6] - h:.1e}, {f128[6] - h:.1e} |", flush=True)
    a = np.array(rows)
    print(f"max |P'_128/P'_reduced - 1| = {np.max(np.abs(a[:, 4] / a[:, 1] - 1)):.2e}, "
          f"max |P'_64/P'_reduced - 1| = {np.max(np.abs(a[:, 3] / a[:, 1] - 1)):.2e}")
    print(f"max |Rc_mid_128/Rc_reduced - 1| = {np.max(np.abs(a[:, 6] / a[:, 2] - 1)):.2e}, "
          f"max |Rc_mid_64/Rc_reduced - 1| = {np.max(np.abs(a[:, 5] / a[:, 2] - 1)):.2e}")
    print(f"{time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
