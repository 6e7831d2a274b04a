//! Strain localization: concentration index, onset, band planes and failure mode.
//!
//! Every function takes a plain per-particle scalar field (`&[f64]`, NaN = no value), so the
//! same analysis runs on the incremental deviatoric strain of a DEM run ([`crate::strain`]) and
//! on the GPD damage field.
//!
//! ## Concentration index
//! [`concentration_index`]: the share of the field's sum carried by the top 10 % of particles
//! (NaN skipped, negative values clipped to 0). A uniform field gives 0.10, a field carried by
//! a thin band tends to 1. Seed 001 computes incremental strain fields every 10,000 iterations
//! and reads the onset of localization from them (87.2 % and 88.46 % of peak); the index makes
//! that reading quantitative.
//!
//! ## Onset rule ([`localization_onset`])
//! Baseline = mean of the index over the first `baseline_frames` (3) pre-peak frames, spread =
//! their standard deviation. Threshold = baseline + max(k·spread, min_rise) with k = 3 and
//! min_rise = 0.05 (index units). The onset is the first pre-peak frame after the baseline
//! frames whose index exceeds the threshold and stays above it in the next frame (when there is
//! one; persistence guards against a single noisy frame). Onset stress = the loading stress of
//! that frame (end of its increment) in % of peak.
//!
//! ## Bands ([`fit_bands`])
//! The high-strain particles are the top 10 % of the field; when the field's maximum is held
//! by more than that (a saturated damage field, D = 1 in more than 10 % of the particles),
//! all particles at the maximum, rather than a subset chosen by particle order. Bands are extracted one by one by
//! a deterministic RANSAC on planes (inlier = distance to the plane ≤ half width `w`, default
//! 4 % of the largest specimen extent; the report uses the strain neighbour radius), each
//! refined by total least squares (PCA: the normal is the eigenvector of the smallest
//! variance of the inliers; three refit passes). A candidate band is accepted when it holds at
//! least 20 % of the high-strain particles and its density contrast — its share of the
//! high-strain particles divided by the share of *all* particles inside the same slab — is at
//! least 2 (so a diffuse field yields no band). Its inliers are removed and the search repeats
//! (at most 4 bands). The number of bands is the number accepted.
//!
//! For each band: angle between the band plane and σ1 = asin|n·a| (0° = plane contains σ1),
//! dip of the plane from the plane normal to σ1 = 90° − that angle (the "dip from horizontal"
//! of seed 001 for a vertical σ1), strike = azimuth of the in-plane line normal to σ1, measured
//! in the lateral plane from lateral axis 2 towards axis 3, in [0°, 180°).
//!
//! ## Failure mode ([`classify`], documented rules, after seed 000's four modes)
//! 1. **Cone**: at least 75 % of the high-strain particles lie within 25 % of the specimen
//!    length from either platen, and each end holds at least 30 % of those.
//! 2. No band → **Diffuse**.
//! 3. The dominant (largest) band is sub-parallel to σ1 (angle < 15°) → **Axial splitting**.
//! 4. Two inclined bands (≥ 15°) of opposite dip (horizontal projections of their normals,
//!    oriented along +σ1, more than 120° apart) whose intersection line passes inside the
//!    specimen's bounding box → **Conjugate (X) shear**.
//! 5. Otherwise → **Single shear** (one inclined band, possibly with parallel splays).

use nalgebra::SymmetricEigen;
use saxum_core::Vec3;
use serde::{Deserialize, Serialize};

/// Share of the field's sum carried by the top `top_fraction` of the particles (NaN skipped,
/// negatives clipped to 0). NaN when no positive value exists.
pub fn concentration_index(values: &[f64], top_fraction: f64) -> f64 {
    let mut v: Vec<f64> = values
        .iter()
        .filter(|x| !x.is_nan())
        .map(|x| x.max(0.0))
        .collect();
    let total: f64 = v.iter().sum();
    if v.is_empty() || total.is_nan() || total <= 0.0 {
        return f64::NAN;
    }
    v.sort_unstable_by(|a, b| b.total_cmp(a));
    let k = ((v.len() as f64 * top_fraction).ceil() as usize).clamp(1, v.len());
    v[..k].iter().sum::<f64>() / total
}

