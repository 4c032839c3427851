//! What the node records with `--record`: its three streams, each with its type's schema and
//! the QoS the node offers ([`super::stream_qos`]), into a bag written by [`crate::bag::record`].

use super::{NodeError, NodeParams, STREAM_DEPTH};
use crate::bag::file::Output;
use crate::bag::mcap_file::WriterTopic;
use crate::bag::{RecordOptions, RecordStats, Recorder, Tap};
use crate::msgs::{DiagnosticArray, JointTrajectory, RosMessage, ZmpState};
use std::sync::Arc;
use std::sync::atomic::Ordering;

/// Topic index of `/joint_trajectory` in a node bag.
pub(crate) const TRAJECTORY: usize = 0;
/// Topic index of `/zmp`.
pub(crate) const ZMP: usize = 1;
/// Topic index of `/diagnostics`.
pub(crate) const DIAGNOSTICS: usize = 2;

/// rosbag2's way of writing an infinite QoS duration (as `rmw` reports it).
const INFINITE: &str = "{sec: 9223372036, nsec: 854775807}";

/// The offered QoS of the node's streams ([`super::stream_qos`]: reliable or best-effort,
/// keep-last `depth`, transient-local, automatic liveliness, no deadline or lifespan) as rosbag2's v9
/// YAML list.
fn stream_qos_yaml(depth: usize, reliable: bool) -> String {
    let reliability = if reliable { "reliable" } else { "best_effort" };
    format!(
        "- history: keep_last\n  depth: {depth}\n  reliability: {reliability}\n  durability: transient_local\n  \
         deadline: {INFINITE}\n  lifespan: {INFINITE}\n  liveliness: automatic\n  \
         liveliness_lease_duration: {INFINITE}\n  avoid_ros_namespace_conventions: false\n"
    )
}

/// The topic `name` of type `M` as the node offers it.
fn topic<M: RosMessage>(name: &str, reliable: bool) -> WriterTopic {
    WriterTopic {
        name: name.into(),
        type_name: M::DEFINITION.full_name(),
        definition: M::DEFINITION.schema(),
        qos_yaml: stream_qos_yaml(STREAM_DEPTH, reliable),
    }
}

/// The topics of a node bag, in [`TRAJECTORY`], [`ZMP`], [`DIAGNOSTICS`] order; the two streams
/// `reliable` or best-effort as offered, `/diagnostics` always reliable.
fn node_topics(reliable: bool) -> Vec<WriterTopic> {
    vec![
        topic::<JointTrajectory>("/joint_trajectory", reliable),
        topic::<ZmpState>("/zmp", reliable),
        topic::<DiagnosticArray>("/diagnostics", true),
    ]
}

/// The recorder and its two taps (servo, diagnostics) when `record_dir` is set.
pub(crate) type Recording = (Option<Recorder>, Option<Tap>, Option<Tap>);

/// The recorder's state as the node's thread sees it.
pub(crate) struct Watch {
    stats: Arc<RecordStats>,
    told: bool,
    /// Messages dropped as of the last [`Self::dropped_since`].
    dropped_seen: u64,
}

impl Watch {
    /// Watch `recorder`.
    pub(crate) fn new(recorder: &Recorder) -> Watch {
        Watch {
            stats: Arc::clone(&recorder.stats),
            told: false,
            dropped_seen: 0,
        }
    }

    /// Messages written so far, messages dropped so far, and how many of those are new since the
    /// last call.
    pub(crate) fn dropped_since(&mut self) -> (u64, u64, u64) {
        let written = self.stats.written.load(Ordering::Relaxed);
        let dropped = self.stats.dropped.load(Ordering::Relaxed);
        let new = dropped.saturating_sub(self.dropped_seen);
        self.dropped_seen = dropped;
        (written, dropped, new)
    }

