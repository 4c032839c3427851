//! MCAP storage: a writer of rosbag2-profile files that, after a write error (a full disk), ends
//! the file at its last whole chunk, and a streaming reader that keeps every complete record of a
//! file that was cut off (a recorder killed mid-chunk).

use super::BagError;
use super::file::{BagFile, Output};
use super::metadata::{BagInfo, FileInfo, Nanoseconds, SinceEpoch, TopicCount, TopicMetadata};
use mcap::records::MessageHeader;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::write::NoSeek;
use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

/// One topic as the writer knows it.
#[derive(Clone, Debug)]
pub(crate) struct WriterTopic {
    /// `/name`.
    pub(crate) name: String,
    /// `pkg/msg/Type`.
    pub(crate) type_name: String,
    /// The `ros2msg` schema text.
    pub(crate) definition: String,
    /// rosbag2 v9 QoS YAML list.
    pub(crate) qos_yaml: String,
}

/// The MCAP file as the mcap writer sees it, shared with [`BagWriter`], which syncs it after
/// each finished chunk and, after a write error, cuts it back to its last whole chunk and ends it
/// there. Once ended it refuses every write (the mcap writer tries to finish the file when it is
/// dropped).
#[derive(Clone)]
struct SharedFile(Arc<Mutex<FileState>>);

struct FileState {
    file: Box<dyn BagFile>,
    /// Bytes the file took.
    written: u64,
    ended: bool,
}

impl SharedFile {
    fn lock(&self) -> MutexGuard<'_, FileState> {
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn written(&self) -> u64 {
        self.lock().written
    }
}

impl Write for SharedFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let mut s = self.lock();
        if s.ended {
            return Err(std::io::Error::other(
                "the bag was ended after a write error",
            ));
        }
        let n = s.file.write(buf)?;
        s.written += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.lock().file.flush()
    }
}

/// Messages counted per topic, with their first and last log times.
#[derive(Clone, Debug, Default)]
struct Tally {
    counts: Vec<u64>,
    first: Option<u64>,
    last: u64,
}

impl Tally {
    fn add(&mut self, index: usize, log_time: u64) {
        self.counts[index] += 1;
        self.first.get_or_insert(log_time);
        self.last = self.last.max(log_time);
    }
}

/// The end of an MCAP file that lost its summary: a data end record (no CRC), a footer that
/// points at no summary, and the closing magic. Readers then scan the chunks, as rosbags and the
/// MCAP libraries do for a file written without a summary.
fn summaryless_end() -> Vec<u8> {
    let mut end = Vec::with_capacity(50);
    end.push(mcap::records::op::DATA_END);
    end.extend(4u64.to_le_bytes());
    end.extend(0u32.to_le_bytes());
    end.push(mcap::records::op::FOOTER);
    end.extend(20u64.to_le_bytes());
    end.extend([0u8; 20]);
    end.extend(mcap::MAGIC);
    end
}

/// An mcap writer into `file` (at `path`) with the `ros2` profile, one schema and channel per
/// topic, each chunk built in memory and written whole.
fn mcap_writer(
    file: &SharedFile,
    path: &Path,
    topics: &[WriterTopic],
    compression: Option<mcap::Compression>,
    chunk_size: u64,
) -> Result<mcap::Writer<NoSeek<SharedFile>>, BagError> {
    let mut mcap = mcap::WriteOptions::new()
        .profile("ros2")
        .library(concat!("re-gait ", env!("CARGO_PKG_VERSION")))
        .compression(compression)
        .compression_threads(0)
        .chunk_size(Some(chunk_size))
        // Without seeking, each chunk is built in memory and appended whole once finished
        // (with seeking, the open chunk would sit in the file behind a placeholder header).
        .disable_seeking(true)
        .create(NoSeek::new(file.clone()))
        .map_err(|e| BagError::mcap(path, e))?;
    for t in topics {
        let schema = mcap
            .add_schema(&t.type_name, "ros2msg", t.definition.as_bytes())
            .map_err(|e| BagError::mcap(path, e))?;
        let meta = BTreeMap::from([
            ("offered_qos_profiles".to_string(), t.qos_yaml.clone()),
            ("topic_type_hash".to_string(), String::new()),
        ]);
        mcap.add_channel(schema, &t.name, "cdr", &meta)
            .map_err(|e| BagError::mcap(path, e))?;
    }
    Ok(mcap)
}

