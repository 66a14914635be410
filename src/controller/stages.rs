//! The stages of one pipeline step, each a free function that does one thing to q̇ and
//! says what it did, in the manner of MoveIt Servo's `utils/common.cpp`. The order and
//! the floating-point operations are the pipeline's contract: change them and every
//! recorded figure changes.

use nalgebra::Vector2;

use super::motion::{acceleration_scale, braking_rates, max_point_speed, meet};
use super::{Conditions, ControlInput, Controller, ControllerReport, Sensed, StatusCode};
use crate::arm::ArmModel;
use crate::geometry::{ClosestPointMethod, Obstacle};
use crate::kinematics::ArmPose;

/// What a limiting stage did to q̇: the uniform factor it scaled q̇ by (1: none) and the
/// condition it reports, if any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Effect {
    pub scale: f64,
    pub status: Option<StatusCode>,
}

impl Effect {
    const NONE: Effect = Effect {
        scale: 1.0,
        status: None,
    };
}

/// What the safety stage did to the command (declared with the stages that read it:
/// the status classification below).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Action {
    /// Certified as it was (or nothing to check).
    Passed,
    /// Changed; `cut` if less than half of the nominal was kept along its direction.
    Modified { cut: bool },
    /// Nothing certified, not even standing still: the safest step found is sent.
    AtRisk,
    /// Nothing certified but standing still: zero is sent.
    Halted,
    /// The command had no certified backup: the committed backup's next step is sent.
    Backup,
    /// No certified backup from any step within the limits: the best step within them is
    /// sent.
    Unprotected,
}

/// The joint limits the guarding stages keep, derived from the arm once.
#[derive(Debug, Clone, Default)]
pub(super) struct Limits {
    /// Each joint's velocity limit, if the velocity-limit stage is on.
    pub velocity: Option<Vec<f64>>,
    /// Each joint's position limits less the margin, if the position-limit stage is on.
    pub position: Option<Vec<(f64, f64)>>,
    /// Each joint's acceleration limit (∞: none), if the acceleration stage is on.
    pub acceleration: Option<Vec<f64>>,
    /// The speed no point of the arm may exceed, if the link-speed stage is on [m/s].
    pub link_speed: Option<f64>,
}

impl Limits {
    /// The most joint `i`'s velocity may change in one step of `dt` (∞: no limit).
    pub fn dv(&self, i: usize, dt: f64) -> f64 {
        self.acceleration
            .as_ref()
            .map_or(f64::INFINITY, |a| a[i] * dt)
    }

    /// The velocities that keep joint `i` at `q` inside its position limits `(lo, hi)`
    /// with room to brake (see [`braking_rates`]).
    pub fn position_rates(&self, i: usize, q: f64, (lo, hi): (f64, f64), dt: f64) -> (f64, f64) {
        braking_rates(q, lo, hi, dt, self.dv(i, dt))
    }

    /// The bounds of every joint's q̇ this step that a controller is given to solve in
    /// ([`Sensed::bounds`]): the velocity limits, met with the braking position rates, met
    /// with the acceleration window (as [`Limits::step_bounds`]) where that stage is on.
    /// False (and nothing written) when none of those stages is on.
    pub fn joint_bounds(
        &self,
        q: &[f64],
        prev: &[f64],
        dt: f64,
        lo: &mut [f64],
        hi: &mut [f64],
    ) -> bool {
        if self.step_bounds(q, prev, dt, lo, hi) {
            return true;
        }
        if self.velocity.is_none() && self.position.is_none() {
            return false;
        }
        for i in 0..q.len() {
            (lo[i], hi[i]) = self.velocity_and_braking(i, q[i], dt);
        }
        true
    }

