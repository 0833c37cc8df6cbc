"""The flat branch below h = 0.38 (issue 10 (a): the hysteresis' lower end on the flat side).

    PYTHONPATH=$PWD python3 scripts/wall_flat_down.py [--links 64] [--stop 0.02] [--dh 0.01] [--max-points 40]
        [--max-hours 1] [--out out/wall_flat_down] [--replay] [--commit] [--from-straight H]

Starts from the flat control orbit stored in the committed study (``summary["controls"]["flat"]``,
h = 0.38, M = 1098; scripts/wall_controls.py), or with ``--from-straight H`` from the flat branch's own
start: the orbit :func:`wavefamily.orbits.wall.wall_study` reaches from the straight start at h = H (simulate
to steady, then shooting, refined; at 128 links the flat branch starts so at H = 0.30, the lowest h of the
committed ``flat``; the study has no flat control there), and traces the flat branch down in h by
:func:`wavefamily.orbits.wall.trace_branch` (the continuation core's pseudo-arclength with its fold and
bifurcation detectors; the trivial multiplier of every point as the monodromy's eigenvalue).  Every
solve is a memo in OUT/N{links}/ (a kill loses at most the solve in progress; rerun with the same
arguments to resume, --replay to rebuild from the memos only).  With --commit the branch is written
into the committed study as ``flat_down`` (its points, transitions and end), with provenance.
"""

import argparse
import json
import sys
import time
from pathlib import Path

from wavefamily import store
from wavefamily.orbits import wall
from wavefamily.orbits.chain import ChainSystem
from wavefamily.orbits.core import OrbitOptions


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--links", type=int, default=64)
    ap.add_argument("--stop", type=float, default=0.02)
    ap.add_argument("--dh", type=float, default=0.01)
    ap.add_argument("--max-points", type=int, default=40)
    ap.add_argument("--max-hours", type=float, default=1.0)
    ap.add_argument("--out", default="out/wall_flat_down")
    ap.add_argument("--replay", action="store_true")
    ap.add_argument("--commit", action="store_true")
    ap.add_argument("--from-straight", type=float, default=None, metavar="H",
                    help="start from the straight start's orbit at h = H (wall_study's start of the flat branch) "
                         "instead of the study's flat control")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()

    def say(msg):
        print(f"[{time.perf_counter() - t0:7.0f} s] {msg}", file=sys.stderr, flush=True)

    memo = wall.study_memo(Path(a.out) / f"N{a.links}")
    if a.from_straight is not None:  # the flat branch's own start (wall_study: periodic_orbit from straight)
        summ = wall.wall_study(a.links, ("flat",), memo=memo, dh=a.dh, starts={"flat": a.from_straight},
                               stops={"flat": a.stop}, max_points=a.max_points, max_seconds=a.max_hours * 3600,
                               progress=say, replay=a.replay, step_check=3)
        parts = {}
        for k, v in summ["branches"].items():  # flat -> flat_down, flat_unstable -> flat_down_unstable
            v = dict(v, transitions=[dict(t, branch="flat_down" + t.get("branch", "flat")[4:])
                                     for t in v.get("transitions", [])],
                     start=f"periodic_orbit from the straight start at h = {a.from_straight:g} (wall_study's start)")
            if v.get("end"):
                v["end"] = dict(v["end"], branch="flat_down" + v["end"].get("branch", "flat")[4:])
            parts["flat_down" + k[4:]] = v
        for k, v in parts.items():
            for q in v["points"]:
                say(f"  {k}: h = {q['h']:.8f} P' {q['P']:.8f} {q['stability']} |mu|max {q['max_mu']:.4f} "
                    f"triv {q['trivial_error']:.1e} flat {q['flatness']:.3g} {q['status']}")
        return finish(a, parts, say)
    study = wall.load_study(a.links)
    c = dict(study["controls"]["flat"])
    c.setdefault("multipliers", c["mu"])
    start = wall._orbit_from_record(c)

    def family_of_steps(h, M):
        return ChainSystem(wall.wall_scene(a.links, h), M, kernel="auto")

    br = wall.trace_branch("flat_down", family_of_steps, start, c["h"], a.stop, a.dh, memo=memo,
                           key={"links": a.links, "end_drag": "half", "h_start": c["h"], "from": "controls.flat"},
                           options=OrbitOptions(max_newton=8), max_points=a.max_points,
                           max_seconds=a.max_hours * 3600, progress=say, replay=a.replay)
    for p in br.points:
        say(f"  h = {p.h:.8f} P' {p.P:.8f} {p.stability} |mu|max {p.max_mu:.4f} triv {p.trivial_error:.1e} "
            f"flat {p.flatness:.3g} {p.status}")
    parts = wall.branch_summaries(br, {"simulation": None})
    return finish(a, parts, say)


def finish(a, parts, say):
    """Write the branch (OUT/flat_down_N{links}.json; with --commit into the committed study)."""
    Path(a.out).mkdir(parents=True, exist_ok=True)
    store.write_json(Path(a.out) / f"flat_down_N{a.links}.json", {"summary": parts}, indent=1)
    print(json.dumps({k: {kk: vv for kk, vv in v.items() if "vector" not in kk} for k, v in parts.items()},
                     indent=1, default=str))
    if a.commit:
        path = Path(wall.__file__).parent / wall.STUDY_FILE.format(links=a.links)
        committed = store.read_json(path)
        summ = dict(committed["summary"])
        made = "scripts/wall_flat_down.py " + " ".join(sys.argv[1:])
        parts = {k: dict(v, made_by=made, solver_fingerprint=store.fingerprint(*wall.SOLVER_MODULES),
                         created=store.utc_now(), part_of="flat" + k[len("flat_down"):]) for k, v in parts.items()}
        summ["branches"] = {**summ["branches"], **parts}
        store.write_json(path, {**{k: v for k, v in committed.items() if k not in ("summary", "checksum")},
                                "summary": summ, "made_by": committed.get("made_by", "")
                                + "; scripts/wall_flat_down.py " + " ".join(sys.argv[1:])}, indent=1)
        say(f"committed {path}")


if __name__ == "__main__":
    main()
