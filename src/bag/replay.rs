//! `re-gait replay`: publish a bag's messages on their topics with their original types, at
//! their recorded timing (scaled by a rate), as `ros2 bag play` does.
//!
//! Messages go out as the bag's CDR bytes, whatever their type: [`RawCdr`] serialises as the
//! recorded body byte for byte (a CDR tuple of octets has no length and no padding), behind the
//! encapsulation header the publisher writes, so types unknown to this program replay exactly.
//! A reader thread reads ahead (decompressing chunks) so the publishing thread only waits and
//! sends.

use super::read::{Bag, BagMessage, TopicInfo};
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
use std::sync::mpsc;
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

/// How to replay.
#[derive(Clone, Debug)]
pub struct ReplayOptions {
    /// Speed factor: 2 plays twice as fast. In (0, 1000].
    pub rate: f64,
    /// Start again at the end, until stopped.
    pub repeat: bool,
    /// Only these topics (all when empty).
    pub topics: Vec<String>,
    /// Wait up to this long for every replayed topic to have a subscriber before starting.
    pub wait_for_subscribers: Option<Duration>,
    /// Wait this long before the first message.
    pub delay: Duration,
    /// DDS domain.
    pub domain_id: u16,
    /// Wait for each message by yielding (not sleeping) over this last stretch before it is
    /// due: timing to well under a millisecond at the cost of a busy core while messages are
    /// this close together. Zero: sleep only, as `ros2 bag play` does.
    pub spin: Duration,
}

/// What a replay did.
#[derive(Clone, Debug, Default)]
pub struct ReplayReport {
    /// Messages published, per replayed topic: (topic, count).
    pub published: Vec<(String, u64)>,
    /// Publishes the middleware refused.
    pub failed: u64,
    /// How late each publish was against its scheduled time, ms: p50, p99, max.
    pub late_ms: (f64, f64, f64),
    /// Passes through the bag.
    pub passes: u64,
    /// A storage file was cut off; its complete chunks were played.
    pub truncated: bool,
    /// Damaged chunks left out (found in the first pass), one line each.
    pub skipped: Vec<String>,
}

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

fn dds<E: std::fmt::Display>(what: &'static str) -> impl FnOnce(E) -> BagError {
    move |e| BagError::Dds(format!("{what}: {e}"))
}

