//! Controllers: given the joint state, the goal and the obstacles, a joint velocity q̇.
//!
//! Every controller implements [`Controller`] over the same [`Sensed`] data (forward
//! kinematics, the end-effector Jacobian and its SVD, the closest point to each obstacle),
//! which the [`Pipeline`] computes once per step, with every obstacle grown by the links'
//! radius so every clearance is to the links' surface. The pipeline then guards the output:
//! no NaN or infinity ever leaves it, joints stay inside their position limits (with room
//! to brake), q̇ is scaled uniformly so no joint exceeds its velocity limit and no point of
//! the arm `max_link_speed`, its change from the last command is bounded by the
//! acceleration limits, the safety filter (if on) keeps every link clear of every
//! obstacle, and every commanded step's swept clearance is certified.

mod apf;
// The dense Goldfarb–Idnani solver: the fallback where the structured solver gives no
// verdict (qp_solver.rs has the one policy), and the reference both are tested against.
mod dense_qp;
mod diag_qp;
mod ground;
mod motion;
mod pipeline;
mod qp;
mod qp_solver;
mod safety;
mod setup;
mod stages;
mod status;
mod stuck;
mod tprr;

pub use apf::{Apf, ApfConfig};
pub use diag_qp::{DiagQp, DiagQpError, DiagQpInfo, DiagQpProblem, DiagQpStart};
pub use motion::{max_point_speed, point_speed_bound, stopping_speed};
pub use pipeline::{limit_velocity, Pipeline};
pub use qp::{Qp, QpConfig};
pub use safety::{
    plan_motion, Forecast, PlanLimits, PlannedMotion, Rest, SafetyConfig, PLAN_STREAM,
};
pub use setup::{
    AccelerationLimits, ControllerConfig, ControllerKind, LinkRadius, PipelineConfig,
    VelocityLimits,
};
pub use status::{Conditions, StatusCode, StepReport};
pub use tprr::{influence_weight, Alpha1, SpeedProfile, SrConfig, Tprr, TprrConfig};

use nalgebra::{Matrix2xX, Vector2};

use crate::arm::ArmModel;
use crate::geometry::{closest_point, ClosestPoint, ClosestPointMethod, Obstacle, MAX_OBSTACLES};
use crate::kinematics::{forward_kinematics, tool_jacobian, ArmPose};
use crate::linalg::RowSvd;

/// What a controller is asked about at one step.
///
/// # Examples
/// ```
/// use arm8r::{ControlInput, Obstacle};
/// let q = [0.0; 8];
/// let obstacles = [Obstacle::point(1.0, 1.0, 0.3)];
/// let input = ControlInput { q: &q, goal: nalgebra::Vector2::new(3.0, 1.0), obstacles: &obstacles, dt: 0.01 };
/// assert_eq!(input.obstacles.len(), 1);
/// ```
#[derive(Debug, Clone, Copy)]
pub struct ControlInput<'a> {
    /// Joint positions [rad].
    pub q: &'a [f64],
    /// End-effector goal [m].
    pub goal: Vector2<f64>,
    /// Obstacles, each with its influence distance.
    pub obstacles: &'a [Obstacle],
    /// Control period [s].
    pub dt: f64,
}

