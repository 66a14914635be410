//! Certified swept clearance over one control step.
//!
//! During a step the joint angles move linearly, q(t) = q + q̇·t for t ∈ [0, dt], and every
//! obstacle's centre moves linearly, c(t) = c + v·t. A link is a capsule: the segment from
//! its joint to the next, thickened by `link_radius`. The clearance of link i to obstacle k
//! at time t is `dist(c_k(t), segment_i(t)) − radius_k − link_radius`.
//!
//! [`SweptClearance::check`] returns, for every (obstacle, link) pair, a lower bound on that
//! clearance over the whole step which is never optimistic (a certificate) and, wherever
//! the clearance can come within the caller's cutoff, within a tolerance of the true
//! minimum. The argument is in `docs/swept-clearance.md` and the search in
//! `src/swept/search.rs`; in short:
//!
//! - every point of link i moves at most `Σ_{m≤i} l_m·|ω_m|` fast (ω_m the absolute angular
//!   rate of link m, the sum of q̇ up to it), so on an interval the distance is at least
//!   where the two cones from its end values meet (a Lipschitz bound);
//! - the distance to a segment is a convex function of the centre's position in the link's
//!   frame, so it lies above its tangent there; with a bound on the centre's acceleration in
//!   that rotating frame this gives a quadratic lower bound from each end of an interval,
//!   tight to O(h²);
//! - best-first branch and bound bisects the interval of smallest bound until every
//!   remaining bound is within the tolerance of the smallest sampled clearance;
//! - where a touch is possible but not seen (bound ≤ 0 < sampled) it keeps bisecting, and a
//!   winding-number test proves a crossing of the obstacle centre through the link (the case
//!   of a point obstacle, whose sampled distance is never exactly 0).

mod search;

use std::collections::BinaryHeap;

use nalgebra::Vector2;

use crate::arm::ArmModel;
use crate::error::Error;
use crate::geometry::Obstacle;
use crate::kinematics::ArmPose;
use search::{closest_on_segment, Interval, PairSpec, Sample, Slot, Step, NO_TICK};

/// Poses kept per call besides the step's start and end (reused round robin).
const CACHED_POSES: usize = 32;
/// Obstacles the pair buffer holds before it has to grow.
const RESERVED_OBSTACLES: usize = 8;
/// Rounding allowance per metre of coordinate size [m/m]: the forward kinematics of a
/// 128-joint arm is good to ~1e-13 of its reach, so 1e-10 keeps the bound a bound.
const ROUNDING: f64 = 1e-10;

/// How hard [`SweptClearance::check`] works and on what geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweptOptions {
    /// Half-thickness of every link [m]: clearance is measured to the capsule's surface.
    pub link_radius: f64,
    /// How far the certified bound may lie below the true minimum on a refined pair [m].
    pub tolerance: f64,
    /// Pairs whose clearance is certainly above this over the step are not refined: their
    /// lower bound is only known to exceed it [m]. `f64::INFINITY` refines every pair.
    pub cutoff: f64,
    /// Shortest time interval bisected, as a fraction of `dt`: below it a possible touch
    /// that no sample shows stays undecided ([`Contact::Grazing`]).
    pub resolution: f64,
    /// Clearance evaluations per pair, at most; beyond them the bound stays valid but may
    /// be looser than `tolerance` (`converged = false`).
    pub max_samples: usize,
}

impl Default for SweptOptions {
    fn default() -> Self {
        Self {
            link_radius: 0.0,
            tolerance: 1e-3,
            cutoff: f64::INFINITY,
            resolution: 1e-6,
            max_samples: 1000,
        }
    }
}

/// Whether a link touches an obstacle during the step. Ordered by severity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Contact {
    /// The certified lower bound is above 0: no touch.
    Clear,
    /// A touch cannot be excluded, but none was shown: the lower bound is ≤ 0 and every
    /// sample is clear, down to the time resolution. The true minimum lies in
    /// `[lower, sampled]`, a band of width about `speed · resolution · dt / 2`.
    Grazing,
    /// Certainly touching: a sampled clearance is ≤ 0, or the obstacle's centre provably
    /// crossed the link's segment.
    Touching,
}

