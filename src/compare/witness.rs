//! The omniscient reference: is there *any* motion within the controllers' limits that
//! touches nothing over the whole run, knowing every obstacle's straight path?
//!
//! The plan search of the predictive filter ([`plan_motion`]: hold the start pose, make
//! one rest-to-rest move to a pose of a library, hold it to the end; or two such moves),
//! given the scene's exact obstacle paths: every step of a plan is certified by the swept
//! check ([`SweptClearance`], links with their thickness) and checked against the limits,
//! exactly as the simulator integrates and moves the obstacles. A plan that passes is a
//! *witness*: the scene was avoidable. Finding none proves nothing
//! ([`Avoidability::Unknown`]); only the base-crossing test ([`super::avoidable`]) proves a
//! scene unavoidable. Argument and figures: docs/compare.md ("Avoidability").

use serde::Serialize;

use crate::arm::ArmModel;
use crate::config::Settings;
use crate::controller::{
    plan_motion, Forecast, PlanLimits, PlannedMotion, Rest, VelocityLimits, PLAN_STREAM,
};
use crate::error::Error;
use crate::sim::Scenario;
use crate::swept::{SweptClearance, SweptOptions};

/// A certified collision-free motion over the whole run, within the limits.
pub type Witness = PlannedMotion;
/// The limits a witness keeps: those of the controllers' pipeline (a limit the pipeline
/// does not have is the URDF's for velocity and position, none for the others: a witness
/// within tighter limits is a witness within looser ones).
pub type WitnessLimits = PlanLimits;

/// Whether the collisions of a scene could have been avoided.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Avoidability {
    /// A certified collision-free motion within the limits exists (the witness).
    Witnessed,
    /// The search found no witness; nothing is proven either way.
    Unknown,
    /// Proven: an obstacle's path crosses the fixed base ([`super::avoidable`]).
    Unavoidable,
}

impl Avoidability {
    /// The word of the records (`witnessed`, `unknown`, `unavoidable`).
    pub fn name(self) -> &'static str {
        match self {
            Avoidability::Witnessed => "witnessed",
            Avoidability::Unknown => "unknown",
            Avoidability::Unavoidable => "unavoidable",
        }
    }

    /// Not proven unavoidable.
    pub fn is_avoidable(self) -> bool {
        self != Avoidability::Unavoidable
    }
}

impl std::fmt::Display for Avoidability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The limits of a comparison's settings on `arm`.
///
/// # Errors
/// An acceleration limit out of range (named as the pipeline names it).
pub fn witness_limits(arm: &ArmModel, s: &Settings) -> Result<WitnessLimits, Error> {
    let p = &s.pipeline;
    let urdf: Vec<f64> = arm.velocity_limits().collect();
    let velocity = match p.velocity_limits {
        VelocityLimits::Uniform(v) => urdf.iter().map(|u| u.min(v)).collect(),
        _ => urdf,
    };
    let n = arm.dof();
    let acceleration = p
        .acceleration_limits
        .resolve(arm)?
        .unwrap_or_else(|| vec![f64::INFINITY; n]);
    let margin = p.position_limit_margin.unwrap_or(0.0);
    let position = arm
        .limits
        .iter()
        .map(|l| {
            let m = margin.min(0.5 * (l.upper - l.lower));
            (l.lower + m, l.upper - m)
        })
        .collect();
    Ok(WitnessLimits {
        velocity,
        acceleration,
        position,
        link_speed: p.max_link_speed,
        link_radius: p.link_radius.resolve(arm),
        dt: s.dt,
        steps: s.max_steps,
    })
}

/// The avoidability of `scene` and, if witnessed, the witness: a function of the scene
/// alone. The library's random poses are those the predictive filter's planner draws
/// ([`PLAN_STREAM`]): oracle and planner are one search, so where the oracle finds a
/// motion from the start, the filter's planner finds one too (docs/safety-filter.md).
pub fn avoidability(
    arm: &ArmModel,
    scene: &Scenario,
    limits: &WitnessLimits,
) -> (Avoidability, Option<Witness>) {
    let horizon = limits.steps as f64 * limits.dt;
    if !super::avoidable(scene, limits.link_radius, horizon) {
        return (Avoidability::Unavoidable, None);
    }
    let forecast = Forecast {
        obstacles: &scene.obstacles,
        growth: 0.0,
    };
    match plan_motion(
        arm,
        &scene.q0,
        forecast,
        limits,
        Rest::UntilEnd,
        PLAN_STREAM,
    ) {
        Some(w) => (Avoidability::Witnessed, Some(w)),
        None => (Avoidability::Unknown, None),
    }
}

/// The swept clearance (every pair refined, links' surface) of every step of `witness` on
/// `scene`: what `simulate --witness --csv` writes.
pub fn witness_clearances(
    arm: &ArmModel,
    scene: &Scenario,
    limits: &WitnessLimits,
    witness: &Witness,
) -> Vec<f64> {
    let mut swept = SweptClearance::with_obstacles(arm.dof(), scene.obstacles.len());
    let opts = SweptOptions {
        link_radius: limits.link_radius,
        ..SweptOptions::default()
    };
    let mut obstacles = scene.obstacles.clone();
    let mut out = Vec::with_capacity(witness.qdot.len());
    for (q, rate) in witness.q.iter().zip(&witness.qdot) {
        let lower = swept
            .check(arm, q, rate, limits.dt, &obstacles, &opts)
            .map_or(f64::NAN, |r| r.lower);
        out.push(lower);
        for o in &mut obstacles {
            o.center += o.velocity * limits.dt;
        }
    }
    out
}

#[cfg(test)]
mod tests;
