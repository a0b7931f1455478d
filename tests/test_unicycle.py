"""The unicycle plant: its derived admissible field and held arc against hand computations and integration,
the no-slip constraint and phi along simulated runs, the projected gradient's stall set, and bad parameters."""

import numpy as np
import pytest

import navservo as nv
from navservo import unicycle
from navservo.simulate import random_starts


def test_the_field_at_the_default_mount_is_the_hand_computed_one():
    theta, x, y = 0.3, -0.4, 2.5
    # camera on the base at its axle, looking along the heading: the landmark moves by -xi (the notes' formula)
    assert np.allclose(unicycle.field((theta, x, y)), [[0, -1], [0, y], [-1, -x]], rtol=0, atol=1e-15)
    # fixed camera, the body is the base: it moves along its own +y, R(theta) (0, 1) = (-sin, cos)
    assert np.allclose(unicycle.field((theta, x, y), camera="fixed"),
                       [[0, 1], [-np.sin(theta), 0], [np.cos(theta), 0]], rtol=0, atol=1e-15)


def test_the_posture_is_the_base_s_offset_from_its_goal_pose():
    # onboard at the axle: a landmark at (x, y) ahead, unrotated, puts the camera at (-x, -y) in its frame;
    # the goal (0, 0, 3) at (0, -3): the base is -x across the goal's line and 3 - y ahead of the goal
    p, J = unicycle.posture((0.0, 0.2, 2.5), (0.0, 0.0, 3.0))
    assert np.allclose(p, [0.0, -0.2, 0.5], rtol=0, atol=1e-15)
    q, eps = np.array([0.3, -0.4, 2.5]), 1e-6
    plant = dict(camera="fixed", mount=(0.4, 0.05, -0.1), world_in_camera=(0.2, 0.1, -0.3))
    p, J = unicycle.posture(q, (0.1, 0.2, 3.0), **plant)
    numeric = np.column_stack([(unicycle.posture(q + eps * e, (0.1, 0.2, 3.0), **plant)[0]
                                - unicycle.posture(q - eps * e, (0.1, 0.2, 3.0), **plant)[0]) / (2 * eps)
                               for e in np.eye(3)])
    assert np.allclose(J, numeric, rtol=0, atol=1e-8)
    assert np.allclose(unicycle.posture((0.1, 0.2, 3.0), (0.1, 0.2, 3.0), **plant)[0], 0, atol=1e-15)


def _rk4(q, u, tau, n=2000, **plant):
    f = lambda q: unicycle.field(q, **plant) @ u  # noqa: E731
    h = tau / n
    for _ in range(n):
        k1 = f(q)
        k2 = f(q + h / 2 * k1)
        k3 = f(q + h / 2 * k2)
        k4 = f(q + h * k3)
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return q


@pytest.mark.parametrize("camera", ["onboard", "fixed"])
@pytest.mark.parametrize("omega", [0.0, 1e-9, -0.8, 2.5])
def test_the_held_arc_is_the_field_integrated(camera, omega):
    plant = dict(camera=camera, mount=(0.4, 0.05, -0.1), world_in_camera=(0.2, 0.1, -0.3))
    q, u, tau = np.array([0.3, -0.4, 2.5]), np.array([0.7, omega]), 0.9
    assert np.allclose(unicycle.hold(q, u, tau, **plant), _rk4(q, u, tau, **plant), rtol=0, atol=1e-12)


def rises(tr):
    """Where phi rose from one sample to the next, judged by phi where it is small and by 1 - phi near 1 (each
    accurate there)."""
    small = tr.phi[:-1] < 0.5
    return np.where(small, np.diff(tr.phi) > 0, np.diff(tr.one_minus_phi) < 0)


def _se2(t, x, y):
    return np.array([[np.cos(t), -np.sin(t), x], [np.sin(t), np.cos(t), y], [0, 0, 1]])


