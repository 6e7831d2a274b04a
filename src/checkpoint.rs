//! Checkpoints and resume, interruption by SIGINT/SIGTERM, and the run files kept current
//! while a run goes on.
//!
//! ## Checkpoint file
//! `RUN/checkpoint.bin`, written atomically ([`write_atomic_with`]): the magic `SAXUMCKP`,
//! a [`Header`] (format version, the writing binary's version, the run's `scene.ron` text, the
//! folder that relative paths of the scene resolve against, the step), the run state of the
//! driver (controller, walls and grips, stop rule state, curve rows so far, the
//! snapshot series), then the solver's own state ([`saxum_core::Solver::save_state`]) to the
//! end of the file. All parts are postcard (compact binary; floats as their IEEE bits), so the
//! restored state is the same bits and a resumed run writes the same bytes (curve, cracks,
//! frames, the non-timing fields of the summary) as a run never stopped. A checkpoint of
//! another scene (`scene.ron` edited), another format or another binary version is refused,
//! named. A run that ends by its stop rule removes its checkpoint (nothing is left to resume).
//!
//! ## When
//! [`CheckpointEvery`]: every N steps, every wall-clock interval (default: 10 minutes, so short
//! runs write none), or never; and always when the run is interrupted.
//!
//! ## Interruption
//! [`install_signal_handlers`] (the CLI calls it) turns SIGINT and SIGTERM into a flag; the
//! run loop sees it after the step in progress, writes a checkpoint, flushes `curve.csv`,
//! `cracks.csv` and `summary.json` (stop `Interrupted`; no final frame, no report) and the
//! command exits with 128 + the signal number (130, 143). A second signal while the first is
//! handled ends the process at once (exit 1), for a user who does not want to wait.
//!
//! ## Live files
//! `curve.csv` (and `cracks.csv`) are written whole when the loop starts, then the new lines
//! are appended every 10 s of wall time and before each checkpoint (one write each, so the file
//! ends with a whole line), and the files are rewritten whole, atomically, at the end, the
//! same bytes as one write of all rows. A resume rewrites them from the checkpoint's rows,
//! dropping lines appended after it.

use crate::run::{RunOptions, RunResult, Simulation, Snapshots, StopReason, StopState};
use crate::scene::LoadedScene;
use saxum_analysis::vtu::SnapshotWriter;
use saxum_core::energy::BoundaryWork;
use saxum_core::io::{remove_stale_temps, write_atomic, write_atomic_with};
use saxum_core::record::{cracks_csv, curve_csv, CurveRow};
use saxum_core::{Boundary, Vec3};
use saxum_loading::Controller;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

/// Name of the checkpoint file in the run folder.
pub const FILE: &str = "checkpoint.bin";

const MAGIC: &[u8; 8] = b"SAXUMCKP";

/// Version of the checkpoint layout: raised with any change of a serialised state struct, so
/// a checkpoint of another layout is refused by its number before it is misread.
pub const FORMAT: u32 = 4;

/// Wall time between appends of new lines to `curve.csv` and `cracks.csv`.
pub const FLUSH_EVERY: Duration = Duration::from_secs(10);

/// When a run writes checkpoints (`--checkpoint-every`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CheckpointEvery {
    /// Only when interrupted (`0`).
    Never,
    /// Every N steps (`5000`).
    Steps(u64),
    /// Every interval of wall time (`30s`, `10m`, `2h`).
    Wall(Duration),
}

impl Default for CheckpointEvery {
    /// Every 10 minutes of wall time.
    fn default() -> Self {
        CheckpointEvery::Wall(Duration::from_secs(600))
    }
}

