"""EdgeController: single states and batches agree (and across threads), the goal is phi's minimum, the
fast path never runs Python code on its input, every bad state and parameter is named, the sizes of body
it serves (geometry.SIZE_RANGE); the image metric (positive definite, its first-order law along the
image gradient flow, its second-order law never gaining energy, the same at every size) and the gain rule."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import navservo as nv
from conftest import visible_states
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


def test_single_and_batch_agree_exactly(ctrl):
    Q = visible_states(ctrl, 300, seed=1)
    phi, omp, grad = ctrl.evaluate(Q)
    for i in range(0, 300, 7):
        p1, o1, g1 = ctrl.evaluate(Q[i])
        assert p1 == phi[i] and o1 == omp[i] and np.array_equal(g1, grad[i])
    assert np.array_equal(ctrl.u(Q), -grad)
    assert ctrl.phi(Q).shape == (300,) and ctrl.grad(Q).shape == (300, 3)
    assert isinstance(ctrl.phi(Q[0]), float) and ctrl.grad(Q[0]).shape == (3,)


def test_threads_match_serial(ctrl):
    Q = visible_states(ctrl, 40_000, seed=2)
    serial = ctrl.grad(Q)
    chunks = np.array_split(Q, 8)
    with ThreadPoolExecutor(4) as pool:
        parallel = np.concatenate(list(pool.map(ctrl.grad, chunks)))
    assert np.array_equal(serial, parallel)


def test_goal_is_the_minimum(ctrl):
    assert ctrl.phi(ctrl.goal) < 1e-30
    assert np.linalg.norm(ctrl.grad(ctrl.goal)) < 1e-14
    assert ctrl.one_minus_phi(ctrl.goal) == 1.0


def test_outside_v_single_raises_batch_is_nan(ctrl):
    with pytest.raises(ValueError, match="edge not facing the camera"):
        ctrl.phi((np.pi, 0.0, 3.0))
    with pytest.raises(ValueError, match="outside the image"):
        ctrl.grad((0.0, 5.0, 3.0))
    with pytest.raises(ValueError, match="behind the camera"):
        ctrl.u((0.0, 0.0, -3.0))
    Q = np.array([[0.0, 0.0, 2.0], [np.pi, 0.0, 3.0], [0.0, 5.0, 3.0], [0.0, 0.0, -3.0]])
    phi, omp, grad = ctrl.evaluate(Q)
    assert np.all(np.isfinite(phi[:1])) and np.all(np.isnan(phi[1:]))
    assert np.all(np.isnan(omp[1:])) and np.all(np.isnan(grad[1:]))
    assert ctrl.visible(Q).tolist() == [True, False, False, False]
    assert np.all(np.isnan(nv.sense(ctrl.camera, ctrl.edge, Q)[1:]))


@pytest.mark.parametrize("kwargs, match", [
    (dict(k=3.5), "k: must exceed 7/2"),
    (dict(k=2.0), "k: must exceed 7/2"),
    (dict(k=np.nan), "k: must be finite"),
    (dict(goal=(np.pi, 0.0, 3.0)), "goal: outside the visible set V: edge not facing the camera"),
    (dict(goal=(0.0, 4.0, 3.0)), "goal: outside the visible set V: feature .* outside the image"),
    (dict(goal=(0.0, 0.0, -3.0)), "goal: outside the visible set V: .*behind the camera"),
    (dict(goal=(0.0, 3.0)), r"goal: expected shape \(3,\)"),
    (dict(goal=(0.0, np.nan, 3.0)), "goal: must be finite"),
    (dict(blowup="cubic"), "blowup: must be one of"),
])
def test_bad_controller(camera, edge, kwargs, match):
    with pytest.raises(ValueError, match=match):
        nv.EdgeController(camera, edge, **kwargs)


def test_bad_controller_arguments(camera, edge):
    with pytest.raises(ValueError, match="camera: expected a navservo.Camera"):
        nv.EdgeController("camera", edge)
    with pytest.raises(ValueError, match="edge: expected a navservo.Edge"):
        nv.EdgeController(camera, (-0.5, 0, 0.5))


@pytest.mark.parametrize("q, match", [
    (np.zeros(4), r"q: expected shape \(3,\) or \(N, 3\)"),
    (np.zeros((2, 2)), r"q: expected shape \(3,\) or \(N, 3\)"),
    (np.zeros((2, 3, 1)), r"q: expected shape \(3,\) or \(N, 3\)"),
    ((0.0, np.nan, 3.0), "q: non-finite values in row 0"),
    ([[0, 0, 3], [0, np.inf, 3]], "q: non-finite values in row 1"),
    ("abc", r"q: expected an array"),
])
def test_bad_states(ctrl, q, match):
    with pytest.raises(ValueError, match=match):
        ctrl.grad(q)


def test_other_blowup_agrees_on_the_minimum(camera, edge):
    tan = nv.EdgeController(camera, edge, goal=(0.1, 0.2, 2.5), blowup="tan")
    assert "tan" in nv.BLOWUPS and tan.phi(tan.goal) < 1e-30
    assert 0 < tan.phi((0.0, 0.0, 3.0)) < 1


def test_single_state_fast_path_agrees_with_the_batch_path(ctrl):
    """Every form of one state gives the batch path's numbers; other shapes and dtypes fall back."""
    q = np.array([0.2, 0.5, 3.5])
    phi_b, omp_b, grad_b = ctrl.evaluate(q[None, :])
    assert phi_b.shape == (1,) and grad_b.shape == (1, 3)          # a (1, 3) batch stays a batch
    for form in (q, q.tolist(), tuple(q.tolist()), q.copy(order="F"), np.stack([q, q])[1]):
        phi, omp, grad = ctrl.evaluate(form)
        assert phi == phi_b[0] and omp == omp_b[0] and isinstance(phi, float)
        np.testing.assert_array_equal(grad, grad_b[0])
        np.testing.assert_array_equal(ctrl.grad(form), grad_b[0])
        np.testing.assert_array_equal(ctrl.u(form), -grad_b[0])
    np.testing.assert_array_equal(ctrl.grad((0, 1, 3)), ctrl.grad(np.array([0.0, 1.0, 3.0])))   # ints
    np.testing.assert_allclose(ctrl.grad(q.astype(np.float32)), grad_b[0], rtol=1e-6)            # float32
    np.testing.assert_array_equal(ctrl.grad(np.column_stack([q, q])[:, 0]), grad_b[0])          # strided
    g = ctrl.grad(q)
    g[0] = 99.0                                                     # a fresh array each call
    np.testing.assert_array_equal(ctrl.grad(q), grad_b[0])
    with pytest.raises(ValueError, match="q: outside the visible set"):
        ctrl.u([0.0, 0.0, -1.0])
    with pytest.raises(ValueError, match="q: non-finite"):
        ctrl.grad(np.array([np.inf, 0.0, 3.0]))
    with pytest.raises(ValueError, match="q: expected shape"):
        ctrl.grad([1.0, 2.0])


