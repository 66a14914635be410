//! Task-priority redundancy resolution (Maciejewski & Klein 1985), the study's Eq. 3:
//!
//! q̇ = J1⁺ẋ1 + α1·[J2(I − J1⁺J1)]⁺·(α2·ẋ2 − J2·J1⁺·ẋ1)
//!
//! The primary task drives the end effector toward the goal at the resolved-rate speed;
//! the secondary task moves the arm's point closest to the nearest active obstacle straight
//! away from it, inside the primary task's null space. `tprr_sr` replaces both inverses by
//! damped least squares whose damping rises as the smallest singular value falls
//! (Nakamura & Hanafusa 1986; Chiaverini 1997), which bounds q̇ near singularities.

use nalgebra::{Matrix2xX, Vector2};

use super::{ControlInput, Controller, ControllerReport, Sensed};
use crate::geometry::{Obstacle, MAX_OBSTACLES};
use crate::linalg::Damping;

mod task_stack;

use task_stack::TaskStack;

/// The resolved-rate speed profile of the study's RRA_TaskPrio.m.
///
/// # Examples
/// ```
/// let p = arm8r::SpeedProfile { vmax: 0.5, ..Default::default() };
/// assert_eq!(p.speed(10.0), 0.5);
/// assert!(p.speed(0.01) < p.speed(0.03));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedProfile {
    /// Error scale [m].
    pub eps_p: f64,
    /// Minimum speed [m/s].
    pub vmin: f64,
    /// Maximum speed [m/s].
    pub vmax: f64,
    /// Full speed while error/eps_p exceeds this.
    pub lambda_p: f64,
}

impl Default for SpeedProfile {
    fn default() -> Self {
        Self {
            eps_p: 0.001,
            vmin: 0.001,
            vmax: 0.05,
            lambda_p: 50.0,
        }
    }
}

impl SpeedProfile {
    /// The end-effector speed for a goal error [m/s]: vmax far away, then linear down to
    /// vmin at eps_p (never negative). With the study's numbers it equals the error below
    /// 0.05, so a step of dt = 1 lands on the goal.
    ///
    /// # Examples
    /// ```
    /// let p = arm8r::SpeedProfile::default();
    /// assert_eq!(p.speed(1.0), 0.05);
    /// assert!((p.speed(0.02) - 0.02).abs() < 1e-15);
    /// ```
    pub fn speed(&self, error: f64) -> f64 {
        if error / self.eps_p > self.lambda_p {
            self.vmax
        } else {
            let v = self.vmin
                + (self.vmax - self.vmin) * (error - self.eps_p)
                    / (self.eps_p * (self.lambda_p - 1.0));
            v.max(0.0)
        }
    }
}

/// How α1 is chosen.
///
/// # Examples
/// ```
/// use arm8r::{Alpha1, TprrConfig};
/// let config = TprrConfig { alpha1: Alpha1::InverseDistance, ..TprrConfig::default() };
/// assert_eq!(config.alpha1.gain(0.25), 4.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Alpha1 {
    /// A fixed gain.
    Constant(f64),
    /// ‖x2 − x_obs‖ (the study's Table 2 column).
    Distance,
    /// 1/‖x2 − x_obs‖ (the study's code comment).
    InverseDistance,
}

impl Alpha1 {
    /// α1 for a closest point at `distance` from the obstacle's centre.
    ///
    /// # Examples
    /// ```
    /// use arm8r::Alpha1;
    /// assert_eq!(Alpha1::Constant(10.0).gain(0.2), 10.0);
    /// assert_eq!(Alpha1::Distance.gain(0.2), 0.2);
    /// assert_eq!(Alpha1::InverseDistance.gain(0.2), 5.0);
    /// ```
    pub fn gain(&self, distance: f64) -> f64 {
        match *self {
            Alpha1::Constant(a) => a,
            Alpha1::Distance => distance,
            Alpha1::InverseDistance => 1.0 / distance.max(1e-9),
        }
    }
}

