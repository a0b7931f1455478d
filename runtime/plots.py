"""Figures of a hybrid (or single-edge) run: the workspace, the image line, phi, an animation.

Needs matplotlib (the ``plot`` extra); renders without a display (Agg).  Each ``<name>_plot``
builds a Figure (for inspection; close it when done), each ``<name>_figure`` saves one to a
temporary name and renames, so an interrupted run leaves no half-written file.  Artists a
reader (or a test) looks for carry a gid: "goal", "body", "switch", "z1".."z3".
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import TABLEAU_COLORS, FuncNorm
from matplotlib.lines import Line2D
from PIL import Image

from .geometry import sense
from .hybrid import Polygon
from .results import atomic_path, staged

EDGE_COLORS = list(TABLEAU_COLORS.values())  # matplotlib's tab10


def _body(controller):
    """(polygon or None, list of edges, goal) of a hybrid or single-edge controller."""
    return controller.polygon, controller.edges, controller.goal


def _edge_points(edge, q):
    """The three features of an edge in the world frame of configuration q: (3, 2)."""
    th, x, y = edge.frame
    c, s = np.cos(q[0]), np.sin(q[0])
    R = np.array([[c, -s], [s, c]])
    ce, se = np.cos(th), np.sin(th)
    pts = np.array([[x + p * ce, y + p * se] for p in edge.features])
    return (R @ pts.T).T + q[1:]


def _outline(polygon: Polygon | None, edges, q):
    if polygon is not None:
        return polygon.outline(q)
    ends = _edge_points(edges[0], q)
    return ends[[0, 2]]


def _unicycle_view(runs, camera, mount) -> tuple[str, tuple]:
    """The camera and mount the runs (Trajectories of a unicycle plant) were made with; a given camera or
    mount must be theirs."""
    from .registry import UNICYCLES

    views = set()
    for tr in runs:
        if tr.plant not in UNICYCLES:
            raise ValueError(f"runs: a run of plant {tr.plant!r}; unicycle_plot draws plants {UNICYCLES}")
        views.add((tr.options.get("camera", "onboard"), tuple(tr.options.get("mount", (0.0, 0.0, 0.0)))))
    if len(views) > 1:
        raise ValueError(f"runs: made with different cameras or mounts {sorted(views)}; plot them apart")
    run_camera, run_mount = views.pop() if views else ("onboard", (0.0, 0.0, 0.0))
    if camera is not None and camera != run_camera:
        raise ValueError(f"camera: {camera!r}, but the runs were made with camera={run_camera!r}")
    if mount is not None and tuple(np.asarray(mount, float).tolist()) != run_mount:
        raise ValueError(f"mount: {tuple(mount)}, but the runs were made with mount={run_mount}")
    return run_camera, run_mount


def unicycle_plot(controller, runs, *, camera: str | None = None, mount=None):
    """Where a differential-drive base went, runs (Trajectories of plant "unicycle"...) of one controller: each
    base's path in the world (the landmark's frame, camera "onboard"; the camera's, "fixed"), its heading where
    it ended, the goal pose, and how each run ended (the title counts them).  camera and mount: the runs'
    (a different one given is a ValueError)."""
    from . import unicycle

    camera, mount = _unicycle_view(runs, camera, mount)
    plant = dict(camera=camera, mount=mount, world_in_camera=controller.camera.world_in_camera)
    fig, ax = plt.subplots(figsize=(8.0, 6.5))
    if camera == "onboard":
        for i, edge in enumerate(controller.edges):
            pts = _edge_points(edge, (0.0, 0.0, 0.0))
            ax.plot(pts[:, 0], pts[:, 1], "k-o", lw=3, ms=4, gid="landmark", label="landmark" if i == 0 else None)
    else:
        ax.plot(0, 0, "k^", ms=10, gid="camera", label="camera")
    ends = {"converged": ("o", "tab:green"), "stalled": ("X", "tab:red")}
    for i, tr in enumerate(runs):
        base = unicycle.base_pose(tr.q, **plant)
        ax.plot(base[:, 1], base[:, 2], color="tab:blue", lw=1, alpha=0.8, label="base path" if i == 0 else None)
        ax.plot(base[0, 1], base[0, 2], ".", color="tab:blue", ms=6, label="start" if i == 0 else None)
        marker, color = ends.get(tr.reason, ("s", "tab:orange"))
        th, x, y = base[-1]
        ax.plot(x, y, marker, color=color, ms=7, gid=tr.reason)
        ax.annotate("", (x - 0.7 * np.sin(th), y + 0.7 * np.cos(th)), (x, y),
                    arrowprops=dict(arrowstyle="->", color=color, lw=1.5), zorder=5)
    th, x, y = unicycle.base_pose(controller.goal, **plant)
    ax.plot(x, y, "*", color="tab:green", ms=14, gid="goal", label="goal (heading: arrow)")
    ax.annotate("", (x - 0.7 * np.sin(th), y + 0.7 * np.cos(th)), (x, y),
                arrowprops=dict(arrowstyle="->", color="tab:green", lw=2), zorder=5)
    for reason, (marker, color) in ends.items():
        ax.plot([], [], marker, color=color, ls="none", label=f"{reason} (heading: arrow)")
    count = {r: sum(tr.reason == r for tr in runs) for r in ("converged", "stalled", "left view")}
    others = sorted({tr.reason for tr in runs} - set(count))
    if others:
        ax.plot([], [], "s", color="tab:orange", ls="none", label=f"{', '.join(others)} (heading: arrow)")
    ax.set_title(f"Unicycle: of {len(runs)} runs {count['converged']} converged, {count['stalled']} stalled, "
                 f"{count['left view']} left the view"
                 + "".join(f", {sum(tr.reason == r for tr in runs)} {r}" for r in others))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    return fig


def _save(fig, path: Path, **kw) -> Path:
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, **kw)
    finally:
        plt.close(fig)
    return Path(path)


def _time_axis(ax, traj):
    """Linear near t = 0, logarithmic beyond: the quick start and the slow approach both show."""
    ax.set_xscale("symlog", linthresh=max(traj.t[-1] * 1e-4, 1e-9))
    ax.set_xlim(0, traj.t[-1])


def _mode(traj):
    return traj.mode if traj.mode is not None else np.zeros(len(traj.t), dtype=int)


def _switches(traj) -> np.ndarray:
    """The sample indices at which the active edge changes (the first sample on the new edge)."""
    return np.flatnonzero(np.diff(_mode(traj))) + 1


def _draw_workspace(ax, controller, traj, upto=None, outlines=12) -> list:
    """The workspace at sample ``upto`` (default: the end): ``_draw_scene`` and ``_draw_body``; returns the
    moving artists."""
    _draw_scene(ax, controller, traj)
    return _draw_body(ax, controller, traj, len(traj.q) - 1 if upto is None else upto, outlines)


def _draw_scene(ax, controller, traj) -> None:
    """What does not move: the field of view, the camera, the goal and the start, and the limits."""
    polygon, edges, goal = _body(controller)
    cam = controller.camera
    every = max(1, len(traj.q) // 50)
    pts = np.concatenate([_outline(polygon, edges, p) for p in (traj.q[0], goal, *traj.q[::every])])
    reach = 1.15 * max(np.max(pts[:, 1]), 1.0)
    ta = np.tan(cam.half_angle)
    ax.fill([0, -ta * reach, ta * reach], [0, reach, reach], color="0.93", zorder=0, label="field of view")
    ax.plot([0, -ta * reach], [0, reach], color="0.6", lw=0.8)
    ax.plot([0, ta * reach], [0, reach], color="0.6", lw=0.8)
    ax.plot([0], [0], marker="^", color="k", ms=9, zorder=5, label="camera")
    g = _outline(polygon, edges, goal)
    # above the body (zorder 2), which covers it at the end
    ax.plot(g[:, 0], g[:, 1], "--", color="tab:green", lw=1.8, label="goal", zorder=6, gid="goal")
    s0 = _outline(polygon, edges, traj.q[0])
    ax.plot(s0[:, 0], s0[:, 1], ":", color="k", lw=1.4, label="start")
    span = np.concatenate([pts, [[0, 0]]])
    pad = 0.1 * np.ptp(span, axis=0).max()
    ax.set_xlim(span[:, 0].min() - pad, span[:, 0].max() + pad)
    ax.set_ylim(-pad, span[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y, along the optical axis (m)")


def _draw_body(ax, controller, traj, upto: int, outlines: int) -> list:
    """What moves, up to sample ``upto``: faded outlines along the way, the body, rays to the active
    edge's features, the origin's path.  Returns its artists (an animation removes them)."""
    polygon, edges, _ = _body(controller)
    q = traj.q[: upto + 1]
    mode = _mode(traj)
    artists = []
    for i in np.linspace(0, len(q) - 1, min(outlines, len(q))).astype(int)[:-1]:
        o = _outline(polygon, edges, q[i])
        artists += ax.plot(o[:, 0], o[:, 1], color="tab:blue", lw=0.8, alpha=0.25 + 0.75 * i / max(1, len(traj.q) - 1))
    o = _outline(polygon, edges, q[-1])
    artists += ax.plot(o[:, 0], o[:, 1], color="tab:blue", lw=2.0, label="body", gid="body")
    active = int(mode[len(q) - 1])
    f = _edge_points(edges[active], q[-1])
    for p in f:
        artists += ax.plot([0, p[0]], [0, p[1]], color=EDGE_COLORS[active % 10], lw=0.7)
    artists += ax.plot(f[:, 0], f[:, 1], "o", color=EDGE_COLORS[active % 10], ms=4,
                       label=f"features of active edge {active}")
    artists += ax.plot(q[:, 1], q[:, 2], color="tab:orange", lw=1.0, label="body origin path")
    sw = _switches(traj)
    sw = sw[sw <= upto]
    if sw.size:
        artists += ax.plot(traj.q[sw, 1], traj.q[sw, 2], "X", color="tab:red", ms=9, zorder=7, gid="switch",
                           label="switch of the active edge")
    return artists


def workspace_plot(controller, traj):
    """The Figure of ``workspace_figure``."""
    fig, ax = plt.subplots(figsize=(8.5, 6.5))
    _draw_workspace(ax, controller, traj)
    what = ("the body servoed to its goal" if traj.converged else
            f"the body's path ({traj.reason}, {traj.final_error:.3g} from the goal)")
    ax.set_title(f"Workspace: {what}" + (" by a unicycle" if traj.plant == "unicycle" else ""))
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)     # beside the plot: it hides nothing
    return fig


def workspace_figure(controller, traj, path) -> Path:
    """Camera, field of view, the body along its path, the goal (on top), rays to the active edge's
    features, where the active edge switched."""
    return _save(workspace_plot(controller, traj), path, dpi=120, bbox_inches="tight")


def _images(controller, traj):
    _, edges, _ = _body(controller)
    return [sense(controller.camera, e, traj.q) for e in edges]


def image_plot(controller, traj):
    """The Figure of ``image_figure``."""
    ze = controller.camera.image_edge
    fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
    for e, z in enumerate(_images(controller, traj)):
        if not np.isfinite(z).any():        # never in view: nothing to draw, nothing in the legend
            continue
        for i in range(3):
            ax.plot(traj.t, z[:, i], color=EDGE_COLORS[e % 10], lw=1.2, label=f"edge {e}" if i == 0 else None)
    for s in ("-", ""):
        ax.axhline(float(s + "1") * ze, color="k", lw=1.5)
    ax.text(traj.t[-1], ze, " +zE", va="center")
    ax.text(traj.t[-1], -ze, " -zE", va="center")
    for ts in traj.switch_times if traj.switch_times is not None else ():
        ax.axvline(ts, color="0.5", ls=":", lw=1)
    _time_axis(ax, traj)
    ax.set_ylim(-1.1 * ze, 1.1 * ze)
    ax.set_xlabel(f"t ({traj.time_unit}; symmetric log scale)")
    ax.set_ylabel("image coordinate z (f units)")
    ax.set_title("Beads on a wire: feature images of each visible edge")
    ax.legend(loc="lower right", fontsize=8)
    return fig


def image_figure(controller, traj, path) -> Path:
    """The image line over time: the three 'beads' of every edge in view at some time, between -zE and zE."""
    return _save(image_plot(controller, traj), path, dpi=120)


def phi_plot(controller, traj):
    """The Figure of ``phi_figure``."""
    hybrid = traj.mode is not None
    if hybrid:
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True, gridspec_kw={"height_ratios": [3, 1]},
                                     layout="constrained")
        axes: list = [a1, a2]
    else:
        fig, a1 = plt.subplots(figsize=(8, 4), layout="constrained")
        axes = [a1]
    a1.semilogy(traj.t, np.maximum(traj.phi, 1e-300), label="phi")
    a1.semilogy(traj.t, np.maximum(traj.one_minus_phi, 1e-300), label="1 - phi")
    a1.set_ylabel("navigation function")
    a1.set_title("phi of the active controller" if hybrid else "phi along the run")
    if hybrid:
        a2.step(traj.t, _mode(traj), where="post", color="k")
        a2.set_ylabel("active edge")
        a2.set_yticks(sorted(set(_mode(traj).tolist())))
    axes[-1].set_xlabel(f"t ({traj.time_unit}; symmetric log scale)")
    for ax in axes:
        for ts in traj.switch_times if traj.switch_times is not None else ():
            ax.axvline(ts, color="tab:red", ls=":", lw=1, label="switch" if ax is a1 else None)
    _time_axis(a1, traj)
    a1.legend(fontsize=8)
    return fig


def phi_figure(controller, traj, path) -> Path:
    """phi of the active controller over time; for a polygon also the active edge, switch times marked."""
    return _save(phi_plot(controller, traj), path, dpi=120)


def _frames(traj, frames: int) -> np.ndarray:
    """Sample indices of an animation's frames: log-spaced in time, so the fast start and the slow
    approach both show, with the first and last samples and every switch."""
    t = traj.t
    tt = np.geomspace(max(t[1] if len(t) > 1 else 1e-6, 1e-9), max(t[-1], 1e-9), max(frames - 1, 1))
    near = np.searchsorted(t, tt).clip(0, len(t) - 1)
    return np.unique(np.concatenate([[0, len(t) - 1], near, _switches(traj)]))


def animation(controller, traj, path, frames: int = 60) -> Path:
    """A GIF of the motion with the image line beside it; frames log-spaced in time (``_frames``),
    each with its t, as a note on it says."""
    ze = controller.camera.image_edge
    images = _images(controller, traj)
    idx = _frames(traj, frames)
    fig, (aw, ai) = plt.subplots(1, 2, figsize=(9, 4.5), gridspec_kw={"width_ratios": [3, 1]})
    fig.text(0.01, 0.01, "frames log-spaced in time (t in each title)", fontsize=8, color="0.3")
    _draw_scene(aw, controller, traj)             # drawn once; each frame adds and removes what moves
    ai.axhline(ze, color="k")
    ai.axhline(-ze, color="k")
    ai.set_ylim(-1.1 * ze, 1.1 * ze)
    ai.set_xticks([])
    ai.set_ylabel("image line z")
    ai.set_title("image")
    moving: list = []

    def draw(k):
        i = idx[k]
        for artist in moving:
            artist.remove()
        moving[:] = _draw_body(aw, controller, traj, i, outlines=1)
        aw.set_title(f"t = {traj.t[i]:.3g} {traj.time_unit}, active edge {int(_mode(traj)[i])}")
        for e, z in enumerate(images):
            moving.extend(ai.plot(np.zeros(3), z[i], "o", color=EDGE_COLORS[e % 10], ms=7))

    return save_gif(fig, draw, len(idx), path)


def save_gif(fig, draw, frames: int, path, dpi: float = 70) -> Path:
    """A GIF of ``frames`` frames of fig, ``draw(k)`` updating it for frame k; each frame is drawn once,
    at the saved resolution (FuncAnimation.save draws every frame twice), and fig is closed."""
    fig.set_dpi(dpi)
    canvas = FigureCanvasAgg(fig)
    pictures = []
    try:
        for k in range(frames):
            draw(k)
            canvas.draw()
            pictures.append(Image.fromarray(np.asarray(canvas.buffer_rgba())).convert("RGB"))
    finally:
        plt.close(fig)
    with atomic_path(path) as tmp:
        pictures[0].save(tmp, format="GIF", save_all=True, append_images=pictures[1:], duration=100, loop=0)
    return Path(path)


def write_run(controller, traj, out, frames: int = 60) -> list[Path]:
    """Everything a run leaves behind in folder ``out``: the trajectory files and every figure."""
    out = Path(out)
    with staged(out) as stage:
        paths = [traj.save(stage / "trajectory.npz"), traj.to_csv(stage / "trajectory.csv"),
                 workspace_figure(controller, traj, stage / "workspace.png"),
                 image_figure(controller, traj, stage / "image_plane.png"),
                 phi_figure(controller, traj, stage / "phi.png"),
                 animation(controller, traj, stage / "motion.gif", frames=frames)]
    return [out / p.name for p in paths]


def success_norm(n: int) -> FuncNorm:
    """Colours of success % by the failure rate on a log scale, so 90, 99, 99.9 and 100 % (of n starts)
    each look different: one failure in n is a step from none."""
    floor = 50.0 / n

    def forward(s):
        return -np.log10(np.maximum(100.0 - np.asarray(s, dtype=float), floor))

    def inverse(v):
        return 100.0 - 10.0 ** -np.asarray(v, dtype=float)

    return FuncNorm((forward, inverse), vmin=0.0, vmax=100.0, clip=True)


def success_plot(comparison):
    """The Figure of ``success_figure``."""
    table = comparison.table()
    plants = list(dict.fromkeys(r["plant"] for r in table))
    laws = list(dict.fromkeys(r["controller"] for r in table))
    perts = list(dict.fromkeys(r["perturbation"] for r in table))
    rate = {(r["controller"], r["plant"], r["perturbation"]): 100 * r["success_rate"] for r in table}
    n = max(r["n"] for r in table)
    norm = success_norm(n)
    fig, axes = plt.subplots(len(plants), 1, figsize=(1.0 * len(perts) + 2.5, 0.45 * len(laws) * len(plants) + 2.2),
                             squeeze=False, sharex=True)
    for ax, plant in zip(axes[:, 0], plants, strict=True):
        grid = np.array([[rate.get((law, plant, p), np.nan) for p in perts] for law in laws])
        im = ax.imshow(grid, cmap="RdYlGn", norm=norm, aspect="auto")
        for (i, j), v in np.ndenumerate(grid):
            ax.text(j, i, f"{v:.1f}" if v < 99.95 else "100", ha="center", va="center", fontsize=7.5)
        ax.set_yticks(np.arange(len(laws)), laws)
        ax.set_title(f"success % — {plant} plant, {table[0]['n']} starts (seed {comparison.seed})", fontsize=10)
    axes[-1, 0].set_xticks(np.arange(len(perts)), perts, rotation=30, ha="right")
    ticks = [t for t in (0, 90, 99, 99.9, 99.99) if 100 - t > 50.0 / n] + [100]
    bar = fig.colorbar(im, ax=axes[:, 0].tolist(), shrink=0.8, ticks=ticks,
                       label="success % (colour: failure rate, log scale)")
    bar.ax.set_yticklabels([f"{t:g}" for t in ticks])
    return fig


def success_figure(comparison, path) -> Path:
    """Success rate (%) of every law under every perturbation: a heat map per plant, annotated, coloured
    by the failure rate on a log scale (``success_norm``)."""
    return _save(success_plot(comparison), path, dpi=110, bbox_inches="tight")


def _path_limits(ax, points: np.ndarray, pad: float = 0.12) -> None:
    """Equal-aspect limits around points (k, 2), padded."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    m = pad * max(np.ptp(points, axis=0).max(), 1e-9)
    ax.set_xlim(lo[0] - m, hi[0] + m)
    ax.set_ylim(lo[1] - m, hi[1] + m)
    ax.set_aspect("equal")