/// The index of one incremental frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IndexFrame {
    /// Step at the end of the increment.
    pub step: u64,
    /// Loading stress at the end of the increment (Pa).
    pub stress: f64,
    /// Stress / peak.
    pub frac_of_peak: f64,
    /// True when the frame ends at or before the peak.
    pub pre_peak: bool,
    /// Concentration index of the field.
    pub index: f64,
}

/// Options of the onset rule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OnsetOptions {
    /// Number of first pre-peak frames that form the baseline (3).
    pub baseline_frames: usize,
    /// Multiple of the baseline spread (3).
    pub k: f64,
    /// Smallest rise above the baseline, index units (0.05).
    pub min_rise: f64,
}

impl Default for OnsetOptions {
    fn default() -> Self {
        OnsetOptions {
            baseline_frames: 3,
            k: 3.0,
            min_rise: 0.05,
        }
    }
}

/// Localization onset over a loading history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LocalizationOnset {
    /// The frames.
    pub frames: Vec<IndexFrame>,
    /// Baseline index.
    pub baseline: f64,
    /// Baseline spread (standard deviation).
    pub spread: f64,
    /// Threshold.
    pub threshold: f64,
    /// First localized frame, if any.
    pub onset: Option<IndexFrame>,
    /// The rule, in words.
    pub rule: String,
}

/// Applies the onset rule of the module docs to a series of frames (in loading order).
pub fn localization_onset(frames: &[IndexFrame], opts: &OnsetOptions) -> LocalizationOnset {
    let pre: Vec<&IndexFrame> = frames
        .iter()
        .filter(|f| f.pre_peak && !f.index.is_nan())
        .collect();
    let nb = opts.baseline_frames.max(1).min(pre.len());
    let base: Vec<f64> = pre[..nb].iter().map(|f| f.index).collect();
    let baseline = if nb > 0 {
        base.iter().sum::<f64>() / nb as f64
    } else {
        f64::NAN
    };
    let spread = if nb > 1 {
        (base.iter().map(|x| (x - baseline).powi(2)).sum::<f64>() / (nb - 1) as f64).sqrt()
    } else {
        0.0
    };
    let threshold = baseline + (opts.k * spread).max(opts.min_rise);
    let mut onset = None;
    for k in nb..pre.len() {
        if pre[k].index > threshold && (k + 1 >= pre.len() || pre[k + 1].index > threshold) {
            onset = Some(*pre[k]);
            break;
        }
    }
    LocalizationOnset {
        frames: frames.to_vec(),
        baseline,
        spread,
        threshold,
        onset,
        rule: format!(
            "index = share of the field carried by the top 10% of particles; onset = first \
             pre-peak frame after the {} baseline frames with index > baseline + max({}*spread, \
             {}) that stays above it in the next frame",
            opts.baseline_frames, opts.k, opts.min_rise
        ),
    }
}

/// Options of the band fit and the classifier.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BandOptions {
    /// Share of particles that form the high-strain set (0.1).
    pub top_fraction: f64,
    /// Half width of a band (m); None = 4 % of the largest specimen extent.
    pub half_width: Option<f64>,
    /// Smallest share of the high-strain particles in one band (0.2).
    pub min_band_share: f64,
    /// Smallest density contrast of a band (2).
    pub min_contrast: f64,
    /// Most bands extracted (4).
    pub max_bands: usize,
    /// RANSAC trials per band (400).
    pub trials: usize,
    /// RANSAC seed.
    pub seed: u64,
    /// Bands closer than this to σ1 are sub-parallel, degrees (15).
    pub split_angle_deg: f64,
    /// End zone of the cone rule as a fraction of the length (0.25).
    pub cone_end_fraction: f64,
    /// Share of high-strain particles in the end zones for a cone (0.75).
    pub cone_share: f64,
}

impl Default for BandOptions {
    fn default() -> Self {
        BandOptions {
            top_fraction: 0.1,
            half_width: None,
            min_band_share: 0.2,
            min_contrast: 2.0,
            max_bands: 4,
            trials: 400,
            seed: 0x5a78,
            split_angle_deg: 15.0,
            cone_end_fraction: 0.25,
            cone_share: 0.75,
        }
    }
}

