//! `/rosout`: the node's `tracing` events as rcl_interfaces/Log, besides stderr.
//!
//! [`RosoutLayer`] is a `tracing_subscriber` layer: each event of the node's own targets
//! becomes a [`Log`] (stamp, level 10/20/30/40, the node's logger name, the message
//! with its fields, file, module path as `function`, line) and goes into a bounded
//! channel with `try_send`: logging never blocks or waits on DDS, and when the channel
//! is full the record is dropped and counted ([`RosoutLayer::dropped`]). A task runs
//! [`forward`] to hand the records to a publisher ([`publisher`] makes one with rcl's
//! rosout QoS). The stderr layer is untouched.
//!
//! Why not ros2-client's own rosout: `NodeOptions::enable_rosout(true)` only creates a
//! writer (reliable, transient local, depth 1, lifespan 10 s) used by its `rosout!`
//! macro, which publishes synchronously and also re-logs every record through
//! `tracing` (a loop through this layer). Use `enable_rosout(false)` with this module.
//!
//! rcl's `/rosout` QoS (`rcl_qos_profile_rosout_default`, Jazzy): reliable, transient
//! local, keep last 1000, lifespan 10 s; here depth 64, the most RustDDS keeps.

use std::fmt::Write as _;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
use tokio::sync::mpsc;
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::layer::{Context, Layer};

use super::rcl_interfaces::Log;
use crate::error::Error;
use ros2_client::builtin_interfaces::Time;

/// rcl's rosout QoS, with RustDDS's depth; a full window drops the record.
pub const ROSOUT_QOS: QosProfile = QosProfile::publisher_default()
    .reliability_reliable(WhenFull::Fail)
    .durability(Durability::TransientLocal)
    .history(History::KeepLast { depth: 64 })
    .lifespan(Some(Duration::from_secs(10)));

/// Longest `msg` sent, in bytes (a log line quoting a huge value must not become a huge
/// DDS sample).
pub const MSG_MAX: usize = 2048;

/// Records queued for publishing at most.
pub const DEFAULT_CAPACITY: usize = 256;

/// The receiving end of the layer's channel.
pub type RosoutReceiver = mpsc::Receiver<Log>;

/// A `tracing` layer turning events into `/rosout` records.
pub struct RosoutLayer {
    logger: String,
    targets: Vec<String>,
    max_level: Level,
    tx: mpsc::Sender<Log>,
    dropped: Arc<AtomicU64>,
    clock: Arc<dyn Fn() -> Time + Send + Sync>,
}

/// rcl's level for a `tracing` level (rcl has no trace: it is debug).
pub fn rcl_level(level: &Level) -> u8 {
    match *level {
        Level::TRACE | Level::DEBUG => 10,
        Level::INFO => 20,
        Level::WARN => 30,
        Level::ERROR => 40,
    }
}

impl RosoutLayer {
    /// A layer for the logger `logger` (see [`super::names::NodeNames::logger_name`]),
    /// forwarding events of targets under `arm8r` at info and above, with a channel of
    /// `capacity` records. Returns the layer and the channel's receiver.
    ///
    /// # Examples
    /// ```
    /// use arm8r::rcl::rosout::RosoutLayer;
    /// use tracing_subscriber::layer::SubscriberExt;
    /// let (layer, mut rx) = RosoutLayer::new("left.arm8r", 8);
    /// let layer = layer.targets(["rust_out"]); // doctests' crate name
    /// let subscriber = tracing_subscriber::registry().with(layer);
    /// tracing::subscriber::with_default(subscriber, || tracing::warn!("goal refused"));
    /// let log = rx.try_recv().unwrap();
    /// assert_eq!((log.level, log.name.as_str(), log.msg.as_str()), (30, "left.arm8r", "goal refused"));
    /// ```
    pub fn new(logger: impl Into<String>, capacity: usize) -> (Self, RosoutReceiver) {
        let (tx, rx) = mpsc::channel(capacity.max(1));
        let layer = Self {
            logger: logger.into(),
            targets: vec!["arm8r".into()],
            max_level: Level::INFO,
            tx,
            dropped: Arc::new(AtomicU64::new(0)),
            clock: Arc::new(Time::now),
        };
        (layer, rx)
    }

