"""navservo.compare_se3: the compiled loop's laws against hand computations, its runs against an independent
loop, a small comparison, the configuration."""

import math

import numpy as np
import pytest

import navservo as nv
from navservo import compare, compare_se3, se3
from navservo._compiled import Compiled
from navservo.config import ConfigError

CAMERA, TARGET, GOAL, _ = compare_se3.load_problem()
INTERACTION = Compiled("navservo_se3_interaction")


def _loop(law, pert="none", t_max=100.0, **limits):
    return compare_se3.Loop(law, compare_se3.PERTURBATIONS[pert], CAMERA, TARGET, GOAL, t_max, **limits)


UNLIMITED = {"vmax": 0.0, "wmax": 0.0}


def _limited(u, vmax, wmax):
    """u scaled down whole to |v| <= vmax and |w| <= wmax (0: none)."""
    s = 1.0
    if vmax and np.linalg.norm(u[:3]) > vmax:
        s = vmax / np.linalg.norm(u[:3])
    if wmax and s * np.linalg.norm(u[3:]) > wmax:
        s = wmax / np.linalg.norm(u[3:])
    return s * u


def _pose(seed):
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL)
    return se3.random_starts(ctrl, 1, np.random.default_rng(seed))[0]


def test_pbvs_is_minus_the_pose_error_and_its_rotation_vector():
    H = _pose(1)
    u = _loop("pbvs", **UNLIMITED).twist(nv.sense(CAMERA, TARGET, H))
    E = H[:3, :3] @ GOAL[:3, :3].T                      # the rotation left to undo, as an axis times an angle
    angle = np.arccos((np.trace(E) - 1) / 2)
    axis = np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]]) / (2 * np.sin(angle))
    np.testing.assert_allclose(u, -np.r_[H[:3, 3] - GOAL[:3, 3], angle * axis], atol=1e-9)


def test_the_marked_point_s_rows_of_l_are_the_textbook_point_interaction_matrix():
    """For a camera moving with (v_c, w_c) a point x = X/Z moves by the classical L_x (Chaumette & Hutchinson);
    the target moving with (v, w) in the camera frame is the camera moving with w_c = -w, v_c = -v - p x w."""
    H = _pose(2)
    row = np.r_[H[:3, :3].ravel(), H[:3, 3]][None]
    _, L = INTERACTION(row, se3.target_vector(CAMERA, TARGET))
    L = L.reshape(6, 6)
    f = CAMERA.focal_length
    P = H[:3, 3] + TARGET.radius * H[:3, :3] @ TARGET.point
    x, y, Z = P[0] / P[2], P[1] / P[2], P[2]
    Lx = f * np.array([[-1 / Z, 0, x / Z, x * y, -(1 + x * x), y], [0, -1 / Z, y / Z, 1 + y * y, -x * y, -x]])
    p = H[:3, 3]
    skew = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
    to_camera = np.block([[-np.eye(3), -skew], [np.zeros((3, 3)), -np.eye(3)]])
    np.testing.assert_allclose(L[3:5], Lx @ to_camera, rtol=1e-9, atol=1e-9 * f)


def test_the_sphere_rows_of_l_are_tatsambon_fomena_and_chaumette_s():
    """Tatsambon Fomena & Chaumette ("Visual servoing from spheres using a spherical projection model", ICRA 2007):
    the sphere's features S = c / R (its centre over its radius) move by L_S = [-I / R, [S]x] under the camera's
    twist (v_c, w_c).  S is read from our sphere features (s, beta): the centre's direction d from s, |c| / R =
    1 / sin(beta); its rate through our L's rows of (s, beta) must be L_S's, for the target's twist (v, w) seen as
    the camera's w_c = -w, v_c = -v - p x w."""
    H = _pose(12)
    row = np.r_[H[:3, :3].ravel(), H[:3, 3]][None]
    f = CAMERA.focal_length
    L = INTERACTION(row, se3.target_vector(CAMERA, TARGET))[1].reshape(6, 6)
    feats = INTERACTION(row, se3.target_vector(CAMERA, TARGET))[0][0]

    def S(x):
        d = np.r_[x[0] / f, x[1] / f, 1.0]
        return d / np.linalg.norm(d) / np.sin(x[2])

    steps = 1e-6 * np.r_[f, f, 1.0]                    # a small share of each feature's own scale
    dS = np.column_stack([(S(feats[:3] + h * e) - S(feats[:3] - h * e)) / (2 * h)
                          for h, e in zip(steps, np.eye(3), strict=True)])
    p = H[:3, 3]
    np.testing.assert_allclose(S(feats[:3]), p / TARGET.radius, rtol=1e-12)
    skew = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
    to_camera = np.block([[-np.eye(3), -skew], [np.zeros((3, 3)), -np.eye(3)]])
    Sv = S(feats[:3])
    skew_S = np.array([[0, -Sv[2], Sv[1]], [Sv[2], 0, -Sv[0]], [-Sv[1], Sv[0], 0]])
    L_S = np.hstack([-np.eye(3) / TARGET.radius, skew_S])
    np.testing.assert_allclose(dS @ L[:3], L_S @ to_camera, rtol=0, atol=1e-8 * np.abs(L_S).max())