impl Contact {
    /// Whether this counts as a collision: a touch that could not be excluded.
    ///
    /// # Examples
    /// ```
    /// use arm8r::Contact;
    /// assert!(!Contact::Clear.is_collision());
    /// assert!(Contact::Grazing.is_collision() && Contact::Touching.is_collision());
    /// ```
    pub fn is_collision(self) -> bool {
        self != Contact::Clear
    }
}

/// The swept clearance of one link to one obstacle over the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairClearance {
    /// Index of the obstacle in the slice given to [`SweptClearance::check`].
    pub obstacle: usize,
    /// Link (0-based).
    pub link: usize,
    /// Certified lower bound on the clearance over the step [m].
    pub lower: f64,
    /// The smallest clearance found at a sampled instant: an upper bound on the true
    /// minimum [m]. For a proven crossing, `−(radius + link_radius)`, its exact value.
    pub sampled: f64,
    /// When `sampled` occurs, from the start of the step [s]. For a proven crossing, the
    /// middle of a bracket that holds the crossing and is short enough that no link point
    /// moves more than `tolerance` relative to the obstacle within it.
    pub t: f64,
    /// Whether they touch.
    pub contact: Contact,
    /// Not refined: certainly farther than the cutoff, `lower` is a coarse bound above it.
    pub skipped: bool,
    /// Refined to the tolerance: `sampled − lower ≤ tolerance` (or a proven crossing).
    pub converged: bool,
    /// Clearance evaluations spent on this pair.
    pub samples: usize,
}

/// The result of one [`SweptClearance::check`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweptReport {
    /// Certified lower bound on the smallest clearance of any link to any obstacle over the
    /// step [m]; `+∞` with no obstacles.
    pub lower: f64,
    /// The smallest sampled clearance of any pair (an upper bound on the true minimum) [m].
    pub sampled: f64,
    /// The worst pair: most severe contact, then smallest lower bound. `None` without
    /// obstacles.
    pub worst: Option<PairClearance>,
    /// The most severe contact of any pair.
    pub contact: Contact,
    /// Every pair that was refined reached the tolerance.
    pub converged: bool,
    /// Clearance evaluations in all.
    pub samples: usize,
}

/// Reusable buffers for the swept clearance of an arm of a fixed number of joints: build
/// once, call [`check`](Self::check) every step; a call allocates nothing once the buffers
/// have seen as many obstacles and as large a `max_samples` as it needs (8 obstacles and the
/// default `max_samples` are reserved by [`new`](Self::new)).
///
/// # Examples
/// A link sweeping across a point obstacle between the two ends of the step: both end poses
/// are 0.19 m clear, but the link passes through the point halfway.
/// ```
/// use arm8r::{ArmModel, Contact, Obstacle, SweptClearance, SweptOptions};
/// let arm = ArmModel::uniform(2, 1.0, 1.5).unwrap();
/// let mut swept = SweptClearance::new(2);
/// let obstacles = [Obstacle::point(1.5, 0.0, 0.3)];
/// // The outer link turns from −0.4 to +0.4 rad about (1, 0): its middle passes y = 0.
/// let r = swept
///     .check(&arm, &[0.0, -0.4], &[0.0, 8.0], 0.1, &obstacles, &SweptOptions::default())
///     .unwrap();
/// assert_eq!(r.contact, Contact::Touching);
/// assert!(r.lower <= 0.0);
/// let worst = r.worst.unwrap();
/// assert_eq!(worst.link, 1);
/// assert!((worst.t - 0.05).abs() < 1e-3);
/// ```
#[derive(Debug, Clone)]
pub struct SweptClearance {
    dof: usize,
    /// Absolute angular rate of each link [rad/s].
    omega: Vec<f64>,
    /// `lead[i]`: speed bound of joint i's point, Σ_{m<i} l_m·|ω_m| (N+1 entries) [m/s].
    lead: Vec<f64>,
    /// `lead_accel[i]`: acceleration bound of joint i's point, Σ_{m<i} l_m·ω_m² [m/s²].
    lead_accel: Vec<f64>,
    /// Scratch for q + q̇·t.
    q_t: Vec<f64>,
    /// Slot 0: the step's start; slot 1: its end; then a round-robin cache.
    slots: Vec<Slot>,
    /// The sample tick each slot holds, [`NO_TICK`] if none: apart from the slots, so
    /// that finding a cached sample scans one short array.
    ticks: Vec<u64>,
    next_slot: usize,
    samples: Vec<Sample>,
    heap: BinaryHeap<Interval>,
    pairs: Vec<PairClearance>,
    /// The configuration and link lengths slot 0's pose belongs to, while `start_known`:
    /// a check from the same start (the filter's candidates, a pose handed over by
    /// [`seed_start`](Self::seed_start)) needs no forward kinematics for it.
    start_q: Vec<f64>,
    start_lengths: Vec<f64>,
    start_known: bool,
}

