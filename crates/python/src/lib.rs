//! `saxum._saxum`: the compiled part of the Python package `saxum` (PyO3).
//!
//! It calls the facade crate `saxum` and duplicates none of its logic: scenes are loaded and
//! validated by `saxum::scene::load_text_with` (the `--set` overrides and the located errors
//! of the CLI), runs go through `saxum::run::run_scene` and the step-level API through
//! `saxum::run::Session` (the same run loop, so the outputs are the CLI's), frames are read
//! back by `saxum_analysis::vtu` (base64 binary arrays, exact) and handed to Python as raw
//! little-endian `f64` bytes that the pure-Python part wraps as read-only numpy arrays.
//!
//! The GIL is released while the solver steps. Ctrl-C: a run started by [`run`] polls
//! Python's signal handlers every 50 ms from the calling thread while a worker thread steps;
//! on `KeyboardInterrupt` it sets the run's stop request (`RunOptions::stop`), so the run
//! writes its checkpoint and outputs (stop `Interrupted`, resumable) before the exception is
//! raised. [`Simulation::step`] steps in batches of at most 50 ms and checks the signals
//! between them, leaving the state at a whole step.

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use saxum::core::scene::SceneError as RsSceneError;
use saxum::run::{RunOptions, Session, StopReason};
use saxum::scene::LoadedScene;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

create_exception!(
    _saxum,
    SceneError,
    PyValueError,
    "A scene, compare or study file (or a `set` override) that does not parse or validate: the \
     message is the CLI's (`file:line:col: field `path`: what is wrong, with the value`); the \
     attributes `file`, `line`, `col`, `field` and `reason` hold its parts."
);
create_exception!(
    _saxum,
    RunError,
    PyRuntimeError,
    "A run, comparison or sweep that could not start or that failed (the CLI's message)."
);

/// How often a run polls Python's signal handlers (Ctrl-C), and the longest batch of steps
/// [`Simulation::step`] takes between two polls.
const POLL: Duration = Duration::from_millis(50);

fn scene_err(py: Python<'_>, e: &RsSceneError) -> PyErr {
    let err = SceneError::new_err(e.to_string());
    let v = err.value(py);
    let _ = v.setattr("file", e.file.clone());
    let _ = v.setattr("line", e.line);
    let _ = v.setattr("col", e.col);
    let _ = v.setattr("field", e.field.clone());
    let _ = v.setattr("reason", e.message.clone());
    err
}

fn run_err(msg: impl Into<String>) -> PyErr {
    RunError::new_err(msg.into())
}

/// A loaded and validated scene with the text and overrides it came from.
#[pyclass(module = "saxum._saxum", name = "RawScene", frozen)]
#[derive(Clone)]
struct RawScene {
    loaded: LoadedScene,
    sets: Vec<String>,
}

impl RawScene {
    fn make(py: Python<'_>, text: String, path: &Path, sets: Vec<String>) -> PyResult<RawScene> {
        match saxum::scene::load_text_with(text, path, &sets) {
            Ok(loaded) => Ok(RawScene { loaded, sets }),
            Err(e) => Err(scene_err(py, &e)),
        }
    }
}

