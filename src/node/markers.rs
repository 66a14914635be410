//! `/closest_point` MarkerArray: for every obstacle a sphere at the arm's closest point, a
//! line from it to the obstacle's centre, the obstacle's body and its influence circle;
//! plus the goal and the arm itself. Ids are the obstacle's stable slot, so an obstacle
//! keeps its markers while it moves; when it goes, DELETE markers are sent for its slot.
//! A marker with a number that is not finite is left out: the inputs are bounded
//! ([`crate::WORKSPACE_BOUND`]), but never trusting them here keeps every message finite.

use std::collections::BTreeSet;

use nalgebra::Vector2;

use super::msgs::{ColorRGBA, Header, Marker, MarkerArray, Point, Pose, Time, Vector3};
use crate::{ArmPose, ClosestPoint, Obstacle};

/// Namespaces of the per-obstacle markers.
pub const OBSTACLE_NAMESPACES: [&str; 4] =
    ["closest_point", "closest_line", "obstacle", "influence"];
/// Segments of an influence circle.
const CIRCLE_SEGMENTS: usize = 48;

const RED: ColorRGBA = ColorRGBA::new(1.0, 0.1, 0.1, 1.0);
const ORANGE: ColorRGBA = ColorRGBA::new(1.0, 0.6, 0.0, 0.9);
const GREY: ColorRGBA = ColorRGBA::new(0.5, 0.5, 0.5, 0.8);
const GREEN: ColorRGBA = ColorRGBA::new(0.1, 0.8, 0.2, 1.0);
const BLUE: ColorRGBA = ColorRGBA::new(0.2, 0.4, 1.0, 1.0);

fn p(v: Vector2<f64>) -> Point {
    Point::xy(v.x, v.y)
}

fn base(header: &Header, ns: &str, id: i32, ty: i32) -> Marker {
    Marker {
        header: header.clone(),
        ns: ns.to_string(),
        id,
        r#type: ty,
        action: Marker::ADD,
        ..Default::default()
    }
}

fn sphere(
    header: &Header,
    ns: &str,
    id: i32,
    at: Vector2<f64>,
    d: f64,
    color: ColorRGBA,
) -> Marker {
    Marker {
        pose: Pose {
            position: p(at),
            ..Default::default()
        },
        scale: Vector3 { x: d, y: d, z: d },
        color,
        ..base(header, ns, id, Marker::SPHERE)
    }
}

fn line(
    header: &Header,
    ns: &str,
    id: i32,
    ty: i32,
    points: Vec<Point>,
    color: ColorRGBA,
) -> Marker {
    Marker {
        scale: Vector3 {
            x: 0.02,
            ..Default::default()
        },
        color,
        points,
        ..base(header, ns, id, ty)
    }
}

/// Whether every number a viewer reads from `m` is finite.
fn is_finite(m: &Marker) -> bool {
    let pt = |p: &Point| p.x.is_finite() && p.y.is_finite() && p.z.is_finite();
    let q = &m.pose.orientation;
    pt(&m.pose.position)
        && [q.x, q.y, q.z, q.w, m.scale.x, m.scale.y, m.scale.z]
            .iter()
            .all(|v| v.is_finite())
        && m.points.iter().all(pt)
}

/// Builds the marker arrays and remembers which slots it has drawn.
#[derive(Debug, Default)]
pub struct MarkerBuilder {
    drawn: BTreeSet<i32>,
}

