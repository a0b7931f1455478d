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

from . import _checks, _ext, registry
from ._compiled import Compiled
from .parallel import Progress

_IMAGE = Compiled("navservo_se3_image")
_MODEL = Compiled("navservo_se3_model")
_MODEL_FROM_IMAGE = Compiled("navservo_se3_model_from_image")
_POSE_FROM_MODEL = Compiled("navservo_se3_pose_from_model")

#: How far from orthonormal a pose's rotation, and a target's point and tangent, may be.
ORTHONORMAL_TOL = 1e-9
#: The plants an SE3Controller drives: the twist commanded (first order), or its rate (second order).
PLANTS = registry.SERVO_PLANTS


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


def rotation(w) -> np.ndarray:
    """The rotation exp([w]x) of an axis times its angle w (radians), (3, 3) (Rodrigues' formula)."""
    w = _checks.vector(w, "w", 3)
    big = float(np.abs(w).max())
    angle = big * float(np.linalg.norm(w / big)) if big > 0 else 0.0
    if not angle <= 1e6:
        raise _checks.ParameterError("w", f"too large: an angle of {angle:.3g} rad keeps no precision in double "
                                     "(wrap it into [0, 2 pi))")
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if angle < 1e-8:
        return np.eye(3) + K + K @ K / 2
    return np.eye(3) + np.sin(angle) / angle * K + (1 - np.cos(angle)) / angle ** 2 * K @ K


