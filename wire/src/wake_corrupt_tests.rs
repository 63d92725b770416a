//! A hostile wake segment: every word another process of the same user can
//! write, and the file shrunk under its mappings. Each case ends in a
//! [`Corrupt`] both sides report (then they go on over the events path),
//! never a crash, a hang or a spin.

use super::segment::{SLOTS_AT, len};
use super::slots::SLOT_LEN;
use super::*;
use safeswarm_os::clock::now_ns;
use std::os::unix::fs::FileExt;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A deadline far enough away that reaching it means a hang [ns].
const LOST: u64 = 10_000_000_000;

/// Where the words are [bytes from the start of the file].
const MAGIC_AT: u64 = 0;
const AGENTS_AT: u64 = 8;
const SPLIT_AT: u64 = 12;
const TICK0_AT: u64 = 64;
const REPLIES_AT: u64 = 64 + WAVES as u64 * 64;

fn run(tag: &str) -> RunName {
    RunName::new(&format!("wakec{tag}{}", std::process::id())).expect("a valid name")
}

/// Writes `bytes` at `offset` of the run's segment file, as another
/// process would (through the file, not this process's mapping).
fn poke(name: &RunName, offset: u64, bytes: &[u8]) {
    let f = std::fs::OpenOptions::new().write(true).open(path(name)).expect("the segment");
    f.write_all_at(bytes, offset).expect("written");
}

/// A world of 4 agents split at 2 and agent 0's side, tick 0 started.
fn pair(tag: &str) -> (RunName, WakeWorld, WakeAgent, u32) {
    let name = run(tag);
    let mut world = WakeWorld::create(&name, 4, 2, &[]).expect("created");
    let agent = WakeAgent::open(&name, 0, 4).expect("opened");
    let g = world.prepare(0, 4).expect("a sound segment");
    world.start();
    (name, world, agent, g)
}

/// The sizes docs/runtime.md §18 and tests/wake_hostile.rs give.
#[test]
fn the_words_are_1216_bytes_and_a_slot_4160() {
    assert_eq!(SLOTS_AT, 1216);
    assert_eq!(SLOT_LEN, 4160);
    assert_eq!(len(8), 1216 + 8 * 4160);
    assert_eq!(REPLIES_AT, 576);
}

/// Random bytes over every slot, as another process of the user could
/// write them: each side copies whatever is there (a neighbour count past
/// the sample's room is cut to it), never crashes, and a copy is only
/// ever bytes for the caller's seal check to refuse.
#[test]
fn random_bytes_in_the_slots_are_copied_never_trusted() {
    let (name, world, mut agent, _) = pair("slots");
    let mut x = 0x9e37_79b9_7f4a_7c15_u64;
    let junk: Vec<u8> = (0..4 * SLOT_LEN)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect();
    let mut into = Box::new(crate::messages::Sensing::stop(1));
    let key = crate::auth::Key::from_bytes([7; crate::auth::KEY_LEN]);
    for round in 0..4u8 {
        let mut bytes = junk.clone();
        // Even sequence words (whole values) in some rounds, odd in others.
        bytes.iter_mut().step_by(64).for_each(|b| *b = round);
        poke(&name, SLOTS_AT as u64, &bytes);
        let whole = round % 2 == 0;
        assert_eq!(agent.read_sensing(&mut into), whole, "round {round}: taken only when even and new");
        assert!(into.neighbors().count() <= safeswarm_scenario::capacity::MAX_NEIGHBORS, "the copy stays in its room");
        assert!(!key.sealed_sensing(&into), "round {round}: a copy of junk is refused by the seal check");
        for i in 0..4 {
            let c = world.read_command(i, &mut 0);
            assert_eq!(c.is_some(), whole, "round {round}, slot {i}");
            assert!(c.is_none_or(|c| key.mac(&c) != c.mac), "round {round}, slot {i}: refused by the seal check");
        }
    }
    assert!(world.read_command(4, &mut 0).is_none(), "no slot past the agents");
}

