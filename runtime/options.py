"""How a closed loop runs: the plant, the law's clock and gains, sampling, tolerances and limits.

``Options`` holds every run-time option of ``simulate``, ``monte_carlo`` and the hybrid
servo, with its default, in one place; it checks every value when it is made.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from . import _checks, _ext, registry

PLANTS = registry.PLANTS
FLOWS = registry.FLOWS
#: The most visibility checks of a held command per period (NAV_MAX_SUBSTEPS of nav.h).
MAX_SUBSTEPS: int = _ext.MAX_SUBSTEPS


@dataclass(frozen=True)
class Options:
    """The options of a closed-loop run (defaults in brackets).

    plant ["first-order"]: qdot = u, or "second-order": qddot = tau, or "unicycle": a differential-drive base,
      qdot = B(q) (v, omega) (first order, no slip), whose camera ["onboard"] rides on the base at mount
      [(0, 0, 0)] (theta, x, y: the camera frame in the base frame; forward is the base's +y), or is "fixed"
      and the body rides on the base at mount (the body's frame in the base frame).  "unicycle-second-order": the
      same base with unit mass and radius of gyration L (below), driven by (force, torque); it starts at rest,
      continuous control only.
    unicycle_law ["hybrid"]: the kinematic unicycle's law under continuous control: the hybrid (Lopes &
      Koditschek's, with the goal's stable manifold found by the down flow itself): across a level set of phi
      until the pose is on the manifold, then down the projected gradient to the goal, phi never rising; or
      "down", the projected gradient alone, which stops wherever grad phi is normal to the admissible plane.
      The simulator's sampled control (rate) and the polygon's supervisor run "down" only (say so: the hybrid is
      refused there); held at a camera's rate the hybrid is the image servo's (``ImageServo``, law "nf").
    damping [1]: K_d > 0 of the second-order law tau = -grad phi - K_d qdot (the base's: -K_d (v, L^2 omega)).
    flow ["barrier"]: the vector field divided by 1 - phi, or "exact" (u = -grad phi, eq. 17);
      same orbits, different clocks.  Under sampled control the held second-order law is the exact one.
    gain [1]: scales the controller's law (its own gain, ``EdgeController.gain``, times this).
    rate [None]: sample rate in Hz of a zero-order hold (None: continuous control), with
      substeps [8] visibility checks per period (1 to MAX_SUBSTEPS); safe_hold [True]: shorten each held command
      until holding it one period keeps every substep in V and does not increase phi (first
      order) or the law's energy (second order), and leaves the body able to stop in V.
    vmax [None]: saturate |u| (first order; the unicycle's |(v, omega)|, its units mixed as they are; refused
      for the second-order base).
    tol [1e-6]: pose (and speed) tolerance of "converged", relative to the body's size: the error
      sqrt(dtheta^2 + (dx^2 + dy^2) / L^2), L the edge's feature span pi3 - pi1 (1 for the default
      edge), so a body scaled by any factor converges to the same relative accuracy.  The integrator's
      stall test is scaled the same way.  t_max [inf], max_steps [2e6]: limits.
    rtol [1e-8], atol [1e-11]: local error tolerances of the continuous integrator (atol's lengths
      in units of L, as tol's); h0 [1e-3]: its largest first step.
    max_samples [4000]: samples kept of a trajectory, thinned evenly.
    """

    plant: str = "first-order"
    damping: float = 1.0
    flow: str = "barrier"
    gain: float = 1.0
    rate: float | None = None
    vmax: float | None = None
    substeps: int = 8
    tol: float = 1e-6
    t_max: float = math.inf
    max_steps: int = 2_000_000
    rtol: float = 1e-8
    atol: float = 1e-11
    h0: float = 1e-3
    max_samples: int = 4000
    safe_hold: bool = True
    camera: str = "onboard"
    mount: tuple = (0.0, 0.0, 0.0)
    unicycle_law: str = "hybrid"

    def __post_init__(self):
        _checks.choice(self.plant, "plant", PLANTS)
        _checks.choice(self.camera, "camera", registry.VIEWS)
        object.__setattr__(self, "mount", tuple(_checks.vector(self.mount, "mount", 3).tolist()))
        if self.plant not in registry.UNICYCLES and (self.camera != "onboard" or self.mount != (0.0, 0.0, 0.0)):
            name = "camera" if self.camera != "onboard" else "mount"
            raise ValueError(f"{name}: applies to the unicycle only (plant='unicycle'), not to plant={self.plant!r}")
        _checks.choice(self.unicycle_law, "unicycle_law", registry.UNICYCLE_LAWS)
        if self.plant != "unicycle" and self.unicycle_law != Options.unicycle_law:
            raise ValueError(f"unicycle_law: applies to the kinematic unicycle only (plant='unicycle'), not to "
                             f"plant={self.plant!r}")
        if self.unicycle_law == "hybrid" and self.plant == "unicycle" and self.rate is not None:
            raise ValueError("unicycle_law: the simulator's hybrid runs under continuous control (rate=None); held at "
                             "a camera's rate it is the image servo's (nv.ImageServo(controller, rate, "
                             "plant='unicycle')); unicycle_law='down' holds the projected gradient's commands here")
        if self.plant == "unicycle-second-order" and self.rate is not None:
            raise ValueError("rate: sampled control of the second-order base is not built (continuous only); "
                             "plant='unicycle' holds commands")
        if self.plant == "unicycle-second-order" and self.vmax is not None:
            raise ValueError("vmax: the second-order base's (force, torque) is not saturated; "
                             "plant='unicycle' saturates (v, omega)")
        _checks.choice(self.flow, "flow", FLOWS)
        for name in ("damping", "gain", "rate", "vmax", "tol", "t_max", "rtol", "atol", "h0"):
            value = getattr(self, name)
            if value is None and name in ("rate", "vmax"):
                continue
            x = math.inf if name == "t_max" and value == math.inf else _checks.finite_scalar(value, name)
            if not x > 0:
                raise ValueError(f"{name}: must be positive, got {x}")
            object.__setattr__(self, name, x)
        if not isinstance(self.safe_hold, (bool, np.bool_)):
            raise ValueError(f"safe_hold: must be True or False, got {self.safe_hold!r}")
        for name, least, most in (("substeps", 1, MAX_SUBSTEPS), ("max_steps", 1, 2**62), ("max_samples", 2, 2**62)):
            object.__setattr__(self, name, _checks.whole(getattr(self, name), name, least, most))

    @classmethod
    def make(cls, options: Options | None = None, **changes) -> Options:
        """``options`` (default: the defaults) with ``changes``; an unknown name is a TypeError."""
        known = {f.name for f in fields(cls)}
        for name in changes:
            if name not in known:
                raise TypeError(f"{name}: unknown option (known: {', '.join(sorted(known))})")
        return cls(**changes) if options is None else replace(options, **changes)

    @property
    def second_order(self) -> bool:
        return self.plant == "second-order"

    def compiled(self, metric: str = "identity", gain: float = 1.0, inertia: float = 1.0,
                 scale: float = 1.0) -> tuple[dict, dict]:
        """What the compiled simulator reads, for a law of that metric, gain and inertia on a body of length
        scale ``scale``: the members of its nav_sim_options and nav_run_limits (registry.SIM_OPTIONS, LIMITS)."""
        sim = dict(plant=self.plant, flow=self.flow, metric=metric, inertia=float(inertia),
                   gain=float(self.gain * gain), damping=self.damping, vmax=self.vmax or 0.0,
                   unicycle_law=self.unicycle_law, hold=1.0 / self.rate if self.rate else 0.0, substeps=self.substeps,
                   safe_hold=bool(self.safe_hold),
                   **plant_members(self.camera, self.mount))
        return sim, self.limits(scale)

    def limits(self, scale: float = 1.0) -> dict:
        """The members of nav_run_limits (registry.LIMITS) for a body of length scale ``scale``."""
        return dict(tol=self.tol, t_max=self.t_max, max_steps=self.max_steps, rtol=self.rtol, atol=self.atol,
                    h0=self.h0, scale=float(scale))

    def as_dict(self) -> dict:
        """The options by name (what a Trajectory records, as JSON keeps them: the mount a list)."""
        return dict(self.__dict__, mount=list(self.mount))


def plant_members(camera: str = "onboard", mount=(0.0, 0.0, 0.0)) -> dict:
    """The unicycle's members of the compiled option structs (nav_sim_options, nav_servo_options): its camera
    and mount (read by the unicycle only)."""
    return dict(camera=camera, mount_theta=float(mount[0]), mount_x=float(mount[1]), mount_y=float(mount[2]))
