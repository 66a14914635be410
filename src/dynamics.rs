//! The arm's rigid-body figures, for its URDF: link masses and inertias from a linear
//! density, acceleration limits per joint, and effort limits that let every joint reach its
//! acceleration limit.
//!
//! The controllers are kinematic and read none of this; it is what a dynamic simulator
//! (MuJoCo, `launch_scripts/mujoco_arm.py`) or a real arm's drives see. [`ArmDesign`] is what
//! `arm8r urdf` builds an arm from; [`DesignedArm`] writes its URDF, its acceleration limits
//! (MoveIt's `joint_limits.yaml` layout) and a table of its figures.
//!
//! Sizing: joint j's effort is `margin · Σ_k |M_jk(0)| · a_k`, with M(0) the joint-space
//! inertia stretched out (q = 0) and a_k the acceleration limits: the torque for joint j to
//! reach its limit while every other joint accelerates at its own, in the worst combination
//! of signs. Stretched out is the worst pose, since every entry of M(q) is a sum of terms
//! `c·cos(…)` whose `c` are all positive, and at q = 0 every cosine is 1; there the
//! velocity-product (centrifugal and Coriolis) torques vanish too, as every such force points
//! along the arm. The margin covers those torques at bent poses and the drives' losses.

use nalgebra::{DMatrix, Vector2};

use crate::arm::{ArmModel, JointLimits};
use crate::error::Error;
use crate::kinematics::{forward_kinematics, ArmPose};

/// Mass per metre of link [kg/m] of the default arm: a 50 mm carbon-fibre tube with the
/// joint drives and their cabling spread along it.
pub const DEFAULT_DENSITY: f64 = 1.5;
/// The default acceleration profile [m/s²]: each joint alone may accelerate the tool of the
/// stretched arm this fast (see [`acceleration_profile`]).
pub const DEFAULT_TOOL_ACCELERATION: f64 = 2.5;
/// Effort over the worst-case inertial torque of the default arm: the rest (23 %) is left
/// for velocity-product torques, which reach 22 % of an effort at bent poses with links
/// moving at 1 m/s (twice the task speed; docs/mujoco.md).
pub const DEFAULT_EFFORT_MARGIN: f64 = 1.3;
/// Side of the square cross-section of a link's box (visual and inertia) when the arm's
/// links have no thickness (`link_radius` 0) [m]; otherwise the box is `2·link_radius` wide.
pub const LINK_WIDTH: f64 = 0.05;

/// Side of a link's box for links `radius` thick: `2·radius`, or [`LINK_WIDTH`] for 0.
pub(crate) fn link_width(radius: f64) -> f64 {
    if radius > 0.0 {
        2.0 * radius
    } else {
        LINK_WIDTH
    }
}

/// Mass and inertia of one link, in the link's frame (joint at the origin, link along +x).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkInertial {
    /// Mass [kg].
    pub mass: f64,
    /// x of the centre of mass on the link [m].
    pub com_x: f64,
    /// Moment of inertia about the link's own axis (x) through the centre [kg·m²].
    pub ixx: f64,
    /// About y through the centre [kg·m²].
    pub iyy: f64,
    /// About z through the centre (the joint axes' direction) [kg·m²].
    pub izz: f64,
}

impl LinkInertial {
    /// A uniform box `len` long with a square section of side `width`, `density · len` kg,
    /// centred at `len / 2`: the link's collision box filled evenly.
    ///
    /// # Examples
    /// ```
    /// let i = arm8r::LinkInertial::uniform_box(1.0, 0.05, 1.5);
    /// assert_eq!((i.mass, i.com_x), (1.5, 0.5));
    /// assert!((i.izz - 1.5 * (1.0 + 0.0025) / 12.0).abs() < 1e-15);
    /// ```
    pub fn uniform_box(len: f64, width: f64, density: f64) -> Self {
        let mass = density * len;
        let iyy = mass * (len * len + width * width) / 12.0;
        Self {
            mass,
            com_x: len / 2.0,
            ixx: mass * (width * width + width * width) / 12.0,
            iyy,
            izz: iyy,
        }
    }
}

/// How the acceleration limits are chosen.
#[derive(Debug, Clone, PartialEq)]
pub enum DesignAcceleration {
    /// [`acceleration_profile`] for this tool acceleration [m/s²].
    ToolProfile(f64),
    /// One limit per joint [rad/s²].
    PerJoint(Vec<f64>),
}

/// What `arm8r urdf` builds an arm from. [`Default`] is the committed `urdf/arm8r.urdf`.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmDesign {
    /// Link lengths [m], base to tip.
    pub link_lengths: Vec<f64>,
    /// Velocity limit of every joint [rad/s].
    pub velocity_limit: f64,
    /// Mass per metre of every link [kg/m].
    pub density: f64,
    /// The joints' acceleration limits.
    pub acceleration: DesignAcceleration,
    /// Effort over the worst-case inertial torque, ≥ 1.
    pub effort_margin: f64,
}