def example_plot(controller, key, runs):
    """The Figure of ``example_figure``."""
    law, plant, pert = key
    fig, (ax_z, ax_w) = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    ze = controller.camera.image_edge
    g = controller.goal
    styles = dict(zip(runs, ("--", "-"), strict=True))
    shown = [np.array([[0.0, 0.0], g[1:]])]          # the camera and the goal, and the converged paths
    for name, tr in runs.items():
        q, style = tr.q, styles[name]
        for i in range(3):
            ax_z.plot(tr.t, tr.z[:, i], style, color=EDGE_COLORS[i], gid=f"z{i + 1}")
        ax_w.plot(q[:, 1], q[:, 2], style, color="k", label=f"{name} ({tr.reason})")
        for k in np.linspace(0, len(q) - 1, 6).astype(int):
            ends = _edge_points(controller.edge, q[k])
            ax_w.plot(ends[[0, 2], 0], ends[[0, 2], 1], style, color="0.5", lw=2)
            if tr.reason == "converged" or k == 0:
                shown.append(ends)
        shown += [q[:1, 1:]] + ([q[:, 1:]] if tr.reason == "converged" else [])
    for s in (-1, 1):
        ax_z.axhline(s * ze, color="r", lw=0.8)
    ax_z.set_xscale("symlog", linthresh=1.0)
    ax_z.set_xlim(left=0)
    ax_z.set_xlabel("t (s)")
    ax_z.set_ylabel("image coordinate z (red: image edge)")
    handles = [Line2D([], [], ls=styles[name], color="k", label=name) for name in runs]
    handles += [Line2D([], [], color=EDGE_COLORS[i], label=f"z{i + 1}") for i in range(3)]
    ax_z.legend(handles=handles, fontsize=8)
    ax_z.set_title(f"{law} loses a feature; nf converges ({plant}, perturbation: {pert})", fontsize=10)
    ax_w.plot([g[1]], [g[2]], "g*", ms=12, label="goal", zorder=5)
    ax_w.plot([0], [0], "k^", ms=8, label="camera")
    pts = np.concatenate(shown)
    ray = 10 * np.abs(pts).max()                     # the field of view's edges, clipped by the limits
    ta = np.tan(controller.camera.half_angle)
    ax_w.plot([-ta * ray, 0, ta * ray], [ray, 0, ray], "r", lw=0.8, label="field of view")
    _path_limits(ax_w, pts)                          # around what converged: a path that runs off is clipped
    ax_w.set_xlabel("x")
    ax_w.set_ylabel("y")
    ax_w.legend(fontsize=8)
    return fig


def example_figure(controller, key, runs, path) -> Path:
    """One start, two laws: the image of each feature over time and the path in the plane, the
    plane's limits around the converged path, the goal and the camera."""
    return _save(example_plot(controller, key, runs), path, dpi=110)
