"""Where image noise, not the law, limits the comparison: the README's noise figures.

    python benchmarks/noise_information.py [--n 2000] [--noise 0.01] [--plant second-order]

Runs the filtered navigation-function servo (``nf-ekf``) and IBVS with the desired L on the
comparison's default problem and starts (``navservo compare``, seed 0) under one noise column, and
splits the starts by their image's smallest gap between neighbouring features, in units of the
noise sigma. Where that gap is below sigma the detector's triple is often out of order and frames
from a standing camera cannot pin the pose down: the navigation-function servo waits there (time
limit, in view), IBVS moves without a pose. About a minute on 2 cores.
"""

from __future__ import annotations

import argparse

import numpy as np

from navservo import compare
from navservo.geometry import sense
from navservo.options import PLANTS

LAWS = ("nf-ekf", "ibvs-desired")
BANDS = ((0.0, 1.0), (1.0, 3.0), (3.0, np.inf))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=2000, help="starts (default 2000, as the README)")
    parser.add_argument("--noise", choices=["0.001", "0.003", "0.01"], default="0.01", help="the noise column")
    parser.add_argument("--plant", choices=PLANTS, default="second-order")
    args = parser.parse_args(argv)
    pert = f"noise {args.noise}"
    ctrl = compare.default_controller()
    # both plants, as `navservo compare` draws them, so the starts are the table's
    cmp = compare.compare(ctrl, args.n, laws=list(LAWS), perturbations=[pert], progress=True)
    sigma = compare.PERTURBATIONS[pert].noise
    starts = cmp.starts[args.plant][:, :3]
    gap = np.min(np.diff(sense(ctrl.camera, ctrl.edge, starts), axis=1), axis=1) / sigma
    why = {law: cmp.reasons((law, args.plant, pert)) for law in LAWS}
    print(f"{args.plant}, {pert}, {args.n} starts: " + ", ".join(
        f"{law} {100 * np.mean(why[law] == 'converged'):.2f} % converged" for law in LAWS))
    for lo, hi in BANDS:
        band = (gap >= lo) & (gap < hi)
        parts = []
        for law in LAWS:
            failed = band & (why[law] != "converged")
            reasons = dict(zip(*np.unique(why[law][failed], return_counts=True), strict=True))
            parts.append(f"{law} fails {failed.sum()} {({str(k): int(v) for k, v in reasons.items()})}")
        print(f"  smallest gap / sigma in [{lo:g}, {hi:g}): {band.sum()} starts; " + "; ".join(parts))


if __name__ == "__main__":
    main()
