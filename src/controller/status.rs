//! Why the arm moves as it does, in the manner of MoveIt Servo's status codes: a code for
//! programs and a sentence for people.

/// The most important condition of a control step.
///
/// # Examples
/// ```
/// use arm8r::StatusCode;
/// let s = StatusCode::VelocityLimited;
/// assert_eq!((s.code(), s.level()), (6, 1));
/// assert_eq!(s.text(), "slowed to respect joint velocity limits");
/// assert_eq!(StatusCode::SolverFailure.level(), 2);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StatusCode {
    /// Moving toward the goal, nothing in the way.
    Ok,
    /// The end effector is within ε of the goal.
    GoalReached,
    /// The goal lies outside the arm's workspace; the arm stretches toward it.
    UnreachableGoal,
    /// An obstacle is inside its influence region; the avoidance task is acting.
    AvoidingObstacle,
    /// The end-effector Jacobian is close to losing rank; motion is damped or erratic.
    NearSingularity,
    /// A joint is at its position limit (less the margin) and was held there.
    JointLimit,
    /// q̇ was scaled down so no joint exceeds its velocity limit.
    VelocityLimited,
    /// No fresh joint state (external mode): zero velocity is commanded.
    StaleState,
    /// Input contained NaN or infinity: zero velocity is commanded.
    InvalidInput,
    /// The controller's solver failed: zero velocity is commanded (with the safety filter
    /// on, moved only as far as it takes to evade an approaching obstacle).
    SolverFailure,
    /// No step was found that keeps every link's safety clearance (the safety filter could
    /// not certify one, and stopping would not be safe either); the safest one found is
    /// commanded.
    ClearanceAtRisk,
    /// A link touches an obstacle, or a touch over the commanded step cannot be excluded
    /// (its certified swept clearance is ≤ 0), or the clearance now is ≤ 0.
    InCollision,
    /// The safety filter changed the controller's command, keeping at least half of it
    /// along its direction (or moving an arm the controller held still out of the way).
    SafetyModified,
    /// The safety filter cut the controller's command by more than half along its
    /// direction (or reversed it) to keep the safety clearance.
    SafetyLimited,
    /// The safety filter found no motion it could certify but standing still: zero velocity
    /// is commanded.
    NoSafeMotion,
    /// No progress toward the goal over the last window of steps while the joints still
    /// move: the arm swings in place (e.g. between an obstacle and a joint limit).
    Stuck,
    /// q̇ was scaled down so no point of the arm moves faster than `max_link_speed`.
    LinkSpeedLimited,
    /// A joint would have left this step's bounds (velocity, braking room before a
    /// position limit, acceleration): it was saturated at its bound and the controller's
    /// tasks were kept whole by the other joints.
    JointSaturated,
    /// No combination of saturated joints keeps the controller's tasks whole inside this
    /// step's joint bounds: the tasks were scaled down (slower, same direction).
    TaskScaled,
    /// The predictive safety filter found no certified backup after the controller's
    /// command: the arm follows the backup it committed to (braking, or a retreat).
    FollowingBackup,
    /// The predictive safety filter has no certified backup from any step within the
    /// acceleration, velocity, position and link-speed limits: the best step within them
    /// is commanded, and a contact may not be avoidable within the limits.
    NoCertifiedBackup,
    /// Every step inside this step's joint bounds moves the tool away from the goal: the
    /// arm's speed cannot be braked within the acceleration limits in one step, so the
    /// step that loses least ground is commanded (a controller that keeps its goal task
    /// otherwise never moves the tool away from the goal).
    LosingGround,
}

impl StatusCode {
    /// Every status, most important first: a step's status is the first of its
    /// conditions in this order (the pipeline's classification), and the node reports the
    /// first of those seen over its dwell window.
    ///
    /// # Examples
    /// ```
    /// use arm8r::StatusCode;
    /// assert_eq!(StatusCode::ALL[0], StatusCode::InCollision);
    /// assert!(StatusCode::GoalReached.rank() < StatusCode::AvoidingObstacle.rank());
    /// assert_eq!(StatusCode::ALL.len(), 22);
    /// ```
    pub const ALL: [StatusCode; 22] = [
        StatusCode::InCollision,
        StatusCode::NoCertifiedBackup,
        StatusCode::NoSafeMotion,
        StatusCode::ClearanceAtRisk,
        StatusCode::StaleState,
        StatusCode::InvalidInput,
        StatusCode::SolverFailure,
        StatusCode::SafetyLimited,
        StatusCode::FollowingBackup,
        StatusCode::GoalReached,
        StatusCode::Stuck,
        StatusCode::LosingGround,
        StatusCode::TaskScaled,
        StatusCode::JointLimit,
        StatusCode::NearSingularity,
        StatusCode::UnreachableGoal,
        StatusCode::SafetyModified,
        StatusCode::AvoidingObstacle,
        StatusCode::JointSaturated,
        StatusCode::VelocityLimited,
        StatusCode::LinkSpeedLimited,
        StatusCode::Ok,
    ];

