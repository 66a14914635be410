//! The `arm8r` command: the ROS 2 node (the default), the offline simulator, the study's
//! tables, and the URDF generator.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("arm8r: error: {e}");
            ExitCode::FAILURE
        }
    }
}
