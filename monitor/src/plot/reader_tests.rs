//! Table tests of the readers' bounds (docs/runtime.md §12, "Reading a
//! recording"): each hostile sidecar or CSV is refused naming the field.

use std::fmt::Write as _;
use std::path::Path;

use super::meta::Meta;
use super::recording::Recording;

/// A valid sidecar of `n` agents with `edit` applied to its JSON.
fn meta_with(edit: impl Fn(&mut serde_json::Value)) -> Result<Meta, String> {
    let mut v = serde_json::json!({
        "scenario": "t", "dim": 2, "n_agents": 2, "r": 0.3, "R": 2.0,
        "edges": [[0, 1]],
        "obstacles": [{"track": [[0.0, 1.0, 1.0]]}],
        "constraint_discs": [{"agent": 0, "center": [0.0, 0.0], "radius": 2.0}],
        "targets": [[1.0, 0.0], null],
    });
    edit(&mut v);
    Meta::parse(&v.to_string(), Path::new("x.csv.meta.json")).map_err(|e| e.to_string())
}

#[test]
fn a_sidecar_beyond_the_bounds_is_refused_naming_the_field() {
    use serde_json::json;
    type Edit = fn(&mut serde_json::Value);
    let cases: [(&str, Edit, &str); 12] = [
        (
            "2^61 agents",
            |v| v["n_agents"] = json!(1u64 << 61),
            "n_agents 2305843009213693952 exceeds the capacity 1000000",
        ),
        ("10⁷ agents", |v| v["n_agents"] = json!(10_000_000), "n_agents 10000000 exceeds the capacity 1000000"),
        ("no agents", |v| v["n_agents"] = json!(0), "n_agents must be positive"),
        ("r 1e308", |v| v["r"] = json!(1e308), "r must be finite, > 0 and at most 1e6 m (got 1e308)"),
        ("R 1e308", |v| v["R"] = json!(1e308), "R must be finite, > 0 and at most 1e6 m (got 1e308)"),
        ("r 0", |v| v["r"] = json!(0.0), "r must be"),
        ("R negative", |v| v["R"] = json!(-2.0), "R must be"),
        ("a far obstacle", |v| v["obstacles"][0]["track"][0][1] = json!(1e308), "obstacle 0: position"),
        ("a far disc", |v| v["constraint_discs"][0]["center"][0] = json!(2e6), "constraint disc: center"),
        ("a huge disc", |v| v["constraint_discs"][0]["radius"] = json!(1e308), "constraint disc: radius must be"),
        ("a far target", |v| v["targets"][0][1] = json!(-1e308), "target"),
        ("65 obstacles", |v| v["obstacles"] = json!(vec![json!({"track": [[0.0, 1.0, 1.0]]}); 65]), "65 obstacles"),
    ];
    assert!(meta_with(|_| {}).is_ok(), "the untouched sidecar is valid");
    for (what, edit, want) in cases {
        match meta_with(edit) {
            Err(e) => assert!(e.starts_with("x.csv.meta.json: ") && e.contains(want), "{what}: {e}"),
            Ok(_) => panic!("{what}: accepted"),
        }
    }
}

/// A CSV of `ticks` ticks of `rows` agents each, `line` editing each agent row's fields.
fn csv(ticks: usize, rows: usize, line: impl Fn(&mut Vec<String>)) -> String {
    let mut s =
        String::from("tick,t,agent,px,py,qx,qy,ux,uy,unx,uny,c,h0,B,delta_norm,min_d,ln_H,certificate_margin\n");
    for k in 0..ticks {
        for a in 0..rows {
            let mut f: Vec<String> = format!("{k},{},{a},1,2,0,0,0,0,0,0,1,1,1,0,inf,,", k as f64 * 0.01)
                .split(',')
                .map(str::to_owned)
                .collect();
            line(&mut f);
            writeln!(s, "{}", f.join(",")).unwrap();
        }
        writeln!(s, "{k},{},-1{},0,1", k as f64 * 0.01, ",".repeat(13)).unwrap();
    }
    s
}

