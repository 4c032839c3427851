//! The library's layering, read from its source: each top-level module uses only the modules
//! below it (model and optim at the bottom, then gait, report and msgs, then app, then the I/O
//! shells), and the pure core names no ROS, DDS or bag crate. The order is the one `src/lib.rs`
//! documents; a `use` that breaks it fails here with the file and the line.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Each top-level module of the library and its layer: a module may use modules of lower layers
/// only (and itself).
const LAYERS: [(&str, u32); 10] = [
    ("model", 0),
    ("optim", 0),
    ("exec", 0),
    ("gait", 1),
    ("report", 2),
    ("msgs", 2),
    ("app", 3),
    ("bag", 4),
    ("node", 5),
    ("lib", 6),
];

/// Modules that must build without the ROS and bag crates.
const CORE: [&str; 5] = ["model", "optim", "gait", "report", "app"];

/// Crates only the node and the bags may name.
const SHELL_CRATES: [&str; 5] = ["ros2_client", "rustdds", "mcap", "rusqlite", "signal_hook"];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("readable src directory") {
        let path = entry.expect("directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level module a library file belongs to (`None` for the binary's files).
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?.to_string();
    match first.as_str() {
        "main.rs" | "cli" => None,
        f => Some(f.trim_end_matches(".rs").to_string()),
    }
}

/// The crate modules a line names as `crate::<module>`, and whether it names `crate::{`.
fn crate_refs(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = line;
    while let Some(i) = rest.find("crate::") {
        let after = &rest[i + "crate::".len()..];
        let name: String = after
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        if after.starts_with('{') {
            out.push("{".to_string());
        } else if !name.is_empty() {
            out.push(name);
        }
        rest = after;
    }
    out
}

fn code_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines().enumerate().filter(|(_, l)| {
        let t = l.trim_start();
        !(t.starts_with("//") || t.starts_with("*"))
    })
}

#[test]
fn no_module_uses_one_above_it_and_the_core_names_no_ros_crate() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let layer: BTreeMap<&str, u32> = LAYERS.into_iter().collect();
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut broken = Vec::new();
    let mut seen = 0;
    for file in &files {
        let Some(module) = module_of(&src, file) else {
            continue;
        };
        let own = *layer
            .get(module.as_str())
            .unwrap_or_else(|| panic!("{}: module {module} has no layer", file.display()));
        let text = std::fs::read_to_string(file).expect("readable source");
        for (n, line) in code_lines(&text) {
            for used in crate_refs(line) {
                seen += 1;
                if used == "{" {
                    broken.push(format!(
                        "{}:{}: `crate::{{` hides which modules it uses",
                        file.display(),
                        n + 1
                    ));
                    continue;
                }
                let Some(&theirs) = layer.get(used.as_str()) else {
                    continue;
                };
                if used != module && theirs >= own {
                    broken.push(format!(
                        "{}:{}: {module} (layer {own}) uses {used} (layer {theirs})",
                        file.display(),
                        n + 1
                    ));
                }
            }
            if CORE.contains(&module.as_str()) {
                for c in SHELL_CRATES {
                    if line.contains(&format!("{c}::")) {
                        broken.push(format!(
                            "{}:{}: the core module {module} names {c}",
                            file.display(),
                            n + 1
                        ));
                    }
                }
            }
        }
    }
    assert!(
        seen > 50,
        "only {seen} crate references found: is the scan broken?"
    );
    assert!(broken.is_empty(), "layering broken:\n{}", broken.join("\n"));
}

#[test]
fn the_scan_sees_references() {
    assert_eq!(
        crate_refs("use crate::gait::{GaitPlan}; let x = crate::model::GRAVITY;"),
        vec!["gait".to_string(), "model".to_string()]
    );
    assert_eq!(crate_refs("use crate::{a, b};"), vec!["{".to_string()]);
    assert!(crate_refs("let y = 2;").is_empty());
}
