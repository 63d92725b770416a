//! One run of the falsifier: a scenario in one safety mode (or with no
//! safety at all, the liveness reference) under one adversary, one delay
//! and one longest silence, through the world's tick loop
//! ([`crate::drive::drive`]) with the falsifier's [`Adversarial`] source,
//! judged from the verifier's summary.

use safeswarm_control::sampled::SafetyMode;
use safeswarm_scenario::Scenario;

use super::judge::Verdict;
use super::silence::Silence;
use super::source::{Adversarial, Delay, SourceError};
use super::spec::{Adversary, Kind};
use crate::drive::{DriveOptions, Judges, drive};

/// How one run is set up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setting {
    /// The safety mode set on the scenario.
    pub mode: SafetyMode,
    /// Apply the mode's filter (false: the nominal alone, δ ≡ 0).
    pub safety: bool,
    /// The nominal controller.
    pub adversary: Adversary,
    /// The mean delay of a sample [ms] (0: fresh; jitter ±50 %).
    pub delay_ms: f64,
    /// The longest silence of an agent [ms] (0: none; [`Silence`]).
    pub silence_ms: f64,
}

impl Setting {
    /// The liveness reference of a case: the scenario's own nominal alone,
    /// no delay, no silence, in paper mode with no filter (so no mode's
    /// stage acts).
    #[must_use]
    pub fn reference(seed: u64) -> Self {
        let adversary = Adversary::new(Kind::Own, seed);
        Self { mode: SafetyMode::Paper, safety: false, adversary, delay_ms: 0.0, silence_ms: 0.0 }
    }
}

/// Runs `scenario` as `setting` says.
///
/// # Errors
/// The source failed (it records nothing, so it does not).
pub fn run(scenario: &Scenario, setting: &Setting) -> Result<Verdict, SourceError> {
    let mut sc = scenario.clone();
    sc.system.safety.mode = setting.mode;
    let delay = Delay::of_ms(setting.delay_ms, sc.dt, setting.adversary.seed);
    let silence = Silence::of_ms(setting.silence_ms, sc.dt, setting.adversary.seed);
    let mut source = Adversarial::new(&sc, setting.adversary, setting.safety, (delay, silence));
    let mut judges = Judges::new(&sc);
    drive(&sc, &mut source, &mut judges, &DriveOptions::default())?;
    let summary = judges.ledger.merged(judges.verifier.summary(0.0));
    Ok(Verdict::of(&summary, sc.system.params.r, &source.at_rest_off_goal()))
}
