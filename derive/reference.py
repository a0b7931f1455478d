"""High-precision reference evaluations of the paper's formulas, and random problems to check on.

The reference is the *naive* SymPy model (the formulas as the paper writes them),
evaluated with mpmath at 50 significant digits, where cancellation and overflow do not
matter.  The compiled stable forms are judged against it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import mpmath
import numpy as np
import sympy as sp

from . import model as M

DIGITS = 50
ARGS = (*M.Q, *M.GEOMETRY, *M.GOAL)
DEFAULT_GEOMETRY = dict(f=1.0, alpha=np.pi / 4, pi1=-0.5, pi2=0.0, pi3=0.5,
                        h0_theta=0.0, h0_x=0.0, h0_y=0.0, te_theta=0.0, te_x=0.0, te_y=0.0)
DEFAULT_GOAL_Q = (0.0, 0.0, 3.0)


def mp_lambdify(args, exprs):
    return sp.lambdify(list(args), exprs, modules="mpmath", cse=True)


def mp_program(args, steps, outputs):
    """An mpmath evaluator of a straight-line program: (symbol, expression) steps, then outputs."""
    fns, known = [], list(args)
    for sym, rhs in steps:
        fns.append(mp_lambdify(known, rhs))
        known.append(sym)
    final = mp_lambdify(known, outputs)

    def evaluate(*args):
        vals = list(args)
        for f in fns:
            vals.append(f(*vals))
        return final(*vals)

    return evaluate


def _mp(x):
    return x if isinstance(x, mpmath.mpf) else mpmath.mpf(float(x))


@dataclass
class Reference:
    """50-digit evaluators of the naive phi, its gradient, the image and the boundary margins."""

    blowup: str = "rational"

    @cached_property
    def model(self) -> M.Model:
        return M.build(self.blowup)

    @cached_property
    def _phi_grad(self):
        m = self.model
        return mp_lambdify(ARGS, [m.phi_naive, *[sp.diff(m.phi_naive, qi) for qi in M.Q]])

    @cached_property
    def _image(self):
        m = self.model
        return mp_lambdify((*M.Q, *M.GEOMETRY), [*m.z, *m.y, *[sp.diff(yi, qj) for yi in m.y for qj in M.Q]])

    @cached_property
    def _image_space(self):
        m = self.model
        L = sp.Matrix(m.z).jacobian(M.Q)
        curv = [sum(sp.diff(zi, M.Q[a], M.Q[b]) * M.QDOT[a] * M.QDOT[b] for a in range(3) for b in range(3))
                for zi in m.z]
        return mp_lambdify((*M.Q, *M.QDOT, *M.GEOMETRY), [*L, *curv])

    @cached_property
    def _margins(self):
        """Each face of the visible set as g(q) > 0, with grad g: v and the two wedge sides per feature."""
        m = self.model
        t = sp.tan(M.ALPHA)
        faces = [m.v] + [t * d[1] - s * d[0] for d in m.d for s in (1, -1)]
        return sp.lambdify((*M.Q, *M.GEOMETRY), [[g, *[sp.diff(g, qi) for qi in M.Q]] for g in faces], "numpy")

    def phi_grad(self, q, geometry: dict, goal: dict, digits: int = DIGITS) -> tuple[mpmath.mpf, list]:
        """phi and grad phi at q, to ``digits`` significant digits."""
        with mpmath.workdps(digits):
            vals = [_mp(x) for x in (*q, *_ordered(geometry, M.GEOMETRY), *_ordered(goal, M.GOAL))]
            out = self._phi_grad(*vals)
        return out[0], list(out[1:])

    def image(self, q, geometry: dict):
        """z, y = b(z) and J = dy/dq (3x3) at q, to 50 digits."""
        with mpmath.workdps(DIGITS):
            vals = [_mp(x) for x in (*q, *_ordered(geometry, M.GEOMETRY))]
            out = self._image(*vals)
        return out[:3], out[3:6], [out[6 + 3 * i: 9 + 3 * i] for i in range(3)]

    def image_space(self, q, qdot, geometry: dict):
        """L = dz/dq (3x3) and qdot^T (d^2 z_i / dq^2) qdot (3) at q, qdot, to 50 digits."""
        with mpmath.workdps(DIGITS):
            vals = [_mp(x) for x in (*q, *qdot, *_ordered(geometry, M.GEOMETRY))]
            out = self._image_space(*vals)
        return [out[3 * i: 3 * i + 3] for i in range(3)], out[9:12]

    def goal_values(self, goal_q, geometry: dict, k: float) -> dict:
        """The goal parameters (y*, k) of a goal configuration; y* kept to 50 digits."""
        _, ystar, _ = self.image(goal_q, geometry)
        return {"ystar1": ystar[0], "ystar2": ystar[1], "ystar3": ystar[2], "k": k}

    def boundary_distance(self, Q: np.ndarray, geometry: dict) -> np.ndarray:
        """First-order distance from each state to the boundary of V: min over faces of g / |grad g|."""
        g = [*Q.T, *_ordered(geometry, M.GEOMETRY)]
        faces = self._margins(*g)
        dist = [np.asarray(f[0]) / np.sqrt(sum(np.asarray(d) ** 2 for d in f[1:])) for f in faces]
        return np.min(np.broadcast_arrays(*dist), axis=0)


def _ordered(values: dict, symbols) -> list:
    return [values[str(s)] for s in symbols]


def random_geometry(rng: np.random.Generator) -> dict:
    """A random camera and edge: focal length, half-angle, features, H0 and T_e."""
    pi = np.sort(rng.uniform(-1.0, 1.0, 3))
    while np.min(np.diff(pi)) < 0.05:
        pi = np.sort(rng.uniform(-1.0, 1.0, 3))
    return dict(f=rng.uniform(0.5, 2.0), alpha=rng.uniform(0.3, 1.2),
                pi1=pi[0], pi2=pi[1], pi3=pi[2],
                h0_theta=rng.uniform(-0.3, 0.3), h0_x=rng.uniform(-0.3, 0.3), h0_y=rng.uniform(-0.3, 0.3),
                te_theta=rng.uniform(-0.3, 0.3), te_x=rng.uniform(-0.3, 0.3), te_y=rng.uniform(-0.3, 0.3))


def random_states(rng: np.random.Generator, n: int, low=(-1.6, -4.0, 0.05), high=(1.6, 4.0, 8.0)) -> np.ndarray:
    """n states drawn uniformly from a pose box."""
    return rng.uniform(low, high, size=(n, 3))


def controller_for(geometry: dict, goal_q, k: float = 4.0, blowup: str = "rational"):
    """The compiled EdgeController of a geometry dict (the reference's parameter names)."""
    import navservo as nv

    g = geometry
    cam = nv.Camera(g["f"], g["alpha"], world_in_camera=(g["h0_theta"], g["h0_x"], g["h0_y"]))
    edge = nv.Edge((g["pi1"], g["pi2"], g["pi3"]), frame=(g["te_theta"], g["te_x"], g["te_y"]))
    return nv.EdgeController(cam, edge, goal=goal_q, k=k, blowup=blowup)


def relative_errors(ref: Reference, ctrl, geometry: dict, Q: np.ndarray) -> np.ndarray:
    """(n, 3) relative errors of the compiled phi, 1 - phi and grad phi (norm-wise) at states Q."""
    phi, omp, grad = ctrl.evaluate(Q)
    goal = ctrl.goal_parameters
    errs = np.empty((len(Q), 3))
    for r, q in enumerate(Q):
        digits = DIGITS
        p_ref, g_ref = ref.phi_grad(q, geometry, goal, digits)
        while 1 - p_ref < mpmath.mpf(10) ** (30 - digits):  # too few digits left for 1 - phi: use more
            digits *= 2
            p_ref, g_ref = ref.phi_grad(q, geometry, goal, digits)
        with mpmath.workdps(digits):
            omp_ref = 1 - p_ref
        gn = mpmath.sqrt(sum(c**2 for c in g_ref))
        errs[r] = (float(abs(phi[r] - p_ref) / p_ref) if p_ref else abs(phi[r]),
                   float(abs(omp[r] - omp_ref) / omp_ref),
                   float(mpmath.sqrt(sum((a - b) ** 2 for a, b in zip(grad[r], g_ref, strict=True))) / gn)
                   if gn else 0.0)
    return errs


def compiled_errors(ref: Reference, rng: np.random.Generator, n: int, near_constant: float = 1e3) -> dict:
    """Compiled code against the 50-digit reference at n random visible states.

    Half the states use the default geometry and goal, half random geometries, goals and k.
    States at least 1e-3 from the boundary of V must agree to 1e-10; nearer ones within
    ``near_constant`` * eps * max(1, |q|) / distance, the growth the conditioning forces.
    """
    eps = np.finfo(float).eps
    far_worst, near_excess, far, near, flat, nonfinite = 0.0, 0.0, 0, 0, 0, 0
    batches = [(DEFAULT_GEOMETRY, DEFAULT_GOAL_Q, 4.0, n // 2)]
    per = max(1, (n - n // 2) // 50)
    while sum(b[3] for b in batches) < n:
        g = random_geometry(rng)
        goal = random_states(rng, 200)
        goal = goal[ref.boundary_distance(goal, g) > 0.05][0]
        batches.append((g, goal, float(rng.uniform(3.6, 8.0)), min(per, n - sum(b[3] for b in batches))))
    for g, goal_q, k, m in batches:
        ctrl = controller_for(g, goal_q, k, ref.blowup)
        Q = random_states(rng, 8 * m)
        Q = Q[ref.boundary_distance(Q, g) > 0][:m]
        phi, omp, grad = ctrl.evaluate(Q)
        nonfinite += int(np.sum(~np.isfinite(np.column_stack([phi, omp, grad]))))
        err = relative_errors(ref, ctrl, g, Q).max(axis=1)
        dist = ref.boundary_distance(Q, g)
        is_far = dist >= 1e-3
        far += int(is_far.sum())
        near += int((~is_far).sum())
        flat += int(np.sum(is_far & (omp < 1e-15)))
        if is_far.any():
            far_worst = max(far_worst, float(err[is_far].max()))
        if (~is_far).any():
            bound = near_constant * eps * np.maximum(1, np.linalg.norm(Q[~is_far], axis=1)) / dist[~is_far]
            near_excess = max(near_excess, float(np.max(err[~is_far] / bound)))
    return dict(far=far, near=near, flat=flat, far_worst=far_worst, near_excess=near_excess, nonfinite=nonfinite)
