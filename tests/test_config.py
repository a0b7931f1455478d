"""Configuration files (navservo.config): what is read, and the one-line errors for files that are not
configurations."""

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from navservo import config
from navservo.controller import EdgeController
from navservo.hybrid import HybridController
from navservo.options import Options

TRIANGLE = (Path(config.__file__).parent / "examples" / "triangle.toml").read_bytes()


def navservo(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "navservo.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def one_line_error(run, *words):
    """The command failed with exit 2 and one line on stderr holding every word (no traceback)."""
    err = run.stderr.strip()
    assert run.returncode == 2 and "\n" not in err and "Traceback" not in err, run.stderr[-2000:]
    for word in words:
        assert word in err, (word, err)
    return err


@pytest.mark.parametrize("depth", [2000, 100_000])
def test_deeply_nested_arrays_are_a_one_line_error(tmp_path, depth):
    """tomllib recurses per nesting level: a 2000-deep array was a RecursionError traceback."""
    cfg = tmp_path / "deep.toml"
    cfg.write_text("[sweep]\nbox = " + "[" * depth + "]" * depth + "\n")
    with pytest.raises(config.ConfigError, match="nested too deeply"):
        config.load(cfg)
    one_line_error(navservo("simulate", cfg, "--out", tmp_path / "out"), "deep.toml", "nested too deeply")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("text, key", [
    ("[sweep]\nn = [{}]\n", "sweep.n"),                                   # echoed by config's own check
    ("[sweep]\nthetas = [{}]\n", "sweep.thetas"),                         # echoed by the API's check
    ("[start]\npose = [{}]\n", "start.pose"),
])
def test_a_huge_value_is_not_echoed_whole(tmp_path, text, key):
    """A 200 000-element array (under the size limit) was echoed whole: a message of megabytes."""
    cfg = tmp_path / "big.toml"
    cfg.write_text(text.format(",".join(['"a"'] * 200_000)))
    with pytest.raises(config.ConfigError) as info:
        config.load(cfg)
    assert str(info.value).startswith(key) and len(str(info.value)) < 400, str(info.value)[:500]
    err = one_line_error(navservo("simulate", cfg, "--out", tmp_path / "out"), "big.toml", key)
    assert len(err) < 500


def test_a_message_keeps_to_one_line():
    assert str(config.ConfigError("camera.focal_length: expected f > 0, got 'a\nb'")) == \
        "camera.focal_length: expected f > 0, got 'a b'"


@pytest.mark.parametrize("path, word", [
    ("/dev/zero", "not a regular file"),            # was read until killed at 24 GB resident
    ("/dev/null", "not a regular file"),
    (".", "not a regular file"),
])
def test_only_a_regular_file_is_read(path, word):
    with pytest.raises(config.ConfigError, match=word):
        config.load(path)
    one_line_error(navservo("compare", path, "--n", "2", timeout=30), f"navservo compare: {path}: {word}")


def test_a_named_pipe_is_refused_without_waiting_for_a_writer(tmp_path):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    one_line_error(navservo("simulate", fifo, "--out", tmp_path / "out", timeout=30), "pipe.toml",
                   "not a regular file")


def test_a_file_over_a_mebibyte_is_refused_unread(tmp_path):
    cfg = tmp_path / "huge.toml"
    cfg.write_bytes(b"# padding\n" * 110_000)                  # 1.1 MB of valid TOML
    with pytest.raises(config.ConfigError, match="larger than 1024 KiB"):
        config.load(cfg)
    one_line_error(navservo("sweep", cfg, "--out", tmp_path / "out"), "huge.toml", "larger than")
    cfg.write_bytes(TRIANGLE + b"# padding\n" * 100_000)        # just under a mebibyte: read
    assert isinstance(config.load(cfg).controller, HybridController)


@pytest.mark.parametrize("value, word", [
    ("[[[[1]]]]", "start.pose: pose: expected shape (3,)"),
    ("[1, [2]]", "start.pose: pose: expected real numbers"),               # ragged: was a numpy traceback
    ('["a", "b", "c"]', "start.pose: pose: expected real numbers"),
    ("[" * 100 + "]" * 100, "start.pose"),                                 # over numpy's 64 dimensions
])
def test_a_start_pose_that_is_not_three_numbers_names_the_key(tmp_path, value, word):
    cfg = tmp_path / "start.toml"
    cfg.write_text(f"[start]\npose = {value}\n")
    with pytest.raises(config.ConfigError) as info:
        config.load(cfg)
    assert str(info.value).startswith(word), info.value
    one_line_error(navservo("simulate", cfg, "--out", tmp_path / "out"), "start.toml", "start.pose")


def test_a_start_velocity_that_is_not_three_numbers_names_the_key(tmp_path):
    cfg = tmp_path / "v.toml"
    cfg.write_text('[start]\npose = [0.1, 0.1, 3.5]\nvelocity = ["a"]\n[plant]\norder = "second-order"\n')
    with pytest.raises(config.ConfigError, match="start.velocity: velocity: expected real numbers"):
        config.load(cfg)
    one_line_error(navservo("simulate", cfg, "--out", tmp_path / "out"), "v.toml", "start.velocity")


@st.composite
def mutated(draw):
    """The shipped triangle example with a random span replaced by random bytes (mostly still TOML)."""
    start = draw(st.integers(0, len(TRIANGLE)))
    stop = draw(st.integers(start, min(len(TRIANGLE), start + 12)))
    return TRIANGLE[:start] + draw(st.binary(max_size=12)) + TRIANGLE[stop:]


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(st.binary(max_size=300), mutated()))
@example(b"")
@example(TRIANGLE)
def test_random_files_give_a_config_error_or_a_valid_run(tmp_path_factory, blob):
    """Random bytes, or the triangle example damaged at random: a ConfigError, or a Run whose parts
    pass their own checks."""
    path = tmp_path_factory.mktemp("blob") / "file.toml"
    path.write_bytes(blob)
    try:
        run = config.load(path)
    except config.ConfigError as exc:
        assert "\n" not in str(exc) and str(exc)
        return
    cfg = tomllib.loads(blob.decode())                          # it was TOML, of known sections and keys
    assert run.sections == sorted(cfg) and set(cfg) <= set(config.SCHEMA)
    for section, table in cfg.items():
        assert set(table) <= set(config.SCHEMA[section]), (section, table)
    ctrl = run.controller
    assert isinstance(ctrl, HybridController if "polygon" in cfg.get("body", {}) else EdgeController)
    assert ctrl.in_view(ctrl.goal[None])[0]
    if run.q0 is None:
        assert "pose" not in cfg.get("start", {})
    else:
        assert run.q0.shape == (3,) and np.all(np.isfinite(run.q0)) and ctrl.in_view(run.q0[None])[0]
        assert run.q0.tolist() == [float(v) for v in cfg["start"]["pose"]]
    Options.make(**{k: v for k, v in run.options.items() if k != "qdot0"})
    assert set(run.sweep) <= set(config.SCHEMA["sweep"])


