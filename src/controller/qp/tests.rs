//! Tests of the QP controller.

use super::*;
use crate::arm::ArmModel;
use crate::geometry::{ClosestPointMethod, Obstacle};
use crate::kinematics::forward_kinematics;
use crate::kinematics::point_jacobian;
use proptest::prelude::*;

const N: usize = 8;

fn sense(arm: &ArmModel, q: &[f64], goal: Vector2<f64>, obstacles: &[Obstacle]) -> Sensed {
    let mut s = Sensed::new(arm.dof());
    s.update(arm, q, goal, obstacles, ClosestPointMethod::Exact);
    s
}

fn qp(arm: &ArmModel, config: QpConfig) -> Qp {
    let vel = arm.velocity_limits().collect();
    let pos = arm
        .limits
        .iter()
        .map(|l| (l.lower + 0.05, l.upper - 0.05))
        .collect();
    Qp::new(arm.dof(), config, Some(vel), Some(pos))
}

/// −n̂ᵀJ2q̇ and the damper's right-hand side, computed independently of the controller.
fn damper_check(
    sensed: &Sensed,
    o: &Obstacle,
    k: usize,
    c: &QpConfig,
    dt: f64,
    qdot: &[f64],
) -> (f64, f64) {
    let cp = &sensed.closest[k];
    let mut j2 = Matrix2xX::zeros(qdot.len());
    point_jacobian(&sensed.pose, cp.link, cp.s, &mut j2);
    let v = Vector2::new(
        (0..qdot.len()).map(|i| j2[(0, i)] * qdot[i]).sum(),
        (0..qdot.len()).map(|i| j2[(1, i)] * qdot[i]).sum(),
    );
    let gain = c.damper_gain.min(0.5 / dt);
    let rhs = gain * (cp.clearance - c.safety_distance) - o.velocity.dot(&cp.direction).max(0.0);
    (-cp.direction.dot(&v), rhs)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn damper_and_limits_hold_near_obstacles(
        q in prop::collection::vec(-2.5f64..2.5, N),
        link in 0usize..N,
        s_frac in 0.1f64..1.0,
        angle in -3.2f64..3.2,
        clear_frac in 0.0f64..1.0,
        radius in prop::sample::select(vec![0.0, 0.1, 0.3]),
        goal in (-6.0f64..6.0, -6.0f64..6.0),
        second in any::<bool>(),
        always_solve in any::<bool>(),
        dt in prop::sample::select(vec![0.01, 0.05, 1.0]),
    ) {
        let arm = ArmModel::uniform(N, 1.0, 1.5).unwrap();
        let config = QpConfig::default();
        let influence = 0.3;
        let mut pose = crate::kinematics::ArmPose::new(N);
        forward_kinematics(&arm, &q, &mut pose);
        // An obstacle whose surface is between the safety distance and the influence
        // distance from a point of the arm (another part of the arm may be closer).
        let p = pose.point_on_link(link, s_frac);
        let clearance = config.safety_distance + clear_frac * (influence - config.safety_distance);
        let d = Vector2::new(angle.cos(), angle.sin());
        let c = p + d * (radius + clearance);
        let mut obstacles = vec![Obstacle::disc(c.x, c.y, radius, influence)];
        if second {
            let p2 = pose.point_on_link((link + 3) % N, 0.5);
            let c2 = p2 - d * (0.2 + clearance);
            obstacles.push(Obstacle::disc(c2.x, c2.y, 0.2, influence));
        }
        let goal = Vector2::new(goal.0, goal.1);
        let sensed = sense(&arm, &q, goal, &obstacles);
        let mut ctrl = qp(&arm, config);
        ctrl.set_always_solve(always_solve);
        let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt };
        let mut qdot = vec![f64::NAN; N];
        let report = ctrl.compute(&input, &sensed, &mut qdot);
        prop_assert!(qdot.iter().all(|v| v.is_finite()));
        let all_clear = sensed.closest.iter().all(|cp| cp.clearance >= config.safety_distance);
        if !report.failed {
            for (k, o) in obstacles.iter().enumerate() {
                if sensed.closest[k].clearance <= o.influence {
                    let (lhs, rhs) = damper_check(&sensed, o, k, &config, dt, &qdot);
                    prop_assert!(lhs <= rhs + 1e-6, "damper {k}: {lhs} > {rhs}");
                }
            }
            for (v, l) in qdot.iter().zip(arm.velocity_limits()) {
                prop_assert!(v.abs() <= l + 1e-12);
            }
            for ((v, qi), lim) in qdot.iter().zip(&q).zip(&arm.limits) {
                let next = qi + v * dt;
                prop_assert!(next <= lim.upper - 0.05 + 1e-9 && next >= lim.lower + 0.05 - 1e-9);
            }
            // That the whole step keeps the safety distance beyond the dampers'
            // linearisation is the pipeline's safety stage's to certify (tests/safety.rs).
        } else {
            prop_assert!(qdot.iter().all(|v| *v == 0.0));
        }
        // With static obstacles no closer than the safety distance q̇ = 0 is feasible.
        prop_assert!(!report.failed || !all_clear, "solver failed on a feasible problem");
    }
}

