//! Decoding of incoming messages into core data and core calls: goals, joint positions, and
//! obstacle updates applied to the core's [`ObstacleSet`] (which does the tracking).
//!
//! Rules (documented in docs/node.md, "Input rules", and docs/hostile-input.md):
//! - Sizes first, before any other work: `frame_id`, `ns` and joint names at most
//!   [`MAX_NAME_BYTES`]; a marker's other strings and arrays (text, resources, points, ...,
//!   unused by an obstacle) at most [`MAX_MARKER_EXTRA_BYTES`] together; at most
//!   [`MAX_MARKERS_PER_MESSAGE`] markers and [`MAX_JOINT_NAMES`] joints per message. An
//!   error message quotes at most a short prefix of any string.
//! - Frames: `header.frame_id` must be the arm's base frame (`base_link`) or empty; an
//!   empty frame is taken as the base frame (warned about once per topic); any other frame
//!   rejects the message (there is no TF in this node).
//! - Numbers: x and y must be finite and within ±[`WORKSPACE_BOUND`] m (joint positions
//!   within ±[`WORKSPACE_BOUND`] rad); z is ignored whatever it is.
//! - `/obstacles` MarkerArray: markers are handled one by one in order, like RViz does: a
//!   bad marker is skipped with a warning, the good ones in the same array still apply.
//!   SPHERE (2) and CYLINDER (3) with ADD/MODIFY (0) add or move the obstacle keyed by
//!   (ns, id), radius = scale.x / 2; DELETE (2) removes (ns, id); DELETEALL (3) removes
//!   every obstacle of `ns`, or every obstacle at all when `ns` is empty (including the
//!   configured ones, ns `config`, and the `/obstacle` one, ns `obstacle`).
//! - The influence radius is not part of an obstacle's message: every obstacle uses the
//!   current `influence_radius` parameter.
//! - `/joint_states`: every configured joint present once (a name listed twice is
//!   refused), positions finite; the state's time is its `header.stamp` where that is
//!   on this clock (however old: an old stamp is a stale state), else its arrival
//!   ([`state_time`]).
//!
//! Decoding ([`stamped_point`], [`decode_markers`],
//! [`joint_positions`]) needs no shared state, so the node does it before taking its lock
//! and only applies the result under it.

use std::time::{Duration, Instant};

use nalgebra::Vector2;

use super::msgs::{JointState, Marker, MarkerArray, PointStamped, PoseStamped, Time};
use crate::error::quote;
use crate::{Error, ObstacleSet, MAX_NS_BYTES, POINT_NS, WORKSPACE_BOUND};

/// The longest `frame_id`, marker `ns` or joint name accepted [bytes]: ROS names are
/// short, and a longer one is refused before anything else is done with the message.
pub const MAX_NAME_BYTES: usize = MAX_NS_BYTES;
/// What one marker's other strings and arrays (text, texture, mesh, points, colors, uv
/// coordinates) may hold together [bytes]: an obstacle marker uses none of them.
pub const MAX_MARKER_EXTRA_BYTES: usize = 4096;
/// Markers handled per MarkerArray; the rest are refused, counted in one error.
pub const MAX_MARKERS_PER_MESSAGE: usize = 1024;
/// Joints per JointState.
pub const MAX_JOINT_NAMES: usize = 1024;
/// How far ahead of its arrival a joint state's stamp may be and still count (clock skew
/// between machines on one host or LAN).
pub const STAMP_SKEW: Duration = Duration::from_millis(50);

fn check_len(field: &str, what: &str, s: &str, max: usize) -> Result<(), Error> {
    if s.len() <= max {
        Ok(())
    } else {
        Err(Error::input(
            field,
            format!(
                "{what} '{}' longer than {max} bytes; message ignored",
                quote(s)
            ),
        ))
    }
}

