"""RPY collective states: an n x n forest of 16-link filaments above the no-slip wall, dense RPY
(HydroEuler with the Swan-Brady wall mobility) against local drag (the control); the order parameters of
wavefamily.chain.collective (order_parameters, classify) over the second half of the run, and the evidence
that the run is past its start-up transient.

Paper filaments (C = 20, f_k = 2, nu = 1, b = 1), 3-D, the wall of Eq. wallforce (no-slip plane x = -1),
flow h = 0.3 along z; tethers on the wall's plane x = 0 at (0, D i, Z j), i, j = 0..n-1: D the cross-stream
spacing (the density), Z = 20 b > L along the flow (a filament started straight along z would otherwise run
through the tethers downstream of it), started straight along z (seeded perturbation 0.01), steric sigma = b,
k = 20, dt = 0.02.  The free rate omega_free (for rate_ratio) is one filament's of the same drag above
the same wall (second half of a run of T_FREE).

Long runs are cut into segments of ``--segment`` time units, each a wavefamily.store memo holding its
samples and its final state (beads and tension multipliers); the next segment continues that state exactly
(simulate_forest(initial=final)), so a kill loses at most the segment in progress and a re-run resumes.

Transient test: over the window t >= T/2 the coherence (and polar order) is cut into blocks of half a free
rotation period (at least 2 per half, else "too short"); the means of the window's first and second halves must agree within twice their combined
standard error (sigma of the block means over the window / sqrt(blocks per half)): "settled", else "no".

    OMP_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 10 python3 scripts/forest_collective_rpy.py [OUT] [--t-max T]
        [--spacing D] [--n-side n] [--segment S] [--drags rpy,local]
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import math
import sys
import time
from types import SimpleNamespace

import numpy as np

import wavefamily as wf
from wavefamily.chain.collective import classify, order_parameters
from wavefamily.chain.forest import simulate_forest
from wavefamily.chain.simulate import model_of
from wavefamily.chain.steric import Steric

import _args

A = _args.parse(__doc__, "forest_out/collective_rpy",
                subsets={"--drags": (str, "the drags to run (default rpy,local)")},
                options={"--t-max": (float, 40.0, "the end time T of every run"),
                         "--spacing": (float, None, "one cross-stream spacing D (default: 4 and 8)"),
                         "--n-side": (int, 4, "n: an n x n forest"),
                         "--segment": (float, 10.0, "the length of a stored segment")})
T = A.t_max
SPACINGS = [A.spacing] if A.spacing is not None else [4.0, 8.0]
N_SIDE = A.n_side
SEG = A.segment
DRAGS = A.drags if A.drags is not None else ["rpy", "local"]
OUT = A.out
memo = _args.memo(OUT, "wavefamily.chain.forest", "wavefamily.hydro.filament", "wavefamily.hydro.rpy",
                  "wavefamily.chain.steric", "wavefamily.chain.collective")
LINKS, H, DT, T_FREE = 16, 0.3, 0.02, 60.0
ZS = 20.0
m = model_of(wf.paper_scene(links=LINKS, dimension=3, h=H, wall=True))
Z = [0.0, 0.0, 1.0]


def anchors(D):
    return np.array([(0.0, D * i, ZS * j) for i in range(N_SIDE) for j in range(N_SIDE)])


def free(drag):
    def run():
        res = simulate_forest([m], np.zeros((1, 3)), [Z], drag=drag, dt=DT, t_max=T_FREE, sample_dt=0.5, seed=0,
                              snapshot_every=10 ** 9, raise_on_failure=True, max_seconds=3000.0)
        half = res.times >= res.times[-1] / 2
        return {"omega_free": float(np.polyfit(res.times[half], res.phases[half, 0], 1)[0])}

    return memo({"free": drag, "links": LINKS, "h": H, "dt": DT, "T": T_FREE, "wall": True}, run)["omega_free"]


def chained(D, drag):
    """The run to T as segments of SEG (each a memo); returns a ForestResult-like namespace and stats."""
    anc = anchors(D)
    F = len(anc)
    st = Steric(np.repeat(np.arange(F), LINKS), np.tile(np.arange(LINKS), F), 1.0, 20.0)
    nseg = int(math.ceil(T / SEG - 1e-9))
    state, parts, seconds = None, [], 0.0
    for k in range(nseg):
        seg_t = min(SEG, T - k * SEG)

        def run(state=state, seg_t=seg_t):
            t0 = time.perf_counter()
            res = simulate_forest([m] * F, anc, [Z] * F, drag=drag, steric=st, dt=DT, t_max=seg_t, sample_dt=0.5,
                                  seed=0, amplitude=0.01, initial=state, snapshot_every=10 ** 9,
                                  raise_on_failure=False, max_seconds=2400.0)
            return {"status": res.status, "times": res.times.tolist(), "phases": res.phases.tolist(),
                    "tips": res.tips.tolist(), "contacts": res.contacts.tolist(),
                    "final": {"r": res.final["r"].tolist(), "lam": res.final["lam"].tolist()},
                    "seconds": time.perf_counter() - t0}

        key = {"D": D, "Z": ZS, "n_side": N_SIDE, "drag": drag, "links": LINKS, "h": H, "dt": DT, "steric": [1.0, 20.0],
               "seed": 0, "segment": k, "segment_length": SEG}  # segment k continues k - 1 (same SEG): T is not in the key
        v = memo(key, run)
        seconds += v["seconds"]
        parts.append(v)
        print(f"# D {D:g} {drag}: segment {k + 1}/{nseg} {v['status']} ({v['seconds']:.0f} s)", file=sys.stderr, flush=True)
        if v["status"] != "done":
            break
        state = v["final"]
    times, phases, tips, contacts = [], [], [], []
    for k, v in enumerate(parts):
        t = np.asarray(v["times"]) + k * SEG
        ph = np.asarray(v["phases"])
        tp, c = np.asarray(v["tips"]), np.asarray(v["contacts"])
        if k:  # the first sample repeats the previous segment's last; phases continue it (whole turns)
            ph = ph + 2 * np.pi * np.round((phases[-1][-1] - ph[0]) / (2 * np.pi))
            t, ph, tp, c = t[1:], ph[1:], tp[1:], c[1:]
        times.append(t), phases.append(ph), tips.append(tp), contacts.append(c)
    res = SimpleNamespace(times=np.concatenate(times), phases=np.concatenate(phases), tips=np.concatenate(tips),
                          contacts=np.concatenate(contacts), anchors=anc)
    return res, parts[-1]["status"], seconds


def settled(t, y, t_from, block):
    """Means of the window's two halves, each +- sigma_b / sqrt(its blocks): sigma_b the spread of the means of
    blocks of length ``block`` over the whole window (ddof 1; one pooled estimate, steadier than per half)."""
    w_end = t[-1] + 1e-9
    mid = 0.5 * (t_from + w_end)
    halves = []
    for lo, hi in ((t_from, mid), (mid, w_end)):
        nb = max(1, int((hi - lo) // block))
        edges = np.linspace(lo, hi, nb + 1)
        halves.append([y[(t >= a) & (t < b)].mean() for a, b in zip(edges[:-1], edges[1:])])
    if min(len(h) for h in halves) < 2:  # one block per half: sigma_b would be |m1 - m2| / sqrt(2) and the test void
        m1, m2 = (float(np.mean(h)) for h in halves)
        return {"first_half": [m1, float("nan")], "second_half": [m2, float("nan")], "blocks": len(halves[0]) + len(halves[1]),
                "block_means": halves[0] + halves[1], "settled": None, "diff_over_err": float("nan")}
    allb = np.array(halves[0] + halves[1])
    sig = float(allb.std(ddof=1)) if allb.size > 1 else float("nan")
    (m1, n1), (m2, n2) = [(float(np.mean(h)), len(h)) for h in halves]
    e1, e2 = sig / math.sqrt(n1), sig / math.sqrt(n2)
    comb = math.hypot(e1, e2)
    return {"first_half": [m1, e1], "second_half": [m2, e2], "blocks": int(allb.size), "block_means": allb.tolist(),
            "settled": bool(abs(m2 - m1) <= 2 * comb), "diff_over_err": abs(m2 - m1) / comb if comb > 0 else float("inf")}


def verdict(c):
    if c["settled"] is None:
        return f"too short ({c['blocks']} blocks: need 2 per half)"
    return f"{'yes' if c['settled'] else 'no'} ({c['diff_over_err']:.1f} s.e., {c['blocks']} blocks)"


rows = []
for D in SPACINGS:
    for drag in DRAGS:
        wfree = free(drag)
        res, status, secs = chained(D, drag)
        if len(res.times) < 4:
            print(json.dumps({"D": D, "drag": drag, "status": status, "t_end": float(res.times[-1])}), flush=True)
            continue
        op = order_parameters(res, omega_free=wfree)
        cl = classify(op)
        period = 2 * np.pi / abs(wfree)
        s = op["series"]
        chk = {k: settled(s["t"], s[k], op["t_from"], period / 2) for k in ("coherence", "polar")}
        row = dict(D=D, n_side=N_SIDE, F=int(op["F"]), drag=drag, status=status, t_end=op["t_end"], omega_free=wfree,
                   density=LINKS ** 2 / (D * ZS), **{k: op[k] for k in ("coherence", "polar", "nematic", "swirl",
                                                                          "spin", "contacts", "rate_ratio")},
                   patterns=cl["patterns"], floor=cl["floor"], transient=chk, seconds=secs,
                   running_coherence=[[float(tt), float(np.mean(s["coherence"][(s["t"] >= op["t_from"]) & (s["t"] <= tt)]))]
                                      for tt in np.arange(op["t_from"] + period, op["t_end"] + 1e-9, period)])
        rows.append(row)
        print(json.dumps(row), flush=True)

print("\n| n x n | D / b | tethers per L^2 | drag | status, t | free rate | coherence (halves of t >= T/2, +- block s.e.) | "
      "polar | swirl | spin | contacts | rate ratio | patterns (floor) | settled | s |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    c = r["transient"]["coherence"]
    p = r["transient"]["polar"]
    print(f"| {r['n_side']} x {r['n_side']} | {r['D']:g} | {r['density']:.2f} | {r['drag']} | {r['status']}, {r['t_end']:g} | "
          f"{r['omega_free']:+.4f} | {r['coherence']:.3f} ({c['first_half'][0]:.3f} +- {c['first_half'][1]:.3f}, "
          f"{c['second_half'][0]:.3f} +- {c['second_half'][1]:.3f}) | {r['polar']:.3f} | {r['swirl']:+.3f} | {r['spin']:.2f} | "
          f"{r['contacts']:.3f} | {r['rate_ratio']:.3f} | {', '.join(r['patterns'])} ({r['floor']:.2f}) | "
          f"coherence {verdict(c)}, polar {verdict(p)} | {r['seconds']:.0f} |")
