"""docs/results/robot-se3.md: `navservo robot --se3` (the painted sphere in MuJoCo, the SE(3) image servo on the
detected frames) from the shipped start, the 180-degree start and 20 random visible starts, on each plant.

    MUJOCO_GL=egl python benchmarks/robot_se3.py [--n 20] [--plant P ...] [--workers 2] [--out docs/results]

The problem is the shipped `runtime/examples/sphere.toml`.  The 180-degree start is the goal turned half a turn
about the optical axis.  A random start is `se3.random_starts`' (uniform over V, seed 0) whose frame shows the
target's marks (the spot and a stripe detected in the ray-cast frame, `sphere_image.render`): from a frame where
they are foreshortened away near the sphere's limb no servo can start.  Each row: whether the run converged (the
detected image within `tolerance_px` of the goal image, at rest), its physical time, the true pose error it left
(MuJoCo's pose: rad and sphere radii), the frames where the true pose was outside V, and the frames not detected.
Second order: the energy's largest rise along the run at MuJoCo's state, relative to its start (the certificate is
the model's; the frames are rendered and detected).  About 13 minutes on 2 cores for both plants.
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from navservo import config, se3
from navservo import robot_se3 as rs
from navservo import sphere_image as si
from navservo.results import provenance

PROBLEM = Path(rs.__file__).resolve().parent / "examples" / "sphere.toml"


def starts(n: int, seed: int = 0) -> list[tuple[str, np.ndarray]]:
    """The shipped start, the 180-degree start and n random visible starts (the module's docstring)."""
    run = config.load_se3(PROBLEM)
    ctrl = run.controller
    turned = ctrl.goal.copy()
    turned[:3, :3] = se3.rotation((0.0, 0.0, np.pi)) @ ctrl.goal[:3, :3]
    out = [("sphere.toml's start", run.H0), ("the goal turned 180 degrees", turned)]
    camera = rs.pixel_camera(ctrl.camera, rs.SE3RobotOptions().width_px)
    rng = np.random.default_rng(seed)
    while len(out) < n + 2:
        for H in se3.random_starts(ctrl, n, rng):
            if len(out) < n + 2 and si.detect(si.render(camera, ctrl.target, H, supersample=2), camera) is not None:
                out.append((f"random {len(out) - 1}", H))
    return out


def one(job: tuple[str, str, np.ndarray]) -> tuple[float, float, float, rs.SE3RobotRun]:
    """(pose error at the start, wall time, the energy's largest relative rise (second order; else NaN), the run)."""
    plant, _, H0 = job
    ctrl = config.load_se3(PROBLEM).controller
    t0 = time.perf_counter()
    result = rs.run(ctrl, H0, plant=plant)
    result.images = []
    rise = np.nan
    if plant == "second-order":
        energy = ctrl.energy(result.H, result.twist)
        rise = float(max(np.max(np.diff(energy)), 0.0) / energy[0])
    return float(ctrl.error(H0)), time.perf_counter() - t0, rise, result


def verdict(plant: str, runs: list[tuple[str, rs.SE3RobotRun]]) -> str:
    """The plant's line: how many random starts, and others, converged, and whether every frame was in V."""
    random = [r.converged for name, r in runs if name.startswith("random")]
    others = [r.converged for name, r in runs if not name.startswith("random")]
    view = "every frame of every run" if all(r.in_view.all() for _, r in runs) else "NOT every frame"
    return (f"- {plant}: **{sum(random)} of {len(random)} random starts converged**, and {sum(others)} of the "
            f"{len(others)} others; the true pose in V at {view}.")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=20, help="random visible starts (default 20)")
    parser.add_argument("--plant", action="append", choices=se3.PLANTS, help="a plant, repeatable (default: both)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--out", default="docs/results", help="directory of robot-se3.md")
    args = parser.parse_args()
    o = rs.SE3RobotOptions()
    plants = args.plant or list(se3.PLANTS)
    chosen = starts(args.n)
    jobs = [(plant, name, H) for plant in plants for name, H in chosen]
    rows = []
    with ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        for k, ((plant, name, _), (e0, wall, rise, r)) in enumerate(zip(jobs, pool.map(one, jobs), strict=True), 1):
            line = (f"| {plant} | {name} | {e0:.3g} | {'yes' if r.converged else 'no'} | {r.t[-1]:.1f} | "
                    f"{r.final_error:.2g} | {r.pixel_error:.2g} | {int(np.sum(~r.in_view))} | "
                    f"{int(np.sum(~r.detected))} of {len(r.t)} | {'' if np.isnan(rise) else f'{rise:.1g}'} |")
            print(f"[{k}/{len(jobs)}] {line} ({wall:.0f} s wall)", flush=True)
            rows.append((plant, name, line, r))
    out = Path(args.out)
    lines = ["# `navservo robot --se3`: the painted sphere in MuJoCo", "",
             f"{provenance('MUJOCO_GL=egl ')}: `runtime/examples/sphere.toml`, {o.width_px} x {o.width_px} frames at "
             f"{o.rate:g} Hz, law {o.law} (first order: the twist, within {o.vmax:g} m/s and {o.wmax:g} rad/s; second "
             "order: its rate, as forces and torques); converged: the detected "
             f"image within {o.tolerance_px:g} px of the taught goal image, at rest.  Random starts: uniform over V "
             "(seed 0), kept where the start's frame shows the spot and a stripe.", "",
             *[verdict(plant, [(n, r) for p, n, _, r in rows if p == plant]) for plant in plants], "",
             "| plant | start | pose error at the start | converged | t (s) | pose error left (rad, sphere radii) | "
             "image error left (px) | frames out of V | frames not detected | energy's largest rise |",
             "|---|---|---:|---|---:|---:|---:|---:|---:|---:|"]
    lines += [line for _, _, line, _ in rows]
    for plant in plants:
        times = [r.t[-1] for p, _, _, r in rows if p == plant and r.converged]
        if times:
            lines.append(f"\n{plant}: median time to converge {np.median(times):.1f} s, longest {max(times):.1f} s "
                         "(physical).")
    out.mkdir(parents=True, exist_ok=True)
    (out / "robot-se3.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'robot-se3.md'}")


if __name__ == "__main__":
    main()
