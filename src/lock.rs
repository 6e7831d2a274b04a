//! The run-folder lock: one process at a time writes a run folder.
//!
//! A run or resume takes `DIR/saxum.lock` before it touches anything else in the folder
//! (before `--overwrite` removes an earlier run's files) and removes it when it ends, however
//! it ends short of being killed. The file holds one line, `pid START host`: the process id,
//! its start time in clock ticks since boot (`/proc/PID/stat`, field 22, so that a recycled
//! pid is not mistaken for the owner) and the host name. A second run or resume of the same
//! folder is refused while the owner lives. A lock left by a killed process (`kill -9`, a
//! crash, a node failure) is stale when its host is this host and no process with that pid
//! and start time exists; it is then taken over. A lock from another host (a shared cluster
//! file system) cannot be checked from here and is refused, with the file named, so that a
//! user who knows that run is gone can delete it.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Name of the lock file in a run folder.
pub const FILE: &str = "saxum.lock";

/// A held run-folder lock; dropping it removes the file.
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
}

/// The owner recorded in a lock file.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Owner {
    pid: u32,
    start: u64,
    host: String,
}

impl Owner {
    fn this_process() -> Owner {
        let pid = std::process::id();
        Owner {
            pid,
            start: start_ticks(pid).unwrap_or(0),
            host: host_name(),
        }
    }

    fn parse(text: &str) -> Option<Owner> {
        let mut it = text.split_whitespace();
        let pid = it.next()?.parse().ok()?;
        let start = it.next()?.parse().ok()?;
        let host = it.next()?.to_string();
        Some(Owner { pid, start, host })
    }

    fn line(&self) -> String {
        format!("{} {} {}\n", self.pid, self.start, self.host)
    }

    /// True when the owner may still be running: on another host (not checkable), or on
    /// this one with a live process of that pid and start time.
    fn may_be_alive(&self) -> bool {
        if self.host != host_name() {
            return true;
        }
        start_ticks(self.pid).is_some_and(|s| s == self.start)
    }
}

/// Start time of process `pid` in clock ticks after boot (`/proc/PID/stat` field 22), or
/// `None` when no such process exists.
fn start_ticks(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count fields after
    // its closing parenthesis (field 3 is the first there).
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(19)?.parse().ok()
}

/// This machine's host name (`/proc/sys/kernel/hostname`, else `localhost`).
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty() && !s.contains(char::is_whitespace))
        .unwrap_or_else(|| "localhost".to_string())
}

impl RunLock {
    /// Takes the lock of run folder `dir` (which must exist), or says who holds it.
    pub fn acquire(dir: &Path) -> Result<RunLock, String> {
        let path = dir.join(FILE);
        let me = Owner::this_process();
        // Two tries: the second after removing a stale lock.
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    f.write_all(me.line().as_bytes())
                        .and_then(|_| f.sync_all())
                        .map_err(|e| format!("{}: {e}", path.display()))?;
                    return Ok(RunLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    ensure_free(dir)?;
                    // Stale (dead owner on this host) or unreadable (a write cut short by a
                    // kill): taken over.
                    std::fs::remove_file(&path).map_err(|e| {
                        format!("{}: cannot remove a stale lock: {e}", path.display())
                    })?;
                }
                Err(e) => return Err(format!("{}: {e}", path.display())),
            }
        }
        Err(format!(
            "{}: another process took the lock at the same time",
            path.display()
        ))
    }
}

/// Fails, naming the owner, when run folder `dir` is locked by a process that may be alive;
/// succeeds on an unlocked folder and on a stale lock (which it leaves in place).
pub fn ensure_free(dir: &Path) -> Result<(), String> {
    let path = dir.join(FILE);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    match Owner::parse(&text) {
        Some(o) if o.may_be_alive() => {
            let whose = if o.host == host_name() {
                format!("saxum process {} on this host", o.pid)
            } else {
                format!("saxum process {} on host {}", o.pid, o.host)
            };
            Err(format!(
                "{}: the run folder is being written by {whose}; wait for it to end, or, if \
                 that process is gone, delete {}",
                dir.display(),
                path.display()
            ))
        }
        _ => Ok(()),
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("saxum-lock-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_held_lock_refuses_a_second_taker_and_is_released_on_drop() {
        let d = dir("held");
        let lock = RunLock::acquire(&d).unwrap();
        let err = RunLock::acquire(&d).unwrap_err();
        assert!(err.contains("being written by saxum process"), "{err}");
        assert!(err.contains(&std::process::id().to_string()), "{err}");
        drop(lock);
        assert!(!d.join(FILE).exists());
        RunLock::acquire(&d).unwrap();
    }

    #[test]
    fn a_lock_of_a_dead_process_or_a_cut_write_is_taken_over() {
        let d = dir("stale");
        // A pid and start time that no live process has on this host.
        let dead = Owner {
            pid: std::process::id(),
            start: start_ticks(std::process::id()).unwrap() + 1,
            host: host_name(),
        };
        std::fs::write(d.join(FILE), dead.line()).unwrap();
        drop(RunLock::acquire(&d).unwrap());
        std::fs::write(d.join(FILE), "12").unwrap();
        drop(RunLock::acquire(&d).unwrap());
    }

    #[test]
    fn a_lock_from_another_host_is_refused_with_its_file_named() {
        let d = dir("host");
        let other = Owner {
            pid: 1,
            start: 1,
            host: format!("{}-elsewhere", host_name()),
        };
        std::fs::write(d.join(FILE), other.line()).unwrap();
        let err = RunLock::acquire(&d).unwrap_err();
        assert!(err.contains("elsewhere") && err.contains(FILE), "{err}");
    }
}
