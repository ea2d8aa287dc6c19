"""bridges.archive: ensembles kept as data, read back without shaking, grown piece by piece."""

import json

import numpy as np
import pytest

import bridges as br
from bridges import archive

SERIAL = br.ensemble.SerialExecutor()
SMALL = {"configs": 2, "every": 3, "equilibrate": 3, "n": 60,
         "settings": br.ShakeSettings(box=(4.0, 4.0)), "seed": 2}


def test_grown_in_pieces_equals_the_whole_ensemble(tmp_path):
    assert archive.grow(tmp_path, phi=[0.58, 0.62], runs=1, executor=SERIAL, cache=None,
                        **SMALL) == 2
    assert archive.missing_runs(tmp_path, 3, phi=0.58) == [1, 2]
    # a second call shakes only what is missing
    assert archive.grow(tmp_path, phi=[0.58, 0.62], runs=3, batch=1, executor=SERIAL,
                        cache=None, **SMALL) == 4
    assert archive.grow(tmp_path, phi=[0.58, 0.62], runs=3, executor=SERIAL, cache=None,
                        **SMALL) == 0
    read = archive.read(tmp_path, phi=[0.58, 0.62])
    whole = br.ensemble.run(phi=[0.58, 0.62], runs=3, executor=SERIAL, cache=None, **SMALL)
    assert [(c.condition.value, c.run, c.index, c.cycle, c.seed, c.key) for c in read] == \
        [(c.condition.value, c.run, c.index, c.cycle, c.seed, c.key) for c in whole]
    for mine, theirs in zip(read, whole, strict=True):
        a, b = mine.packing(), theirs.packing()
        assert np.array_equal(a.centres, b.centres) and np.array_equal(a.radii, b.radii)
        assert np.array_equal(a.fixed, b.fixed) and a.box == b.box and a.floor == b.floor
    # and analyses like it
    mine = br.ensemble.analyse(read, tol=1e-3, executor=SERIAL, cache=None)
    theirs = br.ensemble.analyse(whole, tol=1e-3, executor=SERIAL, cache=None)
    assert mine.pooled(0.58)["size"].tolist() == theirs.pooled(0.58)["size"].tolist()


def test_each_condition_has_its_readme_and_settings(tmp_path):
    archive.grow(tmp_path, phi=[0.58], runs=2, executor=SERIAL, cache=None,
                 provenance={"code": "test"}, **SMALL)
    folder = tmp_path / "phi_0.58"
    meta = json.loads((folder / "condition.json").read_text())
    assert meta["runs"] == [0, 1] and meta["n"] == 60 and meta["provenance"] == {"code": "test"}
    readme = (folder / "README.md").read_text()
    for text in ("2 runs", "runs held: 0-1", "code: test", "amplitude", "seeds"):
        assert text in readme
    with np.load(folder / "run000.npz", allow_pickle=False) as stored:
        assert stored["centres"].dtype == np.float64 and stored["centres"].shape[0] == 2


def test_an_archive_never_mixes_ensembles(tmp_path):
    archive.grow(tmp_path, phi=[0.58], runs=1, executor=SERIAL, cache=None, **SMALL)
    other = br.ensemble.run(phi=0.58, runs=1, executor=SERIAL, cache=None,
                            **{**SMALL, "seed": 5})
    with pytest.raises(ValueError, match="other parameters"):
        archive.write(other, tmp_path)


def test_missing_conditions_and_runs_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="no archived condition"):
        archive.read(tmp_path, phi=0.6)
    archive.grow(tmp_path, phi=[0.58], runs=1, executor=SERIAL, cache=None, **SMALL)
    with pytest.raises(ValueError, match=r"does not hold runs \[4\]"):
        archive.read(tmp_path, phi=0.58, runs=[0, 4])
    # an archive still growing, read as it stands
    partial = archive.read(tmp_path, phi=0.58, runs=[0, 4], missing="skip")
    assert [c.run for c in partial] == [0] * SMALL["configs"] and partial.runs == 1
    with pytest.raises(ValueError, match="none of the runs"):
        archive.read(tmp_path, phi=0.58, runs=[3, 4], missing="skip")
    with pytest.raises(ValueError, match="missing must be"):
        archive.read(tmp_path, phi=0.58, missing="ignore")
    with pytest.raises(ValueError, match="exactly one"):
        archive.read(tmp_path)


def test_growing_with_other_parameters_is_refused_before_shaking(tmp_path):
    archive.grow(tmp_path, phi=[0.58], runs=1, executor=SERIAL, cache=None, **SMALL)
    meta_path = tmp_path / "phi_0.58" / "condition.json"
    meta = json.loads(meta_path.read_text())
    meta["amplitude"] *= 1.5  # as if the calibration had changed since
    meta_path.write_text(json.dumps(meta))

    class Refusing(br.ensemble.SerialExecutor):
        def submit(self, *args, **kwargs):
            raise AssertionError("shaken before the parameters were compared")

    with pytest.raises(ValueError, match=r"other parameters .*amplitude differ"):
        archive.grow(tmp_path, phi=[0.58], runs=2, executor=Refusing(), cache=None, **SMALL)
    assert archive.missing_runs(tmp_path, 2, phi=0.58) == [1]


def test_recorded_supports_are_kept_and_read_back(tmp_path):
    recorded = br.ensemble.run(phi=0.58, runs=1, record_supports=True, executor=SERIAL,
                               cache=None, **SMALL)
    archive.write(recorded, tmp_path / "recorded")
    back = archive.read(tmp_path / "recorded", phi=0.58)
    assert back.record_supports
    for mine, theirs in zip(back, recorded, strict=True):
        a, b = mine.packing(), theirs.packing()
        assert isinstance(a, br.shaking.SettledPacking)
        assert np.array_equal(a.supports, b.supports) and np.array_equal(a.centres, b.centres)
    assert "runs with the supports the settling recorded" in (
        tmp_path / "recorded" / "phi_0.58" / "README.md").read_text()
    # a plain ensemble's run files and readme are as they were
    archive.write(br.ensemble.run(phi=0.58, runs=1, executor=SERIAL, cache=None, **SMALL),
                  tmp_path / "plain")
    with np.load(tmp_path / "plain" / "phi_0.58" / "run000.npz", allow_pickle=False) as stored:
        assert "supports" not in stored.files
    plain = archive.read(tmp_path / "plain", phi=0.58)
    assert not plain.record_supports and type(plain.configurations[0].packing()) is br.Packing
    assert "supports" not in (tmp_path / "plain" / "phi_0.58" / "README.md").read_text()
