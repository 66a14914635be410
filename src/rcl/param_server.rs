//! The parameter services of [`super::param_services`] on DDS (ros2-client 0.12), and
//! `/parameter_events`.
//!
//! Use with `NodeOptions::start_parameter_services(false)` so ros2-client does not
//! create servers of the same names: [`ParamServer::new`] creates the six
//! `~/describe_parameters`, `~/get_parameters`, `~/get_parameter_types`,
//! `~/list_parameters`, `~/set_parameters` and `~/set_parameters_atomically` servers
//! (service types `rcl_interfaces/srv/...`, the request/reply mapping rmw_fastrtps uses)
//! and a `/parameter_events` publisher; [`ParamServer::serve`] answers requests until
//! its task is aborted.

use std::sync::Arc;
use std::time::{Duration, Instant};

use futures::stream::{self, BoxStream, StreamExt};
use ros2_client::qos::QosProfile;
use ros2_client::{
    MessageTypeName, Name, Node, NodeName, Publisher, RmwRequestId, Server, ServiceMapping,
    ServiceTypeName,
};
use rustdds::{DomainParticipant, QosPolicies, TopicKind};

use super::names::{split_name, NodeNames};
use super::param_services::{ParamBackend, ParamServices};
use super::rcl_interfaces::*;
use crate::error::Error;
use ros2_client::builtin_interfaces::Time;

/// The parameter services, relative to the node's name (`~/` is `/<ns>/<name>/`).
pub const PARAMETER_SERVICES: [&str; 6] = [
    "describe_parameters",
    "get_parameters",
    "get_parameter_types",
    "list_parameters",
    "set_parameters",
    "set_parameters_atomically",
];

/// The QoS a node gives its parameter services (its choice of DDS limits).
#[derive(Debug, Clone)]
pub struct ServiceQos {
    /// The services' request and reply QoS (its depth bounds the request topics).
    pub service: QosProfile,
    /// The DDS policies of each request topic, made before ros2-client's reader
    /// (`request_topic` below): the service QoS with ResourceLimits of its depth.
    pub request_topic: QosPolicies,
    /// The largest request a request topic takes [bytes]: larger ones are refused before
    /// they are cached (vendored RustDDS patch 6), so a flood of them pins no memory.
    pub max_request_bytes: usize,
    /// `/parameter_events`.
    pub events: QosProfile,
}

/// The six service names for `node`, in the order describe, get, get_types, list,
/// set, set_atomically (remap rules for services apply).
pub fn service_names(node: &NodeNames) -> Result<[String; 6], Error> {
    let r = |base: &str| node.resolve_service(&format!("~/{base}"));
    let [d, g, t, l, s, sa] = PARAMETER_SERVICES;
    Ok([r(d)?, r(g)?, r(t)?, r(l)?, r(s)?, r(sa)?])
}

/// The parameter servers and the event publisher of one node.
pub struct ParamServer {
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomic: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    events: Publisher<ParameterEvent>,
    /// The request topics as [`request_topic`] made them (kept with their servers).
    _request_topics: Vec<rustdds::Topic>,
}

/// Where a server is made: the node, and its participant and name for the request
/// topic made beforehand.
pub struct ServerHost<'a> {
    /// The node the servers belong to.
    pub node: &'a mut Node,
    /// The node's participant (the one its context was made from).
    pub participant: &'a DomainParticipant,
    /// The node's name, which the request topics' DDS names include.
    pub node_name: &'a NodeName,
    /// The services' QoS.
    pub qos: &'a ServiceQos,
}

