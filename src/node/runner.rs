//! The control loop's own thread (not a tokio worker): it sleeps to absolute deadlines on
//! a fixed grid, runs a [`ControlLoop`] tick at each, and hands what to publish to the
//! publishing thread. The DDS side stays on tokio and reaches it only through the shared
//! state (copied under a short lock) and, with sim time, an atomic `/clock` value.
//!
//! - **Deadlines**: `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` to the next grid
//!   point, so a late wake-up never shifts the ones after it ([`Grid`]).
//! - **A missed deadline** is counted (`missed_ticks`) and given up: the next tick is the
//!   next grid point still ahead, never a burst of catch-up ticks; the late tick
//!   integrates the real elapsed time, bounded ([`ControlLoop::max_step`]), so the arm
//!   never moves faster than its velocity limits in wall time.
//! - **A rate change** takes effect at the next tick: one new period after the last one.
//! - **Between ticks** a short timer ([`HOUSEKEEPING`]) runs the external-mode stale-state
//!   stop, notices a pending rate change and publishes `/diagnostics`, however slow the
//!   control rate; it also wakes exactly when the state in hand goes stale.
//! - **Sim time** (`use_sim_time`): ticks come when `/clock` crosses the next grid point
//!   (none before the first `/clock`), stamped with sim time.
//! - **DDS liveness** (`liveness.rs`): every step checks that the node still hears its
//!   own heartbeat; if not, the loop commands zero velocity (external mode), logs the
//!   fault at ERROR and ends, and the node exits non-zero.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use nalgebra::Vector2;

use super::control::{period_ns, ControlLoop};
use super::diagnostics::{self, LiveCounts, LoopStats, Snapshot};
use super::live::{LiveFrame, LiveSender, LIVE_PERIOD};
use super::liveness::{Heartbeat, Watchdog};
use super::markers::MarkerBuilder;
use super::msgs::{Float64MultiArray, Header, JointState, Time};
use super::publish::{Outgoing, PublishQueue};
use super::realtime;
use super::shared::{Shared, WarnLimiter};
use super::status_dwell::StatusDwell;
use crate::rcl::clock::{monotonic_ns, sleep_until, InstantMap, TimeSource};
use crate::{Mode, StatusCode};

/// Period of the checks between ticks [ns]: the stale stop's worst delay, whatever
/// `rate_hz` (it also wakes at the moment the state goes stale).
pub const HOUSEKEEPING: i64 = 20_000_000;
const MARKER_PERIOD: i64 = 40_000_000;
const DIAG_PERIOD: i64 = 1_000_000_000;
/// The shortest wall time between two ticks on sim time [ns]: `rate_hz`'s ceiling
/// (1 kHz). A `/clock` flood (58k messages a second of 10 ms steps) would otherwise tick
/// the loop as fast as the CPU allows; the sim-time grid points it passes meanwhile are
/// counted missed, as on the wall clock.
pub const MIN_SIM_TICK_SPACING: i64 = 1_000_000;

/// A tick the [`Grid`] says is due.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Due {
    /// The grid point this tick serves: the latest one passed.
    pub point: i64,
    /// When the tick runs.
    pub now: i64,
    /// Since the previous tick ran (`None`: the first, or the grid restarted).
    pub elapsed: Option<i64>,
    /// Grid points passed without a tick since the previous tick.
    pub missed: u64,
    /// Time went backwards (a simulator reset): the grid restarted here.
    pub restarted: bool,
}

/// Absolute deadlines on a fixed grid of `period` [ns]: the first tick at the first time
/// it is asked, then one per grid point. A tick woken late serves the latest grid point
/// passed and counts the ones skipped; the next deadline stays on the grid.
///
/// # Examples
/// ```
/// use arm8r::node::runner::Grid;
/// let mut g = Grid::new(10);
/// assert_eq!(g.due(100).unwrap().point, 100); // the first tick, at once
/// assert_eq!(g.due(105), None); // not yet
/// let late = g.due(134).unwrap(); // 110 and 120 passed unserved
/// assert_eq!((late.point, late.missed, late.elapsed), (130, 2, Some(34)));
/// assert_eq!(g.next(), Some(140)); // still on the grid, no catch-up burst
/// ```
#[derive(Debug, Clone)]
pub struct Grid {
    period: i64,
    next: Option<i64>,
    /// The last tick's grid point and when it ran.
    last: Option<(i64, i64)>,
}

