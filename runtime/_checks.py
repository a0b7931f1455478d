"""Input validation: clear errors that name the parameter and the reason, before any work."""

from __future__ import annotations

import numpy as np

from . import registry


class ParameterError(ValueError):
    """A bad value of one parameter (or flag, or key): ``parameter`` names it and ``reason`` says why.

    The message is "parameter: reason".  Code that must tell parameters apart reads these attributes, never
    the message; as a ``ValueError`` it is caught by ``except ValueError`` too.

    Parameters
    ----------
    parameter : str
        The parameter's name (a dotted path for a configuration key).
    reason : str
        Why its value is refused.
    """

    def __init__(self, parameter: str, reason: str):
        super().__init__(f"{parameter}: {reason}")
        self.parameter, self.reason = parameter, reason


def exponent(k, name: str = "k") -> float:
    """phi's exponent: a finite k > registry.K_MIN = 7/2, for which phi is a navigation function."""
    k = finite_scalar(k, name)
    if not k > registry.K_MIN:
        raise ParameterError(name, f"must exceed 7/2 for phi to be a navigation function, got {k}")
    return k


def choice(value, name: str, options) -> None:
    """value must be one of options (a sequence or the keys of a dict)."""
    if value not in options:
        raise ParameterError(name, f"must be one of {', '.join(options)}, got {value!r}")


def _holds_bool(value, depth: int = 0) -> bool:
    """Whether a list or tuple (nested up to 3 deep) holds a bool (which numpy would read as 0 or 1)."""
    if isinstance(value, (bool, np.bool_)):
        return True
    if depth < 3 and isinstance(value, (list, tuple)):
        return any(_holds_bool(v, depth + 1) for v in value)
    return False


def real_array(value, name: str, expected: str = "real numbers", copy: bool = True) -> np.ndarray:
    """value as a float64 array if it holds real numbers only: no strings, booleans, complex values,
    masked arrays (their mask would be ignored) or integers too large for a float.  With copy=False a
    float64 array comes back as itself (for arguments only read)."""
    if np.ma.isMaskedArray(value):
        raise ParameterError(name, "a masked array's mask would be ignored; fill or drop the masked entries first")
    if isinstance(value, (str, bytes, bool, np.bool_)) or _holds_bool(value):
        raise ParameterError(name, f"expected {expected}, got booleans or text: {value!r}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, RuntimeError):     # RuntimeError: the sequence changed while read
        raise ParameterError(name, f"expected {expected}, got {value!r}") from None
    if arr.dtype.kind not in "iuf":
        what = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "strings"}.get(arr.dtype.kind)
        raise ParameterError(name, f"expected {expected}, got {what or 'values that are not all real numbers'}: "
                         f"{value!r}")
    return arr.astype(np.float64, copy=copy)


def finite_scalar(value, name: str) -> float:
    arr = real_array(value, name, "a real number")
    if arr.ndim != 0:
        raise ParameterError(name, f"expected one real number, got shape {arr.shape}")
    x = float(arr)
    if not np.isfinite(x):
        raise ParameterError(name, f"must be finite, got {x}")
    return x


def positive_scalar(value, name: str) -> float:
    x = finite_scalar(value, name)
    if not x > 0:
        raise ParameterError(name, f"must be positive, got {x}")
    return x


def limit(value, name: str) -> float:
    """A limit: finite and >= 0, 0 meaning none."""
    x = finite_scalar(value, name)
    if not x >= 0:
        raise ParameterError(name, f"must be >= 0 (0: no limit), got {x:g}")
    return x


def vector(value, name: str, size: int) -> np.ndarray:
    """A finite float64 vector of exactly ``size`` entries."""
    arr = real_array(value, name)
    if arr.shape != (size,):
        raise ParameterError(name, f"expected shape ({size},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, f"must be finite, got {arr.tolist()}")
    return arr


def rows(value, name: str, size: int = 3) -> tuple[np.ndarray, bool]:
    """States as an (n, size) float64 array, and whether a single (size,) vector was given."""
    arr = real_array(value, name, f"an array of shape ({size},) or (N, {size}) of real numbers", copy=False)
    single = arr.ndim == 1
    if single:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] != size:
        raise ParameterError(name, f"expected shape ({size},) or (N, {size}), got {np.shape(value)}")
    # a NaN or an infinity makes the sum non-finite (cheaper than isfinite over the batch); so may a sum
    # that overflows, which the exact test then clears
    with np.errstate(over="ignore", invalid="ignore"):
        total = arr.sum()
    if not np.isfinite(total) and not np.isfinite(arr).all():
        row = int(np.argmin(np.isfinite(arr).all(axis=1)))
        raise ParameterError(name, f"non-finite values in row {row}: {arr[row].tolist()}")
    return arr, single


def whole(value, name: str, least: int, most: int = 2**62) -> int:
    """A whole number (an int, or a float with no fraction; not a bool) from ``least`` to ``most``."""
    ok = isinstance(value, (int, np.integer)) or (isinstance(value, float) and value.is_integer())
    if isinstance(value, (bool, np.bool_)) or not ok or not least <= value <= most:
        span = f"of at least {least}" if most == 2**62 else f"from {least} to {most}"
        raise ParameterError(name, f"must be a whole number {span}, got {value!r}")
    return int(value)


def box(value, name: str = "box") -> tuple[np.ndarray, np.ndarray]:
    """A pose box ((lo theta, lo x, lo y), (hi theta, hi x, hi y)) with lo < hi, finite."""
    arr = real_array(value, name)
    if arr.shape != (2, 3):
        raise ParameterError(name, f"expected ((lo theta, lo x, lo y), (hi theta, hi x, hi y)), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or not np.all(arr[0] < arr[1]):
        raise ParameterError(name, f"need finite bounds with lo < hi in every coordinate, got {arr.tolist()}")
    return arr[0], arr[1]


def index(value, name: str, n: int, what: str = "an index") -> int:
    """An index into n things: a whole number in 0..n-1 (not a bool, not negative)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not 0 <= value < n:
        raise ParameterError(name, f"must be {what} in 0..{n - 1}, got {value!r}")
    return int(value)
