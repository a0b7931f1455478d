"""Benchmark of the closed-loop simulator (run on demand: python benchmarks/bench_simulate.py).

Reports controller evaluations per second per core inside trajectories, single trajectories
per second, and the wall time of a Monte Carlo over 10^4 starts of the default problem on
all cores.  Medians over repeats; expect a few per cent of noise on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

import navservo as nv


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=10_000, help="Monte Carlo starts (default %(default)s)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--json", help="also write the figures to this file")
    args = p.parse_args(argv)

    ctrl = nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0), k=4.0)
    q0 = (0.3, 1.0, 4.0)
    t_one, tr = median_time(lambda: nv.simulate(ctrl, q0), 10 * args.repeats)
    Q = np.random.default_rng(0).uniform((-1, -2, 1), (1, 2, 6), (100_000, 3))
    Q = Q[ctrl.visible(Q)]
    t_eval, _ = median_time(lambda: ctrl.evaluate(Q), args.repeats)
    workers = os.cpu_count() or 1
    t_mc, mc = median_time(lambda: nv.monte_carlo(ctrl, args.n, seed=0, workers=workers, progress=False),
                           args.repeats)
    t_mc2, mc2 = median_time(lambda: nv.monte_carlo(ctrl, args.n, seed=0, workers=workers, progress=False,
                                                    plant="second-order"), args.repeats)
    figures = {
        "single_trajectory_ms": 1e3 * t_one,
        "single_trajectory_evaluations": tr.evaluations,
        "evaluations_per_second_in_trajectory": tr.evaluations / t_one,
        "batch_evaluate_ns_per_state": 1e9 * t_eval / len(Q),
        "monte_carlo_n": args.n,
        "monte_carlo_workers": workers,
        "monte_carlo_seconds": t_mc,
        "monte_carlo_trajectories_per_second": args.n / t_mc,
        "monte_carlo_evaluations_per_second_per_core": float(mc.evaluations.sum()) / t_mc / workers,
        "monte_carlo_converged_fraction": mc.converged_fraction,
        "second_order_monte_carlo_seconds": t_mc2,
        "second_order_converged_fraction": mc2.converged_fraction,
    }
    for k, v in figures.items():
        print(f"{k:48s} {v:.4g}" if isinstance(v, float) else f"{k:48s} {v}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(figures, fh, indent=2)


if __name__ == "__main__":
    main()
