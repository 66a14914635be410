//! The goal-progress stage: a controller that keeps its goal task (the task-priority
//! controllers and the qp) never moves the tool away from the goal, to first order, while
//! some step inside this step's joint bounds does not (issue 21).
//!
//! Why a stage and not only the solve: the controllers solve their tasks inside the step's
//! bounds, but with the acceleration window the step is anchored at the last command. An
//! arm that built up speed along a direction that stops paying (the tool passing the
//! closest point it can reach with the joints left free, a swing between two saturated
//! sets) keeps moving that way while the window lets it brake only by a·dt a tick: the
//! goal error grows and the controller swings back, a limit cycle. Taking out, each tick,
//! the part of the step that moves the tool away from the goal brakes exactly that motion,
//! as early as it starts, and only that motion.
//!
//! That is first order. Its second half looks ahead: a step that builds speed along a
//! direction that pays little (joints left free after others saturated, near a
//! singularity of what is left) keeps ground tick by tick until the path curves away and
//! the speed is more than the acceleration limits can brake before the error rises. So a
//! step is taken only if braking from it ([`braking_path_peak`]) would keep the error
//! within [`MOMENTUM_ALLOWANCE`] of its value now; else the arm brakes ([`brake`]), along
//! the path the last step was checked against: a gatekeeper on the goal error, as the
//! predictive safety filter is one on clearance.
//!
//! Its last half is exact ([`keep_exact_ground`]): a step whose first-order rate is zero
//! still curves off the circle around the goal in a tick. The error one tick on is
//! measured by forward kinematics and, where it is above the error now, the step is
//! projected onto a rate that takes the growth back, so with no obstacle acting the error
//! never grows from one tick to the next by more than rounding, except where the motion
//! limits leave no such step (then the status says "losing ground").

use nalgebra::Vector2;

use crate::kinematics::ArmPose;

/// What [`keep_ground`] did to the step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Ground {
    /// The step did not move the tool away from the goal: unchanged.
    Kept,
    /// The step would have; it is now the closest step inside the bounds that does not.
    Projected,
    /// Every step inside the bounds moves the tool away from the goal (the arm's speed
    /// cannot be braked in one tick within the acceleration limits): every free joint
    /// braked as hard as its bounds let it, or the step as it came where that loses less.
    /// The pipeline's look-ahead says the same where even braking from the last command
    /// lets the error rise more than [`MOMENTUM_ALLOWANCE`].
    Forced,
}

/// Relative rounding allowance on the goal error's rate: below it a step keeps its ground.
const ROUNDING: f64 = 1e-12;

/// The goal error's gradient g (d|x − goal|/dt = g·q̇) at `pose` for the goal at
/// `goal_offset` from the tool, component `i`: ê·J_i with ê = (x − goal)/|x − goal| and
/// J_i = ẑ × (tool − joint i), the true column whether or not the joint is locked.
fn gradient(pose: &ArmPose, away: Vector2<f64>, i: usize) -> f64 {
    let r = pose.tool() - pose.points[i];
    away.x * -r.y + away.y * r.x
}

/// Makes `qdot` keep its ground: if it moves the tool away from the goal (the goal
/// error's rate g·q̇ above rounding), it becomes the closest step (Euclidean, in joint
/// space) inside `bounds` whose rate is ≤ 0, the joints in `fixed` kept as they are.
///
/// That closest step is q̇(μ) = clamp(q̇ − μ·g, lo, hi) at the least μ ≥ 0 with
/// g·q̇(μ) ≤ 0 (the KKT conditions of min |q̇′ − q̇|² over the box and the half-space);
/// g·q̇(μ) is continuous, piecewise linear and non-increasing in μ, so μ is found by
/// bracketing and bisection, and the final piece solved as the line it is. If no step of
/// the box has a rate ≤ 0 (its least rate, every free joint at the bound g pushes it
/// to, is positive), every free joint is braked as hard as the box lets it (unless the
/// step as it came loses less) and the result is [`Ground::Forced`]. Allocates nothing.
///
/// `qdot` is expected inside `bounds` (the pipeline's limit stages put it there); `None`
/// means no bounds (the half-space projection alone).
pub(super) fn keep_ground(
    qdot: &mut [f64],
    pose: &ArmPose,
    goal_offset: Vector2<f64>,
    bounds: Option<(&[f64], &[f64])>,
    fixed: &[bool],
) -> Ground {
    keep_rate_below(qdot, pose, goal_offset, bounds, fixed, 0.0)
}

