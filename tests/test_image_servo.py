"""The image servo: C and Python agree bit for bit, the discrete-time guarantee, delay compensation,
the filter's consistency, and every bad measurement."""

import subprocess
from pathlib import Path

import numpy as np
import pytest

import navservo as nv
from conftest import build_c, visible_states
from navservo import compare as C
from navservo import compare_se3, se3
from navservo.geometry import sense_all
from navservo.simulate import random_starts

ROOT = Path(__file__).resolve().parents[1]
@pytest.fixture(scope="module")
def example(c_build):
    """examples/servo_example.c as the project's CMake builds it."""
    return c_build / "servo_example"


@pytest.fixture(scope="module")
def unicycle_example(c_build):
    """examples/unicycle_example.c as the project's CMake builds it."""
    return c_build / "unicycle_example"


@pytest.fixture(scope="module")
def polygon_example(c_build):
    """examples/polygon_example.c as the project's CMake builds it."""
    return c_build / "polygon_example"


@pytest.mark.slow
def test_the_c_polygon_example_converges_and_agrees_with_python_bit_for_bit(polygon_example):
    """The C polygon servo brings the demo's triangle from the demo's start to its goal at 30 Hz through a
    simulated camera with per-edge detections, switching once (edge 1 to the goal edge 0); Python's
    ImageServo(hybrid, 30.0) driven through its own simulated camera (``_detections``) from the same start
    sees the same detections and sends the same commands, modes and statuses, bit for bit."""
    from navservo.demo import demo_problem

    run = subprocess.run([str(polygon_example), "--exact"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stdout[-500:] + run.stderr
    header, *frames, summary = run.stdout.strip().splitlines()
    assert header == "frame t mode z0 z0 z0 z1 z1 z1 z2 z2 z2 u1 u2 u3 status"
    assert summary.startswith(f"converged after {len(frames)} frames") and "acting edge 0, 1 switch at" in summary
    hybrid, q0 = demo_problem()
    servo, q, T = nv.ImageServo(hybrid, 30.0), q0.copy(), 1 / 30
    modes = []
    for line in frames:
        k, _, mode, *rest = line.split()
        numbers = [float.fromhex(v) if v not in ("nan", "-nan") else None for v in rest[:12]]
        z_c = [None if numbers[3 * i] is None else numbers[3 * i:3 * i + 3] for i in range(3)]
        z_py = _detections(hybrid, q)
        assert [None if z is None else z.tolist() for z in z_py] == z_c, f"frame {k}"
        u = servo.step(z_py, int(k) * T)
        assert u.tolist() == numbers[9:12], f"frame {k}: Python {u.tolist()} against C {numbers[9:12]}"
        assert (servo.mode, servo.status) == (int(mode), rest[12]), f"frame {k}"
        if not modes or modes[-1] != servo.mode:
            modes.append(servo.mode)
        q = q + T * u
    assert modes == [1, 0] and np.linalg.norm(q - hybrid.goal) <= 1e-6


@pytest.mark.slow
def test_the_c_polygon_servo_prepares_the_hybrids_palette_and_names_bad_parameters(tmp_path, c_build):
    """nav_polygon_servo_init from the demo's parameters builds the palette Python's HybridController
    builds (levels, and thresholds from each subgoal's 1 - phi in the domain it prepares, bit for bit),
    and each bad parameter gets its code and the edge at fault."""
    from navservo.demo import demo_problem

    hybrid, _ = demo_problem()
    c = hybrid.palette
    hexes = lambda v: ", ".join(float(x).hex() for x in v)              # noqa: E731
    program = tmp_path / "polygon_init.c"
    program.write_text(f"""#include <stdio.h>
#include "servo.h"
static nav_polygon_servo s;
static void report(const nav_polygon_params *p) {{
    int err = nav_polygon_servo_init(&s, p);
    printf("%d %d\\n", err, s.bad_edge);
}}
int main(void) {{
    nav_polygon_params good = {{
        .law = {{.focal_length = 1.0, .half_angle = {hybrid.camera.half_angle.hex()}, .k = 6.0, .blowup = "rational",
                .law = NAV_LAW_NF, .metric = NAV_METRIC_IMAGE, .damping = 2.0, .plant = NAV_PLANT_FIRST_ORDER,
                .rate = 30.0, .estimator = NAV_ESTIMATOR_FRAME, .substeps = 8}},
        .n = 3, .vertices = {{{{0, 0}}, {{1, 0}}, {{0.5, 0.8}}}},
        .feature_fractions = {{{{0.25, 0.5, 0.75}}, {{0.25, 0.5, 0.75}}, {{0.25, 0.5, 0.75}}}},
        .goal = {{{hexes(hybrid.goal)}}}, .goal_edge = 0,
        .subgoal = {{{{0, 0, 0}}, {{{hexes(c[1].goal)}}}, {{{hexes(c[2].goal)}}}}},
        .margin = NAV_POLYGON_MARGIN,
        .gain = {{{hexes([e.gain for e in c])}}}, .inertia = {{{hexes([e.inertia for e in c])}}},
    }};
    nav_polygon_params p = good;
    report(&p);
    for (int i = 0; i < 3; ++i) printf("%d %a\\n", s.level[i], s.threshold[i]);
    p.vertices[1][0] = -1; report(&p); p = good;                         /* clockwise */
    p.feature_fractions[2][2] = 0.4; report(&p); p = good;
    p.goal_edge = 3; report(&p); p = good;
    p.margin = 1; report(&p); p = good;
    p.n = 2; report(&p); p = good;
    p.subgoal[2][2] = -3; report(&p); p = good;                          /* edge 2 not in view at its subgoal */
    double facing[3] = {{{hexes(hybrid.polygon.facing_pose(1, 4.0))}}};  /* edge 1 head-on: edge 0 turned away */
    for (int k = 0; k < 3; ++k) p.subgoal[1][k] = facing[k];
    report(&p); p = good;
    p.law.k = 3; report(&p);
    return 0;
}}
""")
    exe = build_c(program, c_build, tmp_path / "polygon_init")
    out = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60).stdout.splitlines()
    assert out[0] == "0 -1"
    levels, thresholds = zip(*[(int(a), float.fromhex(b)) for a, b in (line.split() for line in out[1:4])], strict=True)
    assert list(levels) == hybrid.level.tolist() == [0, 1, 1]
    assert list(thresholds) == hybrid.thresholds.tolist()
    codes = {"NAV_POLYGON_E_VERTICES": -31, "NAV_POLYGON_E_FRACTIONS": -32, "NAV_POLYGON_E_GOAL_EDGE": -33,
             "NAV_POLYGON_E_MARGIN": -34, "NAV_POLYGON_E_EDGES": -30, "NAV_SERVO_E_GOAL": -12,
             "NAV_POLYGON_E_SUBGOAL": -35, "NAV_SERVO_E_K": -13}
    header = (ROOT / "runtime/c/servo.h").read_text()
    for name, code in codes.items():
        assert f"{name} = {code}" in header                             # the codes as servo.h documents them
    assert out[4:] == ["-31 -1", "-32 2", "-33 -1", "-34 -1", "-30 -1", "-12 2", "-35 1", "-13 0"]


@pytest.mark.slow
def test_the_polygon_example_rejects_bad_parameters(polygon_example):
    for args, word in ((["--frames", "1.5"], "--frames: must be a whole number"), (["--tol", "0"], "--tol"),
                       (["--start", "0", "0", "nan"], "--start: not a finite number"),
                       (["--start", "0", "0", "-3"], "no edge is in view"), (["--bogus"], "usage")):
        run = subprocess.run([str(polygon_example), *args], capture_output=True, text=True, timeout=60)
        assert run.returncode == 2 and word in run.stderr and "\n" not in run.stderr.strip(), (args, run.stderr)


@pytest.mark.slow
@pytest.mark.parametrize("rate, delay, noise", [(30.0, 0, 0.0), (5.0, 2, 0.0), (30.0, 0, 0.01)])
def test_the_c_example_servos_and_agrees_with_python_bit_for_bit(example, ctrl_image, rate, delay, noise):
    """The C example against Python's ImageServo on the frames it saw (with noise: the filter, waiting
    while uncertain; success within 10 sigma, the comparison's tolerance).  The example's default gain and
    inertia are the rules' (nav_servo_gain, nav_servo_inertia), bit for bit: below the goal's fastest local
    rate (5.31 here) the sampled gain Python's servo holds (EdgeController.sampled_gain)."""
    _agrees_with_python(example, ctrl_image, rate, delay, noise)


def test_the_c_example_chooses_a_changed_goals_gain_and_inertia_by_the_rules(example, camera, edge):
    """A C user who changes the goal gets the rules' gain and inertia for it (nav_servo_gain, nav_servo_inertia),
    Python's EdgeController's for that goal: the example with --goal agrees with ImageServo bit for bit (it
    hard-coded the default goal's gain and inertia, which for this goal are 8 % and 60 % off)."""
    goal = (0.2, -0.5, 2.5)
    ctrl = nv.EdgeController(camera, edge, goal=goal)
    default = nv.EdgeController(camera, edge)
    assert abs(ctrl.gain / default.gain - 1) > 0.05 and abs(ctrl.inertia / default.inertia - 1) > 0.5
    _agrees_with_python(example, ctrl, 30.0, 0, 0.0, ["--goal", *map(str, goal), "--start", "0.4", "0.1", "3.2"])


def _agrees_with_python(example, ctrl, rate, delay, noise, extra=()):
    """Run the example for 300 frames and step Python's ImageServo on the frames it saw: the same commands
    and statuses bit for bit, and the C loop at the goal."""
    run = subprocess.run([str(example), "--exact", "--rate", str(rate), "--delay", str(delay), "--frames", "300",
                          "--noise", str(noise), "--seed", "3", *extra],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stdout[-500:] + run.stderr
    header, *frames, summary = run.stdout.strip().splitlines()
    assert header == "frame t z1 z2 z3 u1 u2 u3 status" and len(frames) == 300
    assert float(summary.rsplit("=", 1)[1]) < max(1e-3, 10 * noise), summary   # the C loop reached the goal
    if noise:
        assert "uncertain" in {line.split()[-1] for line in frames}     # it waited first
    servo = nv.ImageServo(ctrl, rate, delay=delay, noise=noise)
    T = 1.0 / rate
    for line in frames:
        k, _, *rest = line.split()
        z = [float.fromhex(v) if v not in ("nan", "-nan") else np.nan for v in rest[:3]]
        u_c = [float.fromhex(v) for v in rest[3:6]]
        u_py = servo.step(None if np.isnan(z[0]) else z, (int(k) - delay) * T)
        assert u_py.tolist() == u_c, f"frame {k}: Python {u_py.tolist()} against C {u_c}"
        assert rest[6] == servo.status


def test_the_example_rejects_bad_parameters(example):
    for args, word in ((["--rate", "-1"], "rate"), (["--delay", "99"], "delay"),
                       (["--start", "0", "0", "-3"], "--start: the edge is not in view"),
                       (["--noise", "nan"], "noise"), (["--noise", "-1"], "noise"), (["--seed", "-5"], "seed"),
                       (["--seed", "1.5"], "seed"), (["--delay", "2.7"], "--delay: must be a whole number"),
                       (["--frames", "1.5"], "--frames: must be a whole number"), (["--delay", "-1"], "--delay"),
                       (["--frames", "1e30"], "--frames")):
        run = subprocess.run([str(example), *args, "--frames", "5"], capture_output=True, text=True, timeout=60)
        assert run.returncode == 2 and word in run.stderr and "\n" not in run.stderr.strip(), (args, run.stderr)
        assert run.stdout == "", (args, run.stdout)                      # refused before any frame


@pytest.mark.parametrize("rate", [30.0, 5.0])
def test_no_sampled_run_leaves_the_view(ctrl_image, rate):
    """10^4 starts uniform over V, the image servo at 30 Hz and at 5 Hz with an exact model and no noise:
    the body stays in V at every substep of every period, and every run converges."""
    loop = C.make_loop(ctrl_image, "nf", perturbation=C.Perturbation(f"{rate:g} Hz", rate=rate))
    starts = random_starts(ctrl_image, 10_000, np.random.default_rng(7))
    x0 = np.hstack([starts, np.zeros((len(starts), 3)), np.arange(len(starts))[:, None]])
    res = loop.run(x0)
    why = np.array([C.REASONS[int(r)] for r in res[:, C.RESULTS.index("reason")]])
    assert np.sum(why == "left view") == 0
    assert np.mean(why == "converged") == 1.0, dict(zip(*np.unique(why, return_counts=True), strict=True))


def test_phi_decreases_at_every_frame(ctrl_image):
    """The guarantee frame by frame: holding each command one period keeps the body in V and 1 - phi
    does not decrease (phi does not increase), at 5 Hz from starts across V."""
    T = 0.2
    for q in random_starts(ctrl_image, 60, np.random.default_rng(3)):
        servo = nv.ImageServo(ctrl_image, 1 / T)
        omp = ctrl_image.one_minus_phi(q)
        for k in range(150):
            u = servo.step(nv.sense(ctrl_image.camera, ctrl_image.edge, q), k * T)
            for s in (0.25, 0.5, 0.75, 1.0):
                assert sense_all(ctrl_image.compiled.geometry, (q + s * T * u)[None]).visible[0]
            q = q + T * u
            assert ctrl_image.one_minus_phi(q) >= omp
            omp = ctrl_image.one_minus_phi(q)
        assert np.linalg.norm(q - ctrl_image.goal) < 1e-3


def test_delay_is_compensated_as_a_hand_computation(ctrl_image, camera, edge):
    """With a latency of 2 frames the pose now is c^-1 of the frame plus the displacement T u of the
    (at most two) commands sent since it was taken."""
    T, servo = 0.1, nv.ImageServo(ctrl_image, 10.0, delay=2)
    poses = [np.array([0.2, 0.5, 3.5]), np.array([0.1, 0.4, 3.4]), np.array([0.0, 0.3, 3.3]),
             np.array([-0.1, 0.2, 3.2])]
    sent = []
    for k, q in enumerate(poses):
        z = nv.sense(camera, edge, q)
        u = servo.step(z, k * T)
        since = sum((T * v for v in sent[-2:]), np.zeros(3))
        np.testing.assert_allclose(servo.pose, nv.pose_from_image(camera, edge, z) + since, rtol=1e-15, atol=1e-15)
        sent.append(u)


def test_the_filter_covariance_matches_its_error(ctrl_image):
    """The filter's consistency over runs: at each of several frames the normalised error
    e^T P^-1 e, chi-square with 3 degrees of freedom for a consistent filter, is within its 95 %
    quantile 7.81 in at least 88 % of 400 runs (measured 90-99 % at sigma = 0.001 and 0.003), and its
    median is no lower than half of chi-square's 2.37: the covariance neither hides the error nor is
    uselessly large.  (At sigma = 0.01 it is not consistent: see the README.)"""
    rng = np.random.default_rng(5)
    for sigma in (0.001, 0.003):
        nees: dict[int, list] = {1: [], 3: [], 10: [], 30: []}
        for _ in range(400):
            servo = nv.ImageServo(ctrl_image, 30.0, noise=sigma)
            q = np.array([0.2, 0.5, 3.5]) + rng.normal(0, 0.05, 3)
            for k in range(1, 31):
                s = sense_all(ctrl_image.compiled.geometry, q[None])
                if not s.visible[0]:
                    break
                u = servo.step(s.z[0] + rng.normal(0, sigma, 3), (k - 1) / 30.0)
                if k in nees:
                    e = servo.pose - q
                    nees[k].append(e @ np.linalg.solve(servo.covariance, e))
                q = q + u / 30.0
        for k, values in nees.items():
            v = np.array(values)
            assert len(v) >= 390, (sigma, k, len(v))
            assert np.mean(v <= 7.81) >= 0.88, (sigma, k, np.mean(v <= 7.81))
            assert np.median(v) >= 2.37 / 2, (sigma, k, np.median(v))


def test_an_uncertain_estimate_waits_at_rest_for_frames(ctrl_image, camera, edge):
    """A crowded image under noise sigma = 0.01: the first frames allow poses the command would carry out
    of view, so the servo stops ("uncertain") and, the body at rest, its estimate is c^-1 of the mean
    of the frames seen (n frames of one pose are one frame of noise sigma / sqrt(n)), its covariance
    shrinking, until the command is certified for every sigma point; then it moves."""
    sigma, q = 0.01, np.array([-1.127, 1.365, 5.195])
    z = nv.sense(camera, edge, q)
    assert np.min(np.diff(z)) < 10 * sigma                    # crowded: the pose is barely observable
    rng = np.random.default_rng(2)
    servo = nv.ImageServo(ctrl_image, 30.0, noise=sigma)
    frames, traces = [], []
    for k in range(200):
        zm = z + rng.normal(0, sigma, 3)
        frames.append(zm)
        u = servo.step(zm, k / 30)
        if servo.status != "uncertain":
            break
        assert u.tolist() == [0, 0, 0]
        np.testing.assert_array_equal(servo.pose, nv.pose_from_image(camera, edge, np.mean(frames, axis=0)))
        traces.append(np.trace(servo.covariance))
    assert servo.status == "ok" and np.linalg.norm(u) > 0, "it never moved"
    assert len(traces) >= 10, "the start was not uncertain"      # measured: 35-45 frames over 4 seeds
    assert traces[-1] < traces[1] / 2, traces
    e = servo.pose - q                                            # when it moves, the covariance covers the error
    assert e @ np.linalg.solve(servo.covariance, e) < 16.3        # chi-square(3) at 99.9 %


def test_held_commands_are_certified_for_the_filters_sigma_points(ctrl_image):
    """Under noise, every command a navigation-function servo sends keeps each sigma point of its
    filter's estimate (+-3 standard deviations along chol(P)) in V over the period, as the model
    predicts it: checked at every frame of noisy runs from starts across V."""
    rng = np.random.default_rng(4)
    T, sigma = 1 / 30, 0.003
    for q in random_starts(ctrl_image, 20, rng):
        servo = nv.ImageServo(ctrl_image, 30.0, noise=sigma)
        for k in range(60):
            s = sense_all(ctrl_image.compiled.geometry, q[None])
            assert s.visible[0]
            zm = s.z[0] + rng.normal(0, sigma, 3)
            detected = -1 < zm[0] < zm[1] < zm[2] < 1
            u = servo.step(zm if detected else None, k * T)
            if servo.status in ("ok", "predicted") and np.any(u != 0):
                chol = np.linalg.cholesky(servo.covariance)
                points = servo.pose + np.vstack([3 * chol.T, -3 * chol.T])
                for f in (0.25, 0.5, 0.75, 1.0):
                    assert sense_all(ctrl_image.compiled.geometry, points + f * T * u).visible.all(), (q, k)
            q = q + T * u


@pytest.mark.slow
def test_the_filtered_servo_keeps_the_view_under_noise(ctrl_image):
    """The noise row that motivated the filter's waiting: sigma = 0.01 at 30 Hz from 400 starts uniform
    in V, first order.  Measured 97.75 % converged and 4 left the view (with a constant inertia, before the
    inertia grew toward dV: 98.0 % and 3; the single-frame estimate: 64 % then): the losses turn the edge
    edge-on within 1.5 s on a filtered pose that is wrong early; the others wait at crowded images where
    frames at rest cannot pin the pose down (README, benchmarks/noise_information.py)."""
    loop = C.make_loop(ctrl_image, "nf-ekf", perturbation="noise 0.01")
    starts = random_starts(ctrl_image, 400, np.random.default_rng(0))
    res = loop.run(np.hstack([starts, np.zeros((400, 3)), np.arange(400)[:, None]]))
    why = np.array([C.REASONS[int(r)] for r in res[:, C.RESULTS.index("reason")]])
    assert np.sum(why == "left view") <= 4, dict(zip(*np.unique(why, return_counts=True), strict=True))
    assert np.mean(why == "converged") >= 0.97, dict(zip(*np.unique(why, return_counts=True), strict=True))


def test_a_command_that_would_overflow_is_refused_and_changes_nothing(ctrl_image, camera, edge):
    """Second order, a velocity whose braking torque -K_d qdot overflows double: ValueError naming qdot
    (before, a silent -inf with status "ok"), and the servo is as before, so the next frame's command is a
    fresh servo's (bit for bit)."""
    z = nv.sense(camera, edge, np.array([0.2, 0.5, 3.5]))
    servo, fresh = (nv.ImageServo(ctrl_image, 30.0, plant="second-order") for _ in range(2))
    with pytest.raises(ValueError, match="qdot, gain: the command would overflow"):
        servo.step(z, 0.0, qdot=[1e308, 1e308, 1e308])
    qdot = np.array([0.01, -0.02, 0.03])
    assert np.array_equal(servo.step(z, 0.0, qdot=qdot), fresh.step(z, 0.0, qdot=qdot))
    assert np.all(np.isfinite(servo.step(z, 1 / 30, qdot=qdot)))


def test_bad_frames_have_defined_outcomes(ctrl_image, camera, edge):
    servo = nv.ImageServo(ctrl_image, 30.0)
    assert servo.step(None, 0.0).tolist() == [0, 0, 0] and servo.status == "waiting" and servo.pose is None
    q = np.array([0.2, 0.5, 3.5])
    z = nv.sense(camera, edge, q)
    u = servo.step(z, 1 / 30)
    assert servo.status == "ok"
    fresh = nv.ImageServo(ctrl_image, 30.0)
    fresh.step(None, 0.0)
    for bad, t, word in (([np.nan, 0, 0.1], 2 / 30, "z"), (z, 1 / 30, "t"), (z, 0.0, "t"), (z, np.inf, "t"),
                         ([0.1, 0.2], 2 / 30, "z"), ("abc", 2 / 30, "z")):
        with pytest.raises(ValueError, match=word):
            servo.step(bad, t)
    with pytest.raises(ValueError, match="qdot"):
        servo.step(z, 2 / 30, qdot=[0, 0, 0])
    # refused frames changed nothing: the servo goes on exactly as one that never saw them
    assert servo.step(z, 2 / 30).tolist() == (fresh.step(z, 1 / 30), fresh.step(z, 2 / 30))[1].tolist()
    pose = servo.pose
    # not detected, out of order, outside the image: the command at the predicted pose
    for z_bad in (None, z[::-1], np.array([-5.0, 0.0, 0.1])):
        before = servo.pose
        u = servo.step(z_bad, servo.frames / 30)
        assert servo.status == "predicted", z_bad
        assert np.all(np.isfinite(u)) and not np.array_equal(servo.pose, before)
    assert pose is not None
    servo.reset()
    assert servo.pose is None and servo.frames == 0


def test_bad_construction_is_named(ctrl_image):
    for kwargs, word in (({"rate": 0}, "rate"), ({"rate": np.nan}, "rate"), ({"rate": 30, "delay": -1}, "delay"),
                         ({"rate": 30, "delay": 9}, "delay"), ({"rate": 30, "delay": 1.5}, "delay"),
                         ({"rate": 30, "noise": -1}, "noise"), ({"rate": 30, "estimator": "ukf"}, "estimator"),
                         ({"rate": 30, "law": "lqr"}, "law"), ({"rate": 30, "plant": "third"}, "plant"),
                         ({"rate": 30, "substeps": 0}, "substeps"), ({"rate": 30, "vmax": -1}, "vmax"),
                         ({"rate": 30, "substeps": nv.options.MAX_SUBSTEPS + 1}, "substeps"),
                         ({"rate": 30, "substeps": 2**31}, "substeps")):
        with pytest.raises(ValueError, match=word):
            nv.ImageServo(ctrl_image, **kwargs)
    with pytest.raises(ValueError, match="controller"):
        nv.ImageServo("not a controller", 30)


def test_second_order_servo_needs_and_uses_the_velocity(ctrl_image, camera, edge):
    servo = nv.ImageServo(ctrl_image, 30.0, plant="second-order")
    q, qdot = np.array([0.2, 0.5, 3.5]), np.zeros(3)
    with pytest.raises(ValueError, match="qdot"):
        servo.step(nv.sense(camera, edge, q), 0.0)
    T = 1 / 30
    for k in range(3000):
        tau = servo.step(nv.sense(camera, edge, q), k * T, qdot=qdot)
        q, qdot = q + T * qdot + 0.5 * T * T * tau, qdot + T * tau
    assert np.linalg.norm(q - ctrl_image.goal) < 1e-3 and np.linalg.norm(qdot) < 1e-3


def test_a_torque_limit_serves_the_damping_first(ctrl_image, camera, edge):
    """Second order under |tau| <= umax the braking torque -K_d qdot is kept whole (or, beyond umax,
    scaled to it) and the drive gets the room left, in its own direction: a limited law still
    dissipates (before, the sum was scaled, and a large drive left no damping: a limit cycle)."""
    z = nv.sense(camera, edge, np.array([0.2, 0.5, 3.5]))
    free = nv.ImageServo(ctrl_image, 30.0, plant="second-order", law="ibvs-desired")
    umax, cases = 0.5, set()
    for speed in (0.05, 0.15, 2.0):
        qdot = speed * np.array([0.6, 0.0, -0.8])
        limited = nv.ImageServo(ctrl_image, 30.0, plant="second-order", law="ibvs-desired", vmax=umax)
        free.reset()
        u_free, u = free.step(z, 0.0, qdot=qdot), limited.step(z, 0.0, qdot=qdot)
        brake = -limited.options["damping"] * qdot
        drive_free = u_free - brake
        kept = brake if np.linalg.norm(brake) <= umax else brake * umax / np.linalg.norm(brake)
        room = max(umax - np.linalg.norm(kept), 0.0)
        drive = drive_free * min(1.0, room / np.linalg.norm(drive_free))
        np.testing.assert_allclose(u, kept + drive, rtol=1e-14, atol=1e-15)
        assert np.linalg.norm(u) <= umax * (1 + 1e-15)
        cases.add("drive limited" if 0 < room < np.linalg.norm(drive_free) else "brake limited" if room == 0 else "")
    assert cases == {"drive limited", "brake limited"}, cases


def _detections(hybrid, q, sigma=0.0, rng=None):
    """What a camera reports of a polygon at q: each edge's image, None for an edge not in view."""
    out = []
    for c in hybrid.palette:
        s = sense_all(c.compiled.geometry, q[None])
        out.append(s.z[0] + (rng.normal(0, sigma, 3) if sigma else 0) if s.visible[0] else None)
    return out


def test_a_polygon_servos_from_detections_as_the_hybrid_simulator_does():
    """The demo's triangle from the demo's start (only edge 1 in view), at 30 Hz from per-edge detections:
    the image servo switches once, from edge 1 to the goal edge, where navservo's continuous hybrid
    simulator switches (within a frame's motion: measured 0.0018 with 0.15 a frame), reaches the goal in
    about the same time (25.03 s against 25.25 s), and the body never leaves the view of the edge that
    acts.  It switches at 8.17 s, the simulator at 8.21 s."""
    from navservo.demo import demo_problem

    hybrid, q0 = demo_problem()
    reference = nv.simulate(hybrid, q0)
    servo, q, T = nv.ImageServo(hybrid, 30.0), q0.copy(), 1 / 30
    modes, k = [], 0
    while np.linalg.norm(q - hybrid.goal) > 1e-6 and k < 3000:
        u = servo.step(_detections(hybrid, q), k * T)
        if not modes or modes[-1][1] != servo.mode:
            modes.append((k * T, servo.mode, q.copy(), np.linalg.norm(T * u)))
        q = q + T * u
        assert hybrid.palette[servo.mode].visible(q)
        k += 1
    assert [m[1] for m in modes] == [1, 0] == [int(reference.mode[0]), int(reference.mode[-1])]
    where = reference.q[np.searchsorted(reference.t, reference.switch_times[0])]
    assert np.linalg.norm(modes[1][2] - where) <= modes[1][3]
    assert np.linalg.norm(q - hybrid.goal) <= 1e-6 and abs(k * T - reference.t[-1]) < 0.1 * reference.t[-1]


def test_polygon_detections_are_checked(camera):
    from navservo.demo import demo_problem

    hybrid, q0 = demo_problem()
    servo = nv.ImageServo(hybrid, 30.0)
    for bad, word in ((np.zeros(3), "sequence of 3"), ([None, None], "sequence of 3"),
                      ([None, [0.1, np.nan, 0.3], None], r"z\[1\]")):
        with pytest.raises(ValueError, match=word):
            servo.step(bad, 0.0)
    assert servo.step([None, None, None], 0.0).tolist() == [0, 0, 0] and servo.status == "waiting"


def test_a_polygon_servos_torques_from_detections():
    """Second order from the demo's start at 30 Hz: one switch to the goal edge, the acting edge always
    in view, at rest at the goal."""
    from navservo.demo import demo_problem

    hybrid, q0 = demo_problem()
    servo, q, qdot, T = nv.ImageServo(hybrid, 30.0, plant="second-order"), q0.copy(), np.zeros(3), 1 / 30
    modes = [servo.mode]
    for k in range(6000):
        tau = servo.step(_detections(hybrid, q), k * T, qdot=qdot)
        q, qdot = q + T * qdot + 0.5 * T * T * tau, qdot + T * tau
        if servo.mode != modes[-1]:
            modes.append(servo.mode)
        assert hybrid.palette[servo.mode].visible(q)
    assert modes[-2:] == [1, 0] and len(modes) <= 3
    assert np.linalg.norm(q - hybrid.goal) < 1e-3 and np.linalg.norm(qdot) < 1e-3


def test_the_c_rules_give_edge_controllers_gain_and_inertia_for_any_goal(tmp_path, camera, edge, c_build):
    """nav_servo_inertia and nav_servo_gain, called by a C user with a goal, k, metric and frame rate of their
    own, write EdgeController's inertia and (first-order) sampled gain for that problem bit for bit; a bad
    parameter is named by its code and writes nothing."""
    cases = [((0.0, 0.0, 3.0), 6.0, "image", 30.0), ((0.0, 0.0, 3.0), 6.0, "image", 2.0),
             ((0.2, -0.5, 2.5), 6.0, "image", 30.0), ((-0.4, 1.0, 5.0), 4.0, "image", 1.0),
             ((0.3, 0.2, 2.0), 5.5, "identity", 1000.0), ((0.1, -1.2, 6.0), 4.0, "identity", 30.0)]
    program = tmp_path / "rules.c"
    program.write_text(r"""#include <stdio.h>
#include <stdlib.h>
#include "servo.h"
int main(int argc, char **argv) {
    nav_servo_params p = {.focal_length = 1.0, .half_angle = M_PI / 4, .features = {-0.5, 0, 0.5},
                          .blowup = "rational"};
    for (int i = 1; i + 5 < argc; i += 6) {
        for (int j = 0; j < 3; ++j) p.goal[j] = strtod(argv[i + j], NULL);
        p.k = strtod(argv[i + 3], NULL);
        p.metric = atoi(argv[i + 4]);
        p.rate = strtod(argv[i + 5], NULL);
        double m = -1, g = -1;
        int e1 = nav_servo_inertia(&p, &m);
        p.inertia = m;
        int e2 = nav_servo_gain(&p, &g);
        printf("%d %d %a %a\n", e1, e2, m, g);
    }
    return 0;
}
""")
    exe = build_c(program, c_build, tmp_path / "rules")
    metrics = nv.controller.METRICS
    bad = [((0.0, 0.0, -3.0), 6.0, "image", 30.0), ((0.0, 0.0, 3.0), 3.5, "image", 30.0),
           ((0.0, 0.0, 3.0), 6.0, "image", 0.0)]
    args = [str(v) for goal, k, metric, rate in cases + bad for v in (*goal, k, metrics.index(metric), rate)]
    lines = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=60).stdout.splitlines()
    assert len(lines) == len(cases) + len(bad)
    for (goal, k, metric, rate), line in zip(cases, lines, strict=False):
        ctrl = nv.EdgeController(camera, edge, goal=goal, k=k, metric=metric)
        e1, e2, m, g = line.split()
        assert (e1, e2, float.fromhex(m), float.fromhex(g)) == ("0", "0", ctrl.inertia, ctrl.sampled_gain(rate)), \
            (goal, k, metric, rate)
    assert nv.EdgeController(camera, edge).sampled_gain(2.0) < nv.EdgeController(camera, edge).gain   # capped
    assert lines[-3].split()[:2] == ["-12", "-12"] and float.fromhex(lines[-3].split()[2]) == -1   # NAV_SERVO_E_GOAL
    assert lines[-2].split()[:2] == ["-13", "-13"] and float.fromhex(lines[-2].split()[3]) == -1   # NAV_SERVO_E_K
    assert lines[-1].split()[:2] == ["0", "-17"] and float.fromhex(lines[-1].split()[3]) == -1     # NAV_SERVO_E_RATE


@pytest.mark.slow
def test_no_substeps_value_switches_the_certificate_off(ctrl_image, tmp_path, c_build):
    """substeps beyond an int (2^31) skipped every check, so any command was certified: every layer
    now refuses substeps outside 1..MAX_SUBSTEPS (Options, ImageServo, the C servo's nav_servo_init),
    and at the most allowed a 1 Hz held command still keeps every checked pose in V with phi not up."""
    most = nv.options.MAX_SUBSTEPS
    for bad in (0, most + 1, 2**31, 2**31 - 1, 2**62):
        with pytest.raises(ValueError, match="substeps"):
            nv.options.Options(substeps=bad)
        with pytest.raises(ValueError, match="substeps"):
            nv.simulate(ctrl_image, (0.2, 0.5, 3.5), rate=1.0, substeps=bad)
    program = tmp_path / "init.c"
    program.write_text(r"""#include <stdio.h>
#include "servo.h"
int main(void) {
    nav_servo_params p = {1.0, 0.785398, {0, 0, 0}, {-0.5, 0, 0.5}, {0, 0, 0}, {0, 0, 3}, 6.0, "rational",
                          NAV_LAW_NF, NAV_METRIC_IMAGE, 0.5, 0.002, 2.0, 0, NAV_PLANT_FIRST_ORDER, 30.0, 0,
                          NAV_ESTIMATOR_FRAME, 0.0, 0};
    static nav_servo s;
    int n[] = {0, 1, NAV_MAX_SUBSTEPS, NAV_MAX_SUBSTEPS + 1, 2147483647};
    for (int i = 0; i < 5; ++i) { p.substeps = n[i]; printf("%d\n", nav_servo_init(&s, &p)); }
    return 0;
}
""")
    exe = build_c(program, c_build, tmp_path / "init")
    codes = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60).stdout.split()
    assert codes[1] == codes[2] == "0" and codes[0] == codes[3] == codes[4] != "0", codes
    servo = nv.ImageServo(ctrl_image, 1.0, substeps=most)
    q = visible_states(ctrl_image, 40, seed=4)
    for q0 in q:
        servo.reset()
        u = servo.step(nv.sense(ctrl_image.camera, ctrl_image.edge, q0), 0.0)
        if servo.status != "ok":
            continue
        path = q0 + np.outer(np.linspace(0, 1, 257)[1:], u)   # the first-order hold is a straight line
        phi = ctrl_image.phi(path)
        assert np.all(ctrl_image.visible(path)) and np.all(phi <= ctrl_image.phi(q0) + 1e-12), q0


