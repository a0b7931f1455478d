"""`navservo simulate` and `navservo sweep` on TOML configurations, and their errors."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from navservo import __version__, cli, config

EXAMPLE = Path(config.__file__).resolve().parent / "examples" / "triangle.toml"


def navservo(*args):
    return subprocess.run([sys.executable, "-m", "navservo.cli", *map(str, args)], capture_output=True, text=True)


def test_simulate_the_shipped_example(tmp_path):
    run = navservo("simulate", EXAMPLE, "--out", tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.startswith("converged")
    for name in ("trajectory.npz", "trajectory.csv", "workspace.png", "image_plane.png", "phi.png", "motion.gif"):
        assert (tmp_path / name).stat().st_size > 5_000, name


def test_simulate_the_shipped_sphere_example_and_its_second_order(tmp_path):
    sphere = EXAMPLE.with_name("sphere.toml")
    run = navservo("simulate", sphere, "--out", tmp_path / "one")
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.startswith("converged (first-order)")
    for name in ("trajectory.npz", "path3d.png", "image_plane.png", "phi.png"):
        assert (tmp_path / "one" / name).stat().st_size > 5_000, name
    second = tmp_path / "second.toml"
    second.write_text(sphere.read_text().replace('kind = "first-order"', 'kind = "second-order"\ndamping = 1.5')
                      .replace("# twist =", "twist ="))
    run = navservo("simulate", second, "--out", tmp_path / "two")
    assert run.returncode == 0, run.stdout + run.stderr
    samples = np.load(tmp_path / "two" / "trajectory.npz")
    np.testing.assert_allclose(samples["qdot"][0], [0.02, 0.0, 0.0, 0.0, 0.3, 0.0])
    assert (np.diff(samples["energy"]) <= 0).all()


@pytest.mark.parametrize("text, match", [
    ('[camera]\nkind = "pinhole"\n', "start.position: required"),
    ('[target]\nradius = 0.1\n[start]\nrotation = [0, 0, 1]\n', "start.position: required with"),
    ('[target]\nradius = 0.1\n[start]\nposition = [0, 0, -1]\n', "start: outside the visible set V"),
    ('[target]\nradius = 0.1\n[start]\nposition = [0.05, 0.02, 1.2]\ntwist = [0, 0, 0, 0, 0, 1]\n',
     "start.twist: applies to the second-order plant only"),
    ('[target]\nradius = 0.1\n[start]\nposition = [0.05, 0.02, 1.2]\ntwist = [0, 1]\n[plant]\n'
     'kind = "second-order"\n', "start.twist: twist: expected shape (6,)"),
    ('[target]\nradius = 0.1\n[plant]\ndamping = 1.0\n', "plant.damping: applies to the second-order"),
    ('[target]\nradius = 0.1\n[controller]\ngain = -1.0\n', "controller.gain: gain: must be positive"),
    ('[target]\nradius = 0.1\n[body]\nfeatures = [0, 1, 2]\n', "[body]: unknown section"),
    ('[target]\nradius = 0.1\n[start]\nposition = [0.05, 0.02, 1.2]\nrotation = [1e200, 1e200, 1e200]\n',
     "start.rotation: w: too large"),  # the vector is fine; its angle is not
    ('[target]\nradius = 0.1\n[start]\nposition = [0.0, 0.0, 1e300]\n', "start.position:"),
])
def test_a_bad_sphere_configuration_is_refused_naming_the_key(tmp_path, capsys, text, match):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    assert cli.main(["simulate", str(cfg), "--out", str(tmp_path / "out")]) == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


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


@pytest.mark.parametrize("out", ["/sys/navservo-x", "/proc/navservo-x", "/proc"])
def test_an_out_folder_on_a_virtual_file_system_fails_before_any_work(out):
    """--out /sys/x and /proc/x passed the permission-bit check and gave tracebacks once writing began."""
    if not Path(out).parent.is_dir():
        pytest.skip(f"no {Path(out).parent} here")
    run = navservo("sweep", "--n", "2", "--grid", "2", "--quiet", "--out", out)
    err = run.stderr.strip().splitlines()
    assert run.returncode == 2 and err[-1].startswith("navservo sweep: error: argument --out: cannot make or write")
    assert "Traceback" not in run.stderr and not Path(out, "summary.csv").exists()


def test_sweep_runs_on_the_workers_its_help_mentions(tmp_path):
    """`sweep --help` mentions --workers (of --scheduler processes); `sweep --workers 2` was rejected."""
    assert "--workers" in navservo("sweep", "--help").stdout
    tables = []
    for workers in (1, 2):
        run = navservo("sweep", "--n", 12, "--grid", 3, "--workers", workers, "--quiet",
                       "--out", tmp_path / str(workers))
        assert run.returncode == 0, run.stderr
        tables.append((tmp_path / str(workers) / "summary.csv").read_text())
    assert tables[0] == tables[1] and tables[0].splitlines()[1].split(",")[0] == "12"
    assert "argument --workers: must be at least 1" in navservo("sweep", "--workers", "0").stderr


def test_ctrl_c_during_a_sweep_leaves_no_folder_it_made(tmp_path):
    """SIGINT while the sweep draws its map into its staging folder: exit 130, and the output folder,
    which did not exist before, does not exist after (it was left empty)."""
    out = tmp_path / "new"
    proc = subprocess.Popen([sys.executable, "-m", "navservo.cli", "sweep", "--n", "5", "--grid", "60", "--quiet",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 120
        while not (out.is_dir() and any(p.name.startswith(".navservo-") for p in out.iterdir())):
            assert proc.poll() is None and time.monotonic() < deadline, "the sweep ended before writing"
            time.sleep(0.01)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130 and err.strip().endswith("navservo: interrupted"), err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("table, key", [("time_limit = -1.0", "compare.time_limit"),
                                        ("settle = -0.5", "compare.settle"), ('settle = "x"', "compare.settle"),
                                        ("limit = 3.0", "compare.limit"),
                                        ("settle = 0.5\ntime_limit = -1.0", "compare.time_limit")])
def test_the_comparison_limits_of_a_configuration_are_checked_before_any_work(tmp_path, table, key):
    path = tmp_path / "c.toml"
    path.write_text(f"[compare]\n{table}\n")
    r = subprocess.run([sys.executable, "-m", "navservo.cli", "compare", str(path), "--n", "5", "--out",
                        str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 2 and key in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "out").exists()


def test_the_comparison_reads_its_limits_from_the_configuration_and_the_flags(tmp_path):
    """[compare] time_limit and settle reach the runs; --settle overrides the file."""
    path = tmp_path / "c.toml"
    path.write_text("[compare]\ntime_limit = 20.0\nsettle = 0.5\n")
    r = subprocess.run([sys.executable, "-m", "navservo.cli", "compare", str(path), "--n", "3", "--settle", "0.25",
                        "--quiet", "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    md = (tmp_path / "out" / "comparison.md").read_text()
    assert "- first-order: time limit 20 s, settled after 0.25 s within tolerance" in md


def test_generate_says_what_it_is_doing_on_a_terminal(capsys, monkeypatch, tmp_path):
    """Before: seven silent seconds of `navservo generate --check`."""
    from navservo import cli, parallel
    from navservo.derive import codegen

    monkeypatch.setattr(parallel, "interactive", lambda: True)
    monkeypatch.setattr(codegen, "check", lambda out: [])
    (tmp_path / codegen.MANIFEST).write_text("{}")          # a generated/ folder to check
    assert cli.main(["generate", "--check", "--dir", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert err == "\rnavservo generate --check: deriving with SymPy and generating with CasADi ...\x1b[K\r\x1b[K"


def test_ctrl_c_exits_130_with_one_line(monkeypatch, capsys, tmp_path):
    def interrupted(args):
        raise KeyboardInterrupt
    parser = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    args = parser.parse_args(["demo", "--out", str(tmp_path)])
    monkeypatch.setattr(parser, "parse_args", lambda argv=None: args)
    args.run = interrupted
    assert cli.main(["demo"]) == 130
    assert capsys.readouterr().err.strip() == "navservo: interrupted"


def test_ctrl_c_during_a_real_demo_leaves_no_temporary_files(tmp_path):
    """SIGINT while the demo writes its outputs (its staging folder exists): exit 130, and the output
    folder holds neither temporary files nor any of the new outputs."""
    for attempt in range(5):                 # the staging window is short: a run may finish before SIGINT lands
        out = tmp_path / f"run{attempt}"
        # a background job inherits SIGINT ignored (POSIX shells do that); a user's terminal does not
        proc = subprocess.Popen([sys.executable, "-m", "navservo.cli", "demo", "--out", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        try:
            deadline = time.monotonic() + 120
            while not (out.exists() and any(p.name.startswith(".navservo-") for p in out.iterdir())):
                assert proc.poll() is None and time.monotonic() < deadline, "the demo ended before writing"
                time.sleep(0.01)
            proc.send_signal(2)              # SIGINT, as Ctrl-C
            _, err = proc.communicate(timeout=60)
        finally:
            proc.kill()
        if proc.returncode == 0:             # it finished first: every output written, none half-written
            assert not any(p.name.startswith(".") for p in out.iterdir()), list(out.iterdir())
            continue
        assert proc.returncode == 130 and err.strip().endswith("navservo: interrupted"), err
        assert not out.exists() or list(out.iterdir()) == []
        return
    pytest.fail("the demo finished before SIGINT in each of 5 runs: the interruption was never exercised")


def test_an_error_raised_while_ctrl_c_unwinds_is_still_an_interruption(monkeypatch, capsys):
    """numpy's zip writer, interrupted mid-write, raises ValueError from its own close: exit 130, not a
    traceback; an error with no interruption behind it still propagates."""
    def interrupted_write(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise ValueError("Can't close the ZIP file while there is an open writing handle on it") from None

    def plain_error(args):
        raise ValueError("a real bug")

    parser = cli.build_parser()
    for run, expected in ((interrupted_write, 130), (plain_error, None)):
        args = parser.parse_args(["demo"])
        args.run = run
        monkeypatch.setattr(parser, "parse_args", lambda argv, args=args: args)
        monkeypatch.setattr(cli, "build_parser", lambda: parser)
        if expected is None:
            with pytest.raises(ValueError, match="a real bug"):
                cli.main([])
        else:
            assert cli.main([]) == expected
            assert capsys.readouterr().err.strip().endswith("navservo: interrupted")


@settings(max_examples=80, deadline=None, derandomize=True)
@given(st.sampled_from(["simulate", "sweep", "compare", "compare-polygon", "robot", "verify", "bench", "demo",
                        "generate"]),
       st.sampled_from(["--n", "--grid", "--workers", "--seed", "--points", "--repeats", "--out", "--bogus",
                        "--time-limit", "--settle"]),
       st.sampled_from(["-1", "0", "abc", "1e400", "nan", "", "2.5"]))
def test_cli_flags_fail_before_any_work(tmp_path_factory, command, flag, value):
    """A bad flag value exits 2 with argparse's message naming the flag; never a traceback, never a run."""
    assume(not (flag == "--seed" and value == "0"))       # a valid seed
    if flag == "--out":
        blocker = tmp_path_factory.mktemp("out") / "file"
        blocker.write_text("x")
        value = str(blocker / "sub")
    with pytest.raises(SystemExit) as exc:
        cli.main([command, flag, value])
    assert exc.value.code == 2


