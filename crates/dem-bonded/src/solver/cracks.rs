//! Crack events: each bond that broke in the last kernel pass (state `JUST_TENSILE` or
//! `JUST_SHEAR`) is settled to its broken state and recorded as a [`CrackEvent`] at its
//! contact point (lever arm `l_a` from the first sphere), with its mode, normal, area `A_int`
//! and the ids of its two particles.

use super::DemSolver;
use crate::law::{Law, JUST_TENSILE};
use saxum_core::{CrackEvent, CrackMode};

impl DemSolver {
    /// Settles the bonds that broke in the kernel pass of the step ending at `time + dt` and
    /// records their crack events (see the module docs).
    pub(super) fn record_cracks(&mut self, dt: f64) {
        let p = &self.state.particles;
        for k in 0..self.bonds.len() {
            let mode = match self.bonds.settle(k) {
                Some(JUST_TENSILE) => CrackMode::Tensile,
                Some(_) => CrackMode::Shear,
                None => continue,
            };
            self.intact -= 1;
            let (a, b) = self.bonds.pair(k);
            let d = p.pos[b] - p.pos[a];
            let dist = d.norm();
            let n = d / dist;
            let la = 0.5 * (dist + p.radius[a] - p.radius[b]);
            let c = p.pos[a] + n * la;
            self.cracks.push(CrackEvent {
                step: self.steps + 1,
                time: self.time + dt,
                pos: [c.x, c.y, c.z],
                mode,
                normal: [n.x, n.y, n.z],
                area: Law::area(p.radius[a], p.radius[b]),
                ids: [p.id[a], p.id[b]],
            });
        }
    }
}
