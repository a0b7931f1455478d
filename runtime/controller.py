"""The edge controller Phi(E, H*) of eq. 17, u = -gain M grad phi with phi = phi_bar o b o c o psi,
in the paper's metric M = I or the image metric M = G^-1, G = L^T L + m S, L = dz/dq."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import _checks, _ext, registry
from ._compiled import NAVIGATION_FUNCTIONS, Compiled, CompiledEdge, navigation_function
from .geometry import Camera, Edge, geometry_vector, require_visible, sense_all
from .options import Options
from .results import REASONS, Trajectory
from .servo import Servo

#: The blow-ups beta compiled into the extension (footnote 6 is the default).
BLOWUPS = tuple(dict.fromkeys(entry[1] for entry in NAVIGATION_FUNCTIONS))
class ImageSpace(NamedTuple):
    """The image-space quantities of a navigation function at states (EdgeController.image_space)."""

    phi: np.ndarray
    grad_z: np.ndarray
    L: np.ndarray
    curv: np.ndarray


#: The metrics M of u = -gain M grad phi: "image" (the default) and "identity" (the paper's, eq. 17).
METRICS = registry.METRICS
#: The least gap between the goal image's features, in image half-widths, that phi can serve in double.
GOAL_SPREAD = 1e-9
#: The inertia rule: m = INERTIA_RULE times the smallest eigenvalue of S^-1/2 L^T L S^-1/2 at the goal
#: (C: nav_inertia_rule, nav_servo_inertia).
INERTIA_RULE = float(_ext.INERTIA_RULE)
#: The image law's inertia grows toward dV: m(q) = m + phi(q)^2 m_far, m_far = tr(S^-1/2 L*^T L* S^-1/2) / IMAGE_CAP
#: with L* = L at the goal (C: nav_image_inertia, nav_far_inertia).
IMAGE_CAP = float(_ext.IMAGE_CAP)
#: The default exponent of phi: k = 6 turns the barrier flow toward the goal sooner than the paper's
#: example k = 4 (measured: the documentation's "Metrics" page).
DEFAULT_K = 6.0


class EdgeController(Servo):
    """The navigation-function servo for one edge and one goal pose.

    ``phi`` is a navigation function on the visible set V: 0 at the goal, 1 on the boundary of V,
    no other minimum.  The law ``u = -gain M grad phi`` keeps the edge in view and converges to
    the goal from every start in V, for any smooth positive definite metric ``M`` (``phi``
    decreases at the rate ``gain grad phi^T M grad phi``).

    Parameters
    ----------
    camera : Camera
        The camera.
    edge : Edge
        The edge and its three features.
    goal : (3,) array_like
        The goal configuration ``q* = (theta, x, y)``; it must lie in V.
    k : float
        The navigation function's exponent, ``k > 7/2`` (``registry.K_MIN``); default 6 (``DEFAULT_K``).
    blowup : str
        The map beta (one of ``BLOWUPS``).
    metric : {"image", "identity"}
        ``"image"`` (default): ``M = G^-1``, ``G = L^T L + m S``, ``L = dz/dq`` the interaction
        matrix, ``S = diag(1, 1/l^2, 1/l^2)`` for the edge's feature span ``l``, so that nearly
        ``z' = -gain grad_z phi``: the image follows the gradient flow of ``phi``.
        ``"identity"``: the paper's eq. 17, ``u = -gain grad phi``.
    gain : float or None
        A positive gain, or None (default) for the gain rule: the slowest local rate of the flow at
        the goal is 1, as for IBVS (``rates`` lists them all).  ``metric="identity", gain=1`` is the
        paper's law exactly.
    inertia : float or None
        ``m > 0`` of the image metric at the goal, or None (default) for the inertia rule,
        ``INERTIA_RULE`` times the smallest eigenvalue of ``S^-1/2 L^T L S^-1/2`` at the goal.  Away
        from the goal it grows, ``m(q) = m + phi(q)^2 far_inertia`` (``inertia_at``), which bounds
        how far a wrong camera model's ``L`` can turn the command (``navservo verify``, claim 10).

    Notes
    -----
    Every method takes a state q (3,) or a batch (N, 3).  A single state outside V raises
    ValueError; in a batch, rows outside V come back NaN (``visible`` says which).  Second order,
    the image law is the mechanical system of kinetic energy ``q'^T G q' / 2`` on the barrier
    potential ``-log(1 - phi)``, damped by ``K_d (1 + 4 T / gain)``.  ``compiled`` is the frozen
    handle of what the compiled loops need.  See the documentation's "Metrics" page.
    """

    #: Random starts are drawn from this pose box by default (``simulate.random_starts``).
    start_box = ((-1.5, -4.0, 0.05), (1.5, 4.0, 8.0))
    polygon = None

    def __init__(self, camera: Camera, edge: Edge, goal=(0.0, 0.0, 3.0), k: float = DEFAULT_K,
                 blowup: str = "rational", metric: str = "image", gain: float | None = None,
                 inertia: float | None = None):
        if not isinstance(camera, Camera):
            raise ValueError(f"camera: expected a navservo.Camera, got {type(camera).__name__}")
        if not isinstance(edge, Edge):
            raise ValueError(f"edge: expected a navservo.Edge, got {type(edge).__name__}")
        k = _checks.exponent(k, "k")
        _checks.choice(blowup, "blowup", BLOWUPS)
        _checks.choice(metric, "metric", METRICS)
        gain, inertia = (None if v is None else _checks.positive_scalar(v, name)
                         for v, name in ((gain, "gain"), (inertia, "inertia")))
        goal = _checks.vector(goal, "goal", 3)
        self.camera, self.edge, self.k, self.blowup, self.metric = camera, edge, k, blowup, metric
        self.goal = goal
        geometry = geometry_vector(camera, edge)
        sensed = sense_all(geometry, goal[None, :])
        require_visible(sensed, camera, "goal")
        self.goal_image = sensed.z[0]
        spread = float(np.min(np.diff(self.goal_image))) / camera.image_edge
        if not spread >= GOAL_SPREAD:
            raise _checks.ParameterError(
                "goal", f"the features' images at the goal lie only {spread:.3g} image half-widths apart (at least "
                f"{GOAL_SPREAD:g} needed for phi in double precision); bring the goal nearer or use longer edges")
        ystar, slope = Compiled(f"navservo_blowup_{blowup}")(self.goal_image[None, :], geometry)
        index, name = navigation_function(blowup, k)
        self._eval = Compiled(name)
        goal_input = self._eval.pack(2, {"ystar1": ystar[0, 0], "ystar2": ystar[0, 1],
                                         "ystar3": ystar[0, 2], "k": k})
        self._image = Compiled(NAVIGATION_FUNCTIONS[index][3])
        _, _, _, L, _ = self._image(np.concatenate([goal, np.zeros(3)])[None, :], geometry, goal_input)
        L = np.ascontiguousarray(L.reshape(3, 3))
        self.scale = float(edge.features[2] - edge.features[0])
        #: The image law's inertia grows toward dV by this much times phi^2 (``inertia_at``).
        self.far_inertia = _ext.far_inertia(L, self.scale)
        self._body = np.diag([1.0, self.scale**-2, self.scale**-2])
        # the rules, in C (nav_inertia_rule, nav_gain_rule): what the C API's nav_servo_inertia/_gain give
        self.inertia = _ext.inertia_rule(L, self.scale) if inertia is None else inertia
        self.gain_rule, self.inertia_rule = gain is None, inertia is None
        rule_gain, unit = _ext.gain_rule(L, ystar[0], slope[0], k, METRICS.index(metric), self.inertia, self.scale)
        self.gain = rule_gain if gain is None else gain
        #: The local rates of the flow at the goal (eigenvalues of gain M Hess phi), slowest first.
        self.rates = self.gain * np.array(unit)
        #: The second-order image law damps each feature's image velocity z'_i by K_d' times these (C:
        #: nav_damping_weights): sqrt(w_i / min w), Hess_z phi = diag(w) at the goal.
        self.damping_weights = np.array(_ext.damping_weights(ystar[0], slope[0], k))
        self.compiled = CompiledEdge(index, name, geometry, goal_input, goal, metric, self.gain, self.inertia,
                                     self.scale)
        self._one = _ext.Evaluator(index, METRICS.index(metric), self.gain, self.inertia, self.far_inertia, self.scale,
                                   geometry,
                                   goal_input)

    def _mass(self, L: np.ndarray, phi=0.0) -> np.ndarray:
        """G = L^T L + m(q) S for each (3, 3) L of a stack (N, 3, 3) at phi (N,) (m at the goal, phi = 0)."""
        return np.einsum("nki,nkj->nij", L, L) + self._inertia(phi)[..., None, None] * self._body

    def _inertia(self, phi) -> np.ndarray:
        phi = np.asarray(phi, dtype=float)
        return self.inertia + phi * phi * self.far_inertia

    def inertia_at(self, phi) -> np.ndarray:
        """The image law's inertia m(q) = m + phi^2 far_inertia at states of navigation function phi (C:
        nav_image_inertia)."""
        if np.any((np.asarray(phi) < 0) | (np.asarray(phi) > 1)):     # NaN (a state outside V) passes through
            raise ValueError("phi: a navigation function's value lies in [0, 1]")
        return self._inertia(phi)

    def image_space(self, q, qdot=None) -> ImageSpace:
        """The image-space quantities at states q (N, 3) with velocities qdot (default 0): phi (N,),
        grad_z phi (N, 3), L = dz/dq (N, 3, 3) and curv = qdot^T (d^2 z / dq^2) qdot (N, 3); NaN
        outside V (a single state outside V raises ValueError)."""
        Q, single = _checks.rows(q, "q")
        V = np.zeros_like(Q) if qdot is None else _checks.rows(qdot, "qdot")[0]
        if V.shape != Q.shape:
            raise ValueError(f"qdot: expected shape {Q.shape} like q, got {V.shape}")
        phi, _, gz, L, curv = self._image(np.column_stack([Q, V]), self.compiled.geometry, self.compiled.goal_input)
        if single and np.isnan(phi[0, 0]):
            self.require_in_view(Q[0], "q")
        if single:
            self._require_representable(Q, np.concatenate([phi[0], gz[0], L[0], curv[0]]))
        return ImageSpace(phi[:, 0], gz, L.reshape(-1, 3, 3), curv)

    def mass_matrix(self, q) -> np.ndarray:
        """(N, 3, 3) the second-order law's mass matrix at states q: G = L^T L + m(q) S (image metric), I
        (identity); its kinetic energy is qdot^T G qdot / 2."""
        if self.metric == "identity":
            return np.broadcast_to(np.eye(3), (len(_checks.rows(q, "q")[0]), 3, 3)).copy()
        img = self.image_space(q)
        return self._mass(img.L, img.phi)

    def sampled_gain(self, rate: float, plant: str = "first-order") -> float:
        """The gain of the law held at ``rate`` frames a second: on a velocity-commanded plant (first order, the
        unicycle) with the gain rule, at most rate / (the fastest local rate at gain 1), so that one period
        moves the fastest mode by at most its whole error (a zero-order hold is unstable past twice that, and
        a wrong model's gain error eats the margin); otherwise ``gain`` (C: nav_sampled_gain; nav_servo_gain
        gives it)."""
        rate = _checks.positive_scalar(rate, "rate")
        _checks.choice(plant, "plant", registry.PLANTS)
        if plant in registry.SECOND_ORDER_PLANTS or not self.gain_rule:
            return self.gain
        return _ext.sampled_gain(self.gain, float(self.rates[-1]), rate)

    @property
    def conditioning(self) -> float:
        """Fastest over slowest local rate at the goal: how stiff the flow is there (694 for the paper's
        metric at the default problem, 5.31 for the image metric)."""
        return float(self.rates[-1] / self.rates[0])

    def __reduce__(self):
        """Pickled as its parameters and rebuilt where it is unpickled (a Dask worker): the compiled
        extension's handles never travel."""
        return (EdgeController, (self.camera, self.edge, tuple(self.goal.tolist()), self.k, self.blowup, self.metric,
                                 None if self.gain_rule else self.gain, None if self.inertia_rule else self.inertia))

    def __repr__(self):
        return (f"EdgeController(camera={self.camera}, edge={self.edge}, goal={tuple(self.goal.tolist())}, "
                f"k={self.k}, blowup={self.blowup!r}, metric={self.metric!r}, gain={self.gain:.6g})")

    @property
    def palette(self) -> list[EdgeController]:
        return [self]

    def margins(self, q, qdot=None, options: Options | None = None) -> np.ndarray:
        Q, _ = _checks.rows(q, "q")
        return (self.one_minus_phi(Q) if qdot is None else self.energy_margin(Q, qdot, options))[:, None]

    def select(self, q, margins=None) -> np.ndarray | int:
        Q, single = _checks.rows(q, "q")
        return 0 if single else np.zeros(len(Q), dtype=int)

    @property
    def edges(self) -> list[Edge]:
        return [self.edge]


    @property
    def goal_parameters(self) -> dict[str, float]:
        """The goal input of the compiled function: the blown-up goal image y* and k."""
        return dict(zip(self._eval.inputs[2][2], self.compiled.goal_input.tolist(), strict=True))

    def evaluate(self, q):
        """(phi, 1 - phi, grad phi) at q in one compiled call."""
        fast = self._one.evaluate(q)
        if fast is not None:
            return fast
        Q, single = _checks.rows(q, "q")
        c = self.compiled
        phi, omp, grad = self._eval(Q, c.geometry, c.goal_input)
        if single:
            p = float(phi[0, 0])
            if p != p:  # NaN: outside V
                require_visible(sense_all(c.geometry, Q), self.camera, "q")
            self._require_representable(Q, np.append(grad[0], omp[0, 0]))
            return p, float(omp[0, 0]), grad[0]
        return phi[:, 0], omp[:, 0], grad

    def phi(self, q):
        """The navigation function phi(q): 0 at the goal, toward 1 at the boundary of V.  In double it rounds
        to exactly 1.0 near the boundary (on about 1 % of visible states); ``one_minus_phi`` is the
        accurate quantity there."""
        return self.evaluate(q)[0]

    def one_minus_phi(self, q):
        """1 - phi(q), accurate where phi rounds to 1 near the boundary of V."""
        return self.evaluate(q)[1]

    def grad(self, q):
        """The gradient of phi with respect to q = (theta, x, y)."""
        g = self._one.grad(q)
        return g if g is not None else self.evaluate(q)[2]

    def u(self, q):
        """The control u = -gain M(q) grad phi (eq. 17 for metric="identity", gain=1); for the image
        metric M = G^-1 with the inertia m(q) (``inertia_at``)."""
        u = self._one.u(q)
        if u is not None:
            return u
        if self.metric == "identity":
            return -self.gain * self.evaluate(q)[2]
        Q, single = _checks.rows(q, "q")
        phi, gz, L, _ = self.image_space(Q)
        if single and np.isnan(phi[0]):
            self.require_in_view(Q[0], "q")
        out = -self.gain * np.linalg.solve(self._mass(L, phi), np.einsum("nki,nk->ni", L, gz)[..., None])[..., 0]
        if single:
            self._require_representable(Q, out[0])
        return out[0] if single else out

    def _require_representable(self, Q: np.ndarray, values: np.ndarray) -> None:
        """Raise (naming q) if a single visible state's result is not finite: double cannot hold it there."""
        if not np.all(np.isfinite(values)):
            z = sense_all(self.compiled.geometry, Q).z[0]
            raise ValueError(f"q: phi's gradient is not representable in double precision here (the features' "
                             f"images lie {np.min(np.diff(z)) / self.camera.image_edge:.3g} image half-widths "
                             "apart); move the state or rescale the problem")

    def metric_velocity(self, q, v):
        """The velocities qdot at states q (N, 3) whose ``kinetic_energy`` is ``|v|^2 / 2``: ``sqrt(gain) v``
        (identity), ``sqrt(gain) C^-T v`` with ``G = C C^T`` (image)."""
        Q, _ = _checks.rows(q, "q")
        if self.metric == "identity":
            return np.sqrt(self.gain) * v
        C = np.linalg.cholesky(self.mass_matrix(Q))
        return np.sqrt(self.gain) * np.linalg.solve(np.swapaxes(C, 1, 2), np.asarray(v)[..., None])[..., 0]

    def kinetic_energy(self, q, qdot) -> np.ndarray:
        """(N,) qdot^T G qdot / (2 gain), G = I (identity) or L^T L + m S (image): the kinetic part of
        the second-order law's energy over its gain, so that a start keeps the features in view if
        phi + this is below 1."""
        Q, _ = _checks.rows(q, "q")
        V, _ = _checks.rows(qdot, "qdot")
        if self.metric == "image":
            return 0.5 * np.einsum("ni,nij,nj->n", V, self.mass_matrix(Q), V) / self.gain
        return 0.5 * np.sum(V * V, axis=1) / self.gain

    def energy_margin(self, q, qdot, options: Options | None = None) -> np.ndarray:
        """(N,) how far the second-order law's energy at (q, qdot) lies below the bound that keeps the
        edge in view, in units of 1 - phi (it is 1 - phi at rest); NaN where it does not.  The energy
        over the gain is phi + kinetic (bound 1: 1 - phi - kinetic), or -log(1 - phi) + kinetic for
        the image metric's barrier flow (every state of V is below the bound: (1 - phi) exp(-kinetic)).
        options: the run's (flow, gain); default ``Options()``."""
        o = Options() if options is None else options
        Q, _ = _checks.rows(q, "q")
        kinetic = self.kinetic_energy(Q, qdot) / o.gain
        omp = self.one_minus_phi(Q)
        M = omp * np.exp(-kinetic) if self.metric == "image" and o.flow == "barrier" else omp - kinetic
        return np.where(M > 0, M, np.nan)

    def visible(self, q):
        """Whether the edge is in view at q (q in V, eq. 8): bool, or (N,) bool."""
        Q, single = _checks.rows(q, "q")
        vis = sense_all(self.compiled.geometry, Q).visible
        return bool(vis[0]) if single else vis

    # the Servo protocol (navservo.servo)

    def in_view(self, q) -> np.ndarray:
        Q, _ = _checks.rows(q, "q")
        return self.visible(Q)

    def active_one_minus_phi(self, q) -> np.ndarray:
        Q, _ = _checks.rows(q, "q")
        return self.one_minus_phi(Q)

    def require_in_view(self, q: np.ndarray, name: str) -> None:
        require_visible(sense_all(self.compiled.geometry, q[None, :]), self.camera, name)

    def trajectory(self, x0: np.ndarray, options: Options) -> Trajectory:
        return self._simulate(x0, options)[0]

    def _simulate(self, x0: np.ndarray, options: Options) -> tuple[Trajectory, float]:
        """One compiled run: its Trajectory and the least 1 - phi over every step (not only the kept samples)."""
        c = self.compiled
        (t, x, phi, omp, u, mode), r = c.simulate(x0, options.compiled(c.metric, c.gain, c.inertia, c.scale),
                                                  options.max_samples)
        kinematic = options.plant == "unicycle"
        reason = REASONS[int(r["reason"])]
        q = x[:, :3].copy()
        state = len(registry.PLANT_COLUMNS[options.plant][0])     # the velocity state's values
        return Trajectory(t=t, q=q, z=sense_all(self.compiled.geometry, q).z if len(q) else np.empty((0, 3)),
                          phi=phi, u=u[:, :registry.PLANT_INPUTS[options.plant]], one_minus_phi=omp,
                          converged=reason == "converged",
                          final_error=float(r["error"]), reason=reason, plant=options.plant,
                          qdot=x[:, 3:3 + state].copy() if state else None,
                          steps=int(r["steps"]), evaluations=int(r["evals"]),
                          law_mode=mode if kinematic else None,
                          law_switch_times=t[1:][np.diff(mode) != 0] if kinematic else None,
                          options=dict(options.as_dict(), metric=self.metric)), float(r["min_one_minus_phi"])

    def outcomes(self, x0: np.ndarray, options: Options) -> np.ndarray:
        c = self.compiled
        return c.simulate_batch(x0, options.compiled(c.metric, c.gain, c.inertia, c.scale))
