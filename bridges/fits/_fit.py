"""The result of every fit, :class:`Fit`, and the input checks the fits share."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from bridges import _validate as check
from bridges._format import value_with_error

__all__ = ["Fit"]


def _format_bound(bound: float) -> str:
    if math.isinf(bound):
        return "∞"
    return f"{bound:g}"


@dataclass(frozen=True, eq=False)
class Fit:
    """The result of a fit.

    Attributes
    ----------
    name : str
        Symbol of the fitted quantity, e.g. ``"α"``.
    value, stderr : float
        The estimate and its analytic standard error.
    params : Mapping[str, float]
        Every parameter of the fitted law (read-only), e.g. ``alpha`` and ``log_norm`` (the
        fitted ln P(n) is ``log_norm - alpha * n``).
    param_names : tuple of str
        The fitted parameters, in the order of the rows of ``covariance``.
    covariance : ndarray, shape (p, p)
        Covariance of the fitted parameters (read-only).
    method : str
        ``"mle"``, ``"lsq"`` or ``"wls"``.
    n_used : int
        Number of data points (bridges for size fits, points for curve fits) used.
    n_min, n_max : float
        The range of the independent variable used; ``n_max`` is ``inf`` for an unbounded law.
    variable, unit : str
        Name of the independent variable and of what ``n_used`` counts (for display).
    """

    name: str
    value: float
    stderr: float
    params: Mapping[str, float]
    param_names: tuple[str, ...]
    covariance: np.ndarray
    method: str
    n_used: int
    n_min: float
    n_max: float
    variable: str = "n"
    unit: str = "bridges"

    def __post_init__(self) -> None:
        covariance = np.array(self.covariance, dtype=np.float64, copy=True)
        check.readonly(covariance)
        object.__setattr__(self, "covariance", covariance)
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))

    @property
    def param_stderr(self) -> dict[str, float]:
        """Standard error of each fitted parameter (square roots of the covariance diagonal)."""
        return {name: float(np.sqrt(max(self.covariance[k, k], 0.0)))
                for k, name in enumerate(self.param_names)}

    def __str__(self) -> str:
        return (f"{self.name} = {value_with_error(self.value, self.stderr)} ({self.method}, "
                f"{self.variable}={_format_bound(self.n_min)}..{_format_bound(self.n_max)}, "
                f"{self.n_used} {self.unit})")

    def __repr__(self) -> str:
        return f"Fit({self})"


# ------------------------------------------------------------------------------ validation
def _real_array(values, what: str) -> np.ndarray:
    """A finite, non-empty 1-D float64 array, or ValueError naming the problem."""
    try:
        array = np.asarray(values)
    except ValueError as error:  # ragged input
        raise ValueError(f"{what} must be a 1-D array of numbers ({error})") from None
    if array.dtype.kind not in "biuf":
        raise ValueError(f"{what} must contain real numbers, got dtype {array.dtype}")
    array = np.asarray(array, dtype=np.float64)
    if array.ndim != 1:
        raise ValueError(f"{what} must be 1-D, got shape {array.shape}")
    if array.size == 0:
        raise ValueError(f"{what} is empty")
    bad = ~np.isfinite(array)
    if bad.any():
        raise ValueError(f"{what} contains NaN or inf (first at index {int(np.argmax(bad))})")
    return array



def _weights(weights, length: int, against: str) -> np.ndarray | None:
    """Validated inverse-variance weights, one per point of ``against`` (None stays None)."""
    if weights is None:
        return None
    w = _real_array(weights, "weights")
    if len(w) != length:
        raise ValueError(f"weights has length {len(w)} but {against} has {length}")
    if np.any(w <= 0):
        raise ValueError("weights must be positive")
    return w
