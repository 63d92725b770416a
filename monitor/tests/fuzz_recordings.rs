//! Bounded fuzzing of the recording readers, through the entry point that
//! `monitor plot` and `monitor view` read a recording with
//! (`plot::read_recording`): the CSV with its sidecar `FILE.csv.meta.json`,
//! the sidecar alone, and the MCAP reader. Inputs are random bytes and
//! random edits of the small valid recordings in `tests/fixtures/fuzz/`
//! (written by `world run scenarios/swap.toml --in-process --duration 0.003
//! --record seed.csv`, and `seed.mcap`). No input may panic, and every error
//! must name the path it was given.
//!
//! Deterministic (a fixed seed) so that CI sees the same inputs every run;
//! `PROPTEST_CASES=N` changes how many inputs each test tries. Every input
//! that ever crashed a reader is kept in `tests/fixtures/fuzz/crashes/` and
//! replayed by [`replay_crashes`].

mod fuzz_support;

use std::path::{Path, PathBuf};

use fuzz_support::{CASES, Scratch, fixture, mcap_edit, random_bytes, text_edit};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use safeswarm_fuzzing::fuzz;
use safeswarm_monitor::plot::read_recording;

fn read(rel: &str) -> Vec<u8> {
    std::fs::read(fixture(rel)).expect("a fuzz fixture")
}

fn text(rel: &str) -> String {
    String::from_utf8(read(rel)).expect("a UTF-8 fixture")
}

fn write(path: &Path, bytes: &[u8]) {
    std::fs::write(path, bytes).expect("a scratch file");
}

/// Reads the recording at `path`: a success has frames, an error names
/// `path` (a sidecar's error names `<path>.meta.json`, which contains it).
fn check(path: &Path) -> Result<&'static str, TestCaseError> {
    match read_recording(path) {
        Ok(frames) => {
            prop_assert!(frames >= 1, "{}: accepted with no frames", path.display());
            Ok("accepted")
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.contains(&path.display().to_string()), "no path {} in: {msg}", path.display());
            Ok("refused")
        }
    }
}

/// Writes a CSV recording and its sidecar into `dir` and reads it.
fn check_csv(dir: &Path, csv: &[u8], meta: &[u8]) -> Result<&'static str, TestCaseError> {
    check(&write_csv(dir, csv, Some(meta)))
}

/// Writes `dir/rec.csv` and (unless `None`: it is there) its sidecar;
/// returns the CSV's path.
fn write_csv(dir: &Path, csv: &[u8], meta: Option<&[u8]>) -> PathBuf {
    let path = dir.join("rec.csv");
    write(&path, csv);
    if let Some(meta) = meta {
        write(&dir.join("rec.csv.meta.json"), meta);
    }
    path
}

/// Writes `dir/rec.mcap`; returns its path.
fn write_mcap(dir: &Path, bytes: &[u8]) -> PathBuf {
    let path = dir.join("rec.mcap");
    write(&path, bytes);
    path
}

/// Writes an MCAP recording into `dir` and reads it.
fn check_mcap(dir: &Path, bytes: &[u8]) -> Result<&'static str, TestCaseError> {
    check(&write_mcap(dir, bytes))
}

#[test]
fn the_seeds_are_valid_recordings() {
    let dir = Scratch::new("seeds");
    assert_eq!(
        read_recording(&write_csv(&dir.0, &read("fuzz/seed.csv"), Some(&read("fuzz/seed.csv.meta.json")))).ok(),
        Some(4)
    );
    assert_eq!(read_recording(&write_mcap(&dir.0, &read("fuzz/seed.mcap"))).ok(), Some(4));
    assert!(!mcap_edit::layout(&read("fuzz/seed.mcap")).crcs.is_empty(), "the seed MCAP has chunks");
}

#[test]
fn fuzz_csv_random_bytes() {
    let dir = Scratch::new("csv-bytes");
    write_csv(&dir.0, b"", Some(&read("fuzz/seed.csv.meta.json")));
    fuzz("CSV, random bytes", CASES, random_bytes(), |b| check(&write_csv(&dir.0, &b, None)));
}

#[test]
fn fuzz_csv_mutations() {
    let dir = Scratch::new("csv-edits");
    write_csv(&dir.0, b"", Some(&read("fuzz/seed.csv.meta.json")));
    fuzz("CSV, edits of a valid file", CASES, text_edit::edited(text("fuzz/seed.csv")), |t| {
        check(&write_csv(&dir.0, t.as_bytes(), None))
    });
}

#[test]
fn fuzz_sidecar() {
    let (dir, csv) = (Scratch::new("sidecar"), read("fuzz/seed.csv"));
    let inputs = prop_oneof![
        1 => random_bytes(),
        6 => text_edit::edited(text("fuzz/seed.csv.meta.json")).prop_map(String::into_bytes),
    ];
    fuzz("sidecar, random bytes and edits of a valid file", CASES, inputs, |m| check_csv(&dir.0, &csv, &m));
}

#[test]
fn fuzz_mcap_random_bytes() {
    let dir = Scratch::new("mcap-bytes");
    let magic = read("fuzz/seed.mcap")[..8].to_vec();
    // Half of them open with the magic, so that they reach the record parser.
    let inputs =
        (any::<bool>(), random_bytes()).prop_map(move |(m, b)| if m { [magic.as_slice(), &b].concat() } else { b });
    fuzz("MCAP, random bytes", CASES, inputs, |b| check_mcap(&dir.0, &b));
}

#[test]
fn fuzz_mcap_mutations() {
    let (dir, seed) = (Scratch::new("mcap-edits"), read("fuzz/seed.mcap"));
    let layout = mcap_edit::layout(&seed);
    fuzz("MCAP, edits of a valid file", CASES, mcap_edit::edited(seed, layout), |b| check_mcap(&dir.0, &b));
}

/// Every input that ever crashed a reader: read again, never a panic, and
/// every error names the file. A CSV is read with its sidecar beside it if
/// the folder has one, else with the seed's.
#[test]
fn replay_crashes() {
    let dir = Scratch::new("crashes");
    let folder = fixture("fuzz/crashes");
    let mut names: Vec<_> =
        std::fs::read_dir(&folder).expect("the crashes folder").flatten().map(|e| e.path()).collect();
    names.sort();
    for file in names {
        let bytes = std::fs::read(&file).expect("a crash fixture");
        let sidecar = std::fs::read(format!("{}.meta.json", file.display()));
        let result = match file.extension().and_then(|e| e.to_str()) {
            Some("mcap") => check_mcap(&dir.0, &bytes),
            Some("csv") => check_csv(&dir.0, &bytes, &sidecar.unwrap_or_else(|_| read("fuzz/seed.csv.meta.json"))),
            _ => continue,
        };
        eprintln!("replay {}: {result:?}", file.display());
        assert!(result.is_ok(), "{}: {result:?}", file.display());
    }
}
