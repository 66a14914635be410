//! A rate limit on RustDDS's own log lines: under a flood it wrote 68,275 ERROR lines (up
//! to 750 a second, 11 MB), and kept writing for a minute after. RustDDS logs through the
//! `log` crate, bridged into `tracing` with targets `rustdds::…`; this layer lets at most
//! [`PER_SECOND`] events a second through per call site (for RustDDS's bridged lines: per
//! module and level), for stderr and `/rosout` alike, and counts the rest. The node's own warnings have their
//! `WarnLimiter`; this is the same budget for the middleware's.
//!
//! The counts of suppressed lines are reported once a second by whoever calls
//! [`RustddsLimit::take_suppressed`] (the liveness watcher task), never from inside the
//! filter (logging from there would re-enter it).

use std::collections::HashMap;
use std::hash::{Hash, Hasher};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tracing::subscriber::Interest;
use tracing::{Metadata, Subscriber};
use tracing_subscriber::layer::{Context, Layer};

/// Events let through per call site and second.
pub const PER_SECOND: u32 = 5;
const WINDOW: Duration = Duration::from_secs(1);

#[derive(Debug, Default)]
struct State {
    /// Per call site (a hash of its target, file and line): the window's start and the
    /// events let through in it.
    sites: HashMap<u64, (Instant, u32)>,
    /// Events suppressed since the last report.
    suppressed: u64,
}

/// The layer (clone it freely: the clones share their counts).
#[derive(Debug, Clone, Default)]
pub struct RustddsLimit {
    state: Arc<Mutex<State>>,
}

fn limited(meta: &Metadata<'_>) -> bool {
    meta.is_event() && meta.target().starts_with("rustdds")
}

/// The call site of `meta`: events bridged from the `log` crate share a few `tracing`
/// call sites (one per level) and are filtered on their target and level alone (the
/// bridge asks before it knows file and line), so for RustDDS a "site" is its module.
fn site(meta: &Metadata<'_>) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    (meta.target(), meta.file(), meta.line()).hash(&mut h);
    h.finish()
}

impl RustddsLimit {
    /// A limit with no history.
    pub fn new() -> Self {
        Self::default()
    }

    /// Whether an event of call site `site` at `now` may go through.
    fn admit(&self, site: u64, now: Instant) -> bool {
        let mut s = self.state.lock().expect("log limit");
        let w = s.sites.entry(site).or_insert((now, 0));
        if now.duration_since(w.0) >= WINDOW {
            *w = (now, 0);
        }
        if w.1 < PER_SECOND {
            w.1 += 1;
            true
        } else {
            s.suppressed += 1;
            false
        }
    }

    /// RustDDS lines suppressed since the last call.
    pub fn take_suppressed(&self) -> u64 {
        std::mem::take(&mut self.state.lock().expect("log limit").suppressed)
    }
}

impl<S: Subscriber> Layer<S> for RustddsLimit {
    fn register_callsite(&self, meta: &'static Metadata<'static>) -> Interest {
        // Asked at every event of a limited call site, never for the others.
        match limited(meta) {
            true => Interest::sometimes(),
            false => Interest::always(),
        }
    }

    fn enabled(&self, meta: &Metadata<'_>, _: Context<'_, S>) -> bool {
        !limited(meta) || self.admit(site(meta), Instant::now())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use tracing_subscriber::layer::SubscriberExt;

    /// Counts the events that reach it.
    struct Count(Arc<AtomicUsize>);
    impl<S: Subscriber> Layer<S> for Count {
        fn on_event(&self, _: &tracing::Event<'_>, _: Context<'_, S>) {
            self.0.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// A subscriber that passes every event through `limit` and then counts it in `seen`.
    fn limited_and_counted() -> (
        RustddsLimit,
        Arc<AtomicUsize>,
        impl Subscriber + Send + Sync,
    ) {
        let limit = RustddsLimit::new();
        let seen = Arc::new(AtomicUsize::new(0));
        let subscriber = tracing_subscriber::registry()
            .with(limit.clone())
            .with(Count(seen.clone()));
        (limit, seen, subscriber)
    }

    #[test]
    fn rustdds_lines_are_limited_per_call_site_and_ours_are_not() {
        let (limit, seen, subscriber) = limited_and_counted();
        tracing::subscriber::with_default(subscriber, || {
            for _ in 0..1000 {
                tracing::error!(target: "rustdds::rtps::reader", "a flood line");
            }
            for _ in 0..1000 {
                tracing::error!(target: "rustdds::rtps::writer", "another call site");
            }
            for _ in 0..100 {
                tracing::warn!(target: "arm8r::node", "ours");
            }
        });
        assert_eq!(seen.load(Ordering::Relaxed), 2 * PER_SECOND as usize + 100);
        assert_eq!(limit.take_suppressed(), 2000 - 2 * PER_SECOND as u64);
        assert_eq!(limit.take_suppressed(), 0);
        // A new window lets lines through again.
        let t0 = Instant::now();
        for _ in 0..PER_SECOND {
            assert!(limit.admit(7, t0));
        }
        assert!(!limit.admit(7, t0));
        assert!(limit.admit(7, t0 + WINDOW));
    }

    #[test]
    fn lines_bridged_from_the_log_crate_are_limited_too() {
        // RustDDS logs with `log`; its records reach tracing through one call site per
        // level, told apart by their target (module).
        let (limit, seen, subscriber) = limited_and_counted();
        tracing::subscriber::with_default(subscriber, || {
            let logger = tracing_log::LogTracer::new();
            use log::Log;
            for target in ["rustdds::dds::pubsub", "rustdds::rtps::reader"] {
                for _ in 0..100 {
                    let record = log::Record::builder()
                        .target(target)
                        .level(log::Level::Error)
                        .file(Some("src/dds/pubsub.rs"))
                        .line(Some(10))
                        .args(format_args!("flood"))
                        .build();
                    logger.log(&record);
                }
            }
        });
        assert_eq!(seen.load(Ordering::Relaxed), 2 * PER_SECOND as usize);
        assert_eq!(limit.take_suppressed(), 200 - 2 * PER_SECOND as u64);
    }
}
