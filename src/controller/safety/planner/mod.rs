//! A search for a collision-free motion within the motion limits against obstacles that
//! move on straight lines, each at its velocity: hold the start pose, make one
//! rest-to-rest move to a pose of a library ([`poses`]), hold it; or two such moves. Every
//! step of a found plan is certified by the swept check ([`SweptClearance`], links with
//! their thickness) and checked against the limits, as the simulator integrates.
//!
//! Two users, one search: the comparison's avoidability oracle (`compare::witness`: the
//! scene's exact obstacle paths, clear to the end of the run) and the predictive
//! gatekeeper (`backup/`: the predicted paths with their growing radii, resting clear
//! forever), which plans a backup with it where its own short list of retreats finds none.
//! Finding no plan proves nothing.
//!
//! [`SweptClearance`]: crate::swept::SweptClearance

mod poses;
mod search;

use crate::arm::ArmModel;
use crate::geometry::Obstacle;
use search::Search;

/// The limits a plan keeps, and its length.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanLimits {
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
    /// Step [s] and steps of a plan.
    pub dt: f64,
    pub steps: usize,
}

/// A certified collision-free motion within the limits.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedMotion {
    /// The joint rates of every step [rad/s] (`steps` rows).
    pub qdot: Vec<Vec<f64>>,
    /// The joint positions at the start of every step and at the end (`steps + 1` rows).
    pub q: Vec<Vec<f64>>,
    /// Each move: (first step, steps, target pose).
    pub moves: Vec<(usize, usize, Vec<f64>)>,
}

/// How long the pose a plan ends in must stay clear.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rest {
    /// To the end of the plan's steps (a run of known length).
    UntilEnd,
    /// Forever: clear of every obstacle's whole remaining path, as far as `reach` (the
    /// arm's) from the base, by more than `margin` [m] (the gatekeeper's own rest check
    /// keeps a tolerance: a pose the search finds on the edge would fail it).
    Forever { reach: f64, margin: f64 },
}

/// The stream of the library's random poses the predictive filter's planner and the
/// comparison's oracle both draw: one search, one library.
pub const PLAN_STREAM: u64 = 0;

/// What the planner knows of the obstacles: where they are at the plan's start, their
/// velocities, and how their radii grow per second ahead [m/s] (0: exact).
#[derive(Debug, Clone, Copy)]
pub struct Forecast<'a> {
    pub obstacles: &'a [Obstacle],
    pub growth: f64,
}

/// A plan from rest at `q0` over `limits.steps` steps, if the search finds one.
/// `stream` seeds the library's random poses, so the answer is a function of the inputs.
///
/// # Examples
/// ```
/// use arm8r::{plan_motion, ArmModel, Forecast, Obstacle, PlanLimits, Rest};
/// use nalgebra::Vector2;
/// let arm = ArmModel::uniform(3, 1.0, 1.5).unwrap();
/// let limits = PlanLimits {
///     velocity: vec![1.5; 3],
///     acceleration: vec![2.0; 3],
///     position: vec![(-3.0, 3.0); 3],
///     link_speed: None,
///     link_radius: 0.025,
///     dt: 0.05,
///     steps: 200,
/// };
/// // A disc coming down onto the stretched arm's tip at 0.2 m/s.
/// let mut disc = Obstacle::disc(2.5, 3.0, 0.2, 0.3);
/// disc.velocity = Vector2::new(0.0, -0.2);
/// let disc = [disc];
/// let forecast = Forecast { obstacles: &disc, growth: 0.0 };
/// let plan = plan_motion(&arm, &[0.0; 3], forecast, &limits, Rest::Forever { reach: 3.0, margin: 0.0 }, 0)
///     .expect("moving away is a plan");
/// assert_eq!(plan.qdot.len(), 200);
/// assert!(!plan.moves.is_empty());
/// ```
pub fn plan_motion(
    arm: &ArmModel,
    q0: &[f64],
    forecast: Forecast<'_>,
    limits: &PlanLimits,
    rest: Rest,
    stream: u64,
) -> Option<PlannedMotion> {
    let rows = predicted_rows(forecast, limits.dt, limits.steps, rest);
    let library = poses::library(arm, q0, forecast.obstacles, limits, stream);
    let margin = match rest {
        Rest::UntilEnd => 0.0,
        Rest::Forever { margin, .. } => margin,
    };
    Search::new(arm, q0, rows, limits, margin).find(&library)
}

/// Every obstacle at the start of each of `steps + 1` steps, moved as the simulator moves
/// them (its velocity·dt added each step), its radius grown by `growth`·t; with
/// [`Rest::Forever`], one more row where each path leaves the disc of `reach` around the
/// base, at the last row's radius.
fn predicted_rows(forecast: Forecast<'_>, dt: f64, steps: usize, rest: Rest) -> Vec<Vec<Obstacle>> {
    let mut now = forecast.obstacles.to_vec();
    let base: Vec<f64> = now.iter().map(|o| o.radius).collect();
    let mut rows = Vec::with_capacity(steps + 2);
    for k in 0..=steps {
        for (o, r) in now.iter_mut().zip(&base) {
            o.radius = r + forecast.growth * k as f64 * dt;
        }
        rows.push(now.clone());
        for o in &mut now {
            o.center += o.velocity * dt;
        }
    }
    if let Rest::Forever { reach, .. } = rest {
        let mut exit = rows[steps].clone();
        for o in &mut exit {
            let speed = o.velocity.norm();
            if speed > 0.0 {
                o.center += o.velocity / speed * (o.center.norm() + reach + o.radius + 1.0);
            }
        }
        rows.push(exit);
    }
    rows
}

#[cfg(test)]
mod tests;
