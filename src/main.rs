//! The `saxum` command line: `run`, `resume`, `compare`, `sweep`, `check`, `info`, `export`,
//! `report` and `fit`.

use std::process::ExitCode;

fn main() -> ExitCode {
    ExitCode::from(saxum::cli::main_from(std::env::args_os()))
}
