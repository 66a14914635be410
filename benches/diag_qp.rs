//! Cost of the diagonal QP solver (`DiagQp`) on the two QPs a control step solves, built
//! from the arm at 8, 32 and 128 joints (8 m reach, a curled pose, three point obstacles
//! beside the arm, one barrier/damper row per link within 0.3 m of an obstacle):
//!
//! - `filter`: the safety filter, min ½‖q̇ − q̇_nom‖² subject to the barrier rows
//!   −n̂ᵀJ·q̇ ≤ γ·h and the joint bounds (velocity limits intersected with an acceleration
//!   bound around the previous q̇); q̇_nom drives the arm at the obstacles, so rows bind.
//! - `qp`: the `qp` controller with the task slack as variables, x = (q̇, δ),
//!   D = diag(1, …, 1, 1000, 1000), E = [J1 I], e = ẋ* toward the obstacles, the same rows as
//!   dampers, velocity bounds on q̇, δ free.
//!
//! Each is solved cold (from zero multipliers) and warm: alternating between the problems
//! of two consecutive control steps (the second at q + q̇·dt), each started from the
//! other's multipliers, as the controller would from one step to the next.
//!
//! Run: `cargo bench --bench diag_qp`. The shapes (rows, active rows, steps) are printed
//! once per case.

use std::hint::black_box;

use arm8r::{
    forward_kinematics, point_jacobian, tool_jacobian, ArmModel, ArmPose, DiagQp, DiagQpProblem,
    DiagQpStart,
};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::{Matrix2xX, Vector2};

const DT: f64 = 0.01;
const INFLUENCE: f64 = 0.3;
const SAFETY: f64 = 0.05;
const VELOCITY: f64 = 1.5;

/// One QP, owned.
#[derive(Clone)]
struct Qp {
    d: Vec<f64>,
    g: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    eq: Vec<f64>,
    eq_rhs: Vec<f64>,
    ineq: Vec<f64>,
    ineq_rhs: Vec<f64>,
}

impl Qp {
    fn view(&self) -> DiagQpProblem<'_> {
        DiagQpProblem::new(&self.d, &self.g, &self.lo, &self.hi)
            .with_eq(&self.eq, &self.eq_rhs)
            .with_ineq(&self.ineq, &self.ineq_rhs)
    }
}

/// The arm's geometry at q: per (obstacle, link) in range, the row −n̂ᵀJ (padded with
/// `pad` zero columns) and the clearance above the safety distance; the links to use can be
/// fixed (`only`) so two consecutive steps have the same rows in the same order.
struct Geometry {
    rows: Vec<f64>,
    h: Vec<f64>,
    pairs: Vec<(usize, usize)>,
    tool_jacobian: Matrix2xX<f64>,
    tool: Vector2<f64>,
}

