"""navservo.se3: the pinhole camera, the sphere target, what the camera shows and the change of coordinates,
checked against projections and derivatives computed here by hand (numpy), not by the derivation."""

import numpy as np
import pytest

import navservo as nv
from navservo import se3
from navservo._compiled import Compiled

CAMERA = nv.PinholeCamera(focal_length=600.0, half_angle=0.5)
TARGET = nv.SphereTarget(radius=0.1, point=(0.0, 0.6, -0.8), tangent=(1.0, 0.0, 0.0))


def rotation(axis, angle) -> np.ndarray:
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def pose(R, p) -> np.ndarray:
    H = np.eye(4)
    H[:3, :3], H[:3, 3] = R, p
    return H


def visible_poses(n: int, seed: int = 0) -> np.ndarray:
    """Poses in V drawn by rejection: the centre in front, turned at random."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        R = rotation(rng.normal(size=3), rng.uniform(0, np.pi))
        H = pose(R, [*rng.uniform(-0.4, 0.4, 2), rng.uniform(0.3, 2)])
        if se3.visible(CAMERA, TARGET, H):
            out.append(H)
    return np.array(out)


def by_hand(H) -> np.ndarray:
    """zeta by projecting: the centre's direction, asin(rho / |p|), the marked point, the tangent's image."""
    R, p = H[:3, :3], H[:3, 3]
    f, rho = CAMERA.focal_length, TARGET.radius
    P = p + rho * R @ TARGET.point
    t = R @ TARGET.tangent
    eps = 1e-7
    ahead = P + eps * t
    direction = f * ahead[:2] / ahead[2] - f * P[:2] / P[2]
    return np.r_[f * p[:2] / p[2], np.arcsin(rho / np.linalg.norm(p)), f * P[:2] / P[2],
                 direction / np.linalg.norm(direction)]


def test_what_the_camera_shows_is_the_projection_of_the_sphere_its_point_and_tangent():
    H = visible_poses(50)
    zeta = nv.sense(CAMERA, TARGET, H)
    for Hi, z in zip(H, zeta, strict=True):
        np.testing.assert_allclose(z, by_hand(Hi), rtol=0, atol=1e-6)


def test_the_angular_radius_is_that_of_the_sphere_s_outline():
    """Points of the outline (where the line of sight grazes the sphere) lie beta from the centre's direction."""
    H = visible_poses(1, seed=3)[0]
    p, rho = H[:3, 3], TARGET.radius
    beta = nv.sense(CAMERA, TARGET, H)[2]
    d = p / np.linalg.norm(p)
    e = np.cross(d, [1.0, 0, 0])
    e /= np.linalg.norm(e)
    for angle in np.linspace(0, 2 * np.pi, 7):
        side = np.cos(angle) * e + np.sin(angle) * np.cross(d, e)
        # the grazing point X = p + rho n with n . X = 0: n = -sin(beta') d + cos(beta') side
        dist = np.linalg.norm(p)
        n = -(rho / dist) * d + np.sqrt(1 - (rho / dist) ** 2) * side
        X = p + rho * n
        assert abs(n @ X) < 1e-12
        assert np.arccos(X @ d / np.linalg.norm(X)) == pytest.approx(beta, abs=1e-9)


@pytest.mark.parametrize("where, p, R", [
    ("behind the camera", (0.0, 0.0, -1.0), np.eye(3)),
    ("partly out of view", (0.55, 0.0, 1.0), np.eye(3)),
    ("the camera inside the sphere", (0.0, 0.0, 0.05), np.eye(3)),
    ("the marked point on the far side", (0.0, 0.0, 1.0), rotation((1, 0, 0), np.pi)),
    ("the marked point on the outline", (0.0, 0.0, 1.0), None),
])
def test_poses_outside_v_are_refused(where, p, R):
    if R is None:      # turn the marked point's normal to be orthogonal to the line of sight
        n = np.array(TARGET.point)
        R = rotation(np.cross(n, [1.0, 0, 0]), np.arccos(n @ [1.0, 0, 0]))
        assert abs((R @ n)[2]) < 1e-12
    H = pose(R, p)
    assert not se3.visible(CAMERA, TARGET, H), where
    with pytest.raises(nv.ParameterError, match="outside the visible set V") as err:
        nv.sense(CAMERA, TARGET, H)
    assert err.value.parameter == "H"
    assert np.isnan(nv.sense(CAMERA, TARGET, np.stack([H, visible_poses(1)[0]]))[0]).all()