def test_a_copied_servo_is_independent(ctrl_image, camera, edge):
    """copy.copy(servo) shared the C state: stepping the copy moved the original's frames and refused
    the original's next frame.  Now a copy (shallow or deep) is an independent servo in the same state."""
    import copy

    z1, z2 = (nv.sense(camera, edge, np.array(q)) for q in ((0.2, 0.5, 3.5), (0.2, 0.45, 3.4)))
    for copier in (copy.copy, copy.deepcopy):
        servo, twin, twin2 = (nv.ImageServo(ctrl_image, 30.0) for _ in range(3))
        for s in (servo, twin, twin2):
            s.step(z1, 0.0)
        other = copier(servo)
        assert np.array_equal(other.step(z2, 1.0), twin.step(z2, 1.0)) and other.frames == 2
        assert servo.frames == 1
        assert np.array_equal(servo.step(z2, 0.5), twin2.step(z2, 0.5)) and servo.frames == 2


def test_a_polygon_servo_refusing_a_frame_changes_nothing_and_threads_take_turns():
    """A frame the C polygon servo refuses after some edge servos have stepped (here edge 2's image is
    not finite, which the Python layer would have caught first) leaves every edge servo as it was, and
    4 threads stepping one servo end with it at the same frame count, one step each (before: 5754,
    5667 and 5614 of 12000)."""
    import threading

    from navservo.demo import demo_problem

    hybrid, q0 = demo_problem()
    servo, fresh = nv.ImageServo(hybrid, 30.0), nv.ImageServo(hybrid, 30.0)
    frames = _detections(hybrid, q0)
    servo.step(frames, 0.0), fresh.step(frames, 0.0)
    bad = [np.array([-0.1, 0.0, 0.1]), np.array([-0.1, 0.0, 0.1]), np.array([0.1, np.nan, 0.3])]
    u = np.full(3, 7.0)
    assert servo._servo.step(bad, 1 / 30, None, u) == -1 and u.tolist() == [7.0, 7.0, 7.0]
    assert servo.frames == 1 and servo.mode == fresh.mode
    assert np.array_equal(servo.step(frames, 1 / 30), fresh.step(frames, 1 / 30))
    assert np.array_equal(servo.pose, fresh.pose) and servo.status == fresh.status
    clock = iter(np.arange(1, 12001) / 30 + 1.0)
    lock, refused = threading.Lock(), []

    def run():
        for _ in range(3000):
            with lock:
                t = next(clock)
            try:
                servo.step(frames, t)
            except ValueError:      # a later timestamp got there first: refused, changing nothing
                refused.append(t)

    threads = [threading.Thread(target=run) for _ in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert servo.frames == 2 + 12000 - len(refused), (servo.frames, len(refused))


def test_the_image_servo_runs_polygons_up_to_the_c_servos_size():
    """The C polygon servo holds NAV_POLYGON_MAX_EDGES edge servos without allocating: a polygon of that
    many edges servos, one more is refused by name before any work."""
    most = nv.image_servo.POLYGON_MAX_EDGES
    assert most == 16
    for n in (most, most + 1):
        a = 2 * np.pi * np.arange(n) / n
        poly = nv.Polygon(np.column_stack([np.cos(a), np.sin(a)]))
        hybrid = nv.HybridController(nv.Camera(), poly, goal=poly.facing_pose(0, 4.0))
        if n > most:
            with pytest.raises(ValueError, match=f"controller: .* at most {most} edges .*got {n}"):
                nv.ImageServo(hybrid, 30.0)
            continue
        servo = nv.ImageServo(hybrid, 30.0)
        q = poly.facing_pose(0, 4.5)
        u = servo.step(_detections(hybrid, q), 0.0)
        assert servo.status == "ok" and servo.mode == 0 and np.all(np.isfinite(u)) and np.any(u != 0)


def test_the_compiled_servo_refuses_what_it_does_not_serve_on_the_unicycle(ctrl_image):
    """nav_servo_setup (what Python's servo calls) refuses the second-order base and a law that does not drive
    the unicycle, as nav_servo_init does, and serves the unicycle's nf law."""
    from navservo import _ext, compare

    loop = compare.make_loop(ctrl_image, "nf", "first-order")
    options = dict(loop.servo, plant="unicycle", hold=1 / 30)
    for bad in (dict(plant="unicycle-second-order"), dict(law="pbvs")):
        with pytest.raises(ValueError, match="ImageServo: law, metric, plant: .*does not drive the plant"):
            _ext.ImageServo(loop.function, dict(options, **bad), loop.model, loop.goal, loop.zstar, loop.qstar)
    _ext.ImageServo(loop.function, options, loop.model, loop.goal, loop.zstar, loop.qstar)


@pytest.mark.parametrize("args, view, mount, start", [
    ((), "onboard", (0.0, 0.0, 0.0), (0.1, 0.3, 4.0)),
    (("--law", "nf-down"), "onboard", (0.0, 0.0, 0.0), (0.1, 0.3, 4.0)),
    (("--camera", "fixed", "--mount", "0.1", "0.0", "-0.2", "--start", "0.2", "0.5", "3.5"), "fixed", (0.1, 0.0, -0.2),
     (0.2, 0.5, 3.5)),
    (("--mount", "-0.05", "0.02", "-0.1", "--start", "-0.3", "-0.6", "2.5", "--rate", "10"), "onboard",
     (-0.05, 0.02, -0.1), (-0.3, -0.6, 2.5))])
def test_the_c_unicycle_example_agrees_with_python_bit_for_bit(unicycle_example, args, view, mount, start):
    """examples/unicycle_example.c and Python's ImageServo(ctrl, rate, plant="unicycle") driving the same
    simulated base (navservo.unicycle.hold, the exact arc of each held (v, omega)) send the same commands,
    statuses and modes, bit for bit; the edge stays in view, phi never rises over a frame held down, nor above the
    level across set out from (at most 0.7); the hybrid (nf) goes across and reaches the goal, the projected
    gradient alone (nf-down) stops short of it, as the example's summary says."""
    run = subprocess.run([str(unicycle_example), "--exact", "--frames", "600", *args], capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 0, run.stdout[-500:] + run.stderr
    header, *frames, summary = run.stdout.strip().splitlines()
    assert header == "frame t z1 z2 z3 v omega status mode" and len(frames) == 600
    rate = float(args[args.index("--rate") + 1]) if "--rate" in args else 30.0
    law = args[args.index("--law") + 1] if "--law" in args else "nf"
    ctrl = nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0))
    servo = nv.ImageServo(ctrl, rate, plant="unicycle", camera=view, mount=mount, law=law)
    q, T, level, modes = np.array(start), 1.0 / rate, None, set()
    for line in frames:
        k, _, *numbers, status, mode = line.split()
        z = nv.sense(ctrl.camera, ctrl.edge, q)
        assert z.tolist() == [float.fromhex(v) for v in numbers[:3]], f"frame {k}"
        assert servo.law_mode == mode, f"frame {k}"
        u = servo.step(z, int(k) * T)
        assert u.tolist() == [float.fromhex(v) for v in numbers[3:]] and servo.status == status, f"frame {k}"
        phi = ctrl.phi(q)
        level = None if mode == "down" else min(phi, 0.7) if level is None else level
        q = nv.unicycle.hold(q, u, T, camera=view, mount=mount)
        assert ctrl.visible(q) and ctrl.phi(q) <= (phi if level is None else max(phi, level)) + 1e-15, f"frame {k}"
        modes.add(mode)
    error = np.linalg.norm(q - ctrl.goal)
    assert summary.endswith("not converged" if error > 1e-3 else ": converged")
    assert (modes, error <= 1e-3) == (({"down", "across"}, True) if law == "nf" else ({"down"}, False))
    assert np.allclose([float(v) for v in summary.split("q = (")[1].split(")")[0].split(", ")], q, atol=1e-9)


