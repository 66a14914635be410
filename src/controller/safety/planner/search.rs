//! Plans of the search (holds and rest-to-rest moves), their quick screens, and the
//! certification every found plan must pass step by step.

use nalgebra::Vector2;

use super::{PlanLimits, PlannedMotion};
use crate::arm::ArmModel;
use crate::controller::motion::max_point_speed;
use crate::geometry::{segment_closest_point, Obstacle};
use crate::kinematics::{forward_kinematics, integrate, ArmPose};
use crate::swept::{SweptClearance, SweptOptions};

/// A held pose must clear every obstacle's path by at least this much in the screen [m]
/// (rounding only: the certification decides).
const SCREEN_MARGIN: f64 = 1e-6;
/// Hold times of the start pose tried, every this many steps (the earliest possible
/// one is always tried too).
const HOLD_GRID: usize = 10;
/// How long the start pose may be held before the first move, at most [s].
const MAX_FIRST_HOLD: f64 = 10.0;
/// Poses tried as the first of two moves, at most.
const TWO_MOVE_FIRSTS: usize = 6;
/// Tries at a longer move when a limit is missed.
const STRETCHES: usize = 8;
/// An acceleration is within its limit with this relative room (the plan is judged by
/// the same rounding as the pipeline's commands).
const LIMIT_ROOM: f64 = 1e-9;

/// A rest-to-rest move of `steps` steps, every joint on the same profile: step j moves
/// Δ·φ_j with φ_j = (2/K)·sin²(π(j + ½)/K), which sums to 1 (K ≥ 2), starts and ends near
/// rest and changes by at most 2π/K² per step.
struct Move {
    /// q at the start of each step and at the end (K + 1 rows, as integrated).
    states: Vec<Vec<f64>>,
    /// q̇ of each step (K rows).
    rates: Vec<Vec<f64>>,
}

impl Move {
    fn steps(&self) -> usize {
        self.rates.len()
    }
    fn end(&self) -> &[f64] {
        self.states.last().expect("a move has a start")
    }
}

/// The search's state for one start and one prediction.
pub(super) struct Search<'a> {
    arm: &'a ArmModel,
    q0: Vec<f64>,
    limits: &'a PlanLimits,
    /// Every obstacle at the start of every step (`steps + 1` rows), and, for a plan that
    /// must rest clear forever, one more row: where its path leaves the arm's reach.
    obstacles: Vec<Vec<Obstacle>>,
    /// The row that stands for "the end": `steps`, or the extra row.
    last: usize,
    /// A held pose must clear every obstacle's path by more than this in the screen [m].
    screen: f64,
    swept: SweptClearance,
    opts: SweptOptions,
    pose: ArmPose,
    /// The latest step up to which the start pose may be held.
    start_hold: Option<usize>,
}

impl<'a> Search<'a> {
    pub fn new(
        arm: &'a ArmModel,
        q0: &[f64],
        obstacles: Vec<Vec<Obstacle>>,
        limits: &'a PlanLimits,
        margin: f64,
    ) -> Self {
        let n = arm.dof();
        let last = obstacles.len() - 1;
        let count = obstacles[0].len();
        let mut s = Self {
            arm,
            q0: q0.to_vec(),
            limits,
            obstacles,
            last,
            screen: SCREEN_MARGIN.max(margin),
            swept: SweptClearance::with_obstacles(n, count),
            opts: SweptOptions {
                link_radius: limits.link_radius,
                cutoff: 0.0,
                ..SweptOptions::default()
            },
            pose: ArmPose::new(n),
            start_hold: None,
        };
        let first = ((MAX_FIRST_HOLD / limits.dt).round() as usize).min(limits.steps);
        let q0 = s.q0.clone();
        s.start_hold = s.latest_hold(&q0, 0, first);
        s
    }

