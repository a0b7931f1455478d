"""The sphere target in pixels: a renderer (exact ray casting) and the detector that reads zeta from an image.

The target is painted: the sphere's body in one colour, the marked point as a round spot of angular radius
``spot_radius`` about ``point``, and the tangent as two stripes along a great circle from the spot's rim, in
the direction ``tangent`` and (another colour) against it, ``stripe_length`` long and ``stripe_width`` wide
(angles on the sphere, radians); the background is black.  A camera is given in pixels (fx, fy, cx, cy):
pixel (u, v) at the centre of column u and row v sees the ray ((u - cx) / fx, (v - cy) / fy, 1).  Image
coordinates are returned in the model's units (``PinholeCamera.from_pixels``: a pixel of fx, about the
principal point), so ``detect`` returns what ``navservo.se3.sense`` does for that camera.

``detect`` reads:

* the outline: sub-pixel points where the image's coverage (its largest channel) crosses one half, fitted by
  a conic; the cone of rays that graze a sphere is the conic's matrix C = k (d d^T - cos^2 beta I), so its
  distinct eigenvector is the centre's direction d and its eigenvalues' ratio gives beta exactly;
* the marked point and the tangent: the image centroids of the spot and of each stripe the limb leaves in view
  (weights: how much of a pixel is that colour) are matched by those the sphere's geometry predicts (the
  painted regions integrated over their image area, hidden parts excluded), by Gauss-Newton on the marked
  point's image and the tangent's angle: no perspective or curvature bias beyond the quadrature's and the
  pixels'.

The error model (a contract, held by tests/test_sphere_image.py on renders at 4 x 4 rays a pixel, clean and
with sensor noise of up to 4 counts in 255): s within 0.05 pixel, beta within 1e-4 rad, m within 0.5 pixel
and tau within 0.02 rad.  Paint counts above a floor that rises with the image's noise (the RMS of its dark
background); a frame too noisy to tell paint from noise is not detected.  A frame is not detected (None)
when the spot, or both stripes, cover fewer than ``least_pixels`` pixels: near the sphere's limb the spot
is foreshortened away, so some poses of V have no detectable marked point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _checks, se3

#: The paint's colours (RGB in [0, 1]) on a black background; the detector reads each by its channel.
COLOURS = {"body": (1.0, 1.0, 1.0), "spot": (1.0, 0.0, 0.0), "back": (0.0, 1.0, 0.0), "stripe": (0.0, 0.0, 1.0)}
#: A pixel counts toward a colour's centroid above this share of it, or above NOISE_FLOORS times the image's
#: noise (the RMS of its dark background) where that is higher: noise below it is ignored.
PAINT_FLOOR, NOISE_FLOORS = 0.1, 8.0
#: The outline's fit: at most this RMS distance (pixels) of its edge points from the fitted conic, and the
#: cone's two equal eigenvalues within this relative spread, or the image shows no sphere.
OUTLINE_RMS, CONE_SPREAD = 0.5, 0.05


@dataclass(frozen=True)
class SpherePaint:
    """How the sphere target is painted (angles on the sphere in radians; the colours are ``COLOURS``'): a spot at
    the marked point, a stripe from its rim along the tangent and a back stripe along minus the tangent (in another
    colour: whichever the sphere's limb does not hide gives the tangent's direction and sign)."""

    spot_radius: float = 0.12
    stripe_length: float = 0.45
    stripe_width: float = 0.07

    def __post_init__(self):
        for name in ("spot_radius", "stripe_length", "stripe_width"):
            if not 0 < _checks.positive_scalar(getattr(self, name), name) < np.pi / 2:
                raise _checks.ParameterError(name, "must lie in (0, pi/2)")


@dataclass(frozen=True)
class PixelCamera:
    """A pinhole camera in pixels: focal lengths fx, fy, principal point cx, cy, image width x height."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self):
        for name in ("fx", "fy"):
            _checks.positive_scalar(getattr(self, name), name)
        for name in ("width", "height"):
            _checks.whole(getattr(self, name), name, 8)
        for name, size in (("cx", self.width), ("cy", self.height)):
            c = _checks.finite_scalar(getattr(self, name), name)
            if not 0 < c < size:
                raise _checks.ParameterError(name, f"the principal point must lie inside the image (0, {size}), "
                                             f"got {c:g}")

    @property
    def model(self) -> se3.PinholeCamera:
        """The model camera (``PinholeCamera.from_pixels``)."""
        return se3.PinholeCamera.from_pixels(self.fx, self.fy, self.cx, self.cy, self.width, self.height)

    def rays(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The unnormalized rays (x, y, 1) of pixel positions u, v (any shape): (..., 3)."""
        return np.stack([(u - self.cx) / self.fx, (v - self.cy) / self.fy, np.ones_like(u, dtype=float)], axis=-1)

    def to_model(self, u, v) -> np.ndarray:
        """Pixel positions in the model's image units (a pixel of fx about the principal point): (..., 2)."""
        return np.stack([np.asarray(u, float) - self.cx, (np.asarray(v, float) - self.cy) * self.fx / self.fy], -1)


def render(camera: PixelCamera, target: se3.SphereTarget, H, paint: SpherePaint = SpherePaint(),
           supersample: int = 4) -> np.ndarray:
    """The painted target at pose H seen by the camera, ray cast exactly with supersample^2 rays a pixel:
    an image (height, width, 3) of floats in [0, 1]."""
    P, single = se3.poses(H)
    if not single:
        raise _checks.ParameterError("H", "expected one pose (4, 4)")
    k = _checks.whole(supersample, "supersample", 1, 16)
    R, p = P[0, :9].reshape(3, 3), P[0, 9:]
    if not np.linalg.norm(p) > target.radius:
        raise _checks.ParameterError("H", "the camera is inside the sphere")
    offsets = (np.arange(k) + 0.5) / k - 0.5
    u = (np.arange(camera.width)[None, :, None, None] + offsets[None, None, None, :])
    v = (np.arange(camera.height)[:, None, None, None] + offsets[None, None, :, None])
    u, v = np.broadcast_arrays(u, v)
    r = camera.rays(u, v)
    r /= np.linalg.norm(r, axis=-1, keepdims=True)
    along = r @ p
    disc = along ** 2 - p @ p + target.radius ** 2
    t = along - np.sqrt(np.where(disc > 0, disc, 0.0))
    hit = (disc > 0) & (t > 0)                                  # the sphere in front of the camera
    normal = (t[..., None] * r - p) @ R / target.radius          # the hit point's normal in the target frame
    n0, t0 = np.asarray(target.point, float), np.asarray(target.tangent, float)
    b0 = np.cross(n0, t0)
    angle = np.arccos(np.clip(normal @ n0, -1, 1))
    ahead = np.arctan2(normal @ t0, normal @ n0)                # along the great circle through n0 and t0
    across = np.arcsin(np.clip(normal @ b0, -1, 1))
    spot = hit & (angle < paint.spot_radius)
    lane = hit & ~spot & (np.abs(across) < paint.stripe_width / 2)
    reach = paint.spot_radius + paint.stripe_length
    image = np.zeros((*u.shape, 3))
    image[hit] = COLOURS["body"]
    image[lane & (ahead > 0) & (ahead < reach)] = COLOURS["stripe"]
    image[lane & (ahead < 0) & (ahead > -reach)] = COLOURS["back"]
    image[spot] = COLOURS["spot"]
    return image.mean(axis=(2, 3))


def _half_crossings(c: np.ndarray) -> np.ndarray:
    """Sub-pixel points (u, v) where the coverage c crosses 1/2 between horizontal or vertical neighbours."""
    out = []
    for axis in (0, 1):
        a, b = (c[:-1, :], c[1:, :]) if axis == 0 else (c[:, :-1], c[:, 1:])
        rows, cols = np.nonzero((a - 0.5) * (b - 0.5) < 0)
        f = (0.5 - a[rows, cols]) / (b[rows, cols] - a[rows, cols])
        out.append(np.column_stack([cols + (f if axis == 1 else 0), rows + (f if axis == 0 else 0)]))
    return np.vstack(out)


def _cone(points: np.ndarray) -> tuple[np.ndarray, float, float]:
    """(d, beta, spread) of the cone through the rays of points (N, 2) in normalized coordinates: the conic
    fitted to them (algebraic least squares, after scaling) is k (d d^T - cos^2 beta I); spread is the relative
    difference of its two equal eigenvalues (0 for a sphere's cone; NaN if the conic is no cone about a ray)."""
    scale = 1 / np.sqrt(np.mean(np.sum(points ** 2, axis=1)) + 1e-300)
    x, y = points[:, 0] * scale, points[:, 1] * scale
    A = np.column_stack([x * x, x * y, y * y, x, y, np.ones_like(x)])
    a, b, c, d, e, f = np.linalg.svd(A, full_matrices=False)[2][-1]
    S = np.diag([scale, scale, 1.0])
    C = S @ np.array([[a, b / 2, d / 2], [b / 2, c, e / 2], [d / 2, e / 2, f]]) @ S
    w, V = np.linalg.eigh(C)
    signs = np.sign(w)
    if abs(np.sum(signs)) != 1:                                      # not one sign against two: no cone
        return np.full(3, np.nan), np.nan, np.nan
    odd = int(np.flatnonzero(signs != np.sign(np.sum(signs)))[0])   # the eigenvalue whose sign differs
    others = np.delete(w, odd)
    direction = V[:, odd] * np.sign(V[2, odd])
    spread = float(abs(others[0] - others[1]) / abs(others.mean()))
    return direction, float(np.arctan(np.sqrt(-w[odd] / others.mean()))), spread


#: Quadrature of the painted regions: points across the spot's radius and around it, and along and across the
#: stripe.
_RINGS, _AROUND, _ALONG, _ACROSS = 8, 24, 24, 5


def _paint_points(n: np.ndarray, t: np.ndarray, paint: SpherePaint) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Unit normals of quadrature points (midpoint rules) over the spot and the two stripes, with their surface
    area weights: name -> ((N, 3), (N,))."""
    b = np.cross(n, t)
    r = (np.arange(_RINGS) + 0.5) / _RINGS * paint.spot_radius
    phi = (np.arange(_AROUND) + 0.5) / _AROUND * 2 * np.pi
    r, phi = (x.ravel() for x in np.meshgrid(r, phi))
    out = {"spot": (np.cos(r)[:, None] * n + np.sin(r)[:, None] * (np.cos(phi)[:, None] * t
                                                                 + np.sin(phi)[:, None] * b), np.sin(r))}
    a = paint.spot_radius + (np.arange(_ALONG) + 0.5) / _ALONG * paint.stripe_length
    c = ((np.arange(_ACROSS) + 0.5) / _ACROSS - 0.5) * paint.stripe_width
    a, c = (x.ravel() for x in np.meshgrid(a, c))
    for name, sign in (("stripe", 1), ("back", -1)):
        out[name] = (np.cos(c)[:, None] * (np.cos(a)[:, None] * n + sign * np.sin(a)[:, None] * t)
                     + np.sin(c)[:, None] * b, np.cos(c))
    return out


def _grid_faces(rows: int, cols: int, points: np.ndarray) -> np.ndarray:
    """The triangles (M, 3) of a grid of (rows + 1) x (cols + 1) points on a sphere about the origin (row-major in
    ``points``, (N, 3)), each wound counter-clockwise seen from outside."""
    i, j = (x.ravel() for x in np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij"))
    a, b, c, d = i * (cols + 1) + j, (i + 1) * (cols + 1) + j, (i + 1) * (cols + 1) + j + 1, i * (cols + 1) + j + 1
    faces = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    tri = points[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    inward = np.sum(normal * tri.sum(axis=1), axis=1) < 0
    faces[inward] = faces[inward][:, ::-1]
    area = np.linalg.norm(normal, axis=1)
    return faces[area > 1e-12 * area.max()]                        # a pole's degenerate triangles dropped


def meshes(target: se3.SphereTarget, paint: SpherePaint = SpherePaint(), lift: float = 5e-4,
           steps: float = 0.025) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Triangle meshes of the painted target in its frame, for a renderer that draws triangles (MuJoCo):
    "body", the sphere, and "spot", "stripe" and "back", the regions ``detect`` reads (their vertices ``lift`` sphere
    radii above it, so that they are drawn over it).  Edges are at most about ``steps`` radians long, so the body's
    outline is within ``radius * steps^2 / 8`` of the sphere's.  name -> (vertices (N, 3), faces (M, 3), wound
    counter-clockwise seen from outside)."""
    lift, steps = _checks.positive_scalar(lift, "lift"), _checks.positive_scalar(steps, "steps")
    if not steps <= 0.1:
        raise _checks.ParameterError("steps", f"at most 0.1 rad, got {steps:g}")
    n, t = np.asarray(target.point, float), np.asarray(target.tangent, float)
    b = np.cross(n, t)
    count = lambda angle: max(int(np.ceil(angle / steps)), 2)     # noqa: E731
    out = {}
    polar, around = np.linspace(0, np.pi, count(np.pi) + 1), np.linspace(0, 2 * np.pi, count(2 * np.pi) + 1)
    P, A = np.meshgrid(polar, around, indexing="ij")
    sphere = np.stack([np.sin(P) * np.cos(A), np.sin(P) * np.sin(A), np.cos(P)], -1).reshape(-1, 3)
    out["body"] = (target.radius * sphere, _grid_faces(len(polar) - 1, len(around) - 1, sphere))
    r, phi = np.linspace(0, paint.spot_radius, count(paint.spot_radius) + 1), around
    R, F = np.meshgrid(r, phi, indexing="ij")
    spot = (np.cos(R)[..., None] * n + np.sin(R)[..., None] * (np.cos(F)[..., None] * t
                                                              + np.sin(F)[..., None] * b)).reshape(-1, 3)
    out["spot"] = (spot, _grid_faces(len(r) - 1, len(phi) - 1, spot))
    a = paint.spot_radius + np.linspace(0, paint.stripe_length, count(paint.stripe_length) + 1)
    c = np.linspace(-paint.stripe_width / 2, paint.stripe_width / 2, count(paint.stripe_width) + 1)
    Aa, C = np.meshgrid(a, c, indexing="ij")
    for name, sign in (("stripe", 1), ("back", -1)):
        lane = (np.cos(C)[..., None] * (np.cos(Aa)[..., None] * n + sign * np.sin(Aa)[..., None] * t)
                + np.sin(C)[..., None] * b).reshape(-1, 3)
        out[name] = (lane, _grid_faces(len(a) - 1, len(c) - 1, lane))
    for name in ("spot", "stripe", "back"):
        points, faces = out[name]
        out[name] = (target.radius * (1 + lift) * points, faces)
    return out


def _image_centroid(centre: np.ndarray, normals: np.ndarray, area: np.ndarray, f: float) -> np.ndarray:
    """The model-image centroid of a painted region of the unit-radius sphere at ``centre``: its points weighted
    by the image area each covers (solid angle -r . N dA / |X|^2 over cos^3 of the angle off the axis), hidden
    points (facing away) weighted 0."""
    X = centre + normals
    dist = np.linalg.norm(X, axis=1)
    facing = np.clip(-np.sum(X * normals, axis=1) / dist, 0, None)
    w = area * facing / dist ** 2 / (X[:, 2] / dist) ** 3
    return f * np.sum(w[:, None] * X[:, :2] / X[:, 2:], axis=0) / max(w.sum(), 1e-300)


def _normal_at(centre: np.ndarray, m: np.ndarray, f: float) -> np.ndarray:
    """The unit normal where the ray through model-image point m meets the unit sphere at centre (its near side;
    the grazing point if the ray misses)."""
    r = np.r_[m / f, 1.0]
    r /= np.linalg.norm(r)
    along = r @ centre
    t = along - np.sqrt(max(along ** 2 - centre @ centre + 1, 0.0))
    return t * r - centre


def _tangent(n: np.ndarray, psi: float) -> np.ndarray:
    """The unit tangent at angle psi in a frame across n."""
    e1 = np.cross(n, [0.0, 0.0, 1.0] if abs(n[2]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return np.cos(psi) * e1 + np.sin(psi) * np.cross(n, e1)


def _refine(centre: np.ndarray, f: float, seen: dict[str, np.ndarray], paint: SpherePaint,
            iterations: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """(n, t) whose painted regions have the measured image centroids ``seen`` (name -> centroid, the spot and the
    stripes in view): Gauss-Newton on the marked point's image m (2) and the tangent's angle psi (1), from m =
    the spot's centroid and the best of 16 angles."""
    names = list(seen)

    def predict(x):
        n = _normal_at(centre, x[:2], f)
        points = _paint_points(n, _tangent(n, x[2]), paint)
        return np.concatenate([_image_centroid(centre, *points[k], f) for k in names])

    want = np.concatenate([seen[k] for k in names])
    psis = np.linspace(-np.pi, np.pi, 16, endpoint=False)
    spot = seen["spot"]
    x = np.r_[spot, psis[np.argmin([np.linalg.norm(predict(np.r_[spot, p]) - want) for p in psis])]]
    for _ in range(iterations):
        y = predict(x)
        steps = np.r_[[1e-6 * max(1.0, np.abs(x[:2]).max())] * 2, 1e-6]
        J = np.column_stack([(predict(x + h * e) - y) / h for h, e in zip(steps, np.eye(3), strict=True)])
        dx = np.linalg.lstsq(J, want - y, rcond=None)[0]
        x = x + dx
        if np.all(np.abs(dx) <= 1e-9 * np.r_[max(1.0, np.abs(x[:2]).max())] * np.ones(3)):
            break
    n = _normal_at(centre, x[:2], f)
    return n, _tangent(n, x[2])


def _off_cone(rays: np.ndarray, d: np.ndarray, beta: float, f: float) -> np.ndarray:
    """The distances in pixels (of focal length f) of rays (N, 2) from the cone of axis d and half-angle beta."""
    r = np.column_stack([rays, np.ones(len(rays))])
    return f * np.abs(np.arccos(np.clip(r @ d / np.linalg.norm(r, axis=1), -1, 1)) - beta)


def _outline(rays: np.ndarray, f: float) -> tuple[np.ndarray, float] | None:
    """(d, beta) of the sphere whose outline the edge rays (N, 2) trace, or None if they trace none: fitted,
    the points beyond three times the median distance (and half a pixel) dropped, fitted again, and then
    checked (``OUTLINE_RMS``, ``CONE_SPREAD``)."""
    try:
        for _ in range(2):
            d, beta, spread = _cone(rays)
            if not (np.isfinite(beta) and 0 < beta < np.pi / 2):
                return None
            off = _off_cone(rays, d, beta, f)
            keep = off <= max(3 * np.median(off), 0.5)
            if keep.sum() < 12:
                return None
            rays = rays[keep]
        d, beta, spread = _cone(rays)
    except np.linalg.LinAlgError:
        return None
    if not (np.isfinite(beta) and 0 < beta < np.pi / 2 and spread <= CONE_SPREAD):
        return None
    rms = float(np.sqrt(np.mean(_off_cone(rays, d, beta, f) ** 2)))
    return (d, beta) if rms <= OUTLINE_RMS else None


def detect(image, camera: PixelCamera, paint: SpherePaint = SpherePaint(), least_pixels: int = 12):
    """zeta = (s, beta, m, tau) read from an RGB image (height, width, 3) of the painted target (floats in [0, 1],
    or non-negative integers over their type's range), in the model's image units; None (not detected) if the
    sphere, its spot, or both stripes cover fewer than ``least_pixels`` pixels, if the sphere touches the image's
    border (its outline cut), or if the outline is no sphere's (``_outline``)."""
    if not isinstance(camera, PixelCamera):
        raise _checks.ParameterError("camera", f"expected a PixelCamera, got {type(camera).__name__}")
    if not isinstance(paint, SpherePaint):
        raise _checks.ParameterError("paint", f"expected a SpherePaint, got {type(paint).__name__}")
    least_pixels = _checks.whole(least_pixels, "least_pixels", 1)
    raw = np.asarray(image)
    if raw.shape != (camera.height, camera.width, 3):
        raise _checks.ParameterError("image", f"expected a ({camera.height}, {camera.width}, 3) RGB image, got "
                                     f"shape {raw.shape}")
    if raw.dtype.kind in "iu":                                  # a camera's 8- or 16-bit frame
        if raw.min() < 0:
            raise _checks.ParameterError("image", "an integer image's values must not be negative")
        scale = float(np.iinfo(raw.dtype).max)
    elif raw.dtype.kind == "f":
        if not (np.all(np.isfinite(raw)) and raw.min() >= 0 and raw.max() <= 1):
            raise _checks.ParameterError("image", "a float image's values must be finite and in [0, 1]")
        scale = 1.0
    else:
        raise _checks.ParameterError("image", f"expected real pixel values, got dtype {raw.dtype}")
    coverage = np.maximum(np.maximum(raw[..., 0], raw[..., 1]), raw[..., 2]) / scale
    if np.sum(coverage > 0.5) < least_pixels:
        return None
    if np.any(coverage[[0, -1], :] > 0.5) or np.any(coverage[:, [0, -1]] > 0.5):
        return None
    # Everything but the noise's RMS reads the pixels above PAINT_FLOOR and their neighbours only: the box
    # around them (outside it every pixel is background).
    rows, cols = (np.flatnonzero(np.any(coverage > PAINT_FLOOR, axis=a)) for a in (1, 0))
    top, left = max(rows[0] - 1, 0), max(cols[0] - 1, 0)
    box = (slice(top, rows[-1] + 2), slice(left, cols[-1] + 2))
    img, coverage = raw[box] / scale, coverage[box]
    bright = raw[box][coverage >= 0.25]                              # the rest is the background, and its noise
    wide = np.int64 if raw.dtype.kind in "iu" else np.float64        # integers summed exactly
    squares = float(np.sum(raw.astype(wide) ** 2) - np.sum(bright.astype(wide) ** 2)) / scale ** 2
    dark = raw.size - bright.size
    floor = max(PAINT_FLOOR, NOISE_FLOORS * float(np.sqrt(max(squares, 0.0) / dark))) if dark else PAINT_FLOOR
    if floor >= 0.5:
        return None                                                  # too noisy to tell paint from noise
    rim = _half_crossings(coverage) + (left, top)
    rays = camera.rays(rim[:, 0], rim[:, 1])[:, :2]
    fit = _outline(rays, camera.fx)
    if fit is None:
        return None
    d, beta = fit
    s = camera.fx * d[:2] / d[2]
    sphere = coverage > floor
    weights = {}
    for name, i in (("spot", 0), ("back", 1), ("stripe", 2)):
        share = img[..., i] - np.max(np.delete(img, i, axis=2), axis=2)   # how much of a pixel is that colour
        weights[name] = np.where(share > floor, np.clip(share, 0, 1), 0.0) * sphere
    seen = [k for k in ("spot", "stripe", "back") if np.sum(weights[k] > 0.5) >= least_pixels]
    if "spot" not in seen or len(seen) < 2:
        return None
    vv, uu = np.mgrid[top:top + coverage.shape[0], left:left + coverage.shape[1]]
    centroids = {k: camera.to_model(np.sum(weights[k] * uu) / weights[k].sum(),
                                    np.sum(weights[k] * vv) / weights[k].sum()) for k in seen}
    centre = d / np.sin(beta)                                        # the sphere's centre in sphere radii
    try:
        n, t = _refine(centre, camera.fx, centroids, paint)
    except np.linalg.LinAlgError:
        return None
    P = centre + n
    g = np.array([t[0] * P[2] - P[0] * t[2], t[1] * P[2] - P[1] * t[2]])
    zeta = np.r_[s, beta, camera.fx * P[:2] / P[2], g / np.linalg.norm(g)]
    return zeta if np.all(np.isfinite(zeta)) and n @ centre < -1e-9 else None
