"""The ``wavefamily`` command (also ``python -m wavefamily``).

Each subcommand lives in the module that owns its computation.  That module defines
``add_arguments(parser)`` and ``run(args) -> int``; only the module of the command that is run
is imported, so ``wavefamily --help`` is instant.

One error boundary for every subcommand (:func:`main`):

* exit 2, one line ``wavefamily COMMAND: message``: a usage error -- a bad option (argparse),
  a bad parameter refused by the library (:class:`wavefamily._validate.ValidationError`, any
  ``ValueError``), a missing or unreadable input file, an output location that cannot be
  created or written (checked, and created, before any computing: :data:`OUTPUTS`);
* exit 1, one line: a failed computation (:class:`wavefamily.errors.SolverError`) or any other
  error (then the line says so and names ``--debug``);
* exit 130: interrupted (Ctrl-C); finished points of ``reproduce`` are kept;
* ``--debug`` anywhere on the command line: the Python traceback instead of the one line.

Options every subcommand takes (added here, one place): ``-q/--quiet`` (only the result and the
errors: progress lines and notes on stderr are dropped), ``-v/--verbose`` (progress lines where
a command is silent by default), ``--debug``.  ``wavefamily --version`` prints the version.
Every subcommand's ``--help`` ends with examples (:data:`EXAMPLES`).  The exit codes are listed
in ``docs/cli.md``.
"""

from __future__ import annotations

import argparse
import sys
from importlib import import_module

# command -> (module, one-line summary).  The module provides add_arguments(parser) and run(args).
COMMANDS: dict[str, tuple[str, str]] = {
    "reproduce": ("wavefamily.figures.reproduce", "regenerate every paper figure and REPORT.md (--quick default, --full)"),
    "figures": ("wavefamily.figures.figures_cli", "regenerate named figures only (e.g. `figures alpha`)"),
    "check-symbolic": ("wavefamily.symbolic", "derive and verify the paper's identities with sympy (PASS/FAIL)"),
    "branch": ("wavefamily.continuation.cli", "continue a travelling-wave family: librating|rotating|helix|p/q"),
    "onset": ("wavefamily.filament.cli_onset", "critical length L_c of the straight tethered filament"),
    "rotating": ("wavefamily.filament.cli_rotating", "rigidly rotating finite filament at given L, h"),
    "simulate": ("wavefamily.chain.cli", "run a bead-chain scene file (TOML)"),
    "orbit": ("wavefamily.orbits.cli", "periodic orbit of a chain scene by shooting, with Floquet multipliers"),
}


# command -> examples shown at the end of its --help (each line: a command, then what it does)
EXAMPLES: dict[str, list[tuple[str, str]]] = {
    "reproduce": [("wavefamily reproduce --quick", "every figure and paper_figures/REPORT.md, a few minutes"),
                  ("wavefamily reproduce --full --out paper_figures/full", "the paper's settings, about an hour"),
                  ("wavefamily reproduce --only prolate alpha_vs_e --force", "two figures, recomputed")],
    "figures": [("wavefamily figures alpha", "Fig. AlphaVsE and Fig. prolate (the group 'alpha')"),
                ("wavefamily figures onset selection --out /tmp/figs", "two figures into another folder")],
    "check-symbolic": [("wavefamily check-symbolic", "sympy derivations and the paper's printed forms"),
                       ("wavefamily check-symbolic --no-printed", "the identities only")],
    "branch": [("wavefamily branch librating --out branches", "alpha(E/g), E/g from -0.99 to 0.999"),
               ("wavefamily branch rotating --min 1.5 --max 20 --tol 1e-6 --json", "a part, numbers as JSON"),
               ("wavefamily branch 2/3 --max-seconds 120", "the (2, 3) family in alpha, 2 minutes at most")],
    "onset": [("wavefamily onset", "L_c by the Airy determinant and by collocation"),
              ("wavefamily onset --L 3 --L 4 --json", "also the straight state's leading eigenvalues")],
    "rotating": [("wavefamily rotating --L 20", "the planar rotating spiral at L = 20"),
                 ("wavefamily rotating --L 29.7 --h 0.3 --shape helix.csv --json", "a helix, its shape as CSV")],
    "simulate": [("wavefamily simulate paper_figures/scenes/rad_curv_vs_h.toml", "one chain scene"),
                 ("wavefamily simulate my_scene.toml --out runs/a --checkpoint -q --json",
                  "resumable, no progress, the summary as JSON")],
    "orbit": [("wavefamily orbit paper_figures/scenes/wall_period_vs_h.toml --max-seconds 300",
               "the wall scene's orbit from its transient, multipliers and stability"),
              ("wavefamily orbit my_scene.toml --start my_scene.npz --tol 1e-10 --json",
               "from a simulate run's final state, the summary as JSON")],
}

EXIT_CODES = """exit codes:
  0    success
  1    a computation failed (SolverError) or an unexpected error (run again with --debug)
  2    a usage error: bad option or value, missing input file, unwritable output (nothing computed)
  130  interrupted (Ctrl-C); finished points are kept"""


def _epilog(name: str) -> str:
    lines = ["examples:"]
    for cmd, what in EXAMPLES.get(name, []):
        lines.append(f"  $ {cmd}\n      {what}")
    return "\n".join(lines) + "\n\n" + EXIT_CODES


class _QuietStream:
    """stderr under ``-q``: passes the CLI's own lines (``wavefamily ...``: errors, warnings) and
    drops the rest (progress lines of the solvers)."""

    def __init__(self, stream):
        self.stream, self._buf = stream, ""

    def write(self, text: str) -> int:
        self._buf += text
        *lines, self._buf = self._buf.replace("\r", "\n").split("\n")
        for line in lines:
            if line.startswith("wavefamily"):
                self.stream.write(line + "\n")
        return len(text)

    def flush(self) -> None:
        if self._buf.startswith("wavefamily"):
            self.stream.write(self._buf)
            self._buf = ""
        self.stream.flush()

    def isatty(self) -> bool:
        return False

    def __getattr__(self, name):
        return getattr(self.stream, name)


