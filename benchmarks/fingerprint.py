"""Fingerprints of navservo's runs: a hash of every number a fixed set of runs produces.

Record them before a refactoring and compare after: the same arithmetic gives the same bits.

    python benchmarks/fingerprint.py --write before.json
    python benchmarks/fingerprint.py --check before.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys

import numpy as np

import navservo as nv
from navservo import compare


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(np.asarray(a, dtype=np.float64)).tobytes())
    return h.hexdigest()[:16]


def _trajectory(tr) -> str:
    return _digest(tr.t, tr.q, *([tr.qdot] if getattr(tr, "qdot", None) is not None else [])) + f":{tr.reason}"


def _monte_carlo(mc) -> str:
    return _digest(mc.starts, mc.times, mc.errors, mc.evaluations, mc.min_one_minus_phi) + ":" + ",".join(
        sorted(set(map(str, mc.reasons))))


def _servo(servo, cam, body, q0, steps=60, rate=30.0):
    """Drive a first-order servo through an exact simulated camera; every command's bits."""
    q = np.array(q0, dtype=float)
    us = []
    for i in range(steps):
        z = nv.sense(cam, body, q) if not isinstance(body, list) else [_sense(cam, e, q) for e in body]
        u = servo.step(z, i / rate)
        us.append(np.asarray(u, dtype=float))
        q = q + np.asarray(u) / rate        # a crude plant; only the bits matter
    return _digest(*us)


def _sense(cam, edge, q):
    try:
        return nv.sense(cam, edge, q)
    except ValueError:
        return None


def fingerprints() -> dict[str, str]:
    out: dict[str, str] = {}
    cam = nv.Camera(focal_length=1.0, half_angle=np.pi / 4)
    edge = nv.Edge()
    ctrl = nv.EdgeController(cam, edge, goal=(0.0, 0.0, 3.0))
    paper = nv.EdgeController(cam, edge, k=4.0, metric="identity", gain=1.0)
    q = (0.2, 0.5, 3.5)
    Q = np.array([[0.2, 0.5, 3.5], [-0.1, -0.4, 2.5], [0.3, 0.2, 4.0]])
    out["evaluate"] = _digest(ctrl.phi(Q), ctrl.grad(Q), ctrl.u(Q), paper.u(Q))
    out["simulate"] = _trajectory(nv.simulate(ctrl, q))
    out["simulate-2nd"] = _trajectory(nv.simulate(ctrl, q, qdot0=(0, 0.01, 0), damping=2.0))
    out["simulate-30Hz"] = _trajectory(nv.simulate(paper, q, rate=30.0, vmax=0.5))
    out["monte_carlo"] = _monte_carlo(nv.monte_carlo(ctrl, 200, seed=0))
    tri = nv.Polygon([(0, 0), (1, 0), (0.5, 0.8)])
    hyb = nv.HybridController(cam, tri, goal=(0.0, -0.5, 4.0), goal_edge=0)
    tr = nv.simulate(hyb, (2.5, 1.0, 5.0))
    out["hybrid"] = _trajectory(tr) + ":" + ",".join(map(str, np.asarray(tr.mode).tolist()[-3:]))
    out["hybrid-2nd"] = _trajectory(nv.simulate(hyb, (2.5, 1.0, 5.0), qdot0=(0, 0.1, 0), damping=1.0))
    out["hybrid-mc"] = _monte_carlo(nv.monte_carlo(hyb, 100, seed=1))
    out["servo"] = _servo(nv.ImageServo(ctrl, rate=30.0), cam, edge, (0.2, 0.5, 3.5))
    out["servo-delay-ekf"] = _servo(nv.ImageServo(ctrl, 30.0, delay=1, noise=0.003), cam, edge, (0.2, 0.5, 3.5))
    out["servo-polygon"] = _servo(nv.ImageServo(hyb, 30.0), cam, hyb.edges, (2.5, 1.0, 5.0), steps=120)
    cmp = compare.compare(ctrl, 40, perturbations=["none", "30 Hz", "noise 0.003"], workers=1)
    out["compare"] = _digest(*[[v for v in r.values() if isinstance(v, (int, float))] for r in cmp.table()])
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", metavar="FILE", help="record the fingerprints")
    g.add_argument("--check", metavar="FILE", help="compare with recorded fingerprints")
    a = p.parse_args(argv)
    now = fingerprints()
    if a.write:
        with open(a.write, "w") as f:
            json.dump(now, f, indent=1)
        print(f"wrote {len(now)} fingerprints to {a.write}")
        return 0
    with open(a.check) as f:
        then = json.load(f)
    bad = [k for k in then if then[k] != now.get(k)]
    for k in then:
        print(f"{'same   ' if k not in bad else 'CHANGED'} {k}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
