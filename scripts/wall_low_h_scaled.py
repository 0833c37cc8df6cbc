"""The 64-link off-plane orbits below h = 0.00625 by a scaled predictor (issue 10, open end 4).

    PYTHONPATH=$PWD python3 scripts/wall_low_h_scaled.py [--low-h-memo DIR] [--out out/wall_low_h_scaled]
        [--max-hours 0.2] [--replay] [--commit]

scripts/wall_low_h_families.py followed the two stable off-plane families A (out of plane) and B (flat) down to
h = 0.00625; below it its secant predictor and bisection landed on the planar orbit of the wall plane (x_rms 2e-7
instead of the ~1.9 h^2 = 7e-5 of the families).  Here each family is continued from its lowest off-plane point
(h = 0.00625, the memo of that run, ``--low-h-memo``) by natural steps with a **scaled predictor**: the beads'
wall-normal coordinate x of the previous orbit multiplied by (h / h_prev)^2 (the families' x_rms ~ h^2 law), the
other coordinates kept, a full SBDF2 state made from those positions (``ChainSystem.start_vector``), then
:func:`wavefamily.orbits.shoot` to residual 1e-11 (tighter than the default 1e-9: the off-plane and the planar
orbit are ~x_rms apart).  A point is **off-plane** when its x_rms is within a factor 2 of the h^2 law fitted at
0.00625 (the planar orbit's is 1e-7 .. 1e-6 there).  Every shot is a memo (wavefamily.store) in OUT/N64/; --commit
writes ``summary["low_h_scaled"]`` into wavefamily/orbits/wall_study_N64.json with provenance.
"""

from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import wall_low_h_families as fam  # noqa: E402  (the shot memo, the system, the wall distance: one mechanism)

from wavefamily import store  # noqa: E402
from wavefamily._validate import Budget, BudgetExceeded  # noqa: E402
from wavefamily.orbits import wall  # noqa: E402
from wavefamily.orbits.core import OrbitOptions  # noqa: E402

H0 = 0.00625
GRID = (0.006, 0.005, 0.004, 0.003, 0.002, 0.001)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--low-h-memo", default="/work/scratch/walls_out_0.7.0/wall_low_h_families/N64")
    ap.add_argument("--out", default="out/wall_low_h_scaled")
    ap.add_argument("--max-hours", type=float, default=0.2)
    ap.add_argument("--replay", action="store_true")
    ap.add_argument("--commit", action="store_true")
    a = ap.parse_args(argv)
    starts = {}
    for f in glob.glob(str(Path(a.low_h_memo) / "memo-*.json")):
        rec = store.read_json(f)
        v = rec.get("value") if rec else None
        if isinstance(v, dict) and "x_rms" in v and abs(v["h"] - H0) < 1e-12 and fam.ok(v):
            starts[rec["key"]["family"]] = v
    if set(starts) != {"A", "B"}:
        raise SystemExit(f"{a.low_h_memo}: no off-plane A and B orbits at h = {H0}")
    memo = store.Memo(Path(a.out) / "N64", store.fingerprint(*wall.SOLVER_MODULES))
    budget = Budget(max_seconds=a.max_hours * 3600, unit="shots").start()
    opts = OrbitOptions(max_newton=15, tol=1e-11, n_multipliers=8, max_flow_maps=1500)
    out = {}
    for f, s0 in sorted(starts.items()):
        c = s0["x_rms"] / H0 ** 2  # the h^2 law's constant at the start
        pts = [dict({k: v for k, v in s0.items() if k != "vector"}, x_rms_law=c * H0 ** 2, off_plane=True)]
        h_prev, x_prev, T_prev = H0, np.asarray(s0["vector"], float), s0["T"]
        for h in GRID:
            sp = fam.system(h_prev)
            r = np.asarray(sp.physical(x_prev), float).copy()
            r[:, 0] *= (h / h_prev) ** 2
            xg = fam.system(h).start_vector(r, T_prev / fam.M)
            try:
                rec = fam.shot(memo, budget, f + "_scaled", h, xg, T_prev, opts, a.replay)
            except BudgetExceeded as exc:
                fam.say(f"budget: {exc}")
                break
            law = c * h * h
            off = bool(fam.ok(rec) and 0.5 * law <= rec["x_rms"] <= 2 * law)
            fam.say(f"  {f} h = {h}: {rec['status']} res {rec['residual']:.1e} triv {rec['trivial_error']:.1e} x_rms "
                    f"{rec['x_rms']:.3e} (law {law:.3e}) {'off-plane' if off else 'NOT off-plane'} mu "
                    + ", ".join(f"{complex(*q):.6f}" for q in rec["mu"][:2]))
            pts.append(dict({k: v for k, v in rec.items() if k != "vector"}, x_rms_law=law, off_plane=off))
            if not off:
                break
            h_prev, x_prev, T_prev = h, np.asarray(rec["vector"], float), rec["T"]
        out[f] = pts
    res = {"fingerprint": memo.fingerprint, "links": 64, "steps": fam.M, "h_start": H0, "grid": list(GRID),
           "tol": opts.tol, "families": out, "start_memo": a.low_h_memo,
           "lowest_off_plane": {f: min(q["h"] for q in v if q["off_plane"]) for f, v in out.items()},
           "made_by": "scripts/wall_low_h_scaled.py " + " ".join(sys.argv[1:]), "created": store.utc_now()}
    Path(a.out).mkdir(parents=True, exist_ok=True)
    store.write_json(Path(a.out) / "low_h_scaled_N64.json", res, indent=1)
    if a.commit:
        path = Path(wall.__file__).parent / wall.STUDY_FILE.format(links=64)
        committed = store.read_json(path)
        s = dict(committed["summary"], low_h_scaled=res)
        store.write_json(path, {**{k: v for k, v in committed.items() if k not in ("summary", "checksum")},
                                "summary": s, "made_by": committed.get("made_by", "")
                                + "; scripts/wall_low_h_scaled.py " + " ".join(sys.argv[1:])}, indent=1)
        fam.say(f"committed {path}")


if __name__ == "__main__":
    main()