impl Grid {
    /// A grid of `period` [ns] (at least 1) that has not ticked yet.
    pub fn new(period: i64) -> Self {
        Self {
            period: period.max(1),
            next: None,
            last: None,
        }
    }

    /// The period [ns].
    pub fn period(&self) -> i64 {
        self.period
    }

    /// The next deadline (`None`: the first tick comes at the first [`Grid::due`]).
    pub fn next(&self) -> Option<i64> {
        self.next
    }

    /// The tick due at `now`, if any.
    pub fn due(&mut self, now: i64) -> Option<Due> {
        let restarted = matches!(self.last, Some((_, at)) if now < at);
        if restarted {
            self.next = None;
            self.last = None;
        }
        let next = self.next.unwrap_or(now);
        if now < next {
            return None;
        }
        let missed = (now - next) / self.period;
        let point = next + missed * self.period;
        let elapsed = self.last.map(|(_, at)| now - at);
        self.last = Some((point, now));
        self.next = Some(point + self.period);
        Some(Due {
            point,
            now,
            elapsed,
            missed: missed as u64,
            restarted,
        })
    }

    /// A new period at `now`: the next deadline comes one new period after the last
    /// tick's grid point (at once if that has passed), and the grid goes on from there.
    ///
    /// # Examples
    /// ```
    /// use arm8r::node::runner::Grid;
    /// let mut g = Grid::new(1_000);
    /// g.due(0);
    /// g.set_period(10, 3);
    /// assert_eq!(g.next(), Some(10));
    /// g.set_period(2, 3); // 0 + 2 has passed: the next tick is now
    /// assert_eq!(g.due(3).unwrap().missed, 0);
    /// ```
    pub fn set_period(&mut self, period: i64, now: i64) {
        self.period = period.max(1);
        if let Some((point, _)) = self.last {
            self.next = Some(point.saturating_add(self.period).max(now));
        }
    }
}

/// The clocks the runner waits on (real ones in the node, a fake one in tests).
pub trait Timebase {
    /// Now on the monotonic clock [ns].
    fn wall(&self) -> i64;
    /// Now in the time the loop ticks on [ns]; `None` with sim time before any `/clock`.
    fn tick_now(&self) -> Option<i64>;
    /// The stamp of a tick at tick time `t`.
    fn stamp(&self, t: i64) -> Time;
    /// Returns once tick time reaches `tick_deadline` or the monotonic clock
    /// `wall_deadline`, whichever is first, or earlier on a wake-up (a new `/clock`).
    fn wait(&mut self, tick_deadline: Option<i64>, wall_deadline: i64);
    /// Whether ticks come from a clock that can stand still (sim time), not the wall.
    fn is_sim(&self) -> bool;
}

/// The node's clocks: the monotonic clock, and the wall clock or `/clock`.
#[derive(Debug)]
pub struct RealTime {
    source: TimeSource,
    spin_ns: i64,
}

impl RealTime {
    /// Ticks on `source`; `spin_ns` > 0 busy-waits that long before each wall deadline.
    pub fn new(source: TimeSource, spin_ns: i64) -> Self {
        Self { source, spin_ns }
    }
}

impl Timebase for RealTime {
    fn wall(&self) -> i64 {
        monotonic_ns()
    }

    fn tick_now(&self) -> Option<i64> {
        match &self.source {
            TimeSource::Wall => Some(monotonic_ns()),
            TimeSource::Sim(c) => c.now(),
        }
    }

    fn stamp(&self, t: i64) -> Time {
        self.source.stamp(t)
    }

    fn is_sim(&self) -> bool {
        matches!(self.source, TimeSource::Sim(_))
    }

