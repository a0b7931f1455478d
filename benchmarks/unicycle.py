"""The unicycle under the projected navigation-function law (unicycle_law "down"): what holds and what does not.

    python benchmarks/unicycle.py [--n 10000] [--seed 0] [--out docs/results]

writes docs/results/unicycle.md (the documentation's Unicycle page includes it), never by hand.

Continuous control from n seeded starts uniform over the visible set, on the default problem and on a geometry
nobody tuned for, with the camera on the base and fixed; and the triangle's hybrid (sequential composition)
from n / 10 starts.  Each row: runs that converged (|q - q*| <= 1e-3, the
comparison's tolerance) or stalled, left the view, and the median final error; and, at the states where runs
stalled, how much of phi's gradient is admissible (|B^T grad phi| / |grad phi|: zero on the stall set), whether a held
command can leave them, and how fast the level-set (across) motion spirals away from them.
"""

from __future__ import annotations

import argparse
import functools
import time
from pathlib import Path

import numpy as np

import navservo as nv
from navservo import unicycle
from navservo.options import Options
from navservo.parallel import Progress, run_chunks
from navservo.registry import SIM_RESULTS
from navservo.results import REASONS, provenance
from navservo.simulate import random_starts

#: (name, controller, camera, mount[, plant]): the default problem, and the held-out geometry of the comparison.
PROBLEMS = (
    ("default", lambda: nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0)), "onboard", (0, 0, 0)),
    ("default", lambda: nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0)), "fixed", (0, 0, 0)),
    ("default, k = 4", lambda: nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0), k=4.0), "onboard",
     (0, 0, 0)),
    ("default, k = 10", lambda: nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0), k=10.0), "onboard",
     (0, 0, 0)),
    ("default, identity metric", lambda: nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0),
                                                           metric="identity", gain=1.0), "onboard", (0, 0, 0)),
    ("held-out", lambda: nv.EdgeController(nv.Camera(1.7, 0.66), nv.Edge((-0.35, 0.1, 0.55)), goal=(0.25, 0.3, 2.4),
                                           k=5.0), "onboard", (0.0, 0.0, -0.1)),
    ("default", lambda: nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0)), "onboard", (0, 0, 0),
     "unicycle-second-order"),
    ("held-out", lambda: nv.EdgeController(nv.Camera(1.7, 0.66), nv.Edge((-0.35, 0.1, 0.55)), goal=(0.25, 0.3, 2.4),
                                           k=5.0), "onboard", (0.0, 0.0, -0.1), "unicycle-second-order"),
)


def second_order_form_is_positive(ctrl, q, camera, mount, eps=1e-5) -> np.ndarray:
    """(N,) whether phi's second-order change along admissible motions from each stall state q, the form
    u^T (B^T H B) u + grad phi^T DB[B u] u (H the Hessian of phi), is positive definite: then every motion raises
    phi, so no command held a moment leaves the state without raising phi (finite differences)."""
    plant = dict(camera=camera, mount=mount, world_in_camera=ctrl.camera.world_in_camera)
    n, B = ctrl.grad(q), unicycle.field(q, **plant)
    H = np.stack([(ctrl.grad(q + eps * e) - ctrl.grad(q - eps * e)) / (2 * eps) for e in np.eye(3)], axis=1)
    K = np.einsum("nki,nkl,nlj->nij", B, (H + np.swapaxes(H, 1, 2)) / 2, B)
    N = np.stack([np.einsum("nk,nki->ni", n, (unicycle.field(q + eps * B[:, :, j], **plant)
                                                - unicycle.field(q - eps * B[:, :, j], **plant)) / (2 * eps))
                  for j in range(2)], axis=2)                       # N[:, i, j] = grad phi^T DB[B e_j] e_i
    return np.linalg.eigvalsh(K + (N + np.swapaxes(N, 1, 2)) / 2)[:, 0] > 0


