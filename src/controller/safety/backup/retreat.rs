//! The backups tried: braking every joint at its full rate, then a rest-to-rest move to a
//! retreat pose (away from the obstacles, or pushed along the clearance gradient).

use nalgebra::Vector2;

use super::clearance::closest_between;
use super::{Gatekeeper, FOLD, PUSH_STEP, TOLERANCE};
use crate::arm::ArmModel;
use crate::controller::stages::Limits;
use crate::geometry::Obstacle;
use crate::kinematics::forward_kinematics;

impl Gatekeeper {
    /// The trial := every joint braking at its full rate from `first` until all rest;
    /// false if that takes more than `cap` steps.
    pub(super) fn brake(&mut self, first: &[f64], limits: &Limits, dt: f64, cap: usize) -> bool {
        let n = self.n;
        // Under a committed backup that expires, a new one need only stay clear as long.
        self.trial.expires_at = if self.has_committed {
            self.committed.expires_at
        } else {
            None
        };
        self.rate.copy_from_slice(first);
        let mut k = 0;
        while self.rate.iter().any(|v| *v != 0.0) {
            if k >= cap {
                return false;
            }
            for i in 0..n {
                let dv = limits.dv(i, dt);
                self.rate[i] -= self.rate[i].clamp(-dv, dv);
                self.trial.rates[k * n + i] = self.rate[i];
            }
            k += 1;
        }
        self.trial.len = k;
        self.braking = k;
        self.profiled = false;
        true
    }

