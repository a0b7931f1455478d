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

Continuous columns integrate the closed loop with
Dormand-Prince 5(4) (a step ending outside V is shortened; a run that cannot stay in V "left view"); sampled
columns hold each frame's twist one period (an exact motion) and check V at 10 points of it.  The table and
CSV have the columns of `navservo compare` (``compare.COLUMNS``).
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

from . import _checks, registry, se3
from ._compiled import Compiled
from .compare import COLUMNS, RESULTS, Comparison
from .parallel import Progress, run_jobs
from .results import provenance, write_atomic

REASONS = list(registry.END_REASONS)
_INTERACTION = Compiled("navservo_se3_interaction")
#: The laws' gains: nf's default (a unit rate at the goal) and 1 for the others.
LAWS = ("nf", "nf-paper", "ibvs-current", "ibvs-desired", "ibvs-mean", "pbvs", "nf-ekf", "pbvs-ekf")
#: The filter's noise where a column has none (a sampled column still reads its frames through the filter).
NOISE_FLOOR = 1e-4
TOL = 1e-3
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
    """One (law, perturbation): the true problem, the law's model of it, the goal it was taught, the limits."""

    law: str
    perturbation: Perturbation
    camera: se3.PinholeCamera
    target: se3.SphereTarget
    goal: np.ndarray
    t_max: float

    @functools.cached_property
    def model(self) -> se3.SE3Controller:
        """The law's model: the camera and target as it believes them, its goal read from the taught image."""
        p = self.perturbation
        # a wrong focal length on the same sensor: the model's view is the image's same disc, in its own angle
        camera = se3.PinholeCamera(self.camera.focal_length * p.focal,
                                   float(np.arctan(np.tan(self.camera.half_angle) / p.focal)))
        target = dataclasses.replace(self.target, radius=self.target.radius * p.radius)
        goal = se3.pose_from_image(camera, target, self.taught)
        return se3.SE3Controller(camera, target, goal, gain=se3.GAIN if self.base == "nf" else 1.0)

    @property
    def base(self) -> str:
        """The law without its filter: an ``-ekf`` row runs its law on the pose of ``se3.PoseFilter``."""
        return self.law.removesuffix("-ekf")

    def pose_filter(self) -> se3.PoseFilter:
        """A new filter of the law's model, for the column's image noise (``NOISE_FLOOR`` where it has none)."""
        m = self.model
        return se3.PoseFilter(m.camera, m.target, max(self.perturbation.noise, NOISE_FLOOR))

    @functools.cached_property
    def truth(self) -> np.ndarray:
        """The true camera and target, as the generated functions' input."""
        return se3.target_vector(self.camera, self.target)

    @functools.cached_property
    def taught(self) -> np.ndarray:
        """The image the true camera showed at the goal, as the model reads it."""
        return _as_the_model_reads(self, se3.sense(self.camera, self.target, self.goal))

    @functools.cached_property
    def _features_goal(self) -> tuple[np.ndarray, np.ndarray]:
        """The taught features f* (of the true camera) and L at the law's goal pose."""
        m = self.model
        fstar = _features(self.taught)
        _, L = _INTERACTION(_row(m.goal), m._target)
        return fstar, L.reshape(6, 6)

    def read(self, zeta: np.ndarray) -> np.ndarray | None:
        """The pose the law's model reads from the image zeta (None where it reads none)."""
        m = self.model
        if not np.isfinite(zeta).all():
            return None
        mu = se3._MODEL_FROM_IMAGE(zeta[None], m._target)[0]
        H = se3._pose_of(mu, m._target)[0]
        return H if np.isfinite(H).all() else None

    def command(self, H: np.ndarray, zeta: np.ndarray) -> np.ndarray | None:
        """The law's twist at the model's pose H and the image zeta (IBVS's features; None where its matrix is
        singular or the law is not defined)."""
        m = self.model
        if self.base == "pbvs":
            return -np.r_[H[:3, 3] - m.goal[:3, 3], se3.rotation_vector(H[:3, :3] @ m.goal[:3, :3].T)]
        row = _row(H)
        if self.base in ("nf", "nf-paper"):
            _, omp, grad, u = se3._LAW(row, m._target, m._goal_input)
            if not np.isfinite(u).all():
                return None
            return u[0] if self.base == "nf" else -grad[0] / omp[0, 0]
        fstar, Lstar = self._features_goal
        _, L = _INTERACTION(row, m._target)
        L = {"ibvs-current": L.reshape(6, 6), "ibvs-desired": Lstar, "ibvs-mean": (L.reshape(6, 6) + Lstar) / 2}[
            self.base]
        e = _features(zeta) - fstar
        e[5] = (e[5] + np.pi) % (2 * np.pi) - np.pi
        if not np.isfinite(L).all():
            return None
        try:
            return -np.linalg.solve(L, e)
        except np.linalg.LinAlgError:
            return None

    def twist(self, zeta: np.ndarray) -> np.ndarray | None:
        """The law's twist from the image zeta, at the pose its model reads from it."""
        H = self.read(zeta)
        return None if H is None else self.command(H, zeta)


