//! The status the node reports in `/diagnostics` and the log: the most important status
//! seen over the last [`DWELL_NS`], so a condition that comes and goes from tick to tick
//! (an arm swinging between a joint limit and an obstacle) does not make the report
//! alternate each second. A more important status shows at once; a less important one
//! only once the more important has not been seen for the dwell. A new goal starts afresh.
//! The other conditions seen over the dwell are reported beside it, and the message says
//! what is going on ("stuck 3.6 cm from the goal at a joint limit, beside an obstacle").

use nalgebra::Vector2;

use crate::{Conditions, StatusCode, StepReport};

/// How long a status seen at a tick stays reported [ns].
pub const DWELL_NS: i64 = 2_000_000_000;

/// What the node reports now.
#[derive(Debug, Clone, PartialEq)]
pub struct Shown {
    /// The most important status seen over the dwell.
    pub status: StatusCode,
    /// Every status seen over the dwell (`status` among them).
    pub conditions: Conditions,
    /// A sentence for people: the status with what else holds.
    pub message: String,
}

impl Shown {
    /// What one step alone would show (no dwell).
    ///
    /// # Examples
    /// ```
    /// use arm8r::node::status_dwell::Shown;
    /// let shown = Shown::of(&arm8r::StepReport::unknown());
    /// assert_eq!(shown.message, "moving to the goal");
    /// ```
    pub fn of(report: &StepReport) -> Self {
        let conditions = step_conditions(report);
        Self {
            status: report.status,
            conditions,
            message: message(report.status, &conditions, report.goal_error),
        }
    }
}

/// The conditions of one step, its status always among them.
fn step_conditions(report: &StepReport) -> Conditions {
    let mut c = report.conditions;
    c.insert(report.status);
    c
}

/// The reported status, held over a dwell.
///
/// # Examples
/// ```
/// use arm8r::node::status_dwell::{StatusDwell, DWELL_NS};
/// use arm8r::{Conditions, StatusCode, StepReport};
/// let goal = nalgebra::Vector2::new(3.0, 1.0);
/// let step = |status| StepReport { status, goal_error: 0.036, ..StepReport::unknown() };
/// let mut d = StatusDwell::new();
/// // A status that alternates each tick is reported as the more important of the two.
/// assert_eq!(d.observe(0, goal, &step(StatusCode::AvoidingObstacle)), Some(StatusCode::AvoidingObstacle));
/// assert_eq!(d.observe(10, goal, &step(StatusCode::Stuck)), Some(StatusCode::Stuck));
/// assert_eq!(d.observe(20, goal, &step(StatusCode::AvoidingObstacle)), None);
/// assert_eq!(d.shown().message, "stuck 3.6 cm from the goal, beside an obstacle");
/// // Once "stuck" has not been seen for the dwell, the less important shows.
/// assert_eq!(d.observe(10 + DWELL_NS + 1, goal, &step(StatusCode::AvoidingObstacle)),
///            Some(StatusCode::AvoidingObstacle));
/// ```
#[derive(Debug, Clone)]
pub struct StatusDwell {
    /// When each status (by code) was last seen [ns].
    seen: [Option<i64>; 32],
    goal: Option<Vector2<f64>>,
    shown: Shown,
    /// Whether a step was observed (the first always reports its status).
    started: bool,
}

impl Default for StatusDwell {
    fn default() -> Self {
        Self::new()
    }
}

impl StatusDwell {
    /// Nothing seen yet.
    pub fn new() -> Self {
        Self {
            seen: [None; 32],
            goal: None,
            shown: Shown::of(&StepReport::unknown()),
            started: false,
        }
    }

    /// Takes the step `report` at `now` [ns] toward `goal`; the newly reported status if
    /// it changed.
    pub fn observe(
        &mut self,
        now: i64,
        goal: Vector2<f64>,
        report: &StepReport,
    ) -> Option<StatusCode> {
        if self.goal != Some(goal) {
            self.goal = Some(goal);
            self.seen = [None; 32];
        }
        for s in step_conditions(report).iter() {
            self.seen[s.code() as usize] = Some(now);
        }
        let mut window = Conditions::default();
        for s in StatusCode::ALL {
            if self.seen[s.code() as usize].is_some_and(|t| now - t <= DWELL_NS) {
                window.insert(s);
            }
        }
        let status = window.most_important();
        let changed = status != self.shown.status || !self.started;
        self.started = true;
        self.shown = Shown {
            status,
            conditions: window,
            message: message(status, &window, report.goal_error),
        };
        changed.then_some(status)
    }

    /// What is reported now.
    pub fn shown(&self) -> &Shown {
        &self.shown
    }
}