def rotation_vector(R) -> np.ndarray:
    """theta u of a rotation R (3, 3) (its axis times its angle, theta in [0, pi]): the inverse of ``rotation``.
    The angle is atan2(sin, cos) of the skew and symmetric parts (accurate near 0 and pi alike)."""
    if np.shape(R) != (3, 3):
        raise _checks.ParameterError("R", f"expected a rotation matrix (3, 3), got shape {np.shape(R)}")
    H = np.eye(4)
    try:
        H[:3, :3] = R
    except (TypeError, ValueError):
        raise _checks.ParameterError("R", "expected numbers") from None
    R = poses(H, "R")[0][0, :9].reshape(3, 3)          # finite, orthonormal, det 1
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])      # 2 sin(theta) u
    angle = float(np.arctan2(np.linalg.norm(w) / 2, (np.trace(R) - 1) / 2))
    if angle < 1e-8:
        return w / 2
    if angle < np.pi / 2:
        return angle / (2 * np.sin(angle)) * w
    S = R + R.T - (np.trace(R) - 1) * np.eye(3)        # = 2 (1 - cos(theta)) u u^T: u from its largest column,
    #                                                    signed as the skew part says
    axis = S[:, int(np.argmax(np.diag(S)))]
    axis /= np.linalg.norm(axis)
    if axis @ w < 0:
        axis = -axis
    return angle * axis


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
    """The pose H, (4, 4) or (N, 4, 4), with model coordinates mu (``|a| < 1``, 0 < h < 1, ``|b| < 1``, c != 0; c is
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


# ---- the navigation-function servo -----------------------------------------------------------------------
_LAW = Compiled("navservo_se3_law")
_SECOND_ORDER = Compiled("navservo_se3_second_order")
#: The default gain: phi's potential V is ``|mu - mu*|^2`` near the goal, so mu' = -2 gain (mu - mu*): rate 1.
GAIN = 0.5


class SE3Controller:
    """navservo's law for a body in SE(3) watched by a pinhole camera, on the sphere target's model space.

    phi = V / (1 + V) with V a sum of one term per factor of D x (0, 1) x D x S^1 (``navservo.derive.se3.potential``):
    1 on the boundary of V, its minimum at the goal, and one other critical point, a saddle (the tangent turned
    by 180 degrees about the marked point's normal).  The first-order law commands the target's twist
    u = (v, w) in the camera frame (p' = v, R' = [w]x R) under which the model coordinates follow
    mu' = -gain P grad_mu phi / (1 - phi): ``phi' = -gain |P grad_mu phi|^2 / (1 - phi) <= 0``, so the target
    never leaves the view, and every start but those with the tangent exactly turned (a set of measure zero)
    converges.  The second-order law (``tau``) commands the twist's rate so that mu'' = P (-gain grad_mu
    log(1 + V) - damping mu'): its ``energy`` never rises, so every start of finite energy stays in V.
    """

    def __init__(self, camera: PinholeCamera, target: SphereTarget, goal, gain: float = GAIN):
        self.camera, self.target = camera, target
        self._target = target_vector(camera, target)
        G, _ = poses(goal, "goal")
        if G.shape[0] != 1:
            raise _checks.ParameterError("goal", "expected one pose (4, 4)")
        if not visible(camera, target, homogeneous(G)[0]):
            raise _checks.ParameterError("goal", "outside the visible set V: the sphere must be in front of the "
                                         "camera and wholly in view, and the marked point on its near side")
        self.gain = _checks.positive_scalar(gain, "gain")
        self.goal = homogeneous(G)[0]
        self.goal_model = model(camera, target, self.goal)[0]
        self._goal_input = np.r_[self.goal_model, self.gain]

    def _law(self, H) -> tuple[list[np.ndarray], bool]:
        P, single = poses(H)
        return _LAW(P, self._target, self._goal_input), single

    def _one(self, value: np.ndarray, single: bool):
        """One pose's value, which must be finite (outside V the law is NaN: a batch keeps NaN rows)."""
        if single and not np.all(np.isfinite(value[0])):
            raise _checks.ParameterError("H", "outside the visible set V (or beyond double precision's range)")
        return value[0] if single else value

    def visible(self, H):
        """Whether each pose is in V."""
        return visible(self.camera, self.target, H)

    def phi(self, H):
        """phi at each pose, in [0, 1); NaN outside V."""
        (phi, _, _, _), single = self._law(H)
        return self._one(phi[:, 0], single)

    def one_minus_phi(self, H):
        """1 - phi = 1 / (1 + V), accurate near the boundary."""
        (_, omp, _, _), single = self._law(H)
        return self._one(omp[:, 0], single)

    def grad(self, H):
        """The gradient of phi in the twist, J^T grad_mu phi: phi' = grad . (v, w); (6,) or (N, 6)."""
        (_, _, grad, _), single = self._law(H)
        return self._one(grad, single)

    def u(self, H):
        """The first-order law's twist (v, w), (6,) or (N, 6)."""
        (_, _, _, u), single = self._law(H)
        return self._one(u, single)

    @property
    def critical_damping(self) -> float:
        """The second-order law's default damping, 2 sqrt(2 gain): near the goal
        mu'' = -2 gain (mu - mu*) - damping mu', critically damped."""
        return 2 * float(np.sqrt(2 * self.gain))

    def _second_order(self, H, qdot, damping) -> tuple[list[np.ndarray], bool]:
        P, single = poses(H)
        shape = (6,) if single else (len(P), 6)
        raw = np.asarray(qdot)
        if raw.dtype.kind not in "iuf":
            raise _checks.ParameterError("qdot", f"expected real numbers, a twist (v, w) per pose, got {qdot!r}")
        X = raw.astype(float)
        if X.shape != shape:
            raise _checks.ParameterError("qdot", f"expected a twist (v, w) per pose, shape {shape}, got {X.shape}")
        if not np.all(np.isfinite(X)):
            raise _checks.ParameterError("qdot", "must be finite")
        damping = self.critical_damping if damping is None else _checks.positive_scalar(damping, "damping")
        return _SECOND_ORDER(np.hstack([P, X.reshape(-1, 6)]), self._target, np.r_[self._goal_input, damping]), single

    def energy(self, H, qdot):
        """The second-order law's energy ``|mu'|^2 / 2 + gain log(1 + V)`` at poses H with twists qdot (mu' = J qdot):
        it never rises, so a start of energy E stays in V with phi <= 1 - exp(-E / gain)."""
        (_, energy, _), single = self._second_order(H, qdot, None)
        return self._one(energy[:, 0], single)

    def tau(self, H, qdot, damping: float | None = None):
        """The second-order law's command tau = (v, w)' for the plant whose twist it drives (p' = v, R' = [w]x R,
        (v, w)' = tau): the model coordinates follow mu'' = P (-gain grad_mu log(1 + V) - damping mu').
        damping: default ``critical_damping``."""
        (_, _, tau), single = self._second_order(H, qdot, damping)
        return self._one(tau, single)

    def error(self, H) -> np.ndarray | float:
        """The pose error: the larger of the rotation angle to the goal's (radians) and the centre's distance
        to the goal's, in sphere radii."""
        P, single = poses(H)
        R = P[:, :9].reshape(-1, 3, 3) @ self.goal[:3, :3].T
        angle = np.arccos(np.clip((np.trace(R, axis1=1, axis2=2) - 1) / 2, -1, 1))
        out = np.maximum(angle, np.linalg.norm(P[:, 9:] - self.goal[:3, 3], axis=1) / self.target.radius)
        return self._one(out, single)


@dataclass
class SE3Trajectory:
    """A simulated SE(3) run: samples and how it ended."""

    t: np.ndarray          # (M,) time
    H: np.ndarray          # (M, 4, 4) poses
    phi: np.ndarray        # (M,)
    u: np.ndarray          # (M, 6) the command: the twist (v, w) (first order) or its rate tau (second order)
    reason: str            # "converged", "time limit", "step limit", "left view" or "stalled"
    final_error: float
    steps: int
    plant: str = "first-order"
    qdot: np.ndarray | None = None    # (M, 6) the twist (v, w), second order only
    energy: np.ndarray | None = None  # (M,) the second-order law's energy (``SE3Controller.energy``)

    @property
    def converged(self) -> bool:
        return self.reason == "converged"


#: Dormand-Prince 5(4): nodes, stages, the fifth-order weights and the error weights.
_DP_C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1, 1])
_DP_A = [[], [1 / 5], [3 / 40, 9 / 40], [44 / 45, -56 / 15, 32 / 9],
         [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
         [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
         [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]]
_DP_E = np.array([71 / 57600, 0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


class _Plant:
    """The closed loop's state y = (R row-major, p) (first order) or (R, p, v, w) (second order) and its rate: the
    rate, the certificate that must not rise (phi, or the energy) and the command, NaN outside V."""

    def __init__(self, ctrl: SE3Controller, damping: float | None):
        self.ctrl, self.second = ctrl, damping is not None
        self.goal = np.r_[ctrl._goal_input, damping] if self.second else ctrl._goal_input

    def rate(self, y: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        R = y[:9].reshape(3, 3)
        if self.second:
            _, energy, tau = _SECOND_ORDER(y[None], self.ctrl._target, self.goal)
            return np.r_[(_skew(y[15:]) @ R).ravel(), y[12:15], tau[0]], float(energy[0, 0]), tau[0]
        phi, _, _, u = _LAW(y[None], self.ctrl._target, self.goal)
        return np.r_[(_skew(u[0, 3:]) @ R).ravel(), u[0, :3]], float(phi[0, 0]), u[0]

    def at_rest(self, y: np.ndarray, tol: float) -> bool:
        """The pose error within tol and (second order) the twist too: ``max(|w|, |v| / radius)``."""
        if self.ctrl.error(homogeneous(y[None, :12])[0]) > tol:
            return False
        return not self.second or bool(max(np.linalg.norm(y[15:]), np.linalg.norm(y[12:15]) / self.ctrl.target.radius)
                                       <= tol)


def _orthonormal(y: np.ndarray) -> np.ndarray:
    U, _, Vt = np.linalg.svd(y[:9].reshape(3, 3))
    return np.r_[(U @ Vt).ravel(), y[9:]]


def simulate(ctrl: SE3Controller, H0, *, qdot0=None, damping: float | None = None, tol: float = 1e-3,
             t_max: float = 300.0, max_steps: int = 100_000, rtol: float = 1e-6, atol: float = 1e-9) -> SE3Trajectory:
    """The closed loop from H0 (in V) until the pose error is at most ``tol`` (``SE3Controller.error``; second order
    the twist too, ``max(|w|, |v| / radius)``).

    First order: the law's twist drives the pose.  Second order (qdot0, the start's twist (v, w), or damping given):
    the plant (v, w)' = tau under ``SE3Controller.tau`` (damping default ``critical_damping``).  Dormand-Prince 5(4),
    R made orthonormal after each step; a step is accepted only if its error estimate is within rtol/atol, it stays
    in V and phi (first order) or the energy (second order) does not rise, else it is shortened."""
    if not isinstance(ctrl, SE3Controller):
        raise _checks.ParameterError("controller", f"expected an SE3Controller, got {type(ctrl).__name__}")
    P, single = poses(H0, "H0")
    if not single:
        raise _checks.ParameterError("H0", "expected one pose (4, 4)")
    if not ctrl.visible(homogeneous(P)[0]):
        raise _checks.ParameterError("H0", "outside the visible set V")
    second = qdot0 is not None or damping is not None
    if second:
        damping = ctrl.critical_damping if damping is None else _checks.positive_scalar(damping, "damping")
        qdot0 = np.zeros(6) if qdot0 is None else _checks.vector(qdot0, "qdot0", 6)
    tol, t_max = _checks.positive_scalar(tol, "tol"), _checks.positive_scalar(t_max, "t_max")
    rtol, atol = _checks.positive_scalar(rtol, "rtol"), _checks.positive_scalar(atol, "atol")
    max_steps = _checks.whole(max_steps, "max_steps", 1)
    plant = _Plant(ctrl, damping if second else None)
    y, t, h = (np.r_[P[0], qdot0] if second else P[0].copy()), 0.0, 1e-2
    k0, cert, u = plant.rate(y)
    ts, ys, certs, us = [t], [y], [cert], [u]
    reason, steps = "time limit", 0
    while True:
        if plant.at_rest(y, tol):
            reason = "converged"
            break
        if t >= t_max:
            break
        if steps >= max_steps:
            reason = "step limit"
            break
        h = min(h, t_max - t)
        stages = [k0]
        for i in range(1, 7):
            yi = y + h * sum(a * k for a, k in zip(_DP_A[i], stages, strict=False))
            ki, _, _ = plant.rate(yi)
            stages.append(ki)
            if not np.isfinite(ki).all():
                break
        ok, ratio = False, np.inf
        if np.isfinite(stages[-1]).all():            # every stage in V (outside it the law is NaN)
            y_new = _orthonormal(yi)                  # the 7th stage is at the fifth-order solution
            err = h * sum(e * k for e, k in zip(_DP_E, stages, strict=True))
            scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
            ratio = float(np.sqrt(np.mean((err / scale) ** 2)))
            k_new, cert_new, u_new = plant.rate(y_new)
            ok = ratio <= 1 and np.isfinite(cert_new) and cert_new <= cert
        if ok:
            t, y, k0, cert, u, steps = t + h, y_new, k_new, cert_new, u_new, steps + 1
            ts.append(t)
            certs.append(cert)
            ys.append(y)
            us.append(u)
        if ok or ratio > 1:                             # the error estimate's step
            h *= min(5.0, max(0.2, 0.9 * max(ratio, 1e-10) ** -0.2)) if np.isfinite(ratio) else 0.2
        else:
            h *= 0.5                                    # accurate, but it left V or raised the certificate: shorten
        if h < 1e-14 * max(1.0, t):
            reason = "stalled"
            break
    Y = np.array(ys)
    H = homogeneous(Y[:, :12])
    final = float(ctrl.error(H[-1]))
    if not second:
        return SE3Trajectory(np.array(ts), H, np.array(certs), np.array(us), reason, final, steps)
    return SE3Trajectory(np.array(ts), H, ctrl.phi(H), np.array(us), reason, final, steps, "second-order",
                         Y[:, 12:], np.array(certs))


#: The pose filter's defaults (``registry.SE3_MOTION_ERROR``, ``SE3_MEMORY``).
MOTION_ERROR, MEMORY = registry.SE3_MOTION_ERROR, registry.SE3_MEMORY


class PoseFilter:
    """An extended Kalman filter of the pose from camera frames: predicted along the twist held (an exact motion:
    the input is known), corrected by the pose each frame shows (``navservo_se3_pose_from_image``).  The compiled
    filter (``nav_se3_filter`` in runtime/c/se3.c), as compare-se3's loop runs it.

    The error state is (dp, dtheta) with p = p^ + dp and R = exp([dtheta]x) R^.  A frame's pose has covariance
    D Sigma D^T, D its generated twist per unit of zeta and Sigma the image noise (``noise`` sigma in normalized
    units: f sigma on s and m, sigma on beta and on the tangent's angle); a held twist u moves the pose to within
    ``motion_error`` ``|u| dt`` (covariance added per period), and the covariance grows by 1 / ``memory`` each period
    (so that at rest the estimate averages about ``memory`` frames)."""

    def __init__(self, camera: PinholeCamera, target: SphereTarget, noise: float, motion_error: float = MOTION_ERROR,
                 memory: float = MEMORY):
        self.camera, self.target = camera, target
        self._target = target_vector(camera, target)
        self.noise = _checks.positive_scalar(noise, "noise")
        self.motion_error = _checks.positive_scalar(motion_error, "motion_error")
        self.memory = _checks.positive_scalar(memory, "memory")
        self._state = np.zeros(12 + 36 + 1)          # the estimate (R, p), its covariance, whether it has one

    @property
    def H(self) -> np.ndarray | None:
        """The estimate (4, 4), or None before the first readable frame."""
        return homogeneous(self._state[None, :12])[0] if self._state[-1] else None

    @property
    def P(self) -> np.ndarray:
        """The covariance (6, 6) of the estimate's error (dp, dtheta)."""
        return self._state[12:48].reshape(6, 6).copy()

    def predict(self, u, dt: float) -> None:
        """Move the estimate along the twist u held dt seconds."""
        u = _checks.vector(u, "u", 6)
        dt = _checks.positive_scalar(dt, "dt")
        if not np.all(np.isfinite(dt * u)) or np.abs(dt * u).max() > 1e6:
            raise _checks.ParameterError("u", "the motion held (u dt) is beyond any camera's range: a bad twist or dt")
        _ext.se3_filter_predict(self._state, u, dt, self.motion_error, self.memory)

    def update(self, zeta) -> np.ndarray | None:
        """Correct the estimate by the frame zeta (7,); a frame not detected (None or not finite) or one it cannot
        read leaves it as predicted.  Returns the estimate H, or None before the first readable frame."""
        if zeta is None:
            return self.H
        _ext.se3_filter_update(self._state, self._target, frame(zeta), self.noise)
        return self.H


def frame(zeta, name: str = "zeta") -> np.ndarray:
    """A frame's features as a contiguous float64 (7,) array (what ``sense`` gives); ParameterError naming
    ``name`` for anything else (not-finite values pass: callers say what they mean)."""
    arr = np.asarray(zeta)
    if arr.dtype.kind not in "iuf":
        raise _checks.ParameterError(name, "expected real numbers (nv.sense's seven)")
    arr = np.ascontiguousarray(arr, dtype=float)
    if arr.shape != (7,):
        raise _checks.ParameterError(name, f"expected shape (7,), got shape {arr.shape}")
    return arr


def random_rotations(n: int, rng) -> np.ndarray:
    """n rotations uniform on SO(3) (unit quaternions uniform on the 3-sphere), (n, 3, 3)."""
    q = rng.normal(size=(n, 4))
    w, x, y, z = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    return np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
                     2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                     2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=1).reshape(n, 3, 3)


def random_starts(ctrl: SE3Controller, n: int, rng, reach: float = 3.0) -> np.ndarray:
    """n poses uniform over V within ``reach`` times the goal's distance: centres uniform in the view cone's
    bounding box, rotations uniform, those outside V rejected; (n, 4, 4)."""
    n = _checks.whole(n, "n", 1)
    reach = _checks.positive_scalar(reach, "reach")
    far = reach * float(np.linalg.norm(ctrl.goal[:3, 3]))
    side = far * np.tan(ctrl.camera.half_angle)
    out: list[np.ndarray] = []
    for _ in range(10_000):
        m = max(64, 4 * (n - len(out)))
        H = np.zeros((m, 4, 4))
        H[:, :3, :3] = random_rotations(m, rng)
        H[:, :3, 3] = np.column_stack([rng.uniform(-side, side, (m, 2)), rng.uniform(0, far, m)])
        H[:, 3, 3] = 1.0
        H = H[np.linalg.norm(H[:, :3, 3], axis=1) <= far]
        out.extend(H[visible(ctrl.camera, ctrl.target, H)])
        if len(out) >= n:
            return np.array(out[:n])
    raise _checks.ParameterError("reach", f"too few visible poses found within {reach:g} times the goal's distance")


def random_twists(ctrl: SE3Controller, H: np.ndarray, rng, speed: float = 1.0) -> np.ndarray:
    """A twist (v, w) at each pose (N, 4, 4): its direction uniform in (v / radius, w), scaled so that the model
    coordinates move at a speed ``|mu'| = |J (v, w)|`` uniform in [0, speed); (N, 6)."""
    speed = _checks.positive_scalar(speed, "speed")
    if not isinstance(rng, np.random.Generator):
        raise _checks.ParameterError("rng", "expected a numpy Generator (np.random.default_rng), got "
                                     f"{type(rng).__name__}")
    P, _ = poses(H)
    H = homogeneous(P)
    if not np.all(visible(ctrl.camera, ctrl.target, H)):
        raise _checks.ParameterError("H", "every pose must be in V (the twist's scale is its model speed there)")
    d = rng.normal(size=(len(H), 6))
    d[:, :3] *= ctrl.target.radius
    _, J = model(ctrl.camera, ctrl.target, H)
    d *= (speed * rng.uniform(0, 1, len(H)) / np.linalg.norm(np.einsum("nij,nj->ni", J, d), axis=1))[:, None]
    return d


@dataclass
class SE3MonteCarlo:
    """Many SE(3) runs: each start's end (reason, time, final error, whether phi (first order) or the energy
    (second order) ever rose)."""

    starts: np.ndarray     # (n, 4, 4)
    reason: np.ndarray     # (n,) str
    t: np.ndarray          # (n,) time of the end
    error: np.ndarray      # (n,) final pose error
    phi_rose: np.ndarray   # (n,) bool: the certificate (phi, or the second-order energy) rose between two samples
    plant: str = "first-order"
    qdot0: np.ndarray | None = None   # (n, 6) the starts' twists, second order only

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.reason == "converged"))


def monte_carlo(ctrl: SE3Controller, n: int = 1000, *, seed: int = 0, reach: float = 3.0, plant: str = "first-order",
                speed: float = 1.0, damping: float | None = None, progress=None, **options) -> SE3MonteCarlo:
    """``simulate`` from n random starts (``random_starts``), seeded; second order with twists from
    ``random_twists`` (model speed below ``speed``); options as ``simulate``'s."""
    _checks.choice(plant, "plant", PLANTS)
    if "qdot0" in options:
        raise _checks.ParameterError("qdot0", "monte_carlo draws each start's twist (random_twists, model speed "
                                     "below speed); simulate takes one")
    rng = np.random.default_rng(_checks.whole(seed, "seed", 0))
    starts = random_starts(ctrl, n, rng, reach)
    second = plant == "second-order"
    twists = random_twists(ctrl, starts, rng, speed) if second else None
    if not second and damping is not None:
        raise _checks.ParameterError("damping", "only the second-order plant (plant='second-order') takes it")
    step = Progress("se3 monte carlo", len(starts), progress)
    runs = []
    for i, H in enumerate(starts):
        runs.append(simulate(ctrl, H, qdot0=twists[i], damping=damping, **options) if twists is not None
                    else simulate(ctrl, H, **options))
        step(1)
    rose = [bool(np.any(np.diff(r.phi if r.energy is None else r.energy) > 0)) for r in runs]
    return SE3MonteCarlo(starts, np.array([r.reason for r in runs]), np.array([r.t[-1] for r in runs]),
                         np.array([r.final_error for r in runs]), np.array(rose), plant, twists)
