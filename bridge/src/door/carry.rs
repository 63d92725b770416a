//! Carrying one connection both ways, in one task: bytes each way until
//! one side ends, then the other gets [`LINGER`] to end too, so a peer that
//! closes only half (or stops reading) cannot hold a place; carried TCP
//! connections have keepalive ([`KEEPALIVE_IDLE_S`]), so a peer that
//! vanished is noticed.

use std::os::fd::AsRawFd;

use tokio::io::{AsyncRead, AsyncWrite};

use super::{KEEPALIVE_IDLE_S, LINGER};

/// Copies `a` ⇄ `b` until both directions ended, or one did and [`LINGER`]
/// passed.
pub async fn both_ways<A, B>(a: A, b: B)
where
    A: AsyncRead + AsyncWrite + Unpin,
    B: AsyncRead + AsyncWrite + Unpin,
{
    let (mut ar, mut aw) = tokio::io::split(a);
    let (mut br, mut bw) = tokio::io::split(b);
    let up = async {
        let _ = tokio::io::copy(&mut ar, &mut bw).await;
        let _ = tokio::io::AsyncWriteExt::shutdown(&mut bw).await;
    };
    let down = async {
        let _ = tokio::io::copy(&mut br, &mut aw).await;
        let _ = tokio::io::AsyncWriteExt::shutdown(&mut aw).await;
    };
    tokio::pin!(up, down);
    tokio::select! {
        () = &mut up => { let _ = tokio::time::timeout(LINGER, down).await; }
        () = &mut down => { let _ = tokio::time::timeout(LINGER, up).await; }
    }
}

/// TCP keepalive on `s`: after [`KEEPALIVE_IDLE_S`] of silence, a probe
/// every 5 s, 3 unanswered end the connection.
pub fn keepalive(s: &tokio::net::TcpStream) {
    let fd = s.as_raw_fd();
    let set = |level: i32, name: i32, v: i32| {
        // SAFETY: setsockopt on a live socket with a pointer to an int of its size.
        unsafe {
            libc::setsockopt(fd, level, name, (&raw const v).cast(), size_of::<i32>() as libc::socklen_t);
        }
    };
    set(libc::SOL_SOCKET, libc::SO_KEEPALIVE, 1);
    set(libc::IPPROTO_TCP, libc::TCP_KEEPIDLE, KEEPALIVE_IDLE_S);
    set(libc::IPPROTO_TCP, libc::TCP_KEEPINTVL, 5);
    set(libc::IPPROTO_TCP, libc::TCP_KEEPCNT, 3);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_peer_that_closes_only_half_is_let_go_after_the_linger() {
        let rt = tokio::runtime::Builder::new_current_thread().enable_time().build().expect("runtime");
        rt.block_on(async {
            let (a, mut a_peer) = tokio::io::duplex(64);
            let (b, _b_peer) = tokio::io::duplex(64);
            // a's peer says its last word and closes its writing half; b's
            // peer never closes anything.
            tokio::io::AsyncWriteExt::write_all(&mut a_peer, b"bye").await.expect("write");
            tokio::io::AsyncWriteExt::shutdown(&mut a_peer).await.expect("shutdown");
            let t = tokio::time::Instant::now();
            tokio::time::timeout(LINGER * 3, both_ways(a, b)).await.expect("both_ways ends after the linger");
            assert!(t.elapsed() >= LINGER, "it gave the other direction its linger first");
        });
    }
}
