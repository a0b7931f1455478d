"""The navigation-function servo against classical IBVS and PBVS, on the same problem and starts.

Every law runs in one compiled camera loop (runtime/c/camera_loop.c): the plant moves
with the true camera and edge; the law sees the image (with noise, a frame late, sampled,
as a perturbation says) and estimates pose and interaction matrix from it with its own
model, which a perturbation may get wrong.  Laws and their gains are in ``LAWS`` (declared
in ``navservo.registry``, each one C function in runtime/c/laws.c); the perturbations in
``PERTURBATIONS``.

Under a wrong calibration the image edge stays where the sensor puts it, so a wrong focal
length f' comes with the half-angle atan(zE / f'); the goal is taught as an image z*, and a
model's goal pose is c'^-1(z*).  Every law that converges converges to the true goal, since
z = z* there; what a wrong model changes is whether it gets there.
"""

from __future__ import annotations

import csv
import functools
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _checks, _ext, registry
from .controller import EdgeController
from .geometry import Camera, Edge, geometry_vector, pose_from_image, sense
from .options import Options, plant_members
from .parallel import Progress, run_jobs
from .registry import IMAGE_SERVO_PLANTS as PLANTS
from .registry import SERVO_PLANTS, Law
from .results import Trajectory, provenance, staged, write_atomic
from .simulate import random_starts

RESULTS = list(registry.COMPARE_RESULTS)
REASONS = list(registry.END_REASONS)
COLUMNS = ("controller", "plant", "perturbation", "n", "success_rate", "left_view_rate", "stall_rate",
           "singular_rate", "diverged_rate", "time_limit_rate", "stopped_rate", "no_progress_rate", "median_time",
           "p95_time", "median_path_length", "median_reversals")
#: The laws of the comparison by name (see navservo.registry.LAWS).
LAWS: dict[str, Law] = {law.name: law for law in registry.LAWS}
#: The rows of the comparison: a law with the pose estimator it runs on camera frames (a single
#: frame's c^-1, or an extended Kalman filter over frames, registry.ESTIMATORS).
VARIANTS: dict[str, tuple[str, str]] = {**{name: (name, "frame") for name in LAWS},
                                        **{f"{name}-ekf": (name, "ekf") for name in LAWS}}
#: The comparison's success criterion and integrator: the simulator's Options, but success at
#: |q - q*| <= 1e-3 (within the time limit; 3000 s in the pilot that sets it).
BASE = Options(tol=1e-3, t_max=3000.0)
#: The loop's settings shared by every law (from ``BASE``).
SETTINGS = {k: getattr(BASE, k) for k in ("tol", "t_max", "max_steps", "rtol", "atol", "h0", "substeps")}
#: A sampled run has converged once it has stayed within the tolerance this long (seconds of frames;
#: its time to goal the first of them).  Continuous runs converge at the first entry (the flows are exact).
SETTLE = 1.0
#: The default time limit: this many times the fastest law's nominal median time on the problem (per
#: plant), measured by a pilot of the nominal rows on the first PILOT starts.
TIME_LIMIT_FACTOR = 50.0
PILOT = 200
#: A sampled run is "stopped" once its servo has waited, the body at rest, for this share of the time
#: limit, and has made "no progress" when, over a window of this share, its least pose error did not
#: fall or fell at a rate that would reach the tolerance only after the time limit.
STOP_SHARE, PROGRESS_SHARE = 0.1, 0.2


@dataclass(frozen=True)
class Limits:
    """When a run of the comparison ends (seconds): the time limit, the settling window, and the waits
    before "stopped" and "no progress" (0: never)."""

    t_max: float
    settle: float = SETTLE
    stop_after: float = 0.0
    progress_window: float = 0.0

    @classmethod
    def of(cls, time_limit: float, settle: float = SETTLE) -> Limits:
        """The limits that follow from a time limit (its shares STOP_SHARE and PROGRESS_SHARE)."""
        time_limit = _checks.positive_scalar(time_limit, "time_limit")
        settle = _checks.finite_scalar(settle, "settle")
        if settle < 0:
            raise ValueError(f"settle: must be >= 0 seconds, got {settle:g}")
        return cls(time_limit, settle + 0.0, STOP_SHARE * time_limit, PROGRESS_SHARE * time_limit)   # -0 as 0

    def describe(self) -> str:
        return (f"time limit {self.t_max:.4g} s, settled after {self.settle:g} s within tolerance, \"stopped\" after "
                f"{self.stop_after:.3g} s waiting at rest, \"no progress\" checked over {self.progress_window:.3g} s "
                "windows, its least error not falling fast enough to reach the tolerance within the limit")


#: The pilot's limits: the comparison's before it knows the problem's times.
PILOT_LIMITS = Limits(BASE.t_max)


