//! Goals from a viewer: a client channel on `/goal` or `/clicked_point` with JSON in the
//! layout of geometry_msgs/PointStamped (what the page sends, and what Foxglove's Publish
//! panel and 3D panel's point tool send). The JSON becomes the node's own `PointStamped`
//! and goes to the node's goal handler, so frame, bound and counting rules are exactly
//! the `goal` topic's.

use std::sync::{Arc, Mutex};

use serde::Deserialize;

use crate::node::inputs;
use crate::node::msgs::{Header, Point, PointStamped, Time};
use crate::node::shared::Shared;
use crate::Error;

/// The client channels a goal may come on.
pub const GOAL_TOPICS: [&str; 2] = ["/goal", "/clicked_point"];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonPoint {
    x: f64,
    y: f64,
    #[serde(default)]
    z: f64,
}

#[derive(Deserialize, Default)]
struct JsonHeader {
    #[serde(default)]
    frame_id: String,
}

#[derive(Deserialize)]
struct JsonPointStamped {
    #[serde(default)]
    header: JsonHeader,
    point: JsonPoint,
}

/// The PointStamped in `payload` (JSON) from client channel `topic`; the stamp is not
/// read (the node stamps nothing by a goal's time), a missing header is an empty frame.
pub fn decode(topic: &str, payload: &[u8]) -> Result<PointStamped, Error> {
    let m: JsonPointStamped = serde_json::from_slice(payload).map_err(|e| {
        Error::input(
            format!("foxglove {topic}"),
            format!("not a JSON PointStamped ({{\"header\":{{\"frame_id\":..}},\"point\":{{\"x\":..,\"y\":..}}}}): {e}; message ignored"),
        )
    })?;
    Ok(PointStamped {
        header: Header::new(Time::ZERO, &m.header.frame_id),
        point: Point {
            x: m.point.x,
            y: m.point.y,
            z: m.point.z,
        },
    })
}

type Handler = Box<dyn FnMut(PointStamped) + Send>;

/// The goal inputs of the live view: one node goal handler per topic.
pub struct GoalInputs {
    handlers: Vec<(&'static str, Mutex<Handler>)>,
    shared: Arc<Mutex<Shared>>,
    limiter: Mutex<crate::node::shared::WarnLimiter>,
}

impl GoalInputs {
    /// Goal inputs into `shared` for a node whose base frame is `base`.
    pub fn new(shared: &Arc<Mutex<Shared>>, base: &str) -> Self {
        let handlers = GOAL_TOPICS
            .iter()
            .map(|t| {
                // The handler's messages name the field as "foxglove /goal ...".
                let topic: &'static str = Box::leak(format!("foxglove {t}").into_boxed_str());
                let h: Handler = Box::new(crate::node::ros::goal_handler(
                    shared,
                    topic,
                    base,
                    inputs::stamped_point,
                ));
                (*t, Mutex::new(h))
            })
            .collect();
        Self {
            handlers,
            shared: shared.clone(),
            limiter: Mutex::new(Default::default()),
        }
    }

    /// Whether `topic` is one of the goal inputs.
    pub fn accepts(&self, topic: &str) -> bool {
        self.handlers.iter().any(|(t, _)| *t == topic)
    }

    /// One message on client channel `topic` with `encoding`: to the goal handler if it
    /// decodes, else a (rate-limited) warning naming the field and a rejected input.
    pub fn handle(&self, topic: &str, encoding: &str, payload: &[u8]) {
        let Some((t, handler)) = self.handlers.iter().find(|(t, _)| *t == topic) else {
            return;
        };
        let decoded = if encoding == "json" {
            decode(topic, payload)
        } else {
            Err(Error::input(
                format!("foxglove {topic}"),
                format!("encoding '{encoding}' is not json; message ignored"),
            ))
        };
        match decoded {
            Ok(msg) => (handler.lock().expect("goal handler"))(msg),
            Err(e) => {
                self.shared.lock().expect("shared state").rejected_inputs += 1;
                self.limiter.lock().expect("limiter").warn(t, &e);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Params;

    fn inputs() -> (GoalInputs, Arc<Mutex<Shared>>) {
        let shared = Arc::new(Mutex::new(Shared::new(Params::new())));
        (GoalInputs::new(&shared, "base_link"), shared)
    }

    #[test]
    fn a_json_goal_sets_the_goal_like_the_goal_topic() {
        let (g, shared) = inputs();
        g.handle(
            "/goal",
            "json",
            br#"{"header":{"frame_id":"base_link","stamp":{"sec":1,"nsec":2}},"point":{"x":2.5,"y":-1.0,"z":0}}"#,
        );
        let s = shared.lock().unwrap();
        assert_eq!((s.goal.x, s.goal.y, s.goal_generation), (2.5, -1.0, 1));
        assert_eq!(s.rejected_inputs, 0);
    }

    #[test]
    fn a_bad_goal_is_rejected_and_counted_the_goal_kept() {
        let (g, shared) = inputs();
        let before = shared.lock().unwrap().goal;
        let bad: [(&str, &[u8]); 5] = [
            ("json", br#"{"point":{"x":"NaN","y":1}}"#),
            ("json", br#"{"point":{"x":1e300,"y":1}}"#), // outside the workspace bound
            (
                "json",
                br#"{"header":{"frame_id":"map"},"point":{"x":1,"y":1}}"#,
            ), // other frame
            ("json", b"not json"),
            ("cbor", br#"{"point":{"x":1,"y":1}}"#),
        ];
        for (enc, payload) in bad {
            g.handle("/clicked_point", enc, payload);
        }
        let s = shared.lock().unwrap();
        assert_eq!(s.goal, before);
        assert_eq!((s.goal_generation, s.rejected_inputs), (0, 5));
    }

    #[test]
    fn an_empty_frame_is_the_base_frame_and_other_topics_are_not_inputs() {
        let (g, shared) = inputs();
        g.handle("/goal", "json", br#"{"point":{"x":1.0,"y":2.0}}"#);
        g.handle("/obstacle", "json", br#"{"point":{"x":3.0,"y":3.0}}"#);
        assert!(!g.accepts("/obstacle") && g.accepts("/clicked_point"));
        let s = shared.lock().unwrap();
        assert_eq!((s.goal.x, s.goal.y, s.goal_generation), (1.0, 2.0, 1));
    }

    #[test]
    fn decode_names_the_topic() {
        let e = decode("/goal", br#"{"point":{"y":1}}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("foxglove /goal") && e.contains("x"), "{e}");
    }
}
