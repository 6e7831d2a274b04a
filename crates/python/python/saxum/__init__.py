"""Saxum from Python: bonded-particle DEM and GPD simulations of rock specimens under load.

The package drives the Saxum library in-process (PyO3): the same scene validation and located
errors as the ``saxum`` command line, the same run loop and run folders, byte for byte.

>>> import saxum
>>> scene = saxum.Scene.load("configs/andesite-ucs-dem-smoke.ron")
>>> scene.set("method.young", 17e9)
>>> run = saxum.run(scene, out="runs/ucs")
>>> run.curve[["eps1", "sig1"]]            # pandas DataFrame (dict of numpy arrays without pandas)
>>> run.frames()[-1].damage                # numpy array, original particle id order

Units are SI; stresses and strains are compression positive, as in every Saxum output.
See docs/python.md.
"""

from __future__ import annotations

import json
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, Optional, Union

import numpy as np

from . import _saxum, _tables
from ._saxum import RunError, SceneError, __version__

__all__ = [
    "Scene",
    "SceneError",
    "SceneWarning",
    "RunError",
    "Run",
    "Frame",
    "Frames",
    "Simulation",
    "Wall",
    "Comparison",
    "Study",
    "run",
    "resume",
    "compare",
    "sweep",
    "Calibration",
    "calibrate",
    "cli",
    "__version__",
]

PathLike = Union[str, "os.PathLike[str]"]

# Comparisons and sweeps run each variant as a child `saxum run` process, as the CLI does; from
# Python the child is this interpreter running the package's command line (`python -m saxum`).
_saxum.set_launcher(sys.executable, ["-m", "saxum"])


class SceneWarning(UserWarning):
    """A plausibility warning of a scene (a value outside the range usual for rocks), located
    like a scene error. `saxum.run` and `Simulation` issue one per warning of the scene."""


