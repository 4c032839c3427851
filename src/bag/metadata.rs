//! `metadata.yaml`, the description rosbag2 keeps beside a bag's storage files (format version 9
//! when written here; versions 4 to 9 are read).

use super::BagError;
use super::file::Output;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// The file name.
pub(crate) const FILE: &str = "metadata.yaml";

/// The whole file.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct MetadataFile {
    /// Its only key.
    pub(crate) rosbag2_bagfile_information: BagInfo,
}

/// `rosbag2_bagfile_information`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct BagInfo {
    /// Format version.
    pub version: u32,
    /// `mcap` or `sqlite3`.
    pub storage_identifier: String,
    /// Storage files, relative to the bag directory.
    pub relative_file_paths: Vec<String>,
    /// Last message time minus first, ns.
    pub duration: Nanoseconds,
    /// First message time.
    pub starting_time: SinceEpoch,
    /// All messages.
    pub message_count: u64,
    /// One entry per topic.
    pub topics_with_message_count: Vec<TopicCount>,
    /// `""` or `zstd` (whole-file compression, which this program does not write).
    #[serde(default)]
    pub compression_format: String,
    /// `""`, `FILE` or `MESSAGE`.
    #[serde(default)]
    pub compression_mode: String,
    /// Per storage file (version 5 and later).
    #[serde(default)]
    pub files: Vec<FileInfo>,
    /// Free key-value pairs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub custom_data: Option<serde_yaml::Value>,
    /// The ROS distribution the bag was written for.
    #[serde(default)]
    pub ros_distro: String,
}

/// `{nanoseconds: n}`.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct Nanoseconds {
    /// ns.
    pub nanoseconds: u64,
}

/// `{nanoseconds_since_epoch: n}`.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct SinceEpoch {
    /// ns since the Unix epoch.
    pub nanoseconds_since_epoch: u64,
}

/// One topic and its count.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TopicCount {
    /// The topic.
    pub topic_metadata: TopicMetadata,
    /// Its messages.
    pub message_count: u64,
}

/// A topic's description.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TopicMetadata {
    /// `/name`.
    pub name: String,
    /// `pkg/msg/Type`.
    #[serde(rename = "type")]
    pub type_name: String,
    /// `cdr`.
    pub serialization_format: String,
    /// A YAML list (version 9) or a YAML string holding one (older versions).
    #[serde(default)]
    pub offered_qos_profiles: serde_yaml::Value,
    /// `RIHS01_...`, empty when unknown.
    #[serde(default)]
    pub type_description_hash: String,
}

/// One storage file.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FileInfo {
    /// Relative path.
    pub path: String,
    /// First message time.
    pub starting_time: SinceEpoch,
    /// Last minus first, ns.
    pub duration: Nanoseconds,
    /// Messages in the file.
    pub message_count: u64,
}

impl BagInfo {
    /// Read `DIR/metadata.yaml`.
    pub(crate) fn read(dir: &Path) -> Result<BagInfo, BagError> {
        let path = dir.join(FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                BagError::Invalid(format!(
                    "{}: no {FILE}: not a rosbag2 bag directory (if the recorder was killed, \
                     run `re-gait bag recover {}`)",
                    dir.display(),
                    dir.display()
                ))
            } else {
                BagError::io(&path, e)
            }
        })?;
        let file: MetadataFile = serde_yaml::from_str(&text)
            .map_err(|e| BagError::Invalid(format!("{}: {e}", path.display())))?;
        let info = file.rosbag2_bagfile_information;
        if !(4..=9).contains(&info.version) {
            return Err(BagError::Invalid(format!(
                "{}: rosbag2 metadata version {} (versions 4 to 9 are read)",
                path.display(),
                info.version
            )));
        }
        Ok(info)
    }

    /// Write `DIR/metadata.yaml` into `out`: a temporary file, synced when `out.fsync`, renamed
    /// over the old one (so a reader never sees half of it), then the directory synced. The
    /// temporary file is removed when it cannot be written whole.
    pub(crate) fn write_to(&self, dir: &Path, out: &Output) -> Result<(), BagError> {
        let text = serde_yaml::to_string(&MetadataFile {
            rosbag2_bagfile_information: self.clone(),
        })
        .map_err(|e| BagError::Invalid(format!("metadata: {e}")))?;
        let tmp = dir.join(".metadata.yaml.tmp");
        let written = out.fs.create(&tmp).and_then(|mut f| {
            f.write_all(text.as_bytes())?;
            if out.fsync { f.sync() } else { Ok(()) }
        });
        if let Err(e) = written {
            let _ = out.fs.remove(&tmp);
            return Err(BagError::io(&tmp, e));
        }
        let path = dir.join(FILE);
        std::fs::rename(&tmp, &path).map_err(|e| BagError::io(&path, e))?;
        if out.fsync {
            out.fs.sync_dir(dir).map_err(|e| BagError::io(dir, e))?;
        }
        Ok(())
    }
}

impl TopicMetadata {
    /// The offered QoS profiles as one YAML text (whatever the version's shape).
    pub(crate) fn qos_yaml(&self) -> String {
        match &self.offered_qos_profiles {
            serde_yaml::Value::String(s) => s.clone(),
            serde_yaml::Value::Null => String::new(),
            v => serde_yaml::to_string(v).unwrap_or_default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_old_qos_string() {
        let dir = std::env::temp_dir().join(format!("re_gait_meta_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let info = BagInfo {
            version: 9,
            storage_identifier: "mcap".into(),
            relative_file_paths: vec!["a_0.mcap".into()],
            message_count: 3,
            topics_with_message_count: vec![TopicCount {
                topic_metadata: TopicMetadata {
                    name: "/zmp".into(),
                    type_name: "re_gait_msgs/msg/ZmpState".into(),
                    serialization_format: "cdr".into(),
                    offered_qos_profiles: serde_yaml::Value::String("- depth: 1\n".into()),
                    type_description_hash: String::new(),
                },
                message_count: 3,
            }],
            ..Default::default()
        };
        info.write_to(&dir, &Output::disk(true)).expect("write");
        let back = BagInfo::read(&dir).expect("read");
        assert_eq!(back.message_count, 3);
        let t = &back.topics_with_message_count[0].topic_metadata;
        assert_eq!(t.type_name, "re_gait_msgs/msg/ZmpState");
        assert_eq!(t.qos_yaml(), "- depth: 1\n");
        std::fs::remove_dir_all(&dir).expect("clean");
    }
}