def _base_pose(q, camera, mount, world_in_camera):
    """The base's pose in the world (the body's frame, "onboard") or in the camera frame ("fixed"), by hand."""
    H = _se2(*world_in_camera) @ _se2(*q)                       # the body in the camera frame
    M = _se2(*mount)
    return np.linalg.inv(H) @ np.linalg.inv(M) if camera == "onboard" else H @ np.linalg.inv(M)


@pytest.mark.parametrize("camera,mount", [("onboard", (0, 0, 0)), ("onboard", (0.3, 0.1, -0.2)),
                                          ("fixed", (0, 0, 0)), ("fixed", (-0.5, 0.2, 0.1))])
def test_the_base_moves_along_its_heading_without_sliding_and_phi_never_rises(camera, mount):
    cam = nv.Camera(world_in_camera=(0.1, -0.05, 0.0))
    edge = nv.Edge()
    ctrl = nv.EdgeController(cam, edge, goal=(0.0, 0.0, 3.0))
    eps = 1e-6
    for q0 in random_starts(ctrl, 3, np.random.default_rng(7)):
        tr = nv.simulate(ctrl, q0, plant="unicycle", camera=camera, mount=mount, t_max=20)
        assert tr.u.shape == (len(tr.t), 2) and tr.reason != "left view"
        assert not np.any(rises(tr))
        assert not np.allclose(tr.q[-1], tr.q[0])
        for q, u in zip(tr.q[::10], tr.u[::10], strict=True):
            qdot = unicycle.field(q, camera=camera, mount=mount, world_in_camera=cam.world_in_camera) @ u
            T0, T1, T2 = (_base_pose(q + s * eps * qdot, camera, mount, cam.world_in_camera) for s in (-1, 0, 1))
            xi = np.linalg.inv(T1) @ (T2 - T0) / (2 * eps)             # the base's twist in its own frame
            scale = 1 + np.abs(u).max()
            assert abs(xi[0, 2]) <= 1e-7 * scale                        # no lateral velocity
            assert abs(xi[1, 2] - u[0]) <= 1e-7 * scale and abs(xi[1, 0] - u[1]) <= 1e-7 * scale


def test_held_commands_keep_the_base_in_view_and_phi_from_rising(ctrl_image):
    """Sampled at 30 Hz the law's command is held as the exact arc and checked at substeps (safe_hold)."""
    for q0 in random_starts(ctrl_image, 3, np.random.default_rng(2)):
        tr = nv.simulate(ctrl_image, q0, plant="unicycle", unicycle_law="down", rate=30, t_max=10)
        assert tr.reason == "stalled" and not np.any(rises(tr)) and np.all(np.diff(tr.t) <= 1 / 30 + 1e-12)
        assert np.linalg.norm(tr.q[-1] - q0) > 0.05


def test_the_projected_gradient_stops_where_grad_phi_is_normal_to_the_admissible_plane(ctrl_image):
    """Lopes & Koditschek (2003): the admissible part of the gradient vanishes away from the goal."""
    stopped = 0
    for q0 in random_starts(ctrl_image, 6, np.random.default_rng(3)):
        tr = nv.simulate(ctrl_image, q0, plant="unicycle", unicycle_law="down", t_max=200)
        q = tr.q[-1]
        if tr.reason == "stalled" and tr.final_error > 0.05:
            g = ctrl_image.grad(q)
            B = unicycle.field(q)
            assert np.linalg.norm(B.T @ g) <= 1e-6 * np.linalg.norm(g)
            stopped += 1
    assert stopped >= 4


