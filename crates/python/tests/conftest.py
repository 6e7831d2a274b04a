"""Shared fixtures: the repository's test scenes, the CLI to compare against, and one short
run of the small DEM scene made both by the CLI and by the step-level API."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import saxum

ROOT = Path(__file__).resolve().parents[3]
SMALL_DEM = ROOT / "tests" / "scenes" / "good" / "small-dem.ron"
# Short enough for the default suite (about a second per run on one thread), with frames.
SHORT = {
    "stop.max_steps": 1500,
    "output.snapshot_every": 500,
    "output.plots": False,
}


def cli_command():
    """The CLI to compare against: $SAXUM_BIN, else the workspace's release binary, else the
    package's own command line (`python -m saxum`, the same Rust code)."""
    env = os.environ.get("SAXUM_BIN")
    if env:
        return [env]
    binary = ROOT / "target" / "release" / "saxum"
    if binary.exists():
        return [str(binary)]
    return [sys.executable, "-m", "saxum"]


def sets_args(sets):
    out = []
    for k, v in sets.items():
        out += ["--set", f"{k}={saxum._ron(v)}"]
    return out


@pytest.fixture(scope="session")
def cli():
    return cli_command()


@pytest.fixture(scope="session")
def cli_run(tmp_path_factory, cli):
    """The CLI's run folder of the short small-DEM scene."""
    out = tmp_path_factory.mktemp("cli") / "run"
    subprocess.run(
        cli + ["run", str(SMALL_DEM), "--out", str(out), "--threads", "1"] + sets_args(SHORT),
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return out


@pytest.fixture(scope="session")
def stepped(tmp_path_factory):
    """The same scene stepped from Python in uneven batches: (final state frame taken just
    before finish(), the Run)."""
    out = tmp_path_factory.mktemp("step") / "run"
    sim = saxum.Simulation(saxum.Scene.load(SMALL_DEM, SHORT), out=out, threads=2)
    batches = [1, 99, 333, 7]
    k = 0
    while sim.stopped is None:
        sim.step(batches[k % len(batches)])
        k += 1
    assert sim.steps == SHORT["stop.max_steps"]
    state = sim.frame()
    walls = sim.walls
    return state, walls, sim.finish()