    /// Forwards events whose target is one of `targets` or under one (`arm8r` covers
    /// `arm8r::node::ros`). DDS libraries are best left out: their events about
    /// publishing `/rosout` would feed back.
    pub fn targets<I: IntoIterator<Item = S>, S: Into<String>>(mut self, targets: I) -> Self {
        self.targets = targets.into_iter().map(Into::into).collect();
        self
    }

    /// Forwards events at `level` and above (`--log-level` for the node's logger).
    pub fn max_level(mut self, level: Level) -> Self {
        self.max_level = level;
        self
    }

    /// Stamps records with `clock` instead of the wall clock (rcl stamps with system
    /// time, as here by default).
    pub fn clock(mut self, clock: impl Fn() -> Time + Send + Sync + 'static) -> Self {
        self.clock = Arc::new(clock);
        self
    }

    /// The counter of records dropped because the channel was full (shared: read it
    /// after the layer moved into the subscriber).
    pub fn dropped(&self) -> Arc<AtomicU64> {
        self.dropped.clone()
    }

    fn wants(&self, target: &str) -> bool {
        self.targets.iter().any(|t| {
            target == t
                || target
                    .strip_prefix(t.as_str())
                    .is_some_and(|rest| rest.starts_with("::"))
        })
    }

    /// The record for an event (public for tests of the format).
    pub fn record(&self, event: &Event<'_>) -> Log {
        let meta = event.metadata();
        let mut text = MessageText::default();
        event.record(&mut text);
        let mut msg = text.message;
        if !text.fields.is_empty() {
            if !msg.is_empty() {
                msg.push(' ');
            }
            msg.push_str(&text.fields);
        }
        Log {
            stamp: (self.clock)(),
            level: rcl_level(meta.level()),
            name: self.logger.clone(),
            msg: cap(msg),
            file: meta.file().unwrap_or("").to_string(),
            function: meta.module_path().unwrap_or("").to_string(),
            line: meta.line().unwrap_or(0),
        }
    }
}

fn cap(mut s: String) -> String {
    if s.len() > MSG_MAX {
        let mut end = MSG_MAX - '…'.len_utf8();
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        s.truncate(end);
        s.push('…');
    }
    s
}

/// The event's `message` and its other fields as `key=value`.
#[derive(Default)]
struct MessageText {
    message: String,
    fields: String,
}

impl MessageText {
    fn push_field(&mut self, name: &str, value: std::fmt::Arguments<'_>) {
        // Stop formatting once far past the cap: a huge Debug value must not be
        // rendered in full just to be cut.
        if self.message.len() + self.fields.len() > MSG_MAX * 2 {
            return;
        }
        if !self.fields.is_empty() {
            self.fields.push(' ');
        }
        let _ = write!(self.fields, "{name}={value}");
    }
}

impl Visit for MessageText {
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.message.push_str(value);
        } else {
            self.push_field(field.name(), format_args!("{value:?}"));
        }
    }

    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.message, "{value:?}");
        } else {
            self.push_field(field.name(), format_args!("{value:?}"));
        }
    }
}