def test_the_unicycle_servo_refuses_what_it_does_not_serve(ctrl_image, tmp_path, c_build):
    """The image servo runs the laws that drive the kinematic unicycle and names what it refuses: another law
    (and the unicycle's polar law on a fully actuated plant), the unicycle's camera or mount on a fully actuated
    plant, a mount not finite, an unknown camera, the second-order base (Python), and the same in C
    (NAV_SERVO_E_LAW, NAV_SERVO_E_PLANT)."""
    for kwargs, message in ((dict(plant="unicycle", law="pbvs"), "law: 'pbvs' does not drive the unicycle plant"),
                            (dict(law="polar"), "law: 'polar' does not drive the first-order plant"),
                            (dict(camera="fixed"), "camera: applies to the unicycle only"),
                            (dict(plant="second-order", mount=(0.1, 0.0, 0.0)), "mount: applies to the unicycle only"),
                            (dict(plant="unicycle", mount=(0.0, np.nan, 0.0)), "mount: must be finite"),
                            (dict(plant="unicycle", camera="roof"), "camera: must be one of onboard, fixed"),
                            (dict(plant="unicycle", qdot=1), "unexpected keyword")):
        with pytest.raises((ValueError, TypeError), match=message):
            nv.ImageServo(ctrl_image, 30.0, **kwargs)
    servo = nv.ImageServo(ctrl_image, 30.0, plant="unicycle")
    with pytest.raises(ValueError, match="qdot: only the second-order plant takes a velocity"):
        servo.step(nv.sense(ctrl_image.camera, ctrl_image.edge, (0.1, 0.3, 4.0)), 0.0, qdot=(0.0, 0.0, 0.0))
    assert servo.step(nv.sense(ctrl_image.camera, ctrl_image.edge, (0.1, 0.3, 4.0)), 0.0).shape == (2,)
    program = tmp_path / "unicycle_init.c"
    program.write_text(r"""#include <stdio.h>
#include "servo.h"
int main(void) {
    nav_servo_params p = {.focal_length = 1.0, .half_angle = 0.785398, .features = {-0.5, 0, 0.5}, .goal = {0, 0, 3},
                          .k = 6.0, .blowup = "rational", .law = NAV_LAW_NF, .metric = NAV_METRIC_IMAGE, .gain = 0.5,
                          .inertia = 0.002, .plant = NAV_PLANT_UNICYCLE, .rate = 30.0, .substeps = 8};
    static nav_servo s;
    printf("%d", nav_servo_init(&s, &p));
    p.law = NAV_LAW_PBVS;
    printf(" %d", nav_servo_init(&s, &p));
    p.law = NAV_LAW_NF, p.camera = (nav_view_kind)7;
    printf(" %d", nav_servo_init(&s, &p));
    p.camera = NAV_VIEW_FIXED, p.mount[1] = 0.0 / 0.0;
    printf(" %d", nav_servo_init(&s, &p));
    p.mount[1] = 0.1, p.plant = NAV_PLANT_UNICYCLE_SECOND_ORDER;
    printf(" %d\n", nav_servo_init(&s, &p));
    return 0;
}
""")
    exe = build_c(program, c_build, tmp_path / "unicycle_init")
    codes = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60).stdout.split()
    assert codes == ["0", "-15", "-21", "-21", "-15"], codes


