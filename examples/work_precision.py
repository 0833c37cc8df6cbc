"""The work-precision of a chosen method: the travelling-wave BVP against its closed form.

``solve_wave("librating", energy_ratio=0.5)`` solves Eq. sphericalmotion with Eq.
alpha_constraint by collocation (scipy's solve_bvp with the package's unfolding, docs/bvp.md).
Its drift alpha has a closed form (Sec. Two Dimensional Solutions), here at 30 digits by mpmath
(``alpha_mp``, a different code path: mpmath's elliptic integrals), so the true error of each
tolerance can be measured.  The table is what ``tol`` buys and what it costs; the times are wall
time on this machine (compare ratios: shared machines are noisy).  Writes work_precision.png.
"""

import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from wavefamily import alpha_mp, solve_wave
from wavefamily.bvp import WaveOptions

E = 0.5
exact = float(alpha_mp(E, dps=30))
rows = []
for tol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8):
    # a coarse start (20 nodes): the mesh solve_bvp builds is then what tol asks for
    options = WaveOptions(tol=tol, nodes=20, max_nodes=50000, max_seconds=60.0)
    t0 = time.perf_counter()
    sol = solve_wave("librating", energy_ratio=E, options=options)
    seconds = time.perf_counter() - t0
    rows.append((tol, abs(sol.alpha / exact - 1.0), sol.nodes, seconds))

print(f"solve_wave('librating', energy_ratio={E}); alpha = {exact:.16f} (mpmath, 30 digits)")
print(f"{'tol':>8} {'rel. error':>11} {'nodes':>6} {'seconds':>8}")
for tol, err, nodes, sec in rows:
    print(f"{tol:8.0e} {err:11.2e} {nodes:6d} {sec:8.3f}")

fig, ax = plt.subplots(figsize=(4.5, 3.2))
ax.loglog([r[3] for r in rows], [r[1] for r in rows], "o-")
for tol, err, _, sec in rows:
    ax.annotate(f"tol {tol:.0e}", (sec, err), fontsize=7, xytext=(4, 2), textcoords="offset points")
ax.set_xlabel("wall time per solution (s)")
ax.set_ylabel("relative error of alpha")
ax.set_title("solve_wave, librating, E/g = 0.5", fontsize=9)
fig.tight_layout()
fig.savefig("work_precision.png", dpi=90)
