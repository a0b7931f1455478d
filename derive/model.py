"""The SymPy model of Cowan & Koditschek, sections 2.1-2.2.

Every map of the paper is a function here: psi (eq. 2), the camera gamma (eq. 4),
the facing function v (eq. 6), the sensor c (eq. 9), the blow-up b (eq. 11) and the
navigation function phi = sigma o phi~ o b o c o psi (eqs. 13-16).  Two forms of phi
are derived:

* ``naive``: the paper's formulas as written.  Exact in exact arithmetic; it is the
  high-precision reference and the thing the proofs in ``verify`` are about.
* ``stable``: the same function rearranged for double precision (NOTES): image
  differences from the facing function instead of subtraction, each y_j - y_i a product
  of positive factors, log D = 2 sum log(y_j - y_i), phi and 1 - phi through a soft-plus
  of t = k log N - log D (or, for integer k, closed forms without cancellation), and the
  gradient with D factored out.  This is what is generated as C.

All physical quantities are symbols, so one generated function serves every camera,
edge, goal and k.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.codegen.cfunctions import expm1, log1p

from navservo import registry

Q = sp.symbols("theta x y", real=True)
QDOT = sp.symbols("theta_dot x_dot y_dot", real=True)
F, ALPHA = sp.symbols("f alpha", positive=True)
PI = sp.symbols("pi1 pi2 pi3", real=True)
H0 = sp.symbols("h0_theta h0_x h0_y", real=True)
TE = sp.symbols("te_theta te_x te_y", real=True)
YSTAR = sp.symbols("ystar1 ystar2 ystar3", real=True)
K = sp.Symbol("k", positive=True)
Z = sp.symbols("z1 z2 z3", real=True)

#: Geometry parameters, in the order of the generated functions' ``geometry`` input.
GEOMETRY = (F, ALPHA, *PI, *H0, *TE)
#: Navigation parameters, in the order of the generated functions' ``goal`` input.
GOAL = (*YSTAR, K)

# Functions of the geometry alone, computed once per controller rather than once per state
# (the generated per-state functions take these "prepared" values instead of the geometry).
TANA, C0, S0, CE, SE = sp.symbols("tan_alpha cos_h0 sin_h0 cos_te sin_te", real=True)
_HOISTED = {
    sp.tan(ALPHA): TANA, sp.cos(H0[0]): C0, sp.sin(H0[0]): S0, sp.cos(TE[0]): CE, sp.sin(TE[0]): SE,
}
#: The prepared parameters, in the order of the per-state functions' ``geometry`` input.
PREPARED = (F, *PI, H0[1], H0[2], TE[1], TE[2], *_HOISTED.values())


def prepared_values() -> list:
    """Each prepared parameter as an expression in the geometry (the ``navservo_prepare`` function)."""
    return [s for s in PREPARED[:-len(_HOISTED)]] + list(_HOISTED)


def hoist(expr):
    """expr with its geometry-only transcendental terms replaced by prepared parameters."""
    return sp.sympify(expr).xreplace(_HOISTED)


def se2(theta, x, y) -> sp.Matrix:
    """Homogeneous matrix of the planar rigid motion (theta, x, y)."""
    c, s = sp.cos(theta), sp.sin(theta)
    return sp.Matrix([[c, -s, x], [s, c, y], [0, 0, 1]])


def psi(q=Q, h0=H0) -> sp.Matrix:
    """Eq. 2: H = H0 [R(theta) (x, y); 0 1]."""
    return se2(*h0) * se2(*q)


def edge_pose(q=Q, h0=H0, te=TE) -> sp.Matrix:
    """Pose of the edge frame in the camera frame: psi(q) T_e."""
    return psi(q, h0) * se2(*te)


def features_in_camera(H: sp.Matrix, pi=PI) -> list[sp.Matrix]:
    """d_i = H p_i with p_i = (pi_i, 0, 1) on the edge's x-axis."""
    return [H * sp.Matrix([p, 0, 1]) for p in pi]


def facing(H: sp.Matrix) -> sp.Expr:
    """Eq. 6: v(H) = -r^T J^T R e1; positive when the edge faces the camera."""
    J = sp.Matrix([[0, -1], [1, 0]])
    R, r = H[:2, :2], H[:2, 2]
    return (-(r.T * J.T * R * sp.Matrix([1, 0])))[0]


