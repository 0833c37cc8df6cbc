"""Onset of motion of the straight tethered filament (wavefamily.filament.onset)."""


import mpmath as mp
import numpy as np
import pytest

import wavefamily
from wavefamily.errors import SolverError
from wavefamily.filament import onset as on

# Provenance: the power-series shooting of the 4th-order curvature problem at 50 digits,
# test_critical_length_against_an_independent_power_series_shooting below (shares no code with
# critical_length); the Airy/Scorer closed form at 60 digits (scripts/ref_filament.py) gives the
# same 19 digits.  Only its first 17 digits are used.
L_C_REF = 3.126862813499138785


def test_critical_length_two_independent_methods_agree():
    la = wavefamily.critical_length()  # default: Airy/Scorer determinant in mpmath
    lc = on.critical_length("collocation")
    # the closed form is certified to +-5e-15; collocation rounding (4th-order derivative
    # matrices, n = 32) is ~1e-11: the brief's bound is 1e-10
    assert abs(la - L_C_REF) < 1e-14
    assert abs(lc - la) < 1e-10


def test_critical_length_result_fields_and_certificate():
    r = on.critical_length(full_result=True)
    assert r.status is on.OnsetStatus.CONVERGED and r.method == "airy"
    assert r.error_bound <= 5e-15 and r.iterations < 40  # bracketing secant: a few dozen D evaluations
    assert r.options["dps"] == 40
    # the certificate: D changes sign across L_c +- error_bound
    assert float(on.onset_function_airy(r.L_c - 1e-13)) * float(on.onset_function_airy(r.L_c + 1e-13)) < 0
    assert abs(r.f_c - L_C_REF**3) < 1e-12


def test_collocation_onset_function_converges_spectrally_to_the_closed_form():
    exact = float(on.onset_function_airy(3.0, 30))
    errs = [abs(on.onset_function_collocation(3.0, n) - exact) for n in (8, 12, 16, 20)]
    # spectral (exponential) convergence: each +4 points gains more than a factor 10 (measured:
    # 5e-3, 2e-4, 5e-8, 8e-12) until rounding (~1e-12) is reached; algebraic order p would gain
    # only (n+4/n)^p
    assert all(b < a / 10 for a, b in zip(errs, errs[1:]))
    assert abs(on.onset_function_collocation(3.0, 32) - exact) < 1e-10


def test_scorer_particular_solution_independently():
    # Gi'' - x Gi = -1/pi is what makes phi = 1 + pi L Gi(x) solve phi'' = x phi - (x + L)
    with mp.workdps(30):
        for x in (mp.mpf("-2.5"), mp.mpf("-0.3"), mp.mpf(0)):
            lhs = mp.diff(mp.scorergi, x, 2) - x * mp.scorergi(x)
            assert abs(lhs + 1 / mp.pi) < mp.mpf(10) ** -25


def test_zero_mode_and_spectrum_relation():
    for L in (2.0, 4.0):
        full = on.straight_spectrum(L, n=48, k=6)
        curv = on.curvature_spectrum(L, n=48, k=5)
        # rigid rotation y = sigma is a zero mode (resolved to the rounding of the 4th-order
        # collocation, ~1e-5 at n = 48); the other eigenvalues are those of the phi problem
        i0 = int(np.argmin(np.abs(full)))
        assert abs(full[i0]) < 1e-4
        rest = np.sort(np.delete(full, i0).real)[::-1]
        np.testing.assert_allclose(rest[:4], np.sort(curv.real)[::-1][:4], rtol=1e-5, atol=1e-4)


def test_stability_count_crosses_at_Lc():
    below = on.curvature_spectrum(L_C_REF - 1e-3, n=40, k=4)
    above = on.curvature_spectrum(L_C_REF + 1e-3, n=40, k=4)
    assert np.all(below.real < 0) and np.sum(above.real > 0) == 1
    for L in (0.5, 1.5, 2.5, 3.1):  # below L_c the spectrum is real (measured: Im = 0 exactly)
        assert np.all(on.curvature_spectrum(L, n=48, k=8).imag == 0)
    # the crossing eigenvalue is real and O(L - L_c): lambda'(L_c) ~ 2.6
    lam = above[0]
    assert abs(lam.imag) < 1e-9 and 1e-4 < lam.real < 1e-2
    # a second eigenvalue has crossed zero by L = 5 (next zero of D at L = 4.7633)
    assert np.sum(on.curvature_spectrum(5.0, n=40, k=4).real > 0) == 2


def test_generalised_mode_satisfies_all_bcs_only_at_Lc():
    for L, expect_zero in ((L_C_REF, True), (3.0, False)):
        sigma, psi, dpsi, phi, dphi = on.generalised_mode(L, n=40)
        # psi(0) = 0 and the phase psi'(0) = 0 are rows of the solve, met to its backward error
        # (eps x cond(D^2) ~ 1e-10 at n = 40)
        assert abs(psi[0]) < 1e-9 and abs(dpsi[0]) < 1e-9
        assert abs(phi[-1]) < 1e-9 and abs(dphi[-1]) < 1e-9  # zero moment and force at sigma = L
        # psi''(0) = phi(0) = D(L): the hinge's zero moment holds only at L_c
        assert (abs(phi[0]) < 1e-9) == expect_zero


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), "x"])
def test_bad_length(bad):
    with pytest.raises(ValueError, match="L must be"):
        on.straight_spectrum(bad)


