use proptest::prelude::*;

use nalgebra::Vector2;

use super::*;
use crate::controller::motion::max_point_speed;
use crate::kinematics::forward_kinematics;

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
        g.write_rows(g.trial.len, dt);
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

proptest! {
    #![proptest_config(ProptestConfig::with_cases(160))]
    /// A retreat is certified lazily (braking's states reused, its states integrated only
    /// as far as the groups checked reach, its resting test last); the same trial
    /// certified the eager way (every state integrated from q, the resting test first, as
    /// a committed backup is) gets the same answer, and where it is certified the same
    /// states, bit for bit. With and without a hot step, clear and in the way.
    #[test]
    fn a_retreat_certified_lazily_gets_the_eager_answer(
        q in proptest::collection::vec(-1.5f64..1.5, 4),
        first in proptest::collection::vec(-0.4f64..0.4, 4),
        target in proptest::collection::vec(-2.5f64..2.5, 4),
        discs in proptest::collection::vec(
            (0.3f64..2.2, -3.2f64..3.2, 0.05f64..0.4, -3.2f64..3.2, 0.0f64..0.3), 1..4),
        hot in proptest::option::of(1usize..400),
    ) {
        let arm = ArmModel::uniform(4, 0.5, 1.5).unwrap();
        let limits = Limits {
            velocity: Some(vec![1.5; 4]),
            position: Some(vec![(-3.0, 3.0); 4]),
            acceleration: Some(vec![0.8; 4]),
            link_speed: Some(1.0),
        };
        let config = Prediction { horizon: 20.0, growth: 0.01, margin: 0.005, plan_interval: 0.0 };
        let obstacles: Vec<Obstacle> = discs
            .iter()
            .map(|&(r, a, radius, heading, speed)| {
                let mut o = Obstacle::disc(r * a.cos(), r * a.sin(), radius, radius);
                o.velocity = Vector2::new(heading.cos(), heading.sin()) * speed;
                o
            })
            .collect();
        let dt = 0.05;
        let mut g = Gatekeeper::new(&arm, config, obstacles.len());
        g.tick = 1;
        let cap = g.longest_backup(dt);
        prop_assume!(g.brake(&first, &limits, dt, cap));
        // As `find_backup` does: braking first (it integrates every braking state).
        let braked = g.certify(&arm, &q, &first, &obstacles, &limits, dt, SLOT_BRAKING);
        prop_assume!(!braked);
        let braking = g.trial.len;
        g.braking = braking;
        g.stop.copy_from_slice(&g.trial.end);
        g.braked_states = braking + 1;
        g.target.copy_from_slice(&target);
        prop_assume!(g.append_move(&arm, &obstacles, &limits, dt, braking, cap));
        let len = g.trial.len;
        let mut eager = g.clone();
        eager.braked_states = 0;
        if let Some(h) = hot {
            g.hot[SLOT_RETREAT] = g.tick + h;
            eager.hot[SLOT_COMMITTED] = eager.tick + h;
        }
        let lazy_ok = g.certify(&arm, &q, &first, &obstacles, &limits, dt, SLOT_RETREAT);
        let eager_ok = eager.certify(&arm, &q, &first, &obstacles, &limits, dt, SLOT_COMMITTED);
        prop_assert_eq!(lazy_ok, eager_ok);
        if lazy_ok {
            let n = 4;
            let states = |g: &Gatekeeper| g.states[..(len + 2) * n].iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(states(&g), states(&eager));
            prop_assert_eq!(&g.trial.end, &eager.trial.end);
            prop_assert_eq!(&g.trial.rates[..len * n], &eager.trial.rates[..len * n]);
        }
    }
}

/// The cached profiles are the formula's, bit for bit, whatever was asked before them
/// (more lengths than slots, some asked again after their slot was taken, some read part
/// of the way before).
#[test]
fn a_cached_move_profile_is_the_formulas() {
    let mut profiles = retreat::Profiles::new(3);
    for k in [2usize, 7, 2, 40, 7, 1000, 3, 40, 2, 6144] {
        // Read part of the way first (a move that fails early), then in full.
        let at = profiles.index(k);
        assert_eq!(profiles.profile(at, k / 3).len(), k / 3);
        let phi = profiles.get(k).to_vec();
        assert_eq!(phi.len(), k);
        for (j, p) in phi.iter().enumerate() {
            let s = (std::f64::consts::PI * (j as f64 + 0.5) / k as f64).sin();
            assert_eq!(
                p.to_bits(),
                (2.0 / k as f64 * s * s).to_bits(),
                "K = {k}, j = {j}"
            );
        }
        // A rest-to-rest move covers the whole offset.
        assert!((phi.iter().sum::<f64>() - 1.0).abs() < 1e-9, "K = {k}");
    }
}

/// A backup that failed is checked first where it failed, and fails again there; a hot
/// step left over from another situation does not keep a clear backup from certifying.
#[test]
fn where_a_backup_failed_is_checked_first_and_a_stale_hot_step_changes_no_answer() {
    let arm = ArmModel::uniform(4, 0.5, 1.5).unwrap();
    let limits = Limits {
        velocity: None,
        position: None,
        acceleration: Some(vec![0.5; 4]),
        link_speed: None,
    };
    let config = Prediction {
        horizon: 10.0,
        growth: 0.0,
        margin: 0.0,
        plan_interval: 0.0,
    };
    let (q, first, dt) = ([0.0; 4], [0.5, 0.0, 0.0, 0.0], 0.01);
    // The base turns 0.25 rad as it brakes; the tip passes through a disc at 0.2 rad and
    // rests 0.1 m beyond it.
    let on_the_way = [Obstacle::disc(
        2.0 * 0.2f64.cos(),
        2.0 * 0.2f64.sin(),
        0.05,
        0.3,
    )];
    let far = [Obstacle::disc(5.0, 5.0, 0.05, 0.3)];
    let certify = |g: &mut Gatekeeper, obstacles: &[Obstacle]| {
        g.tick += 1;
        let cap = g.longest_backup(dt);
        assert!(g.brake(&first, &limits, dt, cap));
        g.certify(&arm, &q, &first, obstacles, &limits, dt, SLOT_BRAKING)
    };
    let mut g = Gatekeeper::new(&arm, config, 1);
    assert!(!certify(&mut g, &on_the_way));
    let hot = g.hot[SLOT_BRAKING] - g.tick;
    // Where the tip reaches the disc: 0.2 − 0.025 rad of the base's 0.25, ~0.6 s in.
    assert!((40..80).contains(&hot), "hot step {hot}");
    // A tick on, from the same state (the arm stood still): it fails again, at the same
    // step from now, one later on the clock.
    assert!(!certify(&mut g, &on_the_way));
    assert_eq!(g.hot[SLOT_BRAKING] - g.tick, hot);
    // A fresh gatekeeper, without a hot step, gives the same answers.
    let mut fresh = Gatekeeper::new(&arm, config, 1);
    assert!(!certify(&mut fresh, &on_the_way));
    assert!(certify(&mut fresh, &far));
    // The stale hot step is clear now: the backup certifies.
    assert!(certify(&mut g, &far));
}
