"""navservo.sphere_image: the painted sphere target's renderer and detector, checked against what the camera
shows (navservo.sense) at known poses, and the cone's recovery against outlines computed here by hand."""

import numpy as np
import pytest

import navservo as nv
from navservo import se3
from navservo import sphere_image as si

#: fy != fx and the principal point off the image's centre: the detector must use all four.
CAMERA = si.PixelCamera(fx=450.0, fy=440.0, cx=247.0, cy=176.0, width=480, height=360)
TARGET = nv.SphereTarget(radius=0.1, point=(0.0, 0.6, -0.8), tangent=(1.0, 0.0, 0.0))


def _goal() -> np.ndarray:
    H = np.eye(4)
    H[:3, :3], H[:3, 3] = se3.rotation((0.0, 0.2, 0.0)), (0.05, 0.02, 1.0)
    return H


def _poses(n: int, seed: int) -> np.ndarray:
    ctrl = nv.SE3Controller(CAMERA.model, TARGET, _goal())
    return se3.random_starts(ctrl, n, np.random.default_rng(seed), reach=1.4)


def _errors(zeta: np.ndarray, true: np.ndarray) -> np.ndarray:
    """(s in px, beta in rad, m in px, tau in rad)."""
    return np.r_[np.abs(zeta[:2] - true[:2]).max(), abs(zeta[2] - true[2]), np.abs(zeta[3:5] - true[3:5]).max(),
                 np.arccos(np.clip(zeta[5:] @ true[5:], -1, 1))]


def test_the_detector_reads_what_the_camera_shows_within_its_error_model():
    """The module's stated error model: s within 0.05 px, beta within 1e-4 rad, m within 0.5 px, tau within
    0.02 rad; not detected only where the spot, or both stripes, are too foreshortened or hidden (near the sphere's
    limb) to cover 12 pixels."""
    detected = 0
    for H in _poses(10, seed=3):
        image = si.render(CAMERA, TARGET, H)
        zeta = si.detect(image, CAMERA)
        covers = [np.sum(np.clip(image[..., i] - np.delete(image, i, axis=2).max(axis=2), 0, 1) > 0.5)
                  for i in range(3)]                               # the spot, the back stripe, the stripe
        if zeta is None:
            assert covers[0] < 12 or max(covers[1:]) < 12, covers
            continue
        detected += 1
        err = _errors(zeta, nv.sense(CAMERA.model, TARGET, H))
        assert err[0] <= 0.05 and err[1] <= 1e-4 and err[2] <= 0.5 and err[3] <= 0.02, err
    assert detected >= 7


