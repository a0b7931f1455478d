"""The image servo: a camera's frames in, the command to hold until the next frame out.

``ImageServo`` wraps the C servo of ``runtime/c/servo.h``, the same one the comparison's camera
loop runs and the one a C program links (``examples/servo_example.c``), so Python and C give the
same commands bit for bit.
"""

from __future__ import annotations

import numpy as np

from . import _checks, _ext, registry
from .controller import EdgeController
from .options import PLANTS, Options

#: What ``ImageServo.status`` says after a step, by the C servo's status code (servo.h).
STATUS = {0: "ok", 1: "predicted", 2: "waiting", 3: "singular"}
_ERRORS = {-1: "z: the measured feature coordinates must be finite",
           -2: "t: the timestamp must be finite and later than the last frame's",
           -3: "qdot: the second-order plant needs the finite velocity now"}
#: The latency in whole frames the servo can compensate (NAV_SERVO_MAX_DELAY).
MAX_DELAY = 8
_LAWS = {law.name: law for law in registry.LAWS}


class ImageServo:
    """The navigation-function servo of ``controller`` run on camera frames at ``rate`` Hz.

    Construct once; call ``step(z, t)`` once a frame with the frame's measured feature
    coordinates z (the model's image coordinates: ``camera.to_image(pixels)`` for a camera
    given in pixels) and its timestamp t in seconds; it returns the command to hold until the
    next frame (a velocity, or a torque on the second-order plant).  ``reset()`` starts over.

    Each frame the servo estimates the pose now from z (``estimator``: "frame", the closed-form
    c^-1 of this frame, or "ekf", an extended Kalman filter over frames that assumes image noise
    sigma = ``noise``; default "ekf" when noise > 0), brings a frame ``delay`` frames old to the
    present with the commands already sent, and computes the law's command there.  A
    navigation-function law's command is then shortened until the model, holding it one period,
    predicts the body inside the visible set at every one of ``substeps`` points with phi (or, second
    order, the law's energy) not increased: with an exact model and no noise the body never
    leaves the view and phi decreases from frame to frame.

    law: "nf" (the controller's law, default) or any law of ``navservo.registry.LAWS``
    ("ibvs-desired", "pbvs", ...), with the controller's gain where the law has none;
    plant: "first-order" (velocity commands) or "second-order" (torques; ``step`` then needs the
    velocity qdot, and damping K_d defaults to the law's); vmax: limit |u| (same direction).

    Bad frames have a defined outcome.  z None (edge not detected), or not an ordered triple
    inside the image: the command at the pose predicted from the last usable frame ("predicted"),
    or zero, braking torque second order, before the first ("waiting").  z not finite, or t not
    later than the last frame's: ValueError, and the servo is as before the call.  Frames
    missed (t a whole number of periods later) count as periods the last command was held.
    ``status`` names what the last step did.
    """

    def __init__(self, controller: EdgeController, rate: float, *, delay: int = 0, noise: float = 0.0,
                 estimator: str | None = None, law: str = "nf", plant: str = "first-order",
                 damping: float | None = None, vmax: float | None = None, substeps: int = Options.substeps):
        if not isinstance(controller, EdgeController):
            raise ValueError(f"controller: expected a navservo.EdgeController, got {type(controller).__name__}")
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
        spec = _LAWS[law]
        damping = spec.damping if damping is None else _checks.positive_scalar(damping, "damping")
        umax = 0.0 if vmax is None else _checks.positive_scalar(vmax, "vmax")
        substeps = _checks.whole(substeps, "substeps", 1)
        self.controller, self.rate, self.delay, self.noise = controller, rate, delay, noise
        self.estimator, self.law, self.plant = estimator, law, plant
        self.period = 1.0 / rate
        c = controller.compiled
        options = dict.fromkeys(registry.COMPARE_OPTIONS, 0.0)
        options.update(law=registry.LAWS.index(spec), estimator=registry.ESTIMATORS.index(estimator),
                       plant=PLANTS.index(plant), metric=registry.METRICS.index(c.metric), inertia=c.inertia,
                       gain=c.gain if spec.gain is None else spec.gain, damping=damping, umax=umax,
                       hold=self.period, delay=delay, noise=noise, substeps=substeps)
        #: The C servo's options by name (registry.COMPARE_OPTIONS).
        self.options = options
        self._servo = _ext.ImageServo(c.function, c.geometry, c.goal_input, np.array(controller.goal_image),
                                      np.array(controller.goal),
                                      np.array([float(options[k]) for k in registry.COMPARE_OPTIONS]))
        self._u = np.zeros(3)
        self.status: str | None = None

    def step(self, z, t: float, qdot=None) -> np.ndarray:
        """The command to hold from the frame with measured image z (3,) (or None) taken at t."""
        if z is not None:
            z = np.ascontiguousarray(_checks.vector(z, "z", 3))
        t = _checks.finite_scalar(t, "t")
        if self.plant == "second-order":
            if qdot is None:
                raise ValueError("qdot: the second-order plant needs the velocity now")
            qdot = np.ascontiguousarray(_checks.vector(qdot, "qdot", 3))
        elif qdot is not None:
            raise ValueError("qdot: only the second-order plant takes a velocity")
        code = self._servo.step(z, t, qdot, self._u)
        if code < 0:
            raise ValueError(_ERRORS.get(code, f"the servo refused the frame (code {code})"))
        self.status = STATUS[code]
        return self._u.copy()

    def reset(self) -> None:
        """Start over: no frame seen, no command held."""
        self._servo.reset()
        self.status = None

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
    def frames(self) -> int:
        """Frames stepped since the last reset."""
        return int(self._servo.frames)

    def __repr__(self) -> str:
        return (f"ImageServo(law={self.law!r}, rate={self.rate:g}, delay={self.delay}, noise={self.noise:g}, "
                f"estimator={self.estimator!r}, plant={self.plant!r})")
