//! Reading and writing `x y z r` sphere files (one sphere per line, metres),
//! the format exported by Yade (`export.text`) and common LAMMPS scripts.
//!
//! Reading: `#` starts a comment (to the end of the line), blank lines are
//! skipped, fields are separated by whitespace and/or commas, and each data
//! row must hold exactly four finite numbers with a positive radius. The
//! packing is then refused when it cannot be simulated:
//! * fewer than 2 spheres;
//! * a **stray sphere**: one whose centre lies farther than
//!   [`FAR_FACTOR`] × S from the median centre (the per-axis median), where the
//!   robust size S is the largest per-axis median absolute deviation (MAD) of
//!   the centres, and at least the median radius. The median and the MAD
//!   ignore up to half of the spheres, so one sphere at 1e30 m cannot inflate
//!   them; a uniformly filled box or cylinder has every centre within about
//!   4 S of its median centre, so the rule never cuts into a specimen;
//! * **coincident (concentric) spheres**: two centres closer than
//!   [`COINCIDENT`] × the larger radius (a repeated line): their interaction
//!   has no normal;
//! * a **heavy overlap**: `ri + rj − d` above [`MAX_OVERLAP`] × min(ri, rj).
//!   A compacted packing overlaps by a fraction of a percent of a radius; half a
//!   radius means the file is not a packing (clump members, a unit error, two
//!   packings on top of each other), and the contact law would push such a pair
//!   apart violently once its bond breaks. Refused, not warned: such a file
//!   gives no usable result.
//!
//! The pair checks use a k-d tree ([`crate::kdtree::PointIndex`], queries in
//! parallel), after the stray-sphere check has bounded the extent; a file of
//! 100,000 spheres is checked in a few tens of milliseconds. Errors name the
//! file, the 1-based line (both lines for a pair) and the values. Writing goes
//! to a temporary file in the same folder which is then renamed over the target
//! (atomic on POSIX). Numbers are written in Rust's shortest round-trip form,
//! so a written file reads back bit for bit.

use std::io::Write;
use std::path::Path;

use super::{Specimen, SpecimenError, Vec3};
use crate::kdtree::PointIndex;
use rayon::prelude::*;

/// A sphere farther than this many robust sizes from the median centre is a stray sphere.
pub const FAR_FACTOR: f64 = 20.0;
/// Two centres closer than this fraction of the larger radius are the same centre.
pub const COINCIDENT: f64 = 1e-6;
/// Largest accepted pair overlap `ri + rj − d`, as a fraction of the smaller radius.
pub const MAX_OVERLAP: f64 = 0.5;

/// Reads an `x y z r` file into a [`Specimen`] with `shape = None` ([`parse_xyzr`] on its
/// text, errors naming the file's path).
pub fn read_xyzr(path: &Path) -> Result<Specimen, SpecimenError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SpecimenError::Io {
        path: name.clone(),
        source,
    })?;
    parse_xyzr(&text, &name)
}

/// Parses and checks `x y z r` text (the rules of this module) into a [`Specimen`] with
/// `shape = None`; `name` is the file named in errors.
pub fn parse_xyzr(text: &str, name: &str) -> Result<Specimen, SpecimenError> {
    let name = name.to_string();
    let mut centers = Vec::new();
    let mut radii = Vec::new();
    let mut lines = Vec::new();
    for (idx, raw) in text.lines().enumerate() {
        let line = idx + 1;
        let data = raw.split('#').next().unwrap_or("").trim();
        if data.is_empty() {
            continue;
        }
        let fields: Vec<&str> = data
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .collect();
        let parse_err = || SpecimenError::Parse {
            path: name.clone(),
            line,
            found: data.to_string(),
        };
        if fields.len() != 4 {
            return Err(parse_err());
        }
        let mut v = [0.0f64; 4];
        for (k, f) in fields.iter().enumerate() {
            v[k] = f.parse::<f64>().map_err(|_| parse_err())?;
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(SpecimenError::NonFinite {
                path: name.clone(),
                line,
                found: data.to_string(),
            });
        }
        if v[3] <= 0.0 {
            return Err(SpecimenError::NonPositiveRadius {
                path: name.clone(),
                line,
                radius: v[3],
            });
        }
        centers.push(Vec3::new(v[0], v[1], v[2]));
        radii.push(v[3]);
        lines.push(line);
    }
    if centers.is_empty() {
        return Err(SpecimenError::EmptyFile { path: name });
    }
    if centers.len() == 1 {
        return Err(SpecimenError::TooFew {
            path: name,
            line: lines[0],
        });
    }
    check_stray(&name, &centers, &radii, &lines)?;
    check_pairs(&name, &centers, &radii, &lines)?;
    Ok(Specimen::new(centers, radii, None, None))
}