    /// The first certified plan over `library`: one move to each pose, then two moves.
    pub fn find(&mut self, library: &[Vec<f64>]) -> Option<PlannedMotion> {
        let last = self.start_hold?;
        let q0 = self.q0.clone();
        // Holding the start pose throughout.
        if self.hold_clear(&q0, 0, self.last) {
            if let Some(w) = self.certify(&[]) {
                return Some(w);
            }
        }
        let mut firsts: Vec<(usize, usize, Move)> = Vec::new();
        for target in library {
            let Some(m) = self.plan_move(&q0, target) else {
                continue;
            };
            if let Some(k0) = self.first_clear_start(&m, 0, last, true) {
                let plan = [(k0, &m)];
                if let Some(w) = self.certify(&plan) {
                    return Some(w);
                }
            }
            // A first move that is clear, to go on from (the pose may not be safe to the end).
            if firsts.len() < TWO_MOVE_FIRSTS {
                if let Some(k0) = self.first_clear_start(&m, 0, last, false) {
                    let arrive = k0 + m.steps();
                    let end = m.end().to_vec();
                    let until = self.limits.steps.min(self.last);
                    if let Some(stay) = self.latest_hold(&end, arrive, until) {
                        firsts.push((k0, stay, m));
                    }
                }
            }
        }
        for (k0, stay, first) in &firsts {
            let from = first.end().to_vec();
            let arrive = k0 + first.steps();
            for target in library {
                let Some(m) = self.plan_move(&from, target) else {
                    continue;
                };
                if let Some(k1) = self.first_clear_start(&m, arrive, *stay, true) {
                    let plan = [(*k0, first), (k1, &m)];
                    if let Some(w) = self.certify(&plan) {
                        return Some(w);
                    }
                }
            }
        }
        None
    }

    /// The rest-to-rest move from `from` to `target` (clamped into the position limits)
    /// in the fewest steps that keep every limit, if one fits in the run.
    fn plan_move(&mut self, from: &[f64], target: &[f64]) -> Option<Move> {
        let l = self.limits;
        let dt = l.dt;
        let delta: Vec<f64> = target
            .iter()
            .zip(from)
            .zip(&l.position)
            .map(|((t, f), (lo, hi))| t.clamp(*lo, *hi) - f)
            .collect();
        if delta.iter().all(|d| d.abs() < 1e-9) {
            return None;
        }
        // Peak φ is 2/K, peak change of φ per step 2π/K² (see `Move`).
        let mut k = 2.0f64;
        for ((d, v), a) in delta.iter().zip(&l.velocity).zip(&l.acceleration) {
            k = k.max(2.0 * d.abs() / (v * dt));
            if a.is_finite() {
                k = k.max((2.0 * std::f64::consts::PI * d.abs() / (a * dt * dt)).sqrt());
            }
        }
        let mut k = k.ceil() as usize;
        for _ in 0..STRETCHES {
            if k > l.steps {
                return None;
            }
            let m = self.profile(from, &delta, k);
            match self.limit_excess(&m) {
                None => return Some(m),
                Some(ratio) => k = ((k as f64) * ratio.max(1.1)).ceil() as usize,
            }
        }
        None
    }

    fn profile(&self, from: &[f64], delta: &[f64], k: usize) -> Move {
        let dt = self.limits.dt;
        let mut states = Vec::with_capacity(k + 1);
        let mut rates = Vec::with_capacity(k);
        let mut q = from.to_vec();
        states.push(q.clone());
        for j in 0..k {
            let s = (std::f64::consts::PI * (j as f64 + 0.5) / k as f64).sin();
            let phi = 2.0 / k as f64 * s * s;
            let rate: Vec<f64> = delta.iter().map(|d| d * phi / dt).collect();
            integrate(&mut q, &rate, dt, Some(&self.arm.limits));
            rates.push(rate);
            states.push(q.clone());
        }
        Move { states, rates }
    }