/// [`keep_ground`] for the half-space g·q̇ ≤ `target` (≤ 0) instead of g·q̇ ≤ 0: the
/// closest step inside `bounds` whose goal-error rate is at most `target` [m/s].
fn keep_rate_below(
    qdot: &mut [f64],
    pose: &ArmPose,
    goal_offset: Vector2<f64>,
    bounds: Option<(&[f64], &[f64])>,
    fixed: &[bool],
    target: f64,
) -> Ground {
    let distance = goal_offset.norm();
    if distance.is_nan() || distance <= 0.0 {
        return Ground::Kept;
    }
    let away = -goal_offset / distance;
    let n = qdot.len();
    let free = |i: usize| !fixed.get(i).copied().unwrap_or(false);
    let bound = |i: usize| match bounds {
        Some((lo, hi)) => (lo[i], hi[i]),
        None => (f64::NEG_INFINITY, f64::INFINITY),
    };
    let (mut rate, mut g_norm2, mut size) = (0.0, 0.0, 0.0);
    for (i, v) in qdot.iter().enumerate() {
        let g = gradient(pose, away, i);
        rate += g * v;
        size += (g * v).abs();
        if free(i) {
            g_norm2 += g * g;
        }
    }
    if rate <= target + ROUNDING * size || g_norm2 == 0.0 {
        return Ground::Kept;
    }
    // The rate at μ, from the step as it came (`qdot` is only written at the end).
    let rate_at = |mu: f64, qdot: &[f64]| -> f64 {
        (0..n)
            .map(|i| {
                let g = gradient(pose, away, i);
                if free(i) {
                    let (lo, hi) = bound(i);
                    g * (qdot[i] - mu * g).clamp(lo, hi)
                } else {
                    g * qdot[i]
                }
            })
            .sum()
    };
    let braked: f64 = (0..n)
        .map(|i| {
            let g = gradient(pose, away, i);
            let (lo, hi) = bound(i);
            match () {
                _ if !free(i) || g == 0.0 => g * qdot[i],
                _ if g > 0.0 => g * lo,
                _ => g * hi,
            }
        })
        .sum();
    if braked > target {
        // No step in the bounds keeps ground: the arm's momentum carries the tool away.
        // The step of least rate would push joints to their far bounds and build the
        // speed that carries the tool away next tick too; braking every free joint as hard
        // as the bounds let it bounds the ground lost by the arm's stopping distance,
        // after which a step from rest keeps it again. The controller's own step is kept
        // where it loses less now than braking would.
        let braking: f64 = (0..n)
            .map(|i| {
                let g = gradient(pose, away, i);
                let (lo, hi) = bound(i);
                g * if free(i) {
                    0.0f64.clamp(lo, hi)
                } else {
                    qdot[i]
                }
            })
            .sum();
        if braking < rate {
            for (i, v) in qdot.iter_mut().enumerate().filter(|(i, _)| free(*i)) {
                let (lo, hi) = bound(i);
                *v = 0.0f64.clamp(lo, hi);
            }
        }
        return Ground::Forced;
    }
    // Without clamping μ = rate/|g|² would do; clamping only flattens the descent, so the
    // root is at or beyond it: bracket by doubling, then bisect.
    let mut lo_mu = 0.0;
    let mut hi_mu = (rate - target) / g_norm2;
    for _ in 0..1100 {
        if rate_at(hi_mu, qdot) <= target {
            break;
        }
        lo_mu = hi_mu;
        hi_mu *= 2.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo_mu + hi_mu);
        if rate_at(mid, qdot) <= target {
            hi_mu = mid;
        } else {
            lo_mu = mid;
        }
    }
    // The last bracket is (to rounding) one linear piece: its root, if it keeps the rate
    // ≤ target, else the bracket's safe end.
    let (r_lo, r_hi) = (rate_at(lo_mu, qdot), rate_at(hi_mu, qdot));
    let mut mu = hi_mu;
    if r_lo > r_hi {
        let root = lo_mu + (r_lo - target) * (hi_mu - lo_mu) / (r_lo - r_hi);
        if rate_at(root, qdot) <= target {
            mu = root;
        }
    }
    for (i, v) in qdot.iter_mut().enumerate().filter(|(i, _)| free(*i)) {
        let (lo, hi) = bound(i);
        *v = (*v - mu * gradient(pose, away, i)).clamp(lo, hi);
    }
    Ground::Projected
}