    fn wait(&mut self, tick_deadline: Option<i64>, wall_deadline: i64) {
        match &self.source {
            TimeSource::Wall => match tick_deadline {
                Some(t) if t <= wall_deadline => sleep_until(t, self.spin_ns),
                _ => sleep_until(wall_deadline, 0),
            },
            TimeSource::Sim(c) => {
                if matches!((c.now(), tick_deadline), (Some(n), Some(t)) if n >= t) {
                    return;
                }
                // SimClock::set unparks this thread at each /clock.
                let left = wall_deadline - monotonic_ns();
                if left > 0 {
                    std::thread::park_timeout(Duration::from_nanos(left as u64));
                }
            }
        }
    }
}

/// Where the runner's messages go: the publishing thread in the node, a list in tests.
pub trait Outbox {
    /// Hands `msg` over without waiting; false if it was dropped.
    fn send(&self, msg: Outgoing) -> bool;
    /// Hands `msg` over, waiting for room (the last command at shutdown).
    fn send_blocking(&self, msg: Outgoing);
    /// Messages not published since start (dropped or refused).
    fn dropped(&self) -> u64;
    /// The longest publish call since the last ask.
    fn take_publish_max(&self) -> Duration;
}

impl Outbox for PublishQueue {
    fn send(&self, msg: Outgoing) -> bool {
        PublishQueue::send(self, msg)
    }
    fn send_blocking(&self, msg: Outgoing) {
        PublishQueue::send_blocking(self, msg)
    }
    fn dropped(&self) -> u64 {
        self.stats.dropped.load(Ordering::Relaxed) + self.stats.refused.load(Ordering::Relaxed)
    }
    fn take_publish_max(&self) -> Duration {
        Duration::from_micros(self.stats.take_max_us())
    }
}

/// Why the loop ended on its own.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Abnormal {
    /// The loop panicked.
    Panicked,
    /// DDS stopped delivering (the liveness watchdog's reason).
    Deaf(String),
}

/// The loop: a [`ControlLoop`] on a [`Grid`], with the checks between ticks.
pub struct Runner<T: Timebase, O: Outbox> {
    control: ControlLoop,
    shared: Arc<Mutex<Shared>>,
    time: T,
    out: O,
    map: InstantMap,
    grid: Grid,
    base: String,
    /// `/diagnostics`' hardware_id ([`super::diagnostics::hardware_id`]).
    hardware_id: String,
    hk_next: i64,
    stats: LoopStats,
    markers: MarkerBuilder,
    next_markers: i64,
    /// The goal the last markers showed: a new one is shown at the next tick, not a
    /// marker period later (a user who sets a goal sees at once that it was taken).
    marked_goal: Option<Vector2<f64>>,
    next_diag: i64,
    /// The status reported in `/diagnostics` and the log, held over a dwell.
    status: StatusDwell,
    /// A stale stop between ticks that could not be handed over yet.
    stop_unsent: bool,
    /// The DDS liveness check, and the heartbeat it reads (none in most tests).
    watchdog: Option<(Watchdog, Arc<Heartbeat>)>,
    /// Set once the watchdog found the node deaf: the loop ends.
    deaf: Option<String>,
    /// The wall time of the last tick.
    last_tick_wall: Option<i64>,
    /// Clock anomalies (time going backwards) are logged through this.
    clock_log: WarnLimiter,
    /// The tick time last seen and the wall time it was first seen at: with sim time,
    /// a `/clock` that stands still for `state_timeout` holds the arm (external mode).
    tick_time_seen: Option<(i64, i64)>,
    /// The live view's frames (`foxglove.port` > 0), and when the next is due.
    live: Option<LiveSender>,
    next_live: i64,
    /// Ticks run since start.
    pub ticks: u64,
    /// Grid points given up since start.
    pub missed: u64,
}

