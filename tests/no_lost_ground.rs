//! Never losing ground without cause (issue 21): closed-loop runs on the node's defaults
//! (config/default.yaml: the URDF's acceleration limits, 1 m/s per point, the safety
//! filter, 100 Hz) from random start poses, joints at and near their position limits
//! included, toward a reachable goal.
//!
//! - No obstacle within influence: tprr_sr, qp and apf never let the goal error grow by
//!   more than [`ROUNDING`] from one tick to the next, except on a tick whose conditions
//!   say "losing ground": the motion limits (the acceleration window, the link-speed
//!   limit) leave no step that keeps it, the arm's momentum carries the tool away. Joint
//!   limits, a scaled task and damping near a singularity are no excuse: the pipeline's
//!   goal-progress stage measures the error one tick on and takes any growth back. Plain
//!   tprr: the same, and its growth is bounded by the arc the link-speed limit allows in a
//!   tick, unless a joint brakes at its position limit.
//! - With an obstacle: the error grows only on ticks whose conditions name what forced it
//!   (the safety filter, avoidance, which the goal yields to inside the critical clearance
//!   and wherever apf's repulsion acts, losing ground).

mod common;

use arm8r::{
    forward_kinematics, integrate, ArmModel, ArmPose, Conditions, ControlInput, ControllerKind,
    Obstacle, ParamValue, Params, Pipeline, StatusCode, StepReport,
};
use common::{preset, with};
use nalgebra::Vector2;
use proptest::prelude::*;

/// Growth of the goal error from one tick to the next that counts as rounding [m]: a
/// controller that commands the tool toward the goal moves it along J·q̇·dt to first
/// order, never away; the integrator's second-order term (the arc's curvature, see
/// [`tick_travel_bound`]) is what may remain, and where it exceeds this the tick's
/// conditions must name the limit that bent the command.
const ROUNDING: f64 = 1e-6;
/// Ticks per run (8 s at the node's 100 Hz).
const TICKS: usize = 800;

/// The node's defaults with `controller`.
fn node_params(controller: ControllerKind) -> Params {
    with(
        preset("default.yaml"),
        &[("controller", ParamValue::String(controller.name().into()))],
    )
}

/// The node's control period: one tick at `rate_hz` [s].
fn node_dt(params: &Params) -> f64 {
    1.0 / params.settings().node.rate_hz
}

/// A start pose: per joint, anywhere inside its limits (kind 0), exactly at a limit of
/// the URDF (1, 2), at the limit less the margin (3, 4), or within 0.05 rad inside that
/// (5, 6); `u` places it.
fn start_pose(arm: &ArmModel, kinds: &[(u8, f64)], margin: f64) -> Vec<f64> {
    arm.limits
        .iter()
        .zip(kinds)
        .map(|(l, &(kind, u))| {
            // The ±π joints are tightened to ±2.6 rad so the limit is reachable in a run.
            let (lo, hi) = (l.lower.max(-2.6), l.upper.min(2.6));
            match kind {
                1 => lo,
                2 => hi,
                3 => lo + margin,
                4 => hi - margin,
                5 => lo + margin + 0.05 * u,
                6 => hi - margin - 0.05 * u,
                _ => lo + (hi - lo) * u,
            }
        })
        .collect()
}

/// What a run saw, tick by tick.
struct Run {
    reports: Vec<StepReport>,
    /// The joint velocities commanded on each tick [rad/s].
    commands: Vec<Vec<f64>>,
}

impl Run {
    /// Ticks `k` where the goal error grew from the report of tick k to that of k + 1 by
    /// more than `tol`, with the growth and tick k's conditions.
    fn growths(&self, tol: f64) -> Vec<(usize, f64, Conditions)> {
        self.reports
            .windows(2)
            .enumerate()
            .filter_map(|(k, w)| {
                let g = w[1].goal_error - w[0].goal_error;
                (g > tol).then_some((k, g, w[0].conditions))
            })
            .collect()
    }
}