def _polar_by_hand(q, goal, mount=(0.0, 0.0, 0.0)):
    """The polar law (Corke's driving to a pose, gains registry.POLAR_GAINS) computed here from the base's
    posture: the goal's frame with X forward, Y to the left."""
    k_rho, k_alpha, k_beta = nv.registry.POLAR_GAINS
    psi, b, a = nv.unicycle.posture(q, goal, mount=mount)[0]
    x, y = a, -b
    wrap = lambda angle: (angle + np.pi) % (2 * np.pi) - np.pi     # noqa: E731
    alpha, v = wrap(np.arctan2(-y, -x) - psi), k_rho * np.hypot(x, y)
    if abs(alpha) > np.pi / 2:            # the goal behind: drive backward, base and goal heading turned around
        v, alpha = -v, wrap(np.arctan2(-y, -x) - psi - np.pi)
    return np.array([v, k_alpha * alpha + k_beta * wrap(-psi - alpha)])


@pytest.mark.parametrize("ahead", [0.5, -0.5])
def test_the_polar_law_drives_straight_to_a_goal_on_its_line_of_travel(ctrl_image, ahead):
    """A base on its goal pose's line, heading as at the goal, `ahead` past it (the goal behind) or short of it:
    the polar law drives straight back or forward, (v, omega) = (-k_rho ahead, 0); reversing, its heading is
    not turned around (it once commanded omega = -k_beta pi there)."""
    servo = nv.ImageServo(ctrl_image, 30.0, plant="unicycle", law="polar")
    q = ctrl_image.goal - (0.0, 0.0, ahead)            # the camera on board at the axle, forward along +y
    u = servo.step(nv.sense(ctrl_image.camera, ctrl_image.edge, q), 0.0)
    np.testing.assert_allclose(u, (-nv.registry.POLAR_GAINS[0] * ahead, 0.0), atol=1e-9)


