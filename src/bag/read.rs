//! Opening a bag directory (`metadata.yaml` plus MCAP or sqlite3 storage files) and reading its
//! messages in time order; [`Summary`] is what `re-gait bag info` prints.

use super::BagError;
use super::mcap_file::{McapMessages, SkippedChunk};
use super::metadata::BagInfo;
use super::sqlite::SqliteFile;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A topic of a bag.
#[derive(Clone, Debug)]
pub(crate) struct TopicInfo {
    /// `/name`.
    pub(crate) name: String,
    /// `pkg/msg/Type`.
    pub(crate) type_name: String,
    /// Offered QoS, rosbag2 YAML (may be empty); what `replay` offers.
    #[cfg_attr(not(feature = "ros"), allow(dead_code))]
    pub(crate) qos_yaml: String,
    /// The count `metadata.yaml` gives.
    pub(crate) listed_count: u64,
}

impl TopicInfo {
    /// `(package, type)` of a `pkg/msg/Type` name.
    pub(crate) fn package_and_type(&self) -> Result<(&str, &str), BagError> {
        let parts: Vec<&str> = self.type_name.split('/').collect();
        match parts.as_slice() {
            [pkg, "msg", ty] if !pkg.is_empty() && !ty.is_empty() => Ok((pkg, ty)),
            _ => Err(BagError::Invalid(format!(
                "topic {}: unknown message type {:?} (expected package/msg/Type)",
                self.name, self.type_name
            ))),
        }
    }
}

/// A message: its topic (an index into [`Bag::topics`]), receive time and CDR bytes (with the
/// 4-byte encapsulation header).
#[derive(Clone, Debug)]
pub(crate) struct BagMessage {
    /// Index into [`Bag::topics`].
    pub(crate) topic: usize,
    /// ns since the epoch.
    pub(crate) log_time: u64,
    /// CDR.
    pub(crate) data: Vec<u8>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Storage {
    Mcap,
    Sqlite,
}

/// An open bag.
#[derive(Debug)]
pub struct Bag {
    /// The directory.
    pub(crate) dir: PathBuf,
    /// Its `metadata.yaml`.
    pub(crate) info: BagInfo,
    /// Its topics, in the order of `metadata.yaml`.
    pub(crate) topics: Vec<TopicInfo>,
    files: Vec<PathBuf>,
    storage: Storage,
}

/// How a scan ended.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct ScanEnd {
    /// A storage file ended inside a record: every complete chunk was read, the rest is lost.
    pub(crate) truncated: bool,
    /// Messages on topics that `metadata.yaml` does not list (skipped).
    pub(crate) unlisted: u64,
    /// Damaged chunks left out (the others were read).
    pub(crate) skipped: Vec<SkippedChunk>,
}

impl Bag {
    /// Open a bag directory and check what can be checked without reading every message.
    pub fn open(dir: &Path) -> Result<Bag, BagError> {
        if !dir.is_dir() {
            return Err(BagError::Invalid(format!(
                "{}: not a directory (a rosbag2 bag is a directory holding metadata.yaml)",
                dir.display()
            )));
        }
        let info = BagInfo::read(dir)?;
        let storage = match info.storage_identifier.as_str() {
            "mcap" => Storage::Mcap,
            "sqlite3" => Storage::Sqlite,
            other => {
                return Err(BagError::Invalid(format!(
                    "{}: storage {other:?} (mcap and sqlite3 are read)",
                    dir.display()
                )));
            }
        };
        if !info.compression_mode.is_empty() && !info.compression_mode.eq_ignore_ascii_case("none")
        {
            return Err(BagError::Invalid(format!(
                "{}: whole-file or per-message compression ({} {}) is not read; \
                 decompress with `ros2 bag convert` first",
                dir.display(),
                info.compression_format,
                info.compression_mode
            )));
        }
        if info.relative_file_paths.is_empty() {
            return Err(BagError::Invalid(format!(
                "{}: metadata.yaml lists no storage files",
                dir.display()
            )));
        }
        let mut files = Vec::new();
        for f in &info.relative_file_paths {
            let path = dir.join(storage_file_name(dir, f)?);
            if !path.is_file() {
                return Err(BagError::Invalid(format!(
                    "{}: storage file {f} listed in metadata.yaml is missing",
                    dir.display()
                )));
            }
            files.push(path);
        }
        let mut topics = Vec::new();
        for t in &info.topics_with_message_count {
            let m = &t.topic_metadata;
            if m.serialization_format != "cdr" {
                return Err(BagError::Invalid(format!(
                    "topic {}: serialization format {:?} (only cdr is read)",
                    m.name, m.serialization_format
                )));
            }
            let topic = TopicInfo {
                name: m.name.clone(),
                type_name: m.type_name.clone(),
                qos_yaml: m.qos_yaml(),
                listed_count: t.message_count,
            };
            topic.package_and_type()?;
            topics.push(topic);
        }
        Ok(Bag {
            dir: dir.to_path_buf(),
            info,
            topics,
            files,
            storage,
        })
    }

