//! The command-line values of agents on other hosts (docs/runtime.md
//! §18), checked alike by `world run --listen
//! --remote`, `world join` and the bridge.

use std::path::{Path, PathBuf};

/// A bad endpoint or id list; the message names the flag and the rule.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct RemoteArgError(pub String);

/// Checks `tls/HOST:PORT` or `tcp/HOST:PORT` (HOST non-empty, PORT a
/// number 0–65535, no quotes).
///
/// # Errors
/// Anything else, naming `flag`.
pub fn check_endpoint(flag: &str, endpoint: &str) -> Result<(), RemoteArgError> {
    let bad = || RemoteArgError(format!("{flag} {endpoint:?}: expected tls/HOST:PORT (e.g. tls/10.231.0.1:7447)"));
    let rest = endpoint.strip_prefix("tls/").or_else(|| endpoint.strip_prefix("tcp/")).ok_or_else(bad)?;
    let (host, port) = rest.rsplit_once(':').ok_or_else(bad)?;
    if host.is_empty() || port.parse::<u16>().is_err() || rest.contains(['"', '\\', ',', ' ', '#', '?']) {
        return Err(bad());
    }
    Ok(())
}

/// The flag that accepts a link in the clear.
pub const PLAINTEXT_FLAG: &str = "--insecure-plaintext-link";

/// How a link between hosts is secured (docs/runtime.md §19).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkSecurity {
    /// Mutual TLS with this side's folder of `world certs` (or the user's own).
    Tls(PathBuf),
    /// In the clear: only with [`PLAINTEXT_FLAG`].
    Plaintext,
}

impl LinkSecurity {
    /// From an endpoint and the `--tls` and [`PLAINTEXT_FLAG`] flags: a
    /// `tls/` endpoint needs `--tls DIR`; a `tcp/` one is in the clear and
    /// needs the plaintext flag, said out loud.
    ///
    /// # Errors
    /// The endpoint is bad or the flags do not fit it, naming `flag`.
    pub fn of(flag: &str, endpoint: &str, tls: Option<&Path>, plaintext: bool) -> Result<Self, RemoteArgError> {
        check_endpoint(flag, endpoint)?;
        let e = |m: String| Err(RemoteArgError(format!("{flag} {endpoint}: {m}")));
        match (endpoint.starts_with("tls/"), tls, plaintext) {
            (true, Some(dir), false) => Ok(Self::Tls(dir.to_path_buf())),
            (true, None, false) => {
                e("a tls/ link needs --tls DIR (this side's folder of `world certs DIR --host HOST`)".into())
            }
            (true, _, true) => e(format!("{PLAINTEXT_FLAG} is for tcp/ endpoints; a tls/ link is encrypted")),
            (false, None, true) => Ok(Self::Plaintext),
            (false, Some(_), _) => e("--tls is for tls/ endpoints (tcp/ is in the clear)".into()),
            (false, None, false) => e(format!(
                "a tcp/ link is in the clear: anyone who reaches the port reads the run, and a join's answer \
                 carries the agents' keys; use tls/HOST:PORT with --tls DIR (`world certs DIR --host HOST`), \
                 or pass {PLAINTEXT_FLAG} to accept that"
            )),
        }
    }

    /// The bridge program's flags for it, each value joined to its flag
    /// (`--tls=DIR`): a folder that begins with `-` is not read as a flag.
    #[must_use]
    pub fn bridge_args(&self) -> Vec<std::ffi::OsString> {
        match self {
            Self::Tls(dir) => {
                let mut flag = std::ffi::OsString::from("--tls=");
                flag.push(dir);
                vec![flag]
            }
            Self::Plaintext => vec![PLAINTEXT_FLAG.into()],
        }
    }
}

/// Parses `4,5,6,7`: agent ids below `n`, none twice.
///
/// # Errors
/// A message naming `flag` and the rule.
pub fn parse_ids(flag: &str, s: &str, n: usize) -> Result<Vec<usize>, RemoteArgError> {
    let mut ids = Vec::new();
    for part in s.split(',') {
        let i: usize = part
            .trim()
            .parse()
            .map_err(|_| RemoteArgError(format!("{flag} {s:?}: expected agent ids like 4,5,6,7 (got {part:?})")))?;
        if i >= n {
            return Err(RemoteArgError(format!("{flag} {s:?}: agent {i} is not in the run (agents 0..{n})")));
        }
        if ids.contains(&i) {
            return Err(RemoteArgError(format!("{flag} {s:?}: agent {i} is listed twice")));
        }
        ids.push(i);
    }
    Ok(ids)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_tls_or_tcp_host_port() {
        assert!(check_endpoint("--listen", "tcp/10.231.0.1:7447").is_ok());
        assert!(check_endpoint("--listen", "tls/[::1]:7447").is_ok());
        for bad in ["10.0.0.1:7447", "udp/1.2.3.4:5", "tcp/:80", "tls/host", "tcp/h:99999", "tcp/h\":1", "tls/h:1#x=2"]
        {
            let e = check_endpoint("--connect", bad).expect_err(bad).to_string();
            assert!(e.contains("--connect") && e.contains("tls/HOST:PORT"), "{e}");
        }
    }

    #[test]
    fn a_link_is_tls_with_a_folder_or_plaintext_said_out_loud() {
        let dir = Path::new("/x/join");
        let of = |e: &str, t: Option<&Path>, p: bool| LinkSecurity::of("--connect", e, t, p);
        assert_eq!(of("tls/h:1", Some(dir), false), Ok(LinkSecurity::Tls(dir.into())));
        assert_eq!(of("tcp/h:1", None, true), Ok(LinkSecurity::Plaintext));
        for (e, t, p, says) in [
            ("tls/h:1", None, false, "needs --tls DIR"),
            ("tls/h:1", Some(dir), true, "is for tcp/"),
            ("tcp/h:1", Some(dir), false, "--tls is for tls/"),
            ("tcp/h:1", None, false, PLAINTEXT_FLAG),
        ] {
            let m = of(e, t, p).expect_err(e).0;
            assert!(m.starts_with("--connect") && m.contains(says), "{m}");
        }
        assert_eq!(LinkSecurity::Plaintext.bridge_args(), vec![std::ffi::OsString::from(PLAINTEXT_FLAG)]);
    }

    #[test]
    fn ids_are_a_list_within_the_run_without_repeats() {
        assert_eq!(parse_ids("--ids", "4,5, 6", 8), Ok(vec![4, 5, 6]));
        for bad in ["", "4,,5", "a", "4,4", "-1", "8"] {
            let e = parse_ids("--ids", bad, 8).expect_err(bad).to_string();
            assert!(e.starts_with("--ids"), "{e}");
        }
    }
}
