//! A refused connection gets its 503 and a clean end. Closing a socket
//! whose request was never read makes the kernel answer with a reset,
//! which throws away the 503 still on its way (the browser sees "connection
//! reset", not "too many browsers"), and a request written after the close
//! fails with a broken pipe. So the accept loop writes the 503 and shuts its
//! side, without waiting, and hands the socket to one closer thread that
//! reads the client's request away until the client closes or [`LINGER`]
//! has passed since the refusal. The closer holds at most [`QUEUE`] sockets
//! waiting; past that a refused socket is closed at once (a flood gets
//! resets, the server stays bounded).

use std::io::{ErrorKind, Read, Write};
use std::net::{Shutdown, TcpStream};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::time::{Duration, Instant};

/// Longest a refused socket is kept open for its client's request (500 ms).
pub const LINGER: Duration = Duration::from_millis(500);
/// Refused sockets the closer holds at most.
pub const QUEUE: usize = 64;

const BUSY: &[u8] = b"HTTP/1.1 503 Service Unavailable\r\nContent-Type: text/plain\r\nContent-Length: 18\r\nConnection: close\r\n\r\ntoo many browsers\n";

/// The accept loop's side of the closer thread.
#[derive(Debug)]
pub struct Refusals {
    closer: SyncSender<(TcpStream, Instant)>,
}

impl Refusals {
    /// Starts the closer thread.
    ///
    /// # Errors
    /// The thread cannot be spawned.
    pub fn start() -> std::io::Result<Self> {
        let (closer, waiting) = sync_channel(QUEUE);
        std::thread::Builder::new().name("web-refuse".into()).spawn(move || close_all(&waiting))?;
        Ok(Self { closer })
    }

    /// 503 to `stream` without waiting, then its end (see the module).
    pub fn refuse(&self, mut stream: TcpStream) {
        let _ = stream.set_nonblocking(true);
        let _ = stream.write_all(BUSY);
        let _ = stream.shutdown(Shutdown::Write);
        let _ = self.closer.try_send((stream, Instant::now()));
    }
}

/// The closer thread: each socket until its client closes or its linger ends.
fn close_all(waiting: &Receiver<(TcpStream, Instant)>) {
    while let Ok((stream, refused)) = waiting.recv() {
        drain(stream, refused + LINGER);
    }
}

/// Reads `stream` away until its end, an error or `until`.
fn drain(mut stream: TcpStream, until: Instant) {
    if stream.set_nonblocking(false).is_err() {
        return;
    }
    let mut sink = [0u8; 1024];
    loop {
        let left = until.saturating_duration_since(Instant::now());
        if left.is_zero() || stream.set_read_timeout(Some(left)).is_err() {
            return;
        }
        match stream.read(&mut sink) {
            Ok(0) => return,
            Ok(_) => {}
            // A time-out (possibly a tick early) or a signal: the deadline
            // above decides.
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted) => {}
            Err(_) => return,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::{BufRead, BufReader};
    use std::net::TcpListener;

    fn pair() -> (TcpStream, TcpStream) {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bound");
        let client = TcpStream::connect(listener.local_addr().expect("addr")).expect("connects");
        let (server, _) = listener.accept().expect("accepted");
        (client, server)
    }

    #[test]
    fn a_request_written_after_the_refusal_is_taken_and_the_503_arrives_whole() {
        let refusals = Refusals::start().expect("closer");
        let (mut client, server) = pair();
        refusals.refuse(server);
        // Written after the server has answered and shut its side: with a
        // plain close this is the broken pipe, or the reset that eats the 503.
        std::thread::sleep(Duration::from_millis(50));
        for piece in ["GET ", "/", " HTTP/1.1\r\n", "Host: x\r\n\r\n"] {
            client.write_all(piece.as_bytes()).expect("the request is taken");
        }
        client.set_read_timeout(Some(Duration::from_secs(10))).expect("timeout");
        let mut answer = String::new();
        BufReader::new(client).read_to_string(&mut answer).expect("the answer and its end, no reset");
        assert_eq!(answer.as_bytes(), BUSY);
    }

    #[test]
    fn a_client_that_never_closes_is_let_go_after_the_linger() {
        let refusals = Refusals::start().expect("closer");
        let (client, server) = pair();
        let refused = Instant::now();
        refusals.refuse(server);
        client.set_read_timeout(Some(Duration::from_secs(10))).expect("timeout");
        let mut reader = BufReader::new(&client);
        let mut status = String::new();
        reader.read_line(&mut status).expect("the status line");
        assert!(status.starts_with("HTTP/1.1 503"), "{status}");
        // The client keeps its side open: the end of the 503 comes from the
        // server (its write side was shut at once), and the socket itself is
        // let go after the linger, not before: a write then fails.
        let mut rest = Vec::new();
        reader.read_to_end(&mut rest).expect("the end of the 503");
        let mut w = &client;
        let gone = (0..1000).find(|_| {
            std::thread::sleep(Duration::from_millis(10));
            w.write_all(b"x").is_err()
        });
        assert!(gone.is_some(), "the closer let the socket go within 10 s");
        assert!(refused.elapsed() >= LINGER, "not before its linger: {:?}", refused.elapsed());
    }
}
