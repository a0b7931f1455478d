"""The README's robot table: the demo's triangle from the demo's start in MuJoCo, in navservo's image servo
on navservo's own plant (exact zero-order hold at 30 Hz), and in navservo's continuous simulator.

    MUJOCO_GL=egl python benchmarks/robot_table.py

Each cell: when the servo switches to the goal edge, and when the goal edge's features are within 0.25 px
of their goal image with the body at rest (MuJoCo: from the detections; elsewhere from the exact image).
Second order with K_d = 2, the image servo's.  About 15 s on 2 cores.
"""

from __future__ import annotations

import numpy as np

import navservo as nv
from navservo import robot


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
        if pixel_error(hyb, q) <= 0.25 and np.linalg.norm(qd) <= 1e-3 and servo.mode == hyb.goal_edge:
            return f"switch {switch:.2f} s, 0.25 px at {k * T:.1f} s"
        if plant == "first-order":
            q = q + u * T
        else:
            q, qd = q + qd * T + 0.5 * u * T * T, qd + u * T
    return "not within 120 s"


def simulator_cell(hyb, q0, plant: str) -> str:
    tr = nv.simulate(hyb, q0) if plant == "first-order" else nv.simulate(hyb, q0, qdot0=np.zeros(3), damping=2.0)
    errs = np.array([pixel_error(hyb, q) for q in tr.q])
    speed = np.zeros(len(tr.q)) if tr.qdot is None else np.linalg.norm(tr.qdot, axis=1)
    at = tr.t[np.flatnonzero((errs <= 0.25) & (speed <= 1e-3))[0]]
    return f"switch {tr.switch_times[0]:.2f} s, 0.25 px at {at:.1f} s (1e-6 in pose at {tr.t[-1]:.1f} s)"


def main() -> None:
    hyb, q0 = robot.default_problem()
    print("| plant | MuJoCo | navservo's image servo on navservo's plant | navservo's continuous simulator |")
    print("|---|---|---|---|")
    for plant in ("first-order", "second-order"):
        r = robot.run(hyb, q0, plant=plant)
        mujoco = f"switch {r.switch_times[0]:.2f} s, 0.25 px at {r.t[-1]:.1f} s"
        print(f"| {plant.replace('-', ' ')} | {mujoco} | {image_servo_cell(hyb, q0, plant)} | "
              f"{simulator_cell(hyb, q0, plant)} |", flush=True)


if __name__ == "__main__":
    main()
