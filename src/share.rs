//! Finding the package's data files (`urdf/`, `config/`, `launch/`) wherever the node
//! runs from: a source checkout, or a colcon install, where cargo-ament-build puts the
//! binary in `<prefix>/lib/arm8r/arm8r` and the data in `<prefix>/share/arm8r/`
//! (`[package.metadata.ros] install_to_share` in Cargo.toml). [`crate::resolve_urdf`]
//! looks the `urdf` parameter up here. Plain `std`: part of the math core, so the
//! simulator finds the same files as the node.

use std::path::{Path, PathBuf};

/// The ROS package name (`package.xml`).
pub const PACKAGE: &str = "arm8r";

/// Where to look for the data file `rel` (e.g. `urdf/arm8r.urdf`), in order:
/// 1. `rel` itself (absolute, or relative to the working directory);
/// 2. for a relative `rel`, the install next to the executable `exe`:
///    `<exe>/../../share/arm8r/<rel>` (`lib/arm8r/arm8r` → `share/arm8r`);
/// 3. `<prefix>/share/arm8r/<rel>` for each prefix of `ament_prefix_path` (a sourced
///    workspace's `AMENT_PREFIX_PATH`, `:`-separated);
/// 4. the crate's source directory (a development build run from elsewhere).
///
/// # Examples
/// ```
/// use std::path::Path;
/// use arm8r::share::candidates;
/// let c = candidates(Path::new("urdf/arm8r.urdf"), Some(Path::new("/ws/install/arm8r/lib/arm8r/arm8r")), Some("/opt/ros/jazzy"));
/// assert_eq!(c[1], Path::new("/ws/install/arm8r/share/arm8r/urdf/arm8r.urdf"));
/// assert_eq!(c[2], Path::new("/opt/ros/jazzy/share/arm8r/urdf/arm8r.urdf"));
/// ```
pub fn candidates(rel: &Path, exe: Option<&Path>, ament_prefix_path: Option<&str>) -> Vec<PathBuf> {
    let mut out = vec![rel.to_path_buf()];
    if rel.is_absolute() {
        return out;
    }
    if let Some(prefix) = exe.and_then(|e| e.parent()?.parent()?.parent()) {
        out.push(prefix.join("share").join(PACKAGE).join(rel));
    }
    for prefix in ament_prefix_path
        .unwrap_or("")
        .split(':')
        .filter(|p| !p.is_empty())
    {
        out.push(Path::new(prefix).join("share").join(PACKAGE).join(rel));
    }
    out.push(Path::new(env!("CARGO_MANIFEST_DIR")).join(rel));
    out
}

/// The first of [`candidates`] that exists, for this process (its executable and
/// `AMENT_PREFIX_PATH`), or `None`.
pub fn find_data_file(rel: impl AsRef<Path>) -> Option<PathBuf> {
    let exe = std::env::current_exe().ok();
    let ament = std::env::var("AMENT_PREFIX_PATH").ok();
    candidates(rel.as_ref(), exe.as_deref(), ament.as_deref())
        .into_iter()
        .find(|p| p.is_file())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_and_absolute_paths() {
        let c = candidates(
            Path::new("config/default.yaml"),
            Some(Path::new("/i/lib/arm8r/arm8r")),
            Some("/a::/b"),
        );
        let want = [
            "config/default.yaml",
            "/i/share/arm8r/config/default.yaml",
            "/a/share/arm8r/config/default.yaml",
            "/b/share/arm8r/config/default.yaml",
        ];
        assert_eq!(&c[..4], want.map(PathBuf::from));
        assert!(c[4].ends_with("config/default.yaml") && c[4].is_absolute());
        assert_eq!(
            candidates(Path::new("/x/y.urdf"), None, Some("/a")),
            [PathBuf::from("/x/y.urdf")]
        );
    }

    #[test]
    fn finds_the_source_tree_file_from_anywhere() {
        let found = find_data_file("urdf/arm8r.urdf").expect("urdf found");
        assert!(found.is_file());
        assert!(find_data_file("urdf/no_such.urdf").is_none());
    }
}
