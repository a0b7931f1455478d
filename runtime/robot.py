"""`navservo robot`: the image servo closes the loop through rendered camera images in MuJoCo.

The model is generated from navservo's own description of the problem: the polygon extruded
to a prism (MuJoCo computes its mass and inertia from the mesh and a density) on three
actuated joints (slide x, slide y, hinge theta, in the frame H0 of configurations, with joint
damping and torque-limited motors), the camera where ``Camera`` puts it with its horizontal
field of view 2 alpha, and on every edge three coloured stripes, one per feature, whose colour
says which edge and feature it is.  Each frame is rendered, the stripes are found on the image
rows at the plane's height (subpixel centroids of the pixels of each colour; a feature not
seen is missing, an edge is detected when its three features are), and ``ImageServo`` turns
the detections into a command: velocity set-points for velocity servos (first order) or, second
order, accelerations applied as the joint forces M(q) tau + bias + damping qdot.

Needs the ``robot`` extra (``pip install "navservo[robot]"``).  Without a display the rendering
backend is EGL (``MUJOCO_GL=egl``), unless ``MUJOCO_GL`` says otherwise.
"""

from __future__ import annotations

import colorsys
import os
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from . import _checks
from .geometry import Camera, pose_error, pose_from_image
from .hybrid import HybridController
from .image_servo import ImageServo
from .registry import SERVO_PLANTS as PLANTS


def default_problem() -> tuple[HybridController, np.ndarray]:
    """The demo's triangle, camera, goal and start (``demo.demo_problem``), with a domain margin of 0.1:
    from camera frames a switch into the goal edge's domain waits until that edge is seen well (with
    the default 1e-3 it can come where the goal edge is within a pixel of edge-on, and a pose from
    such a quantised image is poor enough that the second-order servo lost that edge's view)."""
    from .demo import demo_problem

    demo, q0 = demo_problem()
    return HybridController(demo.camera, demo.polygon, goal=demo.goal, goal_edge=demo.goal_edge, margin=0.1), q0


#: The largest rendered frame side, in pixels.
MAX_PIXELS = 4096
#: MuJoCo's longest step (s), the frame rates a run takes (Hz) and the most frames it renders.
STEP, MIN_RATE, MAX_RATE, MAX_FRAMES = 0.002, 0.1, 1000.0, 10**6


def check_clock(rate: float, t_max: float) -> None:
    """A run's camera rate and time limit (both > 0), refused where MuJoCo would step or render without end."""
    if not MIN_RATE <= rate <= MAX_RATE:
        raise _checks.ParameterError("rate", f"from {MIN_RATE:g} to {MAX_RATE:g} Hz (MuJoCo steps at most {STEP} s "
                                     f"between frames), got {rate:g}")
    if t_max * rate > MAX_FRAMES:
        raise _checks.ParameterError("t_max", f"at most {MAX_FRAMES} frames (t_max x rate), got {t_max * rate:.3g}")


@dataclass(frozen=True)
class RobotOptions:
    """The simulated robot and camera (defaults in brackets).

    width_px [1280], height_px [48]: the rendered frame; the camera's focal length in pixels is
    then (width_px / 2) / tan(alpha).  The frame's width sets how well the image fixes the pose: the
    servo rests where the detections equal the goal image, and nearby poses render the same frame
    (docs/results/robot.md: 640 px leave several times the error 1280 px do).
    rate [30]: frames per second, the servo's rate.
    thickness [0.2]: the prism's height (m); density [100]: kg/m^3.  joint_damping [0.05]:
    of every joint (N s/m, N m s).  force_limit [1000]: of every motor (N, N m).  time_constant
    [0.01]: of the first-order velocity servos (s).  t_max [120]: physical time limit (s).
    tolerance_px [0.25]: converged when every feature of the goal edge is this close to its goal
    image (pixels) and the body is at rest (the pose error that leaves is in ``RobotRun.summary``).
    frames [60]: frames kept for the animation.
    focal_error [1]: the servo's model of the camera has this times the true focal length (a wrong
    calibration; the image edge stays where the sensor puts it, and the goal is the image the true
    camera sees there, as in ``navservo compare``).
    """

    width_px: int = 1280
    height_px: int = 48
    rate: float = 30.0
    thickness: float = 0.2
    density: float = 100.0
    joint_damping: float = 0.05
    force_limit: float = 1000.0
    time_constant: float = 0.01
    t_max: float = 120.0
    tolerance_px: float = 0.02
    frames: int = 60
    focal_error: float = 1.0

    def __post_init__(self):
        for name in ("width_px", "height_px"):
            object.__setattr__(self, name, _checks.whole(getattr(self, name), name, 8, MAX_PIXELS))
        object.__setattr__(self, "frames", _checks.whole(self.frames, "frames", 2))
        for name in ("rate", "thickness", "density", "force_limit", "time_constant", "t_max", "tolerance_px",
                     "focal_error"):
            _checks.positive_scalar(getattr(self, name), name)
        check_clock(self.rate, self.t_max)
        if _checks.finite_scalar(self.joint_damping, "joint_damping") < 0:
            raise _checks.ParameterError("joint_damping", f"must be >= 0, got {self.joint_damping}")


