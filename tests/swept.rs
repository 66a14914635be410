//! The swept clearance against an independent dense reference: 2000 sub-steps, each with
//! forward kinematics and the exact closest point of every link, then a finer search
//! around the smallest; crossings of a point obstacle counted as the centre changing side
//! of a link between two sub-steps while its projection stays on the link.

use arm8r::{
    forward_kinematics, ArmModel, ArmPose, Contact, JointLimits, Obstacle, SweptClearance,
    SweptOptions,
};
use nalgebra::Vector2;
use proptest::prelude::*;

const DENSE: usize = 2000;

/// One step: the arm, q, q̇, dt and the obstacles.
#[derive(Debug, Clone)]
struct Step {
    arm: ArmModel,
    q: Vec<f64>,
    qdot: Vec<f64>,
    dt: f64,
    obstacles: Vec<Obstacle>,
}

fn arm(lengths: Vec<f64>) -> ArmModel {
    let n = lengths.len();
    ArmModel::new(lengths, vec![JointLimits::default(); n]).unwrap()
}

/// Clearance of every link to obstacle `k` at time t, and the signed side and projection
/// parameter of the centre with respect to each link.
struct Dense {
    pose: ArmPose,
    q_t: Vec<f64>,
}

struct Seen {
    /// Smallest clearance over all pairs.
    min: f64,
    /// Smallest clearance of each (obstacle, link) pair: 2000 sub-steps, then two rounds
    /// of 64 sub-samples around the smallest.
    pair_min: Vec<f64>,
    /// Some pair's centre crossed its link between two sub-steps.
    crossed: bool,
}

impl Dense {
    fn new(n: usize) -> Self {
        Self {
            pose: ArmPose::new(n),
            q_t: vec![0.0; n],
        }
    }

    fn at(&mut self, s: &Step, t: f64) {
        for ((qt, q), v) in self.q_t.iter_mut().zip(&s.q).zip(&s.qdot) {
            *qt = q + v * t;
        }
        forward_kinematics(&s.arm, &self.q_t, &mut self.pose);
    }

