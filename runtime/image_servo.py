"""The image servo: a camera's frames in, the command to hold until the next frame out.

``ImageServo`` wraps the C servo of ``runtime/c/servo.h``, the same one the comparison's camera
loop runs and the one a C program links (``examples/servo_example.c``), so Python and C give the
same commands bit for bit.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from . import _checks, _ext, registry
from .options import MAX_SUBSTEPS, PLANTS, Options
from .servo import Servo, require_servo

#: What ``ImageServo.status`` says after a step, by the C servo's status code (servo.h).
STATUS = dict(enumerate(registry.SERVO_STATUSES))
_ERRORS = {-1: "z: the measured feature coordinates must be finite",
           -2: "t: the timestamp must be finite and later than the last frame's",
           -3: "qdot: the second-order plant needs the finite velocity now",
           -4: "qdot, gain: the command would overflow double here (too large a velocity or gain)"}
#: The latency in whole frames the servo can compensate (NAV_SERVO_MAX_DELAY of servo.h).
MAX_DELAY: int = _ext.SERVO_MAX_DELAY
_LAWS = {law.name: law for law in registry.LAWS}
#: The held second-order law's energy is the log barrier plus the kinetic energy (runtime/c/servo.c).
_HELD_SECOND_ORDER = Options(plant="second-order", flow="barrier")


class ImageServo:
    """The navigation-function servo of ``controller`` run on camera frames at ``rate`` Hz.

    controller: an EdgeController, or a HybridController (a polygon: one servo per edge and the
    hybrid's supervisor).  Construct once; call ``step(z, t)`` once a frame with the frame's
    measured feature coordinates z (the model's image coordinates: ``camera.to_image(pixels)``
    for a camera given in pixels) and its timestamp t in seconds; it returns the command to hold
    until the next frame (a velocity, or a torque on the second-order plant).  For an edge z is a
    (3,) array; for a polygon a sequence with one entry per edge, None for an edge not detected.
    ``reset()`` starts over.

    Each frame the servo estimates the pose now from z (``estimator``: "frame", the closed-form
    c^-1 of this frame, or "ekf", an iterated extended Kalman filter over frames that assumes image
    noise sigma = ``noise``; default "ekf" when noise > 0), brings a frame ``delay`` frames old to
    the present with the commands already sent, and computes the law's command there.  A
    navigation-function law's command is then shortened until the model, holding it one period,
    predicts the body inside the visible set at every one of ``substeps`` points with phi (or,
    second order, the law's energy) not increased: with an exact model and no noise the body never
    leaves the view and phi decreases from frame to frame (``navservo verify``, claim 9).  With the
    filter, every sigma point of its estimate (+-3 standard deviations) must stay inside too; where
    no shortening passes, the servo stops ("uncertain") and, at rest, re-estimates from the mean of
    the frames taken at rest until one does.  A polygon's
    supervisor picks, from the pose estimated with the edges detected, the highest-priority
    controller whose domain holds it (``HybridController.select``) among the edges detected; every
    edge's servo is told the command sent, so that its prediction follows the body.

    law: "nf" (the controller's law, default) or any law of ``navservo.registry.LAWS``
    ("ibvs-desired", "pbvs", ...), with the controller's gain where the law has none;
    plant: "first-order" (velocity commands) or "second-order" (torques; ``step`` then
    needs the velocity qdot, and damping K_d defaults to the law's); vmax: limit |u| (first order:
    same direction; second order: the damping torque first, the drive within what is left).

    Bad frames have a defined outcome.  An edge not detected (None), or a z that is not an ordered
    triple inside the image: the command at the pose predicted from the last usable frame
    ("predicted"), or zero (braking torque, second order) before the first ("waiting").  z not
    finite or of the wrong shape, or t not later than the last frame's: ValueError, and the servo
    is as before the call.  Frames missed (t a whole number of periods later) count as periods the
    last command was held.  ``status`` names what the last step did and ``mode`` which edge acted.
    """

    def __init__(self, controller: Servo, rate: float, *, delay: int = 0, noise: float = 0.0,
                 estimator: str | None = None, law: str = "nf", plant: str = "first-order",
                 damping: float | None = None, vmax: float | None = None, substeps: int = Options.substeps):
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
        palette = controller.palette
        spec = _LAWS[law]
        damping = spec.damping if damping is None else _checks.positive_scalar(damping, "damping")
        umax = 0.0 if vmax is None else _checks.positive_scalar(vmax, "vmax")
        substeps = _checks.whole(substeps, "substeps", 1, MAX_SUBSTEPS)
        self.controller, self.rate, self.delay, self.noise = controller, rate, delay, noise
        self.estimator, self.law, self.plant = estimator, law, plant
        self.period = 1.0 / rate
        self._servos, per_edge = [], []
        for edge_controller in palette:
            c = edge_controller.compiled
            options = dict.fromkeys(registry.COMPARE_OPTIONS, 0.0)
            options.update(law=registry.LAWS.index(spec), estimator=registry.ESTIMATORS.index(estimator),
                           plant=PLANTS.index(plant), metric=registry.METRICS.index(c.metric), inertia=c.inertia,
                           gain=edge_controller.sampled_gain(rate, plant) if spec.gain is None else spec.gain,
                           damping=damping, umax=umax,
                           hold=self.period, delay=delay, noise=noise, substeps=substeps, scale=c.scale,
                           metric_scale=c.scale)
            self._servos.append(_ext.ImageServo(
                c.function, c.geometry, c.goal_input, np.array(edge_controller.goal_image),
                np.array(edge_controller.goal), np.array([float(options[k]) for k in registry.COMPARE_OPTIONS])))
            per_edge.append(options)
        self._u = np.zeros(3)
        self._lock = threading.Lock()
        self._t: float | None = None
        self.status: str | None = None
        self.mode = int(controller.select(controller.goal))
        #: The C servo's options by name (registry.COMPARE_OPTIONS), of the goal edge's servo.
        self.options = per_edge[self.mode]

    def _frames(self, z) -> list:
        """z as one checked (3,) array or None per edge."""
        n = len(self._servos)
        if n == 1:
            entries = [z]
        else:
            if isinstance(z, np.ndarray) or not hasattr(z, "__len__") or len(z) != n:
                raise ValueError(f"z: expected a sequence of {n} entries (one per edge, None if not detected)")
            entries = list(z)
        return [None if e is None else np.ascontiguousarray(_checks.vector(e, "z" if n == 1 else f"z[{i}]", 3))
                for i, e in enumerate(entries)]

    def step(self, z, t: float, qdot=None) -> np.ndarray:
        """The command to hold from the frame with measured image z (or None) taken at t.  A frame
        refused (an error) leaves the servo as it was; steps from several threads run one at a time."""
        with self._lock:
            saved = [servo.copy() for servo in self._servos]
            try:
                return self._step(z, t, qdot)
            except BaseException:
                for servo, state in zip(self._servos, saved, strict=True):
                    servo.assign(state)
                raise

    def _step(self, z, t: float, qdot) -> np.ndarray:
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
        commands, codes = [], []
        for servo, frame in zip(self._servos, frames, strict=True):
            u = np.empty(3)
            code = servo.step(frame, t, qdot, u)
            if code < 0:                       # checked above: cannot happen but for a servo's own reasons
                raise ValueError(_ERRORS.get(code, f"the servo refused the frame (code {code})"))
            commands.append(u)
            codes.append(code)
        mode = self.mode
        if len(self._servos) > 1:
            mode = self._supervise(codes, qdot)
            for servo in self._servos:
                servo.hold(commands[mode])
        self._t, self.mode, self.status, self._u = t, mode, STATUS[codes[mode]], commands[mode]
        return self._u.copy()

    def _supervise(self, codes: list[int], qdot) -> int:
        """The edge that acts: the supervisor's choice at the pose estimated from the edges whose frame
        was usable (the active edge's first), among those edges; else the active one goes on.  While
        the active edge is seen, the servo switches only into the domain of an edge of higher
        priority (as the simulator does), so noisy or quantised detections near a domain's boundary
        cannot make it switch back.  Second order, the domains are in the held law's energy (the log
        barrier plus the kinetic energy)."""
        seen = [i for i, c in enumerate(codes) if STATUS[c] == "ok"]
        if not seen:
            return self.mode
        source = self.mode if self.mode in seen else seen[0]
        q = np.empty(3)
        self._servos[source].pose(q)
        margins = np.full((1, len(codes)), np.nan)
        velocity = None if qdot is None else qdot[None, :]
        margins[0, seen] = np.asarray(self.controller.margins(q, velocity, _HELD_SECOND_ORDER))[0, seen]
        if not np.any(np.isfinite(margins)):
            return source
        choice = int(self.controller.select(q, margins))
        if self.mode in seen and choice != self.mode:
            hybrid: Any = self.controller                     # a polygon's servo is a HybridController's
            level, threshold = hybrid.level, hybrid.thresholds
            if not (level[choice] < level[self.mode] and margins[0, choice] >= threshold[choice]):
                return self.mode
        return choice

    def reset(self) -> None:
        """Start over: no frame seen, no command held."""
        with self._lock:
            for servo in self._servos:
                servo.reset()
            self._t = None
            self.status = None
            self.mode = int(self.controller.select(self.controller.goal))

    def __copy__(self) -> ImageServo:
        """An independent servo in the same state (the controller, which does not change, is shared)."""
        with self._lock:
            new = object.__new__(type(self))
            new.__dict__.update(self.__dict__)
            new._servos = [servo.copy() for servo in self._servos]
            new._u, new.options, new._lock = self._u.copy(), dict(self.options), threading.Lock()
        return new

    def __deepcopy__(self, memo) -> ImageServo:
        return self.__copy__()

    @property
    def pose(self) -> np.ndarray | None:
        """The servo's estimate of the pose now (after the last step), or None before a usable frame."""
        out = np.empty(3)
        return out if self._servos[self.mode].pose(out) else None

    @property
    def covariance(self) -> np.ndarray | None:
        """The filter's covariance (3, 3) of ``pose`` (estimator "ekf"), or None."""
        out = np.empty(9)
        return out.reshape(3, 3) if self._servos[self.mode].covariance(out) else None

    @property
    def frames(self) -> int:
        """Frames stepped since the last reset."""
        return int(self._servos[0].frames)

    def __repr__(self) -> str:
        return (f"ImageServo(law={self.law!r}, rate={self.rate:g}, delay={self.delay}, noise={self.noise:g}, "
                f"estimator={self.estimator!r}, plant={self.plant!r}, edges={len(self._servos)})")