    /// The topics' names, in `metadata.yaml` order (the indices [`super::play::play`] gives).
    pub fn topic_names(&self) -> Vec<&str> {
        self.topics.iter().map(|t| t.name.as_str()).collect()
    }

    /// The storage identifier (`mcap` or `sqlite3`).
    pub(crate) fn storage(&self) -> &'static str {
        match self.storage {
            Storage::Mcap => "mcap",
            Storage::Sqlite => "sqlite3",
        }
    }

    /// Give every message, file by file in time order, to `each` until it returns `Ok(false)`.
    pub(crate) fn for_each(
        &self,
        mut each: impl FnMut(BagMessage) -> Result<bool, BagError>,
    ) -> Result<ScanEnd, BagError> {
        let by_name: HashMap<&str, usize> = self
            .topics
            .iter()
            .enumerate()
            .map(|(i, t)| (t.name.as_str(), i))
            .collect();
        let mut end = ScanEnd::default();
        for path in &self.files {
            match self.storage {
                Storage::Mcap => {
                    let mut it = McapMessages::open(path)?;
                    for m in it.by_ref() {
                        let m = m?;
                        let Some(&topic) = by_name.get(m.topic.as_str()) else {
                            end.unlisted += 1;
                            continue;
                        };
                        let msg = BagMessage {
                            topic,
                            log_time: m.log_time,
                            data: m.data,
                        };
                        if !each(msg)? {
                            return Ok(end);
                        }
                    }
                    end.truncated |= it.truncated;
                    end.skipped.append(&mut it.skipped);
                }
                Storage::Sqlite => {
                    let db = SqliteFile::open(path)?;
                    let ids: HashMap<i64, Option<usize>> = db
                        .topics()?
                        .into_iter()
                        .map(|t| (t.id, by_name.get(t.name.as_str()).copied()))
                        .collect();
                    let mut go_on = true;
                    db.for_each(|id, log_time, data| match ids.get(&id).copied().flatten() {
                        Some(topic) => {
                            go_on = each(BagMessage {
                                topic,
                                log_time,
                                data,
                            })?;
                            Ok(go_on)
                        }
                        None => {
                            end.unlisted += 1;
                            Ok(true)
                        }
                    })?;
                    if !go_on {
                        return Ok(end);
                    }
                }
            }
        }
        Ok(end)
    }

    /// Read every message and count.
    pub fn summary(&self) -> Result<Summary, BagError> {
        let mut s = Summary {
            counts: vec![0; self.topics.len()],
            ..Default::default()
        };
        let end = self.for_each(|m| {
            s.counts[m.topic] += 1;
            s.bytes += m.data.len() as u64;
            s.first = Some(s.first.map_or(m.log_time, |f: u64| f.min(m.log_time)));
            s.last = s.last.max(m.log_time);
            Ok(true)
        })?;
        s.end = end;
        Ok(s)
    }

    /// What `bag info` prints.
    pub fn describe(&self, s: &Summary) -> String {
        let mut o = String::new();
        let total: u64 = s.counts.iter().sum();
        let files: u64 = self
            .files
            .iter()
            .filter_map(|f| f.metadata().ok())
            .map(|m| m.len())
            .sum();
        let (start, end) = (s.first.unwrap_or(0), s.last);
        let _ = writeln!(
            o,
            "Files:             {}",
            self.info.relative_file_paths.join(", ")
        );
        let _ = writeln!(o, "Bag size:          {}", human_bytes(files));
        let _ = writeln!(o, "Storage id:        {}", self.storage());
        let _ = writeln!(o, "ROS distro:        {}", self.info.ros_distro);
        let _ = writeln!(
            o,
            "Duration:          {:.9}s",
            end.saturating_sub(start) as f64 * 1e-9
        );
        let _ = writeln!(
            o,
            "Start:             {} ({:.9})",
            start,
            start as f64 * 1e-9
        );
        let _ = writeln!(o, "End:               {} ({:.9})", end, end as f64 * 1e-9);
        let _ = writeln!(o, "Messages:          {total}");
        let _ = write!(o, "Topic information: ");
        let width = self.topics.iter().map(|t| t.name.len()).max().unwrap_or(0);
        let twidth = self
            .topics
            .iter()
            .map(|t| t.type_name.len())
            .max()
            .unwrap_or(0);
        for (i, (t, n)) in self.topics.iter().zip(&s.counts).enumerate() {
            if i > 0 {
                o.push_str("                   ");
            }
            let _ = writeln!(
                o,
                "Topic: {:width$} | Type: {:twidth$} | Count: {n} | Serialization Format: cdr",
                t.name, t.type_name
            );
        }
        if self.topics.is_empty() {
            o.push('\n');
        }
        if total == 0 {
            o.push_str("Note:              the bag is empty (no messages)\n");
        }
        if s.end.truncated {
            let _ = writeln!(
                o,
                "Note:              a storage file is cut off (recorder killed?): the {total} \
                 messages of its complete chunks were read; `re-gait bag recover {}` writes a \
                 closed copy",
                self.dir.display()
            );
        }
        let listed: u64 = self.topics.iter().map(|t| t.listed_count).sum();
        if listed != total && !s.end.truncated && s.end.skipped.is_empty() {
            let _ = writeln!(
                o,
                "Note:              metadata.yaml lists {listed} messages, the storage holds {total}"
            );
        }
        for c in &s.end.skipped {
            let _ = writeln!(
                o,
                "Note:              {c}; the counts above are of the other chunks"
            );
        }
        if s.end.unlisted > 0 {
            let _ = writeln!(
                o,
                "Note:              {} messages on topics metadata.yaml does not list were skipped",
                s.end.unlisted
            );
        }
        o
    }
}

