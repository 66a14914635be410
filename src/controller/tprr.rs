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

        let Some(k) = sensed.nearest_active(input.obstacles) else {
            return ControllerReport {
                avoidance_active: false,
                sigma_min,
                failed: false,
            };
        };
        let cp = &sensed.closest[k];
        let obstacle: &Obstacle = &input.obstacles[k];
        point_jacobian(&sensed.pose, cp.link, cp.s, &mut self.j2);
        // Escape along the obstacle-to-point direction; a moving obstacle's approach
        // speed is fed forward so the point at least keeps pace with it.
        let approach = obstacle.velocity.dot(&cp.direction).max(0.0);
        let x2dot = cp.direction * (self.config.alpha2 * v + approach);
        // α2·ẋ2 − J2·J1⁺·ẋ1 = α2·ẋ2 − J2·q̇_primary.
        let j2_qdot = Vector2::new(
            (0..qdot.len()).map(|c| self.j2[(0, c)] * qdot[c]).sum(),
            (0..qdot.len()).map(|c| self.j2[(1, c)] * qdot[c]).sum(),
        );
        let rhs = x2dot - j2_qdot;
        svd1.project_rows_into_null_space(&self.j2, &mut self.j2_projected);
        self.svd2.factor(&self.j2_projected);
        let lambda2 = self.damping.lambda(self.svd2.sigma_min());
        if !matches!(self.damping, Damping::None) {
            sigma_min = sigma_min.min(self.svd2.sigma_min());
        }
        self.svd2
            .solve_add(&rhs, lambda2, self.alpha1(cp.distance), qdot);
        ControllerReport {
            avoidance_active: true,
            sigma_min,
            failed: false,
        }
    }
}
