"""`navservo robot --se3`: the painted sphere on a free body in MuJoCo, the SE(3) image servo on detected frames
(needs navservo[robot])."""

import subprocess
import sys

import numpy as np
import pytest

import navservo as nv
from navservo import config, se3
from navservo import robot_se3 as rs
from navservo import sphere_image as si
from navservo.robot import import_mujoco

try:
    mujoco = import_mujoco()                # the headless backend is chosen before mujoco loads
except ImportError:
    pytest.skip("needs navservo[robot]", allow_module_level=True)

SPHERE = rs.__file__.replace("robot_se3.py", "examples/sphere.toml")


@pytest.fixture(scope="module")
def ctrl():
    return config.load_se3(SPHERE).controller


def _start(ctrl) -> np.ndarray:
    """Off the goal by 0.15 m across and 0.2 m deeper, turned 0.8 rad about the optical axis and 0.3 about x."""
    H = ctrl.goal.copy()
    H[:3, :3] = se3.rotation((0.3, 0.0, 0.8)) @ ctrl.goal[:3, :3]
    H[:3, 3] += (0.15, -0.1, 0.2)
    return H


@pytest.fixture(scope="module")
def run(ctrl):
    return rs.run(ctrl, _start(ctrl), options=rs.SE3RobotOptions(t_max=40.0, frames=4))


def test_mujoco_s_frames_read_as_navservo_s_camera_shows_them(ctrl):
    """MuJoCo's world is the camera frame and its pixels the pixel camera's: a frame rendered at a known pose is
    detected within the detector's stated error model (sphere_image: s 0.05 px, beta 1e-4, m 0.5 px, tau 0.02 rad)
    of ``nv.sense`` at that pose."""
    o = rs.SE3RobotOptions()
    model = mujoco.MjModel.from_xml_string(rs.model_xml(ctrl, o))
    camera = rs.pixel_camera(ctrl.camera, o.width_px)
    detected = 0
    with mujoco.Renderer(model, o.width_px, o.width_px) as eye:
        for H in [ctrl.goal, _start(ctrl), *se3.random_starts(ctrl, 12, np.random.default_rng(2))]:
            eye.update_scene(rs._place(mujoco, model, H), camera="eye")
            zeta = si.detect(eye.render(), camera)
            if zeta is None:
                continue
            detected += 1
            true = se3.sense(camera.model, ctrl.target, H)
            assert np.abs(zeta[:2] - true[:2]).max() <= 0.05 and abs(zeta[2] - true[2]) <= 1e-4
            assert np.abs(zeta[3:5] - true[3:5]).max() <= 0.5 and np.arccos(min(zeta[5:] @ true[5:], 1)) <= 0.02
    assert detected >= 6


def test_the_sphere_reaches_its_goal_in_mujoco_in_view_at_every_frame(ctrl, run):
    """Converged on the detected image; the true pose (MuJoCo's) in V at every frame, and at the end within a
    hundredth (rad, sphere radii) of the goal; every frame detected, so every twist is the frame's."""
    assert run.converged, run.summary()
    assert run.in_view.all()
    assert all(ctrl.visible(H) for H in run.H)
    assert run.final_error < 1e-2
    assert run.detected.all() and set(run.status) == {"ok"}
    assert run.pixel_error <= rs.SE3RobotOptions().tolerance_px


def test_the_second_order_sphere_reaches_its_goal_in_mujoco_its_energy_never_rising(ctrl):
    """Forces and torques m v', I w' from the second-order image servo: converged on the detected image, MuJoCo's
    pose in V at every frame, and the law's energy at MuJoCo's state (pose and twist) never rising by more than the
    detector's noise moves it."""
    run = rs.run(ctrl, _start(ctrl), plant="second-order", options=rs.SE3RobotOptions(t_max=40.0, frames=2))
    assert run.converged and run.plant == "second-order", run.summary()
    assert run.in_view.all() and run.final_error < 1e-2
    energy = ctrl.energy(run.H, run.twist)
    assert np.max(np.diff(energy)) <= 1e-6 * energy[0]


def test_the_velocity_servos_track_the_twist_held(ctrl):
    """Each of the six velocity servos is a first-order lag of the servos' time constant toward its command, in the
    world's (the camera's) frame, angular as linear: after n implicit steps h the twist is u (1 - (1 + h / T)^-n)."""
    o = rs.SE3RobotOptions()
    model = mujoco.MjModel.from_xml_string(rs.model_xml(ctrl, o))
    data = rs._place(mujoco, model, ctrl.goal)
    u = np.array([0.05, -0.02, 0.03, 0.2, -0.1, 0.3])
    data.ctrl[:] = u
    for _ in range(50):
        mujoco.mj_step(model, data)
    R = rs._pose(mujoco, data)[:3, :3]
    lag = (1 + model.opt.timestep / o.time_constant) ** -50
    np.testing.assert_allclose(np.r_[data.qvel[:3], R @ data.qvel[3:6]], u * (1 - lag), rtol=1e-9)


def test_the_run_writes_its_log_and_animation(ctrl, run, tmp_path):
    paths = rs.write(ctrl, run, tmp_path / "out")
    assert sorted(p.name for p in paths) == ["robot.csv", "robot.gif", "robot.npz"]
    header = (tmp_path / "out" / "robot.csv").read_text().splitlines()[0].split(",")
    assert header == ["t", *rs.POSE_NAMES, *rs.ZETA_NAMES, *rs.TWIST_NAMES, *rs.COMMAND_NAMES, "status",
                      "in_view"]
    log = np.load(tmp_path / "out" / "robot.npz")
    np.testing.assert_array_equal(log["H"], run.H)
    np.testing.assert_allclose(np.c_[log["x"], log["y"], log["z"]], run.H[:, :3, 3])


