//! A small ROS 2 node serving the parameter services of `arm8r::rcl::param_services`
//! over a demo table, so the wire format can be checked against real rclpy
//! (`tests/interop/test_param_services.py`). It also takes rcl's command line:
//!
//! ```text
//! ROS_DOMAIN_ID=200 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
//!   cargo run --example param_services_demo -- --ros-args -r __ns:=/demo -p gain:=2.0
//! ```
//!
//! Parameters: `gain` (double, 0..10), `vmin` ≤ `vmax` (doubles, checked together),
//! `rate_hz` (integer, 1..1000), `mode` (read-only string), `label` (string, any),
//! `use_sim_time` (bool, as every ROS 2 node has).

use std::collections::BTreeMap;
use std::net::Ipv4Addr;
use std::sync::{Arc, Mutex};

use arm8r::node::discovery_settings;
use arm8r::node::interface::{input_policies, EVENTS_QOS, MAX_REQUEST_BYTES, SERVICE_QOS};
use arm8r::node::msgs::Time;
use arm8r::rcl::names::NodeNames;
use arm8r::rcl::param_server::{ParamServer, ServerHost, ServiceQos};
use arm8r::rcl::param_services::{Descriptor, NumericRange, ParamBackend, ParamServices};
use arm8r::rcl::rosout::{self, RosoutLayer};
use arm8r::rcl::ParamValue;
use arm8r::rcl::{params_layering, ros_args};
use arm8r::Error;
use ros2_client::{Context, NodeName, NodeOptions};

const DEFAULTS: &str = "\
param_demo:
  ros__parameters:
    gain: 1.0
    vmin: 0.01
    vmax: 0.5
    rate_hz: 100
    mode: sim
    label: demo
    use_sim_time: false
";

fn descriptor(name: &str) -> Option<Descriptor> {
    let d = |description: &str, range| Descriptor {
        description: description.into(),
        additional_constraints: String::new(),
        read_only: false,
        range,
    };
    let float = |from, to| {
        Some(NumericRange::Floating {
            from,
            to,
            step: 0.0,
        })
    };
    Some(match name {
        "gain" => d("controller gain [1/s]", float(0.0, 10.0)),
        "vmin" => Descriptor {
            additional_constraints: "vmin <= vmax".into(),
            ..d("lowest tool speed [m/s]", float(0.0, 5.0))
        },
        "vmax" => Descriptor {
            additional_constraints: "vmin <= vmax".into(),
            ..d("highest tool speed [m/s]", float(0.0, 5.0))
        },
        "rate_hz" => d(
            "loop rate [Hz]",
            Some(NumericRange::Integer {
                from: 1,
                to: 1000,
                step: 1,
            }),
        ),
        "mode" => Descriptor {
            read_only: true,
            additional_constraints: "one of: sim, external".into(),
            ..d("where joint states come from", None)
        },
        "label" => d("free text", None),
        "use_sim_time" => d("stamp from /clock (every ROS 2 node has it)", None),
        _ => return None,
    })
}

struct Table {
    values: Mutex<BTreeMap<String, ParamValue>>,
    started: Mutex<bool>,
}

impl ParamBackend for Table {
    fn names(&self) -> Vec<String> {
        self.values.lock().expect("table").keys().cloned().collect()
    }
    fn get(&self, name: &str) -> Option<ParamValue> {
        self.values.lock().expect("table").get(name).cloned()
    }
    fn describe(&self, name: &str) -> Option<Descriptor> {
        descriptor(name)
    }
    fn set_atomically(&self, changes: &[(String, ParamValue)]) -> Result<(), String> {
        let result = self.try_set(changes);
        if let Err(reason) = &result {
            tracing::warn!("parameter set refused: {reason}");
        }
        result
    }
}

impl Table {
    fn try_set(&self, changes: &[(String, ParamValue)]) -> Result<(), String> {
        let started = *self.started.lock().expect("table");
        let mut values = self.values.lock().expect("table");
        let mut trial = values.clone();
        for (name, value) in changes {
            let d = descriptor(name).ok_or_else(|| format!("parameter '{name}' is unknown"))?;
            if d.read_only && started && trial.get(name) != Some(value) {
                return Err(format!("parameter '{name}' is read-only"));
            }
            let value = match (&trial.get(name), value) {
                (Some(ParamValue::Double(_)) | None, ParamValue::Integer(i))
                    if name != "rate_hz" =>
                {
                    ParamValue::Double(*i as f64)
                }
                (_, v) => v.clone(),
            };
            if let Some(old) = trial.get(name) {
                if std::mem::discriminant(old) != std::mem::discriminant(&value) {
                    return Err(format!("parameter '{name}' is a {old:?}, not a {value:?}"));
                }
            }
            let in_range = match (d.range, &value) {
                (Some(NumericRange::Floating { from, to, .. }), ParamValue::Double(x)) => {
                    x.is_finite() && (from..=to).contains(x)
                }
                (Some(NumericRange::Integer { from, to, .. }), ParamValue::Integer(x)) => {
                    (from..=to).contains(x)
                }
                (Some(_), _) => false,
                (None, _) => true,
            };
            if !in_range {
                return Err(format!(
                    "parameter '{name}': {value:?} is not a value in its range {:?}",
                    d.range
                ));
            }
            trial.insert(name.clone(), value);
        }
        let num = |k: &str| match trial.get(k) {
            Some(ParamValue::Double(d)) => *d,
            _ => f64::NAN,
        };
        if num("vmin") > num("vmax") {
            return Err(format!(
                "vmin ({}) must not exceed vmax ({})",
                num("vmin"),
                num("vmax")
            ));
        }
        *values = trial;
        Ok(())
    }
}

