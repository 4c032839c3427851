//! Playing a bag at its recorded timing, without DDS: a reader thread reads the messages ahead
//! (decompressing chunks), and [`play`] hands each to a sink when it is due, scaled by a rate,
//! once or pass after pass (`repeat`). `re-gait replay` is this with DDS publishers as the sink
//! ([`super::replay`]).
//!
//! Memory does not grow with the passes: the read-ahead is a bounded channel, each pass's reader
//! state is dropped at its end, and lateness is kept as a fixed histogram ([`Lateness`]), not as
//! one value per message (which grew by 8 bytes a message, about 0.6 MB/s at 75 000 messages per
//! second, for as long as `--loop` ran).

use super::BagError;
use super::read::{Bag, BagMessage};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How to play.
#[derive(Clone, Debug)]
pub struct PlayOptions {
    /// Speed factor: 2 plays twice as fast. In (0, 1000].
    pub rate: f64,
    /// Start again at the end, until stopped.
    pub repeat: bool,
    /// Only these topics (all when empty).
    pub topics: Vec<String>,
    /// Wait for each message by yielding (not sleeping) over this last stretch before it is
    /// due: timing to well under a millisecond at the cost of a busy core while messages are
    /// this close together. Zero: sleep only, as `ros2 bag play` does.
    pub spin: Duration,
}

/// What a play did.
#[derive(Clone, Debug, Default)]
pub struct PlayReport {
    /// Messages handed out and accepted, per played topic: (topic, count).
    pub published: Vec<(String, u64)>,
    /// Messages the sink refused.
    pub failed: u64,
    /// How late each message was handed out against its scheduled time, ms: p50, p99 (each to
    /// within 0.4 %, see [`Lateness`]), max.
    pub late_ms: (f64, f64, f64),
    /// Passes through the bag.
    pub passes: u64,
    /// A storage file was cut off; its complete chunks were played.
    pub truncated: bool,
    /// Damaged chunks left out (found in the first pass), one line each.
    pub skipped: Vec<String>,
}

/// Lateness values, ns, in a histogram of fixed size: exact below 128 ns, then 128 buckets per
/// power of two (each 1/128 of its octave wide), up to 2^40 ns (about 18 minutes; later values
/// count in the last bucket). A quantile is the middle of its bucket, so it is within 1/256
/// (0.4 %) of the exact value; the maximum is kept exactly. About 34 KiB, allocated once.
#[derive(Clone, Debug)]
pub struct Lateness {
    counts: Vec<u64>,
    total: u64,
    max_ns: u64,
}

/// Sub-buckets per octave, as a power of two.
const SUB_BITS: u32 = 7;
const SUB: u64 = 1 << SUB_BITS;
/// The highest octave kept: values from 2^40 ns on count in the last bucket.
const TOP_BIT: u32 = 39;
const BUCKETS: usize = (SUB + (TOP_BIT - SUB_BITS + 1) as u64 * SUB) as usize;

impl Default for Lateness {
    fn default() -> Self {
        Lateness {
            counts: vec![0; BUCKETS],
            total: 0,
            max_ns: 0,
        }
    }
}

impl Lateness {
    fn bucket(ns: u64) -> usize {
        if ns < SUB {
            return ns as usize;
        }
        let top = (63 - ns.leading_zeros()).min(TOP_BIT);
        let ns = ns.min((1u64 << (TOP_BIT + 1)) - 1);
        let shift = top - SUB_BITS;
        (SUB + u64::from(shift) * SUB + ((ns >> shift) - SUB)) as usize
    }

    /// The middle of bucket `i`, ns.
    fn middle(i: usize) -> f64 {
        let i = i as u64;
        if i < SUB {
            return i as f64;
        }
        let shift = (i - SUB) / SUB;
        let low = (SUB + (i - SUB) % SUB) << shift;
        low as f64 + ((1u64 << shift) as f64 - 1.0) / 2.0
    }

