//! The predictive filter's bench scene (issue 15), shared by `benches/controllers.rs` and
//! `examples/predictive_ticks.rs`: the node's defaults (config/default.yaml: the URDF's
//! acceleration limits, 1 m/s per point) with config/predictive.yaml (backups of up to
//! 30 s, the planner at most once a second), predictions growing 0.02 m/s and a 0.01 m
//! tracking margin, at the node's 100 Hz, its default controller (qp), 8 joints, against
//! `k` discs coming at the arm at 0.2 m/s.

use arm8r::{ArmModel, ControlInput, Obstacle, ParamValue, Params, Pipeline, Settings, StepReport};
use std::hint::black_box;

use nalgebra::Vector2;

/// Ticks of one run: the scene restarts after them, so the discs stay near.
pub const RUN_TICKS: usize = 300;

/// The scene's settings with the planner (config/predictive.yaml) and without it
/// (`safety_plan_interval` 0: the short list of retreats only).
pub fn settings() -> (Settings, Settings) {
    let mut p = Params::from_yaml_str(arm8r::NODE_DEFAULT_YAML, "config/default.yaml").unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    p.merge_yaml_str(
        &std::fs::read_to_string(format!("{root}/config/predictive.yaml")).unwrap(),
        "config/predictive.yaml",
    )
    .unwrap();
    p.set_many([
        (
            "safety_prediction_growth".to_string(),
            ParamValue::Double(0.02),
        ),
        (
            "safety_tracking_margin".to_string(),
            ParamValue::Double(0.01),
        ),
    ])
    .unwrap();
    let planned = p.settings().clone();
    p.set_many([("safety_plan_interval".to_string(), ParamValue::Double(0.0))])
        .unwrap();
    (planned, p.settings().clone())
}

/// A run of the scene: the arm integrating its commands, the discs moving.
pub struct PredictiveRun<'a> {
    arm: &'a ArmModel,
    settings: &'a Settings,
    q0: Vec<f64>,
    start: Vec<Obstacle>,
    pipeline: Pipeline,
    q: Vec<f64>,
    obstacles: Vec<Obstacle>,
    qdot: Vec<f64>,
    tick: usize,
}

impl<'a> PredictiveRun<'a> {
    /// `k` discs, each starting 0.8–1.0 m from a point of the arm's start pose.
    pub fn new(arm: &'a ArmModel, settings: &'a Settings, k: usize) -> Self {
        let q0 = settings.initial_positions.clone();
        let mut pose = arm8r::ArmPose::new(arm.dof());
        arm8r::forward_kinematics(arm, &q0, &mut pose);
        let start: Vec<Obstacle> = (0..k)
            .map(|i| {
                let p = pose.points[1 + i % 8];
                let a = i as f64 * 2.4;
                let dir = Vector2::new(a.cos(), a.sin());
                let c = p + dir * (0.8 + 0.05 * (i % 5) as f64);
                let mut o = Obstacle::disc(c.x, c.y, 0.05, 0.3);
                o.velocity = -dir * 0.2;
                o
            })
            .collect();
        Self {
            arm,
            settings,
            pipeline: Pipeline::new(arm, &settings.pipeline).unwrap(),
            q: q0.clone(),
            obstacles: start.clone(),
            qdot: vec![0.0; arm.dof()],
            q0,
            start,
            tick: 0,
        }
    }

    /// One tick (restarting the run every [`RUN_TICKS`]), the step `black_box`ed.
    pub fn tick(&mut self) -> StepReport {
        if self.tick.is_multiple_of(RUN_TICKS) {
            self.pipeline = Pipeline::new(self.arm, &self.settings.pipeline).unwrap();
            self.q.copy_from_slice(&self.q0);
            self.obstacles.clone_from(&self.start);
        }
        self.tick += 1;
        let input = ControlInput {
            q: &self.q,
            goal: self.settings.goal,
            obstacles: &self.obstacles,
            dt: 0.01,
        };
        let r = self
            .pipeline
            .step(black_box(&input), black_box(&mut self.qdot));
        for (qi, v) in self.q.iter_mut().zip(&self.qdot) {
            *qi += v * 0.01;
        }
        for o in &mut self.obstacles {
            o.center += o.velocity * 0.01;
        }
        r
    }
}
