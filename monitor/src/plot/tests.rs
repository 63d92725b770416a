//! Tests on small synthetic recordings.

use std::fmt::Write as _;
use std::path::PathBuf;

use super::{PlotError, PlotOptions, meta_path, plot_recording};

/// A scratch directory removed on drop (kept if `SAFESWARM_PLOT_KEEP` is set).
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("safeswarm-plot-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::env::var_os("SAFESWARM_PLOT_KEEP").is_none() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// 3 agents on circles around one obstacle; `dim` 2 or 3; `flock` adds E(0) links.
fn synthetic(dim: usize, flock: bool) -> (String, String) {
    let (n, ticks, dt) = (3, 500, 0.01);
    let ax: &[&str] = if dim == 3 { &["x", "y", "z"] } else { &["x", "y"] };
    let cols = |p: &str| ax.iter().map(|a| format!("{p}{a}")).collect::<Vec<_>>().join(",");
    let mut csv = format!(
        "tick,t,agent,{},{},{},{},c,h0,B,delta_norm,min_d,ln_H,certificate_margin\n",
        cols("p"),
        cols("q"),
        cols("u"),
        cols("un")
    );
    let empty = ",".repeat(4 * dim + 5);
    for k in 0..ticks {
        let t = k as f64 * dt;
        let mut ln_h = 0.0;
        for a in 0..n {
            let (rad, w) = (1.0 + 0.5 * a as f64, 1.0 + 0.3 * a as f64);
            let ph = w * t + a as f64 * 2.1;
            let p = [rad * ph.cos(), 0.7 * rad * ph.sin(), 0.1 * a as f64];
            let q = [-rad * w * ph.sin(), 0.7 * rad * w * ph.cos(), 0.0];
            let u = [-w * w * p[0], -w * w * p[1], 0.0];
            let c = 4.0 - (p[0] * p[0] + p[1] * p[1]) - 2.0 * (p[0] * q[0] + p[1] * q[1]);
            ln_h += c.abs().ln();
            let v = |x: &[f64; 3]| x[..dim].iter().map(f64::to_string).collect::<Vec<_>>().join(",");
            let c_txt = if k == 250 && a == 1 { "NaN".to_string() } else { c.to_string() };
            let u_txt = if k == 300 && a == 0 { vec!["inf".to_string(); dim].join(",") } else { v(&u) };
            writeln!(csv, "{k},{t},{a},{},{},{u_txt},{},{c_txt},1,1,0,0.5,,", v(&p), v(&q), v(&u)).unwrap();
        }
        let margin = if k % 397 == 5 { 1e6 } else { 3.0 * (t * 2.0).sin() + 1.0 };
        let ln_txt = if k == 0 { String::new() } else { ln_h.to_string() };
        writeln!(csv, "{k},{t},-1{empty},{ln_txt},{margin}").unwrap();
    }
    let z = if dim == 3 { ",0.0" } else { "" };
    let (edges, obstacle) = if flock {
        ("[[0,1],[1,2],[2,0]]", format!("[[0.0,0.0,0.0{z}],[5.0,0.5,0.5{z}]]"))
    } else {
        ("[]", format!("[[0.0,0.2,-0.1{z}]]"))
    };
    let meta = format!(
        r#"{{"scenario":"test","dim":{dim},"n_agents":{n},"r":0.3,"r0":1.0,"R":2.0,"dt":{dt},
        "kappa":8.0,"edges":{edges},"obstacles":[{{"track":{obstacle}}}],
        "constraint_discs":[{{"agent":0,"center":[0,0],"radius":2.0}},{{"agent":1,"center":[0,0],"radius":2.0}}]}}"#
    );
    (csv, meta)
}

fn write(dir: &Scratch, csv: &str, meta: Option<&str>) -> PathBuf {
    let path = dir.0.join("run.csv");
    std::fs::write(&path, csv).unwrap();
    if let Some(m) = meta {
        std::fs::write(meta_path(&path), m).unwrap();
    }
    path
}

fn check_outputs(dim: usize, flock: bool) {
    let dir = Scratch::new(&format!("ok{dim}{flock}"));
    let (csv, meta) = synthetic(dim, flock);
    let path = write(&dir, &csv, Some(&meta));
    let out = dir.0.join("plots");
    let files = plot_recording(&path, &out, &PlotOptions::default()).unwrap();
    let names: Vec<_> = files.iter().map(|f| f.file_name().unwrap().to_str().unwrap()).collect();
    let figures = ["constraints", "distances", "trajectories", "control_norm", "certificate"];
    let expected: Vec<String> = figures.iter().flat_map(|f| [format!("{f}.png"), format!("{f}.svg")]).collect();
    assert_eq!(names, expected);
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        assert!(bytes.len() > 10_000, "{f:?} is only {} bytes", bytes.len());
        if f.extension().is_some_and(|e| e == "png") {
            assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{f:?} is not a PNG");
        } else {
            let text = String::from_utf8(bytes).expect("SVG is text");
            assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{f:?} is not an SVG");
            assert!(!text.contains("_{"), "{f:?}: subscript markup left in the text");
        }
    }
    let constraints = std::fs::read_to_string(out.join("constraints.svg")).unwrap();
    assert!(constraints.contains(">\nConstraint c\n</text>"), "the title's c and its subscript are separate runs");
    assert!(constraints.contains(">\ni\n</text>"), "the subscript i is its own, smaller text");
    let certificate = std::fs::read_to_string(out.join("certificate.svg")).unwrap();
    assert!(
        certificate.contains("Margin d(ln H)/dt + κN (κN = "),
        "κN's value is named apart from the margin's formula, not read as the margin"
    );
}

