//! Obstacle tracking: the obstacles in force, keyed by `(namespace, id)` as RViz markers
//! are, each with a stable small slot (the node draws it under that marker id) and a
//! velocity estimated from successive position updates.
//!
//! This is plain data: whatever decodes the inputs (the node's `/obstacle` and
//! `/obstacles` subscribers, or a test) calls [`ObstacleSet::upsert`],
//! [`ObstacleSet::remove`] and [`ObstacleSet::clear_ns`]; the control loop reads the set
//! with [`ObstacleSet::materialize`].

use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::Vector2;

use crate::error::{quote, Error};
use crate::geometry::{Obstacle, MAX_OBSTACLES};

/// Namespace of the obstacles that come from the parameters.
pub const CONFIG_NS: &str = "config";
/// Namespace (id 0) of the single point obstacle set through `/obstacle`.
pub const POINT_NS: &str = "obstacle";

/// The largest magnitude of any coordinate [m] or angle [rad], and of any obstacle
/// radius, taken from outside (parameters, goal, obstacles, markers, joint states): far
/// beyond any arm, and far below where sums and squares of coordinates overflow.
pub const WORKSPACE_BOUND: f64 = 1e6;

/// Updates closer together than this [s] say nothing reliable about speed (two messages
/// sent in one burst); updates further apart than `VELOCITY_MAX_GAP` are a new start.
const VELOCITY_MIN_GAP: f64 = 0.005;
/// See `VELOCITY_MIN_GAP`.
const VELOCITY_MAX_GAP: f64 = 1.0;
/// The fastest an obstacle is taken to move [m/s]: a faster finite difference is a jump
/// (a re-placed obstacle or a bad message), and feeding it forward would only make the
/// controllers flinch; it is cut to this speed.
///
/// # Examples
/// ```
/// use arm8r::{estimate_velocity, MAX_OBSTACLE_SPEED};
/// use nalgebra::Vector2;
/// let mut v = Vector2::zeros();
/// for _ in 0..10 {
///     // 1 km in 10 ms, ten times over: the estimate never passes the cap.
///     v = estimate_velocity(v, Vector2::new(1e3, 0.0), Some(0.01));
///     assert!(v.norm() <= MAX_OBSTACLE_SPEED);
/// }
/// ```
pub const MAX_OBSTACLE_SPEED: f64 = 10.0;
/// The longest `ns` of an obstacle [bytes], as the node's inputs allow.
///
/// # Examples
/// ```
/// let mut set = arm8r::ObstacleSet::default();
/// let ns = "n".repeat(arm8r::MAX_NS_BYTES + 1);
/// assert!(set.upsert(&ns, 1, nalgebra::Vector2::zeros(), 0.0, None).is_err());
/// ```
pub const MAX_NS_BYTES: usize = 256;

/// `v` with its norm cut to [`MAX_OBSTACLE_SPEED`]; zero if it is not finite.
fn capped(v: Vector2<f64>) -> Vector2<f64> {
    let n = v.norm();
    if !n.is_finite() {
        Vector2::zeros()
    } else if n > MAX_OBSTACLE_SPEED {
        v * (MAX_OBSTACLE_SPEED / n)
    } else {
        v
    }
}