/// TPRR gains.
///
/// # Examples
/// ```
/// use arm8r::{Alpha1, TprrConfig};
/// let c = TprrConfig::default(); // the study's Table 2, row 6
/// assert_eq!((c.alpha1, c.alpha2, c.speed.vmax), (Alpha1::Constant(10.0), 1.0, 0.05));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TprrConfig {
    /// Gain of the homogeneous (avoidance) part.
    pub alpha1: Alpha1,
    /// Gain of the closest point's escape velocity.
    pub alpha2: f64,
    /// End-effector speed profile; the escape speed is the same.
    pub speed: SpeedProfile,
    /// Width of the band inside an obstacle's influence distance over which its avoidance
    /// task is blended in [m]: its gain rises smoothly (C1) from 0 at the influence
    /// distance to full at `influence_blend` inside it, so q̇ does not jump as the arm
    /// crosses the boundary. 0 switches it on at once (the study).
    pub influence_blend: f64,
}

impl Default for TprrConfig {
    fn default() -> Self {
        Self {
            alpha1: Alpha1::Constant(10.0),
            alpha2: 1.0,
            speed: SpeedProfile::default(),
            influence_blend: 0.0,
        }
    }
}

/// The avoidance task's weight at `clearance` from an obstacle of `influence` distance,
/// blended over `width`: smoothstep 3t² − 2t³ of t = (influence − clearance)/width, so
/// 0 with zero slope at the boundary and 1 with zero slope `width` inside it.
///
/// # Examples
/// ```
/// use arm8r::influence_weight;
/// assert_eq!(influence_weight(0.3, 0.3, 0.1), 0.0);
/// assert!((influence_weight(0.25, 0.3, 0.1) - 0.5).abs() < 1e-12);
/// assert_eq!(influence_weight(0.1, 0.3, 0.1), 1.0);
/// assert_eq!(influence_weight(0.29, 0.3, 0.0), 1.0); // no blend: on at once
/// ```
pub fn influence_weight(clearance: f64, influence: f64, width: f64) -> f64 {
    if width <= 0.0 {
        return 1.0;
    }
    let t = ((influence - clearance) / width).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The singularity-robust variant's damping and safety margin.
///
/// # Examples
/// ```
/// use arm8r::{Controller, SrConfig, Tprr, TprrConfig};
/// let sr = SrConfig { sigma_threshold: 0.05, lambda_max: 0.05, critical_clearance: 0.1 };
/// let tprr = Tprr::singularity_robust(8, TprrConfig::default(), sr);
/// assert_eq!(tprr.name(), "tprr_sr");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SrConfig {
    /// Singular value below which damping starts.
    pub sigma_threshold: f64,
    /// Damping factor at a singularity.
    pub lambda_max: f64,
    /// Clearance below which avoidance takes priority over the goal [m] (0: never). The
    /// swap is blended in from twice this clearance so q̇ stays continuous.
    pub critical_clearance: f64,
}

impl SrConfig {
    fn damping(&self) -> Damping {
        Damping::Adaptive {
            threshold: self.sigma_threshold,
            lambda_max: self.lambda_max,
        }
    }
}

