"""Figures of an SE(3) run (``navservo.se3``): the path in 3-D, the image over time, phi.

Needs matplotlib (the ``plot`` extra), like ``navservo.plots``.  Each ``<name>_plot`` builds a Figure,
each ``<name>_figure`` saves one atomically.  Artists a reader (or a test) looks for carry a gid: "view"
(the view's rim), "outline" (the sphere's outline at a sample), "goal" (its outline at the goal), "point"
(the marked point's image path), "tangent", "path" (the centre's path), "phi".
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import se3
from .plots import _save, plt

#: phi at V's saddle (a*, h*, b*, -c*), where V = 4: a start turned nearly half a turn lingers near it.
SADDLE_PHI = 0.8
#: How many samples of a run the image and the 3-D view draw the sphere at (evenly in pose error's log).
SNAPSHOTS = 6


def outline(camera: se3.PinholeCamera, target: se3.SphereTarget, H: np.ndarray, points: int = 120) -> np.ndarray:
    """The sphere's outline in the image at pose H, (points, 2): the images of the rays that graze it, at
    angle beta about the centre's direction d (the cone a pinhole projects to an ellipse)."""
    p = H[:3, 3]
    d = p / np.linalg.norm(p)
    beta = np.arcsin(target.radius / np.linalg.norm(p))
    e1 = np.cross(d, [0.0, 1.0, 0.0] if abs(d[1]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    a = np.linspace(0, 2 * np.pi, points)
    rays = np.cos(beta) * d + np.sin(beta) * (np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2)
    return camera.focal_length * rays[:, :2] / rays[:, 2:]


def snapshots(ctrl: se3.SE3Controller, traj: se3.SE3Trajectory, count: int = SNAPSHOTS) -> np.ndarray:
    """Sample indices to draw the sphere at: the first, the last, and between them evenly along the image's
    motion (the centre's and the marked point's image paths, and the tangent's turning at a tenth of the view's
    radius), so that the snapshots spread over what the camera saw change."""
    zeta = se3.sense(ctrl.camera, ctrl.target, traj.H)
    turn = np.abs(np.angle(np.exp(1j * np.diff(np.arctan2(zeta[:, 6], zeta[:, 5])))))
    reach = 0.1 * ctrl.camera.focal_length * np.tan(ctrl.camera.half_angle)
    step = (np.linalg.norm(np.diff(zeta[:, :2], axis=0), axis=1) + np.linalg.norm(np.diff(zeta[:, 3:5], axis=0), axis=1)
            + reach * turn)
    done = np.r_[0.0, np.cumsum(step)]
    levels = np.linspace(0, done[-1], count)
    return np.unique(np.r_[0, np.searchsorted(done, levels).clip(0, len(done) - 1), len(done) - 1])


def image_plot(ctrl: se3.SE3Controller, traj: se3.SE3Trajectory):
    """The image: the view's rim, the sphere's outline, the marked point and the tangent at the snapshots
    (darker later), the marked point's whole path, and the goal's outline, point and tangent dashed."""
    cam, tgt = ctrl.camera, ctrl.target
    zeta = se3.sense(cam, tgt, traj.H)
    rim = cam.focal_length * np.tan(cam.half_angle)
    fig, ax = plt.subplots(figsize=(6.5, 6.5), layout="constrained")
    a = np.linspace(0, 2 * np.pi, 240)
    ax.plot(rim * np.cos(a), rim * np.sin(a), color="k", lw=1.5, gid="view", label="the view's rim")
    ax.plot(zeta[:, 3], zeta[:, 4], color="tab:orange", lw=1, gid="point", label="marked point's path")
    arrow = 0.08 * rim
    idx = snapshots(ctrl, traj)
    labelled: list[np.ndarray] = []
    for k, i in enumerate(idx):
        shade = plt.cm.Blues(0.35 + 0.65 * k / max(len(idx) - 1, 1))
        ring = outline(cam, tgt, traj.H[i])
        top = ring[np.argmax(ring[:, 1])]
        ax.plot(ring[:, 0], ring[:, 1], color=shade, lw=1.2, gid="outline",
                label="sphere's outline (darker later)" if k == 0 else None)
        m, tau = zeta[i, 3:5], zeta[i, 5:7]
        ax.plot(*m, "o", color=shade, ms=4)
        ax.annotate("", tuple(m + arrow * tau), tuple(m), arrowprops=dict(arrowstyle="->", color=shade, lw=1.2),
                    gid="tangent")
        if all(np.linalg.norm(top - q) > 0.1 * rim for q in labelled):        # no label over another
            labelled.append(top)
            ax.annotate(f"t = {traj.t[i]:.3g} s", tuple(top), fontsize=7, color=shade, ha="center", va="bottom")
    goal = se3.sense(cam, tgt, ctrl.goal)
    ring = outline(cam, tgt, ctrl.goal)
    ax.plot(ring[:, 0], ring[:, 1], "--", color="tab:green", lw=1.5, gid="goal", label="goal")
    ax.annotate("", tuple(goal[3:5] + arrow * goal[5:7]), tuple(goal[3:5]),
                arrowprops=dict(arrowstyle="->", color="tab:green", lw=1.5, ls="--"))
    ax.set_aspect("equal")
    ax.set_xlim(-1.08 * rim, 1.08 * rim)
    ax.set_ylim(-1.08 * rim, 1.08 * rim)
    ax.set_xlabel("image x (focal units times tan)")
    ax.set_ylabel("image y")
    ax.set_title("the image: the sphere stays inside the view; its tangent turns to the goal's")
    ax.legend(fontsize=8, loc="lower left")
    return fig


def _sphere(ax, H: np.ndarray, radius: float, color, lw: float = 0.5) -> None:
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 16), np.linspace(0, np.pi, 9))
    x, y, z = (radius * f + H[k, 3] for k, f in enumerate(
        (np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v))))
    ax.plot_wireframe(x, z, y, color=color, lw=lw)