/// What the pipeline has sensed of the arm at this step, shared by every controller.
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, ClosestPointMethod, Obstacle, Sensed};
/// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
/// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
/// let goal = nalgebra::Vector2::new(3.0, 1.0);
/// let obstacles = [Obstacle::point(-4.0, -4.0, 0.3), Obstacle::point(0.0, 0.2, 0.3)];
/// let mut sensed = Sensed::new(8);
/// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
/// assert_eq!(sensed.closest.len(), 2);
/// assert!((sensed.goal_offset - (goal - sensed.pose.tool())).norm() < 1e-15);
/// assert!(sensed.locked.iter().all(|l| !l));
/// ```
#[derive(Debug, Clone)]
pub struct Sensed {
    /// Joint and tool positions.
    pub pose: ArmPose,
    /// End-effector position Jacobian (2×N).
    pub j1: Matrix2xX<f64>,
    /// SVD of `j1`.
    pub j1_svd: RowSvd,
    /// Closest point of the arm to each obstacle, in input order.
    pub closest: Vec<ClosestPoint>,
    /// `goal − tool`.
    pub goal_offset: Vector2<f64>,
    /// Joints the pipeline holds still this step (at a position limit): their Jacobian
    /// columns are zero, so every task is solved with the other joints.
    pub locked: Vec<bool>,
    /// This step's bounds of each joint's q̇ [rad/s], what the pipeline's later stages
    /// would clamp to: the velocity limits, met with the rates that leave room to brake
    /// before the position limits, met with the acceleration window around the last
    /// command (see [`Sensed::bounds`]). A controller that solves inside them (saturation
    /// in the null space, the QP's box) loses nothing of its task to a later clamp.
    pub qdot_lo: Vec<f64>,
    /// Upper bounds, as `qdot_lo`.
    pub qdot_hi: Vec<f64>,
    /// Whether `qdot_lo`/`qdot_hi` hold this step's bounds (false: no limit stage is on).
    pub bounded: bool,
    /// The pipeline's last command [rad/s], the centre of the acceleration window.
    pub qdot_prev: Vec<f64>,
}

impl Sensed {
    /// Buffers for an arm of `dof` joints.
    ///
    /// # Examples
    /// ```
    /// let sensed = arm8r::Sensed::new(8);
    /// assert_eq!((sensed.pose.dof(), sensed.j1.ncols(), sensed.locked.len()), (8, 8, 8));
    /// ```
    pub fn new(dof: usize) -> Self {
        Self {
            pose: ArmPose::new(dof),
            j1: Matrix2xX::zeros(dof),
            j1_svd: RowSvd::new(dof),
            closest: Vec::with_capacity(MAX_OBSTACLES),
            goal_offset: Vector2::zeros(),
            locked: vec![false; dof],
            qdot_lo: vec![f64::NEG_INFINITY; dof],
            qdot_hi: vec![f64::INFINITY; dof],
            bounded: false,
            qdot_prev: vec![0.0; dof],
        }
    }

    /// This step's bounds of q̇ (lower, upper), if the pipeline set any.
    ///
    /// # Examples
    /// ```
    /// let mut sensed = arm8r::Sensed::new(2);
    /// assert!(sensed.bounds().is_none());
    /// sensed.qdot_lo.copy_from_slice(&[-1.0, -0.5]);
    /// sensed.qdot_hi.copy_from_slice(&[1.0, 0.5]);
    /// sensed.bounded = true;
    /// assert_eq!(sensed.bounds().unwrap().1, &[1.0, 0.5]);
    /// ```
    pub fn bounds(&self) -> Option<(&[f64], &[f64])> {
        self.bounded
            .then_some((&self.qdot_lo[..], &self.qdot_hi[..]))
    }

    /// Senses the arm at `q`: pose, end-effector Jacobian and its SVD, the goal offset and
    /// the closest point to each obstacle (by `method`); no joint locked. Allocates nothing
    /// for up to [`MAX_OBSTACLES`] obstacles.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ClosestPointMethod, Obstacle, Sensed};
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    /// let goal = nalgebra::Vector2::new(3.0, 1.0);
    /// let obstacles = [Obstacle::point(-4.0, -4.0, 0.3), Obstacle::point(0.0, 0.2, 0.3)];
    /// let mut sensed = Sensed::new(8);
    /// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
    /// assert!(sensed.j1_svd.sigma_min() > 0.0);
    /// assert_eq!(sensed.j1_svd.rank(), 2);
    /// ```
    pub fn update(
        &mut self,
        arm: &ArmModel,
        q: &[f64],
        goal: Vector2<f64>,
        obstacles: &[Obstacle],
        method: ClosestPointMethod,
    ) {
        forward_kinematics(arm, q, &mut self.pose);
        self.update_at_pose(goal, obstacles, method);
    }

    /// [`Sensed::update`] with `self.pose` already holding the configuration's pose.
    pub(crate) fn update_at_pose(
        &mut self,
        goal: Vector2<f64>,
        obstacles: &[Obstacle],
        method: ClosestPointMethod,
    ) {
        tool_jacobian(&self.pose, &mut self.j1);
        self.j1_svd.factor(&self.j1);
        self.goal_offset = goal - self.pose.tool();
        self.locked.iter_mut().for_each(|l| *l = false);
        self.closest.clear();
        for o in obstacles {
            self.closest.push(closest_point(&self.pose, o, method));
        }
    }

