//! What the control thread hands the live view: a [`LiveFrame`] of plain data, over a
//! bounded channel that never blocks the sender.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::Arc;

use nalgebra::Vector2;

use crate::node::ControlLoop;
use crate::{ClosestPoint, Obstacle, StatusCode};

/// How often the control thread captures a frame [ns] (50 Hz: smooth to the eye and in
/// plots, a few kB/s per client).
pub const LIVE_PERIOD: i64 = 20_000_000;

/// Frames that may wait for the encoder: a few periods; more would only show old ones.
const CAPACITY: usize = 4;

/// The arm and its world at one tick.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveFrame {
    /// The tick's stamp [ns since the epoch, or sim time].
    pub stamp_ns: i64,
    /// Joint positions [rad] (as `/joint_states` has them) and commanded velocities
    /// [rad/s], URDF order. The encoder, which has the arm, draws the pose of `q`.
    pub q: Vec<f64>,
    pub qdot: Vec<f64>,
    /// Half-thickness every clearance is measured to [m] (the pipeline's `link_radius`).
    pub clearance_radius: f64,
    pub goal: Vector2<f64>,
    /// Obstacles, in the order of `closest`.
    pub obstacles: Vec<Obstacle>,
    /// The arm's closest point to each obstacle.
    pub closest: Vec<ClosestPoint>,
    pub status: StatusCode,
    /// End-effector distance to the goal [m] (may be NaN before the first step).
    pub goal_error: f64,
    /// Smallest clearance over the obstacles [m] (may be infinite with none).
    pub min_clearance: f64,
}

impl LiveFrame {
    /// The frame of `c` after its last tick, stamped `stamp_ns`.
    pub fn capture(stamp_ns: i64, c: &ControlLoop) -> Self {
        Self {
            stamp_ns,
            q: c.q.clone(),
            qdot: c.qdot.clone(),
            clearance_radius: c.settings.pipeline.link_radius.resolve(&c.arm),
            goal: c.goal,
            obstacles: c.obstacles.iter().map(|(_, o)| *o).collect(),
            closest: c.closest_points().to_vec(),
            status: c.report.status,
            goal_error: c.report.goal_error,
            min_clearance: c.report.min_clearance,
        }
    }
}

/// Counters shared by the control thread, the encoder and the server.
#[derive(Debug, Default)]
pub struct LiveStats {
    /// Frames dropped because the encoder was behind, since start.
    pub dropped: AtomicU64,
    /// Frames the encoder has sent out, since start.
    pub encoded: AtomicU64,
    /// WebSocket clients connected now.
    pub clients: AtomicUsize,
}

/// The control thread's end of the frame channel.
#[derive(Debug, Clone)]
pub struct LiveSender {
    tx: SyncSender<LiveFrame>,
    pub stats: Arc<LiveStats>,
}

impl LiveSender {
    /// A channel of [`CAPACITY`] frames: the sender and the encoder's end.
    pub fn channel() -> (Self, Receiver<LiveFrame>) {
        let (tx, rx) = sync_channel(CAPACITY);
        let stats = Arc::new(LiveStats::default());
        (Self { tx, stats }, rx)
    }

    /// Whether anyone is watching (no client: no frame is worth building).
    pub fn watched(&self) -> bool {
        self.stats.clients.load(Ordering::Relaxed) > 0
    }

    /// Hands `frame` over without waiting; drops it (counted) if the encoder is behind or
    /// gone. Returns whether it was handed over.
    pub fn send(&self, frame: LiveFrame) -> bool {
        match self.tx.try_send(frame) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                self.stats.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Frames dropped since start.
    pub fn dropped(&self) -> u64 {
        self.stats.dropped.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ArmModel, Params};

    fn frame() -> LiveFrame {
        let c = ControlLoop::new(ArmModel::default_arm(), &Params::new()).unwrap();
        LiveFrame::capture(7, &c)
    }

    #[test]
    fn a_full_channel_drops_and_counts_without_blocking() {
        let (tx, rx) = LiveSender::channel();
        let sent = (0..CAPACITY + 3).filter(|_| tx.send(frame())).count();
        assert_eq!(sent, CAPACITY);
        assert_eq!(tx.dropped(), 3);
        assert_eq!(rx.try_iter().count(), CAPACITY);
        assert!(tx.send(frame()), "room again once the encoder has read");
        drop(rx);
        assert!(!tx.send(frame()), "no encoder: dropped, not blocked");
        assert_eq!(tx.dropped(), 4);
    }

    #[test]
    fn a_capture_holds_the_loop_state() {
        let c = ControlLoop::new(ArmModel::default_arm(), &Params::new()).unwrap();
        let f = LiveFrame::capture(7, &c);
        assert_eq!((f.stamp_ns, &f.q, f.goal), (7, &c.q, c.goal));
        assert_eq!(
            f.clearance_radius, 0.0,
            "the study's zero-width links by default"
        );
    }
}
