//! `world certs DIR --host ADDR…` (`safeswarm-bridge certs`): a private
//! certificate authority of the link and one certificate for each side
//! ([`Role`]), ECDSA P-256, written owner-only:
//!
//! ```text
//! DIR/ca.pem                                  the authority (public)
//! DIR/world/{ca.pem,cert.pem,key.pem}          host A (`world run --listen tls/… --tls DIR/world`)
//! DIR/join/{ca.pem,cert.pem,key.pem}           host B (`world join --tls DIR/join`)
//! DIR/watch/{ca.pem,cert.pem,key.pem}          monitors (`monitor --connect tls/… --tls DIR/watch`)
//! ```
//!
//! Host A's certificate names the addresses of `--host` (a joining side
//! checks the address it dials against them). The authority's private key
//! is never written: nobody, not even this user, can sign another
//! certificate the link accepts; to add a side or renew, make a new set.

use std::io::Write as _;
use std::os::unix::fs::{DirBuilderExt as _, OpenOptionsExt as _};
use std::path::{Path, PathBuf};

use rcgen::{BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, KeyPair, KeyUsagePurpose};

use crate::tls::{Role, fingerprint};

/// How long certificates are valid by default [days].
pub const DEFAULT_DAYS: u32 = 365;
/// The longest validity `--days` accepts [days].
pub const MAX_DAYS: u32 = 3650;

/// Why a set of certificates was not made.
#[derive(Debug, thiserror::Error)]
pub enum CertsError {
    /// `DIR` exists and is not empty.
    #[error("{}: exists and is not empty (certificates are never overwritten; give a new folder)", .0.display())]
    Exists(PathBuf),
    /// A bad `--host` or `--days`.
    #[error("{0}")]
    Usage(String),
    /// Writing a file.
    #[error("writing {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// rcgen refused the parameters.
    #[error("making the certificates: {0}")]
    Rcgen(#[from] rcgen::Error),
}

/// What was made: each file's role and fingerprint, for people.
#[derive(Debug)]
pub struct Made {
    /// The authority's fingerprint.
    pub ca: String,
    /// Each side's folder and certificate fingerprint.
    pub sides: Vec<(Role, PathBuf, String)>,
}

/// Makes the authority and the three sides' certificates in `dir`.
///
/// # Errors
/// `dir` is not empty, a host is not an address or name, a file fails.
pub fn make(dir: &Path, hosts: &[String], days: u32) -> Result<Made, CertsError> {
    if hosts.is_empty() {
        return Err(CertsError::Usage("--host: give host A's address(es), as the joining side dials them".into()));
    }
    if !(1..=MAX_DAYS).contains(&days) {
        return Err(CertsError::Usage(format!("--days {days}: must be in 1..={MAX_DAYS}")));
    }
    if std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some()) {
        return Err(CertsError::Exists(dir.into()));
    }
    mkdir(dir)?;
    let ca_key = KeyPair::generate()?;
    let ca_params = authority(days)?;
    let ca_cert = ca_params.self_signed(&ca_key)?;
    let issuer = rcgen::Issuer::new(ca_params, ca_key);
    write(&dir.join("ca.pem"), ca_cert.pem().as_bytes())?;
    let mut sides = Vec::new();
    for role in Role::ALL {
        let key = KeyPair::generate()?;
        let names = if role == Role::World { hosts.to_vec() } else { Vec::new() };
        let cert = leaf(role, names, days)?.signed_by(&key, &issuer)?;
        let sub = dir.join(role.folder());
        mkdir(&sub)?;
        write(&sub.join("ca.pem"), ca_cert.pem().as_bytes())?;
        write(&sub.join("cert.pem"), cert.pem().as_bytes())?;
        write(&sub.join("key.pem"), key.serialize_pem().as_bytes())?;
        sides.push((role, sub, fingerprint(cert.der())));
    }
    Ok(Made { ca: fingerprint(ca_cert.der()), sides })
}

/// Validity from an hour ago (clocks differ a little) for `days`.
fn validity(p: &mut CertificateParams, days: u32) {
    let now = time::OffsetDateTime::now_utc();
    p.not_before = now - time::Duration::hours(1);
    p.not_after = now + time::Duration::days(i64::from(days));
}

fn authority(days: u32) -> Result<CertificateParams, CertsError> {
    let mut p = CertificateParams::new(Vec::<String>::new())?;
    let id: [u8; 6] = rand_bytes();
    let id: String = id.iter().map(|b| format!("{b:02x}")).collect();
    p.distinguished_name.push(DnType::CommonName, format!("safeswarm link authority {id}"));
    p.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    p.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    validity(&mut p, days);
    Ok(p)
}