def camera_view(ax, camera: se3.PinholeCamera, depth: float) -> None:
    """The camera and its view cone to ``depth`` in 3-D axes of the camera frame, z (the optical axis) drawn to the
    right: the axes labelled, scaled and turned to show it."""
    rim = depth * np.tan(camera.half_angle)
    a = np.linspace(0, 2 * np.pi, 120)
    ax.plot(rim * np.cos(a), np.full_like(a, depth), rim * np.sin(a), color="k", lw=1, gid="view",
            label="the view cone")
    for ang in np.linspace(0, 2 * np.pi, 8, endpoint=False):
        ax.plot([0, rim * np.cos(ang)], [0, depth], [0, rim * np.sin(ang)], color="0.6", lw=0.6)
    ax.scatter([0], [0], [0], color="k", marker="^", s=30, label="camera")
    ax.set_xlabel("x")
    ax.set_ylabel("z (optical axis)")
    ax.set_zlabel("y")
    ax.set_box_aspect((2 * rim, depth, 2 * rim))
    ax.view_init(elev=18, azim=-25)


def path_plot(ctrl: se3.SE3Controller, traj: se3.SE3Trajectory):
    """The 3-D view in the camera frame (z, the optical axis, drawn to the right): the view cone, the sphere's
    centre path, the sphere with its marked point and tangent at the snapshots, the goal dashed."""
    cam, tgt = ctrl.camera, ctrl.target
    fig = plt.figure(figsize=(8, 6), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    P = traj.H[:, :3, 3]
    camera_view(ax, cam, 1.15 * float(max(P[:, 2].max(), ctrl.goal[2, 3])))
    ax.plot(P[:, 0], P[:, 2], P[:, 1], color="tab:blue", lw=1.5, gid="path", label="the centre's path")
    idx = snapshots(ctrl, traj)
    for k, i in enumerate(idx):
        shade = plt.cm.Blues(0.35 + 0.65 * k / max(len(idx) - 1, 1))
        _sphere(ax, traj.H[i], tgt.radius, shade)
        R, p = traj.H[i, :3, :3], traj.H[i, :3, 3]
        m = p + tgt.radius * R @ np.asarray(tgt.point)
        t = 2 * tgt.radius * R @ np.asarray(tgt.tangent)
        ax.scatter([m[0]], [m[2]], [m[1]], color="tab:orange", s=10)
        ax.quiver(m[0], m[2], m[1], t[0], t[2], t[1], color="tab:red", lw=1.2)
    _sphere(ax, ctrl.goal, tgt.radius, "tab:green", lw=0.8)
    ax.plot([], [], color="tab:green", label="goal")
    ax.plot([], [], color="tab:red", label="tangent at the marked point")
    ax.set_title(f"the path in the camera frame ({traj.reason} at t = {traj.t[-1]:.3g} s)")
    ax.legend(fontsize=8, loc="upper left")
    return fig


def phi_plot(ctrl: se3.SE3Controller, traj: se3.SE3Trajectory):
    """phi and the pose error over time (log scales); second order also the energy."""
    fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
    ax.semilogy(traj.t, np.maximum(traj.phi, 1e-300), gid="phi", label="phi")
    ax.semilogy(traj.t, np.maximum(ctrl.error(traj.H), 1e-300), label="pose error (rad, sphere radii)")
    if traj.energy is not None:
        ax.semilogy(traj.t, np.maximum(traj.energy, 1e-300), label="energy (never rises)")
    ax.axhline(SADDLE_PHI, color="0.5", ls=":", lw=1, label="phi at the saddle (the tangent turned half a turn)")
    ax.set_xlabel("t (s)")
    ax.set_title(f"phi along the run ({traj.plant}): it never rises")
    ax.legend(fontsize=8)
    return fig


def write_run(ctrl: se3.SE3Controller, traj: se3.SE3Trajectory, out) -> list[Path]:
    """The run's figures and its samples (trajectory.npz: t, H, phi, u, and qdot and energy second order) in
    folder ``out``."""
    from .results import atomic_path, staged

    out = Path(out)
    with staged(out) as stage:
        samples: dict = dict(t=traj.t, H=traj.H, phi=traj.phi, u=traj.u)
        if traj.qdot is not None:
            samples.update(qdot=traj.qdot, energy=traj.energy)
        with atomic_path(stage / "trajectory.npz") as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **samples)
        paths = [stage / "trajectory.npz",
                 _save(path_plot(ctrl, traj), stage / "path3d.png", dpi=110),
                 _save(image_plot(ctrl, traj), stage / "image_plane.png", dpi=110),
                 _save(phi_plot(ctrl, traj), stage / "phi.png", dpi=110)]
    return [out / p.name for p in paths]
