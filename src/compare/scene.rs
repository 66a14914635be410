//! Scene generation: random, feasible start poses, goals and obstacles.

use std::f64::consts::PI;

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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

/// Scene `index` of `seed`: a collision-free random start, a goal in reach and `obstacles`
/// obstacles (points or discs) clear of the start pose by more than their influence, the
/// goal outside every body by [`GOAL_MARGIN`]. With `moving`, each obstacle drifts toward
/// the arm at a constant speed.
pub fn generate_scene(
    arm: &ArmModel,
    seed: u64,
    index: u64,
    obstacles: usize,
    moving: bool,
    influence: f64,
) -> Scenario {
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
            let clear_start =
                min_clearance(&pose, std::slice::from_ref(&o)) > influence + START_MARGIN;
            let goal_free = (goal - center).norm() > radius + GOAL_MARGIN;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::compare_arm;

    #[test]
    fn scenes_are_reproducible_and_feasible() {
        let arm = compare_arm();
        for moving in [false, true] {
            for i in 0..200 {
                let a = generate_scene(&arm, 7, i, 3, moving, 0.3);
                let b = generate_scene(&arm, 7, i, 3, moving, 0.3);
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
        let a = generate_scene(&arm, 7, 0, 1, false, 0.3);
        assert_ne!(a, generate_scene(&arm, 7, 1, 1, false, 0.3));
        assert_ne!(a, generate_scene(&arm, 8, 0, 1, false, 0.3));
    }
}
