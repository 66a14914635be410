//! Certifying a backup: within the limits at every step, every step swept clear of every
//! predicted obstacle, the resting pose clear of every obstacle's remaining path.

use nalgebra::Vector2;

use super::{Gatekeeper, CHUNKS, ROOM, SLOT_BRAKING, SLOT_PLANNED, SLOT_RETREAT, TOLERANCE};
use crate::arm::ArmModel;
use crate::controller::motion::{max_point_speed, point_speed_bound};
use crate::controller::stages::Limits;
use crate::geometry::{segment_closest_point, Obstacle};
use crate::kinematics::forward_kinematics;
use crate::swept::SweptOptions;

impl Gatekeeper {
    /// Whether the step `first` from `q` followed by the trial is certified: within the
    /// limits at every step, every step sweeping clear of every predicted obstacle, the
    /// resting pose clear of every obstacle's remaining path. Sets the trial's end pose.
    /// `slot` names the kind of backup (where it last failed is checked first).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn certify(
        &mut self,
        arm: &ArmModel,
        q: &[f64],
        first: &[f64],
        obstacles: &[Obstacle],
        limits: &Limits,
        dt: f64,
        slot: usize,
    ) -> bool {
        let n = self.n;
        let len = self.trial.len;
        self.states[..n].copy_from_slice(q);
        // The same backups are tried tick after tick, and a failing one fails where it
        // did: first the single step where this kind of backup last failed, integrated
        // only that far (a step whose own check fails is not certified, whatever a
        // coarser group's bound would say: stricter than the halving only where the two
        // bounds disagree). Braking is integrated in full first: the retreats start from
        // where it stops (the trial's end) even when it fails.
        let group = len.div_ceil(CHUNKS).max(1);
        let hot_step = self.hot[slot]
            .checked_sub(self.tick)
            .filter(|h| (1..=len).contains(h));
        // A retreat's move was appended only where its target rests clear, so its own
        // resting test seldom fails: it is made last, and the states are integrated only
        // as far as the groups checked reach (most retreats tried fail early). The other
        // kinds make the cheapest test first: where they rest. A retreat shares braking's
        // states, integrated by braking's `certify` just before.
        let retreat = (SLOT_RETREAT..SLOT_PLANNED).contains(&slot);
        let mut integrated = if retreat { self.braked_states } else { 0 };
        if slot == SLOT_BRAKING {
            integrated = self.integrate(first, integrated, len + 1, dt);
        }
        if let Some(h) = hot_step {
            integrated = self.integrate(first, integrated, h + 1, dt);
            if !self.sweeps_clear(arm, h, h + 1, obstacles, dt) {
                self.hot[slot] = self.tick + h;
                return false;
            }
        }
        if !retreat && !self.rests_and_keeps_limits(arm, first, obstacles, limits, dt, integrated) {
            return false;
        }
        // The first step alone, exactly; then the trial in groups, the one that holds the
        // hot step first (for the groups the order changes only the cost).
        integrated = self.integrate(first, integrated, 1, dt);
        if !self.sweeps_clear(arm, 0, 1, obstacles, dt) {
            return false;
        }
        let hot = hot_step.map(|h| 1 + (h - 1) / group * group);
        if let Some(a) = hot {
            let b = (a + group).min(len + 1);
            integrated = self.integrate(first, integrated, b, dt);
            if !self.group_clear(arm, a, b, obstacles, dt, slot) {
                return false;
            }
        }
        let mut a = 1;
        while a <= len {
            let b = (a + group).min(len + 1);
            integrated = self.integrate(first, integrated, b, dt);
            if Some(a) != hot && !self.group_clear(arm, a, b, obstacles, dt, slot) {
                return false;
            }
            a = b;
        }
        !retreat || self.rests_and_keeps_limits(arm, first, obstacles, limits, dt, integrated)
    }

    /// Whether the trial, its states integrated to its end (from state `integrated` on),
    /// rests clear and keeps the limits.
    fn rests_and_keeps_limits(
        &mut self,
        arm: &ArmModel,
        first: &[f64],
        obstacles: &[Obstacle],
        limits: &Limits,
        dt: f64,
        integrated: usize,
    ) -> bool {
        let len = self.trial.len;
        self.integrate(first, integrated, len + 1, dt);
        let until = self.until(dt);
        self.rests_clear(
            arm,
            false,
            obstacles,
            (len + 1) as f64 * dt,
            until,
            TOLERANCE,
        ) && self.within_limits(arm, first, limits, dt)
    }

    /// Whether states a..b sweep clear: a group that is not is halved (the deviation
    /// from the straight step shrinks as the square of its length), down to single steps,
    /// which are exact. Where one is not clear, `slot`'s hot step is set to it.
    fn group_clear(
        &mut self,
        arm: &ArmModel,
        a: usize,
        b: usize,
        obstacles: &[Obstacle],
        dt: f64,
        slot: usize,
    ) -> bool {
        let mut stack = [(0usize, 0usize); 64];
        stack[0] = (a, b);
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (x, y) = stack[top];
            if self.sweeps_clear(arm, x, y, obstacles, dt) {
                continue;
            }
            if y - x == 1 || top + 2 > stack.len() {
                self.hot[slot] = self.tick + x;
                return false;
            }
            let mid = x + (y - x) / 2;
            stack[top] = (mid, y);
            stack[top + 1] = (x, mid);
            top += 2;
        }
        true
    }

    /// States `from + 1..=to` (state k + 1 after step k: `first`, then the trial's steps),
    /// each from the one before, states `0..=from` known; sets the trial's end once its
    /// last state is known. Returns up to which state all are known, `max(from, to)`.
    fn integrate(&mut self, first: &[f64], from: usize, to: usize, dt: f64) -> usize {
        let n = self.n;
        if to <= from {
            return from;
        }
        self.write_rows(to - 1, dt);
        if from == 0 {
            let (q, next) = self.states.split_at_mut(n);
            for ((x, at), v) in next[..n].iter_mut().zip(&*q).zip(first) {
                *x = at + v * dt;
            }
        }
        // State k + 1 from state k and trial row k − 1, for k from max(from, 1).
        let start = from.max(1);
        if to > start {
            let (done, next) = self.states.split_at_mut((start + 1) * n);
            let mut prev: &[f64] = &done[start * n..];
            let rows = self.trial.rates[(start - 1) * n..(to - 1) * n].chunks_exact(n);
            for (x, rates) in next[..(to - start) * n].chunks_exact_mut(n).zip(rows) {
                for ((x, at), v) in x.iter_mut().zip(prev).zip(rates) {
                    *x = at + v * dt;
                }
                prev = x;
            }
        }
        let len = self.trial.len;
        if to == len + 1 {
            let end = to * n;
            self.trial.end.copy_from_slice(&self.states[end..end + n]);
        }
        to
    }

    /// Velocity, acceleration (from `first` on, and to rest), position and link-speed
    /// limits of the trial (trial step k goes from state k + 1 to state k + 2).
    pub(super) fn within_limits(
        &mut self,
        arm: &ArmModel,
        first: &[f64],
        limits: &Limits,
        dt: f64,
    ) -> bool {
        let n = self.n;
        let len = self.trial.len;
        let out_of = |x: f64, (lo, hi): (f64, f64)| (lo - x).max(x - hi).max(0.0);
        for k in 0..=len {
            // Inside a profiled move (not its first step, from the braking's rest, nor its
            // end to rest): its K keeps the velocity and acceleration limits (φ ≤ 2/K,
            // |Δφ| ≤ 2π/K²), its path runs straight toward a target inside the position
            // limits, and its link speed was bounded over the whole path.
            if self.profiled && k > self.braking && k < len {
                continue;
            }
            for i in 0..n {
                let now = if k < len {
                    self.trial.rates[k * n + i]
                } else {
                    0.0
                };
                let before = if k == 0 {
                    first[i]
                } else {
                    self.trial.rates[(k - 1) * n + i]
                };
                if (now - before).abs() > limits.dv(i, dt) * (1.0 + ROOM) {
                    return false;
                }
                if k == len {
                    continue;
                }
                if let Some(v) = &limits.velocity {
                    if now.abs() > v[i] * (1.0 + ROOM) {
                        return false;
                    }
                }
                if let Some(p) = &limits.position {
                    // Inside, or no farther out than before (a joint at its margin may
                    // come back in).
                    let (x, from) = (self.states[(k + 2) * n + i], self.states[(k + 1) * n + i]);
                    if out_of(x, p[i]) > out_of(from, p[i]) + ROOM {
                        return false;
                    }
                }
            }
            // The move after braking keeps the link speed by construction (`append_move`'s
            // K, from a bound over its whole path): only the braking steps are left.
            if let (Some(limit), true) = (limits.link_speed, k < len.min(self.braking)) {
                let rate = &self.trial.rates[k * n..(k + 1) * n];
                let most = limit * (1.0 + ROOM);
                if point_speed_bound(&arm.link_lengths, rate) <= most {
                    continue;
                }
                forward_kinematics(arm, &self.states[(k + 1) * n..(k + 2) * n], &mut self.pose);
                if max_point_speed(&self.pose, rate) > most {
                    return false;
                }
            }
        }
        true
    }

    /// Whether the motion through states a..b (steps a..b−1, times a·dt..b·dt) sweeps
    /// clear of every predicted obstacle: checked as one straight step from state a to
    /// state b, every radius grown by how far any point of the arm can be from that
    /// straight step (the largest joint deviation times its lever, summed), by the
    /// prediction's growth at b·dt and by the margin.
    fn sweeps_clear(
        &mut self,
        arm: &ArmModel,
        a: usize,
        b: usize,
        obstacles: &[Obstacle],
        dt: f64,
    ) -> bool {
        let n = self.n;
        let span = (b - a) as f64 * dt;
        for i in 0..n {
            let (qa, qb) = (self.states[a * n + i], self.states[b * n + i]);
            self.rate[i] = (qb - qa) / span;
            self.worst[i] = 0.0;
        }
        // Each joint's largest deviation from the chord, the states walked in memory order.
        let (start, inner) = self.states[a * n..b * n].split_at(n);
        for (m, state) in inner.chunks_exact(n).enumerate() {
            let steps = (m + 1) as f64;
            let lanes = state.iter().zip(start).zip(&self.rate).zip(&mut self.worst);
            for (((x, at), v), worst) in lanes {
                let chord = at + v * steps * dt;
                *worst = worst.max((x - chord).abs());
            }
        }
        let deviation: f64 = (0..n).map(|i| self.worst[i] * self.levers[i]).sum();
        let (ta, tb) = (a as f64 * dt, b as f64 * dt);
        self.predicted.clear();
        for o in obstacles {
            self.predicted.push(Obstacle {
                center: o.center + o.velocity * (ta + self.age),
                radius: o.radius + self.grown(tb) + deviation,
                ..*o
            });
        }
        let opts = SweptOptions {
            link_radius: 0.0,
            tolerance: TOLERANCE,
            cutoff: 0.0,
            ..SweptOptions::default()
        };
        let q = &self.states[a * n..(a + 1) * n];
        self.swept
            .check(arm, q, &self.rate, span, &self.predicted, &opts)
            .is_ok_and(|r| !r.contact.is_collision())
    }

    /// How much a radius predicted `t` ahead grows: uncertainty and margin [m].
    pub(super) fn grown(&self, t: f64) -> f64 {
        self.config.growth * (t + self.age) + self.config.margin
    }

    /// How long the trial need stay clear, if its guarantee expires [s from now].
    pub(super) fn until(&self, dt: f64) -> Option<f64> {
        self.trial
            .expires_at
            .map(|e| e.saturating_sub(self.tick) as f64 * dt)
    }

    /// Whether the trial's resting pose (or the target, with `at_target`), taken at `t`,
    /// is clear by more than `tolerance` of every obstacle's remaining predicted path
    /// (exact with exact predictions: a straight ray; the radius is the prediction's at
    /// `t`), or, with `until`, of its path from `t` to `until` (the radius the prediction's
    /// at `until`; nothing to check if `until` ≤ `t`).
    pub(super) fn rests_clear(
        &mut self,
        arm: &ArmModel,
        at_target: bool,
        obstacles: &[Obstacle],
        t: f64,
        until: Option<f64>,
        tolerance: f64,
    ) -> bool {
        if until.is_some_and(|u| u <= t) {
            return true;
        }
        let rest = if at_target {
            &self.target
        } else {
            &self.trial.end
        };
        forward_kinematics(arm, rest, &mut self.pose);
        let reach = arm.reach();
        let grown = self.grown(until.unwrap_or(t));
        obstacles.iter().all(|o| {
            let (from, ray_end) = self.path(o, t, reach);
            let to = until.map_or(ray_end, |u| o.center + o.velocity * (u + self.age));
            (0..self.n).all(|link| {
                let (a, b) = self.pose.link(link);
                let (p, c) = closest_between(a, b, from, to);
                (p - c).norm() - o.radius - grown > tolerance
            })
        })
    }

    /// The obstacle's predicted path from `t` on, as far as the arm can reach: from its
    /// centre at `t` to where it leaves the disc of radius `reach` around the base.
    pub(super) fn path(&self, o: &Obstacle, t: f64, reach: f64) -> (Vector2<f64>, Vector2<f64>) {
        let from = o.center + o.velocity * (t + self.age);
        let speed = o.velocity.norm();
        let to = if speed > 0.0 {
            from + o.velocity / speed * (from.norm() + reach + o.radius + 1.0)
        } else {
            from
        };
        (from, to)
    }
}

/// The closest points of segments a–b and c–d (the first on a–b); where they cross, the
/// crossing (twice).
pub(super) fn closest_between(
    a: Vector2<f64>,
    b: Vector2<f64>,
    c: Vector2<f64>,
    d: Vector2<f64>,
) -> (Vector2<f64>, Vector2<f64>) {
    let cross = |u: Vector2<f64>, v: Vector2<f64>| u.x * v.y - u.y * v.x;
    let (o1, o2) = (cross(b - a, c - a), cross(b - a, d - a));
    let (o3, o4) = (cross(d - c, a - c), cross(d - c, b - c));
    if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
        let t = o3 / (o3 - o4);
        let x = a + (b - a) * t;
        return (x, x);
    }
    let candidates = [
        (segment_closest_point(a, b, c).point, c),
        (segment_closest_point(a, b, d).point, d),
        (a, segment_closest_point(c, d, a).point),
        (b, segment_closest_point(c, d, b).point),
    ];
    let mut best = candidates[0];
    for cand in &candidates[1..] {
        if (cand.0 - cand.1).norm_squared() < (best.0 - best.1).norm_squared() {
            best = *cand;
        }
    }
    best
}