/// How a bag was ended after a write error.
#[derive(Clone, Debug)]
pub(crate) struct Ended {
    /// The metadata of what the bag holds: the messages of its whole chunks.
    pub(crate) info: BagInfo,
    /// What could not be done (the file left without its end records, `metadata.yaml` left
    /// as it was), one line each.
    pub(crate) notes: Vec<String>,
}

/// A bag being written: `DIR/metadata.yaml` and `DIR/<name>_0.mcap`.
pub(crate) struct BagWriter {
    dir: PathBuf,
    file_name: String,
    path: PathBuf,
    mcap: mcap::Writer<NoSeek<SharedFile>>,
    file: SharedFile,
    out: Output,
    topics: Vec<WriterTopic>,
    sequence: u32,
    /// Every message given to the mcap writer.
    pending: Tally,
    /// The messages of the chunks the file took whole (and, with fsync, synced).
    in_file: Tally,
    /// The file's length after its last whole chunk.
    in_file_len: u64,
    /// The room set aside ([`super::file::ROOM_FILE`]), until it is given back.
    room: Option<PathBuf>,
}

impl BagWriter {
    /// Create `dir` (which must not exist or be empty) and the MCAP file in it, with one channel
    /// per topic (channel ids 1, 2, ... in the order given). The file is written unbuffered and
    /// append-only: each finished chunk goes to the kernel whole, at once, so a killed process
    /// leaves every chunk before the current one on disk; with `out.fsync` each is also synced
    /// to the device before the next message is taken, so a power cut leaves them too.
    pub(crate) fn create(
        dir: &Path,
        topics: Vec<WriterTopic>,
        compression: Option<mcap::Compression>,
        chunk_size: u64,
        out: Output,
    ) -> Result<BagWriter, BagError> {
        if dir.exists() {
            let mut entries = std::fs::read_dir(dir).map_err(|e| BagError::io(dir, e))?;
            if entries.next().is_some() {
                return Err(BagError::Invalid(format!(
                    "{}: exists and is not empty; give a new directory for the bag",
                    dir.display()
                )));
            }
        }
        std::fs::create_dir_all(dir).map_err(|e| BagError::io(dir, e))?;
        let stem = dir
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "bag".into());
        let room = out.set_aside_room(dir)?;
        let file_name = format!("{stem}_0.mcap");
        let path = dir.join(&file_name);
        let file = SharedFile(Arc::new(Mutex::new(FileState {
            file: out.fs.create(&path).map_err(|e| BagError::io(&path, e))?,
            written: 0,
            ended: false,
        })));
        let mcap = mcap_writer(&file, &path, &topics, compression, chunk_size)?;
        let tally = Tally {
            counts: vec![0; topics.len()],
            ..Default::default()
        };
        let mut w = BagWriter {
            dir: dir.to_path_buf(),
            file_name,
            path,
            mcap,
            file,
            out,
            topics,
            sequence: 0,
            pending: tally.clone(),
            in_file: tally,
            in_file_len: 0,
            room: Some(room),
        };
        // The header, schemas and channels are in the file.
        w.took_whole_chunks()?;
        // A provisional metadata.yaml (no counts yet): a bag whose recorder was killed still
        // names its file and topics.
        w.info_of(&w.in_file).write_to(&w.dir, &w.out)?;
        Ok(w)
    }

    /// Give back the room set aside.
    fn free_room(&mut self) -> Result<(), BagError> {
        match self.room.take() {
            Some(room) => self
                .out
                .fs
                .remove(&room)
                .map_err(|e| BagError::io(&room, e)),
            None => Ok(()),
        }
    }

    /// The file took whole chunks up to its current length: sync it (with fsync), and count
    /// every message given so far as in the file.
    fn took_whole_chunks(&mut self) -> Result<(), BagError> {
        let mut f = self.file.lock();
        if self.out.fsync {
            f.file.sync().map_err(|e| BagError::io(&self.path, e))?;
        }
        self.in_file_len = f.written;
        drop(f);
        self.in_file.clone_from(&self.pending);
        Ok(())
    }

    /// Append a message to topic `index` (as given to [`Self::create`]); `data` is CDR with its
    /// encapsulation header; `log_time` in ns since the epoch.
    pub(crate) fn write(
        &mut self,
        index: usize,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id: index as u16 + 1,
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        let before = self.file.written();
        self.mcap
            .write_to_known_channel(&header, data)
            .map_err(|e| BagError::mcap(&self.path, e))?;
        if self.file.written() > before {
            // The open chunk was full: the mcap writer wrote it out (with its message indexes)
            // before it took this message into a new one.
            self.took_whole_chunks()?;
        }
        self.pending.add(index, log_time);
        Ok(())
    }

    /// End the current chunk and hand it to the kernel (synced with fsync): the recorder's
    /// periodic flush.
    pub(crate) fn flush(&mut self) -> Result<(), BagError> {
        let before = self.file.written();
        self.mcap
            .flush()
            .map_err(|e| BagError::mcap(&self.path, e))?;
        if self.file.written() > before {
            self.took_whole_chunks()?;
        }
        Ok(())
    }

    /// The metadata of the messages in `tally`.
    fn info_of(&self, tally: &Tally) -> BagInfo {
        let start = tally.first.unwrap_or(0);
        let duration = Nanoseconds {
            nanoseconds: tally.last.saturating_sub(start),
        };
        let starting_time = SinceEpoch {
            nanoseconds_since_epoch: start,
        };
        let total = tally.counts.iter().sum();
        BagInfo {
            version: 9,
            storage_identifier: "mcap".into(),
            relative_file_paths: vec![self.file_name.clone()],
            duration,
            starting_time,
            message_count: total,
            topics_with_message_count: self
                .topics
                .iter()
                .zip(&tally.counts)
                .map(|(t, &n)| TopicCount {
                    topic_metadata: TopicMetadata {
                        name: t.name.clone(),
                        type_name: t.type_name.clone(),
                        serialization_format: "cdr".into(),
                        offered_qos_profiles: serde_yaml::from_str(&t.qos_yaml)
                            .unwrap_or(serde_yaml::Value::Null),
                        type_description_hash: String::new(),
                    },
                    message_count: n,
                })
                .collect(),
            compression_format: String::new(),
            compression_mode: String::new(),
            files: vec![FileInfo {
                path: self.file_name.clone(),
                starting_time,
                duration,
                message_count: total,
            }],
            custom_data: None,
            ros_distro: "jazzy".into(),
        }
    }

    /// Finish the MCAP file (its last chunk, the metadata record `rosbag2`, the summary and
    /// indexes; synced with fsync) and write the final `metadata.yaml`. Returns the metadata. On
    /// an error, [`Self::end_after_failure`] ends the bag with what the file holds.
    pub(crate) fn finish(&mut self) -> Result<BagInfo, BagError> {
        self.flush()?;
        self.free_room()?;
        let info = self.info_of(&self.in_file);
        let yaml = serde_yaml::to_string(&super::metadata::MetadataFile {
            rosbag2_bagfile_information: info.clone(),
        })
        .map_err(|e| BagError::Invalid(format!("metadata: {e}")))?;
        let record = mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: BTreeMap::from([("serialized_metadata".to_string(), yaml)]),
        };
        self.mcap
            .write_metadata(&record)
            .map_err(|e| BagError::mcap(&self.path, e))?;
        self.mcap
            .finish()
            .map_err(|e| BagError::mcap(&self.path, e))?;
        {
            let mut f = self.file.lock();
            if self.out.fsync {
                f.file.sync().map_err(|e| BagError::io(&self.path, e))?;
            }
            // Closed: nothing more may be written.
            f.ended = true;
        }
        info.write_to(&self.dir, &self.out)?;
        Ok(info)
    }

    /// After a write error: give back the room set aside ([`super::file::ROOM_FILE`]), cut the MCAP file back
    /// to the end of its last whole chunk and end it there ([`summaryless_end`]; cut back again if even that cannot be written, so the file
    /// ends at a chunk and reads as cut off), write `metadata.yaml` with the counts of the
    /// messages in those chunks, and refuse any further write. Every step is tried even when one
    /// before it failed (the disk may still be full).
    pub(crate) fn end_after_failure(&mut self) -> Ended {
        let mut notes = Vec::new();
        if let Err(e) = self.free_room() {
            notes.push(format!("cannot give back the room set aside ({e})"));
        }
        {
            let mut f = self.file.lock();
            if !f.ended {
                f.ended = true;
                let len = self.in_file_len;
                let end = summaryless_end();
                let ended = f
                    .file
                    .truncate(len)
                    .and_then(|()| f.file.write_all(&end))
                    .and_then(|()| {
                        if self.out.fsync {
                            f.file.sync()
                        } else {
                            Ok(())
                        }
                    });
                if let Err(e) = ended {
                    let cut = f.file.truncate(len);
                    notes.push(format!(
                        "{}: cannot write its end records ({e}){}",
                        self.path.display(),
                        match cut {
                            Ok(()) =>
                                format!("; it ends after its last whole chunk, at byte {len}"),
                            Err(c) => format!("; nor cut it back to byte {len}: {c}"),
                        }
                    ));
                }
            }
        }
        let info = self.info_of(&self.in_file);
        if let Err(e) = info.write_to(&self.dir, &self.out) {
            notes.push(format!(
                "cannot write metadata.yaml ({e}); it is the one written before"
            ));
        }
        Ended { info, notes }
    }
}

