//! Avoidance beyond the study: many random scenes, several and moving obstacles.

use arm8r::compare::{compare, CompareOptions};

fn rates(controllers: &[&str], scenes: usize, obstacles: usize, moving: bool) -> Vec<(f64, f64)> {
    rates_with(controllers, scenes, obstacles, moving, None)
}

fn rates_with(
    controllers: &[&str],
    scenes: usize,
    obstacles: usize,
    moving: bool,
    overrides: Option<&str>,
) -> Vec<(f64, f64)> {
    let opts = CompareOptions {
        scenes,
        seed: 7,
        controllers: controllers.iter().map(|c| c.parse().unwrap()).collect(),
        obstacles,
        moving,
        overrides: overrides.map(|t| ("test overrides".to_string(), t.to_string())),
        ..Default::default()
    };
    let report = compare(&opts, &|| {}).unwrap();
    report
        .controllers
        .iter()
        .map(|c| (c.success_rate, c.collision_rate))
        .collect()
}

#[test]
fn the_robust_tprr_collides_less_than_the_studys_on_random_scenes() {
    // tprr_sr's rising escape speed and its avoidance-first margin against the study's
    // goal-always-first TPRR, on the same 200 seeded scenes.
    let r = rates(&["tprr", "tprr_sr"], 200, 1, false);
    let (tprr, sr) = (r[0], r[1]);
    assert!(tprr.1 > 0.0, "the scenes do challenge TPRR: {tprr:?}");
    assert!(sr.1 < 0.5 * tprr.1, "tprr {tprr:?} vs tprr_sr {sr:?}");
    assert!(
        sr.0 >= tprr.0,
        "and succeeds at least as often: {tprr:?} vs {sr:?}"
    );
}

#[test]
fn several_moving_obstacles_leave_every_output_finite_and_most_runs_successful() {
    let r = rates(&["tprr_sr", "apf", "qp"], 60, 3, true);
    for (name, (success, collision)) in ["tprr_sr", "apf", "qp"].iter().zip(r) {
        assert!(success.is_finite() && collision.is_finite());
        // APF at the comparison's equal task speed is too slow for drifting obstacles
        // (docs/compare.md); the others still succeed in a fair share.
        if *name != "apf" {
            assert!(success > 0.2, "{name}: success {success}");
        }
    }
}

#[test]
fn joints_held_at_their_limits_do_not_cost_the_avoidance() {
    // Limits tightened to ±1.94 rad engage in most runs; the locked joints are taken out
    // of every task and the others keep avoiding, so collisions do not rise.
    let tight = "arm8r:\n  ros__parameters:\n    position_limit_margin: 1.2\n";
    let free = rates(&["tprr_sr"], 300, 1, false)[0];
    let limited = rates_with(&["tprr_sr"], 300, 1, false, Some(tight))[0];
    assert!(
        limited.1 <= free.1 + 0.01,
        "collisions {free:?} → {limited:?}"
    );
    assert!(limited.0 >= free.0 - 0.1, "success {free:?} → {limited:?}");
}
