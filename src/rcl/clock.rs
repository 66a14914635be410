//! The loop's clocks: the monotonic clock it sleeps on (absolute deadlines with
//! `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`, so a late wake-up never shifts the
//! next one), and the time it ticks on and stamps with: the wall clock, or with
//! `use_sim_time` the simulator's `/clock` (rosgraph_msgs/Clock), as a ROS 2 controller
//! under Gazebo or MuJoCo runs.
//!
//! All times here are `i64` nanoseconds: monotonic ones since boot (the clock Rust's
//! `Instant` reads on Linux), sim ones since the epoch as `/clock` carries them.

use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::Thread;
use std::time::{Duration, Instant, SystemTime};

use futures::{pin_mut, StreamExt};
use ros2_client::qos::{History, QosProfile};
use ros2_client::{MessageTypeName, Name, Node};
use serde::Deserialize;
use tokio::task::JoinHandle;

use crate::error::Error;
use ros2_client::builtin_interfaces::Time;

/// Now on `CLOCK_MONOTONIC` [ns].
pub fn monotonic_ns() -> i64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec to write; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut t) };
    t.tv_sec * 1_000_000_000 + t.tv_nsec
}

/// Sleeps until `CLOCK_MONOTONIC` reads `deadline` [ns] (at once if it has passed). With
/// `spin_ns > 0` it sleeps until `spin_ns` before and busy-waits the rest, which trades a
/// core's time for the kernel's wake-up latency (docs/node-timing.md measures whether it
/// pays).
pub fn sleep_until(deadline: i64, spin_ns: i64) {
    let wake = deadline - spin_ns.max(0);
    let t = libc::timespec {
        tv_sec: wake / 1_000_000_000,
        tv_nsec: wake % 1_000_000_000,
    };
    if wake > 0 {
        // EINTR (a signal handler ran) leaves time to sleep: sleep again to the same
        // absolute deadline, which is what TIMER_ABSTIME makes exact.
        // SAFETY: `t` is a valid timespec; no remainder is asked for with TIMER_ABSTIME.
        while unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &t,
                std::ptr::null_mut(),
            )
        } == libc::EINTR
        {}
    }
    while spin_ns > 0 && monotonic_ns() < deadline {
        std::hint::spin_loop();
    }
}

/// Maps monotonic nanoseconds to `Instant`s (the inputs' arrival times are `Instant`s).
/// Both read CLOCK_MONOTONIC on Linux, so one pair taken together fixes the offset.
#[derive(Debug, Clone, Copy)]
pub struct InstantMap {
    instant: Instant,
    mono: i64,
}

impl InstantMap {
    /// The map of this moment.
    pub fn now() -> Self {
        Self {
            instant: Instant::now(),
            mono: monotonic_ns(),
        }
    }

    /// An explicit pair (tests drive the loop on a fake clock with it).
    pub fn new(instant: Instant, mono: i64) -> Self {
        Self { instant, mono }
    }

    /// The `Instant` of monotonic time `mono`.
    pub fn instant(&self, mono: i64) -> Instant {
        let d = mono - self.mono;
        if d >= 0 {
            self.instant + Duration::from_nanos(d as u64)
        } else {
            self.instant
                .checked_sub(Duration::from_nanos(d.unsigned_abs()))
                .unwrap_or(self.instant)
        }
    }

    /// The monotonic time of `at`.
    pub fn mono(&self, at: Instant) -> i64 {
        match at.checked_duration_since(self.instant) {
            Some(d) => self.mono.saturating_add(d.as_nanos() as i64),
            None => self
                .mono
                .saturating_sub(self.instant.duration_since(at).as_nanos() as i64),
        }
    }
}

/// Sim time as `/clock` last gave it: written by the subscription task, read by the loop
/// thread without a lock, and the loop woken (unparked) at each new value.
#[derive(Debug)]
pub struct SimClock {
    /// Latest sim time [ns since the epoch]; [`SimClock::NONE`] before the first message.
    latest: AtomicI64,
    waiter: Mutex<Option<Thread>>,
}

impl SimClock {
    const NONE: i64 = i64::MIN;

    /// A clock that has not heard `/clock` yet.
    pub fn new() -> Self {
        Self {
            latest: AtomicI64::new(Self::NONE),
            waiter: Mutex::new(None),
        }
    }

    /// The latest sim time, if any `/clock` came.
    pub fn now(&self) -> Option<i64> {
        let t = self.latest.load(Ordering::Acquire);
        (t != Self::NONE).then_some(t)
    }

