//! What a run will cost, from a short burst of its real steps: the step time at the current
//! thread count, the steps to the stop rule, and the memory the prepared simulation holds
//! (`saxum info`; the resources `saxum sweep --emit-slurm` asks for).

use crate::run::{advance, Simulation};
use crate::scene::{LoadingConfig as L, Rate, Scene};
use std::time::Instant;

/// Steps of the timed burst.
pub const BURST: usize = 50;

/// A run's estimated cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostEstimate {
    /// Particles.
    pub particles: usize,
    /// Wall time of one step (s), at [`CostEstimate::threads`] threads.
    pub step_s: f64,
    /// rayon threads the burst ran on.
    pub threads: usize,
    /// Steps to the strain limit at the loading rate (capped by `stop.max_steps`); None when
    /// the loading has no rate or the stop rule no strain limit (then up to `max_steps`).
    pub steps: Option<u64>,
    /// `stop.max_steps`.
    pub max_steps: u64,
    /// Resident memory of this process after the burst (bytes; Linux `VmRSS`).
    pub resident_bytes: Option<u64>,
}

impl CostEstimate {
    /// Steps the run is expected to take (the strain estimate, else `max_steps`).
    pub fn expected_steps(&self) -> u64 {
        self.steps.unwrap_or(self.max_steps)
    }

    /// Loop time of the expected steps (s).
    pub fn loop_s(&self) -> f64 {
        self.expected_steps() as f64 * self.step_s
    }
}

/// Runs [`BURST`] real steps of `sim` (it advances) and estimates the whole run's cost.
pub fn measure(sim: &mut Simulation, scene: &Scene) -> CostEstimate {
    let t1 = Instant::now();
    for _ in 0..BURST {
        let dt = sim.solver.stable_dt();
        advance(sim, dt);
    }
    let step_s = t1.elapsed().as_secs_f64() / BURST as f64;
    CostEstimate {
        particles: sim.solver.particles().len(),
        step_s,
        threads: rayon::current_num_threads(),
        steps: estimate_steps(scene, sim.solver.stable_dt(), sim),
        max_steps: scene.stop.max_steps,
        resident_bytes: resident_bytes(),
    }
}

/// Steps to reach `stop.max_strain` at the loading rate (capped by `max_steps`).
pub fn estimate_steps(s: &Scene, dt: f64, sim: &Simulation) -> Option<u64> {
    let max_strain = s.stop.max_strain?;
    let (lo, hi) = (sim.specimen.bbox_min, sim.specimen.bbox_max);
    let (rate, axis) = match &s.loading {
        L::Uniaxial { rate, axis, .. } | L::Triaxial { rate, axis, .. } => (*rate, axis.index()),
        L::TrueTriaxial { rate, axis1, .. } => (*rate, axis1.index()),
        L::DirectTension { rate, axis, .. } => (*rate, axis.index()),
        L::Brazilian { rate, axis, .. } => (*rate, axis.index()),
        _ => return None,
    };
    let len = hi[axis] - lo[axis];
    let strain_rate = match rate {
        Rate::Velocity(v) => 2.0 * v / len,
        Rate::StrainRate(e) => e,
    };
    let n = (max_strain / strain_rate / dt).ceil() as u64;
    Some(n.min(s.stop.max_steps))
}

/// Resident set size of this process (bytes), from `VmRSS` in /proc/self/status.
pub fn resident_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Particle count factor of the pilot run of [`pilot`].
pub const PILOT_FACTOR: usize = 8;

/// The pilot run of a scene ([`pilot`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Pilot {
    /// Particles of the pilot specimen.
    pub particles: usize,
    /// Steps the pilot ran.
    pub steps: u64,
    /// Simulated time at its stop (s).
    pub time: f64,
    /// Why it stopped.
    pub stop: crate::run::StopReason,
    /// Its wall time (s).
    pub wall_s: f64,
}

impl Pilot {
    /// Steps of the full run at time step `dt`: the pilot's simulated time over `dt`, capped
    /// by `max_steps`.
    pub fn steps_at(&self, dt: f64, max_steps: u64) -> u64 {
        ((self.time / dt).ceil() as u64).min(max_steps)
    }
}

/// Runs the scene once on a specimen of about 1/[`PILOT_FACTOR`] of its particles (a
/// `Lattice` at twice the spacing, a `Packing` of count/8 spheres, at least 125) to its own
/// stop rule, without snapshots, strain maps or figures, in a temporary folder that is
/// removed after. The loading is strain-rate or velocity controlled and its stages are
/// timed (servo ramps, axial ramp), so the simulated time to the stop does not depend on the
/// resolution to first order: the full run takes about that time over its own dt. An
/// `Import` specimen has no smaller version (error).
pub fn pilot(loaded: &crate::scene::LoadedScene) -> Result<Pilot, String> {
    use saxum_core::specimen::SpecimenConfig as S;
    let mut small = loaded.clone();
    let s = &mut small.scene;
    match &mut s.specimen {
        S::Lattice { spacing, .. } => *spacing *= 2.0,
        S::Packing { count, .. } => *count = (*count / PILOT_FACTOR).max(125),
        S::Import { path } => {
            return Err(format!(
                "specimen: an Import ({path}) has no smaller version for a pilot run"
            ))
        }
    }
    crate::scene::results_only(s);
    let dir = std::env::temp_dir().join(format!("saxum-pilot-{}", std::process::id()));
    let opts = crate::run::RunOptions {
        out: Some(dir.clone()),
        overwrite: true,
        ..Default::default()
    };
    let t0 = Instant::now();
    let result = crate::run::run_scene(&small, &opts);
    let wall_s = t0.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    let r = result.map_err(|e| format!("pilot run: {e}"))?;
    Ok(Pilot {
        particles: r.summary.particles,
        steps: r.summary.steps,
        time: r.summary.time,
        stop: r.summary.stop,
        wall_s,
    })
}
