"""The shared validation layer and budget (wavefamily._validate)."""

import math
import re

import pytest

from wavefamily._validate import Budget, BudgetExceeded, ValidationError, boolean, choice, integer, path_writable, real


@pytest.mark.parametrize("bad", [math.nan, math.inf, "1.0", None, True])
def test_real_refuses_and_names_the_parameter(bad):
    with pytest.raises(ValidationError, match=r"^tol must be a finite real number > 0, got"):
        real("tol", bad, 0.0, lo_open=True)


def test_real_interval_edges():
    assert real("x", 0.5, 0.0, 1.0, lo_open=True, hi_open=True) == 0.5
    with pytest.raises(ValidationError, match=r"in \(0, 1\)"):
        real("x", 1.0, 0.0, 1.0, lo_open=True, hi_open=True)
    assert real("x", 1.0, 0.0, 1.0) == 1.0


@pytest.mark.parametrize("bad", [3.0, True, "3", 2])
def test_integer_is_an_integer(bad):
    with pytest.raises(ValidationError, match="links must be an integer in"):
        integer("links", bad, 4, 10)
    assert integer("links", 5, 4, 10) == 5


def test_integer_reason_for_size():
    with pytest.raises(ValidationError, match=r"got 100000000 \(too large\)"):
        integer("links", 100000000, 2, 1000, reason_hi="too large")


def test_choice_and_boolean():
    assert choice("kind", "a", ("a", "b")) == "a"
    with pytest.raises(ValidationError, match="one of 'a', 'b'"):
        choice("kind", "c", ("a", "b"))
    with pytest.raises(ValidationError, match="true or false"):
        boolean("flag", 1)


def test_path_writable(tmp_path):
    assert path_writable("out", tmp_path / "a" / "b").is_dir()
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ValidationError, match="out must be a folder"):
        path_writable("out", f)


def test_budget_units_and_progress():
    seen = []
    b = Budget(max_units=3, unit="steps", progress=seen.append, progress_every=1e-9).start()
    for _ in range(3):
        b.tick()
    with pytest.raises(BudgetExceeded, match="steps budget of 3"):
        b.tick()
    assert len(seen) >= 3 and "steps" in seen[0]


def test_budget_wall_time():
    b = Budget(max_seconds=1e-6).start()
    with pytest.raises(BudgetExceeded, match="wall-time"):
        for _ in range(10**7):
            b.tick()


def test_argtype_is_the_validators_wording():
    """argtype: an argparse type whose refusal is the ValidationError sentence (so a CLI option and
    the API refuse a value in the same words) and whose acceptance returns the checked value."""
    import argparse

    from wavefamily._validate import argtype, integer, real

    tol = argtype(real, "--tol", lo=0.0, hi=1.0, lo_open=True, hi_open=True)
    assert tol("1e-8") == 1e-8
    for bad, said in [("0", "must be a finite real number in (0, 1), got 0.0"),
                      ("nan", "must be a finite real number in (0, 1), got nan"),
                      ("x", "must be a number, got 'x'")]:
        with pytest.raises(argparse.ArgumentTypeError, match=re.escape(said)):
            tol(bad)
    jobs = argtype(integer, "--jobs", parse=int, lo=1)
    assert jobs("2") == 2 and isinstance(jobs("2"), int)
    with pytest.raises(argparse.ArgumentTypeError, match="must be an integer, got '1.5'"):
        jobs("1.5")
    # through a parser: exit status 2 and the one sentence on stderr
    p = argparse.ArgumentParser(prog="x")
    p.add_argument("--jobs", type=jobs)
    with pytest.raises(SystemExit) as e:
        p.parse_args(["--jobs", "0"])
    assert e.value.code == 2