impl SweptClearance {
    /// Buffers for an arm of `dof` joints.
    pub fn new(dof: usize) -> Self {
        Self::with_obstacles(dof, RESERVED_OBSTACLES)
    }

    /// Buffers for an arm of `dof` joints and up to `obstacles` obstacles without growing
    /// (the pipeline reserves [`MAX_OBSTACLES`](crate::MAX_OBSTACLES)).
    ///
    /// # Examples
    /// ```
    /// let swept = arm8r::SweptClearance::with_obstacles(8, arm8r::MAX_OBSTACLES);
    /// assert!(swept.pairs().is_empty());
    /// ```
    pub fn with_obstacles(dof: usize, obstacles: usize) -> Self {
        let max = SweptOptions::default().max_samples;
        let slot = Slot {
            pose: ArmPose::new(dof),
            vel: vec![Vector2::zeros(); dof + 1],
            vel_ready: false,
        };
        Self {
            dof,
            omega: vec![0.0; dof],
            lead: vec![0.0; dof + 1],
            lead_accel: vec![0.0; dof + 1],
            q_t: vec![0.0; dof],
            slots: vec![slot; CACHED_POSES + 2],
            ticks: vec![NO_TICK; CACHED_POSES + 2],
            next_slot: 2,
            samples: Vec::with_capacity(max + 2),
            heap: BinaryHeap::with_capacity(max + 4),
            pairs: Vec::with_capacity(dof * obstacles),
            start_q: vec![0.0; dof],
            start_lengths: vec![0.0; dof],
            start_known: false,
        }
    }

    /// Hands over the pose of the step's start: `pose` is `forward_kinematics(arm, q)`,
    /// computed by the caller, and the next checks from `q` on `arm` use it instead of
    /// computing it again. The result is the same to the bit (the swept check's own pose
    /// at time 0 is forward kinematics of q + q̇·0 = q).
    ///
    /// # Examples
    /// ```
    /// use arm8r::{forward_kinematics, ArmModel, ArmPose, Obstacle, SweptClearance, SweptOptions};
    /// let arm = ArmModel::uniform(2, 1.0, 1.5).unwrap();
    /// let q = [0.0, -0.4];
    /// let mut pose = ArmPose::new(2);
    /// forward_kinematics(&arm, &q, &mut pose);
    /// let obstacles = [Obstacle::point(1.5, 0.0, 0.3)];
    /// let opts = SweptOptions::default();
    /// let mut plain = SweptClearance::new(2);
    /// let want = plain.check(&arm, &q, &[0.0, 8.0], 0.1, &obstacles, &opts).unwrap();
    /// let mut seeded = SweptClearance::new(2);
    /// seeded.seed_start(&arm, &q, &pose);
    /// let got = seeded.check(&arm, &q, &[0.0, 8.0], 0.1, &obstacles, &opts).unwrap();
    /// assert_eq!(got, want);
    /// ```
    pub fn seed_start(&mut self, arm: &ArmModel, q: &[f64], pose: &ArmPose) {
        if q.len() != self.dof || arm.dof() != self.dof || pose.dof() != self.dof {
            self.start_known = false;
            return;
        }
        self.slots[0].pose.copy_from(pose);
        self.remember_start(arm, q);
    }

    /// Records that slot 0 holds the pose of `q` on `arm`.
    fn remember_start(&mut self, arm: &ArmModel, q: &[f64]) {
        self.start_q.copy_from_slice(q);
        self.start_lengths.copy_from_slice(&arm.link_lengths);
        self.start_known = true;
    }

