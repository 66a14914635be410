//! Tests of the SVG document: a small well-formedness checker and the geometry in view.

use super::*;
use crate::geometry::Obstacle;
use crate::render::tests::{demo_run, picture};

/// A start or empty-element tag: its name and attributes.
struct Tag {
    name: String,
    attrs: Vec<(String, String)>,
}

impl Tag {
    fn get(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// Checks well-formedness (one root, properly nested and closed tags, quoted
/// attributes, escaped text) and returns every start/empty tag in document order.
fn parse_xml(doc: &str) -> Vec<Tag> {
    let mut tags = Vec::new();
    let mut stack: Vec<String> = Vec::new();
    let mut roots = 0;
    let mut rest = doc;
    while let Some(open) = rest.find('<') {
        let text = &rest[..open];
        assert!(!text.contains('>'), "stray '>' in text {text:?}");
        for (i, _) in text.match_indices('&') {
            let entity = &text[i..text[i..].find(';').map_or(text.len(), |e| i + e + 1)];
            assert!(
                ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;"].contains(&entity),
                "bad entity {entity:?}"
            );
        }
        let close = rest[open..].find('>').expect("unclosed tag") + open;
        let tag = &rest[open + 1..close];
        rest = &rest[close + 1..];
        if let Some(pi) = tag.strip_prefix('?') {
            assert!(pi.ends_with('?'), "bad processing instruction {tag:?}");
            continue;
        }
        if let Some(end) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(end.trim()),
                "mismatched </{end}>"
            );
            continue;
        }
        let empty = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let name_end = body.find(char::is_whitespace).unwrap_or(body.len());
        let name = body[..name_end].to_string();
        assert!(
            !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-'),
            "bad tag name in {tag:?}"
        );
        let mut attrs = Vec::new();
        let mut a = body[name_end..].trim_start();
        while !a.is_empty() {
            let eq = a
                .find("=\"")
                .unwrap_or_else(|| panic!("bad attribute in {tag:?}"));
            let key = a[..eq].to_string();
            assert!(
                key.chars().all(|c| c.is_ascii_alphanumeric() || c == '-'),
                "bad attribute name {key:?}"
            );
            let v = &a[eq + 2..];
            let end = v.find('"').expect("unterminated attribute value");
            assert!(!v[..end].contains('<'), "'<' in attribute value");
            attrs.push((key, v[..end].to_string()));
            a = v[end + 1..].trim_start();
        }
        if stack.is_empty() {
            roots += 1;
        }
        if !empty {
            stack.push(name.clone());
        }
        tags.push(Tag { name, attrs });
    }
    assert!(rest.trim().is_empty(), "text after the root element");
    assert!(stack.is_empty(), "unclosed elements {stack:?}");
    assert_eq!(roots, 1, "exactly one root element");
    tags
}

fn count(tags: &[Tag], name: &str, class: &str) -> usize {
    tags.iter()
        .filter(|t| t.name == name && t.get("class") == Some(class))
        .count()
}

fn numbers(v: &str) -> Vec<f64> {
    v.split([',', ' ', '(', ')'])
        .filter(|t| {
            !t.is_empty()
                && t.chars()
                    .next()
                    .is_some_and(|c| c.is_ascii_digit() || c == '-')
        })
        .map(|t| {
            t.parse::<f64>()
                .unwrap_or_else(|_| panic!("not a number: {t:?}"))
        })
        .collect()
}

/// Checks that no number in the document is NaN or infinite and that every world point
/// (line ends, circle centres, polyline/polygon corners) lands inside the view box.
fn check_geometry(doc: &str, tags: &[Tag]) {
    for word in doc.split(|c: char| !c.is_ascii_alphanumeric()) {
        assert!(
            !["nan", "inf", "infinity"].contains(&word.to_ascii_lowercase().as_str()),
            "non-finite number in the SVG"
        );
    }
    let root = &tags[0];
    let vb = numbers(root.get("viewBox").unwrap());
    let (w, h) = (vb[2], vb[3]);
    assert!(vb[0] == 0.0 && vb[1] == 0.0 && w > 100.0 && h > 100.0);
    let world = tags
        .iter()
        .find(|t| t.get("class") == Some("world"))
        .unwrap();
    let m = numbers(world.get("transform").unwrap().trim_start_matches("matrix"));
    assert_eq!(m.len(), 6);
    let inside = |x: f64, y: f64| {
        let (px, py) = (m[0] * x + m[2] * y + m[4], m[1] * x + m[3] * y + m[5]);
        assert!(
            px.is_finite() && py.is_finite() && (0.0..=w).contains(&px) && (0.0..=h).contains(&py),
            "world point ({x}, {y}) -> ({px}, {py}) outside the {w}x{h} view box"
        );
    };
    let mut checked = 0;
    for t in tags {
        let num = |k: &str| t.get(k).map(|v| v.parse::<f64>().unwrap());
        match t.name.as_str() {
            "line" if t.get("class") == Some("link") => {
                inside(num("x1").unwrap(), num("y1").unwrap());
                inside(num("x2").unwrap(), num("y2").unwrap());
                checked += 2;
            }
            "circle" if t.get("class").is_some() => {
                inside(num("cx").unwrap(), num("cy").unwrap());
                checked += 1;
            }
            "polyline" | "polygon" if t.get("class").is_some() => {
                let v = numbers(t.get("points").unwrap());
                for p in v.chunks(2) {
                    inside(p[0], p[1]);
                    checked += 1;
                }
            }
            _ => {}
        }
    }
    assert!(checked > 0);
}

