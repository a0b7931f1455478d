"""`navservo robot --se3`: the SE(3) image servo closes the loop through rendered camera frames in MuJoCo.

The model is generated from the problem: a free body carrying the painted sphere target (``sphere_image.meshes``:
the sphere, its spot and its two stripes as triangle meshes) and a fixed camera at the world's origin looking along
+z, so that MuJoCo's world frame is the camera frame of ``navservo.se3`` and the body's pose is H.  The camera's
field of view is the model camera's: a square frame of ``width_px`` pixels whose inscribed circle is the view of
half-angle alpha (the focal length in pixels is (width_px / 2) / tan alpha).  The scene is lit by an ambient
headlight only, so each paint renders in its own flat colour.

Each frame is rendered, ``sphere_image.detect`` reads zeta from it (scaled from pixels to the model's image
units), and the image servo (``image_servo.SE3ImageServo``, what ``nv.ImageServo`` makes of an SE3Controller)
turns it into the twist (v, w) to hold for the period; six velocity servos at the body's centre (MuJoCo
actuators on a site, in the world's frame) track it, limited in force and torque.  Second order the servo
commands the twist's rate, applied as the force m v' and the torque I w' (the ball's inertia is isotropic, so
there is no gyroscopic term) by six motors there.  The goal image is taught by
showing: the frame rendered at the goal, detected (the detector's biases are then the same at the goal as in the
goal image).

Needs the ``robot`` extra (``pip install "navservo[robot]"``); headless it renders with EGL, as ``navservo.robot``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from . import _checks, registry, se3
from . import sphere_image as si
from .image_servo import STATUS, SE3ImageServo
from .robot import MAX_PIXELS, STEP, check_clock, import_mujoco, renderer

#: The frame's columns of the log: the body's pose (position, rotation vector), zeta, its twist (MuJoCo's) and the
#: command held (the twist, or second order its rate).
POSE_NAMES = ("x", "y", "z", "rx", "ry", "rz")
ZETA_NAMES = ("s_x", "s_y", "beta", "m_x", "m_y", "tau_x", "tau_y")
TWIST_NAMES = ("v_x", "v_y", "v_z", "w_x", "w_y", "w_z")
COMMAND_NAMES = ("u_vx", "u_vy", "u_vz", "u_wx", "u_wy", "u_wz")


@dataclass(frozen=True)
class SE3RobotOptions:
    """The simulated body and camera of ``navservo robot --se3`` (defaults in brackets; the [robot] keys).

    width_px [640]: the square frame's side; the view of half-angle alpha is its inscribed circle.
    rate [30]: frames per second, the servo's rate.  density [500]: the ball's, kg/m^3 (its mass and inertia).
    time_constant [0.01]: of the velocity servos (s).  force_limit [100]: of each (N, N m).
    law ["nf"]: the image servo's law (``registry.SE3_LAWS``; second order nf).  vmax [1], wmax [1]: the first-order
    servo's speed limits (m/s, rad/s; 0: none).  t_max [120]: physical time limit (s).  tolerance_px [0.05]:
    converged when the detected image is this close to the goal image (the centre's and the marked point's images
    in pixels; the angular radius and the tangent's angle as the pixels they move the outline and the stripe by)
    and the body is at rest.  frames [60]: frames kept for the animation.
    """

    width_px: int = 640
    rate: float = 30.0
    density: float = 500.0
    time_constant: float = 0.01
    force_limit: float = 100.0
    law: str = "nf"
    vmax: float = 1.0
    wmax: float = 1.0
    t_max: float = 120.0
    tolerance_px: float = 0.05
    frames: int = 60

    def __post_init__(self):
        object.__setattr__(self, "width_px", _checks.whole(self.width_px, "width_px", 16, MAX_PIXELS))
        object.__setattr__(self, "frames", _checks.whole(self.frames, "frames", 2))
        for name in ("rate", "density", "time_constant", "force_limit", "t_max", "tolerance_px"):
            _checks.positive_scalar(getattr(self, name), name)
        check_clock(self.rate, self.t_max)
        for name in ("vmax", "wmax"):
            _checks.limit(getattr(self, name), name)
        _checks.choice(self.law, "law", registry.SE3_LAWS)


#: The names of SE3RobotOptions' fields: the [robot] keys of an SE(3) configuration.
OPTION_NAMES = frozenset(f.name for f in fields(SE3RobotOptions))


@dataclass
class SE3RobotRun:
    """What a run in MuJoCo did, per frame: the time, MuJoCo's true pose, the detected zeta (NaN where the frame
    was not detected), the twist held, the servo's status, and whether the true pose was in V."""

    t: np.ndarray             # (F,)
    H: np.ndarray             # (F, 4, 4) the true pose from MuJoCo
    zeta: np.ndarray          # (F, 7) detected, model image units; NaN if not detected
    u: np.ndarray             # (F, 6) the command held for the period: the twist (v, w), second order its rate
    twist: np.ndarray         # (F, 6) the body's twist (v, w) in the camera's frame (MuJoCo's)
    status: list              # (F,) the servo's status
    in_view: np.ndarray       # (F,) the true pose in V
    converged: bool
    pixel_error: float        # the detected image's largest error at the end (tolerance_px's measure), pixels
    final_error: float        # the true pose error at the end (SE3Controller.error: rad, sphere radii)
    goal_image: np.ndarray    # (7,) the taught goal image
    tolerance_px: float = SE3RobotOptions.tolerance_px
    plant: str = "first-order"
    images: list = field(default_factory=list)   # (frame index, rendered image) kept for the animation

    @property
    def detected(self) -> np.ndarray:
        """(F,) whether each frame was detected."""
        return np.isfinite(self.zeta[:, 0])

    def summary(self) -> str:
        t = self.t[-1]
        end = (f"converged at t = {t:.2f} s (physical time): the image within {self.tolerance_px:g} px of the goal "
               "image, at rest" if self.converged else f"did not converge by t = {t:.2f} s")
        view = ("the target in view at every frame (MuJoCo's pose)" if self.in_view.all()
                else f"the target out of view at {int(np.sum(~self.in_view))} frames")
        return (f"MuJoCo, SE(3), {self.plant}: {end}; final pose error {self.final_error:.2g} (rad, sphere radii), "
                f"image error {self.pixel_error:.2g} px; {view}; {int(np.sum(~self.detected))} of {len(self.t)} "
                "frames not detected")

    def __repr__(self) -> str:
        return f"SE3RobotRun(frames={len(self.t)}, images={len(self.images)}): {self.summary()}"

    def columns(self) -> dict[str, np.ndarray]:
        pose = np.column_stack([self.H[:, :3, 3], [se3.rotation_vector(R) for R in self.H[:, :3, :3]]])
        cols = {"t": self.t, **dict(zip(POSE_NAMES, pose.T, strict=True)),
                **dict(zip(ZETA_NAMES, self.zeta.T, strict=True)), **dict(zip(TWIST_NAMES, self.twist.T, strict=True)),
                **dict(zip(COMMAND_NAMES, self.u.T, strict=True))}
        codes = {name: code for code, name in STATUS.items()}
        cols.update(status=np.array([codes[s] for s in self.status], float), in_view=self.in_view.astype(float))
        return cols