/// The sentence for `status` with the other `conditions` it holds with, at `goal_error`.
///
/// # Examples
/// ```
/// use arm8r::node::status_dwell::message;
/// use arm8r::{Conditions, StatusCode};
/// let mut c = Conditions::default();
/// c.insert(StatusCode::Stuck);
/// c.insert(StatusCode::JointLimit);
/// assert_eq!(message(StatusCode::Stuck, &c, 0.036), "stuck 3.6 cm from the goal at a joint limit");
/// c.insert(StatusCode::GoalReached);
/// assert_eq!(message(StatusCode::GoalReached, &c, 0.0005), "goal reached");
/// ```
pub fn message(status: StatusCode, conditions: &Conditions, goal_error: f64) -> String {
    let has = |s: StatusCode| conditions.contains(s);
    match status {
        // At the goal that is the news; what else holds is in the KeyValues.
        StatusCode::GoalReached => status.text().to_string(),
        StatusCode::Stuck => {
            let mut m = if goal_error.is_finite() {
                format!("stuck {:.1} cm from the goal", goal_error * 100.0)
            } else {
                "stuck".to_string()
            };
            if has(StatusCode::JointLimit)
                || has(StatusCode::TaskScaled)
                || has(StatusCode::JointSaturated)
            {
                m.push_str(" at a joint limit");
            }
            if has(StatusCode::AvoidingObstacle)
                || has(StatusCode::SafetyModified)
                || has(StatusCode::SafetyLimited)
            {
                m.push_str(", beside an obstacle");
            }
            if has(StatusCode::NearSingularity) {
                m.push_str(", near a singularity");
            }
            m
        }
        _ => {
            let also: Vec<&str> = conditions
                .iter()
                .filter(|s| *s != status && *s != StatusCode::Ok)
                .map(|s| s.text())
                .collect();
            if also.is_empty() {
                status.text().to_string()
            } else {
                format!("{} (also: {})", status.text(), also.join("; "))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(status: StatusCode, extra: &[StatusCode]) -> StepReport {
        let mut conditions = Conditions::default();
        extra.iter().for_each(|s| conditions.insert(*s));
        StepReport {
            status,
            conditions,
            goal_error: 0.036,
            ..StepReport::unknown()
        }
    }

    #[test]
    fn a_status_alternating_each_second_is_reported_steadily() {
        // The issue's apf run: joint limit, avoiding, stuck, about once a second each.
        let goal = Vector2::new(2.0, 2.5);
        let cycle = [
            StatusCode::JointLimit,
            StatusCode::AvoidingObstacle,
            StatusCode::Stuck,
        ];
        let mut d = StatusDwell::new();
        let mut changes = Vec::new();
        for k in 0..90i64 {
            let s = cycle[k as usize % 3];
            if let Some(c) = d.observe(k * 1_000_000_000, goal, &step(s, &[])) {
                changes.push((k, c));
            }
        }
        // Joint limit first, then stuck from its first sighting on, for good.
        assert_eq!(
            changes,
            [(0, StatusCode::JointLimit), (2, StatusCode::Stuck)],
            "{changes:?}"
        );
        assert_eq!(
            d.shown().message,
            "stuck 3.6 cm from the goal at a joint limit, beside an obstacle"
        );
    }

    #[test]
    fn more_important_shows_at_once_and_a_new_goal_starts_afresh() {
        let goal = Vector2::new(3.0, 1.0);
        let mut d = StatusDwell::new();
        d.observe(0, goal, &step(StatusCode::AvoidingObstacle, &[]));
        assert_eq!(
            d.observe(1, goal, &step(StatusCode::InCollision, &[])),
            Some(StatusCode::InCollision)
        );
        // Held over the dwell, then gone.
        assert_eq!(d.observe(DWELL_NS, goal, &step(StatusCode::Ok, &[])), None);
        assert_eq!(
            d.observe(DWELL_NS + 2, goal, &step(StatusCode::Ok, &[])),
            Some(StatusCode::Ok)
        );
        // At the goal with an obstacle near, "goal reached" is the news at once.
        let at_goal = step(StatusCode::GoalReached, &[StatusCode::AvoidingObstacle]);
        assert_eq!(
            d.observe(DWELL_NS + 3, goal, &at_goal),
            Some(StatusCode::GoalReached)
        );
        assert_eq!(d.shown().message, "goal reached");
        assert!(d.shown().conditions.contains(StatusCode::AvoidingObstacle));
        // A new goal: "goal reached" is not held over to it.
        let other = Vector2::new(1.0, 3.0);
        assert_eq!(
            d.observe(DWELL_NS + 4, other, &step(StatusCode::Ok, &[])),
            Some(StatusCode::Ok)
        );
    }
}
