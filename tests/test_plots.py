"""What each figure of navservo.plots claims, checked on the Figure before it is saved."""

import dataclasses

import matplotlib.pyplot as plt
import numpy as np
import pytest

import navservo as nv
from navservo import compare, demo, plots


def test_image_legend_lists_only_edges_ever_in_view():
    hybrid, _ = demo.demo_problem()
    # a small step from the goal, where the goal edge faces the camera and the triangle's others face away
    tr = nv.simulate(hybrid, np.asarray(hybrid.goal) + (0.05, 0.05, 0.1))
    assert tr.converged and set(tr.mode.tolist()) == {0}
    fig = plots.image_plot(hybrid, tr)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["edge 0"]
    assert {line.get_label() for line in ax.lines if line.get_label().startswith("edge")} == {"edge 0"}
    plt.close(fig)


def _comparison(rates, n=1000):
    """One plant and perturbation; law 'law <r>' converges from r of n starts, the rest leave the view."""
    reason = compare.RESULTS.index("reason")
    outcomes = {}
    for r in rates:
        res = np.zeros((n, len(compare.RESULTS)))
        res[:, reason] = compare.REASONS.index("left view")
        res[: round(r * n), reason] = compare.REASONS.index("converged")
        outcomes[(f"law {r}", "first-order", "none")] = res
    return compare.Comparison(starts={}, outcomes=outcomes)


def test_success_colours_separate_90_99_99_9_and_100_percent():
    fig = plots.success_plot(_comparison([0.9, 0.99, 0.999, 1.0]))
    ax = fig.axes[0]
    (im,) = ax.images
    grid = np.asarray(im.get_array()).ravel()
    assert np.allclose(grid, [90, 99, 99.9, 100])
    rgb = im.cmap(im.norm(grid))[:, :3]
    steps = np.linalg.norm(np.diff(rgb, axis=0), axis=1)
    assert (steps > 0.1).all(), steps       # on a linear 0-100 scale the last steps are ~0.02
    assert [t.get_text() for t in ax.texts] == ["90.0", "99.0", "99.9", "100"]
    plt.close(fig)


def test_example_plane_frames_the_converged_path_and_the_legend_names_each_feature():
    ctrl = compare.default_controller()
    nf = nv.simulate(ctrl, (0.4, -1.0, 2.0))
    assert nf.converged
    away = np.linspace(0, 1, len(nf.t))[:, None] * (0.0, 20.0, 20.0)      # a law that runs off 20 m
    lost = dataclasses.replace(nf, q=nf.q + away, reason="diverged", converged=False)
    fig = plots.example_plot(ctrl, ("ibvs-mean", "first-order", "none"), {"ibvs-mean": lost, "nf": nf})
    ax_z, ax_w = fig.axes
    (x0, x1), (y0, y1) = ax_w.get_xlim(), ax_w.get_ylim()
    shown = np.vstack([nf.q[:, 1:], [ctrl.goal[1:]], [[0.0, 0.0]]])
    assert (shown[:, 0] >= x0).all() and (shown[:, 0] <= x1).all()
    assert (shown[:, 1] >= y0).all() and (shown[:, 1] <= y1).all()
    span = np.ptp(shown, axis=0)
    assert max(span[0] / (x1 - x0), span[1] / (y1 - y0)) > 0.6   # the path fills the panel, not +-20 m
    legend = ax_z.get_legend()
    entries = dict(zip([t.get_text() for t in legend.get_texts()], legend.legend_handles, strict=True))
    for i in (1, 2, 3):
        lines = [line for line in ax_z.lines if line.get_gid() == f"z{i}"]
        assert len(lines) == 2 and {line.get_color() for line in lines} == {entries[f"z{i}"].get_color()}
    assert entries["ibvs-mean"].get_linestyle() == "--" and entries["nf"].get_linestyle() == "-"
    plt.close(fig)


