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
from .options import PLANTS, Options
from .parallel import Progress, run_jobs
from .registry import Law
from .results import Trajectory, staged, write_atomic
from .simulate import random_starts

OPTIONS = list(registry.COMPARE_OPTIONS)
RESULTS = list(registry.COMPARE_RESULTS)
REASONS = list(registry.END_REASONS)
COLUMNS = ("controller", "plant", "perturbation", "n", "success_rate", "left_view_rate", "stall_rate",
           "singular_rate", "diverged_rate", "time_limit_rate", "median_time", "p95_time", "median_path_length")
#: The laws of the comparison by name (see navservo.registry.LAWS).
LAWS: dict[str, Law] = {law.name: law for law in registry.LAWS}
#: The rows of the comparison: a law with the pose estimator it runs on camera frames (a single
#: frame's c^-1, or an extended Kalman filter over frames, registry.ESTIMATORS).
VARIANTS: dict[str, tuple[str, str]] = {**{name: (name, "frame") for name in LAWS},
                                        **{f"{name}-ekf": (name, "ekf") for name in LAWS}}
#: The comparison's success criterion and integrator: the simulator's Options, but success at
#: |q - q*| <= 1e-3 within 3000 s.
BASE = Options(tol=1e-3, t_max=3000.0)
#: The loop's settings shared by every law (from ``BASE``).
SETTINGS = {k: getattr(BASE, k) for k in ("tol", "t_max", "max_steps", "rtol", "atol", "h0", "substeps")}


@dataclass(frozen=True)
class Perturbation:
    """What differs from the nominal loop: the model's focal length and feature spacing
    (as factors of the true ones), image noise sigma (image units), the camera rate in Hz
    (None: continuous), a delay in frames, and a limit on the command's norm (None: none)."""

    name: str
    focal: float = 1.0
    spacing: float = 1.0
    noise: float = 0.0
    rate: float | None = None
    delay: int = 0
    umax: float | None = None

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
]}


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
    options: np.ndarray

    def _call(self, x0, out, t, x, u) -> int:
        return _ext.camera_loop(self.function, np.ascontiguousarray(x0), self.truth, self.model, self.goal,
                                self.zstar, self.qstar, self.goal_q, self.options, out, t, x, u)

    def run(self, x0: np.ndarray) -> np.ndarray:
        """Results (n, len(RESULTS)) for rows x0 = (q0, qdot0, noise seed)."""
        return self.runner()(x0)

    def runner(self):
        """``run`` as a function of the rows alone that carries only the loop's arrays (a light task for a
        cluster worker: no controller to rebuild)."""
        return functools.partial(_run_loop, self.function, self.truth, self.model, self.goal, self.zstar, self.qstar,
                                 self.goal_q, self.options)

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
                          u=u[:m].copy(), one_minus_phi=omp, converged=reason == "converged",
                          final_error=float(r["error"]), reason=reason, plant=self.plant,
                          qdot=x[:m, 3:].copy() if self.plant == "second-order" else None, steps=int(r["steps"]),
                          evaluations=int(r["evals"]), path_length=float(r["path_length"]),
                          options={"law": self.law, "perturbation": self.perturbation.name,
                                   **dict(zip(OPTIONS, self.options.tolist(), strict=True))})


def _run_loop(function, truth, model, goal, zstar, qstar, goal_q, options, x0: np.ndarray) -> np.ndarray:
    out = np.empty((len(x0), len(RESULTS)))
    _ext.camera_loop(function, np.ascontiguousarray(x0), truth, model, goal, zstar, qstar, goal_q, options, out,
                     np.empty(0), np.empty(0), np.empty(0))
    return out


def _believed(camera: Camera, edge: Edge, goal, controller: EdgeController, spec: Law) -> EdgeController:
    """The controller a law computes with, from its model of the camera and the edge: for "nf" the
    problem's controller (its metric; gain and inertia by their rules on the model unless the
    controller fixes them), the paper's metric for the others."""
    if spec.name != "nf":
        return EdgeController(camera, edge, goal, spec.k or controller.k, controller.blowup, metric="identity",
                              gain=spec.gain)
    return EdgeController(camera, edge, goal, controller.k, controller.blowup, metric=controller.metric,
                          gain=None if controller.gain_rule else controller.gain,
                          inertia=None if controller.inertia_rule else controller.inertia)


def law_gain(controller: EdgeController, law: str) -> float:
    """The gain of ``law`` on the true model of ``controller``'s problem."""
    return _believed(controller.camera, controller.edge, controller.goal, controller, LAWS[VARIANTS[law][0]]).gain


