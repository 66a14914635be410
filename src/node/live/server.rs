//! Starting the live view: its runtime, the SDK's WebSocket server with the node's
//! channels, the front door, and the encoder thread between the control loop and them.

use std::net::{IpAddr, SocketAddr};
use std::sync::atomic::Ordering;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use foxglove::schemas::{FrameTransforms, SceneUpdate};
use foxglove::websocket::{Capability, ChannelView, Client, ClientChannel, ServerListener};
use foxglove::{Channel, ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, SinkId};
use foxglove::{WebSocketServer, WebSocketServerHandle};
use serde_json::{json, Value};

use super::goal::GoalInputs;
use super::http::{self, Site};
use super::scene::{self, ArmInfo};
use super::{LiveFrame, LiveSender, LiveStats, PAGE};
use crate::node::shared::Shared;
use crate::{ArmModel, Error};

/// The channels, by topic (docs/live-view.md says what each is).
pub const SCENE: &str = "/scene";
pub const TF: &str = "/tf";
pub const JOINT_STATES: &str = "/joint_states";
pub const STATUS: &str = "/status";
pub const VIEW: &str = "/arm8r/view";
pub const ROBOT_DESCRIPTION: &str = "/robot_description";

/// The scene goes out at every other frame (25 Hz): it is the largest message.
const SCENE_EVERY: u64 = 2;
/// Messages an SDK client queue holds before it drops its oldest (a few seconds' worth).
const BACKLOG: usize = 512;

/// A tokio runtime that shuts down in the background when dropped: it is dropped from
/// inside the node's own runtime, where a blocking shutdown would panic.
struct Runtime(Option<tokio::runtime::Runtime>);

impl std::ops::Deref for Runtime {
    type Target = tokio::runtime::Runtime;
    fn deref(&self) -> &Self::Target {
        self.0.as_ref().expect("runtime until dropped")
    }
}

impl Drop for Runtime {
    fn drop(&mut self) {
        if let Some(rt) = self.0.take() {
            rt.shutdown_background();
        }
    }
}

/// A running live view.
pub struct LiveServer {
    runtime: Option<Runtime>,
    server: Option<WebSocketServerHandle>,
    encoder: Option<JoinHandle<()>>,
    /// The channels' context: the server holds it weakly, so it lives here.
    _context: Arc<Context>,
    /// Where the page and the WebSocket are served.
    pub addr: SocketAddr,
}

impl LiveServer {
    /// Stops serving: clients are dropped; the encoder ends once the control thread's
    /// sender is gone (stop the runner first).
    pub fn stop(mut self) {
        if let Some(s) = self.server.take() {
            drop(s.stop()); // dropping the shutdown handle aborts the client tasks
        }
        drop(self.runtime.take());
        if let Some(t) = self.encoder.take() {
            let _ = t.join();
        }
    }
}

fn json_channel(ctx: &Arc<Context>, topic: &str, name: &str, schema: Value) -> Arc<RawChannel> {
    ChannelBuilder::new(topic)
        .context(ctx)
        .message_encoding("json")
        .schema(Schema::new(
            name,
            "jsonschema",
            schema.to_string().into_bytes(),
        ))
        .build_raw()
        .expect("a new context has no channel of that topic")
}

fn num() -> Value {
    json!({"type": ["number", "null"]})
}

fn numbers() -> Value {
    json!({"type": "array", "items": num()})
}

fn xy() -> Value {
    json!({"type": "array", "items": num(), "minItems": 2, "maxItems": 2})
}

fn status_schema() -> Value {
    json!({"type": "object", "properties": {
        "code": {"type": "integer"}, "text": {"type": "string"}, "level": {"type": "integer"},
        "goal_error": num(), "min_clearance": num()}})
}

/// The node's channels on a context of their own.
struct Channels {
    scene: Channel<SceneUpdate>,
    tf: Channel<FrameTransforms>,
    joint_states: Arc<RawChannel>,
    status: Arc<RawChannel>,
    view: Arc<RawChannel>,
    urdf: Arc<RawChannel>,
}