# command -> [(argparse dest, kind)]: output locations checked (and created) before the command
# runs.  kind "dir": the value is a folder; "file" / "stem": its parent folder must be writable.
OUTPUTS: dict[str, list[tuple[str, str]]] = {
    "reproduce": [("out", "dir")],
    "figures": [("out", "dir")],
    "branch": [("out", "dir")],
    "rotating": [("shape", "file")],
    "simulate": [("out", "stem")],
    "orbit": [("out", "stem")],
}


def check_outputs(command: str, args) -> None:
    """Check (and create) the output locations of ``command`` before anything is computed."""
    from pathlib import Path

    from wavefamily._validate import path_writable

    for dest, kind in OUTPUTS.get(command, []):
        value = getattr(args, dest, None)
        if value is None:
            continue
        folder = Path(value) if kind == "dir" else (Path(value).parent if str(Path(value).parent) else Path("."))
        path_writable(f"--{dest.replace('_', '-')}", folder)


def _usage_errors() -> tuple:
    from wavefamily._validate import ValidationError

    errs = [ValidationError, ValueError, FileNotFoundError, IsADirectoryError, NotADirectoryError,
            UnicodeDecodeError]
    return tuple(errs)


def _top_parser() -> argparse.ArgumentParser:
    lines = "\n".join(f"  {name:<15} {summary}" for name, (_, summary) in COMMANDS.items())
    parser = _Parser(
        prog="wavefamily",
        description="Travelling waves of a tethered filament driven by motors.",
        epilog="commands:\n" + lines + "\n\n`wavefamily COMMAND --help` for each command's options and examples."
               + "\n\n" + EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="store_true", help="print the package version and exit")
    parser.add_argument("--debug", action="store_true", help="show Python tracebacks (anywhere on the line)")
    parser.add_argument("command", nargs="?", choices=sorted(COMMANDS), metavar="COMMAND")
    return parser


def _one_line_warnings() -> None:
    """Warnings of the package (e.g. a damaged store record) as one line each on stderr."""
    import warnings

    default = warnings.showwarning
    if getattr(default, "wavefamily", False):
        return

    def show(message, category, filename, lineno, file=None, line=None):
        if category.__module__.startswith("wavefamily"):
            print(f"wavefamily: warning: {message}", file=sys.stderr, flush=True)
        else:
            default(message, category, filename, lineno, file, line)

    show.wavefamily = True
    warnings.showwarning = show


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line usage error (the boundary's rule: one line, exit 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    _one_line_warnings()
    argv = [a for a in argv if a != "--debug"]
    if not argv or argv[0].startswith("-"):
        args = _top_parser().parse_args(argv)
        if args.version:
            from wavefamily import __version__

            print(__version__)
            return 0
        _top_parser().print_help()
        return 0 if not argv else 2
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        _top_parser().parse_args([name])  # argparse prints the valid choices and exits 2
        return 2
    module_name, summary = COMMANDS[name]
    module = import_module(module_name)
    parser = _Parser(prog=f"wavefamily {name}", description=summary, epilog=_epilog(name),
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    module.add_arguments(parser)
    common = parser.add_argument_group("common options")
    loud = common.add_mutually_exclusive_group()
    loud.add_argument("-q", "--quiet", dest="verbosity", action="store_const", const=-1, default=0,
                      help="only the result and errors (no progress lines)")
    loud.add_argument("-v", "--verbose", dest="verbosity", action="store_const", const=1,
                      help="progress lines where the command is silent by default")
    common.add_argument("--debug", action="store_true", help="show Python tracebacks")
    try:
        args = parser.parse_args(rest)  # argparse prints its one-line usage error itself
    except SystemExit as exc:  # returned, not raised, so that main() is the same in process
        return 0 if exc.code is None else int(exc.code)
    args.debug = debug
    args.quiet = args.verbosity < 0
    work = lambda: (check_outputs(name, args), module.run(args))[1]  # noqa: E731
    if not args.quiet or debug:
        return boundary(name, work, debug=debug)
    real_stderr = sys.stderr
    sys.stderr = _QuietStream(real_stderr)
    try:
        return boundary(name, work, debug=debug)
    finally:
        sys.stderr.flush()
        sys.stderr = real_stderr


def boundary(name: str, fn, *, debug: bool = False) -> int:
    """Run ``fn()`` (a subcommand) and turn what it raises into one line and an exit code."""
    from wavefamily.errors import SolverError

    prefix = f"wavefamily {name}:"
    if debug:
        return int(fn() or 0)
    try:
        return int(fn() or 0)
    except KeyboardInterrupt:
        print(f"{prefix} interrupted", file=sys.stderr)
        return 130
    except SystemExit as exc:  # raise SystemExit("message"): a usage error of the command
        if isinstance(exc.code, str):
            print(f"{prefix} {_one_line(exc.code)}", file=sys.stderr)
            return 2
        return 0 if exc.code is None else int(exc.code)
    except SolverError as exc:
        print(f"{prefix} {_one_line(exc)}", file=sys.stderr)
        return 1
    except _usage_errors() as exc:
        print(f"{prefix} {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"{prefix} {exc.strerror or exc}{where}", file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - the boundary: one line, never a traceback
        print(f"{prefix} internal error: {type(exc).__name__}: {_one_line(exc)} (run again with --debug for the "
              "traceback)", file=sys.stderr)
        return 1


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= 400 else text[:397] + "..."


if __name__ == "__main__":
    sys.exit(main())
