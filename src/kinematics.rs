//! Forward kinematics and analytic Jacobians of the planar arm.
//!
//! Everything writes into caller-owned buffers so a control step allocates nothing.

use nalgebra::{Matrix2xX, Vector2};

use crate::arm::{ArmModel, JointLimits};

/// Positions of every joint and the tool for one configuration.
///
/// `points[i]` is joint i+1 (`points[0]` the base joint at the origin), `points[N]` the tool.
/// `angles[i]` is the absolute angle of link i (sum of q[0..=i]).
///
/// # Examples
/// ```
/// use arm8r::{forward_kinematics, ArmModel, ArmPose};
/// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
/// let mut pose = ArmPose::new(2);
/// forward_kinematics(&arm, &[std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2], &mut pose);
/// // Up one metre, then right one metre.
/// assert_eq!(pose.points.len(), 3);
/// assert!((pose.points[1] - nalgebra::Vector2::new(0.0, 1.0)).norm() < 1e-12);
/// assert!((pose.angles[1] - 0.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ArmPose {
    /// N+1 points: joint 1 (origin) .. joint N, then the tool.
    pub points: Vec<Vector2<f64>>,
    /// Absolute angle of each link [rad].
    pub angles: Vec<f64>,
    /// Unit direction of each link, (cos, sin) of its angle: computed once with the pose, so
    /// what needs a direction (a point along a link, a normal) needs no trigonometry.
    pub dirs: Vec<Vector2<f64>>,
}

impl ArmPose {
    /// A pose buffer for an arm of `dof` joints (all zero until [`forward_kinematics`] fills it).
    ///
    /// # Examples
    /// ```
    /// let pose = arm8r::ArmPose::new(3);
    /// assert_eq!((pose.points.len(), pose.angles.len()), (4, 3));
    /// ```
    pub fn new(dof: usize) -> Self {
        Self {
            points: vec![Vector2::zeros(); dof + 1],
            angles: vec![0.0; dof],
            dirs: vec![Vector2::new(1.0, 0.0); dof],
        }
    }

    /// Makes this pose a copy of `other` (same number of joints), allocating nothing.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{forward_kinematics, ArmModel, ArmPose};
    /// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
    /// let (mut a, mut b) = (ArmPose::new(2), ArmPose::new(2));
    /// forward_kinematics(&arm, &[0.3, -0.2], &mut a);
    /// b.copy_from(&a);
    /// assert_eq!(a, b);
    /// ```
    pub fn copy_from(&mut self, other: &ArmPose) {
        self.points.copy_from_slice(&other.points);
        self.angles.copy_from_slice(&other.angles);
        self.dirs.copy_from_slice(&other.dirs);
    }

    /// Number of joints this pose describes.
    ///
    /// # Examples
    /// ```
    /// assert_eq!(arm8r::ArmPose::new(5).dof(), 5);
    /// ```
    pub fn dof(&self) -> usize {
        self.angles.len()
    }

    /// The tool (end-effector) position.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{forward_kinematics, ArmModel, ArmPose};
    /// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
    /// let mut pose = ArmPose::new(2);
    /// forward_kinematics(&arm, &[std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2], &mut pose);
    /// // Up one metre, then right one metre.
    /// assert!((pose.tool() - nalgebra::Vector2::new(1.0, 1.0)).norm() < 1e-12);
    /// ```
    pub fn tool(&self) -> Vector2<f64> {
        self.points[self.angles.len()]
    }

    /// Start and end of link `i` (0-based).
    ///
    /// # Examples
    /// ```
    /// use arm8r::{forward_kinematics, ArmModel, ArmPose};
    /// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
    /// let mut pose = ArmPose::new(2);
    /// forward_kinematics(&arm, &[std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2], &mut pose);
    /// // Up one metre, then right one metre.
    /// let (a, b) = pose.link(1);
    /// assert!((a - nalgebra::Vector2::new(0.0, 1.0)).norm() < 1e-12);
    /// assert!((b - nalgebra::Vector2::new(1.0, 1.0)).norm() < 1e-12);
    /// ```
    pub fn link(&self, i: usize) -> (Vector2<f64>, Vector2<f64>) {
        (self.points[i], self.points[i + 1])
    }

