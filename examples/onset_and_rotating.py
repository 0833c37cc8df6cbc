"""The onset of motion and the rotating state at a chosen length L.

A straight filament tethered at one end and pushed by motors (Eq. dimensionless) stays straight
below the critical length L_c and starts to rotate above it (docs/filament.md).  L_c comes from
an Airy/Scorer determinant in mpmath (certified bracket) and, independently, from Chebyshev
collocation.  Above L_c the filament settles into a rigidly rotating planar spiral (h = 0) or,
with a flow h along the tether axis, a rotating helix; both are BVPs in the co-rotating frame
(Eq. R2, Eq. R3), reached by continuation from the onset.  Writes onset_and_rotating.png.

Lengths are in rho0 = (C/f_k)^(1/3), times in 1/omega0 (Eq. scaling); wavefamily.units converts.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import wavefamily as wf
from wavefamily.filament import critical_length, straight_spectrum

airy = critical_length("airy", full_result=True)
colloc = critical_length("collocation", full_result=True)
print(f"L_c = {airy.L_c:.15f} (Airy determinant, bracket +-{airy.error_bound:.1e})")
print(f"L_c = {colloc.L_c:.15f} (collocation); the two differ by {abs(airy.L_c - colloc.L_c):.1e}")
for L in (3.0, 3.3):
    lead = straight_spectrum(L, k=2)  # leading growth rates of the straight state
    print(f"L = {L}: leading eigenvalues of the straight state {[f'{z.real:+.4f}' for z in lead]}")

L = 8.0  # the chosen length
spiral = wf.rotating_filament(L, max_seconds=120)
helix = wf.rotating_filament(L, h=0.3, max_seconds=120)
for name, s in (("planar spiral, h = 0", spiral), ("helix, h = 0.3", helix)):
    print(f"{name}: Omega = {s.omega:.10f}, P' = {s.period:.8f}, Rc_mid = {s.Rc_mid:.8f}, "
          f"status {s.status.name}, {s.n_nodes} nodes")

fig, ax = plt.subplots(figsize=(4, 4))
ax.plot(spiral.r[:, 0], spiral.r[:, 1], label="h = 0 (x, y)")
ax.plot(helix.r[:, 0], helix.r[:, 1], label="h = 0.3 (x, y)")
ax.plot([0], [0], "ko", label="tether")
ax.set_aspect("equal")
ax.set_title(f"rotating states at L = {L:g} (co-rotating frame)")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig("onset_and_rotating.png", dpi=90)
