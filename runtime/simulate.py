"""Closed-loop simulation of an edge controller: kinematic and second-order plants, sampled control.

The whole trajectory is integrated in compiled code (generated/navservo_module.c, from
derive/templates/simulate.c.j2); Python only prepares inputs and wraps the result.

Plants and laws:
  first order   qdot = u,  u = -s(q) grad phi   (eq. 17; s = 1 for flow="exact",
                s = 1 / (1 - phi) for flow="barrier": the same orbits, traversed in bounded
                time even where |grad phi| < 1e-12 near the boundary of V)
  second order  qddot = tau,  tau = -grad phi - K_d qdot   (NOTES; energy phi + |qdot|^2/2
                never increases, so starts with energy below 1 keep the features in view;
                flow="barrier" rescales the whole vector field by 1 / (1 - phi): same orbits)
With flow="barrier" the time t is that flow's own clock.  Where phi is near 1 that clock
makes the second-order damping stiff (the plant is overdamped there); the integrator then
switches from Dormand-Prince 5(4) to the L-stable Rosenbrock method ROS2.
Every accepted integration step lies in V and does not increase phi (or the energy).
"""

from __future__ import annotations

import io
import json
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from . import _checks, _ext
from .controller import EdgeController
from .geometry import sense_all

OPTIONS = _ext.SIM_OPTIONS.split(",")
RESULTS = _ext.SIM_RESULTS.split(",")
REASONS = ("converged", "time limit", "step limit", "left V", "stalled")
FLOWS = ("barrier", "exact")
PLANTS = ("first-order", "second-order")


@dataclass
class Trajectory:
    """A simulated trajectory: samples (thinned evenly if long) and how it ended."""

    t: np.ndarray            # (M,) time
    q: np.ndarray            # (M, 3) configuration (theta, x, y)
    z: np.ndarray            # (M, 3) image of the features
    phi: np.ndarray          # (M,) navigation function
    u: np.ndarray            # (M, 3) control: velocity (first order) or torque (second order)
    one_minus_phi: np.ndarray  # (M,) 1 - phi, accurate near the boundary
    converged: bool
    final_error: float       # |q - q*| at the end
    reason: str              # one of REASONS
    plant: str = "first-order"
    qdot: np.ndarray | None = None  # (M, 3), second order only
    mode: np.ndarray | None = None  # (M,) active edge, hybrid control only
    switch_times: np.ndarray | None = None  # times of the switches, hybrid control only
    steps: int = 0
    evaluations: int = 0
    options: dict = field(default_factory=dict)

    def save(self, path) -> Path:
        """Save to .npz (exactly round-trips through ``Trajectory.load``)."""
        path = Path(path)
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        data["options"] = np.array(json.dumps(self.options, sort_keys=True))
        data = {k: v for k, v in data.items() if v is not None}
        buf = io.BytesIO()
        np.savez(buf, **data)
        _write_atomic(path, buf.getvalue())
        return path

    @classmethod
    def load(cls, path) -> Trajectory:
        with np.load(Path(path), allow_pickle=False) as d:
            kw = {k: d[k] for k in d.files}
        kw["converged"] = bool(kw["converged"])
        for k in ("steps", "evaluations"):
            kw[k] = int(kw[k])
        kw["final_error"] = float(kw["final_error"])
        kw["reason"], kw["plant"] = str(kw["reason"]), str(kw["plant"])
        kw["options"] = json.loads(str(kw["options"]))
        return cls(**kw)

    def to_csv(self, path) -> Path:
        """One row per sample: t, theta, x, y, [qdot], z1..3, phi, 1 - phi, u1..3."""
        cols = [("t", self.t), ("theta", self.q[:, 0]), ("x", self.q[:, 1]), ("y", self.q[:, 2])]
        if self.qdot is not None:
            cols += [("theta_dot", self.qdot[:, 0]), ("x_dot", self.qdot[:, 1]), ("y_dot", self.qdot[:, 2])]
        cols += [(f"z{i + 1}", self.z[:, i]) for i in range(3)]
        cols += [("phi", self.phi), ("one_minus_phi", self.one_minus_phi)]
        cols += [(f"u{i + 1}", self.u[:, i]) for i in range(3)]
        buf = io.StringIO()
        np.savetxt(buf, np.column_stack([c for _, c in cols]), delimiter=",", fmt="%.17g",
                   header=",".join(n for n, _ in cols), comments="")
        _write_atomic(Path(path), buf.getvalue().encode())
        return Path(path)


