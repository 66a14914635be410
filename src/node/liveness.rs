//! The DDS liveness watchdog: the node must never be alive but deaf.
//!
//! Two watchers, because there are two ways to go deaf:
//!
//! - **RustDDS's threads** (the participant's event loop, which receives every sample and
//!   hands it to the readers, and discovery): a watcher task on the tokio runtime reads
//!   `/proc/self/task` every [`BEAT_PERIOD`]. A thread that has ended (as both did on
//!   EINTR before vendored patch 4), or that has not been scheduled once for
//!   [`EVENT_LOOP_STUCK`] / [`DISCOVERY_STUCK`] (both wake at least every 2 s / 5 s on their
//!   own timers: a thread that does not is deadlocked or frozen), is a fault
//!   ([`ThreadWatch`]).
//! - **The tokio runtime** (every subscription and the parameter services run on it): the
//!   same task stamps a [`Heartbeat`] at each check; the control thread (not tokio) checks
//!   it at every step ([`Watchdog`]). No stamp for [`DEAF_AFTER`] is a fault.
//!
//! On a fault the runner commands zero velocity (external mode), logs the fault at ERROR
//! and ends, and the node exits non-zero (within [`EXIT_GRACE`] even if DDS no longer lets
//! it shut down in order), so a supervisor can restart it.
//!
//! A stopped process (SIGSTOP, Ctrl-Z, a debugger) is not deaf: when a watcher sees a gap
//! of more than [`STALL_GAP`] between its own checks, it was not running either, and the
//! others get a fresh deadline from then on.
//!
//! (A heartbeat through the participant itself, a publication of ours taken by our own
//! reader, was tried first: RustDDS 0.15 never delivered it to the same participant's
//! reader, so it cannot serve as a liveness signal without a fix there.)

use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::Mutex;
use std::time::Duration;

use crate::rcl::clock::monotonic_ns;

/// How often the watcher task checks RustDDS's threads and stamps the heartbeat.
pub const BEAT_PERIOD: Duration = Duration::from_millis(100);
/// No heartbeat for this long [ns] is a fault (ten checks missed in a row).
pub const DEAF_AFTER: i64 = 1_000_000_000;
/// The first heartbeat must come this long after start [ns] (the watcher task starts with
/// the node; the margin is for a loaded machine).
pub const FIRST_BEAT_GRACE: i64 = 5_000_000_000;
/// RustDDS's event loop wakes at least every 2 s (its idle cap, and its writers'
/// heartbeat timers far more often): not scheduled once in this long [ns], it is stuck.
pub const EVENT_LOOP_STUCK: i64 = 3_000_000_000;
/// Discovery wakes at least every 5 s (its idle cap): not scheduled once in this long
/// [ns], it is stuck.
pub const DISCOVERY_STUCK: i64 = 8_000_000_000;
/// A gap between two checks longer than this [ns] means the control thread itself did
/// not run (the process was stopped): the beats get a fresh [`DEAF_AFTER`].
pub const STALL_GAP: i64 = 250_000_000;
/// After a fault, the process exits within this even if the orderly shutdown hangs
/// (it goes through the DDS that just failed).
pub const EXIT_GRACE: Duration = Duration::from_millis(800);

/// The watcher task's heartbeat: written by the task, read by the control thread without
/// a lock (the fault, if any, behind a lock taken once).
#[derive(Debug)]
pub struct Heartbeat {
    /// Monotonic time of the last beat [ns]; [`Heartbeat::NONE`] before the first.
    heard: AtomicI64,
    /// What the watcher found wrong with RustDDS's threads (it then stops beating).
    fault: Mutex<Option<String>>,
}

impl Heartbeat {
    const NONE: i64 = i64::MIN;

    /// None heard yet.
    pub fn new() -> Self {
        Self {
            heard: AtomicI64::new(Self::NONE),
            fault: Mutex::new(None),
        }
    }

    /// The watcher found `why`: reported with the next missed beat.
    pub fn set_fault(&self, why: String) {
        *self.fault.lock().expect("heartbeat fault") = Some(why);
    }

    /// What the watcher found, if anything.
    pub fn fault(&self) -> Option<String> {
        self.fault.lock().expect("heartbeat fault").clone()
    }

    /// A beat now.
    pub fn heard_now(&self) {
        self.heard_at(monotonic_ns());
    }

    /// A beat was heard at monotonic time `t` [ns].
    pub fn heard_at(&self, t: i64) {
        self.heard.fetch_max(t, Ordering::AcqRel);
    }

    /// When the last beat was heard, if any.
    pub fn last(&self) -> Option<i64> {
        let t = self.heard.load(Ordering::Acquire);
        (t != Self::NONE).then_some(t)
    }
}

impl Default for Heartbeat {
    fn default() -> Self {
        Self::new()
    }
}

/// The control thread's side: decides from the heartbeat and its own check times.
#[derive(Debug, Clone)]
pub struct Watchdog {
    /// Since when the beats are given their time [ns]: start, or the end of a stall.
    armed: i64,
    /// The previous check [ns].
    last_check: i64,
}