/// The velocity estimate of an obstacle that moved by `moved` [m] in `dt` [s], given the
/// previous estimate: the mean of the previous estimate and the new finite difference
/// (light smoothing against arrival jitter), or zero when `dt` is unknown or outside
/// 5 ms ≤ dt < 1 s (closer updates come from one burst, further ones are a new start).
/// Never faster than [`MAX_OBSTACLE_SPEED`]: a faster difference is cut to it, a
/// non-finite one is a new start, so a bad estimate can never stop the arm.
///
/// # Examples
/// ```
/// use arm8r::estimate_velocity;
/// use nalgebra::Vector2;
/// let v = estimate_velocity(Vector2::zeros(), Vector2::new(0.1, 0.0), Some(0.1));
/// assert_eq!(v, Vector2::new(0.5, 0.0)); // half of 1 m/s: the first estimate is smoothed
/// assert_eq!(estimate_velocity(v, Vector2::new(0.1, 0.0), Some(0.1)).x, 0.75);
/// assert_eq!(estimate_velocity(v, Vector2::new(0.1, 0.0), Some(5.0)), Vector2::zeros());
/// assert_eq!(estimate_velocity(v, Vector2::new(0.1, 0.0), None), Vector2::zeros());
/// ```
pub fn estimate_velocity(
    previous: Vector2<f64>,
    moved: Vector2<f64>,
    dt: Option<f64>,
) -> Vector2<f64> {
    match dt {
        Some(dt) if (VELOCITY_MIN_GAP..VELOCITY_MAX_GAP).contains(&dt) => {
            let step = moved / dt;
            if step.iter().all(|c| c.is_finite()) {
                capped(0.5 * capped(previous) + 0.5 * capped(step))
            } else {
                Vector2::zeros()
            }
        }
        _ => Vector2::zeros(),
    }
}

/// One tracked obstacle (the influence radius is applied when the set is used).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedObstacle {
    /// Centre [m].
    pub center: Vector2<f64>,
    /// Body radius [m].
    pub radius: f64,
    /// Centre velocity estimated from successive updates [m/s].
    pub velocity: Vector2<f64>,
    /// Stable small integer: the marker id this obstacle is drawn under.
    pub slot: i32,
    updated: Option<Instant>,
}

/// The obstacles currently in force, keyed by `(ns, id)`.
///
/// # Examples
/// ```
/// use arm8r::ObstacleSet;
/// use nalgebra::Vector2;
/// let mut set = ObstacleSet::default();
/// set.upsert("a", 1, Vector2::new(1.0, 2.0), 0.2, None).unwrap();
/// set.upsert("a", 2, Vector2::new(3.0, 0.0), 0.0, None).unwrap();
/// assert!(set.remove("a", 1));
/// let mut out = Vec::new();
/// set.materialize(0.3, &mut out);
/// assert_eq!(out.len(), 1);
/// assert_eq!((out[0].0, out[0].1.influence), (1, 0.3)); // slot 1, the second one added
/// ```
#[derive(Debug, Clone, Default)]
pub struct ObstacleSet {
    entries: BTreeMap<(String, i32), TrackedObstacle>,
    next_slot: i32,
    generation: u64,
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

    /// A counter bumped on every change, so a reader can tell whether to copy the set again.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// The obstacle `(ns, id)`, if tracked.
    pub fn get(&self, ns: &str, id: i32) -> Option<&TrackedObstacle> {
        self.entries.get(&(ns.to_string(), id))
    }

