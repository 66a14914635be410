//! The node's parameters as ROS 2 parameters: the core's [`Params`] table (one
//! declaration per parameter, `src/config/specs.rs`, the node's own included), served
//! through [`crate::rcl::param_services`] by [`NodeParams`], the [`ParamBackend`] over the
//! shared state.
//!
//! - Descriptors come from the declarations ([`descriptor`]): description with its unit,
//!   `read_only`, the numeric range the checks give, the checks in words.
//! - A set is checked against a copy of the table *with all its new values* (so
//!   cross-parameter rules such as `tprr.vmin ≤ tprr.vmax` see the whole set), and a
//!   pipeline is built for the result; only if both succeed is anything applied, and then
//!   everything: [`ParamBackend::set_atomically`] is all or nothing, and
//!   `set_parameters` calls it once per parameter, as rclcpp applies each on its own.
//! - All of that happens outside the shared lock; the set then hands the built pipeline
//!   over ([`Shared::apply`]) and the control loop swaps it in at its next tick, so a
//!   parameter set never stalls a tick. If another set landed meanwhile, it checks again
//!   against the newer table.
//! - Read-only parameters refuse a different value at run time and accept their own.
//!   An integer is accepted for a double (and integers for a double array), as ROS users
//!   expect; other type changes are refused.

use std::sync::{Arc, Mutex};

use super::limits::build_pipeline;
use super::shared::{Shared, WarnLimiter};
use crate::rcl::param_services::{cap_reason, Descriptor, NumericRange, ParamBackend};
use crate::{ArmModel, Check, ParamSpec, ParamValue, Params, Pipeline};

/// The declaration of `name` (the core's table is the node's: every parameter the node
/// serves, `use_sim_time` and the node-only ones included, is declared there).
pub fn spec(name: &str) -> Option<&'static ParamSpec> {
    Params::spec(name)
}

/// `value` as a value of `spec`'s type: the same type, or an integer (array) for a double
/// (array) ([`ParamValue::coerce_to`]). Anything else is refused, naming both types (the
/// caller names the parameter).
///
/// # Examples
/// ```
/// use arm8r::node::params::{spec, to_core};
/// use arm8r::ParamValue;
/// let rate = spec("rate_hz").unwrap();
/// assert_eq!(to_core(rate, ParamValue::Integer(50)).unwrap(), ParamValue::Double(50.0));
/// assert!(to_core(rate, ParamValue::String("fast".into())).unwrap_err().contains("type"));
/// ```
pub fn to_core(spec: &ParamSpec, value: ParamValue) -> Result<ParamValue, String> {
    let got = value.type_name();
    value
        .coerce_to(&spec.default)
        .ok_or_else(|| format!("has type {}, not {got}", spec.default.type_name()))
}

/// The tightest (lower, lower exclusive, upper) bounds `checks` put on a number.
fn bounds(checks: &[Check]) -> (Option<(f64, bool)>, Option<f64>) {
    let mut lower: Option<(f64, bool)> = None;
    let mut upper: Option<f64> = None;
    let mut raise = |x: f64, strict: bool| {
        if lower.is_none_or(|(l, s)| x > l || (x == l && strict && !s)) {
            lower = Some((x, strict));
        }
    };
    let mut cap = |x: f64| upper = Some(upper.map_or(x, |u: f64| u.min(x)));
    for c in checks {
        match *c {
            Check::Positive => raise(0.0, true),
            Check::NonNegative => raise(0.0, false),
            Check::GreaterThan(x) => raise(x, true),
            Check::AtLeast(x) => raise(x, false),
            Check::AtMost(x) => cap(x),
            Check::Range { min, max } => {
                raise(min, false);
                cap(max);
            }
            Check::OneOf(_) => {}
        }
    }
    (lower, upper)
}

/// The range of a numeric parameter from its checks (inclusive bounds, as rcl_interfaces
/// defines them): a strict lower bound on a double starts at the next double above it
/// (`> 0` is from 5e-324), an open side is the type's extreme. `None` without a bound.
fn range(spec: &ParamSpec) -> Option<NumericRange> {
    let (lower, upper) = bounds(spec.checks);
    if lower.is_none() && upper.is_none() {
        return None;
    }
    match spec.default {
        ParamValue::Double(_) => Some(NumericRange::Floating {
            from: lower.map_or(
                -f64::MAX,
                |(l, strict)| if strict { l.next_up() } else { l },
            ),
            to: upper.unwrap_or(f64::MAX),
            step: 0.0,
        }),
        ParamValue::Integer(_) => Some(NumericRange::Integer {
            from: lower.map_or(i64::MIN, |(l, strict)| {
                if strict {
                    l.floor() as i64 + 1
                } else {
                    l.ceil() as i64
                }
            }),
            to: upper.map_or(i64::MAX, |u| u.floor() as i64),
            step: 0,
        }),
        _ => None,
    }
}