/// The QP with δ eliminated (δ = ẋ1* − J1q̇): H = λ_q·I + w·J1ᵀJ1 (row-major), g = −w·J1ᵀẋ1*.
fn eliminated(ctrl: &Qp, j1: &Matrix2xX<f64>, xdot: Vector2<f64>) -> (Vec<f64>, Vec<f64>) {
    let n = j1.ncols();
    let (wq, ws) = (ctrl.d[0], ctrl.d[n]);
    let mut h = vec![0.0; n * n];
    let mut g = vec![0.0; n];
    for r in 0..n {
        for c in 0..n {
            h[r * n + c] = ws * (j1[(0, r)] * j1[(0, c)] + j1[(1, r)] * j1[(1, c)])
                + if r == c { wq } else { 0.0 };
        }
        g[r] = -ws * (j1[(0, r)] * xdot.x + j1[(1, r)] * xdot.y);
    }
    (h, g)
}

/// The oracle: the controller's QP as stated, x = (q̇, δ), by clarabel (interior point, a
/// dev-dependency): A = [J1 I; dampers; the box's finite sides], the task rows a zero cone.
fn clarabel_qp(ctrl: &Qp, j1: &Matrix2xX<f64>, xdot: Vector2<f64>) -> Option<Vec<f64>> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
        SupportedConeT::{NonnegativeConeT, ZeroConeT},
    };
    let n = ctrl.lo.len();
    let nd = ctrl.damper_b.len();
    let (mut colptr, mut rowval, mut nzval) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = vec![xdot.x, xdot.y];
    b.extend_from_slice(&ctrl.damper_b);
    // Bound rows after the dampers: per joint, its finite upper then lower bound.
    let mut row = 2 + nd;
    for j in 0..n {
        colptr.push(nzval.len());
        rowval.extend([0, 1]);
        nzval.extend([j1[(0, j)], j1[(1, j)]]);
        for k in 0..nd {
            rowval.push(2 + k);
            nzval.push(ctrl.damper_a[k * (n + 2) + j]);
        }
        for (bound, sign) in [(ctrl.hi[j], 1.0), (-ctrl.lo[j], -1.0)] {
            if bound.is_finite() {
                rowval.push(row);
                nzval.push(sign);
                b.push(bound);
                row += 1;
            }
        }
    }
    for k in 0..2 {
        colptr.push(nzval.len());
        rowval.push(k);
        nzval.push(1.0);
    }
    colptr.push(nzval.len());
    let a = CscMatrix::new(row, n + 2, colptr, rowval, nzval);
    let p = CscMatrix::new(
        n + 2,
        n + 2,
        (0..=n + 2).collect(),
        (0..n + 2).collect(),
        ctrl.d.clone(),
    );
    let cones = [ZeroConeT(2), NonnegativeConeT(row - 2)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(100)
        .presolve_enable(false)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&p, &vec![0.0; n + 2], &a, &b, &cones, settings).ok()?;
    solver.solve();
    let x = &solver.solution.x;
    let solved = matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    );
    (solved && x.iter().all(|v| v.is_finite())).then(|| x[..n].to_vec())
}

