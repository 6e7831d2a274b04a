//! The run driver: specimen → solver → loading controller → time loop → run folder.
//!
//! Each step: the controller sets wall and grip velocities from the last measurements, the
//! walls move, the solver advances one step against the boundary (writing wall forces), and
//! every `curve_every` steps a row of `curve.csv` is recorded. The stop rule (maximum strain,
//! post-peak drop to a fraction of the peak, maximum steps or time) is checked every step on
//! the controller's axial stress and strain, during axial loading (phase 1) only.
//!
//! Every file of the run folder is written atomically (temp + rename); while the run goes on
//! `curve.csv` and `cracks.csv` grow by whole lines, and checkpoints are written on schedule
//! and on SIGINT/SIGTERM ([`crate::checkpoint`]).

use crate::checkpoint::{CheckpointEvery, Checkpointer};
use crate::scene::LoadedScene;
use crate::specimen_cache::{specimen_for, Origin};
use crate::{build_solver, modulus_hint};
use saxum_core::crack::CrackCounts;
use saxum_core::energy::BoundaryWork;
use saxum_core::guard::{Guard, GuardLimits, Trip};
use saxum_core::io::write_atomic;
use saxum_core::record::{cracks_csv, curve_csv, CurveRow};
use saxum_core::specimen::Specimen;
use saxum_core::{Boundary, Solver};
use saxum_loading::Controller;
use serde::{Deserialize, Serialize};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of one run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output folder override.
    pub out: Option<PathBuf>,
    /// Show a progress bar (only when stderr is a terminal).
    pub progress: bool,
    /// Print the end-of-run report to stdout.
    pub verbose: bool,
    /// Run on this specimen instead of generating the scene's (`saxum compare` generates
    /// one specimen and runs every method on it: [`crate::compare::read_specimen`]).
    pub specimen: Option<Specimen>,
    /// When to write `checkpoint.bin` (besides on interruption).
    pub checkpoint_every: CheckpointEvery,
    /// Continue from the folder's checkpoint ([`crate::checkpoint::resume`] sets it).
    pub resume: bool,
    /// Stop as if interrupted after this step (checkpoint written, stop `Interrupted`): for
    /// drivers that split a run into jobs, and for tests.
    pub interrupt_after: Option<u64>,
    /// Replace an earlier run in the output folder (its known outputs are removed first).
    pub overwrite: bool,
    /// A stop request from the caller, checked after every step like SIGINT: when set, the
    /// run writes its checkpoint and outputs so far and stops `Interrupted` (the Python
    /// package sets it on Ctrl-C).
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum StopReason {
    /// Axial strain reached `stop.max_strain`.
    MaxStrain,
    /// Axial stress fell below `post_peak_fraction` of the peak.
    PostPeakDrop,
    /// `stop.max_steps` reached.
    MaxSteps,
    /// `stop.max_time` reached.
    MaxTime,
    /// The state became non-finite (NaN/inf).
    Unstable,
    /// A stress-path stage (consolidation, σ2 raise) did not settle within
    /// `servo.max_stage_steps`: the specimen cannot hold the requested stresses.
    StageNotReached,
    /// SIGINT or SIGTERM (or [`RunOptions::interrupt_after`]): the state is in
    /// `checkpoint.bin`, `saxum resume` continues the run.
    Interrupted,
    /// The owner of a stepped run ([`Session`], the Python package's `Simulation`) ended it
    /// before its stop rule: all outputs are written, as at a stop rule.
    Ended,
    /// A run-time guard failed ([`saxum_core::guard`]: a non-finite particle state, a particle
    /// far out of the specimen, runaway energy); `summary.json`'s `guard` names the step, the
    /// particle and the quantity, and the outputs hold the last state that passed.
    Diverged,
}

/// Timing figures of a run.
#[derive(Debug, Clone, Serialize)]
pub struct Performance {
    /// Wall time of the whole run (s).
    pub wall_s: f64,
    /// Wall time of setup: specimen generation and solver construction (s).
    pub setup_s: f64,
    /// Wall time of the time loop (s).
    pub loop_s: f64,
    /// rayon threads.
    pub threads: usize,
    /// SIMD path of the hot loops ([`saxum_core::simd::selected`]).
    pub simd: String,
    /// Particle-steps per second in the loop.
    pub particle_steps_per_s: f64,
    /// Loop nanoseconds per initial bond per step (DEM) or per neighbour pair (GPD).
    pub ns_per_bond_step: f64,
    /// Per-stage seconds from the solver's timers.
    pub stages: Vec<(String, f64)>,
    /// Peak resident memory of the process (bytes; `VmHWM` of /proc/self/status), where the
    /// system reports it.
    pub peak_memory_bytes: Option<u64>,
    /// CPU time of the process, user and system, all threads (s; /proc/self/stat), where the
    /// system reports it: the cost measure that other load on the machine does not inflate.
    pub cpu_s: Option<f64>,
}

