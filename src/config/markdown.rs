//! The parameter table as docs/parameters.md shows it, generated from the declarations.

use super::value::ParamValue;
use super::Params;

/// A value as a table cell: long arrays by their length.
fn cell(v: &ParamValue) -> String {
    match v {
        ParamValue::DoubleArray(a) if a.len() > 3 => format!("{} numbers", a.len()),
        other => other.to_string(),
    }
}

/// The Markdown table of every parameter: name, type, unit, rules, the study's default,
/// the node's default (`config/default.yaml`) and meaning.
pub(super) fn table() -> String {
    let node = Params::node_default();
    let mut out = String::from(
        "| name | type | unit | check | study default | node default | meaning |\n\
         | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for spec in Params::specs() {
        let read_only = if spec.read_only {
            " (read-only at run time)"
        } else {
            ""
        };
        let node_value = node.get(spec.name).unwrap_or(&spec.default);
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} | {}{} |\n",
            spec.name,
            spec.default.type_name(),
            spec.unit,
            spec.checks_text(),
            cell(&spec.default),
            cell(node_value),
            spec.description.replace('|', "\\|"),
            read_only
        ));
    }
    out
}