    /// A retreat pointing away from where the obstacles' predicted paths pass the base
    /// closest (the mean of those directions): the first half of the arm straight and the
    /// rest folded back on itself (`half`), or the whole arm folded. False without a
    /// direction.
    pub(super) fn away_target(&mut self, obstacles: &[Obstacle], half: bool) -> bool {
        let mut sum = Vector2::zeros();
        for o in obstacles {
            let v2 = o.velocity.norm_squared();
            let c = o.center + o.velocity * self.age;
            let t = if v2 > 0.0 {
                (-c.dot(&o.velocity) / v2).max(0.0)
            } else {
                0.0
            };
            let near = c + o.velocity * t;
            let d = near.norm();
            if d > 1e-9 {
                // Nearer paths count more.
                sum += near / (d * d.max(0.1));
            }
        }
        if sum.norm() < 1e-12 {
            return false;
        }
        let away = (-sum.y).atan2(-sum.x);
        // The turn of the base nearest to where it is.
        let base = self.stop[0];
        let turn = (away - base + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        self.target[0] = base + turn;
        let straight = if half { self.n / 2 } else { 1 };
        for j in 1..self.n {
            self.target[j] = if j < straight {
                0.0
            } else if (j - straight) % 2 == 0 {
                FOLD
            } else {
                -FOLD
            };
        }
        true
    }

    /// A retreat target `distance` rad (in joint space) from the braking's stop pose,
    /// following the gradient of the clearance of the link nearest any predicted path (the
    /// nearest pair taken again every [`PUSH_STEP`]); false if there is no gradient.
    pub(super) fn push_target(
        &mut self,
        arm: &ArmModel,
        obstacles: &[Obstacle],
        distance: f64,
    ) -> bool {
        self.target.copy_from_slice(&self.stop);
        let mut left = distance;
        while left > 1e-9 {
            let step = left.min(PUSH_STEP);
            if !self.push_once(arm, obstacles, step) {
                return left < distance;
            }
            left -= step;
        }
        true
    }

    /// Moves `self.target` by `step` rad along the gradient of its nearest pair's
    /// clearance to a predicted path.
    fn push_once(&mut self, arm: &ArmModel, obstacles: &[Obstacle], step: f64) -> bool {
        forward_kinematics(arm, &self.target, &mut self.pose);
        let reach = arm.reach();
        // (clearance, obstacle, link, the link's point, the path's point)
        type Nearest = (f64, usize, usize, Vector2<f64>, Vector2<f64>);
        let mut best: Option<Nearest> = None;
        for (k, o) in obstacles.iter().enumerate() {
            let (from, to) = self.path(o, 0.0, reach);
            for link in 0..self.n {
                let (a, b) = self.pose.link(link);
                let (p, c) = closest_between(a, b, from, to);
                let d = (p - c).norm() - o.radius;
                if best.is_none_or(|(bd, ..)| d < bd) {
                    best = Some((d, k, link, p, c));
                }
            }
        }
        let Some((_, k, link, p, c)) = best else {
            return false;
        };
        let away = p - c;
        let normal = if away.norm() > 1e-9 {
            away / away.norm()
        } else {
            // The path crosses the link: off the path, to the side of the link's inner end.
            let o = obstacles[k].velocity;
            let side = Vector2::new(-o.y, o.x);
            if side.norm() < 1e-12 {
                return false;
            }
            let inner = self.pose.points[link] - c;
            let sign = if side.dot(&inner) >= 0.0 { 1.0 } else { -1.0 };
            side / side.norm() * sign
        };
        let mut norm2 = 0.0;
        for j in 0..self.n {
            let g = if j <= link {
                let r = p - self.pose.points[j];
                // ∂p/∂q_j = ẑ × (p − p_j), along the normal.
                normal.x * -r.y + normal.y * r.x
            } else {
                0.0
            };
            self.rate[j] = g;
            norm2 += g * g;
        }
        if norm2 < 1e-18 {
            return false;
        }
        let scale = step / norm2.sqrt();
        for j in 0..self.n {
            self.target[j] += scale * self.rate[j];
        }
        true
    }

    /// Appends to the trial's `braking` steps a rest-to-rest move from where they stop to
    /// `self.target` (clamped into the position limits), on the profile of
    /// `rest_to_rest`: φ_j = (2/K)·sin²(π(j + ½)/K), in the fewest steps that keep the
    /// velocity, acceleration and link-speed limits; false if it does not fit in `cap`,
    /// or if the target cannot rest clear when the move ends (the cheapest test first:
    /// most retreats fail it, and then the move is not written).
    pub(super) fn append_move(
        &mut self,
        arm: &ArmModel,
        obstacles: &[Obstacle],
        limits: &Limits,
        dt: f64,
        braking: usize,
        cap: usize,
    ) -> bool {
        let n = self.n;
        let mut k: f64 = 2.0;
        for i in 0..n {
            if let Some(p) = &limits.position {
                self.target[i] = self.target[i].clamp(p[i].0, p[i].1);
            }
            let d = (self.target[i] - self.stop[i]).abs();
            if let Some(v) = &limits.velocity {
                k = k.max(2.0 * d / (v[i] * dt) * (1.0 + 1e-6));
            }
            let a = limits.dv(i, dt) / dt;
            if a.is_finite() {
                k = k.max((2.0 * std::f64::consts::PI * d / (a * dt * dt) * (1.0 + 1e-6)).sqrt());
            }
        }
        // Step j moves the joints by d·φ_j from stop + d·Φ_j (Φ_j = Σ_{l<j} φ_l), so its
        // fastest point moves at φ_j/dt · S(Φ_j), S the point speed per unit of profile
        // rate along the path, and φ_j ≤ 2/K: K ≥ 2·max S/(dt·limit) keeps the limit.
        if let Some(limit) = limits.link_speed {
            let most = self.path_speed_bound(arm);
            k = k.max(2.0 * most / (limit * dt) * (1.0 + 1e-6));
        }
        let k = k.ceil() as usize;
        if braking + k > cap {
            return false;
        }
        // `certify` judges the pose the integrated steps end in, within 10⁻¹⁰ m of the
        // target here: a target 10⁻⁶ m inside the rest test's tolerance fails it too.
        let t = (braking + k + 1) as f64 * dt;
        if !self.rests_clear(arm, true, obstacles, t, self.until(dt), TOLERANCE - 1e-6) {
            return false;
        }
        for i in 0..n {
            self.offset[i] = self.target[i] - self.stop[i];
        }
        // Its rows are written as `certify` reaches them (`write_rows`).
        self.move_profile = self.profiles.index(k);
        self.move_written = braking;
        self.trial.len = braking + k;
        self.profiled = true;
        true
    }

    /// Writes the trial's rows up to `rows` (of a move appended by `append_move`:
    /// row braking + j is offset·φ_j/dt); nothing if the trial is not such a move.
    pub(super) fn write_rows(&mut self, rows: usize, dt: f64) {
        if !self.profiled {
            return;
        }
        let n = self.n;
        let rows = rows.min(self.trial.len);
        let phi = self
            .profiles
            .profile(self.move_profile, rows.saturating_sub(self.braking));
        for row in self.move_written..rows {
            let p = phi[row - self.braking];
            for i in 0..n {
                self.trial.rates[row * n + i] = self.offset[i] * p / dt;
            }
        }
        self.move_written = self.move_written.max(rows);
    }

    /// An upper bound on S(Φ) = `max_point_speed`(pose(stop + d·Φ), d) over Φ ∈ [0, 1],
    /// d = target − stop: the fastest point's speed per unit of profile rate anywhere on
    /// the straight joint-space path of the move ([`PathSpeed::bound`](super::path_speed::PathSpeed::bound)).
    fn path_speed_bound(&mut self, arm: &ArmModel) -> f64 {
        for i in 0..self.n {
            self.rate[i] = self.target[i] - self.stop[i];
        }
        self.path_speed
            .bound(&arm.link_lengths, &self.stop, &self.rate)
    }
}

/// The profiles φ_j = (2/K)·sin²(π(j + ½)/K) of the last few move lengths K: the same
/// retreats are tried tick after tick, and their K changes seldom (a sine a step of every
/// move otherwise). A profile is computed only as far as it is read: most moves tried fail
/// early, and K often changes by one from one tick to the next.
#[derive(Debug, Clone)]
pub(super) struct Profiles {
    /// (K, φ_0..φ_{m−1}) per slot, the first m ≤ K values computed, K = 0 for an empty
    /// one; each buffer holds [`MAX_BACKUP_STEPS`](super::MAX_BACKUP_STEPS) values,
    /// allocated once.
    slots: Vec<(usize, Vec<f64>)>,
    /// The slot written next when K is not cached (the oldest).
    next: usize,
}

impl Profiles {
    /// As many slots as retreats a backup search tries.
    pub(super) fn new(slots: usize) -> Self {
        Self {
            slots: (0..slots)
                .map(|_| (0, Vec::with_capacity(super::MAX_BACKUP_STEPS)))
                .collect(),
            next: 0,
        }
    }