    /// Joint `i`'s velocity limits at `q` met with the braking rates before its position
    /// limits (each side unbounded where its stage is off): also the safety filter's
    /// bounds when the acceleration stage is off.
    pub(super) fn velocity_and_braking(&self, i: usize, q: f64, dt: f64) -> (f64, f64) {
        let (mut l, mut h) = match &self.velocity {
            Some(v) => (-v[i], v[i]),
            None => (f64::NEG_INFINITY, f64::INFINITY),
        };
        if let Some(p) = &self.position {
            let (rl, rh) = self.position_rates(i, q, p[i], dt);
            l = l.max(rl);
            h = h.min(rh);
        }
        (l, h)
    }

    /// The bounds of every joint's q̇ this step when the acceleration stage is on: the
    /// velocity limits and braking position rates, met with the window `prev ± a·dt`
    /// (which yields to them where they do not meet, so the bounds are never empty).
    /// False (and nothing written) when the stage is off.
    pub fn step_bounds(
        &self,
        q: &[f64],
        prev: &[f64],
        dt: f64,
        lo: &mut [f64],
        hi: &mut [f64],
    ) -> bool {
        let Some(accel) = &self.acceleration else {
            return false;
        };
        for i in 0..q.len() {
            let (l, h) = self.velocity_and_braking(i, q[i], dt);
            let room = accel[i] * dt;
            (lo[i], hi[i]) = meet(l, h, prev[i] - room, prev[i] + room);
        }
        true
    }
}

/// Input the pipeline refuses: wrong sizes, NaN or infinity, a non-positive period.
pub(super) fn check_input(
    input: &ControlInput<'_>,
    dof: usize,
    qdot: &[f64],
) -> Result<(), StatusCode> {
    let finite2 = |v: &Vector2<f64>| v.x.is_finite() && v.y.is_finite();
    let valid = input.q.len() == dof
        && input.q.iter().all(|v| v.is_finite())
        && finite2(&input.goal)
        && input.dt.is_finite()
        && input.dt > 0.0
        && input.obstacles.iter().all(|o| o.is_valid())
        && qdot.len() == dof;
    if valid {
        Ok(())
    } else {
        Err(StatusCode::InvalidInput)
    }
}

/// What sensing found that the report and the later stages need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Sight {
    /// End-effector distance from the goal [m].
    pub goal_error: f64,
    /// Smallest clearance to any obstacle (∞ without obstacles) [m].
    pub min_clearance: f64,
    /// The obstacle of that clearance (the first one on ties).
    pub nearest: Option<usize>,
    /// Whether the arm is inside some obstacle's influence region.
    pub any_active: bool,
}

/// Senses the arm at `input.q` into `sensed` (see [`Sensed::update`]); `known` is the
/// pose of `input.q` on `arm` if the caller has it (no forward kinematics then).
pub(super) fn sense(
    sensed: &mut Sensed,
    arm: &ArmModel,
    input: &ControlInput<'_>,
    method: ClosestPointMethod,
    known: Option<&ArmPose>,
) -> Sight {
    match known {
        Some(pose) => {
            sensed.pose.copy_from(pose);
            sensed.update_at_pose(input.goal, input.obstacles, method);
        }
        None => sensed.update(arm, input.q, input.goal, input.obstacles, method),
    }
    let mut sight = Sight {
        goal_error: sensed.goal_error(),
        min_clearance: f64::INFINITY,
        nearest: None,
        any_active: sensed.nearest_active(input.obstacles).is_some(),
    };
    for (k, cp) in sensed.closest.iter().enumerate() {
        if cp.clearance < sight.min_clearance {
            sight.min_clearance = cp.clearance;
            sight.nearest = Some(k);
        }
    }
    sight
}