#[test]
fn svg_is_well_formed_with_one_element_per_link_joint_and_tool() {
    let (arm, traj, obs) = demo_run(40);
    let pic = picture(&arm, &traj, &obs);
    for poses in [1, 2, 5, 40, 1000] {
        let doc = svg_string(&pic, poses);
        let tags = parse_xml(&doc);
        assert_eq!(tags[0].name, "svg");
        let shown = poses.clamp(2, 40);
        assert_eq!(count(&tags, "g", "pose"), shown);
        assert_eq!(count(&tags, "line", "link"), shown * 8);
        assert_eq!(count(&tags, "circle", "joint"), shown * 8);
        assert_eq!(count(&tags, "polygon", "tool"), shown);
        assert_eq!(count(&tags, "polyline", "path"), 1);
        assert_eq!(count(&tags, "circle", "goal"), 1);
        assert_eq!(count(&tags, "circle", "obstacle"), 1);
        assert_eq!(count(&tags, "circle", "influence"), 1);
        assert!(doc.contains("test &lt;run&gt; &amp; friends"));
        check_geometry(&doc, &tags);
        // The goal itself lies in the view.
        let goal = tags
            .iter()
            .find(|t| t.get("class") == Some("goal"))
            .unwrap();
        assert_eq!(goal.get("cx"), Some("3"));
        assert_eq!(goal.get("cy"), Some("1"));
    }
}

#[test]
fn huge_and_non_finite_joint_values_give_finite_output() {
    let (arm, mut traj, _) = demo_run(30);
    for (k, q) in traj.iter_mut().enumerate().skip(10) {
        q[k % 8] += if k % 2 == 0 { 1e13 } else { -3.7e13 };
    }
    traj[20][3] = f64::NAN;
    traj[21][5] = f64::INFINITY;
    // A disc obstacle plus ones that cannot be drawn.
    let obs = [
        Obstacle::disc(-1.0, 3.0, 0.4, 0.25),
        Obstacle::point(f64::NAN, 1.0, 0.3),
        Obstacle::point(1e300, 1.0, 0.3),
    ];
    let pic = picture(&arm, &traj, &obs);
    let doc = svg_string(&pic, 30);
    let tags = parse_xml(&doc);
    check_geometry(&doc, &tags);
    assert_eq!(
        count(&tags, "g", "pose"),
        28,
        "the two non-finite steps are skipped"
    );
    assert_eq!(count(&tags, "circle", "obstacle"), 1);
    assert!(doc.contains("28 poses shown"));
}

#[test]
fn single_step_and_no_obstacles() {
    let (arm, traj, _) = demo_run(2);
    let pic = picture(&arm, &traj[..1], &[]);
    let doc = svg_string(&pic, 10);
    let tags = parse_xml(&doc);
    assert_eq!(count(&tags, "line", "link"), 8);
    assert_eq!(count(&tags, "polyline", "path"), 0);
    assert_eq!(count(&tags, "circle", "influence"), 0);
    check_geometry(&doc, &tags);
}

#[test]
fn write_svg_writes_the_file_and_rejects_an_empty_trajectory() {
    let (arm, traj, obs) = demo_run(20);
    let path = std::env::temp_dir().join(format!("arm8r-render-{}.svg", std::process::id()));
    write_svg(&path, &picture(&arm, &traj, &obs), 4).unwrap();
    let doc = std::fs::read_to_string(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(count(&parse_xml(&doc), "g", "pose"), 4);

    let err = write_svg(&path, &picture(&arm, &[], &obs), 4).unwrap_err();
    assert_eq!(err.subject(), Some("trajectory"));
    assert!(!path.exists());
    let bad = Path::new("/nonexistent-dir/x.svg");
    let err = write_svg(bad, &picture(&arm, &traj, &obs), 4).unwrap_err();
    assert_eq!(err.subject(), Some("/nonexistent-dir/x.svg"));
}