def near_boundary(ctrl, n, seed):
    """Visible states within 1e-3 of the boundary of V: each a random state pushed toward dV."""
    Q = visible_states(ctrl, n, seed=seed)
    out = []
    for q in Q:
        d = np.random.default_rng(seed).normal(size=3)
        lo, hi = 0.0, 10.0
        for _ in range(60):                      # bisect along d to the boundary
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ctrl.visible(q + mid * d) else (lo, mid)
        out.append(q + lo * (1 - 1e-6) * d)
    return np.array(out)


def test_metric_is_positive_definite_and_the_law_descends(ctrl_image):
    c = ctrl_image
    for Q in (visible_states(c, 3000, seed=1), near_boundary(c, 200, seed=2)):
        assert c.visible(Q).all()
        G = c.mass_matrix(Q)
        rounding = 1e-14 * np.linalg.norm(G, axis=(1, 2))
        assert np.all(np.linalg.eigvalsh(G)[:, 0] >= c.inertia - rounding)
        u, grad = c.u(Q), c.evaluate(Q)[2]
        assert np.all(np.isfinite(u))
        rate = np.einsum("ni,ni->n", u, grad)         # d phi / dt = grad . u = -gain grad^T G^-1 grad
        assert np.all(rate <= 0) and np.all(rate[np.linalg.norm(grad, axis=1) > 1e-300] < 0)


