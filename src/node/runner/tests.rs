//! The runner on fake clocks: every wake-up, stall and `/clock` message is scripted, so
//! the deadline logic, the bounded step, the stale timer and sim time are tested exactly
//! (timing on the real clock is the benchmark's business, never a test's).

use std::cell::RefCell;
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use crate::rcl::param_services::ParamBackend;
// The parameter value type under its former name (keeps this file's diff to one line).
use crate::node::params::NodeParams;
use crate::ParamValue as RosValue;

use super::*;
use crate::rcl::clock::InstantMap;
use crate::{ArmModel, ParamValue, Params};

const MS: i64 = 1_000_000;

/// The node's default scenario with `changes` on top.
fn params(changes: &[(&str, ParamValue)]) -> Params {
    let mut p = Params::node_default();
    let changes = changes.iter().map(|(k, v)| (k.to_string(), v.clone()));
    p.set_many(changes).unwrap();
    p
}

/// A fast far goal: the controller (tprr, whose task speed is a parameter) asks for more
/// than the joints may do, so the velocity limits are what moves the arm (the motion
/// limits off: from the first tick on).
fn saturating(rate_hz: f64) -> Params {
    let mut p = params(&[
        ("controller", ParamValue::String("tprr".into())),
        ("rate_hz", ParamValue::Double(rate_hz)),
        ("goal", ParamValue::DoubleArray(vec![-3.0, 3.0])),
        ("obstacles", ParamValue::DoubleArray(vec![])),
        ("tprr.vmax", ParamValue::Double(10.0)),
        ("tprr.vmin", ParamValue::Double(10.0)),
        ("acceleration_limit", ParamValue::Double(0.0)),
        ("max_link_speed", ParamValue::Double(0.0)),
    ]);
    let flags = (1..=8).map(|j| {
        let key = format!("joint_limits.joint{j}.has_acceleration_limits");
        (key, ParamValue::Bool(false))
    });
    p.set_many(flags).unwrap();
    p
}

/// Wall time that only moves when the runner waits; a wake-up that falls in a stall
/// `(start, length)` happens at the stall's end. With `clock`, ticks are on sim time: the
/// scripted `/clock` messages `(wall arrival, sim time)`, and a wait also ends at the next.
struct FakeTime {
    t: Arc<AtomicI64>,
    stalls: Vec<(i64, i64)>,
    clock: Option<Vec<(i64, i64)>>,
    /// A wait from this time on panics (a bug anywhere in the loop).
    panic_at: Option<i64>,
}

impl FakeTime {
    fn wall_ticks(t: &Arc<AtomicI64>) -> Self {
        Self {
            t: t.clone(),
            stalls: Vec::new(),
            clock: None,
            panic_at: None,
        }
    }
}

impl Timebase for FakeTime {
    fn wall(&self) -> i64 {
        self.t.load(Ordering::Relaxed)
    }

    fn tick_now(&self) -> Option<i64> {
        let t = self.wall();
        match &self.clock {
            None => Some(t),
            Some(msgs) => msgs
                .iter()
                .take_while(|(at, _)| *at <= t)
                .last()
                .map(|m| m.1),
        }
    }

    fn stamp(&self, t: i64) -> Time {
        Time::from_nanos(t)
    }

    fn is_sim(&self) -> bool {
        self.clock.is_some()
    }

    fn wait(&mut self, tick_deadline: Option<i64>, wall_deadline: i64) {
        let now = self.wall();
        assert!(self.panic_at.is_none_or(|at| now < at), "scripted panic");
        let mut target = wall_deadline;
        match &self.clock {
            None => target = target.min(tick_deadline.unwrap_or(i64::MAX)),
            Some(msgs) => {
                if let Some((at, _)) = msgs.iter().find(|(at, _)| *at > now) {
                    target = target.min(*at);
                }
            }
        }
        let mut t = target.max(now);
        for (start, len) in &self.stalls {
            if t >= *start && t < start + len {
                t = start + len;
            }
        }
        self.t.store(t, Ordering::Relaxed);
    }
}

