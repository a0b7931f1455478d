"""The image servo: a camera's frames in, the command to hold until the next frame out.

``ImageServo`` wraps the C servo of ``runtime/c/servo.h``, the same one the comparison's camera
loop runs and the one a C program links (``examples/servo_example.c``; a polygon's, the C polygon
servo ``nav_polygon_servo``: ``examples/polygon_example.c``), so Python and C give the same
commands bit for bit.
"""

from __future__ import annotations

import threading

import numpy as np

from . import _checks, _ext, registry, se3
from .hybrid import HybridController
from .options import MAX_SUBSTEPS, Options, plant_members
from .registry import IMAGE_SERVO_PLANTS as PLANTS
from .servo import Servo, require_servo

#: What ``ImageServo.status`` says after a step, by the C servo's status code (servo.h).
STATUS = dict(enumerate(registry.SERVO_STATUSES))
_ERRORS = {-1: "z: the measured feature coordinates must be finite",
           -2: "t: the timestamp must be finite and later than the last frame's",
           -3: "qdot: the second-order plant needs the finite velocity now",
           -4: "qdot, gain: the command would overflow double here (too large a velocity or gain)",
           -45: "qdot: the second-order SE(3) servo needs the finite twist now; the first-order one takes none"}
#: The latency in whole frames the servo can compensate (NAV_SERVO_MAX_DELAY of servo.h).
MAX_DELAY: int = _ext.SERVO_MAX_DELAY
_LAWS = {law.name: law for law in registry.LAWS}
#: The most edges of a polygon the image servo runs (NAV_POLYGON_MAX_EDGES of servo.h).
POLYGON_MAX_EDGES: int = _ext.POLYGON_MAX_EDGES


