"""The SymPy model of Cowan & Koditschek, sections 2.1-2.2.

Every map of the paper is a function here: psi (eq. 2), the camera gamma (eq. 4),
the facing function v (eq. 6), the sensor c (eq. 9), the blow-up b (eq. 11) and the
navigation function phi = sigma o phi~ o b o c o psi (eqs. 13-16).  Two forms of phi
are derived:

* ``naive``: the paper's formulas as written.  Exact in exact arithmetic; it is the
  high-precision reference and the thing the proofs in ``verify`` are about.
* ``stable``: the same function rearranged for double precision (NOTES): image
  differences from the facing function instead of subtraction, log D as a sum of logs
  of positive factors, phi and 1 - phi through a soft-plus of t = k log N - log D, and
  the gradient with D factored out.  This is what is generated as C.

All physical quantities are symbols, so one generated function serves every camera,
edge, goal and k.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.codegen.cfunctions import expm1, log1p

Q = sp.symbols("theta x y", real=True)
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
TANA, C0, S0, CE, SE, LOGF = sp.symbols("tan_alpha cos_h0 sin_h0 cos_te sin_te log_f", real=True)
LOGDPI = sp.symbols("log_dpi12 log_dpi13 log_dpi23", real=True)
_HOISTED = {
    sp.tan(ALPHA): TANA, sp.cos(H0[0]): C0, sp.sin(H0[0]): S0, sp.cos(TE[0]): CE, sp.sin(TE[0]): SE,
    sp.log(F): LOGF, sp.log(PI[1] - PI[0]): LOGDPI[0], sp.log(PI[2] - PI[0]): LOGDPI[1],
    sp.log(PI[2] - PI[1]): LOGDPI[2],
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


class RationalBlowup(Blowup):
    """Footnote 6: beta(z) = z / ((zE - z)(zE + z)); the factored denominator avoids cancellation."""

    def beta(self, z, ze):
        return z / ((ze - z) * (ze + z))

    def difference_factors(self, zj, zi, dz_factors, ze):
        # beta(a) - beta(b) = (a - b)(zE^2 + a b) / ((zE^2 - a^2)(zE^2 - b^2))
        return [*dz_factors, (ze**2 + zi * zj, 1), (ze - zi, -1), (ze + zi, -1), (ze - zj, -1), (ze + zj, -1)]


class TangentBlowup(Blowup):
    """beta(z) = tan(pi z / (2 zE)), the alternative the NOTES name."""

    def beta(self, z, ze):
        return sp.tan(sp.pi * z / (2 * ze))

    def difference_factors(self, zj, zi, dz_factors, ze):
        # tan a - tan b = sin(a - b) / (cos a cos b)
        w = sp.pi / (2 * ze)
        dz = sp.Mul(*[f**p for f, p in dz_factors])
        return [(sp.sin(w * dz), 1), (sp.cos(w * zi), -1), (sp.cos(w * zj), -1)]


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
    the parameters and those symbols.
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

    @property
    def depth(self):
        return [di[1] for di in self.d]


def sigma(u, k=K):
    """Eq. 14: the squashing function [0, inf) -> [0, 1)."""
    return u ** (1 / k) / (1 + u) ** (1 / k)


def phi_tilde(y, ystar=YSTAR, k=K):
    """Eq. 13: the objective on B+, blowing up where features collide."""
    N = sum((yi - ys) ** 2 for yi, ys in zip(y, ystar))
    D = sp.Mul(*[(y[i] - y[j]) ** 2 for i, j in PAIRS])
    return N**k / D


def build(blowup: str | Blowup = "rational", integer_k: int | None = None) -> Model:
    """Derive phi = phi_bar o b o c o psi, its stable form and its exact gradient in q.

    integer_k: specialise for that integer k (the goal input's k is then unused): N^k by
    squaring and roots by sqrt, no log or exp, 1 - phi as r / (s sum_{m<k} s^m) with
    r = D / N^k, s = (1 + r)^(1/k).  Otherwise k is a run-time input and the form goes
    through logs (t = k log N - log D) so it holds for any real k.
    """
    bl = BLOWUPS[blowup] if isinstance(blowup, str) else blowup
    H = edge_pose()
    d = features_in_camera(H)
    v = facing(H)
    ze = image_edge()
    z = [gamma(di) for di in d]
    y = [bl.beta(zi, ze) for zi in z]

    N = sum((yi - ys) ** 2 for yi, ys in zip(y, YSTAR))
    D = sp.Mul(*[(y[i] - y[j]) ** 2 for i, j in PAIRS])
    phi_naive = N / (N**K + D) ** (1 / K)

    # The stable form is written in the intermediates z_i, v and the depths d_i2 (symbols),
    # and differentiated by the chain rule through them: SymPy differentiates small
    # expressions, and the gradient shares their structure (reverse mode by hand).
    zs = sp.symbols("Zc1:4", real=True)
    vs = sp.Symbol("Vc", real=True)
    ds = sp.symbols("Dc1:4", real=True)
    inner = [*zs, vs, *ds]
    inner_q = [*z, v, *[di[1] for di in d]]

    n_expr = sum((bl.beta(zi, ze) - ys) ** 2 for zi, ys in zip(zs, YSTAR))
    # z_j - z_i = f (pi_j - pi_i) v / (d_i2 d_j2): exact, and free of cancellation.
    factors = []
    for i, j in PAIRS:
        dz = [(F, 1), (PI[j] - PI[i], 1), (vs, 1), (ds[i], -1), (ds[j], -1)]
        factors += [(f, 2 * p) for f, p in bl.difference_factors(zs[j], zs[i], dz, ze)]
    logd_expr = sum(p * sp.log(f) for f, p in factors)

    n_, logd_, t_ = sp.symbols("N logD t", real=True)
    steps = [*zip(inner, inner_q), (n_, n_expr)]
    if integer_k is None:
        steps += [(logd_, logd_expr), (t_, K * sp.log(n_) - logd_)]  # t = log(N^k / D)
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
        d_, s_, r_ = sp.symbols("D S r", positive=True)
        steps += [(d_, sp.Mul(*[f**p for f, p in factors])), (s_, n_**k + d_)]
        phi = n_ * s_ ** (-1 / k)
        # 1 - phi = 1 - (1 + r)^(-1/k) = r / (s sum_{m<k} s^m), s = (1 + r)^(1/k): no cancellation;
        # where phi < 1/2 (the goal, r = inf, included) 1 - phi itself is exact enough
        root = (1 + d_ / n_**k) ** (1 / k)
        phi_sym = sp.Symbol("phi_k", positive=True)
        steps.append((phi_sym, phi))
        one_minus_phi = sp.Piecewise((1 - phi_sym, sp.StrictLessThan(phi_sym, sp.Rational(1, 2))),
                                     (d_ / n_**k / (root * sum(root**m for m in range(integer_k))), True))
        phi = phi_sym
        # (1 + rho)^(-1 - 1/k) D^(-1/k) = (D / S) S^(-1/k)
        scale = d_ / s_ * s_ ** (-1 / k)
    dN = [sp.diff(n_expr, s) for s in inner]
    dL = [sp.diff(logd_expr, s) for s in inner]
    jac = [[sp.diff(e, qi) for qi in Q] for e in inner_q]
    grad = [scale * sum((dN[a] - n_ / k * dL[a]) * jac[a][c] for a in range(len(inner))) for c in range(3)]

    return Model(bl, d, v, ze, z, y, phi_naive, steps, phi, one_minus_phi, grad)


def se2_inverse(H: sp.Matrix) -> sp.Matrix:
    """Inverse of a homogeneous planar rigid motion."""
    R, r = H[:2, :2], H[:2, 2]
    return sp.Matrix(sp.BlockMatrix([[R.T, -R.T * r], [sp.zeros(1, 2), sp.ones(1, 1)]]))


def pose_from_image(z=Z) -> list:
    """Closed-form c^-1 (NOTES): the configuration q whose edge has the image z.

    With (c, s) = (cos, sin) of the edge's angle and (x, y) its origin in the camera
    frame, z_i (y + pi_i s) = f (x + pi_i c) is linear and homogeneous in (x, y, c, s);
    the null vector of its 3x4 matrix, scaled to c^2 + s^2 = 1 with the sign that puts
    the features in front of the camera, is the edge pose E.  Then q = H0^-1 E T_e^-1,
    returned as (theta, x, y) with theta in (-pi, pi].
    """
    A = sp.Matrix([[F, -zi, F * p, -zi * p] for zi, p in zip(z, PI)])
    x, y, c, s = [(-1) ** j * A[:, [col for col in range(4) if col != j]].det() for j in range(4)]
    # the middle feature must lie in front of the camera: y + pi2 s > 0
    scale = sp.sign(y + PI[1] * s) / sp.sqrt(c**2 + s**2)
    x, y, c, s = (w * scale for w in (x, y, c, s))
    E = sp.Matrix([[c, -s, x], [s, c, y], [0, 0, 1]])
    Qm = se2_inverse(se2(*H0)) * E * se2_inverse(se2(*TE))
    return [sp.atan2(Qm[1, 0], Qm[0, 0]), Qm[0, 2], Qm[1, 2]]