#[pymethods]
impl RawScene {
    /// Reads, parses and validates a scene file with `sets` overrides (`path=value`).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf, sets: Vec<String>) -> PyResult<RawScene> {
        let text = std::fs::read_to_string(&path).map_err(|e| {
            scene_err(
                py,
                &RsSceneError::unlocated(
                    path.display().to_string(),
                    String::new(),
                    format!("cannot read the scene file: {e}"),
                ),
            )
        })?;
        RawScene::make(py, text, &path, sets)
    }

    /// Parses and validates scene text; `path` names it in errors and its folder resolves
    /// relative paths (imports).
    #[staticmethod]
    fn from_str(
        py: Python<'_>,
        text: String,
        path: PathBuf,
        sets: Vec<String>,
    ) -> PyResult<RawScene> {
        RawScene::make(py, text, &path, sets)
    }

    /// The same source with `sets` overrides (all of them, in order).
    fn with_sets(&self, py: Python<'_>, sets: Vec<String>) -> PyResult<RawScene> {
        RawScene::make(py, self.loaded.text.clone(), &self.loaded.path, sets)
    }

    /// Runs every pre-run check again (as `saxum check`: an import is read again); returns
    /// the plausibility warnings.
    fn check(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        Ok(self.with_sets(py, self.sets.clone())?.warnings())
    }

    #[getter]
    fn path(&self) -> PathBuf {
        self.loaded.path.clone()
    }

    #[getter]
    fn text(&self) -> String {
        self.loaded.text.clone()
    }

    #[getter]
    fn sets(&self) -> Vec<String> {
        self.sets.clone()
    }

    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.loaded.warnings.iter().map(|w| w.to_string()).collect()
    }

    /// The resolved scene as JSON (serde's shape: enums as `{"Variant": {...}}`).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.loaded.scene).map_err(|e| run_err(e.to_string()))
    }

    /// The resolved scene as RON, as `scene.ron` of a run folder.
    fn to_ron(&self) -> String {
        self.loaded.scene.to_ron()
    }

    /// The run folder: `out`, else the scene's `output.dir`, else `runs/<name>`.
    #[pyo3(signature = (out=None))]
    fn output_dir(&self, out: Option<PathBuf>) -> PathBuf {
        self.loaded.scene.output_dir(out.as_deref())
    }
}

fn checkpoint_every(s: Option<&str>) -> PyResult<saxum::checkpoint::CheckpointEvery> {
    match s {
        None => Ok(Default::default()),
        Some(s) => s
            .parse()
            .map_err(|e: String| PyValueError::new_err(format!("checkpoint_every: {e}"))),
    }
}

/// Waits for `job` on a worker thread with the GIL released, polling Python's signal handlers
/// every [`POLL`]; the first error they raise (KeyboardInterrupt) sets `stop` and is returned
/// after the job has ended.
fn with_signals<T: Send>(
    py: Python<'_>,
    stop: &AtomicBool,
    job: impl FnOnce() -> T + Send,
) -> (T, Option<PyErr>) {
    py.allow_threads(|| {
        std::thread::scope(|s| {
            let h = s.spawn(job);
            let mut raised = None;
            while !h.is_finished() {
                std::thread::sleep(POLL);
                if raised.is_none() {
                    if let Err(e) = Python::with_gil(|py| py.check_signals()) {
                        stop.store(true, Ordering::Relaxed);
                        raised = Some(e);
                    }
                }
            }
            let out = match h.join() {
                Ok(v) => v,
                Err(p) => std::panic::resume_unwind(p),
            };
            (out, raised)
        })
    })
}

/// The interrupted run's KeyboardInterrupt, naming its folder.
fn interrupted(raised: PyErr, dir: &Path) -> PyErr {
    Python::with_gil(|py| {
        if raised.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py) {
            pyo3::exceptions::PyKeyboardInterrupt::new_err(format!(
                "run interrupted; its checkpoint and outputs so far are in {} (continue with \
                 saxum.resume)",
                dir.display()
            ))
        } else {
            raised
        }
    })
}

/// Runs a scene to its stop rule and writes its run folder (the CLI's `saxum run`); returns
/// the folder and the CLI's error message of a failed run (unstable, diverged, a stage not
/// reached), None when it ended by its stop rule.
#[pyfunction]
#[pyo3(signature = (scene, out=None, threads=None, progress=true, overwrite=false, checkpoint_every=None))]
fn run(
    py: Python<'_>,
    scene: &RawScene,
    out: Option<PathBuf>,
    threads: Option<usize>,
    progress: bool,
    overwrite: bool,
    checkpoint_every: Option<&str>,
) -> PyResult<(PathBuf, Option<String>)> {
    let stop = Arc::new(AtomicBool::new(false));
    let opts = RunOptions {
        out,
        progress,
        checkpoint_every: self::checkpoint_every(checkpoint_every)?,
        overwrite,
        stop: Some(Arc::clone(&stop)),
        ..Default::default()
    };
    let loaded = &scene.loaded;
    let (r, raised) = with_signals(py, &stop, || {
        saxum::pool::in_pool(threads, || saxum::run::run_scene(loaded, &opts))
    });
    finish_run(r, raised, &loaded.path)
}

