//! `re-gait replay`: publish a bag's messages on their topics with their original types, at
//! their recorded timing (scaled by a rate), as `ros2 bag play` does.
//!
//! Messages go out as the bag's CDR bytes, whatever their type: [`RawCdr`] serialises as the
//! recorded body byte for byte (a CDR tuple of octets has no length and no padding), behind the
//! encapsulation header the publisher writes, so types unknown to this program replay exactly.
//! The timing, the read-ahead and the passes of `--loop` are [`super::play`]'s; this module adds
//! the DDS publishers.

use super::play::{PlayOptions, PlayReport, chosen_topics, play_chosen, wait_until};
use super::read::{Bag, TopicInfo};
use super::{BagError, CDR_LE};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher,
    QosProfile,
};
use serde::ser::SerializeTuple;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A recorded message body (the CDR after its 4-byte encapsulation header).
pub(crate) struct RawCdr {
    data: Vec<u8>,
}

impl Serialize for RawCdr {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let body = &self.data[CDR_LE.len()..];
        let mut t = s.serialize_tuple(body.len())?;
        for b in body {
            t.serialize_element(b)?;
        }
        t.end()
    }
}

impl<'de> Deserialize<'de> for RawCdr {
    fn deserialize<D: Deserializer<'de>>(_: D) -> Result<Self, D::Error> {
        Err(serde::de::Error::custom(
            "RawCdr is only published, never received",
        ))
    }
}

impl ros2_client::Message for RawCdr {}

/// How to replay: what to play ([`PlayOptions`]) and how to meet the subscribers.
#[derive(Clone, Debug)]
pub struct ReplayOptions {
    /// Rate, loop, topics and timing.
    pub play: PlayOptions,
    /// Wait up to this long for every replayed topic to have a subscriber before starting (then
    /// [`MATCH_SETTLE`] more for the subscribers' side of discovery).
    pub wait_for_subscribers: Option<Duration>,
    /// Wait this long before the first message.
    pub delay: Duration,
    /// DDS domain.
    pub domain_id: u16,
}

/// What a replay did.
pub type ReplayReport = PlayReport;

fn qos_for(topic: &TopicInfo) -> QosProfile {
    let transient = serde_yaml::from_str::<serde_yaml::Value>(&topic.qos_yaml)
        .ok()
        .and_then(|v| v.get(0).and_then(|p| p.get("durability")).cloned())
        .is_some_and(|d| d.as_str() == Some("transient_local") || d.as_u64() == Some(1));
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(100)))
        .durability(if transient {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        })
        .history(History::KeepLast { depth: 1000 })
}

/// After the player's writers have matched their subscribers, how long it gives the subscribers
/// to match the writers in return before the first message (measured: without it a Cyclone DDS
/// subscriber already running missed the first message of 300).
const MATCH_SETTLE: Duration = Duration::from_millis(250);

fn dds<E: std::fmt::Display>(what: &'static str) -> impl FnOnce(E) -> BagError {
    move |e| BagError::Dds(format!("{what}: {e}"))
}

/// Replay `bag` until its end (or forever with `repeat`) or until `stop` is set.
pub fn replay(
    bag: Bag,
    opts: &ReplayOptions,
    stop: Arc<AtomicBool>,
) -> Result<ReplayReport, BagError> {
    let chosen = chosen_topics(&bag, &opts.play)?;

    let ctx = Context::with_options(ContextOptions::new().domain_id(opts.domain_id))
        .map_err(dds("the DDS participant"))?;
    let mut node: Node = ctx
        .new_node(
            NodeName::new("/", "re_gait_player").map_err(dds("the node name"))?,
            NodeOptions::new().enable_rosout(false),
        )
        .map_err(dds("the node"))?;
    let mut pubs: Vec<Option<Publisher<RawCdr>>> = Vec::new();
    for (t, &c) in bag.topics.iter().zip(&chosen) {
        if !c {
            pubs.push(None);
            continue;
        }
        let (pkg, ty) = t.package_and_type()?;
        let name = Name::parse(&t.name)
            .map_err(|e| BagError::Invalid(format!("topic name {:?}: {e}", t.name)))?;
        let qos = qos_for(t);
        let topic = node
            .create_topic(&name, MessageTypeName::new(pkg, ty), &qos)
            .map_err(dds("a topic"))?;
        pubs.push(Some(
            node.create_publisher::<RawCdr>(&topic, Some(qos))
                .map_err(dds("a publisher"))?,
        ));
    }
    let spinner = node.spinner().map_err(dds("the spinner"))?;
    std::thread::Builder::new()
        .name("re_gait player spinner".into())
        .spawn(move || {
            let _ = crate::exec::block_on(spinner.spin());
        })
        .map_err(|e| BagError::Dds(format!("the spinner thread: {e}")))?;

    if let Some(limit) = opts.wait_for_subscribers {
        let t0 = Instant::now();
        while pubs
            .iter()
            .flatten()
            .any(|p| p.get_subscription_count(&node) == 0)
        {
            if t0.elapsed() > limit || stop.load(Ordering::Relaxed) {
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        // The writer has matched each subscriber; the subscriber may not have matched the
        // writer yet (its half of discovery), and a volatile reader drops what came before.
        if !wait_until(Instant::now() + MATCH_SETTLE, Duration::ZERO, &stop) {
            return Ok(ReplayReport::default());
        }
    }
    if !wait_until(Instant::now() + opts.delay, Duration::ZERO, &stop) {
        return Ok(ReplayReport::default());
    }

    let report = play_chosen(bag, &opts.play, chosen, stop, |topic, data| {
        pubs[topic]
            .as_ref()
            .is_some_and(|p| p.publish(RawCdr { data }).is_ok())
    });
    // Reliable delivery of the last messages needs the writers alive a little longer.
    std::thread::sleep(Duration::from_millis(500));
    report
}