impl<T: Timebase, O: Outbox> Runner<T, O> {
    /// A runner of `control` on `time`, publishing to `out`; `map` relates the monotonic
    /// clock to the `Instant`s of the inputs, `base` is the frame of the markers.
    pub fn new(
        control: ControlLoop,
        shared: Arc<Mutex<Shared>>,
        time: T,
        out: O,
        map: InstantMap,
        base: String,
    ) -> Self {
        let wall = time.wall();
        Self {
            grid: Grid::new(control.period_ns()),
            control,
            shared,
            time,
            out,
            map,
            base,
            hardware_id: String::new(),
            hk_next: wall,
            stats: LoopStats::new(),
            markers: MarkerBuilder::default(),
            next_markers: wall,
            marked_goal: None,
            next_diag: wall + DIAG_PERIOD,
            status: StatusDwell::new(),
            stop_unsent: false,
            watchdog: None,
            deaf: None,
            tick_time_seen: None,
            last_tick_wall: None,
            clock_log: WarnLimiter::default(),
            live: None,
            next_live: wall,
            ticks: 0,
            missed: 0,
        }
    }

    /// Names the node in `/diagnostics` (its fully-qualified name).
    pub fn with_hardware_id(mut self, id: String) -> Self {
        self.hardware_id = id;
        self
    }

    /// Watches `heartbeat` (the node's own DDS heartbeat) from now on.
    pub fn with_watchdog(mut self, heartbeat: Arc<Heartbeat>) -> Self {
        self.watchdog = Some((Watchdog::new(self.time.wall()), heartbeat));
        self
    }

    /// Why the watchdog stopped the loop, if it did.
    pub fn deaf(&self) -> Option<&str> {
        self.deaf.as_deref()
    }

    /// Hands a [`LiveFrame`] to the live view every [`LIVE_PERIOD`] while a client watches.
    pub fn with_live(mut self, live: Option<LiveSender>) -> Self {
        self.live = live;
        self
    }

    /// The control loop.
    pub fn control(&self) -> &ControlLoop {
        &self.control
    }

    /// The outbox.
    pub fn outbox(&self) -> &O {
        &self.out
    }

    /// One thing: a tick if one is due, else the checks if due, else a wait for either.
    pub fn step(&mut self) {
        let wall = self.time.wall();
        if self.deaf.is_some() {
            // Nothing more to do but wait for the end (only tests step on).
            self.time.wait(None, wall + HOUSEKEEPING);
            return;
        }
        if let Some((w, heartbeat)) = &mut self.watchdog {
            let found = heartbeat.fault();
            if let Some(why) = found.or_else(|| w.check(wall, heartbeat.last())) {
                self.stop_deaf(why);
                return;
            }
        }
        if let Some(now) = self.time.tick_now() {
            if self.tick_time_seen.is_none_or(|(seen, _)| seen != now) {
                self.tick_time_seen = Some((now, wall));
            }
            if self.grid.next().is_none_or(|next| now >= next) {
                self.retime(now);
            }
            if self.spaced(wall) {
                if let Some(due) = self.grid.due(now) {
                    self.last_tick_wall = Some(wall);
                    self.tick(due);
                    return;
                }
            }
        }
        if wall >= self.hk_next {
            self.housekeeping(wall);
            return;
        }
        match self.spaced(wall) {
            true => self.time.wait(self.grid.next(), self.hk_next),
            false => {
                let next = self
                    .last_tick_wall
                    .map_or(wall, |t| t + MIN_SIM_TICK_SPACING);
                self.time.wait(None, self.hk_next.min(next));
            }
        }
    }

    /// Whether a tick may run at `wall`: always on the wall clock, on sim time only
    /// [`MIN_SIM_TICK_SPACING`] after the last.
    fn spaced(&self, wall: i64) -> bool {
        !self.time.is_sim()
            || self
                .last_tick_wall
                .is_none_or(|t| wall - t >= MIN_SIM_TICK_SPACING)
    }

