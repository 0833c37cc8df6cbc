"""Mixing by a forest: passive tracers in the flow a tethered forest drives, against forest density.

One point (:func:`mixing_spec`, :func:`mixing_point`) is a forest of :mod:`wavefamily.chain.collective`
(3-D, the paper's filaments C = 20, f_k = 2, nu = b = 1, tethered on a square lattice of the plane z = 0,
flow h along z, local drag + soft steric repulsion, the stacked step ``ForestLocalEuler``): after a
warm-up ``t_warm`` its bead positions and bead forces are recorded every ``sample_dt`` for ``t_track``,
and passive tracers started in the forest's central lattice cell are advected through the flow those
forces drive (:func:`wavefamily.hydro.flow.advect_tracers`): the regularised-Stokeslet sum with the
images of a no-slip wall at the tethering plane z = 0 (Blake; the cortex the filaments are anchored in).
The coupling is one way (the filaments move with the local drag; their forces drive the tracers' flow),
and the tracers see only the filaments' disturbance flow, not the uniform drive v_s k of Eq. microtubule.

From the tracer paths, :func:`msd_analysis`: the time-origin-averaged mean-square displacement
MSD(tau) = < |X(t + tau) - X(t)|^2 > (over origins t and tracers), its log-log slope (the exponent
nu of MSD ~ tau^nu) and the effective diffusivity D_eff = MSD / (2 d tau) (d = 3) averaged over the
fit window, both with error bars from independent blocks of tracers; the regime is "ballistic"
(nu >= 1.5), "diffusive-like" (0.5 < nu < 1.5) or "trapped" (nu <= 0.5).  The same for the
dispersion (``*_disp``: displacements relative to the tracers' mean displacement, which removes the
common drift the forest's mean force drives) and the drift speed itself.

:func:`mixing_sweep` runs points through :func:`wavefamily.chain.sweep.map_points` (any
``concurrent.futures`` executor); each finished point is a sealed :mod:`wavefamily.store` memo, so a
kill loses only the points in progress.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from wavefamily import store
from wavefamily._validate import Budget, BudgetExceeded, ValidationError, integer, real

__all__ = ["mixing_spec", "mixing_point", "msd_analysis", "lag_msd", "mixing_sweep", "regime", "SOURCES"]

#: the modules whose source (with their imports) keys a stored point
SOURCES = ("wavefamily.hydro.mixing",)

#: tracers start at these heights (in b) above the no-slip plane
HEIGHTS = (0.5, 5.5)

#: regime thresholds on the MSD exponent nu (MSD ~ tau^nu)
BALLISTIC, TRAPPED = 1.5, 0.5


def mixing_spec(*, spacing: float, n_side: int = 4, links: int = 16, h: float = 0.3, dt: float = 0.02,
                t_warm: float = 60.0, t_track: float = 120.0, sample_dt: float = 0.25, tracers: int = 64,
                blocks: int = 8, sigma: float = 1.0, strength: float = 20.0, seed: int = 0,
                max_seconds: float | None = None) -> dict:
    """A validated mixing point (JSON-able; without ``max_seconds`` it is the store key).

    ``spacing``, ``n_side``, ``links``, ``h``, ``dt``, ``sigma``, ``strength``, ``seed``: the forest
    (:func:`wavefamily.chain.collective.point_spec`, lattice layout, 3-D); ``t_warm``: the run before
    recording; ``t_track``: the recorded (and tracer) time, samples every ``sample_dt`` (also the
    tracers' midpoint step); ``tracers`` (a multiple of ``blocks``) start uniformly (seeded) in the
    central lattice cell at heights x + 1 in :data:`HEIGHTS` above the no-slip plane; ``sample_dt`` must be a
    whole multiple of ``dt``; ``blocks``: groups of tracers for the error bars
    (at least 2).
    """
    from wavefamily.chain.collective import point_spec

    forest = point_spec(layout="lattice", n_side=n_side, spacing=spacing, links=links, h=h, dimension=3, dt=dt,
                        t_max=real("t_warm", t_warm, 0.0, lo_open=True), sample_dt=dt, sigma=sigma,
                        strength=strength, seed=seed)
    spec: dict = {"forest": forest, "t_track": real("t_track", t_track, 0.0, lo_open=True),
            "sample_dt": real("sample_dt", sample_dt, dt), "tracers": integer("tracers", tracers, 2, 100000),
            "blocks": integer("blocks", blocks, 2, 1000)}
    ratio = spec["sample_dt"] / forest["dt"]
    if abs(ratio - round(ratio)) > 1e-9 * ratio:  # the recorder samples every round(sample_dt / dt) steps
        raise ValidationError("sample_dt", sample_dt, f"a whole multiple of dt = {forest['dt']}")
    if spec["tracers"] % spec["blocks"]:
        raise ValidationError("tracers", tracers, f"a multiple of blocks = {blocks}")
    if spec["t_track"] < 8 * spec["sample_dt"]:
        raise ValidationError("t_track", t_track, f"at least 8 sample_dt = {8 * spec['sample_dt']}")
    if max_seconds is not None:
        spec["max_seconds"] = real("max_seconds", max_seconds, 0.0, lo_open=True)
    return spec


def lag_msd(paths: np.ndarray, max_lag: int | None = None, *, drift: bool = False) -> np.ndarray:
    """Time-origin-averaged squared displacement per tracer: shape (K + 1, m), row k = lag k samples.

    ``paths``: (S, m, d) positions at equally spaced times; ``max_lag`` K (default S // 2, so that
    every lag averages over at least half the record's origins). Row 0 is 0.  ``drift=True``: the
    displacement relative to the tracers' mean displacement over the same origin and lag (the
    dispersion, which a common drift does not enter).
    """
    P = np.asarray(paths, dtype=float)
    S = P.shape[0]
    K = S // 2 if max_lag is None else integer("max_lag", max_lag, 1, S - 1)
    out = np.zeros((K + 1, P.shape[1]))
    for k in range(1, K + 1):
        d = P[k:] - P[:-k]
        if drift:
            d = d - d.mean(axis=1, keepdims=True)
        out[k] = np.einsum("smk,smk->m", d, d) / (S - k)
    return out


def regime(nu: float) -> str:
    """The regime of an MSD exponent: ballistic (>= 1.5), trapped (<= 0.5), else diffusive-like."""
    if not math.isfinite(nu):
        return "undetermined"
    return "ballistic" if nu >= BALLISTIC else "trapped" if nu <= TRAPPED else "diffusive-like"


def msd_analysis(tau: np.ndarray, msd_per_tracer: np.ndarray, *, blocks: int = 8, window: tuple = (0.5, 1.0),
                 dim: int = 3) -> dict:
    """Exponent and effective diffusivity of an MSD over a window of lags, with block error bars.

    Parameters
    ----------
    tau : (K + 1,) lags (tau[0] = 0);  msd_per_tracer : (K + 1, m) (:func:`lag_msd`)
    blocks : number of equal blocks of tracers (consecutive columns) for the error bars
    window : (lo, hi) fractions of the largest lag: the fit window [lo tau_K, hi tau_K]
    dim : the d of D_eff = MSD / (2 d tau)

    Returns
    -------
    dict: ``nu`` (least-squares slope of log MSD against log tau over the window, of the mean over all
    tracers), ``nu_err`` (standard error of the block slopes' mean), ``D_eff`` (the window mean of
    MSD / (2 d tau)), ``D_err`` (the blocks' standard error), ``regime`` (:func:`regime` of nu),
    ``window`` (the lags used) and ``msd_end`` (MSD at the largest lag).
    """
    tau = np.asarray(tau, dtype=float)
    M = np.asarray(msd_per_tracer, dtype=float)
    blocks = integer("blocks", blocks, 2)
    if M.shape[1] % blocks:
        raise ValidationError("blocks", blocks, f"a divisor of the tracer count {M.shape[1]}")
    lo, hi = window
    sel = (tau >= lo * tau[-1]) & (tau <= hi * tau[-1]) & (tau > 0)
    if sel.sum() < 3:
        raise ValidationError("window", window, "a window holding at least 3 positive lags")

    def fit(m):
        m = np.maximum(m[sel], 1e-300)
        nu = np.polyfit(np.log(tau[sel]), np.log(m), 1)[0]
        return float(nu), float(np.mean(m / (2 * dim * tau[sel])))

    nu, D = fit(M.mean(axis=1))
    per = np.array([fit(b.mean(axis=1)) for b in np.split(M, blocks, axis=1)])
    se = per.std(axis=0, ddof=1) / math.sqrt(blocks)
    return {"nu": nu, "nu_err": float(se[0]), "D_eff": D, "D_err": float(se[1]), "regime": regime(nu),
            "window": [float(tau[sel][0]), float(tau[sel][-1])], "msd_end": float(M[-1].mean())}


def _tracer_starts(spec: dict, anchors: np.ndarray, wall: float) -> np.ndarray:
    f = spec["forest"]
    s, n = f["spacing"], f["n_side"]
    c = anchors[:, 1:].mean(axis=0)
    half = 0.5 * s if n > 1 else 0.5 * f["links"]
    rng = np.random.default_rng(1000 + f["seed"])
    m = spec["tracers"]
    yz = c + rng.uniform(-half, half, (m, 2))
    x = wall + rng.uniform(*HEIGHTS, m)
    return np.column_stack([x, yz])


def _forest(f: dict):
    """The forest of a point: the paper's filament with the wall of Eq. wallforce (no-slip plane x = -1),
    tethers at x = 0 on the sheared lattice (0, spacing (i + j / n), spacing j) of the wall-parallel plane,
    started straight along the flow axis z; steric as :mod:`wavefamily.chain.collective`."""
    import wavefamily as wf
    from wavefamily.chain.simulate import model_of
    from wavefamily.chain.steric import Steric

    sc = wf.paper_scene(links=f["links"], dimension=3, h=f["h"], wall=True)
    m = model_of(sc)
    n, s = f["n_side"], f["spacing"]
    # a sheared lattice (row j shifted by j s / n along y; cell area s^2 as the square lattice's): a
    # filament started straight along z then passes beside, not through, the tethers downstream of it
    anchors = np.array([(0.0, s * (i + j / n), s * j) for i in range(n) for j in range(n)])
    F = len(anchors)
    steric = Steric(np.repeat(np.arange(F), m.N), np.tile(np.arange(m.N), F), f["sigma"], f["strength"])
    return m, anchors, np.tile([0.0, 0.0, 1.0], (F, 1)), steric, -float(sc.effects.wall.width)


def mixing_point(spec: dict) -> dict:
    """Run one point (:func:`mixing_spec`): the forest, its recorded flow, the tracers, the MSD analysis.

    Top level, JSON in and JSON out (any executor can run it).  Returns ``status`` ("done", or the
    failing stage's "budget" / "step_failed"), F, ``density`` (tethers per L^2), the lag times ``tau``
    and mean MSD ``msd`` (over all tracers), the block MSDs ``msd_blocks`` ((blocks, K + 1)), the
    :func:`msd_analysis` numbers, ``min_bead_height`` (lowest bead above the no-slip plane over the
    record; beads below the bead radius a are lifted to a for the flow only, counted in
    ``lifted_beads``), ``mean_speed`` (tracers' mean speed over the record), and the seconds of each stage.
    """
    from wavefamily.chain.collective import density
    from wavefamily.chain.forest import simulate_forest
    from wavefamily.hydro._heap import retain_heap
    from wavefamily.hydro.flow import advect_tracers

    retain_heap()  # the allocator keeps its heap: the same numbers, less system CPU (wavefamily.hydro._heap)

    f = spec["forest"]
    budget_s = spec.get("max_seconds")
    t0 = time.perf_counter()
    left = (lambda: None) if budget_s is None else (lambda: max(1e-3, budget_s - (time.perf_counter() - t0)))
    m, anchors, dirs, steric, wall = _forest(f)
    F = len(anchors)
    st = steric if F > 1 else None
    out = {"F": F, "density": density(f), "spacing": f["spacing"]}
    warm = simulate_forest([m] * F, anchors, dirs, drag="local", steric=st, dt=f["dt"], t_max=f["t_max"],
                           sample_dt=f["t_max"], snapshot_every=10 ** 9, amplitude=f["amplitude"], seed=f["seed"],
                           max_seconds=left(), raise_on_failure=False)
    if not warm.ok:
        return dict(out, status=warm.status, stage="warm-up")
    res = simulate_forest([m] * F, anchors, dirs, drag="local", steric=st, dt=f["dt"], t_max=spec["t_track"],
                          sample_dt=spec["sample_dt"], snapshot_every=1, initial=warm.final["r"],
                          max_seconds=left(), raise_on_failure=False)
    t_sim = time.perf_counter() - t0
    if not res.ok:
        return dict(out, status=res.status, stage="record")
    a = 0.5 * m.b  # the RPY calibration of wavefamily.hydro.filament: a = b/2, eta = nu b / (6 pi a)
    eta = m.nu * m.b / (6 * math.pi * a)
    X = np.array(res.snapshots)
    hmin = float(X[..., 0].min() - wall)
    low = X[..., 0] - wall < a
    X[..., 0] = np.maximum(X[..., 0], wall + a * (1 + 1e-9))  # fluid_velocity needs beads strictly above a
    starts = _tracer_starts(spec, anchors, wall)
    tb = Budget(max_units=X.shape[0] + 1, max_seconds=left(), unit="tracer steps").start()
    tr = advect_tracers(starts, res.snapshot_times, X, res.forces, a, eta, wall=wall, normal=0, budget=tb,
                        raise_on_failure=False)
    if tr.status != "done":
        return dict(out, status=tr.status, stage="tracers")
    M = lag_msd(tr.paths)
    step = float(tr.times[1] - tr.times[0])  # the recorded sample interval
    tau = step * np.arange(M.shape[0])
    an = msd_analysis(tau, M, blocks=spec["blocks"])
    Md = lag_msd(tr.paths, drift=True)
    dn = {f"{k}_disp": v for k, v in msd_analysis(tau, Md, blocks=spec["blocks"]).items() if k != "window"}
    K = M.shape[0] - 1
    drift = float(np.linalg.norm((tr.paths[K:] - tr.paths[:-K]).mean(axis=(0, 1))) / tau[-1])
    dX = np.diff(tr.paths, axis=0)
    speed = float(np.linalg.norm(dX, axis=2).mean() / step)
    return dict(out, status="done", tau=tau.tolist(), msd=M.mean(axis=1).tolist(), msd_disp=Md.mean(axis=1).tolist(),
                drift_speed=drift, **dn,
                msd_blocks=[b.mean(axis=1).tolist() for b in np.split(M, spec["blocks"], axis=1)],
                min_bead_height=hmin, lifted_beads=int(low.sum()), mean_speed=speed,
                final_heights=[float(tr.paths[-1][:, 0].min() - wall), float(tr.paths[-1][:, 0].max() - wall)],
                seconds_forest=t_sim, seconds_tracers=time.perf_counter() - t0 - t_sim, **an)


def _key(spec: dict) -> dict:
    return {k: v for k, v in spec.items() if k != "max_seconds"}


def mixing_sweep(specs, out_dir, *, executor=None, max_workers: int | None = None, progress=None,
                 force: bool = False, memo: store.Memo | None = None) -> list[dict]:
    """Run mixing points through :func:`wavefamily.chain.sweep.map_points`; each finished point is stored.

    Parameters
    ----------
    specs : sequence of :func:`mixing_spec` dicts
    out_dir : folder of the point memos (``wavefamily.store.Memo``, keyed by the spec without its
        budget and the source fingerprint of :data:`SOURCES`); ignored when ``memo`` is given
    executor, max_workers : as :func:`wavefamily.chain.sweep.map_points`
    progress : callable(str), one line per finished point
    force : recompute every point
    memo : a ``wavefamily.store.Memo`` to use instead (e.g. a figure's)

    Returns
    -------
    list of dict (:func:`mixing_point`'s output plus ``spec`` and ``computed``), in the order of ``specs``.
    Only points with status "done" are stored (one stopped by its budget is recomputed next call).
    """
    from wavefamily.chain.sweep import map_points

    specs = [dict(s) for s in specs]
    for s in specs:
        if not isinstance(s, dict) or "forest" not in s:
            raise ValidationError("specs", s, "dicts made by mixing_spec()")
    if memo is None:
        memo = store.Memo(Path(out_dir), store.fingerprint(*SOURCES), force=force)
    got: list = [None] * len(specs)
    todo = []
    for i, s in enumerate(specs):
        expect = {"key": _key(s), "fingerprint": memo.fingerprint}
        if memo.force:  # only what this run wrote
            expect["run"] = memo.run_id
        rec = store.read_json(memo.path(_key(s)), expect=expect)
        if rec is not None and isinstance(rec.get("value"), dict):
            memo.hits += 1
            got[i] = dict(rec["value"], computed=False)
        else:
            todo.append(i)
    t0 = time.perf_counter()

    def on_done(i, out):
        if out["status"] == "done":
            memo(_key(specs[i]), lambda: out)
        got[i] = dict(out, computed=True)
        if progress is not None:
            extra = (f"nu = {out['nu']:.2f}, D_eff = {out['D_eff']:.3g} +- {out['D_err']:.2g} ({out['regime']})"
                     if out["status"] == "done" else f"stopped at {out.get('stage')}")
            progress(f"[mixing] spacing {out['spacing']:g} (F = {out['F']}): {out['status']}, {extra} "
                     f"({time.perf_counter() - t0:.0f} s in this call)")

    order = sorted(todo, key=lambda i: specs[i]["forest"]["spacing"])  # densest (slowest steric) first
    map_points(mixing_point, [(i, (specs[i],)) for i in order], on_done, executor=executor, max_workers=max_workers)
    for s, g in zip(specs, got):
        g["spec"] = s
    return got