#[test]
fn every_changed_layout_word_is_found_by_both_sides() {
    let cases: [(&str, u64, &[u8], Corrupt); 4] = [
        ("magic", MAGIC_AT, b"garbage!", Corrupt::Magic),
        ("closed", MAGIC_AT, b"SSWWDONE", Corrupt::Closed),
        ("agents", AGENTS_AT, &7u32.to_le_bytes(), Corrupt::Layout),
        ("split", SPLIT_AT, &9u32.to_le_bytes(), Corrupt::Layout),
    ];
    for (tag, offset, bytes, expected) in cases {
        let (name, mut world, mut agent, g) = pair(tag);
        poke(&name, offset, bytes);
        assert_eq!(agent.wait_tick(g, now_ns() + LOST), TickWake::Corrupt(expected), "{tag}: the agent");
        assert_eq!(world.prepare(1, 4), Err(expected), "{tag}: the world, at the next tick");
        assert_eq!(world.wait_replies(0, now_ns() + LOST), ReplyWake::Corrupt(expected), "{tag}: asleep");
    }
}

#[test]
fn a_truncated_segment_is_found_not_fatal() {
    for regrow in [false, true] {
        let (name, mut world, mut agent, g) = pair(if regrow { "regrow" } else { "trunc" });
        let f = std::fs::OpenOptions::new().write(true).open(path(&name)).expect("the segment");
        f.set_len(0).expect("truncated");
        if regrow {
            f.set_len(len(4) as u64).expect("grown again: zero pages under the mappings");
        }
        let (shrunk, zeroed) = (Corrupt::Shrunk, Corrupt::Magic);
        let want = if regrow { zeroed } else { shrunk };
        assert_eq!(agent.wait_tick(g, now_ns() + LOST), TickWake::Corrupt(want), "regrow {regrow}");
        assert_eq!(world.prepare(1, 4), Err(want), "regrow {regrow}");
        agent.abandon();
        agent.replied(g);
        world.start();
        world.close();
    }
}

#[test]
fn a_segment_changed_before_it_is_opened_is_refused() {
    let cases: [(&str, u64, &[u8], &str); 3] = [
        ("omagic", MAGIC_AT, b"garbage!", "version"),
        ("oclosed", MAGIC_AT, b"SSWWDONE", "closed"),
        ("oagents", AGENTS_AT, &3u32.to_le_bytes(), "made for 3 agents"),
    ];
    for (tag, offset, bytes, rule) in cases {
        let name = run(tag);
        let _world = WakeWorld::create(&name, 4, 2, &[]).expect("created");
        poke(&name, offset, bytes);
        let Err(WakeError::Invalid { rule: got, .. }) = WakeAgent::open(&name, 0, 4) else { panic!("{tag}: opened") };
        assert!(got.contains(rule), "{tag}: {got}");
    }
    let name = run("osize");
    let _world = WakeWorld::create(&name, 4, 2, &[]).expect("created");
    poke(&name, len(4) as u64, &[1]);
    let Err(WakeError::Invalid { rule, .. }) = WakeAgent::open(&name, 0, 4) else { panic!("a grown file opened") };
    assert!(rule.contains("bytes"), "{rule}");
    assert!(matches!(WakeAgent::open(&run("absent"), 0, 4), Err(WakeError::File { .. })));
    let name = run("oid");
    let _world = WakeWorld::create(&name, 4, 2, &[]).expect("created");
    assert!(matches!(WakeAgent::open(&name, 4, 4), Err(WakeError::Invalid { .. })), "agent 4 of 4");
}

