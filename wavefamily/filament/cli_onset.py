"""``wavefamily onset``: the critical length L_c of the straight tethered filament."""

from __future__ import annotations

import json



def add_arguments(parser) -> None:
    parser.add_argument("--L", type=float, action="append", default=None,
                        help="also print the leading eigenvalues of the straight state at this L (repeatable)")
    parser.add_argument("--k", type=int, default=5, help="how many eigenvalues to print (default 5)")
    parser.add_argument("--dps", type=int, default=40, help="mpmath digits of the Airy determinant (default 40)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def run(args) -> int:
    from wavefamily.filament.onset import critical_length, straight_spectrum

    # errors go to the CLI's one boundary (wavefamily.cli): ValueError exit 2, SolverError exit 1
    ra = critical_length("airy", dps=args.dps, full_result=True)
    rc = critical_length("collocation", full_result=True)
    spectra = {L: straight_spectrum(L, k=args.k) for L in (args.L or [])}
    out = {
        "L_c": ra.L_c, "L_c_error_bound": ra.error_bound, "L_c_collocation": rc.L_c,
        "methods_differ_by": abs(ra.L_c - rc.L_c), "f_c = L_c^3": ra.f_c,
        "spectra": {str(L): [[float(z.real), float(z.imag)] for z in w] for L, w in spectra.items()},
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"L_c = {ra.L_c:.15f}  (Airy/Scorer determinant, mpmath {args.dps} digits, certified bracket +-{ra.error_bound:.1e})")
    print(f"L_c = {rc.L_c:.15f}  (Chebyshev collocation n = {rc.options['n']}, change n->2n {rc.error_bound:.1e})")
    print(f"methods differ by {out['methods_differ_by']:.1e}; f L^3/kappa threshold = L_c^3 = {ra.f_c:.10f}")
    print("units: L in rho0 = (C/f_k)^(1/3); the straight state is stable for L < L_c")
    for L, w in spectra.items():
        vals = ", ".join(f"{z.real:.6g}" + (f"{z.imag:+.3g}i" if abs(z.imag) > 1e-9 else "") for z in w)
        print(f"L = {L:g}: leading eigenvalues {vals}  (one is the hinge-rotation zero mode)")
    return 0
