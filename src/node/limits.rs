//! What the node refuses that the offline simulator allows.
//!
//! The parameter table ([`crate::Params`]) holds the rules every user of the table keeps,
//! the simulator and the study's presets included; this pass adds those of a node driving
//! an arm, which depend on the arm it drives: limits from the URDF can only be tightened,
//! the limit stages stay on, the start lies inside the joint limits and the sampled
//! closest-point search's work is bounded by the arm's length. One pass over
//! [`Settings`], run by [`build_pipeline`], so both the start-up and every
//! run-time parameter set go through it.

use crate::{ArmModel, ClosestPointMethod, Error, Pipeline, Settings, VelocityLimits};

/// The most points the sampled closest-point search may take per obstacle and step
/// (`closest_point_dx` ≥ the arm's length / this): at 64 obstacles a quarter of a million
/// distances a step, well inside a 1 ms tick.
pub const MAX_SAMPLES_PER_OBSTACLE: usize = 4096;

/// Checks `settings` (already valid as a table) against the node's rules for `arm`; the
/// error names the parameter and the value.
///
/// # Examples
/// ```
/// use arm8r::node::limits::check_node_settings;
/// use arm8r::{ArmModel, ParamValue, Params};
/// let arm = ArmModel::default_arm();
/// let mut p = Params::node_default();
/// assert!(check_node_settings(&arm, p.settings()).is_ok());
/// p.set("velocity_limits", ParamValue::Bool(false)).unwrap(); // fine offline
/// let e = check_node_settings(&arm, p.settings()).unwrap_err();
/// assert_eq!(e.subject(), Some("velocity_limits"));
/// ```
pub fn check_node_settings(arm: &ArmModel, settings: &Settings) -> Result<(), Error> {
    let p = &settings.pipeline;
    match p.velocity_limits {
        VelocityLimits::Off => {
            return Err(Error::config(
                "velocity_limits",
                "false is refused by the node: it always limits joint velocities (only the \
                 offline simulator may switch the stage off, for the study's presets)",
            ))
        }
        VelocityLimits::Uniform(v) => {
            let tighter = arm.joint_names.iter().zip(&arm.limits);
            if let Some((joint, l)) = tighter.into_iter().find(|(_, l)| v > l.velocity) {
                return Err(Error::config(
                    "velocity_limit",
                    format!(
                        "{v} rad/s is above the URDF's limit of {joint} ({} rad/s): the node \
                         only tightens the URDF's limits",
                        l.velocity
                    ),
                ));
            }
        }
        VelocityLimits::Arm => {}
    }
    if p.position_limit_margin.is_none() {
        return Err(Error::config(
            "position_limits",
            "false is refused by the node: it always keeps the joints inside their URDF \
             limits (only the offline simulator may switch the stage off)",
        ));
    }
    if let ClosestPointMethod::Sampled { dx } = p.closest_point {
        let samples: f64 = arm
            .link_lengths
            .iter()
            .map(|len| (len / dx).floor() + 1.0)
            .sum();
        if samples > MAX_SAMPLES_PER_OBSTACLE as f64 {
            return Err(Error::config(
                "closest_point_dx",
                format!(
                    "{dx} m takes {samples} samples per obstacle on this {} m arm; at most \
                     {MAX_SAMPLES_PER_OBSTACLE} (closest_point_dx ≥ {:.2e} m)",
                    arm.reach(),
                    arm.reach() / (MAX_SAMPLES_PER_OBSTACLE - arm.dof()) as f64
                ),
            ));
        }
    }
    let joints = arm.joint_names.iter().zip(&arm.limits);
    for (i, (q, (joint, l))) in settings.initial_positions.iter().zip(joints).enumerate() {
        if !(l.lower <= *q && *q <= l.upper) {
            return Err(Error::config(
                "initial_positions",
                format!(
                    "element {i} ({q} rad) is outside {joint}'s limits [{}, {}]",
                    l.lower, l.upper
                ),
            ));
        }
    }
    Ok(())
}

/// The node's pipeline for `settings`: the simulator's, holding the arm still at the goal
/// (the node runs on after reaching it; the simulator stops). Refused where the node's own
/// rules for `arm` are broken ([`check_node_settings`]).
pub fn build_pipeline(arm: &ArmModel, settings: &Settings) -> Result<Pipeline, Error> {
    check_node_settings(arm, settings)?;
    let mut pipeline = Pipeline::new(arm, &settings.pipeline)?;
    pipeline.set_hold_at_goal(true);
    Ok(pipeline)
}

#[cfg(test)]
mod tests;
