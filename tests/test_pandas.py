"""pandas where users expect it: BridgeTable.to_pandas and EnsembleTables.to_pandas."""

import builtins

import numpy as np
import pytest

import bridges as br
from bridges import ensemble
from bridges._table import COLUMNS

pd = pytest.importorskip("pandas")

SETTINGS = br.ShakeSettings(box=(4.0, 4.0))


@pytest.fixture(scope="module")
def table():
    packing = br.simulate(n=120, amplitude=0.1, cycles=3, seed=1, settings=SETTINGS)
    table = br.find_bridges(packing, tol=1e-3).table()
    assert set(table["kind"]) == {"linear", "complex"} and table["spans_box"].any()
    return table


def test_bridge_table_to_pandas_has_every_column_with_its_dtype(table):
    frame = table.to_pandas()
    assert list(frame.columns) == list(COLUMNS)
    assert len(frame) == len(table) and frame.index.name == "bridge"
    assert frame.index.equals(pd.RangeIndex(len(table), name="bridge"))
    dtypes = frame.dtypes
    assert dtypes["size"] == np.int64 and dtypes["n_base"] == np.int64
    for name in ("base_extension", "theta", "end_to_end"):
        assert dtypes[name] == np.float64
        np.testing.assert_array_equal(frame[name].to_numpy(), table[name])
    assert dtypes["spans_box"] == np.bool_
    assert isinstance(dtypes["kind"], pd.StringDtype)
    assert frame["kind"].tolist() == table["kind"].tolist()
    # NaN where undefined (R of complex bridges) stays NaN
    assert frame.loc[frame.kind == "complex", "end_to_end"].isna().all()
    for name in ("members", "base"):
        assert frame[name].tolist() == [list(ids) for ids in table[name]]
        assert all(isinstance(i, int) for ids in frame[name] for i in ids)


def test_members_explode_to_one_row_per_grain(table):
    frame = table.to_pandas()
    members = frame.explode("members")
    assert len(members) == int(table["size"].sum())
    assert members.groupby("bridge").size().tolist() == table["size"].tolist()


def test_the_frame_is_a_copy(table):
    frame = table.to_pandas()
    frame.loc[0, "size"] = 99
    frame.loc[0, "members"].append(-1)
    assert table["size"][0] != 99 and -1 not in table["members"][0]


def test_an_empty_table():
    empty = br.find_bridges(br.Packing(np.zeros((0, 3)), []), tol=0.01).table()
    frame = empty.to_pandas()
    assert len(frame) == 0 and list(frame.columns) == list(empty.columns)
    assert frame.dtypes["size"] == np.int64


def test_without_pandas_the_error_says_how_to_install_it(table, monkeypatch):
    real_import = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name == "pandas" or name.startswith("pandas."):
            raise ImportError("No module named 'pandas'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    with pytest.raises(ImportError, match=r"pip install 'bridges\[pandas\]'"):
        table.to_pandas()


def test_ensemble_tables_to_pandas():
    runs = ensemble.run(amplitude=[0.05, 0.1], runs=2, configs=1, every=3, equilibrate=3,
                        n=80, settings=SETTINGS, seed=3, executor=ensemble.SerialExecutor(),
                        cache=None)
    tables = ensemble.analyse(runs, tol=1e-3, executor=ensemble.SerialExecutor(), cache=None)
    frame = tables.to_pandas()
    assert list(frame.columns[:4]) == ["amplitude", "run", "config", "cycle"]
    assert list(frame.columns[4:]) == list(COLUMNS)
    assert frame.index.equals(pd.RangeIndex(len(frame), name="bridge"))
    for value in tables.conditions:
        chosen = frame[frame.amplitude == value]
        pooled = tables.pooled(value)
        assert len(chosen) == len(pooled) > 0
        assert chosen["size"].tolist() == pooled["size"].tolist()
        assert chosen["members"].tolist() == [list(ids) for ids in pooled["members"]]
        for name, column in tables.origin(value).items():
            assert chosen[name].tolist() == column.tolist()
    assert frame.dtypes["run"] == np.int64 and frame.dtypes["amplitude"] == np.float64
