//! Where a home store is: a SQLite file, or a PostgreSQL server named by a URL. The
//! value of `--store` (and Python's `store=`) is parsed here, once, for every caller.

use crate::HomeError;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// Where a home store is kept.
#[derive(Clone, PartialEq, Eq)]
pub enum StoreLocation {
    /// A SQLite file (made, with its folder, on first use).
    Path(PathBuf),
    /// A PostgreSQL database: `postgres://` or `postgresql://` (libpq's URL form).
    Postgres(PostgresUrl),
}

/// A PostgreSQL URL as given. Shown (`Display`, `Debug`) without its password.
#[derive(Clone, PartialEq, Eq)]
pub struct PostgresUrl {
    pub(crate) url: String,
}

impl PostgresUrl {
    /// The URL as given, password included: for connecting only, never to show.
    pub fn secret(&self) -> &str {
        &self.url
    }

    /// The URL with its password (in the user part or a `password=` parameter)
    /// replaced by `***`.
    pub fn redacted(&self) -> String {
        redact(&self.url)
    }
}

impl fmt::Display for PostgresUrl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.redacted())
    }
}

impl fmt::Debug for PostgresUrl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "PostgresUrl({:?})", self.redacted())
    }
}

impl StoreLocation {
    /// Reads a `--store` value: a URL with a scheme (`scheme://…`) must be PostgreSQL's,
    /// anything else is a file path. Never touches the file system.
    pub fn parse(value: &str) -> Result<StoreLocation, HomeError> {
        let Some(scheme) = scheme(value) else {
            if value.is_empty() {
                return Err(HomeError::Location(
                    "the home store is named by an empty value".to_string(),
                ));
            }
            return Ok(StoreLocation::Path(PathBuf::from(value)));
        };
        if !(scheme.eq_ignore_ascii_case("postgres") || scheme.eq_ignore_ascii_case("postgresql")) {
            return Err(HomeError::Location(format!(
                "the home store {} has the scheme {scheme:?}; a store is a file path or a \
                 postgres:// (postgresql://) URL",
                redact(value)
            )));
        }
        let url = PostgresUrl {
            url: value.to_string(),
        };
        crate::postgres_check(&url)?;
        Ok(StoreLocation::Postgres(url))
    }

    /// The SQLite file, if the store is one.
    pub fn path(&self) -> Option<&Path> {
        match self {
            StoreLocation::Path(p) => Some(p),
            StoreLocation::Postgres(_) => None,
        }
    }
}

impl FromStr for StoreLocation {
    type Err = HomeError;
    fn from_str(value: &str) -> Result<StoreLocation, HomeError> {
        StoreLocation::parse(value)
    }
}

impl From<PathBuf> for StoreLocation {
    fn from(path: PathBuf) -> StoreLocation {
        StoreLocation::Path(path)
    }
}

impl fmt::Display for StoreLocation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StoreLocation::Path(p) => write!(f, "{}", p.display()),
            StoreLocation::Postgres(url) => url.fmt(f),
        }
    }
}

impl fmt::Debug for StoreLocation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StoreLocation::Path(p) => write!(f, "Path({p:?})"),
            StoreLocation::Postgres(url) => url.fmt(f),
        }
    }
}

/// The scheme of `value` if it starts with `scheme://` (RFC 3986's letters).
fn scheme(value: &str) -> Option<&str> {
    let (scheme, _) = value.split_once("://")?;
    let mut chars = scheme.chars();
    let first = chars.next()?;
    (first.is_ascii_alphabetic()
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.')))
    .then_some(scheme)
}

/// `url` with the password of its user part and of any `password=` parameter shown
/// as `***`.
pub(crate) fn redact(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_string();
    };
    let end = rest.find(['/', '?', '#']).unwrap_or(rest.len());
    let (authority, tail) = rest.split_at(end);
    let authority = match authority.rfind('@') {
        Some(at) => {
            let (user, host) = authority.split_at(at);
            match user.split_once(':') {
                Some((name, _)) => format!("{name}:***{host}"),
                None => authority.to_string(),
            }
        }
        None => authority.to_string(),
    };
    let tail = match tail.split_once('?') {
        Some((path, query)) => {
            let query: Vec<String> = query
                .split('&')
                .map(|pair| match pair.split_once('=') {
                    Some((k, _)) if k.eq_ignore_ascii_case("password") => format!("{k}=***"),
                    _ => pair.to_string(),
                })
                .collect();
            format!("{path}?{}", query.join("&"))
        }
        None => tail.to_string(),
    };
    format!("{scheme}://{authority}{tail}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_and_urls_are_told_apart() {
        let p = StoreLocation::parse("homes.sqlite").unwrap();
        assert_eq!(p, StoreLocation::Path(PathBuf::from("homes.sqlite")));
        // a colon alone is a file name
        assert!(matches!(
            StoreLocation::parse("postgres:homes").unwrap(),
            StoreLocation::Path(_)
        ));
        for bad in ["mysql://a@b/c", "sqlite:///x", "http://example.com/h"] {
            let e = StoreLocation::parse(bad).unwrap_err().to_string();
            assert!(e.contains("scheme"), "{bad}: {e}");
        }
        assert!(StoreLocation::parse("").is_err());
    }

    #[test]
    fn passwords_are_never_shown() {
        let cases = [
            (
                "postgres://consor:s3cret@127.0.0.1:5432/homes",
                "postgres://consor:***@127.0.0.1:5432/homes",
            ),
            (
                "postgresql://u:p%40ss@db/h?sslmode=require&password=other",
                "postgresql://u:***@db/h?sslmode=require&password=***",
            ),
            ("postgres://u@db/h", "postgres://u@db/h"),
            ("mysql://root:hunter2@x/y", "mysql://root:***@x/y"),
        ];
        for (url, shown) in cases {
            assert_eq!(redact(url), shown);
        }
        let e = StoreLocation::parse("mysql://root:hunter2@x/y").unwrap_err();
        assert!(!e.to_string().contains("hunter2"));
    }
}
