"""The SE(3) navigation-function servo (first and second order) from many starts: what holds.

    python benchmarks/se3.py [--n 10000] [--seed 0] [--out docs/results] [--cost-only]

writes docs/results/se3.md and se3-cost.md (the documentation's SE(3) page includes them), never by hand.

Continuous control (``navservo.se3.simulate``), first and second order, from n seeded starts uniform over the
visible set within 3 times the goal's distance, on two problems (a wide camera, and a narrow one with a goal off
the axis that nothing was tuned on), and from n / 10 starts at the goal's position turned 150-180 degrees about
the optical axis (where point-feature IBVS drives the camera away); second order with random twists.  Each row:
runs that converged (pose error <= 1e-3: rotation in radians, translation in sphere radii), ended otherwise, left
the view (0 by the law's certificate: every accepted step is checked in V), had the certificate (phi, or the
second-order energy) rise between samples, and the median and 95th percentile time to goal.  Then sideways throws
toward the rim of the view at growing speeds (where the energy bound meets double precision).  se3-cost.md: the
per-state cost of every generated SE(3) function through its batch kernel (``--cost-only``: just that).
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import navservo as nv
from navservo import se3
from navservo.config import load_se3
from navservo.results import provenance


def _turn(axis, angle) -> np.ndarray:
    return se3.rotation(angle * np.asarray(axis, float) / np.linalg.norm(axis))


def _pose(R, p) -> np.ndarray:
    H = np.eye(4)
    H[:3, :3], H[:3, 3] = R, p
    return H


#: (name, camera, target, goal): the two problems, the default (config.SE3_DEFAULT) and runtime/examples/
#: sphere-narrow.toml's.
_DEFAULT = load_se3().controller
_NARROW = load_se3(Path(__file__).resolve().parents[1] / "runtime" / "examples" / "sphere-narrow.toml").controller
PROBLEMS = {
    "wide camera": (_DEFAULT.camera, _DEFAULT.target, _DEFAULT.goal),
    "narrow camera, goal off axis": (_NARROW.camera, _NARROW.target, _NARROW.goal),
}


def _runs(job) -> list[tuple[str, float, bool, bool]]:
    """(end reason, time, whether the certificate rose, whether every sample was in V) of each run of a chunk."""
    name, starts, twists = job
    ctrl = nv.SE3Controller(*PROBLEMS[name])
    out = []
    for i, H in enumerate(starts):
        r = se3.simulate(ctrl, H) if twists is None else se3.simulate(ctrl, H, qdot0=twists[i])
        certificate = r.phi if twists is None else r.energy
        out.append((r.reason, float(r.t[-1]), bool(np.any(np.diff(certificate) > 0)), bool(se3.visible(
            ctrl.camera, ctrl.target, r.H).all())))
    return out


#: Sideways throws at the rim of the view (the wide camera, from (0.3, 0, 1) with the goal's rotation), m/s.
THROWS = (0.5, 1.0, 1.5, 2.0, 2.2, 2.5, 3.0)


def throws() -> list[tuple[float, float, float, str]]:
    """(speed, the bound 1 - phi >= exp(-E(0) / gain), the least 1 - phi reached, end) of each throw."""
    ctrl = nv.SE3Controller(*PROBLEMS["wide camera"])
    H0 = _pose(ctrl.goal[:3, :3], (0.3, 0.0, 1.0))
    out = []
    for speed in THROWS:
        xi = np.r_[speed, 0.0, 0.0, 0.0, 0.0, 0.0]
        r = se3.simulate(ctrl, H0, qdot0=xi)
        out.append((speed, float(np.exp(-ctrl.energy(H0, xi) / ctrl.gain)),
                    float(np.min(ctrl.one_minus_phi(r.H))), r.reason))
    return out


def _turned_starts(ctrl, n: int, rng) -> np.ndarray:
    """The goal's position, its rotation turned 150-180 degrees about the optical axis (those in V)."""
    out = []
    while len(out) < n:
        H = _pose(_turn((0, 0, 1), rng.uniform(np.radians(150), np.pi) * rng.choice((-1, 1))) @ ctrl.goal[:3, :3],
                  ctrl.goal[:3, 3])
        if se3.visible(ctrl.camera, ctrl.target, H):
            out.append(H)
    return np.array(out)