@pytest.mark.parametrize("view,flow", [("onboard", "barrier"), ("fixed", "barrier"), ("onboard", "exact")])
def test_the_second_order_base_never_gains_energy_and_never_slides(ctrl_image, view, flow):
    """Unit mass, radius of gyration the body's scale L: E = gain U + (v^2 + L^2 omega^2) / 2, U = -log(1 - phi)
    (barrier) or phi (exact), never increases along a run (up to rounding), and its motion is the field's."""
    L = ctrl_image.scale
    for q0 in random_starts(ctrl_image, 3, np.random.default_rng(4)):
        tr = nv.simulate(ctrl_image, q0, plant="unicycle-second-order", camera=view, flow=flow, t_max=100)
        assert tr.reason != "left view" and tr.qdot.shape == (len(tr.t), 2) and tr.u.shape == (len(tr.t), 2)
        U = -np.log(tr.one_minus_phi) if flow == "barrier" else tr.phi
        E = ctrl_image.gain * U + 0.5 * (tr.qdot[:, 0] ** 2 + L**2 * tr.qdot[:, 1] ** 2)
        assert np.all(np.diff(E) <= 1e-12 * E[:-1]) and E[-1] < E[0]
        assert np.array_equal(tr.qdot[0], [0.0, 0.0])                 # it starts at rest
        # the law, by hand at a sample: (force, torque) = -gain U' B^T grad phi - K_d (v, L^2 omega)
        i = len(tr.t) // 3
        q, w = tr.q[i], tr.qdot[i]
        dU = ctrl_image.gain / (1 - ctrl_image.phi(q)) if flow == "barrier" else ctrl_image.gain
        g = unicycle.field(q, camera=view).T @ ctrl_image.grad(q)
        assert np.allclose(tr.u[i], -dU * g - np.array([w[0], L**2 * w[1]]), rtol=1e-9, atol=1e-12)


def test_the_second_order_base_is_refused_where_it_is_not_built(ctrl_image):
    with pytest.raises(ValueError, match="rate: sampled control of the second-order base is not built"):
        nv.simulate(ctrl_image, (0.1, 0.3, 4.0), plant="unicycle-second-order", rate=30)
    with pytest.raises(ValueError, match="^vmax: the second-order base's"):     # it was silently ignored
        nv.simulate(ctrl_image, (0.1, 0.3, 4.0), plant="unicycle-second-order", vmax=0.01)
    with pytest.raises(ValueError, match="qdot0: only a second-order plant"):
        nv.simulate(ctrl_image, (0.1, 0.3, 4.0), plant="unicycle-second-order", qdot0=(0.1, 0.0, 0.0))
    tri = nv.HybridController(nv.Camera(), nv.Polygon([(0, 0), (1, 0), (0.5, 0.8)]), goal=(0.0, -0.5, 4.0))
    with pytest.raises(ValueError, match="plant: the polygon's supervisor does not serve the second-order base"):
        nv.simulate(tri, (2.5, 1.0, 5.0), plant="unicycle-second-order")


def test_no_command_leaves_a_stall_point_without_raising_phi(ctrl_image):
    """Where the projected law stops, phi is a strict local minimum along every held command (the second-order
    form u^T (B^T H B) u + grad phi^T DB[B u] u is positive definite there): any command held a moment raises
    phi, so no sampled law that keeps phi from increasing can move the base off such a point."""
    rng = np.random.default_rng(11)
    angles = rng.uniform(0, 2 * np.pi, 32)
    for q0 in random_starts(ctrl_image, 4, np.random.default_rng(5)):
        tr = nv.simulate(ctrl_image, q0, plant="unicycle", unicycle_law="down", t_max=200)
        q = tr.q[-1]
        assert tr.reason == "stalled" and tr.final_error > 0.1
        phi0 = ctrl_image.phi(q)
        for a in angles:
            for tau in (1e-3, 1e-2):
                raised = ctrl_image.phi(unicycle.hold(q, (np.cos(a), np.sin(a)), tau)) - phi0
                assert raised > 0, (q, a, tau)


