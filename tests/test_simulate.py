"""Closed loop: convergence from V, invariance of V, energy, sampled control, files, bad inputs."""


import numpy as np
import pytest

import navservo as nv
from navservo.options import Options


def _assert_in_view_and_descending(ctrl, tr):
    assert ctrl.visible(tr.q).all()
    assert np.all(np.isfinite(tr.phi)) and np.all(tr.one_minus_phi > 0)
    if tr.plant == "first-order":
        # phi never increases: judged with 1 - phi where phi is near 1
        near_one = tr.phi[:-1] >= 0.5
        assert np.all(np.diff(tr.one_minus_phi)[near_one] >= 0)
        assert np.all(np.diff(tr.phi)[~near_one] <= 0)


def test_smoke_gradient_flow_reaches_goal_from_200_starts(ctrl):
    """The orbits of q' = -grad phi from 200 random states in V reach the goal.

    The barrier clock (field / (1 - phi)) traces the same orbits without crawling where
    |grad phi| < 1e-12; from starts away from that flat region the exact clock is checked too.
    """
    mc = nv.monte_carlo(ctrl, 200, seed=11, progress=False)
    assert mc.converged_fraction == 1.0, mc.summary()
    assert mc.errors.max() <= 1e-6
    for q0 in mc.starts[:10]:
        _assert_in_view_and_descending(ctrl, nv.simulate(ctrl, q0))
    for q0 in ((0.3, 1.0, 4.0), (-0.5, -1.0, 2.0), (0.8, 0.5, 5.0)):
        tr = nv.simulate(ctrl, q0, flow="exact")
        assert tr.converged and tr.final_error <= 1e-6
        _assert_in_view_and_descending(ctrl, tr)


def test_first_order_converges_from_2000_random_starts(ctrl):
    mc = nv.monte_carlo(ctrl, 2000, seed=12, progress=False)
    assert mc.converged_fraction == 1.0, mc.summary()
    assert mc.visibility_violations == 0
    assert mc.errors.max() <= 1e-6
    assert np.all(mc.min_one_minus_phi > 0)
    for i in mc.worst + list(range(20)):
        tr = nv.simulate(ctrl, mc.starts[i])
        assert tr.converged and tr.final_error <= 1e-6
        _assert_in_view_and_descending(ctrl, tr)


def test_second_order_converges_keeps_view_and_energy_never_increases(ctrl):
    mc = nv.monte_carlo(ctrl, 600, seed=13, plant="second-order", progress=False)
    assert mc.converged_fraction == 1.0, mc.summary()
    assert mc.visibility_violations == 0 and mc.errors.max() <= 1e-6
    flat = ctrl.one_minus_phi(mc.starts[:, :3]) < 1e-12
    assert flat.sum() >= 5  # starts where the plant is overdamped and crawls are among them
    for i in list(range(0, 600, 30)) + mc.worst + list(np.flatnonzero(flat)[:5]):
        s = mc.starts[i]
        tr = nv.simulate(ctrl, s[:3], qdot0=s[3:], damping=1.0)
        assert tr.converged and tr.final_error <= 1e-6
        assert ctrl.visible(tr.q).all()
        # E = phi + |qdot|^2/2 = 1 - (1 - phi) + |qdot|^2/2: compare without rounding phi to 1
        dE = -np.diff(tr.one_minus_phi) + 0.5 * np.diff(np.sum(tr.qdot**2, axis=1))
        assert np.all(dE <= 8 * np.finfo(float).eps)


def test_second_order_converges_from_a_moving_start(ctrl):
    tr = nv.simulate(ctrl, (0.2, 0.5, 3.5), qdot0=(0.2, -0.1, 0.1), damping=1.5)
    assert tr.converged and tr.final_error <= 1e-6
    assert tr.qdot.shape == tr.q.shape and np.linalg.norm(tr.qdot[-1]) <= 1e-6


def _near_faces(delta):
    return [(np.arccos(delta / 3.0), 0.0, 3.0), (-np.arccos(delta / 3.0), 0.0, 3.0),
            (0.0, 3.0 * (1 - delta) - 0.5, 3.0), (0.0, -(3.0 * (1 - delta) - 0.5), 3.0),
            (np.arccos(delta / 50.0), 0.0, 50.0)]


@pytest.mark.parametrize("q0", _near_faces(1e-6))
def test_starts_next_to_the_boundary_converge(ctrl, q0):
    tr = nv.simulate(ctrl, q0)
    assert tr.converged and tr.final_error <= 1e-6, tr.reason
    _assert_in_view_and_descending(ctrl, tr)