/// The TPRR controller (`tprr`, or `tprr_sr` with damping and a safety margin).
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, ClosestPointMethod, ControlInput, Controller, Obstacle, Sensed};
/// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
/// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
/// let goal = nalgebra::Vector2::new(3.0, 1.0);
/// let obstacles = [Obstacle::point(0.0, 0.2, 0.3)];
/// let mut sensed = Sensed::new(8);
/// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
/// let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 1.0 };
/// let mut qdot = [0.0; 8];
/// use arm8r::{Tprr, TprrConfig};
/// let mut tprr = Tprr::new(8, TprrConfig::default());
/// let report = tprr.compute(&input, &sensed, &mut qdot);
/// assert!(report.avoidance_active);
/// // The avoidance lives in the goal task's null space: the tool moves as asked.
/// let e = sensed.goal_error();
/// let want = sensed.goal_offset * (tprr.config.speed.speed(e) / e);
/// let tool = &sensed.j1 * nalgebra::DVector::from_column_slice(&qdot);
/// assert!((tool[0] - want.x).abs() < 1e-9 && (tool[1] - want.y).abs() < 1e-9);
/// ```
#[derive(Debug, Clone)]
pub struct Tprr {
    /// Gains (public so a caller can retune between steps).
    pub config: TprrConfig,
    damping: Damping,
    critical_clearance: f64,
    goal_first: TaskStack,
    avoid_first: TaskStack,
    /// Per active obstacle, nearest first: its index, point Jacobian and escape velocity.
    order: Vec<usize>,
    j2: Vec<Matrix2xX<f64>>,
    x2dot: Vec<Vector2<f64>>,
    /// Per active obstacle, as `order`: the gain of its avoidance task.
    gains: Vec<f64>,
    qdot_avoid_first: Vec<f64>,
    /// Saturation in the null space: the joints held at a bound this step, the q̇ they
    /// are held at (0 for the others), the solution with every task target zero, and the
    /// best scaled solution found.
    saturated: Vec<bool>,
    qdot_saturated: Vec<f64>,
    qdot_zero_task: Vec<f64>,
    qdot_best: Vec<f64>,
    qdot_unsaturated: Vec<f64>,
    /// Whether the search runs on the family anchored at the last command, where that
    /// family starts this solve, and the start's part in the tasks' null space.
    anchored: bool,
    /// Whether the last solve blended avoidance first in (inside the critical clearance).
    goal_yielded: bool,
    anchor: Vec<f64>,
    anchor_null: Vec<f64>,
    /// Each avoidance task's target at the solve's scale.
    x2_targets: Vec<Vector2<f64>>,
}

/// Relative slack in the bound checks: a saturated joint's q̇ is its bound up to the
/// rounding of the projections.
const BOUND_TOLERANCE: f64 = 1e-9;

impl Tprr {
    /// The study's controller: undamped pseudo-inverses, the goal always first.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{Controller, Tprr, TprrConfig};
    /// let tprr = Tprr::new(8, TprrConfig::default());
    /// assert_eq!(tprr.name(), "tprr");
    /// ```
    pub fn new(dof: usize, config: TprrConfig) -> Self {
        Self::with(dof, config, Damping::None, 0.0)
    }

    /// The singularity-robust variant: damped inverses, an escape speed that rises as the
    /// clearance falls, and avoidance first below the critical clearance.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, ClosestPointMethod, ControlInput, Controller, Obstacle, Sensed};
    /// let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// let q = [0.3, 0.5, -0.4, 0.6, -0.2, 0.7, -0.5, 0.4];
    /// let goal = nalgebra::Vector2::new(3.0, 1.0);
    /// let obstacles = [Obstacle::point(0.0, 0.2, 0.3)];
    /// let mut sensed = Sensed::new(8);
    /// sensed.update(&arm, &q, goal, &obstacles, ClosestPointMethod::Exact);
    /// let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 1.0 };
    /// let mut qdot = [0.0; 8];
    /// use arm8r::{SrConfig, Tprr, TprrConfig};
    /// let sr = SrConfig { sigma_threshold: 0.05, lambda_max: 0.05, critical_clearance: 0.1 };
    /// let mut tprr = Tprr::singularity_robust(8, TprrConfig::default(), sr);
    /// let report = tprr.compute(&input, &sensed, &mut qdot);
    /// assert!(report.avoidance_active && qdot.iter().all(|v| v.is_finite()));
    /// ```
    pub fn singularity_robust(dof: usize, config: TprrConfig, sr: SrConfig) -> Self {
        Self::with(dof, config, sr.damping(), sr.critical_clearance)
    }

    fn with(dof: usize, config: TprrConfig, damping: Damping, critical_clearance: f64) -> Self {
        Self {
            config,
            damping,
            critical_clearance,
            goal_first: TaskStack::new(dof),
            avoid_first: TaskStack::new(dof),
            order: Vec::with_capacity(MAX_OBSTACLES),
            j2: vec![Matrix2xX::zeros(dof); MAX_OBSTACLES],
            x2dot: Vec::with_capacity(MAX_OBSTACLES),
            gains: Vec::with_capacity(MAX_OBSTACLES),
            qdot_avoid_first: vec![0.0; dof],
            saturated: vec![false; dof],
            qdot_saturated: vec![0.0; dof],
            qdot_zero_task: vec![0.0; dof],
            qdot_best: vec![0.0; dof],
            qdot_unsaturated: vec![0.0; dof],
            anchored: false,
            goal_yielded: false,
            anchor: vec![0.0; dof],
            anchor_null: vec![0.0; dof],
            x2_targets: Vec::with_capacity(MAX_OBSTACLES),
        }
    }

