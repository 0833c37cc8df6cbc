"""The out-of-plane branch near h ~ 0.03 at 64 links (issue 10, the short unstable interval).

    PYTHONPATH=$PWD python3 scripts/wall_low_h.py scan [--links 64] [--h0 0.02] [--h1 0.062] [--dh 0.002]
    PYTHONPATH=$PWD python3 scripts/wall_low_h.py planar H [H ...]
    PYTHONPATH=$PWD python3 scripts/wall_low_h.py fix [--commit]

``scan``: natural-parameter steps in h from the committed down branch's last orbit (h = 0.02,
``wavefamily/orbits/wall_study_N64.json``, its flow-map state and M), each point shot by
:func:`wavefamily.orbits.shoot` from the previous one (secant predictor in (x, T)) with the
**undeflated** Arnoldi multipliers (``shoot``'s: the trivial multiplier is the eigenvalue nearest 1
and is checked to 1e-6), and also the continuation core's deflated ones
(:func:`wavefamily.continuation.orbits.orbit_multipliers`) with their test functions, so that the two
can be compared.  ``planar``: the orbit in the wall plane (x = 0 is invariant: Eq. wallforce vanishes
there, the motor and the flow act in the plane) at each H, shot from the scanned branch orbit nearest H
with its wall-normal components set to 0 (the start is in the plane), with shoot's multipliers: the
transverse (out-of-plane) multiplier says whether the planar orbit is stable.  ``fix``: the committed
down branch's points that are planar orbits (flatness < 1e-5 while the branch's neighbours have
~1e-4 .. 1e-3: the pseudo-arclength corrector jumped onto the planar orbit, whose P' equals the
branch's to 1e-8 there) are removed from it (kept under ``removed_points``); with --commit the planar orbits (``planar``) go
to a branch ``planar_wall`` and the scan's points to ``down_scan``.  Every solve is a memo (wavefamily.store) in OUT/N{links}/: a kill loses at
most the solve in progress.
"""

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from wavefamily import store
from wavefamily.continuation.orbits import orbit_multipliers, test_values
from wavefamily.orbits import wall
from wavefamily.orbits.chain import ChainSystem
from wavefamily.orbits.core import OrbitOptions, shoot

T0 = time.perf_counter()


def say(msg):
    print(f"[{time.perf_counter() - T0:7.0f} s] {msg}", file=sys.stderr, flush=True)


def setup(a):
    study = wall.load_study(a.links)
    down = study["branches"]["down"]
    last = down["points"][-1]
    M = last["steps"]

    def system(h):
        return ChainSystem(wall.wall_scene(a.links, h), M, kernel="auto")

    omega0 = system(last["h"]).model.omega0
    memo = store.Memo(Path(a.out) / f"N{a.links}", store.fingerprint(*wall.SOLVER_MODULES))
    opts = OrbitOptions(max_newton=12, n_multipliers=a.k)
    return down, last, M, system, omega0, memo, opts


def solve(h, x, T, M, system, omega0, memo, opts, links, deflated=True):
    key = {"what": "low_h_point", "links": links, "h": round(float(h), 12), "steps": M, "k": opts.n_multipliers,
           "x": wall._digest(x), "T": float(T)}

    def fn():
        sysh = system(h)
        o = shoot(sysh, np.asarray(x, float), float(T), options=opts, raise_on_failure=False,
                  info={"omega0": omega0})
        rec = wall.point_record(h, o, omega0)
        if deflated and o.status.code in ("converged", "trivial_multiplier_off"):
            mu_d, terr_d, _ = orbit_multipliers(sysh, o.vector, o.info["T_shoot"], opts, trivial="rayleigh")
            rec["deflated_mu"] = [[float(m.real), float(m.imag)] for m in mu_d]
            rec["deflated_trivial_error"] = float(terr_d)
            rec["deflated_tests"] = test_values(mu_d)
        return rec
    return memo(key, fn)


def mu_plus(rec):
    """The real positive non-trivial multiplier nearest +1 (shoot's undeflated set, trivial removed)."""
    mu = np.array([complex(a, b) for a, b in rec["mu"]])
    g, m = wall.critical_value(mu, "branch_point")
    return g, m


def scan(a):
    down, last, M, system, omega0, memo, opts = setup(a)
    x, T = np.asarray(down["last_vector"], float), last["T"]
    hs = np.round(np.arange(a.h0, a.h1 + 1e-12, a.dh), 12)
    prev = None
    out = []
    for h in hs:
        if prev is not None and len(out) >= 2:  # secant predictor
            (h1, x1, T1), (h2, x2, T2) = prev
            f = (h - h2) / (h2 - h1)
            xg, Tg = x2 + f * (x2 - x1), T2 + f * (T2 - T1)
        else:
            xg, Tg = x, T
        rec = solve(h, xg, Tg, M, system, omega0, memo, opts, a.links)
        if rec["status"] not in ("converged", "trivial_multiplier_off"):
            say(f"h = {h}: {rec['status']} -- stop")
            break
        xr, Tr = np.asarray(rec["vector"]), rec["T"]
        prev = ((prev[1] if prev else (h, xr, Tr)), (h, xr, Tr))
        out.append(rec)
        g, m = mu_plus(rec)
        say(f"h = {h:.5f}: P' {rec['P']:.8f} res {rec['residual']:.1e} triv {rec['trivial_error']:.1e} "
            f"flat {rec['flatness']:.2e} mu " + ", ".join(f"{complex(*q):.5f}" for q in rec["mu"][:4])
            + f" | deflated " + ", ".join(f"{complex(*q):.5f}" for q in rec.get("deflated_mu", [])[:4])
            + f" tests {rec.get('deflated_tests')} ; mu+ - 1 = {g:.3e}")
    return out


