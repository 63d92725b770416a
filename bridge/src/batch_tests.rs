//! Hostile batches: truncated, oversized, of another host, naming an agent
//! of another host, with a forged tag; each is refused with its reason,
//! never a panic.

use safeswarm_control::AgentState;
use safeswarm_wire::messages::CommandStatus;

use super::*;

const B_AGENTS: [usize; 2] = [4, 5];
const C_AGENTS: [usize; 2] = [6, 7];

fn keys() -> (HostKey, HostKey) {
    (HostKey::new(&[1; HOST_KEY_LEN]), HostKey::new(&[2; HOST_KEY_LEN]))
}

fn commands(host: u32, agents: &[usize], key: &HostKey) -> Vec<u8> {
    let mut w = Writer::new(Kind::Commands, host, 0, agents.len());
    for (n, &i) in agents.iter().enumerate() {
        let st = Stamps { sent: 1, t1: 2, t2: 3, t3: 4 + n as u64 };
        w.command(i, st, &Command::from_pid(42, 7, CommandStatus::Ok, 0));
    }
    w.finish(key)
}

#[test]
fn batches_round_trip_byte_for_byte() {
    let (kb, _) = keys();
    let from = Origin { host: 1, key: &kb, agents: &B_AGENTS };
    let got = decode_commands(&commands(1, &B_AGENTS, &kb), &from).expect("decodes");
    assert_eq!(got.iter().map(|(i, st, _)| (*i, st.t3)).collect::<Vec<_>>(), [(4, 4), (5, 5)]);
    let c = Command::from_pid(42, 7, CommandStatus::Ok, 0);
    assert_eq!(bytes_of(&got[1].2), bytes_of(&c));
    let mut s = Sensing::new(9, 7, AgentState::default(), &[], None);
    s.mac = [3, 4];
    let mut w = Writer::new(Kind::Sensing, 1, 99, 1);
    w.sensing(5, &s);
    let (t1, got) = decode_sensing(&w.finish(&kb), &from).expect("decodes");
    assert_eq!((t1, got.len(), got[0].0), (99, 1, 5));
    assert_eq!(bytes_of(&got[0].1), bytes_of(&s));
}

#[test]
fn every_truncation_and_extension_is_refused_without_a_panic() {
    let (kb, _) = keys();
    let from = Origin { host: 1, key: &kb, agents: &B_AGENTS };
    let b = commands(1, &B_AGENTS, &kb);
    for n in 0..b.len() {
        let e = decode_commands(&b[..n], &from).expect_err("a truncated batch");
        assert!(matches!(e, BatchError::Truncated(_) | BatchError::Length { .. }), "{n} bytes: {e}");
    }
    let mut long = b.clone();
    long.push(0);
    assert!(matches!(decode_commands(&long, &from), Err(BatchError::Length { .. })));
    // A header that counts more entries than there are bytes, or too many.
    for count in [3u32, MAX_ENTRIES as u32 + 1, u32::MAX, 0] {
        let mut forged = b.clone();
        forged[12..16].copy_from_slice(&count.to_le_bytes());
        let e = decode_commands(&forged, &from).expect_err("a wrong count");
        assert!(matches!(e, BatchError::Length { .. } | BatchError::Count(_)), "count {count}: {e}");
    }
    // A megabyte of zeros, and of ones.
    for fill in [0u8, 0xff] {
        assert!(decode_commands(&vec![fill; 1 << 20], &from).is_err());
        assert!(decode_sensing(&vec![fill; 1 << 20], &from).is_err());
    }
}

#[test]
fn a_batch_of_another_host_or_naming_its_agents_is_refused() {
    let (kb, kc) = keys();
    let b_side = Origin { host: 1, key: &kb, agents: &B_AGENTS };
    // Host C's own batch, sent on host B's key expression.
    let e = decode_commands(&commands(2, &C_AGENTS, &kc), &b_side).expect_err("another host");
    assert_eq!(e, BatchError::WrongHost { key: 1, named: 2 });
    // Host C naming itself host B: the tag is not host B's key.
    assert_eq!(decode_commands(&commands(1, &C_AGENTS, &kc), &b_side).err(), Some(BatchError::Tag(1)));
    // Host B's key, but an agent host C holds: refused whole.
    let e = decode_commands(&commands(1, &[4, 6], &kb), &b_side).expect_err("a foreign agent");
    assert_eq!(e, BatchError::ForeignAgent { host: 1, agent: 6 });
    // One bit flipped anywhere past the header's framing fails the tag.
    let good = commands(1, &B_AGENTS, &kb);
    for at in [16, 24, 40, good.len() - 1] {
        let mut bad = good.clone();
        bad[at] ^= 1;
        assert!(decode_commands(&bad, &b_side).is_err(), "bit flipped at {at}");
    }
    // A sensing batch is not a command batch (and the other way round).
    let mut w = Writer::new(Kind::Sensing, 1, 0, 1);
    w.sensing(4, &Sensing::new(1, 7, AgentState::default(), &[], None));
    assert_eq!(decode_commands(&w.finish(&kb), &b_side).err(), Some(BatchError::NotBatch(Kind::Commands)));
    assert!(matches!(decode_sensing(&good, &b_side), Err(BatchError::NotBatch(Kind::Sensing))));
}

#[test]
fn random_bytes_never_panic() {
    let (kb, _) = keys();
    let from = Origin { host: 0, key: &kb, agents: &B_AGENTS };
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    for len in (0..4096).step_by(7) {
        let bytes: Vec<u8> = (0..len)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x as u8
            })
            .collect();
        assert!(decode_commands(&bytes, &from).is_err());
        assert!(decode_sensing(&bytes, &from).is_err());
    }
}
