"""TOML run configurations for `navservo simulate`, `navservo sweep` and `navservo compare`.

A configuration names the camera, the body (a polygon, or a single edge), the goal, the
start, the plant and the controller options; `examples/triangle.toml` is a documented
example.  Every key is checked before any work: an unknown key, a wrong type or a bad
value gets an error naming the key.  A configuration is a regular file of at most 1 MiB.
"""

from __future__ import annotations

import stat
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _checks, registry
from .controller import BLOWUPS, DEFAULT_K, METRICS, EdgeController
from .geometry import Camera, Edge
from .hybrid import HybridController, Polygon
from .options import Options
from .se3 import SE3Controller

NUM = (int, float)
#: The plants a configuration names, as text: registry.PLANTS, each quoted, joined by "or".
_PLANTS = " or ".join(f'"{name}"' for name in registry.PLANTS)
#: section -> key -> (accepted types, what it is)
SCHEMA: dict[str, dict[str, tuple[type | tuple[type, ...], str]]] = {
    "camera": {"focal_length": (NUM, "f > 0"), "half_angle": (NUM, "alpha in (0, pi/2), radians"),
               "world_in_camera": (list, "H0 as [theta, x, y]"),
               "focal_length_px": (NUM, "a real camera's focal length in pixels (with principal_point_px, width_px)"),
               "principal_point_px": (NUM, "its principal point in pixels"),
               "width_px": (NUM, "its row's width in pixels")},
    "body": {"polygon": (list, "counter-clockwise vertices [[x, y], ...] in the body frame"),
             "feature_fractions": (list, "[a, b, c] in (0, 1), or one triple per edge"),
             "features": (list, "single edge: [pi1, pi2, pi3]"),
             "frame": (list, "single edge: its frame [theta, x, y] in the body frame")},
    "goal": {"pose": (list, "goal configuration [theta, x, y]"),
             "facing_edge": (int, "polygon: put this edge head-on, its middle feature on the axis"),
             "distance": (NUM, "with facing_edge: distance along the optical axis"),
             "edge": (int, "polygon: the goal edge (default: facing_edge, else 0)")},
    "start": {"pose": (list, "start configuration [theta, x, y]"),
              "velocity": (list, "second order: initial velocity [theta', x', y']")},
    "plant": {"kind": (str, _PLANTS), "order": (str, "the same as kind (its older name)"),
              "damping": (NUM, "K_d > 0"),
              "rate": (NUM, "zero-order hold rate in Hz"), "vmax": (NUM, "velocity saturation"),
              "camera": (str, 'unicycle: "onboard" (default: the camera rides on the base) or "fixed"'),
              "mount": (list, "unicycle: [theta, x, y], the camera frame in the base frame (onboard) or the "
                              "body's frame in the base frame (fixed)"),
              "unicycle_law": (str, 'unicycle: "hybrid" (default, continuous control only) or "down" (the '
                                    'projected gradient alone)')},
    "controller": {"k": (NUM, "exponent k > 7/2"), "flow": (str, '"barrier" or "exact"'),
                   "margin": (NUM, "hybrid: domain margin, relative to 1 - phi at the subgoals"),
                   "tol": (NUM, "pose tolerance"),
                   "gain": (NUM, "scales the law"), "blowup": (str, "single edge: the blow-up beta"),
                   "metric": (str, '"image" (default) or "identity" (the paper\'s law)'),
                   "inertia": (NUM, "single edge, image metric: m > 0 (default: its rule)")},
    "compare": {"time_limit": (NUM, "seconds of each run (default: 50 times the fastest law's nominal median)"),
                "settle": (NUM, "seconds a sampled run must stay within tolerance (default 1)")},
    "robot": {"width_px": (int, "rendered frame width (pixels)"), "height_px": (int, "rendered frame height"),
              "thickness": (NUM, "the prism's height (m)"), "density": (NUM, "kg/m^3"),
              "joint_damping": (NUM, "of every joint"), "force_limit": (NUM, "of every motor"),
              "time_constant": (NUM, "first order: of the velocity servos (s)"), "t_max": (NUM, "time limit (s)"),
              "tolerance_px": (NUM, "converged: goal-edge features this close to the goal image"),
              "frames": (int, "frames of the animation"),
              "focal_error": (NUM, "the servo's model focal length over the true one (a wrong calibration)")},
    "sweep": {"n": (int, "number of random starts"), "seed": (int, "random seed"),
              "box": (list, "pose box [[theta, x, y] low, [theta, x, y] high]"),
              "thetas": (list, "theta of each domain-of-attraction slice"),
              "grid": (int, "points per axis of each slice")},
}


