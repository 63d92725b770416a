//! The wake segment's protocol with threads standing in for processes: each
//! holds its own mapping of the file, so the futexes are met through the
//! shared pages exactly as between processes.

use super::*;
use safeswarm_os::clock::now_ns;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};

/// Prepares and starts tick `tick` at once (no samples here).
fn begin(world: &mut WakeWorld, tick: u64, expected: usize) -> u32 {
    let g = world.prepare(tick, expected).expect("a sound segment");
    world.start();
    g
}

#[test]
fn a_reply_before_the_start_counts_into_its_tick() {
    let name = run("early");
    let mut world = WakeWorld::create(&name, 1, 1, &[]).expect("created");
    let mut agent = WakeAgent::open(&name, 0, 1).expect("opened");
    let g = world.prepare(7, 1).expect("a sound segment");
    assert_eq!(g, generation_of(7));
    agent.replied(g);
    assert_eq!(world.replied(), 1, "an agent that read its sample before the start counts in");
    world.start();
    assert_eq!(agent.generation(), g);
}

#[test]
fn an_agent_made_outside_is_told_so_at_open_and_the_others_open_it() {
    let name = run("outside");
    let _world = WakeWorld::create(&name, 3, 3, &[1]).expect("created");
    match WakeAgent::open(&name, 1, 3) {
        Err(WakeError::Outside { id: 1, path }) => assert_eq!(path, super::path(&name)),
        other => panic!("agent 1 was made outside, got {:?}", other.err()),
    }
    for i in [0, 2] {
        assert!(WakeAgent::open(&name, i, 3).is_ok(), "agent {i} is inside");
    }
}

#[test]
fn generations_are_never_zero() {
    assert_eq!(generation_of(0), 1);
    assert_ne!(generation_of(u64::from(u32::MAX) - 1), 0);
    assert_ne!(generation_of(u64::from(u32::MAX)), 0);
    for k in [0, u64::from(u32::MAX) - 2, u64::from(u32::MAX) - 1, u64::from(u32::MAX), u64::MAX] {
        assert_ne!(generation_of(k), PRIME, "tick {k} has the prime's generation");
    }
}

#[test]
fn a_primed_segment_is_adopted_and_its_first_tick_wakes_the_agents_on_their_words() {
    let name = run("prime");
    let mut world = WakeWorld::create(&name, 2, 2, &[]).expect("created");
    let seen = world.prime(2).expect("a sound segment");
    assert!(world.primed_last(), "the count open is the prime's");
    let agents: Vec<_> = (0..2)
        .map(|i| {
            let name = name.clone();
            std::thread::spawn(move || {
                let mut agent = WakeAgent::open(&name, i, 2).expect("opened");
                assert_eq!(agent.generation(), PRIME, "agent {i} finds the prime in its wave's word");
                agent.replied(PRIME);
                agent.wait_tick(PRIME, now_ns() + LOST)
            })
        })
        .collect();
    assert_eq!(world.wait_replies(seen, now_ns() + LOST), ReplyWake::Replies, "both agents counted in");
    assert_eq!(world.replied(), 2);
    let g = begin(&mut world, 0, 2);
    assert!(!world.primed_last(), "tick 0's count is open");
    for a in agents {
        assert_eq!(a.join().expect("agent thread"), TickWake::Tick(g));
    }
    let mut late = WakeAgent::open(&name, 0, 2).expect("opened");
    late.replied(PRIME);
    assert_eq!(world.replied(), 0, "a count-in for the prime counts nothing into tick 0");
}

/// A run name no other test uses.
fn run(tag: &str) -> RunName {
    RunName::new(&format!("wake{tag}{}", std::process::id())).expect("a valid name")
}

/// A deadline far enough away that reaching it means a lost wake-up [ns].
const LOST: u64 = 10_000_000_000;

#[test]
fn an_agent_opens_the_worlds_segment_and_the_world_removes_it() {
    let name = run("open");
    let world = WakeWorld::create(&name, 3, 3, &[]).expect("created");
    assert!(matches!(WakeWorld::create(&name, 3, 3, &[]), Err(WakeError::File { what: "creating it", .. })));
    let mut agent = WakeAgent::open(&name, 0, 3).expect("opened");
    assert_eq!(agent.generation(), 0);
    drop(world);
    assert!(!path(&name).exists(), "the world's drop removes the file");
    assert_eq!(
        agent.wait_tick(0, now_ns() + LOST),
        TickWake::Corrupt(Corrupt::Closed),
        "and tells the agents to go on over the events"
    );
}