/// ½q̇ᵀHq̇ + gᵀq̇.
fn objective(h: &[f64], g: &[f64], x: &[f64]) -> f64 {
    let n = x.len();
    (0..n)
        .map(|r| g[r] * x[r] + 0.5 * x[r] * (0..n).map(|c| h[r * n + c] * x[c]).sum::<f64>())
        .sum()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]
    /// The controller's solve on x = (q̇, δ) (the structured route, and the dense-only
    /// route of the same policy) returns the optimum clarabel and the dense active-set
    /// solver on the problem with δ eliminated find, on random problems of the
    /// controller's shape (random J1 and task, box containing 0, up to 6 damper rows),
    /// feasible or not.
    #[test]
    fn both_routes_match_clarabel_and_the_eliminated_problem(
        j1 in prop::collection::vec(-2.0f64..2.0, 2 * N),
        xdot in (-3.0f64..3.0, -3.0f64..3.0),
        lo in prop::collection::vec(prop_oneof![Just(f64::NEG_INFINITY), -1.0f64..0.0], N),
        hi in prop::collection::vec(prop_oneof![Just(f64::INFINITY), 0.0f64..1.0], N),
        rows in prop::collection::vec((prop::collection::vec(-3.0f64..3.0, N), -1.0f64..1.0), 0..7),
        weight in prop::sample::select(vec![1.0, 100.0, 1000.0]),
    ) {
        let config = QpConfig { slack_weight: weight, ..QpConfig::default() };
        let mut ctrl = Qp::new(N, config, None, None);
        ctrl.set_weights();
        let j1 = Matrix2xX::from_fn(N, |r, c| j1[r * N + c]);
        let xdot = Vector2::new(xdot.0, xdot.1);
        ctrl.lo.copy_from_slice(&lo);
        ctrl.hi.copy_from_slice(&hi);
        let feasible_by_construction = rows.iter().all(|(_, b)| *b >= 0.0);
        let mut flat = Vec::new();
        for (a, b) in &rows {
            ctrl.damper_a.extend_from_slice(a);
            ctrl.damper_a.extend([0.0, 0.0]);
            ctrl.damper_b.push(*b);
            flat.extend_from_slice(a);
        }
        let (h, g) = eliminated(&ctrl, &j1, xdot);
        let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
        let mut xs = vec![0.0; N];
        let mut xd = vec![0.0; N];
        let mut xf = vec![0.0; N];
        let structured = ctrl.solve_qp(&j1, xdot, &mut xs);
        let fell_back = ctrl.solver.dense_calls();
        let (clarabel_ok, xc) = match clarabel_qp(&ctrl, &j1, xdot) {
            Some(x) => (true, x),
            None => (false, vec![0.0; N]),
        };
        let mut dense = crate::controller::dense_qp::DenseQp::new(N, rows.len());
        let dense_ok = dense.solve(&h, &g, &lo, &hi, &flat, &b, &mut xd).is_ok();
        ctrl.set_dense_only(true);
        let fallback_ok = ctrl.solve_qp(&j1, xdot, &mut xf).is_ok();
        if feasible_by_construction {
            prop_assert!(structured.is_ok(), "no answer on a feasible problem: {structured:?}");
            // The structured solver settles the controller's feasible problems itself.
            prop_assert_eq!(fell_back, 0);
            prop_assert!(clarabel_ok && dense_ok && fallback_ok);
        }
        if structured.is_ok() {
            prop_assert!(xs.iter().all(|v| v.is_finite()));
            for ((v, l), h) in xs.iter().zip(&lo).zip(&hi) {
                prop_assert!(*v >= *l && *v <= *h);
            }
            for (row, rhs) in ctrl.dampers() {
                let ax: f64 = row.iter().zip(&xs).map(|(a, v)| a * v).sum();
                // DiagQp's accuracy promise, 1e-9 of the row's scale (at least
                // |c| + Σ|a_i|·|x_i|; docs of `diag_qp`): a flat 1e-9 failed a row of scale
                // above 1.7 missed by 1.07e-9.
                let scale: f64 = 1.0 + rhs.abs() + row.iter().zip(&xs).map(|(a, v)| (a * v).abs()).sum::<f64>();
                prop_assert!(ax <= rhs + 1e-9 * scale, "row {ax} > {rhs}");
            }
        }
        let others = [
            (clarabel_ok, &xc, "clarabel"),
            (dense_ok, &xd, "dense, eliminated"),
            (fallback_ok, &xf, "dense, as stated"),
        ];
        for (ok, other, name) in others {
            if structured.is_ok() && ok {
                let (fs, fo) = (objective(&h, &g, &xs), objective(&h, &g, other));
                prop_assert!(fs <= fo + 1e-6 * (1.0 + fo.abs()), "structured {fs} > {name} {fo}");
                for (a, b) in xs.iter().zip(other) {
                    prop_assert!((a - b).abs() <= 1e-4 * (1.0 + b.abs()), "{xs:?} vs {name} {other:?}");
                }
            }
        }
    }
}

