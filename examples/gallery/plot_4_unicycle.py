"""
A differential-drive base keeps the landmark in view, and stops short
=====================================================================

The camera rides on a unicycle base (``plant="unicycle"``): it drives along its heading and turns, and cannot
slide sideways.  The navigation function's metric gradient projected on those two directions never raises phi,
so the landmark never leaves the view; but the base stops wherever the gradient is normal to what it can do,
about a body length from the goal (the documentation's unicycle page measures it).
"""

import numpy as np

import navservo as nv
from navservo import plots
from navservo.simulate import random_starts

ctrl = nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0))
starts = random_starts(ctrl, 8, np.random.default_rng(1))
runs = [nv.simulate(ctrl, q0, plant="unicycle", t_max=100) for q0 in starts]
for tr in runs:
    print(f"{tr.reason:10s} {tr.final_error:.3f} from the goal after {tr.t[-1]:.1f} s")

# %%
# The bases' paths in the landmark's frame: where each stopped, and its heading there.
fig = plots.unicycle_plot(ctrl, runs)
