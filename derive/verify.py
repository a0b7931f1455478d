"""`navservo verify`: prove or check every claim the controller rests on.

Each claim prints one line: PASS or FAIL, what was claimed, and how it was settled
(a symbolic identity, or N random points and the worst error).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import mpmath
import numpy as np
import sympy as sp

from navservo._compiled import Compiled
from navservo.parallel import Status

from . import model as M
from . import se3 as S3
from .reference import (
    ARGS,
    DEFAULT_GEOMETRY,
    DEFAULT_GOAL_Q,
    DIGITS,
    Reference,
    _mp,
    compiled_errors,
    controller_for,
    mp_lambdify,
    mp_program,
    random_geometry,
    random_states,
)

EPS = np.finfo(float).eps


def _cs_symbols():
    C, S = sp.symbols("C S", real=True)
    return C, S, {sp.cos(M.Q[0]): C, sp.sin(M.Q[0]): S}


def claim_det_dc() -> tuple[bool, str]:
    """det Dc = -f^3 (pi1-pi2)(pi1-pi3)(pi2-pi3) v / prod d_i2^2 for H0 = T_e = I."""
    H = M.edge_pose(h0=(0, 0, 0), te=(0, 0, 0))
    d = M.features_in_camera(H)
    v = M.facing(H)
    J = sp.Matrix([M.gamma(di) for di in d]).jacobian(sp.Matrix(M.Q))
    C, S, cs = _cs_symbols()
    # Row i of Dc is f (d_i2 grad d_i1 - d_i1 grad d_i2) / d_i2^2: take out f / d_i2^2 exactly.
    rows = sp.Matrix(3, 3, lambda i, j: sp.cancel((J[i, j] * d[i][1] ** 2 / M.F).subs(cs)))
    if not all(sp.fraction(e)[1] == 1 for e in rows):
        return False, "rows of Dc did not factor as f/d_i2^2 times a polynomial"
    pi = M.PI
    target = -(pi[0] - pi[1]) * (pi[0] - pi[2]) * (pi[1] - pi[2]) * v.subs(cs)
    rem = sp.reduced(sp.expand(rows.det(method="berkowitz") - target), [C**2 + S**2 - 1], C, S)[1]
    return rem == 0, "symbolic identity (polynomial remainder modulo cos^2 + sin^2 = 1 is 0)"


def claim_facts_b() -> tuple[bool, str]:
    """Facts B.1, B.2: |d_i, d_j| = (pi_i - pi_j) v, so v = 0 iff HP - [o o o] has rank 1, and v > 0 puts
    no d_i at o."""
    H = M.edge_pose()
    d = M.features_in_camera(H)
    v = M.facing(H)
    C, S, cs = _cs_symbols()
    ok = True
    for i, j in M.PAIRS:
        minor = d[i][0] * d[j][1] - d[i][1] * d[j][0]
        ok &= sp.expand(sp.expand_trig(minor - (M.PI[i] - M.PI[j]) * v)) == 0
    # rank >= 1 always: d_j - d_i = (pi_j - pi_i) R e1 with |R e1| = 1.
    a = H[:2, 0]
    ok &= sp.simplify(sp.expand_trig(a.dot(a))) == 1
    return bool(ok), ("symbolic identity for every pair (general H0, T_e); the minors vanish iff v = 0, "
                      "and a d_i at the origin zeroes two minors, so v > 0 excludes it")


def _random_visible(ref: Reference, rng, n, geometry) -> np.ndarray:
    out: list[np.ndarray] = []
    while sum(len(o) for o in out) < n:
        Q = random_states(rng, 4 * n)
        out.append(Q[ref.boundary_distance(Q, geometry) > 0])
    return np.concatenate(out)[:n]


def claim_inverse(points: int, seed: int) -> tuple[bool, str]:
    """c o c^-1 = id on I and c^-1 o c = id on V (50 digits, random geometry)."""
    ref = Reference()
    m = ref.model
    rng = np.random.default_rng(seed)
    sense = mp_lambdify((*M.Q, *M.GEOMETRY), m.z)
    inverse = mp_lambdify((*M.Z, *M.GEOMETRY), M.pose_from_image())
    worst_v, worst_i = 0.0, 0.0
    with mpmath.workdps(DIGITS):
        for _ in range(points):
            g = random_geometry(rng)
            gv = [mpmath.mpf(g[str(s)]) for s in M.GEOMETRY]
            q = _random_visible(ref, rng, 1, g)[0]
            z = sense(*map(mpmath.mpf, q), *gv)
            back = inverse(*z, *gv)
            dth = mpmath.atan2(mpmath.sin(back[0] - q[0]), mpmath.cos(back[0] - q[0]))
            worst_v = max(worst_v, float(max(abs(dth), abs(back[1] - q[1]), abs(back[2] - q[2]))))
            ze = g["f"] * mpmath.tan(gv[1])
            zs = sorted(mpmath.mpf(float(r)) * ze for r in rng.uniform(-1, 1, 3))
            zz = sense(*inverse(*zs, *gv), *gv)
            worst_i = max(worst_i, float(max(abs(a - b) for a, b in zip(zz, zs, strict=True))))
    ok = worst_v < 1e-35 and worst_i < 1e-35
    return ok, (f"{points} random states in V and {points} random images in I, random geometry, "
                f"{DIGITS} digits: worst |c^-1(c(q)) - q| = {worst_v:.1e}, worst |c(c^-1(z)) - z| = {worst_i:.1e}")


def _chain_rule_gradient(blowup: M.Blowup):
    """grad phi as D psi^T D c^T D b^T grad phi_bar, each Jacobian from its own map."""
    r11, r21, t1, t2 = sp.symbols("r11 r21 t1 t2", real=True)
    ys = sp.symbols("Y1:4", real=True)
    H = M.edge_pose()
    entries = sp.Matrix([H[0, 0], H[1, 0], H[0, 2], H[1, 2]])        # psi: q -> edge pose
    Dpsi = entries.jacobian(sp.Matrix(M.Q))
    Hs = sp.Matrix([[r11, -r21, t1], [r21, r11, t2], [0, 0, 1]])
    c = sp.Matrix([M.gamma(di) for di in M.features_in_camera(Hs)])  # c: pose -> image
    Dc = c.jacobian(sp.Matrix([r11, r21, t1, t2]))
    ze = M.image_edge()
    zs = sp.symbols("Zs1:4", real=True)
    Db = sp.diag(*[sp.diff(blowup.beta(zi, ze), zi) for zi in zs])   # b: image -> blown-up image
    phibar = M.sigma(M.phi_tilde(ys))
    grad_bar = sp.Matrix([sp.diff(phibar, yi) for yi in ys])
    subs_pose = dict(zip((r11, r21, t1, t2), entries, strict=True))
    Dc = Dc.subs(subs_pose)
    z = c.subs(subs_pose)
    Db = Db.subs(dict(zip(zs, z, strict=True)))
    grad_bar = grad_bar.subs(dict(zip(ys, [blowup.beta(zi, ze) for zi in z], strict=True)))
    return list(Dpsi.T * Dc.T * Db.T * grad_bar)


def claim_stable_forms(points: int, seed: int) -> tuple[bool, str]:
    """The stable phi and 1 - phi equal sigma o phi~, and the stable gradient equals
    D psi^T D c^T D b^T grad phi_bar."""
    rng = np.random.default_rng(seed)
    lines, ok = [], True
    for name in M.BLOWUPS:
        ref = Reference(name)
        m = ref.model
        bl = m.blowup
        y = [bl.beta(zi, m.ze) for zi in m.z]
        exact_phi = M.sigma(M.phi_tilde(y))
        f = mp_program(ARGS, m.steps, [m.phi, m.one_minus_phi, *m.grad, exact_phi, *_chain_rule_gradient(bl)])
        worst = 0.0
        for _ in range(points):
            g = random_geometry(rng)
            q = _random_visible(ref, rng, 1, g)[0]
            goal_q = _random_visible(ref, rng, 1, g)[0]
            goal = ref.goal_values(goal_q, g, rng.uniform(3.6, 8.0))
            digits = DIGITS
            while True:  # where phi is within 10^-(digits-30) of 1, sigma o phi~ needs more digits
                with mpmath.workdps(digits):
                    vals = [_mp(x) for x in (*q, *[g[str(s)] for s in M.GEOMETRY], *[goal[str(s)] for s in M.GOAL])]
                    o = f(*vals)
                    if 1 - o[5] >= mpmath.mpf(10) ** (30 - digits):
                        break
                digits *= 2
            with mpmath.workdps(digits):
                phi, omp, grad, phi_e, grad_c = o[0], o[1], o[2:5], o[5], o[6:9]
                gn = mpmath.sqrt(sum(c**2 for c in grad_c))
                worst = max(worst, float(abs(phi - phi_e) / phi_e), float(abs(omp - (1 - phi_e)) / (1 - phi_e)),
                            float(mpmath.sqrt(sum((a - b) ** 2 for a, b in zip(grad, grad_c, strict=True))) / gn))
        ok &= worst < 1e-25  # 50 digits, less those lost forming 1 - phi where phi is near 1
        lines.append(f"{name}: worst relative error {worst:.1e}")
    what = f"{points} random states, random geometry, goals and k, {DIGITS}+ digits per blow-up"
    return ok, what + "; " + "; ".join(lines)


def claim_compiled(points: int, seed: int) -> tuple[bool, str]:
    """The compiled functions agree with a 50-digit evaluation of the SymPy expressions."""
    rng = np.random.default_rng(seed)
    lines, ok = [], True
    for name in M.BLOWUPS:
        r = compiled_errors(Reference(name), rng, points)
        far, near = r["far"], r["near"]
        ok &= r["far_worst"] <= 1e-10 and r["near_excess"] <= 1.0 and r["nonfinite"] == 0
        lines.append(f"{name}: {far} states >= 1e-3 from dV worst rel. error {r['far_worst']:.1e} "
                     f"({r['flat']} with 1 - phi < 1e-15); {near} nearer, worst error / (eps/distance) "
                     f"= {r['near_excess'] * 1e3:.2g}")
    return ok, f"{points} random visible states per blow-up (half default geometry, half random): " + "; ".join(lines)


def claim_hessian(points: int, seed: int) -> tuple[bool, str]:
    """The Hessian of phi at the goal is positive definite: it equals 2 J^T J / D^(1/k), J = dy/dq nonsingular."""
    ref = Reference()
    rng = np.random.default_rng(seed)
    worst_mismatch, min_eig, default_eigs = 0.0, np.inf, list[float]()
    cases = [(DEFAULT_GEOMETRY, DEFAULT_GOAL_Q, 4.0)]
    for _ in range(points):
        g = random_geometry(rng)
        cases.append((g, _random_visible(ref, rng, 1, g)[0], rng.uniform(3.6, 8.0)))
    h = mpmath.mpf("1e-18")
    with mpmath.workdps(DIGITS):
        for g, goal_q, k in cases:
            goal = ref.goal_values(goal_q, g, k)
            _, y, J = ref.image(goal_q, g)
            J = mpmath.matrix(J)
            D = mpmath.fprod((y[i] - y[j]) ** 2 for i, j in M.PAIRS)
            H = 2 * J.T * J / D ** (1 / mpmath.mpf(k))
            num = mpmath.matrix(3, 3)
            for j in range(3):
                step = [mpmath.mpf(0)] * 3
                step[j] = h
                gp = ref.phi_grad([mpmath.mpf(a) + s for a, s in zip(goal_q, step, strict=True)], g, goal)[1]
                gm = ref.phi_grad([mpmath.mpf(a) - s for a, s in zip(goal_q, step, strict=True)], g, goal)[1]
                for i in range(3):
                    num[i, j] = (gp[i] - gm[i]) / (2 * h)
            worst_mismatch = max(worst_mismatch, float(mpmath.mnorm(num - H, 1) / mpmath.mnorm(H, 1)))
            eigs = sorted(float(e) for e in mpmath.eigsy(H)[0])
            min_eig = min(min_eig, eigs[0])
            default_eigs = default_eigs or eigs
    ok = min_eig > 0 and worst_mismatch < 1e-20
    return ok, (f"default problem and {points} random geometries and goals: 50-digit Hessian (central "
                f"differences of the exact gradient) matches 2 J^T J / D^(1/k) to {worst_mismatch:.1e}, "
                f"smallest eigenvalue {min_eig:.3g} > 0; default eigenvalues "
                f"{', '.join(f'{e:.4g}' for e in default_eigs)} (condition {default_eigs[2] / default_eigs[0]:.0f})")


def _random_problems(ref: Reference, rng, points: int):
    """(geometry, controller, states >= 1e-3 from dV) for random geometries, goals and k."""
    for _ in range(max(5, points // 10)):
        g = random_geometry(rng)
        goal_q = _random_visible(ref, rng, 1, g)[0]
        ctrl = controller_for(g, goal_q, float(rng.uniform(3.6, 8.0)))
        Q = _random_visible(ref, rng, 20, g)
        yield g, ctrl, Q[ref.boundary_distance(Q, g) > 1e-3]


def claim_image_metric(points: int, seed: int) -> tuple[bool, str]:
    """The image metric G = L^T L + m S (L = dz/dq, nonsingular on V by claim 1; S = diag(1, 1/l^2,
    1/l^2), l the body's scale) is positive definite, the compiled L, grad_z phi and qdot^T D^2 z qdot
    are exact, and the first-order law moves the image along the gradient flow:
    z' = L u = -gain (I - m (L S^-1 L^T + m I)^-1) grad_z phi, m its inertia at the state
    (EdgeController.inertia_at)."""
    ref = Reference()
    rng = np.random.default_rng(seed)
    worst = dict(L=0.0, curv=0.0, chain=0.0, flow=0.0)
    least, states = np.inf, 0
    for g, ctrl, Q in _random_problems(ref, rng, points):
        V = rng.normal(size=Q.shape)
        phi, _, gz, L, curv = Compiled(ctrl.compiled.image_function)(np.column_stack([Q, V]), ctrl.compiled.geometry,
                                                                    ctrl.compiled.goal_input)
        L = L.reshape(-1, 3, 3)
        grad = ctrl.evaluate(Q)[2]
        u = ctrl.u(Q)
        inertia = ctrl.inertia_at(phi[:, 0])
        for i, (q, v) in enumerate(zip(Q, V, strict=True)):
            L_ref, c_ref = ref.image_space(q, v, g)
            L_ref = np.array([[float(x) for x in row] for row in L_ref])
            c_ref = np.array([float(x) for x in c_ref])
            scale = np.abs(L_ref).max()
            worst["L"] = max(worst["L"], float(np.abs(L[i] - L_ref).max() / scale))
            bound = scale * (v @ v) + np.abs(c_ref).max()
            worst["curv"] = max(worst["curv"], float(np.abs(curv[i] - c_ref).max() / bound))
            chain = np.linalg.norm(L[i].T @ gz[i] - grad[i]) / np.linalg.norm(grad[i])
            worst["chain"] = max(worst["chain"], float(chain))
            m, lengths = inertia[i], np.diag([1.0, ctrl.scale, ctrl.scale])     # S^-1/2
            G = L[i].T @ L[i] + m * np.diag([1.0, ctrl.scale**-2, ctrl.scale**-2])
            least = min(least, float(np.linalg.eigvalsh(lengths @ G @ lengths)[0] / m))
            Ls = L[i] @ lengths
            target = -ctrl.gain * (gz[i] - m * np.linalg.solve(Ls @ Ls.T + m * np.eye(3), gz[i]))
            flow_err = np.linalg.norm(L[i] @ u[i] - target) / np.linalg.norm(target)
            worst["flow"] = max(worst["flow"], float(flow_err / (EPS * np.linalg.cond(G))))   # in eps cond(G)
        states += len(Q)
    ok = least >= 1 - 1e-9 and worst["L"] < 1e-12 and worst["curv"] < 1e-10 and worst["chain"] < 1e-9 \
        and worst["flow"] < 100
    return ok, (f"{states} random states >= 1e-3 from dV, random geometries, goals and k: "
                f"lambda_min(S^-1/2 G S^-1/2) / m >= {least:.6g}; L against 50 digits {worst['L']:.1e}, "
                f"qdot^T D^2 z qdot {worst['curv']:.1e}, "
                f"L^T grad_z phi = grad phi to {worst['chain']:.1e}, L u = the image flow to "
                f"{worst['flow']:.2g} eps cond(G)")


def claim_robust_descent(points: int, seed: int) -> tuple[bool, str]:
    """A wrong model keeps the first-order image law descending.  Let the true L = L^(I + Delta), u =
    -G^-1 L^T grad_z psi (psi increasing in phi, G = L^T L + m S).  With B = L S^-1/2 = U Sigma V^T
    and D = (Sigma^2 + m)^-1, phi' = -psi' a^T D^-1/2 (I + V^T Delta_s V) D^1/2 a, a = D^1/2 Sigma
    U^T grad_z phi, Delta_s = S^1/2 Delta S^-1/2; so phi' < 0 off the goal wherever |Delta_s| <
    1 / sqrt(cond D), cond D = cond(S^-1/2 G S^-1/2) <= 1 + lambda_max(B^T B) / (phi^2 m_far) for the
    inertia m(q) = m + phi^2 m_far, m_far = tr(B*^T B*) / IMAGE_CAP (B* at the goal).  Checked at random
    states against the worst Delta of that norm (rank one) and random ones; and a wrong feature
    spacing b is exactly Delta = diag(0, b - 1, b - 1) (an edge frame at the body origin, H0 = I: the
    model's pose is (theta, b x, b y))."""
    import navservo as nv

    rng = np.random.default_rng(seed)
    ref = Reference()
    worst = dict(descent=np.inf, cap=0.0, spacing=0.0)
    states = 0
    for _, ctrl, Q in _random_problems(ref, rng, points):
        phi, gz, L, _ = ctrl.image_space(Q)
        u = ctrl.u(Q)
        s_half = np.array([1.0, ctrl.scale, ctrl.scale])          # S^-1/2
        for i in range(len(Q)):
            if not np.linalg.norm(gz[i]) > 0:
                continue
            B = L[i] * s_half[None, :]
            m = float(ctrl.inertia_at(phi[i]))
            U, sig, Vt = np.linalg.svd(B)
            d = 1.0 / (sig**2 + m)
            cond = float(d.max() / d.min())
            worst["cap"] = max(worst["cap"], cond / (1.0 + sig[0] ** 2 / (phi[i] ** 2 * ctrl.far_inertia)))
            a = np.sqrt(d) * sig * (U.T @ gz[i])
            x, y = a / np.sqrt(d), a * np.sqrt(d)                 # D^-1/2 a, D^1/2 a
            rho = (1 - 1e-6) / np.sqrt(cond)
            deltas = [-rho * np.outer(x, y) / (np.linalg.norm(x) * np.linalg.norm(y))]
            for _ in range(4):
                R = rng.normal(size=(3, 3))
                deltas.append(rho * R / np.linalg.norm(R, 2))
            for dp in deltas:                                       # Delta' = V^T Delta_s V
                delta_s = Vt.T @ dp @ Vt
                delta = delta_s * s_half[:, None] / s_half[None, :]     # S^-1/2 Delta_s S^1/2
                true_L = L[i] @ (np.eye(3) + delta)
                rate = -float(gz[i] @ true_L @ u[i])                # -phi' / psi' ... sign of descent
                scale = float(np.linalg.norm(gz[i]) * np.linalg.norm(L[i] @ u[i]))
                worst["descent"] = min(worst["descent"], rate / scale)
            states += 1
        b = float(rng.uniform(0.5, 1.5))                            # an edge frame at the body origin, H0 = I
        cam, pi = nv.Camera(ctrl.camera.focal_length, ctrl.camera.half_angle), ctrl.edge.features
        span = max(abs(p) for p in pi)
        goal0 = np.array([0.0, -float(np.mean(pi)), 2.0 * span / np.tan(cam.half_angle) + 0.1])
        true, wrong = (nv.EdgeController(cam, nv.Edge(tuple(p * c for p in pi)), goal0 * np.array([1.0, c, c]), ctrl.k)
                       for c in (1.0, b))
        Q = random_states(rng, 200)
        Q = Q[true.visible(Q)]
        L = true.image_space(Q).L
        Qh = np.array([nv.pose_from_image(cam, wrong.edge, z) for z in nv.sense(cam, true.edge, Q)])
        Lh = wrong.image_space(Qh).L
        expected = L @ np.diag([1.0, 1.0 / b, 1.0 / b])
        worst["spacing"] = max(worst["spacing"], float(np.max(np.abs(Lh - expected) / np.abs(expected).max())))
    ok = worst["descent"] > 0 and worst["cap"] <= 1 + 1e-9 and worst["spacing"] < 1e-8
    return ok, (f"{states} random states, random geometries, goals and k: phi' < 0 for the worst Delta of norm "
                f"1/sqrt(cond) and random ones (least -phi' / (|grad_z phi| |z'|) = {worst['descent']:.2g}); "
                f"cond <= (1 + lambda_max / (phi^2 m_far)) x {worst['cap']:.6g}; "
                f"spacing b: L^ = L diag(1, 1/b, 1/b) to "
                f"{worst['spacing']:.1e}")


def claim_image_energy() -> tuple[bool, str]:
    """The second-order image law tau = -G^-1 (L^T (g grad_z U + curv) + m' S q' / 2) - G^-1 R qdot, G = L^T L +
    m S with an inertia m(q) whose rate is m' (m(q) = m + phi^2 m_far: m' = 2 m_far phi grad_z phi . z'), and the
    brake R = K_d G + L^T diag(d) L (nav_image_brake: d = K_d (1 - phi)^2 (rho - 1) >= 0 along the goal's stiff
    image directions), makes the energy E = g U + |z'|^2 / 2 + m q'^T S q' / 2 decrease at the rate qdot^T R qdot >=
    K_d qdot^T G qdot (z'' = L q'' + curv; S = diag(1, 1/l^2, 1/l^2) for any scale l).  The identity holds state
    by state, so for any K_d >= 0 and d >= 0 that depend on the state, as the law's K_d (1 + 4 T / gain) does
    (T the kinetic energy) and as the energy watch's doublings of K_d do."""
    L = sp.Matrix(3, 3, sp.symbols("l0:9", real=True))
    qd, c, gu, d = (sp.Matrix(sp.symbols(f"{s}0:3", real=True)) for s in ("w", "c", "u", "d"))
    m, g, kd, s = sp.symbols("m g K_d s", positive=True)
    md = sp.Symbol("mdot", real=True)
    S = sp.diag(1, s, s)
    G = L.T * L + m * S
    R = kd * G + L.T * sp.diag(*d) * L
    det = G.det()
    a = G.adjugate() * (-L.T * (g * gu + c) - md / 2 * S * qd - R * qd)                   # det(G) q''
    zd = L * qd
    edot = (g * gu.dot(zd) * det + zd.dot(L * a + c * det) + m * qd.dot(S * a)            # det(G) dE/dt
            + md / 2 * qd.dot(S * qd) * det)
    dissipation = (qd.T * R * qd)[0]
    ok = (sp.expand(edot + dissipation * det) == 0
          and sp.expand(dissipation - kd * (qd.T * G * qd)[0] - sum(d[i] * zd[i] ** 2 for i in range(3))) == 0)
    return bool(ok), ("symbolic identity for a general L, m, m', scale, gain, curv, grad_z U and brake weights d: "
                      "dE/dt = -qdot^T R qdot = -K_d qdot^T G qdot - sum d_i z'_i^2 <= 0, so E(t) <= E(0); with U = "
                      "-log(1 - phi) every start keeps 1 - phi >= exp(-E(0) / g), and qdot^T S qdot <= 2 E(0) / m")


def claim_discrete_time(points: int, seed: int) -> tuple[bool, str]:
    """The image servo (exact model, no noise) at 30 Hz and 5 Hz: the command it holds one period keeps
    the body in V along the whole period, and (first order) does not increase phi, from random states
    of random geometries, goals and k.  By construction the servo accepts a command only once holding it
    is checked against the model at `substeps` points of the period with phi (second order: the law's
    energy gain U + q'^T G q' / 2) not increased, and else brakes to rest within the period (tau =
    -qdot / T); this checks the body between those points too, at 64 points of each period, and that
    every second-order frame whose energy rose is such a brake (the energy is then the potential at
    rest, a step of qdot T / 2 on)."""
    import navservo as nv
    from navservo.geometry import sense_all

    ref = Reference()
    rng = np.random.default_rng(seed)
    fine = np.linspace(0.0, 1.0, 65)[1:, None]
    left = rose = braked = unbraked = states = 0
    for _ in range(max(4, points // 200)):
        g = random_geometry(rng)
        goal_q = _random_visible(ref, rng, 1, g)[0]
        ctrl = controller_for(g, goal_q, float(rng.choice([4.0, 6.0, rng.uniform(3.6, 8.0)])))
        geometry = ctrl.compiled.geometry
        Q = _random_visible(ref, rng, 25, g)
        for rate in (30.0, 5.0):
            T = 1.0 / rate
            for q in Q:
                z = sense_all(geometry, q[None]).z[0]
                u = nv.ImageServo(ctrl, rate).step(z, 0.0)
                path = q + fine * (T * u)
                left += not sense_all(geometry, path).visible.all()
                rose += not ctrl.one_minus_phi(path[-1]) >= ctrl.one_minus_phi(q)
                qdot = rng.normal(scale=0.05, size=3)
                tau = nv.ImageServo(ctrl, rate, plant="second-order").step(z, 0.0, qdot=qdot)
                path = q + fine * T * qdot + 0.5 * (fine * T) ** 2 * tau
                left += not sense_all(geometry, path).visible.all()
                energy = []
                for x, v in ((q, qdot), (path[-1], qdot + T * tau)):
                    G = ctrl.mass_matrix(x)[0]                   # L^T L + m S
                    energy.append(-ctrl.gain * np.log(ctrl.one_minus_phi(x)) + 0.5 * v @ G @ v)
                up = not energy[1] <= energy[0] * (1 + 1e-12)
                brake = np.allclose(tau, -qdot / T, rtol=1e-12, atol=0)
                braked += up and brake
                unbraked += up and not brake
                states += 2
    return left == 0 and rose == 0 and unbraked == 0, (
        f"{states} held commands (first and second order, 30 Hz and 5 Hz) from random states, geometries, goals "
        f"and k: {left} left V within the period, {rose} increased phi; second order the energy rose in "
        f"{braked + unbraked} of {states // 2}, {unbraked} of them other than a brake to rest")


def claim_unicycle() -> tuple[bool, str]:
    """The unicycle's derived field B(q), both cameras, any mount and H0: the base it moves turns at omega and
    runs at v along its heading, with no lateral velocity (the no-slip constraint); B has full rank (its
    v column moves no angle and has unit translation, its omega column turns at unit rate: det B^T B >= 1);
    and its law u = -s (B^T G B)^-1 B^T grad phi gives phi' = -s |B^T grad phi|^2_(B^T G B)^-1 <= 0 for any
    positive definite G and s > 0, so phi never increases: V is invariant.  The hybrid's across mode, u = r (sign
    w - kappa d / |B d|) with w along J B^T grad phi (J the quarter turn) and d the down direction, gives phi' =
    -r kappa g^T (B^T G B)^-1 g / |B d| <= 0 (r, kappa >= 0): the level set's direction leaves phi fixed.  The
    second-order base's law
    (force, torque) = -gain U'(phi) B^T grad phi - K_d diag(1, I) (v, omega) makes its energy gain U + (v^2 +
    I omega^2) / 2 non-increasing, so phi stays below the level its start's energy bounds."""
    from navservo import registry

    u = sp.Matrix([M.V, M.OMEGA])
    Gs = sp.symbols("g0:6", real=True)
    G = sp.Matrix([[Gs[0], Gs[1], Gs[2]], [Gs[1], Gs[3], Gs[4]], [Gs[2], Gs[4], Gs[5]]])
    grad = sp.Matrix(sp.symbols("p0:3", real=True))
    s = sp.Symbol("s", positive=True)
    ok = True
    for camera in registry.VIEWS:
        B = M.unicycle_field(camera)
        twist = M.base_velocity(camera, qdot=list(B * u))
        ok &= all(sp.simplify(a - b) == 0 for a, b in zip(twist, (M.OMEGA, 0, M.V), strict=True))
        ok &= sp.simplify(B[0, 0]) == 0 and sp.simplify(B[1, 0] ** 2 + B[2, 0] ** 2) == 1
        ok &= sp.simplify(B[0, 1] ** 2) == 1
    B = sp.Matrix(3, 2, sp.symbols("b0:6", real=True))                 # the law's identity holds for any B
    A = B.T * G * B
    g = B.T * grad
    law = -s * A.adjugate() * g                                         # det(A) u
    ok &= sp.expand((grad.T * B * law)[0] + s * (g.T * A.adjugate() * g)[0]) == 0
    quarter = sp.Matrix([[0, -1], [1, 0]])                              # across: grad phi^T B J g = g^T J g
    ok &= sp.expand((grad.T * B * quarter * g)[0]) == 0
    # the second-order base: unit mass, inertia I, velocities w = (v, omega), (force, torque) = -gain U' g - K_d
    # diag(1, I) w: E = gain U + w^T diag(1, I) w / 2 changes at gain U' grad phi^T B w + w^T diag(1, I) w'
    w = sp.Matrix(sp.symbols("v_b omega_b", real=True))
    inertia, kd, dU = sp.symbols("I K_d dU", positive=True)            # dU = gain U'(phi) > 0
    mass = sp.diag(1, inertia)
    wdot = mass.inv() * (-dU * g - kd * mass * w)
    edot = dU * (grad.T * B * w)[0] + (w.T * mass * wdot)[0]
    ok &= sp.expand(edot + kd * (w.T * mass * w)[0]) == 0
    worst = _unicycle_compiled_error(np.random.default_rng(0), 20)
    ok &= worst < 1e-12
    return bool(ok), ("symbolic, both cameras, a general mount and H0: the base's twist is (omega, 0, v); B's "
                      "columns give det B^T B >= 1; phi' = -s g^T (B^T G B)^-1 g, g = B^T grad phi, for every "
                      "symmetric G (<= 0 where G > 0), and the across mode's level-set direction J g leaves phi "
                      "fixed; the second-order base's energy changes at -K_d (v^2 + I omega^2) <= 0; the compiled "
                      "field, held arc, base pose and posture agree with SymPy "
                      f"at 40 random states, mounts and H0 to {worst:.1e} (relative)")


def _unicycle_compiled_error(rng, points: int) -> float:
    """The largest relative difference between the generated navservo_unicycle_* and their SymPy expressions
    at random poses, mounts, H0, commands and goals, both cameras."""
    from navservo import registry, unicycle

    worst = 0.0
    for camera in registry.VIEWS:
        exprs = (M.unicycle_field(camera), sp.Matrix(M.unicycle_hold(camera)), sp.Matrix(M.base_pose_of(camera)),
                 sp.Matrix(M.unicycle_posture(camera)))
        symbols = (*M.Q, *M.H0, *M.MOUNT, M.V, M.OMEGA, M.TAU, *M.QSTAR)
        f = sp.lambdify(symbols, [*exprs, sp.Matrix(M.unicycle_posture(camera)).jacobian(M.Q)], "mpmath")
        for _ in range(points):
            q, h0, mount = rng.uniform(-1, 1, 3) + (0, 0, 3), rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.5, 0.5, 3)
            u, tau, goal = rng.uniform(-1, 1, 2), rng.uniform(0, 1), rng.uniform(-1, 1, 3) + (0, 0, 3)
            want = [np.array(m.tolist(), dtype=float) for m in f(*q, *h0, *mount, *u, tau, *goal)]
            plant = dict(camera=camera, mount=mount, world_in_camera=h0)
            got = [unicycle.field(q, **plant), unicycle.hold(q, u, tau, **plant), unicycle.base_pose(q, **plant),
                   *unicycle.posture(q, goal, **plant)]
            for a, b in zip(got, want, strict=True):
                b = b.reshape(a.shape)
                worst = max(worst, float(np.max(np.abs(a - b) / (1 + np.abs(b)))))
    return worst


def _se3_geometry(rng) -> list[float]:
    """A random camera and sphere target: f, alpha, rho, a unit point and a unit tangent across it."""
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    t = np.cross(n, rng.normal(size=3))
    t /= np.linalg.norm(t)
    return [float(10 ** rng.uniform(-1, 3)), float(rng.uniform(0.05, 1.5)), float(10 ** rng.uniform(-2, 1)), *n, *t]


def _se3_model_points(rng, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(margin, mu): model coordinates uniform in D x (0, 1) x D x S^1; in the second half one of |a|, h (either
    end) and |b| moved to within margin = 1e-9..1e-3 of the model space's boundary (margin 1 elsewhere)."""
    r = np.sqrt(rng.uniform(0, 1, (n, 2)))
    ang = rng.uniform(0, 2 * np.pi, (n, 3))
    h = rng.uniform(0, 1, n)
    near = 10 ** rng.uniform(-9, -3, n)
    which = rng.integers(0, 4, n)
    edge = np.arange(n) >= n // 2
    r[:, 0] = np.where(edge & (which == 0), 1 - near, r[:, 0])
    h = np.where(edge & (which == 1), near, np.where(edge & (which == 2), 1 - near, h))
    r[:, 1] = np.where(edge & (which == 3), 1 - near, r[:, 1])
    mu = np.column_stack([r[:, 0] * np.cos(ang[:, 0]), r[:, 0] * np.sin(ang[:, 0]), h, r[:, 1] * np.cos(ang[:, 1]),
                          r[:, 1] * np.sin(ang[:, 1]), np.cos(ang[:, 2]), np.sin(ang[:, 2])])
    return np.where(edge, near, 1.0), mu


def _twist_derivative(mu_of, pose: np.ndarray, geo: list) -> np.ndarray:
    """d mu / d(v, w) (7 x 6) by central differences at 40 digits (the rotation's exponential to second order,
    exact to the step's cube): the reference for the generated J."""
    with mpmath.workdps(40):
        return _twist_derivative40(mu_of, pose, geo)


def _twist_derivative40(mu_of, pose: np.ndarray, geo: list) -> np.ndarray:
    step = mpmath.mpf(10) ** -15
    R0, p0 = mpmath.matrix([[_mp(pose[3 * r + c]) for c in range(3)] for r in range(3)]), list(map(_mp, pose[9:]))
    out = np.empty((7, 6))
    for j in range(6):
        ends = []
        for sign in (1, -1):
            e = [sign * step if k == j else 0 for k in range(6)]
            K = mpmath.matrix([[0, -e[5], e[4]], [e[5], 0, -e[3]], [-e[4], e[3], 0]])
            R = (mpmath.eye(3) + K + K * K / 2) * R0
            ends.append(mu_of([R[r, c] for r in range(3) for c in range(3)] + [p0[k] + e[k] for k in range(3)], geo))
        out[:, j] = [float((a - b) / (2 * step)) for a, b in zip(*ends, strict=True)]
    return out


def claim_se3_diffeomorphism(points: int, seed: int) -> tuple[bool, str]:
    """The sphere target's model coordinates are a diffeomorphism of V onto D x (0, 1) x D x S^1: on random
    cameras and targets, at model points uniform and near the boundary, the generated inverse lands in V, both
    round trips hold, the generated maps agree with 40 digits, and J has full rank (the least singular value of
    its 40-digit value far above rounding).  Near the boundary the maps' condition grows as 1 / margin (from the
    image as 1 / the outline's margin), so errors there are compared times that margin."""
    rng = np.random.default_rng(seed)
    exact = {name: mp_lambdify([args, S3.GEOMETRY], expr) for name, args, expr in (
        ("pose", S3.MU, S3.pose_from_model()), ("mu", S3.POSE, S3.model()),
        ("from_image", S3.ZETA, S3.model_from_image()), ("outline", S3.ZETA, S3.outline_margin()))}

    def at40(name, x, geo) -> np.ndarray:
        with mpmath.workdps(40):
            out = exact[name](list(map(_mp, x)), geo)
        return np.array([float(v) if isinstance(v, mpmath.mpf) else np.nan for v in np.atleast_1d(out)])

    image, model = Compiled("navservo_se3_image"), Compiled("navservo_se3_model")
    from_image, pose_of = Compiled("navservo_se3_model_from_image"), Compiled("navservo_se3_pose_from_model")
    worst = dict.fromkeys(("pose", "mu", "from_image", "round_trip", "jacobian"), 0.0)
    count = dict.fromkeys(("outside", "nonfinite", "rounded_out", "disagree", "rank"), 0)
    n_geo, each, least = 8, max(2, points // 8), np.inf
    for _ in range(n_geo):
        geo = np.array(_se3_geometry(rng))
        geo_mp = list(map(_mp, geo))
        margin, mu = _se3_model_points(rng, each)
        (H,) = pose_of(mu, geo)
        zeta, vis = image(H, geo)
        got_mu, J = model(H, geo)
        (img_mu,) = from_image(zeta, geo)
        count["outside"] += int((vis[:, 0] < 0.5).sum())
        count["nonfinite"] += int((~np.isfinite(np.hstack([H, zeta, got_mu, J]))).any(axis=1).sum())
        for i in range(each):
            distance = max(1.0, np.abs(H[i, 9:]).max())
            worst["pose"] = max(worst["pose"], np.abs(H[i] - at40("pose", mu[i], geo_mp)).max() / distance)
            worst["mu"] = max(worst["mu"], np.abs(got_mu[i] - at40("mu", H[i], geo_mp)).max() * margin[i])
            worst["round_trip"] = max(worst["round_trip"], np.abs(got_mu[i] - mu[i]).max() * margin[i])
            ref_img, outline = at40("from_image", zeta[i], geo_mp), at40("outline", zeta[i], geo_mp)[0]
            if np.isnan(img_mu[i]).any() or np.isnan(ref_img).any():
                count["rounded_out"] += 1     # the image rounded to double left the image set (at the outline)
                count["disagree"] += int(abs(outline) > 1e-12 and np.isnan(img_mu[i]).any() != np.isnan(ref_img).any())
            else:
                worst["from_image"] = max(worst["from_image"],
                                          np.abs(img_mu[i] - ref_img).max() * min(margin[i], outline))
            Ji, fd = J[i].reshape(7, 6), _twist_derivative(exact["mu"], H[i], geo_mp)
            error = np.abs(Ji - fd).max() / np.abs(fd).max()
            worst["jacobian"] = max(worst["jacobian"], error * margin[i])
            # full rank: the 40-digit derivative's least singular value (lengths in distances) far above rounding
            sv = np.linalg.svd(fd * np.r_[[distance] * 3, [1.0] * 3], compute_uv=False)
            count["rank"] += int(not sv[-1] / sv[0] > 1e3 * EPS)
            least = min(least, sv[-1] / sv[0])
    ok = (all(v == 0 for k, v in count.items() if k != "rounded_out") and worst["round_trip"] <= 1e-12
          and worst["pose"] <= 1e-13 and worst["mu"] <= 1e-12 and worst["from_image"] <= 1e-12
          and worst["jacobian"] <= 1e-11)
    return ok, (f"{n_geo} random cameras and targets, {each} model points each, half with one of |a|, h, |b| within "
                f"margin 1e-9..1e-3 of the boundary (errors there times the margin): the inverse lands in V at every "
                f"point ({count['outside']} outside, {count['nonfinite']} non-finite); mu(H(mu)) = mu to "
                f"{worst['round_trip']:.1e}; against 40 digits H(mu) to {worst['pose']:.1e} (lengths in the "
                f"distance), mu(H) to {worst['mu']:.1e}, mu from the image to {worst['from_image']:.1e} "
                f"({count['rounded_out']} images rounded out of the image set at the outline, {count['disagree']} "
                f"disagreeing beyond 1e-12 of it), J = d mu / d(v, w) to {worst['jacobian']:.1e}; J's least singular "
                f"value over its largest >= {least:.1e} ({count['rank']} points below 1e3 eps)")


def claim_se3_law(points: int, seed: int) -> tuple[bool, str]:
    """The SE(3) navigation function and its first-order law: symbolic facts about V's critical points, then the
    generated law against 40 digits."""
    mu, goal = S3.MU, S3.MU_STAR
    V = S3.potential()
    at_goal = dict(zip(mu, goal, strict=True))
    # the bounded factors' terms: h's derivative vanishes only at h* (its other factor is positive on (0, 1))
    h, hs = mu[2], goal[2]
    dh = sp.diff(V, h)
    h_fact = sp.simplify(dh - hs * (1 - hs) * (h - hs) * (h * (1 - hs) + hs * (1 - h)) / (h * (1 - h)) ** 2) == 0
    # a disc's term: grad = 2 (1 - |x*|^2) ((x - x*)(1 - |x|^2) + x |x - x*|^2) / (1 - |x|^2)^2, which vanishes
    # only at x*: else x* = lambda x with lambda > 1 and then |x*| = 1 / |x| > 1 (docs/se3.md)
    x, y, xs, ys = mu[0], mu[1], goal[0], goal[1]
    r2, d2 = x ** 2 + y ** 2, (x - xs) ** 2 + (y - ys) ** 2
    disc = all(sp.simplify(sp.diff(V, v) - 2 * (1 - xs ** 2 - ys ** 2) * ((v - vs) * (1 - r2) + v * d2) / (1 - r2) ** 2)
               == 0 for v, vs in ((x, xs), (y, ys)))
    # at the goal: V = 0, grad V = 0 and the Hessian on the tangent of the model space is 2 I (c on the circle)
    cx, cy = mu[5:]
    theta, theta_s = sp.symbols("theta theta_star", real=True)
    Vc = V.subs({cx: sp.cos(theta), cy: sp.sin(theta), goal[5]: sp.cos(theta_s), goal[6]: sp.sin(theta_s)})
    coords = [*mu[:5], theta]
    at = {**{m: g for m, g in at_goal.items() if m not in (cx, cy)}, theta: theta_s}
    hess = sp.hessian(Vc, coords).subs(at)
    hess_ok = sp.simplify(hess - 2 * sp.eye(6)) == sp.zeros(6) and sp.simplify(Vc.subs(at)) == 0
    turned = {**at, theta: theta_s + sp.pi}
    saddle = (sp.simplify(sp.diff(Vc, theta).subs(turned)) == 0
              and sp.simplify(sp.diff(Vc, theta, 2).subs(turned)) == -2)
    # the generated law: J u = mu' = -gain P grad_mu log(1 + V) and phi' = grad . u = -gain |P grad phi|^2 / (1 - phi)
    rng = np.random.default_rng(seed)
    law, model = Compiled("navservo_se3_law"), Compiled("navservo_se3_model")
    pose_of = Compiled("navservo_se3_pose_from_model")
    descent = mp_lambdify([S3.MU, S3.MU_STAR, [S3.GAIN]], S3.model_descent())
    rose, worst_rel = 0, 0.0
    for _ in range(8):
        geo = np.array(_se3_geometry(rng))
        _, mus = _se3_model_points(rng, 2)
        gain = float(10 ** rng.uniform(-1, 1))
        margin, pts = _se3_model_points(rng, max(2, points // 8))
        (H,) = pose_of(pts, geo)
        phi, omp, grad, u = law(H, geo, np.r_[mus[0], gain])
        got_mu, J = model(H, geo)
        J = J.reshape(-1, 7, 6)
        for i in range(len(pts)):
            with mpmath.workdps(40):
                want = np.array([float(v) for v in descent(list(map(_mp, got_mu[i])), list(map(_mp, mus[0])),
                                                           [_mp(gain)])])
            got = J[i] @ u[i]
            worst_rel = max(worst_rel, np.abs(got - want).max() / max(np.abs(want).max(), 1e-300) * margin[i])
            dphi = float(grad[i] @ u[i])
            rose += int(not dphi <= 0)
    ok = h_fact and disc and hess_ok and saddle and rose == 0 and worst_rel <= 1e-9
    return ok, (f"symbolic: h's term has no critical point but h* ({h_fact}), a disc's term none but its centre "
                f"({disc}), V = 0 with Hessian 2 I at the goal on the model space's tangent ({hess_ok}), the circle's "
                f"term a maximum at -c*, curvature -2 ({saddle}); 8 random cameras, targets, goals and gains, "
                f"{points // 8} poses each: J u = -gain P grad_mu log(1 + V) against 40 digits to {worst_rel:.1e} "
                f"(relative, times the boundary margin), phi' = grad . u > 0 at {rose}")


def _on_se3(pose: np.ndarray) -> list:
    """The double pose (R row-major, p) with R made orthonormal at 40 digits (two Newton steps
    R <- R (3 I - R^T R) / 2 from double's 1e-16)."""
    with mpmath.workdps(40):
        R = mpmath.matrix([[_mp(pose[3 * r + c]) for c in range(3)] for r in range(3)])
        for _ in range(2):
            R = R * (3 * mpmath.eye(3) - R.T * R) / 2
        return [R[r, c] for r in range(3) for c in range(3)] + [_mp(x) for x in pose[9:]]


def _orthonormal_geometry(geo: np.ndarray) -> list:
    """The double camera and target with the point and tangent made unit and orthogonal at 40 digits."""
    with mpmath.workdps(40):
        n = mpmath.matrix([_mp(x) for x in geo[3:6]])
        n /= mpmath.norm(n)
        t = mpmath.matrix([_mp(x) for x in geo[6:9]])
        t -= (t.T * n)[0] * n
        t /= mpmath.norm(t)
        return [_mp(x) for x in geo[:3]] + list(n) + list(t)


def _model_motion40(mu_of, pose, twist: np.ndarray, tau, geo: list) -> tuple[list, list, list]:
    """(mu', mu'', mu) along the plant's motion p'' = tau_v, w' = tau_w from (pose, twist), by central differences
    at 60 digits (the pose to second order in the step, its third-order terms odd and cancelling; the step's
    square 1e-40)."""
    with mpmath.workdps(60):
        step = mpmath.mpf(10) ** -20
        R0 = mpmath.matrix([[_mp(pose[3 * r + c]) for c in range(3)] for r in range(3)])
        ends = []
        for s in (step, -step, 0):
            w = [s * _mp(twist[3 + k]) + s * s / 2 * _mp(tau[3 + k]) for k in range(3)]
            K = mpmath.matrix([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
            R = (mpmath.eye(3) + K + K * K / 2 + K * K * K / 6) * R0
            p = [_mp(pose[9 + k]) + s * _mp(twist[k]) + s * s / 2 * _mp(tau[k]) for k in range(3)]
            ends.append(mu_of([R[r, c] for r in range(3) for c in range(3)] + p, geo))
        return [(a - b) / (2 * step) for a, b, _ in zip(*ends, strict=True)], [
            (a + b - 2 * c) / step ** 2 for a, b, c in zip(*ends, strict=True)], ends[2]


def claim_se3_energy(points: int, seed: int) -> tuple[bool, str]:
    """The SE(3) second-order law: symbolically, its model acceleration mu'' = P (-gain grad U - K_d mu'), U =
    log(1 + V), on the model space (c on the unit circle, so mu' has c' = lambda (-c_y, c_x) and mu'' adds the
    circle's -lambda^2 c) makes E = |mu'|^2 / 2 + gain U fall at -K_d |mu'|^2.  Then, on random problems and
    states: the derivation's tau at 40 digits, fed to the plant (v, w)' = tau, moves the model coordinates with
    that mu'' (its tangent part, by 60-digit central differences), and the generated tau and energy agree with
    their 40-digit values.  Near the boundary (h = 1: the sphere filling the view) mu depends on the pose at
    1 / margin, so tau's rounding in double moves mu'' by up to 1 / margin^2 of it: the generated tau is compared
    in the twist, times the margin."""
    mu, g = sp.Matrix(S3.MU), sp.Matrix(sp.symbols("g0:7", real=True))
    lam, gain, kd, t = sp.Symbol("lambda", real=True), S3.GAIN, S3.DAMPING, sp.Symbol("t", real=True)
    rate = sp.Matrix([*S3.MU_RATE[:5], -lam * mu[6], lam * mu[5]])                    # tangent: c . c' = 0
    along = -mu[6] * (gain * g[5] + kd * rate[5]) + mu[5] * (gain * g[6] + kd * rate[6])
    accel = sp.Matrix([-(gain * g[i] + kd * rate[i]) for i in range(5)] + [mu[6] * along, -mu[5] * along])
    circle = lam ** 2 * sp.Matrix([0] * 5 + [mu[5], mu[6]])                          # the circle's own curvature
    on_circle = {mu[5]: (1 - t ** 2) / (1 + t ** 2), mu[6]: 2 * t / (1 + t ** 2)}
    edot = rate.dot(accel - circle) + gain * g.dot(rate) + kd * rate.dot(rate)
    identity = sp.cancel(edot.subs(on_circle)) == 0
    # ... and the derivation's model acceleration is that one with g = grad log(1 + V)
    U = sp.log(1 + S3.potential())
    grad_u = {gi: sp.diff(U, m) for gi, m in zip(g, S3.MU, strict=True)}
    identity = identity and all(sp.simplify(d - a.xreplace(grad_u)) == 0 for d, a in zip(
        S3.model_rate_descent(S3.MU, list(rate)), accel, strict=True))
    if not identity:
        return False, "symbolic: dE/dt = -K_d |mu'|^2 fails for the derivation's model acceleration"
    rng = np.random.default_rng(seed + 14)
    law, model, pose_of = (Compiled(f"navservo_se3_{n}") for n in ("second_order", "model", "pose_from_model"))
    mu_of = mp_lambdify([S3.POSE, S3.GEOMETRY], S3.model())
    steps, _, energy_expr, tau_expr = S3.second_order_law()
    exact = mp_program([*S3.POSE, *S3.TWIST, *S3.GEOMETRY, *S3.GOAL2], steps, [energy_expr, *tau_expr])
    descent = mp_lambdify([S3.MU, S3.MU_RATE, S3.MU_STAR, [S3.GAIN, S3.DAMPING]], S3.model_rate_descent())
    worst = dict.fromkeys(("accel", "tau", "energy"), 0.0)
    n_geo, each = 8, max(2, points // 8)
    for _ in range(n_geo):
        geo = np.array(_se3_geometry(rng))
        geo_mp = _orthonormal_geometry(geo)
        _, goal = _se3_model_points(rng, 2)
        gain_k, damping_k = float(10 ** rng.uniform(-1, 1)), float(10 ** rng.uniform(-1, 1))
        margin, pts = _se3_model_points(rng, each)
        (H,) = pose_of(pts, geo)
        _, J = model(H, geo)
        twists = rng.normal(size=(each, 6))
        twists[:, :3] *= np.abs(H[:, 9:]).max(axis=1, keepdims=True)        # v in the target's distance
        twists /= np.linalg.norm(np.einsum("nij,nj->ni", J.reshape(-1, 7, 6), twists), axis=1)[:, None]  # |mu'| = 1
        goal_input = np.r_[goal[0], gain_k, damping_k]
        _, energy, tau = law(np.hstack([H, twists]), geo, goal_input)
        for i in range(each):
            with mpmath.workdps(40):
                pose = _on_se3(H[i])
                out = exact(*pose, *map(_mp, twists[i]), *geo_mp, *map(_mp, goal_input))
                rate, moved, at = _model_motion40(mu_of, pose, twists[i], out[1:], geo_mp)
                want = descent(at, rate, list(map(_mp, goal[0])), [_mp(gain_k), _mp(damping_k)])
                along = mpmath.matrix([-at[6], at[5]])
                miss = [moved[k] - want[k] for k in range(5)] + [
                    (along[0] * (moved[5] - want[5]) + along[1] * (moved[6] - want[6])) * along[j] for j in (0, 1)]
                scale = max(abs(w) for w in want)
                worst["accel"] = max(worst["accel"], float(max(abs(m) for m in miss) / scale))
                tau40 = np.array([float(x) for x in out[1:]])
                e40 = float(out[0])
            worst["tau"] = max(worst["tau"], np.abs(tau[i] - tau40).max() / np.abs(tau40).max() * margin[i])
            worst["energy"] = max(worst["energy"], abs(energy[i, 0] - e40) / abs(e40) * margin[i])
    ok = bool(identity and worst["accel"] <= 1e-18 and worst["tau"] <= 1e-9 and worst["energy"] <= 1e-12)
    return ok, (f"symbolic: dE/dt = -K_d |mu'|^2 for any grad U, gain and K_d, and the derivation's mu'' is that law's "
                f"with U = log(1 + V) ({identity}); {n_geo} random cameras, "
                f"targets, goals, gains and dampings, {each} states each (half near the boundary, |mu'| = 1): under "
                f"the derivation's tau the plant moves mu'' = P (-gain grad log(1 + V) - K_d mu') to "
                f"{worst['accel']:.1e} (relative, 40 digits); the generated tau agrees with 40 digits to "
                f"{worst['tau']:.1e} and its energy to {worst['energy']:.1e} (relative, times the boundary margin)")


def claims(points: int, seed: int) -> list[tuple[str, Callable[[], tuple[bool, str]]]]:
    small = max(20, points // 50)
    return [
        ("1. det Dc = -f^3 (pi1-pi2)(pi1-pi3)(pi2-pi3) v / prod d_i2^2: c is a local diffeomorphism iff v != 0",
         claim_det_dc),
        ("2. Facts B.1 and B.2", claim_facts_b),
        ("3. closed-form inverse: c o c^-1 = id on I, c^-1 o c = id on V", lambda: claim_inverse(small, seed)),
        ("4. stable phi = sigma o phi~, stable grad = D psi^T D c^T D b^T grad phi_bar",
         lambda: claim_stable_forms(small, seed)),
        ("5. compiled phi, 1 - phi, grad agree with 50-digit SymPy", lambda: claim_compiled(points, seed)),
        ("6. Hessian of phi at the goal is positive definite", lambda: claim_hessian(max(10, small // 4), seed)),
        ("7. the image metric is positive definite on V and its first-order law follows the image gradient flow",
         lambda: claim_image_metric(small, seed)),
        ("8. the second-order image law never increases its energy", claim_image_energy),
        ("9. the image servo's held command keeps the body in V, never increases phi (first order), and never "
         "increases the energy but by braking to rest within the period (second order)",
         lambda: claim_discrete_time(points, seed)),
        ("10. a model within 1/sqrt(cond G) of the true L keeps the first-order image law descending",
         lambda: claim_robust_descent(small, seed)),
        ("11. the unicycle's field has no slip and full rank, its projected law and its hybrid's across mode never "
         "increase phi, and the second-order base's law never increases its energy",
         claim_unicycle),
        ("12. the sphere target's model coordinates are a diffeomorphism of V onto D x (0, 1) x D x S^1: the inverse "
         "lands in V, both round trips are exact and d mu / d(v, w) has full rank", lambda: claim_se3_diffeomorphism(
             max(200, small), seed)),
        ("13. the SE(3) navigation function's only critical points are the goal (Hessian 2 I) and one saddle, and "
         "its first-order law moves the model coordinates down the barrier's gradient, so phi never increases",
         lambda: claim_se3_law(max(200, small), seed)),
        ("14. the SE(3) second-order law moves the model coordinates as a damped mechanical system on the barrier, "
         "so its energy |mu'|^2 / 2 + gain log(1 + V) never increases and no start of finite energy leaves V",
         lambda: claim_se3_energy(max(80, small), seed)),
    ]


def run(points: int = 10_000, seed: int = 0, progress: bool | None = None) -> bool:
    """Check every claim, a line each; while one runs its title is on stderr (``parallel.Status``)."""
    all_ok = True
    status = Status("verify", progress)
    for title, check in claims(points, seed):
        t0 = time.perf_counter()
        status(title)
        try:
            ok, how = check()
        except Exception as exc:  # a claim that cannot be evaluated has failed
            ok, how = False, f"error: {type(exc).__name__}: {exc}"
        status.clear()
        all_ok &= ok
        print(f"[{'PASS' if ok else 'FAIL'}] {title}\n       {how} ({time.perf_counter() - t0:.1f} s)", flush=True)
    print("all claims hold" if all_ok else "SOME CLAIMS FAILED")
    return all_ok
