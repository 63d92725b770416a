//! Which agents wake on the segment (docs/runtime.md §18, "Agents on
//! their events beside the segment"). The futex path needs an agent that
//! counts itself in: the world's own program, on this host. A program of
//! the user's (`--agent-bin`, an agent's `agent_bin`) may know only the
//! events, and an agent behind a bridge (`--remote`) is woken by the
//! bridge's events; those agents stay *outside*: their samples go over
//! their services with their events, their commands come the same way,
//! the tick's reply count leaves them out, and their slots are marked so
//! one that opens the segment anyway stays on its events. The others use
//! the segment as when every agent does.

use safeswarm_os::rt::{self, Placement};
use safeswarm_scenario::Scenario;
use safeswarm_wire::wake::{WakeError, WakePath, WakeWorld};

use crate::runtime::MultiOptions;
use crate::runtime::error::RunError;

/// The run's wake segment, as the world made it before the raw floor.
pub struct Segment {
    /// The segment.
    pub world: WakeWorld,
    /// Agents `0..split` are in the chunk waves (`--rt --rt-place
    /// shared`: those off the world's CPU; else every agent).
    pub split: usize,
    /// Agent i wakes on its events, outside the segment.
    pub outside: Vec<bool>,
}

/// The agents of a run of `scenario` that wake on their events, not on the
/// segment: all of them with `--agent-bin` (`agent_bin`), those with their
/// own `agent_bin`, and those in `remote` (`--remote`).
#[must_use]
pub fn outside_agents(scenario: &Scenario, agent_bin: bool, remote: &[usize]) -> Vec<bool> {
    let n = scenario.system.n_agents();
    (0..n)
        .map(|i| agent_bin || scenario.agent_bins.get(i).is_some_and(Option::is_some) || remote.contains(&i))
        .collect()
}

/// `--wake auto` (the default): the futex path when some agent is the
/// world's own program on this host (the others stay on their events,
/// [`outside_agents`]), else the events path. `agent_bin`: `--agent-bin`
/// was given; `remote`: the agents of `--remote`.
#[must_use]
pub fn auto_path(scenario: &Scenario, agent_bin: bool, remote: &[usize]) -> WakePath {
    match foreign(scenario, agent_bin, remote) {
        Some(_) => WakePath::Events,
        None => WakePath::Futex,
    }
}

/// Why the futex path cannot wake any of this run's agents, if it cannot.
fn foreign(scenario: &Scenario, agent_bin: bool, remote: &[usize]) -> Option<String> {
    if outside_agents(scenario, agent_bin, remote).contains(&false) {
        return None;
    }
    let why = if agent_bin {
        "--agent-bin programs wake on the per-agent events".to_owned()
    } else if remote.len() >= scenario.system.n_agents() {
        "every agent is behind --remote, whose bridge wakes them on its events".to_owned()
    } else {
        format!(
            "{}: every agent is behind --remote or has its own agent_bin, and those wake on the per-agent events",
            scenario.source.display()
        )
    };
    Some(format!("--wake futex needs one of the world's own agents on this host: {why} (use --wake events)"))
}

/// `--wake futex` needs an agent that counts itself in: refused (exit 2)
/// when every agent is outside ([`outside_agents`]).
///
/// # Errors
/// The option and why no agent can follow it.
pub fn refuse_foreign(scenario: &Scenario, o: &MultiOptions) -> Result<(), RunError> {
    if o.overrides.wake != WakePath::Futex {
        return Ok(());
    }
    match foreign(scenario, o.agent_bin.is_some(), remote_ids(o)) {
        Some(why) => Err(RunError::WakeForeign(why)),
        None => Ok(()),
    }
}

/// The agents of `--remote`, if any.
fn remote_ids(o: &MultiOptions) -> &[usize] {
    o.remote.as_ref().map_or(&[], |r| r.ids.as_slice())
}