def pixel_camera(camera: se3.PinholeCamera, width_px: int) -> si.PixelCamera:
    """The rendered camera: a square frame of width_px pixels, the view its inscribed circle."""
    f_px = (width_px / 2) / np.tan(camera.half_angle)
    return si.PixelCamera(f_px, f_px, width_px / 2 - 0.5, width_px / 2 - 0.5, width_px, width_px)


def _numbers(a) -> str:
    return " ".join(f"{x:.9g}" for x in np.asarray(a).ravel())


def mass_and_inertia(ctrl: se3.SE3Controller, o: SE3RobotOptions) -> tuple[float, float]:
    """The ball's mass and (isotropic) moment of inertia."""
    mass = o.density * 4 / 3 * np.pi * ctrl.target.radius ** 3
    return mass, 0.4 * mass * ctrl.target.radius ** 2


def model_xml(ctrl: se3.SE3Controller, options: SE3RobotOptions | None = None, plant: str = "first-order") -> str:
    """The MJCF model of the painted sphere on a free body and the camera (the module's docstring)."""
    o = SE3RobotOptions() if options is None else options
    tgt = ctrl.target
    fovy = np.degrees(2 * ctrl.camera.half_angle)
    mass, inertia = mass_and_inertia(ctrl, o)
    assets, geoms = [], []
    colour = {"body": si.COLOURS["body"], **{k: si.COLOURS[k] for k in ("spot", "stripe", "back")}}
    for name, (vertices, faces) in si.meshes(tgt).items():
        assets.append(f'<mesh name="{name}" inertia="shell" vertex="{_numbers(vertices)}" '
                      f'face="{_numbers(faces.astype(int))}"/>')
        geoms.append(f'<geom type="mesh" mesh="{name}" rgba="{_numbers(colour[name])} 1" material="flat" '
                     'contype="0" conaffinity="0" mass="0"/>')
    gains = [mass / o.time_constant] * 3 + [inertia / o.time_constant] * 3
    if plant == "first-order":
        act = "\n".join(f'<velocity site="centre" refsite="camera" gear="{_numbers(np.eye(6)[i])}" kv="{k:.17g}" '
                        f'forcerange="-{o.force_limit:g} {o.force_limit:g}" forcelimited="true"/>'
                        for i, k in enumerate(gains))
    else:
        act = "\n".join(f'<motor site="centre" refsite="camera" gear="{_numbers(np.eye(6)[i])}" '
                        f'ctrlrange="-{o.force_limit:g} {o.force_limit:g}" ctrllimited="true"/>' for i in range(6))
    far = 20 * float(np.linalg.norm(ctrl.goal[:3, 3]))
    return f"""<mujoco model="navservo robot se3">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="{STEP}" gravity="0 0 0" integrator="implicitfast"/>
  <visual><global offwidth="{o.width_px}" offheight="{o.width_px}"/><quality offsamples="16"/>
    <map znear="{0.05 * tgt.radius:.9g}" zfar="{far:.9g}"/>
    <headlight ambient="1 1 1" diffuse="0 0 0" specular="0 0 0"/></visual>
  <asset>
    <material name="flat" specular="0" shininess="0"/>
    {chr(10).join(assets)}
  </asset>
  <worldbody>
    <camera name="eye" pos="0 0 0" xyaxes="1 0 0 0 -1 0" fovy="{fovy:.17g}"/>
    <site name="camera" pos="0 0 0"/>
    <body name="target">
      <freejoint name="free"/>
      <inertial pos="0 0 0" mass="{mass:.17g}" diaginertia="{inertia:.17g} {inertia:.17g} {inertia:.17g}"/>
      <site name="centre" pos="0 0 0"/>
      {chr(10).join(geoms)}
    </body>
  </worldbody>
  <actuator>
{act}
  </actuator>
</mujoco>"""