/// A message as read from an MCAP file.
pub(crate) struct McapRecord {
    /// The channel's topic.
    pub(crate) topic: String,
    /// ns since the epoch.
    pub(crate) log_time: u64,
    /// CDR with the encapsulation header.
    pub(crate) data: Vec<u8>,
}

/// A channel as read: topic, schema name, schema text, QoS YAML.
#[derive(Clone, Debug, Default)]
pub(crate) struct McapChannel {
    /// `/name`.
    pub(crate) topic: String,
    /// `pkg/msg/Type`.
    pub(crate) type_name: String,
    /// The schema text (empty when the channel has none).
    pub(crate) definition: String,
    /// rosbag2's `offered_qos_profiles` channel metadata.
    pub(crate) qos_yaml: String,
}

/// The most bytes one record of a file, or one chunk's decompressed content, may take. A length
/// read from a file is checked against it (and against what is left of the file) before anything
/// is allocated, so a few bytes declaring a huge record cannot make a reader take the memory.
pub(crate) const MAX_RECORD_BYTES: u64 = 128 << 20;

/// A chunk that was left out because its bytes are damaged.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct SkippedChunk {
    /// The file.
    pub(crate) file: String,
    /// 1-based among the file's chunks.
    pub(crate) index: u64,
    /// Byte offset of the chunk record in the file.
    pub(crate) offset: u64,
    /// What is wrong with it.
    pub(crate) reason: String,
}