/// Makes the request topic of service `name` (type `rcl_interfaces/srv/<ty>`) on the
/// participant before ros2-client does, with [`ServiceQos::request_topic`]'s policies
/// (ResourceLimits of the service QoS's depth):
/// RustDDS keeps a topic's samples up to its most generous creator's limit, 64 for one
/// without limits (ros2-client's QosProfile has none), so a request flood pinned 64
/// requests (≤ 1 MiB each) per service. With vendored patch 5 (docs/dds-limits.md) the
/// limit given first holds when ros2-client's reader joins.
/// Its requests are also limited to [`ServiceQos::max_request_bytes`] (vendored patch 6).
fn request_topic(host: &ServerHost, name: &Name, ty: &str) -> Result<rustdds::Topic, Error> {
    let fail = |e| Error::runtime(format!("cannot create the request topic of {name}: {e:?}"));
    let topic = host
        .participant
        .create_topic(
            name.to_dds_name("rq", host.node_name, "Request"),
            format!("rcl_interfaces::srv::dds_::{ty}_Request_"),
            &host.qos.request_topic,
            TopicKind::NoKey,
        )
        .map_err(fail)?;
    host.participant
        .limit_received_sample_size(&topic, host.qos.max_request_bytes)
        .map_err(fail)?;
    Ok(topic)
}

fn server<Req, Resp>(
    host: &mut ServerHost,
    topics: &mut Vec<rustdds::Topic>,
    full: &str,
    ty: &str,
) -> Result<Server<Req, Resp>, Error>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    let (ns, base) = split_name(full);
    let name =
        Name::new(ns, base).map_err(|e| Error::config(full, format!("bad service name: {e}")))?;
    topics.push(request_topic(host, &name, ty)?);
    host.node
        .create_server(
            ServiceMapping::Enhanced,
            &name,
            &ServiceTypeName::new("rcl_interfaces", ty),
            host.qos.service.clone(),
            host.qos.service.clone(),
        )
        .map_err(|e| Error::runtime(format!("cannot create service {full}: {e:?}")))
}

enum Request {
    Describe(RmwRequestId, DescribeParametersRequest),
    Get(RmwRequestId, GetParametersRequest),
    Types(RmwRequestId, GetParameterTypesRequest),
    List(RmwRequestId, ListParametersRequest),
    Set(RmwRequestId, SetParametersRequest),
    SetAtomic(RmwRequestId, SetParametersRequest),
}

impl Request {
    /// Why the request is refused for its size, if it is (param_services::MAX_NAMES).
    fn too_many(&self) -> Option<String> {
        let (service, n) = match self {
            Request::Describe(_, q) => ("describe_parameters", q.names.len()),
            Request::Get(_, q) => ("get_parameters", q.names.len()),
            Request::Types(_, q) => ("get_parameter_types", q.names.len()),
            Request::List(_, q) => ("list_parameters", q.prefixes.len()),
            Request::Set(_, q) => ("set_parameters", q.parameter.len()),
            Request::SetAtomic(_, q) => ("set_parameters_atomically", q.parameter.len()),
        };
        super::param_services::too_many(n).map(|why| format!("{service}: {why}"))
    }
}

/// Logs at most one warning a second (a peer sending garbage must not flood stderr).
struct Quiet {
    last: Option<Instant>,
    suppressed: u64,
}

impl Quiet {
    fn warn(&mut self, what: &str) {
        let now = Instant::now();
        if self
            .last
            .is_some_and(|t| now.duration_since(t) < Duration::from_secs(1))
        {
            self.suppressed += 1;
            return;
        }
        let more = std::mem::take(&mut self.suppressed);
        self.last = Some(now);
        let what: String = what.chars().take(200).collect();
        tracing::warn!("parameter services: {what} ({more} similar suppressed)");
    }
}