def test_bad_unicycle_parameters_are_refused_naming_them(ctrl_image):
    q0 = (0.1, 0.2, 3.5)
    with pytest.raises(ValueError, match="camera: must be one of onboard, fixed, got 'roof'"):
        nv.simulate(ctrl_image, q0, plant="unicycle", camera="roof")
    for bad in ((0, np.nan, 0), (0, 0), "up"):
        with pytest.raises(ValueError, match="mount"):
            nv.simulate(ctrl_image, q0, plant="unicycle", mount=bad)
    with pytest.raises(ValueError, match="plant: must be one of first-order, second-order, unicycle, got 'unicycle-"):
        nv.ImageServo(ctrl_image, 30.0, plant="unicycle-second-order")
    with pytest.raises(ValueError, match="camera: must be one of onboard, fixed"):
        unicycle.field(q0, camera="above")
    with pytest.raises(ValueError, match="u: expected shape"):
        unicycle.hold(q0, (1.0, 2.0, 3.0), 0.1)
    with pytest.raises(ValueError, match="tau: the time the command is held must be >= 0, got -0.1"):
        unicycle.hold(q0, (1.0, 2.0), -0.1)


def test_a_unicycle_trajectory_saves_and_loads_with_its_two_inputs(ctrl_image, tmp_path):
    tr = nv.simulate(ctrl_image, (0.1, 0.3, 4.0), plant="unicycle", camera="fixed", mount=(0.2, 0.1, -0.1), t_max=2)
    back = nv.Trajectory.load(tr.save(tmp_path / "u.npz"))
    assert back.plant == "unicycle" and back.u.shape == (len(tr.t), 2)
    assert np.array_equal(back.u, tr.u) and np.array_equal(back.q, tr.q)
    assert back.options["camera"] == "fixed" and back.options["mount"] == [0.2, 0.1, -0.1]


@pytest.mark.parametrize("view", ["onboard", "fixed"])
def test_a_sampled_run_that_the_safeguard_holds_still_ends_stalled(ctrl_image, view):
    """Was: every command shortened to nothing (each admissible motion raises phi there), the base stayed put
    while the run went on to the step limit (2e6 periods, minutes, with no t_max)."""
    held = dict(plant="unicycle", unicycle_law="down", camera=view, rate=30, max_steps=5000)
    tr = nv.simulate(ctrl_image, (0.1, 0.3, 4.0), **held)
    assert tr.reason == "stalled" and tr.steps < 1000 and tr.final_error > 0.1
    again = nv.simulate(ctrl_image, tr.q[-1], **held)
    assert again.reason == "stalled" and np.allclose(again.q[-1], tr.q[-1], rtol=0, atol=1e-12)


@pytest.mark.parametrize("rate", [None, 30])
def test_a_numerically_singular_projection_ends_the_run_singular(ctrl_image, rate):
    """Was: a camera mounted 1e9 to the side of the axle (B's columns parallel to 1e-18) made the 2x2 solve's
    determinant 0 or negative, and the run ended 'step limit' with NaN or reversed commands."""
    law = "down" if rate else "hybrid"
    tr = nv.simulate(ctrl_image, (0.1, 0.3, 4.0), plant="unicycle", unicycle_law=law, mount=(0.0, 1e9, 0.0),
                     rate=rate, t_max=1)
    assert tr.reason == "singular" and tr.steps == 0
    # the same distance along the heading leaves the columns orthogonal: the law runs
    tr = nv.simulate(ctrl_image, (0.1, 0.3, 4.0), plant="unicycle", unicycle_law=law, mount=(0.0, 0.0, 1e9),
                     rate=rate, t_max=1)
    assert tr.reason == "time limit" and np.all(np.isfinite(tr.u))


def test_a_camera_or_mount_given_to_a_fully_actuated_plant_is_refused(ctrl_image):
    """Was silently ignored (the run was the first-order one), where a configuration file names the key."""
    with pytest.raises(ValueError, match="mount: applies to the unicycle only"):
        nv.simulate(ctrl_image, (0.1, 0.3, 4.0), mount=(0.1, 0.0, 0.0))
    with pytest.raises(ValueError, match="camera: applies to the unicycle only .* plant='second-order'"):
        nv.simulate(ctrl_image, (0.1, 0.3, 4.0), plant="second-order", camera="fixed")
    with pytest.raises(ValueError, match="mount: applies to the unicycle only"):
        nv.monte_carlo(ctrl_image, 2, mount=(0.0, 0.0, -0.1))


