//! The predictive part of the safety filter: a gatekeeper with a certified backup (Gurriet
//! et al. 2018, Agrawal & Panagou 2023).
//!
//! Every obstacle is predicted at constant velocity, its radius growing by `growth·t`
//! (and by `growth·age` for the age of the estimate) plus the tracking margin. A *backup*
//! from a state (q, q̇) is a sequence of joint rates, one per control period, within the
//! acceleration, velocity, position and link-speed limits, that ends at rest: braking
//! every joint at its full rate, then possibly a rest-to-rest move to a retreat pose. It is
//! *certified* when every step of it sweeps clear of every predicted obstacle and the pose
//! it rests in is clear of every obstacle's whole remaining predicted path (a ray).
//!
//! A command is accepted only if a certified backup exists from the state it leads to;
//! that backup is then committed. Otherwise the arm takes the next step of its committed
//! backup. With exact predictions this keeps every step clear forever once a backup is
//! certified (docs/safety-filter.md, "Recursive feasibility").

use nalgebra::Vector2;

use super::planner::{plan_motion, Forecast, PlanLimits, Rest, PLAN_STREAM};
use super::TOLERANCE;
use crate::arm::ArmModel;
use crate::controller::motion::{max_point_speed, point_speed_bound};
use crate::controller::stages::Limits;
use crate::geometry::{segment_closest_point, Obstacle};
use crate::kinematics::{forward_kinematics, ArmPose};
use crate::swept::{SweptClearance, SweptOptions};

/// Longest backup the buffers hold [steps] (a longer `horizon/dt` is cut to it).
pub(super) const MAX_BACKUP_STEPS: usize = 6144;
/// Swept checks over a backup, at most, before steps are grouped (each group checked as
/// one straight joint-space step with the deviation from it added).
const CHUNKS: usize = 24;
/// Relative room on a limit (rounding of the same arithmetic as the pipeline's).
const ROOM: f64 = 1e-9;
/// Retreat distances tried in joint space, along the clearance gradient [rad].
const PUSHES: [f64; 3] = [0.5, 1.0, 2.0];
/// Fold angle of the folded retreat: the next link comes nearly straight back [rad].
const FOLD: f64 = 3.0;
/// The retreat follows the gradient in steps of at most this [rad], each from the pose the
/// last one reached.
const PUSH_STEP: f64 = 0.25;
/// Forward kinematics a move's link-speed bound may take, at most.
const PATH_SAMPLES: usize = 48;

/// The predictive gatekeeper's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Prediction {
    /// Longest backup [s].
    pub horizon: f64,
    /// Growth of every predicted radius with time [m/s].
    pub growth: f64,
    /// Added to every predicted radius: commanded-vs-measured motion [m].
    pub margin: f64,
    /// Where no backup of the short list is certified, a backup is planned by the search
    /// ([`plan_motion`]) at most once per this interval [s]; 0: never.
    pub plan_interval: f64,
}

/// What the gatekeeper decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Gate {
    /// The command has a certified backup: sent as it is.
    Accepted,
    /// The command had none: the committed backup's next step is sent.
    Backup,
    /// No certified backup from any command tried: the best step within the limits is
    /// sent (the committed backup's, or braking).
    Unprotected,
}

/// A sequence of joint rates, one per period, after which the arm rests.
#[derive(Debug, Clone)]
struct Plan {
    rates: Vec<f64>,
    len: usize,
    /// The pose it rests in.
    end: Vec<f64>,
    /// `Some(k)`: certified clear only up to the state of gate call `k` (a planned backup
    /// that holds its pose to the horizon's end, or a backup certified under one), its
    /// pose not known to rest clear forever; `None`: it rests clear forever.
    expires_at: Option<usize>,
}

impl Plan {
    fn new(n: usize) -> Self {
        Self {
            rates: vec![0.0; MAX_BACKUP_STEPS * n],
            len: 0,
            end: vec![0.0; n],
            expires_at: None,
        }
    }
}

