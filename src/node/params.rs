//! The node's parameters as ROS 2 parameters: conversion between the core's
//! [`ParamValue`] and ros2-client's [`ParameterValue`], and the validator / set action
//! that ros2-client's parameter services call.
//!
//! The core's [`Params`] table is the single source of truth. A remote set is validated
//! by applying it to a copy of the current table (which checks key, type and range) and by
//! building a [`Pipeline`] from the result; only if both succeed is it applied. All of
//! that happens outside the shared lock; the set action then hands the built pipeline over
//! ([`Shared::apply`]) and the control loop swaps it in at its next tick, so a parameter
//! set never stalls a tick.

use std::sync::{Arc, Mutex};

use ros2_client::ParameterValue;

use super::control::build_pipeline;
use super::shared::Shared;
use crate::{ArmModel, ParamValue, Params, Pipeline};

/// What ros2-client calls to validate or apply a parameter set.
pub type ParamCallback = Box<dyn Fn(&str, &ParameterValue) -> Result<(), String> + Send + Sync>;

/// A core value as a ROS 2 parameter value.
pub fn to_ros(value: &ParamValue) -> ParameterValue {
    match value {
        ParamValue::Bool(b) => ParameterValue::Boolean(*b),
        ParamValue::Integer(i) => ParameterValue::Integer(*i),
        ParamValue::Double(d) => ParameterValue::Double(*d),
        ParamValue::String(s) => ParameterValue::String(s.clone()),
        ParamValue::DoubleArray(a) => ParameterValue::DoubleArray(a.clone()),
    }
}

/// A ROS 2 parameter value as a core value, or why it cannot be one.
pub fn from_ros(value: &ParameterValue) -> Result<ParamValue, String> {
    Ok(match value {
        ParameterValue::Boolean(b) => ParamValue::Bool(*b),
        ParameterValue::Integer(i) => ParamValue::Integer(*i),
        ParameterValue::Double(d) => ParamValue::Double(*d),
        ParameterValue::String(s) => ParamValue::String(s.clone()),
        ParameterValue::DoubleArray(a) => ParamValue::DoubleArray(a.clone()),
        other => {
            return Err(format!(
                "type {:?} is not used by arm8r",
                other.to_parameter_type()
            ))
        }
    })
}

/// Whether `name` is fixed after start-up (its declaration says so).
pub fn is_read_only(name: &str) -> bool {
    Params::spec(name).is_some_and(|spec| spec.read_only)
}

/// A checked parameter set: the table after it and, if it changes anything, the pipeline
/// built for it.
#[derive(Debug)]
pub struct Checked {
    /// The table as it would be after the set.
    pub params: Params,
    /// The new pipeline, or `None` when the set changes nothing.
    pub pipeline: Option<Pipeline>,
}

/// Checks a set of `name` to `value` against `current` without changing it, building the
/// pipeline the result needs (the costly part: call it without holding the shared lock).
pub fn check_set(
    arm: &ArmModel,
    current: &Params,
    name: &str,
    value: &ParameterValue,
) -> Result<Checked, String> {
    let value = from_ros(value).map_err(|e| format!("parameter '{name}': {e}"))?;
    let mut trial = current.clone();
    trial.set(name, value.clone()).map_err(|e| e.to_string())?;
    if trial.iter().eq(current.iter()) {
        // Setting a value to what it is (also what ros2-client does for every declared
        // parameter at start-up) is always fine, read-only or not.
        return Ok(Checked {
            params: trial,
            pipeline: None,
        });
    }
    if is_read_only(name) {
        return Err(format!(
            "parameter '{name}' is read-only while the node runs (restart with a params file)"
        ));
    }
    let pipeline = build_pipeline(arm, trial.settings()).map_err(|e| e.to_string())?;
    Ok(Checked {
        params: trial,
        pipeline: Some(pipeline),
    })
}

/// The table in force and its generation.
fn snapshot(shared: &Mutex<Shared>) -> (Params, u64) {
    let s = shared.lock().expect("shared state");
    (s.params.clone(), s.params_generation)
}