impl std::str::FromStr for CheckpointEvery {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        let bad = || {
            format!(
                "`{s}`: expected a step count (5000), a wall time (30s, 10m, 2h) or 0 (only \
                 when interrupted)"
            )
        };
        if !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit()) {
            let n: u64 = t.parse().map_err(|_| bad())?;
            return Ok(if n == 0 {
                CheckpointEvery::Never
            } else {
                CheckpointEvery::Steps(n)
            });
        }
        let (num, unit) = t.split_at(t.len().saturating_sub(1));
        let scale = match unit {
            "s" => 1.0,
            "m" => 60.0,
            "h" => 3600.0,
            _ => return Err(bad()),
        };
        let x: f64 = num.parse().map_err(|_| bad())?;
        if !(x.is_finite() && x >= 0.0) || x * scale > 1e9 {
            return Err(bad());
        }
        Ok(if x == 0.0 {
            CheckpointEvery::Never
        } else {
            CheckpointEvery::Wall(Duration::from_secs_f64(x * scale))
        })
    }
}

struct Signals {
    /// Set by the first SIGINT/SIGTERM; a signal arriving while it is set ends the process.
    any: Arc<AtomicBool>,
    /// The number of the last signal received (0: none).
    which: Arc<AtomicUsize>,
}

static SIGNALS: OnceLock<Signals> = OnceLock::new();

/// Turns SIGINT and SIGTERM into the flag that the run loop checks after every step
/// ([`pending_signal`]); a second such signal ends the process at once. Idempotent.
pub fn install_signal_handlers() -> Result<(), String> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    use signal_hook::flag;
    if SIGNALS.get().is_some() {
        return Ok(());
    }
    let s = Signals {
        any: Arc::new(AtomicBool::new(false)),
        which: Arc::new(AtomicUsize::new(0)),
    };
    for sig in [SIGINT, SIGTERM] {
        // The conditional shutdown is registered first, so it sees the flag as it was before
        // this signal set it.
        flag::register_conditional_shutdown(sig, 1, Arc::clone(&s.any))
            .and_then(|_| flag::register(sig, Arc::clone(&s.any)))
            .and_then(|_| flag::register_usize(sig, Arc::clone(&s.which), sig as usize))
            .map_err(|e| format!("cannot install the handler of signal {sig}: {e}"))?;
    }
    let _ = SIGNALS.set(s);
    Ok(())
}

/// The signal (SIGINT 2, SIGTERM 15) received since [`install_signal_handlers`], if any.
pub fn pending_signal() -> Option<i32> {
    let s = SIGNALS.get()?;
    if !s.any.load(Ordering::Relaxed) {
        return None;
    }
    match s.which.load(Ordering::Relaxed) {
        0 => None,
        v => Some(v as i32),
    }
}

/// The header of a checkpoint file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// [`FORMAT`] of the writer.
    pub format: u32,
    /// Version of the writing binary.
    pub version: String,
    /// The text of the run's `scene.ron`.
    pub scene: String,
    /// The folder that relative paths of the scene (imported packings) resolve against.
    pub base_dir: PathBuf,
    /// Step of the checkpointed state.
    pub step: u64,
}

/// The driver's part of the run state (the solver's follows it in the file).
#[derive(Serialize)]
struct BodyRef<'a> {
    controller: &'a Controller,
    boundary: &'a Boundary,
    work: &'a BoundaryWork,
    stop: &'a StopState,
    curve: &'a [CurveRow],
    snapshots: &'a SnapshotWriter,
    prev_pos: &'a [Vec3],
}

/// [`BodyRef`] read back.
#[derive(Deserialize)]
struct Body {
    controller: Controller,
    boundary: Boundary,
    work: BoundaryWork,
    stop: StopState,
    curve: Vec<CurveRow>,
    snapshots: SnapshotWriter,
    prev_pos: Vec<Vec3>,
}

/// Splits a checkpoint file into its header and the rest.
fn split_header<'b>(path: &Path, bytes: &'b [u8]) -> Result<(Header, &'b [u8]), String> {
    let rest = bytes.strip_prefix(MAGIC.as_slice()).ok_or_else(|| {
        format!(
            "{}: not a Saxum checkpoint (no SAXUMCKP header)",
            path.display()
        )
    })?;
    postcard::take_from_bytes(rest)
        .map_err(|e| format!("{}: corrupt checkpoint header: {e}", path.display()))
}

