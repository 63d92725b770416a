//! Which join holds which remote agents (host A's bridge): the first join
//! to ask for an agent takes it, identified by the nonce of its ask
//! ([`Ask`]); the same join asking again (its answer was lost) is answered
//! again; any other join asking for a taken agent is refused, as is one
//! asking for an agent that is not remote. A key leaves host A once, to
//! the one join that holds the agent. Each join is a host: numbered in the
//! order joins first came (0, 1, …), with a batch key of its own
//! ([`crate::batch`]) handed over with its agents' keys.

use std::collections::HashMap;

use safeswarm_wire::auth::Key;

use crate::batch::{HOST_KEY_LEN, HostKey};
use crate::wire::Ask;

/// Why a join was refused (sent back as the query's error).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    /// The ask is not valid JSON of an [`Ask`].
    #[error("the join's request is not valid: {0}")]
    Bad(String),
    /// An id is not one of the world's `--remote`.
    #[error("agent {0} is not remote on host A (its world runs --remote {1:?})")]
    NotRemote(usize, Vec<usize>),
    /// Another join holds these agents.
    #[error("agents {0:?} have already joined from another host (a second join of the same ids is refused)")]
    Taken(Vec<usize>),
    /// The system gave no randomness for the host's batch key.
    #[error("no randomness for the join's batch key")]
    NoRandom,
}

/// One joined host.
#[derive(Debug, Clone)]
pub struct Host {
    /// Its number (the order it first joined in).
    pub number: u32,
    /// Its batch key.
    pub key: [u8; HOST_KEY_LEN],
    /// The agents it holds, in the order it asked for them.
    pub agents: Vec<usize>,
    nonce: String,
}

impl Host {
    /// Its batch key, ready to tag and check.
    #[must_use]
    pub fn batch_key(&self) -> HostKey {
        HostKey::new(&self.key)
    }
}

/// What a join gets: its agents' keys, its host number and batch key.
#[derive(Debug, Clone)]
pub struct Claimed {
    /// `(id, key)` of each agent asked for.
    pub keys: Vec<(usize, Key)>,
    /// The host's number.
    pub host: u32,
    /// Its batch key.
    pub host_key: [u8; HOST_KEY_LEN],
}

/// The remote agents, their keys, and who holds them.
#[derive(Debug)]
pub struct Claims {
    keys: Vec<(usize, Key)>,
    held: HashMap<usize, String>,
    hosts: Vec<Host>,
}

impl Claims {
    /// The remote agents `ids` with their `keys` (same order), none held.
    #[must_use]
    pub fn new(ids: &[usize], keys: &[Key]) -> Self {
        Self { keys: ids.iter().copied().zip(keys.iter().copied()).collect(), held: HashMap::new(), hosts: Vec::new() }
    }

    /// Agents held by a join so far (it grows by each join).
    #[must_use]
    pub fn held(&self) -> usize {
        self.held.len()
    }

    /// The joined hosts so far.
    #[must_use]
    pub fn hosts(&self) -> &[Host] {
        &self.hosts
    }

    /// The remote ids.
    #[must_use]
    pub fn remote(&self) -> Vec<usize> {
        self.keys.iter().map(|(i, _)| *i).collect()
    }

    /// Gives the join of `payload` its agents' keys, or refuses it.
    ///
    /// # Errors
    /// The [`Refusal`].
    pub fn claim(&mut self, payload: &[u8]) -> Result<Claimed, Refusal> {
        let ask: Ask = serde_json::from_slice(payload).map_err(|e| Refusal::Bad(e.to_string()))?;
        if ask.nonce.len() != 32 || !ask.nonce.bytes().all(|b| b.is_ascii_hexdigit()) || ask.ids.is_empty() {
            return Err(Refusal::Bad("a nonce of 32 hex digits and at least one id are needed".into()));
        }
        let mut out = Vec::with_capacity(ask.ids.len());
        for &i in &ask.ids {
            let k = self.keys.iter().find(|(j, _)| *j == i).ok_or_else(|| Refusal::NotRemote(i, self.remote()))?;
            out.push(*k);
        }
        let taken: Vec<usize> =
            ask.ids.iter().copied().filter(|i| self.held.get(i).is_some_and(|n| *n != ask.nonce)).collect();
        if !taken.is_empty() {
            return Err(Refusal::Taken(taken));
        }
        let h = match self.hosts.iter().position(|h| h.nonce == ask.nonce) {
            Some(h) => h,
            None => {
                let key = HostKey::generate().ok_or(Refusal::NoRandom)?;
                let number = self.hosts.len() as u32;
                self.hosts.push(Host { number, key, agents: Vec::new(), nonce: ask.nonce.clone() });
                self.hosts.len() - 1
            }
        };
        let host = &mut self.hosts[h];
        for &i in &ask.ids {
            self.held.insert(i, ask.nonce.clone());
            if !host.agents.contains(&i) {
                host.agents.push(i);
            }
        }
        Ok(Claimed { keys: out, host: host.number, host_key: host.key })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ask(ids: &[usize], nonce: char) -> Vec<u8> {
        serde_json::to_vec(&Ask { ids: ids.to_vec(), nonce: nonce.to_string().repeat(32) }).expect("json")
    }

    #[test]
    fn a_nonce_is_32_hex_digits() {
        let mut c = Claims::new(&[1], &[Key::from_bytes([0; 16])]);
        assert!(matches!(c.claim(&ask(&[1], 'z')), Err(Refusal::Bad(_))));
        assert!(c.claim(&ask(&[1], 'f')).is_ok());
    }

    #[test]
    fn a_join_takes_its_agents_once_and_only_it_may_ask_again() {
        let keys: Vec<Key> = (0..4).map(|b| Key::from_bytes([b; 16])).collect();
        let mut c = Claims::new(&[4, 5, 6, 7], &keys);
        let got = c.claim(&ask(&[5, 4], 'a')).expect("first join").keys;
        assert_eq!(got.iter().map(|(i, k)| (*i, *k.bytes())).collect::<Vec<_>>(), [(5, [1; 16]), (4, [0; 16])]);
        // Table: (ask, nonce, expected).
        type Case<'a> = (&'a [usize], char, Result<Vec<usize>, Refusal>);
        let cases: [Case<'_>; 5] = [
            (&[4, 5], 'a', Ok(vec![4, 5])),
            (&[5, 6], 'b', Err(Refusal::Taken(vec![5]))),
            (&[6, 7], 'b', Ok(vec![6, 7])),
            (&[7], 'a', Err(Refusal::Taken(vec![7]))),
            (&[3], 'c', Err(Refusal::NotRemote(3, vec![4, 5, 6, 7]))),
        ];
        for (ids, n, want) in cases {
            let got = c.claim(&ask(ids, n)).map(|v| v.keys.iter().map(|(i, _)| *i).collect::<Vec<_>>());
            assert_eq!(got, want, "{ids:?} by {n}");
        }
        assert!(matches!(c.claim(b"not json"), Err(Refusal::Bad(_))));
        assert!(matches!(c.claim(&ask(&[], 'd')), Err(Refusal::Bad(_))));
        // Two hosts, numbered in the order they came, each with its own key.
        let h = c.hosts().to_vec();
        assert_eq!(
            h.iter().map(|h| (h.number, h.agents.clone())).collect::<Vec<_>>(),
            [(0, vec![5, 4]), (1, vec![6, 7])]
        );
        assert_ne!(h[0].key, h[1].key);
        let again = c.claim(&ask(&[4, 5], 'a')).expect("the same join again");
        assert_eq!((again.host, again.host_key), (0, h[0].key));
    }
}
