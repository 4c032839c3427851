//! `re-gait bag recover`: a closed copy of a bag whose recorder was killed.

use super::BagError;
use super::file::Output;
use super::mcap_file::{BagWriter, McapMessages, WriterTopic};
use super::metadata::BagInfo;
use std::path::{Path, PathBuf};

/// What [`recover`] wrote.
#[derive(Clone, Debug)]
pub struct Recovered {
    /// The new bag's metadata.
    pub info: BagInfo,
    /// The source was cut off (every complete chunk was kept).
    pub truncated: bool,
    /// Damaged chunks of the source that were left out, one line each (file, chunk, offset,
    /// reason).
    pub skipped: Vec<String>,
}

/// Write a closed copy of a bag whose recorder was killed: every message of every complete
/// chunk of its MCAP file (found through `metadata.yaml`, or the only `.mcap` file in `src`),
/// with its schemas, channels and QoS, into the new directory `out`. Returns the new metadata.
pub fn recover(src: &Path, out: &Path) -> Result<Recovered, BagError> {
    let file = match BagInfo::read(src) {
        Ok(info) => {
            if info.storage_identifier != "mcap" || info.relative_file_paths.len() != 1 {
                return Err(BagError::Invalid(format!(
                    "{}: recover handles bags of one MCAP file",
                    src.display()
                )));
            }
            src.join(super::read::storage_file_name(
                src,
                &info.relative_file_paths[0],
            )?)
        }
        Err(_) => {
            let mut found: Vec<PathBuf> = std::fs::read_dir(src)
                .map_err(|e| BagError::io(src, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
                .collect();
            if found.len() != 1 {
                return Err(BagError::Invalid(format!(
                    "{}: no metadata.yaml and {} .mcap files (need exactly one)",
                    src.display(),
                    found.len()
                )));
            }
            found.remove(0)
        }
    };
    // First pass: the channels (they precede their messages).
    let mut scan = McapMessages::open(&file)?;
    for m in scan.by_ref() {
        m?;
    }
    let mut ids: Vec<u16> = scan.channels.keys().copied().collect();
    ids.sort_unstable();
    let topics: Vec<WriterTopic> = ids
        .iter()
        .map(|id| {
            let c = &scan.channels[id];
            WriterTopic {
                name: c.topic.clone(),
                type_name: c.type_name.clone(),
                definition: c.definition.clone(),
                qos_yaml: c.qos_yaml.clone(),
            }
        })
        .collect();
    let names: Vec<String> = topics.iter().map(|t| t.name.clone()).collect();
    let mut writer = BagWriter::create(
        out,
        topics,
        Some(mcap::Compression::Zstd),
        mcap::WriteOptions::DEFAULT_CHUNK_SIZE,
        Output::disk(true),
    )?;
    let mut read = McapMessages::open(&file)?;
    for m in read.by_ref() {
        let m = m?;
        if let Some(i) = names.iter().position(|n| *n == m.topic) {
            writer.write(i, m.log_time, &m.data)?;
        }
    }
    Ok(Recovered {
        info: writer.finish()?,
        truncated: read.truncated,
        skipped: read.skipped.iter().map(|c| c.to_string()).collect(),
    })
}