def image_edge(f=F, alpha=ALPHA) -> sp.Expr:
    """Eq. 5: zeta_E = f tan(alpha)."""
    return f * sp.tan(alpha)


def gamma(d: sp.Matrix, f=F) -> sp.Expr:
    """Eq. 4: the planar pinhole camera, z = f d1 / d2."""
    return f * d[0] / d[1]


@dataclass(frozen=True)
class Blowup:
    """A diffeomorphism beta: (-zE, zE) -> R, applied to each image coordinate (eq. 11).

    ``difference_factors`` writes beta(zj) - beta(zi) for zi < zj as a product of positive
    factors (expression, power), given the factors of dz = zj - zi > 0, all free of
    cancellation; it is what keeps D (or log D) accurate where features crowd together or
    approach the image edge.
    """

    name: str
    description: str

    def beta(self, z, ze):
        raise NotImplementedError

    def difference_factors(self, zj, zi, dz_factors, ze):
        raise NotImplementedError

    def slope(self, z, ze):
        """beta'(z), in a form free of cancellation."""
        raise NotImplementedError




class RationalBlowup(Blowup):
    """Footnote 6: beta(z) = z / ((zE - z)(zE + z)); the factored denominator avoids cancellation."""

    def beta(self, z, ze):
        return z / ((ze - z) * (ze + z))

    def difference_factors(self, zj, zi, dz_factors, ze):
        # beta(a) - beta(b) = (a - b)(zE^2 + a b) / ((zE^2 - a^2)(zE^2 - b^2))
        return [*dz_factors, (ze**2 + zi * zj, 1), (ze - zi, -1), (ze + zi, -1), (ze - zj, -1), (ze + zj, -1)]

    def slope(self, z, ze):
        return (ze**2 + z**2) / ((ze - z) * (ze + z)) ** 2


class TangentBlowup(Blowup):
    """beta(z) = tan(pi z / (2 zE)), the alternative the NOTES name."""

    def beta(self, z, ze):
        return sp.tan(sp.pi * z / (2 * ze))

    def difference_factors(self, zj, zi, dz_factors, ze):
        # tan a - tan b = sin(a - b) / (cos a cos b)
        w = sp.pi / (2 * ze)
        dz = sp.Mul(*[f**p for f, p in dz_factors])
        return [(sp.sin(w * dz), 1), (sp.cos(w * zi), -1), (sp.cos(w * zj), -1)]

    def slope(self, z, ze):
        w = sp.pi / (2 * ze)
        return w / sp.cos(w * z) ** 2


BLOWUPS = {
    "rational": RationalBlowup("rational", "z / ((zE - z)(zE + z)), footnote 6 of the paper"),
    "tan": TangentBlowup("tan", "tan(pi z / (2 zE))"),
}

PAIRS = ((0, 1), (0, 2), (1, 2))


def softplus(t):
    """log(1 + e^t) without overflow or cancellation for any real t."""
    return sp.Max(t, 0) + log1p(sp.exp(-sp.Abs(t)))


@dataclass
class Model:
    """All expressions of one edge controller, in q and the parameter symbols.

    The stable form is a straight-line program: ``steps`` are (symbol, expression)
    assignments in order, and ``phi``, ``one_minus_phi``, ``grad`` are expressions in q,
    the parameters and those symbols.  The image-space quantities of the image-metric laws
    are expressions of the same program: ``grad_z`` (the gradient of phi as a function of the
    image z), ``jac_z`` (L = dz/dq, row-major: the interaction matrix) and ``curv``
    (qdot^T (d^2 z_i / dq^2) qdot, in q, qdot = QDOT and the parameters), so that
    z'' = J q'' + curv.
    """

    blowup: Blowup
    d: list
    v: sp.Expr
    ze: sp.Expr
    z: list
    y: list
    phi_naive: sp.Expr
    steps: list
    phi: sp.Expr
    one_minus_phi: sp.Expr
    grad: list
    grad_z: list
    jac_z: list
    curv: list

    @property
    def depth(self):
        return [di[1] for di in self.d]


def sigma(u, k=K):
    """Eq. 14: the squashing function [0, inf) -> [0, 1)."""
    return u ** (1 / k) / (1 + u) ** (1 / k)


