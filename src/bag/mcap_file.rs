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

/// Reads an MCAP file front to back without its summary, so it works on a file cut off anywhere:
/// it yields every message of every complete chunk (each chunk's CRC checked before any of its
/// messages is given out) and then stops, setting [`Self::truncated`].
pub(crate) struct McapMessages {
    path: PathBuf,
    file: File,
    reader: LinearReader,
    schemas: HashMap<u16, (String, String)>,
    /// Channels seen so far, by id.
    pub(crate) channels: HashMap<u16, McapChannel>,
    /// The file ended inside a record (or had no footer): what was yielded is every complete
    /// chunk.
    pub(crate) truncated: bool,
    done: bool,
    eof: bool,
}

impl McapMessages {
    /// Open `path`; an error when it is not an MCAP file.
    pub(crate) fn open(path: &Path) -> Result<McapMessages, BagError> {
        let mut file = File::open(path).map_err(|e| BagError::io(path, e))?;
        let mut magic = [0u8; 8];
        let n = file.read(&mut magic).map_err(|e| BagError::io(path, e))?;
        if n < 8 || magic != *mcap::MAGIC {
            return Err(BagError::Invalid(format!(
                "{}: not an MCAP file (it does not start with the MCAP magic bytes)",
                path.display()
            )));
        }
        let file = File::open(path).map_err(|e| BagError::io(path, e))?;
        let reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(1 << 30),
        );
        Ok(McapMessages {
            path: path.to_path_buf(),
            file,
            reader,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            truncated: false,
            done: false,
            eof: false,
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
}

impl Iterator for McapMessages {
    type Item = Result<McapRecord, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            let parsed = match self.reader.next_event()? {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let buf = self.reader.insert(need);
                    let n = match self.file.read(buf) {
                        Ok(n) => n,
                        Err(e) => {
                            self.done = true;
                            return Some(Err(BagError::io(&self.path, e)));
                        }
                    };
                    self.eof |= n == 0;
                    self.reader.notify_read(n);
                    continue;
                }
                Ok(LinearReadEvent::Record { data, opcode }) => {
                    mcap::parse_record(opcode, data).map(|r| r.into_owned())
                }
                Err(mcap::McapError::UnexpectedEof) => {
                    self.truncated = true;
                    self.done = true;
                    return None;
                }
                Err(e) => Err(e),
            };
            match parsed {
                Ok(record) => match self.handle(record) {
                    Ok(Some(m)) => return Some(Ok(m)),
                    Ok(None) => {}
                    Err(e) => {
                        self.done = true;
                        return Some(Err(e));
                    }
                },
                // Whatever the reader makes of a record that the end of the file cut short
                // (which error depends on where the cut is), it is the truncation.
                Err(_) if self.eof => {
                    self.truncated = true;
                    self.done = true;
                    return None;
                }
                Err(e) => {
                    self.done = true;
                    return Some(Err(BagError::mcap(&self.path, e)));
                }
            }
        }
        None
    }
}
