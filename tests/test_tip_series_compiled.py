"""tip_series by the compiled sampling loop against its per-sample reference (issue 14: the wall study's
long tip series, sampled every step, cost ~270 us a step through the per-sample flow maps)."""

import numpy as np
import pytest


@pytest.mark.parametrize("every", [1, 5])
def test_compiled_tip_series_matches_the_per_sample_path(monkeypatch, every):
    from wavefamily.chain import accel
    from wavefamily.dynamics.diagnostics import tip_series
    from wavefamily.orbits.wall import wall_scene

    ok, why = accel.available()
    if not ok:
        pytest.skip(why)
    monkeypatch.setenv(accel.KERNEL_ENV, "c")
    sc = wall_scene(64, 0.42)  # the wall study's scene (SBDF2, dt 0.02, wall and flow)
    kw = dict(t_transient=3.0, t_max=12.0, sample_dt=every * sc.run.dt)
    fast = tip_series(sc, **kw)
    ref = tip_series(sc, _compiled=False, **kw)
    assert fast.status == ref.status == "done" and np.array_equal(fast.times, ref.times)
    assert fast.times.size == round(12.0 / (every * sc.run.dt))
    # the same compiled step in both; the reference rebuilds the step's derived state from (r, r_old)
    # at each sample: rounding only (measured: identical to the bit), bounded here by 1e-12 of the scale
    scale = np.max(np.abs(ref.tip))
    assert np.max(np.abs(fast.tip - ref.tip)) <= 1e-12 * scale
    assert np.max(np.abs(fast.end_angle - ref.end_angle)) <= 1e-12
    assert np.max(np.abs(fast.final_state - ref.final_state)) <= 1e-12 * scale
