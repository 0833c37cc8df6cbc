"""What accuracy costs: error against CPU time for every method, measured side by side in one run.

One table per method, all measured in this one run so that the ratios compare like with like
(the machine is shared and noisy: read ratios, not seconds).  Every time is CPU time
(``time.process_time``) of the process that measured it, not wall time: the figure runs as two
units (the chain runs, the RK4 reference first; everything else) in parallel processes where ``reproduce``
gives it ``--jobs`` workers, and beside other figures, and CPU time does not count a neighbour's
work (shared caches and memory bandwidth still slow it a little: that is in the noise of a
shared machine).

* closed form ``alpha(e)``: the paper's naive elliptic formula, the stable evaluation and mpmath,
  error against 40-digit mpmath, time per evaluation;
* travelling-wave BVP (``solve_wave``): solve_bvp ``tol`` against the true error of alpha
  (closed form) and the time per solution;
* continuation (``trace_alpha_branch``): tol against the largest error along the branch and the
  time per branch;
* rotating-state BVP (``rotating_filament``): tol against the error of Omega and Rc_mid
  (a tighter run is the reference) and the time per solution;
* the bead chain: each integrator and step against the paper's RK4 at dt = 0.001 (steady Rc' and
  P'), CPU time to the steady state, and the time of the continuum rotating-state BVP at the
  same L for the same observables.  Under ``reproduce`` the RK4 reference runs compiled
  (:class:`wavefamily.chain.accel.CRK4`, the numpy step's trajectory); the numpy RK4's cost
  is measured on its first 4000 steps and scaled to the run's steps, and each setting's speedup
  is given against both (the verdict: against the numpy RK4, as in every earlier run).

No step is memoised: a cached timing from another run would not be side by side.
"""

from __future__ import annotations

import math
import time

import numpy as np

from wavefamily.figures._framework import Comparison, FigureData

NAME = "work_precision"
PAPER_LABEL = None
TITLE = "What accuracy costs: error against CPU time, every method, one run"


COST_RATIO = 3.0  # the bound: the stable alpha(e) costs at most 3x the naive formula
SPEEDUP = 30.0  # the bound: the chain at 0.5% of RK4 dt 0.001 in >= 30x less time


def verdicts(num: dict) -> dict:
    """The verdicts of the figure's comparisons from their numbers (see ``compute``).

    ``num``: ``alpha_cost_ratio`` (stable / naive time) and ``chain_speedup`` (the fastest chain
    setting within 0.5%, None where none is).
    """
    v = {"alpha_cost": bool(num["alpha_cost_ratio"] <= COST_RATIO)}
    if num["chain_speedup"] is not None:
        v["chain_speedup"] = bool(num["chain_speedup"] >= SPEEDUP)
    return v


def params(level: str) -> dict:
    common = {"alpha_points": 200_000, "mp_points": 40, "bvp_e": 0.5,
              "bvp_tols": [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9],
              "rot_L": 14.0, "rot_tols": [1e-4, 1e-5, 1e-6, 1e-7, 1e-8], "rot_ref_tol": 1e-9}
    if level == "quick":
        return dict(common, branch=["rotating", 1.5, 20.0], branch_tols=[1e-4, 1e-6, 1e-8],
                    chain_links=16, chain_dim=2, chain_t_max=1500.0, chain_accuracies=[5e-3, 5e-4, 5e-5],
                    chain_cases=[["imex_euler", 0.01], ["imex_euler", 0.05],
                                 ["sbdf2", 0.01], ["sbdf2", 0.02], ["sbdf2", 0.05], ["sbdf2", 0.1]])
    return dict(common, alpha_points=1_000_000, mp_points=200, branch=["rotating", 1.001, 100.0],
                bvp_tols=common["bvp_tols"] + [1e-10], rot_tols=common["rot_tols"] + [1e-9], rot_ref_tol=1e-10,
                branch_tols=[1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9], chain_links=64, chain_dim=3, chain_t_max=3000.0,
                chain_accuracies=[5e-3, 5e-4, 5e-5],
                chain_cases=[["rk4", 0.002], ["rk4", 0.005], ["imex_euler", 0.005], ["imex_euler", 0.02],
                             ["imex_euler", 0.05], ["sbdf2", 0.005], ["sbdf2", 0.01], ["sbdf2", 0.02],
                             ["sbdf2", 0.05], ["sbdf2", 0.1]])


