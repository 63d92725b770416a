//! A whole campaign (docs/falsify.md): draw the cases, run every case in
//! every mode (and its liveness reference) on a pool of worker threads,
//! count, shrink the first unsafe runs of each mode and write them
//! ([`super::write`]).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use safeswarm_control::sampled::SafetyMode;
use safeswarm_scenario::Scenario;

use super::config::Config;
use super::draw::mix;
use super::judge::Verdict;
use super::report::{CaseLine, Counterexample, Counts, Report};
use super::run::{Setting, run};
use super::scene::Scene;
use super::shrink::{Shrunk, shrink};
use super::spec::{Adversary, Kind};
use super::write::write_all;
use super::{FalsifyError, generate};
use crate::parallel::ThreadsError;

/// Unsafe runs shrunk per mode, the first in case order (10).
pub const SHRUNK_PER_MODE: usize = 10;
/// An adversary's magnitude [m/s²] is log-uniform in [0.5, 50], to two
/// significant digits.
pub const MAGNITUDE: (f64, f64) = (0.5, 50.0);

/// One case: a scene, its scenario, an adversary, a delay and a longest
/// silence.
pub(super) struct Case {
    /// The scene drawn.
    pub(super) scene: Scene,
    /// Its checked scenario.
    pub(super) scenario: Scenario,
    /// The adversary.
    pub(super) adversary: Adversary,
    /// The delay [ms].
    pub(super) delay_ms: f64,
    /// The longest silence [ms].
    pub(super) silence_ms: f64,
}

impl Case {
    /// The case in `mode`, filtered.
    pub(super) fn setting(&self, mode: SafetyMode) -> Setting {
        let (adversary, delay_ms, silence_ms) = (self.adversary, self.delay_ms, self.silence_ms);
        Setting { mode, safety: true, adversary, delay_ms, silence_ms }
    }
}

/// Case k of the campaign: its delay the (k mod L)-th of the L delays, its
/// longest silence the (⌊k / L⌋ mod M)-th of the M silences (so every pair
/// comes equally often).
fn case(config: &Config, k: usize) -> Result<Case, FalsifyError> {
    let delays = config.delays_ms.len();
    let scene = generate::scene(config.seed, k, config.duration);
    let scenario = scene
        .resolve(Path::new(&format!("{}.toml", scene.name)))
        .map_err(|source| FalsifyError::Generator { case: k, source })?;
    Ok(Case {
        scene,
        scenario,
        adversary: adversary(config.seed, k),
        delay_ms: config.delays_ms[k % delays],
        silence_ms: config.silences_ms[(k / delays) % config.silences_ms.len()],
    })
}

/// The adversary of case k: a kind uniform over [`Kind::ALL`], a
/// [`MAGNITUDE`], a seed below 10⁶, the default hold.
fn adversary(seed: u64, k: usize) -> Adversary {
    let mut rng = ChaCha8Rng::seed_from_u64(mix(&[seed, k as u64, 0x6164766572]));
    let kind = Kind::ALL[rng.random_range(0..Kind::ALL.len())];
    let (lo, hi) = (MAGNITUDE.0.ln(), MAGNITUDE.1.ln());
    let x: f64 = rng.random_range(lo..=hi).exp();
    let per = 10f64.powi(1 - x.log10().floor() as i32);
    let mut a = Adversary::new(kind, rng.random_range(0..1_000_000));
    a.mag = ((x * per).round() / per).clamp(MAGNITUDE.0, MAGNITUDE.1);
    a
}

/// One run of the campaign: case `case` in mode `mode` (an index into
/// the modes), or its liveness reference (`None`).
#[derive(Debug, Clone, Copy)]
struct Job {
    case: usize,
    mode: Option<usize>,
}

/// Every case's verdict per mode, and its reference when it has one.
struct Verdicts {
    modes: Vec<Vec<Verdict>>,
    reference: Vec<Option<Verdict>>,
}

/// Runs the campaign.
///
/// # Errors
/// The pool cannot be started, the generator failed, a run failed, or a
/// counterexample cannot be written.
pub fn falsify(config: &Config) -> Result<Report, FalsifyError> {
    let start = Instant::now();
    let cases = (0..config.runs).map(|k| case(config, k)).collect::<Result<Vec<_>, _>>()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(config.threads)
        .thread_name(|k| format!("falsify-{k}"))
        .build()
        .map_err(|source| FalsifyError::Threads(ThreadsError::Pool { threads: config.threads, source }))?;
    let verdicts = pool.install(|| run_all(config, &cases))?;
    let shrunk = pool.install(|| shrink_first(config, &cases, &verdicts))?;
    let counterexamples = write_all(config, &cases, &shrunk)?;
    let not_shrunk = unsafe_total(&verdicts) - shrunk.len();
    Ok(report(config, &cases, &verdicts, counterexamples, not_shrunk, start.elapsed().as_secs_f64()))
}

