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
use crate::geometry::Obstacle;
use crate::kinematics::point_jacobian;
use crate::linalg::{Damping, RowSvd};

/// The resolved-rate speed profile of the study's RRA_TaskPrio.m.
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
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Alpha1 {
    /// A fixed gain.
    Constant(f64),
    /// ‖x2 − x_obs‖ (the study's Table 2 column).
    Distance,
    /// 1/‖x2 − x_obs‖ (the study's code comment).
    InverseDistance,
}

/// TPRR gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TprrConfig {
    /// Gain of the homogeneous (avoidance) part.
    pub alpha1: Alpha1,
    /// Gain of the closest point's escape velocity.
    pub alpha2: f64,
    /// End-effector speed profile; the escape speed is the same.
    pub speed: SpeedProfile,
}

impl Default for TprrConfig {
    fn default() -> Self {
        Self {
            alpha1: Alpha1::Constant(10.0),
            alpha2: 1.0,
            speed: SpeedProfile::default(),
        }
    }
}

/// Adaptive damping of the singularity-robust variant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SrConfig {
    /// Singular value below which damping starts.
    pub sigma_threshold: f64,
    /// Damping factor at a singularity.
    pub lambda_max: f64,
}

impl SrConfig {
    fn damping(&self) -> Damping {
        Damping::Adaptive {
            threshold: self.sigma_threshold,
            lambda_max: self.lambda_max,
        }
    }
}

/// The TPRR controller (`tprr`, or `tprr_sr` with damping).
#[derive(Debug, Clone)]
pub struct Tprr {
    /// Gains (public so a caller can retune between steps).
    pub config: TprrConfig,
    damping: Damping,
    j2: Matrix2xX<f64>,
    j2_projected: Matrix2xX<f64>,
    svd2: RowSvd,
    /// Orthonormal basis of the row spaces of every task so far (row-major, `rank` rows of
    /// N): projecting a new task against it is the product of all the null-space
    /// projectors above it, without forming N×N matrices.
    basis: Vec<f64>,
    rank: usize,
    order: Vec<usize>,
    delta: Vec<f64>,
}

impl Tprr {
    /// The study's controller: undamped pseudo-inverses.
    pub fn new(dof: usize, config: TprrConfig) -> Self {
        Self::with_damping(dof, config, Damping::None)
    }

    /// The singularity-robust variant.
    pub fn singularity_robust(dof: usize, config: TprrConfig, sr: SrConfig) -> Self {
        Self::with_damping(dof, config, sr.damping())
    }

    fn with_damping(dof: usize, config: TprrConfig, damping: Damping) -> Self {
        Self {
            config,
            damping,
            j2: Matrix2xX::zeros(dof),
            j2_projected: Matrix2xX::zeros(dof),
            svd2: RowSvd::new(dof),
            basis: vec![0.0; dof * dof],
            rank: 0,
            order: Vec::with_capacity(16),
            delta: vec![0.0; dof],
        }
    }

    fn alpha1(&self, distance: f64) -> f64 {
        match self.config.alpha1 {
            Alpha1::Constant(a) => a,
            Alpha1::Distance => distance,
            Alpha1::InverseDistance => 1.0 / distance.max(1e-9),
        }
    }
}

