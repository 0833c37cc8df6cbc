"""The command line and the common setup of the forest scripts (scripts/forest_*.py), written once.

``parse(doc, default_out, ...)`` builds one argparse parser: the positional store folder OUT (default
``default_out``), ``--jobs J`` (worker processes for wavefamily.chain.sweep.map_points) where the script
runs points in parallel, subset options given as comma-separated lists (``--spacings 8,16``,
``--drags rpy,local``, ``--only row3_D32``), valued options and on/off flags.  A bad value, or an OUT that
cannot be made or written, exits with argparse's usage message and status 2 before anything is computed.

``memo(out, *modules)`` is the store memo of a script's runs: ``wavefamily.store.Memo`` keyed by the source
fingerprint of the named modules (so an edit to a simulator recomputes, an edit to the script does not).

``median_step(integ, state, reps)`` times ``reps`` steps of a stepper and returns the median wall seconds
per step and the last state (the cost scripts).

The scripts are run as ``python3 scripts/NAME.py`` (scripts/ is then first on sys.path: ``import _args``).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from wavefamily._validate import argtype, integer


def csv(cast=str):
    """An argparse type: a comma-separated list of ``cast`` values ('8,16' -> [8.0, 16.0])."""

    def convert(text: str) -> list:
        items = [x for x in text.split(",") if x.strip() != ""]
        if not items:
            raise argparse.ArgumentTypeError(f"expected a comma-separated list, got {text!r}")
        try:
            return [cast(x) for x in items]
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a comma-separated list of {cast.__name__}, got {text!r}")

    return convert


#: ``--jobs J``: the package's one option converter (wavefamily._validate.argtype)
positive_int = argtype(integer, "--jobs", parse=int, lo=1)


def parse(doc: str, default_out: str, *, jobs: bool = False, subsets: dict | None = None,
          options: dict | None = None, flags: dict | None = None, argv=None) -> argparse.Namespace:
    """Parse the command line of a forest script.

    doc : the script's docstring (its first line is the description, the rest the epilog);
    default_out : OUT when none is given;  jobs : add ``--jobs J`` (default 1);
    subsets : {"--spacings": (float, "help"), ...}: comma-separated lists (default None: all);
    options : {"--t-max": (float, default, "help"), ...};  flags : {"--quick": "help", ...}.
    Attribute names are the flags without dashes, '-' -> '_' (``--t-max`` -> ``t_max``).
    """
    lines = (doc or "").strip().splitlines()
    p = argparse.ArgumentParser(description=lines[0] if lines else None, epilog="\n".join(lines[1:]),
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", nargs="?", default=default_out, metavar="OUT",
                   help=f"store folder of the runs' memos (default {default_out})")
    if jobs:
        p.add_argument("--jobs", type=positive_int, default=1, metavar="J", help="worker processes (default 1)")
    for name, (cast, text) in (subsets or {}).items():
        p.add_argument(name, type=csv(cast), default=None, metavar="A,B", help=text)
    for name, (cast, default, text) in (options or {}).items():
        p.add_argument(name, type=cast, default=default, help=f"{text} (default {default})")
    for name, text in (flags or {}).items():
        p.add_argument(name, action="store_true", help=text)
    args = p.parse_args(argv)
    from wavefamily._validate import ValidationError, path_writable

    try:  # OUT made and checked once the options are valid: an unwritable folder is a usage error, not a traceback
        path_writable("OUT", args.out)
    except ValidationError as exc:
        p.error(str(exc))
    return args


def memo(out, *modules):
    """The store memo of a script's runs in OUT, keyed by the source fingerprint of ``modules``."""
    from wavefamily import store

    return store.Memo(out, store.fingerprint(*modules))


def median_step(integ, s, reps):
    """Median wall seconds of ``reps`` steps of ``integ`` from state ``s``, and the state after them."""
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        s = integ.step(s)
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), s
