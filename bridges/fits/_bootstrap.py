"""Error bars by bootstrap over configurations, for any fit."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from bridges import _validate as check
from bridges._format import value_with_error
from bridges.fits._fit import Fit

__all__ = ["Bootstrap", "bootstrap"]


@dataclass(frozen=True, eq=False)
class Bootstrap:
    """Bootstrap over configurations of a fit.

    Attributes
    ----------
    estimate : Fit or float
        The fit on all configurations.
    stderr : float
        Standard deviation of the fitted value over the replicates (the reference error bar).
    param_stderr : Mapping[str, float]
        The same for every entry of ``estimate.params`` (empty for a plain float estimate).
    replicates : ndarray
        The fitted value of each successful replicate (read-only).
    n_boot, n_failed, n_configurations : int
        Replicates drawn, replicates whose fit raised ValueError (left out; e.g. a resample
        with no size in the fit range), configurations resampled.
    """

    estimate: Fit | float
    stderr: float
    param_stderr: Mapping[str, float]
    replicates: np.ndarray
    n_boot: int
    n_failed: int
    n_configurations: int

    def interval(self, level: float = 0.6827) -> tuple[float, float]:
        """Central percentile interval of the replicates holding ``level`` of them.

        Robust where the replicates are not Gaussian (e.g. a bimodal Eq. 1 fit, see
        :func:`fit_theta2`), where ``stderr`` is inflated by the minority mode.
        """
        if not 0 < level < 1:
            raise ValueError(f"level must be in (0, 1), got {level!r}")
        low, high = np.quantile(self.replicates, [(1 - level) / 2, (1 + level) / 2])
        return float(low), float(high)

    def __str__(self) -> str:
        value = self.estimate.value if isinstance(self.estimate, Fit) else self.estimate
        name = self.estimate.name if isinstance(self.estimate, Fit) else "value"
        failed = f", {self.n_failed} failed" if self.n_failed else ""
        return (f"{name} = {value_with_error(value, self.stderr)} (bootstrap over "
                f"{self.n_configurations} configurations, {self.n_boot} replicates{failed})")


def _pool(configurations: Sequence, picks: np.ndarray, arrays: bool):
    chosen = [configurations[k] for k in picks]
    return np.concatenate(chosen) if arrays else chosen


def bootstrap(fit: Callable[..., Fit | float], configurations: Sequence, n_boot: int = 1000,
              seed: int | np.random.Generator | None = None, **kwargs) -> Bootstrap:
    """Bootstrap a fit over configurations: resample configurations with replacement.

    Parameters
    ----------
    fit : callable
        ``fit(data, **kwargs)`` returning a :class:`Fit` or a float, e.g. ``exponential``.
    configurations : sequence
        One entry per configuration (independent packing). If every entry is a 1-D array
        (e.g. its bridge sizes) the fit receives the concatenation of the resampled entries;
        otherwise (e.g. bridge tables) it receives the list of resampled entries, which every
        function of :mod:`bridges.stats` accepts.
    n_boot : int
        Number of replicates, 2 to ``bridges._validate.MAX_REPLICATES`` (100 000).
    seed : int or numpy.random.Generator
        Randomness of the resampling.
    **kwargs
        Passed on to ``fit``.

    Returns
    -------
    Bootstrap

    Examples
    --------
    >>> from bridges.fits import exponential
    >>> rng = np.random.default_rng(3)
    >>> per_configuration = [1 + rng.geometric(0.4, size=200) for _ in range(50)]
    >>> result = bootstrap(exponential, per_configuration, n_boot=200, seed=4)
    >>> result.n_configurations, result.n_failed
    (50, 0)
    """
    if len(configurations) < 2:
        raise ValueError(f"bootstrap over configurations needs at least 2, "
                         f"got {len(configurations)}")
    if isinstance(n_boot, bool) or int(n_boot) != n_boot or n_boot < 2:
        raise ValueError(f"n_boot must be an integer >= 2, got {n_boot!r}")
    check.at_most(n_boot, check.MAX_REPLICATES, "n_boot")
    arrays = all(isinstance(c, np.ndarray | list | tuple) and np.ndim(c) == 1
                 and np.asarray(c).dtype.names is None for c in configurations)
    if arrays:
        configurations = [np.asarray(c) for c in configurations]
    everything = np.arange(len(configurations))
    estimate = fit(_pool(configurations, everything, arrays), **kwargs)
    names = list(estimate.params) if isinstance(estimate, Fit) else []
    rng = check.generator(seed)
    values, params, failed = [], [], 0
    for _ in range(int(n_boot)):
        picks = rng.integers(0, len(configurations), len(configurations))
        try:
            replicate = fit(_pool(configurations, picks, arrays), **kwargs)
        except ValueError:
            failed += 1
            continue
        if isinstance(replicate, Fit):
            values.append(replicate.value)
            params.append([replicate.params[name] for name in names])
        else:
            values.append(float(replicate))
    if len(values) < max(2, n_boot // 2):
        raise ValueError(f"{failed} of {n_boot} bootstrap replicates failed: too few "
                         f"configurations for this fit")
    values = np.array(values)
    check.readonly(values)
    spread = np.std(np.array(params), axis=0, ddof=1) if names else []
    return Bootstrap(estimate, float(np.std(values, ddof=1)),
                     MappingProxyType(dict(zip(names, map(float, spread), strict=True))),
                     values, int(n_boot), failed, len(configurations))
