//! Host A's door: accepts on `tls/HOST:PORT`, at most [`PER_ADDRESS`]
//! connections per IP address and [`MAX_CONNECTIONS`] in all; each must
//! finish mutual TLS within [`HANDSHAKE`] with a certificate of the link's
//! authority, whose common name says where it goes: a join's to the join
//! session's socket, a watcher's to the watchers' one; anything else is
//! refused, counted ([`crate::refused`]) and, the first [`LOGGED`] times,
//! said on stderr.

use std::collections::HashMap;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use tokio::net::{TcpListener, TcpStream, UnixStream};
use tokio_rustls::TlsAcceptor;

use super::{Door, DoorError, HANDSHAKE, LOGGED, MAX_CONNECTIONS, PER_ADDRESS, config};
use crate::tls::{Role, Tls};

/// Where proven connections go.
#[derive(Debug, Clone)]
pub struct Targets {
    /// The join session's unix socket.
    pub join: PathBuf,
    /// The watchers' session's unix socket.
    pub watch: PathBuf,
}

/// Opens host A's door on `addr` (`HOST:PORT`).
///
/// # Errors
/// The address cannot be bound, or the certificates make no configuration.
pub fn open(addr: &str, tls: &Tls, targets: Targets) -> Result<Door, DoorError> {
    let net = |source| DoorError::Net { what: "--listen", addr: addr.to_owned(), source };
    let listener = std::net::TcpListener::bind(addr).map_err(net)?;
    listener.set_nonblocking(true).map_err(net)?;
    let acceptor = TlsAcceptor::from(config::server(tls)?);
    let door = Door::new("--listen")?;
    let h = door.handle();
    let listener = h.block_on(async { TcpListener::from_std(listener) }).map_err(net)?;
    h.spawn(accept_loop(listener, acceptor, Arc::new(targets)));
    Ok(door)
}

/// Connections at once, per address and in all.
#[derive(Default)]
struct Crowd {
    per: HashMap<IpAddr, usize>,
    all: usize,
}

/// One place in the crowd, given back on drop.
struct Place(Arc<Mutex<Crowd>>, IpAddr);

impl Drop for Place {
    fn drop(&mut self) {
        if let Ok(mut c) = self.0.lock() {
            c.all -= 1;
            if let Some(n) = c.per.get_mut(&self.1) {
                *n -= 1;
                if *n == 0 {
                    c.per.remove(&self.1);
                }
            }
        }
    }
}

fn take(crowd: &Arc<Mutex<Crowd>>, ip: IpAddr) -> Option<Place> {
    let mut c = crowd.lock().ok()?;
    let n = c.per.get(&ip).copied().unwrap_or(0);
    if n >= PER_ADDRESS || c.all >= MAX_CONNECTIONS {
        return None;
    }
    c.per.insert(ip, n + 1);
    c.all += 1;
    Some(Place(crowd.clone(), ip))
}

async fn accept_loop(listener: TcpListener, acceptor: TlsAcceptor, targets: Arc<Targets>) {
    let crowd = Arc::new(Mutex::new(Crowd::default()));
    loop {
        let Ok((tcp, peer)) = listener.accept().await else {
            // Out of descriptors, say: wait a little rather than spin.
            tokio::time::sleep(std::time::Duration::from_millis(10)).await;
            continue;
        };
        let Some(place) = take(&crowd, peer.ip()) else {
            refuse(
                peer,
                &format!("more than {PER_ADDRESS} connections from this address (or {MAX_CONNECTIONS} in all)"),
            );
            continue;
        };
        let (acceptor, targets) = (acceptor.clone(), targets.clone());
        tokio::spawn(async move {
            let _place = place;
            if let Err(why) = admit(tcp, peer, &acceptor, &targets).await {
                refuse(peer, &why);
            }
        });
    }
}

/// Proves the connection and joins it to its session's socket until either
/// side closes; `Err` is why it was refused.
async fn admit(tcp: TcpStream, peer: SocketAddr, acceptor: &TlsAcceptor, targets: &Targets) -> Result<(), String> {
    let _ = tcp.set_nodelay(true);
    let mut tls = match tokio::time::timeout(HANDSHAKE, acceptor.accept(tcp)).await {
        Ok(Ok(s)) => s,
        Ok(Err(e)) => return Err(format!("TLS handshake failed: {e}")),
        Err(_) => return Err(format!("no TLS handshake within {HANDSHAKE:?}")),
    };
    let cn = config::common_name(tls.get_ref().1.peer_certificates());
    let target = match cn.as_deref() {
        Some(n) if n == Role::Join.common_name() => &targets.join,
        Some(n) if n == Role::Watch.common_name() => &targets.watch,
        other => return Err(format!("a certificate of the link's authority with no side's role ({other:?})")),
    };
    let mut local = UnixStream::connect(target).await.map_err(|e| format!("{}: {e}", target.display()))?;
    let _ = tokio::io::copy_bidirectional(&mut tls, &mut local).await;
    let _ = peer;
    Ok(())
}

fn refuse(peer: SocketAddr, why: &str) {
    if crate::refused::connection() < LOGGED {
        eprintln!("safeswarm-bridge: refused a connection from {peer}: {why}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_address_holds_at_most_its_share_and_gets_it_back() {
        let crowd = Arc::new(Mutex::new(Crowd::default()));
        let (a, b): (IpAddr, IpAddr) = ("10.0.0.1".parse().expect("ip"), "10.0.0.2".parse().expect("ip"));
        let held: Vec<Place> = (0..PER_ADDRESS).map(|_| take(&crowd, a).expect("a place")).collect();
        assert!(take(&crowd, a).is_none(), "a ninth from one address");
        let other = take(&crowd, b).expect("another address still gets in");
        drop(held);
        assert!(take(&crowd, a).is_some(), "places come back when connections end");
        drop(other);
        assert_eq!(crowd.lock().expect("lock").all, 0);
    }
}
