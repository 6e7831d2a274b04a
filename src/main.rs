//! The `saxum` command line: `run`, `resume`, `compare`, `sweep`, `check`, `info`, `export`,
//! `report` and `fit`.

use std::process::ExitCode;

fn main() -> ExitCode {
    quiet_broken_pipe();
    ExitCode::from(saxum::cli::main_from(std::env::args_os()))
}

/// A closed stdout (`saxum info SCENE | head -1`) ends the process quietly with status 141
/// (128 + SIGPIPE, what a shell reports for a process ended by a closed pipe) instead of a
/// panic message: Rust ignores SIGPIPE, so `println!` to a closed pipe panics.
fn quiet_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let p = info.payload();
        let msg = p
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| p.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.contains("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info);
    }));
}