def test_the_polar_baseline_is_the_posture_law_computed_by_hand(ctrl_image):
    """The servo's polar law on the unicycle, from a frame of an exact model, commands what the polar-coordinates
    posture law computes from the base's posture (forward where the goal is ahead, reversing where it is behind),
    and the IBVS baseline the least-squares (v, omega) of L B against the image error."""
    mount = (0.05, 0.02, -0.1)
    starts = [*visible_states(ctrl_image, 12, seed=3), (0.1, 0.2, 2.0), (-0.2, 0.3, 1.5)]   # the last: goal behind
    servo = nv.ImageServo(ctrl_image, 30.0, plant="unicycle", law="polar", mount=mount)
    ibvs = nv.ImageServo(ctrl_image, 30.0, plant="unicycle", law="ibvs-current", mount=mount)
    signs = set()
    for q in starts:
        servo.reset(), ibvs.reset()
        z = nv.sense(ctrl_image.camera, ctrl_image.edge, q)
        u = servo.step(z, 0.0)
        np.testing.assert_allclose(u, _polar_by_hand(q, ctrl_image.goal, mount), rtol=1e-9, atol=1e-12)
        signs.add(np.sign(u[0]))
        M = ctrl_image.image_space(q).L[0] @ nv.unicycle.field(q, mount=mount)
        expected = -np.linalg.lstsq(M, z - ctrl_image.goal_image, rcond=None)[0]
        np.testing.assert_allclose(ibvs.step(z, 0.0), expected, rtol=1e-8, atol=1e-12)
    assert signs == {-1.0, 1.0}                       # both branches of the law were checked

