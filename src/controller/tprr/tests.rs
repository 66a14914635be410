//! The TPRR controllers' tests: the hierarchy, saturation in the null space, rank decisions.

use super::*;
use crate::arm::ArmModel;
use crate::controller::Sensed;
use crate::geometry::ClosestPointMethod;
use crate::kinematics::{forward_kinematics, point_jacobian};
use proptest::prelude::*;

fn sense(arm: &ArmModel, q: &[f64], goal: Vector2<f64>, obstacles: &[Obstacle]) -> Sensed {
    let mut s = Sensed::new(arm.dof());
    s.update(arm, q, goal, obstacles, ClosestPointMethod::Exact);
    s
}

/// The study's TPRR, or the robust one without the avoidance-first margin.
fn variant(robust: bool) -> Tprr {
    if robust {
        let sr = SrConfig {
            sigma_threshold: 0.05,
            lambda_max: 0.05,
            critical_clearance: 0.0,
        };
        Tprr::singularity_robust(8, TprrConfig::default(), sr)
    } else {
        Tprr::new(8, TprrConfig::default())
    }
}

proptest! {
    #[test]
    fn avoidance_tasks_never_disturb_the_end_effector_task(
        q in prop::collection::vec(-2.5f64..2.5, 8),
        picks in prop::collection::vec((0usize..8, 0.0f64..1.0, -0.2f64..0.2), 1..4),
        gx in -4.0f64..4.0, gy in -4.0f64..4.0,
        robust in proptest::bool::ANY,
    ) {
        // Obstacles placed right next to random links, so 1–3 avoidance tasks are active.
        let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
        let mut pose = crate::kinematics::ArmPose::new(8);
        forward_kinematics(&arm, &q, &mut pose);
        let obstacles: Vec<Obstacle> = picks
            .iter()
            .map(|&(link, s, off)| {
                let p = pose.point_on_link(link, s) + Vector2::new(off, -off);
                Obstacle::point(p.x, p.y, 0.3)
            })
            .collect();
        let goal = Vector2::new(gx, gy);
        let sensed = sense(&arm, &q, goal, &obstacles);
        prop_assume!(sensed.j1_svd.sigma_min() > 0.2);
        let mut tprr = variant(robust);
        let mut qdot = vec![0.0; 8];
        let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 1.0 };
        let report = tprr.compute(&input, &sensed, &mut qdot);
        prop_assert!(report.avoidance_active);
        prop_assert!(qdot.iter().all(|v| v.is_finite()));
        // The undamped inverse of a projected Jacobian that is only rounding noise
        // (an algorithmic singularity) gives the study's 1e13-rad steps, and at that
        // size rounding leaks into the end-effector task: that is what tprr_sr fixes.
        prop_assume!(robust || qdot.iter().all(|v| v.abs() < 1e3));
        // J1·q̇ = ẋ1 exactly: the secondary tasks live in the primary's null space.
        let e = sensed.goal_error();
        let x1dot = sensed.goal_offset * (tprr.config.speed.speed(e) / e);
        let j1q = &sensed.j1 * nalgebra::DVector::from_column_slice(&qdot);
        let scale = 1.0 + qdot.iter().map(|v| v.abs()).fold(0.0, f64::max);
        prop_assert!((j1q[0] - x1dot.x).abs() < 1e-9 * scale, "{} vs {} (scale {scale})", j1q[0], x1dot.x);
        prop_assert!((j1q[1] - x1dot.y).abs() < 1e-9 * scale);
    }
}

/// J1·q̇ at `qdot`.
fn tool_velocity(sensed: &Sensed, qdot: &[f64]) -> Vector2<f64> {
    let v = &sensed.j1 * nalgebra::DVector::from_column_slice(qdot);
    Vector2::new(v[0], v[1])
}