/// Checks a message's frame; `Ok(true)` when the frame was empty (taken as the base).
pub fn check_frame(field: &str, frame_id: &str, base: &str) -> Result<bool, Error> {
    check_len(field, "frame_id", frame_id, MAX_NAME_BYTES)?;
    let trimmed = frame_id.trim_start_matches('/');
    if trimmed.is_empty() {
        Ok(true)
    } else if trimmed == base {
        Ok(false)
    } else {
        Err(Error::input(
            field,
            format!(
                "frame_id '{}' is not '{base}' (no TF here); message ignored",
                quote(frame_id)
            ),
        ))
    }
}

fn bounded_xy(field: &str, x: f64, y: f64) -> Result<Vector2<f64>, Error> {
    if !(x.is_finite() && y.is_finite()) {
        Err(Error::input(
            field,
            format!("coordinates must be finite, got ({x}, {y}); message ignored"),
        ))
    } else if x.abs() > WORKSPACE_BOUND || y.abs() > WORKSPACE_BOUND {
        Err(Error::input(
            field,
            format!(
                "coordinates must be within ±{WORKSPACE_BOUND} m, got ({x:e}, {y:e}); message ignored"
            ),
        ))
    } else {
        Ok(Vector2::new(x, y))
    }
}

/// The point of a PointStamped on `topic` (resolved): a goal (`goal`, `clicked_point`) or a
/// point obstacle (`obstacle`), under the same frame and bound rules; `bool` as in
/// [`check_frame`].
pub fn stamped_point(
    topic: &str,
    msg: &PointStamped,
    base: &str,
) -> Result<(Vector2<f64>, bool), Error> {
    let frame_field = format!("{topic} header.frame_id");
    let empty = check_frame(&frame_field, &msg.header.frame_id, base)?;
    let g = bounded_xy(&format!("{topic} point"), msg.point.x, msg.point.y)?;
    Ok((g, empty))
}

/// A goal from a PoseStamped on `topic` (`goal_pose`, RViz's 2D Goal Pose): the
/// position under the same rules as a point; the orientation is ignored, as z is.
pub fn goal_from_pose(
    topic: &str,
    msg: &PoseStamped,
    base: &str,
) -> Result<(Vector2<f64>, bool), Error> {
    let frame_field = format!("{topic} header.frame_id");
    let empty = check_frame(&frame_field, &msg.header.frame_id, base)?;
    let p = msg.pose.position;
    let g = bounded_xy(&format!("{topic} pose.position"), p.x, p.y)?;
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
    let (c, empty) = stamped_point(topic, msg, base)?;
    set.upsert(POINT_NS, 0, c, 0.0, Some(now))?;
    Ok(empty)
}

/// One obstacle change a marker asks for.
#[derive(Debug, Clone, PartialEq)]
enum Op {
    Upsert {
        index: usize,
        ns: String,
        id: i32,
        center: Vector2<f64>,
        radius: f64,
    },
    Remove(String, i32),
    ClearNs(String),
}

/// A decoded `/obstacles` MarkerArray: the changes its valid markers ask for, in order,
/// and the markers refused so far. Apply it with [`MarkerUpdate::apply`].
#[derive(Debug, Default)]
pub struct MarkerUpdate {
    /// The topic it came on (resolved), for error messages.
    topic: String,
    ops: Vec<Op>,
    report: MarkerReport,
}

/// What became of a MarkerArray's markers.
#[derive(Debug, Default)]
pub struct MarkerReport {
    /// Why markers were refused: one error per refused marker, except one for all those
    /// past [`MAX_MARKERS_PER_MESSAGE`].
    pub errors: Vec<Error>,
    /// How many markers were refused (the excess included).
    pub rejected: u64,
    /// Whether any marker had an empty frame.
    pub empty_frame: bool,
}

impl MarkerReport {
    fn refuse(&mut self, e: Error, count: u64) {
        self.errors.push(e);
        self.rejected += count;
    }
}