@pytest.mark.parametrize("delay", [0, 4])
def test_a_polygons_unicycle_servo_predicts_the_pose_of_an_edge_it_has_not_seen(delay):
    """The demo's triangle on the unicycle (camera onboard at a mount off the axle), exact model, frames delay
    periods old: from a start where only edge 2 is in view the servo switches to the goal edge 0, and its pose
    is the true pose at every frame.  Was off by 0.7 at the switch with delay 4: an edge not yet seen brought
    its first frame to the present along arcs taken from the pose (0, 0, 0), the unicycle's arc depending on
    the pose (the planar body's displacement does not)."""
    from navservo.demo import demo_problem

    hybrid, _ = demo_problem()
    mount = (0.5, 0.3, -1.0)
    servo = nv.ImageServo(hybrid, 30.0, plant="unicycle", delay=delay, mount=mount)
    q, T = np.array([2.0813, -1.9330, 4.1347]), 1 / 30
    assert [z is not None for z in _detections(hybrid, q)] == [False, False, True]
    seen, modes = [q], set()
    for k in range(120):
        u = servo.step(_detections(hybrid, seen[max(0, k - delay)]), k * T)
        assert servo.status == "ok" and np.abs(servo.pose - q).max() <= 1e-9, f"frame {k}"
        modes.add(servo.mode)
        q = nv.unicycle.hold(q, u, T, mount=mount)
        seen.append(q)
    assert modes == {0, 2}


