"""What are the wall scene's nearly flat states at 0.415 <= h <= 0.45 (issue 10 part, issue 11 part)?

    OMP_NUM_THREADS=1 WAVEFAMILY_CHAIN_KERNEL=c PYTHONPATH=$PWD nice -n 10 \\
        python3 scripts/wall_nearly_flat.py [--links 64] [--h 0.42 0.45 0.415 0.43 0.41] [--out out/nearly_flat]
        [--stages series sim orbit on_orbit lyapunov flat] [--t-long 6000] [--replay] [--commit]

Per h, :func:`wavefamily.dynamics.nearly_flat.run_point` (every stage a memo in OUT/N{links}/memo, keyed by
the solvers' source fingerprint: a kill loses at most the stage in progress; a rerun resumes), then
:func:`summary_of` (the approach fit, the rate check against the multipliers, the Lyapunov exponents, the
window tests, the verdict).  Writes OUT/N{links}/nearly_flat.json (sealed; all summaries so far) after every h.

--replay: only the stored stages (nothing computed).  --commit: also write the summaries (with the solvers'
fingerprint and the command) to wavefamily/dynamics/nearly_flat_N{links}.json, which the figure
``wall_nearly_flat`` reads at the quick level; a committed file of the same solver fingerprint is merged
(this run's h replace its points, the others are kept: runs with other settings per h, e.g. a shorter
t_long at one h, are committed one after the other).
"""

import argparse
import json
import math
import sys
import time
from pathlib import Path

from wavefamily import store
from wavefamily.dynamics import nearly_flat as nf

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--links", type=int, default=64)
    ap.add_argument("--h", type=float, nargs="+", default=[0.42, 0.45, 0.415, 0.43, 0.41])
    ap.add_argument("--out", default="out/nearly_flat")
    ap.add_argument("--stages", nargs="+", default=["series", "sim", "orbit", "on_orbit", "lyapunov", "flat"])
    ap.add_argument("--t-long", type=float, default=nf.SWEEP["t_max"])
    ap.add_argument("--t-flat", type=float, default=3000.0)
    ap.add_argument("--lyap-t", type=float, default=2000.0)
    ap.add_argument("--max-seconds", type=float, default=3600.0, help="budget of each stage (s)")
    ap.add_argument("--replay", action="store_true")
    ap.add_argument("--commit", action="store_true")
    a = ap.parse_args(argv)
    out = Path(a.out) / f"N{a.links}"
    memo = nf.study_memo(out / "memo")
    t0 = time.perf_counter()

    def say(m):
        print(f"[{time.perf_counter() - t0:7.0f} s] {m}", file=sys.stderr, flush=True)

    def replay_memo(key, fn):
        rec = store.read_json(memo.path(key), expect={"key": key, "fingerprint": memo.fingerprint}, warn=False)
        if rec is None:
            raise KeyError("not stored")
        return rec["value"]

    summaries = []
    for h in a.h:
        if a.replay:
            pt = {"links": a.links, "h": h}
            for n in range(len(a.stages), 0, -1):  # the stored stages: drop the last until all are found
                try:
                    pt = nf.run_point(a.links, h, memo=replay_memo, stages=tuple(a.stages[:n]), t_long=a.t_long,
                                      t_flat=a.t_flat, lyap_t=a.lyap_t)
                    break
                except KeyError:
                    pass
        else:
            pt = nf.run_point(a.links, h, memo=memo, stages=tuple(a.stages), t_long=a.t_long, t_flat=a.t_flat,
                              lyap_t=a.lyap_t, max_seconds=a.max_seconds, progress=say)
        s = nf.summary_of(pt)
        summaries.append(s)
        v = s["verdict"]
        say(f"h = {h}: {v['verdict']}: " + "; ".join(v["reasons"]))
        for k in ("approach", "rate_check", "orbit", "lyapunov", "sim", "on_orbit", "window_emulation", "flat_start"):
            if k in s:
                say(f"   {k}: " + json.dumps({kk: vv for kk, vv in s[k].items() if kk not in ("mu",)}, default=str))
        store.write_json(out / "nearly_flat.json", {"links": a.links, "points": summaries,
                                                    "solver_fingerprint": memo.fingerprint}, indent=1)
    controls = nf.control_orbits(a.links)  # the window test emulated on the committed branch ends
    for c in controls:
        say(f"control {c['branch']} h = {c['h']:.6g}: Rc' {c['Rc_min']:.3g} .. {c['Rc_max']:.3g}, window test on the "
            f"exact orbit: median change {c['median_Rc_change']:.2g}, pass fraction {c['pass_fraction']:.2f}")
    if a.commit:
        path = ROOT / "wavefamily" / "dynamics" / f"nearly_flat_N{a.links}.json"
        old = store.read_json(path, warn=False)
        made = list((old or {}).get("runs", []))
        if old is not None and old.get("solver_fingerprint") == memo.fingerprint:  # merge: this run's h replace
            mine = {s_["h"] for s_ in summaries}
            summaries = sorted([q for q in old["points"] if q["h"] not in mine] + summaries, key=lambda q: q["h"])
        else:
            made = []
        made.append({"made_by": "scripts/wall_nearly_flat.py " + " ".join(sys.argv[1:]), "h": a.h})
        store.write_json(path, {"kind": "nearly_flat_study", "links": a.links, "points": summaries, "runs": made,
                                "controls": controls,
                                "solver_fingerprint": memo.fingerprint, "created": store.utc_now(),
                                "made_by": "scripts/wall_nearly_flat.py " + " ".join(sys.argv[1:]),
                                "environment": store.environment()}, indent=None)
        say(f"committed {path}")
    print(nf.markdown_table(summaries))
    print()
    print(nf.markdown_window_table(summaries, controls))
    print(json.dumps([{"h": s["h"], "verdict": s["verdict"]["verdict"]} for s in summaries], default=str))


if __name__ == "__main__":
    main()