def test_l_is_the_features_rate_under_a_twist():
    H = _pose(3)
    row = np.r_[H[:3, :3].ravel(), H[:3, 3]][None]
    tv = se3.target_vector(CAMERA, TARGET)
    _, L = INTERACTION(row, tv)
    twist = np.random.default_rng(3).normal(size=6)
    step = 1e-7

    def features(s):
        R = se3.rotation(s * twist[3:]) @ H[:3, :3]
        return INTERACTION(np.r_[R.ravel(), H[:3, 3] + s * twist[:3]][None], tv)[0][0]

    np.testing.assert_allclose(L.reshape(6, 6) @ twist, (features(step) - features(-step)) / (2 * step),
                               rtol=1e-5, atol=1e-5)


def test_a_small_comparison_has_compare_s_columns_and_nf_converges_everywhere(tmp_path):
    result = compare_se3.compare_se3(CAMERA, TARGET, GOAL, 3, laws=["nf", "pbvs"],
                                     perturbations=["none", "30 Hz", "rotation 180"], workers=1, time_limit=100.0)
    assert set(result.outcomes) == {(law, "first-order", p) for law in ("nf", "pbvs")
                                    for p in ("none", "30 Hz", "rotation 180")}
    for key, res in result.outcomes.items():
        assert res.shape == (3, len(compare.RESULTS))
        if key[0] == "nf":
            assert (result.reasons(key) == "converged").all(), key
    csv, md = compare_se3.write_tables(CAMERA, TARGET, GOAL, result, tmp_path)
    assert csv.read_text().splitlines()[0] == ",".join(compare.COLUMNS)
    assert "| nf | first-order | rotation 180 | 3 | 100.0 |" in md.read_text()


def test_a_filtered_row_is_its_law_s_in_continuous_time_and_runs_the_filter_on_frames():
    result = compare_se3.compare_se3(CAMERA, TARGET, GOAL, 3, laws=["nf", "nf-ekf"],
                                     perturbations=["none", "noise 0.003"], workers=1, time_limit=100.0)
    np.testing.assert_array_equal(result.outcomes[("nf-ekf", "first-order", "none")],
                                  result.outcomes[("nf", "first-order", "none")])
    noisy = [result.outcomes[(law, "first-order", "noise 0.003")] for law in ("nf", "nf-ekf")]
    assert not np.array_equal(*noisy)                   # the filter's pose, not the single frame's
    assert (result.reasons(("nf-ekf", "first-order", "noise 0.003")) == "converged").all()
    alone = compare_se3.compare_se3(CAMERA, TARGET, GOAL, 2, laws=["pbvs-ekf"], perturbations=["none"], workers=1,
                                    time_limit=100.0)        # without its law's row, it runs its law itself
    assert (alone.reasons(("pbvs-ekf", "first-order", "none")) == "converged").all()


def test_a_wrong_focal_length_keeps_the_sensor_s_image_disc():
    """The model of a camera whose focal length is off sees the same image disc in pixels and reads the sphere's
    outline from the same pixels: with a focal length 10 % long it reads every image the true camera shows."""
    for pert in ("focal +10%", "focal -10%"):
        cam = _loop("nf", pert).model.camera
        assert cam.focal_length * np.tan(cam.half_angle) == pytest.approx(CAMERA.focal_length *
                                                                           np.tan(CAMERA.half_angle))
    loop = _loop("nf", "focal +10%")
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL)
    for H in se3.random_starts(ctrl, 200, np.random.default_rng(7)):
        assert loop.command(loop.shows(H)) is not None


