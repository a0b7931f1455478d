"""
The demo: the hybrid servo on the paper's triangle
==================================================

``navservo demo`` in a few lines: the triangle starts where only edge 1 is in view, the hybrid
servo's supervisor runs edge 1's controller to a subgoal from which edge 0 (the goal edge) is seen,
switches, and edge 0's controller brings the body to its goal.  The workspace figure shows the body
along its path and where the active edge switched; the image-plane figure shows each edge's three
features as beads on a wire, never leaving the image ``(-zE, zE)`` while their edge acts.
"""

import navservo as nv
from navservo import plots
from navservo.demo import demo_problem

hybrid, q0 = demo_problem()          # the triangle, the default camera, the demo's start
traj = nv.simulate(hybrid, q0)
print(traj.reason, "after", round(float(traj.t[-1]), 2), "s; switches at", traj.switch_times)

# %%
# The workspace: camera, field of view, the body along its path, the goal.
fig = plots.workspace_plot(hybrid, traj)

# %%
# The image line over time (a symmetric log time axis: the approach is fast, the end slow).
fig = plots.image_plot(hybrid, traj)

# %%
# The navigation function of the active controller, and which edge acts.
fig = plots.phi_plot(hybrid, traj)
