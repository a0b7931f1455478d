"""The image metric: positive definite, its first-order law moves the image along the gradient
flow of phi, its second-order law never gains energy, the gain rule, and the comparison's
problem from a configuration."""

import subprocess
import sys

import numpy as np
import pytest

import navservo as nv
from conftest import visible_states
from navservo import config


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
    """tau = -G^-1 (L^T (gain grad_z phi / (1 - phi) + curv) + m' S qdot / 2) - K_d (1 + 4 T / gain) qdot,
    T = qdot^T G qdot / 2, G = L^T L + m(q) S and m' = 2 m_far phi grad_z phi . L qdot the rate of m(q) = m +
    phi^2 m_far,
    by hand from the image-space quantities, at the first sample of a run (slow and fast starts)."""
    c, q = ctrl_image, np.array([0.2, 0.4, 3.5])
    for v in (np.array([0.01, 0.0, -0.02]), np.array([0.3, -1.0, 0.8])):
        tr = nv.simulate(c, q, qdot0=v, damping=2.0, t_max=1e-3)
        phi, gz, L, curv = (a[0] for a in c.image_space(q, v))
        G = L.T @ L + (c.inertia + phi**2 * c.far_inertia) * np.diag([1.0, c.scale**-2, c.scale**-2])
        np.testing.assert_allclose(c.mass_matrix(q)[0], G, rtol=1e-14, atol=1e-16)
        T = 0.5 * v @ G @ v
        mdot = 2 * c.far_inertia * phi * gz @ (L @ v)
        drift = 0.5 * mdot * np.array([1.0, c.scale**-2, c.scale**-2]) * v
        tau = -np.linalg.solve(G, L.T @ (c.gain * gz / (1 - phi) + curv) + drift) - 2.0 * (1 + 4 * T / c.gain) * v
        np.testing.assert_allclose(tr.u[0], tau, rtol=1e-12, atol=1e-12 * np.abs(tau).max())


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


def test_hybrid_honours_the_metric(camera):
    tri = nv.Polygon([(0, 0), (1, 0), (0.5, 0.8)])
    for metric in ("identity", "image"):
        h = nv.HybridController(camera, tri, goal=tri.facing_pose(0, 4.0), metric=metric)
        assert {c.metric for c in h.palette} == {metric}


def _compare(*args):
    return subprocess.run([sys.executable, "-m", "navservo.cli", "compare", *map(str, args)], capture_output=True,
                          text=True)


@pytest.mark.parametrize("text, match", [
    ("[body]\npolygon = [[0, 0], [1, 0], [0.5, 0.8]]\n", "body.polygon: the comparison runs a single edge"),
    ('[controller]\nmetric = "euclid"\n', "controller.metric: expected one of identity, image"),
    ("[controller]\nk = 3.0\n", "k: must exceed 7/2"),
    ("[camera]\nfocal = 2.0\n", "camera.focal: unknown key"),
])
def test_compare_from_a_bad_config_names_the_key(tmp_path, text, match):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    with pytest.raises(config.ConfigError, match=match):
        config.load_problem(cfg)
    run = _compare(cfg, "--n", 5, "--out", tmp_path / "out", "--quiet")
    assert run.returncode == 2 and "bad.toml" in run.stderr and not (tmp_path / "out").exists()


def test_compare_from_a_config_runs_its_problem(tmp_path):
    cfg = tmp_path / "edge.toml"
    cfg.write_text("[camera]\nfocal_length = 2.0\nhalf_angle = 0.5\n[body]\nfeatures = [-0.4, 0.1, 0.3]\n"
                   "[goal]\npose = [0.3, 0.5, 2.5]\n[start]\npose = [0.0, 0.5, 3.0]\n")
    controller, ignored = config.load_problem(cfg)
    assert controller.camera.focal_length == 2.0 and ignored == ["start"]
    run = _compare(cfg, "--n", 10, "--out", tmp_path / "out", "--quiet")
    assert run.returncode == 0, run.stderr
    assert "ignoring [start]" in run.stderr
    assert "Problem: Camera(focal_length=2.0" in (tmp_path / "out" / "comparison.md").read_text()
    rows = (tmp_path / "out" / "comparison.csv").read_text().splitlines()
    assert rows[1].startswith("nf,first-order,none,10,") and any(r.startswith("nf-paper,") for r in rows)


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