    fn robust(&self) -> bool {
        !matches!(self.damping, Damping::None)
    }
}

impl Controller for Tprr {
    fn name(&self) -> &'static str {
        if self.robust() {
            "tprr_sr"
        } else {
            "tprr"
        }
    }

    fn compute(
        &mut self,
        input: &ControlInput<'_>,
        sensed: &Sensed,
        qdot: &mut [f64],
    ) -> ControllerReport {
        let n = qdot.len();
        let error = sensed.goal_error();
        let v = self.config.speed.speed(error);
        let x1dot = if error > 0.0 {
            sensed.goal_offset * (v / error)
        } else {
            Vector2::zeros()
        };
        // Every active obstacle, nearest first.
        let closest = &sensed.closest;
        self.order.clear();
        self.order.extend(sensed.active(input.obstacles));
        self.order
            .sort_unstable_by(|&a, &b| closest[a].clearance.total_cmp(&closest[b].clearance));
        if self.j2.len() < self.order.len() {
            // Grows only past MAX_OBSTACLES obstacles in range.
            self.j2.resize(self.order.len(), Matrix2xX::zeros(n));
        }
        self.x2dot.clear();
        for (i, &k) in self.order.iter().enumerate() {
            let cp = &closest[k];
            let obstacle: &Obstacle = &input.obstacles[k];
            sensed.point_jacobian(cp.link, cp.s, &mut self.j2[i]);
            // Escape along the obstacle-to-point direction at the task speed (the study);
            // the robust variant never lets that speed fall below a share of vmax that
            // grows as the clearance falls, so the escape does not die out near the goal.
            let mut speed = self.config.alpha2 * v;
            if self.robust() && obstacle.influence > 0.0 {
                let depth = (1.0 - cp.clearance / obstacle.influence).clamp(0.0, 1.0);
                speed = speed.max(self.config.alpha2 * self.config.speed.vmax * depth);
            }
            // A moving obstacle's approach speed is fed forward so the point at least
            // keeps pace with it.
            speed += obstacle.velocity.dot(&cp.direction).max(0.0);
            self.x2dot.push(cp.direction * speed);
        }

        self.gains.clear();
        for &k in &self.order {
            let cp = &closest[k];
            let mut gain = self.config.alpha1.gain(cp.distance);
            let blend = self.config.influence_blend;
            if blend > 0.0 {
                gain *= influence_weight(cp.clearance, input.obstacles[k].influence, blend);
            }
            self.gains.push(gain);
        }
        let (sigma_min, saturated, task_scale) = self.saturate_in_null_space(sensed, x1dot, qdot);
        ControllerReport {
            avoidance_active: !self.order.is_empty(),
            sigma_min,
            failed: false,
            saturated,
            task_scale,
            goal_yielded: self.goal_yielded,
        }
    }

    fn keeps_ground(&self) -> bool {
        true
    }
}