impl MarkerBuilder {
    /// The markers for this step. `obstacles` and `closest` are in the same order.
    pub fn build(
        &mut self,
        stamp: Time,
        frame: &str,
        pose: &ArmPose,
        goal: Vector2<f64>,
        obstacles: &[(i32, Obstacle)],
        closest: &[ClosestPoint],
    ) -> MarkerArray {
        let header = Header::new(stamp, frame);
        let mut markers = Vec::with_capacity(4 * obstacles.len() + 2);
        let mut now = BTreeSet::new();
        for ((slot, o), cp) in obstacles.iter().zip(closest) {
            let slot = *slot;
            now.insert(slot);
            let color = if cp.clearance <= o.influence {
                RED
            } else {
                ORANGE
            };
            markers.push(sphere(
                &header,
                "closest_point",
                slot,
                cp.point,
                0.08,
                color,
            ));
            markers.push(line(
                &header,
                "closest_line",
                slot,
                Marker::LINE_LIST,
                vec![p(cp.point), p(o.center)],
                color,
            ));
            let point = o.radius <= 0.0;
            // A point obstacle is drawn 5 cm wide and says so in `text`.
            let d = if point { 0.05 } else { 2.0 * o.radius };
            let mut body = sphere(&header, "obstacle", slot, o.center, d, GREY);
            body.r#type = Marker::CYLINDER;
            body.scale.z = 0.05;
            if point {
                body.text = "point".into();
            }
            markers.push(body);
            let r = o.radius + o.influence;
            let circle = (0..=CIRCLE_SEGMENTS)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / CIRCLE_SEGMENTS as f64;
                    p(o.center + r * Vector2::new(a.cos(), a.sin()))
                })
                .collect();
            markers.push(line(
                &header,
                "influence",
                slot,
                Marker::LINE_STRIP,
                circle,
                GREY,
            ));
        }
        for gone in self.drawn.difference(&now) {
            for ns in OBSTACLE_NAMESPACES {
                markers.push(Marker {
                    action: Marker::DELETE,
                    ..base(&header, ns, *gone, Marker::SPHERE)
                });
            }
        }
        self.drawn = now;
        markers.push(sphere(&header, "goal", 0, goal, 0.1, GREEN));
        markers.push(line(
            &header,
            "arm",
            0,
            Marker::LINE_STRIP,
            pose.points.iter().map(|&v| p(v)).collect(),
            BLUE,
        ));
        markers.retain(is_finite);
        MarkerArray { markers }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{forward_kinematics, ArmModel, ClosestPointMethod, Sensed};

    /// Every number of a marker that a viewer reads.
    fn numbers(m: &Marker) -> Vec<f64> {
        let mut v = vec![
            m.pose.position.x,
            m.pose.position.y,
            m.pose.position.z,
            m.scale.x,
            m.scale.y,
            m.scale.z,
        ];
        v.extend(m.points.iter().flat_map(|p| [p.x, p.y, p.z]));
        v
    }

    fn build(obstacles: &[(i32, Obstacle)]) -> MarkerArray {
        let arm = ArmModel::default_arm();
        let q = crate::study_start_pose();
        let mut pose = ArmPose::new(arm.dof());
        forward_kinematics(&arm, &q, &mut pose);
        let list: Vec<Obstacle> = obstacles.iter().map(|(_, o)| *o).collect();
        let mut sensed = Sensed::new(arm.dof());
        sensed.update(
            &arm,
            &q,
            Vector2::new(3.0, 1.0),
            &list,
            ClosestPointMethod::Exact,
        );
        MarkerBuilder::default().build(
            Time::ZERO,
            "base_link",
            &pose,
            Vector2::new(3.0, 1.0),
            obstacles,
            &sensed.closest,
        )
    }

    #[test]
    fn never_a_non_finite_number_even_for_an_obstacle_at_the_edge_of_f64() {
        let ok = Obstacle::disc(2.0, 2.0, 0.2, 0.3);
        let edge = Obstacle::disc(1.7e308, 0.0, 5e307, 0.3);
        let msg = build(&[(0, ok), (1, edge)]);
        for m in &msg.markers {
            let bad: Vec<f64> = numbers(m).into_iter().filter(|v| !v.is_finite()).collect();
            assert!(bad.is_empty(), "{}/{}: {bad:?}", m.ns, m.id);
        }
        // The ordinary obstacle is still drawn whole.
        let drawn = msg
            .markers
            .iter()
            .filter(|m| m.id == 0 && m.action == Marker::ADD);
        assert_eq!(
            drawn.count(),
            4 + 2,
            "4 for the obstacle, goal and arm share id 0"
        );
    }
}