/// Median of `v` (the lower middle element for an even count); reorders `v`.
fn median(v: &mut [f64]) -> f64 {
    let k = (v.len() - 1) / 2;
    *v.select_nth_unstable_by(k, f64::total_cmp).1
}

/// Refuses a sphere farther than [`FAR_FACTOR`] robust sizes from the median centre.
fn check_stray(
    name: &str,
    centers: &[Vec3],
    radii: &[f64],
    lines: &[usize],
) -> Result<(), SpecimenError> {
    let mut med = Vec3::zeros();
    let mut size = median(&mut radii.to_vec());
    let mut col = vec![0.0; centers.len()];
    for k in 0..3 {
        col.iter_mut().zip(centers).for_each(|(x, c)| *x = c[k]);
        med[k] = median(&mut col);
        col.iter_mut()
            .zip(centers)
            .for_each(|(x, c)| *x = (c[k] - med[k]).abs());
        size = size.max(median(&mut col));
    }
    let limit = FAR_FACTOR * size;
    match centers.iter().position(|c| !((c - med).norm() <= limit)) {
        None => Ok(()),
        Some(i) => {
            let c = centers[i];
            Err(SpecimenError::FarAway {
                path: name.to_string(),
                line: lines[i],
                x: c.x,
                y: c.y,
                z: c.z,
                dist: (c - med).norm(),
                mx: med.x,
                my: med.y,
                mz: med.z,
                size,
                factor: FAR_FACTOR,
            })
        }
    }
}

/// Refuses coincident spheres and heavy overlaps; reports the pair of the earliest line
/// (and, for that sphere, the earliest partner).
fn check_pairs(
    name: &str,
    centers: &[Vec3],
    radii: &[f64],
    lines: &[usize],
) -> Result<(), SpecimenError> {
    let index = PointIndex::new(centers);
    let rmax = radii.iter().copied().fold(0.0, f64::max);
    let bad = (0..centers.len()).into_par_iter().find_map_first(|i| {
        index
            .within(&centers[i], radii[i] + rmax)
            .into_iter()
            .filter(|&j| j > i)
            .find_map(|j| {
                let (ra, rb) = (radii[i], radii[j]);
                let dist = (centers[j] - centers[i]).norm();
                let overlap = ra + rb - dist;
                if dist <= COINCIDENT * ra.max(rb) {
                    let c = centers[i];
                    Some(SpecimenError::Coincident {
                        path: name.to_string(),
                        line_a: lines[i],
                        line_b: lines[j],
                        x: c.x,
                        y: c.y,
                        z: c.z,
                        dist,
                        ra,
                        rb,
                    })
                } else if overlap > MAX_OVERLAP * ra.min(rb) {
                    Some(SpecimenError::HeavyOverlap {
                        path: name.to_string(),
                        line_a: lines[i],
                        line_b: lines[j],
                        overlap,
                        fraction: MAX_OVERLAP,
                        rmin: ra.min(rb),
                        dist,
                        ra,
                        rb,
                    })
                } else {
                    None
                }
            })
    });
    match bad {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Writes `s` as an `x y z r` file (with a `#` header), atomically: a
/// temporary file next to `path` is written, flushed and renamed.
pub fn write_xyzr(path: &Path, s: &Specimen) -> std::io::Result<()> {
    let file_name = path
        .file_name()
        .ok_or_else(|| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("not a file path: {}", path.display()),
            )
        })?
        .to_string_lossy()
        .into_owned();
    let tmp = path.with_file_name(format!(".{file_name}.tmp{}", std::process::id()));
    let result = (|| {
        let f = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::new(f);
        writeln!(w, "# x y z r  (metres), {} spheres", s.len())?;
        for (c, r) in s.centers.iter().zip(&s.radii) {
            writeln!(w, "{} {} {} {}", c[0], c[1], c[2], r)?;
        }
        let f = w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