/// Decodes a MarkerArray of the `obstacles` topic (`topic`, resolved; no shared state
/// needed).
pub fn decode_markers(topic: &str, msg: &MarkerArray, base: &str) -> MarkerUpdate {
    let mut update = MarkerUpdate {
        topic: topic.to_string(),
        ..MarkerUpdate::default()
    };
    let markers_field = format!("{topic} markers");
    let report = &mut update.report;
    let n = msg.markers.len();
    if n == 0 {
        report.refuse(
            Error::input(&markers_field, "empty MarkerArray; nothing changed"),
            0,
        );
    }
    if n > MAX_MARKERS_PER_MESSAGE {
        report.refuse(
            Error::input(
                &markers_field,
                format!(
                    "{n} markers; at most {MAX_MARKERS_PER_MESSAGE} per message: the first \
                     {MAX_MARKERS_PER_MESSAGE} handled, {} refused",
                    n - MAX_MARKERS_PER_MESSAGE
                ),
            ),
            (n - MAX_MARKERS_PER_MESSAGE) as u64,
        );
    }
    for (i, m) in msg.markers.iter().take(MAX_MARKERS_PER_MESSAGE).enumerate() {
        match decode_marker(topic, i, m, base) {
            Ok((op, empty)) => {
                update.ops.push(op);
                update.report.empty_frame |= empty;
            }
            Err(e) => update.report.refuse(e, 1),
        }
    }
    update
}

impl MarkerUpdate {
    /// Applies the decoded changes to `set` in order (a new obstacle past the cap is
    /// refused there); the report of the whole array.
    pub fn apply(self, set: &mut ObstacleSet, now: Instant) -> MarkerReport {
        let mut report = self.report;
        for op in self.ops {
            match op {
                Op::Upsert {
                    index,
                    ns,
                    id,
                    center,
                    radius,
                } => {
                    if let Err(e) = set.upsert(&ns, id, center, radius, Some(now)) {
                        let field = format!("{} markers[{index}]", self.topic);
                        report.refuse(Error::input(field, e.to_string()), 1);
                    }
                }
                Op::Remove(ns, id) => {
                    if !set.remove(&ns, id) {
                        tracing::debug!("DELETE of unknown obstacle ({}, {id})", quote(&ns));
                    }
                }
                Op::ClearNs(ns) => set.clear_ns(&ns),
            }
        }
        report
    }
}

/// Applies a MarkerArray of the `obstacles` topic (`topic`, resolved): [`decode_markers`],
/// then [`MarkerUpdate::apply`].
pub fn apply_markers(
    topic: &str,
    set: &mut ObstacleSet,
    msg: &MarkerArray,
    base: &str,
    now: Instant,
) -> MarkerReport {
    decode_markers(topic, msg, base).apply(set, now)
}

/// Bytes a marker carries besides what an obstacle uses.
fn extra_bytes(m: &Marker) -> usize {
    m.text.len()
        + m.texture_resource.len()
        + m.mesh_resource.len()
        + m.texture.format.len()
        + m.texture.header.frame_id.len()
        + m.texture.data.len()
        + m.mesh_file.filename.len()
        + m.mesh_file.data.len()
        + m.points.len() * std::mem::size_of::<super::msgs::Point>()
        + m.colors.len() * std::mem::size_of::<super::msgs::ColorRGBA>()
        + m.uv_coordinates.len() * std::mem::size_of::<super::msgs::UVCoordinate>()
}

