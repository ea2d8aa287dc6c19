"""Fits of the paper's laws: α, τ, ν, Eq. 1, with error bars.

Every fit returns a :class:`Fit`. Its ``stderr`` is the analytic one (Fisher information for
the maximum-likelihood fits, the least-squares covariance otherwise), which treats bridges as
independent draws. Bridges of one configuration are not independent, so the reference error
bar is :func:`bootstrap` over configurations; the figures and the comparison with the paper
quote the bootstrap stderr, with the analytic one beside it as a check.

- :func:`exponential`: α of P(n) ∝ e^{-αn} (linear bridges), maximum likelihood of the
  truncated discrete law by default, ``method="lsq"`` for the paper's least squares on ln P.
- :func:`power_law`: τ of P(n) ∝ n^{-τ} (all bridges, n >= 7), discrete maximum likelihood
  (Clauset, Shalizi & Newman 2009) by default, ``method="lsq"`` on a log-binned histogram.
- :func:`scaling`: the exponent of y ∝ x^ν by least squares in log-log; every caller says
  ``weights=None`` (unweighted) or gives weights and a ``sigma_floor``.
- :func:`nu`: the ν recipe from bridge tables, R_n of linear bridges against n - 1,
  unweighted, sizes seen at least :data:`NU_MIN_COUNT` times (``weighting="counting"`` for
  the floored weighted variant).
- :func:`theta2`: Eq. 1, <Θ²>(s), evaluated stably for every a·s >= 0; :func:`fit_theta2`.
- :func:`alpha`, :func:`tau`, :func:`eq1`, :func:`exponential_tail` (of p(b)), like :func:`nu`:
  the same fits taken from bridge tables
  (one per configuration), the form :func:`bootstrap` resamples.
"""


from bridges.fits._bootstrap import Bootstrap, bootstrap
from bridges.fits._fit import Fit
from bridges.fits._nu import NU_MIN_COUNT, NU_SIGMA_FLOOR, nu
from bridges.fits._size_laws import exponential, power_law, scaling
from bridges.fits._tables import alpha, eq1, exponential_tail, tau
from bridges.fits._theta2 import fit_theta2, theta2

__all__ = [
    "NU_MIN_COUNT",
    "NU_SIGMA_FLOOR",
    "Bootstrap",
    "Fit",
    "alpha",
    "bootstrap",
    "eq1",
    "exponential",
    "exponential_tail",
    "fit_theta2",
    "nu",
    "power_law",
    "scaling",
    "tau",
    "theta2",
]
