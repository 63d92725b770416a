//! The MCAP recording's scene for the robotics tools: every
//! `foxglove.SceneUpdate` message on `/scene`, every
//! `foxglove.FrameTransforms` on `/tf` and every `foxglove.Log` on `/log`
//! of a swap recording, a flock recording (its links) and a run with
//! violations is valid under Foxglove's own JSON schemas (the npm package
//! `@foxglove/schemas`), checked by a real JSON-schema validator (the
//! Python `jsonschema`); the scenes draw u and û as arrows, in the frame
//! `world` that `/tf` roots.
//!
//! Needs `SAFESWARM_PYTHON` (a Python with `mcap` and `jsonschema`) and
//! `SAFESWARM_FOXGLOVE_SCHEMAS` (the `package/` folder of `npm pack
//! @foxglove/schemas`, unpacked) and `node`; without them it says so and
//! passes, or fails under `SAFESWARM_CI=1` (`.ci/run` provides them;
//! docs/runtime.md §17).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{Scratch, scenario, world};
use serde_json::{Value, json};

/// The tools, or why they are missing.
fn tools() -> Result<(PathBuf, PathBuf), String> {
    let py = std::env::var_os("SAFESWARM_PYTHON").ok_or("SAFESWARM_PYTHON is not set")?;
    let ok = Command::new(&py).args(["-c", "import mcap.reader, jsonschema"]).status().is_ok_and(|s| s.success());
    if !ok {
        return Err(format!("{} cannot import mcap and jsonschema", py.to_string_lossy()));
    }
    let pkg = std::env::var_os("SAFESWARM_FOXGLOVE_SCHEMAS").ok_or("SAFESWARM_FOXGLOVE_SCHEMAS is not set")?;
    Ok((py.into(), pkg.into()))
}

/// Foxglove's SceneUpdate, FrameTransforms and Log schemas, as JSON files in `dir`.
fn schemas(pkg: &Path, dir: &Path) {
    let script = "const s = require(process.argv[1]); const fs = require('fs'); \
                  for (const k of ['SceneUpdate', 'FrameTransforms', 'Log']) fs.writeFileSync(process.argv[2] + '/' + k + '.json', JSON.stringify(s[k]));";
    let o = Command::new("node")
        .args(["-e", script])
        .arg(pkg.join("dist/jsonschema/index.js"))
        .arg(dir)
        .output()
        .expect("node runs");
    assert!(o.status.success(), "node reads @foxglove/schemas: {}", String::from_utf8_lossy(&o.stderr));
}

fn validate(py: &Path, mcap: &Path, dir: &Path) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/web/validate_scene.py");
    let o = Command::new(py).arg(script).arg(mcap).arg(dir).output().expect("python runs");
    assert!(o.status.success(), "the validator: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("the validator's JSON")
}

/// Records `name` in process with `extra` flags into `file`, expecting exit `code`.
fn record(file: &Path, name: &str, extra: &[&str], code: i32) {
    let o = world()
        .arg("run")
        .arg(scenario(name))
        .arg("--in-process")
        .args(extra)
        .arg("--record")
        .arg(file)
        .arg("--summary")
        .arg(file.with_extension("json"))
        .output()
        .expect("world runs");
    assert_eq!(o.status.code(), Some(code), "{name}: {}", String::from_utf8_lossy(&o.stderr));
}

/// The swap's 1 s: every message valid, a scene and a transform every 50 ms,
/// `/tf` rooting `world` with one frame per agent, u and û as arrows.
fn check_swap(got: &Value) {
    assert_eq!(got["errors"], json!([]), "every message valid: {got}");
    assert_eq!(got["counts"]["/scene"], 21, "a scene every 50 ms of 1 s, t = 0 included: {got}");
    assert_eq!(got["counts"]["/tf"], 21, "a transform message with every scene: {got}");
    assert_eq!(got["schemas"]["/scene"], "foxglove.SceneUpdate");
    assert_eq!(got["schemas"]["/tf"], "foxglove.FrameTransforms");
    let frames: Vec<Value> = (0..8).map(|i| json!(["world", format!("agent_{i}")])).collect();
    assert_eq!(got["tf_children"], json!(frames), "world → agent_i for the 8 agents: {got}");
    assert_eq!(got["frame_ids"], json!(["world"]), "every entity drawn in world: {got}");
    // 8 agents' u and û in 21 scenes, but an agent at rest (u = 0) has no arrow.
    let arrows = got["arrows"].as_u64().unwrap_or(0);
    assert!(arrows > 8 && arrows <= 2 * 8 * 21, "u and û as arrows: {got}");
    assert_eq!(got["arrow_mismatches"], json!([]), "each arrow an agent's u or û, from its p: {got}");
}

#[test]
fn every_scene_tf_and_log_message_is_valid_under_foxgloves_schemas() {
    let (py, pkg) = match tools() {
        Ok(t) => t,
        Err(why) => {
            let line = format!("scene test: skipped: {why}");
            assert!(std::env::var_os("SAFESWARM_CI").is_none(), "{line} (SAFESWARM_CI=1: tools must be present)");
            return eprintln!("{line}");
        }
    };
    let dir = Scratch::new("scene");
    schemas(&pkg, &dir.0);
    let (swap, flock, unsafe_run) = (dir.path("swap.mcap"), dir.path("flock.mcap"), dir.path("unsafe.mcap"));
    record(&swap, "swap.toml", &["--duration", "1"], 0);
    record(&flock, "flock.toml", &["--duration", "0.2"], 0);
    record(&unsafe_run, "two-agents.toml", &["--no-safety"], 3);
    let got = validate(&py, &swap, &dir.0);
    println!("swap: {got}");
    check_swap(&got);
    assert_eq!(got["link_points"], 0, "the swap has no links: {got}");
    let got = validate(&py, &flock, &dir.0);
    println!("flock: {got}");
    assert_eq!(got["errors"], json!([]), "every message valid: {got}");
    assert_eq!(got["link_points"], 16, "E(0)'s 8 links as a line list of 16 points: {got}");
    assert_eq!(got["arrow_mismatches"], json!([]), "each arrow an agent's u or û, from its p: {got}");
    let got = validate(&py, &unsafe_run, &dir.0);
    println!("two agents without safety: {got}");
    assert_eq!(got["errors"], json!([]), "every message valid: {got}");
    assert!(got["counts"]["/log"].as_u64().is_some_and(|n| n > 0), "a log line per violation: {got}");
    assert_eq!(got["schemas"]["/log"], "foxglove.Log");
}