impl Tprr {
    /// Saturation in the null space (Flacco, De Luca & Khatib 2012; 2015): solves the task
    /// hierarchy; while a joint leaves this step's bounds ([`Sensed::bounds`]), the joint
    /// that limits the task most is saturated at its bound and the whole hierarchy solved
    /// again with the others, which then also make up for the saturated joint's motion.
    /// Only when no set of saturated joints keeps the tasks whole are they scaled down, by
    /// the largest factor found over the sets tried. Returns σ_min of the final solve, the
    /// number of saturated joints and the task scale (1: kept).
    ///
    /// Every task's target enters the solve linearly (the projectors and the damping
    /// depend only on the Jacobians and the saturated set), so q̇(s) = q̇₀ + s·(q̇₁ − q̇₀),
    /// with q̇₀ the solution for zero targets (the saturated joints' motion and what the
    /// others do to cancel it in every task) and q̇₁ the full one, and the largest feasible
    /// s comes from one interval per joint. One scale for the whole hierarchy keeps the
    /// avoidance in proportion to the goal task (Flacco et al. scale level by level; here
    /// the safety filter, after the controller, guards clearance whatever the scale).
    fn saturate_in_null_space(
        &mut self,
        sensed: &Sensed,
        x1dot: Vector2<f64>,
        qdot: &mut [f64],
    ) -> (f64, usize, f64) {
        self.anchored = false;
        self.saturated.iter_mut().for_each(|s| *s = false);
        self.qdot_saturated.iter_mut().for_each(|v| *v = 0.0);
        let unsaturated = self.factor_tasks(sensed);
        self.solve_tasks(sensed, x1dot, 1.0, qdot);
        let Some((lo, hi)) = sensed.bounds() else {
            return (unsaturated.0, 0, 1.0);
        };
        self.qdot_unsaturated.copy_from_slice(qdot);
        // The first set the search tries is this one (no joint saturated, not anchored):
        // its factorisation and its full solution are in hand.
        if let Some(found) = self.saturation_pass(sensed, x1dot, (lo, hi), Some(unsaturated), qdot)
        {
            return found;
        }
        // No set keeps any share of the tasks in the bounds from q̇ = 0: the acceleration
        // window leaves 0 out and the solution jumped (an obstacle's border, a new goal).
        // Then the same search on the family that starts at the last command (q̇(0) = the
        // last command, the tasks' targets moved from the velocities it gives them toward
        // their own by s, the null-space motion it carries taken out by s): the task-space
        // counterpart of the acceleration stage's straight line from the last command.
        self.anchored = true;
        self.saturated.iter_mut().for_each(|s| *s = false);
        self.qdot_saturated.iter_mut().for_each(|v| *v = 0.0);
        if let Some(found) = self.saturation_pass(sensed, x1dot, (lo, hi), None, qdot) {
            return found;
        }
        // Nothing in the bounds at all (the braking room is gone): the unsaturated
        // solution, which the later stages clamp.
        qdot.copy_from_slice(&self.qdot_unsaturated);
        (unsaturated.0, 0, 1.0)
    }

    /// One search of [`Tprr::saturate_in_null_space`] from no saturated joint: the
    /// tasks kept whole (scale 1) or the best scale found, with σ_min and the number of
    /// saturated joints; `None` if no set has any feasible scale. `first` is (σ_min, goal
    /// rank) of the first set when the stacks hold its factorisation and `qdot` its full
    /// solution already.
    fn saturation_pass(
        &mut self,
        sensed: &Sensed,
        x1dot: Vector2<f64>,
        (lo, hi): (&[f64], &[f64]),
        mut first: Option<(f64, usize)>,
        qdot: &mut [f64],
    ) -> Option<(f64, usize, f64)> {
        let n = qdot.len();
        // The best scaled solution so far: (scale, saturated joints, σ_min).
        let mut best: Option<(f64, usize, f64)> = None;
        for _ in 0..=n {
            // One factorisation per set of saturated joints, for both solves below.
            let (sigma, rank) = match first.take() {
                Some(known) => known,
                None => {
                    let factored = self.factor_tasks(sensed);
                    self.solve_tasks(sensed, x1dot, 1.0, qdot);
                    factored
                }
            };
            let count = self.saturated.iter().filter(|s| **s).count();
            // The goal task is whole only while the free joints still span it.
            let whole = rank == 2 || x1dot == Vector2::zeros();
            if whole && within(qdot, lo, hi, BOUND_TOLERANCE) {
                clamp_into(qdot, lo, hi);
                return Some((sigma, count, 1.0));
            }
            let mut q0 = std::mem::take(&mut self.qdot_zero_task);
            self.solve_tasks(sensed, x1dot, 0.0, &mut q0);
            let (smin, smax, critical) = scale_interval(&q0, qdot, lo, hi, &self.saturated);
            if whole && smin <= smax && best.is_none_or(|(b, _, _)| smax > b) {
                best = Some((smax, count, sigma));
                for ((b, z), v) in self.qdot_best.iter_mut().zip(&q0).zip(qdot.iter()) {
                    *b = z + smax * (v - z);
                }
            }
            self.qdot_zero_task = q0;
            let Some(j) = critical else { break };
            self.saturated[j] = true;
            self.qdot_saturated[j] = if qdot[j] > hi[j] { hi[j] } else { lo[j] };
        }
        let (scale, count, sigma) = best?;
        qdot.copy_from_slice(&self.qdot_best);
        clamp_into(qdot, lo, hi);
        Some((sigma, count, scale))
    }