@dataclass(frozen=True)
class Perturbation:
    """What differs from the nominal loop: the model's focal length and feature spacing
    (as factors of the true ones), image noise sigma (image units), the camera rate in Hz
    (None: continuous), a delay in frames, a limit on the command's norm (None: none); and the
    unicycle's: its mount turned by ``mount`` radians (the camera on the base, or with the camera
    fixed the body on the base), unknown to the law, and its
    wheels ``speed`` times the model's (the true (v, omega) over the commanded)."""

    name: str
    focal: float = 1.0
    spacing: float = 1.0
    noise: float = 0.0
    rate: float | None = None
    delay: int = 0
    umax: float | None = None
    mount: float = 0.0
    speed: float = 1.0

    @property
    def unicycle_only(self) -> bool:
        """Whether it perturbs what only a unicycle has (its mount, its wheels)."""
        return self.mount != 0.0 or self.speed != 1.0

    def applies(self, plant: str) -> bool:
        return plant in registry.UNICYCLES or not self.unicycle_only

    @property
    def tolerance(self) -> float:
        """The pose (and speed) tolerance of success: no law settles closer than noise allows."""
        return max(SETTINGS["tol"], NOISE_TOLERANCE * self.noise)

    def model(self, camera: Camera, edge: Edge) -> tuple[Camera, Edge]:
        """The camera and edge the controllers believe in."""
        f = camera.focal_length * self.focal
        return (Camera(f, float(np.arctan(camera.image_edge / f)), camera.world_in_camera),
                Edge(tuple(p * self.spacing for p in edge.features), edge.frame))


#: Under image noise sigma, success means reaching |q - q*| <= NOISE_TOLERANCE sigma (if above tol).
NOISE_TOLERANCE = 10.0
CAMERA_RATE = 30.0
PERTURBATIONS = {p.name: p for p in [
    Perturbation("none"),
    Perturbation("focal +10%", focal=1.1), Perturbation("focal -10%", focal=0.9),
    Perturbation("focal +30%", focal=1.3), Perturbation("focal -30%", focal=0.7),
    Perturbation("spacing +10%", spacing=1.1), Perturbation("spacing -10%", spacing=0.9),
    Perturbation("spacing +30%", spacing=1.3),
    Perturbation("30 Hz focal +30%", focal=1.3, rate=CAMERA_RATE),
    Perturbation("30 Hz spacing +10%", spacing=1.1, rate=CAMERA_RATE),
    Perturbation("30 Hz", rate=CAMERA_RATE),
    Perturbation("10 Hz", rate=10.0),
    Perturbation("30 Hz limit 1", rate=CAMERA_RATE, umax=1.0),
    Perturbation("delay 1 frame", rate=CAMERA_RATE, delay=1),
    Perturbation("delay 2 frames", rate=CAMERA_RATE, delay=2),
    Perturbation("noise 0.001", rate=CAMERA_RATE, noise=1e-3),
    Perturbation("noise 0.003", rate=CAMERA_RATE, noise=3e-3),
    Perturbation("noise 0.01", rate=CAMERA_RATE, noise=1e-2),
    Perturbation("mount 2 deg", mount=float(np.radians(2.0))),
    Perturbation("speed gain +10%", speed=1.1),
]}


def drives(law: str, plant: str) -> bool:
    """Whether ``law`` (a key of VARIANTS) drives ``plant`` (registry.LAWS' plants)."""
    return plant in LAWS[VARIANTS[law][0]].plants


