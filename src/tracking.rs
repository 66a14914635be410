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

use crate::error::Error;
use crate::geometry::{Obstacle, MAX_OBSTACLES};

/// Namespace of the obstacles that come from the parameters.
pub const CONFIG_NS: &str = "config";
/// Namespace (id 0) of the single point obstacle set through `/obstacle`.
pub const POINT_NS: &str = "obstacle";

/// Updates closer together than this [s] say nothing reliable about speed (two messages
/// sent in one burst); updates further apart than `VELOCITY_MAX_GAP` are a new start.
const VELOCITY_MIN_GAP: f64 = 0.005;
/// See `VELOCITY_MIN_GAP`.
const VELOCITY_MAX_GAP: f64 = 1.0;

/// The velocity estimate of an obstacle that moved by `moved` [m] in `dt` [s], given the
/// previous estimate: the mean of the previous estimate and the new finite difference
/// (light smoothing against arrival jitter), or zero when `dt` is unknown or outside
/// 5 ms ≤ dt < 1 s (closer updates come from one burst, further ones are a new start).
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
            0.5 * previous + 0.5 * (moved / dt)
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
    /// drives the velocity estimate ([`estimate_velocity`]). Refuses non-finite centres,
    /// radii that are not finite and ≥ 0, and a new obstacle beyond [`MAX_OBSTACLES`].
    pub fn upsert(
        &mut self,
        ns: &str,
        id: i32,
        center: Vector2<f64>,
        radius: f64,
        now: Option<Instant>,
    ) -> Result<(), Error> {
        let field = || format!("obstacle ({ns}, {id})");
        if !(center.x.is_finite() && center.y.is_finite()) {
            return Err(Error::input(
                field(),
                format!("centre must be finite, got ({}, {})", center.x, center.y),
            ));
        }
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(Error::input(
                field(),
                format!("radius must be finite and >= 0, got {radius}"),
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
                    format!("at most {MAX_OBSTACLES} obstacles; ({ns}, {id}) ignored"),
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
    /// keeping each one's configured velocity. Invalid ones and those beyond
    /// [`MAX_OBSTACLES`] are left out (the parameter checks refuse them before they get here).
    pub fn set_config(&mut self, obstacles: &[Obstacle]) {
        self.clear_ns(CONFIG_NS);
        for (i, o) in obstacles.iter().enumerate() {
            let id = i as i32;
            if self.upsert(CONFIG_NS, id, o.center, o.radius, None).is_ok() {
                if let Some(e) = self.entries.get_mut(&(CONFIG_NS.to_string(), id)) {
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
        set.set_config(&[Obstacle::point(1.0, 1.0, 0.3)]);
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
        set.set_config(&[moving, Obstacle::point(2.0, 0.0, 0.3)]);
        set.upsert("user", 0, v(3.0, 2.0), 0.5, None).unwrap();
        assert_eq!(set.len(), 3);
        set.set_config(&[Obstacle::point(4.0, 0.0, 0.3)]);
        assert_eq!(set.len(), 2);
        assert!(set.get(CONFIG_NS, 1).is_none());
        set.set_config(&[moving]);
        assert_eq!(set.get(CONFIG_NS, 0).unwrap().velocity, v(0.0, -0.1));
        let mut out = Vec::new();
        set.materialize(0.4, &mut out);
        assert!(out.iter().all(|(_, o)| o.influence == 0.4));
        assert!(out.iter().any(|(_, o)| o.velocity == v(0.0, -0.1)));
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
