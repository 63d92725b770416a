//! The link's TLS material (docs/runtime.md §19 "Who may use the link"):
//! one folder per side, `ca.pem` (the authority every side trusts),
//! `cert.pem` (this side's certificate, signed by it) and `key.pem` (its
//! private key). Both ends of a link prove themselves to each other (mutual
//! TLS 1.3): a peer without a certificate of the same authority never
//! completes the handshake, so it learns nothing of the runs, not even
//! their names. The certificate's common name says what the side may do
//! ([`Role`]); host A's door ([`crate::door`]) takes a watcher to a session
//! that holds only the truth.
//!
//! A folder is refused (exit 2, naming the file and the rule) unless it and
//! its files belong to this user, the folder and the key have no permission
//! for group or others, and each file parses.

use std::os::unix::fs::{MetadataExt as _, PermissionsExt as _};
use std::path::{Path, PathBuf};

/// What a side of the link is, by its certificate's common name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Host A's bridge, beside the world (`world run --listen`).
    World,
    /// Host B's bridge (`world join`): gets its agents' keys.
    Join,
    /// A monitor's bridge (`monitor --connect`): the truth only.
    Watch,
}

impl Role {
    /// Every role, in the order `world certs` makes them.
    pub const ALL: [Self; 3] = [Self::World, Self::Join, Self::Watch];

    /// The certificate's common name.
    #[must_use]
    pub fn common_name(self) -> &'static str {
        match self {
            Self::World => "safeswarm world",
            Self::Join => "safeswarm join",
            Self::Watch => "safeswarm watch",
        }
    }

    /// Its folder's name under `world certs DIR`.
    #[must_use]
    pub fn folder(self) -> &'static str {
        match self {
            Self::World => "world",
            Self::Join => "join",
            Self::Watch => "watch",
        }
    }
}

/// A TLS folder that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum TlsError {
    /// A file or the folder is missing or unreadable.
    #[error("--tls {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Ownership or permissions.
    #[error("--tls {}: {rule}", path.display())]
    Unsafe {
        /// The file or folder.
        path: PathBuf,
        /// The rule it breaks.
        rule: String,
    },
    /// Not a PEM certificate or key, or not the expected one.
    #[error("--tls {}: {rule}", path.display())]
    Content {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        rule: String,
    },
}

/// A checked TLS folder of one side.
#[derive(Debug, Clone)]
pub struct Tls {
    /// `ca.pem`.
    pub ca: PathBuf,
    /// `cert.pem`.
    pub cert: PathBuf,
    /// `key.pem`.
    pub key: PathBuf,
    /// SHA-256 of the authority's certificate (DER).
    pub ca_fingerprint: String,
    /// SHA-256 of this side's certificate (DER).
    pub fingerprint: String,
}

impl Tls {
    /// Checks `dir` for a side of `role`.
    ///
    /// # Errors
    /// A missing or unsafe file, a bad PEM, a certificate of another role,
    /// one that has expired, or one the authority did not sign.
    pub fn load(dir: &Path, role: Role) -> Result<Self, TlsError> {
        let (t, ca_der, cert_der) = Self::read(dir)?;
        crate::certs::check_leaf(&cert_der, &ca_der, role)
            .map_err(|rule| TlsError::Content { path: t.cert.clone(), rule })?;
        Ok(t)
    }

    /// Checks `dir`'s files as [`Tls::load`] does, but not what they
    /// certify (`probe` presents whatever it is given).
    ///
    /// # Errors
    /// A missing or unsafe file, or a bad PEM.
    pub fn load_any(dir: &Path) -> Result<Self, TlsError> {
        Self::read(dir).map(|(t, _, _)| t)
    }