/// The validator for [`ros2_client::NodeOptions::parameter_validator`].
pub fn validator(arm: Arc<ArmModel>, shared: Arc<Mutex<Shared>>) -> ParamCallback {
    Box::new(move |name, value| {
        let (current, _) = snapshot(&shared);
        let result = check_set(&arm, &current, name, value).map(|_| ());
        if let Err(reason) = &result {
            tracing::warn!(parameter = name, "rejected parameter set: {reason}");
        }
        result
    })
}

/// The set action for [`ros2_client::NodeOptions::parameter_set_action`]: checks the set
/// and builds its pipeline without the lock, then applies both ([`Shared::apply`]) if the
/// table did not change meanwhile (else checks again against the newer table).
pub fn set_action(arm: Arc<ArmModel>, shared: Arc<Mutex<Shared>>) -> ParamCallback {
    Box::new(move |name, value| loop {
        let (current, generation) = snapshot(&shared);
        let Checked { params, pipeline } = check_set(&arm, &current, name, value)?;
        let Some(pipeline) = pipeline else {
            return Ok(());
        };
        let mut s = shared.lock().expect("shared state");
        if s.params_generation == generation {
            // Refused when the configured obstacles need room the topics' ones hold.
            let applied = s.apply(params, pipeline);
            drop(s);
            return match applied {
                Ok(()) => {
                    tracing::info!(parameter = name, "parameter set");
                    Ok(())
                }
                Err(e) => {
                    tracing::warn!(parameter = name, "rejected parameter set: {e}");
                    Err(e.to_string())
                }
            };
        }
    })
}

/// Every parameter of `params`, as ROS 2 declarations.
pub fn declarations(params: &Params) -> Vec<(String, ParameterValue)> {
    params
        .iter()
        .map(|(name, value)| (name.to_string(), to_ros(value)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm() -> ArmModel {
        ArmModel::uniform(8, 1.0, 1.5).unwrap()
    }

    #[test]
    fn values_round_trip() {
        for v in [
            ParamValue::Bool(true),
            ParamValue::Integer(-3),
            ParamValue::Double(0.25),
            ParamValue::String("apf".into()),
            ParamValue::DoubleArray(vec![1.0, 2.0]),
        ] {
            assert_eq!(from_ros(&to_ros(&v)).unwrap(), v);
        }
        assert!(from_ros(&ParameterValue::StringArray(vec![])).is_err());
    }

    #[test]
    fn invalid_set_is_refused_with_a_reason() {
        let p = Params::node_default();
        let err = check_set(&arm(), &p, "rate_hz", &ParameterValue::Double(-1.0)).unwrap_err();
        assert!(err.contains("rate_hz"), "{err}");
        let err = check_set(
            &arm(),
            &p,
            "controller",
            &ParameterValue::String("nope".into()),
        )
        .unwrap_err();
        assert!(err.contains("controller"), "{err}");
        let err = check_set(&arm(), &p, "no_such_key", &ParameterValue::Double(1.0)).unwrap_err();
        assert!(err.contains("no_such_key"), "{err}");
    }

    #[test]
    fn read_only_only_bites_on_change() {
        let p = Params::node_default();
        let mode = to_ros(p.get("mode").unwrap());
        assert!(check_set(&arm(), &p, "mode", &mode).is_ok());
        let other = match p.get("mode").unwrap() {
            ParamValue::String(s) if s == "sim" => "external",
            _ => "sim",
        };
        let err = check_set(&arm(), &p, "mode", &ParameterValue::String(other.into())).unwrap_err();
        assert!(err.contains("read-only"), "{err}");
    }

    #[test]
    fn a_valid_set_changes_the_trial_table() {
        let p = Params::node_default();
        let t = check_set(
            &arm(),
            &p,
            "controller",
            &ParameterValue::String("apf".into()),
        )
        .unwrap();
        assert_eq!(
            t.params.get("controller"),
            Some(&ParamValue::String("apf".into()))
        );
        assert_eq!(t.pipeline.unwrap().controller_name(), "apf");
        let same = to_ros(p.get("eps").unwrap());
        assert!(check_set(&arm(), &p, "eps", &same)
            .unwrap()
            .pipeline
            .is_none());
    }
}
