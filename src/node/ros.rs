//! DDS plumbing: participant (domain id and loopback from the environment), node,
//! parameters, publishers, subscription tasks, starting the control thread
//! (`runner.rs`) and a clean shutdown.

use std::net::Ipv4Addr;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use futures::{pin_mut, StreamExt};
use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher};
use rustdds::DomainParticipantBuilder;
use serde::{de::DeserializeOwned, Serialize};
use tokio::signal::unix::{signal, SignalKind};
use tokio::task::JoinHandle;

use super::clock::{self, SimClock, TimeSource};
use super::control::ControlLoop;
use super::inputs;
use super::msgs::*;
use super::params;
use super::publish::{PublishQueue, Publishers};
use super::runner;
use super::shared::{Shared, WarnLimiter};
use super::NODE_NAME;
use crate::{resolve_urdf, Error, Mode, Params};

/// Where DDS may talk, from the standard ROS 2 environment variables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DiscoverySettings {
    /// `ROS_DOMAIN_ID` (default 0).
    pub domain_id: u16,
    /// Whether to stay on 127.0.0.1: `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (or `OFF`),
    /// or `ROS_LOCALHOST_ONLY=1`.
    pub localhost_only: bool,
}

/// Reads `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE` and `ROS_LOCALHOST_ONLY`.
pub fn discovery_settings() -> Result<DiscoverySettings, Error> {
    let var = |k: &str| std::env::var(k).ok().map(|v| v.trim().to_string());
    let domain_id = match var("ROS_DOMAIN_ID").filter(|v| !v.is_empty()) {
        None => 0,
        Some(v) => match v.parse::<u16>() {
            Ok(id) if id <= 232 => id,
            _ => {
                return Err(Error::config(
                    "ROS_DOMAIN_ID",
                    format!("must be an integer in 0..=232, got '{v}'"),
                ))
            }
        },
    };
    let range = var("ROS_AUTOMATIC_DISCOVERY_RANGE").unwrap_or_default();
    let localhost_only = range.eq_ignore_ascii_case("LOCALHOST")
        || range.eq_ignore_ascii_case("OFF")
        || var("ROS_LOCALHOST_ONLY").as_deref() == Some("1");
    Ok(DiscoverySettings {
        domain_id,
        localhost_only,
    })
}

/// A middleware error while doing `what`, kept as the source.
fn rt<E: std::error::Error + Send + Sync + 'static>(what: &str) -> impl FnOnce(E) -> Error + '_ {
    move |e| Error::runtime_caused(what, e)
}

/// Reliable, never blocking the caller: a full send window fails the write instead.
const OUT_QOS: QosProfile = QosProfile::publisher_default()
    .reliability_reliable(WhenFull::Fail)
    .history(History::KeepLast { depth: 10 });
/// Like robot_state_publisher's /robot_description: reliable, transient local, depth 1.
const LATCHED_QOS: QosProfile = OUT_QOS
    .durability(Durability::TransientLocal)
    .history(History::KeepLast { depth: 1 });
/// Commands in (goal, obstacles): reliable depth 10, as rclpy publishes by default.
const IN_QOS: QosProfile = OUT_QOS;
/// Sensor data in (/joint_states, external mode): best effort, which also hears reliable
/// publishers.
const STATE_IN_QOS: QosProfile =
    QosProfile::subscription_default().history(History::KeepLast { depth: 10 });

fn topic_name(full: &str) -> Result<Name, Error> {
    let full = if full.starts_with('/') {
        full.to_string()
    } else {
        format!("/{full}")
    };
    let (ns, base) = full.rsplit_once('/').unwrap_or(("", &full));
    let ns = if ns.is_empty() { "/" } else { ns };
    Name::new(ns, base)
        .map_err(|e| Error::config("topic", format!("bad topic name '{full}': {e:?}")))
}

fn publisher<M: Serialize>(
    node: &mut Node,
    name: &str,
    pkg: &str,
    ty: &str,
    qos: QosProfile,
) -> Result<Publisher<M>, Error> {
    let topic = node
        .create_topic(&topic_name(name)?, MessageTypeName::new(pkg, ty), &qos)
        .map_err(rt(name))?;
    node.create_publisher(&topic, Some(qos)).map_err(rt(name))
}

