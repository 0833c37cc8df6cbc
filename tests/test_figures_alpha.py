"""Figures of the analytic core: compute on small params, plot, and the optional BVP overlay."""

import numpy as np
import pytest

from wavefamily.figures import _framework as fw
from wavefamily.figures import alpha_vs_e, prolate


@pytest.fixture
def ctx(tmp_path):
    return fw.Context("t", tmp_path / "cache", stream=None)


def test_alpha_vs_e_compute_and_plot(ctx, tmp_path):
    # the closed-form part of the figure; the BVP overlay (the same quick branches that
    # tests/test_continuation_waves.py::test_quick_planar_branch checks, a minute of continuation)
    # is in the slow test below
    p = dict(alpha_vs_e.params("quick"), n_per_branch=60, n_mp_check=6, bvp_level=None)
    data = alpha_vs_e.compute(p, ctx)
    t = data.tables["closed_form"]
    e, a = t["energy_ratio"], t["alpha"]
    assert set(t["branch"]) == {"librating", "rotating"}
    assert np.all((e > -1) & (e != 1)) and np.all(np.abs(a) < 1)
    # the mpmath check inside the figure: below the accuracy contract of alpha (1e-13)
    assert data.meta["max_error_vs_mpmath"] < 1e-13
    assert data.meta["max_error_naive_formula"] > 1e-9  # the naive form visibly fails on this grid
    assert "level_note" in data.meta and len(data.comparisons) == 5
    # the fifth is an erratum (the printed form is -<cos theta>)
    assert [c.agrees for c in data.comparisons] == [True, True, True, True, False]
    stem = tmp_path / "alpha_vs_e"
    alpha_vs_e.plot(data, stem)
    assert stem.with_suffix(".png").stat().st_size > 10_000 and stem.with_suffix(".pdf").exists()


@pytest.mark.slow
def test_alpha_vs_e_bvp_overlay(ctx, tmp_path):
    p = dict(alpha_vs_e.params("quick"), n_per_branch=60, n_mp_check=6)
    data = alpha_vs_e.compute(p, ctx)
    assert len(data.comparisons) == 6 and data.comparisons[5].agrees is True
    # BVP points by continuation at tol 1e-6 (quick): alpha to 1e-6 of the closed form is what tol
    # 1e-6 buys (docs/bvp.md work-precision); 1e-5 leaves room for the mesh the driver picks
    assert data.meta["bvp_max_relative_deviation"] < 1e-5 and data.tables["bvp"]["alpha"].size >= 10


def test_alpha_vs_e_round_trips_through_csv_and_plots_with_a_bvp_table(ctx, tmp_path):
    # plot() works from the stored data alone, with the optional BVP table beside it (one plot for both)
    p = dict(alpha_vs_e.params("quick"), n_per_branch=40, n_mp_check=3, bvp_level=None)
    data = alpha_vs_e.compute(p, ctx)
    fw.write_data(data, tmp_path, "alpha_vs_e", {"key": "k"})
    back, _ = fw.read_data(tmp_path, "alpha_vs_e")
    np.testing.assert_array_equal(back.tables["closed_form"]["alpha"], data.tables["closed_form"]["alpha"])
    tables = dict(back.tables, bvp={"energy_ratio": np.array([-0.5, 2.0]), "alpha": np.array([-0.74, 0.135])})
    stem = tmp_path / "again"
    alpha_vs_e.plot(fw.FigureData(tables=tables, meta=back.meta), stem)
    assert stem.with_suffix(".png").stat().st_size > 10_000


def test_prolate_compute_and_plot(ctx, tmp_path):
    p = dict(prolate.params("quick"), n_per_period=80)
    data = prolate.compute(p, ctx)
    rot, lib = data.tables["rotating"], data.tables["librating"]
    # the rotating wave turns back (w_z takes both signs), the librating one does not
    assert rot["w_z"].min() < 0 < rot["w_z"].max() and lib["w_z"].max() < 0
    # the filament is the integral of w: its length per period equals the period in sigma
    seg = np.hypot(np.diff(rot["z"]), np.diff(rot["x"])).sum()
    assert seg == pytest.approx(rot["sigma"][-1], rel=1e-3)  # polyline of 241 points: O(h^2) short
    assert [c.agrees for c in data.comparisons] == [True, True, True]
    assert 1e-3 < data.meta["cycloid_gap_over_halfwidth"] < 0.5
    stem = tmp_path / "prolate"
    prolate.plot(data, stem)
    assert stem.with_suffix(".png").stat().st_size > 10_000 and stem.with_suffix(".pdf").exists()


def test_cycloid_gap_is_zero_for_a_cycloid():
    # the comparison's own yardstick: a true prolate cycloid has gap ~0 to itself
    r, d = 0.3, 0.9
    t = np.linspace(0, 2 * np.pi, 2001)
    gap, ratio = prolate._cycloid_gap(r * t - d * np.sin(t), -d * np.cos(t), 2 * np.pi * r)
    assert gap < 1e-3 and ratio == pytest.approx(d / r, rel=1e-9)


def test_figures_alpha_group_writes_everything(tmp_path, monkeypatch):
    # `wavefamily figures alpha`: both figures as PNG + PDF, their tables as CSV, records as JSON.
    # The BVP overlay is left out here (test_alpha_vs_e_compute_and_plot runs it): the group's
    # files are the same, at a tenth of the cost
    from wavefamily.figures.reproduce import resolve, run_figures

    quick = alpha_vs_e.params
    monkeypatch.setattr(alpha_vs_e, "params", lambda level: dict(quick(level), bvp_level=None))

    res = run_figures(resolve(["alpha"]), "quick", tmp_path, stream=None)
    assert [r["status"] for r in res] == ["computed", "computed"]
    for name, tables in (("prolate", ("rotating", "librating")), ("alpha_vs_e", ("closed_form", "mp_check"))):
        assert (tmp_path / f"{name}.png").exists() and (tmp_path / f"{name}.pdf").exists()
        assert (tmp_path / "data" / f"{name}.json").exists()
        for t in tables:
            assert (tmp_path / "data" / f"{name}__{t}.csv").exists()