/// Reads the header of `RUN/checkpoint.bin` (format and version checked).
pub fn read_header(dir: &Path) -> Result<Header, String> {
    let path = dir.join(FILE);
    let bytes = std::fs::read(&path).map_err(|e| {
        format!(
            "{}: {e} (a run writes its checkpoint when interrupted or by --checkpoint-every; a \
             run that finished has none)",
            path.display()
        )
    })?;
    let (h, _) = split_header(&path, &bytes)?;
    check_version(&path, &h)?;
    Ok(h)
}

fn check_version(path: &Path, h: &Header) -> Result<(), String> {
    let version = env!("CARGO_PKG_VERSION");
    if h.format != FORMAT || h.version != version {
        return Err(format!(
            "{}: written by saxum {} (checkpoint format {}), this is saxum {version} (format \
             {FORMAT}): resume it with the binary that wrote it",
            path.display(),
            h.version,
            h.format
        ));
    }
    Ok(())
}

/// Continues the interrupted run in `dir` from its `checkpoint.bin`, with the scene of its
/// `scene.ron`: to the same outputs, byte for byte, as the run never stopped.
pub fn resume(dir: &Path, opts: &RunOptions) -> Result<RunResult, String> {
    crate::lock::ensure_free(dir)?;
    let header = read_header(dir)?;
    let scene_path = dir.join("scene.ron");
    let mut loaded = crate::scene::load(&scene_path).map_err(|e| e.to_string())?;
    loaded.base_dir = header.base_dir;
    let opts = RunOptions {
        out: Some(dir.to_path_buf()),
        resume: true,
        ..opts.clone()
    };
    crate::run::run_scene(&loaded, &opts)
}

/// A file of the run folder grown by appending lines (see the module docs).
struct LiveCsv {
    path: PathBuf,
    /// Items (rows, events) in the file; `None` before the first write.
    written: Option<usize>,
}

impl LiveCsv {
    fn new(path: PathBuf) -> Self {
        LiveCsv {
            path,
            written: None,
        }
    }

    /// Brings the file to `n` items. `csv(k)` is the header line followed by the lines of
    /// items `k..n`. The first time the whole file is written atomically, then the new lines
    /// are appended in one write.
    fn sync(&mut self, n: usize, csv: impl Fn(usize) -> Vec<u8>) -> Result<(), String> {
        let io = |e: std::io::Error| format!("{}: {e}", self.path.display());
        match self.written {
            None => write_atomic(&self.path, &csv(0)).map_err(io)?,
            Some(k) if k < n => {
                let bytes = csv(k);
                let start = bytes.iter().position(|&b| b == b'\n').map_or(0, |p| p + 1);
                let mut f = std::fs::OpenOptions::new()
                    .append(true)
                    .open(&self.path)
                    .map_err(io)?;
                f.write_all(&bytes[start..]).map_err(io)?;
                f.sync_data().map_err(io)?;
            }
            Some(_) => return Ok(()),
        }
        self.written = Some(n);
        Ok(())
    }
}

/// The checkpoint and live-file hooks of one run's loop.
pub struct Checkpointer {
    dir: PathBuf,
    every: CheckpointEvery,
    interrupt_after: Option<u64>,
    stop: Option<Arc<AtomicBool>>,
    header: Header,
    last_checkpoint: Instant,
    last_flush: Instant,
    curve: LiveCsv,
    cracks: Option<LiveCsv>,
}