    /// Steps until `stop` is set or the watchdog finds the node deaf, then (external
    /// mode) commands a stop; returns the outbox and why the loop ended on its own, if it
    /// did (a panic or deafness; it still commands the stop).
    pub fn run(mut self, stop: &AtomicBool) -> (O, Option<Abnormal>) {
        let stepping = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            while !stop.load(Ordering::Acquire) && self.deaf.is_none() {
                self.step();
            }
        }));
        if stepping.is_err() {
            tracing::error!("the control loop panicked: stopping the node");
        }
        if self.control.settings.node.mode == Mode::External {
            // Leave the robot commanded to stand still; a deaf DDS may never take it, so
            // then only without waiting.
            let stop = Outgoing::Command(Float64MultiArray::stop(self.control.arm.dof()));
            match self.deaf {
                Some(_) => drop(self.out.send(stop)),
                None => self.out.send_blocking(stop),
            }
        }
        let abnormal = match (stepping.is_err(), self.deaf.take()) {
            (true, _) => Some(Abnormal::Panicked),
            (false, Some(why)) => Some(Abnormal::Deaf(why)),
            (false, None) => None,
        };
        (self.out, abnormal)
    }

    /// The watchdog's fault: zero velocity (external mode), the fault at ERROR, and the
    /// loop ends.
    fn stop_deaf(&mut self, why: String) {
        let c = &mut self.control;
        c.qdot.iter_mut().for_each(|v| *v = 0.0);
        if c.settings.node.mode == Mode::External {
            let stop = Float64MultiArray::stop(c.arm.dof());
            self.out.send(Outgoing::Command(stop));
        }
        tracing::error!(
            "{why}: zero velocity commanded, the node exits so that a supervisor can \
             restart it"
        );
        self.deaf = Some(why);
    }

    fn tick(&mut self, due: Due) {
        let wall = self.time.wall();
        let stamp = self.time.stamp(due.now);
        if due.restarted {
            self.clock_log.warn(
                "/clock",
                &"time went backwards (a simulator reset?): the loop restarts its grid",
            );
        }
        self.ticks += 1;
        self.missed += due.missed;
        self.stats.missed += due.missed;
        let elapsed = due.elapsed.map(|e| Duration::from_nanos(e.max(0) as u64));
        let c = &mut self.control;
        c.tick_elapsed(&self.shared, self.map.instant(wall), elapsed);
        if c.settings.node.mode == Mode::Sim {
            self.out.send(Outgoing::JointState(JointState {
                header: Header::new(stamp, ""),
                name: c.arm.joint_names.clone(),
                position: c.q.clone(),
                velocity: c.qdot.clone(),
                effort: Vec::new(),
            }));
        } else if self
            .out
            .send(Outgoing::Command(Float64MultiArray::joint_velocities(
                &c.qdot,
            )))
        {
            self.stop_unsent = false; // a newer command is on its way
        }
        if wall >= self.next_markers || self.marked_goal != Some(c.goal) {
            self.next_markers = wall + MARKER_PERIOD;
            self.marked_goal = Some(c.goal);
            let msg = self.markers.build(
                stamp,
                &self.base,
                &c.pose,
                c.goal,
                &c.obstacles,
                c.closest_points(),
            );
            self.out.send(Outgoing::Markers(msg));
        }
        if let Some(live) = self.live.as_ref().filter(|_| wall >= self.next_live) {
            self.next_live = wall + LIVE_PERIOD;
            if live.watched() {
                // A try_send: a full channel drops the frame (counted), never waits.
                live.send(LiveFrame::capture(stamp.to_nanos(), c));
            }
        }
        if let Some(status) = self.status.observe(wall, c.goal, &c.report) {
            // Logged when it changes, at the level `/diagnostics` gives it.
            log_status(status, &self.status.shown().message, &c.report);
        }
        if c.rate_changed {
            tracing::info!("loop rate now {} Hz", c.settings.node.rate_hz);
            self.grid.set_period(c.period_ns(), due.now);
        }
        self.diagnostics_if_due(wall, stamp);
        let step_time = self.control.step_time;
        let after = self.time.wall();
        self.stats.record(
            step_time,
            Duration::from_nanos((after - wall).max(0) as u64),
        );
        self.hk_next = wall + HOUSEKEEPING;
    }

    fn housekeeping(&mut self, wall: i64) {
        let b = self
            .control
            .between_ticks(&self.shared, self.map.instant(wall));
        if b.stopped {
            tracing::warn!(
                "joint state older than state_timeout: zero velocity commanded between ticks, \
                 until a fresh state comes"
            );
        }
        let halted = self.tick_time_halted(wall);
        if halted {
            tracing::warn!(
                "/clock has not advanced for state_timeout ({} s) of wall time: zero \
                 velocity commanded until it does",
                self.control.settings.node.state_timeout
            );
        }
        if b.stopped || halted || self.stop_unsent {
            let stop = Float64MultiArray::stop(self.control.arm.dof());
            self.stop_unsent = !self.out.send(Outgoing::Command(stop));
        }
        if let Some(now) = self.time.tick_now() {
            self.retime(now);
        }
        let stamp = self.time.stamp(self.time.tick_now().unwrap_or(0));
        self.diagnostics_if_due(wall, stamp);
        self.hk_next = wall + HOUSEKEEPING;
        let halt_at = self.tick_time_halt_at();
        for at in [b.stale_at.map(|at| self.map.mono(at)), halt_at] {
            if let Some(at) = at.filter(|at| *at > wall) {
                self.hk_next = self.hk_next.min(at);
            }
        }
    }

    /// External mode: when the tick time, unchanged since it was last seen, counts as
    /// stood still (`state_timeout` of wall time later). Only sim time can stand still.
    fn tick_time_halt_at(&self) -> Option<i64> {
        if self.control.settings.node.mode != Mode::External || !self.time.is_sim() {
            return None;
        }
        // Validated: 0.001..=1 s.
        let timeout = (self.control.settings.node.state_timeout * 1e9).round() as i64;
        self.tick_time_seen
            .map(|(_, since)| since.saturating_add(timeout))
    }

    /// Holds the arm if the tick time has stood still for `state_timeout` of wall time
    /// (a paused `/clock`: no tick would ever replace the last command); whether that
    /// changed anything.
    fn tick_time_halted(&mut self, wall: i64) -> bool {
        match self.tick_time_halt_at() {
            Some(at) if wall >= at => self.control.hold(),
            _ => false,
        }
    }

    /// Puts a pending `rate_hz` change on the grid: the next tick comes one new period
    /// after the last (at once if that has passed), not on the old period.
    fn retime(&mut self, now: i64) {
        if let Some(rate) = self.control.pending_rate(&self.shared) {
            let p = period_ns(rate);
            if p != self.grid.period() {
                self.grid.set_period(p, now);
            }
        }
    }

    fn diagnostics_if_due(&mut self, wall: i64, stamp: Time) {
        if wall < self.next_diag {
            return;
        }
        self.next_diag = wall + DIAG_PERIOD;
        let c = &self.control;
        let snap = Snapshot {
            controller: c.controller_name(),
            mode: match c.settings.node.mode {
                Mode::Sim => "sim",
                Mode::External => "external",
            },
            goal: c.goal,
            report: &c.report,
            eps: c.settings.pipeline.eps,
            rate_target_hz: c.settings.node.rate_hz,
            obstacles: c.obstacles.len(),
            rejected_inputs: c.rejected_inputs,
            hardware_id: &self.hardware_id,
        };
        self.stats.dropped = self.out.dropped();
        self.stats.publish_max = self.out.take_publish_max();
        self.stats.live = self.live.as_ref().map(|l| LiveCounts {
            dropped: l.dropped(),
            clients: l.stats.clients.load(Ordering::Relaxed),
        });
        let shown = self.status.shown();
        let msg = diagnostics::build_shown(stamp, &self.base, &snap, &self.stats, shown);
        self.out.send(Outgoing::Diagnostics(msg));
        self.stats = LoopStats::new();
    }
}