/// The name, inside the bag directory `dir`, of a storage file that `metadata.yaml` lists as
/// `listed`. rosbag2 has written paths with and without the directory's name in front, so a
/// relative path of plain names is taken by its last name; a path that leaves the directory
/// (`..`, an absolute path) is refused.
pub(crate) fn storage_file_name(dir: &Path, listed: &str) -> Result<PathBuf, BagError> {
    use std::path::Component;
    let path = Path::new(listed);
    let plain = path
        .components()
        .all(|c| matches!(c, Component::Normal(_) | Component::CurDir));
    match path.file_name() {
        Some(name) if plain => Ok(PathBuf::from(name)),
        _ => Err(BagError::Invalid(format!(
            "{}: metadata.yaml lists the storage file {listed:?}, which is not inside the bag directory (storage files are named relative to it, without `..`)",
            dir.display()
        ))),
    }
}

/// Counts from reading a whole bag.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    /// Per topic, in [`Bag::topics`] order.
    pub(crate) counts: Vec<u64>,
    /// Earliest message, ns.
    pub(crate) first: Option<u64>,
    /// Latest message, ns.
    pub(crate) last: u64,
    /// Message bytes.
    pub(crate) bytes: u64,
    /// How the scan ended.
    pub(crate) end: ScanEnd,
}

fn human_bytes(n: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = n as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    format!("{v:.1} {}", units[u])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn storage_files_are_named_inside_the_bag_directory() {
        let dir = Path::new("/bags/b");
        for (listed, name) in [
            ("b_0.mcap", "b_0.mcap"),
            ("b/b_0.mcap", "b_0.mcap"),
            ("./b_0.db3", "b_0.db3"),
        ] {
            let got = storage_file_name(dir, listed).expect(listed);
            assert_eq!(got, PathBuf::from(name), "{listed}");
        }
        for listed in ["../../x.mcap", "b/../x.mcap", "/tmp/x.mcap", "..", ""] {
            let e = storage_file_name(dir, listed)
                .expect_err(listed)
                .to_string();
            assert!(
                e.contains(&format!("{listed:?}")) && e.contains("not inside the bag directory"),
                "{listed}: {e}"
            );
        }
    }
}
