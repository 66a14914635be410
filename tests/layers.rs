//! The layers of `src/` (docs/architecture.md): every import runs down.
//!
//! Two rules, read from the source text (no build needed):
//! 1. a module tree (a top-level module of the library: `controller/`, `node/`, `arm.rs`,
//!    ...) imports only trees of a lower layer in [`LAYERS`];
//! 2. inside a tree, the files' imports form no circle.
//!
//! An import is a `use` or a `crate::`/`super::` path in code (comments are skipped). A
//! `pub use` is a module's re-export, its API rather than a dependency, so it is not an
//! arrow (`controller/mod.rs` re-exports `Pipeline` from `pipeline.rs`, which uses the
//! types `mod.rs` defines). Test code counts like any other code.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The library's module trees, lowest layer first: a tree may import the trees of any
/// layer below its own, none of its own layer or above. Keep docs/architecture.md equal.
const LAYERS: &[&[&str]] = &[
    &["error", "xml", "linalg", "share"],
    &["arm", "rcl"],
    &["kinematics"],
    &["geometry", "dynamics"],
    &["urdf", "swept", "tracking", "render"],
    &["controller"],
    &["config"],
    &["sim"],
    &["study", "compare"],
    &["node"],
];

/// A source file: its module path (`["controller", "safety"]` for `safety/mod.rs`) and its
/// code with comments removed.
struct Source {
    module: Vec<String>,
    code: String,
}

fn strip_comments(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            // `//` inside a string literal is rare in this code base; a URL in a string
            // would only hide a path after it on that line.
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn sources() -> Vec<Source> {
    let src = common::root().join("src");
    let mut out = Vec::new();
    let mut dirs = vec![src.clone()];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let rel = path.strip_prefix(&src).unwrap();
                let mut module: Vec<String> = rel
                    .with_extension("")
                    .iter()
                    .map(|c| c.to_string_lossy().into_owned())
                    .collect();
                if module.last().is_some_and(|m| m == "mod") {
                    module.pop();
                }
                // The binary's own modules (main.rs, cli/) sit above the library.
                if module == ["lib"] || module == ["main"] || module[0] == "cli" {
                    continue;
                }
                let code = strip_comments(&std::fs::read_to_string(&path).unwrap());
                out.push(Source { module, code });
            }
        }
    }
    out
}

/// `lib.rs`'s flat re-exports: item name → the tree it comes from.
fn root_reexports(root: &Path) -> BTreeMap<String, String> {
    let lib = strip_comments(&std::fs::read_to_string(root.join("src/lib.rs")).unwrap());
    let mut map = BTreeMap::new();
    for stmt in lib.split(';') {
        let stmt = stmt.trim();
        let Some(rest) = stmt.strip_prefix("pub use ") else {
            continue;
        };
        let Some((tree, items)) = rest.split_once("::") else {
            continue;
        };
        for item in items.split(|c: char| !(c.is_alphanumeric() || c == '_')) {
            if !item.is_empty() {
                map.insert(item.to_string(), tree.to_string());
            }
        }
    }
    map
}

/// Every path the code imports, as written from its first segment (`crate::a::b`,
/// `super::x`, `self::y`), with `use` groups expanded; `pub use` lines are skipped.
fn imported_paths(code: &str) -> Vec<Vec<String>> {
    let mut paths = Vec::new();
    // The code without its `use` statements, for the inline paths below.
    let mut rest = String::new();
    for stmt in code.split_inclusive(';') {
        let trimmed = stmt.trim_start();
        // Attributes (`#[cfg(test)]`) may precede an item on its line.
        let item = trimmed.rsplit(']').next().unwrap_or(trimmed).trim_start();
        if let Some(tree) = item.strip_prefix("use ") {
            expand_group("", tree.trim_end_matches(';').trim(), &mut paths);
        } else if !(item.starts_with("pub use ") || item.starts_with("pub(crate) use ")) {
            rest.push_str(stmt);
        }
    }
    // Paths used inline: `crate::x::f()`, `super::y::Z`.
    for (i, _) in rest
        .match_indices("crate::")
        .chain(rest.match_indices("super::"))
    {
        if i > 0 && rest[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let path: String = rest[i..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
            .collect();
        paths.push(split_path(&path));
    }
    paths
        .into_iter()
        .filter(|p| p.len() > 1 && matches!(p[0].as_str(), "crate" | "super"))
        .collect()
}

fn split_path(path: &str) -> Vec<String> {
    path.split("::")
        .filter(|s| !s.is_empty())
        .map(str::to_string)
        .collect()
}

/// `prefix::{a, b::{c, d}, e as f}` into its paths.
fn expand_group(prefix: &str, tree: &str, out: &mut Vec<Vec<String>>) {
    let tree = tree.trim();
    if let Some(open) = tree.find('{') {
        let head = format!("{prefix}{}", &tree[..open]);
        let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
        let mut depth = 0;
        let mut start = 0;
        for (i, c) in inner.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    expand_group(&head, &inner[start..i], out);
                    start = i + 1;
                }
                _ => {}
            }
        }
        expand_group(&head, &inner[start..], out);
    } else if !tree.is_empty() {
        let name = tree.split(" as ").next().unwrap().trim();
        out.push(split_path(&format!("{prefix}{name}")));
    }
}