/// One localization band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Band {
    /// Unit normal, oriented so that n·σ1 ≥ 0.
    pub normal: [f64; 3],
    /// Centroid of its particles (m).
    pub centroid: [f64; 3],
    /// Angle between the band plane and σ1 (degrees, 0 = contains σ1).
    pub angle_to_sigma1_deg: f64,
    /// Dip from the plane normal to σ1 (degrees) = 90° − angle to σ1.
    pub dip_deg: f64,
    /// Strike azimuth in the lateral plane from axis 2 towards axis 3 (degrees, [0, 180)).
    pub strike_deg: f64,
    /// High-strain particles in the band.
    pub particles: usize,
    /// Their share of the high-strain set.
    pub share: f64,
    /// Density contrast (share of high-strain set / share of all particles in the slab).
    pub contrast: f64,
    /// Thickness, 2 × RMS distance of its particles to the plane (m).
    pub thickness: f64,
}

/// Failure mode (seed 000's four localization modes, and no localization).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FailureMode {
    /// Band(s) sub-parallel to σ1.
    AxialSplitting,
    /// One inclined band.
    SingleShear,
    /// Two inclined bands of opposite dip crossing (X).
    ConjugateShear,
    /// High strain concentrated at both platens (cones).
    Cone,
    /// No band found.
    Diffuse,
}

impl FailureMode {
    /// Human-readable name.
    pub fn label(&self) -> &'static str {
        match self {
            FailureMode::AxialSplitting => "axial splitting",
            FailureMode::SingleShear => "single shear band",
            FailureMode::ConjugateShear => "conjugate (X) shear",
            FailureMode::Cone => "cone",
            FailureMode::Diffuse => "diffuse (no band)",
        }
    }
}

/// Result of [`fit_bands`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BandAnalysis {
    /// σ1 direction (unit).
    pub sigma1: [f64; 3],
    /// Number of high-strain particles.
    pub high_count: usize,
    /// Smallest field value in the high-strain set.
    pub high_threshold: f64,
    /// Band half width used (m).
    pub half_width: f64,
    /// Bands, largest first.
    pub bands: Vec<Band>,
    /// Share of the high-strain particles within the end zones (cone rule).
    pub end_share: f64,
    /// Share of the end-zone particles at the lower end.
    pub low_end_share: f64,
    /// Classified failure mode.
    pub mode: FailureMode,
    /// Rules, in words.
    pub rules: String,
}

/// Total least-squares plane through points: (centroid, unit normal, variances ascending).
pub fn fit_plane(points: &[Vec3]) -> Option<(Vec3, Vec3, [f64; 3])> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let c = points.iter().fold(Vec3::zeros(), |a, p| a + p) / n;
    let mut m = saxum_core::Mat3::zeros();
    for p in points {
        let d = p - c;
        m += d * d.transpose();
    }
    m /= n;
    let e = SymmetricEigen::new(m);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]));
    let normal = e.eigenvectors.column(idx[0]).into_owned().normalize();
    Some((c, normal, idx.map(|k| e.eigenvalues[k])))
}

fn lateral_basis(a: &Vec3) -> (Vec3, Vec3) {
    // Lateral axis 2: the coordinate axis least aligned with σ1, made orthogonal to it.
    let mut best = 0;
    for k in 1..3 {
        if a[k].abs() < a[best].abs() {
            best = k;
        }
    }
    let mut e = Vec3::zeros();
    e[best] = 1.0;
    let e2 = (e - a * a.dot(&e)).normalize();
    let e3 = a.cross(&e2);
    (e2, e3)
}

struct Rng(u64);
impl Rng {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) % n as u64) as usize
    }
}

