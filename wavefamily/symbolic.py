"""Symbolic derivations of the paper's identities (sympy), each printed PASS/FAIL.

``wavefamily check-symbolic`` runs :func:`check_identities`.  Every check is a derivation whose
last step is "sympy simplifies this difference to 0" (or "these two series agree"), so a wrong
formula makes it FAIL; :func:`verify` is the primitive, and tests/test_symbolic.py feeds it
deliberately wrong identities to prove that it can fail.  :func:`check_printed_forms` evaluates
the paper's equations *as printed* where they differ from the corrected ones and reports that
they do not hold (the errata of docs/errata.md).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from functools import lru_cache

__all__ = ["Identity", "verify", "check_identities", "check_printed_forms", "add_arguments", "run"]


@dataclass(frozen=True)
class Identity:
    """One checked identity.

    Attributes
    ----------
    name : str
        What is claimed, with the paper's equation label.
    passed : bool
        True when the residual simplified to 0 (the identity holds).
    residual : str
        The simplified residual (``"0"`` on success), for the report.
    """

    name: str
    passed: bool
    residual: str


def verify(name: str, residual) -> Identity:
    """Check that ``residual`` (a sympy expression, or a list of them) simplifies to zero."""
    import sympy as sp

    items = list(residual) if isinstance(residual, (list, tuple, sp.MatrixBase)) else [residual]
    items = [x for r in items for x in (list(r) if isinstance(r, sp.MatrixBase) else [r])]
    simplified = [sp.simplify(sp.expand(sp.sympify(r).doit())) for r in items]
    ok = all(s == 0 for s in simplified)
    text = "0" if ok else "; ".join(str(s) for s in simplified)
    return Identity(name=name, passed=ok, residual=text)


# ---------------------------------------------------------------------------------------------
# the derivations
# ---------------------------------------------------------------------------------------------


def _rescaling(omega0_formula=None, rho0_cubed_formula=None):
    """Eq. microtubule with r = rho0 u(s/rho0, omega0 t), T = (C/rho0^2) T'(s/rho0) equals
    f_k times Eq. dimensionless (with d/d sigma, h = nu v_s / f_k) under Eq. scaling."""
    import sympy as sp

    s, t, C, f_k, nu, v_s, rho0 = sp.symbols("s t C f_k nu v_s rho0", positive=True)
    sig, tau = sp.symbols("sigma tau", real=True)
    u, Tp = sp.Function("u"), sp.Function("T_p")
    omega0 = f_k / (nu * rho0) if omega0_formula is None else omega0_formula(f_k, nu, rho0)
    C_val = f_k * rho0 ** 3 if rho0_cubed_formula is None else rho0_cubed_formula(f_k, rho0)
    r = rho0 * u(s / rho0, omega0 * t)
    T = C / rho0 ** 2 * Tp(s / rho0)
    # z component (the flow term is along k); x and y are the same without nu v_s
    micro = nu * sp.diff(r, t) - (-C * sp.diff(r, s, 4) + sp.diff(T * sp.diff(r, s), s) - f_k * sp.diff(r, s) + nu * v_s)
    ud = u(sig, tau)
    h = nu * v_s / f_k
    dimless = sp.diff(ud, tau) - (-sp.diff(ud, sig, 4) + sp.diff(Tp(sig) * sp.diff(ud, sig), sig) - sp.diff(ud, sig) + h)
    dimless = dimless.subs({sig: s / rho0, tau: omega0 * t})
    return (micro - f_k * dimless).subs(C, C_val)


def _travelling(v_value=1, alpha_value=None):
    """Eq. travelling substituted into Eq. dimensionless; returns (residual - reduced, solution)."""
    import sympy as sp

    sig, tau, v, alpha, h = sp.symbols("sigma tau v alpha h", real=True)
    ud, Tp = sp.Function("u_d"), sp.Function("T_p")
    u = ud(sig - v * tau) + alpha * sig  # z component of Eq. travelling
    dimless = sp.diff(u, tau) - (-sp.diff(u, sig, 4) + sp.diff(Tp(sig) * sp.diff(u, sig), sig) - sp.diff(u, sig) + h)
    reduced = sp.diff(u, sig, 4) - sp.diff(Tp(sig) * sp.diff(u, sig), sig)  # Eq. reduced_steadystate, corrected sign
    rest = sp.expand((dimless - reduced).doit())
    # what is left is (1 - v) u_d'(sigma - v tau) + (alpha - h): both must vanish for every u_d
    X = sp.Symbol("X")
    deriv = sp.Derivative(ud(sig - v * tau), sig).doit()
    rest_poly = sp.Poly(sp.expand(rest.subs(deriv, X)), X)
    sol = sp.solve(rest_poly.coeffs(), [v, alpha], dict=True)
    if alpha_value is None:
        alpha_value = h
    return rest.subs({v: v_value, alpha: alpha_value}), sol, (v, alpha, h)


def _sphere():
    """First integral of Eq. reduced_steadystate and the tension of Eq. sphericalmotion."""
    import sympy as sp

    xi, g = sp.symbols("xi g", real=True)
    th, ph, Tp = sp.Function("theta")(xi), sp.Function("phi")(xi), sp.Function("T_p")(xi)
    w = sp.Matrix([sp.sin(th) * sp.cos(ph), sp.sin(th) * sp.sin(ph), -sp.cos(th)])  # |w| = 1, theta from -k
    k = sp.Matrix([0, 0, 1])
    lhs_reduced = sp.diff(w, xi, 3) - sp.diff(Tp * w, xi)  # Eq. reduced_steadystate with w = u'
    first_integral = sp.diff(sp.diff(w, xi, 2) - Tp * w + g * k, xi)  # d/dxi of Eq. sphericalmotion
    # |w| = 1 gives w . w'' = -|w'|^2; so w . (Eq. sphericalmotion) fixes T' = g w_z - |w'|^2
    w1, w2 = sp.diff(w, xi), sp.diff(w, xi, 2)
    unit = w.dot(w2) + w1.dot(w1)
    T_elim = sp.expand(w.dot(w2 - Tp * w + g * k)).subs(Tp, g * w[2] - w1.dot(w1))
    # the planar case phi = 0: the tangential part of Eq. sphericalmotion is Eq. pendulum
    tangent = sp.diff(w, th).subs(ph, 0)
    pend = (w2 + g * k).subs(ph, 0).doit().dot(tangent) - (sp.diff(th, xi, 2) + g * sp.sin(th))
    return [lhs_reduced - first_integral], unit, T_elim, pend


def _energy():
    """d/dxi (theta'^2/2 - g cos theta) = 0 on solutions of Eq. pendulum."""
    import sympy as sp

    xi, g = sp.symbols("xi g", positive=True)
    th = sp.Function("theta")(xi)
    E = sp.diff(th, xi) ** 2 / 2 - g * sp.cos(th)
    return sp.diff(E, xi).subs(sp.Derivative(th, (xi, 2)), -g * sp.sin(th))


@lru_cache(maxsize=None)  # pure and slow (seconds): the printed-form check reuses it
def _helix(g_sign=-1):
    """Geometry of the helix from w on a circle of height alpha; returns residual dict."""
    import sympy as sp

    xi, sig, tau = sp.symbols("xi sigma tau", real=True)
    alpha = sp.Symbol("alpha", real=True)
    Om = sp.Symbol("Omega", positive=True)
    # w_perp as its own positive symbol; the sphere constraint alpha^2 + w_perp^2 = 1 is imposed
    # on the residuals by substituting alpha^2 -> 1 - w_perp^2 (so sqrt(1 - alpha^2) = w_perp > 0)
    wps = sp.Symbol("w_perp", positive=True)
    wp = sp.sqrt(1 - alpha ** 2)
    w = sp.Matrix([wps * sp.cos(Om * xi), wps * sp.sin(Om * xi), alpha])
    # centreline at tau = 0: u = int_0^sigma w + const; its curvature and radius from geometry
    u = sp.Matrix([sp.integrate(c.subs(xi, sp.Symbol("x")), (sp.Symbol("x"), 0, sig)) for c in w])
    u1, u2 = sp.diff(u, sig), sp.diff(u, sig, 2)
    speed2 = sp.simplify(u1.dot(u1))  # = 1: arclength parametrisation
    kappa = sp.sqrt(sp.simplify(u2.dot(u2)))  # curvature of a unit-speed curve
    Rc = 1 / kappa
    # the projection p(sigma) on the x-y plane: its radius of curvature |p'|^3 / |p' x p''| is
    # the helix radius, and its centre p + R^2 p'' / |p'|^2 must be fixed (the helix axis)
    p1, p2 = sp.Matrix([u1[0], u1[1]]), sp.Matrix([u2[0], u2[1]])
    sp1 = sp.simplify(p1.dot(p1))
    cross = sp.simplify(p1[0] * p2[1] - p1[1] * p2[0])
    R = sp.simplify(sp.sqrt(sp1) ** 3 / sp.Abs(cross))
    centre = sp.Matrix([u[0], u[1]]) + (R ** 2 / sp1) * p2
    axis_fixed = list(sp.diff(centre, sig))
    v = sp.sqrt(sp.simplify(sp.diff(w[0], xi) ** 2 + sp.diff(w[1], xi) ** 2))  # |d w_perp / d xi|
    P = 2 * sp.pi / Om  # u(sigma, tau) depends on sigma - tau: period in tau at fixed sigma
    S = 2 * sp.pi / Om  # arclength of one turn
    Tp = -Om ** 2
    g = g_sign * Om ** 2 * alpha
    sphere = sp.diff(w, xi, 2) - Tp * w + g * sp.Matrix([0, 0, 1])
    on_sphere = {alpha ** 2: 1 - wps ** 2}

    def c(expr):
        if isinstance(expr, list):
            return [c(x) for x in expr]
        return sp.simplify(sp.expand(sp.sympify(expr).subs(on_sphere)).subs(on_sphere))

    return {k: c(val) for k, val in {
        "unit speed": speed2 - 1,
        "axis fixed": axis_fixed,
        "R = Rc (1 - alpha^2)": R - Rc * (1 - alpha ** 2),
        "R = (1 - alpha^2) / v  (Eq. Ralpha_v)": R - (1 - alpha ** 2) / v,
        "S = 2 pi R / sqrt(1 - alpha^2)  (Eq. SRalpha)": S - 2 * sp.pi * R / wp,
        "P' = 2 pi R / sqrt(1 - alpha^2)  (Eq. Pdimensionless)": P - 2 * sp.pi * R / wp,
        "P' = 2 pi Rc sqrt(1 - alpha^2)  (Eq. PvsRc)": P - 2 * sp.pi * Rc * wp,
        "sphere": list(sphere),
        "g/v^2": g / v ** 2 - (-alpha / (1 - alpha ** 2)),
    }.items()}


@lru_cache(maxsize=None)
def _selection_linearisation():
    """The rotation-reduced planar system (S1) from Eq. R2, its Jacobian at the rotating circle
    (S2), the characteristic polynomial (S3) and its factorised form (S4), and the closed-form
    left eigenvector of wavefamily.selection.linear; returns residual dict."""
    import sympy as sp

    s = sp.Symbol("sigma", real=True)
    Om = sp.Symbol("Omega", positive=True)
    R, mu = sp.Symbol("R", positive=True), sp.Symbol("mu")
    r, psi, th, k, N, Lam = (sp.Function(n)(s) for n in ("r", "psi", "theta", "kappa", "N", "Lambda"))
    # Eq. R2 (co-rotating frame, h = 0) with U = r (cos psi, sin psi), t = (cos theta, sin theta)
    U = sp.Matrix([r * sp.cos(psi), r * sp.sin(psi)])
    t = sp.Matrix([sp.cos(th), sp.sin(th)])
    kxU = sp.Matrix([-U[1], U[0]])
    chi = th - psi
    # the polar form of U' = t: r' = t.e_r = cos chi, r psi' = t.e_psi = sin chi
    e_r, e_psi = sp.Matrix([sp.cos(psi), sp.sin(psi)]), sp.Matrix([-sp.sin(psi), sp.cos(psi)])
    def z(expr):  # trigonometric identities of sums: expand_trig then expand is exact and cheap
        return sp.expand(sp.expand_trig(expr))

    polar = [z(t.dot(e_r) - sp.cos(chi)), z(t.dot(e_psi) - sp.sin(chi))]
    rp, psip = sp.cos(chi), sp.sin(chi) / r
    U_prime = sp.diff(U, s).subs({sp.Derivative(r, s): rp, sp.Derivative(psi, s): psip})
    u_ok = [z(c) for c in U_prime - t]
    N_rhs = Om * U.dot(t) - Lam * k
    L_rhs = Om * kxU.dot(t) + 1 + N * k
    # the reduced right side as written in wavefamily.selection.linear (S1)
    x = sp.symbols("r chi kappa N Lambda")
    S1 = sp.Matrix([sp.cos(x[1]), x[2] - sp.sin(x[1]) / x[0], -x[3],
                    Om * x[0] * sp.cos(x[1]) - x[4] * x[2], Om * x[0] * sp.sin(x[1]) + 1 + x[3] * x[2]])
    sub = {r: x[0], th: x[1] + psi, k: x[2], N: x[3], Lam: x[4]}
    from_R2 = sp.Matrix([rp, k - psip, -N, N_rhs, L_rhs]).subs(sub)
    reduced_ok = [sp.expand(c) for c in from_R2 - S1]
    # fixed point: the circle, Omega = 1/R
    zstar = {x[0]: R, x[1]: -sp.pi / 2, x[2]: -1 / R, x[3]: 0, x[4]: 0, Om: 1 / R}
    fixed = [sp.expand(c) for c in S1.subs(zstar)]
    J = S1.jacobian(sp.Matrix(x)).subs(zstar)
    J_closed = sp.Matrix([[0, 1, 0, 0, 0], [-1 / R ** 2, 0, 1, 0, 0], [0, 0, 0, -1, 0],
                          [0, 1, 0, 0, 1 / R], [-1 / R, 0, 0, -1 / R, 0]])
    charpoly = (mu * sp.eye(5) - J).det(method="berkowitz")
    S3 = mu ** 5 + 2 * mu ** 3 / R ** 2 + mu ** 2 + mu / R ** 4 - 1 / R ** 2
    q = R * mu
    S4 = (q * (1 + q ** 2) ** 2 + R ** 3 * (q ** 2 - 1)) / R ** 5
    w = sp.Matrix([[-(R * mu ** 4 + mu ** 2 / R + R * mu), -(R * mu ** 3 + mu / R), -(R * mu ** 2 + 1 / R), R * mu, 1]])
    # w J - mu w vanishes in its last four entries identically; its first is R (S3)
    left = w * J - mu * w
    left_ok = [sp.expand(c) for c in left[1:]] + [sp.expand(left[0] - R * S3)]
    return {
        "polar form of U' = t": polar + u_ok,
        "(S1) follows from Eq. R2": reduced_ok,
        "circle is a fixed point": fixed,
        "Jacobian (S2)": [sp.expand(c) for c in J - J_closed],
        "det(mu - J) = (S3)": sp.expand(charpoly - S3),
        "(S3) = (S4)": sp.expand(S3 - S4),
        "left eigenvector": left_ok,
    }


@lru_cache(maxsize=None)
def _small_G():
    """Series of alpha(G) at G = 0 from the closed form and from Eq. avependulumcostheta."""
    import sympy as sp

    G, m, th, c = sp.symbols("G m theta c", positive=True)
    N = 5  # through G^4: the leading term G/4 and the next non-zero one, 9 G^3/128
    K = sp.elliptic_k(m).series(m, 0, N).removeO()
    E = sp.elliptic_e(m).series(m, 0, N).removeO()
    ratio_m = sp.series(E / K, m, 0, N).removeO()
    ratio = sp.series(ratio_m.subs(m, 2 * G / (1 + G)), G, 0, N).removeO()
    closed = sp.series((1 - (1 + G) * ratio) / G, G, 0, N - 1).removeO()  # alpha, corrected Eq. avecosthetaElliptic
    # Eq. avependulumcostheta: alpha = -<cos theta>, weight (1 + G c)^(-1/2), c = cos theta,
    # expanded in G; each power of c integrated over theta in (0, pi)
    weight = sp.series((1 + G * c) ** sp.Rational(-1, 2), G, 0, N).removeO()

    def integrate_in_theta(expr):
        poly = sp.Poly(sp.expand(expr), c)
        return sum(coef * sp.integrate(sp.cos(th) ** k, (th, 0, sp.pi)) for (k,), coef in poly.terms())

    num, den = integrate_in_theta(-c * weight), integrate_in_theta(weight)
    quad = sp.series(num / den, G, 0, N - 1).removeO()
    leading = G / 4 + sp.Rational(9, 128) * G ** 3
    return closed, quad, leading, G


def check_identities() -> list[Identity]:
    """Run every derivation; return the identities in the order of the paper.

    Returns
    -------
    list of Identity
        All should have ``passed=True``.
    """
    import sympy as sp

    out = [verify("Eq. microtubule -> Eq. dimensionless with omega0 = f_k/(nu rho0), rho0^3 = C/f_k (Eq. scaling)",
                  _rescaling())]
    rest, sol, (v, alpha, h) = _travelling()
    out.append(verify("Eq. travelling in Eq. dimensionless leaves u'''' - (T' u')' = 0 when v = 1, alpha = h", rest))
    out.append(verify("... and v = 1, alpha = h is the only choice that removes the u_d' and constant terms",
                      [sp.Integer(len(sol) - 1), sol[0][v] - 1, sol[0][alpha] - h] if len(sol) == 1 else sp.Integer(1)))
    first, unit, T_elim, pend = _sphere()
    out.append(verify("d/dxi [w'' - T' w + g k] = w''' - (T' w)': Eq. sphericalmotion integrates Eq. reduced_steadystate", first))
    out.append(verify("|w| = 1 implies w . w'' = -|w'|^2", unit))
    out.append(verify("T' = g w_z - |w'|^2 satisfies the normal part of Eq. sphericalmotion", T_elim))
    out.append(verify("planar tangential part of Eq. sphericalmotion is Eq. pendulum theta'' = -g sin theta", pend))
    out.append(verify("E = theta'^2/2 - g cos theta is conserved by Eq. pendulum", _energy()))
    hx = _helix()
    for key in ("unit speed", "axis fixed", "R = Rc (1 - alpha^2)", "R = (1 - alpha^2) / v  (Eq. Ralpha_v)",
                "S = 2 pi R / sqrt(1 - alpha^2)  (Eq. SRalpha)",
                "P' = 2 pi R / sqrt(1 - alpha^2)  (Eq. Pdimensionless)", "P' = 2 pi Rc sqrt(1 - alpha^2)  (Eq. PvsRc)"):
        out.append(verify(f"helix: {key}", hx[key]))
    out.append(verify("helix solves Eq. sphericalmotion with T' = -Omega^2, g = -Omega^2 alpha", hx["sphere"]))
    out.append(verify("helix: g/v^2 = -alpha/(1 - alpha^2)", hx["g/v^2"]))
    closed, quad, leading, G = _small_G()
    out.append(verify("small G: closed form alpha = G/4 + 9 G^3/128 + O(G^4)", closed - leading))
    out.append(verify("small G: Eq. avependulumcostheta gives the same series", quad - leading))
    for key, res in _selection_linearisation().items():
        out.append(verify(f"selection (rotating circle, Omega R = 1): {key}", res))
    return out


def check_printed_forms() -> list[Identity]:
    """The paper's equations as printed, where they differ from the corrected ones.

    Each entry is the identity as printed; ``passed=False`` confirms an erratum.
    """
    import sympy as sp

    out = []
    # Eq. reduced_steadystate printed with + (T' u')'
    sig, tau, v, alpha, h = sp.symbols("sigma tau v alpha h", real=True)
    ud, Tp = sp.Function("u_d"), sp.Function("T_p")
    u = ud(sig - tau) + h * sig
    dimless = sp.diff(u, tau) - (-sp.diff(u, sig, 4) + sp.diff(Tp(sig) * sp.diff(u, sig), sig) - sp.diff(u, sig) + h)
    printed = sp.diff(u, sig, 4) + sp.diff(Tp(sig) * sp.diff(u, sig), sig)
    out.append(verify("Eq. reduced_steadystate as printed: u'''' + (T' u')' = 0", dimless - printed))
    hx = _helix(g_sign=+1)
    out.append(verify("helix with the printed g/v^2 = +alpha/(1 - alpha^2) solves Eq. sphericalmotion", hx["sphere"]))
    # Eq. avecosthetaElliptic read literally as <cos theta> (theta from -k): its series has the wrong sign
    closed, quad, leading, G = _small_G()
    out.append(verify("Eq. avecosthetaElliptic as printed equals <cos theta> of Eq. avependulumcostheta", closed + quad))
    return out


# ---------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------


def add_arguments(parser) -> None:
    """Options of ``wavefamily check-symbolic`` (see :mod:`wavefamily.cli`)."""
    parser.add_argument("--no-printed", action="store_true",
                        help="skip the check that the paper's printed forms fail (the errata)")


def run(args) -> int:
    """``wavefamily check-symbolic``: print PASS/FAIL per identity; exit 0 if every identity
    passes (and every printed form of the paper fails), else 1."""
    results = check_identities()
    width = max(len(r.name) for r in results)
    print("Identities (each must PASS):")
    for r in results:
        tail = "" if r.passed else f"   residual: {r.residual}"
        print(f"  {'PASS' if r.passed else 'FAIL'}  {r.name:<{width}}{tail}")
    n_fail = sum(not r.passed for r in results)
    printed_ok = True
    if not args.no_printed:
        print("\nThe paper as printed (each must FAIL: an erratum, see docs/errata.md):")
        for r in check_printed_forms():
            printed_ok &= not r.passed
            verdict = "FAIL (erratum confirmed)" if not r.passed else "PASS (unexpected: not an erratum)"
            print(f"  {verdict}  {r.name}")
    print(f"\n{len(results) - n_fail}/{len(results)} identities PASS", file=sys.stdout)
    return 0 if n_fail == 0 and printed_ok else 1
