"""The camera, an edge with its three features, and the sensor c with its closed-form inverse."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _checks, _ext, se3
from ._compiled import Compiled

_PREPARE = Compiled("navservo_prepare")
_SENSE = Compiled("navservo_sense")


#: The focal lengths a Camera accepts (in the units of the image coordinates).
FOCAL_RANGE = (1e-15, 1e30)
#: The sizes of a body navservo serves, an edge's feature span pi3 - pi1 (in the units of q; 1e-50 m is below
#: the Planck length, 1e50 m beyond the observable universe): within it every result is finite and the same as
#: for the body scaled to 1 (tests/test_controller.py); past it the closed-form inverse c^-1 overflows (from
#: 1e70 with f = 1e30) and then the image metric's 1 / span^2 (1e+-154).
SIZE_RANGE = (1e-50, 1e50)


def require_size(span: float, name: str, what: str) -> None:
    """An edge's feature span within SIZE_RANGE, or an error naming the parameter it came from."""
    if not SIZE_RANGE[0] <= span <= SIZE_RANGE[1]:
        raise ValueError(f"{name}: {what} must lie in [{SIZE_RANGE[0]:g}, {SIZE_RANGE[1]:g}] (the sizes "
                         f"navservo serves, geometry.SIZE_RANGE), got {float(span)!r}")


@dataclass(frozen=True)
class Camera:
    """A planar pinhole camera at the origin looking along +y (equations 4-5).

    ``world_in_camera`` is H0 of eq. 2, the pose (theta, x, y) of the world frame in which
    configurations q are given, expressed in the camera frame; the default puts q in
    camera coordinates.  ``principal_point`` is where z = 0 falls on the sensor in its own
    units (pixels for ``Camera.from_pixels``): ``to_image`` and ``to_pixels`` convert.
    """

    focal_length: float = 1.0
    half_angle: float = np.pi / 4
    world_in_camera: tuple = (0.0, 0.0, 0.0)
    principal_point: float = 0.0

    @classmethod
    def from_pixels(cls, focal_length_px, principal_point_px, width_px, world_in_camera=(0.0, 0.0, 0.0)) -> Camera:
        """A real camera's image row: focal length and principal point in pixels, the row's width in
        pixels.  The model's image coordinate is then z = pixel - principal point (f in pixels), and
        its image the widest interval symmetric about the principal point inside (0, width)."""
        f = _checks.positive_scalar(focal_length_px, "focal_length_px")
        w = _checks.positive_scalar(width_px, "width_px")
        c = _checks.finite_scalar(principal_point_px, "principal_point_px")
        if not 0 < c < w:
            raise ValueError(f"principal_point_px: must lie inside the image (0, {w:g}), got {c:g}")
        return cls(f, float(np.arctan(min(c, w - c) / f)), world_in_camera, c)

    def to_image(self, pixels) -> np.ndarray:
        """Sensor coordinates (pixels) to the model's image coordinates z."""
        return np.asarray(pixels, dtype=np.float64) - self.principal_point

    def to_pixels(self, z) -> np.ndarray:
        """The model's image coordinates z to sensor coordinates (pixels)."""
        return np.asarray(z, dtype=np.float64) + self.principal_point

    def __post_init__(self):
        f = _checks.finite_scalar(self.focal_length, "focal_length")
        a = _checks.finite_scalar(self.half_angle, "half_angle")
        if f <= 0:
            raise ValueError(f"focal_length: must be positive, got {f}")
        if not FOCAL_RANGE[0] <= f <= FOCAL_RANGE[1]:
            raise ValueError(f"focal_length: must lie in [{FOCAL_RANGE[0]:g}, {FOCAL_RANGE[1]:g}] (the compiled phi is "
                             f"accurate for 1e-20 <= f <= 1e40, measured against 50 digits), got {f:g}")
        if not 0 < a < np.pi / 2:
            raise ValueError(f"half_angle: must lie in (0, pi/2) radians, got {a}")
        object.__setattr__(self, "focal_length", f)
        object.__setattr__(self, "half_angle", a)
        h0 = _checks.vector(self.world_in_camera, "world_in_camera", 3)
        object.__setattr__(self, "world_in_camera", tuple(h0.tolist()))
        object.__setattr__(self, "principal_point", _checks.finite_scalar(self.principal_point, "principal_point"))

    @property
    def image_edge(self) -> float:
        """zeta_E = f tan(alpha): the image is the open interval (-zeta_E, zeta_E)."""
        return self.focal_length * np.tan(self.half_angle)


@dataclass(frozen=True)
class Edge:
    """Three collinear features at pi1 < pi2 < pi3 along the x-axis of the edge frame.

    The edge frame's y-axis points into the body; ``frame`` is its pose T_e = (theta, x, y)
    in the body frame (the default: the edge frame is the body frame).
    """

    features: tuple = (-0.5, 0.0, 0.5)
    frame: tuple = field(default=(0.0, 0.0, 0.0))

    def __post_init__(self):
        try:
            n = len(self.features)
        except TypeError:
            raise ValueError(f"features: expected three numbers, got {self.features!r}") from None
        if n != 3:
            raise ValueError(f"features: expected exactly three features, got {n}")
        pi = _checks.vector(self.features, "features", 3)
        if not (pi[0] < pi[1] < pi[2]):
            raise ValueError(f"features: must be strictly increasing (pi1 < pi2 < pi3), got {pi.tolist()}")
        require_size(pi[2] - pi[0], "features", "the edge's size, its span pi3 - pi1,")
        object.__setattr__(self, "features", tuple(pi.tolist()))
        object.__setattr__(self, "frame", tuple(_checks.vector(self.frame, "frame", 3).tolist()))


