"""Sequential composition (section 2.3): a hybrid image-based servo for any convex polygon.

Each edge gets an edge controller.  The goal edge's controller drives the body to the
final goal; every other edge's controller drives it to a subgoal at which that edge and
its neighbour toward the goal edge are both in view, as far inside the view as the camera
allows (``best_view``), so it *prepares* the neighbour's controller (Burridge, Rizzi &
Koditschek).  Backchaining around the polygon in both directions gives a tree rooted at the
goal controller; a controller's priority is its level in the tree.  A controller's domain is
a sublevel set of its energy (phi, plus the kinetic energy on the second-order plant) that
holds the subgoals preparing it; the supervisor runs the highest-priority controller whose
domain holds the state.  The energy never increases under the active controller, so the
active edge stays in view and switches only ever move toward the goal.

The prepares graph, the thresholds and the switching rule are the C polygon servo's
(``nav_polygon_*`` of runtime/c/servo.h, in runtime/c/polygon.c): the simulator here, ``select``
and ``ImageServo`` on a HybridController run the same code a C program links
(``examples/polygon_example.c``).  The subgoals' search (``best_view``) is Python's only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _checks, _ext, registry
from .controller import DEFAULT_K, METRICS, EdgeController
from .geometry import Camera, Edge, geometry_vector, pose_error, require_size, sense_all
from .options import Options
from .results import Trajectory
from .servo import Servo


def _se2(theta, x, y):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def _pose(H):
    return np.array([np.arctan2(H[1, 0], H[0, 0]), H[0, 2], H[1, 2]])


def clearance(camera: Camera, edge: Edge, q) -> np.ndarray | float:
    """How far inside V each state is, in image terms: the smallest gap between an image edge and the
    nearer outer feature or between neighbouring features, over the image's width 2 zE.  It lies in
    (0, 1/4] in V (1/4: the features spread evenly across the image) and is -inf outside; it is the
    same for a body and camera scaled together, and it vanishes as a feature nears an image edge or
    the edge turns edge-on."""
    Q, single = _checks.rows(q, "q")
    s = sense_all(geometry_vector(camera, edge), Q)
    z, ze = s.z, camera.image_edge
    with np.errstate(invalid="ignore"):            # rows outside V may hold inf; they become -inf below
        gaps = np.minimum.reduce([z[:, 0] + ze, z[:, 1] - z[:, 0], z[:, 2] - z[:, 1], ze - z[:, 2]]) / (2 * ze)
    out = np.where(s.visible, gaps, -np.inf)
    return float(out[0]) if single else out


def _views(camera: Camera, vertex, first, spread, size, x: np.ndarray) -> np.ndarray:
    """Configurations (N, 3) of the camera's views x = (s, log r, d) of a vertex: the camera at distance
    r * size from the vertex, in the direction ``first`` + s * ``spread`` (the sector where both edges at
    the vertex face it), its optical axis turned d from the vertex."""
    s, log_r, d = x.T
    om = first + s * spread
    r = size * np.exp(log_r)
    cx, cy = vertex[0] + r * np.cos(om), vertex[1] + r * np.sin(om)
    th = np.pi / 2 - (om + np.pi + d)              # body in camera: the inverse of the camera in the body
    ct, st = np.cos(th), np.sin(th)
    tx, ty = -(ct * cx - st * cy), -(st * cx + ct * cy)
    t0, x0, y0 = camera.world_in_camera              # q = H0^-1 (body in camera)
    c0, s0 = np.cos(t0), np.sin(t0)
    return np.column_stack([th - t0, c0 * (tx - x0) + s0 * (ty - y0), -s0 * (tx - x0) + c0 * (ty - y0)])


def best_view(camera: Camera, polygon: Polygon, j: int, p: int) -> tuple[np.ndarray, float]:
    """The configuration at which neighbouring edges j and p are both in view with the widest
    clearance (the smaller of the two edges' ``clearance``), and that clearance.

    Both edges face the camera only from the sector opposite the polygon's interior angle at their
    shared vertex; views of the vertex from that sector (direction, log distance, the optical
    axis's turn from the vertex) are searched on a grid, then refined by a compass search."""
    n = len(polygon)
    shared = (j + 1) % n if p == (j + 1) % n else j          # edge i runs from vertex i to i + 1
    V = polygon.vertices
    w = V[shared]
    a, b = w - V[(shared - 1) % n], w - V[(shared + 1) % n]  # the two edges produced beyond the vertex
    first = float(np.arctan2(a[1], a[0]))
    spread = float(np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b))
    size = float(np.max(np.linalg.norm(V - w, axis=1)))
    alpha = camera.half_angle
    edges = (polygon.edges[j], polygon.edges[p])

    def score(x):
        Q = _views(camera, w, first, spread, size, x)
        a, b = (np.asarray(clearance(camera, e, Q)) for e in edges)
        return np.minimum(a, b)

    grid = np.stack(np.meshgrid(np.linspace(0.05, 0.95, 10), np.linspace(-3.0, 5.0, 33),
                                np.linspace(-0.95, 0.95, 21) * alpha, indexing="ij"), axis=-1).reshape(-1, 3)
    values = score(grid)
    i = int(np.argmax(values))
    x, best = grid[i], float(values[i])
    h = np.array([0.05, 0.125, 0.05 * alpha])
    lo, hi = np.array([1e-3, -10.0, -alpha]), np.array([1 - 1e-3, 10.0, alpha])
    while np.any(h > 1e-7) and best > -np.inf:
        trial = np.clip(x + np.vstack([np.diag(h), -np.diag(h)]), lo, hi)
        values = score(trial)
        i = int(np.argmax(values))
        if values[i] > best:
            x, best = trial[i], float(values[i])
        else:
            h = h / 2
    return _views(camera, w, first, spread, size, x[None])[0], best


class Polygon:
    """A convex polygon with three features on each edge.

    vertices: (n, 2) in the body frame, counter-clockwise, n >= 3.  Edge i runs from vertex
    i to vertex i + 1; its frame has its origin at vertex i, x-axis along the edge, y-axis
    into the body.  feature_fractions: three increasing fractions in (0, 1) of the edge's
    length for every edge, or a list of n such triples (one per edge).
    """

    def __init__(self, vertices, feature_fractions=(0.25, 0.5, 0.75)):
        try:
            V = np.asarray(vertices, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"vertices: expected an (n, 2) array of numbers, got {vertices!r}") from None
        if V.ndim != 2 or V.shape[1] != 2:
            raise ValueError(f"vertices: expected shape (n, 2), got {V.shape}")
        if len(V) < 3:
            raise ValueError(f"vertices: a polygon needs at least three vertices, got {len(V)}")
        if not np.all(np.isfinite(V)):
            raise ValueError("vertices: must be finite")
        sides = np.roll(V, -1, axis=0) - V
        lengths = np.hypot(sides[:, 0], sides[:, 1])         # no square to underflow
        if np.any(lengths <= 1e-12 * np.abs(V).max()):         # relative: a polygon of any size
            i = int(np.argmin(lengths))
            raise ValueError(f"vertices: vertex {i} and vertex {(i + 1) % len(V)} repeat the same point")
        unit = sides / lengths[:, None]                     # the turns of unit sides: no product under- or overflows
        ahead = np.roll(unit, -1, axis=0)
        turns = unit[:, 0] * ahead[:, 1] - unit[:, 1] * ahead[:, 0]
        if np.all(turns < 0):
            raise ValueError("vertices: the polygon is clockwise; give its vertices counter-clockwise")
        if not np.all(turns > 0):
            i = int(np.argmin(turns))
            raise ValueError(f"vertices: the polygon is not strictly convex (at vertex {(i + 1) % len(V)})")
        if abs(np.sum(np.arctan2(turns, np.sum(unit * ahead, axis=1))) - 2 * np.pi) > 1e-9:
            raise ValueError("vertices: the polygon winds more than once (self-intersecting)")
        fr = np.asarray(feature_fractions, dtype=np.float64)
        if fr.shape == (3,):
            fr = np.tile(fr, (len(V), 1))
        if fr.shape != (len(V), 3):
            raise ValueError(f"feature_fractions: expected three fractions or {len(V)} triples, got shape {fr.shape}")
        for i, f in enumerate(fr):
            if not (np.all(np.isfinite(f)) and 0 < f[0] < f[1] < f[2] < 1):
                raise ValueError(f"feature_fractions: edge {i}: must be strictly increasing in (0, 1), "
                                 f"got {f.tolist()}")
        features = fr * lengths[:, None]
        for i, span in enumerate(features[:, 2] - features[:, 0]):      # as Edge checks it, named here
            require_size(float(span), "vertices", f"edge {i}'s size, its length times the spread of "
                                                  "feature_fractions,")
        self.vertices = V
        self.feature_fractions = fr
        self.edges = []
        for i in range(len(V)):
            frame = (float(np.arctan2(unit[i, 1], unit[i, 0])), float(V[i, 0]), float(V[i, 1]))
            self.edges.append(Edge(tuple(features[i].tolist()), frame=frame))

    def __len__(self):
        return len(self.vertices)

    def __repr__(self):
        return f"Polygon(vertices={self.vertices.tolist()})"

    def facing_pose(self, edge: int = 0, distance: float = 4.0) -> np.ndarray:
        """The configuration (camera coordinates) at which ``edge`` faces the camera head-on,
        its middle feature on the optical axis at ``distance``."""
        edge = _checks.index(edge, "edge", len(self), "an edge index")
        distance = _checks.positive_scalar(distance, "distance")
        th, x, y = self.edges[edge].frame
        R = _se2(-th, 0, 0)[:2, :2]
        origin = np.array([-self.edges[edge].features[1], distance])
        return np.array([-th, *(origin - R @ np.array([x, y]))])

    def outline(self, q) -> np.ndarray:
        """The vertices, closed, in the world frame of configuration q: (n + 1, 2)."""
        H = _se2(*q)
        P = (H[:2, :2] @ self.vertices.T).T + H[:2, 2]
        return np.vstack([P, P[:1]])


@dataclass(frozen=True)
class Preparation:
    """Controller ``edge`` prepares controller ``prepares``: its subgoal lies in that domain."""

    edge: int
    prepares: int
    level: int
    subgoal: np.ndarray  # the subgoal configuration q of this edge's controller
    margin: float        # 1 - phi of the prepared controller at the subgoal
    clearance: float     # the smaller of the two edges' clearance there (``clearance``)


class HybridController(Servo):
    """The hybrid servo of a convex polygon: a palette of edge controllers and a supervisor.

    Parameters
    ----------
    camera : Camera
    polygon : Polygon
    goal : (3,) array_like
        The body's goal configuration ``(theta, x, y)``, at which edge ``goal_edge`` must be in view.
    goal_edge : int
        The edge that acts at the goal.
    k : float
        The exponent of every navigation function; default 6.
    margin : float
        Relative, in (0, 1): a controller's domain for the supervisor is
        ``{1 - phi - kinetic energy >= margin * m}``, ``m`` the least ``1 - phi`` of that controller at
        the subgoals that prepare it (``thresholds``); a controller no other prepares takes the least
        threshold of the others.
    metric : {"image", "identity"}
        Every edge controller's (see EdgeController), each with its own gain rule.
    """

    polygon: Polygon
    #: Random starts are drawn from this pose box by default (``simulate.random_starts``).
    start_box = ((-np.pi, -3.0, 0.5), (np.pi, 3.0, 7.0))
    #: Steps the active controller runs between the supervisor's checks for a switch.
    chunk = 1000

    def __init__(self, camera: Camera, polygon: Polygon, goal=(0.0, 0.0, 3.0), goal_edge: int = 0,
                 k: float = DEFAULT_K, margin: float = 1e-3, metric: str = "image"):
        if not isinstance(camera, Camera):
            raise ValueError(f"camera: expected a navservo.Camera, got {type(camera).__name__}")
        if not isinstance(polygon, Polygon):
            raise ValueError(f"polygon: expected a navservo.Polygon, got {type(polygon).__name__}")
        n = len(polygon)
        goal_edge = _checks.index(goal_edge, "goal_edge", n, "an edge index")
        _checks.choice(metric, "metric", METRICS)
        margin = _checks.finite_scalar(margin, "margin")
        if not 0 < margin < 1:
            raise ValueError(f"margin: must lie in (0, 1), got {margin}")
        goal = _checks.vector(goal, "goal", 3)
        k = _checks.finite_scalar(k, "k")              # its range is EdgeController's to check
        self.camera, self.polygon, self.goal, self.goal_edge, self.k, self.margin, self.metric = \
            camera, polygon, goal, int(goal_edge), k, margin, metric
        try:
            root = EdgeController(camera, polygon.edges[goal_edge], goal=goal, k=k, metric=metric)
        except _checks.ParameterError as exc:
            if exc.parameter == "goal":
                raise _checks.ParameterError("goal", f"the goal edge {goal_edge} is not in view at the goal: "
                                             f"{exc.reason}") from None
            raise
        palette: dict[int, EdgeController] = {goal_edge: root}
        # backchain around the polygon in both directions toward the goal edge (runtime/c/polygon.c)
        parent, level, order = _ext.polygon_graph(n, int(goal_edge))
        self.level, self.parent = np.array(level), np.array(parent)
        self._levels = tuple(level)
        self._preparations: list[Preparation] = []
        for j in order[1:]:
            palette[j], prep = self._prepare(j, parent[j], palette[parent[j]])
            self._preparations.append(prep)
        self._palette: list[EdgeController] = [palette[i] for i in range(n)]
        #: Each controller's domain is {1 - phi - kinetic energy >= thresholds[edge]}: margin times the least
        #: 1 - phi of that controller at the subgoals preparing it; a controller no other prepares takes the
        #: least of the others' (a switch into it, or a start in it, then never begins barely inside its view).
        self.thresholds = np.zeros(n)
        prepared = np.zeros(n)
        for prep in self._preparations:
            prepared[prep.edge] = prep.margin
        _ext.polygon_thresholds(list(parent), margin, prepared, self.thresholds)

    def __reduce__(self):
        """Pickled as its parameters and rebuilt where it is unpickled (see EdgeController.__reduce__)."""
        return (HybridController, (self.camera, self.polygon, tuple(self.goal.tolist()), self.goal_edge, self.k,
                                   self.margin, self.metric))

    def __repr__(self):
        return (f"HybridController(camera={self.camera}, polygon={self.polygon}, goal={tuple(self.goal.tolist())}, "
                f"goal_edge={self.goal_edge}, k={self.k:g}, margin={self.margin:g}, metric={self.metric!r})")

    def _prepare(self, j: int, p: int, parent: EdgeController) -> tuple[EdgeController, Preparation]:
        """Edge j's controller, whose subgoal is the view of edges j and p with the widest clearance
        (``best_view``); its margin is 1 - phi of edge p's controller there."""
        q, clear = best_view(self.camera, self.polygon, j, p)
        if not clear > 0:
            raise ValueError(f"polygon: no pose of this camera sees both edges {j} and {p} at their shared vertex")
        try:
            ctrl = EdgeController(self.camera, self.polygon.edges[j], goal=q, k=self.k, metric=self.metric)
        except ValueError as exc:
            raise ValueError(f"polygon: edge {j}'s controller cannot take its best view of edges {j} and {p} "
                             f"(clearance {clear:.3g}) as its goal: {exc}") from None
        m = float(parent.one_minus_phi(q))
        if not m > 0:
            raise ValueError(f"polygon: at the best view of edges {j} and {p} (clearance {clear:.3g}), 1 - phi of "
                             f"edge {p}'s controller is {m:.3g} in double precision: edge {p}'s goal is too far "
                             "from it for the two controllers to be composed")
        return ctrl, Preparation(edge=j, prepares=p, level=int(self.level[j]), subgoal=ctrl.goal, margin=m,
                                 clearance=clear)

    @property
    def palette(self) -> list[EdgeController]:
        """Each edge's controller, by edge."""
        return self._palette

    @property
    def subgoals(self) -> dict[int, np.ndarray]:
        """The goal configuration of each edge's controller (the final goal for the goal edge)."""
        return {i: c.goal for i, c in enumerate(self.palette)}

    def prepares_graph(self) -> list[Preparation]:
        """Which controller prepares which, with the margin of each subgoal in the next domain."""
        return sorted(self._preparations, key=lambda r: (r.level, r.edge))

    def margins(self, q, qdot=None, options: Options | None = None) -> np.ndarray:
        """(N, n) 1 - phi of every edge's controller at states q, NaN where that edge is out of view;
        with velocities qdot, each controller's ``energy_margin`` under the run's options (NaN where
        its energy bound no longer keeps that edge in view)."""
        Q, _ = _checks.rows(q, "q")
        if qdot is None:
            return np.column_stack([c.one_minus_phi(Q) for c in self.palette])
        return np.column_stack([c.energy_margin(Q, qdot, options) for c in self.palette])

    def select(self, q, margins=None) -> np.ndarray | int:
        """The supervisor: the highest-priority controller whose domain holds q (``thresholds``);
        failing that, the usable edge (margin not NaN) deepest inside its domain's threshold (the
        largest margin / threshold).  Raises if there is none.  The rule is the C servo's
        (``nav_polygon_choose``, runtime/c/polygon.c)."""
        Q, single = _checks.rows(q, "q")
        M = self.margins(Q) if margins is None else margins
        choice = self._choose(M, -1)
        if np.any(choice < 0):
            raise ValueError(f"q: no edge of the polygon is in view (row {int(np.argmax(choice < 0))})")
        return int(choice[0]) if single else choice

    def _choose(self, margins, active: int) -> np.ndarray:
        """The supervisor's rule (nav_polygon_choose, runtime/c/polygon.c) on each row of margins (N, n):
        active -1 for a start, else the edge acting (it goes on unless a higher-priority domain holds
        the state).  -1 where no edge can act."""
        M = np.ascontiguousarray(margins, dtype=np.float64)
        return np.array(_ext.polygon_choose(M, self._levels, self.thresholds, int(active)), dtype=int)

    # the Servo protocol (navservo.servo)

    @property
    def edges(self) -> list[Edge]:
        return self.polygon.edges

    def in_view(self, q) -> np.ndarray:
        return np.any(np.isfinite(self.margins(q)), axis=1)

    def active_one_minus_phi(self, q) -> np.ndarray:
        Q, _ = _checks.rows(q, "q")
        M = self.margins(Q)
        out = np.full(len(M), np.nan)
        live = np.flatnonzero(np.any(np.isfinite(M), axis=1))
        if live.size:
            out[live] = M[live, self.select(Q[live], M[live])]
        return out

    def _by_controller(self, method: str, q, v) -> np.ndarray:
        """``method`` of the controller the supervisor picks at each state q (at rest), per row."""
        Q, _ = _checks.rows(q, "q")
        W, _ = _checks.rows(v, "qdot")
        chosen = np.asarray(self.select(Q)).reshape(-1)
        out = np.empty(len(Q)) if method == "kinetic_energy" else np.empty((len(Q), 3))
        for e in np.unique(chosen):
            rows = chosen == e
            out[rows] = getattr(self.palette[e], method)(Q[rows], W[rows])
        return out

    def kinetic_energy(self, q, qdot) -> np.ndarray:
        """The kinetic energy in the metric of the controller the supervisor picks at q."""
        return self._by_controller("kinetic_energy", q, qdot)

    def metric_velocity(self, q, v) -> np.ndarray:
        return self._by_controller("metric_velocity", q, v)

    def require_in_view(self, q: np.ndarray, name: str) -> None:
        if not self.in_view(q)[0]:
            raise ValueError(f"{name}: no edge of the polygon is in view")

    def trajectory(self, x0: np.ndarray, options: Options) -> Trajectory:
        """Run the supervisor from x0: the active edge controller is integrated in compiled code,
        in chunks of ``chunk`` steps while a higher-priority controller could take over; the
        switch happens at the first accepted step whose state lies in a higher-priority domain, and
        the velocity carries across it (second order).  The Trajectory's ``z``, ``phi`` and ``u``
        are those of the active controller; ``mode`` is the active edge."""
        return self._run(x0, options)[0]

    @staticmethod
    def require_plant(plant: str, unicycle_law: str = "down") -> None:
        """A ParameterError unless the polygon's supervisor serves this plant (all but the second-order base) and
        law (the kinematic unicycle's "down": the hybrid's modes are per edge and do not carry across switches)."""
        if plant == "unicycle" and unicycle_law != "down":
            raise _checks.ParameterError("unicycle_law", f"the polygon's supervisor runs the unicycle's projected "
                                         f"gradient only (unicycle_law='down'), not {unicycle_law!r}: the hybrid's "
                                         f"down and across modes are built for one edge")
        if plant == "unicycle-second-order":
            raise _checks.ParameterError("plant", "the polygon's supervisor does not serve the second-order base (its "
                                         "domains are energy levels of the planar body's qdot); plant='unicycle' "
                                         "runs the kinematic base")

    def _run(self, x0: np.ndarray, options: Options) -> tuple[Trajectory, float]:
        """``trajectory`` and the least 1 - phi of the active controller over every step of the run, as the
        compiled simulator measures it for one edge (a part cut at a switch keeps every step's sample)."""
        self.require_plant(options.plant, options.unicycle_law)
        second = options.second_order
        x = np.array(x0[:6], dtype=float)
        mode = int(self.select(x[:3], self.margins(x[None, :3], x[None, 3:] if second else None, options)))
        parts, switches, lows, t0, steps, evals = [], [], [], 0.0, 0, 0
        while True:
            ctrl = self.palette[mode]
            top = self.level[mode] == 0
            budget = max(1, options.max_steps - steps)
            # a subgoal's controller runs on past its own tolerance until the next domain takes over:
            # on the second-order plant that domain can need the velocity far below tol
            run = Options.make(options, t_max=max(options.t_max - t0, 1e-12),
                               max_samples=options.max_samples if top else self.chunk + 2,
                               max_steps=budget if top else min(self.chunk, budget),
                               tol=options.tol if top else options.tol * 1e-9)
            tr, least = ctrl._simulate(x, run)
            steps, evals = steps + tr.steps, evals + tr.evaluations
            cut = len(tr.t)
            if not top:
                # switch only into a higher-priority domain: falling back to an edge barely in view is for
                # the start (the rule with the active edge; it ignores the active edge's own margin)
                sel = self._choose(self.margins(tr.q, tr.qdot, options), mode)
                better = np.flatnonzero(sel != mode)
                if better.size:
                    cut = int(better[0])
            parts.append((t0, tr, cut, mode))
            lows.append(least if cut == len(tr.t) else np.fmin.reduce(tr.one_minus_phi[:cut], initial=np.nan))
            if cut < len(tr.t):                     # switch toward the goal
                t0 += tr.t[cut]
                switches.append(t0)
                x, mode = tr.state(cut), int(sel[cut])
                continue
            t0 += tr.t[-1]
            x = tr.state(-1)
            if tr.steps == 0 and not top:           # every step rejected: the integrator cannot go on
                reason = "stalled"
                break
            if top or tr.reason not in ("step limit", "converged") or t0 >= options.t_max or steps >= options.max_steps:
                reason = "time limit" if t0 >= options.t_max else tr.reason
                break
            if tr.reason == "converged":            # at a subgoal no higher priority accepted: cannot happen
                reason = "stalled"                  # when every subgoal lies inside the next domain
                break
        return self._join(parts, switches, reason, steps, evals, options), float(np.fmin.reduce(lows))

    def outcomes(self, x0: np.ndarray, options: Options) -> np.ndarray:
        out = np.full((len(x0), len(registry.SIM_RESULTS)), np.nan)
        col = {name: i for i, name in enumerate(registry.SIM_RESULTS)}
        for row, x in zip(out, x0, strict=True):
            tr, least = self._run(x, Options.make(options, max_samples=4))
            row[col["reason"]] = registry.END_REASONS.index(tr.reason)
            row[col["t"]], row[col["error"]] = tr.t[-1], tr.final_error
            row[col["steps"]], row[col["evals"]], row[col["rejected"]] = tr.steps, tr.evaluations, np.nan
            row[col["phi"]], row[col["one_minus_phi"]] = tr.phi[-1], tr.one_minus_phi[-1]
            row[col["min_one_minus_phi"]] = least                       # over every step, as for one edge
            row[col["x0"]:col["x0"] + 6] = tr.state(-1)
        return out

    def _join(self, parts, switches, reason, steps, evals, options) -> Trajectory:
        keep = [(t0 + tr.t[:cut], tr.q[:cut], tr.z[:cut], tr.phi[:cut], tr.u[:cut], tr.one_minus_phi[:cut],
                 np.full(cut, mode), tr.qdot[:cut] if options.second_order else np.zeros((cut, 0)))
                for t0, tr, cut, mode in parts]
        # the last part ends where the run ended; earlier parts end where the next begins
        t, q, z, phi, u, omp, mode, qdot = (np.concatenate(c) for c in zip(*keep, strict=True))
        err = pose_error(q[-1], self.goal, self.palette[self.goal_edge].compiled.scale)
        converged = reason == "converged" and mode[-1] == self.goal_edge
        return Trajectory(t=t, q=q, z=z, phi=phi, u=u, one_minus_phi=omp, converged=converged, final_error=err,
                          reason=reason, steps=steps, evaluations=evals, plant=options.plant,
                          qdot=qdot if options.second_order else None,
                          options=dict(options.as_dict(), metric=self.metric), mode=mode,
                          switch_times=np.array(switches))