class ImageServo:
    """The navigation-function servo of ``controller`` run on camera frames at ``rate`` Hz (an SE3Controller's:
    ``SE3ImageServo``, below).

    Construct once; call ``step(z, t)`` once a frame with the frame's measured feature coordinates
    z (the model's image coordinates: ``camera.to_image(pixels)`` for a camera given in pixels) and
    its timestamp t in seconds; it returns the command to hold until the next frame (a velocity, a
    torque on the second-order plant, or a unicycle's (v, omega)).  ``reset()`` starts over.

    Parameters
    ----------
    controller : EdgeController or HybridController
        The law and its geometry.  For an edge z is a (3,) array; for a polygon (one servo per edge
        and the hybrid's supervisor) a sequence with one entry per edge, None for an edge not detected.
    rate : float
        Frames a second; the command is held for ``1 / rate``.
    delay : int
        The frames of known latency, compensated with the commands already sent (at most ``MAX_DELAY``).
    noise : float
        The image noise sigma the filter assumes (0: none).
    estimator : {"frame", "ekf"} or None
        "frame": the closed-form ``c^-1`` of each frame; "ekf": an iterated extended Kalman filter over
        frames.  None (default): "ekf" when ``noise > 0``.
    law : str
        "nf" (the controller's law, default) or any law of ``navservo.registry.LAWS`` ("ibvs-desired",
        "pbvs", ...), with the controller's gain where the law has none.
    plant : {"first-order", "second-order", "unicycle"}
        Velocity commands, torques (``step`` then needs the velocity ``qdot``), or a differential-drive
        base's (v, omega) (laws "nf": the hybrid, down the navigation function's gradient projected on the
        admissible directions and across its level sets to the goal's stable manifold, ``law_mode`` says which;
        "nf-down": the projected gradient alone, which stops short of the goal; the "Unicycle" page says what
        each guarantees; "ibvs-current" and "polar", the comparison's baselines).  A polygon's edges run
        "nf-down" for "nf": the hybrid's switching is one edge's.
    camera, mount
        The unicycle's camera ("onboard" or "fixed") and mount (theta, x, y), as ``simulate``'s.
    damping : float or None
        The second-order damping ``K_d``; default the law's.
    vmax : float or None
        A limit on ``|u|`` (first order: same direction; second order: the damping torque first, the
        drive within what is left; the unicycle: on ``|(v, omega)|``, its units mixed).
    substeps : int
        The points of each period at which the held command is checked.

    Notes
    -----
    Each frame the servo estimates the pose now, brings a frame ``delay`` frames old to the present,
    and computes the law's command there.  A navigation-function law's command is then shortened
    until the model, holding it one period, predicts the body inside V at every one of ``substeps``
    points with phi (second order: the law's energy) not increased: with an exact model and no noise
    the body never leaves the view (``navservo verify``, claim 9).  With the filter, every sigma point
    of its estimate (±3 standard deviations) must stay inside too; where no shortening passes the
    servo stops ("uncertain") and, at rest, re-estimates from the frames taken at rest.  A polygon's
    supervisor (the C polygon servo's, ``nav_polygon_servo_step``) picks, from the pose estimated with
    the edges detected, among those edges, by the hybrid's rule (``HybridController.select``): while the
    acting edge is seen it switches only into the domain of an edge of higher priority, so noisy
    detections near a domain's boundary cannot make it switch back.  Second order the domains are in
    the held law's energy, (1 - phi) exp(-kinetic energy / gain).  Every edge's servo is told the
    command sent, so that its prediction follows the body.

    Bad frames have a defined outcome.  An edge not detected (None), or a z that is not an ordered
    triple inside the image: the command at the pose predicted from the last usable frame
    ("predicted"), or zero (braking torque, second order) before the first ("waiting").  z not finite
    or of the wrong shape, or t not later than the last frame's: ValueError, and the servo is as
    before the call.  Frames missed (t a whole number of periods later) count as periods the last
    command was held.  ``status`` names what the last step did (``STATUS``) and ``mode`` which edge
    acted.
    """

    def __new__(cls, controller=None, *args, **kw):
        if cls is ImageServo and isinstance(controller, se3.SE3Controller):
            return super().__new__(SE3ImageServo)
        return super().__new__(cls)

    def __init__(self, controller: Servo, rate: float, *, delay: int = 0, noise: float = 0.0,
                 estimator: str | None = None, law: str = "nf", plant: str = "first-order",
                 damping: float | None = None, vmax: float | None = None, substeps: int = Options.substeps,
                 camera: str = Options.camera, mount=Options.mount):
        controller = require_servo(controller)
        rate = _checks.positive_scalar(rate, "rate")
        delay = _checks.whole(delay, "delay", 0)
        if delay > MAX_DELAY:
            raise ValueError(f"delay: at most {MAX_DELAY} frames can be compensated, got {delay}")
        noise = _checks.finite_scalar(noise, "noise")
        if noise < 0:
            raise ValueError(f"noise: must be >= 0, got {noise}")
        estimator = ("ekf" if noise > 0 else "frame") if estimator is None else estimator
        _checks.choice(estimator, "estimator", registry.ESTIMATORS)
        _checks.choice(law, "law", tuple(_LAWS))
        _checks.choice(plant, "plant", PLANTS)
        plant_options = Options.make(plant=plant, camera=camera, mount=mount)   # camera, mount: the unicycle's
        if plant not in _LAWS[law].plants:
            drive = ", ".join(name for name, spec in _LAWS.items() if plant in spec.plants)
            raise ValueError(f"law: {law!r} does not drive the {plant} plant (its laws: {drive})")
        if isinstance(controller, HybridController):
            controller.require_plant(plant)
        palette = controller.palette
        spec = _LAWS[law]
        damping = spec.damping if damping is None else _checks.positive_scalar(damping, "damping")
        umax = 0.0 if vmax is None else _checks.positive_scalar(vmax, "vmax")
        substeps = _checks.whole(substeps, "substeps", 1, MAX_SUBSTEPS)
        self.controller, self.rate, self.delay, self.noise = controller, rate, delay, noise
        self.estimator, self.law, self.plant = estimator, law, plant
        self.period = 1.0 / rate
        if len(palette) > POLYGON_MAX_EDGES:
            raise ValueError(f"controller: the image servo runs polygons of at most {POLYGON_MAX_EDGES} edges "
                             f"(NAV_POLYGON_MAX_EDGES of servo.h), got {len(palette)}")
        servos, per_edge = [], []
        # a polygon's edges run the unicycle's projected gradient: the hybrid's switching is one edge's
        edge_law = "nf-down" if plant == "unicycle" and law == "nf" and isinstance(controller, HybridController) \
            else spec.name
        for edge_controller in palette:
            c = edge_controller.compiled
            options = dict(law=edge_law, estimator=estimator, plant=plant, metric=c.metric, inertia=float(c.inertia),
                           gain=float(edge_controller.sampled_gain(rate, plant) if spec.gain is None else spec.gain),
                           damping=float(damping), umax=float(umax), hold=float(self.period), delay=int(delay),
                           noise=float(noise), substeps=int(substeps), metric_scale=float(c.scale),
                           **plant_members(plant_options.camera, plant_options.mount))
            servos.append(_ext.ImageServo(
                c.function, options, c.geometry, c.goal_input, np.array(edge_controller.goal_image),
                np.array(edge_controller.goal)))
            per_edge.append(options)
        if isinstance(controller, HybridController):
            graph = (controller.goal_edge, controller.level.tolist(), np.array(controller.thresholds))
        else:
            graph = (0, [0], np.zeros(1))
        self._servo = _ext.PolygonServo(servos, *graph)     # one edge: its servo alone, never supervised
        self._u = np.zeros(3)
        self._lock = threading.Lock()
        self._t: float | None = None
        self.status: str | None = None
        self.mode = int(self._servo.mode)
        #: The C servo's options by name (its nav_servo_options, registry.SERVO_OPTIONS), of the goal edge's servo.
        self.options = per_edge[self.mode]

    def _frames(self, z) -> list:
        """z as one checked (3,) array or None per edge."""
        n = len(self.controller.palette)
        if n == 1:
            entries = [z]
        else:
            if isinstance(z, np.ndarray) or not hasattr(z, "__len__") or len(z) != n:
                raise ValueError(f"z: expected a sequence of {n} entries (one per edge, None if not detected)")
            entries = list(z)
        return [None if e is None else np.ascontiguousarray(_checks.vector(e, "z" if n == 1 else f"z[{i}]", 3))
                for i, e in enumerate(entries)]

    def step(self, z, t: float, qdot=None) -> np.ndarray:
        """The command to hold from the frame with measured image z (or None) taken at t.

        Parameters
        ----------
        z : (3,) array_like or None, or a sequence of them (a polygon: one per edge)
            The frame's feature coordinates in the model's image units.
        t : float
            The frame's timestamp in seconds, later than the last frame's.
        qdot : (3,) array_like, optional
            The velocity now (second-order plant only).

        Returns
        -------
        u : (3,) ndarray, or (2,) for the unicycle: (v, omega)
            The command to hold until the next frame.  A frame refused (ValueError) leaves the servo
            as it was; steps from several threads run one at a time.
        """
        with self._lock:
            frames = self._frames(z)
            t = _checks.finite_scalar(t, "t")
            if self._t is not None and not t > self._t:
                raise ValueError(f"t: the timestamp must be later than the last frame's ({self._t!r}), got {t!r}")
            if self.plant == "second-order":
                if qdot is None:
                    raise ValueError("qdot: the second-order plant needs the velocity now")
                qdot = np.ascontiguousarray(_checks.vector(qdot, "qdot", 3))
            elif qdot is not None:
                raise ValueError("qdot: only the second-order plant takes a velocity")
            u = np.empty(3)
            code = self._servo.step(frames, t, qdot, u)     # the C polygon servo: every edge, then the supervisor
            if code < 0:                       # checked above: cannot happen but for a servo's own reasons
                raise ValueError(_ERRORS.get(code, f"the servo refused the frame (code {code})"))
            self._t, self.mode, self.status, self._u = t, int(self._servo.mode), STATUS[code], u
            return u[:registry.PLANT_INPUTS[self.plant]].copy()

    def reset(self) -> None:
        """Start over: no frame seen, no command held."""
        with self._lock:
            self._servo.reset()
            self._t = None
            self.status = None
            self.mode = int(self._servo.mode)

    def __copy__(self) -> ImageServo:
        """An independent servo in the same state (the controller, which does not change, is shared)."""
        with self._lock:
            new = object.__new__(type(self))
            new.__dict__.update(self.__dict__)
            new._servo = self._servo.copy()
            new._u, new.options, new._lock = self._u.copy(), dict(self.options), threading.Lock()
        return new

    def __deepcopy__(self, memo) -> ImageServo:
        return self.__copy__()

    @property
    def pose(self) -> np.ndarray | None:
        """The servo's estimate of the pose now (after the last step), or None before a usable frame."""
        out = np.empty(3)
        return out if self._servo.pose(out) else None

    @property
    def covariance(self) -> np.ndarray | None:
        """The filter's covariance (3, 3) of ``pose`` (estimator "ekf"), or None."""
        out = np.empty(9)
        return out.reshape(3, 3) if self._servo.covariance(out) else None

    @property
    def watch_boosts(self) -> int:
        """How often the watch stiffened the nf image law since the last reset (doubled the second-order damping
        or the first-order metric's inertia): where its certificate, measured from the camera's image, rose or
        stopped falling, which it does not on an exact model without noise (C: nav_servo_watch)."""
        return int(self._servo.boosts)

    @property
    def watch_halvings(self) -> int:
        """How many halvings of the sampled first-order nf image law's command stand: the watch halves it where
        the command reversed, growing, with the measured certificate rising, three frames in a row (a loop too
        fast for a wrong model), and undoes one after 30 calm frames; never on an exact model without noise."""
        return int(self._servo.halvings)

    @property
    def frames(self) -> int:
        """Frames stepped since the last reset."""
        return int(self._servo.frames)

    @property
    def law_mode(self) -> str:
        """The unicycle's nf mode for the next frame, of ``registry.UNICYCLE_MODES``: "down" the projected gradient,
        or "across" a level set of phi toward the goal's stable manifold; "down" for every other law and plant
        (C: nav_servo_law_mode)."""
        return registry.UNICYCLE_MODES[int(self._servo.law_mode)]

    def __repr__(self) -> str:
        return (f"ImageServo(law={self.law!r}, rate={self.rate:g}, delay={self.delay}, noise={self.noise:g}, "
                f"estimator={self.estimator!r}, plant={self.plant!r}, edges={len(self.controller.palette)})")


