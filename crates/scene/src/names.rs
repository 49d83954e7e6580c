//! The free-text names of a home's things: an object's ([`ObjectName`]) and a
//! receptacle's ([`ReceptacleName`]). Each type owns its validation and its limit, and
//! the key two names are compared by ([`home_key`]): scenes, the home store, the
//! server and Python all accept and refuse a name by these, with the same message.

use serde::Serialize;
use std::fmt;
use thiserror::Error;

/// Longest object name accepted, in characters (after trimming).
pub const MAX_OBJECT_NAME: usize = 200;
/// Longest receptacle name accepted, in characters (after trimming).
pub const MAX_RECEPTACLE_NAME: usize = 100;

/// Why a name is refused, in words that name it.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{0}")]
pub struct NameError(String);

/// An object's name: free text, trimmed, 1 to [`MAX_OBJECT_NAME`] characters, no
/// control characters. Two names are one object when their [`home_key`]s agree.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(transparent)]
pub struct ObjectName(String);

/// A receptacle's name: as an object's, at most [`MAX_RECEPTACLE_NAME`] characters,
/// and never "table" in any case (the table is where objects wait to be put away).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(transparent)]
pub struct ReceptacleName(String);

/// A name inside a message (escaped, bounded).
pub(crate) fn shown(name: &str) -> String {
    consor_knowledge::user_text(name, '"')
}

/// The checks both kinds of name share: not empty once trimmed, not too long, and no
/// control character in the name as given (a trailing newline is a mistake, not white
/// space).
fn check_text(kind: &str, name: &str, max: usize) -> Result<(), NameError> {
    let trimmed = name.trim();
    if trimmed.is_empty() {
        return Err(NameError(format!("{kind} name {} is empty", shown(name))));
    }
    let n = trimmed.chars().count();
    if n > max {
        return Err(NameError(format!(
            "{kind} name {} is {n} characters long; at most {max} are accepted",
            shown(name)
        )));
    }
    if let Some((i, c)) = name.chars().enumerate().find(|(_, c)| c.is_control()) {
        return Err(NameError(format!(
            "{kind} name {} contains a control character ({}) at position {}",
            shown(name),
            consor_knowledge::user_text(c.encode_utf8(&mut [0; 4]), '\''),
            i + 1
        )));
    }
    Ok(())
}

/// What both kinds of name have besides their check: the trimmed name once checked,
/// the name, its key and its display.
macro_rules! free_text_name {
    ($name:ident) => {
        impl $name {
            /// `name`, trimmed, if it is a name of this kind; otherwise why not.
            pub fn new(name: &str) -> Result<$name, NameError> {
                $name::check(name)?;
                Ok($name(name.trim().to_string()))
            }

            /// The name.
            pub fn as_str(&self) -> &str {
                &self.0
            }

            /// The key it is compared by ([`home_key`]).
            pub fn key(&self) -> String {
                home_key(&self.0)
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(&self.0)
            }
        }
    };
}

free_text_name!(ObjectName);
free_text_name!(ReceptacleName);

impl ObjectName {
    /// Why `name` is not an object name, if it is not.
    pub fn check(name: &str) -> Result<(), NameError> {
        check_text("object", name, MAX_OBJECT_NAME)
    }
}

impl ReceptacleName {
    /// Why `name` is not a receptacle name, if it is not.
    pub fn check(name: &str) -> Result<(), NameError> {
        check_text("receptacle", name, MAX_RECEPTACLE_NAME)?;
        if name.trim().eq_ignore_ascii_case("table") {
            return Err(NameError(format!(
                "a receptacle may not be named {}: \"table\" is the table, where objects \
                 wait to be put away",
                shown(name)
            )));
        }
        Ok(())
    }
}

/// The key a home's names are compared by: trimmed, lower case, inner white space one
/// space, the words kept apart. "Top  Drawer" and "top drawer" are one receptacle of a
/// home; "top drawer" and "topdrawer" are two. (The ConSOR catalogue's names are looked
/// up by another key, which drops the separators: `consor_knowledge::catalogue_key`.)
pub fn home_key(name: &str) -> String {
    name.split_whitespace()
        .map(str::to_lowercase)
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_trimmed_bounded_and_printable() {
        assert_eq!(ObjectName::new("  mug ").unwrap().as_str(), "mug");
        let empty = ReceptacleName::new("   ").unwrap_err().to_string();
        assert_eq!(empty, "receptacle name \"   \" is empty");
        let long = ObjectName::new(&"é".repeat(201)).unwrap_err().to_string();
        assert!(long.starts_with("object name \""), "{long}");
        assert!(long.contains("201 characters long; at most 200"), "{long}");
        assert!(ObjectName::new(&"é".repeat(200)).is_ok());
        assert!(ReceptacleName::new(&"b".repeat(101)).is_err());
        assert!(ReceptacleName::new(&"b".repeat(100)).is_ok());
        let control = ObjectName::new("mug\n").unwrap_err().to_string();
        assert_eq!(
            control,
            "object name \"mug\\u{a}\" contains a control character ('\\u{a}') at position 4"
        );
    }

    #[test]
    fn a_receptacle_is_never_the_table() {
        for table in ["table", "Table", " TABLE "] {
            let e = ReceptacleName::new(table).unwrap_err().to_string();
            assert!(e.contains("may not be named"), "{e}");
        }
        // an object may be a table (a folding table put away in the garage)
        assert!(ObjectName::new("table").is_ok());
        assert!(ReceptacleName::new("table drawer").is_ok());
    }

    #[test]
    fn names_match_whatever_their_case_and_spacing() {
        let a = ReceptacleName::new("Top  Drawer").unwrap();
        let b = ReceptacleName::new("top drawer").unwrap();
        assert_eq!(a.key(), b.key());
        assert_ne!(home_key("top drawer"), home_key("topdrawer"));
    }
}
