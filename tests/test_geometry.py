"""The geometry: the camera and the edge (in model units and in pixels), c and its closed-form
inverse pose_from_image (backward stable near edge-on and for crowded images), the mirror and flip
poses, and every bad camera, edge and image."""

import numpy as np
import pytest

import navservo as nv
from conftest import visible_states


def test_pose_from_image_inverts_sense(camera, edge, ctrl):
    Q = visible_states(ctrl, 5000, seed=3, low=(-1.4, -3, 0.3), high=(1.4, 3, 6))
    back = nv.pose_from_image(camera, edge, nv.sense(camera, edge, Q))
    dtheta = np.angle(np.exp(1j * (back[:, 0] - Q[:, 0])))
    assert np.max(np.abs(dtheta)) < 1e-9
    assert np.max(np.abs(back[:, 1:] - Q[:, 1:])) < 1e-8


def test_pose_from_image_with_offset_frames():
    cam = nv.Camera(1.3, 0.6, world_in_camera=(0.2, -0.1, 0.4))
    edge = nv.Edge((-0.3, 0.1, 0.7), frame=(0.3, 0.2, -0.1))
    q = np.array([0.1, 0.3, 2.0])
    z = nv.sense(cam, edge, q)
    assert np.allclose(nv.pose_from_image(cam, edge, z), q, atol=1e-12)


@pytest.mark.parametrize("camera, edge", [
    (nv.Camera(), nv.Edge()),
    (nv.Camera(800.0), nv.Edge((0.1, 0.4, 0.9), frame=(2.0, 0.3, -0.4))),
    (nv.Camera(1e-3, 1.0, world_in_camera=(0.3, -0.2, 0.5)), nv.Edge()),
])
def test_pose_from_image_is_backward_stable_near_edge_on(camera, edge):
    """Issue 13's inverse: for images of poses within v = 5e-9..2e-4 of edge-on, a pose in V whose image is z
    to within 64 ulps of |z| (the closed form alone: 26-28 % of these outside V at v ~ 1e-8, misses to 5e-7)."""
    from navservo.geometry import geometry_vector, sense_all

    g = geometry_vector(camera, edge)
    rng = np.random.default_rng(5)
    for v in (1e-4, 1e-6, 1e-8):
        n = 4000
        x, y = rng.normal(0, 0.5, n), rng.uniform(2, 5, n)
        theta = rng.choice([-1, 1], n) * np.arccos(v * rng.uniform(0.5, 2, n) / np.hypot(x, y)) - np.arctan2(x, y)
        s = sense_all(g, np.column_stack([theta, x, y]))  # v of the camera-frame pose; frames only move it
        z = s.z[s.visible]
        assert len(z) > 1000
        back = sense_all(g, nv.pose_from_image(camera, edge, z))
        assert back.visible.all()
        assert np.max(np.abs(back.z - z) / np.max(np.abs(z), axis=1, keepdims=True)) < 64 * np.finfo(float).eps


@pytest.mark.parametrize("focal_length", [2.0, 800.0])
def test_pose_from_image_is_backward_stable_for_crowded_images(focal_length):
    """Ordered images whose features lie 1e-6..1e-9 zE apart (far away or edge-on): a pose in V whose image
    is z to rounding at that pose, eps (|z| + |dz/dq| |q|) per feature (measured: at most 3.1; plain Newton
    steps, which stop where a full step leaves V, missed by 3e-6 of |z| at 1e-9 zE)."""
    from navservo._compiled import Compiled
    from navservo.geometry import geometry_vector, sense_all

    cam = nv.Camera(focal_length=focal_length, half_angle=1.0, world_in_camera=(0.3, -0.2, 0.5))
    edge = nv.Edge((0.1, 0.4, 0.9), frame=(2.0, 0.3, -0.4))
    g = geometry_vector(cam, edge)
    rng = np.random.default_rng(3)
    for crowd in (1e-6, 1e-9):
        middle = rng.uniform(-0.8, 0.8, 3000) * cam.image_edge
        gaps = rng.uniform(0.2, 1, (3000, 2)) * crowd * cam.image_edge
        z = np.column_stack([middle - gaps[:, 0], middle, middle + gaps[:, 1]])
        q = nv.pose_from_image(cam, edge, z)
        back = sense_all(g, q)
        assert back.visible.all()
        _, L = Compiled("navservo_interaction")(q, g)
        rounding = np.finfo(float).eps * (np.abs(z) + np.einsum("nij,nj->ni", np.abs(L.reshape(-1, 3, 3)), np.abs(q)))
        assert np.max(np.abs(back.z - z) / rounding) < 8


def _reflected(name):
    """(geometry, Q, R, the facing of Q and of R) for 500 random poses Q and their reflections R by the
    derived function ``name``, after checking that it is an involution keeping the middle feature's image."""
    from navservo._compiled import Compiled
    from navservo.geometry import geometry_vector, sense_all

    reflect = Compiled(name)
    g = geometry_vector(nv.Camera(1.3, 0.6, world_in_camera=(0.2, -0.1, 0.4)),
                        nv.Edge((-0.3, 0.1, 0.7), frame=(0.3, 0.2, -0.1)))
    rng = np.random.default_rng(2)
    Q = np.column_stack([rng.uniform(-np.pi, np.pi, 500), rng.uniform(-2, 2, 500), rng.uniform(1, 6, 500)])
    (R,) = reflect(Q, g)
    (back,) = reflect(R, g)
    assert np.allclose(np.angle(np.exp(1j * (back[:, 0] - Q[:, 0]))), 0, atol=1e-12)
    assert np.allclose(back[:, 1:], Q[:, 1:], atol=1e-12)
    a, b = sense_all(g, Q), sense_all(g, R)
    assert np.allclose(a.z[:, 1], b.z[:, 1], rtol=1e-12, atol=1e-12)
    return a.v, b.v


