"""``wavefamily reproduce``: every figure, cached by its inputs, then REPORT.md.

Each figure runs in isolation: one that fails is reported (with its traceback saved to
``paper_figures/logs/NAME.err``) and the others are still written; the command then exits 1.
"""

from __future__ import annotations

import importlib
import json
import os
import platform
import sys
import tempfile
import time
import traceback
from pathlib import Path

from wavefamily import store
from wavefamily._validate import ValidationError, argtype, choice, integer, path_writable
from wavefamily.figures import FIGURES, GROUPS, short_name
from wavefamily.figures._framework import LEVELS, Context, key_of, read_data, write_data

DEFAULT_OUT = Path("paper_figures")


def resolve(names: list[str]) -> list[str]:
    """Figure modules for CLI names (figure NAMEs or GROUPS keys); all figures for []."""
    by_short = {short_name(m): m for m in FIGURES}
    if not names:
        return list(FIGURES)
    out = []
    for n in names:
        for s in GROUPS.get(n, [n]):
            if s not in by_short:
                raise ValidationError("figure", s, "one of " + ", ".join(sorted(list(by_short) + list(GROUPS))))
            if by_short[s] not in out:
                out.append(by_short[s])
    return out


def _say(stream, message: str) -> None:
    """One progress line; ``stream=None`` is silent (as in :class:`Context`)."""
    if stream is not None:
        print(message, file=stream, flush=True)


def figure_key(name: str, params: dict, fingerprint: str) -> str:
    """The cache key of a figure's data: its name, inputs and source fingerprint."""
    return key_of({"name": name, "params": params, "fingerprint": fingerprint})


def run_one(module_name: str, level: str, out_dir: Path, force: bool = False, stream=sys.stderr,
            run_id: str | None = None) -> dict:
    """Compute (or reuse) and plot one figure; return its run record (status, files, seconds).

    The figure's data is reused only if its sealed record verifies (checksums of the JSON and of
    every CSV) and its key matches: same params, same source fingerprint
    (:func:`wavefamily.store.fingerprint` of the module and everything it imports).  ``force``
    recomputes the figure and every memo it uses that this run (``run_id``) has not written.
    """
    from wavefamily import __version__

    name = short_name(module_name)
    t0 = time.perf_counter()
    cpu0 = _cpu_seconds()
    run_id = run_id or store.new_run_id()
    try:
        mod = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name == module_name:
            return {"name": name, "status": "missing", "error": f"module {module_name} is not written yet"}
        raise
    params = mod.params(level)
    fp = store.fingerprint(module_name)
    key = figure_key(name, params, fp)
    data_dir = out_dir / "data"
    cached = None if force else read_data(data_dir, name, key=key)
    written_to = None
    if cached is not None:
        data, record = cached
        status = "reused"
        _say(stream, f"[{name}] reusing data computed {record.get('computed_at', '?')} "
             f"(source fingerprint {fp}, {record.get('environment', {}).get('platform', '?')})")
    else:
        _say(stream, f"[{name}] computing at level {level!r} (source fingerprint {fp})")
        ctx = Context(name, out_dir / "cache" / name, stream=stream, fingerprint=fp, force=force, run_id=run_id)
        data = mod.compute(params, ctx)
        record = {
            "kind": "figure",
            "name": name,
            "paper_label": mod.PAPER_LABEL,
            "title": mod.TITLE,
            "level": level,
            "key": key,
            "fingerprint": fp,
            "sources": store.module_closure(module_name),
            "params": params,
            "package_version": __version__,
            "environment": store.environment(),
            "python": platform.python_version(),
            "computed_at": store.utc_now(),
            "run": run_id,
            "compute_seconds": time.perf_counter() - t0,
            # this process and its finished point processes (map_points' pools are reaped when
            # they return): the figure's CPU, which a loaded machine inflates far less than wall
            "compute_cpu_seconds": _cpu_seconds() - cpu0,
            "memo_hits": ctx.memo_hits,
            "memo_misses": ctx.memo_misses,
        }
        written_to = _write_or_fallback(data, data_dir, name, record, stream)
        record = dict(record, tables=list(data.tables))
        status = "computed"
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    stem = (out_dir if written_to is None else written_to.parent) / name
    mod.plot(data, stem)
    plt.close("all")
    files = [p for p in (stem.with_suffix(".png"), stem.with_suffix(".pdf")) if p.exists()]
    missing = [str(p) for p in (stem.with_suffix(".png"), stem.with_suffix(".pdf")) if not p.exists()]
    if missing:
        raise RuntimeError(f"plot() did not write {missing}")
    out = {"name": name, "status": status, "files": [str(f) for f in files],
           "seconds": time.perf_counter() - t0, "cpu_seconds": _cpu_seconds() - cpu0, "run": run_id}
    if written_to is not None:
        out["fallback"] = str(written_to)
    return out


