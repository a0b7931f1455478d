"""The main job: `navservo demo` end to end, headless, and what its figures show."""

import subprocess
import sys

import matplotlib.pyplot as plt
import numpy as np
import pytest

import navservo as nv
from navservo import demo, plots


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    """`navservo demo` run once: (its output folder, its problem, its trajectory)."""
    out = tmp_path_factory.mktemp("demo") / "out"
    run = subprocess.run([sys.executable, "-m", "navservo.cli", "demo", "--out", str(out)],
                         capture_output=True, text=True, env={"MPLBACKEND": "Agg", "PATH": ""})
    assert run.returncode == 0, run.stdout + run.stderr
    assert "converged" in run.stdout and "switch" in run.stdout
    hybrid, _ = demo.demo_problem()
    return out, hybrid, nv.Trajectory.load(out / "trajectory.npz")


def _by_gid(ax, gid):
    return [a for a in ax.lines if a.get_gid() == gid]


def _legend(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def _switch_samples(tr):
    """The samples at the switch times, found by time (each switch begins a sample)."""
    return [int(np.flatnonzero(tr.t == ts)[0]) for ts in tr.switch_times]


def test_demo_runs_end_to_end(demo_run):
    out, _, tr = demo_run
    for name, least in [("workspace.png", 20_000), ("image_plane.png", 20_000), ("phi.png", 20_000),
                        ("motion.gif", 50_000), ("trajectory.npz", 10_000), ("trajectory.csv", 10_000)]:
        assert (out / name).stat().st_size > least, name
    assert not list(out.glob(".*tmp*"))  # nothing half-written left behind
    assert tr.converged and tr.mode[0] != 0 and tr.mode[-1] == 0 and len(tr.switch_times) >= 1


def test_demo_workspace_shows_the_goal_above_the_body_and_the_switch_where_it_happened(demo_run):
    _, hybrid, tr = demo_run
    fig = plots.workspace_plot(hybrid, tr)
    ax = fig.axes[0]
    (goal,), (body,) = _by_gid(ax, "goal"), _by_gid(ax, "body")
    assert goal.get_zorder() > body.get_zorder()               # the final body covers the goal otherwise
    assert np.allclose(goal.get_xydata(), hybrid.polygon.outline(hybrid.goal))
    assert np.allclose(body.get_xydata(), hybrid.polygon.outline(tr.q[-1]))
    (switch,) = _by_gid(ax, "switch")
    assert np.array_equal(switch.get_xydata(), tr.q[_switch_samples(tr), 1:])
    assert {"goal", "body", "switch of the active edge"} <= set(_legend(ax))
    plt.close(fig)


def test_demo_image_legend_lists_what_is_drawn_and_switches_are_marked(demo_run):
    _, hybrid, tr = demo_run
    fig = plots.image_plot(hybrid, tr)
    ax = fig.axes[0]
    drawn = {line.get_label() for line in ax.lines
             if line.get_label().startswith("edge") and np.isfinite(line.get_ydata()).any()}
    assert set(_legend(ax)) == drawn and "edge 1" in drawn and "edge 0" in drawn
    marks = [line.get_xdata()[0] for line in ax.lines if line.get_linestyle() == ":"]
    assert np.array_equal(marks, tr.switch_times)
    plt.close(fig)


def test_demo_phi_marks_the_switch_and_keeps_its_labels_inside(demo_run, ctrl):
    _, hybrid, tr = demo_run
    single = nv.simulate(ctrl, (0.2, 0.5, 3.5))
    for controller, traj in ((hybrid, tr), (ctrl, single)):
        fig = plots.phi_plot(controller, traj)
        fig.canvas.draw()
        box = fig.bbox
        for ax in fig.axes:
            for label in (ax.xaxis.label, ax.yaxis.label):
                if label.get_text():
                    e = label.get_window_extent()
                    assert box.x0 <= e.x0 and e.x1 <= box.x1 and box.y0 <= e.y0 and e.y1 <= box.y1, label.get_text()
        plt.close(fig)
    fig = plots.phi_plot(hybrid, tr)
    switch = [line for line in fig.axes[0].lines if line.get_label() == "switch"]
    assert [line.get_xdata()[0] for line in switch] == list(tr.switch_times)
    plt.close(fig)


def test_demo_animation_says_its_frames_are_log_spaced_and_shows_the_switch(demo_run, monkeypatch, tmp_path):
    _, hybrid, tr = demo_run
    seen = {}

    def capture(fig, draw, frames, path, dpi=70):
        titles = []
        for k in range(frames):
            draw(k)
            titles.append(fig.axes[0].get_title())
        seen.update(notes=[t.get_text() for t in fig.texts], titles=titles)
        plt.close(fig)
        return path

    monkeypatch.setattr(plots, "save_gif", capture)
    plots.animation(hybrid, tr, tmp_path / "a.gif", frames=12)
    assert any("log-spaced in time" in note for note in seen["notes"])
    times = [float(title.split()[2]) for title in seen["titles"]]     # "t = <t> s, active edge <e>"
    assert times[0] == 0 and times == sorted(times) and len(times) >= 12
    for i in _switch_samples(tr):                                     # the switch is a frame
        assert f"t = {tr.t[i]:.3g} s, active edge {tr.mode[i]}" in seen["titles"]
    assert f"{tr.t[-1]:.3g}" in seen["titles"][-1]


def test_demo_start_sees_only_another_edge():
    hybrid, q0 = demo.demo_problem()
    M = hybrid.margins(q0)[0]
    assert np.isnan(M[hybrid.goal_edge]) and np.isfinite(M).any()


def test_each_figure_renders_headless(tmp_path, ctrl):
    tr = nv.simulate(ctrl, (0.2, 0.5, 3.5))
    for fn in (plots.workspace_figure, plots.image_figure, plots.phi_figure):
        path = fn(ctrl, tr, tmp_path / f"{fn.__name__}.png")
        assert path.stat().st_size > 10_000
    assert plots.animation(ctrl, tr, tmp_path / "a.gif", frames=8).stat().st_size > 5_000


@pytest.fixture(scope="module")
def se3_demo_run(tmp_path_factory):
    """`navservo demo --se3` run once: (its output folder, its controller and start, its samples)."""
    out = tmp_path_factory.mktemp("demo-se3") / "out"
    run = subprocess.run([sys.executable, "-m", "navservo.cli", "demo", "--se3", "--out", str(out)],
                         capture_output=True, text=True, env={"MPLBACKEND": "Agg", "PATH": ""})
    assert run.returncode == 0, run.stdout + run.stderr
    assert "converged" in run.stdout and "never rising: True" in run.stdout
    ctrl, H0 = demo.se3_problem()
    return out, ctrl, H0, dict(np.load(out / "trajectory.npz"))


def test_the_se3_demo_writes_its_figures_and_reaches_the_goal_from_half_a_turn(se3_demo_run):
    out, ctrl, H0, samples = se3_demo_run
    for name in ("path3d.png", "image_plane.png", "phi.png"):
        assert (out / name).stat().st_size > 20_000, name
    assert not list(out.glob(".*"))
    turned = np.arccos((np.trace(H0[:3, :3] @ ctrl.goal[:3, :3].T) - 1) / 2)
    assert turned > np.radians(165)
    np.testing.assert_allclose(samples["H"][0], H0)
    assert ctrl.error(samples["H"][-1]) <= 1e-3 and (np.diff(samples["phi"]) <= 0).all()


def test_the_se3_image_shows_every_outline_inside_the_view_and_the_goal(se3_demo_run):
    from navservo import plots_se3, se3

    _, ctrl, _, samples = se3_demo_run
    traj = se3.SE3Trajectory(samples["t"], samples["H"], samples["phi"], samples["u"], "converged", 0.0, 0)
    fig = plots_se3.image_plot(ctrl, traj)
    ax = fig.axes[0]
    (rim,) = _by_gid(ax, "view")
    radius = np.linalg.norm(rim.get_xydata(), axis=1).max()
    assert radius == pytest.approx(ctrl.camera.focal_length * np.tan(ctrl.camera.half_angle))
    rings = _by_gid(ax, "outline")
    assert len(rings) >= 4 and all(np.linalg.norm(r.get_xydata(), axis=1).max() < radius for r in rings)
    np.testing.assert_allclose(rings[0].get_xydata(), plots_se3.outline(ctrl.camera, ctrl.target, traj.H[0]))
    (goal,) = _by_gid(ax, "goal")
    np.testing.assert_allclose(goal.get_xydata(), plots_se3.outline(ctrl.camera, ctrl.target, ctrl.goal))
    (point,) = _by_gid(ax, "point")
    np.testing.assert_allclose(point.get_xydata(), nv.sense(ctrl.camera, ctrl.target, traj.H)[:, 3:5])
    plt.close(fig)


def test_the_sphere_s_outline_is_where_rays_graze_it():
    """Each outline point's ray passes the centre at exactly the radius: it grazes the sphere."""
    from navservo import plots_se3

    ctrl, H0 = demo.se3_problem()
    ring = plots_se3.outline(ctrl.camera, ctrl.target, H0)
    rays = np.column_stack([ring / ctrl.camera.focal_length, np.ones(len(ring))])
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    p = H0[:3, 3]
    miss = np.linalg.norm(p - (rays @ p)[:, None] * rays, axis=1)
    np.testing.assert_allclose(miss, ctrl.target.radius, rtol=1e-12)
