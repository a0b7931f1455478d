"""docs/results/robot-se3.md: `navservo robot --se3` (the painted sphere in MuJoCo, the SE(3) image servo on the
detected frames) from the shipped start, the 180-degree start and 20 random visible starts.

    MUJOCO_GL=egl python benchmarks/robot_se3.py [--n 20] [--workers 2] [--out docs/results]

The problem is the shipped `runtime/examples/sphere.toml`.  The 180-degree start is the goal turned half a turn
about the optical axis.  A random start is `se3.random_starts`' (uniform over V, seed 0) whose frame shows the
target's marks (the spot and a stripe detected in the ray-cast frame, `sphere_image.render`): from a frame where
they are foreshortened away near the sphere's limb no servo can start.  Each row: whether the run converged (the
detected image within `tolerance_px` of the goal image, at rest), its physical time, the true pose error it left
(MuJoCo's pose: rad and sphere radii), the frames where the true pose was outside V, and the frames not detected.
About 6 minutes on 2 cores.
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


def one(job: tuple[str, np.ndarray]) -> tuple[str, float, float, rs.SE3RobotRun]:
    name, H0 = job
    ctrl = config.load_se3(PROBLEM).controller
    t0 = time.perf_counter()
    result = rs.run(ctrl, H0)
    result.images = []
    return name, float(ctrl.error(H0)), time.perf_counter() - t0, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=20, help="random visible starts (default 20)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--out", default="docs/results", help="directory of robot-se3.md")
    args = parser.parse_args()
    o = rs.SE3RobotOptions()
    jobs = starts(args.n)
    rows = []
    with ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        for k, (name, e0, wall, r) in enumerate(pool.map(one, jobs), 1):
            line = (f"| {name} | {e0:.3g} | {'yes' if r.converged else 'no'} | {r.t[-1]:.1f} | {r.final_error:.2g} | "
                    f"{r.pixel_error:.2g} | {int(np.sum(~r.in_view))} | {int(np.sum(~r.detected))} of {len(r.t)} |")
            print(f"[{k}/{len(jobs)}] {line} ({wall:.0f} s wall)", flush=True)
            rows.append((name, line, r))
    random = [r for name, _, r in rows if name.startswith("random")]
    out = Path(args.out)
    lines = ["# `navservo robot --se3`: the painted sphere in MuJoCo", "",
             f"{provenance('MUJOCO_GL=egl ')}: `runtime/examples/sphere.toml`, {o.width_px} x {o.width_px} frames at "
             f"{o.rate:g} Hz, law {o.law}, speed limits {o.vmax:g} m/s and {o.wmax:g} rad/s; converged: the detected "
             f"image within {o.tolerance_px:g} px of the taught goal image, at rest.  Random starts: uniform over V "
             "(seed 0), kept where the start's frame shows the spot and a stripe.", "",
             f"**{sum(r.converged for r in random)} of {len(random)} random starts converged; the true pose in V at "
             f"{'every frame of every run' if all(r.in_view.all() for _, _, r in rows) else 'not every frame'}.**", "",
             "| start | pose error at the start | converged | t (s) | pose error left (rad, sphere radii) | "
             "image error left (px) | frames out of V | frames not detected |",
             "|---|---:|---|---:|---:|---:|---:|---:|"]
    lines += [line for _, line, _ in rows]
    times = [r.t[-1] for _, _, r in rows if r.converged]
    if times:
        lines += ["", f"Median time to converge {np.median(times):.1f} s, longest {max(times):.1f} s (physical)."]
    out.mkdir(parents=True, exist_ok=True)
    (out / "robot-se3.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'robot-se3.md'}")


if __name__ == "__main__":
    main()
