"""What runs return: ``Trajectory`` (one run) and ``MonteCarlo`` (a batch of runs), and their files."""

from __future__ import annotations

import io
import json
import os
import secrets
import shlex
import shutil
import subprocess
import sys
import zipfile
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from .registry import END_REASONS, PLANT_COLUMNS, PLANT_INPUTS, PLANTS

#: How a run ends (``Trajectory.reason``, ``MonteCarlo.reasons``).
REASONS = END_REASONS

#: The checkout navservo runs from, if it is one (an editable install), and the code that makes the numbers.
_CHECKOUT = Path(__file__).resolve().parent.parent
_CODE = ("runtime", "derive", "generated", "benchmarks", "pyproject.toml")


def commit() -> str:
    """The checkout's short commit hash, with "+ changes" if the code that makes the numbers (the package, the
    derivation, the generated C, the benchmarks) differs from it in the work tree; "unknown" outside one."""
    if not (_CHECKOUT / ".git").exists():
        return "unknown (not a git checkout)"

    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", *args], cwd=_CHECKOUT, capture_output=True, text=True).stdout.strip()
        except OSError:
            return ""

    head = git("rev-parse", "--short", "HEAD") or "unknown"
    return head + (" + changes" if git("status", "--porcelain", "--untracked-files=no", "--", *_CODE) else "")


def provenance(prefix: str = "") -> str:
    """'Written by `<this command>` at commit <hash>': the line under the title of a table a run writes."""
    program = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else "python"
    head = [program] if program == "navservo" else ["python", sys.argv[0]] if sys.argv[:1] else ["python"]
    command = " ".join([*head, *(shlex.quote(a) for a in sys.argv[1:])])
    return f"Written by `{prefix}{command}` at commit {commit()}"


@contextmanager
def atomic_path(path) -> Iterator[Path]:
    """A temporary name beside ``path`` to write to; renamed to ``path`` when the block ends, removed if it
    raises (or is interrupted): nothing half-written is ever left, under either name."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


@contextmanager
def staged(out) -> Iterator[Path]:
    """A hidden folder inside ``out`` for a run's files, moved into ``out`` together when the block ends
    and removed if it raises (or is interrupted): a run leaves all its new files or none of them, and
    a run that leaves none also removes the folders it made for them."""
    out = Path(out)
    made = [p for p in (out, *out.parents) if not p.exists()]      # deepest first
    stage = out / f".navservo-{os.getpid()}-{secrets.token_hex(8)}"  # named before it exists: an interrupt
    try:                                                             # right after it is made still removes it
        out.mkdir(parents=True, exist_ok=True)
        try:
            stage.mkdir(mode=0o700)
            yield stage
            files = sorted(stage.iterdir())
            blocked = [f.name for f in files if (out / f.name).is_dir()]
            if blocked:                          # checked before any move: all the files or none of them
                raise IsADirectoryError(f"{out}: a folder stands where the run's {blocked[0]} goes; "
                                        "nothing was written")
            for f in files:
                os.replace(f, out / f.name)
        finally:
            shutil.rmtree(stage, ignore_errors=True)
    finally:
        for folder in made:
            try:
                folder.rmdir()                  # only if empty: nothing was written into it
            except OSError:
                break


def write_atomic(path, data: bytes) -> Path:
    """Write to a temporary name, then rename: an interrupted write leaves nothing half-written."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


#: How a trajectory's CSV starts (``Trajectory.to_csv``); ``Trajectory.load`` says what such a file is.
CSV_HEAD = b"t,theta,x,y,"


