//! The link-speed bound of a straight joint-space move, with its poses composed rather
//! than computed: along q(Φ) = stop + d·Φ link l turns at c_l = Σ_{i≤l} d_i per unit of Φ,
//! so its direction at Φ + h is its direction at Φ turned by e^{i·c_l·h}. The samples of
//! the refinement are dyadic (Φ = m/4, then midpoints), so every sample one level deeper
//! turns by the same increment: one `sin_cos` per link and level instead of one per link
//! and sample. Between samples the bound is second order (each link end's velocity, its
//! derivative and a bound on its second derivative), so few samples reach the 1 %.

use nalgebra::Vector2;

use super::PATH_SAMPLES;

/// Buffers of [`PathSpeed::bound`], allocated once.
#[derive(Debug, Clone)]
pub(super) struct PathSpeed {
    n: usize,
    /// c_l·L_l: link l's speed per unit of profile rate, per unit of its direction.
    weights: Vec<f64>,
    /// c_l of the move.
    turns: Vec<f64>,
    /// Σ_{l≤k} |c_l|³·L_l: a bound on |V_k''|, V_k the velocity of link k's end.
    curvature: Vec<f64>,
    /// The link directions of each sample, in the order the samples were taken.
    dirs: Vec<Vector2<f64>>,
    /// V_k and V_k' of each sample, in the same order.
    ends: Vec<(Vector2<f64>, Vector2<f64>)>,
    /// Per level ℓ, e^{i·c_l·2^{-(3+ℓ)}}: the turn from an interval's start to its
    /// midpoint; after the levels, e^{i·c_l/4}, from one quarter to the next.
    halves: Vec<Vector2<f64>>,
}

/// z·w as complex numbers.
fn turn(z: Vector2<f64>, w: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(z.x * w.x - z.y * w.y, z.x * w.y + z.y * w.x)
}

fn unit(angle: f64) -> Vector2<f64> {
    let (sin, cos) = angle.sin_cos();
    Vector2::new(cos, sin)
}

impl PathSpeed {
    pub(super) fn new(n: usize) -> Self {
        Self {
            n,
            weights: vec![0.0; n],
            turns: vec![0.0; n],
            curvature: vec![0.0; n],
            dirs: vec![Vector2::zeros(); PATH_SAMPLES * n],
            ends: vec![(Vector2::zeros(), Vector2::zeros()); PATH_SAMPLES * n],
            halves: vec![Vector2::zeros(); (PATH_SAMPLES + 1) * n],
        }
    }

    /// The fastest link end's speed per unit of profile rate at the sample in `slot`, its
    /// link ends' velocities and their derivatives kept for [`side`](Self::side): the end
    /// of link k moves at V_k = ẑ × Σ_{l≤k} c_l·L_l·u_l (the sum of ẑ×(p_{k+1} − p_i)·d_i
    /// over the joints i ≤ k, regrouped by link; the ẑ× is left out, it keeps norms), and
    /// a point inside a link no faster than its ends.
    fn speed(&mut self, slot: usize) -> f64 {
        let n = self.n;
        let dirs = &self.dirs[slot * n..(slot + 1) * n];
        let ends = &mut self.ends[slot * n..(slot + 1) * n];
        let (mut v, mut dv) = (Vector2::zeros(), Vector2::zeros());
        let mut worst: f64 = 0.0;
        for l in 0..n {
            let (u, w) = (dirs[l], self.weights[l]);
            v += u * w;
            // d(u_l)/dΦ = c_l·ẑ×u_l.
            dv += Vector2::new(-u.y, u.x) * (w * self.turns[l]);
            ends[l] = (v, dv);
            worst = worst.max(v.norm_squared());
        }
        worst.sqrt()
    }

