//! The six ROS 2 parameter services, answered from a [`ParamBackend`], as rclpy and
//! rclcpp answer them; [`super::param_server`] puts them on DDS.
//!
//! We serve them ourselves because ros2-client 0.12 fills every descriptor itself
//! (`ParameterDescriptor::from_value`: no description, `read_only: false`, no range)
//! and offers no way to declare one; `NodeOptions::start_parameter_services(false)`
//! turns its own services off (it then still creates its `/parameter_events` writer,
//! which stays silent unless `Node::set_parameter` is called).
//!
//! Semantics, following rclpy's `parameter_service.py` and rclcpp's `node_parameters.cpp`:
//! - `list_parameters`: rclcpp's prefix/depth rules (depth 0 is recursive).
//! - `get_parameters`, `get_parameter_types`, `describe_parameters`: one answer per name;
//!   if any name is unknown the whole answer is empty (rclpy and rclcpp do this).
//! - `set_parameters`: each parameter set on its own, one result each.
//! - `set_parameters_atomically`: all or nothing, one result ([`ParamBackend::set_atomically`]
//!   validates the whole set with its new values before applying any).
//! - Every refusal's reason is cut to [`REASON_MAX`] bytes: a 70 kB reason echoing a
//!   refused value never reached rclpy, and that client got no further replies.
//! - Every accepted set yields one `ParameterEvent` (changed values as applied).
//! - At most [`MAX_NAMES`] names (or parameters, or list prefixes) per request: more is
//!   answered as a request naming an unknown parameter is (empty), and a set is refused
//!   with that reason. `describe_parameters` with 30,000 names took 22.8 s and 100,000
//!   never answered; the node has about 60 parameters.

use super::rcl_interfaces::*;
use crate::rcl::ParamValue;
use ros2_client::builtin_interfaces::Time;

/// Longest reason sent back in a `SetParametersResult`, in bytes.
pub const REASON_MAX: usize = 256;

/// Most names, parameters or prefixes one request may hold (four times the node's
/// parameters: `ros2 param dump` asks for all of them at once).
pub const MAX_NAMES: usize = 256;

/// Why a request of `n` names is refused, if it is.
///
/// # Examples
/// ```
/// use arm8r::rcl::param_services::{too_many, MAX_NAMES};
/// assert_eq!(too_many(MAX_NAMES), None);
/// assert!(too_many(30_000).unwrap().contains("30000 names"));
/// ```
pub fn too_many(n: usize) -> Option<String> {
    (n > MAX_NAMES).then(|| {
        format!("{n} names in one request, more than {MAX_NAMES}: refused (answered empty)")
    })
}

/// The numeric range of a parameter, for its descriptor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NumericRange {
    /// `floating_point_range`.
    Floating {
        /// Lowest allowed value.
        from: f64,
        /// Highest allowed value.
        to: f64,
        /// Step (0: any value in between, as rcl_interfaces defines it).
        step: f64,
    },
    /// `integer_range`.
    Integer {
        /// Lowest allowed value.
        from: i64,
        /// Highest allowed value.
        to: i64,
        /// Step (0: any integer in between, as rcl_interfaces defines it).
        step: u64,
    },
}

/// What `describe_parameters` says about one parameter.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Descriptor {
    /// What it means, with its unit (e.g. "joint speed cap [rad/s]").
    pub description: String,
    /// Constraints a range cannot express, in words ("one of: tprr, apf, qp").
    pub additional_constraints: String,
    /// Whether it is fixed while the node runs.
    pub read_only: bool,
    /// Its numeric range, where it has one.
    pub range: Option<NumericRange>,
}

/// The node's parameter table, as the services need it.
///
/// Implementations keep one table behind their own lock; `set_atomically` must be
/// all or nothing: validate every change against the table *with all the new values*,
/// then apply all of them or none.
pub trait ParamBackend: Send + Sync {
    /// Every parameter name (the services sort them).
    fn names(&self) -> Vec<String>;
    /// A parameter's value, `None` if there is no such parameter.
    fn get(&self, name: &str) -> Option<ParamValue>;
    /// A parameter's descriptor, `None` if there is no such parameter.
    fn describe(&self, name: &str) -> Option<Descriptor>;
    /// Sets all of `changes` or none; `Err` says why (any length: the services cut it).
    fn set_atomically(&self, changes: &[(String, ParamValue)]) -> Result<(), String>;
}

