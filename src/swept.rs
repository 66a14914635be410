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
//! minimum. The argument is in `docs/swept-clearance.md`; in short:
//!
//! - every point of link i moves at most `V_i = Σ_{m≤i} l_m·|ω_m|` fast (ω_m the absolute
//!   angular rate of link m, the sum of q̇ up to it), so the distance to an obstacle moving at
//!   |v| changes at most at `L = V_i + |v|`; on an interval [t0, t1] the distance is at least
//!   `(d0 + d1 − L·(t1 − t0))/2`. A sharper L on short intervals comes from the link points'
//!   speeds at both ends and their bounded acceleration `Σ l_m·ω_m²`;
//! - best-first branch and bound bisects the interval of smallest bound until every
//!   remaining bound is within the tolerance of the smallest sampled clearance;
//! - where a touch is possible but not seen (bound ≤ 0 < sampled) it keeps bisecting, and a
//!   winding-number test proves a crossing of the obstacle centre through the link (the case
//!   of a point obstacle, whose sampled distance is never exactly 0).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use nalgebra::Vector2;

use crate::arm::ArmModel;
use crate::error::Error;
use crate::geometry::Obstacle;
use crate::kinematics::{forward_kinematics, ArmPose};

/// Sample times are dyadic fractions of the step, `dt · k / 2^DEPTH`, so the searches of all
/// pairs ask for the same instants and can share one pose per instant.
const DEPTH: u32 = 40;
const FULL: u64 = 1 << DEPTH;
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
    /// When `sampled` occurs, from the start of the step [s].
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

/// One evaluation of a pair's clearance.
#[derive(Debug, Clone, Copy)]
struct Sample {
    tick: u64,
    /// Distance from the obstacle centre to the segment [m].
    d: f64,
    /// Largest speed of a link point relative to the obstacle centre [m/s].
    speed: f64,
    /// Link start and end relative to the obstacle centre.
    ea: Vector2<f64>,
    eb: Vector2<f64>,
}

/// A time interval between two samples with its certified distance bound.
#[derive(Debug, Clone, Copy)]
struct Interval {
    lower: f64,
    lo: usize,
    hi: usize,
}

// A min-heap on `lower` (BinaryHeap is a max-heap, so the order is reversed).
impl Ord for Interval {
    fn cmp(&self, other: &Self) -> Ordering {
        other.lower.total_cmp(&self.lower)
    }
}
impl PartialOrd for Interval {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl PartialEq for Interval {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Interval {}

/// The arm at one sample instant: joint positions and velocities.
#[derive(Debug, Clone)]
struct Slot {
    tick: Option<u64>,
    pose: ArmPose,
    vel: Vec<Vector2<f64>>,
}

/// What a pair's search needs besides the buffers.
struct PairSpec<'a> {
    obstacle: &'a Obstacle,
    link: usize,
    /// Distance the clearance subtracts: obstacle radius plus link radius [m].
    offset: f64,
    /// Speed bound of every link point relative to the centre over the whole step [m/s].
    speed_bound: f64,
    /// Acceleration bound of every link point [m/s²].
    accel_bound: f64,
    /// Rounding allowance [m].
    margin: f64,
}

/// Reusable buffers for the swept clearance of an arm of a fixed number of joints: build
/// once, call [`check`](Self::check) every step; a call allocates nothing once the buffers
/// have seen as many obstacles and as large a `max_samples` as it needs (8 obstacles and the
/// default `max_samples` are reserved by [`new`](Self::new)).
///
/// # Examples
/// A link sweeping across a point obstacle between the two ends of the step: both end poses
/// are 0.2 m clear, but the link passes through the point halfway.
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
/// assert_eq!(r.worst.unwrap().link, 1);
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
    next_slot: usize,
    samples: Vec<Sample>,
    heap: BinaryHeap<Interval>,
    pairs: Vec<PairClearance>,
}