@dataclass
class Loop:
    """One law under one perturbation, ready to run: the inputs of the compiled camera loop."""

    law: str
    plant: str
    perturbation: Perturbation
    controller: EdgeController       # the true problem
    function: int                    # the law's navigation function (index in NAVIGATION_FUNCTIONS)
    truth: np.ndarray
    model: np.ndarray
    goal: np.ndarray
    zstar: np.ndarray
    qstar: np.ndarray
    goal_q: np.ndarray
    servo: dict                      # the members of nav_servo_options (registry.SERVO_OPTIONS)
    limits: dict                     # of nav_run_limits (registry.LIMITS)
    loop: dict                       # of nav_loop_options (registry.LOOP_OPTIONS)

    @property
    def options(self) -> dict:
        """Every compiled option of the loop, by name (servo, limits and loop's)."""
        return {**self.servo, **self.limits, **self.loop}

    @property
    def computes(self) -> tuple:
        """What the loop's results depend on: its law, plant and perturbation, and its estimator only under
        sampled control (in continuous time every law acts on the exact image's c^-1, so a ``<law>-ekf`` row
        computes its law's row)."""
        law = self.law if self.servo["hold"] > 0 else VARIANTS[self.law][0]
        return law, self.plant, self.perturbation.name

    def _call(self, x0, out, t, x, u) -> int:
        return _ext.camera_loop(self.function, self.servo, self.limits, self.loop, np.ascontiguousarray(x0),
                                self.truth, self.model, self.goal, self.zstar, self.qstar, self.goal_q, out, t, x, u)

    def run(self, x0: np.ndarray) -> np.ndarray:
        """Results (n, len(RESULTS)) for rows x0 = (q0, qdot0, noise seed)."""
        return self.runner()(x0)

    def runner(self):
        """``run`` as a function of the rows alone that carries only the loop's arrays (a light task for a
        cluster worker: no controller to rebuild)."""
        return functools.partial(_run_loop, self.function, self.servo, self.limits, self.loop, self.truth, self.model,
                                 self.goal, self.zstar, self.qstar, self.goal_q)

    def trajectory(self, x0: np.ndarray, samples: int = 2000) -> Trajectory:
        """One run from x0 = (q0, qdot0, seed), at most ``samples`` samples kept; z, phi and 1 - phi
        are those of the true state under the true problem, u the law's command."""
        t, x, u, out = np.empty(samples), np.empty((samples, 6)), np.empty((samples, 3)), np.empty((1, len(RESULTS)))
        m = self._call(x0[None, :], out, t, x, u)
        r = dict(zip(RESULTS, out[0].tolist(), strict=True))
        reason = REASONS[int(r["reason"])]
        q = x[:m, :3].copy()
        phi, omp, _ = self.controller.evaluate(q)
        return Trajectory(t=t[:m].copy(), q=q, z=sense(self.controller.camera, self.controller.edge, q), phi=phi,
                          u=u[:m, :registry.PLANT_INPUTS[self.plant]].copy(), one_minus_phi=omp,
                          converged=reason == "converged",
                          final_error=float(r["error"]), reason=reason, plant=self.plant,
                          qdot=x[:m, 3:].copy() if self.plant == "second-order" else None, steps=int(r["steps"]),
                          evaluations=int(r["evals"]), path_length=float(r["path_length"]),
                          options={"law": self.law, "perturbation": self.perturbation.name, **self.options})


def _run_loop(function, servo, limits, loop, truth, model, goal, zstar, qstar, goal_q, x0: np.ndarray) -> np.ndarray:
    out = np.empty((len(x0), len(RESULTS)))
    _ext.camera_loop(function, servo, limits, loop, np.ascontiguousarray(x0), truth, model, goal, zstar, qstar, goal_q,
                     out, np.empty(0), np.empty(0), np.empty(0))
    return out


def _believed(camera: Camera, edge: Edge, goal, controller: EdgeController, spec: Law) -> EdgeController:
    """The controller a law computes with, from its model of the camera and the edge: for "nf" the
    problem's controller (its metric; gain and inertia by their rules on the model unless the
    controller fixes them), and for "nf-down" (the unicycle's nf, its mode down alone); the paper's metric
    for the others."""
    if spec.name not in ("nf", "nf-down"):
        return EdgeController(camera, edge, goal, spec.k or controller.k, controller.blowup, metric="identity",
                              gain=spec.gain)
    return EdgeController(camera, edge, goal, controller.k, controller.blowup, metric=controller.metric,
                          gain=None if controller.gain_rule else controller.gain,
                          inertia=None if controller.inertia_rule else controller.inertia)


def law_gain(controller: EdgeController, law: str) -> float:
    """The gain of ``law`` on the true model of ``controller``'s problem."""
    return _believed(controller.camera, controller.edge, controller.goal, controller, LAWS[VARIANTS[law][0]]).gain


