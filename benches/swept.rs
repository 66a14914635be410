//! Cost of the certified swept clearance of one control step (dt = 0.05 s) at 8, 32 and
//! 128 joints: far from everything, near one moving disc, and a link crossing a point
//! obstacle mid-step; the near case also with cutoff 0 (only "does it touch?").
//!
//! The arm is the controllers bench's: links of 8/N m (the study's 8 m reach), curled
//! (q₀ = 1.2, the rest 0.15 rad), moving with the minimum-norm joint rates that drive the
//! tool at 0.5 m/s. Cutoff 0.3 m (the obstacles' influence distance) unless named.
//!
//! Run: `cargo bench --bench swept`. Figures in docs/swept-clearance.md.

use std::hint::black_box;

use arm8r::{
    forward_kinematics, tool_jacobian, ArmModel, ArmPose, Contact, Obstacle, SweptClearance,
    SweptOptions,
};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::{DMatrix, Matrix2xX, Vector2};

const DT: f64 = 0.05;

struct Scene {
    arm: ArmModel,
    q: Vec<f64>,
    qdot: Vec<f64>,
}

fn scene(dof: usize) -> Scene {
    let arm = ArmModel::uniform(dof, 8.0 / dof as f64, 1.5).unwrap();
    let q: Vec<f64> = (0..dof).map(|i| if i == 0 { 1.2 } else { 0.15 }).collect();
    let mut pose = ArmPose::new(dof);
    forward_kinematics(&arm, &q, &mut pose);
    let mut j = Matrix2xX::zeros(dof);
    tool_jacobian(&pose, &mut j);
    let pinv = DMatrix::from_column_slice(2, dof, j.as_slice())
        .pseudo_inverse(1e-9)
        .unwrap();
    let xdot = Vector2::new(0.5, -0.5) / 2f64.sqrt() * 0.5;
    let qdot = (0..dof)
        .map(|i| (pinv[(i, 0)] * xdot.x + pinv[(i, 1)] * xdot.y).clamp(-1.5, 1.5))
        .collect();
    Scene { arm, q, qdot }
}

/// The middle link's midpoint and left normal at time `t` of the step.
fn middle_link_at(s: &Scene, t: f64) -> (Vector2<f64>, Vector2<f64>) {
    let n = s.arm.dof();
    let q_t: Vec<f64> = s.q.iter().zip(&s.qdot).map(|(q, v)| q + v * t).collect();
    let mut pose = ArmPose::new(n);
    forward_kinematics(&s.arm, &q_t, &mut pose);
    let (a, b) = pose.link(n / 2);
    let u = (b - a).normalize();
    ((a + b) / 2.0, Vector2::new(-u.y, u.x))
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("swept");
    for dof in [8usize, 32, 128] {
        let s = scene(dof);
        let (mid, normal) = middle_link_at(&s, 0.0);
        // A disc 0.1 m beside the middle link, closing in at 0.3 m/s.
        let mut near = Obstacle::disc(0.0, 0.0, 0.05, 0.3);
        near.center = mid + normal * 0.15;
        near.velocity = -normal * 0.3;
        // A point on the middle link halfway through the step.
        let (crossing_at, _) = middle_link_at(&s, DT / 2.0);
        let cases: [(&str, Obstacle, f64, Contact); 4] = [
            ("far", Obstacle::point(6.0, -4.0, 0.3), 0.3, Contact::Clear),
            ("near", near, 0.3, Contact::Clear),
            ("near_cutoff0", near, 0.0, Contact::Clear),
            (
                "crossing",
                Obstacle::point(crossing_at.x, crossing_at.y, 0.3),
                0.3,
                Contact::Touching,
            ),
        ];
        for (name, o, cutoff, expected) in cases {
            let obstacles = [o];
            let opts = SweptOptions {
                cutoff,
                ..SweptOptions::default()
            };
            let mut swept = SweptClearance::new(dof);
            let r = swept
                .check(&s.arm, &s.q, &s.qdot, DT, &obstacles, &opts)
                .unwrap();
            assert_eq!(r.contact, expected, "{name}/{dof}: {r:?}");
            eprintln!(
                "{name}/{dof}: lower {:.5} sampled {:.5}, {} samples",
                r.lower, r.sampled, r.samples
            );
            group.bench_with_input(BenchmarkId::new(name, dof), &dof, |b, _| {
                b.iter(|| {
                    swept
                        .check(
                            &s.arm,
                            black_box(&s.q),
                            &s.qdot,
                            DT,
                            black_box(&obstacles),
                            &opts,
                        )
                        .unwrap()
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
