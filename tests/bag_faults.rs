//! Bags from anywhere: files made here byte by byte (with the `mcap` and `rusqlite` crates or by
//! hand) that lie about sizes, carry a damaged chunk, hold bad sqlite3 rows or point outside
//! their directory. Each gets one clear line (or the good part of the bag), never a panic or a
//! huge allocation. No peers needed.

#![cfg(feature = "bags")]

mod common;

use common::{BIN, TempDir};
use std::collections::BTreeMap;
use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const TOPIC: &str = "/chatter";
const TYPE: &str = "std_msgs/msg/String";

/// `metadata.yaml` of a bag of one storage file holding `count` messages on [`TOPIC`].
fn metadata(dir: &Path, storage: &str, file: &str, count: u64) {
    let yaml = format!(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: {storage}\n  \
         relative_file_paths:\n    - {file:?}\n  duration:\n    nanoseconds: 0\n  \
         starting_time:\n    nanoseconds_since_epoch: 0\n  message_count: {count}\n  \
         topics_with_message_count:\n    - topic_metadata:\n        name: {TOPIC}\n        \
         type: {TYPE}\n        serialization_format: cdr\n        offered_qos_profiles: ''\n      \
         message_count: {count}\n"
    );
    fs::create_dir_all(dir).expect("bag dir");
    fs::write(dir.join("metadata.yaml"), yaml).expect("metadata.yaml");
}

/// An MCAP file at `path` of `chunks` zstd chunks of `per_chunk` messages each; the (offset,
/// length) of each chunk record.
fn write_mcap(path: &Path, chunks: u64, per_chunk: u64) -> Vec<(u64, u64)> {
    let file = fs::File::create(path).expect("mcap file");
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(Some(mcap::Compression::Zstd))
        .create(std::io::BufWriter::new(file))
        .expect("writer");
    let schema = w
        .add_schema(TYPE, "ros2msg", b"string data")
        .expect("schema");
    let channel = w
        .add_channel(schema, TOPIC, "cdr", &BTreeMap::new())
        .expect("channel");
    let mut seq = 0u32;
    for _ in 0..chunks {
        for _ in 0..per_chunk {
            seq += 1;
            let mut data = vec![0, 1, 0, 0];
            data.extend((0..200u32).map(|i| (i * 7 + seq) as u8));
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: seq,
                    log_time: 1_000_000_000 + u64::from(seq) * 1_000_000,
                    publish_time: 0,
                },
                &data,
            )
            .expect("message");
        }
        w.flush().expect("end the chunk");
    }
    w.finish().expect("finish");
    drop(w);
    let bytes = fs::read(path).expect("read back");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("a summary");
    summary
        .chunk_indexes
        .iter()
        .map(|c| (c.chunk_start_offset, c.chunk_length))
        .collect()
}