/// The gatekeeper's buffers and its committed backup.
#[derive(Debug, Clone)]
pub(super) struct Gatekeeper {
    n: usize,
    pub config: Prediction,
    /// Age of the obstacle estimates at this step [s].
    pub age: f64,
    committed: Plan,
    /// Steps of the committed plan already taken.
    cursor: usize,
    has_committed: bool,
    trial: Plan,
    /// q at the start of every step of a trial, and where it ends.
    states: Vec<f64>,
    pose: ArmPose,
    swept: SweptClearance,
    predicted: Vec<Obstacle>,
    /// Σ of the link lengths from joint j outward: how far a point moves per radian of j.
    levers: Vec<f64>,
    rate: Vec<f64>,
    first: Vec<f64>,
    target: Vec<f64>,
    /// Where the braking of the current trial stops.
    stop: Vec<f64>,
    /// Scratch joint positions.
    first_pose: Vec<f64>,
    /// Each joint's largest deviation from a group's chord [rad].
    worst: Vec<f64>,
    /// Steps of the current trial that brake (the rest is a move checked when written).
    braking: usize,
    /// Whether the steps after `braking` are a rest-to-rest move of `append_move`, within
    /// the velocity, acceleration and position limits by construction.
    profiled: bool,
    /// Backups certified and steps certified over the stage's life (figures).
    pub certified: usize,
    /// Steps since the last planning search (it may run again after the interval).
    since_plan: usize,
    /// Planning searches run, and backups they found that were certified (figures).
    pub plans: usize,
    pub planned: usize,
    /// Gate calls so far (the clock of `expires_at`).
    tick: usize,
}

impl Gatekeeper {
    pub fn new(arm: &ArmModel, config: Prediction, obstacles: usize) -> Self {
        let n = arm.dof();
        let mut levers = vec![0.0; n];
        let mut sum = 0.0;
        for j in (0..n).rev() {
            sum += arm.link_lengths[j];
            levers[j] = sum;
        }
        Self {
            n,
            config,
            age: 0.0,
            committed: Plan::new(n),
            cursor: 0,
            has_committed: false,
            trial: Plan::new(n),
            states: vec![0.0; (MAX_BACKUP_STEPS + 2) * n],
            pose: ArmPose::new(n),
            swept: SweptClearance::with_obstacles(n, obstacles),
            predicted: Vec::with_capacity(obstacles),
            levers,
            rate: vec![0.0; n],
            first: vec![0.0; n],
            target: vec![0.0; n],
            stop: vec![0.0; n],
            first_pose: vec![0.0; n],
            worst: vec![0.0; n],
            braking: 0,
            profiled: false,
            certified: 0,
            since_plan: usize::MAX,
            plans: 0,
            planned: 0,
            tick: 0,
        }
    }

    /// Forgets the committed backup (nothing to keep clear of, or a halt for bad input);
    /// the next step may plan at once.
    pub fn reset(&mut self) {
        self.reset_keeping_plan_clock();
        self.since_plan = usize::MAX;
    }

    /// Whether a certified backup is committed.
    pub fn committed(&self) -> bool {
        self.has_committed
    }