    /// (clearance, signed side, projection in [0, 1]?) of link i to obstacle o at the pose.
    fn pair(&self, o: &Obstacle, t: f64, i: usize, link_radius: f64) -> (f64, f64, bool) {
        let c = o.center + o.velocity * t;
        let (a, b) = self.pose.link(i);
        let ab = b - a;
        let u = ((c - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
        let raw = (c - a).dot(&ab) / ab.norm_squared();
        let d = (a + u * ab - c).norm();
        let side = ab.x * (c - a).y - ab.y * (c - a).x;
        (d - o.radius - link_radius, side, (0.0..=1.0).contains(&raw))
    }

    fn min_at(&mut self, s: &Step, t: f64, link_radius: f64) -> f64 {
        self.at(s, t);
        let n = s.arm.dof();
        let mut m = f64::INFINITY;
        for o in &s.obstacles {
            for i in 0..n {
                m = m.min(self.pair(o, t, i, link_radius).0);
            }
        }
        m
    }

    fn run(&mut self, s: &Step, link_radius: f64) -> Seen {
        let n = s.arm.dof();
        let pairs = n * s.obstacles.len();
        let mut pair_min = vec![f64::INFINITY; pairs];
        let mut pair_k = vec![0; pairs];
        let mut last_side = vec![(0.0, false); pairs];
        let mut crossed = false;
        for k in 0..=DENSE {
            let t = s.dt * k as f64 / DENSE as f64;
            self.at(s, t);
            for (j, o) in s.obstacles.iter().enumerate() {
                for i in 0..n {
                    let (c, side, inside) = self.pair(o, t, i, link_radius);
                    let p = j * n + i;
                    if c < pair_min[p] {
                        pair_min[p] = c;
                        pair_k[p] = k;
                    }
                    let (prev, prev_inside) = last_side[p];
                    if k > 0 && prev * side < 0.0 && inside && prev_inside {
                        crossed = true;
                    }
                    last_side[p] = (side, inside);
                }
            }
        }
        // Each pair: two rounds of 64 sub-samples around its best sub-step.
        let h = s.dt / DENSE as f64;
        for (p, best) in pair_min.iter_mut().enumerate() {
            let (o, i) = (&s.obstacles[p / n], p % n);
            let mut centre = pair_k[p] as f64 * h;
            let mut half = h;
            for _ in 0..2 {
                let mut round_best = centre;
                for j in 0..=64 {
                    let t = (centre - half + 2.0 * half * j as f64 / 64.0).clamp(0.0, s.dt);
                    self.at(s, t);
                    let c = self.pair(o, t, i, link_radius).0;
                    if c < *best {
                        *best = c;
                        round_best = t;
                    }
                }
                centre = round_best;
                half /= 32.0;
            }
        }
        Seen {
            min: pair_min.iter().copied().fold(f64::INFINITY, f64::min),
            pair_min,
            crossed,
        }
    }
}

/// A random arm of 2..=12 joints with unequal links, joint rates within ±1.5 rad/s, and
/// obstacles placed near the arm's path (some crossing it).
fn step_strategy(max_dt: f64) -> impl Strategy<Value = (Step, f64)> {
    (2usize..=12).prop_flat_map(move |n| {
        (
            prop::collection::vec(0.2f64..1.5, n),
            prop::collection::vec(-3.2f64..3.2, n),
            prop::collection::vec(-1.5f64..1.5, n),
            0.01f64..max_dt,
            prop::collection::vec(obstacle_seed(), 1..=3),
            prop_oneof![Just(0.0), 0.0f64..0.1],
        )
            .prop_map(|(lengths, q, qdot, dt, seeds, link_radius)| {
                let arm = arm(lengths);
                let obstacles = seeds.iter().map(|s| s.place(&arm, &q, &qdot, dt)).collect();
                (
                    Step {
                        arm,
                        q,
                        qdot,
                        dt,
                        obstacles,
                    },
                    link_radius,
                )
            })
    })
}

/// Where to put an obstacle: near the point at fraction `along` of link `link_frac·N`
/// at time `when·dt`, pushed off by `offset` in direction `angle`.
#[derive(Debug, Clone)]
struct ObstacleSeed {
    link_frac: f64,
    along: f64,
    when: f64,
    offset: f64,
    angle: f64,
    radius: f64,
    velocity: Vector2<f64>,
}

fn obstacle_seed() -> impl Strategy<Value = ObstacleSeed> {
    (
        0.0f64..1.0,
        0.0f64..1.0,
        0.0f64..1.0,
        // One in five exactly on the arm at some instant, the rest up to 1 m off.
        prop_oneof![1 => Just(0.0), 4 => 0.0f64..1.0],
        -3.2f64..3.2,
        prop_oneof![Just(0.0), 0.0f64..0.3],
        prop_oneof![Just((0.0, 0.0)), (-1.0f64..1.0, -1.0f64..1.0)],
    )
        .prop_map(
            |(link_frac, along, when, offset, angle, radius, (vx, vy))| ObstacleSeed {
                link_frac,
                along,
                when,
                offset,
                angle,
                radius,
                velocity: Vector2::new(vx, vy),
            },
        )
}

impl ObstacleSeed {
    fn place(&self, arm: &ArmModel, q: &[f64], qdot: &[f64], dt: f64) -> Obstacle {
        let n = arm.dof();
        let t = self.when * dt;
        let q_t: Vec<f64> = q.iter().zip(qdot).map(|(q, v)| q + v * t).collect();
        let mut pose = ArmPose::new(n);
        forward_kinematics(arm, &q_t, &mut pose);
        let link = ((self.link_frac * n as f64) as usize).min(n - 1);
        let p = pose.point_on_link(link, self.along * arm.link_lengths[link]);
        let at_t = p + self.offset * Vector2::new(self.angle.cos(), self.angle.sin());
        let mut o = Obstacle::disc(0.0, 0.0, self.radius, 0.3);
        o.velocity = self.velocity;
        // Moving obstacles are where the seed says at time t.
        o.center = at_t - self.velocity * t;
        o
    }
}

/// 128 cases (the dense reference is slow in debug builds); PROPTEST_CASES overrides.
fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(128);
    ProptestConfig::with_cases(cases)
}

fn check(s: &Step, opts: &SweptOptions) -> (SweptClearance, arm8r::SweptReport) {
    let mut swept = SweptClearance::new(s.arm.dof());
    let r = swept
        .check(&s.arm, &s.q, &s.qdot, s.dt, &s.obstacles, opts)
        .unwrap();
    (swept, r)
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn bound_is_certified_and_within_tolerance_of_dense_sampling(
        (s, link_radius) in step_strategy(0.3),
    ) {
        let opts = SweptOptions { link_radius, ..SweptOptions::default() };
        let (swept, r) = check(&s, &opts);
        let seen = Dense::new(s.arm.dof()).run(&s, link_radius);
        // Never optimistic, for the step and for every pair.
        prop_assert!(r.lower <= seen.min, "lower {} > dense {}", r.lower, seen.min);
        for (p, dense) in swept.pairs().iter().zip(&seen.pair_min) {
            prop_assert!(p.lower <= *dense, "{p:?} above dense {dense}");
            prop_assert!(p.lower <= p.sampled);
        }
        // Ordinary steps converge, and then the bound is within the tolerance.
        prop_assert!(r.converged, "{r:?}");
        prop_assert!(seen.min - r.lower <= opts.tolerance + 1e-9,
            "lower {} vs dense {}", r.lower, seen.min);
        // The sampled minimum is a real clearance: not below the true one.
        prop_assert!(r.sampled >= seen.min - 1e-6 || r.contact == Contact::Touching);
        // Every dense touch is reported.
        if seen.min <= 0.0 || seen.crossed {
            prop_assert!(r.contact.is_collision(), "dense touch missed: {r:?}");
        }
        if r.contact == Contact::Clear {
            prop_assert!(r.lower > 0.0);
        }
    }

    #[test]
    fn early_out_never_hides_a_touch((s, link_radius) in step_strategy(0.3), cutoff in 0.0f64..0.5) {
        let opts = SweptOptions { link_radius, cutoff, ..SweptOptions::default() };
        let (swept, r) = check(&s, &opts);
        let seen = Dense::new(s.arm.dof()).run(&s, link_radius);
        prop_assert!(r.lower <= seen.min);
        if seen.min <= 0.0 || seen.crossed {
            prop_assert!(r.contact.is_collision(), "dense touch missed: {r:?}");
        }
        for (p, dense) in swept.pairs().iter().zip(&seen.pair_min) {
            prop_assert!(p.lower <= *dense);
            if p.skipped {
                // Skipped only when certainly beyond the cutoff.
                prop_assert!(p.lower > cutoff && *dense > cutoff);
                prop_assert_eq!(p.contact, Contact::Clear);
            } else if p.lower <= cutoff {
                prop_assert!(p.converged);
                prop_assert!(*dense - p.lower <= opts.tolerance + 1e-9);
            }
        }
    }

    #[test]
    fn long_steps_stay_certified((s, link_radius) in step_strategy(1.0)) {
        // Study-sized steps (dt up to 1 s, links turning by radians): the bound must hold
        // even where the sample budget runs out.
        let opts = SweptOptions { link_radius, ..SweptOptions::default() };
        let (_, r) = check(&s, &opts);
        let seen = Dense::new(s.arm.dof()).run(&s, link_radius);
        prop_assert!(r.lower <= seen.min);
        if r.converged {
            prop_assert!(seen.min - r.lower <= opts.tolerance + 1e-6);
        }
    }

    #[test]
    fn point_crossed_mid_step_is_touching(
        lengths in prop::collection::vec(0.2f64..1.5, 2..=12),
        seed in prop::collection::vec((-3.2f64..3.2, -1.5f64..1.5), 12),
        link_frac in 0.0f64..1.0,
        along in 0.05f64..0.95,
        when in 0.2f64..0.8,
        velocity in prop_oneof![Just((0.0, 0.0)), (-1.0f64..1.0, -1.0f64..1.0)],
        dt in 0.02f64..0.3,
    ) {
        let n = lengths.len();
        let arm = arm(lengths);
        let (q, qdot): (Vec<f64>, Vec<f64>) = seed[..n].iter().copied().unzip();
        let o = ObstacleSeed {
            link_frac, along, when, offset: 0.0, angle: 0.0, radius: 0.0,
            velocity: Vector2::new(velocity.0, velocity.1),
        }
        .place(&arm, &q, &qdot, dt);
        let s = Step { arm, q, qdot, dt, obstacles: vec![o] };
        // Only steps where both end samples are clear and the centre changed side of
        // the link: a check at the two ends sees nothing.
        let mut dense = Dense::new(n);
        let link = ((link_frac * n as f64) as usize).min(n - 1);
        dense.at(&s, 0.0);
        let (c0, side0, _) = dense.pair(&o, 0.0, link, 0.0);
        dense.at(&s, dt);
        let (c1, side1, _) = dense.pair(&o, dt, link, 0.0);
        prop_assume!(c0 > 1e-3 && c1 > 1e-3 && side0 * side1 < 0.0);
        let (swept, r) = check(&s, &SweptOptions::default());
        let p = swept.pairs()[link];
        prop_assert_eq!(p.contact, Contact::Touching, "{:?}", p);
        prop_assert_eq!(r.contact, Contact::Touching);
        prop_assert!(r.lower <= 0.0);
        // The reported instant is within the tolerance of the crossing's geometry.
        dense.at(&s, p.t);
        let at_t = dense.pair(&o, p.t, link, 0.0).0;
        prop_assert!(at_t <= 1e-3, "{} from the link at t = {} (crossing at {})", at_t, p.t, when * dt);
    }
}

/// Two unit links along +x; the outer one turns from −0.4 to +0.4 rad about (1, 0).
fn sweep_across_point() -> Step {
    Step {
        arm: arm(vec![1.0, 1.0]),
        q: vec![0.0, -0.4],
        qdot: vec![0.0, 8.0],
        dt: 0.1,
        obstacles: vec![Obstacle::point(1.5, 0.0, 0.3)],
    }
}

#[test]
fn a_link_sweeping_across_a_point_between_samples_is_touching() {
    let s = sweep_across_point();
    let mut dense = Dense::new(2);
    // A sampled check at the two ends sees two clear poses, 0.5·sin 0.4 ≈ 0.19 m away.
    for t in [0.0, s.dt] {
        let m = dense.min_at(&s, t, 0.0);
        assert!(m > 0.19, "end sample {m}");
    }
    let (swept, r) = check(&s, &SweptOptions::default());
    assert_eq!(r.contact, Contact::Touching);
    assert_eq!(r.lower, 0.0);
    let p = swept.pairs()[1];
    assert!(
        (p.t - 0.05).abs() < 0.005,
        "crossing at t = 0.05, got {}",
        p.t
    );
    // The inner link never comes closer than the joint at (1, 0): 0.5 m.
    let inner = swept.pairs()[0];
    assert_eq!(inner.contact, Contact::Clear);
    assert!(inner.lower <= 0.5 && inner.lower >= 0.5 - 1e-3, "{inner:?}");
}

#[test]
fn the_thickness_of_a_link_turns_a_near_pass_into_a_touch() {
    // The same sweep 4 cm beside the point: thin links pass, 5 cm capsules touch.
    let mut s = sweep_across_point();
    s.q[1] = -0.4;
    s.obstacles = vec![Obstacle::point(1.5, 0.0, 0.3)];
    s.arm = arm(vec![1.0, 0.46]);
    let thin = check(&s, &SweptOptions::default()).1;
    assert_eq!(thin.contact, Contact::Clear);
    assert!((thin.lower - 0.04).abs() <= 1e-3, "{thin:?}");
    let thick = SweptOptions {
        link_radius: 0.05,
        ..SweptOptions::default()
    };
    let r = check(&s, &thick).1;
    assert_eq!(r.contact, Contact::Touching);
    assert!(r.sampled < 0.0 && (r.lower + 0.01).abs() <= 1e-3, "{r:?}");
}

#[test]
fn an_obstacle_moving_through_a_still_link_is_touching() {
    // Arm still along +x; a point crosses link 1 at x = 0.5 moving up at 2 m/s.
    let mut o = Obstacle::point(0.5, -0.1, 0.3);
    o.velocity = Vector2::new(0.0, 2.0);
    let s = Step {
        arm: arm(vec![1.0, 1.0]),
        q: vec![0.0, 0.0],
        qdot: vec![0.0, 0.0],
        dt: 0.1,
        obstacles: vec![o],
    };
    let (swept, r) = check(&s, &SweptOptions::default());
    assert_eq!(r.contact, Contact::Touching);
    assert_eq!(r.worst.unwrap().link, 0);
    assert!((swept.pairs()[0].t - 0.05).abs() < 0.005);
}

#[test]
fn a_still_step_is_its_start_clearance() {
    let s = Step {
        arm: arm(vec![1.0, 0.7]),
        q: vec![0.3, -0.2],
        qdot: vec![0.0, 0.0],
        dt: 0.05,
        obstacles: vec![Obstacle::disc(0.5, 1.0, 0.2, 0.3)],
    };
    let start = Dense::new(2).min_at(&s, 0.0, 0.0);
    let (_, r) = check(&s, &SweptOptions::default());
    assert!(
        r.lower <= start && start - r.lower < 1e-8,
        "{r:?} vs {start}"
    );
    assert_eq!(r.sampled, start);
    assert_eq!(r.contact, Contact::Clear);
}

#[test]
fn a_step_far_from_everything_is_skipped_above_the_cutoff() {
    let s = Step {
        arm: arm(vec![1.0; 8]),
        q: vec![0.1; 8],
        qdot: vec![0.5; 8],
        dt: 0.05,
        obstacles: vec![Obstacle::point(-5.0, -5.0, 0.3)],
    };
    let opts = SweptOptions {
        cutoff: 0.3,
        ..SweptOptions::default()
    };
    let (swept, r) = check(&s, &opts);
    assert!(swept.pairs().iter().all(|p| p.skipped && p.samples == 1));
    assert!(r.lower > 0.3 && r.converged && r.contact == Contact::Clear);
    assert!(r.lower <= Dense::new(8).run(&s, 0.0).min);
}

#[test]
fn a_tangent_pass_is_a_collision() {
    // A disc of radius 0.1 sliding along the still link at exactly 0.1 from it.
    let mut o = Obstacle::disc(0.2, 0.1, 0.1, 0.3);
    o.velocity = Vector2::new(1.0, 0.0);
    let s = Step {
        arm: arm(vec![1.0, 1.0]),
        q: vec![0.0, 0.0],
        qdot: vec![0.0, 0.0],
        dt: 0.1,
        obstacles: vec![o],
    };
    let r = check(&s, &SweptOptions::default()).1;
    assert!(r.contact.is_collision(), "{r:?}");
    assert!(r.lower <= 0.0 && r.sampled.abs() < 1e-9);
}

#[test]
fn no_obstacles_and_zero_dt() {
    let mut s = sweep_across_point();
    s.obstacles.clear();
    let r = check(&s, &SweptOptions::default()).1;
    assert_eq!(r.lower, f64::INFINITY);
    assert!(r.worst.is_none() && r.contact == Contact::Clear);
    let mut s = sweep_across_point();
    s.dt = 0.0;
    let r = check(&s, &SweptOptions::default()).1;
    let start = Dense::new(2).min_at(&s, 0.0, 0.0);
    assert!(r.lower <= start && start - r.lower < 1e-8);
}

#[test]
fn bad_input_names_the_field() {
    let s = sweep_across_point();
    let mut swept = SweptClearance::new(2);
    let opts = SweptOptions::default();
    let o = &s.obstacles;
    let err = |r: Result<_, arm8r::Error>| r.unwrap_err().subject().unwrap().to_string();
    assert_eq!(
        err(swept.check(&s.arm, &[0.0], &s.qdot, 0.1, o, &opts)),
        "q"
    );
    assert_eq!(
        err(swept.check(&s.arm, &s.q, &[0.0, f64::NAN], 0.1, o, &opts)),
        "qdot"
    );
    assert_eq!(
        err(swept.check(&s.arm, &s.q, &s.qdot, -0.1, o, &opts)),
        "dt"
    );
    let bad = [Obstacle::disc(0.0, f64::INFINITY, 0.1, 0.3)];
    assert_eq!(
        err(swept.check(&s.arm, &s.q, &s.qdot, 0.1, &bad, &opts)),
        "obstacles"
    );
    for (field, o2) in [
        (
            "link_radius",
            SweptOptions {
                link_radius: -0.1,
                ..opts
            },
        ),
        (
            "tolerance",
            SweptOptions {
                tolerance: 0.0,
                ..opts
            },
        ),
        (
            "cutoff",
            SweptOptions {
                cutoff: f64::NAN,
                ..opts
            },
        ),
        (
            "resolution",
            SweptOptions {
                resolution: 2.0,
                ..opts
            },
        ),
        (
            "max_samples",
            SweptOptions {
                max_samples: 1,
                ..opts
            },
        ),
    ] {
        assert_eq!(err(swept.check(&s.arm, &s.q, &s.qdot, 0.1, o, &o2)), field);
    }
    let three = arm(vec![1.0; 3]);
    assert_eq!(
        err(swept.check(&three, &[0.0; 3], &[0.0; 3], 0.1, o, &opts)),
        "arm"
    );
}