fn finish_run(
    r: Result<saxum::run::RunResult, String>,
    raised: Option<PyErr>,
    scene: &Path,
) -> PyResult<(PathBuf, Option<String>)> {
    let r = r.map_err(run_err)?;
    if let Some(e) = raised {
        return Err(interrupted(e, &r.dir));
    }
    let failure = saxum::cli::failed_run(scene, &r).err();
    Ok((r.dir, failure))
}

/// Continues the interrupted run in `dir` from its checkpoint (`saxum resume`).
#[pyfunction]
#[pyo3(signature = (dir, threads=None, progress=true, checkpoint_every=None))]
fn resume(
    py: Python<'_>,
    dir: PathBuf,
    threads: Option<usize>,
    progress: bool,
    checkpoint_every: Option<&str>,
) -> PyResult<(PathBuf, Option<String>)> {
    let stop = Arc::new(AtomicBool::new(false));
    let opts = RunOptions {
        progress,
        checkpoint_every: self::checkpoint_every(checkpoint_every)?,
        stop: Some(Arc::clone(&stop)),
        ..Default::default()
    };
    let (r, raised) = with_signals(py, &stop, || {
        saxum::pool::in_pool(threads, || saxum::checkpoint::resume(&dir, &opts))
    });
    finish_run(r, raised, &dir.join("scene.ron"))
}

/// `f64` values as little-endian bytes (numpy `<f8`).
fn f64_bytes<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyBytes> {
    let mut b = Vec::with_capacity(v.len() * 8);
    for x in v {
        b.extend_from_slice(&x.to_le_bytes());
    }
    PyBytes::new(py, &b)
}

fn vec3_flat(v: &[saxum::core::Vec3]) -> Vec<f64> {
    v.iter().flat_map(|x| [x.x, x.y, x.z]).collect()
}

/// Row-major 3×3 tensors, as the VTU frames store them.
fn mat3_flat(v: &[saxum::core::Mat3]) -> Vec<f64> {
    v.iter()
        .flat_map(|m| (0..3).flat_map(move |r| (0..3).map(move |c| m[(r, c)])))
        .collect()
}

/// The particle snapshots of a run folder: `(step, time, file)` from `vtu/particles.pvd`, in
/// its order (empty when the run wrote no frames).
#[pyfunction]
fn frame_index(dir: PathBuf) -> PyResult<Vec<(u64, f64, PathBuf)>> {
    let pvd = dir.join("vtu").join("particles.pvd");
    if !pvd.exists() {
        return Ok(Vec::new());
    }
    let entries = saxum::analysis::vtu::read_pvd(&pvd).map_err(|e| run_err(e.to_string()))?;
    let vtu = dir.join("vtu");
    entries
        .into_iter()
        .map(|e| {
            let step = saxum::analysis::vtu::step_of_file(&e.file).ok_or_else(|| {
                run_err(format!(
                    "{}: `{}` is not a particles_NNNNNNNNN.vtu file",
                    pvd.display(),
                    e.file
                ))
            })?;
            Ok((step, e.time, vtu.join(e.file)))
        })
        .collect()
}