/// Whether the world waits for commands on the events rather than on the
/// reply word: some agent is `outside` and every agent it waits for
/// (`awaited`: the pending ones, or with none pending the faulty ones not
/// answered) is. An agent inside answers with no event, so while one is
/// awaited the world sleeps on the reply word (an outside agent's command
/// that came meanwhile is read when that wakes it).
pub(super) fn waits_on_events(outside: &[bool], mut awaited: impl Iterator<Item = usize>) -> bool {
    outside.contains(&true) && awaited.all(|i| outside.get(i) == Some(&true))
}

/// The run's wake segment on the futex path (`None` on the events path, or
/// when every agent is outside): its split is that of the agents off the
/// world's CPU under `--rt --rt-place shared`, else all of them.
#[must_use]
pub fn make_segment(scenario: &Scenario, o: &MultiOptions) -> Option<Result<Segment, WakeError>> {
    if o.overrides.wake != WakePath::Futex {
        return None;
    }
    let outside = outside_agents(scenario, o.agent_bin.is_some(), remote_ids(o));
    if !outside.contains(&false) {
        return None;
    }
    let n = outside.len();
    let split = match (o.rt, o.rt_place) {
        (true, Placement::Shared) => rt::shared_split(rt::available_cpus().len(), n),
        _ => n,
    };
    let ids: Vec<usize> = (0..n).filter(|&i| outside[i]).collect();
    Some(WakeWorld::create(&o.run, n, split, &ids).map(|world| Segment { world, split, outside }))
}

#[cfg(test)]
mod tests {
    use super::{auto_path, foreign, outside_agents, waits_on_events};
    use safeswarm_scenario::Scenario;
    use safeswarm_wire::wake::WakePath;

    fn two(own_bin: Option<usize>) -> Scenario {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/two-agents.toml");
        let mut s = Scenario::load(&path).expect("two agents");
        if let Some(i) = own_bin {
            s.agent_bins[i] = Some("/bin/theirs".into());
        }
        s
    }

    /// An agent's own agent_bin, --agent-bin, --remote; the agents outside,
    /// and the words of the refusal when none is left inside.
    type Case<'a> = (Option<usize>, bool, &'a [usize], [bool; 2], Option<&'a str>);

    #[test]
    fn the_agents_outside_and_when_no_agent_is_left_inside() {
        let table: [Case<'_>; 6] = [
            (None, false, &[], [false, false], None),
            (None, false, &[1], [false, true], None),
            (Some(0), false, &[], [true, false], None),
            (Some(0), false, &[1], [true, true], Some("has its own agent_bin")),
            (None, false, &[0, 1], [true, true], Some("every agent is behind --remote")),
            (None, true, &[], [true, true], Some("--agent-bin programs")),
        ];
        for (bin, agent_bin, remote, want, refused) in table {
            let s = two(bin);
            let case = format!("{bin:?} {agent_bin} {remote:?}");
            assert_eq!(outside_agents(&s, agent_bin, remote), want, "{case}");
            let why = foreign(&s, agent_bin, remote);
            assert_eq!(why.is_some(), refused.is_some(), "{case}: {why:?}");
            if let (Some(why), Some(words)) = (&why, refused) {
                assert!(why.contains(words) && why.contains("--wake futex"), "{case}: {why}");
            }
            let path = if refused.is_some() { WakePath::Events } else { WakePath::Futex };
            assert_eq!(auto_path(&s, agent_bin, remote), path, "{case}");
        }
    }

    #[test]
    fn the_world_waits_on_the_events_only_for_agents_outside() {
        let (none, one) = ([false; 4], [false, true, false, false]);
        // (outside, awaited, on the events)
        let table: [(&[bool], &[usize], bool); 7] = [
            (&none, &[0, 1], false),
            (&none, &[], false),
            (&one, &[1], true),
            (&one, &[0, 1], false),
            (&one, &[2], false),
            (&one, &[], true),
            (&one, &[9], false),
        ];
        for (outside, awaited, want) in table {
            assert_eq!(waits_on_events(outside, awaited.iter().copied()), want, "{outside:?} awaiting {awaited:?}");
        }
    }
}