def _row(H: np.ndarray) -> np.ndarray:
    """A pose (4, 4) as the generated functions' input row (1, 12)."""
    return np.r_[H[:3, :3].ravel(), H[:3, 3]][None]


def _features(zeta: np.ndarray) -> np.ndarray:
    """IBVS's six features from zeta: s, beta, m and the tangent's image angle."""
    return np.r_[zeta[:5], np.arctan2(zeta[6], zeta[5])]


def _as_the_model_reads(loop: Loop, zeta: np.ndarray) -> np.ndarray:
    """zeta as a model of the camera with a wrong focal length computes it from the same pixels: the sphere's
    outline reaches radii f tan(theta -+ beta) along the centre's image direction, which the model reads as the
    angles atan(r / f_m); the marked point and the tangent are pixels already."""
    factor = loop.perturbation.focal
    if factor == 1.0 or not np.isfinite(zeta).all():
        return zeta
    f, fm = loop.camera.focal_length, loop.camera.focal_length * factor
    radial = float(np.hypot(zeta[0], zeta[1]))
    theta, beta = np.arctan(radial / f), zeta[2]
    near, far = np.arctan(f * np.tan(theta - beta) / fm), np.arctan(f * np.tan(theta + beta) / fm)
    theta_m, beta_m = (near + far) / 2, (far - near) / 2
    out = zeta.copy()
    out[:2] = zeta[:2] / radial * fm * np.tan(theta_m) if radial > 0 else 0.0
    out[2] = beta_m
    return out


def _sense(loop: Loop, R: np.ndarray, p: np.ndarray, noise: float, rng) -> np.ndarray:
    """What the true camera shows at (R, p), with the perturbation's noise (normalized units: s and m / f), as
    the law's model reads it (``_as_the_model_reads``)."""
    zeta = se3._IMAGE(np.r_[R.ravel(), p][None], loop.truth)[0][0]
    if noise > 0:
        f = loop.camera.focal_length
        zeta = zeta.copy()
        zeta[[0, 1, 3, 4]] += f * noise * rng.normal(size=4)
        zeta[2] += noise * rng.normal()
        angle = np.arctan2(zeta[6], zeta[5]) + noise * rng.normal()
        zeta[5:] = np.cos(angle), np.sin(angle)
    return _as_the_model_reads(loop, zeta)


def _in_view(loop: Loop, R, p) -> bool:
    return bool(se3._IMAGE(np.r_[R.ravel(), p][None], loop.truth)[1][0, 0] > 0.5)


def _error(loop: Loop, R, p) -> float:
    angle = float(np.arccos(np.clip((np.trace(R @ loop.goal[:3, :3].T) - 1) / 2, -1, 1)))
    return max(angle, float(np.linalg.norm(p - loop.goal[:3, 3])) / loop.target.radius)


def _result(reason: str, t: float, error: float, path: float, steps: int) -> np.ndarray:
    out = np.zeros(len(RESULTS))
    out[RESULTS.index("reason")], out[RESULTS.index("t")], out[RESULTS.index("error")] = REASONS.index(reason), t, error
    out[RESULTS.index("path_length")], out[RESULTS.index("steps")] = path, steps
    return out


