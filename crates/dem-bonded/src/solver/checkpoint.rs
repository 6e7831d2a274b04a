//! Save and restore of the DEM state for checkpoints ([`Solver::save_state`]).
//!
//! The whole [`DemSolver`] is serialised (serde derive) except its `#[serde(skip)]` fields,
//! which a solver built from the same scene already holds: the effects and the local damper
//! (parameters and scratch buffers only; their energy account is `DemState::damped`), the list
//! of active effects, and the timers. Everything that decides the next steps is included,
//! bit for bit: particles in their sorted slots, the bond and contact blocks with their shear
//! forces and states, the incidence lists, the Verlet list with the positions of its last
//! build (so the next rebuild happens at the same step and lists the same neighbours in the
//! same order), the wall candidates and their reference positions, the cached stable step,
//! the crack log, time and step count.

use super::DemSolver;
use crate::bonds::W;
use saxum_core::checkpoint::{decode, encode, StateTag};
use saxum_core::Solver;

impl DemSolver {
    fn state_tag(&self) -> StateTag {
        StateTag {
            method: self.method().to_string(),
            particles: self.state.particles.len() as u64,
            layout: W as u32,
        }
    }

    /// The serialised state (see the module docs).
    pub(super) fn save(&self) -> Result<Vec<u8>, String> {
        encode(&self.state_tag(), self)
    }

    /// Replaces the evolving state by `bytes` from [`save`](Self::save) of a solver of the
    /// same scene, keeping this solver's effects and timers.
    pub(super) fn restore(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut s: DemSolver = decode(&self.state_tag(), bytes)?;
        s.effects = std::mem::take(&mut self.effects);
        s.local_damping = self.local_damping.take();
        s.active = std::mem::take(&mut self.active);
        s.timers = std::mem::take(&mut self.timers);
        *self = s;
        Ok(())
    }
}
