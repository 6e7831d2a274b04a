//! The new-contact list.
//!
//! ## Double-counting rule for broken bonds
//! A bond record is never removed: after breaking it stays in the bond range as a frictional,
//! compression-only interaction (erased and created anew as a contact as in [`crate::law`]).
//! The new-contact list (a [`VerletList`] with `Cutoff::RadiusSum(1.0)` and a skin) therefore
//! **excludes every pair that has a bond record**, intact or broken, so no pair is ever
//! counted twice. Contact shear forces survive a list rebuild by merging the old and new
//! sorted pair lists.
//!
//! [`VerletList`]: saxum_core::neighbor::VerletList

use super::DemSolver;
use crate::bonds::Bonds;
use crate::incidence::Csr;
use crate::law::{Inter, Par, CONTACT, OPEN};
use saxum_core::Vec3;

impl DemSolver {
    /// Updates the new-contact list (rebuilt only past half the Verlet skin), as the step does
    /// before the force stage. Public for verification tests that move particles by hand.
    pub fn update_neighbours(&mut self) {
        self.update_contacts(false);
    }

    /// Updates the Verlet list and, when it was rebuilt (or `force`), the contact records and
    /// their per-particle lists. Allocation happens only here.
    pub(super) fn update_contacts(&mut self, force: bool) {
        let p = &self.state.particles;
        let rebuilt = self.verlet.update(&p.pos, &p.radius);
        if !(rebuilt || force) {
            return;
        }
        self.rebuilds += 1;
        let old: Vec<Inter> = (0..self.conts.len()).map(|k| self.conts.get(k)).collect();
        let mut list: Vec<Inter> = Vec::with_capacity(old.len());
        let mut oi = 0usize;
        for i in 0..p.len() {
            let partners =
                &self.bond_nbr[self.bond_start[i] as usize..self.bond_start[i + 1] as usize];
            for &j in self.verlet.neighbours(i) {
                if partners.binary_search(&j).is_ok() {
                    continue; // pair has a bond record (intact or broken): never a contact too
                }
                let key = (i as u32, j);
                while oi < old.len() && (old[oi].a, old[oi].b) < key {
                    oi += 1;
                }
                if oi < old.len() && (old[oi].a, old[oi].b) == key {
                    list.push(old[oi]);
                } else {
                    // Created (D_eq set) at its first touching step (crate::law).
                    let d = p.pos[j as usize] - p.pos[i];
                    list.push(Inter {
                        a: i as u32,
                        b: j,
                        d_eq: OPEN,
                        fs: Vec3::zeros(),
                        nrm: d / d.norm(),
                        state: CONTACT,
                        tan: self.law.tan_res,
                    });
                }
            }
        }
        let law = self.law;
        let cpar: Vec<Par> = list
            .iter()
            .map(|it| law.par(p.radius[it.a as usize], p.radius[it.b as usize]))
            .collect();
        // The per-particle lists of the contacts (pushed in ascending `a`).
        let n = p.len();
        self.cont_csr = Csr::of(n, list.iter().map(|it| (it.a, it.b)));
        // The slip of the contacts being replaced stays in the account.
        self.contact_slip += self.conts.dissipation().0;
        self.conts = Bonds::contacts(&list, &cpar, n);
        self.wall_stale = true;
    }
}
