"""From the package's dimensionless answers to micrometres and seconds, for a microtubule.

Eq. microtubule has four dimensional parameters; Eq. scaling turns lengths into units of
rho0 = (C/f_k)^(1/3) and times into units of 1/omega0 = nu rho0 / f_k (``wavefamily.units``).
The values used here, and where they come from:

* C = 22 pN um^2, the flexural rigidity of a taxol-stabilised microtubule, 2.2e-23 N m^2
  (F. Gittes, B. Mickey, J. Nettleton and J. Howard, J. Cell Biol. 120, 923 (1993)).
* f_k, the motor force per unit length, is the least known: one kinesin exerts at most its
  stall force of about 6 pN (K. Visscher, M. J. Schnitzer and S. M. Block, Nature 400, 184
  (1999)); the paper assumes "a high density of kinesin walkers" without a number.  Here
  f_k = 1 pN/um (an assumption: one motor per micrometre at a sixth of its stall force).
* nu, the drag per unit length of a slender rod moving sideways, 4 pi eta / (ln(l/d) + 1/2)
  (resistive-force theory, J. Gray and G. J. Hancock, J. Exp. Biol. 32, 802 (1955)), with the
  microtubule's diameter d = 25 nm, a length l = 30 um and the viscosity of water at 25 C,
  eta = 0.89 mPa s (CRC Handbook of Chemistry and Physics).  Cytoplasm is more viscous, by a
  factor that is itself uncertain: times scale with eta, so the table also shows 10x and 100x.

Units: pN, um, s, so eta in Pa s = pN s / um^2 and nu in pN s / um^2.
"""

import math

import wavefamily as wf
from wavefamily import units

C = 22.0        # pN um^2
f_k = 1.0       # pN / um (assumption, see above)
d, l = 0.025, 30.0  # um
eta = 0.89e-3   # Pa s = pN s / um^2 (water, 25 C)
nu = 4 * math.pi * eta / (math.log(l / d) + 0.5)   # pN s / um^2

mt = units.Physical(C=C, f_k=f_k, nu=nu)
print(f"rho0 = {mt.rho0:.3f} um, 1/omega0 = {1 / mt.omega0 * 1e3:.3f} ms  (nu = {nu:.3e} pN s/um^2)")

L_c = wf.critical_length()
print(f"critical length L_c = {L_c:.6f} rho0 = {units.length_from_dimless(L_c, C, f_k):.3f} um")

L = mt.length(l)  # the 30 um microtubule in units of rho0
state = wf.rotating_filament(L, max_seconds=120)
Rc_um = units.length_from_dimless(state.Rc_mid, C, f_k)
print(f"a {l:g} um microtubule is L = {L:.4f} rho0: rotating spiral with Rc_mid = {state.Rc_mid:.5f} rho0 "
      f"= {Rc_um:.3f} um")
for factor in (1, 10, 100):
    P = units.time_from_dimless(state.period, C, f_k, nu * factor)
    print(f"  viscosity {factor:3d} x water: period P = {P:.4g} s ({60 / P:.4g} turns per minute)")

# Eq. R with the package's continuum beta (docs/selection.md): the radius of a long filament
beta = 0.04951463
print(f"Eq. R, beta = {beta}: R_c = (C / (beta f_k))^(1/3) = {units.Rc_from_beta(beta, C, f_k):.3f} um; "
      f"back again: beta = {units.beta_from_Rc(units.Rc_from_beta(beta, C, f_k), C, f_k):.8f}")

# a cytoplasmic flow of 0.1 um/s along the tether axis, in the paper's h = nu v_s / f_k
print(f"v_s = 0.1 um/s is h = {units.flow_h(0.1, f_k, nu):.3e} (water) and {units.flow_h(0.1, f_k, 100 * nu):.3e} "
      f"(100 x water)")