def _pose(mujoco, data) -> np.ndarray:
    H = np.eye(4)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, data.qpos[3:7])
    H[:3, :3], H[:3, 3] = R.reshape(3, 3), data.qpos[:3]
    return H


def _place(mujoco, model, H: np.ndarray):
    """MuJoCo's state at pose H, at rest."""
    data = mujoco.MjData(model)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(H[:3, :3]).ravel())
    data.qpos[:3], data.qpos[3:7] = H[:3, 3], q
    mujoco.mj_forward(model, data)
    return data


def image_error(zeta: np.ndarray, goal: np.ndarray, focal_px: float, focal_length: float) -> float:
    """The image error in pixels (``SE3RobotOptions.tolerance_px``'s measure): the centre's and the marked point's
    images, the outline's radius (f tan beta) and the tangent's turn at that radius; focal_px: the focal length in
    pixels, focal_length: in the model's image units."""
    px = focal_px / focal_length
    return float(max(px * np.abs(zeta[:2] - goal[:2]).max(), px * np.abs(zeta[3:5] - goal[3:5]).max(),
                     focal_px * abs(np.tan(zeta[2]) - np.tan(goal[2])),
                     focal_px * np.tan(goal[2]) * np.arccos(np.clip(zeta[5:] @ goal[5:], -1, 1))))


