"""`navservo simulate` and `navservo sweep` on TOML configurations, and their errors."""

import subprocess
import sys
from pathlib import Path

import pytest

from navservo import config

EXAMPLE = Path(config.__file__).resolve().parent / "examples" / "triangle.toml"


def navservo(*args):
    return subprocess.run([sys.executable, "-m", "navservo.cli", *map(str, args)], capture_output=True, text=True)


def test_simulate_the_shipped_example(tmp_path):
    run = navservo("simulate", EXAMPLE, "--out", tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.startswith("converged")
    for name in ("trajectory.npz", "trajectory.csv", "workspace.png", "image_plane.png", "phi.png", "motion.gif"):
        assert (tmp_path / name).stat().st_size > 5_000, name


def test_single_edge_second_order_config(tmp_path):
    cfg = tmp_path / "edge.toml"
    cfg.write_text('[body]\nfeatures = [-0.5, 0.0, 0.5]\n[goal]\npose = [0.0, 0.0, 3.0]\n'
                   '[start]\npose = [0.2, 0.5, 3.5]\nvelocity = [0.0, 0.05, 0.0]\n'
                   '[plant]\norder = "second-order"\ndamping = 1.5\n')
    run = navservo("simulate", cfg, "--out", tmp_path / "out")
    assert run.returncode == 0, run.stdout + run.stderr


@pytest.mark.parametrize("text, match", [
    ("[camera]\nfocal = 1.0\n", "camera.focal: unknown key"),
    ("[cameras]\n", r"\[cameras\]: unknown section"),
    ('[camera]\nfocal_length = "one"\n', "camera.focal_length: expected f > 0"),
    ("[camera]\nhalf_angle = 2.0\n", "camera: half_angle: must lie in"),
    ("[goal]\npose = [3.14159, 0.0, 3.0]\n[start]\npose = [0.0, 0.0, 3.0]\n",
     "goal.pose: goal: outside the visible set V: edge not facing the camera"),
    ("[body]\nfeatures = [0.0, 0.0, 1.0]\n", "body.features: features: must be strictly increasing"),
    ("[plant]\norder = \"third\"\n", "plant.order: expected"),
    ("[start]\npose = [0.0, 0.0, -3.0]\n", "start.pose: no edge is in view"),
    ("not toml [", "not valid TOML"),
])
def test_broken_configs_name_the_key(tmp_path, text, match):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    with pytest.raises(config.ConfigError, match=match):
        config.load(cfg)
    run = navservo("simulate", cfg, "--out", tmp_path / "out")
    assert run.returncode == 2 and "bad.toml" in run.stderr
    assert not (tmp_path / "out").exists()  # the error came before any work


def test_sweep_writes_table_and_map(tmp_path):
    run = navservo("sweep", "--n", 20, "--grid", 6, "--out", tmp_path, "--quiet")
    assert run.returncode == 0, run.stdout + run.stderr
    header, values = (tmp_path / "summary.csv").read_text().splitlines()
    assert header.split(",")[:3] == ["starts", "converged", "converged_fraction"]
    assert values.split(",")[0] == "20"
    assert (tmp_path / "summary.md").read_text().startswith("| starts")
    assert (tmp_path / "domain_of_attraction.png").stat().st_size > 10_000


def test_every_command_has_help():
    for cmd in ("demo", "simulate", "sweep", "generate", "verify"):
        run = navservo(cmd, "--help")
        assert run.returncode == 0 and "usage: navservo " + cmd in run.stdout


def test_a_camera_in_pixels_in_a_config(tmp_path):
    cfg = tmp_path / "px.toml"
    cfg.write_text("[camera]\nfocal_length_px = 800.0\nprincipal_point_px = 320.0\nwidth_px = 640\n"
                   "[body]\nfeatures = [-0.2, 0.0, 0.2]\n[goal]\npose = [0.0, 0.0, 2.0]\n")
    run = config.load(cfg)
    assert run.controller.camera.focal_length == 800.0 and run.controller.camera.principal_point == 320.0
    cfg.write_text("[camera]\nfocal_length_px = 800.0\n")
    with pytest.raises(config.ConfigError, match="camera.focal_length_px: a camera in pixels also needs"):
        config.load(cfg)


@pytest.mark.parametrize("args, match", [
    (("sweep", "--n", "0"), "argument --n: must be at least 1"),
    (("sweep", "--grid", "1"), "argument --grid: must be at least 2"),
    (("compare", "--workers", "0"), "argument --workers: must be at least 1"),
    (("compare", "--seed", "-1"), "argument --seed: must be at least 0"),
    (("compare", "--n", "x"), "argument --n: expected a whole number"),
    (("verify", "--points", "0"), "argument --points: must be at least 20"),
    (("bench", "--repeats", "0"), "argument --repeats: must be at least 1"),
])
def test_bad_flags_fail_before_any_work(args, match):
    run = navservo(*args)
    assert run.returncode == 2 and match in run.stderr, run.stderr


def test_an_out_folder_that_cannot_be_made_fails_before_any_work(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for out in (blocker, blocker / "sub"):
        run = navservo("compare", "--n", "5", "--out", out)
        assert run.returncode == 2 and "argument --out" in run.stderr, run.stderr


def test_generate_says_what_it_is_doing_on_a_terminal(capsys, monkeypatch, tmp_path):
    """Before: seven silent seconds of `navservo generate --check`."""
    from navservo import cli, parallel
    from navservo.derive import codegen

    monkeypatch.setattr(parallel, "interactive", lambda: True)
    monkeypatch.setattr(codegen, "check", lambda out: [])
    assert cli.main(["generate", "--check", "--dir", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert err == "\rnavservo generate --check: deriving with SymPy and generating with CasADi ...\x1b[K\r\x1b[K"
