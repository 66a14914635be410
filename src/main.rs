//! The `arm8r` command: the ROS 2 node (the default), the offline simulator, the study's
//! tables, and the URDF generator.
//!
//! It needs the `node` and `cli` features (the defaults). Without them the binary is a
//! stub that says so, rather than a `required-features` target: cargo-ament-build (colcon)
//! skips binaries whose required features are not passed explicitly, even default ones.

#[cfg(all(feature = "node", feature = "cli"))]
mod cli;

use std::process::ExitCode;

#[cfg(all(feature = "node", feature = "cli"))]
fn main() -> ExitCode {
    use clap::Parser;
    // rcl's arguments first (`--ros-args ... [--]`, as a launch file passes them), so
    // clap only sees the command's own.
    let parsed = match arm8r::rcl::ros_args::parse(std::env::args()) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("arm8r: error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let args = cli::Cli::parse_from(parsed.rest);
    match cli::run(args, parsed.ros) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("arm8r: error: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(not(all(feature = "node", feature = "cli")))]
fn main() -> ExitCode {
    eprintln!("arm8r: built without the `node` and `cli` features: no command here");
    ExitCode::FAILURE
}