impl Channels {
    fn new(ctx: &Arc<Context>) -> Self {
        let stamp = json!({"type": "object", "properties": {
            "sec": {"type": "integer"}, "nsec": {"type": "integer"}}});
        let joint_states = json!({"type": "object", "properties": {
            "header": {"type": "object", "properties": {
                "stamp": stamp.clone(), "frame_id": {"type": "string"}}},
            "name": {"type": "array", "items": {"type": "string"}},
            "position": numbers(), "velocity": numbers()}});
        let view = json!({"type": "object", "properties": {
            "stamp": stamp, "frame": {"type": "string"},
            "points": {"type": "array", "items": xy()},
            "link_radius": num(), "clearance_radius": num(), "goal": xy(),
            "obstacles": {"type": "array", "items": {"type": "object", "properties": {
                "center": xy(), "radius": num(), "influence": num()}}},
            "closest": {"type": "array", "items": {"type": "object", "properties": {
                "arm": xy(), "obstacle": xy(), "clearance": num(),
                "color": {"type": "string"}}}},
            "status": status_schema()}});
        let string = json!({"type": "object", "properties": {"data": {"type": "string"}}});
        Self {
            scene: ChannelBuilder::new(SCENE).context(ctx).build(),
            tf: ChannelBuilder::new(TF).context(ctx).build(),
            joint_states: json_channel(
                ctx,
                JOINT_STATES,
                "sensor_msgs/msg/JointState",
                joint_states,
            ),
            status: json_channel(ctx, STATUS, "arm8r/Status", status_schema()),
            view: json_channel(ctx, VIEW, "arm8r/View", view),
            urdf: json_channel(ctx, ROBOT_DESCRIPTION, "std_msgs/msg/String", string),
        }
    }
}

/// Client events: goals in, the client count, who wants the URDF.
struct Listener {
    goals: GoalInputs,
    stats: Arc<LiveStats>,
    /// Sinks that subscribed to the URDF and have not been sent it yet.
    urdf_wanted: Arc<Mutex<Vec<SinkId>>>,
}

impl ServerListener for Listener {
    fn on_message_data(&self, _client: Client, channel: &ClientChannel, payload: &[u8]) {
        self.goals
            .handle(&channel.topic, &channel.encoding, payload);
    }

    fn on_client_advertise(&self, _client: Client, channel: &ClientChannel) {
        if !self.goals.accepts(&channel.topic) {
            tracing::debug!(
                "live view: client channel {} is not an input (goals: /goal, /clicked_point)",
                channel.topic
            );
        }
    }

    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        if channel.topic() == ROBOT_DESCRIPTION {
            if let Some(sink) = client.sink_id() {
                self.urdf_wanted.lock().expect("urdf requests").push(sink);
            }
        }
    }

    fn on_client_connect(&self) {
        self.stats.clients.fetch_add(1, Ordering::Relaxed);
    }

    fn on_client_disconnect(&self) {
        let _ = self
            .stats
            .clients
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| n.checked_sub(1));
    }
}

/// The encoder thread: frames in, messages out, until the control thread's sender goes.
fn encode(
    rx: Receiver<LiveFrame>,
    info: ArmInfo,
    ch: Channels,
    stats: Arc<LiveStats>,
    urdf_wanted: Arc<Mutex<Vec<SinkId>>>,
) {
    let urdf = json!({"data": info.urdf}).to_string().into_bytes();
    let mut n = 0u64;
    loop {
        let wanted: Vec<SinkId> = std::mem::take(&mut *urdf_wanted.lock().expect("urdf requests"));
        for sink in wanted {
            ch.urdf.log_to_sink(&urdf, Some(sink));
        }
        let f = match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(f) => f,
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => return,
        };
        let t = f.stamp_ns.max(0) as u64;
        let meta = || PartialMetadata::with_log_time(t);
        if n.is_multiple_of(SCENE_EVERY) {
            ch.scene.log_with_time(&scene::scene_update(&info, &f), t);
        }
        ch.tf.log_with_time(&scene::frame_transforms(&info, &f), t);
        let js = scene::joint_state_json(&info, &f).to_string();
        ch.joint_states.log_with_meta(js.as_bytes(), meta());
        let status = scene::status_json(&f).to_string();
        ch.status.log_with_meta(status.as_bytes(), meta());
        let view = scene::view_json(&info, &f).to_string();
        ch.view.log_with_meta(view.as_bytes(), meta());
        n += 1;
        stats.encoded.fetch_add(1, Ordering::Relaxed);
    }
}

