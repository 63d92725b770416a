//! What a campaign found: counts per mode and delay and per mode and
//! longest silence, the counterexamples written, and the report for people
//! ([`table`]) or as JSON (`Report`'s `Serialize`; docs/falsify.md §6 lists
//! the keys).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use super::judge::{FirstViolation, Verdict};

/// The counts of one mode at one delay, or at one longest silence (or
/// over every case).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Counts {
    /// Runs.
    pub runs: usize,
    /// Runs with a safety violation or a runaway.
    #[serde(rename = "unsafe")]
    pub unsafe_runs: usize,
    /// Runs with a collision (agent–agent or agent–obstacle).
    pub collisions: usize,
    /// Runs with an individual constraint breached.
    pub constraint_breaches: usize,
    /// Runs with a preserved link lost.
    pub links_lost: usize,
    /// Runs that ran away.
    pub runaways: usize,
    /// The least distance to an agent or obstacle over r, over every run.
    pub worst_min_distance_over_r: Option<f64>,
    /// Runs judged for liveness (adversary `own` or `noise`).
    pub liveness_runs: usize,
    /// Of them, runs whose agents all reached their goals.
    pub goals_reached: usize,
    /// Of them, runs whose reference (the nominal alone) reached them.
    pub goals_reached_nominal: usize,
    /// Runs whose reference reached the goals and this run did not.
    pub missed_goals: usize,
    /// Runs with an agent stalled off its goal at the end.
    pub stalls: usize,
    /// Mean time to goals [s] over the runs where it and its reference
    /// both reached them.
    pub mean_time_to_goals: Option<f64>,
    /// The references' mean over the same runs [s].
    pub mean_time_to_goals_nominal: Option<f64>,
    /// Both reached: (sum of this, sum of the reference's, count).
    #[serde(skip)]
    paired: (f64, f64, usize),
}

impl Counts {
    /// Counts one run with its `reference` (liveness runs only).
    pub fn add(&mut self, v: &Verdict, reference: Option<&Verdict>) {
        self.runs += 1;
        self.unsafe_runs += usize::from(v.is_unsafe());
        self.collisions += usize::from(v.collision);
        self.constraint_breaches += usize::from(v.constraint);
        self.links_lost += usize::from(v.link_lost);
        self.runaways += usize::from(v.runaway);
        self.worst_min_distance_over_r = match (self.worst_min_distance_over_r, v.min_distance_over_r) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        let Some(nominal) = reference else { return };
        self.liveness_runs += 1;
        self.goals_reached += usize::from(v.goals_reached);
        self.goals_reached_nominal += usize::from(nominal.goals_reached);
        self.missed_goals += usize::from(nominal.goals_reached && !v.goals_reached);
        self.stalls += usize::from(v.stalls > 0);
        if let (Some(a), Some(b)) = (v.time_to_goals, nominal.time_to_goals) {
            self.paired = (self.paired.0 + a, self.paired.1 + b, self.paired.2 + 1);
            let n = self.paired.2 as f64;
            self.mean_time_to_goals = Some(self.paired.0 / n);
            self.mean_time_to_goals_nominal = Some(self.paired.1 / n);
        }
    }
}

/// One counterexample written.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Counterexample {
    /// The file (DIR/case-NNN.toml).
    pub file: String,
    /// The one command that reproduces it.
    pub command: String,
    /// The safety mode.
    pub mode: String,
    /// The adversary's SPEC.
    pub nominal: String,
    /// The delay [ms].
    pub delay_ms: f64,
    /// The longest silence [ms].
    pub silence_ms: f64,
    /// The shrunk run's first violation.
    pub first_violation: FirstViolation,
    /// The case it came from.
    pub case: usize,
    /// Agents before and after shrinking.
    pub agents: (usize, usize),
    /// Obstacles before and after shrinking.
    pub obstacles: (usize, usize),
    /// Duration before and after shrinking [s].
    pub duration_s: (f64, f64),
    /// The written file, run again, was unsafe.
    pub confirmed: bool,
}

/// One case as drawn.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseLine {
    /// Its index k.
    pub case: usize,
    /// Its family.
    pub family: &'static str,
    /// 2 or 3.
    pub dim: usize,
    /// N.
    pub agents: usize,
    /// Static obstacles.
    pub obstacles: usize,
    /// The adversary's SPEC.
    pub nominal: String,
    /// The delay [ms].
    pub delay_ms: f64,
    /// The longest silence [ms].
    pub silence_ms: f64,
    /// The modes it was unsafe in.
    pub unsafe_in: Vec<String>,
}