fn subscribe<M, F>(
    node: &mut Node,
    name: &'static str,
    pkg: &str,
    ty: &str,
    qos: QosProfile,
    mut handle: F,
) -> Result<JoinHandle<()>, Error>
where
    M: DeserializeOwned + Send + Sync + 'static,
    F: FnMut(M) + Send + 'static,
{
    let topic = node
        .create_topic(&topic_name(name)?, MessageTypeName::new(pkg, ty), &qos)
        .map_err(rt(name))?;
    let sub = node
        .create_subscription::<M>(&topic, Some(qos))
        .map_err(rt(name))?;
    Ok(tokio::spawn(async move {
        let stream = sub.async_stream();
        pin_mut!(stream);
        let mut limiter = WarnLimiter::default();
        while let Some(item) = stream.next().await {
            match item {
                Ok((msg, _info)) => handle(msg),
                Err(e) => limiter.warn(name, &format!("cannot decode message: {e:?}")),
            }
        }
    }))
}

/// A warning about an empty frame, once per topic.
fn empty_frame_note(warned: &mut bool, topic: &str, base: &str) {
    if !*warned {
        *warned = true;
        tracing::warn!("{topic}: empty header.frame_id taken as '{base}' (noted once)");
    }
}

fn spawn_inputs(
    node: &mut Node,
    shared: &Arc<Mutex<Shared>>,
    base: &str,
    joint_names: &[String],
    mode: Mode,
) -> Result<Vec<JoinHandle<()>>, Error> {
    let mut tasks = Vec::new();

    let (sh, b) = (shared.clone(), base.to_string());
    let (mut warned, mut limiter) = (false, WarnLimiter::default());
    tasks.push(subscribe(
        node,
        "/goal",
        "geometry_msgs",
        "PointStamped",
        IN_QOS,
        move |m: PointStamped| {
            let mut s = sh.lock().expect("shared state");
            match inputs::goal_from_point(&m, &b) {
                Ok((g, empty)) => {
                    s.goal = g;
                    s.goal_generation += 1;
                    if empty {
                        empty_frame_note(&mut warned, "/goal", &b);
                    }
                }
                Err(e) => {
                    s.rejected_inputs += 1;
                    limiter.warn("/goal", &e);
                }
            }
        },
    )?);

    let (sh, b) = (shared.clone(), base.to_string());
    let (mut warned, mut limiter) = (false, WarnLimiter::default());
    tasks.push(subscribe(
        node,
        "/obstacle",
        "geometry_msgs",
        "PointStamped",
        IN_QOS,
        move |m: PointStamped| {
            let mut s = sh.lock().expect("shared state");
            match inputs::apply_point(&mut s.obstacles, &m, &b, Instant::now()) {
                Ok(empty) if empty => empty_frame_note(&mut warned, "/obstacle", &b),
                Ok(_) => {}
                Err(e) => {
                    s.rejected_inputs += 1;
                    limiter.warn("/obstacle", &e);
                }
            }
        },
    )?);

    let (sh, b) = (shared.clone(), base.to_string());
    let (mut warned, mut limiter) = (false, WarnLimiter::default());
    tasks.push(subscribe(
        node,
        "/obstacles",
        "visualization_msgs",
        "MarkerArray",
        IN_QOS,
        move |m: MarkerArray| {
            let mut s = sh.lock().expect("shared state");
            let (errors, empty) = inputs::apply_markers(&mut s.obstacles, &m, &b, Instant::now());
            if empty {
                empty_frame_note(&mut warned, "/obstacles", &b);
            }
            s.rejected_inputs += errors.len() as u64;
            if !errors.is_empty() {
                // One line per message, so the limiter counts messages, not markers.
                let text: Vec<String> = errors.iter().map(ToString::to_string).collect();
                limiter.warn("/obstacles", &text.join("; "));
            }
        },
    )?);

    if mode == Mode::External {
        let sh = shared.clone();
        let names = joint_names.to_vec();
        let mut q = vec![0.0; names.len()];
        let mut limiter = WarnLimiter::default();
        tasks.push(subscribe(
            node,
            "/joint_states",
            "sensor_msgs",
            "JointState",
            STATE_IN_QOS,
            move |m: JointState| match inputs::joint_positions(&m, &names, &mut q) {
                Ok(()) => {
                    let mut s = sh.lock().expect("shared state");
                    s.joint_state = Some((q.clone(), Instant::now()));
                }
                Err(e) => {
                    sh.lock().expect("shared state").rejected_inputs += 1;
                    limiter.warn("/joint_states", &e);
                }
            },
        )?);
    }
    Ok(tasks)
}

