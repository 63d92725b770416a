//! The command-line values of agents on other hosts (docs/runtime.md
//! §18), checked alike by `world run --listen
//! --remote`, `world join` and the bridge.

/// A bad endpoint or id list; the message names the flag and the rule.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct RemoteArgError(pub String);

/// Checks `tcp/HOST:PORT` (HOST non-empty, PORT a number 0–65535, no quotes).
///
/// # Errors
/// Anything else, naming `flag`.
pub fn check_endpoint(flag: &str, endpoint: &str) -> Result<(), RemoteArgError> {
    let bad = || RemoteArgError(format!("{flag} {endpoint:?}: expected tcp/HOST:PORT (e.g. tcp/10.231.0.1:7447)"));
    let rest = endpoint.strip_prefix("tcp/").ok_or_else(bad)?;
    let (host, port) = rest.rsplit_once(':').ok_or_else(bad)?;
    if host.is_empty() || port.parse::<u16>().is_err() || rest.contains(['"', '\\', ',', ' ']) {
        return Err(bad());
    }
    Ok(())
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
    fn endpoints_are_tcp_host_port() {
        assert!(check_endpoint("--listen", "tcp/10.231.0.1:7447").is_ok());
        assert!(check_endpoint("--listen", "tcp/[::1]:7447").is_ok());
        for bad in ["10.0.0.1:7447", "udp/1.2.3.4:5", "tcp/:80", "tcp/host", "tcp/h:99999", "tcp/h\":1"] {
            let e = check_endpoint("--connect", bad).expect_err(bad).to_string();
            assert!(e.contains("--connect") && e.contains("tcp/HOST:PORT"), "{e}");
        }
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