proptest! {
    #[test]
    fn saturation_keeps_the_bounds_and_scales_the_task_only_when_it_must(
        q in prop::collection::vec(-2.5f64..2.5, 8),
        widths in prop::collection::vec((0.0f64..0.3, 0.0f64..0.3), 8),
        gx in -4.0f64..4.0, gy in -4.0f64..4.0,
    ) {
        // Random bounds around 0 (a joint at a limit has one side 0), no obstacle: the
        // plain TPRR's step is J1⁺·ẋ1; saturated, it must stay in the bounds and still
        // move the tool along ẋ1, scaled by exactly the reported factor.
        let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
        let goal = Vector2::new(gx, gy);
        let mut sensed = sense(&arm, &q, goal, &[]);
        prop_assume!(sensed.j1_svd.sigma_min() > 0.05 && sensed.goal_error() > 0.1);
        for (i, (l, h)) in widths.iter().enumerate() {
            sensed.qdot_lo[i] = -l;
            sensed.qdot_hi[i] = *h;
        }
        sensed.bounded = true;
        let mut tprr = variant(false);
        let mut qdot = vec![0.0; 8];
        let input = ControlInput { q: &q, goal, obstacles: &[], dt: 0.01 };
        let report = tprr.compute(&input, &sensed, &mut qdot);
        for (i, v) in qdot.iter().enumerate() {
            prop_assert!(*v >= sensed.qdot_lo[i] && *v <= sensed.qdot_hi[i], "joint {i}: {qdot:?}");
        }
        let e = sensed.goal_error();
        let x1dot = sensed.goal_offset * (tprr.config.speed.speed(e) / e);
        let tool = tool_velocity(&sensed, &qdot);
        let s = report.task_scale;
        prop_assert!((0.0..=1.0).contains(&s));
        prop_assert!((tool - x1dot * s).norm() <= 1e-9 * (1.0 + x1dot.norm()), "{tool:?} vs {s}·{x1dot:?}");
        // Where the unconstrained step fits, nothing is saturated.
        let mut free = vec![0.0; 8];
        let mut unbounded = sensed.clone();
        unbounded.bounded = false;
        tprr.compute(&input, &unbounded, &mut free);
        let fits = free.iter().enumerate().all(|(i, v)| *v >= sensed.qdot_lo[i] && *v <= sensed.qdot_hi[i]);
        prop_assert_eq!(fits, report.saturated == 0 && s == 1.0);
    }
}

#[test]
fn a_joint_past_its_bound_is_saturated_and_the_task_kept_by_the_others() {
    let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    let goal = Vector2::new(3.0, 1.0);
    let mut sensed = sense(&arm, &q, goal, &[]);
    let mut tprr = variant(false);
    let input = ControlInput {
        q: &q,
        goal,
        obstacles: &[],
        dt: 0.01,
    };
    let mut free = vec![0.0; 8];
    tprr.compute(&input, &sensed, &mut free);
    // The joint that moves most may move only a third as far, the others freely.
    let (j, v) = free
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .map(|(j, v)| (j, *v))
        .unwrap();
    sensed.qdot_lo.iter_mut().for_each(|l| *l = -10.0);
    sensed.qdot_hi.iter_mut().for_each(|h| *h = 10.0);
    let bound = v.abs() / 3.0;
    (sensed.qdot_lo[j], sensed.qdot_hi[j]) = (-bound, bound);
    sensed.bounded = true;
    let mut qdot = vec![0.0; 8];
    let report = tprr.compute(&input, &sensed, &mut qdot);
    assert_eq!(
        (report.saturated, report.task_scale),
        (1, 1.0),
        "{report:?}"
    );
    assert!((qdot[j].abs() - bound).abs() < 1e-12, "{qdot:?}");
    let tool = tool_velocity(&sensed, &qdot);
    let want = tool_velocity(&sensed, &free);
    assert!((tool - want).norm() < 1e-12, "{tool:?} vs {want:?}");
    // The old way, the clamp after the solve, would have bent the tool's motion.
    let mut clamped = free.clone();
    clamped[j] = clamped[j].clamp(-bound, bound);
    let bent = tool_velocity(&sensed, &clamped);
    assert!((bent - want).norm() > 1e-3, "{bent:?}");
}

