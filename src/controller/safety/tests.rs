use nalgebra::Vector2;

use super::*;
use crate::controller::stages::Limits;
use crate::geometry::Obstacle;
use crate::kinematics::forward_kinematics;

const N: usize = 8;

fn arm() -> ArmModel {
    ArmModel::uniform(N, 1.0, 1.5)
        .unwrap()
        .with_link_radius(0.0)
}

fn limits() -> Limits {
    Limits {
        velocity: Some(vec![1.5; N]),
        position: Some(vec![(-3.09, 3.09); N]),
        ..Limits::default()
    }
}

/// Runs the filter once on `nominal` (in place).
fn filter(q: &[f64], obstacles: &[Obstacle], dt: f64, nominal: &mut [f64]) -> (Outcome, ArmPose) {
    let arm = arm();
    let mut pose = ArmPose::new(N);
    forward_kinematics(&arm, q, &mut pose);
    let mut stage = SafetyStage::new(N, Some(SafetyConfig::default()));
    let input = ControlInput {
        q,
        goal: Vector2::new(3.0, 1.0),
        obstacles,
        dt,
    };
    let out = stage.run(&arm, &pose, &input, &limits(), None, nominal);
    (out, pose)
}

/// The speed at which link `link`'s point `p` moves away along `n`.
fn opening_speed(
    pose: &ArmPose,
    qdot: &[f64],
    link: usize,
    p: Vector2<f64>,
    n: Vector2<f64>,
) -> f64 {
    (0..=link)
        .map(|j| {
            let r = p - pose.points[j];
            qdot[j] * (r.x * n.y - r.y * n.x)
        })
        .sum()
}

#[test]
fn a_command_far_from_everything_passes_unchanged() {
    let q = [0.3, 0.2, -0.1, 0.2, 0.1, -0.2, 0.1, 0.0];
    let obstacles = [Obstacle::disc(-4.0, -4.0, 0.2, 0.3)];
    let nominal = [0.5, -0.4, 0.3, 0.2, -0.1, 0.3, -0.2, 0.1];
    let mut qdot = nominal;
    let (out, _) = filter(&q, &obstacles, 0.05, &mut qdot);
    assert_eq!(out.action, Action::Passed);
    assert_eq!(qdot, nominal);
    assert_eq!(out.correction, 0.0);
    assert!(out.lower > 0.3 && out.contact == Contact::Clear);
}

#[test]
fn it_moves_away_from_an_obstacle_approaching_the_arm_at_rest() {
    // The stretched arm along +x; a disc 0.15 m above link 5's middle, coming down at
    // 1 m/s. Standing still would let it close in: the barrier makes q̇ = 0 infeasible.
    let q = [0.0; N];
    let mut o = Obstacle::disc(4.5, 0.25, 0.1, 0.3);
    o.velocity = Vector2::new(0.0, -1.0);
    let mut qdot = [0.0; N];
    let (out, pose) = filter(&q, &[o], 0.05, &mut qdot);
    assert!(
        matches!(out.action, Action::Modified { cut: false }),
        "{out:?}"
    );
    assert!(qdot.iter().any(|v| *v != 0.0));
    // Link 5's point under the disc now moves down, away from it, at least as fast as the
    // barrier asks: γ'·h − approach with h = 0.15 − 0.05.
    let p = Vector2::new(4.5, 0.0);
    let away = opening_speed(&pose, &qdot, 4, p, Vector2::new(0.0, -1.0));
    let c = SafetyConfig::default();
    let need = 1.0 - c.gain.min(c.step_fraction / 0.05) * (0.15 - c.safety_distance);
    assert!(need > 0.0);
    assert!(away >= need - 1e-9, "{away} < {need}");
    assert!(out.lower >= c.safety_distance - TOLERANCE, "{out:?}");
    assert!(qdot.iter().all(|v| v.abs() <= 1.5));
}

#[test]
fn a_step_into_an_obstacle_is_bent_around_it_or_cut() {
    let c = SafetyConfig::default();
    let allowed = |h: f64| c.gain.min(c.step_fraction / 0.05) * (h - c.safety_distance);
    // The whole arm turns toward a point 0.12 m above the tool: the other joints can bend
    // the last link's point away while joint 1 keeps most of its rate.
    let q = [0.0; N];
    let tip = [Obstacle::point(7.5, 0.12, 0.3)];
    let mut qdot = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let (out, pose) = filter(&q, &tip, 0.05, &mut qdot);
    assert!(
        matches!(out.action, Action::Modified { cut: false }),
        "{out:?}"
    );
    let closing = -opening_speed(
        &pose,
        &qdot,
        7,
        Vector2::new(7.5, 0.0),
        Vector2::new(0.0, -1.0),
    );
    assert!(closing <= allowed(0.12) + 1e-9, "{closing}");
    assert!(out.lower >= c.safety_distance - TOLERANCE, "{out:?}");
    // A point 0.07 m above link 1: only joint 1 moves it, so joint 1 must slow to a fifth.
    let base = [Obstacle::point(0.5, 0.07, 0.3)];
    let mut qdot = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let (out, _) = filter(&q, &base, 0.05, &mut qdot);
    assert!(
        matches!(out.action, Action::Modified { cut: true }),
        "{out:?}"
    );
    assert!((qdot[0] * 0.5 - allowed(0.07)).abs() < 1e-9, "{qdot:?}");
    assert!(out.lower >= c.safety_distance - TOLERANCE, "{out:?}");
}