/// What the live view serves and where.
pub struct LiveConfig {
    pub address: String,
    pub port: u16,
    pub arm: ArmModel,
    pub urdf: String,
    pub base: String,
}

/// Starts the live view on `cfg.address:cfg.port`, goals into `shared`. Returns the
/// server and the sender for the control thread.
pub async fn start(
    cfg: LiveConfig,
    shared: &Arc<Mutex<Shared>>,
) -> Result<(LiveServer, LiveSender), Error> {
    let ip: IpAddr = cfg.address.trim().parse().map_err(|_| {
        Error::config(
            "foxglove.address",
            format!(
                "'{}' is not an IP address (e.g. 127.0.0.1, ::1, 0.0.0.0)",
                cfg.address
            ),
        )
    })?;
    let runtime = Runtime(Some(
        tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .thread_name("arm8r-live")
            .build()
            .map_err(|e| Error::runtime_caused("cannot start the live view's runtime", e))?,
    ));
    let port = cfg.port;
    let front = runtime
        .spawn(async move { tokio::net::TcpListener::bind((ip, port)).await })
        .await
        .map_err(|e| Error::runtime_caused("live view", e))?
        .map_err(|e| {
            Error::config(
                "foxglove.port",
                format!("cannot listen on {ip}:{port}: {e}"),
            )
        })?;
    let addr = front
        .local_addr()
        .map_err(|e| Error::runtime_caused("live view", e))?;

    let (sender, rx) = LiveSender::channel();
    let urdf_wanted = Arc::new(Mutex::new(Vec::new()));
    let ctx = Context::new();
    let channels = Channels::new(&ctx);
    let listener = Arc::new(Listener {
        goals: GoalInputs::new(shared, &cfg.base),
        stats: sender.stats.clone(),
        urdf_wanted: urdf_wanted.clone(),
    });
    let ws = WebSocketServer::new()
        .name("arm8r")
        .bind("127.0.0.1", 0)
        .capabilities([Capability::ClientPublish])
        .supported_encodings(["json"])
        .message_backlog_size(BACKLOG)
        .listener(listener)
        .context(&ctx)
        .tokio_runtime(runtime.handle());
    let server = runtime
        .spawn(ws.start())
        .await
        .map_err(|e| Error::runtime_caused("live view", e))?
        .map_err(|e| Error::runtime_caused("live view: the Foxglove server did not start", e))?;
    let inner = SocketAddr::from(([127, 0, 0, 1], server.port()));
    let site = Arc::new(Site {
        page: PAGE,
        urdf: cfg.urdf.clone(),
    });
    runtime.spawn(http::front_door(front, inner, site));

    let info = ArmInfo::new(cfg.arm, &cfg.urdf);
    let stats = sender.stats.clone();
    let encoder = std::thread::Builder::new()
        .name("arm8r-live-enc".into())
        .spawn(move || encode(rx, info, channels, stats, urdf_wanted))
        .map_err(|e| Error::runtime_caused("live view encoder thread", e))?;
    Ok((
        LiveServer {
            runtime: Some(runtime),
            server: Some(server),
            encoder: Some(encoder),
            _context: ctx,
            addr,
        },
        sender,
    ))
}
