//! Pictures of simulated runs: a static SVG of selected poses and an animated GIF.
//!
//! Both are written by hand (SVG text, a small software rasteriser for the GIF frames) so
//! the crate needs no plotting dependency. Everything here tolerates the numbers a diverging
//! controller produces: huge joint values still give poses inside the reach, and steps whose
//! pose is not finite (NaN/∞ joint values) are left out of the picture.

#[cfg(feature = "cli")]
mod gif;
mod svg;

use nalgebra::Vector2;

use crate::arm::ArmModel;
use crate::error::Error;
use crate::geometry::Obstacle;
use crate::kinematics::{forward_kinematics, ArmPose};

#[cfg(feature = "cli")]
pub use self::gif::write_gif;
pub use self::svg::{svg_string, write_svg};

/// Everything needed to draw one run.
///
/// # Examples
/// ```
/// use arm8r::{ArmModel, Obstacle, RunPicture};
/// let arm = ArmModel::uniform(2, 1.0, 1.0).unwrap();
/// let trajectory = vec![vec![0.0, 0.0], vec![0.3, 0.4], vec![0.6, 0.8]];
/// let obstacles = [Obstacle::point(1.0, 1.2, 0.3)];
/// let pic = RunPicture { arm: &arm, trajectory: &trajectory, goal: nalgebra::Vector2::new(1.0, 1.5),
///                        obstacles: &obstacles, title: "a short run".into() };
/// assert!(arm8r::svg_string(&pic, 3).contains("a short run"));
/// ```
#[derive(Debug, Clone)]
pub struct RunPicture<'a> {
    /// The arm that ran.
    pub arm: &'a ArmModel,
    /// Joint positions per step (q_0 .. q_final) [rad], each of length `arm.dof()`.
    pub trajectory: &'a [Vec<f64>],
    /// The end-effector goal [m].
    pub goal: Vector2<f64>,
    /// The obstacles (drawn at their given centres).
    pub obstacles: &'a [Obstacle],
    /// Title drawn above the picture, e.g. "tprr: converged in 145 steps".
    pub title: String,
}

/// Coordinates beyond this magnitude [m] are treated like non-finite ones: not drawn and
/// kept out of the view, so the output always holds small finite numbers.
const MAX_COORD: f64 = 1e6;

fn sane(p: &Vector2<f64>) -> bool {
    p.iter().all(|v| v.is_finite() && v.abs() <= MAX_COORD)
}

fn sane_obstacle(o: &Obstacle) -> bool {
    sane(&o.center) && (o.radius + o.influence).is_finite() && o.radius + o.influence <= MAX_COORD
}

impl RunPicture<'_> {
    /// Checks what the writers need: at least one step, every step of the arm's length.
    pub(crate) fn validate(&self) -> Result<(), Error> {
        if self.trajectory.is_empty() {
            return Err(Error::input(
                "trajectory",
                "is empty: there is nothing to draw",
            ));
        }
        let n = self.arm.dof();
        if let Some((i, q)) = self
            .trajectory
            .iter()
            .enumerate()
            .find(|(_, q)| q.len() != n)
        {
            return Err(Error::input(
                "trajectory",
                format!(
                    "step {i} has {} joint positions, the arm has {n} joints",
                    q.len()
                ),
            ));
        }
        Ok(())
    }

    /// Fills `pose` with step `step`; false if that step cannot be drawn (wrong length or a
    /// non-finite pose).
    pub(crate) fn pose_at(&self, step: usize, pose: &mut ArmPose) -> bool {
        let q = &self.trajectory[step];
        if q.len() != self.arm.dof() {
            return false;
        }
        forward_kinematics(self.arm, q, pose);
        pose.points.iter().all(sane)
    }

    /// Tool position of every step (`None` where the step cannot be drawn).
    pub(crate) fn tool_path(&self) -> Vec<Option<Vector2<f64>>> {
        let mut pose = ArmPose::new(self.arm.dof());
        (0..self.trajectory.len())
            .map(|i| self.pose_at(i, &mut pose).then(|| pose.tool()))
            .collect()
    }

    /// The world rectangle to show: every drawable arm point over the run, the base, the
    /// goal and the obstacles' influence circles, plus a margin.
    pub(crate) fn bounds(&self) -> Bounds {
        let mut b = Bounds::around(Vector2::zeros());
        let mut pose = ArmPose::new(self.arm.dof());
        for i in 0..self.trajectory.len() {
            if self.pose_at(i, &mut pose) {
                pose.points.iter().for_each(|p| b.add(*p, 0.0));
            }
        }
        if sane(&self.goal) {
            b.add(self.goal, 0.0);
        }
        for o in self.obstacles.iter().filter(|o| sane_obstacle(o)) {
            b.add(o.center, o.radius.max(0.0) + o.influence.max(0.0));
        }
        let extent = b.width().max(b.height()).max(0.5);
        let margin = 0.06 * extent;
        b.min -= Vector2::repeat(margin);
        b.max += Vector2::repeat(margin);
        b
    }
}