impl std::fmt::Display for SkippedChunk {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: chunk {} (at byte {}) skipped: {}",
            self.file, self.index, self.offset, self.reason
        )
    }
}

fn record_name(opcode: u8) -> String {
    use mcap::records::op;
    let name = match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        _ => return format!("opcode 0x{opcode:02x}"),
    };
    name.to_string()
}

/// Reads an MCAP file front to back without its summary, record by record, so it works on a file
/// cut off anywhere: it yields every message of every complete chunk (each chunk's CRC checked
/// before any of its messages is given out) and then stops, setting [`Self::truncated`]. A chunk
/// whose bytes are damaged is left out and listed in [`Self::skipped`]; the others are read.
/// Every length a record declares is checked against the rest of the file and
/// [`MAX_RECORD_BYTES`] before it is read.
pub(crate) struct McapMessages {
    path: PathBuf,
    file: std::io::BufReader<File>,
    /// The file's size.
    len: u64,
    /// Where the next record starts.
    pos: u64,
    /// Chunks met so far.
    chunks: u64,
    /// Messages of the last chunk read, not yet given out.
    queue: std::collections::VecDeque<McapRecord>,
    schemas: HashMap<u16, (String, String)>,
    /// Channels seen so far, by id.
    pub(crate) channels: HashMap<u16, McapChannel>,
    /// The file ended inside a record (or had no footer): what was yielded is every complete
    /// chunk.
    pub(crate) truncated: bool,
    /// Damaged chunks left out, in file order.
    pub(crate) skipped: Vec<SkippedChunk>,
    done: bool,
}