def _expm(A, terms=40):
    out, term = np.eye(3), np.eye(3)
    for k in range(1, terms):
        term = term @ A / k
        out = out + term
    return out


def _pose(H):
    return np.array([np.arctan2(H[1, 0], H[0, 0]), H[0, 2], H[1, 2]])


def _world(camera, H0, Mt, P):
    """The base's pose at body pose q, and the body pose q of a base pose T, from the frames' definitions:
    the camera at T M in the world with the body fixed at P (onboard), or the body at T M in the camera
    frame (fixed)."""
    if camera == "onboard":
        return (lambda q: P @ np.linalg.inv(H0 @ _se2(*q)) @ np.linalg.inv(Mt),
                lambda T: _pose(np.linalg.inv(H0) @ np.linalg.inv(Mt) @ np.linalg.inv(T) @ P))
    return lambda q: H0 @ _se2(*q) @ np.linalg.inv(Mt), lambda T: _pose(np.linalg.inv(H0) @ T @ Mt)


@pytest.mark.parametrize("camera", ["onboard", "fixed"])
def test_field_arc_and_posture_agree_with_the_frames_composed_in_the_world(camera):
    """Independent of the derivation: the base moves as T exp(t xi), xi = (omega; 0, v) in its own frame."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        q, goal = rng.uniform([-1, -2, 1], [1, 2, 5]), rng.uniform([-1, -1, 2], [1, 1, 4])
        mount, h0, (v, w), tau = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3), rng.normal(size=2), 1.3
        base, pose = _world(camera, _se2(*h0), _se2(*mount), _se2(*rng.uniform(-3, 3, 3)))
        xi = np.array([[0, -w, 0], [w, 0, v], [0, 0, 0.0]])
        plant = dict(camera=camera, mount=mount, world_in_camera=h0)
        T, eps = base(q), 1e-6
        qdot = (pose(T @ _expm(eps * xi)) - pose(T @ _expm(-eps * xi))) / (2 * eps)
        assert np.allclose(unicycle.field(q, **plant) @ (v, w), qdot, rtol=0, atol=1e-7 * (1 + np.abs(qdot).max()))
        held, arc = unicycle.hold(q, (v, w), tau, **plant), pose(T @ _expm(tau * xi))
        assert abs(np.angle(np.exp(1j * (held[0] - arc[0])))) < 1e-12
        assert np.allclose(held[1:], arc[1:], rtol=0, atol=1e-11)
        p, _ = unicycle.posture(q, goal, **plant)
        assert np.allclose(p, _pose(np.linalg.inv(base(goal)) @ T), rtol=0, atol=1e-11)
        in_world = _pose(_world(camera, _se2(*h0), _se2(*mount), np.eye(3))[0](q))   # the body at the origin
        got = unicycle.base_pose(q, **plant)
        assert abs(np.angle(np.exp(1j * (got[0] - in_world[0])))) < 1e-12
        assert np.allclose(got[1:], in_world[1:], rtol=0, atol=1e-11)


def test_the_polygons_supervisor_can_switch_on_the_unicycle_and_then_stalls():
    """The page said the supervisor never switches on the unicycle; from this start (only edge 2 in view) the
    demo's triangle switches once, to the goal edge 0, and stalls short of the goal there (the image servo
    switches there too: test_image_servo.py)."""
    from navservo.demo import demo_problem

    hybrid, _ = demo_problem()
    q0 = np.array([2.0813, -1.9330, 4.1347])
    tr = nv.simulate(hybrid, q0, plant="unicycle", unicycle_law="down", t_max=60)
    assert [int(m) for m in (tr.mode[0], tr.mode[-1])] == [2, 0] and len(tr.switch_times) == 1
    assert tr.reason == "stalled" and tr.final_error > 0.1


#: Starts where the projected gradient stops short of the goal (test_the_projected_gradient_stops_...).
SHORT_STARTS = ((0.3, 0.5, 4.0), (-0.4, -0.6, 2.5), (0.1, 0.3, 4.0), (0.5, -0.5, 3.5))


@pytest.mark.parametrize("view", ["onboard", "fixed"])
def test_the_hybrid_reaches_the_goal_from_where_the_projected_gradient_stops(ctrl_image, view):
    """Down, across a level set of phi onto the goal's stable manifold, down to the goal: phi never rises."""
    for q0 in SHORT_STARTS:
        down = nv.simulate(ctrl_image, q0, plant="unicycle", camera=view, unicycle_law="down", t_max=200)
        tr = nv.simulate(ctrl_image, q0, plant="unicycle", camera=view, t_max=200)
        assert down.reason == "stalled" and down.final_error > 0.05
        assert tr.converged and tr.final_error <= 1e-6 and not np.any(rises(tr)), (q0, tr.reason)
        names = [nv.registry.UNICYCLE_MODES[m] for m in tr.law_mode]
        assert names[0] == "down" and names[-1] == "down" and "across" in names
        switched = np.flatnonzero(np.diff(tr.law_mode)) + 1
        assert np.array_equal(tr.law_switch_times, tr.t[switched]) and len(switched) >= 2


