"""The edge controller Phi(E, H*) of eq. 17: u = -grad phi, with phi = phi_bar o b o c o psi."""

from __future__ import annotations

import numpy as np

from . import _checks, _ext
from ._compiled import NAVIGATION_FUNCTIONS, Compiled, CompiledEdge, navigation_function
from .geometry import Camera, Edge, geometry_vector, require_visible, sense_all
from .options import Options
from .results import REASONS, Trajectory
from .servo import Servo

#: The blow-ups beta compiled into the extension (footnote 6 is the default).
BLOWUPS = tuple(dict.fromkeys(blowup for _, blowup, _ in NAVIGATION_FUNCTIONS))


class EdgeController(Servo):
    """The navigation-function servo for one edge and one goal pose.

    phi is a navigation function on the visible set V: 0 at the goal, 1 on the boundary
    of V, no other minimum.  The flow u = -grad phi keeps the edge in view and converges
    to the goal from every start in V.

    camera, edge: the geometry; goal: the goal configuration q* = (theta, x, y), which must
    lie in V; k > 7/2: the navigation function's exponent; blowup: the map beta (see
    ``BLOWUPS``).

    Every method takes a state q (3,) or a batch (N, 3).  A single state outside V raises
    ValueError; in a batch, rows outside V come back NaN (``visible`` says which).
    ``compiled`` is the frozen handle of what the compiled loops need.
    """

    #: Random starts are drawn from this pose box by default (``simulate.random_starts``).
    start_box = ((-1.5, -4.0, 0.05), (1.5, 4.0, 8.0))
    polygon = None

    def __init__(self, camera: Camera, edge: Edge, goal=(0.0, 0.0, 3.0), k: float = 4.0,
                 blowup: str = "rational"):
        if not isinstance(camera, Camera):
            raise ValueError(f"camera: expected a navservo.Camera, got {type(camera).__name__}")
        if not isinstance(edge, Edge):
            raise ValueError(f"edge: expected a navservo.Edge, got {type(edge).__name__}")
        k = _checks.finite_scalar(k, "k")
        if not k > 3.5:
            raise ValueError(f"k: must exceed 7/2 for phi to be a navigation function, got {k}")
        _checks.choice(blowup, "blowup", BLOWUPS)
        goal = _checks.vector(goal, "goal", 3)
        self.camera, self.edge, self.k, self.blowup = camera, edge, k, blowup
        self.goal = goal
        geometry = geometry_vector(camera, edge)
        sensed = sense_all(geometry, goal[None, :])
        require_visible(sensed, camera, "goal")
        self.goal_image = sensed.z[0]
        (ystar,) = Compiled(f"navservo_blowup_{blowup}")(self.goal_image[None, :], geometry)
        index, name = navigation_function(blowup, k)
        self._eval = Compiled(name)
        goal_input = self._eval.pack(2, {"ystar1": ystar[0, 0], "ystar2": ystar[0, 1],
                                         "ystar3": ystar[0, 2], "k": k})
        self.compiled = CompiledEdge(index, name, geometry, goal_input, goal)
        self._one = _ext.Evaluator(index, geometry, goal_input)  # single-state fast path

    def __repr__(self):
        return (f"EdgeController(camera={self.camera}, edge={self.edge}, goal={tuple(self.goal.tolist())}, "
                f"k={self.k}, blowup={self.blowup!r})")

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
            return p, float(omp[0, 0]), grad[0]
        return phi[:, 0], omp[:, 0], grad

    def phi(self, q):
        """The navigation function phi(q) in [0, 1)."""
        return self.evaluate(q)[0]

    def one_minus_phi(self, q):
        """1 - phi(q), accurate where phi rounds to 1 near the boundary of V."""
        return self.evaluate(q)[1]

    def grad(self, q):
        """The gradient of phi with respect to q = (theta, x, y)."""
        g = self._one.grad(q)
        return g if g is not None else self.evaluate(q)[2]

    def u(self, q):
        """The control of eq. 17: u = -grad phi."""
        u = self._one.u(q)
        return u if u is not None else -self.evaluate(q)[2]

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
        (t, x, phi, omp, u), r = self.compiled.simulate(x0, options.vector(), options.max_samples)
        reason = REASONS[int(r["reason"])]
        q = x[:, :3].copy()
        return Trajectory(t=t, q=q, z=sense_all(self.compiled.geometry, q).z if len(q) else np.empty((0, 3)),
                          phi=phi, u=u, one_minus_phi=omp, converged=reason == "converged",
                          final_error=float(r["error"]), reason=reason, plant=options.plant,
                          qdot=x[:, 3:].copy() if options.second_order else None,
                          steps=int(r["steps"]), evaluations=int(r["evals"]), options=options.as_dict())

    def outcomes(self, x0: np.ndarray, options: Options) -> np.ndarray:
        return self.compiled.simulate_batch(x0, options.vector())