fn run(
    arm: &ArmModel,
    params: &Params,
    q0: &[f64],
    goal: Vector2<f64>,
    obstacles: &[Obstacle],
) -> Run {
    let s = params.settings();
    let dt = node_dt(params);
    let mut pipeline = Pipeline::new(arm, &s.pipeline).expect("pipeline builds");
    let mut q = q0.to_vec();
    let mut qdot = vec![0.0; arm.dof()];
    let mut reports = Vec::with_capacity(TICKS);
    let mut commands = Vec::with_capacity(TICKS);
    for _ in 0..TICKS {
        let input = ControlInput {
            q: &q,
            goal,
            obstacles,
            dt,
        };
        let report = pipeline.step(&input, &mut qdot);
        reports.push(report);
        commands.push(qdot.clone());
        if report.status == StatusCode::GoalReached {
            break;
        }
        integrate(&mut q, &qdot, dt, Some(&arm.limits));
    }
    Run { reports, commands }
}

/// How far the tool can travel in one tick of `dt` under the constant joint velocities
/// `qdot` when its speed at the tick's start is at most `speed` [m]: link i turns at
/// ω_i = Σ_{j≤i} q̇_j, so the tool's acceleration is at most A = Σ l_i ω_i², its speed
/// at most `speed` + A·t, and the arc at most `speed`·dt + A·dt²/2. The second term is
/// the integrator's curvature, not a slack: with 8 joints at 1.5 rad/s it reaches mm.
fn tick_travel_bound(arm: &ArmModel, qdot: &[f64], speed: f64, dt: f64) -> f64 {
    let mut omega = 0.0;
    let accel: f64 = arm
        .link_lengths
        .iter()
        .zip(qdot)
        .map(|(l, w)| {
            omega += w;
            l * omega * omega
        })
        .sum();
    (speed * dt + 0.5 * accel * dt * dt) * (1.0 + 1e-9)
}

/// Whether `goal` lies at least 0.25 m inside the arm's reach: a goal on the border of
/// the workspace is reached only at a singularity, where every controller trades accuracy
/// for bounded joint speed (tprr_sr's damping; plain tprr is tested there too).
fn inside_reach(arm: &ArmModel, goal: Vector2<f64>) -> bool {
    goal.norm() < arm.reach_annulus().outer - 0.25
}

/// The tool of `q` (a goal the arm can reach).
fn tool_of(arm: &ArmModel, q: &[f64]) -> Vector2<f64> {
    let mut pose = ArmPose::new(arm.dof());
    forward_kinematics(arm, q, &mut pose);
    pose.tool()
}

fn poses() -> impl Strategy<Value = (Vec<(u8, f64)>, Vec<f64>)> {
    (
        prop::collection::vec((0u8..7, 0.0f64..1.0), 8),
        prop::collection::vec(-2.0f64..2.0, 8),
    )
}

/// The one condition that may let the goal error grow without obstacles: the arm's
/// momentum past what the motion limits can take back in a tick (the goal-progress
/// stage's "losing ground").
fn limited(c: &Conditions) -> bool {
    c.contains(StatusCode::LosingGround)
}

/// Conditions that may force the goal error up: the safety filter, avoidance (tprr_sr's
/// avoidance first inside the critical clearance, apf's repulsion, tprr's null-space
/// blend), losing ground.
fn forced(c: &Conditions) -> bool {
    [
        StatusCode::InCollision,
        StatusCode::NoSafeMotion,
        StatusCode::ClearanceAtRisk,
        StatusCode::SafetyLimited,
        StatusCode::SafetyModified,
        StatusCode::AvoidingObstacle,
        StatusCode::LosingGround,
    ]
    .iter()
    .any(|s| c.contains(*s))
}