#[test]
fn fast_path_matches_the_solver() {
    let arm = ArmModel::uniform(N, 1.0, 1.5).unwrap();
    let q = crate::arm::study_start_pose();
    let goal = Vector2::new(3.0, 1.0);
    let sensed = sense(&arm, &q, goal, &[]);
    let input = ControlInput {
        q: &q,
        goal,
        obstacles: &[],
        dt: 0.05,
    };
    let mut fast = qp(&arm, QpConfig::default());
    let mut slow = qp(&arm, QpConfig::default());
    slow.set_always_solve(true);
    let (mut a, mut b) = (vec![0.0; N], vec![0.0; N]);
    assert!(!fast.compute(&input, &sensed, &mut a).failed);
    assert!(!slow.compute(&input, &sensed, &mut b).failed);
    assert_eq!(fast.solver_calls(), 0);
    assert_eq!(slow.solver_calls(), 1);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-6, "{a:?} vs {b:?}");
    }
}

#[test]
fn infeasible_problem_is_a_zero_velocity_failure() {
    // An obstacle rushing at the arm faster than the joints can escape.
    let arm = ArmModel::uniform(N, 1.0, 0.01).unwrap();
    let q = crate::arm::study_start_pose();
    let mut o = Obstacle::disc(0.3, 1.0, 0.1, 0.3);
    let goal = Vector2::new(3.0, 1.0);
    let sensed = sense(&arm, &q, goal, &[o]);
    o.velocity = sensed.closest[0].direction * 10.0;
    let obstacles = [o];
    let input = ControlInput {
        q: &q,
        goal,
        obstacles: &obstacles,
        dt: 0.05,
    };
    let mut qdot = vec![1.0; N];
    let mut ctrl = qp(&arm, QpConfig::default());
    let report = ctrl.compute(&input, &sensed, &mut qdot);
    assert!(report.failed);
    assert!(qdot.iter().all(|v| *v == 0.0));
}