def _write_atomic(path: Path, data: bytes) -> None:
    """Write to a temporary name, then rename: an interrupted write leaves nothing half-written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    tmp.replace(path)


def _options(controller, plant="first-order", damping=1.0, *, flow="barrier", gain=1.0, rate=None, vmax=None,
             substeps=4, tol=1e-6, t_max=np.inf, max_steps=2_000_000, rtol=1e-8, atol=1e-11):
    """The simulator's option vector, validated; the defaults of every simulator option live here."""
    if not isinstance(controller, EdgeController):
        raise ValueError(f"controller: expected a navservo.EdgeController, got {type(controller).__name__}")
    _checks.choice(plant, "plant", PLANTS)
    _checks.choice(flow, "flow", FLOWS)
    vals = {}
    for name, value in [("gain", gain), ("damping", damping), ("tol", tol), ("t_max", t_max),
                        ("rtol", rtol), ("atol", atol), ("vmax", vmax), ("rate", rate)]:
        if value is None:
            continue
        x = np.inf if (name == "t_max" and value == np.inf) else _checks.finite_scalar(value, name)
        if not x > 0:
            raise ValueError(f"{name}: must be positive, got {x}")
        vals[name] = x
    for name, value in [("substeps", substeps), ("max_steps", max_steps)]:
        if int(value) < 1:
            raise ValueError(f"{name}: must be at least 1, got {value}")
    opt = dict(order=1.0 if plant == "first-order" else 2.0, flow=float(flow == "barrier"), gain=vals["gain"],
               damping=vals["damping"], vmax=vals.get("vmax", 0.0), hold=1.0 / vals["rate"] if "rate" in vals else 0.0,
               substeps=float(int(substeps)), tol=vals["tol"], t_max=vals["t_max"], max_steps=float(int(max_steps)),
               rtol=vals["rtol"], atol=vals["atol"], h0=1e-3)
    return np.array([opt[k] for k in OPTIONS], dtype=np.float64), dict(opt, plant=plant, flow=flow)


def _initial_state(controller, q0, qdot0, plant):
    q0 = _checks.vector(q0, "q0", 3)
    s = sense_all(controller._geometry, q0[None, :])
    if not s.visible[0]:
        raise ValueError(f"q0: outside the visible set V: {s.reason(0, controller.camera.image_edge)}")
    if plant == "first-order":
        if qdot0 is not None:
            raise ValueError("qdot0: only a second-order plant has an initial velocity")
        return np.concatenate([q0, np.zeros(3)])
    qd = np.zeros(3) if qdot0 is None else _checks.vector(qdot0, "qdot0", 3)
    kinetic, margin = 0.5 * float(qd @ qd), controller.one_minus_phi(q0)
    if not kinetic < margin:  # phi + |qdot|^2/2 < 1, judged without rounding phi to 1
        raise ValueError(f"qdot0: energy phi(q0) + |qdot0|^2/2 must be below 1, but |qdot0|^2/2 = {kinetic:.6g} "
                         f">= 1 - phi(q0) = {margin:.6g}; the features could leave the view")
    return np.concatenate([q0, qd])