    /// Whether slot 0 holds the pose of `q` on `arm` (the same bits).
    fn start_is(&self, arm: &ArmModel, q: &[f64]) -> bool {
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        self.start_known && same(&self.start_q, q) && same(&self.start_lengths, &arm.link_lengths)
    }

    /// Every (obstacle, link) pair of the last [`check`](Self::check), obstacle-major:
    /// `pairs()[k * dof + i]` is link i against obstacle k.
    pub fn pairs(&self) -> &[PairClearance] {
        &self.pairs
    }

    /// The swept clearance of every link of `arm` to every obstacle while the joints move
    /// from `q` to `q + qdot·dt` and each obstacle moves by `velocity·dt`.
    ///
    /// Errors name the offending input: a length that does not match the arm, a number that
    /// is not finite, a negative `dt`, an invalid obstacle or option.
    ///
    /// # Examples
    /// A disc closing in on a still arm: the minimum is at the end of the step, 0.05 m.
    /// With a cutoff, pairs that cannot come that close are settled by one distance.
    /// ```
    /// use arm8r::{ArmModel, Contact, Obstacle, SweptClearance, SweptOptions};
    /// let arm = ArmModel::uniform(3, 1.0, 1.5).unwrap();
    /// let mut swept = SweptClearance::new(3);
    /// let mut disc = Obstacle::disc(2.5, 0.3, 0.1, 0.3); // 0.2 m above link 3
    /// disc.velocity = nalgebra::Vector2::new(0.0, -1.5);
    /// let opts = SweptOptions { cutoff: 0.3, ..SweptOptions::default() };
    /// let r = swept.check(&arm, &[0.0; 3], &[0.0; 3], 0.1, &[disc], &opts).unwrap();
    /// assert_eq!(r.contact, Contact::Clear);
    /// assert!(r.lower <= 0.05 && r.lower > 0.05 - opts.tolerance);
    /// assert!((r.worst.unwrap().t - 0.1).abs() < 1e-12);
    /// // Link 1 (x from 0 to 1) is 1.5 m away: skipped; link 3 was refined.
    /// assert!(swept.pairs()[0].skipped && !swept.pairs()[2].skipped);
    /// ```
    pub fn check(
        &mut self,
        arm: &ArmModel,
        q: &[f64],
        qdot: &[f64],
        dt: f64,
        obstacles: &[Obstacle],
        opts: &SweptOptions,
    ) -> Result<SweptReport, Error> {
        self.validate(arm, q, qdot, dt, obstacles, opts)?;
        self.prepare(arm, qdot, opts);
        let step = Step { arm, q, qdot, dt };
        self.ticks[1..].fill(NO_TICK);
        if self.start_is(arm, q) {
            // The velocities are the new q̇'s.
            self.ticks[0] = 0;
            self.slots[0].vel_ready = false;
        } else {
            self.fill_slot(0, 0, &step);
            self.remember_start(arm, q);
        }
        self.pairs.clear();
        let mut report = SweptReport::empty();
        let reach = arm.reach();
        for (k, o) in obstacles.iter().enumerate() {
            let v = o.velocity.norm();
            let margin = ROUNDING * (1.0 + reach + o.center.norm() + v * dt);
            let offset = o.radius + opts.link_radius;
            for link in 0..self.dof {
                // The cheapest test first, on most pairs the only one: the distance at the
                // start (slot 0) less the most the link can close in.
                let (a, b) = self.slots[0].pose.link(link);
                let d0 = closest_on_segment(o.center, a, b).1;
                let speed_bound = self.lead[link + 1] + v;
                let mut pair = PairClearance {
                    obstacle: k,
                    link,
                    lower: d0 - speed_bound * dt - margin - offset,
                    sampled: d0 - offset,
                    t: 0.0,
                    contact: Contact::Clear,
                    skipped: true,
                    converged: false,
                    samples: 1,
                };
                if pair.lower <= opts.cutoff {
                    let spec = PairSpec {
                        obstacle: o,
                        link,
                        length: arm.link_lengths[link],
                        offset,
                        omega: self.omega[link].abs(),
                        joint_speed: self.lead[link] + v,
                        joint_accel: self.lead_accel[link],
                        speed_bound,
                        accel_bound: self.lead_accel[link + 1],
                        margin,
                    };
                    self.refine(&step, &spec, opts, &mut pair);
                }
                report.add(&pair);
                self.pairs.push(pair);
            }
        }
        Ok(report)
    }