/// Runs the controller into `qdot` (or holds still if `hold`). A joint the step would
/// carry past its position limit is then locked and the controller solves again with the
/// others (saturation in the null space, in the manner of Flacco et al. 2012), so the
/// tasks, avoidance first of all, are kept by the joints that can still move instead of
/// being bent by a clamp. With `held` (the joints locked at the last step), a joint stays
/// locked while it is near its limit and the controller would move it away only slowly
/// (hysteresis), so it does not alternate hold and release from step to step; `held` is
/// then updated to this step's locks.
pub(super) fn solve(
    controller: &mut dyn Controller,
    sensed: &mut Sensed,
    input: &ControlInput<'_>,
    hold: bool,
    limits: &Limits,
    held: Option<&mut [bool]>,
    qdot: &mut [f64],
) -> ControllerReport {
    let mut out = if hold {
        qdot.iter_mut().for_each(|v| *v = 0.0);
        ControllerReport::plain(sensed.j1_svd.sigma_min())
    } else {
        controller.compute(input, sensed, qdot)
    };
    let Some(position) = &limits.position else {
        return out;
    };
    let mut sticky = false;
    if let Some(held) = held.as_deref() {
        sticky = keep_held(qdot, input, position, limits, held, sensed);
    }
    for round in 0..qdot.len() {
        let violators = lock_violators(qdot, input, position, limits, sensed);
        let newly = violators || (round == 0 && sticky);
        if !newly || sensed.locked.iter().all(|l| *l) {
            break;
        }
        for (c, _) in sensed.locked.iter().enumerate().filter(|(_, l)| **l) {
            sensed.j1[(0, c)] = 0.0;
            sensed.j1[(1, c)] = 0.0;
        }
        sensed.j1_svd.factor(&sensed.j1);
        out = controller.compute(input, sensed, qdot);
        for (v, _) in qdot.iter_mut().zip(&sensed.locked).filter(|(_, l)| **l) {
            *v = 0.0;
        }
    }
    if let Some(held) = held {
        held.copy_from_slice(&sensed.locked);
    }
    out
}

/// Share of a joint's velocity limit it must be asked to move away from its limit at
/// before a lock from the last step is released.
const RELEASE_SHARE: f64 = 0.1;

/// Locks again every joint locked at the last step that is still within one step at its
/// velocity limit (or 0.01 rad) of its limit and that `qdot` moves away from it slower
/// than [`RELEASE_SHARE`] of that limit; true if any was.
fn keep_held(
    qdot: &[f64],
    input: &ControlInput<'_>,
    position: &[(f64, f64)],
    limits: &Limits,
    held: &[bool],
    sensed: &mut Sensed,
) -> bool {
    let mut any = false;
    for i in (0..qdot.len()).filter(|&i| held[i]) {
        let (lo, hi) = position[i];
        let vmax = limits.velocity.as_ref().map_or(f64::INFINITY, |v| v[i]);
        let near = (vmax * input.dt).clamp(0.01, 1.0);
        let release = RELEASE_SHARE * vmax.min(10.0);
        let q = input.q[i];
        let keep = (hi - q <= near && qdot[i] > -release) || (q - lo <= near && qdot[i] < release);
        if keep && !sensed.locked[i] {
            sensed.locked[i] = true;
            any = true;
        }
    }
    any
}

/// Locks every joint whose step would leave its position limits; true if any was newly
/// locked. It judges the step the velocity-limit stage will let through, not the raw one:
/// a huge q̇ that is about to be scaled down locks nothing.
fn lock_violators(
    qdot: &[f64],
    input: &ControlInput<'_>,
    position: &[(f64, f64)],
    limits: &Limits,
    sensed: &mut Sensed,
) -> bool {
    let scale = match &limits.velocity {
        Some(vl) => velocity_scale(qdot, vl),
        None => 1.0,
    };
    let mut newly = false;
    for (i, (&v, (&q, &bounds))) in qdot.iter().zip(input.q.iter().zip(position)).enumerate() {
        let (lo_rate, hi_rate) = limits.position_rates(i, q, bounds, input.dt);
        let v = v * scale;
        if !sensed.locked[i] && (v < lo_rate || v > hi_rate) {
            sensed.locked[i] = true;
            newly = true;
        }
    }
    newly
}

/// A failed solve or a non-finite q̇ never leaves the pipeline.
pub(super) fn guard_non_finite(out: &ControllerReport, qdot: &[f64]) -> Result<(), StatusCode> {
    if out.failed || qdot.iter().any(|v| !v.is_finite()) {
        Err(StatusCode::SolverFailure)
    } else {
        Ok(())
    }
}

