//! The node's recorder: a writer thread that owns the bag, fed by [`Tap`]s.
//!
//! A tap never blocks and never allocates once warm: it takes a buffer from its own pool (a
//! bounded channel prefilled with buffers), serialises the message into it as CDR (the
//! encapsulation header, then the body), and hands it to the writer thread with `try_send`; the
//! writer appends it to the bag and sends the buffer back to the pool. When the pool is empty
//! (the writer is behind by a whole pool) the message is dropped and counted, and the servo loop
//! carries on.

use super::mcap_file::{BagWriter, WriterTopic};
use super::metadata::BagInfo;
use super::{BagError, CDR_LE};
use ros2_client::dds::rustdds::cdr_encoding;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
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
}

/// What the recorder reports, readable from any thread.
#[derive(Debug, Default)]
pub(crate) struct RecordStats {
    /// Messages written to the bag.
    pub(crate) written: AtomicU64,
    /// Messages dropped because the writer was a whole pool behind (or had failed).
    pub(crate) dropped: AtomicU64,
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
    stats: Arc<RecordStats>,
}

impl Recorder {
    /// Create the bag and start the writer thread, with one [`Tap`] per producer. The bag is
    /// closed (summary, `metadata.yaml`) when every tap is dropped; [`Self::finish`] waits for it.
    pub(crate) fn start(
        opts: &RecordOptions,
        topics: Vec<WriterTopic>,
        taps: usize,
    ) -> Result<(Recorder, Vec<Tap>), BagError> {
        let mut writer =
            BagWriter::create(&opts.dir, topics, opts.compression.mcap(), opts.chunk_size)?;
        let stats = Arc::new(RecordStats::default());
        let (tx, rx) = mpsc::sync_channel::<Frame>(taps * opts.pool + 1);
        let mut pools = Vec::new();
        let mut out = Vec::new();
        for i in 0..taps {
            let (ptx, prx) = mpsc::sync_channel(opts.pool);
            for _ in 0..opts.pool {
                let _ = ptx.try_send(Vec::with_capacity(opts.buffer_bytes));
            }
            pools.push(ptx);
            out.push(Tap {
                tx: tx.clone(),
                free: prx,
                spare: None,
                pool: i as u8,
                stats: Arc::clone(&stats),
            });
        }
        drop(tx);
        let st = Arc::clone(&stats);
        let handle = std::thread::Builder::new()
            .name("re_gait recorder".into())
            .spawn(move || {
                let mut failed: Option<BagError> = None;
                let mut last_flush = Instant::now();
                let mut dirty = false;
                loop {
                    match rx.recv_timeout(CHUNK_PERIOD / 4) {
                        Ok(f) => {
                            if failed.is_none() {
                                match writer.write(usize::from(f.topic), f.log_time, &f.data) {
                                    Ok(()) => {
                                        st.written.fetch_add(1, Ordering::Relaxed);
                                        dirty = true;
                                    }
                                    Err(e) => failed = Some(e),
                                }
                            } else {
                                st.dropped.fetch_add(1, Ordering::Relaxed);
                            }
                            let _ = pools[usize::from(f.pool)].try_send(f.data);
                        }
                        Err(RecvTimeoutError::Timeout) => {}
                        Err(RecvTimeoutError::Disconnected) => break,
                    }
                    if dirty && failed.is_none() && last_flush.elapsed() >= CHUNK_PERIOD {
                        if let Err(e) = writer.flush() {
                            failed = Some(e);
                        }
                        dirty = false;
                        last_flush = Instant::now();
                    }
                }
                match failed {
                    Some(e) => Err(e),
                    None => writer.finish(),
                }
            })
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

    /// Wait for the bag to be closed (every tap must have been dropped).
    pub(crate) fn finish(self) -> Result<BagInfo, BagError> {
        self.handle
            .join()
            .unwrap_or_else(|_| Err(BagError::Invalid("the recorder thread panicked".into())))
    }
}

impl Tap {
    /// Record `msg` on topic `topic` at `log_time` (ns since the epoch). Never blocks; drops and
    /// counts the message when the writer is a whole pool behind.
    pub(crate) fn record<T: Serialize>(&mut self, topic: usize, log_time: u64, msg: &T) {
        let buf = match self.spare.take() {
            Some(b) => Some(b),
            None => self.free.try_recv().ok(),
        };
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