/// Builds the node and runs it until SIGINT/SIGTERM.
pub async fn serve(params: Params) -> Result<(), Error> {
    let settings = params.settings().clone();
    let urdf = resolve_urdf(&settings.node.urdf)?;
    let arm = urdf.arm()?;
    let control = ControlLoop::new(arm.clone(), &params)?;
    let base = arm.base_frame.clone();
    let mode = settings.node.mode;
    let shared = Arc::new(Mutex::new(Shared::new(params.clone())));

    let disc = discovery_settings()?;
    let mut builder = DomainParticipantBuilder::new(disc.domain_id);
    if disc.localhost_only {
        builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
    }
    let participant = builder.build().map_err(rt("DDS participant"))?;
    let context = Context::from_domain_participant(participant).map_err(rt("ROS context"))?;

    let arm_arc = Arc::new(arm.clone());
    let mut options = NodeOptions::new()
        .enable_rosout(true)
        .parameter_validator(params::validator(arm_arc.clone(), shared.clone()))
        .parameter_set_action(params::set_action(arm_arc, shared.clone()));
    for (name, value) in params::declarations(&params) {
        options = options.declare_parameter(&name, value);
    }
    let mut node = context
        .new_node(
            NodeName::new("/", NODE_NAME).map_err(rt("node name"))?,
            options,
        )
        .map_err(rt("ROS node"))?;

    let publishers = Publishers {
        joint_states: match mode {
            Mode::Sim => Some(publisher(
                &mut node,
                "/joint_states",
                "sensor_msgs",
                "JointState",
                OUT_QOS,
            )?),
            Mode::External => None,
        },
        commands: match mode {
            Mode::External => Some(publisher(
                &mut node,
                &settings.node.command_topic,
                "std_msgs",
                "Float64MultiArray",
                OUT_QOS,
            )?),
            Mode::Sim => None,
        },
        closest: publisher(
            &mut node,
            "/closest_point",
            "visualization_msgs",
            "MarkerArray",
            OUT_QOS,
        )?,
        diagnostics: publisher(
            &mut node,
            "/diagnostics",
            "diagnostic_msgs",
            "DiagnosticArray",
            OUT_QOS,
        )?,
    };
    let description = {
        let p = publisher(
            &mut node,
            "/robot_description",
            "std_msgs",
            "String",
            LATCHED_QOS,
        )?;
        p.publish(StringMsg {
            data: urdf.text.clone().into_owned(),
        })
        .map_err(rt("/robot_description"))?;
        p
    };
    let queue = PublishQueue::start(publishers).map_err(rt("publishing thread"))?;
    let tasks = spawn_inputs(&mut node, &shared, &base, &arm.joint_names, mode)?;
    let spinner = tokio::spawn(node.spinner().map_err(rt("spinner"))?.spin());

    let mut sigint = signal(SignalKind::interrupt()).map_err(rt("SIGINT handler"))?;
    let mut sigterm = signal(SignalKind::terminate()).map_err(rt("SIGTERM handler"))?;
    tracing::info!(
        "node {NODE_NAME} up: domain {}, {}, mode {:?}, controller {}, {} Hz, {} joints from {}",
        disc.domain_id,
        if disc.localhost_only {
            "loopback only"
        } else {
            "all interfaces"
        },
        mode,
        control.controller_name(),
        settings.node.rate_hz,
        arm.dof(),
        urdf.origin
    );

    // The loop runs on its own thread (src/node/runner.rs); this task only waits for a
    // signal (or the loop thread's end) and then shuts down in order.
    let (source, clock_task) = if settings.node.use_sim_time {
        let sim = Arc::new(SimClock::new());
        let task = clock::subscribe_clock(&mut node, sim.clone())?;
        (TimeSource::Sim(sim), Some(task))
    } else {
        (TimeSource::Wall, None)
    };
    let runner = runner::spawn(control, shared.clone(), queue, source, base.clone())
        .map_err(rt("control thread"))?;
    let signal_name = tokio::select! {
        _ = sigint.recv() => "SIGINT",
        _ = sigterm.recv() => "SIGTERM",
        _ = runner.exited() => "the control thread's end",
    };
    let t_stop = Instant::now();
    tracing::info!("{signal_name}: shutting down");
    // The runner leaves the robot commanded to stand still (external mode) before it ends.
    let stopped = runner.stop();
    let tasks: Vec<_> = tasks.into_iter().chain(clock_task).collect();
    for t in &tasks {
        t.abort();
    }
    for t in tasks {
        let _ = t.await;
    }
    drop(stopped.queue.and_then(PublishQueue::finish)); // publishes what is queued, then the publishers go
    drop(description);
    drop(node); // signals the spinner to stop
    let _ = tokio::time::timeout(Duration::from_millis(300), spinner).await;
    drop(context);
    tracing::info!(
        "left the graph in {:.0} ms",
        t_stop.elapsed().as_secs_f64() * 1e3
    );
    if stopped.panicked {
        return Err(Error::runtime("the control thread panicked"));
    }
    Ok(())
}
