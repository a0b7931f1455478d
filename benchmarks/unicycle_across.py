"""Exploration (not a shipped law): how fast a unicycle can leave the projected law's stall set along a level set.

    python benchmarks/unicycle_across.py [--t-max 200]

On the default problem (camera on the base at the axle), from four starts: the projected law's stall point and,
there, the linearization of the across field B J B^T grad phi (the admissible motion that keeps phi fixed): the
factor its leaves spiral away by in a revolution.  Then a prototype of Lopes & Koditschek's hybrid: down the
projected gradient until |B^T grad phi| / |grad phi| < 0.05, across (the direction that spirals out, by the sign
of grad phi . [b1, b2]) until the pose crosses the tangent plane of the goal's stable manifold (the admissible
plane at the goal), down again; unit-speed directions slowed near the goal, RK4 at 10 ms, for t_max seconds.

Each with navservo's phi (the image-space goal function |y - y*|^2) and with a weighted one, (y - y*)^T W (y - y*)
with W = A^-T S A^-1 / lambda_max (A = dy/dq at the goal, S = diag(1, 1/l^2, 1/l^2)): level sets round at the
goal.  Any positive definite W keeps the navigation-function property for k > 3 (at a critical point,
k grad N / N = grad log D; dotted with y - y*, 2k = sum over pairs of 2 (1 - r_ij) < 6, r_ij > 0 on ordered
triples).  The weighted phi is computed here in numpy from the compiled image and interaction matrix: a
prototype of a derivation, not the generated one.  Prints a table; nothing is written.
"""

from __future__ import annotations

import argparse

import numpy as np

import navservo as nv
from navservo import unicycle

CTRL = nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0))
GOAL = np.array(CTRL.goal)
STARTS = ((0.3, 0.5, 4.0), (-0.4, -0.6, 2.5), (0.1, 0.3, 4.0), (0.5, -0.5, 3.5))
QUARTER = np.array([[0.0, -1.0], [1.0, 0.0]])
PAIRS = ((0, 1), (0, 2), (1, 2))
ZE = CTRL.camera.image_edge


def _blowup(z):
    return z / ((ZE - z) * (ZE + z)), (ZE**2 + z**2) / (ZE**2 - z**2) ** 2


YSTAR = _blowup(CTRL.goal_image)[0]


def phi_grad(q, W):
    """phi and grad phi at q of the navigation function with goal function (y - y*)^T W (y - y*)."""
    z, L = nv.sense(CTRL.camera, CTRL.edge, q), CTRL.image_space(q).L[0]
    y, slope = _blowup(z)
    d, k = y - YSTAR, CTRL.k
    N, gN = d @ W @ d, 2 * W @ d
    D = np.prod([(y[i] - y[j]) ** 2 for i, j in PAIRS])
    glogD = np.array([sum(2 / (y[i] - y[j]) for j in range(3) if j != i) for i in range(3)])
    S = N**k + D
    phi = N / S ** (1 / k)
    return phi, L.T @ (slope * phi * (gN / N - (k * N ** (k - 1) * gN + D * glogD) / (k * S)))


def weights() -> dict:
    A = np.diag(_blowup(CTRL.goal_image)[1]) @ CTRL.image_space(GOAL).L[0]
    span = CTRL.edge.features[2] - CTRL.edge.features[0]
    Ai = np.linalg.inv(A)
    W = Ai.T @ np.diag([1.0, 1 / span**2, 1 / span**2]) @ Ai
    return {"navservo's phi (W = I)": np.eye(3), "round at the goal": W / np.linalg.eigvalsh(W)[-1]}


def rk4(f, q, h):
    k1 = f(q)
    k2 = f(q + h / 2 * k1)
    k3 = f(q + h / 2 * k2)
    k4 = f(q + h * k3)
    return q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def down(q, W):
    B, g = unicycle.field(q), phi_grad(q, W)[1]
    return -B @ np.linalg.solve(B.T @ B, B.T @ g)


def stall(q, W, h=0.02, steps=20_000):
    """Where the projected flow -(B^T B)^-1 B^T grad phi / (1 - phi) stops, from q."""
    for _ in range(steps):
        qn = rk4(lambda x: down(x, W) / (1 - phi_grad(x, W)[0]), q, h)
        if np.linalg.norm(qn - q) < 1e-10:
            break
        q = qn
    return q


def growth(q, W, eps=1e-6) -> float:
    def across(x):
        B = unicycle.field(x)
        return B @ (QUARTER @ (B.T @ phi_grad(x, W)[1]))

    D = np.column_stack([(across(q + eps * e) - across(q - eps * e)) / (2 * eps) for e in np.eye(3)])
    ev = np.linalg.eigvals(D)
    pair = ev[np.argsort(np.abs(ev))][1]
    return float(np.exp(2 * np.pi * abs(pair.real) / abs(pair.imag))) if abs(pair.imag) > 0 else np.inf


def bracket(q, eps=1e-6):
    B = unicycle.field(q)

    def derivative(column, direction):
        return (unicycle.field(q + eps * direction)[:, column]
                - unicycle.field(q - eps * direction)[:, column]) / (2 * eps)
    return derivative(1, B[:, 0]) - derivative(0, B[:, 1])


def hybrid(q, W, t_max, r_low=0.05, dt=0.01):
    """The prototype: (final pose error, switches, largest rise of phi in a step)."""
    Bg = unicycle.field(GOAL)
    normal = np.cross(Bg[:, 0], Bg[:, 1])
    mode, sign, side, t, switches, rise, last = "down", 1.0, 0.0, 0.0, 0, 0.0, phi_grad(q, W)[0]
    while t < t_max and np.linalg.norm(q - GOAL) > 1e-3:
        B, g = unicycle.field(q), phi_grad(q, W)[1]
        a = B.T @ g
        r = np.sqrt(a @ np.linalg.solve(B.T @ B, a)) / np.linalg.norm(g)
        s = normal @ (q - GOAL)
        if mode == "down" and r < r_low:
            mode, sign, side, switches = "across", -np.sign(g @ bracket(q)), np.sign(s), switches + 1
        elif mode == "across" and np.sign(s) != side:
            mode, switches = "down", switches + 1
        speed = min(1.0, 3 * np.linalg.norm(q - GOAL))

        def field(x, mode=mode, sign=sign, speed=speed):
            B, g = unicycle.field(x), phi_grad(x, W)[1]
            u = -np.linalg.solve(B.T @ B, B.T @ g) if mode == "down" else sign * QUARTER @ (B.T @ g)
            return B @ (u / np.linalg.norm(u) * speed)
        q = rk4(field, q, dt)
        t += dt
        now = phi_grad(q, W)[0]
        rise, last = max(rise, now - last), now
    return float(np.linalg.norm(q - GOAL)), switches, rise


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--t-max", type=float, default=200.0, help="seconds of each hybrid run (default: %(default)s)")
    args = p.parse_args()
    print("| phi | start | stall error | growth a revolution at the stall | hybrid: final error | switches | "
          "largest phi rise a step |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for name, W in weights().items():
        for q0 in STARTS:
            q = stall(np.array(q0), W)
            e, switches, rise = hybrid(np.array(q0), W, args.t_max)
            print(f"| {name} | {q0} | {np.linalg.norm(q - GOAL):.3f} | {growth(q, W):.4f} | {e:.2e} | {switches} | "
                  f"{rise:.1e} |", flush=True)


if __name__ == "__main__":
    main()
