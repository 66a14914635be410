//! Decoding of incoming messages into core data and core calls: goals, joint positions, and
//! obstacle updates applied to the core's [`ObstacleSet`] (which does the tracking).
//!
//! Rules (documented in README.md, "Input rules"):
//! - Frames: `header.frame_id` must be the arm's base frame (`base_link`) or empty; an
//!   empty frame is taken as the base frame (warned about once per topic); any other frame
//!   rejects the message (there is no TF in this node).
//! - Numbers: x and y must be finite; z is ignored whatever it is.
//! - `/obstacles` MarkerArray: markers are handled one by one in order, like RViz does: a
//!   bad marker is skipped with a warning, the good ones in the same array still apply.
//!   SPHERE (2) and CYLINDER (3) with ADD/MODIFY (0) add or move the obstacle keyed by
//!   (ns, id), radius = scale.x / 2; DELETE (2) removes (ns, id); DELETEALL (3) removes
//!   every obstacle of `ns`, or every obstacle at all when `ns` is empty (including the
//!   configured ones, ns `config`, and the `/obstacle` one, ns `obstacle`).
//! - The influence radius is not part of an obstacle's message: every obstacle uses the
//!   current `influence_radius` parameter.

use std::time::Instant;

use nalgebra::Vector2;

use super::msgs::{JointState, Marker, MarkerArray, PointStamped, PoseStamped};
use crate::{Error, ObstacleSet, POINT_NS};

/// Checks a message's frame; `Ok(true)` when the frame was empty (taken as the base).
pub fn check_frame(field: &str, frame_id: &str, base: &str) -> Result<bool, Error> {
    let trimmed = frame_id.trim_start_matches('/');
    if trimmed.is_empty() {
        Ok(true)
    } else if trimmed == base {
        Ok(false)
    } else {
        Err(Error::input(
            field,
            format!("frame_id '{frame_id}' is not '{base}' (no TF here); message ignored"),
        ))
    }
}

fn finite_xy(field: &str, x: f64, y: f64) -> Result<Vector2<f64>, Error> {
    if x.is_finite() && y.is_finite() {
        Ok(Vector2::new(x, y))
    } else {
        Err(Error::input(
            field,
            format!("coordinates must be finite, got ({x}, {y}); message ignored"),
        ))
    }
}

/// A goal from a PointStamped on `topic` (`goal` or `clicked_point`, resolved); `bool`
/// as in [`check_frame`].
pub fn goal_from_point(
    topic: &str,
    msg: &PointStamped,
    base: &str,
) -> Result<(Vector2<f64>, bool), Error> {
    let empty = check_frame(
        &format!("{topic} header.frame_id"),
        &msg.header.frame_id,
        base,
    )?;
    let g = finite_xy(&format!("{topic} point"), msg.point.x, msg.point.y)?;
    Ok((g, empty))
}

/// A goal from a PoseStamped on `topic` (`goal_pose`, RViz's 2D Goal Pose): the
/// position under the same rules as a point; the orientation is ignored, as z is.
pub fn goal_from_pose(
    topic: &str,
    msg: &PoseStamped,
    base: &str,
) -> Result<(Vector2<f64>, bool), Error> {
    let empty = check_frame(
        &format!("{topic} header.frame_id"),
        &msg.header.frame_id,
        base,
    )?;
    let p = msg.pose.position;
    let g = finite_xy(&format!("{topic} pose.position"), p.x, p.y)?;
    Ok((g, empty))
}

/// Applies one PointStamped of the `obstacle` topic (`topic`, resolved): the point
/// obstacle (ns [`POINT_NS`], id 0). Returns whether the frame was empty.
pub fn apply_point(
    topic: &str,
    set: &mut ObstacleSet,
    msg: &PointStamped,
    base: &str,
    now: Instant,
) -> Result<bool, Error> {
    let empty = check_frame(
        &format!("{topic} header.frame_id"),
        &msg.header.frame_id,
        base,
    )?;
    let c = finite_xy(&format!("{topic} point"), msg.point.x, msg.point.y)?;
    set.upsert(POINT_NS, 0, c, 0.0, Some(now))?;
    Ok(empty)
}

/// Applies a MarkerArray of the `obstacles` topic (`topic`, resolved); returns one error
/// per rejected marker (the rest applied) and whether any marker had an empty frame.
pub fn apply_markers(
    topic: &str,
    set: &mut ObstacleSet,
    msg: &MarkerArray,
    base: &str,
    now: Instant,
) -> (Vec<Error>, bool) {
    let mut errors = Vec::new();
    let mut empty_frame = false;
    if msg.markers.is_empty() {
        errors.push(Error::input(
            format!("{topic} markers"),
            "empty MarkerArray; nothing changed",
        ));
    }
    for (i, m) in msg.markers.iter().enumerate() {
        match apply_marker(topic, set, i, m, base, now) {
            Ok(e) => empty_frame |= e,
            Err(e) => errors.push(e),
        }
    }
    (errors, empty_frame)
}