/// How far the goal error may rise along a step's braking path before the look-ahead
/// brakes instead [m]. Zero would refuse every step whose straight braking line leaves a
/// curved valley of the error, though the controller would follow the valley: measured on
/// 10,000 static scenes (docs/controllers.md), 5 mm brakes where momentum would carry the
/// tool away and costs no success; the bound on ground lost is 5 cm.
const MOMENTUM_ALLOWANCE: f64 = 0.005;

/// Points of the braking path the look-ahead checks (and the start of the next step).
const BRAKING_SAMPLES: usize = 8;

/// The goal error at joint offsets λ·q̇ from `pose`, each joint stopped at its position
/// limit (`room[i]`: how far it may move down and up from where it is): exact forward
/// kinematics from the known links, every link turned by the sum of the offsets up to it,
/// one `sin_cos` per link.
fn error_along(
    pose: &ArmPose,
    goal: Vector2<f64>,
    qdot: &[f64],
    room: impl Fn(usize) -> (f64, f64),
    lambda: f64,
) -> f64 {
    let mut tip = pose.points[0];
    let mut turn = 0.0;
    for (i, v) in qdot.iter().enumerate() {
        let (down, up) = room(i);
        turn += (lambda * v).clamp(down, up);
        let link = pose.points[i + 1] - pose.points[i];
        let (s, c) = turn.sin_cos();
        tip += Vector2::new(c * link.x - s * link.y, s * link.x + c * link.y);
    }
    (tip - goal).norm()
}

/// The worst goal error along the braking path of `qdot` from `pose` (at `q`): the
/// straight line q + λ·q̇ in joint space, every joint braked at the same fraction of its
/// speed so the slowest to stop is at its acceleration limit `accel[i]` (it stops after
/// T = max |q̇_i|/a_i, at λ = dt + T/2: one step at q̇, then the braking), each joint
/// stopped at its position limit (`position`), sampled at [`BRAKING_SAMPLES`] points.
/// Sampled, not certified: it is the look-ahead that bounds how far momentum carries the
/// tool past the first-order stage, not a guarantee.
#[allow(clippy::too_many_arguments)]
pub(super) fn braking_path_peak(
    qdot: &[f64],
    pose: &ArmPose,
    goal_offset: Vector2<f64>,
    q: &[f64],
    position: Option<&[(f64, f64)]>,
    accel: &[f64],
    dt: f64,
) -> f64 {
    let e0 = goal_offset.norm();
    let stop = stopping_time(qdot, accel);
    if !(stop > 0.0 && stop.is_finite() && dt > 0.0) {
        return e0;
    }
    let goal = pose.tool() + goal_offset;
    let room_of = |i: usize| {
        position.map_or((f64::NEG_INFINITY, f64::INFINITY), |p| {
            ((p[i].0 - q[i]).min(0.0), (p[i].1 - q[i]).max(0.0))
        })
    };
    let end = dt + 0.5 * stop;
    (1..=BRAKING_SAMPLES)
        .map(|k| {
            let lambda = end * k as f64 / BRAKING_SAMPLES as f64;
            error_along(pose, goal, qdot, room_of, lambda)
        })
        .fold(e0, f64::max)
}

/// The time the slowest joint of `qdot` needs to stop at its acceleration limit
/// (max |q̇_i|/a_i) [s]: every joint braked at the same fraction of its speed stops then.
fn stopping_time(qdot: &[f64], accel: &[f64]) -> f64 {
    qdot.iter()
        .zip(accel)
        .map(|(v, a)| v.abs() / a)
        .fold(0.0, f64::max)
}

