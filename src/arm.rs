//! The planar serial arm: link lengths, joint names and limits.
//!
//! This is plain data. It is built from a URDF (see [`crate::load_urdf`]; `urdf.rs` also
//! holds [`ArmModel::default_arm`], the committed `urdf/arm8r.urdf`), or is made
//! directly with [`ArmModel::uniform`] / [`ArmModel::new`].

use nalgebra::Vector2;

use crate::error::Error;

/// Position, velocity and effort limits of one revolute joint (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower position limit [rad].
    pub lower: f64,
    /// Upper position limit [rad].
    pub upper: f64,
    /// Velocity limit [rad/s], > 0.
    pub velocity: f64,
    /// Effort limit [N·m] (carried through from the URDF; the kinematic controllers ignore it;
    /// [`crate::ArmDesign`] sizes it from the acceleration limits).
    pub effort: f64,
}

impl Default for JointLimits {
    fn default() -> Self {
        Self {
            lower: -std::f64::consts::PI,
            upper: std::f64::consts::PI,
            velocity: 1.5,
            effort: 10.0,
        }
    }
}

/// The distances from the base an arm's tool can reach: `inner ≤ ‖p‖ ≤ outer`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachAnnulus {
    /// Smallest reachable distance [m].
    pub inner: f64,
    /// Largest reachable distance [m].
    pub outer: f64,
}

impl ReachAnnulus {
    /// Whether `p` lies in the ring (boundaries included).
    pub fn contains(&self, p: Vector2<f64>) -> bool {
        let r = p.norm();
        !(r > self.outer || r < self.inner)
    }
}

/// A planar serial arm of N revolute joints about +z, joint i at the end of link i−1.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    /// Name of the root link (the frame everything is expressed in).
    pub base_frame: String,
    /// Name of the tool frame at the end of the last link.
    pub tool_frame: String,
    /// Joint names, base to tip.
    pub joint_names: Vec<String>,
    /// Length of link i (from joint i to joint i+1, or the tool) [m].
    pub link_lengths: Vec<f64>,
    /// Limits of joint i.
    pub limits: Vec<JointLimits>,
    /// Half-thickness of the links [m]: each link is the capsule of this radius around its
    /// segment, and clearance is measured to that surface. From the URDF's collision
    /// geometry (half a box's width, a cylinder's or sphere's radius; the largest over the
    /// links, 0 with none); [`DEFAULT_LINK_RADIUS`] for an arm made directly.
    pub link_radius: f64,
}

/// The study's start pose q0 = [90 90 −90 90 −90 90 −90 0]°, in radians: the default of
/// `initial_positions`. Kept with the arm model, below every layer that starts from it.
///
/// # Examples
/// ```
/// let q0 = arm8r::study_start_pose();
/// assert_eq!(q0.len(), 8);
/// assert_eq!(q0[0], std::f64::consts::FRAC_PI_2);
/// ```
pub fn study_start_pose() -> Vec<f64> {
    [90.0f64, 90.0, -90.0, 90.0, -90.0, 90.0, -90.0, 0.0]
        .iter()
        .map(|d| d.to_radians())
        .collect()
}

/// The half-width of the 0.05 m boxes [`crate::generate_urdf`] writes for each link, and the
/// link radius of an arm made with [`ArmModel::new`] or [`ArmModel::uniform`] [m].
///
/// # Examples
/// ```
/// assert_eq!(arm8r::ArmModel::default_arm().link_radius, arm8r::DEFAULT_LINK_RADIUS);
/// ```
pub const DEFAULT_LINK_RADIUS: f64 = 0.025;

impl ArmModel {
    /// An arm of `dof` joints with links of equal `length` and the given velocity limit.
    ///
    /// # Examples
    /// ```
    /// let arm = arm8r::ArmModel::uniform(8, 1.0, 1.5).unwrap();
    /// assert_eq!(arm.dof(), 8);
    /// assert_eq!(arm.reach(), 8.0);
    /// assert_eq!(arm.joint_names[0], "joint1");
    /// ```
    pub fn uniform(dof: usize, length: f64, velocity_limit: f64) -> Result<Self, Error> {
        let limits = JointLimits {
            velocity: velocity_limit,
            ..JointLimits::default()
        };
        Self::new(vec![length; dof], vec![limits; dof])
    }

