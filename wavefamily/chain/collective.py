"""Collective states of a forest: order parameters, the pattern each run shows, and density sweeps.

A run of :func:`wavefamily.chain.forest.simulate_forest` (F filaments, local drag + steric, or a
dense mobility) records every filament's rotation phase phi_j(t) (the angle of its middle link's
tangent in the plane (c0, c1) of the first two coordinates: (x, y) in 3-D, (x, z) in 2-D), its free
end ("tip") and the fraction of beads in steric contact.  :func:`order_parameters` reduces it, over
the window ``t >= t_from`` (default: the second half of the run), to

* ``coherence`` ``R = |<exp(i phi_j)>_j|`` (time mean): phase coherence of the rotations, 1 when all
  rotate in phase, ~0.886 / sqrt(F) for independent phases;
* ``polar`` ``|<u_j>|`` and ``nematic`` ``|<exp(2 i theta_j)>|`` of the tip directions u_j = (tip - anchor)
  in the plane (angle theta_j): aligned filaments;
* ``omega`` (F,): each filament's mean rotation rate (slope of its unwrapped phase), and
  ``rate_ratio`` = ``<|omega_j|> / |omega_free|`` against one free filament of the same model:
  jamming slows rotation;  ``spin`` = ``|<sign omega_j>|``: do they turn the same way;
* ``contacts``: the mean fraction of beads with a steric partner;
* ``swirl`` = ``sum_j (a_j - c) x v_j / sum_j |a_j - c| |v_j|`` (time mean), the circulation of the tip
  velocities v_j about the forest's centre c (a_j the tethers): +-1 for a rigid collective vortex,
  0 for uniform motion (all in phase) or independent spirals.

:func:`classify` turns them into the patterns of the issue -- "independent spirals", "jammed",
"phase-locked", "aligned", "swirl", "disordered" -- each from the numbers with the thresholds it
names (:data:`THRESHOLDS`); the noise floor of the F-filament means is 2 / sqrt(F) (independent phases give
~0.886 / sqrt(F) with a spread ~0.46 / sqrt(F)).

:func:`phase_sync` is the few-filament view of the same phases: pairwise differences, the Kuramoto
order parameter R(t), frequency and phase locking, the locked pattern (in phase, antiphase, splay, ...)
and the locking time (scripts/forest_sync_many.py).

:func:`collective_sweep` runs points (lattice spacings or random densities, seeds) through
:func:`wavefamily.chain.sweep.map_points` (any ``concurrent.futures.Executor``: a process pool,
dask's ``Client.get_executor()``, ``mpi4py.futures.MPIPoolExecutor``); the calling process writes
each finished point at once as a sealed :mod:`wavefamily.store` record (``OUT/collective-<key>.json``,
keyed by the point's parameters and the source fingerprint of this module), so a killed sweep or a
killed worker loses only the points in progress: the next call reads the finished ones back.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from wavefamily import store
from wavefamily._validate import Budget, BudgetExceeded, ValidationError, choice, integer, real

__all__ = ["order_parameters", "classify", "THRESHOLDS", "phase_sync", "SYNC_TOLERANCES", "point_spec", "run_point", "collective_sweep",
           "free_rate", "point_file"]

#: thresholds of :func:`classify` (``floor`` = max(2 / sqrt(F), ordered) is above the noise of a mean of F phases)
THRESHOLDS = {"jammed_rate": 0.5, "free_rate_band": 0.2, "free_contacts": 0.02, "ordered": 0.3}


def _plane_angle(v):
    return np.arctan2(v[..., 1], v[..., 0])


def order_parameters(res, *, omega_free: float | None = None, t_from: float | None = None) -> dict:
    """Order parameters of a forest run over t >= t_from (default: the second half).

    Parameters
    ----------
    res : ForestResult (with ``tips`` and ``anchors``; ``contacts`` when it had a steric term)
    omega_free : rotation rate of one free filament of the same model (:func:`free_rate`), for
        ``rate_ratio``; None: ``rate_ratio`` is None.

    Returns
    -------
    dict of floats (time means over the window) -- coherence, polar, nematic, swirl, spin, contacts,
    rate_ratio, mean_abs_omega -- and arrays: omega (F,), and the time series over the whole run
    ``series`` = {t, coherence, polar, swirl, contacts} (S,) each.
    """
    t = np.asarray(res.times, dtype=float)
    ph = np.asarray(res.phases, dtype=float)  # (S, F), unwrapped
    tips = np.asarray(res.tips, dtype=float)  # (S, F, d)
    anc = np.asarray(res.anchors, dtype=float)  # (F, d)
    S, F = ph.shape
    if S < 4:
        raise ValidationError("res", f"<ForestResult with {S} samples>", "a run with at least 4 samples")
    t_from = 0.5 * t[-1] if t_from is None else real("t_from", t_from, 0.0, t[-2])
    win = t >= t_from
    z = np.exp(1j * ph)
    coherence = np.abs(z.mean(axis=1))
    u = tips[..., :2] - anc[None, :, :2]
    theta = _plane_angle(u)
    un = u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), 1e-300)
    polar = np.linalg.norm(un.mean(axis=1), axis=-1)
    nematic = np.abs(np.exp(2j * theta).mean(axis=1))
    v = np.gradient(tips[..., :2], t, axis=0)  # (S, F, 2) tip velocities in the plane
    rel = anc[None, :, :2] - anc[:, :2].mean(axis=0)
    cross = rel[..., 0] * v[..., 1] - rel[..., 1] * v[..., 0]
    norm = (np.linalg.norm(rel, axis=-1) * np.linalg.norm(v, axis=-1)).sum(axis=1)
    swirl = np.where(norm > 0, cross.sum(axis=1) / np.where(norm > 0, norm, 1.0), 0.0)
    tw = t[win]
    omega = np.polyfit(tw - tw[0], ph[win], 1)[0] if win.sum() >= 2 else np.full(F, np.nan)
    omega = np.atleast_1d(omega)
    contacts = None if res.contacts is None else np.asarray(res.contacts, dtype=float)
    mean_abs = float(np.mean(np.abs(omega)))
    out = {
        "F": int(F), "t_from": float(t_from), "t_end": float(t[-1]),
        "coherence": float(coherence[win].mean()), "polar": float(polar[win].mean()),
        "nematic": float(nematic[win].mean()), "swirl": float(swirl[win].mean()),
        "spin": float(abs(np.mean(np.sign(omega)))), "mean_abs_omega": mean_abs,
        "contacts": 0.0 if contacts is None else float(contacts[win].mean()),
        "rate_ratio": None if omega_free is None else mean_abs / abs(float(omega_free)),
        "omega": omega,
        "series": {"t": t, "coherence": coherence, "polar": polar, "swirl": swirl,
                   "contacts": np.zeros(S) if contacts is None else contacts},
    }
    return out


def classify(op: dict) -> dict:
    """The patterns a run shows, each computed from the order parameters ``op`` (:func:`order_parameters`).

    floor = max(2 / sqrt(F), THRESHOLDS["ordered"]):

    * "jammed": rate_ratio < 0.5 (the filaments turn at less than half the free rate);
    * "phase-locked": coherence > floor (the rotations keep a common phase);
    * "aligned": polar > floor (the tips point one way on average);
    * "swirl": ``|swirl| > floor`` (the tips circulate about the centre);
    * "independent spirals": none of those, ``|rate_ratio - 1| <= 0.2`` and ``contacts <= 0.02``;
    * "disordered": none of those either (interacting, no order);
    * "unclassified": F <= 4 (the floor is >= 0.9: no room for a verdict).

    Returns {"patterns": [...], "floor": float, "why": {pattern: the inequality with its numbers}}.
    """
    F = int(op["F"])
    floor = max(2.0 / math.sqrt(F), THRESHOLDS["ordered"])
    if floor >= 0.9:
        return {"patterns": ["unclassified"], "floor": floor,
                "why": {"unclassified": f"F = {F}: the noise floor 2 / sqrt(F) = {floor:.3f} leaves no room for order"}}
    why = {}
    rr = op.get("rate_ratio")
    if rr is not None and rr < THRESHOLDS["jammed_rate"]:
        why["jammed"] = f"rate_ratio {rr:.3f} < {THRESHOLDS['jammed_rate']}"
    if op["coherence"] > floor:
        why["phase-locked"] = f"coherence {op['coherence']:.3f} > {floor:.3f}"
    if op["polar"] > floor:
        why["aligned"] = f"polar {op['polar']:.3f} > {floor:.3f}"
    if abs(op["swirl"]) > floor:
        why["swirl"] = f"|swirl| {abs(op['swirl']):.3f} > {floor:.3f}"
    if not why:
        if rr is not None and abs(rr - 1.0) <= THRESHOLDS["free_rate_band"] and op["contacts"] <= THRESHOLDS["free_contacts"]:
            why["independent spirals"] = (f"|rate_ratio - 1| = {abs(rr - 1):.3f} <= {THRESHOLDS['free_rate_band']}, "
                                          f"contacts {op['contacts']:.3f} <= {THRESHOLDS['free_contacts']}")
        else:
            why["disordered"] = (f"no order above {floor:.3f}; rate_ratio {rr if rr is None else round(rr, 3)}, "
                                 f"contacts {op['contacts']:.3f}")
    return {"patterns": list(why), "floor": floor, "why": why}


# ---- synchronisation of a few filaments ---------------------------------------------------------------

#: tolerances of :func:`phase_sync`: a pair is locked when |<exp(i dphi)>| over the window exceeds ``lock``
#: (a phase difference whose spread is below ~0.3 rad); a locked pattern's mean differences are matched to
#: 0 / pi / an even splay within ``pattern`` rad; the locking time is when every pair stays within ``settle``
#: rad of its final difference
SYNC_TOLERANCES = {"lock": 0.95, "pattern": 0.3, "settle": 0.2}


def _wrap(x):
    return (np.asarray(x) + np.pi) % (2.0 * np.pi) - np.pi


def phase_sync(times, phases, *, t_from: float | None = None, omega_free: float | None = None) -> dict:
    """Synchronisation of F >= 2 rotating filaments from their unwrapped phases (issue 12).

    Parameters
    ----------
    times : array (S,);  phases : array (S, F) (e.g. ``ForestResult.phases``: the angle of each
        filament's middle tangent, :func:`wavefamily.chain.forest.tangent_phase`)
    t_from : start of the window of the verdicts (default: the last 20 % of the run)
    omega_free : the rate of one free filament (for ``rate_ratio`` and the "jammed" verdict)

    Returns
    -------
    dict with
      ``pairs`` [(i, j)], ``dphi`` (S, P) wrapped phi_i - phi_j of every pair i < j;
      ``kuramoto`` (S,) R(t) = |<exp(i phi_j)>_j| (1: all in phase; 0: balanced, e.g. splay or antiphase pairs);
      ``lock`` (P,) |<exp(i dphi)>| over the window (1: constant difference); ``dphi_late`` (P,) its angle;
      ``omega`` (F,) rotation rates over the window (slopes), ``rate_ratio`` <|omega|> / |omega_free|;
      ``drift`` = (max omega - min omega) x window length, and ``frequency_locked`` (drift <= settle: no
      pair's difference drifts by more than SYNC_TOLERANCES["settle"] over the window);
      ``locked`` (phase-locked: frequency-locked and every pair's lock > SYNC_TOLERANCES["lock"]);
      ``R_late``: mean R over the window;
      ``pattern`` of a frequency-locked run, from the late mean differences: "in phase" (every late
      difference within tol of 0), "antiphase" (every difference 0 or pi, some pi), "splay" (F >= 3:
      the late phases, sorted, step by 2 pi / F within tol: a travelling wave), "locked" (another
      constant pattern), each with " (loose)" appended when some pair's lock is <= SYNC_TOLERANCES["lock"]
      (the mean pattern holds, the differences fluctuate about it); "drifting" (not frequency-locked);
      "jammed" when rate_ratio < 0.5 (phases that barely move are trivially constant) whatever the phases do;
      ``locking_time``: for a phase-locked run, the first sample time after which every pair stays within
      SYNC_TOLERANCES["settle"] of its late difference (None if not locked, or if the differences still
      wander by more than that at the end).
    """
    t = np.asarray(times, dtype=float)
    ph = np.asarray(phases, dtype=float)
    if ph.ndim != 2 or ph.shape[0] != t.size or ph.shape[1] < 2:
        raise ValidationError("phases", f"<array of shape {ph.shape}>", f"an array (S, F) with S = {t.size}, F >= 2")
    S, F = ph.shape
    if S < 4:
        raise ValidationError("times", f"<{S} samples>", "at least 4 samples")
    t_from = t[0] + 0.8 * (t[-1] - t[0]) if t_from is None else real("t_from", t_from, t[0], t[-2])
    win = t >= t_from
    tol = SYNC_TOLERANCES
    pairs = [(i, j) for i in range(F) for j in range(i + 1, F)]
    dphi = np.stack([_wrap(ph[:, i] - ph[:, j]) for i, j in pairs], axis=1)
    zl = np.exp(1j * dphi[win]).mean(axis=0)
    lock = np.abs(zl)
    late = np.angle(zl)
    R = np.abs(np.exp(1j * ph).mean(axis=1))
    tw = t[win]
    omega = np.atleast_1d(np.polyfit(tw - tw[0], ph[win], 1)[0])
    rate_ratio = None if omega_free is None else float(np.mean(np.abs(omega)) / abs(float(omega_free)))
    span = float(tw[-1] - tw[0]) if tw.size else 0.0
    drift = float((omega.max() - omega.min()) * span)  # how far the fastest pair's difference drifts over the window
    frequency_locked = drift <= tol["settle"]
    locked = bool(frequency_locked and np.all(lock > tol["lock"]))
    pattern = "drifting"
    if frequency_locked:
        off = _wrap(np.array([0.0] + [late[pairs.index((0, j))] for j in range(1, F)]) * -1.0)  # phi_j - phi_0
        near0 = np.abs(_wrap(late)) <= tol["pattern"]
        nearpi = np.abs(_wrap(late - np.pi)) <= tol["pattern"]
        srt = np.sort(np.mod(off, 2 * np.pi))
        gaps = np.diff(np.concatenate([srt, [srt[0] + 2 * np.pi]]))
        if np.all(near0):
            pattern = "in phase"
        elif np.all(near0 | nearpi):
            pattern = "antiphase"
        elif F >= 3 and np.all(np.abs(gaps - 2 * np.pi / F) <= tol["pattern"]):
            pattern = "splay"
        else:
            pattern = "locked"
        if not locked:
            pattern += " (loose)"
    if rate_ratio is not None and rate_ratio < THRESHOLDS["jammed_rate"]:
        pattern = "jammed"
    locking_time = None
    if locked:
        far = np.any(np.abs(_wrap(dphi - late[None, :])) > tol["settle"], axis=1)
        idx = np.nonzero(far)[0]
        locking_time = float(t[0]) if idx.size == 0 else (float(t[idx[-1] + 1]) if idx[-1] + 1 < S else None)
    return {"F": int(F), "pairs": pairs, "dphi": dphi, "kuramoto": R, "lock": lock, "dphi_late": late,
            "locked": locked, "frequency_locked": bool(frequency_locked), "drift": drift, "R_late": float(R[win].mean()), "omega": omega, "rate_ratio": rate_ratio,
            "pattern": pattern, "locking_time": locking_time, "t_from": float(t_from)}


# ---- points and sweeps ------------------------------------------------------------------------------

LAYOUTS = ("lattice", "random")


def point_spec(*, layout: str = "lattice", n_side: int = 4, spacing: float = 8.0, count: int | None = None,
               extent: float | None = None, min_distance: float = 1.0, links: int = 16, h: float = 0.3,
               dimension: int = 3, dt: float = 0.02, t_max: float = 200.0, sample_dt: float = 0.5,
               sigma: float = 1.0, strength: float = 20.0, seed: int = 0, amplitude: float = 0.01,
               frames: int = 0, max_seconds: float | None = None) -> dict:
    """A validated point of a collective sweep (a JSON-able dict; the store key of its result).

    layout "lattice": n_side x n_side tethers ``spacing`` apart (3-D; a row of n_side in 2-D);
    "random": ``count`` tethers uniformly in [0, extent]^2, at least ``min_distance`` apart (seeded).
    The filaments are the paper's (C = 20, f_k = 2, nu = b = 1) with ``links`` links and flow h along
    z, started straight along z with a seeded transverse perturbation (``amplitude``, ``seed``);
    steric sigma, strength (keep dt strength / (nu b / 2) < 1: the explicit steric step).
    ``frames`` > 0: keep the bead positions every ``frames`` samples (the last 60 such frames) for an
    animation.  ``max_seconds``: the point's wall-time budget (not part of the key).
    """
    layout = choice("layout", layout, LAYOUTS)
    spec = {"layout": layout, "links": integer("links", links, 4, 100000), "h": real("h", h, -1.0, 1.0, lo_open=True, hi_open=True),
            "dimension": choice("dimension", dimension, (2, 3)), "dt": real("dt", dt, 0.0, lo_open=True),
            "t_max": real("t_max", t_max, 0.0, lo_open=True), "sample_dt": real("sample_dt", sample_dt, 0.0, lo_open=True),
            "sigma": real("sigma", sigma, 0.0, lo_open=True), "strength": real("strength", strength, 0.0),
            "seed": integer("seed", seed, 0), "amplitude": real("amplitude", amplitude, 0.0)}
    if frames:
        spec["frames"] = integer("frames", frames, 0)
    if layout == "lattice":
        spec.update(n_side=integer("n_side", n_side, 1, 1000), spacing=real("spacing", spacing, 0.0, lo_open=True))
    else:
        spec.update(count=integer("count", count, 1, 100000), extent=real("extent", extent, 0.0, lo_open=True),
                    min_distance=real("min_distance", min_distance, 0.0))
    if spec["sample_dt"] < spec["dt"]:
        raise ValidationError("sample_dt", sample_dt, f"at least dt = {spec['dt']}")
    if max_seconds is not None:
        spec["max_seconds"] = real("max_seconds", max_seconds, 0.0, lo_open=True)
    return spec


def _build(spec: dict):
    import wavefamily as wf
    from wavefamily.chain.forest import _random_anchors, lattice_anchors
    from wavefamily.chain.simulate import model_of
    from wavefamily.chain.steric import Steric

    d = spec["dimension"]
    m = model_of(wf.paper_scene(links=spec["links"], dimension=d, h=spec["h"]))
    if spec["layout"] == "lattice":
        anchors = lattice_anchors(spec["n_side"], spec["n_side"] if d == 3 else 1, spec["spacing"], d)
    else:
        anchors = _random_anchors({"count": spec["count"], "extent": spec["extent"],
                                   "min_distance": spec["min_distance"], "seed": spec["seed"]}, d)
    F = len(anchors)
    steric = Steric(np.repeat(np.arange(F), m.N), np.tile(np.arange(m.N), F), spec["sigma"], spec["strength"])
    z = np.zeros(d)
    z[-1] = 1.0
    return m, anchors, np.tile(z, (F, 1)), steric


def density(spec: dict) -> float:
    """Tethers per L^2 (L = links b, the filament length): (L / spacing)^2 on a lattice (L / spacing in
    2-D), count L^2 / extent^2 for a random field; 0 for a single filament."""
    L = float(spec["links"])
    if spec["layout"] == "lattice" and spec["n_side"] == 1:
        return 0.0  # one filament: no neighbours
    if spec["layout"] == "lattice":
        return (L / spec["spacing"]) ** (2 if spec["dimension"] == 3 else 1)
    return spec["count"] * L ** 2 / spec["extent"] ** 2


def free_rate(links: int = 16, h: float = 0.3, dimension: int = 3, dt: float = 0.02, t_max: float = 200.0,
              sample_dt: float = 0.5, seed: int = 0, amplitude: float = 0.01) -> float:
    """Rotation rate of one free filament (the same model, no neighbours) over the second half of a run
    of ``t_max``: the reference of ``rate_ratio``."""
    spec = point_spec(layout="lattice", n_side=1, spacing=1.0, links=links, h=h, dimension=dimension, dt=dt,
                      t_max=t_max, sample_dt=sample_dt, seed=seed, amplitude=amplitude)
    return float(run_point(spec, keep_series=False)["omega"][0])


def run_point(spec: dict, keep_series: bool = True) -> dict:
    """Run one point (local drag + steric; stacked step, :class:`ForestLocalEuler`) and reduce it.

    Top-level and JSON in, JSON out, so that any executor can run it.  Returns the point's status,
    steps, wall time, F, density, the order parameters (without rate_ratio: the sweep adds it from its
    free-filament point) and, with ``keep_series``, their time series and the final tip positions.
    A run that spends its ``max_seconds`` returns status "budget" with what it has.
    """
    from wavefamily.chain.forest import simulate_forest
    from wavefamily.hydro._heap import retain_heap

    retain_heap()  # the allocator keeps its heap: the same numbers, less system CPU (wavefamily.hydro._heap)
    m, anchors, dirs, steric = _build(spec)
    F = len(anchors)
    res = simulate_forest([m] * F, anchors, dirs, drag="local", steric=steric if F > 1 else None, dt=spec["dt"],
                          t_max=spec["t_max"], sample_dt=spec["sample_dt"], snapshot_every=spec.get("frames") or 10 ** 9,
                          amplitude=spec["amplitude"], seed=spec["seed"], max_seconds=spec.get("max_seconds"),
                          raise_on_failure=False)
    out = {"status": res.status, "steps": int(res.steps), "wall_time": float(res.wall_time), "F": F,
           "density": density(spec), "anchors": anchors.tolist()}
    if len(res.times) >= 4:
        op = order_parameters(res)
        series = op.pop("series")
        out.update({k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in op.items()})
        if keep_series:
            out["series"] = {k: np.asarray(v).tolist() for k, v in series.items()}
            out["final_tips"] = res.tips[-1].tolist()
    if spec.get("frames"):
        out["frame_times"] = res.snapshot_times[-60:].tolist()
        out["frames"] = res.snapshots[-60:].tolist()
    return out


def point_file(out_dir, spec: dict) -> Path:
    """The file of one point: key = its parameters (without the budget) and this module's source fingerprint."""
    return Path(out_dir) / f"collective-{store.key_of(_key(spec))}.json"


def _key(spec: dict) -> dict:
    return {"spec": {k: v for k, v in spec.items() if k != "max_seconds"},
            "fingerprint": store.fingerprint("wavefamily.chain.collective")}


def collective_sweep(specs, out_dir, *, executor=None, max_workers: int | None = None, progress=None,
                     force: bool = False, max_seconds: float | None = None) -> list[dict]:
    """Run points (:func:`point_spec`) through :func:`wavefamily.chain.sweep.map_points`; keep each on disk.

    Parameters
    ----------
    specs : sequence of dict (:func:`point_spec`)
    out_dir : folder of the point files (created)
    executor : any ``concurrent.futures.Executor`` (dask ``Client.get_executor()``, mpi4py's
        ``MPIPoolExecutor``, a ``ProcessPoolExecutor``); default: map_points' local pool of
        ``max_workers`` (or WAVEFAMILY_POINT_JOBS) processes, serial when 1.
    progress : callable(str), one line per finished point
    force : recompute every point
    max_seconds : wall-time budget of the whole call, checked as points finish: when spent,
        :class:`wavefamily.errors.SolverError` is raised with the list (None for points not done)
        attached as ``.result``; every finished point is stored, so a re-run resumes

    Returns
    -------
    list of dict (:func:`run_point`'s output plus ``spec``, ``computed``, ``patterns`` and, with a free
    filament point of the same model among the specs, ``rate_ratio``), in the order of ``specs``.
    A point is written by the calling process as it finishes (:mod:`wavefamily.store`, atomic, sealed);
    points whose records verify are read back, not recomputed.
    """
    from wavefamily.chain.sweep import map_points

    specs = [dict(s) for s in specs]
    for s in specs:
        if not isinstance(s, dict) or "layout" not in s:
            raise ValidationError("specs", s, "dicts made by point_spec()")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    budget = Budget(max_seconds=max_seconds, unit="points", progress=None).start()
    run = store.new_run_id()
    got: list = [None] * len(specs)
    todo = []
    for i, s in enumerate(specs):
        rec = None if force else store.read_json(point_file(out_dir, s), expect={"key": _key(s)})
        if rec is not None:
            got[i] = dict(rec["result"], computed=False)
        else:
            todo.append(i)
    t0 = time.perf_counter()
    done_count = [len(specs) - len(todo)]

    def on_done(i, out):
        from wavefamily import __version__

        store.write_json(point_file(out_dir, specs[i]), {
            "kind": "collective-point", "key": _key(specs[i]), "spec": specs[i], "run": run,
            "version": __version__, "created": store.utc_now(), "environment": store.environment(), "result": out})
        got[i] = dict(out, computed=True)
        done_count[0] += 1
        if progress is not None:
            progress(f"[collective] {done_count[0]}/{len(specs)} F={out['F']} density={out['density']:.3g}: "
                     f"{out['status']} ({out['wall_time']:.0f} s; {time.perf_counter() - t0:.0f} s in this call)")
        budget.tick(0)

    # longest first: the most filaments and the longest runs
    order = sorted(todo, key=lambda i: -_cost(specs[i]))
    try:
        map_points(run_point, [(i, (specs[i],)) for i in order], on_done, executor=executor, max_workers=max_workers)
    except BudgetExceeded as exc:
        from wavefamily.errors import SolverError

        raise SolverError(f"collective_sweep: {exc}; {sum(g is not None for g in got)} of {len(specs)} points "
                          f"stored in {out_dir} (call again to resume)", got) from None
    free = {}
    for s, g in zip(specs, got):
        if g["F"] == 1 and g.get("omega"):
            free[_model_of_spec(s)] = g["omega"][0]
    for s, g in zip(specs, got):
        g["spec"] = s
        w = free.get(_model_of_spec(s))
        if w is not None and g.get("mean_abs_omega") is not None:
            g["rate_ratio"] = g["mean_abs_omega"] / abs(w)
        if g.get("coherence") is not None:
            g["patterns"] = classify(g)["patterns"]
    return got


def _model_of_spec(s):
    return (s["links"], s["h"], s["dimension"], s["dt"], s["t_max"], s["sample_dt"])


def _cost(s):
    F = s["n_side"] ** (2 if s["dimension"] == 3 else 1) if s["layout"] == "lattice" else s["count"]
    return F * s["links"] * s["t_max"] / s["dt"]
