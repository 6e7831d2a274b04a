"""Runs, run folders and the step-level API, against the CLI's run folder of the same scene."""

import csv
import json
import math
import os
import signal
import threading

import numpy as np
import pytest

import saxum
from saxum import _tables
from conftest import SHORT, SMALL_DEM

# Every file of the run folder that does not hold wall-clock timings.
SAME_FILES = [
    "scene.ron",
    "curve.csv",
    "cracks.csv",
    "vtu/particles.pvd",
    "vtu/bonds.pvd",
    "vtu/particles_000000001.vtu",
    "vtu/particles_000000500.vtu",
    "vtu/particles_000001500.vtu",
    "vtu/bonds_000001500.vtu",
]


def without_timings(summary):
    s = dict(summary)
    s.pop("performance")
    return s


def test_step_level_api_writes_the_clis_bytes(cli_run, stepped):
    _, _, run = stepped
    for name in SAME_FILES:
        assert (run.dir / name).read_bytes() == (cli_run / name).read_bytes(), name
    a = json.loads((cli_run / "summary.json").read_text())
    b = run.summary
    assert without_timings(a) == without_timings(b)
    assert b["stop"] == "MaxSteps" and b["steps"] == SHORT["stop.max_steps"]


def test_state_arrays_are_the_final_frame(stepped):
    state, _, run = stepped
    last = run.frames()[-1]
    assert last.step == state.step == SHORT["stop.max_steps"]
    for name in ["positions", "radii", "displacement", "velocity", "stress", "damage"]:
        a, b = getattr(state, name), getattr(last, name)
        assert a.shape == b.shape and a.dtype == np.float64, name
        assert np.array_equal(a, b), name
    assert not state.positions.flags.writeable
    with pytest.raises(ValueError):
        state.positions[0, 0] = 1.0
    assert state.stress.shape == (500, 3, 3)
    # Compression positive: the axial (y) stress of the loaded specimen.
    assert np.mean(state.stress[:, 1, 1]) > 0


def test_walls_report_the_platens(stepped):
    _, walls, run = stepped
    curve = run.curve
    # Uniaxial loading along y: two platens.
    assert len(walls) == 2
    ys = [w for w in walls if w.axis == 1]
    assert {w.side for w in ys} == {"lo", "hi"}
    lo = next(w for w in ys if w.side == "lo")
    assert lo.position == curve["wall_y_lo"].iloc[-1]
    assert lo.velocity > 0 and lo.velocity_override is None