fn leaf(role: Role, names: Vec<String>, days: u32) -> Result<CertificateParams, CertsError> {
    let mut p = CertificateParams::new(names).map_err(|e| CertsError::Usage(format!("--host: {e}")))?;
    p.distinguished_name = rcgen::DistinguishedName::new();
    p.distinguished_name.push(DnType::CommonName, role.common_name());
    p.key_usages = vec![KeyUsagePurpose::DigitalSignature];
    p.extended_key_usages = vec![ExtendedKeyUsagePurpose::ServerAuth, ExtendedKeyUsagePurpose::ClientAuth];
    p.use_authority_key_identifier_extension = true;
    validity(&mut p, days);
    Ok(p)
}

fn rand_bytes<const N: usize>() -> [u8; N] {
    let mut b = [0u8; N];
    let _ = ring::rand::SecureRandom::fill(&ring::rand::SystemRandom::new(), &mut b);
    b
}

fn mkdir(dir: &Path) -> Result<(), CertsError> {
    let r = std::fs::DirBuilder::new().recursive(true).mode(0o700).create(dir);
    r.map_err(|source| CertsError::Write { path: dir.into(), source })?;
    std::fs::set_permissions(dir, std::os::unix::fs::PermissionsExt::from_mode(0o700))
        .map_err(|source| CertsError::Write { path: dir.into(), source })
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), CertsError> {
    let e = |source| CertsError::Write { path: path.into(), source };
    let mut f = std::fs::OpenOptions::new().write(true).create_new(true).mode(0o600).open(path).map_err(e)?;
    f.write_all(bytes).map_err(e)
}

/// A side's certificate `der` is of `role` (its common name), valid now,
/// and signed by the authority `ca_der`.
///
/// # Errors
/// The rule it breaks.
pub fn check_leaf(der: &[u8], ca_der: &[u8], role: Role) -> Result<(), String> {
    use x509_parser::prelude::{FromDer as _, X509Certificate};
    let (_, cert) = X509Certificate::from_der(der).map_err(|e| format!("not an X.509 certificate: {e}"))?;
    let (_, ca) = X509Certificate::from_der(ca_der).map_err(|e| format!("the authority (ca.pem) is not X.509: {e}"))?;
    let cn = cert.subject().iter_common_name().next().and_then(|c| c.as_str().ok()).unwrap_or("");
    if cn != role.common_name() {
        return Err(format!(
            "its common name is {cn:?}, not {:?} (the certificate of another side? `world certs` makes one per side)",
            role.common_name()
        ));
    }
    if !cert.validity().is_valid() {
        let v = cert.validity();
        return Err(format!("is not valid now (valid {} to {})", v.not_before, v.not_after));
    }
    cert.verify_signature(Some(ca.public_key()))
        .map_err(|_| "is not signed by the authority in ca.pem beside it".to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tls::Tls;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("ssw-certs-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn every_side_loads_as_its_own_role_and_no_other() {
        let d = scratch("roles");
        let made = make(&d, &["127.0.0.1".into()], 2).expect("certs");
        assert_eq!(made.sides.len(), 3);
        for (role, dir, fp) in &made.sides {
            let t = Tls::load(dir, *role).expect("own role");
            assert_eq!(&t.fingerprint, fp);
            assert_eq!(t.ca_fingerprint, made.ca);
            for other in Role::ALL.into_iter().filter(|r| r != role) {
                let e = Tls::load(dir, other).expect_err("another role").to_string();
                assert!(e.contains("common name"), "{e}");
            }
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_certificate_of_another_authority_or_an_open_key_is_refused() {
        let (a, b) = (scratch("a"), scratch("b"));
        make(&a, &["127.0.0.1".into()], 2).expect("a");
        make(&b, &["127.0.0.1".into()], 2).expect("b");
        std::fs::copy(b.join("ca.pem"), a.join("join/ca.pem")).expect("swap the authority");
        let e = Tls::load(&a.join("join"), Role::Join).expect_err("foreign authority").to_string();
        assert!(e.contains("not signed by the authority"), "{e}");
        let key = b.join("watch/key.pem");
        std::fs::set_permissions(&key, std::os::unix::fs::PermissionsExt::from_mode(0o644)).expect("chmod");
        let e = Tls::load(&b.join("watch"), Role::Watch).expect_err("open key").to_string();
        assert!(e.contains("key.pem") && e.contains("0644"), "{e}");
        assert!(matches!(make(&a, &["127.0.0.1".into()], 2), Err(CertsError::Exists(_))));
        assert!(matches!(make(&scratch("c"), &[], 2), Err(CertsError::Usage(_))));
        assert!(matches!(make(&scratch("c"), &["127.0.0.1".into()], 0), Err(CertsError::Usage(_))));
        for d in [a, b, scratch("c")] {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}
