"""`navservo sweep`: many closed-loop runs from random starts, a summary table and a
domain-of-attraction map (x-y slices at fixed theta, colored by outcome and time to goal)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from .controller import EdgeController
from .hybrid import HybridController
from .simulate import REASONS, _options, run_batch, show_progress, simulate

NOT_IN_VIEW = "not in view"


def _in_view(controller, Q):
    if isinstance(controller, HybridController):
        return np.any(np.isfinite(controller.margins(Q)), axis=1)
    return controller.visible(Q)


def run_many(controller, starts: np.ndarray, options: dict, progress: bool = True, workers: int = 2):
    """Outcome (reason) and end time of a run from each start; "not in view" where no edge is."""
    reasons = np.full(len(starts), NOT_IN_VIEW, dtype=object)
    times = np.full(len(starts), np.nan)
    live = np.flatnonzero(_in_view(controller, starts))
    if isinstance(controller, EdgeController) and "qdot0" not in options and not options.get("plant"):
        opts, _ = _options(controller, "first-order", 1.0, **options)
        x0 = np.zeros((len(live), 6))
        x0[:, :3] = starts[live]
        res = run_batch(controller, x0, opts, workers, progress, label="sweep")
        reasons[live] = [REASONS[int(r)] for r in res[:, 0]]
        times[live] = res[:, 1]
        return reasons, times

    def one(q):
        tr = simulate(controller, q, max_samples=4, **options)
        return tr.reason, tr.t[-1]

    with ThreadPoolExecutor(workers) as pool:
        for done, (i, (r, t)) in enumerate(zip(live, pool.map(one, starts[live])), 1):
            reasons[i], times[i] = r, t
            if progress and (done % 20 == 0 or done == len(live)):
                show_progress("sweep", done, len(live))
    return reasons, times


def summary_rows(reasons, times) -> list[dict]:
    live = reasons != NOT_IN_VIEW
    ok = reasons == "converged"
    t = times[ok]
    return [{
        "starts": int(live.sum()), "converged": int(ok.sum()),
        "converged_fraction": float(ok.sum() / max(live.sum(), 1)),
        "left_view": int(np.sum(reasons == "left V")),
        "other_failures": int(live.sum() - ok.sum() - np.sum(reasons == "left V")),
        "median_time": float(np.median(t)) if len(t) else float("nan"),
        "p95_time": float(np.percentile(t, 95)) if len(t) else float("nan"),
    }]


def domain_map(controller, thetas, box, grid, options, path, progress=True) -> Path:
    """x-y slices at fixed theta of the starts that converge, colored by log time to goal."""
    import matplotlib.pyplot as plt

    from .plots import _save

    (_, x0, y0), (_, x1, y1) = box
    xs, ys = np.linspace(x0, x1, grid), np.linspace(y0, y1, grid)
    X, Y = np.meshgrid(xs, ys)
    fig, axes = plt.subplots(1, len(thetas), figsize=(4.2 * len(thetas), 4.2), squeeze=False)
    for ax, th in zip(axes[0], thetas):
        Q = np.column_stack([np.full(X.size, th), X.ravel(), Y.ravel()])
        reasons, times = run_many(controller, Q, options, progress)
        img = np.full(X.size, np.nan)
        ok = reasons == "converged"
        img[ok] = np.log10(np.maximum(times[ok], 1e-9))
        ax.imshow(np.where(reasons == NOT_IN_VIEW, 1.0, np.nan).reshape(X.shape), origin="lower",
                  extent=(x0, x1, y0, y1), cmap="Greys", vmin=0, vmax=4, aspect="auto")
        im = ax.imshow(img.reshape(X.shape), origin="lower", extent=(x0, x1, y0, y1), cmap="viridis", aspect="auto")
        bad = (reasons != NOT_IN_VIEW) & ~ok
        ax.plot(Q[bad, 1], Q[bad, 2], "rx", ms=4, label="did not converge")
        ax.plot([0], [0], "k^", ms=8)
        ax.set_title(f"theta = {th:.2f} rad")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        fig.colorbar(im, ax=ax, label="log10 time to goal (s, flow clock)")
        if bad.any():
            ax.legend(fontsize=8)
    fig.suptitle("Domain of attraction: converged starts by time to goal (grey: no edge in view)")
    fig.tight_layout()
    return _save(fig, path, dpi=110)
