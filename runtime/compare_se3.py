"""`navservo compare-se3`: the SE(3) navigation-function servo against IBVS and PBVS on the sphere target.

Every law runs from the same seeded starts (uniform over V within 3 times the goal's distance; ``rotation
180``: the goal's position turned 150-180 degrees about the optical axis) on the true camera and target, and
acts on what the camera shows through its own model of them.  Each law's goal is the image the true camera
showed at the goal pose (taught by showing), so a wrong model moves the law's path, not its end.  Rows:

* ``nf``: navservo's law (SE3Controller.u) at the pose the model reads from the image;
* ``nf-paper``: the same phi with the identity metric, u = -grad phi / (1 - phi) (the gradient in the twist);
* ``ibvs-current`` / ``-desired`` / ``-mean``: u = -L^-1 (f - f*) on the six image features (s, beta, m, psi),
  L at the estimated pose, at the goal, or their mean;
* ``pbvs``: v = -(p^ - p*^), w = -theta u of R^ R*^T, on the pose the model reads from the image;
* ``nf-ekf`` / ``pbvs-ekf``: those laws on the pose of a filter over the frames (``se3.PoseFilter``: known input,
  the column's noise); in continuous time every law sees the exact image, so those rows are their law's.

Every run is the compiled SE(3) camera loop (``runtime/c/se3_loop.c``, ``nav_se3_camera_loop``).  Continuous
columns integrate the closed loop with Dormand-Prince 5(4) (R made orthonormal after each step; a step ending
outside V is shortened; a run that cannot stay in V "left view"); sampled columns hold each frame's twist one
period (an exact motion) and check V at 10 points of it.  The table and CSV have the columns of `navservo
compare` (``compare.COLUMNS``); a run's x0..x5 are its end's p and theta u.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _checks, _ext, registry, se3
from .compare import COLUMNS, RESULTS, Comparison
from .parallel import Progress, run_jobs
from .results import provenance, write_atomic

REASONS = list(registry.END_REASONS)
#: The rows: the compiled loop's laws (``registry.SE3_LAWS``; gains nf's default, a unit rate at the goal, and 1 for
#: the others), and nf and pbvs on the pose filter's estimate.
LAWS = (*registry.SE3_LAWS, "nf-ekf", "pbvs-ekf")
#: The filter's noise where a column has none (a sampled column still reads its frames through the filter).
NOISE_FLOOR = 1e-4
TOL = 1e-3
#: The body's speed limits, m/s and rad/s (0: none), every law's alike: a twist beyond them is scaled down whole (its
#: direction kept, so a navigation function's still lowers phi).  A real arm has them; without them the barrier's
#: twist on a pose misread near the sphere's limb (the marked point's normal is least well read there) turns at
#: tens of rad/s.
VMAX, WMAX = 1.0, 1.0
#: The continuous columns' integrator: its tolerances (lengths in sphere radii), largest first step and step limit.
RTOL, ATOL, H0, MAX_STEPS = 1e-6, 1e-9, 1e-2, 100_000
#: Sampled runs: converged once within tolerance this long; V checked at this many points of a period.
SETTLE, SUBSTEPS = 1.0, 10
#: The default time limit: this many times the fastest law's nominal median (a pilot of PILOT starts).
TIME_LIMIT_FACTOR, PILOT = 50.0, 100


@dataclass(frozen=True)
class Perturbation:
    """The model's focal length and sphere radius as factors of the true ones; the camera rate (Hz, None:
    continuous), delay (frames), image noise sigma (normalized image units and radians) and whether the starts
    are the goal turned about the optical axis."""

    name: str
    focal: float = 1.0
    radius: float = 1.0
    rate: float | None = None
    delay: int = 0
    noise: float = 0.0
    turned: bool = False


PERTURBATIONS = {p.name: p for p in [
    Perturbation("none"), Perturbation("focal +10%", focal=1.1), Perturbation("focal -10%", focal=0.9),
    Perturbation("radius +10%", radius=1.1), Perturbation("30 Hz", rate=30.0),
    Perturbation("delay 1", rate=30.0, delay=1), Perturbation("noise 0.001", rate=30.0, noise=0.001),
    Perturbation("noise 0.003", rate=30.0, noise=0.003), Perturbation("rotation 180", turned=True)]}


@dataclass(frozen=True)
class Loop:
    """One (law, perturbation): the true problem, the law's model of it, the goal it was taught, the limits.  Its
    runs are the compiled SE(3) camera loop's (runtime/c/se3_loop.c)."""

    law: str
    perturbation: Perturbation
    camera: se3.PinholeCamera
    target: se3.SphereTarget
    goal: np.ndarray
    t_max: float
    vmax: float = VMAX
    wmax: float = WMAX

    @functools.cached_property
    def believed(self) -> tuple[se3.PinholeCamera, se3.SphereTarget]:
        """The camera and target as the law's model believes them: a wrong focal length on the same sensor (the
        model's view is the image's same disc, in its own angle), a wrong radius."""
        p = self.perturbation
        camera = se3.PinholeCamera(self.camera.focal_length * p.focal,
                                   float(np.arctan(np.tan(self.camera.half_angle) / p.focal)))
        return camera, dataclasses.replace(self.target, radius=self.target.radius * p.radius)

    @functools.cached_property
    def model(self) -> se3.SE3Controller:
        """The law's model, its goal read from the taught image."""
        camera, target = self.believed
        goal = se3.pose_from_image(camera, target, self.taught)
        return se3.SE3Controller(camera, target, goal, gain=se3.GAIN if self.base == "nf" else 1.0)

    @property
    def base(self) -> str:
        """The law without its filter: an ``-ekf`` row runs its law on the pose of the pose filter."""
        return self.law.removesuffix("-ekf")

    @functools.cached_property
    def truth(self) -> np.ndarray:
        """The true camera and target, as the generated functions' input."""
        return se3.target_vector(self.camera, self.target)

    @functools.cached_property
    def taught(self) -> np.ndarray:
        """The image the true camera showed at the goal, as the model reads it."""
        return self.shows(self.goal)

    def shows(self, H: np.ndarray) -> np.ndarray:
        """What the true camera shows at pose H (4, 4), as the law's model reads it from the same pixels (its
        outline's radii f tan(theta -+ beta) read as the angles atan(r / f_model))."""
        zeta = np.array(se3.sense(self.camera, self.target, H), dtype=float)
        _ext.se3_reads(self.truth, se3.target_vector(*self.believed), zeta)
        return zeta

    def options(self, tol: float = TOL) -> tuple[dict, dict]:
        """The compiled loop's options and limits (``registry.SE3_LOOP_OPTIONS``, ``registry.LIMITS``)."""
        p = self.perturbation
        options = {"law": self.base, "estimator": "ekf" if self.law.endswith("-ekf") else "frame",
                   "hold": 0.0 if p.rate is None else 1.0 / p.rate, "delay": p.delay, "noise": p.noise,
                   "filter_noise": max(p.noise, NOISE_FLOOR), "motion_error": se3.MOTION_ERROR,
                   "memory": float(se3.MEMORY), "substeps": SUBSTEPS, "settle": SETTLE, "vmax": self.vmax,
                   "wmax": self.wmax}
        limits = {"tol": tol, "t_max": self.t_max, "max_steps": MAX_STEPS, "rtol": RTOL, "atol": ATOL, "h0": H0,
                  "scale": self.target.radius}
        return options, limits

    @functools.cached_property
    def _problem(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The compiled loop's problem: truth, model, goal_q, model_goal, goal_input, taught."""
        m = self.model
        return (self.truth, m._target, _row(self.goal), _row(m.goal), m._goal_input, self.taught)

    def command(self, zeta: np.ndarray, period: float = 0.0) -> tuple[np.ndarray, np.ndarray] | None:
        """(the pose (4, 4) the law's model reads from the frame zeta, the law's twist there), the twist certified
        over ``period`` if that is positive and the law a navigation function's; None where the model reads no
        pose or the law is not defined (IBVS's matrix singular)."""
        options, _ = self.options()
        options["hold"], options["estimator"], options["delay"] = float(period), "frame", 0
        H, u = np.empty(12), np.empty(6)
        if not _ext.se3_command(options, *self._problem, np.ascontiguousarray(zeta, dtype=float), H, u):
            return None
        return se3.homogeneous(H[None])[0], u

    def twist(self, zeta: np.ndarray) -> np.ndarray | None:
        """The law's twist from the image zeta, at the pose its model reads from it (None where it has none)."""
        out = self.command(zeta)
        return None if out is None else out[1]

    def run(self, rows: np.ndarray, tol: float = TOL) -> np.ndarray:
        """Results (n, len(RESULTS)) of runs from rows (n, 17) of (H0 flattened (16), noise seed)."""
        rows = np.asarray(rows, dtype=float)
        x0 = np.ascontiguousarray(np.column_stack([rows[:, :16].reshape(-1, 4, 4)[:, :3, :3].reshape(-1, 9),
                                                   rows[:, :16].reshape(-1, 4, 4)[:, :3, 3], rows[:, 16]]))
        out = np.empty((len(rows), len(RESULTS)))
        _ext.se3_camera_loop(*self.options(tol), x0, *self._problem, out)
        return out


def _row(H: np.ndarray) -> np.ndarray:
    """A pose (4, 4) as the generated functions' input (12,): R row-major, then p."""
    return np.ascontiguousarray(np.r_[H[:3, :3].ravel(), H[:3, 3]])


def _run_chunk(loop: Loop, chunk: np.ndarray) -> np.ndarray:
    """Results (n, len(RESULTS)) of a chunk of (H0 flattened (16), noise seed) rows."""
    tol = TOL if loop.perturbation.noise == 0 else max(TOL, 10 * loop.perturbation.noise)
    return loop.run(chunk, tol)


def turned_starts(ctrl: se3.SE3Controller, n: int, rng) -> np.ndarray:
    """n poses at the goal's position, its rotation turned 150-180 degrees about the optical axis, in V."""
    out: list[np.ndarray] = []
    for _ in range(1000 * n):
        angle = rng.uniform(np.radians(150), np.pi) * rng.choice((-1, 1))
        H = ctrl.goal.copy()
        H[:3, :3] = se3.rotation(np.array([0.0, 0.0, angle])) @ ctrl.goal[:3, :3]
        if se3.visible(ctrl.camera, ctrl.target, H):
            out.append(H)
            if len(out) == n:
                return np.array(out)
    raise _checks.ParameterError("goal", "turned 150-180 degrees about the optical axis, the marked point leaves "
                                 "the view: no rotation 180 starts")


def _map(jobs, workers: int, progress, scheduler=None) -> list[np.ndarray]:
    """Every (loop, chunk) job's results, in order, over ``workers`` processes (1: here), or where ``scheduler``
    says (``parallel.run_jobs``: "threads", "processes" or a Dask scheduler's address)."""
    if scheduler is not None:
        return run_jobs([(chunk, functools.partial(_run_chunk, loop)) for loop, chunk in jobs], len(RESULTS),
                        workers, progress, scheduler)
    if workers == 1:
        out = []
        for loop, chunk in jobs:
            out.append(_run_chunk(loop, chunk))
            progress(len(chunk))
        return out
    with ProcessPoolExecutor(workers) as pool:
        futures = [pool.submit(_run_chunk, loop, chunk) for loop, chunk in jobs]
        out = []
        for (_, chunk), f in zip(jobs, futures, strict=True):
            out.append(f.result())
            progress(len(chunk))
        return out


def compare_se3(camera: se3.PinholeCamera, target: se3.SphereTarget, goal, n: int = 2000, *, seed: int = 0,
                laws=None, perturbations=None, workers: int = 2, time_limit: float | None = None,
                vmax: float = VMAX, wmax: float = WMAX, progress=None, scheduler=None) -> Comparison:
    """Run every law under every perturbation from the same n seeded starts; see the module's docstring.  vmax,
    wmax: the body's speed limits (m/s, rad/s; 0: none)."""
    n = _checks.whole(n, "n", 1)
    limits = {"vmax": _checks.limit(vmax, "vmax"), "wmax": _checks.limit(wmax, "wmax")}
    workers = _checks.whole(workers, "workers", 1)
    if time_limit is not None:
        time_limit = _checks.positive_scalar(time_limit, "time_limit")
    t0 = time.perf_counter()
    laws = list(LAWS) if laws is None else list(laws)
    perturbations = list(PERTURBATIONS) if perturbations is None else list(perturbations)
    for law in laws:
        _checks.choice(law, "laws", LAWS)
    for pert in perturbations:
        _checks.choice(pert, "perturbations", PERTURBATIONS)
    ctrl = se3.SE3Controller(camera, target, goal)
    rng = np.random.default_rng(seed)
    starts = {"uniform": se3.random_starts(ctrl, n, rng), "turned": turned_starts(ctrl, n, rng)}
    seeds = rng.integers(0, 2**52, n).astype(float)
    rows = {kind: np.column_stack([s.reshape(n, 16), seeds]) for kind, s in starts.items()}
    from_pilot = time_limit is None
    if time_limit is None:
        pilot = [Loop(law, PERTURBATIONS["none"], camera, target, ctrl.goal, 3000.0, **limits) for law in laws
                 if not (law.endswith("-ekf") and law[:-4] in laws)]
        step = Progress("compare-se3: pilot of the nominal rows", len(pilot) * min(PILOT, n), progress)
        results = _map([(lp, rows["uniform"][:PILOT]) for lp in pilot], workers, step, scheduler)
        medians = [np.median(r[r[:, 0] == 0, 1]) for r in results if (r[:, 0] == 0).any()]
        time_limit = TIME_LIMIT_FACTOR * min(medians) if medians else 3000.0
    loops = [Loop(law, PERTURBATIONS[pert], camera, target, ctrl.goal, time_limit, **limits)
             for pert in perturbations for law in laws
             if PERTURBATIONS[pert].rate is not None or not (law.endswith("-ekf") and law[:-4] in laws)]
    chunks = [(loop, chunk) for loop in loops
              for chunk in np.array_split(rows["turned" if loop.perturbation.turned else "uniform"], max(1, n // 50))]
    step = Progress("compare-se3", len(loops) * n, progress)
    results = _map(chunks, workers, step, scheduler)
    outcomes: dict = {}
    for (loop, _), res in zip(chunks, results, strict=True):
        key = (loop.law, "first-order", loop.perturbation.name)
        outcomes[key] = res if key not in outcomes else np.vstack([outcomes[key], res])
    for law in laws:                       # in continuous time every law sees the exact image: no filter runs
        for pert in perturbations:
            if (law, "first-order", pert) not in outcomes:
                outcomes[(law, "first-order", pert)] = outcomes[(law[:-4], "first-order", pert)]
    return Comparison(starts={"first-order": starts["uniform"]}, outcomes=outcomes, seed=seed,
                      limits={"first-order": time_limit, "from pilot": from_pilot, **limits},
                      wall_seconds=time.perf_counter() - t0)


def load_problem(path=None) -> tuple[se3.PinholeCamera, se3.SphereTarget, np.ndarray, dict]:
    """(camera, target, goal pose, options) of an SE(3) configuration (``config.load_se3``; None: the default
    problem); its [start] and [plant] are ``navservo simulate``'s and ignored here."""
    from .config import load_se3

    run = load_se3(path)
    return run.controller.camera, run.controller.target, run.controller.goal, run.compare


def report(camera, target, goal, comparison: Comparison) -> str:
    """Markdown: the problem, the laws, the loop's settings and the table."""
    limit = comparison.limits["first-order"] if comparison.limits else float("nan")
    how = (f"{TIME_LIMIT_FACTOR:g} times the fastest law's nominal median" if comparison.limits
           and comparison.limits.get("from pilot") else "given")
    return "\n".join([
        f"# navservo compare-se3 (seed {comparison.seed})", "", f"{provenance()}.", "",
        f"Problem: {camera}, {target}, goal position {tuple(np.round(goal[:3, 3], 6).tolist())}, rotation "
        f"{np.round(goal[:3, :3], 6).tolist()}.", "",
        "Laws: nf (navservo's, gain 1/2: a unit rate at the goal), nf-paper (the identity metric), ibvs-current / "
        "-desired / -mean (the six image features s, beta, m, psi; L at the estimated pose, the goal, their mean), "
        "pbvs (the pose from the image), nf-ekf / pbvs-ekf (those laws on the pose of an extended Kalman filter over "
        "the frames: known input, the column's noise; in continuous time the same as their law's); every law's goal "
        "the image the true camera showed at the goal.", "",
        f"Success: pose error <= {TOL:g} (rotation in radians, translation in sphere radii; 10 sigma under noise), "
        f"sampled runs held there {SETTLE:g} s; time limit {limit:.4g} s ({how}). The body's speed limits, every "
        f"law's: {_speed_limits(comparison.limits)}. Continuous columns: "
        "Dormand-Prince 5(4); sampled (30 Hz, delay, noise): the twist held a period, "
        f"V checked at {SUBSTEPS} points of it. rotation 180: the goal's position turned "
        "150-180 degrees about the optical axis.", "",
        f"Run time: {comparison.wall_seconds or float('nan'):.0f} s on {os.cpu_count()} cores.", "",
        comparison.to_markdown()])


def _speed_limits(limits: dict | None) -> str:
    """The comparison's vmax and wmax in words."""
    limits = limits or {}
    vmax, wmax = limits.get("vmax", VMAX), limits.get("wmax", WMAX)
    return (f"|v| <= {vmax:g} m/s" if vmax else "|v| unlimited") + ", " + \
        (f"|w| <= {wmax:g} rad/s" if wmax else "|w| unlimited") + " (a twist beyond them scaled down whole)"


def write_tables(camera, target, goal, comparison: Comparison, out) -> list[Path]:
    """comparison.csv and comparison.md in folder ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    md = out / "comparison.md"
    write_atomic(md, report(camera, target, goal, comparison).encode())
    return [comparison.to_csv(out / "comparison.csv"), md]


__all__ = ["compare_se3", "load_problem", "write_tables", "report", "PERTURBATIONS", "LAWS", "COLUMNS"]