def test_the_hybrid_switches_by_its_documented_rule(ctrl_image):
    """Down until phi <= 0.7 (these starts are away from the stall set), across to where the down flow from the
    pose converges to the goal (the stable manifold), down from there; the pose just before that crossing rests
    elsewhere."""
    for q0 in SHORT_STARTS:
        tr = nv.simulate(ctrl_image, q0, plant="unicycle", t_max=200)
        first, crossing = np.flatnonzero(np.diff(tr.law_mode)) + 1
        assert tr.phi[first] <= 0.7 and (first == 1 or tr.phi[first - 1] > 0.7)
        assert tr.law_mode[first] == 1 and tr.law_mode[crossing] == 0 and np.all(tr.law_mode[crossing:] == 0)
        on = nv.simulate(ctrl_image, tr.q[crossing], plant="unicycle", unicycle_law="down", tol=1e-8)
        before = nv.simulate(ctrl_image, tr.q[crossing - 1], plant="unicycle", unicycle_law="down")
        assert on.converged and before.reason == "stalled" and before.final_error > 1e-6
        # across, phi falls only by the small share of the down direction it adds (it follows the level set)
        assert tr.phi[crossing] > 0.5 * tr.phi[first]


def test_a_hybrid_trajectory_saves_and_loads_its_modes(ctrl_image, tmp_path):
    tr = nv.simulate(ctrl_image, (0.3, 0.5, 4.0), plant="unicycle", t_max=200)
    back = nv.Trajectory.load(tr.save(tmp_path / "h.npz"))
    assert np.array_equal(back.law_mode, tr.law_mode) and np.array_equal(back.law_switch_times, tr.law_switch_times)
    assert back.options["unicycle_law"] == "hybrid"
    table = np.genfromtxt(tr.to_csv(tmp_path / "h.csv"), delimiter=",", names=True)
    assert table.dtype.names[-3:] == ("v", "omega", "law_mode") and np.array_equal(table["law_mode"], tr.law_mode)
    assert nv.simulate(ctrl_image, (0.3, 0.5, 4.0), t_max=1).law_mode is None      # the planar body has none