    /// Position in [`StatusCode::ALL`] (0: most important).
    pub fn rank(&self) -> usize {
        StatusCode::ALL
            .iter()
            .position(|s| s == self)
            .expect("every status is in ALL")
    }
}

/// A set of statuses: every condition that held at a step, or over a window.
///
/// # Examples
/// ```
/// use arm8r::{Conditions, StatusCode};
/// let mut c = Conditions::default();
/// c.insert(StatusCode::AvoidingObstacle);
/// c.insert(StatusCode::JointLimit);
/// assert!(c.contains(StatusCode::JointLimit));
/// assert_eq!(c.most_important(), StatusCode::JointLimit);
/// assert_eq!(c.iter().count(), 2);
/// assert_eq!(Conditions::default().most_important(), StatusCode::Ok);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct Conditions(u32);

impl Conditions {
    /// Adds `s`.
    pub fn insert(&mut self, s: StatusCode) {
        self.0 |= 1 << s.code();
    }

    /// Whether `s` is in the set.
    pub fn contains(&self, s: StatusCode) -> bool {
        self.0 & (1 << s.code()) != 0
    }

    /// Both sets together.
    pub fn union(self, other: Conditions) -> Conditions {
        Conditions(self.0 | other.0)
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }

    /// The statuses in the set, most important first.
    pub fn iter(&self) -> impl Iterator<Item = StatusCode> + '_ {
        StatusCode::ALL.into_iter().filter(|s| self.contains(*s))
    }

    /// The most important status in the set (`Ok` if it is empty).
    pub fn most_important(&self) -> StatusCode {
        self.iter().next().unwrap_or(StatusCode::Ok)
    }
}

impl StatusCode {
    /// Stable numeric code.
    pub fn code(&self) -> i32 {
        match self {
            StatusCode::Ok => 0,
            StatusCode::GoalReached => 1,
            StatusCode::UnreachableGoal => 2,
            StatusCode::AvoidingObstacle => 3,
            StatusCode::NearSingularity => 4,
            StatusCode::JointLimit => 5,
            StatusCode::VelocityLimited => 6,
            StatusCode::StaleState => 7,
            StatusCode::InvalidInput => 8,
            StatusCode::SolverFailure => 9,
            StatusCode::ClearanceAtRisk => 10,
            StatusCode::InCollision => 11,
            StatusCode::SafetyModified => 12,
            StatusCode::SafetyLimited => 13,
            StatusCode::NoSafeMotion => 14,
            StatusCode::Stuck => 15,
            StatusCode::LinkSpeedLimited => 16,
            StatusCode::JointSaturated => 17,
            StatusCode::TaskScaled => 18,
            StatusCode::FollowingBackup => 19,
            StatusCode::NoCertifiedBackup => 20,
            StatusCode::LosingGround => 21,
        }
    }

    /// diagnostic_msgs/DiagnosticStatus level: 0 OK, 1 WARN, 2 ERROR.
    pub fn level(&self) -> u8 {
        match self {
            StatusCode::Ok
            | StatusCode::GoalReached
            | StatusCode::AvoidingObstacle
            | StatusCode::SafetyModified
            | StatusCode::JointSaturated => 0,
            StatusCode::UnreachableGoal
            | StatusCode::NearSingularity
            | StatusCode::JointLimit
            | StatusCode::VelocityLimited
            | StatusCode::ClearanceAtRisk
            | StatusCode::SafetyLimited
            | StatusCode::Stuck
            | StatusCode::LinkSpeedLimited
            | StatusCode::TaskScaled
            | StatusCode::LosingGround
            | StatusCode::FollowingBackup => 1,
            StatusCode::StaleState
            | StatusCode::InvalidInput
            | StatusCode::SolverFailure
            | StatusCode::InCollision
            | StatusCode::NoSafeMotion
            | StatusCode::NoCertifiedBackup => 2,
        }
    }