/// Sleep until `spin` before `deadline`, then yield until it (sleeps can wake tens of
/// milliseconds late on a loaded machine); false when `stop` was set meanwhile.
fn wait_until(deadline: Instant, spin: Duration, stop: &AtomicBool) -> bool {
    loop {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        let now = Instant::now();
        if now >= deadline {
            return true;
        }
        let left = deadline - now;
        if left > spin {
            std::thread::sleep((left - spin).min(Duration::from_millis(100)));
        } else {
            std::thread::yield_now();
        }
    }
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Replay `bag` until its end (or forever with `repeat`) or until `stop` is set.
pub fn replay(
    bag: Bag,
    opts: &ReplayOptions,
    stop: Arc<AtomicBool>,
) -> Result<ReplayReport, BagError> {
    if !(opts.rate > 0.0 && opts.rate <= 1000.0) {
        return Err(BagError::Invalid(format!(
            "--rate {} is outside (0, 1000]",
            opts.rate
        )));
    }
    for t in &opts.topics {
        if !bag.topics.iter().any(|b| b.name == *t) {
            return Err(BagError::Invalid(format!(
                "--topics: {t} is not in the bag (it has {})",
                bag.topics
                    .iter()
                    .map(|b| b.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
    }
    let chosen: Vec<bool> = bag
        .topics
        .iter()
        .map(|t| opts.topics.is_empty() || opts.topics.contains(&t.name))
        .collect();
    let listed: u64 = bag
        .topics
        .iter()
        .zip(&chosen)
        .filter(|(_, c)| **c)
        .map(|(t, _)| t.listed_count)
        .sum();
    let summary_needed = listed == 0;
    if summary_needed {
        // metadata.yaml may be provisional (a killed recorder): count for real.
        let s = bag.summary()?;
        let n: u64 = s
            .counts
            .iter()
            .zip(&chosen)
            .filter(|(_, c)| **c)
            .map(|(n, _)| n)
            .sum();
        if n == 0 {
            return Err(BagError::Invalid(format!(
                "{}: the bag has no messages{}",
                bag.dir.display(),
                if opts.topics.is_empty() {
                    String::new()
                } else {
                    " on the chosen topics".into()
                }
            )));
        }
    }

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
    }
    if !wait_until(Instant::now() + opts.delay, Duration::ZERO, &stop) {
        return Ok(ReplayReport::default());
    }

    let names: Vec<String> = bag.topics.iter().map(|t| t.name.clone()).collect();
    // The reader thread: messages of the chosen topics, `None` at the end of each pass.
    let (tx, rx) = mpsc::sync_channel::<Result<Option<BagMessage>, BagError>>(4096);
    let repeat = opts.repeat;
    let stop_reader = Arc::clone(&stop);
    let chosen_reader = chosen.clone();
    let reader = std::thread::Builder::new()
        .name("re_gait player reader".into())
        .spawn(move || -> (bool, Vec<String>) {
            let mut truncated = false;
            // From the first pass only: with --loop the later passes find the same.
            let mut skipped: Option<Vec<String>> = None;
            loop {
                let r = bag.for_each(|m| {
                    if chosen_reader[m.topic] && tx.send(Ok(Some(m))).is_err() {
                        return Ok(false);
                    }
                    Ok(!stop_reader.load(Ordering::Relaxed))
                });
                match r {
                    Ok(end) => {
                        truncated |= end.truncated;
                        skipped.get_or_insert_with(|| {
                            end.skipped.iter().map(|c| c.to_string()).collect()
                        });
                    }
                    Err(e) => {
                        let _ = tx.send(Err(e));
                        return (truncated, skipped.unwrap_or_default());
                    }
                }
                if tx.send(Ok(None)).is_err() || !repeat || stop_reader.load(Ordering::Relaxed) {
                    return (truncated, skipped.unwrap_or_default());
                }
            }
        })
        .map_err(|e| BagError::Dds(format!("the reader thread: {e}")))?;

    let mut report = ReplayReport::default();
    let mut counts = vec![0u64; chosen.len()];
    let mut late = Vec::new();
    let mut origin: Option<(Instant, u64)> = None;
    let mut result = Ok(());
    for item in rx.iter() {
        let m = match item {
            Ok(Some(m)) => m,
            Ok(None) => {
                report.passes += 1;
                origin = None;
                continue;
            }
            Err(e) => {
                result = Err(e);
                break;
            }
        };
        if m.data.len() < 4 || m.data[..2] != CDR_LE[..2] {
            result = Err(BagError::Invalid(format!(
                "topic {}: a message that is not little-endian CDR (encapsulation {:02x?})",
                names[m.topic],
                &m.data[..m.data.len().min(4)]
            )));
            break;
        }
        // The first message of a pass goes out 5 ms from now, so it is on time too.
        let (start, first) =
            *origin.get_or_insert((Instant::now() + Duration::from_millis(5), m.log_time));
        let offset = m.log_time.saturating_sub(first) as f64 / opts.rate;
        let due = start + Duration::from_nanos(offset as u64);
        if !wait_until(due, opts.spin, &stop) {
            break;
        }
        late.push(Instant::now().saturating_duration_since(due).as_secs_f64() * 1e3);
        if let Some(p) = &pubs[m.topic] {
            match p.publish(RawCdr { data: m.data }) {
                Ok(()) => counts[m.topic] += 1,
                Err(_) => report.failed += 1,
            }
        }
    }
    stop.store(true, Ordering::Relaxed);
    drop(rx);
    (report.truncated, report.skipped) = reader.join().unwrap_or_default();
    // Reliable delivery of the last messages needs the writers alive a little longer.
    std::thread::sleep(Duration::from_millis(500));
    result?;
    report.published = pubs
        .iter()
        .zip(&counts)
        .enumerate()
        .filter(|(_, (p, _))| p.is_some())
        .map(|(i, (_, n))| (names[i].clone(), *n))
        .collect();
    let p50 = percentile(&mut late, 0.5);
    let p99 = percentile(&mut late, 0.99);
    let max = late.iter().copied().fold(0.0, f64::max);
    report.late_ms = (p50, p99, max);
    Ok(report)
}
