//! Tests of the SVG document: well-formed (quick-xml reads it) and the geometry in view.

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

/// Checks well-formedness with quick-xml (one root, properly nested and closed tags, quoted
/// attributes, only XML's own entities) and returns every start/empty tag in document order.
fn parse_xml(doc: &str) -> Vec<Tag> {
    use quick_xml::events::{BytesStart, Event};
    let tag = |e: &BytesStart<'_>| Tag {
        name: String::from_utf8(e.name().as_ref().to_vec()).expect("UTF-8 tag name"),
        attrs: e
            .attributes()
            .with_checks(true)
            .map(|a| {
                let a = a.unwrap_or_else(|err| panic!("bad attribute: {err}"));
                let key = String::from_utf8(a.key.as_ref().to_vec()).expect("UTF-8 key");
                let value = a.unescape_value().expect("escaped value").into_owned();
                (key, value)
            })
            .collect(),
    };
    let mut reader = quick_xml::Reader::from_str(doc);
    let (mut tags, mut depth, mut roots) = (Vec::new(), 0usize, 0usize);
    loop {
        let event = reader
            .read_event()
            .unwrap_or_else(|e| panic!("not well-formed at {}: {e}", reader.buffer_position()));
        match event {
            Event::Start(e) | Event::Empty(e) if depth == 0 && roots > 0 => {
                panic!("a second root element <{}>", tag(&e).name)
            }
            Event::Start(e) => {
                roots += usize::from(depth == 0);
                depth += 1;
                tags.push(tag(&e));
            }
            Event::Empty(e) => {
                roots += usize::from(depth == 0);
                tags.push(tag(&e));
            }
            Event::End(_) => depth -= 1,
            Event::Text(t) => assert!(
                depth > 0 || t.as_ref().iter().all(u8::is_ascii_whitespace),
                "text outside the root element"
            ),
            Event::GeneralRef(r) => {
                let name = r.decode().expect("UTF-8 entity");
                assert!(
                    r.is_char_ref() || ["amp", "lt", "gt", "quot", "apos"].contains(&&*name),
                    "bad entity &{name};"
                );
            }
            Event::Eof => break,
            _ => {}
        }
    }
    assert_eq!(depth, 0, "unclosed elements");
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

#[test]
#[should_panic(expected = "not well-formed")]
fn the_checker_refuses_a_mismatched_end_tag() {
    parse_xml("<svg><g></svg>");
}

#[test]
#[should_panic(expected = "bad entity")]
fn the_checker_refuses_an_entity_xml_does_not_define() {
    parse_xml("<svg><text>&nbsp;</text></svg>");
}
