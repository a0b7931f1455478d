"""The unicycle: a differential-drive base that moves along its heading and turns, q' = B(q) (v, omega).

q is the body's pose as everywhere in navservo.  The camera rides on the base (``camera="onboard"``: the
body is a landmark fixed in the world) at ``mount`` (theta, x, y), the camera frame in the base frame; or the
camera is ``"fixed"`` and the body rides on the base at ``mount``, the body's frame in the base frame.  The
base's forward direction is its +y axis (the onboard camera's optical axis at the default mount).  B(q) and
the arc the base runs with (v, omega) held are derived in ``navservo.derive.model`` (``unicycle_field``,
``unicycle_hold``) and generated; ``navservo verify`` proves the field has no slip and full rank.
``simulate(..., plant="unicycle")`` runs it (``Options.camera``, ``Options.mount``).
"""

from __future__ import annotations

import numpy as np

from . import _checks, registry
from ._compiled import Compiled
from .geometry import Camera, Edge, geometry_vector

_FIELD = {view: Compiled(f"navservo_unicycle_{view}") for view in registry.VIEWS}
_HOLD = {view: Compiled(f"navservo_unicycle_hold_{view}") for view in registry.VIEWS}
_POSTURE = {view: Compiled(f"navservo_unicycle_posture_{view}") for view in registry.VIEWS}
_BASE = {view: Compiled(f"navservo_unicycle_base_{view}") for view in registry.VIEWS}


def _plant(camera: str, mount, world_in_camera) -> tuple[np.ndarray, np.ndarray]:
    _checks.choice(camera, "camera", registry.VIEWS)
    mount = _checks.vector(mount, "mount", 3)
    return geometry_vector(Camera(world_in_camera=tuple(world_in_camera)), Edge()), mount


def field(q, *, camera: str = "onboard", mount=(0.0, 0.0, 0.0), world_in_camera=(0.0, 0.0, 0.0)) -> np.ndarray:
    """B(q), (3, 2) at a pose q or (N, 3, 2) at poses (N, 3): q' = B(q) (v, omega).  world_in_camera is the
    Camera's H0 (the frame q is given in)."""
    Q, single = _checks.rows(q, "q")
    prepared, mount = _plant(camera, mount, world_in_camera)
    (B,) = _FIELD[camera](Q, prepared, mount)
    B = B.reshape(-1, 3, 2)
    return B[0] if single else B


def hold(q, u, tau: float, *, camera: str = "onboard", mount=(0.0, 0.0, 0.0),
         world_in_camera=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The pose after the command u = (v, omega) held tau seconds from q (an exact arc), (3,) or (N, 3)."""
    Q, single = _checks.rows(q, "q")
    u = _checks.vector(u, "u", 2)
    tau = _checks.finite_scalar(tau, "tau")
    if tau < 0:
        raise _checks.ParameterError("tau", f"the time the command is held must be >= 0, got {tau:g}")
    prepared, mount = _plant(camera, mount, world_in_camera)
    (out,) = _HOLD[camera](Q, prepared, np.array([*mount, *u, tau]))
    return out[0] if single else out


def posture(q, goal, *, camera: str = "onboard", mount=(0.0, 0.0, 0.0), world_in_camera=(0.0, 0.0, 0.0)):
    """The base's pose relative to its pose at the goal pose ``goal`` of the body: (heading psi, lateral b,
    forward a), (3,) or (N, 3), and its Jacobian d/dq, (3, 3) or (N, 3, 3).  b is the offset across the goal's
    line of travel: what a unicycle cannot close by driving and turning on the spot (a docking error)."""
    Q, single = _checks.rows(q, "q")
    goal = _checks.vector(goal, "goal", 3)
    prepared, mount = _plant(camera, mount, world_in_camera)
    p, J = _POSTURE[camera](Q, prepared, np.concatenate([mount, goal]))
    J = J.reshape(-1, 3, 3)
    return (p[0], J[0]) if single else (p, J)


def base_pose(q, *, camera: str = "onboard", mount=(0.0, 0.0, 0.0), world_in_camera=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The base's pose (theta, x, y), (3,) or (N, 3), at body poses q: in the body's frame (the landmark, fixed
    in the world) for camera "onboard", in the camera's frame for "fixed"."""
    Q, single = _checks.rows(q, "q")
    prepared, mount = _plant(camera, mount, world_in_camera)
    (out,) = _BASE[camera](Q, prepared, mount)
    return out[0] if single else out