impl Default for ArmDesign {
    fn default() -> Self {
        Self {
            link_lengths: vec![1.0; 8],
            velocity_limit: 1.5,
            density: DEFAULT_DENSITY,
            acceleration: DesignAcceleration::ToolProfile(DEFAULT_TOOL_ACCELERATION),
            effort_margin: DEFAULT_EFFORT_MARGIN,
        }
    }
}

/// Acceleration limits that give every joint the same reach at the tool: joint j's limit is
/// `tool_acceleration / r_j`, r_j the distance from joint j to the tool with the arm
/// stretched, rounded down to two significant digits. Inner joints, which move more of the
/// arm further, get lower limits.
///
/// # Examples
/// ```
/// let a = arm8r::acceleration_profile(&[1.0; 8], 2.5);
/// assert_eq!(a, [0.31, 0.35, 0.41, 0.5, 0.62, 0.83, 1.2, 2.5]);
/// ```
pub fn acceleration_profile(link_lengths: &[f64], tool_acceleration: f64) -> Vec<f64> {
    let mut out: Vec<f64> = link_lengths
        .iter()
        .rev()
        .scan(0.0, |r, &l| {
            *r += l;
            Some(round_sig(tool_acceleration / *r, 2, Round::Down))
        })
        .collect();
    out.reverse();
    out
}

/// Which way [`round_sig`] rounds.
#[derive(Debug, Clone, Copy)]
enum Round {
    Down,
    Up,
}

/// `x` > 0 rounded to `digits` significant digits, as the double nearest that decimal (so
/// that it prints short: 0.31, 507).
fn round_sig(x: f64, digits: i32, dir: Round) -> f64 {
    let exp = x.log10().floor() as i32 - (digits - 1);
    // Scale by an exact power of ten: one rounding each way.
    let scaled = if exp >= 0 {
        x / 10f64.powi(exp)
    } else {
        x * 10f64.powi(-exp)
    };
    // A decimal already this short (2.5, 0.5) keeps its last digit despite a rounding error.
    let m = match dir {
        Round::Down => (scaled + 1e-9).floor(),
        Round::Up => (scaled - 1e-9).ceil(),
    };
    if exp >= 0 {
        m * 10f64.powi(exp)
    } else {
        m / 10f64.powi(-exp)
    }
}

impl ArmDesign {
    /// Checks the design and sizes the arm: masses and inertias, acceleration limits,
    /// efforts. Errors name the `arm8r urdf` flag of a bad number.
    ///
    /// # Examples
    /// ```
    /// let d = arm8r::ArmDesign::default().build().unwrap();
    /// assert_eq!(d.arm.dof(), 8);
    /// assert_eq!(d.total_mass(), 12.0);
    /// let bad = arm8r::ArmDesign { density: -1.0, ..Default::default() };
    /// assert_eq!(bad.build().unwrap_err().subject(), Some("--density"));
    /// ```
    pub fn build(&self) -> Result<DesignedArm, Error> {
        let n = self.link_lengths.len();
        let positive = |flag: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::config(flag, format!("must be positive, got {v}")))
            }
        };
        positive("--density", self.density)?;
        if !(self.effort_margin.is_finite() && self.effort_margin >= 1.0) {
            return Err(Error::config(
                "--effort-margin",
                format!("must be at least 1, got {}", self.effort_margin),
            ));
        }
        let limits = JointLimits {
            velocity: self.velocity_limit,
            ..JointLimits::default()
        };
        let mut arm = ArmModel::new(self.link_lengths.clone(), vec![limits; n])?;
        let acceleration_limits = match &self.acceleration {
            DesignAcceleration::ToolProfile(a) => {
                positive("--tool-acceleration", *a)?;
                acceleration_profile(&self.link_lengths, *a)
            }
            DesignAcceleration::PerJoint(a) if a.len() != n => {
                return Err(Error::config(
                    "--acceleration-limit",
                    format!("{} values for {n} joints (give one or {n})", a.len()),
                ))
            }
            DesignAcceleration::PerJoint(a) => a.clone(),
        };
        for &a in &acceleration_limits {
            positive("--acceleration-limit", a)?;
        }
        let links = self
            .link_lengths
            .iter()
            .map(|&l| LinkInertial::uniform_box(l, link_width(arm.link_radius), self.density))
            .collect();
        let mut designed = DesignedArm {
            arm: arm.clone(),
            links,
            acceleration_limits,
            density: self.density,
            effort_margin: self.effort_margin,
        };
        for (lim, f) in arm.limits.iter_mut().zip(designed.joint_figures()) {
            lim.effort = round_sig(self.effort_margin * f.worst_case_torque, 3, Round::Up);
        }
        designed.arm = arm;
        Ok(designed)
    }
}