class SE3ImageServo(ImageServo):
    """The SE(3) servo of an ``SE3Controller`` on camera frames at ``rate`` Hz: ``ImageServo(se3_controller, rate,
    ...)`` makes one.  The C servo ``nav_se3_servo`` (servo.h; ``examples/se3_example.c``), bit for bit.

    ``step(zeta, t)`` takes a frame's features zeta (7,) as ``nv.sense(camera, target, H)`` gives them (or None: not
    detected) and its timestamp, and returns the twist (v, w) (6,) to hold until the next frame.  Each frame the
    servo reads the pose (estimator "frame"), or the pose filter's (``se3.PoseFilter``'s, "ekf", the default when
    noise > 0), brings a frame ``delay`` periods old to the present along the twists held since, computes the law's
    twist there, scales it down whole to ``vmax`` (m/s) and ``wmax`` (rad/s) (0: none) and, for a navigation
    function's law, halves it until the model predicts the body in V at each of ``substeps`` points of the period
    with phi not increased.  Its statuses are the planar servo's (``STATUS``): the twist of this frame; predicted (no
    usable frame: the twist at the pose predicted from the last); waiting (none yet: zero); uncertain (the filter's
    estimate is outside V: zero, while frames bring it back); singular (the law is undefined at the estimate, IBVS's
    matrix singular: zero).

    Second order (``plant="second-order"``), ``step(zeta, t, qdot)`` also takes the body's twist (v, w) now and
    returns the twist's rate to hold: the rate of ``SE3Controller.tau`` (``damping``, default
    ``critical_damping``), blended toward the stop -qdot / period until the model predicts the body in V at each
    substep, its energy not risen at the period's end, and able to brake in V from there (the stop itself,
    uncertified, where no blend is).  Where the first-order servo returns zero, it returns the stop.
    Each step counts as one period.  law: one of ``registry.SE3_LAWS`` (the controller's gain for "nf", 1 for the
    others; second order "nf" only, without speed limits).  goal_image: the features the camera showed at the goal
    (taught by showing; default: what the controller's camera shows at its goal pose).
    """

    def __init__(self, controller: se3.SE3Controller, rate: float, *, delay: int = 0, noise: float = 0.0,
                 estimator: str | None = None, law: str = "nf", plant: str = "first-order", vmax: float = 0.0,
                 wmax: float = 0.0, substeps: int = 10, goal_image=None, damping: float | None = None):
        if not isinstance(controller, se3.SE3Controller):
            raise _checks.ParameterError("controller", f"expected an SE3Controller, got {type(controller).__name__}")
        rate = _checks.positive_scalar(rate, "rate")
        if not np.isfinite(1 / rate):
            raise _checks.ParameterError("rate", f"a period 1 / rate of {1 / rate} s is not a number double holds")
        delay = _checks.whole(delay, "delay", 0)
        if delay > MAX_DELAY:
            raise _checks.ParameterError("delay", f"at most {MAX_DELAY} frames can be compensated, got {delay}")
        noise = _checks.limit(noise, "noise")
        estimator = ("ekf" if noise > 0 else "frame") if estimator is None else estimator
        _checks.choice(estimator, "estimator", registry.ESTIMATORS)
        if estimator == "ekf" and noise == 0:
            raise _checks.ParameterError("noise", "the filter needs the image noise sigma it assumes (> 0)")
        _checks.choice(law, "law", registry.SE3_LAWS)
        _checks.choice(plant, "plant", se3.PLANTS)
        vmax, wmax = _checks.limit(vmax, "vmax"), _checks.limit(wmax, "wmax")
        if plant == "second-order":
            if law != "nf":
                raise _checks.ParameterError("law", f"the second-order SE(3) servo runs nf (SE3Controller.tau), got "
                                             f"{law!r}")
            for name, value in (("vmax", vmax), ("wmax", wmax)):
                if value:
                    raise _checks.ParameterError(name, "the second-order servo commands the twist's rate: no speed "
                                                 f"limit (0), got {value:g}")
            damping = controller.critical_damping if damping is None else _checks.positive_scalar(damping, "damping")
        elif damping is not None:
            raise _checks.ParameterError("damping", "applies to the second-order plant only")
        substeps = _checks.whole(substeps, "substeps", 1, MAX_SUBSTEPS)
        self.controller = controller      # type: ignore[assignment]  # an SE3Controller, not a planar Servo
        self.rate, self.delay, self.noise = rate, delay, noise
        self.estimator, self.law, self.plant, self.vmax, self.wmax = estimator, law, plant, vmax, wmax
        self.period = 1.0 / rate
        if goal_image is None:
            goal_image = se3.sense(controller.camera, controller.target, controller.goal)
        goal_image = np.ascontiguousarray(_checks.vector(goal_image, "goal_image", 7))
        if not np.isfinite(se3.model_from_image(controller.camera, controller.target, goal_image[None])).all():
            raise _checks.ParameterError("goal_image", "not the image of a pose in V")
        gain = controller.gain if law == "nf" else 1.0
        self.damping = damping
        self._se3 = _ext.SE3Servo(np.ascontiguousarray(controller._target), goal_image, law, estimator, float(gain),
                                    rate, delay, noise, vmax, wmax, substeps, plant, float(damping or 0.0))
        self._lock = threading.Lock()
        self._t: float | None = None
        self.status: str | None = None
        self.mode = 0

    def step(self, zeta, t: float, qdot=None) -> np.ndarray:
        """The command (6,) to hold from the frame with features zeta (7,) (or None) taken at t: the twist, or second
        order (qdot: the body's twist (v, w) now) its rate."""
        with self._lock:
            if (qdot is None) != (self.plant == "first-order"):
                raise _checks.ParameterError("qdot", "the second-order servo needs the body's twist (v, w) now"
                                             if qdot is None else "the first-order servo takes no twist")
            if qdot is not None:
                qdot = np.ascontiguousarray(_checks.vector(qdot, "qdot", 6))
            if zeta is not None:
                zeta = se3.frame(zeta)
                if not np.isfinite(zeta).all():
                    raise _checks.ParameterError("zeta", "must be finite (None: not detected)")
            t = _checks.finite_scalar(t, "t")
            if self._t is not None and not t > self._t:
                raise _checks.ParameterError("t", f"the timestamp must be later than the last frame's ({self._t!r}), "
                                             f"got {t!r}")
            u = np.empty(6)
            code = self._se3.step(zeta, t, qdot, u)
            if code < 0:
                raise ValueError(_ERRORS.get(code, f"the servo refused the frame (code {code})"))
            self._t, self.status = t, STATUS[code]
            return u

    def reset(self) -> None:
        """Start over: no frame seen, no twist held."""
        with self._lock:
            self._se3.reset()
            self._t, self.status = None, None

    def __copy__(self) -> SE3ImageServo:
        with self._lock:
            new = object.__new__(type(self))
            new.__dict__.update(self.__dict__)
            new._se3, new._lock = self._se3.copy(), threading.Lock()
        return new

    @property
    def pose(self) -> np.ndarray | None:
        """The servo's estimate of the pose now (4, 4), or None before a usable frame."""
        out = np.empty(12)
        return se3.homogeneous(out[None])[0] if self._se3.pose(out) else None

    @property
    def covariance(self) -> np.ndarray | None:
        """Not exposed by the SE(3) servo (its filter's is in C; se3.PoseFilter gives one's): None."""
        return None

    @property
    def frames(self) -> int:
        """Frames stepped since the last reset."""
        return int(self._se3.frames)

    @property
    def watch_boosts(self) -> int:
        """The SE(3) servo has no watch: 0."""
        return 0

    @property
    def watch_halvings(self) -> int:
        """The SE(3) servo has no watch: 0."""
        return 0

    def __repr__(self) -> str:
        return (f"ImageServo(SE3Controller, law={self.law!r}, rate={self.rate:g}, delay={self.delay}, "
                f"noise={self.noise:g}, estimator={self.estimator!r}, vmax={self.vmax:g}, wmax={self.wmax:g})")