def test_a_wrong_focal_length_reads_the_outline_s_radii_at_the_model_s_angles():
    """The outline's near and far radii f tan(theta -+ beta), read by a model of focal length f_m, are the angles
    atan(r / f_m): the centre's image and angular radius from those (a hand computation)."""
    loop = _loop("nf", "focal -10%")
    H = _pose(9)
    zeta = nv.sense(CAMERA, TARGET, H)
    f, fm = CAMERA.focal_length, 0.9 * CAMERA.focal_length
    theta, beta = np.arctan(np.hypot(*zeta[:2]) / f), zeta[2]
    near, far = np.arctan(f * np.tan(theta - beta) / fm), np.arctan(f * np.tan(theta + beta) / fm)
    read = loop.shows(H)
    np.testing.assert_allclose(read[2], (far - near) / 2, rtol=1e-13)
    np.testing.assert_allclose(read[:2], zeta[:2] / np.hypot(*zeta[:2]) * fm * np.tan((near + far) / 2), rtol=1e-13)
    np.testing.assert_array_equal(read[3:], zeta[3:])


def test_ibvs_and_nf_twists_are_their_laws_at_the_pose_the_model_reads():
    H = _pose(5)
    zeta = nv.sense(CAMERA, TARGET, H)
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL)
    for law in ("nf", "nf-paper", "ibvs-current", "ibvs-desired", "ibvs-mean"):
        loop = _loop(law, **UNLIMITED)
        Hm, u = loop.command(zeta)
        np.testing.assert_allclose(_loop(law, vmax=0.01, wmax=0.02).command(zeta)[1], _limited(u, 0.01, 0.02),
                                   rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(Hm, H, atol=1e-9)
        if law == "nf":
            np.testing.assert_allclose(u, ctrl.u(H), rtol=1e-9, atol=1e-12)
            continue
        if law == "nf-paper":
            np.testing.assert_allclose(u, -ctrl.grad(H) / ctrl.one_minus_phi(H), rtol=1e-9, atol=1e-12)
            continue
        f = np.r_[zeta[:5], np.arctan2(zeta[6], zeta[5])]
        taught = nv.sense(CAMERA, TARGET, GOAL)
        e = f - np.r_[taught[:5], np.arctan2(taught[6], taught[5])]
        e[5] = (e[5] + np.pi) % (2 * np.pi) - np.pi
        L = INTERACTION(np.r_[H[:3, :3].ravel(), H[:3, 3]][None], se3.target_vector(CAMERA, TARGET))[1].reshape(6, 6)
        Ls = INTERACTION(np.r_[GOAL[:3, :3].ravel(), GOAL[:3, 3]][None],
                         se3.target_vector(CAMERA, TARGET))[1].reshape(6, 6)
        L = {"ibvs-current": L, "ibvs-desired": Ls, "ibvs-mean": (L + Ls) / 2}[law]
        np.testing.assert_allclose(u, -np.linalg.solve(L, e), rtol=1e-7, atol=1e-12)


def test_a_continuous_run_is_where_the_python_simulator_puts_it():
    """nf on the exact model, integrated by the compiled loop for 4 s, ends where ``se3.simulate`` (an independent
    integrator of the same law) puts the body at 4 s, to the tolerances' accuracy; run on, both converge."""
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL)
    starts = se3.random_starts(ctrl, 4, np.random.default_rng(10))
    rows = np.column_stack([starts.reshape(4, 16), np.zeros(4)])
    ended = _loop("nf", t_max=4.0, **UNLIMITED).run(rows)
    assert (_loop("nf", **UNLIMITED).run(rows)[:, 0] == compare.REASONS.index("converged")).all()
    for H, res in zip(starts, ended, strict=True):
        traj = se3.simulate(ctrl, H, t_max=4.0)
        assert compare.REASONS[int(res[0])] == traj.reason == "time limit" and res[1] == traj.t[-1] == 4.0
        end = traj.H[-1]
        np.testing.assert_allclose(res[6:9], end[:3, 3], atol=1e-5 * TARGET.radius)
        np.testing.assert_allclose(res[9:12], se3.rotation_vector(end[:3, :3]), atol=1e-5)


def _normal(state: list) -> float:
    """runtime/c/nav.h's nav_normal (splitmix64 and Box-Muller) in Python: the compiled loop's noise stream."""
    u = []
    for _ in range(2):
        state[0] = (state[0] + 0x9E3779B97F4A7C15) % 2**64
        z = state[0]
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) % 2**64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) % 2**64
        u.append(((z ^ (z >> 31)) >> 11) * 2.0**-53)
    return math.sqrt(-2 * math.log1p(-u[0])) * math.cos(2 * math.pi * u[1])


def _held(H, u, tau):
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = se3.rotation(tau * u[3:]) @ H[:3, :3], H[:3, 3] + tau * u[:3]
    return out