#[test]
fn writes_five_pngs_2d() {
    check_outputs(2, false);
}

#[test]
fn writes_five_pngs_3d_with_links() {
    check_outputs(3, true);
}

#[test]
fn custom_snapshot_times() {
    let dir = Scratch::new("snap");
    let (csv, meta) = synthetic(2, false);
    let path = write(&dir, &csv, Some(&meta));
    let opts = PlotOptions { snapshot_times: Some(vec![0.0, 1.0, 2.5, 4.0]), r_circles: true };
    assert_eq!(plot_recording(&path, &dir.0, &opts).unwrap().len(), 10);
}

#[test]
fn snapshot_times_outside_the_recording_are_refused() {
    let dir = Scratch::new("snapbad");
    let (csv, meta) = synthetic(2, false);
    let path = write(&dir, &csv, Some(&meta));
    for bad in [99.0, -1.0, f64::NAN, f64::INFINITY] {
        let opts = PlotOptions { snapshot_times: Some(vec![0.0, bad]), r_circles: false };
        let e = plot_recording(&path, &dir.0.join("out"), &opts).unwrap_err();
        assert!(matches!(e, PlotError::Time { .. }), "{bad}: {e}");
        let msg = e.to_string();
        assert!(msg.starts_with("--times: ") && msg.contains("run.csv") && msg.contains("covers"), "{msg}");
        assert!(!dir.0.join("out").exists(), "{bad}: figures written for a refused time");
    }
}

#[test]
fn missing_column_is_named() {
    let dir = Scratch::new("col");
    let (csv, meta) = synthetic(2, false);
    let csv = csv.replacen(",c,", ",cc,", 1);
    let path = write(&dir, &csv, Some(&meta));
    match plot_recording(&path, &dir.0, &PlotOptions::default()) {
        Err(PlotError::Csv { line: 1, message, .. }) => assert!(message.contains("`c`"), "{message}"),
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn missing_meta_names_path() {
    let dir = Scratch::new("meta");
    let (csv, _) = synthetic(2, false);
    let path = write(&dir, &csv, None);
    let err = plot_recording(&path, &dir.0, &PlotOptions::default()).unwrap_err();
    assert!(matches!(err, PlotError::NoMeta { .. }), "{err:?}");
    assert!(err.to_string().contains("run.csv: no sidecar") && err.to_string().contains("run.csv.meta.json"), "{err}");
}

#[test]
fn a_missing_csv_is_named_not_its_sidecar() {
    let dir = Scratch::new("nocsv");
    let err = plot_recording(&dir.0.join("nope.csv"), &dir.0, &PlotOptions::default()).unwrap_err();
    assert!(matches!(&err, PlotError::Io { path, .. } if path.ends_with("nope.csv")), "{err:?}");
    assert!(!err.to_string().contains("meta.json"), "{err}");
}

#[test]
fn bad_meta_is_reported() {
    let dir = Scratch::new("badmeta");
    let (csv, meta) = synthetic(2, false);
    let path = write(&dir, &csv, Some(&meta.replace("\"dim\":2", "\"dim\":3")));
    let err = plot_recording(&path, &dir.0, &PlotOptions::default()).unwrap_err();
    assert!(matches!(err, PlotError::Meta { .. }), "{err:?}");
}

#[test]
fn bad_number_reports_line() {
    let dir = Scratch::new("num");
    let (csv, meta) = synthetic(2, false);
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let mut fields: Vec<String> = lines[6].split(',').map(String::from).collect();
    fields[3] = "1.2.3".into();
    lines[6] = fields.join(",");
    let path = write(&dir, &lines.join("\n"), Some(&meta));
    match plot_recording(&path, &dir.0, &PlotOptions::default()) {
        Err(e @ PlotError::Csv { line: 7, .. }) => assert!(e.to_string().contains("px"), "{e}"),
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn header_only_is_empty() {
    let dir = Scratch::new("empty");
    let (csv, meta) = synthetic(2, false);
    let header = csv.lines().next().unwrap().to_string();
    let path = write(&dir, &header, Some(&meta));
    let err = plot_recording(&path, &dir.0, &PlotOptions::default()).unwrap_err();
    assert!(matches!(err, PlotError::Empty { .. }), "{err:?}");
}
