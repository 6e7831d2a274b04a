//! Crack events: the record that both methods emit when a bond breaks or a particle
//! pair is fully damaged.
//!
//! Mode I (tensile) and mode II (shear) follow seed 001: a bond breaks in tension when
//! `F_n ≥ t·A_int` and in shear when `|F_s| ≥ c·A_int + F_n tan φ`. Continuum damage events are
//! tagged by the branch of the damage law that fired (tensile or shear/compressive).

use serde::{Deserialize, Serialize};

/// Failure mode of a crack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Hash)]
pub enum CrackMode {
    /// Mode I: tensile rupture.
    Tensile,
    /// Mode II: shear rupture.
    Shear,
}

/// One crack event. Ids are original particle ids (not internal slots).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CrackEvent {
    /// Step at which the crack formed.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Location (m): the contact point of the bond, or the midpoint of the pair.
    pub pos: [f64; 3],
    /// Tensile or shear.
    pub mode: CrackMode,
    /// Unit normal of the crack plane (the bond direction).
    pub normal: [f64; 3],
    /// Crack area (m²): A_int of the bond, or the pair's share of a particle face.
    pub area: f64,
    /// Original ids of the two particles.
    pub ids: [u32; 2],
}

/// Counts of cracks by mode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CrackCounts {
    /// Mode I count.
    pub tensile: u64,
    /// Mode II count.
    pub shear: u64,
}

impl CrackCounts {
    /// Counts the events of a slice.
    pub fn of(events: &[CrackEvent]) -> Self {
        let mut c = CrackCounts::default();
        for e in events {
            c.add(e.mode);
        }
        c
    }
    /// Adds one event of `mode`.
    pub fn add(&mut self, mode: CrackMode) {
        match mode {
            CrackMode::Tensile => self.tensile += 1,
            CrackMode::Shear => self.shear += 1,
        }
    }
    /// Total.
    pub fn total(&self) -> u64 {
        self.tensile + self.shear
    }
}