def simulate(controller: EdgeController, q0, *, qdot0=None, damping=None, plant=None, max_samples=4000,
             **options) -> Trajectory:
    """Simulate the closed loop from q0 until |q - q*| <= tol (and |qdot| <= tol), or another end.

    controller: an EdgeController, or a HybridController (first order; the Trajectory then
    also has ``mode``, the active edge at each sample, and ``switch_times``).

    plant: "first-order" (default) or "second-order" (implied by qdot0 or damping).
    damping: K_d > 0 of the second-order law (default 1).
    options (defaults in brackets):
      flow ["barrier"]: the vector field divided by 1 - phi, or "exact" (u = -grad phi,
        eq. 17); same orbits, different clocks.  Under sampled control the held law of the
        second-order plant is always the exact one.
      rate [None]: sample rate in Hz of a zero-order hold (None: continuous control), with
        substeps [4] visibility checks per period.
      vmax [None]: saturate |u| (first order).  gain [1]: scales the law.
      tol [1e-6]: pose (and speed) tolerance of "converged".  t_max [inf], max_steps [2e6].
      rtol [1e-8], atol [1e-11]: local error tolerances of the continuous integrator.
    Ends with reason "converged", "time limit", "step limit", "left V" (sampled control only)
    or "stalled".  At most ``max_samples`` samples are kept, thinned evenly.
    """
    from .hybrid import HybridController, simulate_hybrid

    if isinstance(controller, HybridController):
        if qdot0 is not None or damping is not None or plant not in (None, "first-order"):
            raise ValueError("plant: the hybrid controller runs the first-order plant")
        return simulate_hybrid(controller, q0, max_samples=max_samples, **options)
    if plant is None:
        plant = "second-order" if qdot0 is not None or damping is not None else "first-order"
    damping = 1.0 if damping is None else damping
    opts, named = _options(controller, plant, damping, **options)
    x0 = _initial_state(controller, q0, qdot0, plant)
    cap = max(2, int(max_samples))
    t, x, phi, omp, u = np.empty(cap), np.empty((cap, 6)), np.empty(cap), np.empty(cap), np.empty((cap, 3))
    res = np.empty(len(RESULTS))
    fn = getattr(_ext, f"simulate_{controller._eval.name}")
    m = fn(x0, controller._geometry, controller._goal_params, controller.goal, opts, t, x, phi, omp, u, res)
    r = dict(zip(RESULTS, res))
    reason = REASONS[int(r["reason"])]
    q = x[:m, :3].copy()
    z = sense_all(controller._geometry, q).z if m else np.empty((0, 3))
    return Trajectory(t=t[:m].copy(), q=q, z=z, phi=phi[:m].copy(), u=u[:m].copy(),
                      one_minus_phi=omp[:m].copy(), converged=reason == "converged",
                      final_error=float(r["error"]), reason=reason, plant=plant,
                      qdot=x[:m, 3:].copy() if plant == "second-order" else None,
                      steps=int(r["steps"]), evaluations=int(r["evals"]),
                      options=named)


@dataclass
class MonteCarlo:
    """Outcomes of many trajectories from random starts in V."""

    starts: np.ndarray        # (n, 3) q0, or (n, 6) (q0, qdot0) for second order
    reasons: np.ndarray       # (n,) str
    times: np.ndarray         # (n,) time at the end
    errors: np.ndarray        # (n,) final pose error
    evaluations: np.ndarray   # (n,) controller evaluations
    min_one_minus_phi: np.ndarray  # (n,) closest approach to the boundary of V along the way
    worst: list               # indices of the failures, else of the slowest runs

    @property
    def converged_fraction(self) -> float:
        return float(np.mean(self.reasons == "converged"))

    @property
    def visibility_violations(self) -> int:
        """Trajectories that left V (zero for continuous control: every accepted step is in V)."""
        return int(np.sum(self.reasons == "left V"))

    def summary(self) -> str:
        ok = self.reasons == "converged"
        t = self.times[ok]
        q = np.percentile(t, [50, 95]) if len(t) else (np.nan, np.nan)
        return (f"{len(ok)} starts: {ok.sum()} converged ({100 * ok.mean():.2f} %), "
                f"{self.visibility_violations} left V; time to goal median {q[0]:.4g}, p95 {q[1]:.4g}")


