"""Pooled distributions: against naive Python loops, the input forms, properties, bad input."""

from collections import Counter
from itertools import pairwise

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bridges import stats


def random_table(rng, rows=300):
    size = rng.integers(2, 12, rows)
    kind = np.where(rng.random(rows) < 0.7, "linear", "complex")
    return {
        "size": size,
        "kind": kind,
        "base_extension": rng.gamma(3.0, 0.5, rows),
        "theta": np.abs(rng.normal(0.35, 0.15, rows)),
        "end_to_end": np.where(kind == "linear", (size - 1) ** 0.6 * rng.lognormal(0, 0.1, rows),
                               np.nan),  # not defined for complex bridges
        "n_base": size + 2,
    }


@pytest.fixture
def tables():
    rng = np.random.default_rng(40)
    return [random_table(rng, rows) for rows in (300, 150, 1, 220)]


def pooled_rows(tables, kind):
    for table in tables:
        for k in range(len(table["size"])):
            if kind == "all" or table["kind"][k] == kind:
                yield {name: table[name][k] for name in table}


# ------------------------------------------------------------------------------- P(n)
@pytest.mark.parametrize("kind", ["linear", "complex", "all"])
def test_size_distribution_against_a_python_loop(tables, kind):
    counter = Counter(int(row["size"]) for row in pooled_rows(tables, kind))
    total = sum(counter.values())
    d = stats.size_distribution(tables, kind=kind)
    assert d.total == total and d.kind == kind
    assert d.n[0] == 2 and d.n[-1] == max(counter)
    assert d.counts.tolist() == [counter.get(n, 0) for n in d.n]
    assert np.allclose(d.p, [counter.get(n, 0) / total for n in d.n])
    assert np.allclose(d.p_err, np.sqrt(d.p * (1 - d.p) / total))
    assert np.allclose(d.ccdf, [sum(c for m, c in counter.items() if m >= n) / total
                                for n in d.n])
    assert d.ccdf[0] == 1.0


def test_size_distribution_pools_configurations(tables):
    merged = {name: np.concatenate([t[name] for t in tables]) for name in tables[0]}
    one, many = stats.size_distribution(merged), stats.size_distribution(tables)
    assert np.array_equal(one.counts, many.counts)
    d = stats.size_distribution(tables, kind="all", n_min=7)
    assert d.n[0] == 7 and d.total == sum(np.sum(t["size"] >= 7) for t in tables)


def test_results_are_frozen(tables):
    d = stats.size_distribution(tables)
    with pytest.raises(ValueError, match="read-only"):
        d.p[0] = 0.5
    with pytest.raises(AttributeError):
        d.total = 3


# -------------------------------------------------------------------------- histograms
@pytest.mark.parametrize("name", ["theta", "base_extension"])
def test_conditional_against_a_python_loop(tables, name):
    edges = np.linspace(0, 3, 13)
    c = stats.conditional(tables, name, bins=edges)
    rows = list(pooled_rows(tables, "linear"))
    assert c.n.tolist() == sorted({int(r["size"]) for r in rows})
    for k, n in enumerate(c.n):
        values = [r[name] for r in rows if r["size"] == n]
        expected = [sum(lo <= v < hi or (hi == edges[-1] and v == hi) for v in values)
                    for lo, hi in pairwise(edges)]
        assert c.counts[k].tolist() == expected
        assert c.total[k] == len(values)
        inside = sum(expected) / len(values)
        assert np.sum(c.density[k] * np.diff(edges)) == pytest.approx(inside)
    assert c.density_err.shape == c.counts.shape


def test_conditional_shares_edges_and_selects_sizes(tables):
    c = stats.conditional(tables, "theta", sizes=[3, 5], bins=8)
    assert c.n.tolist() == [3, 5] and c.counts.shape == (2, 8) and len(c.edges) == 9
    values = np.concatenate([t["theta"][(t["kind"] == "linear") & np.isin(t["size"], [3, 5])]
                             for t in tables])
    assert c.edges[0] == values.min() and c.edges[-1] == values.max()
    assert c.counts.sum() == len(values)
    with pytest.raises(ValueError, match=r"no linear bridges of size \[40\]"):
        stats.conditional(tables, "theta", sizes=[3, 40])


def test_pooled_scaled_by_mean(tables):
    h = stats.pooled(tables, "base_extension", scale_by_mean=True, bins=10)
    b = stats.column(tables, "base_extension", kind="linear")
    assert h.scale == pytest.approx(b.mean())
    assert h.counts.sum() == len(b) == h.total and h.outside == 0
    assert np.sum(h.density * np.diff(h.edges)) == pytest.approx(1.0)
    assert h.edges[-1] == pytest.approx(b.max() / b.mean())
    clipped = stats.pooled(tables, "theta", bins=4, range=(0, 0.3))
    assert clipped.outside == clipped.total - clipped.counts.sum() > 0


def test_histogram_error_bars_are_multinomial():
    h = stats.histogram([0.1, 0.2, 0.3, 0.7], bins=2, range=(0, 1))
    assert h.counts.tolist() == [3, 1]
    assert np.allclose(h.density_err, np.sqrt([3 * (1 - 3 / 4), 1 * (1 - 1 / 4)]) / (4 * 0.5))


