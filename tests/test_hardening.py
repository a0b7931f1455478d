"""Hostile input: no crash, no hang, no silent wrong number; outputs whole or absent."""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

import navservo as nv
from navservo import cli
from navservo.options import Options
from navservo.results import atomic_path, staged


class Evil(float):
    """A float subclass whose conversion runs Python code that empties the list holding it."""

    victim: list = []

    def __float__(self):
        self.victim.clear()
        return 0.1


def test_the_fast_path_never_runs_python_code_on_its_input(ctrl_image):
    lst = [Evil(0.1), 0.5, 3.5]
    Evil.victim = lst
    for f in (ctrl_image.grad, ctrl_image.u, ctrl_image.phi):
        try:
            got = f(lst)                     # validated (and then empty): a ValueError, never a crash
        except ValueError as exc:
            assert str(exc).startswith("q: "), exc
        else:                                # or read once, before the list emptied: the value at that state
            assert np.array_equal(got, f(np.array([0.1, 0.5, 3.5]))), got
        lst[:] = [Evil(0.1), 0.5, 3.5]


@pytest.mark.parametrize("q, word", [("abc", "q: expected"), ([True, 0.5, 3.5], "booleans"),
                                     (np.array([0.1 + 1j, 0.5, 3.5]), "complex"), ([10**400, 0, 3], "real numbers"),
                                     ([None, 0.5, 3.5], "real numbers"),
                                     (np.ma.masked_array([0.1, 0.5, 3.5], mask=[1, 0, 0]), "masked")])
def test_states_that_are_not_real_numbers_are_refused(ctrl_image, q, word):
    for f in (ctrl_image.phi, ctrl_image.grad, ctrl_image.u, ctrl_image.visible):
        with pytest.raises(ValueError, match=word):
            f(q)


@pytest.mark.parametrize("kwargs, word", [({"focal_length": "2"}, "focal_length"), ({"focal_length": True}, "focal"),
                                          ({"focal_length": 1e-40}, r"\[1e-15, 1e\+30\]"),
                                          ({"focal_length": 1e45}, r"\[1e-15, 1e\+30\]"),
                                          ({"half_angle": 1 + 0j}, "half_angle")])
def test_cameras_outside_what_phi_can_serve_are_refused(kwargs, word):
    with pytest.raises(ValueError, match=word):
        nv.Camera(**kwargs)


def test_a_goal_too_far_for_double_precision_is_refused_and_no_silent_nan(camera, edge):
    with pytest.raises(ValueError, match="goal: the features' images at the goal lie only"):
        nv.EdgeController(camera, edge, goal=(0.0, 0.0, 1e50))
    ctrl = nv.EdgeController(camera, edge, goal=(0.0, 0.0, 1e6))
    for q in ((0.0, 0.0, 1e6), (0.0, 0.0, 3e6), (0.0, 0.0, 1e40)):
        assert np.all(np.isfinite(ctrl.grad(q))) and np.all(np.isfinite(ctrl.u(q)))


def test_monte_carlo_counts_and_boxes_are_checked(ctrl_image):
    for n in (0, -1, 2.5, "10", True, 10**400):
        with pytest.raises(ValueError, match="n: must be a whole number"):
            nv.monte_carlo(ctrl_image, n)
    for box, word in ((((0, 0), (1, 1)), "shape"), (((1.5, 4, 8), (-1.5, -4, 0.05)), "lo < hi"),
                      (((0, 0, np.nan), (1, 1, 1)), "finite")):
        with pytest.raises(ValueError, match=word):
            nv.monte_carlo(ctrl_image, 5, box=box)
    with pytest.raises(ValueError, match="box: almost no state"):
        nv.monte_carlo(ctrl_image, 5, box=((0, 0, -9), (0.1, 0.1, -8)))     # behind the camera: no hang
    with pytest.raises(ValueError, match="workers"):
        nv.monte_carlo(ctrl_image, 5, workers=0)
    with pytest.raises(ValueError, match="max_samples"):
        nv.simulate(ctrl_image, (0.1, 0.2, 3.5), max_samples=0)