def _ron(value: Any) -> str:
    """The RON text of a Python value for a `path=value` override: numbers, booleans, None,
    tuples (RON tuples) and lists (RON lists) of those; a string is taken as RON text as it is
    (an enum such as ``"Velocity(0.05)"`` or ``"Y"``; quote it for a RON string)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "None"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, str):
        return value
    if isinstance(value, tuple):
        return "(" + ", ".join(_ron(v) for v in value) + ")"
    if isinstance(value, list):
        return "[" + ", ".join(_ron(v) for v in value) + "]"
    raise TypeError(
        f"cannot write a {type(value).__name__} as a scene value; give its RON text as a string"
    )


def _sets(sets: Union[None, Mapping[str, Any], Iterable[str]]) -> List[str]:
    """`path=value` override strings from a mapping or an iterable of strings."""
    if sets is None:
        return []
    if isinstance(sets, Mapping):
        return [f"{k}={_ron(v)}" for k, v in sets.items()]
    if isinstance(sets, str):
        return [sets]
    return [str(s) for s in sets]


def _lookup(tree: Any, path: str) -> Any:
    """The value at a dotted field path of a scene dict, as `--set` addresses it: enum variant
    levels may be omitted (`method.young` reaches `method.Dem.young`), list items are numbers
    (`effects.1.LocalDamping.lambda`)."""
    cur = tree
    for comp in path.split("."):
        while True:
            if isinstance(cur, dict) and comp in cur:
                cur = cur[comp]
                break
            if isinstance(cur, list) and comp.isdigit() and int(comp) < len(cur):
                cur = cur[int(comp)]
                break
            # Descend through a single-key externally tagged enum variant.
            if isinstance(cur, dict) and len(cur) == 1:
                cur = next(iter(cur.values()))
                continue
            raise KeyError(f"scene has no field `{path}` (at `{comp}`)")
    return cur


class Scene:
    """A validated scene: what `saxum check` accepts, with `--set` overrides applied.

    Read values with ``scene["method.young"]`` and change them with
    ``scene.set("method.young", 17e9)`` (or ``scene["method.young"] = 17e9``): each change is
    validated at once, as ``saxum run --set`` does, and a bad value raises `SceneError` naming
    the file, the field and the value, with the CLI's message; the scene is then unchanged.
    """

    def __init__(self, raw: "_saxum.RawScene"):
        self._raw = raw

    @classmethod
    def load(cls, path: PathLike, sets=None) -> "Scene":
        """Reads, parses and validates a scene file (`sets`: overrides, a dict of
        ``path: value`` or a list of ``"path=value"`` strings)."""
        return cls(_saxum.RawScene.load(os.fspath(path), _sets(sets)))

    @classmethod
    def from_str(
        cls, text: str, name: PathLike = "<string>", base_dir: Optional[PathLike] = None, sets=None
    ) -> "Scene":
        """Parses and validates scene text (RON). ``name`` names it in errors; relative paths
        in the scene (an imported specimen) resolve against ``base_dir`` (default: the working
        directory)."""
        path = Path(base_dir) / name if base_dir is not None else Path(name)
        return cls(_saxum.RawScene.from_str(text, os.fspath(path), _sets(sets)))

    def set(self, path: str, value: Any) -> "Scene":
        """Sets one value (a dotted field path as for ``--set``), validating the whole scene
        again; returns the scene, so calls chain. Raises `SceneError` and keeps the scene as
        it was when the value is refused."""
        self._raw = self._raw.with_sets(self._raw.sets + [f"{path}={_ron(value)}"])
        return self

    def __setitem__(self, path: str, value: Any) -> None:
        self.set(path, value)

    def __getitem__(self, path: str) -> Any:
        return _lookup(self.to_dict(), path)

    def __contains__(self, path: str) -> bool:
        try:
            self[path]
            return True
        except KeyError:
            return False

    def copy(self) -> "Scene":
        """An independent copy (later `set` calls on either do not affect the other)."""
        return Scene(self._raw)

    def check(self) -> List[str]:
        """Runs every pre-run check again (as `saxum check`; an imported specimen is read
        again); returns the plausibility warnings, raises `SceneError` on an error."""
        return self._raw.check()

    def to_dict(self) -> Dict[str, Any]:
        """The resolved scene as a dict (enums as ``{"Variant": {...}}``)."""
        return json.loads(self._raw.to_json())

    def to_ron(self) -> str:
        """The resolved scene as RON, as a run writes it to ``scene.ron``."""
        return self._raw.to_ron()

    def output_dir(self, out: Optional[PathLike] = None) -> Path:
        """The run folder of this scene: `out`, else ``output.dir``, else ``runs/<name>``."""
        return Path(self._raw.output_dir(None if out is None else os.fspath(out)))

    @property
    def name(self) -> str:
        return self["name"]

    @property
    def path(self) -> Path:
        """The file the scene came from (or the name given to `from_str`)."""
        return Path(self._raw.path)

    @property
    def sets(self) -> List[str]:
        """The overrides applied, as ``path=value`` strings."""
        return list(self._raw.sets)

    @property
    def warnings(self) -> List[str]:
        """The plausibility warnings of the scene, located like errors."""
        return list(self._raw.warnings)

    def __repr__(self) -> str:
        extra = f", sets={self.sets}" if self.sets else ""
        return f"Scene({str(self.path)!r}{extra})"


def _as_scene(scene: Union[Scene, PathLike]) -> Scene:
    return scene if isinstance(scene, Scene) else Scene.load(scene)


def _warn(scene: Scene) -> None:
    for w in scene.warnings:
        warnings.warn(w, SceneWarning, stacklevel=3)


def _array(raw, n_components: int, shape_tail=None) -> np.ndarray:
    """A read-only float64 array from little-endian bytes: (n,) for one component, (n, k)
    else, or (n, *shape_tail)."""
    a = np.frombuffer(raw, dtype="<f8")
    if shape_tail is not None:
        return a.reshape((-1,) + tuple(shape_tail))
    if n_components == 1:
        return a
    return a.reshape(-1, n_components)


class Frame:
    """One particle snapshot, particles in original id order (the order of the generated or
    imported specimen): ``positions`` (n, 3) m, ``radii`` (n,) m, ``displacement`` (n, 3) m
    from the reference configuration, ``velocity`` (n, 3) m/s, ``stress`` (n, 3, 3) Pa,
    compression positive, ``damage`` (n,) in [0, 1] (DEM: the broken share of a sphere's
    bonds; GPD: D), and ``fields``: every other point array of the frame (the strain fields
    ``strain_dev``, ``strain_vol``, ``strain_dev_inc`` of a run folder's frames). The arrays
    are read-only."""

    def __init__(self, step: int, time: float, arrays: Dict[str, np.ndarray]):
        self.step = int(step)
        self.time = float(time)
        a = dict(arrays)
        self.positions = a.pop("positions")
        n = len(self.positions)
        empty3 = np.zeros((n, 3))
        empty3.flags.writeable = False
        self.ids = a.pop("id", np.arange(n, dtype=np.int64))
        self.radii = a.pop("radius")
        self.displacement = a.pop("displacement", empty3)
        self.velocity = a.pop("velocity", empty3)
        self.stress = a.pop("stress")
        self.damage = a.pop("damage")
        self.fields = a

    def __len__(self) -> int:
        return len(self.positions)

    @property
    def reference_positions(self) -> np.ndarray:
        """(n, 3) positions in the reference configuration (``positions - displacement``)."""
        return self.positions - self.displacement

    def midplane(self, axis: int = 2, width: Optional[float] = None) -> np.ndarray:
        """Indices of the particles whose reference position lies within ``width`` (default:
        the largest radius) of the specimen's mid-plane normal to ``axis`` (0 = x, 1 = y,
        2 = z). The reference configuration is used, so fragments thrown off after failure
        do not move the plane or the selection."""
        x = self.reference_positions[:, axis]
        mid = 0.5 * (x.min() + x.max())
        w = float(self.radii.max()) if width is None else float(width)
        return np.nonzero(np.abs(x - mid) <= w)[0]

    def __repr__(self) -> str:
        return f"Frame(step={self.step}, time={self.time:.4e}, particles={len(self)})"


def _frame_from_file(step: int, time: float, path: str) -> Frame:
    raw = _saxum.read_frame(path)
    arrays: Dict[str, np.ndarray] = {}
    for name, (data, k) in raw.items():
        if name == "points":
            arrays["positions"] = _array(data, 3)
        elif name == "stress":
            arrays["stress"] = _array(data, 9, (3, 3))
        elif name == "id":
            ids = _array(data, 1).astype(np.int64)
            ids.flags.writeable = False
            arrays["id"] = ids
        else:
            arrays[name] = _array(data, k)
    return Frame(step, time, arrays)


class Frames(Sequence):
    """The particle snapshots of a run folder (``vtu/particles.pvd``), in order; each is read
    when indexed. ``steps`` and ``times`` list them without reading any."""

    def __init__(self, run_dir: PathLike):
        self._index = _saxum.frame_index(os.fspath(run_dir))

    @property
    def steps(self) -> List[int]:
        return [s for s, _, _ in self._index]

    @property
    def times(self) -> List[float]:
        return [t for _, t, _ in self._index]

    def __len__(self) -> int:
        return len(self._index)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        step, time, path = self._index[k]
        return _frame_from_file(step, time, path)

    def at_step(self, step: int) -> Frame:
        """The frame of one step (`KeyError` when the run wrote none there)."""
        for k, (s, _, _) in enumerate(self._index):
            if s == step:
                return self[k]
        raise KeyError(f"no frame at step {step}; frames at {self.steps}")


class Run:
    """A run folder (written by `saxum.run`, `Simulation.finish` or the CLI) read back.

    ``curve`` and ``cracks`` are the CSV tables (pandas DataFrames, or dicts of numpy arrays
    where pandas is absent), ``summary`` the dict of ``summary.json``, ``analysis`` that of
    ``analysis.json`` (E, ν, peak, σci, σcd, localization; made without figures when the run
    wrote none), ``frames()`` the particle snapshots. Values are read when first used."""

    def __init__(self, run_dir: PathLike):
        self.dir = Path(run_dir)
        self._cache: Dict[str, Any] = {}

    @classmethod
    def open(cls, run_dir: PathLike) -> "Run":
        """Opens a finished (or interrupted, or live) run folder."""
        d = Path(run_dir)
        if not d.is_dir():
            raise FileNotFoundError(f"{d}: no such run folder")
        if not ((d / "summary.json").exists() or (d / "curve.csv").exists()):
            raise FileNotFoundError(f"{d}: not a run folder (no summary.json or curve.csv)")
        return cls(d)

    def _cached(self, key: str, make):
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    @property
    def curve(self) -> "_tables.Table":
        """``curve.csv``: one row every ``output.curve_every`` steps (docs/outputs.md)."""
        return self._cached("curve", lambda: _tables.read_csv(self.dir / "curve.csv"))

    @property
    def cracks(self) -> "_tables.Table":
        """``cracks.csv``: step, time, position, mode, normal, area, particle ids."""
        return self._cached("cracks", lambda: _tables.read_csv(self.dir / "cracks.csv"))

    @property
    def summary(self) -> Dict[str, Any]:
        """``summary.json``."""
        return self._cached(
            "summary", lambda: json.loads((self.dir / "summary.json").read_text("utf-8"))
        )

    @property
    def analysis(self) -> Dict[str, Any]:
        """``analysis.json`` (made, without figures, and written when missing)."""

        def make():
            p = self.dir / "analysis.json"
            if p.exists():
                return json.loads(p.read_text("utf-8"))
            return json.loads(_saxum.analyze(os.fspath(self.dir)))

        return self._cached("analysis", make)

    @property
    def scene(self) -> Scene:
        """The resolved scene of the run (``scene.ron``)."""
        return Scene.load(self.dir / "scene.ron")

    @property
    def stop(self) -> str:
        """Why the run stopped (``summary.json``'s ``stop``)."""
        return self.summary["stop"]

    def frames(self) -> Frames:
        """The particle snapshots (``output.snapshot_every`` / ``strain_every``)."""
        return Frames(self.dir)

    def report(self) -> Path:
        """Rebuilds the figures and ``report.md`` (as `saxum report`); returns its path."""
        path, warns = _saxum.report(os.fspath(self.dir))
        for w in warns:
            warnings.warn(w, RuntimeWarning, stacklevel=2)
        self._cache.pop("analysis", None)
        return Path(path)

    def __repr__(self) -> str:
        return f"Run({str(self.dir)!r})"


def _finished(dir_and_failure) -> Run:
    d, failure = dir_and_failure
    r = Run(d)
    if failure is not None:
        err = RunError(failure)
        err.run = r
        raise err
    return r


def run(
    scene: Union[Scene, PathLike],
    out: Optional[PathLike] = None,
    threads: Optional[int] = None,
    progress: bool = True,
    overwrite: bool = False,
    checkpoint_every: Optional[str] = None,
) -> Run:
    """Runs a scene (a `Scene` or a scene file) to its stop rule and writes its run folder,
    as ``saxum run``: `out` (default ``output.dir``, else ``runs/<name>``), `threads` (the
    results do not depend on it), a progress bar on a terminal, `overwrite` an earlier run,
    `checkpoint_every` as ``--checkpoint-every`` (``"5000"``, ``"10m"``).

    The GIL is released while the solver steps. Ctrl-C stops the run after the step in
    progress; the folder then holds the checkpoint and the outputs so far (stop
    ``Interrupted``; `saxum.resume` continues it) and `KeyboardInterrupt` is raised. A run that
    fails (``Unstable``, ``Diverged``, ``StageNotReached``) writes its folder and raises
    `RunError` with the CLI's message; its ``run`` attribute is the `Run`."""
    scene = _as_scene(scene)
    _warn(scene)
    return _finished(
        _saxum.run(
            scene._raw,
            None if out is None else os.fspath(out),
            threads,
            progress,
            overwrite,
            checkpoint_every,
        )
    )


def resume(
    run_dir: PathLike,
    threads: Optional[int] = None,
    progress: bool = True,
    checkpoint_every: Optional[str] = None,
) -> Run:
    """Continues an interrupted run from its ``checkpoint.bin`` (``saxum resume``); the
    outputs are those of the run never stopped."""
    return _finished(_saxum.resume(os.fspath(run_dir), threads, progress, checkpoint_every))


class Wall:
    """One wall of a `Simulation` in its current state: ``index``, ``axis`` (0 = x, 1 = y,
    2 = z), ``side`` (``"lo"``/``"hi"``), ``position`` (m), ``velocity`` (m/s along the axis),
    ``force`` (N, the vector the particles exert on the wall in the last step), ``stiffness``
    (N/m, summed contact stiffness), ``contacts``, ``active`` and ``velocity_override`` (the
    velocity set with `Simulation.set_wall_velocity`, or None)."""

    __slots__ = (
        "index",
        "axis",
        "side",
        "position",
        "velocity",
        "force",
        "stiffness",
        "contacts",
        "active",
        "velocity_override",
    )

    def __init__(self, d: Dict[str, Any]):
        for k in self.__slots__:
            setattr(self, k, d[k])

    def __repr__(self) -> str:
        return (
            f"Wall({self.index}: axis {self.axis} {self.side}, position {self.position:.6e} m, "
            f"velocity {self.velocity:.3e} m/s, normal force {self.force[self.axis]:.4e} N)"
        )


class Simulation:
    """A run stepped from Python, for users who write their own loading logic.

    ``Simulation(scene)`` claims the run folder and prepares the run as ``saxum run`` does
    (specimen, solver, loading controller); ``step(n)`` advances up to `n` steps with the
    GIL released (fewer when the stop rule ends the run: see ``stopped``); ``positions``,
    ``velocities``, ``displacements``, ``stresses``, ``radii`` and ``damage`` are read-only
    numpy copies of the current state in original id order (stresses compression positive);
    ``walls`` lists the walls; ``set_wall_velocity(k, v)`` drives wall `k` in place of the
    controller; ``finish()`` writes the outputs and returns the `Run`.

    Without wall overrides, a simulation stepped to its stop rule and finished writes the
    same files as ``saxum run`` of the scene (``summary.json`` but its timings). Finishing
    before the stop rule ends the run with stop ``Ended``. Use it as a context manager to
    finish it on leaving the block."""

    def __init__(
        self,
        scene: Union[Scene, PathLike],
        out: Optional[PathLike] = None,
        threads: Optional[int] = None,
        overwrite: bool = False,
        checkpoint_every: Optional[str] = None,
    ):
        scene = _as_scene(scene)
        _warn(scene)
        self.scene = scene
        self._sim = _saxum.RawSimulation(
            scene._raw, None if out is None else os.fspath(out), threads, overwrite,
            checkpoint_every,
        )
        self._run: Optional[Run] = None

    def step(self, n: int = 1) -> int:
        """Advances up to `n` steps; returns the steps taken (fewer when the run stopped).
        Ctrl-C raises `KeyboardInterrupt` between two batches of steps, at a whole step."""
        if n < 0:
            raise ValueError(f"step count must be >= 0, got {n}")
        return self._sim.step(int(n))

    def run_to_stop(self, batch: int = 1000) -> str:
        """Steps until the stop rule ends the run; returns the stop reason."""
        while self.stopped is None:
            self.step(batch)
        return self.stopped

    @property
    def stopped(self) -> Optional[str]:
        """Why the run stopped (``MaxStrain``, ``PostPeakDrop``, ``MaxSteps``, ...), None
        while it goes on."""
        return self._sim.stopped

    @property
    def steps(self) -> int:
        return self._sim.steps

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return self._sim.time

    @property
    def dt(self) -> float:
        """The stable time step of the current state (s)."""
        return self._sim.dt

    @property
    def dir(self) -> Path:
        return Path(self._sim.dir)

    @property
    def method(self) -> str:
        return self._sim.method

    @property
    def axial(self):
        """(σ1 in Pa, ε1): the loading controller's axial stress and strain, compression
        positive."""
        return self._sim.axial

    @property
    def phase(self) -> int:
        """0 = consolidation / stress path, 1 = axial loading."""
        return self._sim.phase

    def _state(self, name: str) -> np.ndarray:
        data, k = self._sim.state(name)
        return _array(data, k, (3, 3) if k == 9 else None)

    @property
    def positions(self) -> np.ndarray:
        """(n, 3) particle centres (m)."""
        return self._state("positions")

    @property
    def velocities(self) -> np.ndarray:
        """(n, 3) particle velocities (m/s)."""
        return self._state("velocities")

    @property
    def displacements(self) -> np.ndarray:
        """(n, 3) displacements from the reference configuration (m)."""
        return self._state("displacements")

    @property
    def stresses(self) -> np.ndarray:
        """(n, 3, 3) particle stress tensors (Pa, compression positive)."""
        return self._state("stresses")

    @property
    def radii(self) -> np.ndarray:
        """(n,) particle radii (m)."""
        return self._state("radii")

    @property
    def damage(self) -> np.ndarray:
        """(n,) damage in [0, 1]."""
        return self._state("damage")

    def frame(self) -> Frame:
        """The current state as a `Frame` (no strain fields)."""
        return Frame(
            self.steps,
            self.time,
            {
                "positions": self.positions,
                "radius": self.radii,
                "displacement": self.displacements,
                "velocity": self.velocities,
                "stress": self.stresses,
                "damage": self.damage,
            },
        )

    @property
    def walls(self) -> List[Wall]:
        return [Wall(d) for d in self._sim.walls()]

    def set_wall_velocity(self, k: int, velocity: Optional[float]) -> None:
        """Moves wall `k` at `velocity` m/s along its axis (positive towards +axis) in every
        later step, in place of the loading controller's velocity; None hands the wall back
        to the controller. Stresses and strains are still measured, and the stop rule still
        applies."""
        self._sim.set_wall_velocity(int(k), None if velocity is None else float(velocity))

    @property
    def curve(self) -> "_tables.Table":
        """The curve rows recorded so far (the columns of ``curve.csv``)."""
        return _tables.parse_csv(self._sim.curve_csv(), "curve")

    def finish(self) -> Run:
        """Writes ``curve.csv``, ``cracks.csv``, the final frame, ``summary.json`` and the
        report as ``saxum run`` does, and returns the `Run`. Raises `RunError` for a failed
        run, as `saxum.run` does."""
        if self._run is not None:
            return self._run
        self._run = _finished(self._sim.finish())
        return self._run

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc) -> None:
        if self._run is None:
            self.finish()

    def __repr__(self) -> str:
        state = self.stopped or "running"
        return f"Simulation({self.scene!r}, step {self.steps}, {state})"


