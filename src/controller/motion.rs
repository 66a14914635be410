//! What a real arm can follow: the braking room of finite deceleration, the acceleration
//! window around the last command, and the speed of the arm's points. The stages in
//! `stages.rs`, the QP and the safety filter all use these (docs/acceleration-limits.md).

use nalgebra::Vector2;

use crate::kinematics::ArmPose;

/// The fastest a joint (or a point) may move toward a bound `d` away so that it can still
/// stop short of it, when each step of `dt` may change its speed by at most `dv` and the
/// position moves by speed·dt (the step integrator, [`crate::integrate`]).
///
/// It is the largest v with dt·Σ_{k≥0} max(0, v − k·dv) ≤ d: commanding v now, then
/// v − dv, v − 2dv, … until 0 covers at most d. So the bound holds exactly step after step:
/// if v obeys it at d, then v − dv obeys it at d − v·dt, and braking at the full rate is
/// always allowed. For small steps it tends to √(2·a·d) with a = dv/dt; with `dv` infinite
/// it is d/dt (stop at once), with d ≤ 0 it is 0.
///
/// # Examples
/// ```
/// use arm8r::stopping_speed;
/// let (a, dt) = (2.0, 0.01);
/// let v = stopping_speed(0.25, a * dt, dt);
/// assert!((v - (2.0f64 * a * 0.25).sqrt()).abs() < a * dt); // ≈ √(2ad) = 1
/// assert_eq!(stopping_speed(0.25, f64::INFINITY, dt), 25.0);
/// assert_eq!(stopping_speed(-0.1, a * dt, dt), 0.0);
/// // Braking at the full rate keeps the bound: v − dv is allowed one step later.
/// let next = stopping_speed(0.25 - v * dt, a * dt, dt);
/// assert!(next >= v - a * dt - 1e-12);
/// ```
pub fn stopping_speed(d: f64, dv: f64, dt: f64) -> f64 {
    // NaN counts as no room.
    if d.is_nan() || d <= 0.0 {
        return 0.0;
    }
    if dv == f64::INFINITY {
        return d / dt;
    }
    if dv.is_nan() || dv <= 0.0 {
        // No speed can be braked: only standing still never reaches the bound.
        return 0.0;
    }
    // Covering d with k + 1 braking steps from v = k·dv takes dt·dv·k(k+1)/2: find the k
    // with tri(k) ≤ x < tri(k + 1), then v in [k·dv, (k+1)·dv] from the linear piece.
    let x = d / (dv * dt);
    let tri = |k: f64| 0.5 * k * (k + 1.0);
    let mut k = (0.5 * ((1.0 + 8.0 * x).sqrt() - 1.0)).floor().max(0.0);
    // The square root may round either way: step k to the exact piece.
    while tri(k + 1.0) <= x {
        k += 1.0;
    }
    while k > 0.0 && tri(k) > x {
        k -= 1.0;
    }
    d / ((k + 1.0) * dt) + 0.5 * dv * k
}

/// The velocities that keep `q` inside `[lo, hi]` with room to brake at `dv` per step
/// ([`stopping_speed`] toward each bound); both include 0, so a joint outside may only
/// move back in. With `dv` infinite these are the one-step rates (lo − q)/dt, (hi − q)/dt.
pub(super) fn braking_rates(q: f64, lo: f64, hi: f64, dt: f64, dv: f64) -> (f64, f64) {
    if dv == f64::INFINITY {
        // The pipeline's rates without acceleration limits, to the last bit.
        return (((lo - q) / dt).min(0.0), ((hi - q) / dt).max(0.0));
    }
    (
        -stopping_speed(q - lo, dv, dt),
        stopping_speed(hi - q, dv, dt),
    )
}

/// `[lo, hi]` (which contains 0) intersected with the acceleration window `[wlo, whi]`; if
/// they do not meet, the point of `[lo, hi]` nearest the window: the position and velocity
/// limits win over the acceleration limit, so the bounds are never empty.
pub(super) fn meet(lo: f64, hi: f64, wlo: f64, whi: f64) -> (f64, f64) {
    if whi < lo {
        (lo, lo)
    } else if wlo > hi {
        (hi, hi)
    } else {
        (lo.max(wlo), hi.min(whi))
    }
}

