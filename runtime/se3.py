"""Six degrees of freedom: a pinhole camera watching a sphere target (after Cowan & Chang).

A pose H is a 4x4 homogeneous matrix, the target frame in the camera frame; the camera looks along +z
with a circular view of half-angle alpha.  The target is a sphere of radius rho, its frame at the centre,
marked at the unit normal ``point`` with a unit ``tangent`` there.  What the camera shows,
``sense(camera, target, H)``, is zeta = (s_x, s_y, beta, m_x, m_y, tau_x, tau_y): the image of the
centre's direction, the angular radius, the marked point's image and the tangent's unit image direction
(image units: focal length times the tangent of the angle off the axis).  ``model`` maps the visible set V
(the sphere in front and wholly in view, the marked point on its near side) onto the model space
D x (0, 1) x D x S^1 (D the open unit disc); ``pose_from_model`` is its inverse and ``pose_from_image``
recovers H from zeta alone.  Every map is derived in ``navservo.derive.se3`` and generated;
``navservo verify`` checks that ``model`` is a diffeomorphism of V onto the model space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _checks
from ._compiled import Compiled

_IMAGE = Compiled("navservo_se3_image")
_MODEL = Compiled("navservo_se3_model")
_MODEL_FROM_IMAGE = Compiled("navservo_se3_model_from_image")
_POSE_FROM_MODEL = Compiled("navservo_se3_pose_from_model")

#: How far from orthonormal a pose's rotation, and a target's point and tangent, may be.
ORTHONORMAL_TOL = 1e-9


@dataclass(frozen=True)
class PinholeCamera:
    """A pinhole camera at the origin looking along +z, with a circular view of half-angle ``half_angle``
    (radians, in (0, pi/2)); image coordinates are ``focal_length`` (x/z, y/z)."""

    focal_length: float = 1.0
    half_angle: float = np.pi / 6

    def __post_init__(self):
        _checks.positive_scalar(self.focal_length, "focal_length")
        a = _checks.positive_scalar(self.half_angle, "half_angle")
        if not a < np.pi / 2:
            raise _checks.ParameterError("half_angle", f"must be below pi/2 (a pinhole's view), got {a:g}")

    @classmethod
    def from_pixels(cls, fx, fy, cx, cy, width, height) -> PinholeCamera:
        """A real sensor: focal lengths and principal point in pixels, the image's size in pixels.  The model's
        image unit is a pixel of fx; the view is the widest circle about the principal point inside the
        image (a pixel row scaled by fy / fx)."""
        fx, fy = _checks.positive_scalar(fx, "fx"), _checks.positive_scalar(fy, "fy")
        width, height = _checks.positive_scalar(width, "width"), _checks.positive_scalar(height, "height")
        cx, cy = _checks.finite_scalar(cx, "cx"), _checks.finite_scalar(cy, "cy")
        for name, c, size in (("cx", cx, width), ("cy", cy, height)):
            if not 0 < c < size:
                raise _checks.ParameterError(name, f"the principal point must lie inside the image (0, {size:g}), "
                                             f"got {c:g}")
        reach = min(min(cx, width - cx) / fx, min(cy, height - cy) / fy)     # tan of the view's half-angle
        return cls(fx, float(np.arctan(reach)))


@dataclass(frozen=True)
class SphereTarget:
    """A sphere of radius ``radius``, its frame at its centre, marked at the unit normal ``point`` (the target
    frame) with the unit ``tangent`` there, orthogonal to ``point``."""

    radius: float = 0.1
    point: tuple = (0.0, 0.0, -1.0)
    tangent: tuple = (1.0, 0.0, 0.0)

    def __post_init__(self):
        _checks.positive_scalar(self.radius, "radius")
        n, t = _checks.vector(self.point, "point", 3), _checks.vector(self.tangent, "tangent", 3)
        for name, v in (("point", n), ("tangent", t)):
            if abs(float(v @ v) - 1) > ORTHONORMAL_TOL:
                raise _checks.ParameterError(name, f"must be a unit vector, got length {np.linalg.norm(v):.12g}")
        if abs(float(n @ t)) > ORTHONORMAL_TOL:
            raise _checks.ParameterError("tangent", f"must be orthogonal to point, got tangent . point = {n @ t:.3g}")
        object.__setattr__(self, "point", tuple(n.tolist()))
        object.__setattr__(self, "tangent", tuple(t.tolist()))


def target_vector(camera: PinholeCamera, target: SphereTarget) -> np.ndarray:
    """The generated functions' ``target`` input: (f, alpha, rho, point, tangent)."""
    if not isinstance(camera, PinholeCamera):
        raise _checks.ParameterError("camera", f"expected a PinholeCamera, got {type(camera).__name__}")
    if not isinstance(target, SphereTarget):
        raise _checks.ParameterError("target", f"expected a SphereTarget, got {type(target).__name__}")
    return np.array([camera.focal_length, camera.half_angle, target.radius, *target.point, *target.tangent])


