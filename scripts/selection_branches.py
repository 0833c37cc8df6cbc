"""The further eigenvalues R_k of the tether half-line problem against the further branches of
the finite filament (docs/selection.md, table "the discrete set").

For k = 1..4: the finite filament's k-th planar branch (planar_branch(L_end, root=k), tol 1e-7)
is continued to L_end = 40; its state on sigma in [0, 12] seeds the tether problem (k >= 3; k = 1, 2
also converge from the crude spiral guess, R_guess 2.72 and 4.9), which is then continued in the
truncation length S = 12, 20, ..., 60.  Printed: R_k(S), the finite filament's P'(L_end)/2 pi and
Rc_mid(L_end), and the far-field spectrum at R_k.

    PYTHONPATH=$PWD python3 scripts/selection_branches.py     (a few minutes)
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from wavefamily.filament import RotatingOptions  # noqa: E402
from wavefamily.filament.continuation import planar_branch  # noqa: E402
from wavefamily.selection import spatial_eigenvalues, tether_convergence, tether_problem  # noqa: E402

S_LIST = (20.0, 30.0, 40.0, 50.0, 60.0)


def main(L_end: float = 40.0) -> None:
    t0 = time.time()
    for k in (1, 2, 3, 4):
        br = planar_branch(L_end, RotatingOptions(tol=1e-7), root=k)
        st = br.points[-1]
        R_fil = st.period / (2 * math.pi)
        if k <= 2:
            first = tether_problem(12.0, (2.72, 4.9)[k - 1])
        else:
            L = st.L
            first = tether_problem(12.0, R_fil, guess=lambda x, st=st, L=L: st.state(np.asarray(x) * 12.0 / L))
        res = tether_convergence(S_LIST, guess=first)
        line = "  ".join(f"S={r.S:.0f}: {r.R:.12f}" for r in res)
        print(f"k = {k}: finite filament L = {st.L:.1f}: P'/2pi = {R_fil:.9f}, Rc_mid = {st.Rc_mid:.6f}")
        print(f"        tether problem: S=12: {first.R:.12f}  {line}")
        print(f"        far-field spectrum at R_{k}: {np.round(spatial_eigenvalues(res[-1].R), 5)}", flush=True)
    print(f"{time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
