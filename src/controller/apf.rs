//! Artificial potential field (Khatib 1986), the study's Eqs. 4–10: a parabolic (or, beyond
//! `conic_distance`, conic) attraction of the end effector to the goal, a repulsion of the
//! closest point of every obstacle in range, τ = J1ᵀF_att + Σ J2ᵀF_rep, q̇ = α·τ/‖τ‖.
//!
//! The study's fixed step length makes the end effector hop around the goal forever
//! ("Converged? FALSE"). `settle_distance` is the speed control the study names but did
//! not build: inside that error the speed shrinks linearly, so the hops die out.

use nalgebra::{Matrix2xX, Vector2};

use super::{ControlInput, Controller, ControllerReport, Sensed};

/// APF gains.
///
/// # Examples
/// ```
/// let c = arm8r::ApfConfig { settle_distance: 0.2, ..Default::default() };
/// assert_eq!((c.zeta, c.eta, c.alpha), (1.0, 1.0, 0.005));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApfConfig {
    /// ζ: attractive gain.
    pub zeta: f64,
    /// η: repulsive gain.
    pub eta: f64,
    /// α: ‖q̇‖ [rad/s].
    pub alpha: f64,
    /// d: parabolic well inside, conic outside [m] (∞: the study).
    pub conic_distance: f64,
    /// Linear slow-down inside this goal error [m] (0: off, the study).
    pub settle_distance: f64,
}

impl Default for ApfConfig {
    fn default() -> Self {
        Self {
            zeta: 1.0,
            eta: 1.0,
            alpha: 0.005,
            conic_distance: f64::INFINITY,
            settle_distance: 0.0,
        }
    }
}

/// Smallest distance the repulsion is evaluated at, so it stays finite on contact.
const MIN_RHO: f64 = 1e-6;

/// The APF controller.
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
/// use arm8r::{Apf, ApfConfig};
/// let mut apf = Apf::new(8, ApfConfig::default());
/// let report = apf.compute(&input, &sensed, &mut qdot);
/// assert!(report.avoidance_active);
/// // A fixed step length α.
/// let norm = qdot.iter().map(|v| v * v).sum::<f64>().sqrt();
/// assert!((norm - apf.config.alpha).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct Apf {
    /// Gains (public so a caller can retune between steps).
    pub config: ApfConfig,
    j2: Matrix2xX<f64>,
}

impl Apf {
    /// An APF controller for `dof` joints.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{Apf, ApfConfig, Controller};
    /// let apf = Apf::new(8, ApfConfig::default());
    /// assert_eq!(apf.name(), "apf");
    /// ```
    pub fn new(dof: usize, config: ApfConfig) -> Self {
        Self {
            config,
            j2: Matrix2xX::zeros(dof),
        }
    }

    /// F_att of Eq. 4 for the offset `goal − p`.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{Apf, ApfConfig};
    /// use nalgebra::Vector2;
    /// let apf = Apf::new(2, ApfConfig { zeta: 2.0, conic_distance: 1.0, ..Default::default() });
    /// assert_eq!(apf.attraction(Vector2::new(0.5, 0.0)), Vector2::new(1.0, 0.0)); // parabolic
    /// assert_eq!(apf.attraction(Vector2::new(4.0, 0.0)), Vector2::new(2.0, 0.0)); // conic: capped
    /// ```
    pub fn attraction(&self, goal_offset: Vector2<f64>) -> Vector2<f64> {
        let e = goal_offset.norm();
        let c = &self.config;
        if e <= c.conic_distance {
            c.zeta * goal_offset
        } else {
            goal_offset * (c.conic_distance * c.zeta / e)
        }
    }

    /// |F_rep| of Eq. 6 at clearance ρ with influence ρ0 (0 outside).
    ///
    /// # Examples
    /// ```
    /// let apf = arm8r::Apf::new(2, arm8r::ApfConfig::default());
    /// assert_eq!(apf.repulsion_magnitude(0.5, 0.3), 0.0); // outside the influence
    /// assert!(apf.repulsion_magnitude(0.1, 0.3) > apf.repulsion_magnitude(0.2, 0.3));
    /// ```
    pub fn repulsion_magnitude(&self, rho: f64, rho0: f64) -> f64 {
        if rho > rho0 || rho0 <= 0.0 {
            return 0.0;
        }
        let rho = rho.max(MIN_RHO);
        self.config.eta * (1.0 / rho - 1.0 / rho0) / (rho * rho)
    }
}

impl Controller for Apf {
    fn name(&self) -> &'static str {
        "apf"
    }

    fn compute(
        &mut self,
        input: &ControlInput<'_>,
        sensed: &Sensed,
        qdot: &mut [f64],
    ) -> ControllerReport {
        let n = qdot.len();
        let f_att = self.attraction(sensed.goal_offset);
        for (c, out) in qdot.iter_mut().enumerate() {
            *out = sensed.j1[(0, c)] * f_att.x + sensed.j1[(1, c)] * f_att.y;
        }
        let mut active = false;
        for (k, obstacle) in input.obstacles.iter().enumerate() {
            let cp = &sensed.closest[k];
            let mag = self.repulsion_magnitude(cp.clearance, obstacle.influence);
            if cp.clearance > obstacle.influence || obstacle.influence <= 0.0 {
                continue;
            }
            active = true;
            let f = cp.direction * mag;
            sensed.point_jacobian(cp.link, cp.s, &mut self.j2);
            for (c, out) in qdot.iter_mut().enumerate().take(n) {
                *out += self.j2[(0, c)] * f.x + self.j2[(1, c)] * f.y;
            }
        }
        let norm = qdot.iter().map(|v| v * v).sum::<f64>().sqrt();
        let mut speed = self.config.alpha;
        if self.config.settle_distance > 0.0 {
            speed *= (sensed.goal_error() / self.config.settle_distance).min(1.0);
        }
        let scale = if norm > 0.0 && norm.is_finite() {
            speed / norm
        } else {
            0.0
        };
        qdot.iter_mut().for_each(|v| *v *= scale);
        ControllerReport {
            avoidance_active: active,
            sigma_min: sensed.j1_svd.sigma_min(),
            failed: !norm.is_finite(),
            // Repulsion may push the tool back by design; without it the field is pure
            // attraction, and the pipeline keeps it from losing ground like the others.
            goal_yielded: active,
            ..ControllerReport::plain(0.0)
        }
    }

    fn keeps_ground(&self) -> bool {
        true
    }
}