def pose_error(q, goal, scale: float = 1.0) -> float:
    """|q - goal| with theta's difference wrapped to (-pi, pi] and lengths in units of ``scale`` (an edge's
    feature span: what the loops' tolerance ``tol`` is measured in, so that it means the same at any size)."""
    d = np.asarray(q, dtype=float) - np.asarray(goal, dtype=float)
    return float(np.hypot(np.hypot(np.remainder(d[0] + np.pi, 2 * np.pi) - np.pi, d[1] / scale), d[2] / scale))


def geometry_values(camera: Camera, edge: Edge) -> dict[str, float]:
    """The named geometry parameters of the generated functions."""
    h0, te = camera.world_in_camera, edge.frame
    return {
        "f": camera.focal_length, "alpha": camera.half_angle,
        "pi1": edge.features[0], "pi2": edge.features[1], "pi3": edge.features[2],
        "h0_theta": h0[0], "h0_x": h0[1], "h0_y": h0[2],
        "te_theta": te[0], "te_x": te[1], "te_y": te[2],
    }


def geometry_vector(camera: Camera, edge: Edge) -> np.ndarray:
    """The prepared geometry input of the generated functions (geometry-only terms computed once)."""
    (prepared,) = _PREPARE(_PREPARE.pack(0, geometry_values(camera, edge))[None, :])
    return prepared[0]


@dataclass(frozen=True)
class Sensed:
    """What the camera sees of an edge at each state, and whether it is in V (eq. 8)."""

    z: np.ndarray       # (n, 3) image coordinates, meaningful only where visible
    v: np.ndarray       # (n,) facing function, eq. 6
    depth: np.ndarray   # (n, 3) feature depths along the optical axis
    visible: np.ndarray  # (n,) bool

    def reason(self, row: int, image_edge: float) -> str:
        """Why state ``row`` is outside V, in words."""
        why = []
        if self.v[row] <= 0:
            why.append(f"edge not facing the camera (v = {self.v[row]:.3g} <= 0)")
        for i in range(3):
            if self.depth[row, i] <= 0:
                why.append(f"feature {i + 1} behind the camera (depth {self.depth[row, i]:.3g} <= 0)")
            elif not abs(self.z[row, i]) < image_edge:
                why.append(f"feature {i + 1} outside the image (z = {self.z[row, i]:.6g}, "
                           f"image is (-{image_edge:.6g}, {image_edge:.6g}))")
        return "; ".join(why) or "on the boundary of the visible set"


def sense_all(geometry: np.ndarray, q: np.ndarray) -> Sensed:
    z, v, depth, visible = _SENSE(q, geometry)
    return Sensed(z, v[:, 0], depth, visible[:, 0] > 0.5)


def require_visible(sensed: Sensed, camera: Camera, name: str) -> None:
    if not sensed.visible[0]:
        raise _checks.ParameterError(name, f"outside the visible set V: {sensed.reason(0, camera.image_edge)}")


def sense(camera: Camera, edge: Edge, q) -> np.ndarray:
    """The image triple ``z = c(psi(q))`` (equation 9); with a ``PinholeCamera``, a ``SphereTarget`` and poses H,
    what the camera shows of the sphere (``navservo.se3.sense``).

    Parameters
    ----------
    camera : Camera
    edge : Edge
    q : (3,) or (N, 3) array_like
        Configurations ``(theta, x, y)``.

    Returns
    -------
    z : (3,) or (N, 3) ndarray
        The features' image coordinates.  A single state outside V raises ValueError; in a
        batch, rows outside V are NaN.
    """
    if isinstance(camera, se3.PinholeCamera):
        return se3.sense(camera, edge, q)
    Q, single = _checks.rows(q, "q")
    s = sense_all(geometry_vector(camera, edge), Q)
    if single:
        require_visible(s, camera, "q")
        return s.z[0]
    z = s.z.copy()
    z[~s.visible] = np.nan
    return z


def pose_from_image(camera: Camera, edge: Edge, z) -> np.ndarray:
    """The inverse ``c^-1``: the configuration q in V whose edge has image z, to rounding.

    Parameters
    ----------
    camera : Camera
    edge : Edge
    z : (3,) or (N, 3) array_like
        Images with ``-zE < z1 < z2 < z3 < zE``.

    Returns
    -------
    q : (3,) or (N, 3) ndarray
        The poses, theta in (-pi, pi].  A single z outside that set raises ValueError; in a batch
        such rows are NaN.

    Notes
    -----
    The closed form (derived) misses z by about eps / v near edge-on and can round to the mirror
    pose outside V; there it is reflected back and refined by Newton's method with the exact
    interaction matrix (runtime/c/pose.c, nav_pose_from_image), as in the C servo.

    z: (3,) or (N, 3) with -zE < z1 < z2 < z3 < zE.  A single z outside that set raises
    ValueError; in a batch such rows are NaN.  theta comes back in (-pi, pi].
    """
    Z, single = _checks.rows(z, "z")
    q = np.empty_like(Z)
    _ext.pose_from_image(np.ascontiguousarray(Z), geometry_vector(camera, edge), q)
    if single:
        if not np.all(np.isfinite(q[0])):
            raise ValueError(f"z: not the image of a visible edge: need -{camera.image_edge:.6g} "
                             f"< z1 < z2 < z3 < {camera.image_edge:.6g}, got {Z[0].tolist()}")
        return q[0]
    return q