    /// An arm with the given link lengths and joint limits, default frame and joint names
    /// (`base_link`, `joint1..jointN`, `tool0`) and links [`DEFAULT_LINK_RADIUS`] thick.
    /// Checks every number.
    pub fn new(link_lengths: Vec<f64>, limits: Vec<JointLimits>) -> Result<Self, Error> {
        let joint_names = (1..=link_lengths.len())
            .map(|i| format!("joint{i}"))
            .collect();
        let arm = Self {
            base_frame: "base_link".into(),
            tool_frame: "tool0".into(),
            joint_names,
            link_lengths,
            limits,
            link_radius: DEFAULT_LINK_RADIUS,
        };
        arm.validate()?;
        Ok(arm)
    }

    /// The same arm with links `radius` thick (0: zero-width segments, the study's model).
    ///
    /// # Examples
    /// ```
    /// let arm = arm8r::ArmModel::uniform(8, 1.0, 1.5).unwrap().with_link_radius(0.0);
    /// assert_eq!(arm.link_radius, 0.0);
    /// ```
    pub fn with_link_radius(self, radius: f64) -> Self {
        Self {
            link_radius: radius,
            ..self
        }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.link_lengths.len()
    }

    /// Sum of the link lengths: the largest distance from the base the tool can reach.
    pub fn reach(&self) -> f64 {
        self.link_lengths.iter().sum()
    }

    /// The ring of distances from the base the tool can reach: out to [`ArmModel::reach`],
    /// and in to what the longest link leaves when the others fold back over it.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{ArmModel, JointLimits};
    /// let arm = ArmModel::new(vec![3.0, 1.0], vec![JointLimits::default(); 2]).unwrap();
    /// let ring = arm.reach_annulus();
    /// assert_eq!((ring.inner, ring.outer), (2.0, 4.0));
    /// assert!(arm.can_reach(nalgebra::Vector2::new(0.0, 3.0)));
    /// assert!(!arm.can_reach(nalgebra::Vector2::new(1.0, 0.0)));
    /// ```
    pub fn reach_annulus(&self) -> ReachAnnulus {
        let longest = self.link_lengths.iter().cloned().fold(0.0, f64::max);
        ReachAnnulus {
            inner: (2.0 * longest - self.reach()).max(0.0),
            outer: self.reach(),
        }
    }

    /// Whether the tool can get to `goal` (a point in the base frame).
    pub fn can_reach(&self, goal: Vector2<f64>) -> bool {
        self.reach_annulus().contains(goal)
    }

    /// Velocity limit of every joint, base to tip.
    pub fn velocity_limits(&self) -> impl Iterator<Item = f64> + '_ {
        self.limits.iter().map(|l| l.velocity)
    }

    /// Checks the model: at least two joints, positive finite lengths, sane limits.
    pub fn validate(&self) -> Result<(), Error> {
        let n = self.link_lengths.len();
        if n < 2 {
            return Err(Error::model(format!(
                "the arm needs at least 2 joints, it has {n}"
            )));
        }
        if self.limits.len() != n || self.joint_names.len() != n {
            return Err(Error::model(format!(
                "{n} links but {} joint names and {} limits",
                self.joint_names.len(),
                self.limits.len()
            )));
        }
        for (i, &l) in self.link_lengths.iter().enumerate() {
            if !(l.is_finite() && l > 0.0) {
                return Err(Error::model(format!(
                    "link {} length must be a positive finite number, got {l}",
                    i + 1
                )));
            }
        }
        if !(self.link_radius.is_finite() && self.link_radius >= 0.0) {
            return Err(Error::model(format!(
                "link radius must be a finite number ≥ 0, got {}",
                self.link_radius
            )));
        }
        for (name, lim) in self.joint_names.iter().zip(&self.limits) {
            if !(lim.lower.is_finite() && lim.upper.is_finite() && lim.lower < lim.upper) {
                return Err(Error::model(format!(
                    "joint {name}: position limits must be finite with lower < upper, got [{}, {}]",
                    lim.lower, lim.upper
                )));
            }
            if !(lim.velocity.is_finite() && lim.velocity > 0.0) {
                return Err(Error::model(format!(
                    "joint {name}: velocity limit must be positive and finite, got {}",
                    lim.velocity
                )));
            }
        }
        Ok(())
    }
}