def phi_tilde(y, ystar=YSTAR, k=K):
    """Eq. 13: the objective on B+, blowing up where features collide."""
    N = sum((yi - ys) ** 2 for yi, ys in zip(y, ystar, strict=True))
    D = sp.Mul(*[(y[i] - y[j]) ** 2 for i, j in PAIRS])
    return N**k / D


def build(blowup: str | Blowup = "rational", integer_k: int | None = None) -> Model:
    """Derive phi = phi_bar o b o c o psi, its stable form and its exact gradient in q.

    integer_k: specialise for that integer k (the goal input's k is then unused): N^k by
    squaring and roots by sqrt, no log or exp, phi = N / t and
    1 - phi = D / (S + N sum_{m=1}^{k-1} t^(k-m) N^(m-1)) with S = N^k + D, t = S^(1/k).
    Otherwise k is a run-time input and the form goes through logs (t = k log N - log D) so
    it holds for any real k.
    """
    bl = BLOWUPS[blowup] if isinstance(blowup, str) else blowup
    H = edge_pose()
    d = features_in_camera(H)
    v = facing(H)
    ze = image_edge()
    z = [gamma(di) for di in d]
    y = [bl.beta(zi, ze) for zi in z]

    N = sum((yi - ys) ** 2 for yi, ys in zip(y, YSTAR, strict=True))
    D = sp.Mul(*[(y[i] - y[j]) ** 2 for i, j in PAIRS])
    phi_naive = N / (N**K + D) ** (1 / K)

    # The stable form is a straight-line program in intermediates (symbols): the image z_i,
    # the facing v, the depths d_i2, the blown-up image y_i and the differences
    # E_ij = y_j - y_i > 0, each a product of cancellation-free factors (z_j - z_i =
    # f (pi_j - pi_i) v / (d_i2 d_j2) exactly).  It is differentiated by the chain rule
    # through y: grad phi = scale sum_i (dN/dy_i - (N/k) dlogD/dy_i) beta'(z_i) dz_i/dq, with
    # dlogD/dy_i = 2 sum_j 1/(y_i - y_j) from the E_ij (reverse mode by hand).
    zs = sp.symbols("Zc1:4", real=True)
    vs = sp.Symbol("Vc", real=True)
    ds = sp.symbols("Dc1:4", real=True)
    ys = sp.symbols("Yc1:4", real=True)
    es = sp.symbols("Ec12 Ec13 Ec23", positive=True)
    steps = [*zip(zs, z, strict=True), (vs, v), *zip(ds, [di[1] for di in d], strict=True),
             *[(yi, bl.beta(zi, ze)) for yi, zi in zip(ys, zs, strict=True)]]
    for (i, j), e in zip(PAIRS, es, strict=True):
        dz = [(F, 1), (PI[j] - PI[i], 1), (vs, 1), (ds[i], -1), (ds[j], -1)]
        steps.append((e, sp.Mul(*[f**p for f, p in bl.difference_factors(zs[j], zs[i], dz, ze)])))
    n_, logd_, t_ = sp.symbols("N logD t", real=True)
    steps.append((n_, sum((yi - ys_) ** 2 for yi, ys_ in zip(ys, YSTAR, strict=True))))
    if integer_k is None:
        steps += [(logd_, 2 * sum(sp.log(e) for e in es)), (t_, K * sp.log(n_) - logd_)]  # t = log(N^k / D)
        # phi^k = e^t / (1 + e^t), so log phi = -softplus(-t) / k: accurate phi and 1 - phi.
        log_phi = -softplus(-t_) / K
        phi = sp.exp(log_phi)
        one_minus_phi = -expm1(log_phi)
        # grad phi = (1 + rho)^(-1 - 1/k) D^(-1/k) (grad N - (N/k) grad log D), rho = N^k / D:
        # D factored out, so the direction stays accurate where phi rounds to 1.
        scale = sp.exp(-(1 + 1 / K) * softplus(t_) - logd_ / K)
        k = K
    else:
        k = sp.Integer(integer_k)
        d_, s_ = sp.symbols("D S", positive=True)
        steps += [(d_, (es[0] * es[1] * es[2]) ** 2), (s_, n_**k + d_)]
        # phi = N / t with t = S^(1/k); since t^k - N^k = D, 1 - phi = (t - N) / t
        # = D / (t sum_{m<k} t^(k-1-m) N^m) = D / (S + N sum_{m=1}^{k-1} t^(k-m) N^(m-1)):
        # positive terms only, so no cancellation where phi rounds to 1, and exactly
        # D / S = 1 at the goal
        t = s_ ** (1 / k)
        one_minus_phi = d_ / (s_ + n_ * sum(t ** (integer_k - m) * n_ ** (m - 1) for m in range(1, integer_k)))
        # N / t exceeds 1 by an ulp or two where S^(1/k) rounds below N (near dV, k = 6); phi <= 1
        # exactly, so the bound only removes rounding (and 1 - (1 - phi) would lose phi near the goal)
        phi = sp.Min(n_ / t, 1)
        # (1 + rho)^(-1 - 1/k) D^(-1/k) = (D / S) S^(-1/k)
        scale = d_ / s_ * s_ ** (-1 / k)
    inv = {pair: 1 / e for pair, e in zip(PAIRS, es, strict=True)}
    dlogd = [2 * (sum(inv[(j, i)] for j in range(i)) - sum(inv[(i, j)] for j in range(i + 1, 3))) for i in range(3)]
    w = [(2 * (ys[i] - YSTAR[i]) - n_ / k * dlogd[i]) * bl.slope(zs[i], ze) for i in range(3)]
    # dz_i/dq = (f dd_i1/dq - z_i dd_i2/dq) / d_i2
    dz_dq = [[(F * sp.diff(d[i][0], qc) - zs[i] * sp.diff(d[i][1], qc)) / ds[i] for qc in Q] for i in range(3)]
    grad = [scale * sum(w[i] * dz_dq[i][c] for i in range(3)) for c in range(3)]

    # image space: grad_z phi = scale w (the chain rule's weights), L = dz/dq, and z_i'' at q'' = 0:
    # (f d_i1'' - 2 z_i' d_i2' - z_i d_i2'') / d_i2 with z' = J qdot, d' = Dd qdot, d'' = qdot^T D^2 d qdot
    grad_z = [scale * w[i] for i in range(3)]
    jac_z = [dz_dq[i][c] for i in range(3) for c in range(3)]
    curv = []
    for i in range(3):
        zdot = sum(dz_dq[i][c] * QDOT[c] for c in range(3))
        ddot = [sum(sp.diff(d[i][r], Q[c]) * QDOT[c] for c in range(3)) for r in range(2)]
        dddot = [sum(sp.diff(d[i][r], Q[c], Q[e]) * QDOT[c] * QDOT[e] for c in range(3) for e in range(3))
                 for r in range(2)]
        curv.append((F * dddot[0] - 2 * zdot * ddot[1] - zs[i] * dddot[1]) / ds[i])

    return Model(bl, d, v, ze, z, y, phi_naive, steps, phi, one_minus_phi, grad, grad_z, jac_z, curv)