    /// Decides the step from `q`: `qdot` (within the step bounds `lo..hi` if
    /// `in_bounds`) if a certified backup follows it, else the committed backup's next
    /// step, else braking from `prev`. `qdot` holds the step sent.
    #[allow(clippy::too_many_arguments)]
    pub fn gate(
        &mut self,
        arm: &ArmModel,
        q: &[f64],
        prev: &[f64],
        obstacles: &[Obstacle],
        limits: &Limits,
        (lo, hi): (&[f64], &[f64]),
        dt: f64,
        qdot: &mut [f64],
    ) -> Gate {
        let n = self.n;
        self.since_plan = self.since_plan.saturating_add(1);
        self.tick += 1;
        // A committed backup whose guarantee has run out is no backup.
        if self.committed.expires_at.is_some_and(|e| e <= self.tick) {
            self.reset_keeping_plan_clock();
        }
        let in_bounds = (0..n).all(|i| qdot[i] >= lo[i] && qdot[i] <= hi[i]);
        if in_bounds && self.find_backup(arm, q, qdot, obstacles, limits, dt, true) {
            self.commit();
            return Gate::Accepted;
        }
        // A committed backup whose guarantee ends with the horizon: plan again while it
        // holds, for one that rests clear forever or ends later.
        if self.has_committed
            && self.committed.expires_at.is_some()
            && self.plan_backup(arm, q, prev, obstacles, limits, (lo, hi), dt, qdot)
        {
            return Gate::Backup;
        }
        // The committed backup's next step, if it is still within this step's bounds (the
        // last command may have been replaced by a measured velocity).
        let next_ok = self.has_committed && {
            let k = self.cursor;
            (0..n).all(|i| {
                let v = self.committed_rate(k, i);
                v >= lo[i] - ROOM && v <= hi[i] + ROOM
            })
        };
        if next_ok {
            for i in 0..n {
                self.first[i] = self.committed_rate(self.cursor, i);
            }
            qdot.copy_from_slice(&self.first);
            // Only braking or the committed retreat from here: the full search already
            // failed this step for the candidate.
            if self.find_backup_after_first(arm, q, obstacles, limits, dt, false) {
                self.commit();
                return Gate::Backup;
            }
            // The rest of the committed backup, checked again against this step's
            // predictions (with exact predictions it still holds by construction).
            self.cursor += 1;
            let rest = self.committed.len.saturating_sub(self.cursor);
            self.trial.len = rest;
            for k in 0..rest * n {
                self.trial.rates[k] = self.committed.rates[self.cursor * n + k];
            }
            self.trial.end.copy_from_slice(&self.committed.end);
            self.trial.expires_at = self.committed.expires_at;
            self.braking = rest;
            self.profiled = false;
            let first = std::mem::take(&mut self.first);
            let ok = self.certify(arm, q, &first, obstacles, limits, dt);
            self.first = first;
            if ok {
                return Gate::Backup;
            }
            // With exact predictions the rest still holds; with new ones, plan anew (the
            // committed step stays in `qdot` if no plan is found).
            let planned = self.plan_backup(arm, q, prev, obstacles, limits, (lo, hi), dt, qdot);
            return if planned {
                Gate::Backup
            } else {
                Gate::Unprotected
            };
        }
        // No backup to follow: plan one, if the interval allows.
        if self.plan_backup(arm, q, prev, obstacles, limits, (lo, hi), dt, qdot) {
            return Gate::Backup;
        }
        // Else the candidate, if it is within the bounds: the barrier's evasion is the best
        // guess there is (braking would wait for the obstacle).
        if in_bounds {
            self.reset_keeping_plan_clock();
            return Gate::Unprotected;
        }
        // Else brake as hard as the bounds allow.
        braking_step(prev, limits, (lo, hi), dt, qdot);
        self.first.copy_from_slice(qdot);
        if self.find_backup_after_first(arm, q, obstacles, limits, dt, true) {
            self.commit();
            Gate::Backup
        } else {
            self.reset_keeping_plan_clock();
            Gate::Unprotected
        }
    }

    /// Forgets the committed backup, but not when the last plan was searched.
    fn reset_keeping_plan_clock(&mut self) {
        self.has_committed = false;
        self.cursor = 0;
    }

    /// The longest backup at a step of `dt` [steps]: the horizon, within the buffers.
    fn longest_backup(&self, dt: f64) -> usize {
        ((self.config.horizon / dt).ceil() as usize).clamp(1, MAX_BACKUP_STEPS)
    }

