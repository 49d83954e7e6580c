//! TLS to PostgreSQL through rustls (ring), with libpq's `sslmode`s:
//!
//! - `disable`: no TLS;
//! - `prefer` (the default) and `allow`: TLS when the server offers it, its
//!   certificate not checked (as libpq);
//! - `require`: TLS or no connection, the certificate not checked (as libpq without a
//!   root certificate file);
//! - `verify-ca`: TLS, the certificate signed by a trusted root;
//! - `verify-full`: that, and made out to the host connected to.
//!
//! The trusted roots are those of `sslrootcert=FILE` (PEM), else the Mozilla roots of
//! `webpki-roots`. rust-postgres reads only `disable`, `prefer` and `require`, so the
//! `sslmode` and `sslrootcert` parameters are read here and taken out of the URL
//! before it is parsed.

use crate::HomeError;
use postgres::config::SslMode;
use rustls::client::danger::{HandshakeSignatureValid, ServerCertVerified, ServerCertVerifier};
use rustls::client::WebPkiServerVerifier;
use rustls::crypto::{verify_tls12_signature, verify_tls13_signature, CryptoProvider};
use rustls::pki_types::pem::PemObject;
use rustls::pki_types::{CertificateDer, ServerName, UnixTime};
use rustls::{ClientConfig, DigitallySignedStruct, Error, RootCertStore, SignatureScheme};
use std::path::PathBuf;
use std::sync::Arc;
use tokio_postgres_rustls::MakeRustlsConnect;

/// How a store connects: its `sslmode`, and the connector for TLS (none: `disable`).
pub(crate) struct Tls {
    /// What rust-postgres is told.
    pub mode: SslMode,
    /// The rustls connector; `None` for `disable`.
    pub connector: Option<MakeRustlsConnect>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Disable,
    Prefer,
    Require,
    VerifyCa,
    VerifyFull,
}

/// `url` without its `sslmode` and `sslrootcert` parameters, and the TLS they ask for.
/// `shown`: the URL as it may be shown, for errors.
pub(crate) fn split(url: &str, shown: &str) -> Result<(String, Tls), HomeError> {
    let (base, query) = match url.split_once('?') {
        Some((b, q)) => (b, q),
        None => (url, ""),
    };
    let mut mode = Mode::Prefer;
    let mut root: Option<PathBuf> = None;
    let mut kept = Vec::new();
    for pair in query.split('&').filter(|p| !p.is_empty()) {
        let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
        match key {
            "sslmode" => {
                mode = match value {
                    "disable" => Mode::Disable,
                    "allow" | "prefer" => Mode::Prefer,
                    "require" => Mode::Require,
                    "verify-ca" => Mode::VerifyCa,
                    "verify-full" => Mode::VerifyFull,
                    other => {
                        return Err(HomeError::Location(format!(
                            "the home store {shown} has sslmode={other:?}; libpq's are disable, \
                             allow, prefer, require, verify-ca and verify-full"
                        )))
                    }
                }
            }
            "sslrootcert" => root = Some(PathBuf::from(percent_decoded(value))),
            _ => kept.push(pair),
        }
    }
    let url = if kept.is_empty() {
        base.to_string()
    } else {
        format!("{base}?{}", kept.join("&"))
    };
    let tls = tls(mode, root.as_deref(), shown)?;
    Ok((url, tls))
}