def test_a_command_whose_extra_is_missing_says_which_to_install(monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "matplotlib" else real(name, *a))
    assert cli.main(["demo", "--out", "/tmp/never-written"]) == 2
    assert 'pip install "navservo[plot]"' in capsys.readouterr().err


def test_generate_without_casadi_says_which_extra_to_install(monkeypatch, capsys):
    """Was: with sympy but not casadi installed, `navservo generate --check` ended in a ModuleNotFoundError."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "casadi" else real(name, *a))
    assert cli.main(["generate", "--check"]) == 2
    err = capsys.readouterr().err
    assert "needs casadi" in err and 'pip install "navservo[derive]"' in err


def test_verify_help_names_every_claim_verify_checks():
    """`navservo verify --help` once described 6 of its claims; it numbers each claim verify runs, no more."""
    from navservo.derive import verify

    sub = next(a for a in cli.build_parser()._actions if a.dest == "command")
    text = " ".join(sub.choices["verify"].format_help().split())
    titles = [title for title, _ in verify.claims(20, 0)]
    assert [int(t.split(".", 1)[0]) for t in titles] == list(range(1, len(titles) + 1))
    for i in range(1, len(titles) + 1):
        assert f"({i})" in text, i
    assert f"({len(titles) + 1})" not in text


@pytest.mark.parametrize("argv, message", [
    (["bench", "--json", "/proc/x/y.json", "--n", "10"], "argument --json: cannot make or write /proc/x"),
    (["bench", "--json", "{folder}"], "is a folder, not a file"),
    (["generate", "--dir", "/proc/x"], "argument --dir: cannot make or write /proc/x"),
    (["generate", "--check", "--dir", "{folder}"], "no generated code to check here (no manifest.json)"),
    (["sweep", "--n", "5", "--out", ""], "argument --out: expected a folder, got an empty name"),
])
def test_output_paths_are_checked_before_any_work(tmp_path, argv, message):
    """bench --json and generate --dir ran the whole benchmark (or derivation) and then failed with a traceback;
    --out "" wrote into the current folder; generate --check outside a checkout printed ten lines."""
    argv = [a.replace("{folder}", str(tmp_path)) for a in argv]
    r = subprocess.run([sys.executable, "-m", "navservo.cli", *argv], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("navservo ") and list(tmp_path.iterdir()) == []
    assert r.stdout == ""                     # refused before any work: nothing derived, measured or printed


def test_version():
    r = subprocess.run([sys.executable, "-m", "navservo.cli", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == f"navservo {__version__}"


def test_the_unicycle_comparison_says_which_plant_keys_it_ignores(tmp_path):
    """`compare CONFIG --plant unicycle` reads [plant] camera and mount and names the [plant] keys it does not
    run (a rate here), with the sections it ignores; it once dropped them without a word."""
    path = tmp_path / "base.toml"
    path.write_text('[plant]\nkind = "unicycle"\ncamera = "fixed"\nmount = [0.1, 0.0, -0.2]\nrate = 10.0\n'
                    'unicycle_law = "down"\n[start]\npose = [0.0, 0.1, 4.0]\n')
    r = navservo("compare", path, "--plant", "unicycle", "--n", "1", "--time-limit", "0.5", "--quiet",
                 "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    assert f"navservo compare: {path}: ignoring [start], plant.rate, plant.unicycle_law (" in r.stderr, r.stderr
    assert "camera fixed, mount (0.1, 0, -0.2)" in (tmp_path / "out" / "comparison.md").read_text()