fn names(c: &Conditions) -> Vec<&'static str> {
    c.iter().map(|s| s.text()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn without_obstacles_the_controllers_never_lose_ground(
        (kinds, goal_q) in poses(),
        which in 0usize..3,
    ) {
        let arm = ArmModel::default_arm();
        let kind = [ControllerKind::TprrSr, ControllerKind::Qp, ControllerKind::Apf][which];
        let params = node_params(kind);
        let margin = params.settings().pipeline.position_limit_margin.unwrap_or(0.0);
        let q0 = start_pose(&arm, &kinds, margin);
        let goal = tool_of(&arm, &goal_q);
        prop_assume!((goal - tool_of(&arm, &q0)).norm() > 0.05 && inside_reach(&arm, goal));
        let r = run(&arm, &params, &q0, goal, &[]);
        for (k, g, c) in r.growths(ROUNDING) {
            prop_assert!(limited(&c), "{kind} q0 {q0:?} goal {goal:?} tick {k}: grew {g} m with only {:?}", names(&c));
        }
    }

    #[test]
    fn plain_tprr_loses_ground_only_near_a_singularity_and_boundedly(
        (kinds, goal_q) in poses(),
    ) {
        let arm = ArmModel::default_arm();
        let params = node_params(ControllerKind::Tprr);
        let s = params.settings();
        let margin = s.pipeline.position_limit_margin.unwrap_or(0.0);
        let q0 = start_pose(&arm, &kinds, margin);
        let goal = tool_of(&arm, &goal_q);
        prop_assume!((goal - tool_of(&arm, &q0)).norm() > 0.05);
        let r = run(&arm, &params, &q0, goal, &[]);
        // No point of the arm starts a tick faster than max_link_speed, so the tick's
        // growth is at most the arc that speed allows; except where a joint at its
        // position limit brakes: its acceleration bound outranks the link-speed scale
        // (the pipeline clamps into the step bounds after scaling), and the condition says so.
        let speed = s.pipeline.max_link_speed.unwrap_or(f64::INFINITY);
        for (k, g, c) in r.growths(ROUNDING) {
            let bound = tick_travel_bound(&arm, &r.commands[k], speed, node_dt(&params));
            let braking = c.contains(StatusCode::JointLimit);
            prop_assert!(g <= bound || braking, "tick {k}: grew {g} > {bound} with {:?}", names(&c));
            prop_assert!(limited(&c), "tick {k}: grew {g} m with only {:?}", names(&c));
        }
    }

    #[test]
    fn with_an_obstacle_ground_is_lost_only_where_something_forces_it(
        (kinds, goal_q) in poses(),
        which in 0usize..4, link in 1usize..8, side in -1.0f64..1.0,
    ) {
        let arm = ArmModel::default_arm();
        let kind = ControllerKind::ALL[which];
        let params = node_params(kind);
        let margin = params.settings().pipeline.position_limit_margin.unwrap_or(0.0);
        let q0 = start_pose(&arm, &kinds, margin);
        let goal = tool_of(&arm, &goal_q);
        // An obstacle 0.2–0.3 m beside a link of the start pose, clear of the goal.
        let mut pose = ArmPose::new(8);
        forward_kinematics(&arm, &q0, &mut pose);
        let a = pose.points[link];
        let b = pose.points[link + 1];
        let normal = Vector2::new(a.y - b.y, b.x - a.x).normalize();
        let c = (a + b) * 0.5 + normal * (0.25 * side.signum() + 0.05 * side);
        prop_assume!((goal - c).norm() > 0.5 && (goal - tool_of(&arm, &q0)).norm() > 0.05);
        let obstacles = [Obstacle::point(c.x, c.y, 0.3)];
        let r = run(&arm, &params, &q0, goal, &obstacles);
        for (k, g, c) in r.growths(ROUNDING) {
            prop_assert!(forced(&c), "{kind} tick {k}: grew {g} m with only {:?}", names(&c));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn away_from_the_limits_the_controllers_lose_ground_only_to_momentum(
        q0 in prop::collection::vec(-1.5f64..1.5, 8),
        goal_q in prop::collection::vec(-1.5f64..1.5, 8),
        which in 0usize..3,
    ) {
        // Joints at least 1 rad from their limits at the start, the goal 1 m inside the
        // reach. A run may still reach a joint limit or a near-singular pose on its way (a
        // random search found tprr_sr growing 0.1 mm a tick there, the task scaled at a
        // limit near σ_min, before the pipeline measured the error one tick on: kept in the
        // regressions file); the error still grows only where the motion limits leave no
        // step that keeps it.
        let arm = ArmModel::default_arm();
        let kind = [ControllerKind::TprrSr, ControllerKind::Qp, ControllerKind::Apf][which];
        let params = node_params(kind);
        let goal = tool_of(&arm, &goal_q);
        prop_assume!(goal.norm() < arm.reach_annulus().outer - 1.0);
        prop_assume!((goal - tool_of(&arm, &q0)).norm() > 0.05);
        let r = run(&arm, &params, &q0, goal, &[]);
        let grew = r.growths(ROUNDING);
        prop_assert!(
            grew.iter().all(|(_, _, c)| limited(c)),
            "{kind}: q0 {q0:?} goal {goal:?}: grew at {:?}",
            grew.iter().take(3).map(|(k, g, c)| (k, g, names(c))).collect::<Vec<_>>()
        );
    }
}
