"""Mixing against forest density (issue 12): the full level's points of figures/forest_flow.py, run on
their own (``--quick``: the quick level's; ``--check``: the densest full point again at twice the tracer
step, sample_dt = 0.5, against the full point's numbers: the error of the midpoint tracer step, which
at the full level's 0.25 is about a quarter of that, the step being second order).

Each finished point is a wavefamily.store memo in OUT (default forest_out/mixing; keyed by the point and
the source fingerprint of wavefamily.hydro.mixing), so a kill loses only the points in progress; the
points run through wavefamily.chain.sweep.map_points (``--jobs J`` processes).

    OMP_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 10 python3 scripts/forest_mixing.py [OUT] [--jobs J] [--quick] [--check] [--spacings S1,S2] [--report]
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from wavefamily.figures.forest_flow import mixing_markdown, mixing_specs
from wavefamily.hydro.mixing import mixing_spec, mixing_sweep

import _args


def main():
    A = _args.parse(__doc__, "forest_out/mixing", jobs=True,
                    subsets={"--spacings": (float, "a subset of the points, e.g. a second process for other points: 8,16")},
                    flags={"--quick": "the quick level's points", "--check": "the densest point at twice the tracer step",
                           "--report": "only the table of the points stored in OUT"})
    jobs, only, out = A.jobs, A.spacings, A.out
    specs = mixing_specs("quick" if A.quick else "full")
    if A.report:  # the table of the points stored in OUT (any source fingerprint: each is printed)
        report(out)
        return
    if only is not None:
        specs = [s for s in specs if s["forest"]["spacing"] in only]
    if A.check:
        base = specs[-1]
        f = base["forest"]
        specs = [mixing_spec(spacing=f["spacing"], n_side=f["n_side"], t_warm=f["t_max"], t_track=base["t_track"],
                             sample_dt=base["sample_dt"] * 2, tracers=base["tracers"], blocks=base["blocks"])]
    pts = mixing_sweep(specs, out, max_workers=jobs, progress=lambda s: print(s, flush=True))
    done = [g for g in pts if g["status"] == "done"]
    for g in pts:
        print(f"spacing {g['spacing']:g} sample_dt {g['spec']['sample_dt']:g}: {g['status']}, min bead height "
              f"{g.get('min_bead_height', float('nan')):.3f} b, lifted bead-snapshots {g.get('lifted_beads')}, "
              f"seconds forest {g.get('seconds_forest', 0):.0f} tracers {g.get('seconds_tracers', 0):.0f}")
    if done:
        print()
        print(mixing_markdown(done))


def report(out):
    """Print the table of every verified point memo in OUT (checksums checked by wavefamily.store), with the
    source fingerprint that computed it (points of several processes of one source, or of an older source)."""
    from pathlib import Path

    from wavefamily import store

    pts = []
    for path in sorted(Path(out).glob("memo-*.json")):
        rec = store.read_json(path)
        if rec is None or not isinstance(rec.get("value"), dict):
            continue
        g = dict(rec["value"], spec=rec["key"])
        # points computed before mixing_spec required sample_dt to be a whole multiple of dt: the recorder
        # sampled every round(sample_dt / dt) steps (0.25 / 0.02 -> 12 steps = 0.24) while tau was built on
        # sample_dt.  The stored MSD values are right at their samples; rebuild tau on the actual interval:
        # the MSD numbers again from the stored block curves (exact: equal blocks), the dispersion's D, the
        # drift and the mean speed rescaled by sample_dt / actual (each is a length^2 or length over tau).
        dt = rec["key"]["forest"]["dt"]
        actual = round(rec["key"]["sample_dt"] / dt) * dt
        fix = rec["key"]["sample_dt"] / actual
        if abs(fix - 1) > 1e-9:
            import numpy as np

            from wavefamily.hydro.mixing import msd_analysis

            B = np.array(g["msd_blocks"]).T
            g.update(msd_analysis(actual * np.arange(B.shape[0]), B, blocks=B.shape[1]))
            for k in ("D_eff_disp", "D_err_disp", "drift_speed", "mean_speed"):
                g[k] *= fix
            g["spec"] = dict(g["spec"], sample_dt=actual)
            print(f"{path.name}: tau rebuilt on the recorded interval {actual:g} (spec said {rec['key']['sample_dt']:g})")
        pts.append(g)
        print(f"{path.name}: spacing {g['spacing']:g}, sample_dt {g['spec']['sample_dt']:g}, fingerprint "
              f"{rec['fingerprint'][:16]}, computed {rec['created']}, min bead height {g['min_bead_height']:.3f} b, "
              f"lifted bead-snapshots {g['lifted_beads']}, tracer heights at the end {g['final_heights']}, "
              f"seconds forest {g['seconds_forest']:.0f} tracers {g['seconds_tracers']:.0f}")
    for dt in sorted({g["spec"]["sample_dt"] for g in pts}):
        sel = sorted((g for g in pts if g["spec"]["sample_dt"] == dt), key=lambda g: -g["spacing"])
        print(f"\nsample_dt = {dt:g}:\n")
        print(mixing_markdown(sel))


if __name__ == "__main__":
    main()