    /// Why a write error stopped the recording, if one did; and whether this is the first call
    /// that sees it (to log it once).
    pub(crate) fn failure(&mut self) -> (Option<&str>, bool) {
        let why = self.stats.failure();
        let first = why.is_some() && !self.told;
        self.told |= first;
        (why, first)
    }
}

/// Buffers per tap: room for [`POOL_S`] of ticks at `rate` Hz, two messages a tick, and at
/// least 1024.
fn pool_for(rate: f64) -> usize {
    ((2.0 * rate * POOL_S).ceil() as usize).max(1024)
}

/// How long the bag writer may fall behind before messages are dropped, s.
const POOL_S: f64 = 2.0;

/// How the node records into `params.record_dir`.
fn options(params: &NodeParams) -> RecordOptions {
    RecordOptions {
        dir: params.record_dir.clone().into(),
        compression: params.record_compression,
        chunk_size: u64::from(params.record_chunk_kib) * 1024,
        // Two seconds of ticks (two messages each) may wait for the writer: a synced chunk on a
        // busy disk has been seen to hold it for over half a second.
        pool: pool_for(params.servo_rate_hz),
        buffer_bytes: 4096,
        output: Output::disk(params.record_fsync),
    }
}

/// Start recording when `params.record_dir` is set; the streams are offered `reliable` or not.
pub(crate) fn start(params: &NodeParams, reliable: bool) -> Result<Recording, NodeError> {
    if params.record_dir.is_empty() {
        return Ok((None, None, None));
    }
    let (rec, mut taps) = Recorder::start(&options(params), node_topics(reliable), 2)
        .map_err(|e| NodeError::Record(e.to_string()))?;
    let diag = taps.pop();
    let servo = taps.pop();
    Ok((Some(rec), servo, diag))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pools_hold_two_seconds_of_ticks() {
        // Two messages a tick for two seconds; never under 1024.
        assert_eq!(pool_for(1000.0), 4000);
        assert_eq!(pool_for(100.0), 1024);
    }

    #[test]
    fn qos_is_yaml_rosbags_reads() {
        let v: serde_yaml::Value = serde_yaml::from_str(&stream_qos_yaml(10, true)).expect("yaml");
        assert_eq!(v[0]["depth"], 10);
        assert_eq!(v[0]["reliability"], "reliable");
        let v: serde_yaml::Value = serde_yaml::from_str(&stream_qos_yaml(10, false)).expect("yaml");
        assert_eq!(v[0]["reliability"], "best_effort");
        assert_eq!(v[0]["durability"], "transient_local");
        assert_eq!(v[0]["deadline"]["nsec"], 854775807);
    }

    #[test]
    fn record_fsync_reaches_the_writer() {
        let mut p = NodeParams {
            record_dir: "/tmp/x".into(),
            ..Default::default()
        };
        assert!(options(&p).output.fsync, "on by default");
        p.record_fsync = false;
        assert!(!options(&p).output.fsync);
        assert_eq!(options(&p).chunk_size, 1024 * 1024);
    }

    #[test]
    fn node_topics_name_their_types() {
        let t = node_topics(false);
        let q: serde_yaml::Value = serde_yaml::from_str(&t[DIAGNOSTICS].qos_yaml).expect("yaml");
        assert_eq!(q[0]["reliability"], "reliable", "diagnostics stay reliable");
        assert_eq!(t[TRAJECTORY].name, "/joint_trajectory");
        assert_eq!(
            t[TRAJECTORY].type_name,
            "trajectory_msgs/msg/JointTrajectory"
        );
        assert_eq!(t[ZMP].type_name, "re_gait_msgs/msg/ZmpState");
        assert_eq!(
            t[DIAGNOSTICS].type_name,
            "diagnostic_msgs/msg/DiagnosticArray"
        );
        assert!(t[ZMP].definition.contains("\nMSG: std_msgs/Header\n"));
        let q: serde_yaml::Value = serde_yaml::from_str(&t[ZMP].qos_yaml).expect("yaml");
        assert_eq!(q[0]["depth"], STREAM_DEPTH);
    }
}
