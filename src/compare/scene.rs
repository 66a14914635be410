//! Scene generation: random, feasible start poses, goals and obstacles.

use std::f64::consts::PI;

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use serde::Serialize;

use crate::arm::ArmModel;
use crate::geometry::{min_clearance, Obstacle};
use crate::kinematics::{forward_kinematics, ArmPose};
use crate::sim::Scenario;

/// Scene generator limits.
const GOAL_RADIUS: (f64, f64) = (1.0, 7.0);
/// Goal kept this far outside every obstacle's body [m].
const GOAL_MARGIN: f64 = 0.15;
/// Start clearance above the influence distance [m].
const START_MARGIN: f64 = 0.05;
/// Speed range of a moving obstacle [m/s].
const OBSTACLE_SPEED: (f64, f64) = (0.05, 0.25);

/// What the scenes of a comparison are made of.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SceneOptions {
    /// Obstacles per scene.
    pub obstacles: usize,
    /// Obstacles move at a constant velocity.
    pub moving: bool,
    /// Influence radius given to every obstacle [m].
    pub influence: f64,
    /// Half-thickness of the links [m]: the start clearance and the goal margin are
    /// measured to the links' surface.
    pub link_radius: f64,
}

/// Scene `index` of `seed`: a collision-free random start, a goal in reach and
/// `opts.obstacles` obstacles (points or discs) clear of the start pose's surface by more
/// than their influence, the goal outside every body by [`GOAL_MARGIN`]. With `moving`,
/// each obstacle drifts toward the arm at a constant speed.
///
/// # Examples
/// ```
/// use arm8r::compare::{compare_arm, generate_scene, SceneOptions};
/// let arm = compare_arm();
/// let opts = SceneOptions { obstacles: 2, moving: true, influence: 0.3, link_radius: 0.0 };
/// let scene = generate_scene(&arm, 1, 7, &opts);
/// assert_eq!(scene, generate_scene(&arm, 1, 7, &opts)); // (seed, index) decide it
/// assert_eq!(scene.obstacles.len(), 2);
/// ```
pub fn generate_scene(arm: &ArmModel, seed: u64, index: u64, opts: &SceneOptions) -> Scenario {
    let SceneOptions {
        obstacles,
        moving,
        influence,
        link_radius,
    } = *opts;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    let n = arm.dof();
    let mut pose = ArmPose::new(n);
    loop {
        // A loosely curled start: the base joint anywhere, the others within ±70°.
        let q0: Vec<f64> = (0..n)
            .map(|i| {
                let r = if i == 0 { PI } else { 1.2 };
                let lim = &arm.limits[i];
                rng.gen_range(-r..r).clamp(lim.lower + 0.1, lim.upper - 0.1)
            })
            .collect();
        forward_kinematics(arm, &q0, &mut pose);
        let r = rng.gen_range(GOAL_RADIUS.0..GOAL_RADIUS.1);
        let a = rng.gen_range(-PI..PI);
        let goal = Vector2::new(r * a.cos(), r * a.sin());
        let tool = pose.tool();
        let mut placed = Vec::with_capacity(obstacles);
        for _ in 0..200 {
            if placed.len() == obstacles {
                break;
            }
            let radius = if rng.gen_bool(0.5) {
                0.0
            } else {
                rng.gen_range(0.1..0.5)
            };
            // Mostly in the way (near the segment from tool to goal), sometimes anywhere.
            let center = if rng.gen_bool(0.8) {
                let t = rng.gen_range(0.2..0.8);
                let along = tool + (goal - tool) * t;
                along
                    + Vector2::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
                        * (1.0 + radius)
            } else {
                let rr = rng.gen_range(1.0..7.5);
                let aa = rng.gen_range(-PI..PI);
                Vector2::new(rr * aa.cos(), rr * aa.sin())
            };
            let mut o = Obstacle::disc(center.x, center.y, radius, influence);
            if moving {
                let mid = pose.points[n / 2];
                let to = mid - center;
                let heading = to.y.atan2(to.x) + rng.gen_range(-0.8..0.8);
                let speed = rng.gen_range(OBSTACLE_SPEED.0..OBSTACLE_SPEED.1);
                o.velocity = Vector2::new(heading.cos(), heading.sin()) * speed;
            }
            let clear_start = min_clearance(&pose, std::slice::from_ref(&o)) - link_radius
                > influence + START_MARGIN;
            let goal_free = (goal - center).norm() > radius + link_radius + GOAL_MARGIN;
            if clear_start && goal_free {
                placed.push(o);
            }
        }
        if placed.len() == obstacles {
            return Scenario {
                q0,
                goal,
                obstacles: placed,
            };
        }
    }
}

