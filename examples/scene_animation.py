"""A scene file, its simulation with a progress bar, and an animation of the filament.

A scene (docs/chain.md) is a TOML file naming everything a bead-chain run needs: the filament
(links, b, C, f_k, nu), what acts on it (flow h, wall), the initial condition, the integrator and
the observables.  This one is a 24-link chain with the paper's coefficients (C = 20, f_k = 2,
nu = 1, b = 1: rho0 = 2.154, so L = 24/2.154 = 11.1 rho0, well above L_c = 3.13) in a flow
h = 0.3, run for 500 time units; the snapshots are turned into a GIF (Pillow writer).
Writes spiral.toml, scene_animation.gif and scene_animation.png.
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.animation import FuncAnimation, PillowWriter

import wavefamily as wf

Path("spiral.toml").write_text('''
name = "spiral"

[filament]
links = 24

[effects]
dimension = 3
flow = { h = 0.3 }

[initial]
kind = "straight"
amplitude = 0.01
seed = 1

[run]
t_max = 500.0
window = 100.0          # each window should hold >= 3 periods (P' ~ 17 here)
steady = false          # run to t_max

[observe]
quantities = ["Rc_mid", "period", "alpha", "snapshots"]
snapshot_dt = 2.0
''')
scene = wf.Scene.from_toml("spiral.toml")


def bar(line: str) -> None:
    """The simulator's progress lines (one per window), redrawn in place on a terminal."""
    if sys.stderr.isatty():
        print(f"\r{line[:110]:<110}", end="", file=sys.stderr, flush=True)
    else:  # a log file or a pipe: one line each
        print(line, file=sys.stderr, flush=True)


result = wf.simulate(scene, progress=bar, max_seconds=300)
print(file=sys.stderr)
print(f"{scene.name}: {result.status.name}; Rc' = {result.Rc_mid:.4f} +- {result.Rc_mid_err:.1e}, "
      f"P' = {result.period:.4f} +- {result.period_err:.1e}, alpha = {result.alpha:.4f} (h = 0.3)")
print(f"{len(result.snapshot_times)} snapshots of shape {result.snapshots.shape[1:]}, "
      f"{result.wall_time:.1f} s of wall time")

frames = result.snapshots[-40:]  # the last 40 snapshots (S, N+1, 3), bead 0 (the tether) included
times = result.snapshot_times[-40:]
extent = 1.05 * abs(frames).max()
fig, (top, side) = plt.subplots(1, 2, figsize=(6, 3))
(l_top,) = top.plot([], [], "o-", ms=2)
(l_side,) = side.plot([], [], "o-", ms=2)
top.set(xlim=(-extent, extent), ylim=(-extent, extent), xlabel="x", ylabel="y", aspect="equal", title="from above")
side.set(xlim=(-extent, extent), ylim=(-0.1 * extent, extent), xlabel="x", ylabel="z", aspect="equal",
         title="from the side")
fig.tight_layout()


def draw(k):
    l_top.set_data(frames[k, :, 0], frames[k, :, 1])
    l_side.set_data(frames[k, :, 0], frames[k, :, 2])
    fig.suptitle(f"t = {times[k]:.0f}", fontsize=9)
    return l_top, l_side


FuncAnimation(fig, draw, frames=len(frames), blit=False).save("scene_animation.gif", writer=PillowWriter(fps=10))
draw(len(frames) - 1)
fig.savefig("scene_animation.png", dpi=80)
print("wrote scene_animation.gif", f"({len(frames)} frames)")
