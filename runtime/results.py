"""What runs return: ``Trajectory`` (one run) and ``MonteCarlo`` (a batch of runs), and their files."""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from .registry import END_REASONS

#: How a run ends (``Trajectory.reason``, ``MonteCarlo.reasons``).
REASONS = END_REASONS


def write_atomic(path, data: bytes) -> Path:
    """Write to a temporary name, then rename: an interrupted write leaves nothing half-written."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    tmp.replace(path)
    return path


@dataclass
class Trajectory:
    """A simulated trajectory: samples (thinned evenly if long) and how it ended."""

    t: np.ndarray            # (M,) time
    q: np.ndarray            # (M, 3) configuration (theta, x, y)
    z: np.ndarray            # (M, 3) image of the features (of the active edge)
    phi: np.ndarray          # (M,) navigation function (of the active controller)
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
    path_length: float | None = None  # of the body origin, camera loops only

    @property
    def time_unit(self) -> str:
        """"s", or "s, flow clock" for the paper's second-order barrier flow, which runs on a rescaled clock."""
        o = self.options
        rescaled = o.get("plant") == "second-order" and o.get("flow") == "barrier" and o.get("metric") == "identity"
        return "s, flow clock" if rescaled else "s"

    def save(self, path) -> Path:
        """Save to .npz (exactly round-trips through ``Trajectory.load``)."""
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        data["options"] = np.array(json.dumps(self.options, sort_keys=True))
        data = {k: v for k, v in data.items() if v is not None}
        buf = io.BytesIO()
        np.savez(buf, **data)
        return write_atomic(path, buf.getvalue())

    @classmethod
    def load(cls, path) -> Trajectory:
        with np.load(Path(path), allow_pickle=False) as d:
            kw = {k: d[k] for k in d.files}
        kw["converged"] = bool(kw["converged"])
        for k in ("steps", "evaluations"):
            kw[k] = int(kw[k])
        for k in ("final_error", "path_length"):
            if k in kw:
                kw[k] = float(kw[k])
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
        return write_atomic(path, buf.getvalue().encode())


@dataclass
class MonteCarlo:
    """Outcomes of many runs from the same kind of start (random starts in V, a grid, ...)."""

    starts: np.ndarray        # (n, 3) q0, or (n, 6) (q0, qdot0) for second order
    reasons: np.ndarray       # (n,) str, one of REASONS
    times: np.ndarray         # (n,) time at the end
    errors: np.ndarray        # (n,) final pose error
    evaluations: np.ndarray   # (n,) controller evaluations
    min_one_minus_phi: np.ndarray  # (n,) closest approach to the boundary of V along the way
    worst: list               # indices of the failures, else of the slowest runs

    @classmethod
    def from_results(cls, starts: np.ndarray, results: np.ndarray, keep_worst: int = 5) -> MonteCarlo:
        """From rows of the compiled results (registry.SIM_RESULTS), one per start."""
        from .registry import SIM_RESULTS

        r = {k: results[:, i] for i, k in enumerate(SIM_RESULTS)}
        reasons = np.array([REASONS[int(c)] for c in r["reason"]], dtype=str)
        failed = np.flatnonzero(reasons != "converged")
        order = failed if len(failed) else np.argsort(-r["t"])
        return cls(starts=starts, reasons=reasons, times=r["t"], errors=r["error"],
                   evaluations=r["evals"].astype(int), min_one_minus_phi=r["min_one_minus_phi"],
                   worst=[int(i) for i in order[:keep_worst]])

    @property
    def converged_fraction(self) -> float:
        return float(np.mean(self.reasons == "converged"))

    @property
    def visibility_violations(self) -> int:
        """Runs that left V (zero for continuous control: every accepted step is in V)."""
        return int(np.sum(self.reasons == "left view"))

    def summary(self) -> str:
        ok = self.reasons == "converged"
        t = self.times[ok]
        q = np.percentile(t, [50, 95]) if len(t) else (np.nan, np.nan)
        return (f"{len(ok)} starts: {ok.sum()} converged ({100 * ok.mean():.2f} %), "
                f"{self.visibility_violations} left the view; time to goal median {q[0]:.4g}, p95 {q[1]:.4g}")