def run_continuous(loop: Loop, H0: np.ndarray, tol: float = TOL, max_steps: int = 100_000) -> np.ndarray:
    """One continuous run (Dormand-Prince 5(4) on (R, p) under the law's twist at the exact image)."""
    R, p = H0[:3, :3].copy(), H0[:3, 3].copy()

    def rate(y):
        Ry = y[:9].reshape(3, 3)
        u = loop.twist(_sense(loop, Ry, y[9:], 0.0, None))
        if u is None:
            return None
        return np.r_[(se3._skew(u[3:]) @ Ry).ravel(), u[:3]]

    y, t, h, steps, path = np.r_[R.ravel(), p], 0.0, 1e-2, 0, 0.0
    k0 = rate(y)
    while True:
        R, p = y[:9].reshape(3, 3), y[9:]
        error = _error(loop, R, p)
        if error <= tol:
            return _result("converged", t, error, path, steps)
        if k0 is None:
            return _result("singular", t, error, path, steps)
        if t >= loop.t_max:
            return _result("time limit", t, error, path, steps)
        if steps >= max_steps:
            return _result("step limit", t, error, path, steps)
        h = min(h, loop.t_max - t)
        stages, ratio, ok = [k0], np.inf, False
        for i in range(1, 7):
            k = rate(y + h * sum(a * s for a, s in zip(se3._DP_A[i], stages, strict=False)))
            if k is None:
                break
            stages.append(k)
        if len(stages) == 7:
            y_new = se3._orthonormal(y + h * sum(a * s for a, s in zip(se3._DP_A[6], stages[:6], strict=True)))
            err = h * sum(e * s for e, s in zip(se3._DP_E, stages, strict=True))
            ratio = float(np.sqrt(np.mean((err / (1e-9 + 1e-6 * np.maximum(np.abs(y), np.abs(y_new)))) ** 2)))
            ok = ratio <= 1 and _in_view(loop, y_new[:9].reshape(3, 3), y_new[9:])
        if ok:
            path += float(np.linalg.norm(y_new[9:] - y[9:]))
            t, y, steps = t + h, y_new, steps + 1
            k0 = rate(y)
        if ok or ratio > 1:                             # the error estimate's step
            h *= min(5.0, max(0.2, 0.9 * max(ratio, 1e-10) ** -0.2)) if np.isfinite(ratio) else 0.25
        else:
            h *= 0.5                                    # accurate, but it left V: shorten
        if h < 1e-12 * max(1.0, t):
            return _result("left view", t, _error(loop, y[:9].reshape(3, 3), y[9:]), path, steps)


