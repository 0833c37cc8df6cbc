"""Shared pieces of the bead-chain figures: the shared point cache and table helpers.

All chain figures memo their simulation points in one cache folder (``cache/chain_points``,
beside the figure's own), keyed by the full scene: Fig. RadCurvVSh and Fig. PeriodVSh run the
same simulations, so the second reuses the first's points.
"""

from __future__ import annotations

import numpy as np

from wavefamily.chain.studies import StudySettings
from wavefamily.figures._framework import Context

POINT_COLUMNS = ("h", "links", "Rc_mid", "Rc_mid_err", "period", "period_err", "alpha", "alpha_err", "t_end",
                 "wall_time")


def points_context(ctx: Context) -> Context:
    """A Context whose memos live in the shared ``chain_points`` folder (same stream)."""
    return ctx.shared("chain_points", "wavefamily.chain.studies")  # keyed by the source that simulates


def table(points: list[dict]) -> dict:
    """Columns of POINT_COLUMNS (None -> inf) plus ``ok`` (1 if the run reached its steady state)."""
    cols = {c: np.array([np.inf if p.get(c) is None else p[c] for p in points], dtype=float) for c in POINT_COLUMNS}
    cols["ok"] = np.array([1.0 if p["status"] == "steady" else 0.0 for p in points])
    return cols


def settings_of(params: dict) -> StudySettings:
    """The study settings named in a figure's params."""
    return StudySettings(integrator=params["integrator"], dt=params["dt"], t_max=params["t_max"],
                         window=params["window"], rtol=params["rtol"], seed=params["seed"])


def run_note(params: dict) -> str:
    return (f"initial condition: straight along k with seeded transverse noise (rms 0.01 rad, seed "
            f"{params.get('seed', 0)}); integrator {params['integrator']} dt = {params['dt']}; each run "
            f"stops when Rc_mid, P and alpha change by < {params['rtol']:g} between consecutive windows of "
            f"{params['window']:g} time units (at most t_max = {params['t_max']:g}); values are the last window's "
            "means over whole periods")
