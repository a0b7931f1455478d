"""Sequential composition: polygons, the prepares graph, the supervisor, and every bad input."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings

import navservo as nv
from conftest import VALUES
from navservo import config

POLYGONS = {
    "triangle": [(0.0, 0.0), (1.0, 0.0), (0.5, 0.8)],
    "square": [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)],
    "hexagon": [(np.cos(a), np.sin(a)) for a in np.arange(6) * np.pi / 3],
    "pentagon": [(0.0, 0.0), (1.2, -0.1), (1.6, 0.7), (0.7, 1.3), (-0.3, 0.8)],
    "long thin quadrilateral": [(0.0, 0.0), (2.0, 0.0), (2.1, 0.3), (0.1, 0.25)],
}


def facing_goal(polygon, edge=0, distance=4.0):
    """The body pose at which `edge` faces the camera head-on, its middle feature on the axis."""
    th, x, y = polygon.edges[edge].frame
    theta = -th                                   # the edge frame's x-axis along the image line
    R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    origin = np.array([-polygon.edges[edge].features[1], distance])
    return np.array([theta, *(origin - R @ np.array([x, y]))])


@pytest.fixture(scope="module", params=list(POLYGONS))
def hybrid(request, camera):
    polygon = nv.Polygon(POLYGONS[request.param])
    return nv.HybridController(camera, polygon, goal=facing_goal(polygon), goal_edge=0)


def random_configurations(hybrid, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        Q = rng.uniform((-np.pi, -5.0, 0.2), (np.pi, 5.0, 9.0), size=(400, 3))
        out.extend(Q[np.any(np.isfinite(hybrid.margins(Q)), axis=1)])
    return np.array(out[:n])


def test_prepares_graph_is_a_tree_rooted_at_the_goal(hybrid):
    n = len(hybrid.polygon)
    graph = hybrid.prepares_graph()
    assert sorted(p.edge for p in graph) == sorted(set(range(n)) - {hybrid.goal_edge})
    for p in graph:
        assert abs(p.edge - p.prepares) % n in (1, n - 1)          # neighbours around the polygon
        assert hybrid.level[p.prepares] == p.level - 1               # one level nearer the goal
        # the subgoal lies in both domains, inside the next one by the relative margin
        assert hybrid.palette[p.edge].visible(p.subgoal)
        omp = hybrid.palette[p.prepares].one_minus_phi(p.subgoal)
        assert omp == p.margin and hybrid.thresholds[p.prepares] <= hybrid.margin * omp
        assert hybrid.thresholds[p.prepares] > 0
        assert np.array_equal(hybrid.subgoals[p.edge], p.subgoal)
        # its clearance, from the images of both edges: every gap at least that share of the image
        ze = hybrid.camera.image_edge
        for e in (p.edge, p.prepares):
            z = nv.sense(hybrid.camera, hybrid.polygon.edges[e], p.subgoal)
            gaps = np.array([z[0] + ze, z[1] - z[0], z[2] - z[1], ze - z[2]]) / (2 * ze)
            assert gaps.min() >= p.clearance * (1 - 1e-12)
        assert p.clearance > 0.002
    for e in range(n):                                               # every edge reaches the root
        seen = 0
        while e != hybrid.goal_edge:
            e = hybrid.parent[e]
            seen += 1
            assert seen <= n
    assert hybrid.level[hybrid.goal_edge] == 0


@pytest.mark.slow
def test_every_start_with_an_edge_in_view_reaches_the_goal(hybrid):
    starts = random_configurations(hybrid, 1000, seed=21)
    with ThreadPoolExecutor(2) as pool:
        runs = list(pool.map(lambda q: nv.simulate(hybrid, q), starts))
    failures = [(q, tr.reason, tr.final_error) for q, tr in zip(starts, runs, strict=True)
                if not (tr.converged and tr.final_error <= 1e-5)]
    assert not failures, failures[:5]
    for tr in runs[:60]:
        levels = hybrid.level[tr.mode]
        assert np.all(np.diff(levels) <= 0)                          # priority only moves toward the goal
        assert len(tr.switch_times) == np.count_nonzero(np.diff(tr.mode))
        for e in np.unique(tr.mode):                                 # the active edge is in view
            assert hybrid.palette[e].visible(tr.q[tr.mode == e]).all()


def test_a_start_seeing_only_another_edge_switches(camera):
    tri = nv.Polygon(POLYGONS["triangle"])
    h = nv.HybridController(camera, tri, goal=facing_goal(tri), goal_edge=0)
    Q = random_configurations(h, 2000, seed=5)
    M = h.margins(Q)
    only_edge_1 = np.isnan(M[:, 0]) & np.isfinite(M[:, 1]) & np.isnan(M[:, 2])
    q0 = Q[np.argmax(only_edge_1)]
    assert only_edge_1.any() and h.select(q0) == 1
    tr = nv.simulate(h, q0)
    assert tr.converged and tr.final_error <= 1e-6
    assert tr.mode[0] == 1 and tr.mode[-1] == 0 and len(tr.switch_times) == 1


def test_supervisor_falls_back_to_a_visible_edge_without_margin(camera):
    tri = nv.Polygon(POLYGONS["triangle"])
    h = nv.HybridController(camera, tri, goal=facing_goal(tri), goal_edge=0, margin=1e-6)
    Q = random_configurations(h, 4000, seed=3)
    M = h.margins(Q)
    only_thin = np.all(~(M >= h.margin), axis=1)                     # in view, but nowhere with margin
    assert only_thin.any()
    chosen = h.select(Q[only_thin])
    assert np.all(np.isfinite(M[only_thin][np.arange(only_thin.sum()), chosen]))


@pytest.mark.parametrize("vertices, match", [
    ([(0, 0), (1, 0)], "at least three vertices"),
    ([(0, 0), (0, 1), (1, 0)], "clockwise"),
    ([(0, 0), (1, 0), (0.2, 0.2), (0, 1)], "not strictly convex"),
    ([(0, 0), (1, 0), (1, 0), (0, 1)], "repeat the same point"),
    ([(0, 0), (1, 0), (np.nan, 1)], "must be finite"),
    ([0, 1, 2], r"expected shape \(n, 2\)"),
])
def test_bad_polygons(vertices, match):
    with pytest.raises(ValueError, match="vertices: .*" + match):
        nv.Polygon(vertices)


@pytest.mark.parametrize("fractions, match", [
    ((0.0, 0.5, 0.75), "strictly increasing in \\(0, 1\\)"),
    ((0.25, 0.25, 0.75), "strictly increasing in \\(0, 1\\)"),
    ((0.25, 0.5, 1.0), "strictly increasing in \\(0, 1\\)"),
    ((0.25, 0.5), "expected three fractions"),
])
def test_bad_feature_fractions(fractions, match):
    with pytest.raises(ValueError, match="feature_fractions: .*" + match):
        nv.Polygon(POLYGONS["square"], feature_fractions=fractions)


def test_per_edge_feature_fractions():
    fr = [(0.1, 0.5, 0.9), (0.2, 0.4, 0.6), (0.3, 0.5, 0.7), (0.25, 0.5, 0.75)]
    sq = nv.Polygon(POLYGONS["square"], feature_fractions=fr)
    assert sq.edges[0].features == (0.1, 0.5, 0.9) and sq.edges[1].features == pytest.approx((0.2, 0.4, 0.6))


def test_bad_hybrid_inputs(camera):
    sq = nv.Polygon(POLYGONS["square"])
    with pytest.raises(ValueError, match="goal: the goal edge 0 is not in view"):
        nv.HybridController(camera, sq, goal=(np.pi, 0.0, 4.0), goal_edge=0)
    with pytest.raises(ValueError, match="goal_edge: must be an edge index"):
        nv.HybridController(camera, sq, goal=facing_goal(sq), goal_edge=4)
    h = nv.HybridController(camera, sq, goal=facing_goal(sq))
    with pytest.raises(ValueError, match="q0: no edge of the polygon is in view"):
        nv.simulate(h, (0.0, 0.0, -3.0))
    paper = nv.HybridController(camera, sq, goal=facing_goal(sq), metric="identity")   # energy phi + |qdot|^2 / 2
    with pytest.raises(ValueError, match="qdot0: energy phi.q0. . kinetic energy must be below 1"):
        nv.simulate(paper, facing_goal(sq), qdot0=(0, 0, 150.0))
    for margin in (0.0, 1.0, -1e-3, np.nan):
        with pytest.raises(ValueError, match=r"margin: must lie in \(0, 1\)|margin: must be finite"):
            nv.HybridController(camera, sq, goal=facing_goal(sq), margin=margin)


def _regular(n):
    a = 2 * np.pi * np.arange(n) / n
    return np.column_stack([np.cos(a), np.sin(a)])


def _random_convex(rng):
    """Points on a random ellipse, kept if every interior angle is >= 5 degrees and no edge is
    shorter than a twentieth of the longest."""
    while True:
        a = np.sort(rng.uniform(0, 2 * np.pi, rng.integers(3, 9)))
        P = np.column_stack([np.cos(a), np.sin(a)]) * rng.uniform(0.3, 2.0, size=2)
        s = np.roll(P, -1, axis=0) - P
        t = np.roll(s, -1, axis=0)
        turn = np.arctan2(s[:, 0] * t[:, 1] - s[:, 1] * t[:, 0], np.sum(s * t, axis=1))
        L = np.linalg.norm(s, axis=1)
        if np.all(turn > 0) and np.pi - turn.max() >= np.radians(5) and L.min() > 0.05 * L.max():
            return P


def _construction_matrix():
    rng = np.random.default_rng(7)
    shapes = [_regular(n) for n in range(3, 9)] + [_random_convex(rng) for _ in range(50)]
    shapes += [[(0, 0), (1, 0), (np.cos(b), np.sin(b))] for b in np.radians([5, 8, 11, 15])]   # one sharp vertex
    shapes += [[(0, 0), (a, 0), (a, 1), (0, 1)] for a in (1, 2, 5, 10)]
    return shapes


@pytest.mark.parametrize("degrees", [20, 45, 70])
def test_every_convex_polygon_and_camera_composes(degrees):
    """Issue 14's matrix: regular 3- to 8-gons, 50 seeded random convex polygons, triangles with a
    5-15 degree vertex, rectangles up to 10:1; a random goal edge seen from a random pose near head-on."""
    camera = nv.Camera(half_angle=np.radians(degrees))
    rng = np.random.default_rng(degrees)
    built = 0
    for vertices in _construction_matrix():
        poly = nv.Polygon(vertices)
        size = np.ptp(poly.vertices, axis=0).max()
        while True:                       # a goal at which the goal edge is in view
            g = int(rng.integers(len(poly)))
            goal = poly.facing_pose(g, rng.uniform(1.5, 6) * size / np.tan(camera.half_angle))
            goal = goal + rng.normal(0, [0.3, 0.2 * size, 0.2 * size])
            if np.isfinite(nv.sense(camera, poly.edges[g], goal[None])).all():
                break
        h = nv.HybridController(camera, poly, goal=goal, goal_edge=g)
        assert len(h.prepares_graph()) == len(poly) - 1
        assert np.all(h.thresholds > 0)
        assert min(p.clearance for p in h.prepares_graph()) > 1e-3
        built += 1
    assert built == 64


def test_second_order_hybrid_through_simulate_and_configuration(camera):
    """The hybrid servo on the second-order plant: the same call as a single edge; the velocity
    carries across the switch, the active edge stays in view, its energy bound holds."""

    tri = nv.Polygon(POLYGONS["triangle"])
    h = nv.HybridController(camera, tri, goal=facing_goal(tri), goal_edge=0)
    q0 = np.array([-1.258, -0.464, 1.142])                      # only edge 1 in view
    tr = nv.simulate(h, q0, qdot0=(0.0, 0.05, 0.0), damping=1.0)
    assert tr.plant == "second-order" and tr.converged and tr.final_error <= 1e-6
    assert tr.mode[0] == 1 and tr.mode[-1] == 0 and len(tr.switch_times) == 1
    i = int(np.argmax(tr.mode == 0))                            # the first sample after the switch
    assert np.linalg.norm(tr.qdot[i]) > 1e-3                    # moving: the velocity carried across
    opts = nv.options.Options.make(plant="second-order", damping=1.0)
    for e in (0, 1):
        rows = tr.mode == e
        assert h.palette[e].visible(tr.q[rows]).all()
        M = h.palette[e].energy_margin(tr.q[rows], tr.qdot[rows], opts)
        assert np.all(np.isfinite(M))
        assert np.all(np.diff(np.log(M)) >= -1e-9)              # energy -log(M) never increases
    run = config.from_dict(__import__("tomllib").loads(
        TRIANGLE_TOML.replace('order = "first-order"', 'order = "second-order"\ndamping = 1.0')))
    tr2 = nv.simulate(run.controller, run.q0, **run.options)
    assert tr2.plant == "second-order" and tr2.converged and len(tr2.switch_times) == 1


def test_second_order_hybrid_from_random_starts(camera):
    tri = nv.Polygon(POLYGONS["pentagon"])
    h = nv.HybridController(camera, tri, goal=facing_goal(tri), goal_edge=0)
    mc = nv.monte_carlo(h, 300, seed=4, plant="second-order", progress=False)
    assert mc.converged_fraction >= 0.99, dict(zip(*np.unique(mc.reasons, return_counts=True), strict=True))


TRIANGLE_TOML = (__import__("pathlib").Path(nv.__file__).parent / "examples" / "triangle.toml").read_text()


def test_a_hybrid_controller_prints_as_its_parameters(camera):
    """It printed as <navservo.hybrid.HybridController object at 0x...>."""
    polygon = nv.Polygon(POLYGONS["square"])
    h = nv.HybridController(camera, polygon, goal=facing_goal(polygon, 1), goal_edge=1, k=5.0, margin=0.01)
    text = repr(h)
    assert text.startswith("HybridController(camera=Camera(") and "object at" not in text and "\n" not in text
    for part in (repr(polygon), "goal_edge=1", "k=5", "margin=0.01", "metric='image'"):
        assert part in text, part


def test_polygon_edge_indices_are_checked():
    tri = nv.Polygon([(0, 0), (1, 0), (0.5, 0.8)])
    for bad in (5, -1, True, 1.0):
        with pytest.raises(ValueError, match="edge: must be an edge index in 0..2"):
            tri.facing_pose(bad)
    with pytest.raises(ValueError, match="distance"):
        tri.facing_pose(0, -4.0)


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


def test_a_polygon_of_any_size_gets_the_same_hybrid_servo(camera):
    """The construction scales: a triangle of 1e-6 m or 1e3 m gets the subgoals of the 1 m one, scaled."""
    unit = nv.Polygon([(0, 0), (1, 0), (0.5, 0.8)])
    ref = nv.HybridController(camera, unit, goal=unit.facing_pose(0, 4.0), goal_edge=0)
    for size in (1e-6, 1e3):
        poly = nv.Polygon(np.array(unit.vertices) * size)
        hyb = nv.HybridController(camera, poly, goal=poly.facing_pose(0, 4.0 * size), goal_edge=0)
        for a, b in zip(hyb.prepares_graph(), ref.prepares_graph(), strict=True):
            np.testing.assert_allclose(a.subgoal / [1, size, size], b.subgoal, rtol=1e-9, atol=1e-12)


def test_hybrid_honours_the_metric(camera):
    tri = nv.Polygon([(0, 0), (1, 0), (0.5, 0.8)])
    for metric in ("identity", "image"):
        h = nv.HybridController(camera, tri, goal=tri.facing_pose(0, 4.0), metric=metric)
        assert {c.metric for c in h.palette} == {metric}


def test_outcomes_measure_the_least_one_minus_phi_over_every_step_as_the_c_simulator_does():
    """HybridController.outcomes took min 1 - phi over the 4 samples it kept, where the C simulator of one
    edge takes it over every step: every run that left the view (its last sample NaN) gave NaN, and a dip
    between kept samples was missed.  Now it is the least over every step of the acting controller, the
    same as over a run that keeps every sample, and finite where the run began in view."""
    from navservo.options import Options

    tri = nv.Polygon(POLYGONS["triangle"])
    hyb = nv.HybridController(nv.Camera(), tri, goal=(0.0, -0.5, 4.0), goal_edge=0)
    mc = nv.monte_carlo(hyb, 12, seed=1, rate=1.0, safe_hold=False)      # 1 Hz unshortened: most leave the view
    assert "left view" in set(mc.reasons)
    every = Options(rate=1.0, safe_hold=False, max_samples=10**6)
    for q, least in zip(mc.starts, mc.min_one_minus_phi, strict=True):
        dense = hyb.trajectory(np.concatenate([q, np.zeros(3)]), every)
        assert np.isfinite(least) and least == np.nanmin(dense.one_minus_phi), (q, least)


def test_the_supervisors_rule_by_hand():
    """nav_polygon_choose (runtime/c/polygon.c), the one rule of select, the hybrid simulator and the image
    servo, on hand-made margins: the goal edge 0 (level 0) and edges 1 and 2 (level 1), thresholds 0.1,
    0.1 and 0.2."""
    from navservo import _ext

    level, thr = (0, 1, 1), np.array([0.1, 0.1, 0.2])
    nan = np.nan
    cases = [([0.05, 0.5, 0.3], -1, 1),      # a start: the highest priority held, ties to the lower index
             ([0.05, 0.5, 0.3], 2, 2),       # acting edge 2 goes on: edge 1's domain is no higher
             ([0.2, nan, 0.5], 1, 0),        # a higher-priority domain takes over from the acting edge
             ([0.09, nan, nan], 1, 1),       # ... only a domain: edge 0 barely short of its threshold
             ([nan, nan, 0.05], 1, 1),       # the acting edge goes on with no margin of its own
             ([0.01, nan, 0.09], -1, 2),     # no domain holds: the deepest, log 0.45 against log 0.1
             ([nan, 0.0, nan], -1, 1),       # a margin of 0 is still usable
             ([nan, nan, nan], -1, -1)]      # no edge can act
    M = np.array([c[0] for c in cases])
    for (margins, active, want) in cases:
        assert _ext.polygon_choose(np.array([margins]), level, thr, active) == [want], (margins, active)
    assert _ext.polygon_choose(M, level, thr, -1) == [1, 1, 0, 0, 2, 2, 1, -1]
    tri = nv.HybridController(nv.Camera(), nv.Polygon(POLYGONS["triangle"]), goal=(0.0, -0.5, 4.0))
    with pytest.raises(ValueError, match=r"q: no edge of the polygon is in view \(row 1\)"):
        tri.select(np.zeros((2, 3)), np.array([[0.5, nan, nan], [nan, nan, nan]]))


def test_a_goal_out_of_view_is_named_by_the_error_not_by_its_message(camera):
    """The hybrid told the goal's error from the others by the message's first word; it reads the error's
    parameter now: the goal edge out of view at the goal is a "goal" error saying which edge, and a wrong k
    stays a "k" error."""
    from navservo._checks import ParameterError
    tri = nv.Polygon([(0, 0), (1, 0), (0.5, 0.8)])
    with pytest.raises(ParameterError, match=r"^goal: the goal edge 1 is not in view at the goal: outside") as info:
        nv.HybridController(camera, tri, goal=(0.0, -0.5, 4.0), goal_edge=1)
    assert info.value.parameter == "goal" and info.value.reason.startswith("the goal edge 1 is not in view")
    with pytest.raises(ParameterError, match="^k: must exceed 7/2") as info:
        nv.HybridController(camera, tri, goal=(0.0, -0.5, 4.0), k=3.0)
    assert info.value.parameter == "k"
