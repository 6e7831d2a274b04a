//! Save and restore of the GPD state for checkpoints ([`Solver::save_state`]).
//!
//! The whole [`GpdSolver`] is serialised (serde derive) except its `#[serde(skip)]` fields,
//! which a solver built from the same scene already holds: the effects and their list, the
//! pair options, the strength criterion, the residual's refresh tolerance and the timers. Everything
//! that decides the next steps is included, bit for bit: particles, per-particle properties
//! and material state (damage, stresses, stretches), the Verlet list with the positions of its
//! last build, the pair rows of the support and the kernel-gradient cache with its reference
//! positions and epoch, the wall images, their candidates and key, the crack log, time and
//! step count.

use super::GpdSolver;
use saxum_core::checkpoint::{decode, encode, StateTag};
use saxum_core::Solver;

impl GpdSolver {
    fn state_tag(&self) -> StateTag {
        StateTag {
            method: self.method().to_string(),
            particles: self.st.particles.len() as u64,
            layout: 0,
        }
    }

    /// The serialised state (see the module docs).
    pub(super) fn save(&self) -> Result<Vec<u8>, String> {
        encode(&self.state_tag(), self)
    }

    /// Replaces the evolving state by `bytes` from [`save`](Self::save) of a solver of the
    /// same scene, keeping this solver's effects, options, criterion and timers.
    pub(super) fn restore(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut s: GpdSolver = decode(&self.state_tag(), bytes)?;
        s.effects = std::mem::take(&mut self.effects);
        s.active = std::mem::take(&mut self.active);
        s.opts = self.opts;
        s.crit = self.crit.take();
        s.timers = std::mem::take(&mut self.timers);
        if let (Some(r), Some(mine)) = (s.q0.as_mut(), self.q0.as_ref()) {
            r.tol = mine.tol;
        }
        *self = s;
        Ok(())
    }
}
