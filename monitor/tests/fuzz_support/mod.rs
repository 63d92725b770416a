//! Inputs for the recording fuzz tests (`fuzz_recordings.rs`): edits of a
//! valid text file (CSV or JSON) and of a valid MCAP file, a per-test
//! scratch folder (the fixed-seed runner is `safeswarm_fuzzing::fuzz`).

pub mod mcap_edit;
pub mod text_edit;

use std::path::{Path, PathBuf};

use proptest::prelude::*;

/// Inputs per test unless `PROPTEST_CASES` says otherwise (2 000: the four
/// fuzz tests take a few seconds in release on 2 cores).
pub const CASES: u32 = 2_000;

/// A folder of the fuzz tests, unique to this process and test, removed
/// when dropped (also when the test fails).
pub struct Scratch(pub PathBuf);

impl Scratch {
    /// Creates `<tmp>/safeswarm-fuzz-rec-<pid>-<name>`, empty.
    pub fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("safeswarm-fuzz-rec-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("a scratch folder");
        Scratch(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A file of the test fixtures (`monitor/tests/fixtures/...`).
pub fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(rel)
}

/// Random bytes, up to 1 KiB.
pub fn random_bytes() -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(any::<u8>(), 0..1024)
}