/// `reason` cut to at most [`REASON_MAX`] bytes at a character boundary, marked `…`.
///
/// # Examples
/// ```
/// use arm8r::rcl::param_services::{cap_reason, REASON_MAX};
/// assert_eq!(cap_reason("short"), "short");
/// let long = cap_reason(&"é".repeat(1000));
/// assert!(long.len() <= REASON_MAX && long.ends_with('…'));
/// ```
pub fn cap_reason(reason: &str) -> String {
    if reason.len() <= REASON_MAX {
        return reason.to_string();
    }
    let mark = '…';
    let mut end = REASON_MAX - mark.len_utf8();
    while !reason.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}{mark}", &reason[..end])
}

fn refused(reason: &str) -> SetParametersResult {
    SetParametersResult {
        successful: false,
        reason: cap_reason(reason),
    }
}

/// The parameter services over a backend, for node `node` (its fully-qualified name,
/// which parameter events carry).
pub struct ParamServices<B> {
    backend: B,
    node: String,
}

impl<B: ParamBackend> ParamServices<B> {
    /// Services answering from `backend` for the node named `node_fqn` (`/ns/arm8r`).
    pub fn new(backend: B, node_fqn: impl Into<String>) -> Self {
        Self {
            backend,
            node: node_fqn.into(),
        }
    }

    /// The backend.
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// The node's fully-qualified name.
    pub fn node(&self) -> &str {
        &self.node
    }

    fn sorted_names(&self) -> Vec<String> {
        let mut names = self.backend.names();
        names.sort();
        names.dedup();
        names
    }

    /// `~/list_parameters`, with rclcpp's rules: without prefixes, names with fewer
    /// than `depth` dots (all of them for depth 0); with prefixes, names equal to one or
    /// under `prefix.` within `depth` further levels. `prefixes` in the answer are the
    /// distinct dotted namespaces of the names listed.
    pub fn list(&self, req: &ListParametersRequest) -> ListParametersResponse {
        if too_many(req.prefixes.len()).is_some() {
            return ListParametersResponse {
                result: empty_list(),
            };
        }
        let depth = req.depth;
        let within = |s: &str| depth == 0 || (s.matches('.').count() as u64) < depth;
        let mut result = empty_list();
        for name in self.sorted_names() {
            let listed = if req.prefixes.is_empty() {
                within(&name)
            } else {
                req.prefixes.iter().any(|p| {
                    name == *p
                        || name
                            .strip_prefix(p.as_str())
                            .filter(|rest| rest.starts_with('.'))
                            .is_some_and(within)
                })
            };
            if !listed {
                continue;
            }
            if let Some((ns, _)) = name.rsplit_once('.') {
                if !result.prefixes.iter().any(|p| p == ns) {
                    result.prefixes.push(ns.to_string());
                }
            }
            result.names.push(name);
        }
        ListParametersResponse { result }
    }

    /// `~/get_parameters`: values in request order, or none if a name is unknown.
    pub fn get(&self, req: &GetParametersRequest) -> GetParametersResponse {
        if too_many(req.names.len()).is_some() {
            return GetParametersResponse { values: Vec::new() };
        }
        let values: Option<Vec<ParameterValue>> = req
            .names
            .iter()
            .map(|n| self.backend.get(n).map(|v| ParameterValue::from_value(&v)))
            .collect();
        GetParametersResponse {
            values: values.unwrap_or_default(),
        }
    }

    /// `~/get_parameter_types`: type codes in request order, or none if a name is unknown.
    pub fn get_types(&self, req: &GetParameterTypesRequest) -> GetParameterTypesResponse {
        if too_many(req.names.len()).is_some() {
            return GetParameterTypesResponse { values: Vec::new() };
        }
        let types: Option<Vec<u8>> = req
            .names
            .iter()
            .map(|n| self.backend.get(n).map(|v| type_code(&v)))
            .collect();
        GetParameterTypesResponse {
            values: types.unwrap_or_default(),
        }
    }

    /// `~/describe_parameters`: descriptors in request order, or none if a name is
    /// unknown.
    pub fn describe(&self, req: &DescribeParametersRequest) -> DescribeParametersResponse {
        if too_many(req.names.len()).is_some() {
            return DescribeParametersResponse { values: Vec::new() };
        }
        let descriptors: Option<Vec<ParameterDescriptor>> =
            req.names.iter().map(|n| self.descriptor(n)).collect();
        DescribeParametersResponse {
            values: descriptors.unwrap_or_default(),
        }
    }