    /// Plans a backup with the search ([`plan_motion`]), if no search ran within the
    /// interval: braking from `prev` at full rate (within the step bounds), then, from
    /// where it stops, holds and rest-to-rest moves against the predicted paths, resting
    /// clear forever; committed if certified like any backup. `qdot` gets its first step.
    #[allow(clippy::too_many_arguments)]
    fn plan_backup(
        &mut self,
        arm: &ArmModel,
        q: &[f64],
        prev: &[f64],
        obstacles: &[Obstacle],
        limits: &Limits,
        (lo, hi): (&[f64], &[f64]),
        dt: f64,
        qdot: &mut [f64],
    ) -> bool {
        let interval = self.config.plan_interval;
        let every = (interval / dt).ceil().max(1.0) as usize;
        if interval <= 0.0 || self.since_plan < every || obstacles.is_empty() {
            return false;
        }
        self.since_plan = 0;
        self.plans += 1;
        let n = self.n;
        let mut first = std::mem::take(&mut self.first);
        braking_step(prev, limits, (lo, hi), dt, &mut first);
        let cap = self.longest_backup(dt);
        // At rest the plan starts now (its first step is the one sent); moving, it starts
        // where braking stops. A plan that must wait a step can miss a gap in time.
        let at_rest = prev.iter().all(|v| *v == 0.0);
        let found = if at_rest {
            self.stop.copy_from_slice(q);
            self.write_plan(arm, obstacles, limits, dt, 0, cap, 0.0) && self.trial.len > 0 && {
                // The plan's first step is sent; the rest is the backup after it.
                first.copy_from_slice(&self.trial.rates[..n]);
                self.trial.rates.copy_within(n..self.trial.len * n, 0);
                self.trial.len -= 1;
                self.braking = 0;
                self.profiled = false;
                (0..n).all(|i| first[i] >= lo[i] - ROOM && first[i] <= hi[i] + ROOM)
            }
        } else {
            self.brake(&first, limits, dt, cap) && {
                let braking = self.trial.len;
                // Where the braking stops, and when.
                for i in 0..n {
                    let rates = (0..braking).map(|k| self.trial.rates[k * n + i]);
                    self.stop[i] = q[i] + first[i] * dt + rates.sum::<f64>() * dt;
                }
                let start = (braking + 1) as f64 * dt;
                let steps = cap.saturating_sub(braking);
                steps >= 2 && self.write_plan(arm, obstacles, limits, dt, braking, steps, start)
            }
        };
        let found = found && self.certify(arm, q, &first, obstacles, limits, dt);
        if found {
            qdot.copy_from_slice(&first);
            self.commit();
            self.planned += 1;
        }
        self.first = first;
        found
    }

    /// Appends to the trial's `braking` steps the search's plan of `steps` steps from the
    /// stop pose, `start` s ahead: one that rests clear forever (trailing rest trimmed),
    /// else one clear to the horizon's end (its holds kept, the trial marked `expires`);
    /// false if it finds neither.
    #[allow(clippy::too_many_arguments)]
    fn write_plan(
        &mut self,
        arm: &ArmModel,
        obstacles: &[Obstacle],
        limits: &Limits,
        dt: f64,
        braking: usize,
        steps: usize,
        start: f64,
    ) -> bool {
        let n = self.n;
        let ahead = start + self.age;
        let grown = self.grown(start);
        let predicted: Vec<Obstacle> = obstacles
            .iter()
            .map(|o| Obstacle {
                center: o.center + o.velocity * ahead,
                radius: o.radius + grown,
                ..*o
            })
            .collect();
        let plan_limits = PlanLimits {
            velocity: limits
                .velocity
                .clone()
                .unwrap_or_else(|| arm.velocity_limits().collect()),
            acceleration: (0..n).map(|i| limits.dv(i, dt) / dt).collect(),
            position: limits
                .position
                .clone()
                .unwrap_or_else(|| arm.limits.iter().map(|l| (l.lower, l.upper)).collect()),
            link_speed: limits.link_speed,
            // The obstacles arrive grown by the links' radius.
            link_radius: 0.0,
            dt,
            steps,
        };
        let forecast = Forecast {
            obstacles: &predicted,
            growth: self.config.growth,
        };
        let forever = Rest::Forever {
            reach: arm.reach(),
            margin: 2.0 * TOLERANCE,
        };
        let plan = |rest| plan_motion(arm, &self.stop, forecast, &plan_limits, rest, PLAN_STREAM);
        let (plan, expires) = match plan(forever) {
            Some(p) => (p, false),
            None => match plan(Rest::UntilEnd) {
                Some(p) => (p, true),
                None => return false,
            },
        };
        let used = if expires {
            plan.qdot.len()
        } else {
            plan.qdot
                .iter()
                .rposition(|r| r.iter().any(|v| *v != 0.0))
                .map_or(0, |k| k + 1)
        };
        // The state the plan's rows start from (0: now) and the one after its last row.
        let offset = (start / dt).round() as usize;
        self.trial.expires_at = expires.then_some(self.tick + offset + used);
        for (k, rates) in plan.qdot.iter().take(used).enumerate() {
            let row = (braking + k) * n;
            self.trial.rates[row..row + n].copy_from_slice(rates);
        }
        self.trial.len = braking + used;
        // The search measured its moves' link speed at the same poses: only the braking
        // steps are left for `within_limits`'s link speed.
        self.braking = braking;
        self.profiled = false;
        true
    }

