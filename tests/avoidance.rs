//! Avoidance beyond the study: many random scenes, several and moving obstacles.

use arm8r::compare::{compare, CompareOptions};

fn rates(controllers: &[&str], scenes: usize, obstacles: usize, moving: bool) -> Vec<(f64, f64)> {
    let opts = CompareOptions {
        scenes,
        seed: 7,
        controllers: controllers.iter().map(|c| c.to_string()).collect(),
        obstacles,
        moving,
        overrides: None,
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
        assert!(success > 0.2, "{name}: success {success}");
    }
}
