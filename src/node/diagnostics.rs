//! `/diagnostics` (1 Hz): one DiagnosticStatus "arm8r: controller" whose level and message
//! come from the last step's [`StatusCode`], with the loop's timing figures over the last
//! window.

use std::time::{Duration, Instant};

use nalgebra::Vector2;

use super::msgs::{DiagnosticArray, DiagnosticStatus, Header, KeyValue, Time};
use super::status_dwell::Shown;
use crate::{StatusCode, StepReport};

/// Name of the status in the DiagnosticArray.
pub const STATUS_NAME: &str = "arm8r: controller";

/// Timing of the control loop over one diagnostics window.
#[derive(Debug, Clone)]
pub struct LoopStats {
    start: Instant,
    ticks: u64,
    step_sum: Duration,
    step_max: Duration,
    tick_sum: Duration,
    tick_max: Duration,
    /// Messages not published (publishing thread behind, or DDS send window full), since start.
    pub dropped: u64,
    /// Ticks given up after a stall longer than the catch-up limit, in this window.
    pub missed: u64,
    /// Longest single `publish` call (on the publishing thread) in this window.
    pub publish_max: Duration,
    /// The live view's counters, when it is on.
    pub live: Option<LiveCounts>,
}

/// The live view's counters (`foxglove_dropped`, `foxglove_clients`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LiveCounts {
    /// Frames dropped because the live view's encoder was behind, since start.
    pub dropped: u64,
    /// WebSocket clients connected now.
    pub clients: usize,
}

impl LoopStats {
    /// An empty window starting now.
    pub fn new() -> Self {
        Self {
            start: Instant::now(),
            ticks: 0,
            step_sum: Duration::ZERO,
            step_max: Duration::ZERO,
            tick_sum: Duration::ZERO,
            tick_max: Duration::ZERO,
            dropped: 0,
            missed: 0,
            publish_max: Duration::ZERO,
            live: None,
        }
    }

    /// Records one tick: `step` the controller's time, `tick` the whole loop body's.
    pub fn record(&mut self, step: Duration, tick: Duration) {
        self.ticks += 1;
        self.step_sum += step;
        self.step_max = self.step_max.max(step);
        self.tick_sum += tick;
        self.tick_max = self.tick_max.max(tick);
    }

    /// Seconds since the window started.
    pub fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// Ticks per second over the window.
    pub fn rate_hz(&self) -> f64 {
        let t = self.elapsed();
        if t > 0.0 {
            self.ticks as f64 / t
        } else {
            0.0
        }
    }

    fn mean_us(sum: Duration, n: u64) -> f64 {
        if n == 0 {
            0.0
        } else {
            sum.as_secs_f64() * 1e6 / n as f64
        }
    }
}

impl Default for LoopStats {
    fn default() -> Self {
        Self::new()
    }
}

/// What the diagnostics report besides the timing.
#[derive(Debug, Clone)]
pub struct Snapshot<'a> {
    pub controller: &'a str,
    pub mode: &'a str,
    pub goal: Vector2<f64>,
    pub report: &'a StepReport,
    pub eps: f64,
    pub rate_target_hz: f64,
    pub obstacles: usize,
    pub rejected_inputs: u64,
    /// [`hardware_id`]: the node's fully-qualified name and where it runs, so several
    /// arms on one `/diagnostics` are told apart, two of one name too.
    pub hardware_id: &'a str,
}

/// `/diagnostics`' hardware_id of the node named `fqn` (e.g. `/left/arm8r`):
/// `fqn@host:pid:tag`, where `tag` is 8 hex digits of its DDS participant's GUID prefix
/// (`participant`: 2 bytes of vendor id, then random ones; the same digits appear in the
/// participant GID that `peers.rs`'s ERROR names). ROS lets two nodes share a name and
/// each then applies every goal and set: their statuses must not look like one source.
/// Host and pid say which process to look at; the random tag tells apart processes whose
/// host name and pid are equal (containers).
///
/// # Examples
/// ```
/// use arm8r::node::diagnostics::hardware_id;
/// let prefix = [0x01, 0x12, 0xab, 0xcd, 0x00, 0x7f, 9, 9, 9, 9, 9, 9];
/// assert_eq!(hardware_id("/left/arm8r", "lab1", 4242, &prefix), "/left/arm8r@lab1:4242:abcd007f");
/// ```
pub fn hardware_id(fqn: &str, host: &str, pid: u32, participant: &[u8]) -> String {
    let tag: String = participant
        .iter()
        .skip(2)
        .take(4)
        .map(|b| format!("{b:02x}"))
        .collect();
    format!("{fqn}@{host}:{pid}:{tag}")
}