#: The longest configuration read (a configuration is a few hundred bytes; this refuses /dev/zero and the like).
MAX_BYTES = 1 << 20
#: The longest error message: a value echoed in it is cut to fit (a 2-million-element list is not echoed whole).
MAX_MESSAGE = 300


class ConfigError(ValueError):
    """A configuration error: names the key and the reason, on one line of at most MAX_MESSAGE characters."""

    def __init__(self, message: str):
        message = " ".join(str(message).splitlines())
        if len(message) > MAX_MESSAGE:
            message = message[:MAX_MESSAGE - 4] + " ..."
        super().__init__(message)


@dataclass
class Run:
    """What a configuration describes: a controller, a start and the simulator's options."""

    controller: EdgeController | HybridController
    q0: np.ndarray | None
    options: dict
    sweep: dict
    sections: list = field(default_factory=list)  # the sections the file gave


def check_types(cfg: dict, schema: dict = SCHEMA) -> None:
    """Every section and key of cfg known to schema (section -> key -> (types, what)), each value of its types."""
    for section, table in cfg.items():
        if section not in schema:
            raise ConfigError(f"[{section}]: unknown section (known: {', '.join(schema)})")
        if not isinstance(table, dict):
            raise ConfigError(f"{section}: expected a table")
        for key, value in table.items():
            if key not in schema[section]:
                raise ConfigError(f"{section}.{key}: unknown key (known: {', '.join(schema[section])})")
            types, what = schema[section][key]
            if isinstance(value, bool) or not isinstance(value, types):
                raise ConfigError(f"{section}.{key}: expected {what}, got {value!r}")


def _wrap(key: str, fn, *args, **kw):
    try:
        return fn(*args, **kw)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{key}: {exc}") from None


