"""Moments of ln n under the discrete power law P(n) = n^-tau / zeta(tau, n_min), n >= n_min.

The power-law MLE needs zeta(tau, n_min) and its first two derivatives in tau, which
scipy does not provide. They are the sums S_j = sum_{n >= n_min} (ln n)^j n^-tau, j = 0, 1, 2,
computed here as a direct sum over the first ``DIRECT_TERMS`` integers plus an Euler-Maclaurin
tail (integral, half end term, first Bernoulli correction). The next correction term is
below 1e-12 of the sum for every tau > 1 and n_min >= 1, so the moments are accurate to
about 1e-12 relative (tests check S_0 against scipy.special.zeta and the derivatives against
mpmath). Every sum is scaled by n_min^tau so that nothing under- or overflows at large tau.
"""

from __future__ import annotations

import numpy as np

DIRECT_TERMS = 256


def log_moments(tau: float, n_min: int) -> tuple[float, float, float]:
    """ln zeta(tau, n_min), and the mean and variance of ln n under the power law.

    Requires tau > 1 and an integer n_min >= 1 (the caller validates).
    """
    log_n_min = np.log(n_min)
    n = np.arange(n_min, n_min + DIRECT_TERMS, dtype=np.float64)
    log_n = np.log(n)
    weights = np.exp(-tau * (log_n - log_n_min))  # n^-tau in units of n_min^-tau
    direct = np.array([weights.sum(), (weights * log_n).sum(), (weights * log_n**2).sum()])

    # Tail from m = n_min + DIRECT_TERMS on: integral of f + f(m)/2 - f'(m)/12.
    m = float(n_min + DIRECT_TERMS)
    u = np.log(m)
    c = tau - 1.0
    scale_m = np.exp(-tau * (u - log_n_min))  # m^-tau, scaled
    integral = m * scale_m * np.array([1.0 / c, u / c + 1.0 / c**2,
                                       u**2 / c + 2.0 * u / c**2 + 2.0 / c**3])
    end = scale_m * np.array([1.0, u, u**2])
    slope = scale_m / m * np.array([-tau, 1.0 - tau * u, 2.0 * u - tau * u**2])
    s0, s1, s2 = direct + integral + 0.5 * end - slope / 12.0

    mean = s1 / s0
    variance = max(s2 / s0 - mean**2, 0.0)
    return float(np.log(s0) - tau * log_n_min), float(mean), float(variance)
