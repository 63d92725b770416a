//! Shrinking an unsafe run to a small scenario that is still unsafe
//! (docs/falsify.md §5), greedily, every step confirmed by a run: cut the
//! duration to [`TAIL`] after the first violation; keep only the agents
//! and obstacles it involves, if that stays unsafe; else drop agents in
//! chunks of N/2, N/4, … down to one at a time, last first, then single
//! agents again while that removes any; drop obstacles one at a time;
//! cut again; all within [`MAX_RUNS`] runs. "Unsafe" is any safety
//! violation or runaway, not necessarily the first one's kind. Dropping
//! an agent renumbers the later ones, and an agent's draws depend on its
//! number, so every step is a new run, not a subset of the old one.

use std::path::Path;

use super::judge::Verdict;
use super::run::{Setting, run};
use super::scene::Scene;
use super::source::SourceError;

/// How long a shrunk run goes on after its first violation [s] (0.5).
pub const TAIL: f64 = 0.5;

/// Most runs one shrink may spend (60).
pub const MAX_RUNS: usize = 60;

/// A shrunk counterexample.
#[derive(Debug, Clone)]
pub struct Shrunk {
    /// The scene, still unsafe.
    pub scene: Scene,
    /// Its last run's verdict.
    pub verdict: Verdict,
    /// Runs spent.
    pub runs: usize,
}

/// Shrinks `scene`, unsafe under `setting` with `verdict`.
///
/// # Errors
/// A run failed.
pub fn shrink(scene: &Scene, setting: &Setting, verdict: &Verdict) -> Result<Shrunk, SourceError> {
    let mut s = Shrunk { scene: scene.clone(), verdict: verdict.clone(), runs: 0 };
    cut(&mut s, setting)?;
    if !keep_involved(&mut s, setting)? {
        let mut chunk = s.scene.agents.len() / 2;
        while chunk > 1 {
            drop_agents(&mut s, setting, chunk)?;
            chunk /= 2;
        }
        while drop_agents(&mut s, setting, 1)? {}
    }
    for k in (0..s.scene.obstacles.len()).rev() {
        let fewer = s.scene.without_obstacle(k);
        attempt(&mut s, fewer, setting)?;
    }
    cut(&mut s, setting)?;
    Ok(s)
}

/// Cuts the duration to [`TAIL`] after the first violation (to whole
/// tenths of a second), if that is shorter and stays unsafe.
fn cut(s: &mut Shrunk, setting: &Setting) -> Result<(), SourceError> {
    let Some(first) = &s.verdict.first else { return Ok(()) };
    let duration = ((first.t + TAIL) * 10.0).ceil() / 10.0;
    if duration < s.scene.duration {
        let shorter = Scene { duration, ..s.scene.clone() };
        attempt(s, shorter, setting)?;
    }
    Ok(())
}

/// Keeps only the agents and obstacles of the first violation; whether
/// that stayed unsafe.
fn keep_involved(s: &mut Shrunk, setting: &Setting) -> Result<bool, SourceError> {
    let Some(first) = &s.verdict.first else { return Ok(false) };
    let n = s.scene.agents.len();
    let mut fewer = s.scene.clone();
    fewer.agents = (0..n).filter(|i| first.agents.contains(i)).map(|i| s.scene.agents[i]).collect();
    fewer.obstacles = (0..s.scene.obstacles.len())
        .filter(|k| first.agents.contains(&(n + k)))
        .map(|k| s.scene.obstacles[k])
        .collect();
    let smaller = fewer.agents.len() < n || fewer.obstacles.len() < s.scene.obstacles.len();
    if fewer.agents.is_empty() || !smaller {
        return Ok(false);
    }
    attempt(s, fewer, setting)
}

/// Tries dropping each run of `chunk` agents, last first (at least one
/// agent stays); whether any was dropped.
fn drop_agents(s: &mut Shrunk, setting: &Setting, chunk: usize) -> Result<bool, SourceError> {
    let mut dropped = false;
    let mut end = s.scene.agents.len();
    while end > 0 && s.runs < MAX_RUNS {
        let start = end.saturating_sub(chunk);
        if s.scene.agents.len() > end - start {
            let fewer = s.scene.without_agents(start..end);
            dropped |= attempt(s, fewer, setting)?;
        }
        end = start;
    }
    Ok(dropped)
}

/// Runs `candidate` (within the budget); keeps it when it is unsafe.
fn attempt(s: &mut Shrunk, candidate: Scene, setting: &Setting) -> Result<bool, SourceError> {
    if s.runs >= MAX_RUNS {
        return Ok(false);
    }
    let Ok(scenario) = candidate.resolve(Path::new(&format!("{}.toml", candidate.name))) else {
        return Ok(false);
    };
    s.runs += 1;
    let verdict = run(&scenario, setting)?;
    if verdict.is_unsafe() {
        s.scene = candidate;
        s.verdict = verdict;
        return Ok(true);
    }
    Ok(false)
}

#[cfg(test)]
mod tests {
    use safeswarm_control::Vec3;
    use safeswarm_control::sampled::SafetyMode;

    use super::*;
    use crate::falsify::scene::{Family, Placed, Region};
    use crate::falsify::spec::parse;

    /// Two agents rushing head-on at each other and two far away, at rest on their goals.
    fn head_on() -> Scene {
        let at = |x: f64, y: f64, tx: f64| Placed { p: Vec3::new(x, y, 0.0), target: Vec3::new(tx, y, 0.0) };
        Scene {
            name: "head-on".into(),
            description: "test".into(),
            family: Family::Random,
            dim: 2,
            duration: 4.0,
            sensing_range: 2.0,
            r: 0.3,
            gains: (1.0, 1.0),
            region: Region::None,
            agents: vec![at(-6.0, 5.0, -6.0), at(-1.5, 0.0, 1.5), at(1.5, 0.0, -1.5), at(6.0, -5.0, 6.0)],
            obstacles: vec![Vec3::new(0.0, 3.0, 0.0)],
            u_max: None,
            escape: false,
        }
    }

    #[test]
    fn an_unsafe_run_keeps_only_what_it_needs_and_stays_unsafe() {
        let adversary = parse("rush:mag=50:seed=1").unwrap_or_else(|e| panic!("{e}"));
        let setting = Setting { mode: SafetyMode::Paper, safety: true, adversary, delay_ms: 100.0, silence_ms: 0.0 };
        let scene = head_on();
        let scenario = scene.resolve(Path::new("head-on.toml")).unwrap_or_else(|e| panic!("{e}"));
        let verdict = run(&scenario, &setting).unwrap_or_else(|e| panic!("{e}"));
        assert!(verdict.is_unsafe(), "{verdict:?}");
        let s = shrink(&scene, &setting, &verdict).unwrap_or_else(|e| panic!("{e}"));
        assert!(s.verdict.is_unsafe() && s.runs <= MAX_RUNS);
        assert!(s.scene.agents.len() <= 2 && s.scene.obstacles.is_empty(), "{:?}", s.scene);
        assert!(s.scene.duration < scene.duration);
        let again = s.scene.resolve(Path::new("again.toml")).map(|sc| run(&sc, &setting).map(|v| v.is_unsafe()));
        assert!(matches!(again, Ok(Ok(true))), "the shrunk text is unsafe when run again");
    }
}