/// The rank of `m` as MATLAB's `pinv` decides it, from nalgebra's dense SVD, and how
/// far its σ₂ is from the tolerance in units of that SVD's own rounding (ε·σ₁).
fn pinv_rank(m: &Matrix2xX<f64>) -> (usize, f64) {
    let d = nalgebra::DMatrix::from_fn(2, m.ncols(), |r, c| m[(r, c)]);
    let s = d.singular_values();
    let tol = crate::linalg::pinv_tolerance(2, m.ncols(), s.max());
    let margin = (s.min() - tol).abs() / (f64::EPSILON * s.max());
    (s.iter().filter(|&&v| v > tol).count(), margin)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]
    #[test]
    fn plain_tprr_decides_rank_as_pinv_does(
        q in prop::collection::vec(-3.1f64..3.1, 8),
        last in proptest::bool::ANY, s in 0.0f64..1.0,
    ) {
        // J2 of a point on link 1 has one non-zero column, and J2 of a point on the last
        // link differs from J1 by a multiple of one row vector (J1 − J2 = (l − s)·ẑ×u·1ᵀ):
        // either way J2(I − J1⁺J1) has rank 1 and its second singular value is rounding,
        // which an undamped inverse must leave alone exactly when pinv would.
        let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
        let sensed = sense(&arm, &q, Vector2::new(3.0, 1.0), &[]);
        let link = if last { 7 } else { 0 };
        let mut j2 = Matrix2xX::zeros(8);
        point_jacobian(&sensed.pose, link, s, &mut j2);
        let mut stack = TaskStack::new(8);
        let mut qdot = vec![0.0; 8];
        stack.push(&sensed.j1, &Vector2::new(0.1, 0.2), 1.0, Damping::None, &mut qdot);
        stack.push(&j2, &Vector2::new(0.3, -0.1), 1.0, Damping::None, &mut qdot);
        // `projected` is the matrix that push factored: J2 less its part in J1's rows.
        // Its noise σ₂ is often above the tolerance (pinv inverts it too, in about a
        // quarter of the poses); within the reference SVD's own rounding of the
        // tolerance (a few % of the poses) neither decision is more right than the other.
        let (want, margin) = pinv_rank(&stack.projected);
        prop_assume!(margin > 1.0);
        let svd = stack.svd(1);
        prop_assert_eq!(svd.rank(), want, "{:?}", svd.singular_values());
    }
}

/// σ_min of J2·(I − J1⁺J1) by a dense SVD.
fn projected_sigma_min(j1: &Matrix2xX<f64>, j2: &Matrix2xX<f64>) -> f64 {
    let n = j1.ncols();
    let d1 = nalgebra::DMatrix::from_fn(2, n, |r, c| j1[(r, c)]);
    let d2 = nalgebra::DMatrix::from_fn(2, n, |r, c| j2[(r, c)]);
    let p = nalgebra::DMatrix::identity(n, n) - d1.clone().pseudo_inverse(1e-12).unwrap() * d1;
    (d2 * p).singular_values().min()
}

proptest! {
    #[test]
    fn both_variants_report_the_projected_avoidance_sigma(
        q in prop::collection::vec(-2.5f64..2.5, 8),
        link in 1usize..8, s in 0.2f64..0.8, off in -0.2f64..0.2,
        robust in proptest::bool::ANY,
    ) {
        // One obstacle next to a link: J1's σ and the projected J2's are both inverted,
        // so the smaller is what "near a singularity" must be judged by.
        let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
        let mut pose = crate::kinematics::ArmPose::new(8);
        forward_kinematics(&arm, &q, &mut pose);
        let p = pose.point_on_link(link, s) + Vector2::new(off, -off);
        let obstacles = [Obstacle::point(p.x, p.y, 0.3)];
        let goal = Vector2::new(3.0, 1.0);
        let sensed = sense(&arm, &q, goal, &obstacles);
        let cp = sensed.closest[0];
        prop_assume!(cp.clearance <= 0.3);
        let mut tprr = variant(robust);
        let mut qdot = vec![0.0; 8];
        let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 1.0 };
        let report = tprr.compute(&input, &sensed, &mut qdot);
        let mut j2 = Matrix2xX::zeros(8);
        point_jacobian(&sensed.pose, cp.link, cp.s, &mut j2);
        let want = sensed.j1_svd.sigma_min().min(projected_sigma_min(&sensed.j1, &j2));
        prop_assert!((report.sigma_min - want).abs() <= 1e-9, "{} vs {want}", report.sigma_min);
    }
}

