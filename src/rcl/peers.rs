//! Other nodes of the same name on the domain. Two nodes with one fully-qualified name
//! publish the same topics and serve the same parameter services, so their
//! `joint_states` interleave and a parameter set reaches either: ROS 2 itself does not
//! prevent it (rcl only warns), so the node warns, once per other participant, when the
//! graph (`ros_discovery_info`, through ros2-client's node events) shows one.

use std::collections::BTreeSet;

use futures::{Stream, StreamExt};
use ros2_client::entities_info::ParticipantEntitiesInfo;
use ros2_client::{Gid, NodeEvent};

/// Remembers which participants were already reported.
#[derive(Debug)]
pub struct DuplicateWatch {
    own: Gid,
    fqn: String,
    reported: BTreeSet<Gid>,
}

impl DuplicateWatch {
    /// Watches for nodes named `fqn` (e.g. `/arm8r`) outside our participant `own`.
    pub fn new(own: Gid, fqn: &str) -> Self {
        Self {
            own,
            fqn: fqn.to_string(),
            reported: BTreeSet::new(),
        }
    }

    /// The warning to give for `info`, if it shows a node of our name in a participant
    /// not reported yet (a participant announces its nodes again at every change).
    pub fn check(&mut self, info: &ParticipantEntitiesInfo) -> Option<String> {
        let gid = info.gid();
        if gid == self.own
            || self.reported.contains(&gid)
            || !info
                .nodes()
                .iter()
                .any(|n| n.fully_qualified_name() == self.fqn)
        {
            return None;
        }
        self.reported.insert(gid);
        Some(format!(
            "another node named {} is on this domain (participant {gid:?}): both publish the \
             same topics (joint_states interleave) and either may take a parameter set; give \
             each its own name or namespace (--ros-args -r __node:=NAME or -r __ns:=/NS)",
            self.fqn
        ))
    }
}

/// Logs [`DuplicateWatch`]'s findings at ERROR (a twin applies every goal and set too) for the graph events of `events` (ros2-client's
/// `Node::status_receiver`) until they end (the node's spinner stops).
pub async fn warn_duplicates(events: impl Stream<Item = NodeEvent>, mut watch: DuplicateWatch) {
    futures::pin_mut!(events);
    while let Some(event) = events.next().await {
        if let NodeEvent::ParticipantEntities(info) = event {
            if let Some(w) = watch.check(&info) {
                tracing::error!("{w}");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::entities_info::NodeEntitiesInfo;
    use ros2_client::NodeName;

    fn gid(b: u8) -> Gid {
        let mut guid = [0u8; 16];
        guid[0] = b;
        Gid::from(rustdds::GUID::from_bytes(guid))
    }

    fn info(participant: u8, nodes: &[(&str, &str)]) -> ParticipantEntitiesInfo {
        let nodes = nodes
            .iter()
            .map(|(ns, n)| NodeEntitiesInfo::new(NodeName::new(ns, n).unwrap()))
            .collect();
        ParticipantEntitiesInfo::new(gid(participant), nodes)
    }

    #[test]
    fn warns_once_per_other_participant_with_our_name() {
        let mut w = DuplicateWatch::new(gid(1), "/arm8r");
        assert_eq!(w.check(&info(1, &[("/", "arm8r")])), None, "that is us");
        assert_eq!(w.check(&info(2, &[("/", "talker")])), None);
        assert_eq!(
            w.check(&info(3, &[("/left", "arm8r")])),
            None,
            "other namespace"
        );
        let text = w
            .check(&info(2, &[("/", "talker"), ("/", "arm8r")]))
            .unwrap();
        assert!(text.contains("another node named /arm8r"), "{text}");
        assert_eq!(w.check(&info(2, &[("/", "arm8r")])), None, "reported once");
        assert!(
            w.check(&info(4, &[("/", "arm8r")])).is_some(),
            "a third one"
        );
    }
}
