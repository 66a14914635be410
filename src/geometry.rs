//! Obstacles and the arm's closest point to each of them.

use nalgebra::Vector2;

use crate::kinematics::ArmPose;

/// The most obstacles a control step handles without allocating: every buffer that holds
/// something per obstacle is reserved for this many (the node accepts no more).
///
/// # Examples
/// ```
/// // A controller's buffers are reserved for this many obstacles in range.
/// assert!(arm8r::MAX_OBSTACLES >= 64);
/// ```
pub const MAX_OBSTACLES: usize = 64;

/// An obstacle in the arm's plane: a point (`radius = 0`, the study's model) or a disc.
///
/// Clearance is measured to the obstacle's surface; the avoidance task is active while the
/// clearance is at most `influence` (the study's region of influence, ρ0).
///
/// # Examples
/// ```
/// use arm8r::Obstacle;
/// let mut o = Obstacle::disc(1.0, 2.0, 0.1, 0.3);
/// o.velocity = nalgebra::Vector2::new(0.0, -0.2); // drifting down at 0.2 m/s
/// assert!(o.is_valid());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    /// Centre [m].
    pub center: Vector2<f64>,
    /// Body radius [m]; 0 for a point obstacle.
    pub radius: f64,
    /// Distance from the surface within which the obstacle repels the arm [m].
    pub influence: f64,
    /// Velocity of the centre [m/s], for controllers that feed it forward.
    pub velocity: Vector2<f64>,
}

impl Obstacle {
    /// A point obstacle with an influence radius (the study's model).
    ///
    /// # Examples
    /// ```
    /// let o = arm8r::Obstacle::point(0.9, 1.8, 0.3);
    /// assert_eq!(o.radius, 0.0);
    /// ```
    pub fn point(x: f64, y: f64, influence: f64) -> Self {
        Self::disc(x, y, 0.0, influence)
    }

    /// A disc obstacle of body `radius`, repelling within `influence` of its surface.
    ///
    /// # Examples
    /// ```
    /// let o = arm8r::Obstacle::disc(1.0, 2.0, 0.1, 0.3);
    /// assert_eq!((o.radius, o.influence), (0.1, 0.3));
    /// assert_eq!(o.velocity, nalgebra::Vector2::zeros());
    /// ```
    pub fn disc(x: f64, y: f64, radius: f64, influence: f64) -> Self {
        Self {
            center: Vector2::new(x, y),
            radius,
            influence,
            velocity: Vector2::zeros(),
        }
    }

    /// Whether every number is finite and the radii are not negative.
    ///
    /// # Examples
    /// ```
    /// use arm8r::Obstacle;
    /// assert!(Obstacle::point(1.0, 2.0, 0.3).is_valid());
    /// assert!(!Obstacle::disc(1.0, f64::NAN, 0.1, 0.3).is_valid());
    /// assert!(!Obstacle::disc(1.0, 2.0, -0.1, 0.3).is_valid());
    /// ```
    pub fn is_valid(&self) -> bool {
        self.center.iter().all(|v| v.is_finite())
            && self.velocity.iter().all(|v| v.is_finite())
            && self.radius.is_finite()
            && self.radius >= 0.0
            && self.influence.is_finite()
            && self.influence >= 0.0
    }
}

/// How the closest point on the arm is found.
///
/// # Examples
/// ```
/// use arm8r::{closest_point, forward_kinematics, ArmModel, ArmPose, ClosestPointMethod, Obstacle};
/// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
/// let mut pose = ArmPose::new(2);
/// forward_kinematics(&arm, &[0.0, 0.0], &mut pose);
/// let o = Obstacle::point(0.55, 0.5, 0.3);
/// let exact = closest_point(&pose, &o, ClosestPointMethod::Exact);
/// let sampled = closest_point(&pose, &o, ClosestPointMethod::Sampled { dx: 0.1 });
/// assert!((exact.s - 0.55).abs() < 1e-12);
/// assert!((sampled.s - 0.5).abs() < 1e-12 || (sampled.s - 0.6).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ClosestPointMethod {
    /// Exact projection of the obstacle centre onto every link segment.
    Exact,
    /// The study's sense.m: points every `dx` along each link, the nearest one wins
    /// (first one on ties). Kept for reproducing the study.
    Sampled {
        /// Spacing of the samples along a link [m].
        dx: f64,
    },
}