def make_loop(controller: EdgeController, law: str, plant: str = "first-order",
              perturbation: str | Perturbation = "none", limits: Limits = PILOT_LIMITS, camera: str = "onboard",
              mount=(0.0, 0.0, 0.0)) -> Loop:
    """The loop of ``law`` (a key of VARIANTS) on the problem of ``controller`` (its camera, edge,
    goal, k and blow-up), on ``plant``, under ``perturbation`` (a key of PERTURBATIONS), ending by
    ``limits``; the unicycle's ``camera`` and ``mount`` (the law's model of it; the true camera is turned by
    the perturbation's mount)."""
    if not isinstance(controller, EdgeController):
        raise ValueError(f"controller: expected a navservo.EdgeController, got {type(controller).__name__}")
    _checks.choice(law, "law", VARIANTS)
    _checks.choice(plant, "plant", PLANTS)
    if not drives(law, plant):
        raise ValueError(f"law: {law!r} does not drive the {plant} plant")
    if isinstance(perturbation, str):
        _checks.choice(perturbation, "perturbation", PERTURBATIONS)
        perturbation = PERTURBATIONS[perturbation]
    if not perturbation.applies(plant):
        raise ValueError(f"perturbation: {perturbation.name!r} perturbs a unicycle, not the {plant} plant")
    base = Options.make(plant=plant, camera=camera, mount=mount)         # camera, mount: the unicycle's
    mount = base.mount
    model_camera, model_edge = perturbation.model(controller.camera, controller.edge)
    zstar = controller.goal_image
    qstar = pose_from_image(model_camera, model_edge, zstar)
    spec, estimator = LAWS[VARIANTS[law][0]], VARIANTS[law][1]
    believed = _believed(model_camera, model_edge, qstar, controller, spec)
    servo = dict(law=spec.name, estimator=estimator, plant=plant, metric=believed.metric,
                 inertia=float(believed.inertia),
                 gain=float(believed.sampled_gain(perturbation.rate, plant) if perturbation.rate else believed.gain),
                 damping=float(spec.damping), umax=float(perturbation.umax or 0.0),
                 hold=1.0 / perturbation.rate if perturbation.rate else 0.0, delay=int(perturbation.delay),
                 noise=float(perturbation.noise), substeps=int(SETTINGS["substeps"]),
                 metric_scale=float(believed.compiled.scale), **plant_members(base.camera, mount))
    run = dict(tol=float(perturbation.tolerance), t_max=float(limits.t_max), max_steps=int(SETTINGS["max_steps"]),
               rtol=float(SETTINGS["rtol"]), atol=float(SETTINGS["atol"]), h0=float(SETTINGS["h0"]),
               scale=float(controller.compiled.scale))
    loop = dict(settle=float(limits.settle), stop_after=float(limits.stop_after),
                progress_window=float(limits.progress_window), true_mount_theta=mount[0] + perturbation.mount,
                true_mount_x=mount[1], true_mount_y=mount[2], speed_gain=float(perturbation.speed))
    return Loop(law, plant, perturbation, controller, believed.compiled.function, controller.compiled.geometry,
                geometry_vector(model_camera, model_edge), believed.compiled.goal_input, np.array(zstar),
                np.array(qstar), controller.goal, servo, run, loop)


