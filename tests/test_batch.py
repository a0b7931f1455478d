"""The batch kernels (generated/navservo_batch.c, emitted by navservo.derive.batch) against the
scalar functions CasADi generated: bit for bit, for every function, inside and outside V, at
every block boundary."""

import subprocess
import sys

import numpy as np
import pytest

import navservo as nv
from navservo import _compiled, _ext
from navservo.derive import batch
from navservo.simulate import random_starts

#: Row counts around the block size: empty, one, a short block only, whole blocks, whole + short.
COUNTS = (0, 1, 7, batch.BLOCK, 2 * batch.BLOCK, 3 * batch.BLOCK + 5)


def _controllers(camera, edge):
    return [nv.EdgeController(camera, edge, goal=(0.0, 0.0, 3.0), k=4.0, metric="identity"),
            nv.EdgeController(camera, edge, goal=(0.3, -0.4, 2.5), k=6.0),
            nv.EdgeController(camera, edge, goal=(-0.2, 0.5, 4.0), k=4.5, blowup="tan")]


#: The sphere target the SE(3) functions are checked on, and meaningful rows of their first inputs.
SE3_CAMERA, SE3_TARGET = nv.PinholeCamera(500.0, 0.6), nv.SphereTarget(0.2, (0.0, 0.6, -0.8), (1.0, 0.0, 0.0))


def _se3_model_points(n: int, rng) -> np.ndarray:
    r, ang = np.sqrt(rng.uniform(0, 1, (n, 2))), rng.uniform(0, 2 * np.pi, (n, 3))
    return np.column_stack([r[:, 0] * np.cos(ang[:, 0]), r[:, 0] * np.sin(ang[:, 0]), rng.uniform(0, 1, n),
                            r[:, 1] * np.cos(ang[:, 1]), r[:, 1] * np.sin(ang[:, 1]), np.cos(ang[:, 2]),
                            np.sin(ang[:, 2])])


def _se3_poses(n: int, rng) -> np.ndarray:
    return nv.se3.poses(nv.se3.pose_from_model(SE3_CAMERA, SE3_TARGET, _se3_model_points(n, rng)).reshape(-1, 4, 4))[0]


def _se3_images(n: int, rng) -> np.ndarray:
    return nv.sense(SE3_CAMERA, SE3_TARGET, nv.se3.homogeneous(_se3_poses(n, rng))).reshape(-1, 7)


def _se3_states(n: int, rng) -> np.ndarray:
    """Poses with twists (v, w) of the second-order plant."""
    return np.hstack([_se3_poses(n, rng), rng.normal(scale=0.3, size=(n, 6))])


SE3_ROWS = {"mu": _se3_model_points, "pose": _se3_poses, "zeta": _se3_images, "state": _se3_states}


def _rows(ctrl, name: str, size: int, n: int, rng) -> np.ndarray:
    """n rows of a function's first input: half of them meaningful (visible states, images in I), the
    rest anything (outside V, outside I, edge cases)."""
    first = _compiled.SIGNATURES[name]["inputs"][0]["name"]
    good = n // 2
    if first in SE3_ROWS:
        rows = SE3_ROWS[first](good, rng)
    elif first in ("q", "x"):
        q = random_starts(ctrl, max(good, 1), rng)[:good]
        rows = np.hstack([q, rng.normal(size=(good, size - 3))]) if size > 3 else q
    elif first == "z":
        ze = ctrl.camera.image_edge
        rows = np.sort(rng.uniform(-ze, ze, (good, size)), axis=1)
    else:                                            # the raw geometry of navservo_prepare
        raw = nv.geometry.geometry_values(ctrl.camera, ctrl.edge)
        fields = _compiled.SIGNATURES[name]["inputs"][0]["fields"]
        rows = np.tile([raw[f] for f in fields], (good, 1)) * rng.uniform(0.5, 1.5, (good, size))
    wild = rng.normal(scale=3.0, size=(n - good, size))
    wild[::5] = 0.0
    return np.vstack([rows, wild])