def per_state_cost(ctrl, n: int = 100_000, repeats: int = 5) -> dict[str, float]:
    """Nanoseconds a state of each generated SE(3) function through its batch kernel, one core (the median of
    ``repeats``), on n poses uniform over V."""
    from navservo._compiled import Compiled

    H = se3.random_starts(ctrl, n, np.random.default_rng(1))
    rows, _ = se3.poses(H)
    target = se3.target_vector(ctrl.camera, ctrl.target)
    zeta = nv.sense(ctrl.camera, ctrl.target, H)
    mu = se3.model(ctrl.camera, ctrl.target, H)[0]
    calls = {"navservo_se3_image": (rows, target), "navservo_se3_model": (rows, target),
             "navservo_se3_model_from_image": (zeta, target), "navservo_se3_pose_from_model": (mu, target),
             "navservo_se3_pose_from_image": (zeta, target), "navservo_se3_interaction": (rows, target),
             "navservo_se3_law": (rows, target, ctrl._goal_input),
             "navservo_se3_second_order": (np.hstack([rows, se3.random_twists(ctrl, H, np.random.default_rng(2))]),
                                           target, np.r_[ctrl._goal_input, ctrl.critical_damping])}
    out = {}
    for name, args in calls.items():
        f = Compiled(name)
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            f(*args)
            times.append(time.perf_counter() - t0)
        out[name] = 1e9 * float(np.median(times)) / n
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=10_000, help="starts a row (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("docs/results"))
    ap.add_argument("--cost-only", action="store_true",
                    help="measure only the per-state cost (se3-cost.md), not the runs (se3.md)")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    cost = per_state_cost(nv.SE3Controller(*PROBLEMS["wide camera"]))
    (args.out / "se3-cost.md").write_text("\n".join([
        "Per-state cost of the generated functions through their batch kernels (10^5 poses uniform over V, wide "
        "camera, one core, the median of 5; the allocation of the outputs included):", "",
        "| function | ns a state |", "|---|---:|", *(f"| `{k}` | {v:.0f} |" for k, v in cost.items())]) + "\n")
    print(f"wrote {args.out / 'se3-cost.md'}")
    if args.cost_only:
        return 0
    rng = np.random.default_rng(args.seed)
    twist_rng = np.random.default_rng(args.seed + 1)         # the second-order rows' twists: the first order's
    rows = []                                                # starts do not move
    with ProcessPoolExecutor(2) as pool:
        for name, problem in PROBLEMS.items():
            ctrl = nv.SE3Controller(*problem)
            turned = _turned_starts(ctrl, max(1, args.n // 10), rng)
            for kind, starts in (("uniform over V", se3.random_starts(ctrl, args.n, rng)),
                                 ("turned 150-180 deg about the axis", turned)):
                for plant in se3.PLANTS:
                    twists = None if plant == "first-order" else se3.random_twists(ctrl, starts, twist_rng)
                    t0 = time.perf_counter()
                    chunks = [(name, starts[i], None if twists is None else twists[i])
                              for i in np.array_split(np.arange(len(starts)), 16) if len(i)]
                    runs = [r for part in pool.map(_runs, chunks) for r in part]
                    reason = np.array([r[0] for r in runs])
                    t = np.array([r[1] for r in runs])
                    ok = reason == "converged"
                    rows.append((name, plant, kind, len(runs), 100 * ok.mean(), int((~ok).sum()),
                                 int(sum(not r[3] for r in runs)), int(sum(r[2] for r in runs)),
                                 np.median(t[ok]) if ok.any() else np.nan,
                                 np.percentile(t[ok], 95) if ok.any() else np.nan, time.perf_counter() - t0))
                    print(rows[-1], flush=True)
    lines = ["# SE(3): the navigation-function servo from many starts", "",
             f"{provenance()}: seed {args.seed}; continuous control (navservo.se3.simulate), success at pose error "
             "<= 1e-3 (rotation in radians, translation in sphere radii; second order the twist too, max(|w|, "
             "|v| / radius)) within 300 s.  The second-order starts are the first order's with twists from "
             "navservo.se3.random_twists (model speed uniform below 1) and the default, critical damping; their "
             "certificate is the energy, the first order's phi.", "",
             "| problem | plant | starts | n | converged % | other ends | left the view | certificate rose | "
             "median time (s) | p95 time (s) |", "|---|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for name, plant, kind, n, conv, other, left, rose, med, p95, _ in rows:
        lines.append(f"| {name} | {plant} | {kind} | {n} | {conv:.2f} | {other} | {left} | {rose} | {med:.3g} | "
                     f"{p95:.3g} |")
    lines += ["", "Sideways throws toward the rim of the view (wide camera, second order, from the goal's rotation at "
              "(0.3, 0, 1), twist (speed, 0, 0, 0, 0, 0)): the energy bound on 1 - phi, the least 1 - phi "
              "reached, and the end.", "", "| speed (m/s) | bound exp(-E(0) / gain) | least 1 - phi | end |",
              "|---:|---:|---:|---|",
              *(f"| {speed:g} | {bound:.2g} | {least:.2g} | {end} |" for speed, bound, least, end in throws())]
    lines += ["", "Problems: " + "; ".join(
        f"{name}: f = {c.focal_length:g}, half-angle {c.half_angle:g}, radius {t.radius:g}, point {t.point}, "
        f"goal at {tuple(np.round(g[:3, 3], 3).tolist())}" for name, (c, t, g) in PROBLEMS.items()) + "."]
    (args.out / "se3.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out / 'se3.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
