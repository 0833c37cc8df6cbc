"""A sweep over h that is killed half-way and resumed without losing its finished points.

``wavefamily.chain.sweep.sweep`` runs independent scenes through a ``concurrent.futures``
executor and writes each finished point at once, atomically, as a sealed record of
``wavefamily.store`` (docs/store.md).  Here a sweep of four flows h is started in a child
process, killed (SIGKILL, like a lost node or a closed laptop) after its second point, and run
again: the finished points are read back (checksum verified), only the rest is computed.

The chain is small (16 links, the paper's coefficients, 300 time units) so that the example runs
in about a minute; a real sweep uses ``wf.paper_scene(links=64)`` and longer runs.  (On so short
a chain, L = 7.4 rho0, alpha exceeds h; the paper's alpha = h holds in the far field of long
chains, docs/chain.md.)
Writes the point records into sweep_points/.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import wavefamily as wf
from wavefamily.chain.sweep import point_path, sweep

OUT = Path("sweep_points")
H = [0.0, 0.1, 0.2, 0.3]


def scenes():
    base = wf.paper_scene(links=16).with_(**{"run.t_max": 300.0, "run.steady": None})
    return [base.with_(**{"effects.h": h or None, "name": f"N16_h{h:g}"}) for h in H]


def run_sweep():
    return sweep(scenes(), OUT, max_workers=1, progress=lambda line: print(line, flush=True))


if __name__ == "__main__" and sys.argv[1:] == ["--child"]:
    run_sweep()
    sys.exit(0)

if __name__ == "__main__":
    for old in OUT.glob("point-*.json"):
        old.unlink()  # start from nothing, so that the example shows the resume
    files = [point_path(OUT, sc) for sc in scenes()]
    child = subprocess.Popen([sys.executable, __file__, "--child"], start_new_session=True)
    t0 = time.monotonic()
    while sum(f.exists() for f in files) < 2 and child.poll() is None and time.monotonic() - t0 < 600:
        time.sleep(0.2)
    os.killpg(child.pid, signal.SIGKILL)  # the child and its worker process, mid-point
    child.wait()
    done = sum(f.exists() for f in files)
    print(f"killed the sweep after {time.monotonic() - t0:.1f} s with {done} of {len(files)} points on disk")

    points = run_sweep()  # the same call again: resumes
    for p in points:
        s = p.summary
        print(f"h = {p.scene.effects.h or 0.0:.1f}: {'computed now' if p.computed else 'read back   '}  "
              f"Rc' = {s['Rc_mid']:.5f}  P' = {s['period']:.4f}  alpha = {s['alpha']:.4f}")
    print(f"{sum(not p.computed for p in points)} points read back, {sum(p.computed for p in points)} computed")