def planar(a):
    import glob

    down, last, M, system, omega0, memo, opts = setup(a)
    recs = [json.load(open(f))["value"] for f in glob.glob(str(Path(a.out) / f"N{a.links}" / "memo-*.json"))]
    recs = [r for r in recs if r.get("what") is None and "vector" in r and r.get("flatness", 1) > 1e-5]
    out = []
    for h in a.bracket:
        near = min(recs, key=lambda r: abs(r["h"] - h))
        sysh = system(h)
        r = np.array(sysh.physical(np.asarray(near["vector"])), dtype=float)
        r[:, 0] = 0.0  # into the wall plane
        x0 = sysh.start_vector(r, near["T"] / M)  # 20 settling steps: still in the plane
        key = {"what": "planar_point", "links": a.links, "h": round(float(h), 12), "steps": M, "from": near["h"]}

        def fn(h=h, x0=x0, near=near, sysh=sysh):
            o = shoot(sysh, x0, near["T"], options=opts, raise_on_failure=False, info={"omega0": omega0})
            rec = wall.point_record(h, o, omega0)
            rec["max_abs_x"] = float(np.max(np.abs(np.asarray(o.state)[:, 0])))
            return rec
        rec = memo(key, fn)
        out.append(rec)
        say(f"planar h = {h:.5f}: {rec['status']} P' {rec['P']:.9f} res {rec['residual']:.1e} triv "
            f"{rec['trivial_error']:.1e} max|x| {rec['max_abs_x']:.1e} mu "
            + ", ".join(f"{complex(*q):.5f}" for q in rec["mu"][:4]))
    return out


def fix(a):
    import glob

    down, last, M, system, omega0, memo, opts = setup(a)
    recs = [json.load(open(f))["value"] for f in glob.glob(str(Path(a.out) / f"N{a.links}" / "memo-*.json"))]
    scan_recs = sorted([r for r in recs if "vector" in r and r.get("flatness", 0) > 1e-5 and "max_abs_x" not in r
                        and abs(r["h"] / a.dh - round(r["h"] / a.dh)) < 1e-6],  # the scan's grid
                       key=lambda r: r["h"])
    planar_recs = sorted([r for r in recs if "max_abs_x" in r and r["status"] == "converged"], key=lambda r: r["h"])
    bad = [i for i, q in enumerate(down["points"]) if q["flatness"] < 1e-5 and q["h"] > last["h"]]
    for i in bad:
        q = down["points"][i]
        say(f"down point {i} at h = {q['h']:.10g}: P' {q['P']:.10f}, flatness {q['flatness']:.1e}, mu {q['mu'][:2]}: "
            f"planar (removed from down; the planar orbit re-shot there is in planar_wall)")
    if not a.commit:
        return
    path = Path(wall.__file__).parent / wall.STUDY_FILE.format(links=a.links)
    committed = store.read_json(path)
    summ = dict(committed["summary"])
    br = dict(summ["branches"])
    keys = ("h", "P", "T", "steps", "stability", "max_mu", "mu", "trivial_error", "residual", "status", "flatness")

    def pt(r):
        q = {k: r[k] for k in keys if k != "max_mu"}
        q["max_mu"] = max(abs(complex(*m)) for m in r["mu"]) if r["mu"] else 0.0
        return q
    d = dict(br["down"])
    d["points"] = [q for i, q in enumerate(d["points"]) if i not in bad]
    d["removed_points"] = [{"index": i, "point": down["points"][i],
                            "why": "the planar orbit in the wall plane (x = 0), not this branch: the corrector "
                                   "jumped (P' equal to the branch's to 1e-8); see planar_wall "
                                   "(scripts/wall_low_h.py fix)"} for i in bad]
    br["down"] = d
    br["planar_wall"] = {"status": "points", "message": "orbits in the wall plane x = 0 (an invariant plane), shot "
                         "from the down branch's orbits with x set to 0 (scripts/wall_low_h.py planar)",
                         "points": [pt(r) for r in planar_recs], "transitions": [], "end": None,
                         "last_vector": None}
    br["down_scan"] = {"status": "points", "message": "the down branch by natural steps of 0.002 from its end at "
                       "h = 0.02, shoot's undeflated multipliers (scripts/wall_low_h.py scan)",
                       "points": [pt(r) for r in scan_recs], "transitions": [], "end": None, "last_vector": None}
    summ["branches"] = br
    store.write_json(path, {**{k: v for k, v in committed.items() if k not in ("summary", "checksum")},
                            "summary": summ, "made_by": committed.get("made_by", "") + "; scripts/wall_low_h.py "
                            + " ".join(sys.argv[1:]) + " (after scan and planar)"}, indent=1)
    say(f"committed {path}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=("scan", "planar", "fix"))
    ap.add_argument("--commit", action="store_true")
    ap.add_argument("bracket", nargs="*", type=float)
    ap.add_argument("--links", type=int, default=64)
    ap.add_argument("--h0", type=float, default=0.02)
    ap.add_argument("--h1", type=float, default=0.062)
    ap.add_argument("--dh", type=float, default=0.002)
    ap.add_argument("--k", type=int, default=8)
    ap.add_argument("--tol", type=float, default=1e-5)
    ap.add_argument("--out", default="out/wall_low_h")
    a = ap.parse_args(argv)
    if a.what == "scan":
        recs = scan(a)
        Path(a.out).mkdir(parents=True, exist_ok=True)
        store.write_json(Path(a.out) / f"scan_N{a.links}.json", {"points": [{k: v for k, v in r.items() if k != "vector"}
                                                                          for r in recs]}, indent=1)
    elif a.what == "planar":
        planar(a)
    else:
        fix(a)


if __name__ == "__main__":
    main()