impl Checkpointer {
    /// The hooks of a run of `loaded` in `dir`; removes the temporary files that killed
    /// processes left there. `scene_ron` is the text of the run's `scene.ron`.
    pub fn new(
        dir: &Path,
        loaded: &LoadedScene,
        scene_ron: String,
        opts: &RunOptions,
    ) -> Result<Self, String> {
        for p in remove_stale_temps(dir) {
            eprintln!(
                "note: removed {} (left by a process killed while writing)",
                p.display()
            );
        }
        let base = if loaded.base_dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            loaded.base_dir.as_path()
        };
        let base_dir = std::path::absolute(base).map_err(|e| format!("{}: {e}", base.display()))?;
        Ok(Checkpointer {
            dir: dir.to_path_buf(),
            every: opts.checkpoint_every,
            interrupt_after: opts.interrupt_after,
            stop: opts.stop.clone(),
            header: Header {
                format: FORMAT,
                version: env!("CARGO_PKG_VERSION").to_string(),
                scene: scene_ron,
                base_dir,
                step: 0,
            },
            last_checkpoint: Instant::now(),
            last_flush: Instant::now(),
            curve: LiveCsv::new(dir.join("curve.csv")),
            cracks: loaded
                .scene
                .output
                .cracks
                .then(|| LiveCsv::new(dir.join("cracks.csv"))),
        })
    }

    /// Replaces the state of a freshly prepared run by that of the folder's checkpoint.
    pub fn restore(
        &mut self,
        sim: &mut Simulation,
        curve: &mut Vec<CurveRow>,
        stop: &mut StopState,
        snap: &mut Snapshots,
    ) -> Result<(), String> {
        let path = self.dir.join(FILE);
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let (h, rest) = split_header(&path, &bytes)?;
        check_version(&path, &h)?;
        if h.scene != self.header.scene {
            return Err(format!(
                "{}: the checkpoint belongs to another scene than {} (edited since?): restore \
                 that file or start a new run",
                path.display(),
                self.dir.join("scene.ron").display()
            ));
        }
        let corrupt = |e: String| format!("{}: {e}", path.display());
        let (body, solver): (Body, &[u8]) = postcard::take_from_bytes(rest)
            .map_err(|e| corrupt(format!("corrupt run state: {e}")))?;
        sim.solver.restore_state(solver).map_err(corrupt)?;
        if sim.solver.steps() != h.step {
            return Err(corrupt(format!(
                "the header says step {}, the solver state is at step {}",
                h.step,
                sim.solver.steps()
            )));
        }
        sim.controller.restore(body.controller);
        sim.boundary = body.boundary;
        sim.work = body.work;
        *stop = body.stop;
        *curve = body.curve;
        snap.writer = body.snapshots.in_run_dir(&self.dir);
        snap.prev_pos = body.prev_pos;
        self.header.step = h.step;
        Ok(())
    }

    /// Writes `curve.csv` and `cracks.csv` whole: the first lines of a run, or those of the
    /// checkpoint a run resumes from.
    pub fn start(&mut self, sim: &Simulation, curve: &[CurveRow]) -> Result<(), String> {
        self.flush(sim, curve)
    }

    fn flush(&mut self, sim: &Simulation, curve: &[CurveRow]) -> Result<(), String> {
        self.curve.sync(curve.len(), |k| curve_csv(&curve[k..]))?;
        if let Some(c) = &mut self.cracks {
            let ev = sim.solver.cracks();
            c.sync(ev.len(), |k| cracks_csv(&ev[k..]))?;
        }
        self.last_flush = Instant::now();
        Ok(())
    }

    /// After a step that did not stop the run: appends new lines when due, writes a checkpoint
    /// when due or interrupted; `Some(Interrupted)` when a signal (or
    /// [`RunOptions::interrupt_after`], or [`RunOptions::stop`]) asks the run to stop.
    pub fn after_step(
        &mut self,
        sim: &Simulation,
        curve: &[CurveRow],
        stop: &StopState,
        snap: &Snapshots,
    ) -> Result<Option<StopReason>, String> {
        let steps = sim.solver.steps();
        let interrupted = pending_signal().is_some()
            || self.interrupt_after.is_some_and(|k| steps >= k)
            || self
                .stop
                .as_ref()
                .is_some_and(|f| f.load(Ordering::Relaxed));
        let due = match self.every {
            CheckpointEvery::Never => false,
            CheckpointEvery::Steps(k) => steps.is_multiple_of(k),
            CheckpointEvery::Wall(d) => self.last_checkpoint.elapsed() >= d,
        };
        if interrupted || due {
            // The lines first, so the files on disk always reach the checkpoint.
            self.flush(sim, curve)?;
            self.write(sim, curve, stop, snap)?;
        } else if self.last_flush.elapsed() >= FLUSH_EVERY {
            self.flush(sim, curve)?;
        }
        Ok(interrupted.then_some(StopReason::Interrupted))
    }

    /// Writes `checkpoint.bin` of the current state; returns its size (bytes).
    pub fn write(
        &mut self,
        sim: &Simulation,
        curve: &[CurveRow],
        stop: &StopState,
        snap: &Snapshots,
    ) -> Result<u64, String> {
        let path = self.dir.join(FILE);
        let err = |e: String| format!("{}: {e}", path.display());
        let solver = sim.solver.save_state().map_err(err)?;
        self.header.step = sim.solver.steps();
        let head = postcard::to_stdvec(&self.header).map_err(|e| err(e.to_string()))?;
        let body = postcard::to_stdvec(&BodyRef {
            controller: &sim.controller,
            boundary: &sim.boundary,
            work: &sim.work,
            stop,
            curve,
            snapshots: &snap.writer,
            prev_pos: &snap.prev_pos,
        })
        .map_err(|e| err(e.to_string()))?;
        write_atomic_with(&path, |w| {
            w.write_all(MAGIC)?;
            w.write_all(&head)?;
            w.write_all(&body)?;
            w.write_all(&solver)
        })
        .map_err(|e| err(e.to_string()))?;
        self.last_checkpoint = Instant::now();
        Ok((MAGIC.len() + head.len() + body.len() + solver.len()) as u64)
    }

    /// At the end of the loop: a run that ended by its stop rule removes its checkpoint
    /// (nothing is left to resume); an interrupted one keeps it.
    pub fn finish(&self, reason: StopReason) -> Result<(), String> {
        if reason == StopReason::Interrupted {
            return Ok(());
        }
        let path = self.dir.join(FILE);
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                Err(format!("{}: {e}", path.display()))
            }
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoint_every_parses() {
        let p = |s: &str| s.parse::<CheckpointEvery>();
        assert_eq!(p("0"), Ok(CheckpointEvery::Never));
        assert_eq!(p("0s"), Ok(CheckpointEvery::Never));
        assert_eq!(p("5000"), Ok(CheckpointEvery::Steps(5000)));
        assert_eq!(p("30s"), Ok(CheckpointEvery::Wall(Duration::from_secs(30))));
        assert_eq!(
            p("10m"),
            Ok(CheckpointEvery::Wall(Duration::from_secs(600)))
        );
        assert_eq!(
            p("1.5h"),
            Ok(CheckpointEvery::Wall(Duration::from_secs(5400)))
        );
        for bad in ["", "s", "-5", "10x", "5 m", "nanm", "-1s", "1e30h"] {
            let e = p(bad).unwrap_err();
            assert!(e.contains(&format!("`{bad}`")), "{bad}: {e}");
        }
    }

    #[test]
    fn live_csv_appends_whole_lines_to_the_bytes_of_one_write() {
        let dir = std::env::temp_dir().join(format!("saxum-live-{}", std::process::id()));
        let rows: Vec<CurveRow> = (0..5)
            .map(|k| CurveRow {
                step: k,
                time: k as f64 * 1e-7,
                sig: [k as f64 * 1e6, 0.0, -0.0],
                ..Default::default()
            })
            .collect();
        let mut live = LiveCsv::new(dir.join("curve.csv"));
        for n in [1, 1, 3, 5] {
            live.sync(n, |k| curve_csv(&rows[k..n])).unwrap();
            let text = std::fs::read(dir.join("curve.csv")).unwrap();
            assert_eq!(text, curve_csv(&rows[..n]), "after {n} rows");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