def test_polygon_edge_indices_are_checked():
    tri = nv.Polygon([(0, 0), (1, 0), (0.5, 0.8)])
    for bad in (5, -1, True, 1.0):
        with pytest.raises(ValueError, match="edge: must be an edge index in 0..2"):
            tri.facing_pose(bad)
    with pytest.raises(ValueError, match="distance"):
        tri.facing_pose(0, -4.0)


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
    # a background job inherits SIGINT ignored (POSIX shells do that); a user's terminal does not
    proc = subprocess.Popen([sys.executable, "-m", "navservo.cli", "demo", "--out", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 120
        while not any(p.name.startswith(".navservo-") for p in tmp_path.iterdir()):
            assert proc.poll() is None and time.monotonic() < deadline, "the demo ended before writing"
            time.sleep(0.01)
        proc.send_signal(2)                  # SIGINT, as Ctrl-C
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130 and err.strip().endswith("navservo: interrupted"), err
    assert list(tmp_path.iterdir()) == []


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@example([0.0, 0.0, 2.9961552247705273e307])      # found by hypothesis: u there was NaN
@example([0.0, 0.0, 1e300])
@given(st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True, allow_infinity=True),
                 st.text(max_size=5), st.complex_numbers(), st.lists(st.floats(), max_size=7),
                 st.lists(st.integers(), min_size=3, max_size=3),
                 st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=3, max_size=3),
                 st.lists(st.lists(st.floats(-10, 10), min_size=3, max_size=3), max_size=4)))
def test_public_functions_give_a_documented_error_or_a_valid_result(ctrl_image, value):
    """Random values, shapes and types thrown at every function of a state: ValueError, or a finite
    result (NaN only for batch rows outside V)."""
    camera, edge = ctrl_image.camera, ctrl_image.edge
    calls = [ctrl_image.phi, ctrl_image.grad, ctrl_image.u, ctrl_image.one_minus_phi, ctrl_image.visible,
             ctrl_image.evaluate, ctrl_image.image_space, ctrl_image.mass_matrix,
             lambda q: nv.sense(camera, edge, q), lambda z: nv.pose_from_image(camera, edge, z),
             lambda q: nv.simulate(ctrl_image, q, t_max=0.5),
             lambda z: nv.ImageServo(ctrl_image, 30.0).step(z, 0.0)]
    for call in calls:
        try:
            out = call(value)
        except ValueError:
            continue
        arrays = out if isinstance(out, tuple) else (out,)
        for a in arrays:
            if isinstance(a, nv.Trajectory):
                assert np.all(np.isfinite(a.q))
                continue
            a = np.asarray(a, dtype=float)
            single = np.asarray(value, dtype=float).ndim == 1
            assert not single or np.all(np.isfinite(a)), (call, value, out)


VALUES = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True, allow_infinity=True),
                   st.text(max_size=5), st.lists(st.floats(), max_size=7),
                   st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=3, max_size=3),
                   st.lists(st.floats(-10, 10), min_size=3, max_size=3),
                   st.lists(st.lists(st.floats(-10, 10), min_size=3, max_size=3), max_size=4))


@pytest.fixture(scope="module")
def demo_hybrid():
    from navservo.demo import demo_problem

    return demo_problem()[0]


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@example([-2.558, 0.4726, 1.986])                         # only edge 1 in view
@example([0.0, 0.0, 2.7090949727110407e+53])               # found by hypothesis on CI: 1 - phi rounds to 0
@given(VALUES)
def test_polygon_functions_give_a_documented_error_or_a_valid_result(demo_hybrid, value):
    """The hybrid servo's functions of a state: ValueError, or a result with no inf; margins NaN exactly
    where an edge is out of view; select an edge in view."""
    from navservo.hybrid import clearance

    h = demo_hybrid
    try:
        M = h.margins(value)
    except ValueError:
        return
    visible = np.column_stack([c.visible(np.atleast_2d(np.asarray(value, dtype=float))) for c in h.palette])
    assert np.array_equal(np.isfinite(M), visible) and not np.any(np.isinf(M))
    C = np.column_stack([np.atleast_1d(clearance(h.camera, e, value)) for e in h.polygon.edges])
    # >= 0: at q = 0 the camera sits on edge 2's line, v rounds to 5.6e-17 > 0 and the gaps are exactly 0
    assert np.array_equal(C >= 0, visible) and np.all(C[visible] <= 0.25)
    E = np.column_stack([c.energy_margin(value, np.zeros_like(np.asarray(value, dtype=float))) for c in h.palette])
    # at rest the energy margin is 1 - phi, where that is positive (far away it underflows to 0)
    assert np.array_equal(E, np.where(M > 0, M, np.nan), equal_nan=True)
    rows = visible.any(axis=1)
    if rows.all():
        chosen = np.atleast_1d(h.select(value))
        assert np.all(visible[np.arange(len(chosen)), chosen])
    else:
        with pytest.raises(ValueError, match="no edge of the polygon is in view"):
            h.select(value)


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


TRIANGLE = (__import__("pathlib").Path(nv.__file__).parent / "examples" / "triangle.toml").read_text()