def run(ctrl: se3.SE3Controller, H0, *, plant: str = "first-order", options: SE3RobotOptions | None = None,
        damping: float | None = None) -> SE3RobotRun:
    """Servo the body in MuJoCo from pose H0 (in V, at rest) through rendered frames until the detected image is
    within ``tolerance_px`` of the goal image with the body at rest, or ``t_max``.  plant: "first-order" (velocity
    servos), or "second-order" (forces and torques; the law nf, without the options' speed limits; damping: the
    law's, default ``critical_damping``)."""
    if not isinstance(ctrl, se3.SE3Controller):
        raise _checks.ParameterError("controller", f"expected an SE3Controller, got {type(ctrl).__name__}")
    o = SE3RobotOptions() if options is None else options
    if not isinstance(o, SE3RobotOptions):
        raise _checks.ParameterError("options", f"expected SE3RobotOptions, got {type(o).__name__}")
    _checks.choice(plant, "plant", se3.PLANTS)
    second = plant == "second-order"
    if second and o.law != "nf":
        raise _checks.ParameterError("law", f"the second-order SE(3) servo runs nf, got {o.law!r}")
    if damping is not None and not second:
        raise _checks.ParameterError("damping", "applies to the second-order plant only")
    if damping is not None:
        _checks.positive_scalar(damping, "damping")
    P, single = se3.poses(H0, "H0")
    if not single:
        raise _checks.ParameterError("H0", "expected one pose (4, 4)")
    H0 = se3.homogeneous(P)[0]
    if not ctrl.visible(H0):
        raise _checks.ParameterError("H0", "outside the visible set V")
    mujoco = import_mujoco()
    camera = pixel_camera(ctrl.camera, o.width_px)
    to_model = ctrl.camera.focal_length / camera.fx              # pixels to the model's image units
    model = mujoco.MjModel.from_xml_string(model_xml(ctrl, o, plant))
    period = 1.0 / o.rate
    substeps = int(np.ceil(period / STEP))
    model.opt.timestep = period / substeps
    scale = np.array([to_model, to_model, 1.0, to_model, to_model, 1.0, 1.0])

    def read(image):
        zeta = si.detect(image, camera)
        return None if zeta is None else zeta * scale

    frames = int(np.floor(o.t_max * o.rate)) + 1
    every = max(1, round(o.rate / 5))                           # images kept at 5 a second, thinned at the end
    T: list[float] = []
    HS: list[np.ndarray] = []
    Z: list[np.ndarray] = []
    U: list[np.ndarray] = []
    W: list[np.ndarray] = []
    STAT: list[str] = []
    VIEW: list[bool] = []
    images: list[tuple[int, np.ndarray]] = []
    converged, err_px = False, np.inf
    with renderer(mujoco, model, o.width_px, o.width_px) as eye:
        data = _place(mujoco, model, ctrl.goal)
        eye.update_scene(data, camera="eye")
        goal_image = read(eye.render())
        if goal_image is None:
            raise _checks.ParameterError("goal", "the camera cannot detect the target at the goal (its spot or "
                                         "stripes too foreshortened): no goal image to teach")
        limits = (0.0, 0.0) if second else (o.vmax, o.wmax)
        servo = SE3ImageServo(ctrl, o.rate, law=o.law, plant=plant, vmax=limits[0], wmax=limits[1],
                              goal_image=goal_image, damping=damping)
        mass, inertia = mass_and_inertia(ctrl, o)
        data = _place(mujoco, model, H0)
        for k in range(frames):
            t = k * period
            eye.update_scene(data, camera="eye")
            image = eye.render()
            zeta = read(image)
            if k == 0 and zeta is None:
                raise _checks.ParameterError("H0", "the camera cannot detect the target at the start (its spot or "
                                             "both stripes hidden or foreshortened near the limb): no servo can "
                                             "start there")
            H = _pose(mujoco, data)
            moving = np.r_[data.qvel[:3], H[:3, :3] @ data.qvel[3:6]]      # (v, w) in the camera's frame
            u = servo.step(zeta, t, moving if second else None)
            T.append(t)
            HS.append(H)
            Z.append(np.full(7, np.nan) if zeta is None else zeta)
            U.append(u)
            W.append(moving)
            STAT.append(str(servo.status))
            VIEW.append(bool(ctrl.visible(H)))
            if k % every == 0:
                images.append((len(T) - 1, image.copy()))
            twist = np.r_[moving[:3] / ctrl.target.radius, moving[3:]]
            if zeta is not None:
                err_px = image_error(zeta, goal_image, camera.fx, ctrl.camera.focal_length)
                if err_px <= o.tolerance_px and np.abs(twist).max() <= 1e-3:
                    converged = True
                    break
            data.ctrl[:] = np.r_[mass * u[:3], inertia * u[3:]] if second else u
            for _ in range(substeps):
                mujoco.mj_step(model, data)
    if images[-1][0] != len(T) - 1:
        images.append((len(T) - 1, image.copy()))
    images = [images[i] for i in sorted(set(np.linspace(0, len(images) - 1, o.frames).astype(int).tolist()))]
    Hs = np.array(HS)
    return SE3RobotRun(t=np.array(T), H=Hs, zeta=np.array(Z), u=np.array(U), twist=np.array(W), status=STAT,
                       in_view=np.array(VIEW), converged=converged, pixel_error=err_px,
                       final_error=float(ctrl.error(Hs[-1])), goal_image=goal_image, tolerance_px=o.tolerance_px,
                       plant=plant, images=images)


def write(ctrl: se3.SE3Controller, result: SE3RobotRun, out) -> list:
    """robot.npz and robot.csv (the log) and robot.gif (the rendered view beside the 3-D path) in ``out``."""
    from pathlib import Path

    from .robot import write_log

    extra: dict[str, Any] = {"converged": np.array(result.converged), "goal_image": result.goal_image,
                             "final_error": np.array(result.final_error), "pixel_error": np.array(result.pixel_error),
                             "H": result.H, "plant": np.array(result.plant)}
    out = Path(out)
    return write_log(out, result.columns(), extra, lambda path: _animation(ctrl, result, path))