/// Everything the runner hands over, with the fake wall time it was handed over at.
struct Recorder {
    t: Arc<AtomicI64>,
    msgs: RefCell<Vec<(i64, Outgoing)>>,
}

impl Outbox for Recorder {
    fn send(&self, msg: Outgoing) -> bool {
        self.msgs
            .borrow_mut()
            .push((self.t.load(Ordering::Relaxed), msg));
        true
    }
    fn send_blocking(&self, msg: Outgoing) {
        self.send(msg);
    }
    fn dropped(&self) -> u64 {
        0
    }
    fn take_publish_max(&self) -> Duration {
        Duration::ZERO
    }
}

struct Rig {
    arm: Arc<ArmModel>,
    shared: Arc<Mutex<Shared>>,
    runner: Runner<FakeTime, Recorder>,
    t: Arc<AtomicI64>,
    map: InstantMap,
}

impl Rig {
    fn new(p: Params, time: impl FnOnce(&Arc<AtomicI64>) -> FakeTime) -> Self {
        let arm = ArmModel::default_arm();
        let shared = Arc::new(Mutex::new(Shared::new(p.clone())));
        let control = ControlLoop::new(arm.clone(), &p).unwrap();
        let t = Arc::new(AtomicI64::new(0));
        let map = InstantMap::new(Instant::now(), 0);
        let out = Recorder {
            t: t.clone(),
            msgs: RefCell::new(Vec::new()),
        };
        let runner = Runner::new(control, shared.clone(), time(&t), out, map, "world".into());
        Self {
            arm: Arc::new(arm),
            shared,
            runner,
            t,
            map,
        }
    }

    fn wall(&self) -> i64 {
        self.t.load(Ordering::Relaxed)
    }

    /// Runs the loop until the fake wall clock reaches `until` [ns].
    fn run_until(&mut self, until: i64) {
        while self.wall() < until {
            self.runner.step();
        }
    }

    /// A parameter set as the parameter services make it (checked as a whole, applied).
    fn set(&self, name: &str, value: RosValue) {
        NodeParams::new(self.arm.clone(), self.shared.clone())
            .set_atomically(&[(name.to_string(), value)])
            .unwrap();
    }

    /// The JointStates so far: (stamp [ns], positions).
    fn states(&self) -> Vec<(i64, Vec<f64>)> {
        let msgs = self.runner.outbox().msgs.borrow();
        msgs.iter()
            .filter_map(|(_, m)| match m {
                Outgoing::JointState(js) => Some((js.header.stamp.to_nanos(), js.position.clone())),
                _ => None,
            })
            .collect()
    }

    /// The velocity commands so far: (wall time handed over, velocities).
    fn commands(&self) -> Vec<(i64, Vec<f64>)> {
        let msgs = self.runner.outbox().msgs.borrow();
        msgs.iter()
            .filter_map(|(t, m)| match m {
                Outgoing::Command(c) => Some((*t, c.data.clone())),
                _ => None,
            })
            .collect()
    }

    fn diagnostics_times(&self) -> Vec<i64> {
        let msgs = self.runner.outbox().msgs.borrow();
        msgs.iter()
            .filter(|(_, m)| matches!(m, Outgoing::Diagnostics(_)))
            .map(|(t, _)| *t)
            .collect()
    }
}