/// Logs a change of the reported status at its `/diagnostics` level (ERROR, WARN, INFO).
fn log_status(status: StatusCode, message: &str, report: &crate::StepReport) {
    let line = format!(
        "status: {message} (error {:.4} m, clearance {:.4} m)",
        report.goal_error, report.min_clearance
    );
    match status.level() {
        2 => tracing::error!("{line}"),
        1 => tracing::warn!("{line}"),
        _ => tracing::info!("{line}"),
    }
}

/// `ARM8R_SPIN_US`: busy-wait the last that many µs before each deadline (benchmarks).
fn spin_ns_from_env() -> i64 {
    std::env::var("ARM8R_SPIN_US")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v > 0.0)
        .map_or(0, |us| (us.min(1e6) * 1e3) as i64)
}

/// Notifies its waiters when dropped: whenever the control thread ends.
struct ExitGuard(Arc<tokio::sync::Notify>);

impl Drop for ExitGuard {
    fn drop(&mut self) {
        self.0.notify_one();
    }
}

/// The running control thread.
pub struct RunnerHandle {
    stop: Arc<AtomicBool>,
    exited: Arc<tokio::sync::Notify>,
    thread: std::thread::JoinHandle<(PublishQueue, Option<Abnormal>)>,
}

/// How the control thread ended.
pub struct Stopped {
    /// The publishing queue, the last command handed over (`None` only if even the
    /// shutdown panicked).
    pub queue: Option<PublishQueue>,
    /// Why the loop ended on its own, if it did.
    pub abnormal: Option<Abnormal>,
}

