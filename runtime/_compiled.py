"""Thin access to the compiled functions of navservo._ext (built from generated/)."""

from __future__ import annotations

import json
from functools import cached_property

import numpy as np

from . import _ext

SIGNATURES: dict = json.loads(_ext.SIGNATURES)


class Compiled:
    """One generated function: call with rows of its first input (n, size) and its shared inputs.

    Returns one float64 array (n, size) per output.  The loop runs in C without the GIL.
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