@dataclass
class Trajectory:
    """A simulated trajectory: samples (thinned evenly if long) and how it ended."""

    t: np.ndarray            # (M,) time
    q: np.ndarray            # (M, 3) configuration (theta, x, y)
    z: np.ndarray            # (M, 3) image of the features (of the active edge)
    phi: np.ndarray          # (M,) navigation function (of the active controller)
    u: np.ndarray            # (M, 3) control: velocity (first order) or torque (second order); (M, 2) (v, omega)
    #                          of the unicycle
    one_minus_phi: np.ndarray  # (M,) 1 - phi, accurate near the boundary
    converged: bool
    final_error: float       # |q - q*| at the end
    reason: str              # one of REASONS
    plant: str = "first-order"
    qdot: np.ndarray | None = None  # (M, 3), second order only; (M, 2) the second-order base's (v, omega)
    mode: np.ndarray | None = None  # (M,) active edge, hybrid control only
    switch_times: np.ndarray | None = None  # times of the switches, hybrid control only
    law_mode: np.ndarray | None = None  # (M,) the unicycle law's mode, by position in registry.UNICYCLE_MODES
    law_switch_times: np.ndarray | None = None  # the times its mode switched (the first sample in the new mode)
    steps: int = 0
    evaluations: int = 0
    options: dict = field(default_factory=dict)
    path_length: float | None = None  # of the body origin, camera loops only

    def state(self, i: int) -> np.ndarray:
        """The state (q, qdot) at sample i, qdot zero on the first-order plant: (6,)."""
        return np.concatenate([self.q[i], np.zeros(3) if self.qdot is None else self.qdot[i]])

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
        """A Trajectory saved by ``save``.  A file that is not one raises ValueError naming the file and
        the reason: unreadable or truncated, not an .npz (a trajectory's CSV is for reading elsewhere),
        arrays missing or of inconsistent shapes, an unknown reason, or converged with a pose that is
        not finite.  Arrays it does not know (a newer version's additions) are ignored."""
        path = Path(path)

        def bad(why: str) -> ValueError:
            return ValueError(f"{path}: not a navservo trajectory ({why})")

        try:
            with open(path, "rb") as f:
                head = f.read(len(CSV_HEAD))
        except OSError as exc:
            raise bad(f"cannot read: {exc.strerror}") from None
        if head == CSV_HEAD:
            raise bad("it is a trajectory's CSV table (Trajectory.to_csv), for reading elsewhere: load the .npz "
                      "saved with it")
        if not head.startswith(b"PK\x03\x04"):           # an .npz is a zip archive
            raise bad("not an .npz file")
        try:
            with np.load(path, allow_pickle=False) as d:
                kw = {k: d[k] for k in d.files if k in FIELDS}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise bad(f"truncated or damaged: {type(exc).__name__}: {exc}") from None
        missing = [k for k in ("t", "q", "z", "phi", "u", "one_minus_phi", "converged", "final_error", "reason",
                               "plant", "steps", "evaluations", "options") if k not in kw]
        if missing:
            raise bad(f"missing {', '.join(missing)}")
        kw["reason"], kw["plant"] = str(kw["reason"]), str(kw["plant"])
        if kw["plant"] not in PLANTS:
            raise bad(f"unknown plant {kw['plant']!r}")
        m = kw["t"].shape[0] if kw["t"].ndim == 1 else -1
        shapes = {"t": (m,), "q": (m, 3), "z": (m, 3), "phi": (m,), "u": (m, PLANT_INPUTS[kw["plant"]]),
                  "one_minus_phi": (m,),
                  "qdot": (m, len(PLANT_COLUMNS[kw["plant"]][0]) or 3), "mode": (m,), "law_mode": (m,)}
        for k, shape in shapes.items():
            if k in kw and (kw[k].shape != shape or kw[k].dtype.kind not in "iuf"):
                raise bad(f"{k} has shape {kw[k].shape} and type {kw[k].dtype}, expected {shape} numbers")
        if m < 1 or not np.all(np.diff(kw["t"]) >= 0):
            raise bad("t must hold at least one sample, in order")
        if kw["converged"].shape != () or kw["converged"].dtype != bool:
            raise bad(f"converged must be True or False, got {kw['converged']!r}")
        kw["converged"] = bool(kw["converged"])
        if kw["reason"] not in REASONS:
            raise bad(f"unknown reason {kw['reason']!r}; a run ends with one of {', '.join(REASONS)}")
        if kw["converged"] and kw["reason"] != "converged":
            raise bad(f"it says converged, but its reason is {kw['reason']!r}")
        if kw["reason"] == "converged" and not (np.all(np.isfinite(kw["q"])) and np.isfinite(kw["final_error"])):
            raise bad("its reason is converged, but its pose q or final_error is not finite")
        for k in ("steps", "evaluations"):
            kw[k] = int(kw[k])
        for k in ("final_error", "path_length"):
            if k in kw:
                kw[k] = float(kw[k])
        try:
            kw["options"] = json.loads(str(kw["options"]))
        except json.JSONDecodeError:
            raise bad("its options are not JSON") from None
        return cls(**kw)

    def __repr__(self) -> str:
        """Two lines: how the run ended and where (the samples are its arrays: tr.t, tr.q, ...)."""
        n = len(self.t)
        span = f"{self.t[0]:.4g}..{self.t[-1]:.4g} {self.time_unit}" if n else "none"
        last = "(" + ", ".join(f"{v:.4g}" for v in self.q[-1]) + ")" if n else "none"
        switches = 0 if self.switch_times is None else len(self.switch_times)
        return (f"Trajectory(reason={self.reason!r}, converged={self.converged}, plant={self.plant!r}, samples={n}, "
                f"t={span},\n           final q={last}, final_error={self.final_error:.3g}, switches={switches}, "
                f"steps={self.steps}, evaluations={self.evaluations})")

    def to_csv(self, path) -> Path:
        """One row per sample: t, theta, x, y, [the velocity state], z1..3, phi, 1 - phi, the command (their names
        registry.PLANT_COLUMNS: u1..3 for the planar body, v, omega for the unicycle, ...), and the unicycle law's
        mode where it has one (law_mode: 0 down, 1 across, registry.UNICYCLE_MODES)."""
        state, command = PLANT_COLUMNS[self.plant]
        cols = [("t", self.t), ("theta", self.q[:, 0]), ("x", self.q[:, 1]), ("y", self.q[:, 2])]
        if self.qdot is not None:
            cols += [(name, self.qdot[:, i]) for i, name in enumerate(state)]
        cols += [(f"z{i + 1}", self.z[:, i]) for i in range(3)]
        cols += [("phi", self.phi), ("one_minus_phi", self.one_minus_phi)]
        cols += [(name, self.u[:, i]) for i, name in enumerate(command)]
        if self.law_mode is not None:
            cols.append(("law_mode", self.law_mode))
        buf = io.StringIO()
        np.savetxt(buf, np.column_stack([c for _, c in cols]), delimiter=",", fmt="%.17g",
                   header=",".join(n for n, _ in cols), comments="")
        return write_atomic(path, buf.getvalue().encode())


#: The arrays of a trajectory's .npz (``Trajectory.save``).
FIELDS = tuple(f.name for f in fields(Trajectory))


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

    def __repr__(self) -> str:
        """The end reasons' counts and the summary (the per-run arrays: mc.reasons, mc.times, ...)."""
        names, counts = np.unique(self.reasons, return_counts=True)
        outcomes = ", ".join(f"{name}: {c}" for name, c in zip(names.tolist(), counts.tolist(), strict=True))
        return f"MonteCarlo({outcomes};\n           {self.summary()})"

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
