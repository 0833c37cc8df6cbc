"""Sweeps of scenes through any ``concurrent.futures.Executor``, resumable point by point.

:func:`sweep` runs independent points (over h, N, L or any scene field) through an Executor: a
local ``ProcessPoolExecutor`` by default, or whatever the caller passes -- Dask distributed's
``Client.get_executor()``, ``mpi4py.futures.MPIPoolExecutor``, a ``ThreadPoolExecutor`` -- so a
cluster takes the same sweep with no code change.  :func:`continuation_sweep` runs dependent
points in order, each starting from the previous point's final state (hysteresis: sweep h up
and then down).

Each finished point is written at once, atomically, as a sealed record of
:mod:`wavefamily.store` in ``OUT/point-<key>.json`` holding its scene, the source fingerprint of
the simulator (:data:`SOURCES`), the environment, the result summary and the final state.  A
sweep that is killed resumes where it stopped: points whose record verifies (checksum) and
whose key matches (same scene, same simulator source) are read back, not recomputed; a damaged
record is recomputed with a :class:`wavefamily.store.StoreWarning` naming the file;
``force=True`` recomputes every point.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wavefamily import store
from wavefamily.scene import Scene

__all__ = ["sweep", "continuation_sweep", "map_points", "point_jobs", "SweepPoint", "point_path", "SOURCES",
           "JOBS_ENV"]

#: environment variable naming the worker processes for independent points when a caller passes
#: no executor (``wavefamily reproduce --jobs N`` sets it for its figures); unset: 1 (serial)
JOBS_ENV = "WAVEFAMILY_POINT_JOBS"

#: the modules whose source (with everything they import) keys a point
SOURCES = ("wavefamily.chain.simulate", "wavefamily.chain.sweep")


@dataclass(frozen=True)
class SweepPoint:
    """One finished point: its scene, the result summary (``ChainResult.summary()``), the final
    state (shape (N, d)) and whether this call computed it (False: read from disk)."""

    scene: Scene
    summary: dict
    final_state: np.ndarray
    computed: bool


def _fingerprint() -> str:
    return store.fingerprint(*SOURCES)


def _key(scene: Scene, tag: str) -> dict:
    return {"scene": scene.to_dict(), "tag": tag, "fingerprint": _fingerprint()}


def point_path(out_dir: Path, scene: Scene, tag: str = "") -> Path:
    """The file of one point: its key is the scene, the tag and the simulator's source fingerprint."""
    return Path(out_dir) / f"point-{store.key_of(_key(scene, tag))}.json"


def _write_point(path: Path, scene: Scene, summary: dict, final_state: np.ndarray, tag: str = "",
                 run: str = "") -> None:
    from wavefamily import __version__

    store.write_json(path, {"kind": "sweep-point", "key": _key(scene, tag), "scene": scene.to_dict(),
                            "fingerprint": _fingerprint(), "version": __version__, "run": run,
                            "created": store.utc_now(), "environment": store.environment(),
                            "summary": summary, "final_state": np.asarray(final_state).tolist()})


def _read_point(path: Path, scene: Scene, tag: str = "", run: str | None = None) -> SweepPoint | None:
    expect = {"key": _key(scene, tag)}
    if run is not None:  # force: only what this run wrote
        expect["run"] = run
    rec = store.read_json(path, expect=expect)
    if rec is None:
        return None
    try:
        state = np.array(rec["final_state"], dtype=float)
        return SweepPoint(scene=scene, summary=dict(rec["summary"]), final_state=state, computed=False)
    except (KeyError, TypeError, ValueError):
        return None


def _run_point(scene_dict: dict, path: str, initial: list | None, tag: str = "", run: str = "") -> dict:
    # top-level so that process pools can pickle it; imports here keep workers light
    from wavefamily.chain.simulate import simulate

    scene = Scene.from_dict(scene_dict)
    res = simulate(scene, initial=None if initial is None else np.array(initial), raise_on_failure=False)
    _write_point(Path(path), scene, res.summary(), res.final_state, tag=tag, run=run)
    return {"summary": res.summary(), "final_state": res.final_state.tolist()}


def point_jobs(max_workers: int | None = None) -> int:
    """Worker processes for independent points: ``max_workers`` if given, else the integer in the
    environment variable :data:`JOBS_ENV` (``reproduce --jobs N`` sets it), else 1 (serial)."""
    if max_workers is not None:
        return max(1, int(max_workers))
    raw = os.environ.get(JOBS_ENV, "").strip()
    try:
        return max(1, int(raw)) if raw else 1
    except ValueError:
        return 1


