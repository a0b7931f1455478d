"""Sequential composition: polygons, the prepares graph, the supervisor, and every bad input."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import navservo as nv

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
        # the subgoal lies in both domains, inside the next one with the stated margin
        assert hybrid.palette[p.edge].visible(p.subgoal)
        omp = hybrid.palette[p.prepares].one_minus_phi(p.subgoal)
        assert omp == p.margin and omp >= 100 * hybrid.margin
        assert np.array_equal(hybrid.subgoals[p.edge], p.subgoal)
    for e in range(n):                                               # every edge reaches the root
        seen = 0
        while e != hybrid.goal_edge:
            e = hybrid.parent[e]
            seen += 1
            assert seen <= n
    assert hybrid.level[hybrid.goal_edge] == 0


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
    with pytest.raises(ValueError, match="plant: the hybrid controller runs the first-order plant"):
        nv.simulate(h, facing_goal(sq), qdot0=(0, 0, 0.1))
    # a margin no subgoal can meet: 1 - phi >= 0.9 in the next domain
    with pytest.raises(ValueError, match=r"polygon: no valid subgoal for edges \d and 0"):
        nv.HybridController(camera, sq, goal=facing_goal(sq), goal_edge=0, margin=0.009)
    with pytest.raises(ValueError, match=r"margin: must lie in \(0, 0.01\)"):
        nv.HybridController(camera, sq, goal=facing_goal(sq), margin=0.5)