impl McapMessages {
    /// Open `path`; an error when it is not an MCAP file.
    pub(crate) fn open(path: &Path) -> Result<McapMessages, BagError> {
        let mut file = File::open(path).map_err(|e| BagError::io(path, e))?;
        let len = file.metadata().map_err(|e| BagError::io(path, e))?.len();
        let mut magic = [0u8; 8];
        let n = file.read(&mut magic).map_err(|e| BagError::io(path, e))?;
        if n < 8 || magic != *mcap::MAGIC {
            return Err(BagError::Invalid(format!(
                "{}: not an MCAP file (it does not start with the MCAP magic bytes)",
                path.display()
            )));
        }
        Ok(McapMessages {
            path: path.to_path_buf(),
            file: std::io::BufReader::new(file),
            len,
            pos: 8,
            chunks: 0,
            queue: Default::default(),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            truncated: false,
            skipped: Vec::new(),
            done: false,
        })
    }

    fn handle(
        &mut self,
        record: mcap::records::Record<'_>,
    ) -> Result<Option<McapRecord>, BagError> {
        use mcap::records::Record;
        match record {
            Record::Schema { header, data } => {
                let text = String::from_utf8_lossy(&data).into_owned();
                self.schemas.insert(header.id, (header.name, text));
            }
            Record::Channel(c) => {
                let (type_name, definition) =
                    self.schemas.get(&c.schema_id).cloned().unwrap_or_default();
                let ch = McapChannel {
                    topic: c.topic,
                    type_name,
                    definition,
                    qos_yaml: c
                        .metadata
                        .get("offered_qos_profiles")
                        .cloned()
                        .unwrap_or_default(),
                };
                self.channels.insert(c.id, ch);
            }
            Record::Message { header, data } => {
                let Some(ch) = self.channels.get(&header.channel_id) else {
                    return Err(BagError::Invalid(format!(
                        "{}: a message on channel {} before that channel's record",
                        self.path.display(),
                        header.channel_id
                    )));
                };
                return Ok(Some(McapRecord {
                    topic: ch.topic.clone(),
                    log_time: header.log_time,
                    data: match data {
                        Cow::Borrowed(b) => b.to_vec(),
                        Cow::Owned(v) => v,
                    },
                }));
            }
            Record::DataEnd(_) | Record::Footer(_) => self.done = true,
            _ => {}
        }
        Ok(None)
    }