def _write_or_fallback(data, data_dir: Path, name: str, record: dict, stream) -> Path | None:
    """Write the figure's data; if ``data_dir`` cannot be written, write it to a new folder in the
    system temp dir (and say where) so that a computed result is never lost.  Returns that
    folder's ``data`` dir when the fallback was used, else None."""
    try:
        write_data(data, data_dir, name, record)
        return None
    except OSError as exc:
        alt = Path(tempfile.mkdtemp(prefix=f"wavefamily-{name}-")) / "data"
        write_data(data, alt, name, record)
        msg = (f"[{name}] could not write {data_dir} ({exc.strerror or exc}); the computed data is saved "
               f"in {alt}")
        _say(stream if stream is not None else sys.stderr, msg)
        return alt


def _run_isolated(module_name: str, level: str, out_dir: str | Path, force: bool, run_id: str, quiet: bool) -> dict:
    """:func:`run_one` with its failure caught and logged (top level, so a process pool can run it)."""
    out_dir = Path(out_dir)
    name = short_name(module_name)
    stream = None if quiet else sys.stderr
    try:
        res = run_one(module_name, level, out_dir, force=force, stream=stream, run_id=run_id)
    except Exception as exc:  # noqa: BLE001 - one figure's failure must not lose the others
        log = out_dir / "logs" / f"{name}.err"
        try:
            log.parent.mkdir(parents=True, exist_ok=True)
            log.write_text(traceback.format_exc())
        except OSError:
            log = Path(tempfile.mkstemp(prefix=f"wavefamily-{name}-", suffix=".err")[1])
            log.write_text(traceback.format_exc())
        res = {"name": name, "status": "failed", "error": f"{type(exc).__name__}: {exc}", "log": str(log)}
        return res
    # a failure log of an earlier run describes a figure that has now succeeded: left in place it
    # would be served as the current state of the folder
    try:
        (out_dir / "logs" / f"{name}.err").unlink(missing_ok=True)
    except OSError:
        pass
    return res


def _tasks(modules: list[str]) -> list[list[str]]:
    """Modules grouped into tasks that may run in parallel: a figure whose source imports another
    figure of the list (it reuses that figure's points, e.g. period_vs_h of rad_curv_vs_h) runs
    after it, in the same task."""
    names = set(modules)
    tasks: list[list[str]] = []
    where: dict[str, int] = {}
    for m in modules:
        deps = [d for d in store.module_closure(m) if d in names and d != m]
        home = next((where[d] for d in deps if d in where), None)
        if home is None:
            tasks.append([m])
            where[m] = len(tasks) - 1
        else:
            tasks[home].append(m)
            where[m] = home
    return tasks


# CPU seconds each figure took from scratch at the quick level (compute_cpu_seconds of the records
# of reproduce --quick --force --jobs 2 on this 2-core machine, 2026-12-17, load ~20: the figure's
# process and its point processes; helical_branch as the 128-link continuation alone costs, the
# run's floor).  work_precision: ~30 CPU s in two units of about equal CPU since its RK4 reference
# runs compiled (was ~150 s).  Used only when the output folder holds no record of a previous run
# at the level (:func:`measured_costs`, which is preferred), to start the longest tasks first;
# never a limit.  A figure not listed counts as COST_DEFAULT.
COST_HINT = {"helical_branch": 150, "work_precision": 30, "obstacles_chaos": 29, "forest_flow": 14,
             "r_vs_l": 11.5, "selection": 6.4, "forest_states": 6.3, "chain_convergence": 5.1, "wave_shapes": 3.8,
             "rad_curv_vs_h": 2.2, "wall_period_vs_h": 2.2, "onset": 0.7, "alpha_vs_e": 0.7, "hydro_alpha": 0.5,
             "wall_multipliers": 0.2, "wall_nearly_flat": 0.2, "prolate": 0.1, "period_vs_h": 0.05}