impl RunnerHandle {
    /// Resolves when the control thread has ended (it only does on its own by a panic or
    /// the liveness watchdog).
    pub async fn exited(&self) {
        self.exited.notified().await
    }

    /// Stops the thread (within one [`HOUSEKEEPING`] period) and says how it ended.
    pub fn stop(self) -> Stopped {
        self.stop.store(true, Ordering::Release);
        self.thread.thread().unpark();
        match self.thread.join() {
            Ok((queue, abnormal)) => Stopped {
                queue: Some(queue),
                abnormal,
            },
            Err(_) => Stopped {
                queue: None,
                abnormal: Some(Abnormal::Panicked),
            },
        }
    }
}

/// What the control thread is wired to besides its loop: the node's names and the other
/// threads it watches or feeds.
pub struct LoopLinks {
    /// The markers' frame.
    pub base: String,
    /// The diagnostics' hardware_id ([`super::diagnostics::hardware_id`]).
    pub hardware_id: String,
    /// The DDS side's heartbeat the loop watches (`liveness.rs`).
    pub heartbeat: Arc<Heartbeat>,
    /// The live view's sender, if it is on.
    pub live: Option<LiveSender>,
}

/// Starts the control thread: real-time scheduling as `realtime.*` asks (a warning if
/// refused), then the loop on `source`, publishing through `queue`, wired as `links` says.
pub fn spawn(
    control: ControlLoop,
    shared: Arc<Mutex<Shared>>,
    queue: PublishQueue,
    source: TimeSource,
    links: LoopLinks,
) -> std::io::Result<RunnerHandle> {
    let LoopLinks {
        base,
        hardware_id,
        heartbeat,
        live,
    } = links;
    let stop = Arc::new(AtomicBool::new(false));
    let exited = Arc::new(tokio::sync::Notify::new());
    let (s, guard) = (stop.clone(), ExitGuard(exited.clone()));
    let thread = std::thread::Builder::new()
        .name("arm8r-control".into())
        .spawn(move || {
            let _guard = guard;
            let node = &control.settings.node;
            let rt = realtime::apply(node.realtime_priority, node.lock_memory);
            rt.warnings.iter().for_each(|w| tracing::warn!("{w}"));
            if rt.priority > 0 {
                tracing::info!("control thread on SCHED_FIFO, priority {}", rt.priority);
            }
            if rt.memory_locked {
                tracing::info!("memory locked (mlockall)");
            }
            if let TimeSource::Sim(c) = &source {
                c.register_waiter();
                tracing::info!("use_sim_time: ticking on /clock (no tick before the first)");
            }
            let time = RealTime::new(source, spin_ns_from_env());
            Runner::new(control, shared, time, queue, InstantMap::now(), base)
                .with_hardware_id(hardware_id)
                .with_watchdog(heartbeat)
                .with_live(live)
                .run(&s)
        })?;
    Ok(RunnerHandle {
        stop,
        exited,
        thread,
    })
}

#[cfg(test)]
mod tests;