    /// Whether the robust variant's avoidance-first hierarchy is blended in, and by how
    /// much: inside twice the critical clearance of the nearest active obstacle.
    fn avoid_first_share(&self, sensed: &Sensed) -> Option<f64> {
        let &nearest = self.order.first()?;
        let c = self.critical_clearance;
        let rho = sensed.closest[nearest].clearance;
        (c > 0.0 && rho < 2.0 * c).then(|| ((2.0 * c - rho) / c).clamp(0.0, 1.0))
    }

    /// Factors the task hierarchy with the saturated joints held: the goal first, then
    /// each obstacle in the null space of all above (Eq. 3 for one), and the
    /// avoidance-first order where it is blended in. Returns σ_min over the inverted tasks
    /// and the rank the goal task kept.
    fn factor_tasks(&mut self, sensed: &Sensed) -> (f64, usize) {
        let stack = &mut self.goal_first;
        stack.reset(&self.saturated);
        let (mut sigma_min, goal_rank) =
            stack.factor(&sensed.j1, Some(&sensed.j1_svd), self.damping);
        for j2 in &self.j2[..self.order.len()] {
            let (s, _) = stack.factor(j2, None, self.damping);
            sigma_min = sigma_min.min(s);
        }
        if self.avoid_first_share(sensed).is_some() {
            let stack = &mut self.avoid_first;
            stack.reset(&self.saturated);
            for j2 in &self.j2[..self.order.len()] {
                stack.factor(j2, None, self.damping);
            }
            stack.factor(&sensed.j1, Some(&sensed.j1_svd), self.damping);
        }
        (sigma_min, goal_rank)
    }

    /// The factored task hierarchy ([`Tprr::factor_tasks`]) solved with every target
    /// scaled by `scale` and the saturated joints held at their q̇, blended with avoidance
    /// first inside the critical clearance.
    fn solve_tasks(&mut self, sensed: &Sensed, x1dot: Vector2<f64>, scale: f64, qdot: &mut [f64]) {
        self.goal_yielded = false;
        // Where the family starts: 0, or the last command (anchored); the saturated
        // joints at their bounds either way. Each task's target moves from what the start
        // gives it (J·start; 0 when not anchored) to its own by `scale`.
        for (i, a) in self.anchor.iter_mut().enumerate() {
            *a = if self.saturated[i] {
                self.qdot_saturated[i]
            } else if self.anchored {
                sensed.qdot_prev[i]
            } else {
                0.0
            };
        }
        let anchor = &self.anchor;
        let at_anchor = |j: &Matrix2xX<f64>| -> Vector2<f64> {
            if self.anchored {
                j * nalgebra::DVectorView::from_slice(anchor, anchor.len())
            } else {
                Vector2::zeros()
            }
        };
        let target =
            |xdot: Vector2<f64>, j: &Matrix2xX<f64>| xdot * scale + at_anchor(j) * (1.0 - scale);
        let x1 = target(x1dot, &sensed.j1);
        self.x2_targets.clear();
        for i in 0..self.order.len() {
            let t = target(self.x2dot[i], &self.j2[i]);
            self.x2_targets.push(t);
        }
        let tasks = self.order.len();
        let stack = &mut self.goal_first;
        qdot.copy_from_slice(&self.anchor);
        stack.solve(0, &sensed.j1, &x1, 1.0, qdot);
        for i in 0..tasks {
            stack.solve(1 + i, &self.j2[i], &self.x2_targets[i], self.gains[i], qdot);
        }

        // Inside the critical clearance the robust variant puts avoidance first and the
        // goal in what freedom is left, blended in so q̇ stays continuous.
        if let Some(h) = self.avoid_first_share(sensed) {
            self.goal_yielded = h > 0.0;
            let stack = &mut self.avoid_first;
            let q = &mut self.qdot_avoid_first;
            q.copy_from_slice(&self.anchor);
            for i in 0..tasks {
                stack.solve(i, &self.j2[i], &self.x2_targets[i], 1.0, q);
            }
            stack.solve(tasks, &sensed.j1, &x1, 1.0, q);
            for (q, b) in qdot.iter_mut().zip(q.iter()) {
                *q = (1.0 - h) * *q + h * b;
            }
        }
        if self.anchored {
            // The start's motion in the null space of every task (and of the saturated
            // joints), taken out by `scale`: no task sees it, so only the momentum goes.
            let n = qdot.len();
            let null = &mut self.anchor_null;
            null.copy_from_slice(&self.anchor);
            for b in self.goal_first.basis_rows(n) {
                let d: f64 = null.iter().zip(b).map(|(x, y)| x * y).sum();
                null.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
            }
            qdot.iter_mut()
                .zip(null.iter())
                .for_each(|(q, z)| *q -= scale * z);
        }
    }
}

