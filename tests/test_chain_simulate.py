"""simulate's guards: budgets (wall time, steps) end with a status, never a hang; checkpoints are
verified on resume (garbage bytes, a cut-off file, edited values, wrong JSON types and shapes are
refused with the file named, never served)."""

import json
import zipfile

import numpy as np
import pytest

from wavefamily._validate import ValidationError
from wavefamily.chain import simulate
from wavefamily.chain.simulate import CheckpointError, ChainStatus
from wavefamily.errors import SolverError
from wavefamily.scene import Effects, Filament, Observe, Run, Scene, Steady


def _scene(t_max=4.0):
    # tiny: 12 links, windows of 2 time units at dt = 0.05 (40 steps); alpha only (no period to resolve)
    return Scene(name="ck", filament=Filament(links=12), effects=Effects(dimension=2),
                 run=Run(dt=0.05, t_max=t_max, sample_dt=0.1, window=2.0, steady=Steady(rtol=1e-12)),
                 observe=Observe(quantities=("alpha",)))


def test_a_step_budget_stops_the_run_with_a_status_and_the_last_whole_window():
    # 2 time units per window at dt = 0.05 is 40 steps: a budget of 50 steps allows one window
    with pytest.raises(SolverError, match="budget") as info:
        simulate(_scene(t_max=1000.0), max_steps=50)
    res = info.value.result
    assert res.status is ChainStatus.BUDGET and len(res.windows) == 1
    assert 50 <= res.steps <= 52  # stops within one sample (2 steps) of the cap
    assert np.all(np.isfinite(res.final_state))


def test_a_wall_time_budget_stops_a_long_run_and_reports_progress():
    lines = []
    res = simulate(_scene(t_max=1e6), max_seconds=0.5, progress=lines.append, raise_on_failure=False)
    # t_max = 1e6 would take hours; the budget ends it after ~0.5 s (+ one sample) with a status
    assert res.status is ChainStatus.BUDGET and res.t_end < 1e6 and res.wall_time < 30.0
    assert res.scene.run.t_max == 1e6


@pytest.mark.parametrize("kw, name", [({"max_seconds": 0.0}, "max_seconds"), ({"max_steps": 2.0}, "max_steps"),
                                      ({"progress": 3}, "progress"), ({"initial": np.zeros((3, 2))}, "initial")])
def test_bad_simulate_arguments_name_the_parameter(kw, name):
    with pytest.raises(ValidationError, match=f"^{name} must be"):
        simulate(_scene(), **kw)


def _first_checkpoint(tmp_path):
    ck = tmp_path / "ck.npz"
    simulate(_scene(), checkpoint=ck, raise_on_failure=False)
    assert ck.exists()
    return ck


def _rewrite(ck, edit):
    """Rewrite the npz with ``edit(dict of arrays)`` applied, keeping its stored checksum."""
    with np.load(ck) as z:
        arrays = {k: np.array(z[k]) for k in z.files}
    edit(arrays)
    np.savez(ck, **arrays)


def _garbage(ck):
    ck.write_bytes(b"\x00garbage\xff" * 100)


def _cut(ck):
    ck.write_bytes(ck.read_bytes()[: ck.stat().st_size // 2])


def _edited_state(ck):
    _rewrite(ck, lambda a: a.__setitem__("state_r", a["state_r"] * 1.001))


def _edited_time(ck):
    _rewrite(ck, lambda a: a.__setitem__("meta", np.array(str(a["meta"]).replace('"t": 4.0', '"t": 2.0'))))


def _wrong_type(ck):
    # a well-formed checkpoint (its checksum recomputed) whose metadata is a JSON list
    from wavefamily.chain.simulate import _digest

    def edit(a):
        a["meta"] = np.array(json.dumps([1, 2, 3]))
        a["sha256"] = np.array(_digest(str(a["meta"]), {k: v for k, v in a.items() if k.startswith("state_")}))
    _rewrite(ck, edit)


def _wrong_shape(ck):
    from wavefamily.chain.simulate import _digest

    def edit(a):
        a["state_r"] = a["state_r"][:5]
        a["sha256"] = np.array(_digest(str(a["meta"]), {k: v for k, v in a.items() if k.startswith("state_")}))
    _rewrite(ck, edit)


def _not_a_checkpoint(ck):
    np.savez(ck, x=np.zeros(3))


@pytest.mark.parametrize("damage, why", [
    (_garbage, "cannot be read as an npz archive"), (_cut, "cannot be read as an npz archive"),
    (_edited_state, "its checksum does not match"), (_edited_time, "its checksum does not match"),
    (_wrong_type, "its metadata is not a version-2 record"), (_wrong_shape, "state r has shape"),
    (_not_a_checkpoint, "not a wavefamily checkpoint"),
])
def test_a_damaged_checkpoint_is_refused_with_its_file_named(tmp_path, damage, why):
    ck = _first_checkpoint(tmp_path)
    damage(ck)
    with pytest.raises(CheckpointError, match=f"checkpoint {ck} is unusable: {why}"):
        simulate(_scene(6.0), checkpoint=ck)


def test_a_run_killed_mid_write_leaves_the_previous_checkpoint_whole(tmp_path, monkeypatch):
    # the write goes to a temporary file replaced atomically: a failure during it (as a kill would
    # be) leaves the last complete checkpoint, which still resumes
    ck = _first_checkpoint(tmp_path)
    before = ck.read_bytes()

    def dying_savez(path, **arrays):
        with open(path, "wb") as fh:
            fh.write(b"PK\x03\x04partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez", dying_savez)
    with pytest.raises(KeyboardInterrupt):
        simulate(_scene(6.0), checkpoint=ck)
    assert ck.read_bytes() == before
    monkeypatch.undo()
    res = simulate(_scene(6.0), checkpoint=ck, raise_on_failure=False)
    assert res.t_end == pytest.approx(6.0)


def test_simulate_to_accuracy_meets_the_accuracy_asked_for_and_estimates_its_error():
    from wavefamily.chain.simulate import simulate_to_accuracy

    # the planar 16-link chain at h = 0; its converged values (RK4 dt = 0.002 on the same model, a
    # convergence check: tests/test_chain_integrators.py REFERENCE) are Rc' = 1.62447424, P' = 16.8991185
    ref = {"Rc_mid": 1.6244742435231312, "period": 16.89911852456612}
    s = Scene(name="acc", filament=Filament(links=16), effects=Effects(dimension=2),
              run=Run(t_max=2000.0, window=100.0))
    a = simulate_to_accuracy(s, 1e-3)
    assert a.ok and a.error <= 1e-3 and a.dts[:2] == (0.1, 0.05)
    actual = max(abs(a.result.Rc_mid / ref["Rc_mid"] - 1), abs(a.result.period / ref["period"] - 1))
    # measured: estimate 2.73e-4, actual 2.78e-4 (P'); the O(dt^2) fit is good to a factor 1.5 here
    assert actual <= 1e-3 and 0.67 <= a.error / actual <= 1.5
    with pytest.raises(ValidationError, match="^rtol must be"):
        simulate_to_accuracy(s, 0.0)
