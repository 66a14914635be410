//! DDS plumbing: participant (domain id and loopback from the environment), node (name,
//! namespace and remaps from the command line), parameter services, `/rosout`,
//! publishers and subscriptions (declared in [`super::interface`]), starting the control
//! thread (`runner.rs`) and a clean shutdown.

use std::net::Ipv4Addr;
use std::ops::{Deref, DerefMut};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use futures::{pin_mut, StreamExt};
use ros2_client::{Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher};
use rustdds::{DomainParticipant, DomainParticipantBuilder, RTPSEntity, TopicKind};
use serde::{de::DeserializeOwned, Serialize};
use tokio::signal::unix::{signal, SignalKind};
use tokio::task::JoinHandle;

use super::control::ControlLoop;
use super::diagnostics;
use super::inputs;
use super::interface::{
    self as decl, input_policies, Topic, TopicName, EVENTS_QOS, MAX_REQUEST_BYTES, SERVICE_QOS,
};
use super::live;
use super::liveness::{self, Heartbeat};
use super::msgs::*;
use super::params::NodeParams;
use super::publish::{PublishQueue, Publishers};
use super::runner::{self, Abnormal};
use super::shared::{Shared, WarnLimiter};
use super::startup::StartupParams;
use crate::rcl::clock::{self, SimClock, TimeSource};
use crate::rcl::log_limit::{self, RustddsLimit};
use crate::rcl::logging::Logging;
use crate::rcl::names::{split_name, NodeNames};
use crate::rcl::param_server::{ParamServer, ServerHost, ServiceQos};
use crate::rcl::param_services::ParamServices;
use crate::rcl::peers::{self, DuplicateWatch};
use crate::rcl::rosout;
use crate::{resolve_urdf, Error, Settings, POINT_NS};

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

/// A declared topic's name, resolved for this node (namespace, remaps) and checked.
/// The name lives as long as the process (the warning limiter keys on `&'static str`;
/// there are a dozen of these, made once).
fn resolve(names: &NodeNames, t: &Topic, settings: &Settings) -> Result<&'static str, Error> {
    let name = match t.name {
        TopicName::Fixed(n) => n,
        TopicName::Parameter("command_topic") => settings.node.command_topic.as_str(),
        TopicName::Parameter(p) => return Err(Error::config(p, "not a topic parameter")),
    };
    let full = names.resolve_topic(name)?;
    Ok(Box::leak(full.into_boxed_str()))
}

/// The ROS node and its DDS participant: subscriptions make their topics on the
/// participant (with resource limits, [`decl::input_policies`]), as ros2-client's
/// `Node::create_topic` cannot; everything else goes through the node (`Deref`).
struct Dds {
    node: Node,
    participant: DomainParticipant,
    name: NodeName,
}

impl Deref for Dds {
    type Target = Node;
    fn deref(&self) -> &Node {
        &self.node
    }
}

impl DerefMut for Dds {
    fn deref_mut(&mut self) -> &mut Node {
        &mut self.node
    }
}

/// The participant of `disc`'s domain: loopback only if asked (RustDDS then also binds
/// its sockets to 127.0.0.1, vendor/rustdds), refusing samples over
/// [`decl::MAX_SAMPLE_BYTES`].
fn participant(disc: &DiscoverySettings) -> Result<DomainParticipant, Error> {
    let mut builder = DomainParticipantBuilder::new(disc.domain_id)
        .max_received_sample_size(decl::MAX_SAMPLE_BYTES);
    if disc.localhost_only {
        builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
    }
    builder.build().map_err(rt("DDS participant"))
}

/// The DDS topic of input `t` on `full` (a resolved, absolute name), with the resource
/// limits of [`decl::input_policies`]. RustDDS keys its sample cache by topic name and
/// only ever raises a cache's limit, so every reader of the topic in this participant
/// must come through here (ros2-client's own readers use other topics).
fn input_topic(dds: &Dds, full: &str, t: &Topic) -> Result<rustdds::Topic, Error> {
    dds.participant
        .create_topic(
            ros_name(full)?.to_dds_name("rt", &dds.name, ""),
            MessageTypeName::new(t.package, t.message).dds_msg_type(),
            &decl::input_policies(&t.qos),
            TopicKind::NoKey,
        )
        .map_err(rt(full))
}

fn ros_name(full: &str) -> Result<Name, Error> {
    let (ns, base) = split_name(full);
    Name::new(ns, base).map_err(|e| Error::config(full, format!("bad topic name: {e:?}")))
}

