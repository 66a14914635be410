//! Certifying the filter's answer by the swept clearance of the whole step: tightening the
//! rows of the pairs that fall short, shortening the step, and what is sent when nothing
//! certifies.

use super::{Action, Best, Outcome, SafetyStage, END_TOLERANCE, UNCHECKED};
use crate::arm::ArmModel;
use crate::controller::ControlInput;
use crate::geometry::segment_closest_point;
use crate::kinematics::{forward_kinematics_step, ArmPose};
use crate::swept::{SweptOptions, SweptReport};

/// Re-solves with tightened rows per step, at most.
const REFINE_ROUNDS: usize = 3;
/// Tighten by this fraction more than the shortfall (the shortfall shrinks with the step).
const REFINE_MARGIN: f64 = 0.1;
/// Halvings of the step, at most, when re-solving did not certify it.
const HALVINGS: usize = 8;

impl SafetyStage {
    /// Checks `self.candidate`: every pair must end the step at least at the clearance it
    /// keeps (exactly, to rounding) and stay within [`TOLERANCE`] of it over the whole step
    /// (the swept bound). Records each pair's shortfall; keeps the best uncertified
    /// candidate (largest smallest margin) in `self.best_step`.
    fn certify(
        &mut self,
        arm: &ArmModel,
        pose: &ArmPose,
        input: &ControlInput<'_>,
        opts: &SweptOptions,
    ) -> (bool, SweptReport) {
        let step = std::mem::take(&mut self.candidate);
        let checked = self
            .swept
            .check(arm, input.q, &step, input.dt, input.obstacles, opts);
        let (margin, report) = match checked {
            Ok(report) => {
                forward_kinematics_step(pose, &step, input.dt, &mut self.end);
                let n = self.n;
                let mut margin = f64::INFINITY;
                for (k, (s, p)) in self.swept.pairs().iter().zip(&mut self.pairs).enumerate() {
                    let o = &input.obstacles[k / n];
                    let (a, b) = self.end.link(p.link);
                    let end = segment_closest_point(a, b, o.center + o.velocity * input.dt)
                        .distance()
                        - o.radius;
                    let m = (s.lower - p.floor).min(end - (p.keep - END_TOLERANCE));
                    p.short = -m;
                    margin = margin.min(m);
                }
                (margin, report)
            }
            // The pipeline validated everything the check does; if it still refuses, the
            // step is not certified (and nothing is known to tighten).
            Err(_) => {
                self.pairs.iter_mut().for_each(|p| p.short = 0.0);
                (f64::NEG_INFINITY, UNCHECKED)
            }
        };
        let ok = margin >= 0.0;
        if !ok && self.keep_best && self.best.is_none_or(|b| margin > b.margin) {
            self.best = Some(Best { margin, report });
            self.best_step.copy_from_slice(&step);
        }
        self.candidate = step;
        (ok, report)
    }

    /// Certifies the QP's answer in `self.x`: where a pair falls short, its
    /// row is tightened by the shortfall (made a row if it was none) and the QP solved
    /// again; then the step is shortened by halves. The outcome if a step certified.
    pub(super) fn refine(
        &mut self,
        arm: &ArmModel,
        pose: &ArmPose,
        input: &ControlInput<'_>,
        opts: &SweptOptions,
        mut soft: bool,
        qdot: &mut [f64],
    ) -> Option<Outcome> {
        let n = self.n;
        let dt = input.dt;
        for round in 0..=REFINE_ROUNDS {
            self.candidate.copy_from_slice(&self.x[..n]);
            let (ok, report) = self.certify(arm, pose, input, opts);
            if ok {
                return Some(self.accept(&self.candidate, &report, qdot));
            }
            if round == REFINE_ROUNDS {
                break;
            }
            self.tighten(dt);
            if !self.project(soft, true) {
                if soft || !self.project(true, true) {
                    break;
                }
                soft = true;
            }
        }
        // Shorter steps of the last answer: the linearisation's error shrinks as h².
        for k in 1..=HALVINGS {
            let s = 0.5f64.powi(k as i32);
            // Inside the bounds: with acceleration limits 0 may lie outside them.
            for i in 0..n {
                self.candidate[i] = (self.x[i] * s).clamp(self.lo[i], self.hi[i]);
            }
            let (ok, report) = self.certify(arm, pose, input, opts);
            if ok {
                return Some(self.accept(&self.candidate, &report, qdot));
            }
        }
        None
    }

    /// Every pair that fell short gets its row's right-hand side lowered below its current
    /// closing speed by the shortfall per dt.
    fn tighten(&mut self, dt: f64) {
        self.prefix_sums();
        for k in 0..self.pairs.len() {
            let short = self.pairs[k].short;
            if short <= 0.0 {
                continue;
            }
            let tightened = self.closing_speed(k) - (1.0 + REFINE_MARGIN) * short / dt;
            let rhs = self.pairs[k].rhs.min(tightened);
            self.pairs[k].rhs = rhs;
            match self.pairs[k].row {
                Some(r) => self.rhs[r] = rhs,
                None => self.add_row(k),
            }
        }
    }

    /// Nothing certified: braking as hard as the bounds allow (standing still, without
    /// acceleration limits) if that is certified, else standing still, else the best step
    /// tried.
    pub(super) fn fall_back(
        &mut self,
        arm: &ArmModel,
        pose: &ArmPose,
        input: &ControlInput<'_>,
        opts: &SweptOptions,
        qdot: &mut [f64],
    ) -> Outcome {
        for i in 0..self.n {
            self.candidate[i] = 0.0f64.clamp(self.lo[i], self.hi[i]);
        }
        let mut ok = self.certify(arm, pose, input, opts);
        if !ok.0 && self.candidate.iter().any(|v| *v != 0.0) {
            // Safety before the acceleration limit: stopping at once if that certifies,
            // but an uncertified stop is no better a guess than the steps in the bounds.
            self.candidate.iter_mut().for_each(|v| *v = 0.0);
            self.keep_best = false;
            ok = self.certify(arm, pose, input, opts);
            self.keep_best = true;
        }
        let (ok, report) = ok;
        if ok {
            let mut outcome = self.accept(&self.candidate, &report, qdot);
            outcome.action = Action::Halted;
            return outcome;
        }
        // `certify` kept the best of everything tried, zero included.
        let best = self.best.expect("an uncertified candidate was kept");
        let mut outcome = self.accept(&self.best_step, &best.report, qdot);
        outcome.action = Action::AtRisk;
        outcome
    }
}