fn make_band(c: Vec3, mut n: Vec3, pts: &[Vec3], a: &Vec3, share: f64, contrast: f64) -> Band {
    if n.dot(a) < 0.0 {
        n = -n;
    }
    let (e2, e3) = lateral_basis(a);
    let angle = n.dot(a).abs().min(1.0).asin().to_degrees();
    let s = a.cross(&n);
    let strike = if s.norm() > 1e-12 {
        let az = s.dot(&e3).atan2(s.dot(&e2)).to_degrees();
        az.rem_euclid(180.0)
    } else {
        0.0
    };
    let rms =
        (pts.iter().map(|p| (p - c).dot(&n).powi(2)).sum::<f64>() / pts.len().max(1) as f64).sqrt();
    Band {
        normal: [n.x, n.y, n.z],
        centroid: [c.x, c.y, c.z],
        angle_to_sigma1_deg: angle,
        dip_deg: 90.0 - angle,
        strike_deg: strike,
        particles: pts.len(),
        share,
        contrast,
        thickness: 2.0 * rms,
    }
}

/// Fits localization bands to the high values of a scalar field and classifies the failure
/// mode (rules in the module docs). `sigma1` is the σ1 direction (any length).
pub fn fit_bands(pos: &[Vec3], values: &[f64], sigma1: Vec3, opts: &BandOptions) -> BandAnalysis {
    let a = sigma1.normalize();
    let (lo, hi) = pos.iter().fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(l, h), p| (l.inf(p), h.sup(p)),
    );
    let extent = if pos.is_empty() {
        1.0
    } else {
        (hi - lo).amax()
    };
    let hw = opts.half_width.unwrap_or(0.04 * extent);
    // High set.
    let mut order: Vec<usize> = (0..pos.len().min(values.len()))
        .filter(|&i| !values[i].is_nan())
        .collect();
    order.sort_by(|&x, &y| values[y].total_cmp(&values[x]));
    let mut k = ((order.len() as f64 * opts.top_fraction).ceil() as usize).min(order.len());
    // A saturated field (the maximum, e.g. damage 1, held by more than the top fraction):
    // every particle at the maximum joins the set, which would otherwise be chosen by
    // particle order, i.e. one region of the spatially sorted specimen.
    if k > 0 && values[order[k - 1]] == values[order[0]] {
        let last = values[order[k - 1]];
        while k < order.len() && values[order[k]] == last {
            k += 1;
        }
    }
    let high: Vec<usize> = order[..k]
        .iter()
        .copied()
        .filter(|&i| values[i] > 0.0)
        .collect();
    let high_threshold = high.last().map(|&i| values[i]).unwrap_or(f64::NAN);
    let nh = high.len();

    // Cone rule inputs: positions along σ1.
    let (amin, amax) = pos
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
            let t = p.dot(&a);
            (l.min(t), h.max(t))
        });
    let len = amax - amin;
    let (mut n_lo, mut n_hi) = (0usize, 0usize);
    for &i in &high {
        let t = pos[i].dot(&a);
        if t <= amin + opts.cone_end_fraction * len {
            n_lo += 1;
        } else if t >= amax - opts.cone_end_fraction * len {
            n_hi += 1;
        }
    }
    let end_share = if nh > 0 {
        (n_lo + n_hi) as f64 / nh as f64
    } else {
        0.0
    };
    let low_end_share = if n_lo + n_hi > 0 {
        n_lo as f64 / (n_lo + n_hi) as f64
    } else {
        0.0
    };

    // Sequential RANSAC + TLS.
    let mut rest: Vec<Vec3> = high.iter().map(|&i| pos[i]).collect();
    let mut bands = Vec::new();
    let mut rng = Rng(opts.seed ^ 0x9e3779b97f4a7c15);
    let n_all = pos.len().max(1) as f64;
    while bands.len() < opts.max_bands && rest.len() >= 10 {
        let mut best: Option<(usize, Vec3, Vec3)> = None;
        for _ in 0..opts.trials {
            let (i, j, l) = (
                rng.below(rest.len()),
                rng.below(rest.len()),
                rng.below(rest.len()),
            );
            let n = (rest[j] - rest[i]).cross(&(rest[l] - rest[i]));
            if n.norm() < 1e-12 * extent * extent {
                continue;
            }
            let n = n.normalize();
            let c = rest[i];
            let cnt = rest.iter().filter(|p| (*p - c).dot(&n).abs() <= hw).count();
            if best.as_ref().is_none_or(|b| cnt > b.0) {
                best = Some((cnt, c, n));
            }
        }
        let Some((_, mut c, mut n)) = best else { break };
        for _ in 0..3 {
            let inl: Vec<Vec3> = rest
                .iter()
                .copied()
                .filter(|p| (p - c).dot(&n).abs() <= hw)
                .collect();
            match fit_plane(&inl) {
                Some((c2, n2, _)) => {
                    c = c2;
                    n = n2;
                }
                None => break,
            }
        }
        let inl: Vec<Vec3> = rest
            .iter()
            .copied()
            .filter(|p| (p - c).dot(&n).abs() <= hw)
            .collect();
        let share = inl.len() as f64 / nh.max(1) as f64;
        let slab = pos.iter().filter(|p| (*p - c).dot(&n).abs() <= hw).count() as f64 / n_all;
        let contrast = if slab > 0.0 { share / slab } else { 0.0 };
        if share < opts.min_band_share || contrast < opts.min_contrast || inl.len() < 10 {
            break;
        }
        bands.push(make_band(c, n, &inl, &a, share, contrast));
        rest.retain(|p| (p - c).dot(&n).abs() > hw);
    }
    let mode = classify(&bands, end_share, low_end_share, &a, (lo, hi), opts);
    BandAnalysis {
        sigma1: [a.x, a.y, a.z],
        high_count: nh,
        high_threshold,
        half_width: hw,
        bands,
        end_share,
        low_end_share,
        mode,
        rules: "high set = top 10% of the field (all particles at the maximum when it holds more); bands by sequential RANSAC + total least squares \
                (share >= 20%, density contrast >= 2); cone if >= 75% of the high set lies within \
                25% of the length from the platens (each end >= 30%); axial splitting if the \
                dominant band is < 15 deg from sigma1; conjugate if two inclined bands of \
                opposite dip intersect inside the specimen; else single shear"
            .into(),
    }
}

