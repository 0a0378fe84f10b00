//! `--auth FILE`: the credentials both sides of a remote campaign use, applied through Zenoh's
//! own mechanisms (user/password authentication of the transport, TLS with certificates).
//!
//! The file is TOML:
//!
//! ```toml
//! user = "rig-operator"
//! password = "a long secret"
//! # optional, for tls/ADDR:PORT locators:
//! tls_certificate = "host.pem"   # this side's certificate (PEM)
//! tls_private_key = "host.key"   # its private key (PEM)
//! tls_root_ca = "ca.pem"         # the CA that signed the other side's certificate
//! ```
//!
//! Relative paths are taken from the file's directory. With a certificate on both sides the rig
//! host requires client certificates (mutual TLS).

use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The parsed auth file.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AuthFile {
    /// User name presented to (or accepted by) the rig host.
    pub user: String,
    /// Its password.
    pub password: String,
    /// This side's TLS certificate (PEM).
    #[serde(default)]
    pub tls_certificate: Option<PathBuf>,
    /// This side's TLS private key (PEM).
    #[serde(default)]
    pub tls_private_key: Option<PathBuf>,
    /// The CA certificate that signed the other side's certificate (PEM).
    #[serde(default)]
    pub tls_root_ca: Option<PathBuf>,
}

/// An auth file that cannot be used (bad input: exit 2).
#[derive(Debug, thiserror::Error)]
pub enum AuthError {
    /// The file could not be read.
    #[error("{}: cannot read the auth file: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not valid TOML of the expected shape.
    #[error("{}: {detail}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, with line and column.
        detail: String,
    },
    /// A field holds an unusable value.
    #[error("{}: field {field}: {reason}", path.display())]
    Field {
        /// The file.
        path: PathBuf,
        /// The field.
        field: &'static str,
        /// Why it cannot be used.
        reason: String,
    },
}

impl AuthFile {
    /// Parses `text` (read from `path`, used in messages and to resolve relative paths).
    pub fn parse(text: &str, path: &Path) -> Result<AuthFile, AuthError> {
        let mut a: AuthFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            let detail = match line {
                Some(l) => format!("line {l}: {}", e.message()),
                None => e.message().to_string(),
            };
            AuthError::Parse { path: path.to_path_buf(), detail }
        })?;
        let field = |field, reason: &str| AuthError::Field { path: path.to_path_buf(), field, reason: reason.into() };
        if a.user.is_empty() || a.user.contains(':') || a.user.contains('\n') {
            return Err(field("user", "must be non-empty and hold no ':' or line break"));
        }
        if a.password.is_empty() || a.password.contains('\n') {
            return Err(field("password", "must be non-empty and hold no line break"));
        }
        if a.tls_certificate.is_some() != a.tls_private_key.is_some() {
            return Err(field("tls_private_key", "tls_certificate and tls_private_key go together"));
        }
        let base = path.parent().unwrap_or(Path::new("."));
        for (name, p) in [
            ("tls_certificate", &mut a.tls_certificate),
            ("tls_private_key", &mut a.tls_private_key),
            ("tls_root_ca", &mut a.tls_root_ca),
        ] {
            if let Some(p) = p {
                if p.is_relative() {
                    *p = base.join(&*p);
                }
                if !p.is_file() {
                    return Err(field(name, &format!("{} is not a file", p.display())));
                }
            }
        }
        Ok(a)
    }

    /// Reads and parses the auth file at `path`.
    pub fn load(path: &Path) -> Result<AuthFile, AuthError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| AuthError::Read { path: path.to_path_buf(), source })?;
        AuthFile::parse(&text, path)
    }

    /// True when the file names TLS material.
    pub fn has_tls(&self) -> bool {
        self.tls_certificate.is_some() || self.tls_root_ca.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn user_and_password_parse_and_bad_files_are_named() {
        let p = Path::new("/nonexistent/auth.toml");
        let a = AuthFile::parse("user = \"op\"\npassword = \"s3cret\"\n", p).unwrap();
        assert_eq!((a.user.as_str(), a.password.as_str(), a.has_tls()), ("op", "s3cret", false));
        let e = AuthFile::parse("user = \"op\"\n", p).unwrap_err().to_string();
        assert!(e.contains("password") && e.contains("auth.toml"), "{e}");
        let e = AuthFile::parse("user = \"a:b\"\npassword = \"x\"\n", p).unwrap_err().to_string();
        assert!(e.contains("field user"), "{e}");
        let e = AuthFile::parse("user = \"a\"\npassword = \"x\"\npasswd = 1\n", p).unwrap_err().to_string();
        assert!(e.contains("passwd"), "{e}");
        let e =
            AuthFile::parse("user = \"a\"\npassword = \"x\"\ntls_root_ca = \"ca.pem\"\n", p).unwrap_err().to_string();
        assert!(e.contains("tls_root_ca") && e.contains("/nonexistent/ca.pem"), "{e}");
    }
}
