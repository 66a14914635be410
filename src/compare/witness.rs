//! The omniscient reference: is there *any* motion within the controllers' limits that
//! touches nothing over the whole run, knowing every obstacle's straight path?
//!
//! A search over simple plans — hold the start pose, make one rest-to-rest move to a pose
//! of a library ([`poses`]), hold it to the end; or two such moves — whose every step is
//! then certified by the swept check ([`SweptClearance`], links with their thickness) and
//! checked against the limits, exactly as the simulator integrates and moves the
//! obstacles. A plan that passes is a *witness*: the scene was avoidable. Finding none
//! proves nothing ([`Avoidability::Unknown`]); only the base-crossing test
//! ([`super::avoidable`]) proves a scene unavoidable. Argument and figures:
//! docs/compare.md ("Avoidability").

mod plan;
mod poses;

use serde::Serialize;

use crate::arm::ArmModel;
use crate::config::Settings;
use crate::controller::VelocityLimits;
use crate::error::Error;
use crate::sim::Scenario;
use plan::Search;
pub use plan::{witness_clearances, Witness};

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

/// The limits a witness keeps: those of the controllers' pipeline (a limit the pipeline
/// does not have is the URDF's for velocity and position, none for the others: a witness
/// within tighter limits is a witness within looser ones).
#[derive(Debug, Clone, PartialEq)]
pub struct WitnessLimits {
    /// Per joint [rad/s].
    pub velocity: Vec<f64>,
    /// Per joint (∞: none) [rad/s²].
    pub acceleration: Vec<f64>,
    /// Per joint, less the pipeline's margin [rad].
    pub position: Vec<(f64, f64)>,
    /// No point of the arm faster, at the start pose of each step (as the pipeline's
    /// link-speed stage judges it) [m/s].
    pub link_speed: Option<f64>,
    /// The links' half-thickness [m].
    pub link_radius: f64,
    /// Step [s] and steps of a run.
    pub dt: f64,
    pub steps: usize,
}

impl WitnessLimits {
    /// The limits of a comparison's settings on `arm`.
    ///
    /// # Errors
    /// An acceleration limit out of range (named as the pipeline names it).
    pub fn from_settings(arm: &ArmModel, s: &Settings) -> Result<Self, Error> {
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
        Ok(Self {
            velocity,
            acceleration,
            position,
            link_speed: p.max_link_speed,
            link_radius: p.link_radius.resolve(arm),
            dt: s.dt,
            steps: s.max_steps,
        })
    }
}

/// The avoidability of `scene` and, if witnessed, the witness. `rng_stream` seeds the
/// random poses of the library (the comparison passes the scene's index), so the answer is
/// a function of the scene alone.
pub fn avoidability(
    arm: &ArmModel,
    scene: &Scenario,
    limits: &WitnessLimits,
    rng_stream: u64,
) -> (Avoidability, Option<Witness>) {
    let horizon = limits.steps as f64 * limits.dt;
    if !super::avoidable(scene, limits.link_radius, horizon) {
        return (Avoidability::Unavoidable, None);
    }
    let library = poses::library(arm, scene, limits, rng_stream);
    match Search::new(arm, scene, limits).find(&library) {
        Some(w) => (Avoidability::Witnessed, Some(w)),
        None => (Avoidability::Unknown, None),
    }
}

#[cfg(test)]
mod tests;