#[test]
fn the_grid_counts_missed_deadlines_keeps_its_points_and_never_bursts() {
    let mut g = Grid::new(10);
    assert_eq!(g.next(), None);
    let first = g.due(1000).unwrap();
    assert_eq!((first.point, first.elapsed, first.missed), (1000, None, 0));
    // On time or a little late: the grid point is served, nothing missed.
    assert_eq!(g.due(1009), None);
    let on = g.due(1013).unwrap();
    assert_eq!((on.point, on.missed, on.elapsed), (1010, 0, Some(13)));
    assert_eq!(g.next(), Some(1020));
    // 57 late: five grid points passed unserved (1020..1060), the tick serves 1070 and
    // the next deadline is 1080, not a burst of the five.
    let late = g.due(1077).unwrap();
    assert_eq!((late.point, late.missed), (1070, 5));
    assert_eq!(g.due(1077), None);
    assert_eq!(g.due(1079), None);
    assert_eq!(g.due(1080).unwrap().point, 1080);
    // Exactly on the deadline counts as due, and the grid never drifts.
    for k in 1..100 {
        assert_eq!(g.due(1080 + 10 * k).unwrap().point, 1080 + 10 * k);
    }
}

#[test]
fn time_going_back_restarts_the_grid_and_a_new_period_starts_from_the_last_tick() {
    let mut g = Grid::new(10);
    g.due(500);
    g.due(510);
    let back = g.due(200).unwrap();
    assert!(back.restarted);
    assert_eq!((back.point, back.elapsed, back.missed), (200, None, 0));
    assert_eq!(g.next(), Some(210));
    // Longer period: the next tick one new period after the last grid point.
    g.set_period(100, 205);
    assert_eq!(g.next(), Some(300));
    assert_eq!(g.due(299), None);
    assert_eq!(g.due(300).unwrap().missed, 0);
    // Much shorter, long after the last tick: at once, nothing counted as missed.
    g.set_period(1, 350);
    assert_eq!(g.next(), Some(350));
    assert_eq!(g.due(350).unwrap().missed, 0);
    assert_eq!(g.next(), Some(351));
}

#[test]
fn a_stall_is_counted_never_caught_up_and_never_beats_the_velocity_limit() {
    // 1 kHz, the whole process stalled for 50.5 ms at t = 100 ms.
    let mut rig = Rig::new(saturating(1000.0), |t| FakeTime {
        stalls: vec![(100 * MS, 50 * MS + MS / 2)],
        ..FakeTime::wall_ticks(t)
    });
    rig.run_until(300 * MS);
    let states = rig.states();
    let vmax: Vec<f64> = rig.arm.velocity_limits().collect();
    let mut fastest = 0.0f64;
    for w in states.windows(2) {
        let ((t0, q0), (t1, q1)) = (&w[0], &w[1]);
        let dt = (t1 - t0) as f64 * 1e-9;
        assert!(dt > 0.0, "two ticks at one time: a burst at {t1}");
        for i in 0..q0.len() {
            let speed = (q1[i] - q0[i]).abs() / dt;
            assert!(
                speed <= vmax[i] * (1.0 + 1e-9),
                "joint {i} at {speed} rad/s over {t0}..{t1} (limit {})",
                vmax[i]
            );
            assert!((q1[i] - q0[i]).abs() <= vmax[i] * MAX_STEP_S + 1e-12);
            fastest = fastest.max(speed / vmax[i]);
        }
    }
    assert!(
        fastest > 0.99,
        "the test needs an arm at its limits: {fastest}"
    );
    // No tick inside the stall; the first after it at its end, then back on the grid.
    let stamps: Vec<i64> = states.iter().map(|s| s.0).collect();
    assert!(!stamps
        .iter()
        .any(|t| *t > 100 * MS && *t < 150 * MS + MS / 2));
    let i = stamps.iter().position(|t| *t >= 150 * MS).unwrap();
    assert_eq!(stamps[i], 150 * MS + MS / 2);
    assert_eq!(stamps[i + 1], 151 * MS);
    assert!(stamps[i + 1..].iter().all(|t| t % MS == 0));
    // Grid points 100..=149 ms (the stall began on one) were given up, and counted:
    // of the 300 grid points in 0..300 ms, 250 ticked.
    assert_eq!(rig.runner.missed, 50);
    assert_eq!(rig.runner.ticks as usize, stamps.len());
    assert_eq!(stamps.len(), 300 - 50);
    // Over the stall the arm moved at most one bounded step (2 ms at 1 kHz).
    let (a, b) = (&states[i - 1].1, &states[i].1);
    for j in 0..a.len() {
        assert!((b[j] - a[j]).abs() <= vmax[j] * 0.002 + 1e-12, "joint {j}");
    }
}