TRIANGLE_TEXT = TRIANGLE.decode()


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
    ('order = "first-order"', 'order = "first-order"\ncamera = "fixed"', "plant.camera: applies to the unicycle"),
    ('order = "first-order"', 'order = "unicycle"\nunicycle_law = "down"\ncamera = "roof"',
     "plant.camera: camera: must be one of"),
    ('order = "first-order"', 'order = "unicycle"\nunicycle_law = "down"\nmount = [0.0, 0.1]',
     "plant.mount: mount: expected shape"),
    ('order = "first-order"', 'order = "unicycle"', "plant.order: unicycle_law: the polygon's supervisor runs"),
    ('order = "first-order"', 'order = "unicycle"\nunicycle_law = "sideways"', "plant.unicycle_law: unicycle_law:"),
    ('order = "first-order"', 'order = "first-order"\nunicycle_law = "down"',
     "plant.unicycle_law: applies to the unicycle"),
    ('order = "first-order"', 'order = "tricycle"', "plant.order: expected"),
])
def test_every_configuration_key_is_checked_before_any_work(old, new, key):
    from navservo import config

    assert old in TRIANGLE_TEXT
    cfg = __import__("tomllib").loads(TRIANGLE_TEXT.replace(old, new))
    with pytest.raises(config.ConfigError, match=key.replace("(", r"\(")):
        config.from_dict(cfg)