#[test]
fn an_obstacle_faster_than_the_arm_can_retreat_is_at_risk_or_in_collision() {
    // A disc comes at the base link at 5 m/s: no joint rate outruns it.
    let q = [0.0; N];
    let mut o = Obstacle::disc(0.5, 0.2, 0.05, 0.3);
    o.velocity = Vector2::new(0.0, -5.0);
    let mut qdot = [0.0; N];
    let (out, _) = filter(&q, &[o], 0.05, &mut qdot);
    assert!(matches!(out.action, Action::AtRisk), "{out:?}");
    assert!(qdot.iter().all(|v| v.is_finite() && v.abs() <= 1.5));
    // It still does what it can: link 1 turns away (down, away from the disc... the
    // disc comes from above, so the link turns clockwise).
    assert!(qdot[0] < 0.0, "{qdot:?}");
}

/// Where a test disc goes: `(link, s, angle, gap, speed, heading)`.
type Pick = (usize, f64, f64, f64, f64, f64);

/// A disc of `radius` per pick: centred `offset + gap` from the point at `s` along `link`,
/// in direction `angle`, moving at `speed` along `heading`.
fn discs_near_links(pose: &ArmPose, picks: &[Pick], offset: f64, radius: f64) -> Vec<Obstacle> {
    picks
        .iter()
        .map(|&(link, s, angle, gap, speed, heading)| {
            let c = pose.point_on_link(link, s)
                + Vector2::new(angle.cos(), angle.sin()) * (offset + gap);
            let mut o = Obstacle::disc(c.x, c.y, radius, 0.3);
            o.velocity = Vector2::new(heading.cos(), heading.sin()) * speed;
            o
        })
        .collect()
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(200))]
    /// The filter's answer does not depend on the solver behind its one boundary: the
    /// structured diagonal solver and the dense Goldfarb–Idnani one agree, on scenes where
    /// discs sit next to random links and move.
    #[test]
    fn the_structured_and_the_dense_solver_give_the_same_filter(
        q in proptest::collection::vec(-2.5f64..2.5, N),
        nominal in proptest::collection::vec(-1.5f64..1.5, N),
        picks in proptest::collection::vec((0usize..N, 0.0f64..1.0, -3.2f64..3.2, 0.0f64..0.25, 0.0f64..1.0, -3.2f64..3.2), 1..4),
        dt in proptest::sample::select(vec![0.01, 0.05, 0.2]),
    ) {
        let arm = arm();
        let mut pose = ArmPose::new(N);
        forward_kinematics(&arm, &q, &mut pose);
        let obstacles = discs_near_links(&pose, &picks, 0.1, 0.1);
        let input = ControlInput { q: &q, goal: Vector2::new(3.0, 1.0), obstacles: &obstacles, dt };
        let config = Some(SafetyConfig::default());
        let mut diag = SafetyStage::new(N, config);
        let mut dense = SafetyStage::new(N, config)
            .with_solver(Box::new(crate::controller::qp_solver::DenseDiagQp::new(N + 1, ROW_RESERVE)));
        let (mut a, mut b) = (nominal.clone(), nominal.clone());
        let oa = diag.run(&arm, &pose, &input, &limits(), None, &mut a);
        let ob = dense.run(&arm, &pose, &input, &limits(), None, &mut b);
        proptest::prop_assert_eq!(oa.action, ob.action);
        for (x, y) in a.iter().zip(&b) {
            proptest::prop_assert!((x - y).abs() < 1e-6, "{a:?} vs {b:?}: {oa:?} {ob:?}");
        }
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]
    /// Whatever the nominal (far beyond the limits included) and however the obstacles
    /// come at the arm, the filter's output is finite and inside every joint's velocity
    /// limit and position limits over the step: it never speeds a joint past its limits.
    #[test]
    fn the_filter_never_leaves_the_joint_bounds(
        q in proptest::collection::vec(-3.05f64..3.05, N),
        nominal in proptest::collection::vec(-100.0f64..100.0, N),
        picks in proptest::collection::vec((0usize..N, 0.0f64..1.0, -3.2f64..3.2, 0.0f64..0.3, 0.0f64..5.0, -3.2f64..3.2), 0..4),
        dt in proptest::sample::select(vec![0.01, 0.05, 0.5]),
    ) {
        let arm = arm();
        let mut pose = ArmPose::new(N);
        forward_kinematics(&arm, &q, &mut pose);
        let obstacles = discs_near_links(&pose, &picks, 0.0, 0.05);
        let input = ControlInput { q: &q, goal: Vector2::new(3.0, 1.0), obstacles: &obstacles, dt };
        let mut stage = SafetyStage::new(N, Some(SafetyConfig::default()));
        let mut qdot = nominal.clone();
        let lim = limits();
        let out = stage.run(&arm, &pose, &input, &lim, None, &mut qdot);
        proptest::prop_assert!(!out.lower.is_nan());
        for (i, v) in qdot.iter().enumerate() {
            let (lo, hi) = lim.position.as_ref().unwrap()[i];
            let (rlo, rhi) = lim.position_rates(i, q[i], (lo, hi), dt);
            proptest::prop_assert!(v.is_finite() && v.abs() <= 1.5, "joint {i}: {v}");
            proptest::prop_assert!(*v >= rlo && *v <= rhi, "joint {i}: {v} outside [{rlo}, {rhi}]");
        }
    }
}