def test_the_workspace_title_says_how_the_run_ended(ctrl_image):
    """Once 'the body servoed to its goal' over a unicycle's run that stalled a body length away."""
    for plant, start in (("first-order", (0.1, 0.2, 3.5)), ("unicycle", (0.1, 0.3, 4.0))):
        law = {"unicycle_law": "down"} if plant == "unicycle" else {}           # the projected law stalls
        tr = nv.simulate(ctrl_image, start, plant=plant, t_max=60, **law)
        fig = plots.workspace_plot(ctrl_image, tr)
        title = fig.axes[0].get_title()
        if plant == "first-order":
            assert tr.converged and title == "Workspace: the body servoed to its goal"
        else:
            assert tr.reason == "stalled" and title.startswith("Workspace: the body's path (stalled, ")
            assert title.endswith("from the goal) by a unicycle")
        plt.close(fig)


def test_the_unicycle_figure_counts_how_runs_ended_and_marks_each_end_where_the_base_stopped(ctrl_image):
    from navservo import unicycle

    runs = [nv.simulate(ctrl_image, q0, plant="unicycle", unicycle_law="down", t_max=60)
            for q0 in ((0.1, 0.3, 4.0), (-0.2, -0.5, 3.5))]
    runs.append(nv.simulate(ctrl_image, (0.1, 0.3, 4.0), plant="unicycle", t_max=60))     # the hybrid converges
    reasons = [tr.reason for tr in runs]
    fig = plots.unicycle_plot(ctrl_image, runs)
    ax = fig.axes[0]
    assert ax.get_title() == (f"Unicycle: of 3 runs {reasons.count('converged')} converged, "
                              f"{reasons.count('stalled')} stalled, 0 left the view")
    assert "stalled" in reasons
    for tr in runs:
        (mark,) = [line for line in ax.lines if line.get_gid() == tr.reason and line.get_xdata()[0] ==
                   unicycle.base_pose(tr.q[-1])[1]]
        assert mark.get_ydata()[0] == unicycle.base_pose(tr.q[-1])[2]
    (goal,) = [line for line in ax.lines if line.get_gid() == "goal"]
    assert (goal.get_xdata()[0], goal.get_ydata()[0]) == (0.0, -3.0)       # the camera 3 m before the landmark
    plt.close(fig)


def test_unicycle_plot_takes_the_runs_camera_and_mount_and_names_every_ending(ctrl_image):
    # the runs' camera and mount were ignored (the onboard default drew fixed-camera runs in the wrong frame),
    # and runs at the time limit were drawn but left out of the title and legend
    from navservo import unicycle

    mount = (0.3, 0.1, -0.2)
    runs = [nv.simulate(ctrl_image, (0.1, 0.3, 4.0), plant="unicycle-second-order", camera="fixed", mount=mount,
                        t_max=5)]
    assert runs[0].reason == "time limit"
    fig = plots.unicycle_plot(ctrl_image, runs)
    ax = fig.axes[0]
    base = unicycle.base_pose(runs[0].q[-1], camera="fixed", mount=mount)
    (mark,) = [line for line in ax.lines if line.get_gid() == "time limit"]
    assert (mark.get_xdata()[0], mark.get_ydata()[0]) == (base[1], base[2])
    assert ax.get_title().endswith(", 1 time limit")
    assert any("time limit" in text.get_text() for text in ax.get_legend().get_texts())
    plt.close(fig)
    with pytest.raises(ValueError, match="^camera: 'onboard', but the runs were made with camera='fixed'"):
        plots.unicycle_plot(ctrl_image, runs, camera="onboard")
    with pytest.raises(ValueError, match="^mount: "):
        plots.unicycle_plot(ctrl_image, runs, mount=(0.0, 0.0, 0.0))
    onboard = nv.simulate(ctrl_image, (0.1, 0.3, 4.0), plant="unicycle", t_max=5)
    with pytest.raises(ValueError, match="^runs: made with different cameras or mounts"):
        plots.unicycle_plot(ctrl_image, runs + [onboard])
    with pytest.raises(ValueError, match="^runs: a run of plant 'first-order'"):
        plots.unicycle_plot(ctrl_image, [nv.simulate(ctrl_image, (0.1, 0.3, 4.0), t_max=1)])