#[test]
fn a_missing_or_foreign_segment_is_refused() {
    let name = run("foreign");
    assert!(matches!(WakeAgent::open(&name, 0, 1), Err(WakeError::File { what: "opening it", .. })));
    std::fs::write(path(&name), [0u8; 8]).expect("a planted file");
    let refused = WakeAgent::open(&name, 0, 1);
    let _ = std::fs::remove_file(path(&name));
    let Err(WakeError::Invalid { rule, .. }) = refused else { panic!("a planted file must be refused") };
    assert!(rule.contains("mode") || rule.contains("bytes"), "{rule}");
}

#[test]
fn too_many_agents_is_an_error_not_a_wrap() {
    assert!(matches!(WakeWorld::create(&run("many"), MAX_AGENTS + 1, 0, &[]), Err(WakeError::TooMany { .. })));
}

#[test]
fn the_last_reply_wakes_the_world_and_a_stale_one_counts_nothing() {
    let name = run("last");
    let mut world = WakeWorld::create(&name, 2, 2, &[]).expect("created");
    let mut agent = WakeAgent::open(&name, 0, 2).expect("opened");
    let old = begin(&mut world, 0, 2);
    let g = begin(&mut world, 1, 2);
    agent.replied(old);
    assert_eq!(world.replied(), 0, "a reply to an older tick counts nothing");
    agent.replied(g);
    assert_eq!(world.replied(), 1);
    let seen = world.replies_seen();
    agent.replied(g);
    assert_eq!(world.replied(), 2);
    assert_eq!(world.wait_replies(seen, now_ns() + LOST), ReplyWake::Replies, "the word moved: no sleep");
}

#[test]
fn each_wave_starts_on_its_own_word_and_closing_reaches_both() {
    let name = run("waves");
    let mut world = WakeWorld::create(&name, 3, 2, &[]).expect("created");
    assert_eq!(world.split(), 2);
    let (mut first, mut second) =
        (WakeAgent::open(&name, 1, 3).expect("opened"), WakeAgent::open(&name, 2, 3).expect("opened"));
    let (seen_first, seen_second) = (first.generation(), second.generation());
    let g = world.prepare(4, 3).expect("a sound segment");
    world.start_wave(wave_of(1, 2));
    assert_eq!(first.wait_tick(seen_first, now_ns() + LOST), TickWake::Tick(g), "agent 1 is in its chunk's wave");
    let deadline = now_ns() + 20_000_000;
    assert_eq!(second.wait_tick(seen_second, deadline), TickWake::TimedOut, "agent 2 waits for the last wave");
    world.start_wave(WAVES - 1);
    assert_eq!(second.wait_tick(seen_second, now_ns() + LOST), TickWake::Tick(g));
    world.close();
    assert_eq!(first.wait_tick(g, now_ns() + LOST), TickWake::Corrupt(Corrupt::Closed));
    assert_eq!(second.wait_tick(g, now_ns() + LOST), TickWake::Corrupt(Corrupt::Closed));
}

/// A tick expecting three replies, two of them in: the world, the agent,
/// the generation and the reply word before the two.
fn two_of_three(tag: &str) -> (WakeWorld, WakeAgent, u32, u32) {
    let name = run(tag);
    let mut world = WakeWorld::create(&name, 3, 3, &[]).expect("created");
    let mut agent = WakeAgent::open(&name, 0, 3).expect("opened");
    let g = begin(&mut world, 0, 3);
    let seen = world.replies_seen();
    agent.replied(g);
    agent.replied(g);
    (world, agent, g, seen)
}

#[test]
fn a_reply_short_of_the_count_does_not_wake_the_world() {
    let (mut world, mut agent, g, seen) = two_of_three("shortcount");
    assert_eq!(world.replied(), 2, "the word moved twice since `seen`");
    let deadline = now_ns() + 20_000_000;
    assert_eq!(world.wait_replies(seen, deadline), ReplyWake::TimedOut, "two of three is not the count");
    assert!(now_ns() >= deadline);
    agent.replied(g);
    assert_eq!(world.wait_replies(seen, now_ns() + LOST), ReplyWake::Replies, "the third reply is");
    let read = world.replies_seen();
    let deadline = now_ns() + 20_000_000;
    assert_eq!(world.wait_replies(read, deadline), ReplyWake::TimedOut, "read already: nothing new");
    agent.replied(g);
    assert_eq!(
        world.wait_replies(read, now_ns() + LOST),
        ReplyWake::Replies,
        "a reply beyond the count (a hung agent back) is"
    );
}

#[test]
fn an_agent_dead_mid_tick_is_not_waited_for() {
    let (mut world, _agent, _, seen) = two_of_three("fewer");
    world.expect_fewer();
    assert_eq!(world.wait_replies(seen, now_ns() + LOST), ReplyWake::Replies, "two of the two still expected");
}