    fn validate(
        &self,
        arm: &ArmModel,
        q: &[f64],
        qdot: &[f64],
        dt: f64,
        obstacles: &[Obstacle],
        opts: &SweptOptions,
    ) -> Result<(), Error> {
        let n = self.dof;
        if arm.dof() != n {
            return Err(Error::input(
                "arm",
                format!(
                    "the checker was built for {n} joints, the arm has {}",
                    arm.dof()
                ),
            ));
        }
        for (field, v) in [("q", q), ("qdot", qdot)] {
            if v.len() != n {
                return Err(Error::input(
                    field,
                    format!("expected {n} values, got {}", v.len()),
                ));
            }
            if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(Error::input(
                    field,
                    format!("value {i} must be finite, got {x}"),
                ));
            }
        }
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(Error::input(
                "dt",
                format!("must be finite and ≥ 0, got {dt}"),
            ));
        }
        if let Some((k, o)) = obstacles.iter().enumerate().find(|(_, o)| !o.is_valid()) {
            return Err(Error::input(
                "obstacles",
                format!("obstacle {k} must be finite with radii ≥ 0, got {o:?}"),
            ));
        }
        let lr = opts.link_radius;
        let checks = [
            (
                "link_radius",
                lr,
                lr.is_finite() && lr >= 0.0,
                "finite and ≥ 0",
            ),
            (
                "tolerance",
                opts.tolerance,
                opts.tolerance.is_finite() && opts.tolerance > 0.0,
                "finite and > 0",
            ),
            (
                "cutoff",
                opts.cutoff,
                opts.cutoff >= 0.0,
                "≥ 0 (may be infinite)",
            ),
            (
                "resolution",
                opts.resolution,
                opts.resolution > 0.0 && opts.resolution <= 1.0,
                "in (0, 1]",
            ),
        ];
        if let Some((name, v, _, want)) = checks.iter().find(|c| !c.2) {
            return Err(Error::input(*name, format!("must be {want}, got {v}")));
        }
        if opts.max_samples < 2 {
            return Err(Error::input(
                "max_samples",
                format!("must be at least 2, got {}", opts.max_samples),
            ));
        }
        Ok(())
    }

    /// Rates and speed bounds of the step; grows the search buffers if `max_samples` does.
    fn prepare(&mut self, arm: &ArmModel, qdot: &[f64], opts: &SweptOptions) {
        let mut w = 0.0;
        for (i, (&v, &l)) in qdot.iter().zip(&arm.link_lengths).enumerate() {
            w += v;
            self.omega[i] = w;
            self.lead[i + 1] = self.lead[i] + l * w.abs();
            self.lead_accel[i + 1] = self.lead_accel[i] + l * w * w;
        }
        let need = opts.max_samples + 2;
        if self.samples.capacity() < need {
            self.samples.reserve(need);
            self.heap.reserve(need + 2);
        }
    }
}

impl SweptReport {
    /// The report of no pairs (the safety stage's report of a step with no obstacle).
    pub(crate) const fn empty() -> Self {
        Self {
            lower: f64::INFINITY,
            sampled: f64::INFINITY,
            worst: None,
            contact: Contact::Clear,
            converged: true,
            samples: 0,
        }
    }

    /// Takes pair `p` into the report.
    fn add(&mut self, p: &PairClearance) {
        self.lower = self.lower.min(p.lower);
        self.sampled = self.sampled.min(p.sampled);
        self.contact = self.contact.max(p.contact);
        self.converged &= p.skipped || p.converged;
        self.samples += p.samples;
        let worse = match &self.worst {
            None => true,
            Some(w) => (p.contact, -p.lower) > (w.contact, -w.lower),
        };
        if worse {
            self.worst = Some(*p);
        }
    }
}