def map_points(fn, tasks, on_done, *, executor: Executor | None = None, max_workers: int | None = None) -> None:
    """Run ``fn(*args)`` for each ``(tag, args)`` of ``tasks`` and call ``on_done(tag, value)`` as
    each finishes, in the calling process (where the results are stored, one at a time).

    The one parallel driver of the chain studies: ``executor`` (any ``concurrent.futures.Executor``;
    ``fn`` must then be a top-level function with picklable arguments) or, without one, a local
    ``ProcessPoolExecutor`` of :func:`point_jobs` (``max_workers``) workers, created and shut down
    here; one worker (or one task) runs serially in this process, in the order given.  Tasks are
    submitted in the order given (put the longest first).  An exception of ``fn`` propagates.
    """
    tasks = list(tasks)
    jobs = point_jobs(max_workers)
    if executor is None and (jobs <= 1 or len(tasks) <= 1):
        for tag, args in tasks:
            on_done(tag, fn(*args))
        return
    own = executor is None
    ex = ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) if own else executor
    try:
        futures = {ex.submit(fn, *args): tag for tag, args in tasks}
        for fut in as_completed(futures):
            on_done(futures[fut], fut.result())
    except BaseException:
        if own:  # an interrupt or a failed point: do not wait for the others
            ex.shutdown(wait=False, cancel_futures=True)
            own = False
        raise
    finally:
        if own:
            ex.shutdown()


class _Progress:
    def __init__(self, total, progress):
        self.total, self.progress, self.t0, self.done, self.computed = total, progress, time.perf_counter(), 0, 0

    def tick(self, point: SweepPoint):
        self.done += 1
        self.computed += point.computed
        if self.progress is None:
            return
        elapsed = time.perf_counter() - self.t0
        rate = elapsed / max(1, self.computed)
        left = rate * (self.total - self.done)
        s = point.summary
        self.progress(f"[sweep] {self.done}/{self.total} {point.scene.name}: {s['status']} Rc'={s['Rc_mid']} "
                      f"P'={s['period']} (simulated t = {s['t_end']:g}; {elapsed:.0f} s, ~{left:.0f} s left)")


def sweep(scenes, out_dir, *, executor: Executor | None = None, max_workers: int | None = None,
          progress=None, force: bool = False) -> list[SweepPoint]:
    """Run independent scenes through an Executor; finished points are kept on disk.

    Parameters
    ----------
    scenes : sequence of Scene
    out_dir : path
        Folder of the point files (created).
    executor : concurrent.futures.Executor, optional
        Any Executor (its ``submit`` must accept a top-level function and JSON-like arguments).
        Default: a ``ProcessPoolExecutor(max_workers)`` created and shut down here.
    progress : callable(str), optional
        Called once per finished point (points done, simulated time, time left).
    force : bool
        Recompute every point, even where a verified record exists.

    Returns
    -------
    list of SweepPoint, in the order of ``scenes``.
    """
    scenes = list(scenes)
    out_dir = Path(out_dir)
    points: list[SweepPoint | None] = [None] * len(scenes)
    bar = _Progress(len(scenes), progress)
    run = store.new_run_id()
    todo = []
    for i, sc in enumerate(scenes):
        points[i] = None if force else _read_point(point_path(out_dir, sc), sc)
        if points[i] is None:
            todo.append(i)
        else:
            bar.tick(points[i])

    def done(i, out):
        points[i] = SweepPoint(scenes[i], out["summary"], np.array(out["final_state"]), True)
        bar.tick(points[i])

    map_points(_run_point, [(i, (scenes[i].to_dict(), str(point_path(out_dir, scenes[i])), None, "", run))
                            for i in todo], done, executor=executor,
               max_workers=(os.cpu_count() or 1) if max_workers is None else max_workers)
    return points


def continuation_sweep(scenes, out_dir, *, progress=None, tag: str = "continuation",
                       force: bool = False) -> list[SweepPoint]:
    """Run scenes in order, each from the previous point's final state (the first from its own
    initial condition); resumable like :func:`sweep`.  Used for hysteresis (h up, then down).
    ``force`` recomputes every point (a point recomputed in this call is then reused by none but it)."""
    scenes = list(scenes)
    bar = _Progress(len(scenes), progress)
    run = store.new_run_id()
    points, prev_state = [], None
    for i, sc in enumerate(scenes):
        # the key includes the position in the chain of states: the same scene reached from
        # another predecessor is another point
        ptag = f"{tag}:{i}:{store.key_of([s.to_dict() for s in scenes[:i]])}"
        path = point_path(out_dir, sc, tag=ptag)
        pt = None if force else _read_point(path, sc, tag=ptag)
        if pt is None:
            out = _run_point(sc.to_dict(), str(path), None if prev_state is None else prev_state.tolist(), ptag, run)
            pt = SweepPoint(sc, out["summary"], np.array(out["final_state"]), True)
        points.append(pt)
        bar.tick(pt)
        prev_state = pt.final_state
    return points