def test_ccdf_against_brute_force():
    values = np.random.default_rng(1).integers(0, 10, 200).astype(float)
    c = stats.ccdf(values)
    assert np.array_equal(c.x, np.unique(values))
    assert np.allclose(c.ccdf, [np.mean(values >= x) for x in c.x])
    assert np.allclose(c.ccdf_err, np.sqrt(c.ccdf * (1 - c.ccdf) / 200))


@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=50))
def test_ccdf_properties(values):
    c = stats.ccdf(values)
    assert c.ccdf[0] == 1.0 and np.all(np.diff(c.ccdf) < 0) and c.ccdf[-1] > 0


# ------------------------------------------------------------------- moments against n
def test_mean_square_against_direct_computation(tables):
    m = stats.mean_square(tables, "end_to_end")
    rows = list(pooled_rows(tables, "linear"))
    for k, n in enumerate(m.n):
        values = np.array([r["end_to_end"] for r in rows if r["size"] == n])
        assert m.count[k] == len(values)
        assert m.mean_square[k] == pytest.approx(np.mean(values**2))
        assert m.mean_square_err[k] == pytest.approx(np.std(values**2, ddof=1)
                                                     / np.sqrt(len(values)))
        assert m.rms[k] == pytest.approx(np.sqrt(np.mean(values**2)))
        assert m.rms_err[k] == pytest.approx(m.mean_square_err[k] / (2 * m.rms[k]))
    assert np.array_equal(m.links, m.n - 1)


def test_mean_square_drops_sizes_with_too_few_bridges():
    table = {"size": [2, 2, 3, 4, 4, 4], "kind": ["linear"] * 6,
             "theta": [0.1, 0.2, 0.3, 0.1, 0.2, 0.3]}
    assert stats.mean_square(table, "theta").n.tolist() == [2, 4]
    assert stats.mean_square(table, "theta", min_count=3).n.tolist() == [4]
    with pytest.raises(ValueError, match="at least 4"):
        stats.mean_square(table, "theta", min_count=4)


def test_rms_error_is_consistent_with_the_spread_of_rms():
    """The first-order rms_err against the scatter of R over many samples."""
    rms = []
    errors = []
    for seed in range(300):
        rng = np.random.default_rng(seed)
        table = {"size": np.full(200, 5), "kind": np.array(["linear"] * 200),
                 "end_to_end": rng.lognormal(1.0, 0.2, 200)}
        m = stats.mean_square(table, "end_to_end")
        rms.append(m.rms[0])
        errors.append(m.rms_err[0])
    assert np.std(rms, ddof=1) / np.mean(errors) == pytest.approx(1.0, abs=0.15)


# --------------------------------------------------------------------------- input forms
class FakeBridgeSet:
    def __init__(self, table):
        self._table = table

    def table(self):
        return self._table


def test_input_forms(tables):
    expected = stats.size_distribution(tables[0]).counts
    structured = np.zeros(len(tables[0]["size"]),
                          dtype=[("size", "i8"), ("kind", "U7"), ("theta", "f8")])
    for name in structured.dtype.names:
        structured[name] = tables[0][name]
    for form in (tables[0], [tables[0]], (tables[0],), structured, FakeBridgeSet(tables[0]),
                 [FakeBridgeSet(tables[0])]):
        assert np.array_equal(stats.size_distribution(form).counts, expected)
    split = stats.by_configuration(tables, "size", kind="linear")
    assert [len(s) for s in split] == [int(np.sum(t["kind"] == "linear")) for t in tables]


def test_nan_in_other_kinds_is_fine_but_not_in_the_selection(tables):
    stats.mean_square(tables, "end_to_end", kind="linear")  # complex rows hold NaN
    with pytest.raises(ValueError, match="NaN or inf among the all bridges"):
        stats.mean_square(tables, "end_to_end", kind="all")


def test_errors_name_the_configuration_and_row(tables):
    broken = [dict(t) for t in tables]
    theta = broken[3]["theta"].copy()
    linear_rows = np.flatnonzero(broken[3]["kind"] == "linear")
    theta[linear_rows[4]] = np.nan
    broken[3]["theta"] = theta
    with pytest.raises(ValueError, match=r"'theta' of configuration 3 .* \(row 4 of them\)"):
        stats.pooled(broken, "theta")
    broken[2] = dict(broken[2], kind=np.array(["arch"] * len(broken[2]["size"])))
    with pytest.raises(ValueError, match=r"configuration 2: unknown bridge kinds \['arch'\]"):
        stats.size_distribution(broken)
    with pytest.raises(ValueError, match="unknown bridge kinds"):
        stats.size_distribution({"size": [2, 3], "kind": [0, 1]})