/// A tick word that changes again and again with no sample to answer
/// (garbage generations): the agent wakes at most [`AGENT_STORM`] times,
/// then calls it a storm, instead of spinning on it for the whole run.
#[test]
fn a_tick_word_that_keeps_changing_is_a_storm() {
    let (name, _world, mut agent, g) = pair("astorm");
    let mut seen = g;
    for i in 0..AGENT_STORM {
        poke(&name, TICK0_AT, &(0xdead_0000 + i).to_le_bytes());
        let TickWake::Tick(now) = agent.wait_tick(seen, now_ns() + LOST) else { panic!("wake-up {i}") };
        seen = now;
    }
    poke(&name, TICK0_AT, &0xbeef_u32.to_le_bytes());
    let storm = Corrupt::Storm { word: "tick", times: AGENT_STORM + 1 };
    assert_eq!(agent.wait_tick(seen, now_ns() + LOST), TickWake::Corrupt(storm));
}

/// A tick's reply is a real one: the storm count starts again.
#[test]
fn a_reply_between_wake_ups_is_no_storm() {
    let (_name, mut world, mut agent, _) = pair("nostorm");
    for tick in 1..=u64::from(AGENT_STORM) * 4 {
        let g = world.prepare(tick, 4).expect("a sound segment");
        world.start();
        assert_eq!(agent.wait_tick(generation_of(tick - 1), now_ns() + LOST), TickWake::Tick(g), "tick {tick}");
        agent.replied(g);
    }
}

/// A process that changes the reply word and wakes the world in a loop:
/// the world's wait ends as a storm, not at the far deadline and not
/// spinning through the whole tick.
#[test]
fn a_reply_word_that_keeps_waking_the_world_is_a_storm() {
    let (name, mut world, _agent, _) = pair("wstorm");
    let file = std::fs::File::options().read(true).write(true).open(path(&name)).expect("the segment");
    let hostile = segment::Mapping::new(&file, &path(&name), 4).expect("a second mapping");
    let stop = Arc::new(AtomicBool::new(false));
    let stopped = Arc::clone(&stop);
    let scribbler = std::thread::spawn(move || {
        let mut v = 0u32;
        while !stopped.load(Ordering::Acquire) {
            v = v.wrapping_add(1);
            poke(&name, REPLIES_AT, &(v | 0x8000_0000).to_le_bytes());
            crate::futex::wake_all(&hostile.words().replies.0);
            std::thread::sleep(std::time::Duration::from_micros(200));
        }
    });
    let start = now_ns();
    let got = world.wait_replies(0, start + LOST);
    stop.store(true, Ordering::Release);
    scribbler.join().expect("the scribbler");
    assert!(matches!(got, ReplyWake::Corrupt(Corrupt::Storm { word: "reply", .. })), "{got:?}");
    assert!(now_ns() < start + LOST, "ended by the storm rule, not the deadline");
}

/// Garbage in the expected count and the reply word: a reply wakes the
/// world early or not at all, and the world's wait still ends at its
/// deadline.
#[test]
fn garbage_counts_end_at_the_deadline() {
    let (name, mut world, mut agent, g) = pair("count");
    poke(&name, REPLIES_AT, &u32::MAX.to_le_bytes());
    agent.replied(g);
    let seen = world.replies_seen();
    let deadline = now_ns() + 20_000_000;
    assert_eq!(world.wait_replies(seen, deadline), ReplyWake::TimedOut);
    assert!(now_ns() >= deadline);
}

/// An agent maps the words and its own slot only: another agent's slot is
/// not in its mapping (nor could a bad index reach past the file).
#[test]
fn an_agent_maps_its_own_slot_only() {
    let name = run("own");
    let _world = WakeWorld::create(&name, 4, 2, &[]).expect("created");
    let file = std::fs::File::options().read(true).write(true).open(path(&name)).expect("the segment");
    let map = segment::Mapping::for_agent(&file, &path(&name), 4, 2).expect("mapped");
    assert!(map.slot(2).is_some());
    for other in [0, 1, 3, 4, usize::MAX] {
        assert!(map.slot(other).is_none(), "slot {other}");
    }
    let whole = segment::Mapping::new(&file, &path(&name), 4).expect("mapped");
    assert!((0..4).all(|i| whole.slot(i).is_some()) && whole.slot(4).is_none());
}
