"""EdgeController and the geometry it is built on: the sizes of body it serves (geometry.SIZE_RANGE)."""

import numpy as np
import pytest

import navservo as nv
from navservo import config
from navservo.demo import TRIANGLE, demo_problem
from navservo.geometry import SIZE_RANGE, pose_error

LOW, HIGH = SIZE_RANGE


def test_the_size_range_is_wide_and_its_ends_stay_far_from_overflow():
    # 1e+-154: where 1 / span^2 of the image metric leaves double; c^-1 overflows from 1e70 with f = 1e30
    assert LOW == 1e-50 and HIGH == 1e50


def _edge_problem(s, camera):
    """An edge of span s seen head-on at three times its nearest distance, and a start off the goal."""
    d = 1.5 / np.tan(camera.half_angle)
    edge = nv.Edge((-0.5 * s, 0.0, 0.5 * s))
    return edge, np.array([0.0, 0.0, d * s]), np.array([0.05, 0.1 * d * np.tan(camera.half_angle) * s, 1.2 * d * s])


@pytest.mark.parametrize("camera", [nv.Camera(), nv.Camera(half_angle=1e-3), nv.Camera(focal_length=1e30)],
                         ids=["default", "narrow", "f=1e30"])
@pytest.mark.parametrize("s", [LOW, HIGH])
def test_an_edge_at_either_end_of_the_size_range_servos_as_at_size_1(s, camera):
    """Everything scales: phi, the gain and inertia rules, u (lengths times s), the simulated runs (the
    integrator's tolerances in body lengths: before, a body of 1e10 stalled under the narrow camera), c^-1
    and the image servo's first command."""
    edge1, goal1, q1 = _edge_problem(1.0, camera)
    edge, goal, q = _edge_problem(s, camera)
    one, c = nv.EdgeController(camera, edge1, goal=goal1), nv.EdgeController(camera, edge, goal=goal)
    lengths = np.array([1.0, s, s])
    assert c.gain == pytest.approx(one.gain, rel=1e-9) and c.inertia == pytest.approx(one.inertia, rel=1e-9)
    assert np.allclose(c.rates, one.rates, rtol=1e-9)
    p, omp, _ = c.evaluate(q)
    assert p == pytest.approx(one.phi(q1), rel=1e-9) and omp == pytest.approx(one.one_minus_phi(q1), rel=1e-9)
    assert np.allclose(c.u(q) / lengths, one.u(q1), rtol=1e-8, atol=1e-12)
    for plant in ("first-order", "second-order"):
        tr = nv.simulate(c, q, plant=plant)
        assert tr.converged and tr.final_error < 1e-6, (plant, tr.reason, tr.final_error)
        assert pose_error(tr.q[-1], goal, s) < 1e-5
    z = nv.sense(camera, edge, q)
    assert np.allclose(z, nv.sense(camera, edge1, q1), rtol=1e-12)
    assert pose_error(nv.pose_from_image(camera, edge, z), q, s) < 1e-9
    u_servo = nv.ImageServo(c, 30.0).step(z, 0.0) / lengths
    assert np.all(u_servo != 0) and np.allclose(u_servo, nv.ImageServo(one, 30.0).step(z, 0.0), rtol=1e-6)


def test_a_polygon_at_either_end_of_the_size_range_switches_as_at_size_1():
    base, q0 = demo_problem()
    V = np.asarray(TRIANGLE, dtype=float)
    spans = [e.features[2] - e.features[0] for e in base.polygon.edges]
    for s in (LOW / min(spans) * (1 + 1e-12), HIGH / max(spans) * (1 - 1e-12)):
        poly = nv.Polygon(V * s)
        hybrid = nv.HybridController(nv.Camera(), poly, goal=poly.facing_pose(0, 4.0 * s), goal_edge=0)
        for plant in ("first-order", "second-order"):
            here, there = nv.simulate(base, q0, plant=plant), nv.simulate(hybrid, q0 * [1, s, s], plant=plant)
            assert there.converged and here.converged, plant
            assert np.allclose(there.switch_times, here.switch_times, rtol=1e-3), plant


@pytest.mark.parametrize("s", [LOW * (1 - 1e-9), HIGH * (1 + 1e-9), 1e-200, 1e200, 1e-300])
def test_a_body_outside_the_size_range_is_refused_naming_the_parameter(s, camera):
    """Before: OverflowError from scale**-2 at 1e-200, LinAlgError at 1e200."""
    rng = r"must lie in \[1e-50, 1e\+50\] \(the sizes navservo serves, geometry.SIZE_RANGE\), got [0-9.e+-]+$"
    with pytest.raises(ValueError, match=rf"^features: the edge's size, its span pi3 - pi1, {rng}"):
        nv.EdgeController(camera, nv.Edge((-0.5 * s, 0.0, 0.5 * s)), goal=(0.0, 0.0, 3 * s))
    # a triangle whose edge 0 has the span s (its features at 1/4 and 3/4 of its length 2 s)
    vertices = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]]) * s
    with pytest.raises(ValueError, match=rf"^vertices: edge 0's size, its length times the spread of "
                                         rf"feature_fractions, {rng}"):
        nv.Polygon(vertices)
    with pytest.raises(config.ConfigError, match=rf"^body.features: features: the edge's size.*{rng}"):
        config.from_dict({"body": {"features": [-0.5 * s, 0.0, 0.5 * s]}, "goal": {"pose": [0.0, 0.0, 3 * s]}})
    with pytest.raises(config.ConfigError, match=rf"^body.polygon: vertices: edge 0's size.*{rng}"):
        config.from_dict({"body": {"polygon": vertices.tolist()}, "goal": {"facing_edge": 0, "distance": 4 * s}})


def test_a_small_polygon_is_not_mistaken_for_repeated_vertices():
    """Before: vertices 1e-13 apart were "the same point" whatever the polygon's size."""
    poly = nv.Polygon(np.asarray(TRIANGLE) * 1e-20)
    assert len(poly.edges) == 3 and poly.edges[0].features[2] - poly.edges[0].features[0] > LOW
    with pytest.raises(ValueError, match="vertex 0 and vertex 1 repeat the same point"):
        nv.Polygon([[0.0, 0.0], [1e-15, 0.0], [0.0, 1.0]])
