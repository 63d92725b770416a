//! The bounded, deterministic fuzzing of the readers (scenario/tests/fuzz.rs,
//! monitor/tests/fuzz_recordings.rs, bridge/tests/fuzz_wire.rs,
//! wire/tests/fuzz_messages.rs): one fixed-seed runner ([`fuzz`]) and
//! edits of valid text files ([`text`]). Fixed seeds, so that CI sees the
//! same inputs every run; `PROPTEST_CASES=N` changes how many each test tries.
#![forbid(unsafe_code)]

pub mod text;

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use proptest::strategy::Strategy;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

/// Runs `test` over `cases` inputs from `strategy` (or `PROPTEST_CASES`)
/// with a fixed seed, says how many it tried, how long it took and how
/// `test` classed them, and panics with the first failing input (shrunk).
///
/// # Panics
/// When `test` fails an input.
pub fn fuzz<S: Strategy>(
    name: &str,
    cases: u32,
    strategy: S,
    test: impl Fn(S::Value) -> Result<&'static str, TestCaseError>,
) where
    S::Value: std::fmt::Debug,
{
    let cases = std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(cases);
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

/// Every input that ever crashed a reader, kept in the crate's
/// `tests/fixtures/fuzz/crashes/` (`manifest_dir`: its `CARGO_MANIFEST_DIR`),
/// with its path; the folder's README is not one.
///
/// # Panics
/// The folder or a file cannot be read.
#[must_use]
pub fn crash_fixtures(manifest_dir: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = Path::new(manifest_dir).join("tests/fixtures/fuzz/crashes");
    let mut out = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("the crash fixtures folder") {
        let path = entry.expect("a directory entry").path();
        if path.file_name().is_some_and(|f| f == "README.md") {
            continue;
        }
        let b = std::fs::read(&path).expect("a fixture");
        out.push((path, b));
    }
    eprintln!("{} crash fixtures in {}", out.len(), dir.display());
    out
}