def _held(R: np.ndarray, p: np.ndarray, u: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """Rows (len(taus), 12) of the poses the twist u held tau from (R, p) reaches (an exact motion)."""
    w = u[3:]
    angle = float(np.linalg.norm(w))
    K = se3._skew(w / angle) if angle > 0 else np.zeros((3, 3))
    a = taus * angle
    rot = np.eye(3) + np.sin(a)[:, None, None] * K + (1 - np.cos(a))[:, None, None] * (K @ K)
    return np.concatenate([(rot @ R).reshape(-1, 9), p + taus[:, None] * u[:3]], axis=1)


def _certified(loop: Loop, H: np.ndarray, u: np.ndarray, period: float) -> np.ndarray:
    """The navigation-function laws' hold certificate: u halved (up to 30 times) until the model's pose H, moved
    by u held the period, stays in V at every substep without phi rising at its end."""
    m = loop.model
    phi0 = se3._LAW(_row(H), m._target, m._goal_input)[0][0, 0]
    taus = period * np.arange(1, SUBSTEPS + 1) / SUBSTEPS
    for _ in range(30):
        rows = _held(H[:3, :3], H[:3, 3], u, taus)
        inside = se3._IMAGE(rows, m._target)[1][:, 0] > 0.5
        if inside.all() and se3._LAW(rows[-1:], m._target, m._goal_input)[0][0, 0] <= phi0:
            return u
        u = u / 2
    return np.zeros(6)


def run_sampled(loop: Loop, H0: np.ndarray, seed: int, tol: float = TOL) -> np.ndarray:
    """One sampled run: a frame each period (delayed, noisy), its twist held one period exactly.  The pose the model
    reads from a delayed frame is brought to the present along the twists held since (known input); nf's and
    nf-paper's twist is certified on the model first, as navservo's image servo certifies its held commands."""
    pert = loop.perturbation
    if pert.rate is None:
        raise ValueError("run_sampled: the perturbation has no camera rate (a continuous column)")
    period, rng = 1.0 / pert.rate, np.random.default_rng(seed)
    R, p = H0[:3, :3].copy(), H0[:3, 3].copy()
    frames = [_sense(loop, R, p, pert.noise, rng)] * (pert.delay + 1)
    t, steps, path, within = 0.0, 0, 0.0, 0
    need = max(1, int(round(SETTLE / period)))
    taus = period * np.arange(1, SUBSTEPS + 1) / SUBSTEPS
    u, commands = np.zeros(6), [np.zeros(6)] * pert.delay     # the twists held since the frame in use
    before = np.zeros(6)                                      # the twist held between the last two frames in use
    filt = loop.pose_filter() if loop.law.endswith("-ekf") else None
    while True:
        error = _error(loop, R, p)
        if error <= tol:
            within += 1
            if within >= need:
                return _result("converged", t - (need - 1) * period, error, path, steps)
        else:
            within = 0
        if t >= loop.t_max:
            return _result("time limit", t, error, path, steps)
        if filt is None:
            H = loop.read(frames[0])
        else:
            if filt.H is not None:
                filt.predict(before, period)
            H = filt.update(frames[0])
        twist = None
        if H is not None:
            for held in commands:                      # the twists held since that frame: to the present
                H = se3.homogeneous(_held(H[:3, :3], H[:3, 3], held, np.array([period])))[0]
            twist = loop.command(H, frames[0])
            if twist is not None and loop.base in ("nf", "nf-paper"):
                twist = _certified(loop, H, twist, period)
        u = u if twist is None else twist               # a frame the law cannot read: hold the last command
        before = commands[0] if pert.delay else u
        commands = (commands + [u])[1:] if pert.delay else commands
        rows = _held(R, p, u, taus)
        inside = se3._IMAGE(rows, loop.truth)[1][:, 0] > 0.5
        if not inside.all():
            j = int(np.argmin(inside))
            Rj, pj = rows[j, :9].reshape(3, 3), rows[j, 9:]
            return _result("left view", t + taus[j], _error(loop, Rj, pj), path, steps)
        path += float(np.linalg.norm(period * u[:3]))
        R, p, t, steps = se3._orthonormal(rows[-1])[:9].reshape(3, 3), rows[-1, 9:], t + period, steps + 1
        frames = frames[1:] + [_sense(loop, R, p, pert.noise, rng)]


def _run_chunk(loop: Loop, chunk: np.ndarray) -> np.ndarray:
    """Results (n, len(RESULTS)) of a chunk of (H0 flattened (16), noise seed) rows."""
    out = np.empty((len(chunk), len(RESULTS)))
    tol = TOL if loop.perturbation.noise == 0 else max(TOL, 10 * loop.perturbation.noise)
    for i, row in enumerate(chunk):
        H0 = row[:16].reshape(4, 4)
        out[i] = (run_continuous(loop, H0, tol) if loop.perturbation.rate is None else
                  run_sampled(loop, H0, int(row[16]), tol))
    return out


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
                progress=None, scheduler=None) -> Comparison:
    """Run every law under every perturbation from the same n seeded starts; see the module's docstring."""
    n = _checks.whole(n, "n", 1)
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
        pilot = [Loop(law, PERTURBATIONS["none"], camera, target, ctrl.goal, 3000.0) for law in laws
                 if not (law.endswith("-ekf") and law[:-4] in laws)]
        step = Progress("compare-se3: pilot of the nominal rows", len(pilot) * min(PILOT, n), progress)
        results = _map([(lp, rows["uniform"][:PILOT]) for lp in pilot], workers, step, scheduler)
        medians = [np.median(r[r[:, 0] == 0, 1]) for r in results if (r[:, 0] == 0).any()]
        time_limit = TIME_LIMIT_FACTOR * min(medians) if medians else 3000.0
    loops = [Loop(law, PERTURBATIONS[pert], camera, target, ctrl.goal, time_limit)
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
                      limits={"first-order": time_limit, "from pilot": from_pilot},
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
        f"sampled runs held there {SETTLE:g} s; time limit {limit:.4g} s ({how}). Continuous columns: "
        "Dormand-Prince 5(4); sampled (30 Hz, delay, noise): the twist held a period, "
        f"V checked at {SUBSTEPS} points of it. rotation 180: the goal's position turned "
        "150-180 degrees about the optical axis.", "",
        f"Run time: {comparison.wall_seconds or float('nan'):.0f} s on {os.cpu_count()} cores.", "",
        comparison.to_markdown()])


def write_tables(camera, target, goal, comparison: Comparison, out) -> list[Path]:
    """comparison.csv and comparison.md in folder ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    md = out / "comparison.md"
    write_atomic(md, report(camera, target, goal, comparison).encode())
    return [comparison.to_csv(out / "comparison.csv"), md]


__all__ = ["compare_se3", "load_problem", "write_tables", "report", "PERTURBATIONS", "LAWS", "COLUMNS"]