/// An arm with its dynamics: what [`ArmDesign::build`] makes.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignedArm {
    /// Kinematics and limits; `limits[j].effort` is joint j's sized effort.
    pub arm: ArmModel,
    /// Mass and inertia of every link.
    pub links: Vec<LinkInertial>,
    /// Acceleration limit of every joint [rad/s²].
    pub acceleration_limits: Vec<f64>,
    /// Mass per metre of link [kg/m].
    pub density: f64,
    /// Effort over the worst-case inertial torque.
    pub effort_margin: f64,
}

/// One joint's figures at full reach (the arm stretched out).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointFigures {
    /// M_jj(0): the inertia joint j moves, the joints beyond it held [kg·m²].
    pub inertia: f64,
    /// The joint's acceleration limit a_j [rad/s²].
    pub acceleration_limit: f64,
    /// a_j · M_jj(0): the torque for a_j with no other joint accelerating [N·m].
    pub alone_torque: f64,
    /// Σ_k |M_jk(0)| · a_k: the torque for a_j with every joint at its limit, signs adding [N·m].
    pub worst_case_torque: f64,
    /// The URDF's effort: margin × the worst case, rounded up to 3 digits [N·m].
    pub effort: f64,
}

impl DesignedArm {
    /// Total mass of the links [kg].
    pub fn total_mass(&self) -> f64 {
        self.links.iter().map(|l| l.mass).sum()
    }

    /// The joint-space inertia matrix M(q) [kg·m²]: τ = M(q) q̈ when q̇ = 0.
    ///
    /// # Examples
    /// ```
    /// let d = arm8r::ArmDesign::default().build().unwrap();
    /// let m = d.mass_matrix(&[0.0; 8]);
    /// // Joint 8 turns link 8 (1.5 kg, 1 m, 50 mm box) about its end.
    /// assert!((m[(7, 7)] - 1.5 * (1.0 / 3.0 + 0.0025 / 12.0)).abs() < 1e-12);
    /// assert_eq!(m, m.transpose());
    /// ```
    pub fn mass_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        let n = self.arm.dof();
        let mut pose = ArmPose::new(n);
        forward_kinematics(&self.arm, q, &mut pose);
        // M_jk = Σ_{i ≥ max(j,k)} m_i (c_i − o_j)·(c_i − o_k) + I_i, with c_i link i's centre
        // and o_j joint j: expanded in sums over the links beyond max(j,k), built from the
        // tip inward, it costs O(N²) (a 1000-joint arm's in milliseconds).
        let (mut s0, mut s1, mut s2, mut si) = (0.0, Vector2::zeros(), 0.0, 0.0);
        let mut tail = Vec::with_capacity(n); // tail[t] = sums over links t..n
        for (i, link) in self.links.iter().enumerate().rev() {
            let c = pose.point_on_link(i, link.com_x);
            s0 += link.mass;
            s1 += link.mass * c;
            s2 += link.mass * c.norm_squared();
            si += link.izz;
            tail.push((s0, s1, s2, si));
        }
        tail.reverse();
        DMatrix::from_fn(n, n, |j, k| {
            let (s0, s1, s2, si) = tail[j.max(k)];
            let (oj, ok) = (pose.points[j], pose.points[k]);
            s2 - (oj + ok).dot(&s1) + oj.dot(&ok) * s0 + si
        })
    }

    /// Every joint's figures at full reach, base to tip.
    pub fn joint_figures(&self) -> Vec<JointFigures> {
        let m = self.mass_matrix(&vec![0.0; self.arm.dof()]);
        let a = &self.acceleration_limits;
        (0..a.len())
            .map(|j| JointFigures {
                inertia: m[(j, j)],
                acceleration_limit: a[j],
                alone_torque: a[j] * m[(j, j)],
                worst_case_torque: (0..a.len()).map(|k| m[(j, k)].abs() * a[k]).sum(),
                effort: self.arm.limits[j].effort,
            })
            .collect()
    }

    /// The acceleration limits as a ROS 2 parameter file in MoveIt's `joint_limits.yaml`
    /// layout (`joint_limits.<joint>.has_acceleration_limits`, `.max_acceleration`, as
    /// ros2_control reads them from a node's parameters), with `acceleration_limit` (for a
    /// joint not listed) the smallest of them.
    ///
    /// # Examples
    /// ```
    /// let yaml = arm8r::ArmDesign::default().build().unwrap().joint_limits_yaml();
    /// assert!(yaml.contains("    joint_limits:\n      joint1:\n        has_acceleration_limits: true\n        max_acceleration: 0.31\n"));
    /// ```
    pub fn joint_limits_yaml(&self) -> String {
        let smallest = self
            .acceleration_limits
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let mut out = String::from(
            "# Acceleration limits of the arm in urdf/arm8r.urdf, in MoveIt's joint_limits.yaml\n\
             # layout (ros2_control reads the same keys from a node's parameters). Generated by\n\
             # `arm8r urdf --joint-limits`: do not edit, regenerate (tests/urdf.rs checks it).\n\
             # The URDF's efforts are sized for these limits: every joint reaches its limit with\n\
             # the arm stretched out while every other joint accelerates at its own.\n\
             # Position and velocity limits are the URDF's.\n\
             /**:\n  ros__parameters:\n",
        );
        out += &format!(
            "    acceleration_limit: {smallest}  # rad/s², a joint not listed below\n    joint_limits:\n"
        );
        for (name, a) in self.arm.joint_names.iter().zip(&self.acceleration_limits) {
            out += &format!(
                "      {name}:\n        has_acceleration_limits: true\n        max_acceleration: {a}\n"
            );
        }
        out
    }

    /// The arm's figures as a Markdown table (the README's, `arm8r urdf --summary`).
    pub fn summary_markdown(&self) -> String {
        let lengths = &self.arm.link_lengths;
        let same = lengths.iter().all(|&l| l == lengths[0]);
        let links = if same {
            format!("{} links of {} m", lengths.len(), lengths[0])
        } else {
            format!("{} links, {} m in all", lengths.len(), self.arm.reach())
        };
        let mut out = format!(
            "{links} at {} kg/m: {} kg moving. Effort = {} × the worst case (every joint at its \
             acceleration limit at once, stretched out).\n\n\
             | joint | link mass kg | inertia at full reach kg·m² | acceleration limit rad/s² \
             | torque, joint alone N·m | torque, worst case N·m | effort (peak torque) N·m |\n\
             | --- | --- | --- | --- | --- | --- | --- |\n",
            self.density,
            fmt3(self.total_mass()),
            self.effort_margin
        );
        for ((name, link), f) in self
            .arm
            .joint_names
            .iter()
            .zip(&self.links)
            .zip(self.joint_figures())
        {
            out += &format!(
                "| {name} | {} | {} | {} | {} | {} | {} |\n",
                fmt3(link.mass),
                fmt3(f.inertia),
                f.acceleration_limit,
                fmt3(f.alone_torque),
                fmt3(f.worst_case_torque),
                f.effort
            );
        }
        out
    }
}