def _shared(ctrl, name: str) -> list[np.ndarray]:
    c = ctrl.compiled
    mount, held = np.array([0.3, 0.05, -0.1]), np.array([0.7, -0.8, 0.25])      # a mount; (v, omega, tau)
    by_name = {"geometry": c.geometry, "goal": c.goal_input, "mount": mount, "held": np.concatenate([mount, held]),
               "mount_goal": np.concatenate([mount, c.goal]), "target": nv.se3.target_vector(SE3_CAMERA, SE3_TARGET)}
    if name.startswith("navservo_se3_"):                     # the SE(3) law's goal: mu*, the gain (and damping)
        goal = nv.se3.homogeneous(_se3_poses(1, np.random.default_rng(0)))[0]
        by_name["goal"] = nv.SE3Controller(SE3_CAMERA, SE3_TARGET, goal)._goal_input
        if name == "navservo_se3_second_order":
            by_name["goal"] = np.r_[by_name["goal"], 1.3]
    return [by_name[a["name"]] for a in _compiled.SIGNATURES[name]["inputs"][1:]]


def _bits(a: np.ndarray) -> np.ndarray:
    """The bits of every value, every NaN one NaN: IEEE 754 leaves the sign and payload of a NaN to the
    order in which the hardware meets its operands, which compilers may swap in commutative operations."""
    a = np.ascontiguousarray(a).copy()
    a[np.isnan(a)] = np.nan
    return a.view(np.uint64)


@pytest.mark.parametrize("name", sorted(_compiled.SIGNATURES))
def test_every_batch_kernel_is_bit_identical_to_its_scalar_function(name, camera, edge):
    rng = np.random.default_rng(abs(hash(name)) % 2**32)
    sig = _compiled.SIGNATURES[name]
    size = sig["inputs"][0]["size"]
    for ctrl in _controllers(camera, edge):
        shared = _shared(ctrl, name)
        for n in COUNTS:
            rows = _rows(ctrl, name, size, n, rng)
            outs = [[np.full((n, r["size"]), -7.0) for r in sig["outputs"]] for _ in range(2)]
            getattr(_ext, name)(rows, *shared, *outs[0])
            getattr(_ext, name + "_rowwise")(rows, *shared, *outs[1])
            for r, got, want in zip(sig["outputs"], *outs, strict=True):
                assert np.array_equal(_bits(got), _bits(want)), (name, r["name"], n)


def test_the_kernels_compute_the_paper_quantities(ctrl):
    """Not only equal to the scalar code: phi and grad through evaluate(Q) (the kernel) equal the single-state
    path's (the scalar function), and a state outside V gives NaN."""
    Q = random_starts(ctrl, 300, np.random.default_rng(3))
    phi, omp, grad = ctrl.evaluate(Q)
    for i in (0, 63, 64, 299):
        p, o, g = ctrl.evaluate(Q[i])
        assert (p, o) == (phi[i], omp[i]) and np.array_equal(g, grad[i])
    phi, _, _ = ctrl.evaluate(np.array([[0.0, 0.0, 3.0], [np.pi, 0.0, 3.0]]))
    assert phi[0] == 0.0 and np.isnan(phi[1])


def test_the_emitter_refuses_what_it_cannot_vectorise():
    ca = pytest.importorskip("casadi")
    x = ca.SX.sym("x")
    with pytest.raises(NotImplementedError, match="operation"):
        batch.emit_function(ca.Function("f", [x], [ca.erf(x)]))


@pytest.mark.slow
def test_the_kernels_vectorise():
    """The kernel of the paper's function compiles to vector code (GCC on x86-64): its arithmetic loop is
    reported vectorised."""
    if sys.platform != "linux":
        pytest.skip("GCC's vectoriser report")
    from pathlib import Path

    generated = Path(__file__).resolve().parent.parent / "generated"
    run = subprocess.run(["cc", "-O2", "-fno-fast-math", "-ffp-contract=off", "-fno-math-errno", "-fno-trapping-math",
                          f"-I{generated}", "-c", str(generated / "navservo_batch.c"), "-o", "/dev/null",
                          "-fopt-info-vec-optimized"], capture_output=True, text=True)
    if run.returncode != 0 or "--version" in run.stderr:
        pytest.skip(f"no GCC here: {run.stderr[:200]}")
    source = (generated / "navservo_batch.c").read_text().splitlines()
    start = next(i for i, line in enumerate(source) if "navservo_eval4_rational_batch_block(" in line)
    end = next(i for i in range(start, len(source)) if source[i] == "}")
    vectorised = {int(line.split(":")[1]) for line in run.stderr.splitlines() if "loop vectorized" in line}
    assert any(start < line <= end for line in vectorised), run.stderr[:2000]
    assert _ext.LIBMVEC in (0, 1)
