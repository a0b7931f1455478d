"""Closed-loop simulation of any navservo controller: one run, or many from random starts.

The whole trajectory is integrated in compiled code (runtime/c/simulate.c); Python only
prepares inputs and wraps the result.  The law is the controller's, u = -gain M grad phi
(EdgeController: metric "image", the default, or "identity", the paper's eq. 17), on
  first order   qdot = u, with flow="barrier" (default) u divided by 1 - phi: the same orbits,
                traversed in bounded time even where |grad phi| < 1e-12 near the boundary of V;
  second order  qddot = tau: the damped mechanical system on phi (flow="exact") or on the
                barrier potential -log(1 - phi) (image metric, flow="barrier"), whose energy
                never increases; the paper's metric with flow="barrier" rescales the whole
                field by 1 / (1 - phi) instead (same orbits, its own clock: Trajectory.time_unit).
Continuous control: Dormand-Prince 5(4), and the L-stable Rosenbrock method ROS2 where the
paper's flow is stiff; every accepted step lies in V and does not increase phi (or the energy).
Sampled control (rate): a zero-order hold, each held command shortened until it keeps V
(Options.safe_hold).  Every option and its default: ``Options``.
"""

from __future__ import annotations

import functools

import numpy as np

from . import _checks, registry, se3
from .options import FLOWS, PLANTS, Options
from .parallel import Progress, run_chunks, show_progress
from .results import REASONS, MonteCarlo, Trajectory
from .servo import Servo, require_servo

__all__ = ["simulate", "monte_carlo", "random_starts", "initial_state", "Trajectory", "MonteCarlo", "Options",
           "REASONS", "PLANTS", "FLOWS", "run_chunks", "show_progress"]


def _options(qdot0, damping, plant, **options) -> Options:
    """The Options of a call; the plant is second order if qdot0 or damping is given."""
    if plant is None:
        plant = "second-order" if qdot0 is not None or damping is not None else "first-order"
    return Options.make(plant=plant, **({} if damping is None else {"damping": damping}), **options)


def initial_state(controller: Servo, q0, qdot0, options: Options) -> np.ndarray:
    """x0 = (q0, qdot0), checked: q0 where the servo can act, qdot0 within the energy bound."""
    q0 = _checks.vector(q0, "q0", 3)
    controller.require_in_view(q0, "q0")
    if not options.second_order:
        if qdot0 is not None:
            raise ValueError("qdot0: only a second-order plant ('second-order') has an initial velocity; "
                             "the second-order base starts at rest")
        return np.concatenate([q0, np.zeros(3)])
    qd = np.zeros(3) if qdot0 is None else _checks.vector(qdot0, "qdot0", 3)
    if not np.any(np.isfinite(controller.margins(q0[None], qd[None], options))):  # judged without rounding phi to 1
        kinetic = float(controller.kinetic_energy(q0, qd)[0])
        margin = float(controller.active_one_minus_phi(q0)[0])
        raise ValueError(f"qdot0: energy phi(q0) + kinetic energy must be below 1, but the kinetic energy is "
                         f"{kinetic:.6g} >= 1 - phi(q0) = {margin:.6g}; the features could leave the view")
    return np.concatenate([q0, qd])


def _se3_plant(plant, qdot0=None, damping=None, box=None) -> str:
    """An SE(3) run's plant: "first-order" or "second-order" (the default second order if qdot0 or damping is
    given); a pose box and the planar bases are refused, naming the argument."""
    if box is not None:
        raise _checks.ParameterError("box", "an SE3Controller samples its starts over V (navservo.se3.random_starts: "
                                     "option reach), not in a pose box")
    if plant is None:
        return "second-order" if qdot0 is not None or damping is not None else "first-order"
    _checks.choice(plant, "plant", se3.PLANTS)
    if plant == "first-order" and (qdot0 is not None or damping is not None):
        raise _checks.ParameterError("qdot0" if qdot0 is not None else "damping",
                                     "only the second-order plant (plant='second-order') takes it")
    return plant


def simulate(controller: Servo, q0, *, qdot0=None, damping=None, plant=None, **options) -> Trajectory:
    """Simulate the closed loop from q0 until ``|q - q*| <= tol`` (and ``|qdot| <= tol``), or another end.

    Parameters
    ----------
    controller : EdgeController, HybridController or SE3Controller
        The servo; a HybridController's Trajectory also has ``mode`` (the active edge at each
        sample) and ``switch_times``.  An SE3Controller runs ``navservo.se3.simulate`` (q0 a pose H0, qdot0 a
        twist (v, w); options tol, t_max, max_steps, rtol, atol) and returns an ``SE3Trajectory``.
    q0 : (3,) array_like
        The start ``(theta, x, y)``, where the servo can act (a 4x4 pose for an SE3Controller).
    qdot0 : (3,) array_like, optional
        The initial velocity (second order), within the law's energy bound.
    damping : float, optional
        The second-order damping ``K_d``.
    plant : {"first-order", "second-order", "unicycle", "unicycle-second-order"}, optional
        Default first order, second order if qdot0 or damping is given.  "unicycle": a differential-drive
        base (options ``camera`` and ``mount``); its Trajectory's ``u`` is (v, omega).  "unicycle-second-order":
        the base with mass, driven by (force, torque) from rest; ``qdot`` is its (v, omega).
    **options
        Those of ``navservo.options.Options`` (flow, gain, rate, vmax, substeps, tol, t_max,
        max_steps, rtol, atol, max_samples, camera, mount).

    Returns
    -------
    Trajectory
        The run; ``reason`` is one of ``navservo.results.REASONS`` ("converged", "time limit",
        "step limit", "left view", "stalled", "singular", "diverged"; the camera loop's "stopped"
        and "no progress" end only ``navservo compare``'s sampled runs).
    """
    if isinstance(controller, se3.SE3Controller):
        if _se3_plant(plant, qdot0, damping) == "second-order" and qdot0 is None:
            qdot0 = np.zeros(6)
        return se3.simulate(controller, q0, qdot0=qdot0, damping=damping, **options)
    require_servo(controller)
    opts = _options(qdot0, damping, plant, **options)
    return controller.trajectory(initial_state(controller, q0, qdot0, opts), opts)


