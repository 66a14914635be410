use proptest::prelude::*;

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