/// Reads `text` as a CSV of `n` agents.
fn load(name: &str, text: &str, n: usize) -> Result<Recording, String> {
    let path = std::env::temp_dir().join(format!("safeswarm-bounds-{name}-{}.csv", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let rec = Recording::load(&path, n, Path::new("x.csv.meta.json")).map_err(|e| e.to_string());
    let _ = std::fs::remove_file(&path);
    rec
}

#[test]
fn a_csv_beyond_the_bounds_is_refused_naming_the_line_and_column() {
    type Edit = fn(&mut Vec<String>);
    let cases: [(&str, usize, Edit, &str); 7] = [
        ("a far position", 2, |f| f[3] = "1e308".into(), ":2: column 4 (`px`): 1e308 is beyond the plot bound ±1e6 m"),
        ("an infinite position", 2, |f| f[4] = "-inf".into(), ":2: column 5 (`py`): -inf is beyond"),
        ("a far time", 2, |f| f[1] = "1e308".into(), ":2: column 2 (`t`): 1e308 is beyond the plot bound ±1e15 s"),
        ("a huge c", 2, |f| f[11] = "-1e308".into(), ":2: column 12 (`c`): -1e308 is beyond the plot bound ±1e100"),
        ("a huge u", 2, |f| f[7] = "1e200".into(), ":2: column 8 (`ux`)"),
        // 1000 agents said, 2 rows a tick: refused when the second tick begins.
        ("too few rows", 1000, |_| {}, ":5: n_agents 1000 is more than the file's rows can hold: tick 2"),
        // Every agent row a tick of its own (ticks 0, 1, 10, 11, 20, …).
        (
            "a tick per row",
            4,
            |f| f[0] = format!("{}{}", f[0], f[2]),
            "n_agents 4 is more than the file's rows can hold",
        ),
    ];
    let good = load("good", &csv(3, 2, |_| {}), 2);
    assert!(good.is_ok(), "the untouched CSV is valid: {:?}", good.err());
    for (what, n, edit, want) in cases {
        match load("bad", &csv(3, 2, edit), n) {
            Err(e) => assert!(e.contains(want), "{what}: {e}"),
            Ok(_) => panic!("{what}: accepted"),
        }
    }
    // Missing and undefined values still pass: empty, NaN, ±∞ figures.
    let holes = csv(3, 2, |f| (f[3], f[11], f[13]) = (String::new(), "NaN".into(), "-inf".into()));
    assert!(load("holes", &holes, 2).is_ok());
    // Fewer agent rows in all than agents: named at the end, in the sidecar.
    let e = load("short", &csv(1, 2, |_| {}), 3).map(|_| ()).unwrap_err();
    assert!(e.contains("x.csv.meta.json: n_agents 3 is more than the file's 2 agent rows"), "{e}");
}

#[test]
fn an_mcap_message_beyond_the_bounds_is_refused_naming_the_field() {
    use super::recording::Frames;
    use super::recording_mcap::{agent_message, tick_message};
    let meta = meta_with(|_| {}).expect("a valid sidecar");
    let agent = |p: &str, t: &str, c: &str| {
        format!(
            r#"{{"tick":0,"t":{t},"agent":0,"p":{p},"q":[0,0],"u":[0,0],"c":{c},"h0":1,"B":1,"delta_norm":0,"min_d":null}}"#
        )
    };
    let cases: [(String, &str); 4] = [
        (agent("[1e308,0]", "0", "1"), "p [1e308, 0.0] is beyond ±1e6 m"),
        (agent("[0,0]", "1e308", "1"), "t 1e308 is beyond ±1e15 s"),
        (agent("[0,0]", "0", "-1e308"), "a figure (u, c, h0, B, delta_norm, min_d) is beyond ±1e100"),
        (agent("[0,0]", "0", "1").replace(r#""agent":0"#, r#""agent":2"#), "agent id 2 outside 0..2"),
    ];
    assert!(agent_message(&mut Frames::new(2), &meta, agent("[0,0]", "0", "1").as_bytes()).is_ok());
    for (json, want) in cases {
        let e = agent_message(&mut Frames::new(2), &meta, json.as_bytes()).unwrap_err();
        assert!(e.contains(want), "{json}: {e}");
    }
    let tick = |t: &str, m: &str| format!(r#"{{"tick":0,"t":{t},"ln_H":0,"certificate_margin":{m}}}"#);
    assert!(tick_message(&mut Frames::new(2), tick("0", "1").as_bytes()).is_ok());
    let e = tick_message(&mut Frames::new(2), tick("0", "1e308").as_bytes()).unwrap_err();
    assert!(e.contains("certificate_margin is beyond ±1e100"), "{e}");
    let e = tick_message(&mut Frames::new(2), tick("-1e308", "1").as_bytes()).unwrap_err();
    assert!(e.contains("t -1e308 is beyond"), "{e}");
    // A certificate message per tick and no agent rows: the second tick is refused.
    let mut frames = Frames::new(2);
    tick_message(&mut frames, tick("0", "1").as_bytes()).expect("the first tick");
    let e = tick_message(&mut frames, tick("0.1", "1").replace(r#""tick":0"#, r#""tick":1"#).as_bytes()).unwrap_err();
    assert!(e.starts_with("n_agents 2 is more than the file's rows can hold: tick 2"), "{e}");
}
