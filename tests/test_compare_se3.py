"""navservo.compare_se3: the classical laws against hand computations, a small comparison, the configuration."""

import numpy as np
import pytest

import navservo as nv
from navservo import compare, compare_se3, se3
from navservo.config import ConfigError

CAMERA, TARGET, GOAL, _ = compare_se3.load_problem()


def _loop(law, pert="none", t_max=100.0):
    return compare_se3.Loop(law, compare_se3.PERTURBATIONS[pert], CAMERA, TARGET, GOAL, t_max)


def _pose(seed):
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL)
    return se3.random_starts(ctrl, 1, np.random.default_rng(seed))[0]


def test_pbvs_is_minus_the_pose_error_and_its_rotation_vector():
    H = _pose(1)
    u = _loop("pbvs").twist(nv.sense(CAMERA, TARGET, H))
    E = H[:3, :3] @ GOAL[:3, :3].T                      # the rotation left to undo, as an axis times an angle
    angle = np.arccos((np.trace(E) - 1) / 2)
    axis = np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]]) / (2 * np.sin(angle))
    np.testing.assert_allclose(u, -np.r_[H[:3, 3] - GOAL[:3, 3], angle * axis], atol=1e-9)


def test_the_marked_point_s_rows_of_l_are_the_textbook_point_interaction_matrix():
    """For a camera moving with (v_c, w_c) a point x = X/Z moves by the classical L_x (Chaumette & Hutchinson);
    the target moving with (v, w) in the camera frame is the camera moving with w_c = -w, v_c = -v - p x w."""
    H = _pose(2)
    row = np.r_[H[:3, :3].ravel(), H[:3, 3]][None]
    _, L = compare_se3._INTERACTION(row, se3.target_vector(CAMERA, TARGET))
    L = L.reshape(6, 6)
    f = CAMERA.focal_length
    P = H[:3, 3] + TARGET.radius * H[:3, :3] @ TARGET.point
    x, y, Z = P[0] / P[2], P[1] / P[2], P[2]
    Lx = f * np.array([[-1 / Z, 0, x / Z, x * y, -(1 + x * x), y], [0, -1 / Z, y / Z, 1 + y * y, -x * y, -x]])
    p = H[:3, 3]
    skew = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
    to_camera = np.block([[-np.eye(3), -skew], [np.zeros((3, 3)), -np.eye(3)]])
    np.testing.assert_allclose(L[3:5], Lx @ to_camera, rtol=1e-9, atol=1e-9 * f)


def test_l_is_the_features_rate_under_a_twist():
    H = _pose(3)
    row = np.r_[H[:3, :3].ravel(), H[:3, 3]][None]
    tv = se3.target_vector(CAMERA, TARGET)
    _, L = compare_se3._INTERACTION(row, tv)
    twist = np.random.default_rng(3).normal(size=6)
    step = 1e-7

    def features(s):
        R = se3.rotation(s * twist[3:]) @ H[:3, :3]
        return compare_se3._INTERACTION(np.r_[R.ravel(), H[:3, 3] + s * twist[:3]][None], tv)[0][0]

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
        assert loop.read(compare_se3._sense(loop, H[:3, :3], H[:3, 3], 0.0, None)) is not None


def test_a_delayed_frame_is_brought_to_the_present_along_the_held_twists():
    """With a frame of delay, nf's runs stay in view (the pose read from the old frame, moved by the twist held
    since, is where the body is)."""
    ctrl = nv.SE3Controller(CAMERA, TARGET, GOAL)
    loop = _loop("nf", "delay 1")
    for i, H in enumerate(se3.random_starts(ctrl, 6, np.random.default_rng(8))):
        res = compare_se3.run_sampled(loop, H, i)
        assert compare.REASONS[int(res[0])] == "converged"


def test_the_sampled_navigation_function_is_certified_on_its_model():
    """Held a period at 30 Hz, a barrier's twist near the rim of the view overshoots it; certified it does not."""
    loop = _loop("nf", "30 Hz")
    ctrl = loop.model
    H = _pose(4)
    zeta = nv.sense(CAMERA, TARGET, H)
    u = loop.twist(zeta)
    held = compare_se3._certified(loop, loop.read(zeta), u, 1 / 30)
    assert np.allclose(held / u, (held / u)[0])                 # the same direction, shortened or not
    rows = compare_se3._held(H[:3, :3], H[:3, 3], held, np.linspace(0, 1 / 30, 11)[1:])
    assert se3.visible(CAMERA, TARGET, se3.homogeneous(rows)).all()
    assert ctrl.phi(se3.homogeneous(rows[-1:])[0]) <= ctrl.phi(H)


@pytest.mark.parametrize("text, message", [
    ('[camera]\nfocal = 2\n', "camera.focal: unknown key"),
    ('[camera]\nkind = "planar"\n', "camera.kind: the SE(3) problem needs 'pinhole'"),
    ('[target]\nradius = -1\n', "target: radius: must be positive"),
    ('[target]\npoint = [0, 0, 2]\n', "target: point: must be a unit vector"),
    ('[goal]\nposition = [0, 0, -1]\n', "goal: outside the visible set V"),
    ('[goal]\nrotation = [0, 0]\n', "goal.rotation: rotation: expected shape (3,)"),
    ('[plant]\nkind = "unicycle"\n', 'plant.kind: expected "first-order" or "second-order"'),
    ('[robot]\nframes = 3\n', "[robot]: unknown section"),
    ('[compare]\ntime_limit = true\n', "compare.time_limit: expected"),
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
    np.testing.assert_allclose(goal[:3, 3], (0, 0, 1.5))
    assert np.arccos((np.trace(goal[:3, :3]) - 1) / 2) == pytest.approx(0.3)