/// Every job on the pool, in order.
fn run_all(config: &Config, cases: &[Case]) -> Result<Verdicts, FalsifyError> {
    let mut jobs = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        jobs.extend((0..config.modes.len()).map(|m| Job { case: k, mode: Some(m) }));
        if c.adversary.kind.judges_liveness() {
            jobs.push(Job { case: k, mode: None });
        }
    }
    let bar = progress(config.progress, jobs.len() as u64, "runs");
    let results: Vec<Verdict> = jobs
        .par_iter()
        .map(|j| {
            let c = &cases[j.case];
            let setting = match j.mode {
                Some(m) => c.setting(config.modes[m]),
                None => Setting::reference(c.adversary.seed),
            };
            let v = run(&c.scenario, &setting);
            bar.inc(1);
            v
        })
        .collect::<Result<_, _>>()?;
    bar.finish_and_clear();
    let mut out = Verdicts { modes: vec![Vec::new(); config.modes.len()], reference: vec![None; cases.len()] };
    for (j, v) in jobs.iter().zip(results) {
        match j.mode {
            Some(m) => out.modes[m].push(v),
            None => out.reference[j.case] = Some(v),
        }
    }
    Ok(out)
}

/// A progress bar of `len` `what` on stderr, hidden unless `shown`.
fn progress(shown: bool, len: u64, what: &str) -> ProgressBar {
    let target = if shown { ProgressDrawTarget::stderr() } else { ProgressDrawTarget::hidden() };
    let bar = ProgressBar::with_draw_target(Some(len), target);
    let template = format!("{{bar:40}} {{pos}}/{{len}} {what}  {{elapsed}}  eta {{eta}}");
    bar.set_style(ProgressStyle::with_template(&template).unwrap_or_else(|_| ProgressStyle::default_bar()));
    bar
}

/// Unsafe runs over every mode.
fn unsafe_total(v: &Verdicts) -> usize {
    v.modes.iter().flatten().filter(|v| v.is_unsafe()).count()
}

/// A run to shrink: (mode index, case).
pub(super) type Target = (usize, usize);

/// The first [`SHRUNK_PER_MODE`] unsafe runs of each mode, shrunk.
fn shrink_first(config: &Config, cases: &[Case], v: &Verdicts) -> Result<Vec<(Target, Shrunk)>, FalsifyError> {
    let targets: Vec<Target> = (0..config.modes.len())
        .flat_map(|m| {
            let unsafe_cases = (0..cases.len()).filter(move |&k| v.modes[m][k].is_unsafe());
            unsafe_cases.take(SHRUNK_PER_MODE).map(move |k| (m, k))
        })
        .collect();
    let bar = progress(config.progress, targets.len() as u64, "unsafe runs shrunk");
    let shrunk = targets
        .par_iter()
        .map(|&(m, k)| {
            let c = &cases[k];
            let s = shrink(&c.scene, &c.setting(config.modes[m]), &v.modes[m][k]);
            bar.inc(1);
            s.map(|s| ((m, k), s))
        })
        .collect::<Result<Vec<_>, _>>()?;
    bar.finish_and_clear();
    Ok(shrunk)
}

/// The report of a campaign.
fn report(
    config: &Config,
    cases: &[Case],
    v: &Verdicts,
    counterexamples: Vec<Counterexample>,
    not_shrunk: usize,
    wall_time_s: f64,
) -> Report {
    let names: Vec<String> = config.modes.iter().map(|m| m.name().to_owned()).collect();
    let per_mode = counts_by(&names, &config.delays_ms, cases, v, |c| c.delay_ms);
    let per_mode_silence = counts_by(&names, &config.silences_ms, cases, v, |c| c.silence_ms);
    let mut per_mode_total: BTreeMap<String, Counts> = BTreeMap::new();
    for (m, name) in names.iter().enumerate() {
        let total = per_mode_total.entry(name.clone()).or_default();
        for k in 0..cases.len() {
            total.add(&v.modes[m][k], v.reference[k].as_ref());
        }
    }
    let unsafe_per_mode: BTreeMap<String, usize> =
        per_mode_total.iter().map(|(m, c)| (m.clone(), c.unsafe_runs)).collect();
    let mut cases_per_kind: BTreeMap<&'static str, usize> = BTreeMap::new();
    for c in cases {
        *cases_per_kind.entry(c.adversary.kind.name()).or_default() += 1;
    }
    Report {
        seed: config.seed,
        runs: cases.len(),
        duration_s: config.duration,
        delays_ms: config.delays_ms.clone(),
        silences_ms: config.silences_ms.clone(),
        nominal_kinds: Kind::ALL.iter().map(|k| k.name()).collect(),
        cases_per_kind,
        unsafe_runs: unsafe_total(v),
        unsafe_per_mode,
        missed_goals: per_mode_total.values().map(|c| c.missed_goals).sum(),
        per_mode,
        per_mode_silence,
        per_mode_total,
        counterexamples,
        not_shrunk,
        cases: case_lines(&names, cases, v),
        wall_time_s,
        modes: names,
    }
}

