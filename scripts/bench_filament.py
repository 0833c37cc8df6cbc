"""Cost of the finite-filament solvers, before/after side by side in one run, and work-precision.

    python scripts/bench_filament.py [--before COMMIT] [--timeout 150] [--quick]

Every measurement runs in a fresh subprocess (a cold start: imports, L_c, caches empty) with
PYTHONPATH pointing either at this checkout ("after") or at COMMIT exported by `git archive`
into a temporary folder ("before"; default: the commit the `filament` branch started from,
dfb63d2), alternating before/after so that both see the same machine load.  Times are wall
clock on a shared machine: compare the ratio within a row, not the absolute numbers.  A run
that does not finish within --timeout seconds is reported as "> timeout".

The accuracy columns compare Omega and Rc_mid of each run with the independent Chebyshev
collocation reference of tests/test_rotating.py where one was computed (L = 5, 14, 30) and
with each other otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BRANCH_START = "dfb63d2"

# Chebyshev collocation of Eq. R2 with Newton (tests/test_rotating.py::_planar_reference),
# n = 40 / 80 / 120, changes < 5e-14 between n and 1.5 n
CHEB_REF = {5.0: (0.41571765455776855, 1.1488035711389426), 14.0: (0.3677406896774044, 2.7992027500518626),
            30.0: (0.3672106133984426, 2.726518249815143)}

# the clock starts after the imports (scipy, mpmath: 1-30 s on a loaded machine, the same for
# both trees) and includes everything else of a cold start: L_c, the onset mode, all caches
ONE = """
import json, time, sys
import wavefamily as wf, wavefamily.filament, wavefamily.filament.continuation
t0 = time.perf_counter()
r = wf.rotating_filament({L})
print(json.dumps(dict(t=time.perf_counter() - t0, omega=r.omega, Rc=r.Rc_mid, nodes=r.n_nodes)))
"""

BRANCH = """
import json, time
import wavefamily as wf
from wavefamily.filament.continuation import BranchOptions, planar_branch
from wavefamily.filament.rotating import RotatingOptions
t0 = time.perf_counter()
br = planar_branch({L_end}, RotatingOptions(tol={tol}), BranchOptions(ds_max={ds_max}))
print(json.dumps(dict(t=time.perf_counter() - t0, n=len(br.points), status=br.status.name,
                      P=float(br.period[-1]), Rc=float(br.Rc_mid[-1]), nodes=int(br.max_nodes_used))))