impl Controller for Tprr {
    fn name(&self) -> &'static str {
        match self.damping {
            Damping::None => "tprr",
            _ => "tprr_sr",
        }
    }

    fn compute(
        &mut self,
        input: &ControlInput<'_>,
        sensed: &Sensed,
        qdot: &mut [f64],
    ) -> ControllerReport {
        let error = sensed.goal_error();
        let v = self.config.speed.speed(error);
        let x1dot = if error > 0.0 {
            sensed.goal_offset * (v / error)
        } else {
            Vector2::zeros()
        };
        let svd1 = &sensed.j1_svd;
        let mut sigma_min = svd1.sigma_min();
        let lambda1 = self.damping.lambda(sigma_min);
        svd1.solve(&x1dot, lambda1, qdot);

        // Secondary tasks: every active obstacle, nearest first, each in the null space of
        // all the tasks above it. With one obstacle this is exactly Eq. 3.
        self.order.clear();
        self.order.extend(sensed.active(input.obstacles));
        if self.order.is_empty() {
            return ControllerReport {
                avoidance_active: false,
                sigma_min,
                failed: false,
            };
        }
        let closest = &sensed.closest;
        self.order
            .sort_unstable_by(|&a, &b| closest[a].clearance.total_cmp(&closest[b].clearance));
        let n = qdot.len();
        self.rank = 0;
        for k in 0..svd1.rank() {
            let row = &mut self.basis[self.rank * n..(self.rank + 1) * n];
            svd1.right_singular_vector(k, row);
            self.rank += 1;
        }
        for i in 0..self.order.len() {
            if self.rank >= n {
                break;
            }
            let k = self.order[i];
            let cp = &closest[k];
            let obstacle: &Obstacle = &input.obstacles[k];
            point_jacobian(&sensed.pose, cp.link, cp.s, &mut self.j2);
            // Escape along the obstacle-to-point direction; a moving obstacle's approach
            // speed is fed forward so the point at least keeps pace with it.
            let approach = obstacle.velocity.dot(&cp.direction).max(0.0);
            let x2dot = cp.direction * (self.config.alpha2 * v + approach);
            // α2·ẋ2 − J2·q̇ (for the first task, J2·q̇ = J2·J1⁺·ẋ1 as in Eq. 3).
            let j2_qdot = Vector2::new(
                (0..n).map(|c| self.j2[(0, c)] * qdot[c]).sum(),
                (0..n).map(|c| self.j2[(1, c)] * qdot[c]).sum(),
            );
            let rhs = x2dot - j2_qdot;
            self.project_out_basis();
            self.svd2.factor(&self.j2_projected);
            let lambda2 = self.damping.lambda(self.svd2.sigma_min());
            if !matches!(self.damping, Damping::None) {
                sigma_min = sigma_min.min(self.svd2.sigma_min());
            }
            let alpha1 = self.alpha1(cp.distance);
            self.svd2.solve(&rhs, lambda2, &mut self.delta);
            // The increment is in the null space of the tasks above in exact arithmetic;
            // projecting it once more keeps it there when a nearly singular J̃ amplifies
            // rounding (otherwise it leaks into the end-effector task).
            for b in self.basis[..self.rank * n].chunks_exact(n) {
                let d: f64 = self.delta.iter().zip(b).map(|(x, y)| x * y).sum();
                self.delta.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
            }
            qdot.iter_mut()
                .zip(&self.delta)
                .for_each(|(q, d)| *q += alpha1 * d);
            self.extend_basis();
        }
        ControllerReport {
            avoidance_active: true,
            sigma_min,
            failed: false,
        }
    }
}

impl Tprr {
    /// `j2_projected = j2 · Π(I − bᵢbᵢᵀ)` over the basis rows bᵢ.
    fn project_out_basis(&mut self) {
        let n = self.j2.ncols();
        self.j2_projected.copy_from(&self.j2);
        for b in self.basis[..self.rank * n].chunks_exact(n) {
            for r in 0..2 {
                let d: f64 = (0..n).map(|c| self.j2_projected[(r, c)] * b[c]).sum();
                for (c, bc) in b.iter().enumerate() {
                    self.j2_projected[(r, c)] -= d * bc;
                }
            }
        }
    }

