//! The `arm8r` command: the ROS 2 node (the default), the offline simulator, the study's
//! tables, and the URDF generator.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // rcl's arguments first (`--ros-args ... [--]`, as a launch file passes them), so
    // clap only sees the command's own.
    let parsed = match arm8r::node::ros_args::parse(std::env::args()) {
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