/// User + system CPU time of this process, all threads (s): fields 14 and 15 of
/// /proc/self/stat, in the kernel's fixed user-space tick of 1/100 s (`USER_HZ`).
pub fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name start at field 3.
    let mut rest = stat[stat.rfind(')')? + 1..].split_whitespace().skip(11);
    let utime: u64 = rest.next()?.parse().ok()?;
    let stime: u64 = rest.next()?.parse().ok()?;
    Some((utime + stime) as f64 / 100.0)
}

/// Peak resident set size of this process (bytes), from `VmHWM` in /proc/self/status.
pub fn peak_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The scalar results of a run (`summary.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Scene name.
    pub scene: String,
    /// `dem` or `gpd`.
    pub method: String,
    /// Test type and its parameters.
    pub loading: String,
    /// Effects that ran.
    pub effects: Vec<String>,
    /// Seed.
    pub seed: u64,
    /// Particles.
    pub particles: usize,
    /// Porosity of the generated specimen.
    pub porosity: f64,
    /// Bonds (DEM) or bonded pairs (GPD) at setup.
    pub bonds_initial: usize,
    /// Still intact at the end.
    pub bonds_intact: usize,
    /// Mean coordination at setup.
    pub coordination: f64,
    /// Time step (s).
    pub dt: f64,
    /// Steps run.
    pub steps: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Why it stopped.
    pub stop: StopReason,
    /// The failed guard check of a `Diverged` run (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub guard: Option<saxum_core::guard::Trip>,
    /// Peak axial stress σ1 (Pa, compression positive; tensile strength for tension tests).
    pub peak_stress: f64,
    /// Axial strain at the peak.
    pub peak_strain: f64,
    /// Axial stress at the end (Pa).
    pub final_stress: f64,
    /// Axial strain at the end.
    pub final_strain: f64,
    /// Cracks by mode.
    pub cracks: CrackCounts,
    /// Timing.
    pub performance: Performance,
}

/// Result of a run.
pub struct RunResult {
    /// The run folder.
    pub dir: PathBuf,
    /// Its summary.
    pub summary: Summary,
    /// The recorded curve.
    pub curve: Vec<CurveRow>,
}

/// A ready-to-run simulation: specimen, solver, controller and boundary.
pub struct Simulation {
    /// The generated specimen.
    pub specimen: Specimen,
    /// The solver.
    pub solver: Box<dyn Solver>,
    /// The loading controller.
    pub controller: Controller,
    /// Walls and grips.
    pub boundary: Boundary,
    /// Setup wall time (s).
    pub setup_s: f64,
    /// Whether the specimen was generated, reused from the packing cache or built.
    pub specimen_origin: Origin,
    /// Work of the walls and grips so far.
    pub work: BoundaryWork,
    /// Run-time checks of the state.
    pub guard: Guard,
}

/// Generates the specimen, builds the solver and the controller of a scene.
pub fn prepare(loaded: &LoadedScene) -> Result<Simulation, String> {
    prepare_on(loaded, None)
}

/// As [`prepare`], on the given specimen when there is one (else the scene's, generated).
pub fn prepare_on(loaded: &LoadedScene, given: Option<Specimen>) -> Result<Simulation, String> {
    let t0 = Instant::now();
    let scene = &loaded.scene;
    let file = loaded.path.display();
    let (specimen, specimen_origin) = match given {
        Some(s) => (s, Origin::Built),
        None => specimen_for(&scene.specimen, scene.seed, &loaded.base_dir)
            .map_err(|e| format!("{file}: specimen: {e}"))?,
    };
    let mut solver = build_solver(scene, &specimen).map_err(|e| format!("{file}: {e}"))?;
    let (controller, boundary) = Controller::new(
        &scene.loading,
        specimen.bbox_min,
        specimen.bbox_max,
        solver.particles_mut(),
        modulus_hint(scene),
    )
    .map_err(|e| format!("{file}: loading: {e}"))?;
    let work = BoundaryWork::new(&boundary, solver.particles());
    let (lo, hi) = solver.particles().bounds();
    let guard = Guard::new(GuardLimits::default(), lo, hi, &solver.energies());
    Ok(Simulation {
        specimen,
        solver,
        controller,
        boundary,
        setup_s: t0.elapsed().as_secs_f64(),
        specimen_origin,
        work,
        guard,
    })
}

/// Fills a curve row from the solver and the controller.
pub fn record_row(sim: &Simulation) -> CurveRow {
    record_row_with(sim, &sim.solver.energies())
}

/// [`record_row`] with the solver's energies `e` of the current state already computed.
pub fn record_row_with(sim: &Simulation, e: &saxum_core::Energies) -> CurveRow {
    let s = &sim.solver;
    let mut row = CurveRow {
        step: s.steps(),
        time: s.time(),
        ..Default::default()
    };
    sim.controller.measure(&sim.boundary, &mut row);
    sim.controller.measure_particles(s.particles(), &mut row);
    let c = CrackCounts::of(s.cracks());
    row.cracks_tensile = c.tensile;
    row.cracks_shear = c.shear;
    row.set_energies(e, sim.work.work, sim.guard.initial_energy());
    row
}

/// Runs the guard on the current state ([`saxum_core::guard`]); the failed check, if any.
pub fn check_guard(sim: &Simulation) -> Option<Trip> {
    check_guard_with(sim, &sim.solver.energies())
}

/// [`check_guard`] with the solver's energies `e` of the current state already computed.
pub fn check_guard_with(sim: &Simulation, e: &saxum_core::Energies) -> Option<Trip> {
    let s = &sim.solver;
    sim.guard
        .check(s.steps(), s.time(), s.particles(), e, sim.work.work)
}

/// Advances one step: control (velocities from the last measurements), wall motion, solver
/// step (forces against the moved walls, measured into the boundary).
pub fn advance(sim: &mut Simulation, dt: f64) {
    advance_with(sim, dt, &[]);
}

/// [`advance`] with wall velocities set by the caller: wall `k` moves at `wall_velocity[k]`
/// where it is `Some`, in place of the controller's velocity.
pub fn advance_with(sim: &mut Simulation, dt: f64, wall_velocity: &[Option<f64>]) {
    let time = sim.solver.time();
    sim.controller.control(&mut sim.boundary, dt, time);
    for (w, v) in sim.boundary.walls.iter_mut().zip(wall_velocity) {
        if let Some(v) = v {
            w.vel = *v;
        }
    }
    sim.boundary.advance(dt);
    sim.solver.step(dt, &mut sim.boundary);
    sim.work.after_step(&sim.boundary);
}

/// Tracks the peak and decides when to stop.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct StopState {
    /// Largest axial stress seen in phase 1.
    pub peak: f64,
    /// Strain at the peak.
    pub peak_strain: f64,
    below: u32,
}

impl StopState {
    /// Checks the stop rule after a step; `None` to go on.
    pub fn check(
        &mut self,
        stop: &saxum_core::scene::StopConfig,
        phase: u8,
        stress: f64,
        strain: f64,
        steps: u64,
        time: f64,
    ) -> Option<StopReason> {
        if !stress.is_finite() || !strain.is_finite() {
            return Some(StopReason::Unstable);
        }
        if steps >= stop.max_steps {
            return Some(StopReason::MaxSteps);
        }
        if stop.max_time.is_some_and(|t| time >= t) {
            return Some(StopReason::MaxTime);
        }
        if phase != 1 {
            return None;
        }
        if stop.max_strain.is_some_and(|m| strain.abs() >= m) {
            return Some(StopReason::MaxStrain);
        }
        if stress > self.peak {
            self.peak = stress;
            self.peak_strain = strain;
        }
        if let Some(f) = stop.post_peak_fraction {
            // Require the drop to persist (noise of a dynamic solver) and the strain to have
            // moved past the peak.
            if self.peak > 0.0 && stress < f * self.peak && strain.abs() > self.peak_strain.abs() {
                self.below += 1;
                if self.below >= 50 {
                    return Some(StopReason::PostPeakDrop);
                }
            } else {
                self.below = 0;
            }
        }
        None
    }
}

fn configure_threads() -> usize {
    rayon::current_num_threads()
}

/// Runs a loaded scene to its stop rule and writes its run folder.
pub fn run_scene(loaded: &LoadedScene, opts: &RunOptions) -> Result<RunResult, String> {
    let mut session = Session::start(loaded, opts)?;
    let reason = loop {
        if let Some(r) = session.step()? {
            break r;
        }
    };
    session.finish(reason)
}

/// One run in progress, stepped by its owner: [`run_scene`] steps it to its stop rule; the
/// Python package's `Simulation` steps it in batches and may set wall velocities of its own
/// ([`Session::set_wall_velocity`]). Without such overrides, the outputs of a session stepped
/// to its stop rule and finished are those of [`run_scene`] (the same code).
///
/// [`Session::start`] claims and locks the run folder, writes `scene.ron`, prepares the
/// simulation and writes the first lines of `curve.csv` and `cracks.csv`; [`Session::step`]
/// advances one step and does what the run loop does after it (stop rule, guard, curve row,
/// frames, live files, checkpoints); [`Session::finish`] writes the remaining outputs.
pub struct Session {
    scene: crate::scene::Scene,
    dir: PathBuf,
    verbose: bool,
    _lock: crate::lock::RunLock,
    sim: Simulation,
    dt: f64,
    n: usize,
    stats0: saxum_core::SolverStats,
    curve: Vec<CurveRow>,
    stop_state: StopState,
    snap: Snapshots,
    ck: Checkpointer,
    progress: Progress,
    t_start: Instant,
    t_loop: Instant,
    trip: Option<Trip>,
    good_axial: (f64, f64),
    good_stop: StopState,
    good_step: u64,
    wall_velocity: Vec<Option<f64>>,
}

impl Session {
    /// Starts a run of `loaded` with `opts` (output folder, resume, checkpoints, progress).
    pub fn start(loaded: &LoadedScene, opts: &RunOptions) -> Result<Session, String> {
        let t_start = Instant::now();
        let scene = &loaded.scene;
        let dir = scene.output_dir(opts.out.as_deref());
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        // Held to the end of the run, taken before anything in the folder is touched.
        let lock = crate::lock::RunLock::acquire(&dir)?;
        if !opts.resume {
            claim_run_dir(&dir, opts.overwrite)?;
        }
        let scene_ron = if opts.resume {
            loaded.text.clone()
        } else {
            let ron = scene.to_ron();
            write_in(&dir, "scene.ron", ron.as_bytes())?;
            ron
        };

        let mut sim = prepare_on(loaded, opts.specimen.clone())?;
        let dt = sim.solver.stable_dt();
        if !(dt.is_finite() && dt > 0.0) {
            return Err(format!(
                "the solver's stable time step is not positive: {dt}"
            ));
        }
        let n = sim.solver.particles().len();
        let stats0 = sim.solver.stats();
        let mut curve: Vec<CurveRow> = vec![record_row(&sim)];
        let mut stop_state = StopState::default();
        let mut snap = Snapshots::new(&dir, scene, sim.solver.as_ref())?;
        let mut ck = Checkpointer::new(&dir, loaded, scene_ron, opts)?;
        if opts.resume {
            ck.restore(&mut sim, &mut curve, &mut stop_state, &mut snap)?;
        }
        ck.start(&sim, &curve)?;
        let progress = Progress::new(opts.progress, &scene.stop);
        // The axial stress and strain and the peak of the last state that passed the guard.
        let good_axial = sim.controller.axial(&sim.boundary);
        let good_step = sim.solver.steps();
        let walls = sim.boundary.walls.len();
        Ok(Session {
            scene: scene.clone(),
            dir,
            verbose: opts.verbose,
            _lock: lock,
            sim,
            dt,
            n,
            stats0,
            curve,
            good_stop: stop_state.clone(),
            stop_state,
            snap,
            ck,
            progress,
            t_start,
            t_loop: Instant::now(),
            trip: None,
            good_axial,
            good_step,
            wall_velocity: vec![None; walls],
        })
    }

    /// The simulation (solver, controller, walls and grips) in its current state.
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// The run folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The curve rows recorded so far.
    pub fn curve(&self) -> &[CurveRow] {
        &self.curve
    }

    /// The scene of the run (resolved).
    pub fn scene(&self) -> &crate::scene::Scene {
        &self.scene
    }

    /// The velocity wall `k` is given in place of the controller's, if any.
    pub fn wall_velocity(&self, k: usize) -> Option<f64> {
        self.wall_velocity.get(k).copied().flatten()
    }

    /// Moves wall `k` (index into [`Simulation::boundary`]'s walls) at `vel` m/s along its
    /// axis (positive towards +axis) in every later step, in place of the velocity the loading
    /// controller gives it; `None` hands the wall back to the controller. The controller still
    /// measures stresses and strains, and the stop rule still applies.
    pub fn set_wall_velocity(&mut self, k: usize, vel: Option<f64>) -> Result<(), String> {
        let walls = self.wall_velocity.len();
        match self.wall_velocity.get_mut(k) {
            Some(slot) if vel.is_none_or(f64::is_finite) => {
                *slot = vel;
                Ok(())
            }
            Some(_) => Err(format!(
                "wall {k}: the velocity must be finite, got {}",
                vel.unwrap_or_default()
            )),
            None => Err(format!(
                "wall {k}: the loading has {walls} walls (indices 0..{walls})"
            )),
        }
    }

    /// Advances one step and applies the run loop's rules after it; `Some(reason)` when the
    /// run stops (then call [`Session::finish`]).
    pub fn step(&mut self) -> Result<Option<StopReason>, String> {
        let sim = &mut self.sim;
        let dt = sim.solver.stable_dt();
        advance_with(sim, dt, &self.wall_velocity);
        let steps = sim.solver.steps();
        let (stress, strain) = sim.controller.axial(&sim.boundary);
        let phase = sim.controller.phase();
        // The stall is checked after the general rules, so a non-finite state or the step
        // and time limits keep their own stop reasons.
        let r = self
            .stop_state
            .check(
                &self.scene.stop,
                phase,
                stress,
                strain,
                steps,
                sim.solver.time(),
            )
            .or_else(|| {
                sim.controller
                    .stalled()
                    .then_some(StopReason::StageNotReached)
            });
        // The guard checks every state that is recorded or written (curve rows, frames).
        let record = steps.is_multiple_of(self.scene.output.curve_every) || r.is_some();
        if (record || self.snap.due(steps)) && !self.keep_state(record) {
            return Ok(Some(StopReason::Diverged));
        }
        let sim = &self.sim;
        self.snap.maybe(sim, steps, r.is_some())?;
        if steps.is_multiple_of(256) || r.is_some() {
            let c = CrackCounts::of(sim.solver.cracks());
            self.progress
                .update(steps, sim.solver.time(), strain, stress, c.total());
        }
        if r.is_some() {
            return Ok(r);
        }
        self.ck
            .after_step(sim, &self.curve, &self.stop_state, &self.snap)
    }

    /// Checks the current state with the guard; when it passes, keeps it as the last good
    /// state (and its frames) and, if `record`, records its curve row. False when the guard
    /// failed (the stop state is then the last good one's).
    fn keep_state(&mut self, record: bool) -> bool {
        let sim = &self.sim;
        let e = sim.solver.energies();
        self.trip = check_guard_with(sim, &e);
        if self.trip.is_some() {
            self.stop_state = self.good_stop.clone();
            return false;
        }
        self.snap.keep(sim);
        self.good_axial = sim.controller.axial(&sim.boundary);
        self.good_stop = self.stop_state.clone();
        self.good_step = sim.solver.steps();
        if record {
            self.curve.push(record_row_with(sim, &e));
        }
        true
    }

    /// Ends the run before its stop rule (its owner decided): records the current state's
    /// curve row as a stop does, unless it is recorded already; returns the stop reason to
    /// [`Session::finish`] the run with, `Ended` (or `Diverged` when the state fails the
    /// guard).
    pub fn end(&mut self) -> StopReason {
        let steps = self.sim.solver.steps();
        if self.curve.last().is_some_and(|r| r.step == steps) || self.keep_state(true) {
            StopReason::Ended
        } else {
            StopReason::Diverged
        }
    }

    /// Ends the run that stopped for `reason`: writes `curve.csv`, `cracks.csv`, the final
    /// frame, `summary.json` and the report, and releases the folder.
    pub fn finish(mut self, reason: StopReason) -> Result<RunResult, String> {
        let loop_s = self.t_loop.elapsed().as_secs_f64();
        self.progress.finish();
        let (scene, dir, sim) = (&self.scene, &self.dir, &self.sim);
        let trip = self.trip.take();
        write_in(dir, "curve.csv", &curve_csv(&self.curve))?;
        // A diverged run reports the cracks up to the last state that passed the guard.
        let cracks: Vec<_> = sim
            .solver
            .cracks()
            .iter()
            .filter(|c| trip.is_none() || c.step <= self.good_step)
            .cloned()
            .collect();
        if scene.output.cracks {
            write_in(dir, "cracks.csv", &cracks_csv(&cracks))?;
        }
        let interrupted = reason == StopReason::Interrupted;
        if !interrupted {
            self.snap.finish(sim, trip.is_some())?;
        }
        let steps = sim.solver.steps();
        let stats = sim.solver.stats();
        // A diverged run reports the last state that passed the guard.
        let (final_stress, final_strain) = if trip.is_some() {
            self.good_axial
        } else {
            sim.controller.axial(&sim.boundary)
        };
        let per_step_s = loop_s / steps.max(1) as f64;
        let stats0 = &self.stats0;
        let links = if stats0.bonds_initial > 0 {
            stats0.bonds_initial
        } else {
            stats0.neighbour_pairs.max(1)
        };
        let n = self.n;
        let summary = Summary {
            scene: scene.name.clone(),
            method: sim.solver.method().to_string(),
            loading: sim.controller.describe(),
            effects: sim
                .solver
                .active_effects()
                .iter()
                .map(|e| e.name.to_string())
                .collect(),
            seed: scene.seed,
            particles: n,
            porosity: sim.specimen.porosity(),
            bonds_initial: stats0.bonds_initial,
            bonds_intact: stats.bonds_intact,
            coordination: stats0.coordination,
            dt: self.dt,
            steps,
            time: sim.solver.time(),
            stop: reason,
            guard: trip,
            peak_stress: self.stop_state.peak,
            peak_strain: self.stop_state.peak_strain,
            final_stress,
            final_strain,
            cracks: CrackCounts::of(&cracks),
            performance: Performance {
                wall_s: self.t_start.elapsed().as_secs_f64(),
                setup_s: sim.setup_s,
                loop_s,
                threads: configure_threads(),
                simd: saxum_core::simd::selected().to_string(),
                particle_steps_per_s: n as f64 * steps as f64 / loop_s.max(1e-12),
                ns_per_bond_step: per_step_s * 1e9 / links as f64,
                stages: sim
                    .solver
                    .timers()
                    .entries()
                    .map(|(s, t, _)| (s.to_string(), t))
                    .collect(),
                peak_memory_bytes: peak_memory_bytes(),
                cpu_s: cpu_seconds(),
            },
        };
        let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
        write_in(dir, "summary.json", json.as_bytes())?;
        self.ck.finish(reason)?;
        if scene.output.plots && !interrupted {
            if let Err(e) = saxum_analysis::report::report(dir) {
                eprintln!("warning: report for {} failed: {e}", dir.display());
            }
        }
        if self.verbose {
            print_end_report(&summary, sim.solver.timers(), dir);
        }
        Ok(RunResult {
            dir: self.dir,
            summary,
            curve: self.curve,
        })
    }
}

/// Writes `bytes` atomically to `dir/name`; errors name the file.
fn write_in(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), String> {
    let p = dir.join(name);
    write_atomic(&p, bytes).map_err(|e| format!("{}: {e}", p.display()))
}

/// Files of a run folder that Saxum writes (top level).
const RUN_FILES: &[&str] = &[
    "scene.ron",
    "curve.csv",
    "cracks.csv",
    "summary.json",
    "report.md",
    "analysis.json",
    crate::checkpoint::FILE,
];

/// True for a file name Saxum writes in `sub` (`""` for the run folder itself, `vtu`,
/// `figures`), including the hidden temporary files of an interrupted atomic write
/// (`.NAME.PID.tmp`).
fn is_run_output(sub: &str, name: &str) -> bool {
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    let known = |n: &str| match sub {
        "" => RUN_FILES.contains(&n),
        "vtu" => {
            n == "particles.pvd"
                || n == "bonds.pvd"
                || ["particles_", "bonds_"].iter().any(|p| {
                    n.strip_prefix(p)
                        .and_then(|r| r.strip_suffix(".vtu"))
                        .is_some_and(digits)
                })
        }
        "figures" => n.ends_with(".png") || n.ends_with(".svg"),
        _ => false,
    };
    if known(name) {
        return true;
    }
    // `.NAME.PID.tmp` (saxum_core::io) or `.NAME.PID.tmp.png` (plots).
    let tmp = name.strip_prefix('.').and_then(|n| {
        n.strip_suffix(".tmp")
            .or_else(|| n.strip_suffix(".tmp.png"))
    });
    tmp.and_then(|n| n.rsplit_once('.'))
        .is_some_and(|(n, pid)| digits(pid) && known(n))
}

/// Makes `dir` ready for a new run. A folder that holds an earlier run (`summary.json` or
/// `curve.csv`) is refused unless `overwrite`; with it, the files Saxum writes there (the
/// `RUN_FILES`, VTU frames and series under `vtu/`, figures under `figures/`, temporary
/// files of an interrupted write) are removed first, so no frame of the earlier run stays
/// beside the new ones. Any other file in the folder is left alone.
pub fn claim_run_dir(dir: &Path, overwrite: bool) -> Result<(), String> {
    let earlier = ["summary.json", "curve.csv"]
        .iter()
        .any(|f| dir.join(f).exists());
    if !earlier {
        return Ok(());
    }
    if !overwrite {
        return Err(format!(
            "{}: the folder holds an earlier run (summary.json or curve.csv); pass --overwrite \
             to replace it, choose another folder with --out, or resume it (saxum resume {})",
            dir.display(),
            dir.display()
        ));
    }
    for sub in ["", "vtu", "figures"] {
        let d = dir.join(sub);
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if e.file_type().is_ok_and(|t| t.is_file()) && is_run_output(sub, &name) {
                std::fs::remove_file(e.path()).map_err(|err| {
                    format!(
                        "{}: cannot remove the earlier run's file: {err}",
                        e.path().display()
                    )
                })?;
            }
        }
        if !sub.is_empty() {
            // Only removes the folder when nothing else is left in it.
            let _ = std::fs::remove_dir(&d);
        }
    }
    Ok(())
}

fn print_end_report(s: &Summary, timers: &saxum_core::StageTimers, dir: &Path) {
    let mpa = 1e-6;
    println!("run folder      {}", dir.display());
    println!("scene           {} ({}, {})", s.scene, s.method, s.loading);
    println!(
        "particles       {}   bonds {} -> {} intact   coordination {:.2}",
        s.particles, s.bonds_initial, s.bonds_intact, s.coordination
    );
    println!(
        "steps           {}   dt {:.3e} s   simulated {:.4e} s   stop: {:?}",
        s.steps, s.dt, s.time, s.stop
    );
    println!(
        "peak            {:.3} MPa at strain {:.4e}   final {:.3} MPa at {:.4e}",
        s.peak_stress * mpa,
        s.peak_strain,
        s.final_stress * mpa,
        s.final_strain
    );
    println!(
        "cracks          {} tensile, {} shear",
        s.cracks.tensile, s.cracks.shear
    );
    let p = &s.performance;
    println!(
        "time            {:.2} s wall ({:.2} s setup, {:.2} s loop), {} threads, simd {}",
        p.wall_s, p.setup_s, p.loop_s, p.threads, p.simd
    );
    println!(
        "speed           {:.3e} particle-steps/s, {:.1} ns per bond (or pair) per step",
        p.particle_steps_per_s, p.ns_per_bond_step
    );
    print!("{}", timers.report());
}

/// VTU snapshots of the run (particles and bonds), as PVD time series under `vtu/`.
///
/// A frame is written at step 1, every `snapshot_every` and every `strain_every` steps, and at
/// the end (not at an interruption, so a resumed run writes the frames of one never stopped).
/// Each frame carries, besides the solver state, the deviatoric and volumetric strain
/// from the reference configuration and the incremental deviatoric strain since the previous
/// frame (weighted least squares over neighbours, `saxum_analysis::strain`).
pub struct Snapshots {
    /// Frames of the last state that passed the guard (kept while snapshots are on).
    good: Option<Frames>,
    /// Reference positions, original id order.
    reference: Vec<saxum_core::Vec3>,
    every: Option<u64>,
    strain_every: Option<u64>,
    pub(crate) writer: saxum_analysis::vtu::SnapshotWriter,
    pub(crate) prev_pos: Vec<saxum_core::Vec3>,
    strain_opts: saxum_analysis::strain::StrainOptions,
}

impl Snapshots {
    fn new(dir: &Path, scene: &crate::scene::Scene, s: &dyn Solver) -> Result<Self, String> {
        let mut reference = Vec::new();
        s.particles()
            .to_id_order(&s.particles().pos0, &mut reference);
        Ok(Snapshots {
            good: None,
            reference,
            every: scene.output.snapshot_every,
            strain_every: scene.output.strain_every,
            writer: saxum_analysis::vtu::SnapshotWriter::new(dir),
            prev_pos: Vec::new(),
            strain_opts: saxum_analysis::strain::StrainOptions::for_radii(&s.particles().radius),
        })
    }

    fn enabled(&self) -> bool {
        self.every.is_some() || self.strain_every.is_some()
    }

    fn due(&self, steps: u64) -> bool {
        let hit = |k: Option<u64>| k.is_some_and(|k| k > 0 && steps.is_multiple_of(k));
        steps == 1 || hit(self.every) || hit(self.strain_every)
    }

    fn maybe(&mut self, sim: &Simulation, steps: u64, last: bool) -> Result<(), String> {
        if self.enabled() && !last && self.due(steps) {
            self.write(sim)?;
        }
        Ok(())
    }

    /// Keeps the frames of the current state, which passed the guard.
    fn keep(&mut self, sim: &Simulation) {
        if self.enabled() {
            self.good = Some(frames_of(sim));
        }
    }

    fn write(&mut self, sim: &Simulation) -> Result<(), String> {
        self.write_frames(frames_of(sim))
    }

    fn write_frames(&mut self, (mut frame, bonds): Frames) -> Result<(), String> {
        let cum = saxum_analysis::strain::displacement_gradient(
            &self.reference,
            &frame.displacement,
            &self.strain_opts,
        );
        frame.scalars.push(("strain_dev".into(), cum.deviatoric));
        frame.scalars.push(("strain_vol".into(), cum.volumetric));
        if self.prev_pos.len() == frame.pos.len() {
            let inc = saxum_analysis::strain::incremental_strain(
                &self.prev_pos,
                &frame.pos,
                &self.strain_opts,
            );
            frame
                .scalars
                .push(("strain_dev_inc".into(), inc.deviatoric));
        }
        self.prev_pos.clone_from(&frame.pos);
        self.writer
            .write(&frame, Some(&bonds))
            .map_err(|e| format!("{}: {e}", self.writer.dir().display()))
    }

    /// Writes the final frame: the current state, or after a guard stop (`diverged`) the
    /// last state that passed the guard.
    fn finish(&mut self, sim: &Simulation, diverged: bool) -> Result<(), String> {
        if !self.enabled() {
            return Ok(());
        }
        if !diverged {
            return self.write(sim);
        }
        match self.good.take() {
            Some(f) => self.write_frames(f),
            None => Ok(()),
        }
    }
}

fn original_order<T: Copy>(sim: &Simulation, internal: &[T]) -> Vec<T> {
    let mut out = Vec::new();
    sim.solver.particles().to_id_order(internal, &mut out);
    out
}

/// A particle frame and its bond frame.
pub type Frames = (
    saxum_analysis::vtu::ParticleFrame,
    saxum_analysis::vtu::BondFrame,
);

/// Builds the particle and bond frames of the current state: particles in original id order,
/// stress in rock convention (compression positive), bonds between original ids.
pub fn frames_of(sim: &Simulation) -> Frames {
    use saxum_analysis::vtu::{BondFrame, ParticleFrame};
    let s = sim.solver.as_ref();
    let p = s.particles();
    let mut stress = Vec::new();
    s.stress(&mut stress);
    stress
        .iter_mut()
        .for_each(|m| *m = saxum_core::stress::to_rock(m));
    let mut damage = Vec::new();
    s.damage(&mut damage);
    let mut disp = Vec::new();
    s.displacements(&mut disp);
    let pos = original_order(sim, &p.pos);
    let frame = ParticleFrame {
        step: s.steps(),
        time: s.time(),
        id: (0..p.len() as u32).collect(),
        pos: pos.clone(),
        radius: original_order(sim, &p.radius),
        displacement: original_order(sim, &disp),
        velocity: original_order(sim, &p.vel),
        stress: original_order(sim, &stress),
        damage: original_order(sim, &damage),
        scalars: Vec::new(),
        vectors: Vec::new(),
    };
    let mut links = Vec::new();
    s.links(&mut links);
    // Re-index the links from slots to original ids, so both datasets share the id order.
    for l in links.iter_mut() {
        l.a = p.id[l.a as usize];
        l.b = p.id[l.b as usize];
    }
    let ids: Vec<u32> = (0..p.len() as u32).collect();
    let bonds = BondFrame::from_links(s.steps(), s.time(), &pos, &ids, &links, s.cracks());
    (frame, bonds)
}

/// A progress bar that stays quiet when stderr is not a terminal.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    fn new(enabled: bool, stop: &saxum_core::scene::StopConfig) -> Self {
        if !enabled || !std::io::stderr().is_terminal() {
            return Progress { bar: None };
        }
        let bar = indicatif::ProgressBar::new(stop.max_steps);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] step {pos} {msg} ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        Progress { bar: Some(bar) }
    }

    fn update(&self, steps: u64, time: f64, strain: f64, stress: f64, cracks: u64) {
        if let Some(b) = &self.bar {
            b.set_position(steps);
            b.set_message(format!(
                "t {:.3e} s  eps1 {:.3e}  sig1 {:.2} MPa  cracks {}",
                time,
                strain,
                stress * 1e-6,
                cracks
            ));
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