/// The failure-mode rules of the module docs. `bbox` is the specimen's bounding box.
pub fn classify(
    bands: &[Band],
    end_share: f64,
    low_end_share: f64,
    sigma1: &Vec3,
    bbox: (Vec3, Vec3),
    opts: &BandOptions,
) -> FailureMode {
    let a = sigma1.normalize();
    if end_share >= opts.cone_share && (0.3..=0.7).contains(&low_end_share) {
        return FailureMode::Cone;
    }
    let Some(dom) = bands.first() else {
        return FailureMode::Diffuse;
    };
    if dom.angle_to_sigma1_deg < opts.split_angle_deg {
        return FailureMode::AxialSplitting;
    }
    let inclined: Vec<&Band> = bands
        .iter()
        .filter(|b| b.angle_to_sigma1_deg >= opts.split_angle_deg)
        .collect();
    let v = |x: [f64; 3]| Vec3::new(x[0], x[1], x[2]);
    for (i, b1) in inclined.iter().enumerate() {
        for b2 in &inclined[i + 1..] {
            let (n1, n2) = (v(b1.normal), v(b2.normal));
            let h1 = n1 - a * n1.dot(&a);
            let h2 = n2 - a * n2.dot(&a);
            if h1.norm() < 1e-9 || h2.norm() < 1e-9 {
                continue;
            }
            if h1.normalize().dot(&h2.normalize()) > -0.5 {
                continue;
            }
            // Intersection line: the point closest to the box centre.
            let d = n1.cross(&n2);
            if d.norm() < 1e-9 {
                continue;
            }
            let centre = 0.5 * (bbox.0 + bbox.1);
            let (c1, c2) = (n1.dot(&v(b1.centroid)), n2.dot(&v(b2.centroid)));
            // Solve n1·x = c1, n2·x = c2, d·x = d·centre.
            let m = saxum_core::Mat3::from_rows(&[n1.transpose(), n2.transpose(), d.transpose()]);
            if let Some(mi) = m.try_inverse() {
                let x = mi * Vec3::new(c1, c2, d.dot(&centre));
                let inside = (0..3).all(|k| x[k] >= bbox.0[k] - 1e-9 && x[k] <= bbox.1[k] + 1e-9);
                if inside {
                    return FailureMode::ConjugateShear;
                }
            }
        }
    }
    FailureMode::SingleShear
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strain::tests::cloud;
    use crate::strain::{displacement_gradient, StrainOptions};

    /// Deviatoric strain of a displacement field that jumps by `slip` along `t` across each
    /// plane (point c, normal n): the particles on the positive side move.
    fn jump_field(pos: &[Vec3], planes: &[(Vec3, Vec3, Vec3)], radius: f64) -> Vec<f64> {
        let disp: Vec<Vec3> = pos
            .iter()
            .map(|p| {
                let mut u = Vec3::zeros();
                for (c, n, t) in planes {
                    if (p - c).dot(n) > 0.0 {
                        u += 1e-3 * t;
                    }
                }
                u
            })
            .collect();
        let f = displacement_gradient(pos, &disp, &StrainOptions::with_radius(radius));
        f.deviatoric
    }

    fn angle_between_normals(a: [f64; 3], b: Vec3) -> f64 {
        let a = Vec3::new(a[0], a[1], a[2]);
        a.normalize()
            .dot(&b.normalize())
            .abs()
            .min(1.0)
            .acos()
            .to_degrees()
    }

    #[test]
    fn concentration_index_basics() {
        assert!((concentration_index(&vec![1.0; 100], 0.1) - 0.1).abs() < 1e-12);
        let mut v = vec![0.0; 100];
        v[3] = 5.0;
        assert!((concentration_index(&v, 0.1) - 1.0).abs() < 1e-12);
        assert!(concentration_index(&[f64::NAN, 0.0], 0.1).is_nan());
    }

    #[test]
    fn onset_rule() {
        let frames: Vec<IndexFrame> = (0..10)
            .map(|k| IndexFrame {
                step: k * 10_000,
                stress: k as f64 * 10.0,
                frac_of_peak: k as f64 / 9.0,
                pre_peak: true,
                index: if k < 6 {
                    0.2 + 0.001 * (k % 2) as f64
                } else {
                    0.5
                },
            })
            .collect();
        let o = localization_onset(&frames, &OnsetOptions::default());
        assert_eq!(o.onset.unwrap().step, 60_000);
        // A single spike is not an onset.
        let mut f2 = frames.clone();
        for f in f2.iter_mut().skip(6) {
            f.index = 0.2;
        }
        f2[4].index = 0.9;
        assert!(localization_onset(&f2, &OnsetOptions::default())
            .onset
            .is_none());
    }

    #[test]
    fn slip_band_at_30_degrees() {
        // 1×2×1 specimen, σ1 along y; plane through the centre at 30° to the y axis.
        let (pos, radii) = cloud(8000, [1.0, 2.0, 1.0], 11);
        let r = StrainOptions::for_radii(&radii).radius;
        let th = 30f64.to_radians();
        let t = Vec3::new(th.sin(), th.cos(), 0.0); // in-plane slip direction
        let n = Vec3::new(th.cos(), -th.sin(), 0.0);
        let c = Vec3::new(0.5, 1.0, 0.5);
        let dev = jump_field(&pos, &[(c, n, t)], r);
        let b = fit_bands(
            &pos,
            &dev,
            Vec3::y(),
            &BandOptions {
                half_width: Some(r),
                ..Default::default()
            },
        );
        assert!(!b.bands.is_empty());
        let band = b.bands[0];
        let err = angle_between_normals(band.normal, n);
        assert!(err < 3.0, "orientation error {err}");
        assert!(
            (band.angle_to_sigma1_deg - 30.0).abs() < 3.0,
            "{}",
            band.angle_to_sigma1_deg
        );
        assert_eq!(b.bands.len(), 1, "{:?}", b.bands);
        assert_eq!(b.mode, FailureMode::SingleShear);
        // The plane contains z: strike along the z axis (lateral axis 3 of σ1 = y is z here).
        assert!(
            (band.strike_deg - 90.0).abs() < 5.0 || band.strike_deg.abs() < 5.0,
            "{}",
            band.strike_deg
        );
        // A diffuse field gives no band.
        let noise: Vec<f64> = (0..pos.len()).map(|i| ((i * 7919) % 1000) as f64).collect();
        let d = fit_bands(&pos, &noise, Vec3::y(), &BandOptions::default());
        assert_eq!(d.mode, FailureMode::Diffuse, "{:?}", d.bands);
    }

    #[test]
    fn vertical_split_and_conjugate_pair() {
        let (pos, radii) = cloud(8000, [1.0, 2.0, 1.0], 5);
        let r = StrainOptions::for_radii(&radii).radius;
        let c = Vec3::new(0.5, 1.0, 0.5);
        let opts = BandOptions {
            half_width: Some(r),
            ..Default::default()
        };
        // Opening of a vertical plane x = 0.5.
        let dev = jump_field(&pos, &[(c, Vec3::x(), Vec3::x())], r);
        let b = fit_bands(&pos, &dev, Vec3::y(), &opts);
        assert_eq!(b.mode, FailureMode::AxialSplitting, "{:?}", b.bands);
        assert!(b.bands[0].angle_to_sigma1_deg < 3.0);
        // X pair at ±30° to σ1.
        let th = 30f64.to_radians();
        let p1 = (
            c,
            Vec3::new(th.cos(), -th.sin(), 0.0),
            Vec3::new(th.sin(), th.cos(), 0.0),
        );
        let p2 = (
            c,
            Vec3::new(th.cos(), th.sin(), 0.0),
            Vec3::new(-th.sin(), th.cos(), 0.0),
        );
        let dev = jump_field(&pos, &[p1, p2], r);
        let b = fit_bands(&pos, &dev, Vec3::y(), &opts);
        assert_eq!(b.mode, FailureMode::ConjugateShear, "{:?}", b.bands);
        assert_eq!(b.bands.len(), 2);
        for band in &b.bands {
            assert!(
                (band.angle_to_sigma1_deg - 30.0).abs() < 3.0,
                "{}",
                band.angle_to_sigma1_deg
            );
        }
    }

    /// A saturated field: the maximum held by about 12% of the particles, in a slab; the high set
    /// is the whole slab (not the first 10% of the particles in storage order, which would
    /// be one end of the specimen here), so the slab is found as one band.
    #[test]
    fn saturated_field_uses_every_particle_at_the_maximum() {
        let (mut pos, _) = cloud(6000, [1.0, 2.0, 1.0], 5);
        // Storage order along y, as after a spatial sort.
        pos.sort_by(|a, b| a.y.total_cmp(&b.y));
        let n = Vec3::new(0.0, 0.5, 0.866);
        let val: Vec<f64> = pos
            .iter()
            .map(|p| {
                if (p - Vec3::new(0.5, 1.0, 0.5)).dot(&n).abs() < 0.1 {
                    1.0
                } else {
                    0.2
                }
            })
            .collect();
        let b = fit_bands(&pos, &val, Vec3::y(), &BandOptions::default());
        assert_eq!(b.high_count, val.iter().filter(|&&v| v == 1.0).count());
        assert!(!b.bands.is_empty());
        assert!(
            (b.bands[0].angle_to_sigma1_deg - 30.0).abs() < 5.0,
            "{:?}",
            b.bands
        );
    }

    #[test]
    fn cone_near_both_platens() {
        let (pos, _) = cloud(6000, [1.0, 2.0, 1.0], 3);
        // High values on cone surfaces at each end: apex 0.4 m in from the platen.
        let val: Vec<f64> = pos
            .iter()
            .map(|p| {
                let rad = ((p.x - 0.5).powi(2) + (p.z - 0.5).powi(2)).sqrt();
                let end = p.y.min(2.0 - p.y);
                let on = (end - (0.4 - 0.8 * rad)).abs() < 0.04 && end < 0.4;
                if on {
                    1.0
                } else {
                    0.01
                }
            })
            .collect();
        let b = fit_bands(&pos, &val, Vec3::y(), &BandOptions::default());
        assert_eq!(b.mode, FailureMode::Cone, "end share {}", b.end_share);
    }
}