#: A single edge on the second-order base (the polygon's supervisor does not serve it).
EDGE_BASE_TEXT = """
[body]
features = [-0.5, 0.0, 0.5]
[goal]
pose = [0.0, 0.0, 3.0]
[start]
pose = [0.1, 0.3, 4.0]
# velocity = [0.0, 0.05, 0.0]
[plant]
order = "unicycle-second-order"
"""


def test_a_second_order_base_configuration_sets_its_plant():
    from navservo import config

    run = config.from_dict(__import__("tomllib").loads(EDGE_BASE_TEXT.replace(
        'order = "unicycle-second-order"', 'order = "unicycle-second-order"\nmount = [0.0, 0.0, -0.1]')))
    assert (run.options["plant"], run.options["mount"]) == ("unicycle-second-order", [0.0, 0.0, -0.1])


def test_a_unicycle_configuration_sets_its_plant_camera_and_mount():
    from navservo import config

    cfg = __import__("tomllib").loads(TRIANGLE_TEXT.replace(
        'order = "first-order"', 'order = "unicycle"\ncamera = "fixed"\nmount = [0.1, 0.0, -0.2]\n'
                                 'unicycle_law = "down"'))
    run = config.from_dict(cfg)
    o = run.options
    assert (o["plant"], o["camera"], o["mount"], o["unicycle_law"]) == ("unicycle", "fixed", [0.1, 0.0, -0.2], "down")


def test_single_edge_configuration_keys_that_do_not_apply_are_named():
    from navservo import config

    for table, key in (({"controller": {"margin": 1e-9}}, "controller.margin"),
                       ({"controller": {"blowup": "cubic"}}, "controller.blowup"),
                       ({"controller": {"inertia": -1.0}}, "controller.inertia")):
        with pytest.raises(config.ConfigError, match=key):
            config.from_dict(table)


TOML_VALUES = st.one_of(st.integers(-3, 3), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6),
                        st.booleans(), st.lists(st.floats(-5, 5), max_size=4),
                        st.lists(st.lists(st.floats(-5, 5), min_size=3, max_size=3), max_size=3))


@settings(max_examples=120, deadline=None, derandomize=True)
@given(st.sampled_from(sorted(__import__("tomllib").loads(TRIANGLE_TEXT))), st.data())
def test_random_configuration_files_give_a_config_error_or_a_run(section, data):
    """A configuration whose section holds random keys and values: a ConfigError naming the section's key,
    or a configuration that loads."""
    from navservo import config

    cfg = __import__("tomllib").loads(TRIANGLE_TEXT)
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


def test_a_key_not_given_takes_the_default_of_what_it_configures():
    """The configuration writes no default of its own (Options, EdgeController, Edge hold them): a second-order
    plant without damping leaves damping to Options, a missing metric, goal and features to the controller."""
    run = config.from_dict({"plant": {"order": "second-order"}})
    assert run.options == {"plant": "second-order"}
    default = EdgeController(run.controller.camera, run.controller.edge)
    assert run.controller.edge == type(run.controller.edge)() and run.controller.metric == default.metric
    assert run.controller.goal.tolist() == default.goal.tolist()
    with pytest.raises(config.ConfigError, match='^plant.order: expected "first-order" or "second-order"'):
        config.from_dict({"plant": {"order": "third-order"}})


