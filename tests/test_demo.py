"""The main job: `navservo demo` end to end, headless, and each figure on its own."""

import subprocess
import sys

import numpy as np

import navservo as nv
from navservo import demo, plots


def test_demo_runs_end_to_end(tmp_path):
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "navservo.cli", "demo", "--out", str(out)],
                         capture_output=True, text=True, env={"MPLBACKEND": "Agg", "PATH": ""})
    assert run.returncode == 0, run.stdout + run.stderr
    assert "converged" in run.stdout and "switch" in run.stdout
    for name, least in [("workspace.png", 20_000), ("image_plane.png", 20_000), ("phi.png", 20_000),
                        ("motion.gif", 50_000), ("trajectory.npz", 10_000), ("trajectory.csv", 10_000)]:
        assert (out / name).stat().st_size > least, name
    assert not list(out.glob(".*tmp*"))  # nothing half-written left behind
    tr = nv.Trajectory.load(out / "trajectory.npz")
    assert tr.converged and tr.mode[0] != 0 and tr.mode[-1] == 0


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
