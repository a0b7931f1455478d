"""The simulated robot: navservo's image servo in MuJoCo, from rendered frames (needs navservo[robot])."""

import subprocess
import sys

import numpy as np
import pytest

import navservo as nv
from navservo import robot

try:
    mujoco = robot.import_mujoco()          # the headless backend is chosen before mujoco loads
except ImportError:
    pytest.skip("needs navservo[robot]", allow_module_level=True)


@pytest.fixture(scope="module")
def problem():
    return robot.default_problem()


def _true_pixel_error(hybrid, q):
    """The goal edge's largest feature error in pixels at the true pose q (navservo's own sensor model)."""
    options = robot.RobotOptions()
    f_px = (options.width_px / 2) / np.tan(hybrid.camera.half_angle)
    goal = hybrid.palette[hybrid.goal_edge]
    return float(np.max(np.abs(nv.sense(hybrid.camera, goal.edge, q) - goal.goal_image)) * f_px
                 / hybrid.camera.focal_length)


@pytest.mark.parametrize("width", [640, 1280])
def test_detection_finds_every_stripe_to_a_fraction_of_a_pixel(problem, width):
    """Within 0.3 px of a 640 px frame (the same angle, 0.6 px, at 1280: a stripe seen obliquely has its
    centroid off its centre's image by perspective, the same angle at any resolution)."""
    hybrid, q0 = problem
    o = robot.RobotOptions(width_px=width)
    model = mujoco.MjModel.from_xml_string(robot.model_xml(hybrid, options=o))
    data = mujoco.MjData(model)
    f_px = (o.width_px / 2) / np.tan(hybrid.camera.half_angle)
    rng = np.random.default_rng(0)
    with mujoco.Renderer(model, o.height_px, o.width_px) as renderer:
        for q in [q0, hybrid.goal] + [hybrid.goal + rng.normal(0, [0.2, 0.3, 0.5]) for _ in range(6)]:
            data.qpos[:] = [q[1], q[2], q[0]]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera="eye")
            cols = robot.detect(renderer.render(), robot.feature_colours(len(hybrid.polygon)))
            for e, c in enumerate(hybrid.palette):
                truth = nv.sense(hybrid.camera, c.edge, q[None])[0] * f_px + o.width_px / 2
                if c.visible(q):
                    assert np.all(np.abs(cols[e] - truth) < 0.3 * width / 640), (q, e, cols[e], truth)
                else:
                    assert np.any(np.isnan(cols[e])), (q, e)       # a face turned away shows no stripe


@pytest.mark.parametrize("plant", ["first-order", "second-order"])
def test_the_triangle_reaches_its_goal_in_mujoco(problem, plant):
    """From the demo's start (only edge 1 in view): converged to a pixel, every detected feature inside
    the image, the acting edge in view at MuJoCo's true pose at every frame, one switch to the goal edge;
    first order, where navservo's own simulator switches (within three frames' motion; measured 0.020 with
    0.009 a frame; the robot's actuators lag, so it switches there later, 6.9 s against 5.1 s)."""
    hybrid, q0 = problem
    run = robot.run(hybrid, q0, plant=plant)
    assert run.converged and _true_pixel_error(hybrid, run.q[-1]) < 0.5
    # converged means near the goal pose too: with 640 px frames the servo rested 0.10 rad and 7 cm off
    # (the image could not tell); the default frame must leave at most 0.02 rad and 1 cm
    assert run.angle_error <= 0.02 and run.position_error <= 0.01, run.summary()
    assert f"final pose error {run.angle_error:.2g} rad, {run.position_error:.2g} m" in run.summary()
    assert run.fov_ok
    assert all(hybrid.palette[m].visible(q) for m, q in zip(run.mode, run.q, strict=True))
    assert list(run.mode[np.r_[True, np.diff(run.mode) != 0]]) == [1, 0]
    if plant == "first-order":
        reference = nv.simulate(hybrid, q0)
        where = reference.q[np.searchsorted(reference.t, reference.switch_times[0])]
        k = np.searchsorted(run.t, run.switch_times[0])
        assert np.linalg.norm(run.q[k] - where) <= 3 * np.linalg.norm(run.q[k] - run.q[k - 1])