impl ParamServer {
    /// Creates the six servers under the node's name (request topics bounded to
    /// the service QoS's depth, [`request_topic`]) and the `/parameter_events` publisher.
    pub fn new(mut host: ServerHost, names: &NodeNames) -> Result<Self, Error> {
        let [d, g, t, l, s, sa] = service_names(names)?;
        let topic = host
            .node
            .create_topic(
                &Name::new("/", "parameter_events").expect("valid name"),
                MessageTypeName::new("rcl_interfaces", "ParameterEvent"),
                &host.qos.events,
            )
            .map_err(|e| Error::runtime(format!("/parameter_events: {e:?}")))?;
        let events = host
            .node
            .create_publisher(&topic, Some(host.qos.events.clone()))
            .map_err(|e| Error::runtime(format!("/parameter_events: {e:?}")))?;
        let (h, mut topics) = (&mut host, Vec::with_capacity(6));
        Ok(Self {
            describe: server(h, &mut topics, &d, "DescribeParameters")?,
            get: server(h, &mut topics, &g, "GetParameters")?,
            types: server(h, &mut topics, &t, "GetParameterTypes")?,
            list: server(h, &mut topics, &l, "ListParameters")?,
            set: server(h, &mut topics, &s, "SetParameters")?,
            set_atomic: server(h, &mut topics, &sa, "SetParametersAtomically")?,
            events,
            _request_topics: topics,
        })
    }

    /// Publishes `event` on `/parameter_events` (dropped with a warning if the send
    /// window is full).
    pub async fn publish_event(&self, event: ParameterEvent) {
        if let Err(e) = self.events.async_publish(event).await {
            tracing::warn!("/parameter_events: event dropped: {e:?}");
        }
    }

    /// Answers requests from `services`, stamping events with `now()`, until the task is
    /// aborted (the request streams never end).
    pub async fn serve<B: ParamBackend + 'static>(
        self,
        services: Arc<ParamServices<B>>,
        now: impl Fn() -> Time + Send,
    ) {
        type Item = ros2_client::ReadResult<Request>;
        let streams: Vec<BoxStream<'_, Item>> = vec![
            self.describe
                .receive_request_stream()
                .map(|r| r.map(|(id, q)| Request::Describe(id, q)))
                .boxed(),
            self.get
                .receive_request_stream()
                .map(|r| r.map(|(id, q)| Request::Get(id, q)))
                .boxed(),
            self.types
                .receive_request_stream()
                .map(|r| r.map(|(id, q)| Request::Types(id, q)))
                .boxed(),
            self.list
                .receive_request_stream()
                .map(|r| r.map(|(id, q)| Request::List(id, q)))
                .boxed(),
            self.set
                .receive_request_stream()
                .map(|r| r.map(|(id, q)| Request::Set(id, q)))
                .boxed(),
            self.set_atomic
                .receive_request_stream()
                .map(|r| r.map(|(id, q)| Request::SetAtomic(id, q)))
                .boxed(),
        ];
        let mut requests = stream::select_all(streams);
        let mut quiet = Quiet {
            last: None,
            suppressed: 0,
        };
        while let Some(item) = requests.next().await {
            if let Some(why) = item.as_ref().ok().and_then(Request::too_many) {
                quiet.warn(&why);
            }
            let sent = match item {
                Err(e) => {
                    quiet.warn(&format!("bad request: {e:?}"));
                    continue;
                }
                Ok(Request::Describe(id, q)) => {
                    self.describe
                        .async_send_response(id, services.describe(&q))
                        .await
                }
                Ok(Request::Get(id, q)) => self.get.async_send_response(id, services.get(&q)).await,
                Ok(Request::Types(id, q)) => {
                    self.types
                        .async_send_response(id, services.get_types(&q))
                        .await
                }
                Ok(Request::List(id, q)) => {
                    self.list.async_send_response(id, services.list(&q)).await
                }
                Ok(Request::Set(id, q)) => {
                    let (resp, events) = services.set(&q, now());
                    let sent = self.set.async_send_response(id, resp).await;
                    for ev in events {
                        self.publish_event(ev).await;
                    }
                    sent
                }
                Ok(Request::SetAtomic(id, q)) => {
                    let (resp, event) = services.set_atomically(&q, now());
                    let sent = self.set_atomic.async_send_response(id, resp).await;
                    if let Some(ev) = event {
                        self.publish_event(ev).await;
                    }
                    sent
                }
            };
            if let Err(e) = sent {
                quiet.warn(&format!("reply not sent: {e:?}"));
            }
        }
    }
}