fn kv(key: &str, value: impl std::fmt::Display) -> KeyValue {
    KeyValue {
        key: key.to_string(),
        value: value.to_string(),
    }
}

/// A number as text, never "NaN" or "inf" (those become "none").
fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.6}")
    } else {
        "none".to_string()
    }
}

/// The DiagnosticArray for this window, reporting the last step's status alone.
pub fn build(stamp: Time, frame: &str, s: &Snapshot, stats: &LoopStats) -> DiagnosticArray {
    build_shown(stamp, frame, s, stats, &Shown::of(s.report))
}

/// The DiagnosticArray for this window, reporting `shown` (the status held over the
/// dwell, see [`super::status_dwell`]): its level and message, `status`/`status_code`
/// for it, `status_now` for the last step's own, `conditions` for everything seen over
/// the dwell (an obstacle near at the goal, a joint at its limit while stuck).
pub fn build_shown(
    stamp: Time,
    frame: &str,
    s: &Snapshot,
    stats: &LoopStats,
    shown: &Shown,
) -> DiagnosticArray {
    let r = s.report;
    let status: StatusCode = shown.status;
    let conditions: Vec<&str> = shown
        .conditions
        .iter()
        .filter(|c| *c != status)
        .map(|c| c.text())
        .collect();
    let mut values = vec![
        kv("controller", s.controller),
        kv("mode", s.mode),
        kv("goal", format!("{} {}", num(s.goal.x), num(s.goal.y))),
        kv("error", num(r.goal_error)),
        kv("min_clearance", num(r.min_clearance)),
        kv("min_swept_clearance", num(r.min_swept_clearance)),
        kv("avoidance_active", r.avoidance_active),
        kv(
            "converged",
            r.goal_error.is_finite() && r.goal_error < s.eps,
        ),
        kv("obstacles", s.obstacles),
        kv("sigma_min", num(r.sigma_min)),
        kv("velocity_scale", num(r.velocity_scale)),
        kv("status_code", status.code()),
        kv("status", status.text()),
        kv("status_now", r.status.text()),
        kv("conditions", conditions.join("; ")),
        kv("saturated_joints", r.saturated_joints),
        kv("task_scale", num(r.task_scale)),
        kv("rate_target_hz", num(s.rate_target_hz)),
        kv("rate_achieved_hz", num(stats.rate_hz())),
        kv(
            "step_time_us_mean",
            num(LoopStats::mean_us(stats.step_sum, stats.ticks)),
        ),
        kv("step_time_us_max", num(stats.step_max.as_secs_f64() * 1e6)),
        kv(
            "tick_time_us_mean",
            num(LoopStats::mean_us(stats.tick_sum, stats.ticks)),
        ),
        kv("tick_time_us_max", num(stats.tick_max.as_secs_f64() * 1e6)),
        kv("publish_us_max", num(stats.publish_max.as_secs_f64() * 1e6)),
        kv("publish_dropped", stats.dropped),
        kv("missed_ticks", stats.missed),
        kv("rejected_inputs", s.rejected_inputs),
    ];
    if let Some(live) = stats.live {
        values.push(kv("foxglove_dropped", live.dropped));
        values.push(kv("foxglove_clients", live.clients));
    }
    DiagnosticArray {
        header: Header::new(stamp, frame),
        status: vec![DiagnosticStatus {
            level: status.level(),
            name: STATUS_NAME.to_string(),
            message: shown.message.clone(),
            hardware_id: s.hardware_id.to_string(),
            values,
        }],
    }
}