@pytest.mark.slow
def test_robot_command_writes_the_log_and_the_animation(tmp_path):
    r = subprocess.run([sys.executable, "-m", "navservo.cli", "robot", "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "converged at t =" in r.stdout and "edges used 1 -> 0" in r.stdout
    log = np.load(tmp_path / "robot.npz")
    assert bool(log["converged"]) and log["t"].shape == log["theta"].shape == log["mode"].shape
    header = (tmp_path / "robot.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "theta", "x", "y"] and "z0_1" in header and header[-1] == "mode"
    assert (tmp_path / "robot.gif").stat().st_size > 10_000


def test_bad_robot_inputs_are_named(problem, tmp_path):
    from navservo import config

    hybrid, q0 = problem
    with pytest.raises(ValueError, match="width_px"):
        robot.RobotOptions(width_px=0)
    with pytest.raises(ValueError, match="joint_damping"):
        robot.RobotOptions(joint_damping=-1.0)
    with pytest.raises(ValueError, match="width_px: must be a whole number from 8 to 4096"):
        robot.RobotOptions(width_px=20000)
    with pytest.raises(ValueError, match="rate: from 0.1 to 1000 Hz"):
        robot.RobotOptions(rate=1e-9)                     # a period of 5e11 MuJoCo steps
    with pytest.raises(ValueError, match="t_max: at most 1000000 frames"):
        robot.RobotOptions(t_max=1e9)
    assert type(robot.RobotOptions(width_px=640.0).width_px) is int     # written into the model as "640"
    with pytest.raises(ValueError, match="thickness: the prism must be at least 1e-6"):
        robot.run(hybrid, q0, options=robot.RobotOptions(thickness=1e-300))
    with pytest.raises(ValueError, match="q0: no edge of the polygon is in view"):
        robot.run(hybrid, (0.0, 0.0, -3.0))
    with pytest.raises(ValueError, match="hybrid: expected a navservo.HybridController"):
        robot.run(hybrid.palette[0], q0)
    triangle = (tmp_path / "t.toml")
    text = (robot.__file__.replace("robot.py", "examples/triangle.toml"))
    triangle.write_text(open(text).read() + "\n[robot]\nwidth_px = 4\n")
    r = subprocess.run([sys.executable, "-m", "navservo.cli", "robot", str(triangle), "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "robot.width_px: must be a whole number from 8 to 4096" in r.stderr
    r = subprocess.run([sys.executable, "-m", "navservo.cli", "robot", text, "--plant", "second-order", "--out",
                        str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2 and "--plant: with CONFIG the plant is its [plant] kind" in r.stderr
    triangle.write_text(open(text).read() + "\n[robot]\nlens = 4\n")
    with pytest.raises(config.ConfigError, match="robot.lens"):
        config.load(triangle)


def test_headless_backend_is_chosen_without_a_display(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")           # restored when the test ends
    for name in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    robot._use_headless_backend()
    assert __import__("os").environ["MUJOCO_GL"] == "egl"
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    robot._use_headless_backend()
    assert __import__("os").environ["MUJOCO_GL"] == "osmesa"


def test_the_robot_table_of_a_configuration_is_robot_options():
    """[robot] in a configuration takes exactly RobotOptions' fields ([plant] rate gives its rate)."""
    from dataclasses import fields

    from navservo import config

    assert set(config.SCHEMA["robot"]) == {f.name for f in fields(robot.RobotOptions)} - {"rate"}


@pytest.mark.parametrize("plant", ["first-order", "second-order"])
def test_a_wrong_focal_length_still_reaches_the_goal_in_mujoco(problem, plant):
    """[robot] focal_error = 1.3: the servo's model camera has 30 % too long a focal length (the image edge
    kept, the goal taught as the true image); the view is kept at every frame and the goal reached."""
    hybrid, q0 = problem
    run = robot.run(hybrid, q0, plant=plant, options=robot.RobotOptions(focal_error=1.3))
    assert run.converged and _true_pixel_error(hybrid, run.q[-1]) < 0.5
    assert run.fov_ok and all(hybrid.palette[m].visible(q) for m, q in zip(run.mode, run.q, strict=True))


def test_the_summary_states_what_converged_leaves_in_the_pose(problem):
    """The pose change a pixel of image error allows at the goal, pose_per_px, is |L^-1| there, checked
    against the exact image of poses moved by it: the pose step that moves one feature's image by a pixel
    (and no other) moves it so (to first order: measured on a 1e-5 step) and is within pose_per_px."""
    hybrid, q0 = problem
    run = robot.run(hybrid, q0, options=robot.RobotOptions(t_max=0.1))
    assert not run.converged and "did not converge by t = 0.10 s" in run.summary()
    assert repr(run) == f"RobotRun(frames=4, images={len(run.images)}): {run.summary()}"   # not the images' pixels
    assert f"a pixel of image error at the goal allows {run.pose_per_px[0]:.2g} rad" in run.summary()
    o = robot.RobotOptions()
    to_px = (o.width_px / 2) / np.tan(hybrid.camera.half_angle) / hybrid.camera.focal_length
    goal = hybrid.palette[hybrid.goal_edge]
    L = goal.image_space(hybrid.goal).L.reshape(3, 3)
    for i in range(3):
        dq = np.linalg.solve(L, np.eye(3)[i]) / to_px              # the pose moving z_i by a pixel
        moved = (nv.sense(hybrid.camera, goal.edge, (hybrid.goal + 1e-5 * dq)[None])[0] - goal.goal_image) * to_px
        assert np.allclose(moved, 1e-5 * np.eye(3)[i], atol=1e-9), moved
        assert np.all(np.abs(dq) <= run.pose_per_px * (1 + 1e-12))
    assert np.allclose(run.pose_per_px, np.abs(np.linalg.inv(L)).sum(axis=1) / to_px, rtol=1e-12)


def test_the_cli_names_a_robot_error_by_the_key_that_is_wrong(tmp_path):
    """The CLI chose the key's section by parsing the error message; it reads the error's parameter now: the
    simulated camera's principal point is camera.principal_point_px (it was printed as
    "robot.camera.principal_point_px", a key no table has), a [robot] key keeps its section."""
    text = open(robot.__file__.replace("robot.py", "examples/triangle.toml")).read()
    cases = [(text + "\n[robot]\nthickness = 1e-300\n", ": robot.thickness: the prism must be at least 1e-6"),
             (text.replace("[camera]\nfocal_length = 1.0            # f > 0\nhalf_angle = 0.7853981633974483",
                           "[camera]\nfocal_length_px = 640.0\nprincipal_point_px = 300.0\nwidth_px = 640")
              + "\n[robot]\nwidth_px = 640\n", ": camera.principal_point_px: the simulated camera's principal point")]
    for i, (cfg, message) in enumerate(cases):
        path = tmp_path / f"{i}.toml"
        path.write_text(cfg)
        r = subprocess.run([sys.executable, "-m", "navservo.cli", "robot", str(path), "--out", str(tmp_path)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and message in r.stderr and r.stderr.count("\n") == 1, r.stderr
