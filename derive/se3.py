"""The SymPy model of the six-degree-of-freedom problem: a pinhole camera and a sphere target.

After Cowan & Chang ("Geometric visual servoing", the sphere marked with a point and a tangent
vector there); the formulas are this module's own reconstruction (NOTES).  The camera looks along
+z with a circular view of half-angle alpha; the target is a sphere of radius rho whose frame sits
at its centre, marked at the unit normal n0 (its frame) with a unit tangent t0 there (t0 . n0 = 0).
A pose H = (R, p) is the target frame in the camera frame.

* ``image``: what the camera shows, zeta = (s, beta, m, tau): the image s = f (d_x, d_y) / d_z of the
  direction d = p / |p| to the centre, the sphere's angular radius beta = asin(rho / |p|), the
  marked point's image m, and the unit image direction tau of the tangent there.
* V, the visible set: the sphere in front of the camera and wholly inside the view cone
  (angle(d, z) + beta < alpha), the marked point on its near side (n . d < -sin beta, n = R n0).
* ``model``: the change of coordinates onto the model space D x (0, 1) x D x S^1 (D the open unit
  disc), mu = (a, h, b, c): a = (d_x, d_y) / sin(alpha - beta), h = beta / alpha, b = the normal's
  part across d over cos beta in the frame E = Rot(z -> d), c = the tangent in that frame carried
  to n by Rot(-d -> n).  ``pose_from_model`` is its inverse in closed form; ``model_from_image`` the
  same coordinates from the image alone (the centre from s and beta, the normal by back-projecting
  m onto the sphere's near side, the tangent from tau).
* ``model_jacobian``: d mu / d(v, w) for the target's velocity in the camera frame, p' = v,
  R' = [w]x R (the twist every SE(3) law commands).

Rot(u -> w) is the least rotation taking the unit u to the unit w, I + [k]x + [k]x^2 / (1 + u . w)
with k = u x w: smooth wherever u . w > -1, so on all of V (d_z > 0 and -d . n > sin beta > 0).
"""

from __future__ import annotations

import sympy as sp
from sympy.codegen.cfunctions import log1p

#: The pose input: R row-major, then p.
POSE = sp.symbols("r11 r12 r13 r21 r22 r23 r31 r32 r33 px py pz", real=True)
#: Camera and target, in the order of the generated functions' ``target`` input.
F, ALPHA, RHO = sp.symbols("f alpha rho", positive=True)
N0 = sp.symbols("n0x n0y n0z", real=True)
T0 = sp.symbols("t0x t0y t0z", real=True)
GEOMETRY = (F, ALPHA, RHO, *N0, *T0)
#: The image features zeta and the model coordinates mu, as generated inputs.
ZETA = sp.symbols("s_x s_y beta m_x m_y tau_x tau_y", real=True)
MU = sp.symbols("a_x a_y h b_x b_y c_x c_y", real=True)
#: The twist (v, w) of the target in the camera frame.
TWIST = sp.symbols("v_x v_y v_z w_x w_y w_z", real=True)


def _norm(v: sp.Matrix) -> sp.Expr:
    return sp.sqrt(v.dot(v))


def skew(k: sp.Matrix) -> sp.Matrix:
    return sp.Matrix([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])


def least_rotation(u: sp.Matrix, w: sp.Matrix) -> sp.Matrix:
    """Rot(u -> w) for unit u, w with u . w > -1."""
    k = u.cross(w)
    K = skew(k)
    return sp.eye(3) + K + K * K / (1 + u.dot(w))


def pose(values=POSE) -> tuple[sp.Matrix, sp.Matrix]:
    """(R, p) of the pose input."""
    return sp.Matrix(3, 3, list(values[:9])), sp.Matrix(values[9:12])


def _centre_frame(d: sp.Matrix) -> tuple[sp.Matrix, sp.Matrix]:
    """(e1, e2): the camera's x and y turned by Rot(z -> d), a frame across d."""
    E = least_rotation(sp.Matrix([0, 0, 1]), d)
    return E[:, 0], E[:, 1]