fn apply_marker(
    topic: &str,
    set: &mut ObstacleSet,
    index: usize,
    m: &Marker,
    base: &str,
    now: Instant,
) -> Result<bool, Error> {
    let field = |f: &str| format!("{topic} markers[{index}] (ns '{}', id {}) {f}", m.ns, m.id);
    match m.action {
        Marker::DELETEALL => {
            set.clear_ns(&m.ns);
            Ok(false)
        }
        Marker::DELETE => {
            if !set.remove(&m.ns, m.id) {
                tracing::debug!("DELETE of unknown obstacle ({}, {})", m.ns, m.id);
            }
            Ok(false)
        }
        Marker::ADD => {
            if m.r#type != Marker::SPHERE && m.r#type != Marker::CYLINDER {
                return Err(Error::input(
                    field("type"),
                    format!(
                        "type {} is not SPHERE (2) or CYLINDER (3); marker ignored",
                        m.r#type
                    ),
                ));
            }
            let empty = check_frame(&field("header.frame_id"), &m.header.frame_id, base)?;
            let c = finite_xy(
                &field("pose.position"),
                m.pose.position.x,
                m.pose.position.y,
            )?;
            let d = m.scale.x;
            if !(d.is_finite() && d >= 0.0) {
                return Err(Error::input(
                    field("scale.x"),
                    format!("diameter must be finite and >= 0, got {d}; marker ignored"),
                ));
            }
            set.upsert(&m.ns, m.id, c, d / 2.0, Some(now))?;
            Ok(empty)
        }
        other => Err(Error::input(
            field("action"),
            format!("action {other} is not ADD/MODIFY (0), DELETE (2) or DELETEALL (3)"),
        )),
    }
}
/// The configured joints' positions from a JointState: joints matched by name (order
/// free, extra joints ignored); every configured joint must be present and finite.
pub fn joint_positions(
    topic: &str,
    msg: &JointState,
    joint_names: &[String],
    out: &mut [f64],
) -> Result<(), Error> {
    if msg.position.len() != msg.name.len() {
        return Err(Error::input(
            format!("{topic} position"),
            format!(
                "{} names but {} positions; message ignored",
                msg.name.len(),
                msg.position.len()
            ),
        ));
    }
    for (slot, joint) in out.iter_mut().zip(joint_names) {
        let Some(k) = msg.name.iter().position(|n| n == joint) else {
            return Err(Error::input(
                format!("{topic} name"),
                format!("joint '{joint}' missing; message ignored"),
            ));
        };
        let v = msg.position[k];
        if !v.is_finite() {
            return Err(Error::input(
                format!("{topic} position[{joint}]"),
                format!("{v} is not finite; message ignored"),
            ));
        }
        *slot = v;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::msgs::{Header, Point, Vector3};
    use crate::CONFIG_NS;

    fn ps(frame: &str, x: f64, y: f64) -> PointStamped {
        PointStamped {
            header: Header::new(crate::node::msgs::Time::ZERO, frame),
            point: Point { x, y, z: f64::NAN },
        }
    }

    fn marker(ns: &str, id: i32, action: i32, ty: i32, x: f64, d: f64) -> Marker {
        let mut m = Marker {
            ns: ns.into(),
            id,
            action,
            r#type: ty,
            ..Default::default()
        };
        m.header.frame_id = "base_link".into();
        m.pose.position = Point::xy(x, 1.0);
        m.scale = Vector3 { x: d, y: d, z: d };
        m
    }

    #[test]
    fn goal_rules() {
        assert_eq!(
            goal_from_point("/goal", &ps("base_link", 1.0, 2.0), "base_link").unwrap(),
            (Vector2::new(1.0, 2.0), false)
        );
        assert!(
            goal_from_point("/goal", &ps("", 1.0, 2.0), "base_link")
                .unwrap()
                .1
        );
        assert!(goal_from_point("/goal", &ps("world", 1.0, 2.0), "base_link").is_err());
        assert!(goal_from_point("/goal", &ps("base_link", f64::NAN, 2.0), "base_link").is_err());
        assert!(
            goal_from_point("/goal", &ps("base_link", 1.0, f64::INFINITY), "base_link").is_err()
        );
        // Errors name the topic as resolved, e.g. in a namespace.
        let e = goal_from_point("/left/clicked_point", &ps("map", 1.0, 2.0), "base_link");
        assert!(e
            .unwrap_err()
            .to_string()
            .starts_with("/left/clicked_point header.frame_id"));
    }

    #[test]
    fn a_pose_goal_takes_the_position_and_ignores_the_orientation() {
        use crate::node::msgs::{Pose, Quaternion};
        let mut msg = PoseStamped {
            header: Header::new(crate::node::msgs::Time::ZERO, "base_link"),
            pose: Pose {
                position: Point {
                    x: 2.0,
                    y: -1.5,
                    z: 7.0,
                },
                orientation: Quaternion {
                    x: f64::NAN,
                    y: 0.0,
                    z: 1.0,
                    w: 0.0,
                },
            },
        };
        let (g, empty) = goal_from_pose("/goal_pose", &msg, "base_link").unwrap();
        assert_eq!((g, empty), (Vector2::new(2.0, -1.5), false));
        msg.header.frame_id = "map".into();
        let e = goal_from_pose("/goal_pose", &msg, "base_link").unwrap_err();
        assert!(e.to_string().contains("/goal_pose header.frame_id"), "{e}");
        msg.header.frame_id.clear();
        msg.pose.position.x = f64::INFINITY;
        let e = goal_from_pose("/goal_pose", &msg, "base_link").unwrap_err();
        assert!(e.to_string().contains("/goal_pose pose.position"), "{e}");
    }

    #[test]
    fn markers_add_modify_delete() {
        let now = Instant::now();
        let mut set = ObstacleSet::default();
        let arr = MarkerArray {
            markers: vec![
                marker("a", 1, Marker::ADD, Marker::SPHERE, 1.0, 0.4),
                marker("a", 2, Marker::ADD, Marker::CYLINDER, 2.0, 0.2),
                marker("b", 1, Marker::ADD, Marker::CUBE, 2.0, 0.2),
                marker("b", 2, Marker::ADD, Marker::SPHERE, f64::NAN, 0.2),
            ],
        };
        let (errors, _) = apply_markers("/obstacles", &mut set, &arr, "base_link", now);
        assert_eq!(errors.len(), 2);
        assert_eq!(set.len(), 2);
        let mut out = Vec::new();
        set.materialize(0.3, &mut out);
        assert_eq!(out[0].1.radius, 0.2);
        assert_eq!(out[0].1.influence, 0.3);
        let slot = out[0].0;
        // MODIFY keeps the slot
        apply_markers(
            "/obstacles",
            &mut set,
            &MarkerArray {
                markers: vec![marker("a", 1, Marker::MODIFY, Marker::SPHERE, 1.5, 0.4)],
            },
            "base_link",
            now,
        );
        set.materialize(0.3, &mut out);
        assert_eq!(out[0].0, slot);
        assert_eq!(out[0].1.center.x, 1.5);
        apply_markers(
            "/obstacles",
            &mut set,
            &MarkerArray {
                markers: vec![marker("a", 1, Marker::DELETE, 0, 0.0, 0.0)],
            },
            "base_link",
            now,
        );
        assert_eq!(set.len(), 1);
        set.upsert(CONFIG_NS, 0, Vector2::new(0.0, 1.0), 0.0, None)
            .unwrap();
        apply_markers(
            "/obstacles",
            &mut set,
            &MarkerArray {
                markers: vec![marker("a", 0, Marker::DELETEALL, 0, 0.0, 0.0)],
            },
            "base_link",
            now,
        );
        assert_eq!(set.len(), 1);
        apply_markers(
            "/obstacles",
            &mut set,
            &MarkerArray {
                markers: vec![marker("", 0, Marker::DELETEALL, 0, 0.0, 0.0)],
            },
            "base_link",
            now,
        );
        assert!(set.is_empty());
        let (errors, _) = apply_markers(
            "/obstacles",
            &mut set,
            &MarkerArray::default(),
            "base_link",
            now,
        );
        assert_eq!(errors.len(), 1);
    }

    #[test]
    fn joint_states_reorder_and_ignore_extras() {
        let names: Vec<String> = vec!["j1".into(), "j2".into()];
        let msg = JointState {
            name: vec!["extra".into(), "j2".into(), "j1".into()],
            position: vec![9.0, 2.0, 1.0],
            ..Default::default()
        };
        let mut q = [0.0; 2];
        joint_positions("/joint_states", &msg, &names, &mut q).unwrap();
        assert_eq!(q, [1.0, 2.0]);
        let bad = JointState {
            name: vec!["j1".into()],
            position: vec![1.0],
            ..Default::default()
        };
        assert!(joint_positions("/joint_states", &bad, &names, &mut q).is_err());
    }
}
