//! The files of a bag being written, behind a trait: on disk ([`Disk`]) in the program, and in
//! tests stand-ins that count their syncs or refuse bytes like a full disk. [`Output`] says which,
//! and whether each finished chunk and each `metadata.yaml` is synced to the device (`fsync`), so
//! that a power cut loses at most the chunk being filled.
//!
//! A bag being written also holds [`ROOM_FILE`], [`ROOM_BYTES`] of filler set aside when it is
//! created: on a full disk, removing it makes room to end the MCAP file and write the final
//! `metadata.yaml` (which is written beside the old one, then renamed over it). It is removed when
//! the bag is closed.

/// The name of the room set aside in a bag being written.
pub(crate) const ROOM_FILE: &str = ".room";
/// Its size: a final `metadata.yaml` and the MCAP end records, in blocks of up to 64 KiB.
pub(crate) const ROOM_BYTES: usize = 64 << 10;

/// Bytes that a compressing file system cannot shrink (an xorshift sequence), to fill the room.
fn filler(n: usize) -> Vec<u8> {
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 56) as u8
        })
        .collect()
}

use super::BagError;
use std::fs::File;
use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A file being written.
pub(crate) trait BagFile: Write + Send {
    /// Push what was written to the device (`fdatasync`).
    fn sync(&mut self) -> io::Result<()>;
    /// Cut the file to `len` bytes and write on from there.
    fn truncate(&mut self, len: u64) -> io::Result<()>;
}

/// Makes the files of a bag.
pub(crate) trait BagFs: Send + Sync + std::fmt::Debug {
    /// Create (or empty) `path` for writing.
    fn create(&self, path: &Path) -> io::Result<Box<dyn BagFile>>;
    /// Make the entries of `dir` (files created or renamed in it) durable.
    fn sync_dir(&self, dir: &Path) -> io::Result<()>;
    /// Remove the file `path` (giving its room back).
    fn remove(&self, path: &Path) -> io::Result<()>;
}

impl BagFile for File {
    fn sync(&mut self) -> io::Result<()> {
        self.sync_data()
    }

    fn truncate(&mut self, len: u64) -> io::Result<()> {
        self.set_len(len)?;
        self.seek(SeekFrom::Start(len)).map(|_| ())
    }
}

/// The real files.
#[derive(Debug)]
pub(crate) struct Disk;

impl BagFs for Disk {
    fn create(&self, path: &Path) -> io::Result<Box<dyn BagFile>> {
        Ok(Box::new(File::create(path)?))
    }

    fn sync_dir(&self, dir: &Path) -> io::Result<()> {
        File::open(dir)?.sync_all()
    }

    fn remove(&self, path: &Path) -> io::Result<()> {
        std::fs::remove_file(path)
    }
}

/// Where a bag is written and how durably.
#[derive(Clone, Debug)]
pub(crate) struct Output {
    /// The files.
    pub(crate) fs: Arc<dyn BagFs>,
    /// Sync each finished chunk, the closed file and each `metadata.yaml` (and the directory
    /// holding them) to the device.
    pub(crate) fsync: bool,
}

impl Output {
    /// Files on disk.
    pub(crate) fn disk(fsync: bool) -> Output {
        Output {
            fs: Arc::new(Disk),
            fsync,
        }
    }

    /// Write `DIR/`[`ROOM_FILE`] (synced with fsync); its path.
    pub(crate) fn set_aside_room(&self, dir: &Path) -> Result<PathBuf, BagError> {
        let room = dir.join(ROOM_FILE);
        self.fs
            .create(&room)
            .and_then(|mut f| {
                f.write_all(&filler(ROOM_BYTES))?;
                if self.fsync { f.sync() } else { Ok(()) }
            })
            .map_err(|e| BagError::io(&room, e))?;
        Ok(room)
    }
}

/// Stand-ins for tests: real files on disk that note each sync (the file's name and length) and,
/// past a byte budget shared by every file of the bag, refuse to write more, as a full disk does
/// (`ENOSPC`).
#[cfg(test)]
pub(crate) mod testing {
    use super::*;
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicU64, Ordering};

    /// What the files of one [`Counted`] did, and the bytes left before the disk is "full".
    #[derive(Debug, Default)]
    pub(crate) struct Counts {
        /// Each sync of a file: its name and its length then.
        pub(crate) file_syncs: Mutex<Vec<(String, u64)>>,
        /// Syncs of the directory.
        pub(crate) dir_syncs: AtomicU64,
        /// Bytes still accepted (all files together).
        pub(crate) room: AtomicU64,
        /// Whether cutting a file gives its bytes back (as on a real file system); false: the
        /// disk stays full whatever is removed.
        pub(crate) give_back: bool,
    }

    /// A [`BagFs`] of real files that counts and runs out of room.
    #[derive(Debug, Clone)]
    pub(crate) struct Counted(pub(crate) Arc<Counts>);

    impl Counted {
        /// With `room` bytes before writes fail.
        pub(crate) fn new(room: u64, give_back: bool) -> Counted {
            Counted(Arc::new(Counts {
                room: AtomicU64::new(room),
                give_back,
                ..Default::default()
            }))
        }

        /// The lengths at which the file `name` was synced.
        pub(crate) fn syncs_of(&self, name: &str) -> Vec<u64> {
            let syncs = self.0.file_syncs.lock().expect("lock");
            syncs
                .iter()
                .filter(|(n, _)| n == name)
                .map(|(_, len)| *len)
                .collect()
        }
    }

    struct CountedFile {
        name: String,
        file: File,
        counts: Arc<Counts>,
    }

    impl Write for CountedFile {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            let room = self.counts.room.load(Ordering::Relaxed);
            if room == 0 && !buf.is_empty() {
                return Err(io::Error::from_raw_os_error(28)); // ENOSPC
            }
            let n = self.file.write(&buf[..buf.len().min(room as usize)])?;
            self.counts.room.fetch_sub(n as u64, Ordering::Relaxed);
            Ok(n)
        }

        fn flush(&mut self) -> io::Result<()> {
            self.file.flush()
        }
    }

    impl BagFile for CountedFile {
        fn sync(&mut self) -> io::Result<()> {
            let len = self.file.metadata()?.len();
            let mut syncs = self.counts.file_syncs.lock().expect("lock");
            syncs.push((self.name.clone(), len));
            self.file.sync_data()
        }

        fn truncate(&mut self, len: u64) -> io::Result<()> {
            let old = self.file.metadata()?.len();
            BagFile::truncate(&mut self.file, len)?;
            if self.counts.give_back {
                let freed = old.saturating_sub(len);
                self.counts.room.fetch_add(freed, Ordering::Relaxed);
            }
            Ok(())
        }
    }

    impl BagFs for Counted {
        fn create(&self, path: &Path) -> io::Result<Box<dyn BagFile>> {
            Ok(Box::new(CountedFile {
                name: path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                file: File::create(path)?,
                counts: Arc::clone(&self.0),
            }))
        }

        fn sync_dir(&self, dir: &Path) -> io::Result<()> {
            self.0.dir_syncs.fetch_add(1, Ordering::Relaxed);
            File::open(dir)?.sync_all()
        }

        fn remove(&self, path: &Path) -> io::Result<()> {
            let len = std::fs::metadata(path)?.len();
            std::fs::remove_file(path)?;
            if self.0.give_back {
                self.0.room.fetch_add(len, Ordering::Relaxed);
            }
            Ok(())
        }
    }
}