def test_start_at_goal_ends_at_once(ctrl):
    for q0 in (ctrl.goal, ctrl.goal + np.array([1e-9, 0, 0])):
        tr = nv.simulate(ctrl, q0)
        assert tr.converged and tr.steps == 0 and tr.final_error <= 1e-6


def test_sampled_control_safe_and_unsafe(ctrl):
    safe = nv.simulate(ctrl, (0.2, 0.8, 3.5), rate=30.0)
    assert safe.converged and safe.final_error <= 1e-6
    assert ctrl.visible(safe.q).all()
    unsafe = nv.simulate(ctrl, (0.2, 0.8, 3.5), rate=30.0, gain=200.0, safe_hold=False)
    assert unsafe.reason == "left view" and not unsafe.converged
    saturated = nv.simulate(ctrl, (0.2, 0.8, 3.5), rate=30.0, vmax=0.05)
    assert saturated.converged
    assert np.all(np.linalg.norm(saturated.u, axis=1) <= 0.05 * (1 + 1e-12))


def test_trajectory_files_round_trip(ctrl, tmp_path):
    for tr in (nv.simulate(ctrl, (0.2, 0.8, 3.5)), nv.simulate(ctrl, (0.2, 0.8, 3.5), qdot0=(0, 0.1, 0))):
        back = nv.Trajectory.load(tr.save(tmp_path / "t.npz"))
        for name in ("t", "q", "z", "phi", "u", "one_minus_phi"):
            assert np.array_equal(getattr(back, name), getattr(tr, name))
        assert (back.qdot is None) == (tr.qdot is None)
        if tr.qdot is not None:
            assert np.array_equal(back.qdot, tr.qdot)
        assert (back.converged, back.reason, back.final_error, back.plant, back.steps, back.options) == \
               (tr.converged, tr.reason, tr.final_error, tr.plant, tr.steps, tr.options)
        csv = tr.to_csv(tmp_path / "t.csv").read_text().splitlines()
        assert csv[0].startswith("t,theta,x,y") and len(csv) == len(tr.t) + 1


def test_monte_carlo_is_deterministic(ctrl):
    a = nv.monte_carlo(ctrl, 50, seed=3, progress=False)
    b = nv.monte_carlo(ctrl, 50, seed=3, progress=False, workers=1)
    assert np.array_equal(a.starts, b.starts) and np.array_equal(a.times, b.times)


@pytest.mark.parametrize("kwargs, match", [
    (dict(q0=(np.pi, 0, 3)), "q0: outside the visible set V: edge not facing"),
    (dict(q0=(0, np.nan, 3)), "q0: must be finite"),
    (dict(q0=(0, 0)), r"q0: expected shape \(3,\)"),
    (dict(damping=0.0), "damping: must be positive"),
    (dict(damping=-1.0), "damping: must be positive"),
    (dict(rate=0.0), "rate: must be positive"),
    (dict(rate=-30.0), "rate: must be positive"),
    (dict(rate=np.nan), "rate: must be finite"),
    (dict(qdot0=(0, np.inf, 0)), "qdot0: must be finite"),
    (dict(qdot0=(3.0, 0, 0)), "qdot0: energy"),
    (dict(flow="fast"), "flow: must be one of"),
    (dict(plant="third-order"), "plant: must be one of"),
    (dict(tol=0.0), "tol: must be positive"),
])
def test_bad_simulation_inputs(ctrl, kwargs, match):
    kwargs = {"q0": (0.1, 0.2, 3.0), **kwargs}
    with pytest.raises(ValueError, match=match):
        nv.simulate(ctrl, kwargs.pop("q0"), **kwargs)


def test_bad_monte_carlo_inputs(ctrl):
    with pytest.raises(ValueError, match="n: must be a whole number of at least 1"):
        nv.monte_carlo(ctrl, 0)
    with pytest.raises(TypeError, match="colour"):
        nv.monte_carlo(ctrl, 5, colour="red")
    with pytest.raises(ValueError, match="controller: expected"):
        nv.simulate("ctrl", (0, 0, 3))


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


def test_every_metric_and_plant_converges_in_view(camera, edge):
    for metric in ("identity", "image"):
        c = nv.EdgeController(camera, edge, metric=metric)
        for plant in ("first-order", "second-order"):
            mc = nv.monte_carlo(c, 300, seed=5, plant=plant, progress=False)
            assert mc.visibility_violations == 0, (metric, plant, mc.summary())
            # the second-order image law's explicit steps vanish at starts with 1 - phi below about 1e-20,
            # where its barrier is stiff (README, Metrics): one such start here ends at the step limit
            assert mc.converged_fraction >= (0.995 if (metric, plant) == ("image", "second-order") else 1.0), \
                (metric, plant, mc.summary())