fn publisher<M: Serialize>(node: &mut Node, full: &str, t: &Topic) -> Result<Publisher<M>, Error> {
    let topic = node
        .create_topic(
            &ros_name(full)?,
            MessageTypeName::new(t.package, t.message),
            &t.qos,
        )
        .map_err(rt(full))?;
    node.create_publisher(&topic, Some(t.qos.clone()))
        .map_err(rt(full))
}

fn subscribe<M, F>(
    node: &mut Dds,
    name: &'static str,
    t: &Topic,
    mut handle: F,
) -> Result<JoinHandle<()>, Error>
where
    M: DeserializeOwned + Send + Sync + 'static,
    F: FnMut(M) + Send + 'static,
{
    let topic = input_topic(node, name, t)?;
    let sub = node
        .create_subscription::<M>(&topic, Some(t.qos.clone()))
        .map_err(rt(name))?;
    Ok(tokio::spawn(async move {
        let stream = sub.async_stream();
        pin_mut!(stream);
        let mut limiter = WarnLimiter::default();
        while let Some(item) = stream.next().await {
            match item {
                Ok((msg, _info)) => handle(msg),
                Err(e) => {
                    limiter.warn(name, &format!("cannot decode message: {e:?}"));
                }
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

/// Decodes a goal message on a (resolved) topic for a base frame: the goal, and whether
/// the frame was empty.
pub(super) type GoalDecoder<M> =
    fn(&str, &M, &str) -> Result<(nalgebra::Vector2<f64>, bool), Error>;

/// The handler of one goal topic: `decode` turns its message into a goal. The live view's
/// goals from a viewer go through it too (`live::goal`): one rule set for every goal.
pub(super) fn goal_handler<M: 'static>(
    shared: &Arc<Mutex<Shared>>,
    topic: &'static str,
    base: &str,
    decode: GoalDecoder<M>,
) -> impl FnMut(M) + Send + 'static {
    let (sh, b) = (shared.clone(), base.to_string());
    let (mut warned, mut limiter) = (false, WarnLimiter::default());
    move |m: M| {
        let decoded = decode(topic, &m, &b);
        {
            let mut s = sh.lock().expect("shared state");
            match &decoded {
                Ok((g, _)) => {
                    s.goal = *g;
                    s.goal_generation += 1;
                }
                Err(_) => s.rejected_inputs += 1,
            }
        }
        match decoded {
            Ok((_, true)) => empty_frame_note(&mut warned, topic, &b),
            Ok(_) => {}
            Err(e) => {
                limiter.warn(topic, &e);
            }
        }
    }
}

fn spawn_inputs(
    node: &mut Dds,
    names: &NodeNames,
    shared: &Arc<Mutex<Shared>>,
    base: &str,
    joint_names: &[String],
    settings: &Settings,
    sim_clock: Option<Arc<SimClock>>,
) -> Result<Vec<JoinHandle<()>>, Error> {
    let mut tasks = Vec::new();
    let name = |t: &Topic| resolve(names, t, settings);

    // Each closure decodes before taking the lock, holds it only to apply the result, and
    // logs after releasing it (logging is I/O; the loop takes the same lock every tick).
    for t in [decl::GOAL, decl::CLICKED_POINT] {
        let topic = name(&t)?;
        let handler = goal_handler(shared, topic, base, inputs::stamped_point);
        tasks.push(subscribe::<PointStamped, _>(node, topic, &t, handler)?);
    }
    let topic = name(&decl::GOAL_POSE)?;
    let handler = goal_handler(shared, topic, base, inputs::goal_from_pose);
    tasks.push(subscribe::<PoseStamped, _>(
        node,
        topic,
        &decl::GOAL_POSE,
        handler,
    )?);

    let (sh, b) = (shared.clone(), base.to_string());
    let (mut warned, mut limiter) = (false, WarnLimiter::default());
    let topic = name(&decl::OBSTACLE)?;
    tasks.push(subscribe(
        node,
        topic,
        &decl::OBSTACLE,
        move |m: PointStamped| {
            let decoded = inputs::stamped_point(topic, &m, &b);
            let applied = {
                let mut s = sh.lock().expect("shared state");
                let r = decoded.and_then(|(c, empty)| {
                    let now = Some(Instant::now());
                    s.obstacles.upsert(POINT_NS, 0, c, 0.0, now).map(|()| empty)
                });
                if r.is_err() {
                    s.rejected_inputs += 1;
                }
                r
            };
            match applied {
                Ok(true) => empty_frame_note(&mut warned, topic, &b),
                Ok(false) => {}
                Err(e) => {
                    limiter.warn(topic, &e);
                }
            }
        },
    )?);

    let (sh, b) = (shared.clone(), base.to_string());
    let (mut warned, mut limiter) = (false, WarnLimiter::default());
    let topic = name(&decl::OBSTACLES)?;
    tasks.push(subscribe(
        node,
        topic,
        &decl::OBSTACLES,
        move |m: MarkerArray| {
            let update = inputs::decode_markers(topic, &m, &b);
            drop(m); // a large array is freed before the lock, not under it
            let report = {
                let mut s = sh.lock().expect("shared state");
                let report = update.apply(&mut s.obstacles, Instant::now());
                s.rejected_inputs += report.rejected;
                report
            };
            if report.empty_frame {
                empty_frame_note(&mut warned, topic, &b);
            }
            if !report.errors.is_empty() {
                // One line per message, so the limiter counts messages, not markers; the
                // first few reasons and a count of the rest.
                const SHOWN: usize = 8;
                let mut text: Vec<String> = report
                    .errors
                    .iter()
                    .take(SHOWN)
                    .map(ToString::to_string)
                    .collect();
                if report.errors.len() > SHOWN {
                    text.push(format!("and {} more", report.errors.len() - SHOWN));
                }
                limiter.warn(topic, &text.join("; "));
            }
        },
    )?);

    if decl::JOINT_STATES_IN.modes.includes(settings.node.mode) {
        let sh = shared.clone();
        let names = joint_names.to_vec();
        let mut q = vec![0.0; names.len()];
        let (mut noted, mut limiter) = (false, WarnLimiter::default());
        let topic = name(&decl::JOINT_STATES_IN)?;
        tasks.push(subscribe(
            node,
            topic,
            &decl::JOINT_STATES_IN,
            move |m: JointState| {
                let arrival = Instant::now();
                // The stamps' clock now: the wall clock, or /clock with use_sim_time
                // (none before the first /clock: the arrival counts).
                let now = match &sim_clock {
                    None => Some(stamp_now()),
                    Some(c) => c.now().map(Time::from_nanos),
                };
                match inputs::joint_positions(topic, &m, &names, &mut q) {
                    Ok(()) => {
                        let (used, timeout) = {
                            let mut s = sh.lock().expect("shared state");
                            let timeout = s.params.settings().node.state_timeout;
                            let timeout = Duration::from_secs_f64(timeout);
                            let (at, used) = match now {
                                Some(now) => {
                                    inputs::state_time(m.header.stamp, arrival, now, timeout)
                                }
                                None => (arrival, inputs::StateTime::Arrival),
                            };
                            s.joint_state = Some((q.clone(), at));
                            (used, timeout)
                        };
                        match used {
                            inputs::StateTime::Arrival if !noted && now.is_some() => {
                                noted = true;
                                tracing::warn!(
                                    "{topic}: header.stamp is zero, ahead of this clock or \
                                     from another clock (more than a day away); the \
                                     state's age counts from its arrival (noted once)"
                                );
                            }
                            inputs::StateTime::Stale => {
                                let age =
                                    now.map_or(0, |n| n.to_nanos()) - m.header.stamp.to_nanos();
                                limiter.warn(
                                    topic,
                                    &format!(
                                        "header.stamp {:.3} s before its arrival, older \
                                         than state_timeout ({:.3} s): the state is stale, \
                                         the arm is held (a driver on another machine \
                                         needs its clock synchronised with this one)",
                                        age as f64 * 1e-9,
                                        timeout.as_secs_f64()
                                    ),
                                );
                            }
                            _ => {}
                        }
                    }
                    Err(e) => {
                        sh.lock().expect("shared state").rejected_inputs += 1;
                        limiter.warn(topic, &e);
                    }
                }
            },
        )?);
    }
    Ok(tasks)
}

/// The watcher of [`liveness`] on the tokio runtime: every [`liveness::BEAT_PERIOD`] it
/// checks RustDDS's threads and stamps `heartbeat`; on a fault it records it and stops.
/// Once a second it also reports how many of RustDDS's log lines `limit` suppressed.
fn spawn_liveness_watch(heartbeat: Arc<Heartbeat>, limit: RustddsLimit) -> JoinHandle<()> {
    tokio::spawn(async move {
        let mut every = tokio::time::interval(liveness::BEAT_PERIOD);
        every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut watch = liveness::ThreadWatch::new(clock::monotonic_ns());
        for k in 1u64.. {
            every.tick().await;
            if k % 10 == 0 {
                let n = limit.take_suppressed();
                if n > 0 {
                    tracing::warn!(
                        "{n} log lines of RustDDS suppressed in the last second (at most {} \
                         a second per line of its source)",
                        log_limit::PER_SECOND
                    );
                }
            }
            let threads = liveness::sample_threads();
            if let Some(why) = watch.check(clock::monotonic_ns(), threads) {
                heartbeat.set_fault(why);
                return;
            }
            heartbeat.heard_now();
        }
    })
}

/// Builds the node `names` on the start-up parameters `start` and runs it until
/// SIGINT/SIGTERM; `logging`'s records go out on `/rosout`.
pub async fn serve(names: NodeNames, start: StartupParams, logging: Logging) -> Result<(), Error> {
    let StartupParams { params, .. } = start;
    let settings = params.settings().clone();
    let urdf = resolve_urdf(&settings.node.urdf)?;
    let arm = urdf.arm()?;
    let control = ControlLoop::new(arm.clone(), &params)?;
    let base = arm.base_frame.clone();
    let mode = settings.node.mode;
    let shared = Arc::new(Mutex::new(Shared::new(params.clone())));
    let fqn = names.fully_qualified_name();
    // Before DDS: a bad address or a port in use stops start-up with nothing to undo.
    let (live_server, live_sender) = match settings.node.foxglove_port {
        0 => (None, None),
        port => {
            let cfg = live::LiveConfig {
                address: settings.node.foxglove_address.clone(),
                port,
                arm: arm.clone(),
                urdf: urdf.text.clone().into_owned(),
                base: base.clone(),
            };
            let (server, sender) = live::start(cfg, &shared).await?;
            tracing::info!(
                "live view: http://{a}/ in a browser, ws://{a} in Foxglove (docs/live-view.md)",
                a = server.addr
            );
            (Some(server), Some(sender))
        }
    };

    let disc = discovery_settings()?;
    let participant = participant(&disc)?;
    let context =
        Context::from_domain_participant(participant.clone()).map_err(rt("ROS context"))?;

    // Our own parameter services (real descriptors) and /rosout (from tracing), so
    // ros2-client's are off.
    let options = NodeOptions::new()
        .enable_rosout(false)
        .start_parameter_services(false);
    let node_name = NodeName::new(names.namespace(), names.name()).map_err(rt("node name"))?;
    let mut node = Dds {
        node: context
            .new_node(node_name.clone(), options)
            .map_err(rt("ROS node"))?,
        participant,
        name: node_name,
    };

    let name = |t: &Topic| resolve(&names, t, &settings);
    let publishers = Publishers {
        joint_states: match decl::JOINT_STATES_OUT.modes.includes(mode) {
            true => Some(publisher(
                &mut node,
                name(&decl::JOINT_STATES_OUT)?,
                &decl::JOINT_STATES_OUT,
            )?),
            false => None,
        },
        commands: match decl::COMMANDS.modes.includes(mode) {
            true => Some(publisher(
                &mut node,
                name(&decl::COMMANDS)?,
                &decl::COMMANDS,
            )?),
            false => None,
        },
        closest: publisher(&mut node, name(&decl::CLOSEST_POINT)?, &decl::CLOSEST_POINT)?,
        diagnostics: publisher(&mut node, name(&decl::DIAGNOSTICS)?, &decl::DIAGNOSTICS)?,
    };
    let description = {
        let topic = name(&decl::ROBOT_DESCRIPTION)?;
        let p = publisher(&mut node, topic, &decl::ROBOT_DESCRIPTION)?;
        p.publish(StringMsg {
            data: urdf.text.clone().into_owned(),
        })
        .map_err(rt(topic))?;
        p
    };
    let rosout_task = match logging.rosout {
        Some(rx) => {
            let publisher = rosout::publisher(&mut node)?;
            // ROSOUT_QOS fails rather than waits on a full window: a plain publish never
            // blocks the task; a record that does not fit is dropped.
            Some(tokio::spawn(rosout::forward(rx, move |log| {
                let _ = publisher.publish(log);
                std::future::ready(())
            })))
        }
        None => None,
    };
    let qos = ServiceQos {
        service: SERVICE_QOS,
        request_topic: input_policies(&SERVICE_QOS),
        max_request_bytes: MAX_REQUEST_BYTES,
        events: EVENTS_QOS,
    };
    let host = ServerHost {
        node: &mut node.node,
        participant: &node.participant,
        node_name: &node.name,
        qos: &qos,
    };
    let param_server = ParamServer::new(host, &names)?;
    let services = Arc::new(ParamServices::new(
        NodeParams::new(Arc::new(arm.clone()), shared.clone()),
        fqn.clone(),
    ));
    param_server
        .publish_event(services.declared_event(stamp_now()))
        .await;
    let param_task = tokio::spawn(param_server.serve(services, stamp_now));
    let queue = PublishQueue::start(publishers).map_err(rt("publishing thread"))?;
    let sim_clock = settings
        .node
        .use_sim_time
        .then(|| Arc::new(SimClock::new()));
    let mut tasks = spawn_inputs(
        &mut node,
        &names,
        &shared,
        &base,
        &arm.joint_names,
        &settings,
        sim_clock.clone(),
    )?;
    let heartbeat = Arc::new(Heartbeat::new());
    tasks.push(spawn_liveness_watch(
        heartbeat.clone(),
        logging.rustdds_limit.clone(),
    ));
    let spinner = tokio::spawn(node.spinner().map_err(rt("spinner"))?.spin());
    // After spinner(): ros2-client hands out graph events only to a node with a spinner.
    if let Some(events) = node.status_receiver() {
        let own = ros2_client::Gid::from(node.participant.guid());
        let watch = DuplicateWatch::new(own, &fqn);
        tasks.push(tokio::spawn(peers::warn_duplicates(events, watch)));
    }

    let mut sigint = signal(SignalKind::interrupt()).map_err(rt("SIGINT handler"))?;
    let mut sigterm = signal(SignalKind::terminate()).map_err(rt("SIGTERM handler"))?;
    let hardware_id = diagnostics::hardware_id(
        &fqn,
        &host_name(),
        std::process::id(),
        node.participant.guid().prefix.as_ref(),
    );
    tracing::info!(
        "node {fqn} up: domain {}, {}, mode {:?}, controller {}, {} Hz, {} joints from {}; \
         hardware_id {hardware_id}",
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
    let (source, clock_task) = match sim_clock {
        Some(sim) => {
            let task = clock::subscribe_clock(&mut node, sim.clone())?;
            (TimeSource::Sim(sim), Some(task))
        }
        None => (TimeSource::Wall, None),
    };
    let runner = runner::spawn(
        control,
        shared.clone(),
        queue,
        source,
        runner::LoopLinks {
            base: base.clone(),
            hardware_id: hardware_id.clone(),
            heartbeat,
            live: live_sender,
        },
    )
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
    if let Some(Abnormal::Deaf(_)) = &stopped.abnormal {
        // The orderly shutdown below goes through the DDS that failed: bound it.
        std::thread::spawn(|| {
            std::thread::sleep(liveness::EXIT_GRACE);
            eprintln!("arm8r: DDS does not let the node shut down in order; exiting (1)");
            std::process::exit(1);
        });
    }
    if let Some(s) = live_server {
        s.stop(); // after the runner: its sender is gone, so the encoder ends
    }
    let tasks: Vec<_> = tasks.into_iter().chain(clock_task).collect();
    for t in tasks.iter().chain([&param_task]).chain(&rosout_task) {
        t.abort();
    }
    for t in tasks.into_iter().chain([param_task]).chain(rosout_task) {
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
    match stopped.abnormal {
        Some(Abnormal::Panicked) => Err(Error::runtime("the control thread panicked")),
        Some(Abnormal::Deaf(why)) => Err(Error::runtime(why)),
        None => Ok(()),
    }
}

/// This host's name (`gethostname`), "unknown-host" if it cannot be read.
fn host_name() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: `buf` is valid for writes of its length; on success the name is
    // NUL-terminated within it (the last byte stays 0 if it was cut).
    let r = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len() - 1) };
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    match std::str::from_utf8(&buf[..end]) {
        Ok(name) if r == 0 && !name.is_empty() => name.to_string(),
        _ => "unknown-host".into(),
    }
}
