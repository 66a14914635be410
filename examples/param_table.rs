//! Prints the parameter table in Markdown (name, type, unit, check, study default, node
//! default, meaning), as docs/parameters.md has it; `tests/readme.rs` checks the two are the same.
//!
//! ```text
//! cargo run --example param_table
//! ```

fn main() {
    print!("{}", arm8r::Params::markdown_table());
}