#[test]
fn a_short_count_ends_at_the_deadline() {
    let name = run("short");
    let mut world = WakeWorld::create(&name, 2, 2, &[]).expect("created");
    let mut agent = WakeAgent::open(&name, 0, 2).expect("opened");
    let g = begin(&mut world, 0, 2);
    agent.replied(g);
    let seen = world.replies_seen();
    let deadline = now_ns() + 20_000_000;
    assert_eq!(world.wait_replies(seen, deadline), ReplyWake::TimedOut, "one agent never replied");
    assert!(now_ns() >= deadline);
}

/// 64 agents in two waves of 32, thousands of ticks, each tick started only
/// when every reply is in: a single lost wake-up (of an agent or of the
/// world) stalls a tick until [`LOST`] and fails the test.
#[test]
fn no_wake_up_is_lost_over_thousands_of_ticks_at_64_agents() {
    const AGENTS: usize = 64;
    const TICKS: u32 = 5_000;
    let name = run("storm");
    let mut world = WakeWorld::create(&name, AGENTS, AGENTS / 2, &[]).expect("created");
    let handled: Arc<Vec<AtomicU32>> = Arc::new((0..AGENTS).map(|_| AtomicU32::new(0)).collect());
    let lost = Arc::new(AtomicBool::new(false));
    let agents: Vec<_> = (0..AGENTS)
        .map(|i| {
            let (handled, lost, agent) =
                (Arc::clone(&handled), Arc::clone(&lost), WakeAgent::open(&name, i, AGENTS).expect("opened"));
            let seen = agent.generation();
            std::thread::spawn(move || agent_loop(agent, seen, &handled[i], &lost))
        })
        .collect();
    for tick in 1..=TICKS {
        let g = begin(&mut world, u64::from(tick), AGENTS);
        assert_eq!(g, tick + 1);
        loop {
            let seen = world.replies_seen();
            if handled.iter().all(|h| h.load(Ordering::Acquire) == g) {
                break;
            }
            assert_ne!(
                world.wait_replies(seen, now_ns() + LOST),
                ReplyWake::TimedOut,
                "tick {tick}: the world's wake-up was lost"
            );
        }
    }
    drop(world);
    for a in agents {
        a.join().expect("an agent thread");
    }
    assert!(!lost.load(Ordering::Acquire), "an agent's wake-up was lost");
}

/// An agent, from the generation it saw when it joined: handle each new tick (the stand-in for reading the sample and
/// publishing the command), then count itself in.
fn agent_loop(mut agent: WakeAgent, mut seen: u32, handled: &AtomicU32, lost: &AtomicBool) {
    loop {
        match agent.wait_tick(seen, now_ns() + LOST) {
            TickWake::Tick(g) => {
                handled.store(g, Ordering::Release);
                agent.replied(g);
                seen = g;
            }
            TickWake::Corrupt(Corrupt::Closed) => return,
            TickWake::TimedOut | TickWake::Corrupt(_) => {
                lost.store(true, Ordering::Release);
                return;
            }
            TickWake::Interrupted => {}
        }
    }
}

/// A tick's sample and command through the slots: each side takes the
/// other's value once, its own slot only, and a value written while the
/// reader had already taken one is the newer one.
#[test]
fn samples_and_commands_travel_in_the_slots() {
    use crate::messages::{Command, CommandStatus, Sensing};
    let name = run("slots");
    let world = WakeWorld::create(&name, 3, 3, &[]).expect("created");
    let mut agent1 = WakeAgent::open(&name, 1, 3).expect("opened");
    let mut agent2 = WakeAgent::open(&name, 2, 3).expect("opened");
    let mut s = Sensing::stop(11);
    s.tick = 5;
    world.write_sensing(1, &s);
    let mut into = Sensing::stop(0);
    assert!(!agent2.read_sensing(&mut into), "agent 2's slot holds nothing");
    assert!(agent1.read_sensing(&mut into));
    assert_eq!((into.tick, into.hash), (5, 11));
    assert!(!agent1.read_sensing(&mut into), "taken once");
    agent1.write_command(&Command::from_pid(5, 11, CommandStatus::Ok, 4242));
    let mut taken = 0;
    let c = world.read_command(1, &mut taken).expect("agent 1's command");
    assert_eq!((c.tick, c.pid), (5, 4242));
    assert!(world.read_command(1, &mut taken).is_none(), "taken once");
    assert!(world.read_command(2, &mut 0).is_none(), "agent 2 wrote nothing");
    agent1.write_command(&Command::from_pid(6, 11, CommandStatus::Ok, 4242));
    agent1.write_command(&Command::from_pid(7, 11, CommandStatus::Ok, 4242));
    assert_eq!(world.read_command(1, &mut taken).map(|c| c.tick), Some(7), "the newest");
    world.clear_slot(1);
    assert!(world.read_command(1, &mut 0).is_none(), "a cleared slot holds nothing for the next process");
}