/// The module an import path lands in: the longest prefix that is a file's module.
fn resolve(
    from: &[String],
    path: &[String],
    modules: &BTreeSet<Vec<String>>,
    reexports: &BTreeMap<String, String>,
) -> Option<Vec<String>> {
    let mut abs: Vec<String> = match path[0].as_str() {
        "crate" => Vec::new(),
        "super" => {
            // `super` of a file's module is its parent; of an inline `mod tests` in that
            // file it is the file itself, which the prefix search below also finds.
            let mut m = from.to_vec();
            m.pop();
            m
        }
        _ => return None,
    };
    let mut rest = &path[1..];
    while rest.first().is_some_and(|s| s == "super") {
        abs.pop();
        rest = &rest[1..];
    }
    if path[0] == "crate" {
        if let Some(first) = rest.first() {
            if !modules.iter().any(|m| m[0] == *first) {
                // An item re-exported at the crate root.
                return reexports.get(first).map(|t| vec![t.clone()]);
            }
        }
    }
    abs.extend(rest.iter().cloned());
    (1..=abs.len())
        .rev()
        .map(|n| abs[..n].to_vec())
        .find(|m| modules.contains(m))
}

fn layer_of(tree: &str) -> usize {
    LAYERS
        .iter()
        .position(|l| l.contains(&tree))
        .unwrap_or_else(|| panic!("module tree `{tree}` is in no layer of tests/layers.rs"))
}

/// Every arrow between two different files, with the path that makes it.
fn arrows() -> Vec<(Vec<String>, Vec<String>, String)> {
    let root = common::root();
    let sources = sources();
    let modules: BTreeSet<Vec<String>> = sources.iter().map(|s| s.module.clone()).collect();
    let reexports = root_reexports(&root);
    let mut out = Vec::new();
    for s in &sources {
        for path in imported_paths(&s.code) {
            if let Some(to) = resolve(&s.module, &path, &modules, &reexports) {
                if to != s.module {
                    out.push((s.module.clone(), to, path.join("::")));
                }
            }
        }
    }
    out
}

#[test]
fn every_module_tree_imports_only_lower_layers() {
    let mut upward = BTreeSet::new();
    for (from, to, path) in arrows() {
        if from[0] != to[0] && layer_of(&from[0]) <= layer_of(&to[0]) {
            upward.insert(format!("{} -> {} ({path})", from.join("/"), to.join("/")));
        }
    }
    assert!(
        upward.is_empty(),
        "imports that do not run down the layers:\n{}",
        upward.into_iter().collect::<Vec<_>>().join("\n")
    );
}

#[test]
fn no_import_circle_inside_a_tree() {
    let mut graph: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (from, to, _) in arrows() {
        if from[0] == to[0] {
            graph.entry(from).or_default().insert(to);
        }
    }
    // Depth-first search; a grey node met again closes a circle.
    fn visit(
        n: &Vec<String>,
        graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        colour: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
        circles: &mut Vec<String>,
    ) {
        colour.insert(n.clone(), 1);
        stack.push(n.clone());
        for m in graph.get(n).into_iter().flatten() {
            match colour.get(m).copied().unwrap_or(0) {
                0 => visit(m, graph, colour, stack, circles),
                1 => {
                    let at = stack.iter().position(|s| s == m).unwrap();
                    let ring: Vec<String> = stack[at..].iter().map(|s| s.join("/")).collect();
                    circles.push(format!("{} -> {}", ring.join(" -> "), m.join("/")));
                }
                _ => {}
            }
        }
        stack.pop();
        colour.insert(n.clone(), 2);
    }
    let (mut colour, mut circles) = (BTreeMap::new(), Vec::new());
    for n in graph.keys() {
        if !colour.contains_key(n) {
            visit(n, &graph, &mut colour, &mut Vec::new(), &mut circles);
        }
    }
    assert!(
        circles.is_empty(),
        "import circles:\n{}",
        circles.join("\n")
    );
}

#[test]
fn the_checker_sees_imports_and_groups() {
    // So the two rules above cannot pass by reading nothing.
    let paths = imported_paths(
        "use crate::{arm::ArmModel, controller::{stages::Limits, Pipeline}};\n\
         pub use super::x::Y;\nfn f() { crate::geometry::closest(); }",
    );
    let shown: Vec<String> = paths.iter().map(|p| p.join("::")).collect();
    assert!(
        shown.contains(&"crate::arm::ArmModel".to_string()),
        "{shown:?}"
    );
    assert!(shown.contains(&"crate::controller::stages::Limits".to_string()));
    assert!(shown.contains(&"crate::geometry::closest".to_string()));
    assert!(
        !shown.iter().any(|p| p.starts_with("super::x")),
        "{shown:?}"
    );
    assert!(arrows().len() > 100, "only {} arrows found", arrows().len());
}