/// The point of the arm closest to one obstacle.
///
/// # Examples
/// ```
/// use arm8r::{closest_point, forward_kinematics, ArmModel, ArmPose, ClosestPointMethod, Obstacle};
/// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
/// let mut pose = ArmPose::new(2);
/// forward_kinematics(&arm, &[0.0, 0.0], &mut pose);
/// let cp = closest_point(&pose, &Obstacle::disc(1.5, -0.5, 0.1, 0.3), ClosestPointMethod::Exact);
/// assert_eq!(cp.link, 1);
/// assert!((cp.clearance - 0.4).abs() < 1e-12);
/// assert!((cp.direction - nalgebra::Vector2::new(0.0, 1.0)).norm() < 1e-12); // away from it
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPoint {
    /// Link it lies on (0-based).
    pub link: usize,
    /// Distance along that link from its joint [m].
    pub s: f64,
    /// The point itself.
    pub point: Vector2<f64>,
    /// Distance from the obstacle's centre [m].
    pub distance: f64,
    /// Distance from the obstacle's surface (`distance − radius`), negative inside [m].
    pub clearance: f64,
    /// Unit vector from the obstacle's centre to the point: the direction that increases the
    /// distance. Where the point coincides with the centre it is the link's left normal, so
    /// it is always finite.
    pub direction: Vector2<f64>,
}

/// The point of a segment closest to a given point, from [`segment_closest_point`].
///
/// # Examples
/// ```
/// use arm8r::segment_closest_point;
/// use nalgebra::Vector2;
/// let sp = segment_closest_point(Vector2::new(0.0, 0.0), Vector2::new(2.0, 0.0), Vector2::new(0.5, 1.0));
/// assert_eq!((sp.t, sp.s, sp.point), (0.25, 0.5, Vector2::new(0.5, 0.0)));
/// assert_eq!(sp.offset, Vector2::new(0.0, -1.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentPoint {
    /// Where it lies on the segment: 0 at its start, 1 at its end.
    pub t: f64,
    /// Its distance along the segment from the start [m].
    pub s: f64,
    /// The point itself.
    pub point: Vector2<f64>,
    /// From the given point to the closest one (`point − c`).
    pub offset: Vector2<f64>,
    /// The segment, end minus start.
    segment: Vector2<f64>,
}

impl SegmentPoint {
    /// The squared distance from the given point [m²].
    ///
    /// # Examples
    /// ```
    /// use nalgebra::Vector2;
    /// let sp = arm8r::segment_closest_point(Vector2::zeros(), Vector2::new(1.0, 0.0), Vector2::new(4.0, 4.0));
    /// assert_eq!(sp.distance_squared(), 25.0);
    /// ```
    pub fn distance_squared(&self) -> f64 {
        self.offset.norm_squared()
    }

    /// The distance from the given point [m].
    ///
    /// # Examples
    /// ```
    /// use nalgebra::Vector2;
    /// let sp = arm8r::segment_closest_point(Vector2::zeros(), Vector2::new(1.0, 0.0), Vector2::new(4.0, 4.0));
    /// assert_eq!(sp.distance(), 5.0);
    /// ```
    pub fn distance(&self) -> f64 {
        self.offset.norm()
    }

    /// The unit vector from the given point to the closest one: the direction that
    /// increases the distance. Where the two coincide it is the segment's left normal
    /// (+x for a segment of zero length), so it is always finite.
    ///
    /// # Examples
    /// ```
    /// use arm8r::segment_closest_point;
    /// use nalgebra::Vector2;
    /// let (a, b) = (Vector2::new(0.0, 0.0), Vector2::new(2.0, 0.0));
    /// let below = segment_closest_point(a, b, Vector2::new(1.0, -0.5));
    /// assert_eq!(below.direction(), Vector2::new(0.0, 1.0));
    /// let on = segment_closest_point(a, b, Vector2::new(1.0, 0.0));
    /// assert_eq!(on.direction(), Vector2::new(0.0, 1.0));
    /// ```
    pub fn direction(&self) -> Vector2<f64> {
        let d = self.distance();
        let len2 = self.segment.norm_squared();
        if d > 1e-12 {
            self.offset / d
        } else if len2 > 0.0 {
            Vector2::new(-self.segment.y, self.segment.x) / len2.sqrt()
        } else {
            Vector2::new(1.0, 0.0)
        }
    }
}