    /// Adds the row space of the task just solved to the basis.
    fn extend_basis(&mut self) {
        let n = self.j2.ncols();
        for k in 0..self.svd2.rank() {
            if self.rank >= n {
                return;
            }
            let (done, rest) = self.basis.split_at_mut(self.rank * n);
            let row = &mut rest[..n];
            self.svd2.right_singular_vector(k, row);
            // Re-orthogonalise against the basis so rounding does not accumulate.
            for b in done.chunks_exact(n) {
                let d: f64 = row.iter().zip(b).map(|(x, y)| x * y).sum();
                row.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
            }
            let norm = row.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm > 1e-9 {
                row.iter_mut().for_each(|x| *x /= norm);
                self.rank += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::ArmModel;
    use crate::controller::Sensed;
    use crate::geometry::{closest_point, ClosestPointMethod};
    use crate::kinematics::{forward_kinematics, tool_jacobian};
    use proptest::prelude::*;

    fn sense(arm: &ArmModel, q: &[f64], goal: Vector2<f64>, obstacles: &[Obstacle]) -> Sensed {
        let mut s = Sensed::new(arm.dof());
        forward_kinematics(arm, q, &mut s.pose);
        tool_jacobian(&s.pose, &mut s.j1);
        s.j1_svd.factor(&s.j1);
        s.goal_offset = goal - s.pose.tool();
        s.closest = obstacles
            .iter()
            .map(|o| closest_point(&s.pose, o, ClosestPointMethod::Exact))
            .collect();
        s
    }

    proptest! {
        #[test]
        fn avoidance_tasks_never_disturb_the_end_effector_task(
            q in prop::collection::vec(-2.5f64..2.5, 8),
            picks in prop::collection::vec((0usize..8, 0.0f64..1.0, -0.2f64..0.2), 1..4),
            gx in -4.0f64..4.0, gy in -4.0f64..4.0,
            robust in proptest::bool::ANY,
        ) {
            // Obstacles placed right next to random links, so 1–3 avoidance tasks are active.
            let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
            let mut pose = crate::kinematics::ArmPose::new(8);
            forward_kinematics(&arm, &q, &mut pose);
            let obstacles: Vec<Obstacle> = picks
                .iter()
                .map(|&(link, s, off)| {
                    let p = pose.point_on_link(link, s) + Vector2::new(off, -off);
                    Obstacle::point(p.x, p.y, 0.3)
                })
                .collect();
            let goal = Vector2::new(gx, gy);
            let sensed = sense(&arm, &q, goal, &obstacles);
            prop_assume!(sensed.j1_svd.sigma_min() > 0.2);
            let mut tprr = if robust {
                Tprr::singularity_robust(8, TprrConfig::default(), SrConfig { sigma_threshold: 0.05, lambda_max: 0.05 })
            } else {
                Tprr::new(8, TprrConfig::default())
            };
            let mut qdot = vec![0.0; 8];
            let input = ControlInput { q: &q, goal, obstacles: &obstacles, dt: 1.0 };
            let report = tprr.compute(&input, &sensed, &mut qdot);
            prop_assert!(report.avoidance_active);
            prop_assert!(qdot.iter().all(|v| v.is_finite()));
            // The undamped inverse of a projected Jacobian that is only rounding noise
            // (an algorithmic singularity) gives the study's 1e13-rad steps, and at that
            // size rounding leaks into the end-effector task: that is what tprr_sr fixes.
            prop_assume!(robust || qdot.iter().all(|v| v.abs() < 1e3));
            // J1·q̇ = ẋ1 exactly: the secondary tasks live in the primary's null space.
            let e = sensed.goal_error();
            let x1dot = sensed.goal_offset * (tprr.config.speed.speed(e) / e);
            let j1q = &sensed.j1 * nalgebra::DVector::from_column_slice(&qdot);
            let scale = 1.0 + qdot.iter().map(|v| v.abs()).fold(0.0, f64::max);
            prop_assert!((j1q[0] - x1dot.x).abs() < 1e-9 * scale, "{} vs {} (scale {scale})", j1q[0], x1dot.x);
            prop_assert!((j1q[1] - x1dot.y).abs() < 1e-9 * scale);
        }
    }

    #[test]
    fn the_nearest_obstacle_has_priority() {
        // Two obstacles near the start pose; the nearest one's task is solved first, so
        // its escape velocity is met exactly (J2 rank 2 after projection) while the
        // other's is met only as far as the remaining freedom allows.
        let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
        let q = crate::config::study_start_pose();
        let mut pose = crate::kinematics::ArmPose::new(8);
        forward_kinematics(&arm, &q, &mut pose);
        let near_p = pose.point_on_link(3, 0.5) + Vector2::new(0.0, -0.1);
        let far_p = pose.point_on_link(5, 0.5) + Vector2::new(0.0, 0.25);
        let obstacles = [
            Obstacle::point(far_p.x, far_p.y, 0.3),
            Obstacle::point(near_p.x, near_p.y, 0.3),
        ];
        let goal = Vector2::new(3.0, 1.0);
        let sensed = sense(&arm, &q, goal, &obstacles);
        let mut tprr = Tprr::new(
            8,
            TprrConfig {
                alpha1: Alpha1::Constant(1.0),
                ..TprrConfig::default()
            },
        );
        let mut qdot = vec![0.0; 8];
        let input = ControlInput {
            q: &q,
            goal,
            obstacles: &obstacles,
            dt: 1.0,
        };
        tprr.compute(&input, &sensed, &mut qdot);
        let cp = sensed.closest[1];
        let mut j2 = Matrix2xX::zeros(8);
        point_jacobian(&sensed.pose, cp.link, cp.s, &mut j2);
        let v = tprr.config.speed.speed(sensed.goal_error());
        let x2 = &j2 * nalgebra::DVector::from_column_slice(&qdot);
        let want = cp.direction * v;
        assert!(
            (x2[0] - want.x).abs() < 1e-9 && (x2[1] - want.y).abs() < 1e-9,
            "{x2:?} vs {want:?}"
        );
    }
}
