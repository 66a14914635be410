//! Cost of one control step (sense + controller + guards + the safety stage) at 8, 32 and
//! 128 joints, with the safety filter off (the swept check only) and on, and of one whole
//! `simulate` run of the study's appendix scenarios.
//!
//! Run: `cargo bench --bench controllers` (figures in README.md).

use arm8r::{
    simulate, ArmModel, ControlInput, Obstacle, ParamValue, Params, Pipeline, Scenario, SimOptions,
};
use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::Vector2;

#[path = "common/predictive_scene.rs"]
mod predictive_scene;
use predictive_scene::PredictiveRun;

fn params(controller: &str, filter: bool) -> Params {
    let mut p = Params::new();
    p.set_many([
        (
            "controller".to_string(),
            ParamValue::String(controller.into()),
        ),
        ("safety_filter".to_string(), ParamValue::Bool(filter)),
        // The links' 0.025 m radius.
        ("link_radius".to_string(), ParamValue::Double(-1.0)),
    ])
    .unwrap();
    p
}

fn step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    group.measurement_time(std::time::Duration::from_secs(3));
    for (controller, filter) in ["tprr", "tprr_sr", "apf", "qp"]
        .into_iter()
        .flat_map(|c| [(c, false), (c, true)])
    {
        for dof in [8usize, 32, 128] {
            // Links sized so every arm has the study's 8 m reach; a curled pose with the
            // obstacle inside the influence region, so the avoidance task is computed.
            let arm = ArmModel::uniform(dof, 8.0 / dof as f64, 1.5).unwrap();
            let p = params(controller, filter);
            let mut pipeline = Pipeline::new(&arm, &p.settings().pipeline).unwrap();
            let q: Vec<f64> = (0..dof).map(|i| if i == 0 { 1.2 } else { 0.15 }).collect();
            let mut pose = arm8r::ArmPose::new(dof);
            arm8r::forward_kinematics(&arm, &q, &mut pose);
            let near = pose.points[dof / 2] + Vector2::new(0.1, 0.1);
            let obstacles = [Obstacle::point(near.x, near.y, 0.3)];
            let mut qdot = vec![0.0; dof];
            let input = ControlInput {
                q: &q,
                goal: Vector2::new(3.0, 1.0),
                obstacles: &obstacles,
                dt: 0.01,
            };
            assert!(pipeline.step(&input, &mut qdot).avoidance_active);
            let name = format!("{controller}/filter_{}", if filter { "on" } else { "off" });
            group.bench_with_input(BenchmarkId::new(name, dof), &dof, |b, _| {
                b.iter(|| pipeline.step(black_box(&input), black_box(&mut qdot)))
            });
        }
    }
    group.finish();
}

fn whole_run(c: &mut Criterion) {
    let root = env!("CARGO_MANIFEST_DIR");
    let arm = arm8r::load_urdf(format!("{root}/urdf/arm8r.urdf")).unwrap();
    let mut group = c.benchmark_group("simulate");
    group.sample_size(20);
    for (name, file, method) in [
        ("seed_tprr/sampled", "seed_tprr.yaml", "sampled"),
        ("seed_apf/sampled", "seed_apf.yaml", "sampled"),
        ("seed_tprr/exact", "seed_tprr.yaml", "exact"),
        ("seed_apf/exact", "seed_apf.yaml", "exact"),
    ] {
        let mut p =
            Params::from_yaml_file(std::path::Path::new(&format!("{root}/config/{file}"))).unwrap();
        p.set("closest_point", ParamValue::String(method.into()))
            .unwrap();
        let s = p.settings().clone();
        let scenario = Scenario::from_settings(&arm, &s).unwrap();
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
                simulate(
                    &arm,
                    &mut pipeline,
                    &scenario,
                    SimOptions::from_settings(&s, false),
                )
            })
        });
    }
    group.finish();
}

/// One step of the predictive safety filter (issue 15), in the scene of
/// `common/predictive_scene.rs` (the node's defaults with config/predictive.yaml, 100 Hz,
/// qp, 8 joints, 3 and 64 discs coming at the arm at 0.2 m/s): once as
/// config/predictive.yaml has it and once without the planning search. The pipeline steps
/// along (each iteration one tick of a run), restarted every 300 ticks so the discs stay
/// near.
fn predictive(c: &mut Criterion) {
    let mut group = c.benchmark_group("predictive");
    group.measurement_time(std::time::Duration::from_secs(4));
    let arm = ArmModel::default_arm();
    let (planned, short_list) = predictive_scene::settings();
    for (name, s) in [
        ("qp_8_joints", &planned),
        ("qp_8_joints_no_planner", &short_list),
    ] {
        for k in [3usize, 64] {
            let mut run = PredictiveRun::new(&arm, s, k);
            group.bench_function(BenchmarkId::new(name, k), |b| b.iter(|| run.tick()));
        }
    }
    group.finish();
}

criterion_group!(benches, step, whole_run, predictive);
criterion_main!(benches);
