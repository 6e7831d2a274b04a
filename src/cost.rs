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
