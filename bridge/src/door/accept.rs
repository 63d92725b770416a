//! Host A's door: accepts on `tls/HOST:PORT` within the places of
//! [`super::crowd`] (per address, proving and proven apart); each must
//! finish mutual TLS within [`HANDSHAKE`] with a certificate of the link's
//! authority, whose common name says where it goes: a join's to the join
//! session's socket, a watcher's to the watchers' one; anything else is
//! refused, counted ([`crate::refused`]) and, the first [`LOGGED`] times,
//! said on stderr.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

use tokio::net::{TcpListener, TcpStream, UnixStream};
use tokio_rustls::TlsAcceptor;

use super::crowd::{Crowd, Place};
use super::{Door, DoorError, HANDSHAKE, LOGGED, MAX_CONNECTIONS, PER_ADDRESS, PROVEN_PER_ADDRESS, carry, config};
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

async fn accept_loop(listener: TcpListener, acceptor: TlsAcceptor, targets: Arc<Targets>) {
    let crowd = Crowd::default();
    loop {
        let Ok((tcp, peer)) = listener.accept().await else {
            // Out of descriptors, say: wait a little rather than spin.
            tokio::time::sleep(std::time::Duration::from_millis(10)).await;
            continue;
        };
        let Some(place) = crowd.enter(peer.ip()) else {
            refuse(
                peer,
                &format!("more than {PER_ADDRESS} connections from this address (or {MAX_CONNECTIONS} in all)"),
            );
            continue;
        };
        let (acceptor, targets) = (acceptor.clone(), targets.clone());
        tokio::spawn(async move {
            if let Err(why) = admit(tcp, place, &acceptor, &targets).await {
                refuse(peer, &why);
            }
        });
    }
}

/// Proves the connection and joins it to its session's socket until either
/// side closes; `Err` is why it was refused.
async fn admit(tcp: TcpStream, mut place: Place, acceptor: &TlsAcceptor, targets: &Targets) -> Result<(), String> {
    let _ = tcp.set_nodelay(true);
    carry::keepalive(&tcp);
    let tls = match tokio::time::timeout(HANDSHAKE, acceptor.accept(tcp)).await {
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
    if !place.prove() {
        return Err(format!("more than {PROVEN_PER_ADDRESS} proven connections from this address"));
    }
    let local = UnixStream::connect(target).await.map_err(|e| format!("{}: {e}", target.display()))?;
    carry::both_ways(tls, local).await;
    Ok(())
}

fn refuse(peer: SocketAddr, why: &str) {
    if crate::refused::connection() < LOGGED {
        eprintln!("safeswarm-bridge: refused a connection from {peer}: {why}");
    }
}
