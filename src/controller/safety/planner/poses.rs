//! The poses the plan search moves to: folded away from each obstacle's path, folded
//! and stretched in every direction, the start pose turned at the base or with its outer
//! links folded, and random ones. None is tuned to a scene: they are shapes of the arm.

use std::f64::consts::PI;

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::PlanLimits;
use crate::arm::ArmModel;
use crate::geometry::Obstacle;

/// Base directions of the shapes drawn all around.
const DIRECTIONS: usize = 16;
/// Random poses.
const RANDOM: usize = 32;
/// Fold angle of a zigzag: the next link comes nearly straight back [rad].
const FOLD: f64 = 3.0;
/// Seed of the random poses (the stream is the caller's: [`super::PLAN_STREAM`]).
const SEED: u64 = 0x5749_544e;

/// The library for a start pose `q0` among `obstacles` (where they are now, moving at
/// their velocities), most promising first: shapes pointing away from each obstacle's
/// path, then the start pose turned or folded, then shapes all around, then random poses;
/// each clamped into the position limits.
pub(super) fn library(
    arm: &ArmModel,
    q0: &[f64],
    obstacles: &[Obstacle],
    limits: &PlanLimits,
    stream: u64,
) -> Vec<Vec<f64>> {
    let n = arm.dof();
    let horizon = limits.steps as f64 * limits.dt;
    let mut out: Vec<Vec<f64>> = Vec::new();
    // Away from where each obstacle's path passes the base closest, and from the mean of
    // those directions.
    let mut sum = Vector2::zeros();
    let mut aways = Vec::new();
    for o in obstacles {
        let v2 = o.velocity.norm_squared();
        let t = if v2 > 0.0 {
            (-o.center.dot(&o.velocity) / v2).clamp(0.0, horizon)
        } else {
            0.0
        };
        let near = o.center + o.velocity * t;
        let dir = near / near.norm().max(1e-9);
        sum += dir;
        aways.push((-near.y).atan2(-near.x));
    }
    if sum.norm() > 1e-9 {
        aways.insert(0, (-sum.y).atan2(-sum.x));
    }
    for &a in &aways {
        for da in [0.0, 0.5, -0.5, 1.0, -1.0] {
            out.push(zigzag(n, a + da, 0));
            out.push(zigzag(n, a + da, n / 2));
        }
    }
    // The start pose turned at the base, and with its outer links folded.
    for d in [
        0.3, -0.3, 0.6, -0.6, 1.0, -1.0, 1.6, -1.6, 2.3, -2.3, 3.0, -3.0,
    ] {
        let mut q = q0.to_vec();
        q[0] += d;
        out.push(q);
    }
    for keep in 1..n {
        let mut q = q0.to_vec();
        for (i, v) in q.iter_mut().enumerate().skip(keep) {
            *v = if (i - keep) % 2 == 0 { FOLD } else { -FOLD };
        }
        out.push(q);
    }
    for k in 0..DIRECTIONS {
        let a = -PI + 2.0 * PI * k as f64 / DIRECTIONS as f64;
        out.push(zigzag(n, a, 0));
        out.push(zigzag(n, a, n / 2));
        out.push(curl(n, a, 2.0 * PI / n as f64));
        out.push(curl(n, a, -2.0 * PI / n as f64));
        let mut straight = vec![0.0; n];
        straight[0] = a;
        out.push(straight);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    rng.set_stream(stream);
    for _ in 0..RANDOM {
        out.push(
            limits
                .position
                .iter()
                .map(|(lo, hi)| rng.gen_range(*lo..*hi))
                .collect(),
        );
    }
    for q in &mut out {
        q[0] = wrap(q[0]);
        for (v, (lo, hi)) in q.iter_mut().zip(&limits.position) {
            *v = v.clamp(*lo, *hi);
        }
    }
    out
}

/// The base at `angle`, the first `straight` further links straight, then every link
/// folded back on the one before (the arm compact along `angle`).
fn zigzag(n: usize, angle: f64, straight: usize) -> Vec<f64> {
    let mut q = vec![0.0; n];
    q[0] = angle;
    let mut sign = 1.0;
    for v in q.iter_mut().skip(1 + straight) {
        *v = sign * FOLD;
        sign = -sign;
    }
    q
}

/// The base at `angle`, every joint turned by `bend`: a polygon through the base.
fn curl(n: usize, angle: f64, bend: f64) -> Vec<f64> {
    let mut q = vec![bend; n];
    q[0] = angle;
    q
}

/// `a` in (−π, π].
fn wrap(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w == -PI {
        PI
    } else {
        w
    }
}