"""


def run(code: str, tree: Path, timeout: float):
    env = dict(os.environ, PYTHONPATH=str(tree))
    t = time.perf_counter()
    try:
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                             timeout=timeout, cwd=str(tree))
    except subprocess.TimeoutExpired:
        return {"t": None, "wall": time.perf_counter() - t}
    if out.returncode != 0:
        return {"t": None, "error": out.stderr.strip().splitlines()[-1] if out.stderr else "failed"}
    return json.loads(out.stdout.strip().splitlines()[-1])


def fmt_t(r, timeout):
    if r.get("t") is None:
        return f"> {timeout:g}" if "error" not in r else f"error: {r['error'][:40]}"
    return f"{r['t']:.1f}"


def rel(a, b):
    return f"{abs(a / b - 1):.1e}"


def work_precision():
    """The work-precision tables of docs/filament.md (this tree only): L_c by both methods
    against the independent 50-digit power series of tests/test_onset.py, and the planar state
    at L = 14 against the Chebyshev reference CHEB_REF over a tolerance sweep."""
    import mpmath as mp

    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "tests"))
    from test_onset import _power_series_onset_determinant

    import wavefamily as wf
    from wavefamily.filament.onset import critical_length
    from wavefamily.filament.rotating import RotatingOptions, solve_at

    with mp.workdps(50):
        ref = mp.findroot(_power_series_onset_determinant, mp.mpf("3.1"))
    print("## critical_length (error against the 50-digit power-series shooting)\n")
    print("| method | setting | L_c | error | time [s] |\n|---|---|---|---|---|")
    for dps in (20, 40):
        t = time.perf_counter()
        r = critical_length("airy", dps=dps, xtol=1e-14, full_result=True)
        print(f"| Airy/Scorer (mpmath) | dps {dps} | {r.L_c:.16f} | {float(abs(mp.mpf(r.L_c) - ref)):.1e} | "
              f"{time.perf_counter() - t:.3f} |")
    for n in (16, 24, 32, 48):
        t = time.perf_counter()
        r = critical_length("collocation", n=n, full_result=True)
        print(f"| Chebyshev collocation | n {n} | {r.L_c:.16f} | {float(abs(mp.mpf(r.L_c) - ref)):.1e} | "
              f"{time.perf_counter() - t:.3f} |")
    w, R = CHEB_REF[14.0]
    print("\n## rotating_filament(14), against the Chebyshev reference\n")
    print("| tol | rel. error Omega | rel. error Rc_mid | nodes | time from onset [s] | one solve from L = 13.5 [s] |")
    print("|---|---|---|---|---|---|")
    for tol in (1e-4, 1e-6, 1e-8, 1e-9):
        o = RotatingOptions(tol=tol)
        t = time.perf_counter()
        r = wf.rotating_filament(14.0, options=o)
        t_full = time.perf_counter() - t
        nb = wf.rotating_filament(13.5, options=o)
        t = time.perf_counter()
        solve_at(14.0, 0.0, nb, o)
        t1 = time.perf_counter() - t
        print(f"| {tol:g} | {rel(r.omega, w)} | {rel(r.Rc_mid, R)} | {r.n_nodes} | {t_full:.2f} | {t1:.2f} |")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--work-precision", action="store_true", help="print the work-precision tables instead")
    ap.add_argument("--before", default=BRANCH_START)
    ap.add_argument("--timeout", type=float, default=150.0)
    ap.add_argument("--quick", action="store_true", help="only L = 14, 100 and the quick-level branch")
    a = ap.parse_args(argv)
    if a.work_precision:
        return work_precision()
    with tempfile.TemporaryDirectory(prefix="wf-before-") as tmp:
        before = Path(tmp)
        arch = subprocess.run(["git", "-C", str(ROOT), "archive", a.before], capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", str(before)], input=arch.stdout, check=True)
        print(f"before = {a.before} (git archive into a temp dir), after = {ROOT}; "
              f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {os.cpu_count()} cores, "
              f"load average {os.getloadavg()[0]:.1f}\n")
        print("## rotating_filament(L), cold start (fresh interpreter, clock after the imports), default tol 1e-8\n")
        print("| L | before [s] | after [s] | before/after | nodes before / after | "
              "rel. error Omega before / after | rel. error Rc_mid before / after |")
        print("|---|---|---|---|---|---|---|")
        Ls = (14.0, 100.0) if a.quick else (5.0, 14.0, 30.0, 60.0, 100.0, 1000.0)
        for L in Ls:
            rb = run(ONE.format(L=L), before, a.timeout)
            ra = run(ONE.format(L=L), ROOT, a.timeout)
            ratio = f"{rb['t'] / ra['t']:.1f}" if rb.get("t") and ra.get("t") else (
                f"> {a.timeout / ra['t']:.1f}" if ra.get("t") else "-")
            if L in CHEB_REF and rb.get("t") and ra.get("t"):
                w, R = CHEB_REF[L]
                ew = f"{rel(rb['omega'], w)} / {rel(ra['omega'], w)}"
                eR = f"{rel(rb['Rc'], R)} / {rel(ra['Rc'], R)}"
            elif rb.get("t") and ra.get("t"):
                ew = f"after vs before: {rel(ra['omega'], rb['omega'])}"
                eR = f"after vs before: {rel(ra['Rc'], rb['Rc'])}"
            else:
                ew = eR = "-"
            nb = rb.get("nodes", "-")
            print(f"| {L:g} | {fmt_t(rb, a.timeout)} | {fmt_t(ra, a.timeout)} | {ratio} | {nb} / {ra.get('nodes', '-')} "
                  f"| {ew} | {eR} |", flush=True)
        print("\n## Fig. RvsL continuation: planar_branch(60) from onset\n")
        print("| level | tol | ds_max | before [s] | after [s] | before/after | states before / after | "
              "P'(60) after vs before | Rc_mid(60) after vs before |")
        print("|---|---|---|---|---|---|---|---|---|")
        levels = [("quick", 1e-6, 0.6)] + ([] if a.quick else [("full", 1e-8, 0.2)])
        for name, tol, ds in levels:
            code = BRANCH.format(L_end=60.0, tol=tol, ds_max=ds)
            rb = run(code, before, 4 * a.timeout)
            ra = run(code, ROOT, 4 * a.timeout)
            ratio = f"{rb['t'] / ra['t']:.1f}" if rb.get("t") and ra.get("t") else "-"
            dP = rel(ra["P"], rb["P"]) if rb.get("t") and ra.get("t") else "-"
            dR = rel(ra["Rc"], rb["Rc"]) if rb.get("t") and ra.get("t") else "-"
            print(f"| {name} | {tol:g} | {ds:g} | {fmt_t(rb, 4 * a.timeout)} | {fmt_t(ra, 4 * a.timeout)} | {ratio} | "
                  f"{rb.get('n', '-')} / {ra.get('n', '-')} | {dP} | {dR} |", flush=True)


if __name__ == "__main__":
    main()