    /// A bound on S over the half of an interval of length `h` next to the sample in
    /// `slot`, towards `sign` (+1 forward, −1 back): for t ≤ h/2,
    /// |V_k(Φ + sign·t)| ≤ |V_k + sign·t·V_k'| + ½·M_k·t², and the norm of an affine
    /// function of t is largest at an end.
    fn side(&self, slot: usize, h: f64, sign: f64) -> f64 {
        let n = self.n;
        let t = 0.5 * h;
        let mut worst: f64 = 0.0;
        for (k, (v, dv)) in self.ends[slot * n..(slot + 1) * n].iter().enumerate() {
            let far = (v + dv * (sign * t)).norm_squared();
            let most = v.norm_squared().max(far).sqrt() + 0.5 * self.curvature[k] * t * t;
            worst = worst.max(most);
        }
        worst
    }

    /// An upper bound on S(Φ), the fastest point's speed per unit of profile rate, over
    /// Φ ∈ [0, 1] on the straight joint-space path from `stop` by `d` of an arm with links
    /// `lengths`. Between samples a and b it is at most the smaller of two bounds: S is
    /// Lipschitz in Φ with constant C = Σ_l c_l²·L_l (link l's term c_l·L_l·u_l turns at
    /// c_l), so (S_a + S_b)/2 + C·(b − a)/2; and each half of the interval bounded from
    /// its own end to second order ([`side`](Self::side)). The interval with the largest
    /// bound is halved until its bound is within 1 % of the largest sample (at most
    /// [`PATH_SAMPLES`] samples).
    pub(super) fn bound(&mut self, lengths: &[f64], stop: &[f64], d: &[f64]) -> f64 {
        let n = self.n;
        let (mut c, mut angle, mut lipschitz, mut curvature) = (0.0, 0.0, 0.0, 0.0);
        for l in 0..n {
            c += d[l];
            angle += stop[l];
            self.turns[l] = c;
            self.weights[l] = c * lengths[l];
            lipschitz += c * c * lengths[l];
            curvature += (c * c * c).abs() * lengths[l];
            self.curvature[l] = curvature;
            self.dirs[l] = unit(angle);
            self.halves[PATH_SAMPLES * n + l] = unit(0.25 * c);
        }
        for m in 1..=4 {
            for l in 0..n {
                let from = self.dirs[(m - 1) * n + l];
                self.dirs[m * n + l] = turn(from, self.halves[PATH_SAMPLES * n + l]);
            }
        }
        // (Φ, S, slot) sorted by Φ, the bound of each interval between neighbours, the
        // largest S, and which levels' turns are computed.
        let bound = |me: &Self, (a, sa, i): (f64, f64, usize), (b, sb, j): (f64, f64, usize)| {
            let h = b - a;
            let first = 0.5 * (sa + sb) + 0.5 * lipschitz * h;
            first.min(me.side(i, h, 1.0).max(me.side(j, h, -1.0)))
        };
        let mut samples = [(0.0f64, 0.0f64, 0usize); PATH_SAMPLES];
        let mut bounds = [0.0f64; PATH_SAMPLES];
        let mut ready = [false; PATH_SAMPLES];
        let mut top = 0.0f64;
        let mut len = 0;
        for m in 0..=4 {
            samples[len] = (m as f64 / 4.0, self.speed(m), m);
            top = top.max(samples[len].1);
            len += 1;
        }
        for w in 0..len - 1 {
            bounds[w] = bound(self, samples[w], samples[w + 1]);
        }
        loop {
            let (mut worst, mut at) = (top, usize::MAX);
            for (w, b) in bounds[..len - 1].iter().enumerate() {
                if *b > worst {
                    (worst, at) = (*b, w);
                }
            }
            if at == usize::MAX || worst <= top * 1.01 || len == PATH_SAMPLES {
                // Rounding of the samples' arithmetic (relative 1e-15, the composed turns
                // included: at most PATH_SAMPLES products deep) is within the 1e-9.
                return worst * (1.0 + 1e-9);
            }
            let (a, _, from) = samples[at];
            let half = 0.5 * (samples[at + 1].0 - a);
            // half = 2^{-(3+ℓ)} exactly: the samples are dyadic.
            let level = ((0.125 / half) as u64).trailing_zeros() as usize;
            if !ready[level] {
                for l in 0..n {
                    self.halves[level * n + l] = unit(self.turns[l] * half);
                }
                ready[level] = true;
            }
            for l in 0..n {
                let z = self.dirs[from * n + l];
                self.dirs[len * n + l] = turn(z, self.halves[level * n + l]);
            }
            let mid = (a + half, self.speed(len), len);
            samples.copy_within(at + 1..len, at + 2);
            samples[at + 1] = mid;
            top = top.max(mid.1);
            bounds.copy_within(at + 1..len - 1, at + 2);
            bounds[at] = bound(self, samples[at], samples[at + 1]);
            bounds[at + 1] = bound(self, samples[at + 1], samples[at + 2]);
            len += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::arm::{ArmModel, JointLimits};
    use crate::controller::motion::max_point_speed;
    use crate::kinematics::{forward_kinematics, ArmPose};

    /// The arm of `links` (length, stop angle, offset each) and its move: stop, d.
    fn straight_path(links: &[(f64, f64, f64)]) -> (ArmModel, Vec<f64>, Vec<f64>) {
        let arm = ArmModel::new(
            links.iter().map(|l| l.0).collect(),
            vec![JointLimits::default(); links.len()],
        )
        .unwrap();
        let stop = links.iter().map(|l| l.1).collect();
        let d = links.iter().map(|l| l.2).collect();
        (arm, stop, d)
    }

    /// S(Φ) the slow way: forward kinematics of stop + d·Φ, the fastest point moving at d.
    fn speed_at(arm: &ArmModel, stop: &[f64], d: &[f64], phi: f64, pose: &mut ArmPose) -> f64 {
        let q: Vec<f64> = stop.iter().zip(d).map(|(s, d)| s + d * phi).collect();
        forward_kinematics(arm, &q, pose);
        max_point_speed(pose, d)
    }

    proptest! {
        /// The bound is never below the fastest point's speed found the slow way (forward
        /// kinematics of 2,001 poses along the path), and, where the refinement reached
        /// its 1 %, not far above it.
        #[test]
        fn the_bound_holds_the_densely_sampled_speed(
            links in proptest::collection::vec((0.1f64..1.5, -3.0f64..3.0, -4.0f64..4.0), 2..12),
        ) {
            let (arm, stop, d) = straight_path(&links);
            let n = d.len();
            let bound = PathSpeed::new(n).bound(&arm.link_lengths, &stop, &d);
            let mut pose = ArmPose::new(n);
            let most = (0..=2000)
                .map(|m| speed_at(&arm, &stop, &d, m as f64 / 2000.0, &mut pose))
                .fold(0.0f64, f64::max);
            prop_assert!(most <= bound, "sampled {most} above the bound {bound}");
            // Between dense samples S can peak above them by at most C·h/2 (h = 1/2000).
            let lipschitz: f64 = (0..n)
                .map(|l| d[..=l].iter().sum::<f64>().powi(2) * arm.link_lengths[l])
                .sum();
            prop_assert!(bound <= most * 1.01 * (1.0 + 1e-9) + lipschitz / 4000.0
                || bound <= most + lipschitz / 8.0,
                "bound {bound} far above the sampled {most}");
        }
    }

    proptest! {
        /// One side's second-order bound holds the speed (forward kinematics) at every
        /// point of its half interval, long halves included, where the Taylor term is what
        /// keeps it above.
        #[test]
        fn one_side_holds_its_half_interval(
            links in proptest::collection::vec((0.1f64..1.5, -3.0f64..3.0, -4.0f64..4.0), 2..10),
            h in 0.05f64..2.0,
            sign in prop::sample::select(vec![1.0, -1.0]),
        ) {
            let (arm, stop, d) = straight_path(&links);
            let n = d.len();
            let mut path = PathSpeed::new(n);
            // The first sample (Φ = 0) is taken by `bound`; its side is judged here.
            path.bound(&arm.link_lengths, &stop, &d);
            let side = path.side(0, h, sign);
            let mut pose = ArmPose::new(n);
            for m in 0..=200 {
                let phi = sign * 0.5 * h * m as f64 / 200.0;
                let speed = speed_at(&arm, &stop, &d, phi, &mut pose);
                prop_assert!(speed <= side * (1.0 + 1e-12), "at {phi}: {speed} > {side}");
            }
        }
    }
}
