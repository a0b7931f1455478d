"""
From camera to command at 30 Hz
===============================

A complete loop a user can paste: a simulated camera in pixels senses the edge, ``ImageServo``
turns each frame into the velocity to hold until the next frame, and the plant ``q' = u`` holds it
for one period.  Replace ``camera_frame`` with a real detector and ``apply`` with a real robot.
"""

import numpy as np

import navservo as nv
from navservo import plots

# focal length, principal point and width, in pixels
cam = nv.Camera.from_pixels(800.0, 320.0, 640)
edge = nv.Edge(features=(-0.5, 0.0, 0.5))
ctrl = nv.EdgeController(cam, edge, goal=(0.0, 0.0, 3.0))
rate = 30.0
servo = nv.ImageServo(ctrl, rate)


def camera_frame(q):
    """The pixel columns of the three features at the true pose q (what a detector reports)."""
    return cam.to_pixels(nv.sense(cam, edge, q))


def apply(q, u, dt):
    """The first-order plant holding the velocity u for dt: exact for q' = u."""
    return q + u * dt


q = np.array([0.4, 1.0, 5.0])                        # the true pose, unknown to the servo
t, poses = 0.0, [q]
while t < 20.0:
    pixels = camera_frame(q)                         # sense
    u = servo.step(cam.to_image(pixels), t)          # step: pixels -> image coordinates -> command
    q = apply(q, u, 1.0 / rate)                      # apply, until the next frame
    t += 1.0 / rate
    poses.append(q)
    if np.abs(cam.to_image(pixels) - ctrl.goal_image).max() < 1e-6:
        break
error = np.linalg.norm(q - ctrl.goal)
print(f"{servo.frames} frames, status {servo.status!r}, pose error {error:.2e}")

# %%
# The frames as a Trajectory, drawn by navservo's own plot functions.
Q = np.array(poses)
T = np.arange(len(Q)) / rate
traj = nv.Trajectory(t=T, q=Q, z=nv.sense(cam, edge, Q), phi=ctrl.phi(Q),
                     u=np.gradient(Q, T, axis=0), one_minus_phi=ctrl.one_minus_phi(Q),
                     converged=True, final_error=error, reason="converged")
fig = plots.workspace_plot(ctrl, traj)

# %%
# The three features' images, frame by frame, between the image edges.
fig = plots.image_plot(ctrl, traj)