    /// The length of link `i` (0-based) as placed in this pose [m].
    ///
    /// # Examples
    /// ```
    /// use arm8r::{forward_kinematics, ArmModel, ArmPose};
    /// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
    /// let mut pose = ArmPose::new(2);
    /// forward_kinematics(&arm, &[std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2], &mut pose);
    /// // Up one metre, then right one metre.
    /// assert!((pose.link_length(1) - 1.0).abs() < 1e-15);
    /// ```
    pub fn link_length(&self, i: usize) -> f64 {
        (self.points[i + 1] - self.points[i]).norm()
    }

    /// The point at distance `s` along link `i` from its joint.
    ///
    /// # Examples
    /// ```
    /// use arm8r::{forward_kinematics, ArmModel, ArmPose};
    /// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
    /// let mut pose = ArmPose::new(2);
    /// forward_kinematics(&arm, &[std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2], &mut pose);
    /// // Up one metre, then right one metre.
    /// assert!((pose.point_on_link(1, 0.25) - nalgebra::Vector2::new(0.25, 1.0)).norm() < 1e-12);
    /// ```
    pub fn point_on_link(&self, i: usize, s: f64) -> Vector2<f64> {
        self.points[i] + s * self.dirs[i]
    }
}

/// Fills `pose` with the joint and tool positions of configuration `q`.
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, ArmPose, forward_kinematics};
/// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
/// let mut pose = ArmPose::new(2);
/// forward_kinematics(&arm, &[std::f64::consts::FRAC_PI_2, 0.0], &mut pose);
/// assert!((pose.tool() - nalgebra::Vector2::new(0.0, 2.0)).norm() < 1e-12);
/// ```
pub fn forward_kinematics(arm: &ArmModel, q: &[f64], pose: &mut ArmPose) {
    debug_assert_eq!(q.len(), arm.dof());
    let absolute = q.iter().scan(0.0, |angle, &qi| {
        *angle += qi;
        Some(*angle)
    });
    place_links(absolute.zip(arm.link_lengths.iter().copied()), pose);
}

/// Fills `out` with the pose after the joints of `pose` have moved at `qdot` for `dt`:
/// every link keeps its length and turns by the sum of the joint steps up to it (forward
/// kinematics of q + q̇·dt, needing no arm model).
///
/// # Examples
/// ```
/// use arm8r::{forward_kinematics, forward_kinematics_step, ArmModel, ArmPose};
/// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
/// let (mut now, mut next) = (ArmPose::new(2), ArmPose::new(2));
/// forward_kinematics(&arm, &[0.0, 0.0], &mut now);
/// forward_kinematics_step(&now, &[0.5, 0.0], std::f64::consts::PI, &mut next);
/// assert!((next.tool() - nalgebra::Vector2::new(0.0, 2.0)).norm() < 1e-12);
/// ```
pub fn forward_kinematics_step(pose: &ArmPose, qdot: &[f64], dt: f64, out: &mut ArmPose) {
    debug_assert_eq!(qdot.len(), pose.dof());
    let turned = qdot.iter().zip(&pose.angles).scan(0.0, |turn, (v, a)| {
        *turn += v * dt;
        Some(a + *turn)
    });
    let lengths = (0..pose.dof()).map(|i| pose.link_length(i));
    place_links(turned.zip(lengths), out);
}

/// The one chain of forward kinematics: the links laid end to end from the base at the
/// origin, each `(absolute angle, length)`.
fn place_links(links: impl Iterator<Item = (f64, f64)>, pose: &mut ArmPose) {
    let mut p = Vector2::zeros();
    pose.points[0] = p;
    for (i, (angle, len)) in links.enumerate() {
        debug_assert!(i < pose.dof());
        pose.angles[i] = angle;
        let (sin, cos) = angle.sin_cos();
        pose.dirs[i] = Vector2::new(cos, sin);
        p += len * pose.dirs[i];
        pose.points[i + 1] = p;
    }
}