/// One particle frame read back: a dict of name → (little-endian f64 bytes, components),
/// with `points` for the centres and every point array of the file (`id`, `radius`,
/// `displacement`, `velocity`, `stress` row-major, `damage`, the strain fields).
#[pyfunction]
fn read_frame<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let data = py
        .allow_threads(|| saxum::analysis::vtu::read_vtu(&path))
        .map_err(|e| run_err(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("points", (f64_bytes(py, &vec3_flat(&data.points)), 3))?;
    for (name, a) in &data.point_data {
        d.set_item(name, (f64_bytes(py, &a.values), a.components))?;
    }
    Ok(d)
}

/// The run's analysis (curve, localization) as JSON: made from the folder without figures,
/// and merged into its `analysis.json` (`saxum_analysis::report::report_with`).
#[pyfunction]
fn analyze(py: Python<'_>, dir: PathBuf) -> PyResult<String> {
    let r = py
        .allow_threads(|| {
            saxum::analysis::report::report_with(
                &dir,
                &saxum::analysis::report::ReportOptions {
                    no_figures: true,
                    ..Default::default()
                },
            )
        })
        .map_err(|e| run_err(format!("{}: {e}", dir.display())))?;
    std::fs::read_to_string(&r.analysis_json)
        .map_err(|e| run_err(format!("{}: {e}", r.analysis_json.display())))
}

/// Rebuilds the figures and `report.md` of a run folder (`saxum report`); returns the report
/// path and the warnings.
#[pyfunction]
fn report(py: Python<'_>, dir: PathBuf) -> PyResult<(PathBuf, Vec<String>)> {
    let r = py
        .allow_threads(|| saxum::analysis::report::report(&dir))
        .map_err(|e| run_err(format!("{}: {e}", dir.display())))?;
    Ok((r.report_md, r.warnings))
}

/// A run stepped from Python: [`saxum::run::Session`] with its own thread pool.
#[pyclass(module = "saxum._saxum", name = "RawSimulation", unsendable)]
struct Simulation {
    pool: saxum::pool::ThreadPool,
    session: Option<Session>,
    stopped: Option<StopReason>,
    scene_path: PathBuf,
}

impl Simulation {
    fn session(&self) -> PyResult<&Session> {
        self.session
            .as_ref()
            .ok_or_else(|| run_err("the simulation is finished (finish() was called)"))
    }
}

fn stop_name(r: StopReason) -> String {
    format!("{r:?}")
}

#[pymethods]
impl Simulation {
    /// Starts a run of `scene` in its folder (claimed and locked as `saxum run` does).
    #[new]
    #[pyo3(signature = (scene, out=None, threads=None, overwrite=false, checkpoint_every=None))]
    fn new(
        py: Python<'_>,
        scene: &RawScene,
        out: Option<PathBuf>,
        threads: Option<usize>,
        overwrite: bool,
        checkpoint_every: Option<&str>,
    ) -> PyResult<Self> {
        let opts = RunOptions {
            out,
            checkpoint_every: self::checkpoint_every(checkpoint_every)?,
            overwrite,
            ..Default::default()
        };
        let pool = saxum::pool::build(threads).map_err(run_err)?;
        let loaded = &scene.loaded;
        let session = py
            .allow_threads(|| pool.install(|| Session::start(loaded, &opts)))
            .map_err(run_err)?;
        Ok(Simulation {
            pool,
            session: Some(session),
            stopped: None,
            scene_path: loaded.path.clone(),
        })
    }

    /// Advances up to `n` steps; fewer when the stop rule ends the run (see `stopped`).
    /// Returns the steps taken. Ctrl-C stops between two batches of steps (a whole step).
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<u64> {
        if let Some(r) = self.stopped {
            return Err(run_err(format!(
                "the run stopped ({}) at step {}; call finish() to write its outputs",
                stop_name(r),
                self.session()?.simulation().solver.steps()
            )));
        }
        let Simulation {
            pool,
            session,
            stopped,
            ..
        } = self;
        let session = session
            .as_mut()
            .ok_or_else(|| run_err("the simulation is finished (finish() was called)"))?;
        let mut done = 0;
        while done < n && stopped.is_none() {
            let batch: Result<(), String> = py.allow_threads(|| {
                pool.install(|| {
                    let t0 = Instant::now();
                    while done < n {
                        let r = session.step()?;
                        done += 1;
                        if r.is_some() {
                            *stopped = r;
                            break;
                        }
                        if t0.elapsed() >= POLL {
                            break;
                        }
                    }
                    Ok(())
                })
            });
            batch.map_err(run_err)?;
            py.check_signals()?;
        }
        Ok(done)
    }

    /// Why the run stopped (`MaxStrain`, `PostPeakDrop`, `MaxSteps`, ...), None while it runs.
    #[getter]
    fn stopped(&self) -> Option<String> {
        self.stopped.map(stop_name)
    }

    #[getter]
    fn steps(&self) -> PyResult<u64> {
        Ok(self.session()?.simulation().solver.steps())
    }

    #[getter]
    fn time(&self) -> PyResult<f64> {
        Ok(self.session()?.simulation().solver.time())
    }

    /// The stable time step of the current state (s).
    #[getter]
    fn dt(&self) -> PyResult<f64> {
        Ok(self.session()?.simulation().solver.stable_dt())
    }

    #[getter]
    fn dir(&self) -> PyResult<PathBuf> {
        Ok(self.session()?.dir().to_path_buf())
    }

    #[getter]
    fn method(&self) -> PyResult<String> {
        Ok(self.session()?.simulation().solver.method().to_string())
    }

    #[getter]
    fn particles(&self) -> PyResult<usize> {
        Ok(self.session()?.simulation().solver.particles().len())
    }

    /// The controller's axial stress σ1 (Pa) and strain ε1, compression positive.
    #[getter]
    fn axial(&self) -> PyResult<(f64, f64)> {
        let sim = self.session()?.simulation();
        Ok(sim.controller.axial(&sim.boundary))
    }

    /// Loading phase: 0 = consolidation / stress path, 1 = axial loading.
    #[getter]
    fn phase(&self) -> PyResult<u8> {
        Ok(self.session()?.simulation().controller.phase())
    }

    /// One per-particle array of the current state in original id order, as (little-endian
    /// f64 bytes, components): `positions`, `velocities`, `displacements` (3), `radii`,
    /// `damage` (1), `stresses` (9, row-major, Pa, compression positive).
    fn state<'py>(&self, py: Python<'py>, name: &str) -> PyResult<(Bound<'py, PyBytes>, usize)> {
        let s = self.session()?.simulation().solver.as_ref();
        let p = s.particles();
        let order3 = |v: &[saxum::core::Vec3]| {
            let mut out = Vec::new();
            p.to_id_order(v, &mut out);
            vec3_flat(&out)
        };
        let order1 = |v: &[f64]| {
            let mut out = Vec::new();
            p.to_id_order(v, &mut out);
            out
        };
        let (values, k) = match name {
            "positions" => (order3(&p.pos), 3),
            "velocities" => (order3(&p.vel), 3),
            "displacements" => {
                let mut d = Vec::new();
                s.displacements(&mut d);
                (order3(&d), 3)
            }
            "radii" => (order1(&p.radius), 1),
            "damage" => {
                let mut d = Vec::new();
                s.damage(&mut d);
                (order1(&d), 1)
            }
            "stresses" => {
                let mut m = Vec::new();
                s.stress(&mut m);
                m.iter_mut()
                    .for_each(|x| *x = saxum::core::stress::to_rock(x));
                let mut out = Vec::new();
                p.to_id_order(&m, &mut out);
                (mat3_flat(&out), 9)
            }
            other => {
                return Err(PyValueError::new_err(format!(
                    "no particle array `{other}` (positions, velocities, displacements, radii, \
                     damage, stresses)"
                )))
            }
        };
        Ok((f64_bytes(py, &values), k))
    }

    /// The walls: one dict each (index, axis 0..2, side `lo`/`hi`, position m, velocity m/s,
    /// force N (vector, exerted by the particles on the wall in the last step), stiffness N/m,
    /// contacts, active, velocity_override).
    fn walls<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let session = self.session()?;
        let out = PyList::empty(py);
        for (k, w) in session.simulation().boundary.walls.iter().enumerate() {
            let d = PyDict::new(py);
            d.set_item("index", k)?;
            d.set_item("axis", w.axis)?;
            d.set_item(
                "side",
                match w.side {
                    saxum::core::Side::Low => "lo",
                    saxum::core::Side::High => "hi",
                },
            )?;
            d.set_item("position", w.pos)?;
            d.set_item("velocity", w.vel)?;
            d.set_item("force", (w.force.x, w.force.y, w.force.z))?;
            d.set_item("stiffness", w.stiffness)?;
            d.set_item("contacts", w.contacts)?;
            d.set_item("active", w.active)?;
            d.set_item("velocity_override", session.wall_velocity(k))?;
            out.append(d)?;
        }
        Ok(out)
    }

    /// Moves wall `k` at `velocity` m/s along its axis in every later step, in place of the
    /// loading controller's velocity; None hands it back to the controller.
    #[pyo3(signature = (k, velocity))]
    fn set_wall_velocity(&mut self, k: usize, velocity: Option<f64>) -> PyResult<()> {
        self.session
            .as_mut()
            .ok_or_else(|| run_err("the simulation is finished (finish() was called)"))?
            .set_wall_velocity(k, velocity)
            .map_err(PyValueError::new_err)
    }

    /// The `curve.csv` text of the rows recorded so far.
    fn curve_csv(&self) -> PyResult<String> {
        let b = saxum::core::record::curve_csv(self.session()?.curve());
        Ok(String::from_utf8_lossy(&b).into_owned())
    }

    /// Ends the run: writes `curve.csv`, `cracks.csv`, the final frame, `summary.json` and the
    /// report as `saxum run` does; a run not stopped by its rule ends with stop `Ended`
    /// (its current state recorded as the last curve row and frame).
    /// Returns the folder and the CLI's error message of a failed run.
    fn finish(&mut self, py: Python<'_>) -> PyResult<(PathBuf, Option<String>)> {
        let mut session = self
            .session
            .take()
            .ok_or_else(|| run_err("the simulation is finished (finish() was called)"))?;
        let reason = match self.stopped {
            Some(r) => r,
            None => session.end(),
        };
        let pool = &self.pool;
        let r = py
            .allow_threads(|| pool.install(|| session.finish(reason)))
            .map_err(run_err)?;
        let failure = saxum::cli::failed_run(&self.scene_path, &r).err();
        Ok((r.dir, failure))
    }
}