def _tangent_frame(d: sp.Matrix, n: sp.Matrix, e1: sp.Matrix, e2: sp.Matrix) -> tuple[sp.Matrix, sp.Matrix]:
    """(f1, f2): e1 and e2 carried from -d to n by Rot(-d -> n), a frame of the plane across n."""
    G = least_rotation(-d, n)
    return G * e1, G * e2


def image(values=POSE, f=F, rho=RHO, n0=N0, t0=T0) -> list[sp.Expr]:
    """zeta = (s_x, s_y, beta, m_x, m_y, tau_x, tau_y) of the pose."""
    R, p = pose(values)
    n, t = R * sp.Matrix(n0), R * sp.Matrix(t0)
    P = p + rho * n
    g = sp.Matrix([t[0] * P[2] - P[0] * t[2], t[1] * P[2] - P[1] * t[2]])
    gn = _norm(g)
    return [f * p[0] / p[2], f * p[1] / p[2], sp.asin(rho / _norm(p)),
            f * P[0] / P[2], f * P[1] / P[2], g[0] / gn, g[1] / gn]


def visible(values=POSE, alpha=ALPHA, rho=RHO, n0=N0) -> sp.Basic:
    """V: the sphere in front, inside the view cone, and the marked point on its near side."""
    R, p = pose(values)
    dist = _norm(p)
    n = R * sp.Matrix(n0)
    beta = sp.asin(rho / dist)
    return sp.And(sp.StrictGreaterThan(dist, rho), sp.StrictGreaterThan(p[2], 0),
                  sp.StrictLessThan(sp.atan2(sp.sqrt(p[0] ** 2 + p[1] ** 2), p[2]) + beta, alpha),
                  sp.StrictLessThan(n.dot(p), -rho))


def _coordinates(d, beta, n, t, alpha=ALPHA) -> list[sp.Expr]:
    e1, e2 = _centre_frame(d)
    f1, f2 = _tangent_frame(d, n, e1, e2)
    cb = sp.cos(beta)
    wide = sp.sin(alpha - beta)
    return [d[0] / wide, d[1] / wide, beta / alpha, n.dot(e1) / cb, n.dot(e2) / cb, t.dot(f1), t.dot(f2)]


def model(values=POSE, alpha=ALPHA, rho=RHO, n0=N0, t0=T0) -> list[sp.Expr]:
    """mu = (a_x, a_y, h, b_x, b_y, c_x, c_y) of the pose."""
    R, p = pose(values)
    dist = _norm(p)
    return _coordinates(p / dist, sp.asin(rho / dist), R * sp.Matrix(n0), R * sp.Matrix(t0), alpha)


def model_from_image(zeta=ZETA, f=F, alpha=ALPHA) -> list[sp.Expr]:
    """mu from the image alone: the centre's direction d from s, the normal n from the ray through m meeting
    the sphere's near side, the tangent the direction across n whose image is tau.

    Stable forms: the angle theta between the rays through s and m comes from u x w = u x (w - u), the
    image difference m - s taken exactly; the sphere's centre and size never appear, since n follows from
    sin(gamma + theta) = sin theta / sin beta (gamma the angle of n from -d), and the tangent from the unit
    ray alone (r . n = -cos(gamma + theta))."""
    sx, sy, beta, mx, my, tx, ty = zeta
    u = sp.Matrix([sx / f, sy / f, 1])
    w = sp.Matrix([mx / f, my / f, 1])
    nu, nw = _norm(u), _norm(w)
    d = u / nu
    c = u.cross(sp.Matrix([(mx - sx) / f, (my - sy) / f, 0]))       # = u x w, without cancellation
    sin_t = _norm(c) / (nu * nw)
    cos_t = u.dot(w) / (nu * nw)
    sb = sp.sin(beta)
    x = sin_t / sb                                                  # sin(gamma + theta)
    root = sp.sqrt(1 - x ** 2)                                      # cos(gamma + theta)
    cos_g = root * cos_t + x * sin_t
    sin_g_over_sin_t = cos_t / sb - root
    n = -cos_g * d + sin_g_over_sin_t / (nu * nw) * c.cross(d)
    r = w / nw
    w3 = sp.Matrix([tx, ty, 0])
    t = w3 + w3.dot(n) / root * r      # in the plane of the ray and tau, across n, imaged along +tau
    t = t / _norm(t)
    return _coordinates(d, beta, n, t, alpha)


