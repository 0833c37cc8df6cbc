"""Checkpoints inside one long lyapunov run (issue 11): a run killed mid-way resumes from its last
checkpoint and ends with the exponents of an uninterrupted run."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import wavefamily as wf
from wavefamily.orbits import ODESystem

ROOT = Path(__file__).resolve().parents[1]

LORENZ = textwrap.dedent("""
    import sys, numpy as np, wavefamily as wf
    from wavefamily.orbits import ODESystem

    def lorenz(x):
        return np.array([10.0 * (x[1] - x[0]), x[0] * (28.0 - x[2]) - x[1], x[0] * x[1] - 8.0 / 3.0 * x[2]])

    def run(checkpoint=None, every=60.0, **kw):
        return wf.lyapunov(ODESystem(lorenz, 3, steps=10), 3, t_transient=5.0, t_max=kw.pop("t_max", 60.0), tau=0.1,
                           start=[1.0, 1.0, 1.0], n_blocks=10, vectorized=True, checkpoint=checkpoint, checkpoint_every=every, **kw)

    if __name__ == "__main__":
        run(sys.argv[1], every=0.05)
""")


def _load(tmp_path):
    src = tmp_path / "lorenz_ck.py"
    src.write_text(LORENZ)
    sys.path.insert(0, str(tmp_path))
    try:
        import importlib
        mod = importlib.import_module("lorenz_ck")
        importlib.reload(mod)
        return src, mod
    finally:
        sys.path.remove(str(tmp_path))


@pytest.mark.slow
def test_killed_run_resumes_to_the_same_exponents(tmp_path):
    # A subprocess runs Lorenz (k = 3, 650 tangent intervals, ~1 s) writing a checkpoint every
    # 0.05 s; it is killed (SIGKILL) once a checkpoint with measured time exists; the resumed run
    # here must end with the uninterrupted run's exponents and error bars to rounding (1e-12
    # relative: the same arithmetic from the same stored doubles; JSON keeps every bit of a float).
    src, mod = _load(tmp_path)
    ck = tmp_path / "run.ck.json"
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, str(src), str(ck)], env=env, cwd=str(tmp_path))
    from wavefamily import store
    t0 = time.time()
    killed_at = None
    while time.time() - t0 < 120:
        time.sleep(0.05)
        if proc.poll() is not None:
            break
        rec = store.read_json(ck, warn=False) if ck.exists() else None
        if rec is not None and rec["state"]["done"] > 20:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            killed_at = rec["state"]["done"]
            break
    assert killed_at is not None, "the subprocess ended before it could be killed: lengthen t_max"
    resumed = mod.run(ck)
    assert resumed.info["resumed_from"]["time_measured"] > 0
    assert resumed.info["resumed_from"]["next_j"] < 600  # it did resume mid-run, not at the end
    plain = mod.run(None)
    assert resumed.status.code == plain.status.code == "done"
    assert np.allclose(resumed.exponents, plain.exponents, rtol=1e-12, atol=1e-12)
    assert np.allclose(resumed.errors, plain.errors, rtol=1e-12, atol=1e-12)
    assert resumed.flow_maps == plain.flow_maps and resumed.times.size == plain.times.size
    # a finished checkpoint is served again without computing
    again = mod.run(ck)
    assert np.array_equal(again.exponents, resumed.exponents) and again.info["resumed_from"]["next_j"] == 600


def test_budget_stop_resumes_and_other_inputs_are_not_resumed(tmp_path):
    # A run stopped by its flow-map budget writes a checkpoint; the same call with no budget
    # continues from it to the uninterrupted exponents (to rounding); a call with other inputs
    # (another seed) does not use it.
    src, mod = _load(tmp_path)
    ck = tmp_path / "b.ck.json"
    part = mod.run(ck, t_max=10.0, max_flow_maps=200, raise_on_failure=False)
    assert part.status.code == "budget" and 0 < part.t_measured < 10.0
    full = mod.run(ck, t_max=10.0)
    plain = mod.run(None, t_max=10.0)
    assert full.info["resumed_from"]["time_measured"] == pytest.approx(part.t_measured)
    assert np.allclose(full.exponents, plain.exponents, rtol=1e-12, atol=1e-12)
    other = mod.run(ck, t_max=10.0, seed=3)
    assert "resumed_from" not in other.info
