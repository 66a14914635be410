//! What the node refuses that the offline simulator allows.
//!
//! The parameter table ([`crate::Params`]) holds the rules every user of the table keeps,
//! the simulator and the study's presets included; this pass adds those of a node driving
//! an arm, which depend on the arm it drives: limits from the URDF can only be tightened,
//! the limit stages stay on, the start lies inside the joint limits and the sampled
//! closest-point search's work is bounded by the arm's length. One pass over
//! [`Settings`], run by [`super::control::build_pipeline`], so both the start-up and every
//! run-time parameter set go through it.

use crate::{ArmModel, ClosestPointMethod, Error, Settings, VelocityLimits};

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

#[cfg(test)]
mod tests {
    use crate::node::param_value::RosValue;
    use crate::node::params::{self, NodeValues};
    use crate::node::ControlLoop;
    use crate::{ArmModel, ParamValue, Params};

    fn arm() -> ArmModel {
        ArmModel::default_arm()
    }

    /// The node's check of one set, as its parameter services make it.
    fn check_set(arm: &ArmModel, p: &Params, name: &str, value: &RosValue) -> Result<(), String> {
        let changes = [(name.to_string(), value.clone())];
        params::check_set(arm, p, &NodeValues::default(), &changes).map(|_| ())
    }

    #[test]
    fn the_limit_stages_cannot_be_switched_off_in_the_node() {
        let p = Params::node_default();
        for key in ["velocity_limits", "position_limits"] {
            let e = check_set(&arm(), &p, key, &RosValue::Bool(false));
            assert!(e.is_err(), "{key} = false accepted by the node");
            assert!(e.unwrap_err().contains(key));
            // The offline simulator may, for the study's presets.
            let mut offline = p.clone();
            offline.set(key, ParamValue::Bool(false)).unwrap();
            let e = ControlLoop::new(arm(), &offline)
                .err()
                .map(|e| e.to_string());
            assert!(e.is_some_and(|e| e.contains(key)), "{key}: node started");
        }
    }

    #[test]
    fn velocity_limit_may_only_tighten_the_urdf_s() {
        let p = Params::node_default();
        let urdf = arm().limits[0].velocity;
        for (v, ok) in [
            (urdf, true),
            (0.5 * urdf, true),
            (0.0, true),
            (urdf + 0.01, false),
            (100.0, false),
        ] {
            let got = check_set(&arm(), &p, "velocity_limit", &RosValue::Double(v));
            assert_eq!(got.is_ok(), ok, "velocity_limit {v}: {:?}", got.err());
            if let Err(e) = got {
                assert!(e.contains("velocity_limit") && e.contains("URDF"), "{e}");
            }
        }
    }

    #[test]
    fn the_sampled_search_is_bounded_by_the_arm_s_length() {
        let mut p = Params::node_default();
        p.set("closest_point", ParamValue::String("sampled".into()))
            .unwrap();
        // 8 m of links at 0.1 mm: 80,000 samples per obstacle.
        let e = check_set(&arm(), &p, "closest_point_dx", &RosValue::Double(1e-4));
        assert!(e.is_err_and(|e| e.contains("closest_point_dx") && e.contains("4096")));
        assert!(check_set(&arm(), &p, "closest_point_dx", &RosValue::Double(0.002)).is_ok());
    }

    #[test]
    fn the_node_starts_only_inside_the_joint_limits() {
        let mut q = crate::study_start_pose();
        q[2] = 3.3; // beyond joint 3's +π
        let mut p = Params::node_default();
        p.set("initial_positions", ParamValue::DoubleArray(q))
            .unwrap();
        let e = ControlLoop::new(arm(), &p).err().map(|e| e.to_string());
        assert!(
            e.as_deref()
                .is_some_and(|e| e.contains("initial_positions") && e.contains("joint3")),
            "{e:?}"
        );
    }
}
