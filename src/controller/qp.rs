//! Reactive quadratic-program controller in the manner of NEO (Haviland & Corke 2021).

/// QP gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpConfig {
    /// End-effector velocity per metre of error [1/s].
    pub gain: f64,
    /// Cap of the end-effector speed [m/s].
    pub max_speed: f64,
    /// Cost of task slack relative to joint speed.
    pub slack_weight: f64,
    /// Velocity damper: approach speed per metre of clearance above the safety distance [1/s].
    pub damper_gain: f64,
    /// Clearance the damper keeps [m].
    pub safety_distance: f64,
}

impl Default for QpConfig {
    fn default() -> Self {
        Self {
            gain: 1.0,
            max_speed: 0.5,
            slack_weight: 1000.0,
            damper_gain: 1.0,
            safety_distance: 0.05,
        }
    }
}