/// Never lets a step carry a joint past its (margin-reduced) limit: a joint already
/// outside may only move back in; with acceleration limits, a joint approaches its limit
/// no faster than it can stop in the distance left. Reports `JointLimit` if it clamped
/// any joint.
pub(super) fn limit_positions(
    qdot: &mut [f64],
    input: &ControlInput<'_>,
    limits: &Limits,
) -> Effect {
    let Some(position) = &limits.position else {
        return Effect::NONE;
    };
    let mut held = false;
    for (i, ((v, &q), &bounds)) in qdot.iter_mut().zip(input.q).zip(position).enumerate() {
        // Both bounds include 0, so the clamp is well defined and a later uniform
        // scaling for the velocity limits keeps it.
        let (lo_rate, hi_rate) = limits.position_rates(i, q, bounds, input.dt);
        let clamped = v.clamp(lo_rate, hi_rate);
        if clamped != *v {
            held = true;
            *v = clamped;
        }
    }
    Effect {
        scale: 1.0,
        status: held.then_some(StatusCode::JointLimit),
    }
}

/// Scales q̇ uniformly into the velocity limits, if there are any; reports
/// `VelocityLimited` if it scaled.
pub(super) fn limit_velocities(qdot: &mut [f64], velocity: Option<&[f64]>) -> Effect {
    let Some(limits) = velocity else {
        return Effect::NONE;
    };
    let scale = limit_velocity(qdot, limits);
    Effect {
        scale,
        status: (scale < 1.0).then_some(StatusCode::VelocityLimited),
    }
}

/// Scales `qdot` uniformly so no joint exceeds its limit; returns the factor (≤ 1).
///
/// # Examples
/// ```
/// let mut qdot = [2.0, -0.5];
/// let scale = arm8r::limit_velocity(&mut qdot, &[1.0, 1.0]);
/// assert_eq!(scale, 0.5);
/// assert_eq!(qdot, [1.0, -0.25]);
/// ```
pub fn limit_velocity(qdot: &mut [f64], limits: &[f64]) -> f64 {
    let s = velocity_scale(qdot, limits);
    if s < 1.0 {
        qdot.iter_mut().for_each(|v| *v *= s);
    }
    s
}

/// The factor (≤ 1) that brings every joint of `qdot` within its limit.
fn velocity_scale(qdot: &[f64], limits: &[f64]) -> f64 {
    let worst = qdot
        .iter()
        .zip(limits)
        .map(|(v, l)| v.abs() / l)
        .fold(0.0, f64::max);
    if worst > 1.0 {
        1.0 / worst
    } else {
        1.0
    }
}

/// Scales q̇ uniformly so no point of the arm at `pose` moves faster than the link-speed
/// limit (the avoidance motion with the rest); reports `LinkSpeedLimited` if it scaled.
pub(super) fn limit_link_speed(qdot: &mut [f64], pose: &ArmPose, limit: Option<f64>) -> Effect {
    let Some(limit) = limit else {
        return Effect::NONE;
    };
    let speed = max_point_speed(pose, qdot);
    if speed <= limit {
        return Effect::NONE;
    }
    let scale = limit / speed;
    qdot.iter_mut().for_each(|v| *v *= scale);
    Effect {
        scale,
        status: Some(StatusCode::LinkSpeedLimited),
    }
}

/// The link-speed stage again after a later stage moved `qdot` (at this step's `pose`),
/// then `qdot` kept inside the step bounds; its scale and status folded into `link`.
pub(super) fn relimit_link_speed(
    qdot: &mut [f64],
    pose: &ArmPose,
    limits: &Limits,
    bounds: Option<(&[f64], &[f64])>,
    link: &mut Effect,
) -> bool {
    let again = limit_link_speed(qdot, pose, limits.link_speed);
    if again.status.is_none() {
        return false;
    }
    if let Some((lo, hi)) = bounds {
        for (v, (l, h)) in qdot.iter_mut().zip(lo.iter().zip(hi)) {
            *v = v.clamp(*l, *h);
        }
    }
    link.scale *= again.scale;
    link.status = again.status;
    true
}