def test_the_model_coordinates_invert_from_the_pose_and_from_the_image():
    H = visible_poses(100, seed=1)
    mu, _ = se3.model(CAMERA, TARGET, H)
    a, h, b, c = mu[:, :2], mu[:, 2], mu[:, 3:5], mu[:, 5:]
    assert (np.hypot(*a.T) < 1).all() and ((0 < h) & (h < 1)).all() and (np.hypot(*b.T) < 1).all()
    np.testing.assert_allclose(np.hypot(*c.T), 1, atol=1e-14)
    np.testing.assert_allclose(se3.pose_from_model(CAMERA, TARGET, mu), H, atol=1e-13)
    zeta = nv.sense(CAMERA, TARGET, H)
    np.testing.assert_allclose(se3.model_from_image(CAMERA, TARGET, zeta), mu, atol=1e-10)
    np.testing.assert_allclose(se3.pose_from_image(CAMERA, TARGET, zeta), H, atol=1e-9)


def test_every_model_point_is_the_image_of_a_visible_pose():
    rng = np.random.default_rng(2)
    n = 200
    r, ang = np.sqrt(rng.uniform(0, 1, (n, 2))), rng.uniform(0, 2 * np.pi, (n, 3))
    a = r[:, :1] * np.c_[np.cos(ang[:, 0]), np.sin(ang[:, 0])]
    b = r[:, 1:] * np.c_[np.cos(ang[:, 1]), np.sin(ang[:, 1])]
    mu = np.column_stack([a, rng.uniform(0, 1, n), b, np.cos(ang[:, 2]), np.sin(ang[:, 2])])
    H = se3.pose_from_model(CAMERA, TARGET, mu)
    assert se3.visible(CAMERA, TARGET, H).all()
    R = H[:, :3, :3]
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-14)
    np.testing.assert_allclose(se3.model(CAMERA, TARGET, H)[0], mu, atol=1e-12)


def test_the_jacobian_is_the_model_s_rate_under_a_twist():
    """J (v, w) against central differences of mu along p' = v, R' = [w]x R."""
    rng = np.random.default_rng(4)
    for H in visible_poses(10, seed=4):
        _, J = se3.model(CAMERA, TARGET, H)
        twist = rng.normal(size=6)
        step = 1e-6

        def moved(s, H=H, twist=twist):
            w = s * twist[3:]
            return pose(rotation(w, np.linalg.norm(w)) @ H[:3, :3], H[:3, 3] + s * twist[:3])

        rate = (se3.model(CAMERA, TARGET, moved(step))[0] - se3.model(CAMERA, TARGET, moved(-step))[0]) / (2 * step)
        np.testing.assert_allclose(J @ twist, rate, atol=1e-6 * (1 + np.abs(rate).max()))
        assert np.linalg.matrix_rank(J) == 6


def test_the_model_space_is_refused_outside():
    inside = np.array([0.1, 0.2, 0.5, -0.3, 0.1, 1.0, 0.0])
    for i, value in ((0, 1.0), (2, 0.0), (2, 1.0), (3, 1.0)):
        mu = inside.copy()
        mu[i] = value
        with pytest.raises(nv.ParameterError, match="outside the model space") as err:
            se3.pose_from_model(CAMERA, TARGET, mu)
        assert err.value.parameter == "mu"
    with pytest.raises(nv.ParameterError, match="outside the model space"):
        se3.pose_from_model(CAMERA, TARGET, np.r_[inside[:5], 0.0, 0.0])
    with pytest.raises(nv.ParameterError, match="not the image of a pose in V") as err:
        se3.model_from_image(CAMERA, TARGET, [0.0, 0.0, 0.1, 200.0, 0.0, 1.0, 0.0])   # m outside the disc
    assert err.value.parameter == "zeta"