    fn descriptor(&self, name: &str) -> Option<ParameterDescriptor> {
        let value = self.backend.get(name)?;
        let d = self.backend.describe(name)?;
        let (mut floating_point_range, mut integer_range) = (Vec::new(), Vec::new());
        match d.range {
            Some(NumericRange::Floating { from, to, step }) => {
                floating_point_range.push(FloatingPointRange {
                    from_value: from,
                    to_value: to,
                    step,
                })
            }
            Some(NumericRange::Integer { from, to, step }) => integer_range.push(IntegerRange {
                from_value: from,
                to_value: to,
                // rcl_interfaces' `uint64 step` is an i64 in ros2-client: the cast keeps
                // the 8 bytes on the wire.
                step: step as i64,
            }),
            None => {}
        }
        Some(ParameterDescriptor {
            name: name.to_string(),
            r#type: type_code(&value),
            description: d.description,
            additional_constraints: d.additional_constraints,
            read_only: d.read_only,
            dynamic_typing: false,
            floating_point_range,
            integer_range,
        })
    }

    /// Converts a request's parameters, refusing unknown names and unusable types.
    fn changes(&self, params: &[Parameter]) -> Result<Vec<(String, ParamValue)>, String> {
        params
            .iter()
            .map(|p| {
                if self.backend.get(&p.name).is_none() {
                    return Err(format!(
                        "parameter '{}' cannot be set because it was not declared",
                        cap_reason(&p.name)
                    ));
                }
                let v = p
                    .value
                    .to_value()
                    .map_err(|e| format!("parameter '{}': {e}", p.name))?;
                Ok((p.name.clone(), v))
            })
            .collect()
    }

    /// The event for an accepted set of `names`: their values as now applied.
    fn event(&self, names: &[&str], stamp: Time) -> ParameterEvent {
        let mut changed: Vec<Parameter> = Vec::new();
        for name in names {
            if changed.iter().any(|p| p.name == *name) {
                continue;
            }
            if let Some(v) = self.backend.get(name) {
                changed.push(Parameter {
                    name: name.to_string(),
                    value: ParameterValue::from_value(&v),
                });
            }
        }
        ParameterEvent {
            changed_parameters: changed,
            ..parameter_event(stamp, &self.node)
        }
    }

    /// `~/set_parameters`: each parameter on its own; one event per accepted one.
    pub fn set(
        &self,
        req: &SetParametersRequest,
        stamp: Time,
    ) -> (SetParametersResponse, Vec<ParameterEvent>) {
        if let Some(why) = too_many(req.parameter.len()) {
            // One result per parameter, as ROS demands; the reason once (the reply stays
            // small).
            let mut results = vec![refused(""); req.parameter.len()];
            results[0] = refused(&why);
            return (SetParametersResponse { results }, Vec::new());
        }
        let mut results = Vec::with_capacity(req.parameter.len());
        let mut events = Vec::new();
        for p in &req.parameter {
            let outcome = self
                .changes(std::slice::from_ref(p))
                .and_then(|c| self.backend.set_atomically(&c));
            match outcome {
                Ok(()) => {
                    results.push(SetParametersResult {
                        successful: true,
                        reason: String::new(),
                    });
                    events.push(self.event(&[p.name.as_str()], stamp));
                }
                Err(reason) => results.push(refused(&reason)),
            }
        }
        (SetParametersResponse { results }, events)
    }

    /// `~/set_parameters_atomically`: all or nothing; one event if accepted.
    pub fn set_atomically(
        &self,
        req: &SetParametersRequest,
        stamp: Time,
    ) -> (SetParametersAtomicallyResponse, Option<ParameterEvent>) {
        let outcome = match too_many(req.parameter.len()) {
            Some(why) => Err(why),
            None => self
                .changes(&req.parameter)
                .and_then(|c| self.backend.set_atomically(&c)),
        };
        match outcome {
            Ok(()) => {
                let names: Vec<&str> = req.parameter.iter().map(|p| p.name.as_str()).collect();
                let result = SetParametersResult {
                    successful: true,
                    reason: String::new(),
                };
                (
                    SetParametersAtomicallyResponse { result },
                    Some(self.event(&names, stamp)),
                )
            }
            Err(reason) => (
                SetParametersAtomicallyResponse {
                    result: refused(&reason),
                },
                None,
            ),
        }
    }