def test_by_configuration_keeps_empty_configurations(tables):
    empty = {name: values[:0] for name, values in tables[0].items()}
    split = stats.by_configuration([tables[0], empty, tables[1]], "theta", kind="linear")
    assert [len(s) for s in split] == [int(np.sum(tables[0]["kind"] == "linear")), 0,
                                       int(np.sum(tables[1]["kind"] == "linear"))]


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: stats.size_distribution({"size": [], "kind": []}), "no linear bridges"),
        (lambda: stats.size_distribution([]), "no configurations"),
        (lambda: stats.size_distribution("size"), "expected a bridge table"),
        (lambda: stats.size_distribution([{"size": [2]}, 3]), "configuration 1 is not"),
        (lambda: stats.size_distribution({"size": [2, 3]}), "no column 'kind'"),
        (lambda: stats.size_distribution({"size": [2, 3], "kind": ["linear"]}),
         "'kind' has 1 rows but 'size' has 2"),
        (lambda: stats.size_distribution({"size": [2, -3], "kind": ["linear"] * 2}),
         "non-negative whole"),
        (lambda: stats.size_distribution({"size": [2, 2.5], "kind": ["linear"] * 2}),
         "non-negative whole"),
        (lambda: stats.size_distribution({"size": [2, np.nan], "kind": ["linear"] * 2}),
         "NaN or inf"),
        (lambda: stats.size_distribution({"size": [2, 3], "kind": ["linear", "loop"]}),
         "unknown bridge kinds"),
        (lambda: stats.size_distribution({"size": [2, 3], "kind": ["linear"] * 2}, n_min=5),
         "size >= 5"),
        (lambda: stats.size_distribution({"size": [2], "kind": ["linear"]}, kind="lin"),
         "kind must be"),
        (lambda: stats.size_distribution({"size": ["a"], "kind": ["linear"]}), "numeric"),
        (lambda: stats.size_distribution({"size": [[2]], "kind": ["linear"]}), "1-D"),
        (lambda: stats.mean_square({"size": [2, 2], "kind": ["linear"] * 2, "theta": [0.1]},
                                   "theta"), "'size' and 'theta' have different lengths"),
        (lambda: stats.mean_square({"size": [2, 2, 3], "kind": ["linear"] * 3,
                                    "theta": [0.1, 0.2]}, "theta", kind="all"),
         "different lengths"),
        (lambda: stats.mean_square({"size": [2, 2], "kind": ["linear"] * 2,
                                    "theta": [0.1, 0.2]}, "theta", min_count=1), "min_count"),
        (lambda: stats.pooled({"size": [2], "kind": ["linear"], "theta": [0.1]}, "theta",
                              bins=0), "bins must be"),
        (lambda: stats.pooled({"size": [2], "kind": ["linear"], "theta": [0.1]}, "theta",
                              bins=[1.0, 0.5]), "strictly increasing"),
        (lambda: stats.pooled({"size": [2], "kind": ["linear"], "theta": [0.0]}, "theta",
                              scale_by_mean=True), "cannot scale"),
        (lambda: stats.pooled({"size": [2], "kind": ["complex"], "theta": [0.1]}, "theta"),
         "no linear bridges"),
        (lambda: stats.histogram([]), "empty"),
        (lambda: stats.histogram([1.0, np.inf]), "NaN or inf"),
        (lambda: stats.ccdf([[1.0]]), "1-D"),
    ],
)
def test_bad_input_is_refused_with_a_message(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_linear_share_counts_each_size():
    from bridges import stats

    first = {"size": [2, 2, 7], "kind": ["linear", "linear", "complex"]}
    second = {"size": [2, 7, 7, 7], "kind": ["complex", "linear", "complex", "complex"]}
    share = stats.linear_share([first, second])
    np.testing.assert_array_equal(share.n, [2, 7])
    np.testing.assert_array_equal(share.linear, [2, 1])
    np.testing.assert_array_equal(share.total, [3, 4])
    np.testing.assert_allclose(share.share_err, np.sqrt([2 / 9 / 3, 3 / 16 / 4]))
    assert stats.linear_share([first, second], n_min=3).n.tolist() == [7]
    with pytest.raises(ValueError, match="no bridges of size >= 8"):
        stats.linear_share(first, n_min=8)


def test_log_binned_size_distribution_keeps_every_bridge_and_the_mean_density():
    rng = np.random.default_rng(5)
    sizes = np.round(2 * (1 - rng.random(4000)) ** (-1 / 1.2)).astype(int)
    table = {"size": sizes, "kind": ["complex"] * len(sizes)}
    distribution = stats.size_distribution(table, kind="all")
    binned = stats.log_binned(distribution)
    assert binned.counts.sum() == distribution.total
    widths = binned.upper - binned.lower + 1
    np.testing.assert_allclose((binned.p * widths).sum(), 1.0)
    # each bin's p is the mean of the unbinned P(n) over its sizes
    for lower, upper, p in zip(binned.lower, binned.upper, binned.p, strict=True):
        inside = (distribution.n >= lower) & (distribution.n <= upper)
        assert p == pytest.approx(distribution.p[inside].sum() / (upper - lower + 1))
    assert np.all(np.diff(binned.n) > 0) and np.all(binned.upper >= binned.lower)
    with pytest.raises(ValueError, match="ratio"):
        stats.log_binned(distribution, ratio=1.0)
