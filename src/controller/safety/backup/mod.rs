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

use super::planner::{plan_motion, Forecast, PlanLimits, Rest, PLAN_STREAM};
use super::TOLERANCE;
use crate::arm::ArmModel;
use crate::controller::stages::Limits;
use crate::geometry::Obstacle;
use crate::kinematics::ArmPose;
use crate::swept::SweptClearance;

mod clearance;
mod path_speed;
mod retreat;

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
/// Samples a move's link-speed bound may take, at most.
const PATH_SAMPLES: usize = 48;
/// Retreats the short list tries after braking: to the committed backup's pose, folded,
/// away from the paths (two), pushed along the clearance gradient (one per distance).
const RETREATS: usize = PUSHES.len() + 4;
/// The kinds of backup certified (their hot steps): braking, each retreat of the short
/// list, a planned one, the rest of the committed one.
const SLOT_BRAKING: usize = 0;
const SLOT_RETREAT: usize = 1;
const SLOT_PLANNED: usize = SLOT_RETREAT + RETREATS;
const SLOT_COMMITTED: usize = SLOT_PLANNED + 1;
const SLOTS: usize = SLOT_COMMITTED + 1;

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
    /// A move's joint offsets, target − stop [rad].
    offset: Vec<f64>,
    /// The move profiles of the last few lengths.
    profiles: retreat::Profiles,
    /// The buffers of a move's link-speed bound.
    path_speed: path_speed::PathSpeed,
    /// Each joint's largest deviation from a group's chord [rad].
    worst: Vec<f64>,
    /// Steps of the current trial that brake (the rest is a move checked when written).
    braking: usize,
    /// Whether the steps after `braking` are a rest-to-rest move of `append_move`, within
    /// the velocity, acceleration and position limits by construction.
    profiled: bool,
    /// Rows of the trial written, while `profiled`: a move's rows are written as far as
    /// they are checked (most moves tried fail early), from `offset` and the profile
    /// `move_profile` of `profiles`.
    move_written: usize,
    move_profile: usize,
    /// While `find_backup` tries its retreats: the last of the states `0..=braked_states`
    /// braking's `certify` integrated, which every retreat after it shares (q, the first
    /// step, the braking steps); 0 otherwise.
    braked_states: usize,
    /// Backups certified and steps certified over the stage's life (figures).
    pub certified: usize,
    /// Steps since the last planning search (it may run again after the interval).
    since_plan: usize,
    /// Planning searches run, and backups they found that were certified (figures).
    pub plans: usize,
    pub planned: usize,
    /// Gate calls so far (the clock of `expires_at`).
    tick: usize,
    /// Per kind of backup, the step (on the clock of `tick`) where it last failed.
    hot: [usize; SLOTS],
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
            offset: vec![0.0; n],
            profiles: retreat::Profiles::new(RETREATS),
            path_speed: path_speed::PathSpeed::new(n),
            worst: vec![0.0; n],
            braking: 0,
            profiled: false,
            move_written: 0,
            move_profile: 0,
            braked_states: 0,
            certified: 0,
            since_plan: usize::MAX,
            plans: 0,
            planned: 0,
            tick: 0,
            hot: [0; SLOTS],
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
            let ok = self.certify(arm, q, &first, obstacles, limits, dt, SLOT_COMMITTED);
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
        let found = found && self.certify(arm, q, &first, obstacles, limits, dt, SLOT_PLANNED);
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
        if self.certify(arm, q, first, obstacles, limits, dt, SLOT_BRAKING) {
            return true;
        }
        // Where braking stops (`certify` set the trial's end); a move is appended after
        // the braking steps, which stay in the trial.
        let braking = self.trial.len;
        self.braking = braking;
        self.stop.copy_from_slice(&self.trial.end);
        let attempts = if full { RETREATS } else { 1 };
        // Every retreat shares braking's states (q, the first step, the braking steps).
        self.braked_states = braking + 1;
        let mut found = false;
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
                && self.certify(arm, q, first, obstacles, limits, dt, SLOT_RETREAT + attempt)
            {
                found = true;
                break;
            }
        }
        self.braked_states = 0;
        found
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

#[cfg(test)]
mod tests;