const MAX_STEP_S: f64 = 0.1;

#[test]
fn a_slow_rate_moves_the_arm_one_bounded_step_per_tick() {
    assert_eq!(crate::node::control::MAX_STEP.as_secs_f64(), MAX_STEP_S);
    // The slowest rate the node takes (1 Hz): each tick integrates MAX_STEP, not 1 s.
    let mut rig = Rig::new(saturating(1.0), FakeTime::wall_ticks);
    rig.run_until(3_500 * MS);
    let states = rig.states();
    assert_eq!(states.len(), 4, "ticks at 0, 1, 2, 3 s");
    let vmax: Vec<f64> = rig.arm.velocity_limits().collect();
    let q0 = rig.runner.control().settings.initial_positions.clone();
    let mut prev = q0;
    for (_, q) in &states {
        let worst = (0..q.len())
            .map(|i| (q[i] - prev[i]).abs() / (vmax[i] * MAX_STEP_S))
            .fold(0.0, f64::max);
        assert!(
            worst <= 1.0 + 1e-9,
            "moved {worst} bounded steps in one tick"
        );
        assert!(worst > 0.99, "the arm runs at its limit: {worst}");
        prev = q.clone();
    }
}

/// The goal shown by the markers handed over so far: (wall time, goal).
fn marked_goals(rig: &Rig) -> Vec<(i64, (f64, f64))> {
    let msgs = rig.runner.outbox().msgs.borrow();
    msgs.iter()
        .filter_map(|(t, m)| match m {
            Outgoing::Markers(a) => a
                .markers
                .iter()
                .find(|m| m.ns == "goal")
                .map(|g| (*t, (g.pose.position.x, g.pose.position.y))),
            _ => None,
        })
        .collect()
}

#[test]
fn a_new_goal_is_marked_at_the_next_tick_and_otherwise_every_marker_period() {
    let mut rig = Rig::new(
        params(&[("rate_hz", ParamValue::Double(100.0))]),
        FakeTime::wall_ticks,
    );
    rig.run_until(205 * MS);
    let steady = marked_goals(&rig);
    for w in steady.windows(2) {
        assert_eq!(w[1].0 - w[0].0, MARKER_PERIOD, "{steady:?}");
    }
    // Set between two marker periods: shown at the next 10 ms tick, not up to 40 ms later.
    rig.set("goal", RosValue::DoubleArray(vec![1.5, 2.5]));
    let set_at = rig.wall();
    rig.run_until(400 * MS);
    let after: Vec<_> = marked_goals(&rig)
        .into_iter()
        .filter(|(t, _)| *t >= set_at)
        .collect();
    assert_eq!(after[0].1, (1.5, 2.5), "{after:?}");
    assert!(after[0].0 - set_at <= 10 * MS, "{after:?} set at {set_at}");
    // Then the period again, from the goal's marker on.
    for w in after.windows(2) {
        assert_eq!(w[1].0 - w[0].0, MARKER_PERIOD, "{after:?}");
    }
}

