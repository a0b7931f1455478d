"""docs/results/robot.md: the demo's triangle from the demo's start in MuJoCo, in navservo's image servo
on navservo's own plant (exact zero-order hold at 30 Hz), and in navservo's continuous simulator.

    MUJOCO_GL=egl python benchmarks/robot_table.py [--out docs/results]

Each cell: when the servo switches to the goal edge, and when the goal edge's features are within the
robot's tolerance (RobotOptions.tolerance_px) of their goal image with the body at rest (MuJoCo: from
the detections; elsewhere from the exact image); MuJoCo's also the pose error left.  Second order with
K_d = 2, the image servo's.  Then the final pose error from random starts at two
frame widths.  About 2 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import navservo as nv
from navservo import robot
from navservo.results import provenance


def pixel_error(hyb, q) -> float:
    """The goal edge's largest feature error in pixels at the true pose q."""
    o = robot.RobotOptions()
    f_px = (o.width_px / 2) / np.tan(hyb.camera.half_angle)
    goal = hyb.palette[hyb.goal_edge]
    z = nv.sense(hyb.camera, goal.edge, q[None])[0]
    return float(np.max(np.abs(z - goal.goal_image)) * f_px / hyb.camera.focal_length)


def image_servo_cell(hyb, q0, plant: str) -> str:
    """The image servo at 30 Hz on navservo's plant, each command held a period (exactly integrated)."""
    servo = nv.ImageServo(hyb, 30.0, plant=plant)
    T, q, qd, mode, switch = 1 / 30, q0.copy(), np.zeros(3), None, None
    for k in range(120 * 30):
        z = [nv.sense(hyb.camera, c.edge, q[None])[0] if c.visible(q) else None for c in hyb.palette]
        u = servo.step(z, k * T, qdot=qd if plant == "second-order" else None)
        if mode is not None and servo.mode != mode and switch is None:
            switch = k * T
        mode = servo.mode
        if pixel_error(hyb, q) <= TOL and np.linalg.norm(qd) <= 1e-3 and servo.mode == hyb.goal_edge:
            return f"switch {switch:.2f} s, {TOL:g} px at {k * T:.1f} s"
        if plant == "first-order":
            q = q + u * T
        else:
            q, qd = q + qd * T + 0.5 * u * T * T, qd + u * T
    return "not within 120 s"


def simulator_cell(hyb, q0, plant: str) -> str:
    tr = nv.simulate(hyb, q0) if plant == "first-order" else nv.simulate(hyb, q0, qdot0=np.zeros(3), damping=2.0)
    errs = np.array([pixel_error(hyb, q) for q in tr.q])
    speed = np.zeros(len(tr.q)) if tr.qdot is None else np.linalg.norm(tr.qdot, axis=1)
    at = tr.t[np.flatnonzero((errs <= TOL) & (speed <= 1e-3))[0]]
    return f"switch {tr.switch_times[0]:.2f} s, {TOL:g} px at {at:.1f} s (1e-6 in pose at {tr.t[-1]:.1f} s)"


TOL = robot.RobotOptions().tolerance_px


def starts(hyb, q0, n: int = 5, seed: int = 0) -> list[np.ndarray]:
    """The demo's start and n seeded random poses (theta in [-1, 1], x in [-2, 2], y in [2.5, 7]) with an
    edge in view."""
    rng, out = np.random.default_rng(seed), [q0]
    while len(out) < n + 1:
        q = np.array([rng.uniform(-1, 1), rng.uniform(-2, 2), rng.uniform(2.5, 7)])
        if any(c.visible(q) for c in hyb.palette):
            out.append(q)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="docs/results", help="directory of robot.md")
    out = Path(parser.parse_args().out)
    hyb, q0 = robot.default_problem()
    o = robot.RobotOptions()
    lines = ["# The MuJoCo robot against navservo's own loops", "",
             f"{provenance('MUJOCO_GL=egl ')}: the demo's triangle from the demo's "
             f"start, {o.width_px} x {o.height_px} frames at {o.rate:g} Hz; each cell the switch to the goal edge "
             f"and when the goal edge's features are within {TOL:g} px of their goal image at rest (MuJoCo: from "
             "the detections, with the pose error that leaves; elsewhere from the exact image).", "",
             "| plant | MuJoCo | navservo's image servo on navservo's plant | navservo's continuous simulator |",
             "|---|---|---|---|"]
    for plant in ("first-order", "second-order"):
        r = robot.run(hyb, q0, plant=plant)
        mujoco = (f"switch {r.switch_times[0]:.2f} s, {TOL:g} px at {r.t[-1]:.1f} s "
                  f"({r.angle_error:.2g} rad, {r.position_error:.2g} m off)")
        lines.append(f"| {plant.replace('-', ' ')} | {mujoco} | {image_servo_cell(hyb, q0, plant)} | "
                     f"{simulator_cell(hyb, q0, plant)} |")
        print(lines[-1], flush=True)
    lines += ["", f"Where the servo comes to rest, from the demo's start and {len(starts(hyb, q0)) - 1} seeded "
              "random starts with some edge in view: the worst final pose error (and whether every run "
              "converged), by frame width.",
              "", "| frame width | first order | second order |", "|---|---|---|"]
    for width in (640, o.width_px):
        cells = []
        for plant in ("first-order", "second-order"):
            runs = [robot.run(hyb, q, plant=plant, options=robot.RobotOptions(width_px=width)) for q in starts(hyb, q0)]
            cells.append(f"{max(r.angle_error for r in runs):.2g} rad, {max(r.position_error for r in runs):.2g} m"
                         + ("" if all(r.converged for r in runs) else " (not all converged)"))
        lines.append(f"| {width} px | {cells[0]} | {cells[1]} |")
        print(lines[-1], flush=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / "robot.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'robot.md'}")


if __name__ == "__main__":
    main()