/// Bounds every joint's change from the last command `prev` by a·dt, scaling the change
/// uniformly (so its direction is kept), then keeps the step bounds `[lo, hi]`
/// ([`Limits::step_bounds`]): a joint the scaled change would carry too fast toward its
/// position limit is braked at its full rate instead. The factor is the effect's scale;
/// `JointLimit` if the bounds had to clamp.
pub(super) fn limit_accelerations(
    qdot: &mut [f64],
    prev: &[f64],
    limits: &Limits,
    (lo, hi): (&[f64], &[f64]),
    dt: f64,
) -> Effect {
    let Some(accel) = &limits.acceleration else {
        return Effect::NONE;
    };
    let scale = acceleration_scale(qdot, prev, accel, dt);
    let mut held = false;
    for (i, v) in qdot.iter_mut().enumerate() {
        let scaled = prev[i] + scale * (*v - prev[i]);
        *v = scaled.clamp(lo[i], hi[i]);
        held |= *v != scaled && limits.position.is_some();
    }
    Effect {
        scale,
        status: held.then_some(StatusCode::JointLimit),
    }
}

/// Grows every obstacle by the links' radius into `out`, so every clearance measured to
/// the grown obstacle's surface from a link's segment is the clearance between the two
/// surfaces. The one place link thickness enters: sensing, every controller, the reported
/// closest points and the swept check all see these. Allocates nothing for up to
/// [`MAX_OBSTACLES`](crate::MAX_OBSTACLES) obstacles.
pub(super) fn grow_obstacles(obstacles: &[Obstacle], link_radius: f64, out: &mut Vec<Obstacle>) {
    out.clear();
    out.extend(obstacles.iter().map(|o| Obstacle {
        radius: o.radius + link_radius,
        ..*o
    }));
}

/// What the status of a step is decided from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Facts {
    /// The commanded step may touch an obstacle (certified swept clearance ≤ 0), or a
    /// clearance is ≤ 0 now.
    pub collision: bool,
    /// What the safety stage did.
    pub safety: Action,
    /// A joint was locked or clamped at its position limit.
    pub joint_limit: bool,
    /// The smallest singular value the controller inverted.
    pub sigma_min: f64,
    /// Below it the step is near a singularity.
    pub singular_threshold: f64,
    /// The goal error is within ε.
    pub at_goal: bool,
    /// The goal lies in the arm's reach annulus.
    pub reachable: bool,
    /// The avoidance acted.
    pub avoiding: bool,
    /// The velocity-limit stage scaled q̇ down.
    pub velocity_limited: bool,
    /// The link-speed stage scaled q̇ down.
    pub link_speed_limited: bool,
    /// No progress toward the goal over the stuck window while the joints moved.
    pub stuck: bool,
    /// The controller saturated a joint at its bound and kept its tasks whole.
    pub saturated: bool,
    /// The controller scaled its tasks down for the joint bounds.
    pub task_scaled: bool,
    /// Every step in the bounds moved the tool away from the goal (the goal-progress stage).
    pub losing_ground: bool,
}

