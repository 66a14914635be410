//! The branch and bound behind [`SweptClearance::check`]: samples, interval bounds, the
//! crossing proof.
//!
//! Notation for one pair (link i of length l, one obstacle): a(t), b(t) the link's ends,
//! c(t) the centre, g(t) = dist(c(t), [a(t), b(t)]), ω = ω_i the link's angular rate.

use std::cmp::Ordering;

use nalgebra::Vector2;

use super::{Contact, PairClearance, SweptClearance, SweptOptions};
use crate::arm::ArmModel;
use crate::geometry::Obstacle;
use crate::kinematics::{forward_kinematics, ArmPose};

/// Sample times are dyadic fractions of the step, `dt · k / 2^DEPTH`, so the searches of all
/// pairs ask for the same instants and share one pose per instant.
const DEPTH: u32 = 40;
const FULL: u64 = 1 << DEPTH;
/// The tick of an empty slot (no sample tick is above [`FULL`]).
pub(super) const NO_TICK: u64 = u64::MAX;
/// Bisections, at most, to locate a proven crossing in time.
const LOCATE_HALVINGS: u32 = 20;

/// The step being checked.
pub(super) struct Step<'a> {
    pub arm: &'a ArmModel,
    pub q: &'a [f64],
    pub qdot: &'a [f64],
    pub dt: f64,
}

/// What a pair's bounds need to know about the link and the obstacle.
pub(super) struct PairSpec<'a> {
    pub obstacle: &'a Obstacle,
    pub link: usize,
    pub length: f64,
    /// Distance the clearance subtracts: obstacle radius plus link radius [m].
    pub offset: f64,
    /// |ω| [rad/s].
    pub omega: f64,
    /// Speed bound of the link's joint relative to the centre, Σ_{m<i} l_m·|ω_m| + |v| [m/s].
    pub joint_speed: f64,
    /// Acceleration bound of the link's joint, Σ_{m<i} l_m·ω_m² [m/s²].
    pub joint_accel: f64,
    /// Speed bound of every link point relative to the centre over the step [m/s].
    pub speed_bound: f64,
    /// Acceleration bound of every link point [m/s²].
    pub accel_bound: f64,
    /// Rounding allowance [m].
    pub margin: f64,
}

/// The arm at one sample instant: joint positions and velocities.
#[derive(Debug, Clone)]
pub(super) struct Slot {
    pub pose: ArmPose,
    pub vel: Vec<Vector2<f64>>,
    pub vel_ready: bool,
}

/// One evaluation of a pair.
#[derive(Debug, Clone, Copy)]
pub(super) struct Sample {
    tick: u64,
    /// g [m].
    d: f64,
    /// dg/dt along the tangent of the convex distance (0 where g = 0) [m/s].
    slope: f64,
    /// Where the closest point lies along the link [m].
    s: f64,
    /// Largest speed of a link point relative to the centre [m/s].
    speed: f64,
    /// The link's ends relative to the centre.
    ea: Vector2<f64>,
    eb: Vector2<f64>,
}

/// A time interval between two samples with its certified distance bound.
#[derive(Debug, Clone, Copy)]
pub(super) struct Interval {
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

impl SweptClearance {
    /// Fills slot `s` with the arm at sample `tick`: forward kinematics of q + q̇·t (the
    /// velocities follow on first use, see [`slot_at`](Self::slot_at)).
    pub(super) fn fill_slot(&mut self, s: usize, tick: u64, step: &Step<'_>) {
        let t = time_of(tick, step.dt);
        for ((qt, &qi), &vi) in self.q_t.iter_mut().zip(step.q).zip(step.qdot) {
            *qt = qi + vi * t;
        }
        let slot = &mut self.slots[s];
        forward_kinematics(step.arm, &self.q_t, &mut slot.pose);
        slot.vel_ready = false;
        self.ticks[s] = tick;
    }

