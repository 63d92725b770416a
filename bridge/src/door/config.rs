//! The rustls configurations of a door: TLS 1.3 only, ring, the link's
//! authority as the only root; the listening side requires a client
//! certificate signed by it, the dialling side checks host A's against
//! the address it dials.

use std::sync::Arc;

use rustls::pki_types::{CertificateDer, PrivateKeyDer};
use rustls::{ClientConfig, RootCertStore, ServerConfig};

use super::DoorError;
use crate::tls::Tls;

fn tls_err(e: impl std::fmt::Display) -> DoorError {
    DoorError::Tls(e.to_string())
}

fn certs(path: &std::path::Path) -> Result<Vec<CertificateDer<'static>>, DoorError> {
    let text = std::fs::read(path).map_err(|e| tls_err(format!("{}: {e}", path.display())))?;
    rustls_pemfile::certs(&mut text.as_slice())
        .collect::<Result<_, _>>()
        .map_err(|e| tls_err(format!("{}: {e}", path.display())))
}

fn key(path: &std::path::Path) -> Result<PrivateKeyDer<'static>, DoorError> {
    let text = std::fs::read(path).map_err(|e| tls_err(format!("{}: {e}", path.display())))?;
    rustls_pemfile::private_key(&mut text.as_slice())
        .map_err(tls_err)?
        .ok_or_else(|| tls_err(format!("{}: no private key", path.display())))
}

fn roots(t: &Tls) -> Result<Arc<RootCertStore>, DoorError> {
    let mut r = RootCertStore::empty();
    for c in certs(&t.ca)? {
        r.add(c).map_err(tls_err)?;
    }
    Ok(Arc::new(r))
}

/// rustls on *ring* (as zenoh's own tree; aws-lc would add a C build):
/// X25519 and P-256 key exchange, no post-quantum one, which rustls 0.23.48
/// marks by deprecating this provider.
#[allow(deprecated)]
fn provider() -> Arc<rustls::crypto::CryptoProvider> {
    Arc::new(rustls::crypto::ring::default_provider())
}

/// Host A's: a client certificate of the authority is required.
///
/// # Errors
/// The files do not make a configuration.
pub fn server(t: &Tls) -> Result<Arc<ServerConfig>, DoorError> {
    let verifier =
        rustls::server::WebPkiClientVerifier::builder_with_provider(roots(t)?, provider()).build().map_err(tls_err)?;
    let c = ServerConfig::builder_with_provider(provider())
        .with_protocol_versions(&[&rustls::version::TLS13])
        .map_err(tls_err)?
        .with_client_cert_verifier(verifier)
        .with_single_cert(certs(&t.cert)?, key(&t.key)?)
        .map_err(|e| tls_err(format!("{} and {}: {e}", t.cert.display(), t.key.display())))?;
    Ok(Arc::new(c))
}

/// Host B's (and a watcher's): host A's certificate must be the
/// authority's and name the address dialled.
///
/// # Errors
/// The files do not make a configuration.
pub fn client(t: &Tls) -> Result<Arc<ClientConfig>, DoorError> {
    let c = ClientConfig::builder_with_provider(provider())
        .with_protocol_versions(&[&rustls::version::TLS13])
        .map_err(tls_err)?
        .with_root_certificates(roots(t)?)
        .with_client_auth_cert(certs(&t.cert)?, key(&t.key)?)
        .map_err(|e| tls_err(format!("{} and {}: {e}", t.cert.display(), t.key.display())))?;
    Ok(Arc::new(c))
}

/// The common name of a peer's first certificate.
#[must_use]
pub fn common_name(certs: Option<&[CertificateDer<'_>]>) -> Option<String> {
    use x509_parser::prelude::{FromDer as _, X509Certificate};
    let der = certs?.first()?;
    let (_, c) = X509Certificate::from_der(der.as_ref()).ok()?;
    c.subject().iter_common_name().next().and_then(|n| n.as_str().ok()).map(str::to_owned)
}