    /// The Jacobian of the point at `s` along `link`, with the locked joints' columns zero.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ClosestPointMethod, Obstacle, Sensed};
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    /// let goal = nalgebra::Vector2::new(3.0, 1.0);
    /// let obstacles = [Obstacle::point(-4.0, -4.0, 0.3), Obstacle::point(0.0, 0.2, 0.3)];
    /// let mut sensed = Sensed::new(8);
    /// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
    /// sensed.locked[0] = true;
    /// let mut j = nalgebra::Matrix2xX::zeros(8);
    /// sensed.point_jacobian(3, 0.5, &mut j);
    /// assert_eq!((j[(0, 0)], j[(1, 0)]), (0.0, 0.0)); // the locked joint is left out
    /// assert!(j[(0, 1)] != 0.0 && j[(0, 4)] == 0.0);  // joints beyond link 3 do not move it
    /// ```
    pub fn point_jacobian(&self, link: usize, s: f64, out: &mut Matrix2xX<f64>) {
        crate::kinematics::point_jacobian(&self.pose, link, s, out);
        for (c, _) in self.locked.iter().enumerate().filter(|(_, l)| **l) {
            out[(0, c)] = 0.0;
            out[(1, c)] = 0.0;
        }
    }

    /// The end-effector's distance from the goal [m].
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ClosestPointMethod, Obstacle, Sensed};
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    /// let goal = nalgebra::Vector2::new(3.0, 1.0);
    /// let obstacles = [Obstacle::point(-4.0, -4.0, 0.3), Obstacle::point(0.0, 0.2, 0.3)];
    /// let mut sensed = Sensed::new(8);
    /// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
    /// assert!((sensed.goal_error() - (goal - sensed.pose.tool()).norm()).abs() < 1e-15);
    /// ```
    pub fn goal_error(&self) -> f64 {
        self.goal_offset.norm()
    }

    /// The obstacles whose influence region the arm is in, as indices.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ClosestPointMethod, Obstacle, Sensed};
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    /// let goal = nalgebra::Vector2::new(3.0, 1.0);
    /// let obstacles = [Obstacle::point(-4.0, -4.0, 0.3), Obstacle::point(0.0, 0.2, 0.3)];
    /// let mut sensed = Sensed::new(8);
    /// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
    /// // Only the obstacle by the base is within its influence.
    /// assert_eq!(sensed.active(&obstacles).collect::<Vec<_>>(), vec![1]);
    /// ```
    pub fn active<'a>(&'a self, obstacles: &'a [Obstacle]) -> impl Iterator<Item = usize> + 'a {
        (0..self.closest.len())
            .filter(move |&k| self.closest[k].clearance <= obstacles[k].influence)
    }

    /// The active obstacle with the smallest clearance.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ClosestPointMethod, Obstacle, Sensed};
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    /// let goal = nalgebra::Vector2::new(3.0, 1.0);
    /// let obstacles = [Obstacle::point(-4.0, -4.0, 0.3), Obstacle::point(0.0, 0.2, 0.3)];
    /// let mut sensed = Sensed::new(8);
    /// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
    /// assert_eq!(sensed.nearest_active(&obstacles), Some(1));
    /// let far = &obstacles[..1];
    /// sensed.update(&arm, &q, goal, far, ClosestPointMethod::Exact);
    /// assert_eq!(sensed.nearest_active(far), None);
    /// ```
    pub fn nearest_active(&self, obstacles: &[Obstacle]) -> Option<usize> {
        self.active(obstacles).min_by(|&a, &b| {
            self.closest[a]
                .clearance
                .total_cmp(&self.closest[b].clearance)
        })
    }
}

