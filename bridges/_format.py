"""One way to print a value with its error bar, for every report, table and legend."""

from __future__ import annotations

import math

__all__ = ["value_with_error"]


def value_with_error(value: float, stderr: float = math.nan, digits: int = 2) -> str:
    """``value ± stderr``, the error to ``digits`` significant digits and the value to the
    same decimal place; without a usable error (not finite, not positive, or below 1e-9 of
    the value: rounding noise, not an error bar), the value to 4 significant digits (a whole
    number as it is); ``"n/a"`` for a value that is not finite.

    Examples
    --------
    >>> value_with_error(0.64612, 0.0213)
    '0.646 ± 0.021'
    >>> value_with_error(6.075325399892070, 8.9e-16)
    '6.075'
    >>> value_with_error(6.0753253998, math.nan), value_with_error(18000.0)
    ('6.075', '18000')
    """
    if not math.isfinite(value):
        return "n/a"
    if not (math.isfinite(stderr) and stderr > 1e-9 * max(abs(value), 1.0)):
        if value == round(value) and abs(value) < 1e9:
            return f"{value:.0f}"
        return f"{value:.4g}"
    decimals = max(0, digits - 1 - math.floor(math.log10(stderr)))
    return f"{value:.{decimals}f} ± {stderr:.{decimals}f}"