/// The factor s ≤ 1 with which `prev + s·(qdot − prev)` changes no joint by more than
/// `accel[i]·dt`: the change is scaled uniformly, so its direction is kept.
pub(super) fn acceleration_scale(qdot: &[f64], prev: &[f64], accel: &[f64], dt: f64) -> f64 {
    let mut s: f64 = 1.0;
    for ((v, p), a) in qdot.iter().zip(prev).zip(accel) {
        let change = (v - p).abs();
        let room = a * dt;
        if change > room {
            s = s.min(room / change);
        }
    }
    s
}

/// The largest speed of any point of the arm at `pose` moving by `qdot` [m/s]. A point's
/// velocity is affine along its link, so the largest is at a link end: each joint and the
/// tool, where the velocity of point p_k is ẑ × (W·p_k − P) with W = Σ_{j<k} q̇_j and
/// P = Σ_{j<k} q̇_j·p_j.
///
/// # Examples
/// ```
/// use arm8r::{forward_kinematics, max_point_speed, ArmModel, ArmPose};
/// let arm = ArmModel::uniform(2, 1.0, 1.5).unwrap();
/// let mut pose = ArmPose::new(2);
/// forward_kinematics(&arm, &[0.0, 0.0], &mut pose);
/// // The stretched arm turning at its base at 1 rad/s: the tool, 2 m out, moves at 2 m/s.
/// assert!((max_point_speed(&pose, &[1.0, 0.0]) - 2.0).abs() < 1e-12);
/// // Folding the outer link back at −1 rad/s with it keeps the elbow at 1 m/s and holds
/// // the outer link's direction: the tool moves at 1 m/s too.
/// assert!((max_point_speed(&pose, &[1.0, -1.0]) - 1.0).abs() < 1e-12);
/// ```
pub fn max_point_speed(pose: &ArmPose, qdot: &[f64]) -> f64 {
    let (mut w, mut p) = (0.0, Vector2::zeros());
    let mut worst: f64 = 0.0;
    for (j, v) in qdot.iter().enumerate() {
        w += v;
        p += pose.points[j] * *v;
        let speed = (pose.points[j + 1] * w - p).norm();
        worst = worst.max(speed);
    }
    worst
}