@pytest.mark.parametrize("delay", [0, 2])
def test_the_unicycles_filter_carries_its_covariance_along_the_arcs(ctrl_image, delay):
    """The filter on the unicycle (camera onboard off the axle, noise 0.003, frames delay periods old) tracks the
    pose as on the planar body: median error under 0.03 after the first frames, and a normalised error e^T P^-1 e
    of median under 3 (its three degrees of freedom).  Was 0.9 to 1.6 in median error: the base's turn
    turns the body's position in the camera frame, and the covariance was left unturned (predict, and the frame
    moved back for the update)."""
    mount, T = (0.3, 0.2, -0.5), 1 / 30
    for i, start in enumerate(((-0.8244, -1.5987, 6.9947), (-1.393, 0.1191, 3.7563))):
        rng = np.random.default_rng(i + 1)
        servo = nv.ImageServo(ctrl_image, 30.0, plant="unicycle", mount=mount, delay=delay, noise=0.003)
        q = np.array(start)
        seen, errors, nees = [q], [], []
        for k in range(300):
            u = servo.step(nv.sense(ctrl_image.camera, ctrl_image.edge, seen[max(0, k - delay)])
                           + rng.normal(0, 0.003, 3), k * T)
            if k >= 30:
                e = servo.pose - q
                errors.append(np.abs(e).max())
                nees.append(e @ np.linalg.solve(servo.covariance, e))
            q = nv.unicycle.hold(q, u, T, mount=mount)
            assert ctrl_image.visible(q), (start, k)
            seen.append(q)
        assert np.median(errors) < 0.03 and np.median(nees) < 3, (start, np.median(errors), np.median(nees))


# ---- the SE(3) image servo -----------------------------------------------------------------------------------

def _se3_controller():
    camera, target, goal, _ = compare_se3.load_problem()
    return nv.SE3Controller(camera, target, goal)


def _read_se3_example(out: str):
    """(goal image, [(t, zeta or None, u, status, qdot or None)], last line) of se3_example --exact's output."""
    lines = out.splitlines()
    goal = np.array([float.fromhex(x) for x in lines[0].split()[1:]])
    assert lines[1].startswith("frame t zeta1")
    frames = []
    for line in lines[2:-1]:
        f = line.split()
        zeta = np.array([float.fromhex(x) for x in f[2:9]])
        qdot = np.array([float.fromhex(x) for x in f[16:22]]) if len(f) > 16 else None
        frames.append((float.fromhex(f[1]), None if np.isnan(zeta).all() else zeta,
                       np.array([float.fromhex(x) for x in f[9:15]]), f[15], qdot))
    return goal, frames, lines[-1]


@pytest.mark.parametrize("args, law, delay, noise", [
    ((), "nf", 0, 0.0), (("--delay", "2", "--law", "pbvs"), "pbvs", 2, 0.0),
    (("--noise", "0.003", "--seed", "4", "--delay", "1"), "nf", 1, 0.003),
    (("--law", "ibvs-mean"), "ibvs-mean", 0, 0.0), (("--plant", "second-order"), "nf", 0, 0.0),
    (("--plant", "second-order", "--delay", "1", "--noise", "0.003", "--seed", "2"), "nf", 1, 0.003)])
def test_the_c_se3_example_converges_and_agrees_with_python_bit_for_bit(c_build, args, law, delay, noise):
    run = subprocess.run([c_build / "se3_example", "--exact", *args], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-500:] + run.stderr
    goal, frames, last = _read_se3_example(run.stdout)
    assert last.startswith("converged after")
    if "second-order" in args:
        servo = nv.ImageServo(_se3_controller(), 30.0, delay=delay, noise=noise, plant="second-order",
                              goal_image=goal)
    else:
        servo = nv.ImageServo(_se3_controller(), 30.0, delay=delay, noise=noise, law=law, vmax=1.0, wmax=1.0,
                              goal_image=goal)
    assert servo.estimator == ("ekf" if noise else "frame")
    for t, zeta, u, status, qdot in frames:
        mine = servo.step(zeta, t, qdot)
        assert servo.status == status
        np.testing.assert_array_equal(mine, u)


