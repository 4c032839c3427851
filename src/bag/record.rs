//! The node's recorder: a writer thread that owns the bag, fed by [`Tap`]s.
//!
//! A tap never blocks and never allocates once warm: it takes a buffer from its own pool (a
//! bounded channel that starts with [`PREFILL`] buffers and is topped up, one buffer at a time up
//! to its size, only when the writer falls further behind than it ever has), serialises the message into it as CDR (the
//! encapsulation header, then the body), and hands it to the writer thread with `try_send`; the
//! writer appends it to the bag and sends the buffer back to the pool. When the pool is empty
//! (the writer is behind by a whole pool) the message is dropped and counted, and the servo loop
//! carries on.
//!
//! A write error (a full disk) ends the recording, not the stream: the writer ends the bag at
//! once with what the file holds (`BagWriter::end_after_failure`: its whole chunks, closed, and
//! a `metadata.yaml` with their counts), records why in `RecordStats::failure` (which the node's
//! `/diagnostics` reports as an error), and from then on the taps drop every message, counted,
//! without serialising it.

use super::file::Output;
use super::mcap_file::{BagWriter, WriterTopic};
use super::metadata::BagInfo;
use super::{BagError, CDR_LE};
use ros2_client::dds::rustdds::cdr_encoding;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The longest a finished message waits in an open chunk before the chunk is written out, so a
/// killed recorder loses at most about this much (plus what is in flight).
pub(crate) const CHUNK_PERIOD: Duration = Duration::from_secs(1);

pub use crate::app::params::Compression;

impl Compression {
    fn mcap(self) -> Option<mcap::Compression> {
        match self {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        }
    }

    /// Lower-case name.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Compression::Zstd => "zstd",
            Compression::Lz4 => "lz4",
            Compression::None => "none",
        }
    }
}

/// How to record.
#[derive(Clone, Debug)]
pub(crate) struct RecordOptions {
    /// The bag directory (created; must not exist or be empty).
    pub(crate) dir: PathBuf,
    /// Chunk compression.
    pub(crate) compression: Compression,
    /// Target uncompressed chunk size, bytes.
    pub(crate) chunk_size: u64,
    /// Buffers per tap: how many messages of that tap may wait for the writer.
    pub(crate) pool: usize,
    /// Initial capacity of each buffer, bytes (it grows once if a message is bigger).
    pub(crate) buffer_bytes: usize,
    /// The files, and whether each finished chunk and `metadata.yaml` is synced to the device.
    pub(crate) output: Output,
}

/// What the recorder reports, readable from any thread.
#[derive(Debug, Default)]
pub(crate) struct RecordStats {
    /// Messages written to the bag.
    pub(crate) written: AtomicU64,
    /// Messages dropped because the writer was a whole pool behind (or had failed).
    pub(crate) dropped: AtomicU64,
    /// Set once, when a write error stopped the recording: what failed and what the bag holds.
    failure: OnceLock<String>,
}

impl RecordStats {
    /// Why the recording stopped, once a write error stopped it.
    pub(crate) fn failure(&self) -> Option<&str> {
        self.failure.get().map(String::as_str)
    }
}

struct Frame {
    topic: u8,
    pool: u8,
    log_time: u64,
    data: Vec<u8>,
}

/// The writer thread's handle.
pub(crate) struct Recorder {
    handle: JoinHandle<Result<BagInfo, BagError>>,
    /// Counters.
    pub(crate) stats: Arc<RecordStats>,
    /// The bag directory.
    pub(crate) dir: PathBuf,
}

/// One producer's line to the recorder (one per thread that records).
pub(crate) struct Tap {
    tx: SyncSender<Frame>,
    free: Receiver<Vec<u8>>,
    spare: Option<Vec<u8>>,
    pool: u8,
    /// Buffers this tap has made, and the most it may make (the pool's size).
    made: usize,
    cap: usize,
    buffer_bytes: usize,
    stats: Arc<RecordStats>,
}

/// Buffers each pool starts with; the rest of the pool is made when the writer first falls that
/// far behind (so a tap that never needs its whole pool never holds it).
const PREFILL: usize = 256;