fn rt<E: std::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> Error {
    move |e| Error::runtime(format!("{what}: {e:?}"))
}

fn main() -> Result<(), Error> {
    let parsed = ros_args::parse(std::env::args())?;
    let names = NodeNames::new("param_demo", "/", &parsed.ros.remaps)?;
    let fqn = names.fully_qualified_name();

    // stderr as usual, and the demo's own records on /rosout.
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    let (rosout_layer, rosout_rx) = RosoutLayer::new(names.logger_name(), rosout::DEFAULT_CAPACITY);
    tracing_subscriber::registry()
        .with(tracing_subscriber::fmt::layer().with_writer(std::io::stderr))
        .with(tracing_subscriber::EnvFilter::new(
            "info,rustdds=error,rustdds::network::udp_listener=off,ros2_client=error",
        ))
        .with(rosout_layer.targets(["param_services_demo"]))
        .init();

    let defaults = params_layering::defaults_from_yaml(DEFAULTS, "defaults")?;
    let cmd =
        params_layering::RclParams::from_sources(&parsed.ros.params, arm8r::param_file::read)?;
    let start: Vec<(String, ParamValue)> = params_layering::layer(defaults, &cmd, &fqn)
        .into_iter()
        .map(|a| (a.name, a.value))
        .collect();
    let table = Table {
        values: Mutex::new(BTreeMap::new()),
        started: Mutex::new(false),
    };
    table
        .set_atomically(&start)
        .map_err(|e| Error::config("parameters", e))?;
    *table.started.lock().expect("table") = true;

    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(rt("tokio"))?;
    runtime.block_on(async move {
        let disc = discovery_settings()?;
        let mut builder = rustdds::DomainParticipantBuilder::new(disc.domain_id);
        if disc.localhost_only {
            builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
        }
        let participant = builder.build().map_err(rt("participant"))?;
        let context =
            Context::from_domain_participant(participant.clone()).map_err(rt("context"))?;
        let options = NodeOptions::new()
            .enable_rosout(false)
            .start_parameter_services(false);
        let node_name = NodeName::new(names.namespace(), names.name()).map_err(rt("node name"))?;
        let mut node = context
            .new_node(node_name.clone(), options)
            .map_err(rt("node"))?;
        let qos = ServiceQos {
            service: SERVICE_QOS,
            request_topic: input_policies(&SERVICE_QOS),
            max_request_bytes: MAX_REQUEST_BYTES,
            events: EVENTS_QOS,
        };
        let host = ServerHost {
            node: &mut node,
            participant: &participant,
            node_name: &node_name,
            qos: &qos,
        };
        let server = ParamServer::new(host, &names)?;
        let rosout_pub = rosout::publisher(&mut node)?;
        // ROSOUT_QOS fails rather than waits on a full window, so a plain publish
        // never blocks the task.
        let rosout_task = tokio::spawn(rosout::forward(rosout_rx, move |log| {
            if rosout_pub.publish(log).is_err() {
                eprintln!("rosout: record dropped");
            }
            std::future::ready(())
        }));
        let services = Arc::new(ParamServices::new(table, fqn.clone()));
        server
            .publish_event(services.declared_event(Time::now()))
            .await;
        let spinner = tokio::spawn(node.spinner().map_err(rt("spinner"))?.spin());
        let serving = tokio::spawn(server.serve(services, Time::now));
        tracing::info!("{fqn} serving its parameters on domain {}", disc.domain_id);

        use tokio::signal::unix::{signal, SignalKind};
        let mut int = signal(SignalKind::interrupt()).map_err(rt("SIGINT"))?;
        let mut term = signal(SignalKind::terminate()).map_err(rt("SIGTERM"))?;
        tokio::select! {
            _ = int.recv() => {}
            _ = term.recv() => {}
        }
        serving.abort();
        let _ = serving.await;
        rosout_task.abort();
        drop(node);
        let _ = tokio::time::timeout(std::time::Duration::from_millis(300), spinner).await;
        drop(context);
        Ok(())
    })
}