def test_first_order_image_law_moves_the_image_along_the_gradient_flow(ctrl_image):
    c = ctrl_image
    for q0 in visible_states(c, 5, seed=3):
        tr = nv.simulate(c, q0)
        assert tr.converged and c.visible(tr.q).all()
        _, gz, L, _ = c.image_space(tr.q)
        zdot = np.einsum("nij,nj->ni", L, tr.u)
        flow = -c.gain * gz / tr.one_minus_phi[:, None]
        # z' = L G^-1 L^T flow = (I - m (L L^T + m I)^-1) flow: within m / (sigma_min^2 + m) of the flow
        smin2 = np.linalg.svd(L, compute_uv=False)[:, -1] ** 2
        bound = c.inertia / (smin2 + c.inertia) + 1e-9
        dev = np.linalg.norm(zdot - flow, axis=1) / np.linalg.norm(flow, axis=1)
        assert np.all(dev <= bound), (dev.max(), bound.min())
        assert np.all(np.diff(tr.phi[tr.phi < 0.5]) <= 1e-15)


@pytest.mark.parametrize("flow", ["barrier", "exact"])
def test_second_order_image_law_never_gains_energy(ctrl_image, flow):
    c = ctrl_image
    starts = nv.monte_carlo(c, 8, seed=4, plant="second-order", progress=False).starts
    for s in starts:
        tr = nv.simulate(c, s[:3], qdot0=s[3:], damping=2.0, flow=flow, t_max=200)
        assert tr.reason in ("converged", "time limit") and c.visible(tr.q).all()
        kinetic = 0.5 * np.einsum("ni,nij,nj->n", tr.qdot, c.mass_matrix(tr.q), tr.qdot)
        potential = -np.log(tr.one_minus_phi) if flow == "barrier" else tr.phi
        E = c.gain * potential + kinetic
        assert np.all(np.diff(E) <= 1e-9 * (1 + E[:-1])), np.diff(E).max()


def test_gain_rule_and_conditioning(ctrl, ctrl_image):
    assert ctrl.gain == 1.0 and ctrl.rates[0] == pytest.approx(0.01077, rel=1e-3)
    assert ctrl.conditioning == pytest.approx(694, rel=1e-3)        # the paper's metric (README, NOTES)
    assert ctrl_image.rates[0] == pytest.approx(1.0, rel=1e-12)     # the rule: slowest local rate 1
    assert ctrl_image.conditioning < 6      # m = 4 lambda_min: the least observable direction at 1/5 of the image flow
    paper = nv.EdgeController(ctrl.camera, ctrl.edge, k=4.0, metric="identity")
    assert paper.rates[0] == pytest.approx(1.0, rel=1e-12) and paper.gain == pytest.approx(1 / 0.01077, rel=1e-3)
    with pytest.raises(ValueError, match="metric: must be one of"):
        nv.EdgeController(ctrl.camera, ctrl.edge, metric="euclid")
    with pytest.raises(ValueError, match="gain: must be positive"):
        nv.EdgeController(ctrl.camera, ctrl.edge, gain=0.0)
    with pytest.raises(ValueError, match="inertia: must be positive"):
        nv.EdgeController(ctrl.camera, ctrl.edge, inertia=-1.0)