def test_mirror_pose_reflects_the_edge_in_its_middle_ray():
    """navservo_mirror_pose: an involution that keeps the middle feature's image and flips the facing."""
    v, v_mirror = _reflected("navservo_mirror_pose")
    assert np.allclose(v, -v_mirror, rtol=1e-9, atol=1e-12)


def test_flip_pose_reverses_the_tilt_and_nearly_keeps_a_far_image():
    """navservo_flip_pose: an involution that keeps the middle feature's image and the facing's sign and
    reverses the edge's tilt to the line of sight; an affine camera cannot tell the two apart, so their
    images part as 1 / depth^2 (relative to the image's size, as 1 / depth)."""
    from navservo._compiled import Compiled
    from navservo.geometry import geometry_vector, sense_all

    v, v_flip = _reflected("navservo_flip_pose")
    assert np.all(np.sign(v) == np.sign(v_flip))
    g, size = geometry_vector(nv.Camera(), nv.Edge()), []
    for depth in (10.0, 100.0):                # the default problem moved away along the optical axis
        q = np.array([[0.4, 0.0, depth]])
        (f,) = Compiled("navservo_flip_pose")(q, g)
        d0, d1 = sense_all(g, q), sense_all(g, f)
        assert d1.visible[0] and abs(f[0, 0] + 0.4) < 1e-12    # facing the camera: the tilt is theta
        size.append(np.max(np.abs(d1.z - d0.z)) / np.ptp(d0.z))
    assert 8 < size[0] / size[1] < 12, size


@pytest.mark.parametrize("kwargs, match", [
    (dict(focal_length=0.0), "focal_length: must be positive"),
    (dict(focal_length=-1.0), "focal_length: must be positive"),
    (dict(focal_length=np.nan), "focal_length: must be finite"),
    (dict(half_angle=0.0), "half_angle: must lie in"),
    (dict(half_angle=np.pi / 2), "half_angle: must lie in"),
    (dict(half_angle="wide"), "half_angle: expected a real number"),
    (dict(world_in_camera=(0, 0)), r"world_in_camera: expected shape \(3,\)"),
])
def test_bad_camera(kwargs, match):
    with pytest.raises(ValueError, match=match):
        nv.Camera(**kwargs)


@pytest.mark.parametrize("features, match", [
    ((0.0, 1.0), "exactly three features"),
    ((0.0, 1.0, 2.0, 3.0), "exactly three features"),
    ((0.0, 0.0, 1.0), "strictly increasing"),
    ((1.0, 0.0, -1.0), "strictly increasing"),
    ((0.0, np.inf, 1.0), "must be finite"),
    (5.0, "expected three numbers"),
])
def test_bad_edge(features, match):
    with pytest.raises(ValueError, match="features: .*" + match):
        nv.Edge(features=features)


def test_bad_images(camera, edge):
    with pytest.raises(ValueError, match="z: not the image of a visible edge"):
        nv.pose_from_image(camera, edge, (0.2, 0.1, 0.3))
    with pytest.raises(ValueError, match="z: not the image of a visible edge"):
        nv.pose_from_image(camera, edge, (-0.5, 0.0, 1.5))
    with pytest.raises(ValueError, match=r"z: expected shape"):
        nv.pose_from_image(camera, edge, (0.1, 0.2))
    batch = nv.pose_from_image(camera, edge, [[-0.2, 0.0, 0.2], [0.2, 0.1, 0.3]])
    assert np.all(np.isfinite(batch[0])) and np.all(np.isnan(batch[1]))


def test_a_camera_in_pixels():
    """One row of a real camera: f and the principal point in pixels, the row's width."""
    cam = nv.Camera.from_pixels(800.0, 300.0, 640)
    assert cam.focal_length == 800.0 and cam.image_edge == pytest.approx(300.0)   # symmetric about c_x
    edge = nv.Edge((-0.1, 0.0, 0.1))
    q = np.array([0.05, 0.02, 2.0])
    z = nv.sense(cam, edge, q)
    px = cam.to_pixels(z)
    d = np.array([[np.cos(q[0]), np.sin(q[0])]]) * np.array(edge.features)[:, None] + q[1:]   # features, camera frame
    np.testing.assert_allclose(px, 800.0 * d[:, 0] / d[:, 1] + 300.0, rtol=1e-14)            # u = f x / y + c_x
    np.testing.assert_allclose(nv.pose_from_image(cam, edge, cam.to_image(px)), q, atol=1e-12)
    for args, match in [((0.0, 300, 640), "focal_length_px"), ((800, 700, 640), "principal_point_px"),
                        ((800, 300, -1), "width_px"), ((800, True, 640), "principal_point_px")]:
        with pytest.raises(ValueError, match=match):
            nv.Camera.from_pixels(*args)
