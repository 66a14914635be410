//! The live view (`foxglove.port` > 0): a Foxglove WebSocket server (the `foxglove` crate,
//! the official SDK) and a small page of its own on the same port, so the arm can be
//! watched, and sent to a goal, from a browser or the Foxglove app with no ROS install.
//!
//! - The control thread only builds a [`LiveFrame`] (plain data) every [`LIVE_PERIOD`] and
//!   hands it over with a `try_send` on a small bounded channel ([`LiveSender`]); when the
//!   encoder is behind the frame is dropped and counted (`foxglove_dropped` in
//!   `/diagnostics`). Nothing on the control thread waits on a socket.
//! - An encoder thread turns frames into the channels' messages ([`scene`]) and logs them
//!   to the SDK, whose per-client queues drop the oldest message for a slow client.
//! - The SDK's server and the front door ([`http`]) run on a tokio runtime of their own
//!   (one worker), apart from the DDS runtime: a busy or hostile client costs that thread.
//! - A goal from the viewer (a client channel `/goal` or `/clicked_point`, JSON
//!   PointStamped) goes through the node's own goal handler: the same decoder and checks as
//!   the `goal` topic ([`goal`]).

pub mod frame;
pub mod goal;
pub mod http;
pub mod scene;
pub mod server;

pub use frame::{LiveFrame, LiveSender, LiveStats, LIVE_PERIOD};
pub use server::{start, LiveConfig, LiveServer};

/// The page the front door serves at `/` (no build step, nothing fetched from outside).
pub const PAGE: &str = include_str!("page.html");
