"""Distributions of bridge descriptors, pooled over configurations, with counting error bars.

Every function takes a bridge table or a sequence of them, one per configuration. A table is
anything with named columns ``table["size"]`` etc.: the dict returned by ``BridgeSet.table()``
(columns size, kind ('linear' | 'complex'), base_extension, theta, end_to_end, n_base, members,
base; only the first five are read here), a numpy structured array, a pandas DataFrame, or an
object with a ``table()`` method. Rows of all configurations are pooled (concatenated).

Error bars are the multinomial (counting) standard errors of the pooled sample; they treat
bridges as independent. Bridges of one configuration are correlated, so for fitted exponents
use :func:`bridges.fits.bootstrap` over configurations (with :func:`by_configuration`).

Angles are whatever the table holds (radians in ``bridges``). Every function takes ``kind``
(``"linear"``, the default everywhere, ``"complex"`` or ``"all"``), and the keyword
``exclude_spanning`` (default False): True leaves out the bridges whose ``spans_box`` column
is True, those wider than half the periodic box or wrapping around it, whose b, Θ and R
depend on how they were unwrapped (:mod:`bridges._descriptors`). A table without that column
cannot be filtered so (ValueError).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from bridges import _validate as check
from bridges._docs import filled
from bridges._table import KINDS

# Histograms and size distributions refuse more bins than this before allocating: no sample
# of bridges needs them, and 1e9 of them would exhaust the memory.
MAX_BINS = 10**7

__all__ = [
    "BinnedSizeDistribution",
    "Ccdf",
    "ConditionalHistograms",
    "Histogram",
    "LinearShare",
    "SizeDistribution",
    "SizeMoments",
    "by_configuration",
    "ccdf",
    "column",
    "conditional",
    "histogram",
    "linear_share",
    "log_bin_edges",
    "log_binned",
    "mean_square",
    "pooled",
    "size_distribution",
]

# ------------------------------------------------------------------------------- tables
def _is_table(obj) -> bool:
    return (isinstance(obj, Mapping) or hasattr(obj, "columns") or hasattr(obj, "table")
            or (isinstance(obj, np.ndarray) and obj.dtype.names is not None))


def _configurations(tables) -> list:
    """The list of per-configuration tables, or ValueError."""
    if _is_table(tables):
        tables = [tables]
    elif not isinstance(tables, Sequence) or isinstance(tables, str | bytes):
        raise ValueError("expected a bridge table (columns size, kind, ...) or a sequence of "
                         f"them, got {type(tables).__name__}")
    configurations = []
    for k, table in enumerate(tables):
        if hasattr(table, "table") and not isinstance(table, Mapping):
            table = table.table()
        if not _is_table(table):
            raise ValueError(f"configuration {k} is not a bridge table "
                             f"(got {type(table).__name__})")
        configurations.append(table)
    if not configurations:
        raise ValueError("no configurations given")
    return configurations


def _read(table, name: str, k: int) -> np.ndarray:
    try:
        values = table[name]
    except (KeyError, ValueError, IndexError):
        raise ValueError(f"configuration {k} has no column {name!r}") from None
    return np.asarray(values)


def _numeric(table, name: str, k: int) -> np.ndarray:
    values = _read(table, name, k)
    if values.ndim != 1:
        raise ValueError(f"column {name!r} of configuration {k} must be 1-D, "
                         f"got shape {values.shape}")
    if values.dtype.kind not in "biuf":
        raise ValueError(f"column {name!r} of configuration {k} must be numeric, "
                         f"got dtype {values.dtype}")
    return values.astype(np.float64)


def _check_kind(kind: str) -> None:
    if kind not in (*KINDS, "all"):
        raise ValueError(f"kind must be 'linear', 'complex' or 'all', got {kind!r}")


def _gather(tables, names: tuple[str, ...], kind: str,
            exclude_spanning: bool = False) -> tuple[list[np.ndarray], np.ndarray]:
    """Columns ``names`` pooled over configurations, rows of ``kind`` only (and not spanning
    the box if ``exclude_spanning``), validated (aligned, finite); and the configuration of
    each selected row.

    The tables are read one by one (cheap) and validated once on the pooled arrays; an error
    names the configuration of the first bad row.
    """
    _check_kind(kind)
    configurations = _configurations(tables)
    wanted = names if kind == "all" else (*names, "kind")
    columns: list[list[np.ndarray]] = [[] for _ in wanted]
    for k, table in enumerate(configurations):
        read = [_numeric(table, name, k) for name in names]
        if kind != "all":
            read.append(_read(table, "kind", k))
        for name, values in zip(wanted[1:], read[1:], strict=True):
            if len(values) == len(read[0]):
                continue
            if name == "kind":
                raise ValueError(f"configuration {k}: column 'kind' has {len(values)} rows "
                                 f"but {names[0]!r} has {len(read[0])}")
            raise ValueError(f"configuration {k}: columns {names[0]!r} and {name!r} have "
                             f"different lengths ({len(read[0])} and {len(values)})")
        if exclude_spanning:
            spans = _read(table, "spans_box", k)
            if spans.dtype != np.bool_ or spans.shape != read[0].shape:
                raise ValueError(f"column 'spans_box' of configuration {k} must be boolean "
                                 f"with one row per bridge, got {spans.dtype} {spans.shape}")
            read = [values[~spans] for values in read]
        for store, values in zip(columns, read, strict=True):
            store.append(values)
    configuration = np.repeat(np.arange(len(configurations)),
                              [len(values) for values in columns[0]])
    pooled = [np.concatenate(store) for store in columns]
    if kind != "all":
        kinds = pooled.pop()
        linear, complex_ = kinds == "linear", kinds == "complex"
        known = linear | complex_
        if not np.all(known):
            unknown = sorted({str(v) for v in kinds[~known]})
            raise ValueError(f"configuration {configuration[np.argmin(known)]}: unknown "
                             f"bridge kinds {unknown}; expected {KINDS}")
        chosen = linear if kind == "linear" else complex_
        pooled = [values[chosen] for values in pooled]
        configuration = configuration[chosen]
    for name, values in zip(names, pooled, strict=True):
        bad = ~np.isfinite(values)
        if bad.any():
            row = int(np.argmax(bad))
            k = int(configuration[row])
            first = int(np.searchsorted(configuration, k))
            raise ValueError(f"column {name!r} of configuration {k} has NaN or inf among the "
                             f"{kind} bridges (row {row - first} of them)")
    return pooled, configuration


def by_configuration(tables, name: str, kind: str = "linear", *,
                     exclude_spanning: bool = False) -> list[np.ndarray]:
    """Column ``name`` of the bridges of ``kind``, one array per configuration.

    The input of :func:`bridges.fits.bootstrap`, e.g.
    ``bootstrap(fits.exponential, by_configuration(tables, "size", "linear"))``.
    Non-finite values are refused (ValueError).
    """
    configurations = _configurations(tables)
    (pooled,), configuration = _gather(configurations, (name,), kind, exclude_spanning)
    ends = np.cumsum(np.bincount(configuration, minlength=len(configurations)))
    return np.split(pooled, ends[:-1])


def column(tables, name: str, kind: str = "linear", *,
           exclude_spanning: bool = False) -> np.ndarray:
    """Column ``name`` of the bridges of ``kind`` pooled over configurations."""
    return _gather(tables, (name,), kind, exclude_spanning)[0][0]


def _sizes_and(tables, name: str | None, kind: str,
               exclude_spanning: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """Pooled integer sizes (validated) and, if asked, the pooled column beside them."""
    names = ("size",) if name is None else ("size", name)
    pooled, _ = _gather(tables, names, kind, exclude_spanning)
    sizes = pooled[0]
    if sizes.size == 0:
        raise ValueError(f"no {kind} bridges in the tables")
    if np.any(sizes < 0) or np.any(sizes != np.round(sizes)):
        raise ValueError("bridge sizes must be non-negative whole numbers")
    return sizes.astype(np.int64), (None if name is None else pooled[1])


# ----------------------------------------------------------------------- P(n) and ccdf
@dataclass(frozen=True, eq=False)
class SizeDistribution(check.FrozenArrays):
    """P(n) over n = n_min .. max size (zeros included), with multinomial error bars.

    ``p = counts / total``, ``p_err = sqrt(p (1 - p) / total)``; ``ccdf`` is P(size >= n)
    with its binomial error ``ccdf_err``.
    """

    n: np.ndarray
    counts: np.ndarray
    p: np.ndarray
    p_err: np.ndarray
    ccdf: np.ndarray
    ccdf_err: np.ndarray
    total: int
    kind: str


# Parameter texts of the functions that select bridges from tables (see bridges._docs).
_shared_doc = filled({
    "tables": "tables\n    A bridge table or a sequence of them (configurations): BridgeTable,\n"
              "    BridgeSet, dict of columns, structured array or DataFrame.",
    "column": "name : str\n    Column of the tables, e.g. ``\"theta\"`` or ``\"base_extension\"``.",
    "kind": "kind : {'linear', 'complex', 'all'}\n    Which bridges (default linear, as in the "
            "paper's figures).",
    "exclude_spanning": "exclude_spanning : bool\n    Leave out the bridges flagged ``spans_box`` "
                        "(box-wide or wrapping: their\n    descriptors depend on the unwrapping).",
})


def size_distribution(tables, kind: str = "linear", n_min: int = 2, *,
                      exclude_spanning: bool = False) -> SizeDistribution:
    """P(n) of the bridges of ``kind`` ('linear', 'complex' or 'all'), normalised over n >= n_min.

    Examples
    --------
    >>> table = {"size": [2, 2, 3, 5], "kind": ["linear", "linear", "linear", "complex"]}
    >>> d = size_distribution(table, kind="all")
    >>> d.n, d.counts, d.p
    (array([2, 3, 4, 5]), array([2, 1, 0, 1]), array([0.5 , 0.25, 0.  , 0.25]))
    """
    _check_kind(kind)
    sizes, _ = _sizes_and(tables, None, kind, exclude_spanning)
    n_min = check.count(n_min, "n_min", minimum=1)
    sizes = sizes[sizes >= n_min]
    if len(sizes) and sizes.max() - n_min >= MAX_BINS:
        raise ValueError(f"a bridge of size {sizes.max()} would need more than {MAX_BINS:g} "
                         f"bins of P(n): refused before allocating them")
    if sizes.size == 0:
        raise ValueError(f"no {kind} bridges of size >= {n_min}")
    counts = np.bincount(sizes - n_min)
    total = int(counts.sum())
    p = counts / total
    tail = np.cumsum(counts[::-1])[::-1] / total
    return SizeDistribution(np.arange(n_min, n_min + len(counts)), counts, p,
                            np.sqrt(p * (1 - p) / total), tail,
                            np.sqrt(tail * (1 - tail) / total), total, kind)


def log_bin_edges(n_min: int, top: int, ratio: float = 2.0) -> np.ndarray:
    """Integer bin edges n_min = e_0 < e_1 < ... with e_{k+1} ≈ ratio e_k; last edge > top.

    Bin k holds the sizes e_k <= n < e_{k+1}.

    Examples
    --------
    >>> log_bin_edges(2, 20).tolist()
    [2, 4, 8, 16, 32]
    """
    if not ratio > 1:
        raise ValueError(f"the bin ratio must be > 1, got {ratio!r}")
    edges = [int(n_min)]
    while edges[-1] <= top:
        edges.append(max(edges[-1] + 1, round(edges[-1] * ratio)))
    return np.array(edges, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class BinnedSizeDistribution(check.FrozenArrays):
    """P(n) averaged over bins of sizes growing geometrically (:func:`log_binned`).

    ``p`` is the mean P(n) over the integer sizes of each bin, so that it reads on the same
    axis as an unbinned P(n) and as the fitted law; ``n`` is each bin's geometric centre,
    ``lower``/``upper`` its first and last size; only bins holding bridges are kept.
    """

    n: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    counts: np.ndarray
    p: np.ndarray
    p_err: np.ndarray
    total: int
    kind: str


def log_binned(distribution: SizeDistribution, ratio: float = 2.0) -> BinnedSizeDistribution:
    """A size distribution in logarithmic bins, as P(n) of all bridges is drawn on log-log
    axes: the sparse large sizes pooled, so that the tail shows a slope and not a comb of
    single bridges.

    Examples
    --------
    >>> d = size_distribution({"size": [2, 2, 3, 5], "kind": ["linear"] * 4})
    >>> b = log_binned(d)
    >>> b.lower.tolist(), b.upper.tolist(), b.p.tolist()
    ([2, 4], [3, 7], [0.375, 0.0625])
    """
    if not isinstance(distribution, SizeDistribution):
        raise TypeError(f"distribution must be a SizeDistribution, got "
                        f"{type(distribution).__name__}")
    edges = log_bin_edges(int(distribution.n[0]), int(distribution.n[-1]), ratio)
    counts = np.add.reduceat(np.append(distribution.counts, 0),
                             np.minimum(edges[:-1] - edges[0], len(distribution.counts)))
    widths = np.diff(edges)
    share = counts / distribution.total
    keep = counts > 0
    return BinnedSizeDistribution(
        np.sqrt(edges[:-1] * (edges[1:] - 1.0))[keep], edges[:-1][keep], edges[1:][keep] - 1,
        counts[keep], (share / widths)[keep],
        (np.sqrt(share * (1 - share) / distribution.total) / widths)[keep],
        distribution.total, distribution.kind)


@dataclass(frozen=True, eq=False)
class Ccdf(check.FrozenArrays):
    """Complementary CDF: ``ccdf[k]`` = fraction of values >= ``x[k]`` (x sorted, unique)."""

    x: np.ndarray
    ccdf: np.ndarray
    ccdf_err: np.ndarray
    total: int


def ccdf(values) -> Ccdf:
    """Empirical complementary CDF P(X >= x) at each distinct value, with binomial errors.

    Examples
    --------
    >>> ccdf([3.0, 1.0, 1.0, 2.0]).ccdf
    array([1.  , 0.5 , 0.25])
    """
    values = _finite(values, "values")
    x, counts = np.unique(values, return_counts=True)
    tail = np.cumsum(counts[::-1])[::-1] / len(values)
    return Ccdf(x, tail, np.sqrt(tail * (1 - tail) / len(values)), len(values))


@dataclass(frozen=True, eq=False)
class LinearShare(check.FrozenArrays):
    """The share of linear bridges among all bridges of each size, with binomial errors.

    ``share = linear / total`` for every size with a bridge; ``share_err`` is
    ``sqrt(share (1 - share) / total)``.
    """

    n: np.ndarray
    linear: np.ndarray
    total: np.ndarray
    share: np.ndarray
    share_err: np.ndarray


def linear_share(tables, n_min: int = 2, *, exclude_spanning: bool = False) -> LinearShare:
    """The fraction of bridges of each size n >= ``n_min`` that are linear.

    The paper: linear bridges predominate up to n ≈ 10, complex ones beyond.
    ``exclude_spanning`` leaves out bridges flagged ``spans_box``, as everywhere here.

    Examples
    --------
    >>> table = {"size": [2, 2, 3, 3], "kind": ["linear", "linear", "linear", "complex"]}
    >>> s = linear_share(table)
    >>> s.n, s.share
    (array([2, 3]), array([1. , 0.5]))
    """
    every, _ = _sizes_and(tables, None, "all", exclude_spanning)
    every = every[every >= n_min]
    if every.size == 0:
        raise ValueError(f"no bridges of size >= {n_min}")
    linear = _sizes_and(tables, None, "linear", exclude_spanning)[0]
    linear = linear[linear >= n_min]
    top = int(every.max()) + 1
    total = np.bincount(every, minlength=top)[n_min:]
    counts = np.bincount(linear, minlength=top)[n_min:]
    seen = total > 0
    n = np.arange(n_min, top)[seen]
    total, counts = total[seen], counts[seen]
    share = counts / total
    return LinearShare(n, counts, total, share, np.sqrt(share * (1 - share) / total))


# --------------------------------------------------------------------------- histograms
def _finite(values, what: str) -> np.ndarray:
    array = np.asarray(values)
    if array.dtype.kind not in "biuf" or array.ndim != 1:
        raise ValueError(f"{what} must be a 1-D array of real numbers")
    array = array.astype(np.float64)
    if array.size == 0:
        raise ValueError(f"{what} is empty")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what} contains NaN or inf")
    return array


def _edges(values: np.ndarray, bins, value_range) -> np.ndarray:
    if np.ndim(bins) == 0:
        if isinstance(bins, bool) or int(bins) != bins or bins < 1:
            raise ValueError(f"bins must be a positive integer or an array of edges, "
                             f"got {bins!r}")
        if bins > MAX_BINS:
            raise ValueError(f"bins={bins!r} is more than {MAX_BINS:g} bins: refused before "
                             f"allocating them")
        low, high = (values.min(), values.max()) if value_range is None else value_range
        if not (np.isfinite(low) and np.isfinite(high) and low <= high):
            raise ValueError(f"invalid range {value_range!r}")
        if low == high:
            low, high = low - 0.5, high + 0.5
        return np.linspace(low, high, int(bins) + 1)
    edges = _finite(bins, "bin edges")
    if len(edges) < 2 or np.any(np.diff(edges) <= 0):
        raise ValueError("bin edges must be at least 2 strictly increasing values")
    return edges


@dataclass(frozen=True, eq=False)
class Histogram(check.FrozenArrays):
    """Normalised histogram (a pdf) with multinomial error bars.

    ``density = counts / (total * widths)`` so that it integrates to the fraction of values
    inside the edges; ``density_err = sqrt(counts (1 - counts / total)) / (total * widths)``.
    ``total`` counts every value, including any outside the edges (``outside`` of them).
    ``scale`` is the divisor applied to the values before binning (1, or <value> for p(b)
    against b/<b>).
    """

    edges: np.ndarray
    centres: np.ndarray
    counts: np.ndarray
    density: np.ndarray
    density_err: np.ndarray
    total: int
    outside: int
    scale: float


def _histogram(values: np.ndarray, edges: np.ndarray, scale: float = 1.0) -> Histogram:
    counts = np.histogram(values, bins=edges)[0]
    total = len(values)
    widths = np.diff(edges)
    density = counts / (total * widths)
    error = np.sqrt(counts * (1 - counts / total)) / (total * widths)
    return Histogram(edges, 0.5 * (edges[1:] + edges[:-1]), counts, density, error, total,
                     int(total - counts.sum()), float(scale))


def histogram(values, bins=20, range=None) -> Histogram:
    """Normalised histogram of plain values; ``bins`` and ``range`` as in numpy.histogram.

    Examples
    --------
    >>> histogram([0.1, 0.2, 0.7, 0.9], bins=2, range=(0, 1)).density
    array([1., 1.])
    """
    values = _finite(values, "values")
    return _histogram(values, _edges(values, bins, range))


@_shared_doc
def pooled(tables, name: str, kind: str = "linear", bins=20, range=None,
           scale_by_mean: bool = False, *, exclude_spanning: bool = False) -> Histogram:
    """Pooled pdf of column ``name`` over all sizes, e.g. p(Θ) or p(b) against b/<b>.

    Parameters
    ----------
    %(tables)s
    %(column)s
    %(kind)s
    bins, range
        As in numpy.histogram, applied to the (scaled) values.
    scale_by_mean : bool
        Bin value / <value> (the mean over the selected bridges, kept in ``scale``), as the
        paper plots ln p(b) against b/<b>.
    %(exclude_spanning)s

    The paper's "cumulative" p(b), p(Θ) are read as this pooled pdf (algorithms.md §3); the
    complementary CDF of the same values is :func:`ccdf` of :func:`column`.

    Examples
    --------
    p(b) against b/<b> pooled over two configurations (the complex bridge is left out):

    >>> first = {"size": [2, 3, 5], "kind": ["linear", "linear", "complex"],
    ...          "base_extension": [1.0, 2.0, 9.0]}
    >>> second = {"size": [2], "kind": ["linear"], "base_extension": [3.0]}
    >>> h = pooled([first, second], "base_extension", bins=2, range=(0, 2),
    ...            scale_by_mean=True)
    >>> h.scale, h.counts
    (2.0, array([1, 2]))
    """
    _check_kind(kind)
    values = column(tables, name, kind, exclude_spanning=exclude_spanning)
    if values.size == 0:
        raise ValueError(f"no {kind} bridges in the tables")
    scale = 1.0
    if scale_by_mean:
        scale = float(values.mean())
        if scale <= 0:
            raise ValueError(f"the mean of {name!r} is {scale:g}: cannot scale by it")
        values = values / scale
    return _histogram(values, _edges(values, bins, range), scale)


@dataclass(frozen=True, eq=False)
class ConditionalHistograms(check.FrozenArrays):
    """p(value | n): one normalised histogram per size, on common edges.

    Arrays ``counts``, ``density`` and ``density_err`` have shape (len(n), len(edges) - 1);
    ``total[k]`` is the number of bridges of size ``n[k]``.
    """

    n: np.ndarray
    edges: np.ndarray
    centres: np.ndarray
    counts: np.ndarray
    density: np.ndarray
    density_err: np.ndarray
    total: np.ndarray


@_shared_doc
def conditional(tables, name: str, kind: str = "linear", sizes=None, bins=20,
                range=None, *, exclude_spanning: bool = False) -> ConditionalHistograms:
    """p(value | n) of column ``name`` (e.g. p(b|n), p(Θ|n)) for each bridge size.

    Parameters
    ----------
    %(tables)s
    %(column)s
    %(kind)s
    sizes : sequence of int, optional
        The sizes wanted (default: every size present). A size with no bridge is refused.
    bins, range
        As in numpy.histogram; integer bins span the values of the selected sizes, so all
        histograms share their edges.
    %(exclude_spanning)s

    Examples
    --------
    >>> table = {"size": [2, 2, 3], "kind": ["linear"] * 3, "theta": [0.1, 0.3, 0.2]}
    >>> c = conditional(table, "theta", bins=2, range=(0, 0.4))
    >>> c.n, c.counts
    (array([2, 3]), array([[1, 1],
           [0, 1]]))
    """
    _check_kind(kind)
    all_sizes, values = _sizes_and(tables, name, kind, exclude_spanning)
    present = np.unique(all_sizes)
    if sizes is None:
        wanted = present
    else:
        wanted = np.unique(np.asarray(sizes, dtype=np.int64))
        missing = np.setdiff1d(wanted, present)
        if missing.size:
            raise ValueError(f"no {kind} bridges of size {missing.tolist()}")
    chosen = np.isin(all_sizes, wanted)
    edges = _edges(values[chosen], bins, range)
    rows = [_histogram(values[all_sizes == n], edges) for n in wanted]
    return ConditionalHistograms(wanted, edges, rows[0].centres,
                                 np.array([r.counts for r in rows]),
                                 np.array([r.density for r in rows]),
                                 np.array([r.density_err for r in rows]),
                                 np.array([r.total for r in rows]))


# -------------------------------------------------------------------- moments against n
@dataclass(frozen=True, eq=False)
class SizeMoments(check.FrozenArrays):
    """<v²> and its root against bridge size, with standard errors.

    ``mean_square_err`` = std(v², ddof=1) / sqrt(count); ``rms`` = sqrt(mean_square) and
    ``rms_err`` = mean_square_err / (2 rms) (first order). ``links`` = n - 1, the abscissa of
    the paper's R_n plot and the default s of Eq. 1.
    """

    n: np.ndarray
    count: np.ndarray
    mean_square: np.ndarray
    mean_square_err: np.ndarray
    rms: np.ndarray
    rms_err: np.ndarray

    @property
    def links(self) -> np.ndarray:
        return self.n - 1


@_shared_doc
def mean_square(tables, name: str, kind: str = "linear", min_count: int = 2, *,
                exclude_spanning: bool = False) -> SizeMoments:
    """<v²> of column ``name`` for each bridge size: <Θ²> against n, or R_n = rms end-to-end.

    Parameters
    ----------
    %(tables)s
    name : str
        ``"theta"`` for <Θ²>(n) (Eq. 1), ``"end_to_end"`` for R_n (use ``.rms`` against
        ``.links``).
    %(kind)s
    min_count : int
        Sizes with fewer bridges are left out (at least 2, for a standard error).
    %(exclude_spanning)s

    Examples
    --------
    >>> table = {"size": [2, 2, 3, 3], "kind": ["linear"] * 4, "end_to_end": [1, 1, 2, 2]}
    >>> m = mean_square(table, "end_to_end")
    >>> m.links, m.rms, m.rms_err
    (array([1, 2]), array([1., 2.]), array([0., 0.]))
    """
    _check_kind(kind)
    if isinstance(min_count, bool) or int(min_count) != min_count or min_count < 2:
        raise ValueError(f"min_count must be an integer >= 2, got {min_count!r}")
    sizes, values = _sizes_and(tables, name, kind, exclude_spanning)
    present, count = np.unique(sizes, return_counts=True)
    keep = count >= min_count
    if not keep.any():
        raise ValueError(f"no bridge size has at least {min_count} {kind} bridges")
    # per-size sums by bincount, the spread in a second pass about each size's mean
    index = np.searchsorted(present, sizes)
    squares = values**2
    mean = np.bincount(index, squares) / count
    spread = np.sqrt(np.bincount(index, (squares - mean[index]) ** 2) / np.maximum(count - 1, 1))
    n, count, mean, spread = present[keep], count[keep], mean[keep], spread[keep]
    error = spread / np.sqrt(count)
    rms = np.sqrt(mean)
    rms_error = np.divide(error, 2 * rms, out=np.zeros_like(error), where=rms > 0)
    return SizeMoments(n, count, mean, error, rms, rms_error)