/// Runs a comparison (`saxum compare`): a compare file, or two or more scene files; returns
/// the comparison folder and the error of a failed run (after the report is written).
#[pyfunction]
#[pyo3(signature = (inputs, sets, out=None, threads=None, jobs=None, overwrite=false))]
fn compare(
    py: Python<'_>,
    inputs: Vec<PathBuf>,
    sets: Vec<String>,
    out: Option<PathBuf>,
    threads: Option<usize>,
    jobs: Option<usize>,
    overwrite: bool,
) -> PyResult<PathBuf> {
    use saxum::compare::{plan_from_file, plan_from_scenes, run_compare, CompareOptions};
    let plan = match inputs.len() {
        0 => {
            return Err(PyValueError::new_err(
                "compare: give a compare file or scene files",
            ))
        }
        1 => plan_from_file(&inputs[0], &sets),
        _ => plan_from_scenes(&inputs, &sets),
    }
    .map_err(SceneError::new_err)?;
    if threads == Some(0) || jobs == Some(0) {
        return Err(PyValueError::new_err("threads and jobs must be >= 1"));
    }
    let opts = CompareOptions {
        out,
        threads,
        jobs,
        overwrite,
        verbose: false,
    };
    py.allow_threads(|| run_compare(&plan, &opts))
        .map(|r| r.dir)
        .map_err(run_err)
}