/// The look-ahead half of the stage, a gatekeeper on the goal error: `qdot` is taken only
/// if the arm could still brake from it without the error rising more than
/// [`MOMENTUM_ALLOWANCE`] above its value now ([`braking_path_peak`]); else the arm brakes
/// from the last command `prev` ([`brake`]), along the path checked when the last step
/// was taken. `None`: the step was taken as it was; else what the braking did
/// ([`Ground::Forced`] where the braked step still moves the tool away: the momentum the
/// arm came with, from another controller or a limit).
#[allow(clippy::too_many_arguments)]
pub(super) fn keep_braking_room(
    qdot: &mut [f64],
    prev: &[f64],
    pose: &ArmPose,
    goal_offset: Vector2<f64>,
    q: &[f64],
    position: Option<&[(f64, f64)]>,
    accel: &[f64],
    bounds: Option<(&[f64], &[f64])>,
    dt: f64,
) -> Option<Ground> {
    let peak = braking_path_peak(qdot, pose, goal_offset, q, position, accel, dt);
    if peak <= goal_offset.norm() + MOMENTUM_ALLOWANCE {
        return None;
    }
    brake(qdot, prev, accel, bounds, dt);
    Some(if goal_rate(pose, goal_offset, qdot) > 0.0 {
        Ground::Forced
    } else {
        Ground::Projected
    })
}

/// Growth of the goal error over one tick that the exact half of the stage lets pass [m]:
/// rounding of forward kinematics at arm scale, far below any distance a user sees.
const EXACT_ROUNDING: f64 = 1e-9;

/// Rounds of [`keep_exact_ground`]'s correction: each removes the curvature the last one
/// left to the order of the correction itself, so two suffice where the bounds allow it.
const EXACT_ROUNDS: usize = 4;

/// The second-order half of the stage: the goal error one tick on, at q + q̇·dt by exact
/// forward kinematics, is not above the error now (to [`EXACT_ROUNDING`]). A step the
/// first-order stage left tangent to the error's level set (its rate 0, say where a joint
/// limit or a scaled task bent it) still moves the tool off the circle around the goal, by
/// the arc's curvature: |t|²/(2e) for a tangent displacement t at error e, and the links'
/// own turning. That growth is measured, not bounded: the step is projected once more
/// ([`keep_ground`]'s projection) onto a rate that takes it back, g·q̇ ≤ g·q̇ − growth/dt,
/// the link-speed stage applied again (`relimit`, true where it changed the step: its
/// clamp into the bounds can bend a step), and measured again. `Ground::Forced` where the
/// bounds (the acceleration window) or the link-speed limit leave no such step in
/// [`EXACT_ROUNDS`] rounds; the step is then the one that came (relimited), and the status
/// says the arm is losing ground. Allocates nothing; one `sin_cos` per joint per round.
#[allow(clippy::too_many_arguments)]
pub(super) fn keep_exact_ground(
    qdot: &mut [f64],
    pose: &ArmPose,
    goal_offset: Vector2<f64>,
    bounds: Option<(&[f64], &[f64])>,
    fixed: &[bool],
    dt: f64,
    came: &mut [f64],
    mut relimit: impl FnMut(&mut [f64]) -> bool,
) -> Ground {
    let e0 = goal_offset.norm();
    if !(e0 > 0.0 && dt > 0.0) {
        return Ground::Kept;
    }
    let goal = pose.tool() + goal_offset;
    // Most steps head for the goal by more than a tick's curvature: no pose needed.
    if error_bound_after(pose, goal, qdot, dt) <= e0 + EXACT_ROUNDING {
        return Ground::Kept;
    }
    let unbounded = |_: usize| (f64::NEG_INFINITY, f64::INFINITY);
    let growth_of = |qdot: &[f64]| error_along(pose, goal, qdot, unbounded, dt) - e0;
    let mut growth = growth_of(qdot);
    if growth <= EXACT_ROUNDING {
        return Ground::Kept;
    }
    came.copy_from_slice(qdot);
    for _ in 0..EXACT_ROUNDS {
        // Aim a little below the measured growth, so rounding lands on the kept side.
        let target = goal_rate(pose, goal_offset, qdot) - (growth + EXACT_ROUNDING) / dt;
        if keep_rate_below(qdot, pose, goal_offset, bounds, fixed, target.min(0.0))
            == Ground::Forced
        {
            break;
        }
        relimit(qdot);
        growth = growth_of(qdot);
        if growth <= EXACT_ROUNDING {
            return Ground::Projected;
        }
    }
    qdot.copy_from_slice(came);
    Ground::Forced
}