@pytest.mark.parametrize("old, new, key", [
    ('order = "first-order"', 'order = "first-order"\ndamping = -1', "plant.damping: applies to the second-order"),
    ('order = "first-order"', 'order = "first-order"\nrate = -3', "plant.rate: rate: must be positive"),
    ('order = "first-order"', 'order = "first-order"\nvmax = 0', "plant.vmax"),
    ("tol = 1e-6", "tol = -1", "controller.tol"),
    ('flow = "barrier"', 'flow = "fast"', "controller.flow"),
    ("# velocity = [0.0, 0.05, 0.0]", "velocity = [0.0, 0.05, 0.0]", "start.velocity: applies to the second-order"),
    ("facing_edge = 0", "facing_edge = 9", "goal.facing_edge"),
    ('order = "first-order"', 'order = "second-order"\ndamping = 0', "plant.damping"),
    ("n = 200", "n = 0", "sweep.n"), ("grid = 24", "grid = 0", "sweep.grid"), ("seed = 0", "seed = -1", "sweep.seed"),
    ("box = [[-3.14159, -3.0, 0.5], [3.14159, 3.0, 7.0]]", "box = [[0, 0], [1, 1]]", "sweep.box"),
    ("box = [[-3.14159, -3.0, 0.5], [3.14159, 3.0, 7.0]]", "box = [[0, 0, -9], [0.1, 0.1, -8]]",
     "sweep.box: no state"),
    ("thetas = [-1.0, 0.0, 1.0]", 'thetas = ["a"]', "sweep.thetas"),
    ("k = 4.0", "k = 3", "controller.k"),
    ("tol = 1e-6", "tol = 1e-6\nmargin = 2", "controller.margin: must lie in"),
])
def test_every_configuration_key_is_checked_before_any_work(old, new, key):
    from navservo import config

    assert old in TRIANGLE
    cfg = __import__("tomllib").loads(TRIANGLE.replace(old, new))
    with pytest.raises(config.ConfigError, match=key.replace("(", r"\(")):
        config.from_dict(cfg)


def test_single_edge_configuration_keys_that_do_not_apply_are_named():
    from navservo import config

    for table, key in (({"controller": {"margin": 1e-9}}, "controller.margin"),
                       ({"controller": {"blowup": "cubic"}}, "controller.blowup"),
                       ({"controller": {"inertia": -1.0}}, "controller.inertia")):
        with pytest.raises(config.ConfigError, match=key):
            config.from_dict(table)


