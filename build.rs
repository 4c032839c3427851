//! The code's fingerprint, `RE_GAIT_CODE` at compile time: FNV-1a (64 bits) over every file
//! under `src/` (path and bytes, in sorted order), `Cargo.lock` and the compiler's version line.
//! Two builds with the same fingerprint compute the same walks bit for bit, so the gait cache
//! may reuse the walk checks recorded with a gait (`src/app/gait_cache.rs`).

use std::path::{Path, PathBuf};

fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            files_under(&path, out);
        } else {
            out.push(path);
        }
    }
}

fn feed(h: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *h ^= u64::from(b);
        *h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
}

fn main() {
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=Cargo.lock");
    let mut files = Vec::new();
    files_under(Path::new("src"), &mut files);
    files.push(PathBuf::from("Cargo.lock"));
    files.sort();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for f in &files {
        feed(&mut h, f.to_string_lossy().as_bytes());
        feed(&mut h, &std::fs::read(f).unwrap_or_default());
    }
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    if let Ok(out) = std::process::Command::new(rustc).arg("-vV").output() {
        feed(&mut h, &out.stdout);
    }
    println!("cargo:rustc-env=RE_GAIT_CODE={h:016x}");
}