def poses(H, name: str = "H") -> tuple[np.ndarray, bool]:
    """Poses (4, 4) or (N, 4, 4) as rows (N, 12) of (R row-major, p), and whether one was given; a rotation
    must be orthonormal with determinant 1 and the last row (0, 0, 0, 1)."""
    arr = _checks.real_array(H, name, "a 4x4 homogeneous matrix or an array (N, 4, 4) of them", copy=False)
    single = arr.ndim == 2
    if single:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (4, 4):
        raise _checks.ParameterError(name, f"expected shape (4, 4) or (N, 4, 4), got {np.shape(H)}")
    if not np.isfinite(arr).all():
        raise _checks.ParameterError(name, "must be finite")
    if not (arr[:, 3] == (0.0, 0.0, 0.0, 1.0)).all():
        raise _checks.ParameterError(name, "the last row of a homogeneous matrix must be (0, 0, 0, 1)")
    R = arr[:, :3, :3]
    off = np.abs(R @ R.transpose(0, 2, 1) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(R)
    bad = (off > ORTHONORMAL_TOL) | (np.abs(det - 1) > ORTHONORMAL_TOL)
    if bad.any():
        i = int(np.argmax(bad))
        raise _checks.ParameterError(name, f"the rotation of pose {i} is not orthonormal with determinant 1 "
                                     f"(|R R^T - I| = {off[i]:.3g}, det R = {det[i]:.12g})")
    rows = np.concatenate([R.reshape(-1, 9), arr[:, :3, 3]], axis=1)
    return np.ascontiguousarray(rows), single


def homogeneous(rows: np.ndarray) -> np.ndarray:
    """Rows (N, 12) of (R row-major, p) as matrices (N, 4, 4)."""
    H = np.zeros((len(rows), 4, 4))
    H[:, :3, :3] = rows[:, :9].reshape(-1, 3, 3)
    H[:, :3, 3] = rows[:, 9:]
    H[:, 3, 3] = 1.0
    return H


def visible(camera: PinholeCamera, target: SphereTarget, H) -> np.ndarray | bool:
    """Whether each pose is in V: the sphere in front and wholly inside the view, the marked point on its
    near side (not on the outline)."""
    P, single = poses(H)
    _, vis = _IMAGE(P, target_vector(camera, target))
    out = vis[:, 0] > 0.5
    return bool(out[0]) if single else out


def sense(camera: PinholeCamera, target: SphereTarget, H) -> np.ndarray:
    """zeta = (s_x, s_y, beta, m_x, m_y, tau_x, tau_y) of each pose, (7,) or (N, 7).  A single pose outside V
    raises ValueError; in a batch such rows are NaN."""
    P, single = poses(H)
    zeta, vis = _IMAGE(P, target_vector(camera, target))
    zeta[vis[:, 0] < 0.5] = np.nan
    if single:
        if np.isnan(zeta[0]).any():
            raise _checks.ParameterError("H", "outside the visible set V: the sphere must be in front of the camera "
                                         "and wholly in view, and the marked point on its near side")
        return zeta[0]
    return zeta


def model(camera: PinholeCamera, target: SphereTarget, H) -> tuple[np.ndarray, np.ndarray]:
    """The model coordinates mu = (a_x, a_y, h, b_x, b_y, c_x, c_y) of each pose, (7,) or (N, 7), and
    J = d mu / d(v, w), (7, 6) or (N, 7, 6), for the target's twist in the camera frame (p' = v,
    R' = [w]x R).  Outside V: ValueError for a single pose, NaN rows in a batch."""
    P, single = poses(H)
    mu, J = _MODEL(P, target_vector(camera, target))
    J = J.reshape(-1, 7, 6)
    if single:
        if np.isnan(mu[0]).any():
            raise _checks.ParameterError("H", "outside the visible set V")
        return mu[0], J[0]
    return mu, J


def model_from_image(camera: PinholeCamera, target: SphereTarget, zeta) -> np.ndarray:
    """mu from what the camera shows alone, (7,) or (N, 7).  zeta that is not the image of a pose in V:
    ValueError for a single one, NaN rows in a batch."""
    Z, single = _checks.rows(zeta, "zeta", 7)
    (mu,) = _MODEL_FROM_IMAGE(Z, target_vector(camera, target))
    if single:
        if np.isnan(mu[0]).any():
            raise _checks.ParameterError("zeta", "not the image of a pose in V: need 0 < beta, the sphere's disc "
                                         "inside the view, the marked point inside the disc, tau != 0")
        return mu[0]
    return mu


def pose_from_model(camera: PinholeCamera, target: SphereTarget, mu) -> np.ndarray:
    """The pose H, (4, 4) or (N, 4, 4), with model coordinates mu (|a| < 1, 0 < h < 1, |b| < 1, c != 0; c is
    taken as a direction).  Outside the model space: ValueError for a single mu, NaN in a batch."""
    M, single = _checks.rows(mu, "mu", 7)
    H = _pose_of(M, target_vector(camera, target))
    if single:
        if np.isnan(H[0]).any():
            raise _checks.ParameterError("mu", "outside the model space: need |a| < 1, 0 < h < 1, |b| < 1, c != 0")
        return H[0]
    return H


def _pose_of(mu: np.ndarray, target: np.ndarray) -> np.ndarray:
    (P,) = _POSE_FROM_MODEL(mu, target)
    H = homogeneous(P)
    H[np.isnan(P).any(axis=1)] = np.nan
    return H


def pose_from_image(camera: PinholeCamera, target: SphereTarget, zeta) -> np.ndarray:
    """The pose in V whose image is zeta (the inverse of ``sense``), (4, 4) or (N, 4, 4); zeta that is not the
    image of a pose in V as in ``model_from_image``."""
    mu = model_from_image(camera, target, zeta)
    return _pose_of(np.atleast_2d(mu), target_vector(camera, target))[0 if np.ndim(mu) == 1 else slice(None)]
