//! `/closest_point` MarkerArray: for every obstacle a sphere at the arm's closest point, a
//! line from it to the obstacle's centre, the obstacle's body and its influence circle;
//! plus the goal and the arm itself. Ids are the obstacle's stable slot, so an obstacle
//! keeps its markers while it moves; when it goes, DELETE markers are sent for its slot.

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
        MarkerArray { markers }
    }
}