    /// A sentence for people.
    pub fn text(&self) -> &'static str {
        match self {
            StatusCode::Ok => "moving to the goal",
            StatusCode::GoalReached => "goal reached",
            StatusCode::UnreachableGoal => "goal out of reach: stretching toward it",
            StatusCode::AvoidingObstacle => "avoiding an obstacle",
            StatusCode::NearSingularity => "near a singularity: motion damped",
            StatusCode::JointLimit => "a joint is at its position limit",
            StatusCode::VelocityLimited => "slowed to respect joint velocity limits",
            StatusCode::StaleState => "joint state is stale: commanding zero velocity",
            StatusCode::InvalidInput => "invalid input (NaN or infinity): commanding zero velocity",
            StatusCode::SolverFailure => {
                "controller failed: commanding zero velocity (the safety filter may still evade)"
            }
            StatusCode::ClearanceAtRisk => {
                "clearance at risk: no step keeps the allowed obstacle distance"
            }
            StatusCode::InCollision => "in collision: a link touches an obstacle",
            StatusCode::SafetyModified => "modified by the safety filter",
            StatusCode::SafetyLimited => "cut by the safety filter to keep the safety distance",
            StatusCode::NoSafeMotion => "halted: no safe motion",
            StatusCode::Stuck => "stuck: no progress toward the goal while the joints move",
            StatusCode::LinkSpeedLimited => "slowed so no point of the arm exceeds max_link_speed",
            StatusCode::JointSaturated => "a joint saturated at its limit: task kept by the others",
            StatusCode::TaskScaled => {
                "task scaled down by joint limits: no joint combination keeps it"
            }
            StatusCode::FollowingBackup => {
                "following the safety backup: the command had no certified way out"
            }
            StatusCode::NoCertifiedBackup => {
                "no certified backup within the acceleration limits: contact may be unavoidable"
            }
            StatusCode::LosingGround => {
                "losing ground: the motion limits leave no step that keeps the tool from moving away from the goal"
            }
        }
    }
}

/// What one pipeline step did.
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, ControlInput, Params, Pipeline, StatusCode};
/// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
/// let s = Params::new().settings().clone();
/// let mut pipeline = Pipeline::new(&arm, &s.pipeline).unwrap();
/// let mut qdot = vec![0.0; 8];
/// let input = ControlInput { q: &s.initial_positions, goal: s.goal, obstacles: &s.obstacles, dt: 1.0 };
/// let report = pipeline.step(&input, &mut qdot);
/// assert!(report.goal_error.is_finite() && report.velocity_scale <= 1.0);
/// assert_eq!(report.nearest_obstacle, Some(0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// End-effector distance from the goal before the step [m].
    pub goal_error: f64,
    /// Smallest clearance of any link's surface to any obstacle's surface at the start of
    /// the step (exact or as configured) [m]; ∞ without obstacles.
    pub min_clearance: f64,
    /// Certified lower bound on the smallest link-to-obstacle clearance over the commanded
    /// step (joints moving linearly by q̇·dt, obstacles by their velocity) [m]: never above
    /// the truth, and within 0.1 mm of it where it is below the largest influence distance
    /// (beyond, only known to exceed it). ∞ without obstacles, NaN if no step was
    /// commanded (invalid input).
    pub min_swept_clearance: f64,
    /// How much the safety filter changed the controller's command, ‖q̇ − q̇_nominal‖
    /// [rad/s] (0 if it did not, or is off).
    pub safety_correction: f64,
    /// Index of the obstacle with the smallest clearance.
    pub nearest_obstacle: Option<usize>,
    /// Whether the avoidance acted.
    pub avoidance_active: bool,
    /// Smallest singular value of the end-effector Jacobian (or of the projected
    /// avoidance Jacobian, where that is smaller and in use).
    pub sigma_min: f64,
    /// Factor q̇ was scaled by for the velocity limits (1: not scaled).
    pub velocity_scale: f64,
    /// Factor q̇ was scaled by for `max_link_speed` (1: not scaled).
    pub link_speed_scale: f64,
    /// Factor the change of q̇ from the last command was scaled by for the acceleration
    /// limits (1: not scaled, or no limits).
    pub acceleration_scale: f64,
    /// Joints the controller saturated at a bound of this step (see
    /// [`StatusCode::JointSaturated`]).
    pub saturated_joints: usize,
    /// The factor the controller scaled its tasks by for the joint bounds (1: kept).
    pub task_scale: f64,
    /// Every condition of the step; `status` is the most important of them.
    pub conditions: Conditions,
    /// The most important condition.
    pub status: StatusCode,
}

impl StepReport {
    /// A report before anything is known: no goal error (NaN), no obstacle, at rest.
    ///
    /// # Examples
    /// ```
    /// let r = arm8r::StepReport::unknown();
    /// assert!(r.goal_error.is_nan() && r.min_clearance.is_infinite());
    /// assert_eq!(r.status, arm8r::StatusCode::Ok);
    /// ```
    pub fn unknown() -> Self {
        Self {
            goal_error: f64::NAN,
            min_clearance: f64::INFINITY,
            min_swept_clearance: f64::NAN,
            safety_correction: 0.0,
            nearest_obstacle: None,
            avoidance_active: false,
            sigma_min: 0.0,
            velocity_scale: 1.0,
            link_speed_scale: 1.0,
            acceleration_scale: 1.0,
            saturated_joints: 0,
            task_scale: 1.0,
            conditions: Conditions::default(),
            status: StatusCode::Ok,
        }
    }
}