/// Writes into `jac` (2×N) the position Jacobian of the point at distance `s` along link
/// `link` (0-based): column j is ẑ × (p − p_j) for the joints j ≤ `link` that move it, zero
/// for the joints beyond. `link = N−1, s = l_N` is the end-effector Jacobian.
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, ArmPose, forward_kinematics, point_jacobian};
/// let arm = ArmModel::uniform(3, 1.0, 1.0).unwrap();
/// let mut pose = ArmPose::new(3);
/// forward_kinematics(&arm, &[0.0, 0.0, 0.0], &mut pose);
/// let mut j = nalgebra::Matrix2xX::zeros(3);
/// point_jacobian(&pose, 2, 1.0, &mut j);
/// // Stretched along x: every joint moves the tip straight up by its lever arm.
/// assert_eq!(j.row(1).iter().copied().collect::<Vec<_>>(), vec![3.0, 2.0, 1.0]);
/// ```
pub fn point_jacobian(pose: &ArmPose, link: usize, s: f64, jac: &mut Matrix2xX<f64>) {
    let p = pose.point_on_link(link, s);
    jacobian_of_point(pose, link, p, jac);
}

/// The end-effector (tool) position Jacobian, 2×N.
///
/// # Examples
/// ```
/// use arm8r::{forward_kinematics, tool_jacobian, ArmModel, ArmPose};
/// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
/// let mut pose = ArmPose::new(2);
/// forward_kinematics(&arm, &[0.0, 0.0], &mut pose);
/// let mut j = nalgebra::Matrix2xX::zeros(2);
/// tool_jacobian(&pose, &mut j);
/// // Stretched along x: both joints move the tool straight up, by their lever arms.
/// assert_eq!(j, nalgebra::Matrix2xX::from_column_slice(&[0.0, 2.0, 0.0, 1.0]));
/// ```
pub fn tool_jacobian(pose: &ArmPose, jac: &mut Matrix2xX<f64>) {
    let n = pose.dof();
    jacobian_of_point(pose, n - 1, pose.tool(), jac);
}

/// Jacobian of a point `p` rigidly attached to link `link`.
pub(crate) fn jacobian_of_point(
    pose: &ArmPose,
    link: usize,
    p: Vector2<f64>,
    jac: &mut Matrix2xX<f64>,
) {
    for j in 0..pose.dof() {
        if j <= link {
            let r = p - pose.points[j];
            jac[(0, j)] = -r.y;
            jac[(1, j)] = r.x;
        } else {
            jac[(0, j)] = 0.0;
            jac[(1, j)] = 0.0;
        }
    }
}