/// A bound on [`max_point_speed`] at any pose of an arm with links `lengths` moving by
/// `qdot`, without its pose: point k's velocity is Σ_{j<k} ω_j·L_j·u_j⊥ (link j's angular
/// velocity ω_j = Σ_{i≤j} q̇_i, its length L_j, its direction u_j), so its speed is at most
/// Σ_j |ω_j|·L_j. Scaled up by 10⁻¹² so that rounding never puts it below the computed
/// speed. It lets a caller skip the forward kinematics where the bound already keeps a
/// limit.
///
/// # Examples
/// ```
/// use arm8r::{point_speed_bound, max_point_speed, forward_kinematics, ArmModel, ArmPose};
/// let arm = ArmModel::uniform(2, 1.0, 1.5).unwrap();
/// // Folding the outer link back as the base turns: the outer link does not turn at all.
/// assert!((point_speed_bound(&arm.link_lengths, &[1.0, -1.0]) - 1.0).abs() < 1e-9);
/// let mut pose = ArmPose::new(2);
/// forward_kinematics(&arm, &[0.3, 1.1], &mut pose);
/// assert!(max_point_speed(&pose, &[1.0, 0.5]) <= point_speed_bound(&arm.link_lengths, &[1.0, 0.5]));
/// ```
pub fn point_speed_bound(lengths: &[f64], qdot: &[f64]) -> f64 {
    let mut w = 0.0;
    let mut sum = 0.0;
    for (v, l) in qdot.iter().zip(lengths) {
        w += v;
        sum += w.abs() * l;
    }
    sum * (1.0 + 1e-12)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Brakes from `v` at `dv` per step from distance `d` with the step integrator; the
    /// distance covered.
    fn braking_distance(mut v: f64, dv: f64, dt: f64) -> f64 {
        let mut x = 0.0;
        while v > 0.0 {
            x += v * dt;
            v -= dv;
        }
        x
    }

    proptest! {
        #[test]
        fn stopping_speed_is_the_fastest_that_stops_in_time(
            d in 1e-6f64..20.0, a in 0.1f64..100.0, dt in 5e-3f64..0.5,
        ) {
            let dv = a * dt;
            let v = stopping_speed(d, dv, dt);
            prop_assert!(v.is_finite() && v > 0.0);
            // It stops within d (to rounding) ...
            prop_assert!(braking_distance(v, dv, dt) <= d * (1.0 + 1e-9) + 1e-9);
            // ... and a little faster would not (the bound is tight).
            let faster = v * (1.0 + 1e-6) + 1e-6;
            prop_assert!(braking_distance(faster, dv, dt) > d);
            // Braking at the full rate keeps the bound one step later.
            let next = stopping_speed(d - v * dt, dv, dt);
            prop_assert!(next >= v - dv - 1e-9 * (1.0 + v), "{next} < {v} - {dv}");
            // It lies within dv of √(2ad) from below, at most d/dt.
            prop_assert!(v <= (2.0 * a * d).sqrt() + 1e-9 && v <= d / dt * (1.0 + 1e-12));
            prop_assert!(v >= (2.0 * a * d).sqrt() - dv - 1e-9);
        }

        #[test]
        fn the_point_speed_bound_is_never_below_the_computed_speed(
            n in 2usize..40,
            seed in proptest::collection::vec((0.05f64..2.0, -4.0f64..4.0, -3.0f64..3.0), 40),
        ) {
            let lengths: Vec<f64> = seed[..n].iter().map(|s| s.0).collect();
            let q: Vec<f64> = seed[..n].iter().map(|s| s.1).collect();
            let qdot: Vec<f64> = seed[..n].iter().map(|s| s.2).collect();
            let arm = crate::ArmModel::new(lengths.clone(), vec![crate::JointLimits::default(); n]).unwrap();
            let mut pose = ArmPose::new(n);
            crate::forward_kinematics(&arm, &q, &mut pose);
            let bound = point_speed_bound(&lengths, &qdot);
            prop_assert!(max_point_speed(&pose, &qdot) <= bound, "{} > {bound}", max_point_speed(&pose, &qdot));
            // Tight where every link lies across its own angular velocity's direction:
            // a straight arm turning at its base alone.
            let mut base = vec![0.0; n];
            base[0] = qdot[0];
            crate::forward_kinematics(&arm, &vec![0.0; n], &mut pose);
            let tight = point_speed_bound(&lengths, &base);
            prop_assert!((max_point_speed(&pose, &base) - tight).abs() <= 1e-9 * (1.0 + tight));
        }
    }

    #[test]
    fn without_an_acceleration_limit_the_rates_are_the_one_step_ones() {
        let (q, lo, hi, dt) = (0.3, -1.0, 1.0, 0.07);
        let (rlo, rhi) = braking_rates(q, lo, hi, dt, f64::INFINITY);
        assert_eq!(
            (rlo, rhi),
            (((lo - q) / dt).min(0.0), ((hi - q) / dt).max(0.0))
        );
        assert_eq!(braking_rates(1.5, lo, hi, dt, 0.1).1, 0.0);
        assert!(braking_rates(0.3, lo, hi, dt, 0.1).1 < rhi);
    }

    #[test]
    fn the_window_meets_the_limits_or_yields_to_them() {
        assert_eq!(meet(-1.0, 1.0, 0.5, 2.0), (0.5, 1.0));
        assert_eq!(meet(-1.0, 1.0, 1.5, 2.0), (1.0, 1.0));
        assert_eq!(meet(-1.0, 0.0, -3.0, -2.0), (-1.0, -1.0));
        assert_eq!(meet(-1.0, 1.0, -0.1, 0.1), (-0.1, 0.1));
    }

    #[test]
    fn the_change_is_scaled_uniformly() {
        let s = acceleration_scale(&[1.0, -2.0], &[0.0, 0.0], &[10.0, 10.0], 0.1);
        assert_eq!(s, 0.5);
        let s = acceleration_scale(&[1.0, -2.0], &[1.0, -2.0], &[1.0, 1.0], 0.1);
        assert_eq!(s, 1.0);
    }
}
