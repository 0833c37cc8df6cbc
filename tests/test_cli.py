"""The CLI: `python -m wavefamily` works from a checkout, lists its commands, rejects bad ones."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "wavefamily", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=120)


def test_help_lists_every_command():
    from wavefamily.cli import COMMANDS

    out = _run("--help")
    assert out.returncode == 0, out.stderr
    for name in COMMANDS:
        assert name in out.stdout


def test_unknown_command_is_an_error():
    out = _run("no-such-command")
    assert out.returncode == 2
    assert "invalid choice" in out.stderr


def test_version():
    from wavefamily import __version__

    out = _run("--version")
    assert out.returncode == 0 and out.stdout.strip() == __version__


def test_every_command_module_exists_and_has_entry_points():
    import importlib

    from wavefamily.cli import COMMANDS

    for name, (module, _) in COMMANDS.items():
        mod = importlib.import_module(module)
        assert callable(mod.add_arguments) and callable(mod.run), name


def test_import_does_no_work():
    # importing the package must not import scipy or matplotlib (lazy re-exports)
    code = "import sys, wavefamily; print(any(m.startswith(('scipy', 'matplotlib')) for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "False", out.stderr


# --- the one error boundary ----------------------------------------------------------------


def _one_line_error(out, code):
    assert out.returncode == code, (out.returncode, out.stderr)
    assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_unwritable_output_is_a_usage_error_before_computing():
    # end to end in a subprocess: one line on stderr, exit 2, no traceback, before any computing
    out = _run("reproduce", "--out", "/proc/wavefamily-nowhere")
    _one_line_error(out, 2)
    assert "--out" in out.stderr and "/proc/wavefamily-nowhere" in out.stderr


def _main(capsys, *argv):
    from wavefamily.cli import main

    code = main(list(argv))
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return code, err


def test_error_paths_in_process(capsys, tmp_path):
    # the same boundary, in process (cheap): usage errors exit 2, a failed computation 1
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, err = _main(capsys, "rotating", "--L", "5", "--shape", str(blocker / "shape.csv"))
    assert code == 2 and "--shape" in err  # checked before the (seconds-long) solve
    code, err = _main(capsys, "branch", "librating", "--out", str(blocker / "sub"))
    assert code == 2 and "--out" in err
    assert _main(capsys, "reproduce", "--only", "no-such-figure")[0] == 2  # ValidationError of the library
    assert _main(capsys, "figures", "alpha", "--jobs", "0", "--out", str(tmp_path))[0] == 2
    assert _main(capsys, "branch", "librating", "--tol", "-1")[0] == 2  # SystemExit("...") of a command
    assert _main(capsys, "onset", "--dps", "0")[0] == 2  # ValueError from critical_length
    code, err = _main(capsys, "rotating", "--L", "1")  # no rotating state below L_c: SolverError
    assert code == 1 and "L_c" in err


def test_boundary_maps_each_error_class():
    from wavefamily._validate import ValidationError
    from wavefamily.cli import boundary
    from wavefamily.errors import SolverError

    def raising(exc):
        def fn():
            raise exc
        return fn

    assert boundary("x", raising(ValidationError("p", 3, "an integer"))) == 2
    assert boundary("x", raising(SolverError("did not converge"))) == 1
    assert boundary("x", raising(SystemExit("bad option"))) == 2
    assert boundary("x", raising(KeyboardInterrupt())) == 130
    assert boundary("x", raising(RuntimeError("bug"))) == 1
    assert boundary("x", lambda: 0) == 0
    import pytest

    with pytest.raises(RuntimeError):  # --debug: the traceback, not the line
        boundary("x", raising(RuntimeError("bug")), debug=True)


def test_internal_error_names_debug(capsys):
    from wavefamily.cli import boundary

    def fn():
        raise KeyError("deep inside")

    assert boundary("x", fn) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--debug" in err and "KeyError" in err