/// Run re-gait; (success, stdout, stderr, peak RSS in KiB) measured with `wait4`.
// The child is reaped by `wait4` (which also gives its peak RSS), not by `Child::wait`.
#[allow(clippy::zombie_processes)]
fn run_measured(args: &[&Path]) -> (bool, String, String, i64) {
    let mut child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run re-gait");
    let (mut out, mut err) = (String::new(), String::new());
    child
        .stdout
        .take()
        .expect("stdout")
        .read_to_string(&mut out)
        .expect("stdout");
    child
        .stderr
        .take()
        .expect("stderr")
        .read_to_string(&mut err)
        .expect("stderr");
    let mut status = 0;
    // SAFETY: a zeroed rusage is a valid value to be written; the pid is our own child's.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = child.id() as libc::pid_t;
    // SAFETY: plain syscall on our child with valid pointers; the child is reaped here once.
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(r, pid, "wait4: {}", std::io::Error::last_os_error());
    let ok = libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0;
    (ok, out, err, usage.ru_maxrss)
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(BIN).args(args).output().expect("run re-gait");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `args` fails with one line `re-gait: ...` holding every one of `expect`.
fn refused(args: &[&str], expect: &[&str]) {
    let (ok, _, err) = run(args);
    assert!(!ok, "{args:?} succeeded");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert!(err.starts_with("re-gait: "), "{args:?}: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err}"
    );
    for e in expect {
        assert!(err.contains(e), "{args:?}: want {e:?} in {err}");
    }
}

#[test]
fn a_few_bytes_declaring_a_1_gib_chunk_are_refused_in_little_memory() {
    let dir = TempDir::new("huge");
    let bag = dir.join("huge");
    metadata(&bag, "mcap", "huge_0.mcap", 1);
    // Magic, then a chunk record of 1 GiB whose 40-byte header declares 1 GiB of uncompressed
    // records with a CRC (so a reader would load them whole to check it), and nothing more.
    let len: u64 = 1 << 30;
    let mut f = mcap::MAGIC.to_vec();
    f.push(0x06);
    f.extend(len.to_le_bytes());
    f.extend(0u64.to_le_bytes()); // start
    f.extend(0u64.to_le_bytes()); // end
    f.extend((len - 40).to_le_bytes()); // uncompressed size
    f.extend(1u32.to_le_bytes()); // uncompressed CRC
    f.extend(0u32.to_le_bytes()); // compression "" (none)
    f.extend((len - 40).to_le_bytes()); // compressed size
    assert_eq!(f.len(), 8 + 9 + 40);
    fs::write(bag.join("huge_0.mcap"), &f).expect("file");

    let (ok, out, err, rss_kib) = run_measured(&[Path::new("bag"), Path::new("info"), &bag]);
    assert!(!ok, "bag info accepted it: {out}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(
        err.starts_with("re-gait: ")
            && err.contains("huge_0.mcap")
            && err.contains("chunk record at byte 8")
            && err.contains("1073741824 bytes"),
        "{err}"
    );
    assert!(
        rss_kib < 100 * 1024,
        "bag info peaked at {rss_kib} KiB on a {}-byte file",
        f.len()
    );
    // recover reads the same way.
    let (ok, _, err, rss_kib) = run_measured(&[
        Path::new("bag"),
        Path::new("recover"),
        &bag,
        Path::new("--out"),
        &dir.join("out"),
    ]);
    assert!(!ok && err.contains("1073741824 bytes"), "{err}");
    assert!(rss_kib < 100 * 1024, "bag recover peaked at {rss_kib} KiB");
}

#[test]
fn a_corrupt_middle_chunk_is_skipped_and_named_and_the_others_are_read() {
    let dir = TempDir::new("corrupt");
    let bag = dir.join("corrupt");
    metadata(&bag, "mcap", "corrupt_0.mcap", 15);
    let file = bag.join("corrupt_0.mcap");
    let chunks = write_mcap(&file, 3, 5);
    assert_eq!(chunks.len(), 3, "the writer made {chunks:?}");
    // Sound, it reads whole.
    let (ok, out, err) = run(&["bag", "info", s(&bag)]);
    assert!(ok && out.contains("Count: 15 "), "{out}{err}");
    // Damage the compressed records in the middle of chunk 2.
    let mut bytes = fs::read(&file).expect("read");
    let (off, len) = chunks[1];
    let mid = (off + len / 2 + 20) as usize;
    assert!(mid + 4 < (off + len) as usize);
    for b in &mut bytes[mid..mid + 4] {
        *b ^= 0xff;
    }
    fs::write(&file, &bytes).expect("write");

    let (ok, out, err) = run(&["bag", "info", s(&bag)]);
    assert!(ok, "bag info failed: {err}");
    assert!(out.contains("Count: 10 "), "{out}");
    assert!(out.contains("Messages:          10\n"), "{out}");
    let note = format!("chunk 2 (at byte {off}) skipped");
    assert!(out.contains(&note), "want {note:?} in {out}");
    assert_eq!(out.matches("skipped:").count(), 1, "{out}");

    let rec = dir.join("recovered");
    let (ok, out, err) = run(&["bag", "recover", s(&bag), "--out", s(&rec)]);
    assert!(ok, "bag recover failed: {err}");
    assert!(
        out.contains(&note) && out.contains("10 messages written"),
        "{out}"
    );
    let (ok, out, err) = run(&["bag", "info", s(&rec)]);
    assert!(
        ok && out.contains("Count: 10 ") && !out.contains("skipped"),
        "{out}{err}"
    );
}

/// A sqlite3 bag at `dir` whose `messages` table is made by `create` and filled by `fill`.
fn sqlite_bag(dir: &Path, create: &str, fill: &str) -> PathBuf {
    metadata(dir, "sqlite3", "x_0.db3", 1);
    let db = dir.join("x_0.db3");
    let conn = rusqlite::Connection::open(&db).expect("db");
    conn.execute_batch(&format!(
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
         serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL); \
         INSERT INTO topics VALUES (1, '{TOPIC}', '{TYPE}', 'cdr', ''); {create}; {fill};"
    ))
    .expect("fill the db");
    db
}

