//! Inputs for the recording fuzz tests (`fuzz_recordings.rs`): edits of a
//! valid text file (CSV or JSON) and of a valid MCAP file, a per-test
//! scratch folder, and the fixed-seed runner.

pub mod mcap_edit;
pub mod text_edit;

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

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

/// Runs `test` over the cases from `strategy` with a fixed seed and says
/// how many it tried, how long it took, and how `test` classed them.
pub fn fuzz<S: Strategy>(name: &str, strategy: S, test: impl Fn(S::Value) -> Result<&'static str, TestCaseError>)
where
    S::Value: std::fmt::Debug,
{
    let cases = std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(CASES);
    let config = Config { cases, failure_persistence: None, ..Config::default() };
    let mut runner = TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    let tally = RefCell::new(BTreeMap::<&str, u64>::new());
    let start = Instant::now();
    let result = runner.run(&strategy, |v| {
        *tally.borrow_mut().entry(test(v)?).or_default() += 1;
        Ok(())
    });
    let tally = tally.into_inner();
    eprintln!("fuzz {name}: {} inputs in {:.2?}: {tally:?}", tally.values().sum::<u64>(), start.elapsed());
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
}