def test_the_c_se3_example_converges_from_the_goal_turned_half_a_turn(c_build):
    run = subprocess.run([c_build / "se3_example", "--start", "0.05", "0.02", "1.0", "0", "0.2", "3.0"],
                         capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.splitlines()[-1].startswith("converged after"), run.stdout[-300:]
    for bad, word in ((["--law", "ibvs"], "--law"), (["--delay", "99"], "--delay"), (["--rate", "0"], "rate"),
                      (["--start", "0", "0", "-1", "0", "0", "0"], "--start")):
        run = subprocess.run([c_build / "se3_example", *bad], capture_output=True, text=True)
        assert run.returncode == 2 and word in run.stderr, (bad, run.stderr)


def test_the_se3_servo_s_statuses_and_refusals():
    ctrl = _se3_controller()
    servo = nv.ImageServo(ctrl, 30.0)
    assert isinstance(servo, nv.image_servo.SE3ImageServo)
    np.testing.assert_array_equal(servo.step(None, 0.0), np.zeros(6))
    assert servo.status == "waiting" and servo.pose is None
    H = se3.random_starts(ctrl, 1, np.random.default_rng(3))[0]
    u = servo.step(nv.sense(ctrl.camera, ctrl.target, H), 1 / 30)
    assert servo.status == "ok" and np.allclose(servo.pose, H, atol=1e-9)
    moved = se3.homogeneous(np.r_[(se3.rotation(u[3:] / 30) @ H[:3, :3]).ravel(), H[:3, 3] + u[:3] / 30][None])[0]
    assert ctrl.phi(moved) <= ctrl.phi(H)                # certified: phi does not rise over the period
    servo.step(None, 2 / 30)
    assert servo.status == "predicted"
    before = servo.frames
    for call, parameter in ((lambda: servo.step(np.zeros(5), 1.0), "zeta"),
                            (lambda: servo.step(np.full(7, np.nan), 1.0), "zeta"),
                            (lambda: servo.step(None, 2 / 30), "t"),
                            (lambda: servo.step(["a"] * 7, 1.0), "zeta"),
                            (lambda: nv.ImageServo(ctrl, 30.0, plant="unicycle"), "plant"),
                            (lambda: nv.ImageServo(ctrl, 30.0, plant="second-order", law="pbvs"), "law"),
                            (lambda: nv.ImageServo(ctrl, 30.0, plant="second-order", vmax=1.0), "vmax"),
                            (lambda: nv.ImageServo(ctrl, 30.0, plant="second-order", damping=0.0), "damping"),
                            (lambda: nv.ImageServo(ctrl, 30.0, damping=2.0), "damping"),
                            (lambda: servo.step(None, 1.0, np.zeros(6)), "qdot"),
                            (lambda: nv.ImageServo(ctrl, 30.0, law="ibvs"), "law"),
                            (lambda: nv.ImageServo(ctrl, 30.0, estimator="ekf"), "noise"),
                            (lambda: nv.ImageServo(ctrl, 30.0, delay=99), "delay"),
                            (lambda: nv.ImageServo(ctrl, 30.0, wmax=-1), "wmax"),
                            (lambda: nv.ImageServo(ctrl, 0.0), "rate"),
                            (lambda: nv.ImageServo(ctrl, 30.0, goal_image=np.zeros(7)), "goal_image")):
        with pytest.raises(nv.ParameterError) as err:
            call()
        assert err.value.parameter == parameter
    assert servo.frames == before                        # a refused frame changes nothing
    servo.reset()
    assert servo.frames == 0 and servo.pose is None


def test_the_se3_filter_forgets_an_estimate_left_unfed_and_reads_again():
    """Frames missed for long (minutes at 30 Hz): the filter's covariance grows past NAV_SE3_FORGET, the estimate
    is forgotten (waiting), and the next frame is read again (before: NaN, and 'predicted' forever)."""
    ctrl = _se3_controller()
    servo = nv.ImageServo(ctrl, 30.0, noise=0.003)
    zeta = nv.sense(ctrl.camera, ctrl.target, ctrl.goal)
    servo.step(zeta, 0.0)
    statuses = {servo.step(None, (k + 1) / 30) is not None and servo.status for k in range(8000)}
    assert statuses == {"predicted", "waiting"} and servo.status == "waiting"
    servo.step(zeta, 8001 / 30)
    assert servo.status == "ok" and np.allclose(servo.pose, ctrl.goal, atol=1e-9)
    with pytest.raises(nv.ParameterError) as err:
        nv.ImageServo(ctrl, 1e-320)                      # its period overflows
    assert err.value.parameter == "rate"


def _held_rate(H: np.ndarray, twist: np.ndarray, tau: np.ndarray, T: float, steps: int = 20):
    """The plant (v, w)' = tau held for T from (H, twist), integrated here (RK4 on R' = [w]x R; p and the twist
    exact): independent of the servo's Magnus expansion."""
    R, w, h = H[:3, :3].copy(), twist[3:].copy(), T / steps
    for _ in range(steps):
        mid, end = w + tau[3:] * h / 2, w + tau[3:] * h
        k1 = se3._skew(w) @ R
        k2 = se3._skew(mid) @ (R + h / 2 * k1)
        k3 = se3._skew(mid) @ (R + h / 2 * k2)
        k4 = se3._skew(end) @ (R + h * k3)
        R, w = R + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), end
    U, _, Vt = np.linalg.svd(R)
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = U @ Vt, H[:3, 3] + twist[:3] * T + tau[:3] * T * T / 2
    return out, np.r_[twist[:3] + tau[:3] * T, w]


@pytest.mark.parametrize("seed, delay", [(3, 0), (5, 2)])
def test_the_second_order_se3_servo_converges_its_energy_never_rising(seed, delay):
    """Frames at 30 Hz (delay frames late), the twist's rate held a period on the plant (v, w)' = tau: the body stays
    in V at every frame, the law's energy (SE3Controller.energy, at the true state) never rises, and the pose and
    the twist come within 1e-3 of the goal at rest."""
    ctrl = _se3_controller()
    servo = nv.ImageServo(ctrl, 30.0, plant="second-order", delay=delay)
    H, twist, T = se3.random_starts(ctrl, 1, np.random.default_rng(seed))[0], np.zeros(6), 1 / 30
    frames = [nv.sense(ctrl.camera, ctrl.target, H)] * (delay + 1)
    energy = [ctrl.energy(H, twist)]
    for k in range(30 * 90):
        tau = servo.step(frames[-1 - delay], k * T, twist)
        assert servo.status == "ok"
        assert np.abs(servo.pose - H).max() < 1e-5           # the late frame brought to the present
        H, twist = _held_rate(H, twist, tau, T)
        assert ctrl.visible(H)
        frames.append(nv.sense(ctrl.camera, ctrl.target, H))
        energy.append(ctrl.energy(H, twist))
        if ctrl.error(H) < 1e-3 and max(np.abs(twist[3:]).max(), np.abs(twist[:3]).max() / ctrl.target.radius) < 1e-3:
            break
    else:
        pytest.fail(f"not at the goal after 90 s: error {ctrl.error(H):.3g}")
    if delay == 0:
        assert np.max(np.diff(energy)) <= 1e-12 * energy[0]


def test_the_second_order_se3_servo_brakes_where_it_has_no_law():
    """Waiting for a first frame, and with the estimate outside V, the command is the stop -twist / period, not zero
    (which would coast); the second-order servo needs the twist."""
    ctrl = _se3_controller()
    servo = nv.ImageServo(ctrl, 30.0, plant="second-order")
    twist = np.array([0.1, 0.0, -0.05, 0.0, 0.2, 0.0])
    np.testing.assert_allclose(servo.step(None, 0.0, twist), -30 * twist, rtol=1e-15)
    assert servo.status == "waiting" and servo.damping == ctrl.critical_damping
    with pytest.raises(nv.ParameterError) as err:
        servo.step(None, 1.0)
    assert err.value.parameter == "qdot"
    fast = np.array([3.0, 0.0, 0.0, 0.0, 0.0, 0.0])        # frames stop: the pose predicted along it leaves V
    servo.reset()
    servo.step(nv.sense(ctrl.camera, ctrl.target, ctrl.goal), 0.0, fast)
    for k in range(1, 60):
        u = servo.step(None, k / 30, fast)
        if servo.status == "uncertain":
            break
    assert servo.status == "uncertain"
    np.testing.assert_allclose(u, -30 * fast, rtol=1e-15)


def test_the_second_order_se3_servo_keeps_the_view_under_noise_through_its_filter():
    """Frames with noise 0.003 (f sigma on s and m, sigma on beta and the tangent's angle), the pose filter predicted
    along each period's mean twist: the body never leaves V, and after 60 s it rests within the noise's reach of the
    goal (the first-order servo in the same loop rests 0.04-0.06 off: the pose a noisy frame fixes)."""
    ctrl = _se3_controller()
    rng, f, sigma, T = np.random.default_rng(0), ctrl.camera.focal_length, 0.003, 1 / 30
    for _ in range(3):
        servo = nv.ImageServo(ctrl, 30.0, plant="second-order", noise=sigma)
        assert servo.estimator == "ekf"
        H, twist, late = se3.random_starts(ctrl, 1, rng)[0], np.zeros(6), []
        for k in range(30 * 60):
            zeta = nv.sense(ctrl.camera, ctrl.target, H).copy()
            zeta[[0, 1, 3, 4]] += f * sigma * rng.normal(size=4)
            zeta[2] += sigma * rng.normal()
            angle = np.arctan2(zeta[6], zeta[5]) + sigma * rng.normal()
            zeta[5:] = np.cos(angle), np.sin(angle)
            H, twist = _held_rate(H, twist, servo.step(zeta, k * T, twist), T)
            assert ctrl.visible(H)
            if k >= 30 * 55:
                late.append(ctrl.error(H))
        assert np.median(late) < 0.15, np.median(late)
