//! Validation of incoming messages into core data.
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

use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::Vector2;

use super::msgs::{JointState, Marker, MarkerArray, PointStamped};
use crate::{Error, Obstacle};

/// Namespace of the obstacles that come from the parameters.
pub const CONFIG_NS: &str = "config";
/// Namespace (id 0) of the obstacle set through `/obstacle`.
pub const POINT_NS: &str = "obstacle";
/// At most this many obstacles are kept (protects the loop's timing).
pub const MAX_OBSTACLES: usize = 64;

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

/// A goal from a `/goal` PointStamped; `bool` as in [`check_frame`].
pub fn goal_from_point(msg: &PointStamped, base: &str) -> Result<(Vector2<f64>, bool), Error> {
    let empty = check_frame("/goal header.frame_id", &msg.header.frame_id, base)?;
    let g = finite_xy("/goal point", msg.point.x, msg.point.y)?;
    Ok((g, empty))
}

/// One stored obstacle (the influence radius is applied when the set is used).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleEntry {
    /// Centre [m].
    pub center: Vector2<f64>,
    /// Body radius [m].
    pub radius: f64,
    /// Centre velocity estimated from successive updates [m/s].
    pub velocity: Vector2<f64>,
    /// Stable small integer used as the marker id of this obstacle.
    pub slot: i32,
    updated: Option<Instant>,
}

/// The obstacles currently in force, keyed by (ns, id).
#[derive(Debug, Clone, Default)]
pub struct ObstacleSet {
    entries: BTreeMap<(String, i32), ObstacleEntry>,
    next_slot: i32,
    /// Bumped on every change.
    pub generation: u64,
}

impl ObstacleSet {
    /// Number of obstacles.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Adds or moves the obstacle `(ns, id)`. `now` (if given) drives the velocity estimate.
    pub fn upsert(
        &mut self,
        ns: &str,
        id: i32,
        center: Vector2<f64>,
        radius: f64,
        now: Option<Instant>,
    ) -> Result<(), Error> {
        let key = (ns.to_string(), id);
        if let Some(e) = self.entries.get_mut(&key) {
            let mut velocity = Vector2::zeros();
            if let (Some(t0), Some(t1)) = (e.updated, now) {
                let dt = t1.duration_since(t0).as_secs_f64();
                if (0.005..1.0).contains(&dt) {
                    let v = (center - e.center) / dt;
                    // light smoothing against arrival jitter
                    velocity = 0.5 * e.velocity + 0.5 * v;
                }
            }
            e.center = center;
            e.radius = radius;
            e.velocity = velocity;
            e.updated = now;
        } else {
            if self.entries.len() >= MAX_OBSTACLES {
                return Err(Error::input(
                    "/obstacles",
                    format!("at most {MAX_OBSTACLES} obstacles; ({ns}, {id}) ignored"),
                ));
            }
            let slot = self.next_slot;
            self.next_slot += 1;
            self.entries.insert(
                key,
                ObstacleEntry {
                    center,
                    radius,
                    velocity: Vector2::zeros(),
                    slot,
                    updated: now,
                },
            );
        }
        self.generation += 1;
        Ok(())
    }

    /// Removes `(ns, id)`; whether it existed.
    pub fn remove(&mut self, ns: &str, id: i32) -> bool {
        let removed = self.entries.remove(&(ns.to_string(), id)).is_some();
        if removed {
            self.generation += 1;
        }
        removed
    }

    /// Removes every obstacle of `ns`, or all of them when `ns` is empty.
    pub fn clear_ns(&mut self, ns: &str) {
        let before = self.entries.len();
        if ns.is_empty() {
            self.entries.clear();
        } else {
            self.entries.retain(|(n, _), _| n != ns);
        }
        if self.entries.len() != before {
            self.generation += 1;
        }
    }

    /// Replaces the configured obstacles (ns [`CONFIG_NS`]) by `obstacles`.
    pub fn set_config(&mut self, obstacles: &[Obstacle]) {
        self.clear_ns(CONFIG_NS);
        for (i, o) in obstacles.iter().enumerate() {
            // The config's own velocity is kept (upsert estimates none for new entries).
            if self
                .upsert(CONFIG_NS, i as i32, o.center, o.radius, None)
                .is_ok()
            {
                if let Some(e) = self.entries.get_mut(&(CONFIG_NS.to_string(), i as i32)) {
                    e.velocity = o.velocity;
                }
            }
        }
        self.generation += 1;
    }

    /// The obstacles with the given influence radius, in key order, with their slots.
    pub fn materialize(&self, influence: f64, out: &mut Vec<(i32, Obstacle)>) {
        out.clear();
        out.extend(self.entries.values().map(|e| {
            (
                e.slot,
                Obstacle {
                    center: e.center,
                    radius: e.radius,
                    influence,
                    velocity: e.velocity,
                },
            )
        }));
    }

    /// Applies one `/obstacle` PointStamped (a point obstacle, ns [`POINT_NS`] id 0).
    pub fn apply_point(
        &mut self,
        msg: &PointStamped,
        base: &str,
        now: Instant,
    ) -> Result<bool, Error> {
        let empty = check_frame("/obstacle header.frame_id", &msg.header.frame_id, base)?;
        let c = finite_xy("/obstacle point", msg.point.x, msg.point.y)?;
        self.upsert(POINT_NS, 0, c, 0.0, Some(now))?;
        Ok(empty)
    }