/// An upper bound on the goal error at q + q̇·dt, without trigonometry: under constant
/// joint velocities link k turns at ω_k = Σ_{j≤k} q̇_j, so the tool's acceleration is at
/// most A = Σ l_k·ω_k² and it ends within A·dt²/2 of its first-order position
/// x + J·q̇·dt (Taylor with the remainder bounded); the error is at most the distance from
/// there to the goal plus that.
fn error_bound_after(pose: &ArmPose, goal: Vector2<f64>, qdot: &[f64], dt: f64) -> f64 {
    let tool = pose.tool();
    let (mut velocity, mut accel, mut omega) = (Vector2::zeros(), 0.0, 0.0);
    for (i, v) in qdot.iter().enumerate() {
        let r = tool - pose.points[i];
        velocity += Vector2::new(-r.y, r.x) * *v;
        omega += v;
        accel += (pose.points[i + 1] - pose.points[i]).norm() * omega * omega;
    }
    ((tool + velocity * dt - goal).norm() + 0.5 * accel * dt * dt) * (1.0 + 1e-12)
}

/// The goal error's rate g·q̇ of `qdot` at `pose` [m/s]: positive moves the tool away.
fn goal_rate(pose: &ArmPose, goal_offset: Vector2<f64>, qdot: &[f64]) -> f64 {
    let distance = goal_offset.norm();
    if distance.is_nan() || distance <= 0.0 {
        return 0.0;
    }
    let away = -goal_offset / distance;
    (qdot.iter().enumerate())
        .map(|(i, v)| gradient(pose, away, i) * v)
        .sum()
}

