//! Prints the parameter table in Markdown (name, type, study default, node default,
//! meaning), as README.md has it.
//!
//! ```text
//! cargo run --example param_table
//! ```

use arm8r::{ParamValue, Params};

fn show(v: &ParamValue) -> String {
    match v {
        ParamValue::DoubleArray(a) if a.len() > 3 => format!("{} numbers", a.len()),
        ParamValue::Double(d) => format!("{d}"),
        other => other.to_string(),
    }
}

fn main() {
    let node = Params::node_default();
    println!("| name | type | study default | node default | meaning |");
    println!("| --- | --- | --- | --- | --- |");
    for spec in Params::specs() {
        let ro = if spec.read_only {
            " (read-only at run time)"
        } else {
            ""
        };
        println!(
            "| `{}` | {} | {} | {} | {}{} |",
            spec.name,
            spec.default.type_name(),
            show(&spec.default),
            show(node.get(spec.name).expect("declared")),
            spec.description.replace('|', "\\|"),
            ro
        );
    }
}
