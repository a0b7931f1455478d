"""Monte Carlo of every metric on both plants: convergence, visibility, time to goal and cost.

    python benchmarks/metrics.py [--n 10000] [--seed 0] [--out docs/results]

writes docs/results/metrics.md (the documentation's Metrics page includes it), never by hand.

Continuous control keeps every accepted step in V whatever the metric (0 violations expected);
second-order starts lie inside the energy bound of their law.  The default problem of the README.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import navservo as nv
from navservo.results import provenance


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=10_000, help="starts per metric and plant (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="docs/results", help="directory of metrics.md (default: %(default)s)")
    args = p.parse_args()
    lines = ["# Every metric on both plants", "",
             f"{provenance()}: {args.n} seeded starts a row (seed {args.seed}), continuous control, t_max 1e6; "
             "times to |q - q*| <= 1e-6, second order with K_d = 1; wall time on the machine that wrote it.", "",
             "| metric | k | gain | conditioning | plant | n | converged % | left view | median time | p95 time | "
             "evaluations / run | wall s |",
             "|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
    print("\n".join(lines))
    for metric, k in (("image", 6.0), ("identity", 4.0), ("identity", 6.0)):
        ctrl = nv.EdgeController(nv.Camera(), nv.Edge(), k=k, metric=metric, gain=1.0 if metric == "identity" else None)
        for plant in ("first-order", "second-order"):
            t0 = time.perf_counter()
            mc = nv.monte_carlo(ctrl, args.n, seed=args.seed, plant=plant, t_max=1e6)
            ok = mc.reasons == "converged"
            t = mc.times[ok]
            lines.append(f"| {metric} | {k:g} | {ctrl.gain:.4g} | {ctrl.conditioning:.3g} | {plant} | {args.n} | "
                         f"{100 * ok.mean():.2f} | {mc.visibility_violations} | {np.median(t):.3g} | "
                         f"{np.percentile(t, 95):.3g} | {mc.evaluations.mean():.0f} | "
                         f"{time.perf_counter() - t0:.1f} |")
            print(lines[-1], flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'metrics.md'}")


if __name__ == "__main__":
    main()