/// Every condition of a step.
pub(super) fn conditions(f: &Facts) -> Conditions {
    let mut c = Conditions::default();
    let mut add = |on: bool, s: StatusCode| {
        if on {
            c.insert(s)
        }
    };
    add(f.collision, StatusCode::InCollision);
    add(
        f.safety == Action::Unprotected,
        StatusCode::NoCertifiedBackup,
    );
    add(f.safety == Action::Halted, StatusCode::NoSafeMotion);
    add(f.safety == Action::AtRisk, StatusCode::ClearanceAtRisk);
    add(
        f.safety == (Action::Modified { cut: true }),
        StatusCode::SafetyLimited,
    );
    add(f.safety == Action::Backup, StatusCode::FollowingBackup);
    add(f.at_goal, StatusCode::GoalReached);
    add(f.stuck, StatusCode::Stuck);
    add(f.losing_ground, StatusCode::LosingGround);
    add(f.task_scaled, StatusCode::TaskScaled);
    add(f.joint_limit, StatusCode::JointLimit);
    // At the goal a small σ is no news.
    add(
        f.sigma_min < f.singular_threshold && !f.at_goal,
        StatusCode::NearSingularity,
    );
    add(!f.reachable, StatusCode::UnreachableGoal);
    add(
        f.safety == (Action::Modified { cut: false }),
        StatusCode::SafetyModified,
    );
    add(f.avoiding, StatusCode::AvoidingObstacle);
    add(f.saturated, StatusCode::JointSaturated);
    add(f.velocity_limited, StatusCode::VelocityLimited);
    add(f.link_speed_limited, StatusCode::LinkSpeedLimited);
    c
}

