//! MCAP storage: a writer of rosbag2-profile files and a streaming reader that keeps every
//! complete record of a file that was cut off (a recorder killed mid-chunk).

use super::BagError;
use super::metadata::{BagInfo, FileInfo, Nanoseconds, SinceEpoch, TopicCount, TopicMetadata};
use mcap::records::MessageHeader;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::write::NoSeek;
use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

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

/// A bag being written: `DIR/metadata.yaml` and `DIR/<name>_0.mcap`.
pub(crate) struct BagWriter {
    dir: PathBuf,
    file_name: String,
    path: PathBuf,
    mcap: mcap::Writer<NoSeek<File>>,
    topics: Vec<WriterTopic>,
    counts: Vec<u64>,
    sequence: u32,
    first: Option<u64>,
    last: u64,
}

impl BagWriter {
    /// Create `dir` (which must not exist or be empty) and the MCAP file in it, with one channel
    /// per topic (channel ids 1, 2, ... in the order given). The file is written unbuffered and
    /// append-only: each finished chunk goes to the kernel whole, at once, so a killed process
    /// leaves every chunk before the current one on disk.
    pub(crate) fn create(
        dir: &Path,
        topics: Vec<WriterTopic>,
        compression: Option<mcap::Compression>,
        chunk_size: u64,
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
        let file_name = format!("{stem}_0.mcap");
        let path = dir.join(&file_name);
        let file = File::create(&path).map_err(|e| BagError::io(&path, e))?;
        let mut mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("re-gait ", env!("CARGO_PKG_VERSION")))
            .compression(compression)
            .compression_threads(0)
            .chunk_size(Some(chunk_size))
            // Without seeking, each chunk is built in memory and appended whole once finished
            // (with seeking, the open chunk would sit in the file behind a placeholder header).
            .disable_seeking(true)
            .create(NoSeek::new(file))
            .map_err(|e| BagError::mcap(&path, e))?;
        for t in &topics {
            let schema = mcap
                .add_schema(&t.type_name, "ros2msg", t.definition.as_bytes())
                .map_err(|e| BagError::mcap(&path, e))?;
            let meta = BTreeMap::from([
                ("offered_qos_profiles".to_string(), t.qos_yaml.clone()),
                ("topic_type_hash".to_string(), String::new()),
            ]);
            mcap.add_channel(schema, &t.name, "cdr", &meta)
                .map_err(|e| BagError::mcap(&path, e))?;
        }
        let counts = vec![0; topics.len()];
        let w = BagWriter {
            dir: dir.to_path_buf(),
            file_name,
            path,
            mcap,
            topics,
            counts,
            sequence: 0,
            first: None,
            last: 0,
        };
        // A provisional metadata.yaml (no counts yet): a bag whose recorder was killed still
        // names its file and topics.
        w.info().write(&w.dir)?;
        Ok(w)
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
        self.mcap
            .write_to_known_channel(&header, data)
            .map_err(|e| BagError::mcap(&self.path, e))?;
        self.counts[index] += 1;
        self.first.get_or_insert(log_time);
        self.last = self.last.max(log_time);
        Ok(())
    }

    /// End the current chunk and hand it to the kernel (the recorder's periodic flush).
    #[cfg(feature = "ros")]
    pub(crate) fn flush(&mut self) -> Result<(), BagError> {
        self.mcap.flush().map_err(|e| BagError::mcap(&self.path, e))
    }

    /// Messages written so far.
    pub(crate) fn message_count(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// The metadata of what is written so far.
    pub(crate) fn info(&self) -> BagInfo {
        let start = self.first.unwrap_or(0);
        let duration = Nanoseconds {
            nanoseconds: self.last.saturating_sub(start),
        };
        let starting_time = SinceEpoch {
            nanoseconds_since_epoch: start,
        };
        let total = self.message_count();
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
                .zip(&self.counts)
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

    /// Finish the MCAP file (summary, indexes, the metadata record `rosbag2`) and write the final
    /// `metadata.yaml`. Returns the metadata.
    pub(crate) fn finish(mut self) -> Result<BagInfo, BagError> {
        let info = self.info();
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
        info.write(&self.dir)?;
        Ok(info)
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