#[test]
fn a_rate_change_takes_effect_at_the_next_tick() {
    let mut rig = Rig::new(saturating(1.0), FakeTime::wall_ticks);
    rig.run_until(500 * MS);
    assert_eq!(rig.states().len(), 1, "one tick at 0, the next due at 1 s");
    rig.set("rate_hz", RosValue::Double(100.0));
    let set_at = rig.wall();
    rig.run_until(900 * MS);
    let after: Vec<i64> = rig.states()[1..].iter().map(|s| s.0).collect();
    assert!(
        after[0] - set_at <= HOUSEKEEPING,
        "first tick {} ms after the set",
        (after[0] - set_at) / MS
    );
    for w in after.windows(2) {
        assert_eq!(w[1] - w[0], 10 * MS);
    }
    assert_eq!(rig.runner.missed, 0, "a faster rate misses nothing");
    assert_eq!(rig.runner.control().settings.node.rate_hz, 100.0);
    // And back down: the tick after the change is one new period after the last.
    rig.set("rate_hz", RosValue::Double(2.0));
    let last = rig.states().last().unwrap().0;
    rig.run_until(2_500 * MS);
    let slow: Vec<i64> = rig
        .states()
        .iter()
        .map(|s| s.0)
        .filter(|t| *t > last)
        .collect();
    assert_eq!(slow[0] - last, 500 * MS, "{slow:?}");
    assert_eq!(slow[1] - slow[0], 500 * MS);
}

#[test]
fn the_stale_stop_fires_within_state_timeout_at_any_rate() {
    for rate in [1.0, 2.0, 100.0] {
        let p = params(&[
            ("mode", ParamValue::String("external".into())),
            ("state_timeout", ParamValue::Double(0.3)),
            ("rate_hz", ParamValue::Double(rate)),
            ("obstacles", ParamValue::DoubleArray(vec![])),
        ]);
        let mut rig = Rig::new(p, FakeTime::wall_ticks);
        // A fresh state just before the first tick: the first command moves the arm.
        let q = rig.runner.control().settings.initial_positions.clone();
        rig.shared.lock().unwrap().joint_state = Some((q, rig.map.instant(0)));
        rig.runner.step();
        let first = rig.commands();
        assert_eq!(first.len(), 1);
        assert!(
            first[0].1.iter().any(|v| *v != 0.0),
            "rate {rate}: {first:?}"
        );
        // No further state: the zero command comes at 0.3 s, not at the next tick.
        rig.run_until(3_001 * MS);
        let cmds = rig.commands();
        let stop = cmds
            .iter()
            .find(|(_, v)| v.iter().all(|x| *x == 0.0))
            .unwrap_or_else(|| panic!("rate {rate}: no stop in {cmds:?}"));
        assert!(
            stop.0 >= 300 * MS && stop.0 <= 300 * MS + 10 * MS.min(period_ns(rate)),
            "rate {rate}: stopped at {} ms",
            stop.0 / MS
        );
        // Every command after it is a stop too, and the diagnostics kept their 1 s pace.
        assert!(cmds
            .iter()
            .filter(|(t, _)| *t >= stop.0)
            .all(|(_, v)| v.iter().all(|x| *x == 0.0)));
        assert_eq!(rig.runner.control().report.status, StatusCode::StaleState);
        let diag = rig.diagnostics_times();
        assert_eq!(
            diag,
            vec![1_000 * MS, 2_000 * MS, 3_000 * MS],
            "rate {rate}"
        );
    }
}

