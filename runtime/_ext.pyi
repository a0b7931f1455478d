"""Types of the compiled extension navservo._ext (runtime/c/ext.c and the generated tables).

Besides what is declared here, the extension holds one callable per generated function
(``navservo_sense``, ``navservo_eval_rational``, ...): fn(rows, shared inputs..., outputs...),
each a C-contiguous float64 array, filled in place; ``SIGNATURES`` describes them.
"""

from typing import Any

import numpy as np

SIGNATURES: str
ENUMS: str
NAVIGATION_FUNCTIONS: tuple[tuple[str, str, float, str], ...]

def simulate(function: int, x0: np.ndarray, geometry: np.ndarray, goal: np.ndarray, goal_q: np.ndarray,
             options: np.ndarray, t: np.ndarray, x: np.ndarray, phi: np.ndarray, one_minus_phi: np.ndarray,
             u: np.ndarray, results: np.ndarray) -> int: ...
def simulate_batch(function: int, x0: np.ndarray, geometry: np.ndarray, goal: np.ndarray, goal_q: np.ndarray,
                   options: np.ndarray, results: np.ndarray) -> None: ...
def camera_loop(function: int, x0: np.ndarray, truth: np.ndarray, model: np.ndarray, goal: np.ndarray,
                zstar: np.ndarray, qstar: np.ndarray, goal_q: np.ndarray, options: np.ndarray, results: np.ndarray,
                t: np.ndarray, x: np.ndarray, u: np.ndarray) -> int: ...

class Evaluator:
    def __init__(self, function: int, metric: int, gain: float, inertia: float, geometry: np.ndarray,
                 goal: np.ndarray) -> None: ...
    def grad(self, q: Any) -> np.ndarray | None: ...
    def u(self, q: Any) -> np.ndarray | None: ...
    def evaluate(self, q: Any) -> tuple[float, float, np.ndarray] | None: ...

def __getattr__(name: str) -> Any: ...
