"""Comparisons and sweeps from Python: their child runs are `python -m saxum run` processes."""

import json

import numpy as np
import pytest

import saxum
from saxum import _tables
from conftest import ROOT, SMALL_DEM


def column(table, label):
    return np.asarray(table[label], dtype=float)


def test_compare_returns_the_table_of_compare_json(tmp_path):
    c = saxum.compare(
        ROOT / "tests" / "compare" / "small-lattice.ron",
        sets={"stop.max_steps": 400, "output.plots": False},
        out=tmp_path / "cmp",
        threads=1,
    )
    data = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert list(c.runs) == ["dem", "gpd"] == data["labels"]
    keys = [q["key"] for q in data["table"]]
    for k, label in enumerate(data["labels"]):
        expected = [np.nan if q["numbers"][k] is None else q["numbers"][k] for q in data["table"]]
        np.testing.assert_array_equal(column(c.table, label), np.array(expected, dtype=float))
    if _tables.pd is not None:
        assert list(c.table.index) == keys
        assert c.table.loc["particles", "dem"] == 512
        assert c.text.loc["method", "gpd"] == "gpd"
    for label, run in c.runs.items():
        assert run.summary["method"] == label and run.summary["steps"] == 400


def test_compare_refuses_a_bad_method_block_naming_it(tmp_path):
    text = (ROOT / "tests" / "compare" / "small-lattice.ron").read_text()
    bad = tmp_path / "bad.ron"
    bad.write_text(text.replace("young: 12.5e9", "young: -1.0"))
    with pytest.raises(saxum.SceneError, match=r"methods\[1\]\.method"):
        saxum.compare(bad, out=tmp_path / "out")


def test_sweep_tabulates_its_runs_and_keeps_finished_ones(tmp_path):
    study = tmp_path / "study.ron"
    study.write_text(
        f"""Study(
    name: "py-tiny",
    base: "{SMALL_DEM}",
    sets: ["output.plots=false", "stop.max_steps=600"],
    axes: [Set(path: "method.tensile_strength", values: ["5e6", "20e6"])],
)
"""
    )
    s = saxum.sweep(study, out=tmp_path / "out", threads=1, jobs=2)
    table = s.table
    assert list(np.asarray(table["run"])) == [0, 1]
    assert sorted(np.asarray(table["method.tensile_strength"], dtype=float)) == [5e6, 20e6]
    assert list(np.asarray(table["steps"])) == [600, 600]
    assert len(s.runs) == 2
    stamps = {}
    for name, run in s.runs.items():
        assert run.summary["steps"] == 600
        stamps[name] = (run.dir / "summary.json").stat().st_mtime_ns
    assert sorted(run.scene["method.tensile_strength"] for run in s.runs.values()) == [5e6, 20e6]
    # A second sweep keeps the finished runs and writes the same table.
    again = saxum.sweep(study, out=tmp_path / "out", threads=1)
    for name, run in again.runs.items():
        assert (run.dir / "summary.json").stat().st_mtime_ns == stamps[name]
    assert (tmp_path / "out" / "study.csv").exists()


def test_sweep_errors_name_the_study_file(tmp_path):
    study = tmp_path / "study.ron"
    study.write_text(
        f"""Study(
    name: "bad",
    base: "{SMALL_DEM}",
    axes: [Set(path: "method.young", values: ["-1"])],
)
"""
    )
    with pytest.raises(saxum.SceneError) as e:
        saxum.sweep(study, out=tmp_path / "out")
    assert str(study) in str(e.value) and "young" in str(e.value)


def test_the_package_command_line_is_the_clis(capsys):
    assert saxum.cli(["check", str(SMALL_DEM)]) == 0
    assert saxum.cli(["check", str(ROOT / "tests" / "scenes" / "bad" / "density-negative.ron")]) == 1


def test_calibrate_meets_the_tiny_targets_and_tabulates_its_evaluations(tmp_path):
    calib = ROOT / "tests" / "calibrate" / "tiny.ron"
    c = saxum.calibrate(calib, out=tmp_path / "cal", threads=1, jobs=2)
    assert c.met, c.message
    table = c.table
    assert len(np.asarray(table["evaluation"])) >= 2
    assert set(c.calibrated) == {"ucs"}
    text = c.calibrated["ucs"].read_text()
    assert "young" in text and "cohesion" in text
    # tiny.ron confirms the best point on 500 spheres.
    conf = c.confirm
    assert list(conf["quantity"]) == ["E", "strength"]
    assert np.all(np.asarray(conf["confirmed"], dtype=float) > 0)
    # A second call keeps every evaluation and ends met at once.
    again = saxum.calibrate(calib, out=tmp_path / "cal", threads=1)
    assert again.met and len(np.asarray(again.table["evaluation"])) == len(
        np.asarray(table["evaluation"])
    )


def test_an_envelope_calibration_gives_every_point(tmp_path):
    calib = ROOT / "tests" / "calibrate" / "envelope-tiny.ron"
    c = saxum.calibrate(calib, out=tmp_path / "env", threads=1, jobs=2)
    assert c.met, c.message
    env = c.envelope
    err = np.asarray(env["error"], dtype=float)
    assert len(err) == 3 and np.all(np.abs(err) < 0.06)
    assert list(np.asarray(env["fitted"], dtype=int)) == [1, 0, 1]
    assert "envelope" in c.calibrated
    assert saxum.Calibration(tmp_path / "nothing").envelope is None


def test_calibrate_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.ron"
    bad.write_text('Calibration(name: "x", tests: [], targets: [], parameters: [], budget: 1)')
    with pytest.raises(saxum.SceneError) as e:
        saxum.calibrate(bad, out=tmp_path / "out")
    assert str(bad) in str(e.value)