#[test]
fn on_sim_time_the_loop_ticks_on_clock_and_stamps_with_it() {
    // /clock every 5 ms of wall time from 50 ms on, sim time 1 ms further each (a
    // simulator at a fifth of real time), starting at sim 100 s; the loop at 100 Hz.
    let t0 = 100_000 * MS;
    let clock: Vec<(i64, i64)> = (0..400)
        .map(|k| (50 * MS + 5 * MS * k, t0 + MS * k))
        .collect();
    let mut rig = Rig::new(saturating(100.0), |t| FakeTime {
        clock: Some(clock.clone()),
        ..FakeTime::wall_ticks(t)
    });
    rig.run_until(49 * MS);
    assert!(rig.states().is_empty(), "a tick before the first /clock");
    rig.run_until(2_050 * MS); // /clock up to sim t0 + 399 ms
    let states = rig.states();
    let stamps: Vec<i64> = states.iter().map(|s| s.0).collect();
    // One tick per 10 ms of sim time (40 of them), each stamped with the /clock that
    // crossed the grid point: exactly the grid points here.
    assert_eq!(stamps.len(), 40, "{stamps:?}");
    for (k, s) in stamps.iter().enumerate() {
        assert_eq!(*s, t0 + 10 * MS * k as i64);
    }
    assert_eq!(rig.runner.missed, 0);
    // The integration step is the sim time elapsed: the arm moves at its limit in sim time.
    let vmax: Vec<f64> = rig.arm.velocity_limits().collect();
    let worst = states
        .windows(2)
        .flat_map(|w| (0..vmax.len()).map(move |i| (w[1].1[i] - w[0].1[i]).abs()))
        .zip(vmax.iter().cycle())
        .map(|(d, v)| d / (v * 0.01))
        .fold(0.0, f64::max);
    assert!(worst <= 1.0 + 1e-9 && worst > 0.99, "{worst}");
}

#[test]
fn sim_time_coarser_than_the_period_ticks_once_per_clock_and_counts_the_rest() {
    // /clock jumps 25 ms of sim time at once; the loop at 100 Hz.
    let clock: Vec<(i64, i64)> = (0..20).map(|k| (10 * MS * k, 25 * MS * k)).collect();
    let mut rig = Rig::new(saturating(100.0), |t| FakeTime {
        clock: Some(clock.clone()),
        ..FakeTime::wall_ticks(t)
    });
    rig.run_until(195 * MS);
    let stamps: Vec<i64> = rig.states().iter().map(|s| s.0).collect();
    assert_eq!(stamps.len(), 20, "one tick per /clock: {stamps:?}");
    assert!(stamps.iter().zip(&clock).all(|(s, c)| *s == c.1));
    // Every grid point of sim 0..=475 ms is either served or counted missed.
    assert_eq!(rig.runner.ticks + rig.runner.missed, 48);
}

#[test]
fn a_panicking_loop_still_leaves_the_robot_commanded_to_stop() {
    let p = params(&[
        ("mode", ParamValue::String("external".into())),
        ("state_timeout", ParamValue::Double(1.0)),
    ]);
    let rig = Rig::new(p, |t| FakeTime {
        panic_at: Some(50 * MS),
        ..FakeTime::wall_ticks(t)
    });
    let q = rig.runner.control().settings.initial_positions.clone();
    rig.shared.lock().unwrap().joint_state = Some((q, rig.map.instant(0)));
    let stop = AtomicBool::new(false);
    let (out, ended) = rig.runner.run(&stop);
    assert_eq!(ended, Some(Abnormal::Panicked));
    let cmds: Vec<Vec<f64>> = out
        .msgs
        .into_inner()
        .into_iter()
        .filter_map(|(_, m)| match m {
            Outgoing::Command(c) => Some(c.data),
            _ => None,
        })
        .collect();
    assert!(
        cmds.len() > 2 && cmds[0].iter().any(|v| *v != 0.0),
        "{cmds:?}"
    );
    let last = cmds.last().unwrap();
    assert!(
        last.len() == 8 && last.iter().all(|v| *v == 0.0),
        "{last:?}"
    );
}

