//! The node's clock source, from the `use_sim_time` parameter every ROS 2 node has.
//!
//! `use_sim_time: false` (the default): stamps and ticks follow the wall clock. `true`
//! would stamp from `/clock` and tick on it, as a controller under Gazebo or MuJoCo does;
//! this build does not do that yet, so `true` is refused (at start-up and at run time)
//! rather than accepted and ignored. The node keeps the value in
//! [`super::shared::Shared::node_params`]; [`ClockSource::of`] reads it.

use super::params::NodeValues;

/// Where the node's time comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClockSource {
    /// The system clock (ROS "system time").
    Wall,
    /// `/clock` (rosgraph_msgs/Clock), when `use_sim_time` is true.
    Sim,
}

impl ClockSource {
    /// The source `use_sim_time` selects.
    ///
    /// # Examples
    /// ```
    /// use arm8r::node::clock::ClockSource;
    /// assert_eq!(ClockSource::from_use_sim_time(false), ClockSource::Wall);
    /// assert!(ClockSource::Sim.supported().is_err());
    /// ```
    pub fn from_use_sim_time(use_sim_time: bool) -> Self {
        if use_sim_time {
            Self::Sim
        } else {
            Self::Wall
        }
    }

    /// The source the node's own parameters select.
    pub fn of(values: &NodeValues) -> Self {
        Self::from_use_sim_time(values.use_sim_time())
    }

    /// Whether this build can run on this source; the reason if not.
    pub fn supported(self) -> Result<(), String> {
        match self {
            Self::Wall => Ok(()),
            Self::Sim => Err(
                "use_sim_time: true (stamping and ticking on /clock) is not \
                              supported by this build yet; the node runs on the wall clock"
                    .into(),
            ),
        }
    }
}
