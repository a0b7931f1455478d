"""What runs return and leave (navservo.results): Trajectory files, staged output folders, summaries."""


import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import navservo as nv
from navservo.options import Options
from navservo.results import atomic_path, staged
from navservo.simulate import random_starts
from navservo.sweep import run_many


@pytest.fixture(scope="module")
def saved(ctrl_image, tmp_path_factory):
    """A converged trajectory, its .npz and its CSV."""
    tr = nv.simulate(ctrl_image, (0.1, 0.2, 3.5))
    folder = tmp_path_factory.mktemp("saved")
    return tr, tr.save(folder / "t.npz"), tr.to_csv(folder / "t.csv")


def refused(path, *words):
    with pytest.raises(ValueError) as info:
        nv.Trajectory.load(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: not a navservo trajectory") and "\n" not in msg, msg
    for word in words:
        assert word in msg, (word, msg)
    return msg


def test_a_truncated_file_is_a_value_error_naming_it(saved, tmp_path):
    """Was a raw zipfile.BadZipFile (or, cut inside the zip magic, numpy's error about pickled data)."""
    _, path, _ = saved
    data = path.read_bytes()
    for cut in (len(data) - 10, len(data) // 2, 100, 3, 0):
        (tmp_path / "cut.npz").write_bytes(data[:cut])
        msg = refused(tmp_path / "cut.npz")
        assert "pickled" not in msg, msg
    (tmp_path / "cut.npz").write_bytes(data[:len(data) // 2])
    refused(tmp_path / "cut.npz", "truncated or damaged")


def test_an_extra_array_of_a_newer_version_is_ignored(saved, tmp_path):
    """Was TypeError: __init__() got an unexpected keyword argument."""
    tr, path, _ = saved
    np.savez(tmp_path / "newer.npz", **dict(np.load(path)), jerk=np.zeros((len(tr.t), 3)))
    back = nv.Trajectory.load(tmp_path / "newer.npz")
    assert back.reason == "converged" and not hasattr(back, "jerk")
    for name in ("t", "q", "z", "phi", "u", "one_minus_phi"):
        assert np.array_equal(getattr(back, name), getattr(tr, name)), name
    assert (back.final_error, back.steps, back.evaluations, back.options) == \
        (tr.final_error, tr.steps, tr.evaluations, tr.options)


def test_a_converged_trajectory_whose_pose_is_not_finite_is_refused(saved, tmp_path):
    """q all NaN loaded as "converged"."""
    _, path, _ = saved
    good = dict(np.load(path))
    for change in ({"q": np.full_like(good["q"], np.nan)}, {"final_error": np.array(np.inf)}):
        np.savez(tmp_path / "nan.npz", **{**good, **change})
        refused(tmp_path / "nan.npz", "converged", "not finite")
    q = good["q"].copy()
    q[-1] = np.nan                                   # a run that did not converge may end anywhere
    np.savez(tmp_path / "lost.npz", **{**good, "q": q, "converged": np.array(False), "reason": np.array("diverged")})
    assert nv.Trajectory.load(tmp_path / "lost.npz").reason == "diverged"


def test_the_csv_is_named_for_what_it_is(saved):
    """The demo's CSV gave numpy's error about pickled data."""
    _, _, csv = saved
    msg = refused(csv, "CSV", ".npz")
    assert "pickle" not in msg


@pytest.mark.parametrize("path, word", [("/dev/zero", "not an .npz"), (".", "cannot read"),
                                        ("no-such-file.npz", "cannot read")])
def test_what_is_not_a_file_of_arrays_is_refused(path, word):
    refused(path, word)


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=300))
def test_random_files_are_not_trajectories(tmp_path_factory, blob):
    path = tmp_path_factory.mktemp("blob") / "file"
    path.write_bytes(blob)
    refused(path)


def test_an_interrupted_run_removes_the_folders_it_made(tmp_path):
    """Ctrl-C during `navservo sweep` or `compare` left an empty output folder that did not exist before."""
    out = tmp_path / "new" / "deeper"
    with pytest.raises(KeyboardInterrupt):
        with staged(out) as stage:
            (stage / "a.csv").write_text("half")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
    with staged(out):                                # a run that writes nothing leaves nothing either
        pass
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "kept").mkdir()                      # a folder that was there stays, with what it held
    (tmp_path / "kept" / "old.txt").write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with staged(tmp_path / "kept") as stage:
            (stage / "old.txt").write_text("new")
            raise KeyboardInterrupt
    assert [p.name for p in (tmp_path / "kept").iterdir()] == ["old.txt"]
    assert (tmp_path / "kept" / "old.txt").read_text() == "old"
    with staged(out) as stage:
        (stage / "a.csv").write_text("whole")
    assert (out / "a.csv").read_text() == "whole" and [p.name for p in out.iterdir()] == ["a.csv"]


def test_a_trajectory_prints_as_a_summary(ctrl_image):
    """print(tr) dumped every array: thousands of lines."""
    from navservo.demo import demo_problem

    tr = nv.simulate(ctrl_image, (0.1, 0.2, 3.5), t_max=200.0)
    hybrid = nv.simulate(*demo_problem())          # from a pose that sees another edge: it switches
    for t in (tr, hybrid):
        text = repr(t)
        assert len(t.t) > 100 and len(text.splitlines()) <= 3 and len(text) < 400, text
        assert f"reason={t.reason!r}" in text and f"samples={len(t.t)}" in text and "array" not in text
    assert f"switches={len(hybrid.switch_times)}" in repr(hybrid) and len(hybrid.switch_times) >= 1


def test_a_monte_carlo_prints_as_its_counts(ctrl_image):
    starts = random_starts(ctrl_image, 300, np.random.default_rng(0), box=((-1.6, -4.0, 0.05), (1.6, 4.0, 8.0)))
    mc = run_many(ctrl_image, starts, Options.make(t_max=5.0), progress=False)
    text = repr(mc)
    names, counts = np.unique(mc.reasons, return_counts=True)
    assert len(text.splitlines()) <= 3 and len(text) < 400 and "array" not in text, text
    for name, count in zip(names, counts, strict=True):
        assert f"{name}: {count}" in text
    assert len(names) >= 2                           # a 5 s limit: some converge, some run out of time


def test_inconsistent_trajectory_files_are_refused(ctrl_image, tmp_path):
    tr = nv.simulate(ctrl_image, (0.1, 0.2, 3.5))
    path = tr.save(tmp_path / "t.npz")
    back = nv.Trajectory.load(path)
    assert back.reason == tr.reason and np.array_equal(back.q, tr.q)
    good = dict(np.load(path))
    for change, word in (({"q": good["q"][:5]}, "q has shape"), ({"converged": np.array("no")}, "converged"),
                         ({"reason": np.array("done")}, "unknown reason"), ({"t": good["t"][::-1].copy()}, "in order"),
                         ({"reason": np.array("time limit")}, "says converged")):
        np.savez(tmp_path / "bad.npz", **{**good, **change})
        with pytest.raises(ValueError, match=f"not a navservo trajectory .*{word}"):
            nv.Trajectory.load(tmp_path / "bad.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip file at all")
    with pytest.raises(ValueError, match="not a navservo trajectory"):
        nv.Trajectory.load(tmp_path / "junk.npz")
    missing = {k: v for k, v in good.items() if k != "phi"}
    np.savez(tmp_path / "short.npz", **missing)
    with pytest.raises(ValueError, match="missing phi"):
        nv.Trajectory.load(tmp_path / "short.npz")


def test_an_interrupted_write_leaves_nothing(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise KeyboardInterrupt
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]
    with pytest.raises(KeyboardInterrupt):
        with staged(tmp_path) as stage:
            (stage / "a.csv").write_text("new")
            (stage / "out.txt").write_text("new")
            raise KeyboardInterrupt
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]
    with staged(tmp_path) as stage:
        (stage / "a.csv").write_text("new")
        (stage / "out.txt").write_text("new")
    assert target.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "out.txt"]


