//! Effects written once for every method, on the common [`BodyState`](crate::effect::BodyState):
//!
//! * [`Gravity`] — body force `F += m·g` (stage `Force`);
//! * [`ViscousDamping`] — mass-proportional viscous damping `F ← F − c·m·v` (and
//!   `T ← T − c·I·ω` when rotation is allocated), `c = 2·ratio·ω_ref` (stage `PostForce`).
//!
//! Each file holds one effect: its scene parameters (a serde type, the scene entry) and its
//! run-time [`Effect`](crate::Effect). Energy sums run over fixed particle chunks
//! ([`chunked`]) summed in chunk order, so the account does not depend on the thread count.

pub mod gravity;
mod viscous;

pub use gravity::Gravity;
pub use viscous::ViscousDamping;

use crate::Vec3;
use rayon::prelude::*;

/// Particle chunk of the fixed-order reductions.
pub const CHUNK: usize = 1024;

/// Runs `body(first index, chunk)` over fixed chunks of `out` in parallel and sums the returned
/// energies in chunk order (`partial`: reused buffer of per-chunk sums).
pub fn chunked<F>(partial: &mut Vec<f64>, out: &mut [Vec3], body: F) -> f64
where
    F: Fn(usize, &mut [Vec3]) -> f64 + Sync,
{
    let nchunk = out.len().div_ceil(CHUNK);
    if partial.len() != nchunk {
        partial.resize(nchunk, 0.0);
    }
    out.par_chunks_mut(CHUNK)
        .zip(partial.par_iter_mut())
        .enumerate()
        .for_each(|(c, (chunk, e))| *e = body(c * CHUNK, chunk));
    partial.iter().sum()
}