/// Plans a sweep (`saxum sweep STUDY --check`): the study folder and, per run, its folder
/// name and run folder; errors are the located study errors.
#[pyfunction]
#[pyo3(signature = (study, out=None))]
fn sweep_plan(study: PathBuf, out: Option<PathBuf>) -> PyResult<(PathBuf, Vec<(String, PathBuf)>)> {
    let plan = saxum::sweep::plan(&study, out.as_deref()).map_err(SceneError::new_err)?;
    let runs = plan
        .tasks
        .iter()
        .map(|t| (t.folder.clone(), plan.run_dir(t)))
        .collect();
    Ok((plan.dir.clone(), runs))
}

/// Runs the unfinished runs of a study and writes its table (`saxum sweep`), or only the
/// table (`collect`); returns the study folder.
#[pyfunction]
#[pyo3(signature = (study, out=None, threads=None, jobs=None, collect=false, checkpoint_every=None))]
fn sweep(
    py: Python<'_>,
    study: PathBuf,
    out: Option<PathBuf>,
    threads: Option<usize>,
    jobs: Option<usize>,
    collect: bool,
    checkpoint_every: Option<String>,
) -> PyResult<PathBuf> {
    let plan = saxum::sweep::plan(&study, out.as_deref()).map_err(SceneError::new_err)?;
    if threads == Some(0) || jobs == Some(0) {
        return Err(PyValueError::new_err("threads and jobs must be >= 1"));
    }
    let every = checkpoint_every.unwrap_or_else(|| "10m".into());
    self::checkpoint_every(Some(&every))?;
    py.allow_threads(|| {
        if collect {
            let w = saxum::sweep::table::write(&plan)?;
            if !w.missing.is_empty() {
                return Err(format!(
                    "{} run(s) not finished: {}; the table holds the finished ones",
                    w.missing.len(),
                    w.missing.join(", ")
                ));
            }
            Ok(())
        } else {
            saxum::sweep::run_sweep(
                &plan,
                &saxum::sweep::SweepOptions {
                    threads,
                    jobs,
                    only: None,
                    checkpoint_every: every,
                    verbose: false,
                },
            )
        }
    })
    .map_err(run_err)?;
    Ok(plan.dir)
}

