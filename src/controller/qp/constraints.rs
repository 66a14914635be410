//! The constraints of the QP: the bounds of q̇ and the velocity dampers.

use super::Qp;
use crate::controller::{ControlInput, Sensed};
use crate::geometry::link_clearance;

impl Qp {
    /// The box of q̇: the velocity limits and the position limits over dt, or the
    /// pipeline's bounds of this step if it gave any ([`Sensed::bounds`]: they lie inside
    /// the rest, so they are the box). True if those are narrower than the joint limits
    /// alone (the acceleration window, or braking room).
    pub(super) fn build_bounds(
        &mut self,
        q: &[f64],
        dt: f64,
        step: Option<(&[f64], &[f64])>,
    ) -> bool {
        let mut narrowed = false;
        for i in 0..self.lo.len() {
            let v = self.velocity[i];
            let (mut lo, mut hi) = (-v, v);
            if let Some(p) = &self.position {
                let (lower, upper) = p[i];
                lo = lo.max(((lower - q[i]) / dt).min(0.0));
                hi = hi.min(((upper - q[i]) / dt).max(0.0));
            }
            if let Some((step_lo, step_hi)) = step {
                narrowed |= step_lo[i] != lo || step_hi[i] != hi;
                (lo, hi) = (step_lo[i], step_hi[i]);
            }
            self.lo[i] = lo;
            self.hi[i] = hi;
        }
        narrowed
    }

    /// How many joints `qdot` holds at a bound of the box, and the share of the task
    /// velocity `xdot` that J1·q̇ keeps (its projection on `xdot`, in [0, 1]; 1 where no
    /// joint is at a bound or there is no task).
    pub(super) fn saturation(
        &self,
        j1: &nalgebra::Matrix2xX<f64>,
        xdot: nalgebra::Vector2<f64>,
        qdot: &[f64],
    ) -> (usize, f64) {
        let at_bound = |(v, (lo, hi)): (&f64, (&f64, &f64))| {
            let tol = 1e-9 * (1.0 + v.abs());
            (*v - lo).abs() <= tol || (hi - *v).abs() <= tol
        };
        let saturated = qdot
            .iter()
            .zip(self.lo.iter().zip(&self.hi))
            .filter(|x| at_bound(*x))
            .count();
        let norm2 = xdot.norm_squared();
        if saturated == 0 || norm2 == 0.0 {
            return (saturated, 1.0);
        }
        let kept = (0..qdot.len())
            .map(|c| (j1[(0, c)] * xdot.x + j1[(1, c)] * xdot.y) * qdot[c])
            .sum::<f64>()
            / norm2;
        (saturated, kept.clamp(0.0, 1.0))
    }

    /// The damper gain used at period `dt`: min(ξ, 1/(2·dt)).
    pub(super) fn gain(&self, dt: f64) -> f64 {
        self.config.damper_gain.min(0.5 / dt)
    }

    pub(super) fn build_dampers(&mut self, input: &ControlInput<'_>, sensed: &Sensed) {
        let n = self.lo.len();
        self.damper_a.clear();
        self.damper_b.clear();
        for (k, o) in input.obstacles.iter().enumerate() {
            // One damper per link in range (as NEO does), not only at the arm's closest
            // point: otherwise a second link may close in unconstrained while the first
            // holds the closest point.
            for link in 0..n {
                if link_clearance(&sensed.pose, link, o).0 <= o.influence {
                    self.push_damper(input, sensed, k, link);
                }
            }
        }
    }

    /// Appends the damper of `link` against obstacle `k` at the sensed pose.
    fn push_damper(&mut self, input: &ControlInput<'_>, sensed: &Sensed, k: usize, link: usize) {
        let n = self.lo.len();
        let o = &input.obstacles[k];
        let (clearance, sp) = link_clearance(&sensed.pose, link, o);
        let nh = sp.direction();
        // Without the joints the pipeline holds still, as J1 is.
        sensed.point_jacobian(link, sp.s, &mut self.j2);
        for c in 0..n {
            self.damper_a
                .push(-(nh.x * self.j2[(0, c)] + nh.y * self.j2[(1, c)]));
        }
        // The task slack δ does not enter a damper.
        self.damper_a.extend([0.0, 0.0]);
        let approach = o.velocity.dot(&nh).max(0.0);
        self.damper_b
            .push(self.gain(input.dt) * (clearance - self.config.safety_distance) - approach);
    }

    /// Whether `qdot` satisfies every inequality (exactly).
    pub(super) fn feasible(&self, qdot: &[f64]) -> bool {
        let in_box = qdot
            .iter()
            .zip(self.lo.iter().zip(&self.hi))
            .all(|(v, (lo, hi))| *v >= *lo && *v <= *hi);
        in_box
            && self
                .dampers()
                .all(|(row, rhs)| row.iter().zip(qdot).map(|(a, v)| a * v).sum::<f64>() <= rhs)
    }
}