def test_a_written_table_names_its_command_and_commit(monkeypatch):
    """The comparison's tables carried no commit: provenance() is the line under every written table's title."""
    import subprocess
    import sys

    from navservo import results

    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=results._CHECKOUT, capture_output=True,
                          text=True).stdout.strip()
    monkeypatch.setattr(sys, "argv", ["/somewhere/bin/navservo", "compare", "--n", "5", "my file.toml"])
    line = results.provenance()
    assert line.startswith("Written by `navservo compare --n 5 'my file.toml'` at commit ") and head in line, line
    monkeypatch.setattr(results, "_CHECKOUT", results._CHECKOUT / "no-such-folder")
    assert results.provenance().endswith("at commit unknown (not a git checkout)")


def test_a_folder_where_a_run_s_file_goes_stops_it_before_any_file_moves(tmp_path):
    """`navservo demo --se3 --out D` with a folder D/phi.png once moved two figures in and then failed."""
    (tmp_path / "phi.png").mkdir()
    with pytest.raises(IsADirectoryError, match="phi.png"):
        with staged(tmp_path) as stage:
            for name in ("a.png", "phi.png", "z.npz"):
                (stage / name).write_text(name)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["phi.png"] and not any((tmp_path / "phi.png").iterdir())
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-m", "navservo.cli", "demo", "--se3", "--out", str(tmp_path)],
                         capture_output=True, text=True, env={"MPLBACKEND": "Agg", "PATH": ""})
    assert run.returncode == 2 and "a folder stands where the run's phi.png goes" in run.stderr, run.stderr