def test_a_polygon_of_any_size_gets_the_same_hybrid_servo(camera):
    """The construction scales: a triangle of 1e-6 m or 1e3 m gets the subgoals of the 1 m one, scaled."""
    unit = nv.Polygon([(0, 0), (1, 0), (0.5, 0.8)])
    ref = nv.HybridController(camera, unit, goal=unit.facing_pose(0, 4.0), goal_edge=0)
    for size in (1e-6, 1e3):
        poly = nv.Polygon(np.array(unit.vertices) * size)
        hyb = nv.HybridController(camera, poly, goal=poly.facing_pose(0, 4.0 * size), goal_edge=0)
        for a, b in zip(hyb.prepares_graph(), ref.prepares_graph(), strict=True):
            np.testing.assert_allclose(a.subgoal / [1, size, size], b.subgoal, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("size", [1e-4, 1e3])
def test_the_tolerance_is_relative_to_the_body(camera, size):
    """tol measures lengths in the edge's feature span: a body of any size converges to the same relative
    accuracy, first and second order, and its run looks like the 1 m body's (within a few steps)."""
    def run(s, **kw):
        ctrl = nv.EdgeController(camera, nv.Edge((-0.5 * s, 0.0, 0.5 * s)), goal=(0.0, 0.0, 3.0 * s))
        return ctrl, nv.simulate(ctrl, (0.3, 1.0 * s, 4.0 * s), **kw)

    tol = Options().tol
    for kw in ({}, {"qdot0": (0.0, 0.0, 0.0)}):
        ctrl, tr = run(size, **kw)
        _, ref = run(1.0, **kw)
        d = tr.q[-1] - ctrl.goal
        assert tr.converged and tr.final_error <= tol
        assert abs(d[0]) <= tol and np.hypot(d[1], d[2]) <= tol * size
        assert tr.final_error == pytest.approx(nv.geometry.pose_error(tr.q[-1], ctrl.goal, size))
        assert tr.t[-1] == pytest.approx(ref.t[-1], rel=0.2)
    ctrl, tr = run(size, rate=30.0)                  # sampled: the held loop's verdict, same tolerance
    assert tr.converged and tr.final_error <= tol


def test_a_command_whose_extra_is_missing_says_which_to_install(monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "matplotlib" else real(name, *a))
    assert cli.main(["demo", "--out", "/tmp/never-written"]) == 2
    assert 'pip install "navservo[plot]"' in capsys.readouterr().err


ANY = st.one_of(VALUES, st.complex_numbers(), st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
                st.lists(st.lists(st.floats(-10, 10), min_size=2, max_size=2), min_size=3, max_size=5))


def _keyword(fn, key, *args, **fixed):
    """fn(*args, **fixed) with the keyword ``key`` left to the random value."""
    return lambda v: fn(*args, **{**fixed, key: v})


def _constructors(camera, edge, ctrl, hybrid):
    """Every public constructor and function that takes parameters rather than a state, each with one
    argument to be replaced by a random value (a state's functions are tested above)."""
    poly = hybrid.polygon
    calls = {
        **{f"Camera({k})": _keyword(nv.Camera, k) for k in ("focal_length", "half_angle", "world_in_camera")},
        **{f"Edge({k})": _keyword(nv.Edge, k) for k in ("features", "frame")},
        "Polygon(vertices)": lambda v: nv.Polygon(v),
        "Polygon.facing_pose(edge)": lambda v: poly.facing_pose(v),
        "Polygon.facing_pose(distance)": lambda v: poly.facing_pose(0, v),
        "EdgeController(camera)": lambda v: nv.EdgeController(v, edge),
        **{f"EdgeController({k})": _keyword(nv.EdgeController, k, camera, edge)
           for k in ("goal", "k", "gain", "inertia", "metric", "blowup")},
        **{f"HybridController({k})": _keyword(nv.HybridController, k, camera, poly, goal=hybrid.goal,
                                              goal_edge=hybrid.goal_edge)
           for k in ("goal", "goal_edge", "k", "margin", "metric")},
        **{f"Options({f.name})": _keyword(Options, f.name) for f in __import__("dataclasses").fields(Options)},
        "simulate(rate)": _keyword(nv.simulate, "rate", ctrl, ctrl.goal + [0.0, 0.1, 0.1], t_max=1.0),
        **{f"monte_carlo({k})": _keyword(nv.monte_carlo, k, ctrl, 2, t_max=0.5, progress=False)
           for k in ("box", "seed")},
        **{f"ImageServo({k})": _keyword(nv.ImageServo, k, ctrl, rate=30.0)
           for k in ("rate", "delay", "noise", "estimator", "law", "plant", "damping", "vmax", "substeps")},
        "ImageServo.step(t)": lambda v: nv.ImageServo(ctrl, 30.0).step(ctrl.goal_image, v),
    }
    return calls


@settings(max_examples=30, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(ANY)
def test_every_public_constructor_gives_a_documented_error_or_a_valid_object(ctrl_image, demo_hybrid, value):
    """Random values, shapes and types for each parameter of every public constructor and option: a
    ValueError that names a parameter, or an object that works (its repr, and a finite result)."""
    calls = _constructors(ctrl_image.camera, ctrl_image.edge, ctrl_image, demo_hybrid)
    for name, call in calls.items():
        try:
            out = call(value)
        except ValueError as exc:
            assert str(exc) and ":" in str(exc), (name, value, exc)      # "parameter: reason"
            continue
        repr(out)
        if isinstance(out, nv.EdgeController):
            assert np.isfinite(out.phi(out.goal)) and out.phi(out.goal) == 0.0, (name, value)
        elif isinstance(out, nv.Trajectory):
            assert np.all(np.isfinite(out.q)), (name, value)
        elif isinstance(out, np.ndarray):
            assert np.all(np.isfinite(out)), (name, value, out)


TOML_VALUES = st.one_of(st.integers(-3, 3), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6),
                        st.booleans(), st.lists(st.floats(-5, 5), max_size=4),
                        st.lists(st.lists(st.floats(-5, 5), min_size=3, max_size=3), max_size=3))


@settings(max_examples=120, deadline=None, derandomize=True)
@given(st.sampled_from(sorted(__import__("tomllib").loads(TRIANGLE))), st.data())
def test_random_configuration_files_give_a_config_error_or_a_run(section, data):
    """A configuration whose section holds random keys and values: a ConfigError naming the section's key,
    or a configuration that loads."""
    from navservo import config

    cfg = __import__("tomllib").loads(TRIANGLE)
    keys = sorted(cfg[section]) if isinstance(cfg[section], dict) else []
    key = data.draw(st.sampled_from([*keys, "bogus"]) if keys else st.just("bogus"))
    if isinstance(cfg[section], dict):
        cfg[section][key] = data.draw(TOML_VALUES)
    else:
        cfg[section] = data.draw(TOML_VALUES)
    try:
        config.from_dict(cfg)
    except config.ConfigError as exc:
        assert str(exc).startswith(section) or section in str(exc), (section, key, exc)