# CPU seconds of each figure from scratch at the full level: paper_figures/full's records (0.7.0,
# reproduce --full --force --jobs 2 on the idle machine), less what each 0.8.0 change measured on its
# figure at the full level (obstacles_chaos 734 -> 35, wall_nearly_flat 267 -> 172, the forest three
# 956 -> 869, the 128-link helix unit ~370 -> 231, work_precision's 1e-9 bvp trace 391 -> ~30).  As
# COST_HINT: only to start the longest first when the folder holds no record of a previous full run;
# never a limit.  A figure not listed: COST_HINT x 10.
COST_HINT_FULL = {"helical_branch": 390, "hydro_alpha": 341, "wall_period_vs_h": 316, "forest_flow": 264,
                  "forest_states": 263, "work_precision": 180, "wall_nearly_flat": 172, "chain_convergence": 67,
                  "selection": 62, "rad_curv_vs_h": 41, "r_vs_l": 36, "obstacles_chaos": 35, "wave_shapes": 25,
                  "wall_multipliers": 11, "onset": 8, "alpha_vs_e": 7, "prolate": 2.7, "period_vs_h": 2}
#: figures that measure wall times: run alone, after the parallel ones.  None today:
#: work_precision, the one figure that times methods, measures CPU time (time.process_time of the
#: measuring process), which a neighbour on the other core does not enter, so it runs in the pool
EXCLUSIVE: set = set()
COST_DEFAULT = 30.0


def measured_costs(out_dir: Path, level: str) -> dict:
    """CPU seconds each figure took when the last run at ``level`` computed it (``cpu_seconds`` of
    ``logs/last_run.json`` in ``out_dir``; its wall ``seconds`` for a record without them): the
    scheduling hint of the next run, fresher than :data:`COST_HINT`.  CPU, because the wall
    seconds of a shared machine scale with the neighbours' load of the moment, and COST_HINT is in
    CPU seconds too.  Empty if there is no such record (or it cannot be read)."""
    try:
        rec = json.loads((Path(out_dir) / "logs" / "last_run.json").read_text())
        if rec.get("level") != level:
            return {}
        out = {}
        for r in rec.get("figures", []):
            v = r.get("cpu_seconds", r.get("seconds"))
            if r.get("status") == "computed" and isinstance(v, (int, float)):
                out[r["name"]] = float(v)
        return out
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return {}


def _order(tasks: list[list[str]], level: str, measured: dict | None = None) -> list[list[str]]:
    """Longest tasks first (the makespan of greedy scheduling on a few workers): a figure's cost is
    its CPU time in the last run of this level (``measured``, :func:`measured_costs`), else COST_HINT_FULL
    at the full level, else COST_HINT (times 10 at the full level)."""
    measured = measured or {}
    hint = COST_HINT_FULL if level == "full" else {}
    scale = 1.0 if level == "quick" else 10.0

    def one(m):
        n = short_name(m)
        if n in measured:
            return measured[n]
        return hint[n] if n in hint else COST_HINT.get(n, COST_DEFAULT) * scale

    return sorted(tasks, key=lambda t: sum(one(m) for m in t), reverse=True)


def figure_workers(jobs: int, tasks: int) -> int:
    """Worker processes for ``tasks`` independent figure tasks on ``jobs`` cores: 2 jobs (at most
    one per task).  The longest figures (helical_branch, work_precision, the chain sweeps) run
    their independent points in processes of their own (:func:`wavefamily.chain.sweep.map_points`,
    ``jobs`` of them) and wait for them without using a core; with only ``jobs`` figure workers
    the two longest would hold both workers while their points run and every short figure would
    wait behind them.  The operating system shares the cores among the runnable processes, so
    the CPU total is unchanged and the cores stay busy."""
    return max(1, min(2 * jobs, tasks))


def _run_task(task: list[str], level: str, out_dir: str, force: bool, run_id: str, quiet: bool) -> list[dict]:
    return [_run_isolated(m, level, out_dir, force, run_id, quiet) for m in task]


