"""`navservo demo`: the paper's triangle brought to its goal from a pose where only another edge is in view."""

from __future__ import annotations

import numpy as np

from .geometry import Camera
from .hybrid import HybridController, Polygon
from .simulate import simulate

#: The paper's example body (section 2.3.1): a triangle; the goal edge is edge 0.
TRIANGLE = ((0.0, 0.0), (1.0, 0.0), (0.5, 0.8))


def demo_problem(seed: int = 0):
    """The embedded default: triangle, default camera, goal edge 0 head-on at 4 m, and a start
    (drawn with a fixed seed) at which only edge 1 is in view, so the servo must switch."""
    camera = Camera()
    triangle = Polygon(TRIANGLE)
    hybrid = HybridController(camera, triangle, goal=triangle.facing_pose(0, 4.0), goal_edge=0)
    rng = np.random.default_rng(seed)
    while True:
        Q = rng.uniform((-np.pi, -3.0, 1.0), (np.pi, 3.0, 6.0), size=(2000, 3))
        M = hybrid.margins(Q)
        ok = np.isnan(M[:, 0]) & np.isnan(M[:, 2]) & (M[:, 1] > 1e-3)
        if ok.any():
            return hybrid, Q[np.argmax(ok)]


def run(out_dir="navservo-out", frames: int = 60) -> tuple:
    """Simulate the demo and write its figures, animation and trajectory into out_dir."""
    from . import plots

    hybrid, q0 = demo_problem()
    traj = simulate(hybrid, q0)
    return hybrid, q0, traj, plots.write_run(hybrid, traj, out_dir, frames=frames)
