//! Which join holds which remote agents (host A's bridge): the first join
//! to ask for an agent takes it, identified by the nonce of its ask
//! ([`Ask`]); the same join asking again (its answer was lost) is answered
//! again; any other join asking for a taken agent is refused, as is one
//! asking for an agent that is not remote. A key leaves host A once, to
//! the one join that holds the agent.

use std::collections::HashMap;

use safeswarm_wire::auth::Key;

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
}

/// The remote agents, their keys, and who holds them.
#[derive(Debug)]
pub struct Claims {
    keys: Vec<(usize, Key)>,
    held: HashMap<usize, String>,
}

impl Claims {
    /// The remote agents `ids` with their `keys` (same order), none held.
    #[must_use]
    pub fn new(ids: &[usize], keys: &[Key]) -> Self {
        Self { keys: ids.iter().copied().zip(keys.iter().copied()).collect(), held: HashMap::new() }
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
    pub fn claim(&mut self, payload: &[u8]) -> Result<Vec<(usize, Key)>, Refusal> {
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
        for &i in &ask.ids {
            self.held.insert(i, ask.nonce.clone());
        }
        Ok(out)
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
        let got = c.claim(&ask(&[5, 4], 'a')).expect("first join");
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
            let got = c.claim(&ask(ids, n)).map(|v| v.iter().map(|(i, _)| *i).collect::<Vec<_>>());
            assert_eq!(got, want, "{ids:?} by {n}");
        }
        assert!(matches!(c.claim(b"not json"), Err(Refusal::Bad(_))));
        assert!(matches!(c.claim(&ask(&[], 'd')), Err(Refusal::Bad(_))));
    }
}