def across_growth(ctrl, q, camera, mount, eps=1e-6) -> np.ndarray:
    """(N,) how far the level-set (across) motion spirals away from each stall state q in one revolution: the
    linearization at q of the across field B J B^T grad phi (J the quarter turn of (v, omega); it keeps phi
    fixed and vanishes on the stall set) has eigenvalues 0 (along the stall set) and a +- i b; a focus (b != 0)
    grows or shrinks by exp(2 pi |a| / |b|) a turn, the rate at which any law that keeps phi from increasing
    can leave the stall set; inf where the pair is real (a saddle or node: leaves run straight off it)."""
    plant = dict(camera=camera, mount=mount, world_in_camera=ctrl.camera.world_in_camera)
    J = np.array([[0.0, -1.0], [1.0, 0.0]])

    def across(x):
        B = unicycle.field(x, **plant)
        return np.einsum("nij,jk,nlk,nl->ni", B, J, B, np.atleast_2d(ctrl.grad(x)).reshape(-1, 3))

    D = np.stack([(across(q + eps * e) - across(q - eps * e)) / (2 * eps) for e in np.eye(3)], axis=2)
    ev = np.linalg.eigvals(D)
    ev = np.take_along_axis(ev, np.argsort(np.abs(ev), axis=1), axis=1)[:, 1]    # the pair, not the zero
    with np.errstate(divide="ignore"):
        return np.where(np.abs(ev.imag) > 0, np.exp(2 * np.pi * np.abs(ev.real) / np.abs(ev.imag)), np.inf)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=10_000, help="starts per row (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="docs/results", help="directory of unicycle.md (default: %(default)s)")
    args = p.parse_args()
    lines = ["# The unicycle under the projected law", "",
             f"{provenance()}: {args.n} seeded starts a row (seed {args.seed}) uniform over V, continuous control, "
             "t_max 1000 s, tolerance 1e-3; admissible fraction: the median of |B^T grad phi| / |grad phi| at the "
             "states where runs stalled; trapped: the stalls where phi's second-order form along admissible motions "
             "is positive definite (every command held a moment raises phi there, so no sampled law that keeps phi "
             "from increasing leaves them); foci: the stalls where the level-set (across) motion circles the stall "
             "set, with the median factor by which it spirals away in a revolution (continuous control can leave "
             "a focus along a level set only at that rate; elsewhere the leaves run straight off); other: time or step "
             "limit (the second-order base's damped approach to a stall never quite stops: a run at the time limit "
             "counts as stalled where less than 1e-4 of the gradient is admissible); wall time on the machine that "
             "wrote it.", "",
             "| geometry | plant | camera | mount | n | converged % | stalled % | left view | other | median final "
             "error | median phi at the stalls | admissible fraction at the stalls | trapped % of the stalls | "
             "foci % of the stalls | "
             "growth a revolution at the foci | wall s |",
             "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    print("\n".join(lines))
    for name, make, camera, mount, *order in PROBLEMS:
        plant = order[0] if order else "unicycle"
        ctrl = make()
        t0 = time.perf_counter()
        law = {"unicycle_law": "down"} if plant == "unicycle" else {}         # the base's law is its own
        options = Options.make(plant=plant, camera=camera, mount=mount, t_max=1000.0, tol=1e-3, **law)
        starts = random_starts(ctrl, args.n, np.random.default_rng(args.seed))
        res = run_chunks(np.column_stack([starts, np.zeros((args.n, 3))]),
                         functools.partial(ctrl.outcomes, options=options), len(SIM_RESULTS), 2,
                         Progress(f"{name} {camera}", args.n))
        reasons = np.array([REASONS[int(c)] for c in res[:, SIM_RESULTS.index("reason")]])
        ended = np.flatnonzero(np.isin(reasons, ("stalled", "time limit")))
        q = res[ended][:, SIM_RESULTS.index("x0"):SIM_RESULTS.index("x0") + 3]
        B = unicycle.field(q, camera=camera, mount=mount, world_in_camera=ctrl.camera.world_in_camera)
        g = np.atleast_2d(ctrl.grad(q)).reshape(-1, 3)
        admissible = np.linalg.norm(np.einsum("nij,ni->nj", B, g), axis=1) / np.linalg.norm(g, axis=1)
        at_stall = (reasons[ended] == "stalled") | (admissible < 1e-4)      # the base's damped runs: time limit
        stalled, q = ended[at_stall], q[at_stall]
        fraction = np.median(admissible[at_stall]) if len(q) else float("nan")
        errors = res[:, SIM_RESULTS.index("error")]
        trapped = np.mean(second_order_form_is_positive(ctrl, q, camera, mount)) if len(q) else float("nan")
        growth = across_growth(ctrl, q, camera, mount) if len(q) else np.array([np.nan])
        foci = np.isfinite(growth)
        spiral = f"{np.median(growth[foci]):.4f}" if foci.any() else ""
        stall_phi = f"{np.median(np.atleast_1d(ctrl.phi(q))):.2e}" if len(q) else ""
        lines.append(f"| {name} | {plant} | {camera} | {tuple(float(m) for m in mount)} | {args.n} | "
                     f"{100 * np.mean(reasons == 'converged'):.2f} | {100 * len(stalled) / args.n:.2f} | "
                     f"{int(np.sum(reasons == 'left view'))} | "
                     f"{args.n - np.sum(reasons == 'converged') - len(stalled) - np.sum(reasons == 'left view')} | "
                     f"{np.median(errors):.3g} | {stall_phi} | {fraction:.2e} | {100 * trapped:.2f} | "
                     f"{100 * np.mean(foci):.2f} | "
                     f"{spiral} | {time.perf_counter() - t0:.1f} |")
        print(lines[-1], flush=True)
    tri = nv.HybridController(nv.Camera(), nv.Polygon([(0, 0), (1, 0), (0.5, 0.8)]), goal=(0.0, -0.5, 4.0),
                              goal_edge=0)
    t0 = time.perf_counter()
    mc = nv.monte_carlo(tri, args.n // 10, seed=args.seed, plant="unicycle", unicycle_law="down", t_max=1000.0,
                        tol=1e-3)
    reasons = mc.reasons
    lines.append(f"| triangle (hybrid) | unicycle | onboard | (0.0, 0.0, 0.0) | {args.n // 10} | "
                 f"{100 * np.mean(reasons == 'converged'):.2f} | {100 * np.mean(reasons == 'stalled'):.2f} | "
                 f"{int(np.sum(reasons == 'left view'))} | "
                 f"{int(np.sum(~np.isin(reasons, ('converged', 'stalled', 'left view'))))} | "
                 f"{np.median(mc.errors):.3g} | | | | | | {time.perf_counter() - t0:.1f} |")
    print(lines[-1], flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "unicycle.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'unicycle.md'}")


if __name__ == "__main__":
    main()