    /// The slot holding the arm at `tick` with its joint velocities
    /// Σ_{m<i} ω_m·ẑ×(p_{m+1} − p_m), computing what no slot holds yet.
    fn slot_at(&mut self, tick: u64, step: &Step<'_>) -> usize {
        let s = match tick {
            0 => 0,
            FULL => 1,
            _ => match self.ticks[2..].iter().position(|&t| t == tick) {
                Some(k) => return k + 2,
                None => {
                    let s = self.next_slot;
                    self.next_slot = if s + 1 < self.slots.len() { s + 1 } else { 2 };
                    s
                }
            },
        };
        if self.ticks[s] != tick {
            self.fill_slot(s, tick, step);
        }
        let slot = &mut self.slots[s];
        if !slot.vel_ready {
            let mut v = Vector2::zeros();
            slot.vel[0] = v;
            let links = slot.pose.points.windows(2).zip(&self.omega);
            for (out, (ends, &w)) in slot.vel[1..].iter_mut().zip(links) {
                let r = ends[1] - ends[0];
                v += w * Vector2::new(-r.y, r.x);
                *out = v;
            }
            slot.vel_ready = true;
        }
        s
    }

    /// The pair at `tick`.
    fn sample(&mut self, tick: u64, spec: &PairSpec<'_>, step: &Step<'_>) -> Sample {
        let s = self.slot_at(tick, step);
        let slot = &self.slots[s];
        let o = spec.obstacle;
        let c = o.center + o.velocity * time_of(tick, step.dt);
        let (a, b) = slot.pose.link(spec.link);
        let (va, vb) = (slot.vel[spec.link], slot.vel[spec.link + 1]);
        let (u, d) = closest_on_segment(c, a, b);
        // A link point's velocity is linear along the link: at the closest point it is
        // interpolated, and the farthest from the centre's velocity is at an end.
        let slope = if d > 0.0 {
            let p_vel = va + u * (vb - va);
            (c - (a + u * (b - a))).dot(&(o.velocity - p_vel)) / d
        } else {
            0.0
        };
        Sample {
            tick,
            d,
            slope,
            s: u * spec.length,
            speed: (va - o.velocity).norm().max((vb - o.velocity).norm()),
            ea: a - c,
            eb: b - c,
        }
    }

    /// One pair that the start-only early out (in `check`) did not settle: `out` holds that
    /// bound. Then the early outs with the start's tangent and with the end, then the search.
    pub(super) fn refine(
        &mut self,
        step: &Step<'_>,
        spec: &PairSpec<'_>,
        opts: &SweptOptions,
        out: &mut PairClearance,
    ) {
        let dt = step.dt;
        let s0 = self.sample(0, spec, step);
        let ahead = tangent_bound(s0.d, s0.slope, accel_in_frame(&s0, spec, dt), dt);
        out.lower = out.lower.max(ahead - spec.margin - spec.offset);
        if out.lower > opts.cutoff {
            return;
        }
        let s1 = self.sample(FULL, spec, step);
        out.samples = 2;
        if s1.d < s0.d {
            out.sampled = s1.d - spec.offset;
            out.t = dt;
        }
        let whole = interval_bound(&s0, &s1, spec, dt) - spec.offset;
        out.lower = out.lower.max(whole);
        if out.lower > opts.cutoff {
            return;
        }
        self.search(s0, s1, spec, opts, step, out);
    }

