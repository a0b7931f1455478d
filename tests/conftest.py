"""Shared fixtures: the default problem of the paper and NOTES."""

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import strategies as st

import navservo as nv


@pytest.fixture(scope="session")
def camera():
    return nv.Camera(focal_length=1.0, half_angle=np.pi / 4)


@pytest.fixture(scope="session")
def edge():
    return nv.Edge(features=(-0.5, 0.0, 0.5))


@pytest.fixture(scope="session")
def ctrl(camera, edge):
    """The paper's law, eq. 17: metric M = I, gain 1."""
    return nv.EdgeController(camera, edge, goal=(0.0, 0.0, 3.0), k=4.0, metric="identity", gain=1.0)


@pytest.fixture(scope="session")
def ctrl_image(camera, edge):
    """navservo's default law: the image metric with the gain rule, k = 6."""
    return nv.EdgeController(camera, edge, goal=(0.0, 0.0, 3.0))


def visible_states(ctrl, n, seed=0, low=(-1.6, -4.0, 0.05), high=(1.6, 4.0, 8.0)):
    """n states drawn uniformly from a pose box, kept where the edge is in view."""
    from navservo.simulate import random_starts

    return random_starts(ctrl, n, np.random.default_rng(seed), box=(low, high))



@pytest.fixture(scope="session")
def demo_hybrid():
    """The demo's triangle's hybrid servo."""
    from navservo.demo import demo_problem

    return demo_problem()[0]

#: Values of any kind for a state or a parameter (hypothesis): numbers, arrays of any shape, text, None.
VALUES = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True, allow_infinity=True),
                   st.text(max_size=5), st.lists(st.floats(), max_size=7),
                   st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=3, max_size=3),
                   st.lists(st.floats(-10, 10), min_size=3, max_size=3),
                   st.lists(st.lists(st.floats(-10, 10), min_size=3, max_size=3), max_size=4))


ROOT = Path(__file__).resolve().parents[1]


def cmake(*args, cwd=ROOT):
    """Run cmake; fail the test with its output if it fails."""
    run = subprocess.run(["cmake", *map(str, args)], cwd=cwd, capture_output=True, text=True)
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    return run


@pytest.fixture(scope="session")
def c_build(tmp_path_factory):
    """The project's CMake build (libnavservo and the examples), as a C user makes it: its folder."""
    assert shutil.which("cmake"), "cmake is required to build the C library"
    build = tmp_path_factory.mktemp("cmake-build")
    cmake("-S", ROOT, "-B", build, "-DCMAKE_BUILD_TYPE=Release")
    cmake("--build", build, "--parallel", "2")
    return build


def build_c(program, c_build, exe):
    """A C program (its source file) linked against the CMake build's libnavservo.a, from the repository's
    headers; the executable's path."""
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "no C compiler"
    run = subprocess.run([cc, "-O1", "-std=c11", f"-I{ROOT / 'generated'}", f"-I{ROOT / 'runtime/c'}", "-o", str(exe),
                          str(program), str(c_build / "libnavservo.a"), "-lm"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-2000:]
    return exe
