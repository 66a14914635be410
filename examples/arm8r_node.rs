//! The ROS 2 node alone, independent of the `arm8r` binary's CLI (used by the interop
//! tests and the benchmark; `arm8r node` is the same thing for users).
//!
//! ```text
//! cargo run --example arm8r_node                              # embedded default scenario
//! cargo run --example arm8r_node -- node --params-file config/FILE.yaml
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let params_file = match args[..] {
        [] | ["node"] => None,
        ["node", "--params-file", f] | ["--params-file", f] => Some(PathBuf::from(f)),
        _ => {
            eprintln!("usage: arm8r_node [node] [--params-file FILE.yaml]");
            return ExitCode::from(2);
        }
    };
    match arm8r::node::run(params_file) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("arm8r: error: {e}");
            ExitCode::FAILURE
        }
    }
}
