"""The smoke check of an installed navservo (sdist or wheel, no extras): the README's first API lines."""

import numpy as np

import navservo as nv

cam = nv.Camera(focal_length=1.0, half_angle=np.pi / 4)
ctrl = nv.EdgeController(cam, nv.Edge(features=(-0.5, 0.0, 0.5)), goal=(0.0, 0.0, 3.0))
tr = nv.simulate(ctrl, np.array([0.2, 0.5, 3.5]))
assert tr.reason == "converged", tr.reason
servo = nv.ImageServo(ctrl, rate=30.0)
u = servo.step(nv.sense(cam, ctrl.edge, np.array([0.2, 0.5, 3.5])), 0.0)
assert servo.status == "ok" and np.all(np.isfinite(u)), (servo.status, u)
print(f"navservo {nv.__version__} from {nv.__file__}: simulate {tr.reason}, ImageServo.step -> {u}")
