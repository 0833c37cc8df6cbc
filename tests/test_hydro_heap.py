"""wavefamily.hydro._heap.retain_heap: the allocator keeps its heap (fewer page faults), the numbers stay
the same bit for bit.  Run in a fresh interpreter (the policy is per process)."""
import subprocess
import sys
import textwrap

import pytest

CODE = textwrap.dedent("""
    import resource, numpy as np
    from wavefamily.hydro.flow import fluid_velocity
    from wavefamily.hydro._heap import retain_heap
    rng = np.random.default_rng(0)
    Y = rng.normal(size=(256, 3)) * 5; Y[:, 0] = np.abs(Y[:, 0]) - 0.4
    P = rng.normal(size=(64, 3)) * 5; P[:, 0] = np.abs(P[:, 0]) - 0.9
    F = rng.normal(size=(256, 3))
    def run():
        f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        for _ in range(3):
            U = fluid_velocity(P, Y, F, 0.5, 0.1, wall=-1.0)
        return U, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0
    run()
    U0, before = run()
    status = retain_heap()
    run()
    U1, after = run()
    print(status, before, after, bool(np.array_equal(U0, U1)), retain_heap())
""")


def test_retain_heap_same_numbers_fewer_page_faults():
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, timeout=120,
                         env={"PATH": "/usr/bin:/bin", "PYTHONPATH": sys.path[0] or ".", "OMP_NUM_THREADS": "1"})
    assert out.returncode == 0, out.stderr
    status, before, after, same, again = out.stdout.split(maxsplit=4)
    if status.startswith("unavailable"):
        pytest.skip(f"no glibc mallopt here: {status}")
    assert status == "set" and again.strip() == "already set" and same == "True"
    # measured ~9600 minor faults for 3 calls before, ~250 after (the temporaries are reused from the heap);
    # asserted: at least 4x fewer
    assert int(after) * 4 <= int(before), (before, after)
