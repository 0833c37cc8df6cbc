"""The CLI's common flags: --version, -q/-v, --json, --help with examples and exit codes."""

from __future__ import annotations

import io
import json

import pytest

from wavefamily import __version__
from wavefamily.cli import COMMANDS, EXAMPLES, _QuietStream, main


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == __version__


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_help_has_examples_and_exit_codes(name, capsys):
    assert main([name, "--help"]) == 0
    out = capsys.readouterr().out
    assert "examples:" in out and "exit codes:" in out and "-q, --quiet" in out and "-v, --verbose" in out
    assert len(EXAMPLES[name]) >= 2
    for cmd, _ in EXAMPLES[name]:
        assert cmd.startswith(f"wavefamily {name}") and f"$ {cmd}" in out


def test_every_example_parses(capsys):
    # each example's options are real options of its command: parse it (no run) with the parser
    import argparse
    import shlex
    from importlib import import_module

    for name, examples in EXAMPLES.items():
        parser = argparse.ArgumentParser(prog=name, exit_on_error=False)
        import_module(COMMANDS[name][0]).add_arguments(parser)
        parser.add_argument("-q", action="store_true")
        for cmd, _ in examples:
            parser.parse_args(shlex.split(cmd)[2:])


def test_quiet_and_verbose_exclude_each_other(capsys):
    assert main(["onset", "-q", "-v"]) == 2
    assert "not allowed" in capsys.readouterr().err


def test_quiet_drops_progress_but_keeps_the_error_line(capsys):
    # h = 2 is outside [0, 1): refused before computing, exit 2 with the one-line message, even under -q
    assert main(["rotating", "--L", "20", "--h", "2", "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wavefamily rotating:")
    s = io.StringIO()
    q = _QuietStream(s)
    q.write("step 3/10, 2 s\rstep 4/10\nwavefamily simulate: bad scene\nmore progress")
    q.flush()
    assert s.getvalue() == "wavefamily simulate: bad scene\n"


def test_json_where_a_command_prints_numbers(capsys):
    assert main(["onset", "--json", "--dps", "20"]) == 0
    out = json.loads(capsys.readouterr().out)
    # L_c of the README (Airy determinant; the 20-digit determinant still gives double precision)
    assert abs(out["L_c"] - 3.126862813499139) < 1e-12
    for name in ("rotating", "simulate", "branch", "onset"):
        assert main([name, "--help"]) == 0
        assert "--json" in capsys.readouterr().out
