//! `world replay RECORDING.mcap`: a recording as proof of its run
//! (docs/runtime.md §23). The recording names what made it
//! ([`safeswarm_verify::record_run`]: the scenario's text, the options, the
//! versions); a lockstep run of the world's own agents is run again in this
//! process (lockstep runs are deterministic, and an in-process recording is
//! the multi-process one, §1), any other (real time, injected faults,
//! agents elsewhere or of another program) has its recorded commands
//! applied through the truth's integration ([`commands`]). Either replay is
//! recorded into a scratch folder and compared with the recording message
//! by message ([`compare`]): the first tick where an agent's state or
//! control, the certificate or an event differs.

mod commands;
mod compare;
mod read;
mod scratch;

use std::path::{Path, PathBuf};
use std::time::Instant;

use safeswarm_scenario::{LoadError, Scenario};
use safeswarm_verify::Summary;
use safeswarm_verify::record_run::{RunMeta, RunMetaError};
use safeswarm_wire::exit::{self, HasExitCode};

pub use compare::{Compared, Difference};

use crate::drive::{DriveOptions, Judges, Observe, drive};
use crate::inprocess::{InProcessError, RunOptions, run_in_process};

/// How the run was replayed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum How {
    /// Run again in this process from the embedded scenario and options.
    Rerun,
    /// The recorded commands applied through the truth's integration.
    Commands,
}

/// What a replay found.
#[derive(Debug, Clone)]
pub struct Replay {
    /// How it replayed.
    pub how: How,
    /// What the recording says made it.
    pub meta: RunMeta,
    /// Whether the embedded scenario resolves to the recorded run's hash
    /// (false: the embedded text was changed after the run).
    pub hash_matches: bool,
    /// The comparison.
    pub compared: Compared,
    /// Where the recording ends in a record that cannot be read (a killed
    /// writer's): the messages before it and why; compared up to there.
    pub cut: Option<(usize, String)>,
    /// The replay's own verification (certificate and safety, recomputed).
    pub summary: Summary,
}

/// Why a recording could not be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The file cannot be read (exit 2).
    #[error("{}: {source}", path.display())]
    Read {
        /// The recording.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Not an MCAP recording, or one that cannot be read (exit 2).
    #[error("{}: {message}", path.display())]
    Bad {
        /// The recording.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// No embedded run, or one of another format version (exit 2).
    #[error("{}: {source}", path.display())]
    Meta {
        /// The recording.
        path: PathBuf,
        /// The reason.
        source: RunMetaError,
    },
    /// The embedded scenario does not load (exit 2).
    #[error("{}: the embedded scenario (recorded from {recorded_as}): {source}", path.display())]
    Scenario {
        /// The recording.
        path: PathBuf,
        /// The scenario's path on the recording's command line.
        recorded_as: String,
        /// The loader's reason.
        source: LoadError,
    },
    /// The scratch folder of the replay's own recording (exit 1).
    #[error("the replay's scratch folder {}: {source}", path.display())]
    Scratch {
        /// The folder.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The replay's run failed (its exit code).
    #[error(transparent)]
    Run(#[from] InProcessError),
}

impl HasExitCode for ReplayError {
    fn exit_code(&self) -> u8 {
        match self {
            ReplayError::Read { .. } | ReplayError::Bad { .. } | ReplayError::Meta { .. } => exit::USAGE,
            ReplayError::Scenario { .. } => exit::USAGE,
            ReplayError::Scratch { .. } => exit::RUNTIME,
            ReplayError::Run(e) => e.exit_code(),
        }
    }
}

/// Replays `path` up to tick `until` (`None`: its last).
///
/// # Errors
/// [`ReplayError`]: bad input (exit 2), or the replay could not run.
pub fn replay(path: &Path, until: Option<u64>) -> Result<Replay, ReplayError> {
    let recording = read::Recording::open(path)?;
    let meta = recording.run_meta()?;
    let scratch = scratch::Scratch::new()?;
    let mut scenario = embedded_scenario(path, &meta, &scratch)?;
    let hash_matches = format!("{:016x}", scenario.hash()) == meta.scenario_hash;
    let cut = recording.read(read::cut)?;
    let last = recording.read(read::last_tick)?;
    // A cut recording's last tick may lack the messages written after its
    // `/certificate` (obstacles, events): compare up to the tick before.
    let last = if cut.is_some() { last.saturating_sub(1) } else { last };
    let until = until.unwrap_or(u64::MAX).min(last);
    if until < scenario.ticks() {
        // The replay ends where the recording (or --until) does.
        scenario.duration = until as f64 * scenario.dt;
    }
    let faulted = recording.read(read::had_fault)?;
    let how = if meta.flags.deterministic() && scenario.agent_bins.iter().all(Option::is_none) && !faulted {
        How::Rerun
    } else {
        How::Commands
    };
    let mine = scratch.file("replay.mcap");
    let summary = match how {
        How::Rerun => rerun(&scenario, &meta, &mine)?,
        How::Commands => {
            let (n, dim) = (scenario.system.n_agents(), scenario.dim());
            let mut commands = recording.read(|b| commands::Commands::read(b, n, dim, until))?;
            replay_commands(&scenario, &mut commands, &mine)?
        }
    };
    let replayed = std::fs::read(&mine).map_err(|source| ReplayError::Scratch { path: mine.clone(), source })?;
    let compared = recording.read(|b| compare::compare(b, &replayed, until, how == How::Rerun))?;
    Ok(Replay { how, meta, hash_matches, compared, cut, summary })
}

/// The recording's scenario, resolved from its embedded text (written into
/// the scratch folder under its own file name) and the recorded overrides.
fn embedded_scenario(path: &Path, meta: &RunMeta, scratch: &scratch::Scratch) -> Result<Scenario, ReplayError> {
    let overrides = meta.flags.overrides().map_err(|source| ReplayError::Meta { path: path.to_path_buf(), source })?;
    let name = Path::new(&meta.scenario_path).file_name().map_or_else(|| "scenario.toml".into(), |n| n.to_owned());
    let file = scratch.write(&name, &meta.scenario_text)?;
    safeswarm_wire::run_info::resolve(&file, &overrides).map_err(|source| ReplayError::Scenario {
        path: path.to_path_buf(),
        recorded_as: meta.scenario_path.clone(),
        source,
    })
}

/// The run again in this process, recorded into `mine`.
fn rerun(scenario: &Scenario, meta: &RunMeta, mine: &Path) -> Result<Summary, ReplayError> {
    let options = RunOptions {
        safety: meta.flags.safety,
        record: Some(mine.to_path_buf()),
        progress: false,
        threads: meta.flags.threads,
        run_meta: None,
    };
    Ok(run_in_process(scenario, &options)?.summary)
}

/// The recorded commands through the truth's integration, verified and
/// recorded into `mine`. They were clipped to the actuator bounds when they
/// were applied: they are applied as recorded, unclipped (a second clip
/// could move them by a rounding), and verified against the scenario's
/// bounds.
fn replay_commands(
    scenario: &Scenario,
    commands: &mut commands::Commands,
    mine: &Path,
) -> Result<Summary, ReplayError> {
    let start = Instant::now();
    let mut applied = scenario.clone();
    applied.u_max = vec![None; scenario.system.n_agents()];
    let mut judges = Judges::new(scenario);
    let options =
        DriveOptions { record: Some(mine.to_path_buf()), progress: false, observe: Observe::InLoop, run_meta: None };
    drive(&applied, commands, &mut judges, &options)?;
    Ok(judges.ledger.merged(judges.verifier.summary(start.elapsed().as_secs_f64())))
}