/// The folder a calibration file writes to (`out`, else its `output.dir`, else
/// `runs/<name>`); a file that does not load raises `SceneError`.
#[pyfunction]
#[pyo3(signature = (calibration, out=None))]
fn calibration_dir(calibration: PathBuf, out: Option<PathBuf>) -> PyResult<PathBuf> {
    let lc = saxum::core::scene::calibration::load_calibration(&calibration)
        .map_err(|e| SceneError::new_err(e.to_string()))?;
    Ok(lc.calibration.output_dir(out.as_deref()))
}

/// Runs a calibration (`saxum calibrate`: evaluations already in its folder are kept) with
/// the GIL released. Returns `(folder, error)`: the error text when the calibration ended
/// without meeting every target or failed, else None.
#[pyfunction]
#[pyo3(signature = (calibration, out=None, threads=1, jobs=None, checkpoint_every=None))]
fn calibrate(
    py: Python<'_>,
    calibration: PathBuf,
    out: Option<PathBuf>,
    threads: usize,
    jobs: Option<usize>,
    checkpoint_every: Option<String>,
) -> PyResult<(PathBuf, Option<String>)> {
    let dir = calibration_dir(calibration.clone(), out.clone())?;
    let args = saxum::calibrate::CalibrateArgs {
        calibration,
        out,
        threads,
        jobs,
        check: false,
        checkpoint_every: checkpoint_every.unwrap_or_else(|| "10m".into()),
    };
    let r = py.allow_threads(|| saxum::calibrate::main(&args));
    Ok((dir, r.err()))
}

/// Runs the `saxum` command line with `args` (without the program name) in this process;
/// returns its exit status. `python -m saxum` calls it, and so do the child runs of
/// comparisons and sweeps started from Python.
#[pyfunction]
fn cli(py: Python<'_>, args: Vec<String>) -> u8 {
    let argv = std::iter::once("saxum".to_string()).chain(args);
    py.allow_threads(|| saxum::cli::main_from(argv))
}

/// Child runs of comparisons and sweeps start as `program prefix... saxum-args`
/// (`python -m saxum`), since this process is the interpreter, not the `saxum` binary.
#[pyfunction]
fn set_launcher(program: PathBuf, prefix: Vec<String>) {
    saxum::runner::set_launcher(program, prefix.into_iter().map(Into::into).collect());
}

#[pymodule]
fn _saxum(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("SceneError", py.get_type::<SceneError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<RawScene>()?;
    m.add_class::<Simulation>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(resume, m)?)?;
    m.add_function(wrap_pyfunction!(frame_index, m)?)?;
    m.add_function(wrap_pyfunction!(read_frame, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(report, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_plan, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(calibration_dir, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(cli, m)?)?;
    m.add_function(wrap_pyfunction!(set_launcher, m)?)?;
    Ok(())
}
