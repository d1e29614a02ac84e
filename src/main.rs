//! The `graspmap` binary: parse arguments, run, print errors with their file and element.
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    // `graspmap ... | head`: end quietly on a closed pipe, like other Unix tools, instead of
    // panicking inside println!.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = graspmap::cli::Cli::parse();
    match graspmap::app::run(cli) {
        Ok(code) => ExitCode::from(code as u8),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
