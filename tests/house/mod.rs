//! The scanner behind tests/house_rules.rs: the workspace's packages, their
//! crate roots and lints, and the functions over a length.

mod code;

use std::fs;
use std::path::{Path, PathBuf};

pub use code::blank;

/// Directories never scanned for functions: build output, test code, data.
const SKIPPED_DIRS: &[&str] = &["target", "tests", ".git", "fixtures", "node_modules"];

/// One package of the workspace (or of python/'s own workspace).
pub struct Package {
    /// Its directory.
    pub dir: PathBuf,
    /// Its Cargo.toml.
    manifest: toml::Table,
    /// The Cargo.toml of the workspace it belongs to.
    workspace: toml::Table,
}

fn read_toml(path: &Path) -> toml::Table {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.parse().unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn strings(v: Option<&toml::Value>) -> Vec<String> {
    let list = v.and_then(toml::Value::as_array).map(Vec::as_slice).unwrap_or_default();
    list.iter().filter_map(|s| s.as_str().map(str::to_owned)).collect()
}

/// The root package, the workspace's members and its excluded packages
/// (python/, a workspace of its own).
pub fn packages(root: &Path) -> Vec<Package> {
    let top = read_toml(&root.join("Cargo.toml"));
    let ws = top.get("workspace");
    let mut dirs = vec![".".to_owned()];
    dirs.extend(strings(ws.and_then(|w| w.get("members"))));
    dirs.extend(strings(ws.and_then(|w| w.get("exclude"))));
    dirs.iter()
        .map(|d| {
            let dir = root.join(d);
            let manifest = read_toml(&dir.join("Cargo.toml"));
            let workspace = if d != "." && manifest.contains_key("workspace") { manifest.clone() } else { top.clone() };
            Package { dir, manifest, workspace }
        })
        .collect()
}

/// Every `.rs` file under `dir`, recursively, skipping `skip`ped names.
fn rust_files(dir: &Path, skip: &[&str]) -> Vec<PathBuf> {
    let Ok(entries) = fs::read_dir(dir) else { return Vec::new() };
    let mut out = Vec::new();
    for e in entries.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if p.is_dir() && !skip.contains(&name.as_str()) {
            out.extend(rust_files(&p, skip));
        } else if name.ends_with(".rs") {
            out.push(p);
        }
    }
    out.sort();
    out
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

impl Package {
    /// Whether any file of its `src/` uses `unsafe`.
    pub fn has_unsafe(&self) -> bool {
        rust_files(&self.dir.join("src"), &[]).iter().any(|f| code_has_unsafe(&read(f)))
    }

    /// Its crate roots: `src/lib.rs`, `src/main.rs`, `src/bin/*.rs`, `src/bin/*/main.rs`.
    pub fn roots(&self) -> Vec<PathBuf> {
        let src = self.dir.join("src");
        let mut v: Vec<PathBuf> = ["lib.rs", "main.rs"].iter().map(|f| src.join(f)).filter(|p| p.is_file()).collect();
        for e in fs::read_dir(src.join("bin")).into_iter().flatten().flatten() {
            let p = e.path();
            let main = p.join("main.rs");
            if p.extension().is_some_and(|x| x == "rs") {
                v.push(p);
            } else if main.is_file() {
                v.push(main);
            }
        }
        v.sort();
        v
    }

    /// Whether clippy's `undocumented_unsafe_blocks` is denied for it: by
    /// its workspace's lints (which it inherits) or at every crate root.
    pub fn denies_undocumented_unsafe(&self) -> bool {
        let inherits = self.manifest.get("lints").and_then(|l| l.get("workspace")).and_then(toml::Value::as_bool);
        let level = self.workspace.get("workspace").and_then(|w| w.get("lints")).and_then(|l| l.get("clippy"));
        let level = level.and_then(|c| c.get("undocumented_unsafe_blocks")).and_then(toml::Value::as_str);
        let by_workspace = inherits == Some(true) && matches!(level, Some("deny" | "forbid"));
        let at_roots = self.roots().iter().all(|r| {
            let b = blank(&read(r));
            b.contains("#![deny(clippy::undocumented_unsafe_blocks)]")
                || b.contains("#![forbid(clippy::undocumented_unsafe_blocks)]")
        });
        by_workspace || at_roots
    }
}

/// Whether Rust source `text` uses `unsafe` in code (not in a comment, a
/// string or an identifier such as `unsafe_run`).
pub fn code_has_unsafe(text: &str) -> bool {
    code::has_unsafe_keyword(&blank(text))
}

/// Whether the crate root at `path` forbids unsafe code.
pub fn forbids_unsafe(path: &Path) -> bool {
    blank(&read(path)).contains("#![forbid(unsafe_code)]")
}

/// A function over the length.
pub struct LongFn {
    /// Its file, relative to the scanned root.
    pub path: String,
    /// Its first line (1-based).
    pub line: usize,
    /// Its name.
    pub name: String,
    /// Its length [lines].
    pub lines: usize,
}

/// The functions over `max` lines under `root`, outside test code: not in
/// `tests/`, `*_tests.rs`, `tests.rs` or a `#[cfg(test)]` item.
pub fn long_functions(root: &Path, max: usize) -> Vec<LongFn> {
    let mut out = Vec::new();
    for f in rust_files(root, SKIPPED_DIRS) {
        let name = f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if name.ends_with("_tests.rs") || name == "tests.rs" {
            continue;
        }
        let rel = f.strip_prefix(root).unwrap_or(&f).display().to_string();
        out.extend(long_in_text(&rel, &read(&f), max));
    }
    out
}

/// The functions over `max` lines in the text of file `path`.
pub fn long_in_text(path: &str, text: &str, max: usize) -> Vec<LongFn> {
    let raw: Vec<&str> = text.lines().collect();
    let blanked = blank(text);
    let code: Vec<&str> = blanked.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < code.len() {
        if code[i].trim_start().starts_with("#[cfg(test)]") {
            i = item_end(&code, i + 1) + 1;
            continue;
        }
        if let Some(name) = fn_name(raw[i]) {
            let (end, has_body) = fn_end(&code, i);
            if has_body && end - i + 1 > max {
                out.push(LongFn { path: path.to_owned(), line: i + 1, name, lines: end - i + 1 });
            }
        }
        i += 1;
    }
    out
}

/// The last line of the item that starts at or after line `from`.
fn item_end(code: &[&str], from: usize) -> usize {
    let Some(open) = (from..code.len()).find(|&j| code[j].contains('{') || code[j].contains(';')) else {
        return code.len();
    };
    if !code[open].contains('{') {
        return open;
    }
    let mut depth = 0i64;
    for (j, l) in code.iter().enumerate().skip(open) {
        depth += braces(l);
        if depth <= 0 && l.contains('}') {
            return j;
        }
    }
    code.len()
}

/// `{` minus `}` on a line.
fn braces(l: &str) -> i64 {
    l.matches('{').count() as i64 - l.matches('}').count() as i64
}

/// The last line of the function whose header is line `i`, and whether it
/// has a body (a declaration ends at its `;`).
fn fn_end(code: &[&str], i: usize) -> (usize, bool) {
    let (mut depth, mut started) = (0i64, false);
    for (j, l) in code.iter().enumerate().skip(i) {
        if !started && l.contains(';') && !l.contains('{') {
            return (j, false);
        }
        depth += braces(l);
        started |= l.contains('{');
        if started && depth <= 0 {
            return (j, true);
        }
    }
    (code.len().saturating_sub(1), started)
}

/// The function a line declares: `[pub[(…)]] [const] [async] [unsafe]
/// [extern "C"] fn NAME`.
fn fn_name(line: &str) -> Option<String> {
    let mut s = line.trim_start();
    if let Some(rest) = s.strip_prefix("pub") {
        let rest = if rest.starts_with('(') { &rest[rest.find(')')? + 1..] } else { rest };
        s = rest.strip_prefix(char::is_whitespace)?.trim_start();
    }
    for word in ["const", "async", "unsafe", "extern \"C\""] {
        if let Some(rest) = s.strip_prefix(word).and_then(|r| r.strip_prefix(char::is_whitespace)) {
            s = rest.trim_start();
        }
    }
    let name = s.strip_prefix("fn")?.strip_prefix(char::is_whitespace)?.trim_start();
    let name: String = name.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
    (!name.is_empty()).then_some(name)
}