class Comparison:
    """A comparison folder (``saxum compare``): ``table`` (one row per quantity key, one
    column per method label, SI numbers; NaN where not a number), ``text`` (the same as the
    report writes it), ``findings`` and ``runs`` (label → `Run`)."""

    def __init__(self, folder: PathLike):
        self.dir = Path(folder)
        self.data = json.loads((self.dir / "compare.json").read_text("utf-8"))
        labels = self.data["labels"]
        rows = self.data["table"]
        keys = [r["key"] for r in rows]

        def col(k, field, missing):
            return [missing if r[field][k] is None else r[field][k] for r in rows]

        self.table = _tables.frame_of(
            {lab: np.array(col(k, "numbers", np.nan), dtype=float) for k, lab in enumerate(labels)},
            index=keys,
        )
        self.text = _tables.frame_of(
            {lab: col(k, "values", "") for k, lab in enumerate(labels)}, index=keys
        )
        if not isinstance(self.table, dict):
            self.table.index.name = "quantity"
            self.text.index.name = "quantity"
        self.quantities = {r["key"]: r["quantity"] for r in rows}
        self.findings: List[str] = list(self.data.get("findings", []))
        self.runs = {lab: Run(self.dir / lab) for lab in labels}

    def __repr__(self) -> str:
        return f"Comparison({str(self.dir)!r}, methods {list(self.runs)})"