def random_starts(controller: Servo, n: int, rng: np.random.Generator, box=None,
                  plant="first-order") -> np.ndarray:
    """n states uniform where the servo can act, within a pose box ((lo, hi) per coordinate;
    default ``controller.start_box``); second order adds velocities uniform in direction with
    energy phi + kinetic uniform below 1 (kinetic in the law's metric, ``kinetic_energy``)."""
    lo, hi = _checks.box(controller.start_box if box is None else box)
    out, have = [], 0
    for _ in range(1000):
        Q = rng.uniform(lo, hi, size=(max(64, 4 * (n - have)), 3))
        Q = Q[controller.in_view(Q)]
        out.append(Q)
        have += len(Q)
        if have >= n:
            break
    else:
        raise ValueError("box: almost no state in it is in view; choose a box that overlaps V")
    Q = np.concatenate(out)[:n]
    if plant != "second-order":                  # a first-order plant (the unicycle's too) starts at rest
        return Q
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    kinetic = rng.uniform(0, 1, n) * controller.active_one_minus_phi(Q) * (1 - 1e-9)
    return np.column_stack([Q, controller.metric_velocity(Q, d * np.sqrt(2 * kinetic)[:, None])])


def run_starts(controller: Servo, starts: np.ndarray, options: Options, workers: int = 2, progress=None,
               label: str = "monte carlo", keep_worst: int = 5, scheduler: str | None = None) -> MonteCarlo:
    """One run from each row of starts ((n, 3) q0 or (n, 6) (q0, qdot0)), in compiled code on
    ``workers`` threads or a Dask cluster (``parallel.run_chunks``), with a progress bar
    (``progress=None``: when stderr is a terminal or a notebook)."""
    n = len(starts)
    x0 = np.zeros((n, 6))
    x0[:, :starts.shape[1]] = starts
    res = run_chunks(x0, functools.partial(_outcomes, controller, options), len(registry.SIM_RESULTS), workers,
                     Progress(label, n, progress), scheduler)
    return MonteCarlo.from_results(starts, res, keep_worst)


def _outcomes(controller: Servo, options: Options, x0: np.ndarray) -> np.ndarray:
    return controller.outcomes(x0, options)


def monte_carlo(controller: Servo, n: int, *, seed=0, box=None, plant="first-order", damping=None,
                workers=2, progress=None, keep_worst=5, scheduler=None, **options) -> MonteCarlo:
    """n closed-loop runs from random starts in compiled code.

    Parameters
    ----------
    controller : EdgeController, HybridController or SE3Controller
        The servo (an SE3Controller: ``navservo.se3.monte_carlo`` on its first- or second-order plant, returning an
        ``SE3MonteCarlo``).
    n : int
        How many runs.
    seed : int
        Seeds the starts (``navservo.simulate.random_starts``): uniform where the servo can act,
        within ``box`` (default ``controller.start_box``).
    plant : {"first-order", "second-order", "unicycle", "unicycle-second-order"}
        Second order adds random initial velocities within the energy bound (the bases start at rest).
    damping : float, optional
        The second-order damping ``K_d`` (default ``Options.damping``; an SE3Controller's ``critical_damping``).
    workers : int
        Threads (or processes, with ``scheduler="processes"``).
    progress : bool or None
        A progress bar on stderr; None: when stderr is a terminal or a notebook.
    keep_worst : int
        How many of the slowest runs to keep whole.
    scheduler : str or None
        Where the runs execute: "threads" (default), "processes" (a local Dask cluster) or a Dask
        scheduler address; the result is the same bit for bit.
    **options
        Those of ``simulate`` (flow, gain, rate, vmax, tol, t_max, ...).

    Returns
    -------
    MonteCarlo
        Every run's start, end reason, time and error; ``summary()`` prints them.
    """
    if isinstance(controller, se3.SE3Controller):
        if scheduler is not None:
            raise _checks.ParameterError("scheduler", "the SE(3) runs are integrated in Python in this process "
                                         "(navservo.se3.monte_carlo): no scheduler")
        return se3.monte_carlo(controller, n, seed=seed, plant=_se3_plant(plant, box=box), damping=damping,
                               progress=progress, **options)
    require_servo(controller)
    n = _checks.whole(n, "n", 1)
    workers = _checks.whole(workers, "workers", 1)
    keep_worst = _checks.whole(keep_worst, "keep_worst", 0)
    opts = Options.make(plant=plant, **({} if damping is None else {"damping": damping}), **options)
    starts = random_starts(controller, n, np.random.default_rng(_checks.whole(seed, "seed", 0)), box, opts.plant)
    return run_starts(controller, starts, opts, workers, progress, keep_worst=keep_worst, scheduler=scheduler)