/// Three significant digits (at least the units), for tables.
fn fmt3(x: f64) -> String {
    let digits = if x == 0.0 {
        0
    } else {
        (2 - x.abs().log10().floor() as i32).max(0) as usize
    };
    format!("{x:.digits$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_keeps_short_decimals_and_goes_the_stated_way() {
        assert_eq!(round_sig(2.5, 2, Round::Down), 2.5);
        assert_eq!(round_sig(0.5, 2, Round::Down), 0.5);
        assert_eq!(round_sig(2.5 / 3.0, 2, Round::Down), 0.83);
        assert_eq!(round_sig(10.0 / 7.0, 2, Round::Down), 1.4);
        assert_eq!(round_sig(506.01, 3, Round::Up), 507.0);
        assert_eq!(round_sig(506.0, 3, Round::Up), 506.0);
        assert_eq!(round_sig(16.11, 3, Round::Up), 16.2);
        assert_eq!(round_sig(0.0123, 3, Round::Up), 0.0123);
    }

    #[test]
    fn the_mass_matrix_is_the_sum_over_links_of_their_jacobians() {
        use crate::kinematics::point_jacobian;
        let design = ArmDesign {
            link_lengths: vec![0.7, 1.3, 0.4, 2.0],
            ..Default::default()
        };
        let d = design.build().unwrap();
        let q = [0.3, -1.2, 2.5, 0.9];
        let mut pose = ArmPose::new(4);
        forward_kinematics(&d.arm, &q, &mut pose);
        let mut want = DMatrix::zeros(4, 4);
        let mut jac = nalgebra::Matrix2xX::zeros(4);
        for (i, link) in d.links.iter().enumerate() {
            point_jacobian(&pose, i, link.com_x, &mut jac);
            want += link.mass * jac.transpose() * &jac;
            // Link i turns with every joint up to i.
            want.view_mut((0, 0), (i + 1, i + 1))
                .add_scalar_mut(link.izz);
        }
        let got = d.mass_matrix(&q);
        assert!((got - &want).amax() < 1e-12 * want.amax(), "{want}");
    }

    #[test]
    fn fmt3_gives_three_digits() {
        assert_eq!(fmt3(256.0025), "256");
        assert_eq!(fmt3(1.5), "1.50");
        assert_eq!(fmt3(0.50031), "0.500");
        assert_eq!(fmt3(1234.5), "1234");
    }
}