def compare(
    *inputs: PathLike,
    sets=None,
    out: Optional[PathLike] = None,
    threads: Optional[int] = None,
    jobs: Optional[int] = None,
    overwrite: bool = False,
) -> Comparison:
    """Runs one specimen under two or more methods (``saxum compare``): a compare file, or
    two or more scene files sharing seed, specimen, material, loading and stop. `sets`:
    overrides (``{"loading.sigma2": 40e6, "gpd.method.young": 14e9}``). Each method runs in
    its own child process (``python -m saxum run``); returns the `Comparison`."""
    d = _saxum.compare(
        [os.fspath(p) for p in inputs],
        _sets(sets),
        None if out is None else os.fspath(out),
        threads,
        jobs,
        overwrite,
    )
    return Comparison(d)


class Study:
    """A study folder (``saxum sweep``): ``table`` (``study.csv``: one row per finished
    run), ``runs`` (folder name → `Run`, every run of the plan)."""

    def __init__(self, folder: PathLike, runs: Dict[str, Path]):
        self.dir = Path(folder)
        self.runs = {name: Run(p) for name, p in runs.items()}

    @property
    def table(self) -> "_tables.Table":
        return _tables.read_csv(self.dir / "study.csv")

    def __repr__(self) -> str:
        return f"Study({str(self.dir)!r}, {len(self.runs)} runs)"