/// What a controller says about its own step.
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, ClosestPointMethod, Obstacle, Sensed};
/// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
/// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
/// let goal = nalgebra::Vector2::new(3.0, 1.0);
/// let obstacles = [Obstacle::point(-4.0, -4.0, 0.3), Obstacle::point(0.0, 0.2, 0.3)];
/// let mut sensed = Sensed::new(8);
/// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
/// use arm8r::{ControlInput, Controller, Tprr, TprrConfig};
/// let mut tprr = Tprr::new(8, TprrConfig::default());
/// let mut qdot = [0.0; 8];
/// let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 1.0 };
/// let report = tprr.compute(&input, &sensed, &mut qdot);
/// assert!(report.avoidance_active && !report.failed);
/// assert!(report.sigma_min <= sensed.j1_svd.sigma_min());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerReport {
    /// Whether an avoidance task or repulsion acted.
    pub avoidance_active: bool,
    /// The smallest singular value the controller inverted (J1, or the projected J2 if
    /// smaller), for "near singularity" reports.
    pub sigma_min: f64,
    /// The controller could not solve this step and returned zero velocity.
    pub failed: bool,
    /// Joints the controller saturated at a bound of [`Sensed::bounds`] (its task then
    /// solved with the others), 0 if none or if it takes no bounds.
    pub saturated: usize,
    /// The factor the controller scaled its task by to stay in the bounds (1: kept; < 1
    /// only where no combination of saturated joints keeps the task whole).
    pub task_scale: f64,
    /// The goal task gave way to avoidance this step (the robust TPRR's avoidance first,
    /// inside the critical clearance): the pipeline lets the tool lose ground for it.
    pub goal_yielded: bool,
}

impl ControllerReport {
    /// A step with no avoidance, nothing saturated and the task kept, at `sigma_min`.
    ///
    /// # Examples
    /// ```
    /// let r = arm8r::ControllerReport::plain(0.3);
    /// assert_eq!((r.saturated, r.task_scale, r.failed), (0, 1.0, false));
    /// ```
    pub fn plain(sigma_min: f64) -> Self {
        Self {
            avoidance_active: false,
            sigma_min,
            failed: false,
            saturated: 0,
            task_scale: 1.0,
            goal_yielded: false,
        }
    }
}

/// A velocity-level controller.
///
/// # Examples
/// ```
/// use arm8r::{ControlInput, Controller, ControllerReport, Sensed};
/// /// Stands still: the smallest controller there is.
/// struct Hold;
/// impl Controller for Hold {
///     fn name(&self) -> &'static str {
///         "hold"
///     }
///     fn compute(&mut self, _: &ControlInput<'_>, sensed: &Sensed, qdot: &mut [f64]) -> ControllerReport {
///         qdot.iter_mut().for_each(|v| *v = 0.0);
///         ControllerReport::plain(sensed.j1_svd.sigma_min())
///     }
/// }
/// let q = [0.1; 3];
/// let mut qdot = [1.0; 3];
/// let input = ControlInput { q: &q, goal: nalgebra::Vector2::new(1.0, 1.0), obstacles: &[], dt: 0.01 };
/// Hold.compute(&input, &Sensed::new(3), &mut qdot);
/// assert_eq!(qdot, [0.0; 3]);
/// ```
pub trait Controller: Send {
    /// The name it is selected by.
    fn name(&self) -> &'static str;

    /// Writes q̇ for this step into `qdot` (length N). Must not allocate.
    fn compute(
        &mut self,
        input: &ControlInput<'_>,
        sensed: &Sensed,
        qdot: &mut [f64],
    ) -> ControllerReport;

    /// Whether the goal task comes first, so the pipeline keeps the step from moving the
    /// tool away from the goal where some step in the bounds does not (the task-priority
    /// controllers, and the potential field on steps where no repulsion acts: a step that
    /// reports `goal_yielded` is exempt; not the qp, whose solve keeps it to first order
    /// itself).
    fn keeps_ground(&self) -> bool {
        false
    }

    /// Whether the pipeline keeps the goal error from growing over a tick at all, to
    /// rounding (the step measured at q + q̇·dt, not only its first-order rate): every
    /// controller that [`keeps_ground`](Controller::keeps_ground), and the qp, whose
    /// solve keeps it to first order itself.
    fn keeps_exact_ground(&self) -> bool {
        self.keeps_ground()
    }
}
