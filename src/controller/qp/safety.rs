//! The exact one-step clearance check: re-solving with tightened dampers, shortening the step.

use nalgebra::Vector2;

use super::Qp;
use crate::controller::{ControlInput, Sensed};
use crate::geometry::{link_clearance, Obstacle};
use crate::kinematics::forward_kinematics_step;

/// A predicted clearance this far below the damper's allowance counts as short [m].
const SHORTFALL_TOL: f64 = 1e-9;
/// Re-solves with tightened dampers per step, at most.
const REFINE_ROUNDS: usize = 3;
/// Tighten by this fraction more than the shortfall (the shortfall shrinks with the step).
const REFINE_MARGIN: f64 = 0.1;
/// Halvings of the step, at most, when re-solving did not make it safe.
const BACKTRACK_HALVINGS: usize = 8;

impl Qp {
    /// The clearance every link may keep after one step of `qdot` against every obstacle
    /// (moved by its velocity): what a damper step would leave, d_s + (1 − ξ·dt)·(c − d_s)
    /// with c the clearance now (capped at the influence distance for links out of range).
    /// Writes the worst shortfall of each (obstacle, link) pair into `shortfall` and says
    /// whether any is positive.
    fn step_shortfalls(&mut self, input: &ControlInput<'_>, sensed: &Sensed, qdot: &[f64]) -> bool {
        let n = self.lo.len();
        let dt = input.dt;
        forward_kinematics_step(&sensed.pose, qdot, dt, &mut self.next);
        let keep = 1.0 - self.gain(dt) * dt;
        let ds = self.config.safety_distance;
        self.shortfall.clear();
        let mut any = false;
        for o in input.obstacles {
            let moved = Obstacle {
                center: o.center + o.velocity * dt,
                ..*o
            };
            for link in 0..n {
                let now = link_clearance(&sensed.pose, link, o).0;
                let next = link_clearance(&self.next, link, &moved).0;
                let target = ds + keep * (now.min(o.influence) - ds);
                let e = target - next;
                any |= e > SHORTFALL_TOL;
                self.shortfall.push(e);
            }
        }
        any
    }

    /// Whether no link can fall short whatever the step's shape: every obstacle out of
    /// range, and farther than the most any point can move in the step (each joint's step
    /// times the length of the chain beyond it, plus the obstacle's own motion) above the
    /// clearance an out-of-range link may keep.
    fn step_is_clearly_safe(
        &self,
        input: &ControlInput<'_>,
        sensed: &Sensed,
        qdot: &[f64],
    ) -> bool {
        let pose = &sensed.pose;
        let n = qdot.len();
        let mut beyond = 0.0;
        let mut reach = 0.0;
        for i in (0..n).rev() {
            beyond += pose.link_length(i);
            reach += qdot[i].abs() * beyond;
        }
        let dt = input.dt;
        let keep = 1.0 - self.gain(dt) * dt;
        let ds = self.config.safety_distance;
        input.obstacles.iter().zip(&sensed.closest).all(|(o, cp)| {
            cp.clearance > o.influence
                && cp.clearance - (reach + o.velocity.norm()) * dt
                    >= ds + keep * (o.influence - ds) + SHORTFALL_TOL
        })
    }

    /// Makes the step safe beyond the dampers' linearisation: predicts every link's
    /// clearance after the step exactly (forward kinematics, the obstacle moved), and where
    /// one falls short of what the damper allows, tightens that link's damper (adding one
    /// for a link out of range) by the shortfall and solves again; if rounds run out or
    /// the tightened problem is infeasible, scales the step down (by halves; only if that
    /// keeps every damper) until none falls short. Returns false if no step it tried is
    /// safe: the caller must not send one.
    pub(super) fn make_step_safe(
        &mut self,
        input: &ControlInput<'_>,
        sensed: &Sensed,
        xdot: Vector2<f64>,
        qdot: &mut [f64],
    ) -> bool {
        let n = self.lo.len();
        let dt = input.dt;
        if self.step_is_clearly_safe(input, sensed, qdot) {
            return true;
        }
        // Scaling the step down keeps a damper only if its right-hand side is ≥ 0 (no
        // link inside the safety distance, no obstacle approaching).
        let scalable = self.damper_b.iter().all(|b| *b >= 0.0);
        for _ in 0..REFINE_ROUNDS {
            if !self.step_shortfalls(input, sensed, qdot) {
                return true;
            }
            self.saved.copy_from_slice(qdot);
            for idx in 0..self.shortfall.len() {
                let e = self.shortfall[idx];
                if e <= SHORTFALL_TOL {
                    continue;
                }
                let key = (idx / n, idx % n);
                let row = match self.damper_of.iter().position(|&p| p == key) {
                    Some(r) => r,
                    None => {
                        self.push_damper(input, sensed, key.0, key.1);
                        self.damper_of.len() - 1
                    }
                };
                let a = &self.damper_a[row * n..(row + 1) * n];
                let approach: f64 = a.iter().zip(qdot.iter()).map(|(a, v)| a * v).sum();
                let tightened = approach - (1.0 + REFINE_MARGIN) * e / dt;
                self.damper_b[row] = self.damper_b[row].min(tightened);
            }
            if !self.solve_constrained(&sensed.j1, xdot, qdot) {
                qdot.copy_from_slice(&self.saved);
                break;
            }
        }
        if !self.step_shortfalls(input, sensed, qdot) {
            return true;
        }
        if !scalable {
            return false;
        }
        self.saved.copy_from_slice(qdot);
        let mut scale = 1.0;
        for _ in 0..BACKTRACK_HALVINGS {
            scale *= 0.5;
            for (v, s) in qdot.iter_mut().zip(&self.saved) {
                *v = s * scale;
            }
            if !self.step_shortfalls(input, sensed, qdot) {
                return true;
            }
        }
        false
    }
}
