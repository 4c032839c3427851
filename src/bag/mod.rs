//! rosbag2 bags without ROS: a reader of MCAP and sqlite3 bags as `ros2 bag record` writes them
//! ([`read`]), the recovery of a bag whose recorder was killed ([`recover`]), playing a bag's
//! messages at their recorded timing into any sink ([`play`]), and, with the `ros` feature, the
//! node's recorder (`record`) and the player that publishes them over DDS (`replay`).
//!
//! The format written is rosbag2's (format version 9): a directory holding `metadata.yaml` and
//! one MCAP file with the `ros2` profile, chunked and compressed, one schema per type in
//! `ros2msg` encoding with the text of every nested type, message encoding `cdr` (data with its
//! 4-byte encapsulation header), and each topic's offered QoS in its channel's metadata.

pub(crate) mod file;
pub(crate) mod mcap_file;
pub mod metadata;
pub mod play;
pub mod read;
#[cfg(feature = "ros")]
pub mod record;
pub mod recover;
#[cfg(feature = "ros")]
pub mod replay;
pub(crate) mod sqlite;

pub use metadata::BagInfo;
pub use read::{Bag, Summary};
#[cfg(feature = "ros")]
pub use record::Compression;
#[cfg(feature = "ros")]
pub(crate) use record::{RecordOptions, RecordStats, Recorder, Tap};

/// The CDR (XCDR1) little-endian encapsulation header that begins every message a bag stores.
pub(crate) const CDR_LE: [u8; 4] = [0, 1, 0, 0];

use std::path::Path;

/// Why a bag cannot be written, read or played.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// A file cannot be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The bag is malformed, incomplete or of a kind this program cannot handle.
    #[error("{0}")]
    Invalid(String),
    /// The MCAP library refused.
    #[error("{path}: MCAP: {source}")]
    Mcap {
        /// The file.
        path: String,
        /// Why.
        source: mcap::McapError,
    },
    /// The sqlite3 storage cannot be read.
    #[error("{path}: sqlite3: {source}")]
    Sqlite {
        /// The file.
        path: String,
        /// Why.
        source: rusqlite::Error,
    },
    /// A write error (a full disk) stopped the recording; the bag was ended with what was
    /// written before it. The text says what failed and what the bag holds.
    #[cfg(feature = "ros")]
    #[error("{0}")]
    Stopped(String),
    /// Publishing failed.
    #[cfg(feature = "ros")]
    #[error("DDS: {0}")]
    Dds(String),
}

impl BagError {
    /// An I/O error on `path`.
    pub(crate) fn io(path: &Path, source: std::io::Error) -> BagError {
        BagError::Io {
            path: path.display().to_string(),
            source,
        }
    }

    /// An MCAP error on `path` (an I/O error under it is told as one, naming the cause, such as
    /// a full disk).
    pub(crate) fn mcap(path: &Path, source: mcap::McapError) -> BagError {
        match source {
            mcap::McapError::Io(e) => BagError::io(path, e),
            source => BagError::Mcap {
                path: path.display().to_string(),
                source,
            },
        }
    }
}