def make_loop(controller: EdgeController, law: str, plant: str = "first-order",
              perturbation: str | Perturbation = "none") -> Loop:
    """The loop of ``law`` (a key of VARIANTS) on the problem of ``controller`` (its camera, edge,
    goal, k and blow-up), on ``plant``, under ``perturbation`` (a key of PERTURBATIONS)."""
    if not isinstance(controller, EdgeController):
        raise ValueError(f"controller: expected a navservo.EdgeController, got {type(controller).__name__}")
    _checks.choice(law, "law", VARIANTS)
    _checks.choice(plant, "plant", PLANTS)
    if isinstance(perturbation, str):
        _checks.choice(perturbation, "perturbation", PERTURBATIONS)
        perturbation = PERTURBATIONS[perturbation]
    camera, edge = perturbation.model(controller.camera, controller.edge)
    zstar = controller.goal_image
    qstar = pose_from_image(camera, edge, zstar)
    spec, estimator = LAWS[VARIANTS[law][0]], VARIANTS[law][1]
    believed = _believed(camera, edge, qstar, controller, spec)
    opt = dict(SETTINGS, law=registry.LAWS.index(spec), estimator=registry.ESTIMATORS.index(estimator),
               plant=PLANTS.index(plant), metric=registry.METRICS.index(believed.metric), inertia=believed.inertia,
               gain=believed.sampled_gain(perturbation.rate, plant) if perturbation.rate else believed.gain,
               damping=spec.damping,
               hold=1.0 / perturbation.rate if perturbation.rate else 0.0, delay=perturbation.delay,
               noise=perturbation.noise, umax=perturbation.umax or 0.0, tol=perturbation.tolerance,
               scale=controller.compiled.scale, metric_scale=believed.compiled.scale)
    return Loop(law, plant, perturbation, controller, believed.compiled.function, controller.compiled.geometry,
                geometry_vector(camera, edge), believed.compiled.goal_input, np.array(zstar), np.array(qstar),
                controller.goal, np.array([float(opt[k]) for k in OPTIONS]))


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

    def reasons(self, key) -> np.ndarray:
        return np.array([REASONS[int(r)] for r in self.outcomes[key][:, RESULTS.index("reason")]])

    def row(self, key) -> dict:
        law, plant, pert = key
        res, why = self.outcomes[key], self.reasons(key)
        ok = why == "converged"
        t, path = res[ok, RESULTS.index("t")], res[ok, RESULTS.index("path_length")]
        rate = {name: float(np.mean(why == name)) for name in REASONS}
        def pct(a, q):
            return (float(np.percentile(a, q)) if len(a) else float("nan"))
        return {"controller": law, "plant": plant, "perturbation": pert, "n": len(why),
                "success_rate": rate["converged"], "left_view_rate": rate["left view"],
                "stall_rate": rate["stalled"], "singular_rate": rate["singular"],
                "diverged_rate": rate["diverged"], "time_limit_rate": rate["time limit"] + rate["step limit"],
                "median_time": pct(t, 50), "p95_time": pct(t, 95), "median_path_length": pct(path, 50)}

    def table(self) -> list[dict]:
        return [self.row(key) for key in self.outcomes]

    def to_csv(self, path) -> Path:
        return _write_csv(self.table(), COLUMNS, path)

    def to_markdown(self, perturbations=None) -> str:
        """The table as Markdown: success and failure rates in %, times and paths of the successes."""
        head = "| controller | plant | perturbation | n | success % | left view % | stalled % | singular % | " \
               "median time | p95 time | median path |\n|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n"
        lines = [f"| {r['controller']} | {r['plant']} | {r['perturbation']} | {r['n']} | "
                 f"{100 * r['success_rate']:.1f} | {100 * r['left_view_rate']:.1f} | {100 * r['stall_rate']:.1f} | "
                 f"{100 * r['singular_rate']:.1f} | {r['median_time']:.3g} | {r['p95_time']:.3g} | "
                 f"{r['median_path_length']:.3g} |"
                 for r in self.table() if perturbations is None or r["perturbation"] in perturbations]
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


def compare(controller: EdgeController, n: int = 2000, *, seed: int = 0, laws=None, plants=PLANTS,
            perturbations=None, box=None, workers: int = 2, progress=None, scheduler=None) -> Comparison:
    """Run every law on every plant under every perturbation from the same n seeded starts.

    Starts are uniform in V within ``box`` (see ``random_starts``); second-order starts add
    velocities within the energy bound phi + |qdot|^2/2 < 1.  Results depend only on the
    seed (noise streams are seeded per start), not on where they run (``scheduler``: see
    ``parallel.run_chunks``).  A progress bar goes to stderr (``progress=None``: when stderr is a terminal or
    a notebook; True: also into a log, a line each tenth of the way).
    """
    n = int(n)
    if n < 1:
        raise ValueError(f"n: must be at least 1, got {n}")
    laws = list(VARIANTS) if laws is None else list(laws)
    perturbations = list(PERTURBATIONS) if perturbations is None else list(perturbations)
    loops = [make_loop(controller, law, plant, pert) for plant in plants for pert in perturbations for law in laws]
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
    step = Progress("compare", n * len(loops), progress)
    results = run_jobs([(starts[loop.plant], loop.runner()) for loop in loops], len(RESULTS), workers, step,
                       scheduler)
    outcomes = {(loop.law, loop.plant, loop.perturbation.name): res for loop, res in zip(loops, results, strict=True)}
    return Comparison(starts=starts, outcomes=outcomes, seed=seed)