impl SweptClearance {
    /// Buffers for an arm of `dof` joints.
    pub fn new(dof: usize) -> Self {
        let max = SweptOptions::default().max_samples;
        let slot = Slot {
            tick: None,
            pose: ArmPose::new(dof),
            vel: vec![Vector2::zeros(); dof + 1],
        };
        Self {
            dof,
            omega: vec![0.0; dof],
            lead: vec![0.0; dof + 1],
            lead_accel: vec![0.0; dof + 1],
            q_t: vec![0.0; dof],
            slots: vec![slot; CACHED_POSES + 2],
            next_slot: 2,
            samples: Vec::with_capacity(max + 2),
            heap: BinaryHeap::with_capacity(max + 4),
            pairs: Vec::with_capacity(dof * RESERVED_OBSTACLES),
        }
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
        let n = self.dof;
        self.fill_slot(0, 0, arm, q, qdot, dt);
        self.slots[1].tick = None;
        for slot in &mut self.slots[2..] {
            slot.tick = None;
        }
        self.pairs.clear();
        let reach = arm.reach();
        for (k, o) in obstacles.iter().enumerate() {
            let v = o.velocity.norm();
            let margin = ROUNDING * (1.0 + reach + o.center.norm() + v * dt);
            for link in 0..n {
                let spec = PairSpec {
                    obstacle: o,
                    link,
                    offset: o.radius + opts.link_radius,
                    speed_bound: self.lead[link + 1] + v,
                    accel_bound: self.lead_accel[link + 1],
                    margin,
                };
                let mut pair = self.pair(arm, q, qdot, dt, &spec, opts);
                pair.obstacle = k;
                self.pairs.push(pair);
            }
        }
        Ok(self.summary())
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
        let checks = [
            (
                "link_radius",
                opts.link_radius,
                opts.link_radius.is_finite() && opts.link_radius >= 0.0,
            ),
            (
                "tolerance",
                opts.tolerance,
                opts.tolerance.is_finite() && opts.tolerance > 0.0,
            ),
            ("cutoff", opts.cutoff, opts.cutoff >= 0.0),
            (
                "resolution",
                opts.resolution,
                opts.resolution > 0.0 && opts.resolution <= 1.0,
            ),
        ];
        if let Some((name, v, _)) = checks.iter().find(|c| !c.2) {
            let want = match *name {
                "cutoff" => "≥ 0 (may be infinite)",
                "resolution" => "in (0, 1]",
                "tolerance" => "finite and > 0",
                _ => "finite and ≥ 0",
            };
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

    /// Fills slot `s` with the arm at sample `tick`: forward kinematics of q + q̇·t, and each
    /// joint's velocity Σ_{m<i} ω_m·ẑ×(p_{m+1} − p_m).
    fn fill_slot(&mut self, s: usize, tick: u64, arm: &ArmModel, q: &[f64], qdot: &[f64], dt: f64) {
        let t = time_of(tick, dt);
        for ((qt, &qi), &vi) in self.q_t.iter_mut().zip(q).zip(qdot) {
            *qt = qi + vi * t;
        }
        let slot = &mut self.slots[s];
        forward_kinematics(arm, &self.q_t, &mut slot.pose);
        slot.vel[0] = Vector2::zeros();
        for m in 0..self.dof {
            let r = slot.pose.points[m + 1] - slot.pose.points[m];
            slot.vel[m + 1] = slot.vel[m] + self.omega[m] * Vector2::new(-r.y, r.x);
        }
        slot.tick = Some(tick);
    }

    /// The slot holding the arm at `tick`, computing it if no slot does.
    fn slot_at(&mut self, tick: u64, arm: &ArmModel, q: &[f64], qdot: &[f64], dt: f64) -> usize {
        let fixed = match tick {
            0 => Some(0),
            FULL => Some(1),
            _ => None,
        };
        if let Some(s) = fixed {
            if self.slots[s].tick != Some(tick) {
                self.fill_slot(s, tick, arm, q, qdot, dt);
            }
            return s;
        }
        if let Some(s) = (2..self.slots.len()).find(|&s| self.slots[s].tick == Some(tick)) {
            return s;
        }
        let s = self.next_slot;
        self.next_slot = if s + 1 < self.slots.len() { s + 1 } else { 2 };
        self.fill_slot(s, tick, arm, q, qdot, dt);
        s
    }

    /// The pair's distance, relative speed bound and relative endpoints at `tick`.
    fn sample(
        &mut self,
        tick: u64,
        spec: &PairSpec<'_>,
        (arm, q, qdot, dt): (&ArmModel, &[f64], &[f64], f64),
    ) -> Sample {
        let s = self.slot_at(tick, arm, q, qdot, dt);
        let slot = &self.slots[s];
        let o = spec.obstacle;
        let c = o.center + o.velocity * time_of(tick, dt);
        let (a, b) = slot.pose.link(spec.link);
        let (va, vb) = (slot.vel[spec.link], slot.vel[spec.link + 1]);
        Sample {
            tick,
            d: point_segment_distance(c, a, b),
            // A link point's velocity is linear along the link, so the farthest from the
            // centre's velocity is at an end.
            speed: (va - o.velocity).norm().max((vb - o.velocity).norm()),
            ea: a - c,
            eb: b - c,
        }
    }

    /// One pair: the early outs, then the search.
    fn pair(
        &mut self,
        arm: &ArmModel,
        q: &[f64],
        qdot: &[f64],
        dt: f64,
        spec: &PairSpec<'_>,
        opts: &SweptOptions,
    ) -> PairClearance {
        let ctx = (arm, q, qdot, dt);
        let s0 = self.sample(0, spec, ctx);
        let mut out = PairClearance {
            obstacle: 0,
            link: spec.link,
            lower: s0.d - spec.speed_bound * dt - spec.margin - spec.offset,
            sampled: s0.d - spec.offset,
            t: 0.0,
            contact: Contact::Clear,
            skipped: true,
            converged: false,
            samples: 1,
        };
        // The most the link can close in, from the start alone: no end pose needed.
        if out.lower > opts.cutoff {
            return out;
        }
        let s1 = self.sample(FULL, spec, ctx);
        out.samples = 2;
        if s1.d < s0.d {
            out.sampled = s1.d - spec.offset;
            out.t = dt;
        }
        let whole = piyavskii(s0.d, s1.d, spec.speed_bound, dt) - spec.margin - spec.offset;
        if whole > opts.cutoff {
            out.lower = whole;
            return out;
        }
        self.search(s0, s1, spec, opts, ctx, &mut out);
        out
    }

    /// Best-first branch and bound over the step for one pair.
    fn search(
        &mut self,
        s0: Sample,
        s1: Sample,
        spec: &PairSpec<'_>,
        opts: &SweptOptions,
        ctx: (&ArmModel, &[f64], &[f64], f64),
        out: &mut PairClearance,
    ) {
        let dt = ctx.3;
        let min_width = ((opts.resolution * FULL as f64) as u64).max(1);
        self.samples.clear();
        self.heap.clear();
        self.samples.push(s0);
        self.samples.push(s1);
        let first = self.interval(0, 1, spec, dt);
        self.heap.push(first);
        let mut best = s0.d.min(s1.d);
        let mut best_tick = if s1.d < s0.d { FULL } else { 0 };
        // Lowest bound of the intervals set aside at the time resolution or sample budget.
        let mut floor = f64::INFINITY;
        let mut crossing = None;
        while let Some(&top) = self.heap.peek() {
            let touch_possible = top.lower <= spec.offset;
            let refine_tolerance = top.lower < best - opts.tolerance;
            let refine_contact = touch_possible && best > spec.offset;
            if !(refine_tolerance || refine_contact) {
                break;
            }
            self.heap.pop();
            let (lo, hi) = (self.samples[top.lo], self.samples[top.hi]);
            if touch_possible && self.proves_crossing(&lo, &hi, spec, dt) {
                crossing = Some(lo.tick / 2 + hi.tick / 2);
                break;
            }
            if hi.tick - lo.tick <= min_width || self.samples.len() >= opts.max_samples {
                floor = floor.min(top.lower);
                continue;
            }
            let mid = lo.tick + (hi.tick - lo.tick) / 2;
            let sm = self.sample(mid, spec, ctx);
            if sm.d < best {
                best = sm.d;
                best_tick = mid;
            }
            let m = self.samples.len();
            self.samples.push(sm);
            let left = self.interval(top.lo, m, spec, dt);
            let right = self.interval(m, top.hi, spec, dt);
            self.heap.push(left);
            self.heap.push(right);
        }
        out.skipped = false;
        out.samples = self.samples.len();
        if let Some(tick) = crossing {
            // A zero of the distance exists: the minimum is exactly −offset.
            out.lower = -spec.offset;
            out.sampled = -spec.offset;
            out.t = time_of(tick, dt);
            out.contact = Contact::Touching;
            out.converged = true;
            return;
        }
        let open = self.heap.peek().map_or(f64::INFINITY, |i| i.lower);
        let lower = floor.min(open).min(best).max(0.0);
        out.lower = lower - spec.offset;
        out.sampled = best - spec.offset;
        out.t = time_of(best_tick, dt);
        out.converged = best - lower <= opts.tolerance;
        out.contact = if out.sampled <= 0.0 {
            Contact::Touching
        } else if out.lower <= 0.0 {
            Contact::Grazing
        } else {
            Contact::Clear
        };
    }

    /// The interval between samples `lo` and `hi` with its certified distance bound.
    fn interval(&self, lo: usize, hi: usize, spec: &PairSpec<'_>, dt: f64) -> Interval {
        let (a, b) = (&self.samples[lo], &self.samples[hi]);
        let h = time_of(b.tick - a.tick, dt);
        let speed = local_speed(a, b, spec, h);
        Interval {
            lower: (piyavskii(a.d, b.d, speed, h) - spec.margin).max(0.0),
            lo,
            hi,
        }
    }

    /// Whether the obstacle centre provably meets the link between samples `lo` and `hi`.
    ///
    /// The relative position e(s, t) of link point s to the centre maps the rectangle
    /// [0, l] × [t_lo, t_hi] into the plane; its boundary is the link at t_lo and at t_hi
    /// (straight) and the paths of the two ends, each within `speed · h` of its start. If
    /// both ends stay that far from the centre, the boundary loop can be straightened
    /// without crossing 0, so a nonzero winding number of the quadrilateral
    /// e_a(t_lo), e_b(t_lo), e_b(t_hi), e_a(t_hi) about 0 means e has a zero inside: the
    /// centre lies on the link at some instant (a loop around 0 cannot shrink to a point
    /// inside a rectangle that e maps away from 0).
    fn proves_crossing(&self, lo: &Sample, hi: &Sample, spec: &PairSpec<'_>, dt: f64) -> bool {
        let h = time_of(hi.tick - lo.tick, dt);
        let travel = local_speed(lo, hi, spec, h) * h + spec.margin;
        if lo.ea.norm() <= travel || lo.eb.norm() <= travel {
            return false;
        }
        if lo.d <= spec.margin || hi.d <= spec.margin {
            return false;
        }
        let quad = [lo.ea, lo.eb, hi.eb, hi.ea];
        let mut turn = 0.0;
        for k in 0..4 {
            let (u, w) = (quad[k], quad[(k + 1) % 4]);
            turn += (u.x * w.y - u.y * w.x).atan2(u.dot(&w));
        }
        turn.abs() > std::f64::consts::PI
    }

    /// The report of the pairs just computed.
    fn summary(&self) -> SweptReport {
        let mut report = SweptReport {
            lower: f64::INFINITY,
            sampled: f64::INFINITY,
            worst: None,
            contact: Contact::Clear,
            converged: true,
            samples: 0,
        };
        for p in &self.pairs {
            report.lower = report.lower.min(p.lower);
            report.sampled = report.sampled.min(p.sampled);
            report.contact = report.contact.max(p.contact);
            report.converged &= p.skipped || p.converged;
            report.samples += p.samples;
            let worse = match &report.worst {
                None => true,
                Some(w) => (p.contact, -p.lower) > (w.contact, -w.lower),
            };
            if worse {
                report.worst = Some(*p);
            }
        }
        report
    }
}

/// Seconds since the step's start of sample `tick`.
fn time_of(tick: u64, dt: f64) -> f64 {
    // Dividing by a power of two is exact: equal ticks give bit-identical times.
    dt * (tick as f64 / FULL as f64)
}

/// Speed bound of every link point relative to the centre on an interval of length `h`
/// between samples `a` and `b`: the speed at either end plus the acceleration bound times
/// the time from it, whichever end is nearer; never above the whole-step bound.
fn local_speed(a: &Sample, b: &Sample, spec: &PairSpec<'_>, h: f64) -> f64 {
    (0.5 * (a.speed + b.speed + spec.accel_bound * h)).min(spec.speed_bound)
}

/// The smallest value a function with end values `d0`, `d1` and Lipschitz constant `speed`
/// can take on an interval of length `h` (the meeting point of the two cones).
fn piyavskii(d0: f64, d1: f64, speed: f64, h: f64) -> f64 {
    (0.5 * (d0 + d1 - speed * h)).min(d0).min(d1)
}

/// Distance from `c` to the segment from `a` to `b`.
///
/// A private copy of the segment closest point until geometry.rs owns the one routine
/// (helper B); the integrator merges them.
fn point_segment_distance(c: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let s = if len2 > 0.0 {
        ((c - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + s * ab - c).norm()
}