    /// Count one value.
    pub fn record(&mut self, ns: u64) {
        self.counts[Self::bucket(ns)] += 1;
        self.total += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    /// Values counted.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// The largest value, ns.
    pub fn max_ns(&self) -> u64 {
        self.max_ns
    }

    /// The value of rank `round((count - 1) q)` in sorted order, ns (within 0.4 %, at most the
    /// maximum); 0 when empty.
    pub fn quantile_ns(&self, q: f64) -> f64 {
        if self.total == 0 {
            return 0.0;
        }
        let rank = ((self.total - 1) as f64 * q.clamp(0.0, 1.0)).round() as u64;
        let mut seen = 0;
        for (i, &n) in self.counts.iter().enumerate() {
            seen += n;
            if seen > rank {
                return Self::middle(i).min(self.max_ns as f64);
            }
        }
        self.max_ns as f64
    }

    /// Heap bytes held (constant: the histogram never grows).
    pub fn heap_bytes(&self) -> usize {
        self.counts.capacity() * std::mem::size_of::<u64>()
    }
}

/// Which of `bag`'s topics `opts` plays (all when `opts.topics` is empty); an error for a rate
/// outside (0, 1000], a topic the bag lacks, or nothing to play.
pub(crate) fn chosen_topics(bag: &Bag, opts: &PlayOptions) -> Result<Vec<bool>, BagError> {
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
    if listed == 0 {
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
    Ok(chosen)
}

/// Sleep until `spin` before `deadline`, then yield until it (sleeps can wake tens of
/// milliseconds late on a loaded machine); false when `stop` was set meanwhile.
pub(crate) fn wait_until(deadline: Instant, spin: Duration, stop: &AtomicBool) -> bool {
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

/// What the reader thread sends: a message, the end of a pass (`None`), or why it stopped.
type Item = Result<Option<BagMessage>, BagError>;

/// The reader thread's work: pass after pass (one without `repeat`) of the chosen topics'
/// messages into `tx`, `None` after each pass, until `stop` or the receiver is gone. Returns
/// whether a file was cut off and the damaged chunks of the first pass.
fn read_passes(
    bag: &Bag,
    chosen: &[bool],
    repeat: bool,
    stop: &AtomicBool,
    tx: &mpsc::SyncSender<Item>,
) -> (bool, Vec<String>) {
    let mut truncated = false;
    // From the first pass only: with --loop the later passes find the same.
    let mut skipped: Option<Vec<String>> = None;
    loop {
        let r = bag.for_each(|m| {
            if chosen[m.topic] && tx.send(Ok(Some(m))).is_err() {
                return Ok(false);
            }
            Ok(!stop.load(Ordering::Relaxed))
        });
        match r {
            Ok(end) => {
                truncated |= end.truncated;
                skipped.get_or_insert_with(|| end.skipped.iter().map(|c| c.to_string()).collect());
            }
            Err(e) => {
                let _ = tx.send(Err(e));
                return (truncated, skipped.unwrap_or_default());
            }
        }
        if tx.send(Ok(None)).is_err() || !repeat || stop.load(Ordering::Relaxed) {
            return (truncated, skipped.unwrap_or_default());
        }
    }
}

/// Messages read ahead of the one due.
const READ_AHEAD: usize = 4096;

/// Play `bag` until its end (or forever with `repeat`) or until `stop` is set, handing each
/// message to `publish` when it is due: the index of its topic among `bag`'s topics (in
/// `metadata.yaml` order) and its CDR bytes with the 4-byte encapsulation header. `publish`
/// returns whether it took the message (a refusal is counted in [`PlayReport::failed`]). The
/// first message of each pass is due 5 ms after that pass begins. `stop` is set on return.
pub fn play(
    bag: Bag,
    opts: &PlayOptions,
    stop: Arc<AtomicBool>,
    publish: impl FnMut(usize, Vec<u8>) -> bool,
) -> Result<PlayReport, BagError> {
    let chosen = chosen_topics(&bag, opts)?;
    play_chosen(bag, opts, chosen, stop, publish)
}

/// [`play`] of the topics `chosen` (from [`chosen_topics`]).
pub(crate) fn play_chosen(
    bag: Bag,
    opts: &PlayOptions,
    chosen: Vec<bool>,
    stop: Arc<AtomicBool>,
    mut publish: impl FnMut(usize, Vec<u8>) -> bool,
) -> Result<PlayReport, BagError> {
    let names: Vec<String> = bag.topics.iter().map(|t| t.name.clone()).collect();
    let (tx, rx) = mpsc::sync_channel::<Item>(READ_AHEAD);
    let repeat = opts.repeat;
    let stop_reader = Arc::clone(&stop);
    let chosen_reader = chosen.clone();
    let reader = std::thread::Builder::new()
        .name("re_gait player reader".into())
        .spawn(move || read_passes(&bag, &chosen_reader, repeat, &stop_reader, &tx))
        .map_err(|e| BagError::Invalid(format!("the player's reader thread: {e}")))?;

    let mut report = PlayReport::default();
    let mut counts = vec![0u64; chosen.len()];
    let mut late = Lateness::default();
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
        if m.data.len() < 4 || m.data[..2] != super::CDR_LE[..2] {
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
        let late_ns = Instant::now().saturating_duration_since(due).as_nanos();
        late.record(u64::try_from(late_ns).unwrap_or(u64::MAX));
        if publish(m.topic, m.data) {
            counts[m.topic] += 1;
        } else {
            report.failed += 1;
        }
    }
    stop.store(true, Ordering::Relaxed);
    drop(rx);
    (report.truncated, report.skipped) = reader.join().unwrap_or_default();
    result?;
    report.published = chosen
        .iter()
        .zip(&counts)
        .enumerate()
        .filter(|(_, (c, _))| **c)
        .map(|(i, (_, n))| (names[i].clone(), *n))
        .collect();
    report.late_ms = (
        late.quantile_ns(0.5) * 1e-6,
        late.quantile_ns(0.99) * 1e-6,
        late.max_ns() as f64 * 1e-6,
    );
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exact(v: &mut [u64], q: f64) -> f64 {
        v.sort_unstable();
        v[((v.len() - 1) as f64 * q).round() as usize] as f64
    }

    #[test]
    fn quantiles_are_within_their_bucket_of_the_exact_ones() {
        // A spread of lateness values from 0 ns to 10 s (a fixed LCG: no seed to manage).
        let mut x: u64 = 12345;
        let mut values = Vec::new();
        let mut h = Lateness::default();
        for _ in 0..20_000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let ns = ((x >> 11) % 10_000_000_000) >> ((x >> 58) % 30);
            values.push(ns);
            h.record(ns);
        }
        for q in [0.0, 0.1, 0.5, 0.9, 0.99, 1.0] {
            let want = exact(&mut values, q);
            let got = h.quantile_ns(q);
            assert!(
                (got - want).abs() <= want / 256.0 + 0.5,
                "q {q}: {got} vs exact {want}"
            );
        }
        assert_eq!(h.max_ns(), *values.iter().max().expect("values"));
        assert_eq!(h.count(), 20_000);
    }

    #[test]
    fn every_value_lands_in_a_bucket_that_holds_it() {
        for ns in (0..5000).chain([1 << 20, (1 << 20) + 12345, 1 << 39, (1 << 40) - 1]) {
            let i = Lateness::bucket(ns);
            let mid = Lateness::middle(i);
            assert!(i < BUCKETS, "{ns}");
            assert!(
                (mid - ns as f64).abs() <= ns as f64 / 256.0 + 0.5,
                "{ns}: {mid}"
            );
        }
        // Beyond 2^40 ns: the last bucket, never out of range.
        assert_eq!(Lateness::bucket(u64::MAX), BUCKETS - 1);
        let mut h = Lateness::default();
        let before = h.heap_bytes();
        for ns in 0..100_000u64 {
            h.record(ns * 997);
        }
        assert_eq!(h.heap_bytes(), before);
        assert_eq!(Lateness::default().quantile_ns(0.5), 0.0);
    }
}