def test_the_second_order_image_law_brakes_harder_when_fast(ctrl_image):
    """tau = -G^-1 (L^T (gain grad_z phi / (1 - phi) + curv) + m' S qdot / 2) - K' qdot - G^-1 L^T (K' (1 - phi)^2
    (rho - 1) * L qdot), K' = K_d (1 + 4 T / gain), T = qdot^T G qdot / 2, G = L^T L + m(q) S and m' = 2 m_far
    phi grad_z phi . L qdot the rate of m(q) = m + phi^2 m_far, rho the damping weights, by hand from the
    image-space quantities, at the first sample of a run (slow and fast starts)."""
    c, q = ctrl_image, np.array([0.2, 0.4, 3.5])
    for v in (np.array([0.01, 0.0, -0.02]), np.array([0.3, -1.0, 0.8])):
        tr = nv.simulate(c, q, qdot0=v, damping=2.0, t_max=1e-3)
        phi, gz, L, curv = (a[0] for a in c.image_space(q, v))
        G = L.T @ L + (c.inertia + phi**2 * c.far_inertia) * np.diag([1.0, c.scale**-2, c.scale**-2])
        np.testing.assert_allclose(c.mass_matrix(q)[0], G, rtol=1e-14, atol=1e-16)
        T = 0.5 * v @ G @ v
        mdot = 2 * c.far_inertia * phi * gz @ (L @ v)
        drift = 0.5 * mdot * np.array([1.0, c.scale**-2, c.scale**-2]) * v
        damping = 2.0 * (1 + 4 * T / c.gain)
        brake = -damping * v - np.linalg.solve(G, L.T @ (damping * (1 - phi) ** 2 * (c.damping_weights - 1) * (L @ v)))
        tau = -np.linalg.solve(G, L.T @ (c.gain * gz / (1 - phi) + curv) + drift) + brake
        np.testing.assert_allclose(tr.u[0], tau, rtol=1e-12, atol=1e-12 * np.abs(tau).max())


@pytest.mark.parametrize("k", [5.0, 6.0])
def test_the_damping_weights_are_the_goals_image_stiffness(camera, edge, k):
    """rho_i = sqrt(w_i / min w) for Hess_z phi = diag(w) at the goal, here by central differences of grad_z phi
    about the goal (grad_z phi = W L (q - q*) to first order): W is diagonal and the weights agree to 1e-6."""
    c = nv.EdgeController(camera, edge, goal=(0.2, 0.3, 3.2), k=k)
    h, L = 1e-5, c.image_space(c.goal).L[0]
    dgrad = np.column_stack([(c.image_space(c.goal + h * e).grad_z[0] - c.image_space(c.goal - h * e).grad_z[0])
                             / (2 * h) for e in np.eye(3)])
    W = dgrad @ np.linalg.inv(L)
    w = np.diag(W)
    assert np.abs(W - np.diag(w)).max() < 1e-6 * w.max()
    np.testing.assert_allclose(c.damping_weights, np.sqrt(w / w.min()), rtol=1e-6)
    assert c.damping_weights.min() == 1.0 and c.damping_weights.max() > 1.1      # not all alike here


