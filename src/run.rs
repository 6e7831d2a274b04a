//! The run driver: specimen → solver → loading controller → time loop → run folder.
//!
//! Each step: the controller sets wall and grip velocities from the last measurements, the
//! walls move, the solver advances one step against the boundary (writing wall forces), and
//! every `curve_every` steps a row of `curve.csv` is recorded. The stop rule (maximum strain,
//! post-peak drop to a fraction of the peak, maximum steps or time) is checked every step on
//! the controller's axial stress and strain, during axial loading (phase 1) only.
//!
//! Every file of the run folder is written atomically (temp + rename); `curve.csv` and
//! `cracks.csv` are rewritten whole at checkpoints, so a killed run leaves complete files of
//! the last checkpoint.

use crate::scene::LoadedScene;
use crate::{build_solver, modulus_hint};
use saxum_core::crack::CrackCounts;
use saxum_core::io::write_atomic;
use saxum_core::record::{cracks_csv, curve_csv, CurveRow};
use saxum_core::specimen::{self, Specimen};
use saxum_core::{Boundary, Solver};
use saxum_loading::Controller;
use serde::Serialize;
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
}

/// Generates the specimen, builds the solver and the controller of a scene.
pub fn prepare(loaded: &LoadedScene) -> Result<Simulation, String> {
    let t0 = Instant::now();
    let scene = &loaded.scene;
    let file = loaded.path.display();
    let specimen = specimen::generate(&scene.specimen, scene.seed, &loaded.base_dir)
        .map_err(|e| format!("{file}: specimen: {e}"))?;
    let mut solver = build_solver(scene, &specimen).map_err(|e| format!("{file}: {e}"))?;
    let (controller, boundary) = Controller::new(
        &scene.loading,
        specimen.bbox_min,
        specimen.bbox_max,
        solver.particles_mut(),
        modulus_hint(scene),
    )
    .map_err(|e| format!("{file}: loading: {e}"))?;
    Ok(Simulation {
        specimen,
        solver,
        controller,
        boundary,
        setup_s: t0.elapsed().as_secs_f64(),
    })
}

/// Fills a curve row from the solver and the controller.
pub fn record_row(sim: &Simulation) -> CurveRow {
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
    let e = s.energies();
    row.kinetic = e.kinetic;
    row.strain_energy = e.strain;
    row
}

/// Advances one step: control (velocities from the last measurements), wall motion, solver
/// step (forces against the moved walls, measured into the boundary).
pub fn advance(sim: &mut Simulation, dt: f64) {
    let time = sim.solver.time();
    sim.controller.control(&mut sim.boundary, dt, time);
    sim.boundary.advance(dt);
    sim.solver.step(dt, &mut sim.boundary);
}

