"""The interface every controller implements, so that simulate, monte_carlo, sweep, config and
plots work on any of them (EdgeController, HybridController) without asking which it is."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .controller import EdgeController
    from .geometry import Camera, Edge
    from .hybrid import Polygon
    from .options import Options
    from .results import Trajectory


class Servo(ABC):
    """A controller the loops can run: the interface both EdgeController and HybridController implement.

    camera, goal: the camera and the goal configuration q*; edges: every edge it servos on,
    and polygon: their body (None for a single edge); start_box: the pose box ((lo), (hi))
    random starts are drawn from by default.
    """

    camera: Camera
    goal: np.ndarray
    polygon: Polygon | None
    start_box: tuple

    @property
    @abstractmethod
    def edges(self) -> list[Edge]: ...


    @property
    @abstractmethod
    def palette(self) -> list[EdgeController]:
        """The edge controllers the servo switches among (one for a single edge)."""
        ...

    @abstractmethod
    def margins(self, q, qdot=None, options: Options | None = None) -> np.ndarray:
        """(N, len(palette)) 1 - phi of every controller of the palette at states q, NaN where its edge is
        out of view; with velocities qdot, the energy margin of each controller's second-order law
        under the run's options (``EdgeController.energy_margin``), NaN where it keeps no edge in view."""
        ...

    @abstractmethod
    def select(self, q, margins=None) -> np.ndarray | int:
        """The supervisor: the index into ``palette`` of the controller that acts at each state
        (margins: 1 - phi of each, NaN where its edge is not usable)."""
        ...

    @abstractmethod
    def in_view(self, q) -> np.ndarray:
        """(N,) bool: whether the servo can act at each state (some edge it servos on is in view)."""
        ...

    @abstractmethod
    def active_one_minus_phi(self, q) -> np.ndarray:
        """(N,) 1 - phi of the controller the servo runs at each state (NaN where none)."""
        ...

    @abstractmethod
    def kinetic_energy(self, q, qdot) -> np.ndarray:
        """(N,) the kinetic part of the second-order law's energy, scaled so that phi + it < 1 keeps
        the features in view."""
        ...

    @abstractmethod
    def metric_velocity(self, q, v) -> np.ndarray:
        """(N, 3) the velocities at states q whose ``kinetic_energy`` is ``|v|^2 / 2``."""
        ...

    @abstractmethod
    def require_in_view(self, q: np.ndarray, name: str) -> None:
        """Raise ValueError naming ``name`` and the reason if the servo cannot act at state q."""
        ...

    @abstractmethod
    def trajectory(self, x0: np.ndarray, options: Options) -> Trajectory:
        """One closed-loop run from x0 = (q0, qdot0)."""
        ...

    @abstractmethod
    def outcomes(self, x0: np.ndarray, options: Options) -> np.ndarray:
        """(n, len(registry.SIM_RESULTS)): how a run from each row of x0 = (q0, qdot0) ends."""
        ...


def require_servo(controller, name: str = "controller") -> Servo:
    """controller, if it is one navservo can run; else a ValueError naming ``name``."""
    if not isinstance(controller, Servo):
        raise ValueError(f"{name}: expected a navservo.EdgeController or navservo.HybridController, "
                         f"got {type(controller).__name__}")
    return controller