def se2_inverse(H: sp.Matrix) -> sp.Matrix:
    """Inverse of a homogeneous planar rigid motion."""
    R, r = H[:2, :2], H[:2, 2]
    return sp.Matrix(sp.BlockMatrix([[R.T, -R.T * r], [sp.zeros(1, 2), sp.ones(1, 1)]]))


def _reflected_pose(q, across: bool) -> list:
    """The configuration whose edge is q's reflected, about its middle feature, in the ray through
    that feature (across=False) or in the line across that ray (across=True)."""
    E = edge_pose(q)
    p2 = features_in_camera(E)[1][:2, 0]
    d = p2 / sp.sqrt(p2.dot(p2))
    u = E[:2, 0]
    w = u - 2 * u.dot(d) * d if across else 2 * u.dot(d) * d - u
    o = p2 - PI[1] * w
    Em = sp.Matrix([[w[0], -w[1], o[0]], [w[1], w[0], o[1]], [0, 0, 1]])
    Qm = se2_inverse(se2(*H0)) * Em * se2_inverse(se2(*TE))
    return [sp.atan2(Qm[1, 0], Qm[0, 0]), Qm[0, 2], Qm[1, 2]]


def mirror_pose(q=Q) -> list:
    """The configuration whose edge is q's edge reflected in the ray through its middle feature: the
    middle feature stays, the facing v changes sign.  Near edge-on the closed-form c^-1 can round to
    this mirror of the pose it should give (v < 0); reflected back, it starts Newton's method on
    c(q) = z inside V."""
    return _reflected_pose(q, across=False)