@pytest.mark.parametrize("H, message", [
    (np.diag([1.0, 1.0, 2.0, 1.0]), "not orthonormal"),
    (np.diag([1.0, 1.0, -1.0, 1.0]), "determinant 1"),
    (np.r_[np.eye(4)[:3], [[0.0, 0.0, 1.0, 1.0]]], "last row"),
    (np.eye(3), "shape"),
    (np.full((4, 4), np.nan), "finite"),
    ([[True] * 4] * 4, "booleans"),
])
def test_bad_poses_are_refused_naming_h(H, message):
    with pytest.raises(nv.ParameterError, match=message) as err:
        nv.sense(CAMERA, TARGET, H)
    assert err.value.parameter == "H"


@pytest.mark.parametrize("make, parameter", [
    (lambda: nv.PinholeCamera(focal_length=0.0), "focal_length"),
    (lambda: nv.PinholeCamera(half_angle=np.pi / 2), "half_angle"),
    (lambda: nv.PinholeCamera(half_angle=np.nan), "half_angle"),
    (lambda: nv.PinholeCamera.from_pixels(600, 600, 700, 240, 640, 480), "cx"),
    (lambda: nv.PinholeCamera.from_pixels(600, -1, 320, 240, 640, 480), "fy"),
    (lambda: nv.SphereTarget(radius=-1.0), "radius"),
    (lambda: nv.SphereTarget(point=(0.0, 0.0, 2.0)), "point"),
    (lambda: nv.SphereTarget(point=(0.0, 0.0, -1.0), tangent=(0.0, 0.6, -0.8)), "tangent"),
    (lambda: nv.SphereTarget(tangent=(1.0, 0.0)), "tangent"),
    (lambda: se3.model(nv.Camera(), TARGET, np.eye(4)), "camera"),
    (lambda: se3.model(CAMERA, nv.Edge(), np.eye(4)), "target"),
])
def test_bad_cameras_and_targets_are_refused_naming_the_parameter(make, parameter):
    with pytest.raises(nv.ParameterError) as err:
        make()
    assert err.value.parameter == parameter


def test_a_real_sensor_s_view_is_the_widest_circle_inside_its_image():
    cam = nv.PinholeCamera.from_pixels(fx=600, fy=500, cx=300, cy=200, width=640, height=480)
    assert cam.focal_length == 600
    assert np.tan(cam.half_angle) == pytest.approx(min(300 / 600, 340 / 600, 200 / 500, 280 / 500))


GOAL = pose(rotation((0.0, 1.0, 0.0), 0.2), (0.05, 0.02, 1.0))


def test_the_controller_s_phi_is_zero_at_the_goal_and_one_at_the_boundary():
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL)
    assert ctrl.phi(GOAL) < 1e-15 and np.abs(ctrl.u(GOAL)).max() < 1e-12
    # toward the rim of the view, phi rises to 1 (and 1 - phi falls to 0, without rounding to it)
    lo, hi = 0.0, 1.0                           # the rim of the view along x at depth 1, by bisection
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if se3.visible(CAMERA, TARGET, pose(np.eye(3), (mid, 0.0, 1.0))) else (lo, mid)
    edge = [pose(np.eye(3), (lo * (1 - eps), 0.0, 1.0)) for eps in (1e-2, 1e-5, 1e-8)]
    omp = ctrl.one_minus_phi(np.array(edge))
    assert (np.diff(omp) < 0).all() and 0 < omp[-1] < 1e-6
    behind = pose(np.eye(3), (0.0, 0.0, -1.0))
    with pytest.raises(nv.ParameterError, match="outside the visible set V"):
        ctrl.phi(behind)
    assert np.isnan(ctrl.phi(np.stack([GOAL, behind]))[1])