    /// Adds or moves the obstacle `(ns, id)`; a moved one keeps its slot. `now` (if given)
    /// drives the velocity estimate ([`estimate_velocity`]). Refuses centres and radii
    /// that are not finite or beyond ±[`WORKSPACE_BOUND`], negative radii, an `ns` longer
    /// than [`MAX_NS_BYTES`], and a new obstacle beyond [`MAX_OBSTACLES`] (configured ones
    /// included: they share the cap).
    pub fn upsert(
        &mut self,
        ns: &str,
        id: i32,
        center: Vector2<f64>,
        radius: f64,
        now: Option<Instant>,
    ) -> Result<(), Error> {
        let field = || format!("obstacle ({}, {id})", quote(ns));
        if ns.len() > MAX_NS_BYTES {
            return Err(Error::input(
                field(),
                format!("ns of {} bytes; at most {MAX_NS_BYTES}", ns.len()),
            ));
        }
        let bounded = |v: f64| v.is_finite() && v.abs() <= WORKSPACE_BOUND;
        if !(bounded(center.x) && bounded(center.y)) {
            return Err(Error::input(
                field(),
                format!(
                    "centre must be finite and within ±{WORKSPACE_BOUND} m, got ({}, {})",
                    center.x, center.y
                ),
            ));
        }
        if !(bounded(radius) && radius >= 0.0) {
            return Err(Error::input(
                field(),
                format!("radius must be finite, >= 0 and <= {WORKSPACE_BOUND} m, got {radius}"),
            ));
        }
        let key = (ns.to_string(), id);
        if let Some(e) = self.entries.get_mut(&key) {
            let dt = match (e.updated, now) {
                (Some(t0), Some(t1)) => Some(t1.duration_since(t0).as_secs_f64()),
                _ => None,
            };
            e.velocity = estimate_velocity(e.velocity, center - e.center, dt);
            e.center = center;
            e.radius = radius;
            e.updated = now;
        } else {
            if self.entries.len() >= MAX_OBSTACLES {
                return Err(Error::input(
                    field(),
                    format!(
                        "at most {MAX_OBSTACLES} obstacles (configured ones included); ignored"
                    ),
                ));
            }
            let slot = self.next_slot;
            self.next_slot += 1;
            self.entries.insert(
                key,
                TrackedObstacle {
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

    /// Replaces the configured obstacles (ns [`CONFIG_NS`], ids 0, 1, ...) by `obstacles`,
    /// keeping each one's configured velocity: all or nothing. Refused, with the set
    /// unchanged, when one is invalid (as [`ObstacleSet::upsert`] refuses) or when they
    /// and the obstacles from other namespaces would be more than [`MAX_OBSTACLES`]: an
    /// obstacle in force is never dropped to make room.
    pub fn set_config(&mut self, obstacles: &[Obstacle]) -> Result<(), Error> {
        let others = self.entries.keys().filter(|(n, _)| n != CONFIG_NS).count();
        if others + obstacles.len() > MAX_OBSTACLES {
            return Err(Error::config(
                "obstacles",
                format!(
                    "{} configured + {others} from the topics is more than {MAX_OBSTACLES}; \
                     delete topic obstacles first",
                    obstacles.len()
                ),
            ));
        }
        let mut next = self.clone();
        next.clear_ns(CONFIG_NS);
        for (i, o) in obstacles.iter().enumerate() {
            let id = i as i32;
            next.upsert(CONFIG_NS, id, o.center, o.radius, None)?;
            if let Some(e) = next.entries.get_mut(&(CONFIG_NS.to_string(), id)) {
                e.velocity = capped(o.velocity);
            }
        }
        *self = next;
        self.generation += 1;
        Ok(())
    }

    /// When each obstacle's estimate was last updated (`None`: configured, or updated
    /// without a time), in the order of [`materialize`](Self::materialize).
    pub fn update_times(&self, out: &mut Vec<Option<Instant>>) {
        out.clear();
        out.extend(self.entries.values().map(|e| e.updated));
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    #[test]
    fn moving_keeps_the_slot_and_estimates_velocity() {
        let t0 = Instant::now();
        let mut set = ObstacleSet::default();
        set.upsert("a", 1, v(0.0, 0.0), 0.1, Some(t0)).unwrap();
        set.upsert("b", 7, v(5.0, 0.0), 0.0, Some(t0)).unwrap();
        let slot = set.get("a", 1).unwrap().slot;
        let t1 = t0 + Duration::from_millis(100);
        set.upsert("a", 1, v(0.1, 0.0), 0.2, Some(t1)).unwrap();
        let e = *set.get("a", 1).unwrap();
        assert_eq!((e.slot, e.radius), (slot, 0.2));
        assert!(
            (e.velocity - v(0.5, 0.0)).norm() < 1e-12,
            "{:?}",
            e.velocity
        );
        let t2 = t1 + Duration::from_millis(100);
        set.upsert("a", 1, v(0.2, 0.0), 0.2, Some(t2)).unwrap();
        assert!((set.get("a", 1).unwrap().velocity - v(0.75, 0.0)).norm() < 1e-12);
        // A long gap restarts the estimate; so does an update without a time.
        set.upsert("a", 1, v(0.3, 0.0), 0.2, Some(t2 + Duration::from_secs(3)))
            .unwrap();
        assert_eq!(set.get("a", 1).unwrap().velocity, Vector2::zeros());
        set.upsert("b", 7, v(6.0, 0.0), 0.0, None).unwrap();
        assert_eq!(set.get("b", 7).unwrap().velocity, Vector2::zeros());
    }

    #[test]
    fn a_burst_says_nothing_about_speed() {
        assert_eq!(
            estimate_velocity(v(1.0, 1.0), v(1.0, 0.0), Some(0.001)),
            Vector2::zeros()
        );
    }

    #[test]
    fn generation_moves_only_on_change() {
        let mut set = ObstacleSet::default();
        let g0 = set.generation();
        assert!(!set.remove("a", 1));
        set.clear_ns("a");
        assert_eq!(set.generation(), g0);
        set.upsert("a", 1, v(1.0, 1.0), 0.0, None).unwrap();
        assert!(set.generation() > g0);
        let g1 = set.generation();
        set.clear_ns("other");
        assert_eq!(set.generation(), g1);
        set.clear_ns("a");
        assert!(set.is_empty() && set.generation() > g1);
    }

    #[test]
    fn clear_ns_empty_clears_everything_including_config() {
        let mut set = ObstacleSet::default();
        set.set_config(&[Obstacle::point(1.0, 1.0, 0.3)]).unwrap();
        set.upsert(POINT_NS, 0, v(2.0, 2.0), 0.0, None).unwrap();
        set.upsert("user", 3, v(3.0, 2.0), 0.5, None).unwrap();
        set.clear_ns("user");
        assert_eq!(set.len(), 2);
        set.clear_ns("");
        assert!(set.is_empty());
    }

    #[test]
    fn config_replaces_only_config_and_keeps_its_velocity() {
        let mut set = ObstacleSet::default();
        let mut moving = Obstacle::point(1.0, 1.0, 0.3);
        moving.velocity = v(0.0, -0.1);
        set.set_config(&[moving, Obstacle::point(2.0, 0.0, 0.3)])
            .unwrap();
        set.upsert("user", 0, v(3.0, 2.0), 0.5, None).unwrap();
        assert_eq!(set.len(), 3);
        set.set_config(&[Obstacle::point(4.0, 0.0, 0.3)]).unwrap();
        assert_eq!(set.len(), 2);
        assert!(set.get(CONFIG_NS, 1).is_none());
        set.set_config(&[moving]).unwrap();
        assert_eq!(set.get(CONFIG_NS, 0).unwrap().velocity, v(0.0, -0.1));
        let mut out = Vec::new();
        set.materialize(0.4, &mut out);
        assert!(out.iter().all(|(_, o)| o.influence == 0.4));
        assert!(out.iter().any(|(_, o)| o.velocity == v(0.0, -0.1)));
    }

    #[test]
    fn coordinates_beyond_the_workspace_bound_are_refused() {
        let mut set = ObstacleSet::default();
        for (c, r) in [
            (v(1.7e308, 0.0), 0.0),
            (v(0.0, -1e7), 0.0),
            (v(1.0, 1.0), 5e307),
        ] {
            let e = set.upsert("a", 1, c, r, None);
            assert!(e.is_err(), "{c:?} r {r} accepted");
            assert!(e.unwrap_err().to_string().contains("1000000"));
        }
        assert!(set.is_empty());
        set.upsert("a", 1, v(1e6, -1e6), 1e6, None).unwrap();
    }

    #[test]
    fn two_far_jumps_never_make_the_velocity_non_finite_or_huge() {
        let t0 = Instant::now();
        let t1 = t0 + Duration::from_millis(10);
        // Straight through the estimator: a non-finite difference is a new start.
        let e = estimate_velocity(
            v(0.0, 0.0),
            v(-f64::MAX, 0.0) - v(f64::MAX, 0.0),
            Some(0.01),
        );
        assert_eq!(e, Vector2::zeros());
        // A finite jump is capped.
        let e = estimate_velocity(v(0.0, 0.0), v(-2e6, 0.0), Some(0.01));
        assert!(e.norm() <= 10.0 + 1e-9, "{e:?}");
        let e = estimate_velocity(v(9.0, 0.0), v(2e6, 0.0), Some(0.01));
        assert!(e.norm() <= 10.0 + 1e-9, "{e:?}");
        // Through the set, at the bound.
        let mut set = ObstacleSet::default();
        set.upsert("a", 1, v(1e6, 0.0), 0.0, Some(t0)).unwrap();
        set.upsert("a", 1, v(-1e6, 0.0), 0.0, Some(t1)).unwrap();
        let vel = set.get("a", 1).unwrap().velocity;
        assert!(vel.norm() <= 10.0 + 1e-9, "{vel:?}");
        // An ordinary motion is estimated as before.
        let e = estimate_velocity(v(0.0, 0.0), v(0.01, 0.0), Some(0.01));
        assert_eq!(e, v(0.5, 0.0));
    }

    #[test]
    fn config_past_the_room_left_by_the_topics_is_refused_whole() {
        let mut set = ObstacleSet::default();
        for id in 0..10 {
            set.upsert("user", id, v(id as f64, 3.0), 0.1, None)
                .unwrap();
        }
        let old = [Obstacle::point(1.0, 1.0, 0.3)];
        let _ = set.set_config(&old);
        assert_eq!(set.len(), 11);
        let g = set.generation();
        let many: Vec<Obstacle> = (0..MAX_OBSTACLES - 9)
            .map(|i| Obstacle::point(i as f64, -2.0, 0.3))
            .collect();
        // 55 configured + 10 from the topics > 64: nothing changes.
        let refused = set.set_config(&many);
        assert_eq!(set.len(), 11);
        assert_eq!(set.generation(), g);
        assert_eq!(set.get(CONFIG_NS, 0).unwrap().center, v(1.0, 1.0));
        assert!(set.get(CONFIG_NS, 1).is_none());
        assert!(format!("{refused:?}").contains("64"), "{refused:?}");
        // 54 + 10 fits.
        let _ = set.set_config(&many[1..]);
        assert_eq!(set.len(), MAX_OBSTACLES);
        // An invalid configured obstacle refuses the whole set, never only that one.
        let mut bad = vec![Obstacle::point(2.0, 2.0, 0.3); 3];
        bad[1].center.x = f64::NAN;
        let _ = set.set_config(&bad);
        assert_eq!(set.len(), MAX_OBSTACLES);
    }

    #[test]
    fn refuses_bad_numbers_and_more_than_the_maximum() {
        let mut set = ObstacleSet::default();
        let err = set.upsert("a", 1, v(f64::NAN, 0.0), 0.0, None).unwrap_err();
        assert_eq!(err.subject(), Some("obstacle (a, 1)"));
        assert!(set.upsert("a", 1, v(0.0, 0.0), -0.1, None).is_err());
        assert!(set
            .upsert("a", 1, v(0.0, 0.0), f64::INFINITY, None)
            .is_err());
        assert!(set.is_empty());
        for id in 0..MAX_OBSTACLES as i32 {
            set.upsert("a", id, v(id as f64, 0.0), 0.0, None).unwrap();
        }
        let err = set.upsert("a", -1, v(0.0, 0.0), 0.0, None).unwrap_err();
        assert!(err.to_string().contains("at most 64"), "{err}");
        // Moving one that is already tracked is still fine at the maximum.
        set.upsert("a", 0, v(0.5, 0.5), 0.0, None).unwrap();
        assert_eq!(set.len(), MAX_OBSTACLES);
        let mut out = Vec::new();
        set.materialize(0.3, &mut out);
        let mut slots: Vec<i32> = out.iter().map(|(s, _)| *s).collect();
        slots.sort_unstable();
        slots.dedup();
        assert_eq!(slots.len(), MAX_OBSTACLES, "slots are unique");
    }
}