def _write_csv(rows: list[dict], columns, path) -> Path:
    """rows as CSV with these columns, numbers to 6 significant digits, written atomically."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return write_atomic(Path(path), buf.getvalue().encode())


@dataclass
class Comparison:
    """Outcomes of every (law, plant, perturbation) from the same starts."""

    starts: dict                     # plant -> (n, 7) q0, qdot0 and the noise seed of each start
    outcomes: dict                   # (law, plant, perturbation) -> (n, len(RESULTS)) results
    seed: int = 0
    limits: dict | None = None       # plant -> Limits the runs ended by
    unicycle: dict | None = None     # the unicycle's camera and mount (make_loop's), if it ran
    wall_seconds: float | None = None  # how long the runs took, where the comparison records it (compare-se3)

    def reasons(self, key) -> np.ndarray:
        return np.array([REASONS[int(r)] for r in self.outcomes[key][:, RESULTS.index("reason")]])

    def row(self, key) -> dict:
        law, plant, pert = key
        res, why = self.outcomes[key], self.reasons(key)
        ok = why == "converged"
        t, path = res[ok, RESULTS.index("t")], res[ok, RESULTS.index("path_length")]
        turns = res[ok, RESULTS.index("reversals")]
        rate = {name: float(np.mean(why == name)) for name in REASONS}
        def pct(a, q):
            return (float(np.percentile(a, q)) if len(a) else float("nan"))
        return {"controller": law, "plant": plant, "perturbation": pert, "n": len(why),
                "success_rate": rate["converged"], "left_view_rate": rate["left view"],
                "stall_rate": rate["stalled"], "singular_rate": rate["singular"],
                "diverged_rate": rate["diverged"], "time_limit_rate": rate["time limit"] + rate["step limit"],
                "stopped_rate": rate["stopped"], "no_progress_rate": rate["no progress"],
                "median_time": pct(t, 50), "p95_time": pct(t, 95), "median_path_length": pct(path, 50),
                "median_reversals": pct(turns, 50)}

    def table(self) -> list[dict]:
        return [self.row(key) for key in self.outcomes]

    def to_csv(self, path) -> Path:
        return _write_csv(self.table(), COLUMNS, path)

    def to_markdown(self, perturbations=None) -> str:
        """The table as Markdown: success and failure rates in %, times and paths of the successes."""
        rows = [r for r in self.table() if perturbations is None or r["perturbation"] in perturbations]
        turns = any(r["plant"] in registry.UNICYCLES for r in rows)     # a unicycle's direction reversals
        head = ("| controller | plant | perturbation | n | success % | left view % | stalled % | singular % | "
                "time limit % | stopped % | no progress % | median time | p95 time | median path |"
                + (" median reversals |" if turns else "") + "\n"
                "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
                + ("---:|" if turns else "") + "\n")
        lines = [f"| {r['controller']} | {r['plant']} | {r['perturbation']} | {r['n']} | "
                 f"{100 * r['success_rate']:.1f} | {100 * r['left_view_rate']:.1f} | {100 * r['stall_rate']:.1f} | "
                 f"{100 * r['singular_rate']:.1f} | {100 * r['time_limit_rate']:.1f} | {100 * r['stopped_rate']:.1f} | "
                 f"{100 * r['no_progress_rate']:.1f} | {r['median_time']:.3g} | {r['p95_time']:.3g} | "
                 f"{r['median_path_length']:.3g} |" + (_reversals(r) if turns else "") for r in rows]
        return head + "\n".join(lines) + "\n"

    def example(self):
        """(key of a classical loop, start index) where that law leaves the view and the
        navigation function converges from the same start (nominal first order first; of
        those starts, the one the classical law holds longest).  None if there is none."""
        keys = sorted(self.outcomes, key=lambda k: (k[2] != "none", k[1] != "first-order"))
        for law, plant, pert in keys:
            nf = ("nf", plant, pert)
            if law == "nf" or nf not in self.outcomes:
                continue
            lost = np.flatnonzero((self.reasons((law, plant, pert)) == "left view") & (self.reasons(nf) == "converged"))
            if len(lost):
                t = self.outcomes[(law, plant, pert)][lost, RESULTS.index("t")]
                return (law, plant, pert), int(lost[np.argmax(t)])
        return None


def _plants(plants, options) -> list:
    """plants (a name or names, each one of options, repeats dropped), checked: at least one."""
    plants = list(dict.fromkeys([plants] if isinstance(plants, str) else plants))
    if not plants:
        raise ValueError("plants: give at least one plant")
    for plant in plants:
        _checks.choice(plant, "plants", options)
    return plants


def _laws(laws, options, plants: list) -> list:
    """laws (names of options; None: every one that drives one of plants), checked: each drives one of them."""
    laws = [law for law in options if any(drives(law, plant) for plant in plants)] if laws is None else list(laws)
    for law in laws:
        _checks.choice(law, "laws", options)
        if not any(drives(law, plant) for plant in plants):
            raise ValueError(f"laws: {law!r} drives none of the plants {', '.join(plants)}")
    return laws


def _reversals(row: dict) -> str:
    """A Markdown row's median reversals: a unicycle's, "-" for a plant without a direction of travel."""
    return f" {row['median_reversals']:.3g} |" if row["plant"] in registry.UNICYCLES else " - |"


def compare(controller: EdgeController, n: int = 2000, *, seed: int = 0, laws=None, plants=SERVO_PLANTS,
            perturbations=None, box=None, workers: int = 2, progress=None, scheduler=None,
            time_limit: float | None = None, settle: float = SETTLE, camera: str = "onboard",
            mount=(0.0, 0.0, 0.0)) -> Comparison:
    """Run every law on every plant it drives (``drives``) under every perturbation of that plant
    (``Perturbation.applies``) from the same n seeded starts.

    Starts are uniform in V within ``box`` (see ``random_starts``); second-order starts add
    velocities within the energy bound phi + |qdot|^2/2 < 1.  A sampled run converges once it has
    stayed within the tolerance ``settle`` seconds; ``time_limit`` (seconds; None: TIME_LIMIT_FACTOR
    times the fastest law's nominal median on each plant, from a pilot) also sets when a run is
    "stopped" or makes "no progress" (``Limits.of``).  ``camera`` and ``mount``: the unicycle's, as
    ``simulate`` takes them (on the unicycle plant only).  Results depend only on the seed (noise streams
    are seeded per start), not on where they run (``scheduler``: see ``parallel.run_chunks``).  A
    progress bar goes to stderr (``progress=None``: when stderr is a terminal or a notebook; True: also into a
    log, a line each tenth of the way).
    """
    n = int(n)
    if n < 1:
        raise ValueError(f"n: must be at least 1, got {n}")
    plants = _plants(plants, PLANTS)
    laws = _laws(laws, VARIANTS, plants)
    applies = [name for name, pert in PERTURBATIONS.items() if any(pert.applies(plant) for plant in plants)]
    perturbations = applies if perturbations is None else list(perturbations)
    for pert in perturbations:
        _checks.choice(pert, "perturbations", PERTURBATIONS)
        if not any(PERTURBATIONS[pert].applies(plant) for plant in plants):
            raise ValueError(f"perturbations: {pert!r} perturbs a unicycle, none of the plants {', '.join(plants)}")
    unicycle = dict(camera=camera, mount=mount)
    Options.make(plant="unicycle" if "unicycle" in plants else plants[0], **unicycle)     # checked before any work
    fixed = None if time_limit is None else Limits.of(time_limit, settle)
    Limits.of(1.0, settle)                                   # settle checked before any work
    rng = np.random.default_rng(seed)
    # second-order starts within the energy bound phi + |qdot|^2/2 < 1 of a unit mass and the paper's
    # phi (k = 4), whatever laws run
    unit_mass = EdgeController(controller.camera, controller.edge, controller.goal, 4.0, controller.blowup,
                               metric="identity", gain=1.0)
    starts = {}
    for plant in plants:
        s = random_starts(unit_mass, n, rng, box, plant)
        starts[plant] = np.zeros((n, 7))
        starts[plant][:, :s.shape[1]] = s
        starts[plant][:, 6] = rng.integers(0, 2**52, n)
    on = {plant: unicycle if plant == "unicycle" else {} for plant in plants}
    limits = {plant: fixed for plant in plants} if fixed else _pilot(controller, laws, plants, starts, settle,
                                                                     workers, progress, scheduler, on)
    loops = [make_loop(controller, law, plant, pert, limits[plant], **on[plant]) for plant in plants
             for pert in perturbations for law in laws if drives(law, plant) and PERTURBATIONS[pert].applies(plant)]
    distinct: dict[tuple, Loop] = {}
    for loop in loops:                                       # each computation run once (Loop.computes)
        distinct.setdefault(loop.computes, loop)
    step = Progress("compare", n * len(distinct), progress)
    results = run_jobs([(starts[loop.plant], loop.runner()) for loop in distinct.values()], len(RESULTS), workers,
                       step, scheduler)
    computed = dict(zip(distinct, results, strict=True))
    outcomes = {(loop.law, loop.plant, loop.perturbation.name): computed[loop.computes].copy() for loop in loops}
    return Comparison(starts=starts, outcomes=outcomes, seed=seed, limits=limits,
                      unicycle=unicycle if "unicycle" in plants else None)


def _pilot(controller: EdgeController, laws, plants, starts: dict, settle: float, workers: int, progress,
           scheduler, on: dict) -> dict:
    """Per plant, the limits of TIME_LIMIT_FACTOR times the fastest nominal median: the nominal loop
    of each law (on a single frame: in continuous time the filtered rows equal it) from the first
    PILOT starts, within PILOT_LIMITS.  A plant where no law converged keeps PILOT_LIMITS' time."""
    base = sorted({VARIANTS[law][0] for law in laws}, key=list(LAWS).index)
    loops = [make_loop(controller, law, plant, "none", PILOT_LIMITS, **on[plant]) for plant in plants for law in base
             if drives(law, plant)]
    step = Progress("compare: pilot of the nominal rows", sum(min(PILOT, len(starts[lp.plant])) for lp in loops),
                    progress)
    results = run_jobs([(starts[lp.plant][:PILOT], lp.runner()) for lp in loops], len(RESULTS), workers, step,
                       scheduler)
    fastest = dict.fromkeys(plants, np.inf)
    for lp, res in zip(loops, results, strict=True):
        ok = res[:, RESULTS.index("reason")] == REASONS.index("converged")
        if ok.any():
            fastest[lp.plant] = min(fastest[lp.plant], float(np.median(res[ok, RESULTS.index("t")])))
    return {plant: Limits.of(min(TIME_LIMIT_FACTOR * fastest[plant], PILOT_LIMITS.t_max), settle)
            for plant in plants}


def report(controller: EdgeController, comparison: Comparison) -> str:
    """Markdown: the problem, every law that ran with its gains, the loop's settings, and the table."""
    g = controller.goal
    ran = {VARIANTS[law][0] for law, _, _ in comparison.outcomes}
    lines = [f"# navservo compare (seed {comparison.seed})", "", provenance() + ".", "",
             f"Problem: {controller.camera}, {controller.edge}, goal q* = ({g[0]:g}, {g[1]:g}, {g[2]:g}), "
             f"k = {controller.k:g}, blow-up {controller.blowup}.", ""]
    if comparison.unicycle:
        u = comparison.unicycle
        lines += [f"The unicycle: a differential-drive base, camera {u['camera']}, mount "
                  f"({', '.join(f'{float(v):g}' for v in u['mount'])}) (theta, x, y), forward along the base's +y; "
                  "its rows' path is the base's, and reversals count its changes of direction. \"mount 2 deg\": the "
                  f"true {'camera' if u['camera'] == 'onboard' else 'body'} turned 2 degrees further on the base, "
                  "unknown to the law; \"speed gain +10%\": "
                  "the true base runs 1.1 times the commanded (v, omega).", ""]
    lines += ["| law | gain | damping K_d (second order) | law |", "|---|---:|---:|---|"]
    lines += [f"| {name} | {law_gain(controller, name):.4g}{' (gain rule)' if law.gain is None else ''} | "
              f"{law.damping:g} | {law.description} |" for name, law in LAWS.items() if name in ran]
    lines += ["", "Rows named `<law>-ekf` run that law on the pose of an extended Kalman filter over camera frames "
              "(known input, measurement noise the perturbation's sigma) instead of a single frame's c^-1; in "
              "continuous time every law sees the exact image, so those rows equal their law's."]
    limits = comparison.limits or {}
    lines += ["", f"Success: |q - q*| <= {SETTINGS['tol']:g} (lengths in units of the edge's feature span; "
              "and |qdot| <= the same, second order), under sampled control held for the settling window (its "
              "time to goal the window's first frame), within the time limit; under image noise sigma the "
              f"tolerance is {NOISE_TOLERANCE:g} sigma. Unless given, the time limit is {TIME_LIMIT_FACTOR:g} times "
              f"the fastest law's nominal median time on the plant (a pilot of the nominal rows on {PILOT} starts); "
              f"a sampled run is \"stopped\" after {STOP_SHARE:g} of it with its servo waiting, the body at rest, "
              f"and makes \"no progress\" when, over a window of {PROGRESS_SHARE:g} of it, its least pose error did "
              "not fall, or fell at a rate that would reach the tolerance only after the time limit:",
              "", *[f"- {plant}: {limit.describe()}" for plant, limit in limits.items()], "",
              "Times and path lengths (of the body origin in the plane) are medians and 95th percentiles over "
              "the successful runs. Noise and delay rows run at the 30 Hz camera rate.", "",
              comparison.to_markdown()]
    return "\n".join(lines)


def write_tables(controller: EdgeController, comparison: Comparison, out) -> list[Path]:
    """comparison.csv and comparison.md (``report``) in folder ``out``."""
    out = Path(out)
    md = out / "comparison.md"
    write_atomic(md, report(controller, comparison).encode())
    return [comparison.to_csv(out / "comparison.csv"), md]


def example_trajectories(controller: EdgeController,
                         comparison: Comparison) -> tuple[tuple[str, str, str], dict[str, Trajectory]] | None:
    """For ``Comparison.example()``: (key, {law: Trajectory}) of the classical law and the
    navigation function from that start, or None."""
    found = comparison.example()
    if found is None:
        return None
    (law, plant, pert), i = found
    limits = (comparison.limits or {}).get(plant, PILOT_LIMITS)
    on = comparison.unicycle if plant == "unicycle" and comparison.unicycle else {}
    return (law, plant, pert), {name: make_loop(controller, name, plant, pert, limits, **on).trajectory(
                                    comparison.starts[plant][i]) for name in (law, "nf")}


def default_controller() -> EdgeController:
    """The comparison's default problem: f = 1, alpha = 45 deg, features (-0.5, 0, 0.5), goal (0, 0, 3)."""
    return EdgeController(Camera(), Edge())


def write_all(controller: EdgeController, comparison: Comparison, out) -> list[Path]:
    """Every output of ``navservo compare`` in folder ``out``: the tables (``write_tables``),
    success.png and, if ``Comparison.example()`` finds one, example.png (needs matplotlib)."""
    from . import plots

    out = Path(out)
    found = example_trajectories(controller, comparison)
    with staged(out) as stage:
        paths = [*write_tables(controller, comparison, stage), plots.success_figure(comparison, stage / "success.png")]
        if found is not None:
            key, runs = found
            paths.append(plots.example_figure(controller, key, runs, stage / "example.png"))
    return [out / p.name for p in paths]


#: The columns of the polygon comparison (``compare_polygon``, `navservo compare-polygon`).
POLYGON_COLUMNS = ("controller", "plant", "n", "success_rate", "goal_edge_not_in_view", "left_view_rate",
                   "time_limit_rate", "other_failure_rate", "median_time", "p95_time")
#: The ends of a run the polygon comparison's columns count; any other is an "other failure".
OUTCOME_COLUMNS = ["converged", "left view", "time limit", "step limit", "not in view"]
#: The hybrid servo's row in the polygon comparison.
HYBRID = "hybrid"


@dataclass
class PolygonComparison:
    """The hybrid servo of a polygon against every single-edge law run on the goal edge alone, from
    the same starts uniform over the poses where some edge is in view."""

    starts: dict                     # plant -> (n, 7) q0, qdot0 and the noise seed of each start
    goal_in_view: dict               # plant -> (n,) bool: the goal edge is in view at the start
    reasons: dict                    # (controller, plant) -> (n,) str, REASONS or "not in view"
    times: dict                      # (controller, plant) -> (n,) time at the end
    seed: int = 0

    def row(self, key) -> dict:
        """A row: the shares of the starts by how the runs ended (success, left view, time limit, other
        failures: with, for a single-edge law, the starts where the goal edge is not in view, they sum
        to 1), and the times of the runs that converged (NaN if none did)."""
        controller, plant = key
        why, t = self.reasons[key], self.times[key]
        ok = why == "converged"
        rate = {name: float(np.mean(why == name)) for name in REASONS}
        return {"controller": controller, "plant": plant, "n": len(why), "success_rate": rate["converged"],
                "goal_edge_not_in_view": float(np.mean(~self.goal_in_view[plant])),
                "left_view_rate": rate["left view"], "time_limit_rate": rate["time limit"] + rate["step limit"],
                "other_failure_rate": float(np.mean(~np.isin(why, OUTCOME_COLUMNS))),
                "median_time": float(np.median(t[ok])) if ok.any() else float("nan"),
                "p95_time": float(np.percentile(t[ok], 95)) if ok.any() else float("nan")}

    def table(self) -> list[dict]:
        return [self.row(key) for key in self.reasons]

    def to_csv(self, path) -> Path:
        return _write_csv(self.table(), POLYGON_COLUMNS, path)

    def to_markdown(self) -> str:
        """The table: how the runs ended, in % of the starts, and the times of those that converged
        ("-": none did)."""
        head = ("| controller | plant | n | success % | goal edge not in view % | left view % | time limit % | "
                "other failures % | median time | p95 time |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n")

        def seconds(v):
            return "-" if np.isnan(v) else f"{v:.3g}"
        return head + "\n".join(
            f"| {r['controller']} | {r['plant']} | {r['n']} | {100 * r['success_rate']:.1f} | "
            f"{100 * r['goal_edge_not_in_view']:.1f} | {100 * r['left_view_rate']:.1f} | "
            f"{100 * r['time_limit_rate']:.1f} | {100 * r['other_failure_rate']:.1f} | {seconds(r['median_time'])} | "
            f"{seconds(r['p95_time'])} |" for r in self.table()) + "\n"


def compare_polygon(hybrid, n: int = 2000, *, seed: int = 0, laws=None, plants=SERVO_PLANTS, workers: int = 2,
                    progress=None, scheduler=None) -> PolygonComparison:
    """The hybrid servo (continuous control) against each single-edge law of ``laws`` (default: every
    law, single-frame pose) on the goal edge alone, nominally, from n seeded starts uniform over
    the poses of ``hybrid.start_box`` where some edge is in view.  A single-edge law cannot act
    where the goal edge is not in view: those starts count against it ("not in view").  Success
    as in ``compare``: |q - q*| <= 1e-3 within 3000 s."""
    from .hybrid import HybridController
    from .simulate import run_starts

    if not isinstance(hybrid, HybridController):
        raise ValueError(f"hybrid: expected a navservo.HybridController, got {type(hybrid).__name__}")
    n = _checks.whole(n, "n", 1)
    plants = _plants(plants, SERVO_PLANTS)
    laws = _laws(laws, LAWS, plants)
    goal_edge = hybrid.palette[hybrid.goal_edge]
    rng = np.random.default_rng(seed)
    starts, seen, reasons, times = {}, {}, {}, {}
    for plant in plants:
        s = random_starts(hybrid, n, rng, None, plant)
        starts[plant] = np.zeros((n, 7))
        starts[plant][:, :s.shape[1]] = s
        starts[plant][:, 6] = rng.integers(0, 2**52, n)
        seen[plant] = goal_edge.visible(s[:, :3])
    loops = [make_loop(goal_edge, law, plant) for plant in plants for law in laws if drives(law, plant)]
    step = Progress("compare-polygon: single-edge laws", sum(int(seen[lp.plant].sum()) for lp in loops), progress)
    results = run_jobs([(starts[lp.plant][seen[lp.plant]], lp.runner()) for lp in loops], len(RESULTS), workers, step,
                       scheduler)
    for plant in plants:
        mc = run_starts(hybrid, starts[plant][:, :3 if plant == "first-order" else 6],
                        Options.make(BASE, plant=plant), workers, progress, f"compare-polygon: hybrid, {plant}",
                        scheduler=scheduler)
        reasons[(HYBRID, plant)], times[(HYBRID, plant)] = mc.reasons, mc.times
    for lp, res in zip(loops, results, strict=True):
        why = np.full(n, "not in view", dtype=object)
        why[seen[lp.plant]] = [REASONS[int(r)] for r in res[:, RESULTS.index("reason")]]
        t = np.full(n, np.nan)
        t[seen[lp.plant]] = res[:, RESULTS.index("t")]
        reasons[(lp.law, lp.plant)], times[(lp.law, lp.plant)] = why.astype(str), t
    return PolygonComparison(starts=starts, goal_in_view=seen, reasons=reasons, times=times, seed=seed)


def polygon_report(hybrid, comparison: PolygonComparison) -> str:
    """Markdown: the polygon, camera, goal and the table."""
    g = hybrid.goal
    return "\n".join([
        f"# navservo compare-polygon (seed {comparison.seed})", "", provenance() + ".", "",
        f"Problem: {hybrid.polygon}, {hybrid.camera}, goal edge {hybrid.goal_edge} at q* = "
        f"({g[0]:g}, {g[1]:g}, {g[2]:g}), k = {hybrid.k:g}, metric {hybrid.metric}.", "",
        f"Starts uniform over the poses of {hybrid.start_box} where some edge is in view. The hybrid servo "
        "runs on every edge; each other law runs on the goal edge alone (continuous control, exact image) and "
        "cannot act where the goal edge is not in view. Success: |q - q*| <= "
        f"{SETTINGS['tol']:g} within t = {SETTINGS['t_max']:g} s; time limit: still short of it then. Times are of "
        'the runs that converged ("-": none did).', "", comparison.to_markdown()])