/// What `describe_parameters` says about `spec`: its meaning with the unit, read-only,
/// the numeric range of its checks and the checks in words.
///
/// # Examples
/// ```
/// use arm8r::node::params::{descriptor, spec};
/// use arm8r::rcl::param_services::NumericRange;
/// let d = descriptor(spec("rate_hz").unwrap());
/// assert_eq!(d.description, "control rate of the node [Hz]");
/// assert!(matches!(d.range, Some(NumericRange::Floating { to, .. }) if to == 1000.0));
/// assert!(descriptor(spec("mode").unwrap()).read_only);
/// ```
pub fn descriptor(spec: &ParamSpec) -> Descriptor {
    let description = if spec.unit.is_empty() {
        spec.description.to_string()
    } else {
        format!("{} [{}]", spec.description, spec.unit)
    };
    Descriptor {
        description,
        additional_constraints: spec.checks_text(),
        read_only: spec.read_only,
        range: range(spec),
    }
}

/// A checked parameter set: the table after it and, if it changes, the pipeline built
/// for it.
#[derive(Debug)]
pub struct Checked {
    /// The table as it would be after the set.
    pub params: Params,
    /// The new pipeline, `None` when the core table does not change.
    pub pipeline: Option<Pipeline>,
    /// Whether anything changes.
    pub changed: bool,
}

/// Checks setting every one of `changes` together against `core`, without changing it, and builds the pipeline the result needs (the costly part: call it
/// without holding the shared lock). The reason names the parameter.
pub fn check_set(
    arm: &ArmModel,
    core: &Params,
    changes: &[(String, ParamValue)],
) -> Result<Checked, String> {
    let mut core_changes = Vec::new();
    for (name, value) in changes {
        let spec = spec(name)
            .ok_or_else(|| format!("parameter '{name}' cannot be set: it is not declared"))?;
        let value = to_core(spec, value.clone()).map_err(|e| format!("parameter '{name}' {e}"))?;
        let current = core.get(name);
        if spec.read_only && current != Some(&value) {
            return Err(format!(
                "parameter '{name}' is read-only while the node runs (restart with a params file)"
            ));
        }
        core_changes.push((name.clone(), value));
    }
    let mut params = core.clone();
    params.set_many(core_changes).map_err(|e| e.to_string())?;
    let core_changed = !params.iter().eq(core.iter());
    let pipeline = if core_changed {
        Some(build_pipeline(arm, params.settings()).map_err(|e| e.to_string())?)
    } else {
        None
    };
    Ok(Checked {
        params,
        pipeline,
        changed: core_changed,
    })
}

/// The parameter table the services serve, [`Shared::params`].
pub struct NodeParams {
    arm: Arc<ArmModel>,
    shared: Arc<Mutex<Shared>>,
    /// Sets and refusals are logged through this: a set flood (2,830 lines a second
    /// before) writes at most its budget.
    log: Mutex<WarnLimiter>,
}

impl NodeParams {
    /// The backend for the node driving `arm` with state `shared`.
    pub fn new(arm: Arc<ArmModel>, shared: Arc<Mutex<Shared>>) -> Self {
        Self {
            arm,
            shared,
            log: Mutex::new(WarnLimiter::default()),
        }
    }

    fn snapshot(&self) -> (Params, u64) {
        let s = self.shared.lock().expect("shared state");
        (s.params.clone(), s.params_generation)
    }

    /// Checks and applies `changes`, all or none; `Ok(true)` if anything changed.
    fn try_set(&self, changes: &[(String, ParamValue)]) -> Result<bool, String> {
        loop {
            let (core, generation) = self.snapshot();
            let checked = check_set(&self.arm, &core, changes)?;
            if !checked.changed {
                return Ok(false);
            }
            let mut s = self.shared.lock().expect("shared state");
            if s.params_generation != generation {
                continue; // another set landed meanwhile: check against the newer table
            }
            match checked.pipeline {
                // Refused when the configured obstacles need room the topics' ones hold.
                Some(pipeline) => s
                    .apply(checked.params, pipeline)
                    .map_err(|e| e.to_string())?,
                None => s.params_generation += 1,
            }
            return Ok(true);
        }
    }
}

/// The names of `changes`, for log lines (short: a name can be long).
fn names_of(changes: &[(String, ParamValue)]) -> String {
    let names: Vec<&str> = changes.iter().map(|(n, _)| n.as_str()).collect();
    cap_reason(&names.join(", "))
}

impl ParamBackend for NodeParams {
    fn names(&self) -> Vec<String> {
        Params::specs().iter().map(|s| s.name.to_string()).collect()
    }

    fn get(&self, name: &str) -> Option<ParamValue> {
        let s = self.shared.lock().expect("shared state");
        s.params.get(name).cloned()
    }

    fn describe(&self, name: &str) -> Option<Descriptor> {
        spec(name).map(descriptor)
    }

    fn set_atomically(&self, changes: &[(String, ParamValue)]) -> Result<(), String> {
        // Logged after the lock is released, with the reason capped.
        match self.try_set(changes) {
            Ok(true) => {
                let line = format!("set {}", names_of(changes));
                self.log.lock().expect("set log").info("parameters", &line);
                Ok(())
            }
            Ok(false) => Ok(()),
            Err(reason) => {
                let line = format!(
                    "rejected parameter set ({}): {}",
                    names_of(changes),
                    cap_reason(&reason)
                );
                self.log.lock().expect("set log").warn("parameters", &line);
                Err(reason)
            }
        }
    }
}

#[cfg(test)]
mod tests;