#: The names of RobotOptions' fields: the [robot] keys (and plant.rate).
OPTION_NAMES = frozenset(f.name for f in fields(RobotOptions))


@dataclass
class RobotRun:
    """What a run in MuJoCo did: per frame the time, MuJoCo's true pose q = (theta, x, y), each
    edge's measured image (NaN where a feature was not seen), the command and the edge acting."""

    t: np.ndarray            # (F,)
    q: np.ndarray            # (F, 3) true pose from MuJoCo
    z: np.ndarray            # (F, n, 3) measured feature coordinates (model image units), NaN if missing
    u: np.ndarray            # (F, 3) the command (velocity, or acceleration second order)
    mode: np.ndarray         # (F,) the edge acting
    converged: bool
    final_error: float       # |q - q*| at the end
    pixel_error: float       # the goal edge's largest feature error at the end, in pixels
    plant: str
    images: list = field(default_factory=list)   # (frame index, rendered image) kept for the animation
    fov_ok: bool = True      # every detected feature inside the image
    tolerance_px: float = RobotOptions.tolerance_px   # the image tolerance of "converged"
    pose_per_px: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    """(theta, x, y): the most each coordinate of the pose can be off at the goal when every feature of
    the goal edge is off by one pixel (|L^-1| at the goal, in radians and metres per pixel)."""
    goal: np.ndarray = field(default_factory=lambda: np.zeros(3))     # q*, the true goal pose

    @property
    def switch_times(self) -> np.ndarray:
        return self.t[1:][np.diff(self.mode) != 0]

    @property
    def angle_error(self) -> float:
        """|theta - theta*| at the end, wrapped (radians)."""
        return abs(float(np.remainder(self.q[-1, 0] - self.goal[0] + np.pi, 2 * np.pi) - np.pi))

    @property
    def position_error(self) -> float:
        """|(x, y) - (x*, y*)| at the end (metres)."""
        return float(np.hypot(*(self.q[-1, 1:] - self.goal[1:])))

    def summary(self) -> str:
        t = self.t[-1]
        end = (f"converged at t = {t:.2f} s (physical time): the goal edge's features within {self.tolerance_px:g} px "
               "of their goal image, at rest" if self.converged else f"did not converge by t = {t:.2f} s")
        sw = ", ".join(f"{s:.2f}" for s in self.switch_times) or "none"
        edges = " -> ".join(str(int(m)) for m in self.mode[np.r_[True, np.diff(self.mode) != 0]])
        theta_px, xy_px = self.pose_per_px[0], float(np.max(self.pose_per_px[1:]))
        return (f"MuJoCo, {self.plant}: {end}; final pose error {self.angle_error:.2g} rad, "
                f"{self.position_error:.2g} m (a pixel of image error at the goal allows {theta_px:.2g} rad, "
                f"{xy_px:.2g} m), goal-edge feature error {self.pixel_error:.2g} px; switches at t = {sw}; "
                f"edges used {edges}")

    def __repr__(self) -> str:
        """The summary (the frames are its arrays: run.t, run.q, ...; run.images the rendered ones)."""
        return f"RobotRun(frames={len(self.t)}, images={len(self.images)}): {self.summary()}"

    def columns(self) -> dict[str, np.ndarray]:
        cols = {"t": self.t, "theta": self.q[:, 0], "x": self.q[:, 1], "y": self.q[:, 2]}
        for e in range(self.z.shape[1]):
            for i in range(3):
                cols[f"z{e}_{i + 1}"] = self.z[:, e, i]
        cols.update(u_theta=self.u[:, 0], u_x=self.u[:, 1], u_y=self.u[:, 2], mode=self.mode.astype(float))
        return cols