/// Moves some joints of `scene`'s start to their position limits (`compare
/// --start-at-limits`): 1–3 joints, each at its limit less `margin` (half of them), at
/// the URDF's limit itself (a quarter: outside what the pipeline keeps, so it may only
/// move back in) or up to 0.05 rad inside the margin (a quarter), on a random side. The
/// moved start keeps the scene's clearance rule (every obstacle's influence plus
/// [`START_MARGIN`] away); a draw that breaks it is drawn again (up to 100 times, then the
/// start is left as it was). Drawn from the scene's own stream (`index` + 2³²), so the
/// rest of the scene is the one without the option.
///
/// # Examples
/// ```
/// use arm8r::compare::{compare_arm, generate_scene, start_at_limits, SceneOptions};
/// let arm = compare_arm();
/// let opts = SceneOptions { obstacles: 1, moving: false, influence: 0.3, link_radius: 0.025 };
/// let mut scene = generate_scene(&arm, 1, 3, &opts);
/// start_at_limits(&arm, &mut scene, 1, 3, &opts, 0.05);
/// let at = |q: f64, l: f64| (q.abs() - l).abs() <= 0.1;
/// assert!(scene.q0.iter().zip(&arm.limits).any(|(q, l)| at(*q, l.upper)));
/// ```
pub fn start_at_limits(
    arm: &ArmModel,
    scene: &mut Scenario,
    seed: u64,
    index: u64,
    opts: &SceneOptions,
    margin: f64,
) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index + (1 << 32));
    let n = arm.dof();
    let mut pose = ArmPose::new(n);
    for _ in 0..100 {
        let mut q = scene.q0.clone();
        let k = rng.gen_range(1..=3.min(n));
        for _ in 0..k {
            let i = rng.gen_range(0..n);
            let l = &arm.limits[i];
            let m = margin.min(0.5 * (l.upper - l.lower));
            let inside = match rng.gen_range(0..4) {
                0 => 0.0,
                1 => rng.gen_range(0.0..0.05),
                _ => m,
            };
            q[i] = if rng.gen_bool(0.5) {
                l.upper - inside
            } else {
                l.lower + inside
            };
        }
        forward_kinematics(arm, &q, &mut pose);
        let clear = scene.obstacles.iter().all(|o| {
            min_clearance(&pose, std::slice::from_ref(o)) - opts.link_radius
                > o.influence + START_MARGIN
        });
        if clear {
            scene.q0 = q;
            return;
        }
    }
}

