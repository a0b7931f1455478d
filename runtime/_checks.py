"""Input validation: clear errors that name the parameter and the reason, before any work."""

from __future__ import annotations

import numpy as np


def choice(value, name: str, options) -> None:
    """value must be one of options (a sequence or the keys of a dict)."""
    if value not in options:
        raise ValueError(f"{name}: must be one of {', '.join(options)}, got {value!r}")


def finite_scalar(value, name: str) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}: expected a real number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a real number, got {value!r}") from None
    if not np.isfinite(x):
        raise ValueError(f"{name}: must be finite, got {x}")
    return x


def positive_scalar(value, name: str) -> float:
    x = finite_scalar(value, name)
    if not x > 0:
        raise ValueError(f"{name}: must be positive, got {x}")
    return x


def vector(value, name: str, size: int) -> np.ndarray:
    """A finite float64 vector of exactly ``size`` entries."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {size} real numbers, got {value!r}") from None
    if arr.shape != (size,):
        raise ValueError(f"{name}: expected shape ({size},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite, got {arr.tolist()}")
    return arr


def rows(value, name: str, size: int = 3) -> tuple[np.ndarray, bool]:
    """States as an (n, size) float64 array, and whether a single (size,) vector was given."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected an array of shape ({size},) or (N, {size})") from None
    single = arr.ndim == 1
    if single:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] != size:
        raise ValueError(f"{name}: expected shape ({size},) or (N, {size}), got {np.shape(value)}")
    if not np.isfinite(arr).all():
        row = int(np.argmin(np.isfinite(arr).all(axis=1)))
        raise ValueError(f"{name}: non-finite values in row {row}: {arr[row].tolist()}")
    return arr, single


def whole(value, name: str, least: int) -> int:
    """A whole number (an int, or a float with no fraction; not a bool) of at least ``least``."""
    ok = isinstance(value, (int, np.integer)) or (isinstance(value, float) and value.is_integer())
    if isinstance(value, (bool, np.bool_)) or not ok or value < least:
        raise ValueError(f"{name}: must be a whole number of at least {least}, got {value!r}")
    return int(value)
