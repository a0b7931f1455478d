"""The edge controller Phi(E, H*) of eq. 17: u = -grad phi, with phi = phi_bar o b o c o psi."""

from __future__ import annotations

from . import _checks, _ext
from ._compiled import SIGNATURES, Compiled
from .geometry import Camera, Edge, geometry_vector, require_visible, sense_all

#: The blow-ups beta compiled into the extension (footnote 6 is the default).
BLOWUPS = tuple(name.removeprefix("navservo_eval_") for name in SIGNATURES if name.startswith("navservo_eval_"))


class EdgeController:
    """The navigation-function servo for one edge and one goal pose.

    phi is a navigation function on the visible set V: 0 at the goal, 1 on the boundary
    of V, no other minimum.  The flow u = -grad phi keeps the edge in view and converges
    to the goal from every start in V.

    camera, edge: the geometry; goal: the goal configuration q* = (theta, x, y), which must
    lie in V; k > 7/2: the navigation function's exponent; blowup: the map beta (see
    ``BLOWUPS``).

    Every method takes a state q (3,) or a batch (N, 3).  A single state outside V raises
    ValueError; in a batch, rows outside V come back NaN (``visible`` says which).
    """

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
        self._geometry = geometry_vector(camera, edge)
        sensed = sense_all(self._geometry, goal[None, :])
        require_visible(sensed, camera, "goal")
        self.goal_image = sensed.z[0]
        (ystar,) = Compiled(f"navservo_blowup_{blowup}")(self.goal_image[None, :], self._geometry)
        # k = 4 (the default) has a specialised function without log, exp or pow
        self._eval = Compiled(f"navservo_eval{'4' if k == 4.0 else ''}_{blowup}")
        self._goal_params = self._eval.pack(2, {"ystar1": ystar[0, 0], "ystar2": ystar[0, 1],
                                                "ystar3": ystar[0, 2], "k": k})
        self._one = _ext.Evaluator(self._eval.name, self._geometry, self._goal_params)  # single-state fast path

    def __repr__(self):
        return (f"EdgeController(camera={self.camera}, edge={self.edge}, goal={tuple(self.goal.tolist())}, "
                f"k={self.k}, blowup={self.blowup!r})")

    @property
    def goal_parameters(self) -> dict[str, float]:
        """The goal input of the compiled function: the blown-up goal image y* and k."""
        return dict(zip(self._eval.inputs[2][2], self._goal_params.tolist()))

    def evaluate(self, q):
        """(phi, 1 - phi, grad phi) at q in one compiled call."""
        fast = self._one.evaluate(q)
        if fast is not None:
            return fast
        Q, single = _checks.rows(q, "q")
        phi, omp, grad = self._eval(Q, self._geometry, self._goal_params)
        if single:
            p = float(phi[0, 0])
            if p != p:  # NaN: outside V
                require_visible(sense_all(self._geometry, Q), self.camera, "q")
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
        vis = sense_all(self._geometry, Q).visible
        return bool(vis[0]) if single else vis