    /// φ_0..φ_{K−1} for `k` ≤ [`MAX_BACKUP_STEPS`](super::MAX_BACKUP_STEPS).
    #[cfg(test)]
    pub(super) fn get(&mut self, k: usize) -> &[f64] {
        let at = self.index(k);
        self.profile(at, k)
    }

    /// The first `m` values (at most K) of the profile of slot `at`, computed where they
    /// are not yet (valid until `index` fills that slot again).
    pub(super) fn profile(&mut self, at: usize, m: usize) -> &[f64] {
        let (k, phi) = &mut self.slots[at];
        let k = *k;
        let m = m.min(k);
        if phi.len() < m {
            phi.extend((phi.len()..m).map(|j| {
                let s = (std::f64::consts::PI * (j as f64 + 0.5) / k as f64).sin();
                2.0 / k as f64 * s * s
            }));
        }
        &phi[..m]
    }

    /// The slot that holds the profile of `k` ≤ [`MAX_BACKUP_STEPS`](super::MAX_BACKUP_STEPS),
    /// claimed (nothing computed yet) if no slot holds it.
    pub(super) fn index(&mut self, k: usize) -> usize {
        match self.slots.iter().position(|(len, _)| *len == k) {
            Some(at) => at,
            None => {
                let at = self.next;
                self.next = (self.next + 1) % self.slots.len();
                let (len, phi) = &mut self.slots[at];
                phi.clear();
                *len = k;
                at
            }
        }
    }
}
