"""Monte Carlo of every metric on both plants: convergence, visibility, time to goal and cost.

    python benchmarks/metrics.py [--n 10000] [--seed 0]

Continuous control keeps every accepted step in V whatever the metric (0 violations expected);
second-order starts lie inside the energy bound of their law.  The default problem of the README.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import navservo as nv


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=10_000, help="starts per metric and plant (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    print("| metric | k | gain | conditioning | plant | n | converged % | left view | median time | p95 time | "
          "evaluations / run | wall s |")
    print("|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    for metric, k in (("image", 6.0), ("identity", 4.0), ("identity", 6.0)):
        ctrl = nv.EdgeController(nv.Camera(), nv.Edge(), k=k, metric=metric, gain=1.0 if metric == "identity" else None)
        for plant in ("first-order", "second-order"):
            t0 = time.perf_counter()
            mc = nv.monte_carlo(ctrl, args.n, seed=args.seed, plant=plant, t_max=1e6)
            ok = mc.reasons == "converged"
            t = mc.times[ok]
            print(f"| {metric} | {k:g} | {ctrl.gain:.4g} | {ctrl.conditioning:.3g} | {plant} | {args.n} | "
                  f"{100 * ok.mean():.2f} | {mc.visibility_violations} | {np.median(t):.3g} | "
                  f"{np.percentile(t, 95):.3g} | {mc.evaluations.mean():.0f} | "
                  f"{time.perf_counter() - t0:.1f} |", flush=True)


if __name__ == "__main__":
    main()