def test_the_cone_of_an_outline_gives_the_centre_s_direction_and_angular_radius_exactly():
    """Rays grazing a sphere, written here by hand: the fitted conic's eigen-structure returns d and beta."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        p = np.r_[rng.uniform(-0.4, 0.4, 2), rng.uniform(0.8, 3.0)]
        rho = rng.uniform(0.05, 0.3)
        d, beta = p / np.linalg.norm(p), np.arcsin(rho / np.linalg.norm(p))
        e1 = np.cross(d, (0.0, 1.0, 0.0))
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(d, e1)
        a = rng.uniform(0, 2 * np.pi, 50)
        rays = np.cos(beta) * d + np.sin(beta) * (np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2)
        got_d, got_beta, spread = si._cone(rays[:, :2] / rays[:, 2:])
        np.testing.assert_allclose(got_d, d, atol=1e-10)
        assert got_beta == pytest.approx(beta, rel=1e-10) and spread < 1e-9


def test_a_view_without_the_target_or_with_its_outline_cut_is_not_detected():
    assert si.detect(np.zeros((CAMERA.height, CAMERA.width, 3)), CAMERA) is None
    H = _goal()
    H[:3, 3] = (0.6, 0.0, 1.0)                                     # the sphere across the image's right border
    assert si.detect(si.render(CAMERA, TARGET, H), CAMERA) is None
    H = _goal()
    H[:3, :3] = se3.rotation((np.pi, 0.0, 0.0)) @ H[:3, :3]         # the marked point on the far side
    image = si.render(CAMERA, TARGET, H)
    assert image.max() > 0 and si.detect(image, CAMERA) is None


def test_an_eight_bit_frame_reads_as_its_float_image_does():
    image = si.render(CAMERA, TARGET, _goal())
    frame = np.round(image * 255).astype(np.uint8)
    np.testing.assert_allclose(si.detect(frame, CAMERA), si.detect(image, CAMERA), rtol=0, atol=0.05)


def test_a_noisy_eight_bit_frame_stays_within_the_error_model():
    """Sensor noise of a few counts (the background's too) neither moves the read beyond its error model nor
    loses the target."""
    image, true = si.render(CAMERA, TARGET, _goal()), nv.sense(CAMERA.model, TARGET, _goal())
    rng = np.random.default_rng(4)
    for counts in (1.0, 4.0):
        frame = np.clip(np.round(255 * image + rng.normal(0, counts, image.shape)), 0, 255).astype(np.uint8)
        frame[[0, -1], :] = frame[:, [0, -1]] = 0
        err = _errors(si.detect(frame, CAMERA), true)
        assert err[0] <= 0.05 and err[1] <= 1e-4 and err[2] <= 0.5 and err[3] <= 0.02, (counts, err)


def test_an_image_of_something_else_is_not_detected():
    """Coloured shapes that are no sphere, or noise: no zeta."""
    rng = np.random.default_rng(5)
    square = np.zeros((CAMERA.height, CAMERA.width, 3))
    square[80:260, 150:330] = 1.0
    square[150:160, 220:230] = (1.0, 0.0, 0.0)
    square[160:166, 230:290] = (0.0, 0.0, 1.0)
    noise = np.zeros_like(square)
    noise[10:-10, 10:-10] = rng.uniform(0, 1, (CAMERA.height - 20, CAMERA.width - 20, 3))
    for image in (square, noise):
        assert si.detect(image, CAMERA) is None


def test_the_renderer_shows_nothing_behind_the_camera_and_refuses_a_camera_inside():
    H = _goal()
    H[:3, 3] = (0.0, 0.0, -1.0)
    assert si.render(CAMERA, TARGET, H).max() == 0.0
    H[:3, 3] = (0.0, 0.0, 0.05)
    with pytest.raises(nv.ParameterError, match="inside the sphere"):
        si.render(CAMERA, TARGET, H)


def test_the_renderer_draws_the_sphere_where_it_projects():
    """The rendered coverage's area is the outline ellipse's, and its spot sits at the marked point's image."""
    H = _goal()
    image = si.render(CAMERA, TARGET, H)
    zeta = nv.sense(CAMERA.model, TARGET, H)
    spot = np.clip(image[..., 0] - image[..., 1:].max(axis=2), 0, 1)
    vv, uu = np.mgrid[:CAMERA.height, :CAMERA.width]
    centroid = CAMERA.to_model(np.sum(spot * uu) / spot.sum(), np.sum(spot * vv) / spot.sum())
    assert np.linalg.norm(centroid - zeta[3:5]) < 1.0               # the spot's perspective bias is below a pixel
    from navservo.plots_se3 import outline

    ring = outline(CAMERA.model, TARGET, H)                         # model units: y scaled by fx / fy
    ring[:, 1] *= CAMERA.fy / CAMERA.fx
    area = 0.5 * abs(np.sum(ring[:-1, 0] * ring[1:, 1] - ring[1:, 0] * ring[:-1, 1]))
    assert image.max(axis=2).sum() == pytest.approx(area, rel=2e-3)


@pytest.mark.parametrize("call, parameter", [
    (lambda: si.detect(np.zeros((10, 10, 3)), CAMERA), "image"),
    (lambda: si.detect(np.full((CAMERA.height, CAMERA.width, 3), np.nan), CAMERA), "image"),
    (lambda: si.detect(np.full((CAMERA.height, CAMERA.width, 3), 2.0), CAMERA), "image"),
    (lambda: si.PixelCamera(0.0, 1.0, 1.0, 1.0, 64, 64), "fx"),
    (lambda: si.PixelCamera(1.0, 1.0, 1.0, 1.0, 4, 64), "width"),
    (lambda: si.SpherePaint(spot_radius=2.0), "spot_radius"),
    (lambda: si.PixelCamera(1.0, 1.0, float("nan"), 1.0, 64, 64), "cx"),
    (lambda: si.PixelCamera(1.0, 1.0, -5.0, 1.0, 64, 64), "cx"),
    (lambda: si.detect(np.zeros((CAMERA.height, CAMERA.width, 3), dtype=np.int8) - 1, CAMERA), "image"),
    (lambda: si.detect(np.zeros((CAMERA.height, CAMERA.width, 3), dtype=complex), CAMERA), "image"),
    (lambda: si.detect(np.zeros((CAMERA.height, CAMERA.width, 3)), CAMERA, least_pixels=0), "least_pixels"),
    (lambda: si.detect(np.zeros((CAMERA.height, CAMERA.width, 3)), "camera"), "camera"),
    (lambda: si.render(CAMERA, TARGET, np.eye(3)), "H"),
    (lambda: si.render(CAMERA, TARGET, _goal(), supersample=0), "supersample"),
])
def test_bad_images_cameras_and_paints_are_refused_naming_the_parameter(call, parameter):
    with pytest.raises(nv.ParameterError) as err:
        call()
    assert err.value.parameter == parameter
