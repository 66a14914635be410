//! The publishing thread: the control loop hands its messages over a bounded channel and
//! never calls DDS itself, because RustDDS's `publish` can block for many loop periods
//! (docs/node-timing.md). The loop's cost is a `try_send`; if the thread falls behind, the
//! channel fills and the loop drops that message (counted), it never waits.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;

use ros2_client::Publisher;

use super::msgs::{DiagnosticArray, Float64MultiArray, JointState, MarkerArray};

/// One message for one of the node's publishers.
#[derive(Debug)]
pub enum Outgoing {
    JointState(JointState),
    Command(Float64MultiArray),
    Markers(MarkerArray),
    Diagnostics(DiagnosticArray),
}

/// The publishers the thread owns.
pub struct Publishers {
    pub joint_states: Option<Publisher<JointState>>,
    pub commands: Option<Publisher<Float64MultiArray>>,
    pub closest: Publisher<MarkerArray>,
    pub diagnostics: Publisher<DiagnosticArray>,
}

/// Counters shared with the loop (read for `/diagnostics`).
#[derive(Debug, Default)]
pub struct PublishStats {
    /// Writes DDS refused (send window full), since start.
    pub refused: AtomicU64,
    /// Messages the loop dropped because the thread was behind, since start.
    pub dropped: AtomicU64,
    /// Longest single `publish` call since the last [`PublishStats::take_max_us`] [µs].
    pub max_us: AtomicU64,
}

impl PublishStats {
    /// The longest publish call since the last call, resetting it.
    pub fn take_max_us(&self) -> u64 {
        self.max_us.swap(0, Ordering::Relaxed)
    }
}

/// The loop's end of the channel.
pub struct PublishQueue {
    tx: Option<SyncSender<Outgoing>>,
    thread: Option<JoinHandle<Publishers>>,
    pub stats: Arc<PublishStats>,
}

/// Messages that may wait in the channel.
const CAPACITY: usize = 256;

impl PublishQueue {
    /// Starts the thread with `publishers`.
    pub fn start(publishers: Publishers) -> std::io::Result<Self> {
        let (tx, rx) = sync_channel(CAPACITY);
        let stats = Arc::new(PublishStats::default());
        let s = stats.clone();
        let thread = std::thread::Builder::new()
            .name("arm8r-publish".into())
            .spawn(move || run(publishers, rx, &s))?;
        Ok(Self {
            tx: Some(tx),
            thread: Some(thread),
            stats,
        })
    }

    /// Hands `msg` to the thread without waiting; drops it (counted) if the thread is
    /// behind. Returns whether it was handed over.
    pub fn send(&self, msg: Outgoing) -> bool {
        let Some(tx) = &self.tx else { return false };
        match tx.try_send(msg) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                self.stats.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Sends `msg` waiting for room (only for the last message at shutdown).
    pub fn send_blocking(&self, msg: Outgoing) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(msg);
        }
    }

    /// Publishes what is queued, stops the thread and returns the publishers (to be
    /// dropped before the node).
    pub fn finish(mut self) -> Option<Publishers> {
        self.tx.take();
        self.thread.take().and_then(|t| t.join().ok())
    }
}

fn run(p: Publishers, rx: Receiver<Outgoing>, stats: &PublishStats) -> Publishers {
    while let Ok(msg) = rx.recv() {
        let t0 = Instant::now();
        let ok = match msg {
            Outgoing::JointState(m) => p.joint_states.as_ref().is_none_or(|w| w.publish(m).is_ok()),
            Outgoing::Command(m) => p.commands.as_ref().is_none_or(|w| w.publish(m).is_ok()),
            Outgoing::Markers(m) => p.closest.publish(m).is_ok(),
            Outgoing::Diagnostics(m) => p.diagnostics.publish(m).is_ok(),
        };
        if !ok {
            stats.refused.fetch_add(1, Ordering::Relaxed);
        }
        let us = t0.elapsed().as_micros() as u64;
        stats.max_us.fetch_max(us, Ordering::Relaxed);
    }
    p
}