#[test]
fn a_deaf_dds_stops_the_arm_and_ends_the_loop() {
    use crate::node::liveness::{Heartbeat, DEAF_AFTER};
    let p = params(&[
        ("mode", ParamValue::String("external".into())),
        ("state_timeout", ParamValue::Double(1.0)),
        ("rate_hz", ParamValue::Double(100.0)),
    ]);
    // The heartbeat is heard every 100 ms until 2 s, then never again; the arm's states
    // keep coming (the middleware died after taking them, say).
    let mut rig = Rig::new(p, FakeTime::wall_ticks);
    let heartbeat = Arc::new(Heartbeat::new());
    rig.runner = rig.runner.with_watchdog(heartbeat.clone());
    let q = rig.runner.control().settings.initial_positions.clone();
    let mut t = 0;
    while t < 4_000 * MS && rig.runner.deaf().is_none() {
        if t <= 2_000 * MS && t % (100 * MS) == 0 {
            heartbeat.heard_at(t);
        }
        rig.shared.lock().unwrap().joint_state = Some((q.clone(), rig.map.instant(t)));
        rig.runner.step();
        t = rig.wall();
    }
    let why = rig.runner.deaf().expect("deaf").to_string();
    assert!(why.contains("no heartbeat"), "{why}");
    let cmds = rig.commands();
    let moving = cmds.iter().filter(|(_, v)| v.iter().any(|x| *x != 0.0));
    assert!(moving.count() > 100, "the arm moved while DDS was alive");
    // The zero command comes DEAF_AFTER after the last beat (checks every step, the
    // steps at most 10 ms apart here), and nothing moves after it.
    let (at, last) = cmds.last().unwrap();
    assert!(last.iter().all(|x| *x == 0.0), "{last:?}");
    assert!(
        *at > 2_000 * MS + DEAF_AFTER && *at <= 2_000 * MS + DEAF_AFTER + 10 * MS,
        "zero at {} ms",
        at / MS
    );
    // run() ends at once and says why.
    let stop = AtomicBool::new(false);
    let (_, ended) = rig.runner.run(&stop);
    assert!(matches!(ended, Some(Abnormal::Deaf(w)) if w == why));
}

/// `saturating(100 Hz)` in external mode with `state_timeout` [s].
fn external_saturating(state_timeout: f64) -> Params {
    let mut p = saturating(100.0);
    let changes = [
        ("mode", ParamValue::String("external".into())),
        ("state_timeout", ParamValue::Double(state_timeout)),
    ];
    p.set_many(changes.iter().map(|(k, v)| (k.to_string(), v.clone())))
        .unwrap();
    p
}

/// Steps the loop until wall time `until` [ns], the arm reporting its start pose, fresh,
/// before every step.
fn feed_fresh_states(rig: &mut Rig, until: i64) {
    let q = rig.runner.control().settings.initial_positions.clone();
    let mut t = 0;
    while t < until {
        rig.shared.lock().unwrap().joint_state = Some((q.clone(), rig.map.instant(t)));
        rig.runner.step();
        t = rig.wall();
    }
}

#[test]
fn a_paused_clock_holds_the_arm_within_state_timeout_of_wall_time() {
    // External mode on sim time: /clock every 10 ms (sim at real time) until 1 s, then
    // paused; the arm's states keep coming, fresh, every 10 ms throughout.
    let p = external_saturating(0.2);
    let clock: Vec<(i64, i64)> = (0..=100).map(|k| (10 * MS * k, 10 * MS * k)).collect();
    let mut rig = Rig::new(p, |t| FakeTime {
        clock: Some(clock.clone()),
        ..FakeTime::wall_ticks(t)
    });
    feed_fresh_states(&mut rig, 3_000 * MS);
    let cmds = rig.commands();
    let moving = |v: &[f64]| v.iter().any(|x| *x != 0.0);
    assert!(
        cmds.iter()
            .filter(|(t, v)| *t <= 1_000 * MS && moving(v))
            .count()
            > 50
    );
    // The last /clock came at 1 s: the zero at 1.2 s, and nothing moves after it.
    let zero = cmds
        .iter()
        .find(|(t, v)| *t > 1_000 * MS && !moving(v))
        .expect("a zero command after the pause");
    assert!(
        zero.0 >= 1_200 * MS && zero.0 <= 1_201 * MS,
        "zero at {} ms",
        zero.0 / MS
    );
    assert!(cmds.iter().all(|(t, v)| *t < zero.0 || !moving(v)));
    assert_eq!(rig.runner.control().report.status, StatusCode::StaleState);
}