def test_the_paint_meshes_lie_on_the_sphere_wound_outward(ctrl):
    tgt = ctrl.target
    meshes = si.meshes(tgt, lift=1e-3)
    for name, (vertices, faces) in meshes.items():
        lift = 0.0 if name == "body" else 1e-3
        np.testing.assert_allclose(np.linalg.norm(vertices, axis=1), tgt.radius * (1 + lift), rtol=1e-12)
        tri = vertices[faces]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        assert np.all(np.sum(normal * tri.mean(axis=1), axis=1) > 0), name
    spot = meshes["spot"][0] / np.linalg.norm(meshes["spot"][0], axis=1, keepdims=True)
    angle = np.arccos(np.clip(spot @ np.asarray(tgt.point), -1, 1))
    assert angle.max() == pytest.approx(si.SpherePaint().spot_radius, rel=1e-12)
    paint, lifted = si.SpherePaint(), tgt.radius * (1 + 1e-3)
    areas = {"body": 4 * np.pi * tgt.radius ** 2,                   # the sphere's, the spot cap's and a stripe's
             "spot": 2 * np.pi * lifted ** 2 * (1 - np.cos(paint.spot_radius)),
             "stripe": lifted ** 2 * paint.stripe_length * 2 * np.sin(paint.stripe_width / 2)}
    for name, area in areas.items():                       # chords of steps <= 0.025 rad: within 1e-3 of the area
        vertices, faces = meshes[name]
        tri = vertices[faces]
        got = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
        assert got == pytest.approx(area, rel=1e-3), name


@pytest.mark.parametrize("change, parameter", [({"width_px": 8}, "width_px"), ({"rate": 0.0}, "rate"),
                                               ({"law": "ibvs"}, "law"), ({"vmax": -1.0}, "vmax"),
                                               ({"tolerance_px": float("nan")}, "tolerance_px"),
                                               ({"frames": 1}, "frames"), ({"width_px": 10**6}, "width_px"),
                                               ({"rate": 1e-9}, "rate"), ({"t_max": 1e9}, "t_max")])
def test_bad_robot_options_are_named(change, parameter):
    with pytest.raises(nv.ParameterError) as err:
        rs.SE3RobotOptions(**change)
    assert err.value.parameter == parameter


def test_whole_number_options_are_stored_as_ints():
    o = rs.SE3RobotOptions(width_px=640.0, frames=10.0)
    assert type(o.width_px) is int and type(o.frames) is int and 'offwidth="640"' in rs.model_xml(
        config.load_se3(SPHERE).controller, o)


def test_a_start_outside_v_or_undetected_is_refused_before_the_servo_runs(ctrl):
    H = ctrl.goal.copy()
    H[:3, 3] = (2.0, 0.0, 1.0)
    with pytest.raises(nv.ParameterError, match="outside the visible set"):
        rs.run(ctrl, H)
    with pytest.raises(nv.ParameterError) as err:
        rs.run(ctrl, ctrl.goal, damping=2.0)
    assert err.value.parameter == "damping"
    from navservo import demo

    H0 = demo.se3_problem()[1]                  # in V, but its marked point lies at the sphere's limb
    assert ctrl.visible(H0)
    with pytest.raises(nv.ParameterError, match="cannot detect the target at the start") as err:
        rs.run(ctrl, H0)
    assert err.value.parameter == "H0"


@pytest.mark.parametrize("text, args, says", [
    ("", ["--se3", "TRIANGLE"], "not an SE(3) configuration"),
    ('[target]\nradius = 0.1\n', [], "start.position: the robot needs a start pose"),
    ('[target]\nradius = 0.1\n[start]\nposition = [0, 0, 1.2]\n[robot]\nlaw = "foo"\n', [], "robot.law"),
    ('[target]\nradius = 0.1\n[start]\nposition = [0, 0, 1.2]\n[robot]\nheight_px = 48\n', [], "robot.height_px"),
    ('[target]\nradius = 0.1\n[start]\nposition = [0, 0, 1.2]\ntwist = [0, 0, 0.1, 0, 0, 0]\n[plant]\n'
     'kind = "second-order"\n', [], "start.twist: the robot starts at rest"),
    ('[target]\nradius = 0.1\n[start]\nposition = [0, 0, 1.2]\n[plant]\nkind = "second-order"\n[robot]\n'
     'law = "pbvs"\n', [], "law: the second-order SE(3) servo runs nf"),
    ('[target]\nradius = 0.1\n[start]\nposition = [0, 0, 1.2]\n', ["--plant", "second-order"],
     "--plant: with CONFIG the plant is its [plant] kind"),
])
def test_the_cli_refuses_a_bad_se3_robot_naming_the_key(tmp_path, text, args, says):
    path = tmp_path / "robot.toml"
    path.write_text(text)
    argv = [a.replace("TRIANGLE", SPHERE.replace("sphere.toml", "triangle.toml")) for a in args]
    if text:
        argv.append(str(path))
    out = subprocess.run([sys.executable, "-m", "navservo.cli", "robot", *argv, "--out", str(tmp_path / "o")],
                         capture_output=True, text=True)
    assert out.returncode == 2 and says in out.stderr, out.stderr
    assert not (tmp_path / "o").exists()