    /// Best-first branch and bound over the step for one pair.
    fn search(
        &mut self,
        s0: Sample,
        s1: Sample,
        spec: &PairSpec<'_>,
        opts: &SweptOptions,
        step: &Step<'_>,
        out: &mut PairClearance,
    ) {
        let dt = step.dt;
        let min_width = ((opts.resolution * FULL as f64) as u64).max(1);
        self.samples.clear();
        self.heap.clear();
        self.samples.push(s0);
        self.samples.push(s1);
        self.heap.push(self.interval(0, 1, spec, dt));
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
            if touch_possible && proves_crossing(&lo, &hi, spec, dt) {
                crossing = Some(self.locate_crossing(lo, hi, spec, opts, step));
                break;
            }
            if hi.tick - lo.tick <= min_width || self.samples.len() >= opts.max_samples {
                floor = floor.min(top.lower);
                continue;
            }
            let mid = lo.tick + (hi.tick - lo.tick) / 2;
            let sm = self.sample(mid, spec, step);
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
        if let Some((tick, used)) = crossing {
            // A zero of the distance exists: the minimum is exactly −offset.
            out.samples += used;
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

    /// Narrows a proven crossing between `lo` and `hi` by bisection until no link point
    /// moves more than `tolerance` relative to the centre within it (at most
    /// `LOCATE_HALVINGS` times): the winding numbers of the halves add up to the whole's, so
    /// one half keeps a nonzero one while its ends stay clear of the centre. Its middle tick
    /// and the samples spent.
    fn locate_crossing(
        &mut self,
        mut lo: Sample,
        mut hi: Sample,
        spec: &PairSpec<'_>,
        opts: &SweptOptions,
        step: &Step<'_>,
    ) -> (u64, usize) {
        let dt = step.dt;
        let mut used = 0;
        for _ in 0..LOCATE_HALVINGS {
            let h = time_of(hi.tick - lo.tick, dt);
            if local_speed(&lo, &hi, spec, h) * h <= opts.tolerance || hi.tick - lo.tick < 2 {
                break;
            }
            let mid = self.sample(lo.tick + (hi.tick - lo.tick) / 2, spec, step);
            used += 1;
            if proves_crossing(&lo, &mid, spec, dt) {
                hi = mid;
            } else if proves_crossing(&mid, &hi, spec, dt) {
                lo = mid;
            } else {
                break;
            }
        }
        (lo.tick + (hi.tick - lo.tick) / 2, used)
    }

    /// The interval between samples `lo` and `hi` with its certified distance bound.
    fn interval(&self, lo: usize, hi: usize, spec: &PairSpec<'_>, dt: f64) -> Interval {
        Interval {
            lower: interval_bound(&self.samples[lo], &self.samples[hi], spec, dt),
            lo,
            hi,
        }
    }
}

/// Seconds since the step's start of sample `tick`.
fn time_of(tick: u64, dt: f64) -> f64 {
    // Dividing by a power of two is exact: equal ticks give bit-identical times.
    dt * (tick as f64 / FULL as f64)
}

/// A certified lower bound on g between samples `a` and `b` (less the rounding margin, not
/// below 0): the better of the Lipschitz and the tangent bounds.
fn interval_bound(a: &Sample, b: &Sample, spec: &PairSpec<'_>, dt: f64) -> f64 {
    let h = time_of(b.tick - a.tick, dt);
    let lipschitz = piyavskii(a.d, b.d, local_speed(a, b, spec, h), h);
    let accel = accel_in_frame(a, spec, h).max(accel_in_frame(b, spec, h));
    let tangent = two_tangent_bound(a, b, accel, h);
    (lipschitz.max(tangent) - spec.margin).max(0.0)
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

/// A bound on the acceleration of the centre in the frame that moves with the link, with
/// its origin at the sample's closest point o, within `h` of the sample: with y = c − o,
/// ẍ = Rᵀ(ÿ − 2ω·ẑ×ẏ − ω²·y), so |ẍ| ≤ |ö| + 2|ω|·|ẏ| + ω²·|y| (the centre does not
/// accelerate; o's acceleration and speed are bounded like any link point's).
fn accel_in_frame(sample: &Sample, spec: &PairSpec<'_>, h: f64) -> f64 {
    let w = spec.omega;
    let speed = spec.joint_speed + sample.s * w;
    let origin_accel = spec.joint_accel + sample.s * w * w;
    origin_accel + 2.0 * w * speed + w * w * (sample.d + speed * h)
}

/// g from one sample forward over `h`: g is a convex function φ of the centre's position x
/// in the link's frame, so g(t) ≥ g₀ + ∇φ·(x(t) − x₀) ≥ g₀ + slope·τ − accel·τ²/2. The
/// smallest value of that concave parabola on [0, h] is at an end.
fn tangent_bound(d: f64, slope: f64, accel: f64, h: f64) -> f64 {
    d.min(d + slope * h - 0.5 * accel * h * h)
}

/// The same from both ends of an interval: g ≥ max(p₀(τ), p₁(τ)) with p₀ the parabola from
/// `a` forward and p₁ from `b` backward. Equal curvature makes p₀ − p₁ linear, so the upper
/// envelope is p₁ then p₀ (or one of them throughout), each concave: its minimum is at 0,
/// at h, or where they cross.
fn two_tangent_bound(a: &Sample, b: &Sample, accel: f64, h: f64) -> f64 {
    let p0 = |tau: f64| a.d + a.slope * tau - 0.5 * accel * tau * tau;
    let p1 = |tau: f64| {
        let back = h - tau;
        b.d - b.slope * back - 0.5 * accel * back * back
    };
    let (gap0, gap_h) = (a.d - p1(0.0), p0(h) - b.d);
    let mut m = a.d.max(p1(0.0)).min(p0(h).max(b.d));
    if gap0 * gap_h < 0.0 {
        let cross = h * gap0 / (gap0 - gap_h);
        m = m.min(p0(cross).max(p1(cross)));
    }
    m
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
fn proves_crossing(lo: &Sample, hi: &Sample, spec: &PairSpec<'_>, dt: f64) -> bool {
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

/// The closest point of the segment from `a` to `b` to `c`, as a fraction along it, and
/// its distance.
///
/// A private copy of the segment closest point until geometry.rs owns the one routine
/// (helper B); the integrator merges them.
pub(super) fn closest_on_segment(c: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> (f64, f64) {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let u = if len2 > 0.0 {
        ((c - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (u, (a + u * ab - c).norm())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sample(tick: u64, d: f64, slope: f64) -> Sample {
        Sample {
            tick,
            d,
            slope,
            s: 0.0,
            speed: 0.0,
            ea: Vector2::zeros(),
            eb: Vector2::zeros(),
        }
    }

    fn spec(o: &Obstacle) -> PairSpec<'_> {
        PairSpec {
            obstacle: o,
            link: 0,
            length: 1.0,
            offset: 0.0,
            omega: 0.0,
            joint_speed: 1.0,
            joint_accel: 0.0,
            speed_bound: 1.0,
            accel_bound: 0.0,
            margin: 1e-12,
        }
    }

    proptest! {
        #[test]
        fn two_tangent_bound_is_the_envelope_minimum(
            d0 in 0.0f64..1.0, d1 in 0.0f64..1.0,
            k0 in -3.0f64..3.0, k1 in -3.0f64..3.0,
            accel in 0.0f64..20.0, h in 0.001f64..1.0,
        ) {
            let (a, b) = (sample(0, d0, k0), sample(FULL, d1, k1));
            let bound = two_tangent_bound(&a, &b, accel, h);
            let envelope = |tau: f64| {
                let back = h - tau;
                (d0 + k0 * tau - 0.5 * accel * tau * tau)
                    .max(d1 - k1 * back - 0.5 * accel * back * back)
            };
            let grid = (0..=4000)
                .map(|j| envelope(h * j as f64 / 4000.0))
                .fold(f64::INFINITY, f64::min);
            // Exact: never above the envelope, and the grid gets within its spacing.
            prop_assert!(bound <= grid + 1e-12);
            prop_assert!(grid - bound <= (3.0 + accel * h) * h / 4000.0 + 1e-12);
        }
    }

    #[test]
    fn a_crossing_is_proven_only_with_both_ends_clear_of_the_centre() {
        let o = Obstacle::point(0.0, 0.0, 0.3);
        let spec = spec(&o);
        // A unit link from (−0.5, y) to (0.5, y) moving from y = 0.1 down to y = −0.1.
        let at = |tick, y: f64| Sample {
            ea: Vector2::new(-0.5, y),
            eb: Vector2::new(0.5, y),
            speed: 1.0,
            ..sample(tick, y.abs(), 0.0)
        };
        let dt = 0.2; // speed 1 m/s: each end moves 0.2 m, less than its 0.5 m distance.
        assert!(proves_crossing(&at(0, 0.1), &at(FULL, -0.1), &spec, dt));
        // Both on the same side: no crossing.
        assert!(!proves_crossing(&at(0, 0.1), &at(FULL, 0.05), &spec, dt));
        // Ends could have swung round the centre: not proven.
        assert!(!proves_crossing(&at(0, 0.1), &at(FULL, -0.1), &spec, 0.6));
        // Passing beside the segment's end (the centre beyond it) winds nothing.
        let beside = |tick, y: f64| Sample {
            ea: Vector2::new(0.5, y),
            eb: Vector2::new(1.5, y),
            speed: 1.0,
            ..sample(tick, 0.5, 0.0)
        };
        assert!(!proves_crossing(
            &beside(0, 0.1),
            &beside(FULL, -0.1),
            &spec,
            dt
        ));
    }
}
