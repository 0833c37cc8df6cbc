"""How much the free end's drag (half, as the trapezoid lumps it, or full, like every bead) moves
Rc', P', alpha and the wall transitions of the bead chain.  The paper does not state its choice;
the package's default (and every committed figure) is "half".

    PYTHONPATH=$PWD python3 scripts/end_drag_study.py            # ~5-10 min on one loaded core
    PYTHONPATH=$PWD python3 scripts/end_drag_study.py --part free

Part "free": 64 and 128 links, h = 0 and 0.3 (3-D, no wall), SBDF2 dt = 0.02, steady to rtol 1e-4.
Part "wall": 64 links with the wall, h swept up then down over WALL_UP (each run from the previous state),
SBDF2 dt = 0.05, rtol 1e-3, t_max 1500 (the quick figure's resolution); a transition is where the
flatness x_rms / y_rms crosses 0.3 (as in Fig. WallPeriodVSh).  Output: scripts/end_drag_study.out.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from wavefamily.chain.studies import StudySettings, chain_scene, h_sweep
from wavefamily.chain.simulate import simulate


def free():
    lines = ["| links | h | Rc' half | Rc' full | rel. change | P' half | P' full | rel. change | alpha half | alpha full |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for N in (64, 128):
        for h in (0.0, 0.3):
            res = {}
            for drag in ("half", "full"):
                st = StudySettings(end_drag=drag)
                res[drag] = simulate(chain_scene(links=N, h=h, settings=st))
            a, b = res["half"], res["full"]
            lines.append(f"| {N} | {h:g} | {a.Rc_mid:.6f} | {b.Rc_mid:.6f} | {b.Rc_mid / a.Rc_mid - 1:+.2e} | "
                         f"{a.period:.6f} | {b.period:.6f} | {b.period / a.period - 1:+.2e} | {a.alpha:.5f} | {b.alpha:.5f} |")
            print(lines[-1], flush=True)
    return lines


def _f(x):
    return "None" if x is None else f"{x:.5f}"


def _crossings(hs, flat, level=0.3):
    out = []
    for i in range(len(hs) - 1):
        if (flat[i] - level) * (flat[i + 1] - level) < 0:
            out.append((hs[i], hs[i + 1]))
    return out


WALL_UP = [0.30, 0.34, 0.36, 0.37, 0.38, 0.39, 0.40, 0.42, 0.44]


def wall(links=64, drags=("half", "full")):
    up = WALL_UP
    hs = up + up[-2::-1]
    lines = []
    for drag in drags:
        st = StudySettings(dt=0.05, t_max=1500.0, rtol=1e-3, end_drag=drag)
        t0 = time.perf_counter()
        pts = h_sweep(hs, links=links, wall=True, continuation=True, settings=st)
        flat = [p["extent"][0] / p["extent"][1] if p["extent"] is not None else float("nan") for p in pts]
        n = len(up)
        lines.append(f"end_drag = {drag} ({links} links, {time.perf_counter() - t0:.0f} s):")
        lines.append("  h      up: flat   P'        status    | down: flat   P'        status")
        down = {p["h"]: (f, p) for f, p in zip(flat[n:], pts[n:])}
        for f, p in zip(flat[:n], pts[:n]):
            d = down.get(p["h"])
            ds = f"{d[0]:.3f}  {_f(d[1]['period'])}  {d[1]['status']}" if d else "(top)"
            lines.append(f"  {p['h']:.2f}  {f:.3f}  {_f(p['period'])}  {p['status']:9s} | {ds}")
        lines.append(f"  up-sweep crossings of flatness 0.3: {_crossings(up, flat[:n])}")
        dn_h = list(reversed(up[:-1]))
        lines.append(f"  down-sweep crossings: {_crossings(dn_h, flat[n:])}")
        print("\n".join(lines[-(n + 4):]), flush=True)
    return lines


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--part", choices=("free", "wall", "all"), default="all")
    ap.add_argument("--out", default="scripts/end_drag_study.out")
    ap.add_argument("--drag", choices=("half", "full", "both"), default="both", help="wall part: which drag(s)")
    a = ap.parse_args()
    out = []
    if a.part in ("free", "all"):
        out += free()
    if a.part in ("wall", "all"):
        out += wall(drags=("half", "full") if a.drag == "both" else (a.drag,))
    with open(a.out, "w") as fh:
        fh.write("\n".join(out) + "\n")
