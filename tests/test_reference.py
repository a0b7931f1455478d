"""The generated code against finite differences and against a 50-digit reference."""

import numpy as np
import pytest

import navservo as nv
from conftest import visible_states
from navservo.derive.reference import DEFAULT_GEOMETRY, Reference, compiled_errors, relative_errors

EPS = np.finfo(float).eps


def test_gradient_matches_central_differences(ctrl):
    Q = visible_states(ctrl, 40_000, seed=4)
    phi, _, grad = ctrl.evaluate(Q)
    h = 1e-5

    def quotient(step):
        cols = []
        for j in range(3):
            e = np.zeros(3)
            e[j] = step
            cols.append((ctrl.phi(Q + e) - ctrl.phi(Q - e)) / (2 * step))
        return np.column_stack(cols)

    fd, fd2 = quotient(h), quotient(2 * h)
    gnorm = np.linalg.norm(grad, axis=1)
    # the quotient is well conditioned where rounding (eps phi / h) and truncation (seen as the
    # change between steps h and 2h) are both far below the tolerance
    usable = ((EPS * phi / h < 1e-8 * gnorm) & (np.linalg.norm(fd - fd2, axis=1) < 1e-7 * gnorm)
              & np.all(np.isfinite(fd), axis=1) & np.all(np.isfinite(fd2), axis=1))
    assert usable.sum() >= 10_000, f"only {usable.sum()} well-conditioned states"
    rel = np.linalg.norm(fd - grad, axis=1)[usable] / gnorm[usable]
    assert rel.max() <= 1e-6


@pytest.mark.parametrize("blowup, n", [("rational", 600), ("tan", 200)])
def test_random_states_match_50_digit_reference(blowup, n):
    r = compiled_errors(Reference(blowup), np.random.default_rng(5), n)
    assert r["nonfinite"] == 0
    assert r["far"] > 0.9 * n
    assert r["far_worst"] <= 1e-10
    assert r["near_excess"] <= 1.0


@pytest.fixture(scope="module")
def reference():
    return Reference("rational")


def test_flat_region_where_phi_rounds_to_one(ctrl, reference):
    """Far from the goal but >= 1e-3 from dV: 1 - phi below 1e-15, still 1e-10 accurate."""
    Q = np.array([[0.0, 0.0, 2000.0], [0.3, 150.0, 1500.0], [-0.2, -300.0, 900.0],
                  [0.0, 0.0, 1.2e4], [1.0, 100.0, 3000.0], [-1.2, 0.0, 2500.0]])
    assert np.all(reference.boundary_distance(Q, DEFAULT_GEOMETRY) >= 1e-3)
    phi, omp, grad = ctrl.evaluate(Q)
    assert np.all(omp < 1e-15) and np.all(phi == 1.0)
    assert np.all(np.linalg.norm(grad, axis=1) > 0)
    assert relative_errors(reference, ctrl, DEFAULT_GEOMETRY, Q).max() <= 1e-10


def _near_boundary_states(delta):
    """States delta (relative) from each face of dV for the default problem."""
    theta_edge_on = np.arccos(delta / 3.0)          # v = 3 cos(theta) = delta
    x_edge = 3.0 * (1.0 - delta) - 0.5              # z3 = (x + 0.5) / 3 = zE (1 - delta)
    return np.array([
        [theta_edge_on, 0.0, 3.0],                   # edge nearly edge-on: features crowd together
        [-theta_edge_on, 0.0, 3.0],
        [0.0, x_edge, 3.0],                          # a feature at the image edge
        [0.0, -x_edge, 3.0],
        [np.arccos(delta / 50.0), 0.0, 50.0],        # edge-on and far: features nearly coincide
    ])


@pytest.mark.parametrize("delta", [1e-4, 1e-6, 1e-9, 1e-12])
def test_near_boundary_is_finite_and_as_accurate_as_conditioning_allows(ctrl, reference, delta):
    Q = _near_boundary_states(delta)
    assert ctrl.visible(Q).all()
    phi, omp, grad = ctrl.evaluate(Q)
    assert np.all(np.isfinite(phi)) and np.all(np.isfinite(omp)) and np.all(np.isfinite(grad))
    assert np.all(omp > 0) and np.all(phi <= 1)
    dist = reference.boundary_distance(Q, DEFAULT_GEOMETRY)
    err = relative_errors(reference, ctrl, DEFAULT_GEOMETRY, Q).max(axis=1)
    bound = np.maximum(1e-10, 1e3 * EPS * np.maximum(1, np.linalg.norm(Q, axis=1)) / dist)
    assert np.all(err <= bound), (err, bound)