def default_jobs() -> int:
    """Worker processes for independent figures: the CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def run_figures(modules: list[str], level: str, out_dir: Path, force: bool = False, stream=sys.stderr,
                jobs: int = 1, executor=None) -> list[dict]:
    """Run figures; failures are caught, logged and returned, never raised.

    ``jobs`` > 1 (or an ``executor``, any ``concurrent.futures.Executor``) runs independent
    figures in parallel worker processes (:func:`figure_workers`: two per core), longest first, and the independent simulation points
    inside a chain figure on ``jobs`` processes too (:func:`wavefamily.chain.studies.run_points`); a figure whose source imports another
    of the list runs after it in the same worker (it reuses its points); figures in
    :data:`EXCLUSIVE` (figures that time wall seconds; none today) run alone afterwards.  Progress lines go to stderr,
    each prefixed by the figure's name.  Results come back in the order of ``modules``.
    """
    level = choice("level", level, LEVELS)
    jobs = integer("jobs", jobs, 1, 256)
    out_dir = path_writable("out", out_dir)
    # independent points inside a figure (wavefamily.chain.studies) use the same number of worker
    # processes (wavefamily.chain.sweep.point_jobs reads it; forked workers inherit it); a value the
    # user set is kept
    from wavefamily.chain.sweep import JOBS_ENV

    saved_env = os.environ.get(JOBS_ENV)
    if saved_env is None:
        os.environ[JOBS_ENV] = str(jobs)
    try:
        return _run_figures(modules, level, out_dir, force, stream, jobs, executor)
    finally:
        if saved_env is None:
            os.environ.pop(JOBS_ENV, None)


def _run_figures(modules, level, out_dir, force, stream, jobs, executor) -> list[dict]:
    run_id = store.new_run_id()
    by_name: dict[str, dict] = {}
    total = len(modules)
    count = [0]

    def report(res):
        count[0] += 1
        name = res["name"]
        if res["status"] in ("failed", "missing"):
            _say(stream, f"[{name}] {res['status'].upper()}: {res['error']}" + (f" (log: {res['log']})" if "log" in res else ""))
        else:
            where = f" (data in the fallback folder {res['fallback']})" if "fallback" in res else ""
            _say(stream, f"=== {count[0]}/{total} [{name}] {res['status']} in {res['seconds']:.1f} s -> "
                 f"{', '.join(res['files'])}{where}")
        by_name[name] = res

    def serial(task_list):
        for task in task_list:
            for m in task:
                name = short_name(m)
                _say(stream, f"=== figure {count[0] + 1}/{total}: {name}")
                try:
                    report(_run_isolated(m, level, str(out_dir), force, run_id, stream is None))
                except KeyboardInterrupt:
                    _say(stream, f"[{name}] interrupted: finished points are kept in {out_dir / 'cache'}; "
                         "run the same command again to resume")
                    raise

    tasks = _tasks(modules)
    # figures that time methods run alone, after the others: a neighbour on the other core
    # would distort their timings
    alone = [t for t in tasks if any(short_name(m) in EXCLUSIVE for m in t)]
    pooled = [t for t in tasks if t not in alone]
    if executor is None and (jobs == 1 or len(pooled) <= 1):
        serial(pooled)
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        own = executor is None
        workers = figure_workers(jobs, len(pooled))
        ex = ProcessPoolExecutor(max_workers=workers) if own else executor
        try:
            _say(stream, f"=== {sum(map(len, pooled))} figures in {len(pooled)} independent tasks on "
                 f"{workers if own else 'the given executor'} workers"
                 + (f", then {', '.join(short_name(m) for t in alone for m in t)} alone" if alone else ""))
            futures = {ex.submit(_run_task, t, level, str(out_dir), force, run_id, stream is None): t
                       for t in _order(pooled, level, measured_costs(out_dir, level))}
            for fut in as_completed(futures):
                try:
                    results = fut.result()
                except Exception as exc:  # noqa: BLE001 - a worker that died (killed, out of memory)
                    results = [{"name": short_name(m), "status": "failed",
                                "error": f"worker process failed: {type(exc).__name__}: {exc}"}
                               for m in futures[fut] if short_name(m) not in by_name]
                for res in results:
                    report(res)
        except KeyboardInterrupt:
            _say(stream, f"interrupted: finished points are kept in {out_dir / 'cache'}; "
                 "run the same command again to resume")
            if own:
                ex.shutdown(wait=False, cancel_futures=True)
            raise
        finally:
            if own:
                ex.shutdown()
    serial(alone)
    return [by_name[short_name(m)] for m in modules]


def add_run_arguments(parser) -> None:
    """--quick/--full, --out, --force: shared by `reproduce` and `figures`."""
    lvl = parser.add_mutually_exclusive_group()
    lvl.add_argument("--quick", dest="level", action="store_const", const="quick",
                     help="coarse sweeps and shorter chains, a few minutes on 2 cores (default)")
    lvl.add_argument("--full", dest="level", action="store_const", const="full",
                     help="the paper's settings (about half an hour on two cores); resumable")
    parser.set_defaults(level="quick")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder (default: paper_figures)")
    parser.add_argument("--force", action="store_true",
                        help="recompute everything, point memos included (stored data is not reused)")
    parser.add_argument("--jobs", type=argtype(integer, "--jobs", parse=int, lo=1, hi=256), default=None, metavar="N",
                        help="worker processes for independent figures (default: the CPUs available)")


def jobs_of(args) -> int:
    """The --jobs value, validated (default: :func:`default_jobs`)."""
    return default_jobs() if args.jobs is None else integer("--jobs", args.jobs, 1, 256)


def add_arguments(parser) -> None:
    add_run_arguments(parser)
    parser.add_argument("--only", nargs="*", default=[], metavar="NAME", help="restrict to these figures")
    parser.add_argument("--no-report", action="store_true", help="do not write REPORT.md")


def prepare_process() -> tuple[str, str]:
    """The process settings of the figure commands (``reproduce`` and ``figures``):
    one BLAS thread per process (the figures run one process per core already; forked workers
    inherit the limit; OPENBLAS_NUM_THREADS etc. set by the user win), and the compiled chain step
    where it can be built (:mod:`wavefamily.chain.accel`; agrees with the numpy reference to
    rounding) unless the user set WAVEFAMILY_CHAIN_KERNEL, and glibc's heap kept rather than
    trimmed after every free (:func:`wavefamily.hydro._heap.retain_heap`: the allocator's policy
    only, every number the same; forked workers inherit it).  Returns (what was done to the BLAS
    threads, the chain kernel in use)."""
    from wavefamily._threads import limit_blas_threads
    from wavefamily.chain import accel
    from wavefamily.hydro._heap import retain_heap

    blas = limit_blas_threads(1)
    retain_heap()
    if not os.environ.get(accel.KERNEL_ENV):
        usable, why = accel.available()
        os.environ[accel.KERNEL_ENV] = "c" if usable else "numpy"
        if not usable:
            print(f"wavefamily: {why}", file=sys.stderr)
    return blas, os.environ[accel.KERNEL_ENV]


def _cpu_seconds() -> float:
    """CPU seconds of this process and of its finished (reaped) worker processes."""
    import resource

    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def run(args) -> int:
    modules = resolve(args.only)
    out = path_writable("--out", args.out)  # checked (and created) before any computing
    jobs = jobs_of(args)
    blas, kernel = prepare_process()
    t0 = time.perf_counter()
    cpu0 = _cpu_seconds()
    results = run_figures(modules, args.level, out, force=args.force, jobs=jobs)
    seconds = time.perf_counter() - t0
    cpu = _cpu_seconds() - cpu0
    store.write_json(out / "logs" / "last_run.json",
                     {"kind": "run", "level": args.level, "seconds": seconds, "cpu_seconds": cpu, "jobs": jobs,
                      "blas_threads": blas, "chain_kernel": kernel, "force": args.force,
                      "finished_at": store.utc_now(), "environment": store.environment(),
                      "figures": results}, indent=2)
    if not args.no_report:
        from wavefamily.figures.report import kept_results, write_report

        # a run restricted by --only keeps the other figures' rows (from their stored records)
        kept = kept_results(out, args.level, [r["name"] for r in results]) if args.only else []
        path = write_report(out, args.level, results + kept, seconds=seconds)
        print(f"report: {path}", file=sys.stderr)
    bad = [r["name"] for r in results if r["status"] in ("failed", "missing")]
    if bad:
        print(f"wavefamily reproduce: {len(bad)} figure(s) not made: {', '.join(bad)}", file=sys.stderr)
        return 1
    print(f"wavefamily reproduce: {len(results)} figures in {seconds:.0f} s ({cpu:.0f} CPU s on {jobs} "
          f"worker(s))", file=sys.stderr)
    return 0
