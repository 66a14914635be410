//! State shared between the subscription tasks, the parameter services and the control
//! loop: one small struct behind a `std::sync::Mutex`, held only to copy or swap values in
//! or out (never across an `.await`, a DDS call or the building of a pipeline).

use std::collections::HashMap;
use std::time::{Duration, Instant};

use nalgebra::Vector2;

use crate::{Error, ObstacleSet, Params, Pipeline, Settings};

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
        // Validated parameters: finite, in the workspace, at most MAX_OBSTACLES, and the
        // set is empty, so there is room.
        obstacles
            .set_config(&settings.obstacles)
            .expect("validated configured obstacles fit an empty set");
        Self {
            goal: settings.goal,
            params,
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
    ///
    /// Refused, with nothing changed, when the configured obstacles do not fit beside the
    /// topics' ones (configured and topic obstacles share [`crate::MAX_OBSTACLES`]; one in
    /// force is never dropped to make room): call it under the lock, so no topic obstacle
    /// can slip in between the check and the change.
    pub fn apply(&mut self, params: Params, pipeline: Pipeline) -> Result<(), Error> {
        let (old, new) = (self.params.settings(), params.settings());
        // Only a new `obstacles` value replaces the configured ones: the settings' copies
        // also carry `influence_radius`, and changing that must not bring back configured
        // obstacles a DELETEALL removed (nor need their room).
        if params.get("obstacles") != self.params.get("obstacles") {
            self.obstacles.set_config(&new.obstacles)?;
        }
        if new.goal != old.goal {
            self.goal = new.goal;
            self.goal_generation += 1;
        }
        self.pending = Some(Box::new(Reconfigure {
            settings: new.clone(),
            pipeline,
        }));
        self.params = params;
        self.params_generation += 1;
        Ok(())
    }
}

/// The longest warning line logged [bytes]; longer ones are cut (inputs quote only short
/// prefixes anyway: this is the net under them).
const MAX_LINE_BYTES: usize = 2048;

/// Logs warnings at most `burst` times and `bytes` bytes per `window` per topic, then a
/// count of the suppressed ones, so a flood of bad messages (many, or large) cannot flood
/// stderr. Call it after releasing the shared lock: logging is I/O.
#[derive(Debug)]
pub struct WarnLimiter {
    window: Duration,
    burst: u32,
    bytes: usize,
    state: HashMap<&'static str, Window>,
}

/// One topic's current window.
#[derive(Debug, Clone, Copy)]
struct Window {
    start: Instant,
    logged: u32,
    bytes: usize,
    suppressed: u64,
}

impl WarnLimiter {
    /// At most `burst` warnings and `bytes` bytes of them per `window` per topic.
    pub fn new(window: Duration, burst: u32, bytes: usize) -> Self {
        Self {
            window,
            burst,
            bytes,
            state: HashMap::new(),
        }
    }

    /// Logs `message` for `topic` unless the limit is reached; whether it was logged.
    pub fn warn(&mut self, topic: &'static str, message: &dyn std::fmt::Display) -> bool {
        self.warn_at(topic, message, Instant::now())
            .map(|line| tracing::warn!("{line}"))
            .is_some()
    }

    /// Logs `message` for `topic` at INFO unless the limit is reached (the same budget
    /// as [`WarnLimiter::warn`]); whether it was logged.
    pub fn info(&mut self, topic: &'static str, message: &dyn std::fmt::Display) -> bool {
        self.warn_at(topic, message, Instant::now())
            .map(|line| tracing::info!("{line}"))
            .is_some()
    }

    /// The line to log for `message` at `now`, if any (after the count of the ones
    /// suppressed in the window before, if there were some).
    fn warn_at(
        &mut self,
        topic: &'static str,
        message: &dyn std::fmt::Display,
        now: Instant,
    ) -> Option<String> {
        let fresh = Window {
            start: now,
            logged: 0,
            bytes: 0,
            suppressed: 0,
        };
        let w = self.state.entry(topic).or_insert(fresh);
        if now.duration_since(w.start) > self.window {
            if w.suppressed > 0 {
                tracing::warn!("{topic}: {} more warnings suppressed", w.suppressed);
            }
            *w = fresh;
        }
        if w.logged >= self.burst {
            // Over the count already: not even formatted (a flood costs a counter).
            w.suppressed += 1;
            return None;
        }
        let mut line = format!("{topic}: {message}");
        if line.len() > MAX_LINE_BYTES {
            let total = line.len();
            let mut cut = MAX_LINE_BYTES;
            while !line.is_char_boundary(cut) {
                cut -= 1;
            }
            line.truncate(cut);
            line.push_str(&format!("… ({total} bytes)"));
        }
        // The first line of a window always fits (it is cut to MAX_LINE_BYTES).
        if w.logged < self.burst && (w.logged == 0 || w.bytes + line.len() <= self.bytes) {
            w.logged += 1;
            w.bytes += line.len();
            Some(line)
        } else {
            w.suppressed += 1;
            None
        }
    }
}

impl Default for WarnLimiter {
    /// 5 warnings and 8 kB a second per topic.
    fn default() -> Self {
        Self::new(Duration::from_secs(1), 5, 8192)
    }
}

#[cfg(test)]
mod tests;