def test_phi_never_rises_and_the_runs_converge_from_random_starts():
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL)
    mc = se3.monte_carlo(ctrl, 60, seed=5)
    assert (mc.reason == "converged").all() and not mc.phi_rose.any()
    assert (mc.error <= 1e-3).all()
    assert se3.visible(CAMERA, TARGET, mc.starts).all()
    run = nv.simulate(ctrl, mc.starts[0])
    assert se3.visible(CAMERA, TARGET, run.H).all() and (np.diff(run.phi) <= 0).all()
    np.testing.assert_allclose(run.H[-1], GOAL, atol=2e-3)


def test_the_law_descends_phi_at_the_rate_the_claim_states():
    """phi' = grad . u = -gain |P grad_mu phi|^2 / (1 - phi) < 0 away from the goal, with grad the twist gradient:
    checked against phi's change along a short step of the twist (central differences here)."""
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL, gain=0.8)
    for H in visible_poses(8, seed=6):
        u, grad = ctrl.u(H), ctrl.grad(H)
        step = 1e-6 / np.abs(u).max()

        def moved(s, H=H, u=u):
            w = s * u[3:]
            return pose(rotation(w, np.linalg.norm(w)) @ H[:3, :3], H[:3, 3] + s * u[:3])

        rate = (ctrl.phi(moved(step)) - ctrl.phi(moved(-step))) / (2 * step)
        assert grad @ u < 0
        assert rate == pytest.approx(grad @ u, rel=1e-5, abs=1e-12)


def test_a_start_on_the_saddle_s_stable_set_stays_on_it():
    """The circle forces a second critical point: with the tangent turned exactly (c = -c*), the flow keeps c
    and stalls at the saddle (a, h, b at the goal's), in view; a start turned a little off it converges."""
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL)
    mu = np.r_[0.3, -0.2, 0.6, 0.1, 0.2, -ctrl.goal_model[5:]]
    run = nv.simulate(ctrl, se3.pose_from_model(CAMERA, TARGET, mu), t_max=80.0)
    assert run.reason == "time limit"
    end = se3.model(CAMERA, TARGET, run.H[-1])[0]     # near the saddle (V = 4 there: the barrier flow is 5x slower)
    np.testing.assert_allclose(end[:5], ctrl.goal_model[:5], atol=1e-3)
    assert end[5:] @ -ctrl.goal_model[5:] > np.cos(0.05)       # rounding tips c off it, slowly
    assert run.phi[-1] == pytest.approx(0.8, abs=1e-3) and (np.diff(run.phi) <= 0).all()   # V = 4 at the saddle
    c = -ctrl.goal_model[5:]
    turned = np.r_[mu[:5], np.cos(0.05) * c[0] - np.sin(0.05) * c[1], np.sin(0.05) * c[0] + np.cos(0.05) * c[1]]
    assert nv.simulate(ctrl, se3.pose_from_model(CAMERA, TARGET, turned)).converged


def log_barrier_by_hand(mu, goal) -> float:
    """log(1 + V): V's terms written out here from the documented formula (docs/se3.md)."""
    def disc(x, xs):
        return (1 - xs @ xs) * ((x - xs) @ (x - xs)) / (1 - x @ x)
    V = (disc(mu[:2], goal[:2]) + goal[2] * (1 - goal[2]) * (mu[2] - goal[2]) ** 2 / (mu[2] * (1 - mu[2]))
         + disc(mu[3:5], goal[3:5]) + 2 * (1 - mu[5:] @ goal[5:]))
    return float(np.log1p(V))