/// Mode → value (as text) of `key` → counts: every one of `values` listed,
/// each case counted under its own.
fn counts_by(
    names: &[String],
    values: &[f64],
    cases: &[Case],
    v: &Verdicts,
    key: impl Fn(&Case) -> f64,
) -> BTreeMap<String, BTreeMap<String, Counts>> {
    let mut out: BTreeMap<String, BTreeMap<String, Counts>> = BTreeMap::new();
    for (m, name) in names.iter().enumerate() {
        let by = out.entry(name.clone()).or_default();
        by.extend(values.iter().map(|d| (d.to_string(), Counts::default())));
        for (k, c) in cases.iter().enumerate() {
            by.entry(key(c).to_string()).or_default().add(&v.modes[m][k], v.reference[k].as_ref());
        }
    }
    out
}

/// One line per case.
fn case_lines(names: &[String], cases: &[Case], v: &Verdicts) -> Vec<CaseLine> {
    cases
        .iter()
        .enumerate()
        .map(|(k, c)| CaseLine {
            case: k,
            family: c.scene.family.name(),
            dim: c.scene.dim,
            agents: c.scene.agents.len(),
            obstacles: c.scene.obstacles.len(),
            nominal: c.adversary.to_string(),
            delay_ms: c.delay_ms,
            silence_ms: c.silence_ms,
            unsafe_in: (0..names.len()).filter(|&m| v.modes[m][k].is_unsafe()).map(|m| names[m].clone()).collect(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;
    use crate::falsify::config::Request;

    #[test]
    fn a_case_is_the_same_whatever_the_number_of_runs() {
        let request = |runs| Request {
            runs,
            seed: 3,
            safety: None,
            delays_ms: None,
            silences_ms: None,
            threads: Some(1),
            out: PathBuf::from("unused"),
            duration: 2.0,
            progress: false,
        };
        let (few, many) = (Config::check(request(2)), Config::check(request(9)));
        let (Ok(few), Ok(many)) = (few, many) else { panic!("valid requests") };
        for k in 0..2 {
            let (a, b) = (case(&few, k), case(&many, k));
            let (Ok(a), Ok(b)) = (a, b) else { panic!("case {k} generates") };
            let (da, db) = ((a.delay_ms, a.silence_ms), (b.delay_ms, b.silence_ms));
            assert_eq!((a.scene.render(), a.adversary, da), (b.scene.render(), b.adversary, db));
            assert!((MAGNITUDE.0..=MAGNITUDE.1).contains(&a.adversary.mag));
        }
        assert!(Config::check(request(0)).is_err_and(|e| e.to_string().starts_with("--runs: ")));
    }

    #[test]
    fn the_table_lists_delays_then_silences_then_all_and_their_counts_agree() {
        let out = std::env::temp_dir().join(format!("safeswarm-falsify-table-{}", std::process::id()));
        let request = Request {
            runs: 4,
            seed: 3,
            safety: Some(vec!["paper".into()]),
            delays_ms: Some(vec![0.0, 5.0]),
            silences_ms: Some(vec![0.0, 1000.0]),
            threads: Some(1),
            out: out.clone(),
            duration: 1.0,
            progress: false,
        };
        let report =
            Config::check(request).map_err(|e| e.to_string()).and_then(|c| falsify(&c).map_err(|e| e.to_string()));
        let _ = std::fs::remove_dir_all(&out);
        let report = report.unwrap_or_else(|e| panic!("{e}"));
        let text = super::super::table(&report);
        let rows: Vec<&str> = text.lines().skip(2).take(5).collect();
        let end = text.lines().nth(1).and_then(|h| h.find("runs")).unwrap_or_default() + "runs".len();
        let labels = [("delay 0 ms", 2), ("delay 5 ms", 2), ("silence 0 ms", 2), ("silence 1000 ms", 2), ("all", 4)];
        for (row, (label, runs)) in rows.iter().zip(labels) {
            assert!(row.starts_with(&format!("paper     {label} ")), "{text}");
            assert_eq!(
                row.get(end - 6..end).map(str::trim),
                Some(runs.to_string().as_str()),
                "runs under its header: {text}"
            );
        }
        let sum = |by: &BTreeMap<String, Counts>| {
            by.values().map(|c| (c.runs, c.unsafe_runs)).fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
        };
        let total = &report.per_mode_total["paper"];
        assert_eq!(sum(&report.per_mode["paper"]), (total.runs, total.unsafe_runs));
        assert_eq!(sum(&report.per_mode_silence["paper"]), (total.runs, total.unsafe_runs));
        assert_eq!((report.per_mode_silence["paper"]["1000"].runs, total.runs), (2, 4), "cases 2 and 3 are silent");
    }
}