impl Recorder {
    /// Create the bag and start the writer thread, with one [`Tap`] per producer. The bag is
    /// closed (summary, `metadata.yaml`) when every tap is dropped; [`Self::finish`] waits for it.
    pub(crate) fn start(
        opts: &RecordOptions,
        topics: Vec<WriterTopic>,
        taps: usize,
    ) -> Result<(Recorder, Vec<Tap>), BagError> {
        let writer = BagWriter::create(
            &opts.dir,
            topics,
            opts.compression.mcap(),
            opts.chunk_size,
            opts.output.clone(),
        )?;
        let stats = Arc::new(RecordStats::default());
        let (tx, rx) = mpsc::sync_channel::<Frame>(taps * opts.pool + 1);
        let mut pools = Vec::new();
        let mut out = Vec::new();
        for i in 0..taps {
            let (ptx, prx) = mpsc::sync_channel(opts.pool);
            let prefill = opts.pool.min(PREFILL);
            for _ in 0..prefill {
                let _ = ptx.try_send(Vec::with_capacity(opts.buffer_bytes));
            }
            pools.push(ptx);
            out.push(Tap {
                tx: tx.clone(),
                free: prx,
                spare: None,
                pool: i as u8,
                made: prefill,
                cap: opts.pool,
                buffer_bytes: opts.buffer_bytes,
                stats: Arc::clone(&stats),
            });
        }
        drop(tx);
        let st = Arc::clone(&stats);
        let handle = std::thread::Builder::new()
            .name("re_gait recorder".into())
            .spawn(move || write_frames(writer, &rx, &pools, &st))
            .map_err(|e| BagError::io(&opts.dir, e))?;
        Ok((
            Recorder {
                handle,
                stats,
                dir: opts.dir.clone(),
            },
            out,
        ))
    }

    /// Wait for the bag to be closed (every tap must have been dropped): its metadata, or
    /// [`BagError::Stopped`] when a write error had ended it earlier (the text says what the bag
    /// holds).
    pub(crate) fn finish(self) -> Result<BagInfo, BagError> {
        self.handle
            .join()
            .unwrap_or_else(|_| Err(BagError::Invalid("the recorder thread panicked".into())))
    }
}

