"""The single tethered filament with RPY hydrodynamics against the paper's local drag and against
resistive-force theory (zeta_par = zeta_perp / 2): Rc', P' and alpha.

Every point is a store memo (``wavefamily.store.Memo``, keyed by the case and the source
fingerprint of wavefamily.hydro.filament and wavefamily.chain.simulate): a kill loses at most the
point in progress; a rerun serves the finished ones.

    PYTHONPATH=$PWD python3 scripts/forest_hydro_single.py [OUT] [--quick] [--case NAME] [--drags a,b] [--t-max T]

Cases: the paper's planar filament (N = 64, h = 0, 2-D; its spiral) and a 3-D filament above the
wall in a flow (N = 32, h = 0.3; alpha against h).  "local_sbdf2" is the package's own
simulate() (SBDF2), the reference of the HydroEuler runs' time discretisation.
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # dense N d ~ 100-200 solves: threads only contend
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import sys
import time

import wavefamily as wf
from wavefamily import store
from wavefamily.chain.simulate import simulate
from wavefamily.hydro.filament import simulate_hydro

def _opt(name, default=None):
    if name in sys.argv:
        i = sys.argv.index(name)
        val = sys.argv[i + 1]
        del sys.argv[i:i + 2]
        return val
    return default


only_case = _opt("--case")
only_drags = _opt("--drags")
t_max_opt = _opt("--t-max")
args = [a for a in sys.argv[1:] if not a.startswith("--")]
OUT = args[0] if args else "forest_out/hydro_single"
quick = "--quick" in sys.argv
memo = store.Memo(OUT, store.fingerprint("wavefamily.hydro.filament", "wavefamily.chain.simulate"))

CASES = [
    dict(name="planar_N64", links=64, dimension=2, h=0.0, wall=False, t_max=800.0),
    dict(name="wall_N32_h0.3", links=32, dimension=3, h=0.3, wall=True, t_max=800.0),
]
if quick:
    CASES = [dict(name="planar_N16", links=16, dimension=2, h=0.0, wall=False, t_max=200.0)]
DRAGS = ["local_sbdf2", "local", "rft", "rpy"] if only_drags is None else only_drags.split(",")
if only_case is not None:
    CASES = [c for c in CASES if c["name"] == only_case]
if t_max_opt is not None:
    CASES = [dict(c, t_max=float(t_max_opt)) for c in CASES]
DT = 0.02

rows = []
for case in CASES:
    sc = wf.paper_scene(links=case["links"], h=case["h"], wall=case["wall"], dimension=case["dimension"])
    for drag in DRAGS:
        key = dict(case=case, drag=drag, dt=DT, window=100.0, rtol=1e-3)

        def run():
            t0 = time.perf_counter()
            if drag == "local_sbdf2":
                r = simulate(sc.with_(**{"run.t_max": case["t_max"], "run.dt": DT}), raise_on_failure=False)
                return dict(status=r.status.code, Rc_mid=r.Rc_mid, period=r.period, alpha=r.alpha,
                            Rc_change=r.Rc_mid_err, period_change=r.period_err, t_end=r.t_end,
                            seconds=time.perf_counter() - t0)
            r = simulate_hydro(sc, drag=drag, dt=DT, t_max=case["t_max"], window=100.0, rtol=1e-3,
                               raise_on_failure=False, progress="stderr", max_seconds=3000.0)
            return dict(status=r.status, Rc_mid=r.Rc_mid, period=r.period, alpha=r.alpha,
                        Rc_change=r.Rc_mid_change, period_change=r.period_change, t_end=r.t_end,
                        seconds=time.perf_counter() - t0)

        v = memo(key, run)
        rows.append(dict(case=case["name"], drag=drag, **v))
        print(json.dumps(rows[-1]), flush=True)

print("\n| case | drag | status | Rc' | P' | alpha | t_end | s |")
print("|---|---|---|---|---|---|---|---|")
for r in rows:
    f = lambda x: "-" if x is None else f"{x:.4g}"
    print(f"| {r['case']} | {r['drag']} | {r['status']} | {f(r['Rc_mid'])} | {f(r['period'])} | {f(r['alpha'])} "
          f"| {r['t_end']:g} | {r['seconds']:.0f} |")
