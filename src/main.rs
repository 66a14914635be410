//! `arm8r`: with no arguments, runs the ROS 2 node on the embedded default scenario;
//! `arm8r node [--params-file FILE]` runs it on a ROS 2 params file.

use std::path::PathBuf;
use std::process::ExitCode;

fn usage() -> ExitCode {
    eprintln!("usage: arm8r [node [--params-file FILE.yaml]]");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let params_file = match args.iter().map(String::as_str).collect::<Vec<_>>()[..] {
        [] | ["node"] => None,
        ["node", "--params-file", f] => Some(PathBuf::from(f)),
        _ => return usage(),
    };
    match arm8r::node::run(params_file) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("arm8r: {e}");
            ExitCode::FAILURE
        }
    }
}