@pytest.mark.parametrize("k", [3.5, float("inf"), float("nan")])
def test_a_bad_exponent_is_named_controller_k(k):
    """controller.k is checked where EdgeController checks k (an infinite k was let through and blamed on
    goal.pose)."""
    with pytest.raises(config.ConfigError, match="^controller.k: must"):
        config.from_dict({"controller": {"k": k}})


def test_the_second_order_base_takes_its_damping_from_the_configuration():
    # plant.damping was refused for "unicycle-second-order", whose law has a damping too
    from navservo import config

    text = EDGE_BASE_TEXT.replace('order = "unicycle-second-order"', 'order = "unicycle-second-order"\ndamping = 2.5')
    run = config.from_dict(__import__("tomllib").loads(text))
    assert (run.options["plant"], run.options["damping"]) == ("unicycle-second-order", 2.5)
    with pytest.raises(config.ConfigError, match="^start.velocity: .*the second-order base starts at rest"):
        config.from_dict(__import__("tomllib").loads(text.replace("# velocity", "velocity")))
    with pytest.raises(config.ConfigError, match="^plant.vmax: vmax: the second-order base's"):
        config.from_dict(__import__("tomllib").loads(text.replace("damping = 2.5", "vmax = 0.5")))


def test_a_polygon_with_the_second_order_base_is_refused_at_the_configuration():
    # it passed the configuration and raised a traceback at `navservo simulate` and `navservo sweep`
    from navservo import config

    text = TRIANGLE_TEXT.replace('order = "first-order"', 'order = "unicycle-second-order"')
    with pytest.raises(config.ConfigError, match="^plant.order: plant: the polygon's supervisor does not serve"):
        config.from_dict(__import__("tomllib").loads(text))


def test_the_plant_is_named_by_kind_or_by_its_older_name_order():
    """[plant] kind = "unicycle" (the name the unicycle issue gives) configures what order = "unicycle" does;
    both at once, a bad kind and a unicycle key on another kind are refused naming the key given."""
    by_kind = config.from_dict({"plant": {"kind": "unicycle", "camera": "fixed", "mount": [0.1, 0.0, -0.2]}})
    by_order = config.from_dict({"plant": {"order": "unicycle", "camera": "fixed", "mount": [0.1, 0.0, -0.2]}})
    assert by_kind.options == by_order.options == {"plant": "unicycle", "camera": "fixed", "mount": [0.1, 0.0, -0.2]}
    with pytest.raises(config.ConfigError, match="^plant.order: the older name of plant.kind; give one of them"):
        config.from_dict({"plant": {"kind": "unicycle", "order": "unicycle"}})
    with pytest.raises(config.ConfigError, match='^plant.kind: expected "first-order" or "second-order" or'):
        config.from_dict({"plant": {"kind": "tricycle"}})
    with pytest.raises(config.ConfigError, match='^plant.camera: applies to the unicycle only \\(plant.kind = '):
        config.from_dict({"plant": {"kind": "second-order", "camera": "fixed"}})


@pytest.mark.parametrize("plant, ignored", [
    ('kind = "unicycle"\ncamera = "fixed"\nmount = [0.1, 0.0, -0.2]\nrate = 10.0\nvmax = 1.0\nunicycle_law = "down"',
     ["plant.rate", "plant.vmax", "plant.unicycle_law"]),
    ('order = "unicycle"\ncamera = "fixed"\nmount = [0.1, 0.0, -0.2]', []),
    ('kind = "unicycle-second-order"\ncamera = "fixed"\nmount = [0.1, 0.0, -0.2]\ndamping = 2.0',
     ["plant.kind", "plant.damping"]),
])
def test_the_unicycle_comparison_names_the_plant_keys_it_ignores(tmp_path, plant, ignored):
    """compare_unicycle reads [plant] camera and mount and names the other [plant] keys the comparison does not
    run (its rate and limits, the second-order base): they were once dropped without a word."""
    path = tmp_path / "base.toml"
    path.write_text(f"[plant]\n{plant}\n")
    assert config.compare_unicycle(path) == ({"camera": "fixed", "mount": [0.1, 0.0, -0.2]}, ignored)