fn percent_decoded(value: &str) -> String {
    let bytes = value.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        match (bytes[i], bytes.get(i + 1), bytes.get(i + 2)) {
            (b'%', Some(&a), Some(&b)) if hex(a).is_some() && hex(b).is_some() => {
                out.push((hex(a).unwrap_or(0) * 16 + hex(b).unwrap_or(0)) as u8);
                i += 3;
            }
            (b, _, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn tls(mode: Mode, root: Option<&std::path::Path>, shown: &str) -> Result<Tls, HomeError> {
    // ring, not aws-lc-rs: no C and cmake build; it lacks only post-quantum key
    // exchange, for which rustls 0.23.48 marks it deprecated
    #[allow(deprecated)]
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let bad = |why: String| HomeError::Location(format!("the home store {shown}: {why}"));
    let builder = ClientConfig::builder_with_provider(provider.clone())
        .with_safe_default_protocol_versions()
        .map_err(|e| bad(e.to_string()))?;
    let roots = || -> Result<RootCertStore, HomeError> {
        let mut roots = RootCertStore::empty();
        match root {
            Some(path) => {
                let certs = CertificateDer::pem_file_iter(path)
                    .and_then(|c| c.collect::<Result<Vec<_>, _>>())
                    .map_err(|e| bad(format!("sslrootcert {}: {e}", path.display())))?;
                let (added, _) = roots.add_parsable_certificates(certs);
                if added == 0 {
                    return Err(bad(format!(
                        "sslrootcert {} holds no certificate",
                        path.display()
                    )));
                }
            }
            None => roots.extend(webpki_roots::TLS_SERVER_ROOTS.iter().cloned()),
        }
        Ok(roots)
    };
    let config = match mode {
        Mode::Disable => {
            return Ok(Tls {
                mode: SslMode::Disable,
                connector: None,
            })
        }
        Mode::Prefer | Mode::Require => builder
            .dangerous()
            .with_custom_certificate_verifier(Arc::new(Unchecked(provider)))
            .with_no_client_auth(),
        Mode::VerifyCa | Mode::VerifyFull => {
            let verifier =
                WebPkiServerVerifier::builder_with_provider(Arc::new(roots()?), provider)
                    .build()
                    .map_err(|e| bad(e.to_string()))?;
            let verifier: Arc<dyn ServerCertVerifier> = if mode == Mode::VerifyCa {
                Arc::new(AnyName(verifier))
            } else {
                verifier
            };
            builder
                .dangerous()
                .with_custom_certificate_verifier(verifier)
                .with_no_client_auth()
        }
    };
    Ok(Tls {
        mode: if mode == Mode::Prefer {
            SslMode::Prefer
        } else {
            SslMode::Require
        },
        connector: Some(MakeRustlsConnect::new(config)),
    })
}

/// libpq's `prefer` and `require`: encrypted, the certificate not checked; the
/// handshake's signatures still are.
#[derive(Debug)]
struct Unchecked(Arc<CryptoProvider>);

impl ServerCertVerifier for Unchecked {
    fn verify_server_cert(
        &self,
        _end_entity: &CertificateDer<'_>,
        _intermediates: &[CertificateDer<'_>],
        _server_name: &ServerName<'_>,
        _ocsp_response: &[u8],
        _now: UnixTime,
    ) -> Result<ServerCertVerified, Error> {
        Ok(ServerCertVerified::assertion())
    }

    fn verify_tls12_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, Error> {
        verify_tls12_signature(
            message,
            cert,
            dss,
            &self.0.signature_verification_algorithms,
        )
    }

    fn verify_tls13_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, Error> {
        verify_tls13_signature(
            message,
            cert,
            dss,
            &self.0.signature_verification_algorithms,
        )
    }

    fn supported_verify_schemes(&self) -> Vec<SignatureScheme> {
        self.0.signature_verification_algorithms.supported_schemes()
    }
}

/// libpq's `verify-ca`: the chain checked, not the name.
#[derive(Debug)]
struct AnyName(Arc<WebPkiServerVerifier>);

impl ServerCertVerifier for AnyName {
    fn verify_server_cert(
        &self,
        end_entity: &CertificateDer<'_>,
        intermediates: &[CertificateDer<'_>],
        server_name: &ServerName<'_>,
        ocsp_response: &[u8],
        now: UnixTime,
    ) -> Result<ServerCertVerified, Error> {
        match self
            .0
            .verify_server_cert(end_entity, intermediates, server_name, ocsp_response, now)
        {
            Err(Error::InvalidCertificate(
                rustls::CertificateError::NotValidForName
                | rustls::CertificateError::NotValidForNameContext { .. },
            )) => Ok(ServerCertVerified::assertion()),
            other => other,
        }
    }

    fn verify_tls12_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, Error> {
        self.0.verify_tls12_signature(message, cert, dss)
    }

    fn verify_tls13_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, Error> {
        self.0.verify_tls13_signature(message, cert, dss)
    }

    fn supported_verify_schemes(&self) -> Vec<SignatureScheme> {
        self.0.supported_verify_schemes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sslmode_and_sslrootcert_are_read_and_taken_out() {
        let (url, tls) = split(
            "postgres://u@h/db?sslmode=verify-full&application_name=x",
            "s",
        )
        .unwrap();
        assert_eq!(url, "postgres://u@h/db?application_name=x");
        assert_eq!(tls.mode, SslMode::Require);
        let (url, tls) = split("postgres://u@h/db?sslmode=disable", "s").unwrap();
        assert_eq!(url, "postgres://u@h/db");
        assert!(tls.connector.is_none());
        let (_, tls) = split("postgres://u@h/db", "s").unwrap();
        assert_eq!(tls.mode, SslMode::Prefer);
        assert!(split("postgres://u@h/db?sslmode=sometimes", "s").is_err());
        let e = split(
            "postgres://u@h/db?sslmode=verify-ca&sslrootcert=%2Fno%2Fsuch.pem",
            "s",
        )
        .err()
        .unwrap();
        assert!(e.to_string().contains("/no/such.pem"), "{e}");
    }
}