def test_where_the_hybrid_is_not_built_it_is_refused_naming_the_key(ctrl_image):
    with pytest.raises(ValueError, match="unicycle_law: must be one of hybrid, down, got 'sideways'"):
        nv.simulate(ctrl_image, (0.1, 0.3, 4.0), plant="unicycle", unicycle_law="sideways")
    for plant in ("first-order", "unicycle-second-order"):
        with pytest.raises(ValueError, match=f"unicycle_law: applies to the kinematic unicycle only .*'{plant}'"):
            nv.simulate(ctrl_image, (0.1, 0.3, 4.0), plant=plant, unicycle_law="down")
    with pytest.raises(ValueError, match="unicycle_law: the simulator's hybrid runs under continuous control"):
        nv.simulate(ctrl_image, (0.1, 0.3, 4.0), plant="unicycle", rate=30)
    from navservo.demo import demo_problem

    hybrid, _ = demo_problem()
    with pytest.raises(ValueError, match="unicycle_law: the polygon's supervisor runs the unicycle's projected"):
        nv.simulate(hybrid, (2.0813, -1.9330, 4.1347), plant="unicycle")


HELD_OUT = dict(camera=nv.Camera(1.7, 0.66), edge=nv.Edge((-0.35, 0.1, 0.55)), goal=(0.25, 0.3, 2.4), k=5.0)


@pytest.mark.parametrize("q0", [(0.9291323277383334, 0.48380761604948663, 2.342948654728123),
                                (1.1205678933621965, -0.22159730599990812, 7.305344372445041)])
def test_the_hybrid_tries_the_other_way_along_the_level_set_on_its_next_try(q0):
    """Was: each try went the way whose 0.5 s probe landed nearer the manifold, and from these starts of the
    held-out geometry (camera on the base) all four tries circled the same rest of the down flow, near
    (1.18, 0.18, 0.90), and stalled there."""
    ctrl = nv.EdgeController(**HELD_OUT)
    tr = nv.simulate(ctrl, q0, plant="unicycle", mount=(0.0, 0.0, -0.1), t_max=60.0, tol=1e-3)
    assert tr.converged and not np.any(rises(tr)) and len(tr.law_switch_times) > 2
    down = nv.simulate(ctrl, q0, plant="unicycle", mount=(0.0, 0.0, -0.1), t_max=60.0, unicycle_law="down")
    assert down.reason == "stalled" and down.final_error > 1


def test_the_hybrid_sets_out_again_where_the_flow_from_its_crossing_rests_short_of_the_goal(ctrl_image):
    """The bisection ends near the manifold, not on it: from this start (fixed camera) the crossing is near dV,
    and the down flow from it nears a rest short of the goal, where the hybrid goes across again."""
    q0 = (-1.4504170934144127, 2.5061619136021793, 7.306406839357888)
    tr = nv.simulate(ctrl_image, q0, plant="unicycle", camera="fixed", t_max=60.0, tol=1e-3)
    switched = np.flatnonzero(np.diff(tr.law_mode)) + 1
    assert tr.converged and not np.any(rises(tr)) and list(tr.law_mode[switched]) == [1, 0, 1, 0]
    again = nv.simulate(ctrl_image, tr.q[switched[2]], plant="unicycle", camera="fixed", unicycle_law="down",
                        t_max=60.0, tol=1e-3)
    assert not again.converged and again.final_error > 1e-2


def _held(ctrl, q0, law, rate=30.0, frames=900, camera="onboard", mount=(0.0, 0.0, 0.0), noise=0.0, delay=0,
          substeps=8, seed=0):
    """The image servo driving the base from q0 at rate (frames with noise, delay frames late), the base running
    the exact arc of each held command, checked in view at substeps points of each period: the poses at the frames
    (and after the last) and the mode each command was computed in."""
    servo = nv.ImageServo(ctrl, rate, plant="unicycle", law=law, camera=camera, mount=mount, noise=noise,
                          delay=delay)
    rng = np.random.default_rng(seed)
    q, T = np.array(q0, dtype=float), 1 / rate
    poses, modes, images = [q], [], []
    for k in range(frames):
        images.append(nv.sense(ctrl.camera, ctrl.edge, q) + noise * rng.standard_normal(3))
        modes.append(servo.law_mode)
        u = servo.step(images[k - delay] if k >= delay else None, k * T)
        for j in range(1, substeps + 1):
            assert ctrl.visible(unicycle.hold(q, u, T * j / substeps, camera=camera, mount=mount)), (q0, k, j)
        q = unicycle.hold(q, u, T, camera=camera, mount=mount)
        poses.append(q)
    return np.array(poses), modes


