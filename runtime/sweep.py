"""`navservo sweep`: many closed-loop runs from random starts, a summary table and a
domain-of-attraction map (x-y slices at fixed theta, colored by outcome and time to goal)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import _checks
from .options import Options
from .results import MonteCarlo, staged, write_atomic
from .servo import Servo
from .simulate import random_starts, run_starts

#: The outcome of a start where the servo cannot act (no edge in view): it is not run.
NOT_IN_VIEW = "not in view"


def run_many(controller: Servo, starts: np.ndarray, options: Options, progress=True, workers: int = 2,
             label: str = "sweep", scheduler: str | None = None) -> MonteCarlo:
    """One first-order run from each start (n, 3); the starts where no edge is in view are not
    run: their reason is ``NOT_IN_VIEW`` and their numbers NaN."""
    live = np.flatnonzero(controller.in_view(starts))
    ran = run_starts(controller, starts[live], options, workers, progress, label=label, scheduler=scheduler)
    n = len(starts)
    out = MonteCarlo(starts=starts, reasons=np.full(n, NOT_IN_VIEW, dtype=object), times=np.full(n, np.nan),
                     errors=np.full(n, np.nan), evaluations=np.zeros(n, dtype=int),
                     min_one_minus_phi=np.full(n, np.nan), worst=[int(live[i]) for i in ran.worst])
    for name in ("reasons", "times", "errors", "evaluations", "min_one_minus_phi"):
        getattr(out, name)[live] = getattr(ran, name)
    out.reasons = out.reasons.astype(str)
    return out


def summary_row(runs: MonteCarlo) -> dict:
    """The summary of a sweep: starts in view, converged, left the view, other failures, times."""
    live = runs.reasons != NOT_IN_VIEW
    ok = runs.reasons == "converged"
    t = runs.times[ok]
    left = int(np.sum(runs.reasons == "left view"))
    return {
        "starts": int(live.sum()), "converged": int(ok.sum()),
        "converged_fraction": float(ok.sum() / max(live.sum(), 1)),
        "left_view": left, "other_failures": int(live.sum() - ok.sum() - left),
        "median_time": float(np.median(t)) if len(t) else float("nan"),
        "p95_time": float(np.percentile(t, 95)) if len(t) else float("nan"),
    }


def domain_map(controller: Servo, thetas, box, grid, options: Options, path, progress=True,
               scheduler: str | None = None, workers: int = 2) -> Path:
    """x-y slices at fixed theta of the starts that converge, colored by log time to goal."""
    import matplotlib.pyplot as plt

    from .plots import _save

    (_, x0, y0), (_, x1, y1) = box
    xs, ys = np.linspace(x0, x1, grid), np.linspace(y0, y1, grid)
    X, Y = np.meshgrid(xs, ys)
    fig, axes = plt.subplots(1, len(thetas), figsize=(4.2 * len(thetas), 4.2), squeeze=False)
    slices = []
    for th in thetas:
        Q = np.column_stack([np.full(X.size, th), X.ravel(), Y.ravel()])
        runs = run_many(controller, Q, options, progress, workers, scheduler=scheduler)
        img = np.full(X.size, np.nan)
        ok = runs.reasons == "converged"
        img[ok] = np.log10(np.maximum(runs.times[ok], 1e-9))
        slices.append((Q, runs, img, ok))
    finite = np.concatenate([img[np.isfinite(img)] for _, _, img, _ in slices] + [np.zeros(0)])
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)   # one scale for all
    for ax, th, (Q, runs, img, ok) in zip(axes[0], thetas, slices, strict=True):
        ax.imshow(np.where(runs.reasons == NOT_IN_VIEW, 1.0, np.nan).reshape(X.shape), origin="lower",
                  extent=(x0, x1, y0, y1), cmap="Greys", vmin=0, vmax=4, aspect="auto")
        im = ax.imshow(img.reshape(X.shape), origin="lower", extent=(x0, x1, y0, y1), cmap="viridis", aspect="auto",
                       vmin=lo, vmax=hi)
        bad = (runs.reasons != NOT_IN_VIEW) & ~ok
        ax.plot(Q[bad, 1], Q[bad, 2], "rx", ms=4, label="did not converge")
        ax.plot([0], [0], "k^", ms=8)
        ax.set_title(f"theta = {th:.2f} rad")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        fig.colorbar(im, ax=ax, label="log10 time to goal (s)")
        if bad.any():
            ax.legend(fontsize=8)
    fig.suptitle("Domain of attraction: converged starts by time to goal (grey: no edge in view)")
    fig.tight_layout()
    return _save(fig, path, dpi=110)


def run(config, out, n=None, grid=None, progress=True, scheduler=None, workers: int = 2) -> tuple[str, list[Path]]:
    """`navservo sweep` on a loaded configuration (``config.Run``): n random starts (default its
    sweep.n, or 200) and a map of grid x grid points a slice (default sweep.grid, or 24).
    Writes summary.csv, summary.md and domain_of_attraction.png into ``out``; returns the
    Markdown summary and the paths.  workers, scheduler: as ``run_many``'s."""
    sw, controller = config.sweep, config.controller
    n = sw.get("n", 200) if n is None else n
    grid = sw.get("grid", 24) if grid is None else grid
    box = np.array(_checks.box(sw.get("box", controller.start_box), "sweep.box"))
    options = Options.make(**{k: v for k, v in config.options.items() if k != "qdot0"})
    starts = random_starts(controller, n, np.random.default_rng(sw.get("seed", 0)), box)
    row = summary_row(run_many(controller, starts, options, progress, workers, scheduler=scheduler))
    out = Path(out)
    cols = list(row)
    csv = ",".join(cols) + "\n" + ",".join(f"{row[c]:.6g}" for c in cols) + "\n"
    md = ("| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n| "
          + " | ".join(f"{row[c]:.4g}" for c in cols) + " |\n")
    with staged(out) as stage:
        paths = [write_atomic(stage / "summary.csv", csv.encode()), write_atomic(stage / "summary.md", md.encode())]
        paths.append(domain_map(controller, sw.get("thetas", [-1.0, 0.0, 1.0]), box, grid, options,
                                stage / "domain_of_attraction.png", progress=progress, scheduler=scheduler,
                                workers=workers))
    return md, [out / p.name for p in paths]
