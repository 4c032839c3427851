//! sqlite3 storage (rosbag2's default before Iron): tables `topics` and `messages`, messages
//! read in time order.

use super::BagError;
use rusqlite::{Connection, OpenFlags};
use std::path::{Path, PathBuf};

/// A topic row.
#[derive(Clone, Debug)]
pub(crate) struct SqliteTopic {
    /// Row id, referenced by `messages.topic_id`.
    pub(crate) id: i64,
    /// `/name`.
    pub(crate) name: String,
}

/// An open sqlite3 storage file.
pub(crate) struct SqliteFile {
    path: PathBuf,
    conn: Connection,
}

fn err(path: &Path) -> impl Fn(rusqlite::Error) -> BagError + '_ {
    move |source| BagError::Sqlite {
        path: path.display().to_string(),
        source,
    }
}

impl SqliteFile {
    /// Open read-only; an error when the file is not a rosbag2 database.
    pub(crate) fn open(path: &Path) -> Result<SqliteFile, BagError> {
        if !path.is_file() {
            return Err(BagError::Invalid(format!(
                "{}: storage file missing",
                path.display()
            )));
        }
        let conn = Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_ONLY)
            .map_err(err(path))?;
        let tables: i64 = conn
            .query_row(
                "SELECT count(*) FROM sqlite_master WHERE type = 'table' \
                 AND name IN ('topics', 'messages')",
                [],
                |r| r.get(0),
            )
            .map_err(|e| {
                BagError::Invalid(format!(
                    "{}: not a rosbag2 sqlite3 database ({e})",
                    path.display()
                ))
            })?;
        if tables != 2 {
            return Err(BagError::Invalid(format!(
                "{}: not a rosbag2 sqlite3 database (no `topics` and `messages` tables)",
                path.display()
            )));
        }
        Ok(SqliteFile {
            path: path.to_path_buf(),
            conn,
        })
    }

    /// The topics (the query also checks that the table has rosbag2's columns; their types and
    /// QoS are read from `metadata.yaml`).
    pub(crate) fn topics(&self) -> Result<Vec<SqliteTopic>, BagError> {
        let has_qos = self
            .conn
            .prepare("SELECT offered_qos_profiles FROM topics LIMIT 0")
            .is_ok();
        let sql = if has_qos {
            "SELECT id, name, type, serialization_format, offered_qos_profiles FROM topics ORDER BY id"
        } else {
            "SELECT id, name, type, serialization_format, '' FROM topics ORDER BY id"
        };
        let mut st = self.conn.prepare(sql).map_err(err(&self.path))?;
        let rows = st
            .query_map([], |r| {
                Ok(SqliteTopic {
                    id: r.get(0)?,
                    name: r.get(1)?,
                })
            })
            .map_err(err(&self.path))?;
        rows.collect::<Result<_, _>>().map_err(err(&self.path))
    }

    /// Every message as `(topic id, timestamp ns, data)`, in time order, given to `each` (which
    /// stops the scan by returning `Ok(false)`).
    pub(crate) fn for_each(
        &self,
        mut each: impl FnMut(i64, u64, Vec<u8>) -> Result<bool, BagError>,
    ) -> Result<(), BagError> {
        let mut st = self
            .conn
            .prepare("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id")
            .map_err(err(&self.path))?;
        let mut rows = st.query([]).map_err(err(&self.path))?;
        while let Some(r) = rows.next().map_err(err(&self.path))? {
            let topic: i64 = r.get(0).map_err(err(&self.path))?;
            let t: i64 = r.get(1).map_err(err(&self.path))?;
            let data: Vec<u8> = r.get(2).map_err(err(&self.path))?;
            if !each(topic, t.max(0) as u64, data)? {
                break;
            }
        }
        Ok(())
    }
}
