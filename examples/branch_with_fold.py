"""A branch of travelling waves with a fold: the (5, 6) family continued in E/g.

The (p, q) = (5, 6) family of non-planar travelling waves (tangent orbits that close after
q = 6 turns with p = 5 oscillations, Eq. sphericalmotion), continued by pseudo-arclength in the
energy ratio E/g from the shooting orbit whose lower apsis is 0.3 of the bifurcation angle.
E/g first rises, reaches a maximum (a fold: the branch turns back) near E/g = 1.069 and falls
again; the driver detects the fold by the sign change of d(E/g)/ds and locates it by a bounded
Brent search (docs/bvp.md).  Plain continuation in E/g could not pass it.

Cheap settings: tol 1e-6 and 12 points (under a minute of CPU).  Writes branch_with_fold.png.
"""

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from wavefamily.bvp.guesses import pq_bifurcation_alpha
from wavefamily.continuation import trace_family
from wavefamily.continuation.waves import branch_options

theta_star = math.acos(-pq_bifurcation_alpha(5, 6))  # polar angle where the family bifurcates
options = branch_options(1e-6, ds=0.02, ds_max=0.1, max_steps=12, raise_on_failure=False,
                         max_seconds=600.0)
branch = trace_family("5/6", 1.0, 1.2, parameter="energy_ratio", theta_b=0.3 * theta_star,
                      tol=1e-6, options=options)

print(f"status {branch.status.name}: {len(branch)} points, {branch.nfev_solves} BVP solves")
for fold in branch.folds:
    print(f"fold at E/g = {fold.lam:.7f}, alpha = {fold.data['alpha']:.5f} (arclength s = {fold.s:.4f})")

e, a = branch.data["energy_ratio"], branch.data["alpha"]
fig, (left, right) = plt.subplots(1, 2, figsize=(8, 3.2))
right.plot(branch.s, e, "o-", ms=3)
left.plot(e, a, "o-", ms=3)
for fold in branch.folds:
    right.plot([fold.s], [fold.lam], "r*", ms=12, label="fold")
    left.plot([fold.lam], [fold.data["alpha"]], "r*", ms=12)
right.set_xlabel("arclength s")
right.set_ylabel("E/g")
right.legend()
left.set_xlabel("E/g")
left.set_ylabel(r"$\alpha = \langle w_z\rangle$")
fig.suptitle("(5, 6) family: E/g turns back at a fold")
fig.tight_layout()
fig.savefig("branch_with_fold.png", dpi=90)