def _independent_sampled_run(loop, H0, seed, tol):
    """A sampled run written from the module's description: a frame each period (delayed, noisy), the law's twist
    at the pose read from it, brought to the present along the twists held since (certified on the model for nf),
    held a period exactly, V checked at 10 points; converged once within tol for a second."""
    pert, state = loop.perturbation, [seed]
    T, need = 1 / pert.rate, round(compare_se3.SETTLE * pert.rate)
    model = loop.model

    def frame(H):
        zeta = nv.sense(CAMERA, TARGET, H).copy()
        if pert.noise:
            f = CAMERA.focal_length
            for i in (0, 1, 3, 4):
                zeta[i] += f * pert.noise * _normal(state)
            zeta[2] += pert.noise * _normal(state)
            angle = np.arctan2(zeta[6], zeta[5]) + pert.noise * _normal(state)
            zeta[5:] = np.cos(angle), np.sin(angle)
        return zeta

    H, t, within, u = H0.copy(), 0.0, 0, np.zeros(6)
    frames, commands = [frame(H)] * (pert.delay + 1), [np.zeros(6)] * pert.delay
    while True:
        if ctrl_error(H) <= tol:
            within += 1
            if within >= need:
                return "converged", t - (need - 1) * T
        else:
            within = 0
        if t >= loop.t_max:
            return "time limit", t
        read = loop.command(frames[0])
        if read is not None:
            Hm = read[0]
            for held in commands:
                Hm = _held(Hm, held, T)
            zeta = frames[0]
            twist = loop.twist(zeta) if not commands else None
            if commands:                              # the law at the pose brought to the present
                twist = _limited(_law_at(loop, Hm, zeta), loop.vmax, loop.wmax)
            if twist is not None and loop.base == "nf":
                for _ in range(30):
                    moved = [_held(Hm, twist, T * j / 10) for j in range(1, 11)]
                    if model.visible(np.array(moved)).all() and model.phi(moved[-1]) <= model.phi(Hm):
                        break
                    twist = twist / 2
                else:
                    twist = np.zeros(6)
            u = u if twist is None else twist
        commands = (commands + [u])[1:] if pert.delay else commands
        moved = [_held(H, u, T * j / 10) for j in range(1, 11)]
        seen = se3.visible(CAMERA, TARGET, np.array(moved))
        if not seen.all():
            return "left view", t + T * (int(np.argmin(seen)) + 1) / 10
        U, _, Vt = np.linalg.svd(moved[-1][:3, :3])
        H = moved[-1]
        H[:3, :3] = U @ Vt
        t += T
        frames = frames[1:] + [frame(H)]


def ctrl_error(H):
    return nv.SE3Controller(CAMERA, TARGET, GOAL).error(H)


def _law_at(loop, H, zeta):
    """The loop's law at pose H (not the pose read from zeta): nf's and pbvs's from the controller, by hand."""
    m = loop.model
    if loop.base == "nf":
        return m.u(H)
    return -np.r_[H[:3, 3] - m.goal[:3, 3], se3.rotation_vector(H[:3, :3] @ m.goal[:3, :3].T)]


@pytest.mark.parametrize("law, pert", [("nf", "30 Hz"), ("pbvs", "delay 1"), ("nf", "delay 1"),
                                       ("ibvs-current", "noise 0.003"), ("nf", "noise 0.003")])
def test_a_sampled_run_is_the_independent_loop_s(law, pert):
    """The compiled sampled loop against one written here from its description (its noise stream reproduced):
    the same end at the same frame."""
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL)
    loop = _loop(law, pert, t_max=60.0)
    tol = max(compare_se3.TOL, 10 * loop.perturbation.noise)
    starts = se3.random_starts(ctrl, 3, np.random.default_rng(11))
    seeds = np.array([3.0, 2.0**40 + 5, 12345.0])
    results = loop.run(np.column_stack([starts.reshape(3, 16), seeds]), tol)
    for H, seed, res in zip(starts, seeds, results, strict=True):
        reason, t = _independent_sampled_run(loop, H, int(seed), tol)
        assert (compare.REASONS[int(res[0])], res[1]) == (reason, pytest.approx(t, abs=1e-9))


def test_a_delayed_frame_is_brought_to_the_present_along_the_held_twists():
    """With a frame of delay, nf's runs stay in view (the pose read from the old frame, moved by the twist held
    since, is where the body is)."""
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL)
    loop = _loop("nf", "delay 1")
    starts = se3.random_starts(ctrl, 6, np.random.default_rng(8))
    res = loop.run(np.column_stack([starts.reshape(6, 16), np.arange(6.0)]))
    assert (res[:, 0] == compare.REASONS.index("converged")).all()