#[test]
fn sqlite3_bags_with_bad_rows_or_columns_get_one_clear_line() {
    let dir = TempDir::new("sqlite");
    let table = "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, \
                 timestamp INTEGER, data BLOB)";
    let good = "INSERT INTO messages VALUES (1, 1, 5, x'0001000000')";
    // A sound one reads.
    let ok_bag = dir.join("ok");
    sqlite_bag(&ok_bag, table, good);
    let (ok, out, err) = run(&["bag", "info", s(&ok_bag)]);
    assert!(ok && out.contains("Count: 1 "), "{out}{err}");

    let null = dir.join("null");
    sqlite_bag(
        &null,
        table,
        &format!("{good}; INSERT INTO messages VALUES (2, 1, 6, NULL)"),
    );
    refused(
        &["bag", "info", s(&null)],
        &["x_0.db3", "messages row 2", "data is null, not a blob"],
    );
    refused(&["replay", s(&null)], &["messages row 2", "data is null"]);

    let negative = dir.join("negative");
    sqlite_bag(
        &negative,
        table,
        "INSERT INTO messages VALUES (7, 1, -5, x'0001000000')",
    );
    refused(
        &["bag", "info", s(&negative)],
        &["messages row 7", "timestamp -5 ns is negative"],
    );

    let missing = dir.join("missing");
    sqlite_bag(
        &missing,
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER)",
        "INSERT INTO messages VALUES (1, 1, 5)",
    );
    refused(
        &["bag", "info", s(&missing)],
        &["x_0.db3", "table `messages` has no column `data`"],
    );

    // A blob computed by the schema, far larger than the file: refused before it is made.
    let computed = dir.join("computed");
    sqlite_bag(
        &computed,
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, \
         data BLOB GENERATED ALWAYS AS (zeroblob(60000000)) VIRTUAL)",
        "INSERT INTO messages(id, topic_id, timestamp) VALUES (3, 1, 5)",
    );
    refused(
        &["bag", "info", s(&computed)],
        &["messages row 3", "data of 60000000 bytes, more than the"],
    );
}

#[test]
fn metadata_naming_a_file_outside_the_bag_is_refused() {
    let dir = TempDir::new("outside");
    let bag = dir.join("bag");
    // The file is there under its last name too, so taking only that name would read it.
    metadata(&bag, "mcap", "../../x.mcap", 5);
    write_mcap(&bag.join("x.mcap"), 1, 5);
    fs::copy(bag.join("x.mcap"), dir.join("x.mcap")).expect("copy");
    let expect = ["\"../../x.mcap\"", "not inside the bag directory"];
    refused(&["bag", "info", s(&bag)], &expect);
    refused(&["replay", s(&bag)], &expect);
    refused(
        &["bag", "recover", s(&bag), "--out", s(&dir.join("out"))],
        &expect,
    );
    metadata(&bag, "mcap", "/tmp/x.mcap", 5);
    refused(
        &["bag", "info", s(&bag)],
        &["\"/tmp/x.mcap\"", "not inside"],
    );
    // A path with the directory's name in front (as rosbag2 has written) still reads.
    metadata(&bag, "mcap", "bag/x.mcap", 5);
    let (ok, out, err) = run(&["bag", "info", s(&bag)]);
    assert!(ok && out.contains("Count: 5 "), "{out}{err}");
}