def flip_pose(q=Q) -> list:
    """The configuration whose edge is q's edge reflected in the line across the ray through its middle
    feature: the middle feature and the facing stay, the tilt to the line of sight changes sign.  An
    affine camera cannot tell the two apart, so far away (or under noise) their images nearly agree:
    the pose filter's second hypothesis."""
    return _reflected_pose(q, across=True)


def pose_from_image(z=Z) -> list:
    """Closed-form c^-1 (NOTES): the configuration q whose edge has the image z.

    With (c, s) = (cos, sin) of the edge's angle and (x, y) its origin in the camera
    frame, z_i (y + pi_i s) = f (x + pi_i c) is linear and homogeneous in (x, y, c, s);
    the null vector of its 3x4 matrix, scaled to c^2 + s^2 = 1 with the sign that puts
    the features in front of the camera, is the edge pose E.  Then q = H0^-1 E T_e^-1,
    returned as (theta, x, y) with theta in (-pi, pi].
    """
    A = sp.Matrix([[F, -zi, F * p, -zi * p] for zi, p in zip(z, PI, strict=True)])
    x, y, c, s = [(-1) ** j * A[:, [col for col in range(4) if col != j]].det() for j in range(4)]
    # the middle feature must lie in front of the camera: y + pi2 s > 0
    scale = sp.sign(y + PI[1] * s) / sp.sqrt(c**2 + s**2)
    x, y, c, s = (w * scale for w in (x, y, c, s))
    E = sp.Matrix([[c, -s, x], [s, c, y], [0, 0, 1]])
    Qm = se2_inverse(se2(*H0)) * E * se2_inverse(se2(*TE))
    return [sp.atan2(Qm[1, 0], Qm[0, 0]), Qm[0, 2], Qm[1, 2]]


# ---- the unicycle (a differential-drive base) ---------------------------------------------------

#: The unicycle's inputs: forward speed along the base's heading (its +y axis, the onboard camera's optical
#: axis at the default mount) and turn rate.
V, OMEGA = sp.symbols("v omega", real=True)
#: The mount (theta, x, y): the camera frame in the base frame (camera "onboard"), or the body's frame in
#: the base frame (camera "fixed": the base carries the features).
MOUNT = sp.symbols("mount_theta mount_x mount_y", real=True)


def _twist(omega, vx, vy) -> sp.Matrix:
    """The hat of a planar twist: angular rate omega, linear velocity (vx, vy)."""
    return sp.Matrix([[0, -omega, vx], [omega, 0, vy], [0, 0, 0]])


def _rate_of(S: sp.Matrix, Sdot: sp.Matrix) -> list:
    """(theta', x', y') of the planar rigid motion S = se2(theta, x, y) moving as Sdot."""
    return [(Sdot * se2_inverse(S))[1, 0], Sdot[0, 2], Sdot[1, 2]]


def unicycle_field(camera: str, q=Q, h0=H0, mount=MOUNT) -> sp.Matrix:
    """The admissible velocity field B(q) (3x2): q' = B(q) (v, omega) for a base that moves along its heading
    and turns.  q is the body's pose (psi(q) = H0 se2(q) in the camera frame); the base's twist is
    (omega; 0, v) in its own frame (no slip).  "onboard": the camera rides on the base, mounted at M (the
    camera frame in the base frame), and the body is fixed in the world, so H' = -xi_c H with xi_c = M^-1
    xi_b M.  "fixed": the camera is fixed and the body rides on the base at M (the body's frame in the
    base frame): H = T_b M, H' = H M^-1 xi_b M."""
    S, Mt = se2(*q), se2(*mount)
    xi = _twist(OMEGA, 0, V)
    if camera == "onboard":
        H0m = se2(*h0)
        Sdot = -se2_inverse(H0m) * se2_inverse(Mt) * xi * Mt * H0m * S
    elif camera == "fixed":
        Sdot = S * se2_inverse(Mt) * xi * Mt
    else:
        raise ValueError(f"camera: expected one of {registry.VIEWS}, got {camera!r}")
    rate = [sp.expand(r) for r in _rate_of(S, Sdot)]
    return sp.Matrix([[sp.diff(r, u) for u in (V, OMEGA)] for r in rate])