def outline_margin(zeta=ZETA, f=F) -> sp.Expr:
    """1 - sin theta / sin beta: how far inside the sphere's disc the ray through m lies (0 on the outline,
    where the meeting with the near side turns with the square root of this margin)."""
    sx, sy, beta, mx, my, _, _ = zeta
    u = sp.Matrix([sx / f, sy / f, 1])
    w = sp.Matrix([mx / f, my / f, 1])
    c = u.cross(sp.Matrix([(mx - sx) / f, (my - sy) / f, 0]))
    return 1 - _norm(c) / (_norm(u) * _norm(w) * sp.sin(beta))


def image_valid(zeta=ZETA, f=F, alpha=ALPHA) -> sp.Basic:
    """Where model_from_image means something, the image of a pose in V: the sphere's disc inside the view,
    the ray through m inside the disc (it meets the near side, not the outline), and a tangent direction."""
    sx, sy, beta, mx, my, tx, ty = zeta
    facing = sx * mx / f ** 2 + sy * my / f ** 2 + 1                  # u . w: the two rays within 90 degrees
    in_view = sp.StrictLessThan(sp.atan(sp.sqrt(sx ** 2 + sy ** 2) / f) + beta, alpha)
    return sp.And(sp.StrictGreaterThan(beta, 0), in_view,
                  sp.StrictGreaterThan(facing, 0), sp.StrictGreaterThan(outline_margin(zeta, f), 0),
                  sp.StrictGreaterThan(tx ** 2 + ty ** 2, 0))


def pose_from_model(mu=MU, alpha=ALPHA, rho=RHO, n0=N0, t0=T0) -> list[sp.Expr]:
    """The inverse of ``model``: the pose (R row-major, p) with coordinates mu (c taken as a direction)."""
    ax, ay, h, bx, by, cx, cy = mu
    beta = alpha * h
    wide = sp.sin(alpha - beta)
    d = sp.Matrix([ax * wide, ay * wide, sp.sqrt(1 - (ax ** 2 + ay ** 2) * wide ** 2)])
    p = rho / sp.sin(beta) * d
    e1, e2 = _centre_frame(d)
    cb = sp.cos(beta)
    n = cb * (bx * e1 + by * e2) - sp.sqrt(1 - (bx ** 2 + by ** 2) * cb ** 2) * d
    f1, f2 = _tangent_frame(d, n, e1, e2)
    cn = sp.sqrt(cx ** 2 + cy ** 2)
    t = (cx * f1 + cy * f2) / cn
    n0, t0 = sp.Matrix(n0), sp.Matrix(t0)
    R = sp.Matrix.hstack(n, t, n.cross(t)) * sp.Matrix.hstack(n0, t0, n0.cross(t0)).T
    return [*R, *p]


def model_valid(mu=MU) -> sp.Basic:
    """The model space: |a| < 1, 0 < h < 1, |b| < 1, c != 0."""
    ax, ay, h, bx, by, cx, cy = mu
    return sp.And(sp.StrictLessThan(ax ** 2 + ay ** 2, 1), sp.StrictGreaterThan(h, 0), sp.StrictLessThan(h, 1),
                  sp.StrictLessThan(bx ** 2 + by ** 2, 1), sp.StrictGreaterThan(cx ** 2 + cy ** 2, 0))


def generators(values=POSE, twist=TWIST) -> list[sp.Expr]:
    """The pose's velocity (R', p') under the twist: p' = v, R' = [w]x R."""
    R, _ = pose(values)
    v, w = sp.Matrix(twist[:3]), sp.Matrix(twist[3:])
    return [*(skew(w) * R), *v]


def model_jacobian(values=POSE, alpha=ALPHA, rho=RHO, n0=N0, t0=T0) -> sp.Matrix:
    """d mu / d(v, w) (7 x 6): mu' = J (v, w)."""
    mu = sp.Matrix(model(values, alpha, rho, n0, t0))
    rate = sp.Matrix(generators(values)).jacobian(TWIST)           # (12 x 6), linear in the twist
    return mu.jacobian(list(values)) * rate


