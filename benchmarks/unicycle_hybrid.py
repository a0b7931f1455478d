"""The unicycle's hybrid law (unicycle_law "hybrid"): how often it reaches the goal, and how close.

    python benchmarks/unicycle_hybrid.py [--n 2000] [--n-edge 300] [--seed 0] [--out docs/results]

writes docs/results/unicycle-hybrid.md (the documentation's Unicycle page includes it), never by hand.

Continuous control from n seeded starts uniform over the visible set, on the default problem, on a geometry
nobody tuned for and on runtime/examples/edge.toml, the camera on the base and fixed, each with the hybrid and
with the projected gradient alone ("down"); tolerance 1e-3 (the comparison's), t_max 3000 s.  phi never
increasing is checked on the recorded samples of the first 100 runs of each row (every accepted integrator step
is checked by the simulator itself).
Then the neighbourhood the hybrid brings starts into, against its one accuracy parameter, the tolerance: the
manifold is found by bisection to where the down flow converges within tol / 1000.
"""

from __future__ import annotations

import argparse
import functools
import time
from pathlib import Path

import numpy as np

import navservo as nv
from navservo.config import load_problem
from navservo.options import Options
from navservo.parallel import Progress, run_chunks
from navservo.registry import SIM_RESULTS
from navservo.results import REASONS, provenance
from navservo.simulate import random_starts


def _default():
    return nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0))


def _held_out():
    return nv.EdgeController(nv.Camera(1.7, 0.66), nv.Edge((-0.35, 0.1, 0.55)), goal=(0.25, 0.3, 2.4), k=5.0)


def _edge():
    return load_problem(Path(__file__).resolve().parents[1] / "runtime" / "examples" / "edge.toml")[0]


#: (name, controller, camera, mount): the default problem, the held-out geometry of the comparison, and the
#: example configuration runtime/examples/edge.toml (not tuned on: first measured after the law's constants).
PROBLEMS = (("default", _default, "onboard", (0.0, 0.0, 0.0)), ("default", _default, "fixed", (0.0, 0.0, 0.0)),
            ("held-out", _held_out, "onboard", (0.0, 0.0, -0.1)),
            ("held-out", _held_out, "fixed", (0.2, 0.1, -0.1)),
            ("edge.toml", _edge, "onboard", (0.0, 0.0, 0.0)), ("edge.toml", _edge, "fixed", (0.0, 0.0, 0.0)))
TOL, T_MAX = 1e-3, 3000.0


def largest_rise(ctrl, starts, options) -> float:
    """The largest rise of phi between recorded samples over runs from starts (<= 0: it never rose)."""
    worst = -np.inf
    for q0 in starts:
        tr = nv.simulate(ctrl, q0, **{**options.as_dict(), "mount": tuple(options.mount)})
        small = tr.phi[:-1] < 0.5                     # judged with 1 - phi where phi is near 1, as the simulator
        rise = np.where(small, np.diff(tr.phi), -np.diff(tr.one_minus_phi))
        worst = max(worst, float(rise.max(initial=-np.inf)))
    return worst


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=2000, help="starts per row (default: %(default)s)")
    p.add_argument("--n-edge", type=int, default=300,
                   help="starts per edge.toml row, whose fixed-camera row runs seconds a start (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="docs/results", help="directory of unicycle-hybrid.md (default: %(default)s)")
    args = p.parse_args()
    for flag, n in (("--n", args.n), ("--n-edge", args.n_edge)):
        if n < 1:
            p.error(f"{flag}: must be at least 1, got {n}")
    lines = ["# The unicycle's hybrid law", "",
             f"{provenance()}: {args.n} seeded starts a row ({args.n_edge} on edge.toml; seed {args.seed}) "
             "uniform over V, continuous control, "
             f"tolerance {TOL:g}, t_max {T_MAX:g} s; largest phi rise: over the recorded samples of the row's first "
             "100 runs (<= 0: phi never rose); times are medians and 95th percentiles over the runs that converged; "
             "wall time on the machine that wrote it.", "",
             "| geometry | camera | mount | law | n | converged % | left view | stalled % | time limit % | "
             "median time | p95 time | median final error | largest phi rise | wall s |",
             "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    print("\n".join(lines))
    for name, make, camera, mount in PROBLEMS:
        ctrl = make()
        n = args.n_edge if name == "edge.toml" else args.n
        starts = random_starts(ctrl, n, np.random.default_rng(args.seed))
        for law in ("hybrid", "down"):
            t0 = time.perf_counter()
            options = Options.make(plant="unicycle", camera=camera, mount=mount, unicycle_law=law, t_max=T_MAX,
                                   tol=TOL)
            res = run_chunks(np.column_stack([starts, np.zeros((n, 3))]),
                             functools.partial(ctrl.outcomes, options=options), len(SIM_RESULTS), 2,
                             Progress(f"{name} {camera} {law}", n))
            reasons = np.array([REASONS[int(c)] for c in res[:, SIM_RESULTS.index("reason")]])
            ok = reasons == "converged"
            t = res[ok, SIM_RESULTS.index("t")]
            median, p95 = np.percentile(t, [50, 95]) if ok.any() else (np.nan, np.nan)
            rise = largest_rise(ctrl, starts[:100], Options.make(options, max_samples=100_000))
            lines.append(f"| {name} | {camera} | {mount} | {law} | {n} | {100 * ok.mean():.2f} | "
                         f"{int(np.sum(reasons == 'left view'))} | {100 * np.mean(reasons == 'stalled'):.2f} | "
                         f"{100 * np.mean(reasons == 'time limit'):.2f} | {median:.3g} | {p95:.3g} | "
                         f"{np.median(res[:, SIM_RESULTS.index('error')]):.3g} | {rise:.1e} | "
                         f"{time.perf_counter() - t0:.1f} |")
            print(lines[-1], flush=True)
    lines += ["", "The neighbourhood: the hybrid on the default problem (camera on the base) from the first 100 "
              "starts, against the tolerance (the bisection stops where the down flow converges within tol / 1000).",
              "", "| tol | converged % | median final error | largest final error of those converged | median time |",
              "|---:|---:|---:|---:|---:|"]
    ctrl = _default()
    starts = random_starts(ctrl, min(args.n, 100), np.random.default_rng(args.seed))
    for tol in (1e-3, 1e-6, 1e-9):
        options = Options.make(plant="unicycle", t_max=T_MAX, tol=tol)
        res = ctrl.outcomes(np.column_stack([starts, np.zeros((len(starts), 3))]), options)
        ok = res[:, SIM_RESULTS.index("reason")] == REASONS.index("converged")
        err = res[:, SIM_RESULTS.index("error")]
        lines.append(f"| {tol:g} | {100 * ok.mean():.1f} | {np.median(err):.2e} | "
                     f"{err[ok].max() if ok.any() else np.nan:.2e} | "
                     f"{np.median(res[ok, SIM_RESULTS.index('t')]) if ok.any() else np.nan:.3g} |")
        print(lines[-1], flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "unicycle-hybrid.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'unicycle-hybrid.md'}")


if __name__ == "__main__":
    main()
