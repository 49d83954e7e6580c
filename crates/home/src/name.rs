use crate::HomeError;
use consor_knowledge::user_text;
use serde::Serialize;
use std::fmt;
use std::str::FromStr;

/// Longest home name accepted, in characters.
pub const MAX_HOME_NAME: usize = 64;

/// A home's name: 1 to [`MAX_HOME_NAME`] ASCII letters, digits, `-`, `_` and `.`,
/// starting with a letter or digit, so that it is safe in a URL path and a file name.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(transparent)]
pub struct HomeName(String);

impl HomeName {
    /// `name` if it is a valid home name; otherwise why not.
    pub fn new(name: &str) -> Result<HomeName, HomeError> {
        let n = name.chars().count();
        if n == 0 {
            return Err(HomeError::Invalid("a home name is empty".to_string()));
        }
        if n > MAX_HOME_NAME {
            return Err(HomeError::Invalid(format!(
                "home name {} is {n} characters long; at most {MAX_HOME_NAME} are accepted",
                user_text(name, '"')
            )));
        }
        for (i, c) in name.chars().enumerate() {
            let punctuation = matches!(c, '-' | '_' | '.');
            if c.is_ascii_alphanumeric() || (i > 0 && punctuation) {
                continue;
            }
            let shown = user_text(c.encode_utf8(&mut [0; 4]), '\'');
            return Err(HomeError::Invalid(if punctuation {
                format!(
                    "home name {} starts with {shown}: it must start with a letter or digit",
                    user_text(name, '"')
                )
            } else {
                format!(
                    "home name {} has the character {shown} at position {}: only ASCII \
                     letters, digits, '-', '_' and '.' are accepted",
                    user_text(name, '"'),
                    i + 1
                )
            }));
        }
        Ok(HomeName(name.to_string()))
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for HomeName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl AsRef<str> for HomeName {
    fn as_ref(&self) -> &str {
        &self.0
    }
}

impl FromStr for HomeName {
    type Err = HomeError;

    fn from_str(s: &str) -> Result<HomeName, HomeError> {
        HomeName::new(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(r: Result<impl fmt::Debug, HomeError>) -> String {
        match r {
            Err(HomeError::Invalid(m)) => m,
            other => panic!("expected Invalid, got {other:?}"),
        }
    }

    #[test]
    fn home_names_are_url_and_file_safe() {
        for ok in ["a", "Kitchen-2", "flat_3.b", "0", &"x".repeat(64)] {
            assert_eq!(HomeName::new(ok).unwrap().as_str(), ok);
        }
        assert_eq!(message(HomeName::new("")), "a home name is empty");
        let long = message(HomeName::new(&"x".repeat(65)));
        assert!(long.contains("65 characters long"), "{long}");
        let slash = message(HomeName::new("a/b"));
        assert!(slash.contains("'/' at position 2"), "{slash}");
        let escape = message(HomeName::new("a\u{1b}[31m"));
        assert!(escape.contains("'\\u{1b}'"), "{escape}");
        assert!(!escape.contains('\u{1b}'), "{escape}");
        let dot = message(HomeName::new(".hidden"));
        assert!(dot.contains("starts with '.'"), "{dot}");
        assert!(HomeName::new("é").is_err());
        assert_eq!("flat".parse::<HomeName>().unwrap().to_string(), "flat");
    }

    #[test]
    fn names_the_store_refuses_are_invalid_with_the_scenes_message() {
        use consor_scene::names::{ObjectName, ReceptacleName};
        let receptacle = |n: &str| ReceptacleName::new(n).map_err(HomeError::from);
        assert_eq!(ObjectName::new("  mug ").unwrap().as_str(), "mug");
        let empty = message(receptacle("   "));
        assert_eq!(empty, "receptacle name \"   \" is empty");
        let table = message(receptacle("Table"));
        assert!(table.contains("may not be named"), "{table}");
        assert!(receptacle(&"b".repeat(101)).is_err());
        assert!(ObjectName::new(&"é".repeat(200)).is_ok());
    }
}