#[test]
fn dampers_leave_the_locked_joints_out() {
    // The pipeline holds joints 1 and 4 still (zero J1 columns) and solves again: the
    // dampers must not count on them either, or the step they allow is not the one taken.
    let arm = ArmModel::uniform(N, 1.0, 1.5).unwrap();
    let q = crate::arm::study_start_pose();
    let obstacles = [
        Obstacle::point(-0.5, 1.2, 0.3),
        Obstacle::disc(-1.3, 2.5, 0.1, 0.3),
    ];
    let goal = Vector2::new(3.0, 1.0);
    let mut sensed = sense(&arm, &q, goal, &obstacles);
    for c in [1, 4] {
        sensed.locked[c] = true;
        sensed.j1[(0, c)] = 0.0;
        sensed.j1[(1, c)] = 0.0;
    }
    sensed.j1_svd.factor(&sensed.j1);
    let input = ControlInput {
        q: &q,
        goal,
        obstacles: &obstacles,
        dt: 0.05,
    };
    let mut ctrl = qp(&arm, QpConfig::default());
    ctrl.set_always_solve(true);
    let mut qdot = vec![0.0; N];
    let report = ctrl.compute(&input, &sensed, &mut qdot);
    assert!(report.avoidance_active && !report.failed);
    let rows: Vec<&[f64]> = ctrl.dampers().map(|(row, _)| row).collect();
    assert!(!rows.is_empty());
    for row in rows {
        assert!(row[1] == 0.0 && row[4] == 0.0, "{row:?}");
        assert!(row.iter().any(|a| *a != 0.0));
    }
    // Nothing else asks the locked joints to move.
    assert_eq!((qdot[1], qdot[4]), (0.0, 0.0), "{qdot:?}");
}

/// A random pose (joints within ±`q_max`) and one disc of `radius` just beyond a random
/// link, moving across the arm at up to `speed`.
fn moving_scene(
    arm: &ArmModel,
    rng: &mut rand_chacha::ChaCha8Rng,
    q_max: f64,
    radius: f64,
    speed: f64,
) -> (Vec<f64>, [Obstacle; 1]) {
    use rand::Rng;
    let q: Vec<f64> = (0..N).map(|_| rng.gen_range(-q_max..q_max)).collect();
    let mut pose = crate::kinematics::ArmPose::new(N);
    forward_kinematics(arm, &q, &mut pose);
    let p = pose.point_on_link(rng.gen_range(0..N), rng.gen_range(0.1..1.0));
    let (angle, heading): (f64, f64) = (rng.gen_range(-3.2..3.2), rng.gen_range(-3.2..3.2));
    let c = p + Vector2::new(angle.cos(), angle.sin()) * (radius + rng.gen_range(0.05..0.3));
    let mut o = Obstacle::disc(c.x, c.y, radius, 0.3);
    o.velocity = Vector2::new(heading.cos(), heading.sin()) * rng.gen_range(0.0..speed);
    (q, [o])
}

#[test]
fn dense_only_never_calls_the_structured_solver() {
    use rand::{Rng, SeedableRng};
    let arm = ArmModel::uniform(N, 1.0, 1.5).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for _ in 0..200 {
        let (q, obstacles) = moving_scene(&arm, &mut rng, 2.5, 0.05, 1.5);
        let goal = Vector2::new(rng.gen_range(-6.0..6.0), rng.gen_range(-6.0..6.0));
        let sensed = sense(&arm, &q, goal, &obstacles);
        let input = ControlInput {
            q: &q,
            goal,
            obstacles: &obstacles,
            dt: 0.2,
        };
        let mut qdot = vec![0.0; N];
        let mut structured = qp(&arm, QpConfig::default());
        structured.set_always_solve(true);
        structured.compute(&input, &sensed, &mut qdot);
        assert_eq!(
            structured.solver.structured_calls(),
            structured.solver_calls()
        );
        let mut only = qp(&arm, QpConfig::default());
        only.set_always_solve(true);
        only.set_dense_only(true);
        only.compute(&input, &sensed, &mut qdot);
        assert_eq!(only.solver.structured_calls(), 0);
        assert!(only.dense_calls() >= 1);
    }
}