def test_bad_options_and_failure_paths():
    with pytest.raises(ValueError, match="method"):
        on.critical_length("newton")
    with pytest.raises(ValueError, match="bracket"):
        on.critical_length(bracket=(3.0, 2.0))
    with pytest.raises(ValueError, match="xtol"):
        on.critical_length(xtol=0.0)
    with pytest.raises(ValueError, match="dps"):
        on.critical_length(dps=10)
    for method in ("airy", "collocation"):
        with pytest.raises(SolverError) as exc:
            on.critical_length(method, bracket=(1.0, 2.0))  # D < 0 throughout: no root
        assert exc.value.result.status is on.OnsetStatus.NO_SIGN_CHANGE
        assert "widen" in exc.value.result.status.message


def test_onset_length_with_flow_is_a_hopf_point_above_Lc():
    L0, w0 = on.onset_length(0.0)
    assert L0 == pytest.approx(L_C_REF, abs=1e-14) and w0 == 0.0
    L5, w5 = on.onset_length(0.5)
    # measured 4.7532085 at n = 64 and 4.7532074 at n = 96: collocation rounding ~1e-6
    assert L5 == pytest.approx(4.753208, abs=1e-5) and w5 == pytest.approx(0.255690, abs=1e-5)
    assert L5 > L_C_REF  # the flow stabilises the straight filament
    lam = on.straight_spectrum(L5 * 0.98, n=64, k=1, h=0.5)[0]
    assert lam.real < 0 and abs(lam.imag) > 0.2  # just below: a damped complex pair (no zero mode)
    with pytest.raises(ValueError, match="h must be"):
        on.onset_length(1.0)


def test_cli_onset(capsys):
    import json

    from wavefamily.cli import main

    assert main(["onset", "--json", "--L", "5"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert abs(out["L_c"] - L_C_REF) < 1e-14 and out["methods_differ_by"] < 1e-10
    assert len(out["spectra"]["5.0"]) == 5
    assert main(["onset"]) == 0 and "L_c = 3.12686281349913" in capsys.readouterr().out


def test_onset_roots():
    # zeros of D: L_c and the lengths where further real eigenvalues cross zero (figure onset)
    np.testing.assert_allclose([on.onset_root(k) for k in (1, 2, 3)], [L_C_REF, 4.7632748275, 6.1220409061],
                               atol=1e-9)
    # between the 1st and 2nd zero exactly one eigenvalue of the curvature problem is unstable
    assert np.sum(on.curvature_spectrum(4.5, n=40, k=4).real > 0) == 1
    with pytest.raises(ValueError, match="k must be"):
        on.onset_root(0)


def _power_series_onset_determinant(L):
    """Independent L_c: the curvature problem (2) at lambda = 0, phi'''' + ((L - sigma) phi)'' = 0,
    in s = L - sigma reads phi_ssss + (s phi)_ss = 0.  Its power series phi = sum a_j s^j obeys
    a_{j+3} = -a_j / ((j + 3)(j + 2)) (from the s^(j-1) coefficient).  The free end
    phi(L) = phi'(L) = 0 is s = 0: a_0 = a_1 = 0, so phi is spanned by the series started at
    a_2 = 1 and at a_3 = 1; the hinge phi(0) = phi''(0) = 0 is s = L, and a nontrivial phi exists
    where det [[phi_a(L), phi_b(L)], [phi_a''(L), phi_b''(L)]] = 0.  Entire series, summed in
    mpmath at the working precision until the terms fall below 10^-(dps + 5)."""
    L = mp.mpf(L)
    vals = []
    for j0 in (2, 3):
        a, j, phi, phi2 = mp.mpf(1), j0, mp.mpf(0), mp.mpf(0)
        eps = mp.mpf(10) ** (-mp.mp.dps - 5)
        while True:
            phi += a * L**j
            phi2 += a * j * (j - 1) * L ** (j - 2)
            if j > 12 and abs(a) * j * j * max(L, 1) ** j < eps:
                break
            a = -a / ((j + 3) * (j + 2))
            j += 3
        vals.append((phi, phi2))
    (p1, q1), (p2, q2) = vals
    return p1 * q2 - p2 * q1


def test_critical_length_against_an_independent_power_series_shooting():
    # a different problem statement (4th-order curvature problem, no integration constant and
    # no Airy/Scorer functions), a different method (power series + secant in mpmath, 50 digits)
    with mp.workdps(50):
        Lc = mp.findroot(_power_series_onset_determinant, mp.mpf("3.1"))
        assert abs(Lc - mp.mpf("3.126862813499138785")) < mp.mpf(10) ** -17  # L_C_REF's digits
    # critical_length is certified to +-5e-15 (its error_bound); the brief's bound is 1e-12
    assert abs(wavefamily.critical_length() - float(Lc)) < 1e-14
    assert abs(on.critical_length("collocation") - float(Lc)) < 1e-10  # double-precision collocation
    # and the docstring states the right value (it said 3.1017 before)
    assert "3.126862813499139" in on.critical_length.__doc__ and "3.1017" not in on.critical_length.__doc__


@pytest.mark.parametrize("kw,name", [({"method": "newton"}, "method"), ({"dps": 10**6}, "dps"),
                                     ({"dps": 30.0}, "dps"), ({"n": 10_000}, "n"), ({"maxiter": 0}, "maxiter"),
                                     ({"bracket": (3.0, float("nan"))}, "bracket"), ({"bracket": 3.0}, "bracket"),
                                     ({"xtol": -1.0}, "xtol")])
def test_critical_length_refuses_bad_or_out_of_reach_options(kw, name):
    from wavefamily._validate import ValidationError

    with pytest.raises(ValidationError) as exc:
        on.critical_length(**kw)
    assert exc.value.name.startswith(name)


def test_onset_length_refuses_what_it_cannot_resolve():
    from wavefamily._validate import ValidationError

    with pytest.raises(ValidationError, match="h must be <= 0.98"):
        on.onset_length(0.995)
    with pytest.raises(ValidationError, match="n must be"):
        on.onset_length(0.5, n=3.5)
