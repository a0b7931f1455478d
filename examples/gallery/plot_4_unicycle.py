"""
A differential-drive base: the projected gradient stops short, the hybrid docks
===============================================================================

The camera rides on a unicycle base (``plant="unicycle"``): it drives along its heading and turns, and cannot
slide sideways.  The navigation function's metric gradient projected on those two directions
(``unicycle_law="down"``) never raises phi, so the landmark never leaves the view; but the base stops wherever
the gradient is normal to what it can do, about a body length from the goal.  The hybrid (the default in
continuous time) goes down, then across a level set of phi onto the goal's stable manifold, then down to the
goal, phi never rising (the documentation's unicycle page measures both).
"""

import numpy as np

import navservo as nv
from navservo import plots
from navservo.simulate import random_starts

ctrl = nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0))
starts = random_starts(ctrl, 8, np.random.default_rng(1))
down = [nv.simulate(ctrl, q0, plant="unicycle", unicycle_law="down", t_max=100) for q0 in starts]
hybrid = [nv.simulate(ctrl, q0, plant="unicycle", t_max=100) for q0 in starts]
for d, h in zip(down, hybrid, strict=True):
    print(f"down: {d.reason:10s} {d.final_error:.3f} from the goal;  hybrid: {h.reason:10s} {h.final_error:.1e} "
          f"after {h.t[-1]:.1f} s, across from {h.law_switch_times[0]:.2f} to {h.law_switch_times[-1]:.2f} s")

# %%
# The projected gradient: the bases' paths in the landmark's frame, where each stopped and its heading there.
fig = plots.unicycle_plot(ctrl, down)

# %%
# The hybrid, from the same starts: each base reaches its goal pose.
fig = plots.unicycle_plot(ctrl, hybrid)