def _timed(fn, repeat: int = 1):
    """(fn(), the least CPU seconds of ``repeat`` calls): ``time.process_time`` of this process,
    which counts its own work only, not a neighbour's on the other core (the figure's units run
    beside other figures).  With more than one BLAS thread it adds the threads' CPU."""
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return out, best


def _alpha_rows(p, rng):
    from wavefamily.pendulum import alpha, alpha_mp, alpha_naive

    n = p["alpha_points"]
    # log-uniform over both branches, with the hard ends included (separatrix, bottom, huge E/g)
    e_rot = 1.0 + 10.0 ** rng.uniform(-15, 12, n // 2)
    e_lib = -1.0 + 2.0 * rng.uniform(0, 1, n - n // 2)
    e = np.concatenate([e_lib, e_rot])
    sub = e[rng.choice(e.size, p["mp_points"], replace=False)]
    # the reference doubles as the mpmath row's timing: one pass, not two
    ref_mp, t_mp = _timed(lambda: [alpha_mp(x, dps=40) for x in sub])
    ref = np.array([float(x) for x in ref_mp])
    rows = []
    for label, fn in (("paper's formula (naive)", alpha_naive), ("stable (AGM sums)", alpha)):
        _, t = _timed(lambda: fn(e), 3)
        with np.errstate(all="ignore"):  # the naive formula is allowed to misbehave: that is the point
            got = np.asarray(fn(sub), dtype=float)
            err = np.abs(got - ref) / np.maximum(np.abs(ref), 1e-300)
        err = np.where(np.isfinite(err), err, 1.0)
        rows.append({"method": label, "setting": f"{n} points", "error": float(err.max()),
                     "seconds": t / n, "unit": "s/eval"})
    rows.append({"method": "mpmath (40 digits)", "setting": f"{sub.size} points", "error": 1e-40,
                 "seconds": t_mp / sub.size, "unit": "s/eval"})
    return rows


def _bvp_rows(p):
    from wavefamily.bvp import WaveOptions, solve_wave
    from wavefamily.pendulum import alpha

    from wavefamily.errors import SolverError

    e = p["bvp_e"]
    exact = float(alpha(e))
    rows = []
    for tol in p["bvp_tols"]:
        # a coarse start (20 nodes), so that the mesh solve_bvp builds is what tol asks for
        opts = WaveOptions(tol=tol, nodes=20, max_nodes=50000)
        t0 = time.process_time()
        try:
            sol = solve_wave("librating", energy_ratio=e, options=opts)
        except SolverError as exc:  # a failed tolerance is a result too: report it, keep going
            rows.append({"method": f"solve_wave (librating, E/g = {e:g})", "setting": f"tol {tol:g}: "
                         f"{exc.result.status.name}", "error": float("nan"), "seconds": time.process_time() - t0,
                         "unit": "s/solution"})
            continue
        rows.append({"method": f"solve_wave (librating, E/g = {e:g})", "setting": f"tol {tol:g} ({sol.nodes} nodes)",
                     "error": abs(sol.alpha / exact - 1), "seconds": time.process_time() - t0,
                     "unit": "s/solution"})
    return rows


def _branch_rows(p):
    from wavefamily.continuation import trace_alpha_branch
    from wavefamily.continuation.waves import METHODS
    from wavefamily.pendulum import alpha

    fam, lo, hi = p["branch"]
    rows = []
    # both correctors of the one core: Fourier collocation (the default; spectrally accurate, so
    # its error sits near rounding at every tol) and solve_bvp (error tracks tol)
    for method in METHODS:
        for tol in p["branch_tols"]:
            br, t = _timed(lambda: trace_alpha_branch(fam, lo, hi, tol=tol, method=method))
            err = np.abs(np.asarray(br.alpha) / alpha(np.asarray(br.energy_ratio)) - 1)
            rows.append({"method": f"trace_alpha_branch ({method}; {fam}, E/g {lo:g}..{hi:g})",
                         "setting": f"tol {tol:g}", "error": float(err.max()), "seconds": t, "unit": "s/branch",
                         "points": int(len(br.alpha))})
    return rows


def _rotating_rows(p):
    from wavefamily.filament import rotating_filament
    from wavefamily.filament.rotating import RotatingOptions

    L = p["rot_L"]
    ref = rotating_filament(L, options=RotatingOptions(tol=p["rot_ref_tol"]))
    rows = []
    for tol in p["rot_tols"]:
        r, t = _timed(lambda: rotating_filament(L, options=RotatingOptions(tol=tol)))
        err = max(abs(r.omega / ref.omega - 1), abs(r.Rc_mid / ref.Rc_mid - 1))
        rows.append({"method": f"rotating_filament (L = {L:g}, h = 0)", "setting": f"tol {tol:g}",
                     "error": err, "seconds": t, "unit": "s/solution"})
    return rows


def _chain_scene(p, integ, dt):
    from wavefamily.scene import Effects, Filament, Observe, Run, Scene, Steady

    N, dim = p["chain_links"], p["chain_dim"]
    return Scene(name=f"wp_N{N}_{integ}_{dt:g}", filament=Filament(links=N), effects=Effects(dimension=dim),
                 run=Run(integrator=integ, dt=dt, t_max=p["chain_t_max"], sample_dt=max(0.1, dt),
                         window=100.0, steady=Steady(rtol=1e-4)),
                 observe=Observe(quantities=("Rc_mid", "period")))


#: steps of the numpy RK4 timed when the reference itself runs compiled (its per-step CPU, times
#: the reference's steps, is the numpy run's cost: an explicit step's work does not depend on the
#: state; about 2% of the quick reference's 200000 steps)
NUMPY_RK4_STEPS = 4000


def _numpy_rk4_seconds(p, steps: int) -> tuple[float, int]:
    """(CPU seconds per step of the numpy RK4 at dt 0.001 on the reference's model, steps timed):
    ``NUMPY_RK4_STEPS`` steps of :meth:`RK4.step` from the scene's straight start."""
    from wavefamily.chain.integrators import RK4
    from wavefamily.chain.simulate import initial_state, model_of

    scene = _chain_scene(p, "rk4", 0.001)
    integ = RK4(model_of(scene), 0.001, kernel="numpy")
    n = min(NUMPY_RK4_STEPS, steps)
    state = integ.start(initial_state(scene))
    t0 = time.process_time()
    for _ in range(n):
        state = integ.step(state)
    return (time.process_time() - t0) / n, n


def _chain_reference(p) -> dict:
    """The paper's RK4 at dt = 0.001 from the straight start to the steady state: its Rc', P' and
    CPU seconds (the reference of the chain rows and the longest single measurement of the
    figure, hence a unit of its own).

    The run uses the chain kernel in use ($WAVEFAMILY_CHAIN_KERNEL; ``reproduce`` sets "c"): the
    compiled RK4 (:class:`wavefamily.chain.accel.CRK4`, the numpy step's arithmetic in its order,
    tests/test_chain_accel.py: the same trajectory) is ~100x cheaper than the numpy one and shares
    no code with the implicit steps it is the reference for.  ``numpy_seconds`` is then the numpy
    RK4's cost for the same steps, from its per-step CPU over :data:`NUMPY_RK4_STEPS` steps
    (measured in this process, this run); with the numpy kernel it is the run's own CPU."""
    from wavefamily.chain import simulate

    scene = _chain_scene(p, "rk4", 0.001)
    kernel = _kernel_of(p, "rk4", 0.001)  # what simulate's RK4 will run
    ref, t = _timed(lambda: simulate(scene))
    out = {"Rc_mid": float(ref.Rc_mid), "period": float(ref.period), "seconds": t, "t_end": float(ref.t_end),
           "kernel": kernel, "steps": int(ref.steps)}
    if kernel == "numpy":
        out.update(numpy_seconds=t, numpy_note="measured: the whole run")
    else:
        per, n = _numpy_rk4_seconds(p, ref.steps)
        out.update(numpy_seconds=per * ref.steps,
                   numpy_note=f"{per * 1e6:.0f} us/step over {n} steps x {ref.steps} steps")
    return out


def _kernel_of(p, integ: str, dt: float) -> str:
    """The chain step ``simulate`` runs for this setting: "c" or "numpy" (IMEX Euler has no
    compiled step; SBDF2 and RK4 follow $WAVEFAMILY_CHAIN_KERNEL)."""
    from wavefamily.chain.integrators import INTEGRATORS
    from wavefamily.chain.simulate import model_of

    return getattr(INTEGRATORS[integ](model_of(_chain_scene(p, integ, dt)), dt), "kernel", "numpy")


def _chain_raw(p) -> list:
    """Every other chain setting (fixed steps, simulate_to_accuracy) and the continuum BVP at the
    same L: Rc', P' and CPU seconds of each; the errors against the reference are taken in
    :func:`_chain_rows`."""
    from wavefamily.chain import simulate
    from wavefamily.chain.simulate import simulate_to_accuracy
    from wavefamily.filament import rotating_filament
    from wavefamily.units import Physical

    out = []
    for integ, dt in p["chain_cases"]:
        r, t = _timed(lambda: simulate(_chain_scene(p, integ, dt)))
        out.append({"setting": f"{integ} dt {dt:g}", "Rc_mid": float(r.Rc_mid), "period": float(r.period),
                    "seconds": t, "unit": "s to steady state", "kernel": _kernel_of(p, integ, dt)})
    # asking for an accuracy instead of a step (simulate_to_accuracy: step halving on the steady
    # observables, scripts/bench_chain_adaptive.py); its time is that of all its runs
    for tol in p.get("chain_accuracies", []):
        a, t = _timed(lambda: simulate_to_accuracy(_chain_scene(p, "sbdf2", 0.1), tol))
        out.append({"setting": f"sbdf2 simulate_to_accuracy(rtol {tol:g}): dt {' -> '.join(f'{d:.3g}' for d in a.dts)}, "
                               f"estimate {a.error:.1e}{'' if a.ok else ' (not met)'}",
                    "Rc_mid": float(a.result.Rc_mid), "period": float(a.result.period), "seconds": t,
                    "unit": "s to steady state", "kernel": _kernel_of(p, "sbdf2", 0.1)})
    # the continuum rotating state at the same L: same observables, solved directly
    L = p["chain_links"] / Physical(C=20.0, f_k=2.0).rho0
    bvp, t = _timed(lambda: rotating_filament(L))
    out.append({"setting": f"continuum BVP at L = {L:.4g} (tol 1e-8; the 'error' is the chain's own discretisation "
                           "error at b = 1)", "Rc_mid": float(bvp.Rc_mid), "period": float(bvp.period), "seconds": t,
                "unit": "s/solution"})
    return out


def _chain_rows(p, ref: dict, raw: list) -> list:
    """The chain table: each setting's error (max relative error of Rc', P') against the RK4
    reference, its speedup against the numpy RK4 (``speedup``: the paper's method as the package's
    reference implementation runs it, the bound's comparison since the figure was written) and
    against the RK4 run with the same kernel as the setting (``speedup_same``: compiled against
    compiled under ``reproduce``, the methods' own ratio)."""
    method = f"chain N = {p['chain_links']} ({p['chain_dim']}-D)"
    t_np = ref.get("numpy_seconds", ref["seconds"])
    rows = [{"method": method, "setting": f"rk4 dt 0.001 (paper, reference); chain step: {ref['kernel']}",
             "error": 0.0, "seconds": ref["seconds"], "unit": "s to steady state", "speedup": t_np / ref["seconds"],
             "kernel": ref["kernel"]}]
    if ref["kernel"] != "numpy":
        rows.append({"method": method, "setting": f"rk4 dt 0.001, numpy step ({ref['numpy_note']}; the same "
                                                  "trajectory as the compiled run)",
                     "error": 0.0, "seconds": t_np, "unit": "s to steady state", "speedup": 1.0, "kernel": "numpy"})
    for r in raw:
        err = max(abs(r["Rc_mid"] / ref["Rc_mid"] - 1), abs(r["period"] / ref["period"] - 1))
        row = {"method": method, "setting": r["setting"], "error": err, "seconds": r["seconds"],
               "unit": r["unit"], "speedup": t_np / r["seconds"]}
        k = r.get("kernel")
        if k is not None:  # a chain run: against the RK4 of its own step (numpy or compiled)
            row.update(kernel=k, speedup_same=(ref["seconds"] if k == ref["kernel"] else t_np) / r["seconds"])
        rows.append(row)
    return rows


#: the sections of the table, in order: the "methods" unit measures the first four, the "chain"
#: unit the last (the RK4 reference and every other chain run), see :func:`compute`
STEPS = ("closed form alpha(e)", "travelling-wave BVP", "continuation", "rotating-state BVP", "bead chain")


def _unit(name: str, p: dict):
    """One unit of :func:`compute` (top level, so that a process pool can run it): "chain" (the
    RK4 reference, then every other chain setting and the continuum BVP at the same L) or
    "methods" (the closed form, the BVPs and the continuation, in one process)."""
    if name == "chain":
        return {"reference": _chain_reference(p), "raw": _chain_raw(p)}
    rng = np.random.default_rng(2026)
    fns = (lambda: _alpha_rows(p, rng), lambda: _bvp_rows(p), lambda: _branch_rows(p), lambda: _rotating_rows(p))
    return {title: fn() for title, fn in zip(STEPS[:4], fns)}


def compute(p: dict, ctx) -> FigureData:
    from wavefamily.chain.sweep import map_points

    got: dict = {}

    def done(name, value):
        got[name] = value
        ctx.progress(f"{name} measured", len(got), 2)

    # two units of about equal CPU (quick level, compiled chain step: ~11 and ~14 s), in parallel
    # where reproduce gives --jobs processes (map_points; serially in this process otherwise): the
    # chain (the RK4 reference -- with the numpy step, without reproduce, ~130 s of it -- and every
    # other chain run) and the rest.  Every time is the CPU time of the process that measured it
    # (_timed), so the neighbour on the other core does not enter it.
    ctx.progress("the chain (RK4 reference dt 0.001 and every other setting) and every other method, "
                 "as two units", 0, 2)
    map_points(_unit, [("chain", ("chain", p)), ("methods", ("methods", p))], done)
    ref = got["chain"]["reference"]
    sections = {title: got["methods"][title] for title in STEPS[:4]}
    sections["bead chain"] = _chain_rows(p, ref, got["chain"]["raw"])
    table = {k: [] for k in ("section", "method", "setting", "error", "seconds")}
    md = []
    for title, rows in sections.items():
        md += [f"**{title}**", "", "| method | setting | error | CPU time | |", "|---|---|---|---|---|"]
        for r in rows:
            extra = ""
            if "speedup" in r:
                extra = f"{r['speedup']:.1f}x faster than RK4 dt 0.001 (numpy step)"
                if ref["kernel"] != "numpy" and "speedup_same" in r:
                    extra += f", {r['speedup_same']:.1f}x than RK4 with its own step ({r['kernel']})"
            md.append(f"| {r['method']} | {r['setting']} | {r['error']:.2e} | {r['seconds']:.3g} {r['unit']} | {extra} |")
            for k in ("method", "setting", "error", "seconds"):
                table[k].append(r[k])
            table["section"].append(title)
        md.append("")
    chain = sections["bead chain"]
    # the verdict's ratio is against the numpy RK4 (the comparison every earlier run made); the ratio
    # against the RK4 of the same kind of step (compiled against compiled under reproduce) is reported
    # beside it: at N = 16 it is ~17-33x, near the 30x bound, and moves with the machine's load
    best = [r for r in chain if r["error"] <= 5e-3 and "speedup" in r and r["speedup"] > 0
            and not r["setting"].startswith("rk4 dt 0.001")  # the reference itself
            and "continuum" not in r["setting"] and "simulate_to_accuracy" not in r["setting"]]  # fixed steps
    fastest = max(best, key=lambda r: r["speedup"]) if best else None
    alpha_rows = sections["closed form alpha(e)"]
    ratio = alpha_rows[1]["seconds"] / alpha_rows[0]["seconds"]
    num = {"alpha_cost_ratio": float(ratio), "chain_speedup": None if fastest is None else float(fastest["speedup"]),
           # the same setting against the RK4 run with its own kernel (compiled against compiled under
           # reproduce): the methods' ratio without the kernels' (reported, not a verdict)
           "chain_speedup_same_kernel": None if fastest is None else float(fastest["speedup_same"])}
    v = verdicts(num)  # the numbers, then the verdicts from them
    comps = (
        Comparison("stable alpha(e) costs at most 3x the naive formula (issue)", "<= 3x", round(ratio, 2), None,
                   f"{p['alpha_points']} evaluations each, side by side", v["alpha_cost"]),
    )
    if fastest is not None:
        comps += (Comparison(f"chain N = {p['chain_links']}: 0.5% of RK4 dt 0.001 in >= 30x less time (issue)",
                             ">= 30x", round(fastest["speedup"], 1), None,
                             f"{fastest['setting']} against RK4 with the numpy step"
                             + (f" ({ref['numpy_note']}); against the compiled RK4: "
                                f"{fastest['speedup_same']:.1f}x" if ref["kernel"] != "numpy" else ""),
                             v["chain_speedup"]),)
    return FigureData(
        tables={"rows": {k: np.asarray(v) for k, v in table.items()}},
        meta={"report_markdown": "\n".join(md), "report_section": "costs", "verdict_numbers": num,
              "summary": ("Error against CPU time (process time of the measuring process) for every method, "
                          "all measured in this one run, in two processes (the chain runs, the rest) "
                          f"(chain reference: RK4 dt 0.001, Rc' = {ref['Rc_mid']:.6f}, P' = {ref['period']:.6f}, "
                          f"{ref['seconds']:.1f} CPU s with the {ref['kernel']} step, "
                          f"{ref.get('numpy_seconds', ref['seconds']):.1f} CPU s with the numpy step). "
                          "Times are on a shared 2-core machine: compare ratios."),
              "level_note": (f"chain of {p['chain_links']} links in {p['chain_dim']}-D (full: 64 links, 3-D); "
                             f"{p['alpha_points']} alpha evaluations (full: 10^6); branch {p['branch']}; "
                             "BVP tol down to 1e-9 (full: 1e-10, where solve_bvp hits its node limit)")},
        comparisons=comps)


def _series(sec: str, method: str, setting: str) -> str:
    """The line a row belongs to: per method, and per integrator in the chain panel."""
    if sec != "bead chain":
        return method
    if "continuum" in setting:
        return "continuum rotating-state BVP"
    if setting.startswith("rk4 dt 0.001, numpy step"):  # the reference's cost with the numpy step
        return "rk4 (paper), numpy step"
    return setting.split(" dt")[0] + (" (paper)" if setting.startswith("rk4") else "")


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    t = data.tables["rows"]
    sections = list(dict.fromkeys(t["section"]))
    ncol = 3
    nrow = -(-len(sections) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(13, 4.2 * nrow))
    axes = np.atleast_1d(axes).ravel()
    floor = 1e-17  # exact zeros (a reference against itself, mpmath) are drawn at this floor
    for ax, sec in zip(axes, sections):
        sel = t["section"] == sec
        err = np.maximum(t["error"][sel].astype(float), floor)
        secs = t["seconds"][sel].astype(float)
        lines = np.array([_series(sec, m, st) for m, st in zip(t["method"][sel], t["setting"][sel])])
        for j, name in enumerate(dict.fromkeys(lines)):
            k = lines == name
            ax.loglog(secs[k], err[k], "o-" if k.sum() > 1 else "s", ms=5, color=f"C{j}", label=name)
        if sec == "bead chain":
            ax.axhline(5e-3, color="k", ls="--", lw=0.8, label="0.5% target")
        ax.set_title(sec, fontsize=11)
        ax.set_xlabel("CPU time [s]" + (" per evaluation" if sec.startswith("closed") else ""))
        ax.set_ylabel("relative error")
        ax.grid(True, which="both", alpha=0.3)
        ax.xaxis.set_minor_formatter(NullFormatter())  # minor labels collide on short decades
        ax.legend(fontsize=8)
    for ax in axes[len(sections):]:
        ax.axis("off")
    fig.suptitle("What accuracy costs (one run, side by side; errors at 1e-17 are exact or the reference)", fontsize=12)
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=130)
    fig.savefig(stem.with_suffix(".pdf"))
