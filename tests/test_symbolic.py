"""The sympy derivations: all PASS, the paper's printed forms FAIL, and wrong formulas FAIL."""

import pytest

from wavefamily import symbolic

@pytest.fixture(scope="module")
def identities():
    return symbolic.check_identities()


def test_every_identity_passes(identities):
    assert len(identities) >= 19  # every item of the issue: rescaling ... small-G series
    failed = [r.name for r in identities if not r.passed]
    assert not failed, failed
    names = " ".join(r.name for r in identities)
    for needle in ("Eq. scaling", "alpha = h", "Eq. reduced_steadystate", "T' = g w_z - |w'|^2", "conserved",
                   "R = Rc (1 - alpha^2)", "Eq. PvsRc", "small G"):
        assert needle in names


def test_printed_forms_fail():
    printed = symbolic.check_printed_forms()
    assert len(printed) == 3 and not any(r.passed for r in printed)


def test_verify_can_fail():
    import sympy as sp

    x = sp.Symbol("x")
    assert symbolic.verify("true", sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1).passed
    bad = symbolic.verify("false", sp.sin(x) ** 2 - sp.cos(x) ** 2)
    assert not bad.passed and bad.residual != "0"


def test_wrong_scaling_fails():
    # omega0 = f_k/nu (rho0 dropped) or rho0^3 = C f_k: Eq. dimensionless no longer follows
    assert not symbolic.verify("w", symbolic._rescaling(omega0_formula=lambda f, n, r: f / n)).passed
    assert not symbolic.verify("r", symbolic._rescaling(rho0_cubed_formula=lambda f, r: r**3 / f)).passed


def test_wrong_travelling_choice_fails():
    import sympy as sp

    rest, sol, (v, alpha, h) = symbolic._travelling(v_value=2)
    assert not symbolic.verify("v=2", rest).passed
    rest, _, _ = symbolic._travelling(alpha_value=sp.Integer(0))
    assert not symbolic.verify("alpha=0", rest).passed
    assert sol == [{v: 1, alpha: h}]


def test_wrong_small_G_term_fails():
    import sympy as sp

    closed, quad, leading, G = symbolic._small_G()
    assert not symbolic.verify("wrong cubic", closed - (G / 4 + sp.Rational(1, 16) * G**3)).passed
    assert not symbolic.verify("wrong leading", quad - (G / 2 + sp.Rational(9, 128) * G**3)).passed


def test_cli_prints_pass_and_exits_zero(capsys, identities, monkeypatch):
    # in-process (the subprocess route is covered by tests/test_cli.py); the identities are the
    # fixture's (test_every_identity_passes checks them), so this checks what run() prints and returns
    import argparse

    monkeypatch.setattr(symbolic, "check_identities", lambda: identities)

    parser = argparse.ArgumentParser()
    symbolic.add_arguments(parser)
    assert symbolic.run(parser.parse_args([])) == 0
    out = capsys.readouterr().out
    assert "FAIL  " not in out and out.count("PASS") >= 19
    assert out.count("erratum confirmed") == 3
