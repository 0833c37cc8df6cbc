"""The control orbits of the nearly-flat study, stored in the wall study (issue 10 (d)).

    PYTHONPATH=$PWD python3 scripts/wall_controls.py [--links 64] [--from-commit 19a7f5d] [--out out/wall_controls]
        [--commit]

The controls of :func:`wavefamily.dynamics.nearly_flat.control_orbits` are orbits at fixed h
(:data:`wavefamily.dynamics.nearly_flat.CONTROL_H`: the flattened helix at 0.36, the flat wave at
0.38, the flattened helix at 0.409 -- states inside the sweeps' range that the sweeps called
stationary).  The study's branches keep the state of their last (and last stable) point only, and
the down branch now ends at h = 0.02, so the states at the controls' h are shot here: the start is
the flow-map state that the study of commit --from-commit stored at that h (its branch end then),
shot again by the current :func:`wavefamily.orbits.shoot` at the same h and M (residual to 1e-9,
the undeflated multipliers, the trivial one checked to 1e-6).  With --commit they are written into
``wavefamily/orbits/wall_study_N{links}.json`` as ``summary["controls"]`` (re-sealed; the branches
unchanged) with their provenance.  Each solve is a memo in OUT (a kill loses at most one solve).
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from wavefamily import store
from wavefamily.dynamics.nearly_flat import CONTROL_H
from wavefamily.orbits import wall
from wavefamily.orbits.chain import ChainSystem
from wavefamily.orbits.core import OrbitOptions, shoot

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--links", type=int, default=64)
    ap.add_argument("--from-commit", default="19a7f5d")
    ap.add_argument("--out", default="out/wall_controls")
    ap.add_argument("--commit", action="store_true")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    rel = f"wavefamily/orbits/{wall.STUDY_FILE.format(links=a.links)}"
    old = json.loads(subprocess.run(["git", "show", f"{a.from_commit}:{rel}"], cwd=ROOT, check=True,
                                    capture_output=True, text=True).stdout)["summary"]
    memo = store.Memo(Path(a.out) / f"N{a.links}", store.fingerprint(*wall.SOLVER_MODULES))
    opts = OrbitOptions(max_newton=8)
    controls = {}
    for name, h in CONTROL_H.items():
        b = old["branches"].get(name)
        if b is None or not b.get("last_vector") or abs(b["points"][-1]["h"] - h) > 1e-9:
            print(f"{name}: no stored state at h = {h} in {a.from_commit}", file=sys.stderr)
            continue
        p = b["points"][-1]
        key = {"what": "control", "links": a.links, "branch": name, "h": h, "steps": p["steps"], "T": p["T"],
               "x": wall._digest(b["last_vector"])}

        def fn(p=p, b=b, h=h):
            system = ChainSystem(wall.wall_scene(a.links, p["h"]), p["steps"], kernel="auto")
            om = system.model.omega0
            o = shoot(system, np.asarray(b["last_vector"], float), p["T"], options=opts, raise_on_failure=False,
                      info={"omega0": om})
            return wall.point_record(p["h"], o, om)
        rec = memo(key, fn)
        rec = {k: v for k, v in rec.items() if k not in ("multipliers",)}
        rec["branch"] = name
        rec["source"] = (f"start: the state stored at h = {p['h']:.6g} by the study of commit {a.from_commit} "
                         f"(P' {p['P']:.9g} then); shot again by the current shoot (scripts/wall_controls.py)")
        controls[name] = rec
        print(f"{name} h = {rec['h']:.6g}: {rec['status']}, P' {rec['P']:.9f} (then {p['P']:.9f}), residual "
              f"{rec['residual']:.1e}, trivial error {rec['trivial_error']:.1e}, "
              f"{time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    if a.commit:
        path = ROOT / rel
        committed = store.read_json(path)
        summ = dict(committed["summary"])
        summ["controls"] = controls
        store.write_json(path, {**{k: v for k, v in committed.items() if k not in ("summary", "checksum")},
                                "summary": summ,
                                "made_by": committed.get("made_by", "") + "; scripts/wall_controls.py "
                                + " ".join(sys.argv[1:])}, indent=1)
        print(f"committed {path}", file=sys.stderr)


if __name__ == "__main__":
    main()
