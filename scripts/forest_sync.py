"""Synchronisation of two planar filaments through the fluid: the phase difference of their
rotation against time and tether spacing, with RPY hydrodynamics and the local-drag control.

Two paper filaments (C = 20, f_k = 2, nu = 1, b = 1; N links each, planar (x, z)) tethered at
(0, 0) and (D, 0), started a quarter turn apart: one filament is run alone (same drag) for T_warm from the straight
start, and the pair starts from its last state and its state a quarter period earlier
(dphi(0) ~ pi/2; without interaction it would stay there); steric repulsion (sigma = b, k = 50).  Phase of each: angle of its middle link's
tangent (unwrapped); dphi = phi_1 - phi_2 wrapped to (-pi, pi].  Each point is a store memo.

    PYTHONPATH=$PWD python3 scripts/forest_sync.py [OUT] [--quick] [--spacings 12,24,48]
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import math
import time

import numpy as np

import wavefamily as wf
from wavefamily.chain.forest import lattice_anchors, simulate_forest
from wavefamily.chain.simulate import model_of
from wavefamily.chain.steric import Steric

import _args

A = _args.parse(__doc__, "forest_out/sync", subsets={"--spacings": (float, "the tether spacings D (default 16,32)")},
                flags={"--quick": "N = 16, T = 40, D = 8"})
_sp = A.spacings
OUT = A.out
quick = A.quick
memo = _args.memo(OUT, "wavefamily.chain.forest", "wavefamily.hydro.filament")
N = 16 if quick else 32
T = 40.0 if quick else 200.0
T_WARM = 30.0 if quick else 100.0
SPACINGS = [8.0] if quick else [16.0, 32.0]
if _sp is not None:
    SPACINGS = _sp
DRAGS = ["local", "rpy"]


def wrap(x):
    return (x + np.pi) % (2 * np.pi) - np.pi


rows = []
for D in SPACINGS:
    for drag in DRAGS:
        key = dict(N=N, T=T, T_warm=T_WARM, start='quarter_turn', D=D, drag=drag, dt=0.02, seed=3, steric=[1.0, 50.0])

        def run():
            m = model_of(wf.paper_scene(links=N, dimension=2))
            st = Steric(np.repeat([0, 1], N), np.tile(np.arange(N), 2), 1.0, 50.0)
            t0 = time.perf_counter()
            warm = simulate_forest([m], np.zeros((1, 2)), [[0.0, 1.0]], drag=drag, dt=0.02, t_max=T_WARM,
                                   sample_dt=0.1, seed=3, snapshot_every=1, raise_on_failure=True)
            ph = warm.phases[1:, 0]  # the snapshots are the samples after t = 0
            k = int(np.argmin(np.abs(np.abs(ph - ph[-1]) - np.pi / 2)[len(ph) // 2:])) + len(ph) // 2
            init = np.concatenate([warm.snapshots[-1], warm.snapshots[k]])
            res = simulate_forest([m, m], lattice_anchors(2, 1, D, dimension=2), [[0.0, 1.0], [0.0, 1.0]],
                                  drag=drag, steric=st, dt=0.02, t_max=T, sample_dt=0.5, initial=init,
                                  snapshot_every=10 ** 9, raise_on_failure=False, progress="stderr",
                                  max_seconds=3000.0)
            dphi = wrap(res.phases[:, 0] - res.phases[:, 1])
            # rotation rate of each filament over the second half (rad per time unit)
            half = res.times >= res.times[-1] / 2
            rate = [float(np.polyfit(res.times[half], res.phases[half, f], 1)[0]) for f in range(2)]
            return dict(status=res.status, dphi0=float(dphi[0]), times=res.times[::2].tolist(), dphi=dphi[::2].tolist(),
                        rate=rate, seconds=time.perf_counter() - t0)

        v = memo(key, run)
        t = np.array(v["times"])
        dphi = np.array(v["dphi"])
        late = t >= 0.8 * t[-1]
        # circular mean and spread of dphi over the last 20 % of the run
        z = np.exp(1j * dphi[late]).mean()
        rows.append(dict(D=D, drag=drag, status=v["status"], dphi0=v["dphi0"], dphi_late=float(np.angle(z)), lock=float(abs(z)),
                         rate=v["rate"], seconds=v["seconds"]))
        print(json.dumps(rows[-1]), flush=True)

print("\n| D/b | drag | status | dphi(0) | <dphi> late (rad) | locking |<e^{i dphi}>| | rates (rad/t) | s |")
print("|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r['D']:g} | {r['drag']} | {r['status']} | {r['dphi0']:+.3f} | {r['dphi_late']:+.3f} | {r['lock']:.3f} | "
          f"{r['rate'][0]:.4f}, {r['rate'][1]:.4f} | {r['seconds']:.0f} |")