    /// Takes a `/clock` value and wakes the loop.
    pub fn set(&self, t: Time) {
        self.latest
            .store(t.to_nanos().max(Self::NONE + 1), Ordering::Release);
        if let Some(thread) = self.waiter.lock().expect("sim clock waiter").as_ref() {
            thread.unpark();
        }
    }

    /// Makes the calling thread the one [`SimClock::set`] wakes.
    pub fn register_waiter(&self) {
        *self.waiter.lock().expect("sim clock waiter") = Some(std::thread::current());
    }
}

impl Default for SimClock {
    fn default() -> Self {
        Self::new()
    }
}

/// The stamp of wall-clock time `at` (ROS time without a simulated clock); the epoch for a
/// time out of range (more than ~292 years from 1970).
pub fn stamp(at: SystemTime) -> Time {
    Time::try_from(at).unwrap_or(Time::ZERO)
}

/// What the loop ticks on and stamps with.
#[derive(Debug, Clone)]
pub enum TimeSource {
    /// The monotonic clock for ticks, the wall clock (CLOCK_REALTIME) for stamps.
    Wall,
    /// `/clock` for both.
    Sim(Arc<SimClock>),
}

impl TimeSource {
    /// The stamp of a tick at tick time `t`: sim time itself, or the wall clock now (the
    /// tick runs right at its wake-up).
    pub fn stamp(&self, t: i64) -> Time {
        match self {
            TimeSource::Wall => stamp(SystemTime::now()),
            TimeSource::Sim(_) => Time::from_nanos(t),
        }
    }
}

/// rosgraph_msgs/msg/Clock.
#[derive(Debug, Clone, Copy, Deserialize)]
struct ClockMsg {
    clock: Time,
}

/// Best effort, as rclcpp's `ClockQoS` subscribes (it also hears reliable publishers).
const CLOCK_QOS: QosProfile =
    QosProfile::subscription_default().history(History::KeepLast { depth: 10 });

/// Subscribes `/clock` (global, as rcl's time source does) into `clock`.
pub fn subscribe_clock(node: &mut Node, clock: Arc<SimClock>) -> Result<JoinHandle<()>, Error> {
    let rt = |e| Error::runtime_caused("/clock", e);
    let name = Name::new("/", "clock").map_err(|e| Error::config("topic", format!("{e:?}")))?;
    let topic = node
        .create_topic(
            &name,
            MessageTypeName::new("rosgraph_msgs", "Clock"),
            &CLOCK_QOS,
        )
        .map_err(rt)?;
    let sub = node
        .create_subscription::<ClockMsg>(&topic, Some(CLOCK_QOS))
        .map_err(rt)?;
    Ok(tokio::spawn(async move {
        let stream = sub.async_stream();
        pin_mut!(stream);
        while let Some(item) = stream.next().await {
            match item {
                Ok((m, _)) => clock.set(m.clock),
                Err(e) => tracing::warn!("/clock: cannot decode message: {e:?}"),
            }
        }
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sleeping_to_an_absolute_deadline_never_returns_early() {
        for spin in [0, 50_000] {
            let deadline = monotonic_ns() + 2_000_000;
            sleep_until(deadline, spin);
            assert!(monotonic_ns() >= deadline, "spin {spin}");
        }
        // A deadline in the past returns at once (no catch-up sleep).
        let t0 = monotonic_ns();
        sleep_until(t0 - 1_000_000_000, 0);
        assert!(monotonic_ns() - t0 < 500_000_000);
    }

    #[test]
    fn instants_and_monotonic_nanoseconds_map_both_ways() {
        let m = InstantMap::now();
        let later = m.mono + 1_500_000;
        assert_eq!(m.mono(m.instant(later)), later);
        assert_eq!(
            m.instant(later) - m.instant(m.mono),
            Duration::from_micros(1500)
        );
        // Instant::now() reads the same clock as monotonic_ns().
        let (a, b) = (monotonic_ns(), m.mono(Instant::now()));
        assert!((b - a).abs() < 50_000_000, "{a} vs {b}");
    }

    #[test]
    fn sim_time_is_none_until_the_first_clock_and_then_the_latest() {
        let c = SimClock::new();
        assert_eq!(c.now(), None);
        c.set(Time::from_nanos(0));
        assert_eq!(c.now(), Some(0));
        c.set(Time::from_nanos(12_345_000_000));
        assert_eq!(c.now(), Some(12_345_000_000));
        let src = TimeSource::Sim(Arc::new(c));
        assert_eq!(src.stamp(7_000_000_001).to_nanos(), 7_000_000_001);
    }
}
