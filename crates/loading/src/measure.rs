//! Measurement: wall separations, areas, stresses and strains of the three axes from the walls
//! and grips, the curve-row fields, the homogeneous strain fitted to the particle
//! displacements for axes without walls, and the axial values in the sense of the test.

use crate::controller::others;
use crate::Controller;
use saxum_core::particles::flags;
use saxum_core::record::CurveRow;
use saxum_core::{Boundary, Grip, ParticleSet, Side, Wall};
use std::f64::consts::PI;

/// Buffers of [`Controller::measure_particles`].
#[derive(Debug, Clone, Default)]
pub(crate) struct FitScratch {
    members: Vec<usize>,
    keep: Vec<bool>,
    resid: Vec<f64>,
    sorted: Vec<f64>,
}

/// Column of a wall in the curve row's `wall_pos` and `wall_force`: 2·axis + (0 low, 1 high).
pub(crate) fn col(w: &Wall) -> usize {
    2 * w.axis
        + match w.side {
            Side::Low => 0,
            Side::High => 1,
        }
}

impl Controller {
    /// Distance between the specimen faces on axis `k`: the wall separation plus the walls'
    /// contact penetrations (see `Wall::penetration`), m; `None` unless the axis has both
    /// walls.
    pub(crate) fn separation(b: &Boundary, k: usize) -> Option<f64> {
        match (b.wall(k, Side::Low), b.wall(k, Side::High)) {
            (Some(lo), Some(hi)) => Some(hi.pos - lo.pos + lo.penetration + hi.penetration),
            _ => None,
        }
    }

    /// Current cross-section normal to coordinate axis `k` (m²): product of the current wall
    /// separations of the two other axes, initial extents where an axis has no walls.
    pub fn area(&self, b: &Boundary, k: usize) -> f64 {
        others(k)
            .iter()
            .map(|&j| Self::separation(b, j).unwrap_or(self.l0[j]))
            .product()
    }

    /// Mean compressive normal load of the two walls of axis `k` (N), if present.
    pub(crate) fn pair_load(b: &Boundary, k: usize) -> Option<f64> {
        match (b.wall(k, Side::Low), b.wall(k, Side::High)) {
            (Some(lo), Some(hi)) => Some(0.5 * (lo.normal_load() + hi.normal_load())),
            _ => None,
        }
    }

    /// Compressive stress on coordinate axis `k` (Pa): walls, grips or 0 for a free surface.
    pub(crate) fn stress_on(&self, b: &Boundary, k: usize) -> f64 {
        if let Some(f) = Self::pair_load(b, k) {
            return f / self.area(b, k);
        }
        if self.kind.grips_ends() && k == self.axes[0] && b.grips.len() >= 2 {
            let (lo, hi) = self.grip_pair(b);
            return 0.5 * (hi.force[k] - lo.force[k]) / self.area(b, k);
        }
        0.0
    }