/// The waves: the agents below the split in up to seven chunks of
/// consecutive ids, the rest in the last wave; no wave but an empty one is
/// skipped.
#[test]
fn agents_below_the_split_wake_in_chunks() {
    let table: [(usize, usize, usize); 9] = [
        (0, 128, 0),
        (18, 128, 0),
        (19, 128, 1),
        (127, 128, 6),
        (128, 128, 7),
        (0, 1, 0),
        (2, 3, 2),
        (3, 3, 7),
        (5, 0, 7),
    ];
    for (id, split, wave) in table {
        assert_eq!(wave_of(id, split), wave, "agent {id}, split {split}");
    }
    for split in [0, 1, 3, 7, 8, 64, 75, 1024] {
        for n in [split, split + 1, split + 53] {
            let used: std::collections::BTreeSet<usize> = (0..n).map(|i| wave_of(i, split)).collect();
            let said: std::collections::BTreeSet<usize> = (0..WAVES).filter(|&w| populated(w, split, n)).collect();
            assert_eq!(used, said, "split {split} of {n}");
        }
    }
}

/// Three agents of one wave, each a thread with its own mapping, asleep on
/// the wave's word (each thread's state in /proc is `S` before this
/// returns, so the test does not depend on the machine's speed). Each
/// thread answers what its one wait returned.
fn asleep_in_one_wave(name: &RunName) -> Vec<std::thread::JoinHandle<TickWake>> {
    (0..3)
        .map(|id| {
            let (tx, rx) = std::sync::mpsc::channel();
            let name = name.clone();
            let t = std::thread::spawn(move || {
                let mut agent = WakeAgent::open(&name, id, 3).expect("opened");
                let seen = agent.generation();
                // SAFETY: gettid takes no arguments and cannot fail.
                tx.send(unsafe { libc::gettid() }).expect("the test waits");
                agent.wait_tick(seen, now_ns() + LOST)
            });
            let stat = format!("/proc/self/task/{}/stat", rx.recv().expect("a tid"));
            let asleep = || {
                std::fs::read_to_string(&stat)
                    .is_ok_and(|s| s.rsplit(')').next().is_some_and(|f| f.trim_start().starts_with('S')))
            };
            let until = now_ns() + LOST;
            while !asleep() {
                assert!(now_ns() < until, "agent {id} never slept");
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            t
        })
        .collect()
}

/// The world wakes one agent of a wave; the first to see the tick wakes
/// the others (its baton), so all three start, and the world has nobody
/// left to nudge.
#[test]
fn the_first_agent_of_a_wave_wakes_the_others() {
    let name = run("baton");
    let mut world = WakeWorld::create(&name, 3, 0, &[]).expect("created");
    let agents = asleep_in_one_wave(&name);
    let g = begin(&mut world, 0, 3);
    for (i, a) in agents.into_iter().enumerate() {
        assert_eq!(a.join().expect("the agent ran"), TickWake::Tick(g), "agent {i} woke for the tick");
    }
    assert_eq!(world.nudge(), 0, "the wave woke itself");
}

/// The agent that took the wave's baton stopped before its wake-up call
/// (the baton is moved here by hand, as that agent would have): the one
/// agent the world woke does not wake the others, and the world's nudge
/// does, waking only those still asleep on the previous tick.
#[test]
fn a_stopped_waker_leaves_its_wave_to_the_worlds_nudge() {
    let name = run("nudge");
    let mut world = WakeWorld::create(&name, 3, 0, &[]).expect("created");
    let mut agents = asleep_in_one_wave(&name);
    let g = world.prepare(0, 3).expect("a sound segment");
    let at = std::mem::offset_of!(segment::Words, baton) + (WAVES - 1) * 64;
    let file = std::fs::OpenOptions::new().write(true).open(path(&name)).expect("the segment");
    std::os::unix::fs::FileExt::write_all_at(&file, &g.to_le_bytes(), at as u64).expect("written");
    world.start();
    let deadline = now_ns() + LOST;
    while !agents.iter().any(std::thread::JoinHandle::is_finished) {
        assert!(now_ns() < deadline, "the world's wake-up was lost");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let woken = agents.iter().position(std::thread::JoinHandle::is_finished).expect("one woke");
    assert_eq!(agents.remove(woken).join().expect("ran"), TickWake::Tick(g));
    assert!(agents.iter().all(|a| !a.is_finished()), "the others wait for a waker");
    assert_eq!(world.nudge(), 2, "the nudge wakes the two still asleep");
    for a in agents {
        assert_eq!(a.join().expect("ran"), TickWake::Tick(g));
    }
    assert_eq!(world.nudge(), 0, "and nobody twice");
}