    /// Rate of joint `i` at step `k` of the committed plan (rest after its end).
    fn committed_rate(&self, k: usize, i: usize) -> f64 {
        if k < self.committed.len {
            self.committed.rates[k * self.n + i]
        } else {
            0.0
        }
    }

    /// Makes the trial the committed backup.
    fn commit(&mut self) {
        std::mem::swap(&mut self.committed, &mut self.trial);
        self.cursor = 0;
        self.has_committed = true;
        self.certified += 1;
    }

    /// Tries the backups after the step `first` from `q`: braking, then braking and a
    /// retreat to the committed backup's resting pose, then retreats pushed away from the
    /// nearest predicted path (all of them if `full`, else only the committed retreat).
    /// True (the trial holds it) if one is certified.
    #[allow(clippy::too_many_arguments)]
    fn find_backup(
        &mut self,
        arm: &ArmModel,
        q: &[f64],
        first: &[f64],
        obstacles: &[Obstacle],
        limits: &Limits,
        dt: f64,
        full: bool,
    ) -> bool {
        let cap = self.longest_backup(dt);
        if !self.brake(first, limits, dt, cap) {
            return false;
        }
        if self.certify(arm, q, first, obstacles, limits, dt) {
            return true;
        }
        // Where braking stops (`certify` set the trial's end); a move is appended after
        // the braking steps, which stay in the trial.
        let braking = self.trial.len;
        self.braking = braking;
        self.stop.copy_from_slice(&self.trial.end);
        let attempts = if full { PUSHES.len() + 4 } else { 1 };
        for attempt in 0..attempts {
            let aimed = match attempt {
                0 if self.has_committed => {
                    self.target.copy_from_slice(&self.committed.end);
                    true
                }
                0 => false,
                1 => {
                    // Folded where it stands: the base kept, every further link folded
                    // back on the one before (the arm compact along its first link).
                    self.target.copy_from_slice(&self.stop);
                    for (j, v) in self.target.iter_mut().enumerate().skip(1) {
                        *v = if j % 2 == 1 { FOLD } else { -FOLD };
                    }
                    true
                }
                2 | 3 => self.away_target(obstacles, attempt == 2),
                k => self.push_target(arm, obstacles, PUSHES[k - 4]),
            };
            if aimed
                && self.append_move(arm, obstacles, limits, dt, braking, cap)
                && self.certify(arm, q, first, obstacles, limits, dt)
            {
                return true;
            }
        }
        false
    }

    /// [`find_backup`](Self::find_backup) after the step held in `self.first`, lent out
    /// for the search (which needs `self` mutably) and put back.
    fn find_backup_after_first(
        &mut self,
        arm: &ArmModel,
        q: &[f64],
        obstacles: &[Obstacle],
        limits: &Limits,
        dt: f64,
        full: bool,
    ) -> bool {
        let first = std::mem::take(&mut self.first);
        let found = self.find_backup(arm, q, &first, obstacles, limits, dt, full);
        self.first = first;
        found
    }

