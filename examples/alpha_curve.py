"""The alpha curve in three lines: alpha = <w_z> as a function of E/g (Fig. AlphaVsE).

``wavefamily.alpha`` evaluates the closed forms of Sec. Two Dimensional Solutions (Eq.
avecosthetaElliptic, corrected as in docs/errata.md) stably to double precision: librating waves
for -1 < E/g < 1, rotating waves for E/g > 1 (E/g = 1, the separatrix, is no wave).  The drift
speed of a planar travelling wave is alpha (Eq. travelling).  Writes alpha_curve.png.
"""

import numpy as np

import wavefamily as wf

e = np.concatenate([np.linspace(-0.999, 0.999, 300), np.geomspace(1.001, 100.0, 300)])  # E/g
a = wf.alpha(e)                                                                          # alpha(E/g)
for x in (-0.5, 0.3, 0.9, 2.0, 10.0, 100.0):                                              # a few values
    print(f"E/g = {x:6g}   alpha = {wf.alpha(x):+.15f}")

# the first two lines are the whole computation; the rest prints and draws it
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

fig, ax = plt.subplots(figsize=(5, 3.2))
ax.plot(e[e < 1], a[e < 1], label="librating")
ax.plot(e[e > 1], a[e > 1], label="rotating")
ax.set_xscale("symlog", linthresh=1.0)
ax.set_xlabel("E/g")
ax.set_ylabel(r"$\alpha = \langle w_z \rangle$")
ax.axvline(1.0, color="0.7", lw=0.8)
ax.legend()
fig.tight_layout()
fig.savefig("alpha_curve.png", dpi=90)
# the inverse on a named branch: the two planar waves that drift at alpha = h = 0.385
print("E/g with alpha = 0.385:", wf.energy_ratio(0.385, "librating"), wf.energy_ratio(0.385, "rotating"))
