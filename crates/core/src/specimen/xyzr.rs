//! Reading and writing `x y z r` sphere files (one sphere per line, metres),
//! the format exported by Yade (`export.text`) and common LAMMPS scripts.
//!
//! Reading: `#` starts a comment (to the end of the line), blank lines are
//! skipped, fields are separated by whitespace and/or commas, and each data
//! row must hold exactly four finite numbers with a positive radius. Errors
//! name the file and the 1-based line. Writing goes to a temporary file in
//! the same folder which is then renamed over the target (atomic on POSIX).
//! Numbers are written in Rust's shortest round-trip form, so a written file
//! reads back bit for bit.

use std::io::Write;
use std::path::Path;

use super::{Specimen, SpecimenError, Vec3};

/// Reads an `x y z r` file into a [`Specimen`] with `shape = None`.
pub fn read_xyzr(path: &Path) -> Result<Specimen, SpecimenError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SpecimenError::Io {
        path: name.clone(),
        source,
    })?;
    let mut centers = Vec::new();
    let mut radii = Vec::new();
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
    }
    if centers.is_empty() {
        return Err(SpecimenError::EmptyFile { path: name });
    }
    Ok(Specimen::new(centers, radii, None, None))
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