@pytest.mark.parametrize("view", ["onboard", "fixed"])
def test_the_image_servo_s_hybrid_reaches_the_goal_where_the_projected_gradient_stops(ctrl_image, view):
    """Held at 30 Hz, nf is the hybrid: it goes across and reaches the goal within 1e-3 where nf-down stops short.
    The edge is in view at every substep of every period; a command held down never raises phi, one held across
    never takes it above the level across set out from (at most 0.7)."""
    for q0 in SHORT_STARTS:
        down, down_modes = _held(ctrl_image, q0, "nf-down", camera=view)
        assert set(down_modes) == {"down"} and np.linalg.norm(down[-1] - ctrl_image.goal) > 0.05
        poses, modes = _held(ctrl_image, q0, "nf", camera=view, frames=600)
        assert np.linalg.norm(poses[-1] - ctrl_image.goal) <= 1e-3, q0
        assert modes[0] == "down" and "across" in modes and modes[-1] == "down"
        level = None
        for q, after, mode in zip(poses[:-1], poses[1:], modes, strict=True):
            assert ctrl_image.visible(after)
            phi = ctrl_image.phi(q)
            level = None if mode == "down" else min(phi, 0.7) if level is None else level
            assert ctrl_image.phi(after) <= (phi if level is None else max(phi, level)) + 1e-15, (q0, q)


def test_the_comparison_s_nf_is_the_hybrid_and_nf_down_the_projected_gradient(ctrl_image):
    """navservo compare --plant unicycle: nf (the hybrid, continuous and held at 30 Hz) reaches the goal from the
    starts where nf-down, the projected gradient alone with nf's metric, gain and inertia, stops short; neither
    leaves the view."""
    from navservo import compare

    nf, down = (compare.make_loop(ctrl_image, law, "unicycle", "30 Hz").servo for law in ("nf", "nf-down"))
    assert {k: v for k, v in nf.items() if k != "law"} == {k: v for k, v in down.items() if k != "law"}
    res = compare.compare(ctrl_image, 12, laws=["nf", "nf-down"], plants=["unicycle"],
                          perturbations=["none", "30 Hz"], progress=False)
    rows = {(r["controller"], r["perturbation"]): r for r in res.table()}
    for pert in ("none", "30 Hz"):
        assert rows["nf", pert]["success_rate"] >= 11 / 12 and rows["nf-down", pert]["success_rate"] == 0
        assert rows["nf", pert]["left_view_rate"] == rows["nf-down", pert]["left_view_rate"] == 0


def test_a_polygon_s_image_servo_runs_each_edge_s_projected_gradient_on_the_unicycle():
    """The hybrid's switching is one edge's: a polygon's edges run nf-down for nf (its law_mode stays down)."""
    from navservo.demo import demo_problem

    hybrid, _ = demo_problem()
    servo = nv.ImageServo(hybrid, 30.0, plant="unicycle")
    assert servo.options["law"] == "nf-down" and servo.law_mode == "down"
    single = nv.ImageServo(hybrid.palette[0], 30.0, plant="unicycle")
    assert single.options["law"] == "nf"


@pytest.mark.parametrize("noise, delay", [(0.003, 0), (0.0, 2)])
def test_the_image_servo_s_hybrid_keeps_the_view_under_noise_and_delay(ctrl_image, noise, delay):
    """With noise (its filter; across then certified not to raise phi) or frames two periods late (brought to the
    present along the held arcs), the hybrid keeps the edge in view at every substep, and with delay reaches the
    goal where the projected gradient stops short."""
    for q0 in SHORT_STARTS:
        poses, modes = _held(ctrl_image, q0, "nf", noise=noise, delay=delay, frames=600)
        if delay:
            assert np.linalg.norm(poses[-1] - ctrl_image.goal) <= 1e-3 and "across" in modes, q0