    /// `None` if the move keeps every limit, else by how much it should be slower.
    fn limit_excess(&mut self, m: &Move) -> Option<f64> {
        let l = self.limits;
        let mut worst: f64 = 1.0;
        let zero = vec![0.0; self.arm.dof()];
        for j in 0..=m.steps() {
            let now = m.rates.get(j).unwrap_or(&zero);
            let before = if j == 0 { &zero } else { &m.rates[j - 1] };
            for i in 0..now.len() {
                worst = worst.max(now[i].abs() / l.velocity[i]);
                let a = l.acceleration[i] * l.dt * (1.0 - LIMIT_ROOM);
                // Acceleration grows as 1/K²: a ratio r needs √r more steps.
                worst = worst.max(((now[i] - before[i]).abs() / a).sqrt());
                let (lo, hi) = l.position[i];
                if !(lo..=hi).contains(&m.states[j][i]) {
                    return Some(f64::INFINITY);
                }
            }
            if let (Some(limit), Some(rate)) = (l.link_speed, m.rates.get(j)) {
                forward_kinematics(self.arm, &m.states[j], &mut self.pose);
                worst = worst.max(max_point_speed(&self.pose, rate) / limit);
            }
        }
        (worst > 1.0).then_some(worst)
    }

    /// The first start step in `[earliest, latest]` (the earliest possible, then every
    /// [`HOLD_GRID`] steps) from which move `m` sweeps clear of everything and, with
    /// `to_the_end`, its end pose stays clear to the end of the run.
    fn first_clear_start(
        &mut self,
        m: &Move,
        earliest: usize,
        latest: usize,
        to_the_end: bool,
    ) -> Option<usize> {
        let steps = self.limits.steps;
        let k = m.steps();
        if earliest + k > steps {
            return None;
        }
        let mut first = earliest;
        if to_the_end {
            let arrive = self.earliest_stay(m.end(), earliest + k)?;
            first = first.max(arrive - k);
        }
        let mut start = first;
        while start <= latest && start + k <= steps {
            if self.move_clear(m, start) {
                return Some(start);
            }
            start = (start / HOLD_GRID + 1) * HOLD_GRID;
        }
        None
    }

    /// Whether move `m` started at step `start` sweeps clear of every obstacle.
    fn move_clear(&mut self, m: &Move, start: usize) -> bool {
        (0..m.steps()).all(|j| {
            let obstacles = &self.obstacles[start + j];
            self.swept
                .check(
                    self.arm,
                    &m.states[j],
                    &m.rates[j],
                    self.limits.dt,
                    obstacles,
                    &self.opts,
                )
                .is_ok_and(|r| !r.contact.is_collision())
        })
    }

    /// The earliest step from `from` on at which pose `q` can be taken and held to the
    /// end (of the run, or forever).
    fn earliest_stay(&mut self, q: &[f64], from: usize) -> Option<usize> {
        let end = self.last;
        if !self.hold_clear(q, end, end) {
            return None;
        }
        // Clear from k to the end is monotone in k: bisect.
        let (mut lo, mut hi) = (from.min(end), end);
        if self.hold_clear(q, lo, end) {
            return Some(lo);
        }
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.hold_clear(q, mid, end) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(hi)
    }