fn decode_marker(topic: &str, index: usize, m: &Marker, base: &str) -> Result<(Op, bool), Error> {
    let at = format!("{topic} markers[{index}]");
    check_len(&at, "ns", &m.ns, MAX_NAME_BYTES)?;
    let field = |f: &str| format!("{at} (ns '{}', id {}) {f}", quote(&m.ns), m.id);
    let extra = extra_bytes(m);
    if extra > MAX_MARKER_EXTRA_BYTES {
        return Err(Error::input(
            field("text/texture/mesh/points"),
            format!("{extra} bytes; at most {MAX_MARKER_EXTRA_BYTES}; marker ignored"),
        ));
    }
    match m.action {
        Marker::DELETEALL => Ok((Op::ClearNs(m.ns.clone()), false)),
        Marker::DELETE => Ok((Op::Remove(m.ns.clone(), m.id), false)),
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
            let c = bounded_xy(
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
            if d / 2.0 > WORKSPACE_BOUND {
                return Err(Error::input(
                    field("scale.x"),
                    format!(
                        "diameter must be at most {} m, got {d:e}; marker ignored",
                        2.0 * WORKSPACE_BOUND
                    ),
                ));
            }
            let op = Op::Upsert {
                index,
                ns: m.ns.clone(),
                id: m.id,
                center: c,
                radius: d / 2.0,
            };
            Ok((op, empty))
        }
        other => Err(Error::input(
            field("action"),
            format!("action {other} is not ADD/MODIFY (0), DELETE (2) or DELETEALL (3)"),
        )),
    }
}

/// The configured joints' positions from a JointState: joints matched by name (order
/// free, extra joints ignored); every configured joint must be present exactly once,
/// finite and within ±[`WORKSPACE_BOUND`] rad. On an error `out` holds nothing useful.
pub fn joint_positions(
    topic: &str,
    msg: &JointState,
    joint_names: &[String],
    out: &mut [f64],
) -> Result<(), Error> {
    let frame = &msg.header.frame_id;
    check_len(
        &format!("{topic} header.frame_id"),
        "frame_id",
        frame,
        MAX_NAME_BYTES,
    )?;
    if msg.name.len() > MAX_JOINT_NAMES {
        return Err(Error::input(
            format!("{topic} name"),
            format!(
                "{} names; at most {MAX_JOINT_NAMES}; message ignored",
                msg.name.len()
            ),
        ));
    }
    if let Some(long) = msg.name.iter().find(|n| n.len() > MAX_NAME_BYTES) {
        check_len(&format!("{topic} name"), "name", long, MAX_NAME_BYTES)?;
    }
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
                format!("joint '{}' missing; message ignored", quote(joint)),
            ));
        };
        if msg.name[k + 1..].iter().any(|n| n == joint) {
            return Err(Error::input(
                format!("{topic} name"),
                format!(
                    "joint '{}' listed more than once; message ignored",
                    quote(joint)
                ),
            ));
        }
        let v = msg.position[k];
        if !(v.is_finite() && v.abs() <= WORKSPACE_BOUND) {
            return Err(Error::input(
                format!("{topic} position[{}]", quote(joint)),
                format!("{v:e} is not finite and within ±{WORKSPACE_BOUND} rad; message ignored"),
            ));
        }
        *slot = v;
    }
    Ok(())
}

/// How far from this clock a stamp may be and still be taken as from it: a stamp this
/// close is read as this host's clock (or a clock synchronised with it, or sim time with
/// `use_sim_time`), however old; one further off is from another clock (a driver stamping
/// with its uptime, or sim time without `use_sim_time`) and says nothing about the age.
pub const STAMP_CLOCK_WINDOW: Duration = Duration::from_secs(24 * 3600);

/// Which time a joint state is taken at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateTime {
    /// Its `header.stamp`, which is on this clock and recent (no older than the timeout,
    /// no further ahead than [`STAMP_SKEW`]).
    Stamp,
    /// Its `header.stamp`, which is on this clock but older than the timeout: the state
    /// is stale on arrival (a lagging driver, or a replayed stream).
    Stale,
    /// Its arrival: the stamp was zero, ahead of this clock, or from another clock
    /// (further than [`STAMP_CLOCK_WINDOW`] away), so it says nothing about the age.
    Arrival,
}