/// An axis-aligned world rectangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bounds {
    pub min: Vector2<f64>,
    pub max: Vector2<f64>,
}

impl Bounds {
    fn around(p: Vector2<f64>) -> Self {
        Self { min: p, max: p }
    }

    fn add(&mut self, p: Vector2<f64>, r: f64) {
        let r = Vector2::repeat(r);
        self.min = self.min.inf(&(p - r));
        self.max = self.max.sup(&(p + r));
    }

    pub fn width(&self) -> f64 {
        self.max.x - self.min.x
    }

    pub fn height(&self) -> f64 {
        self.max.y - self.min.y
    }

    #[cfg(feature = "cli")] // only the GIF frames use it
    pub fn center(&self) -> Vector2<f64> {
        0.5 * (self.min + self.max)
    }
}

/// `count` step indices evenly spread over `len` steps, first and last always included
/// (at least 2 when there are 2 steps, at most `len`), strictly increasing.
pub(crate) fn even_steps(len: usize, count: usize) -> Vec<usize> {
    match len {
        0 => Vec::new(),
        1 => vec![0],
        _ => {
            let count = count.clamp(2, len);
            let last = (len - 1) as f64;
            (0..count)
                .map(|k| (k as f64 * last / (count - 1) as f64).round() as usize)
                .collect()
        }
    }
}

/// Error of creating or writing an output file.
fn file_error(
    path: &std::path::Path,
    e: impl Into<Box<dyn std::error::Error + Send + Sync>>,
) -> Error {
    Error::file(path.display().to_string(), e)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The study's 8-joint unit arm moving linearly in joint space from q0 to a pose near
    /// the goal (3, 1), with a point obstacle at (0.9, 1.8).
    pub(crate) fn demo_run(steps: usize) -> (ArmModel, Vec<Vec<f64>>, Vec<Obstacle>) {
        let arm = ArmModel::uniform(8, 1.0, 1.5).unwrap();
        let q0: Vec<f64> = [90., 90., -90., 90., -90., 90., -90., 0.]
            .iter()
            .map(|d: &f64| d.to_radians())
            .collect();
        let q1: Vec<f64> = [60., -30., -40., -30., 20., -40., 10., 30.]
            .iter()
            .map(|d: &f64| d.to_radians())
            .collect();
        let traj = (0..steps)
            .map(|k| {
                let t = k as f64 / (steps - 1) as f64;
                q0.iter().zip(&q1).map(|(a, b)| a + t * (b - a)).collect()
            })
            .collect();
        (arm, traj, vec![Obstacle::point(0.9, 1.8, 0.3)])
    }

    pub(crate) fn picture<'a>(
        arm: &'a ArmModel,
        traj: &'a [Vec<f64>],
        obstacles: &'a [Obstacle],
    ) -> RunPicture<'a> {
        RunPicture {
            arm,
            trajectory: traj,
            goal: Vector2::new(3.0, 1.0),
            obstacles,
            title: "test <run> & friends".into(),
        }
    }

    #[test]
    fn even_steps_include_both_ends_and_are_distinct() {
        assert_eq!(even_steps(0, 5), Vec::<usize>::new());
        assert_eq!(even_steps(1, 5), vec![0]);
        assert_eq!(even_steps(10, 1), vec![0, 9]);
        assert_eq!(even_steps(5, 9), vec![0, 1, 2, 3, 4]);
        assert_eq!(even_steps(11, 3), vec![0, 5, 10]);
        for len in 2..60 {
            for count in 2..=len {
                let s = even_steps(len, count);
                assert_eq!(s.len(), count);
                assert_eq!((s[0], *s.last().unwrap()), (0, len - 1));
                assert!(s.windows(2).all(|w| w[0] < w[1]));
            }
        }
    }

    #[test]
    fn bounds_cover_the_run_goal_and_influence_circles() {
        let (arm, traj, obs) = demo_run(50);
        let pic = picture(&arm, &traj, &obs);
        let b = pic.bounds();
        let inside =
            |p: Vector2<f64>| p.x > b.min.x && p.x < b.max.x && p.y > b.min.y && p.y < b.max.y;
        assert!(inside(pic.goal));
        assert!(inside(Vector2::new(-3.0, 5.0))); // the start tool position
        assert!(inside(Vector2::new(0.9, 1.8 + 0.3)));
    }

    #[test]
    fn empty_or_ragged_trajectories_are_errors() {
        let (arm, mut traj, obs) = demo_run(5);
        let empty: Vec<Vec<f64>> = Vec::new();
        let err = picture(&arm, &empty, &obs).validate().unwrap_err();
        assert!(err.to_string().contains("empty"), "{err}");
        traj[3].pop();
        let err = picture(&arm, &traj, &obs).validate().unwrap_err();
        assert!(err.to_string().contains("step 3"), "{err}");
    }
}
