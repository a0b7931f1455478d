"""`navservo demo`: the paper's triangle brought to its goal from a pose where only another edge is in view;
`navservo demo --se3`: the sphere target brought to its goal in six degrees of freedom from a start turned
almost half a turn about the optical axis (where point-feature IBVS drives the camera away)."""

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


def se3_problem():
    """The SE(3) demo: the default SE(3) problem (``config.SE3_DEFAULT``: a wide camera, the sphere 1 m ahead);
    the start off to the side, farther, and turned 170 degrees about the optical axis and 40 degrees about x
    (checked in V)."""
    from . import se3
    from .config import load_se3

    ctrl = load_se3().controller
    goal = ctrl.goal
    H0 = np.eye(4)
    H0[:3, :3] = se3.rotation((0.0, 0.0, np.radians(170))) @ se3.rotation((np.radians(40), 0.0, 0.0)) @ goal[:3, :3]
    H0[:3, 3] = (-0.45, 0.3, 1.9)
    if not ctrl.visible(H0):
        raise AssertionError("the SE(3) demo's start must be in V")
    return ctrl, H0


def run_se3(out_dir="navservo-out") -> tuple:
    """Simulate the SE(3) demo (first order) and write its figures and samples into out_dir."""
    from . import plots_se3, se3

    ctrl, H0 = se3_problem()
    traj = se3.simulate(ctrl, H0)
    return ctrl, H0, traj, plots_se3.write_run(ctrl, traj, out_dir)