    /// Read the next top-level record.
    fn step(&mut self) -> Result<(), BagError> {
        use mcap::records::op;
        let offset = self.pos;
        let left = self.len.saturating_sub(offset);
        if left < 9 {
            // No footer, or cut inside a record's opcode and length.
            self.truncated = true;
            self.done = true;
            return Ok(());
        }
        let mut head = [0u8; 9];
        self.file
            .read_exact(&mut head)
            .map_err(|e| BagError::io(&self.path, e))?;
        let opcode = head[0];
        let declared = u64::from_le_bytes(head[1..].try_into().expect("8 bytes"));
        let after = left - 9;
        if declared > MAX_RECORD_BYTES {
            return Err(BagError::Invalid(format!(
                "{}: the {} record at byte {offset} declares {declared} bytes, more than the \
                 {MAX_RECORD_BYTES} a record may have (the file has {after} bytes after it): \
                 refused",
                self.path.display(),
                record_name(opcode),
            )));
        }
        if declared > after {
            // The file was cut inside this record.
            self.truncated = true;
            self.done = true;
            return Ok(());
        }
        let mut body = vec![0u8; declared as usize];
        self.file
            .read_exact(&mut body)
            .map_err(|e| BagError::io(&self.path, e))?;
        self.pos = offset + 9 + declared;
        match opcode {
            op::CHUNK => {
                self.chunks += 1;
                if let Err(reason) = self.chunk(&head, &body) {
                    self.skipped.push(SkippedChunk {
                        file: self.path.display().to_string(),
                        index: self.chunks,
                        offset,
                        reason,
                    });
                }
            }
            op::DATA_END | op::FOOTER => self.done = true,
            _ => {
                let record = mcap::parse_record(opcode, &body).map_err(|e| {
                    BagError::Invalid(format!(
                        "{}: the {} record at byte {offset}: {e}",
                        self.path.display(),
                        record_name(opcode)
                    ))
                })?;
                if let Some(m) = self.handle(record)? {
                    self.queue.push_back(m);
                }
            }
        }
        Ok(())
    }

    /// Decode a whole chunk record (`head` is its opcode and length); its messages go to the
    /// queue only when all of it is sound.
    fn chunk(&mut self, head: &[u8; 9], body: &[u8]) -> Result<(), String> {
        // start, end, uncompressed size, CRC, compression (u32 length + text), compressed size.
        if body.len() < 40 {
            return Err(format!(
                "its header needs 40 bytes, the record has {}",
                body.len()
            ));
        }
        let uncompressed = u64::from_le_bytes(body[16..24].try_into().expect("8 bytes"));
        if uncompressed > MAX_RECORD_BYTES {
            return Err(format!(
                "it declares {uncompressed} bytes of content, more than the {MAX_RECORD_BYTES} \
                 a chunk may have"
            ));
        }
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(MAX_RECORD_BYTES as usize),
        );
        let mut input: &[u8] = head;
        let mut rest: &[u8] = body;
        let mut records = Vec::new();
        while let Some(event) = reader.next_event() {
            match event.map_err(|e| e.to_string())? {
                LinearReadEvent::ReadRequest(need) => {
                    if input.is_empty() {
                        input = std::mem::take(&mut rest);
                    }
                    let k = need.min(input.len());
                    reader.insert(k)[..k].copy_from_slice(&input[..k]);
                    reader.notify_read(k);
                    input = &input[k..];
                }
                LinearReadEvent::Record { data, opcode } => {
                    let r = mcap::parse_record(opcode, data).map_err(|e| e.to_string())?;
                    records.push(r.into_owned());
                }
            }
        }
        let mut messages = Vec::new();
        for r in records {
            if let Some(m) = self.handle(r).map_err(|e| e.to_string())? {
                messages.push(m);
            }
        }
        self.queue.extend(messages);
        Ok(())
    }
}

impl Iterator for McapMessages {
    type Item = Result<McapRecord, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(m) = self.queue.pop_front() {
                return Some(Ok(m));
            }
            if self.done {
                return None;
            }
            if let Err(e) = self.step() {
                self.done = true;
                return Some(Err(e));
            }
        }
    }
}
