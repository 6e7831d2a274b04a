//! Per-stage wall-clock timers, reported at the end of a run.

use std::time::{Duration, Instant};

/// Accumulated wall time per named stage, in first-use order.
#[derive(Debug, Clone, Default)]
pub struct StageTimers {
    entries: Vec<(&'static str, Duration, u64)>,
}

impl StageTimers {
    /// Runs `f` and adds its wall time to `stage`.
    #[inline]
    pub fn time<R>(&mut self, stage: &'static str, f: impl FnOnce() -> R) -> R {
        let t = Instant::now();
        let r = f();
        self.add(stage, t.elapsed());
        r
    }

    /// Adds `d` to `stage`.
    pub fn add(&mut self, stage: &'static str, d: Duration) {
        if let Some(e) = self.entries.iter_mut().find(|e| e.0 == stage) {
            e.1 += d;
            e.2 += 1;
        } else {
            self.entries.push((stage, d, 1));
        }
    }

    /// Merges another set of timers into this one.
    pub fn merge(&mut self, other: &StageTimers) {
        for (s, d, c) in &other.entries {
            self.add(s, *d);
            if let Some(e) = self.entries.iter_mut().find(|e| e.0 == *s) {
                e.2 += c - 1;
            }
        }
    }

    /// (stage, total seconds, calls) per stage.
    pub fn entries(&self) -> impl Iterator<Item = (&'static str, f64, u64)> + '_ {
        self.entries.iter().map(|e| (e.0, e.1.as_secs_f64(), e.2))
    }

    /// Total seconds over all stages.
    pub fn total(&self) -> f64 {
        self.entries.iter().map(|e| e.1.as_secs_f64()).sum()
    }

    /// A plain-text table: stage, seconds, share, calls.
    pub fn report(&self) -> String {
        let total = self.total().max(1e-300);
        let mut s = format!(
            "{:<22}{:>12}{:>8}{:>12}\n",
            "stage", "seconds", "share", "calls"
        );
        for (name, t, c) in self.entries() {
            s += &format!(
                "{:<22}{:>12.3}{:>7.1}%{:>12}\n",
                name,
                t,
                100.0 * t / total,
                c
            );
        }
        s
    }
}