    fn read(dir: &Path) -> Result<(Self, Vec<u8>, Vec<u8>), TlsError> {
        owner_only(dir, true)?;
        let file = |n: &str| dir.join(n);
        let (ca, cert, key) = (file("ca.pem"), file("cert.pem"), file("key.pem"));
        owner_only(&key, true)?;
        owner_only(&ca, false)?;
        owner_only(&cert, false)?;
        let ca_der = only_cert(&ca)?;
        let cert_der = first_cert(&cert)?;
        check_key(&key)?;
        let t = Self { ca_fingerprint: fingerprint(&ca_der), fingerprint: fingerprint(&cert_der), ca, cert, key };
        Ok((t, ca_der, cert_der))
    }
}

/// The folder (`dir`: also no one else may enter) or file is this user's
/// and gives group and others nothing (`private`) or no write (else).
fn owner_only(path: &Path, private: bool) -> Result<(), TlsError> {
    let m = std::fs::symlink_metadata(path).map_err(|source| TlsError::Read { path: path.into(), source })?;
    let bad = |rule: String| Err(TlsError::Unsafe { path: path.into(), rule });
    // SAFETY: geteuid has no preconditions.
    let me = unsafe { libc::geteuid() };
    if m.file_type().is_symlink() {
        return bad("is a symbolic link (give the folder and files themselves)".into());
    }
    if m.uid() != me {
        return bad(format!("belongs to uid {}, not to this user (uid {me})", m.uid()));
    }
    let mode = m.permissions().mode() & 0o777;
    let forbidden = if private { 0o077 } else { 0o022 };
    if mode & forbidden != 0 {
        let fix = if private { "chmod go-rwx" } else { "chmod go-w" };
        return bad(format!("mode {mode:04o} lets other users in ({fix} it)"));
    }
    Ok(())
}

fn read(path: &Path) -> Result<Vec<u8>, TlsError> {
    std::fs::read(path).map_err(|source| TlsError::Read { path: path.into(), source })
}

/// The first certificate of a PEM file (DER).
fn first_cert(path: &Path) -> Result<Vec<u8>, TlsError> {
    let text = read(path)?;
    let bad = |rule: &str| TlsError::Content { path: path.into(), rule: rule.into() };
    let first = rustls_pemfile::certs(&mut text.as_slice()).next().ok_or_else(|| bad("holds no PEM certificate"))?;
    Ok(first.map_err(|_| bad("is not a valid PEM certificate"))?.to_vec())
}

/// The one certificate of the authority's file: every certificate in it
/// would be trusted, so a second is refused.
fn only_cert(path: &Path) -> Result<Vec<u8>, TlsError> {
    let text = read(path)?;
    if rustls_pemfile::certs(&mut text.as_slice()).count() > 1 {
        let rule = "holds more than one certificate (the link trusts exactly one authority)".into();
        return Err(TlsError::Content { path: path.into(), rule });
    }
    first_cert(path)
}

/// The key file holds one private key (PKCS#8, SEC1 or PKCS#1).
fn check_key(path: &Path) -> Result<(), TlsError> {
    let text = read(path)?;
    match rustls_pemfile::private_key(&mut text.as_slice()) {
        Ok(Some(_)) => Ok(()),
        _ => Err(TlsError::Content { path: path.into(), rule: "holds no PEM private key".into() }),
    }
}

/// `SHA256:` and the digest of `der` in hex, bytes split by colons (as
/// `openssl x509 -fingerprint -sha256` prints it).
#[must_use]
pub fn fingerprint(der: &[u8]) -> String {
    let d = ring::digest::digest(&ring::digest::SHA256, der);
    let hex: Vec<String> = d.as_ref().iter().map(|b| format!("{b:02X}")).collect();
    format!("SHA256:{}", hex.join(":"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fingerprint_is_the_sha256_of_the_der_in_openssl_form() {
        // SHA-256 of the empty string.
        let f = fingerprint(b"");
        assert!(f.starts_with("SHA256:E3:B0:C4:42:98:FC:1C:14"), "{f}");
        assert_eq!(f.len(), "SHA256:".len() + 32 * 3 - 1);
    }
}
