//! State shared between the subscription tasks, the parameter services and the control
//! loop: one small struct behind a `std::sync::Mutex`, held only to copy or swap values in
//! or out (never across an `.await`, a DDS call or the building of a pipeline).

use std::collections::HashMap;
use std::time::{Duration, Instant};

use nalgebra::Vector2;

use super::params::NodeValues;
use crate::{ObstacleSet, Params, Pipeline, Settings};

/// A parameter change, built and checked outside the lock, waiting for the loop to take it.
#[derive(Debug)]
pub struct Reconfigure {
    /// The settings of the new table.
    pub settings: Settings,
    /// The pipeline for them, ready to run.
    pub pipeline: Pipeline,
}

/// Everything the inputs change and the loop reads.
#[derive(Debug)]
pub struct Shared {
    /// The parameter table in force.
    pub params: Params,
    /// The node's own parameters in force (`use_sim_time`).
    pub node_params: NodeValues,
    /// Bumped on every accepted parameter change.
    pub params_generation: u64,
    /// The latest accepted parameter change the loop has not taken yet.
    pub pending: Option<Box<Reconfigure>>,
    /// The goal in force (last valid one).
    pub goal: Vector2<f64>,
    /// Bumped on every accepted goal.
    pub goal_generation: u64,
    /// Obstacles from the config, `/obstacle` and `/obstacles`.
    pub obstacles: ObstacleSet,
    /// External mode: the last valid joint positions (URDF order) and when they came.
    pub joint_state: Option<(Vec<f64>, Instant)>,
    /// Rejected input messages since start.
    pub rejected_inputs: u64,
}

impl Shared {
    /// State at start-up: the configured goal and obstacles.
    pub fn new(params: Params) -> Self {
        let settings = params.settings();
        let mut obstacles = ObstacleSet::default();
        obstacles.set_config(&settings.obstacles);
        Self {
            goal: settings.goal,
            params,
            node_params: NodeValues::default(),
            params_generation: 0,
            pending: None,
            goal_generation: 0,
            obstacles,
            joint_state: None,
            rejected_inputs: 0,
        }
    }

    /// Puts an accepted parameter change in force: the new table, the goal and the
    /// configured obstacles where they changed (so a goal or obstacle set through a
    /// parameter replaces the one from the topics), and the built pipeline for the loop.
    pub fn apply(&mut self, params: Params, pipeline: Pipeline) {
        let (old, new) = (self.params.settings(), params.settings());
        if new.goal != old.goal {
            self.goal = new.goal;
            self.goal_generation += 1;
        }
        if new.obstacles != old.obstacles {
            self.obstacles.set_config(&new.obstacles);
        }
        self.pending = Some(Box::new(Reconfigure {
            settings: new.clone(),
            pipeline,
        }));
        self.params = params;
        self.params_generation += 1;
    }
}

/// Logs warnings at most `burst` times per `window` per topic, then a count of the
/// suppressed ones, so a flood of bad messages cannot flood stderr.
#[derive(Debug)]
pub struct WarnLimiter {
    window: Duration,
    burst: u32,
    state: HashMap<&'static str, (Instant, u32, u64)>,
}

impl WarnLimiter {
    /// At most `burst` warnings per `window` per topic.
    pub fn new(window: Duration, burst: u32) -> Self {
        Self {
            window,
            burst,
            state: HashMap::new(),
        }
    }

    /// Logs `message` for `topic` unless the limit is reached.
    pub fn warn(&mut self, topic: &'static str, message: &dyn std::fmt::Display) {
        let now = Instant::now();
        let entry = self.state.entry(topic).or_insert((now, 0, 0));
        if now.duration_since(entry.0) > self.window {
            if entry.2 > 0 {
                tracing::warn!("{topic}: {} more warnings suppressed", entry.2);
            }
            *entry = (now, 0, 0);
        }
        if entry.1 < self.burst {
            entry.1 += 1;
            tracing::warn!("{topic}: {message}");
        } else {
            entry.2 += 1;
        }
    }
}

impl Default for WarnLimiter {
    fn default() -> Self {
        Self::new(Duration::from_secs(1), 5)
    }
}