def read(path) -> dict:
    """The TOML table of a configuration file (errors name the problem; callers name the file)."""
    path = Path(path)
    try:
        if not stat.S_ISREG(path.stat().st_mode):        # a device or a pipe could be endless
            raise ConfigError("not a regular file (a configuration is a TOML file)")
        with path.open("rb") as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"cannot read: {exc.strerror}") from None
    if len(data) > MAX_BYTES:
        raise ConfigError(f"larger than {MAX_BYTES // 1024} KiB: not a configuration")
    try:
        return tomllib.loads(data.decode())
    except UnicodeDecodeError:
        raise ConfigError("not a text file (a configuration is TOML)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError("cannot parse: arrays or inline tables nested too deeply") from None


def load(path) -> Run:
    """Read and check a configuration; build the controller (this checks the goal is in view)."""
    return from_dict(read(path))


def from_dict(cfg: dict) -> Run:
    check_types(cfg)
    cam = _camera(cfg.get("camera", {}))
    body, goal, ctl = cfg.get("body", {}), cfg.get("goal", {}), dict(cfg.get("controller", {}))
    try:
        k = _checks.exponent(ctl.pop("k", DEFAULT_K))
    except _checks.ParameterError as exc:
        raise ConfigError(f"controller.k: {exc.reason}") from None
    # a key not given takes the default of what it configures (EdgeController, HybridController, Edge, Polygon,
    # Options): none is written here
    law = {"metric": _wrap("controller.metric", _metric, ctl.pop("metric"))} if "metric" in ctl else {}
    if "polygon" in body:
        if "features" in body or "frame" in body:
            raise ConfigError("body: give either polygon (with feature_fractions) or features (single edge)")
        poly = _wrap("body.polygon", Polygon, body["polygon"], **_given(body, "feature_fractions"))
        facing = goal.get("facing_edge")
        if "pose" in goal:
            pose = goal["pose"]
        elif facing is not None:
            pose = _wrap("goal.facing_edge", poly.facing_pose, facing, **_given(goal, "distance"))
        else:
            raise ConfigError("goal: give pose, or facing_edge (and distance)")
        if ctl.get("blowup") not in (None, "rational"):
            raise ConfigError("controller.blowup: the hybrid controller uses the default blow-up")
        ctl.pop("blowup", None)
        if "inertia" in ctl:
            raise ConfigError("controller.inertia: a single-edge key (each edge of a polygon uses its rule)")
        if "margin" in ctl and not 0 < ctl["margin"] < 1:
            raise ConfigError(f"controller.margin: must lie in (0, 1) (relative to 1 - phi at the subgoals), "
                              f"got {ctl['margin']}")
        goal_edge = goal.get("edge", facing)
        controller = _wrap("goal", HybridController, cam, poly, goal=pose, k=k, **law,
                           **({"goal_edge": goal_edge} if goal_edge is not None else {}),
                           **({"margin": ctl.pop("margin")} if "margin" in ctl else {}))
    else:
        if "feature_fractions" in body or "facing_edge" in goal:
            raise ConfigError("body: feature_fractions and goal.facing_edge need a polygon")
        edge = _wrap("body.features", Edge, **_given(body, "features", "frame"))
        if "margin" in ctl:
            raise ConfigError("controller.margin: a polygon's key (the hybrid's domain margin); a single edge has none")
        extra = {key: ctl.pop(key) for key in ("blowup", "inertia") if key in ctl}
        if "blowup" in extra:
            _wrap("controller.blowup", _checks.choice, extra["blowup"], "blowup", BLOWUPS)
        if "inertia" in extra:
            _wrap("controller.inertia", _checks.positive_scalar, extra["inertia"], "inertia")
        controller = _wrap("goal.pose", EdgeController, cam, edge, **_given(goal, "pose", as_="goal"), k=k, **law,
                           **extra)
    plant = cfg.get("plant", {})
    start = cfg.get("start", {})
    options = dict(ctl)
    if "kind" in plant and "order" in plant:
        raise ConfigError("plant.order: the older name of plant.kind; give one of them")
    kind = "plant.order" if "order" in plant else "plant.kind"
    order = plant.get("order", plant.get("kind", Options.plant))
    if order not in registry.PLANTS:
        raise ConfigError(f"{kind}: expected {_PLANTS}, got {order!r}")
    if isinstance(controller, HybridController):
        _wrap("plant.unicycle_law" if "unicycle_law" in plant else kind, controller.require_plant, order,
              plant.get("unicycle_law", Options.unicycle_law))
    if order in registry.SECOND_ORDER_PLANTS:
        options.update(plant=order, **_given(plant, "damping"))
    elif "damping" in plant:
        named = " or ".join(f'"{p}"' for p in registry.SECOND_ORDER_PLANTS)
        raise ConfigError(f"plant.damping: applies to the second-order plants only ({kind} = {named})")
    if order == "second-order" and "velocity" in start:
        options["qdot0"] = _wrap("start.velocity", _checks.vector, start["velocity"], "velocity", 3)
    elif "velocity" in start:
        raise ConfigError(f'start.velocity: applies to the second-order plant only ({kind} = "second-order"; '
                          'the second-order base starts at rest)')
    if order in registry.UNICYCLES:
        options.update(plant=order, **_given(plant, "camera", "mount", "unicycle_law"))
    elif "camera" in plant or "mount" in plant or "unicycle_law" in plant:
        key = next(f"plant.{k}" for k in ("camera", "mount", "unicycle_law") if k in plant)
        raise ConfigError(f'{key}: applies to the unicycle only ({kind} = "unicycle")')
    for key in ("rate", "vmax"):
        if key in plant:
            options[key] = plant[key]
    _check_options(options, plant)
    q0 = _wrap("start.pose", _check_start, controller, start["pose"]) if "pose" in start else None
    return Run(controller, q0, options, _check_sweep(cfg.get("sweep", {}), controller), sorted(cfg))


def _check_options(options: dict, plant: dict) -> None:
    """The run-time options, checked as ``Options`` checks them, each error naming its key."""
    for key, value in options.items():
        if key == "qdot0":
            continue
        section = "plant" if key in plant or key in ("plant", "damping") else "controller"
        given = {"plant": options.get("plant", Options.plant),
                 "unicycle_law": options.get("unicycle_law", Options.unicycle_law), key: value}
        _wrap(f"{section}.{key}", Options.make, **given)


def _check_sweep(sweep: dict, controller) -> dict:
    """The [sweep] table, checked: n >= 1 and grid >= 2 whole numbers, seed >= 0, a pose box in which some
    state is in view, thetas."""
    for key, least in (("n", 1), ("grid", 2), ("seed", 0)):
        if key in sweep:
            _wrap(f"sweep.{key}", _checks.whole, sweep[key], key, least)
    if "box" in sweep:
        lo, hi = _wrap("sweep.box", _checks.box, sweep["box"])
        probe = np.random.default_rng(0).uniform(lo, hi, size=(4096, 3))
        if not np.any(controller.in_view(probe)):
            raise ConfigError(f"sweep.box: no state of 4096 drawn from it is in view; choose a box that overlaps "
                              f"the visible set, got {sweep['box']!r}")
    if "thetas" in sweep:
        thetas = _wrap("sweep.thetas", _checks.real_array, sweep["thetas"], "thetas")
        if thetas.ndim != 1 or len(thetas) < 1 or not np.all(np.isfinite(thetas)):
            raise ConfigError(f"sweep.thetas: expected a list of finite angles, got {sweep['thetas']!r}")
    return sweep


#: The sections `navservo compare` reads: the problem (it runs its own starts, plants and perturbations),
#: and [compare], when its runs end.
PROBLEM_SECTIONS = ("camera", "body", "goal", "controller", "compare")


def load_problem(path) -> tuple[EdgeController, list[str]]:
    """The single-edge problem of a configuration (for `navservo compare`), and the sections it
    ignores; a polygon body is an error naming the key."""
    cfg = read(path)
    if isinstance(cfg.get("body"), dict) and "polygon" in cfg["body"]:
        raise ConfigError("body.polygon: the comparison runs a single edge; give body.features (and frame)")
    run = from_dict(cfg)
    assert isinstance(run.controller, EdgeController)
    return run.controller, [s for s in run.sections if s not in PROBLEM_SECTIONS]


def compare_unicycle(path) -> tuple[dict, list[str]]:
    """The unicycle's camera and mount of a configuration's [plant] (for `navservo compare --plant unicycle`):
    those it gives, checked as ``simulate`` checks them, on a unicycle plant only; and, if it gives any, the
    other [plant] keys the comparison ignores (its rate and limits, a plant other than the kinematic base)."""
    cfg = read(path)
    options = from_dict(cfg).options
    unicycle = {key: options[key] for key in ("camera", "mount") if key in options}
    plant = cfg.get("plant", {})     # its unicycle_law: the comparison runs its own laws
    named = {key: plant[key] == "unicycle" for key in ("kind", "order") if key in plant}
    ignored = [f"plant.{key}" for key in plant if key not in ("camera", "mount") and not named.get(key)]
    return unicycle, ignored if unicycle else []


def compare_limits(path) -> dict:
    """[compare] of a configuration, checked: ``compare.compare``'s time_limit and settle it gives."""
    from .compare import Limits

    table = read(path).get("compare", {})
    if "time_limit" in table:
        _wrap("compare.time_limit", Limits.of, table["time_limit"])
    if "settle" in table:
        _wrap("compare.settle", Limits.of, 1.0, table["settle"])
    return dict(table)


def load_polygon(path, purpose: str) -> tuple[Run, HybridController, dict]:
    """The polygon problem of a configuration (for `navservo compare-polygon` and `robot`): the run, its
    controller and its TOML table; a single-edge body is an error naming the key and ``purpose``."""
    cfg = read(path)
    run = from_dict(cfg)
    if not isinstance(run.controller, HybridController):
        raise ConfigError(f"body.polygon: {purpose} needs a polygon body")
    return run, run.controller, cfg


PIXEL_KEYS = ("focal_length_px", "principal_point_px", "width_px")


def _camera(table: dict) -> Camera:
    """The camera of a [camera] table: in model units, or a real camera's row in pixels."""
    pixels = [k for k in PIXEL_KEYS if k in table]
    if not pixels:
        return _wrap("camera", Camera, **table)
    if len(pixels) < len(PIXEL_KEYS):
        missing = ", ".join(k for k in PIXEL_KEYS if k not in table)
        raise ConfigError(f"camera.{pixels[0]}: a camera in pixels also needs {missing}")
    if "focal_length" in table or "half_angle" in table:
        raise ConfigError("camera: give focal_length and half_angle, or the pixel keys, not both")
    return _wrap("camera", Camera.from_pixels, *(table[k] for k in PIXEL_KEYS),
                 world_in_camera=table.get("world_in_camera", (0.0, 0.0, 0.0)))


def _given(table: dict, *keys: str, as_: str | None = None) -> dict:
    """The keys of a table that it gives (renamed to ``as_`` if one key), for a call whose defaults fill the rest."""
    return {(as_ or key): table[key] for key in keys if key in table}


def _metric(name):
    if name not in METRICS:
        raise ValueError(f"expected one of {', '.join(METRICS)}, got {name!r}")
    return name


def _check_start(controller, pose) -> np.ndarray:
    q0 = _checks.vector(pose, "pose", 3)
    if not controller.in_view(q0[None])[0]:
        raise ValueError("no edge is in view at the start")
    return q0


# ---- SE(3): a pinhole camera and a sphere target (navservo simulate, navservo compare-se3) ---------------------
#: An SE(3) configuration's sections and keys: (accepted types, what it is).
SE3_SCHEMA: dict[str, dict[str, tuple[type | tuple[type, ...], str]]] = {
    "camera": {"kind": (str, '"pinhole"'), "focal_length": (NUM, "f > 0"),
               "half_angle": (NUM, "alpha in (0, pi/2), radians")},
    "target": {"kind": (str, '"sphere"'), "radius": (NUM, "rho > 0"),
               "point": (list, "the marked point's unit normal [x, y, z] in the target frame"),
               "tangent": (list, "a unit tangent there [x, y, z], orthogonal to point")},
    "goal": {"position": (list, "the sphere's centre [x, y, z] in the camera frame"),
             "rotation": (list, "the target frame's rotation as an axis times its angle [x, y, z], radians")},
    "start": {"position": (list, "the start's centre [x, y, z] in the camera frame"),
              "rotation": (list, "its rotation, an axis times its angle [x, y, z] (default: the goal's)"),
              "twist": (list, "second order: the start's twist [v_x, v_y, v_z, w_x, w_y, w_z] in the camera frame")},
    "plant": {"kind": (str, '"first-order" or "second-order"'), "damping": (NUM, "second order: K_d > 0")},
    "controller": {"gain": (NUM, "the law's gain > 0"), "tol": (NUM, "pose tolerance (rad, sphere radii)")},
    "compare": {"time_limit": (NUM, "seconds of each run (default: 50 times the fastest nominal median)"),
                "vmax": (NUM, "the body's largest speed, m/s, every law's (0: none; default 1)"),
                "wmax": (NUM, "its largest turning rate, rad/s (0: none; default 1)")},
    "robot": {"width_px": (int, "the square rendered frame's side (pixels)"), "rate": (NUM, "frames a second"),
              "density": (NUM, "the ball's, kg/m^3"), "time_constant": (NUM, "of the velocity servos (s)"),
              "force_limit": (NUM, "of each servo (N, N m)"), "law": (str, "the image servo's law (nf, pbvs, ...)"),
              "vmax": (NUM, "the servo's largest speed, m/s (0: none)"),
              "wmax": (NUM, "its largest turning rate, rad/s (0: none)"), "t_max": (NUM, "time limit (s)"),
              "tolerance_px": (NUM, "converged: the image this close to the goal image (pixels)"),
              "frames": (int, "frames of the animation")},
}
#: The default SE(3) problem: a wide camera, the sphere 1 m ahead, its marked point facing the camera.
SE3_DEFAULT: dict[str, dict] = {"camera": {"kind": "pinhole", "focal_length": 600.0, "half_angle": 0.5},
                                "target": {"kind": "sphere", "radius": 0.1, "point": [0.0, 0.6, -0.8],
                                           "tangent": [1.0, 0.0, 0.0]},
                                "goal": {"position": [0.05, 0.02, 1.0], "rotation": [0.0, 0.2, 0.0]}}


@dataclass
class SE3Run:
    """What an SE(3) configuration describes: the controller, a start (or None), ``navservo.se3.simulate``'s
    options (qdot0 and damping on the second-order plant, tol) and the comparison's (time_limit)."""

    controller: SE3Controller
    H0: np.ndarray | None
    options: dict
    compare: dict
    robot: dict = field(default_factory=dict)     # the [robot] table, checked by navservo robot --se3


def is_se3(cfg: dict) -> bool:
    """Whether a configuration's table describes the SE(3) problem: a [target], or camera.kind = "pinhole"."""
    camera = cfg.get("camera")
    return "target" in cfg or (isinstance(camera, dict) and "kind" in camera)


def load_se3(path=None) -> SE3Run:
    """Read and check an SE(3) configuration (None: the default problem) and build its controller."""
    return se3_from_dict({} if path is None else read(path))


def _se3_pose(table: dict, section: str, rotation=None) -> np.ndarray:
    from . import se3

    H = np.eye(4)
    R = table.get("rotation", rotation)
    H[:3, :3] = R if isinstance(R, np.ndarray) else _wrap(
        f"{section}.rotation", lambda r: se3.rotation(_checks.vector(r, "rotation", 3)), R)
    H[:3, 3] = _wrap(f"{section}.position", _checks.vector, table["position"], "position", 3)
    return H


def se3_from_dict(given: dict) -> SE3Run:
    from . import se3

    check_types(given, SE3_SCHEMA)
    cfg = {k: dict(v) for k, v in SE3_DEFAULT.items()}
    for section, table in given.items():
        cfg.setdefault(section, {}).update(table)
    for section, kind in (("camera", "pinhole"), ("target", "sphere")):
        if cfg[section]["kind"] != kind:
            raise ConfigError(f"{section}.kind: the SE(3) problem needs {kind!r}, got {cfg[section]['kind']!r}")
    cam = _wrap("camera", se3.PinholeCamera, cfg["camera"]["focal_length"], cfg["camera"]["half_angle"])
    tgt = _wrap("target", se3.SphereTarget, cfg["target"]["radius"], tuple(cfg["target"]["point"]),
                tuple(cfg["target"]["tangent"]))
    goal = _se3_pose(cfg["goal"], "goal")
    if not se3.visible(cam, tgt, goal):
        raise ConfigError("goal: outside the visible set V (the sphere wholly in view, its marked point facing "
                          "the camera)")
    law = {"gain": cfg["controller"]["gain"]} if "gain" in cfg.get("controller", {}) else {}
    ctrl = _wrap("controller.gain" if law else "goal", se3.SE3Controller, cam, tgt, goal, **law)
    plant, start = cfg.get("plant", {}), cfg.get("start", {})
    order = plant.get("kind", "first-order")
    if order not in se3.PLANTS:
        raise ConfigError(f'plant.kind: expected "first-order" or "second-order", got {order!r}')
    options: dict = {"qdot0": np.zeros(6)} if order == "second-order" else {}
    if "tol" in cfg.get("controller", {}):
        options["tol"] = _wrap("controller.tol", _checks.positive_scalar, cfg["controller"]["tol"], "tol")
    for key, value in (("damping", plant.get("damping")), ("twist", start.get("twist"))):
        if value is not None and order != "second-order":
            section = "plant" if key == "damping" else "start"
            raise ConfigError(f'{section}.{key}: applies to the second-order plant only (plant.kind = '
                              '"second-order")')
    if "damping" in plant:
        options["damping"] = _wrap("plant.damping", _checks.positive_scalar, plant["damping"], "damping")
    if "twist" in start:
        options["qdot0"] = _wrap("start.twist", _checks.vector, start["twist"], "twist", 6)
    H0 = None
    if start:
        if "position" not in start:
            raise ConfigError("start.position: required with [start]")
        H0 = _se3_pose(start, "start", goal[:3, :3])
        if not se3.visible(cam, tgt, H0):
            raise ConfigError("start: outside the visible set V (the sphere wholly in view, its marked point "
                              "facing the camera)")
        _wrap("start.position", ctrl.phi, H0)            # refused where double cannot hold the law (far away)
    compare = {}
    if "time_limit" in cfg.get("compare", {}):
        compare["time_limit"] = _wrap("compare.time_limit", _checks.positive_scalar, cfg["compare"]["time_limit"],
                                      "time_limit")
    for key in ("vmax", "wmax"):
        if key in cfg.get("compare", {}):
            compare[key] = _wrap(f"compare.{key}", _checks.limit, cfg["compare"][key], key)
    return SE3Run(ctrl, H0, options, compare, dict(cfg.get("robot", {})))