impl Watchdog {
    /// A watchdog started at monotonic time `now`.
    pub fn new(now: i64) -> Self {
        Self {
            armed: now,
            last_check: now,
        }
    }

    /// The fault at `now`, given the last heartbeat, if the node is deaf.
    ///
    /// # Examples
    /// ```
    /// use arm8r::node::liveness::{Watchdog, DEAF_AFTER};
    /// let mut w = Watchdog::new(0);
    /// assert!(w.check(100_000_000, Some(50_000_000)).is_none());
    /// // Checked all along (every 100 ms), but no beat since 50 ms: quiet until DEAF_AFTER.
    /// let mut t = 100_000_000;
    /// while t + 100_000_000 <= 50_000_000 + DEAF_AFTER {
    ///     t += 100_000_000;
    ///     assert!(w.check(t, Some(50_000_000)).is_none());
    /// }
    /// assert!(w.check(t + 100_000_000, Some(50_000_000)).is_some());
    /// ```
    pub fn check(&mut self, now: i64, heard: Option<i64>) -> Option<String> {
        if now - self.last_check > STALL_GAP {
            // This thread was not running either: a stopped process, not a deaf one.
            self.armed = now;
        }
        self.last_check = now;
        match heard {
            None if now - self.armed > FIRST_BEAT_GRACE => Some(format!(
                "the node's runtime never ran its liveness watcher in {:.0} s",
                (now - self.armed) as f64 * 1e-9
            )),
            Some(t) if now - t.max(self.armed) > DEAF_AFTER => Some(format!(
                "the node's runtime (every subscription runs on it) gave no heartbeat for \
                 {:.1} s",
                (now - t.max(self.armed)) as f64 * 1e-9
            )),
            _ => None,
        }
    }
}

/// One of RustDDS's threads as `/proc/self/task` shows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ThreadSample {
    /// Context switches so far (voluntary + not): it grows whenever the thread runs.
    pub switches: u64,
    /// Stopped or traced (`T`/`t`: a debugger holds it).
    pub stopped: bool,
}

/// RustDDS's threads, found by name (Linux keeps 15 bytes of it).
const THREADS: [(&str, &str, i64); 2] = [
    ("RustDDS Partici", "event loop", EVENT_LOOP_STUCK),
    ("RustDDS discove", "discovery", DISCOVERY_STUCK),
];

/// Reads RustDDS's threads from `/proc/self/task`: per entry of [`THREADS`], `None` if
/// no such thread exists.
pub fn sample_threads() -> [Option<ThreadSample>; 2] {
    let mut out = [None, None];
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return out;
    };
    for task in dir.filter_map(|e| e.ok()) {
        let Ok(comm) = std::fs::read_to_string(task.path().join("comm")) else {
            continue;
        };
        let Some(k) = THREADS.iter().position(|t| comm.starts_with(t.0)) else {
            continue;
        };
        let Ok(status) = std::fs::read_to_string(task.path().join("status")) else {
            continue;
        };
        out[k] = Some(parse_status(&status));
    }
    out
}

/// A thread's sample from its `/proc/.../status` text.
fn parse_status(status: &str) -> ThreadSample {
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .map(|v| v.trim().to_string())
            .unwrap_or_default()
    };
    let count = |name: &str| field(name).parse::<u64>().unwrap_or(0);
    let state = field("State:");
    ThreadSample {
        switches: count("voluntary_ctxt_switches:") + count("nonvoluntary_ctxt_switches:"),
        stopped: state.starts_with('T') || state.starts_with('t'),
    }
}

/// Decides from successive samples of RustDDS's threads whether they still work: each
/// must exist and be scheduled at least once per its stuck time.
#[derive(Debug, Clone)]
pub struct ThreadWatch {
    /// Per thread: the switch count last seen and since when [ns] (None: not seen yet).
    last: [Option<(u64, i64)>; 2],
    last_check: i64,
}

impl ThreadWatch {
    /// A watch started at monotonic time `now`.
    pub fn new(now: i64) -> Self {
        Self {
            last: [None, None],
            last_check: now,
        }
    }