fn geometry(
    arm: &ArmModel,
    q: &[f64],
    obstacles: &[Vector2<f64>],
    pad: usize,
    only: Option<&[(usize, usize)]>,
) -> Geometry {
    let n = q.len();
    let mut pose = ArmPose::new(n);
    forward_kinematics(arm, q, &mut pose);
    let mut jac = Matrix2xX::zeros(n);
    let mut out = Geometry {
        rows: Vec::new(),
        h: Vec::new(),
        pairs: Vec::new(),
        tool_jacobian: Matrix2xX::zeros(n),
        tool: pose.tool(),
    };
    tool_jacobian(&pose, &mut out.tool_jacobian);
    for (k, c) in obstacles.iter().enumerate() {
        for link in 0..n {
            let (a, b) = pose.link(link);
            let ab = b - a;
            let t = ((c - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
            let p = a + ab * t;
            let dist = (p - c).norm();
            let wanted = match only {
                Some(pairs) => pairs.contains(&(k, link)),
                None => dist <= INFLUENCE,
            };
            if !wanted {
                continue;
            }
            let nh = (p - c) / dist;
            point_jacobian(&pose, link, t * ab.norm(), &mut jac);
            for col in 0..n {
                out.rows
                    .push(-(nh.x * jac[(0, col)] + nh.y * jac[(1, col)]));
            }
            out.rows.extend(std::iter::repeat_n(0.0, pad));
            out.h.push(dist - SAFETY);
            out.pairs.push((k, link));
        }
    }
    out
}

/// The safety filter's QP at q, with q̇_nom pushing the rows' points at the obstacles.
fn filter(
    arm: &ArmModel,
    q: &[f64],
    obstacles: &[Vector2<f64>],
    only: Option<&[(usize, usize)]>,
) -> (Qp, Vec<(usize, usize)>) {
    let n = q.len();
    let geo = geometry(arm, q, obstacles, 0, only);
    // q̇_nom = −Σ rows (each row is −n̂ᵀJ: minus it drives the point at its obstacle),
    // scaled to the velocity limit.
    let mut nominal = vec![0.0; n];
    for row in geo.rows.chunks(n) {
        for (v, a) in nominal.iter_mut().zip(row) {
            *v += a;
        }
    }
    let big = nominal
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(1e-12);
    nominal.iter_mut().for_each(|v| *v *= VELOCITY / big);
    // Acceleration bound 100 rad/s² around the previous command (half the nominal), so the
    // box holds q̇ = 0 and the QP is feasible.
    let step = 100.0 * DT;
    let lo = nominal
        .iter()
        .map(|v| (0.5 * v - step).max(-VELOCITY))
        .collect();
    let hi = nominal
        .iter()
        .map(|v| (0.5 * v + step).min(VELOCITY))
        .collect();
    let gamma = 0.5 / DT;
    let qp = Qp {
        d: vec![1.0; n],
        g: nominal.iter().map(|v| -v).collect(),
        lo,
        hi,
        eq: vec![],
        eq_rhs: vec![],
        ineq: geo.rows,
        // (h ≥ 0 as the filter keeps it: q̇ = 0 is then feasible.)
        ineq_rhs: geo.h.iter().map(|h| gamma * h.max(0.0)).collect(),
    };
    (qp, geo.pairs)
}

/// The `qp` controller's QP at q, the task velocity toward the first obstacle.
fn controller(
    arm: &ArmModel,
    q: &[f64],
    obstacles: &[Vector2<f64>],
    only: Option<&[(usize, usize)]>,
) -> (Qp, Vec<(usize, usize)>) {
    let n = q.len();
    let geo = geometry(arm, q, obstacles, 2, only);
    let to = obstacles[0] - geo.tool;
    let xdot = to * (0.5 / to.norm().max(1e-12));
    let j = &geo.tool_jacobian;
    let mut eq = Vec::with_capacity(2 * (n + 2));
    for r in 0..2 {
        eq.extend((0..n).map(|c| j[(r, c)]));
        eq.extend(if r == 0 { [1.0, 0.0] } else { [0.0, 1.0] });
    }
    let mut d = vec![1.0; n];
    d.extend([1000.0, 1000.0]);
    let mut lo = vec![-VELOCITY; n];
    lo.extend([f64::NEG_INFINITY; 2]);
    let mut hi = vec![VELOCITY; n];
    hi.extend([f64::INFINITY; 2]);
    let qp = Qp {
        d,
        g: vec![0.0; n + 2],
        lo,
        hi,
        eq,
        eq_rhs: vec![xdot.x, xdot.y],
        ineq: geo.rows,
        ineq_rhs: geo.h.iter().map(|h| h.max(0.0)).collect(),
    };
    (qp, geo.pairs)
}

type Builder =
    fn(&ArmModel, &[f64], &[Vector2<f64>], Option<&[(usize, usize)]>) -> (Qp, Vec<(usize, usize)>);

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("diag_qp");
    let builders: [(&str, Builder); 2] = [("filter", filter), ("qp", controller)];
    for (shape, build) in builders {
        for dof in [8usize, 32, 128] {
            let arm = ArmModel::uniform(dof, 8.0 / dof as f64, VELOCITY).unwrap();
            // The same curl at every size (8 joints: 0.15 rad each), so the arm has one
            // shape and each obstacle sees about one metre of it.
            let bend = 0.15 * 8.0 / dof as f64;
            let q: Vec<f64> = (0..dof).map(|i| if i == 0 { 1.2 } else { bend }).collect();
            let mut pose = ArmPose::new(dof);
            forward_kinematics(&arm, &q, &mut pose);
            let beside = |i: usize, off: Vector2<f64>| pose.points[i] + off;
            let obstacles = [
                beside(dof / 2, Vector2::new(0.12, 0.1)),
                beside(dof / 3, Vector2::new(-0.1, 0.15)),
                beside(3 * dof / 4, Vector2::new(0.15, -0.08)),
            ];
            let (a, pairs) = build(&arm, &q, &obstacles, None);
            let n = a.d.len();
            let rows = a.ineq_rhs.len() + a.eq_rhs.len();
            let mut qp = DiagQp::new(n, rows);
            let mut x = vec![0.0; n];
            let info = qp
                .solve(&a.view(), DiagQpStart::Cold, &mut x)
                .unwrap_or_else(|e| panic!("{shape}/{dof}: {e}"));
            // The next control step: q moved by the solution, the same rows.
            let q1: Vec<f64> = q.iter().zip(&x).map(|(qi, v)| qi + v * DT).collect();
            let (b, _) = build(&arm, &q1, &obstacles, Some(&pairs));
            qp.solve(&a.view(), DiagQpStart::Cold, &mut x).unwrap();
            let warm = qp.solve(&b.view(), DiagQpStart::Warm, &mut x).unwrap();
            eprintln!(
                "{shape}/{dof}: {n} variables, {rows} rows, {} active; steps: cold {}, warm {}",
                info.active_rows, info.iterations, warm.iterations
            );
            group.bench_with_input(
                BenchmarkId::new(format!("{shape}_cold"), dof),
                &dof,
                |bch, _| {
                    bch.iter(|| {
                        black_box(qp.solve(black_box(&a.view()), DiagQpStart::Cold, &mut x))
                    })
                },
            );
            let problems = [a.clone(), b.clone()];
            let mut k = 0;
            group.bench_with_input(
                BenchmarkId::new(format!("{shape}_warm"), dof),
                &dof,
                |bch, _| {
                    bch.iter(|| {
                        k ^= 1;
                        black_box(qp.solve(
                            black_box(&problems[k].view()),
                            DiagQpStart::Warm,
                            &mut x,
                        ))
                    })
                },
            );
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