def random_starts(controller: EdgeController, n: int, rng: np.random.Generator, box=None,
                  plant="first-order") -> np.ndarray:
    """n states uniform in V within a pose box ((lo, hi) per coordinate); second order adds
    velocities uniform in direction with energy phi + |qdot|^2/2 uniform below 1."""
    lo, hi = np.array(box if box is not None else ((-1.5, -4.0, 0.05), (1.5, 4.0, 8.0)), dtype=float)
    out, have = [], 0
    for _ in range(1000):
        Q = rng.uniform(lo, hi, size=(max(64, 4 * (n - have)), 3))
        Q = Q[controller.visible(Q)]
        out.append(Q)
        have += len(Q)
        if have >= n:
            break
    else:
        raise ValueError("box: almost no state in it is visible; choose a box that overlaps V")
    Q = np.concatenate(out)[:n]
    if plant == "first-order":
        return Q
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    kinetic = rng.uniform(0, 1, n) * controller.one_minus_phi(Q) * (1 - 1e-9)
    return np.column_stack([Q, d * np.sqrt(2 * kinetic)[:, None]])


def show_progress(label: str, done: int, total: int) -> None:
    """A one-line progress bar on stderr."""
    bar = "#" * int(30 * done / max(total, 1))
    print(f"\r{label} [{bar:<30}] {done}/{total}", end="\n" if done >= total else "", file=sys.stderr, flush=True)


def run_chunks(n: int, work, width: int, workers: int = 2, on_done=None) -> np.ndarray:
    """Rows (n, width) from ``work(idx)`` over chunks of range(n) on ``workers`` threads (the
    compiled loops release the GIL); ``on_done(count)`` follows the progress."""
    res = np.empty((n, width))
    with ThreadPoolExecutor(max(1, int(workers))) as pool:
        for idx, out in pool.map(lambda idx: (idx, work(idx)), np.array_split(np.arange(n), max(1, min(n, 64 * workers)))):
            res[idx] = out
            if on_done:
                on_done(len(idx))
    return res


def run_batch(controller: EdgeController, x0: np.ndarray, opts: np.ndarray, workers: int = 2,
              progress: bool = False, label: str = "monte carlo") -> np.ndarray:
    """Results (n, len(RESULTS)) of one trajectory from each row of x0 (q0, qdot0), in compiled
    code on ``workers`` threads, chunked so a progress bar can follow."""
    n = len(x0)
    fn = getattr(_ext, f"simulate_batch_{controller._eval.name}")

    def work(idx):
        out = np.empty((len(idx), len(RESULTS)))
        fn(np.ascontiguousarray(x0[idx]), controller._geometry, controller._goal_params, controller.goal, opts, out)
        return out

    done = [0]

    def step(count):
        done[0] += count
        show_progress(label, done[0], n)

    return run_chunks(n, work, len(RESULTS), workers, step if progress else None)


def monte_carlo(controller: EdgeController, n: int, *, seed=0, box=None, plant="first-order", damping=1.0,
                workers=2, progress=None, keep_worst=5, **options) -> MonteCarlo:
    """n closed-loop runs from random starts in V (seeded), in compiled code on ``workers`` threads.

    Options are those of ``simulate`` (flow, gain, rate, vmax, tol, t_max, ...).  A progress
    bar goes to stderr on long runs (``progress=None``: when stderr is a terminal).
    """
    n = int(n)
    if n < 1:
        raise ValueError(f"n: must be at least 1, got {n}")
    opts, _ = _options(controller, plant, damping, **options)
    starts = random_starts(controller, n, np.random.default_rng(seed), box, plant)
    x0 = np.zeros((n, 6))
    x0[:, :starts.shape[1]] = starts
    res = run_batch(controller, x0, opts, workers, sys.stderr.isatty() if progress is None else progress)
    r = {k: res[:, i] for i, k in enumerate(RESULTS)}
    reasons = np.array([REASONS[int(c)] for c in r["reason"]])
    failed = np.flatnonzero(reasons != "converged")
    order = failed if len(failed) else np.argsort(-r["t"])
    return MonteCarlo(starts=starts, reasons=reasons, times=r["t"], errors=r["error"],
                      evaluations=r["evals"].astype(int), min_one_minus_phi=r["min_one_minus_phi"],
                      worst=[int(i) for i in order[:keep_worst]])