#[test]
fn wall_time_never_counts_as_a_paused_clock() {
    // The same stream on wall time: the loop commands motion throughout.
    let p = external_saturating(0.2);
    let mut rig = Rig::new(p, FakeTime::wall_ticks);
    feed_fresh_states(&mut rig, 2_000 * MS);
    let cmds = rig.commands();
    assert!(cmds.len() > 150);
    assert!(cmds.iter().all(|(_, v)| v.iter().any(|x| *x != 0.0)));
}

#[test]
fn a_clock_flood_never_ticks_the_loop_faster_than_a_kilohertz_of_wall_time() {
    // /clock every 0.1 ms of wall time, 10 ms of sim time each (a sim at 100x real time,
    // or a flood): at 100 Hz every message crosses a grid point.
    let clock: Vec<(i64, i64)> = (0..20_000).map(|k| (k * MS / 10, k * 10 * MS)).collect();
    let mut rig = Rig::new(saturating(100.0), |t| FakeTime {
        clock: Some(clock.clone()),
        ..FakeTime::wall_ticks(t)
    });
    rig.run_until(1_000 * MS);
    let states = rig.states();
    // At most one tick per wall millisecond (not 10,000 in this second); the grid points
    // passed meanwhile are counted missed.
    assert!(
        states.len() <= 1_001 && states.len() >= 900,
        "{}",
        states.len()
    );
    assert!(rig.runner.missed >= 8_000, "{}", rig.runner.missed);
    let stamps: Vec<i64> = states.iter().map(|s| s.0).collect();
    assert!(stamps.windows(2).all(|w| w[1] > w[0]));
}

#[test]
fn the_live_view_gets_a_frame_per_live_period_only_while_watched_and_drops_are_counted() {
    use crate::node::live::{LiveFrame, LiveSender, LIVE_PERIOD};
    let mut rig = Rig::new(saturating(1000.0), FakeTime::wall_ticks);
    let (live, rx) = LiveSender::channel();
    rig.runner = rig.runner.with_live(Some(live.clone()));
    rig.run_until(100 * MS);
    assert_eq!(rx.try_iter().count(), 0, "no client: no frame built");

    live.stats.clients.store(1, Ordering::Relaxed);
    rig.run_until(200 * MS);
    // Five frames are due in 100 ms; the channel holds four and nobody reads: one dropped.
    let frames: Vec<LiveFrame> = rx.try_iter().collect();
    let stamps: Vec<i64> = frames.iter().map(|f| f.stamp_ns).collect();
    assert_eq!(stamps, [100, 120, 140, 160].map(|ms| ms * MS));
    assert_eq!(frames[1].stamp_ns - frames[0].stamp_ns, LIVE_PERIOD);
    assert_eq!(live.dropped(), 1);
    // A frame is the tick's state: the JointState of the same stamp has its positions.
    let states = rig.states();
    for f in &frames {
        let (_, q) = states.iter().find(|(t, _)| *t == f.stamp_ns).unwrap();
        assert_eq!(q, &f.q);
    }

    rig.run_until(1_300 * MS);
    let msgs = rig.runner.outbox().msgs.borrow();
    let diag = msgs
        .iter()
        .rev()
        .find_map(|(_, m)| match m {
            Outgoing::Diagnostics(d) => Some(d),
            _ => None,
        })
        .unwrap();
    let kv = |k: &str| {
        let v = diag.status[0].values.iter().find(|v| v.key == k);
        v.map(|v| v.value.clone())
            .unwrap_or_else(|| panic!("no {k} in /diagnostics"))
    };
    assert_eq!(kv("foxglove_clients"), "1");
    let dropped: u64 = kv("foxglove_dropped").parse().unwrap();
    assert!(dropped > 1 && dropped <= live.dropped(), "{dropped}");
}