    /// The fault at `now`, given `threads` ([`sample_threads`]), if any.
    pub fn check(&mut self, now: i64, threads: [Option<ThreadSample>; 2]) -> Option<String> {
        let stalled = now - self.last_check > STALL_GAP;
        self.last_check = now;
        for (k, sample) in threads.iter().enumerate() {
            let (_, what, stuck) = THREADS[k];
            let Some(sample) = sample else {
                return Some(format!(
                    "RustDDS's {what} thread has ended: nothing is received any more"
                ));
            };
            match self.last[k] {
                // New work since the last look, or this watcher itself was not running:
                // a fresh deadline.
                Some((n, _)) if n == sample.switches && !stalled => {}
                _ => self.last[k] = Some((sample.switches, now)),
            }
            let (_, since) = self.last[k].expect("set above");
            if now - since > stuck {
                let why = if sample.stopped {
                    "stopped (traced)"
                } else {
                    "stuck"
                };
                return Some(format!(
                    "RustDDS's {what} thread is {why}: not scheduled for {:.1} s",
                    (now - since) as f64 * 1e-9
                ));
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;

    #[test]
    fn beats_heard_in_time_keep_it_quiet_and_a_silence_is_a_fault() {
        let mut w = Watchdog::new(0);
        // Beats every 100 ms, checks every 20 ms: never a fault.
        for t in (0..3_000 * MS).step_by(20 * MS as usize) {
            assert_eq!(w.check(t, Some(t / (100 * MS) * 100 * MS)), None, "{t}");
        }
        // Then silence from 2.9 s on: the fault comes once DEAF_AFTER has passed.
        let last = 2_900 * MS;
        let mut fault_at = None;
        for t in (3_000 * MS..6_000 * MS).step_by(20 * MS as usize) {
            if w.check(t, Some(last)).is_some() {
                fault_at = Some(t);
                break;
            }
        }
        let at = fault_at.expect("a fault");
        assert!(
            at > last + DEAF_AFTER && at <= last + DEAF_AFTER + 20 * MS,
            "{at}"
        );
    }

    #[test]
    fn a_stopped_process_gets_a_fresh_deadline_not_a_fault() {
        let mut w = Watchdog::new(0);
        assert_eq!(w.check(10 * MS, Some(5 * MS)), None);
        // Stopped for 30 s: the first check after it sees the old beat only.
        let back = 30_000 * MS;
        assert_eq!(w.check(back, Some(5 * MS)), None);
        // Beats resume within DEAF_AFTER: no fault.
        assert_eq!(w.check(back + 20 * MS, Some(back + 15 * MS)), None);
        // They do not: a fault DEAF_AFTER after the stop ended.
        let mut t = back + 20 * MS;
        while t <= back + 15 * MS + DEAF_AFTER {
            assert_eq!(w.check(t, Some(back + 15 * MS)), None, "{t}");
            t += 20 * MS;
        }
        assert!(w.check(t, Some(back + 15 * MS)).is_some());
    }

    #[test]
    fn a_heartbeat_never_heard_is_a_fault_after_the_start_grace() {
        let mut w = Watchdog::new(0);
        let mut t = 0;
        while t <= FIRST_BEAT_GRACE {
            assert_eq!(w.check(t, None), None, "{t}");
            t += 20 * MS;
        }
        let fault = w.check(t, None).expect("a fault");
        assert!(fault.contains("never ran"), "{fault}");
    }

    #[test]
    fn the_heartbeat_keeps_the_latest_time() {
        let h = Heartbeat::new();
        assert_eq!(h.last(), None);
        h.heard_at(5);
        h.heard_at(3); // a late writer never moves it back
        assert_eq!(h.last(), Some(5));
    }

    fn running(switches: u64) -> Option<ThreadSample> {
        Some(ThreadSample {
            switches,
            stopped: false,
        })
    }

    #[test]
    fn dds_threads_that_run_are_fine_and_an_ended_or_stuck_one_is_a_fault() {
        let mut w = ThreadWatch::new(0);
        // Both threads scheduled now and then: fine for 20 s.
        for k in 0..200 {
            let t = k * 100 * MS;
            let n = (t / (1_000 * MS)) as u64; // one switch a second
            assert_eq!(w.check(t, [running(n), running(n / 4)]), None, "{t}");
        }
        // The event loop stops being scheduled at 20 s: a fault 3 s later.
        let mut t = 20_000 * MS;
        let stuck = loop {
            t += 100 * MS;
            if let Some(f) = w.check(t, [running(20), running(5 + t as u64)]) {
                break (t, f);
            }
        };
        assert!(
            stuck.1.contains("event loop thread is stuck"),
            "{}",
            stuck.1
        );
        assert!(
            stuck.0 > 20_000 * MS + EVENT_LOOP_STUCK - 1_000 * MS,
            "{}",
            stuck.0
        );
        assert!(
            stuck.0 <= 20_100 * MS + EVENT_LOOP_STUCK + 100 * MS,
            "{}",
            stuck.0
        );
        // An ended thread is a fault at once.
        let mut w = ThreadWatch::new(0);
        assert_eq!(w.check(0, [running(1), running(1)]), None);
        let f = w.check(100 * MS, [running(2), None]).unwrap();
        assert!(f.contains("discovery thread has ended"), "{f}");
    }

    #[test]
    fn a_stopped_process_does_not_make_the_threads_stuck() {
        let mut w = ThreadWatch::new(0);
        assert_eq!(w.check(0, [running(7), running(3)]), None);
        // The whole process stopped for 30 s: no switches, but the watcher did not run
        // either; the threads get a fresh deadline.
        assert_eq!(w.check(30_000 * MS, [running(7), running(3)]), None);
        assert_eq!(w.check(30_100 * MS, [running(8), running(3)]), None);
    }

    #[test]
    fn proc_status_gives_switches_and_the_stopped_state() {
        let s = "Name:\tRustDDS Partici\nState:\tt (tracing stop)\n\
                 voluntary_ctxt_switches:\t120\nnonvoluntary_ctxt_switches:\t3\n";
        let got = parse_status(s);
        assert_eq!(got.switches, 123);
        assert!(got.stopped);
    }
}