/// Whether every `qdot[i]` lies in `[lo[i], hi[i]]` to a relative `tol`.
fn within(qdot: &[f64], lo: &[f64], hi: &[f64], tol: f64) -> bool {
    qdot.iter()
        .zip(lo.iter().zip(hi))
        .all(|(v, (l, h))| *v >= l - tol * (1.0 + l.abs()) && *v <= h + tol * (1.0 + h.abs()))
}

/// Clamps `qdot` into `[lo, hi]` (here only ever by the rounding `within` allows).
fn clamp_into(qdot: &mut [f64], lo: &[f64], hi: &[f64]) {
    for (v, (l, h)) in qdot.iter_mut().zip(lo.iter().zip(hi)) {
        *v = v.max(*l).min(*h);
    }
}

/// For q̇(s) = q0 + s·(q1 − q0), the interval [smin, smax] ⊂ [0, 1] of s that keeps every
/// free (not saturated) joint in its bounds (empty if smin > smax), and the joint to
/// saturate next: the one whose bound limits s most (if smax < 1), or else the one that
/// leaves its bounds furthest at s = 1; `None` when every joint is saturated or none
/// is out.
fn scale_interval(
    q0: &[f64],
    q1: &[f64],
    lo: &[f64],
    hi: &[f64],
    saturated: &[bool],
) -> (f64, f64, Option<usize>) {
    let (mut smin, mut smax) = (0.0f64, 1.0f64);
    let mut limiting: Option<(usize, f64)> = None;
    let mut worst: Option<(usize, f64)> = None;
    for i in (0..q0.len()).filter(|&i| !saturated[i]) {
        let d = q1[i] - q0[i];
        let excess = (q1[i] - hi[i]).max(lo[i] - q1[i]);
        if excess > 0.0 && worst.is_none_or(|(_, w)| excess > w) {
            worst = Some((i, excess));
        }
        if d == 0.0 {
            if q0[i] < lo[i] || q0[i] > hi[i] {
                smax = f64::NEG_INFINITY;
            }
            continue;
        }
        let (a, b) = ((lo[i] - q0[i]) / d, (hi[i] - q0[i]) / d);
        let (enter, leave) = if d > 0.0 { (a, b) } else { (b, a) };
        smin = smin.max(enter);
        if leave < smax {
            smax = leave;
            limiting = Some((i, leave));
        }
    }
    let critical = match limiting {
        Some((i, s)) if s < 1.0 && smin <= smax => Some(i),
        _ => worst.map(|(i, _)| i),
    };
    (smin, smax, critical)
}

#[cfg(test)]
mod tests;
