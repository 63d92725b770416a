//! Who holds the door's places: connections still proving themselves, at
//! most [`PER_ADDRESS`] per address, and proven ones, at most
//! [`PROVEN_PER_ADDRESS`] per address and counted apart, within
//! [`MAX_CONNECTIONS`] in all. An IPv6 address counts by its /64 (one
//! host usually holds a whole /64).

use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::{Arc, Mutex};

use super::{MAX_CONNECTIONS, PER_ADDRESS, PROVEN_PER_ADDRESS};

/// The address a connection counts under.
#[must_use]
pub fn group(ip: IpAddr) -> IpAddr {
    match ip {
        IpAddr::V4(_) => ip,
        IpAddr::V6(v6) => match v6.to_ipv4_mapped() {
            Some(v4) => IpAddr::V4(v4),
            None => {
                let s = v6.segments();
                IpAddr::V6(std::net::Ipv6Addr::new(s[0], s[1], s[2], s[3], 0, 0, 0, 0))
            }
        },
    }
}

#[derive(Default)]
struct Counts {
    /// Per address: (proving, proven).
    per: HashMap<IpAddr, (usize, usize)>,
    all: usize,
}

/// The places of one door.
#[derive(Clone, Default)]
pub struct Crowd(Arc<Mutex<Counts>>);

/// One place, given back on drop.
pub struct Place {
    crowd: Crowd,
    at: IpAddr,
    proven: bool,
}

impl Crowd {
    /// A place for a new connection from `ip`, if its address and the door
    /// have one.
    #[must_use]
    pub fn enter(&self, ip: IpAddr) -> Option<Place> {
        let at = group(ip);
        let mut c = self.0.lock().ok()?;
        if c.all >= MAX_CONNECTIONS || c.per.get(&at).is_some_and(|p| p.0 >= PER_ADDRESS) {
            return None;
        }
        c.per.entry(at).or_default().0 += 1;
        c.all += 1;
        Some(Place { crowd: self.clone(), at, proven: false })
    }

    /// Connections held now.
    #[must_use]
    pub fn held(&self) -> usize {
        self.0.lock().map_or(0, |c| c.all)
    }
}

impl Place {
    /// The connection proved itself: it moves to the proven places of its
    /// address, if one is free (else `false`: it must go).
    pub fn prove(&mut self) -> bool {
        let Ok(mut c) = self.crowd.0.lock() else { return false };
        let p = c.per.entry(self.at).or_default();
        if p.1 >= PROVEN_PER_ADDRESS {
            return false;
        }
        p.0 -= 1;
        p.1 += 1;
        self.proven = true;
        true
    }
}

impl Drop for Place {
    fn drop(&mut self) {
        let Ok(mut c) = self.crowd.0.lock() else { return };
        c.all -= 1;
        if let Some(p) = c.per.get_mut(&self.at) {
            if self.proven {
                p.1 -= 1;
            } else {
                p.0 -= 1;
            }
            if *p == (0, 0) {
                c.per.remove(&self.at);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ip(s: &str) -> IpAddr {
        s.parse().expect("an address")
    }

    #[test]
    fn strangers_of_one_address_hold_only_their_share_and_not_the_proven_places() {
        let crowd = Crowd::default();
        let proving: Vec<Place> = (0..PER_ADDRESS).map(|_| crowd.enter(ip("10.0.0.1")).expect("a place")).collect();
        assert!(crowd.enter(ip("10.0.0.1")).is_none(), "one more from that address");
        assert!(crowd.enter(ip("10.0.0.2")).is_some(), "another address still gets in");
        drop(proving);
        let mut a = crowd.enter(ip("10.0.0.1")).expect("places come back");
        assert!(a.prove());
        // A proven connection no longer counts against the strangers' share.
        let more: Vec<Place> = (0..PER_ADDRESS).map(|_| crowd.enter(ip("10.0.0.1")).expect("a place")).collect();
        assert_eq!(crowd.held(), 1 + PER_ADDRESS);
        drop((a, more));
        assert_eq!(crowd.held(), 0);
    }

    #[test]
    fn an_ipv6_address_counts_by_its_64_and_a_mapped_v4_as_v4() {
        assert_eq!(group(ip("2001:db8:1:2:aaaa::1")), group(ip("2001:db8:1:2:bbbb::9")));
        assert_ne!(group(ip("2001:db8:1:2::1")), group(ip("2001:db8:1:3::1")));
        assert_eq!(group(ip("::ffff:10.0.0.1")), ip("10.0.0.1"));
    }
}