def test_the_second_order_command_moves_the_model_as_the_law_states():
    """Under (v, w)' = tau the model coordinates accelerate at mu'' = P (-gain grad log(1 + V) - damping mu'):
    mu'' measured by central second differences of mu along the plant's motion, grad by differences of V."""
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL, gain=0.7)
    rng = np.random.default_rng(8)
    for H in visible_poses(6, seed=9):
        xi = rng.normal(size=6) * np.r_[0.05, 0.05, 0.05, 0.3, 0.3, 0.3]
        tau = ctrl.tau(H, xi, damping=1.3)

        def moved(s, H=H, xi=xi, tau=tau):          # p and R to second order in s (the rotation's too)
            w = s * xi[3:] + s * s / 2 * tau[3:]
            return pose(rotation(w, np.linalg.norm(w)) @ H[:3, :3], H[:3, 3] + s * xi[:3] + s * s / 2 * tau[:3])

        s = 1e-4
        mu, J = se3.model(CAMERA, TARGET, H)
        accel = (se3.model(CAMERA, TARGET, moved(s))[0] - 2 * mu + se3.model(CAMERA, TARGET, moved(-s))[0]) / s**2
        grad = np.array([(log_barrier_by_hand(mu + e, ctrl.goal_model) - log_barrier_by_hand(mu - e, ctrl.goal_model))
                         / 2e-7 for e in 1e-7 * np.eye(7)])
        want = -0.7 * grad - 1.3 * (J @ xi)
        along = np.array([-mu[6], mu[5]])                # the circle's tangent at c: its radial part is the circle's
        want[5:], accel[5:] = along * (along @ want[5:]), along * (along @ accel[5:])
        np.testing.assert_allclose(accel, want, rtol=0, atol=2e-5 * np.abs(want).max())
        assert ctrl.energy(H, xi) == pytest.approx((J @ xi) @ (J @ xi) / 2 + 0.7 * log_barrier_by_hand(
            mu, ctrl.goal_model), rel=1e-12)


def test_the_second_order_energy_never_rises_and_the_runs_converge():
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL)
    mc = nv.monte_carlo(ctrl, 30, seed=4, plant="second-order", progress=False)
    assert mc.plant == "second-order" and (mc.reason == "converged").all() and not mc.phi_rose.any()
    assert np.abs(mc.qdot0).max() > 0
    run = nv.simulate(ctrl, mc.starts[0], qdot0=mc.qdot0[0])
    assert run.plant == "second-order" and se3.visible(CAMERA, TARGET, run.H).all()
    assert (np.diff(run.energy) <= 0).all() and np.abs(run.qdot[-1, 3:]).max() <= 1e-3
    np.testing.assert_allclose(run.H[-1], GOAL, atol=2e-3)


