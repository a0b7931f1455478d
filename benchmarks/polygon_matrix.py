"""The hybrid servo over a matrix of convex polygons and cameras: the README's table.

    python benchmarks/polygon_matrix.py runs [--n 100] [--plant first-order|second-order] [--only NAME,...]
    python benchmarks/polygon_matrix.py build

The matrix: regular 3- to 8-gons, 50 seeded random convex polygons (3 to 8 vertices, every angle
at least 5 degrees), triangles with a 5, 8, 11 and 15 degree vertex, rectangles 1:1 to 10:1 and the
paper's triangle, each with cameras of half-angle 20, 45 and 70 degrees.
- ``runs``: a servo per polygon and camera with the goal facing edge 0, from --n starts uniform
  over the poses where some edge is in view. It counts the runs that do not converge, samples with
  the active edge out of view, and level increases, and reports the slowest time to goal.
- ``build``: constructions at random goals near head-on with the goal edge in view, plus facing
  goals for edges 0 and 1. It counts failures and the slowest construction.

Both take minutes (``runs`` at --n 100: about 5 minutes first order, 20 minutes second order on
2 cores).
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import navservo as nv
from navservo.simulate import random_starts

HALF_ANGLES = (20, 45, 70)


def _angles(vertices: np.ndarray) -> np.ndarray:
    """Interior angles (radians) of a convex polygon given counter-clockwise."""
    s = np.roll(vertices, -1, 0) - vertices
    t = np.roll(s, -1, 0)
    return np.pi - np.abs(np.arctan2(s[:, 0] * t[:, 1] - s[:, 1] * t[:, 0], np.sum(s * t, 1)))


def _random_convex(rng) -> np.ndarray:
    while True:
        a = np.sort(rng.uniform(0, 2 * np.pi, rng.integers(3, 9)))
        P = np.c_[np.cos(a), np.sin(a)] * rng.uniform(0.3, 2.0, size=(1, 2))
        try:
            V = nv.Polygon(P).vertices
        except ValueError:
            continue
        L = np.linalg.norm(np.roll(V, -1, 0) - V, axis=1)
        if _angles(V).min() >= np.radians(5) and L.min() > 0.05 * L.max():
            return P


def polygons() -> list[tuple[str, np.ndarray]]:
    """(name, vertices) of every polygon of the matrix, seeded."""
    rng = np.random.default_rng(7)
    out = [(f"regular{n}", np.c_[np.cos(2 * np.pi * np.arange(n) / n), np.sin(2 * np.pi * np.arange(n) / n)])
           for n in range(3, 9)]
    out += [(f"random{i}", _random_convex(rng)) for i in range(50)]
    out += [(f"sharp{d}", np.array([[0, 0], [1, 0], [np.cos(np.radians(d)), np.sin(np.radians(d))]]))
            for d in (5, 8, 11, 15)]
    out += [(f"rect{a}", np.array([[0, 0], [a, 0], [a, 1], [0, 1]], float)) for a in (1, 2, 5, 10)]
    out += [("paper", np.array([[0, 0], [1, 0], [0.5, 0.866]]))]
    return out


def servo(P: np.ndarray, half_angle_deg: float) -> nv.HybridController:
    """The servo of the matrix: goal edge 0, faced from 1.5 body sizes beyond where it fills the view."""
    poly, cam = nv.Polygon(P), nv.Camera(half_angle=np.radians(half_angle_deg))
    size = np.ptp(P, axis=0).max()
    return nv.HybridController(cam, poly, goal=poly.facing_pose(0, 1.5 * size / np.tan(cam.half_angle) + size),
                               goal_edge=0)


def runs(h: nv.HybridController, n: int, plant: str, seed: int = 0) -> dict:
    """n runs from starts uniform over the poses where some edge is in view (within 2 goal depths)."""
    d = h.goal[2]
    starts = random_starts(h, n, np.random.default_rng(seed), box=((-np.pi, -2 * d, 0.05 * d), (np.pi, 2 * d, 2.5 * d)),
                           plant=plant)

    def run(x):
        return nv.simulate(h, x) if plant == "first-order" else nv.simulate(h, x[:3], qdot0=x[3:], damping=1.0)

    with ThreadPoolExecutor(2) as pool:
        trajectories = list(pool.map(run, starts))
    out = {"failed": 0, "out_of_view": 0, "level_up": 0, "slowest": 0.0, "reasons": {}}
    for tr in trajectories:
        if tr.converged:
            out["slowest"] = max(out["slowest"], float(tr.t[-1]))
        else:
            out["failed"] += 1
            out["reasons"][tr.reason] = out["reasons"].get(tr.reason, 0) + 1
        out["level_up"] += bool(np.any(np.diff(h.level[tr.mode]) > 0))
        out["out_of_view"] += any(not h.palette[e].visible(tr.q[tr.mode == e]).all() for e in np.unique(tr.mode))
    return out


def _goals(poly: nv.Polygon, cam: nv.Camera, rng, m: int) -> list[tuple[int, np.ndarray]]:
    """m random goals near head-on with their goal edge in view."""
    res: list[tuple[int, np.ndarray]] = []
    size = np.ptp(poly.vertices, axis=0).max()
    while len(res) < m:
        g = int(rng.integers(len(poly)))
        q = poly.facing_pose(g, rng.uniform(1.5, 6) * size / np.tan(cam.half_angle))
        q = q + rng.normal(0, [0.3, 0.2 * size, 0.2 * size])
        if np.isfinite(nv.sense(cam, poly.edges[g], q[None])[0]).all():
            res.append((g, q))
    return res


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("what", choices=("runs", "build"), help="runs from random starts, or constructions")
    parser.add_argument("--n", type=int, default=100, help="starts per polygon and camera (default 100)")
    parser.add_argument("--plant", choices=("first-order", "second-order"), default="first-order")
    parser.add_argument("--only", help="comma-separated polygon names (default: all 65)")
    args = parser.parse_args(argv)
    if args.n < 1:
        parser.error("--n: must be at least 1")
    chosen = [(name, P) for name, P in polygons() if not args.only or name in args.only.split(",")]
    if not chosen:
        parser.error(f"--only: no polygon named {args.only!r} (names: regular3..8, random0..49, sharp5/8/11/15, "
                     "rect1/2/5/10, paper)")
    if args.what == "build":
        rng, ok, failures, slowest = np.random.default_rng(1), 0, [], 0.0
        for name, P in chosen:
            poly = nv.Polygon(P)
            for deg in HALF_ANGLES:
                cam = nv.Camera(half_angle=np.radians(deg))
                for g, q in _goals(poly, cam, rng, 3) + [(e, poly.facing_pose(e, 4.0)) for e in range(2)]:
                    t = time.perf_counter()
                    try:
                        nv.HybridController(cam, poly, goal=q, goal_edge=g)
                        ok += 1
                    except ValueError as exc:
                        failures.append(f"{name} {deg} deg, goal edge {g}: {exc}")
                    slowest = max(slowest, time.perf_counter() - t)
        print(f"built {ok} of {ok + len(failures)}; slowest construction {slowest:.2f} s")
        print("\n".join(failures))
        return 0
    total = {"starts": 0, "failed": 0, "out_of_view": 0, "level_up": 0}
    slowest = (0.0, "")
    for name, P in chosen:
        for deg in HALF_ANGLES:
            t = time.perf_counter()
            r = runs(servo(P, deg), args.n, args.plant)
            for k in ("failed", "out_of_view", "level_up"):
                total[k] += r[k]
            total["starts"] += args.n
            if r["slowest"] > slowest[0]:
                slowest = (r["slowest"], f"{name}, {deg} deg")
            print(f"{name:9s} {deg:2d} deg  failed {r['failed']:3d}  out of view {r['out_of_view']}  level up "
                  f"{r['level_up']}  slowest {r['slowest']:8.1f} s  ({time.perf_counter() - t:.1f} s) {r['reasons']}",
                  flush=True)
    conv = total["starts"] - total["failed"]
    print(f"{args.plant}: {conv} of {total['starts']} converged ({100 * conv / total['starts']:.2f} %); "
          f"active edge out of view {total['out_of_view']}; level increased {total['level_up']}; "
          f"slowest {slowest[0]:.0f} s ({slowest[1]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