/// The point of segment `a`–`b` closest to `c` (exact projection, clamped to the segment).
///
/// Every exact distance from a link to an obstacle is measured with this one routine.
///
/// # Examples
/// ```
/// use arm8r::segment_closest_point;
/// use nalgebra::Vector2;
/// let sp = segment_closest_point(Vector2::new(0.0, 0.0), Vector2::new(2.0, 0.0), Vector2::new(3.0, 1.0));
/// assert_eq!((sp.t, sp.s), (1.0, 2.0)); // beyond the end: the end
/// assert_eq!(sp.distance_squared(), 2.0);
/// ```
pub fn segment_closest_point(a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>) -> SegmentPoint {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((c - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let point = a + t * ab;
    SegmentPoint {
        t,
        s: t * len2.sqrt(),
        point,
        offset: point - c,
        segment: ab,
    }
}

/// The clearance of link `link` (0-based) of `pose` to `obstacle` (distance from its
/// surface, negative inside) and the link's point closest to it (exact).
///
/// # Examples
/// ```
/// use arm8r::{forward_kinematics, link_clearance, ArmModel, ArmPose, Obstacle};
/// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
/// let mut pose = ArmPose::new(2);
/// forward_kinematics(&arm, &[0.0, 0.0], &mut pose); // along +x
/// let (clearance, sp) = link_clearance(&pose, 1, &Obstacle::disc(1.5, 1.0, 0.25, 0.3));
/// assert_eq!(clearance, 0.75);
/// assert_eq!(sp.s, 0.5);
/// ```
pub fn link_clearance(pose: &ArmPose, link: usize, obstacle: &Obstacle) -> (f64, SegmentPoint) {
    let (a, b) = pose.link(link);
    let sp = segment_closest_point(a, b, obstacle.center);
    (sp.distance() - obstacle.radius, sp)
}

/// The arm's closest point to `obstacle` in `pose`.
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, ArmPose, forward_kinematics, closest_point, ClosestPointMethod, Obstacle};
/// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
/// let mut pose = ArmPose::new(2);
/// forward_kinematics(&arm, &[0.0, 0.0], &mut pose);           // along +x
/// let cp = closest_point(&pose, &Obstacle::point(1.5, 0.5, 0.3), ClosestPointMethod::Exact);
/// assert_eq!(cp.link, 1);
/// assert!((cp.s - 0.5).abs() < 1e-12 && (cp.distance - 0.5).abs() < 1e-12);
/// ```
pub fn closest_point(
    pose: &ArmPose,
    obstacle: &Obstacle,
    method: ClosestPointMethod,
) -> ClosestPoint {
    let c = obstacle.center;
    let mut best_link = 0;
    let mut best_s = 0.0;
    let mut best_d2 = f64::INFINITY;
    for i in 0..pose.dof() {
        let (a, b) = pose.link(i);
        match method {
            ClosestPointMethod::Exact => {
                let sp = segment_closest_point(a, b, c);
                let d2 = sp.distance_squared();
                if d2 < best_d2 {
                    best_d2 = d2;
                    best_link = i;
                    best_s = sp.s;
                }
            }
            ClosestPointMethod::Sampled { dx } => {
                let ab = b - a;
                let len = ab.norm();
                let count = (len / dx + 1e-9).floor() as usize;
                // sense.m samples link 1 from its joint (s = 0), the others from s = dx.
                let first = usize::from(i > 0);
                let unit = if len > 0.0 { ab / len } else { ab };
                for k in first..=count {
                    let s = k as f64 * dx;
                    let d2 = (a + s * unit - c).norm_squared();
                    if d2 < best_d2 {
                        best_d2 = d2;
                        best_link = i;
                        best_s = s;
                    }
                }
            }
        }
    }
    let point = pose.point_on_link(best_link, best_s);
    let offset = point - c;
    let distance = offset.norm();
    let direction = if distance > 1e-12 {
        offset / distance
    } else {
        let d = pose.dirs[best_link];
        Vector2::new(-d.y, d.x)
    };
    ClosestPoint {
        link: best_link,
        s: best_s,
        point,
        distance,
        clearance: distance - obstacle.radius,
        direction,
    }
}

/// The smallest clearance of the arm to any of `obstacles` (exact), `+∞` with none.
///
/// # Examples
/// ```
/// use arm8r::{forward_kinematics, min_clearance, ArmModel, ArmPose, Obstacle};
/// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
/// let mut pose = ArmPose::new(2);
/// forward_kinematics(&arm, &[0.0, 0.0], &mut pose);
/// let obstacles = [Obstacle::disc(1.0, 0.5, 0.1, 0.3), Obstacle::point(1.0, -2.0, 0.3)];
/// assert!((min_clearance(&pose, &obstacles) - 0.4).abs() < 1e-12);
/// assert_eq!(min_clearance(&pose, &[]), f64::INFINITY);
/// ```
pub fn min_clearance(pose: &ArmPose, obstacles: &[Obstacle]) -> f64 {
    obstacles
        .iter()
        .map(|o| closest_point(pose, o, ClosestPointMethod::Exact).clearance)
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::ArmModel;
    use crate::kinematics::forward_kinematics;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn exact_closest_point_is_never_beaten_by_dense_samples(
            q in prop::collection::vec(-3.2f64..3.2, 6),
            ox in -6.0f64..6.0, oy in -6.0f64..6.0, r in 0.0f64..0.5,
        ) {
            let arm = ArmModel::new(vec![1.0, 0.6, 1.2, 0.8, 1.0, 0.5], vec![Default::default(); 6]).unwrap();
            let mut pose = ArmPose::new(6);
            forward_kinematics(&arm, &q, &mut pose);
            let o = Obstacle::disc(ox, oy, r, 0.3);
            let exact = closest_point(&pose, &o, ClosestPointMethod::Exact);
            let dense = closest_point(&pose, &o, ClosestPointMethod::Sampled { dx: 1e-3 });
            // Never farther than the samples, and the samples are within half a spacing.
            prop_assert!(exact.distance <= dense.distance + 1e-12);
            prop_assert!(dense.distance - exact.distance <= 1e-3);
            // The reported point lies on the reported link and is at the reported distance.
            prop_assert!(((exact.point - o.center).norm() - exact.distance).abs() < 1e-12);
            prop_assert!((exact.clearance - (exact.distance - r)).abs() < 1e-12);
            prop_assert!((exact.direction.norm() - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn point_on_the_obstacle_gives_a_finite_unit_direction() {
        let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
        let mut pose = ArmPose::new(2);
        forward_kinematics(&arm, &[0.0, 0.0], &mut pose);
        let cp = closest_point(
            &pose,
            &Obstacle::point(0.5, 0.0, 0.3),
            ClosestPointMethod::Exact,
        );
        assert_eq!(cp.distance, 0.0);
        assert!((cp.direction - Vector2::new(0.0, 1.0)).norm() < 1e-12);
    }

    #[test]
    fn zero_length_segment_is_its_start_with_a_finite_direction() {
        let a = Vector2::new(1.0, 2.0);
        let sp = segment_closest_point(a, a, Vector2::new(4.0, 6.0));
        assert_eq!((sp.t, sp.s, sp.point), (0.0, 0.0, a));
        assert_eq!(sp.distance(), 5.0);
        assert_eq!(sp.direction(), Vector2::new(-0.6, -0.8));
        let on = segment_closest_point(a, a, a);
        assert_eq!(on.direction(), Vector2::new(1.0, 0.0));
    }

    #[test]
    fn sampled_search_follows_sense_m_link_starts() {
        // Two links along +x; the obstacle sits right above joint 2 (s = 1 on link 1 and
        // s = 0 on link 2). sense.m never samples s = 0 on link 2, so link 1 wins the tie.
        let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
        let mut pose = ArmPose::new(2);
        forward_kinematics(&arm, &[0.0, 0.0], &mut pose);
        let cp = closest_point(
            &pose,
            &Obstacle::point(1.0, 0.2, 0.3),
            ClosestPointMethod::Sampled { dx: 0.01 },
        );
        assert_eq!(cp.link, 0);
        assert!((cp.s - 1.0).abs() < 1e-9);
    }
}
