//! The rayon thread pool a job runs in (`--threads`): the whole job runs on a worker of the
//! pool, and a thread count is checked against the machine's cores first.

pub use rayon::ThreadPool;

/// Runs `f` on a worker of a thread pool of `n` threads (default: `RAYON_NUM_THREADS` or
/// one per core). Running the whole job inside the pool, rather than calling into it from
/// the main thread, saves a cross-thread hand-off (a futex wake and sleep, microseconds) on
/// every parallel loop of every step.
pub fn in_pool<T: Send>(
    n: Option<usize>,
    f: impl FnOnce() -> Result<T, String> + Send,
) -> Result<T, String> {
    build(n)?.install(f)
}

/// The thread pool of `n` threads (default: `RAYON_NUM_THREADS` or one per core) that
/// [`in_pool`] runs a job in, with 64 MiB worker stacks; `n` is checked first
/// ([`check_threads`]).
pub fn build(n: Option<usize>) -> Result<ThreadPool, String> {
    let mut b = rayon::ThreadPoolBuilder::new().stack_size(64 << 20);
    if let Some(n) = n {
        check_threads(
            n,
            std::thread::available_parallelism().map_or(1, |c| c.get()),
        )?;
        b = b.num_threads(n);
    }
    b.build().map_err(|e| match n {
        Some(n) => format!("--threads {n}: cannot start the thread pool: {e}"),
        None => format!("cannot start the thread pool: {e}"),
    })
}

/// Most threads per core `--threads` accepts: more only adds switching (results do not
/// depend on the count), and thousands of 64 MiB worker stacks exhaust the process limits.
pub const MAX_THREADS_PER_CORE: usize = 4;

/// Checks a `--threads` value against the machine's `cores`.
pub fn check_threads(n: usize, cores: usize) -> Result<(), String> {
    let max = MAX_THREADS_PER_CORE * cores.max(1);
    if n == 0 {
        return Err("--threads must be >= 1, got 0".into());
    }
    if n > max {
        return Err(format!(
            "--threads {n}: more than {MAX_THREADS_PER_CORE} × the {cores} cores of this \
             machine ({max}); results do not depend on the thread count, so use at most {max}"
        ));
    }
    Ok(())
}