@pytest.mark.parametrize("blowup", ["rational", "tan"])
def test_integer_k_variant_agrees_with_the_general_one(camera, edge, blowup):
    """k = 4 runs a specialised function (no log, exp or pow); it must agree with the general one."""
    from navservo._compiled import Compiled

    ctrl4 = nv.EdgeController(camera, edge, goal=(0.1, 0.2, 2.8), k=4.0, blowup=blowup)
    assert ctrl4.compiled.name == f"navservo_eval4_{blowup}"
    Q = visible_states(ctrl4, 20_000, seed=8)
    phi4, omp4, grad4 = ctrl4.evaluate(Q)
    general = Compiled(f"navservo_eval_{blowup}")(Q, ctrl4.compiled.geometry, ctrl4.compiled.goal_input)
    phi, omp, grad = (a[:, 0] if a.shape[1] == 1 else a for a in general)
    assert np.all(np.isfinite(phi4)) and np.all(np.isfinite(omp4)) and np.all(np.isfinite(grad4))
    assert np.max(np.abs(phi4 - phi) / phi) < 1e-11
    assert np.max(np.abs(omp4 - omp) / omp) < 1e-11
    assert np.max(np.linalg.norm(grad4 - grad, axis=1) / np.linalg.norm(grad, axis=1)) < 1e-10


def test_the_k4_hessian_matches_the_general_one_and_central_differences():
    """navservo_evalh4 (no log, exp or pow; the stiff integrator's at k = 4) against the general-k Hessian
    at k = 4 and against central differences of the gradient, where those are well conditioned."""
    from navservo._compiled import Compiled

    ctrl = nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0), k=4.0, metric="identity", gain=1.0)
    Q = visible_states(ctrl, 20_000, seed=6)
    g, goal = ctrl.compiled.geometry, ctrl.compiled.goal_input
    *_, grad, h4 = Compiled("navservo_evalh4_rational")(Q, g, goal)
    *_, h0 = Compiled("navservo_evalh_rational")(Q, g, goal)
    scale = np.max(np.abs(h0), axis=1)
    assert np.nanmax(np.max(np.abs(h4 - h0), axis=1) / scale) < 1e-12
    step = 1e-5
    fd = np.stack([(ctrl.grad(Q + step * e) - ctrl.grad(Q - step * e)) / (2 * step) for e in np.eye(3)], axis=1)
    fd2 = np.stack([(ctrl.grad(Q + 2 * step * e) - ctrl.grad(Q - 2 * step * e)) / (4 * step) for e in np.eye(3)],
                   axis=1)
    H = h4.reshape(-1, 3, 3)
    norm = np.linalg.norm(H, axis=(1, 2))
    usable = np.linalg.norm(fd - fd2, axis=(1, 2)) < 1e-7 * norm
    assert usable.sum() >= 5_000, f"only {usable.sum()} well-conditioned states"
    assert (np.linalg.norm(fd - H, axis=(1, 2))[usable] / norm[usable]).max() <= 1e-6


def _near_boundary(ctrl, n, seed):
    """Visible poses within 2^-45 of dV: bisection between a visible pose and one out of view."""
    rng = np.random.default_rng(seed)
    a = visible_states(ctrl, n, seed=seed)
    b = a + rng.normal(0, 1.0, a.shape)
    keep = ~ctrl.visible(b)
    a, b = a[keep], b[keep]
    for _ in range(45):
        mid = (a + b) / 2
        inside = ctrl.visible(mid)
        a[inside], b[~inside] = mid[inside], mid[~inside]
    return a


@pytest.mark.parametrize("k", [6.0, 4.0, 5.0, 8.0, 3.6])
def test_phi_stays_in_the_unit_interval_and_agrees_with_one_minus_phi_near_the_boundary(camera, edge, k):
    """At k = 6, N / S^(1/k) rounded to 1 + 2 ulps on 21 885 of 50 364 visible poses near dV (the
    issue's q = (0, 2.49, 3): phi = 1.0000000000000007 with 1 - phi = 1.4e-18).  phi must stay in
    [0, 1] and phi + (1 - phi) must be 1 to rounding."""
    c = nv.EdgeController(camera, edge, goal=(0.0, 0.0, 3.0), k=k)
    Q = np.vstack([_near_boundary(c, 20_000, seed=1), [[0.0, 2.49, 3.0]]])
    assert len(Q) > 5000 and np.all(c.visible(Q))
    phi, omp, _ = c.evaluate(Q)
    assert np.all((phi >= 0) & (phi <= 1)), phi.max()
    assert np.all(omp >= 0) and np.all(np.abs(phi + omp - 1) <= 2 * EPS)