def _animation(ctrl: se3.SE3Controller, result: SE3RobotRun, path) -> None:
    """The rendered frames beside a 3-D view of the camera's view cone, the centre's path, the sphere with its
    marked point and tangent at the frame's pose, and the goal, one GIF frame per kept image."""
    import matplotlib.pyplot as plt

    from .plots import save_gif
    from .plots_se3 import camera_view

    cam, tgt = ctrl.camera, ctrl.target
    fig = plt.figure(figsize=(10, 5))
    view_ax = fig.add_subplot(1, 2, 1)
    ax = fig.add_subplot(1, 2, 2, projection="3d")
    first = result.images[0][1]
    width = first.shape[1]
    view = view_ax.imshow(first, extent=(-0.5, width - 0.5, width - 0.5, -0.5))
    centre = (width - 1) / 2
    a = np.linspace(0, 2 * np.pi, 240)
    view_ax.plot(centre + width / 2 * np.cos(a), centre + width / 2 * np.sin(a), color="0.5", lw=1,
                 label="the view's rim")
    px = (width / 2) / np.tan(cam.half_angle) / cam.focal_length      # pixels per model image unit
    seen = result.zeta[np.isfinite(result.zeta[:, 0])]
    if len(seen):                                # the frame cropped to where the target went, square
        reach = 1.3 * px * cam.focal_length * np.tan(seen[:, 2])[:, None]
        lo, hi = (centre + px * seen[:, :2] - reach).min(axis=0), (centre + px * seen[:, :2] + reach).max(axis=0)
        middle, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 0.05 * width)
        view_ax.set_xlim(middle[0] - half, middle[0] + half)
        view_ax.set_ylim(middle[1] + half, middle[1] - half)
        view_ax.plot(*(centre + px * seen[:, 3:5]).T, color="tab:orange", lw=0.8, label="marked point's path")
    goal = centre + px * result.goal_image[3:5]
    view_ax.plot(*goal, "+", color="tab:green", ms=12, mew=1.5, label="marked point at the goal")
    view_ax.set_title("camera view (MuJoCo), where the target went", fontsize=9)
    view_ax.set_xticks([])
    view_ax.set_yticks([])
    view_ax.legend(fontsize=7, loc="lower left")
    P = result.H[:, :3, 3]
    camera_view(ax, cam, 1.15 * float(max(P[:, 2].max(), ctrl.goal[2, 3])))
    ax.plot(P[:, 0], P[:, 2], P[:, 1], color="tab:blue", lw=1.2, label="the centre's path (MuJoCo)")
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 16), np.linspace(0, np.pi, 9))
    unit = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)])
    g = ctrl.goal[:3, 3]
    ax.plot_wireframe(g[0] + tgt.radius * unit[0], g[2] + tgt.radius * unit[2], g[1] + tgt.radius * unit[1],
                      color="tab:green", lw=0.6)
    ax.plot([], [], color="tab:green", label="goal")
    ball = [ax.plot_wireframe(*np.zeros((3, 2, 2)), color="tab:blue", lw=0.5)]
    point, = ax.plot([], [], [], "o", color="tab:orange", ms=4, label="marked point")
    tangent, = ax.plot([], [], [], color="tab:red", lw=1.5, label="tangent")
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    label = fig.suptitle("", fontsize=10)

    def frame(k):
        i, image = result.images[k]
        view.set_data(image)
        R, p = result.H[i, :3, :3], result.H[i, :3, 3]
        ball[0].remove()
        ball[0] = ax.plot_wireframe(p[0] + tgt.radius * unit[0], p[2] + tgt.radius * unit[2],
                                    p[1] + tgt.radius * unit[1], color="tab:blue", lw=0.5)
        m = p + tgt.radius * R @ np.asarray(tgt.point)
        e = m + 2 * tgt.radius * R @ np.asarray(tgt.tangent)
        point.set_data_3d([m[0]], [m[2]], [m[1]])
        tangent.set_data_3d([m[0], e[0]], [m[2], e[2]], [m[1], e[1]])
        label.set_text(f"t = {result.t[i]:.2f} s: servo status {result.status[i]}, pose error "
                       f"{ctrl.error(result.H[i]):.2g} (rad, sphere radii)")

    save_gif(fig, frame, len(result.images), path, dpi=70)