def read_csv_exact(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def same(a, b):
    return (math.isnan(a) and math.isnan(b)) or a == b


def assert_table_is_the_csv(table, path):
    header, rows = read_csv_exact(path)
    assert list(table.keys()) == header
    for j, col in enumerate(header):
        values = np.asarray(table[col])
        assert len(values) == len(rows)
        for v, r in zip(values, rows):
            try:
                x = float(r[j])
            except ValueError:
                assert v == r[j], col
                continue
            assert same(float(v), x), (col, v, r[j])


def test_run_curve_is_the_curve_csv_exactly(tmp_path):
    scene = saxum.Scene.load(SMALL_DEM, SHORT).set("stop.max_steps", 600)
    run = saxum.run(scene, out=tmp_path / "r", threads=1, progress=False)
    assert run.stop == "MaxSteps"
    curve = run.curve
    assert len(curve) == 600 // scene["output.curve_every"] + 1
    assert_table_is_the_csv(curve, run.dir / "curve.csv")
    if _tables.pd is not None:
        assert curve["step"].dtype == np.int64
        assert curve["sig1"].dtype == np.float64


def test_tables_without_pandas_are_dicts_of_numpy_arrays(cli_run, monkeypatch):
    monkeypatch.setattr(_tables, "pd", None)
    run = saxum.Run.open(cli_run)
    curve = run.curve
    assert isinstance(curve, dict)
    assert curve["step"].dtype == np.int64 and curve["eps1"].dtype == np.float64
    assert_table_is_the_csv(curve, cli_run / "curve.csv")
    assert_table_is_the_csv(run.cracks, cli_run / "cracks.csv")


def test_open_a_cli_run_folder(cli_run):
    run = saxum.Run.open(cli_run)
    assert run.summary["scene"] == "small-dem"
    assert run.scene["stop.max_steps"] == SHORT["stop.max_steps"]
    frames = run.frames()
    assert frames.steps == [1, 500, 1000, 1500]
    f = frames.at_step(500)
    assert len(f) == 500 and f.radii.shape == (500,) and f.positions.shape == (500, 3)
    assert np.array_equal(f.ids, np.arange(500))
    assert {"strain_dev", "strain_vol"} <= set(f.fields)
    assert f.time == pytest.approx(frames.times[1])
    # The analysis is made (without figures) where the run wrote none.
    assert not (cli_run / "analysis.json").exists()
    a = run.analysis
    assert a["curve"]["peak"]["stress"] > 0
    assert (cli_run / "analysis.json").exists()
    with pytest.raises(KeyError):
        frames.at_step(7)


def test_open_refuses_a_folder_without_a_run(tmp_path):
    with pytest.raises(FileNotFoundError, match="not a run folder"):
        saxum.Run.open(tmp_path)
    with pytest.raises(FileNotFoundError, match="no such run folder"):
        saxum.Run.open(tmp_path / "missing")


def test_an_earlier_run_is_refused_without_overwrite(cli_run):
    with pytest.raises(saxum.RunError, match="earlier run"):
        saxum.run(saxum.Scene.load(SMALL_DEM, SHORT), out=cli_run)


def test_wall_velocity_override_holds_the_platens(tmp_path):
    sim = saxum.Simulation(saxum.Scene.load(SMALL_DEM, SHORT), out=tmp_path / "r", threads=1)
    sim.step(50)
    ys = [w.index for w in sim.walls if w.axis == 1]
    for k in ys:
        sim.set_wall_velocity(k, 0.0)
    held = [sim.walls[k].position for k in ys]
    sim.step(120)
    assert [sim.walls[k].position for k in ys] == held
    assert all(sim.walls[k].velocity_override == 0.0 for k in ys)
    with pytest.raises(ValueError, match="walls"):
        sim.set_wall_velocity(99, 0.0)
    with pytest.raises(ValueError, match="finite"):
        sim.set_wall_velocity(ys[0], float("nan"))
    rows = len(sim.curve)
    run = sim.finish()
    assert run.stop == "Ended" and run.summary["steps"] == 170
    # Ending records the last state (step 170, not a multiple of curve_every) as a stop does.
    assert len(run.curve) == rows + 1 and run.curve["step"].iloc[-1] == 170
    assert run.frames().steps[-1] == 170
    with pytest.raises(saxum.RunError, match="finished"):
        sim.step(1)


def interrupt_soon(delay):
    # Python raises KeyboardInterrupt on SIGINT only where SIGINT was not ignored when it
    # started (a job started in the background by a shell inherits it ignored): install the
    # default handler so the test does not depend on how it was started.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    t = threading.Timer(delay, lambda: os.kill(os.getpid(), signal.SIGINT))
    t.start()
    return t


def test_ctrl_c_stops_a_run_cleanly_and_it_resumes(tmp_path, cli_run):
    # Ctrl-C early in the run (1500 steps take a second or more): the folder is valid and
    # resumable, and the resumed run writes the bytes of the CLI's uninterrupted run.
    out = tmp_path / "r"
    interrupt_soon(0.2)
    with pytest.raises(KeyboardInterrupt, match="saxum.resume"):
        saxum.run(saxum.Scene.load(SMALL_DEM, SHORT), out=out, threads=1, progress=False)
    run = saxum.Run.open(out)
    assert run.stop == "Interrupted"
    assert (out / "checkpoint.bin").exists()
    steps = run.summary["steps"]
    assert 0 < steps < SHORT["stop.max_steps"]
    assert_table_is_the_csv(run.curve, out / "curve.csv")
    resumed = saxum.resume(out, threads=1, progress=False)
    assert resumed.stop == "MaxSteps" and not (out / "checkpoint.bin").exists()
    for name in SAME_FILES:
        assert (out / name).read_bytes() == (cli_run / name).read_bytes(), name


def test_ctrl_c_stops_step_between_batches(tmp_path):
    sim = saxum.Simulation(
        saxum.Scene.load(SMALL_DEM, SHORT).set("stop.max_steps", 10_000_000),
        out=tmp_path / "r",
        threads=1,
    )
    interrupt_soon(1.0)
    with pytest.raises(KeyboardInterrupt):
        sim.step(10_000_000)
    assert 0 < sim.steps < 10_000_000 and sim.stopped is None
    # The state is at a whole step: stepping goes on and finishing writes the folder.
    before = sim.steps
    assert sim.step(3) == 3 and sim.steps == before + 3
    run = sim.finish()
    assert run.stop == "Ended" and run.summary["steps"] == before + 3