#[test]
fn a_task_beyond_a_full_stack_changes_neither_the_step_nor_sigma() {
    // Goal and three obstacles take all 8 degrees of freedom; a fourth, farther
    // obstacle has no freedom left to act in, which is no singularity.
    let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    let mut pose = crate::kinematics::ArmPose::new(8);
    forward_kinematics(&arm, &q, &mut pose);
    let near = |link: usize, off: f64| {
        let p = pose.point_on_link(link, 0.5) + Vector2::new(off, -off);
        Obstacle::point(p.x, p.y, 0.3)
    };
    let three = [near(1, 0.05), near(3, 0.08), near(5, 0.11)];
    let mut four = three.to_vec();
    four.push(near(7, 0.2));
    let goal = Vector2::new(3.0, 1.0);
    let sr = SrConfig {
        sigma_threshold: 0.05,
        lambda_max: 0.05,
        critical_clearance: 0.0,
    };
    let run = |obstacles: &[Obstacle]| {
        let sensed = sense(&arm, &q, goal, obstacles);
        assert_eq!(sensed.active(obstacles).count(), obstacles.len());
        let mut tprr = Tprr::singularity_robust(8, TprrConfig::default(), sr);
        let mut qdot = vec![0.0; 8];
        let input = ControlInput {
            q: &q,
            goal,
            obstacles,
            dt: 1.0,
        };
        let report = tprr.compute(&input, &sensed, &mut qdot);
        (report, qdot, tprr.goal_first.rank)
    };
    let (r3, q3, rank3) = run(&three);
    let (r4, q4, _) = run(&four);
    assert_eq!(rank3, 8, "three obstacles fill the stack");
    assert!(r3.sigma_min > sr.sigma_threshold, "{r3:?}");
    assert_eq!(q4, q3);
    assert_eq!(r4.sigma_min, r3.sigma_min);
}

#[test]
fn the_nearest_obstacle_has_priority() {
    // Two obstacles near the start pose; the nearest one's task is solved first, so
    // its escape velocity is met exactly (J2 rank 2 after projection) while the
    // other's is met only as far as the remaining freedom allows.
    let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    let q = crate::arm::study_start_pose();
    let mut pose = crate::kinematics::ArmPose::new(8);
    forward_kinematics(&arm, &q, &mut pose);
    let near_p = pose.point_on_link(3, 0.5) + Vector2::new(0.0, -0.1);
    let far_p = pose.point_on_link(5, 0.5) + Vector2::new(0.0, 0.25);
    let obstacles = [
        Obstacle::point(far_p.x, far_p.y, 0.3),
        Obstacle::point(near_p.x, near_p.y, 0.3),
    ];
    let goal = Vector2::new(3.0, 1.0);
    let sensed = sense(&arm, &q, goal, &obstacles);
    let mut tprr = Tprr::new(
        8,
        TprrConfig {
            alpha1: Alpha1::Constant(1.0),
            ..TprrConfig::default()
        },
    );
    let mut qdot = vec![0.0; 8];
    let input = ControlInput {
        q: &q,
        goal,
        obstacles: &obstacles,
        dt: 1.0,
    };
    tprr.compute(&input, &sensed, &mut qdot);
    let cp = sensed.closest[1];
    let mut j2 = Matrix2xX::zeros(8);
    point_jacobian(&sensed.pose, cp.link, cp.s, &mut j2);
    let v = tprr.config.speed.speed(sensed.goal_error());
    let x2 = &j2 * nalgebra::DVector::from_column_slice(&qdot);
    let want = cp.direction * v;
    assert!(
        (x2[0] - want.x).abs() < 1e-9 && (x2[1] - want.y).abs() < 1e-9,
        "{x2:?} vs {want:?}"
    );
}
