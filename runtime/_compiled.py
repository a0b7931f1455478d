"""Thin access to the compiled functions of navservo._ext (built from generated/)."""

from __future__ import annotations

import json

import numpy as np

from . import _ext

SIGNATURES: dict = json.loads(_ext.SIGNATURES)


class Compiled:
    """One generated function: call with rows of its first input (n, size) and its shared inputs.

    Returns one float64 array (n, size) per output.  The loop runs in C without the GIL.
    """

    def __init__(self, name: str):
        sig = SIGNATURES[name]
        self.name = name
        self.inputs = [(a["name"], a["size"], a["fields"]) for a in sig["inputs"]]
        self.outputs = [(r["name"], r["size"]) for r in sig["outputs"]]
        self._fn = getattr(_ext, name)

    def pack(self, index: int, values: dict[str, float]) -> np.ndarray:
        """The shared input ``index`` as a vector, from its fields by name."""
        return np.array([values[f] for f in self.inputs[index][2]], dtype=np.float64)

    def __call__(self, rows: np.ndarray, *shared: np.ndarray) -> list[np.ndarray]:
        n = rows.shape[0]
        outs = [np.empty((n, size)) for _, size in self.outputs]
        self._fn(np.ascontiguousarray(rows, dtype=np.float64), *shared, *outs)
        return outs