/// Whether a collision can be avoided at all within `horizon` seconds: no obstacle's body,
/// moving on its straight path, comes within its radius + `link_radius` of the arm's base
/// (joint 1 at the origin, which no joint can move). A scene that fails this is
/// unavoidable: the obstacle reaches the base's capsule whatever the arm does.
///
/// # Examples
/// ```
/// use arm8r::compare::avoidable;
/// use arm8r::{Obstacle, Scenario};
/// let mut disc = Obstacle::disc(2.0, 0.5, 0.2, 0.3);
/// disc.velocity = nalgebra::Vector2::new(-0.1, 0.0); // passes 0.5 m above the base
/// let scene = Scenario { q0: vec![0.0; 8], goal: [3.0, 1.0].into(), obstacles: vec![disc] };
/// assert!(avoidable(&scene, 0.0, 30.0));
/// assert!(!avoidable(&scene, 0.3, 30.0)); // thicker links: 0.5 ≤ 0.2 + 0.3
/// assert!(avoidable(&scene, 0.3, 5.0)); // but only after 20 s
/// ```
pub fn avoidable(scene: &Scenario, link_radius: f64, horizon: f64) -> bool {
    scene.obstacles.iter().all(|o| {
        // Closest approach of c + v·t to the origin over t ∈ [0, horizon].
        let v2 = o.velocity.norm_squared();
        let t = if v2 > 0.0 {
            (-o.center.dot(&o.velocity) / v2).clamp(0.0, horizon)
        } else {
            0.0
        };
        (o.center + o.velocity * t).norm() > o.radius + link_radius
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::compare_arm;

    #[test]
    fn scenes_are_reproducible_and_feasible() {
        let arm = compare_arm();
        for moving in [false, true] {
            let opts = SceneOptions {
                obstacles: 3,
                moving,
                influence: 0.3,
                link_radius: 0.0,
            };
            for i in 0..200 {
                let a = generate_scene(&arm, 7, i, &opts);
                let b = generate_scene(&arm, 7, i, &opts);
                assert_eq!(a, b);
                a.validate(&arm).unwrap();
                assert!(!a.goal_out_of_reach(&arm));
                let r = a.goal.norm();
                assert!((GOAL_RADIUS.0..=GOAL_RADIUS.1).contains(&r));
                let mut pose = ArmPose::new(arm.dof());
                forward_kinematics(&arm, &a.q0, &mut pose);
                assert_eq!(a.obstacles.len(), 3);
                for o in &a.obstacles {
                    assert!(min_clearance(&pose, std::slice::from_ref(o)) > o.influence);
                    assert!((a.goal - o.center).norm() > o.radius + GOAL_MARGIN);
                    assert_eq!(o.velocity != Vector2::zeros(), moving);
                }
                for (q, l) in a.q0.iter().zip(&arm.limits) {
                    assert!(*q > l.lower && *q < l.upper);
                }
            }
        }
        // Different indices and seeds give different scenes.
        let one = SceneOptions {
            obstacles: 1,
            moving: false,
            influence: 0.3,
            link_radius: 0.0,
        };
        let a = generate_scene(&arm, 7, 0, &one);
        assert_ne!(a, generate_scene(&arm, 7, 1, &one));
        assert_ne!(a, generate_scene(&arm, 8, 0, &one));
    }

    #[test]
    fn thick_links_start_clear_of_the_influence_region() {
        let arm = compare_arm();
        let opts = SceneOptions {
            obstacles: 2,
            moving: false,
            influence: 0.3,
            link_radius: 0.1,
        };
        let mut pose = ArmPose::new(arm.dof());
        for i in 0..100 {
            let s = generate_scene(&arm, 3, i, &opts);
            forward_kinematics(&arm, &s.q0, &mut pose);
            for o in &s.obstacles {
                let surface = min_clearance(&pose, std::slice::from_ref(o)) - 0.1;
                assert!(surface > 0.3, "scene {i}: {surface}");
            }
        }
    }

    fn crossing(center: (f64, f64), velocity: (f64, f64), radius: f64) -> Scenario {
        let mut o = Obstacle::disc(center.0, center.1, radius, 0.3);
        o.velocity = Vector2::new(velocity.0, velocity.1);
        Scenario {
            q0: vec![0.0; 8],
            goal: Vector2::new(3.0, 1.0),
            obstacles: vec![Obstacle::point(5.0, 5.0, 0.3), o],
        }
    }

    #[test]
    fn an_obstacle_crossing_the_base_is_unavoidable() {
        // Straight over the base: unavoidable, even as a point with zero-width links.
        assert!(!avoidable(
            &crossing((3.0, 0.0), (-0.2, 0.0), 0.0),
            0.0,
            30.0
        ));
        // Passing 0.25 m from the base: a 0.2 m disc misses a bare base, not a 0.05 m link.
        let near = crossing((3.0, 0.25), (-0.2, 0.0), 0.2);
        assert!(avoidable(&near, 0.0, 30.0));
        assert!(!avoidable(&near, 0.05, 30.0));
        // Heading away, or arriving after the horizon: avoidable.
        assert!(avoidable(
            &crossing((3.0, 0.0), (0.2, 0.0), 0.3),
            0.05,
            30.0
        ));
        assert!(avoidable(
            &crossing((3.0, 0.0), (-0.2, 0.0), 0.3),
            0.05,
            10.0
        ));
        // A static obstacle is judged where it is.
        assert!(!avoidable(
            &crossing((0.1, 0.0), (0.0, 0.0), 0.2),
            0.0,
            30.0
        ));
    }
}
