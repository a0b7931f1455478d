"""A wrong camera model on many geometries: the calibration columns of the comparison, written as
docs/results/calibration.md (and .csv) by this script, never by hand.

    python benchmarks/calibration.py [--n 200] [--seeds 20] [--out docs/results]

Runs ``navservo compare``'s laws (nf and the classical ones) under every calibration column
(focal +-10 %, +-30 %, spacing +-10 %, +30 %, continuous and at 30 Hz) on `runtime/examples/edge.toml`,
two geometries of our own (a narrow camera and a wide one), the default problem, and ``--seeds``
random geometries drawn by ``random_geometry`` (random 1-4 were drawn after the metric's constants were
fixed; the second-order brake and the watch were shaped on random 2 and 5-12, and checked on 13-20, drawn
after).  For each geometry, plant and column the table gives nf's success and left-view rates beside the
best classical law's success, and under each table how many cells miss.  About 25 minutes on 2 cores at
the defaults.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from navservo import compare, config
from navservo.controller import EdgeController
from navservo.geometry import Camera, Edge
from navservo.registry import SERVO_PLANTS as PLANTS
from navservo.results import provenance

CLASSICAL = ("pbvs", "ibvs-current", "ibvs-desired", "ibvs-mean")
COLUMNS = ("none", "focal +10%", "focal -10%", "focal +30%", "focal -30%", "spacing +10%", "spacing -10%",
           "spacing +30%", "30 Hz focal +30%", "30 Hz spacing +10%")
EDGE_TOML = Path(__file__).resolve().parents[1] / "runtime" / "examples" / "edge.toml"
#: Our own geometries: (f, half-angle, features, goal, k).
OWN = {
    "narrow": (2.5, 0.45, (-0.3, 0.05, 0.35), (0.35, 0.2, 4.5), 5.0),
    "wide": (0.8, 0.9, (-0.6, -0.1, 0.4), (-0.3, -0.4, 3.5), 6.0),
}


def random_geometry(seed: int) -> EdgeController:
    """A random camera, edge and visible goal (focal 0.7..3, half-angle 0.3..0.9, features in
    (-0.6, 0.6) at least 0.08 apart, goal depth 1.5..6)."""
    rng = np.random.default_rng(seed)
    while True:
        f, alpha = float(rng.uniform(0.7, 3.0)), float(rng.uniform(0.3, 0.9))
        pi = np.sort(rng.uniform(-0.6, 0.6, 3))
        if np.min(np.diff(pi)) < 0.08:
            continue
        depth = float(rng.uniform(1.5, 6.0))
        goal = (float(rng.uniform(-0.6, 0.6)), float(rng.uniform(-0.5, 0.5) * depth * np.tan(alpha)), depth)
        try:
            return EdgeController(Camera(f, alpha), Edge(tuple(pi.tolist())), goal, float(rng.choice([5.0, 6.0])))
        except ValueError:      # the goal out of view: draw again
            continue


def geometries(seeds: int) -> dict[str, EdgeController]:
    out = {"edge.toml": config.load_problem(EDGE_TOML)[0], "default": compare.default_controller()}
    for name, (f, alpha, pi, goal, k) in OWN.items():
        out[name] = EdgeController(Camera(f, alpha), Edge(pi), goal, k)
    for s in range(1, seeds + 1):
        out[f"random {s}"] = random_geometry(s)
    return out


def measure(controllers: dict[str, EdgeController], n: int) -> list[dict]:
    rows = []
    for name, ctrl in controllers.items():
        start = time.time()
        cmp = compare.compare(ctrl, n, laws=["nf", *CLASSICAL], perturbations=list(COLUMNS), progress=True)
        table = {(r["controller"], r["plant"], r["perturbation"]): r for r in cmp.table()}
        for plant in PLANTS:
            for col in COLUMNS:
                nf = table[("nf", plant, col)]
                best = max(CLASSICAL, key=lambda law, p=plant, c=col: table[(law, p, c)]["success_rate"])
                rows.append({"geometry": name, "plant": plant, "perturbation": col, "n": n,
                             "nf_success": nf["success_rate"], "nf_left_view": nf["left_view_rate"],
                             "nf_median_time": nf["median_time"], "best_classical": best,
                             "best_success": table[(best, plant, col)]["success_rate"],
                             "best_median_time": table[(best, plant, col)]["median_time"]})
        print(f"{name}: {time.time() - start:.0f} s", flush=True)
    return rows


def markdown(rows: list[dict], controllers: dict[str, EdgeController]) -> str:
    out = ["# A wrong camera model on many geometries", "",
           f"{provenance()}; each cell is nf's success % (left view %) / the best "
           "classical law's success % (pbvs, ibvs-current, ibvs-desired, ibvs-mean), from the same "
           f"{rows[0]['n']} seeded starts (`navservo compare`, seed 0). ✗ marks nf more than 0.5 points below.", ""]
    for name, c in controllers.items():
        out.append(f"- **{name}**: f = {c.camera.focal_length:.4g}, α = {c.camera.half_angle:.4g}, features "
                   f"{tuple(round(p, 4) for p in c.edge.features)}, frame {c.edge.frame}, goal "
                   f"{tuple(round(float(v), 4) for v in c.goal)}, k = {c.k:g}")
    for plant in PLANTS:
        out += ["", f"## {plant}", "", "| geometry | " + " | ".join(COLUMNS) + " |",
                "|---|" + "---:|" * len(COLUMNS)]
        for name in controllers:
            cells = []
            for col in COLUMNS:
                r = next(r for r in rows if (r["geometry"], r["plant"], r["perturbation"]) == (name, plant, col))
                mark = " ✗" if r["nf_success"] < r["best_success"] - 0.005 else ""
                cells.append(f"{100 * r['nf_success']:.1f} ({100 * r['nf_left_view']:.1f}) / "
                             f"{100 * r['best_success']:.1f}{mark}")
            out.append(f"| {name} | " + " | ".join(cells) + " |")
        mine = [r for r in rows if r["plant"] == plant]
        left = sum(r["nf_left_view"] > 0 for r in mine)
        below = sum(r["nf_success"] < r["best_success"] - 0.005 for r in mine)
        out += ["", f"nf left the view from some start in {left} of {len(mine)} cells, and is more than 0.5 "
                f"points below the best classical law in {below}."]
    return "\n".join(out) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=200, help="starts per geometry (default 200)")
    parser.add_argument("--seeds", type=int, default=20, help="random geometries (default 20)")
    parser.add_argument("--out", default="docs/results", help="directory of calibration.md and .csv")
    args = parser.parse_args(argv)
    if args.n < 1 or args.seeds < 0:
        parser.error("--n must be at least 1 and --seeds at least 0")
    controllers = geometries(args.seeds)
    rows = measure(controllers, args.n)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "calibration.md").write_text(markdown(rows, controllers))
    with open(out / "calibration.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows({k: f"{v:.6g}" if isinstance(v, float) else v for k, v in r.items()} for r in rows)
    print(f"wrote {out / 'calibration.md'} and {out / 'calibration.csv'}")


if __name__ == "__main__":
    main()