/// Tracks the peak and decides when to stop.
#[derive(Debug, Clone, Default)]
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
    let t_start = Instant::now();
    let scene = &loaded.scene;
    let dir = scene.output_dir(opts.out.as_deref());
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let wr = |name: &str, bytes: &[u8]| -> Result<(), String> {
        let p = dir.join(name);
        write_atomic(&p, bytes).map_err(|e| format!("{}: {e}", p.display()))
    };
    wr("scene.ron", scene.to_ron().as_bytes())?;

    let mut sim = prepare(loaded)?;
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
    let stop_cfg = scene.stop.clone();
    let every = scene.output.curve_every;
    let mut snap = Snapshots::new(&dir, scene, sim.solver.as_ref())?;
    let progress = Progress::new(opts.progress, &stop_cfg);
    let t_loop = Instant::now();
    let mut last_flush = Instant::now();
    let reason = loop {
        let dt = sim.solver.stable_dt();
        advance(&mut sim, dt);
        let steps = sim.solver.steps();
        let (stress, strain) = sim.controller.axial(&sim.boundary);
        let phase = sim.controller.phase();
        // The stall is checked after the general rules, so a non-finite state or the step
        // and time limits keep their own stop reasons.
        let r = stop_state
            .check(&stop_cfg, phase, stress, strain, steps, sim.solver.time())
            .or_else(|| {
                sim.controller
                    .stalled()
                    .then_some(StopReason::StageNotReached)
            });
        if steps % every == 0 || r.is_some() {
            curve.push(record_row(&sim));
        }
        snap.maybe(&sim, steps, r.is_some())?;
        if steps % 256 == 0 || r.is_some() {
            let c = CrackCounts::of(sim.solver.cracks());
            progress.update(steps, sim.solver.time(), strain, stress, c.total());
            if last_flush.elapsed().as_secs_f64() > 20.0 {
                wr("curve.csv", &curve_csv(&curve))?;
                last_flush = Instant::now();
            }
        }
        if let Some(r) = r {
            break r;
        }
    };
    let loop_s = t_loop.elapsed().as_secs_f64();
    progress.finish();

    wr("curve.csv", &curve_csv(&curve))?;
    if scene.output.cracks {
        wr("cracks.csv", &cracks_csv(sim.solver.cracks()))?;
    }
    snap.finish(&sim)?;
    let steps = sim.solver.steps();
    let stats = sim.solver.stats();
    let (final_stress, final_strain) = sim.controller.axial(&sim.boundary);
    let per_step_s = loop_s / steps.max(1) as f64;
    let links = if stats0.bonds_initial > 0 {
        stats0.bonds_initial
    } else {
        stats0.neighbour_pairs.max(1)
    };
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
        dt,
        steps,
        time: sim.solver.time(),
        stop: reason,
        peak_stress: stop_state.peak,
        peak_strain: stop_state.peak_strain,
        final_stress,
        final_strain,
        cracks: CrackCounts::of(sim.solver.cracks()),
        performance: Performance {
            wall_s: t_start.elapsed().as_secs_f64(),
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
        },
    };
    let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    wr("summary.json", json.as_bytes())?;
    if scene.output.plots {
        if let Err(e) = saxum_analysis::report::report(&dir) {
            eprintln!("warning: report for {} failed: {e}", dir.display());
        }
    }
    if opts.verbose {
        print_end_report(&summary, sim.solver.timers(), &dir);
    }
    Ok(RunResult {
        dir,
        summary,
        curve,
    })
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
/// the end. Each frame carries, besides the solver state, the deviatoric and volumetric strain
/// from the reference configuration and the incremental deviatoric strain since the previous
/// frame (weighted least squares over neighbours, `saxum_analysis::strain`).
pub struct Snapshots {
    every: Option<u64>,
    strain_every: Option<u64>,
    writer: saxum_analysis::vtu::SnapshotWriter,
    prev_pos: Vec<saxum_core::Vec3>,
    strain_opts: saxum_analysis::strain::StrainOptions,
}

impl Snapshots {
    fn new(dir: &Path, scene: &crate::scene::Scene, s: &dyn Solver) -> Result<Self, String> {
        Ok(Snapshots {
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

    fn write(&mut self, sim: &Simulation) -> Result<(), String> {
        let (mut frame, bonds) = frames_of(sim);
        let cum = saxum_analysis::strain::displacement_gradient(
            &original_order(sim, &sim.solver.particles().pos0),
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

    fn finish(&mut self, sim: &Simulation) -> Result<(), String> {
        if self.enabled() {
            self.write(sim)?;
        }
        Ok(())
    }
}

fn original_order<T: Copy>(sim: &Simulation, internal: &[T]) -> Vec<T> {
    let mut out = Vec::new();
    sim.solver.particles().to_id_order(internal, &mut out);
    out
}

/// Builds the particle and bond frames of the current state: particles in original id order,
/// stress in rock convention (compression positive), bonds between original ids.
pub fn frames_of(
    sim: &Simulation,
) -> (
    saxum_analysis::vtu::ParticleFrame,
    saxum_analysis::vtu::BondFrame,
) {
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