def test_the_sampled_navigation_function_is_certified_on_its_model():
    """Held a period at 30 Hz, a barrier's twist near the rim of the view overshoots it; certified it does not."""
    loop = _loop("nf", "30 Hz")
    ctrl = loop.model
    H = _pose(4)
    zeta = nv.sense(CAMERA, TARGET, H)
    _, u = loop.command(zeta)
    Hm, held = loop.command(zeta, 1 / 30)
    assert np.allclose(held / u, (held / u)[0])                 # the same direction, shortened or not
    moved = np.array([_held(Hm, held, tau) for tau in np.linspace(0, 1 / 30, 11)[1:]])
    assert se3.visible(CAMERA, TARGET, moved).all()
    assert ctrl.phi(moved[-1]) <= ctrl.phi(Hm)


def test_the_compiled_loop_refuses_bad_options_naming_the_member():
    loop = _loop("nf", "30 Hz")
    options, limits = loop.options()
    out = np.zeros(len(compare.RESULTS))
    row = np.r_[np.eye(3).ravel(), 0.0, 0.0, 1.0, 0.0]
    for bad_limits, bad_row, why in ((dict(limits, tol=0.0), row, "tol"), (dict(limits, scale=np.nan), row, "scale"),
                                     (limits, np.r_[row[:12], -1.0], "seed"), (limits, np.r_[np.nan, row[1:]], "pose")):
        with pytest.raises(ValueError, match=why):
            nv._ext.se3_camera_loop(options, bad_limits, bad_row, *loop._problem, out)
    for member, value, why in (("delay", 99, "delay"), ("substeps", 0, "substeps"), ("hold", -1.0, "hold"),
                               ("filter_noise", 0.0, "filter_noise"), ("law", "ibvs", "unknown")):
        bad = dict(options, **{member: value})
        with pytest.raises(ValueError, match=why):
            nv._ext.se3_camera_loop(bad, limits, np.zeros(13), *loop._problem, np.zeros(len(compare.RESULTS)))


@pytest.mark.parametrize("text, message", [
    ('[camera]\nfocal = 2\n', "camera.focal: unknown key"),
    ('[camera]\nkind = "planar"\n', "camera.kind: the SE(3) problem needs 'pinhole'"),
    ('[target]\nradius = -1\n', "target: radius: must be positive"),
    ('[target]\npoint = [0, 0, 2]\n', "target: point: must be a unit vector"),
    ('[goal]\nposition = [0, 0, -1]\n', "goal: outside the visible set V"),
    ('[goal]\nrotation = [0, 0]\n', "goal.rotation: rotation: expected shape (3,)"),
    ('[plant]\nkind = "unicycle"\n', 'plant.kind: expected "first-order" or "second-order"'),
    ('[sweep]\nn = 3\n', "[sweep]: unknown section"),
    ('[robot]\nheight_px = 48\n', "robot.height_px: unknown key"),
    ('[compare]\ntime_limit = true\n', "compare.time_limit: expected"),
    ('[compare]\nvmax = -1\n', "compare.vmax: vmax: must be >= 0"),
    ('[compare]\nwmax = "fast"\n', "compare.wmax: expected"),
])
def test_a_bad_se3_configuration_is_refused_naming_the_key(tmp_path, text, message):
    path = tmp_path / "se3.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        compare_se3.load_problem(path)


def test_an_se3_configuration_sets_the_problem(tmp_path):
    path = tmp_path / "se3.toml"
    path.write_text('[camera]\nkind = "pinhole"\nfocal_length = 800\nhalf_angle = 0.4\n'
                    '[goal]\nposition = [0.0, 0.0, 1.5]\nrotation = [0.0, 0.0, 0.3]\n[compare]\ntime_limit = 60\n')
    camera, target, goal, options = compare_se3.load_problem(path)
    assert camera == nv.PinholeCamera(800.0, 0.4) and target == TARGET and options == {"time_limit": 60.0}
    path.write_text('[compare]\nvmax = 0.5\nwmax = 0\n')
    options = compare_se3.load_problem(path)[3]
    assert options == {"vmax": 0.5, "wmax": 0.0}
    result = compare_se3.compare_se3(CAMERA, TARGET, GOAL, 2, laws=["pbvs"], perturbations=["none"], workers=1,
                                     time_limit=50.0, **options)
    assert "|v| <= 0.5 m/s, |w| unlimited" in compare_se3.report(CAMERA, TARGET, GOAL, result)
    np.testing.assert_allclose(goal[:3, 3], (0, 0, 1.5))
    assert np.arccos((np.trace(goal[:3, :3]) - 1) / 2) == pytest.approx(0.3)
