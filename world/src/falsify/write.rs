//! The counterexample files: each shrunk run written as DIR/case-NNN.toml
//! (the scenario text under a comment header naming the mode, the SPEC,
//! the delay, the silence, the first violation and the command), then run
//! again from the file as `--reproduce` would (docs/falsify.md §5).

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::FalsifyError;
use super::campaign::{Case, Target};
use super::config::Config;
use super::judge::{FirstViolation, Verdict};
use super::report::Counterexample;
use super::reproduce::{Reproduce, reproduce};
use super::shrink::Shrunk;
use super::spec::Adversary;

/// Writes every shrunk run as DIR/case-NNN.toml (NNN from 001, in mode
/// then case order), each confirmed by running the written file again.
pub(super) fn write_all(
    config: &Config,
    cases: &[Case],
    shrunk: &[(Target, Shrunk)],
) -> Result<Vec<Counterexample>, FalsifyError> {
    if shrunk.is_empty() {
        return Ok(Vec::new());
    }
    std::fs::create_dir_all(&config.out).map_err(|source| FalsifyError::Write { path: config.out.clone(), source })?;
    let mut written = Vec::with_capacity(shrunk.len());
    for (n, ((m, k), s)) in shrunk.iter().enumerate() {
        let c = &cases[*k];
        let file = config.out.join(format!("case-{:03}.toml", n + 1));
        let mode = config.modes[*m].name();
        let command = command(&file, &c.adversary, (c.delay_ms, c.silence_ms), mode);
        let first = s.verdict.first.clone().unwrap_or_else(|| unknown_violation(&s.verdict));
        let header = header(&[
            ("mode", mode.to_owned()),
            ("nominal", c.adversary.to_string()),
            ("delay_ms", c.delay_ms.to_string()),
            ("silence_ms", c.silence_ms.to_string()),
            ("first violation", first.to_string()),
            ("shrunk from", format!("case {k} of seed {} ({} family)", config.seed, c.scene.family.name())),
            ("reproduce", command.clone()),
        ]);
        std::fs::write(&file, format!("{header}{}", s.scene.render()))
            .map_err(|source| FalsifyError::Write { path: file.clone(), source })?;
        written.push(Counterexample {
            file: file.display().to_string(),
            command,
            mode: mode.into(),
            nominal: c.adversary.to_string(),
            delay_ms: c.delay_ms,
            silence_ms: c.silence_ms,
            first_violation: first,
            case: *k,
            agents: (c.scene.agents.len(), s.scene.agents.len()),
            obstacles: (c.scene.obstacles.len(), s.scene.obstacles.len()),
            duration_s: (c.scene.duration, s.scene.duration),
            confirmed: false,
        });
    }
    confirm(config, &mut written)?;
    Ok(written)
}

/// Runs every written file again, as `--reproduce` would.
fn confirm(config: &Config, written: &mut [Counterexample]) -> Result<(), FalsifyError> {
    let modes = &config.modes;
    written.par_iter_mut().try_for_each(|c| {
        let mode = modes.iter().copied().find(|m| m.name() == c.mode);
        let request = Reproduce {
            file: PathBuf::from(&c.file),
            nominal: Some(c.nominal.clone()),
            delay_ms: Some(vec![c.delay_ms]),
            silence_ms: Some(vec![c.silence_ms]),
            safety: mode.map(|m| vec![m.name().to_owned()]),
        };
        c.confirmed = reproduce(&request)?.unsafe_run;
        Ok(())
    })
}

/// The stand-in first violation of a run whose events list is full.
fn unknown_violation(v: &Verdict) -> FirstViolation {
    let kind = if v.runaway { "runaway" } else { "safety" };
    FirstViolation {
        kind: kind.into(),
        tick: 0,
        t: 0.0,
        agents: Vec::new(),
        detail: "not listed (the first 200 events were others)".into(),
    }
}

/// The counterexample file's comment header.
fn header(lines: &[(&str, String)]) -> String {
    let mut s = String::from("# world falsify counterexample (docs/falsify.md §5)\n");
    for (k, v) in lines {
        s.push_str(&format!("# {k}: {v}\n"));
    }
    s.push('\n');
    s
}

/// The one command that reproduces a counterexample: its file under
/// `adversary` at (delay, longest silence) [ms] in `mode`.
#[must_use]
pub fn command(file: &Path, adversary: &Adversary, (delay_ms, silence_ms): (f64, f64), mode: &str) -> String {
    format!(
        "world falsify --reproduce {} --nominal {} --delay-ms {delay_ms} --silence-ms {silence_ms} --safety {mode}",
        shell_word(&file.display().to_string()),
        shell_word(&adversary.to_string()),
    )
}

/// `s` as one shell word: as it is when it is made of safe characters,
/// else in single quotes.
fn shell_word(s: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "-_./:=,+@%".contains(c);
    if !s.is_empty() && s.chars().all(safe) { s.to_owned() } else { format!("'{}'", s.replace('\'', "'\\''")) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::falsify::spec;

    #[test]
    fn the_command_is_one_line_of_shell_words() {
        let a = spec::parse("random:mag=5:seed=7").unwrap_or_else(|e| panic!("{e}"));
        let c = command(Path::new("runs/falsify/case-001.toml"), &a, (20.0, 100.0), "paper");
        assert_eq!(
            c,
            "world falsify --reproduce runs/falsify/case-001.toml --nominal random:mag=5:seed=7:hold=0.2 \
             --delay-ms 20 --silence-ms 100 --safety paper"
        );
        assert_eq!(shell_word("a b"), "'a b'");
        assert_eq!(shell_word("it's"), "'it'\\''s'");
    }
}