def report(controller: EdgeController, comparison: Comparison) -> str:
    """Markdown: the problem, every law with its gains, the loop's settings, and the table."""
    g = controller.goal
    lines = [f"# navservo compare (seed {comparison.seed})", "",
             f"Problem: {controller.camera}, {controller.edge}, goal q* = ({g[0]:g}, {g[1]:g}, {g[2]:g}), "
             f"k = {controller.k:g}, blow-up {controller.blowup}.", "",
             "| law | gain | damping K_d (second order) | law |", "|---|---:|---:|---|"]
    lines += [f"| {name} | {law_gain(controller, name):.4g}{' (gain rule)' if law.gain is None else ''} | "
              f"{law.damping:g} | {law.description} |" for name, law in LAWS.items()]
    lines += ["", "Rows named `<law>-ekf` run that law on the pose of an extended Kalman filter over camera frames "
              "(known input, measurement noise the perturbation's sigma) instead of a single frame's c^-1; in "
              "continuous time every law sees the exact image, so those rows equal their law's."]
    lines += ["", f"Success: |q - q*| <= {SETTINGS['tol']:g} (lengths in units of the edge's feature span; "
              "and |qdot| <= the same, second order) within "
              f"t = {SETTINGS['t_max']:g} s; under image noise sigma the tolerance is {NOISE_TOLERANCE:g} sigma. "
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
    return (law, plant, pert), {name: make_loop(controller, name, plant, pert).trajectory(comparison.starts[plant][i])
                                for name in (law, "nf")}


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
                   "median_time", "p95_time")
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
        controller, plant = key
        why, t = self.reasons[key], self.times[key]
        ok = why == "converged"
        return {"controller": controller, "plant": plant, "n": len(why), "success_rate": float(np.mean(ok)),
                "goal_edge_not_in_view": float(np.mean(~self.goal_in_view[plant])),
                "left_view_rate": float(np.mean(why == "left view")),
                "median_time": float(np.median(t[ok])) if ok.any() else float("nan"),
                "p95_time": float(np.percentile(t[ok], 95)) if ok.any() else float("nan")}

    def table(self) -> list[dict]:
        return [self.row(key) for key in self.reasons]

    def to_csv(self, path) -> Path:
        return _write_csv(self.table(), POLYGON_COLUMNS, path)

    def to_markdown(self) -> str:
        head = ("| controller | plant | n | success % | goal edge not in view % | left view % | median time | "
                "p95 time |\n|---|---|---:|---:|---:|---:|---:|---:|\n")
        return head + "\n".join(
            f"| {r['controller']} | {r['plant']} | {r['n']} | {100 * r['success_rate']:.1f} | "
            f"{100 * r['goal_edge_not_in_view']:.1f} | {100 * r['left_view_rate']:.1f} | {r['median_time']:.3g} | "
            f"{r['p95_time']:.3g} |" for r in self.table()) + "\n"


def compare_polygon(hybrid, n: int = 2000, *, seed: int = 0, laws=None, plants=PLANTS, workers: int = 2,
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
    laws = list(LAWS) if laws is None else list(laws)
    for law in laws:
        _checks.choice(law, "laws", LAWS)
    goal_edge = hybrid.palette[hybrid.goal_edge]
    rng = np.random.default_rng(seed)
    starts, seen, reasons, times = {}, {}, {}, {}
    for plant in plants:
        s = random_starts(hybrid, n, rng, None, plant)
        starts[plant] = np.zeros((n, 7))
        starts[plant][:, :s.shape[1]] = s
        starts[plant][:, 6] = rng.integers(0, 2**52, n)
        seen[plant] = goal_edge.visible(s[:, :3])
    loops = [make_loop(goal_edge, law, plant) for plant in plants for law in laws]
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
        f"# navservo compare-polygon (seed {comparison.seed})", "",
        f"Problem: {hybrid.polygon}, {hybrid.camera}, goal edge {hybrid.goal_edge} at q* = "
        f"({g[0]:g}, {g[1]:g}, {g[2]:g}), k = {hybrid.k:g}, metric {hybrid.metric}.", "",
        f"Starts uniform over the poses of {hybrid.start_box} where some edge is in view. The hybrid servo "
        "runs on every edge; each other law runs on the goal edge alone (continuous control, exact image) and "
        "cannot act where the goal edge is not in view. Success: |q - q*| <= "
        f"{SETTINGS['tol']:g} within t = {SETTINGS['t_max']:g} s.", "", comparison.to_markdown()])