def sweep(
    study: PathLike,
    out: Optional[PathLike] = None,
    threads: Optional[int] = None,
    jobs: Optional[int] = None,
    collect: bool = False,
    checkpoint_every: Optional[str] = None,
) -> Study:
    """Runs the unfinished runs of a study file and writes its table (``saxum sweep``;
    finished runs are kept, interrupted ones resumed), or with `collect` only the table.
    Returns the `Study`."""
    folder, runs = _saxum.sweep_plan(os.fspath(study), None if out is None else os.fspath(out))
    _saxum.sweep(
        os.fspath(study),
        None if out is None else os.fspath(out),
        threads,
        jobs,
        collect,
        checkpoint_every,
    )
    return Study(folder, dict(runs))


class Calibration:
    """A calibration folder (``saxum calibrate``): ``table`` (``calibration.csv``: every
    evaluation's parameters, each target's value and error, wall time), ``envelope``
    (``envelope.csv`` of an envelope calibration, else None), ``confirm`` (``confirm.csv``
    of a confirmation, else None), ``calibrated`` (test
    name → path of its calibrated scene, ``calibrated/TEST.ron``), ``met`` (every target met)
    and ``message`` (why not, else None)."""

    def __init__(self, folder: PathLike, message: Optional[str] = None):
        self.dir = Path(folder)
        self.message = message
        self.met = message is None

    @property
    def table(self) -> "_tables.Table":
        return _tables.read_csv(self.dir / "calibration.csv")

    @property
    def envelope(self) -> Optional["_tables.Table"]:
        """``envelope.csv`` of an envelope calibration (every failure point: σ3, σ2, lab and
        simulated σ1 in Pa, the relative error, whether it was fitted), else None."""
        f = self.dir / "envelope.csv"
        return _tables.read_csv(f) if f.is_file() else None

    @property
    def confirm(self) -> Optional["_tables.Table"]:
        """``confirm.csv`` of a calibration with a confirmation (each target at the best point
        on the calibration's tests and on the confirmation's), else None."""
        f = self.dir / "confirm.csv"
        return _tables.read_csv(f) if f.is_file() else None

    @property
    def calibrated(self) -> Dict[str, Path]:
        d = self.dir / "calibrated"
        return {p.stem: p for p in sorted(d.glob("*.ron"))} if d.is_dir() else {}

    def __repr__(self) -> str:
        state = "met" if self.met else "not met"
        return f"Calibration({str(self.dir)!r}, {state})"


def calibrate(
    calibration: PathLike,
    out: Optional[PathLike] = None,
    threads: int = 1,
    jobs: Optional[int] = None,
    checkpoint_every: Optional[str] = None,
) -> Calibration:
    """Runs a calibration file (``saxum calibrate``; evaluations already in its folder are
    kept, so a stopped calibration continues) and returns the `Calibration`. A calibration
    that ends without meeting every target returns with ``met`` False and the reason in
    ``message``; a file that does not load raises `SceneError`."""
    folder, message = _saxum.calibrate(
        os.fspath(calibration),
        None if out is None else os.fspath(out),
        threads,
        jobs,
        checkpoint_every,
    )
    return Calibration(folder, message)


def cli(args: Sequence) -> int:
    """Runs the ``saxum`` command line with `args` in this process; returns its exit status.
    (``--help`` and bad arguments print usage and exit the process, as the CLI does.)"""
    return _saxum.cli([os.fspath(a) for a in args])