impl<S: Subscriber> Layer<S> for RosoutLayer {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let meta = event.metadata();
        // Level's order: TRACE > DEBUG > INFO > WARN > ERROR (more verbose is greater).
        if *meta.level() > self.max_level || !self.wants(meta.target()) {
            return;
        }
        if self.tx.capacity() == 0 {
            // Full: do not even format the record.
            self.dropped.fetch_add(1, Ordering::Relaxed);
            return;
        }
        if self.tx.try_send(self.record(event)).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// Hands every record from `rx` to `send` (e.g. a publisher's `async_publish`) until all
/// senders are gone.
pub async fn forward<F, Fut>(mut rx: RosoutReceiver, mut send: F)
where
    F: FnMut(Log) -> Fut,
    Fut: std::future::Future<Output = ()>,
{
    while let Some(log) = rx.recv().await {
        send(log).await;
    }
}

/// A `/rosout` publisher on `node` with [`ROSOUT_QOS`].
pub fn publisher(node: &mut ros2_client::Node) -> Result<ros2_client::Publisher<Log>, Error> {
    let topic = node
        .create_topic(
            &ros2_client::Name::new("/", "rosout").expect("valid name"),
            ros2_client::MessageTypeName::new("rcl_interfaces", "Log"),
            &ROSOUT_QOS,
        )
        .map_err(|e| Error::runtime(format!("/rosout: {e:?}")))?;
    node.create_publisher(&topic, Some(ROSOUT_QOS))
        .map_err(|e| Error::runtime(format!("/rosout: {e:?}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracing_subscriber::layer::SubscriberExt;

    const T: Time = Time::ZERO;

    fn with_layer(layer: RosoutLayer, f: impl FnOnce()) {
        let sub = tracing_subscriber::registry().with(layer);
        tracing::subscriber::with_default(sub, f);
    }

    #[test]
    fn events_become_log_records() {
        let (layer, mut rx) = RosoutLayer::new("left.arm8r", 8);
        let mut line = 0;
        with_layer(layer.clock(|| T), || {
            line = line!() + 1;
            tracing::warn!(
                topic = "/goal",
                count = 3,
                "goal refused: frame '{}'",
                "map"
            );
        });
        let log = rx.try_recv().unwrap();
        assert_eq!(log.stamp, T);
        assert_eq!(log.level, 30);
        assert_eq!(log.name, "left.arm8r");
        assert_eq!(log.msg, "goal refused: frame 'map' topic=\"/goal\" count=3");
        assert!(log.file.ends_with("rosout.rs"), "{}", log.file);
        assert_eq!(log.function, "arm8r::rcl::rosout::tests");
        assert_eq!(log.line, line);
        assert!(rx.try_recv().is_err());
    }

    #[test]
    fn levels_map_to_rcl_and_filter() {
        let (layer, mut rx) = RosoutLayer::new("arm8r", 16);
        with_layer(layer.max_level(Level::DEBUG), || {
            tracing::trace!("t");
            tracing::debug!("d");
            tracing::info!("i");
            tracing::warn!("w");
            tracing::error!("e");
        });
        let got: Vec<(u8, String)> = std::iter::from_fn(|| rx.try_recv().ok())
            .map(|l| (l.level, l.msg))
            .collect();
        let want = [(10, "d"), (20, "i"), (30, "w"), (40, "e")];
        assert_eq!(got, want.map(|(l, m)| (l, m.to_string())));
    }

    #[test]
    fn only_the_chosen_targets_go_out() {
        let (layer, mut rx) = RosoutLayer::new("arm8r", 8);
        with_layer(layer, || {
            tracing::info!(target: "rustdds::network", "dds noise");
            tracing::info!(target: "arm8rx", "not ours either");
            tracing::info!(target: "arm8r::node::ros", "ours");
            tracing::info!(target: "arm8r", "ours too");
        });
        let got: Vec<String> = std::iter::from_fn(|| rx.try_recv().ok())
            .map(|l| l.msg)
            .collect();
        assert_eq!(got, ["ours", "ours too"]);
    }

    #[test]
    fn a_full_channel_drops_and_counts_without_blocking() {
        let (layer, mut rx) = RosoutLayer::new("arm8r", 2);
        let dropped = layer.dropped();
        with_layer(layer, || {
            for i in 0..5 {
                tracing::info!("record {i}");
            }
        });
        assert_eq!(rx.try_recv().unwrap().msg, "record 0");
        assert_eq!(rx.try_recv().unwrap().msg, "record 1");
        assert!(rx.try_recv().is_err());
        assert_eq!(dropped.load(Ordering::Relaxed), 3);
    }

    #[test]
    fn huge_messages_are_cut() {
        let (layer, mut rx) = RosoutLayer::new("arm8r", 2);
        let big = "é".repeat(100_000);
        with_layer(layer, || tracing::warn!(value = %big, "refused {}", big));
        let log = rx.try_recv().unwrap();
        assert!(
            log.msg.len() <= MSG_MAX && log.msg.ends_with('…'),
            "{}",
            log.msg.len()
        );
    }

    #[tokio::test]
    async fn forward_hands_on_every_record_until_the_layer_goes() {
        let (layer, rx) = RosoutLayer::new("arm8r", 8);
        with_layer(layer, || {
            tracing::info!("a");
            tracing::info!("b");
        }); // the layer (the only sender) is dropped here
        let mut out = Vec::new();
        forward(rx, |l| {
            out.push(l.msg);
            std::future::ready(())
        })
        .await;
        assert_eq!(out, ["a", "b"]);
    }
}