/// The braking step from the last command `prev`: every joint slowed by the same fraction
/// dt/T of its speed, T the time the slowest to stop needs at its acceleration limit (so
/// the arm follows the braking path [`braking_path_peak`] checked), put in `bounds`.
pub(super) fn brake(
    qdot: &mut [f64],
    prev: &[f64],
    accel: &[f64],
    bounds: Option<(&[f64], &[f64])>,
    dt: f64,
) {
    let stop = stopping_time(prev, accel);
    let keep = if stop > dt && stop.is_finite() {
        1.0 - dt / stop
    } else {
        0.0
    };
    for (i, (v, p)) in qdot.iter_mut().zip(prev).enumerate() {
        let (lo, hi) = bounds.map_or((f64::NEG_INFINITY, f64::INFINITY), |(l, h)| (l[i], h[i]));
        *v = (p * keep).clamp(lo, hi);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::ArmModel;
    use crate::kinematics::forward_kinematics;
    use proptest::prelude::*;

    fn rate(pose: &ArmPose, goal_offset: Vector2<f64>, qdot: &[f64]) -> f64 {
        let away = -goal_offset / goal_offset.norm();
        (0..qdot.len())
            .map(|i| gradient(pose, away, i) * qdot[i])
            .sum()
    }

    /// The default arm at `q`, its pose, the goal and its offset from the tool.
    fn posed(q: &[f64], goal: (f64, f64)) -> (ArmModel, ArmPose, Vector2<f64>, Vector2<f64>) {
        let arm = ArmModel::default_arm();
        let mut pose = ArmPose::new(arm.dof());
        forward_kinematics(&arm, q, &mut pose);
        let goal = Vector2::new(goal.0, goal.1);
        let offset = goal - pose.tool();
        (arm, pose, goal, offset)
    }

    /// The tool at q + q̇·dt, forward kinematics from scratch.
    fn tool_after(arm: &ArmModel, q: &[f64], qdot: &[f64], dt: f64) -> Vector2<f64> {
        let next: Vec<f64> = q.iter().zip(qdot).map(|(q, v)| q + v * dt).collect();
        let mut at = ArmPose::new(arm.dof());
        forward_kinematics(arm, &next, &mut at);
        at.tool()
    }

    /// A pose, a step, the box's half-widths below and above the step, a goal.
    type Case = (Vec<f64>, Vec<f64>, Vec<(f64, f64)>, (f64, f64));

    fn case() -> impl Strategy<Value = Case> {
        (
            prop::collection::vec(-3.0..3.0f64, 8),
            prop::collection::vec(-1.5..1.5f64, 8),
            prop::collection::vec((0.0..1.0f64, 0.0..1.0f64), 8),
            (-8.0..8.0f64, -8.0..8.0f64),
        )
    }

    /// A box around `qdot` (so `qdot` is inside it), from shares of 0.5 rad/s.
    fn boxed(qdot: &[f64], widths: &[(f64, f64)]) -> (Vec<f64>, Vec<f64>) {
        let lo = qdot
            .iter()
            .zip(widths)
            .map(|(v, w)| v - 0.5 * w.0)
            .collect();
        let hi = qdot
            .iter()
            .zip(widths)
            .map(|(v, w)| v + 0.5 * w.1)
            .collect();
        (lo, hi)
    }

    proptest! {
        /// The braking path's error is the goal error of exact forward kinematics at
        /// q + λ·q̇ (each joint stopped at its limit) at the sampled λ, and never below the
        /// error now; braking slows every joint by the same fraction, at most its a·dt,
        /// inside the bounds.
        #[test]
        fn the_braking_path_is_exact_kinematics_and_braking_slows_every_joint_alike(
            (q, qdot, widths, goal) in case(),
            accel in prop::collection::vec(0.3..2.5f64, 8),
            dt in prop::sample::select(vec![0.001, 0.01, 0.05]),
        ) {
            let (arm, pose, goal, offset) = posed(&q, goal);
            let position: Vec<(f64, f64)> = q.iter().map(|v| (v - 0.4, v + 0.3)).collect();
            let peak = braking_path_peak(&qdot, &pose, offset, &q, Some(&position), &accel, dt);
            let stop = qdot.iter().zip(&accel).map(|(v, a)| v.abs() / a).fold(0.0, f64::max);
            let end = dt + 0.5 * stop;
            let mut worst = offset.norm();
            let mut at = ArmPose::new(8);
            for k in 1..=BRAKING_SAMPLES {
                let lambda = end * k as f64 / BRAKING_SAMPLES as f64;
                let qk: Vec<f64> = (0..8)
                    .map(|i| (q[i] + lambda * qdot[i]).clamp(position[i].0, position[i].1))
                    .collect();
                forward_kinematics(&arm, &qk, &mut at);
                worst = worst.max((at.tool() - goal).norm());
            }
            prop_assert!((peak - worst).abs() <= 1e-9 * (1.0 + worst), "{peak} vs {worst}");
            prop_assert!(peak >= offset.norm());
            let (lo, hi) = boxed(&qdot, &widths);
            let mut braked = vec![0.0; 8];
            brake(&mut braked, &qdot, &accel, None, dt);
            let fraction = braked.iter().zip(&qdot).find(|(_, p)| p.abs() > 1e-9).map(|(b, p)| b / p);
            for i in 0..8 {
                prop_assert!((braked[i] - qdot[i]).abs() <= accel[i] * dt * (1.0 + 1e-12) + 1e-15);
                prop_assert!(braked[i].abs() <= qdot[i].abs());
                if let Some(f) = fraction {
                    prop_assert!((braked[i] - f * qdot[i]).abs() <= 1e-12, "{braked:?} vs {qdot:?}");
                }
            }
            brake(&mut braked, &qdot, &accel, Some((&lo, &hi)), dt);
            for i in 0..8 {
                prop_assert!(braked[i] >= lo[i] && braked[i] <= hi[i]);
            }
        }

        /// The step stays in its bounds, and either keeps its ground (rate ≤ rounding) or
        /// was forced, and then no step of the box does better than it.
        #[test]
        fn the_step_stays_in_its_bounds_and_never_loses_ground_where_a_step_would_not(
            (q, qdot, widths, goal) in case(),
        ) {
            let arm = ArmModel::default_arm();
            let mut pose = ArmPose::new(8);
            forward_kinematics(&arm, &q, &mut pose);
            let offset = Vector2::new(goal.0, goal.1) - pose.tool();
            let (lo, hi) = boxed(&qdot, &widths);
            let mut step = qdot.clone();
            let fixed = [false; 8];
            let what = keep_ground(&mut step, &pose, offset, Some((&lo, &hi)), &fixed);
            for i in 0..8 {
                prop_assert!(step[i] >= lo[i] && step[i] <= hi[i], "joint {i} left its bounds");
            }
            let after = rate(&pose, offset, &step);
            let size: f64 = qdot.iter().map(|v| v.abs()).sum::<f64>() * 8.0;
            match what {
                Ground::Kept => {
                    prop_assert_eq!(&step, &qdot);
                    prop_assert!(after <= 1e-10 * size.max(1.0));
                }
                Ground::Projected => prop_assert!(after <= 1e-10 * size.max(1.0), "rate {after}"),
                Ground::Forced => {
                    // No corner of the box keeps ground (so no step of it does), and the
                    // step is the braked one or, where that loses more, the one that came.
                    let mut least = 0.0;
                    let braked: Vec<f64> = (0..8).map(|i| 0.0f64.clamp(lo[i], hi[i])).collect();
                    for i in 0..8 {
                        let g = gradient(&pose, -offset / offset.norm(), i);
                        least += g * if g > 0.0 { lo[i] } else { hi[i] };
                    }
                    prop_assert!(least > 0.0);
                    let (r_braked, r_came) = (rate(&pose, offset, &braked), rate(&pose, offset, &qdot));
                    if r_braked < r_came {
                        prop_assert_eq!(&step, &braked);
                    } else {
                        prop_assert_eq!(&step, &qdot);
                    }
                }
            }
        }

        /// The pose-free bound is never below the error one tick on.
        #[test]
        fn the_error_bound_one_tick_on_is_never_below_the_error(
            (q, qdot, _widths, goal) in case(),
            dt in prop::sample::select(vec![0.001, 0.01, 0.05, 0.2]),
        ) {
            let arm = ArmModel::default_arm();
            let mut pose = ArmPose::new(8);
            forward_kinematics(&arm, &q, &mut pose);
            let goal = Vector2::new(goal.0, goal.1);
            let exact = (tool_after(&arm, &q, &qdot, dt) - goal).norm();
            let bound = error_bound_after(&pose, goal, &qdot, dt);
            prop_assert!(bound >= exact - 1e-12, "{bound} < {exact}");
        }

        /// The exact half: the step stays in its bounds and either the goal error at
        /// q + q̇·dt (forward kinematics from scratch) is at most the error now, or no step
        /// was found in the bounds and the step is the one that came, unchanged.
        #[test]
        fn one_tick_on_the_error_is_not_above_the_error_now_or_the_step_is_forced(
            (q, qdot, widths, goal) in case(),
            dt in prop::sample::select(vec![0.001, 0.01, 0.05]),
        ) {
            let (arm, pose, goal, offset) = posed(&q, goal);
            let (lo, hi) = boxed(&qdot, &widths);
            // The first-order stage first, as in the pipeline.
            let mut step = qdot.clone();
            prop_assume!(keep_ground(&mut step, &pose, offset, Some((&lo, &hi)), &[false; 8]) != Ground::Forced);
            let first = step.clone();
            let mut came = vec![0.0; 8];
            let what = keep_exact_ground(&mut step, &pose, offset, Some((&lo, &hi)), &[false; 8], dt, &mut came, |_| false);
            for i in 0..8 {
                prop_assert!(step[i] >= lo[i] && step[i] <= hi[i], "joint {i} left its bounds");
            }
            let growth = (tool_after(&arm, &q, &step, dt) - goal).norm() - offset.norm();
            match what {
                Ground::Kept => {
                    prop_assert_eq!(&step, &first);
                    prop_assert!(growth <= 1e-8, "grew {growth}");
                }
                Ground::Projected => prop_assert!(growth <= 1e-8, "grew {growth}"),
                Ground::Forced => prop_assert_eq!(&step, &first),
            }
        }

        /// The projected step is the closest one that keeps its ground (the KKT
        /// conditions): it is clamp(q̇ − μ·g) for one μ ≥ 0, so every joint strictly
        /// inside its bounds moved by the same multiple of its gradient, every clamped one
        /// by at most that multiple, and the rate is 0 (the half-space is tight).
        #[test]
        fn the_projection_changes_the_step_no_more_than_it_must(
            (q, qdot, widths, goal) in case(),
        ) {
            let arm = ArmModel::default_arm();
            let mut pose = ArmPose::new(8);
            forward_kinematics(&arm, &q, &mut pose);
            let offset = Vector2::new(goal.0, goal.1) - pose.tool();
            let away = -offset / offset.norm();
            let (lo, hi) = boxed(&qdot, &widths);
            let mut step = qdot.clone();
            let what = keep_ground(&mut step, &pose, offset, Some((&lo, &hi)), &[false; 8]);
            prop_assume!(what == Ground::Projected);
            let g: Vec<f64> = (0..8).map(|i| gradient(&pose, away, i)).collect();
            let inside: Vec<f64> = (0..8)
                .filter(|&i| step[i] > lo[i] + 1e-9 && step[i] < hi[i] - 1e-9 && g[i].abs() > 1e-6)
                .map(|i| (qdot[i] - step[i]) / g[i])
                .collect();
            let scale = 1.0 + g.iter().map(|v| v.abs()).fold(0.0, f64::max);
            if let Some(&mu) = inside.first() {
                prop_assert!(mu >= -1e-9);
                for m in &inside {
                    prop_assert!((m - mu).abs() <= 1e-6 * (1.0 + mu.abs()) * scale, "{inside:?}");
                }
                for i in 0..8 {
                    // A clamped joint stopped at its bound before the multiple ran out.
                    prop_assert!((qdot[i] - step[i]).abs() <= (mu * g[i]).abs() + 1e-9);
                }
            }
            prop_assert!(rate(&pose, offset, &step).abs() <= 1e-9 * scale, "not tight");
        }
    }

    #[test]
    fn without_bounds_the_step_is_projected_onto_the_half_space() {
        let arm = ArmModel::default_arm();
        let mut pose = ArmPose::new(8);
        forward_kinematics(&arm, &[0.0; 8], &mut pose);
        // The arm lies along x; a goal straight ahead of the tool, a step that pulls the
        // tool back along x (joint 1 cannot move it along x, so take a folded pose).
        let q = [0.3, -0.6, 0.9, -0.4, 0.2, 0.5, -0.7, 0.1];
        forward_kinematics(&arm, &q, &mut pose);
        let offset = Vector2::new(1.0, 0.5);
        let mut step: Vec<f64> = (0..8)
            .map(|i| -gradient(&pose, -offset / offset.norm(), i))
            .collect();
        step.iter_mut().for_each(|v| *v = -*v); // straight up the gradient: away from the goal
        assert!(rate(&pose, offset, &step) > 0.0);
        assert_eq!(
            keep_ground(&mut step, &pose, offset, None, &[false; 8]),
            Ground::Projected
        );
        let r = rate(&pose, offset, &step);
        assert!(r.abs() < 1e-9, "{r}");
        assert!(
            step.iter().all(|v| v.abs() < 1e-9),
            "a step along g projects to zero"
        );
    }

    #[test]
    fn fixed_joints_keep_their_step() {
        let arm = ArmModel::default_arm();
        let mut pose = ArmPose::new(8);
        let q = [0.3, -0.6, 0.9, -0.4, 0.2, 0.5, -0.7, 0.1];
        forward_kinematics(&arm, &q, &mut pose);
        let offset = Vector2::new(-2.0, 1.0);
        let away = -offset / offset.norm();
        let mut step: Vec<f64> = (0..8).map(|i| gradient(&pose, away, i)).collect();
        let before = step.clone();
        let mut fixed = [false; 8];
        fixed[2] = true;
        fixed[5] = true;
        let what = keep_ground(&mut step, &pose, offset, None, &fixed);
        assert_eq!(what, Ground::Projected);
        assert_eq!((step[2], step[5]), (before[2], before[5]));
        assert!(rate(&pose, offset, &step) <= 1e-9);
    }
}
