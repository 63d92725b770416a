//! The program run as an agent instead of the world's own (`agent_bin` in
//! an `[[agents]]` entry, `world run --agent-bin PATH`): it must be an
//! existing regular file (symbolic links followed) with an execute bit set.
//! A relative `agent_bin` in a scenario is taken against the scenario
//! file's folder; the program is kept as an absolute path, so the world can
//! start it from any working directory.

use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};

/// The checked absolute path of the agent program `given`, taken against
/// `base` when relative.
///
/// # Errors
/// The rule `given` breaks, as a sentence naming the path that was looked at.
pub fn agent_program(base: &Path, given: &Path) -> Result<PathBuf, String> {
    if given.as_os_str().is_empty() {
        return Err("must name a program (got an empty path)".into());
    }
    let joined = base.join(given);
    let path = std::path::absolute(&joined).unwrap_or(joined);
    let meta =
        std::fs::metadata(&path).map_err(|e| format!("must be an existing program ({}: {e})", path.display()))?;
    if !meta.is_file() {
        return Err(format!("must be a regular file ({} is not)", path.display()));
    }
    if meta.permissions().mode() & 0o111 == 0 {
        return Err(format!("must be executable ({} has no execute permission)", path.display()));
    }
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_relative_program_is_taken_against_the_base_and_must_be_executable() {
        let dir = std::env::temp_dir().join(format!("safeswarm-program-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let exe = dir.join("me");
        std::fs::write(&exe, "#!/bin/sh\n").expect("write");
        std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o600)).expect("chmod");
        let not_exec = agent_program(&dir, Path::new("me"));
        std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o700)).expect("chmod");
        let ok = agent_program(&dir, Path::new("me"));
        let missing = agent_program(&dir, Path::new("nope"));
        let folder = agent_program(Path::new("/"), &dir);
        let _ = std::fs::remove_dir_all(&dir);
        assert!(not_exec.expect_err("no x bit").contains("must be executable"));
        assert_eq!(ok.expect("valid"), exe);
        assert!(missing.expect_err("missing").contains("must be an existing program"));
        assert!(folder.expect_err("a folder").contains("must be a regular file"));
        assert!(agent_program(&dir, Path::new("")).is_err());
    }
}
