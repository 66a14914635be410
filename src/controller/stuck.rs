//! The "stuck" watch: no progress toward the goal over a window of time while the joints
//! still move (an arm swinging in place between an obstacle and a joint limit, say).

use nalgebra::Vector2;

/// Progress that counts over a window: this much of the goal error at its start...
const PROGRESS_SHARE: f64 = 0.01;
/// ... and at least this much [m] (below it the goal error is noise).
const PROGRESS_MIN: f64 = 1e-3;
/// Mean joint speed ‖q̇‖ over the window above which the joints still move [rad/s].
const MOVING: f64 = 0.01;

/// Watches the goal error step by step; a verdict every `window` seconds.
#[derive(Debug, Clone)]
pub(super) struct StuckWatch {
    window: f64,
    /// Time since the window started [s].
    elapsed: f64,
    /// The goal error at the window's start, and the smallest since [m].
    start_error: f64,
    best_error: f64,
    /// ∫‖q̇‖dt over the window [rad].
    travel: f64,
    goal: Vector2<f64>,
    stuck: bool,
}

impl StuckWatch {
    /// A watch with verdicts every `window` seconds (> 0).
    pub fn new(window: f64) -> Self {
        Self {
            window,
            elapsed: 0.0,
            start_error: f64::NAN,
            best_error: f64::INFINITY,
            travel: 0.0,
            goal: Vector2::new(f64::NAN, f64::NAN),
            stuck: false,
        }
    }

    /// Whether the step from goal error `error` (toward `goal`, `at_goal` within ε)
    /// commanding `qdot` for `dt` is stuck: the last window ended without progress while
    /// the joints moved, and no progress has been made since.
    pub fn observe(
        &mut self,
        goal: Vector2<f64>,
        error: f64,
        at_goal: bool,
        qdot: &[f64],
        dt: f64,
    ) -> bool {
        if goal != self.goal || at_goal || !error.is_finite() {
            // A new goal starts a new watch; at the goal nothing is stuck.
            self.goal = goal;
            self.restart(error);
            self.stuck = false;
            return false;
        }
        self.best_error = self.best_error.min(error);
        let progress = self.start_error - self.best_error;
        let needed = (PROGRESS_SHARE * self.start_error).max(PROGRESS_MIN);
        if progress >= needed {
            // Moving on again: clear at once, and a new window from here.
            self.stuck = false;
            self.restart(error);
        }
        self.travel += qdot.iter().map(|v| v * v).sum::<f64>().sqrt() * dt;
        self.elapsed += dt;
        if self.elapsed >= self.window {
            self.stuck = self.travel / self.elapsed > MOVING;
            self.restart(error);
        }
        self.stuck
    }

    fn restart(&mut self, error: f64) {
        self.elapsed = 0.0;
        self.start_error = error;
        self.best_error = error;
        self.travel = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn swinging_in_place_is_stuck_and_progress_clears_it() {
        let goal = Vector2::new(1.0, 0.0);
        let mut w = StuckWatch::new(1.0);
        let dt = 0.1;
        // 2 s of swinging at 1 rad/s, the error wobbling around 0.5 m.
        let mut verdicts = Vec::new();
        for k in 0..20 {
            let swing = if k % 2 == 0 { 1.0 } else { -1.0 };
            let e = 0.5 + 0.001 * swing;
            verdicts.push(w.observe(goal, e, false, &[swing, 0.0], dt));
        }
        assert!(
            !verdicts[..9].iter().any(|s| *s),
            "no verdict before a window"
        );
        assert!(verdicts[19], "{verdicts:?}");
        // Progress clears it at once.
        assert!(!w.observe(goal, 0.4, false, &[1.0, 0.0], dt));
        // Standing still is not stuck, however long.
        let mut w = StuckWatch::new(1.0);
        assert!((0..30).all(|_| !w.observe(goal, 0.5, false, &[0.0, 0.0], dt)));
        // Steady progress is not stuck.
        let mut w = StuckWatch::new(1.0);
        assert!((0..30).all(|k| !w.observe(goal, 0.5 - 0.01 * k as f64, false, &[1.0], dt)));
        // A new goal restarts the watch.
        let mut w = StuckWatch::new(0.5);
        for _ in 0..10 {
            w.observe(goal, 0.5, false, &[1.0], dt);
        }
        assert!(w.observe(goal, 0.5, false, &[1.0], dt));
        assert!(!w.observe(Vector2::new(0.0, 1.0), 0.5, false, &[1.0], dt));
    }
}