/// One integration step: q ← q + q̇·dt, then, when `limits` is given, each joint clamped
/// into its URDF position limits.
///
/// Pass the limits exactly when the pipeline's position-limit stage is on: that stage
/// already keeps every step inside the limits less a margin, so the clamp only removes
/// rounding and can never bend a step; with the stage off (the study's presets) q runs
/// free, as the study's driver lets it.
///
/// # Examples
/// ```
/// use arm8r::{integrate, ArmModel};
/// let arm = ArmModel::uniform(2, 1.0, 1.5).unwrap(); // limits ±π
/// let mut q = [3.0, 0.0];
/// integrate(&mut q, &[1.0, 0.5], 0.5, Some(&arm.limits));
/// assert_eq!(q, [std::f64::consts::PI, 0.25]);
/// let mut q = [3.0, 0.0];
/// integrate(&mut q, &[1.0, 0.5], 0.5, None);
/// assert_eq!(q, [3.5, 0.25]);
/// ```
pub fn integrate(q: &mut [f64], qdot: &[f64], dt: f64, limits: Option<&[JointLimits]>) {
    match limits {
        Some(limits) => {
            for ((q, v), lim) in q.iter_mut().zip(qdot).zip(limits) {
                *q = (*q + v * dt).clamp(lim.lower, lim.upper);
            }
        }
        None => {
            for (q, v) in q.iter_mut().zip(qdot) {
                *q += v * dt;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn arm(lengths: Vec<f64>) -> ArmModel {
        let n = lengths.len();
        ArmModel::new(lengths, vec![Default::default(); n]).unwrap()
    }

    fn numeric_jacobian(arm: &ArmModel, q: &[f64], link: usize, s: f64) -> Matrix2xX<f64> {
        let h = 1e-6;
        let n = q.len();
        let mut out = Matrix2xX::zeros(n);
        let mut pose = ArmPose::new(n);
        for j in 0..n {
            let mut qp = q.to_vec();
            qp[j] += h;
            forward_kinematics(arm, &qp, &mut pose);
            let plus = pose.point_on_link(link, s);
            qp[j] -= 2.0 * h;
            forward_kinematics(arm, &qp, &mut pose);
            let minus = pose.point_on_link(link, s);
            out.set_column(j, &((plus - minus) / (2.0 * h)));
        }
        out
    }

    #[test]
    fn study_start_pose_matches_hand_computation() {
        // q0 = [90 90 -90 90 -90 90 -90 0]°: up, left, up, left, up, left, up, up.
        let a = arm(vec![1.0; 8]);
        let q: Vec<f64> = [90., 90., -90., 90., -90., 90., -90., 0.]
            .iter()
            .map(|d: &f64| d.to_radians())
            .collect();
        let mut pose = ArmPose::new(8);
        forward_kinematics(&a, &q, &mut pose);
        assert!((pose.tool() - Vector2::new(-3.0, 5.0)).norm() < 1e-12);
        assert!((pose.points[2] - Vector2::new(-1.0, 1.0)).norm() < 1e-12);
    }

    proptest! {
        #[test]
        fn jacobian_matches_central_differences(
            lengths in prop::collection::vec(0.2f64..2.0, 2..10),
            seed in prop::collection::vec(-3.2f64..3.2, 10),
            link_frac in 0.0f64..1.0,
            s_frac in 0.0f64..1.0,
        ) {
            let a = arm(lengths.clone());
            let n = lengths.len();
            let q = &seed[..n];
            let link = ((link_frac * n as f64) as usize).min(n - 1);
            let s = s_frac * lengths[link];
            let mut pose = ArmPose::new(n);
            forward_kinematics(&a, q, &mut pose);
            let mut j = Matrix2xX::zeros(n);
            point_jacobian(&pose, link, s, &mut j);
            let num = numeric_jacobian(&a, q, link, s);
            prop_assert!((j - num).amax() < 1e-6);
        }

        #[test]
        fn a_step_is_forward_kinematics_of_the_moved_joints(
            q in prop::collection::vec(-3.2f64..3.2, 6),
            qdot in prop::collection::vec(-2.0f64..2.0, 6),
            dt in 0.001f64..1.0,
        ) {
            let a = arm(vec![0.5, 1.0, 0.7, 1.3, 0.9, 1.1]);
            let (mut now, mut stepped, mut direct) = (ArmPose::new(6), ArmPose::new(6), ArmPose::new(6));
            forward_kinematics(&a, &q, &mut now);
            forward_kinematics_step(&now, &qdot, dt, &mut stepped);
            let moved: Vec<f64> = q.iter().zip(&qdot).map(|(q, v)| q + v * dt).collect();
            forward_kinematics(&a, &moved, &mut direct);
            for (p, r) in stepped.points.iter().zip(&direct.points) {
                prop_assert!((p - r).norm() < 1e-12, "{p} vs {r}");
            }
            for (x, y) in stepped.angles.iter().zip(&direct.angles) {
                prop_assert!((x - y).abs() < 1e-12);
            }
        }

        #[test]
        fn tool_jacobian_is_last_link_end(q in prop::collection::vec(-3.2f64..3.2, 5)) {
            let a = arm(vec![0.5, 1.0, 0.7, 1.3, 0.9]);
            let mut pose = ArmPose::new(5);
            forward_kinematics(&a, &q, &mut pose);
            let mut j1 = Matrix2xX::zeros(5);
            let mut j2 = Matrix2xX::zeros(5);
            tool_jacobian(&pose, &mut j1);
            point_jacobian(&pose, 4, 0.9, &mut j2);
            prop_assert!((j1 - j2).amax() < 1e-12);
        }
    }
}