/// A campaign's report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// --seed.
    pub seed: u64,
    /// Cases (each run once in every mode).
    pub runs: usize,
    /// Each run's duration [s].
    pub duration_s: f64,
    /// The modes, in order.
    pub modes: Vec<String>,
    /// The delays [ms].
    pub delays_ms: Vec<f64>,
    /// The longest silences [ms].
    pub silences_ms: Vec<f64>,
    /// The adversary kinds cases are drawn from.
    pub nominal_kinds: Vec<&'static str>,
    /// Cases per adversary kind.
    pub cases_per_kind: BTreeMap<&'static str, usize>,
    /// Unsafe runs over every mode.
    #[serde(rename = "unsafe")]
    pub unsafe_runs: usize,
    /// Unsafe runs per mode.
    pub unsafe_per_mode: BTreeMap<String, usize>,
    /// Liveness runs that missed goals the nominal alone reached, over every mode.
    pub missed_goals: usize,
    /// Mode → delay [ms, as text] → counts (over every silence).
    pub per_mode: BTreeMap<String, BTreeMap<String, Counts>>,
    /// Mode → longest silence [ms, as text] → counts (over every delay).
    pub per_mode_silence: BTreeMap<String, BTreeMap<String, Counts>>,
    /// Mode → counts over every case.
    pub per_mode_total: BTreeMap<String, Counts>,
    /// The counterexamples written.
    pub counterexamples: Vec<Counterexample>,
    /// Unsafe runs not shrunk (beyond the cap per mode).
    pub not_shrunk: usize,
    /// Every case.
    pub cases: Vec<CaseLine>,
    /// Wall-clock time [s].
    pub wall_time_s: f64,
}

/// The report for people: one line per mode and delay, one per mode and
/// longest silence, a total per mode, then every counterexample with its
/// command.
#[must_use]
pub fn table(r: &Report) -> String {
    let list = |v: &[f64]| v.iter().map(f64::to_string).collect::<Vec<_>>().join(", ");
    let mut s = format!(
        "world falsify: {} cases (seed {}, {} s each) in {} mode(s): {}; delays {} ms; silences {} ms; {:.1} s\n",
        r.runs,
        r.seed,
        r.duration_s,
        r.modes.len(),
        r.modes.join(", "),
        list(&r.delays_ms),
        list(&r.silences_ms),
        r.wall_time_s,
    );
    s.push_str("mode      cases                runs  unsafe  collision  constraint  runaway  worst d/r");
    s.push_str("  goals (alone)  stalls  t goals (alone)\n");
    for mode in &r.modes {
        let rows = [("delay", &r.delays_ms, &r.per_mode), ("silence", &r.silences_ms, &r.per_mode_silence)];
        for (what, values, counts) in rows {
            for d in values {
                if let Some(c) = counts.get(mode).and_then(|m| m.get(&d.to_string())) {
                    row(&mut s, mode, &format!("{what} {d} ms"), c);
                }
            }
        }
        if let Some(c) = r.per_mode_total.get(mode) {
            row(&mut s, mode, "all", c);
        }
    }
    counterexamples(&mut s, r);
    let per: Vec<String> = r.modes.iter().map(|m| format!("{m} {} of {}", r.unsafe_per_mode[m], r.runs)).collect();
    let _ = write!(s, "unsafe runs: {}", per.join(", "));
    s
}

/// One line of the table: `cases` names the cases it counts.
fn row(s: &mut String, mode: &str, cases: &str, c: &Counts) {
    let worst = c.worst_min_distance_over_r.map_or("-".into(), |w| format!("{w:.3}"));
    let goals = format!("{}/{} ({}/{})", c.goals_reached, c.liveness_runs, c.goals_reached_nominal, c.liveness_runs);
    let time = match (c.mean_time_to_goals, c.mean_time_to_goals_nominal) {
        (Some(a), Some(b)) => format!("{a:.2} s ({b:.2} s)"),
        _ => "-".into(),
    };
    let _ = writeln!(
        s,
        "{mode:<8}  {cases:<17}  {:>6}  {:>6}  {:>9}  {:>10}  {:>7}  {worst:>9}  {goals:<13}  {:>6}  {time}",
        c.runs, c.unsafe_runs, c.collisions, c.constraint_breaches, c.runaways, c.stalls,
    );
}

/// The counterexamples, each with the command that reproduces it.
fn counterexamples(s: &mut String, r: &Report) {
    if r.counterexamples.is_empty() {
        return;
    }
    s.push_str("counterexamples (shrunk; each command exits 3):\n");
    for c in &r.counterexamples {
        let _ = writeln!(
            s,
            "  {}: {} mode, {}, {} ms delay, {} ms silence; {} → {} agents, {} → {} obstacles, {} → {} s{}\n    {}\n    {}",
            c.file,
            c.mode,
            c.nominal,
            c.delay_ms,
            c.silence_ms,
            c.agents.0,
            c.agents.1,
            c.obstacles.0,
            c.obstacles.1,
            c.duration_s.0,
            c.duration_s.1,
            if c.confirmed { "" } else { " (NOT confirmed when run again)" },
            c.first_violation,
            c.command,
        );
    }
    if r.not_shrunk > 0 {
        let cap = super::campaign::SHRUNK_PER_MODE;
        let _ = writeln!(s, "  ({} more unsafe runs not shrunk: at most {cap} per mode)", r.not_shrunk);
    }
}
