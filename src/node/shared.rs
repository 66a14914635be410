//! State shared between the subscription tasks, the parameter services and the control
//! loop: one small struct behind a `std::sync::Mutex`, held only to copy values in or out
//! (never across an `.await` or a DDS call).

use std::collections::HashMap;
use std::time::{Duration, Instant};

use nalgebra::Vector2;

use super::inputs::ObstacleSet;
use crate::Params;

/// Everything the inputs change and the loop reads.
#[derive(Debug)]
pub struct Shared {
    /// The parameter table in force.
    pub params: Params,
    /// Bumped on every accepted parameter change.
    pub params_generation: u64,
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
        let settings = params.settings().clone();
        let mut obstacles = ObstacleSet::default();
        obstacles.set_config(&settings.obstacles);
        Self {
            params,
            params_generation: 0,
            goal: settings.goal,
            goal_generation: 0,
            obstacles,
            joint_state: None,
            rejected_inputs: 0,
        }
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
