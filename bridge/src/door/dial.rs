//! Host B's door (and a watcher's): a unix socket in this user's private
//! directory that this bridge's Zenoh session connects to; each connection
//! is carried to host A's door over mutual TLS, host A's certificate
//! checked against the link's authority and the address dialled.

use std::path::Path;
use std::sync::Arc;

use rustls::pki_types::ServerName;
use tokio::net::{TcpStream, UnixListener, UnixStream};
use tokio_rustls::TlsConnector;

use super::{Door, DoorError, HANDSHAKE, config};
use crate::tls::{Role, Tls};

/// Opens the door at `socket` to host A's `endpoint` (`tls/HOST:PORT`).
///
/// # Errors
/// The socket cannot be made, the host is not a name or address, or the
/// certificates make no configuration.
pub fn open(endpoint: &str, tls: &Tls, socket: &Path) -> Result<Door, DoorError> {
    let (addr, host) = super::host_port(endpoint);
    let name = ServerName::try_from(host.clone())
        .map_err(|e| DoorError::Tls(format!("--connect {endpoint}: {host:?} is not a host name or address: {e}")))?;
    let connector = TlsConnector::from(config::client(tls)?);
    let mut door = Door::new("--connect")?;
    let net = |source| DoorError::Net { what: "--connect", addr: socket.display().to_string(), source };
    let _ = std::fs::remove_file(socket);
    let h = door.handle();
    let listener = h.block_on(async { UnixListener::bind(socket) }).map_err(net)?;
    door.socket = Some(socket.to_path_buf());
    h.spawn(dial_loop(listener, connector, Arc::new((addr, name))));
    Ok(door)
}

async fn dial_loop(listener: UnixListener, connector: TlsConnector, to: Arc<(String, ServerName<'static>)>) {
    loop {
        let Ok((local, _)) = listener.accept().await else {
            tokio::time::sleep(std::time::Duration::from_millis(10)).await;
            continue;
        };
        let (connector, to) = (connector.clone(), to.clone());
        tokio::spawn(async move {
            if let Err(why) = carry(local, &connector, &to.0, to.1.clone()).await {
                // Host A not there (yet): Zenoh retries; say it once in a while.
                if crate::refused::dial_failure().is_multiple_of(50) {
                    eprintln!("safeswarm-bridge: reaching host A at {}: {why}", to.0);
                }
            }
        });
    }
}

async fn carry(local: UnixStream, c: &TlsConnector, addr: &str, name: ServerName<'static>) -> Result<(), String> {
    let tcp = tokio::time::timeout(HANDSHAKE, TcpStream::connect(addr)).await;
    let tcp = tcp.map_err(|_| "no TCP connection within the handshake time".to_owned())?.map_err(|e| e.to_string())?;
    let _ = tcp.set_nodelay(true);
    super::carry::keepalive(&tcp);
    let tls = tokio::time::timeout(HANDSHAKE, c.connect(name, tcp)).await;
    let tls = tls.map_err(|_| "no TLS handshake in time".to_owned())?.map_err(|e| format!("TLS: {e}"))?;
    let cn = config::common_name(tls.get_ref().1.peer_certificates());
    if cn.as_deref() != Some(Role::World.common_name()) {
        return Err(format!("the peer's certificate is not host A's ({cn:?})"));
    }
    super::carry::both_ways(local, tls).await;
    Ok(())
}