@pytest.mark.parametrize("size", [1e-3, 7.0, 1e4])
def test_the_image_metric_is_the_same_at_every_size(camera, size):
    """G = L^T L + m diag(1, 1/l^2, 1/l^2): a body s times larger, seen from s times farther, gets the same
    inertia rule and gain, the same law in body lengths, and the same kinetic energy."""
    def controller(s):
        return nv.EdgeController(camera, nv.Edge((-0.5 * s, 0.1 * s, 0.5 * s)), goal=(0.2, 0.3 * s, 3.0 * s))
    ref, big = controller(1.0), controller(size)
    assert big.scale == size
    assert big.inertia == pytest.approx(ref.inertia, rel=1e-9) and big.gain == pytest.approx(ref.gain, rel=1e-9)
    lengths = np.array([1.0, size, size])
    Q = visible_states(ref, 40, seed=12)
    V = np.random.default_rng(13).normal(size=Q.shape)
    np.testing.assert_allclose(big.u(Q * lengths) / lengths, ref.u(Q), rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(big.kinetic_energy(Q * lengths, V * lengths), ref.kinetic_energy(Q, V), rtol=1e-8)


@pytest.mark.parametrize("kw, match", [
    (dict(gain=True), "gain: expected a real number"), (dict(gain="a"), "gain: expected a real number"),
    (dict(inertia=float("nan")), "inertia: must be finite"), (dict(gain=1e400), "gain: must be finite"),
    (dict(metric=5), "metric: must be one of"),
])
def test_bad_controller_parameters_are_named(camera, edge, kw, match):
    with pytest.raises(ValueError, match=match):
        nv.EdgeController(camera, edge, **kw)


def test_image_space_is_the_generated_function(ctrl_image):
    Q = visible_states(ctrl_image, 50, seed=9)
    s = ctrl_image.image_space(Q)
    np.testing.assert_array_equal(s.phi, ctrl_image.phi(Q))
    np.testing.assert_allclose(np.einsum("nki,nk->ni", s.L, s.grad_z), ctrl_image.grad(Q), rtol=1e-12, atol=1e-300)
    body = np.diag([1.0, ctrl_image.scale**-2, ctrl_image.scale**-2])
    m = ctrl_image.inertia + s.phi**2 * ctrl_image.far_inertia
    G = np.einsum("nki,nkj->nij", s.L, s.L) + m[:, None, None] * body
    assert np.array_equal(ctrl_image.mass_matrix(Q), G)
    with pytest.raises(ValueError, match="qdot: expected shape"):
        ctrl_image.image_space(Q, np.zeros((2, 3)))


@pytest.mark.parametrize("goal, k, metric", [
    ((0.0, 0.0, 3.0), 6.0, "image"),
    ((-0.10153915515453044, 0.9894119558343082, 1.5447955236328137), 4.0, "identity"),   # numpy's eigvalsh: 2e-6 off
    ((0.5766095702141835, 0.22366994726711908, 5.9250061794903965), 6.0, "image"),       # its inertia: 4e-12 off
])
def test_the_rules_are_accurate_where_the_matrices_are_ill_conditioned(camera, edge, goal, k, metric):
    """The inertia rule (4 lambda_min(S^-1/2 L^T L S^-1/2)) and the gain rule (1 / the slowest local rate, the
    eigenvalues of M Hess phi at the goal) against 60-digit arithmetic on the same L, y* and slope: within
    2e-14 (the C rules use one-sided Jacobi and never form L^T L; numpy's eigvalsh on the formed matrices
    was 2e-6 off for the paper's metric at a goal near the edge of view)."""
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 60
    ctrl = nv.EdgeController(camera, edge, goal=goal, k=k, metric=metric)
    ystar = [mp.mpf(ctrl.goal_parameters[f"ystar{i}"]) for i in (1, 2, 3)]
    slope = nv._compiled.Compiled("navservo_blowup_rational")(ctrl.goal_image[None, :], ctrl.compiled.geometry)[1][0]
    L = mp.matrix(ctrl.image_space(ctrl.goal).L[0].tolist())
    lengths = mp.diag([1, ctrl.scale, ctrl.scale])
    inertia = 4 * min(mp.eigsy(lengths * L.T * L * lengths)[0])
    D = (ystar[0] - ystar[1]) ** 2 * (ystar[0] - ystar[2]) ** 2 * (ystar[1] - ystar[2]) ** 2
    H = L.T * mp.diag([mp.mpf(s) ** 2 * 2 / D ** (1 / mp.mpf(k)) for s in slope]) * L
    if metric == "image":
        C = mp.cholesky(L.T * L + mp.mpf(ctrl.inertia) * mp.diag([1, ctrl.scale**-2, ctrl.scale**-2])) ** -1
        H = C * H * C.T
    assert ctrl.inertia == pytest.approx(float(inertia), rel=2e-14)
    assert ctrl.gain == pytest.approx(float(1 / min(mp.eigsy(H)[0])), rel=2e-14)
    assert ctrl.rates[0] == pytest.approx(1.0, rel=1e-15)
