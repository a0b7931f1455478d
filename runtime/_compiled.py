"""Thin access to the compiled extension navservo._ext (built from generated/ and runtime/c/).

``Compiled`` calls one generated function over a batch; ``CompiledEdge`` is the frozen
handle of everything the compiled loops need from an edge controller; ``simulate`` and
``simulate_batch`` run the compiled simulator on such a handle.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import _ext, registry

SIGNATURES: dict = json.loads(_ext.SIGNATURES)
#: The enumerations the extension was compiled with (a test checks they are registry's).
ENUMS: dict = json.loads(_ext.ENUMS)
#: (name, blow-up, k it is specialised for or 0, name of its image-space function) of every
#: navigation function, by index.
NAVIGATION_FUNCTIONS: tuple = getattr(_ext, "NAVIGATION_FUNCTIONS", ())


class Compiled:
    """One generated function: call with rows of its first input (n, size) and its shared inputs.

    Returns one float64 array (n, size) per output.  The rows run through the function's batch
    kernel (generated/navservo_batch.c: vectorised, bit-identical to the scalar function) in C
    without the GIL.
    The function is looked up on first use, so importing navservo never depends on which
    functions the extension holds (``navservo generate`` must run before a rebuild).
    """

    def __init__(self, name: str):
        self.name = name

    @cached_property
    def _sig(self):
        if self.name not in SIGNATURES:
            raise RuntimeError(f"the compiled extension has no {self.name}: it is older than generated/; "
                               "rebuild it with `pip install -e .`")
        return SIGNATURES[self.name], getattr(_ext, self.name)

    @property
    def inputs(self):
        return [(a["name"], a["size"], a["fields"]) for a in self._sig[0]["inputs"]]

    @property
    def outputs(self):
        return [(r["name"], r["size"]) for r in self._sig[0]["outputs"]]

    def pack(self, index: int, values: dict[str, float]) -> np.ndarray:
        """Input ``index`` (one row) as a vector, from its fields by name."""
        return np.array([values[f] for f in self.inputs[index][2]], dtype=np.float64)

    def __call__(self, rows: np.ndarray, *shared: np.ndarray) -> list[np.ndarray]:
        sig, fn = self._sig
        n = rows.shape[0]
        outs = [np.empty((n, r["size"])) for r in sig["outputs"]]
        fn(np.ascontiguousarray(rows, dtype=np.float64), *shared, *outs)
        return outs


def navigation_function(blowup: str, k: float) -> tuple[int, str]:
    """(index, name) of the compiled navigation function for this blow-up and k: the one
    specialised for k if there is one (k = 4: no log, exp or pow), else the general one."""
    general = None
    for i, (name, b, special, _) in enumerate(NAVIGATION_FUNCTIONS):
        if b == blowup and special == k:
            return i, name
        if b == blowup and special == 0:
            general = (i, name)
    if general is None:
        raise RuntimeError(f"the compiled extension has no navigation function for blow-up {blowup!r}: "
                           "rebuild it with `pip install -e .`")
    return general


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class CompiledEdge:
    """What the compiled code needs from an edge controller, frozen: the navigation function
    (its index in NAVIGATION_FUNCTIONS and name), the prepared geometry, the goal input
    (blown-up goal image y* and k), the goal configuration q*, the law's metric, gain and
    inertia (see EdgeController), and the body's length scale, the edge's feature span pi3 - pi1, in
    which the loops' tolerances measure lengths."""

    function: int
    name: str
    geometry: np.ndarray
    goal_input: np.ndarray
    goal: np.ndarray
    metric: str = "identity"
    gain: float = 1.0
    inertia: float = 1.0
    scale: float = 1.0

    @property
    def image_function(self) -> str:
        """The name of the image-space function (phi, 1 - phi, grad_z phi, L = dz/dq, curv)."""
        return NAVIGATION_FUNCTIONS[self.function][3]

    def __post_init__(self):
        for f in ("geometry", "goal_input", "goal"):
            object.__setattr__(self, f, _frozen(getattr(self, f)))

    def simulate(self, x0: np.ndarray, options: tuple[dict, dict], max_samples: int):
        """One run of the compiled simulator from x0 = (q0, qdot0) under options (its nav_sim_options and
        nav_run_limits by name, ``Options.compiled``): (samples, results by name), samples = (t, x, phi,
        1 - phi, u, mode) with at most max_samples rows (mode: the unicycle law's, registry.UNICYCLE_MODES)."""
        cap = int(max_samples)
        t, x, phi, omp, u = np.empty(cap), np.empty((cap, 6)), np.empty(cap), np.empty(cap), np.empty((cap, 3))
        mode, res = np.empty(cap), np.empty(len(registry.SIM_RESULTS))
        m = _ext.simulate(self.function, *options, np.ascontiguousarray(x0, dtype=np.float64), self.geometry,
                          self.goal_input, self.goal, t, x, phi, omp, u, mode, res)
        return (t[:m].copy(), x[:m].copy(), phi[:m].copy(), omp[:m].copy(), u[:m].copy(), mode[:m].astype(int)), \
            dict(zip(registry.SIM_RESULTS, res.tolist(), strict=True))

    def simulate_batch(self, x0: np.ndarray, options: tuple[dict, dict]) -> np.ndarray:
        """Results (n, len(SIM_RESULTS)) of one run from each row of x0 = (q0, qdot0)."""
        out = np.empty((len(x0), len(registry.SIM_RESULTS)))
        _ext.simulate_batch(self.function, *options, np.ascontiguousarray(x0, dtype=np.float64), self.geometry,
                            self.goal_input, self.goal, out)
        return out