# ---- the navigation function on the model space ------------------------------------------------------------
#: The goal's model coordinates mu* and the law's gain, as the generated functions' ``goal`` input.
MU_STAR = sp.symbols("a_x_star a_y_star h_star b_x_star b_y_star c_x_star c_y_star", real=True)
GAIN = sp.Symbol("gain", positive=True)
GOAL = (*MU_STAR, GAIN)


def _disc_term(x, y, xs, ys):
    """(1 - |x*|^2) |x - x*|^2 / (1 - |x|^2): cosh of the hyperbolic distance to x* in the Poincare disc, less 1,
    scaled to curvature 2 at x*: its one critical point is x*, and it grows without bound at the rim."""
    return (1 - xs ** 2 - ys ** 2) * ((x - xs) ** 2 + (y - ys) ** 2) / (1 - x ** 2 - y ** 2)


def potential(mu=MU, goal=MU_STAR) -> sp.Expr:
    """V(mu) = the discs' terms for a and b, h* (1 - h*) (h - h*)^2 / (h (1 - h)) for h, 2 (1 - c . c*) for c.

    A sum of one term per factor of D x (0, 1) x D x S^1, each with one critical point on its factor but the
    circle's (a maximum at -c*): V's critical points are the goal (a minimum, Hessian 2 I) and one saddle,
    (a*, h*, b*, -c*).  Each bounded factor's term grows without bound at its boundary, so phi = V / (1 + V)
    is 1 there and a navigation function of the model space but for that saddle, whose stable set c = -c*
    has measure zero (the circle allows no better: it is not contractible)."""
    ax, ay, h, bx, by, cx, cy = mu
    axs, ays, hs, bxs, bys, cxs, cys = goal
    return (_disc_term(ax, ay, axs, ays) + hs * (1 - hs) * (h - hs) ** 2 / (h * (1 - h))
            + _disc_term(bx, by, bxs, bys) + 2 * (1 - cx * cxs - cy * cys))


def model_descent(mu=MU, goal=MU_STAR, gain=GAIN) -> list[sp.Expr]:
    """mu' = -gain P grad_mu log(1 + V) = -gain P grad_mu phi / (1 - phi): the barrier's gradient flow in the
    model coordinates, P projecting c's part onto the circle's tangent."""
    V = potential(mu, goal)
    g = [sp.diff(V, m) / (1 + V) for m in mu]
    cx, cy = mu[5:]
    along = -cy * g[5] + cx * g[6]                  # the tangent (-c_y, c_x)'s share
    return [-gain * gi for gi in g[:5]] + [gain * cy * along, -gain * cx * along]


def twist_of_model_rate(mu=MU, alpha=ALPHA, rho=RHO, n0=N0, t0=T0) -> sp.Matrix:
    """K(mu) (6 x 7): the target's twist (v, w) in the camera frame that moves the pose's model coordinates at
    mu' (tangent to the model space): v = p', [w]x = R' R^T along pose_from_model.  J K = P on the tangent."""
    pose_rows = pose_from_model(mu, alpha, rho, n0, t0)
    R = sp.Matrix(3, 3, pose_rows[:9])
    dH = sp.Matrix(pose_rows).jacobian(list(mu))                  # (12 x 7)
    rows = []
    for j in range(7):
        Rdot = sp.Matrix(3, 3, list(dH[:9, j]))
        W = Rdot * R.T
        rows.append([*dH[9:, j], W[2, 1], W[0, 2], W[1, 0]])
    return sp.Matrix(rows).T


def law(values=POSE, alpha=ALPHA, rho=RHO, n0=N0, t0=T0, goal=MU_STAR, gain=GAIN):
    """(steps, phi, 1 - phi, grad, u) at the pose: the model coordinates as named steps, phi = V / (1 + V) and
    1 - phi = 1 / (1 + V), grad = J^T grad_mu phi (the gradient in the twist), and the first-order law
    u = K(mu) mu' (the twist under which mu follows ``model_descent``: phi' = -gain |P grad_mu phi|^2 / (1 - phi))."""
    steps = list(zip(MU, model(values, alpha, rho, n0, t0), strict=True))
    V = potential(MU, goal)
    J = model_jacobian(values, alpha, rho, n0, t0)
    grad_mu = sp.Matrix([sp.diff(V, m) / (1 + V) ** 2 for m in MU])
    u = twist_of_model_rate(MU, alpha, rho, n0, t0) * sp.Matrix(model_descent(MU, goal, gain))
    return steps, V / (1 + V), 1 / (1 + V), list(J.T * grad_mu), list(u)