/// The instant a joint state counts from, and which time that is. `now` is the arrival on
/// the clock the stamps are on (the wall clock, or `/clock` with `use_sim_time`),
/// `arrival` the same moment on the monotonic clock.
///
/// A stamp up to [`STAMP_SKEW`] ahead and up to [`STAMP_CLOCK_WINDOW`] behind `now` counts:
/// the state is as old as its stamp says (at least zero), so a stream stamped a second
/// ago is a second old, stale under any `state_timeout` (the node never ages it from its
/// arrival instead). Any other stamp counts from the arrival.
///
/// # Examples
/// ```
/// use std::time::{Duration, Instant, SystemTime};
/// use arm8r::node::inputs::{state_time, StateTime};
/// use arm8r::node::msgs::{stamp, Time};
/// let (arrival, wall) = (Instant::now(), SystemTime::now());
/// let timeout = Duration::from_millis(500);
/// let at = |age| state_time(stamp(wall - age), arrival, stamp(wall), timeout);
/// let (t, used) = at(Duration::from_millis(100));
/// assert_eq!(used, StateTime::Stamp);
/// assert!((arrival - t).as_secs_f64() > 0.099);
/// let (t, used) = at(Duration::from_secs(1)); // an honest stamp, a second old
/// assert_eq!(used, StateTime::Stale);
/// assert!(arrival - t >= Duration::from_secs(1));
/// let zero = state_time(Time::ZERO, arrival, stamp(wall), timeout);
/// assert_eq!(zero, (arrival, StateTime::Arrival));
/// ```
pub fn state_time(
    sent: Time,
    arrival: Instant,
    now: Time,
    timeout: Duration,
) -> (Instant, StateTime) {
    if sent == Time::ZERO {
        return (arrival, StateTime::Arrival);
    }
    let age_ns = i128::from(now.to_nanos()) - i128::from(sent.to_nanos());
    let skew = STAMP_SKEW.as_nanos() as i128;
    if -skew <= age_ns && age_ns <= STAMP_CLOCK_WINDOW.as_nanos() as i128 {
        let age = Duration::from_nanos(age_ns.max(0) as u64);
        let used = match age > timeout {
            true => StateTime::Stale,
            false => StateTime::Stamp,
        };
        // An age beyond the monotonic clock's start: as old as can be.
        let at = arrival
            .checked_sub(age)
            .or_else(|| arrival.checked_sub(timeout + Duration::from_secs(1)))
            .unwrap_or(arrival);
        return (at, used);
    }
    (arrival, StateTime::Arrival)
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
            stamped_point("/goal", &ps("base_link", 1.0, 2.0), "base_link").unwrap(),
            (Vector2::new(1.0, 2.0), false)
        );
        assert!(
            stamped_point("/goal", &ps("", 1.0, 2.0), "base_link")
                .unwrap()
                .1
        );
        assert!(stamped_point("/goal", &ps("world", 1.0, 2.0), "base_link").is_err());
        assert!(stamped_point("/goal", &ps("base_link", f64::NAN, 2.0), "base_link").is_err());
        assert!(stamped_point("/goal", &ps("base_link", 1.0, f64::INFINITY), "base_link").is_err());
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
        let errors = apply_markers("/obstacles", &mut set, &arr, "base_link", now).errors;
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
        let errors = apply_markers(
            "/obstacles",
            &mut set,
            &MarkerArray::default(),
            "base_link",
            now,
        )
        .errors;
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

    // ---- hostile input (issue 11) ----

    #[test]
    fn coordinates_beyond_the_workspace_bound_are_refused_on_every_topic() {
        let now = Instant::now();
        for (x, y) in [(1e7, 1.0), (1.0, -1.7e308), (1e6 + 1.0, 0.0)] {
            let e = stamped_point("/goal", &ps("base_link", x, y), "base_link");
            assert!(e.is_err(), "goal ({x}, {y}) accepted");
            let mut set = ObstacleSet::default();
            assert!(apply_point(
                "/obstacle",
                &mut set,
                &ps("base_link", x, y),
                "base_link",
                now
            )
            .is_err());
            let mut m = marker("a", 1, Marker::ADD, Marker::SPHERE, x, 0.2);
            m.pose.position.y = y;
            let arr = MarkerArray { markers: vec![m] };
            let _ = apply_markers("/obstacles", &mut set, &arr, "base_link", now);
            assert!(set.is_empty(), "marker at ({x}, {y}) accepted");
        }
        let mut set = ObstacleSet::default();
        let arr = MarkerArray {
            markers: vec![marker("a", 1, Marker::ADD, Marker::SPHERE, 1.0, 1e308)],
        };
        let _ = apply_markers("/obstacles", &mut set, &arr, "base_link", now);
        assert!(set.is_empty(), "scale 1e308 accepted");
        assert!(stamped_point("/goal", &ps("base_link", 1e6, -1e6), "base_link").is_ok());
    }

    #[test]
    fn oversized_strings_are_refused_and_quoted_short() {
        let now = Instant::now();
        let huge = format!("base_link{}", "x".repeat(1_000_000));
        let e = stamped_point("/goal", &ps(&huge, 1.0, 1.0), "base_link").unwrap_err();
        let text = e.to_string();
        assert!(text.len() < 300, "{} bytes", text.len());
        assert!(text.contains("(1000009 bytes)"), "{text}");
        let mut set = ObstacleSet::default();
        let mut m = marker("a", 1, Marker::ADD, Marker::SPHERE, 1.0, 0.2);
        m.ns = "n".repeat(100_000);
        let mut t = marker("a", 2, Marker::ADD, Marker::SPHERE, 1.0, 0.2);
        t.text = "t".repeat(100_000);
        let arr = MarkerArray {
            markers: vec![m, t],
        };
        let errors = apply_markers("/obstacles", &mut set, &arr, "base_link", now).errors;
        assert!(set.is_empty());
        assert_eq!(errors.len(), 2);
        for e in errors {
            assert!(e.to_string().len() < 300, "{} bytes", e.to_string().len());
        }
        let js = JointState {
            name: vec!["j".repeat(100_000)],
            position: vec![0.0],
            ..Default::default()
        };
        let mut q = [0.0; 1];
        let e = joint_positions("/joint_states", &js, &["j1".to_string()], &mut q).unwrap_err();
        assert!(e.to_string().len() < 300);
    }

    #[test]
    fn duplicate_or_far_joint_positions_are_refused() {
        let names: Vec<String> = vec!["j1".into(), "j2".into()];
        let mut q = [7.0; 2];
        let dup = JointState {
            name: vec!["j1".into(), "j2".into(), "j1".into()],
            position: vec![1.0, 2.0, 3.0],
            ..Default::default()
        };
        let e = joint_positions("/joint_states", &dup, &names, &mut q);
        assert!(e.is_err(), "conflicting duplicate accepted: {q:?}");
        assert!(e.unwrap_err().to_string().contains("j1"));
        let far = JointState {
            name: vec!["j1".into(), "j2".into()],
            position: vec![1e300, 0.0],
            ..Default::default()
        };
        assert!(joint_positions("/joint_states", &far, &names, &mut q).is_err());
    }

    #[test]
    fn a_huge_marker_array_is_capped_with_a_count() {
        let now = Instant::now();
        let mut set = ObstacleSet::default();
        let markers: Vec<Marker> = (0..100_000)
            .map(|i| marker("flood", i, Marker::DELETE, 0, 0.0, 0.0))
            .collect();
        let errors = apply_markers(
            "/obstacles",
            &mut set,
            &MarkerArray { markers },
            "base_link",
            now,
        )
        .errors;
        assert_eq!(errors.len(), 1, "one error for the excess");
        let text = errors[0].to_string();
        assert!(
            text.contains("100000 markers") && text.contains("98976"),
            "{text}"
        );
    }
}
