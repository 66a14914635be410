//! Prints the node's interface table in Markdown (every topic with its type, QoS and
//! direction, the parameter services, `/parameter_events`, `/rosout`), built from the
//! declarations the node creates its endpoints from (`arm8r::node::interface`), as
//! README.md has it; `tests/readme.rs` checks the two are the same.
//!
//! ```text
//! cargo run --example interface_table
//! ```

fn main() {
    print!("{}", arm8r::node::interface::markdown_table());
}