# ---- the classical laws' features ----------------------------------------------------------------------------
def features(values=POSE, f=F, rho=RHO, n0=N0, t0=T0) -> list[sp.Expr]:
    """The six image features of classical IBVS on the sphere target: s (2), beta, m (2) and the tangent's image
    angle psi = atan2(tau_y, tau_x)."""
    z = image(values, f, rho, n0, t0)
    return [*z[:5], sp.atan2(z[6], z[5])]


def interaction(values=POSE, f=F, rho=RHO, n0=N0, t0=T0) -> sp.Matrix:
    """L = d features / d(v, w) (6 x 6) for the target's twist in the camera frame (p' = v, R' = [w]x R)."""
    rate = sp.Matrix(generators(values)).jacobian(TWIST)
    return sp.Matrix(features(values, f, rho, n0, t0)).jacobian(list(values)) * rate


# ---- the second-order law ------------------------------------------------------------------------------------
#: The model velocity mu' and acceleration mu'' (named steps of the second-order law), and its damping.
MU_RATE = sp.symbols("a_x_rate a_y_rate h_rate b_x_rate b_y_rate c_x_rate c_y_rate", real=True)
MU_ACCELERATION = sp.symbols("a_x_acc a_y_acc h_acc b_x_acc b_y_acc c_x_acc c_y_acc", real=True)
DAMPING = sp.Symbol("damping", positive=True)
GOAL2 = (*MU_STAR, GAIN, DAMPING)


def second_derivatives(outputs, variables, rates, accelerations, prefix: str):
    """Forward differentiation to second order along the curve x(e) = x + e x' + e^2 / 2 x'': the chain rule
    applied step by step to the common-subexpression graph of ``outputs``, so that its size grows with the
    graph and not with the expression tree (differentiating pose_from_model twice as a tree is 10^7 operations).

    Returns (steps, values, firsts, seconds): the named steps (symbol, rhs) in order, and for each output its
    value, d/de and d^2/de^2 at e = 0."""
    replacements, reduced = sp.cse(list(outputs), symbols=sp.numbered_symbols(prefix, real=True), order="none")
    first = dict(zip(variables, rates, strict=True))
    second = dict(zip(variables, accelerations, strict=True))
    steps = []

    def rates_of(e):
        free = [s for s in e.free_symbols if s in first]
        d1 = sp.Add(*[sp.diff(e, s) * first[s] for s in free])
        d2 = sp.Add(*[sp.diff(e, s) * second[s] for s in free],
                    *[sp.diff(e, s, r) * first[s] * first[r] for s in free for r in free])
        return d1, d2

    for sym, rhs in replacements:
        d1, d2 = rates_of(rhs)
        s1, s2 = sp.Symbol(f"{sym.name}_d", real=True), sp.Symbol(f"{sym.name}_dd", real=True)
        steps += [(sym, rhs), (s1, d1), (s2, d2)]
        first[sym], second[sym] = s1, s2
    derivs = [rates_of(e) for e in reduced]
    return steps, reduced, [d for d, _ in derivs], [d for _, d in derivs]


def first_derivatives(outputs, variables, prefix: str):
    """The Jacobian d outputs / d variables by forward differentiation: the chain rule applied step by step to the
    common-subexpression graph of ``outputs`` (as ``second_derivatives``), one derivative step per step and
    variable.  Returns (steps, values, jacobian): the named steps in order, each output's value, and the rows of
    its derivatives (a list per output)."""
    replacements, reduced = sp.cse(list(outputs), symbols=sp.numbered_symbols(prefix, real=True), order="none")
    known = {v: [sp.Integer(int(j == i)) for j in range(len(variables))] for i, v in enumerate(variables)}
    steps = []

    def derivative(e):
        free = [s for s in e.free_symbols if s in known]
        parts = [(sp.diff(e, s), known[s]) for s in free]
        return [sp.Add(*[d * row[j] for d, row in parts]) for j in range(len(variables))]

    for sym, rhs in replacements:
        steps.append((sym, rhs))
        row = []
        for j, d in enumerate(derivative(rhs)):
            name = sp.Symbol(f"{sym.name}_d{j}", real=True)
            if d != 0:
                steps.append((name, d))
            row.append(name if d != 0 else sp.Integer(0))
        known[sym] = row
    return steps, reduced, [derivative(e) for e in reduced]