    /// The latest step up to `until` to which pose `q`, taken at step `from`, stays clear.
    fn latest_hold(&mut self, q: &[f64], from: usize, until: usize) -> Option<usize> {
        if !self.hold_clear(q, from, from) {
            return None;
        }
        if self.hold_clear(q, from, until) {
            return Some(until);
        }
        let (mut lo, mut hi) = (from, until);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.hold_clear(q, from, mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(lo)
    }

    /// Whether pose `q`, held from row `from` to row `to`, stays clear of every
    /// obstacle: each obstacle's centre moves on a segment over that time, so this is the
    /// distance from every link to that segment (exact), less the larger of the two radii
    /// (a predicted radius only grows).
    fn hold_clear(&mut self, q: &[f64], from: usize, to: usize) -> bool {
        forward_kinematics(self.arm, q, &mut self.pose);
        let lr = self.limits.link_radius;
        let (a, b) = (&self.obstacles[from], &self.obstacles[to]);
        a.iter().zip(b).all(|(oa, ob)| {
            let radius = oa.radius.max(ob.radius);
            (0..self.arm.dof()).all(|i| {
                let (p, r) = self.pose.link(i);
                segment_distance(p, r, oa.center, ob.center) - radius - lr > self.screen
            })
        })
    }

    /// The whole run of `plan` (moves with their first steps, in order; holds between),
    /// checked step by step as the simulator would take it: every limit, and the swept
    /// clearance of every step (links with their thickness) above 0.
    fn certify(&mut self, plan: &[(usize, &Move)]) -> Option<PlannedMotion> {
        let n = self.arm.dof();
        let l = self.limits;
        let mut qdot = vec![vec![0.0; n]; l.steps];
        let mut moves = Vec::new();
        for (start, m) in plan {
            for (j, rate) in m.rates.iter().enumerate() {
                qdot[start + j].clone_from(rate);
            }
            moves.push((*start, m.steps(), m.end().to_vec()));
        }
        let mut q = Vec::with_capacity(l.steps + 1);
        let mut now = self.q0.clone();
        let mut before = vec![0.0; n];
        for (k, rate) in qdot.iter().enumerate() {
            for i in 0..n {
                let (lo, hi) = l.position[i];
                let dv = (rate[i] - before[i]).abs();
                if rate[i].abs() > l.velocity[i]
                    || dv > l.acceleration[i] * l.dt
                    || !(lo..=hi).contains(&now[i])
                {
                    return None;
                }
            }
            if let Some(limit) = l.link_speed {
                forward_kinematics(self.arm, &now, &mut self.pose);
                if max_point_speed(&self.pose, rate) > limit {
                    return None;
                }
            }
            let report = self
                .swept
                .check(self.arm, &now, rate, l.dt, &self.obstacles[k], &self.opts)
                .ok()?;
            if report.contact.is_collision() {
                return None;
            }
            q.push(now.clone());
            integrate(&mut now, rate, l.dt, Some(&self.arm.limits));
            before.clone_from(rate);
        }
        q.push(now);
        Some(PlannedMotion { qdot, q, moves })
    }
}

/// The distance between segments a–b and c–d (0 where they cross).
pub(super) fn segment_distance(
    a: Vector2<f64>,
    b: Vector2<f64>,
    c: Vector2<f64>,
    d: Vector2<f64>,
) -> f64 {
    let cross = |u: Vector2<f64>, v: Vector2<f64>| u.x * v.y - u.y * v.x;
    let (o1, o2) = (cross(b - a, c - a), cross(b - a, d - a));
    let (o3, o4) = (cross(d - c, a - c), cross(d - c, b - c));
    if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
        return 0.0;
    }
    segment_closest_point(a, b, c)
        .distance()
        .min(segment_closest_point(a, b, d).distance())
        .min(segment_closest_point(c, d, a).distance())
        .min(segment_closest_point(c, d, b).distance())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distance_is_zero_across_and_the_gap_otherwise() {
        let v = Vector2::new;
        let d = segment_distance(v(0.0, 0.0), v(2.0, 0.0), v(1.0, -1.0), v(1.0, 1.0));
        assert_eq!(d, 0.0);
        let d = segment_distance(v(0.0, 0.0), v(2.0, 0.0), v(1.0, 0.5), v(1.0, 1.0));
        assert!((d - 0.5).abs() < 1e-15);
        // Parallel, and a degenerate segment (a static obstacle).
        let d = segment_distance(v(0.0, 0.0), v(2.0, 0.0), v(-1.0, 0.3), v(3.0, 0.3));
        assert!((d - 0.3).abs() < 1e-15);
        let d = segment_distance(v(0.0, 0.0), v(2.0, 0.0), v(3.0, 0.0), v(3.0, 0.0));
        assert!((d - 1.0).abs() < 1e-15);
    }
}