def feature_colours(n_edges: int) -> np.ndarray:
    """(n_edges, 3, 3) RGB in [0, 1]: one fully saturated hue per feature, in golden-ratio steps
    around the colour wheel, so that neighbouring features differ most."""
    hues = np.remainder(np.arange(3 * n_edges) * 0.3819660112501051, 1.0)
    return np.array([colorsys.hsv_to_rgb(h, 1.0, 1.0) for h in hues]).reshape(n_edges, 3, 3)


def _hue(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hue in [0, 1) and chroma (max - min: the share of a pure hue mixed into grey) of RGB (..., 3) in [0, 1]."""
    hi, lo = rgb.max(axis=-1), rgb.min(axis=-1)
    chroma = hi - lo
    r, g, b = np.moveaxis(rgb, -1, 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.where(hi == r, (g - b) / chroma, np.where(hi == g, 2 + (b - r) / chroma, 4 + (r - g) / chroma))
    return np.remainder(np.nan_to_num(h) / 6, 1.0), chroma


def _pixel_camera(camera: Camera, o: RobotOptions) -> tuple[float, float]:
    """The rendered camera's focal length in pixels, and its vertical field of view in degrees."""
    if camera.principal_point not in (0.0, o.width_px / 2):
        raise _checks.ParameterError("camera.principal_point_px", f"the simulated camera's principal point is the "
                                     f"image centre ({o.width_px / 2:g} px), got {camera.principal_point:g}")
    f_px = (o.width_px / 2) / np.tan(camera.half_angle)
    return f_px, float(np.degrees(2 * np.arctan((o.height_px / 2) / f_px)))


def model_xml(hybrid: HybridController, plant: str = "first-order", options: RobotOptions | None = None,
              kv=(1.0, 1.0, 1.0)) -> str:
    """The MJCF model of the robot and camera (see the module docstring); kv: the gains of the
    first-order velocity servos of joints x, y, theta."""
    o = RobotOptions() if options is None else options
    poly, cam = hybrid.polygon, hybrid.camera
    _, fovy = _pixel_camera(cam, o)
    V, h = poly.vertices, o.thickness / 2
    size = float(np.ptp(V, axis=0).max())
    mesh = " ".join(f"{x:.17g} {y:.17g} {z:.17g}" for z in (-h, h) for x, y in V)
    stripes = []
    colours = feature_colours(len(poly))
    for e, edge in enumerate(poly.edges):
        th, ox, oy = edge.frame
        along, out = np.array([np.cos(th), np.sin(th)]), np.array([np.sin(th), -np.cos(th)])
        width = 0.06 * (edge.features[2] - edge.features[0])
        for i, s in enumerate(edge.features):
            p = np.array([ox, oy]) + s * along + 2e-3 * size * out      # just outside the face
            r, g, b = colours[e, i]
            stripes.append(f'<geom type="box" size="{width / 2:.17g} {1e-5 * size:.17g} {h:.17g}" '
                           f'pos="{p[0]:.17g} {p[1]:.17g} 0" euler="0 0 {th:.17g}" rgba="{r:g} {g:g} {b:g} 1" '
                           f'material="flat" contype="0" conaffinity="0" density="0"/>')
    t0, x0, y0 = cam.world_in_camera
    if plant == "first-order":
        act = "\n".join(f'<velocity joint="{j}" kv="{g:.17g}" forcerange="-{o.force_limit:g} {o.force_limit:g}" '
                        f'forcelimited="true"/>' for j, g in zip(("x", "y", "theta"), kv, strict=True))
    else:
        act = "\n".join(f'<motor joint="{j}" ctrlrange="-{o.force_limit:g} {o.force_limit:g}" ctrllimited="true"/>'
                        for j in ("x", "y", "theta"))
    return f"""<mujoco model="navservo robot">
  <compiler angle="radian"/>
  <option timestep="{STEP}" gravity="0 0 0" integrator="implicitfast"/>
  <visual><global offwidth="{o.width_px}" offheight="{o.height_px}"/><quality offsamples="16"/>
    <map znear="0.05" zfar="100"/>
    <headlight ambient="1 1 1" diffuse="0 0 0" specular="0 0 0"/></visual>
  <asset>
    <mesh name="prism" vertex="{mesh}"/>
    <material name="flat" specular="0" shininess="0"/>
    <material name="body" rgba="0.45 0.45 0.45 1" specular="0"/>
  </asset>
  <worldbody>
    <camera name="eye" pos="0 0 0" xyaxes="1 0 0 0 0 1" fovy="{fovy:.17g}"/>
    <body name="frame" pos="{x0:.17g} {y0:.17g} 0" euler="0 0 {t0:.17g}">
      <body name="body">
        <joint name="x" type="slide" axis="1 0 0" damping="{o.joint_damping:g}"/>
        <joint name="y" type="slide" axis="0 1 0" damping="{o.joint_damping:g}"/>
        <joint name="theta" type="hinge" axis="0 0 1" damping="{o.joint_damping:g}"/>
        <geom type="mesh" mesh="prism" material="body" density="{o.density:g}"/>
        {chr(10).join(stripes)}
      </body>
    </body>
  </worldbody>
  <actuator>
{act}
  </actuator>
</mujoco>"""


def detect(image: np.ndarray, colours: np.ndarray) -> np.ndarray:
    """(n, 3) the column (pixels, subpixel) of every feature's stripe on the two rows at the image's
    middle (the plane's height), NaN where it is not seen.  A pixel belongs to the stripe whose hue
    is nearest its own (within half the least spacing of the palette's hues) if it is coloured
    (chroma above 0.1); the column is the centroid of those pixels weighted by chroma, which a
    pixel the stripe covers partly (antialiased) has in proportion."""
    rows = image[image.shape[0] // 2 - 1: image.shape[0] // 2 + 1].astype(np.float64) / 255.0
    hue, chroma = _hue(rows)
    palette, _ = _hue(colours.reshape(-1, 3))
    gap = np.diff(np.sort(np.r_[palette, palette[0] + 1.0])).min() / 2
    dist = np.abs(np.remainder(hue[..., None] - palette + 0.5, 1.0) - 0.5)        # (2, W, 3n)
    nearest = np.argmin(dist, axis=-1)
    coloured = (chroma > 0.1) & (np.take_along_axis(dist, nearest[..., None], -1)[..., 0] < gap)
    cols = np.broadcast_to(np.arange(rows.shape[1]) + 0.5, chroma.shape)
    out = np.full(len(palette), np.nan)
    for k in range(len(palette)):
        w = np.where(coloured & (nearest == k), chroma, 0.0)
        if w.sum() > 0.5:
            out[k] = float(np.sum(w * cols) / w.sum())
    return out.reshape(colours.shape[:2])


def _use_headless_backend() -> None:
    """EGL when there is no display and MUJOCO_GL names no backend (set before mujoco is imported)."""
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"


def import_mujoco():
    """mujoco, imported with the headless backend chosen first; ImportError saying what to install."""
    _use_headless_backend()
    try:
        import mujoco
    except ImportError:
        raise ImportError('navservo robot needs MuJoCo: pip install "navservo[robot]"') from None
    return mujoco


def renderer(mujoco, model, height: int, width: int):
    """MuJoCo's offscreen renderer of model's frames; RuntimeError saying what to install where the backend fails."""
    try:
        return mujoco.Renderer(model, height, width)
    except Exception as exc:                # the backend's own error types differ (EGL, OSMesa, GLFW)
        backend = os.environ.get("MUJOCO_GL", "glfw")
        raise RuntimeError(f"robot: MuJoCo cannot render with MUJOCO_GL={backend} ({exc}); headless, install EGL "
                           "(Debian/Ubuntu: libegl1) or OSMesa (libosmesa6, with MUJOCO_GL=osmesa)") from None


def believed(hybrid: HybridController, focal_error: float) -> HybridController:
    """The hybrid servo on a model camera of focal_error times the true focal length (the image edge
    kept), whose goal is the pose where that model sees the true goal image (``compare.Perturbation``)."""
    if focal_error == 1.0:
        return hybrid
    cam = hybrid.camera
    f = cam.focal_length * focal_error
    model = Camera(f, float(np.arctan(cam.image_edge / f)), cam.world_in_camera, cam.principal_point)
    goal = hybrid.palette[hybrid.goal_edge]
    qstar = pose_from_image(model, goal.edge, goal.goal_image)
    return HybridController(model, hybrid.polygon, goal=qstar, goal_edge=hybrid.goal_edge, k=hybrid.k,
                            margin=hybrid.margin, metric=hybrid.metric)


def run(hybrid: HybridController, q0, *, plant: str = "first-order", options: RobotOptions | None = None) -> RobotRun:
    """Servo the robot in MuJoCo from pose q0 (at rest) through rendered images until the goal edge's
    features are within ``tolerance_px`` of their goal image with the body at rest, or ``t_max``."""
    if not isinstance(hybrid, HybridController):
        raise _checks.ParameterError("hybrid", f"expected a navservo.HybridController, got {type(hybrid).__name__}")
    o = RobotOptions() if options is None else options
    _checks.choice(plant, "plant", PLANTS)
    q0 = _checks.vector(q0, "q0", 3)
    hybrid.require_in_view(q0, "q0")
    mujoco = import_mujoco()
    f_px, _ = _pixel_camera(hybrid.camera, o)
    size = float(np.ptp(hybrid.polygon.vertices, axis=0).max())
    if not o.thickness >= 1e-6 * size:
        raise _checks.ParameterError("thickness", f"the prism must be at least 1e-6 of the body's size ({size:g}), "
                                     f"got {o.thickness:g}")
    try:
        model = mujoco.MjModel.from_xml_string(model_xml(hybrid, plant, o))
    except ValueError as exc:
        raise _checks.ParameterError("robot", f"MuJoCo cannot build the model of this body and [robot] table: "
                                     f"{exc}") from None

    def place(model):                 # MuJoCo's state at q0, at rest (its joints are x, y, theta)
        data = mujoco.MjData(model)
        data.qpos[:] = [q0[1], q0[2], q0[0]]
        mujoco.mj_forward(model, data)
        return data

    data = place(model)
    M = np.zeros((3, 3))
    mujoco.mj_fullM(model, data, M)
    if plant == "first-order":       # velocity servos: kv = the joint's inertia over the time constant
        model = mujoco.MjModel.from_xml_string(model_xml(hybrid, plant, o, np.diag(M) / o.time_constant))
    period = 1.0 / o.rate
    substeps = int(np.ceil(period / STEP))
    model.opt.timestep = period / substeps
    data = place(model)
    colours = feature_colours(len(hybrid.polygon))
    servo = ImageServo(believed(hybrid, o.focal_error), o.rate, plant=plant)
    zstar = np.asarray(hybrid.palette[hybrid.goal_edge].goal_image)
    to_model = hybrid.camera.focal_length / f_px                # pixels to the model's image units
    frames = int(np.floor(o.t_max * o.rate)) + 1
    every = max(1, round(o.rate / 5))                        # images kept at 5 a second, thinned at the end
    T: list[float] = []
    Q: list[np.ndarray] = []
    Z: list[np.ndarray] = []
    U: list[np.ndarray] = []
    MODE: list[int] = []
    images: list[tuple[int, np.ndarray]] = []
    converged, fov_ok = False, True
    with renderer(mujoco, model, o.height_px, o.width_px) as eye:
        for k in range(frames):
            t = k * period
            eye.update_scene(data, camera="eye")
            image = eye.render()
            cols = detect(image, colours)
            z = (cols - o.width_px / 2) * to_model
            fov_ok &= bool(np.all(np.isnan(cols) | ((cols > 0) & (cols < o.width_px))))
            seen = [None if np.any(np.isnan(ze)) else ze for ze in z]
            q = np.array([data.qpos[2], data.qpos[0], data.qpos[1]])
            qdot = np.array([data.qvel[2], data.qvel[0], data.qvel[1]])
            u = servo.step(seen, t, qdot=qdot if plant == "second-order" else None)
            T.append(t)
            Q.append(q)
            Z.append(z)
            U.append(u)
            MODE.append(servo.mode)
            if k % every == 0:
                images.append((len(T) - 1, image.copy()))
            goal_z = z[hybrid.goal_edge]
            err_px = float(np.max(np.abs(goal_z - zstar)) / to_model) if not np.any(np.isnan(goal_z)) else np.inf
            if err_px <= o.tolerance_px and np.linalg.norm(qdot) <= 1e-3:
                converged = True
                break
            for _ in range(substeps):
                if plant == "first-order":
                    data.ctrl[:] = [u[1], u[2], u[0]]
                else:                      # computed torque: the plant qddot = tau of the servo's model
                    mujoco.mj_fullM(model, data, M)
                    data.ctrl[:] = M @ np.array([u[1], u[2], u[0]]) + data.qfrc_bias + o.joint_damping * data.qvel
                mujoco.mj_step(model, data)
    q = Q[-1]
    err = pose_error(q, hybrid.goal)                     # in metres and radians
    if images[-1][0] != len(T) - 1:
        images.append((len(T) - 1, image.copy()))
    images = [images[i] for i in sorted(set(np.linspace(0, len(images) - 1, o.frames).astype(int).tolist()))]
    at_goal = hybrid.palette[hybrid.goal_edge]
    pose_per_px = np.abs(np.linalg.inv(at_goal.image_space(hybrid.goal).L.reshape(3, 3))).sum(axis=1) * to_model
    return RobotRun(t=np.array(T), q=np.array(Q), z=np.array(Z), u=np.array(U), mode=np.array(MODE),
                    converged=converged, final_error=err, pixel_error=err_px, plant=plant, images=images,
                    fov_ok=fov_ok, tolerance_px=o.tolerance_px, pose_per_px=pose_per_px,
                    goal=np.array(hybrid.goal, dtype=float))



def write(hybrid: HybridController, result: RobotRun, out) -> list:
    """robot.npz and robot.csv (the log) and robot.gif (the camera's view over a top view) in ``out``."""
    extra = {"converged": np.array(result.converged), "plant": np.array(result.plant),
             "final_error": np.array(result.final_error), "pixel_error": np.array(result.pixel_error)}
    return write_log(out, result.columns(), extra, lambda path: _animation(hybrid, result, path))


def write_log(out, cols: dict[str, np.ndarray], extra: dict[str, Any], animate) -> list:
    """A robot run's files in ``out``, together or none: robot.npz (cols and extra), robot.csv (cols) and
    robot.gif (``animate(path)``)."""
    import io
    from pathlib import Path

    from .results import staged, write_atomic

    out = Path(out)
    with staged(out) as stage:
        buf = io.BytesIO()
        arrays: dict[str, Any] = {**cols, **extra}
        np.savez(buf, **arrays)
        write_atomic(stage / "robot.npz", buf.getvalue())
        text = io.StringIO()
        np.savetxt(text, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="",
                   fmt="%.17g")
        write_atomic(stage / "robot.csv", text.getvalue().encode())
        animate(stage / "robot.gif")
        names = sorted(p.name for p in stage.iterdir())
    return [out / name for name in names]


def _animation(hybrid: HybridController, result: RobotRun, path) -> None:
    """The rendered frames (the camera's view, stretched) above a top view of the body, its path, the
    camera's field of view and the goal, one GIF frame per kept image."""
    import matplotlib.pyplot as plt

    from .plots import save_gif

    poly, cam = hybrid.polygon, hybrid.camera
    fig, (top, bird) = plt.subplots(2, 1, figsize=(6.4, 6.4), height_ratios=(1, 4))
    first = result.images[0][1]
    view = top.imshow(first, aspect="auto", extent=(0, first.shape[1], first.shape[0], 0))
    top.set_title("camera view (MuJoCo)", fontsize=9)
    top.set_yticks([])
    P = np.array([poly.outline(q)[:, :2] for q in result.q[[i for i, _ in result.images]]])
    goal = poly.outline(hybrid.goal)
    reach = 1.2 * max(np.abs(P).max(), np.abs(goal).max())
    a = cam.half_angle
    bird.plot([reach * np.sin(-a), 0, reach * np.sin(a)], [reach * np.cos(a), 0, reach * np.cos(a)], color="0.6",
              lw=0.8, label="field of view")
    bird.plot(*goal.T, "g--", lw=1, label="goal")
    bird.plot(result.q[:, 1], result.q[:, 2], color="0.3", lw=0.6, label="path of the body origin")
    body, = bird.plot(*P[0].T, "k-", lw=1.5, label="body (MuJoCo's pose)")
    label = bird.text(0.02, 0.97, "", transform=bird.transAxes, va="top", fontsize=8)
    bird.set_aspect("equal")
    bird.set_xlim(-reach, reach)
    bird.set_ylim(-0.05 * reach, reach)
    bird.legend(loc="lower right", fontsize=7)
    bird.set_title("top view (camera at the origin)", fontsize=9)
    fig.tight_layout()

    def frame(k):
        i, image = result.images[k]
        view.set_data(image)
        body.set_data(*P[k].T)
        label.set_text(f"t = {result.t[i]:.2f} s, edge {int(result.mode[i])} acting")

    save_gif(fig, frame, len(result.images), path, dpi=80)