    /// The low and high grips (the first grip stands in for a missing one).
    pub(crate) fn grip_pair<'a>(&self, b: &'a Boundary) -> (&'a Grip, &'a Grip) {
        let find = |f: u8| b.grips.iter().find(|g| g.flag == f).unwrap_or(&b.grips[0]);
        (find(flags::GRIP_LOW), find(flags::GRIP_HIGH))
    }

    /// Shortening-positive strain of coordinate axis `k` (NaN when not measured by the boundary).
    pub(crate) fn strain_on(&self, b: &Boundary, k: usize) -> f64 {
        if let Some(l) = Self::separation(b, k) {
            return (self.l0[k] - l) / self.l0[k];
        }
        if self.kind.grips_ends() && k == self.axes[0] && b.grips.len() >= 2 {
            let (lo, hi) = self.grip_pair(b);
            return -(hi.displacement[k] - lo.displacement[k]) / self.gauge;
        }
        f64::NAN
    }

    /// Fills the loading part of a curve row (eps, eps_v, sig, wall_pos, wall_force, area,
    /// axes, phase) from the boundary after the step. Strains of axes without walls are NaN
    /// (and so is eps_v) until [`measure_particles`](Self::measure_particles) fills them.
    pub fn measure(&self, b: &Boundary, row: &mut CurveRow) {
        row.wall_pos = [f64::NAN; 6];
        row.wall_force = [f64::NAN; 6];
        for w in &b.walls {
            row.wall_pos[col(w)] = w.pos;
            row.wall_force[col(w)] = w.normal_load();
        }
        for (i, &k) in self.axes.iter().enumerate() {
            row.eps[i] = self.strain_on(b, k);
            row.sig[i] = self.stress_on(b, k);
            row.area[i] = self.area(b, k);
        }
        row.eps_v = row.eps.iter().sum();
        row.axes = self.axes;
        row.phase = self.phase();
    }

    /// Fills the strains that the boundary cannot measure (NaN after [`measure`](Self::measure):
    /// axes without walls, e.g. the lateral strains of uniaxial, Brazilian and direct tension
    /// tests) with the homogeneous strain fitted to the particle displacements: for axis k,
    /// ε_k = −slope of the least-squares line u_k(x0_k) over the particles that are neither
    /// gripped nor boundary particles (shortening positive). Recomputes eps_v.
    ///
    /// The fit is robust, like a lab extensometer that ignores a spalled grain: after a first
    /// fit, particles whose residual exceeds 5 × the median absolute residual (particles
    /// ejected from the surface when their last bonds break) are dropped and the line is
    /// refitted, twice.
    pub fn measure_particles(&self, p: &ParticleSet, row: &mut CurveRow) {
        let skip = flags::GRIP_LOW | flags::GRIP_HIGH | flags::BOUNDARY;
        let mut scratch = self.fit_scratch.borrow_mut();
        let FitScratch {
            members,
            keep,
            resid,
            sorted,
        } = &mut *scratch;
        members.clear();
        members.extend((0..p.len()).filter(|&j| p.flags.get(j).is_none_or(|f| f & skip == 0)));
        for (i, &k) in self.axes.iter().enumerate() {
            if !row.eps[i].is_nan() {
                continue;
            }
            keep.clear();
            keep.resize(members.len(), true);
            let mut slope = f64::NAN;
            for pass in 0..3 {
                let (mut n, mut sx, mut su, mut sxx, mut sxu) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
                for (m, &j) in members.iter().enumerate() {
                    if !keep[m] {
                        continue;
                    }
                    let x = p.pos0[j][k];
                    let u = p.pos[j][k] - x;
                    n += 1.0;
                    sx += x;
                    su += u;
                    sxx += x * x;
                    sxu += x * u;
                }
                let var = sxx - sx * sx / n.max(1.0);
                if n < 2.0 || var <= 0.0 {
                    break;
                }
                slope = (sxu - sx * su / n) / var;
                let icpt = (su - slope * sx) / n;
                if pass == 2 {
                    break;
                }
                resid.clear();
                resid.extend(members.iter().map(|&j| {
                    let x = p.pos0[j][k];
                    (p.pos[j][k] - x - (icpt + slope * x)).abs()
                }));
                sorted.clone_from(resid);
                let mid = sorted.len() / 2;
                let med = *sorted.select_nth_unstable_by(mid, f64::total_cmp).1;
                let lim = 5.0 * med;
                if lim <= 0.0 {
                    break;
                }
                for (m, r) in resid.iter().enumerate() {
                    keep[m] = *r <= lim;
                }
            }
            if slope.is_finite() {
                row.eps[i] = -slope;
            }
        }
        row.eps_v = row.eps.iter().sum();
    }

    /// Axial stress and strain in the sense of the test, for the stop rule and progress bar:
    /// `(σ1, ε1)` (compression and shortening positive) for compression tests, `(−σ1, −ε1)`
    /// (tensile stress and extension positive) for direct tension. Pa and dimensionless. The
    /// curve row itself always stays compression positive.
    pub fn axial(&self, b: &Boundary) -> (f64, f64) {
        let a = self.axes[0];
        let s = self.loading_sense();
        let e = self.strain_on(b, a);
        (
            s * self.stress_on(b, a),
            if e.is_nan() { 0.0 } else { s * e },
        )
    }

    /// Brazilian test: indirect tensile stress at the disc centre 2P/(π·D·t) (Pa, tension
    /// positive), P the mean platen load, D the initial extent along the loading axis, t the
    /// initial extent along the disc axis. None for other tests.
    pub fn splitting_tensile_stress(&self, b: &Boundary) -> Option<f64> {
        let disc_axis = self.kind.disc_axis()?;
        let a = self.axes[0];
        let p = Self::pair_load(b, a)?;
        Some(2.0 * p / (PI * self.l0[a] * self.l0[disc_axis]))
    }
}