def pose_from_image(zeta=ZETA, f=F, alpha=ALPHA, rho=RHO, n0=N0, t0=T0):
    """(steps, pose, D): the pose the image zeta shows (pose_from_model of model_from_image) and D = its twist per
    unit of zeta (6 x 7: the rows (v, w) with v = dp / d zeta, [w]x = (dR / d zeta) R^T), the read's sensitivity
    to image errors (a filter's measurement covariance is D Sigma_zeta D^T)."""
    rows = pose_from_model(model_from_image(zeta, f, alpha), alpha, rho, n0, t0)
    steps, values, jac = first_derivatives(rows, list(zeta), "_pi")
    R = sp.Matrix(3, 3, values[:9])
    D = []
    for j in range(len(zeta)):
        W = sp.Matrix(3, 3, [jac[k][j] for k in range(9)]) * R.T
        D.append([jac[9][j], jac[10][j], jac[11][j], W[2, 1], W[0, 2], W[1, 0]])
    return steps, values, sp.Matrix(D).T


def model_rate_descent(mu=MU, rate=MU_RATE, goal=MU_STAR, gain=GAIN, damping=DAMPING) -> list[sp.Expr]:
    """mu'' = P (-gain grad_mu log(1 + V) - damping mu'): the damped mechanical system on the barrier in the model
    coordinates, P projecting c's part onto the circle's tangent (the circle's own curvature is pose_from_model's,
    which reads c as a direction)."""
    V = potential(mu, goal)
    g = [gain * sp.diff(V, m) / (1 + V) + damping * r for m, r in zip(mu, rate, strict=True)]
    cx, cy = mu[5:]
    along = -cy * g[5] + cx * g[6]
    return [-gi for gi in g[:5]] + [cy * along, -cx * along]


def second_order_law(values=POSE, twist=TWIST, alpha=ALPHA, rho=RHO, n0=N0, t0=T0, goal=MU_STAR, gain=GAIN,
                     damping=DAMPING):
    """(steps, phi, energy, tau) at the pose and twist (v, w) of the second-order plant (v, w)' = tau.

    The law makes the model coordinates follow ``model_rate_descent``: tau = (p'', w') along the pose of the model
    curve with mu' = J (v, w) and that mu'', i.e. K(mu) mu'' + K'(mu) mu'.  Its energy E = |mu'|^2 / 2 + gain log(1 + V)
    has E' = -damping |mu'|^2 <= 0 (mu' is tangent to the model space), so log(1 + V) <= E(0) / gain: every start with
    a finite energy stays in V, phi <= 1 - exp(-E(0) / gain)."""
    mu = model(values, alpha, rho, n0, t0)
    J = model_jacobian(values, alpha, rho, n0, t0)
    rate = J * sp.Matrix(twist)
    steps = list(zip(MU, mu, strict=True)) + list(zip(MU_RATE, rate, strict=True))
    steps += list(zip(MU_ACCELERATION, model_rate_descent(MU, MU_RATE, goal, gain, damping), strict=True))
    chain, H, H1, H2 = second_derivatives(pose_from_model(MU, alpha, rho, n0, t0), MU, MU_RATE, MU_ACCELERATION,
                                          "_pm")
    steps += chain
    R, R1, R2 = (sp.Matrix(3, 3, list(M[:9])) for M in (H, H1, H2))
    W = R2 * R.T + R1 * R1.T                                     # d/dt (R' R^T) = [w']x
    V = potential(MU, goal)
    energy = sum(r ** 2 for r in MU_RATE) / 2 + gain * log1p(V)
    return steps, V / (1 + V), energy, [*H2[9:], W[2, 1], W[0, 2], W[1, 0]]
