//! Atomic output: every file is written to a temporary sibling and renamed into place, so a
//! killed run never leaves a half-written file (rename is atomic on POSIX file systems).
//!
//! The temporary sibling of `NAME` is the hidden `.NAME.PID.tmp` (PID of the writing
//! process). A process killed during a write (`kill -9`) leaves it behind;
//! [`remove_stale_temps`] deletes those of a folder when a run starts or resumes there.

use std::io::Write;
use std::path::{Path, PathBuf};

fn tmp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// The PID in a name of the pattern of [`tmp_path`], `.NAME.PID.tmp`; `None` for any other name.
fn temp_pid(name: &str) -> Option<u32> {
    let inner = name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (stem, pid) = inner.rsplit_once('.')?;
    if stem.is_empty() || pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok()
}

/// Whether process `pid` is running (Linux: `/proc/PID` exists; elsewhere only this process
/// is known to run).
fn process_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    cfg!(target_os = "linux") && Path::new(&format!("/proc/{pid}")).exists()
}

/// Removes the temporary files of [`write_atomic`] left in `dir` and its direct sub-folders
/// (the `vtu/` frames of a run) by processes that no longer run, and returns their paths.
/// Files of other names, and those of a running process, are left alone. A folder that
/// cannot be read is skipped (nothing to clean).
pub fn remove_stale_temps(dir: &Path) -> Vec<PathBuf> {
    let mut removed = Vec::new();
    for sub in remove_stale_in(dir, &mut removed) {
        remove_stale_in(&sub, &mut removed);
    }
    removed.sort();
    removed
}

/// Removes the stale temporary files directly in `dir` (pushed to `removed`); returns the
/// sub-folders.
fn remove_stale_in(dir: &Path, removed: &mut Vec<PathBuf>) -> Vec<PathBuf> {
    let mut subdirs = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return subdirs;
    };
    for e in entries.flatten() {
        let Ok(ft) = e.file_type() else { continue };
        if ft.is_dir() {
            subdirs.push(e.path());
        } else if let Some(pid) = e.file_name().to_str().and_then(temp_pid) {
            if ft.is_file() && !process_alive(pid) && std::fs::remove_file(e.path()).is_ok() {
                removed.push(e.path());
            }
        }
    }
    subdirs
}

/// Writes `bytes` to `path` atomically (temp file, fsync, rename). Creates parent folders.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// Writes `path` atomically through a buffered writer filled by `fill`.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir)?;
        }
    }
    let tmp = tmp_path(path);
    let result = (|| {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        fill(&mut w)?;
        let f = w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = std::env::temp_dir().join(format!("saxum-io-{}", std::process::id()));
        let p = dir.join("a/b.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "two");
        let names: Vec<_> = std::fs::read_dir(p.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1);
        // A failing writer leaves the old file intact.
        let r = write_atomic_with(&p, |_| Err(std::io::Error::other("boom")));
        assert!(r.is_err());
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "two");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn stale_temps_of_dead_writers_are_removed() {
        let dir = std::env::temp_dir().join(format!("saxum-io-stale-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("vtu")).unwrap();
        // A PID above the kernel's maximum (2^22) runs nowhere.
        let dead = 99_999_999u32;
        let stale = [
            dir.join(format!(".curve.csv.{dead}.tmp")),
            dir.join(format!("vtu/.particles_000000001.vtu.{dead}.tmp")),
        ];
        let mine = tmp_path(&dir.join("summary.json"));
        let keep = [
            mine.clone(),
            dir.join("curve.csv"),
            dir.join(".hidden.tmp"),
            dir.join(format!(".x.{dead}a.tmp")),
            dir.join(format!("x.{dead}.tmp")),
        ];
        for p in stale.iter().chain(&keep) {
            std::fs::write(p, "x").unwrap();
        }
        let mut removed = remove_stale_temps(&dir);
        removed.sort();
        let mut want = stale.to_vec();
        want.sort();
        assert_eq!(removed, want);
        for p in &keep {
            assert!(p.exists(), "{}", p.display());
        }
        assert!(remove_stale_temps(&dir.join("absent")).is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