def test_a_fast_start_toward_the_rim_keeps_the_view_within_its_energy_bound():
    """Thrown sideways toward the rim of the view: the barrier turns it back, phi <= 1 - exp(-E(0) / gain)."""
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL)
    H0, xi = pose(GOAL[:3, :3], (0.3, 0.0, 1.0)), np.r_[2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    bound = 1 - np.exp(-ctrl.energy(H0, xi) / ctrl.gain)
    run = nv.simulate(ctrl, H0, qdot0=xi)
    assert run.converged and se3.visible(CAMERA, TARGET, run.H).all()
    assert 1 - run.phi.max() > 0 and run.phi.max() <= bound and run.phi.max() > 1 - 1e-5


@pytest.mark.parametrize("call, parameter", [
    (lambda: nv.SE3Controller(CAMERA, TARGET, pose(np.eye(3), (0.0, 0.0, -1.0))), "goal"),
    (lambda: nv.SE3Controller(CAMERA, TARGET, GOAL, gain=0.0), "gain"),
    (lambda: nv.simulate(nv.SE3Controller(CAMERA, TARGET, GOAL), pose(np.eye(3), (0.0, 0.0, -1.0))), "H0"),
    (lambda: nv.simulate(nv.SE3Controller(CAMERA, TARGET, GOAL), GOAL, qdot0=np.zeros(3)), "qdot0"),
    (lambda: nv.simulate(nv.SE3Controller(CAMERA, TARGET, GOAL), GOAL, qdot0=np.zeros(6), plant="first-order"),
     "qdot0"),
    (lambda: nv.simulate(nv.SE3Controller(CAMERA, TARGET, GOAL), GOAL, plant="unicycle"), "plant"),
    (lambda: nv.simulate(nv.SE3Controller(CAMERA, TARGET, GOAL), GOAL, damping=0.0), "damping"),
    (lambda: nv.SE3Controller(CAMERA, TARGET, GOAL).tau(GOAL, np.full(6, np.inf)), "qdot"),
    (lambda: nv.SE3Controller(CAMERA, TARGET, GOAL).energy(GOAL, [1, 2, 3, 4, 5, "x"]), "qdot"),
    (lambda: nv.monte_carlo(nv.SE3Controller(CAMERA, TARGET, GOAL), 2, damping=1.0), "damping"),
    (lambda: nv.monte_carlo(nv.SE3Controller(CAMERA, TARGET, GOAL), 2, scheduler="processes"), "scheduler"),
    (lambda: nv.monte_carlo(nv.SE3Controller(CAMERA, TARGET, GOAL), 2, qdot0=np.zeros(6)), "qdot0"),
    (lambda: nv.SE3Controller(CAMERA, TARGET, GOAL).tau(GOAL, [True] + [False] * 5), "qdot"),
    (lambda: se3.PoseFilter(CAMERA, TARGET, 0.001).predict([1e200, 0, 0, 0, 0, 0], 1.0), "u"),
    (lambda: se3.PoseFilter(CAMERA, TARGET, 0.001).predict(np.zeros(6), -5.0), "dt"),
    (lambda: se3.PoseFilter(CAMERA, TARGET, 0.001).update(["a"] * 7), "zeta"),
    (lambda: se3.random_twists(nv.SE3Controller(CAMERA, TARGET, GOAL), GOAL, 3), "rng"),
    (lambda: se3.random_twists(nv.SE3Controller(CAMERA, TARGET, GOAL), pose(np.eye(3), (0, 0, -1.0)),
                               np.random.default_rng(0)), "H"),
    (lambda: nv.simulate(nv.SE3Controller(CAMERA, TARGET, GOAL), GOAL, tol=-1.0), "tol"),
    (lambda: se3.simulate(object(), GOAL), "controller"),
])
def test_bad_controller_and_run_arguments_are_refused(call, parameter):
    with pytest.raises(nv.ParameterError) as err:
        call()
    assert err.value.parameter == parameter


def test_the_rotation_vector_inverts_the_rotation_near_zero_and_half_a_turn():
    """Accurate where arccos of the trace is not (near pi), and refusing what is no rotation."""
    rng = np.random.default_rng(30)
    for angle in (0.0, 1e-9, 1e-4, 0.7, 2.9, np.pi - 1e-3, np.pi - 2e-6, np.pi - 1e-9):
        for _ in range(20):
            w = angle * rotation(rng.normal(size=3), 1.0)[:, 0]
            np.testing.assert_allclose(se3.rotation_vector(se3.rotation(w)), w, rtol=0, atol=1e-12)
    for R in (np.zeros((3, 3)), np.diag([1.0, 1.0, -1.0]), np.eye(4), "R"):
        with pytest.raises(nv.ParameterError) as err:
            se3.rotation_vector(R)
        assert err.value.parameter == "R"
    with pytest.raises(nv.ParameterError, match="too large"):
        se3.rotation([1e200, 1e200, 1e200])


def _noisy(zeta: np.ndarray, sigma: float, rng) -> np.ndarray:
    """zeta with image noise sigma (normalized units): f sigma on s and m, sigma on beta and the tangent's angle."""
    out = zeta.copy()
    out[[0, 1, 3, 4]] += CAMERA.focal_length * sigma * rng.normal(size=4)
    out[2] += sigma * rng.normal()
    angle = np.arctan2(out[6], out[5]) + sigma * rng.normal()
    out[5:] = np.cos(angle), np.sin(angle)
    return out


def _pose_error(H, G) -> float:
    return max(np.linalg.norm(se3.rotation_vector(H[:3, :3] @ G[:3, :3].T)),
               np.linalg.norm(H[:3, 3] - G[:3, 3]) / TARGET.radius)


def test_the_read_s_sensitivity_is_the_derivative_of_the_pose_the_image_shows():
    """D (navservo_se3_pose_from_image) against central differences of the generated read, in the twist."""
    from navservo._compiled import Compiled

    read, target = Compiled("navservo_se3_pose_from_image"), se3.target_vector(CAMERA, TARGET)
    for H in visible_poses(6, seed=12):
        zeta = nv.sense(CAMERA, TARGET, H)
        pose, D = read(zeta[None], target)
        np.testing.assert_allclose(pose[0], np.r_[H[:3, :3].ravel(), H[:3, 3]], atol=1e-9)
        fd = np.empty((6, 7))
        for j in range(7):
            e = np.zeros(7)
            e[j] = 1e-7 * max(1.0, abs(zeta[j]))
            up, _ = read((zeta + e)[None], target)
            down, _ = read((zeta - e)[None], target)
            W = (up[0, :9] - down[0, :9]).reshape(3, 3) / (2 * e[j]) @ H[:3, :3].T
            fd[:, j] = np.r_[(up[0, 9:] - down[0, 9:]) / (2 * e[j]), W[2, 1], W[0, 2], W[1, 0]]
        np.testing.assert_allclose(D.reshape(6, 7), fd, rtol=0, atol=1e-4 * np.abs(fd).max())


def test_the_pose_filter_averages_noisy_frames_and_tracks_a_known_motion():
    """At rest and moving under a known twist, three seconds of 30 Hz frames at noise 0.003: the filter's median
    pose error is under half a single frame's (near the sphere's limb single reads are far worse still)."""
    rng = np.random.default_rng(21)
    sigma, dt = 0.003, 1 / 30
    for u in (np.zeros(6), np.r_[0.02, -0.01, 0.03, 0.1, -0.05, 0.2]):
        single, filtered = [], []
        for H in visible_poses(12, seed=13):
            filt, truth = se3.PoseFilter(CAMERA, TARGET, sigma), H.copy()
            for _ in range(90):
                filt.update(_noisy(nv.sense(CAMERA, TARGET, truth), sigma, rng))
                filt.predict(u, dt)
                truth = pose(se3.rotation(dt * u[3:]) @ truth[:3, :3], truth[:3, 3] + dt * u[:3])
                if not se3.visible(CAMERA, TARGET, truth):
                    break
            if not se3.visible(CAMERA, TARGET, truth):
                continue
            try:
                read = se3.pose_from_image(CAMERA, TARGET, _noisy(nv.sense(CAMERA, TARGET, truth), sigma, rng))
            except nv.ParameterError:                     # a frame the model cannot read: no single-frame pose
                continue
            est = filt.update(_noisy(nv.sense(CAMERA, TARGET, truth), sigma, rng))
            single.append(_pose_error(read, truth))
            filtered.append(_pose_error(est, truth))
            assert np.allclose(filt.P, filt.P.T) and np.linalg.eigvalsh(filt.P).min() > 0
        assert len(single) >= 6
        assert np.median(filtered) < 0.5 * np.median(single)


def test_the_compiled_pose_filter_is_the_extended_kalman_filter_written_out():
    """One predict and one update of the compiled filter against the filter's equations in numpy: the frame's
    covariance D Sigma D^T, the prediction's F P F^T (1 + 1 / memory) + Q, the gain P (P + R)^-1 on the error
    (dp, theta u of R_m R^T) and Joseph's form."""
    rng = np.random.default_rng(22)
    sigma, dt, u = 0.002, 1 / 30, np.r_[0.02, -0.01, 0.03, 0.1, -0.05, 0.2]
    H = visible_poses(1, seed=15)[0]
    z0, z1 = (_noisy(nv.sense(CAMERA, TARGET, H), sigma, rng) for _ in range(2))
    filt = se3.PoseFilter(CAMERA, TARGET, sigma)
    filt.update(z0)
    filt.predict(u, dt)
    filt.update(z1)
    pose_from_image = Compiled("navservo_se3_pose_from_image")

    def read(zeta):
        P, D = pose_from_image(zeta[None], se3.target_vector(CAMERA, TARGET))
        D = D.reshape(6, 7)
        across = np.array([-zeta[6], zeta[5]])
        S = np.zeros((7, 7))
        S[[0, 1, 3, 4], [0, 1, 3, 4]] = (CAMERA.focal_length * sigma) ** 2
        S[2, 2] = sigma ** 2
        S[5:, 5:] = sigma ** 2 * np.outer(across, across)
        return se3.homogeneous(P)[0], D @ S @ D.T

    Hx, P = read(z0)
    turn = se3.rotation(dt * u[3:])
    Hx = pose(turn @ Hx[:3, :3], Hx[:3, 3] + dt * u[:3])
    F = np.eye(6)
    F[3:, 3:] = turn
    q = (se3.MOTION_ERROR * dt) ** 2 * np.r_[[u[:3] @ u[:3]] * 3, [u[3:] @ u[3:]] * 3]
    P = (1 + 1 / se3.MEMORY) * F @ P @ F.T + np.diag(q)
    Hm, Rm = read(z1)
    y = np.r_[Hm[:3, 3] - Hx[:3, 3], se3.rotation_vector(Hm[:3, :3] @ Hx[:3, :3].T)]
    K = P @ np.linalg.inv(P + Rm)
    d = K @ y
    Hx = pose(se3.rotation(d[3:]) @ Hx[:3, :3], Hx[:3, 3] + d[:3])
    A = np.eye(6) - K
    P = A @ P @ A.T + K @ Rm @ K.T
    np.testing.assert_allclose(filt.H, Hx, rtol=0, atol=1e-12)
    np.testing.assert_allclose(filt.P, P, rtol=1e-9, atol=1e-9 * np.abs(P).max())


def test_the_pose_filter_skips_frames_it_cannot_read_and_refuses_bad_input():
    filt = se3.PoseFilter(CAMERA, TARGET, 0.001)
    assert filt.update(np.full(7, np.nan)) is None and filt.update(None) is None      # nothing read yet
    H = visible_poses(1, seed=14)[0]
    est = filt.update(nv.sense(CAMERA, TARGET, H)).copy()
    filt.predict(np.r_[0.01, 0, 0, 0, 0, 0], 0.1)
    moved = filt.H.copy()
    np.testing.assert_allclose(moved[:3, 3], est[:3, 3] + [0.001, 0, 0])
    np.testing.assert_allclose(filt.update(np.full(7, np.nan)), moved)   # an unreadable frame: as predicted
    for call, parameter in ((lambda: se3.PoseFilter(CAMERA, TARGET, 0.0), "noise"),
                            (lambda: se3.PoseFilter(CAMERA, TARGET, 0.001, memory=-1), "memory"),
                            (lambda: filt.update(np.zeros(5)), "zeta"),
                            (lambda: filt.predict(np.zeros(6), 0.0), "dt"),
                            (lambda: filt.predict(np.zeros(2), 0.1), "u")):
        with pytest.raises(nv.ParameterError) as err:
            call()
        assert err.value.parameter == parameter