/// The writer thread: append each frame to the bag (sending its buffer back to its pool), end
/// the open chunk once it is [`CHUNK_PERIOD`] old, and close the bag when every tap is gone. After
/// a write error the bag is ended at once ([`stop`]) and every later frame is dropped, counted.
fn write_frames(
    mut writer: BagWriter,
    rx: &Receiver<Frame>,
    pools: &[SyncSender<Vec<u8>>],
    st: &RecordStats,
) -> Result<BagInfo, BagError> {
    let mut failed = false;
    let mut last_flush = Instant::now();
    let mut dirty = false;
    loop {
        let mut result = Ok(());
        match rx.recv_timeout(CHUNK_PERIOD / 4) {
            Ok(f) => {
                if failed {
                    st.dropped.fetch_add(1, Ordering::Relaxed);
                } else {
                    result = writer.write(usize::from(f.topic), f.log_time, &f.data);
                    let done = if result.is_ok() {
                        &st.written
                    } else {
                        &st.dropped
                    };
                    done.fetch_add(1, Ordering::Relaxed);
                    dirty = true;
                }
                let _ = pools[usize::from(f.pool)].try_send(f.data);
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if !failed && result.is_ok() && dirty && last_flush.elapsed() >= CHUNK_PERIOD {
            result = writer.flush();
            dirty = false;
            last_flush = Instant::now();
        }
        if let Err(e) = result {
            stop(&mut writer, st, &e);
            failed = true;
        }
    }
    let closed = if failed { None } else { Some(writer.finish()) };
    match closed {
        Some(Ok(info)) => Ok(info),
        Some(Err(e)) => {
            stop(&mut writer, st, &e);
            Err(BagError::Stopped(st.failure().unwrap_or_default().into()))
        }
        None => Err(BagError::Stopped(st.failure().unwrap_or_default().into())),
    }
}

/// After the write error `e`: end the bag with what the file holds and say so in `stats`, where
/// the messages of the chunk that was lost move from `written` to `dropped`.
fn stop(writer: &mut BagWriter, stats: &RecordStats, e: &BagError) {
    let ended = writer.end_after_failure();
    let kept = ended.info.message_count;
    let lost = stats
        .written
        .swap(kept, Ordering::Relaxed)
        .saturating_sub(kept);
    stats.dropped.fetch_add(lost, Ordering::Relaxed);
    let mut why = format!(
        "recording stopped: {e}; the bag was ended with the {kept} messages of its whole chunks"
    );
    for n in &ended.notes {
        why.push_str("; ");
        why.push_str(n);
    }
    let _ = stats.failure.set(why);
}

impl Tap {
    /// Record `msg` on topic `topic` at `log_time` (ns since the epoch). Never blocks; drops and
    /// counts the message when the writer is a whole pool behind.
    pub(crate) fn record<T: Serialize>(&mut self, topic: usize, log_time: u64, msg: &T) {
        if self.stats.failure.get().is_some() {
            self.stats.dropped.fetch_add(1, Ordering::Relaxed);
            return;
        }
        let buf = match self.spare.take() {
            Some(b) => Some(b),
            None => self.free.try_recv().ok(),
        };
        // The writer is further behind than ever before: one more buffer, up to the pool's size.
        let buf = buf.or_else(|| {
            (self.made < self.cap).then(|| {
                self.made += 1;
                Vec::with_capacity(self.buffer_bytes)
            })
        });
        let Some(mut buf) = buf else {
            self.stats.dropped.fetch_add(1, Ordering::Relaxed);
            return;
        };
        buf.clear();
        buf.extend_from_slice(&CDR_LE);
        if cdr_encoding::to_writer::<T, byteorder::LittleEndian, _>(&mut buf, msg).is_err() {
            self.stats.dropped.fetch_add(1, Ordering::Relaxed);
            self.spare = Some(buf);
            return;
        }
        let frame = Frame {
            topic: topic as u8,
            pool: self.pool,
            log_time,
            data: buf,
        };
        if let Err(TrySendError::Full(f) | TrySendError::Disconnected(f)) = self.tx.try_send(frame)
        {
            self.stats.dropped.fetch_add(1, Ordering::Relaxed);
            self.spare = Some(f.data);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bag::Bag;
    use crate::bag::file::testing::Counted;
    use crate::bag::file::{ROOM_BYTES, ROOM_FILE};

    /// The room set aside in every bag, which the budgets of the full disks below include.
    const ROOM: u64 = ROOM_BYTES as u64;
    use std::path::Path;

    /// A std_msgs/String.
    #[derive(Serialize)]
    struct Text {
        data: String,
    }

    /// With the writer stopped, a tap makes buffers up to its pool's size and then drops, counted.
    #[test]
    fn a_tap_grows_its_pool_to_its_size_and_then_drops() {
        let (tx, rx) = mpsc::sync_channel::<Frame>(100);
        let (_ptx, prx) = mpsc::sync_channel::<Vec<u8>>(3);
        let stats = Arc::new(RecordStats::default());
        let mut tap = Tap {
            tx,
            free: prx,
            spare: None,
            pool: 0,
            made: 0,
            cap: 3,
            buffer_bytes: 64,
            stats: Arc::clone(&stats),
        };
        for k in 0..5 {
            tap.record(0, k, &Text { data: "x".into() });
        }
        assert_eq!(rx.try_iter().count(), 3, "frames handed to the writer");
        assert_eq!(stats.dropped.load(Ordering::Relaxed), 2);
        assert_eq!(tap.made, 3);
    }

    /// The `i`-th message: about 200 bytes, different for each `i`.
    fn text(i: u64) -> Text {
        Text {
            data: format!("{i:06} {}", "x".repeat(190)),
        }
    }

    fn topic() -> WriterTopic {
        WriterTopic {
            name: "/chatter".into(),
            type_name: "std_msgs/msg/String".into(),
            definition: "string data\n".into(),
            qos_yaml: String::new(),
        }
    }

    fn options(dir: &Path, fs: &Counted, fsync: bool) -> RecordOptions {
        RecordOptions {
            dir: dir.to_path_buf(),
            compression: Compression::None,
            chunk_size: 4096,
            pool: 4096,
            buffer_bytes: 256,
            output: Output {
                fs: Arc::new(fs.clone()),
                fsync,
            },
        }
    }

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("re_gait_rec_{tag}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("temp dir");
        d.join("bag")
    }

    /// Record `n` messages 1 ms apart through one tap; the recorder's result and stats.
    fn record(opts: &RecordOptions, n: u64) -> (Result<BagInfo, BagError>, Arc<RecordStats>) {
        let (rec, mut taps) = Recorder::start(opts, vec![topic()], 1).expect("start");
        let mut tap = taps.pop().expect("tap");
        for i in 0..n {
            tap.record(0, 1_000_000_000 + i * 1_000_000, &text(i));
        }
        drop(tap);
        let stats = Arc::clone(&rec.stats);
        (rec.finish(), stats)
    }

    /// The bag's messages as read back by this crate's reader, and whether it was cut off.
    fn read_back(dir: &Path) -> (Vec<Vec<u8>>, bool) {
        let bag = Bag::open(dir).expect("open");
        let mut got = Vec::new();
        let end = bag
            .for_each(|m| {
                got.push(m.data);
                Ok(true)
            })
            .expect("read");
        assert!(end.skipped.is_empty(), "{:?}", end.skipped);
        (got, end.truncated)
    }

    /// What the tap wrote for message `i`: the CDR header and body.
    fn bytes_of(i: u64) -> Vec<u8> {
        let mut b = CDR_LE.to_vec();
        cdr_encoding::to_writer::<_, byteorder::LittleEndian, _>(&mut b, &text(i)).expect("cdr");
        b
    }

    /// The MCAP file of the bag at `dir`.
    fn mcap_bytes(dir: &Path) -> Vec<u8> {
        std::fs::read(dir.join("bag_0.mcap")).expect("mcap file")
    }

    #[test]
    fn fsync_syncs_each_finished_chunk_and_each_metadata_file() {
        let dir = temp_dir("fsync");
        let fs = Counted::new(u64::MAX, true);
        let (r, stats) = record(&options(&dir, &fs, true), 400);
        let info = r.expect("recorded");
        assert_eq!(info.message_count, 400);
        assert_eq!(stats.dropped.load(Ordering::Relaxed), 0);
        let bytes = mcap_bytes(&dir);
        let summary = mcap::Summary::read(&bytes)
            .expect("summary")
            .expect("a summary");
        let chunks = &summary.chunk_indexes;
        assert!(chunks.len() >= 10, "{} chunks", chunks.len());
        // Synced after the header and channels, after each chunk with its message indexes,
        // and once closed: nowhere else.
        let mut want = vec![chunks[0].chunk_start_offset];
        want.extend(
            chunks
                .iter()
                .map(|c| c.chunk_start_offset + c.chunk_length + c.message_index_length),
        );
        want.push(bytes.len() as u64);
        assert_eq!(fs.syncs_of("bag_0.mcap"), want);
        // metadata.yaml: the provisional one and the final one, each synced, then the directory.
        assert_eq!(fs.syncs_of(".metadata.yaml.tmp").len(), 2);
        assert_eq!(fs.0.dir_syncs.load(Ordering::Relaxed), 2);

        let off = temp_dir("nofsync");
        let fs = Counted::new(u64::MAX, true);
        record(&options(&off, &fs, false), 400).0.expect("recorded");
        assert!(fs.0.file_syncs.lock().expect("lock").is_empty());
        assert_eq!(fs.0.dir_syncs.load(Ordering::Relaxed), 0);
        assert_eq!(mcap_bytes(&off).len(), bytes.len());
        assert!(!dir.join(ROOM_FILE).exists() && !off.join(ROOM_FILE).exists());
        let _ = std::fs::remove_dir_all(dir.parent().expect("parent"));
        let _ = std::fs::remove_dir_all(off.parent().expect("parent"));
    }

    /// Record 600 messages into a disk with `room` bytes: the recording must stop with a
    /// failure that says so, the bag hold exactly the first messages written whole (as this
    /// crate's reader and the mcap crate's read them), `written` count them and `dropped` the
    /// rest; returns the failure, whether the file reads as cut off, and the count kept.
    fn full_disk(tag: &str, room: u64, give_back: bool) -> (String, bool, u64) {
        let dir = temp_dir(tag);
        let fs = Counted::new(room, give_back);
        let (r, stats) = record(&options(&dir, &fs, true), 600);
        let e = r.expect_err("the disk was full").to_string();
        eprintln!("{tag}: {e}");
        assert_eq!(Some(e.as_str()), stats.failure());
        assert!(
            e.starts_with("recording stopped: ") && e.contains("No space left on device"),
            "{e}"
        );
        let written = stats.written.load(Ordering::Relaxed);
        let dropped = stats.dropped.load(Ordering::Relaxed);
        assert_eq!(written + dropped, 600);
        assert!(written > 20 && written < 500, "{written} kept");
        assert!(
            e.contains(&format!("the bag was ended with the {written} messages")),
            "{e}"
        );
        let (got, truncated) = read_back(&dir);
        assert_eq!(got.len() as u64, written);
        assert!(!dir.join(ROOM_FILE).exists());
        for (i, m) in got.iter().enumerate() {
            assert_eq!(*m, bytes_of(i as u64), "message {i}");
        }
        if !truncated {
            // Ended as a file without a summary: the mcap crate reads every message to the end.
            let bytes = mcap_bytes(&dir);
            let n = mcap::MessageStream::new(&bytes)
                .expect("stream")
                .inspect(|m| assert!(m.is_ok(), "{:?}", m.as_ref().err()))
                .count();
            assert_eq!(n as u64, written);
        }
        let _ = std::fs::remove_dir_all(dir.parent().expect("parent"));
        (e, truncated, written)
    }

    #[test]
    fn a_full_disk_stops_the_recording_and_ends_the_bag_with_its_whole_chunks() {
        // The partly written chunk is cut away, which makes room for the end records and the
        // final metadata.yaml: a closed bag whose metadata counts what it holds.
        let (e, truncated, kept) = full_disk("full", ROOM + 30_000, true);
        assert!(!truncated, "{e}");
        assert!(!e.contains("cannot"), "{e}");
        let dir = temp_dir("full_meta");
        let fs = Counted::new(ROOM + 30_000, true);
        record(&options(&dir, &fs, true), 600).0.expect_err("full");
        let info = BagInfo::read(&dir).expect("metadata.yaml");
        assert_eq!(info.message_count, kept);
        assert_eq!(info.topics_with_message_count[0].message_count, kept);
        let _ = std::fs::remove_dir_all(dir.parent().expect("parent"));
    }

    #[test]
    fn a_disk_that_stays_full_leaves_the_file_at_its_last_whole_chunk_and_says_so() {
        let (e, truncated, _) = full_disk("stays_full", ROOM + 30_000, false);
        assert!(truncated, "{e}");
        assert!(e.contains("cannot write its end records"), "{e}");
        assert!(e.contains("cannot write metadata.yaml"), "{e}");
    }

    #[test]
    fn taps_drop_without_serialising_once_the_recording_stopped() {
        let dir = temp_dir("after");
        let fs = Counted::new(ROOM + 30_000, true);
        let (rec, mut taps) =
            Recorder::start(&options(&dir, &fs, false), vec![topic()], 1).expect("start");
        let mut tap = taps.pop().expect("tap");
        let mut i = 0;
        let t0 = Instant::now();
        while rec.stats.failure().is_none() {
            assert!(t0.elapsed() < Duration::from_secs(20), "never failed");
            tap.record(0, 1_000_000_000 + i * 1_000_000, &text(i));
            i += 1;
            if i.is_multiple_of(64) {
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        let dropped = rec.stats.dropped.load(Ordering::Relaxed);
        for k in 0..100 {
            tap.record(0, 2_000_000_000 + k, &text(k));
        }
        assert_eq!(rec.stats.dropped.load(Ordering::Relaxed), dropped + 100);
        drop(tap);
        let written = rec.stats.written.load(Ordering::Relaxed);
        assert!(rec.finish().is_err());
        assert_eq!(read_back(&dir).0.len() as u64, written);
        let _ = std::fs::remove_dir_all(dir.parent().expect("parent"));
    }
}