    /// The event announcing every parameter as new (rclcpp publishes one per declared
    /// parameter at start-up; one event for all of them says the same).
    pub fn declared_event(&self, stamp: Time) -> ParameterEvent {
        let new_parameters = self
            .sorted_names()
            .into_iter()
            .filter_map(|name| {
                let value = ParameterValue::from_value(&self.backend.get(&name)?);
                Some(Parameter { name, value })
            })
            .collect();
        ParameterEvent {
            new_parameters,
            ..parameter_event(stamp, &self.node)
        }
    }
}

/// An empty ListParametersResult (ros2-client gives it no `Default`).
fn empty_list() -> ListParametersResult {
    ListParametersResult {
        names: Vec::new(),
        prefixes: Vec::new(),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use std::collections::BTreeMap;
    use std::sync::Mutex;

    use super::*;

    /// A backend with `lo <= hi` as its cross-parameter rule, `gain` in [0, 10], `mode`
    /// read-only, `rate` an integer.
    pub(crate) struct Fake {
        pub values: Mutex<BTreeMap<String, ParamValue>>,
    }

    impl Fake {
        pub(crate) fn new() -> Self {
            let v = [
                ("lo", ParamValue::Double(0.1)),
                ("hi", ParamValue::Double(0.5)),
                ("gain", ParamValue::Double(1.0)),
                ("mode", ParamValue::String("sim".into())),
                ("rate", ParamValue::Integer(100)),
                ("tprr.a.b", ParamValue::Bool(true)),
                ("tprr.c", ParamValue::Bool(true)),
            ];
            Self {
                values: Mutex::new(v.into_iter().map(|(k, v)| (k.to_string(), v)).collect()),
            }
        }
    }

    impl ParamBackend for Fake {
        fn names(&self) -> Vec<String> {
            self.values.lock().unwrap().keys().rev().cloned().collect()
        }
        fn get(&self, name: &str) -> Option<ParamValue> {
            self.values.lock().unwrap().get(name).cloned()
        }
        fn describe(&self, name: &str) -> Option<Descriptor> {
            self.get(name)?;
            Some(Descriptor {
                description: format!("{name} [unit]"),
                additional_constraints: String::new(),
                read_only: name == "mode",
                range: match name {
                    "gain" => Some(NumericRange::Floating {
                        from: 0.0,
                        to: 10.0,
                        step: 0.0,
                    }),
                    "rate" => Some(NumericRange::Integer {
                        from: 1,
                        to: 1000,
                        step: 1,
                    }),
                    _ => None,
                },
            })
        }
        fn set_atomically(&self, changes: &[(String, ParamValue)]) -> Result<(), String> {
            let mut v = self.values.lock().unwrap();
            let mut trial = v.clone();
            for (name, value) in changes {
                if name == "mode" {
                    return Err(format!("parameter '{name}' is read-only"));
                }
                let old = &trial[name];
                if std::mem::discriminant(old) != std::mem::discriminant(value) {
                    return Err(format!("parameter '{name}' has the wrong type: {value:?}"));
                }
                trial.insert(name.clone(), value.clone());
            }
            let num = |k: &str| match trial[k] {
                ParamValue::Double(d) => d,
                _ => f64::NAN,
            };
            if num("lo") > num("hi") {
                return Err("lo must not exceed hi".into());
            }
            if !(0.0..=10.0).contains(&num("gain")) {
                return Err(format!("gain out of range [0, 10]: {}", num("gain")));
            }
            *v = trial;
            Ok(())
        }
    }

    fn svc() -> ParamServices<Fake> {
        ParamServices::new(Fake::new(), "/ns/arm8r")
    }

    fn param(name: &str, v: ParamValue) -> Parameter {
        Parameter {
            name: name.into(),
            value: ParameterValue::from_value(&v),
        }
    }

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn list_follows_rclcpp() {
        let s = svc();
        let list = |prefixes: &[&str], depth| {
            s.list(&ListParametersRequest {
                prefixes: names(prefixes),
                depth,
            })
            .result
        };
        let all = list(&[], 0);
        assert_eq!(
            all.names,
            ["gain", "hi", "lo", "mode", "rate", "tprr.a.b", "tprr.c"]
        );
        assert_eq!(all.prefixes, ["tprr.a", "tprr"]);
        assert_eq!(list(&[], 1).names, ["gain", "hi", "lo", "mode", "rate"]);
        assert_eq!(list(&["tprr"], 0).names, ["tprr.a.b", "tprr.c"]);
        // The dot after the prefix counts towards the depth, as in rclcpp.
        assert_eq!(list(&["tprr"], 1).names, Vec::<String>::new());
        assert_eq!(list(&["tprr"], 2).names, ["tprr.c"]);
        assert_eq!(list(&["tpr"], 0).names, Vec::<String>::new());
        assert_eq!(list(&["gain"], 1).names, ["gain"]);
    }

    #[test]
    fn get_and_types_answer_in_order_or_not_at_all() {
        let s = svc();
        let r = s.get(&GetParametersRequest {
            names: names(&["rate", "gain"]),
        });
        assert_eq!(r.values[0].to_value().unwrap(), ParamValue::Integer(100));
        assert_eq!(r.values[1].to_value().unwrap(), ParamValue::Double(1.0));
        let t = s.get_types(&GetParameterTypesRequest {
            names: names(&["mode", "rate"]),
        });
        assert_eq!(t.values, [ParameterType::STRING, ParameterType::INTEGER]);
        assert!(s
            .get(&GetParametersRequest {
                names: names(&["rate", "nope"])
            })
            .values
            .is_empty());
        assert!(s
            .get_types(&GetParameterTypesRequest {
                names: names(&["nope"])
            })
            .values
            .is_empty());
    }

    #[test]
    fn describe_carries_description_read_only_and_range() {
        let s = svc();
        let d = s.describe(&DescribeParametersRequest {
            names: names(&["gain", "mode", "rate"]),
        });
        let [gain, mode, rate] = &d.values[..] else {
            panic!("{d:?}")
        };
        assert_eq!(gain.name, "gain");
        assert_eq!(gain.description, "gain [unit]");
        assert_eq!(gain.r#type, ParameterType::DOUBLE);
        assert!(!gain.read_only);
        // ros2-client's range types have no PartialEq: compare their fields.
        let f: Vec<_> = gain
            .floating_point_range
            .iter()
            .map(|r| (r.from_value, r.to_value, r.step))
            .collect();
        assert_eq!(f, [(0.0, 10.0, 0.0)]);
        assert!(gain.integer_range.is_empty());
        assert!(mode.read_only && mode.floating_point_range.is_empty());
        let i: Vec<_> = rate
            .integer_range
            .iter()
            .map(|r| (r.from_value, r.to_value, r.step))
            .collect();
        assert_eq!(i, [(1, 1000, 1)]);
        let d = s.describe(&DescribeParametersRequest {
            names: names(&["gain", "nope"]),
        });
        assert!(d.values.is_empty());
    }

    #[test]
    fn set_is_per_parameter_with_reasons_and_events() {
        let s = svc();
        let t = Time::new(5, 6);
        let req = SetParametersRequest {
            parameter: vec![
                param("gain", ParamValue::Double(2.0)),
                param("gain", ParamValue::Double(20.0)),
                param("mode", ParamValue::String("external".into())),
                param("nope", ParamValue::Bool(true)),
                Parameter {
                    name: "rate".into(),
                    value: not_set(),
                },
            ],
        };
        let (resp, events) = s.set(&req, t);
        let ok: Vec<bool> = resp.results.iter().map(|r| r.successful).collect();
        assert_eq!(ok, [true, false, false, false, false]);
        assert!(
            resp.results[1].reason.contains("range"),
            "{:?}",
            resp.results[1]
        );
        assert!(resp.results[2].reason.contains("read-only"));
        assert!(resp.results[3].reason.contains("not declared"));
        assert!(resp.results[4].reason.contains("NOT_SET"));
        assert_eq!(s.backend().get("gain"), Some(ParamValue::Double(2.0)));
        assert_eq!(events.len(), 1);
        assert_eq!(events[0].node, "/ns/arm8r");
        assert_eq!(events[0].stamp, t);
        let changed = &events[0].changed_parameters;
        assert_eq!(changed.len(), 1);
        assert_eq!(changed[0].name, "gain");
        assert_eq!(changed[0].value.to_value(), Ok(ParamValue::Double(2.0)));
    }

    #[test]
    fn atomic_sets_are_all_or_nothing() {
        let s = svc();
        let t = Time::ZERO;
        // Valid together, invalid one at a time (lo 0.8 > hi 0.5 before hi moves).
        let together = SetParametersRequest {
            parameter: vec![
                param("lo", ParamValue::Double(0.8)),
                param("hi", ParamValue::Double(1.0)),
            ],
        };
        let (r, _) = s.set(&together, t);
        assert!(!r.results[0].successful && r.results[1].successful);
        *s.backend().values.lock().unwrap() = Fake::new().values.into_inner().unwrap();
        let (r, ev) = s.set_atomically(&together, t);
        assert!(r.result.successful, "{:?}", r.result);
        assert_eq!(ev.unwrap().changed_parameters.len(), 2);
        assert_eq!(s.backend().get("lo"), Some(ParamValue::Double(0.8)));
        // Invalid together: nothing changes, not even the valid half.
        let bad = SetParametersRequest {
            parameter: vec![
                param("gain", ParamValue::Double(3.0)),
                param("lo", ParamValue::Double(5.0)),
            ],
        };
        let (r, ev) = s.set_atomically(&bad, t);
        assert!(!r.result.successful && ev.is_none());
        assert!(r.result.reason.contains("lo"));
        assert_eq!(s.backend().get("gain"), Some(ParamValue::Double(1.0)));
        // An unknown name refuses the lot.
        let unknown = SetParametersRequest {
            parameter: vec![
                param("gain", ParamValue::Double(3.0)),
                param("x", ParamValue::Double(1.0)),
            ],
        };
        assert!(!s.set_atomically(&unknown, t).0.result.successful);
        assert_eq!(s.backend().get("gain"), Some(ParamValue::Double(1.0)));
    }

    #[test]
    fn long_reasons_are_cut() {
        let s = svc();
        let huge = "x".repeat(70_000);
        let (r, _) = s.set(
            &SetParametersRequest {
                parameter: vec![param("gain", ParamValue::String(huge.clone()))],
            },
            Time::ZERO,
        );
        assert!(!r.results[0].successful);
        assert!(
            r.results[0].reason.len() <= REASON_MAX,
            "{}",
            r.results[0].reason.len()
        );
        let (r, _) = s.set(
            &SetParametersRequest {
                parameter: vec![param(&huge, ParamValue::Bool(true))],
            },
            Time::ZERO,
        );
        assert!(r.results[0].reason.len() <= REASON_MAX);
        assert_eq!(cap_reason(&"a".repeat(REASON_MAX)).len(), REASON_MAX);
        assert!(cap_reason(&"a".repeat(REASON_MAX + 1)).ends_with('…'));
    }

    #[test]
    fn declared_event_lists_everything_as_new() {
        let ev = svc().declared_event(Time::ZERO);
        assert_eq!(ev.new_parameters.len(), 7);
        assert_eq!(ev.new_parameters[0].name, "gain");
        assert!(ev.changed_parameters.is_empty());
    }

    #[test]
    fn requests_past_the_name_cap_are_answered_empty_or_refused() {
        let s = svc();
        let many = |n: usize| vec!["gain".to_string(); n];
        let ok = s.describe(&DescribeParametersRequest {
            names: many(MAX_NAMES),
        });
        assert_eq!(ok.values.len(), MAX_NAMES);
        let big = DescribeParametersRequest {
            names: many(30_000),
        };
        assert!(s.describe(&big).values.is_empty());
        assert!(s
            .get(&GetParametersRequest {
                names: many(30_000)
            })
            .values
            .is_empty());
        let types = s.get_types(&GetParameterTypesRequest {
            names: many(30_000),
        });
        assert!(types.values.is_empty());
        let list = ListParametersRequest {
            prefixes: many(30_000),
            depth: 0,
        };
        assert!(s.list(&list).result.names.is_empty());
        let sets = SetParametersRequest {
            parameter: vec![param("gain", ParamValue::Double(1.0)); MAX_NAMES + 1],
        };
        let (resp, events) = s.set(&sets, Time::ZERO);
        assert_eq!(resp.results.len(), MAX_NAMES + 1);
        assert!(resp.results.iter().all(|r| !r.successful) && events.is_empty());
        assert!(
            resp.results[0].reason.contains("257 names"),
            "{:?}",
            resp.results[0]
        );
        let (resp, event) = s.set_atomically(&sets, Time::ZERO);
        assert!(!resp.result.successful && event.is_none());
    }
}