def base_velocity(camera: str, q=Q, qdot=QDOT, h0=H0, mount=MOUNT) -> list:
    """The base's own twist (omega, v_lateral, v_forward) in its frame when the body's pose q moves at
    qdot: the inverse of ``unicycle_field``'s map, whose lateral part is the no-slip constraint."""
    S, Mt = se2(*q), se2(*mount)
    Sdot = sum((sp.diff(S, qi) * vi for qi, vi in zip(q, qdot, strict=True)), sp.zeros(3, 3))
    if camera == "onboard":
        H0m = se2(*h0)
        xi = -Mt * H0m * Sdot * se2_inverse(S) * se2_inverse(H0m) * se2_inverse(Mt)
    else:
        xi = Mt * se2_inverse(S) * Sdot * se2_inverse(Mt)
    return [xi[1, 0], xi[0, 2], xi[1, 2]]


TAU = sp.Symbol("tau", real=True)


def _sinc(a):
    """sin(a) / a, exact at a = 0 (its Taylor series where the quotient would cancel)."""
    return sp.Piecewise((1 - a**2 / 6 + a**4 / 120, sp.StrictLessThan(sp.Abs(a), 1e-3)), (sp.sin(a) / a, True))


def unicycle_hold(camera: str, q=Q, h0=H0, mount=MOUNT) -> list:
    """The exact motion of ``unicycle_field`` with (v, omega) held for tau seconds: the base runs an arc, its
    displacement T = se2(omega tau, -v tau (1 - cos a) / a, v tau sin a / a), a = omega tau (forward is +y),
    and q after it: se2(q') = H0^-1 M^-1 T^-1 M H0 se2(q) (onboard), se2(q) M^-1 T M (fixed).  theta'
    is theta -+ omega tau, not wrapped."""
    a = OMEGA * TAU
    half = _sinc(a / 2)
    T = se2(a, -V * TAU * sp.sin(a / 2) * half, V * TAU * _sinc(a))
    S, Mt = se2(*q), se2(*mount)
    if camera == "onboard":
        H0m = se2(*h0)
        Sn = se2_inverse(H0m) * se2_inverse(Mt) * se2_inverse(T) * Mt * H0m * S
        return [q[0] - a, Sn[0, 2], Sn[1, 2]]
    if camera == "fixed":
        Sn = S * se2_inverse(Mt) * T * Mt
        return [q[0] + a, Sn[0, 2], Sn[1, 2]]
    raise ValueError(f"camera: expected one of {registry.VIEWS}, got {camera!r}")


QSTAR = sp.symbols("theta_star x_star y_star", real=True)


def base_pose(camera: str, q=Q, h0=H0, mount=MOUNT) -> sp.Matrix:
    """The base's pose at body pose q: in the body's frame (camera "onboard": the body is the fixed landmark),
    or in the camera frame ("fixed")."""
    H = se2(*h0) * se2(*q)                          # the body in the camera frame
    if camera == "onboard":
        return se2_inverse(H) * se2_inverse(se2(*mount))
    if camera == "fixed":
        return H * se2_inverse(se2(*mount))
    raise ValueError(f"camera: expected one of {registry.VIEWS}, got {camera!r}")


def base_pose_of(camera: str, q=Q, h0=H0, mount=MOUNT) -> list:
    """``base_pose`` as (theta, x, y)."""
    T = base_pose(camera, q, h0, mount)
    return [sp.atan2(T[1, 0], T[0, 0]), T[0, 2], T[1, 2]]


def unicycle_posture(camera: str, q=Q, goal=QSTAR, h0=H0, mount=MOUNT) -> list:
    """The base's pose relative to its pose at the goal, T_b(q*)^-1 T_b(q), as (heading psi, lateral b,
    forward a): b is the base's offset across the goal's line of travel, the one a unicycle cannot close by
    driving and turning on the spot."""
    D = se2_inverse(base_pose(camera, goal, h0, mount)) * base_pose(camera, q, h0, mount)
    return [sp.atan2(D[1, 0], D[0, 0]), D[0, 2], D[1, 2]]
