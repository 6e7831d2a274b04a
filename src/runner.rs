//! Child `saxum` processes, run as many at a time as asked (`saxum compare`, `saxum sweep`):
//! each job is one process with its own log, so every run has its own wall time and peak
//! memory, and a crash of one leaves the others running.
//!
//! While jobs run, SIGINT and SIGTERM are forwarded to the live children as SIGTERM (a `saxum
//! run` writes its checkpoint and exits); the pool starts no further job, waits for them and
//! returns an error naming the signal. A second signal ends the process at once. Each live job's process id is kept in `LOG.pid` (removed when it ends),
//! so a later pool on the same folders can tell a job still run by an earlier, killed pool.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

/// One child process.
#[derive(Debug, Clone)]
pub struct Job {
    /// Short name for messages.
    pub label: String,
    /// Arguments of the `saxum` binary.
    pub args: Vec<OsString>,
    /// Its stdout and stderr go here (created or truncated).
    pub log: PathBuf,
}

/// How a job ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// Exit status (0 = success; -1 when killed without a code).
    pub status: i32,
    /// Wall time of the process (s).
    pub wall_s: f64,
}

/// What the pool reports as it goes.
pub enum Event<'a> {
    /// Job `index` started.
    Started(usize, &'a Job),
    /// Job `index` ended.
    Finished(usize, &'a Job, Outcome),
}

/// The command that child runs start with when this process is not the `saxum` binary: the
/// program and the arguments before the `saxum` arguments.
static LAUNCHER: OnceLock<(PathBuf, Vec<OsString>)> = OnceLock::new();

/// Starts child runs with `program prefix... ARGS` in place of this process's own binary (the
/// Python package sets `python -m saxum`, its process being the interpreter). The first call
/// sets it.
pub fn set_launcher(program: PathBuf, prefix: Vec<OsString>) {
    let _ = LAUNCHER.set((program, prefix));
}

/// The program of child `saxum` processes: the launcher's ([`set_launcher`]), else this
/// process's binary.
pub fn saxum_exe() -> Result<PathBuf, String> {
    match LAUNCHER.get() {
        Some((p, _)) => Ok(p.clone()),
        None => std::env::current_exe().map_err(|e| format!("cannot find the saxum binary: {e}")),
    }
}

/// Cores of this machine (1 when unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// Threads per job and jobs at a time for `n` jobs on `cores` cores: by default the cores are
/// shared among the jobs (at least one thread each), and as many jobs run at once as the
/// threads fit in the cores; either can be given.
pub fn share(
    n: usize,
    cores: usize,
    threads: Option<usize>,
    jobs: Option<usize>,
) -> (usize, usize) {
    let cores = cores.max(1);
    let n = n.max(1);
    let threads = threads.unwrap_or_else(|| match jobs {
        Some(j) => (cores / j.clamp(1, n)).max(1),
        None => (cores / n).max(1),
    });
    let jobs = jobs.unwrap_or_else(|| (cores / threads).max(1)).clamp(1, n);
    (threads, jobs)
}

/// The file holding the process id of the job logging to `log`.
pub fn pid_file(log: &Path) -> PathBuf {
    let mut name = log.file_name().unwrap_or_default().to_os_string();
    name.push(".pid");
    log.with_file_name(name)
}

/// The process id of a job of an earlier pool that still runs (its pid file names a live
/// process), if any.
pub fn still_running(log: &Path) -> Option<u32> {
    let pid: u32 = std::fs::read_to_string(pid_file(log))
        .ok()?
        .trim()
        .parse()
        .ok()?;
    let alive = Path::new(&format!("/proc/{pid}")).exists()
        && std::fs::read(format!("/proc/{pid}/cmdline"))
            .map(|c| String::from_utf8_lossy(&c).contains("saxum"))
            .unwrap_or(false);
    alive.then_some(pid)
}

/// Sends SIGTERM to a process (with the system's `kill`: the standard library sends only
/// SIGKILL, and a `saxum run` given SIGTERM checkpoints before it exits).
fn terminate(child: &Child) {
    let _ = Command::new("kill")
        .arg("-TERM")
        .arg(child.id().to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
}

/// The signal that stopped the last [`run_all`] of this process (0: none).
static STOPPED_BY: AtomicUsize = AtomicUsize::new(0);

/// The signal (SIGINT, SIGTERM) that stopped a [`run_all`] of this process, if one did: the
/// command then exits with 128 + it, as `saxum run` does.
pub fn stopped_signal() -> Option<i32> {
    match STOPPED_BY.load(Ordering::Relaxed) {
        0 => None,
        s => Some(s as i32),
    }
}

/// Runs the jobs, `at_once` at a time, in order, with the `saxum` binary `exe`; `on` sees
/// every start and end. Returns one outcome per job, or an error when a job cannot start or
/// a signal stopped the pool (after the live jobs have ended).
pub fn run_all(
    exe: &Path,
    jobs: &[Job],
    at_once: usize,
    mut on: impl FnMut(Event),
) -> Result<Vec<Outcome>, String> {
    use signal_hook::flag;
    let signal = Arc::new(AtomicUsize::new(0));
    let any = Arc::new(AtomicBool::new(false));
    let mut ids = Vec::new();
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // A second signal ends the pool at once (registered first, so it sees the flag as it
        // was before this signal set it).
        for id in [
            flag::register_conditional_shutdown(sig, 1, Arc::clone(&any)),
            flag::register(sig, Arc::clone(&any)),
            flag::register_usize(sig, Arc::clone(&signal), sig as usize),
        ] {
            ids.push(id.map_err(|e| format!("cannot install the handler of signal {sig}: {e}"))?);
        }
    }
    let r = pool(exe, jobs, at_once, &signal, &mut on);
    for id in ids {
        signal_hook::low_level::unregister(id);
    }
    r
}

fn pool(
    exe: &Path,
    jobs: &[Job],
    at_once: usize,
    signal: &AtomicUsize,
    on: &mut impl FnMut(Event),
) -> Result<Vec<Outcome>, String> {
    let mut pending: Vec<usize> = (0..jobs.len()).rev().collect();
    let mut live: Vec<(usize, Child, Instant)> = Vec::new();
    let mut outcomes: Vec<Option<Outcome>> = vec![None; jobs.len()];
    let mut forwarded = false;
    let mut failure = None;
    while !live.is_empty() || (!pending.is_empty() && failure.is_none() && !forwarded) {
        if signal.load(Ordering::Relaxed) != 0 && !forwarded {
            forwarded = true;
            for (_, c, _) in &live {
                terminate(c);
            }
        }
        while live.len() < at_once.max(1) && failure.is_none() && !forwarded {
            let Some(k) = pending.pop() else { break };
            match start(exe, &jobs[k]) {
                Ok(child) => {
                    let _ = std::fs::write(pid_file(&jobs[k].log), child.id().to_string());
                    on(Event::Started(k, &jobs[k]));
                    live.push((k, child, Instant::now()));
                }
                Err(e) => failure = Some(e),
            }
        }
        std::thread::sleep(Duration::from_millis(100));
        let mut i = 0;
        while i < live.len() {
            match live[i].1.try_wait() {
                Ok(Some(st)) => {
                    let (k, _, t) = live.swap_remove(i);
                    let _ = std::fs::remove_file(pid_file(&jobs[k].log));
                    let o = Outcome {
                        status: st.code().unwrap_or(-1),
                        wall_s: t.elapsed().as_secs_f64(),
                    };
                    on(Event::Finished(k, &jobs[k], o));
                    outcomes[k] = Some(o);
                }
                Ok(None) => i += 1,
                Err(e) => {
                    failure.get_or_insert(format!("waiting for {}: {e}", jobs[live[i].0].label));
                    i += 1;
                }
            }
        }
    }
    if let Some(e) = failure {
        return Err(e);
    }
    match signal.load(Ordering::Relaxed) {
        0 => Ok(outcomes
            .into_iter()
            .map(|o| {
                o.unwrap_or(Outcome {
                    status: -1,
                    wall_s: 0.0,
                })
            })
            .collect()),
        sig => Err({
            STOPPED_BY.store(sig, Ordering::Relaxed);
            format!(
                "stopped by signal {sig}: the running jobs were asked to stop (a run writes its \
             checkpoint); {} job(s) did not start",
                pending.len()
            )
        }),
    }
}

fn start(exe: &Path, job: &Job) -> Result<Child, String> {
    let out = std::fs::File::create(&job.log).map_err(|e| format!("{}: {e}", job.log.display()))?;
    let err = out.try_clone().map_err(|e| e.to_string())?;
    let prefix = LAUNCHER
        .get()
        .map(|(_, a)| a.as_slice())
        .unwrap_or_default();
    Command::new(exe)
        .args(prefix)
        .args(&job.args)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn()
        .map_err(|e| format!("{}: cannot start {}: {e}", job.label, exe.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cores_are_shared_among_the_jobs() {
        assert_eq!(share(3, 16, None, None), (5, 3));
        assert_eq!(share(20, 16, None, None), (1, 16));
        assert_eq!(share(4, 16, Some(8), None), (8, 2));
        assert_eq!(share(4, 16, None, Some(2)), (8, 2));
        assert_eq!(share(2, 1, None, None), (1, 1));
        assert_eq!(share(5, 8, Some(2), Some(9)), (2, 5));
    }
}
