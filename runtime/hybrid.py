"""Sequential composition (section 2.3): a hybrid image-based servo for any convex polygon.

Each edge gets an edge controller.  The goal edge's controller drives the body to the
final goal; every other edge's controller drives it to a subgoal at which that edge and
its neighbour toward the goal edge are both in view (the shared vertex on the optical
axis), so it *prepares* the neighbour's controller (Burridge, Rizzi & Koditschek).
Backchaining around the polygon in both directions gives a tree rooted at the goal
controller; a controller's priority is its level in the tree.  The supervisor runs the
highest-priority controller whose domain, with a margin, holds the state; since 1 - phi
never decreases under the active controller, switches only ever move toward the goal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _checks, registry
from .controller import DEFAULT_K, METRICS, EdgeController
from .geometry import Camera, Edge, geometry_vector, sense_all
from .options import Options
from .results import Trajectory
from .servo import Servo


def _se2(theta, x, y):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def _pose(H):
    return np.array([np.arctan2(H[1, 0], H[0, 0]), H[0, 2], H[1, 2]])


def _slowest_rate(ctrl: EdgeController, step: float = 1e-6) -> float:
    """Smallest eigenvalue of the Hessian of phi at the controller's goal (central differences of the
    gradient; the steps in x and y relative to the goal's distance, so that a body of any size works):
    the rate of the slowest mode of the flow there."""
    g = ctrl.goal
    h = step * np.array([1.0, *[max(float(np.hypot(g[1], g[2])), 1e-300)] * 2])
    H = np.array([(ctrl.grad(g + h[i] * e) - ctrl.grad(g - h[i] * e)) / (2 * h[i]) for i, e in enumerate(np.eye(3))])
    return float(np.linalg.eigvalsh(0.5 * (H + H.T))[0])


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
        lengths = np.linalg.norm(sides, axis=1)
        if np.any(lengths <= 1e-12 * max(1.0, np.abs(V).max())):
            i = int(np.argmin(lengths))
            raise ValueError(f"vertices: vertex {i} and vertex {(i + 1) % len(V)} repeat the same point")
        turns = sides[:, 0] * np.roll(sides, -1, axis=0)[:, 1] - sides[:, 1] * np.roll(sides, -1, axis=0)[:, 0]
        if np.all(turns < 0):
            raise ValueError("vertices: the polygon is clockwise; give its vertices counter-clockwise")
        if not np.all(turns > 0):
            i = int(np.argmin(turns))
            raise ValueError(f"vertices: the polygon is not strictly convex (at vertex {(i + 1) % len(V)})")
        if abs(np.sum(np.arctan2(turns, np.sum(sides * np.roll(sides, -1, axis=0), axis=1))) - 2 * np.pi) > 1e-9:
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
        self.vertices = V
        self.feature_fractions = fr
        self.edges = []
        for i in range(len(V)):
            u = sides[i] / lengths[i]
            frame = (float(np.arctan2(u[1], u[0])), float(V[i, 0]), float(V[i, 1]))
            self.edges.append(Edge(tuple((fr[i] * lengths[i]).tolist()), frame=frame))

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


class HybridController(Servo):
    """The hybrid servo of a convex polygon: a palette of edge controllers and a supervisor.

    camera, polygon: the geometry; goal: the body's goal configuration (theta, x, y), at
    which edge ``goal_edge`` must be in view; k: exponent of every navigation function;
    margin: a controller's domain for the supervisor is {1 - phi >= margin} (phi is flat
    near 1, and 1 - phi is accurate far below 1e-12), and every subgoal must lie at least
    100 * margin inside the domain it prepares; metric: every edge controller's (see
    EdgeController), each with its own gain rule.
    """

    polygon: Polygon
    #: Random starts are drawn from this pose box by default (``simulate.random_starts``).
    start_box = ((-np.pi, -3.0, 0.5), (np.pi, 3.0, 7.0))
    #: Steps the active controller runs between the supervisor's checks for a switch.
    chunk = 1000

    def __init__(self, camera: Camera, polygon: Polygon, goal=(0.0, 0.0, 3.0), goal_edge: int = 0,
                 k: float = DEFAULT_K, margin: float = 1e-12, metric: str = "image"):
        if not isinstance(camera, Camera):
            raise ValueError(f"camera: expected a navservo.Camera, got {type(camera).__name__}")
        if not isinstance(polygon, Polygon):
            raise ValueError(f"polygon: expected a navservo.Polygon, got {type(polygon).__name__}")
        n = len(polygon)
        goal_edge = _checks.index(goal_edge, "goal_edge", n, "an edge index")
        _checks.choice(metric, "metric", METRICS)
        margin = _checks.finite_scalar(margin, "margin")
        if not 0 < margin < 0.01:
            raise ValueError(f"margin: must lie in (0, 0.01), got {margin}")
        goal = _checks.vector(goal, "goal", 3)
        self.camera, self.polygon, self.goal, self.goal_edge, self.k, self.margin, self.metric = \
            camera, polygon, goal, int(goal_edge), float(k), margin, metric
        try:
            root = EdgeController(camera, polygon.edges[goal_edge], goal=goal, k=k, metric=metric)
        except ValueError as exc:
            if str(exc).startswith("goal:"):
                raise ValueError(f"goal: the goal edge {goal_edge} is not in view at the goal: "
                                 f"{str(exc).split(': ', 1)[1]}") from None
            raise
        palette: dict[int, EdgeController] = {goal_edge: root}
        self.level = np.zeros(n, dtype=int)
        self.parent = np.full(n, -1)
        self._preparations: list[Preparation] = []
        # backchain around the polygon in both directions toward the goal edge
        for step in range(1, n // 2 + 1):
            for direction in (-1, 1):
                j = (goal_edge + direction * step) % n
                if j in palette:
                    continue
                p = (j - direction) % n
                self.level[j], self.parent[j] = step, p
                palette[j], prep = self._prepare(j, p, palette[p])
                self._preparations.append(prep)
        self._palette: list[EdgeController] = [palette[i] for i in range(n)]

    def __reduce__(self):
        """Pickled as its parameters and rebuilt where it is unpickled (see EdgeController.__reduce__)."""
        return (HybridController, (self.camera, self.polygon, tuple(self.goal.tolist()), self.goal_edge, self.k,
                                   self.margin, self.metric))

    def _prepare(self, j: int, p: int, parent: EdgeController) -> tuple[EdgeController, Preparation]:
        """Edge j's controller, whose subgoal puts the vertex it shares with edge p on the optical axis,
        with the outward bisector there pointing at the camera, at the distance (from a few
        candidates inside edge p's domain with margin) where the flow converges fastest."""
        poly, cam = self.polygon, self.camera
        n = len(poly)
        shared = (j + 1) % n if p == (j + 1) % n else j          # edge i runs from vertex i to i + 1
        normals = []
        for e in (j, p):
            th = poly.edges[e].frame[0]
            normals.append(np.array([np.sin(th), -np.cos(th)]))  # outward: minus the edge frame's y-axis
        bis = normals[0] + normals[1]
        # rotate the body so the outward bisector at the shared vertex points at the camera (-y)
        theta = np.arctan2(-1.0, 0.0) - np.arctan2(bis[1], bis[0])
        R = _se2(theta, 0, 0)[:2, :2]
        rel = (R @ (poly.vertices - poly.vertices[shared]).T).T
        # nearest distance at which the whole body lies within the inner half of the image
        tan_a = np.tan(cam.half_angle)
        size = np.max(np.linalg.norm(rel, axis=1))
        base = max(1e-3 * size, np.max(np.abs(rel[:, 0]) / (0.5 * tan_a) - rel[:, 1]))
        H0inv = np.linalg.inv(_se2(*cam.world_in_camera))
        best, widest = None, -1.0
        for scale in (1.0, 1.25, 1.6, 2.0, 2.5, 3.2, 4.0, 5.0, 6.4, 8.0):
            d = base * scale
            H_cam = _se2(theta, *(np.array([0.0, d]) - R @ poly.vertices[shared]))
            q = _pose(H0inv @ H_cam)
            if not (parent.visible(q) and sense_all(geometry_vector(cam, poly.edges[j]), q[None]).visible[0]):
                continue
            m = float(parent.one_minus_phi(q))
            ctrl = EdgeController(cam, poly.edges[j], goal=q, k=self.k, metric=self.metric)
            # prefer the best-conditioned subgoal: the flow's slowest rate there is the
            # smallest eigenvalue of the Hessian of phi
            rate = _slowest_rate(ctrl)
            if m >= 100 * self.margin and (best is None or rate > best[2]):
                best = (ctrl, m, rate)
            widest = max(widest, m)
        if best is None:
            got = "no placement keeps both in view" if widest < 0 else f"best margin {widest:.3g}"
            raise ValueError(f"polygon: no valid subgoal for edges {j} and {p} with this camera "
                             f"(needs 1 - phi >= {100 * self.margin:.3g} in edge {p}'s domain; {got})")
        ctrl, m, _ = best
        return ctrl, Preparation(edge=j, prepares=p, level=int(self.level[j]), subgoal=ctrl.goal, margin=m)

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

    def margins(self, q) -> np.ndarray:
        """1 - phi of every edge's controller at states q: (N, n), NaN where that edge is out of view."""
        Q, _ = _checks.rows(q, "q")
        return np.column_stack([c.one_minus_phi(Q) for c in self.palette])

    def select(self, q, margins=None) -> np.ndarray | int:
        """The supervisor: the highest-priority controller whose domain (with margin) holds q;
        failing that, the visible edge of highest priority.  Raises if no edge is in view."""
        Q, single = _checks.rows(q, "q")
        M = self.margins(Q) if margins is None else margins
        rank = np.where(M >= self.margin, self.level, np.inf)
        fallback = np.where(np.isfinite(M), self.level + len(self.palette), np.inf)
        choice = np.argmin(np.minimum(rank, fallback), axis=1)
        none = ~np.any(np.isfinite(M), axis=1)
        if none.any():
            raise ValueError(f"q: no edge of the polygon is in view (row {int(np.argmax(none))})")
        return int(choice[0]) if single else choice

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

    def kinetic_energy(self, q, qdot) -> np.ndarray:
        raise ValueError("plant: the hybrid controller runs the first-order plant")

    def metric_velocity(self, q, v) -> np.ndarray:
        raise ValueError("plant: the hybrid controller runs the first-order plant")

    def require_in_view(self, q: np.ndarray, name: str) -> None:
        if not self.in_view(q)[0]:
            raise ValueError(f"{name}: no edge of the polygon is in view")

    def trajectory(self, x0: np.ndarray, options: Options) -> Trajectory:
        """Run the supervisor from x0: the active edge controller is integrated in compiled code,
        in chunks of ``chunk`` steps while a higher-priority controller could take over; the
        switch happens at the first accepted step whose state lies in a higher-priority domain.
        The Trajectory's ``z``, ``phi`` and ``u`` are those of the active controller; ``mode`` is
        the active edge."""
        if options.second_order:
            raise ValueError("plant: the hybrid controller runs the first-order plant")
        q = np.asarray(x0[:3], dtype=float)
        mode = int(self.select(q))
        parts, switches, t0, steps, evals = [], [], 0.0, 0, 0
        while True:
            ctrl = self.palette[mode]
            top = self.level[mode] == 0
            budget = max(1, options.max_steps - steps)
            run = Options.make(options, t_max=max(options.t_max - t0, 1e-12),
                               max_samples=options.max_samples if top else self.chunk + 2,
                               max_steps=budget if top else min(self.chunk, budget))
            tr = ctrl.trajectory(np.concatenate([q, np.zeros(3)]), run)
            steps, evals = steps + tr.steps, evals + tr.evaluations
            cut = len(tr.t)
            if not top:
                M = self.margins(tr.q)
                sel = np.asarray(self.select(tr.q, M))
                better = np.flatnonzero(self.level[sel] < self.level[mode])
                if better.size:
                    cut = int(better[0])
            parts.append((t0, tr, cut, mode))
            if cut < len(tr.t):                     # switch toward the goal
                t0 += tr.t[cut]
                switches.append(t0)
                q, mode = tr.q[cut], int(sel[cut])
                continue
            t0 += tr.t[-1]
            q = tr.q[-1]
            if top or tr.reason not in ("step limit", "converged") or t0 >= options.t_max or steps >= options.max_steps:
                reason = "time limit" if t0 >= options.t_max else tr.reason
                break
            if tr.reason == "converged":            # at a subgoal no higher priority accepted: cannot happen
                reason = "stalled"                  # when every subgoal lies inside the next domain
                break
        return self._join(parts, switches, reason, steps, evals, options)

    def outcomes(self, x0: np.ndarray, options: Options) -> np.ndarray:
        out = np.full((len(x0), len(registry.SIM_RESULTS)), np.nan)
        col = {name: i for i, name in enumerate(registry.SIM_RESULTS)}
        for row, x in zip(out, x0, strict=True):
            tr = self.trajectory(x, Options.make(options, max_samples=4))
            row[col["reason"]] = registry.END_REASONS.index(tr.reason)
            row[col["t"]], row[col["error"]] = tr.t[-1], tr.final_error
            row[col["steps"]], row[col["evals"]], row[col["rejected"]] = tr.steps, tr.evaluations, np.nan
            row[col["phi"]], row[col["one_minus_phi"]] = tr.phi[-1], tr.one_minus_phi[-1]
            row[col["min_one_minus_phi"]] = np.min(tr.one_minus_phi)     # over the kept samples
            row[col["x0"]:col["x0"] + 3] = tr.q[-1]
            row[col["x0"] + 3:col["x0"] + 6] = 0.0
        return out

    def _join(self, parts, switches, reason, steps, evals, options) -> Trajectory:
        keep = [(t0 + tr.t[:cut], tr.q[:cut], tr.z[:cut], tr.phi[:cut], tr.u[:cut], tr.one_minus_phi[:cut],
                 np.full(cut, mode)) for t0, tr, cut, mode in parts]
        # the last part ends where the run ended; earlier parts end where the next begins
        t, q, z, phi, u, omp, mode = (np.concatenate(c) for c in zip(*keep, strict=True))
        d = q[-1] - self.goal
        err = float(np.hypot(np.hypot(np.remainder(d[0] + np.pi, 2 * np.pi) - np.pi, d[1]), d[2]))
        converged = reason == "converged" and mode[-1] == self.goal_edge
        return Trajectory(t=t, q=q, z=z, phi=phi, u=u, one_minus_phi=omp, converged=converged, final_error=err,
                          reason=reason, steps=steps, evaluations=evals,
                          options=dict(options.as_dict(), metric=self.metric), mode=mode,
                          switch_times=np.array(switches))
