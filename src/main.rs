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
    // `--package-path DIR` = DIR first on ROS_PACKAGE_PATH, the variable the URDF loader reads
    // (set here, before any thread starts).
    if !cli.package_path.is_empty() {
        let mut roots = cli.package_path.clone();
        if let Some(old) = std::env::var_os("ROS_PACKAGE_PATH") {
            roots.extend(std::env::split_paths(&old));
        }
        match std::env::join_paths(roots) {
            Ok(v) => std::env::set_var("ROS_PACKAGE_PATH", v),
            Err(e) => {
                eprintln!("error: --package-path: {e}");
                return ExitCode::from(2);
            }
        }
    }
    match graspmap::app::run(cli) {
        Ok(code) => ExitCode::from(code as u8),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
