"""The package's conventions for user input and results, in one place.

- A value of the wrong *type* raises ``TypeError``; a value of the right type that is out of
  range or not finite raises ``ValueError``. Either way the message names the argument.
- ``tol`` (the relative contact gap tolerance) is keyword-only and never has a silent default:
  it sets the coordination number and with it every bridge statistic.
- Seeds follow one rule everywhere: ``None`` (fresh entropy from the operating system), a
  non-negative int, a :class:`numpy.random.SeedSequence` or a :class:`numpy.random.Generator`,
  exactly what :func:`numpy.random.default_rng` takes; the same int gives the same result.
- Arrays of result objects are read-only, through :func:`readonly` (and :class:`FrozenArrays`
  for dataclasses).
- Counts that set time or memory are bounded (the ``MAX_*`` constants, stated in the
  command's ``--help``): a larger one cannot be met on any machine the package targets and
  is refused before any work, never left to run for days or end in a bare MemoryError.
"""

from __future__ import annotations

import numbers
from dataclasses import fields

import numpy as np

MAX_GRAINS = 10**6  # mobile grains of a simulation: ~30 s per shaking cycle at this size
MAX_CYCLES = 10**9  # cycles of one run: over 100 days at the fastest ~10 ms per cycle
MAX_CONFIGURATIONS = 10**6  # configurations of an ensemble, all conditions and runs
MAX_REPLICATES = 10**5  # bootstrap replicates: 100 times the default of the summaries
MAX_ARCHIVE_BYTES = 2**30  # what an .npz archive may inflate to: 40 million grains' fields


def _is_real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def real(value, name: str) -> float:
    """A finite float; TypeError for a non-number (a bool is not a length), ValueError for
    NaN or infinity."""
    if not _is_real(value):
        if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
            value = value.item()
        else:
            raise TypeError(f"{name} must be a real number, got {type(value).__name__} "
                            f"{value!r}")
    number = float(value)
    if not np.isfinite(number):
        raise ValueError(f"{name} must be finite, got {number}")
    return number


def positive(value, name: str) -> float:
    """A finite float > 0."""
    number = real(value, name)
    if number <= 0:
        raise ValueError(f"{name} must be positive, got {number}")
    return number


def non_negative(value, name: str) -> float:
    """A finite float >= 0."""
    number = real(value, name)
    if number < 0:
        raise ValueError(f"{name} must be >= 0, got {number}")
    return number


def count(value, name: str, minimum: int = 0, maximum: int | None = None) -> int:
    """An integer >= ``minimum`` and, given one, <= ``maximum`` (:func:`at_most`); a float
    that is a whole number is accepted, a bool not."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    if not isinstance(value, numbers.Integral) and (not np.isfinite(value)
                                                     or int(value) != value):
        raise ValueError(f"{name} must be a whole number, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if maximum is not None:
        at_most(value, maximum, name)
    return int(value)


def at_most(value, maximum: int, name: str) -> None:
    """Refuse a count above its bound (one of the ``MAX_*`` constants), before any work."""
    if value > maximum:
        raise ValueError(f"{name} = {value} is above its bound of {maximum}: it cannot be met "
                         f"in time or memory, refused before any work")


def tol(value) -> float:
    """The relative contact gap tolerance: in (-1, 1] (negative selects overlaps; 1 is a gap
    of a whole pair diameter, beyond any contact)."""
    number = real(value, "tol")
    if not -1.0 < number <= 1.0:
        raise ValueError(f"tol must be greater than -1 and at most 1 (a relative gap), "
                         f"got {number}")
    return number


def choice(value, allowed, name: str) -> str:
    """``value`` if it is one of ``allowed`` (strings)."""
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a string, one of {sorted(allowed)}, "
                        f"got {type(value).__name__}")
    if value not in allowed:
        raise ValueError(f"{name} must be one of {sorted(allowed)}, got {value!r}")
    return value


def seed(value):
    """A seed as the package takes it (module docstring); TypeError or ValueError otherwise."""
    if value is None or isinstance(value, np.random.Generator | np.random.SeedSequence):
        return value
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise TypeError(f"seed must be None, a non-negative int, a numpy SeedSequence or a "
                        f"numpy Generator, got {type(value).__name__} {value!r}")
    if value < 0:
        raise ValueError(f"seed must be non-negative, got {value}")
    return int(value)


def generator(value) -> np.random.Generator:
    """A numpy Generator from a seed (the Generator itself when one is given)."""
    return np.random.default_rng(seed(value))


def entropy(value) -> int:
    """One integer (< 2**64) from a seed, for code that derives its own streams from it.

    An int is returned unchanged, so the streams of an int seed are those it always gave.
    """
    value = seed(value)
    if isinstance(value, int):
        return value
    if isinstance(value, np.random.Generator):
        return int(value.integers(0, 2**63))
    sequence = np.random.SeedSequence() if value is None else value
    return int(sequence.generate_state(1, dtype=np.uint64)[0])


def readonly(array: np.ndarray) -> np.ndarray:
    """Mark ``array`` read-only and return it (the one mechanism of every result object)."""
    array.setflags(write=False)
    return array


class FrozenArrays:
    """Dataclass mixin: every array field is copied and made read-only after construction."""

    def __post_init__(self) -> None:
        for item in fields(self):
            value = getattr(self, item.name)
            if isinstance(value, np.ndarray):
                object.__setattr__(self, item.name, readonly(value.copy()))