/// The most important condition of a step ([`StatusCode::ALL`]'s order): the safety
/// statuses, then "goal reached" (at the goal that is the news; an obstacle near or a
/// joint at a limit are conditions beside it), then what holds the arm back.
pub(super) fn classify(f: &Facts) -> StatusCode {
    conditions(f).most_important()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn facts() -> Facts {
        Facts {
            collision: false,
            safety: Action::Passed,
            joint_limit: false,
            sigma_min: 1.0,
            singular_threshold: 0.05,
            at_goal: false,
            reachable: true,
            avoiding: false,
            velocity_limited: false,
            link_speed_limited: false,
            stuck: false,
            saturated: false,
            task_scaled: false,
            losing_ground: false,
        }
    }

    #[test]
    fn classification_keeps_its_priority_order() {
        // Every condition at once, then the most important one taken away at each step.
        let mut f = Facts {
            collision: true,
            safety: Action::Halted,
            joint_limit: true,
            sigma_min: 0.0,
            at_goal: true,
            reachable: false,
            avoiding: true,
            velocity_limited: true,
            link_speed_limited: true,
            stuck: true,
            saturated: true,
            task_scaled: true,
            losing_ground: true,
            ..facts()
        };
        type Step = (StatusCode, fn(&mut Facts));
        let order: [Step; 17] = [
            (StatusCode::InCollision, |f| f.collision = false),
            (StatusCode::NoSafeMotion, |f| f.safety = Action::AtRisk),
            (StatusCode::ClearanceAtRisk, |f| {
                f.safety = Action::Modified { cut: true }
            }),
            (StatusCode::SafetyLimited, |f| {
                f.safety = Action::Modified { cut: false }
            }),
            // At the goal, that is the news (and a small σ none).
            (StatusCode::GoalReached, |f| f.at_goal = false),
            (StatusCode::Stuck, |f| f.stuck = false),
            (StatusCode::LosingGround, |f| f.losing_ground = false),
            (StatusCode::TaskScaled, |f| f.task_scaled = false),
            (StatusCode::JointLimit, |f| f.joint_limit = false),
            (StatusCode::NearSingularity, |f| f.sigma_min = 1.0),
            (StatusCode::UnreachableGoal, |f| f.reachable = true),
            (StatusCode::SafetyModified, |f| f.safety = Action::Passed),
            (StatusCode::AvoidingObstacle, |f| f.avoiding = false),
            (StatusCode::JointSaturated, |f| f.saturated = false),
            (StatusCode::VelocityLimited, |f| f.velocity_limited = false),
            (StatusCode::LinkSpeedLimited, |f| {
                f.link_speed_limited = false
            }),
            (StatusCode::Ok, |_| ()),
        ];
        for (want, next) in order {
            assert_eq!(classify(&f), want, "{f:?}");
            next(&mut f);
        }
        // Every classified status is in ALL's order.
        let ranks: Vec<usize> = order.iter().map(|(s, _)| s.rank()).collect();
        assert!(ranks.windows(2).all(|w| w[0] < w[1]), "{ranks:?}");
        assert_eq!(classify(&f), StatusCode::Ok);
        assert_eq!(classify(&facts()), StatusCode::Ok);
    }

    #[test]
    fn position_stage_clamps_only_what_would_leave_the_limits() {
        let input = ControlInput {
            q: &[0.9, 0.0],
            goal: Vector2::zeros(),
            obstacles: &[],
            dt: 0.5,
        };
        let limits = Limits {
            position: Some(vec![(-1.0, 1.0), (-1.0, 1.0)]),
            ..Limits::default()
        };
        let mut qdot = [1.0, -1.0];
        let e = limit_positions(&mut qdot, &input, &limits);
        assert_eq!(e.status, Some(StatusCode::JointLimit));
        assert!((qdot[0] - 0.2).abs() < 1e-12, "{qdot:?}");
        assert_eq!(qdot[1], -1.0);
        let mut free = [0.1, -0.1];
        assert_eq!(limit_positions(&mut free, &input, &limits), Effect::NONE);
        assert_eq!(
            limit_positions(&mut qdot, &input, &Limits::default()),
            Effect::NONE
        );
    }

    #[test]
    fn a_held_joint_is_released_only_when_moved_away_with_some_speed() {
        let input = ControlInput {
            q: &[0.995, 0.0, 0.0],
            goal: Vector2::zeros(),
            obstacles: &[],
            dt: 0.01,
        };
        let position = [(-1.0, 1.0); 3];
        let limits = Limits {
            velocity: Some(vec![1.0; 3]),
            position: Some(position.to_vec()),
            ..Limits::default()
        };
        let mut sensed = Sensed::new(3);
        // Joint 0 was held; asked to back off at 0.05 rad/s (< 10 % of 1 rad/s): held.
        let held = [true, true, false];
        assert!(keep_held(
            &[-0.05, 0.5, 0.5],
            &input,
            &position,
            &limits,
            &held,
            &mut sensed
        ));
        // Joint 1 was held too but is far from its limits: released.
        assert_eq!(sensed.locked, [true, false, false]);
        // Backing off at 0.2 rad/s releases it.
        let mut sensed = Sensed::new(3);
        assert!(!keep_held(
            &[-0.2, 0.0, 0.0],
            &input,
            &position,
            &limits,
            &held,
            &mut sensed
        ));
        assert_eq!(sensed.locked, [false; 3]);
    }

    #[test]
    fn velocity_stage_reports_its_scale() {
        let mut qdot = [3.0, 0.0];
        let e = limit_velocities(&mut qdot, Some(&[1.5, 1.5]));
        assert_eq!(e.scale, 0.5);
        assert_eq!(e.status, Some(StatusCode::VelocityLimited));
        assert_eq!(qdot, [1.5, 0.0]);
        assert_eq!(limit_velocities(&mut qdot, None), Effect::NONE);
    }

    #[test]
    fn bad_input_and_non_finite_output_halt() {
        let ok = ControlInput {
            q: &[0.0, 0.0],
            goal: Vector2::zeros(),
            obstacles: &[],
            dt: 0.1,
        };
        assert_eq!(check_input(&ok, 2, &[0.0; 2]), Ok(()));
        assert_eq!(
            check_input(&ok, 2, &[0.0; 3]),
            Err(StatusCode::InvalidInput)
        );
        let nan = ControlInput { dt: f64::NAN, ..ok };
        assert_eq!(
            check_input(&nan, 2, &[0.0; 2]),
            Err(StatusCode::InvalidInput)
        );
        let report = ControllerReport::plain(1.0);
        assert_eq!(guard_non_finite(&report, &[0.0, 1.0]), Ok(()));
        assert_eq!(
            guard_non_finite(&report, &[0.0, f64::INFINITY]),
            Err(StatusCode::SolverFailure)
        );
        let failed = ControllerReport {
            failed: true,
            ..report
        };
        assert_eq!(
            guard_non_finite(&failed, &[0.0, 0.0]),
            Err(StatusCode::SolverFailure)
        );
    }
}
