//! sqlite3 storage (rosbag2's default before Iron): tables `topics` and `messages`, messages
//! read in time order.

use super::BagError;
use super::mcap_file::MAX_RECORD_BYTES;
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
        // The file comes from anywhere: its schema's views, triggers and defaults may call no
        // function with side effects.
        conn.pragma_update(None, "trusted_schema", false)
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
        let file = SqliteFile {
            path: path.to_path_buf(),
            conn,
        };
        file.require_columns("topics", &["id", "name", "type", "serialization_format"])?;
        file.require_columns("messages", &["id", "topic_id", "timestamp", "data"])?;
        Ok(file)
    }

    /// An error naming the first of `columns` that `table` lacks.
    fn require_columns(&self, table: &str, columns: &[&str]) -> Result<(), BagError> {
        let mut st = self
            .conn
            .prepare("SELECT name FROM pragma_table_xinfo(?1)")
            .map_err(err(&self.path))?;
        let have: Vec<String> = st
            .query_map([table], |r| r.get(0))
            .map_err(err(&self.path))?
            .collect::<Result<_, _>>()
            .map_err(err(&self.path))?;
        match columns.iter().find(|c| !have.iter().any(|h| h == *c)) {
            Some(c) => Err(BagError::Invalid(format!(
                "{}: not a rosbag2 sqlite3 database: table `{table}` has no column `{c}`",
                self.path.display()
            ))),
            None => Ok(()),
        }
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
    /// stops the scan by returning `Ok(false)`). A row whose topic or timestamp is not an
    /// integer, whose timestamp is negative, or whose data is not a blob of at most the file's
    /// size (and [`MAX_RECORD_BYTES`]) is an error naming the row; its data is not loaded.
    pub(crate) fn for_each(
        &self,
        mut each: impl FnMut(i64, u64, Vec<u8>) -> Result<bool, BagError>,
    ) -> Result<(), BagError> {
        let file_len = std::fs::metadata(&self.path)
            .map_err(|e| BagError::io(&self.path, e))?
            .len();
        let bound = file_len.min(MAX_RECORD_BYTES) as i64;
        let mut st = self
            .conn
            .prepare(
                "SELECT id, typeof(topic_id), topic_id, typeof(timestamp), timestamp, \
                 typeof(data), length(data), \
                 CASE WHEN typeof(data) = 'blob' AND length(data) <= ?1 THEN data END \
                 FROM messages ORDER BY timestamp, id",
            )
            .map_err(err(&self.path))?;
        let mut rows = st.query([bound]).map_err(err(&self.path))?;
        let bad = |row: &str, what: String| {
            BagError::Invalid(format!(
                "{}: messages row {row}: {what}",
                self.path.display()
            ))
        };
        while let Some(r) = rows.next().map_err(err(&self.path))? {
            let row = match r.get_ref(0).map_err(err(&self.path))? {
                rusqlite::types::ValueRef::Integer(i) => i.to_string(),
                other => format!("with id {:?}", other.data_type()),
            };
            let kind = |i: usize| -> Result<String, BagError> { r.get(i).map_err(err(&self.path)) };
            let (topic_kind, t_kind, data_kind) = (kind(1)?, kind(3)?, kind(5)?);
            if topic_kind != "integer" {
                return Err(bad(
                    &row,
                    format!("topic_id is {topic_kind}, not an integer"),
                ));
            }
            if t_kind != "integer" {
                return Err(bad(
                    &row,
                    format!("timestamp is {t_kind}, not an integer (ns)"),
                ));
            }
            let topic: i64 = r.get(2).map_err(err(&self.path))?;
            let t: i64 = r.get(4).map_err(err(&self.path))?;
            if t < 0 {
                return Err(bad(&row, format!("timestamp {t} ns is negative")));
            }
            if data_kind != "blob" {
                return Err(bad(&row, format!("data is {data_kind}, not a blob")));
            }
            let size: i64 = r.get(6).map_err(err(&self.path))?;
            if size > bound {
                return Err(bad(
                    &row,
                    format!(
                        "data of {size} bytes, more than the {bound} a message may have \
                         (the file's size, at most {MAX_RECORD_BYTES})"
                    ),
                ));
            }
            let data: Vec<u8> = r.get(7).map_err(err(&self.path))?;
            if !each(topic, t as u64, data)? {
                break;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opens_with_an_untrusted_schema() {
        let dir = std::env::temp_dir().join(format!("re_gait_sqlite_trust_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("t.db3");
        let _ = std::fs::remove_file(&path);
        Connection::open(&path)
            .expect("create")
            .execute_batch(
                "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, \
                 serialization_format TEXT); \
                 CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, \
                 timestamp INTEGER, data BLOB);",
            )
            .expect("tables");
        let db = SqliteFile::open(&path).expect("open");
        let trusted: i64 = db
            .conn
            .query_row("PRAGMA trusted_schema", [], |r| r.get(0))
            .expect("pragma");
        assert_eq!(trusted, 0);
        drop(db);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