    /// Applies a `/obstacles` MarkerArray; returns one error per rejected marker (the rest
    /// applied) and whether any marker had an empty frame.
    pub fn apply_markers(
        &mut self,
        msg: &MarkerArray,
        base: &str,
        now: Instant,
    ) -> (Vec<Error>, bool) {
        let mut errors = Vec::new();
        let mut empty_frame = false;
        if msg.markers.is_empty() {
            errors.push(Error::input(
                "/obstacles markers",
                "empty MarkerArray; nothing changed",
            ));
        }
        for (i, m) in msg.markers.iter().enumerate() {
            match self.apply_marker(i, m, base, now) {
                Ok(e) => empty_frame |= e,
                Err(e) => errors.push(e),
            }
        }
        (errors, empty_frame)
    }

    fn apply_marker(
        &mut self,
        index: usize,
        m: &Marker,
        base: &str,
        now: Instant,
    ) -> Result<bool, Error> {
        let field = |f: &str| {
            format!(
                "/obstacles markers[{index}] (ns '{}', id {}) {f}",
                m.ns, m.id
            )
        };
        match m.action {
            Marker::DELETEALL => {
                self.clear_ns(&m.ns);
                Ok(false)
            }
            Marker::DELETE => {
                if !self.remove(&m.ns, m.id) {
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
                self.upsert(&m.ns, m.id, c, d / 2.0, Some(now))?;
                Ok(empty)
            }
            other => Err(Error::input(
                field("action"),
                format!("action {other} is not ADD/MODIFY (0), DELETE (2) or DELETEALL (3)"),
            )),
        }
    }
}

/// The configured joints' positions from a JointState: joints matched by name (order
/// free, extra joints ignored); every configured joint must be present and finite.
pub fn joint_positions(
    msg: &JointState,
    joint_names: &[String],
    out: &mut [f64],
) -> Result<(), Error> {
    if msg.position.len() != msg.name.len() {
        return Err(Error::input(
            "/joint_states position",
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
                "/joint_states name",
                format!("joint '{joint}' missing; message ignored"),
            ));
        };
        let v = msg.position[k];
        if !v.is_finite() {
            return Err(Error::input(
                format!("/joint_states position[{joint}]"),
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

    fn ps(frame: &str, x: f64, y: f64) -> PointStamped {
        PointStamped {
            header: Header::new(Default::default(), frame),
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
            goal_from_point(&ps("base_link", 1.0, 2.0), "base_link").unwrap(),
            (Vector2::new(1.0, 2.0), false)
        );
        assert!(goal_from_point(&ps("", 1.0, 2.0), "base_link").unwrap().1);
        assert!(goal_from_point(&ps("world", 1.0, 2.0), "base_link").is_err());
        assert!(goal_from_point(&ps("base_link", f64::NAN, 2.0), "base_link").is_err());
        assert!(goal_from_point(&ps("base_link", 1.0, f64::INFINITY), "base_link").is_err());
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
        let (errors, _) = set.apply_markers(&arr, "base_link", now);
        assert_eq!(errors.len(), 2);
        assert_eq!(set.len(), 2);
        let mut out = Vec::new();
        set.materialize(0.3, &mut out);
        assert_eq!(out[0].1.radius, 0.2);
        assert_eq!(out[0].1.influence, 0.3);
        let slot = out[0].0;
        // MODIFY keeps the slot
        set.apply_markers(
            &MarkerArray {
                markers: vec![marker("a", 1, Marker::MODIFY, Marker::SPHERE, 1.5, 0.4)],
            },
            "base_link",
            now,
        );
        set.materialize(0.3, &mut out);
        assert_eq!(out[0].0, slot);
        assert_eq!(out[0].1.center.x, 1.5);
        set.apply_markers(
            &MarkerArray {
                markers: vec![marker("a", 1, Marker::DELETE, 0, 0.0, 0.0)],
            },
            "base_link",
            now,
        );
        assert_eq!(set.len(), 1);
        set.upsert(CONFIG_NS, 0, Vector2::new(0.0, 1.0), 0.0, None)
            .unwrap();
        set.apply_markers(
            &MarkerArray {
                markers: vec![marker("a", 0, Marker::DELETEALL, 0, 0.0, 0.0)],
            },
            "base_link",
            now,
        );
        assert_eq!(set.len(), 1);
        set.apply_markers(
            &MarkerArray {
                markers: vec![marker("", 0, Marker::DELETEALL, 0, 0.0, 0.0)],
            },
            "base_link",
            now,
        );
        assert!(set.is_empty());
        let (errors, _) = set.apply_markers(&MarkerArray::default(), "base_link", now);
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
        joint_positions(&msg, &names, &mut q).unwrap();
        assert_eq!(q, [1.0, 2.0]);
        let bad = JointState {
            name: vec!["j1".into()],
            position: vec![1.0],
            ..Default::default()
        };
        assert!(joint_positions(&bad, &names, &mut q).is_err());
    }
}