    /// The trial := every joint braking at its full rate from `first` until all rest;
    /// false if that takes more than `cap` steps.
    fn brake(&mut self, first: &[f64], limits: &Limits, dt: f64, cap: usize) -> bool {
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
    fn away_target(&mut self, obstacles: &[Obstacle], half: bool) -> bool {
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
    fn push_target(&mut self, arm: &ArmModel, obstacles: &[Obstacle], distance: f64) -> bool {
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

    /// The obstacle's predicted path from `t` on, as far as the arm can reach: from its
    /// centre at `t` to where it leaves the disc of radius `reach` around the base.
    fn path(&self, o: &Obstacle, t: f64, reach: f64) -> (Vector2<f64>, Vector2<f64>) {
        let from = o.center + o.velocity * (t + self.age);
        let speed = o.velocity.norm();
        let to = if speed > 0.0 {
            from + o.velocity / speed * (from.norm() + reach + o.radius + 1.0)
        } else {
            from
        };
        (from, to)
    }

    /// Appends to the trial's `braking` steps a rest-to-rest move from where they stop to
    /// `self.target` (clamped into the position limits), on the profile of
    /// `rest_to_rest`: φ_j = (2/K)·sin²(π(j + ½)/K), in the fewest steps that keep the
    /// velocity, acceleration and link-speed limits; false if it does not fit in `cap`,
    /// or if the target cannot rest clear when the move ends (the cheapest test first:
    /// most retreats fail it, and then the move is not written).
    fn append_move(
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
        for j in 0..k {
            let s = (std::f64::consts::PI * (j as f64 + 0.5) / k as f64).sin();
            let phi = 2.0 / k as f64 * s * s;
            let row = (braking + j) * n;
            for i in 0..n {
                let d = self.target[i] - self.stop[i];
                self.trial.rates[row + i] = d * phi / dt;
            }
        }
        self.trial.len = braking + k;
        self.profiled = true;
        true
    }

    /// An upper bound on S(Φ) = `max_point_speed`(pose(stop + d·Φ), d) over Φ ∈ [0, 1],
    /// d = target − stop: the fastest point's speed per unit of profile rate anywhere on
    /// the straight joint-space path of the move. S is Lipschitz in Φ with constant
    /// C = Σ_k c_k²·L_k (link k turns at c_k = Σ_{i≤k} d_i per unit of Φ, and its term in a
    /// point's velocity, c_k·L_k·u_k⊥, changes at c_k²·L_k), so between samples a and b it is
    /// at most (S_a + S_b)/2 + C·(b − a)/2. The interval with the largest such bound is
    /// halved until its bound is within 1 % of the largest sample (at most
    /// [`PATH_SAMPLES`] forward kinematics instead of one per step of the move).
    fn path_speed_bound(&mut self, arm: &ArmModel) -> f64 {
        let n = self.n;
        let mut c = 0.0;
        let mut lipschitz = 0.0;
        for i in 0..n {
            self.rate[i] = self.target[i] - self.stop[i];
            c += self.rate[i];
            lipschitz += c * c * arm.link_lengths[i];
        }
        // (Φ, S) sorted by Φ.
        let mut samples = [(0.0f64, 0.0f64); PATH_SAMPLES];
        let mut len = 0;
        for m in 0..=4 {
            let phi = m as f64 / 4.0;
            samples[len] = (phi, self.unit_speed_at(arm, phi));
            len += 1;
        }
        loop {
            let top = samples[..len].iter().fold(0.0f64, |a, s| a.max(s.1));
            let (mut worst, mut at) = (top, usize::MAX);
            for w in 0..len - 1 {
                let ((a, sa), (b, sb)) = (samples[w], samples[w + 1]);
                let bound = 0.5 * (sa + sb) + 0.5 * lipschitz * (b - a);
                if bound > worst {
                    (worst, at) = (bound, w);
                }
            }
            if at == usize::MAX || worst <= top * 1.01 || len == PATH_SAMPLES {
                // Rounding of the samples' arithmetic (relative 1e-15) is within the 1e-9.
                return worst * (1.0 + 1e-9);
            }
            let mid = 0.5 * (samples[at].0 + samples[at + 1].0);
            samples.copy_within(at + 1..len, at + 2);
            samples[at + 1] = (mid, self.unit_speed_at(arm, mid));
            len += 1;
        }
    }

    /// S(Φ) of [`path_speed_bound`](Self::path_speed_bound), with d in `self.rate`.
    fn unit_speed_at(&mut self, arm: &ArmModel, phi: f64) -> f64 {
        for i in 0..self.n {
            self.first_pose[i] = self.stop[i] + self.rate[i] * phi;
        }
        forward_kinematics(arm, &self.first_pose, &mut self.pose);
        max_point_speed(&self.pose, &self.rate)
    }

    /// Whether the step `first` from `q` followed by the trial is certified: within the
    /// limits at every step, every step sweeping clear of every predicted obstacle, the
    /// resting pose clear of every obstacle's remaining path. Sets the trial's end pose.
    fn certify(
        &mut self,
        arm: &ArmModel,
        q: &[f64],
        first: &[f64],
        obstacles: &[Obstacle],
        limits: &Limits,
        dt: f64,
    ) -> bool {
        let n = self.n;
        let len = self.trial.len;
        // States: q, after `first`, after every trial step.
        self.states[..n].copy_from_slice(q);
        for k in 0..=len {
            let rates = if k == 0 {
                first
            } else {
                &self.trial.rates[(k - 1) * n..k * n]
            };
            let (done, next) = self.states.split_at_mut((k + 1) * n);
            for ((x, from), v) in next[..n].iter_mut().zip(&done[k * n..]).zip(rates) {
                *x = from + v * dt;
            }
        }
        let end = (len + 1) * n;
        self.trial.end.copy_from_slice(&self.states[end..end + n]);
        // The cheapest test first: where it rests.
        let until = self.until(dt);
        if !self.rests_clear(
            arm,
            false,
            obstacles,
            (len + 1) as f64 * dt,
            until,
            TOLERANCE,
        ) || !self.within_limits(arm, first, limits, dt)
        {
            return false;
        }
        // The first step alone, exactly; then the trial in groups.
        if !self.sweeps_clear(arm, 0, 1, obstacles, dt) {
            return false;
        }
        // A group that is not clear is halved (the deviation from the straight step
        // shrinks as the square of its length), down to single steps, which are exact.
        let group = len.div_ceil(CHUNKS).max(1);
        let mut a = 1;
        while a <= len {
            let b = (a + group).min(len + 1);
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
                    return false;
                }
                let mid = x + (y - x) / 2;
                stack[top] = (mid, y);
                stack[top + 1] = (x, mid);
                top += 2;
            }
            a = b;
        }
        true
    }

    /// Velocity, acceleration (from `first` on, and to rest), position and link-speed
    /// limits of the trial (trial step k goes from state k + 1 to state k + 2).
    fn within_limits(&mut self, arm: &ArmModel, first: &[f64], limits: &Limits, dt: f64) -> bool {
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
        let start = &self.states[a * n..(a + 1) * n];
        for s in a + 1..b {
            let steps = (s - a) as f64;
            let state = &self.states[s * n..(s + 1) * n];
            for i in 0..n {
                let chord = start[i] + self.rate[i] * steps * dt;
                self.worst[i] = self.worst[i].max((state[i] - chord).abs());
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
    fn grown(&self, t: f64) -> f64 {
        self.config.growth * (t + self.age) + self.config.margin
    }

    /// How long the trial need stay clear, if its guarantee expires [s from now].
    fn until(&self, dt: f64) -> Option<f64> {
        self.trial
            .expires_at
            .map(|e| e.saturating_sub(self.tick) as f64 * dt)
    }

    /// Whether the trial's resting pose (or the target, with `at_target`), taken at `t`,
    /// is clear by more than `tolerance` of every obstacle's remaining predicted path
    /// (exact with exact predictions: a straight ray; the radius is the prediction's at
    /// `t`), or, with `until`, of its path from `t` to `until` (the radius the prediction's
    /// at `until`; nothing to check if `until` ≤ `t`).
    fn rests_clear(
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
}

/// `out` := the step that brakes every joint from `prev` as hard as its acceleration limit
/// allows, within the step bounds `[lo, hi]`.
fn braking_step(
    prev: &[f64],
    limits: &Limits,
    (lo, hi): (&[f64], &[f64]),
    dt: f64,
    out: &mut [f64],
) {
    for (i, v) in out.iter_mut().enumerate() {
        let dv = limits.dv(i, dt);
        *v = (prev[i] - prev[i].clamp(-dv, dv)).clamp(lo[i], hi[i]);
    }
}

/// The closest points of segments a–b and c–d (the first on a–b); where they cross, the
/// crossing (twice).
fn closest_between(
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// What `within_limits` no longer checks inside a move holds at every step, judged
        /// the slow way: each step's rate against the velocity limit, each change against
        /// the acceleration limit, each state inside the position limits, and the fastest
        /// point's speed by forward kinematics at the step's start pose.
        #[test]
        fn a_rest_to_rest_move_keeps_every_limit_at_every_step(
            n in 2usize..10,
            seed in proptest::collection::vec(
                (0.2f64..1.5, -3.0f64..3.0, -6.0f64..6.0, 0.3f64..3.0), 10),
            link_speed in 0.2f64..3.0,
            dt in prop::sample::select(vec![0.002, 0.01, 0.05]),
        ) {
            let seed = &seed[..n];
            let arm = ArmModel::new(
                seed.iter().map(|s| s.0).collect(),
                vec![crate::arm::JointLimits::default(); n],
            )
            .unwrap();
            let limits = Limits {
                velocity: Some(vec![1.5; n]),
                position: Some(vec![(-3.0, 3.0); n]),
                acceleration: Some(seed.iter().map(|s| s.3).collect()),
                link_speed: Some(link_speed),
            };
            let config = Prediction { horizon: 60.0, growth: 0.0, margin: 0.0, plan_interval: 0.0 };
            let mut g = Gatekeeper::new(&arm, config, 0);
            g.stop.copy_from_slice(&seed.iter().map(|s| s.1).collect::<Vec<_>>());
            g.target.copy_from_slice(&seed.iter().map(|s| s.2).collect::<Vec<_>>());
            let cap = g.longest_backup(dt);
            prop_assume!(g.append_move(&arm, &[], &limits, dt, 0, cap));
            prop_assert!(g.profiled);
            let (len, v) = (g.trial.len, limits.velocity.as_ref().unwrap());
            let (p, a) = (limits.position.as_ref().unwrap(), limits.acceleration.as_ref().unwrap());
            let mut q = g.stop.clone();
            let mut pose = ArmPose::new(n);
            for k in 0..=len {
                let rate: Vec<f64> = (0..n)
                    .map(|i| if k < len { g.trial.rates[k * n + i] } else { 0.0 })
                    .collect();
                for i in 0..n {
                    let before = if k == 0 { 0.0 } else { g.trial.rates[(k - 1) * n + i] };
                    prop_assert!((rate[i] - before).abs() <= a[i] * dt * (1.0 + 1e-9));
                    prop_assert!(rate[i].abs() <= v[i] * (1.0 + 1e-9));
                }
                forward_kinematics(&arm, &q, &mut pose);
                let speed = max_point_speed(&pose, &rate);
                prop_assert!(speed <= link_speed * (1.0 + 1e-9), "step {k}: {speed} > {link_speed}");
                for i in 0..n {
                    q[i] += rate[i] * dt;
                    prop_assert!(q[i] >= p[i].0 - 1e-9 && q[i] <= p[i].1 + 1e-9, "joint {i} at {}", q[i]);
                }
            }
            // It arrives where it was sent (the target, within the position limits).
            for (x, t) in q.iter().zip(&g.target) {
                prop_assert!((x - t).abs() < 1e-9, "ends at {x}, not {t}");
            }
        }
    }
}
